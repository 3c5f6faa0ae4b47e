//! Arithmetic decoder (MPEG4_BODY §3.4) with the exact rewind of DECISIONS §9.
//!
//! Why it is not a transcription of the spec's bit loop (BENCHMARKS.md *Codec speed and
//! state*): it gives the same symbols and reads the same bits, with fewer steps.
//!
//! * **Batched renormalisation.** The spec's loop shifts while
//!   1. `high < q2` or `low ≥ q2`: the top bits of `low` and `high` agree; subtracting `q2`
//!      (when set) and doubling drops that bit. Repeated, this drops all the leading bits on
//!      which `low` and `high` agree: `s` = the leading zeros of `low ^ high` in 16 bits.
//!   2. `q1 ≤ low`, `high < q3` (underflow): `low = 01…`, `high = 10…`; `2·(v − q1)` keeps the
//!      top bit and drops the one after it. Once case 1 no longer applies the top bits differ,
//!      and after an underflow step they still do, so case 1 never follows case 2: the loop is
//!      `s` steps of case 1 then `t` of case 2, `t` = the leading ones of `low & !high` below
//!      the top bit, and the `s + t` new bits are read in one go.
//! * **The code as an offset.** Every step, whichever case, maps `v` to `2·(v − c) + bit` for
//!   `low`, `high` and `code` alike (same `c`), so `x = code − low` just doubles and takes the
//!   new bit: after `n` steps `x·2^n + bits`. The decoder keeps `x` instead of `code`, which is
//!   what the symbol search needs (`code` lies in `[low, high]`, so `x < high − low + 1`; the
//!   spec's `code` is `low + x`).
//! * **No division by `len`** for adaptive models: [`Model::locate`].

use super::{Model, Q2, REGISTER_BITS, REWIND_BITS, TOP};
use fba_core::bits::{BitReader, EmulationReader, EndOfData, SegmentEnd};

/// The low 15 bits of the register.
const HALF_MASK: u32 = Q2 - 1;

/// A mask of the low `n` < 32 bits.
#[inline]
fn low_ones(n: u32) -> u32 {
    (1 << n) - 1
}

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
    /// `code − low` (module doc).
    x: u32,
    bits: EmulationReader,
}

impl ArithDecoder {
    /// `decoder_reset`: `low = 0`, `high = 65535`, and 16 bits into `code`.
    pub fn start(r: &mut BitReader<'_>) -> Result<ArithDecoder, EndOfData> {
        let mut bits = EmulationReader::new();
        let code = bits.read_bits(r, REGISTER_BITS)?;
        Ok(ArithDecoder {
            low: 0,
            high: TOP,
            x: code,
            bits,
        })
    }

    /// Decodes one symbol of `model`.
    ///
    /// `r` must be the reader the segment started on; between [`start`](Self::start) and
    /// [`finish`](Self::finish) it stands after the bits read ahead.
    #[inline]
    pub fn decode<M: Model + ?Sized>(
        &mut self,
        r: &mut BitReader<'_>,
        model: &M,
    ) -> Result<usize, SegmentError> {
        let len = self.high - self.low + 1;
        // code outside [low, high]. Cannot happen with a model whose `find` is exact (each
        // symbol's interval then holds the code), but costs one comparison to rule out.
        if self.x >= len {
            return Err(SegmentError::Corrupt);
        }
        let (k, lo, hi) = model.locate(self.x, len);
        let low = self.low + lo;
        let high = self.low + hi - 1;
        let x = self.x - lo;
        // Case 1, `s` times: the leading bits on which low and high agree (16 when low = high).
        let s = ((low ^ high) << 16).leading_zeros().min(REGISTER_BITS);
        // Case 2, `t` times: then low = 0 1…1 x, high = 1 0…0 y; `t` = the ones of low & !high
        // after the (differing) top bit. The bits shifted past bit 15 agree and cancel out.
        let t = (((low << s) & !(high << s)) << 17).leading_ones();
        let n = s + t;
        // All n steps at once: case 1 shifts everything out, case 2 keeps bit 15 (after case 1:
        // 0 for low, 1 for high) and shifts the rest. The interval doubles at every step and
        // ends up at most 2^16 long, so x·2^n stays below 2^16.
        let new = self.bits.read_bits(r, n)?;
        self.x = (x << n) | new;
        self.low = (low << n) & HALF_MASK;
        self.high = Q2 | (((high << n) | low_ones(n)) & HALF_MASK);
        Ok(k)
    }

    /// Ends the segment: rewinds the 14 look-ahead bits, so `r` stands just after the segment.
    pub fn finish(self, r: &mut BitReader<'_>) -> SegmentEnd {
        self.bits.finish(r, REWIND_BITS)
    }
}
