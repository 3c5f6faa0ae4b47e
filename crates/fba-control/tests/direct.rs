//! Direct control: IK reach and limits, calibration, the tracker file and OSC readers, live UDP,
//! and the accuracy regression bound on a shared capture.

use fba_body::pose::forward_kinematics_with;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_control::direct::DirectControl;
use fba_control::direct::accuracy::reconstruct;
use fba_control::direct::calibrate::{Calibration, CalibrationPose};
use fba_control::direct::ik::{Goals, Ik, IkOptions, JointGoal, Values, limit, two_bone};
use fba_control::direct::synth::{Rng, SIX, SynthOptions, synthesize};
use fba_control::direct::tracker::{
    JsonLinesReader, NUM_ROLES, Role, TrackerError, TrackerFrame, read_jsonl,
};
use fba_control::direct::vmc::{self, OscArg, OscMessage, ReceiveBound, VmcReceiver};
use fba_core::{BapId, NUM_BAPS};
use glam::{DMat3, DVec3};
use std::path::PathBuf;

fn zero() -> Box<Values> {
    Box::new([0.0; NUM_BAPS + 1])
}

fn set(v: &mut Values, name: &str, deg: f64) {
    v[BapId::from_name(name).unwrap().index() as usize] = deg.to_radians() / 1e-5;
}

/// A body posture with the given arm and leg angles.
fn posture(rng: &mut Rng) -> Box<Values> {
    let mut v = zero();
    let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
    for s in ["l", "r"] {
        set(&mut v, &format!("{s}_shoulder_flexion"), r(-80.0, 40.0));
        set(&mut v, &format!("{s}_shoulder_abduct"), r(-40.0, 40.0));
        set(&mut v, &format!("{s}_shoulder_twisting"), r(-30.0, 30.0));
        set(&mut v, &format!("{s}_elbow_flexion"), r(5.0, 120.0));
        set(&mut v, &format!("{s}_wrist_flexion"), r(-20.0, 20.0));
        set(&mut v, &format!("{s}_hip_flexion"), r(0.0, 60.0));
        set(&mut v, &format!("{s}_knee_flexion"), r(-80.0, -5.0));
        set(&mut v, &format!("{s}_ankle_flexion"), r(-20.0, 20.0));
    }
    set(&mut v, "vt6_tilt", r(-10.0, 25.0));
    v
}

fn goals_of(skel: &Skeleton, v: &Values, roles: &[Role]) -> Goals {
    let fk = forward_kinematics_with(skel, |b| v[b.index() as usize]);
    let mut g: Goals = [None; NUM_ROLES];
    for &r in roles {
        let j = joint_index(r.joint_name()).unwrap();
        g[r.index()] = Some(JointGoal {
            position: fk.position[j],
            rotation: fk.rotation[j],
        });
    }
    g
}

#[test]
fn ik_reaches_reachable_targets_within_a_millimetre() {
    let skel = Skeleton::hanim();
    let mut rng = Rng::new(7);
    let mut ik = Ik::new(skel.clone(), IkOptions::default());
    for _ in 0..40 {
        let v = posture(&mut rng);
        let goals = goals_of(&skel, &v, &SIX);
        ik.solve(&goals);
        for r in SIX {
            let j = joint_index(r.joint_name()).unwrap();
            let want = goals[r.index()].unwrap().position;
            let e = (ik.positions()[j] - want).length();
            assert!(e < 1e-3, "{} off by {:.3} mm", r.name(), e * 1e3);
        }
    }
}

#[test]
fn ik_clamps_unreachable_targets_toward_them() {
    let skel = Skeleton::hanim();
    let mut ik = Ik::new(
        skel.clone(),
        IkOptions {
            clavicles: false,
            ..IkOptions::default()
        },
    );
    let mut g = goals_of(&skel, &zero(), &SIX);
    let wrist = joint_index("l_wrist").unwrap();
    let shoulder = joint_index("l_shoulder").unwrap();
    let far = skel.centre(shoulder) + DVec3::new(2.0, 0.3, 0.5);
    g[Role::LeftHand.index()] = Some(JointGoal {
        position: far,
        rotation: DMat3::IDENTITY,
    });
    ik.solve(&g);
    let p = ik.positions();
    let reach = skel.bone(joint_index("l_elbow").unwrap()).length() + skel.bone(wrist).length();
    let d = p[wrist] - p[shoulder];
    assert!(d.length() <= reach + 1e-6, "stretched beyond the arm");
    assert!(
        d.length() > reach * 0.98,
        "not stretched out: {} of {}",
        d.length(),
        reach
    );
    let toward = d.normalize().dot((far - p[shoulder]).normalize());
    assert!(toward > 0.999, "points {:.4} toward the target", toward);
    assert!(ik.values().iter().all(|x| x.is_finite()));
    // The analytic core alone.
    let tb = two_bone(DVec3::ZERO, 0.3, 0.25, DVec3::new(0.0, -1.0, 0.0), DVec3::Z);
    assert!(!tb.reached && (tb.end.length() - 0.55).abs() < 1e-6);
}

#[test]
fn joint_limits_hold_for_any_goals() {
    let skel = Skeleton::hanim();
    let mut rng = Rng::new(11);
    let mut ik = Ik::new(skel.clone(), IkOptions::default());
    for _ in 0..60 {
        let mut g: Goals = [None; NUM_ROLES];
        for r in SIX {
            let p = DVec3::new(rng.normal(), rng.normal() + 1.0, rng.normal());
            let q = DMat3::from_axis_angle(rng.unit(), rng.uniform() * 6.0);
            g[r.index()] = Some(JointGoal {
                position: p,
                rotation: q,
            });
        }
        ik.solve(&g);
        for b in ik.driven().iter() {
            let x = ik.values()[b.index() as usize];
            assert!(x.is_finite(), "{}", b.info().name);
            if let Some((lo, hi)) = limit(b) {
                assert!(
                    (lo..=hi).contains(&x),
                    "{} = {x} outside [{lo}, {hi}]",
                    b.info().name
                );
            }
        }
    }
    // The knees never bend the wrong way, whatever the goal.
    let k = BapId::from_name("l_knee_flexion").unwrap();
    assert!(limit(k).unwrap().1 < 30.5f64.to_radians() / 1e-5);
}

#[test]
fn calibration_recovers_mounts_and_scale() {
    let skel = Skeleton::hanim();
    let opts = SynthOptions::default();
    let mut rng = Rng::new(3);
    let clip: Vec<Box<Values>> = (0..5).map(|_| posture(&mut rng)).collect();
    let s = synthesize(&skel, &clip, 30.0, &opts);
    assert_eq!(s.calibration.len(), 30);
    let cal = Calibration::from_pose(&skel, CalibrationPose::TPose, &s.calibration, None).unwrap();
    assert!((cal.scale - 1.0).abs() < 0.07, "scale {}", cal.scale);
    let cal =
        Calibration::from_pose(&skel, CalibrationPose::TPose, &s.calibration, Some(1.0)).unwrap();
    for r in SIX {
        let m = cal.mounts[r.index()].unwrap();
        let t = s.mounts[r.index()].unwrap();
        assert!((m.offset - t.offset).length() < 1e-9, "{}", r.name());
        assert!(m.rotation.dot(t.rotation).abs() > 1.0 - 1e-12);
    }
    // Calibrated goals put every tracked joint back where it was.
    for (f, v) in s.frames.iter().zip(&clip) {
        let want = goals_of(&skel, v, &SIX);
        let got = cal.goals(f);
        for r in SIX {
            let (a, b) = (want[r.index()].unwrap(), got[r.index()].unwrap());
            assert!((a.position - b.position).length() < 1e-9);
        }
    }
    assert_eq!(
        Calibration::from_pose(&skel, CalibrationPose::TPose, &[], None),
        Err(fba_control::direct::calibrate::CalibrationError::NoFrames)
    );
}

#[test]
fn synthesis_is_seeded() {
    let skel = Skeleton::hanim();
    let clip = vec![zero(); 20];
    let o = SynthOptions {
        noise_m: 0.01,
        dropouts_per_s: 3.0,
        dropout_s: 0.1,
        ..SynthOptions::default()
    };
    let a = synthesize(&skel, &clip, 30.0, &o);
    let b = synthesize(&skel, &clip, 30.0, &o);
    let c = synthesize(
        &skel,
        &clip,
        30.0,
        &SynthOptions {
            seed: 2,
            ..o.clone()
        },
    );
    assert_eq!(a.frames, b.frames);
    assert_ne!(a.frames, c.frames);
}

#[test]
fn a_short_dropout_is_held_a_long_one_falls_back() {
    let skel = Skeleton::hanim();
    let mut ctl = DirectControl::new(skel.clone(), Calibration::identity(), IkOptions::default());
    let mut v = zero();
    set(&mut v, "l_shoulder_flexion", -70.0);
    let g = goals_of(&skel, &v, &SIX);
    let wrist = joint_index("l_wrist").unwrap();
    let frame = |t: f64, with_hand: bool| {
        let mut f = TrackerFrame::new(t);
        for r in SIX {
            if r != Role::LeftHand || with_hand {
                let x = g[r.index()].unwrap();
                f.set(
                    r,
                    Some(fba_control::direct::tracker::TrackerPose::new(
                        x.position, x.rotation,
                    )),
                );
            }
        }
        f
    };
    ctl.step(&frame(0.0, true));
    let held = ctl.ik().positions()[wrist];
    ctl.step(&frame(0.1, false));
    assert!((ctl.ik().positions()[wrist] - held).length() < 1e-3, "held");
    ctl.step(&frame(1.0, false));
    assert!(
        (ctl.ik().positions()[wrist] - held).length() > 0.1,
        "fell back to hanging"
    );
}

#[test]
fn json_lines_errors_name_the_line() {
    let text = "{\"t\": 0.0, \"head\": {\"p\": [0, 1.6, 0], \"q\": [0, 0, 0, 1]}}\n{\"t\": 0.1, \"head\": {\"p\": [0, NaN, 0], \"q\": [0, 0, 0, 1]}}\n{\"t\": 0.2, \"head\": {\"p\": [0, 1.6, 0], \"q\": [0, 0, 0, 0]}}\n{\"t\": 0.1}\n";
    match read_jsonl(text) {
        Err(TrackerError::Line { line: 2, message }) => {
            assert!(message.contains("not JSON"), "{message}")
        }
        other => panic!("{other:?}"),
    }
    let errs: Vec<String> = JsonLinesReader::new(text.as_bytes())
        .filter_map(|r| r.err().map(|e| e.to_string()))
        .collect();
    assert_eq!(errs.len(), 2, "{errs:?}");
    assert!(
        errs[1].starts_with("line 3:") && errs[1].contains("norm"),
        "{errs:?}"
    );
    let long = format!(
        "{{\"t\": 0, \"x\": \"{}\"}}\n{{\"t\": 1}}\n",
        "a".repeat(70_000)
    );
    let items: Vec<_> = JsonLinesReader::new(long.as_bytes()).collect();
    assert!(
        items[0]
            .as_ref()
            .unwrap_err()
            .to_string()
            .contains("longer than")
    );
    assert!(items[1].is_ok(), "the next line still reads");
}

#[test]
fn osc_parser_rejects_garbage_without_panic() {
    let mut rng = Rng::new(5);
    let good = vmc::frame_bundle(&{
        let mut f = TrackerFrame::new(1.0);
        f.set(
            Role::Head,
            Some(fba_control::direct::tracker::TrackerPose::new(
                DVec3::Y,
                DMat3::IDENTITY,
            )),
        );
        f
    });
    for _ in 0..5000 {
        let mut b = good.clone();
        let k = (rng.uniform() * b.len() as f64) as usize;
        b[k] ^= 1 << ((rng.uniform() * 8.0) as u32);
        let cut = (rng.uniform() * b.len() as f64) as usize;
        let _ = VmcReceiver::new().feed(&b, 0.0);
        let _ = VmcReceiver::new().feed(&b[..cut], 0.0);
    }
    // A NaN reading is rejected with a reason.
    let m = OscMessage {
        address: "/VMC/Ext/Tra/Pos".into(),
        args: std::iter::once(OscArg::Str("head".into()))
            .chain([0.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 1.0].map(OscArg::Float))
            .collect(),
    };
    let e = VmcReceiver::new()
        .feed(&vmc::encode_message(&m), 0.0)
        .unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
}

#[test]
fn vmc_over_real_udp() {
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap();
    let sender = std::thread::spawn(move || {
        let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        for i in 0..40 {
            let mut f = TrackerFrame::new(i as f64 / 30.0);
            f.set(
                Role::RightHand,
                Some(fba_control::direct::tracker::TrackerPose::new(
                    DVec3::new(-0.2, 0.9, 0.1 * i as f64 / 40.0),
                    DMat3::IDENTITY,
                )),
            );
            tx.send_to(&vmc::frame_bundle(&f), addr).unwrap();
            if i == 3 {
                tx.send_to(b"garbage!", addr).unwrap();
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    });
    let mut got = Vec::new();
    let rep = vmc::receive(
        &sock,
        &mut VmcReceiver::new(),
        ReceiveBound {
            frames: Some(10),
            seconds: Some(5.0),
        },
        |f| got.push(f),
    )
    .unwrap();
    sender.join().unwrap();
    assert_eq!(got.len(), 10);
    assert_eq!(rep.rejected, 1, "{rep:?}");
    assert!(got.windows(2).all(|w| w[1].time > w[0].time));
    let p = got[5].get(Role::RightHand).unwrap().position;
    assert!((p.x + 0.2).abs() < 1e-6, "{p}");
}

fn shared_clip(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/bvh/bandai_namco")
        .join(name);
    if p.exists() {
        Some(p)
    } else {
        println!("skipped: {} is absent", p.display());
        None
    }
}

#[test]
fn accuracy_on_a_shared_walk() {
    let Some(path) = shared_clip("dataset-1_walk_normal_001.bvh") else {
        return;
    };
    let bvh = fba_formats::read_bvh(&std::fs::read_to_string(path).unwrap()).unwrap();
    let r = fba_formats::retarget::bvh_to_bap(&bvh, &Default::default()).unwrap();
    let joints: Vec<usize> = r
        .report
        .mapped
        .iter()
        .filter_map(|(_, h)| joint_index(h))
        .collect();
    let spine = joints
        .iter()
        .copied()
        .filter(|&j| {
            ["vl", "vt", "vc"]
                .iter()
                .any(|p| fba_body::skeleton::default_joints()[j].name.starts_with(p))
        })
        .collect();
    let ik = IkOptions {
        spine,
        ..IkOptions::default()
    };
    let exact = reconstruct(
        &r.skeleton,
        &r.values,
        r.fps,
        &joints,
        &SynthOptions::default(),
        ik.clone(),
    );
    let noisy = reconstruct(
        &r.skeleton,
        &r.values,
        r.fps,
        &joints,
        &SynthOptions {
            noise_m: 0.01,
            noise_rad: 1f64.to_radians(),
            ..SynthOptions::default()
        },
        ik.clone(),
    );
    let (e, n) = (exact.accuracy.stats(), noisy.accuracy.stats());
    println!("walk: exact {e:?}\nnoisy {n:?}");
    assert_eq!(exact.frames.len(), r.values.len());
    // The issue's targets, on one clip.
    assert!(e.mean_cm <= 1.5, "{e:?}");
    assert!(n.mean_cm <= 2.5, "{n:?}");
    assert!(e.mean_cm < n.mean_cm);
}

/// A walk by the gait engine, head and hands read from it (on the joints, no calibration),
/// driven back through [`DirectControl`] with the legs `legs`: per frame the true and the
/// reconstructed ankle centres, the root, and the estimator's planted flags.
struct HeadOnlyRun {
    true_ankles: Vec<[DVec3; 2]>,
    got_ankles: Vec<[DVec3; 2]>,
    true_root: Vec<DVec3>,
    got_root: Vec<DVec3>,
    planted: Vec<[bool; 2]>,
    gaits: Vec<fba_control::direct::legs::Gait>,
}

fn head_only_run(speed: f64, seconds: f64, legs: fba_control::direct::Legs) -> HeadOnlyRun {
    use fba_control::direct::synth::THREE;
    use fba_control::skills::walk::{Walk, WalkParams};
    let skel = Skeleton::hanim();
    let fps = 25.0;
    let mut w = Walk::on(
        &skel,
        WalkParams {
            speed,
            start_walking: speed > 0.0,
            ..WalkParams::default()
        },
    )
    .unwrap();
    let frames = fba_control::skills::render(&mut w, (seconds * fps) as u32, fps);
    let values = fba_control::direct::accuracy::frame_values(&frames);
    let s = synthesize(
        &skel,
        &values,
        fps,
        &SynthOptions {
            roles: THREE.to_vec(),
            offset_mounts: false,
            calibration_s: 0.0,
            ..SynthOptions::default()
        },
    );
    let mut ctl = DirectControl::new(skel.clone(), Calibration::identity(), IkOptions::default())
        .with_roles(&THREE)
        .with_legs(legs);
    let ankles = [
        joint_index("l_ankle").unwrap(),
        joint_index("r_ankle").unwrap(),
    ];
    let mut run = HeadOnlyRun {
        true_ankles: Vec::new(),
        got_ankles: Vec::new(),
        true_root: Vec::new(),
        got_root: Vec::new(),
        planted: Vec::new(),
        gaits: Vec::new(),
    };
    for (f, v) in s.frames.iter().zip(&values) {
        ctl.step(f);
        let fk = forward_kinematics_with(&skel, |b| v[b.index() as usize]);
        let got = ctl.ik().positions();
        run.true_ankles.push(ankles.map(|a| fk.position[a]));
        run.got_ankles.push(ankles.map(|a| got[a]));
        run.true_root.push(fk.position[0]);
        run.got_root.push(got[0]);
        if let Some(lb) = ctl.lower_body() {
            run.planted.push(lb.planted);
            run.gaits.push(lb.gait);
        }
    }
    run
}

fn horizontal(v: DVec3) -> DVec3 {
    DVec3::new(v.x, 0.0, v.z)
}

#[test]
fn head_and_hands_walk_plants_alternating_feet_and_carries_the_pelvis() {
    use fba_control::direct::Legs;
    let r = head_only_run(1.25, 4.0, Legs::FromHead);
    assert_eq!(
        r.planted.len(),
        r.true_ankles.len(),
        "estimator ran every frame"
    );
    // Landings: a foot going from swing to planted. They alternate, left and right.
    let mut landings = Vec::new();
    for (i, w) in r.planted.windows(2).enumerate() {
        for (k, (was, is)) in w[0].iter().zip(&w[1]).enumerate() {
            if !was && *is {
                landings.push((i + 1, k));
            }
        }
    }
    assert!(landings.len() >= 5, "{landings:?}");
    for w in landings.windows(2) {
        assert_ne!(w[0].1, w[1].1, "feet alternate: {landings:?}");
    }
    // A planted foot stays put: over each stance (after the first second), the reconstructed
    // ankle moves no more than its heel and toe roll allow.
    for k in 0..2 {
        let mut start: Option<usize> = None;
        for i in 0..r.planted.len() {
            let p = r.planted[i][k];
            match (p, start) {
                (true, None) => start = Some(i),
                (false, Some(s)) => {
                    if s >= 25 {
                        let slide = (s + 1..i)
                            .map(|j| {
                                horizontal(r.got_ankles[j][k] - r.got_ankles[j - 1][k]).length()
                            })
                            .sum::<f64>();
                        assert!(slide < 0.08, "foot {k} slid {slide:.3} m in {s}..{i}");
                    }
                    start = None;
                }
                _ => {}
            }
        }
    }
    // The pelvis travels with the head: at the end it is within 15 cm of the true root.
    let (t, g) = (r.true_root.last().unwrap(), r.got_root.last().unwrap());
    let travelled = horizontal(*t - r.true_root[0]).length();
    assert!(travelled > 4.0, "the walk went {travelled:.2} m");
    assert!(horizontal(*t - *g).length() < 0.15, "root {g} vs {t}");
    // Both feet travel with the body too: the last footprints are near the true feet.
    for k in 0..2 {
        let e = horizontal(r.true_ankles.last().unwrap()[k] - r.got_ankles.last().unwrap()[k]);
        assert!(e.length() < 0.35, "foot {k} ends {:.2} m off", e.length());
    }
}

#[test]
fn the_leg_estimator_beats_standing_feet_on_a_captured_walk() {
    use fba_control::direct::Legs;
    use fba_control::direct::accuracy::reconstruct_with;
    use fba_control::direct::synth::THREE;
    let Some(path) = shared_clip("dataset-1_walk_normal_001.bvh") else {
        return;
    };
    let bvh = fba_formats::read_bvh(&std::fs::read_to_string(path).unwrap()).unwrap();
    let r = fba_formats::retarget::bvh_to_bap(&bvh, &Default::default()).unwrap();
    let joints: Vec<usize> = ["l_knee", "r_knee", "l_ankle", "r_ankle"]
        .iter()
        .map(|n| joint_index(n).unwrap())
        .collect();
    let synth = SynthOptions {
        roles: THREE.to_vec(),
        ..SynthOptions::default()
    };
    let run = |legs| {
        reconstruct_with(
            &r.skeleton,
            &r.values,
            r.fps,
            &joints,
            &synth,
            IkOptions::default(),
            legs,
        )
        .accuracy
        .stats()
    };
    let (est, stand) = (run(Legs::FromHead), run(Legs::Standing));
    println!("knees and ankles: estimator {est:?}\nstanding {stand:?}");
    assert!(
        est.mean_cm < stand.mean_cm - 2.0,
        "estimator {:.2} cm, standing {:.2} cm",
        est.mean_cm,
        stand.mean_cm
    );
}

#[test]
fn a_still_head_stands_with_planted_feet() {
    use fba_control::direct::Legs;
    use fba_control::direct::legs::Gait;
    let r = head_only_run(0.0, 1.5, Legs::FromHead);
    assert!(
        r.gaits.iter().all(|g| *g == Gait::Standing),
        "{:?}",
        r.gaits
    );
    assert!(r.planted.iter().all(|p| p[0] && p[1]));
    let first = r.got_ankles[0];
    for a in &r.got_ankles {
        for k in 0..2 {
            assert!((a[k] - first[k]).length() < 0.01, "foot {k} moved");
            assert!(
                (a[k] - r.true_ankles[0][k]).length() < 0.1,
                "foot {k} off its place"
            );
        }
    }
}

#[test]
fn six_trackers_never_start_the_leg_estimator() {
    let skel = Skeleton::hanim();
    let mut ctl = DirectControl::new(skel.clone(), Calibration::identity(), IkOptions::default());
    let g = goals_of(&skel, &zero(), &SIX);
    let mut f = TrackerFrame::new(0.0);
    for r in SIX {
        let x = g[r.index()].unwrap();
        f.set(
            r,
            Some(fba_control::direct::tracker::TrackerPose::new(
                x.position, x.rotation,
            )),
        );
    }
    ctl.step(&f);
    assert!(ctl.lower_body().is_none());
}

/// Angle BAPs that jump by more than 0.3 rad from one frame to the next in the reconstruction
/// of `source` (the demo motion's BAPs, `fps`) by six synthetic trackers through
/// [`DirectControl`], as `fba world`'s tracked avatar drives it, but never in `source`: the
/// names with their counts, and the total.
fn pops_the_source_lacks(source: &[Box<Values>], fps: f64) -> (Vec<String>, usize) {
    use fba_body::axes::{Motion, motion};
    const POP: f64 = 0.3 / 1e-5; // BAP units per frame
    let skel = Skeleton::hanim();
    let opts = SynthOptions::default();
    let s = synthesize(&skel, source, fps, &opts);
    let cal = Calibration::from_pose(&skel, opts.calibration_pose, &s.calibration, Some(1.0))
        .unwrap_or_default();
    let mut ctl = DirectControl::new(skel, cal, IkOptions::default()).with_roles(&opts.roles);
    let mut got: Vec<Box<Values>> = Vec::new();
    for (i, r) in s.frames.iter().enumerate() {
        let mut r = r.clone();
        r.time = i as f64 / fps;
        ctl.step(&r);
        got.push(Box::new(*ctl.ik().values()));
    }
    let (mut names, mut total) = (Vec::new(), 0);
    for b in (1..=NUM_BAPS as u16).filter_map(BapId::new) {
        if !matches!(motion(b), Motion::Rotation(_)) {
            continue;
        }
        let i = b.index() as usize;
        let jumps = |v: &[Box<Values>]| {
            v.windows(2)
                .filter(|w| (w[1][i] - w[0][i]).abs() > POP)
                .count()
        };
        let n = jumps(&got);
        if jumps(source) == 0 && n > 0 {
            names.push(format!("{} ×{n}", b.info().name));
            total += n;
        }
    }
    (names, total)
}

/// Regression (the IK's pops): the built-in demo motion read by six synthetic trackers, as
/// `fba world`'s tracked avatar does, came back with angle BAPs flipping by more than 0.3 rad
/// from one frame to the next where the source never does — twists and swivels, 165 times in
/// 12 s — because each limb was solved afresh every frame. Each limb now prefers the solution
/// nearest its previous answer; what is left (45) is where the held solution cannot meet the
/// goals within the joint limits (the demo bends knees and elbows backwards past them), and the
/// goals decide. The gentler motion at half amplitude went from 30 pops to 2.
#[test]
fn direct_control_has_no_pops_the_source_lacks() {
    use fba_control::direct::accuracy::frame_values;
    use fba_core::demo::{DemoBody, demo_motion};
    let fps = 25.0;
    let demo = frame_values(&demo_motion(DemoBody::Subset66, 300, fps));
    let (names, total) = pops_the_source_lacks(&demo, fps);
    println!("demo: {total} pops {names:?}");
    assert!(total <= 60, "{total} pops (was 165): {names:?}");
    // At half amplitude (root travel kept) the limbs stay within reach of one family.
    let gentle: Vec<Box<Values>> = demo
        .iter()
        .map(|v| {
            let mut v = v.clone();
            for (i, x) in v.iter_mut().enumerate() {
                if !(181..=186).contains(&i) {
                    *x *= 0.5;
                }
            }
            v
        })
        .collect();
    let (names, total) = pops_the_source_lacks(&gentle, fps);
    println!("half amplitude: {total} pops {names:?}");
    assert!(total <= 4, "{total} pops (was 30): {names:?}");
}
