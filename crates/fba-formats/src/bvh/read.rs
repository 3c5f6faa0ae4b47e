//! The BVH reader: a token stream over the whole text ([`Lexer`]), a hierarchy parser with an
//! explicit stack (no recursion, so nesting cannot overflow the call stack), and a motion
//! parser that reads numbers straight from `&str` slices of the input.
//!
//! [`read_bvh_from`] reads at most `max_input_bytes + 1` bytes into memory and then parses like
//! [`read_bvh`], so both give the same result for the same bytes.

use std::collections::HashMap;
use std::io::{BufRead, Read};

use super::error::{BvhError, LimitKind, Quoted, SyntaxError, Wrapped};
use super::{
    Bvh, Channel, Joint, MAX_CHANNELS_PER_JOINT, MAX_FRAMES, MAX_INPUT_BYTES, MAX_JOINTS,
    MAX_VALUES,
};

/// Most values preallocated from the header's `Frames:` count before any is read (2^24, 128 MiB
/// of `f64`); the vector grows past it only as values actually arrive.
const PREALLOC_VALUES_CAP: usize = 1 << 24;

/// Bounds on what the reader accepts, so that memory stays bounded on any input.
///
/// The defaults are [`MAX_INPUT_BYTES`], [`MAX_JOINTS`], [`MAX_FRAMES`] and [`MAX_VALUES`]; the
/// channels per joint are always at most [`MAX_CHANNELS_PER_JOINT`]. Memory use is about the
/// input size plus 8 bytes per frame value (at most `8 × max_values`, 1 GiB by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BvhLimits {
    /// Longest input, in bytes.
    pub max_input_bytes: u64,
    /// Most joints (`ROOT` and `JOINT` entries).
    pub max_joints: usize,
    /// Largest `Frames:` count.
    pub max_frames: usize,
    /// Largest `Frames × channels`.
    pub max_values: usize,
}

impl Default for BvhLimits {
    fn default() -> BvhLimits {
        BvhLimits {
            max_input_bytes: MAX_INPUT_BYTES,
            max_joints: MAX_JOINTS,
            max_frames: MAX_FRAMES,
            max_values: MAX_VALUES,
        }
    }
}

/// Reads a BVH text with the default [`BvhLimits`]. See the [module docs](super) for what is
/// accepted.
pub fn read_bvh(text: &str) -> Result<Bvh, BvhError> {
    read_bvh_with_limits(text, &BvhLimits::default())
}

/// Reads a BVH text within `limits`.
pub fn read_bvh_with_limits(text: &str, limits: &BvhLimits) -> Result<Bvh, BvhError> {
    let max = usize::try_from(limits.max_input_bytes).unwrap_or(usize::MAX);
    if text.len() > max {
        return Err(BvhError::Limit {
            line: line_at(text.as_bytes(), max),
            limit: LimitKind::InputBytes(limits.max_input_bytes),
        });
    }
    Parser::new(text, limits).parse()
}

/// Reads a BVH text from `reader` with the default [`BvhLimits`]; the text must be UTF-8.
pub fn read_bvh_from(reader: impl BufRead) -> Result<Bvh, BvhError> {
    read_bvh_from_with_limits(reader, &BvhLimits::default())
}

/// Reads a BVH text from `reader` within `limits`; the text must be UTF-8.
///
/// At most `limits.max_input_bytes + 1` bytes are read: a longer input stops with
/// [`BvhError::Limit`] without reading the rest.
pub fn read_bvh_from_with_limits(
    reader: impl BufRead,
    limits: &BvhLimits,
) -> Result<Bvh, BvhError> {
    let mut buf = Vec::new();
    reader
        .take(limits.max_input_bytes.saturating_add(1))
        .read_to_end(&mut buf)?;
    let max = usize::try_from(limits.max_input_bytes).unwrap_or(usize::MAX);
    if buf.len() > max {
        return Err(BvhError::Limit {
            line: line_at(&buf, max),
            limit: LimitKind::InputBytes(limits.max_input_bytes),
        });
    }
    match std::str::from_utf8(&buf) {
        Ok(text) => Parser::new(text, limits).parse(),
        Err(e) => Err(BvhError::Syntax {
            line: line_at(&buf, e.valid_up_to()),
            detail: SyntaxError::NotUtf8,
        }),
    }
}

/// The 1-based line of byte `pos` of `bytes`.
fn line_at(bytes: &[u8], pos: usize) -> usize {
    1 + bytes[..pos.min(bytes.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// The bytes that separate tokens: ASCII whitespace (space, tab, LF, vertical tab, form feed,
/// CR).
pub(crate) const fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

/// Byte classes of the lexer.
const WORD: u8 = 0;
const SPACE: u8 = 1;
const NEWLINE: u8 = 2;
const BRACE: u8 = 3;

/// The class of every byte: [`is_space`] bytes are `SPACE` (`\n` is `NEWLINE`), braces `BRACE`,
/// all else `WORD`.
static CLASS: [u8; 256] = {
    let mut t = [WORD; 256];
    let mut b = 0;
    while b < 256 {
        if is_space(b as u8) {
            t[b] = SPACE;
        }
        b += 1;
    }
    t[b'\n' as usize] = NEWLINE;
    t[b'{' as usize] = BRACE;
    t[b'}' as usize] = BRACE;
    t
};

/// Tokens of a BVH text with their 1-based line numbers. A token is a run of bytes that are
/// neither whitespace nor braces, or a single `{` or `}`. Tokens end only at ASCII bytes, so
/// every token is a valid `&str` slice of the input.
struct Lexer<'a> {
    text: &'a str,
    pos: usize,
    /// Line of the byte at `pos`.
    line: usize,
    /// Line of the last token returned (1 before any): where errors at the end of input point.
    last_line: usize,
}

impl<'a> Lexer<'a> {
    fn new(text: &'a str) -> Lexer<'a> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        Lexer {
            text,
            pos: 0,
            line: 1,
            last_line: 1,
        }
    }

    /// The next token and its line.
    #[inline]
    fn next(&mut self) -> Option<(&'a str, usize)> {
        let bytes = self.text.as_bytes();
        let mut pos = self.pos;
        let mut line = self.line;
        while let Some(&b) = bytes.get(pos) {
            match CLASS[usize::from(b)] {
                NEWLINE => line += 1,
                SPACE => {}
                _ => break,
            }
            pos += 1;
        }
        self.line = line;
        let Some(&first) = bytes.get(pos) else {
            self.pos = pos;
            return None;
        };
        let start = pos;
        pos += 1;
        if CLASS[usize::from(first)] != BRACE {
            while bytes
                .get(pos)
                .is_some_and(|&b| CLASS[usize::from(b)] == WORD)
            {
                pos += 1;
            }
        }
        self.pos = pos;
        self.last_line = line;
        // `start` and `pos` sit next to ASCII bytes (or the ends), so both are char boundaries.
        self.text.get(start..pos).map(|t| (t, line))
    }

    /// Bytes not yet read.
    fn remaining(&self) -> usize {
        self.text.len() - self.pos
    }
}

/// A joint of the hierarchy whose `}` has not been read yet.
struct Open {
    joint: usize,
    open_line: usize,
    has_offset: bool,
    has_channels: bool,
}

/// Whether `tok` is `kw`, ignoring ASCII case.
fn is_kw(tok: &str, kw: &str) -> bool {
    tok.eq_ignore_ascii_case(kw)
}

/// `Frames:` written as one token with its value (`Frames:24`): `Some(Some("24"))`; the keyword
/// alone: `Some(None)`; another token: `None`.
fn split_kw<'a>(tok: &'a str, kw: &str) -> Option<Option<&'a str>> {
    let head = tok.get(..kw.len())?;
    if !head.eq_ignore_ascii_case(kw) {
        return None;
    }
    let rest = &tok[kw.len()..];
    Some((!rest.is_empty()).then_some(rest))
}

/// Tokens that cannot be channel names but show that a `CHANNELS` count is larger than the
/// list of names after it.
fn is_structure(tok: &str) -> bool {
    tok == "{"
        || tok == "}"
        || ["JOINT", "End", "OFFSET", "CHANNELS", "MOTION", "ROOT"]
            .iter()
            .any(|k| is_kw(tok, k))
}

/// Parses a finite `f64`.
#[inline]
fn parse_finite(tok: &str, what: &'static str) -> Result<f64, SyntaxError> {
    match parse_f64(tok) {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(SyntaxError::NotFinite {
            what,
            text: Quoted::new(tok),
        }),
        None => Err(SyntaxError::NotNumber {
            what,
            text: Quoted::new(tok),
        }),
    }
}

/// Parses a decimal number exactly as `str::parse::<f64>` does (correctly rounded), with a fast
/// path for the common `[-]digits[.digits][e[±]digits]` of at most 15 significant digits whose
/// decimal exponent, after moving the point to the end, is within ±22: such a number is an
/// integer below 2^53 times or divided by a power of ten of at most 10^22, both exact in `f64`,
/// so the one IEEE multiplication or division gives the correctly rounded result (Clinger's
/// fast path). Anything else goes to `str::parse`.
#[inline]
fn parse_f64(tok: &str) -> Option<f64> {
    /// 10^0 ..= 10^22, all exact in `f64`.
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let b = tok.as_bytes();
    let digit = |i: usize| b.get(i).map(|c| c.wrapping_sub(b'0')).filter(|d| *d < 10);
    let neg = b.first() == Some(&b'-');
    let mut i = usize::from(neg);
    let mut mantissa: u64 = 0;
    let int_start = i;
    while let Some(d) = digit(i) {
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    let mut n_digits = i - int_start;
    let mut frac_digits = 0usize;
    if b.get(i) == Some(&b'.') {
        i += 1;
        let frac_start = i;
        while let Some(d) = digit(i) {
            mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
            i += 1;
        }
        frac_digits = i - frac_start;
        n_digits += frac_digits;
    }
    let mut exp: i32 = 0;
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        let exp_neg = match b.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let exp_start = i;
        while let Some(d) = digit(i) {
            exp = exp * 10 + i32::from(d);
            i += 1;
            if i - exp_start > 4 {
                return tok.parse().ok();
            }
        }
        if i == exp_start {
            return tok.parse().ok();
        }
        if exp_neg {
            exp = -exp;
        }
    }
    // n_digits <= 15 keeps the mantissa below 10^15 < 2^53.
    if i != b.len() || n_digits == 0 || n_digits > 15 {
        return tok.parse().ok();
    }
    // frac_digits <= 15 and |exp| < 10^4, so this cannot overflow.
    let e = exp - frac_digits as i32;
    let m = mantissa as f64;
    let v = match e {
        0..=22 => m * POW10[e as usize],
        -22..=-1 => m / POW10[(-e) as usize],
        _ => return tok.parse().ok(),
    };
    Some(if neg { -v } else { v })
}

/// Where the motion section's numbers are in their layout (see the module docs).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// Before the end of the first line of values.
    Unknown,
    /// Every line holds exactly one frame.
    FramePerLine,
    /// Frames wrap over lines: only the total is checked.
    Stream,
}

struct Parser<'a> {
    lex: Lexer<'a>,
    limits: BvhLimits,
    joints: Vec<Joint>,
    /// Joint names and the lines that define them.
    names: HashMap<&'a str, usize>,
}

type Res<T> = Result<T, BvhError>;

impl<'a> Parser<'a> {
    fn new(text: &'a str, limits: &BvhLimits) -> Parser<'a> {
        Parser {
            lex: Lexer::new(text),
            limits: *limits,
            joints: Vec::new(),
            names: HashMap::new(),
        }
    }

    fn syntax<T>(&self, line: usize, detail: SyntaxError) -> Res<T> {
        Err(BvhError::Syntax { line, detail })
    }

    /// The next token, or an error saying what was expected.
    fn need(&mut self, expected: &'static str) -> Res<(&'a str, usize)> {
        match self.lex.next() {
            Some(t) => Ok(t),
            None => self.syntax(self.lex.last_line, SyntaxError::UnexpectedEnd { expected }),
        }
    }

    /// The next token, which must be the keyword `kw`.
    fn expect_kw(&mut self, kw: &str, expected: &'static str) -> Res<usize> {
        let (tok, line) = self.need(expected)?;
        if is_kw(tok, kw) {
            Ok(line)
        } else {
            self.syntax(
                line,
                SyntaxError::Unexpected {
                    expected,
                    found: Quoted::new(tok),
                },
            )
        }
    }

    fn number(&mut self, what: &'static str) -> Res<f64> {
        let (tok, line) = self.need(what)?;
        parse_finite(tok, what).or_else(|d| self.syntax(line, d))
    }

    fn vec3(&mut self) -> Res<[f64; 3]> {
        Ok([
            self.number("OFFSET value")?,
            self.number("OFFSET value")?,
            self.number("OFFSET value")?,
        ])
    }

    fn parse(mut self) -> Res<Bvh> {
        self.expect_kw("HIERARCHY", "`HIERARCHY`")?;
        self.expect_kw("ROOT", "`ROOT`")?;
        self.hierarchy()?;
        self.motion()
    }

    /// A joint's name and `{`, after `ROOT` or `JOINT`; adds the joint.
    fn joint_head(&mut self, parent: Option<usize>) -> Res<Open> {
        let (name, line) = self.need("a joint name")?;
        if name == "{" || name == "}" {
            return self.syntax(
                line,
                SyntaxError::Unexpected {
                    expected: "a joint name",
                    found: Quoted::new(name),
                },
            );
        }
        if self.joints.len() >= self.limits.max_joints {
            return Err(BvhError::Limit {
                line,
                limit: LimitKind::Joints(self.limits.max_joints),
            });
        }
        if let Some(&first_line) = self.names.get(name) {
            return self.syntax(
                line,
                SyntaxError::DuplicateJoint {
                    name: Quoted::new(name),
                    first_line,
                },
            );
        }
        let open_line = self.expect_kw("{", "`{` after the joint name")?;
        self.names.insert(name, line);
        self.joints.push(Joint {
            name: name.to_owned(),
            parent,
            offset: [0.0; 3],
            channels: Vec::new(),
            end_site: None,
        });
        Ok(Open {
            joint: self.joints.len() - 1,
            open_line,
            has_offset: false,
            has_channels: false,
        })
    }

    fn joint_name(&self, joint: usize) -> Quoted {
        Quoted::new(&self.joints[joint].name)
    }

    /// Everything from the root's name to its closing `}`.
    fn hierarchy(&mut self) -> Res<()> {
        let root = self.joint_head(None)?;
        let mut stack = vec![root];
        const BODY: &str = "`OFFSET`, `CHANNELS`, `JOINT`, `End Site` or `}`";
        while let Some(top) = stack.last_mut() {
            let joint = top.joint;
            let Some((tok, line)) = self.lex.next() else {
                let open_line = top.open_line;
                return self.syntax(
                    self.lex.last_line,
                    SyntaxError::Unclosed {
                        joint: self.joint_name(joint),
                        open_line,
                        before: "the end of input",
                    },
                );
            };
            if is_kw(tok, "OFFSET") {
                if std::mem::replace(&mut top.has_offset, true) {
                    return self.repeated(line, joint, "OFFSET");
                }
                self.joints[joint].offset = self.vec3()?;
            } else if is_kw(tok, "CHANNELS") {
                if std::mem::replace(&mut top.has_channels, true) {
                    return self.repeated(line, joint, "CHANNELS");
                }
                self.joints[joint].channels = self.channels(joint)?;
            } else if is_kw(tok, "JOINT") {
                let child = self.joint_head(Some(joint))?;
                stack.push(child);
            } else if is_kw(tok, "End") {
                self.expect_kw("Site", "`Site` after `End`")?;
                if self.joints[joint].end_site.is_some() {
                    return self.repeated(line, joint, "End Site");
                }
                self.expect_kw("{", "`{` after `End Site`")?;
                self.expect_kw("OFFSET", "`OFFSET` in the End Site")?;
                let offset = self.vec3()?;
                self.expect_kw("}", "`}` closing the End Site")?;
                self.joints[joint].end_site = Some(offset);
            } else if tok == "}" {
                if !top.has_offset {
                    return self.syntax(
                        line,
                        SyntaxError::MissingOffset {
                            joint: self.joint_name(joint),
                        },
                    );
                }
                stack.pop();
            } else if is_kw(tok, "MOTION") {
                let open_line = top.open_line;
                return self.syntax(
                    line,
                    SyntaxError::Unclosed {
                        joint: self.joint_name(joint),
                        open_line,
                        before: "MOTION",
                    },
                );
            } else {
                return self.syntax(
                    line,
                    SyntaxError::Unexpected {
                        expected: BODY,
                        found: Quoted::new(tok),
                    },
                );
            }
        }
        Ok(())
    }

    fn repeated<T>(&self, line: usize, joint: usize, what: &'static str) -> Res<T> {
        self.syntax(
            line,
            SyntaxError::Repeated {
                joint: self.joint_name(joint),
                what,
            },
        )
    }

    /// The count and names after `CHANNELS`.
    fn channels(&mut self, joint: usize) -> Res<Vec<Channel>> {
        let (tok, line) = self.need("a channel count")?;
        let count = match tok.parse::<u64>() {
            Ok(n) => n,
            Err(_) if !tok.is_empty() && tok.bytes().all(|b| b.is_ascii_digit()) => u64::MAX,
            Err(_) => {
                return self.syntax(
                    line,
                    SyntaxError::ChannelCount {
                        text: Quoted::new(tok),
                    },
                );
            }
        };
        if count > MAX_CHANNELS_PER_JOINT as u64 {
            return self.syntax(line, SyntaxError::AbsurdChannelCount { count });
        }
        let mut channels = Vec::with_capacity(count as usize);
        for _ in 0..count {
            let (tok, line) = self.need("a channel name")?;
            let Some(c) = Channel::from_name(tok) else {
                let detail = if is_structure(tok) {
                    SyntaxError::Unexpected {
                        expected: "a channel name (the CHANNELS count is larger than the names listed)",
                        found: Quoted::new(tok),
                    }
                } else {
                    SyntaxError::UnknownChannel {
                        name: Quoted::new(tok),
                    }
                };
                return self.syntax(line, detail);
            };
            if channels.contains(&c) {
                return self.syntax(
                    line,
                    SyntaxError::DuplicateChannel {
                        joint: self.joint_name(joint),
                        channel: c,
                    },
                );
            }
            channels.push(c);
        }
        Ok(channels)
    }

    /// `MOTION`, `Frames:`, `Frame Time:` and the values.
    fn motion(mut self) -> Res<Bvh> {
        let (tok, line) = self.need("`MOTION`")?;
        if is_kw(tok, "ROOT") {
            return self.syntax(line, SyntaxError::SecondRoot);
        }
        if !is_kw(tok, "MOTION") {
            return self.syntax(
                line,
                SyntaxError::Unexpected {
                    expected: "`MOTION` after the hierarchy",
                    found: Quoted::new(tok),
                },
            );
        }
        let num_channels: usize = self.joints.iter().map(|j| j.channels.len()).sum();

        // Frames: n
        let (tok, line) = self.need("`Frames:`")?;
        let value = match split_kw(tok, "Frames:") {
            Some(Some(v)) => (v, line),
            Some(None) => self.need("the frame count")?,
            None => {
                return self.syntax(
                    line,
                    SyntaxError::Unexpected {
                        expected: "`Frames:`",
                        found: Quoted::new(tok),
                    },
                );
            }
        };
        let (text, line) = value;
        let found = match text.parse::<u64>() {
            Ok(n) => n,
            Err(_) if text.bytes().all(|b| b.is_ascii_digit()) => u64::MAX,
            Err(_) => {
                return self.syntax(
                    line,
                    SyntaxError::FrameCount {
                        text: Quoted::new(text),
                    },
                );
            }
        };
        let max_frames = self.limits.max_frames;
        let num_frames = match usize::try_from(found) {
            Ok(n) if n <= max_frames => n,
            _ => {
                return Err(BvhError::Limit {
                    line,
                    limit: LimitKind::Frames {
                        found,
                        max: max_frames,
                    },
                });
            }
        };
        let total = match num_frames.checked_mul(num_channels) {
            Some(t) if t <= self.limits.max_values => t,
            _ => {
                return Err(BvhError::Limit {
                    line,
                    limit: LimitKind::Values {
                        frames: num_frames,
                        channels: num_channels,
                        max: self.limits.max_values,
                    },
                });
            }
        };
        if num_channels == 0 && num_frames > 0 {
            return self.syntax(line, SyntaxError::NoChannels { frames: num_frames });
        }

        // Frame Time: t
        let (tok, line) = self.need("`Frame Time:`")?;
        if !is_kw(tok, "Frame") {
            return self.syntax(
                line,
                SyntaxError::Unexpected {
                    expected: "`Frame Time:`",
                    found: Quoted::new(tok),
                },
            );
        }
        let (tok, line) = self.need("`Time:` after `Frame`")?;
        let (text, line) = match split_kw(tok, "Time:") {
            Some(Some(v)) => (v, line),
            Some(None) => self.need("the frame time")?,
            None => {
                return self.syntax(
                    line,
                    SyntaxError::Unexpected {
                        expected: "`Time:` after `Frame`",
                        found: Quoted::new(tok),
                    },
                );
            }
        };
        let frame_time = parse_finite(text, "Frame Time").or_else(|d| self.syntax(line, d))?;
        if frame_time <= 0.0 {
            return self.syntax(
                line,
                SyntaxError::FrameTime {
                    text: Quoted::new(text),
                },
            );
        }

        let frames = self.values(num_frames, num_channels, total)?;
        Ok(Bvh {
            joints: self.joints,
            frame_time,
            frames,
            num_channels,
        })
    }

    /// The `total` frame values (see the module docs for the layouts).
    fn values(&mut self, num_frames: usize, channels: usize, total: usize) -> Res<Vec<f64>> {
        // Every value takes at least two bytes (a digit and a separator) but the last, so the
        // rest of the input bounds what `Frames:` can honestly promise.
        let prealloc = total
            .min(self.lex.remaining() / 2 + 1)
            .min(PREALLOC_VALUES_CAP);
        let mut values: Vec<f64> = Vec::with_capacity(prealloc);
        let too_many = |line| BvhError::Syntax {
            line,
            detail: SyntaxError::TooManyValues {
                frames: num_frames,
                channels,
            },
        };
        let mut layout = Layout::Unknown;
        let mut first = Wrapped::default(); // the first line of values, for error messages
        let mut line = 0usize; // line of the values being counted; 0 before the first
        let mut on_line = 0usize; // values on that line, extra ones included
        let mut at_line_start = 0usize; // values.len() when that line began
        let mut extra = 0usize; // tokens beyond `total` on that line
        loop {
            let next = self.lex.next();
            let line_done = match next {
                Some((_, l)) => l != line,
                None => true,
            };
            if line_done && line != 0 {
                if layout == Layout::Unknown {
                    // Fewer values than a frame on the first line: frames wrap over lines.
                    layout = if on_line < channels {
                        Layout::Stream
                    } else {
                        Layout::FramePerLine
                    };
                    first = Wrapped {
                        line,
                        values: on_line,
                        channels,
                    };
                }
                if extra > 0 && at_line_start >= total {
                    return Err(too_many(line));
                }
                if layout == Layout::FramePerLine && on_line != channels {
                    return self.syntax(
                        line,
                        SyntaxError::FrameValues {
                            frame: at_line_start / channels.max(1),
                            found: on_line,
                            expected: channels,
                        },
                    );
                }
                if extra > 0 {
                    return Err(too_many(line));
                }
            }
            let Some((tok, l)) = next else { break };
            if l != line {
                line = l;
                on_line = 0;
                at_line_start = values.len();
            }
            on_line += 1;
            if values.len() < total {
                let v = parse_finite(tok, "frame value").or_else(|d| self.syntax(l, d))?;
                values.push(v);
            } else if layout == Layout::Stream || total == 0 {
                return Err(too_many(l));
            } else {
                // Counted, and reported when the line is complete: as a wrong count for a
                // one-frame-per-line file, else as text after the last frame.
                extra += 1;
            }
        }
        if values.len() < total {
            let n = values.len();
            return self.syntax(
                self.lex.last_line,
                SyntaxError::TooFewValues {
                    frame: n / channels,
                    values: n % channels,
                    channels,
                    frames: num_frames,
                    wrapped: first,
                },
            );
        }
        Ok(values)
    }
}

#[cfg(test)]
mod tests {
    use super::parse_f64;

    fn check(s: &str) {
        let want = s.parse::<f64>().ok();
        let got = parse_f64(s);
        assert_eq!(
            got.map(f64::to_bits),
            want.map(f64::to_bits),
            "{s:?}: {got:?} vs {want:?}"
        );
    }

    #[test]
    fn fast_path_agrees_with_std() {
        for s in [
            "0",
            "-0",
            "1",
            "0.1",
            "-0.454435",
            "86.083",
            "123456789012345",
            "0.000000000000001",
            "99999.9999999999",
            "1.",
            ".5",
            "-.5",
            "0.0333333",
            "0.008333334",
            "5.1072e-06",
            "8.33909e-14",
            "-5.51765e-07",
            "1e22",
            "1e23",
            "1e-22",
            "1e-23",
            "1.e5",
            ".5e1",
            "1e+5",
            "1E5",
            "1e",
            "1e+",
            "1e-",
            "e5",
            ".e5",
            "-e5",
            "123456789012345e22",
            "123456789012345e-22",
            "1e0000",
            "1e00001",
            "1e99999",
            "1e-99999",
            "-1e308",
            "1234567890123456",
            "0.1234567890123456789",
            "+1",
            "-",
            ".",
            "",
            "1.2.3",
            "--1",
            "nan",
            "inf",
            "-infinity",
            "0x10",
            "1_0",
            "١",
            "1 ",
            " 1",
            "1e5.5",
            "1.5e-5e5",
        ] {
            check(s);
        }
    }

    #[test]
    fn fast_path_agrees_with_std_on_random_decimals() {
        // A fixed xorshift sequence: decimals of every length and exponent around the fast
        // path's edges.
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = |n: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % n
        };
        for _ in 0..200_000 {
            let mut s = String::new();
            if next(2) == 0 {
                s.push('-');
            }
            for _ in 0..next(10) {
                s.push(char::from(b'0' + next(10) as u8));
            }
            if next(3) > 0 {
                s.push('.');
                for _ in 0..next(12) {
                    s.push(char::from(b'0' + next(10) as u8));
                }
            }
            if next(3) == 0 {
                s.push(['e', 'E'][next(2) as usize]);
                s.push_str(["", "-", "+"][next(3) as usize]);
                s.push_str(&next(40).to_string());
            }
            check(&s);
        }
    }
}
