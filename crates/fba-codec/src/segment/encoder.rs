//! The segment-mode encoder: frames in, one plane per 16-frame segment out.
//!
//! Shape as rav1e's `send_frame` (STYLE, rav1e): [`SegmentEncoder::push_frame`] answers
//! [`EncodeStatus::NeedMoreData`] until a segment is full, then codes it and reports
//! [`EncodeStatus::Coded`]; [`SegmentEncoder::finish`] codes the final partial segment with its
//! true length. Intra segments come every intra period (whole segments), and whenever the set of
//! coded BAPs grows; the others are inter segments, whose DCs are differences to the previous
//! segment's.
//!
//! Rate control ([`SegmentConfig::target_kbps`]): `bap_quant` changes only at intra segments, so
//! it is chosen there, for the whole intra period, from the segment at hand (latency stays one
//! segment): the finest quantiser whose price — the segment as intra plus the rest of the period
//! priced as this segment coded inter — fits the period's share of the rate plus what earlier
//! periods saved or overspent (within one period's share).

use super::block::{Block, block_bits};
use super::{CODING_TYPE_SEGMENT, SEG_LENGTH, Steps, quantise_segment, tables, write_segment_data};
use crate::error::EncodeError;
use crate::quant::MAX_BAP_QUANT;
use crate::syntax::{FrameRate, IntraBapHeader, PlaneHeader};
use fba_core::bits::{BitWriter, start_code};
use fba_core::{BapFrame, BapMask, GROUPS};

/// Settings of the segment encoder.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentConfig {
    /// Global quantiser, 0..=31 (MPEG4_BODY §3.5); ignored under rate control.
    pub bap_quant: u8,
    /// Frames from one intra segment to the next, rounded up to whole segments; `None`:
    /// [`crate::DEFAULT_INTRA_SECONDS`] of frames, as in predictive mode (one second under rate
    /// control, which picks `bap_quant` per intra period).
    pub intra_period: Option<u32>,
    /// Frames per second of the input.
    pub frame_rate: f64,
    /// Write `fba_object_plane_start_code` before every intra segment (DECISIONS §6).
    pub plane_start_codes: bool,
    /// Code only these BAPs (of those the input animates); `None`: all the input animates.
    pub mask: Option<BapMask>,
    /// Bit rate to stay within, kbit/s: `bap_quant` chosen per intra period.
    pub target_kbps: Option<f64>,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        SegmentConfig {
            bap_quant: crate::DEFAULT_BAP_QUANT,
            intra_period: None,
            frame_rate: crate::DEFAULT_FRAME_RATE,
            plane_start_codes: true,
            mask: None,
            target_kbps: None,
        }
    }
}

/// What [`SegmentEncoder::push_frame`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeStatus {
    /// The frame is buffered: the segment is not full yet.
    NeedMoreData,
    /// A segment was coded (its bytes are ready in [`SegmentEncoder::take_bytes`]).
    Coded(SegmentInfo),
}

/// About one coded segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SegmentInfo {
    /// Frames in it (16 but for the final one).
    pub frames: u8,
    /// Intra segment.
    pub is_intra: bool,
    /// Its `bap_quant`.
    pub bap_quant: u8,
    /// Bits of its plane (start code, headers and segment data).
    pub bits: u64,
}

/// What the encoder did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SegmentReport {
    /// Frames taken in.
    pub frames: u64,
    /// Segments (planes) written.
    pub segments: u64,
    /// Intra segments written.
    pub intra_segments: u64,
    /// Coefficient levels clamped to ±(2^35 − 1) (only for values near the ends of i32 at
    /// step 1).
    pub clipped: u64,
    /// Bytes of the stream (after `finish`).
    pub bytes: u64,
    /// How many intra periods were coded at each `bap_quant`.
    pub rate_quants: [u32; 32],
}

/// The decoder-side state the encoder tracks: the mask and quantiser of the last intra segment
/// and every coded BAP's last DC level (coding order).
#[derive(Clone, Debug)]
struct IntraState {
    mask: BapMask,
    bap_quant: u8,
    dc_levels: Vec<i64>,
}

/// Streaming segment encoder.
///
/// ```
/// use fba_codec::segment::{EncodeStatus, SegmentConfig, SegmentEncoder};
/// use fba_codec::decode;
/// use fba_core::{BapFrame, BapId};
///
/// let mut enc = SegmentEncoder::new(SegmentConfig { bap_quant: 1, ..Default::default() }).unwrap();
/// let mut coded = 0;
/// for i in 0..40u32 {
///     let mut f = BapFrame::new(i);
///     f.set(BapId::new(39).unwrap(), (i as i32 - 20) * 2000);
///     if let EncodeStatus::Coded(s) = enc.push_frame(&f).unwrap() {
///         assert_eq!(s.frames, 16);
///         coded += 1;
///     }
/// }
/// assert_eq!(coded, 2); // frames 0..16 and 16..32; 32..40 wait for finish()
/// let (bytes, report) = enc.finish().unwrap();
/// assert_eq!(report.segments, 3);
/// assert_eq!(decode(&bytes).unwrap().frames.len(), 40);
/// ```
pub struct SegmentEncoder {
    cfg: SegmentConfig,
    frame_rate: FrameRate,
    /// Segments per intra period.
    period: u32,
    w: BitWriter,
    prev: Option<BapFrame>,
    buf: Vec<BapFrame>,
    state: Option<IntraState>,
    /// Segments since the last intra segment (that one included).
    in_period: u32,
    report: SegmentReport,
    /// Rate control: bits saved (positive) or overspent so far.
    bucket: f64,
}

impl SegmentEncoder {
    /// A new encoder; writes the `fba_object_start_code`.
    pub fn new(cfg: SegmentConfig) -> Result<SegmentEncoder, EncodeError> {
        if cfg.bap_quant > MAX_BAP_QUANT {
            return Err(EncodeError::Config(format!(
                "bap_quant {} is outside 0..=31",
                cfg.bap_quant
            )));
        }
        if let Some(k) = cfg.target_kbps
            && !(k.is_finite() && k > 0.0)
        {
            return Err(EncodeError::Config(format!("target rate {k} kbps")));
        }
        let frame_rate = FrameRate::nearest(cfg.frame_rate).ok_or_else(|| {
            EncodeError::Config(format!(
                "frame rate {} cannot be coded (1/16 to 255 fps)",
                cfg.frame_rate
            ))
        })?;
        let frames = match cfg.intra_period {
            Some(0) => return Err(EncodeError::Config("intra period 0".into())),
            Some(p) => p as f64,
            None => {
                let seconds = if cfg.target_kbps.is_some() {
                    1.0
                } else {
                    crate::DEFAULT_INTRA_SECONDS
                };
                (cfg.frame_rate * seconds).ceil().max(1.0)
            }
        };
        let period = (frames / SEG_LENGTH as f64).ceil().max(1.0) as u32;
        let mut w = BitWriter::new();
        w.write_start_code_aligned(start_code::FBA_OBJECT);
        Ok(SegmentEncoder {
            cfg,
            frame_rate,
            period,
            w,
            prev: None,
            buf: Vec::with_capacity(SEG_LENGTH),
            state: None,
            in_period: 0,
            report: SegmentReport::default(),
            bucket: 0.0,
        })
    }

    /// Segments per intra period.
    pub fn intra_period_segments(&self) -> u32 {
        self.period
    }

    /// Takes one frame; codes a segment when this frame fills it. A BAP absent from the frame
    /// keeps its value from the frames before (DECISIONS §4).
    pub fn push_frame(&mut self, frame: &BapFrame) -> Result<EncodeStatus, EncodeError> {
        let f = crate::encoder::input_frame(
            frame,
            self.cfg.mask.as_ref(),
            self.prev.as_ref(),
            self.report.frames,
        );
        self.report.frames += 1;
        self.prev = Some(f.clone());
        self.buf.push(f);
        if self.buf.len() < SEG_LENGTH {
            return Ok(EncodeStatus::NeedMoreData);
        }
        let frames = std::mem::take(&mut self.buf);
        let info = self.encode_segment(&frames)?;
        Ok(EncodeStatus::Coded(info))
    }

    /// Takes the complete bytes written so far (for live output).
    pub fn take_bytes(&mut self) -> Vec<u8> {
        self.report.bytes += self.w.bit_pos() / 8;
        self.w.take_complete_bytes()
    }

    /// Codes the final partial segment (1..=15 frames, with its true length), writes the end
    /// code and returns the remaining bytes with the report.
    pub fn finish(mut self) -> Result<(Vec<u8>, SegmentReport), EncodeError> {
        let frames = std::mem::take(&mut self.buf);
        if !frames.is_empty() {
            self.encode_segment(&frames)?;
        }
        self.w.next_start_code();
        self.w.write_start_code_aligned(start_code::END);
        self.report.bytes += self.w.bit_pos() / 8;
        Ok((self.w.into_bytes(), self.report))
    }

    fn encode_segment(&mut self, frames: &[BapFrame]) -> Result<SegmentInfo, EncodeError> {
        // Held frames only grow their masks: the last frame's is the segment's.
        let mask = *frames[frames.len() - 1].mask();
        let intra = match &self.state {
            None => true,
            Some(s) => s.mask != mask || self.in_period >= self.period,
        };
        let q = match (intra, self.cfg.target_kbps, &self.state) {
            (true, Some(kbps), _) => self.choose_quant(frames, &mask, kbps),
            (true, None, _) => self.cfg.bap_quant,
            (false, _, Some(s)) => s.bap_quant,
            (false, _, None) => unreachable!("an inter segment follows an intra one"),
        };
        let start = self.w.bit_pos();
        let prev = if intra {
            None
        } else {
            self.state.as_ref().map(|s| s.dc_levels.as_slice())
        };
        let (blocks, dc_levels, clipped) = plan(frames, &mask, q, prev);
        self.report.clipped += clipped;
        if intra && self.cfg.plane_start_codes {
            self.w.next_start_code();
            self.w
                .write_start_code_aligned(start_code::FBA_OBJECT_PLANE);
        }
        write_plane(
            &mut self.w,
            intra,
            self.frame_rate,
            q,
            &mask,
            frames.len(),
            &blocks,
        );
        let bits = self.w.bit_pos() - start;
        if intra {
            self.in_period = 0;
            self.report.intra_segments += 1;
            if self.cfg.target_kbps.is_some() {
                self.report.rate_quants[q as usize] += 1;
            }
        }
        self.in_period += 1;
        self.report.segments += 1;
        if let Some(kbps) = self.cfg.target_kbps {
            self.bucket += kbps * 1000.0 * frames.len() as f64 / self.cfg.frame_rate - bits as f64;
        }
        self.state = Some(IntraState {
            mask,
            bap_quant: q,
            dc_levels,
        });
        Ok(SegmentInfo {
            frames: frames.len() as u8,
            is_intra: intra,
            bap_quant: q,
            bits,
        })
    }

    /// Rate control at an intra segment (see the module docs).
    fn choose_quant(&self, frames: &[BapFrame], mask: &BapMask, kbps: f64) -> u8 {
        let share =
            kbps * 1000.0 * (self.period as usize * SEG_LENGTH) as f64 / self.cfg.frame_rate;
        let budget = (share + self.bucket.clamp(-share, share)).max(0.0);
        let rest = (self.period - 1) as f64;
        let price = |q: u8| {
            let (blocks, dc_levels, _) = plan(frames, mask, q, None);
            let mut w = BitWriter::new();
            write_plane(
                &mut w,
                true,
                self.frame_rate,
                q,
                mask,
                frames.len(),
                &blocks,
            );
            // The same motion again as an inter segment: DC differences of 0.
            let (inter, _, _) = plan(frames, mask, q, Some(&dc_levels));
            let inter_bits: u64 = 4 + inter
                .iter()
                .map(|(d, a)| block_bits(tables::dc_inter(), tables::ac(), *d, a))
                .sum::<u64>();
            w.bit_pos() as f64 + 32.0 + rest * inter_bits as f64
        };
        (1..=MAX_BAP_QUANT)
            .find(|&q| price(q) <= budget)
            .unwrap_or(MAX_BAP_QUANT)
    }
}

/// The blocks of one segment at `q` (coding order), the new DC levels, and how many levels
/// were clamped. `prev`: the previous DC levels for an inter segment.
fn plan(
    frames: &[BapFrame],
    mask: &BapMask,
    q: u8,
    prev: Option<&[i64]>,
) -> (Vec<Block>, Vec<i64>, u64) {
    let mut blocks = Vec::with_capacity(mask.count());
    let mut dcs = Vec::with_capacity(mask.count());
    let mut clipped = 0;
    for g in &GROUPS {
        for id in mask.in_group(g) {
            let last = frames[frames.len() - 1].value_or_default(id) as f64;
            let x: [f64; SEG_LENGTH] = std::array::from_fn(|n| {
                frames
                    .get(n)
                    .map_or(last, |f| f.value_or_default(id) as f64)
            });
            let (dc, ac, cl) = quantise_segment(&x, Steps::of(id, q));
            clipped += cl as u64;
            let coded = match prev {
                Some(p) => dc - p[dcs.len()],
                None => dc,
            };
            blocks.push((coded, ac));
            dcs.push(dc);
        }
    }
    (blocks, dcs, clipped)
}

/// Writes one segment plane (after any start code): plane header, the intra header on intra
/// segments, the segment data.
fn write_plane(
    w: &mut BitWriter,
    intra: bool,
    frame_rate: FrameRate,
    q: u8,
    mask: &BapMask,
    len: usize,
    blocks: &[Block],
) {
    PlaneHeader {
        is_intra: intra,
        frame_rate: intra.then_some(frame_rate),
        time_code: None,
        skip_frames: 0,
    }
    .write(w);
    if intra {
        IntraBapHeader {
            bap_quant: q,
            mask: *mask,
            suggested_gender: false,
            coding_type: CODING_TYPE_SEGMENT,
            ranges: Default::default(),
        }
        .write(w);
    }
    write_segment_data(w, intra, len, blocks);
}

/// Encodes a whole sequence of frames in segment mode.
pub fn encode_segments(
    frames: &[BapFrame],
    cfg: &SegmentConfig,
) -> Result<(Vec<u8>, SegmentReport), EncodeError> {
    let mut enc = SegmentEncoder::new(cfg.clone())?;
    for f in frames {
        enc.push_frame(f)?;
    }
    enc.finish()
}
