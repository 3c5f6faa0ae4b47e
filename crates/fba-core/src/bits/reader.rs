//! MSB-first bit reader over a byte slice.

/// The reader ran out of bits at `at_bit`: the input is truncated, or (when streaming) more
/// input is needed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("end of data at bit {at_bit}")]
pub struct EndOfData {
    /// Bit position of the read that failed.
    pub at_bit: u64,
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
        let mut v = 0u32;
        for _ in 0..n {
            v = (v << 1) | self.read_bit()? as u32;
        }
        Ok(v)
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
