//! `fba chat`: talk with the autonomous actor. Lines come from standard input (typed, or piped
//! for a scripted conversation), replies go to standard output, and the actor's body — its
//! gestures timed to each reply and its idle behaviour between turns — is written as BAPs to
//! `-o OUT.(fba|bvh|bap)`.
//!
//! Offline (no `--server`) the conversation is turn by turn and deterministic: each reply is
//! performed to its end plus [`IDLE_AFTER_REPLY`] before the next line is read, so the same
//! seed and lines give the same motion. Live (`--server`) the actor joins a relay room and runs
//! in real time: every frame period it steps (idle behaviour between turns), the frame is coded
//! by the low-delay encoder and its plane sent at once ([`net::LivePublisher`]); lines arrive
//! from a reader thread whenever they are typed and are answered at once, the gestures starting
//! with the next frame.

use crate::animate::write_frames;
use crate::net;
use anyhow::{Context, Result};
use fba_control::actor::{Actor, Reply, Script};
use fba_control::skills::{Posture, Skill, frames_of};
use fba_core::BapFrame;
use fba_core::demo::DemoBody;
use fba_relay::client::Sender;
use std::io::{BufRead, Write};
use std::path::Path;
use std::time::{Duration, Instant};

/// Seconds of idle behaviour after each reply (the user's turn).
const IDLE_AFTER_REPLY: f64 = 1.5;
/// Longest conversation kept in the output, in frames (one hour at 25 fps).
const MAX_FRAMES: usize = 90_000;
/// Lines read ahead of the live actor (bounds what a fast pipe queues in memory).
const LINES_AHEAD: usize = 64;
/// Seconds a live frame may fall behind its time before the clock is moved on (a stalled
/// process resumes at the frame rate instead of sending the frames it missed in a burst).
const MAX_LAG_S: f64 = 1.0;

fn perform(actor: &mut Actor, reply: &Reply, fps: f64, out: &mut Vec<Posture>) {
    let n = ((reply.duration + IDLE_AFTER_REPLY) * fps).ceil() as usize;
    for _ in 0..n {
        if out.len() >= MAX_FRAMES {
            return;
        }
        let dt = if out.is_empty() { 0.0 } else { 1.0 / fps };
        out.push(actor.step(dt));
    }
}

fn say(line: &str) -> Result<()> {
    let mut o = std::io::stdout().lock();
    writeln!(o, "{line}")
        .and_then(|_| o.flush())
        .context("cannot write to standard output")
}

/// Prints a reply: its text on standard output, its gestures on standard error.
fn answer(r: &Reply) -> Result<()> {
    say(&format!("actor: {}", r.text))?;
    eprintln!(
        "  [{}]",
        r.gestures
            .iter()
            .map(|g| format!("{} at {:.1} s", g.gesture.name(), g.onset))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// Where `fba chat` publishes the body, when it does (`--server`).
pub struct Publish {
    /// Relay URL.
    pub server: String,
    /// Room.
    pub room: String,
    /// Participant name.
    pub name: String,
    /// Access token (`fba token`).
    pub token: String,
    /// Bandwidth-driven encoding at this rate.
    pub kbps: Option<f64>,
}

/// `fba chat`. With `publish`, the actor runs live in the relay room (see the module's doc);
/// `output` then receives the frames it published.
pub fn chat(
    seed: u64,
    script: Option<&Path>,
    output: Option<&Path>,
    fps: f64,
    publish: Option<Publish>,
) -> Result<()> {
    if !(1.0..=240.0).contains(&fps) {
        anyhow::bail!("--fps must be in [1, 240], got {fps}");
    }
    let actor = match script {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("{}: cannot read", p.display()))?;
            Actor::new(
                Script::parse(&text).with_context(|| p.display().to_string())?,
                seed,
            )
        }
        None => Actor::with_default_script(seed).context("the built-in script")?,
    };
    let frames = match publish {
        None => offline(actor, fps, output.is_some()),
        Some(p) => live(actor, &p, fps, output.is_some()),
    };
    // What was performed is written even when the relay failed midway.
    let (frames, result) = match frames {
        Ok(f) => (f, Ok(())),
        Err((f, e)) => (f, Err(e)),
    };
    if let Some(out) = output {
        if !frames.is_empty() || result.is_ok() {
            let n = frames.len();
            write_frames(out, frames, fps)?;
            eprintln!("fba chat: {n} frames at {fps} fps -> {}", out.display());
        }
    }
    result
}

/// What a conversation performed; on failure, with the error.
type Performed = std::result::Result<Vec<BapFrame>, (Vec<BapFrame>, anyhow::Error)>;

/// The conversation turn by turn, each reply performed to its end before the next line; the
/// frames performed are made when `keep`.
fn offline(mut actor: Actor, fps: f64, keep: bool) -> Performed {
    let mut postures = Vec::new();
    let r: Result<()> = (|| {
        let hello = actor.greet();
        answer(&hello)?;
        perform(&mut actor, &hello, fps, &mut postures);
        let stdin = std::io::stdin();
        for line in stdin.lock().lines() {
            let line = line.context("reading standard input")?;
            if line.trim().is_empty() {
                continue;
            }
            let r = actor.hear(&line);
            answer(&r)?;
            perform(&mut actor, &r, fps, &mut postures);
            if r.finished {
                break;
            }
        }
        Ok(())
    })();
    let frames = if keep {
        frames_of(&postures)
    } else {
        Vec::new()
    };
    match r {
        Ok(()) => Ok(frames),
        Err(e) => Err((frames, e)),
    }
}

/// The conversation live in a relay room; the frames published are kept when `keep`.
fn live(mut actor: Actor, p: &Publish, fps: f64, keep: bool) -> Performed {
    let mut kept = Vec::new();
    let r: Result<()> = (|| {
        let rt = net::runtime()?;
        rt.block_on(async {
            // The actor moves the generic default body, which every participant assumes when
            // no body definition comes: there is none to send.
            let (mut tx, mut rx, _) =
                net::join("fba chat", &p.server, &p.room, &p.name, &p.token, None).await?;
            // The others' planes come back to every participant: read and drop them.
            let drain = tokio::spawn(async move { while let Ok(Some(_)) = rx.recv_raw().await {} });
            let r = converse_live(&mut actor, &mut tx, fps, p, keep.then_some(&mut kept)).await;
            let left = tx.leave().await;
            drain.abort();
            r?;
            left?;
            eprintln!("fba chat: left room {}", p.room);
            Ok(())
        })
    })();
    match r {
        Ok(()) => Ok(kept),
        Err(e) => Err((kept, e)),
    }
}

/// Standard input, a line at a time, from a thread of its own (a blocked read holds up neither
/// the frames nor the end of the process).
fn read_lines() -> Result<tokio::sync::mpsc::Receiver<std::io::Result<String>>> {
    let (tx, rx) = tokio::sync::mpsc::channel(LINES_AHEAD);
    std::thread::Builder::new()
        .name("fba-chat-stdin".into())
        .spawn(move || {
            for line in std::io::stdin().lock().lines() {
                if tx.blocking_send(line).is_err() {
                    break;
                }
            }
        })
        .context("cannot start the reader of standard input")?;
    Ok(rx)
}

/// Runs the actor at `fps` in real time, publishing every frame through `tx`, answering lines as
/// they come; ends after the last reply and [`IDLE_AFTER_REPLY`] once standard input ends or
/// the actor closes the conversation, or at once on SIGINT/SIGTERM.
async fn converse_live(
    actor: &mut Actor,
    tx: &mut Sender,
    fps: f64,
    p: &Publish,
    mut kept: Option<&mut Vec<BapFrame>>,
) -> Result<()> {
    // Gestures may move any joint of the arms and head, breathing the spine, weight shifts the
    // root: code every standard BAP, so that the coded mask never changes mid-stream.
    let mask = DemoBody::Full.mask();
    let mut live = net::LivePublisher::new(fps, p.kbps)?;
    let mut lines = read_lines()?;
    let interrupted = net::interrupted();
    tokio::pin!(interrupted);
    answer(&actor.greet())?;
    let period = Duration::from_secs_f64(1.0 / fps);
    let mut t0 = Instant::now();
    let mut n: u32 = 0;
    // Lines are still heard (standard input open, the conversation not closed).
    let mut hearing = true;
    // The actor's time (s) at which the performance ends, once nothing more is heard.
    let mut end_at: Option<f64> = None;
    loop {
        let at = t0 + period * n;
        tokio::select! {
            biased;
            _ = &mut interrupted => {
                eprintln!("fba chat: interrupted");
                break;
            }
            line = lines.recv(), if hearing => {
                match line {
                    Some(Ok(l)) if l.trim().is_empty() => {}
                    Some(Ok(l)) => {
                        let r = actor.hear(&l);
                        answer(&r)?;
                        hearing = !r.finished;
                    }
                    Some(Err(e)) => return Err(e).context("reading standard input"),
                    None => hearing = false,
                }
                continue;
            }
            _ = tokio::time::sleep_until(at.into()) => {}
        }
        let dt = if n == 0 { 0.0 } else { 1.0 / fps };
        let f = actor.step(dt).to_frame(n, &mask);
        live.send_frame(tx, &f)
            .await
            .with_context(|| format!("publishing frame {n} to {}", p.server))?;
        if let Some(k) = kept.as_deref_mut() {
            if k.len() < MAX_FRAMES {
                k.push(f);
            } else if k.len() == MAX_FRAMES && n as usize == MAX_FRAMES {
                eprintln!("fba chat: the output keeps the first {MAX_FRAMES} frames only");
            }
        }
        // The actor's clock: the first frame is at 0 s.
        let t = n as f64 / fps;
        n = n.wrapping_add(1);
        if !hearing && end_at.is_none() && !actor.speaking() {
            end_at = Some(t + IDLE_AFTER_REPLY);
        }
        if end_at.is_some_and(|e| t >= e) {
            break;
        }
        let lag = Instant::now().saturating_duration_since(at);
        if lag > Duration::from_secs_f64(MAX_LAG_S) {
            t0 += lag;
        }
    }
    let planes = live
        .finish(tx)
        .await
        .with_context(|| format!("publishing to {}", p.server))?;
    eprintln!("fba chat: published {n} frames in {planes} planes");
    Ok(())
}
