//! The `.bap` text writer (`spec/MPEG4_BODY.md` §4.1, `spec/DECISIONS.md` §8).
//!
//! The layout is that of the conformance vectors' `.decoded.bap` files: single spaces, no
//! trailing space, `\n` line ends (the last line included), no comment lines.

use std::fmt::Write as _;
use std::io::Write;

use fba_core::{BapFrame, BapId, NUM_BAPS};

use super::error::BapWriteError;
use super::read::parse_frame_rate;
use super::{BapFile, MASK_ENTRIES_3_1, MASK_ENTRIES_3_2, MASK_ENTRIES_GRETA};

/// The version a `.bap` text is written as (DECISIONS §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BapVersion {
    /// `3.1`: 186 mask entries, the standard BAPs only.
    V3_1,
    /// `3.2`: 296 mask entries, extension BAPs 187..=296 included.
    V3_2,
}

impl BapVersion {
    /// The header's version field.
    pub fn as_str(self) -> &'static str {
        match self {
            BapVersion::V3_1 => "3.1",
            BapVersion::V3_2 => "3.2",
        }
    }

    /// The number of mask entries per line (outside Greta mode).
    pub fn mask_entries(self) -> usize {
        match self {
            BapVersion::V3_1 => MASK_ENTRIES_3_1,
            BapVersion::V3_2 => MASK_ENTRIES_3_2,
        }
    }

    /// DECISIONS §8: 3.1 when no frame sets an extension BAP (187..=296), else 3.2.
    pub fn for_frames(frames: &[BapFrame]) -> BapVersion {
        if first_extension(frames).is_some() {
            BapVersion::V3_2
        } else {
            BapVersion::V3_1
        }
    }
}

/// How [`write_bap`] lays the text out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Greta-compatible output: at most 295 mask entries (Greta drops BAP 296 and fails on a
    /// 296-entry line, `spec/MPEG4_BODY.md` §4.1) and no comment lines. Writing a file that
    /// sets BAP 296 is then an error ([`BapWriteError::Bap296InGreta`]). The header keeps the
    /// version below (Greta ignores the header).
    pub greta: bool,
    /// The version to write; `None` chooses by [`BapVersion::for_frames`] (DECISIONS §8).
    /// [`BapFile::version`] and [`BapFile::mask_entries`] are not used.
    pub version: Option<BapVersion>,
}

/// The first frame setting an extension BAP: (frame, BAP).
fn first_extension(frames: &[BapFrame]) -> Option<(&BapFrame, BapId)> {
    frames.iter().find_map(|f| {
        f.mask()
            .iter()
            .find(|id| id.is_extension())
            .map(|id| (f, id))
    })
}

/// The header's frame rate: an integer when integral (`25`), else rounded to at most two
/// decimals with trailing zeros trimmed (`29.97` for 30000/1001, `12.5`). This is the display
/// precision of the header only; the stream carries the exact rate.
pub fn format_frame_rate(fps: f64) -> String {
    let mut s = format!("{fps:.2}");
    if s.contains('.') {
        let trimmed = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(trimmed);
    }
    s
}

/// The header's name: every whitespace character becomes `_` (the reader splits fields at
/// whitespace), and an empty name is written as `_`.
pub fn header_name(name: &str) -> String {
    if name.is_empty() {
        return "_".to_owned();
    }
    name.chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect()
}

/// Writes `file` as `.bap` text.
///
/// The header is `<version> <name> <frame_rate> <num_frames>` with the version of
/// [`WriteOptions::version`] (by default DECISIONS §8), the name through [`header_name`], the
/// rate through [`format_frame_rate`] and the number of frames. Each frame is a mask line (its
/// own mask, 0/1 separated by single spaces) and a values line (`frame_no v v …`, one value per
/// set BAP in index order); frames are written as they are, absent BAPs are not filled in.
pub fn write_bap(file: &BapFile, opts: &WriteOptions) -> Result<String, BapWriteError> {
    let mut out = String::new();
    write_core(file, opts, |s| {
        out.push_str(s);
        Ok(())
    })?;
    Ok(out)
}

/// Writes `file` as `.bap` text into `w` (see [`write_bap`]). Wrap unbuffered writers in a
/// [`std::io::BufWriter`].
pub fn write_bap_to(
    mut w: impl Write,
    file: &BapFile,
    opts: &WriteOptions,
) -> Result<(), BapWriteError> {
    write_core(file, opts, |s| w.write_all(s.as_bytes()))?;
    w.flush()?;
    Ok(())
}

fn write_core(
    file: &BapFile,
    opts: &WriteOptions,
    mut sink: impl FnMut(&str) -> std::io::Result<()>,
) -> Result<(), BapWriteError> {
    let version = opts
        .version
        .unwrap_or_else(|| BapVersion::for_frames(&file.frames));
    let entries = if opts.greta {
        if let Some((index, f)) = file
            .frames
            .iter()
            .enumerate()
            .find(|(_, f)| f.mask().iter().any(|id| id.index() as usize == NUM_BAPS))
        {
            return Err(BapWriteError::Bap296InGreta {
                index,
                number: f.number,
            });
        }
        MASK_ENTRIES_GRETA
    } else {
        if version == BapVersion::V3_1
            && let Some((f, id)) = first_extension(&file.frames)
        {
            return Err(BapWriteError::ExtensionIn31 {
                bap: id.index(),
                number: f.number,
            });
        }
        version.mask_entries()
    };
    let fps = format_frame_rate(file.frame_rate);
    if parse_frame_rate(&fps).is_err() {
        return Err(BapWriteError::FrameRate {
            fps: file.frame_rate,
            shown: fps,
        });
    }

    let mut line = String::with_capacity(2 * MASK_ENTRIES_3_2 + 16);
    // Writing into a String cannot fail.
    let _ = writeln!(
        line,
        "{} {} {fps} {}",
        version.as_str(),
        header_name(&file.name),
        file.frames.len()
    );
    sink(&line)?;
    for f in &file.frames {
        line.clear();
        let mask = f.mask();
        for (i, id) in BapId::all().take(entries).enumerate() {
            if i > 0 {
                line.push(' ');
            }
            line.push(if mask.contains(id) { '1' } else { '0' });
        }
        line.push('\n');
        let _ = write!(line, "{}", f.number);
        for (_, v) in f.iter() {
            let _ = write!(line, " {v}");
        }
        line.push('\n');
        sink(&line)?;
    }
    Ok(())
}
