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

/// Reader side for one arithmetic segment: drops stuffing bits and remembers where each logical
/// bit ended, so the look-ahead can be rewound exactly.
#[derive(Clone, Debug)]
pub struct EmulationReader {
    zeros: u32,
    logical: u64,
    ends: [u64; 16],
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
            ends: [0; 16],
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
            }
        }
        self.ends[(self.logical % 16) as usize] = r.pos();
        self.logical += 1;
        Ok(bit)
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
            self.ends[((own - 1) % 16) as usize]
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
