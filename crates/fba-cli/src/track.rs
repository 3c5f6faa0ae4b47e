//! `fba track`: tracker readings (a JSON-lines file, live VMC over UDP, or synthesised from a
//! BVH clip) through full-body IK into BAP frames, written as `.fba`, `.bvh` or `.bap`.

use crate::motion::{self, BvhInput};
use anyhow::{Context, Result, bail};
use fba_body::bdp::Bdp;
use fba_body::skeleton::Skeleton;
use fba_control::direct::DirectControl;
use fba_control::direct::accuracy::{frame_values, reconstruct};
use fba_control::direct::calibrate::{Calibration, CalibrationPose};
use fba_control::direct::ik::IkOptions;
use fba_control::direct::synth::{SynthOptions, synthesize};
use fba_control::direct::tracker::{JsonLinesReader, Role, TrackerFrame, write_jsonl};
use fba_control::direct::vmc::{ReceiveBound, VmcReceiver, receive};
use fba_core::BapFrame;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Options of `fba track`.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["input", "udp", "synthesize_from"])))]
pub struct TrackArgs {
    /// Tracker readings as JSON lines (docs/TRACKERS.md).
    #[arg(long, value_name = "FILE.jsonl")]
    pub input: Option<PathBuf>,
    /// Receive VMC-protocol OSC (/VMC/Ext/Tra/Pos) on this UDP address, e.g. 127.0.0.1:39539;
    /// needs --frames or --seconds.
    #[arg(long, value_name = "ADDR")]
    pub udp: Option<String>,
    /// Synthesise the readings that trackers on this BVH clip's performer would give; the
    /// output keeps the clip's frame count and rate, on the body retargeted from it.
    #[arg(long, value_name = "IN.bvh")]
    pub synthesize_from: Option<PathBuf>,
    /// Trackers to use: head, hands, pelvis, feet, elbows, knees, chest, or single roles
    /// (l_hand, r_foot, …), comma-separated.
    #[arg(long, default_value = "head,hands,pelvis,feet")]
    pub sensors: String,
    /// What drives the legs when no pelvis or foot tracker is given: `standing` (the pelvis
    /// below the head, the feet below the hips) or `from-head` (an estimator that walks them
    /// after the head's travel and bob; BENCHMARKS.md, Direct control).
    #[arg(long, value_enum, default_value_t = LegsArg::Standing)]
    pub legs: LegsArg,
    /// With --synthesize-from: noise on the readings, cm (standard deviation per axis; the
    /// orientation gets as many degrees).
    #[arg(long, value_name = "CM", default_value_t = 0.0)]
    pub noise: f64,
    /// Seed of the synthetic noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output: .fba (default encoder), .bvh or .bap.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The avatar's body (.bdp.json) [default: the clip's with --synthesize-from, else the
    /// generic default body].
    #[arg(long)]
    pub bdp: Option<PathBuf>,
    /// The first SECONDS of --input or --udp readings are the user holding a T-pose: calibrate
    /// the sensor mounts and the user's scale from them (they are not output).
    #[arg(long, value_name = "SECONDS")]
    pub calibrate: Option<f64>,
    /// With --udp: stop after N frames.
    #[arg(long, value_name = "N")]
    pub frames: Option<usize>,
    /// With --udp: stop after S seconds.
    #[arg(long, value_name = "S")]
    pub seconds: Option<f64>,
    /// Frame rate of the output for --input and --udp [default: from the readings' times].
    #[arg(long)]
    pub fps: Option<f64>,
    /// With --synthesize-from: print the joint position and angle errors against the clip.
    #[arg(long)]
    pub report: bool,
    /// Also write the readings used as JSON lines (e.g. the synthesised ones).
    #[arg(long, value_name = "FILE.jsonl")]
    pub write_readings: Option<PathBuf>,
}

/// `--legs`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegsArg {
    /// The pelvis below the head, the feet below the hips.
    Standing,
    /// Walked after the head's travel and bob.
    FromHead,
}

/// Parses `--sensors`.
pub fn parse_sensors(s: &str) -> Result<Vec<Role>> {
    let mut out = Vec::new();
    for w in s.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        let add: Vec<Role> = match w {
            "hands" => vec![Role::LeftHand, Role::RightHand],
            "feet" => vec![Role::LeftFoot, Role::RightFoot],
            "elbows" => vec![Role::LeftElbow, Role::RightElbow],
            "knees" => vec![Role::LeftKnee, Role::RightKnee],
            other => vec![Role::from_name(other).with_context(|| {
                format!("--sensors: unknown sensor {other:?} (head, hands, pelvis, feet, elbows, knees, chest, l_hand, …)")
            })?],
        };
        for r in add {
            if !out.contains(&r) {
                out.push(r);
            }
        }
    }
    if out.is_empty() {
        bail!("--sensors: no sensor given");
    }
    Ok(out)
}

fn median_fps(frames: &[TrackerFrame]) -> f64 {
    let mut dt: Vec<f64> = frames
        .windows(2)
        .map(|w| w[1].time - w[0].time)
        .filter(|d| *d > 0.0)
        .collect();
    if dt.is_empty() {
        return 30.0;
    }
    let k = dt.len() / 2;
    dt.select_nth_unstable_by(k, f64::total_cmp);
    let f = 1.0 / dt[k];
    if f.is_finite() && f > 0.0 {
        f.min(1000.0)
    } else {
        30.0
    }
}

fn write(out: &Path, frames: Vec<BapFrame>, fps: f64, bdp: Option<&Bdp>) -> Result<()> {
    let is_fba = out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("fba"));
    if is_fba {
        let cfg = fba_codec::EncoderConfig {
            frame_rate: fps,
            ..Default::default()
        };
        let (bytes, _) = fba_codec::encode(&frames, &cfg).context("encoding")?;
        std::fs::write(out, bytes).with_context(|| format!("{}: cannot write", out.display()))?;
        if let Some(b) = bdp {
            motion::write_bdp(&motion::bdp_path(out), b)?;
        }
        Ok(())
    } else {
        motion::write_motion(out, frames, fps, bdp, false)
    }
}

/// Runs `fba track`.
pub fn run(a: &TrackArgs) -> Result<()> {
    let roles = parse_sensors(&a.sensors)?;
    if !(a.noise.is_finite() && a.noise >= 0.0) {
        bail!("--noise must be a non-negative number of cm");
    }
    if let Some(clip) = &a.synthesize_from {
        return synthesized(a, clip, &roles);
    }
    let bdp = match &a.bdp {
        Some(p) => Some(motion::read_bdp(p)?),
        None => None,
    };
    let skel = bdp
        .as_ref()
        .map(Bdp::skeleton)
        .unwrap_or_else(Skeleton::hanim);
    let mut readings: Vec<TrackerFrame> = Vec::new();
    let name;
    if let Some(path) = &a.input {
        name = path.display().to_string();
        let f = std::fs::File::open(path).with_context(|| format!("{name}: cannot open"))?;
        let mut bad = 0;
        for item in JsonLinesReader::new(BufReader::new(f)) {
            match item {
                Ok(fr) => readings.push(fr),
                Err(e) => {
                    bad += 1;
                    if bad <= 10 {
                        eprintln!("fba: warning: {name}: {e} (skipped)");
                    }
                }
            }
        }
        if bad > 10 {
            eprintln!("fba: warning: {name}: {bad} lines skipped in all");
        }
    } else if let Some(addr) = &a.udp {
        name = format!("udp {addr}");
        if a.frames.is_none() && a.seconds.is_none() {
            bail!("--udp needs --frames N or --seconds S to know when to stop");
        }
        let socket =
            std::net::UdpSocket::bind(addr).with_context(|| format!("cannot bind {addr}"))?;
        eprintln!("fba: listening for VMC on {}", socket.local_addr()?);
        let mut rx = VmcReceiver::new();
        let rep = receive(
            &socket,
            &mut rx,
            ReceiveBound {
                frames: a.frames,
                seconds: a.seconds,
            },
            |f| readings.push(f),
        )
        .with_context(|| format!("receiving on {addr}"))?;
        if rep.rejected > 0 {
            eprintln!(
                "fba: warning: {} of {} packets rejected, e.g. {}",
                rep.rejected,
                rep.packets,
                rep.reasons.first().map(String::as_str).unwrap_or("")
            );
        }
    } else {
        bail!("give --input, --udp or --synthesize-from");
    }
    if readings.is_empty() {
        bail!("{name}: no tracker readings");
    }
    let mut cal = Calibration::identity();
    if let Some(s) = a.calibrate {
        let t0 = readings[0].time;
        let n = readings.iter().take_while(|f| f.time - t0 < s).count();
        cal = Calibration::from_pose(&skel, CalibrationPose::TPose, &readings[..n], None)
            .with_context(|| format!("{name}: calibration"))?;
        readings.drain(..n);
        eprintln!("fba: calibrated from {n} readings: scale {:.3}", cal.scale);
        if readings.is_empty() {
            bail!("{name}: nothing after the {s} s of calibration");
        }
    }
    let fps = a.fps.unwrap_or_else(|| median_fps(&readings));
    if let Some(p) = &a.write_readings {
        std::fs::write(p, write_jsonl(&readings))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    let legs = match a.legs {
        LegsArg::Standing => fba_control::direct::Legs::Standing,
        LegsArg::FromHead => fba_control::direct::Legs::FromHead,
    };
    let mut ctl = DirectControl::new(skel, cal, IkOptions::default())
        .with_roles(&roles)
        .with_legs(legs);
    let frames: Vec<BapFrame> = readings.iter().map(|f| ctl.step(f)).collect();
    eprintln!(
        "{name} -> {}: {} frames at {fps:.3} fps",
        a.output.display(),
        frames.len()
    );
    write(&a.output, frames, fps, bdp.as_ref())
}

fn synthesized(a: &TrackArgs, clip: &Path, roles: &[Role]) -> Result<()> {
    let m = motion::read_motion(clip, &BvhInput::default())?;
    let Some(bdp) = m.bdp.clone() else {
        bail!("{}: --synthesize-from needs a .bvh clip", clip.display());
    };
    let avatar = match &a.bdp {
        Some(p) => Some(motion::read_bdp(p)?),
        None => None,
    };
    let skel = bdp.skeleton();
    let joints = m.mapped_joints.clone().unwrap_or_default();
    // Unquantised source values: the retargeted frames (integers) are within half a unit.
    let source = frame_values(&m.frames);
    let ik = IkOptions::with_spine_of(&joints);
    let opts = SynthOptions {
        roles: roles.to_vec(),
        noise_m: a.noise / 100.0,
        noise_rad: a.noise.to_radians(),
        seed: a.seed,
        ..SynthOptions::default()
    };
    if let Some(p) = &a.write_readings {
        let s = synthesize(&skel, &source, m.fps, &opts);
        let all: Vec<TrackerFrame> = s.calibration.into_iter().chain(s.frames).collect();
        std::fs::write(p, write_jsonl(&all))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    let rec = reconstruct(&skel, &source, m.fps, &joints, &opts, ik);
    if a.report {
        let s = rec.accuracy.stats();
        println!(
            "{}: {} trackers, {} cm noise: joint position error mean {:.2} cm, p95 {:.2} cm; mean joint angle error {:.1}° ({} frames, {} joints)",
            clip.display(),
            roles.len(),
            a.noise,
            s.mean_cm,
            s.p95_cm,
            s.mean_deg,
            source.len(),
            joints.len()
        );
    }
    eprintln!(
        "{} -> {}: {} frames at {} fps",
        clip.display(),
        a.output.display(),
        rec.frames.len(),
        m.fps
    );
    let body = avatar.as_ref().unwrap_or(&bdp);
    write(&a.output, rec.frames, m.fps, Some(body))
}
