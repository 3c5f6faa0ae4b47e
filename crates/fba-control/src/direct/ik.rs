//! Full-body inverse kinematics on the H-Anim skeleton: calibrated tracker goals in, BAP values
//! out.
//!
//! Direct control needs the joint angles that put the tracked segments where the sensors say,
//! with plausible values for everything between them. The solver works top down, one part of
//! the body at a time, each part seeded in closed form and then polished by a small damped
//! Gauss–Newton (Levenberg–Marquardt) solve over that part's BAPs alone:
//!
//! 1. **Root** from the pelvis tracker (orientation and translation in closed form); without it,
//!    estimated from the head: upright, facing where the head faces, hanging below it.
//! 2. **Spine and head**: the turn from the pelvis to the head is spread over the vertebrae of
//!    [`IkOptions::spine`] by fixed fractions (the seed), then the vertebrae bend just enough,
//!    staying near the seed, to put the skull base exactly on the head tracker; the skull base
//!    takes the head's orientation.
//! 3. **Arms and legs**: analytic two-bone IK ([`two_bone`]) places the elbow or knee in the
//!    plane of the limb's root, its target and a pole hint — from an elbow or knee tracker when
//!    there is one, else from the hand's or foot's orientation (a knee points where the foot
//!    points, an elbow away from the thumb). The shoulder (or hip), elbow (knee) and wrist
//!    (ankle) are then solved together for the end's position and orientation, the pole pulling
//!    weakly on the middle joint and the twists pulled weakly toward zero: the one redundant
//!    degree of a limb (the swivel) is settled by the hint, not by chance. An untracked foot
//!    stands on the ground below its hip, facing the pelvis' heading; an untracked hand hangs.
//! 4. **Temporal coherence** of each limb ([`Ik::solve`] keeps the previous frame's answer):
//!    the seed of step 3 knows nothing of the previous frame, and near a straight limb, or
//!    where the goals cannot all be met, the same goals have several nearly equal solutions
//!    (the twist at the hip or at the ankle, the elbow swung to one side or the other). Solved
//!    afresh, the answer hopped between them — angle BAPs jumping by more than 0.3 rad in a
//!    frame where the motion was smooth, twists no joint centre shows but a mesh does. So the
//!    previous answer is also solved toward the same goals, the tracked ones weighted higher,
//!    pulled toward itself (`TEMPORAL_WEIGHT`), and kept unless the fresh solution, its
//!    change priced at the same weight, is cheaper; a switch is spread over frames of at most
//!    `MAX_SWITCH_STEP` per BAP where the goals can be met on the way. Where the held
//!    solution cannot meet the tracked goals (`REACH_TOLERANCE`) the goals decide and the
//!    fresh solution is taken whole: exact readings stay exact, and such a frame can still
//!    jump.
//!
//! Every BAP the solver sets is kept inside [`limit`] (the hinges cannot bend backwards) by
//! projection after each step, so a target out of reach stretches the limb toward it instead of
//! breaking a joint. Angles are BAP units (1e-5 rad), composed as [`fba_body::pose`] does.

use super::tracker::{NUM_ROLES, Role};
use fba_body::axes::{Motion, motion};
use fba_body::linalg::solve_dense;
use fba_body::pose::{RAD_PER_UNIT, local_rotation_with};
use fba_body::skeleton::{self, JointId, NUM_JOINTS, Skeleton, default_joints, joint_index};
use fba_core::{BapFrame, BapId, BapMask, NUM_BAPS};
use glam::{DMat3, DQuat, DVec3};

/// BAP values by BAP index (0 unused), BAP units, unquantised.
pub type Values = [f64; NUM_BAPS + 1];

/// Where one tracked joint should be: its centre and its frame's world rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointGoal {
    /// Centre, metres, world frame.
    pub position: DVec3,
    /// World rotation of the joint's frame.
    pub rotation: DMat3,
}

/// The goals of one frame, by tracker role ([`Role::index`]).
pub type Goals = [Option<JointGoal>; NUM_ROLES];

/// The result of [`two_bone`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBone {
    /// The middle joint (elbow, knee).
    pub mid: DVec3,
    /// Where the end lands: the target when reachable, else the nearest point of the reach.
    pub end: DVec3,
    /// True when the target was within reach.
    pub reached: bool,
}

/// Analytic two-bone IK: segments of lengths `l1` (root to middle) and `l2` (middle to end)
/// from `root` toward `target`, the middle joint in the plane of root, target and `pole`, on the
/// pole's side. A target farther than `l1 + l2` (or nearer than `|l1 − l2|`) is clamped to the
/// reachable shell along the same direction.
pub fn two_bone(root: DVec3, l1: f64, l2: f64, target: DVec3, pole: DVec3) -> TwoBone {
    let to = target - root;
    let d_raw = to.length();
    let dir = if d_raw > 1e-12 {
        to / d_raw
    } else {
        DVec3::NEG_Y
    };
    let lo = (l1 - l2).abs() + 1e-9;
    let hi = (l1 + l2) - 1e-9;
    let d = d_raw.clamp(lo.min(hi), hi.max(lo));
    let reached = (d - d_raw).abs() < 1e-9;
    // The pole's direction perpendicular to the root–target line.
    let mut bend = pole - root;
    bend -= dir * bend.dot(dir);
    if bend.length() < 1e-9 {
        bend = dir.any_orthonormal_vector();
    }
    let bend = bend.normalize();
    // Law of cosines: distance of the middle joint along the line, and off it.
    let a = ((l1 * l1 - l2 * l2 + d * d) / (2.0 * d)).clamp(-l1, l1);
    let h = (l1 * l1 - a * a).max(0.0).sqrt();
    TwoBone {
        mid: root + dir * a + bend * h,
        end: root + dir * d,
        reached,
    }
}

/// The range the solver keeps a BAP in, BAP units; `None`: unlimited. Generous human ranges;
/// the hinges (knee, elbow) do not bend backwards beyond a few degrees past what the shared
/// captures show.
pub fn limit(b: BapId) -> Option<(f64, f64)> {
    let n = b.info().name;
    let deg = |lo: f64, hi: f64| {
        Some((
            lo.to_radians() / RAD_PER_UNIT,
            hi.to_radians() / RAD_PER_UNIT,
        ))
    };
    let body = n.trim_start_matches("l_").trim_start_matches("r_");
    match body {
        "knee_flexion" => deg(-165.0, 30.0),
        "knee_twisting" => deg(-60.0, 60.0),
        "elbow_flexion" => deg(-20.0, 165.0),
        "elbow_twisting" => deg(-120.0, 120.0),
        "ankle_flexion" => deg(-110.0, 70.0),
        "ankle_twisting" => deg(-70.0, 70.0),
        "wrist_flexion" => deg(-100.0, 100.0),
        "wrist_pivot" => deg(-70.0, 70.0),
        "wrist_twisting" => deg(-100.0, 100.0),
        "hip_flexion" => deg(-70.0, 160.0),
        "hip_abduct" | "hip_twisting" => deg(-100.0, 100.0),
        "sternoclavicular_abduct" | "sternoclavicular_rotate" => deg(-50.0, 50.0),
        "acromioclavicular_abduct" | "acromioclavicular_rotate" => deg(-50.0, 50.0),
        _ if n.starts_with("skullbase") => deg(-100.0, 100.0),
        _ if n.starts_with("vl") || n.starts_with("vt") || n.starts_with("vc") => deg(-80.0, 80.0),
        _ => None,
    }
}

/// The rotation BAPs of joint `j`, in composition order.
pub fn rotation_baps(j: JointId) -> Vec<BapId> {
    default_joints()[j]
        .baps
        .iter()
        .filter_map(|&b| BapId::new(b))
        .filter(|b| matches!(motion(*b), Motion::Rotation(_)))
        .collect()
}

fn axis_of(b: BapId) -> DVec3 {
    match motion(b) {
        Motion::Rotation(a) => a,
        _ => DVec3::ZERO,
    }
}

fn el(m: &DMat3, r: usize, c: usize) -> f64 {
    m.col(c)[r]
}

/// Closed-form angles (radians) about three distinct signed coordinate axes whose product
/// `R(a₀,θ₀)·R(a₁,θ₁)·R(a₂,θ₂)` is `target`; `None` when the axes are not such a triple.
pub fn euler_angles(axes: [DVec3; 3], target: &DMat3) -> Option<[f64; 3]> {
    let idx = |a: DVec3| -> Option<(usize, f64)> {
        let k = (0..3).find(|&k| a[k].abs() > 0.999)?;
        Some((k, a[k].signum()))
    };
    let (i, s0) = idx(axes[0])?;
    let (j, s1) = idx(axes[1])?;
    let (k, s2) = idx(axes[2])?;
    if i == j || j == k || i == k {
        return None;
    }
    let p = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let b = (p * el(target, i, k)).clamp(-1.0, 1.0).asin();
    let (a, c) = if (1.0 - (p * el(target, i, k)).abs()) < 1e-12 {
        // Gimbal lock: put the whole turn on the first axis.
        let a = (p * el(target, k, j)).atan2(el(target, j, j));
        (a, 0.0)
    } else {
        (
            (-p * el(target, j, k)).atan2(el(target, k, k)),
            (-p * el(target, i, j)).atan2(el(target, i, i)),
        )
    };
    Some([a * s0, b * s1, c * s2])
}

fn compose(axes: &[DVec3], th: &[f64]) -> DMat3 {
    axes.iter().zip(th).fold(DMat3::IDENTITY, |m, (a, t)| {
        m * DMat3::from_axis_angle(*a, *t)
    })
}

/// Angles (radians) about `axes` whose product is nearest `target` (Frobenius), from `init`:
/// closed form for three axes, damped Gauss–Newton for fewer.
pub fn fit_angles(axes: &[DVec3], target: &DMat3, init: &[f64]) -> Vec<f64> {
    if let [a, b, c] = axes
        && let Some(th) = euler_angles([*a, *b, *c], target)
    {
        // Of the two equivalent triples, the one nearer the start.
        let alt = [
            th[0] + std::f64::consts::PI,
            std::f64::consts::PI - th[1],
            th[2] + std::f64::consts::PI,
        ];
        let wrap = |x: f64| {
            (x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        let near = |t: &[f64; 3]| -> (f64, [f64; 3]) {
            let mut o = [0.0; 3];
            let mut d = 0.0;
            for k in 0..3 {
                let i0 = init.get(k).copied().unwrap_or(0.0);
                o[k] = i0 + wrap(t[k] - i0);
                d += (o[k] - i0).powi(2);
            }
            (d, o)
        };
        let (da, oa) = near(&th);
        let (db, ob) = near(&alt.map(wrap));
        return if da <= db { oa.to_vec() } else { ob.to_vec() };
    }
    let n = axes.len();
    let mut th: Vec<f64> = (0..n)
        .map(|k| init.get(k).copied().unwrap_or(0.0))
        .collect();
    let cost = |th: &[f64]| {
        let d = compose(axes, th) - *target;
        d.x_axis.length_squared() + d.y_axis.length_squared() + d.z_axis.length_squared()
    };
    let mut c = cost(&th);
    let mut mu = 1e-6;
    for _ in 0..40 {
        let res = (compose(axes, &th) - *target).to_cols_array();
        let mut jac = vec![[0.0; 9]; n];
        for (k, col) in jac.iter_mut().enumerate() {
            let mut t2 = th.clone();
            t2[k] += 1e-7;
            let r2 = (compose(axes, &t2) - *target).to_cols_array();
            for e in 0..9 {
                col[e] = (r2[e] - res[e]) / 1e-7;
            }
        }
        let mut a = vec![0.0; n * n];
        let mut g = vec![0.0; n];
        for i in 0..n {
            for k in 0..n {
                a[i * n + k] = (0..9).map(|e| jac[i][e] * jac[k][e]).sum();
            }
            a[i * n + i] += mu;
            g[i] = -(0..9).map(|e| jac[i][e] * res[e]).sum::<f64>();
        }
        let Some(d) = solve_dense(a, g, n) else { break };
        let cand: Vec<f64> = th.iter().zip(&d).map(|(t, d)| t + d).collect();
        let cc = cost(&cand);
        if cc < c {
            let done = c - cc < 1e-24;
            th = cand;
            c = cc;
            mu = (mu * 0.3).max(1e-12);
            if done {
                break;
            }
        } else {
            mu *= 10.0;
            if mu > 1e4 {
                break;
            }
        }
    }
    th
}

/// The shortest rotation turning direction `u` onto `v`.
pub fn shortest_turn(u: DVec3, v: DVec3) -> DMat3 {
    let (u, v) = (u.normalize_or_zero(), v.normalize_or_zero());
    if u == DVec3::ZERO || v == DVec3::ZERO {
        return DMat3::IDENTITY;
    }
    DMat3::from_quat(DQuat::from_rotation_arc(u, v))
}

/// How the solver is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct IkOptions {
    /// The vertebrae that bend, bottom up (each with its three BAPs); the others stay in the
    /// default posture. Default: `vl1`, `vt6`, `vc4` (a lumbar, a thoracic and a cervical joint,
    /// where a 22-joint capture rig's spine, chest and neck map).
    pub spine: Vec<JointId>,
    /// Fraction of the pelvis-to-head turn each vertebra of [`Self::spine`] takes in the seed;
    /// the skull base takes the rest.
    pub spine_share: Vec<f64>,
    /// Let the sternoclavicular joints help the arms reach (pulled toward rest).
    pub clavicles: bool,
    /// Height of the ground, metres, for untracked feet.
    pub ground_y: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            spine: ["vl1", "vt6", "vc4"]
                .iter()
                .filter_map(|n| joint_index(n))
                .collect(),
            spine_share: vec![0.3, 0.35, 0.25],
            clavicles: true,
            ground_y: 0.0,
        }
    }
}

impl IkOptions {
    /// The default options, with the spine bent over the vertebrae among `joints` (a source
    /// rig's mapped joints, so the avatar bends where the performer's rig does); the default
    /// spine when none of them is a vertebra.
    pub fn with_spine_of(joints: &[JointId]) -> IkOptions {
        let spine: Vec<JointId> = joints
            .iter()
            .copied()
            .filter(|&j| {
                let n = default_joints()[j].name;
                n.starts_with("vl") || n.starts_with("vt") || n.starts_with("vc")
            })
            .collect();
        let d = IkOptions::default();
        IkOptions {
            spine: if spine.is_empty() {
                d.spine.clone()
            } else {
                spine
            },
            ..d
        }
    }
}

/// One goal of a part's solve.
#[derive(Clone, Copy, Debug)]
enum Goal {
    Position(JointId, DVec3, f64),
    Rotation(JointId, DMat3, f64),
}

/// The solver, with the current values (the last frame's answer).
#[derive(Clone, Debug)]
pub struct Ik {
    skel: Skeleton,
    opts: IkOptions,
    v: Box<Values>,
    /// The previous frame's answer: the warm start of each limb's second candidate.
    prev: Box<Values>,
    /// Tracker roles that had a goal in the previous frame (all false before the first).
    prev_goals: [bool; NUM_ROLES],
    /// A frame has been solved (there is a previous answer).
    solved: bool,
    rot: Vec<DMat3>,
    pos: Vec<DVec3>,
    driven: BapMask,
    j: Joints,
}

/// Joint indices the solver uses.
#[derive(Clone, Copy, Debug)]
struct Joints {
    skull: JointId,
    sides: [Side; 2],
}

#[derive(Clone, Copy, Debug)]
struct Side {
    hand: Role,
    foot: Role,
    elbow_role: Role,
    knee_role: Role,
    clav: JointId,
    shoulder: JointId,
    elbow: JointId,
    wrist: JointId,
    hip: JointId,
    knee: JointId,
    ankle: JointId,
}

fn j(name: &str) -> JointId {
    joint_index(name).expect("H-Anim joint")
}

impl Ik {
    /// A solver for `skel`.
    pub fn new(skel: Skeleton, opts: IkOptions) -> Ik {
        let side = |p: &str, l: bool| Side {
            hand: if l { Role::LeftHand } else { Role::RightHand },
            foot: if l { Role::LeftFoot } else { Role::RightFoot },
            elbow_role: if l { Role::LeftElbow } else { Role::RightElbow },
            knee_role: if l { Role::LeftKnee } else { Role::RightKnee },
            clav: j(&format!("{p}_sternoclavicular")),
            shoulder: j(&format!("{p}_shoulder")),
            elbow: j(&format!("{p}_elbow")),
            wrist: j(&format!("{p}_wrist")),
            hip: j(&format!("{p}_hip")),
            knee: j(&format!("{p}_knee")),
            ankle: j(&format!("{p}_ankle")),
        };
        let joints = Joints {
            skull: j("skullbase"),
            sides: [side("l", true), side("r", false)],
        };
        let mut driven = BapMask::empty();
        let mut add = |jj: JointId| {
            for b in rotation_baps(jj) {
                driven.insert(b);
            }
        };
        add(0);
        for &s in &opts.spine {
            add(s);
        }
        add(joints.skull);
        for s in joints.sides {
            if opts.clavicles {
                add(s.clav);
            }
            for jj in [s.shoulder, s.elbow, s.wrist, s.hip, s.knee, s.ankle] {
                add(jj);
            }
        }
        for i in [181u16, 182, 183] {
            driven.insert(BapId::new(i).expect("root translation"));
        }
        let mut ik = Ik {
            skel,
            opts,
            v: Box::new([0.0; NUM_BAPS + 1]),
            prev: Box::new([0.0; NUM_BAPS + 1]),
            prev_goals: [false; NUM_ROLES],
            solved: false,
            rot: vec![DMat3::IDENTITY; NUM_JOINTS],
            pos: vec![DVec3::ZERO; NUM_JOINTS],
            driven,
            j: joints,
        };
        ik.fk_all();
        ik
    }

    /// The skeleton solved on.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skel
    }

    /// The BAPs the solver sets.
    pub fn driven(&self) -> &BapMask {
        &self.driven
    }

    /// The current values.
    pub fn values(&self) -> &Values {
        &self.v
    }

    /// World positions of the joints for the current values.
    pub fn positions(&self) -> &[DVec3] {
        &self.pos
    }

    /// World rotations of the joints for the current values.
    pub fn rotations(&self) -> &[DMat3] {
        &self.rot
    }

    /// The current values as a frame numbered `number`: every driven BAP, rounded.
    pub fn frame(&self, number: u32) -> BapFrame {
        let mut f = BapFrame::new(number);
        for b in self.driven.iter() {
            let x = self.v[b.index() as usize];
            f.set(b, x.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32);
        }
        f
    }

    fn eval(&mut self, jj: JointId) {
        eval_joint(&self.skel, jj, &self.v, &mut self.rot, &mut self.pos);
    }

    fn fk_all(&mut self) {
        for jj in 0..NUM_JOINTS {
            self.eval(jj);
        }
    }

    fn set_local(&mut self, jj: JointId, local: &DMat3) {
        let baps = rotation_baps(jj);
        let axes: Vec<DVec3> = baps.iter().map(|&b| axis_of(b)).collect();
        let init: Vec<f64> = baps
            .iter()
            .map(|b| self.v[b.index() as usize] * RAD_PER_UNIT)
            .collect();
        let th = fit_angles(&axes, local, &init);
        for (b, t) in baps.iter().zip(th) {
            self.v[b.index() as usize] = clamp_bap(*b, t / RAD_PER_UNIT);
        }
    }

    /// Solves one frame. Roles without a goal fall back as the module docs say.
    pub fn solve(&mut self, goals: &Goals) -> &Values {
        self.prev.copy_from_slice(&self.v[..]);
        let head = goals[Role::Head.index()];
        // 1. Root.
        let root_goal = goals[Role::Pelvis.index()].or_else(|| {
            head.map(|h| {
                let yaw = heading(&h.rotation);
                let r = DMat3::from_rotation_y(yaw);
                let rest = self.skel.centre(self.j.skull) - self.skel.centre(0);
                let mut p = h.position - r * rest;
                p.y = p.y.min(self.skel.centre(0).y);
                JointGoal {
                    position: p,
                    rotation: r,
                }
            })
        });
        if let Some(g) = root_goal {
            self.set_local(0, &g.rotation);
            let t = g.position - self.skel.centre(0);
            self.v[182] = t.x * 1e3;
            self.v[181] = t.y * 1e3;
            self.v[183] = t.z * 1e3;
        }
        for b in rotation_baps(1) {
            self.v[b.index() as usize] = 0.0;
        }
        self.fk_all();
        // 2. Spine and head.
        if let Some(h) = head {
            self.solve_spine(&h, goals[Role::Chest.index()]);
        }
        self.fk_all();
        // 3. Arms and legs.
        for s in self.j.sides {
            self.solve_arm(&s, goals);
        }
        let yaw = heading(&self.rot[0]);
        for s in self.j.sides {
            self.solve_leg(&s, goals, yaw);
        }
        self.fk_all();
        self.prev_goals = goals.map(|g| g.is_some());
        self.solved = true;
        &self.v
    }

    fn solve_spine(&mut self, h: &JointGoal, chest: Option<JointGoal>) {
        let spine = self.opts.spine.clone();
        let skull = self.j.skull;
        let base = skeleton::parent(spine.first().copied().unwrap_or(skull)).unwrap_or(0);
        let rel = DQuat::from_mat3(&(self.rot[base].transpose() * h.rotation)).normalize();
        // Seed: fixed shares of the whole turn per vertebra.
        for (k, &s) in spine.iter().enumerate() {
            let w = self.opts.spine_share.get(k).copied().unwrap_or(0.0);
            let local = DMat3::from_quat(DQuat::IDENTITY.slerp(rel, w));
            self.set_local(s, &local);
        }
        self.fk_all();
        let world_parent = self.rot[skeleton::parent(skull).unwrap_or(0)];
        self.set_local(skull, &(world_parent.transpose() * h.rotation));
        let mut unknowns: Vec<BapId> = spine.iter().flat_map(|&s| rotation_baps(s)).collect();
        let seed: Vec<(BapId, f64, f64)> = unknowns
            .iter()
            .map(|&b| (b, self.v[b.index() as usize], 0.02))
            .collect();
        unknowns.extend(rotation_baps(skull));
        let mut goals = vec![
            Goal::Position(skull, h.position, 1.0),
            Goal::Rotation(skull, h.rotation, 0.3),
        ];
        if let Some(c) = chest {
            let cj = joint_index(Role::Chest.joint_name())
                .filter(|cj| spine.contains(cj))
                .or_else(|| spine.get(spine.len().saturating_sub(2)).copied());
            if let Some(cj) = cj {
                goals.push(Goal::Rotation(cj, c.rotation, 0.3));
            }
        }
        self.refine_settled(&unknowns, &goals, &seed, 30);
    }

    fn solve_arm(&mut self, s: &Side, goals: &Goals) {
        let Some(hand) = goals[s.hand.index()] else {
            for jj in [s.shoulder, s.elbow, s.wrist] {
                for b in rotation_baps(jj) {
                    self.v[b.index() as usize] = 0.0;
                }
            }
            if self.opts.clavicles {
                for b in rotation_baps(s.clav) {
                    self.v[b.index() as usize] = 0.0;
                }
            }
            self.fk_all();
            return;
        };
        let elbow_goal = goals[s.elbow_role.index()];
        // Pole: an elbow tracker, else away from the thumb (the hand's −Z), a little down.
        let shoulder = self.pos[s.shoulder];
        let pole = match elbow_goal {
            Some(e) => e.position,
            None => {
                let away = hand.rotation * DVec3::NEG_Z;
                (shoulder + hand.position) * 0.5 + (away + DVec3::NEG_Y * 0.3) * 0.5
            }
        };
        let mut unknowns = Vec::new();
        let mut priors = Vec::new();
        if self.opts.clavicles {
            for b in rotation_baps(s.clav) {
                self.v[b.index() as usize] = 0.0;
                unknowns.push(b);
                priors.push((b, 0.0, 0.15));
            }
        }
        self.limb(
            [s.shoulder, s.elbow, s.wrist],
            &hand,
            (
                pole,
                if elbow_goal.is_some() {
                    MID_TRACKER_WEIGHT
                } else {
                    POLE_WEIGHT
                },
            ),
            unknowns,
            priors,
            self.solved && self.prev_goals[s.hand.index()],
        );
    }

    fn solve_leg(&mut self, s: &Side, goals: &Goals, yaw: f64) {
        let foot = goals[s.foot.index()].unwrap_or_else(|| {
            // Standing: below the hip's rest offset from the root, on the ground.
            let r = DMat3::from_rotation_y(yaw);
            let rest = self.skel.centre(s.ankle) - self.skel.centre(0);
            let mut p = self.pos[0] + r * rest;
            p.y = self.opts.ground_y + self.skel.centre(s.ankle).y;
            JointGoal {
                position: p,
                rotation: r,
            }
        });
        let knee_goal = goals[s.knee_role.index()];
        let hip = self.pos[s.hip];
        let pole = match knee_goal {
            Some(k) => k.position,
            None => {
                // The knee's hinge is about the foot's left–right axis (the ankle twists
                // little): the knee lies in the plane across it, bending forward.
                let d = foot.position - hip;
                let hinge = foot.rotation * DVec3::X;
                let fwd = d.cross(hinge);
                let fwd = if fwd.length() > 1e-6 * d.length().max(1e-9) {
                    fwd.normalize()
                } else {
                    foot.rotation * DVec3::Z
                };
                (hip + foot.position) * 0.5 + fwd * 0.5
            }
        };
        self.limb(
            [s.hip, s.knee, s.ankle],
            &foot,
            (
                pole,
                if knee_goal.is_some() {
                    MID_TRACKER_WEIGHT
                } else {
                    POLE_WEIGHT
                },
            ),
            Vec::new(),
            Vec::new(),
            self.solved,
        );
    }

    /// A limb `[upper, middle, end]`: analytic seed, then the joint solve, the middle joint
    /// pulled toward the pole's side by `(pole, weight)`; `coherent` (there is a previous
    /// answer for this limb): then [`Self::cohere`].
    fn limb(
        &mut self,
        [u, m, e]: [JointId; 3],
        goal: &JointGoal,
        (pole, pole_weight): (DVec3, f64),
        mut unknowns: Vec<BapId>,
        mut priors: Vec<(BapId, f64, f64)>,
        coherent: bool,
    ) {
        for jj in [u, m, e] {
            for b in rotation_baps(jj) {
                self.v[b.index() as usize] = 0.0;
            }
        }
        self.fk_all();
        let l1 = self.skel.bone(m).length();
        let l2 = self.skel.bone(e).length();
        let tb = two_bone(self.pos[u], l1, l2, goal.position, pole);
        // Seed: aim the upper bone at the middle joint, then the middle at the end, then the
        // end takes the goal's orientation.
        self.aim(u, m, tb.mid);
        self.aim(m, e, tb.end);
        let pr = self.rot[skeleton::parent(e).expect("limb end has a parent")];
        self.set_local(e, &(pr.transpose() * goal.rotation));
        for jj in [u, m, e] {
            unknowns.extend(rotation_baps(jj));
        }
        for jj in [m, e] {
            for b in rotation_baps(jj) {
                let w = prior_weight(b);
                if w > 0.0 {
                    priors.push((b, 0.0, w));
                }
            }
        }
        let goals = [
            Goal::Position(e, goal.position, 1.0),
            Goal::Rotation(e, goal.rotation, 0.3),
            Goal::Position(m, tb.mid, pole_weight),
        ];
        let fresh_cost = self.refine_once(&unknowns, &goals, &priors, 30);
        if coherent {
            self.cohere(&unknowns, &goals, &priors, fresh_cost);
        }
    }

    /// Keeps a limb temporally coherent. The fresh solution (in the values, of goal cost
    /// `fresh_cost`) came from a seed that knows nothing of the previous frame; near a
    /// straight limb, or where the goals cannot all be met, the optimum of the same goals can
    /// sit in another solution family from one frame to the next (the twist moved from the
    /// hip to the ankle, the elbow swung to the other side). So the previous frame's answer is
    /// also solved toward the same goals, the tracked ones [`FIRM`]er, pulled toward itself
    /// by [`TEMPORAL_WEIGHT`]: what the trackers fix is met, what they leave open stays put.
    /// It is kept unless the fresh solution, its change from the previous frame priced at the
    /// same weight, costs less. A switch to the fresh solution moves no BAP more than
    /// [`MAX_SWITCH_STEP`] in one frame when the goals can be met part of the way there;
    /// when the held solution misses a tracked position by more than [`REACH_TOLERANCE`]
    /// beyond the fresh one and no partial step meets them, the goals decide: the fresh
    /// solution is taken whole (no lag where the goal is plain).
    fn cohere(
        &mut self,
        unknowns: &[BapId],
        goals: &[Goal],
        priors: &[(BapId, f64, f64)],
        fresh_cost: f64,
    ) {
        let at = |b: &BapId| b.index() as usize;
        let fresh: Vec<f64> = unknowns.iter().map(|b| self.v[at(b)]).collect();
        let prev: Vec<f64> = unknowns.iter().map(|b| self.prev[at(b)]).collect();
        let fresh_miss = self.miss(goals);
        let firm: Vec<Goal> = goals
            .iter()
            .map(|g| match *g {
                Goal::Position(j, t, w) if w >= MID_TRACKER_WEIGHT => {
                    Goal::Position(j, t, w * FIRM)
                }
                Goal::Rotation(j, t, w) => Goal::Rotation(j, t, w * FIRM),
                g => g,
            })
            .collect();
        let price = |v: &[f64]| -> f64 {
            v.iter()
                .zip(&prev)
                .map(|(x, p)| ((x - p) * RAD_PER_UNIT * TEMPORAL_WEIGHT).powi(2))
                .sum()
        };
        // The held candidate.
        let mut held = priors.to_vec();
        for (b, p) in unknowns.iter().zip(&prev) {
            self.v[at(b)] = *p;
            held.push((*b, *p, TEMPORAL_WEIGHT));
        }
        self.fk_all();
        self.refine_once(unknowns, &firm, &held, 30);
        let kept: Vec<f64> = unknowns.iter().map(|b| self.v[at(b)]).collect();
        // Its cost on the fresh solve's terms (no iterations: evaluation only).
        let held_cost = self.refine_once(unknowns, goals, priors, 0) + price(&kept);
        let held_misses = self.miss(goals) > fresh_miss + REACH_TOLERANCE;
        if !held_misses && held_cost <= fresh_cost + price(&fresh) {
            return;
        }
        // Toward the fresh solution.
        let step = fresh
            .iter()
            .zip(&prev)
            .map(|(x, p)| (x - p).abs())
            .fold(0.0, f64::max)
            * RAD_PER_UNIT;
        if step > MAX_SWITCH_STEP {
            let f = MAX_SWITCH_STEP / step;
            let mut toward = priors.to_vec();
            for ((b, x), p) in unknowns.iter().zip(&fresh).zip(&prev) {
                let y = clamp_bap(*b, p + (x - p) * f);
                self.v[at(b)] = y;
                toward.push((*b, y, TEMPORAL_WEIGHT));
            }
            self.fk_all();
            // Part of the way there, the goals met again from that point.
            self.refine_once(unknowns, &firm, &toward, 30);
            if self.miss(goals) <= fresh_miss + REACH_TOLERANCE {
                return;
            }
        }
        for (b, x) in unknowns.iter().zip(&fresh) {
            self.v[at(b)] = *x;
        }
        self.fk_all();
    }

    /// How far the current pose is from the tracked positions among `goals` (the limb's end,
    /// a middle-joint tracker; not the pole's hint), metres: the largest miss.
    fn miss(&self, goals: &[Goal]) -> f64 {
        goals
            .iter()
            .filter_map(|g| match *g {
                Goal::Position(j, t, w) if w >= MID_TRACKER_WEIGHT => {
                    Some((self.pos[j] - t).length())
                }
                _ => None,
            })
            .fold(0.0, f64::max)
    }

    /// Turns joint `jj` (its own BAPs) so that the bone to its child `child` points at `target`.
    fn aim(&mut self, jj: JointId, child: JointId, target: DVec3) {
        self.fk_all();
        let cur = self.pos[child] - self.pos[jj];
        let want = target - self.pos[jj];
        let turn = shortest_turn(cur, want);
        let pr = skeleton::parent(jj)
            .map(|p| self.rot[p])
            .unwrap_or(DMat3::IDENTITY);
        let local = pr.transpose() * turn * self.rot[jj];
        self.set_local(jj, &local);
        self.fk_all();
    }

    /// [`Self::refine_once`], then again with the priors re-centred on the answer and a
    /// thousand times weaker, so that a prior settles the free degrees without holding a
    /// reachable goal off by its pull.
    fn refine_settled(
        &mut self,
        unknowns: &[BapId],
        goals: &[Goal],
        priors: &[(BapId, f64, f64)],
        iters: usize,
    ) {
        self.refine_once(unknowns, goals, priors, iters);
        let settled: Vec<(BapId, f64, f64)> = unknowns
            .iter()
            .map(|&b| {
                let w = priors.iter().find(|p| p.0 == b).map(|p| p.2).unwrap_or(0.0);
                (b, self.v[b.index() as usize], (w * 1e-3).max(1e-6))
            })
            .collect();
        self.refine_once(unknowns, goals, &settled, iters);
    }

    /// Damped Gauss–Newton over `unknowns` toward `goals`, with `(bap, value, weight per rad)`
    /// priors; values kept within [`limit`].
    fn refine_once(
        &mut self,
        unknowns: &[BapId],
        goals: &[Goal],
        priors: &[(BapId, f64, f64)],
        iters: usize,
    ) -> f64 {
        let n = unknowns.len();
        if n == 0 {
            return 0.0;
        }
        let joints_of: Vec<JointId> = unknowns
            .iter()
            .filter_map(|b| skeleton::joint_of(*b))
            .collect();
        let goal_joints: Vec<JointId> = goals
            .iter()
            .map(|g| match g {
                Goal::Position(j, ..) | Goal::Rotation(j, ..) => *j,
            })
            .collect();
        let eval: Vec<JointId> = (0..NUM_JOINTS)
            .filter(|&x| {
                joints_of
                    .iter()
                    .any(|&a| skeleton::is_ancestor_or_self(a, x))
                    && goal_joints
                        .iter()
                        .any(|&g| skeleton::is_ancestor_or_self(x, g))
            })
            .collect();
        let residual = |v: &Values, rot: &[DMat3], pos: &[DVec3], out: &mut Vec<f64>| {
            out.clear();
            for g in goals {
                match *g {
                    Goal::Position(j, t, w) => out.extend(((pos[j] - t) * w).to_array()),
                    Goal::Rotation(j, t, w) => out.extend(
                        ((rot[j] - t) * (w * std::f64::consts::FRAC_1_SQRT_2)).to_cols_array(),
                    ),
                }
            }
            for &(b, t, w) in priors {
                out.push((v[b.index() as usize] - t) * RAD_PER_UNIT * w);
            }
        };
        let cost = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
        let (mut rot, mut pos) = (self.rot.clone(), self.pos.clone());
        let mut v = self.v.clone();
        let mut r = Vec::new();
        residual(&v, &rot, &pos, &mut r);
        let mut c = cost(&r);
        let m = r.len();
        let mut mu = 1e-8;
        let (mut r2, mut crot, mut cpos) = (Vec::new(), rot.clone(), pos.clone());
        const H: f64 = 1e-2; // BAP units: 1e-7 rad
        for _ in 0..iters {
            let mut jac = vec![0.0; m * n];
            for (k, b) in unknowns.iter().enumerate() {
                let mut vk = v.clone();
                vk[b.index() as usize] += H;
                crot.copy_from_slice(&rot);
                cpos.copy_from_slice(&pos);
                for &x in &eval {
                    eval_joint(&self.skel, x, &vk, &mut crot, &mut cpos);
                }
                residual(&vk, &crot, &cpos, &mut r2);
                for e in 0..m {
                    jac[e * n + k] = (r2[e] - r[e]) / (H * RAD_PER_UNIT);
                }
            }
            let mut a = vec![0.0; n * n];
            let mut g = vec![0.0; n];
            for i in 0..n {
                for k in i..n {
                    let s: f64 = (0..m).map(|e| jac[e * n + i] * jac[e * n + k]).sum();
                    a[i * n + k] = s;
                    a[k * n + i] = s;
                }
                g[i] = -(0..m).map(|e| jac[e * n + i] * r[e]).sum::<f64>();
            }
            let mut improved = false;
            while mu < 1e6 {
                let mut ad = a.clone();
                for i in 0..n {
                    ad[i * n + i] += mu * (1.0 + a[i * n + i]);
                }
                let Some(d) = solve_dense(ad, g.clone(), n) else {
                    mu *= 10.0;
                    continue;
                };
                let mut vc = v.clone();
                for (k, b) in unknowns.iter().enumerate() {
                    let x = vc[b.index() as usize] + d[k] / RAD_PER_UNIT;
                    vc[b.index() as usize] = clamp_bap(*b, x);
                }
                crot.copy_from_slice(&rot);
                cpos.copy_from_slice(&pos);
                for &x in &eval {
                    eval_joint(&self.skel, x, &vc, &mut crot, &mut cpos);
                }
                residual(&vc, &crot, &cpos, &mut r2);
                let cc = cost(&r2);
                if cc < c {
                    let gain = c - cc;
                    v = vc;
                    std::mem::swap(&mut rot, &mut crot);
                    std::mem::swap(&mut pos, &mut cpos);
                    std::mem::swap(&mut r, &mut r2);
                    c = cc;
                    mu = (mu * 0.2).max(1e-12);
                    improved = gain > 1e-14 * c.max(1e-20);
                    break;
                }
                mu *= 10.0;
            }
            if !improved {
                break;
            }
        }
        self.v = v;
        self.fk_all();
        c
    }
}

/// How strongly the limb solve pulls a BAP toward zero (per radian, in metres of goal error):
/// the tie-breakers that settle a limb's swivel. Wrists barely twist and deviate little, the
/// forearm carries the twist; knees barely twist.
fn prior_weight(b: BapId) -> f64 {
    let n = b.info().name;
    let body = n.trim_start_matches("l_").trim_start_matches("r_");
    match body {
        "wrist_twisting" => 0.1,
        "wrist_pivot" => 0.03,
        "wrist_flexion" => 0.01,
        "elbow_twisting" => 0.005,
        "knee_twisting" => 0.05,
        "ankle_twisting" => 0.02,
        _ => 0.0,
    }
}

/// Weight of the pole hint on the middle joint when no elbow or knee tracker gives it (per
/// metre): enough to pick the side, too little to pull the end off its goal.
const POLE_WEIGHT: f64 = 0.03;
/// Pull of a limb's previous answer on its held candidate, and price of the fresh candidate's
/// change from it (per radian, in metres of goal error): against the pole hint (0.03 per metre)
/// and the twist priors it holds the swivel and the twist split; against the tracked goals,
/// weighted [`FIRM`]er, it holds nothing they fix. Chosen on the demo motion and the shared
/// captures (BENCHMARKS.md, *Direct control*): 0.01 leaves more pops, 1 gets stuck.
const TEMPORAL_WEIGHT: f64 = 0.2;
/// How much more the tracked goals (a limb's end, a middle-joint tracker) weigh in the held
/// candidate's solve than in the fresh one's.
const FIRM: f64 = 10.0;
/// The most a switch to another solution family moves any BAP of a limb in one frame,
/// radians: just under the 0.3 rad/frame a viewer sees as a pop
/// (`direct_control_has_no_pops_the_source_lacks` in tests/direct.rs).
const MAX_SWITCH_STEP: f64 = 0.29;
/// How much farther than the fresh solution the held one may miss a tracked position and
/// still count as meeting the goals as well, metres: past it the goals decide, not the
/// previous frame, and the fresh solution is taken whole (no lag where the goal is plain).
const REACH_TOLERANCE: f64 = 5e-4;
/// Weight of an elbow or knee tracker on the middle joint.
const MID_TRACKER_WEIGHT: f64 = 0.5;

fn clamp_bap(b: BapId, x: f64) -> f64 {
    match limit(b) {
        Some((lo, hi)) => x.clamp(lo, hi),
        None => x,
    }
}

/// The heading (turn about +Y, radians) of a frame: where its +Z points, seen from above.
pub fn heading(r: &DMat3) -> f64 {
    let z = *r * DVec3::Z;
    if z.x.hypot(z.z) < 1e-6 {
        let y = *r * DVec3::Y;
        return (-y.x).atan2(-y.z);
    }
    z.x.atan2(z.z)
}

/// World transform of joint `j` from its parent's (already current) and the values.
fn eval_joint(skel: &Skeleton, j: JointId, v: &Values, rot: &mut [DMat3], pos: &mut [DVec3]) {
    let local = local_rotation_with(j, |b| v[b.index() as usize]);
    match skeleton::parent(j) {
        None => {
            rot[j] = local;
            pos[j] = skel.centre(0) + DVec3::new(v[182], v[181], v[183]) * 1e-3;
        }
        Some(p) => {
            pos[j] = pos[p] + rot[p] * skel.bone(j);
            rot[j] = rot[p] * local;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_closed_form_inverts_every_axis_order() {
        let axes = [
            DVec3::X,
            DVec3::NEG_Y,
            DVec3::Z,
            DVec3::NEG_X,
            DVec3::Y,
            DVec3::NEG_Z,
        ];
        let mut checked = 0;
        for a in axes {
            for b in axes {
                for c in axes {
                    let th = [0.4, -0.7, 1.1];
                    let r = compose(&[a, b, c], &th);
                    let Some(got) = euler_angles([a, b, c], &r) else {
                        continue;
                    };
                    let back = compose(&[a, b, c], &got);
                    assert!((back - r).to_cols_array().iter().all(|x| x.abs() < 1e-12));
                    checked += 1;
                }
            }
        }
        assert_eq!(
            checked, 48,
            "every ordered triple of distinct axes with signs"
        );
    }

    #[test]
    fn two_bone_reaches_and_clamps() {
        let root = DVec3::new(0.1, 1.4, 0.0);
        let t = DVec3::new(0.3, 1.1, 0.25);
        let tb = two_bone(root, 0.3, 0.27, t, DVec3::new(0.0, 1.0, -1.0));
        assert!(tb.reached);
        assert!((tb.end - t).length() < 1e-12);
        assert!(((tb.mid - root).length() - 0.3).abs() < 1e-12);
        assert!(((t - tb.mid).length() - 0.27).abs() < 1e-12);
        let far = root + DVec3::new(1.0, -0.2, 0.1);
        let tb = two_bone(root, 0.3, 0.27, far, DVec3::Z);
        assert!(!tb.reached);
        assert!(((tb.end - root).length() - 0.57).abs() < 1e-6);
        assert!((tb.end - root).normalize().dot((far - root).normalize()) > 1.0 - 1e-12);
    }
}
