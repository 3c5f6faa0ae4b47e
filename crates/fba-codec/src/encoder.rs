//! Encoding BAP frames into an FBA elementary stream (predictive mode).
//!
//! The encoder works one *intra period* at a time: it buffers the frames up to the next intra
//! plane, chooses the ranges from their data (DECISIONS §5), then writes the intra plane and the
//! P planes. Its remedies for values the syntax cannot hold, in order (DECISIONS §5, §9
//! *Out of range*, §1b):
//!
//! 1. `bap_quant = 0` (unquantised) holds only ±1860 units; a period that needs more is coded at
//!    `bap_quant = 1` (counted in [`EncodeReport::quant_fallbacks`]);
//! 2. a root translation out of the intra reach (±3.72 m) is re-based with a placement record;
//! 3. an angle out of the intra reach is wrapped to (−π, π], the same rotation
//!    ([`EncodeReport::wrapped`]);
//! 4. a frame whose difference overflows the widest P range starts a new intra plane;
//! 5. only what none of these can code is clipped, and counted ([`EncodeReport::clipped`]).
//!
//! It also keeps fba's streams readable by decoders that follow the sources literally
//! (DECISIONS §9): a short P plane that a literal `nextbits_bytealigned()` would take for
//! stuffing before a start code is coded as an intra plane instead.

use crate::arith::{AdaptiveModel, ArithEncoder, UniformModel};
use crate::error::EncodeError;
use crate::placement::Placement;
use crate::quant::{MAX_BAP_QUANT, QuantScaling, dequantise, quantise};
use crate::syntax::{FrameRate, IntraBapHeader, PlaneHeader, RangeSet};

mod joint;
mod live;

use fba_core::bap::wrap_angle;
use fba_core::bits::{BitWriter, start_code};
use fba_core::{BapFrame, BapId, BapMask, GROUPS};
pub use joint::{JOINT_MAX_QUANT, Sensitivity, SensitivityRef};
use joint::{JointScratch, choose_in_place};

/// Encoder settings.
#[derive(Clone, Debug, PartialEq)]
pub struct EncoderConfig {
    /// Global quantiser, 0..=31 (0 = unquantised; MPEG4_BODY §3.5).
    pub bap_quant: u8,
    /// Frames from one intra plane to the next; `None`: [`DEFAULT_INTRA_SECONDS`] of frames at a
    /// fixed quantiser, one second with `target_kbps` (two below 2 kbps) or `low_delay`
    /// (rounded up).
    pub intra_period: Option<u32>,
    /// Frames per second of the input.
    pub frame_rate: f64,
    /// Write `fba_object_plane_start_code` before every intra plane (DECISIONS §6).
    pub plane_start_codes: bool,
    /// Code a frame whose quantised values equal the previous frame's as a skipped frame.
    pub skip_unchanged: bool,
    /// Code only these BAPs (of those the input animates); `None`: all the input animates.
    pub mask: Option<BapMask>,
    /// How `bap_quant` scales the steps: the standard's table, or the paper's linear scaling
    /// (an experiment for size comparisons only: a standard decoder does not read it back).
    pub scaling: QuantScaling,
    /// Bandwidth-driven encoding: the bit rate to stay within, kbit/s. Per intra period the
    /// encoder leaves out the BAPs that do not move, picks the finest `bap_quant` whose bits fit
    /// the budget (priced by encoding and rolling back), and below what `bap_quant` 31 reaches
    /// codes held frames as skipped and drops the BAPs that matter least (`weights`).
    /// `bap_quant` is then ignored.
    pub target_kbps: Option<f64>,
    /// Importance of each BAP for rate control, indexed by BAP index (0 unused), e.g. the lever
    /// arm of its joint in metres; `None`: all equal.
    pub weights: Option<Vec<f32>>,
    /// Encoder-side error budget, in centimetres of body displacement: each BAP's decoded
    /// trajectory may stray from the input by up to `tolerance_cm × 1000 / weight` BAP units
    /// (its lever arm from `weights` converts; never less than half a step). The encoder then
    /// keeps a BAP's level at 0 while the input stays within that budget and otherwise takes the
    /// level nearest 0 that brings it back within — a dead zone that follows the lever arm, so a
    /// BAP that moves little of the body takes coarser decisions. It costs the decoder nothing
    /// (the levels are ordinary levels). `None`: plain rounding (error ≤ half a step).
    pub tolerance_cm: Option<f64>,
    /// Low delay: write each frame's plane as soon as the frame arrives (no look-ahead), choosing
    /// ranges and, with `target_kbps`, the quantiser from the frames already seen. `false`: buffer
    /// one intra period and choose from its own frames (more exact, one period of delay).
    pub low_delay: bool,
    /// Joint level choice ([`joint`]): how each BAP moves the measured points of the body, so
    /// that a frame's levels are chosen together (each within one step of its input) for the
    /// smallest object-space error instead of each rounded on its own. It costs the decoder
    /// nothing. `None`: plain rounding. Not combined with `tolerance_cm`.
    pub sensitivity: Option<SensitivityRef>,
}

/// Rate control: the share of a period's budget that savings or overspending of earlier periods
/// may move into the next. Small, so that every 2-second window, even one straddling intra
/// periods, stays within ±10 % of the target: measured on the corpus, 1.0 let a window reach 1.34×
/// the target, 0.1 keeps the worst at 1.11× (BENCHMARKS.md, *Rate control*).
pub const RATE_CARRY: f64 = 0.05;

/// Seconds from one intra plane to the next under rate control (offline and live). Measured on
/// the corpus (BENCHMARKS.md, *Rate control*): against one second, two take p99 from 0.69 to
/// 0.55 cm at 8 kbit/s and from 23.8 to 14.3 cm at 2 kbit/s offline, every 2-s window within
/// +5 %; four seconds let a window reach 2.1× the target (a period's quantiser outlives the
/// window it is planned for).
pub const RATE_PERIOD_SECONDS: f64 = 2.0;

/// The highest rate over any window of `window_s` seconds of a stream sent frame by frame:
/// `sizes[i]` bytes left the encoder when frame `i` was pushed (`Encoder::take_bytes` after
/// each `push_frame`), `fps` frames per second; kbit/s. A stream shorter than one window is
/// measured over its whole length, at the window's duration.
pub fn worst_window_kbps(sizes: &[usize], fps: f64, window_s: f64) -> f64 {
    let w = ((window_s * fps).round() as usize).max(1);
    let worst = if sizes.len() <= w {
        sizes.iter().sum::<usize>()
    } else {
        sizes
            .windows(w)
            .map(|s| s.iter().sum::<usize>())
            .max()
            .unwrap_or(0)
    };
    8.0 * worst as f64 / window_s / 1000.0
}

/// Seconds from one intra plane to the next when encoding at a fixed quantiser without low
/// delay. Measured on the corpus at `bap_quant` 1: 1 s 397 bits/frame, 2 s 366, 4 s 343, 10 s
/// 324, at the same error (BENCHMARKS.md). Four seconds take most of the gain while a reader
/// that seeks or resynchronises still finds an intra plane every few seconds.
pub const DEFAULT_INTRA_SECONDS: f64 = 4.0;

/// Default global quantiser: step 340 (about 0.19°) for most joints.
pub const DEFAULT_BAP_QUANT: u8 = 2;
/// Default frame rate when the input does not say.
pub const DEFAULT_FRAME_RATE: f64 = 25.0;

impl Default for EncoderConfig {
    fn default() -> Self {
        EncoderConfig {
            bap_quant: DEFAULT_BAP_QUANT,
            intra_period: None,
            frame_rate: DEFAULT_FRAME_RATE,
            plane_start_codes: true,
            skip_unchanged: false,
            mask: None,
            scaling: QuantScaling::Standard,
            target_kbps: None,
            weights: None,
            tolerance_cm: None,
            low_delay: false,
            sensitivity: None,
        }
    }
}

/// What the encoder did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EncodeReport {
    /// Frames taken in.
    pub frames: u64,
    /// Planes written.
    pub planes: u64,
    /// Intra planes written.
    pub intra_planes: u64,
    /// Frames coded as skipped (repeats).
    pub skipped_frames: u64,
    /// Levels the joint level choice moved off the nearest ([`EncoderConfig::sensitivity`]).
    pub joint_levels: u64,
    /// Quantised levels chosen: intra values and P differences (including P planes a
    /// start-code cure later recoded).
    pub chosen_levels: u64,
    /// Placement records written.
    pub placements: u64,
    /// Values clipped because no remedy could code them.
    pub clipped: u64,
    /// Angles wrapped to (−π, π] to fit an intra range.
    pub wrapped: u64,
    /// Intra periods coded at `bap_quant` 1 because 0 could not hold their values.
    pub quant_fallbacks: u64,
    /// Intra planes added because a difference overflowed the widest P range.
    pub overflow_intra: u64,
    /// Low delay with a rate: P levels held to their range, the rest caught up by later frames
    /// (an intra plane would cost more).
    pub catch_up: u64,
    /// Low delay with a rate: intra planes put off because the rate window had no room for them.
    pub postponed_intra: u64,
    /// Low delay with a rate: frames repeated because their plane would have taken a rate
    /// window over its cap (`WINDOW_CAP`).
    pub window_skips: u64,
    /// Low delay with a rate: BAPs held (level 0) in a P plane so that it fits its rate window.
    pub window_holds: u64,
    /// Short P planes recoded as intra planes so that literal readers do not take them for
    /// stuffing (DECISIONS §9).
    pub stuffing_guard_intra: u64,
    /// P planes recoded as intra planes because their bits would read as a start code
    /// (DECISIONS §9 *Start-code alignment*).
    pub start_code_guard_intra: u64,
    /// Segments ending in 21 zeros (a literal 14-bit rewind could misread what follows).
    pub rewind_hazards: u64,
    /// Bytes of the stream (after `finish`).
    pub bytes: u64,
    /// Rate control: how many periods were coded at each `bap_quant`.
    pub rate_quants: [u32; 32],
}

/// Streaming encoder: push frames, take bytes, finish.
///
/// ```
/// use fba_codec::{Encoder, EncoderConfig, decode};
/// use fba_core::{BapFrame, BapId};
///
/// let mut enc = Encoder::new(EncoderConfig { bap_quant: 1, ..Default::default() }).unwrap();
/// for i in 0..50u32 {
///     let mut f = BapFrame::new(i);
///     f.set(BapId::new(39).unwrap(), (i as i32 - 25) * 2000); // right elbow
///     enc.push_frame(&f).unwrap();
/// }
/// let (bytes, report) = enc.finish().unwrap();
/// assert_eq!(report.intra_planes, 1); // 50 frames: within the first 4-second period
/// let back = decode(&bytes).unwrap();
/// assert_eq!(back.frames.len(), 50);
/// ```
pub struct Encoder {
    cfg: EncoderConfig,
    frame_rate: FrameRate,
    period: usize,
    w: BitWriter,
    prev: Option<BapFrame>,
    buf: Vec<BapFrame>,
    placement: Placement,
    pending_skip: u32,
    report: EncodeReport,
    /// What the decoder holds for each BAP (index), after the planes written so far.
    decoded: Vec<Option<i64>>,
    /// Rate control: the BAPs to code in the period being encoded (`None`: all).
    period_mask: Option<BapMask>,
    /// Rate control: this period rounds its levels although `sensitivity` is set (see
    /// [`Encoder::encode_period_rate`]).
    round_period: bool,
    /// Rate control: bits saved (positive) or overspent so far.
    bucket: f64,
    /// Rate control: the quantiser of the last period.
    last_rate_quant: u8,
    /// Low-delay mode's state.
    live: live::LiveState,
}

/// One coded BAP within a period.
struct Track {
    id: BapId,
    qstep: i64,
    /// Error budget in BAP units (≥ half a step; see [`EncoderConfig::tolerance_cm`]).
    tol: i64,
    /// Target values, one per frame of the period (after wrapping and placement).
    x: Vec<i64>,
}

/// A period's plan: levels for every frame.
struct Plan {
    bap_quant: u8,
    tracks: Vec<Track>,
    intra_levels: Vec<i64>,
    /// `levels[t-1][i]` for P frame t; `None` when frame t is skipped.
    p_levels: Vec<Option<Vec<i64>>>,
    /// Frames of the input period this plan codes (a P overflow cuts it short).
    len: usize,
    placement: Option<Placement>,
    clipped: u64,
    wrapped: u64,
    overflow_cut: bool,
    quant_fallback: bool,
    /// The decoder's value of each coded BAP after the plan's last frame.
    finals: Vec<(BapId, i64)>,
    /// Levels the joint choice moved off the nearest.
    joint_levels: u64,
}

impl Plan {
    fn fits(&self) -> bool {
        self.clipped == 0 && !self.overflow_cut
    }
}

impl Encoder {
    /// A new encoder; writes the `fba_object_start_code`.
    pub fn new(cfg: EncoderConfig) -> Result<Encoder, EncodeError> {
        if cfg.bap_quant > MAX_BAP_QUANT {
            return Err(EncodeError::Config(format!(
                "bap_quant {} is outside 0..=31",
                cfg.bap_quant
            )));
        }
        let frame_rate = FrameRate::nearest(cfg.frame_rate).ok_or_else(|| {
            EncodeError::Config(format!(
                "frame rate {} cannot be coded (1/16 to 255 fps)",
                cfg.frame_rate
            ))
        })?;
        let period = match cfg.intra_period {
            Some(0) => return Err(EncodeError::Config("intra period 0".into())),
            Some(p) => p as usize,
            // Rate control works RATE_PERIOD_SECONDS at a time, live streams without a rate a
            // second at a time (a joiner waits at most that long). Stored streams space intra
            // planes out: the adaptive models restart at every intra plane, and relearning them
            // is a large part of the bits (DEFAULT_INTRA_SECONDS).
            None => {
                let seconds = match cfg.target_kbps {
                    Some(_) => RATE_PERIOD_SECONDS,
                    None if cfg.low_delay => 1.0,
                    None => DEFAULT_INTRA_SECONDS,
                };
                (cfg.frame_rate * seconds).ceil().max(1.0) as usize
            }
        };
        let mut w = BitWriter::new();
        w.write_start_code_aligned(start_code::FBA_OBJECT);
        Ok(Encoder {
            cfg,
            frame_rate,
            period,
            w,
            prev: None,
            buf: Vec::with_capacity(period),
            placement: Placement::default(),
            pending_skip: 0,
            report: EncodeReport::default(),
            decoded: vec![None; fba_core::NUM_BAPS + 1],
            period_mask: None,
            round_period: false,
            bucket: 0.0,
            last_rate_quant: 8,
            live: live::LiveState::default(),
        })
    }

    /// The frame rate as it is coded.
    pub fn coded_frame_rate(&self) -> FrameRate {
        self.frame_rate
    }

    /// Takes one frame. A BAP absent from it keeps its value from the frames before
    /// (DECISIONS §4); frames are taken as consecutive, whatever their numbers.
    pub fn push_frame(&mut self, frame: &BapFrame) -> Result<(), EncodeError> {
        let f = input_frame(
            frame,
            self.cfg.mask.as_ref(),
            self.prev.as_ref(),
            self.report.frames,
        );
        self.report.frames += 1;
        if self.cfg.low_delay {
            self.prev = Some(f.clone());
            return self.live_push(f);
        }
        let grows = self
            .buf
            .first()
            .is_some_and(|first| first.mask() != f.mask());
        if grows || self.buf.len() >= self.period {
            let period = std::mem::take(&mut self.buf);
            self.encode_period(&period, false)?;
        }
        self.prev = Some(f.clone());
        self.buf.push(f);
        Ok(())
    }

    /// Takes the complete bytes written so far (for live output). The rest follows from later
    /// calls and from [`finish`](Self::finish).
    pub fn take_bytes(&mut self) -> Vec<u8> {
        self.report.bytes += self.w.bit_pos() / 8;
        self.live.note_taken(8 * (self.w.bit_pos() / 8));
        self.w.take_complete_bytes()
    }

    /// Codes what is buffered, writes the end code and returns the remaining bytes with the
    /// report.
    pub fn finish(mut self) -> Result<(Vec<u8>, EncodeReport), EncodeError> {
        if self.cfg.low_delay {
            self.live_finish()?;
        }
        let period = std::mem::take(&mut self.buf);
        self.encode_period(&period, true)?;
        self.w.next_start_code();
        self.w.write_start_code_aligned(start_code::END);
        self.report.bytes += self.w.bit_pos() / 8;
        Ok((self.w.into_bytes(), self.report))
    }

    fn encode_period(&mut self, frames: &[BapFrame], is_last: bool) -> Result<(), EncodeError> {
        if frames.is_empty() {
            return Ok(());
        }
        match self.cfg.target_kbps {
            Some(kbps) if self.period_mask.is_none() => {
                self.encode_period_rate(frames, is_last, kbps)
            }
            _ => self.encode_period_plain(frames, is_last),
        }
    }

    fn encode_period_plain(
        &mut self,
        frames: &[BapFrame],
        is_last: bool,
    ) -> Result<(), EncodeError> {
        let mut rest = frames;
        while !rest.is_empty() {
            let plan = self.plan(rest, is_last)?;
            let n = plan.len;
            self.write_plan(&plan, &rest[..n], is_last && n == rest.len())?;
            rest = &rest[n..];
        }
        Ok(())
    }

    /// Chooses quantiser, placement, wrapping and levels for the frames of one period.
    fn plan(&self, frames: &[BapFrame], is_last: bool) -> Result<Plan, EncodeError> {
        let plan = self.plan_at(frames, self.cfg.bap_quant, is_last)?;
        if self.cfg.bap_quant == 0 && !plan.fits() {
            let mut p1 = self.plan_at(frames, 1, is_last)?;
            p1.quant_fallback = true;
            return Ok(p1);
        }
        Ok(plan)
    }

    /// Plans at `q`.
    fn plan_at(&self, frames: &[BapFrame], q: u8, is_last: bool) -> Result<Plan, EncodeError> {
        let mask = self.coded_mask(&frames[0]);
        let sc = self.cfg.scaling;
        let lmax = sc.max_level(q);
        let mut overflow_cut = false;
        let mut clipped = 0u64;
        let mut wrapped = 0u64;
        // Placement: re-base the coded root translations when the intra value is out of reach.
        let mut placement = self.placement;
        let mut new_placement = None;
        let roots: Vec<BapId> = mask
            .iter()
            .filter(|b| b.info().axis.is_translation())
            .collect();
        let out_of_reach = |p: &Placement| {
            roots.iter().any(|&b| {
                quantise(first_value(frames, b) - p.offset(b), sc.qstep(b, q)).abs() > lmax
            })
        };
        if out_of_reach(&placement) {
            for &b in &roots {
                let v = first_value(frames, b);
                placement.set(b, (v as f64 / 1000.0).round() as i64 * 1000);
            }
            new_placement = Some(placement);
        }
        let mut tracks = Vec::with_capacity(mask.count());
        for g in &GROUPS {
            for id in mask.in_group(g) {
                let off = placement.offset(id);
                let qs = sc.qstep(id, q);
                let mut x: Vec<i64> = frames
                    .iter()
                    .map(|f| f.value_or_default(id) as i64 - off)
                    .collect();
                if quantise(x[0], qs).abs() > lmax && id.is_angle() {
                    let w = wrap_angle(x[0]);
                    if w != x[0] {
                        let delta = w - x[0];
                        for v in &mut x {
                            *v += delta;
                        }
                        wrapped += 1;
                    }
                }
                let tol = self.tolerance(id, qs);
                tracks.push(Track {
                    id,
                    qstep: qs,
                    tol,
                    x,
                });
            }
        }
        // Intra levels, then the closed loop over the P frames.
        let joint = self.joint_choice(q);
        let ids: Vec<BapId> = tracks.iter().map(|t| t.id).collect();
        let mut scratch = JointScratch::default();
        let mut joint_levels = 0u64;
        let mut intra_levels = Vec::with_capacity(tracks.len());
        for t in &tracks {
            let mut l = quantise(t.x[0], t.qstep);
            if l.abs() > lmax {
                l = l.clamp(-lmax, lmax);
                clipped += 1;
            }
            intra_levels.push(l);
        }
        if let Some(sens) = joint {
            let spec = |i: usize| (tracks[i].x[0], tracks[i].qstep, -lmax, lmax);
            joint_levels += choose_in_place(
                sens,
                &frames[0],
                &ids,
                &mut intra_levels,
                spec,
                &mut scratch,
            );
        }
        let mut rec: Vec<i64> = tracks
            .iter()
            .zip(&intra_levels)
            .map(|(t, &l)| dequantise(l, t.qstep))
            .collect();
        let mut p_levels = Vec::with_capacity(frames.len().saturating_sub(1));
        let mut len = frames.len();
        'frames: for ti in 1..frames.len() {
            let mut levels = Vec::with_capacity(tracks.len());
            for (i, t) in tracks.iter().enumerate() {
                let l = level_within(t.x[ti] - rec[i], t.qstep, t.tol);
                if l.abs() > lmax {
                    // DECISIONS §9: turn this P plane into an intra plane.
                    len = ti;
                    overflow_cut = true;
                    break 'frames;
                }
                levels.push(l);
            }
            if let Some(sens) = joint {
                let spec = |i: usize| (tracks[i].x[ti] - rec[i], tracks[i].qstep, -lmax, lmax);
                joint_levels +=
                    choose_in_place(sens, &frames[ti], &ids, &mut levels, spec, &mut scratch);
            }
            for (i, t) in tracks.iter().enumerate() {
                rec[i] += dequantise(levels[i], t.qstep);
                let out = rec[i] + placement.offset(t.id);
                if i32::try_from(out).is_err() {
                    return Err(EncodeError::Value {
                        bap: t.id,
                        frame: frames[ti].number,
                    });
                }
            }
            let final_frame = is_last && ti == frames.len() - 1;
            let skip = self.cfg.skip_unchanged && !final_frame && levels.iter().all(|&l| l == 0);
            p_levels.push(if skip { None } else { Some(levels) });
        }
        for t in &mut tracks {
            t.x.truncate(len);
        }
        let finals = tracks
            .iter()
            .zip(&rec)
            .map(|(t, &r)| (t.id, r + placement.offset(t.id)))
            .collect();
        Ok(Plan {
            bap_quant: q,
            tracks,
            intra_levels,
            p_levels,
            len,
            placement: new_placement,
            clipped,
            wrapped,
            overflow_cut,
            quant_fallback: false,
            finals,
            joint_levels,
        })
    }

    /// The sensitivity for joint level choice, when it applies ([`EncoderConfig::sensitivity`]).
    /// At `bap_quant` up to [`joint::JOINT_MAX_QUANT`], without `tolerance_cm`.
    fn joint_choice(&self, bap_quant: u8) -> Option<&dyn Sensitivity> {
        match (&self.cfg.sensitivity, self.cfg.tolerance_cm) {
            (Some(s), None) if joint::applies(bap_quant) && !self.round_period => Some(&*s.0),
            _ => None,
        }
    }

    /// The error budget of `id` in BAP units at step `qstep` ([`EncoderConfig::tolerance_cm`]).
    fn tolerance(&self, id: BapId, qstep: i64) -> i64 {
        tolerance(&self.cfg, id, qstep)
    }

    /// The BAPs coded for a period starting with `first`: what it holds, within the rate
    /// controller's choice.
    fn coded_mask(&self, first: &BapFrame) -> BapMask {
        let mut m = *first.mask();
        if let Some(pm) = &self.period_mask {
            for id in first.mask().iter() {
                if !pm.contains(id) {
                    m.remove(id);
                }
            }
        }
        m
    }

    fn write_plan(
        &mut self,
        plan: &Plan,
        frames: &[BapFrame],
        is_last: bool,
    ) -> Result<(), EncodeError> {
        let q = plan.bap_quant;
        self.report.clipped += plan.clipped;
        self.report.wrapped += plan.wrapped;
        self.report.overflow_intra += plan.overflow_cut as u64;
        self.report.quant_fallbacks += plan.quant_fallback as u64;
        self.report.joint_levels += plan.joint_levels;
        // Ranges from the data (DECISIONS §5, §9 *Ranges*: the smallest v covering it).
        let mut i_max: Box<RangeSet> = Box::new([0; fba_core::NUM_BAPS]);
        let mut i_min = i_max.clone();
        let mut p_max = i_max.clone();
        let mut p_min = i_max.clone();
        let mut bounds = Vec::with_capacity(plan.tracks.len());
        for (i, t) in plan.tracks.iter().enumerate() {
            let l = plan.intra_levels[i];
            let (mut lo, mut hi) = (0i64, 0i64);
            for levels in plan.p_levels.iter().flatten() {
                lo = lo.min(levels[i]);
                hi = hi.max(levels[i]);
            }
            let sc = self.cfg.scaling;
            let v = |need: i64| {
                sc.range_v_for(need, q)
                    .expect("levels are within max_level") as u8
            };
            let s = t.id.slot();
            i_max[s] = v(l.max(0));
            i_min[s] = v((-l).max(0));
            p_max[s] = v(hi);
            p_min[s] = v(-lo);
            let b = |vv: u8| sc.range_bound(vv as u32, q);
            bounds.push((-b(i_min[s]), b(i_max[s]), -b(p_min[s]), b(p_max[s])));
        }
        let mask = self.coded_mask(&frames[0]);
        let ranges = [i_max, i_min, p_max, p_min];
        let intra: Vec<(i64, i64, i64)> = bounds
            .iter()
            .zip(&plan.intra_levels)
            .map(|(&(lo, hi, _, _), &l)| (lo, hi, l))
            .collect();
        self.write_intra_plane(q, mask, ranges, &intra, plan.placement);
        // P planes with adaptive models (DECISIONS §9 *Models*).
        let mut models: Vec<AdaptiveModel> = bounds
            .iter()
            .map(|&(_, _, lo, hi)| AdaptiveModel::new((hi - lo + 1) as u32))
            .collect();
        let last_written = plan.p_levels.iter().rposition(Option::is_some);
        for (k, levels) in plan.p_levels.iter().enumerate() {
            let Some(levels) = levels else {
                self.pending_skip += 1;
                self.report.skipped_frames += 1;
                continue;
            };
            let start = self.w.bit_pos();
            let ph = PlaneHeader {
                is_intra: false,
                frame_rate: None,
                time_code: None,
                skip_frames: self.pending_skip,
            };
            let last_of_period = Some(k) == last_written;
            let checkpoint = (self.w.bit_pos(), self.pending_skip);
            ph.write(&mut self.w);
            let mut enc = ArithEncoder::new();
            for (i, m) in models.iter().enumerate() {
                enc.encode(&mut self.w, m, (levels[i] - bounds[i].2) as usize);
            }
            enc.flush(&mut self.w);
            let end = self.w.bit_pos();
            // DECISIONS §9 *Start-code alignment*, two hazards, both cured by coding this frame
            // as an intra plane (which starts with `1` or a real start code) and the rest of the
            // period after it as a new period:
            // 1. a literal reader takes a P plane that lies inside one byte before a start code
            //    for stuffing (a start code follows the last plane of a period, conservatively);
            // 2. a P plane whose first bits are `next_start_code()` stuffing followed by an
            //    emulated 0x000001 prefix reads as a start code to fba's own reader.
            let literal = last_of_period && start % 8 != 0 && end < (start / 8 + 1) * 8;
            let emulated = emulates_start_code(&self.w, start);
            if literal || emulated {
                self.w.truncate(checkpoint.0);
                self.pending_skip = checkpoint.1;
                if literal {
                    self.report.stuffing_guard_intra += 1;
                } else {
                    self.report.start_code_guard_intra += 1;
                }
                return self.encode_period(&frames[k + 1..], is_last);
            }
            if enc.trailing_zero_run() >= 21 {
                self.report.rewind_hazards += 1;
            }
            for (i, m) in models.iter_mut().enumerate() {
                m.update((levels[i] - bounds[i].2) as usize);
            }
            self.pending_skip = 0;
            self.report.planes += 1;
            self.report.chosen_levels += levels.len() as u64;
        }
        for &(id, v) in &plan.finals {
            self.decoded[id.index() as usize] = Some(v);
        }
        Ok(())
    }

    /// Writes an intra plane: placement record or plane start code, the plane header, the intra
    /// BAP header, and each coded BAP's level `l` (uniform within `lo..=hi`) in coding order.
    fn write_intra_plane(
        &mut self,
        q: u8,
        mask: BapMask,
        ranges: [Box<RangeSet>; 4],
        levels: &[(i64, i64, i64)],
        placement: Option<Placement>,
    ) {
        let [i_max, i_min, p_max, p_min] = ranges;
        let header = IntraBapHeader {
            bap_quant: q,
            mask,
            suggested_gender: false,
            coding_type: 0,
            ranges: [Some(i_max), Some(i_min), Some(p_max), Some(p_min)],
        };
        // Placement record, then the plane start code (DECISIONS §1b, §6). A live stream (low
        // delay, with start codes) repeats an offset in force before every intra plane, so that
        // each is a join point: a receiver that starts there (a relay's late joiner) gets the
        // root offset too. Stored streams write a record only where the offset changes (as the
        // conformance vectors do).
        let repeat = (self.cfg.low_delay
            && self.cfg.plane_start_codes
            && self.placement != Placement::default())
        .then_some(self.placement);
        if let Some(p) = placement.or(repeat) {
            self.w.next_start_code();
            self.w.write_start_code_aligned(start_code::USER_DATA);
            self.w.write_bytes_aligned(&p.to_payload());
            self.w
                .write_start_code_aligned(start_code::FBA_OBJECT_PLANE);
            self.report.placements += placement.is_some() as u64;
            self.placement = p;
        } else if self.cfg.plane_start_codes {
            self.w.next_start_code();
            self.w
                .write_start_code_aligned(start_code::FBA_OBJECT_PLANE);
        }
        let ph = PlaneHeader {
            is_intra: true,
            frame_rate: Some(self.frame_rate),
            time_code: None,
            skip_frames: self.pending_skip,
        };
        ph.write(&mut self.w);
        self.pending_skip = 0;
        header.write(&mut self.w);
        let mut enc = ArithEncoder::new();
        for &(lo, hi, l) in levels {
            let n = (hi - lo + 1) as u32;
            enc.encode(&mut self.w, &UniformModel::new(n), (l - lo) as usize);
        }
        enc.flush(&mut self.w);
        if enc.trailing_zero_run() >= 21 {
            self.report.rewind_hazards += 1;
        }
        self.report.planes += 1;
        self.report.intra_planes += 1;
        self.report.chosen_levels += levels.len() as u64;
    }

    /// Rate control for one period (see [`EncoderConfig::target_kbps`]).
    fn encode_period_rate(
        &mut self,
        frames: &[BapFrame],
        is_last: bool,
        kbps: f64,
    ) -> Result<(), EncodeError> {
        let seconds = frames.len() as f64 / self.cfg.frame_rate;
        let share = kbps * 1000.0 * seconds;
        // Carry what earlier periods saved or overspent, within RATE_CARRY of a period's worth.
        let carry = RATE_CARRY * share;
        let budget = (share + self.bucket.clamp(-carry, carry)).max(0.0);
        let saved = (self.cfg.bap_quant, self.cfg.skip_unchanged);
        // A BAP that stays within its budget of what the decoder holds is left out (it costs
        // nothing and loses nothing).
        let strays = self.strays(frames[0].mask(), frames);
        let cfg = self.cfg.clone();
        let start = self.last_rate_quant.clamp(1, MAX_BAP_QUANT);
        let mut price = |q: u8, k: usize, m: &BapMask| {
            if k > 1 {
                let sub = subsample(frames, k, is_last);
                self.price(&sub, is_last, q, true, m)
            } else {
                self.price(frames, is_last, q, false, m)
            }
        };
        let (mut q, k, mut m, _) = rate_choice(&cfg, start, budget, &strays, &mut price)?;
        // Joint levels cost more bits than rounding at the same step, and stop above
        // JOINT_MAX_QUANT: when the finest joint step did not fit, the same step rounded (cheaper)
        // comes before the next step up (without it, clips landed up to 25 % under 4 kbit/s).
        if self.cfg.sensitivity.is_some() && k == 1 && q == JOINT_MAX_QUANT + 1 {
            self.round_period = true;
            let mr = moving_mask(&cfg, &strays, q - 1);
            if self.price(frames, is_last, q - 1, false, &mr)? <= budget {
                q -= 1;
                m = mr;
            } else {
                self.round_period = false;
            }
        }
        let held = (k > 1).then(|| subsample(frames, k, is_last));
        let skip = k > 1;
        let frames = held.as_deref().unwrap_or(frames);
        self.last_rate_quant = q;
        let start = self.w.bit_pos();
        self.cfg.bap_quant = q;
        self.cfg.skip_unchanged = skip;
        self.period_mask = Some(m);
        let res = self.encode_period_plain(frames, is_last);
        self.period_mask = None;
        self.round_period = false;
        (self.cfg.bap_quant, self.cfg.skip_unchanged) = saved;
        res?;
        self.report.rate_quants[q as usize] += 1;
        self.bucket += share - (self.w.bit_pos() - start) as f64;
        Ok(())
    }

    /// How far each BAP of `mask` strays over `frames` from what the decoder holds (never sent:
    /// as far as can be).
    fn strays(&self, mask: &BapMask, frames: &[BapFrame]) -> Vec<(BapId, i64)> {
        mask.iter()
            .map(|id| {
                let held = self.decoded[id.index() as usize];
                let d = frames.iter().map(|f| match held {
                    Some(h) => (f.value_or_default(id) as i64 - h).abs(),
                    None => i64::MAX / 4,
                });
                (id, d.max().unwrap_or(0))
            })
            .collect()
    }

    /// Bits a period would take with these choices: encodes it, measures, rolls back.
    fn price(
        &mut self,
        frames: &[BapFrame],
        is_last: bool,
        q: u8,
        skip: bool,
        mask: &BapMask,
    ) -> Result<f64, EncodeError> {
        let checkpoint = (
            self.w.bit_pos(),
            self.pending_skip,
            self.placement,
            self.report,
            self.cfg.bap_quant,
            self.cfg.skip_unchanged,
        );
        let decoded = self.decoded.clone();
        self.cfg.bap_quant = q;
        self.cfg.skip_unchanged = skip;
        self.period_mask = Some(*mask);
        let res = self.encode_period_plain(frames, is_last);
        let bits = (self.w.bit_pos() - checkpoint.0) as f64;
        self.w.truncate(checkpoint.0);
        (
            self.pending_skip,
            self.placement,
            self.report,
            self.cfg.bap_quant,
            self.cfg.skip_unchanged,
        ) = (
            checkpoint.1,
            checkpoint.2,
            checkpoint.3,
            checkpoint.4,
            checkpoint.5,
        );
        self.decoded = decoded;
        self.period_mask = None;
        res.map(|_| bits)
    }
}

/// True when the plane written from bit `start` to the writer's end would be taken for a start
/// code by [`start_code::probe`], whatever follows it. What fba writes after a plane begins with
/// `1` (an intra plane without start code) or `01` (a P plane header, `next_start_code()`
/// stuffing or 0x7F), so both continuations are tried.
fn emulates_start_code(w: &BitWriter, start: u64) -> bool {
    let bytes = w.as_bytes();
    let first = (start / 8) as usize;
    let end = w.bit_pos();
    // Only the first 5 bytes from the plane's start can form stuffing plus a prefix.
    let stop = end.min(8 * first as u64 + 64);
    ["1", "01"].iter().any(|suffix| {
        let mut t = BitWriter::new();
        for i in 8 * first as u64..stop {
            t.write_bit(bytes[(i / 8) as usize] & (0x80 >> (i % 8)) != 0);
        }
        if stop == end {
            for c in suffix.chars() {
                t.write_bit(c == '1');
            }
        }
        while t.bit_pos() < 8 * 6 {
            t.write_bit(true);
        }
        let data = t.into_bytes();
        let mut r = fba_core::bits::BitReader::new(&data);
        r.seek(start % 8);
        matches!(start_code::probe(&r), Ok(Some(_)))
    })
}

/// The rate controller's choice for one period (see [`EncoderConfig::target_kbps`]): the
/// finest `bap_quant` whose price fits `budget`, walking from `start` (motion changes slowly, so
/// usually two or three pricings); below what `bap_quant` 31 reaches, every `k`-th frame coded
/// and the others repeated (skipped frames cost a few bits each), for `k` up to a third of a
/// second; only then the BAPs that matter least (weight × how far they move) left out. Returns
/// `(bap_quant, k, mask, moving)`, `moving` the BAPs that stray beyond their budget at that
/// quantiser (`mask` less any left out for the rate); `price(q, k, mask)` is the bits of the
/// period so coded. `strays`:
/// how far each BAP of the input strays from what the decoder holds; a BAP within its budget
/// is left out at no cost.
/// The BAPs of `strays` that stray beyond their budget at `q` (rate control codes those).
fn moving_mask(cfg: &EncoderConfig, strays: &[(BapId, i64)], q: u8) -> BapMask {
    let mut m = BapMask::empty();
    for &(id, d) in strays {
        if d > tolerance(cfg, id, cfg.scaling.qstep(id, q)) {
            m.insert(id);
        }
    }
    m
}

fn rate_choice(
    cfg: &EncoderConfig,
    start: u8,
    budget: f64,
    strays: &[(BapId, i64)],
    price: &mut dyn FnMut(u8, usize, &BapMask) -> Result<f64, EncodeError>,
) -> Result<(u8, usize, BapMask, BapMask), EncodeError> {
    let weight = |id: BapId| {
        cfg.weights
            .as_ref()
            .and_then(|w| w.get(id.index() as usize))
            .copied()
            .unwrap_or(1.0) as f64
    };
    let stray = |id: BapId| strays.iter().find(|s| s.0 == id).map(|s| s.1).unwrap_or(0);
    let moving = |q: u8| moving_mask(cfg, strays, q);
    let m = moving(start);
    if price(start, 1, &m)? <= budget {
        let mut choice = (start, 1, m, m);
        let mut q = start;
        while q > 1 {
            let m = moving(q - 1);
            if price(q - 1, 1, &m)? > budget {
                break;
            }
            q -= 1;
            choice = (q, 1, m, m);
        }
        return Ok(choice);
    }
    for q in start + 1..=MAX_BAP_QUANT {
        let m = moving(q);
        if price(q, 1, &m)? <= budget {
            return Ok((q, 1, m, m));
        }
    }
    let m = moving(MAX_BAP_QUANT);
    let max_k = ((cfg.frame_rate / 3.0).round() as usize).max(2);
    for k in [2usize, 3, 4, 6, 8, 12, 16, 24, 32]
        .into_iter()
        .filter(|&k| k <= max_k)
    {
        if price(MAX_BAP_QUANT, k, &m)? <= budget {
            return Ok((MAX_BAP_QUANT, k, m, m));
        }
    }
    let all = m;
    let mut m = m;
    let mut order: Vec<BapId> = m.iter().collect();
    order.sort_by(|a, b| {
        (weight(*a) * stray(*a) as f64).total_cmp(&(weight(*b) * stray(*b) as f64))
    });
    let mut dropped = 0;
    loop {
        let bits = price(MAX_BAP_QUANT, max_k, &m)?;
        if bits <= budget || m.is_empty() {
            break;
        }
        let n = (m.count() / 4).max(1);
        for id in order.iter().skip(dropped).take(n) {
            m.remove(*id);
        }
        dropped += n;
    }
    Ok((MAX_BAP_QUANT, max_k, m, all))
}

/// The frames with every frame but each `k`-th (and the stream's last) replaced by the frame
/// before it, so that the encoder codes them as skipped frames (repeats).
fn subsample(frames: &[BapFrame], k: usize, is_last: bool) -> Vec<BapFrame> {
    let mut out: Vec<BapFrame> = Vec::with_capacity(frames.len());
    for (t, f) in frames.iter().enumerate() {
        let keep = t % k == 0 || (is_last && t + 1 == frames.len());
        match out.last() {
            Some(prev) if !keep => {
                let mut g = prev.clone();
                g.number = f.number;
                out.push(g);
            }
            _ => out.push(f.clone()),
        }
    }
    out
}

/// An input frame as both encoders take it: only the BAPs of `mask` (when one is set), BAPs
/// absent from it held from `prev` (DECISIONS §4), numbered `number` (frames are taken as
/// consecutive, whatever their numbers).
pub(crate) fn input_frame(
    frame: &BapFrame,
    mask: Option<&BapMask>,
    prev: Option<&BapFrame>,
    number: u64,
) -> BapFrame {
    let mut f = frame.clone();
    if let Some(mask) = mask {
        for id in frame.mask().iter() {
            if !mask.contains(id) {
                f.clear(id);
            }
        }
    }
    if let Some(p) = prev {
        f.hold_from(p);
    }
    f.number = number as u32;
    f
}

/// The error budget of `id` in BAP units at step `qstep` ([`EncoderConfig::tolerance_cm`]).
fn tolerance(cfg: &EncoderConfig, id: BapId, qstep: i64) -> i64 {
    let half = qstep / 2;
    let Some(cm) = cfg.tolerance_cm else {
        return half;
    };
    let w = cfg
        .weights
        .as_ref()
        .and_then(|w| w.get(id.index() as usize))
        .copied()
        .filter(|&w| w > 0.0)
        .unwrap_or(1.0) as f64;
    // weight × value is a displacement in 1e-5 m; 1 cm = 1000 × 1e-5 m.
    let units = (cm * 1000.0 / w).min(1e9) as i64;
    units.max(half)
}

/// The level for a difference `d` at step `qstep` within an error budget `tol` (≥ half a step):
/// plain rounding at half a step, else rounding to a coarser step of the BAP's own. Measured on
/// the corpus (BENCHMARKS.md, *Encoder-side decisions*), neither this nor a dead zone beats a
/// coarser global quantiser at equal p99 error: the body's worst vertices sit at the ends of the
/// chains, where every joint's error adds up, short lever arms included.
fn level_within(d: i64, qstep: i64, tol: i64) -> i64 {
    if qstep == 0 || tol <= qstep / 2 {
        return quantise(d, qstep);
    }
    // A coarser step of its own: only multiples of m, the largest whose half step is within
    // the budget. The adaptive models learn that the other levels do not occur.
    let m = (2 * tol / qstep).max(1);
    m * quantise(d, m * qstep)
}

fn first_value(frames: &[BapFrame], b: BapId) -> i64 {
    frames[0].value_or_default(b) as i64
}

/// Encodes a whole sequence of frames.
pub fn encode(
    frames: &[BapFrame],
    cfg: &EncoderConfig,
) -> Result<(Vec<u8>, EncodeReport), EncodeError> {
    let mut enc = Encoder::new(cfg.clone())?;
    for f in frames {
        enc.push_frame(f)?;
    }
    enc.finish()
}
