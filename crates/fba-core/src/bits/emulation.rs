//! The start-code emulation rule of arithmetic segments.
//!
//! `spec/MPEG4_BODY.md` §3.4 and DECISIONS §9 *Stuffing*: after 22 consecutive `0` bits
//! produced by the arithmetic coder (symbol bits, bits-to-follow, flush bits), the writer inserts
//! a `1`, even when that `0` is the last bit of a segment. The count restarts at each segment
//! start and after each flush. The reader drops the bit after 22 zeros and rejects a `0` there.
//!
//! The reader also implements the *rewind* (§3.4, DECISIONS §9 *Rewind*): the arithmetic decoder
//! reads 16 bits ahead of the bits it has used; at the end of a segment it returns to the true
//! end of the segment's own bits (the last stuffed `1` included), 14 logical bits back.
//!
//! Speed (BENCHMARKS.md *Codec speed and state*): the decoder asks for all the bits of one renormalisation
//! at once, so [`EmulationReader::read_bits`] handles a run of bits per window load instead of
//! counting zeros bit by bit, and the rewind needs two numbers instead of a ring of positions.

use super::reader::top_bits;
use super::{BitReader, BitSink, EndOfData};

/// Consecutive zeros after which a `1` is stuffed (MPEG4_BODY §3.4).
pub const ZERO_RUN_LIMIT: u32 = 22;

/// Writer side: counts zeros and inserts the stuffing `1`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EmulationGuard {
    zeros: u32,
}

impl EmulationGuard {
    /// A guard with an empty zero run (segment start).
    pub fn new() -> EmulationGuard {
        EmulationGuard::default()
    }

    /// Writes `bit` into `sink`, followed by a stuffing `1` when it is the 22nd zero in a row.
    #[inline]
    pub fn put<S: BitSink + ?Sized>(&mut self, sink: &mut S, bit: bool) {
        sink.put_bit(bit);
        if bit {
            self.zeros = 0;
        } else {
            self.zeros += 1;
            if self.zeros == ZERO_RUN_LIMIT {
                sink.put_bit(true);
                self.zeros = 0;
            }
        }
    }

    /// Writes the low `n` ≤ 32 bits of `value`, MSB first, with the stuffing `1`s: the same as
    /// `n` calls of [`put`](Self::put), in one [`BitSink::put_bits`] when the zero run cannot
    /// reach 22 within them.
    #[inline]
    pub fn put_bits<S: BitSink + ?Sized>(&mut self, sink: &mut S, value: u32, n: u32) {
        debug_assert!(n <= 32);
        if self.zeros + n < ZERO_RUN_LIMIT {
            let bits = (value as u64 & ((1u64 << n) - 1)) as u32;
            sink.put_bits(bits, n);
            self.zeros = if bits == 0 {
                self.zeros + n
            } else {
                bits.trailing_zeros()
            };
        } else {
            for i in (0..n).rev() {
                self.put(sink, (value >> i) & 1 != 0);
            }
        }
    }

    /// Restarts the zero count (segment start, after a flush).
    pub fn reset(&mut self) {
        self.zeros = 0;
    }

    /// Length of the current run of zeros.
    pub fn zero_run(&self) -> u32 {
        self.zeros
    }
}

/// Where an arithmetic segment really ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SegmentEnd {
    /// Bit position just after the segment's own bits (stuffing included).
    pub end_pos: u64,
    /// Bit position of a `0` found where a stuffing `1` had to be, within the segment's own bits.
    pub stuffing_violation_at: Option<u64>,
}

/// Reader side for one arithmetic segment: drops stuffing bits and knows where each of the
/// latest logical bits ended, so the look-ahead can be rewound exactly.
///
/// The bits of one segment are read in order from one [`BitReader`] that nothing else moves in
/// between. [`read_bits`](Self::read_bits) takes several logical bits at once: it cuts them into
/// chunks that cannot hold a stuffing slot except at their end (at most `22 − zero run` bits),
/// so a chunk costs one window load and a comparison, whatever its length.
///
/// For the rewind it keeps only the position after the latest logical bit and the latest logical
/// bit that a stuffing bit followed: two stuffing bits are at least 22 logical bits apart, so the
/// last 15 logical bits hold at most one, and the position after any of them is the current
/// position minus the logical bits since, minus that stuffing bit if it came later.
#[derive(Clone, Debug)]
pub struct EmulationReader {
    /// Length of the current run of logical zeros (0..22).
    zeros: u32,
    /// Logical bits read.
    logical: u64,
    /// Bit position just after the latest logical bit (and its stuffing bit, if any).
    end: u64,
    /// 1 + the logical index of the latest bit followed by a stuffing bit; 0 for none yet.
    stuffed_after: u64,
    /// The first stuffing slot that held a `0`: (logical index of the bit before it, position).
    violation: Option<(u64, u64)>,
}

impl Default for EmulationReader {
    fn default() -> Self {
        EmulationReader::new()
    }
}

impl EmulationReader {
    /// A reader at a segment start.
    pub fn new() -> EmulationReader {
        EmulationReader {
            zeros: 0,
            logical: 0,
            end: 0,
            stuffed_after: 0,
            violation: None,
        }
    }

    /// Reads one logical bit, dropping a stuffing bit after 22 zeros.
    #[inline]
    pub fn read_bit(&mut self, r: &mut BitReader<'_>) -> Result<bool, EndOfData> {
        let bit = r.read_bit()?;
        if bit {
            self.zeros = 0;
        } else {
            self.zeros += 1;
            if self.zeros == ZERO_RUN_LIMIT {
                self.zeros = 0;
                let stuffed = r.read_bit()?;
                if !stuffed && self.violation.is_none() {
                    self.violation = Some((self.logical, r.pos() - 1));
                }
                self.stuffed_after = self.logical + 1;
            }
        }
        self.logical += 1;
        self.end = r.pos();
        Ok(bit)
    }

    /// Reads `n` ≤ 32 logical bits, MSB first, dropping the stuffing bits among them (and the one
    /// right after the last, when that is the 22nd zero: it belongs to the bits read).
    ///
    /// Fails exactly where reading them one by one with [`read_bit`](Self::read_bit) would; after
    /// a failure the reader and `r` are somewhere within the bits that were being read.
    #[inline]
    pub fn read_bits(&mut self, r: &mut BitReader<'_>, n: u32) -> Result<u32, EndOfData> {
        debug_assert!(n <= 32);
        // The common case: the zero run cannot reach 22 within these bits, so there is no
        // stuffing slot among them or right after them, and the data does not end within the
        // window (n ≤ 32 < WINDOW_BITS).
        if let Some(window) = r.full_window().filter(|_| self.zeros + n < ZERO_RUN_LIMIT) {
            let bits = top_bits(window, n);
            self.zeros = if bits == 0 {
                self.zeros + n
            } else {
                bits.trailing_zeros()
            };
            r.skip(n as u64);
            self.logical += n as u64;
            self.end = r.pos();
            return Ok(bits);
        }
        self.read_bits_in_chunks(r, n)
    }

    /// [`read_bits`](Self::read_bits) when a stuffing slot may fall among the bits or the data
    /// may end: chunks up to the next possible slot.
    #[inline(never)]
    fn read_bits_in_chunks(&mut self, r: &mut BitReader<'_>, n: u32) -> Result<u32, EndOfData> {
        let mut out = 0u64;
        let mut left = n;
        while left > 0 {
            // A chunk this short holds 22 zeros in a row only if it is all zeros and exactly
            // this long.
            let room = ZERO_RUN_LIMIT - self.zeros;
            let m = left.min(room);
            let window = r.peek_window();
            let bits = top_bits(window, m);
            let stuffed = bits == 0 && m == room;
            if r.bits_left() < m as u64 + stuffed as u64 {
                return Err(r.end_of_data());
            }
            if stuffed {
                // The slot is bit `m` of the window (m ≤ 22 < WINDOW_BITS).
                if window & (1 << (63 - m)) == 0 && self.violation.is_none() {
                    self.violation = Some((self.logical + m as u64 - 1, r.pos() + m as u64));
                }
                self.zeros = 0;
                self.stuffed_after = self.logical + m as u64;
            } else if bits == 0 {
                self.zeros += m;
            } else {
                self.zeros = bits.trailing_zeros();
            }
            r.skip(m as u64 + stuffed as u64);
            self.logical += m as u64;
            out = (out << m) | bits as u64;
            left -= m;
        }
        self.end = r.pos();
        Ok(out as u32)
    }

    /// Logical bits read so far.
    pub fn logical_bits(&self) -> u64 {
        self.logical
    }

    /// Ends the segment: the decoder has read `lookahead` (≤ 15) logical bits past the segment's
    /// own bits. Moves `r` back to the true end of the segment and reports any stuffing
    /// violation inside it (violations in the look-ahead belong to later fields and are ignored).
    pub fn finish(self, r: &mut BitReader<'_>, lookahead: u64) -> SegmentEnd {
        debug_assert!(lookahead < 16 && self.logical > lookahead);
        let own = self.logical.saturating_sub(lookahead);
        let end_pos = if own == 0 {
            r.pos()
        } else {
            // After logical bit own − 1: back over the `logical − own` look-ahead bits and the
            // stuffing bit among them, if any (a stuffing bit after bit own − 1 itself stays).
            self.end - (self.logical - own) - (self.stuffed_after > own) as u64
        };
        r.seek(end_pos);
        SegmentEnd {
            end_pos,
            stuffing_violation_at: self.violation.filter(|&(k, _)| k < own).map(|(_, p)| p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bits::BitWriter;
    use proptest::prelude::*;

    /// The bit-by-bit reader this module used to be: a ring of the positions after the last 16
    /// logical bits. The reference for [`EmulationReader`].
    #[derive(Clone, Debug)]
    struct Reference {
        zeros: u32,
        logical: u64,
        ends: [u64; 16],
        violation: Option<(u64, u64)>,
    }

    impl Reference {
        fn new() -> Reference {
            Reference {
                zeros: 0,
                logical: 0,
                ends: [0; 16],
                violation: None,
            }
        }

        fn read_bit(&mut self, r: &mut BitReader<'_>) -> Result<bool, EndOfData> {
            let bit = r.read_bit()?;
            if bit {
                self.zeros = 0;
            } else {
                self.zeros += 1;
                if self.zeros == ZERO_RUN_LIMIT {
                    self.zeros = 0;
                    let stuffed = r.read_bit()?;
                    if !stuffed && self.violation.is_none() {
                        self.violation = Some((self.logical, r.pos() - 1));
                    }
                }
            }
            self.ends[(self.logical % 16) as usize] = r.pos();
            self.logical += 1;
            Ok(bit)
        }

        fn read_bits(&mut self, r: &mut BitReader<'_>, n: u32) -> Result<u32, EndOfData> {
            let mut v = 0u64;
            for _ in 0..n {
                v = (v << 1) | self.read_bit(r)? as u64;
            }
            Ok(v as u32)
        }

        fn finish(self, r: &mut BitReader<'_>, lookahead: u64) -> SegmentEnd {
            let own = self.logical.saturating_sub(lookahead);
            let end_pos = if own == 0 {
                r.pos()
            } else {
                self.ends[((own - 1) % 16) as usize]
            };
            r.seek(end_pos);
            SegmentEnd {
                end_pos,
                stuffing_violation_at: self.violation.filter(|&(k, _)| k < own).map(|(_, p)| p),
            }
        }
    }

    /// Bits from (zero run, random bit count, random bits) pieces: long zero runs put stuffing
    /// slots (holding a `1` or a `0`) everywhere, also at chunk and byte boundaries.
    fn bits_from(pieces: &[(u8, u8, u64)]) -> Vec<u8> {
        let mut w = BitWriter::new();
        for &(zeros, n, r) in pieces {
            for _ in 0..zeros {
                w.write_bit(false);
            }
            for i in 0..n.min(64) {
                w.write_bit(r >> i & 1 != 0);
            }
        }
        w.into_bytes()
    }

    /// Reads `reads` (sizes) with both readers from bit `start` of `data`, comparing every
    /// value, error and position, then rewinds both by `lookahead`.
    fn compare(
        data: &[u8],
        start: u64,
        reads: &[u32],
        lookahead: u64,
    ) -> Result<(), TestCaseError> {
        let (mut r1, mut r2) = (BitReader::new(data), BitReader::new(data));
        r1.seek(start);
        r2.seek(start);
        let (mut new, mut old) = (EmulationReader::new(), Reference::new());
        for (i, &n) in reads.iter().enumerate() {
            // Every other read bit by bit through `read_bit`, to check both paths.
            let a = if i % 2 == 1 {
                (0..n).try_fold(0u32, |v, _| Ok((v << 1) | new.read_bit(&mut r1)? as u32))
            } else {
                new.read_bits(&mut r1, n)
            };
            let b = old.read_bits(&mut r2, n);
            prop_assert_eq!(a, b, "read of {} bits", n);
            if a.is_err() {
                return Ok(());
            }
            prop_assert_eq!(r1.pos(), r2.pos());
            prop_assert_eq!(new.logical_bits(), old.logical);
        }
        if new.logical_bits() > lookahead {
            prop_assert_eq!(
                new.finish(&mut r1, lookahead),
                old.finish(&mut r2, lookahead)
            );
            prop_assert_eq!(r1.pos(), r2.pos());
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        #[test]
        fn matches_the_bit_by_bit_reader(
            pieces in proptest::collection::vec((prop_oneof![0u8..4, 15u8..30, 40u8..70], 0u8..12, any::<u64>()), 0..40),
            start in 0u64..20,
            reads in proptest::collection::vec(prop_oneof![0u32..33, 1u32..3, 14u32..32], 0..60),
            lookahead in 0u64..16,
        ) {
            compare(&bits_from(&pieces), start, &reads, lookahead)?;
        }

        #[test]
        fn rewinds_exactly_over_stuffing_in_the_last_bits(
            lead in 0u32..30,
            zeros in 15u32..50,
            tail in 0u32..20,
            slot in any::<bool>(),
            lookahead in 0u64..16,
            chunk in 1u32..33,
        ) {
            // `lead` ones, a zero run with a stuffing slot holding `slot`, `tail` ones, padding.
            let mut w = BitWriter::new();
            for _ in 0..lead {
                w.write_bit(true);
            }
            for i in 0..zeros {
                w.write_bit(false);
                if i == 21 {
                    w.write_bit(slot);
                }
            }
            for _ in 0..tail + 40 {
                w.write_bit(true);
            }
            let data = w.into_bytes();
            let total = lead + zeros + tail;
            let mut reads = vec![chunk; (total / chunk) as usize];
            reads.push(total % chunk);
            compare(&data, 0, &reads, lookahead)?;
        }
    }

    #[test]
    fn stuffing_slot_at_the_end_of_a_read_and_of_the_data() {
        // 22 zeros then the slot as the last bit of the data: a read of 22 takes the slot too.
        let data = [0u8, 0, 0b0000_0010];
        let mut r = BitReader::new(&data);
        let mut er = EmulationReader::new();
        assert_eq!(er.read_bits(&mut r, 22), Ok(0));
        assert_eq!(r.pos(), 23);
        let end = er.finish(&mut r, 0);
        assert_eq!(end.end_pos, 23);
        assert_eq!(end.stuffing_violation_at, None);
        // The slot is missing: the read fails at the end of the data, like the bit reader.
        let data = [0u8, 0, 0];
        let mut r = BitReader::new(&data[..2]);
        let mut er = EmulationReader::new();
        assert_eq!(er.read_bits(&mut r, 16), Ok(0));
        assert_eq!(er.read_bits(&mut r, 6), Err(EndOfData { at_bit: 16 }));
        let mut r = BitReader::new(&data);
        r.seek(30);
        let mut er = EmulationReader::new();
        assert_eq!(er.read_bits(&mut r, 1), Err(EndOfData { at_bit: 30 }));
    }

    proptest! {
        #[test]
        fn guard_put_bits_matches_put(
            fields in proptest::collection::vec((prop_oneof![Just(0u32), any::<u32>(), 0u32..4], 0u32..33), 0..60),
        ) {
            let (mut w1, mut w2) = (BitWriter::new(), BitWriter::new());
            let (mut g1, mut g2) = (EmulationGuard::new(), EmulationGuard::new());
            for &(v, n) in &fields {
                g1.put_bits(&mut w1, v, n);
                for i in (0..n).rev() {
                    g2.put(&mut w2, (v >> i) & 1 != 0);
                }
                prop_assert_eq!(g1, g2);
            }
            prop_assert_eq!(w1, w2);
        }
    }

    #[test]
    fn stuffs_after_22_zeros_and_reader_drops_it() {
        let mut w = BitWriter::new();
        let mut g = EmulationGuard::new();
        let bits: Vec<bool> = (0..60).map(|i| i == 50).collect();
        for &b in &bits {
            g.put(&mut w, b);
        }
        // 22 zeros, stuffed 1, 22 zeros, stuffed 1, 6 zeros, the 1, 9 zeros.
        assert_eq!(w.bit_pos(), 62);
        let bytes = w.into_bytes();
        let mut r = BitReader::new(&bytes);
        let mut er = EmulationReader::new();
        let back: Vec<bool> = (0..60).map(|_| er.read_bit(&mut r).unwrap()).collect();
        assert_eq!(back, bits);
    }

    #[test]
    fn zero_in_stuffing_slot_is_reported_only_inside_the_segment() {
        let bytes = [0u8; 8];
        let read = |n: usize| {
            let mut r = BitReader::new(&bytes);
            let mut er = EmulationReader::new();
            for _ in 0..n {
                er.read_bit(&mut r).unwrap();
            }
            er.finish(&mut r, 14)
        };
        // The 22nd zero is logical bit 21; its stuffing slot (bit 22) holds a 0.
        // 40 logical bits read: 26 are the segment's own, so the violation is inside it.
        assert_eq!(read(40).stuffing_violation_at, Some(22));
        // 30 read: 16 own bits; the slot lies in the look-ahead and is ignored.
        let end = read(30);
        assert_eq!(end.stuffing_violation_at, None);
        assert_eq!(end.end_pos, 16);
    }
}
