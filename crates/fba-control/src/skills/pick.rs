//! Picking: reach a 3D point with either hand, bending the spine and the knees when it is low
//! (feet planted), close the fingers on arrival, and return to rest.
//!
//! The body stands at its rest place (the default posture's position, facing +Z). The effort —
//! a forward bend, then a crouch — is the least for which the point is within the arm's reach;
//! along the way the grasp point (between the wrist and the middle knuckle) follows a straight
//! line from its rest place to the target while the arm is solved each frame
//! ([`crate::skills::limb`]), so it arrives exactly.

use super::bend::{Envelope, add_bend};
use super::limb::{euler_xyz, solve_two_bone};
use super::{Posture, Skill, SkillError, bap, check};
use fba_body::pose::forward_kinematics_with;
use fba_body::skeleton::{Skeleton, joint_index, parent};
use glam::{DMat3, DVec3};

/// Which hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hand {
    /// The left hand.
    Left,
    /// The right hand.
    Right,
}

/// Parameters of a pick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PickParams {
    /// The point to reach, world metres (the body stands at its default place facing +Z).
    pub target: DVec3,
    /// The hand that reaches.
    pub hand: Hand,
    /// Reach, hold (fingers close) and return times.
    pub envelope: Envelope,
}

/// Finger flexion at a full grasp, radians per segment (1, 2, 3) for the four fingers.
const FINGER_CLOSE: [f64; 3] = [0.9, 1.1, 0.7];
/// Thumb flexion at a full grasp, radians (thumb1, thumb2, thumb3).
const THUMB_CLOSE: [f64; 3] = [0.4, 0.5, 0.5];
/// Largest forward bend, radians, and crouch, metres.
const MAX_BEND: f64 = 1.5;
const MAX_CROUCH: f64 = 0.45;

struct Arm {
    shoulder: usize,
    parent: usize,
    upper: DVec3,
    lower: DVec3,
    /// Shoulder flexion, abduct, twist; elbow flexion.
    baps: [u16; 4],
    fingers: Vec<(u16, f64)>,
    /// The other arm's shoulder flexion (it hangs down while the trunk bends).
    other_flexion: u16,
}

/// A pick (a [`Skill`]).
pub struct Pick {
    params: PickParams,
    skel: Skeleton,
    arm: Arm,
    bend: f64,
    crouch: f64,
    rest_grasp: DVec3,
    reachable: bool,
    t: f64,
}

fn j(n: &str) -> usize {
    joint_index(n).unwrap_or(0)
}

/// The grasp point of `side` ("l"/"r") in the default posture.
fn grasp_default(skel: &Skeleton, side: &str) -> DVec3 {
    0.5 * (skel.centre(j(&format!("{side}_wrist"))) + skel.centre(j(&format!("{side}_middle1"))))
}

/// The posture of a crouch of `depth` m with both feet flat where they stand: the pelvis goes
/// down and a little back, the legs are solved.
pub fn crouch_posture(skel: &Skeleton, depth: f64) -> Posture {
    stance_posture(skel, DVec3::new(0.0, -depth, -0.35 * depth), 0.0)
}

/// The posture with the pelvis moved by `offset` (m) and the trunk tilted forward at the hips
/// by `hip_tilt` (rad, the root turns and the legs are solved under it), both feet flat where
/// they stand in the default posture (crouching, bending at the hips, shifting the weight).
pub fn stance_posture(skel: &Skeleton, offset: DVec3, hip_tilt: f64) -> Posture {
    let mut p = Posture::new();
    p.set_rot(bap(186), hip_tilt);
    let r_root = DMat3::from_rotation_x(hip_tilt);
    p.set(bap(181), (offset.y * 1000.0).round());
    p.set(bap(182), (offset.x * 1000.0).round());
    p.set(bap(183), (offset.z * 1000.0).round());
    let drop = (offset * 1000.0).round() / 1000.0;
    let legs: [(&str, [u16; 7]); 2] = [
        ("l", [4, 6, 8, 10, 14, 16, 18]),
        ("r", [5, 7, 9, 11, 15, 17, 19]),
    ];
    for (s, b) in legs {
        let (hip, knee, ankle) = (
            j(&format!("{s}_hip")),
            j(&format!("{s}_knee")),
            j(&format!("{s}_ankle")),
        );
        let root = skel.centre(0) + drop;
        let hip_world = root + r_root * (skel.centre(hip) - skel.centre(0));
        let target = r_root.transpose() * (skel.centre(ankle) - hip_world);
        let sol = solve_two_bone(skel.bone(knee), skel.bone(ankle), target, 0.0, true, 0.06);
        let r_knee = r_root * sol.root_rotation() * DMat3::from_rotation_x(sol.hinge);
        let (ax, ay, az) = euler_xyz(&r_knee.transpose());
        for (bi, v) in b
            .iter()
            .zip([sol.flexion, sol.abduct, sol.twist, sol.hinge, ax, ay, az])
        {
            p.set_rot(bap(*bi), v);
        }
    }
    p
}

impl Pick {
    /// A pick on the default body.
    pub fn new(params: PickParams) -> Result<Pick, SkillError> {
        Pick::on(&Skeleton::hanim(), params)
    }

    /// A pick on `skel`.
    pub fn on(skel: &Skeleton, params: PickParams) -> Result<Pick, SkillError> {
        let t = params.target;
        check("target x", t.x, -3.0, 3.0, "[-3, 3] m")?;
        check("target y", t.y, -0.5, 3.0, "[-0.5, 3] m")?;
        check("target z", t.z, -3.0, 3.0, "[-3, 3] m")?;
        params.envelope.validate()?;
        let side = if params.hand == Hand::Left { "l" } else { "r" };
        let shoulder = j(&format!("{side}_shoulder"));
        let elbow = j(&format!("{side}_elbow"));
        let grasp = grasp_default(skel, side);
        let left = params.hand == Hand::Left;
        let pick = |l: u16, r: u16| if left { l } else { r };
        let mut fingers = Vec::new();
        for f in ["index", "middle", "ring", "pinky"] {
            for (seg, a) in FINGER_CLOSE.iter().enumerate() {
                let name = format!("{side}_{f}{}_flexion", seg + 1);
                if let Some(b) = fba_core::BapId::from_name(&name) {
                    fingers.push((b.index(), *a));
                }
            }
        }
        for (seg, a) in THUMB_CLOSE.iter().enumerate() {
            if let Some(b) = fba_core::BapId::from_name(&format!("{side}_thumb{}_flexion", seg + 1))
            {
                fingers.push((b.index(), *a));
            }
        }
        let arm = Arm {
            shoulder,
            parent: parent(shoulder).unwrap_or(0),
            upper: skel.bone(elbow),
            lower: grasp - skel.centre(elbow),
            baps: [pick(32, 33), pick(34, 35), pick(36, 37), pick(38, 39)],
            fingers,
            other_flexion: pick(33, 32),
        };
        let mut p = Pick {
            params,
            skel: skel.clone(),
            rest_grasp: grasp,
            arm,
            bend: 0.0,
            crouch: 0.0,
            reachable: false,
            t: 0.0,
        };
        p.plan();
        Ok(p)
    }

    fn arm_reach(&self) -> f64 {
        (self.arm.upper.length() + self.arm.lower.length()) * 0.97
    }

    /// The least effort (bend, then crouch) that brings the target within reach.
    fn plan(&mut self) {
        let t = self.params.target;
        let reach = self.arm_reach();
        let mut candidates = Vec::new();
        for c in 0..=8 {
            for b in 0..=24 {
                candidates.push((b as f64 * MAX_BEND / 24.0, c as f64 * MAX_CROUCH / 8.0));
            }
        }
        // Effort: a bend of 0.1 rad costs as much as a 2 cm crouch, both preferred small.
        candidates.sort_by(|a, b| (a.0 + 5.0 * a.1).total_cmp(&(b.0 + 5.0 * b.1)));
        for (b, c) in candidates.iter().copied() {
            let base = self.base_posture(b, c);
            let pose = forward_kinematics_with(&self.skel, base.value());
            if pose.position[self.arm.shoulder].distance(t) <= reach {
                self.bend = b;
                self.crouch = c;
                self.reachable = true;
                return;
            }
        }
        self.bend = MAX_BEND;
        self.crouch = 0.0;
        self.reachable = false;
    }

    /// A bend of `bend` rad shared between the hips (55 %) and the spine, with the pelvis back
    /// for balance, and a crouch of `crouch` m.
    fn base_posture(&self, bend: f64, crouch: f64) -> Posture {
        let hips = 0.55 * bend;
        let offset = DVec3::new(0.0, -crouch, -0.35 * crouch - 0.12 * hips.sin());
        let mut p = stance_posture(&self.skel, offset, hips);
        add_bend(&mut p, bend - hips, 0.0);
        p
    }

    /// Whether the target is within reach (else the hand stretches toward it).
    pub fn reachable(&self) -> bool {
        self.reachable
    }

    /// The grasp point of the reaching hand in `posture` (world, m).
    pub fn grasp_point(&self, posture: &Posture) -> DVec3 {
        let pose = forward_kinematics_with(&self.skel, posture.value());
        let side = if self.params.hand == Hand::Left {
            "l"
        } else {
            "r"
        };
        let (w, m) = (j(&format!("{side}_wrist")), j(&format!("{side}_middle1")));
        0.5 * (pose.position[w] + pose.position[m])
    }

    /// The posture at reach weight `w` (0 rest, 1 at the target) and grasp `g` (0 open, 1 closed).
    pub fn posture_at(&self, w: f64, g: f64) -> Posture {
        let mut p = self.base_posture(self.bend * w, self.crouch * w);
        let goal = self.rest_grasp.lerp(self.params.target, w);
        let pose = forward_kinematics_with(&self.skel, p.value());
        let r_parent = pose.rotation[self.arm.parent];
        let local = r_parent.transpose() * (goal - pose.position[self.arm.shoulder]);
        let sol = solve_two_bone(self.arm.upper, self.arm.lower, local, 0.0, false, 0.02);
        let b = self.arm.baps;
        p.set_rot(bap(b[0]), sol.flexion);
        p.set_rot(bap(b[1]), sol.abduct);
        p.set_rot(bap(b[2]), sol.twist);
        p.set_rot(bap(b[3]), sol.hinge);
        // The free arm hangs plumb instead of following the trunk.
        p.set_rot(bap(self.arm.other_flexion), -0.9 * self.bend * w);
        for &(f, a) in &self.arm.fingers {
            // Positive finger flexion curls toward the palm (fba-body DECISIONS §2).
            p.set(bap(f), g * a / super::RAD_PER_UNIT);
        }
        p
    }

    /// The weights (reach, grasp) at time `t`.
    pub fn weights_at(&self, t: f64) -> (f64, f64) {
        let e = self.params.envelope;
        let w = e.at(t);
        let g = if t < e.attack {
            0.0
        } else if t < e.attack + e.hold {
            super::smootherstep((t - e.attack) / (0.6 * e.hold).max(1e-9))
        } else {
            1.0 - super::smootherstep(
                (t - e.attack - e.hold - 0.6 * e.release) / (0.4 * e.release).max(1e-9),
            )
        };
        (w, g)
    }
}

impl Skill for Pick {
    fn step(&mut self, dt: f64) -> Posture {
        if dt.is_finite() && dt > 0.0 {
            self.t += dt;
        }
        let (w, g) = self.weights_at(self.t);
        self.posture_at(w, g)
    }
}
