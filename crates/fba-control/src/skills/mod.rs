//! User-guided motor skills (Capin & Thalmann §3): the user gives a task — walk at this speed,
//! pick up that point, breathe, bend — and the skill moves the joints in coordination.
//!
//! Every skill is a [`Skill`]: stepped by a time increment, it returns a [`Posture`], the BAP
//! values (f64, BAP units) it drives. Postures layer by addition ([`Posture::layer`]) and
//! cross-fade ([`Posture::mix`]); [`blend`] bounds the joint angular velocity across
//! transitions so that nothing pops. All parameters are checked ([`SkillError`]); all
//! randomness comes from a seed ([`Rng`]).
//!
//! * [`walk`]: the gait engine (speed, turning, starting and stopping, planted feet, style).
//! * [`pick`]: reaching a 3D point with either hand.
//! * [`breathe`]: chest, clavicles and shoulders at a rate and depth.
//! * [`bend`]: a forward or sideways bend over the vertebrae.
//! * [`gait`]: measurements of a walk (speed, step length, cadence, foot slide, penetration),
//!   the same for generated and captured motion.
//! * [`limb`]: the analytic two-bone solver and rotation decompositions the skills share.
//!
//! Angles inside the skills are rotations about the joint's +X, +Y or +Z axis (right-hand
//! rule, the H-Anim frame: X the body's left, Y up, Z forward); [`Posture::set_rot`] turns them
//! into BAP values with the sign of the BAP's axis (`fba_body::axes`).

pub mod bend;
pub mod blend;
pub mod breathe;
pub mod gait;
pub mod limb;
pub mod pick;
pub mod walk;

use fba_body::axes::axis;
use fba_core::bap::Axis;
use fba_core::{BapFrame, BapId, BapMask, NUM_STANDARD_BAPS};

/// A bad skill parameter: which one, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkillError {
    /// A parameter outside its range or not finite.
    #[error("{name} = {value} is outside {range}")]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range, as text.
        range: &'static str,
    },
}

/// Checks `lo <= v <= hi` (and finiteness).
pub(crate) fn check(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    range: &'static str,
) -> Result<f64, SkillError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(SkillError::OutOfRange { name, value, range })
    }
}

/// The BAP with 1-based `index`, at compile time.
pub(crate) const fn bap(index: u16) -> BapId {
    match BapId::new(index) {
        Some(b) => b,
        None => panic!("BAP index outside 1..=296"),
    }
}

/// Radians per BAP angle unit (`spec/MPEG4_BODY.md` §2.4).
pub const RAD_PER_UNIT: f64 = fba_body::pose::RAD_PER_UNIT;

/// The sign of a rotation BAP's axis: +1 for +X/+Y/+Z, −1 for −X/−Y/−Z, 0 otherwise.
pub fn axis_sign(b: BapId) -> f64 {
    match axis(b) {
        Axis::RotX | Axis::RotY | Axis::RotZ => 1.0,
        Axis::RotNegX | Axis::RotNegY | Axis::RotNegZ => -1.0,
        _ => 0.0,
    }
}

/// The standard BAPs a skill drives, as f64 values in BAP units (1e-5 rad, mm), with the set of
/// BAPs it drives. BAPs not driven are 0, the default posture.
#[derive(Clone, Debug, PartialEq)]
pub struct Posture {
    values: Vec<f64>,
    mask: BapMask,
}

impl Default for Posture {
    fn default() -> Self {
        Posture::new()
    }
}

impl Posture {
    /// The default posture, driving nothing.
    pub fn new() -> Posture {
        Posture {
            values: vec![0.0; NUM_STANDARD_BAPS],
            mask: BapMask::empty(),
        }
    }

    /// The value of `b` (0 when not driven or an extension BAP).
    pub fn get(&self, b: BapId) -> f64 {
        self.values.get(b.slot()).copied().unwrap_or(0.0)
    }

    /// Sets `b` to `v` BAP units and marks it driven (extension BAPs are ignored).
    pub fn set(&mut self, b: BapId, v: f64) {
        if let Some(x) = self.values.get_mut(b.slot()) {
            *x = v;
            self.mask.insert(b);
        }
    }

    /// Adds `v` BAP units to `b` and marks it driven.
    pub fn add(&mut self, b: BapId, v: f64) {
        let cur = self.get(b);
        self.set(b, cur + v);
    }

    /// Sets rotation BAP `b` from an angle in radians about the joint's positive axis.
    pub fn set_rot(&mut self, b: BapId, radians: f64) {
        self.set(b, axis_sign(b) * radians / RAD_PER_UNIT);
    }

    /// Adds an angle in radians about the joint's positive axis to rotation BAP `b`.
    pub fn add_rot(&mut self, b: BapId, radians: f64) {
        self.add(b, axis_sign(b) * radians / RAD_PER_UNIT);
    }

    /// The angle of rotation BAP `b` in radians about the joint's positive axis.
    pub fn rot(&self, b: BapId) -> f64 {
        axis_sign(b) * self.get(b) * RAD_PER_UNIT
    }

    /// The BAPs driven.
    pub fn mask(&self) -> &BapMask {
        &self.mask
    }

    /// Marks `b` driven at its current value (so that a frame carries it even at 0).
    pub fn drive(&mut self, b: BapId) {
        if b.slot() < NUM_STANDARD_BAPS {
            self.mask.insert(b);
        }
    }

    /// Layering: adds every driven value of `other` to this posture.
    pub fn layer(&mut self, other: &Posture) {
        for b in other.mask.iter() {
            self.add(b, other.get(b));
        }
    }

    /// Cross-fade: `(1 − w)·self + w·other` for every BAP either drives.
    pub fn mix(&self, other: &Posture, w: f64) -> Posture {
        let mut out = Posture::new();
        for b in self.mask.union(&other.mask).iter() {
            out.set(b, (1.0 - w) * self.get(b) + w * other.get(b));
        }
        out
    }

    /// The value lookup FK takes (`fba_body::pose::forward_kinematics_with`).
    pub fn value(&self) -> impl Fn(BapId) -> f64 + Copy + '_ {
        move |b| self.get(b)
    }

    /// A frame carrying every BAP of `mask` (rounded to BAP units), numbered `number`.
    pub fn to_frame(&self, number: u32, mask: &BapMask) -> BapFrame {
        let mut f = BapFrame::new(number);
        for b in mask.iter() {
            let v = self.get(b).round();
            f.set(b, v.clamp(i32::MIN as f64, i32::MAX as f64) as i32);
        }
        f
    }
}

/// A motor skill, stepped in time.
pub trait Skill {
    /// Advances the skill by `dt` seconds (≥ 0) and returns the posture it drives then. The
    /// first call with `dt = 0` gives the starting posture.
    fn step(&mut self, dt: f64) -> Posture;
}

/// Runs `skill` for `frames` frames at `fps` and returns the frames, each carrying every BAP the
/// motion drives at any time (so that the coded mask is stable).
pub fn render(skill: &mut dyn Skill, frames: u32, fps: f64) -> Vec<BapFrame> {
    let dt = if fps > 0.0 { 1.0 / fps } else { 0.0 };
    let postures: Vec<Posture> = (0..frames)
        .map(|i| skill.step(if i == 0 { 0.0 } else { dt }))
        .collect();
    frames_of(&postures)
}

/// Frames from postures, each carrying the union of the BAPs any posture drives.
pub fn frames_of(postures: &[Posture]) -> Vec<BapFrame> {
    let mask = postures
        .iter()
        .fold(BapMask::empty(), |m, p| m.union(p.mask()));
    postures
        .iter()
        .enumerate()
        .map(|(i, p)| p.to_frame(i as u32, &mask))
        .collect()
}

/// SplitMix64 (Steele, Lea & Flood 2014): the small seeded generator behind every random choice
/// of the skills and the actor, so that a seed replays a motion or a conversation exactly.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5851_F42D_4C95_7F2D)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in 0..n (0 when n = 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
}

/// 3t² − 2t³ on [0, 1], clamped: the ease every skill uses.
pub fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// 6t⁵ − 15t⁴ + 10t³ on [0, 1], clamped: an ease with zero velocity and acceleration at both ends.
pub fn smootherstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (t * (6.0 * t - 15.0) + 10.0)
}
