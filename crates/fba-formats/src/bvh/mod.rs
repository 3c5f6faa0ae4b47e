//! BVH (Biovision Hierarchy) motion capture files, read and written as plain data.
//!
//! A BVH file has two sections. `HIERARCHY` is a tree of joints: one `ROOT`, nested `JOINT`s,
//! each with an `OFFSET x y z` from its parent, a `CHANNELS n name…` line, and optionally an
//! `End Site { OFFSET x y z }` that marks the tip of a chain. `MOTION` gives `Frames: n`,
//! `Frame Time: t` (seconds) and then, per frame, one value per channel in the order the
//! channels appear in the hierarchy.
//!
//! [`read_bvh`] turns such a text into a [`Bvh`]: [`Bvh::joints`] in depth-first file order
//! (joint 0 is the root, and every joint comes after its parent) and [`Bvh::frames`], a
//! row-major `frames × channels` table of `f64`. [`write_bvh`] writes it back so that it reads
//! to bit-identical values: numbers are printed with Rust's shortest round-trip formatting.
//! [`world_positions`] and [`world_transforms`] do forward kinematics on the file's own
//! skeleton (see [`fk`] for the convention). Retargeting onto other skeletons is not here.
//!
//! # What the reader accepts
//!
//! The reader is token-based: keywords, names and numbers may be separated by any ASCII
//! whitespace, tabs and CRLF included, with or without line breaks. Keywords and channel names
//! are matched without regard to ASCII case; joint names are kept as written and must be
//! unique. Any channel order is accepted, and position channels on any joint. `Frames:0` and
//! `Frame Time:0.03` written without a space are accepted too, as is a leading UTF-8 BOM.
//!
//! The frame values are read as a stream of numbers, `Frames × channels` of them, and their
//! layout is judged by the first line of values. When it holds fewer values than a frame,
//! frames are taken to wrap over lines and only the total is checked (a shortfall is reported
//! at the end, quoting that first line). Otherwise, the usual layout, every non-empty line must
//! hold exactly one frame, so a short or long line is reported with its own line number.
//!
//! It refuses, with the 1-based line number in the error: several `ROOT`s (files with several
//! skeletons), unknown channel names, more than [`MAX_CHANNELS_PER_JOINT`] channels on a joint,
//! a channel listed twice on one joint, duplicate joint names, missing braces, NaN or infinite
//! numbers, a `Frame Time` that is not finite and positive, and frame data that does not match
//! `Frames:`.
//!
//! # Bounded resources
//!
//! Every bound is a named constant, gathered in [`BvhLimits`]: the input size
//! ([`MAX_INPUT_BYTES`]), joints ([`MAX_JOINTS`]), frames ([`MAX_FRAMES`]) and frame values in
//! total ([`MAX_VALUES`]). The header's `Frames:` count is checked against them before anything
//! is allocated, and is trusted for preallocation only as far as the rest of the input could
//! possibly hold that many values. The reader never panics.
//!
//! ```
//! use fba_formats::bvh::{Channel, read_bvh, world_positions, write_bvh};
//!
//! let text = "HIERARCHY
//! ROOT Hips
//! {
//!     OFFSET 0 0 0
//!     CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
//!     JOINT Spine
//!     {
//!         OFFSET 0 10 0
//!         CHANNELS 3 Zrotation Xrotation Yrotation
//!         End Site
//!         {
//!             OFFSET 0 5 0
//!         }
//!     }
//! }
//! MOTION
//! Frames: 2
//! Frame Time: 0.04
//! 0 90 0 0 0 0 0 0 0
//! 1 90 0 90 0 0 0 0 0
//! ";
//! let bvh = read_bvh(text)?;
//! assert_eq!((bvh.joints.len(), bvh.num_channels, bvh.num_frames()), (2, 9, 2));
//! assert_eq!(bvh.joints[1].parent, Some(0));
//! assert_eq!(bvh.joints[1].channels[0], Channel::Zrotation);
//! assert_eq!(bvh.fps(), 25.0);
//! let spine = bvh.joint_index("Spine").unwrap();
//! assert_eq!(bvh.channel_offset(spine), 6);
//! assert_eq!(bvh.frame(1)[0], 1.0);
//!
//! // Frame 1 turns the root 90° about Z: the spine, 10 up from the hips, now points along -X.
//! let p = world_positions(&bvh, 1);
//! assert!((p[1][0] - -9.0).abs() < 1e-9 && (p[1][1] - 90.0).abs() < 1e-9);
//!
//! // Writing and reading back gives the same data.
//! assert_eq!(read_bvh(&write_bvh(&bvh))?, bvh);
//!
//! // Errors name the line.
//! let err = read_bvh(&text.replace("Zrotation Xrotation Yrotation\n        End", "Zrotation Xrotation Wrotation\n        End")).unwrap_err();
//! assert_eq!(err.to_string(), "line 9: unknown channel name \"Wrotation\" (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
pub mod fk;
mod read;
mod write;

pub use error::{BvhError, InvalidBvh, LimitKind, Quoted, SyntaxError, Wrapped};
pub use fk::{
    PositionChannels, Transform, end_site_positions, world_positions, world_positions_with,
    world_transforms, world_transforms_with,
};
pub use read::{
    BvhLimits, read_bvh, read_bvh_from, read_bvh_from_with_limits, read_bvh_with_limits,
};
pub use write::{write_bvh, write_bvh_to};

/// Most bytes of input: 1 GiB.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// Most joints (`ROOT` plus `JOINT` entries; End Sites are not counted).
pub const MAX_JOINTS: usize = 1024;

/// Most channels on one joint: three positions and three rotations. A `CHANNELS` line with
/// more is refused as an absurd channel count.
pub const MAX_CHANNELS_PER_JOINT: usize = 6;

/// Most frames: ten million (about 23 hours at 120 fps).
pub const MAX_FRAMES: usize = 10_000_000;

/// Most frame values in total (`Frames × channels`): 2^27, which is 1 GiB of `f64`.
pub const MAX_VALUES: usize = 1 << 27;

/// One animated degree of freedom of a joint, as named on a `CHANNELS` line.
///
/// Positions are in the file's length unit (the Bandai Namco clips use centimetres), rotations
/// in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along X.
    Xposition,
    /// Translation along Y.
    Yposition,
    /// Translation along Z.
    Zposition,
    /// Rotation about X, in degrees.
    Xrotation,
    /// Rotation about Y, in degrees.
    Yrotation,
    /// Rotation about Z, in degrees.
    Zrotation,
}

impl Channel {
    /// All six channels, positions first.
    pub const ALL: [Channel; 6] = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Xrotation,
        Channel::Yrotation,
        Channel::Zrotation,
    ];

    /// The name as written in a BVH file, such as `Xposition`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// The channel of that name, ignoring ASCII case (`Xrotation`, `XROTATION`).
    pub fn from_name(name: &str) -> Option<Channel> {
        Channel::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(name))
    }

    /// The axis: 0 for X, 1 for Y, 2 for Z.
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }

    /// Whether this is a translation channel.
    pub fn is_position(self) -> bool {
        matches!(
            self,
            Channel::Xposition | Channel::Yposition | Channel::Zposition
        )
    }

    /// Whether this is a rotation channel.
    pub fn is_rotation(self) -> bool {
        !self.is_position()
    }
}

impl std::fmt::Display for Channel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One `ROOT` or `JOINT` of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The name as written (one token, unique in the file).
    pub name: String,
    /// Index of the parent in [`Bvh::joints`]; `None` for the root. Always less than the
    /// joint's own index.
    pub parent: Option<usize>,
    /// `OFFSET x y z`: where the joint sits in its parent's frame at rest.
    pub offset: [f64; 3],
    /// The `CHANNELS` in file order: the order of the joint's values in a frame row, and the
    /// order rotations are applied in (see [`fk`]).
    pub channels: Vec<Channel>,
    /// The `OFFSET` of the joint's `End Site`, if it has one.
    pub end_site: Option<[f64; 3]>,
}

/// A BVH file: one skeleton and its motion.
///
/// Invariants (the reader guarantees them; [`Bvh::validate`] checks them on data built by
/// hand): `joints` is non-empty and in depth-first order, `joints[0]` is the only joint without
/// a parent and every other joint's parent comes before it; names are unique, non-empty tokens
/// without whitespace or braces; `num_channels` is the sum of the joints' channel counts;
/// `frames.len()` is a multiple of `num_channels` (and 0 when `num_channels` is 0);
/// `frame_time` and every number are finite, `frame_time > 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// The joints in depth-first file order; `joints[0]` is the root.
    pub joints: Vec<Joint>,
    /// Seconds per frame (`Frame Time:`).
    pub frame_time: f64,
    /// Frame values, row-major: frame `i` is `frames[i * num_channels..(i + 1) * num_channels]`,
    /// each row in the order the channels appear in the hierarchy.
    pub frames: Vec<f64>,
    /// Channels per frame: the sum of the joints' channel counts.
    pub num_channels: usize,
}

impl Bvh {
    /// Number of frames (0 when there are no channels).
    pub fn num_frames(&self) -> usize {
        self.frames
            .len()
            .checked_div(self.num_channels)
            .unwrap_or(0)
    }

    /// The values of frame `i`, one per channel.
    ///
    /// # Panics
    ///
    /// If `i >= self.num_frames()`, like slice indexing.
    pub fn frame(&self, i: usize) -> &[f64] {
        let n = self.num_channels;
        &self.frames[i * n..(i + 1) * n]
    }

    /// Index in a frame row of the first channel of joint `joint` (the sum of the channel counts
    /// of the joints before it).
    ///
    /// # Panics
    ///
    /// If `joint >= self.joints.len()`.
    pub fn channel_offset(&self, joint: usize) -> usize {
        self.joints[..joint].iter().map(|j| j.channels.len()).sum()
    }

    /// Frames per second: `1 / frame_time`.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// Index of the joint named `name` (exact, case-sensitive match).
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Checks the invariants listed on [`Bvh`], which [`write_bvh`] relies on to write a file
    /// that reads back to the same data. Data from [`read_bvh`] always passes.
    pub fn validate(&self) -> Result<(), InvalidBvh> {
        let bad = |s: String| Err(InvalidBvh(s));
        if self.joints.is_empty() {
            return bad("no joints".into());
        }
        let mut seen = std::collections::HashSet::new();
        // The chain of open joints while walking in file order (depth-first order check).
        let mut open: Vec<usize> = Vec::new();
        let mut channels = 0usize;
        for (i, j) in self.joints.iter().enumerate() {
            if !is_valid_name(&j.name) {
                return bad(format!(
                    "joint {i} has the name {:?}, which is not one token without braces",
                    j.name
                ));
            }
            if !seen.insert(j.name.as_str()) {
                return bad(format!("joint name {:?} appears twice", j.name));
            }
            match (i, j.parent) {
                (0, None) => {}
                (0, Some(_)) => return bad("joint 0 (the root) has a parent".into()),
                (_, None) => return bad(format!("joint {i} has no parent: a second root")),
                (_, Some(p)) => {
                    while open.last().is_some_and(|&o| o != p) {
                        open.pop();
                    }
                    if open.is_empty() {
                        return bad(format!(
                            "joint {i} has parent {p}, which breaks depth-first order"
                        ));
                    }
                }
            }
            open.push(i);
            if j.channels.len() > MAX_CHANNELS_PER_JOINT {
                return bad(format!("joint {i} has {} channels", j.channels.len()));
            }
            for (k, c) in j.channels.iter().enumerate() {
                if j.channels[..k].contains(c) {
                    return bad(format!("joint {i} lists {c} twice"));
                }
            }
            let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
            if !finite(&j.offset) || !j.end_site.as_ref().is_none_or(finite) {
                return bad(format!("joint {i} has a non-finite offset"));
            }
            channels += j.channels.len();
        }
        if channels != self.num_channels {
            return bad(format!(
                "num_channels is {} but the joints have {channels} channels",
                self.num_channels
            ));
        }
        if self.num_channels == 0 && !self.frames.is_empty()
            || self.num_channels > 0 && self.frames.len() % self.num_channels != 0
        {
            return bad(format!(
                "{} frame values are not whole frames of {} channels",
                self.frames.len(),
                self.num_channels
            ));
        }
        if !(self.frame_time.is_finite() && self.frame_time > 0.0) {
            return bad(format!(
                "frame time {} is not finite and positive",
                self.frame_time
            ));
        }
        if let Some(i) = self.frames.iter().position(|v| !v.is_finite()) {
            return bad(format!("frame value {i} is {}", self.frames[i]));
        }
        Ok(())
    }
}

/// Whether `name` can be written as a joint name: one non-empty token without ASCII whitespace
/// that is not a brace and does not contain one.
pub(crate) fn is_valid_name(name: &str) -> bool {
    !name.is_empty()
        && !name
            .bytes()
            .any(|b| read::is_space(b) || b == b'{' || b == b'}')
}
