//! Motor skills, measured: walking speed, step length and cadence against the gait relation,
//! planted feet, no ground penetration, bounded joint angular velocity across transitions and
//! layers, picking accuracy, breathing amplitude (and its survival at 4 kbps), determinism.

use fba_body::pose::forward_kinematics;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_control::skills::bend::{Bend, Envelope};
use fba_control::skills::blend::{
    Blender, DEFAULT_MAX_RATE, Layered, RateLimiter, max_angular_velocity, max_bap_rate,
};
use fba_control::skills::breathe::{Breathe, BreatheParams};
use fba_control::skills::gait::{GaitOptions, GaitStats, analyse};
use fba_control::skills::pick::{Hand, Pick, PickParams};
use fba_control::skills::walk::{Style, Walk, WalkParams, cadence, step_length};
use fba_control::skills::{Posture, Skill, SkillError, frames_of, render};
use fba_core::BapFrame;
use glam::DVec3;

const FPS: f64 = 25.0;

fn walk(params: WalkParams, seconds: f64) -> (Vec<BapFrame>, f64) {
    let mut w = Walk::new(params).unwrap();
    let ht = w.thigh_height();
    (render(&mut w, (seconds * FPS) as u32, FPS), ht)
}

fn gait(frames: &[BapFrame]) -> GaitStats {
    let opts = GaitOptions {
        ground: Some(0.0),
        ..Default::default()
    };
    analyse(&Skeleton::hanim(), frames, FPS, &opts).expect("enough steps")
}

#[test]
fn walking_speed_within_two_percent() {
    for v in [0.4, 0.8, 1.25, 1.6, 2.0] {
        let (f, _) = walk(
            WalkParams {
                speed: v,
                ..Default::default()
            },
            16.0,
        );
        let g = gait(&f);
        assert!(
            (g.speed / v - 1.0).abs() < 0.02,
            "asked {v}, measured {}",
            g.speed
        );
    }
}

#[test]
fn step_length_and_cadence_follow_the_gait_relation() {
    for v in [0.8, 1.25, 1.8] {
        let (f, ht) = walk(
            WalkParams {
                speed: v,
                seed: 3,
                ..Default::default()
            },
            16.0,
        );
        let g = gait(&f);
        let (l, c) = (step_length(v, ht), 60.0 * cadence(v, ht));
        assert!(
            (g.step_length / l - 1.0).abs() < 0.05,
            "{v}: step {} vs {l}",
            g.step_length
        );
        assert!(
            (g.cadence / c - 1.0).abs() < 0.05,
            "{v}: cadence {} vs {c}",
            g.cadence
        );
    }
    // The relation itself at the issue's example: 1.25 m/s for a thigh height of 0.82 m.
    let l = step_length(1.25, 0.82);
    assert!((l - 0.68).abs() < 0.01 && (60.0 * cadence(1.25, 0.82) - 111.0).abs() < 2.0);
}

#[test]
fn stance_feet_stay_planted_and_above_ground() {
    let cases = [
        WalkParams::default(),
        WalkParams {
            speed: 0.6,
            ..Default::default()
        },
        WalkParams {
            speed: 1.9,
            ..Default::default()
        },
        WalkParams {
            speed: 1.2,
            turn: 0.35,
            ..Default::default()
        },
        WalkParams {
            speed: 1.0,
            style: Style {
                tired: 1.0,
                old: 0.0,
            },
            ..Default::default()
        },
        WalkParams {
            speed: 0.8,
            style: Style {
                tired: 0.0,
                old: 1.0,
            },
            ..Default::default()
        },
    ];
    for p in cases {
        let (f, _) = walk(p, 14.0);
        let g = gait(&f);
        assert!(g.max_slide() <= 0.01, "{p:?}: slide {} m", g.max_slide());
        assert!(
            (g.speed / p.speed - 1.0).abs() < 0.02,
            "{p:?}: speed {}",
            g.speed
        );
        assert!(
            g.penetration <= 0.0005,
            "{p:?}: penetration {} m",
            g.penetration
        );
    }
}

#[test]
fn starts_and_stops() {
    let mut w = Walk::new(WalkParams {
        speed: 1.25,
        start_walking: false,
        ..Default::default()
    })
    .unwrap();
    assert!(w.is_standing());
    let mut ps = vec![w.step(0.0)];
    for i in 1..(12.0 * FPS) as usize {
        if i == (7.0 * FPS) as usize {
            w.set_speed(0.0).unwrap();
        }
        ps.push(w.step(1.0 / FPS));
    }
    assert!(w.is_standing(), "stopped after 5 s");
    let frames = frames_of(&ps);
    let g = analyse(
        &Skeleton::hanim(),
        &frames,
        FPS,
        &GaitOptions {
            ground: Some(0.0),
            trim: 0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(g.max_slide() <= 0.01 && g.penetration <= 0.0005, "{g:?}");
    // Standing at the end: the last second does not move.
    let n = frames.len();
    let values = |f: &BapFrame| f.iter().collect::<Vec<_>>();
    assert_eq!(values(&frames[n - 1]), values(&frames[n - 10]));
    assert!(max_angular_velocity(&frames, FPS) < DEFAULT_MAX_RATE);
}

#[test]
fn bad_parameters_are_refused() {
    for p in [
        WalkParams {
            speed: 2.5,
            ..Default::default()
        },
        WalkParams {
            speed: f64::NAN,
            ..Default::default()
        },
        WalkParams {
            turn: 9.0,
            ..Default::default()
        },
    ] {
        assert!(matches!(Walk::new(p), Err(SkillError::OutOfRange { .. })));
    }
    assert!(
        Breathe::new(BreatheParams {
            rate: 0.0,
            ..Default::default()
        })
        .is_err()
    );
    assert!(Bend::new(3.0, 0.0, Envelope::thirds(3.0)).is_err());
}

#[test]
fn walks_replay_for_a_seed() {
    let p = WalkParams {
        seed: 9,
        ..Default::default()
    };
    assert_eq!(walk(p, 4.0).0, walk(p, 4.0).0);
    assert_ne!(walk(p, 4.0).0, walk(WalkParams { seed: 10, ..p }, 4.0).0);
}

fn pick(target: DVec3, hand: Hand) -> Pick {
    Pick::new(PickParams {
        target,
        hand,
        envelope: Envelope {
            attack: 1.0,
            hold: 0.8,
            release: 1.0,
        },
    })
    .unwrap()
}

#[test]
fn pick_reaches_its_target_with_either_hand() {
    let spine_tilt = fba_core::BapId::from_name("vl5_tilt").unwrap();
    let knee = fba_core::BapId::from_name("l_knee_flexion").unwrap();
    for (t, hand) in [
        (DVec3::new(0.3, 1.1, 0.4), Hand::Left),
        (DVec3::new(-0.3, 1.3, 0.35), Hand::Right),
        (DVec3::new(0.2, 0.5, 0.45), Hand::Left),
        (DVec3::new(-0.15, 0.2, 0.45), Hand::Right),
    ] {
        let mut p = pick(t, hand);
        assert!(p.reachable(), "{t}");
        let at = p.posture_at(1.0, 1.0);
        let err = p.grasp_point(&at).distance(t);
        assert!(err < 0.005, "{t}: {err} m");
        // Low targets bend the spine; the lowest bends the knees too.
        if t.y < 0.6 {
            assert!(at.get(spine_tilt).abs() > 0.0, "{t}: no bend");
        }
        if t.y < 0.3 {
            assert!(at.get(knee).abs() > 0.0, "{t}: no crouch");
        }
        // Rendered: it arrives at the end of the reach, closes the fingers, and returns.
        let frames = render(&mut p, (2.8 * FPS) as u32 + 1, FPS);
        let skel = Skeleton::hanim();
        let side = if hand == Hand::Left { "l" } else { "r" };
        let (w, m) = (
            joint_index(&format!("{side}_wrist")).unwrap(),
            joint_index(&format!("{side}_middle1")).unwrap(),
        );
        let grasp = |f: &BapFrame| {
            let pose = forward_kinematics(&skel, f);
            0.5 * (pose.position[w] + pose.position[m])
        };
        assert!(grasp(&frames[(1.0 * FPS) as usize]).distance(t) < 0.005);
        let finger = fba_core::BapId::from_name(&format!("{side}_index2_flexion")).unwrap();
        assert!(frames[(1.7 * FPS) as usize].value_or_default(finger) > 50_000);
        let last = frames.last().unwrap();
        assert!(
            last.iter().all(|(_, v)| v.abs() <= 1),
            "not back at rest: {last:?}"
        );
        assert!(max_angular_velocity(&frames, FPS) < 3.0 * DEFAULT_MAX_RATE);
    }
    // Out of reach: stretched toward it, and said so.
    assert!(!pick(DVec3::new(0.0, 1.0, 2.5), Hand::Left).reachable());
}

/// The rotation of the upper spine (vt1) relative to the root, radians, per frame.
fn spine_motion(frames: &[BapFrame]) -> f64 {
    let skel = Skeleton::hanim();
    let vt1 = joint_index("vt1").unwrap();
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
        })
        .fold(0.0, f64::max)
}

/// Peak-to-peak height of the left shoulder joint, m: the visible chest motion.
fn chest_amplitude(frames: &[BapFrame]) -> f64 {
    let skel = Skeleton::hanim();
    let sh = joint_index("l_shoulder").unwrap();
    let ys: Vec<f64> = frames
        .iter()
        .map(|f| forward_kinematics(&skel, f).position[sh].y)
        .collect();
    ys.iter().copied().fold(f64::MIN, f64::max) - ys.iter().copied().fold(f64::MAX, f64::min)
}

#[test]
fn breathing_is_subtle_and_visible() {
    let mut b = Breathe::new(BreatheParams {
        rate: 15.0,
        depth: 1.0,
        seed: 1,
    })
    .unwrap();
    let frames = render(&mut b, (12.0 * FPS) as u32, FPS);
    let spine = spine_motion(&frames).to_degrees();
    assert!(spine < 1.0 && spine > 0.3, "spine moves {spine}°");
    let chest = chest_amplitude(&frames);
    assert!(chest > 0.004, "chest moves {chest} m");
    // Depth scales it.
    let mut shallow = Breathe::new(BreatheParams {
        rate: 15.0,
        depth: 0.3,
        seed: 1,
    })
    .unwrap();
    let c2 = chest_amplitude(&render(&mut shallow, (12.0 * FPS) as u32, FPS));
    assert!(c2 < 0.5 * chest, "{c2} vs {chest}");
}

#[test]
fn breathing_survives_four_kbps() {
    let mut b = Breathe::new(BreatheParams {
        rate: 15.0,
        depth: 0.6,
        seed: 2,
    })
    .unwrap();
    let frames = render(&mut b, (12.0 * FPS) as u32, FPS);
    let cfg = fba_codec::EncoderConfig {
        frame_rate: FPS,
        target_kbps: Some(4.0),
        ..Default::default()
    };
    let (bytes, _) = fba_codec::encode(&frames, &cfg).unwrap();
    let kbps = 8.0 * bytes.len() as f64 / 12.0 / 1000.0;
    assert!(kbps <= 4.4, "{kbps} kbps");
    let back = fba_codec::decode(&bytes).unwrap().frames;
    let (a, d) = (chest_amplitude(&frames), chest_amplitude(&back));
    assert!(d > 0.7 * a && d < 1.3 * a, "chest {a} m coded as {d} m");
}

#[test]
fn transitions_and_layers_stay_under_the_rate_bound() {
    let walk_skill = || -> Box<dyn Skill> { Box::new(Walk::new(WalkParams::default()).unwrap()) };
    let pick_skill =
        || -> Box<dyn Skill> { Box::new(pick(DVec3::new(-0.2, 0.4, 0.5), Hand::Right)) };
    let run = |limiter: RateLimiter, fade: f64| {
        let mut b = Blender::new(walk_skill(), limiter);
        let mut ps: Vec<Posture> = vec![b.step(0.0)];
        for i in 1..(8.0 * FPS) as usize {
            if i == (3.0 * FPS) as usize {
                b.switch_to(pick_skill(), fade);
            }
            ps.push(b.step(1.0 / FPS));
        }
        let f = frames_of(&ps);
        (max_angular_velocity(&f, FPS), max_bap_rate(&f, FPS))
    };
    // Each BAP within its rate bound; a joint (three BAPs) within three times that.
    let rate = 4.0;
    let (faded, faded_bap) = run(RateLimiter::new(rate, 4.0), 0.6);
    let (cut, cut_bap) = run(RateLimiter::new(rate, 4.0), 0.0);
    let slack = 1.0 + 1e-3;
    assert!(
        faded_bap <= rate * slack && cut_bap <= rate * slack,
        "{faded_bap} {cut_bap}"
    );
    assert!(
        faded <= 3.0 * rate * slack && cut <= 3.0 * rate * slack,
        "{faded} {cut} rad/s"
    );
    // Without the limiter, a cut pops: the bound is doing the work.
    let (raw, raw_bap) = run(RateLimiter::new(f64::INFINITY, f64::INFINITY), 0.0);
    assert!(
        raw > 3.0 * rate && raw_bap > rate,
        "an unlimited cut reaches only {raw} rad/s"
    );
    // The walk alone is under the bound, so the limiter does not change it.
    let (w, _) = walk(
        WalkParams {
            speed: 2.0,
            ..Default::default()
        },
        6.0,
    );
    assert!(max_angular_velocity(&w, FPS) < DEFAULT_MAX_RATE);
    // Breathing layered over walking: still bounded, and the clavicles breathe.
    let mut l = Layered {
        base: walk_skill(),
        layers: vec![(
            Box::new(Breathe::new(BreatheParams::default()).unwrap()) as Box<dyn Skill>,
            1.0,
        )],
    };
    let frames = render(&mut l, (8.0 * FPS) as u32, FPS);
    assert!(max_angular_velocity(&frames, FPS) < DEFAULT_MAX_RATE);
    let clav = fba_core::BapId::from_name("l_sternoclavicular_abduct").unwrap();
    let vals: Vec<i32> = frames.iter().map(|f| f.value_or_default(clav)).collect();
    assert!(vals.iter().max().unwrap() - vals.iter().min().unwrap() > 1000);
}

#[test]
fn bend_spreads_over_the_vertebrae() {
    let mut b = Bend::new(0.8, 0.2, Envelope::thirds(3.0)).unwrap();
    let frames = render(&mut b, 76, FPS);
    let mid = &frames[37];
    let tilts: Vec<i32> = fba_control::skills::bend::SPINE
        .iter()
        .map(|&(_, _, t)| mid.value_or_default(fba_core::BapId::new(t).unwrap()))
        .collect();
    assert!(tilts.iter().all(|&t| t != 0), "{tilts:?}");
    // The head goes forward (+Z) and, bending left, toward +X.
    let skel = Skeleton::hanim();
    let head = joint_index("skullbase").unwrap();
    let p = forward_kinematics(&skel, mid).position[head] - skel.centre(head);
    assert!(p.z > 0.2 && p.x > 0.05, "{p}");
    assert!(frames.last().unwrap().iter().all(|(_, v)| v.abs() <= 1));
}

#[test]
fn shared_normal_walks_follow_the_relation_and_slide_more_than_ours() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/bvh/bandai_namco");
    for name in [
        "dataset-1_walk_normal_001.bvh",
        "dataset-2_walk_normal_001.bvh",
    ] {
        let path = dir.join(name);
        let Ok(text) = std::fs::read_to_string(&path) else {
            eprintln!(
                "skipped: {} not found (shared data not beside the checkout)",
                path.display()
            );
            return;
        };
        let bvh = fba_formats::read_bvh(&text).unwrap();
        let r = fba_formats::retarget::bvh_to_bap(&bvh, &Default::default()).unwrap();
        let frames = fba_core::frame::hold_absent(&r.frames);
        let g = analyse(&r.bdp.skeleton(), &frames, r.fps, &GaitOptions::default()).unwrap();
        let l = step_length(g.speed, g.thigh_height);
        let c = 60.0 * cadence(g.speed, g.thigh_height);
        assert!(
            (g.step_length / l - 1.0).abs() < 0.05,
            "{name}: {} vs {l}",
            g.step_length
        );
        assert!(
            (g.cadence / c - 1.0).abs() < 0.05,
            "{name}: {} vs {c}",
            g.cadence
        );
        let (ours, _) = walk(
            WalkParams {
                speed: g.speed,
                ..Default::default()
            },
            12.0,
        );
        assert!(gait(&ours).mean_slide() < g.mean_slide(), "{name}");
    }
}
