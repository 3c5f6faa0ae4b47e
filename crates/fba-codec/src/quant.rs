//! Quantisation: `bap_pred_scale`, per-BAP steps, levels and the 5-bit value ranges.
//!
//! `spec/MPEG4_BODY.md` §3.5 and DECISIONS §1, §9 (*Quantiser*, *Ranges*):
//! `qstep(i) = Quantum(i) · bap_pred_scale[bap_quant]`; a level is 0 when |x| ≤ qstep div 2,
//! else trunc((|x| + qstep div 2) / qstep), with the sign of x; the reconstruction is
//! `level · qstep`. `bap_quant = 0` codes values unquantised. Ranges are sent as a 5-bit `v` in
//! units of [`RANGE_DELTA`]: max = v·60 div scale, min = −(v·60 div scale), in level units.

use fba_core::BapId;

/// `bap_pred_scale[bap_quant]` (MPEG4_BODY §3.5).
pub const BAP_PRED_SCALE: [u32; 32] = [
    0, 1, 2, 3, 5, 7, 9, 11, 14, 17, 20, 23, 27, 31, 35, 39, 43, 47, 52, 57, 62, 67, 72, 77, 82,
    88, 94, 100, 106, 113, 120, 127,
];

/// Unit of the 5-bit range values (`RANGE_DELTA`, MPEG4_BODY §3.5).
pub const RANGE_DELTA: u32 = 60;

/// Largest 5-bit range value.
pub const MAX_RANGE_V: u32 = 31;

/// Largest `bap_quant`.
pub const MAX_BAP_QUANT: u8 = 31;

/// The scale that divides the range values: `bap_pred_scale[q]`, or 1 when `q = 0`.
#[inline]
pub fn range_scale(bap_quant: u8) -> u32 {
    BAP_PRED_SCALE[bap_quant as usize].max(1)
}

/// The quantisation step of `bap` at `bap_quant` (0 when unquantised).
#[inline]
pub fn qstep(bap: BapId, bap_quant: u8) -> i64 {
    bap.info().step as i64 * BAP_PRED_SCALE[bap_quant as usize] as i64
}

/// The level of `x` at step `qstep` (DECISIONS §9 *Quantiser*).
#[inline]
pub fn quantise(x: i64, qstep: i64) -> i64 {
    if qstep == 0 {
        return x;
    }
    let a = x.abs();
    let half = qstep / 2;
    let level = if a <= half { 0 } else { (a + half) / qstep };
    if x < 0 { -level } else { level }
}

/// The value a level stands for.
#[inline]
pub fn dequantise(level: i64, qstep: i64) -> i64 {
    if qstep == 0 { level } else { level * qstep }
}

/// The range bound, in levels, that a 5-bit value `v` gives at `bap_quant`.
#[inline]
pub fn range_bound(v: u32, bap_quant: u8) -> i64 {
    (v * RANGE_DELTA / range_scale(bap_quant)) as i64
}

/// The largest level magnitude any range can hold at `bap_quant` (v = 31).
pub fn max_level(bap_quant: u8) -> i64 {
    range_bound(MAX_RANGE_V, bap_quant)
}

/// The smallest `v` whose bound covers a level magnitude `need` ≥ 0, or `None` if none does.
pub fn range_v_for(need: i64, bap_quant: u8) -> Option<u32> {
    (0..=MAX_RANGE_V).find(|&v| range_bound(v, bap_quant) >= need)
}

/// How the global quantiser scales the per-BAP steps.
///
/// [`QuantScaling::Standard`] is the stream's: `bap_quant` maps through [`BAP_PRED_SCALE`].
/// [`QuantScaling::Linear`] is the paper's (Capin & Thalmann: `Quantum(i) ·
/// Global_Quantization_Value`), kept as an encoder experiment for the comparison of its Figure 4
/// (DECISIONS §1): its streams carry `bap_quant = Q` but are scaled by `Q`, so a standard decoder
/// does not reconstruct them; only their sizes are meaningful.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum QuantScaling {
    /// `bap_pred_scale[bap_quant]`.
    #[default]
    Standard,
    /// `bap_quant` itself (linear).
    Linear,
}

impl QuantScaling {
    /// The scale factor of the steps at `bap_quant` (0: unquantised).
    pub fn scale(self, bap_quant: u8) -> u32 {
        match self {
            QuantScaling::Standard => BAP_PRED_SCALE[bap_quant as usize],
            QuantScaling::Linear => bap_quant as u32,
        }
    }

    /// The step of `bap` at `bap_quant`.
    pub fn qstep(self, bap: BapId, bap_quant: u8) -> i64 {
        bap.info().step as i64 * self.scale(bap_quant) as i64
    }

    /// The range bound, in levels, of the 5-bit value `v`.
    pub fn range_bound(self, v: u32, bap_quant: u8) -> i64 {
        (v * RANGE_DELTA / self.scale(bap_quant).max(1)) as i64
    }

    /// The largest level magnitude any range holds.
    pub fn max_level(self, bap_quant: u8) -> i64 {
        self.range_bound(MAX_RANGE_V, bap_quant)
    }

    /// The smallest `v` covering a level magnitude `need`.
    pub fn range_v_for(self, need: i64, bap_quant: u8) -> Option<u32> {
        (0..=MAX_RANGE_V).find(|&v| self.range_bound(v, bap_quant) >= need)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalings_agree_with_the_plain_functions() {
        let b = BapId::new(38).unwrap();
        for q in 0..=31u8 {
            assert_eq!(QuantScaling::Standard.qstep(b, q), qstep(b, q));
            assert_eq!(QuantScaling::Standard.max_level(q), max_level(q));
            assert_eq!(QuantScaling::Linear.qstep(b, q), 170 * q as i64);
        }
    }

    #[test]
    fn quantiser_rule() {
        assert_eq!(quantise(0, 170), 0);
        assert_eq!(quantise(85, 170), 0);
        assert_eq!(quantise(86, 170), 1);
        assert_eq!(quantise(-86, 170), -1);
        assert_eq!(quantise(255, 170), 2); // (255 + 85) / 170 = 2
        assert_eq!(quantise(254, 170), 1);
        assert_eq!(quantise(12345, 0), 12345);
    }

    #[test]
    fn decision_1_reach() {
        // DECISIONS §1: with step 170 every rotation reaches ±π, except at the six quantisers
        // where integer division trims the range (at most 0.81 % short, at bap_quant 26).
        // A value quantises to at most max_level when it is below (max_level + ½)·qstep.
        let elbow = BapId::new(38).unwrap();
        let mut short = Vec::new();
        for q in 1..=31u8 {
            let qs = qstep(elbow, q);
            let reach = max_level(q) * qs + qs / 2;
            assert!(reach as f64 >= 314_159.0 * 0.99, "q {q}: {reach}");
            if reach < 314_159 {
                short.push(q);
            }
        }
        assert_eq!(short, [18, 21, 22, 24, 26, 31]);
        assert_eq!(max_level(1), 1860);
        assert_eq!(max_level(0), 1860);
        assert_eq!(range_v_for(0, 1), Some(0));
        assert_eq!(range_v_for(61, 1), Some(2));
        assert_eq!(range_v_for(1861, 1), None);
    }
}
