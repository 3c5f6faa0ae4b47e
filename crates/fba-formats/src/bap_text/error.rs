//! Errors of the `.bap` text reader and writer.
//!
//! The reader's errors carry the 1-based line number of the input line at fault, so a message
//! reads `line 7: mask line has 185 entries (expected 186, 295 or 296)`. The detail of a syntax
//! error is a [`SyntaxError`]; limits are [`LimitKind`]s.

use std::fmt;

/// Longest piece of input text quoted in an error message, in characters.
const QUOTE_CHARS: usize = 32;

/// A piece of input text quoted in an error message, shortened to 32 characters so
/// that messages stay short whatever the input holds.
#[derive(Clone, PartialEq, Eq)]
pub struct Quoted(String);

impl Quoted {
    pub(crate) fn new(text: &str) -> Quoted {
        let mut chars = text.chars();
        let mut s: String = chars.by_ref().take(QUOTE_CHARS).collect();
        if chars.next().is_some() {
            s.push('…');
        }
        Quoted(s)
    }

    /// The quoted text (possibly shortened, ending in `…`).
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Quoted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

impl fmt::Debug for Quoted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

/// What is wrong with one line of a `.bap` file (`spec/MPEG4_BODY.md` §4.1).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SyntaxError {
    /// The input holds no header line (it is empty, or only blank and `#` lines).
    #[error(
        "no header line `<version> <name> <frame_rate> <num_frames>` (the input is empty or holds only comments)"
    )]
    NoHeader,
    /// The first line that is not a comment is a mask line, not the header.
    #[error("expected the header `<version> <name> <frame_rate> <num_frames>`, found a mask line")]
    HeaderIsMask,
    /// The header has fewer than four fields.
    #[error("header has {found} fields (expected `<version> <name> <frame_rate> <num_frames>`)")]
    HeaderFields {
        /// Number of whitespace-separated fields found.
        found: usize,
    },
    /// The version field is not a number such as `3.1`.
    #[error("version {text} is not a number like 3.1")]
    Version {
        /// The field as written.
        text: Quoted,
    },
    /// The frame rate is not a number.
    #[error("frame rate {text} is not a number")]
    FrameRateNotNumber {
        /// The field as written.
        text: Quoted,
    },
    /// The frame rate is a number but not in (0, [`MAX_FRAME_RATE`](crate::bap_text::MAX_FRAME_RATE)].
    #[error("frame rate {text} is out of range (expected 0 < rate <= {max})", max = crate::bap_text::MAX_FRAME_RATE)]
    FrameRateRange {
        /// The field as written.
        text: Quoted,
    },
    /// The header's frame count is not a non-negative integer.
    #[error("frame count {text} is not a non-negative integer")]
    FrameCount {
        /// The field as written.
        text: Quoted,
    },
    /// A mask line has a number of entries other than 186, 295 or 296.
    #[error("mask line has {found} entries (expected 186, 295 or 296)")]
    MaskEntries {
        /// Number of entries found.
        found: usize,
    },
    /// A mask entry is neither `0` nor `1`.
    #[error("mask entry {index} is {text} (expected 0 or 1)")]
    MaskEntry {
        /// 1-based position on the line (the BAP index).
        index: usize,
        /// The entry as written.
        text: Quoted,
    },
    /// A mask line is the last line of the input: its values line is missing.
    #[error("mask line has no values line after it (end of input)")]
    MissingValues,
    /// The frame number that opens a values line is not an integer in `0..=u32::MAX`.
    #[error("frame number {text} is not an integer in 0..=4294967295")]
    FrameNumber {
        /// The field as written.
        text: Quoted,
    },
    /// A values line holds a different number of values than its mask line sets BAPs.
    #[error("values line has {values} values for {set} set BAPs")]
    ValueCount {
        /// Number of values after the frame number.
        values: usize,
        /// Number of mask entries that are 1.
        set: usize,
    },
    /// A value is not an integer.
    #[error("value {text} is not an integer")]
    Value {
        /// The value as written.
        text: Quoted,
    },
    /// A value is an integer outside the `i32` range.
    #[error("value {text} is outside the i32 range")]
    ValueRange {
        /// The value as written.
        text: Quoted,
    },
    /// The line is not valid UTF-8 (only from [`read_bap_from`](crate::bap_text::read_bap_from)).
    #[error("line is not valid UTF-8")]
    NotUtf8,
}

/// Which bound of [`ReadLimits`](crate::bap_text::ReadLimits) the input exceeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LimitKind {
    /// The input is longer than `max_input_bytes`.
    #[error("input is longer than {0} bytes")]
    InputBytes(u64),
    /// A line is longer than `max_line_bytes`.
    #[error("line is longer than {0} bytes")]
    LineBytes(usize),
    /// The input holds more than `max_frames` frames.
    #[error("more than {0} frames")]
    Frames(usize),
}

/// Why a `.bap` text could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BapTextError {
    /// A line does not follow the format of `spec/MPEG4_BODY.md` §4.1.
    #[error("line {line}: {detail}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        detail: SyntaxError,
    },
    /// The input is a face animation (`.fap`, `spec/MPEG4_BODY.md` §4.2): a mask line with 68
    /// entries, or a 2.x version whose mask lines are not body masks.
    #[error("line {line}: face animation (.fap) is not supported yet")]
    FaceNotSupported {
        /// 1-based line number of the evidence (the mask line, or the header).
        line: usize,
    },
    /// The input exceeds one of the [`ReadLimits`](crate::bap_text::ReadLimits).
    #[error("line {line}: {limit}")]
    Limit {
        /// 1-based line number at which the limit was reached.
        line: usize,
        /// The limit.
        limit: LimitKind,
    },
    /// The reader failed (only from [`read_bap_from`](crate::bap_text::read_bap_from)).
    #[error("reading .bap text: {0}")]
    Io(#[from] std::io::Error),
}

impl BapTextError {
    /// The 1-based line number the error refers to (`None` for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            BapTextError::Syntax { line, .. }
            | BapTextError::FaceNotSupported { line }
            | BapTextError::Limit { line, .. } => Some(*line),
            BapTextError::Io(_) => None,
        }
    }

    /// The syntax detail, when this is a [`BapTextError::Syntax`].
    pub fn syntax(&self) -> Option<&SyntaxError> {
        match self {
            BapTextError::Syntax { detail, .. } => Some(detail),
            _ => None,
        }
    }

    pub(crate) fn syntax_at(line: usize, detail: SyntaxError) -> BapTextError {
        BapTextError::Syntax { line, detail }
    }
}

/// Why a [`BapFile`](crate::bap_text::BapFile) could not be written as `.bap` text.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BapWriteError {
    /// Greta reads at most 295 mask entries (`spec/MPEG4_BODY.md` §4.1), so BAP 296 cannot be
    /// written in Greta mode.
    #[error("BAP 296 cannot be written in Greta mode (it is set in frame {number})")]
    Bap296InGreta {
        /// 0-based position of the frame in [`BapFile::frames`](crate::bap_text::BapFile::frames).
        index: usize,
        /// Its frame number.
        number: u32,
    },
    /// Version 3.1 was asked for, but a frame sets an extension BAP (187..=296), which a 186-entry
    /// mask line cannot hold (DECISIONS §8).
    #[error("version 3.1 has 186 mask entries, but BAP {bap} is set in frame {number}")]
    ExtensionIn31 {
        /// The extension BAP's 1-based index.
        bap: u16,
        /// The frame number of the frame that sets it.
        number: u32,
    },
    /// The frame rate would not read back as a valid frame rate with the header's two decimals.
    #[error("frame rate {fps} cannot be written: the header shows it as {shown:?}, which is not in (0, {max}]", max = crate::bap_text::MAX_FRAME_RATE)]
    FrameRate {
        /// The frame rate.
        fps: f64,
        /// How the header would show it.
        shown: String,
    },
    /// The writer failed (only from [`write_bap_to`](crate::bap_text::write_bap_to)).
    #[error("writing .bap text: {0}")]
    Io(#[from] std::io::Error),
}
