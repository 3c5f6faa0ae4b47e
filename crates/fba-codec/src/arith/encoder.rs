//! Arithmetic encoder (MPEG4_BODY §3.4).
//!
//! The renormalisation is the decoder's batched one (`decoder.rs` explains why it equals the
//! spec's loop): `s` steps of `high < q2` / `low ≥ q2`, each writing the top bit of `low` (the
//! first followed by the pending opposite bits), then `t` underflow steps, each one more pending
//! bit. The bits go out in runs through [`EmulationGuard::put_bits`].

use super::{Model, Q1, Q2, TOP};
use fba_core::bits::{BitSink, EmulationGuard};

/// Encoder state. `Copy`: a checkpoint is a copy (STYLE §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ArithEncoder {
    low: u32,
    high: u32,
    pending: u32,
    guard: EmulationGuard,
}

impl Default for ArithEncoder {
    fn default() -> Self {
        ArithEncoder::new()
    }
}

impl ArithEncoder {
    /// State at a segment start.
    pub fn new() -> ArithEncoder {
        ArithEncoder {
            low: 0,
            high: TOP,
            pending: 0,
            guard: EmulationGuard::new(),
        }
    }

    #[inline]
    fn emit<S: BitSink + ?Sized>(&mut self, sink: &mut S, bit: bool) {
        self.guard.put(sink, bit);
        // The pending opposite bits, 32 at a time.
        let fill = if bit { 0 } else { u32::MAX };
        while self.pending > 0 {
            let n = self.pending.min(32);
            self.guard.put_bits(sink, fill, n);
            self.pending -= n;
        }
    }

    /// Codes symbol `k` of `model`. A one-symbol model writes nothing.
    #[inline]
    pub fn encode<S: BitSink + ?Sized, M: Model + ?Sized>(
        &mut self,
        sink: &mut S,
        model: &M,
        k: usize,
    ) {
        let len = self.high - self.low + 1;
        let (lo, hi) = model.scale(k, len);
        let high = self.low + hi - 1;
        let low = self.low + lo;
        // The leading bits on which low and high agree (16 when equal), then the underflow
        // pattern low = 0 1…1, high = 1 0…0 after the first bit that differs.
        let s = ((low ^ high) << 16).leading_zeros().min(16);
        let t = (((low << s) & !(high << s)) << 17).leading_ones();
        if s > 0 {
            // The top s bits of low: the first with the pending bits after it, then the rest.
            let top = low >> (16 - s);
            self.emit(sink, top >> (s - 1) != 0);
            if s > 1 {
                self.guard.put_bits(sink, top, s - 1);
            }
        }
        self.pending += t;
        let n = s + t;
        self.low = (low << n) & (Q2 - 1);
        self.high = Q2 | (((high << n) | ((1 << n) - 1)) & (Q2 - 1));
    }

    /// Ends the segment: `pending++`, then `0` if `low < q1` else `1`, plus the pending bits.
    /// Resets the state for the next segment.
    pub fn flush<S: BitSink + ?Sized>(&mut self, sink: &mut S) {
        self.pending += 1;
        let bit = self.low >= Q1;
        self.emit(sink, bit);
        *self = ArithEncoder {
            guard: self.guard,
            ..ArithEncoder::new()
        };
    }

    /// Run of zeros at the end of the bits written (for the rewind-hazard check, DECISIONS §9).
    pub fn trailing_zero_run(&self) -> u32 {
        self.guard.zero_run()
    }

    /// Forgets the zero run (a new segment starts).
    pub fn start_segment(&mut self) {
        *self = ArithEncoder::new();
    }
}
