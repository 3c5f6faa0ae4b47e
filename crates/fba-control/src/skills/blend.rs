//! Layering and transitions without pops: cross-fades between skills, additive layers, and a
//! limiter that bounds every joint angle's rate of change, with the measurement the tests and
//! BENCHMARKS.md use ([`max_angular_velocity`]).

use super::{Posture, RAD_PER_UNIT, Skill};
use fba_body::pose::local_rotation_with;
use fba_body::skeleton::NUM_JOINTS;
use fba_core::{BapFrame, Unit};

/// Default bound of a BAP angle's rate, rad/s: above what the walk needs (its knee peaks near
/// 10 rad/s at 1.25 m/s and 14 rad/s at 2 m/s; human knees reach about 7–10 rad/s walking),
/// under a pop (a change of a radian in one frame is 25 rad/s at 25 fps).
pub const DEFAULT_MAX_RATE: f64 = 16.0;
/// Bound of the root translation's speed, m/s.
pub const DEFAULT_MAX_SPEED: f64 = 4.0;

/// Bounds how fast each BAP may change between successive postures.
#[derive(Clone, Debug)]
pub struct RateLimiter {
    /// Largest angle rate, rad/s, per BAP.
    pub max_rate: f64,
    /// Largest root translation speed, m/s, per axis.
    pub max_speed: f64,
    prev: Option<Posture>,
}

impl RateLimiter {
    /// A limiter at `max_rate` rad/s and `max_speed` m/s.
    pub fn new(max_rate: f64, max_speed: f64) -> RateLimiter {
        RateLimiter {
            max_rate,
            max_speed,
            prev: None,
        }
    }

    /// The posture closest to `target` reachable from the last one within `dt` seconds.
    pub fn apply(&mut self, target: &Posture, dt: f64) -> Posture {
        let out = match &self.prev {
            None => target.clone(),
            Some(prev) => {
                let mut out = Posture::new();
                for b in prev.mask().union(target.mask()).iter() {
                    let limit = match b.info().unit {
                        Unit::Angle => self.max_rate * dt / RAD_PER_UNIT,
                        Unit::Millimetre => self.max_speed * dt * 1000.0,
                        Unit::Extension => f64::INFINITY,
                    };
                    let (p, t) = (prev.get(b), target.get(b));
                    out.set(b, p + (t - p).clamp(-limit, limit));
                }
                out
            }
        };
        self.prev = Some(out.clone());
        out
    }
}

/// A skill with additive layers on top (breathing over walking, …).
pub struct Layered {
    /// The base motion.
    pub base: Box<dyn Skill>,
    /// Layers, each with a weight.
    pub layers: Vec<(Box<dyn Skill>, f64)>,
}

impl Skill for Layered {
    fn step(&mut self, dt: f64) -> Posture {
        let mut p = self.base.step(dt);
        for (l, w) in self.layers.iter_mut() {
            let mut q = l.step(dt);
            if *w != 1.0 {
                q = Posture::new().mix(&q, *w);
            }
            p.layer(&q);
        }
        p
    }
}

/// Runs one skill at a time, cross-fading to the next on request, through a [`RateLimiter`].
pub struct Blender {
    current: Box<dyn Skill>,
    next: Option<(Box<dyn Skill>, f64, f64)>,
    limiter: RateLimiter,
}

impl Blender {
    /// Starts with `skill`, limited by `limiter`.
    pub fn new(skill: Box<dyn Skill>, limiter: RateLimiter) -> Blender {
        Blender {
            current: skill,
            next: None,
            limiter,
        }
    }

    /// Cross-fades to `skill` over `seconds` (0: at once, the limiter still bounds the rate).
    pub fn switch_to(&mut self, skill: Box<dyn Skill>, seconds: f64) {
        if let Some((n, _, _)) = self.next.take() {
            self.current = n;
        }
        self.next = Some((skill, 0.0, seconds.max(0.0)));
    }
}

impl Skill for Blender {
    fn step(&mut self, dt: f64) -> Posture {
        let a = self.current.step(dt);
        let target = match self.next.take() {
            None => a,
            Some((mut n, t, d)) => {
                let b = n.step(dt);
                let t = t + dt;
                if t >= d {
                    self.current = n;
                    b
                } else {
                    let w = super::smootherstep(t / d.max(1e-9));
                    let m = a.mix(&b, w);
                    self.next = Some((n, t, d));
                    m
                }
            }
        };
        self.limiter.apply(&target, dt)
    }
}

/// The largest joint angular velocity (rad/s) over successive frames at `fps`: the angle of
/// each joint's local rotation change (`R(t)ᵀ·R(t+1)`), every joint, every frame pair.
pub fn max_angular_velocity(frames: &[BapFrame], fps: f64) -> f64 {
    let mut best = 0f64;
    for w in frames.windows(2) {
        for j in 0..NUM_JOINTS {
            let a = local_rotation_with(j, |b| w[0].value_or_default(b) as f64);
            let b = local_rotation_with(j, |b| w[1].value_or_default(b) as f64);
            let d = a.transpose() * b;
            let c = ((d.x_axis.x + d.y_axis.y + d.z_axis.z - 1.0) / 2.0).clamp(-1.0, 1.0);
            best = best.max(c.acos() * fps);
        }
    }
    best
}

/// The largest rate of change of one angle BAP (rad/s) over successive frames at `fps`.
pub fn max_bap_rate(frames: &[BapFrame], fps: f64) -> f64 {
    let mut best = 0f64;
    for w in frames.windows(2) {
        for (b, v) in w[1].iter() {
            if b.info().unit == Unit::Angle {
                let d = (v as f64 - w[0].value_or_default(b) as f64).abs();
                best = best.max(d * RAD_PER_UNIT * fps);
            }
        }
    }
    best
}
