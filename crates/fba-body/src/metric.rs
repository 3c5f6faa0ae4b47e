//! The error metric of `docs/EVALUATION.md`: virtual vertices in object space.
//!
//! Reference and decoded frames are posed on the same body. Each measured joint carries three
//! virtual vertices 3 cm from its centre along its local X, Y and Z axes; a vertex's error is the
//! distance between its two positions in object (body root) space. Reported: max, 99th percentile
//! and mean in cm over all frames and vertices, and the largest BAP angle error in degrees.

use crate::pose::{Pose, forward_kinematics};
use crate::skeleton::{JointId, Skeleton, joint_of};
use fba_core::{BapFrame, BapMask, Unit};
use glam::DVec3;

/// Distance of the virtual vertices from the joint centre (EVALUATION.md: 3 cm).
pub const SHELL_M: f64 = 0.03;

/// Summary of the errors of a clip or a corpus.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Largest vertex error, cm.
    pub max_cm: f64,
    /// 99th percentile of the vertex errors, cm.
    pub p99_cm: f64,
    /// Mean vertex error, cm.
    pub mean_cm: f64,
    /// Largest BAP angle error, degrees (modulo a full turn).
    pub max_angle_deg: f64,
    /// Number of vertex errors measured.
    pub samples: usize,
}

/// The joints measured for an animated mask: every joint driven by an animated BAP, and the root.
pub fn measured_joints(animated: &BapMask) -> Vec<JointId> {
    let mut js: Vec<JointId> = animated.iter().filter_map(joint_of).collect();
    js.push(0);
    js.sort_unstable();
    js.dedup();
    js
}

/// The three virtual vertices of joint `j`, in object space.
fn vertices(pose: &Pose, j: JointId) -> [DVec3; 3] {
    let r = pose.rotation[j];
    let c = pose.position[j];
    [DVec3::X, DVec3::Y, DVec3::Z].map(|a| pose.to_object(c + r * (a * SHELL_M)))
}

/// Collects errors frame by frame.
#[derive(Clone, Debug)]
pub struct ErrorAccumulator {
    joints: Vec<JointId>,
    errors_cm: Vec<f32>,
    sum_cm: f64,
    max_angle_deg: f64,
}

impl ErrorAccumulator {
    /// Measures the given joints.
    pub fn new(joints: Vec<JointId>) -> ErrorAccumulator {
        ErrorAccumulator {
            joints,
            errors_cm: Vec::new(),
            sum_cm: 0.0,
            max_angle_deg: 0.0,
        }
    }

    /// Adds one frame: `reference` and `decoded` posed on `body`.
    pub fn add(&mut self, body: &Skeleton, reference: &BapFrame, decoded: &BapFrame) {
        let a = forward_kinematics(body, reference);
        let b = forward_kinematics(body, decoded);
        self.add_poses(&a, &b);
        for (id, v) in reference.iter() {
            if id.info().unit == Unit::Angle {
                let d = (decoded.value_or_default(id) as f64 - v as f64) * 1e-5;
                let d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                self.max_angle_deg = self.max_angle_deg.max(d.abs().to_degrees());
            }
        }
    }

    /// Adds one frame given as two poses of the same body.
    pub fn add_poses(&mut self, reference: &Pose, decoded: &Pose) {
        for &j in &self.joints {
            let va = vertices(reference, j);
            let vb = vertices(decoded, j);
            for k in 0..3 {
                let e = (va[k] - vb[k]).length() * 100.0;
                self.sum_cm += e;
                self.errors_cm.push(e as f32);
            }
        }
    }

    /// Merges another accumulator (for corpus totals).
    pub fn merge(&mut self, other: &ErrorAccumulator) {
        self.errors_cm.extend_from_slice(&other.errors_cm);
        self.sum_cm += other.sum_cm;
        self.max_angle_deg = self.max_angle_deg.max(other.max_angle_deg);
    }

    /// The summary.
    pub fn stats(&self) -> ErrorStats {
        let n = self.errors_cm.len();
        if n == 0 {
            return ErrorStats {
                max_angle_deg: self.max_angle_deg,
                ..ErrorStats::default()
            };
        }
        let mut v = self.errors_cm.clone();
        let k = ((n as f64 * 0.99).ceil() as usize).clamp(1, n) - 1;
        let (_, p99, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
        let p99 = *p99 as f64;
        let max = self.errors_cm.iter().copied().fold(0f32, f32::max) as f64;
        ErrorStats {
            max_cm: max,
            p99_cm: p99,
            mean_cm: self.sum_cm / n as f64,
            max_angle_deg: self.max_angle_deg,
            samples: n,
        }
    }
}

/// The lever arm of every BAP, indexed by BAP index (0 unused), as a weight such that
/// `weight × value` is how far (in units of 1e-5 m) a change of `value` BAP units can move the
/// body: for a rotation, the largest distance from its joint's centre to any joint below it plus
/// the 3 cm of the virtual-vertex shell, in metres (1e-5 rad × 1 m = 1e-5 m); for a root
/// translation 100 (1 mm = 100 × 1e-5 m). Rate control spends its error budget by these.
pub fn lever_arms(skel: &Skeleton) -> Vec<f32> {
    use crate::skeleton::{NUM_JOINTS, is_ancestor_or_self};
    let mut reach = [0f64; NUM_JOINTS];
    for (j, r) in reach.iter_mut().enumerate() {
        *r = (0..NUM_JOINTS)
            .filter(|&k| is_ancestor_or_self(j, k))
            .map(|k| (skel.centre(k) - skel.centre(j)).length())
            .fold(0.0, f64::max)
            + SHELL_M;
    }
    let mut out = vec![0f32; fba_core::NUM_BAPS + 1];
    for id in fba_core::BapId::all() {
        out[id.index() as usize] = match (joint_of(id), id.info().unit) {
            (_, Unit::Millimetre) => 100.0, // 1 mm = 100 × the 1e-5 m a 1e-5 rad turn moves 1 m
            (Some(j), _) => reach[j] as f32,
            (None, _) => 0.0,
        };
    }
    out
}

/// How each BAP moves the virtual vertices of the measured joints, in object space: the
/// sensitivity behind the codec's joint level choice (`fba_codec::EncoderConfig::sensitivity`;
/// `fba-cli` passes it in). Linearised at a frame's pose: a rotation BAP of joint `j` turns
/// every vertex below `j` about its world axis through `j`'s centre; root BAPs move nothing in
/// object space (it is the root's own frame), extension BAPs nothing at all.
#[derive(Clone, Debug)]
pub struct VertexSensitivity {
    body: Skeleton,
    /// `None`: the joints each frame's animated BAPs drive ([`measured_joints`]).
    joints: Option<Vec<JointId>>,
    /// With fixed `joints`: for each skeleton joint, the measured joints at or below it.
    below: Option<Vec<Vec<usize>>>,
}

/// For each skeleton joint, the positions in `joints` of the joints at or below it.
fn joints_below(joints: &[JointId]) -> Vec<Vec<usize>> {
    let defs = crate::skeleton::default_joints();
    let mut below: Vec<Vec<usize>> = vec![Vec::new(); defs.len()];
    for (k, &m) in joints.iter().enumerate() {
        let mut a = Some(m);
        while let Some(x) = a {
            below[x].push(k);
            a = defs[x].parent;
        }
    }
    below
}

impl VertexSensitivity {
    /// The vertices of `joints` on `body` (the joints [`ErrorAccumulator`] measures).
    pub fn new(body: Skeleton, joints: Vec<JointId>) -> VertexSensitivity {
        VertexSensitivity {
            body,
            below: Some(joints_below(&joints)),
            joints: Some(joints),
        }
    }

    /// The vertices of the joints each frame's animated BAPs drive, on `body`: for a live
    /// sender, which does not know its mask in advance.
    pub fn animated(body: Skeleton) -> VertexSensitivity {
        VertexSensitivity {
            body,
            joints: None,
            below: None,
        }
    }

    /// Fills `out` with, for each of `ids`, the object-space displacement in cm of each
    /// vertex per BAP unit (1e-5 rad; root translations move nothing), `3 × points` numbers
    /// per BAP (x, y, z per vertex, in the order of the joints and their X, Y, Z vertices), at
    /// the pose of `frame`. Returns the number of points (three per measured joint).
    pub fn jacobian_into(
        &self,
        frame: &BapFrame,
        ids: &[fba_core::BapId],
        out: &mut Vec<f64>,
    ) -> usize {
        use crate::axes::{Motion, motion};
        use crate::pose::bap_rotation;
        use crate::skeleton::default_joints;
        let pose = forward_kinematics(&self.body, frame);
        let to_obj = pose.rotation[0].transpose();
        let (own, own_below);
        let (joints, below): (&[JointId], &[Vec<usize>]) = match (&self.joints, &self.below) {
            (Some(j), Some(b)) => (j, b),
            _ => {
                own = measured_joints(frame.mask());
                own_below = joints_below(&own);
                (&own, &own_below)
            }
        };
        // Vertices in object space: a rotation keeps cross products, so the motion about a
        // world axis is computed there directly.
        let verts: Vec<[DVec3; 3]> = joints
            .iter()
            .map(|&j| {
                let r = pose.rotation[j];
                let c = pose.position[j];
                [DVec3::X, DVec3::Y, DVec3::Z].map(|a| pose.to_object(c + r * (a * SHELL_M)))
            })
            .collect();
        let points = 3 * joints.len();
        let dim = 3 * points;
        out.clear();
        out.resize(dim * ids.len(), 0.0);
        let defs = default_joints();
        // cm per 1e-5 rad.
        let scale = crate::pose::RAD_PER_UNIT * 100.0;
        for (row, &id) in out.chunks_exact_mut(dim).zip(ids) {
            let (Some(j), Motion::Rotation(axis)) = (joint_of(id), motion(id)) else {
                continue;
            };
            let Some(parent) = defs[j].parent else {
                continue; // the root: object space turns with it
            };
            // The BAP's axis in the world: the parent's frame, then the rotations of the
            // joint's BAPs before it (R = R(b1)·R(b2)·R(b3), DECISIONS in `pose`).
            let mut r = pose.rotation[parent];
            for &b in defs[j].baps {
                let bid = fba_core::BapId::new(b).expect("joint table holds valid BAPs");
                if bid == id {
                    break;
                }
                let v = frame.value_or_default(bid) as f64;
                if v != 0.0 {
                    r *= bap_rotation(bid, v);
                }
            }
            let w = to_obj * (r * axis) * scale;
            let centre = pose.to_object(pose.position[j]);
            for &k in &below[j] {
                for (a, v) in verts[k].iter().enumerate() {
                    let d = w.cross(*v - centre);
                    let o = 9 * k + 3 * a;
                    row[o..o + 3].copy_from_slice(&[d.x, d.y, d.z]);
                }
            }
        }
        points
    }
}

impl fba_core::Sensitivity for VertexSensitivity {
    fn jacobian(&self, frame: &BapFrame, ids: &[fba_core::BapId], out: &mut Vec<f64>) -> usize {
        self.jacobian_into(frame, ids, out)
    }
}
