//! MSB-first bit writer and the [`BitSink`] trait.
//!
//! [`BitSink::put_bits`] takes several bits at once, so that the arithmetic encoder, which
//! produces a few bits per symbol, does not pay a call and a byte update per bit
//! (BENCHMARKS.md *Codec speed and state*).

/// Where bits go. Implementers must keep bits in order and count every bit they are given.
pub trait BitSink {
    /// Appends one bit.
    fn put_bit(&mut self, bit: bool);
    /// Number of bits appended so far.
    fn bit_len(&self) -> u64;
    /// Appends the low `n` ≤ 32 bits of `value`, most significant first: the same as `n` calls
    /// of [`put_bit`](Self::put_bit).
    #[inline]
    fn put_bits(&mut self, value: u32, n: u32) {
        for i in (0..n).rev() {
            self.put_bit((value >> i) & 1 != 0);
        }
    }
}

/// Counts bits without storing them: the pricing back-end for rate control (STYLE §6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BitCounter {
    bits: u64,
}

impl BitCounter {
    /// A counter at zero.
    pub fn new() -> BitCounter {
        BitCounter::default()
    }
}

impl BitSink for BitCounter {
    #[inline]
    fn put_bit(&mut self, _bit: bool) {
        self.bits += 1;
    }
    #[inline]
    fn put_bits(&mut self, _value: u32, n: u32) {
        self.bits += n as u64;
    }
    fn bit_len(&self) -> u64 {
        self.bits
    }
}

/// Writes bits MSB first into a growing byte buffer.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BitWriter {
    buf: Vec<u8>,
    bits: u64,
}

impl BitWriter {
    /// An empty writer.
    pub fn new() -> BitWriter {
        BitWriter::default()
    }

    /// Appends the low `n` bits of `value`, most significant first. `n` ≤ 32.
    #[inline]
    pub fn write_bits(&mut self, value: u32, n: u32) {
        debug_assert!(n <= 32);
        if n == 0 {
            return;
        }
        // The bits, left-aligned in a word after the `used` bits of the last byte, which is
        // partial (its unused bits 0) unless `used` is 0.
        let used = (self.bits % 8) as u32;
        let be = (((value as u64) << (64 - n)) >> used).to_be_bytes();
        let mut first = 0;
        if used != 0
            && let Some(last) = self.buf.last_mut()
        {
            *last |= be[0];
            first = 1;
        }
        // At most 5 bytes: pushed one by one (a copy of a variable length calls memcpy).
        for &b in &be[first..(used + n).div_ceil(8) as usize] {
            self.buf.push(b);
        }
        self.bits += n as u64;
    }

    /// Appends one bit.
    #[inline]
    pub fn write_bit(&mut self, bit: bool) {
        self.put_bit(bit);
    }

    /// Current position in bits.
    pub fn bit_pos(&self) -> u64 {
        self.bits
    }

    /// True at a byte boundary.
    pub fn is_aligned(&self) -> bool {
        self.bits % 8 == 0
    }

    /// `next_start_code()`: a `0` then `1`s up to the byte boundary, or the byte 0x7F when
    /// already aligned (MPEG4_BODY §3.2, DECISIONS §9 *Start-code alignment*).
    pub fn next_start_code(&mut self) {
        self.write_bit(false);
        while !self.is_aligned() {
            self.write_bit(true);
        }
    }

    /// Writes a 32-bit start code `0x000001xx` at the current (aligned) position.
    pub fn write_start_code_aligned(&mut self, code: u8) {
        debug_assert!(self.is_aligned(), "start code at bit {}", self.bits);
        self.write_bits(0x0000_0100 | code as u32, 32);
    }

    /// Appends whole bytes at a byte boundary.
    pub fn write_bytes_aligned(&mut self, bytes: &[u8]) {
        debug_assert!(self.is_aligned());
        if self.is_aligned() {
            self.buf.extend_from_slice(bytes);
            self.bits += 8 * bytes.len() as u64;
        } else {
            for &b in bytes {
                self.write_bits(b as u32, 8);
            }
        }
    }

    /// Cuts the stream back to `bit_pos` (a checkpoint taken earlier with [`Self::bit_pos`]).
    pub fn truncate(&mut self, bit_pos: u64) {
        if bit_pos >= self.bits {
            return;
        }
        self.bits = bit_pos;
        self.buf.truncate(bit_pos.div_ceil(8) as usize);
        let rem = (bit_pos % 8) as u32;
        if rem != 0
            && let Some(last) = self.buf.last_mut()
        {
            *last &= 0xFFu8 << (8 - rem);
        }
    }

    /// The bytes written; a partial last byte is padded with zeros.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf
    }

    /// Takes the complete bytes written so far, keeping a partial last byte in the writer.
    pub fn take_complete_bytes(&mut self) -> Vec<u8> {
        let whole = (self.bits / 8) as usize;
        let rest = self.buf.split_off(whole);
        let out = std::mem::replace(&mut self.buf, rest);
        self.bits -= 8 * whole as u64;
        out
    }

    /// Consumes the writer.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

impl BitSink for BitWriter {
    #[inline]
    fn put_bits(&mut self, value: u32, n: u32) {
        self.write_bits(value, n);
    }
    #[inline]
    fn put_bit(&mut self, bit: bool) {
        let r = (self.bits % 8) as u32;
        if r == 0 {
            self.buf.push(0);
        }
        if bit {
            *self.buf.last_mut().expect("pushed above") |= 0x80 >> r;
        }
        self.bits += 1;
    }
    fn bit_len(&self) -> u64 {
        self.bits
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn write_bits_matches_bit_by_bit(fields in proptest::collection::vec((any::<u32>(), 0u32..33), 0..40)) {
            let (mut a, mut b) = (BitWriter::new(), BitWriter::new());
            let mut c = BitCounter::new();
            for &(v, n) in &fields {
                // Bits above the low n are ignored.
                a.write_bits(v, n);
                for i in (0..n).rev() {
                    b.put_bit((v >> i) & 1 != 0);
                }
                c.put_bits(v, n);
            }
            prop_assert_eq!(&a, &b);
            prop_assert_eq!(c.bit_len(), a.bit_pos());
        }
    }

    #[test]
    fn msb_first() {
        let mut w = BitWriter::new();
        w.write_bits(0b101, 3);
        w.write_bits(0x1F, 5);
        w.write_bit(true);
        assert_eq!(w.as_bytes(), [0b1011_1111, 0b1000_0000]);
        assert_eq!(w.bit_pos(), 9);
        w.truncate(4);
        assert_eq!(w.as_bytes(), [0b1011_0000]);
    }

    #[test]
    fn stuffing_patterns() {
        let mut w = BitWriter::new();
        w.next_start_code();
        assert_eq!(w.as_bytes(), [0x7F]);
        let mut w = BitWriter::new();
        w.write_bits(1, 1);
        w.next_start_code();
        assert_eq!(w.as_bytes(), [0b1011_1111]);
        let mut w = BitWriter::new();
        w.write_bits(0x7F, 7);
        w.next_start_code();
        assert_eq!(w.as_bytes(), [0xFE]);
    }

    #[test]
    fn take_complete_keeps_partial() {
        let mut w = BitWriter::new();
        w.write_bits(0xABCD, 16);
        w.write_bits(0b11, 2);
        assert_eq!(w.take_complete_bytes(), [0xAB, 0xCD]);
        w.write_bits(0b111111, 6);
        assert_eq!(w.as_bytes(), [0xFF]);
        assert_eq!(w.bit_pos(), 8);
    }
}
