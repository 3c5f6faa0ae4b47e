//! The gait engine: walking at 0–2 m/s with turning, starting and stopping, stance feet
//! planted by an analytic leg solver, no ground penetration, arm swing, pelvis rotation and
//! list with spine counter-rotation, and a style layer (tired, old).
//!
//! Step length and cadence follow Boulic, Magnenat-Thalmann & Thalmann, *A global human
//! walking model with real-time kinematic personification* (The Visual Computer 6, 1990): the
//! relative cycle length grows with the square root of the relative velocity,
//! `RLc = 1.346·√RV`, where `RV = v / Ht` and lengths are relative to the thigh height `Ht`
//! (hip joint above the ground). A cycle is two steps, so the step length is
//! `L = ½·1.346·√(v·Ht)` ([`step_length`]) and the cadence `v / L` steps per second
//! ([`cadence`]). BENCHMARKS.md "Motor skills" checks the relation against the shared
//! Bandai Namco normal walks measured with [`crate::skills::gait`].
//!
//! The engine plans footsteps: each step the swinging foot lifts off its toe, travels to a
//! landing spot predicted from the root's speed and turn, lands on its heel and rolls flat;
//! a planted foot never moves until it lifts. The legs are solved exactly for the planned
//! ankle and foot orientation ([`crate::skills::limb`]); the pelvis is lowered where a leg
//! would otherwise be out of reach, which gives the vertical bob of compass gait.

use super::limb::{euler_xyz, solve_two_bone, wrap};
use super::{Posture, Rng, Skill, SkillError, bap, check, smoothstep};
use fba_body::skeleton::{Skeleton, joint_index};
use glam::{DMat3, DVec3};

/// Boulic et al. 1990: relative cycle length per square root of relative velocity.
pub const BOULIC_CYCLE_COEFF: f64 = 1.346;
/// Fastest walk the engine accepts, m/s.
pub const MAX_SPEED: f64 = 2.0;
/// Fastest turn the engine accepts, rad/s.
pub const MAX_TURN: f64 = 1.5;
/// Lowest cadence while a step is in progress (steps/s), so that a stopping walk finishes its
/// step instead of freezing a foot in the air.
const MIN_STEP_RATE: f64 = 0.9;
/// Keep the knee this far from straight (radians).
const KNEE_MIN_BEND: f64 = 0.06;
/// Share of the straight leg's length the pelvis height allows.
const REACH_USE: f64 = 0.975;

/// Step length (m) at speed `v` (m/s) for thigh height `ht` (m): `½·1.346·√(v·Ht)`.
pub fn step_length(v: f64, ht: f64) -> f64 {
    0.5 * BOULIC_CYCLE_COEFF * (v.max(0.0) * ht.max(0.0)).sqrt()
}

/// Cadence (steps per second) at speed `v` for thigh height `ht`: `v / L`.
pub fn cadence(v: f64, ht: f64) -> f64 {
    let l = step_length(v, ht);
    if l > 0.0 { v / l } else { 0.0 }
}

/// Double-support fraction of a step at speed `v` (m/s): shrinks as the walk gets faster.
pub fn double_support(v: f64) -> f64 {
    (0.3 - 0.08 * v).clamp(0.12, 0.3)
}

/// Heel-strike pitch of a landing foot (radians, toe up) at speed `v`, before style and stopping.
pub fn heel_strike_pitch(v: f64) -> f64 {
    0.2 * (v / 1.25).clamp(0.6, 1.3)
}

/// Toe-off pitch of a lifting foot (radians, heel up) at speed `v`, before style and stopping.
pub fn toe_off_pitch(v: f64) -> f64 {
    0.5 * (v / 1.25).clamp(0.5, 1.3)
}

/// Mid-swing foot clearance (m) at speed `v`, before style.
pub fn swing_clearance(v: f64) -> f64 {
    0.045 + 0.03 * (v / 1.25).min(1.0)
}

/// The swing foot's path at swing progress `u` ∈ [0, 1]: (share of the lift-to-landing
/// travel done, share of the clearance raised). The foot leaves and meets the ground
/// vertically: no horizontal travel in the first and last 12 % of the swing, so a toe near the
/// ground does not skate; it lifts and sets down with zero vertical speed (no jerk of the knee).
pub fn swing_profile(u: f64) -> (f64, f64) {
    (
        smoothstep((u - 0.12) / 0.8),
        (std::f64::consts::PI * u).sin().powf(1.5),
    )
}

/// A walking style, layered on the gait (0 = none, 1 = full).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Style {
    /// Tired: trunk and head droop, little arm swing, shoulders slump.
    pub tired: f64,
    /// Old: stooped trunk, bent knees and hips, short arm swing, lower foot clearance.
    pub old: f64,
}

/// Parameters of a walk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkParams {
    /// Asked speed, m/s, 0 to [`MAX_SPEED`].
    pub speed: f64,
    /// Turn rate, rad/s (positive turns left), |turn| ≤ [`MAX_TURN`].
    pub turn: f64,
    /// Largest change of speed, m/s².
    pub accel: f64,
    /// Start already walking at `speed` (else start standing and accelerate).
    pub start_walking: bool,
    /// Style layer.
    pub style: Style,
    /// Seed of the small per-step variations (arm swing, timing).
    pub seed: u64,
}

impl Default for WalkParams {
    fn default() -> Self {
        WalkParams {
            speed: 1.25,
            turn: 0.0,
            accel: 1.0,
            start_walking: true,
            style: Style::default(),
            seed: 0,
        }
    }
}

impl WalkParams {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), SkillError> {
        check("speed", self.speed, 0.0, MAX_SPEED, "[0, 2] m/s")?;
        check("turn", self.turn, -MAX_TURN, MAX_TURN, "[-1.5, 1.5] rad/s")?;
        check("accel", self.accel, 0.05, 20.0, "[0.05, 20] m/s²")?;
        check("tired", self.style.tired, 0.0, 1.0, "[0, 1]")?;
        check("old", self.style.old, 0.0, 1.0, "[0, 1]")?;
        Ok(())
    }
}

/// Joint indices and default-posture geometry of one leg.
#[derive(Clone, Copy, Debug)]
struct LegGeom {
    hip: usize,
    /// Hip → knee, knee → ankle.
    thigh: DVec3,
    shank: DVec3,
    /// Ankle → heel (subtalar), ankle → toe (metatarsal).
    heel: DVec3,
    toe: DVec3,
    /// Rest ankle centre relative to the root centre, ground-projected offsets.
    rest_ankle: DVec3,
    /// Where a walking footstep puts the ankle relative to the root: beside the rest place,
    /// but under the hip front to back (the H-Anim rest ankle is 7 cm behind the hip, which
    /// would make the trailing leg overreach).
    walk_ankle: DVec3,
    /// Largest hip–ankle distance the solver may use.
    reach: f64,
    /// BAPs: hip flexion, abduct, twist; knee flexion; ankle flexion, twist; subtalar.
    baps: [u16; 7],
}

/// Everything the engine knows of the body.
#[derive(Clone, Debug)]
struct Body {
    skel: Skeleton,
    legs: [LegGeom; 2],
    root_centre: DVec3,
    /// Root → sacroiliac bone.
    sacro: DVec3,
    /// Sacroiliac → hip bones.
    hip_bone: [DVec3; 2],
    /// Thigh height: rest hip height above the ground (the lowest foot point).
    ht: f64,
}

fn joint(name: &str) -> usize {
    joint_index(name).unwrap_or(0)
}

impl Body {
    fn new(skel: &Skeleton) -> Body {
        let side = |p: &str, baps: [u16; 7]| {
            let (hip, knee, ankle) = (
                joint(&format!("{p}_hip")),
                joint(&format!("{p}_knee")),
                joint(&format!("{p}_ankle")),
            );
            let sub = joint(&format!("{p}_subtalar"));
            let meta = joint(&format!("{p}_metatarsal"));
            let thigh = skel.bone(knee);
            let shank = skel.bone(ankle);
            let straight = solve_two_bone(thigh, shank, DVec3::NEG_Y, 0.0, true, KNEE_MIN_BEND);
            let reach = straight.end(thigh, shank).length();
            LegGeom {
                hip,
                thigh,
                shank,
                heel: skel.centre(sub) - skel.centre(ankle),
                toe: skel.centre(meta) - skel.centre(ankle),
                rest_ankle: skel.centre(ankle) - skel.centre(0),
                walk_ankle: DVec3::new(
                    skel.centre(ankle).x - skel.centre(0).x,
                    skel.centre(ankle).y - skel.centre(0).y,
                    skel.centre(hip).z - skel.centre(0).z,
                ),
                reach,
                baps,
            }
        };
        let legs = [
            side("l", [4, 6, 8, 10, 14, 16, 18]),
            side("r", [5, 7, 9, 11, 15, 17, 19]),
        ];
        let sac = joint("sacroiliac");
        let ground = ["l_subtalar", "l_metatarsal", "r_subtalar", "r_metatarsal"]
            .iter()
            .map(|n| skel.centre(joint(n)).y)
            .fold(f64::MAX, f64::min);
        let hip_y = 0.5 * (skel.centre(legs[0].hip).y + skel.centre(legs[1].hip).y);
        Body {
            skel: skel.clone(),
            root_centre: skel.centre(0),
            sacro: skel.bone(sac),
            hip_bone: [skel.bone(legs[0].hip), skel.bone(legs[1].hip)],
            legs,
            ht: hip_y - ground,
        }
    }
}

/// A planted foot: where its ankle is when flat, and its heading.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Footprint {
    ankle: DVec3,
    yaw: f64,
}

/// The pose of a foot: ankle centre and world orientation.
#[derive(Clone, Copy, Debug)]
struct FootPose {
    ankle: DVec3,
    q: DMat3,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Standing,
    Walking,
}

/// The walking engine (a [`Skill`]). `set_speed` and `set_turn` steer it live.
#[derive(Clone, Debug)]
pub struct Walk {
    params: WalkParams,
    body: Body,
    rng: Rng,
    phase: Phase,
    /// Time, s.
    t: f64,
    speed: f64,
    turn: f64,
    heading: f64,
    /// Root ground position (y = 0).
    pos: DVec3,
    /// Step counter; step k swings foot k % 2 (0 left, 1 right).
    k: u64,
    /// Phase within the step, [0, 1).
    s: f64,
    /// Double-support fraction of the current step.
    ds: f64,
    /// Rate of the current step, steps/s.
    rate: f64,
    feet: [Footprint; 2],
    /// Swing of the current step: lift-off pose, landing footprint.
    lift: Option<FootPose>,
    landing: Option<Footprint>,
    /// Per-step random factors (arm swing amplitude).
    jitter: f64,
    /// Subtalar roll of the last solution per leg (for the heel compensation).
    roll: [f64; 2],
    /// The first step after standing: no heel roll or raised heel to continue from.
    from_stand: bool,
}

impl Walk {
    /// A walk on the default body.
    pub fn new(params: WalkParams) -> Result<Walk, SkillError> {
        Walk::on(&Skeleton::hanim(), params)
    }

    /// A walk on `skel`.
    pub fn on(skel: &Skeleton, params: WalkParams) -> Result<Walk, SkillError> {
        params.validate()?;
        let body = Body::new(skel);
        let feet = [0, 1].map(|i| Footprint {
            ankle: body.root_centre + body.legs[i].rest_ankle,
            yaw: 0.0,
        });
        let mut w = Walk {
            rng: Rng::new(params.seed),
            params,
            body,
            phase: Phase::Standing,
            t: 0.0,
            speed: 0.0,
            turn: 0.0,
            heading: 0.0,
            pos: DVec3::ZERO,
            k: 0,
            s: 0.0,
            ds: 0.2,
            rate: 1.0,
            feet,
            lift: None,
            landing: None,
            jitter: 1.0,
            roll: [0.0; 2],
            from_stand: false,
        };
        if params.start_walking && params.speed > 0.0 {
            w.speed = params.speed;
            w.turn = params.turn;
            w.start_walking_steady();
        }
        Ok(w)
    }

    /// Thigh height of the body (m): the `Ht` of the gait relation.
    pub fn thigh_height(&self) -> f64 {
        self.body.ht
    }

    /// Changes the asked speed (m/s, reached with the walk's acceleration).
    pub fn set_speed(&mut self, v: f64) -> Result<(), SkillError> {
        self.params.speed = check("speed", v, 0.0, MAX_SPEED, "[0, 2] m/s")?;
        Ok(())
    }

    /// Changes the turn rate (rad/s).
    pub fn set_turn(&mut self, w: f64) -> Result<(), SkillError> {
        self.params.turn = check("turn", w, -MAX_TURN, MAX_TURN, "[-1.5, 1.5] rad/s")?;
        Ok(())
    }

    /// Current root ground position (m) and heading (rad).
    pub fn root(&self) -> (DVec3, f64) {
        (self.pos, self.heading)
    }

    /// True while standing still with both feet flat.
    pub fn is_standing(&self) -> bool {
        self.phase == Phase::Standing
    }

    fn dir(h: f64) -> DVec3 {
        DVec3::new(h.sin(), 0.0, h.cos())
    }

    fn ry(a: f64) -> DMat3 {
        DMat3::from_rotation_y(a)
    }

    fn step_len(&self, v: f64) -> f64 {
        step_length(v, self.body.ht) * (1.0 - 0.12 * self.params.style.old)
    }

    /// Double-support fraction of a step: shrinks as the walk gets faster.
    fn double_support(v: f64) -> f64 {
        double_support(v)
    }

    fn step_rate(&self, v: f64) -> f64 {
        let l = self.step_len(v);
        if l > 1e-6 {
            (v / l).max(MIN_STEP_RATE)
        } else {
            MIN_STEP_RATE
        }
    }

    /// Places the feet as they are mid-stride at the start of a steady walk: the right foot
    /// just landed half a step ahead, the left half a step behind, about to lift.
    fn start_walking_steady(&mut self) {
        self.phase = Phase::Walking;
        self.k = 0;
        self.s = 0.0;
        self.ds = Self::double_support(self.speed);
        self.rate = self.step_rate(self.speed);
        let half = 0.5 * self.speed / self.rate;
        for (i, off) in [(0usize, -half), (1, half)] {
            let r = self.body.root_centre + self.body.legs[i].walk_ankle;
            self.feet[i] = Footprint {
                ankle: DVec3::new(r.x, r.y, r.z + off),
                yaw: 0.0,
            };
        }
        self.lift = None;
        self.landing = None;
    }

    /// 1 while walking, going to 0 as a stopping walk comes to rest (feet land flat).
    fn stop_fade(&self) -> f64 {
        if self.params.speed == 0.0 {
            (self.speed / 0.3).min(1.0)
        } else {
            1.0
        }
    }

    fn heel_pitch(&self) -> f64 {
        self.stop_fade() * heel_strike_pitch(self.speed) * (1.0 - 0.3 * self.params.style.old)
    }

    fn toe_pitch(&self) -> f64 {
        self.stop_fade() * toe_off_pitch(self.speed) * (1.0 - 0.3 * self.params.style.old)
    }

    /// The pose of a flat foot at `f`, pitched by `pitch` about its toe (> 0, heel up) or its
    /// heel (< 0, toe up).
    fn foot_pose(&self, leg: usize, f: &Footprint, pitch: f64) -> FootPose {
        let g = &self.body.legs[leg];
        let yaw = Self::ry(f.yaw);
        let q = yaw * DMat3::from_rotation_x(pitch);
        let pivot = if pitch >= 0.0 { g.toe } else { g.heel };
        let pivot_world = f.ankle + yaw * pivot;
        FootPose {
            ankle: pivot_world - q * pivot,
            q,
        }
    }

    /// Advances the footstep state machine by `dt`.
    fn advance(&mut self, dt: f64) {
        let target = self.params.speed;
        let dv = self.params.accel * dt;
        self.speed += (target - self.speed).clamp(-dv, dv);
        if self.speed < 1e-9 {
            self.speed = 0.0;
        }
        let turn_target = self.params.turn * (self.speed / 0.4).min(1.0);
        let dw = 2.0 * dt;
        self.turn += (turn_target - self.turn).clamp(-dw, dw);
        self.heading = wrap(self.heading + self.turn * dt);
        self.pos += Self::dir(self.heading) * self.speed * dt;
        self.t += dt;
        match self.phase {
            Phase::Standing => {
                if self.speed > 0.0 {
                    self.phase = Phase::Walking;
                    self.k = 0;
                    self.s = 0.0;
                    self.ds = Self::double_support(self.params.speed);
                    self.rate = self.step_rate(self.params.speed);
                    self.lift = None;
                    self.landing = None;
                    self.from_stand = true;
                }
            }
            Phase::Walking => {
                self.s += self.rate * dt;
                while self.s >= 1.0 {
                    // The swing foot lands.
                    let sw = (self.k % 2) as usize;
                    if let Some(l) = self.landing {
                        self.feet[sw] = l;
                    }
                    self.s -= 1.0;
                    self.k += 1;
                    self.lift = None;
                    self.landing = None;
                    self.from_stand = false;
                    // Speeding up, step at the cadence of the asked speed (short quick steps
                    // first); slowing down, at the cadence of the present one.
                    let v = self.speed.max(self.params.speed);
                    self.rate = self.step_rate(v);
                    self.ds = Self::double_support(v);
                    self.jitter = 1.0 + self.rng.range(-0.06, 0.06);
                    if self.speed == 0.0 && self.params.speed == 0.0 {
                        let other = 1 - sw;
                        // Both feet together: stand once the last step closes the stance.
                        // Close enough: stand rather than shuffle a few centimetres.
                        let closed =
                            self.feet[other].ankle.distance(self.closing_spot(other)) < 0.06;
                        if closed {
                            self.phase = Phase::Standing;
                            self.s = 0.0;
                            break;
                        }
                    }
                }
                if self.phase == Phase::Walking && self.s >= self.ds && self.lift.is_none() {
                    self.plan_swing();
                }
            }
        }
    }

    /// Where foot `leg` goes to stand beside the other foot (stopping).
    fn closing_spot(&self, leg: usize) -> DVec3 {
        let other = 1 - leg;
        let o = self.feet[other];
        let r = Self::ry(o.yaw);
        let (lo, ll) = (
            self.body.legs[other].rest_ankle,
            self.body.legs[leg].rest_ankle,
        );
        let ground_other = o.ankle - r * DVec3::new(lo.x, 0.0, lo.z);
        ground_other + r * DVec3::new(ll.x, 0.0, ll.z)
    }

    /// The root's ground point (world, y = 0) for root displacement `pos`.
    fn ground_root(&self, pos: DVec3) -> DVec3 {
        DVec3::new(
            self.body.root_centre.x + pos.x,
            0.0,
            self.body.root_centre.z + pos.z,
        )
    }

    /// At lift-off: the swinging foot's pose now and its landing footprint.
    fn plan_swing(&mut self) {
        let sw = (self.k % 2) as usize;
        let pitch = self.toe_pitch();
        self.lift = Some(self.foot_pose(sw, &self.feet[sw], pitch));
        let remaining = (1.0 - self.s).max(0.0) / self.rate;
        let h1 = wrap(self.heading + self.turn * remaining);
        // Where the root will be at landing, with the speed it will have then (it changes at
        // most by the acceleration): a walk that speeds up places its feet for the new speed.
        let dv = (self.params.speed - self.speed).clamp(
            -self.params.accel * remaining,
            self.params.accel * remaining,
        );
        let v1 = self.speed + dv;
        let t_ramp = if dv != 0.0 {
            dv.abs() / self.params.accel
        } else {
            0.0
        };
        let dist = 0.5 * (self.speed + v1) * t_ramp + v1 * (remaining - t_ramp);
        let p1 = self.pos + Self::dir(self.heading + 0.5 * self.turn * remaining) * dist;
        let step = v1 / self.rate;
        let r = self.body.legs[sw].walk_ankle;
        let stopping = self.params.speed == 0.0 && self.speed < 0.05;
        let ankle = if stopping {
            self.closing_spot(sw)
        } else {
            self.ground_root(p1) + Self::ry(h1) * DVec3::new(r.x, 0.0, r.z + 0.5 * step)
        };
        self.landing = Some(Footprint {
            ankle: DVec3::new(ankle.x, self.feet[sw].ankle.y, ankle.z),
            yaw: if stopping { self.feet[1 - sw].yaw } else { h1 },
        });
    }

    /// The poses of both feet now.
    fn foot_poses(&self) -> [FootPose; 2] {
        let mut out = [0, 1].map(|i| self.foot_pose(i, &self.feet[i], 0.0));
        if self.phase == Phase::Standing {
            return out;
        }
        let sw = (self.k % 2) as usize;
        let st = 1 - sw;
        let (s, ds) = (self.s, self.ds);
        let (heel, toe) = (self.heel_pitch(), self.toe_pitch());
        // The stance foot: rolls flat off its heel early in the step, raises its heel late.
        let st_pitch = if self.from_stand && s < ds {
            0.0
        } else if s < ds {
            -heel * (1.0 - smoothstep(s / ds))
        } else if s > 0.6 {
            0.5 * toe * smoothstep((s - 0.6) / 0.4)
        } else {
            0.0
        };
        out[st] = self.foot_pose(st, &self.feet[st], st_pitch);
        // The swing foot: toe-off during double support, then the swing.
        if s < ds || self.lift.is_none() {
            let start = if self.from_stand { 0.0 } else { 0.5 * toe };
            let p = start + (toe - start) * smoothstep(s / ds);
            out[sw] = self.foot_pose(sw, &self.feet[sw], p.min(toe));
        } else if let (Some(lift), Some(land)) = (self.lift, self.landing) {
            let u = ((s - ds) / (1.0 - ds)).clamp(0.0, 1.0);
            let land_pose = self.foot_pose(sw, &land, -heel);
            let (e, rise) = swing_profile(u);
            let mut ankle = lift.ankle.lerp(land_pose.ankle, e);
            let clearance = swing_clearance(self.speed) * (1.0 - 0.2 * self.params.style.old);
            ankle.y += clearance * rise;
            let yaw0 = self.feet[sw].yaw;
            let yaw = yaw0 + wrap(land.yaw - yaw0) * e;
            let pitch = toe + (-heel - toe) * smoothstep(u);
            out[sw] = FootPose {
                ankle,
                q: Self::ry(yaw) * DMat3::from_rotation_x(pitch),
            };
        }
        out
    }

    /// The posture now.
    fn posture(&mut self) -> Posture {
        let style = self.params.style;
        let v = self.speed;
        let walking = self.phase == Phase::Walking;
        let theta = std::f64::consts::PI * (self.k as f64 + self.s);
        let gait = if walking { (v / 1.25).min(1.5) } else { 0.0 };
        let mut p = Posture::new();
        // Pelvis (sacroiliac): rotation, list, a slight forward tilt.
        let yaw = 0.07 * gait * theta.cos();
        let list = -0.05 * gait * theta.sin();
        let tilt = 0.03 * gait + 0.08 * style.old;
        let r_sacro = DMat3::from_rotation_x(tilt)
            * DMat3::from_rotation_y(yaw)
            * DMat3::from_rotation_z(list);
        // sacroiliac BAPs compose tilt(1)·torsion(2)·roll(3).
        p.set_rot(bap(1), tilt);
        p.set_rot(bap(2), yaw);
        p.set_rot(bap(3), list);
        // Root: heading and lateral sway toward the stance foot.
        let sway = if walking {
            -0.025 * (1.0 - v / 2.5).max(0.2) * theta.sin()
        } else {
            0.0
        };
        let r_root = Self::ry(self.heading);
        let feet = self.foot_poses();
        let base = self.ground_root(self.pos) + r_root * DVec3::new(sway, 0.0, 0.0);
        let hips_rel = [0, 1].map(|i| r_root * (self.body.sacro + r_sacro * self.body.hip_bone[i]));
        // The highest root the legs reach, and the nominal height.
        let mut y_max = f64::MAX;
        for (i, f) in feet.iter().enumerate() {
            let g = &self.body.legs[i];
            let h = base + hips_rel[i];
            let horiz = DVec3::new(f.ankle.x - h.x, 0.0, f.ankle.z - h.z).length_squared();
            // Short of full reach: near it the knee angle changes without bound for a small move.
            let reach2 = (REACH_USE * g.reach).powi(2);
            let dy = (reach2 - horiz).max(0.0).sqrt();
            y_max = y_max.min(f.ankle.y + dy - hips_rel[i].y);
        }
        let drop = 0.01 * gait + 0.05 * style.old + 0.015 * style.tired;
        let nominal = self.body.root_centre.y - drop;
        let k = 0.02;
        let y = if y_max < f64::MAX {
            let m = nominal.min(y_max);
            m - k * (1.0 + (-(nominal - y_max).abs() / k).exp()).ln()
        } else {
            nominal
        }
        .max(self.body.root_centre.y - 0.3);
        // The root translation travels in whole millimetres (its BAP unit): solve the legs for
        // the root where the frame will put it, or the planted feet would jitter by the rounding.
        let tr =
            ((DVec3::new(base.x, y, base.z) - self.body.root_centre) * 1000.0).round() / 1000.0;
        let root_world = self.body.root_centre + tr;
        p.set(bap(182), tr.x * 1000.0);
        p.set(bap(181), tr.y * 1000.0);
        p.set(bap(183), tr.z * 1000.0);
        p.set_rot(bap(184), self.heading);
        let r_pelvis = r_root * r_sacro;
        for (i, foot) in feet.iter().enumerate() {
            self.solve_leg(&mut p, i, root_world, r_root, r_pelvis, foot, yaw);
        }
        // Old: bent knees are in the reach (lower nominal height); a stoop and short steps.
        // Trunk: counter-rotation, lean, style droop.
        let counter = -1.2 * yaw;
        let lean = 0.02 * gait + 0.10 * style.tired + 0.22 * style.old;
        let spine = super::bend::SPINE;
        let weights = super::bend::weights();
        for (j, &(_, torsion, tilt_bap)) in spine.iter().enumerate() {
            p.add_rot(bap(torsion), counter * weights[j]);
            p.add_rot(bap(tilt_bap), lean * weights[j]);
        }
        // Head: keep the gaze level and forward.
        p.set_rot(bap(49), -counter * 0.8);
        p.set_rot(bap(50), -0.6 * lean + 0.12 * style.tired);
        // Arms: swing opposite the legs; elbows flex more forward.
        let amp = (0.22 * gait * (1.0 - 0.6 * style.tired) * (1.0 - 0.5 * style.old)) * self.jitter;
        for (side, sign) in [(0usize, 1.0), (1, -1.0)] {
            let fwd = sign * amp * theta.cos();
            let (flex, abd, elbow) = if side == 0 {
                (32, 34, 38)
            } else {
                (33, 35, 39)
            };
            p.set_rot(bap(flex), -fwd);
            p.set_rot(bap(abd), if side == 0 { 0.06 } else { -0.06 });
            p.set_rot(bap(elbow), -(0.2 + 0.25 * style.old + 0.6 * fwd.max(0.0)));
        }
        // Shoulders slump when tired.
        for (b, sgn) in [(24u16, -1.0), (25, 1.0)] {
            p.set_rot(bap(b), sgn * 0.05 * style.tired);
        }
        p
    }

    /// Solves leg `i` so that its foot takes pose `f`.
    #[allow(clippy::too_many_arguments)]
    fn solve_leg(
        &mut self,
        p: &mut Posture,
        i: usize,
        root_world: DVec3,
        r_root: DMat3,
        r_pelvis: DMat3,
        f: &FootPose,
        pelvis_yaw: f64,
    ) {
        let g = self.body.legs[i];
        let hip = root_world + r_root * self.body.sacro + r_pelvis * self.body.hip_bone[i];
        let foot_yaw = f.q.col(2).x.atan2(f.q.col(2).z);
        let twist = wrap(foot_yaw - self.heading - pelvis_yaw);
        let mut roll = self.roll[i];
        let mut sol = None;
        for _ in 0..3 {
            let comp = f.q * (g.heel - DMat3::from_rotation_z(-roll) * g.heel);
            let target = r_pelvis.transpose() * (f.ankle + comp - hip);
            let s = solve_two_bone(g.thigh, g.shank, target, twist, true, KNEE_MIN_BEND);
            let r_knee = r_pelvis * s.root_rotation() * DMat3::from_rotation_x(s.hinge);
            let (ax, ay, az) = euler_xyz(&(r_knee.transpose() * f.q));
            roll = az;
            sol = Some((s, ax, ay, az));
        }
        self.roll[i] = roll;
        if let Some((s, ax, ay, az)) = sol {
            let b = g.baps;
            p.set_rot(bap(b[0]), s.flexion);
            p.set_rot(bap(b[1]), s.abduct);
            p.set_rot(bap(b[2]), s.twist);
            p.set_rot(bap(b[3]), s.hinge);
            p.set_rot(bap(b[4]), ax);
            p.set_rot(bap(b[5]), ay);
            p.set_rot(bap(b[6]), az);
        }
    }

    /// The skeleton the walk is computed on.
    pub fn skeleton(&self) -> &Skeleton {
        &self.body.skel
    }
}

impl Skill for Walk {
    fn step(&mut self, dt: f64) -> Posture {
        if dt > 0.0 && dt.is_finite() {
            self.advance(dt);
        }
        self.posture()
    }
}
