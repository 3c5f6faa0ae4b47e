//! The ASCII `.bap` text format (`spec/MPEG4_BODY.md` §4.1).
//!
//! # Format
//!
//! ```text
//! # optional comment lines, anywhere
//! 3.1 wave 25 2                      <version> <name> <frame_rate> <num_frames>
//! 0 0 1 0 … 0                        mask line: one 0|1 per BAP, in index order
//! 0 9000                             values line: <frame_no>, one integer per mask = 1
//! 0 0 1 0 … 0
//! 1 9100
//! ```
//!
//! * Lines whose first non-blank character is `#` and blank lines are skipped wherever they are
//!   (visage and VREng skip `#` lines; `pivot.bap` opens with one). Fields are separated by any
//!   run of spaces or tabs; `\r\n` line ends and a leading UTF-8 byte-order mark are accepted.
//! * A mask line has 186 (version 3.1, and VREng's 3.2 files), 296 (3.2 with extension BAPs)
//!   or 295 entries (Greta's off-by-one, which drops BAP 296); missing trailing entries are 0.
//!   Any other count is an error. The lengths may differ between frames (a warning).
//! * Each frame keeps exactly the BAPs of its own mask line; absent BAPs are *not* filled in.
//!   Use [`fba_core::frame::hold_absent`] for postures (DECISIONS §4).
//! * [`BapFrame::number`](fba_core::BapFrame::number) is the file's frame number, as written
//!   (0-based in every known file, not checked; frame numbers that do not rise are a warning).
//! * **Units** (DECISIONS §3): values are 1e-5 rad for rotations and mm for translations, in
//!   every version. VREng reads its 3.2 files as π·1e-5 rad (`sit.bap` reaches 50000 = 90° that
//!   way); that is a VREng quirk, and this reader does not rescale anything.
//! * A face-animation file (`.fap`, §4.2) is refused with [`BapTextError::FaceNotSupported`]:
//!   a mask line of 68 entries, or a 2.x version (the `.fap` versions) whose mask lines are not
//!   body masks. Greta writes version 2.1 on *body* files with 295 entries; such a file is read
//!   as body animation, with a warning.
//! * Accepted but reported in [`BapFile::warnings`], never silently: a header frame count that
//!   disagrees with the frames present, a version other than 3.1/3.2, a name with spaces (more
//!   than four header fields), mask lines of different lengths, frame numbers that do not rise.
//!   There are at most a handful of warnings per file (one of each kind).
//!
//! Untrusted input never panics, and memory is bounded by [`ReadLimits`] ([`MAX_INPUT_BYTES`],
//! [`MAX_LINE_BYTES`], [`MAX_FRAMES`]).
//!
//! # Writing
//!
//! [`write_bap`] writes version 3.1 with 186 entries when no frame sets an extension BAP
//! (187..=296), else 3.2 with 296 entries (DECISIONS §8), in the layout of the conformance
//! vectors (`spec/vectors/*.decoded.bap`), so `write_bap(read_bap(x))` gives `x` back for them.
//! The header's frame rate has two decimals at most ([`format_frame_rate`]) and whitespace in
//! the name becomes `_` ([`header_name`]). [`WriteOptions::greta`] writes 295 entries and no
//! comments, for Greta.

mod error;
mod read;
mod write;

pub use error::{BapTextError, BapWriteError, LimitKind, Quoted, SyntaxError};
pub use read::{
    ReadLimits, read_bap, read_bap_from, read_bap_from_with_limits, read_bap_with_limits,
};
pub use write::{
    BapVersion, WriteOptions, format_frame_rate, header_name, write_bap, write_bap_to,
};

use fba_core::BapFrame;

/// Mask entries of a version 3.1 line: the standard BAPs 1..=186 (`spec/MPEG4_BODY.md` §4.1).
pub const MASK_ENTRIES_3_1: usize = fba_core::NUM_STANDARD_BAPS;
/// Mask entries of a Greta line: BAPs 1..=295 (`spec/MPEG4_BODY.md` §4.1).
pub const MASK_ENTRIES_GRETA: usize = fba_core::NUM_BAPS - 1;
/// Mask entries of a version 3.2 line: all BAPs 1..=296 (`spec/MPEG4_BODY.md` §4.1).
pub const MASK_ENTRIES_3_2: usize = fba_core::NUM_BAPS;
/// Mask entries of a `.fap` line: the 68 FAPs (`spec/MPEG4_BODY.md` §4.2).
pub const FAP_MASK_ENTRIES: usize = 68;

/// Highest frame rate the header may give, in frames per second.
pub const MAX_FRAME_RATE: f64 = 1000.0;
/// Default bound on the input size: 1 GiB.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;
/// Default bound on a line's length: 64 KiB. A 296-value line with the widest values takes
/// about 3.6 KB.
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// Default bound on the number of frames: 10 million (over 92 hours at 30 fps).
pub const MAX_FRAMES: usize = 10_000_000;

/// A `.bap` text file, as read.
#[derive(Clone, Debug, PartialEq)]
pub struct BapFile {
    /// The header's version field as written (`"3.1"`, `"3.2"`, Greta's `"2.1"`, …). Not used
    /// by the writer, which chooses by [`WriteOptions::version`].
    pub version: String,
    /// The header's name field (the fields between version and frame rate, joined by single
    /// spaces when there are several). It need not be the file name.
    pub name: String,
    /// The header's frame rate, frames per second: finite, in (0, [`MAX_FRAME_RATE`]].
    pub frame_rate: f64,
    /// The frames, in file order, each with its own mask and the file's frame number.
    pub frames: Vec<BapFrame>,
    /// Mask entries per line (186, 295 or 296; the largest when the lines differ; 0 without
    /// frames). Not used by the writer.
    pub mask_entries: usize,
    /// What the reader accepted but found odd, one message per kind (see the module docs).
    pub warnings: Vec<String>,
}

impl BapFile {
    /// A file to write: `frames` under `name` at `frame_rate`, with the version DECISIONS §8
    /// gives them and no warnings.
    pub fn new(name: impl Into<String>, frame_rate: f64, frames: Vec<BapFrame>) -> BapFile {
        let version = BapVersion::for_frames(&frames);
        BapFile {
            version: version.as_str().to_owned(),
            name: name.into(),
            frame_rate,
            frames,
            mask_entries: version.mask_entries(),
            warnings: Vec::new(),
        }
    }
}
