//! Bodies for MPEG-4 body animation: what the BAP values move.
//!
//! * [`skeleton`]: the H-Anim default skeleton (94 joints, `spec/hanim_joints.csv`) and a body's
//!   joint centres.
//! * [`axes`]: the rotation axis of each BAP, with the geometry-derived finger axes of
//!   DECISIONS §2.
//! * [`pose`]: BAP values → joint rotations → world transforms (forward kinematics), with the
//!   composition order fba uses everywhere.
//! * [`bdp`]: a particular body (`NAME.bdp.json`): joint centres and an optional skinned mesh.
//! * [`metric`]: the object-space virtual-vertex error of `docs/EVALUATION.md`.
//!
//! ```
//! use fba_body::{pose::forward_kinematics, skeleton::{Skeleton, joint_index}};
//! use fba_core::{BapFrame, BapId};
//!
//! // A 90° left elbow flexion: the wrist comes forward, level with the elbow.
//! let mut f = BapFrame::new(0);
//! f.set(BapId::from_name("l_elbow_flexion").unwrap(), 157_080);
//! let body = Skeleton::hanim();
//! let pose = forward_kinematics(&body, &f);
//! let (elbow, wrist) = (joint_index("l_elbow").unwrap(), joint_index("l_wrist").unwrap());
//! let d = pose.position[wrist] - pose.position[elbow];
//! assert!(d.z > 0.25 && d.y.abs() < 0.04, "{d}");
//! ```
#![forbid(unsafe_code)]

pub mod axes;
pub mod bdp;
pub mod default_body;
mod hanim_table;
pub mod linalg;
pub mod mesh;
pub mod metric;
pub mod pose;
pub mod render;
pub mod skeleton;
pub mod skin;

pub use bdp::{Bdp, BdpError};
pub use metric::{ErrorAccumulator, ErrorStats};
pub use pose::{Pose, forward_kinematics};
pub use skeleton::{Skeleton, joint_index};
