//! `fba demo`: the demo world. With nothing to download it starts an in-process relay on
//! 127.0.0.1 and puts three avatars into one room — one walking a circle (the walk engine of
//! `fba_control::skills`), one chatting actor replaying a built-in conversation
//! (`fba_control::actor`), one driven through the IK by synthetic trackers
//! (`fba_control::direct`) — each coded live by the bandwidth-driven encoder. It prints the
//! viewer's URL and, about once a second, what a subscriber of the room receives (kbit/s) and
//! how far the decoded stream strays from each avatar's source frames (p99 vertex error, cm);
//! at the end (Ctrl-C or `--seconds`) a summary. `fba demo --codec` is the codec table of
//! `commands::demo`.

use std::collections::{HashMap, VecDeque};
use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use fba_body::metric::{ErrorAccumulator, lever_arms, measured_joints};
use fba_body::skeleton::Skeleton;
use fba_codec::planes::PlaneSplitter;
use fba_codec::{Encoder, EncoderConfig};
use fba_control::actor::Actor;
use fba_control::direct::DirectControl;
use fba_control::direct::accuracy::frame_values;
use fba_control::direct::calibrate::Calibration;
use fba_control::direct::ik::IkOptions;
use fba_control::direct::synth::{SynthOptions, synthesize};
use fba_control::direct::tracker::TrackerFrame;
use fba_control::skills::Skill;
use fba_control::skills::walk::{Walk, WalkParams};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::{BapFrame, BapId, BapMask};
use fba_relay::client;
use fba_relay::frame::{Hello, ServerMsg, Wants};
use fba_relay::{Config, token};
use tokio::sync::watch;

use crate::net;

/// The relay port tried first; a free one when it is taken.
pub const DEFAULT_PORT: u16 = 7000;
/// The room the avatars share.
const ROOM: &str = "demo";
/// Seconds an access token of the demo is valid.
const TOKEN_TTL: u64 = 24 * 3600;
/// Seconds of each accumulated error segment of the summary (bounds its memory).
const SEGMENT_S: f64 = 60.0;
/// Seconds of the tracker avatar's built-in motion (then it loops).
const TRACKED_LOOP_S: f64 = 12.0;
/// Seconds between the end of the actor's reply and the next line typed to it.
const CHAT_PAUSE_S: f64 = 2.0;
/// The walker's speed (m/s) and turn rate (rad/s): a circle of about 1.45 m radius.
const WALK_SPEED: f64 = 0.8;
const WALK_TURN: f64 = 0.55;
/// Where the walker starts, mm (X, Z) from its place: so that it circles 3 m behind the two
/// that stand (the viewer sets the participants side by side along X).
const WALKER_START_MM: (i32, i32) = (-1450, -3000);

/// The conversation the actor replays, a line at a time, in a loop.
const CONVERSATION: [&str; 7] = [
    "Hello, who are you?",
    "I feel a little tired today.",
    "Maybe I work too much.",
    "Yes, I think so.",
    "I am not sure what to do about it.",
    "No, I do not want a holiday.",
    "Goodbye.",
];

/// Options of the demo world.
pub struct WorldArgs {
    /// Seconds to run; `None`: until Ctrl-C.
    pub seconds: Option<f64>,
    /// Frames per second of every avatar.
    pub fps: f64,
    /// Port of the relay to try first.
    pub port: u16,
}

/// What one avatar measured, shared between its task and the table.
#[derive(Default)]
struct Meter {
    /// Frames produced.
    frames: u64,
    /// Errors of the current table window.
    window: Option<ErrorAccumulator>,
    /// Errors of the current summary segment.
    segment: Option<ErrorAccumulator>,
    /// Worst p99 of the finished segments, cm.
    worst_p99_cm: f64,
    /// Largest angle error so far, degrees.
    max_angle_deg: f64,
    /// Frames in the current segment.
    segment_frames: u64,
    /// The actor's latest reply.
    last_reply: Option<String>,
    /// An error that stopped the avatar.
    failed: Option<String>,
}

/// One avatar of the world: a name, how it is controlled, its target rate and its frames.
struct Avatar {
    name: &'static str,
    control: &'static str,
    kbps: f64,
    source: Box<dyn FrameSource + Send>,
}

/// Produces an avatar's frames one at a time.
trait FrameSource {
    /// The next frame (numbered by the caller); `say` reports a line of conversation.
    fn next(&mut self, dt: f64, say: &mut dyn FnMut(String, bool)) -> BapFrame;
}

/// Moves the root by `x` and `z` mm (BAPs 182 and 183, root translations in mm).
fn offset_root(f: &mut BapFrame, (x, z): (i32, i32)) {
    for (i, d) in [(182, x), (183, z)] {
        if let Some(b) = BapId::new(i) {
            f.set(b, f.value_or_default(b).saturating_add(d));
        }
    }
}

/// The walker: [`WALK_SPEED`] turning left at [`WALK_TURN`], behind the others.
struct Walker {
    walk: Walk,
    mask: BapMask,
    started: bool,
}

impl FrameSource for Walker {
    fn next(&mut self, dt: f64, _: &mut dyn FnMut(String, bool)) -> BapFrame {
        let p = self.walk.step(if self.started { dt } else { 0.0 });
        self.started = true;
        let mut f = p.to_frame(0, &self.mask);
        offset_root(&mut f, WALKER_START_MM);
        f
    }
}

/// The actor: lines of [`CONVERSATION`] typed on a timer, its gestures and idle behaviour.
struct Chatter {
    actor: Actor,
    mask: BapMask,
    t: f64,
    next_line_at: f64,
    line: usize,
    started: bool,
    restart: bool,
}

impl Chatter {
    fn new(mask: BapMask) -> Result<Chatter> {
        Ok(Chatter {
            actor: Actor::with_default_script(1).context("the actor's built-in script")?,
            mask,
            t: 0.0,
            next_line_at: 1.0,
            line: 0,
            started: false,
            restart: false,
        })
    }
}

impl FrameSource for Chatter {
    fn next(&mut self, dt: f64, say: &mut dyn FnMut(String, bool)) -> BapFrame {
        let dt = if self.started { dt } else { 0.0 };
        self.started = true;
        self.t += dt;
        if !self.actor.speaking() && self.t >= self.next_line_at {
            if self.restart {
                if let Ok(a) = Actor::with_default_script(1) {
                    self.actor = a;
                }
                self.restart = false;
            }
            let reply = if self.line == 0 && !self.restart {
                let r = self.actor.greet();
                say(r.text.clone(), true);
                self.line = 1;
                r
            } else {
                let typed = CONVERSATION[(self.line - 1) % CONVERSATION.len()];
                say(typed.to_string(), false);
                let r = self.actor.hear(typed);
                say(r.text.clone(), true);
                self.line += 1;
                if r.finished || self.line > CONVERSATION.len() {
                    self.line = 0;
                    self.restart = true;
                }
                r
            };
            self.next_line_at = self.t + reply.duration + CHAT_PAUSE_S;
        }
        self.actor.step(dt).to_frame(0, &self.mask)
    }
}

/// The tracked avatar: six synthetic trackers on the built-in motion, through the IK.
struct Tracked {
    ctl: DirectControl,
    readings: Vec<TrackerFrame>,
    i: usize,
    fps: f64,
}

impl Tracked {
    fn new(fps: f64) -> Tracked {
        let skel = Skeleton::hanim();
        let n = (TRACKED_LOOP_S * fps).round().max(2.0) as u32;
        let motion = demo_motion(DemoBody::Subset66, n, fps);
        let values = frame_values(&motion);
        let opts = SynthOptions::default();
        let s = synthesize(&skel, &values, fps, &opts);
        let cal = if s.calibration.is_empty() {
            Calibration::identity()
        } else {
            Calibration::from_pose(&skel, opts.calibration_pose, &s.calibration, Some(1.0))
                .unwrap_or_default()
        };
        let ctl = DirectControl::new(skel, cal, IkOptions::default()).with_roles(&opts.roles);
        Tracked {
            ctl,
            readings: s.frames,
            i: 0,
            fps,
        }
    }
}

impl FrameSource for Tracked {
    fn next(&mut self, _: f64, _: &mut dyn FnMut(String, bool)) -> BapFrame {
        let n = self.readings.len().max(1);
        let mut r = self.readings[self.i % n].clone();
        // Readings keep counting up through the loop (the controller holds by time).
        r.time = self.i as f64 / self.fps;
        self.i += 1;
        self.ctl.step(&r)
    }
}

/// The BAPs a skill drives over its first seconds (a stable coded mask).
fn skill_mask(skill: &mut dyn Skill, seconds: f64, fps: f64) -> BapMask {
    let n = (seconds * fps) as u32;
    (0..n).fold(BapMask::empty(), |m, i| {
        m.union(skill.step(if i == 0 { 0.0 } else { 1.0 / fps }).mask())
    })
}

fn avatars(fps: f64) -> Result<Vec<Avatar>> {
    let params = WalkParams {
        speed: WALK_SPEED,
        turn: WALK_TURN,
        seed: 1,
        ..Default::default()
    };
    let mut probe = Walk::new(params).context("the walker")?;
    let walk_mask = skill_mask(&mut probe, 4.0, fps);
    let mut probe = Actor::with_default_script(1).context("the actor's built-in script")?;
    let _ = probe.greet();
    let mut actor_mask = skill_mask(&mut probe, 2.0, fps);
    let _ = probe.hear(CONVERSATION[1]);
    actor_mask = actor_mask.union(&skill_mask(&mut probe, 3.0, fps));
    // Gestures may move any joint of the arms and head: code every standard BAP they could use.
    actor_mask = actor_mask.union(&DemoBody::Full.mask());
    Ok(vec![
        Avatar {
            name: "walker",
            control: "skills::walk",
            kbps: 12.0,
            source: Box::new(Walker {
                walk: Walk::new(params).context("the walker")?,
                mask: walk_mask,
                started: false,
            }),
        },
        Avatar {
            name: "actor",
            control: "actor (chat)",
            kbps: 6.0,
            source: Box::new(Chatter::new(actor_mask)?),
        },
        Avatar {
            name: "tracked",
            control: "direct (6 trackers, IK)",
            kbps: 16.0,
            source: Box::new(Tracked::new(fps)),
        },
    ])
}

fn lock(m: &Mutex<Meter>) -> std::sync::MutexGuard<'_, Meter> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Adds one frame's error to a meter.
fn measure(
    meter: &Mutex<Meter>,
    body: &Skeleton,
    joints: &[usize],
    src: &BapFrame,
    dec: &BapFrame,
) {
    let mut acc = ErrorAccumulator::new(joints.to_vec());
    acc.add(body, src, dec);
    let mut m = lock(meter);
    match &mut m.window {
        Some(w) => w.merge(&acc),
        None => m.window = Some(acc.clone()),
    }
    match &mut m.segment {
        Some(s) => s.merge(&acc),
        None => m.segment = Some(acc),
    }
    m.segment_frames += 1;
}

/// Runs one avatar: frames at `fps`, coded live, published, and decoded again for the error.
async fn run_avatar(
    mut a: Avatar,
    url: String,
    secret: Arc<Vec<u8>>,
    fps: f64,
    meter: Arc<Mutex<Meter>>,
    mut stop: watch::Receiver<bool>,
    chat: Arc<Mutex<Vec<String>>>,
) -> Result<()> {
    let hello = Hello {
        room: ROOM.into(),
        name: a.name.into(),
        token: token::issue(&secret, ROOM, a.name, token::now_secs() + TOKEN_TTL),
        wants: Wants::AS_PUBLISHED,
    };
    let (mut tx, mut rx, _) =
        client::connect(&url, hello, fba_relay::config::DEFAULT_MAX_MESSAGE_BYTES)
            .await
            .with_context(|| format!("{}: cannot join the room at {url}", a.name))?;
    // The other avatars' planes come back to every participant: read and drop them.
    let drain = tokio::spawn(async move { while let Ok(Some(_)) = rx.recv_raw().await {} });
    let body = Skeleton::hanim();
    let cfg = EncoderConfig {
        frame_rate: fps,
        target_kbps: Some(a.kbps),
        low_delay: true,
        weights: Some(lever_arms(&body)),
        ..EncoderConfig::default()
    };
    let mut enc = Encoder::new(cfg).with_context(|| format!("{}: the encoder", a.name))?;
    let mut split = PlaneSplitter::new();
    let mut sources: VecDeque<BapFrame> = VecDeque::new();
    let mut joints: Option<Vec<usize>> = None;
    let mut prev_decoded: Option<BapFrame> = None;
    let mut seq = 0u32;
    let dt = 1.0 / fps;
    let t0 = Instant::now();
    let mut n = 0u32;
    let result: Result<()> = async {
        loop {
            let at = t0 + Duration::from_secs_f64(n as f64 / fps);
            tokio::select! {
                _ = tokio::time::sleep_until(at.into()) => {}
                _ = stop.changed() => break,
            }
            if *stop.borrow() {
                break;
            }
            let mut lines = Vec::new();
            let mut f = a
                .source
                .next(dt, &mut |text, actor| lines.push((text, actor)));
            if !lines.is_empty() {
                let mut c = chat.lock().unwrap_or_else(|e| e.into_inner());
                for (text, actor) in lines {
                    if actor {
                        lock(&meter).last_reply = Some(text.clone());
                    }
                    c.push(format!(
                        "  {} {text}",
                        if actor { "actor ›" } else { "you   ›" }
                    ));
                }
            }
            f.number = n;
            let js = joints.get_or_insert_with(|| measured_joints(f.mask()));
            enc.push_frame(&f)
                .with_context(|| format!("{}: encoding frame {n}", a.name))?;
            sources.push_back(f);
            let bytes = enc.take_bytes();
            let mut planes = Vec::new();
            split
                .push_with(&bytes, |p, dec| planes.push((p, dec.frame().clone())))
                .with_context(|| format!("{}: decoding its own stream", a.name))?;
            for (p, decoded) in planes {
                // Frames the plane skipped hold the previous decoded frame; its own frame is
                // the decoded one.
                let first = p.frame + 1 - p.frames.max(1);
                while let Some(src) = sources.front() {
                    if src.number > p.frame {
                        break;
                    }
                    let src = sources.pop_front().unwrap_or_else(|| BapFrame::new(0));
                    if src.number < first {
                        continue;
                    }
                    let got = if src.number == p.frame {
                        &decoded
                    } else {
                        prev_decoded.as_ref().unwrap_or(&decoded)
                    };
                    measure(&meter, &body, js, &src, got);
                }
                prev_decoded = Some(decoded);
                tx.send(&net::plane_msg(seq, &p))
                    .await
                    .with_context(|| format!("{}: sending to the relay", a.name))?;
                seq = seq.wrapping_add(1);
            }
            lock(&meter).frames += 1;
            n = n.wrapping_add(1);
        }
        Ok(())
    }
    .await;
    if let Err(e) = &result {
        lock(&meter).failed = Some(format!("{e:#}"));
    }
    let _ = tx.leave().await;
    drain.abort();
    result
}

/// A subscriber of the room counting the bits it receives from each avatar.
async fn monitor(
    url: String,
    secret: Arc<Vec<u8>>,
    bits: Arc<Mutex<HashMap<String, u64>>>,
    ready: tokio::sync::oneshot::Sender<()>,
) -> Result<()> {
    let name = "monitor";
    let hello = Hello {
        room: ROOM.into(),
        name: name.into(),
        token: token::issue(&secret, ROOM, name, token::now_secs() + TOKEN_TTL),
        wants: Wants::AS_PUBLISHED,
    };
    let (tx, mut rx, welcome) =
        client::connect(&url, hello, fba_relay::config::DEFAULT_MAX_MESSAGE_BYTES)
            .await
            .with_context(|| format!("cannot join the room at {url}"))?;
    let _ = ready.send(());
    let mut names: HashMap<u16, String> = welcome
        .participants
        .into_iter()
        .map(|p| (p.id, p.name))
        .collect();
    while let Ok(Some(m)) = rx.recv().await {
        match m {
            ServerMsg::Join(p) => {
                names.insert(p.id, p.name);
            }
            ServerMsg::PeerPlane { publisher, plane } => {
                if let Some(n) = names.get(&publisher) {
                    let mut b = bits.lock().unwrap_or_else(|e| e.into_inner());
                    *b.entry(n.clone()).or_default() += plane.bit_len();
                }
            }
            _ => {}
        }
    }
    drop(tx);
    Ok(())
}

/// Binds 127.0.0.1:`port`, or a free port when it is taken.
async fn bind(port: u16) -> Result<tokio::net::TcpListener> {
    match tokio::net::TcpListener::bind(("127.0.0.1", port)).await {
        Ok(l) => Ok(l),
        Err(_) => tokio::net::TcpListener::bind(("127.0.0.1", 0))
            .await
            .context("cannot listen on 127.0.0.1 (no free port)"),
    }
}

/// A row of the summary or the live table for one avatar.
struct Row {
    kbps: f64,
    p99_cm: f64,
    max_deg: f64,
}

fn fmt_cell(r: &Row) -> String {
    format!("{:>7.2} {:>7.2}", r.kbps, r.p99_cm)
}

fn shorten(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}

/// `fba demo`: the demo world.
pub fn demo_world(a: WorldArgs) -> Result<()> {
    if let Some(s) = a.seconds {
        if !(s > 0.0 && s <= 24.0 * 3600.0) {
            bail!("--seconds must be in (0, 86400], got {s}");
        }
    }
    if !(5.0..=60.0).contains(&a.fps) {
        bail!("--fps must be in [5, 60], got {}", a.fps);
    }
    let fps = a.fps;
    let avatars = avatars(fps)?;
    let secret = net::random_secret()?.into_bytes();
    let rt = net::runtime()?;
    rt.block_on(async move {
        let listener = bind(a.port).await?;
        let addr = listener.local_addr().context("the relay's address")?;
        let mut config = Config::new(secret.clone());
        config.viewer = Some(crate::viewer_feed::viewer());
        let (relay_stop_tx, relay_stop_rx) = tokio::sync::oneshot::channel::<()>();
        let relay = tokio::spawn(async move {
            fba_relay::run(listener, config, async move {
                let _ = relay_stop_rx.await;
            })
            .await
        });
        let url = format!("ws://{addr}");
        let secret = Arc::new(secret);
        let viewer_token = token::issue(&secret, ROOM, "viewer", token::now_secs() + TOKEN_TTL);
        let out = |s: String| {
            let mut o = std::io::stdout().lock();
            let _ = writeln!(o, "{s}");
            let _ = o.flush();
        };
        out(format!(
            "fba demo: relay on {addr}, room {ROOM}: three avatars at {fps} fps, bandwidth-driven coding"
        ));
        out(format!(
            "  viewer: http://{addr}/?room={ROOM}&token={viewer_token}"
        ));
        out(format!(
            "  {} (Ctrl-C ends it; `fba demo --codec` prints the codec table)\n",
            match a.seconds {
                Some(s) => format!("runs {s} s"),
                None => "runs until Ctrl-C".to_string(),
            }
        ));

        let bits: Arc<Mutex<HashMap<String, u64>>> = Arc::default();
        let (ready_tx, ready_rx) = tokio::sync::oneshot::channel();
        let mon = tokio::spawn(monitor(url.clone(), secret.clone(), bits.clone(), ready_tx));
        match tokio::time::timeout(Duration::from_secs(10), ready_rx).await {
            Ok(Ok(())) => {}
            _ => {
                let _ = relay_stop_tx.send(());
                return match mon.await {
                    Ok(Err(e)) => Err(e),
                    _ => Err(anyhow::anyhow!("the demo's relay at {addr} did not answer")),
                };
            }
        }
        let (stop_tx, stop_rx) = watch::channel(false);
        let chat: Arc<Mutex<Vec<String>>> = Arc::default();
        let names: Vec<(&'static str, &'static str, f64)> =
            avatars.iter().map(|a| (a.name, a.control, a.kbps)).collect();
        let meters: Vec<Arc<Mutex<Meter>>> =
            names.iter().map(|_| Arc::new(Mutex::new(Meter::default()))).collect();
        let tasks: Vec<_> = avatars
            .into_iter()
            .zip(&meters)
            .map(|(av, m)| {
                tokio::spawn(run_avatar(
                    av,
                    url.clone(),
                    secret.clone(),
                    fps,
                    m.clone(),
                    stop_rx.clone(),
                    chat.clone(),
                ))
            })
            .collect();

        let mut header = format!("{:>5}", "s");
        for (n, _, _) in &names {
            header.push_str(&format!("  {:>15}", format!("{n} kbps cm")));
        }
        header.push_str("  actor's last reply");
        out(header);
        let start = Instant::now();
        let end = a.seconds.map(|s| start + Duration::from_secs_f64(s));
        let mut last_bits: HashMap<String, u64> = HashMap::new();
        let mut last_t = start;
        let mut tick = 1u64;
        let interrupted = net::interrupted();
        tokio::pin!(interrupted);
        let mut stopped_by = "time";
        loop {
            let mut at = start + Duration::from_secs(tick);
            if let Some(e) = end {
                at = at.min(e);
            }
            tokio::select! {
                _ = tokio::time::sleep_until(at.into()) => {}
                _ = &mut interrupted => { stopped_by = "Ctrl-C"; break; }
            }
            let now = Instant::now();
            let dt = (now - last_t).as_secs_f64().max(1e-3);
            last_t = now;
            for line in std::mem::take(&mut *chat.lock().unwrap_or_else(|e| e.into_inner())) {
                out(line);
            }
            let b = bits.lock().unwrap_or_else(|e| e.into_inner()).clone();
            let mut row = format!("{:>5.0}", (now - start).as_secs_f64());
            let mut reply = String::new();
            let mut failed = None;
            for ((name, _, _), m) in names.iter().zip(&meters) {
                let got = b.get(*name).copied().unwrap_or(0);
                let before = last_bits.insert(name.to_string(), got).unwrap_or(0);
                let mut m = lock(m);
                let w = m.window.take().map(|w| w.stats()).unwrap_or_default();
                if let Some(s) = &m.segment {
                    if m.segment_frames as f64 >= SEGMENT_S * fps {
                        let st = s.stats();
                        m.worst_p99_cm = m.worst_p99_cm.max(st.p99_cm);
                        m.max_angle_deg = m.max_angle_deg.max(st.max_angle_deg);
                        m.segment = None;
                        m.segment_frames = 0;
                    }
                }
                if let Some(r) = &m.last_reply {
                    reply = r.clone();
                }
                if let Some(e) = &m.failed {
                    failed = Some(format!("{name}: {e}"));
                }
                let r = Row {
                    kbps: got.saturating_sub(before) as f64 / dt / 1000.0,
                    p99_cm: w.p99_cm,
                    max_deg: 0.0,
                };
                row.push_str(&format!("  {}", fmt_cell(&r)));
            }
            row.push_str("  ");
            row.push_str(&shorten(&reply, 40));
            out(row);
            if let Some(e) = failed {
                let _ = stop_tx.send(true);
                let _ = relay_stop_tx.send(());
                bail!("{e}");
            }
            tick += 1;
            if end.is_some_and(|e| now >= e) {
                break;
            }
        }
        let elapsed = start.elapsed().as_secs_f64();
        let _ = stop_tx.send(true);
        let mut errors = Vec::new();
        for (t, (name, _, _)) in tasks.into_iter().zip(&names) {
            match tokio::time::timeout(Duration::from_secs(5), t).await {
                Ok(Ok(Ok(()))) => {}
                Ok(Ok(Err(e))) => errors.push(format!("{e:#}")),
                Ok(Err(e)) => errors.push(format!("{name}: {e}")),
                Err(_) => errors.push(format!("{name}: did not stop within 5 s")),
            }
        }
        // Let the last planes reach the monitor before counting.
        tokio::time::sleep(Duration::from_millis(100)).await;
        let b = bits.lock().unwrap_or_else(|e| e.into_inner()).clone();
        out(format!(
            "\nfba demo: summary after {elapsed:.1} s (stopped by {stopped_by}): what a subscriber of room {ROOM} received, and the error of the decoded stream against each avatar's source frames"
        ));
        out(format!(
            "{:<8} {:<24} {:>7} {:>7} {:>7} {:>9} {:>10}",
            "avatar", "control", "frames", "target", "kbps", "p99 cm", "max deg"
        ));
        for ((name, control, target), m) in names.iter().zip(&meters) {
            let m = lock(m);
            let mut r = Row {
                kbps: b.get(*name).copied().unwrap_or(0) as f64 / elapsed.max(1e-3) / 1000.0,
                p99_cm: m.worst_p99_cm,
                max_deg: m.max_angle_deg,
            };
            if let Some(s) = &m.segment {
                let st = s.stats();
                r.p99_cm = r.p99_cm.max(st.p99_cm);
                r.max_deg = r.max_deg.max(st.max_angle_deg);
            }
            out(format!(
                "{:<8} {:<24} {:>7} {:>7.1} {:>7.2} {:>9.2} {:>10.2}",
                name, control, m.frames, target, r.kbps, r.p99_cm, r.max_deg
            ));
        }
        out(format!(
            "(p99 cm: 99th-percentile vertex error, 3 cm shell; over runs longer than {SEGMENT_S} s, the worst {SEGMENT_S}-second segment)"
        ));
        let _ = relay_stop_tx.send(());
        mon.abort();
        match tokio::time::timeout(Duration::from_secs(5), relay).await {
            Ok(Ok(Err(e))) => errors.push(format!("relay: {e}")),
            Ok(Err(e)) => errors.push(format!("relay: {e}")),
            _ => {}
        }
        if !errors.is_empty() {
            bail!("{}", errors.join("; "));
        }
        Ok(())
    })
}
