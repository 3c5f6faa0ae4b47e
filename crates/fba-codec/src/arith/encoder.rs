//! Arithmetic encoder (MPEG4_BODY §3.4).

use super::{Model, Q1, Q2, Q3, TOP};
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
        while self.pending > 0 {
            self.guard.put(sink, !bit);
            self.pending -= 1;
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
        let total = model.total();
        let (lo, hi) = model.bounds(k);
        let len = self.high - self.low + 1;
        self.high = self.low + len * hi / total - 1;
        self.low += len * lo / total;
        loop {
            if self.high < Q2 {
                self.emit(sink, false);
            } else if self.low >= Q2 {
                self.emit(sink, true);
                self.low -= Q2;
                self.high -= Q2;
            } else if self.low >= Q1 && self.high < Q3 {
                self.pending += 1;
                self.low -= Q1;
                self.high -= Q1;
            } else {
                break;
            }
            self.low *= 2;
            self.high = 2 * self.high + 1;
        }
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
