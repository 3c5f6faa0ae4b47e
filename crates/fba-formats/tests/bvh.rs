//! The BVH reader and writer (`fba_formats::bvh`): every shared clip (`shared/data/bvh`, see
//! its README) reads with the README's counts, survives write → read bit for bit, and gives a
//! sane skeleton under forward kinematics; bad input of every kind is refused with a line
//! number and never panics (cut points, targeted damage, proptest mutations).

use std::path::{Path, PathBuf};

use fba_formats::bvh::fk::PositionChannels;
use fba_formats::bvh::{
    Bvh, BvhError, BvhLimits, Channel, Joint, LimitKind, SyntaxError, end_site_positions, read_bvh,
    read_bvh_from, read_bvh_from_with_limits, read_bvh_with_limits, world_positions,
    world_positions_with, write_bvh, write_bvh_to,
};
use proptest::prelude::*;

/// `/work/shared/data/bvh`, relative to this crate.
fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh")
}

/// README table: file, frames, joints (ROOT + JOINT), channels, fps.
const EXPECTED: &[(&str, usize, usize, usize, f64)] = &[
    (
        "bandai_namco/dataset-1_walk_normal_001.bvh",
        195,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_walk_happy_001.bvh",
        213,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_walk_tired_001.bvh",
        247,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_walk_old_001.bvh",
        285,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_run_normal_001.bvh",
        24,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_run_active_001.bvh",
        72,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_dash_normal_001.bvh",
        20,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_walk-back_normal_001.bvh",
        31,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_walk-left_normal_001.bvh",
        135,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_dance-short_normal_001.bvh",
        1901,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_bow_normal_001.bvh",
        138,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_bye_normal_001.bvh",
        111,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_byebye_normal_001.bvh",
        121,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_guide_normal_001.bvh",
        86,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_call_normal_001.bvh",
        171,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_respond_normal_001.bvh",
        106,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_kick_normal_001.bvh",
        358,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_punch_normal_001.bvh",
        224,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-1_slash_normal_001.bvh",
        402,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_walk_normal_001.bvh",
        273,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_walk_elderly_001.bvh",
        414,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_walk-turn-left_normal_001.bvh",
        102,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_run_normal_001.bvh",
        68,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_wave-both-hands_normal_001.bvh",
        201,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_wave-right-hand_exhausted_001.bvh",
        208,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_raise-up-both-hands_normal_001.bvh",
        51,
        22,
        132,
        30.0,
    ),
    (
        "bandai_namco/dataset-2_raise-up-left-hand_feminine_001.bvh",
        48,
        22,
        132,
        30.0,
    ),
    ("manipnet_hands/cup1_leftHand.bvh", 4000, 17, 54, 120.0),
    ("manipnet_hands/cup1_rightHand.bvh", 4000, 17, 54, 120.0),
    ("manipnet_hands/mug1_leftHand.bvh", 4000, 17, 54, 120.0),
    ("manipnet_hands/mug1_rightHand.bvh", 4000, 17, 54, 120.0),
    ("manipnet_hands/cube_med2_leftHand.bvh", 4611, 17, 54, 120.0),
    (
        "manipnet_hands/cube_med2_rightHand.bvh",
        4611,
        17,
        54,
        120.0,
    ),
    ("manipnet_hands/cup1_object_cup1.bvh", 4000, 1, 6, 120.0),
    ("manipnet_hands/mug1_object_mug1.bvh", 4000, 1, 6, 120.0),
];

/// The text of a shared file, or `None` with the reason on stderr.
fn shared(rel: &str) -> Option<String> {
    let p = data_dir().join(rel);
    match std::fs::read_to_string(&p) {
        Ok(s) => Some(s),
        Err(e) => {
            eprintln!("skipping {rel}: cannot read {}: {e}", p.display());
            None
        }
    }
}

/// Every shared file that is present, read.
fn all_shared() -> Vec<(&'static str, Bvh)> {
    EXPECTED
        .iter()
        .filter_map(|(rel, ..)| {
            let t = shared(rel)?;
            Some((*rel, read_bvh(&t).unwrap_or_else(|e| panic!("{rel}: {e}"))))
        })
        .collect()
}

/// Whether `a` and `b` hold the same data with every number bit-identical.
fn same_bits(a: &Bvh, b: &Bvh) -> bool {
    let v3 = |x: &[f64; 3], y: &[f64; 3]| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
    a.num_channels == b.num_channels
        && a.frame_time.to_bits() == b.frame_time.to_bits()
        && a.joints.len() == b.joints.len()
        && a.joints.iter().zip(&b.joints).all(|(x, y)| {
            x.name == y.name
                && x.parent == y.parent
                && x.channels == y.channels
                && v3(&x.offset, &y.offset)
                && match (&x.end_site, &y.end_site) {
                    (None, None) => true,
                    (Some(p), Some(q)) => v3(p, q),
                    _ => false,
                }
        })
        && a.frames.len() == b.frames.len()
        && a.frames
            .iter()
            .zip(&b.frames)
            .all(|(p, q)| p.to_bits() == q.to_bits())
}

/// A small file; line numbers matter to the error tests below.
const SMALL: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.04
0 90 0 0 0 0 0 0 0
1 90 0 90 0 0 0 0 0
";

fn small() -> Bvh {
    read_bvh(SMALL).expect("SMALL reads")
}

/// The error of reading `text`, which must fail.
fn err(text: &str) -> BvhError {
    match read_bvh(text) {
        Ok(b) => panic!(
            "read {} joints, {} frames; expected an error",
            b.joints.len(),
            b.num_frames()
        ),
        Err(e) => e,
    }
}

/// `text` with `from` (which must occur) replaced by `to`, once.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} not in the text");
    text.replacen(from, to, 1)
}

// ---------------------------------------------------------------------------------------------
// The shared clips.

#[test]
fn every_shared_file_reads_with_the_readme_counts() {
    let dir = data_dir();
    if !dir.is_dir() {
        eprintln!("skipping: {} is absent", dir.display());
        return;
    }
    // The table lists every file there is.
    let mut on_disk = Vec::new();
    for sub in ["bandai_namco", "manipnet_hands"] {
        for e in std::fs::read_dir(dir.join(sub))
            .into_iter()
            .flatten()
            .flatten()
        {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.ends_with(".bvh") {
                on_disk.push(format!("{sub}/{name}"));
            }
        }
    }
    on_disk.sort();
    let mut listed: Vec<String> = EXPECTED.iter().map(|e| e.0.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed);

    for &(rel, frames, joints, channels, fps) in EXPECTED {
        let Some(text) = shared(rel) else { continue };
        let b = read_bvh(&text).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!(b.num_frames(), frames, "{rel}");
        assert_eq!(b.joints.len(), joints, "{rel}");
        assert_eq!(b.num_channels, channels, "{rel}");
        assert_eq!(b.frames.len(), frames * channels, "{rel}");
        assert!((b.fps() - fps).abs() < 1e-3, "{rel}: {} fps", b.fps());
        assert!(b.validate().is_ok(), "{rel}");
        // The reader on bytes agrees with the reader on text.
        let from = read_bvh_from(text.as_bytes()).unwrap();
        assert!(same_bits(&b, &from), "{rel}");
    }
}

#[test]
fn shared_rigs_as_the_readme_describes_them() {
    for (rel, b) in all_shared() {
        if rel.starts_with("bandai_namco/") {
            // Six channels on every joint, "Xposition Yposition Zposition Zrotation Xrotation Yrotation".
            use Channel::*;
            let order = [
                Xposition, Yposition, Zposition, Zrotation, Xrotation, Yrotation,
            ];
            assert!(b.joints.iter().all(|j| j.channels == order), "{rel}");
            assert_eq!(b.joints[0].name, "joint_Root");
            assert_eq!(b.joint_index("Head"), Some(5), "{rel}");
            assert_eq!(b.channel_offset(5), 30);
            // Five chains end in an End Site: head, two hands, two toes.
            assert_eq!(b.joints.iter().filter(|j| j.end_site.is_some()).count(), 5);
        } else if rel.contains("Hand") {
            assert_eq!(b.joints[0].name, "WRIST");
            assert_eq!(b.joints[0].channels.len(), 6);
            assert!(b.joints[1..].iter().all(|j| j.channels.len() == 3), "{rel}");
            // Euler angles that wrap: some rotation channel spans more than 300 degrees.
            let span = (0..b.num_channels)
                .map(|c| {
                    let col = (0..b.num_frames()).map(|f| b.frame(f)[c]);
                    let (lo, hi) = col.fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
                    hi - lo
                })
                .fold(0.0, f64::max);
            assert!(span > 300.0, "{rel}: widest channel range {span}");
        } else {
            assert_eq!(b.joints.len(), 1);
            assert!(b.joints[0].end_site.is_some());
        }
    }
}

#[test]
fn shared_files_round_trip_bit_identical() {
    for (rel, b) in all_shared() {
        let text = write_bvh(&b);
        let back = read_bvh(&text).unwrap_or_else(|e| panic!("{rel}: written text: {e}"));
        assert!(same_bits(&b, &back), "{rel}: write → read changed the data");
        assert_eq!(back, b);
        // Writing is stable, and the streaming writer writes the same text.
        assert_eq!(write_bvh(&back), text, "{rel}");
        let mut streamed = Vec::new();
        write_bvh_to(&mut streamed, &b).unwrap();
        assert_eq!(streamed, text.as_bytes(), "{rel}");
    }
}

#[test]
fn bandai_skeleton_is_upright_and_in_centimetres() {
    for (rel, b) in all_shared() {
        if !rel.starts_with("bandai_namco/") {
            continue;
        }
        let j = |n: &str| b.joint_index(n).unwrap();
        for f in 0..b.num_frames() {
            let p = world_positions(&b, f);
            let (head, hips) = (p[j("Head")], p[j("Hips")]);
            let (foot_l, foot_r) = (p[j("Foot_L")], p[j("Foot_R")]);
            // Y is up and lengths are centimetres: in the first frame the actor stands, the
            // head (its base) 1.2–1.6 m up and 0.7 m or more above both ankles, the hips at
            // 0.75–1.05 m.
            if f == 0 {
                assert!((120.0..160.0).contains(&head[1]), "{rel}: head at {head:?}");
                assert!(head[1] > foot_l[1].max(foot_r[1]) + 70.0, "{rel}");
                assert!((75.0..105.0).contains(&hips[1]), "{rel}: hips at {hips:?}");
            }
            // In every frame one ankle is near the floor (no clip has both feet 40 cm up).
            assert!(foot_l[1].min(foot_r[1]) < 40.0, "{rel} frame {f}");
            // End Sites sit at their offset's distance from their joint.
            let ends = end_site_positions(&b, f);
            for (i, joint) in b.joints.iter().enumerate() {
                match (joint.end_site, ends[i]) {
                    (None, None) => {}
                    (Some(off), Some(at)) => assert!((dist(at, p[i]) - len(off)).abs() < 1e-9),
                    _ => panic!("{rel}: End Site of {}", joint.name),
                }
            }
        }
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn len(v: [f64; 3]) -> f64 {
    dist(v, [0.0; 3])
}

/// The two readings of position channels: they agree wherever only a root with a zero offset
/// carries them (ManipNet), but not on Bandai Namco, whose hips' position channels hold the
/// pelvis height (86 cm) where the offset says 94 cm. There only replacing keeps every bone
/// rigid at its offset's length; adding puts the hips at 180 cm and doubles every bone.
#[test]
fn position_channel_conventions() {
    for (rel, b) in all_shared() {
        for f in (0..b.num_frames()).step_by(97) {
            let replace = world_positions_with(&b, f, PositionChannels::ReplaceOffset);
            let add = world_positions_with(&b, f, PositionChannels::AddToOffset);
            if rel.starts_with("manipnet_hands/") {
                assert!(b.joints[0].offset == [0.0; 3]);
                assert!(
                    b.joints[1..]
                        .iter()
                        .all(|j| j.channels.iter().all(|c| c.is_rotation()))
                );
                assert_eq!(replace, add, "{rel} frame {f}");
                continue;
            }
            let hips = b.joint_index("Hips").unwrap();
            for (i, j) in b.joints.iter().enumerate().skip(1) {
                let o = b.channel_offset(i);
                let pos = [b.frame(f)[o], b.frame(f)[o + 1], b.frame(f)[o + 2]];
                let bone = dist(replace[i], replace[j.parent.unwrap()]);
                // Replacing: the bone is as long as the position channels say …
                assert!((bone - len(pos)).abs() < 1e-9, "{rel} {}", j.name);
                if i != hips {
                    // … which are the offset, to 1e-3 cm, on every joint but the hips.
                    assert!(
                        (len(pos) - len(j.offset)).abs() < 1e-3,
                        "{rel} {} frame {f}",
                        j.name
                    );
                    // Adding doubles the bone.
                    let added = dist(add[i], add[j.parent.unwrap()]);
                    assert!(
                        (added - 2.0 * len(j.offset)).abs() < 2e-3,
                        "{rel} {}",
                        j.name
                    );
                }
            }
            // The hips differ by their offset (94 cm, turned by the root).
            let gap = dist(add[hips], replace[hips]);
            assert!(
                (gap - len(b.joints[hips].offset)).abs() < 1e-9,
                "{rel} frame {f}"
            );
            assert!(gap > 90.0, "{rel} frame {f}");
        }
    }
}

#[test]
fn fk_of_the_small_file() {
    let b = small();
    let p = world_positions(&b, 0);
    assert_eq!(p[0], [0.0, 90.0, 0.0]);
    assert_eq!(p[1], [0.0, 100.0, 0.0]);
    assert_eq!(
        end_site_positions(&b, 0),
        vec![None, Some([0.0, 105.0, 0.0])]
    );
    // Frame 1: the root at x = 1, turned 90° about Z: +Y goes to -X.
    let p = world_positions(&b, 1);
    let e = end_site_positions(&b, 1)[1].unwrap();
    let near = |a: [f64; 3], b: [f64; 3]| dist(a, b) < 1e-12;
    assert!(near(p[1], [-9.0, 90.0, 0.0]), "{:?}", p[1]);
    assert!(near(e, [-14.0, 90.0, 0.0]), "{e:?}");
}

#[test]
fn fk_rotation_order_follows_the_channel_list() {
    // The same two angles listed in two orders give different poses: Rz·Rx vs Rx·Rz.
    let text = |order: &str| {
        format!(
            "HIERARCHY ROOT r {{ OFFSET 0 0 0 CHANNELS 2 {order} JOINT c {{ OFFSET 0 1 0 CHANNELS 0 }} }}
             MOTION Frames: 1 Frame Time: 1\n90 90\n"
        )
    };
    let zx = read_bvh(&text("Zrotation Xrotation")).unwrap();
    let xz = read_bvh(&text("Xrotation Zrotation")).unwrap();
    let near = |a: [f64; 3], b: [f64; 3]| dist(a, b) < 1e-12;
    // Rz(90)·Rx(90)·(0,1,0) = Rz(90)·(0,0,1) = (0,0,1).
    assert!(near(world_positions(&zx, 0)[1], [0.0, 0.0, 1.0]));
    // Rx(90)·Rz(90)·(0,1,0) = Rx(90)·(-1,0,0) = (-1,0,0).
    assert!(near(world_positions(&xz, 0)[1], [-1.0, 0.0, 0.0]));
}

#[test]
fn fk_position_channels_on_a_child_replace_its_offset() {
    let b = read_bvh(
        "HIERARCHY ROOT r { OFFSET 5 5 5 CHANNELS 1 Yrotation
         JOINT c { OFFSET 100 100 100 CHANNELS 2 Zposition Xposition } }
         MOTION Frames: 1 Frame Time: 1
         0 3 4",
    )
    .unwrap();
    // The root has no position channels: it sits at its offset. The child's x and z come
    // from its channels (z = 3, x = 4), its y from the offset.
    assert_eq!(
        world_positions(&b, 0),
        vec![[5.0, 5.0, 5.0], [9.0, 105.0, 8.0]]
    );
    let added = world_positions_with(&b, 0, PositionChannels::AddToOffset);
    assert_eq!(added[1], [109.0, 105.0, 108.0]);
}

// ---------------------------------------------------------------------------------------------
// What the reader accepts.

#[test]
fn small_file_contents() {
    let b = small();
    assert_eq!(b.joints.len(), 2);
    assert_eq!(
        b.joints[1],
        Joint {
            name: "Chest".into(),
            parent: Some(0),
            offset: [0.0, 10.0, 0.0],
            channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
            end_site: Some([0.0, 5.0, 0.0]),
        }
    );
    assert_eq!((b.num_channels, b.num_frames(), b.frame_time), (9, 2, 0.04));
    assert_eq!(b.frame(1), &[1.0, 90.0, 0.0, 90.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(b.channel_offset(1), 6);
    assert_eq!(b.joint_index("Chest"), Some(1));
    assert_eq!(b.joint_index("chest"), None);
}

#[test]
fn whitespace_line_breaks_case_and_glued_keywords_do_not_matter() {
    let want = small();
    let variants = [
        SMALL.replace('\n', "\r\n"),
        SMALL.replace('\t', "    "),
        SMALL.replace('\n', " \t \n\n"),
        // Every token on its own line, values included (frames wrap over lines).
        SMALL.split_whitespace().collect::<Vec<_>>().join("\n"),
        // Everything on one line up to the values.
        SMALL.replacen("\n", " ", 17),
        SMALL
            .replace("HIERARCHY", "hierarchy")
            .replace("JOINT", "Joint")
            .replace("End Site", "end\nsite")
            .replace("Xposition", "XPOSITION")
            .replace("MOTION", "Motion"),
        SMALL
            .replace("Frames: 2", "Frames:2")
            .replace("Time: 0.04", "Time:0.04"),
        SMALL
            .replace("ROOT Hips\n{", "ROOT Hips{")
            .replace("0 5 0\n\t\t}\n\t}\n}", "0 5 0}}}"),
        format!("\u{feff}{SMALL}"),
        SMALL.trim_end().to_string(),
        SMALL.replace("0 90 0 0 0 0", "0.0 9e1 -0 0e0 .0 0."),
    ];
    for (i, t) in variants.iter().enumerate() {
        let b = read_bvh(t).unwrap_or_else(|e| panic!("variant {i}: {e}\n{t}"));
        assert_eq!(b, want, "variant {i}");
    }
}

#[test]
fn frames_may_wrap_over_lines() {
    let wrapped = edit(
        SMALL,
        "0 90 0 0 0 0 0 0 0\n1 90 0",
        "0 90 0 0\n0 0 0 0 0 1\n90 0",
    );
    assert_eq!(read_bvh(&wrapped).unwrap(), small());
    // A shortfall is reported at the end, quoting the first line.
    let e = err(&edit(&wrapped, "90 0 0 0 0 0\n", "90 0 0 0 0\n"));
    assert_eq!(
        e.to_string(),
        "line 21: input ends in frame 1 after 8 of its 9 values (Frames: 2); the first frame \
         line, line 19, holds 4 of 9 values, so frames were read as wrapping over lines"
    );
}

#[test]
fn zero_frames_and_joints_without_channels() {
    let b = read_bvh(
        &SMALL
            .replace("Frames: 2", "Frames: 0")
            .replace("0 90 0 0 0 0 0 0 0\n1 90 0 90 0 0 0 0 0\n", ""),
    )
    .unwrap();
    assert_eq!((b.num_frames(), b.frames.len()), (0, 0));
    assert_eq!(read_bvh(&write_bvh(&b)).unwrap(), b);

    let none = "HIERARCHY ROOT a { OFFSET 1 2 3 CHANNELS 0 JOINT b { OFFSET 0 1 0 } } \
                MOTION Frames: 0 Frame Time: 0.5";
    let b = read_bvh(none).unwrap();
    assert_eq!(
        (b.num_channels, b.num_frames(), b.joints[1].channels.len()),
        (0, 0, 0)
    );
    assert_eq!(read_bvh(&write_bvh(&b)).unwrap(), b);
    let e = err(&none.replace("Frames: 0", "Frames: 3"));
    assert_eq!(
        e.to_string(),
        "line 1: Frames: 3 but the hierarchy declares no channels"
    );
}

#[test]
fn writer_layout() {
    let text = write_bvh(&small());
    assert_eq!(text, SMALL);
    let mut b = small();
    b.frames[0] = 1.87007e-6;
    b.frames[1] = -0.0;
    b.frames[2] = 1e300;
    b.frames[3] = 5e-324;
    b.frame_time = 1.0 / 120.0;
    let text = write_bvh(&b);
    assert!(
        text.contains("\nFrame Time: 0.008333333333333333\n1.87007e-6 -0 1e300 5e-324 0 "),
        "{text}"
    );
    assert!(same_bits(&read_bvh(&text).unwrap(), &b));
}

// ---------------------------------------------------------------------------------------------
// What the reader refuses.

#[test]
fn bad_input_is_refused_with_its_line() {
    let cases: Vec<(String, &str)> = vec![
        (
            edit(SMALL, "CHANNELS 3", "CHANNELS 7"),
            "line 9: absurd channel count 7 (a joint has at most 6 channels)",
        ),
        (
            edit(
                SMALL,
                "CHANNELS 3",
                "CHANNELS 123456789012345678901234567890",
            ),
            "line 9: absurd channel count 18446744073709551615 (a joint has at most 6 channels)",
        ),
        (
            edit(SMALL, "CHANNELS 3", "CHANNELS -3"),
            "line 9: channel count \"-3\" is not a non-negative integer",
        ),
        (
            edit(
                SMALL,
                "Xrotation Yrotation\n\t\tEnd",
                "Xrotation Wrotation\n\t\tEnd",
            ),
            "line 9: unknown channel name \"Wrotation\" (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)",
        ),
        (
            edit(SMALL, "CHANNELS 3", "CHANNELS 4"),
            "line 10: expected a channel name (the CHANNELS count is larger than the names listed), found \"End\"",
        ),
        (
            edit(
                SMALL,
                "Zrotation Xrotation Yrotation\n\t\tEnd",
                "Zrotation Xrotation Zrotation\n\t\tEnd",
            ),
            "line 9: joint \"Chest\" lists channel Zrotation twice",
        ),
        (
            edit(SMALL, "1 90 0 90", "1 90 0 NaN"),
            "line 20: frame value \"NaN\" is not finite",
        ),
        (
            edit(SMALL, "1 90 0 90", "1 90 0 -inf"),
            "line 20: frame value \"-inf\" is not finite",
        ),
        (
            edit(SMALL, "1 90 0 90", "1 90 0 1e400"),
            "line 20: frame value \"1e400\" is not finite",
        ),
        (
            edit(SMALL, "1 90 0 90", "1 90 0 9O"),
            "line 20: frame value \"9O\" is not a number",
        ),
        (
            edit(SMALL, "OFFSET 0 10 0", "OFFSET 0 nan 0"),
            "line 8: OFFSET value \"nan\" is not finite",
        ),
        (
            edit(SMALL, "OFFSET 0 10 0", "OFFSET 0 10"),
            "line 9: OFFSET value \"CHANNELS\" is not a number",
        ),
        (
            edit(
                SMALL,
                "}\nMOTION",
                "}\nROOT Other\n{\n\tOFFSET 0 0 0\n}\nMOTION",
            ),
            "line 16: a second ROOT: files with several skeletons are not supported",
        ),
        (
            edit(SMALL, "\t\t}\n\t}\n}", "\t\t}\n}"),
            "line 15: joint \"Hips\" opened with `{` at line 3 is not closed before MOTION (missing `}`)",
        ),
        (
            SMALL[..SMALL.find("\t}\n}").unwrap()].to_string(),
            "line 13: joint \"Chest\" opened with `{` at line 7 is not closed before the end of input (missing `}`)",
        ),
        (
            edit(SMALL, "JOINT Chest\n\t{", "JOINT Chest\n"),
            "line 8: expected `{` after the joint name, found \"OFFSET\"",
        ),
        (
            edit(SMALL, "}\nMOTION", "}\n}\nMOTION"),
            "line 16: expected `MOTION` after the hierarchy, found \"}\"",
        ),
        (
            edit(SMALL, "\t\tEnd Site", "\t\tEnd Sight"),
            "line 10: expected `Site` after `End`, found \"Sight\"",
        ),
        (
            edit(SMALL, "ROOT Hips\n{", "ROOT\n{"),
            "line 3: expected a joint name, found \"{\"",
        ),
        (
            edit(SMALL, "JOINT Chest", "JOINT Hips"),
            "line 6: duplicate joint name \"Hips\" (first at line 2)",
        ),
        (
            edit(SMALL, "\t\tOFFSET 0 10 0\n", ""),
            "line 13: joint \"Chest\" has no OFFSET",
        ),
        (
            edit(
                SMALL,
                "\t\tOFFSET 0 10 0\n",
                "\t\tOFFSET 0 10 0\n\t\tOFFSET 0 1 0\n",
            ),
            "line 9: joint \"Chest\" has a second OFFSET",
        ),
        (
            edit(SMALL, "\t}\n}", "\t\tEnd Site { OFFSET 1 1 1 }\n\t}\n}"),
            "line 14: joint \"Chest\" has a second End Site",
        ),
        (
            edit(SMALL, "\tJOINT", "\tBONE"),
            "line 6: expected `OFFSET`, `CHANNELS`, `JOINT`, `End Site` or `}`, found \"BONE\"",
        ),
        (
            edit(SMALL, "HIERARCHY", "HIERARCHIE"),
            "line 1: expected `HIERARCHY`, found \"HIERARCHIE\"",
        ),
        (
            String::new(),
            "line 1: unexpected end of input: expected `HIERARCHY`",
        ),
        (
            edit(SMALL, "Frames: 2", "Frames: 2.5"),
            "line 17: frame count \"2.5\" is not a non-negative integer",
        ),
        (
            edit(SMALL, "Frames: 2", "Frames: -2"),
            "line 17: frame count \"-2\" is not a non-negative integer",
        ),
        (
            edit(SMALL, "Frames: 2", "Frames: 10000001"),
            "line 17: Frames: 10000001 is more than 10000000 frames",
        ),
        (
            edit(SMALL, "Frames: 2", "Frames: 99999999999999999999999999"),
            "line 17: Frames: 18446744073709551615 is more than 10000000 frames",
        ),
        (
            edit(SMALL, "Frames: 2", "Frames: 9999999"),
            "line 20: input ends in frame 2 after 0 of its 9 values (Frames: 9999999)",
        ),
        (
            edit(SMALL, "Frames: 2", "Frames: 9999999").replace("Frames", "\nFrames"),
            "line 21: input ends in frame 2 after 0 of its 9 values (Frames: 9999999)",
        ),
        (
            edit(SMALL, "Frames: 2", "Frames 2"),
            "line 17: expected `Frames:`, found \"Frames\"",
        ),
        (
            edit(SMALL, "Frame Time: 0.04", "Frame Time: 0"),
            "line 18: frame time \"0\" is not positive",
        ),
        (
            edit(SMALL, "Frame Time: 0.04", "Frame Time: -0.04"),
            "line 18: frame time \"-0.04\" is not positive",
        ),
        (
            edit(SMALL, "Frame Time: 0.04", "Frame Time: inf"),
            "line 18: Frame Time \"inf\" is not finite",
        ),
        (
            edit(SMALL, "Frame Time: 0.04", "FrameTime: 0.04"),
            "line 18: expected `Frame Time:`, found \"FrameTime:\"",
        ),
        (
            edit(SMALL, "1 90 0 90 0 0 0 0 0", "1 90 0 90 0 0 0 0"),
            "line 20: frame 1 has 8 values (expected 9, one per channel)",
        ),
        (
            edit(SMALL, "0 90 0 0 0 0 0 0 0", "0 90 0 0 0 0 0 0 0 0"),
            "line 19: frame 0 has 10 values (expected 9, one per channel)",
        ),
        (
            format!("{SMALL}2 90 0 90 0 0 0 0 0\n"),
            "line 21: text after the last of Frames: 2 frames of 9 values",
        ),
        (
            format!("{SMALL}\n\nHIERARCHY\n"),
            "line 23: text after the last of Frames: 2 frames of 9 values",
        ),
        (
            edit(SMALL, "1 90 0 90 0 0 0 0 0\n", ""),
            "line 19: input ends in frame 1 after 0 of its 9 values (Frames: 2)",
        ),
        (
            SMALL[..SMALL.find("MOTION").unwrap()].to_string(),
            "line 15: unexpected end of input: expected `MOTION`",
        ),
    ];
    for (text, want) in &cases {
        let e = err(text);
        assert_eq!(&e.to_string(), want, "\n{text}");
        assert!(e.line().is_some());
    }
}

#[test]
fn limits() {
    let limits = |f: fn(&mut BvhLimits)| {
        let mut l = BvhLimits::default();
        f(&mut l);
        l
    };
    let e = read_bvh_with_limits(SMALL, &limits(|l| l.max_joints = 1)).unwrap_err();
    assert_eq!(e.to_string(), "line 6: more than 1 joints");
    assert_eq!(e.limit(), Some(LimitKind::Joints(1)));
    let e = read_bvh_with_limits(SMALL, &limits(|l| l.max_frames = 1)).unwrap_err();
    assert_eq!(e.to_string(), "line 17: Frames: 2 is more than 1 frames");
    let e = read_bvh_with_limits(SMALL, &limits(|l| l.max_values = 17)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "line 17: Frames: 2 × 9 channels is more than 17 values"
    );
    assert!(read_bvh_with_limits(SMALL, &limits(|l| l.max_values = 18)).is_ok());
    let e = read_bvh_with_limits(SMALL, &limits(|l| l.max_input_bytes = 20)).unwrap_err();
    assert_eq!(e.to_string(), "line 3: input is longer than 20 bytes");
    let e = read_bvh_from_with_limits(SMALL.as_bytes(), &limits(|l| l.max_input_bytes = 20))
        .unwrap_err();
    assert_eq!(e.to_string(), "line 3: input is longer than 20 bytes");
    let exact = limits(|l| l.max_input_bytes = SMALL.len() as u64);
    assert!(read_bvh_from_with_limits(SMALL.as_bytes(), &exact).is_ok());

    // The default joint limit: 1024 joints read, 1025 do not.
    let chain = |n: usize| {
        let mut s = String::from("HIERARCHY\nROOT j0 { OFFSET 0 0 0 CHANNELS 1 Xrotation\n");
        for i in 1..n {
            s.push_str(&format!(
                "JOINT j{i} {{ OFFSET 0 1 0 CHANNELS 1 Xrotation\n"
            ));
        }
        s.push_str(&"}".repeat(n));
        s.push_str(&format!(
            "\nMOTION\nFrames: 1\nFrame Time: 1\n{}\n",
            vec!["1"; n].join(" ")
        ));
        s
    };
    let deep = read_bvh(&chain(1024)).unwrap();
    assert_eq!(deep.joints.len(), 1024);
    assert!(
        world_positions(&deep, 0)
            .iter()
            .flatten()
            .all(|v| v.is_finite())
    );
    assert_eq!(read_bvh(&write_bvh(&deep)).unwrap(), deep);
    let e = err(&chain(1025));
    assert_eq!(e.to_string(), "line 1026: more than 1024 joints");
}

#[test]
fn a_huge_frame_count_allocates_nothing_before_the_values_arrive() {
    // 10 million frames of 15 channels would be 1.1 GiB of f64: the limit says so at once …
    let fifteen = edit(
        SMALL,
        "\t\tEnd Site",
        "\t\tJOINT Neck { OFFSET 0 1 0 CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation }\n\t\tEnd Site",
    );
    let e = err(&edit(&fifteen, "Frames: 2", "Frames: 10000000"));
    assert_eq!(
        e.to_string(),
        "line 18: Frames: 10000000 × 15 channels is more than 134217728 values"
    );
    // … and a count within the limits (90 million values, 720 MB) is trusted for
    // preallocation only as far as the rest of the input could hold values, so each of these
    // reads allocates next to nothing and takes no time.
    let t = edit(SMALL, "Frames: 2", "Frames: 10000000");
    let start = std::time::Instant::now();
    for _ in 0..1000 {
        assert!(matches!(
            err(&t).syntax(),
            Some(SyntaxError::TooFewValues { .. })
        ));
    }
    assert!(start.elapsed().as_secs() < 5);
}

#[test]
fn not_utf8_and_io_errors() {
    let mut bytes = SMALL.as_bytes().to_vec();
    let at = SMALL.find("Chest").unwrap();
    bytes[at] = 0xff;
    let e = read_bvh_from(&bytes[..]).unwrap_err();
    assert_eq!(e.to_string(), "line 6: input is not valid UTF-8");

    struct Failing;
    impl std::io::Read for Failing {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk on fire"))
        }
    }
    let e = read_bvh_from(std::io::BufReader::new(Failing)).unwrap_err();
    assert!(matches!(e, BvhError::Io(_)));
    assert_eq!(e.line(), None);
    assert_eq!(e.to_string(), "reading BVH: disk on fire");
}

/// Checks one cut of `text`: reading never panics, an error names a line within the cut text,
/// and a cut before the last value token must fail.
fn check_cut(text: &str, cut: usize, last_token: usize) {
    let Some(t) = text.get(..cut) else { return };
    match read_bvh(t) {
        Ok(b) => {
            assert!(cut > last_token, "cut at {cut} of {} read", text.len());
            assert!(same_bits(&read_bvh(&write_bvh(&b)).unwrap(), &b));
        }
        Err(e) => {
            let lines = t.lines().count().max(1);
            let line = e.line().unwrap();
            assert!(
                (1..=lines).contains(&line),
                "cut at {cut}: line {line} of {lines}: {e}"
            );
        }
    }
}

fn last_token_start(text: &str) -> usize {
    text.trim_end()
        .rfind(char::is_whitespace)
        .map_or(0, |i| i + 1)
}

#[test]
fn truncated_input_is_refused_at_every_cut() {
    // Every byte of the small file.
    let last = last_token_start(SMALL);
    for cut in 0..=SMALL.len() {
        check_cut(SMALL, cut, last);
    }
    // Every 97th byte of the smallest shared clip.
    if let Some(text) = shared("bandai_namco/dataset-1_dash_normal_001.bvh") {
        let last = last_token_start(&text);
        for cut in (0..text.len()).step_by(97) {
            check_cut(&text, cut, last);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Properties.

/// Damage applied to a text: delete bytes, insert a token, or overwrite a byte.
#[derive(Clone, Debug)]
enum Damage {
    Delete(usize, usize),
    Insert(usize, &'static str),
    Byte(usize, u8),
}

const TOKENS: &[&str] = &[
    "{",
    "}",
    " ",
    "\n",
    "\r\n",
    "\t",
    "ROOT",
    "JOINT",
    "End",
    "Site",
    "End Site",
    "OFFSET",
    "CHANNELS",
    "CHANNELS 6",
    "7",
    "-1",
    "0",
    "1e308",
    "1e999",
    "nan",
    "inf",
    "-",
    ".",
    "MOTION",
    "Frames:",
    "Frames: 99999999",
    "Frame Time:",
    "Xposition",
    "Zrotation",
    "Wrotation",
    "HIERARCHY",
    "\u{feff}",
    "é",
    "99999999999999999999",
];

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (any::<prop::sample::Index>(), 1usize..20)
            .prop_map(|(i, n)| Damage::Delete(i.index(usize::MAX), n)),
        (any::<prop::sample::Index>(), prop::sample::select(TOKENS))
            .prop_map(|(i, t)| Damage::Insert(i.index(usize::MAX), t)),
        (any::<prop::sample::Index>(), 0x20u8..0x7f)
            .prop_map(|(i, b)| Damage::Byte(i.index(usize::MAX), b)),
    ]
}

fn apply(text: &str, damage: &[Damage]) -> String {
    let mut s = text.as_bytes().to_vec();
    for d in damage {
        let at = |i: usize| if s.is_empty() { 0 } else { i % (s.len() + 1) };
        match *d {
            Damage::Delete(i, n) => {
                let a = at(i);
                let b = (a + n).min(s.len());
                s.drain(a..b);
            }
            Damage::Insert(i, t) => {
                let a = at(i);
                s.splice(a..a, t.bytes());
            }
            Damage::Byte(i, b) => {
                if !s.is_empty() {
                    let a = i % s.len();
                    s[a] = b;
                }
            }
        }
    }
    String::from_utf8_lossy(&s).into_owned()
}

/// A random valid file: a depth-first tree of up to 12 joints with random channel lists,
/// unusual numbers (subnormals, -0, huge and tiny magnitudes) and up to 5 frames.
fn any_bvh() -> impl Strategy<Value = Bvh> {
    let number = prop_oneof![
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
        (-1000i32..1000).prop_map(|i| f64::from(i) / 8.0),
        Just(-0.0),
        Just(5e-324),
        Just(f64::MAX),
        (-1e6f64..1e6),
    ];
    let joint = (
        0usize..4,
        proptest::sample::subsequence(Channel::ALL.to_vec(), 0..=6).prop_shuffle(),
        prop::array::uniform3(number.clone()),
        prop::option::of(prop::array::uniform3(number.clone())),
        "[A-Za-z0-9_:.-]{0,6}",
    );
    (
        prop::collection::vec(joint, 1..12),
        0usize..5,
        1e-6f64..10.0,
    )
        .prop_flat_map(move |(js, n_frames, frame_time)| {
            let mut joints: Vec<Joint> = Vec::new();
            let mut depth: Vec<usize> = Vec::new();
            for (i, (d, channels, offset, end_site, suffix)) in js.into_iter().enumerate() {
                let d = if i == 0 {
                    0
                } else {
                    d.clamp(1, depth[i - 1] + 1)
                };
                let parent = (i > 0).then(|| (0..i).rev().find(|&k| depth[k] == d - 1).unwrap());
                depth.push(d);
                joints.push(Joint {
                    name: format!("j{i}_{suffix}"),
                    parent,
                    offset,
                    channels,
                    end_site,
                });
            }
            let num_channels: usize = joints.iter().map(|j| j.channels.len()).sum();
            let n_frames = if num_channels == 0 { 0 } else { n_frames };
            prop::collection::vec(number.clone(), n_frames * num_channels).prop_map(move |frames| {
                Bvh {
                    joints: joints.clone(),
                    frame_time,
                    frames,
                    num_channels,
                }
            })
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn damaged_input_never_panics(d in prop::collection::vec(damage(), 1..6)) {
        let text = apply(SMALL, &d);
        match read_bvh(&text) {
            Ok(b) => {
                prop_assert!(b.validate().is_ok());
                let back = read_bvh(&write_bvh(&b));
                prop_assert!(back.is_ok(), "{:?}", back);
                prop_assert!(same_bits(&back.unwrap(), &b));
            }
            Err(e) => {
                let line = e.line().unwrap();
                prop_assert!(line >= 1 && line <= text.lines().count().max(1), "{}", e);
            }
        }
        // The byte reader agrees.
        prop_assert_eq!(read_bvh_from(text.as_bytes()).ok(), read_bvh(&text).ok());
    }

    #[test]
    fn any_valid_data_round_trips_bit_identical(b in any_bvh()) {
        prop_assert!(b.validate().is_ok(), "{:?}", b.validate());
        let text = write_bvh(&b);
        let back = read_bvh(&text);
        prop_assert!(back.is_ok(), "{:?}\n{}", back, text);
        prop_assert!(same_bits(&back.unwrap(), &b), "{}", text);
    }
}

#[test]
fn validate_names_what_is_wrong() {
    let mut b = small();
    b.num_channels = 8;
    assert_eq!(
        b.validate().unwrap_err().to_string(),
        "invalid BVH data: num_channels is 8 but the joints have 9 channels"
    );
    let mut b = small();
    b.joints[1].name = "my chest".into();
    assert!(b.validate().is_err());
    let mut b = small();
    b.frames.pop();
    assert!(b.validate().is_err());
    let mut b = small();
    b.joints[1].parent = None;
    assert!(b.validate().is_err());
    // Invalid data still writes without panicking.
    let _ = write_bvh(&b);
}

/// Parse speed on the 2.4 MB dance clip. Run with
/// `cargo test --release -p fba-formats --test bvh -- --ignored --nocapture parse_speed`.
#[test]
#[ignore]
fn parse_speed() {
    let Some(text) = shared("bandai_namco/dataset-1_dance-short_normal_001.bvh") else {
        return;
    };
    let mb = text.len() as f64 / 1e6;
    let time = |f: &dyn Fn()| {
        f();
        let start = std::time::Instant::now();
        let mut n = 0;
        while start.elapsed().as_secs_f64() < 2.0 {
            f();
            n += 1;
        }
        start.elapsed().as_secs_f64() / f64::from(n)
    };
    let t = time(&|| {
        std::hint::black_box(read_bvh(std::hint::black_box(&text)).unwrap());
    });
    println!(
        "read_bvh: {:.2} MB in {:.2} ms: {:.0} MB/s",
        mb,
        t * 1e3,
        mb / t
    );
    let b = read_bvh(&text).unwrap();
    let t = time(&|| {
        std::hint::black_box(write_bvh(std::hint::black_box(&b)));
    });
    let out = write_bvh(&b).len() as f64 / 1e6;
    println!(
        "write_bvh: {:.2} MB in {:.2} ms: {:.0} MB/s",
        out,
        t * 1e3,
        out / t
    );
}
