//! Encoder-side decisions against plain rounding, on the corpus: for each global quantiser and
//! each per-BAP error budget (`EncoderConfig::tolerance_cm`, spent by lever arm), the bits per
//! frame and the p99 / max vertex error; and bandwidth-driven encoding offline (one intra period
//! of look-ahead) against low delay (none), with the worst 2-second window's rate.
//!
//! ```sh
//! cargo run --release -p fba-cli --example encoder_sweep [-- --corpus DIR]
//! ```
//!
//! Options: `--quick` (quantisers 1–2, no rate table), `--rate` (the rate table only). Settings
//! from the environment: `SWEEP_TOL=a,b,..` the budgets in cm (an empty item: none),
//! `SWEEP_PERIOD_S=S` intra spacing in seconds (default: the encoder's; the rate table too),
//! `SWEEP_KBPS=a,b,..` the rate targets, `SWEEP_MODES=live|offline` one look-ahead only,
//! `SWEEP_LEVELS=nearest|joint` one level choice only (default both; joint:
//! `EncoderConfig::sensitivity` on the clip's measured vertices), `SWEEP_QS=a,b,..` the
//! quantisers of the first table, `SWEEP_CLIPS=N` the first N clips only, `SWEEP_ONLY=S` the
//! clips whose name contains S, `SWEEP_DEBUG=1` a line per clip, `SWEEP_FRAMES=1` each frame's
//! largest error.
//!
//! Default corpus: `../shared/data/bvh/bandai_namco` (relative to the repository root). Without
//! it the example says so and stops. Figures are printed as Markdown tables for BENCHMARKS.md.

use std::path::{Path, PathBuf};

use fba_body::metric::{ErrorAccumulator, lever_arms};
use fba_body::skeleton::{Skeleton, joint_index};
use fba_codec::{EncoderConfig, decode};
use fba_core::BapFrame;
use fba_core::frame::hold_absent;
use fba_formats::read_bvh;
use fba_formats::retarget::{RetargetOptions, bvh_to_bap};

struct Clip {
    frames: Vec<BapFrame>,
    fps: f64,
    body: Skeleton,
    joints: Vec<usize>,
    weights: Vec<f32>,
    /// Joint level choice on the clip's measured vertices (`SWEEP_LEVELS`).
    sensitivity: fba_codec::SensitivityRef,
}

fn clips(dir: &Path) -> Vec<Clip> {
    let mut files: Vec<PathBuf> = walk(dir);
    files.sort();
    if let Ok(sub) = std::env::var("SWEEP_ONLY") {
        files.retain(|p| p.to_string_lossy().contains(&sub));
    }
    files
        .iter()
        .filter_map(|p| {
            let src = read_bvh(&std::fs::read_to_string(p).ok()?).ok()?;
            let r = bvh_to_bap(&src, &RetargetOptions::default()).ok()?;
            let body = r.bdp.skeleton();
            let joints: Vec<usize> = r
                .report
                .mapped
                .iter()
                .filter_map(|(_, h)| joint_index(h))
                .collect();
            Some(Clip {
                frames: hold_absent(&r.frames),
                fps: r.fps,
                weights: lever_arms(&body),
                sensitivity: fba_codec::SensitivityRef(std::sync::Arc::new(
                    fba_body::metric::VertexSensitivity::new(body.clone(), joints.clone()),
                )),
                body,
                joints,
            })
        })
        .collect()
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")) {
                out.push(p);
            }
        }
    }
    out
}

/// Bits per frame, mean over clips of p99 (cm), max (cm), worst 2-s window kbps / target.
struct Outcome {
    bits_per_frame: f64,
    p99: f64,
    max: f64,
    kbps: f64,
    worst_window: f64,
    /// Median of the per-clip p99 (cm): less swayed by one clip's bad moment than the mean.
    median_p99: f64,
}

fn run(clips: &[Clip], cfg_for: &dyn Fn(&Clip) -> EncoderConfig) -> Outcome {
    let (mut bits, mut frames, mut secs, mut p99, mut max) = (0u64, 0u64, 0f64, 0f64, 0f64);
    let mut worst = 0f64;
    let mut p99s = Vec::with_capacity(clips.len());
    for c in clips {
        let cfg = cfg_for(c);
        let mut enc = fba_codec::Encoder::new(cfg.clone()).expect("config");
        // Bits emitted per frame: take bytes after each push (live output).
        let mut sizes = Vec::with_capacity(c.frames.len());
        let mut out = Vec::new();
        for f in &c.frames {
            enc.push_frame(f).expect("encode");
            let b = enc.take_bytes();
            sizes.push(b.len());
            out.extend(b);
        }
        let (rest, rep) = enc.finish().expect("finish");
        let debug = std::env::var_os("SWEEP_DEBUG").is_some();
        out.extend(rest);
        let back = decode(&out).expect("decode");
        let mut acc = ErrorAccumulator::new(c.joints.clone());
        for (i, (r, d)) in c.frames.iter().zip(&back.frames).enumerate() {
            acc.add(&c.body, r, d);
            if std::env::var_os("SWEEP_FRAMES").is_some() {
                let mut one = ErrorAccumulator::new(c.joints.clone());
                one.add(&c.body, r, d);
                eprintln!("frame {i} max {:.2} cm", one.stats().max_cm);
            }
        }
        let e = acc.stats();
        if debug {
            eprintln!(
                "p99 {:.3} max {:.3}: intra {} skipped {} catch_up {} overflow {} postponed {} window_skips {} holds {} quants {:?}",
                e.p99_cm,
                e.max_cm,
                rep.intra_planes,
                rep.skipped_frames,
                rep.catch_up,
                rep.overflow_intra,
                rep.postponed_intra,
                rep.window_skips,
                rep.window_holds,
                rep.rate_quants
                    .iter()
                    .enumerate()
                    .filter(|(_, n)| **n > 0)
                    .collect::<Vec<_>>()
            );
        }
        bits += 8 * out.len() as u64;
        frames += c.frames.len() as u64;
        secs += c.frames.len() as f64 / c.fps;
        p99 += e.p99_cm;
        p99s.push(e.p99_cm);
        max = max.max(e.max_cm);
        if let Some(k) = cfg.target_kbps {
            // Every 2-s window by emission time (bytes emitted while its frames were pushed).
            if sizes.len() > (2.0 * c.fps).round() as usize {
                let r = fba_codec::worst_window_kbps(&sizes, c.fps, 2.0) / k;
                if debug {
                    eprintln!("  worst 2-s window {r:.2} x target");
                }
                worst = worst.max(r);
            }
        }
    }
    Outcome {
        bits_per_frame: bits as f64 / frames as f64,
        p99: p99 / clips.len() as f64,
        max,
        kbps: bits as f64 / secs / 1000.0,
        worst_window: worst,
        median_p99: {
            p99s.sort_by(f64::total_cmp);
            let n = p99s.len();
            if n % 2 == 1 {
                p99s[n / 2]
            } else {
                (p99s[n / 2 - 1] + p99s[n / 2]) / 2.0
            }
        },
    }
}

/// The level choices to measure (`SWEEP_LEVELS=nearest|joint`, default both), each with the
/// name printed in the tables.
fn level_modes() -> Vec<(&'static str, bool)> {
    match std::env::var("SWEEP_LEVELS").as_deref() {
        Ok("nearest") => vec![("nearest", false)],
        Ok("joint") => vec![("joint", true)],
        _ => vec![("nearest", false), ("joint", true)],
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let corpus = args
        .iter()
        .position(|a| a == "--corpus")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh/bandai_namco")
        });
    let mut clips = clips(&corpus);
    if let Some(n) = std::env::var("SWEEP_CLIPS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        clips.truncate(n);
    }
    if clips.is_empty() {
        eprintln!(
            "no BVH clips under {}: nothing to measure",
            corpus.display()
        );
        return;
    }
    println!("corpus: {} ({} clips)\n", corpus.display(), clips.len());
    let only_rate = args.iter().any(|a| a == "--rate");
    let listed: Option<Vec<u8>> = std::env::var("SWEEP_QS")
        .ok()
        .map(|v| v.split(',').filter_map(|q| q.trim().parse().ok()).collect());
    let qs: &[u8] = if only_rate {
        &[]
    } else if let Some(l) = &listed {
        l
    } else if args.iter().any(|a| a == "--quick") {
        &[1, 2]
    } else {
        &[1, 2, 3, 4, 6, 8]
    };
    let levels = level_modes();
    let period = |c: &Clip| {
        std::env::var("SWEEP_PERIOD_S")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .map(|s| (s * c.fps).round() as u32)
    };
    println!("| bap_quant | tolerance cm | levels | bits/frame | kbps | p99 cm | max cm |");
    println!("|---|---|---|---|---|---|---|");
    for &q in qs {
        for tol in std::env::var("SWEEP_TOL")
            .ok()
            .map(|v| v.split(',').map(|x| x.parse().ok()).collect())
            .unwrap_or_else(|| vec![None, Some(0.05), Some(0.1), Some(0.2), Some(0.4)])
        {
            for &(name, joint) in &levels {
                if joint && tol.is_some() {
                    continue; // the joint choice is not combined with budgets
                }
                let o = run(&clips, &|c| EncoderConfig {
                    bap_quant: q,
                    frame_rate: c.fps,
                    weights: Some(c.weights.clone()),
                    tolerance_cm: tol,
                    intra_period: period(c),
                    sensitivity: joint.then(|| c.sensitivity.clone()),
                    ..Default::default()
                });
                let t = tol.map(|t| format!("{t}")).unwrap_or_else(|| "—".into());
                println!(
                    "| {q} | {t} | {name} | {:.1} | {:.2} | {:.4} | {:.4} |",
                    o.bits_per_frame, o.kbps, o.p99, o.max
                );
            }
        }
    }
    println!(
        "\n| target kbps | look-ahead | levels | kbps | worst 2-s window / target | p99 cm | median clip p99 cm |"
    );
    println!("|---|---|---|---|---|---|---|");
    for k in if args.iter().any(|a| a == "--quick") {
        vec![]
    } else {
        std::env::var("SWEEP_KBPS")
            .ok()
            .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
            .unwrap_or_else(|| vec![1.0, 2.0, 4.0, 8.0, 16.0])
    } {
        let modes: &[bool] = match std::env::var("SWEEP_MODES").as_deref() {
            Ok("live") => &[true],
            Ok("offline") => &[false],
            _ => &[false, true],
        };
        for &low_delay in modes {
            for &(name, joint) in &levels {
                let o = run(&clips, &|c| EncoderConfig {
                    frame_rate: c.fps,
                    weights: Some(c.weights.clone()),
                    target_kbps: Some(k),
                    low_delay,
                    intra_period: period(c),
                    sensitivity: joint.then(|| c.sensitivity.clone()),
                    ..Default::default()
                });
                println!(
                    "| {k} | {} | {name} | {:.2} | {:.2} | {:.4} | {:.4} |",
                    if low_delay {
                        "none (low delay)"
                    } else {
                        "one intra period"
                    },
                    o.kbps,
                    o.worst_window,
                    o.p99,
                    o.median_p99
                );
            }
        }
    }
}
