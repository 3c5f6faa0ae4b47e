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
fn demo_prints_a_table_without_arguments() {
    let out = fba(&["demo", "--seconds", "2"]);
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
    assert_eq!(v["intra_planes"], 2);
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
