//! File formats for fba.
//!
//! * [`bap_text`]: the ASCII `.bap` text format (`spec/MPEG4_BODY.md` §4.1) — a header
//!   `<version> <name> <frame_rate> <num_frames>`, then a mask line and a values line per frame.
//!   [`read_bap`] returns a [`BapFile`] whose frames keep exactly the BAPs their mask lines set;
//!   [`write_bap`] writes version 3.1 (186 mask entries) or 3.2 (296) as DECISIONS §8 says, or
//!   Greta's 295 entries. Values are 1e-5 rad and mm in every version (DECISIONS §3).
//!   Face animation (`.fap`, §4.2) is refused with [`BapTextError::FaceNotSupported`].
//! * [`bvh`]: BVH (Biovision Hierarchy) motion capture, read with [`read_bvh`] into a [`Bvh`]
//!   (joints in file order, a row-major table of frame values) and written back exactly with
//!   [`write_bvh`]; forward kinematics on the file's own skeleton in [`bvh::fk`].
//!
//! ```
//! use fba_core::{BapId, frame::hold_absent};
//! use fba_formats::{WriteOptions, read_bap, write_bap};
//!
//! // A 186-entry mask line with the given BAPs set.
//! let mask = |set: &[u16]| {
//!     (1..=186u16)
//!         .map(|i| if set.contains(&i) { "1" } else { "0" })
//!         .collect::<Vec<_>>()
//!         .join(" ")
//! };
//! let text = format!(
//!     "3.1 wave 25 2\n{}\n0 9000 -4500\n{}\n1 9100\n",
//!     mask(&[37, 38]),
//!     mask(&[38])
//! );
//! let file = read_bap(&text)?;
//! assert_eq!((file.name.as_str(), file.frame_rate, file.frames.len()), ("wave", 25.0, 2));
//!
//! let shoulder = BapId::new(37).unwrap();
//! let elbow = BapId::from_name("l_elbow_flexion").unwrap(); // BAP 38
//! assert_eq!(file.frames[1].get(elbow), Some(9100));
//! assert_eq!(file.frames[1].get(shoulder), None); // absent in frame 1: not filled in
//! assert_eq!(hold_absent(&file.frames)[1].get(shoulder), Some(9000)); // held (DECISIONS §4)
//!
//! // Writing gives the same text back: no extension BAP, so version 3.1 with 186 entries.
//! assert_eq!(write_bap(&file, &WriteOptions::default())?, text);
//!
//! // Errors name the line.
//! let err = read_bap("3.1 wave 25 1\n0 1\n").unwrap_err();
//! assert_eq!(err.to_string(), "line 2: mask line has 2 entries (expected 186, 295 or 296)");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

pub mod bap_text;
pub mod bvh;
pub mod gltf;
pub mod retarget;

pub use bap_text::{
    BapFile, BapTextError, BapVersion, BapWriteError, ReadLimits, WriteOptions, read_bap,
    read_bap_from, read_bap_from_with_limits, read_bap_with_limits, write_bap, write_bap_to,
};
pub use bvh::{
    Bvh, BvhError, BvhLimits, Channel, Joint, read_bvh, read_bvh_from, write_bvh, write_bvh_to,
};
pub use gltf::{Glb, GltfError, read_glb, write_glb};
