//! MSB-first bit reader over a byte slice.
//!
//! Why it looks like this: the decoder reads a few bits at a time (fixed-length fields, the
//! arithmetic decoder's renormalisation shifts), so the reader must not pay a division and a
//! bounds check per bit. The position is the only state (no cache to invalidate on
//! [`seek`](BitReader::seek) or clone); every multi-bit read loads the 8 bytes under the
//! position as one big-endian word ([`BitReader::peek_window`]) and shifts the wanted bits out
//! of it. Near the end of the data the word is assembled from the bytes that are left, padded
//! with zeros; the bounds are checked once per read, not once per bit.

/// The reader ran out of bits at `at_bit`: the input is truncated, or (when streaming) more
/// input is needed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("end of data at bit {at_bit}")]
pub struct EndOfData {
    /// Bit position of the read that failed.
    pub at_bit: u64,
}

/// Bits of [`BitReader::peek_window`] that are always exact (64 minus the up to 7 bits the
/// position sits into its byte).
pub const WINDOW_BITS: u32 = 57;

/// The first `n` ≤ 32 bits of `window` (0 for `n` = 0).
#[inline]
pub(crate) fn top_bits(window: u64, n: u32) -> u32 {
    debug_assert!(n <= 32);
    // Two shifts, so that n = 0 (64 in all) needs no branch.
    (window >> 1 >> (63 - n)) as u32
}

/// Reads bits MSB first from `&[u8]`, with an exact bit position.
#[derive(Clone, Debug)]
pub struct BitReader<'a> {
    data: &'a [u8],
    pos: u64,
}

impl<'a> BitReader<'a> {
    /// A reader at bit 0 of `data`.
    pub fn new(data: &'a [u8]) -> BitReader<'a> {
        BitReader { data, pos: 0 }
    }

    /// The whole input.
    pub fn data(&self) -> &'a [u8] {
        self.data
    }

    /// Current bit position.
    #[inline]
    pub fn pos(&self) -> u64 {
        self.pos
    }

    /// Moves to bit `pos` (may be past the end; the next read then fails).
    pub fn seek(&mut self, pos: u64) {
        self.pos = pos;
    }

    /// Bits left.
    pub fn bits_left(&self) -> u64 {
        (8 * self.data.len() as u64).saturating_sub(self.pos)
    }

    /// True at a byte boundary.
    pub fn is_aligned(&self) -> bool {
        self.pos % 8 == 0
    }

    /// Reads one bit.
    #[inline]
    pub fn read_bit(&mut self) -> Result<bool, EndOfData> {
        let byte = (self.pos / 8) as usize;
        match self.data.get(byte) {
            Some(&b) => {
                let bit = b & (0x80 >> (self.pos % 8)) != 0;
                self.pos += 1;
                Ok(bit)
            }
            None => Err(EndOfData { at_bit: self.pos }),
        }
    }

    /// Reads `n` ≤ 32 bits as an unsigned number, MSB first. On failure the position is
    /// unchanged.
    #[inline]
    pub fn read_bits_leq32(&mut self, n: u32) -> Result<u32, EndOfData> {
        debug_assert!(n <= 32);
        if self.bits_left() < n as u64 {
            return Err(EndOfData { at_bit: self.pos });
        }
        let v = top_bits(self.peek_window(), n);
        self.pos += n as u64;
        Ok(v)
    }

    /// The bits from the current position as one word, MSB first: the first
    /// [`WINDOW_BITS`] bits are the stream's (bits past the end of the data read as `0`), the
    /// last 7 may be `0` instead of the stream's. Does not move.
    #[inline]
    pub fn peek_window(&self) -> u64 {
        // `usize::MAX` for a position beyond what the platform can index: past the end.
        let byte = usize::try_from(self.pos / 8).unwrap_or(usize::MAX);
        let word = match self.data.get(byte..).and_then(|b| b.first_chunk::<8>()) {
            Some(b) => u64::from_be_bytes(*b),
            None => self.tail_word(byte),
        };
        word << (self.pos % 8)
    }

    /// [`peek_window`](Self::peek_window) when the 8 bytes under the position are all there, so
    /// that all [`WINDOW_BITS`] bits are the stream's and no bounds check is left to do; `None`
    /// in the last 7 bytes of the data and past its end.
    #[inline]
    pub fn full_window(&self) -> Option<u64> {
        let byte = usize::try_from(self.pos / 8).ok()?;
        // byte + 8 ≤ len, in one comparison that cannot overflow.
        if byte >= self.data.len().saturating_sub(7) {
            return None;
        }
        let b: [u8; 8] = self.data[byte..byte + 8].try_into().ok()?;
        Some(u64::from_be_bytes(b) << (self.pos % 8))
    }

    /// The up to 7 bytes from `byte` to the end, zero-padded to a big-endian word.
    #[cold]
    fn tail_word(&self, byte: usize) -> u64 {
        let mut buf = [0u8; 8];
        if let Some(rest) = self.data.get(byte..) {
            let n = rest.len().min(8);
            buf[..n].copy_from_slice(&rest[..n]);
        }
        u64::from_be_bytes(buf)
    }

    /// Moves forward `n` bits (may go past the end, like [`seek`](Self::seek)).
    #[inline]
    pub fn skip(&mut self, n: u64) {
        self.pos += n;
    }

    /// Where a read of bits starting at the current position fails for want of data: the first
    /// bit that is not there (the end of the data, or the position itself when it is already
    /// past the end). The same bit a bit-by-bit reader stops at.
    #[inline]
    pub fn end_of_data(&self) -> EndOfData {
        EndOfData {
            at_bit: self.pos.max(8 * self.data.len() as u64),
        }
    }

    /// Reads the bits up to the next byte boundary and returns them with their count.
    pub fn read_to_boundary(&mut self) -> Result<(u32, u32), EndOfData> {
        let n = ((8 - self.pos % 8) % 8) as u32;
        Ok((self.read_bits_leq32(n)?, n))
    }

    /// The byte at byte offset `i`, if present.
    pub fn byte_at(&self, i: u64) -> Option<u8> {
        self.data.get(usize::try_from(i).ok()?).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Bit `i` of `data`, MSB first, `0` past the end.
    fn bit(data: &[u8], i: u64) -> u64 {
        data.get((i / 8) as usize)
            .map_or(0, |&b| (b >> (7 - i % 8)) as u64 & 1)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

        #[test]
        fn fields_match_bit_by_bit(
            data in proptest::collection::vec(any::<u8>(), 0..24),
            start in 0u64..200,
            reads in proptest::collection::vec(0u32..33, 0..20),
        ) {
            let mut r = BitReader::new(&data);
            r.seek(start);
            for n in reads {
                let at = r.pos();
                // The window: its first WINDOW_BITS bits are the data's, zero past the end.
                let w = r.peek_window();
                let full = (at / 8 + 8) <= data.len() as u64;
                prop_assert_eq!(r.full_window(), full.then_some(w));
                for i in 0..WINDOW_BITS as u64 {
                    prop_assert_eq!(w >> (63 - i) & 1, bit(&data, at + i), "window bit {}", i);
                }
                let want = if (8 * data.len() as u64).saturating_sub(at) >= n as u64 {
                    Ok((0..n as u64).fold(0u32, |v, i| (v << 1) | bit(&data, at + i) as u32))
                } else {
                    Err(EndOfData { at_bit: at })
                };
                prop_assert_eq!(r.read_bits_leq32(n), want);
                prop_assert_eq!(r.pos(), if want.is_ok() { at + n as u64 } else { at });
            }
        }
    }

    #[test]
    fn reads_fields() {
        let mut r = BitReader::new(&[0b1011_0001, 0xFF]);
        assert_eq!(r.read_bits_leq32(1), Ok(1));
        assert_eq!(r.read_bits_leq32(3), Ok(0b011));
        assert_eq!(r.read_bits_leq32(8), Ok(0b0001_1111));
        assert_eq!(r.pos(), 12);
        assert!(r.read_bits_leq32(5).is_err());
        assert_eq!(r.pos(), 12);
        assert_eq!(r.read_bits_leq32(4), Ok(0xF));
        assert_eq!(r.read_bit(), Err(EndOfData { at_bit: 16 }));
    }
}
