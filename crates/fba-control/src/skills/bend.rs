//! Bending: a forward or sideways bend of the trunk distributed over the vertebrae, lumbar
//! more than thoracic (about three fifths of trunk flexion happens in the lumbar spine), eased
//! in, held and eased out.

use super::{Posture, Skill, SkillError, bap, check, smootherstep};

/// The lumbar and thoracic vertebrae, bottom up, as (roll, torsion, tilt) BAP indices
/// (`spec/bap_table.csv`: vl5 120–122 … vt1 72–74).
pub const SPINE: [(u16, u16, u16); 17] = [
    (120, 121, 122),
    (117, 118, 119),
    (114, 115, 116),
    (111, 112, 113),
    (108, 109, 110),
    (105, 106, 107),
    (102, 103, 104),
    (99, 100, 101),
    (96, 97, 98),
    (93, 94, 95),
    (90, 91, 92),
    (87, 88, 89),
    (84, 85, 86),
    (81, 82, 83),
    (78, 79, 80),
    (75, 76, 77),
    (72, 73, 74),
];

/// Share of the whole bend each vertebra of [`SPINE`] takes: 0.6 over the five lumbar, 0.4
/// over the twelve thoracic. Sums to 1.
pub fn weights() -> [f64; 17] {
    let mut w = [0.4 / 12.0; 17];
    for x in w.iter_mut().take(5) {
        *x = 0.6 / 5.0;
    }
    w
}

/// Adds a bend of `forward` (rad, > 0 bends forward) and `sideways` (rad, > 0 bends to the
/// body's left) to `p`, spread over the vertebrae.
pub fn add_bend(p: &mut Posture, forward: f64, sideways: f64) {
    for (w, &(roll, _, tilt)) in weights().iter().zip(SPINE.iter()) {
        p.add_rot(bap(tilt), forward * w);
        p.add_rot(bap(roll), -sideways * w);
    }
}

/// Time course of a held action: ease in, hold, ease out (seconds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Envelope {
    /// Seconds to reach the action.
    pub attack: f64,
    /// Seconds held.
    pub hold: f64,
    /// Seconds to return to rest (`f64::INFINITY`: never).
    pub release: f64,
}

impl Envelope {
    /// The weight at time `t`, 0 to 1, smooth (zero velocity at both ends of each ramp).
    pub fn at(&self, t: f64) -> f64 {
        if t < self.attack {
            smootherstep(t / self.attack.max(1e-9))
        } else if t < self.attack + self.hold {
            1.0
        } else {
            1.0 - smootherstep((t - self.attack - self.hold) / self.release.max(1e-9))
        }
    }

    /// An envelope spending a third of `seconds` on each part.
    pub fn thirds(seconds: f64) -> Envelope {
        let s = seconds.max(0.0) / 3.0;
        Envelope {
            attack: s,
            hold: s,
            release: s,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), SkillError> {
        check("attack", self.attack, 0.05, 600.0, "[0.05, 600] s")?;
        check("hold", self.hold, 0.0, 1e9, "[0, 1e9] s")?;
        if self.release.is_finite() {
            check(
                "release",
                self.release,
                0.05,
                600.0,
                "[0.05, 600] s or never",
            )?;
        }
        Ok(())
    }
}

/// A bend (a [`Skill`]).
#[derive(Clone, Debug)]
pub struct Bend {
    forward: f64,
    sideways: f64,
    envelope: Envelope,
    t: f64,
}

impl Bend {
    /// A bend of `forward` rad (−0.5 to 1.6) and `sideways` rad (−0.8 to 0.8) on `envelope`.
    pub fn new(forward: f64, sideways: f64, envelope: Envelope) -> Result<Bend, SkillError> {
        check("forward", forward, -0.5, 1.6, "[-0.5, 1.6] rad")?;
        check("sideways", sideways, -0.8, 0.8, "[-0.8, 0.8] rad")?;
        envelope.validate()?;
        Ok(Bend {
            forward,
            sideways,
            envelope,
            t: 0.0,
        })
    }
}

impl Skill for Bend {
    fn step(&mut self, dt: f64) -> Posture {
        if dt.is_finite() && dt > 0.0 {
            self.t += dt;
        }
        let w = self.envelope.at(self.t);
        let mut p = Posture::new();
        add_bend(&mut p, self.forward * w, self.sideways * w);
        // The head looks a little back up, as people do when bending.
        p.set_rot(bap(50), -0.3 * self.forward * w);
        p
    }
}
