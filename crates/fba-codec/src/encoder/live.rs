//! Low-delay encoding ([`EncoderConfig::low_delay`]): each frame's plane is written when the
//! frame arrives, with no look-ahead, so a live sender adds one frame of latency, not one intra
//! period.
//!
//! What the offline encoder reads from a period's own frames, this one takes from the frames it
//! has already seen (the *history*, one intra period):
//!
//! * the P ranges of an intra plane: the largest step-to-step levels of the history, with a
//!   margin (with a rate: both ways, [`RATE_RANGE_GROW`] times, at least [`RATE_RANGE_FLOOR`]
//!   per second); without a rate a difference that overflows them starts a new intra plane
//!   (DECISIONS §9 *Out of range*, remedy 4); with a rate it is held to the range and the
//!   closed loop catches up, unless it is far out, lasts, or comes in the first period;
//! * with `target_kbps`, the quantiser, the mask and the frame subsampling of the next period:
//!   the history is priced at candidate quantisers with a scratch encoder (encode, count, drop),
//!   on the assumption that the next period moves like the last one, times a correction (what
//!   the last period really cost against its own frames priced the same way: the cost of the
//!   live ranges' margins), planned at [`RATE_HEADROOM`] of the target; the P planes are priced
//!   at the dearer of the whole history's rate and its last quarter's (a gesture that has just
//!   begun). Before anything has been seen, the first period is priced on a stand-in history
//!   (every coded BAP wandering at a typical speed, [`prior_history`]); it is a quarter of the
//!   usual length so that a real history exists soon, with its intra plane paid for over a
//!   whole period, unless that intra plane takes more than an eighth of the rate window (then
//!   the first period is a whole one); until a whole period has been seen no BAP is left out. A BAP left out as still that starts to move
//!   starts a new intra plane (a change of motion), and so does a period that, already
//!   repeating frames for the window, spends [`REPLAN_OVERSPEND`] times its plan.
//! * the rate window: no [`RATE_WINDOW_S`] window of output takes more than [`WINDOW_CAP`]
//!   times the target. A P plane that would go over holds its cheapest BAPs (level 0: the
//!   smallest lever-arm-weighted motion first) until it fits, or repeats the last frame; an
//!   intra plane waits until the window has room for it (its P planes go on meanwhile).
//!
//! The start-code hazards of DECISIONS §9 are cured as offline: a P plane that would emulate a
//! start code is coded as an intra plane instead; a P plane lying inside one byte just before a
//! start code is cut back (its bits are still in the writer's partial byte) and recoded as an
//! intra plane.

use std::collections::VecDeque;

use super::*;

/// One coded BAP of the open period.
struct LiveTrack {
    id: BapId,
    qstep: i64,
    tol: i64,
    /// The P level bounds of the period.
    lo: i64,
    hi: i64,
    /// The decoder's value, less the placement offset and the wrap `delta`.
    rec: i64,
    /// Added to input values in this period (an angle wrapped to fit the intra range).
    delta: i64,
    /// Consecutive P planes in which the level was held to the range (the motion outruns it).
    held: u32,
}

/// The intra period being written.
struct LivePeriod {
    q: u8,
    /// The input's mask when the period began: a new mask starts a new period.
    source: BapMask,
    /// BAPs left out because they were still: one that moves starts a new period.
    watch: BapMask,
    tracks: Vec<LiveTrack>,
    models: Vec<AdaptiveModel>,
    /// Frames of the period so far, its intra plane and skipped frames included.
    frames: usize,
    /// Frames it may hold.
    len: usize,
    /// Rate control below `bap_quant` 31: code every `k`-th frame, repeat the others.
    k: usize,
    /// Rate control: a P plane had to repeat its frame for the window's cap: the quantiser is
    /// too fine for this motion, so the period ends as soon as an intra plane fits.
    starved: bool,
}

/// The last P plane written, while a start code after it could still make it a hazard.
struct LastP {
    /// Absolute bit position of its start.
    start: u64,
    pending_skip: u32,
    frame: BapFrame,
    bucket: f64,
    rewind_hazard: bool,
}

/// The low-delay encoder's state.
pub(super) struct LiveState {
    period: Option<LivePeriod>,
    /// The most recent input frames, at most one intra period.
    history: VecDeque<BapFrame>,
    last_p: Option<LastP>,
    /// Bits already handed out by `take_bytes`.
    taken_bits: u64,
    /// Whether a full-length period has been started (the first one is short).
    started: bool,
    /// Rate control: what a period really cost over its own frames priced by the scratch
    /// encoder (exact ranges), smoothed: the cost of the live ranges' margins.
    correction: f64,
    /// Where the open period began (absolute bit position).
    period_start: u64,
    /// Rate control: the bits the open period was planned to take, its intra plane included.
    period_plan: f64,
    /// Per BAP (by index), how much wider than the history says its P range is made: doubled
    /// when the motion outgrows it, easing back at every period.
    boost: Vec<f64>,
    /// Rate control: bits written while each of the last frames was pushed (newest last), at
    /// most one 2-second window.
    window: VecDeque<u64>,
    /// Bits of the last intra plane (placement record included): the estimate of the next.
    last_intra_bits: Option<u64>,
    /// The BAPs the last intra plane coded.
    last_intra_baps: usize,
}

impl Default for LiveState {
    fn default() -> Self {
        LiveState {
            period: None,
            history: VecDeque::new(),
            last_p: None,
            taken_bits: 0,
            started: false,
            correction: RANGE_MARGIN_COST,
            period_start: 0,
            period_plan: f64::INFINITY,
            boost: vec![1.0; fba_core::NUM_BAPS + 1],
            window: VecDeque::new(),
            last_intra_bits: None,
            last_intra_baps: 0,
        }
    }
}

impl LiveState {
    pub(super) fn note_taken(&mut self, bits: u64) {
        self.taken_bits += bits;
    }
}

/// The fewest levels a P range of a coded BAP holds, each way.
const MIN_P_LEVELS: i64 = 1;

/// The most a P range is widened beyond the history's motion after overflows.
const MAX_BOOST: f64 = 8.0;

/// Rate control: P ranges are this many times the largest step of the history (both ways).
/// Measured offline on the corpus: ranges twice the exact ones cost 3 % more bits, four times
/// 8 % (BENCHMARKS.md, *Low delay*).
const RATE_RANGE_GROW: f64 = 3.0;

/// Rate control: the least a P range holds, per second (radians for angles, metres for
/// translations): fast gestures (kicks, swings) reach several radians per second.
const RATE_RANGE_FLOOR: f64 = 5.0;

/// Rate control: the first estimate of [`LiveState::correction`], what the live ranges cost
/// over exact ones (measured on the corpus: 1.2–1.27 at 8 kbit/s).
const RANGE_MARGIN_COST: f64 = 1.25;

/// Rate control: a period is planned at this share of the target, the rest is headroom for
/// motion that costs more than the history said.
const RATE_HEADROOM: f64 = 0.92;

/// Rate control: a new intra plane is expected to cost this much more than the last one.
const INTRA_ESTIMATE_MARGIN: f64 = 1.2;

/// Rate control: savings of earlier periods carried into a period's budget, as a share of it
/// (measured on the corpus at 2–8 kbit/s: a whole period's carry let the plan outgrow the
/// window cap; 0.1 lowered p99 at 8 kbit/s from 2.29 to 1.88 cm).
const LIVE_CARRY: f64 = 0.1;

/// Rate control: a period already repeating frames for the window cap that spends this many
/// times faster than planned ends at the next intra plane that fits.
const REPLAN_OVERSPEND: f64 = 1.5;

/// Rate control: the window over which the rate is held (EVALUATION.md and issue 4: every
/// 2-second window within ±10 % of the target), seconds.
pub const RATE_WINDOW_S: f64 = 2.0;

/// Rate control: the most bits a low-delay stream writes in any [`RATE_WINDOW_S`] window, as a
/// multiple of the target's share. Below the 1.1 by the byte a receiver may see late
/// (bits leave the encoder in whole bytes).
pub const WINDOW_CAP: f64 = 1.06;

/// Rate control with no history yet: the RMS speed at which each coded angle of the stand-in
/// history wanders, rad/s ([`prior_history`]). Chosen on the corpus (`encoder_sweep --rate`,
/// low delay, mean per-clip p99 at 2 / 4 / 8 kbit/s): 0.25 gave 21.1 / 9.58 / 1.19 cm, 0.5
/// 17.9 / 6.73 / 1.13, 1.0 17.2 / 7.84 / 1.67. It is calibrated on the clips it is measured
/// on; it only sets the first period, which later periods correct from what they see.
const PRIOR_ANGULAR_SPEED: f64 = 0.5;

/// Rate control with no history yet: the RMS speed of the stand-in history's root
/// translations, m/s (a walk).
const PRIOR_TRAVEL_SPEED: f64 = 1.0;

/// The history a first period is priced on before any has been seen: `n` frames starting at
/// `f`, each coded value a random walk at [`PRIOR_ANGULAR_SPEED`] (translations
/// [`PRIOR_TRAVEL_SPEED`]), with uniform steps from a fixed generator so the choice is
/// repeatable. Without it the first quantiser could only be guessed from the intra plane,
/// whose four range sets cost about the same at every quantiser (before: `bap_quant` 31 for
/// the first half second at 4 kbit/s on every corpus clip, p99 7–11 cm there).
fn prior_history(f: &BapFrame, n: usize, fps: f64) -> Vec<BapFrame> {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        // In [-sqrt(3), sqrt(3)): unit variance.
        ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * 3f64.sqrt()
    };
    let mut out = Vec::with_capacity(n);
    let mut cur = f.clone();
    out.push(cur.clone());
    for _ in 1..n {
        let mut next = cur.clone();
        next.number = cur.number + 1;
        for (id, v) in cur.iter() {
            let step = if id.is_angle() {
                PRIOR_ANGULAR_SPEED * 1e5
            } else {
                PRIOR_TRAVEL_SPEED * 1e3
            } / fps;
            let moved = v as f64 + step * uniform();
            next.set(id, moved.clamp(i32::MIN as f64, i32::MAX as f64) as i32);
        }
        out.push(next.clone());
        cur = next;
    }
    out
}

/// Rate control: the first period is a short one only while its intra plane takes at most
/// this share of the rate window ([`Encoder::first_period_len`]). On the corpus (54 BAPs, intra
/// planes of 1,300 bits and more) it makes the first period whole at 4 kbit/s and below:
/// with a quarter of the window instead, p99 at 4 kbit/s 11.1 cm against 6.73; with a
/// sixteenth, the first period is whole at 8 kbit/s too and p99 there 1.33 against 1.13.
const FIRST_SHORT_INTRA_SHARE: f64 = 0.125;

impl Encoder {
    fn abs_pos(&self) -> u64 {
        self.live.taken_bits + self.w.bit_pos()
    }

    fn per_frame_share(&self) -> Option<f64> {
        self.cfg
            .target_kbps
            .map(|k| k * 1000.0 / self.cfg.frame_rate)
    }

    fn spend(&mut self, bits: u64) {
        if let Some(share) = self.per_frame_share() {
            let cap = share * self.period as f64;
            self.bucket = (self.bucket - bits as f64).clamp(-cap, cap);
        }
    }

    /// Takes one frame (masked, held and numbered by `push_frame`).
    pub(super) fn live_push(&mut self, f: BapFrame) -> Result<(), EncodeError> {
        if let Some(share) = self.per_frame_share() {
            let cap = share * self.period as f64;
            self.bucket = (self.bucket + share).clamp(-cap, cap);
        }
        self.live.history.push_back(f.clone());
        while self.live.history.len() > self.period + 1 {
            self.live.history.pop_front();
        }
        let start = self.abs_pos();
        let r = self.live_code(&f, false);
        let bits = self.abs_pos().saturating_sub(start);
        self.note_frame_bits(bits);
        r
    }

    /// Frames in a rate window.
    fn window_frames(&self) -> usize {
        ((RATE_WINDOW_S * self.cfg.frame_rate).round() as usize).max(1)
    }

    fn note_frame_bits(&mut self, bits: u64) {
        if self.cfg.target_kbps.is_none() {
            return;
        }
        let w = self.window_frames();
        self.live.window.push_back(bits);
        while self.live.window.len() >= w {
            self.live.window.pop_front();
        }
    }

    /// Rate control: the bits the frame being coded may still take without any window of
    /// [`RATE_WINDOW_S`] going over [`WINDOW_CAP`] times the target (infinite without a target).
    fn window_room(&self) -> f64 {
        match self.cfg.target_kbps {
            None => f64::INFINITY,
            Some(k) => {
                let cap = WINDOW_CAP * k * 1000.0 * RATE_WINDOW_S;
                cap - self.live.window.iter().sum::<u64>() as f64
            }
        }
    }

    /// Rate control: the expected bits of a new intra plane for `f`: the last one's times
    /// [`INTRA_ESTIMATE_MARGIN`], more when BAPs the period leaves out as still have started to
    /// move (they come back with their values and ranges).
    fn intra_estimate(&self, f: &BapFrame) -> Option<f64> {
        let b = self.live.last_intra_bits? as f64;
        let n = self.live.last_intra_baps.max(1) as f64;
        let back = match &self.live.period {
            Some(p) => self.left_out_moving(p, f),
            None => 0,
        };
        Some(INTRA_ESTIMATE_MARGIN * b * (n + back as f64) / n)
    }

    /// Rate control: whether a new intra plane for `f` is expected to fit the window now.
    fn intra_fits(&self, f: &BapFrame) -> bool {
        self.intra_estimate(f)
            .is_none_or(|e| e <= self.window_room())
    }

    /// Codes `f`: a P plane of the open period, or a new intra plane.
    fn live_code(&mut self, f: &BapFrame, force: bool) -> Result<(), EncodeError> {
        let (new, same_mask) = match &self.live.period {
            None => (true, false),
            Some(p) => {
                let same = p.source == *f.mask();
                (
                    p.frames >= p.len
                        || !same
                        || self.left_out_moves(p, f)
                        || self.live_overspends(p),
                    same,
                )
            }
        };
        if new && !force && self.live.period.is_some() && !self.intra_fits(f) {
            // The window has no room for an intra plane yet: the period goes on (or, with a
            // new mask that its P planes cannot carry, the frame repeats the last one).
            self.report.postponed_intra += 1;
            if same_mask {
                return self.live_p(f, false);
            }
            self.pending_skip += 1;
            self.report.skipped_frames += 1;
            if let Some(p) = self.live.period.as_mut() {
                p.frames += 1;
            }
            return Ok(());
        }
        if new {
            self.live_intra(f)
        } else {
            self.live_p(f, force)
        }
    }

    /// Rate control: whether the open period, already repeating frames for the window's cap,
    /// spends [`REPLAN_OVERSPEND`] times faster than planned (the motion changed: a gesture
    /// after a still moment), so that it should end and the quantiser be chosen again from
    /// what the history now holds.
    fn live_overspends(&self, p: &LivePeriod) -> bool {
        if self.cfg.target_kbps.is_none() || !self.live.period_plan.is_finite() {
            return false;
        }
        let spent = (self.abs_pos() - self.live.period_start) as f64;
        p.starved
            && spent > REPLAN_OVERSPEND * self.live.period_plan * p.frames as f64 / p.len as f64
    }

    /// Whether a BAP the period leaves out has moved beyond its budget from what the decoder
    /// holds.
    fn left_out_moves(&self, p: &LivePeriod, f: &BapFrame) -> bool {
        self.left_out_moving(p, f) > 0
    }

    /// How many BAPs the period leaves out have moved beyond their budget
    /// ([`Encoder::left_out_moves`]).
    fn left_out_moving(&self, p: &LivePeriod, f: &BapFrame) -> usize {
        // Eight times beyond its budget after half a period, or 32 times at once: an intra
        // plane costs hundreds of bits (more than a little drift of a BAP that hardly moved),
        // so a brief excursion waits (measured on the corpus: BENCHMARKS.md, *Low delay*).
        let (near, far) = (8, 32);
        let settled =
            2 * p.frames >= p.len && (self.cfg.target_kbps.is_none() || self.bucket >= 0.0);
        p.watch
            .iter()
            .filter(|&id| match self.decoded[id.index() as usize] {
                None => true,
                Some(h) => {
                    let tol = tolerance(&self.cfg, id, self.cfg.scaling.qstep(id, p.q));
                    let dev = (f.value_or_default(id) as i64 - h).abs();
                    dev > far * tol || (settled && dev > near * tol)
                }
            })
            .count()
    }

    /// Before a start code: recodes the last P plane as an intra plane when a literal reader
    /// would take it for stuffing (DECISIONS §9). Returns whether it did.
    fn live_cure_literal(&mut self) -> Result<bool, EncodeError> {
        let Some(last) = &self.live.last_p else {
            return Ok(false);
        };
        let end = self.abs_pos();
        let hazard = last.start % 8 != 0 && end < (last.start / 8 + 1) * 8;
        if !hazard || last.start < self.live.taken_bits {
            return Ok(false);
        }
        let last = self.live.last_p.take().expect("checked above");
        self.w.truncate(last.start - self.live.taken_bits);
        self.pending_skip = last.pending_skip;
        self.bucket = last.bucket;
        self.report.planes -= 1;
        self.report.rewind_hazards -= last.rewind_hazard as u64;
        self.report.stuffing_guard_intra += 1;
        self.live.period = None;
        self.live_intra(&last.frame)?;
        Ok(true)
    }

    /// Starts a new period at `f` with an intra plane.
    fn live_intra(&mut self, f: &BapFrame) -> Result<(), EncodeError> {
        if self.live_cure_literal()? {
            // The frame before became this period's intra plane; `f` follows it.
            return self.live_code(f, false);
        }
        let len = match self.cfg.target_kbps {
            Some(kbps) if !self.live.started => self.first_period_len(f, kbps)?,
            _ => self.period,
        };
        self.live.started = true;
        let (q, mask, k, fallback, watch) = match self.cfg.target_kbps {
            Some(kbps) => {
                let (q, k, m, moving) = self.live_choose(f, kbps, len)?;
                let mut watch = *f.mask();
                for id in moving.iter() {
                    watch.remove(id);
                }
                (q, m, k, false, watch)
            }
            None => {
                let q = self.cfg.bap_quant;
                let none = BapMask::empty();
                if q == 0 && !self.live_fits(f, 0) {
                    (1, *f.mask(), 1, true, none)
                } else {
                    (q, *f.mask(), 1, false, none)
                }
            }
        };
        self.report.quant_fallbacks += fallback as u64;
        if self.cfg.target_kbps.is_some() {
            self.report.rate_quants[q as usize] += 1;
            self.last_rate_quant = q;
        }
        let sc = self.cfg.scaling;
        let lmax = sc.max_level(q);
        // Placement: re-base the root translations when out of the intra reach.
        let mut placement = self.placement;
        let mut new_placement = None;
        let roots: Vec<BapId> = mask
            .iter()
            .filter(|b| b.info().axis.is_translation())
            .collect();
        let reach = |p: &Placement, b: BapId| {
            quantise(f.value_or_default(b) as i64 - p.offset(b), sc.qstep(b, q)).abs() <= lmax
        };
        if roots.iter().any(|&b| !reach(&placement, b)) {
            for &b in &roots {
                let v = f.value_or_default(b) as i64;
                placement.set(b, (v as f64 / 1000.0).round() as i64 * 1000);
            }
            new_placement = Some(placement);
        }
        let default_need = |id: BapId, qs: i64| -> i64 {
            // One radian (or one metre) per second, in levels per frame.
            let unit = if id.is_angle() { 1e5 } else { 1e3 };
            (unit / self.cfg.frame_rate / qs.max(1) as f64).ceil() as i64
        };
        let mut tracks = Vec::with_capacity(mask.count());
        let mut intra = Vec::with_capacity(mask.count());
        let mut i_max: Box<RangeSet> = Box::new([0; fba_core::NUM_BAPS]);
        let mut i_min = i_max.clone();
        let mut p_max = i_max.clone();
        let mut p_min = i_max.clone();
        let history: Vec<&BapFrame> = self.live.history.iter().collect();
        // The intra levels first (wrapped, clipped), then chosen jointly when that applies.
        let mut pre: Vec<(BapId, i64, i64, i64)> = Vec::with_capacity(mask.count());
        for g in &GROUPS {
            for id in mask.in_group(g) {
                let qs = sc.qstep(id, q);
                let off = placement.offset(id);
                let x0 = f.value_or_default(id) as i64 - off;
                let mut delta = 0;
                if quantise(x0, qs).abs() > lmax && id.is_angle() {
                    let w = wrap_angle(x0);
                    if w != x0 {
                        delta = w - x0;
                        self.report.wrapped += 1;
                    }
                }
                let mut l = quantise(x0 + delta, qs);
                if l.abs() > lmax {
                    l = l.clamp(-lmax, lmax);
                    self.report.clipped += 1;
                }
                pre.push((id, qs, delta, l));
            }
        }
        if let Some(sens) = self.joint_choice(q) {
            let ids: Vec<BapId> = pre.iter().map(|p| p.0).collect();
            let mut levels: Vec<i64> = pre.iter().map(|p| p.3).collect();
            let spec = |i: usize| {
                let (id, qs, delta, _) = pre[i];
                let x = f.value_or_default(id) as i64 - placement.offset(id) + delta;
                (x, qs, -lmax, lmax)
            };
            let mut scratch = JointScratch::default();
            self.report.joint_levels +=
                choose_in_place(sens, f, &ids, &mut levels, spec, &mut scratch);
            for (p, l) in pre.iter_mut().zip(levels) {
                p.3 = l;
            }
        }
        for &(id, qs, delta, l) in &pre {
            // P ranges from the history's step-to-step motion, with a margin.
            let (mut lo, mut hi) = (0i64, 0i64);
            for w in history.windows(k + 1) {
                let d = w[k].value_or_default(id) as i64 - w[0].value_or_default(id) as i64;
                let lv = quantise(d, qs);
                lo = lo.min(lv);
                hi = hi.max(lv);
            }
            if history.len() < k + 1 {
                let n = default_need(id, qs);
                (lo, hi) = (-n, n);
            }
            // With a rate: both ways (a joint that went one way in the last second comes
            // back), RATE_RANGE_GROW times the history's motion and at least
            // RATE_RANGE_FLOOR per second. Wide ranges cost little (a few per cent of the P
            // bits, BENCHMARKS.md) and a motion that outruns its range costs a lag or an
            // intra plane. Without a rate, 1.5 times the history's motion.
            let rate = self.cfg.target_kbps.is_some();
            let boost = &mut self.live.boost[id.index() as usize];
            let grow = *boost * if rate { RATE_RANGE_GROW } else { 1.5 };
            *boost = (*boost * 0.8).max(1.0);
            let widen = |v: i64| (v as f64 * grow).ceil() as i64 + MIN_P_LEVELS;
            let (lo, hi, floor) = if rate {
                let unit = if id.is_angle() { 1e5 } else { 1e3 };
                let floor = (RATE_RANGE_FLOOR * unit / self.cfg.frame_rate / qs.max(1) as f64)
                    .ceil() as i64;
                let m = hi.max(-lo);
                (-m, m, floor)
            } else {
                (lo, hi, 0)
            };
            let hi = widen(hi).max(floor).min(lmax);
            let lo = -widen(-lo).max(floor).min(lmax);
            let v = |need: i64| sc.range_v_for(need, q).expect("need ≤ max_level") as u8;
            let s = id.slot();
            i_max[s] = v(l.max(0));
            i_min[s] = v((-l).max(0));
            p_max[s] = v(hi);
            p_min[s] = v(-lo);
            let b = |vv: u8| sc.range_bound(vv as u32, q);
            intra.push((-b(i_min[s]), b(i_max[s]), l));
            tracks.push(LiveTrack {
                id,
                qstep: qs,
                tol: tolerance(&self.cfg, id, qs),
                lo: -b(p_min[s]),
                hi: b(p_max[s]),
                rec: dequantise(l, qs),
                delta,
                held: 0,
            });
        }
        let start = self.abs_pos();
        self.write_intra_plane(q, mask, [i_max, i_min, p_max, p_min], &intra, new_placement);
        let spent = self.abs_pos() - start;
        self.live.last_intra_bits = Some(spent);
        self.live.last_intra_baps = tracks.len();
        self.spend(spent);
        for t in &tracks {
            let out = t.rec + self.placement.offset(t.id) - t.delta;
            self.decoded[t.id.index() as usize] = Some(out);
        }
        let models = tracks
            .iter()
            .map(|t| AdaptiveModel::new((t.hi - t.lo + 1) as u32))
            .collect();
        self.live.period = Some(LivePeriod {
            q,
            source: *f.mask(),
            watch,
            tracks,
            models,
            frames: 1,
            len,
            k,
            starved: false,
        });
        self.live.last_p = None;
        Ok(())
    }

    /// Whether every value of `f` and of the history's steps fits the ranges at `q`.
    fn live_fits(&self, f: &BapFrame, q: u8) -> bool {
        let sc = self.cfg.scaling;
        let lmax = sc.max_level(q);
        let hist: Vec<&BapFrame> = self.live.history.iter().collect();
        f.mask().iter().all(|id| {
            let qs = sc.qstep(id, q);
            quantise(f.value_or_default(id) as i64, qs).abs() <= lmax
                && hist.windows(2).all(|w| {
                    let d = w[1].value_or_default(id) as i64 - w[0].value_or_default(id) as i64;
                    quantise(d, qs).abs() <= lmax
                })
        })
    }

    /// Codes `f` as a P plane of the open period (or skips it, or starts a new period when its
    /// differences overflow the ranges). `force`: never skip (the stream's last frame).
    fn live_p(&mut self, f: &BapFrame, force: bool) -> Result<(), EncodeError> {
        let p = self.live.period.as_ref().expect("a period is open");
        let subsampled = p.k > 1 && p.frames % p.k != 0;
        let mut levels = Vec::with_capacity(p.tracks.len());
        for t in &p.tracks {
            let x = f.value_or_default(t.id) as i64 - self.placement.offset(t.id) + t.delta;
            let mut l = level_within(x - t.rec, t.qstep, t.tol);
            if l < t.lo || l > t.hi {
                let far = l > 2 * t.hi.max(1) || l < 2 * t.lo.min(-1);
                let rate = self.cfg.target_kbps.is_some();
                // The first (short) period's ranges are guesses: re-estimate them from what
                // it saw when the window has room for three more intra planes.
                let learning = p.len < self.period
                    && self
                        .live
                        .last_intra_bits
                        .is_some_and(|b| 3.0 * b as f64 <= self.window_room());
                if rate && !((far || t.held >= 2 || learning) && self.intra_fits(f)) {
                    // With a rate, an intra plane costs hundreds of bits (its four range sets,
                    // DECISIONS §5): take the range's bound now and let the closed loop bring
                    // the rest over the next frames; the next period's range for this BAP is
                    // wider. A far overflow (twice the range), one that lasts (a third frame
                    // at the bound) or one in the first period starts a new intra plane that
                    // estimates the ranges again, when the window has room for it.
                    let b = &mut self.live.boost[t.id.index() as usize];
                    *b = (*b * 1.5).min(MAX_BOOST);
                    l = l.clamp(t.lo, t.hi);
                    self.report.catch_up += 1;
                } else {
                    let b = &mut self.live.boost[t.id.index() as usize];
                    *b = (*b * 2.0).min(MAX_BOOST);
                    self.report.overflow_intra += 1;
                    self.live.period = None;
                    return self.live_intra(f);
                }
            }
            levels.push(l);
        }
        if let Some(sens) = self.joint_choice(p.q) {
            // Joint level choice (`joint`): within each BAP's range.
            let ids: Vec<BapId> = p.tracks.iter().map(|t| t.id).collect();
            let spec = |i: usize| {
                let t = &p.tracks[i];
                let x = f.value_or_default(t.id) as i64 - self.placement.offset(t.id) + t.delta;
                (x - t.rec, t.qstep, t.lo, t.hi)
            };
            let mut scratch = JointScratch::default();
            self.report.joint_levels +=
                choose_in_place(sens, f, &ids, &mut levels, spec, &mut scratch);
        }
        let p = self.live.period.as_mut().expect("a period is open");
        for (t, &l) in p.tracks.iter_mut().zip(&levels) {
            t.held = if l == t.lo || l == t.hi {
                t.held + 1
            } else {
                0
            };
        }
        let still = levels.iter().all(|&l| l == 0);
        let rate = self.cfg.target_kbps.is_some();
        let share = self.per_frame_share().unwrap_or(0.0);
        // Overspent by half a period: skip every other frame; by three quarters: every frame.
        let cap = share * self.period as f64;
        let overspent = rate
            && (self.bucket < -0.75 * cap || (self.bucket < -0.5 * cap && self.pending_skip == 0));
        let skip = !force
            && (subsampled
                || (still && (self.cfg.skip_unchanged || rate))
                || (overspent && !still));
        let p = self.live.period.as_mut().expect("a period is open");
        p.frames += 1;
        if skip {
            self.pending_skip += 1;
            self.report.skipped_frames += 1;
            return Ok(());
        }
        let start = self.abs_pos();
        let before = (self.pending_skip, self.bucket);
        let rel = start - self.live.taken_bits;
        let (bits, mut hazard) = self.write_live_p(&levels);
        let mut room = self.window_room();
        if let (Some(p), Some(intra)) = (self.live.period.as_ref(), self.intra_estimate(f))
            && p.frames > p.len + self.period
        {
            // An intra plane has waited a whole period for room: P planes leave it that room
            // as the window slides on (holding BAPs, or repeating frames, for a few frames).
            // A period that ends for overspending does not squeeze its P planes so: on the
            // corpus that repeated frames at the end of fast first periods (walk-left at 4
            // kbit/s: 11 frames, 78 cm), and without it p99 at 2 / 4 kbit/s went from 17.9 /
            // 6.73 to 17.8 / 6.46 cm, the chatting actor unchanged.
            room -= intra;
        }
        if !force && bits as f64 > room {
            // Over the window's cap: hold the BAPs whose hold costs the least (lever-arm weight
            // times the motion held back) until the plane fits; when nothing fits, the frame
            // repeats the last one.
            self.w.truncate(rel);
            match self.live_degrade(&levels, room) {
                Some((n, held)) => {
                    levels = held;
                    hazard = self.write_live_p(&levels).1;
                    self.report.window_holds += n as u64;
                }
                None => {
                    if let Some(p) = self.live.period.as_mut() {
                        p.starved = true;
                    }
                    self.pending_skip += 1;
                    self.report.skipped_frames += 1;
                    self.report.window_skips += 1;
                    return Ok(());
                }
            }
        }
        if emulates_start_code(&self.w, rel) {
            self.w.truncate(rel);
            self.report.start_code_guard_intra += 1;
            self.live.period = None;
            return self.live_intra(f);
        }
        self.report.rewind_hazards += hazard as u64;
        let p = self.live.period.as_mut().expect("a period is open");
        for (i, t) in p.tracks.iter_mut().enumerate() {
            p.models[i].update((levels[i] - t.lo) as usize);
            t.rec += dequantise(levels[i], t.qstep);
            let out = t.rec + self.placement.offset(t.id) - t.delta;
            if i32::try_from(out).is_err() {
                return Err(EncodeError::Value {
                    bap: t.id,
                    frame: f.number,
                });
            }
            self.decoded[t.id.index() as usize] = Some(out);
        }
        self.pending_skip = 0;
        self.report.planes += 1;
        self.report.chosen_levels += levels.len() as u64;
        let spent = self.abs_pos() - start;
        self.spend(spent);
        self.live.last_p = Some(LastP {
            start,
            pending_skip: before.0,
            frame: f.clone(),
            bucket: before.1,
            rewind_hazard: hazard,
        });
        Ok(())
    }

    /// Writes a P plane of the open period with these levels; returns its bits and whether its
    /// arithmetic segment ends in a long zero run (DECISIONS §9).
    fn write_live_p(&mut self, levels: &[i64]) -> (u64, bool) {
        let start = self.abs_pos();
        let ph = PlaneHeader {
            is_intra: false,
            frame_rate: None,
            time_code: None,
            skip_frames: self.pending_skip,
        };
        ph.write(&mut self.w);
        let mut enc = ArithEncoder::new();
        let p = self.live.period.as_ref().expect("a period is open");
        for (i, m) in p.models.iter().enumerate() {
            enc.encode(&mut self.w, m, (levels[i] - p.tracks[i].lo) as usize);
        }
        enc.flush(&mut self.w);
        (self.abs_pos() - start, enc.trailing_zero_run() >= 21)
    }

    /// The fewest BAPs to hold (level 0, cheapest first) for the P plane to fit `room` bits,
    /// and the levels that gives; `None` when even holding all of them does not fit. Each
    /// candidate is written, measured and cut back.
    fn live_degrade(&mut self, levels: &[i64], room: f64) -> Option<(usize, Vec<i64>)> {
        let p = self.live.period.as_ref().expect("a period is open");
        let weight = |id: BapId| {
            self.cfg
                .weights
                .as_ref()
                .and_then(|w| w.get(id.index() as usize))
                .copied()
                .unwrap_or(1.0) as f64
        };
        let mut order: Vec<(usize, f64)> = p
            .tracks
            .iter()
            .enumerate()
            .filter(|(i, _)| levels[*i] != 0)
            .map(|(i, t)| (i, weight(t.id) * (levels[i].abs() * t.qstep) as f64))
            .collect();
        order.sort_by(|a, b| a.1.total_cmp(&b.1));
        let rel = self.abs_pos() - self.live.taken_bits;
        let held = |n: usize| {
            let mut l = levels.to_vec();
            for &(i, _) in &order[..n] {
                l[i] = 0;
            }
            l
        };
        let fits = |enc: &mut Encoder, n: usize| {
            let (bits, _) = enc.write_live_p(&held(n));
            enc.w.truncate(rel);
            bits as f64 <= room
        };
        if order.is_empty() || !fits(self, order.len()) {
            return None;
        }
        let (mut lo, mut hi) = (0usize, order.len());
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if fits(self, mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some((hi, held(hi)))
    }

    /// Ends a low-delay stream: the last frame is never left as a skipped frame (a later plane
    /// would have to count it), and the last plane is cured before the end code.
    pub(super) fn live_finish(&mut self) -> Result<(), EncodeError> {
        if self.pending_skip > 0
            && let Some(last) = self.live.history.back().cloned()
        {
            self.pending_skip -= 1;
            self.report.skipped_frames -= 1;
            if let Some(p) = self.live.period.as_mut() {
                p.frames -= 1;
            }
            self.live_code_final(&last)?;
        }
        while self.live_cure_literal()? {}
        Ok(())
    }

    fn live_code_final(&mut self, f: &BapFrame) -> Result<(), EncodeError> {
        match &self.live.period {
            Some(p) if p.source == *f.mask() => self.live_p(f, true),
            _ => self.live_intra(f),
        }
    }

    /// The bits of an intra plane of `f` at the coarsest quantiser: mostly its mask and four
    /// range sets, which cost the same at every quantiser.
    fn intra_bits_estimate(&self, f: &BapFrame) -> Result<f64, EncodeError> {
        let mut c = self.cfg.clone();
        c.low_delay = false;
        c.target_kbps = None;
        c.bap_quant = MAX_BAP_QUANT;
        let base = 8 * Encoder::new(c.clone())?.finish()?.0.len() as u64;
        let (bytes, _) = encode(std::slice::from_ref(f), &c)?;
        Ok((8 * bytes.len() as u64).saturating_sub(base) as f64)
    }

    /// The length of the first period under a rate: a quarter of a whole one, so that a real
    /// history exists soon, unless its intra plane takes more than [`FIRST_SHORT_INTRA_SHARE`]
    /// of the rate window (many BAPs, a low rate): a second intra plane so soon would not
    /// leave the window room for the motion.
    fn first_period_len(&self, f: &BapFrame, kbps: f64) -> Result<usize, EncodeError> {
        let window = WINDOW_CAP * kbps * 1000.0 * RATE_WINDOW_S;
        Ok(
            if self.intra_bits_estimate(f)? > window * FIRST_SHORT_INTRA_SHARE {
                self.period
            } else {
                (self.period / 4).max(1)
            },
        )
    }

    /// Rate control at a period start: the quantiser, the frame subsampling and the mask whose
    /// bits, priced on the history, fit the period's budget.
    fn live_choose(
        &mut self,
        f: &BapFrame,
        kbps: f64,
        len: usize,
    ) -> Result<(u8, usize, BapMask, BapMask), EncodeError> {
        // Plan below the target (RATE_HEADROOM): the next period moves like the last one only
        // roughly, and a window over its cap costs repeated frames.
        let share = RATE_HEADROOM * kbps * 1000.0 * len as f64 / self.cfg.frame_rate;
        // Overspending is paid back within a period; savings carry only LIVE_CARRY of one (a
        // window cannot spend them: it is capped).
        let mut budget = (share + self.bucket.clamp(-share, LIVE_CARRY * share)).max(0.0);
        let history: Vec<BapFrame> = self.live.history.iter().cloned().collect();
        let mut strays = self.strays(f.mask(), &history);
        if history.len() < self.period {
            // Less than a period seen: a BAP still so far may just not have moved yet, and one
            // left out that moves costs a new intra plane. Keep them all.
            for st in strays.iter_mut() {
                st.1 = i64::MAX / 4;
            }
        }
        let mut scratch_cfg = self.cfg.clone();
        scratch_cfg.low_delay = false;
        scratch_cfg.target_kbps = None;
        scratch_cfg.intra_period = Some(history.len() as u32);
        let base = {
            let e = Encoder::new(scratch_cfg.clone())?;
            8 * e.finish()?.0.len() as u64
        };
        // Correction: what the last period really cost against its own frames priced the same
        // way. The price of a period is then a forecast from the history (the motion may
        // change) times what the live ranges cost over exact ones (systematic).
        if let Some(p) = &self.live.period
            && p.frames < history.len()
        {
            let h = history.len();
            let fr = &history[h - 1 - p.frames..h - 1];
            let mut c = scratch_cfg.clone();
            c.bap_quant = p.q;
            let mut m = BapMask::empty();
            for t in &p.tracks {
                m.insert(t.id);
            }
            c.mask = Some(m);
            c.skip_unchanged = true;
            c.intra_period = Some(fr.len() as u32);
            let frs = if p.k > 1 {
                subsample(fr, p.k, false)
            } else {
                fr.to_vec()
            };
            let (bytes, _) = encode(&frs, &c)?;
            let re = (8 * bytes.len() as u64).saturating_sub(base) as f64;
            let actual = (self.abs_pos() - self.live.period_start) as f64;
            if re > 0.0 {
                let mut ratio = (actual / re).clamp(0.8, 2.0);
                if p.starved && self.live.period_plan.is_finite() && p.len > 0 {
                    // A period that ran out of room was mispredicted, not just dearer: take
                    // what it cost over what it was planned to cost as well.
                    let planned = self.live.period_plan * p.frames as f64 / p.len as f64;
                    if planned > 0.0 {
                        let fc = (actual / planned * self.live.correction).clamp(0.8, 4.0);
                        ratio = ratio.max(fc);
                    }
                }
                self.live.correction = 0.5 * self.live.correction + 0.5 * ratio;
            }
        }
        self.live.period_start = self.abs_pos();
        let correction = self.live.correction;
        // Nothing seen moving yet: the first (short) period is priced on a stand-in history in
        // which every coded BAP wanders at a typical speed of human motion.
        let first = history.len() < 2;
        let history = if first {
            prior_history(f, len.max(2), self.cfg.frame_rate)
        } else {
            history
        };
        scratch_cfg.intra_period = Some(history.len() as u32);
        if first && len < self.period {
            // The first period is short so that a real history exists soon, but its intra
            // plane is paid for over a whole period, as every later one is (the next periods
            // pay the loan back through the bucket): otherwise the short period can afford
            // little beyond its intra plane.
            budget += self.intra_bits_estimate(f)? * (1.0 - len as f64 / self.period as f64);
        }
        // The history's intra plane is priced once; its P planes scale to the period's length.
        let p_scale = (len.max(1) - 1) as f64 / (history.len() - 1) as f64;
        let mut price = |q: u8, k: usize, mask: &BapMask| -> Result<f64, EncodeError> {
            let mut c = scratch_cfg.clone();
            c.bap_quant = q;
            c.mask = Some(*mask);
            c.skip_unchanged = true;
            let frames = if k > 1 {
                subsample(&history, k, false)
            } else {
                history.clone()
            };
            let bits = |fr: &[BapFrame]| -> Result<f64, EncodeError> {
                let (bytes, _) = encode(fr, &c)?;
                Ok((8 * bytes.len() as u64).saturating_sub(base) as f64)
            };
            let intra = bits(&frames[..1])?;
            let all = bits(&frames)?;
            // The P planes at the rate of the whole history or of its last quarter, whichever
            // is dearer: a gesture that has just begun after a still moment costs more than the
            // history's average says.
            let mut p_bits = (all - intra).max(0.0) * p_scale;
            {
                let n = frames.len();
                let r = (n / 4).max(2).min(n);
                if r >= 2 && r < n {
                    let recent = &frames[n - r..];
                    let ri = bits(&recent[..1])?;
                    let ra = bits(recent)?;
                    let rs = (len.max(1) - 1) as f64 / (r - 1) as f64;
                    p_bits = p_bits.max((ra - ri).max(0.0) * rs);
                }
            }
            Ok(correction * (intra + p_bits))
        };
        let start = self.last_rate_quant.clamp(1, MAX_BAP_QUANT);
        let choice = rate_choice(&self.cfg, start, budget, &strays, &mut price)?;
        self.live.period_plan = price(choice.0, choice.1, &choice.2)?;
        Ok(choice)
    }
}
