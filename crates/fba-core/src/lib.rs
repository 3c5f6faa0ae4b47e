//! The vocabulary of MPEG-4 Body Animation (ISO/IEC 14496-2 Version 2), with no I/O.
//!
//! * [`bap`]: the 296 Body Animation Parameters — 186 standard joint angles (1e-5 rad) and root
//!   translations (mm), plus 110 extension BAPs — with the quantisation step fba uses for each
//!   (`spec/DECISIONS.md` §1).
//! * [`group`]: the 24 BAP groups and the order in which their members are coded
//!   (`spec/MPEG4_BODY.md` §2.5).
//! * [`frame`]: [`BapFrame`], one posture: a value and a presence bit per BAP, with a frame number.
//! * [`bits`]: the MSB-first bit reader and writer of the FBA elementary stream, start codes,
//!   `next_start_code()` stuffing and the start-code emulation rule.
//!
//! ```
//! use fba_core::{BapFrame, BapId, GROUPS};
//!
//! let elbow = BapId::from_name("l_elbow_flexion").unwrap();
//! assert_eq!(elbow.index(), 38);
//! assert_eq!(elbow.info().step, 170); // DECISIONS §1: 128 becomes 170
//! assert_eq!(GROUPS[5].members[3], elbow); // group 6, "left arm 1", fourth member
//!
//! let mut pose = BapFrame::new(0);
//! pose.set(elbow, 90_000); // 0.9 rad
//! assert_eq!(pose.get(elbow), Some(90_000));
//! assert_eq!(pose.mask().count(), 1);
//! ```
#![forbid(unsafe_code)]

pub mod bap;
mod bap_table;
pub mod bits;
pub mod demo;
pub mod frame;
pub mod group;
pub mod sensitivity;

pub use bap::{Axis, BapId, BapInfo, NUM_BAPS, NUM_STANDARD_BAPS, Unit};
pub use frame::{BapFrame, BapMask};
pub use group::{BapGroup, GROUPS, GroupMask, NUM_GROUPS};
pub use sensitivity::Sensitivity;
