//! Legs from the head: a causal lower-body estimator for the 3-tracker case (headset and two
//! controllers, no pelvis or foot tracker).
//!
//! Nothing measures the legs, so fba infers them from what the head does, the way the gait
//! engine ([`crate::skills::walk`]) would place them, but following the real body's step timing
//! instead of a clock of its own. Every estimate uses only the current and past readings (no
//! look-ahead at all): this is the live case.
//!
//! * **Pelvis**: hangs below the head by the calibrated body's head–pelvis offset (the
//!   avatar's rest skull base above its root, turned by the head's heading), no higher than
//!   the rest pelvis while a foot is on the ground — as [`super::ik`]'s own fallback does.
//! * **Travel**: a least-squares line through the head's horizontal track over the last
//!   [`TRACK_WINDOW_S`] gives the pelvis' ground point now and its velocity, free of most of the
//!   step's sway and of tracker noise.
//! * **Step timing**: an oscillator counts steps (phase 0 = left heel strike, 1 = right). Its
//!   period starts at Boulic's cadence for the speed ([`walk::cadence`]) and follows the
//!   intervals between the head's vertical-bob minima; each minimum pulls the phase toward the
//!   event it marks. Walking is an inverted pendulum: the head is lowest at double support,
//!   just after heel strike, and highest at mid-stance, one bob per step (Perry & Burnfield,
//!   *Gait Analysis*, 2nd ed. 2010, ch. 3; the shared Bandai Namco walks show it, the minimum
//!   within 0.2 step of the landing foot coming to rest). Running is a spring-mass bounce:
//!   the head is lowest at mid-stance (Blickhan, *The spring-mass model for running and
//!   hopping*, J. Biomech. 22, 1989), so above [`RUN_SPEED`] a minimum marks the middle of a
//!   contact.
//! * **Which foot**: arms swing against the legs (the right hand is forward when the left foot
//!   is), so the hands' fore–aft difference along the direction of travel, correlated with the
//!   oscillator, tells whether the phase has the feet the right way round; it swaps them when
//!   the evidence is against it. Hands that do not swing leave it alone.
//! * **Feet**: a foot in stance stays planted where it landed (its heel rolls down after the
//!   strike, its heel rises before toe-off, pivoting on the ground); in swing it travels along
//!   the gait engine's swing arc ([`walk::swing_profile`], [`walk::swing_clearance`]) to a
//!   landing spot predicted from the velocity: the pelvis' ground point at landing time, the
//!   foot's lateral rest offset, and half the step length ahead ([`walk::step_length`]'s
//!   relation holds: one step is the travel of one period). When the head is (nearly) still
//!   the oscillator stops once a closing step has put the feet under the hips, and the body
//!   stands.
//!
//! The output is three [`JointGoal`]s — pelvis and ankles — that [`super::DirectControl`] gives
//! the IK as if pelvis and foot trackers existed.

use super::ik::JointGoal;
use crate::skills::limb::wrap;
use crate::skills::smoothstep;
use crate::skills::walk::{
    self, WalkParams, double_support, heel_strike_pitch, swing_clearance, swing_profile,
    toe_off_pitch,
};
use fba_body::skeleton::{Skeleton, joint_index};
use glam::{DMat3, DVec3};
use std::collections::VecDeque;

/// Length of the head track the travel line is fitted to, s: about half a step at a normal
/// walk, so the fit averages the sway and the noise without lagging a turn by much.
pub const TRACK_WINDOW_S: f64 = 0.5;
/// Most head readings kept for the travel fit (bounds memory at any reading rate).
const MAX_TRACK: usize = 256;
/// Horizontal speed (m/s) above which the body is taken to walk...
pub const START_SPEED: f64 = 0.3;
/// ... and below which it stops (once no foot is in the air).
pub const STOP_SPEED: f64 = 0.15;
/// Above this speed (m/s) the gait is a run: contact shorter than a step, bob minimum at
/// mid-stance (Blickhan 1989).
pub const RUN_SPEED: f64 = 2.2;
/// Contact time of a running foot, in steps (about 0.6 of a step on the shared runs: 5 to 7
/// frames of a 11.5-frame step in run_normal).
const RUN_CONTACT_STEPS: f64 = 0.6;
/// Distance (m) the pelvis' ground point may drift from over the feet before a standing body
/// steps to put them under it again.
pub const DRIFT_STEP_M: f64 = 0.2;
/// A head this far below its standing height (m) does not start a walk.
const UPRIGHT_DROP_M: f64 = 0.12;
/// Time constant of the head-height smoothing before the bob detector, s.
const BOB_SMOOTH_S: f64 = 0.04;
/// A minimum of the head's height counts once the head has risen this much above it, m.
const BOB_HYSTERESIS_M: f64 = 0.005;
/// Phase of the walking head's lowest point after the heel strike (the swing arc's landing),
/// in steps. On the shared walks the head's minimum falls from 0.1 step before to 0.2 step
/// after the landing foot comes to rest; 0.2 gave the smallest joint error on them.
const BOB_PHASE_STEPS: f64 = 0.2;
/// Share of the gait engine's double support ([`walk::double_support`]) a walking foot stays
/// down after the other lands: the captured trailing foot starts to move about when the other
/// lands, earlier than the engine's.
const DS_SHARE: f64 = 0.5;
/// Share of the standing stance width a walk keeps: the captured walks put the ankles 4–8 cm
/// apart, against 15 cm standing.
const WALK_WIDTH_SHARE: f64 = 0.4;
/// How much of a bob minimum's phase error the oscillator takes at once.
const PHASE_GAIN: f64 = 0.6;
/// How much of a bob interval the step period takes at once.
const PERIOD_GAIN: f64 = 0.35;
/// Bounds on the step period, s (cadence 60–240 steps/min).
const PERIOD_RANGE: (f64, f64) = (0.25, 1.0);
/// Time constant of the arm-swing evidence, s.
const ARM_EVIDENCE_S: f64 = 0.8;
/// Arm-swing evidence (m: the hands' fore–aft difference, correlated with the phase) past
/// which the feet are swapped.
const ARM_SWAP_M: f64 = 0.06;
/// Readings further apart than this (s) restart the estimator.
const MAX_GAP_S: f64 = 0.5;

/// The geometry of one leg on the avatar.
#[derive(Clone, Copy, Debug)]
struct Leg {
    /// Ankle on the flat foot relative to the root's ground point, heading frame: lateral as at
    /// rest, under the hip front to back (as the gait engine's footsteps; on the shared clips
    /// standing feet are there too, not 7 cm behind as in the rest posture).
    stance: DVec3,
    /// Ankle → heel (subtalar), ankle → toe (metatarsal), rest.
    heel: DVec3,
    toe: DVec3,
}

/// A foot flat on the ground: its ankle and heading.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Footprint {
    ankle: DVec3,
    yaw: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Foot {
    Planted(Footprint),
    Swing {
        /// The footprint it left and its pose at lift-off.
        from: Footprint,
        lift_ankle: DVec3,
        lift_pitch: f64,
        /// Swing progress, [0, 1], never decreasing.
        u: f64,
        /// The predicted landing.
        to: Footprint,
    },
}

/// What the estimator says of the gait now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gait {
    /// Both feet planted, the oscillator stopped.
    Standing,
    /// Stepping at a walk.
    Walking,
    /// Stepping at a run.
    Running,
}

/// Pelvis and foot goals of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowerBody {
    /// The root (pelvis) goal.
    pub pelvis: JointGoal,
    /// The ankle goals, left then right.
    pub feet: [JointGoal; 2],
    /// Which feet are planted, left then right.
    pub planted: [bool; 2],
    /// The gait.
    pub gait: Gait,
    /// Step phase, [0, 2): 0 left heel strike, 1 right.
    pub phase: f64,
    /// The horizontal velocity estimate, m/s.
    pub velocity: DVec3,
}

/// Head-height minima, with hysteresis.
#[derive(Clone, Copy, Debug)]
struct Bob {
    y: f64,
    falling: bool,
    extreme: (f64, f64),
}

/// The estimator (see the module docs). Feed it one reading per frame with [`Self::update`].
#[derive(Clone, Debug)]
pub struct LegEstimator {
    legs: [Leg; 2],
    /// Rest skull base relative to the root.
    head_offset: DVec3,
    root_centre: DVec3,
    /// Rest skull-base height above the ground.
    head_height: f64,
    /// Ankle height of a flat foot above the ground.
    ankle_height: f64,
    ground_y: f64,
    /// Thigh height, the `Ht` of Boulic's relation.
    ht: f64,
    track: VecDeque<(f64, DVec3)>,
    last_time: Option<f64>,
    bob: Option<Bob>,
    last_min: Option<f64>,
    /// Step phase, [0, 2).
    phase: f64,
    period: f64,
    moving: bool,
    running: bool,
    evidence: f64,
    feet: [Foot; 2],
    velocity: DVec3,
}

fn j(name: &str) -> usize {
    joint_index(name).expect("H-Anim joint")
}

fn ry(a: f64) -> DMat3 {
    DMat3::from_rotation_y(a)
}

fn horiz(v: DVec3) -> DVec3 {
    DVec3::new(v.x, 0.0, v.z)
}

impl LegEstimator {
    /// An estimator for the avatar `skel`, the ground at height `ground_y`.
    pub fn new(skel: &Skeleton, ground_y: f64) -> LegEstimator {
        let root = skel.centre(0);
        let leg = |p: &str| {
            let ankle = skel.centre(j(&format!("{p}_ankle")));
            let hip = skel.centre(j(&format!("{p}_hip")));
            Leg {
                stance: DVec3::new(ankle.x - root.x, 0.0, hip.z - root.z),
                heel: skel.centre(j(&format!("{p}_subtalar"))) - ankle,
                toe: skel.centre(j(&format!("{p}_metatarsal"))) - ankle,
            }
        };
        let ht = walk::Walk::on(
            skel,
            WalkParams {
                start_walking: false,
                ..WalkParams::default()
            },
        )
        .map(|w| w.thigh_height())
        .unwrap_or(0.8);
        let ankle_height = 0.5 * (skel.centre(j("l_ankle")).y + skel.centre(j("r_ankle")).y);
        LegEstimator {
            legs: [leg("l"), leg("r")],
            head_offset: skel.centre(j("skullbase")) - root,
            root_centre: root,
            head_height: skel.centre(j("skullbase")).y,
            ankle_height,
            ground_y,
            ht,
            track: VecDeque::new(),
            last_time: None,
            bob: None,
            last_min: None,
            phase: 0.5,
            period: 1.0 / walk::cadence(1.25, ht).max(1e-6),
            moving: false,
            running: false,
            evidence: 0.0,
            feet: [Foot::Planted(Footprint {
                ankle: DVec3::ZERO,
                yaw: 0.0,
            }); 2],
            velocity: DVec3::ZERO,
        }
    }

    /// Forgets everything: the next reading starts standing, feet under the hips.
    pub fn reset(&mut self) {
        self.track.clear();
        self.last_time = None;
        self.bob = None;
        self.last_min = None;
        self.moving = false;
        self.running = false;
        self.evidence = 0.0;
        self.velocity = DVec3::ZERO;
    }

    /// Contact length of a foot, in steps from its own heel strike: a step plus double
    /// support walking, less than a step running.
    fn contact(&self, v: f64) -> f64 {
        if self.running {
            RUN_CONTACT_STEPS
        } else {
            1.0 + DS_SHARE * double_support(v)
        }
    }

    /// The phase of foot `i` within its own cycle, [0, 2): 0 at its heel strike.
    fn foot_phase(&self, i: usize) -> f64 {
        (self.phase - i as f64).rem_euclid(2.0)
    }

    /// Where foot `i` lands if the pelvis keeps its velocity: `remaining` s from now.
    fn landing(&self, i: usize, ground: DVec3, yaw: f64, remaining: f64) -> Footprint {
        let v = self.velocity;
        let speed = v.length();
        let at = ground + v * remaining.max(0.0);
        let c = self.contact(speed).min(1.0);
        let ahead = if speed > 1e-6 {
            v / speed * (0.5 * speed * self.period * c)
        } else {
            DVec3::ZERO
        };
        let k = speed.min(1.0);
        let w = 1.0 - (1.0 - WALK_WIDTH_SHARE) * k;
        let st = self.legs[i].stance;
        let mut ankle = at + ry(yaw) * DVec3::new(st.x * w, 0.0, st.z) + ahead;
        ankle.y = self.ground_y + self.ankle_height;
        Footprint { ankle, yaw }
    }

    /// The ankle and its world rotation for a footprint pitched by `pitch` about its toe
    /// (> 0, heel up) or its heel (< 0, toe up): the gait engine's foot roll.
    fn pitched(&self, i: usize, f: &Footprint, pitch: f64) -> (DVec3, DMat3) {
        let yaw = ry(f.yaw);
        let q = yaw * DMat3::from_rotation_x(pitch);
        let pivot = if pitch >= 0.0 {
            self.legs[i].toe
        } else {
            self.legs[i].heel
        };
        (f.ankle + yaw * pivot - q * pivot, q)
    }

    /// Fits a line to the head's horizontal track: its point now and its velocity.
    fn fit_track(&self, now: f64) -> (DVec3, DVec3) {
        let n = self.track.len() as f64;
        let Some(&(_, last)) = self.track.back() else {
            return (DVec3::ZERO, DVec3::ZERO);
        };
        if self.track.len() < 3 {
            return (horiz(last), DVec3::ZERO);
        }
        let mt = self.track.iter().map(|(t, _)| t - now).sum::<f64>() / n;
        let mp = self.track.iter().map(|(_, p)| horiz(*p)).sum::<DVec3>() / n;
        let (mut stt, mut stp) = (0.0, DVec3::ZERO);
        for (t, p) in &self.track {
            let dt = t - now - mt;
            stt += dt * dt;
            stp += (horiz(*p) - mp) * dt;
        }
        let v = if stt > 1e-12 { stp / stt } else { DVec3::ZERO };
        (mp - v * mt, v)
    }

    /// Feeds one bob sample; returns the time of a newly confirmed minimum.
    fn bob_minimum(&mut self, time: f64, y: f64, dt: f64) -> Option<f64> {
        let a = 1.0 - (-dt / BOB_SMOOTH_S).exp();
        let b = self.bob.get_or_insert(Bob {
            y,
            falling: true,
            extreme: (y, time),
        });
        b.y += a * (y - b.y);
        if b.falling {
            if b.y < b.extreme.0 {
                b.extreme = (b.y, time);
            } else if b.y > b.extreme.0 + BOB_HYSTERESIS_M {
                let t = b.extreme.1;
                b.falling = false;
                b.extreme = (b.y, time);
                return Some(t);
            }
        } else if b.y > b.extreme.0 {
            b.extreme = (b.y, time);
        } else if b.y < b.extreme.0 - BOB_HYSTERESIS_M {
            b.falling = true;
            b.extreme = (b.y, time);
        }
        None
    }

    /// One frame: the head goal (calibrated, on the skull base), the hand goals if tracked,
    /// at `time` seconds.
    pub fn update(
        &mut self,
        time: f64,
        head: &JointGoal,
        hands: [Option<JointGoal>; 2],
    ) -> LowerBody {
        let dt = match self.last_time {
            Some(t) if time > t && time - t <= MAX_GAP_S => time - t,
            Some(t) if time == t => 0.0,
            _ => {
                self.reset();
                0.0
            }
        };
        let fresh = self.last_time.is_none();
        self.last_time = Some(time);
        // Pelvis below the head.
        let yaw = super::ik::heading(&head.rotation);
        let r = ry(yaw);
        let mut pelvis = head.position - r * self.head_offset;
        // Travel.
        self.track.push_back((time, pelvis));
        while self.track.len() > MAX_TRACK
            || self
                .track
                .front()
                .is_some_and(|(t, _)| time - t > TRACK_WINDOW_S)
        {
            self.track.pop_front();
        }
        let (ground, v) = self.fit_track(time);
        let ground = DVec3::new(ground.x, 0.0, ground.z);
        self.velocity = v;
        let speed = v.length();
        if fresh {
            for i in 0..2 {
                let mut a = ground + r * self.legs[i].stance;
                a.y = self.ground_y + self.ankle_height;
                self.feet[i] = Foot::Planted(Footprint { ankle: a, yaw });
            }
        }
        // Gait state.
        let swinging = self.feet.iter().any(|f| matches!(f, Foot::Swing { .. }));
        let centre = self.support_centre();
        let drift = (ground - centre).length();
        // Stepping needs an upright body: a head well below its standing height is a bow or a
        // crouch, not a walk.
        let upright = head.position.y > self.ground_y + self.head_height - UPRIGHT_DROP_M;
        if !self.moving && upright && (speed > START_SPEED || drift > DRIFT_STEP_M) {
            self.start(ground, v, yaw);
        } else if self.moving && speed < STOP_SPEED && !swinging && drift < 0.5 * DRIFT_STEP_M {
            self.moving = false;
        }
        self.running = speed > RUN_SPEED;
        // Step timing.
        let boulic = 1.0 / walk::cadence(speed.max(0.3), self.ht).max(1e-6);
        if let Some(t_min) = self.bob_minimum(time, head.position.y, dt)
            && self.moving
        {
            if let Some(prev) = self.last_min {
                let iv = t_min - prev;
                if iv > 0.5 * self.period && iv < 1.7 * self.period {
                    self.period += PERIOD_GAIN * (iv - self.period);
                }
            }
            self.last_min = Some(t_min);
            let offset = if self.running {
                0.5 * RUN_CONTACT_STEPS
            } else {
                BOB_PHASE_STEPS
            };
            let at = self.phase - (time - t_min) / self.period - offset;
            let e = at - at.round();
            self.phase = (self.phase - PHASE_GAIN * e).rem_euclid(2.0);
        } else if self.moving
            && self
                .last_min
                .is_none_or(|t| time - t > 2.0 * self.period.max(boulic))
        {
            // No bob to follow: drift toward Boulic's cadence.
            self.period += 0.05 * (boulic - self.period);
        }
        self.period = self.period.clamp(PERIOD_RANGE.0, PERIOD_RANGE.1);
        // Which foot: arm swing against the legs.
        if self.moving
            && speed > START_SPEED
            && let [Some(lh), Some(rh)] = hands
        {
            let dir = v / speed;
            let cue = (rh.position - lh.position).dot(dir);
            let arm_phase = if self.running { -0.3 } else { 0.0 };
            let c = (std::f64::consts::PI * (self.phase - arm_phase)).cos();
            let a = 1.0 - (-dt / ARM_EVIDENCE_S).exp();
            self.evidence += a * (cue * c - self.evidence);
            if self.evidence < -ARM_SWAP_M {
                self.phase = (self.phase + 1.0).rem_euclid(2.0);
                self.evidence = 0.0;
            }
        }
        if self.moving {
            self.phase = (self.phase + dt / self.period).rem_euclid(2.0);
        }
        self.step_feet(ground, yaw, speed);
        // Pelvis height: no higher than at rest while a foot is planted.
        let planted = self.feet.map(|f| matches!(f, Foot::Planted(_)));
        if planted.iter().any(|&p| p) || !self.running {
            pelvis.y = pelvis.y.min(self.root_centre.y);
        }
        let feet = [0, 1].map(|i| {
            let (position, rotation) = self.foot_pose(i, speed);
            JointGoal { position, rotation }
        });
        LowerBody {
            pelvis: JointGoal {
                position: pelvis,
                rotation: r,
            },
            feet,
            planted,
            gait: if !self.moving {
                Gait::Standing
            } else if self.running {
                Gait::Running
            } else {
                Gait::Walking
            },
            phase: self.phase,
            velocity: v,
        }
    }

    /// The ground point the feet support: midway between the footprints, less the feet's
    /// offsets from the root.
    fn support_centre(&self) -> DVec3 {
        let mut c = DVec3::ZERO;
        for (i, f) in self.feet.iter().enumerate() {
            let p = match f {
                Foot::Planted(p) => *p,
                Foot::Swing { to, .. } => *to,
            };
            c += horiz(p.ankle - ry(p.yaw) * self.legs[i].stance);
        }
        c * 0.5
    }

    /// Starts stepping: the foot that leads lifts now.
    fn start(&mut self, ground: DVec3, v: DVec3, yaw: f64) {
        self.moving = true;
        self.last_min = None;
        let speed = v.length();
        let dir = if speed > 1e-6 {
            v / speed
        } else {
            horiz(ground - self.support_centre()).normalize_or_zero()
        };
        let lateral = ry(yaw) * DVec3::X;
        let side = dir.dot(lateral);
        let lead = if side.abs() > 0.7 {
            // Sideways: the foot on that side steps out.
            if side > 0.0 { 0 } else { 1 }
        } else {
            // Otherwise the foot further behind.
            let behind = [0, 1].map(|i| match self.feet[i] {
                Foot::Planted(p) | Foot::Swing { to: p, .. } => (p.ankle - ground).dot(dir),
            });
            if behind[0] < behind[1] - 0.03 { 0 } else { 1 }
        };
        self.period = 1.0 / walk::cadence(speed.max(0.5), self.ht).max(1e-6);
        self.phase = (lead as f64 + self.contact(speed)).rem_euclid(2.0);
    }

    /// Lifts, swings and lands the feet for the current phase.
    fn step_feet(&mut self, ground: DVec3, yaw: f64, speed: f64) {
        let c = self.contact(speed);
        for i in 0..2 {
            let psi = self.foot_phase(i);
            let remaining = (2.0 - psi) * self.period;
            match self.feet[i] {
                Foot::Planted(p) => {
                    let other_planted = matches!(self.feet[1 - i], Foot::Planted(_));
                    if self.moving && psi >= c && (other_planted || self.running || psi < 1.5) {
                        let pitch = self.stance_pitch(psi, speed);
                        let (lift_ankle, _) = self.pitched(i, &p, pitch);
                        let to = self.landing(i, ground, yaw, remaining);
                        self.feet[i] = Foot::Swing {
                            from: p,
                            lift_ankle,
                            lift_pitch: pitch,
                            u: 0.0,
                            to,
                        };
                    }
                }
                Foot::Swing {
                    from,
                    lift_ankle,
                    lift_pitch,
                    u,
                    ..
                } => {
                    if psi < c && psi >= 0.5 {
                        // The phase stepped back before the swing: the foot stays.
                        self.feet[i] = Foot::Planted(from);
                        continue;
                    }
                    let u_now = if psi < c {
                        1.0
                    } else {
                        ((psi - c) / (2.0 - c)).clamp(0.0, 1.0)
                    };
                    let to = self.landing(i, ground, yaw, if psi < c { 0.0 } else { remaining });
                    let u = u.max(u_now);
                    if u >= 1.0 {
                        self.feet[i] = Foot::Planted(to);
                    } else {
                        self.feet[i] = Foot::Swing {
                            from,
                            lift_ankle,
                            lift_pitch,
                            u,
                            to,
                        };
                    }
                }
            }
        }
    }

    /// Pitch of a planted foot at its phase `psi`: the heel rolls down after the strike and
    /// rises before toe-off, as the gait engine's stance foot.
    fn stance_pitch(&self, psi: f64, speed: f64) -> f64 {
        if !self.moving {
            return 0.0;
        }
        let fade = (speed / 0.3).min(1.0);
        let (heel, toe) = (fade * heel_strike_pitch(speed), fade * toe_off_pitch(speed));
        let ds = double_support(speed);
        if psi < ds {
            -heel * (1.0 - smoothstep(psi / ds))
        } else if psi < 0.6 {
            0.0
        } else if psi < 1.0 {
            0.5 * toe * smoothstep((psi - 0.6) / 0.4)
        } else {
            0.5 * toe + 0.5 * toe * smoothstep((psi - 1.0) / ds)
        }
    }

    fn foot_pose(&self, i: usize, speed: f64) -> (DVec3, DMat3) {
        match self.feet[i] {
            Foot::Planted(p) => {
                let pitch = if self.running {
                    0.0
                } else {
                    self.stance_pitch(self.foot_phase(i), speed)
                };
                self.pitched(i, &p, pitch)
            }
            Foot::Swing {
                from,
                lift_ankle,
                lift_pitch,
                u,
                to,
            } => {
                let fade = (speed / 0.3).min(1.0);
                let heel = fade * heel_strike_pitch(speed);
                let (land, _) = self.pitched(i, &to, -heel);
                let (e, rise) = swing_profile(u);
                let mut ankle = lift_ankle.lerp(land, e);
                ankle.y += swing_clearance(speed) * rise;
                let yaw = from.yaw + wrap(to.yaw - from.yaw) * e;
                let pitch = lift_pitch + (-heel - lift_pitch) * smoothstep(u);
                (ankle, ry(yaw) * DMat3::from_rotation_x(pitch))
            }
        }
    }
}
