//! Retargeting BVH onto H-Anim: exactness on every shared clip (BVH → BAP → BVH reproduces every
//! mapped joint's position within 0.01 cm), the T-pose conversion, name maps and map files.

use fba_body::pose::forward_kinematics;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_core::BapId;
use fba_formats::bvh::{Bvh, Channel, Joint, read_bvh, world_positions, write_bvh};
use fba_formats::retarget::{JointMap, RetargetOptions, Side, bap_to_bvh, bvh_to_bap};
use glam::DVec3;
use std::path::PathBuf;

/// The bound of the issue: 0.01 cm.
const BOUND_CM: f64 = 0.01;

fn clips() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh");
    let mut out = Vec::new();
    for sub in ["bandai_namco", "manipnet_hands"] {
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            eprintln!(
                "skipped: {} not found (the shared data is not beside this checkout)",
                dir.join(sub).display()
            );
            continue;
        };
        out.extend(
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "bvh")),
        );
    }
    out.sort();
    out
}

fn options_for(name: &str, src: &Bvh) -> RetargetOptions {
    let mut o = RetargetOptions {
        side: if name.contains("right") {
            Side::Right
        } else {
            Side::Left
        },
        ..Default::default()
    };
    if name.contains("object") {
        // A rigid object track: the root carries it (a map file is the documented way).
        o.map_file = Some(format!("{} HumanoidRoot\n", src.joints[0].name));
    }
    o
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (DVec3::from_array(a) - DVec3::from_array(b)).length()
}

#[test]
fn every_shared_clip_round_trips_within_a_hundredth_of_a_centimetre() {
    for path in clips() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let src = read_bvh(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let r =
            bvh_to_bap(&src, &options_for(&name, &src)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(r.frames.len(), src.num_frames(), "{name}");
        assert!(
            r.report.max_position_error_cm < BOUND_CM,
            "{name}: solver {}",
            r.report.max_position_error_cm
        );
        let unit = r.report.scale;
        let to_cm = unit * 100.0;
        // Unquantised values: world space.
        let exact: Vec<_> = r
            .values
            .iter()
            .map(|v| move |b: BapId| v[b.index() as usize])
            .collect();
        let out = read_bvh(&write_bvh(&bap_to_bvh(&exact, &r.skeleton, r.fps, unit))).unwrap();
        // Integer BAPs (what a .bap file holds): relative to the root, which absorbs the mm
        // rounding of the root translation.
        let ints: Vec<_> = r
            .frames
            .iter()
            .map(|f| move |b: BapId| f.value_or_default(b) as f64)
            .collect();
        let out_int = bap_to_bvh(&ints, &r.skeleton, r.fps, unit);
        let root_src = src.joint_index(&r.report.mapped[0].0).unwrap();
        let (mut worst, mut worst_int) = (0f64, 0f64);
        for f in 0..src.num_frames() {
            let a = world_positions(&src, f);
            let b = world_positions(&out, f);
            let c = world_positions(&out_int, f);
            let root_out = out_int.joint_index(&r.report.mapped[0].1).unwrap();
            for (s, h) in &r.report.mapped {
                let (si, hi) = (src.joint_index(s).unwrap(), out.joint_index(h).unwrap());
                worst = worst.max(dist(a[si], b[hi]) * to_cm);
                let rel_a = DVec3::from_array(a[si]) - DVec3::from_array(a[root_src]);
                let rel_c = DVec3::from_array(c[hi]) - DVec3::from_array(c[root_out]);
                worst_int = worst_int.max((rel_a - rel_c).length() * to_cm);
            }
        }
        eprintln!(
            "{name}: {} frames, worst {worst:.2e} cm (unquantised), {worst_int:.2e} cm (integer BAPs, root-relative)",
            src.num_frames()
        );
        assert!(worst < BOUND_CM, "{name}: {worst} cm");
        assert!(
            worst_int < BOUND_CM,
            "{name}: {worst_int} cm with integer BAPs"
        );
    }
}

/// A Mixamo-style T-pose rig: names with the `mixamorig:` prefix, arms out along ±X.
fn tpose_rig(frames: usize) -> Bvh {
    let spec: &[(&str, Option<&str>, [f64; 3])] = &[
        ("mixamorig:Hips", None, [0.0, 95.0, 0.0]),
        ("mixamorig:Spine", Some("mixamorig:Hips"), [0.0, 10.0, 0.0]),
        (
            "mixamorig:Spine1",
            Some("mixamorig:Spine"),
            [0.0, 12.0, 0.0],
        ),
        (
            "mixamorig:Spine2",
            Some("mixamorig:Spine1"),
            [0.0, 13.0, 0.0],
        ),
        ("mixamorig:Neck", Some("mixamorig:Spine2"), [0.0, 15.0, 0.0]),
        ("mixamorig:Head", Some("mixamorig:Neck"), [0.0, 10.0, 2.0]),
        (
            "mixamorig:LeftShoulder",
            Some("mixamorig:Spine2"),
            [6.0, 11.0, 0.0],
        ),
        (
            "mixamorig:LeftArm",
            Some("mixamorig:LeftShoulder"),
            [12.0, 0.0, 0.0],
        ),
        (
            "mixamorig:LeftForeArm",
            Some("mixamorig:LeftArm"),
            [27.0, 0.0, 0.0],
        ),
        (
            "mixamorig:LeftHand",
            Some("mixamorig:LeftForeArm"),
            [25.0, 0.0, 0.0],
        ),
        (
            "mixamorig:RightShoulder",
            Some("mixamorig:Spine2"),
            [-6.0, 11.0, 0.0],
        ),
        (
            "mixamorig:RightArm",
            Some("mixamorig:RightShoulder"),
            [-12.0, 0.0, 0.0],
        ),
        (
            "mixamorig:RightForeArm",
            Some("mixamorig:RightArm"),
            [-27.0, 0.0, 0.0],
        ),
        (
            "mixamorig:RightHand",
            Some("mixamorig:RightForeArm"),
            [-25.0, 0.0, 0.0],
        ),
        (
            "mixamorig:LeftUpLeg",
            Some("mixamorig:Hips"),
            [9.0, -6.0, 0.0],
        ),
        (
            "mixamorig:LeftLeg",
            Some("mixamorig:LeftUpLeg"),
            [0.0, -42.0, 0.0],
        ),
        (
            "mixamorig:LeftFoot",
            Some("mixamorig:LeftLeg"),
            [0.0, -40.0, 0.0],
        ),
        (
            "mixamorig:LeftToeBase",
            Some("mixamorig:LeftFoot"),
            [0.0, -6.0, 13.0],
        ),
        (
            "mixamorig:RightUpLeg",
            Some("mixamorig:Hips"),
            [-9.0, -6.0, 0.0],
        ),
        (
            "mixamorig:RightLeg",
            Some("mixamorig:RightUpLeg"),
            [0.0, -42.0, 0.0],
        ),
        (
            "mixamorig:RightFoot",
            Some("mixamorig:RightLeg"),
            [0.0, -40.0, 0.0],
        ),
        (
            "mixamorig:RightToeBase",
            Some("mixamorig:RightFoot"),
            [0.0, -6.0, 13.0],
        ),
    ];
    let names: Vec<&str> = spec.iter().map(|s| s.0).collect();
    let joints: Vec<Joint> = spec
        .iter()
        .map(|(n, p, o)| Joint {
            name: n.to_string(),
            parent: p.map(|p| names.iter().position(|x| *x == p).unwrap()),
            offset: *o,
            channels: if p.is_none() {
                vec![
                    Channel::Xposition,
                    Channel::Yposition,
                    Channel::Zposition,
                    Channel::Zrotation,
                    Channel::Xrotation,
                    Channel::Yrotation,
                ]
            } else {
                vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation]
            },
            end_site: None,
        })
        .collect();
    // Depth-first order: the spec above is depth-first already.
    let nch: usize = joints.iter().map(|j| j.channels.len()).sum();
    let mut data = Vec::new();
    for f in 0..frames {
        let t = f as f64 / 30.0;
        for (k, j) in joints.iter().enumerate() {
            for (c, ch) in j.channels.iter().enumerate() {
                let v = if ch.is_position() {
                    j.offset[c] + if c == 2 { 40.0 * t } else { 0.0 }
                } else if f == 0 {
                    0.0
                } else {
                    // Arms and spine swing widely; legs and feet within a human range (the
                    // ankle's two BAPs turn the foot at most about 67° out of the shank's
                    // sagittal plane, see the module docs).
                    let amp = if j.name.contains("Leg")
                        || j.name.contains("Foot")
                        || j.name.contains("Toe")
                    {
                        8.0
                    } else {
                        25.0
                    };
                    amp * ((k as f64 * 0.7 + c as f64 * 1.3) + t * (1.0 + k as f64 * 0.1)).sin()
                };
                data.push(v);
            }
        }
    }
    Bvh {
        joints,
        frame_time: 1.0 / 30.0,
        frames: data,
        num_channels: nch,
    }
}

#[test]
fn tpose_rig_is_converted_to_the_hanim_posture_and_round_trips() {
    let src = tpose_rig(60);
    src.validate().unwrap();
    let r = bvh_to_bap(&src, &RetargetOptions::default()).unwrap();
    assert_eq!(r.report.rig, "Mixamo names");
    assert_eq!(r.report.scale, 0.01, "centimetres recognised");
    assert!(
        r.report.max_position_error_cm < BOUND_CM,
        "{} at {}",
        r.report.max_position_error_cm,
        r.report.worst_joint
    );
    assert!(
        r.report
            .mapped
            .iter()
            .any(|(s, h)| s == "mixamorig:Spine2" && h == "vt5")
    );
    // Frame 0 is the rig's T-pose: played on the *default* body, the arms are out sideways.
    let pose = forward_kinematics(&Skeleton::hanim(), &r.frames[0]);
    let at = |j: &str| pose.position[joint_index(j).unwrap()];
    for (side, sign) in [("l", 1.0), ("r", -1.0)] {
        let (sh, wr) = (
            at(&format!("{side}_shoulder")),
            at(&format!("{side}_wrist")),
        );
        assert!(
            (wr.y - sh.y).abs() < 0.05,
            "{side} wrist level with the shoulder: {sh} {wr}"
        );
        assert!(
            (wr.x - sh.x) * sign > 0.45,
            "{side} arm out sideways: {sh} {wr}"
        );
    }
    // The BDP built from the rig stands in the H-Anim posture: arms down.
    let bdp = r.bdp.skeleton();
    let (sh, wr) = (
        bdp.centre(joint_index("l_shoulder").unwrap()),
        bdp.centre(joint_index("l_wrist").unwrap()),
    );
    assert!(sh.y - wr.y > 0.45, "BDP arm hangs down: {sh} {wr}");
    // And the round trip on that BDP reproduces the source.
    let vals: Vec<_> = r
        .values
        .iter()
        .map(|v| move |b: BapId| v[b.index() as usize])
        .collect();
    let out = bap_to_bvh(&vals, &r.skeleton, r.fps, 0.01);
    for f in 0..60 {
        let (a, b) = (world_positions(&src, f), world_positions(&out, f));
        for (s, h) in &r.report.mapped {
            let d = dist(
                a[src.joint_index(s).unwrap()],
                b[out.joint_index(h).unwrap()],
            );
            assert!(d < 1e-4, "frame {f}: {s} off by {d} cm");
        }
    }
}

#[test]
fn map_files_override_and_errors_name_the_line() {
    let src = tpose_rig(2);
    let mut m = JointMap::auto(&src, Side::Left).unwrap();
    let n = m.pairs.len();
    m.apply_file(&src, "# comment\nmixamorig:Head -\n").unwrap();
    assert_eq!(m.pairs.len(), n - 1);
    let e = m
        .clone()
        .apply_file(&src, "mixamorig:Head\n")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "map file line 1: expected `SOURCE HANIM` or `SOURCE -`, found \"mixamorig:Head\""
    );
    let e = m
        .clone()
        .apply_file(&src, "\nNoSuch l_knee\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("map file line 2: the BVH has no joint"),
        "{e}"
    );
    let e = m
        .clone()
        .apply_file(&src, "mixamorig:Head l_kne\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not an H-Anim joint name"), "{e}");
    // A map that breaks the hierarchy is refused with a reason.
    let e = m
        .clone()
        .apply_file(&src, "mixamorig:LeftHand l_hip\n")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("joint map:"), "{e}");
    // Unknown rigs need a map.
    let mut lone = tpose_rig(1);
    for j in &mut lone.joints {
        j.name = format!("bone{}", j.name.len() + j.offset.len());
    }
    let names: Vec<String> = (0..lone.joints.len()).map(|i| format!("b{i}")).collect();
    for (j, n) in lone.joints.iter_mut().zip(&names) {
        j.name = n.clone();
    }
    let e = bvh_to_bap(&lone, &RetargetOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("no joint of this skeleton maps onto H-Anim"),
        "{e}"
    );
}

/// A knee bent the natural way (shin backward) retargets to a knee flexion with the hip's
/// twist near zero, not to a twisted thigh with the knee bent the other way.
#[test]
fn natural_knee_bend_keeps_the_thigh_untwisted() {
    let mut src = tpose_rig(2);
    let nch = src.num_channels;
    let knee = src.joint_index("mixamorig:LeftLeg").unwrap();
    let off = src.channel_offset(knee);
    // Frame 1: every rotation zero but the left knee, 40° about +X (shin backward).
    for v in &mut src.frames[nch..] {
        *v = 0.0;
    }
    for (j, joint) in src.joints.iter().enumerate() {
        let o = src.channel_offset(j);
        for (c, ch) in joint.channels.iter().enumerate() {
            if ch.is_position() {
                src.frames[nch + o + c] = joint.offset[c];
            }
        }
    }
    src.frames[nch + off + 1] = 40.0; // Zrotation Xrotation Yrotation: the X channel
    let r = bvh_to_bap(&src, &RetargetOptions::default()).unwrap();
    let f = &r.frames[1];
    let get = |n: &str| f.get(BapId::from_name(n).unwrap()).unwrap() as f64 * 1e-5_f64.to_degrees();
    assert!(
        get("l_hip_twisting").abs() < 5.0,
        "hip twist {}",
        get("l_hip_twisting")
    );
    // BAPs are relative to the H-Anim default posture, whose knee is already bent a little.
    let h = Skeleton::hanim();
    let (hip, knee, ankle) = ["l_hip", "l_knee", "l_ankle"]
        .map(|n| h.centre(joint_index(n).unwrap()))
        .into();
    let default_bend = (knee - hip).angle_between(ankle - knee).to_degrees();
    assert!(
        (get("l_knee_flexion").abs() - (40.0 - default_bend)).abs() < 1.0,
        "knee {} (default bend {default_bend})",
        get("l_knee_flexion")
    );
    // On the default body the shin goes backward.
    let pose = forward_kinematics(&Skeleton::hanim(), f);
    let shin = pose.position[joint_index("l_ankle").unwrap()]
        - pose.position[joint_index("l_knee").unwrap()];
    let thigh = pose.position[joint_index("l_knee").unwrap()]
        - pose.position[joint_index("l_hip").unwrap()];
    assert!(
        shin.z - thigh.z * shin.length() / thigh.length() < -0.1,
        "shin backward: {shin} thigh {thigh}"
    );
}

/// Generic / CMU-BVH names (`LeftUpLeg`, …) and ASF names (`lfemur`, …) map like Mixamo's.
#[test]
fn generic_and_asf_names_map_every_joint() {
    let asf = [
        ("Hips", "root"),
        ("Spine", "lowerback"),
        ("Spine1", "upperback"),
        ("Spine2", "thorax"),
        ("Neck", "lowerneck"),
        ("Head", "head"),
        ("LeftShoulder", "lclavicle"),
        ("LeftArm", "lhumerus"),
        ("LeftForeArm", "lradius"),
        ("LeftHand", "lwrist"),
        ("RightShoulder", "rclavicle"),
        ("RightArm", "rhumerus"),
        ("RightForeArm", "rradius"),
        ("RightHand", "rwrist"),
        ("LeftUpLeg", "lfemur"),
        ("LeftLeg", "ltibia"),
        ("LeftFoot", "lfoot"),
        ("LeftToeBase", "ltoes"),
        ("RightUpLeg", "rfemur"),
        ("RightLeg", "rtibia"),
        ("RightFoot", "rfoot"),
        ("RightToeBase", "rtoes"),
    ];
    for use_asf in [false, true] {
        let mut src = tpose_rig(20);
        for j in &mut src.joints {
            let generic = j.name.trim_start_matches("mixamorig:").to_string();
            j.name = if use_asf {
                asf.iter()
                    .find(|(g, _)| *g == generic)
                    .unwrap()
                    .1
                    .to_string()
            } else {
                generic
            };
        }
        let r = bvh_to_bap(&src, &RetargetOptions::default()).unwrap();
        assert_eq!(
            r.report.mapped.len(),
            22,
            "{:?} unmapped {:?}",
            r.report.rig,
            r.report.unmapped_source
        );
        assert!(
            r.report.max_position_error_cm < BOUND_CM,
            "{}",
            r.report.max_position_error_cm
        );
        if use_asf {
            assert_eq!(r.report.rig, "CMU/ASF names");
        }
    }
}
