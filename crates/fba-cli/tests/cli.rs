//! The `fba` binary as a user runs it: exit codes, one-line errors naming file and position.

use std::path::PathBuf;
use std::process::{Command, Output};

fn fba(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fba"))
        .args(args)
        .output()
        .expect("run fba")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fba-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn demo_codec_prints_a_table() {
    let out = fba(&["demo", "--codec", "--seconds", "2"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(
        s.contains("quant") && s.contains("kbps") && s.contains("max err (deg)"),
        "{s}"
    );
    // One row per quantiser, sizes falling as the quantiser grows.
    let rows: Vec<Vec<f64>> = s
        .lines()
        .filter_map(|l| {
            l.split_whitespace()
                .map(|w| w.parse::<f64>())
                .collect::<Result<Vec<_>, _>>()
                .ok()
        })
        .filter(|r| r.len() == 6)
        .collect();
    assert_eq!(rows.len(), 9, "{s}");
    assert!(rows.first().unwrap()[1] > rows.last().unwrap()[1]);
}

/// `fba demo --seconds 3`: the demo world (an in-process relay on 127.0.0.1, three avatars)
/// ends by itself with a summary listing each avatar with a rate above 0 and a finite error.
#[test]
fn demo_world_runs_and_summarises() {
    let t0 = std::time::Instant::now();
    let out = fba(&["demo", "--seconds", "3"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(t0.elapsed().as_secs() < 40, "took {:?}", t0.elapsed());
    let s = text(&out.stdout);
    assert!(s.contains("/?room=demo&token="), "{s}");
    let summary = s
        .split("summary after")
        .nth(1)
        .unwrap_or_else(|| panic!("{s}"));
    for name in ["walker", "actor", "tracked"] {
        let row: Vec<&str> = summary
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("no {name} row: {s}"))
            .split_whitespace()
            .collect();
        // ... frames target kbps p99_cm max_deg
        let n = row.len();
        let kbps: f64 = row[n - 3].parse().unwrap();
        let p99: f64 = row[n - 2].parse().unwrap();
        assert!(kbps > 0.0, "{name}: {s}");
        assert!(p99.is_finite() && p99 >= 0.0, "{name}: {s}");
    }
}

#[test]
fn encode_decode_inspect_round_trip() {
    let bap = tmp("wave.bap");
    let mask: Vec<&str> = (1..=186)
        .map(|i| if i == 38 || i == 39 { "1" } else { "0" })
        .collect();
    let mut s = String::from("3.1 wave 25 30\n");
    for t in 0..30 {
        s += &mask.join(" ");
        s += &format!("\n{t} {} {}\n", t * 1000, -t * 500);
    }
    std::fs::write(&bap, s).unwrap();
    let fba_path = tmp("wave.fba");
    let out = fba(&[
        "encode",
        bap.to_str().unwrap(),
        "-o",
        fba_path.to_str().unwrap(),
        "--quant",
        "1",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("30 frames at 25 fps"));
    let back = tmp("back.bap");
    let out = fba(&[
        "decode",
        fba_path.to_str().unwrap(),
        "-o",
        back.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let decoded = std::fs::read_to_string(&back).unwrap();
    assert!(
        decoded.starts_with("3.1 back 25 30\n"),
        "{}",
        &decoded[..40]
    );
    let out = fba(&["inspect", fba_path.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"], 30);
    assert_eq!(v["intra_planes"], 1); // 30 frames: within the first 4-second period
    assert_eq!(v["coded_baps"], 2);
    assert_eq!(v["bap_quant"][0], 1);
    let out = fba(&["inspect", fba_path.to_str().unwrap()]);
    assert!(text(&out.stdout).contains("l_elbow_flexion"));
}

#[test]
fn bad_input_exits_1_with_file_and_position() {
    let bad = tmp("bad.fba");
    std::fs::write(&bad, [0, 0, 1, 0xBA, 0x7F, 0, 0, 1, 0xBB, 0x81, 0, 0]).unwrap();
    let out = fba(&[
        "decode",
        bad.to_str().unwrap(),
        "-o",
        tmp("x.bap").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.fba") && err.contains("at bit 73"),
        "{err}"
    );
    assert!(!err.contains("panicked"));

    let fap = tmp("face.fap");
    std::fs::write(
        &fap,
        "2.1 joy 10 1\n".to_owned() + &vec!["0"; 68].join(" ") + "\n0\n",
    )
    .unwrap();
    let out = fba(&[
        "encode",
        fap.to_str().unwrap(),
        "-o",
        tmp("f.fba").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("face animation (.fap) is not supported yet"),
        "{}",
        text(&out.stderr)
    );

    let out = fba(&[
        "encode",
        "/nonexistent/walk.bap",
        "-o",
        tmp("w.fba").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("/nonexistent/walk.bap"));
}

#[test]
fn bad_arguments_exit_1_and_help_exits_0() {
    assert_eq!(
        fba(&["encode", "x.bap", "-o", "y.fba", "--quant", "32"])
            .status
            .code(),
        Some(1)
    );
    assert_eq!(fba(&["frobnicate"]).status.code(), Some(1));
    let help = fba(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(text(&help.stdout).contains("encode"));
}

#[test]
fn output_never_overwrites_the_input() {
    let p = tmp("same.bap");
    std::fs::write(&p, "3.1 x 25 0\n").unwrap();
    let out = fba(&["encode", p.to_str().unwrap(), "-o", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "3.1 x 25 0\n");
}

/// A small BVH written by the test: a Mixamo-named T-pose rig with some motion.
fn small_bvh(path: &std::path::Path) {
    let mut s = String::from(
        "HIERARCHY\nROOT mixamorig:Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
    );
    let chain = [
        ("mixamorig:Spine", "0 10 0"),
        ("mixamorig:Spine1", "0 12 0"),
        ("mixamorig:Neck", "0 25 0"),
        ("mixamorig:Head", "0 10 2"),
    ];
    for (n, o) in chain {
        s += &format!(" JOINT {n}\n {{\n OFFSET {o}\n CHANNELS 3 Zrotation Xrotation Yrotation\n");
    }
    s += " End Site\n {\n OFFSET 0 10 0\n }\n";
    for _ in chain {
        s += " }\n";
    }
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        s += &format!(
            " JOINT mixamorig:{side}UpLeg\n {{\n OFFSET {} -6 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n",
            9.0 * x
        );
        s += &format!(
            " JOINT mixamorig:{side}Leg\n {{\n OFFSET 0 -42 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n"
        );
        s += &format!(
            " JOINT mixamorig:{side}Foot\n {{\n OFFSET 0 -40 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n End Site\n {{\n OFFSET 0 -6 13\n }}\n }}\n }}\n }}\n"
        );
    }
    s += "}\nMOTION\nFrames: 10\nFrame Time: 0.0333333\n";
    let channels = 6 + 3 * 4 + 2 * 9;
    for f in 0..10 {
        let mut row = vec![0.0f64; channels];
        row[1] = 95.0;
        row[2] = f as f64;
        for (i, v) in row.iter_mut().enumerate().skip(6) {
            *v = 10.0 * ((i + f) as f64 * 0.3).sin();
        }
        s += &row
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(" ");
        s += "\n";
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn bvh_encode_writes_the_body_and_every_output_format_works() {
    let bvh = tmp("rig.bvh");
    small_bvh(&bvh);
    let fba_out = tmp("rig.fba");
    let out = fba(&[
        "encode",
        bvh.to_str().unwrap(),
        "-o",
        fba_out.to_str().unwrap(),
        "--quant",
        "2",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        tmp("rig.bdp.json").exists(),
        "the body is written beside the stream"
    );
    assert!(
        text(&out.stderr).contains("Mixamo names"),
        "{}",
        text(&out.stderr)
    );
    // Decode to each format; the .bdp.json beside the input is used.
    for ext in ["bap", "bvh", "glb"] {
        let o = tmp(&format!("rig_out.{ext}"));
        let out = fba(&[
            "decode",
            fba_out.to_str().unwrap(),
            "-o",
            o.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{ext}: {}", text(&out.stderr));
        assert!(std::fs::metadata(&o).unwrap().len() > 100, "{ext}");
    }
    assert_eq!(&std::fs::read(tmp("rig_out.glb")).unwrap()[..4], b"glTF");
    // BVH -> .bap -> BVH without coding.
    let bap = tmp("conv.bap");
    assert!(
        fba(&["convert", bvh.to_str().unwrap(), bap.to_str().unwrap()])
            .status
            .success()
    );
    assert!(tmp("conv.bdp.json").exists());
    let back = tmp("conv_back.bvh");
    let out = fba(&["convert", bap.to_str().unwrap(), back.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        std::fs::read_to_string(&back)
            .unwrap()
            .starts_with("HIERARCHY")
    );
    // Eval: the JSON keys of the issue.
    let out = fba(&["eval", bvh.to_str().unwrap(), "--json", "--quant", "1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "frames",
        "fps",
        "bytes",
        "bits_per_frame",
        "kbps",
        "max_error_cm",
        "p99_error_cm",
        "mean_error_cm",
        "max_angle_error_deg",
    ] {
        assert!(v.get(k).is_some(), "missing {k} in {v}");
    }
    assert_eq!(v["frames"], 10);
    assert!(v["max_error_cm"].as_f64().unwrap() < 1.0, "{v}");
    // A picture.
    let png = tmp("rig.png");
    let out = fba(&[
        "snapshot",
        fba_out.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--frames",
        "3",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

#[test]
fn bad_bvh_and_bdp_give_one_line_errors() {
    let bvh = tmp("bad.bvh");
    std::fs::write(&bvh, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Wrotation\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n").unwrap();
    let out = fba(&[
        "encode",
        bvh.to_str().unwrap(),
        "-o",
        tmp("bad.fba").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("bad.bvh") && err.contains("line 5"), "{err}");
    let bdp = tmp("bad.bdp.json");
    std::fs::write(
        &bdp,
        "{\"format\": \"fba-bdp\", \"version\": 1, \"joints\": {\"l_kne\": [0, 0, 0]}}",
    )
    .unwrap();
    let good = tmp("wave2.bap");
    let mask: Vec<&str> = (1..=186).map(|i| if i == 38 { "1" } else { "0" }).collect();
    std::fs::write(&good, format!("3.1 w 25 1\n{}\n0 100\n", mask.join(" "))).unwrap();
    let out = fba(&[
        "convert",
        good.to_str().unwrap(),
        tmp("w2.bvh").to_str().unwrap(),
        "--bdp",
        bdp.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("unknown joint \"l_kne\""),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn low_delay_encoding_writes_an_intra_plane_every_second() {
    let bap = tmp("ld.bap");
    let mask: Vec<&str> = (1..=186)
        .map(|i| if i == 38 || i == 39 { "1" } else { "0" })
        .collect();
    let mut s = String::from("3.1 ld 25 100\n");
    for t in 0..100 {
        s += &mask.join(" ");
        s += &format!("\n{t} {} {}\n", t * 700, -t * 300);
    }
    std::fs::write(&bap, s).unwrap();
    let out_path = tmp("ld.fba");
    for extra in [&[][..], &["--kbps", "4"][..]] {
        let mut args = vec![
            "encode",
            bap.to_str().unwrap(),
            "-o",
            out_path.to_str().unwrap(),
            "--low-delay",
        ];
        args.extend_from_slice(extra);
        let out = fba(&args);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let out = fba(&["inspect", out_path.to_str().unwrap(), "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["frames"], 100, "{extra:?}");
        // 4 s of motion: an intra plane a second at a fixed quantiser, one every 2 s with a
        // rate (RATE_PERIOD_SECONDS; the first period is a quarter long).
        let least = if extra.is_empty() { 4 } else { 2 };
        assert!(
            v["intra_planes"].as_u64().unwrap() >= least,
            "{extra:?}: {v}"
        );
    }
    let out = fba(&[
        "encode",
        bap.to_str().unwrap(),
        "-o",
        out_path.to_str().unwrap(),
        "--low-delay",
        "--mode",
        "segment",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    // --offline is the default (one intra period of look-ahead): the same bytes as without
    // it, and it cannot be combined with --low-delay.
    let plain = tmp("ld_plain.fba");
    let enc = |extra: &[&str], path: &PathBuf| {
        let mut args = vec![
            "encode",
            bap.to_str().unwrap(),
            "-o",
            path.to_str().unwrap(),
            "--kbps",
            "4",
        ];
        args.extend_from_slice(extra);
        fba(&args)
    };
    assert!(enc(&[], &plain).status.success());
    let out = enc(&["--offline"], &out_path);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(
        std::fs::read(&plain).unwrap(),
        std::fs::read(&out_path).unwrap()
    );
    let out = enc(&["--offline", "--low-delay"], &out_path);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("--offline"),
        "{}",
        text(&out.stderr)
    );
}

/// `fba animate`: each skill writes a stream that decodes to its frame count at its rate.
#[test]
fn animate_writes_every_skill() {
    for (skill, extra) in [
        ("walk", &["--speed", "1.25"][..]),
        (
            "pick",
            &["--target", "-0.15,0.25,0.45", "--hand", "right"][..],
        ),
        ("breathe", &[][..]),
        ("bend", &[][..]),
    ] {
        let out_path = tmp(&format!("anim-{skill}.fba"));
        let mut args = vec![
            "animate",
            skill,
            "--seconds",
            "2",
            "--fps",
            "25",
            "-o",
            out_path.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = fba(&args);
        assert!(out.status.success(), "{skill}: {}", text(&out.stderr));
        let back = fba_codec::decode(&std::fs::read(&out_path).unwrap()).unwrap();
        assert_eq!(back.frames.len(), 50, "{skill}");
        assert!(
            back.frames.iter().any(|f| f != &back.frames[0]),
            "{skill}: the body does not move"
        );
    }
}

/// `fba chat` reads piped lines, answers each, and writes the body's motion; the same seed and
/// lines give the same replies.
#[test]
fn chat_answers_piped_lines_and_replays_with_a_seed() {
    use std::io::Write;
    let run = |out: &std::path::Path| -> String {
        let mut child = Command::new(env!("CARGO_BIN_EXE_fba"))
            .args(["chat", "--seed", "7", "-o", out.to_str().unwrap()])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all(b"Hello\nI remember my mother\nbye\n")
            .unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", text(&o.stderr));
        text(&o.stdout)
    };
    let a = tmp("chat-a.fba");
    let b = tmp("chat-b.fba");
    let first = run(&a);
    assert!(
        first.lines().filter(|l| !l.trim().is_empty()).count() >= 3,
        "{first}"
    );
    assert_eq!(first, run(&b), "same seed, same lines, same replies");
    let (fa, fb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(fa, fb, "same motion");
    assert!(!fba_codec::decode(&fa).unwrap().frames.is_empty());
}
