//! Errors of the BVH reader: public categories ([`BvhError`]) wrapping the detail
//! ([`SyntaxError`], [`LimitKind`]), each with the 1-based line number of the input at fault,
//! so a message reads `line 12: a second ROOT: files with several skeletons are not supported`.

pub use crate::bap_text::Quoted;

/// What is wrong with the text of a BVH file at some line.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SyntaxError {
    /// The input ends where more was expected.
    #[error("unexpected end of input: expected {expected}")]
    UnexpectedEnd {
        /// What was expected, such as `` `MOTION` ``.
        expected: &'static str,
    },
    /// A token other than the one the grammar allows here.
    #[error("expected {expected}, found {found}")]
    Unexpected {
        /// What was expected.
        expected: &'static str,
        /// The token found.
        found: Quoted,
    },
    /// A joint's `{` is not closed by a `}` before `MOTION` or the end of input.
    #[error(
        "joint {joint} opened with `{{` at line {open_line} is not closed before {before} (missing `}}`)"
    )]
    Unclosed {
        /// The innermost open joint.
        joint: Quoted,
        /// Line of its `{`.
        open_line: usize,
        /// `MOTION` or `the end of input`.
        before: &'static str,
    },
    /// A second `ROOT` after the first skeleton.
    #[error("a second ROOT: files with several skeletons are not supported")]
    SecondRoot,
    /// Two joints with the same name.
    #[error("duplicate joint name {name} (first at line {first_line})")]
    DuplicateJoint {
        /// The name.
        name: Quoted,
        /// Line of its first definition.
        first_line: usize,
    },
    /// A joint has a second `OFFSET`, `CHANNELS` or `End Site`.
    #[error("joint {joint} has a second {what}")]
    Repeated {
        /// The joint's name.
        joint: Quoted,
        /// `OFFSET`, `CHANNELS` or `End Site`.
        what: &'static str,
    },
    /// A joint has no `OFFSET`.
    #[error("joint {joint} has no OFFSET")]
    MissingOffset {
        /// The joint's name.
        joint: Quoted,
    },
    /// The number after `CHANNELS` is not a non-negative integer.
    #[error("channel count {text} is not a non-negative integer")]
    ChannelCount {
        /// The count as written.
        text: Quoted,
    },
    /// The number after `CHANNELS` is larger than
    /// [`MAX_CHANNELS_PER_JOINT`](super::MAX_CHANNELS_PER_JOINT).
    #[error("absurd channel count {count} (a joint has at most {max} channels)", max = super::MAX_CHANNELS_PER_JOINT)]
    AbsurdChannelCount {
        /// The count as written (saturated at `u64::MAX`).
        count: u64,
    },
    /// A channel name that is none of the six.
    #[error(
        "unknown channel name {name} (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)"
    )]
    UnknownChannel {
        /// The name as written.
        name: Quoted,
    },
    /// One joint lists the same channel twice.
    #[error("joint {joint} lists channel {channel} twice")]
    DuplicateChannel {
        /// The joint's name.
        joint: Quoted,
        /// The channel.
        channel: super::Channel,
    },
    /// A number field is not a number.
    #[error("{what} {text} is not a number")]
    NotNumber {
        /// Which field: `OFFSET value`, `frame value`, `Frame Time`.
        what: &'static str,
        /// The field as written.
        text: Quoted,
    },
    /// A number is NaN or infinite.
    #[error("{what} {text} is not finite")]
    NotFinite {
        /// Which field.
        what: &'static str,
        /// The field as written.
        text: Quoted,
    },
    /// The `Frames:` count is not a non-negative integer.
    #[error("frame count {text} is not a non-negative integer")]
    FrameCount {
        /// The count as written.
        text: Quoted,
    },
    /// The `Frame Time:` is zero or negative.
    #[error("frame time {text} is not positive")]
    FrameTime {
        /// The frame time as written.
        text: Quoted,
    },
    /// `Frames:` is positive but no joint has a channel.
    #[error("Frames: {frames} but the hierarchy declares no channels")]
    NoChannels {
        /// The frame count.
        frames: usize,
    },
    /// In the one-frame-per-line layout, a line holds the wrong number of values.
    #[error("frame {frame} has {found} values (expected {expected}, one per channel)")]
    FrameValues {
        /// 0-based frame index.
        frame: usize,
        /// Values on the line.
        found: usize,
        /// Channels per frame.
        expected: usize,
    },
    /// Values or other text after the last of the `Frames:` frames.
    #[error("text after the last of Frames: {frames} frames of {channels} values")]
    TooManyValues {
        /// The `Frames:` count.
        frames: usize,
        /// Channels per frame.
        channels: usize,
    },
    /// The input ends before `Frames × channels` values.
    #[error(
        "input ends in frame {frame} after {values} of its {channels} values (Frames: {frames}){wrapped}"
    )]
    TooFewValues {
        /// 0-based index of the incomplete frame.
        frame: usize,
        /// Values read of that frame.
        values: usize,
        /// Channels per frame.
        channels: usize,
        /// The `Frames:` count.
        frames: usize,
        /// The first line of values, when it held less than a frame (so frames were read as
        /// wrapping over lines): where a missing value may be.
        wrapped: Wrapped,
    },
    /// The input is not valid UTF-8 (only from [`read_bvh_from`](super::read_bvh_from)).
    #[error("input is not valid UTF-8")]
    NotUtf8,
}

/// The first line of frame values and how many it holds, quoted by
/// [`SyntaxError::TooFewValues`] when that line held less than a frame. Displays as nothing when
/// it held a whole frame (or there were no values).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Wrapped {
    /// 1-based line (0 when there were no values).
    pub line: usize,
    /// Values on it.
    pub values: usize,
    /// Channels per frame.
    pub channels: usize,
}

impl std::fmt::Display for Wrapped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == 0 || self.values >= self.channels {
            return Ok(());
        }
        write!(
            f,
            "; the first frame line, line {}, holds {} of {} values, so frames were read as wrapping over lines",
            self.line, self.values, self.channels
        )
    }
}

/// Which bound of [`BvhLimits`](super::BvhLimits) the input exceeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LimitKind {
    /// The input is longer than `max_input_bytes`.
    #[error("input is longer than {0} bytes")]
    InputBytes(u64),
    /// More than `max_joints` joints.
    #[error("more than {0} joints")]
    Joints(usize),
    /// `Frames:` is larger than `max_frames`.
    #[error("Frames: {found} is more than {max} frames")]
    Frames {
        /// The count as written (saturated at `u64::MAX`).
        found: u64,
        /// The limit.
        max: usize,
    },
    /// `Frames × channels` is larger than `max_values`.
    #[error("Frames: {frames} × {channels} channels is more than {max} values")]
    Values {
        /// The frame count.
        frames: usize,
        /// Channels per frame.
        channels: usize,
        /// The limit.
        max: usize,
    },
}

/// Why a BVH text could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BvhError {
    /// The text does not follow the BVH grammar, or its numbers are out of range.
    #[error("line {line}: {detail}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        detail: SyntaxError,
    },
    /// The input exceeds one of the [`BvhLimits`](super::BvhLimits).
    #[error("line {line}: {limit}")]
    Limit {
        /// 1-based line number at which the limit was reached.
        line: usize,
        /// The limit.
        limit: LimitKind,
    },
    /// The reader failed (only from [`read_bvh_from`](super::read_bvh_from)).
    #[error("reading BVH: {0}")]
    Io(#[from] std::io::Error),
}

impl BvhError {
    /// The 1-based line number the error refers to (`None` for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            BvhError::Syntax { line, .. } | BvhError::Limit { line, .. } => Some(*line),
            BvhError::Io(_) => None,
        }
    }

    /// The syntax detail, when this is a [`BvhError::Syntax`].
    pub fn syntax(&self) -> Option<&SyntaxError> {
        match self {
            BvhError::Syntax { detail, .. } => Some(detail),
            _ => None,
        }
    }

    /// The limit, when this is a [`BvhError::Limit`].
    pub fn limit(&self) -> Option<LimitKind> {
        match self {
            BvhError::Limit { limit, .. } => Some(*limit),
            _ => None,
        }
    }
}

/// Why a [`Bvh`](super::Bvh) built by hand breaks its invariants (from
/// [`Bvh::validate`](super::Bvh::validate)).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("invalid BVH data: {0}")]
pub struct InvalidBvh(pub String);
