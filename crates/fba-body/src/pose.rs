//! BAPs → joint rotations → forward kinematics.
//!
//! Composition (decided once, `docs/COMPLIANCE.md` "Bodies"): a joint's local rotation is the
//! product of the rotations of its BAPs in ascending BAP index, `R = R(b₁)·R(b₂)·R(b₃)` acting on
//! column vectors, so the last BAP turns the child first. For the limbs that is
//! flexion·abduction·twisting (the twist is about the limb's own axis); for the vertebrae
//! roll·torsion·tilt; for the root turn·roll·tilt (BAPs 184, 185, 186: heading first). Angles are
//! `value · 1e-5` rad about the axis of [`crate::axes`]. The root translation is BAPs 182 (X,
//! lateral), 181 (Y, vertical), 183 (Z, frontal) in mm, added to the root's default centre.
//!
//! World transforms: `Rw(j) = Rw(parent)·R(j)`, `p(j) = p(parent) + Rw(parent)·bone(j)`, where
//! `bone(j)` is the default-posture vector from the parent's centre (joint frames are parallel to
//! the world in the default posture, H-Anim).

use crate::axes::{Motion, motion};
use crate::skeleton::{NUM_JOINTS, Skeleton, default_joints};
use fba_core::{BapFrame, BapId};
use glam::{DMat3, DVec3};

/// Radians per BAP angle unit.
pub const RAD_PER_UNIT: f64 = 1e-5;
/// Metres per BAP translation unit.
pub const M_PER_MM: f64 = 1e-3;

/// World transforms of every joint for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// World rotation of each joint's frame.
    pub rotation: Vec<DMat3>,
    /// World position of each joint's centre, metres.
    pub position: Vec<DVec3>,
}

impl Pose {
    /// `p` (world) in the root's frame: object space (EVALUATION.md).
    pub fn to_object(&self, p: DVec3) -> DVec3 {
        self.rotation[0].transpose() * (p - self.position[0])
    }
}

/// The rotation one BAP value stands for (identity for translations and extension BAPs).
pub fn bap_rotation(bap: BapId, value: f64) -> DMat3 {
    match motion(bap) {
        Motion::Rotation(axis) => DMat3::from_axis_angle(axis, value * RAD_PER_UNIT),
        _ => DMat3::IDENTITY,
    }
}

/// The local rotation of joint `j` from `value(bap)` (BAP units, f64 so that unquantised values
/// can be posed).
pub fn local_rotation_with(j: usize, value: impl Fn(BapId) -> f64) -> DMat3 {
    let mut r = DMat3::IDENTITY;
    for &i in default_joints()[j].baps {
        let id = BapId::new(i).expect("joint table holds valid BAPs");
        let v = value(id);
        if v != 0.0 {
            r *= bap_rotation(id, v);
        }
    }
    r
}

/// The root translation, metres, from `value(bap)`.
pub fn root_translation_with(value: impl Fn(BapId) -> f64) -> DVec3 {
    let v = |i: u16| value(BapId::new(i).expect("root BAP"));
    DVec3::new(v(182), v(181), v(183)) * M_PER_MM
}

/// Forward kinematics of `frame` on `skel`. BAPs absent from the frame are 0 (the default
/// posture, DECISIONS §4).
pub fn forward_kinematics(skel: &Skeleton, frame: &BapFrame) -> Pose {
    forward_kinematics_with(skel, |id| frame.value_or_default(id) as f64)
}

/// Forward kinematics from any BAP values (f64, BAP units).
pub fn forward_kinematics_with(skel: &Skeleton, value: impl Fn(BapId) -> f64 + Copy) -> Pose {
    let joints = default_joints();
    let mut rotation = Vec::with_capacity(NUM_JOINTS);
    let mut position = Vec::with_capacity(NUM_JOINTS);
    for (j, def) in joints.iter().enumerate() {
        let local = local_rotation_with(j, value);
        match def.parent {
            None => {
                rotation.push(local);
                position.push(skel.centre(j) + root_translation_with(value));
            }
            Some(p) => {
                let rp: DMat3 = rotation[p];
                position.push(position[p] + rp * skel.bone(j));
                rotation.push(rp * local);
            }
        }
    }
    Pose { rotation, position }
}
