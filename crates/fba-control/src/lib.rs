//! Live avatar control (Capin & Thalmann §3), three ways, each emitting [`fba_core::BapFrame`]s
//! that the encoder and the relay already carry:
//!
//! * [`direct`]: 6-DOF trackers drive the joints through full-body IK.
//! * [`skills`]: user-guided motor skills (walk, pick, breathe, bend), parametric and blendable.
//! * [`actor`]: an autonomous Eliza-style actor whose replies drive gestures.

pub mod actor;
pub mod direct;
pub mod skills;
