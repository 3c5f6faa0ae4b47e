//! `fba animate walk|pick|breathe|bend`: runs one motor skill of `fba-control` for some seconds
//! and writes the body's BAPs as `.fba` (coded), `.bvh` or `.bap`, with a line of what the
//! motion measured (speed, step length, cadence, foot slide; how close the hand came).

use crate::motion::write_motion;
use anyhow::{Context, Result, bail};
use fba_body::skeleton::Skeleton;
use fba_codec::{EncoderConfig, encode as encode_frames};
use fba_control::skills::bend::{Bend, Envelope};
use fba_control::skills::breathe::{Breathe, BreatheParams};
use fba_control::skills::gait::{GaitOptions, analyse};
use fba_control::skills::pick::{Hand, Pick, PickParams};
use fba_control::skills::walk::{Style, Walk, WalkParams};
use fba_control::skills::{Skill, render};
use fba_core::BapFrame;
use glam::DVec3;
use std::path::Path;

/// Most frames one `fba animate` writes (an hour at 25 fps).
const MAX_FRAMES: u32 = 90_000;

/// The options of `fba animate` (its command-line arguments but the output).
#[derive(clap::Args, Clone, Debug)]
pub struct AnimateArgs {
    /// The skill.
    #[arg(value_parser = ["walk", "pick", "breathe", "bend"])]
    pub skill: String,
    /// Walking speed, m/s (0 to 2).
    #[arg(long, default_value_t = 1.25)]
    pub speed: f64,
    /// Turn rate while walking, rad/s (positive turns left).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub turn: f64,
    /// Walk: start standing, accelerate, and stop in the last seconds.
    #[arg(long)]
    pub start_stop: bool,
    /// Walk: tired style, 0 to 1.
    #[arg(long, default_value_t = 0.0)]
    pub tired: f64,
    /// Walk: old style, 0 to 1.
    #[arg(long, default_value_t = 0.0)]
    pub old: f64,
    /// Pick: the point to reach, x,y,z in metres (X the body's left, Y up, Z forward).
    #[arg(long, allow_hyphen_values = true)]
    pub target: Option<String>,
    /// Pick: the hand.
    #[arg(long, default_value = "right", value_parser = ["left", "right"])]
    pub hand: String,
    /// Breathe: breaths per minute.
    #[arg(long, default_value_t = 14.0)]
    pub rate: f64,
    /// Breathe: depth, 0 to 1.
    #[arg(long, default_value_t = 0.5)]
    pub depth: f64,
    /// Bend: forward bend, degrees.
    #[arg(long, default_value_t = 40.0, allow_hyphen_values = true)]
    pub forward: f64,
    /// Bend: sideways bend to the left, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub sideways: f64,
    /// Seconds of motion.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Frames per second.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// Seed of the motion's small variations.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

fn parse_point(s: &str) -> Result<DVec3> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--target {s:?}: expected x,y,z in metres"))?;
    match v.as_slice() {
        [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
        _ => bail!("--target {s:?}: expected three numbers x,y,z"),
    }
}

/// Writes frames by the output's extension: `.fba` coded (default quantiser), else as
/// `crate::motion::write_motion` does.
pub fn write_frames(path: &Path, frames: Vec<BapFrame>, fps: f64) -> Result<()> {
    let is_fba = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("fba"));
    if is_fba {
        let cfg = EncoderConfig {
            frame_rate: fps,
            ..Default::default()
        };
        let (bytes, _) = encode_frames(&frames, &cfg)?;
        std::fs::write(path, bytes).with_context(|| format!("{}: cannot write", path.display()))
    } else {
        write_motion(path, frames, fps, None, false)
    }
}

/// `fba animate`.
pub fn animate(a: &AnimateArgs, output: &Path) -> Result<()> {
    if !(a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--seconds must be in (0, 3600], got {}", a.seconds);
    }
    if !(1.0..=240.0).contains(&a.fps) {
        bail!("--fps must be in [1, 240], got {}", a.fps);
    }
    let n = (a.seconds * a.fps).round().max(2.0) as u32;
    if n > MAX_FRAMES {
        bail!("--seconds × --fps asks for {n} frames; at most {MAX_FRAMES}");
    }
    let skel = Skeleton::hanim();
    let (frames, note) = match a.skill.as_str() {
        "walk" => {
            let params = WalkParams {
                speed: a.speed,
                turn: a.turn,
                start_walking: !a.start_stop,
                style: Style {
                    tired: a.tired,
                    old: a.old,
                },
                seed: a.seed,
                ..Default::default()
            };
            let mut w = Walk::new(params)?;
            let frames = if a.start_stop {
                // Accelerate, walk, and stop within the last two seconds.
                let stop_at = n.saturating_sub((2.5 * a.fps) as u32);
                let dt = 1.0 / a.fps;
                let mut ps = Vec::with_capacity(n as usize);
                for i in 0..n {
                    if i == stop_at {
                        w.set_speed(0.0)?;
                    }
                    ps.push(w.step(if i == 0 { 0.0 } else { dt }));
                }
                fba_control::skills::frames_of(&ps)
            } else {
                render(&mut w, n, a.fps)
            };
            let opts = GaitOptions {
                ground: Some(0.0),
                ..Default::default()
            };
            let note = match analyse(&skel, &frames, a.fps, &opts) {
                Some(g) => format!(
                    "speed {:.3} m/s, step {:.3} m, cadence {:.1} steps/min, foot slide {:.2} cm per step (max {:.2}), penetration {:.2} mm",
                    g.speed,
                    g.step_length,
                    g.cadence,
                    100.0 * g.mean_slide(),
                    100.0 * g.max_slide(),
                    1000.0 * g.penetration
                ),
                None => "too few steps to measure the gait".into(),
            };
            (frames, note)
        }
        "pick" => {
            let target = parse_point(a.target.as_deref().unwrap_or("0.25,0.3,0.45"))?;
            let hand = match a.hand.as_str() {
                "left" => Hand::Left,
                "right" => Hand::Right,
                h => bail!("--hand {h:?}: expected left or right"),
            };
            let mut p = Pick::new(PickParams {
                target,
                hand,
                envelope: Envelope::thirds(a.seconds),
            })?;
            let at = p.posture_at(1.0, 1.0);
            let err = p.grasp_point(&at).distance(target);
            let frames = render(&mut p, n, a.fps);
            let note = format!(
                "target {target}: {} within {:.1} mm",
                if p.reachable() {
                    "reached"
                } else {
                    "out of reach, stretched"
                },
                1000.0 * err
            );
            (frames, note)
        }
        "breathe" => {
            let mut b = Breathe::new(BreatheParams {
                rate: a.rate,
                depth: a.depth,
                seed: a.seed,
            })?;
            (
                render(&mut b, n, a.fps),
                format!("{} breaths/min, depth {}", a.rate, a.depth),
            )
        }
        "bend" => {
            let mut b = Bend::new(
                a.forward.to_radians(),
                a.sideways.to_radians(),
                Envelope::thirds(a.seconds),
            )?;
            (
                render(&mut b, n, a.fps),
                format!("forward {}°, sideways {}°", a.forward, a.sideways),
            )
        }
        other => bail!("unknown skill {other:?} (expected walk, pick, breathe or bend)"),
    };
    let count = frames.len();
    write_frames(output, frames, a.fps)?;
    println!(
        "fba animate {}: {count} frames at {} fps -> {}; {note}",
        a.skill,
        a.fps,
        output.display()
    );
    Ok(())
}
