//! `fba track`: live VMC over real UDP packets, a JSON-lines file, and synthesised readings that
//! keep the source's frame count and rate.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn fba() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fba"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fba-track-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Frames of a `.bap` file: its header line says `3.x name fps frames`.
fn bap_header(p: &PathBuf) -> (f64, usize) {
    let text = std::fs::read_to_string(p).unwrap();
    let h = text
        .lines()
        .find(|l| !l.starts_with('#'))
        .unwrap()
        .to_string();
    let w: Vec<&str> = h.split_whitespace().collect();
    (w[2].parse().unwrap(), w[3].parse().unwrap())
}

/// One OSC bundle of a VMC head and right-hand reading (built by hand: the test checks the
/// wire format, not the library's encoder).
fn vmc_packet(t: f32) -> Vec<u8> {
    fn s(out: &mut Vec<u8>, x: &str) {
        out.extend_from_slice(x.as_bytes());
        out.push(0);
        while out.len() % 4 != 0 {
            out.push(0);
        }
    }
    let msg = |serial: &str, v: [f32; 7]| {
        let mut m = Vec::new();
        s(&mut m, "/VMC/Ext/Tra/Pos");
        s(&mut m, ",sfffffff");
        s(&mut m, serial);
        for x in v {
            m.extend_from_slice(&x.to_be_bytes());
        }
        m
    };
    let mut b = b"#bundle\0".to_vec();
    b.extend_from_slice(&1u64.to_be_bytes());
    for m in [
        msg("head", [0.0, 1.6, 0.05 * t, 0.0, 0.0, 0.0, 1.0]),
        msg("RightHand", [0.25, 1.0, 0.2, 0.0, 0.0, 0.0, 1.0]),
    ] {
        b.extend_from_slice(&(m.len() as u32).to_be_bytes());
        b.extend_from_slice(&m);
    }
    b
}

#[test]
fn track_udp_receives_real_osc_packets() {
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let out = tmp("udp.bap");
    let mut child = fba()
        .args([
            "track",
            "--udp",
            &format!("127.0.0.1:{port}"),
            "--frames",
            "8",
            "--fps",
            "30",
            "--sensors",
            "head,hands",
            "-o",
        ])
        .arg(&out)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = Instant::now();
    let mut i = 0f32;
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "fba track did not finish"
        );
        let _ = tx.send_to(&vmc_packet(i), ("127.0.0.1", port));
        let _ = tx.send_to(b"not osc!", ("127.0.0.1", port));
        i += 1.0;
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(status.success());
    let (fps, frames) = bap_header(&out);
    assert_eq!(frames, 8);
    assert_eq!(fps, 30.0);
}

#[test]
fn track_udp_needs_a_bound() {
    let st = fba()
        .args(["track", "--udp", "127.0.0.1:0", "-o", "x.bap"])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&st.stderr).contains("--frames"));
}

#[test]
fn track_jsonl_skips_bad_lines_with_their_number() {
    let input = tmp("in.jsonl");
    std::fs::write(
        &input,
        "{\"t\": 0, \"head\": {\"p\": [0, 1.6, 0], \"q\": [0, 0, 0, 1]}}\n{\"t\": 0.04, \"head\": {\"p\": [0, 1.6], \"q\": [0, 0, 0, 1]}}\n{\"t\": 0.08, \"head\": {\"p\": [0, 1.58, 0.02], \"q\": [0, 0, 0, 1]}}\n",
    )
    .unwrap();
    let out = tmp("in.bap");
    let st = fba()
        .args(["track", "--input"])
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(String::from_utf8_lossy(&st.stderr).contains("line 2:"));
    let (fps, frames) = bap_header(&out);
    assert_eq!(frames, 2);
    assert!((fps - 12.5).abs() < 1e-6, "{fps}");
}

#[test]
fn track_synthesized_keeps_frame_count_and_rate() {
    let clip = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/bvh/bandai_namco/dataset-1_bow_normal_001.bvh");
    if !clip.exists() {
        println!("skipped: {} is absent", clip.display());
        return;
    }
    let src = tmp("src.bap");
    assert!(
        fba()
            .arg("convert")
            .arg(&clip)
            .arg(&src)
            .status()
            .unwrap()
            .success()
    );
    let out = tmp("syn.bap");
    let st = fba()
        .args(["track", "--synthesize-from"])
        .arg(&clip)
        .args(["--noise", "1", "--report", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(String::from_utf8_lossy(&st.stdout).contains("joint position error mean"));
    assert_eq!(bap_header(&out), bap_header(&src));
}
