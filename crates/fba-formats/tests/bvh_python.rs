//! Our BVH writer's output read by an independent parser: `scripts/check_bvh.py`, which parses
//! with the PyPI package `bvh` (0.3), checks joint, frame and channel counts, the frame time,
//! the joint names and sample channel values (exactly, as floats) against a JSON sidecar that
//! this test writes from our own data.
//!
//! Needs `python3` with the module: `python3 -m pip install bvh==0.3`. When it is missing the
//! test fails under CI (the environment variable `CI` set) and skips with a printed reason
//! elsewhere.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use fba_formats::bvh::{Bvh, Channel, Joint, read_bvh, write_bvh};

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/check_bvh.py")
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// Whether the checker can run; `false` (with the reason printed) to skip outside CI. Panics
/// under CI.
fn python_ready() -> bool {
    let out = Command::new("python3").args(["-c", "import bvh"]).output();
    let reason = match out {
        Ok(o) if o.status.success() => return true,
        Ok(o) => format!(
            "python3 cannot import the module `bvh` ({}): python3 -m pip install bvh==0.3",
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => format!("python3 is not available: {e}"),
    };
    assert!(
        !in_ci(),
        "CI is set, so the independent BVH check must run: {reason}"
    );
    eprintln!("skipping the independent BVH check: {reason}");
    false
}

/// A fresh directory for this test's files.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fba-bvh-python-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A skeleton that exercises the writer: channel orders, position channels on a child, a
/// joint without channels, End Sites inside the tree, and awkward numbers.
fn synthetic() -> Bvh {
    use Channel::*;
    let joint = |name: &str, parent, offset, channels: &[Channel], end_site| Joint {
        name: name.into(),
        parent,
        offset,
        channels: channels.to_vec(),
        end_site,
    };
    let joints = vec![
        joint(
            "Hips",
            None,
            [0.0, 0.0, 0.0],
            &[
                Xposition, Yposition, Zposition, Zrotation, Xrotation, Yrotation,
            ],
            None,
        ),
        joint(
            "Spine",
            Some(0),
            [0.0, 10.5, -0.0],
            &[Yrotation, Xrotation, Zrotation],
            None,
        ),
        joint(
            "Head",
            Some(1),
            [1e-7, 20.25, 0.0],
            &[Xrotation],
            Some([0.0, 8.0, 0.0]),
        ),
        joint(
            "Arm_L:01",
            Some(1),
            [15.0, 0.0, 0.0],
            &[Zposition, Xrotation, Zrotation],
            Some([25.0, 0.0, 0.0]),
        ),
        joint("Leg", Some(0), [-5.0, -3.0, 0.0], &[], None),
        joint(
            "Foot",
            Some(4),
            [0.0, -40.0, 1.0 / 3.0],
            &[Yrotation, Zrotation, Xrotation, Xposition],
            Some([0.0, 0.0, 5.0]),
        ),
    ];
    let num_channels = joints.iter().map(|j| j.channels.len()).sum();
    let n_frames = 7;
    let frames = (0..n_frames * num_channels)
        .map(|i| match i % 7 {
            0 => i as f64 * 0.1,
            1 => -(i as f64) / 3.0,
            2 => 1e-7 * i as f64,
            3 => 359.9 - i as f64,
            4 => -0.0,
            5 => 123456.789e10,
            _ => (i as f64).sin() * 180.0,
        })
        .collect();
    let b = Bvh {
        joints,
        frame_time: 1.0 / 120.0,
        frames,
        num_channels,
    };
    b.validate().unwrap();
    b
}

/// A JSON number that reads back as exactly `v` (`{:e}` is shortest round-trip).
fn json_num(v: f64) -> String {
    format!("{v:e}")
}

/// The sidecar the checker compares with: counts, names, and up to ~40 channel values spread
/// over frames, joints and channels.
fn sidecar(b: &Bvh) -> String {
    let mut s = String::new();
    let names: Vec<String> = b.joints.iter().map(|j| format!("{:?}", j.name)).collect();
    write!(
        s,
        "{{\"joints\": {}, \"frames\": {}, \"frame_time\": {}, \"channels\": {}, \"joint_names\": [{}], \"values\": [",
        b.joints.len(),
        b.num_frames(),
        json_num(b.frame_time),
        b.num_channels,
        names.join(", ")
    )
    .unwrap();
    let mut first = true;
    let frames = [0, b.num_frames() / 2, b.num_frames().saturating_sub(1)];
    for (i, j) in b.joints.iter().enumerate() {
        for (k, c) in j.channels.iter().enumerate() {
            if (i + k) % 3 != 0 && i != 0 {
                continue;
            }
            for &f in &frames {
                let v = b.frame(f)[b.channel_offset(i) + k];
                if !first {
                    s.push_str(", ");
                }
                first = false;
                write!(s, "[{f}, {:?}, \"{c}\", {}]", j.name, json_num(v)).unwrap();
            }
        }
    }
    s.push_str("]}\n");
    s
}

/// Runs the checker on `files`; returns (success, stdout, stderr).
fn check(files: &[PathBuf], extra: &[&str]) -> (bool, String, String) {
    let out = Command::new("python3")
        .arg(script())
        .args(extra)
        .args(files)
        .output()
        .expect("python3 runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The shared clips re-written by our writer, when present.
fn shared_clips() -> Vec<(&'static str, Bvh)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh");
    [
        "bandai_namco/dataset-1_dash_normal_001.bvh",
        "manipnet_hands/cup1_leftHand.bvh",
    ]
    .into_iter()
    .filter_map(|rel| match std::fs::read_to_string(dir.join(rel)) {
        Ok(t) => Some((rel, read_bvh(&t).unwrap_or_else(|e| panic!("{rel}: {e}")))),
        Err(e) => {
            eprintln!("not checking {rel}: {e}");
            None
        }
    })
    .collect()
}

#[test]
fn written_files_read_the_same_in_python_bvh() {
    if !python_ready() {
        return;
    }
    let dir = temp_dir("ok");
    let mut clips = vec![("synthetic.bvh", synthetic())];
    clips.extend(shared_clips());
    let mut paths = Vec::new();
    for (rel, b) in &clips {
        let name = Path::new(rel).file_name().unwrap();
        let p = dir.join(name);
        std::fs::write(&p, write_bvh(b)).unwrap();
        std::fs::write(p.with_extension("bvh.json"), sidecar(b)).unwrap();
        paths.push(p);
    }
    let (ok, stdout, stderr) = check(&paths, &["--sidecar"]);
    print!("{stdout}");
    assert!(ok, "check_bvh.py failed:\n{stdout}\n{stderr}");
    for (p, (_, b)) in paths.iter().zip(&clips) {
        let want = format!(
            "{}: joints={} frames={} ",
            p.display(),
            b.joints.len(),
            b.num_frames()
        );
        assert!(stdout.contains(&want), "{want:?} not in\n{stdout}");
    }
    assert!(stdout.contains(&format!(
        "check_bvh: {n} of {n} files passed",
        n = paths.len()
    )));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_checker_catches_a_mismatch() {
    if !python_ready() {
        return;
    }
    let dir = temp_dir("bad");
    let b = synthetic();
    let p = dir.join("synthetic.bvh");
    std::fs::write(&p, write_bvh(&b)).unwrap();
    // A wrong channel value in the sidecar.
    let v = b.frame(3)[0];
    let bad = format!(
        "{{\"frames\": {}, \"values\": [[3, \"Hips\", \"Xposition\", {}]]}}",
        b.num_frames(),
        json_num(v + 1.0)
    );
    std::fs::write(p.with_extension("bvh.json"), bad).unwrap();
    let (ok, stdout, stderr) = check(std::slice::from_ref(&p), &[]);
    assert!(!ok, "a wrong value passed:\n{stdout}\n{stderr}");
    assert!(stderr.contains("frame 3 Hips Xposition is"), "{stderr}");
    // And a wrong count on the command line (the sidecar removed).
    std::fs::remove_file(p.with_extension("bvh.json")).unwrap();
    let (ok, _, stderr) = check(std::slice::from_ref(&p), &["--frames", "8"]);
    assert!(!ok);
    assert!(stderr.contains("frames is 7, expected 8"), "{stderr}");
    let (ok, _, _) = check(
        std::slice::from_ref(&p),
        &["--frames", "7", "--joints", "6"],
    );
    assert!(ok);
    let _ = std::fs::remove_dir_all(&dir);
}
