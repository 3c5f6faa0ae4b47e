//! Arithmetic decoder (MPEG4_BODY §3.4) with the exact rewind of DECISIONS §9.

use super::{Model, Q1, Q2, Q3, REGISTER_BITS, REWIND_BITS, TOP};
use fba_core::bits::{BitReader, EmulationReader, EndOfData, SegmentEnd};

/// Why a symbol could not be decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentError {
    /// The input ended.
    End(EndOfData),
    /// The register left its interval: the bits are not an arithmetic segment.
    Corrupt,
}

impl From<EndOfData> for SegmentError {
    fn from(e: EndOfData) -> Self {
        SegmentError::End(e)
    }
}

/// Decoder state for one segment.
#[derive(Clone, Debug)]
pub struct ArithDecoder {
    low: u32,
    high: u32,
    code: u32,
    bits: EmulationReader,
}

impl ArithDecoder {
    /// `decoder_reset`: `low = 0`, `high = 65535`, and 16 bits into `code`.
    pub fn start(r: &mut BitReader<'_>) -> Result<ArithDecoder, EndOfData> {
        let mut bits = EmulationReader::new();
        let mut code = 0;
        for _ in 0..REGISTER_BITS {
            code = (code << 1) | bits.read_bit(r)? as u32;
        }
        Ok(ArithDecoder {
            low: 0,
            high: TOP,
            code,
            bits,
        })
    }

    /// Decodes one symbol of `model`.
    #[inline]
    pub fn decode<M: Model + ?Sized>(
        &mut self,
        r: &mut BitReader<'_>,
        model: &M,
    ) -> Result<usize, SegmentError> {
        let total = model.total();
        let len = self.high - self.low + 1;
        if self.code < self.low || self.code > self.high {
            return Err(SegmentError::Corrupt);
        }
        let cum = ((self.code - self.low + 1) * total - 1) / len;
        if cum >= total {
            return Err(SegmentError::Corrupt);
        }
        let k = model.find(cum);
        let (lo, hi) = model.bounds(k);
        self.high = self.low + len * hi / total - 1;
        self.low += len * lo / total;
        loop {
            if self.high < Q2 {
            } else if self.low >= Q2 {
                self.low -= Q2;
                self.high -= Q2;
                self.code -= Q2;
            } else if self.low >= Q1 && self.high < Q3 {
                self.low -= Q1;
                self.high -= Q1;
                self.code -= Q1;
            } else {
                break;
            }
            self.low *= 2;
            self.high = 2 * self.high + 1;
            self.code = (2 * self.code + self.bits.read_bit(r)? as u32) & 0x1_FFFF;
        }
        Ok(k)
    }

    /// Ends the segment: rewinds the 14 look-ahead bits, so `r` stands just after the segment.
    pub fn finish(self, r: &mut BitReader<'_>) -> SegmentEnd {
        self.bits.finish(r, REWIND_BITS)
    }
}
