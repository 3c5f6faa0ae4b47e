//! Decoding the FBA elementary stream (BAPs, predictive and segment mode).
//!
//! [`StreamingDecoder`] is the push core: bytes in, events out, the same frames however the input
//! is cut into chunks (STYLE §5). [`Decoder`] pulls from any `Read` on top of it.
//!
//! Decoding order (`spec/MPEG4_BODY.md` §3.6): `fba_object_start_code`; per plane an optional
//! plane start code (DECISIONS §6: accepted with and without), the plane header, the intra BAP
//! header on intra planes, one arithmetic segment, the rewind; user data between planes (placement
//! records, DECISIONS §1b); the end code 0x000001B1.
//!
//! Output (DECISIONS §4): every frame carries each BAP decoded so far; a BAP that is no longer
//! coded keeps its last value. Frames skipped before a plane (`skip_frames`) are output as
//! repeats of the previous frame (DECISIONS §9).
//!
//! Segment mode (`coding_type = 1`, [`crate::segment`]): an intra plane whose header says
//! `coding_type = 1` is an intra segment, and the P planes after it are inter segments. A
//! segment plane carries up to 16 frames; they are output one by one once the whole plane has
//! decoded (the mode's latency), the first with the plane's [`PlaneInfo`], the others with none.

use crate::arith::{AdaptiveModel, ArithDecoder, SegmentError, UniformModel};
use crate::error::DecodeError;
use crate::limits::Limits;
use crate::placement::{self, Placement, UserData};
use crate::quant::{qstep, range_bound};
use crate::segment::read::{SegBap, read_segment};
use crate::segment::{CODING_TYPE_SEGMENT, SEG_LENGTH, Steps};
use crate::syntax::{FrameRate, IntraBapHeader, PlaneHeader, RangeKind, TimeCode};
use fba_core::bits::{BitReader, EndOfData, SegmentEnd, start_code};
use fba_core::{BapFrame, BapId, BapMask, GROUPS, NUM_BAPS};
use std::io::Read;

/// What one call of [`StreamingDecoder::update`] produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decoded {
    /// Nothing yet: give the decoder more input.
    NeedMoreData,
    /// A frame is ready: read it with [`StreamingDecoder::frame`].
    Frame(FrameInfo),
    /// The end code was read; the stream is complete.
    End,
}

/// About a decoded frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameInfo {
    /// Frame number, 0-based, repeats included.
    pub number: u32,
    /// The plane that produced the frame; `None` for a repeat (a skipped frame) and for the
    /// frames of a segment after its first.
    pub plane: Option<PlaneInfo>,
}

/// About a decoded plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlaneInfo {
    /// `is_intra`.
    pub is_intra: bool,
    /// Absolute bit offset where the plane (its start code, if any) begins.
    pub start_bit: u64,
    /// Bits from `start_bit` to the end of the plane's arithmetic segment.
    pub bits: u64,
    /// Frames skipped before it.
    pub skip_frames: u32,
    /// Whether it came after a plane start code.
    pub start_code: bool,
    /// Frames the plane carries: 1 in predictive mode, the segment's length in segment mode.
    pub frames: u32,
}

/// The coding parameters of the last intra plane.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IntraInfo {
    /// `bap_quant`.
    pub bap_quant: u8,
    /// The coded BAPs.
    pub mask: BapMask,
    /// Per coded BAP in coding order: the intra and inter ranges in levels
    /// (`i_min, i_max, p_min, p_max`).
    pub ranges: Vec<(BapId, [i64; 4])>,
    /// `suggested_gender`.
    pub suggested_gender: bool,
    /// The time code, if sent.
    pub time_code: Option<TimeCode>,
    /// `coding_type`: 0 predictive, 1 segment mode (whose `ranges` are all 0: they bound
    /// nothing there).
    pub coding_type: u8,
}

/// Decoding state of one coded BAP (allocated only for coded BAPs), in coding order like
/// [`IntraInfo::ranges`], which holds its ranges.
///
/// Laid out for the P-plane loop, which touches every coded BAP once per plane: the step is
/// looked up once per intra plane and the placement offset once per placement record, and the
/// plane's new value and symbol wait here until the whole plane has decoded (so that an error
/// changes nothing).
#[derive(Clone, Debug)]
struct CodedBap {
    id: BapId,
    /// The current placement offset of this BAP (DECISIONS §1b; 0 but for the root translations).
    offset: i64,
    /// `max(qstep, 1)`: a level times this is its value (`qstep` 0 codes values as levels).
    step: i64,
    p_min: i64,
    model: AdaptiveModel,
    /// Decoder-side reconstruction, before any placement offset.
    value: i64,
    /// The value and symbol of the P plane being decoded (valid once it has decoded).
    next_value: i64,
    next_symbol: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    ObjectStart,
    Planes,
    Ended,
}

/// Counters over the stream so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamStats {
    /// Planes decoded.
    pub planes: u64,
    /// Intra planes decoded.
    pub intra_planes: u64,
    /// Frames output (repeats included).
    pub frames: u64,
    /// Frames output as repeats (`skip_frames`).
    pub skipped_frames: u64,
    /// Placement records read.
    pub placements: u64,
    /// Other user data skipped.
    pub user_data_skipped: u64,
    /// Planes that followed a plane start code.
    pub plane_start_codes: u64,
}

/// Push decoder: feed bytes with [`update`](Self::update), take frames as they complete.
///
/// ```
/// use fba_codec::{Decoded, EncoderConfig, StreamingDecoder, encode};
/// use fba_core::{BapFrame, BapId};
///
/// let frames: Vec<BapFrame> = (0..10)
///     .map(|i| {
///         let mut f = BapFrame::new(i);
///         f.set(BapId::new(38).unwrap(), 1000 * i as i32);
///         f
///     })
///     .collect();
/// let (bytes, _) = encode(&frames, &EncoderConfig::default()).unwrap();
/// let mut dec = StreamingDecoder::new();
/// let mut got = Vec::new();
/// for chunk in bytes.chunks(3) {
///     let mut rest = chunk;
///     loop {
///         let (used, ev) = dec.update(rest).unwrap();
///         rest = &rest[used..];
///         match ev {
///             Decoded::Frame(_) => got.push(dec.frame().clone()),
///             Decoded::NeedMoreData if rest.is_empty() => break,
///             Decoded::NeedMoreData => {}
///             Decoded::End => break,
///         }
///     }
/// }
/// assert!(dec.is_finished());
/// assert_eq!(got.len(), 10);
/// ```
#[derive(Clone, Debug)]
pub struct StreamingDecoder {
    limits: Limits,
    buf: Vec<u8>,
    /// Bit position in `buf`.
    pos: u64,
    /// Absolute bit offset of `buf[0]`.
    base: u64,
    phase: Phase,
    baps: Vec<CodedBap>,
    intra: Option<IntraInfo>,
    placement: Placement,
    frame_rate: Option<FrameRate>,
    current: BapFrame,
    next_number: u64,
    pending_repeats: u32,
    pending_plane: Option<PlaneInfo>,
    /// Whether the pending plane's values are already in `current` (a plane with no skipped
    /// frames before it writes them as it commits).
    pending_applied: bool,
    stats: StreamStats,
    failed: Option<String>,
    /// Segment mode: the coded BAPs' state (empty in predictive mode).
    seg_baps: Vec<SegBap>,
    /// Segment mode: the decoded values of the latest segment, per coded BAP.
    seg_values: Vec<[i64; SEG_LENGTH]>,
    /// Segment mode: frames in the latest segment and the next one to output.
    seg_len: usize,
    seg_next: usize,
}

impl Default for StreamingDecoder {
    fn default() -> Self {
        StreamingDecoder::new()
    }
}

type Step<T> = Result<T, DecodeError>;

fn is_need_more(e: &DecodeError) -> bool {
    matches!(e, DecodeError::Truncated { .. })
}

impl StreamingDecoder {
    /// A decoder with default [`Limits`].
    pub fn new() -> StreamingDecoder {
        StreamingDecoder::with_limits(Limits::default())
    }

    /// A decoder with the given limits.
    pub fn with_limits(limits: Limits) -> StreamingDecoder {
        StreamingDecoder {
            limits,
            buf: Vec::new(),
            pos: 0,
            base: 0,
            phase: Phase::ObjectStart,
            baps: Vec::new(),
            intra: None,
            placement: Placement::default(),
            frame_rate: None,
            current: BapFrame::new(0),
            next_number: 0,
            pending_repeats: 0,
            pending_plane: None,
            pending_applied: false,
            stats: StreamStats::default(),
            failed: None,
            seg_baps: Vec::new(),
            seg_values: Vec::new(),
            seg_len: 0,
            seg_next: 0,
        }
    }

    /// Takes in bytes and returns how many it used and what is ready.
    ///
    /// Call again with the unused rest (or the next chunk) until it returns
    /// [`Decoded::NeedMoreData`] with all of its input used. After an error the decoder stays
    /// failed.
    pub fn update(&mut self, data: &[u8]) -> Result<(usize, Decoded), DecodeError> {
        if let Some(msg) = &self.failed {
            return Err(DecodeError::Malformed {
                element: "stream",
                bit: self.base + self.pos,
                detail: Some(format!("decoder stopped after an earlier error: {msg}")),
            });
        }
        match self.next_event() {
            Ok(Decoded::NeedMoreData) => {}
            Ok(ev) => return Ok((0, ev)),
            Err(e) => return Err(self.fail(e)),
        }
        if data.is_empty() {
            return Ok((0, Decoded::NeedMoreData));
        }
        self.compact();
        let room = self
            .limits
            .max_buffered_bytes
            .saturating_sub(self.buf.len());
        if room == 0 {
            let e = DecodeError::Limit {
                what: "bytes buffered for one plane",
                bit: self.base + self.pos,
            };
            return Err(self.fail(e));
        }
        let take = data.len().min(room);
        self.buf.extend_from_slice(&data[..take]);
        match self.next_event() {
            Ok(ev) => Ok((take, ev)),
            Err(e) => Err(self.fail(e)),
        }
    }

    /// Declares the end of the input: an error unless the stream ended with its end code.
    pub fn finish(&self) -> Result<(), DecodeError> {
        if let Some(msg) = &self.failed {
            return Err(DecodeError::Malformed {
                element: "stream",
                bit: self.base + self.pos,
                detail: Some(msg.clone()),
            });
        }
        match self.phase {
            Phase::Ended => Ok(()),
            Phase::ObjectStart => Err(DecodeError::Truncated {
                what: "fba_object_start_code",
                bit: self.base + self.pos,
            }),
            Phase::Planes => Err(DecodeError::Truncated {
                what: "plane or end code (0x000001B1)",
                bit: self.base + self.pos,
            }),
        }
    }

    /// True once the end code has been read.
    pub fn is_finished(&self) -> bool {
        self.phase == Phase::Ended
    }

    /// The latest frame (valid after [`Decoded::Frame`]).
    pub fn frame(&self) -> &BapFrame {
        &self.current
    }

    /// Frames per second of the latest intra plane that sent one.
    pub fn frame_rate(&self) -> Option<FrameRate> {
        self.frame_rate
    }

    /// Coding parameters of the latest intra plane.
    pub fn intra_info(&self) -> Option<&IntraInfo> {
        self.intra.as_ref()
    }

    /// Counters so far.
    pub fn stats(&self) -> StreamStats {
        self.stats
    }

    /// The current placement offsets (DECISIONS §1b).
    pub fn placement(&self) -> Placement {
        self.placement
    }

    /// Absolute bit position of the next unread bit.
    pub fn bit_position(&self) -> u64 {
        self.base + self.pos
    }

    /// Bytes of decoding state held for the coded BAPs (models and per-BAP state), excluding the
    /// input buffer and the output frame.
    pub fn state_bytes(&self) -> usize {
        self.seg_baps.capacity() * std::mem::size_of::<SegBap>()
            + self.seg_values.capacity() * std::mem::size_of::<[i64; SEG_LENGTH]>()
            + self.baps.capacity() * std::mem::size_of::<CodedBap>()
            + self
                .baps
                .iter()
                .map(|b| b.model.heap_bytes())
                .sum::<usize>()
    }

    fn fail(&mut self, e: DecodeError) -> DecodeError {
        self.failed = Some(e.to_string());
        e
    }

    fn compact(&mut self) {
        let byte = (self.pos / 8) as usize;
        if byte > 0 && byte * 2 >= self.buf.len() {
            self.buf.drain(..byte);
            self.pos -= 8 * byte as u64;
            self.base += 8 * byte as u64;
        }
    }

    fn emit(&mut self, plane: Option<PlaneInfo>) -> Step<Decoded> {
        if self.next_number >= self.limits.max_frames {
            return Err(DecodeError::Limit {
                what: "frames per stream",
                bit: self.base + self.pos,
            });
        }
        let number = self.next_number as u32;
        self.current.number = number;
        self.next_number += 1;
        self.stats.frames += 1;
        Ok(Decoded::Frame(FrameInfo { number, plane }))
    }

    fn next_event(&mut self) -> Step<Decoded> {
        loop {
            if self.pending_repeats > 0 {
                self.pending_repeats -= 1;
                self.stats.skipped_frames += 1;
                return self.emit(None);
            }
            if let Some(p) = self.pending_plane.take() {
                if self.is_segment_mode() {
                    self.apply_segment_frame(0);
                    self.seg_next = 1;
                } else if !self.pending_applied {
                    self.apply_values();
                }
                return self.emit(Some(p));
            }
            if self.seg_next < self.seg_len {
                self.apply_segment_frame(self.seg_next);
                self.seg_next += 1;
                return self.emit(None);
            }
            match self.phase {
                Phase::Ended => return Ok(Decoded::End),
                Phase::ObjectStart => {
                    let b = &self.buf[(self.pos / 8) as usize..];
                    if b.len() < 4 {
                        if b.iter().zip([0u8, 0, 1]).any(|(&x, y)| x != y) {
                            return Err(DecodeError::malformed_because(
                                "fba_object_start_code",
                                self.base + self.pos,
                                "not an FBA stream (expected 0x000001BA)".into(),
                            ));
                        }
                        return Ok(Decoded::NeedMoreData);
                    }
                    if !start_code::is_prefix(b)
                        || !matches!(b[3], start_code::FBA_OBJECT | start_code::FBA_OBJECT_OLD)
                    {
                        return Err(DecodeError::malformed_because(
                            "fba_object_start_code",
                            self.base + self.pos,
                            format!(
                                "not an FBA stream: starts with {:02X} {:02X} {:02X} {:02X} (expected 00 00 01 BA)",
                                b[0], b[1], b[2], b[3]
                            ),
                        ));
                    }
                    self.pos += 32;
                    self.phase = Phase::Planes;
                }
                Phase::Planes => match self.boundary() {
                    Ok(Some(ev)) => return Ok(ev),
                    Ok(None) => {}
                    Err(e) if is_need_more(&e) => return Ok(Decoded::NeedMoreData),
                    Err(e) => return Err(e),
                },
            }
        }
    }

    /// At a plane boundary: a start code, user data, or a plane. `Ok(None)` to loop again.
    fn boundary(&mut self) -> Step<Option<Decoded>> {
        let r = {
            let mut r = BitReader::new(&self.buf);
            r.seek(self.pos);
            r
        };
        let found = start_code::probe(&r).map_err(|e| DecodeError::Truncated {
            what: "start code",
            bit: self.base + e.at_bit,
        })?;
        let start_bit = self.base + self.pos;
        match found {
            None => {
                self.plane(self.pos, start_bit, false)?;
                Ok(None)
            }
            Some(f) => match f.code {
                start_code::END => {
                    self.pos = f.after;
                    self.phase = Phase::Ended;
                    Ok(Some(Decoded::End))
                }
                start_code::FBA_OBJECT_PLANE | start_code::FBA_OBJECT_PLANE_OLD => {
                    self.plane(f.after, start_bit, true)?;
                    Ok(None)
                }
                start_code::USER_DATA => {
                    self.user_data(f.after)?;
                    Ok(None)
                }
                start_code::FBA_OBJECT | start_code::FBA_OBJECT_OLD => {
                    Err(DecodeError::Unsupported {
                        what: "a second fba_object_start_code inside a stream",
                        bit: self.base + f.after - 32,
                    })
                }
                _ => Err(DecodeError::malformed_because(
                    "start code",
                    self.base + f.after - 32,
                    format!("0x000001{:02X} is not expected in an FBA stream", f.code),
                )),
            },
        }
    }

    fn user_data(&mut self, after: u64) -> Step<()> {
        let start = (after / 8) as usize;
        let limit = self.limits.max_user_data_bytes;
        let window = &self.buf[start..];
        let end = window.windows(3).position(start_code::is_prefix);
        let Some(len) = end else {
            if window.len() > limit + 2 {
                return Err(DecodeError::Limit {
                    what: "user data length",
                    bit: self.base + after,
                });
            }
            return Err(DecodeError::Truncated {
                what: "user data",
                bit: self.base + 8 * self.buf.len() as u64,
            });
        };
        if len > limit {
            return Err(DecodeError::Limit {
                what: "user data length",
                bit: self.base + after,
            });
        }
        match placement::parse(&window[..len]) {
            Ok(UserData::Placement(p)) => {
                self.placement = p;
                for b in &mut self.baps {
                    b.offset = p.offset(b.id);
                }
                self.stats.placements += 1;
            }
            Ok(UserData::Other) => self.stats.user_data_skipped += 1,
            Err(detail) => {
                return Err(DecodeError::malformed_because(
                    "fba-placement user data",
                    self.base + after,
                    detail,
                ));
            }
        }
        self.pos = 8 * (start + len) as u64;
        Ok(())
    }

    /// Decodes one plane whose header starts at `at` (bit position in the buffer). On success
    /// the state is committed and the plane's frame queued; on any error nothing changes.
    fn plane(&mut self, at: u64, start_bit: u64, start_code: bool) -> Step<()> {
        let base = self.base;
        let buf = std::mem::take(&mut self.buf);
        let res = self.plane_inner(&buf, at, base, start_bit, start_code);
        self.buf = buf;
        res
    }

    fn plane_inner(
        &mut self,
        buf: &[u8],
        at: u64,
        base: u64,
        start_bit: u64,
        start_code: bool,
    ) -> Step<()> {
        let mut r = BitReader::new(buf);
        r.seek(at);
        let header = PlaneHeader::read(&mut r, base, self.limits.max_skip_frames)?;
        // A segment may carry 16 frames: count them all against the limit.
        let carried = if header.is_intra || !self.is_segment_mode() {
            1
        } else {
            SEG_LENGTH as u64
        };
        if self.next_number + header.skip_frames as u64 + carried > self.limits.max_frames {
            return Err(DecodeError::Limit {
                what: "frames per stream",
                bit: base + at,
            });
        }
        // Frames skipped before the plane repeat the current frame: only without them may the
        // plane write its values into it right away.
        self.pending_applied = false;
        let mut frames = 1;
        if header.is_intra {
            self.intra_plane(&mut r, &header, base)?;
            if self.is_segment_mode() {
                frames = self.seg_len as u32;
            }
        } else {
            if self.intra.is_none() {
                return Err(DecodeError::malformed_because(
                    "is_intra",
                    base + at,
                    "a P plane before the first intra plane".into(),
                ));
            }
            if self.is_segment_mode() {
                self.inter_segment(&mut r, base)?;
                frames = self.seg_len as u32;
            } else {
                self.p_plane(&mut r, base, header.skip_frames == 0)?;
            }
        }
        self.pos = r.pos();
        self.stats.planes += 1;
        if start_code {
            self.stats.plane_start_codes += 1;
        }
        self.pending_repeats = header.skip_frames;
        self.pending_plane = Some(PlaneInfo {
            is_intra: header.is_intra,
            start_bit,
            bits: base + r.pos() - start_bit,
            skip_frames: header.skip_frames,
            start_code,
            frames,
        });
        Ok(())
    }

    /// True when the latest intra plane was an intra segment.
    fn is_segment_mode(&self) -> bool {
        self.intra
            .as_ref()
            .is_some_and(|i| i.coding_type == CODING_TYPE_SEGMENT)
    }

    /// An intra segment after its intra BAP header: fresh per-BAP state, then the segment.
    fn intra_segment(
        &mut self,
        r: &mut BitReader<'_>,
        header: &PlaneHeader,
        h: IntraBapHeader,
        base: u64,
    ) -> Step<()> {
        let mut baps = Vec::with_capacity(h.mask.count());
        for g in &GROUPS {
            for id in h.mask.in_group(g) {
                baps.push(SegBap {
                    id,
                    steps: Steps::of(id, h.bap_quant),
                    dc_level: 0,
                });
            }
        }
        let seg = read_segment(r, base, true, &baps)?;
        // Commit.
        let ranges = baps.iter().map(|b| (b.id, [0i64; 4])).collect();
        self.seg_baps = baps;
        self.commit_segment(seg);
        self.baps.clear();
        self.intra = Some(IntraInfo {
            bap_quant: h.bap_quant,
            mask: h.mask,
            ranges,
            suggested_gender: h.suggested_gender,
            time_code: header.time_code,
            coding_type: CODING_TYPE_SEGMENT,
        });
        if header.frame_rate.is_some() {
            self.frame_rate = header.frame_rate;
        }
        self.stats.intra_planes += 1;
        Ok(())
    }

    /// An inter segment for the current BAPs.
    fn inter_segment(&mut self, r: &mut BitReader<'_>, base: u64) -> Step<()> {
        let seg = read_segment(r, base, false, &self.seg_baps)?;
        self.commit_segment(seg);
        Ok(())
    }

    fn commit_segment(&mut self, seg: crate::segment::read::DecodedSegment) {
        for (b, &dc) in self.seg_baps.iter_mut().zip(&seg.dc_levels) {
            b.dc_level = dc;
        }
        self.seg_values = seg.values;
        self.seg_len = seg.len;
        self.seg_next = 0;
    }

    /// Writes frame `i` of the latest segment into the output frame (with any placement offset,
    /// saturated to i32: a reconstruction may overshoot the input's range by its error bound).
    fn apply_segment_frame(&mut self, i: usize) {
        for (b, v) in self.seg_baps.iter().zip(&self.seg_values) {
            let x = v[i] + self.placement.offset(b.id);
            self.current
                .set(b.id, x.clamp(i32::MIN as i64, i32::MAX as i64) as i32);
        }
    }

    /// An intra plane after its plane header: the intra BAP header, the intra values, then the
    /// commit of the new per-BAP state (models reset over the new P ranges, in the old memory).
    fn intra_plane(&mut self, r: &mut BitReader<'_>, header: &PlaneHeader, base: u64) -> Step<()> {
        let intra = IntraBapHeader::read(r, base)?;
        if intra.coding_type == CODING_TYPE_SEGMENT {
            return self.intra_segment(r, header, intra, base);
        }
        let info = self.intra_ranges(&intra, base + r.pos())?;
        let q = info.bap_quant;
        // Intra values: uniform models over the intra range (DECISIONS §9 *Models*).
        let seg_at = base + r.pos();
        let mut dec = ArithDecoder::start(r).map_err(|e| trunc(e, base))?;
        let mut values = Vec::with_capacity(info.ranges.len());
        for &(id, [i_min, i_max, ..]) in &info.ranges {
            let n = (i_max - i_min + 1) as u32;
            let k = dec
                .decode(r, &UniformModel::new(n))
                .map_err(|e| seg_err(e, base, seg_at))?;
            values.push((k as i64 + i_min) * qstep(id, q).max(1));
        }
        let end = dec.finish(r);
        stuffing_error(&end, base)?;
        for (&(id, _), &v) in info.ranges.iter().zip(&values) {
            if !fits(v + self.placement.offset(id)) {
                return Err(DecodeError::malformed_because(
                    "bap value",
                    base + end.end_pos,
                    format!("{id} reconstructs beyond 32 bits"),
                ));
            }
        }
        // Commit, reusing the old state's memory (its models' tables in particular).
        self.baps.truncate(info.ranges.len());
        self.baps.reserve_exact(info.ranges.len() - self.baps.len());
        for (i, (&(id, [.., p_min, p_max]), &value)) in info.ranges.iter().zip(&values).enumerate()
        {
            let n = (p_max - p_min + 1) as u32;
            let (step, offset) = (qstep(id, q).max(1), self.placement.offset(id));
            match self.baps.get_mut(i) {
                Some(b) => {
                    b.model.reset(n);
                    (b.id, b.offset, b.step, b.p_min) = (id, offset, step, p_min);
                    (b.value, b.next_value, b.next_symbol) = (value, value, 0);
                }
                None => self.baps.push(CodedBap {
                    id,
                    offset,
                    step,
                    p_min,
                    model: AdaptiveModel::new(n),
                    value,
                    next_value: value,
                    next_symbol: 0,
                }),
            }
        }
        self.seg_baps.clear();
        self.seg_len = 0;
        self.seg_next = 0;
        self.intra = Some(IntraInfo {
            time_code: header.time_code,
            ..info
        });
        if header.frame_rate.is_some() {
            self.frame_rate = header.frame_rate;
        }
        self.stats.intra_planes += 1;
        Ok(())
    }

    /// A P plane after its plane header: one symbol per coded BAP, then, once the segment and
    /// every value have checked out, the new values and the model updates (and the values into
    /// the output frame when `apply`).
    ///
    /// Not inlined: in a function of its own the decoding loop gets the registers to itself
    /// (fewer spills, BENCHMARKS.md *Codec speed and state*).
    #[inline(never)]
    fn p_plane(&mut self, r: &mut BitReader<'_>, base: u64, apply: bool) -> Step<()> {
        let seg_at = base + r.pos();
        let mut dec = ArithDecoder::start(r).map_err(|e| trunc(e, base))?;
        let mut overflow = false;
        // A local copy, which the compiler keeps in registers through the loop.
        let mut bits = r.clone();
        for b in self.baps.iter_mut() {
            let k = dec
                .decode(&mut bits, &b.model)
                .map_err(|e| seg_err(e, base, seg_at))?;
            let v = b.value + (k as i64 + b.p_min) * b.step;
            b.next_value = v;
            b.next_symbol = k as u32;
            overflow |= !fits(v + b.offset);
        }
        *r = bits;
        let end = dec.finish(r);
        stuffing_error(&end, base)?;
        if overflow {
            // The first BAP in coding order that overflowed.
            let too_big = |b: &&CodedBap| !fits(b.next_value + b.offset);
            if let Some(b) = self.baps.iter().find(too_big) {
                return Err(DecodeError::malformed_because(
                    "bap value",
                    base + end.end_pos,
                    format!("{} reconstructs to {}, beyond 32 bits", b.id, b.next_value),
                ));
            }
        }
        // Commit: adapt the models after the plane (each is used once per plane).
        for b in self.baps.iter_mut() {
            b.value = b.next_value;
            b.model.update(b.next_symbol as usize);
            if apply {
                self.current.set(b.id, (b.value + b.offset) as i32);
            }
        }
        self.pending_applied = apply;
        Ok(())
    }

    /// The ranges of a new intra plane, per coded BAP in coding order: from the header, or kept
    /// in level units from the previous intra plane (DECISIONS §9 *Ranges*).
    fn intra_ranges(&self, h: &IntraBapHeader, bit: u64) -> Step<IntraInfo> {
        let q = h.bap_quant;
        // The bound of each 5-bit range value at this quantiser.
        let bounds: [i64; 32] = std::array::from_fn(|v| range_bound(v as u32, q));
        // Where each BAP of the previous intra plane is in its ranges, when a set is not sent.
        let old: &[(BapId, [i64; 4])] = self.intra.as_ref().map_or(&[], |i| &i.ranges);
        let mut prev_at = [u16::MAX; NUM_BAPS];
        if h.ranges.iter().any(Option::is_none) {
            for (i, (id, _)) in old.iter().enumerate() {
                prev_at[id.slot()] = i as u16;
            }
        }
        let mut ranges = Vec::with_capacity(h.mask.count());
        for g in &GROUPS {
            for id in h.mask.in_group(g) {
                let prev = old.get(prev_at[id.slot()] as usize).map(|(_, r)| r);
                let pick = |kind: RangeKind| -> Step<i64> {
                    match &h.ranges[kind as usize] {
                        Some(set) => {
                            let bound = bounds[usize::from(set[id.slot()] & 31)];
                            Ok(match kind {
                                RangeKind::IntraMin | RangeKind::InterMin => -bound,
                                _ => bound,
                            })
                        }
                        None => match prev {
                            Some(&[i_min, i_max, p_min, p_max]) => Ok(match kind {
                                RangeKind::IntraMax => i_max,
                                RangeKind::IntraMin => i_min,
                                RangeKind::InterMax => p_max,
                                RangeKind::InterMin => p_min,
                            }),
                            None => Err(DecodeError::Unsupported {
                                what: "a range set that is not sent for a BAP with no earlier range (the standard's default ranges are not available)",
                                bit,
                            }),
                        },
                    }
                };
                let (i_min, i_max) = (pick(RangeKind::IntraMin)?, pick(RangeKind::IntraMax)?);
                let (p_min, p_max) = (pick(RangeKind::InterMin)?, pick(RangeKind::InterMax)?);
                ranges.push((id, [i_min, i_max, p_min, p_max]));
            }
        }
        Ok(IntraInfo {
            bap_quant: q,
            mask: h.mask,
            ranges,
            suggested_gender: h.suggested_gender,
            time_code: None,
            coding_type: h.coding_type,
        })
    }

    fn apply_values(&mut self) {
        for b in &self.baps {
            self.current.set(b.id, (b.value + b.offset) as i32);
        }
    }
}

fn fits(v: i64) -> bool {
    i32::try_from(v).is_ok()
}

fn stuffing_error(end: &SegmentEnd, base: u64) -> Step<()> {
    match end.stuffing_violation_at {
        Some(p) => Err(DecodeError::malformed_because(
            "arithmetic segment",
            base + p,
            "0 where a stuffing 1 must follow 22 zeros".into(),
        )),
        None => Ok(()),
    }
}

fn trunc(e: EndOfData, base: u64) -> DecodeError {
    DecodeError::Truncated {
        what: "arithmetic segment",
        bit: base + e.at_bit,
    }
}

fn seg_err(e: SegmentError, base: u64, seg_at: u64) -> DecodeError {
    match e {
        SegmentError::End(e) => trunc(e, base),
        SegmentError::Corrupt => DecodeError::malformed_because(
            "arithmetic segment",
            seg_at,
            "the code register left its interval".into(),
        ),
    }
}

/// Pull decoder over any reader (STYLE §5).
///
/// ```no_run
/// let file = std::fs::File::open("walk.fba").unwrap();
/// let mut dec = fba_codec::Decoder::new(std::io::BufReader::new(file));
/// while let Some(frame) = dec.next_frame().unwrap() {
///     println!("{:?}", frame);
/// }
/// ```
pub struct Decoder<R: Read> {
    inner: R,
    core: StreamingDecoder,
    chunk: Vec<u8>,
    start: usize,
    len: usize,
    eof: bool,
}

/// Bytes read from the input at a time.
pub const READ_CHUNK: usize = 8192;

impl<R: Read> Decoder<R> {
    /// A decoder reading from `inner`, with default limits.
    pub fn new(inner: R) -> Decoder<R> {
        Decoder::with_limits(inner, Limits::default())
    }

    /// A decoder with the given limits.
    pub fn with_limits(inner: R, limits: Limits) -> Decoder<R> {
        Decoder {
            inner,
            core: StreamingDecoder::with_limits(limits),
            chunk: vec![0; READ_CHUNK],
            start: 0,
            len: 0,
            eof: false,
        }
    }

    /// The next frame, or `None` after the end code.
    pub fn next_frame(&mut self) -> Result<Option<BapFrame>, DecodeError> {
        Ok(self.next_frame_info()?.map(|_| self.core.frame().clone()))
    }

    /// Like [`next_frame`](Self::next_frame) but without copying the frame: read it with
    /// [`frame`](Self::frame).
    pub fn next_frame_info(&mut self) -> Result<Option<FrameInfo>, DecodeError> {
        loop {
            let (used, ev) = self
                .core
                .update(&self.chunk[self.start..self.start + self.len])?;
            self.start += used;
            self.len -= used;
            match ev {
                Decoded::Frame(info) => return Ok(Some(info)),
                Decoded::End => return Ok(None),
                Decoded::NeedMoreData => {
                    if self.len > 0 {
                        continue;
                    }
                    if self.eof {
                        self.core.finish()?;
                        return Ok(None);
                    }
                    let n = loop {
                        match self.inner.read(&mut self.chunk) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => return Err(e.into()),
                        }
                    };
                    self.start = 0;
                    self.len = n;
                    if n == 0 {
                        self.eof = true;
                    }
                }
            }
        }
    }

    /// The latest frame.
    pub fn frame(&self) -> &BapFrame {
        self.core.frame()
    }

    /// The streaming core (frame rate, intra parameters, counters).
    pub fn core(&self) -> &StreamingDecoder {
        &self.core
    }
}

/// Decodes a whole stream held in memory.
pub fn decode(bytes: &[u8]) -> Result<DecodedStream, DecodeError> {
    let mut dec = Decoder::new(bytes);
    let mut frames = Vec::new();
    while let Some(f) = dec.next_frame()? {
        frames.push(f);
    }
    Ok(DecodedStream {
        frames,
        fps: dec.core().frame_rate().map(|r| r.fps()),
        stats: dec.core().stats(),
    })
}

/// A decoded stream.
#[derive(Clone, Debug)]
pub struct DecodedStream {
    /// Every frame, repeats included.
    pub frames: Vec<BapFrame>,
    /// Frames per second, if the stream sent a frame rate.
    pub fps: Option<f64>,
    /// Counters.
    pub stats: StreamStats,
}
