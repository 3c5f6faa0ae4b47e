//! Cutting an FBA stream into object planes and putting planes back together.
//!
//! A network relay sends one object plane per message (docs/PROTOCOL.md), but the planes of a
//! stream are not byte-aligned: a P plane starts wherever the previous plane's arithmetic
//! segment ended. So a plane travels as a *bit string* ([`PlaneBits`]): its bits, left-aligned,
//! and their count. [`PlaneSplitter`] finds the planes of a stream with the decoder's own
//! [`PlaneInfo`](crate::PlaneInfo) (push bytes in, planes out, the same however the bytes are chunked);
//! [`StreamAssembler`] appends planes into a stream again.
//!
//! The one place where bits are not copied verbatim is a plane that begins with a start code
//! (every intra plane of fba's encoder, DECISIONS §6, and a placement record before one,
//! DECISIONS §1b): its bit string starts at the start code, byte-aligned, and the assembler
//! writes the `next_start_code()` stuffing before it. The stuffing depends only on the bit
//! position, so a receiver that gets every plane rebuilds the publisher's stream bit for bit,
//! and a receiver that starts at such an intra plane (or resumes at one after a gap) gets a
//! valid stream: the fixed `fba_object_start_code`, then the planes.

use crate::decoder::{Decoded, StreamingDecoder};
use crate::error::DecodeError;
use fba_core::bits::{BitWriter, start_code};

/// One object plane as a bit string.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlaneBits {
    /// The bits, MSB first from bit 0 of `bytes[0]`; the unused low bits of the last byte are 0.
    pub bytes: Vec<u8>,
    /// How many bits of `bytes` belong to the plane (`8 * bytes.len() - 7 ..= 8 * bytes.len()`).
    pub bit_len: u64,
    /// The plane begins with a start code (byte-aligned): the assembler writes
    /// `next_start_code()` stuffing before it.
    pub starts_with_start_code: bool,
    /// An intra plane after a start code: a decoder can start here.
    pub is_intra: bool,
    /// Number of the plane's own frame in the stream (0-based, repeats before it included).
    pub frame: u32,
    /// Frames the plane produces: its `skip_frames` repeats plus its own frame.
    pub frames: u32,
}

impl PlaneBits {
    /// Unused bits at the end of the last byte (0..=7).
    pub fn pad_bits(&self) -> u8 {
        (8 * self.bytes.len() as u64 - self.bit_len) as u8
    }
}

/// Copies bits `[begin, end)` of `src` into a left-aligned bit string.
fn extract_bits(src: &[u8], begin: u64, end: u64) -> Vec<u8> {
    let n = (end - begin) as usize;
    let mut out = vec![0u8; n.div_ceil(8)];
    let shift = (begin % 8) as u32;
    let first = (begin / 8) as usize;
    for (i, o) in out.iter_mut().enumerate() {
        let hi = src.get(first + i).copied().unwrap_or(0) as u16;
        let lo = src.get(first + i + 1).copied().unwrap_or(0) as u16;
        *o = (((hi << 8 | lo) << shift) >> 8) as u8;
    }
    if n % 8 != 0 {
        let last = out.len() - 1;
        out[last] &= 0xFFu8 << (8 - n % 8);
    }
    out
}

/// Finds the object planes of a stream: push its bytes in order, take [`PlaneBits`] out.
///
/// A plane comes out once the decoder has decoded it, which takes up to two bytes after its
/// end (the arithmetic decoder's look-ahead): the last plane before a pause comes out with the
/// next bytes or at the end code.
///
/// ```
/// use fba_codec::planes::{PlaneSplitter, StreamAssembler};
/// use fba_codec::{EncoderConfig, encode};
/// use fba_core::{BapFrame, BapId};
///
/// let frames: Vec<BapFrame> = (0..60)
///     .map(|i| {
///         let mut f = BapFrame::new(i);
///         f.set(BapId::new(38).unwrap(), 700 * i as i32);
///         f
///     })
///     .collect();
/// let (bytes, _) = encode(&frames, &EncoderConfig::default()).unwrap();
/// let mut split = PlaneSplitter::new();
/// let planes = split.push(&bytes).unwrap();
/// assert!(split.is_finished());
/// assert_eq!(planes.len(), 60);
/// let mut asm = StreamAssembler::new();
/// for p in &planes {
///     asm.push(p);
/// }
/// assert_eq!(asm.finish(), bytes); // bit for bit
/// ```
#[derive(Debug)]
pub struct PlaneSplitter {
    dec: StreamingDecoder,
    /// Stream bytes from absolute byte `base` on.
    buf: Vec<u8>,
    base: u64,
    /// Absolute bit where the previous plane ended.
    prev_end: u64,
    finished: bool,
}

impl Default for PlaneSplitter {
    fn default() -> Self {
        PlaneSplitter::new()
    }
}

impl PlaneSplitter {
    /// A splitter at the start of a stream (which begins with `fba_object_start_code`).
    pub fn new() -> PlaneSplitter {
        PlaneSplitter {
            dec: StreamingDecoder::new(),
            buf: Vec::new(),
            base: 0,
            prev_end: 32,
            finished: false,
        }
    }

    /// True once the end code has been read.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// The decoder underneath (frame rate, the latest frame).
    pub fn decoder(&self) -> &StreamingDecoder {
        &self.dec
    }

    /// Takes the next bytes of the stream; returns the planes they complete.
    pub fn push(&mut self, data: &[u8]) -> Result<Vec<PlaneBits>, DecodeError> {
        let mut out = Vec::new();
        self.push_with(data, |p, _| out.push(p))?;
        Ok(out)
    }

    /// Like [`push`](Self::push), calling `each` with every plane and the decoder standing just
    /// after the plane's frame (read the frame with [`StreamingDecoder::frame`]).
    pub fn push_with(
        &mut self,
        data: &[u8],
        mut each: impl FnMut(PlaneBits, &StreamingDecoder),
    ) -> Result<(), DecodeError> {
        self.buf.extend_from_slice(data);
        let mut rest = data;
        loop {
            let (used, ev) = self.dec.update(rest)?;
            rest = &rest[used..];
            match ev {
                Decoded::Frame(info) => {
                    if let Some(p) = info.plane {
                        let plane = self.cut(p.start_bit, p.bits, p.start_code, p.is_intra)?;
                        let plane = PlaneBits {
                            frame: info.number,
                            frames: p.skip_frames + 1,
                            ..plane
                        };
                        each(plane, &self.dec);
                    }
                }
                Decoded::End => {
                    self.finished = true;
                    break;
                }
                Decoded::NeedMoreData if rest.is_empty() => break,
                Decoded::NeedMoreData => {}
            }
        }
        // Keep only the bytes from the previous plane's end on.
        let keep_from = (self.prev_end / 8).saturating_sub(self.base) as usize;
        if keep_from > 0 && keep_from <= self.buf.len() {
            self.buf.drain(..keep_from);
            self.base += keep_from as u64;
        }
        Ok(())
    }

    fn cut(
        &mut self,
        start_bit: u64,
        bits: u64,
        starts_with_start_code: bool,
        is_intra: bool,
    ) -> Result<PlaneBits, DecodeError> {
        let end = start_bit + bits;
        let mut begin = self.prev_end;
        if starts_with_start_code {
            // The first start code after the previous plane: past the stuffing, byte-aligned.
            begin = begin.div_ceil(8) * 8;
            let at = |bit: u64| {
                let i = (bit / 8).checked_sub(self.base)? as usize;
                self.buf.get(i).copied()
            };
            if self.prev_end % 8 == 0 && at(begin) == Some(0x7F) {
                begin += 8;
            }
        }
        if begin > end || begin / 8 < self.base {
            return Err(DecodeError::Malformed {
                element: "object plane",
                bit: start_bit,
                detail: Some("the plane does not follow the previous one".into()),
            });
        }
        let local = 8 * self.base;
        let bytes = extract_bits(&self.buf, begin - local, end - local);
        self.prev_end = end;
        Ok(PlaneBits {
            bytes,
            bit_len: end - begin,
            starts_with_start_code,
            is_intra: is_intra && starts_with_start_code,
            frame: 0,
            frames: 1,
        })
    }
}

/// Puts planes back into a stream: `fba_object_start_code`, the planes, and on
/// [`finish`](Self::finish) the end code.
#[derive(Clone, Debug)]
pub struct StreamAssembler {
    w: BitWriter,
}

impl Default for StreamAssembler {
    fn default() -> Self {
        StreamAssembler::new()
    }
}

impl StreamAssembler {
    /// A new stream; writes `fba_object_start_code`.
    pub fn new() -> StreamAssembler {
        let mut w = BitWriter::new();
        w.write_start_code_aligned(start_code::FBA_OBJECT);
        StreamAssembler { w }
    }

    /// Appends one plane (`bit_len` bits of `bytes`; a plane that begins with a start code gets
    /// the `next_start_code()` stuffing first). A `bit_len` beyond `bytes` is cut to them.
    pub fn push_bits(&mut self, bytes: &[u8], bit_len: u64, starts_with_start_code: bool) {
        if starts_with_start_code {
            self.w.next_start_code();
        }
        let bit_len = bit_len.min(8 * bytes.len() as u64);
        let whole = (bit_len / 8) as usize;
        for &b in &bytes[..whole] {
            self.w.write_bits(b as u32, 8);
        }
        let rest = (bit_len % 8) as u32;
        if rest > 0 {
            self.w.write_bits((bytes[whole] >> (8 - rest)) as u32, rest);
        }
    }

    /// Appends one plane.
    pub fn push(&mut self, p: &PlaneBits) {
        self.push_bits(&p.bytes, p.bit_len, p.starts_with_start_code);
    }

    /// The complete bytes written so far (the rest follows later or from `finish`).
    pub fn take_complete_bytes(&mut self) -> Vec<u8> {
        self.w.take_complete_bytes()
    }

    /// Writes the end code and returns the remaining bytes.
    pub fn finish(mut self) -> Vec<u8> {
        self.w.next_start_code();
        self.w.write_start_code_aligned(start_code::END);
        self.w.into_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{EncoderConfig, decode, encode};
    use fba_core::{BapFrame, BapId};

    fn frames(n: u32) -> Vec<BapFrame> {
        (0..n)
            .map(|i| {
                let mut f = BapFrame::new(i);
                f.set(BapId::new(38).unwrap(), (i as i32 % 40) * 900 - 9000);
                f.set(BapId::new(181).unwrap(), (i as i32) * 5); // root translation
                f
            })
            .collect()
    }

    #[test]
    fn split_and_assemble_is_bit_exact_in_any_chunking() {
        let (bytes, _) = encode(&frames(200), &EncoderConfig::default()).unwrap();
        for chunk in [1usize, 3, 7, 64, 100_000] {
            let mut split = PlaneSplitter::new();
            let mut planes = Vec::new();
            for c in bytes.chunks(chunk) {
                planes.extend(split.push(c).unwrap());
            }
            assert!(split.is_finished());
            let frames: u32 = planes.iter().map(|p| p.frames).sum();
            assert_eq!(frames, 200);
            let mut asm = StreamAssembler::new();
            planes.iter().for_each(|p| asm.push(p));
            assert_eq!(asm.finish(), bytes, "chunk {chunk}");
        }
    }

    /// A root far from the origin needs a placement offset (DECISIONS §1b); a live stream
    /// started at any later intra plane (a relay's late joiner) must decode the same root values.
    #[test]
    fn a_late_start_gets_the_placement_offset_too() {
        let far: Vec<BapFrame> = (0..100)
            .map(|i| {
                let mut f = BapFrame::new(i);
                f.set(BapId::new(38).unwrap(), (i as i32 % 40) * 900 - 9000);
                f.set(BapId::new(183).unwrap(), 9_000 + (i as i32) * 30); // 9 m and walking
                f
            })
            .collect();
        let cfg = EncoderConfig {
            intra_period: Some(25),
            low_delay: true,
            ..Default::default()
        };
        let (bytes, report) = encode(&far, &cfg).unwrap();
        assert_eq!(report.placements, 1);
        let all = decode(&bytes).unwrap().frames;
        let planes = PlaneSplitter::new().push(&bytes).unwrap();
        let intras: Vec<usize> = (0..planes.len()).filter(|&k| planes[k].is_intra).collect();
        assert!(intras.len() >= 3);
        for &k in &intras[1..] {
            let mut asm = StreamAssembler::new();
            planes[k..].iter().for_each(|p| asm.push(p));
            let tail = decode(&asm.finish()).unwrap().frames;
            let from = planes[k].frame as usize;
            for (a, b) in tail.iter().zip(&all[from..]) {
                assert_eq!(
                    a.iter().collect::<Vec<_>>(),
                    b.iter().collect::<Vec<_>>(),
                    "joined at plane {k}"
                );
            }
        }
    }

    #[test]
    fn a_stream_from_a_later_intra_plane_decodes() {
        let cfg = EncoderConfig {
            intra_period: Some(25),
            ..Default::default()
        };
        let (bytes, _) = encode(&frames(100), &cfg).unwrap();
        let all = decode(&bytes).unwrap().frames;
        let planes = PlaneSplitter::new().push(&bytes).unwrap();
        let k = planes
            .iter()
            .rposition(|p| p.is_intra)
            .expect("an intra plane");
        assert!(k > 0);
        let mut asm = StreamAssembler::new();
        planes[k..].iter().for_each(|p| asm.push(p));
        let tail = decode(&asm.finish()).unwrap().frames;
        let from = planes[k].frame as usize;
        assert_eq!(tail.len(), all.len() - from);
        for (a, b) in tail.iter().zip(&all[from..]) {
            assert_eq!(a.iter().collect::<Vec<_>>(), b.iter().collect::<Vec<_>>());
        }
    }
}
