//! Segment mode (`coding_type = 1`): each coded BAP's trajectory is cut into 16-frame segments,
//! and each segment is coded as its 16-point DCT.
//!
//! What is published (`spec/MPEG4_BODY.md` §3.7, DECISIONS §7): 16-frame segments, a 16-point
//! DCT per BAP, the DC of an intra segment coded directly and the DC of an inter segment
//! predicted from the previous segment's DC, an AC step of a third of the DC step, and
//! variable-length codes for DC residuals and ACs. Everything else here is fba's, documented
//! field by field in `docs/COMPLIANCE.md` *Segment mode*:
//!
//! * a segment is one plane: the predictive plane header (§3.2), on intra segments the intra BAP
//!   header with `coding_type = 1` (§3.3; fba sends no range sets, which bound nothing here),
//!   then the *segment data* ([`write_segment_data`]): `segment_marker`, `is_short_segment` and,
//!   for the final partial segment, `segment_length_minus1`, then one block per coded BAP in
//!   coding order ([`block`]);
//! * steps ([`Steps`]): DC step `4 · qstep` (4 = √16, the DC gain of the orthonormal DCT, so
//!   that the DC step is the predictive step on the segment's mean), AC step
//!   `max(1, (DC step + 1) div 3)`; `bap_quant = 0` gives steps 1 and 1;
//! * levels: `round(C / step)` (half away from zero), so every coefficient is reconstructed
//!   within half its step: `|C − level · step| ≤ step / 2` (the round-trip bound, tested);
//! * a partial final segment of `L` < 16 frames is padded by holding its last frame, coded as a
//!   full block, and only its first `L` frames are output;
//! * latency: the encoder emits a segment once its 16 frames are in; the decoder outputs a
//!   segment's frames once the whole segment has arrived. So one segment (16 frames, 0.53 s at
//!   30 fps) plus coding time.
//!
//! [`SegmentEncoder`] (push frames, [`EncodeStatus::NeedMoreData`] until a segment is full) and
//! the common [`crate::StreamingDecoder`] / [`crate::Decoder`], which read both modes.

pub mod block;
mod code_lengths;
pub mod dct;
mod encoder;
pub(crate) mod read;
pub mod tables;
pub mod vlc;

pub use encoder::{
    EncodeStatus, SegmentConfig, SegmentEncoder, SegmentInfo, SegmentReport, encode_segments,
};

use crate::quant::qstep;
use block::{ACS, MAX_LEVEL, write_block};
use fba_core::BapId;
use fba_core::bits::{BitSink, EmulationGuard};

/// Frames per segment (`SEG_LENGTH`, MPEG4_BODY §3.7).
pub const SEG_LENGTH: usize = dct::N;

/// `coding_type` of segment mode (MPEG4_BODY §3.3, `DCT_CODING_TYPE 1`).
pub const CODING_TYPE_SEGMENT: u8 = 1;

/// The DC step is this many predictive steps: √16, the DC gain of the orthonormal 16-point DCT.
pub const DC_SCALE: i64 = 4;

/// The DC and AC quantisation steps of one BAP (DECISIONS §7: AC step = DC step / 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Steps {
    /// DC step: `4 · qstep`, or 1 when `bap_quant = 0`.
    pub dc: i64,
    /// AC step: `max(1, (dc + 1) div 3)`, a third of the DC step rounded to nearest.
    pub ac: i64,
}

impl Steps {
    /// The steps of `bap` at `bap_quant`.
    pub fn of(bap: BapId, bap_quant: u8) -> Steps {
        let q = qstep(bap, bap_quant);
        let dc = if q == 0 { 1 } else { DC_SCALE * q };
        Steps {
            dc,
            ac: ((dc + 1) / 3).max(1),
        }
    }

    /// The step of coefficient `k` (0 = DC).
    pub fn of_coefficient(&self, k: usize) -> i64 {
        if k == 0 { self.dc } else { self.ac }
    }
}

/// The level of coefficient `c` at `step`: round half away from zero, within ±[`MAX_LEVEL`]
/// (the second value is true when that clamps).
pub fn level(c: f64, step: i64) -> (i64, bool) {
    let l = (c / step as f64).round();
    if l.abs() > MAX_LEVEL as f64 {
        (l.clamp(-(MAX_LEVEL as f64), MAX_LEVEL as f64) as i64, true)
    } else {
        (l as i64, false)
    }
}

/// Writes the segment data of one segment: `segment_marker` (1), `is_short_segment` and, when
/// set, `segment_length_minus1` (4 bits, 0..=14), then the blocks (`(dc, acs)` per coded BAP in
/// coding order), all through the emulation guard (a `1` after 22 zeros, the count starting at
/// `segment_marker`). `intra` picks the DC table.
pub fn write_segment_data<S: BitSink + ?Sized>(
    sink: &mut S,
    intra: bool,
    len: usize,
    blocks: &[block::Block],
) {
    debug_assert!((1..=SEG_LENGTH).contains(&len));
    let mut g = EmulationGuard::new();
    g.put_bits(sink, 1, 1);
    if len == SEG_LENGTH {
        g.put_bits(sink, 0, 1);
    } else {
        g.put_bits(sink, 1, 1);
        g.put_bits(sink, len as u32 - 1, 4);
    }
    let dc = if intra {
        tables::dc_intra()
    } else {
        tables::dc_inter()
    };
    for (d, ac) in blocks {
        write_block(&mut g, sink, dc, tables::ac(), *d, ac);
    }
}

/// A quantised segment of one BAP: the DC level and the AC levels of its (padded) trajectory.
pub fn quantise_segment(x: &[f64; SEG_LENGTH], steps: Steps) -> (i64, [i64; ACS], bool) {
    let c = dct::forward(x);
    let (dc, mut clipped) = level(c[0], steps.dc);
    let mut ac = [0i64; ACS];
    for (a, &ck) in ac.iter_mut().zip(&c[1..]) {
        let (l, cl) = level(ck, steps.ac);
        *a = l;
        clipped |= cl;
    }
    (dc, ac, clipped)
}

/// The decoder's reconstruction of one block (levels to values), for the encoder's bookkeeping
/// and tests: the same arithmetic as the decoder.
pub fn reconstruct(dc_level: i64, ac: &[i64; ACS], steps: Steps) -> [i64; SEG_LENGTH] {
    let mut c = [0i64; SEG_LENGTH];
    c[0] = (dc_level * steps.dc).clamp(-dct::MAX_COEF_ABS, dct::MAX_COEF_ABS);
    for (ck, &a) in c[1..].iter_mut().zip(ac) {
        *ck = (a * steps.ac).clamp(-dct::MAX_COEF_ABS, dct::MAX_COEF_ABS);
    }
    dct::inverse(&c)
}

/// The documented bound on a reconstructed value's error (in BAP units) for a segment whose
/// values stay within ±`max_abs`, when no level was clamped: half of each step times the
/// largest basis value of its coefficient (`√(1/16)` for the DC, `√(2/16)` for each AC), plus
/// the fixed-point inverse's error: ½ for its rounding and the table's, each entry within
/// 2^-25 of the basis, times Σ|Ĉ_k| ≤ 4·‖Ĉ‖₂ ≤ 16·`max_abs` + 16·step (Parseval and
/// Cauchy–Schwarz). For angles (|x| ≤ 314159) that last term is under 0.2.
pub fn value_error_bound(steps: Steps, max_abs: f64) -> f64 {
    let quant =
        0.25 * steps.dc as f64 / 2.0 + 15.0 * (2.0f64 / 16.0).sqrt() * steps.ac as f64 / 2.0;
    let coefs = 16.0 * max_abs + 16.0 * steps.dc.max(steps.ac) as f64;
    quant + 0.5 + coefs / (1u64 << (dct::IDCT_SHIFT + 1)) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_follow_decision_7() {
        let elbow = BapId::new(38).unwrap(); // fba_step 170
        assert_eq!(Steps::of(elbow, 1), Steps { dc: 680, ac: 227 });
        assert_eq!(Steps::of(elbow, 0), Steps { dc: 1, ac: 1 });
        let s = Steps::of(elbow, 31);
        assert_eq!(s.dc, 4 * 170 * 127);
        assert!((s.ac as f64 - s.dc as f64 / 3.0).abs() <= 0.5);
    }

    #[test]
    fn levels_round_half_away_and_clamp() {
        assert_eq!(level(1.5, 1), (2, false));
        assert_eq!(level(-1.5, 1), (-2, false));
        assert_eq!(level(1.49, 1), (1, false));
        assert_eq!(level(1e12, 1), (MAX_LEVEL, true));
    }
}
