//! Retargeting BVH motion onto the H-Anim skeleton, and back.
//!
//! BAP values mean the same posture on every body: rotations relative to the H-Anim default
//! posture (arms down, palms facing the thighs). A BVH skeleton has its own rest pose (T-pose,
//! A-pose, or the bones-along-X rest of the Bandai Namco rig) and its own proportions, so
//! [`bvh_to_bap`] builds two things from it:
//!
//! * a [`Bdp`]: the source's segment lengths laid out in the H-Anim default posture. For each
//!   mapped joint the rotation `C` that best turns the H-Anim default bone directions of its
//!   mapped children onto the source's rest directions (Kabsch; the shortest turn for one child)
//!   fixes how the source's rest frame sits in the H-Anim one, and each child's centre is the
//!   source bone turned back by `C`, so the body stands in the H-Anim posture with exactly the
//!   source's bone geometry;
//! * BAP values per frame that put every mapped joint where the source has it (DECISIONS §10:
//!   retarget for positions). A joint with three BAPs takes the source joint's orientation
//!   (`world = Q·C`); joints with fewer BAPs (knees, elbows, clavicles, the foot, finger
//!   segments) are solved together with the three-BAP joint above them by damped Gauss–Newton on
//!   the positions of the mapped joints below, started from the orientation and pulled gently
//!   toward it, so the twist a limited joint cannot take moves up to the joint that can.
//!
//! Limits, reported in [`RetargetReport`] rather than hidden: a joint with fewer BAPs than the
//! source's channels reaches only part of the directions the source can take. The clavicles are
//! laid so that their two BAPs reach every direction; an ankle's two BAPs turn the foot at most
//! about 67° out of the shank's sagittal plane, and a finger's middle and last segments bend
//! about one axis, so a source that twists or abducts them sideways leaves a residual (under
//! 0.009 cm on the shared hand takes).
//!
//! [`bap_to_bvh`] writes BAP frames on a body as a BVH of the H-Anim skeleton. The round trip
//! BVH → BAP → BVH reproduces every mapped joint's position (tests: within 0.01 cm on every clip
//! of `../shared/data/bvh`, in object space with the integer BAPs of a `.bap` file, in world space
//! with the unquantised values).

mod map;
pub mod names;
mod solve;

pub use map::JointMap;
pub use names::Side;
pub use solve::{RetargetOptions, RetargetReport, Retargeted, bap_to_bvh, bvh_to_bap};

/// Why a BVH could not be retargeted.
#[derive(Debug, thiserror::Error)]
pub enum RetargetError {
    /// No joint name is recognised.
    #[error("no joint of this skeleton maps onto H-Anim (joints: {0}); give a map file with --map")]
    NoJointMaps(String),
    /// The mapped joints do not form the same tree in both skeletons.
    #[error("joint map: {0}")]
    Hierarchy(String),
    /// A map file line is wrong.
    #[error("map file line {line}: {message}")]
    MapFile {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The motion cannot be represented (no frames, a degenerate skeleton, …).
    #[error("{0}")]
    Motion(String),
}
