//! The figures of BENCHMARKS.md "Motor skills": generated walks against the gait relation and
//! the shared Bandai Namco walks measured the same way, transitions, picking, and breathing
//! through the bandwidth-driven encoder at 4 kbps.
//!
//! `cargo run --release -p fba-control --example skills_measure [-- DATA_DIR]`
//! (DATA_DIR defaults to ../shared/data/bvh beside the checkout).

use fba_body::pose::forward_kinematics;
use fba_body::skeleton::Skeleton;
use fba_body::skeleton::joint_index;
use fba_control::skills::bend::Envelope;
use fba_control::skills::blend::{
    Blender, DEFAULT_MAX_RATE, RateLimiter, max_angular_velocity, max_bap_rate,
};
use fba_control::skills::breathe::{Breathe, BreatheParams};
use fba_control::skills::gait::{GaitOptions, analyse};
use fba_control::skills::pick::{Hand, Pick, PickParams};
use fba_control::skills::walk::Style;
use fba_control::skills::walk::{Walk, WalkParams, cadence, step_length};
use fba_control::skills::{Posture, frames_of};
use fba_control::skills::{Skill, render};
use fba_core::BapFrame;
use fba_core::frame::hold_absent;
use glam::DVec3;
use std::path::PathBuf;

fn slides_at(
    skel: &Skeleton,
    frames: &[BapFrame],
    fps: f64,
    ground: Option<f64>,
    h: f64,
) -> String {
    let o = GaitOptions {
        contact_height: h,
        ground,
        ..Default::default()
    };
    match analyse(skel, frames, fps, &o) {
        Some(g) => format!(
            "{:.2} / {:.2}",
            100.0 * g.mean_slide(),
            100.0 * g.max_slide()
        ),
        None => "-".into(),
    }
}

fn spine_deg(frames: &[BapFrame]) -> f64 {
    let skel = Skeleton::hanim();
    let vt1 = joint_index("vt1").unwrap_or(0);
    let rest = forward_kinematics(&skel, &frames[0]);
    let r0 = rest.rotation[0].transpose() * rest.rotation[vt1];
    frames
        .iter()
        .map(|f| {
            let p = forward_kinematics(&skel, f);
            let r = r0.transpose() * p.rotation[0].transpose() * p.rotation[vt1];
            ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) / 2.0)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
        })
        .fold(0.0, f64::max)
}

fn chest_mm(frames: &[BapFrame]) -> f64 {
    let skel = Skeleton::hanim();
    let sh = joint_index("l_shoulder").unwrap_or(0);
    let ys: Vec<f64> = frames
        .iter()
        .map(|f| forward_kinematics(&skel, f).position[sh].y)
        .collect();
    1000.0
        * (ys.iter().copied().fold(f64::MIN, f64::max)
            - ys.iter().copied().fold(f64::MAX, f64::min))
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh")
        });
    println!("## Generated walks (default body, 25 fps, 20 s, seed 1)\n");
    println!(
        "| asked m/s | measured m/s | err % | step m | relation m | err % | cadence /min | relation /min | err % | slide mean/max cm | penetration mm |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let skel = Skeleton::hanim();
    for v in [0.5, 0.8, 1.0, 1.25, 1.5, 1.8, 2.0] {
        let mut w = Walk::new(WalkParams {
            speed: v,
            seed: 1,
            ..Default::default()
        })
        .expect("valid");
        let ht = w.thigh_height();
        let frames = render(&mut w as &mut dyn Skill, 500, 25.0);
        let opts = GaitOptions {
            ground: Some(0.0),
            ..Default::default()
        };
        match analyse(&skel, &frames, 25.0, &opts) {
            Some(g) => {
                let (l, c) = (step_length(v, ht), 60.0 * cadence(v, ht));
                println!(
                    "| {v:.2} | {:.4} | {:+.2} | {:.3} | {l:.3} | {:+.1} | {:.1} | {c:.1} | {:+.1} | {:.3} / {:.3} | {:.3} |",
                    g.speed,
                    100.0 * (g.speed / v - 1.0),
                    g.step_length,
                    100.0 * (g.step_length / l - 1.0),
                    g.cadence,
                    100.0 * (g.cadence / c - 1.0),
                    100.0 * g.mean_slide(),
                    100.0 * g.max_slide(),
                    1000.0 * g.penetration
                );
            }
            None => println!("| {v:.2} | (too few steps) |"),
        }
    }
    println!("\n## Stance-foot slide by contact threshold, mean / max cm per stance\n");
    println!("| motion | toe < 2 cm | toe < 1 cm |");
    println!("|---|---|---|");
    for v in [0.8, 1.25, 1.8] {
        let mut w = Walk::new(WalkParams {
            speed: v,
            seed: 1,
            ..Default::default()
        })
        .expect("valid");
        let frames = render(&mut w as &mut dyn Skill, 500, 25.0);
        println!(
            "| fba walk {v} m/s | {} | {} |",
            slides_at(&skel, &frames, 25.0, Some(0.0), 0.02),
            slides_at(&skel, &frames, 25.0, Some(0.0), 0.01)
        );
    }
    println!("\n## Shared mocap walks (retargeted onto H-Anim, on the BVH's own body)\n");
    println!(
        "| clip | speed m/s | Ht m | step m | relation m | err % | cadence /min | relation /min | err % | slide mean/max cm | steps |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut names: Vec<_> = std::fs::read_dir(dir.join("bandai_namco"))
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    names.sort();
    for p in names {
        let n = p
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        if !n.contains("_walk_") {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&p) else {
            continue;
        };
        let Ok(bvh) = fba_formats::read_bvh(&text) else {
            continue;
        };
        let Ok(r) = fba_formats::retarget::bvh_to_bap(&bvh, &Default::default()) else {
            continue;
        };
        let body = r.bdp.skeleton();
        let frames = hold_absent(&r.frames);
        match analyse(&body, &frames, r.fps, &GaitOptions::default()) {
            Some(g) => {
                let (l, c) = (
                    step_length(g.speed, g.thigh_height),
                    60.0 * cadence(g.speed, g.thigh_height),
                );
                println!(
                    "| {n} | {:.3} | {:.3} | {:.3} | {l:.3} | {:+.1} | {:.1} | {c:.1} | {:+.1} | {:.3} / {:.3} | {} |",
                    g.speed,
                    g.thigh_height,
                    g.step_length,
                    100.0 * (g.step_length / l - 1.0),
                    g.cadence,
                    100.0 * (g.cadence / c - 1.0),
                    100.0 * g.mean_slide(),
                    100.0 * g.max_slide(),
                    g.steps
                );
            }
            None => println!("| {n} | (too few steps) |"),
        }
        println!(
            "|   slide by threshold | 2 cm: {} | 1 cm: {} |",
            slides_at(&body, &frames, r.fps, None, 0.02),
            slides_at(&body, &frames, r.fps, None, 0.01)
        );
    }
    extra();
}

fn extra() {
    let skel = Skeleton::hanim();
    let fps = 25.0;
    println!("\n## Turning, starting and stopping, styles (20 s at 25 fps)\n");
    println!(
        "| walk | measured m/s | step m | cadence /min | slide mean/max cm | penetration mm | max joint rad/s |"
    );
    println!("|---|---|---|---|---|---|---|");
    let cases: [(&str, WalkParams, bool); 5] = [
        (
            "1.2 m/s turning 0.35 rad/s",
            WalkParams {
                speed: 1.2,
                turn: 0.35,
                ..Default::default()
            },
            false,
        ),
        (
            "start 0 → 1.25, stop at 12 s",
            WalkParams {
                speed: 1.25,
                start_walking: false,
                ..Default::default()
            },
            true,
        ),
        (
            "1.0 m/s tired",
            WalkParams {
                speed: 1.0,
                style: Style {
                    tired: 1.0,
                    old: 0.0,
                },
                ..Default::default()
            },
            false,
        ),
        (
            "0.8 m/s old",
            WalkParams {
                speed: 0.8,
                style: Style {
                    tired: 0.0,
                    old: 1.0,
                },
                ..Default::default()
            },
            false,
        ),
        (
            "2.0 m/s",
            WalkParams {
                speed: 2.0,
                ..Default::default()
            },
            false,
        ),
    ];
    for (name, p, stop) in cases {
        let mut w = Walk::new(p).expect("valid");
        let mut ps = vec![w.step(0.0)];
        for i in 1..500 {
            if stop && i == 300 {
                let _ = w.set_speed(0.0);
            }
            ps.push(w.step(1.0 / fps));
        }
        let frames = frames_of(&ps);
        let o = GaitOptions {
            ground: Some(0.0),
            trim: if stop { 0 } else { 1 },
            ..Default::default()
        };
        if let Some(g) = analyse(&skel, &frames, fps, &o) {
            println!(
                "| {name} | {:.3} | {:.3} | {:.1} | {:.2} / {:.2} | {:.3} | {:.1} |",
                g.speed,
                g.step_length,
                g.cadence,
                100.0 * g.mean_slide(),
                100.0 * g.max_slide(),
                1000.0 * g.penetration,
                max_angular_velocity(&frames, fps)
            );
        }
    }
    println!(
        "\n## Transitions (walk 1.25 m/s, then at 3 s a right-hand pick of (-0.2, 0.4, 0.5))\n"
    );
    println!("| transition | max joint rad/s | max BAP rad/s |");
    println!("|---|---|---|");
    for (name, rate, fade) in [
        ("cut, no limiter", f64::INFINITY, 0.0),
        ("cut, limiter 16 rad/s", DEFAULT_MAX_RATE, 0.0),
        ("cut, limiter 6 rad/s", 6.0, 0.0),
        ("0.6 s cross-fade, limiter 16 rad/s", DEFAULT_MAX_RATE, 0.6),
    ] {
        let mut b = Blender::new(
            Box::new(Walk::new(WalkParams::default()).expect("valid")),
            RateLimiter::new(rate, if rate.is_finite() { 4.0 } else { f64::INFINITY }),
        );
        let mut ps: Vec<Posture> = vec![b.step(0.0)];
        for i in 1..200 {
            if i == 75 {
                let pick = Pick::new(PickParams {
                    target: DVec3::new(-0.2, 0.4, 0.5),
                    hand: Hand::Right,
                    envelope: Envelope {
                        attack: 1.0,
                        hold: 0.8,
                        release: 1.0,
                    },
                })
                .expect("valid");
                b.switch_to(Box::new(pick), fade);
            }
            ps.push(b.step(1.0 / fps));
        }
        let f = frames_of(&ps);
        println!(
            "| {name} | {:.1} | {:.1} |",
            max_angular_velocity(&f, fps),
            max_bap_rate(&f, fps)
        );
    }
    println!("\n## Picking (grasp point: midway between wrist and middle knuckle)\n");
    println!("| target m | hand | reached | error mm |");
    println!("|---|---|---|---|");
    for (t, h) in [
        (DVec3::new(0.3, 1.1, 0.4), Hand::Left),
        (DVec3::new(-0.3, 1.3, 0.35), Hand::Right),
        (DVec3::new(0.2, 0.5, 0.45), Hand::Left),
        (DVec3::new(-0.15, 0.2, 0.45), Hand::Right),
        (DVec3::new(0.0, 1.0, 2.5), Hand::Left),
    ] {
        let p = Pick::new(PickParams {
            target: t,
            hand: h,
            envelope: Envelope::thirds(3.0),
        })
        .expect("valid");
        let at = p.posture_at(1.0, 1.0);
        println!(
            "| {t} | {h:?} | {} | {:.2} |",
            p.reachable(),
            1000.0 * p.grasp_point(&at).distance(t)
        );
    }
    println!("\n## Breathing (12 s at 25 fps, 15 breaths/min) and the 4 kbps encoder\n");
    println!(
        "| depth | spine motion ° | chest (l_shoulder height) p-p mm | 4 kbps: kbps | decoded chest mm | kept % |"
    );
    println!("|---|---|---|---|---|---|");
    for depth in [0.3, 0.6, 1.0] {
        let mut b = Breathe::new(BreatheParams {
            rate: 15.0,
            depth,
            seed: 2,
        })
        .expect("valid");
        let frames = render(&mut b, 300, fps);
        let cfg = fba_codec::EncoderConfig {
            frame_rate: fps,
            target_kbps: Some(4.0),
            ..Default::default()
        };
        let (bytes, _) = fba_codec::encode(&frames, &cfg).expect("encodes");
        let back = fba_codec::decode(&bytes).expect("decodes").frames;
        let (a, d) = (chest_mm(&frames), chest_mm(&back));
        println!(
            "| {depth} | {:.2} | {a:.2} | {:.2} | {d:.2} | {:.0} |",
            spine_deg(&frames),
            8.0 * bytes.len() as f64 / 12.0 / 1000.0,
            100.0 * d / a
        );
    }
    // Breathing under a walk: BAP 24 (left clavicle elevation) carries only the breath there.
    println!(
        "\n| breathing (depth 0.6) layered over a 1.25 m/s walk | clavicle p-p 1e-5 rad | 4 kbps: kbps | decoded p-p | kept % |"
    );
    println!("|---|---|---|---|---|");
    let mut l = fba_control::skills::blend::Layered {
        base: Box::new(Walk::new(WalkParams::default()).expect("valid")),
        layers: vec![(
            Box::new(
                Breathe::new(BreatheParams {
                    rate: 15.0,
                    depth: 0.6,
                    seed: 2,
                })
                .expect("valid"),
            ) as Box<dyn Skill>,
            1.0,
        )],
    };
    let frames = render(&mut l, 300, fps);
    let clav = fba_core::BapId::new(24).expect("BAP 24");
    let pp = |f: &[BapFrame]| {
        let v: Vec<i32> = f.iter().map(|x| x.value_or_default(clav)).collect();
        v.iter().max().copied().unwrap_or(0) - v.iter().min().copied().unwrap_or(0)
    };
    let cfg = fba_codec::EncoderConfig {
        frame_rate: fps,
        target_kbps: Some(4.0),
        ..Default::default()
    };
    let (bytes, _) = fba_codec::encode(&frames, &cfg).expect("encodes");
    let back = fba_codec::decode(&bytes).expect("decodes").frames;
    let (a, d) = (pp(&frames), pp(&back));
    println!(
        "| | {a} | {:.2} | {d} | {:.0} |",
        8.0 * bytes.len() as f64 / 12.0 / 1000.0,
        100.0 * d as f64 / a.max(1) as f64
    );
}
