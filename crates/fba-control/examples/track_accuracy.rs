//! Direct-control accuracy on the shared captures (BENCHMARKS.md "Direct control").
//!
//! For every Bandai Namco clip of `../shared/data/bvh/`: retarget onto the body its skeleton
//! defines, synthesise what head, hand, pelvis and foot trackers would read (mounted off the
//! joints, calibrated on a synthetic 1 s T-pose), reconstruct through IK and compare with the
//! source joint by joint in world space. Configurations: 6 and 3 trackers, exact and with 1 cm
//! noise, through the default encoder and decoder, and with slipped mounts, latency and
//! dropouts. Run: `cargo run --release -p fba-control --example track_accuracy [-- CLIP_FILTER]`.

use fba_body::skeleton::{default_joints, joint_index};
use fba_control::direct::Legs;
use fba_control::direct::accuracy::{Accuracy, frame_values, reconstruct_with};
use fba_control::direct::ik::IkOptions;
use fba_control::direct::synth::{SIX, SynthOptions, THREE};
use fba_control::direct::tracker::Role;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let dir =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh/bandai_namco");
    if !dir.is_dir() {
        println!("skipped: {} is absent", dir.display());
        return Ok(());
    }
    let filter = std::env::args().nth(1).unwrap_or_default();
    let mut clips: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .filter(|p| p.to_string_lossy().contains(&filter))
        .collect();
    clips.sort();
    let noise = |cm: f64| SynthOptions {
        noise_m: cm / 100.0,
        noise_rad: cm.to_radians(),
        ..SynthOptions::default()
    };
    // (name, readings, through the codec, what drives untracked legs)
    let configs: Vec<(&str, SynthOptions, bool, Legs)> = vec![
        (
            "6 trackers, exact",
            SynthOptions::default(),
            false,
            Legs::FromHead,
        ),
        (
            "6 trackers + elbows + knees, exact",
            SynthOptions {
                roles: [
                    &SIX[..],
                    &[
                        Role::LeftElbow,
                        Role::RightElbow,
                        Role::LeftKnee,
                        Role::RightKnee,
                    ],
                ]
                .concat(),
                ..SynthOptions::default()
            },
            false,
            Legs::FromHead,
        ),
        ("6 trackers, 1 cm noise", noise(1.0), false, Legs::FromHead),
        (
            "6 trackers, exact, encode→decode",
            SynthOptions::default(),
            true,
            Legs::FromHead,
        ),
        (
            "6 trackers, 1 cm noise, encode→decode",
            noise(1.0),
            true,
            Legs::FromHead,
        ),
        (
            "3 trackers (head+hands), exact",
            SynthOptions {
                roles: THREE.to_vec(),
                ..SynthOptions::default()
            },
            false,
            Legs::FromHead,
        ),
        (
            "3 trackers, exact, legs standing (no estimator)",
            SynthOptions {
                roles: THREE.to_vec(),
                ..SynthOptions::default()
            },
            false,
            Legs::Standing,
        ),
        (
            "3 trackers, 1 cm noise",
            SynthOptions {
                roles: THREE.to_vec(),
                ..noise(1.0)
            },
            false,
            Legs::FromHead,
        ),
        (
            "3 trackers, 1 cm noise, legs standing (no estimator)",
            SynthOptions {
                roles: THREE.to_vec(),
                ..noise(1.0)
            },
            false,
            Legs::Standing,
        ),
        (
            "6 trackers, mounts slipped 2 cm / 5° after calibration",
            SynthOptions {
                slip_m: 0.02,
                slip_rad: 5f64.to_radians(),
                ..SynthOptions::default()
            },
            false,
            Legs::FromHead,
        ),
        (
            "6 trackers, 100 ms latency (3 frames)",
            SynthOptions {
                latency_frames: 3,
                ..SynthOptions::default()
            },
            false,
            Legs::FromHead,
        ),
        (
            "6 trackers, dropouts 0.5/s of 0.2 s each",
            SynthOptions {
                dropouts_per_s: 0.5,
                dropout_s: 0.2,
                ..SynthOptions::default()
            },
            false,
            Legs::FromHead,
        ),
    ];
    // TRACK_CONFIG=SUBSTRING keeps the configurations whose name contains it (diagnostics).
    let keep = std::env::var("TRACK_CONFIG").unwrap_or_default();
    let configs: Vec<_> = configs
        .into_iter()
        .filter(|(name, ..)| name.contains(keep.as_str()))
        .collect();
    if configs.is_empty() {
        anyhow::bail!("no configuration name contains {keep:?}");
    }
    let mut totals: Vec<Accuracy> = vec![Accuracy::new(); configs.len()];
    let mut total_frames = 0;
    for clip in &clips {
        let text = std::fs::read_to_string(clip)?;
        let bvh = fba_formats::read_bvh(&text)?;
        let r = fba_formats::retarget::bvh_to_bap(&bvh, &Default::default())?;
        let joints: Vec<usize> = r
            .report
            .mapped
            .iter()
            .filter_map(|(_, h)| joint_index(h))
            .collect();
        let ik = IkOptions::with_spine_of(&joints);
        if std::env::var_os("TRACK_JOINTS").is_some() {
            // Per-joint breakdown of the first kept configuration (diagnostics).
            let rec = reconstruct_with(
                &r.skeleton,
                &r.values,
                r.fps,
                &joints,
                &configs[0].1,
                ik.clone(),
                configs[0].3,
            );
            for &j in &joints {
                let mut a = Accuracy::new();
                for (src, got) in r.values.iter().zip(&rec.values) {
                    a.add(&r.skeleton, src, got, &[j]);
                }
                let s = a.stats();
                println!(
                    "  {:22} {:6.2} cm p95 {:6.2} {:5.1}°",
                    default_joints()[j].name,
                    s.mean_cm,
                    s.p95_cm,
                    s.mean_deg
                );
            }
        }
        total_frames += r.values.len();
        let name = clip
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let mut line = format!("{name:44}");
        for (k, (_, opts, codec, legs)) in configs.iter().enumerate() {
            let rec = reconstruct_with(
                &r.skeleton,
                &r.values,
                r.fps,
                &joints,
                opts,
                ik.clone(),
                *legs,
            );
            let acc = if *codec {
                let cfg = fba_codec::EncoderConfig {
                    frame_rate: r.fps,
                    ..Default::default()
                };
                let (bytes, _) = fba_codec::encode(&rec.frames, &cfg)?;
                let dec = fba_codec::decode(&bytes)?;
                let vals = frame_values(&dec.frames);
                let mut a = Accuracy::new();
                for (src, got) in r.values.iter().zip(&vals) {
                    a.add(&r.skeleton, src, got, &joints);
                }
                a
            } else {
                rec.accuracy
            };
            line += &format!(" {:6.2}", acc.stats().mean_cm);
            totals[k].merge(&acc);
        }
        println!("{line}");
    }
    println!();
    println!(
        "{} clips, {} frames; every mapped joint compared in world space",
        clips.len(),
        total_frames
    );
    println!("| configuration | mean (cm) | p95 (cm) | mean angle (°) |");
    println!("|---|---|---|---|");
    for ((name, ..), t) in configs.iter().zip(&totals) {
        let s = t.stats();
        println!(
            "| {name} | {:.2} | {:.2} | {:.1} |",
            s.mean_cm, s.p95_cm, s.mean_deg
        );
    }
    Ok(())
}
