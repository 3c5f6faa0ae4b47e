//! `fba chat`: talk with the autonomous actor. Lines come from standard input (typed, or piped
//! for a scripted conversation), replies go to standard output, and the actor's body — its
//! gestures timed to each reply and its idle behaviour between turns — is written as BAPs to
//! `-o OUT.(fba|bvh|bap)`.

use crate::animate::write_frames;
use anyhow::{Context, Result};
use fba_control::actor::{Actor, Reply, Script};
use fba_control::skills::{Posture, Skill, frames_of};
use std::io::{BufRead, Write};
use std::path::Path;

/// Seconds of idle behaviour after each reply (the user's turn).
const IDLE_AFTER_REPLY: f64 = 1.5;
/// Longest conversation kept in the output, in frames (one hour at 25 fps).
const MAX_FRAMES: usize = 90_000;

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

/// `fba chat`. With `publish`, the conversation's motion is published to the relay room once
/// the conversation ends (through `fba client`'s publisher; not yet live, turn by turn).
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
    let mut actor = match script {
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
    let describe = |r: &Reply| {
        r.gestures
            .iter()
            .map(|g| format!("{} at {:.1} s", g.gesture.name(), g.onset))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut postures = Vec::new();
    let hello = actor.greet();
    say(&format!("actor: {}", hello.text))?;
    eprintln!("  [{}]", describe(&hello));
    perform(&mut actor, &hello, fps, &mut postures);
    let stdin = std::io::stdin();
    for line in stdin.lock().lines() {
        let line = line.context("reading standard input")?;
        if line.trim().is_empty() {
            continue;
        }
        let r = actor.hear(&line);
        say(&format!("actor: {}", r.text))?;
        eprintln!("  [{}]", describe(&r));
        perform(&mut actor, &r, fps, &mut postures);
        if r.finished {
            break;
        }
    }
    let temp = std::env::temp_dir().join(format!("fba-chat-{}.fba", std::process::id()));
    let out = match (output, &publish) {
        (Some(o), _) => Some(o.to_path_buf()),
        (None, Some(_)) => Some(temp.clone()),
        (None, None) => None,
    };
    if let Some(out) = &out {
        let frames = frames_of(&postures);
        let n = frames.len();
        write_frames(out, frames, fps)?;
        if output.is_some() {
            eprintln!("fba chat: {n} frames at {fps} fps -> {}", out.display());
        }
    }
    if let (Some(p), Some(out)) = (publish, out) {
        let r = crate::net::client_cmd(crate::net::ClientArgs {
            server: p.server,
            room: p.room,
            name: p.name,
            token: p.token,
            publish: Some(out),
            looped: false,
            kbps: p.kbps,
            record: None,
            from: None,
        });
        if output.is_none() {
            let _ = std::fs::remove_file(&temp);
        }
        r?;
    }
    Ok(())
}
