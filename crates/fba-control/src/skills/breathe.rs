//! Breathing: the thoracic spine extends, the clavicles and shoulders rise, at a rate and a
//! depth, as an additive layer over any other motion. Subtle by design: the whole spine
//! moves under 1° even at full depth ([`MAX_SPINE_RAD`]), so the clavicles carry what shows.
//!
//! The breath is asymmetric (inhaling takes two fifths of a cycle, exhaling three fifths) and
//! each breath varies its length and depth a little, from the seed.

use super::{Posture, Rng, Skill, SkillError, bap, check, smoothstep};

/// Thoracic extension at depth 1, radians, shared over vt12…vt1: 0.8°, under the 1° bound.
pub const MAX_SPINE_RAD: f64 = 0.8 * std::f64::consts::PI / 180.0;
/// Clavicle elevation at depth 1 (sternoclavicular abduction), radians: 3°.
pub const CLAVICLE_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// Parameters of breathing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BreatheParams {
    /// Breaths per minute, 4 to 40.
    pub rate: f64,
    /// Depth, 0 (none) to 1 (deep).
    pub depth: f64,
    /// Seed of the breath-to-breath variation.
    pub seed: u64,
}

impl Default for BreatheParams {
    fn default() -> Self {
        BreatheParams {
            rate: 14.0,
            depth: 0.5,
            seed: 0,
        }
    }
}

/// Breathing (a [`Skill`], meant as a layer: [`Posture::layer`]).
#[derive(Clone, Debug)]
pub struct Breathe {
    params: BreatheParams,
    rng: Rng,
    /// Phase within the breath, [0, 1).
    phase: f64,
    /// This breath's rate (breaths/s) and depth.
    rate: f64,
    depth: f64,
}

impl Breathe {
    /// Breathing at `params`.
    pub fn new(params: BreatheParams) -> Result<Breathe, SkillError> {
        check("rate", params.rate, 4.0, 40.0, "[4, 40] breaths/min")?;
        check("depth", params.depth, 0.0, 1.0, "[0, 1]")?;
        let mut b = Breathe {
            rng: Rng::new(params.seed),
            params,
            phase: 0.0,
            rate: params.rate / 60.0,
            depth: params.depth,
        };
        b.next_breath();
        Ok(b)
    }

    /// Breathing at `params` brought into range (rate 4–40, depth 0–1; NaN gives the
    /// defaults): for callers whose parameters are their own, not the user's.
    pub fn clamped(params: BreatheParams) -> Breathe {
        let d = BreatheParams::default();
        let fix =
            |v: f64, lo: f64, hi: f64, dflt: f64| if v.is_nan() { dflt } else { v.clamp(lo, hi) };
        let params = BreatheParams {
            rate: fix(params.rate, 4.0, 40.0, d.rate),
            depth: fix(params.depth, 0.0, 1.0, d.depth),
            seed: params.seed,
        };
        let mut b = Breathe {
            rng: Rng::new(params.seed),
            params,
            phase: 0.0,
            rate: params.rate / 60.0,
            depth: params.depth,
        };
        b.next_breath();
        b
    }

    fn next_breath(&mut self) {
        self.rate = self.params.rate / 60.0 * (1.0 + self.rng.range(-0.05, 0.05));
        self.depth = (self.params.depth * (1.0 + self.rng.range(-0.1, 0.0))).clamp(0.0, 1.0);
    }

    /// The inhaled fraction now, 0 (exhaled) to 1.
    pub fn fill(&self) -> f64 {
        let p = self.phase;
        if p < 0.4 {
            smoothstep(p / 0.4)
        } else {
            1.0 - smoothstep((p - 0.4) / 0.6)
        }
    }
}

/// The breathing layer at inhaled fraction `fill` and depth `depth`.
pub fn breath_posture(fill: f64, depth: f64) -> Posture {
    let a = fill * depth;
    let mut p = Posture::new();
    // Thoracic extension (back, about −X world): vt12 … vt1, the last 12 of the spine table.
    for &(_, _, tilt) in super::bend::SPINE.iter().skip(5) {
        p.add_rot(bap(tilt), -a * MAX_SPINE_RAD / 12.0);
    }
    // The head keeps its gaze.
    p.add_rot(bap(50), a * MAX_SPINE_RAD);
    // Clavicles up (left +Z, right −Z), acromioclavicular a little; the arms hang on.
    let c = a * CLAVICLE_RAD;
    p.add_rot(bap(24), c);
    p.add_rot(bap(25), -c);
    p.add_rot(bap(28), 0.3 * c);
    p.add_rot(bap(29), -0.3 * c);
    p.add_rot(bap(34), -1.3 * c);
    p.add_rot(bap(35), 1.3 * c);
    // Shoulders roll back a touch on the in-breath.
    p.add_rot(bap(26), -0.5 * c);
    p.add_rot(bap(27), 0.5 * c);
    p
}

impl Skill for Breathe {
    fn step(&mut self, dt: f64) -> Posture {
        if dt.is_finite() && dt > 0.0 {
            self.phase += self.rate * dt;
            while self.phase >= 1.0 {
                self.phase -= 1.0;
                self.next_breath();
            }
        }
        breath_posture(self.fill(), self.depth)
    }
}
