//! A room: its participants, what each publisher has sent, and the fan-out of every plane to
//! every subscriber's bounded queue.
//!
//! Everything here runs under the room's mutex, never across an `await`, and never waits: a
//! plane is forwarded the moment its publisher's connection task hands it over (no tick), with
//! a non-blocking push per subscriber, so a publisher is never slowed by its subscribers.
//!
//! Invariants:
//! * a subscriber receives a publisher's planes from an intra plane on, without gaps, or not at
//!   all: it is *waiting* for that publisher until an intra plane reaches it (at join when the
//!   publisher has no kept run, and after its queue was full, when the plane that did not fit
//!   and every plane up to the next intra plane are dropped and counted);
//! * each publisher keeps its planes from its latest intra plane (the *run*), so a joiner gets
//!   its BDP then the run and decodes at once;
//! * a publisher's stream is decoded only while a pose-feed viewer or a re-encoding subscriber
//!   needs it, once for all of them; it is re-encoded once per distinct [`Wants`].

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

use bytes::Bytes;
use fba_codec::planes::{PlaneSplitter, StreamAssembler};
use fba_codec::{Decoded, Encoder, EncoderConfig, StreamingDecoder};
use fba_core::{BapFrame, BapMask, GroupMask};
use tokio::sync::mpsc;

use crate::config::{self, Config, MAX_INTRA_RUN_PLANES, RATE_WINDOW};
use crate::frame::{self, PLANE_INTRA, PLANE_START_CODE, Participant, Plane, ServerMsg, Wants};
use crate::viewer::ViewerBody;

/// What a connection's writer task sends.
#[derive(Debug)]
pub(crate) enum Out {
    /// A message that must not be dropped (welcome, join, leave, BDP).
    Control(Bytes),
    /// A plane (counted in the subscriber's plane queue).
    Plane(Bytes),
    /// Send this error, then close.
    Close(u16, String),
}

/// What the pose feed's writer task sends.
#[derive(Debug)]
pub(crate) enum PoseOut {
    /// A JSON message.
    Text(String),
    /// A binary pose record.
    Binary(Bytes),
}

/// Counters of the whole node, shown by `/stats`.
#[derive(Debug, Default)]
pub struct Stats {
    /// Open relay connections.
    pub connections: AtomicU64,
    /// Planes received from publishers (local and over NATS).
    pub planes_in: AtomicU64,
    /// Planes queued to subscribers.
    pub deliveries: AtomicU64,
    /// Planes dropped because a subscriber's queue was full (and up to the next intra plane).
    pub drops: AtomicU64,
    /// Planes not sent to a subscriber that waited for a publisher's first intra plane.
    pub skipped_before_intra: AtomicU64,
    /// Pose records sent to browsers.
    pub pose_records: AtomicU64,
    /// Pose records dropped because a browser's queue was full.
    pub pose_drops: AtomicU64,
    /// Planes written by re-encoders.
    pub reencoded_planes: AtomicU64,
    /// Connections closed for a protocol error, a bad token or a limit.
    pub refused: AtomicU64,
}

/// A local subscriber's end of its connection.
pub(crate) struct Subscriber {
    pub tx: mpsc::UnboundedSender<Out>,
    pub queued_planes: Arc<AtomicUsize>,
    pub queued_control: Arc<AtomicUsize>,
    pub wants: Wants,
    /// Publishers whose planes it skips until their next intra plane; `true`: because of a
    /// drop (counted as drops), `false`: it has not had one yet.
    pub waiting: HashMap<u16, bool>,
    /// Planes dropped for this subscriber.
    pub drops: u64,
    pub cap_planes: usize,
    pub cap_control: usize,
}

impl Subscriber {
    /// Queues a control message; false when the subscriber is too slow (it is then closed).
    fn control(&self, m: Bytes) -> bool {
        if self.queued_control.fetch_add(1, Ordering::Relaxed) >= self.cap_control {
            let _ = self.tx.send(Out::Close(
                config::code::TOO_SLOW,
                "subscriber queue full".into(),
            ));
            return false;
        }
        self.tx.send(Out::Control(m)).is_ok()
    }

    /// Queues a plane of `publisher`, or drops it (module doc).
    fn plane(&mut self, publisher: u16, m: &Bytes, intra: bool, stats: &Stats) {
        if let Some(&dropped) = self.waiting.get(&publisher) {
            if !intra {
                if dropped {
                    self.drops += 1;
                    stats.drops.fetch_add(1, Ordering::Relaxed);
                } else {
                    stats.skipped_before_intra.fetch_add(1, Ordering::Relaxed);
                }
                return;
            }
        }
        if self.queued_planes.load(Ordering::Relaxed) >= self.cap_planes {
            self.waiting.insert(publisher, true);
            self.drops += 1;
            stats.drops.fetch_add(1, Ordering::Relaxed);
            return;
        }
        self.waiting.remove(&publisher);
        self.queued_planes.fetch_add(1, Ordering::Relaxed);
        if self.tx.send(Out::Plane(m.clone())).is_ok() {
            stats.deliveries.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// Where a participant is connected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Origin {
    /// A connection of this node.
    Local,
    /// A participant of another node (NATS), by that node's id and its id there.
    Remote { node: u64, id: u16 },
}

/// A stream re-encoded for one distinct request.
struct Variant {
    wants: Wants,
    enc: Option<Encoder>,
    split: PlaneSplitter,
    seq: u32,
    run: Vec<Bytes>,
    run_valid: bool,
}

/// The decoder of a publisher's stream, for viewers and re-encoders.
struct Decoding {
    asm: StreamAssembler,
    dec: StreamingDecoder,
    waiting: bool,
    variants: Vec<Variant>,
}

impl Decoding {
    fn new() -> Decoding {
        Decoding {
            asm: StreamAssembler::new(),
            dec: StreamingDecoder::new(),
            waiting: true,
            variants: Vec::new(),
        }
    }

    /// Feeds one plane; returns the frames it completes.
    fn feed(&mut self, p: &Plane) -> Vec<BapFrame> {
        let mut out = Vec::new();
        if self.waiting {
            if !p.is_intra() {
                return out;
            }
            self.waiting = false;
        }
        self.asm
            .push_bits(&p.bits, p.bit_len(), p.flags & PLANE_START_CODE != 0);
        let bytes = self.asm.take_complete_bytes();
        let mut rest = &bytes[..];
        loop {
            match self.dec.update(rest) {
                Ok((used, ev)) => {
                    rest = &rest[used..];
                    match ev {
                        Decoded::Frame(_) => out.push(self.dec.frame().clone()),
                        Decoded::NeedMoreData if rest.is_empty() => break,
                        Decoded::NeedMoreData => {}
                        Decoded::End => break,
                    }
                }
                Err(_) => {
                    // A stream the decoder refuses: start again at the next intra plane.
                    self.asm = StreamAssembler::new();
                    self.dec = StreamingDecoder::new();
                    self.waiting = true;
                    break;
                }
            }
        }
        out
    }
}

/// What a publisher has sent.
#[derive(Default)]
struct Publisher {
    bdp_msg: Option<Bytes>,
    bdp_json: Option<Bytes>,
    run: Vec<Bytes>,
    run_valid: bool,
    last_seq: Option<u32>,
    rate: VecDeque<(Instant, usize)>,
    rate_bytes: usize,
    decoding: Option<Decoding>,
    body: Option<ViewerBody>,
    /// The viewer was told about this participant.
    shown: bool,
    planes: u64,
}

impl Publisher {
    fn kbps(&mut self, now: Instant) -> f32 {
        while let Some(&(t, n)) = self.rate.front() {
            if now.duration_since(t) <= RATE_WINDOW {
                break;
            }
            self.rate.pop_front();
            self.rate_bytes -= n;
        }
        (self.rate_bytes as f64 * 8.0 / RATE_WINDOW.as_secs_f64() / 1000.0) as f32
    }
}

/// A participant.
pub(crate) struct Member {
    pub name: String,
    pub origin: Origin,
    pub sub: Option<Subscriber>,
    publ: Publisher,
}

/// A browser's pose feed.
pub(crate) struct PoseSub {
    pub id: u64,
    pub tx: mpsc::Sender<PoseOut>,
}

/// The state of one room (behind its mutex).
pub(crate) struct RoomState {
    pub name: String,
    pub members: BTreeMap<u16, Member>,
    next_id: u16,
    pub viewers: Vec<PoseSub>,
}

/// A room.
pub(crate) struct Room {
    pub state: std::sync::Mutex<RoomState>,
}

/// Why a join was refused: code and message.
pub(crate) type Refusal = (u16, String);

fn now_us() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

/// The BAP mask of a set of groups.
fn mask_of_groups(groups: u32) -> BapMask {
    let mut m = BapMask::empty();
    for g in GroupMask(groups).iter() {
        for &id in g.members {
            m.insert(id);
        }
    }
    m
}

impl Room {
    pub fn new(name: &str) -> Room {
        Room {
            state: std::sync::Mutex::new(RoomState {
                name: name.to_string(),
                members: BTreeMap::new(),
                next_id: 1,
                viewers: Vec::new(),
            }),
        }
    }

    /// Locks the state (a poisoned lock is taken over: every update leaves it consistent).
    pub fn lock(&self) -> std::sync::MutexGuard<'_, RoomState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl RoomState {
    fn alloc_id(&mut self) -> Option<u16> {
        for _ in 0..=u16::MAX as u32 {
            let id = self.next_id;
            self.next_id = self.next_id.wrapping_add(1).max(1);
            if !self.members.contains_key(&id) {
                return Some(id);
            }
        }
        None
    }

    /// The local id of a remote participant.
    pub fn remote_id(&self, node: u64, id: u16) -> Option<u16> {
        self.members
            .iter()
            .find(|(_, m)| m.origin == Origin::Remote { node, id })
            .map(|(&k, _)| k)
    }

    /// Adds a participant. A local one (with `sub`) gets the welcome, every publisher's BDP
    /// and kept planes; everybody else local gets a join.
    pub fn join(
        &mut self,
        name: &str,
        origin: Origin,
        mut sub: Option<Subscriber>,
        cfg: &Config,
        stats: &Stats,
    ) -> Result<u16, Refusal> {
        if self.members.values().any(|m| m.name == name) {
            return Err((
                config::code::NAME_TAKEN,
                format!("{name} is already in room {}", self.name),
            ));
        }
        if self.members.len() >= cfg.max_participants_per_room {
            return Err((
                config::code::ROOM_FULL,
                format!(
                    "room {} has its maximum of {} participants",
                    self.name, cfg.max_participants_per_room
                ),
            ));
        }
        let id = self
            .alloc_id()
            .ok_or((config::code::ROOM_FULL, "no participant id left".into()))?;
        if let Some(s) = sub.as_mut() {
            let participants = self
                .members
                .iter()
                .map(|(&id, m)| Participant {
                    id,
                    name: m.name.clone(),
                })
                .collect();
            s.control(frame::encode_server(&ServerMsg::Welcome {
                you: id,
                participants,
            }));
            let ids: Vec<u16> = self.members.keys().copied().collect();
            for pid in ids {
                self.catch_up(pid, s, stats);
            }
        }
        let join = frame::encode_server(&ServerMsg::Join(Participant {
            id,
            name: name.to_string(),
        }));
        self.each_subscriber(|s| s.control(join.clone()));
        self.members.insert(
            id,
            Member {
                name: name.to_string(),
                origin,
                sub,
                publ: Publisher::default(),
            },
        );
        Ok(id)
    }

    /// A new subscriber catches up with publisher `pid`: BDP, then its kept run.
    fn catch_up(&mut self, pid: u16, s: &mut Subscriber, stats: &Stats) {
        let Some(m) = self.members.get_mut(&pid) else {
            return;
        };
        let p = &mut m.publ;
        if let Some(b) = &p.bdp_msg {
            s.control(b.clone());
        }
        let run: Option<Vec<Bytes>> = if s.wants.is_as_published() {
            p.run_valid.then(|| p.run.clone())
        } else {
            let d = p.decoding.get_or_insert_with(Decoding::new);
            if !d.variants.iter().any(|v| v.wants == s.wants) {
                d.variants.push(Variant {
                    wants: s.wants,
                    enc: None,
                    split: PlaneSplitter::new(),
                    seq: 0,
                    run: Vec::new(),
                    run_valid: false,
                });
                // A decoder that starts now decodes the kept run at once.
                if d.dec.stats().planes == 0 && d.waiting && p.run_valid {
                    let run = p.run.clone();
                    for msg in &run {
                        if let Some(plane) = frame::plane_of_peer_message(msg) {
                            let frames = d.feed(&plane);
                            for f in frames {
                                for v in d.variants.iter_mut() {
                                    encode_variant(v, &d.dec, &f, pid, stats);
                                }
                            }
                        }
                    }
                }
            }
            d.variants
                .iter()
                .find(|v| v.wants == s.wants)
                .and_then(|v| v.run_valid.then(|| v.run.clone()))
        };
        match run {
            Some(run) if !run.is_empty() => {
                for msg in &run {
                    s.plane(pid, msg, true, stats);
                }
            }
            _ => {
                s.waiting.insert(pid, false);
            }
        }
    }

    fn each_subscriber(&mut self, mut f: impl FnMut(&mut Subscriber) -> bool) {
        for m in self.members.values_mut() {
            if let Some(s) = m.sub.as_mut() {
                if !f(s) {
                    m.sub = None;
                }
            }
        }
    }

    /// Removes a participant; tells the others.
    pub fn leave(&mut self, id: u16) -> Option<Member> {
        let m = self.members.remove(&id)?;
        let left = frame::encode_server(&ServerMsg::Left { id });
        self.each_subscriber(|s| {
            s.waiting.remove(&id);
            s.control(left.clone())
        });
        if m.publ.shown {
            self.send_viewers(PoseOut::Text(format!(r#"{{"type":"leave","id":{id}}}"#)));
        }
        Some(m)
    }

    /// A participant's BDP.
    pub fn bdp(&mut self, id: u16, json: Bytes, cfg: &Config) {
        let msg = frame::encode_server(&ServerMsg::PeerBdp {
            publisher: id,
            json: json.clone(),
        });
        self.each_subscriber(|s| s.control(msg.clone()));
        if let Some(m) = self.members.get_mut(&id) {
            m.publ.bdp_msg = Some(msg);
            m.publ.bdp_json = Some(json);
            m.publ.body = None;
        }
        if cfg.viewer.is_some() {
            self.show(id, cfg);
        }
    }

    /// Computes a participant's body and tells the viewers (once it has a BDP or a plane).
    fn show(&mut self, id: u16, cfg: &Config) {
        let Some(viewer) = cfg.viewer.as_ref() else {
            return;
        };
        let Some(m) = self.members.get_mut(&id) else {
            return;
        };
        if m.publ.body.is_none() {
            let body = match viewer.body(m.publ.bdp_json.as_deref()) {
                Ok(b) => b,
                Err(_) => match viewer.body(None) {
                    Ok(b) => b,
                    Err(_) => return,
                },
            };
            m.publ.body = Some(body);
        }
        if !m.publ.shown {
            m.publ.shown = true;
            let p = participant_json(&self.name, id, m);
            self.send_viewers(PoseOut::Text(format!(
                r#"{{"type":"join",{}}}"#,
                &p[1..p.len() - 1]
            )));
        }
    }

    fn send_viewers(&mut self, m: PoseOut) {
        let mut m = Some(m);
        let n = self.viewers.len();
        self.viewers.retain(|v| !v.tx.is_closed());
        for (i, v) in self.viewers.iter().enumerate() {
            let out = if i + 1 == n.min(self.viewers.len()) {
                m.take()
            } else {
                m.as_ref().map(clone_pose)
            };
            if let Some(out) = out {
                let _ = v.tx.try_send(out);
            }
        }
    }

    /// The pose feed's welcome: every participant with a body.
    pub fn viewer_welcome(&mut self, cfg: &Config) -> String {
        let ids: Vec<u16> = self.members.keys().copied().collect();
        for &id in &ids {
            let has = self
                .members
                .get(&id)
                .is_some_and(|m| m.publ.planes > 0 || m.publ.bdp_json.is_some());
            if has {
                // Announced to the viewers there are; the new one is not among them yet.
                self.show(id, cfg);
            }
        }
        let ps: Vec<String> = self
            .members
            .iter()
            .filter(|(_, m)| m.publ.body.is_some())
            .map(|(&id, m)| participant_json(&self.name, id, m))
            .collect();
        format!(
            r#"{{"type":"welcome","room":{},"participants":[{}]}}"#,
            json_str(&self.name),
            ps.join(",")
        )
    }

    /// Starts decoding every publisher for a new viewer.
    pub fn start_decoding_all(&mut self) {
        let ids: Vec<u16> = self.members.keys().copied().collect();
        for pid in ids {
            let Some(m) = self.members.get_mut(&pid) else {
                continue;
            };
            let p = &mut m.publ;
            if p.decoding.is_none() {
                let mut d = Decoding::new();
                if p.run_valid {
                    for msg in &p.run {
                        if let Some(plane) = frame::plane_of_peer_message(msg) {
                            d.feed(&plane);
                        }
                    }
                }
                p.decoding = Some(d);
            }
        }
    }

    /// A body by participant id (for `/room/{room}/body/{id}.glb`).
    pub fn body(&self, id: u16) -> Option<ViewerBody> {
        self.members.get(&id).and_then(|m| m.publ.body.clone())
    }

    /// A plane of publisher `id`. `msg` is the `PeerPlane` message to forward (`plane` parsed
    /// from it). Returns false for a plane that repeats an earlier sequence number (over NATS).
    pub fn plane(
        &mut self,
        id: u16,
        msg: Bytes,
        plane: &Plane,
        cfg: &Config,
        stats: &Stats,
    ) -> bool {
        let now = Instant::now();
        let Some(m) = self.members.get_mut(&id) else {
            return false;
        };
        let p = &mut m.publ;
        if let Some(last) = p.last_seq {
            if m.origin != Origin::Local && plane.seq.wrapping_sub(last) as i32 <= 0 {
                return false;
            }
        }
        p.last_seq = Some(plane.seq);
        p.planes += 1;
        stats.planes_in.fetch_add(1, Ordering::Relaxed);
        let intra = plane.is_intra();
        if intra {
            p.run.clear();
            p.run_valid = true;
        }
        if p.run_valid {
            if p.run.len() < MAX_INTRA_RUN_PLANES {
                p.run.push(msg.clone());
            } else {
                p.run.clear();
                p.run_valid = false;
            }
        }
        p.rate.push_back((now, plane.bits.len()));
        p.rate_bytes += plane.bits.len();
        let kbps = p.kbps(now);
        // Raw fan-out.
        for (&sid, sm) in self.members.iter_mut() {
            if sid == id {
                continue;
            }
            if let Some(s) = sm.sub.as_mut() {
                if s.wants.is_as_published() {
                    s.plane(id, &msg, intra, stats);
                }
            }
        }
        // Decoding for viewers and re-encoders.
        let has_viewers = !self.viewers.is_empty();
        if has_viewers && self.members.get(&id).is_some_and(|m| !m.publ.shown) {
            self.show(id, cfg);
        }
        let Some(m) = self.members.get_mut(&id) else {
            return true;
        };
        let p = &mut m.publ;
        if has_viewers && p.decoding.is_none() {
            p.decoding = Some(Decoding::new());
        }
        let Some(d) = p.decoding.as_mut() else {
            return true;
        };
        if !has_viewers && d.variants.is_empty() {
            p.decoding = None;
            return true;
        }
        let frames = d.feed(plane);
        let mut poses = Vec::new();
        let mut variant_out: Vec<(Wants, Bytes, bool)> = Vec::new();
        for f in &frames {
            if has_viewers {
                if let (Some(viewer), Some(body)) = (cfg.viewer.as_ref(), p.body.as_ref()) {
                    let mut rec = Vec::with_capacity(12 + 16 * body.joints.len() + 12);
                    rec.push(1u8);
                    rec.push(0u8);
                    rec.extend_from_slice(&id.to_le_bytes());
                    rec.extend_from_slice(&f.number.to_le_bytes());
                    rec.extend_from_slice(&kbps.to_le_bytes());
                    viewer.pose(body, f, &mut rec);
                    poses.push(Bytes::from(rec));
                }
            }
            for v in d.variants.iter_mut() {
                for (msg, intra) in encode_variant(v, &d.dec, f, id, stats) {
                    variant_out.push((v.wants, msg, intra));
                }
            }
        }
        for rec in poses {
            for v in &self.viewers {
                if v.tx.try_send(PoseOut::Binary(rec.clone())).is_ok() {
                    stats.pose_records.fetch_add(1, Ordering::Relaxed);
                } else {
                    stats.pose_drops.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        for (wants, msg, intra) in variant_out {
            for (&sid, sm) in self.members.iter_mut() {
                if sid == id {
                    continue;
                }
                if let Some(s) = sm.sub.as_mut() {
                    if s.wants == wants {
                        s.plane(id, &msg, intra, stats);
                    }
                }
            }
        }
        true
    }

    /// Drops the re-encoders nobody wants any more.
    pub fn prune_variants(&mut self) {
        let wanted: Vec<Wants> = self
            .members
            .values()
            .filter_map(|m| m.sub.as_ref().map(|s| s.wants))
            .collect();
        for m in self.members.values_mut() {
            if let Some(d) = m.publ.decoding.as_mut() {
                d.variants.retain(|v| wanted.contains(&v.wants));
            }
        }
    }

    /// What `/stats` shows of this room.
    pub fn stats_json(&self) -> serde_json::Value {
        let members: Vec<serde_json::Value> = self
            .members
            .iter()
            .map(|(&id, m)| {
                serde_json::json!({
                    "id": id,
                    "name": m.name,
                    "remote": m.origin != Origin::Local,
                    "planes": m.publ.planes,
                    "kept_planes": m.publ.run.len(),
                    "drops": m.sub.as_ref().map(|s| s.drops).unwrap_or(0),
                    "queued": m.sub.as_ref().map(|s| s.queued_planes.load(Ordering::Relaxed)).unwrap_or(0),
                    "reencoders": m.publ.decoding.as_ref().map(|d| d.variants.len()).unwrap_or(0),
                })
            })
            .collect();
        serde_json::json!({ "name": self.name, "participants": members, "viewers": self.viewers.len() })
    }

    /// The local participants' state for a node that asks over NATS: (id, name, BDP, run).
    pub fn local_state(&self) -> Vec<(u16, String, Option<Bytes>, Vec<Bytes>)> {
        self.members
            .iter()
            .filter(|(_, m)| m.origin == Origin::Local)
            .map(|(&id, m)| {
                let run = if m.publ.run_valid {
                    m.publ.run.clone()
                } else {
                    Vec::new()
                };
                (id, m.name.clone(), m.publ.bdp_json.clone(), run)
            })
            .collect()
    }
}

/// Pushes a decoded frame into a re-encoder; returns the `PeerPlane` messages it completes.
fn encode_variant(
    v: &mut Variant,
    dec: &StreamingDecoder,
    f: &BapFrame,
    publisher: u16,
    stats: &Stats,
) -> Vec<(Bytes, bool)> {
    let mut out = Vec::new();
    if v.enc.is_none() {
        let fps = dec
            .frame_rate()
            .map(|r| r.fps())
            .unwrap_or(fba_codec::DEFAULT_FRAME_RATE);
        let cfg = EncoderConfig {
            frame_rate: fps,
            target_kbps: (v.wants.kbps > 0).then_some(v.wants.kbps as f64),
            mask: (v.wants.groups & Wants::ALL_GROUPS != Wants::ALL_GROUPS)
                .then(|| mask_of_groups(v.wants.groups)),
            // Live: a re-encoded plane leaves with its frame.
            low_delay: true,
            ..EncoderConfig::default()
        };
        match Encoder::new(cfg) {
            Ok(e) => v.enc = Some(e),
            Err(_) => return out,
        }
    }
    let Some(enc) = v.enc.as_mut() else {
        return out;
    };
    if enc.push_frame(f).is_err() {
        v.enc = None;
        return out;
    }
    let bytes = enc.take_bytes();
    if bytes.is_empty() {
        return out;
    }
    let planes = match v.split.push(&bytes) {
        Ok(p) => p,
        Err(_) => {
            v.enc = None;
            v.split = PlaneSplitter::new();
            return out;
        }
    };
    for pb in planes {
        let pad_bits = pb.pad_bits();
        let plane = Plane {
            seq: v.seq,
            timestamp_us: now_us(),
            flags: (pb.starts_with_start_code as u8 * PLANE_START_CODE)
                | (pb.is_intra as u8 * PLANE_INTRA),
            pad_bits,
            bits: Bytes::from(pb.bytes),
        };
        v.seq = v.seq.wrapping_add(1);
        let msg = frame::encode_server(&ServerMsg::PeerPlane { publisher, plane });
        let intra = pb.is_intra;
        if intra {
            v.run.clear();
            v.run_valid = true;
        }
        if v.run_valid && v.run.len() < MAX_INTRA_RUN_PLANES {
            v.run.push(msg.clone());
        }
        stats.reencoded_planes.fetch_add(1, Ordering::Relaxed);
        out.push((msg, intra));
    }
    out
}

fn clone_pose(p: &PoseOut) -> PoseOut {
    match p {
        PoseOut::Text(t) => PoseOut::Text(t.clone()),
        PoseOut::Binary(b) => PoseOut::Binary(b.clone()),
    }
}

/// A JSON string literal.
pub(crate) fn json_str(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

/// The URL of a participant's body.
pub(crate) fn body_url(room: &str, id: u16) -> String {
    let enc: String = room
        .bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect();
    format!("/room/{enc}/body/{id}.glb")
}

fn participant_json(room: &str, id: u16, m: &Member) -> String {
    let joints: Vec<serde_json::Value> = m
        .publ
        .body
        .as_ref()
        .map(|b| {
            b.joints
                .iter()
                .map(|j| serde_json::Value::String(j.clone()))
                .collect()
        })
        .unwrap_or_default();
    serde_json::json!({
        "id": id,
        "name": m.name,
        "body_url": body_url(room, id),
        "joints": joints,
    })
    .to_string()
}
