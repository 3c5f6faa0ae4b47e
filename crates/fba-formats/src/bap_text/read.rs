//! The `.bap` text reader: a line-at-a-time parser (`spec/MPEG4_BODY.md` §4.1) behind
//! [`read_bap`] and [`read_bap_from`].
//!
//! Both entry points go through the same bounded line reader, so the result does not depend on
//! how the input arrives (one `&str`, or a [`BufRead`] that hands out one byte at a time).

use std::io::{self, BufRead};
use std::num::IntErrorKind;

use fba_core::{BapFrame, BapId, BapMask};

use super::error::{BapTextError, LimitKind, Quoted, SyntaxError};
use super::{
    BapFile, FAP_MASK_ENTRIES, MASK_ENTRIES_3_1, MASK_ENTRIES_3_2, MASK_ENTRIES_GRETA,
    MAX_FRAME_RATE, MAX_FRAMES, MAX_INPUT_BYTES, MAX_LINE_BYTES,
};

/// Bounds on what the reader accepts, so that memory stays bounded on any input.
///
/// The defaults are [`MAX_INPUT_BYTES`], [`MAX_LINE_BYTES`] and [`MAX_FRAMES`]. A frame costs
/// about 1.2 KiB in memory ([`BapFrame`] holds all 296 values), and the shortest frame in the
/// text takes 374 bytes (a 186-entry mask line and `0`), so the input bound alone caps a read at
/// about 2.9 million frames (3.4 GiB); lower `max_frames` or `max_input_bytes` for tighter bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// Longest input, in bytes.
    pub max_input_bytes: u64,
    /// Longest line, in bytes, without its `\n` (comment lines included).
    pub max_line_bytes: usize,
    /// Most frames.
    pub max_frames: usize,
}

impl Default for ReadLimits {
    fn default() -> ReadLimits {
        ReadLimits {
            max_input_bytes: MAX_INPUT_BYTES,
            max_line_bytes: MAX_LINE_BYTES,
            max_frames: MAX_FRAMES,
        }
    }
}

/// Reads a `.bap` text with the default [`ReadLimits`].
///
/// Returns every frame of the file with exactly the BAPs its mask line sets; absent BAPs are not
/// filled in (use [`fba_core::frame::hold_absent`] for postures). See the [module
/// docs](super) for the format, what is accepted and what is reported in
/// [`BapFile::warnings`].
pub fn read_bap(text: &str) -> Result<BapFile, BapTextError> {
    read_bap_with_limits(text, &ReadLimits::default())
}

/// Reads a `.bap` text within `limits`.
pub fn read_bap_with_limits(text: &str, limits: &ReadLimits) -> Result<BapFile, BapTextError> {
    read_bap_from_with_limits(text.as_bytes(), limits)
}

/// Reads a `.bap` text from `reader` with the default [`ReadLimits`]. Lines must be UTF-8.
pub fn read_bap_from(reader: impl BufRead) -> Result<BapFile, BapTextError> {
    read_bap_from_with_limits(reader, &ReadLimits::default())
}

/// Reads a `.bap` text from `reader` within `limits`. Lines must be UTF-8.
///
/// At most `limits.max_line_bytes` bytes of a line are buffered, and reading stops with
/// [`BapTextError::Limit`] as soon as a bound is passed.
pub fn read_bap_from_with_limits(
    mut reader: impl BufRead,
    limits: &ReadLimits,
) -> Result<BapFile, BapTextError> {
    let mut lines = LineReader {
        buf: Vec::new(),
        total: 0,
        line_no: 0,
        limits: *limits,
    };
    let mut parser = Parser::new(*limits);
    while let Some((line_no, bytes)) = lines.next_line(&mut reader)? {
        let text = std::str::from_utf8(bytes)
            .map_err(|_| BapTextError::syntax_at(line_no, SyntaxError::NotUtf8))?;
        let text = if line_no == 1 {
            text.strip_prefix('\u{feff}').unwrap_or(text)
        } else {
            text
        };
        parser.line(line_no, text)?;
    }
    parser.finish()
}

/// Splits a [`BufRead`] into lines of at most `max_line_bytes`, counting the input bytes.
struct LineReader {
    buf: Vec<u8>,
    total: u64,
    /// 1-based number of the line last returned (or being read).
    line_no: usize,
    limits: ReadLimits,
}

impl LineReader {
    /// The next line's 1-based number and text without its `\n`, or `None` at the end of the
    /// input. A last line without a `\n` counts as a line.
    fn next_line(&mut self, r: &mut impl BufRead) -> Result<Option<(usize, &[u8])>, BapTextError> {
        self.buf.clear();
        self.line_no += 1;
        loop {
            let avail = match r.fill_buf() {
                Ok(a) => a,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(BapTextError::Io(e)),
            };
            if avail.is_empty() {
                return Ok(if self.buf.is_empty() {
                    None
                } else {
                    Some((self.line_no, &self.buf))
                });
            }
            let (take, end) = match avail.iter().position(|&b| b == b'\n') {
                Some(p) => (p, true),
                None => (avail.len(), false),
            };
            if self.buf.len().saturating_add(take) > self.limits.max_line_bytes {
                return Err(self.limit(LimitKind::LineBytes(self.limits.max_line_bytes)));
            }
            self.buf.extend_from_slice(&avail[..take]);
            let consumed = take + usize::from(end);
            r.consume(consumed);
            self.total = self.total.saturating_add(consumed as u64);
            if self.total > self.limits.max_input_bytes {
                return Err(self.limit(LimitKind::InputBytes(self.limits.max_input_bytes)));
            }
            if end {
                return Ok(Some((self.line_no, &self.buf)));
            }
        }
    }

    fn limit(&self, limit: LimitKind) -> BapTextError {
        BapTextError::Limit {
            line: self.line_no,
            limit,
        }
    }
}

/// The header line, as read.
struct Header {
    line: usize,
    version: String,
    name: String,
    frame_rate: f64,
    num_frames: u64,
    /// Version 2.x: the face-animation versions (`spec/MPEG4_BODY.md` §4.2), also written by
    /// Greta for body files (§4.1).
    face_version: bool,
}

/// A mask line waiting for its values line.
struct Pending {
    line: usize,
    mask: BapMask,
    set: usize,
}

/// The parser's state between lines.
struct Parser {
    limits: ReadLimits,
    header: Option<Header>,
    pending: Option<Pending>,
    frames: Vec<BapFrame>,
    warnings: Vec<String>,
    /// Largest mask line seen, and whether the lengths differ (first line where they do).
    mask_entries: Option<usize>,
    mixed_masks: Option<(usize, usize, usize)>,
    /// Frame numbers that do not rise: the first (line, number, previous) and how many.
    not_rising: Option<(usize, u32, u32)>,
    not_rising_count: usize,
}

fn is_version_number(s: &str) -> bool {
    let (major, minor) = match s.split_once('.') {
        Some((a, b)) => (a, Some(b)),
        None => (s, None),
    };
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    digits(major) && minor.is_none_or(digits)
}

fn is_mask_entry(s: &str) -> bool {
    s == "0" || s == "1"
}

/// Whether `n` entries is a body mask line (186, 295 or 296).
fn is_body_mask(n: usize) -> bool {
    n == MASK_ENTRIES_3_1 || n == MASK_ENTRIES_GRETA || n == MASK_ENTRIES_3_2
}

/// The header's frame rate rule: a finite number in (0, [`MAX_FRAME_RATE`]].
pub(crate) fn parse_frame_rate(text: &str) -> Result<f64, SyntaxError> {
    let fps: f64 = text.parse().map_err(|_| SyntaxError::FrameRateNotNumber {
        text: Quoted::new(text),
    })?;
    if fps.is_nan() {
        return Err(SyntaxError::FrameRateNotNumber {
            text: Quoted::new(text),
        });
    }
    if !(fps > 0.0 && fps <= MAX_FRAME_RATE) {
        return Err(SyntaxError::FrameRateRange {
            text: Quoted::new(text),
        });
    }
    Ok(fps)
}

fn parse_value(text: &str) -> Result<i32, SyntaxError> {
    text.parse::<i32>().map_err(|e| match e.kind() {
        IntErrorKind::PosOverflow | IntErrorKind::NegOverflow => SyntaxError::ValueRange {
            text: Quoted::new(text),
        },
        _ => SyntaxError::Value {
            text: Quoted::new(text),
        },
    })
}

impl Parser {
    fn new(limits: ReadLimits) -> Parser {
        Parser {
            limits,
            header: None,
            pending: None,
            frames: Vec::new(),
            warnings: Vec::new(),
            mask_entries: None,
            mixed_masks: None,
            not_rising: None,
            not_rising_count: 0,
        }
    }

    fn line(&mut self, no: usize, text: &str) -> Result<(), BapTextError> {
        let mut tokens = text.split_ascii_whitespace();
        let Some(first) = tokens.clone().next() else {
            return Ok(()); // blank line
        };
        if first.starts_with('#') {
            return Ok(()); // comment line
        }
        if self.header.is_none() {
            self.header(no, tokens)
        } else if let Some(pending) = self.pending.take() {
            let _ = tokens.next();
            self.values(no, first, tokens, pending)
        } else {
            self.mask(no, tokens)
        }
    }

    fn header<'a>(
        &mut self,
        no: usize,
        tokens: impl Iterator<Item = &'a str>,
    ) -> Result<(), BapTextError> {
        let err = |detail| BapTextError::syntax_at(no, detail);
        let fields: Vec<&str> = tokens.collect();
        if fields.len() > 4 && fields.iter().all(|f| is_mask_entry(f)) {
            return Err(err(SyntaxError::HeaderIsMask));
        }
        let n = fields.len();
        if n < 4 {
            return Err(err(SyntaxError::HeaderFields { found: n }));
        }
        let version = fields[0];
        if !is_version_number(version) {
            return Err(err(SyntaxError::Version {
                text: Quoted::new(version),
            }));
        }
        let name = fields[1..n - 2].join(" ");
        let frame_rate = parse_frame_rate(fields[n - 2]).map_err(err)?;
        let num_frames: u64 = fields[n - 1].parse().map_err(|_| {
            err(SyntaxError::FrameCount {
                text: Quoted::new(fields[n - 1]),
            })
        })?;
        let face_version = version.split('.').next() == Some("2");
        if !face_version && version != "3.1" && version != "3.2" {
            self.warnings.push(format!(
                "line {no}: version {} is not 3.1 or 3.2; read as body animation",
                Quoted::new(version)
            ));
        }
        if n > 4 {
            self.warnings.push(format!(
                "line {no}: header has {n} fields; the name is read as {}",
                Quoted::new(&name)
            ));
        }
        self.header = Some(Header {
            line: no,
            version: version.to_owned(),
            name,
            frame_rate,
            num_frames,
            face_version,
        });
        Ok(())
    }

    fn mask<'a>(
        &mut self,
        no: usize,
        tokens: impl Iterator<Item = &'a str> + Clone,
    ) -> Result<(), BapTextError> {
        let n = tokens.clone().count();
        if n == FAP_MASK_ENTRIES {
            return Err(BapTextError::FaceNotSupported { line: no });
        }
        if let Some(h) = self.header.as_ref().filter(|h| h.face_version) {
            if !is_body_mask(n) {
                return Err(BapTextError::FaceNotSupported { line: h.line });
            }
            if self.mask_entries.is_none() {
                self.warnings.push(format!(
                    "line {}: version {} is a face-animation (.fap) version, but the mask lines \
                     have {n} entries: read as body animation (Greta writes 2.1)",
                    h.line,
                    Quoted::new(&h.version)
                ));
            }
        }
        if !is_body_mask(n) {
            return Err(BapTextError::syntax_at(
                no,
                SyntaxError::MaskEntries { found: n },
            ));
        }
        let mut mask = BapMask::empty();
        for (i, (id, t)) in BapId::all().zip(tokens).enumerate() {
            match t {
                "0" => {}
                "1" => mask.insert(id),
                _ => {
                    return Err(BapTextError::syntax_at(
                        no,
                        SyntaxError::MaskEntry {
                            index: i + 1,
                            text: Quoted::new(t),
                        },
                    ));
                }
            }
        }
        if self.frames.len() >= self.limits.max_frames {
            return Err(BapTextError::Limit {
                line: no,
                limit: LimitKind::Frames(self.limits.max_frames),
            });
        }
        match self.mask_entries {
            None => self.mask_entries = Some(n),
            Some(m) => {
                if m != n && self.mixed_masks.is_none() {
                    self.mixed_masks = Some((no, m, n));
                }
                self.mask_entries = Some(m.max(n));
            }
        }
        self.pending = Some(Pending {
            line: no,
            set: mask.count(),
            mask,
        });
        Ok(())
    }

    fn values<'a>(
        &mut self,
        no: usize,
        first: &str,
        tokens: impl Iterator<Item = &'a str> + Clone,
        pending: Pending,
    ) -> Result<(), BapTextError> {
        let err = |detail| BapTextError::syntax_at(no, detail);
        let number: u32 = first.parse().map_err(|_| {
            err(SyntaxError::FrameNumber {
                text: Quoted::new(first),
            })
        })?;
        let values = tokens.clone().count();
        if values != pending.set {
            return Err(err(SyntaxError::ValueCount {
                values,
                set: pending.set,
            }));
        }
        let mut frame = BapFrame::new(number);
        for (id, t) in pending.mask.iter().zip(tokens) {
            frame.set(id, parse_value(t).map_err(err)?);
        }
        if let Some(prev) = self
            .frames
            .last()
            .map(|p| p.number)
            .filter(|&p| number <= p)
        {
            self.not_rising_count += 1;
            if self.not_rising.is_none() {
                self.not_rising = Some((no, number, prev));
            }
        }
        self.frames.push(frame);
        Ok(())
    }

    fn finish(mut self) -> Result<BapFile, BapTextError> {
        if let Some(p) = self.pending {
            return Err(BapTextError::syntax_at(p.line, SyntaxError::MissingValues));
        }
        let Some(h) = self.header else {
            return Err(BapTextError::syntax_at(1, SyntaxError::NoHeader));
        };
        if h.face_version && self.frames.is_empty() {
            return Err(BapTextError::FaceNotSupported { line: h.line });
        }
        if let Some((line, first, then)) = self.mixed_masks {
            self.warnings.push(format!(
                "line {line}: mask lines have different lengths ({first} entries, then {then})"
            ));
        }
        if let Some((line, number, prev)) = self.not_rising {
            let times = self.not_rising_count;
            self.warnings.push(format!(
                "line {line}: frame numbers do not rise (frame {number} follows frame {prev}; \
                 {times} time{} in all)",
                if times == 1 { "" } else { "s" }
            ));
        }
        let have = self.frames.len() as u64;
        if h.num_frames != have {
            self.warnings.push(format!(
                "header says {} frame{}, file has {have}",
                h.num_frames,
                if h.num_frames == 1 { "" } else { "s" }
            ));
        }
        Ok(BapFile {
            version: h.version,
            name: h.name,
            frame_rate: h.frame_rate,
            frames: self.frames,
            mask_entries: self.mask_entries.unwrap_or(0),
            warnings: self.warnings,
        })
    }
}
