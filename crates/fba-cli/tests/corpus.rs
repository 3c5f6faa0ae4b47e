//! `fba eval --corpus DIR`: every method per clip and in total, consistent numbers, lossless
//! methods without error, and plain MPEG-4 the size `fba encode` writes.
//!
//! The shared Bandai Namco corpus is too slow for a test; BENCHMARKS.md has its run.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Every method `fba eval --corpus` reports.
const METHODS: [&str; 30] = [
    "raw_f32",
    "paper_masked_f32",
    "plain_mpeg4",
    "zstd19_text",
    "xz9_text",
    "fba_default",
    "fba_q1",
    "fba_q2",
    "fba_q4",
    "fba_q8",
    "fba_q16",
    "fba_q31",
    "fba_kbps2",
    "fba_kbps4",
    "fba_kbps8",
    "fba_kbps16",
    "seg_q1",
    "seg_q2",
    "seg_q3",
    "seg_q4",
    "seg_q6",
    "seg_q8",
    "seg_q12",
    "seg_q16",
    "seg_q31",
    "seg_kbps2",
    "seg_kbps4",
    "seg_kbps8",
    "seg_kbps16",
    "entropy_floor",
];

/// Methods whose decoded motion equals the input (up to f32 rounding, which the BAP units
/// absorb).
const LOSSLESS: [&str; 4] = ["raw_f32", "paper_masked_f32", "zstd19_text", "xz9_text"];

fn fba(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fba"))
        .args(args)
        .output()
        .expect("run fba")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fba-corpus-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `.bap` file animating `baps` (1-based indices) for `frames` frames at `fps`, each value a
/// smooth function of time; BAP `hold` (if any) stays still for the second half.
fn write_bap(path: &Path, fps: u32, frames: u32, baps: &[u16], hold: Option<u16>) {
    let mask: Vec<&str> = (1..=186u16)
        .map(|i| if baps.contains(&i) { "1" } else { "0" })
        .collect();
    let mut s = format!("3.1 test {fps} {frames}\n");
    for t in 0..frames {
        s += &mask.join(" ");
        s += &format!("\n{t}");
        for (k, &b) in baps.iter().enumerate() {
            let tt = if Some(b) == hold {
                t.min(frames / 2)
            } else {
                t
            } as f64;
            let v = if b >= 181 {
                // Root translation, mm.
                (300.0 * (tt * 0.1 + k as f64).sin()) as i64
            } else {
                (40_000.0 * (tt * 0.15 + k as f64).sin()) as i64
            };
            s += &format!(" {v}");
        }
        s += "\n";
    }
    std::fs::write(path, s).unwrap();
}

/// Two clips (one in a subdirectory) and a file that is not motion, in a directory of its own.
fn corpus(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = tmp_dir(name);
    let a = dir.join("a.bap");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let b = dir.join("sub").join("b.bap");
    write_bap(&a, 25, 60, &[38, 39, 70], Some(70));
    write_bap(&b, 30, 45, &[1, 2, 3, 181, 182, 183], None);
    std::fs::write(dir.join("notes.txt"), "not motion").unwrap();
    (dir, a, b)
}

fn lines(out: &Output) -> Vec<Value> {
    text(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON: {l:?}: {e}")))
        .collect()
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn corpus_json_has_every_method_per_clip_and_in_total() {
    let (dir, a, b) = corpus("json");
    let quant = 4u8;
    let out = fba(&[
        "eval",
        "--corpus",
        dir.to_str().unwrap(),
        "--json",
        "--quant",
        &quant.to_string(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let rows = lines(&out);
    let clips: Vec<&Value> = rows.iter().filter(|r| r.get("clip").is_some()).collect();
    let totals: Vec<&Value> = rows.iter().filter(|r| r["total"] == true).collect();
    assert_eq!(clips.len(), 2 * METHODS.len(), "{rows:?}");
    assert_eq!(totals.len(), METHODS.len());

    let baps = |name: &str| if name == "a.bap" { 3 } else { 6 };
    let clip_names = ["a.bap", &format!("sub{}b.bap", std::path::MAIN_SEPARATOR)];
    for (name, path) in clip_names.iter().zip([&a, &b]) {
        let of = |m: &str| -> &Value {
            clips
                .iter()
                .find(|r| r["clip"] == *name && r["method"] == m)
                .unwrap_or_else(|| panic!("{m} missing for {name}"))
        };
        for m in METHODS {
            let r = of(m);
            let (bytes, frames) = (f(r, "bytes"), f(r, "frames"));
            assert!(bytes > 0.0, "{r}");
            assert!(close(f(r, "bits_per_frame"), 8.0 * bytes / frames), "{r}");
            assert!(
                close(f(r, "kbps"), 8.0 * bytes / (frames / f(r, "fps")) / 1000.0),
                "{r}"
            );
            for k in ["max_error_cm", "p99_error_cm", "mean_error_cm"] {
                assert!(f(r, k) >= 0.0 && f(r, k).is_finite(), "{r}");
            }
            assert!(f(r, "p99_error_cm") <= f(r, "max_error_cm") + 1e-12, "{r}");
        }
        let raw = of("raw_f32");
        assert_eq!(
            f(raw, "bytes"),
            4.0 * baps(name) as f64 * f(raw, "frames"),
            "{raw}"
        );
        for m in LOSSLESS {
            let r = of(m);
            assert_eq!(f(r, "max_error_cm"), 0.0, "{r}");
            assert_eq!(f(r, "max_angle_error_deg"), 0.0, "{r}");
        }
        // The masked message: 3 bytes of group mask per frame, at most every float.
        let masked = f(of("paper_masked_f32"), "bytes");
        assert!(masked <= f(raw, "bytes") + 3.0 * f(raw, "frames"));
        assert!(masked >= 3.0 * f(raw, "frames"));
        // fba's default is `fba encode --quant Q` (intra planes every DEFAULT_INTRA_SECONDS); the
        // linear reference has one every second, so on these clips (longer than a second) it is
        // larger.
        let fba_path = dir.join(format!("{}.fba", name.replace(['/', '\\'], "_")));
        let enc = fba(&[
            "encode",
            path.to_str().unwrap(),
            "-o",
            fba_path.to_str().unwrap(),
            "--quant",
            &quant.to_string(),
        ]);
        assert!(enc.status.success(), "{}", text(&enc.stderr));
        let size = std::fs::metadata(&fba_path).unwrap().len() as f64;
        assert_eq!(f(of("fba_default"), "bytes"), size);
        assert!(
            f(of("plain_mpeg4"), "bytes") > size,
            "{name}: more than a second long"
        );
        assert_eq!(
            f(of("fba_default"), "bytes"),
            f(of(&format!("fba_q{quant}")), "bytes")
        );
        // The entropy floor sits below the stream it measures, at its error.
        let plain = of("plain_mpeg4");
        let floor = of("entropy_floor");
        assert!(f(floor, "bytes") < f(plain, "bytes"));
        assert_eq!(f(floor, "max_error_cm"), f(plain, "max_error_cm"));
        // Coarser quantisers cost fewer bytes.
        assert!(f(of("fba_q1"), "bytes") >= f(of("fba_q31"), "bytes"));
        assert!(f(of("seg_q1"), "bytes") >= f(of("seg_q31"), "bytes"));
        assert_eq!(of("seg_q1")["mode"], "segment");
        // fba's rows choose levels jointly; the linear reference rounds each BAP.
        assert_eq!(of("fba_default")["levels"], "joint");
        assert_eq!(of("plain_mpeg4")["levels"], "nearest");
        assert!(of("seg_q1")["levels"].is_null());
    }

    for m in METHODS {
        let t = totals
            .iter()
            .find(|r| r["method"] == m)
            .unwrap_or_else(|| panic!("total of {m} missing"));
        let per: Vec<&&Value> = clips.iter().filter(|r| r["method"] == m).collect();
        let bytes: f64 = per.iter().map(|r| f(r, "bytes")).sum();
        let frames: f64 = per.iter().map(|r| f(r, "frames")).sum();
        let seconds: f64 = per.iter().map(|r| f(r, "frames") / f(r, "fps")).sum();
        assert_eq!(f(t, "bytes"), bytes, "{t}");
        assert_eq!(f(t, "frames"), frames, "{t}");
        assert!(close(f(t, "bits_per_frame"), 8.0 * bytes / frames), "{t}");
        assert!(close(f(t, "kbps"), 8.0 * bytes / seconds / 1000.0), "{t}");
        let max = per.iter().map(|r| f(r, "max_error_cm")).fold(0.0, f64::max);
        assert_eq!(f(t, "max_error_cm"), max, "{t}");
        let p99 = per.iter().map(|r| f(r, "p99_error_cm")).sum::<f64>() / per.len() as f64;
        assert!(close(f(t, "p99_error_cm"), p99), "{t}");
        let mean = per
            .iter()
            .map(|r| f(r, "mean_error_cm") * f(r, "frames"))
            .sum::<f64>()
            / frames;
        assert!(close(f(t, "mean_error_cm"), mean), "{t}");
        if LOSSLESS.contains(&m) {
            assert_eq!(f(t, "max_error_cm"), 0.0, "{t}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn corpus_table_and_report() {
    let (dir, _, _) = corpus("report");
    let report = dir.join("report");
    let out = fba(&[
        "eval",
        "--corpus",
        dir.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    for m in METHODS {
        assert!(s.contains(&format!("| {m} |")), "{m} missing:\n{s}");
    }
    assert!(s.contains("2 clips"), "{s}");
    for file in ["rd.svg", "rd_max.svg", "summary.md"] {
        let p = report.join(file);
        let body = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(!body.is_empty());
    }
    let svg = std::fs::read_to_string(report.join("rd.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("plain_mpeg4"),
        "{svg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn corpus_skips_unreadable_files_with_a_note() {
    let dir = tmp_dir("skip");
    write_bap(&dir.join("good.bap"), 25, 20, &[38], None);
    std::fs::write(dir.join("broken.bvh"), "HIERARCHY\nnonsense\n").unwrap();
    let out = fba(&["eval", "--corpus", dir.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("skipping broken.bvh"),
        "{}",
        text(&out.stderr)
    );
    let rows = lines(&out);
    assert!(
        rows.iter()
            .all(|r| r["clip"] == "good.bap" || r["total"] == true)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_needs_a_file_or_a_corpus() {
    let out = fba(&["eval"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let dir = tmp_dir("both");
    let out = fba(&["eval", "x.bap", "--corpus", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let out = fba(&["eval", "x.bap", "--report", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("--corpus"),
        "{}",
        text(&out.stderr)
    );
    let out = fba(&["eval", "--corpus", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("no .bvh or .bap"),
        "{}",
        text(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
