//! Joint level choice: the levels of one frame chosen together, for where the body ends up,
//! not BAP by BAP ([`EncoderConfig::sensitivity`]).
//!
//! Rounding each BAP to its nearest level leaves each angle within half a step, but the errors
//! of a chain add up at its end: a hand carries the error of every joint from the chest out.
//! Each BAP may as well take its second-nearest level (within one step; the decoder sees an
//! ordinary level), and a choice over the frame's BAPs can let those errors cancel where the
//! body shows them. With the sensitivity `J` (how far each measured point moves per BAP unit,
//! linearised at the frame's pose), the encoder minimises `|Σ_i J_i·e_i|²` over the choices,
//! where `e_i` is BAP `i`'s error, by greedy passes of single flips (each accepted only when
//! it lowers the sum), at a cost of a few flops per BAP and point.

use std::fmt;
use std::sync::Arc;

pub use fba_core::Sensitivity;
use fba_core::{BapFrame, BapId};

/// A shared [`Sensitivity`] in an [`EncoderConfig`] (two are equal when they are the same one).
#[derive(Clone)]
pub struct SensitivityRef(pub Arc<dyn Sensitivity>);

impl fmt::Debug for SensitivityRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("SensitivityRef(..)")
    }
}

impl PartialEq for SensitivityRef {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// Greedy passes over the BAPs (a pass that flips nothing ends early).
const PASSES: usize = 3;

/// One BAP of the frame being chosen.
struct Choice {
    /// What the level must code: the input less the decoder's previous value, BAP units.
    target: i64,
    qstep: i64,
    /// The level, rounded on entry; on return, the joint choice.
    level: i64,
    /// The levels it may take.
    lo: i64,
    hi: i64,
}

/// The coarsest `bap_quant` the joint choice works at; above it, levels are rounded. At coarse
/// steps most levels are 0 or ±1, and moving them costs more bits than the error gained.
/// Measured on the corpus (`encoder_sweep` with both level choices, bits/frame at equal p99,
/// interpolated on the rounding curve): −15.7 / −15.5 / −12.4 % at `bap_quant` 2 / 4 / 8, but
/// +4 % at 16 and +29 % at 31 (zeros kept there: −6 % and −3.7 %, not worth a second rule);
/// live, the chatting actor (mostly coarse steps) lost with it at every step.
pub const JOINT_MAX_QUANT: u8 = 8;

/// Whether the joint choice works at `bap_quant` ([`JOINT_MAX_QUANT`]).
pub(super) fn applies(bap_quant: u8) -> bool {
    (1..=JOINT_MAX_QUANT).contains(&bap_quant)
}

/// Reusable buffers.
#[derive(Default)]
pub(super) struct JointScratch {
    jac: Vec<f64>,
    resid: Vec<f64>,
    /// Offsets of the non-zero points of every row, and each row's span of them.
    nonzero: Vec<u32>,
    spans: Vec<(usize, usize)>,
}

/// Chooses one frame's `levels` (rounded on entry) jointly, in place: BAP `ids[i]` codes
/// `spec(i) = (target, qstep, lo, hi)`, the difference from the decoder's value in BAP units, at
/// its step, within the levels it may take. Returns the number of levels moved off the nearest.
pub(super) fn choose_in_place(
    sens: &dyn Sensitivity,
    frame: &BapFrame,
    ids: &[BapId],
    levels: &mut [i64],
    spec: impl Fn(usize) -> (i64, i64, i64, i64),
    scratch: &mut JointScratch,
) -> u64 {
    let mut choices: Vec<Choice> = levels
        .iter()
        .enumerate()
        .map(|(i, &level)| {
            let (target, qstep, lo, hi) = spec(i);
            Choice {
                target,
                qstep,
                level,
                lo,
                hi,
            }
        })
        .collect();
    let moved = choose_levels(sens, frame, ids, &mut choices, scratch);
    for (l, c) in levels.iter_mut().zip(&choices) {
        *l = c.level;
    }
    moved
}

/// Chooses the levels of `choices` (one frame's BAPs `ids`, at the pose of `frame`) jointly.
/// Returns the number of levels moved off the nearest.
fn choose_levels(
    sens: &dyn Sensitivity,
    frame: &BapFrame,
    ids: &[BapId],
    choices: &mut [Choice],
    scratch: &mut JointScratch,
) -> u64 {
    debug_assert_eq!(ids.len(), choices.len());
    let points = sens.jacobian(frame, ids, &mut scratch.jac);
    let dim = 3 * points;
    if dim == 0 || scratch.jac.len() < dim * ids.len() {
        return 0;
    }
    let jac = &scratch.jac;
    let nearest: Vec<i64> = choices.iter().map(|c| c.level).collect();
    // Each row's non-zero points (a BAP moves only what hangs below its joint) and its norm,
    // once: the passes then cost what the rows hold.
    scratch.nonzero.clear();
    scratch.spans.clear();
    let mut norms = Vec::with_capacity(choices.len());
    for i in 0..choices.len() {
        let row = &jac[i * dim..(i + 1) * dim];
        let start = scratch.nonzero.len();
        let mut norm = 0.0;
        for p in 0..points {
            let v = &row[3 * p..3 * p + 3];
            if v.iter().any(|&x| x != 0.0) {
                scratch.nonzero.push(3 * p as u32);
                norm += v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            }
        }
        scratch.spans.push((start, scratch.nonzero.len()));
        norms.push(norm);
    }
    // The error each BAP leaves (in BAP units) and the displacement it sums to.
    scratch.resid.clear();
    scratch.resid.resize(dim, 0.0);
    for (i, c) in choices.iter().enumerate() {
        let e = (c.target - c.level * c.qstep) as f64;
        if e != 0.0 {
            let row = &jac[i * dim..(i + 1) * dim];
            let (a, b) = scratch.spans[i];
            for &o in &scratch.nonzero[a..b] {
                let o = o as usize;
                for d in 0..3 {
                    scratch.resid[o + d] += row[o + d] * e;
                }
            }
        }
    }
    for _ in 0..PASSES {
        let mut changed = false;
        for (i, c) in choices.iter_mut().enumerate() {
            let norm = norms[i];
            if c.qstep == 0 || norm == 0.0 {
                continue;
            }
            let row = &jac[i * dim..(i + 1) * dim];
            let (a, b) = scratch.spans[i];
            let pts = &scratch.nonzero[a..b];
            let mut dot = 0.0;
            for &o in pts {
                let o = o as usize;
                dot += scratch.resid[o] * row[o]
                    + scratch.resid[o + 1] * row[o + 1]
                    + scratch.resid[o + 2] * row[o + 2];
            }
            // The candidates: the nearest level and the one on either side of it.
            let mut best: Option<(i64, f64, f64)> = None;
            for alt in nearest[i] - 1..=nearest[i] + 1 {
                if alt == c.level || alt < c.lo || alt > c.hi {
                    continue;
                }
                // Moving the level changes this BAP's error by delta.
                let delta = ((c.level - alt) * c.qstep) as f64;
                let gain = 2.0 * delta * dot + delta * delta * norm;
                if gain < best.map_or(0.0, |b| b.1) {
                    best = Some((alt, gain, delta));
                }
            }
            if let Some((alt, _, delta)) = best {
                for &o in pts {
                    let o = o as usize;
                    for d in 0..3 {
                        scratch.resid[o + d] += row[o + d] * delta;
                    }
                }
                c.level = alt;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    choices
        .iter()
        .zip(&nearest)
        .filter(|(c, n)| c.level != **n)
        .count() as u64
}
