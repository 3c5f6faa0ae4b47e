//! Low-delay encoding ([`EncoderConfig::low_delay`]): each frame's plane is written when the
//! frame arrives, with no look-ahead, so a live sender adds one frame of latency, not one intra
//! period.
//!
//! What the offline encoder reads from a period's own frames, this one takes from the frames it
//! has already seen (the *history*, at most one intra period):
//!
//! * the P ranges of an intra plane: the largest step-to-step levels of the history, with a
//!   margin; a difference that still overflows them starts a new intra plane (DECISIONS §9
//!   *Out of range*, remedy 4);
//! * with `target_kbps`, the quantiser, the mask and the frame subsampling of the next period:
//!   the history is priced at candidate quantisers with a scratch encoder (encode, count, drop),
//!   on the assumption that the next second moves like the last one. The first period is a
//!   quarter of the usual length so that a history exists soon. Within a period, frames are
//!   skipped (coded as repeats) while the bit budget is overspent, and a BAP left out of the mask
//!   that starts to move starts a new intra plane (a change of motion).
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
    /// Rate control: actual bits over priced bits, smoothed. The history is priced with ranges
    /// fitted to it; the live ranges carry a margin and the future differs from the past, so
    /// the prices are corrected by what the last periods really cost.
    correction: f64,
    /// The price per frame of the open period's choice, and where the period began (absolute
    /// bit position).
    priced_per_frame: f64,
    period_start: u64,
    /// Per BAP (by index), how much wider than the history says its P range is made: doubled
    /// when the motion outgrows it, easing back at every period.
    boost: Vec<f64>,
}

impl Default for LiveState {
    fn default() -> Self {
        LiveState {
            period: None,
            history: VecDeque::new(),
            last_p: None,
            taken_bits: 0,
            started: false,
            correction: 1.0,
            priced_per_frame: 0.0,
            period_start: 0,
            boost: vec![1.0; fba_core::NUM_BAPS + 1],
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
        while self.live.history.len() > self.period {
            self.live.history.pop_front();
        }
        self.live_code(&f, false)
    }

    /// Codes `f`: a P plane of the open period, or a new intra plane.
    fn live_code(&mut self, f: &BapFrame, force: bool) -> Result<(), EncodeError> {
        let new = match &self.live.period {
            None => true,
            Some(p) => p.frames >= p.len || p.source != *f.mask() || self.left_out_moves(p, f),
        };
        if new {
            self.live_intra(f)
        } else {
            self.live_p(f, force)
        }
    }

    /// Whether a BAP the period leaves out has moved beyond its budget from what the decoder
    /// holds.
    fn left_out_moves(&self, p: &LivePeriod, f: &BapFrame) -> bool {
        // Beyond its budget after half a period, or four times beyond it at once: an intra plane
        // costs hundreds of bits, so a brief excursion waits.
        let settled =
            2 * p.frames >= p.len && (self.cfg.target_kbps.is_none() || self.bucket >= 0.0);
        p.watch
            .iter()
            .any(|id| match self.decoded[id.index() as usize] {
                None => true,
                Some(h) => {
                    let tol = tolerance(&self.cfg, id, self.cfg.scaling.qstep(id, p.q));
                    let dev = (f.value_or_default(id) as i64 - h).abs();
                    dev > 4 * tol || (settled && dev > tol)
                }
            })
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
        let len = if self.live.started || self.cfg.target_kbps.is_none() {
            self.period
        } else {
            (self.period / 4).max(1)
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
                // With a rate, skipped frames double a difference: room for one.
                let rate = self.cfg.target_kbps.is_some();
                let boost = &mut self.live.boost[id.index() as usize];
                let grow = *boost * if rate { 2.0 } else { 1.5 };
                *boost = (*boost * 0.8).max(1.0);
                let widen = |v: i64| (v as f64 * grow).ceil() as i64 + MIN_P_LEVELS;
                let hi = widen(hi).min(lmax);
                let lo = -widen(-lo).min(lmax);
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
                });
            }
        }
        let start = self.abs_pos();
        self.write_intra_plane(q, mask, [i_max, i_min, p_max, p_min], &intra, new_placement);
        let spent = self.abs_pos() - start;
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
                let far = l > 4 * t.hi.max(1) || l < 4 * t.lo.min(-1);
                let skipped = self.pending_skip > 0 || p.k > 1;
                if self.cfg.target_kbps.is_some() && skipped && !far {
                    // Frames skipped for the rate grew the difference: an intra plane would cost
                    // more than catching up, so take the range's bound now and let the closed
                    // loop bring the rest over the next frames. Otherwise (the motion outgrew
                    // the ranges estimated from the history) a new intra plane estimates them
                    // again.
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
        let rel = start - self.live.taken_bits;
        if emulates_start_code(&self.w, rel) {
            self.w.truncate(rel);
            self.report.start_code_guard_intra += 1;
            self.live.period = None;
            return self.live_intra(f);
        }
        let hazard = enc.trailing_zero_run() >= 21;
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

    /// Rate control at a period start: the quantiser, the frame subsampling and the mask whose
    /// bits, priced on the history, fit the period's budget.
    fn live_choose(
        &mut self,
        f: &BapFrame,
        kbps: f64,
        len: usize,
    ) -> Result<(u8, usize, BapMask, BapMask), EncodeError> {
        let share = kbps * 1000.0 * len as f64 / self.cfg.frame_rate;
        let budget = (share + self.bucket.clamp(-share, share)).max(0.0);
        if let Some(p) = &self.live.period
            && self.live.priced_per_frame > 0.0
            && p.frames > 0
        {
            let actual = (self.abs_pos() - self.live.period_start) as f64 / p.frames as f64;
            let ratio = (actual / self.live.priced_per_frame).clamp(0.5, 4.0);
            self.live.correction = (0.5 * self.live.correction + 0.5 * ratio).clamp(0.5, 4.0);
        }
        self.live.period_start = self.abs_pos();
        let correction = self.live.correction;
        let history: Vec<BapFrame> = self.live.history.iter().cloned().collect();
        let strays = self.strays(f.mask(), &history);
        let mut scratch_cfg = self.cfg.clone();
        scratch_cfg.low_delay = false;
        scratch_cfg.target_kbps = None;
        scratch_cfg.intra_period = Some(history.len() as u32);
        let base = {
            let e = Encoder::new(scratch_cfg.clone())?;
            8 * e.finish()?.0.len() as u64
        };
        if history.len() < 2 {
            // Nothing seen moving yet: the finest quantiser whose intra plane takes at most a
            // quarter of a full period's share (the first period is short, the rest follows).
            let full = kbps * 1000.0 * self.period as f64 / self.cfg.frame_rate;
            for q in 1..=MAX_BAP_QUANT {
                let mut c = scratch_cfg.clone();
                c.bap_quant = q;
                let (bytes, _) = encode(std::slice::from_ref(f), &c)?;
                if (8 * bytes.len() as u64).saturating_sub(base) as f64 <= full / 4.0 {
                    return Ok((q, 1, *f.mask(), *f.mask()));
                }
            }
            return Ok((MAX_BAP_QUANT, 1, *f.mask(), *f.mask()));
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
            Ok(correction * (intra + (all - intra).max(0.0) * p_scale))
        };
        let start = self.last_rate_quant.clamp(1, MAX_BAP_QUANT);
        let choice = rate_choice(&self.cfg, start, budget, &strays, &mut price)?;
        self.live.priced_per_frame =
            price(choice.0, choice.1, &choice.2)? / correction / len as f64;
        Ok(choice)
    }
}
