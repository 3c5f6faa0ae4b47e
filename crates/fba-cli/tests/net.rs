//! `fba serve`, `fba token` and `fba client` as real processes on 127.0.0.1: a publisher and a
//! recorder through a relay, the recording decoding to exactly the published frames, and a
//! refused client exiting with status 1 and the server's reason.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fba_codec::{EncoderConfig, decode, encode};
use fba_core::demo::{DemoBody, demo_motion};

fn fba() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fba"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fba-net-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Kills a child on drop (a failing test leaves no process behind).
struct Proc(Child);
impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn signal(child: &Child, sig: &str) {
    let _ = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status();
}

fn token(secret: &Path, room: &str, name: &str) -> String {
    let out = fba()
        .args(["token", "--secret"])
        .arg(secret)
        .args(["--room", room, "--name", name, "--ttl", "600"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap().trim().to_string()
}

/// Waits for a line containing `what` on a reader, up to `limit`.
fn wait_line(r: &mut impl BufRead, what: &str, limit: Duration) -> String {
    let t = Instant::now();
    let mut line = String::new();
    while t.elapsed() < limit {
        line.clear();
        if r.read_line(&mut line).unwrap_or(0) == 0 {
            break;
        }
        if line.contains(what) {
            return line;
        }
    }
    panic!("no line with {what:?} within {limit:?}");
}

#[test]
fn publish_and_record_through_a_relay_and_refuse_a_bad_token() {
    let secret = tmp("secret");
    std::fs::write(&secret, "a test secret that is long enough\n").unwrap();
    // The token command.
    let t = token(&secret, "r", "pub");
    assert!(t.starts_with("1.") && t.len() > 70, "{t}");
    // The relay.
    let mut serve = Proc(
        fba()
            .args(["serve", "--listen", "127.0.0.1:0", "--secret"])
            .arg(&secret)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut out = BufReader::new(serve.0.stdout.take().unwrap());
    let line = wait_line(&mut out, "listening on", Duration::from_secs(20));
    let addr = line
        .split_whitespace()
        .nth(4)
        .unwrap()
        .trim_end_matches(',')
        .to_string();
    let url = format!("ws://{addr}");
    // A stream to publish.
    let frames = demo_motion(DemoBody::Subset66, 75, 30.0);
    let (bytes, _) = encode(
        &frames,
        &EncoderConfig {
            frame_rate: 30.0,
            ..Default::default()
        },
    )
    .unwrap();
    let input = tmp("in.fba");
    std::fs::write(&input, &bytes).unwrap();
    let published = decode(&bytes).unwrap().frames;
    // The recorder first, then the publisher.
    let recording = tmp("rec.fba");
    let mut rec = Proc(
        fba()
            .args([
                "client", "--server", &url, "--room", "r", "--name", "rec", "--token",
            ])
            .arg(token(&secret, "r", "rec"))
            .arg("--record")
            .arg(&recording)
            .args(["--from", "pub"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut rec_err = BufReader::new(rec.0.stderr.take().unwrap());
    wait_line(&mut rec_err, "joined room r", Duration::from_secs(20));
    let t0 = Instant::now();
    let status = fba()
        .args([
            "client", "--server", &url, "--room", "r", "--name", "pub", "--token", &t,
        ])
        .arg("--publish")
        .arg(&input)
        .status()
        .unwrap();
    assert!(status.success());
    // Published live: 75 frames at 30 fps take 2.5 s.
    assert!(
        t0.elapsed() >= Duration::from_millis(2000),
        "{:?}",
        t0.elapsed()
    );
    std::thread::sleep(Duration::from_millis(300));
    signal(&rec.0, "-TERM");
    let t = Instant::now();
    let st = loop {
        if let Some(st) = rec.0.try_wait().unwrap() {
            break st;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "recorder did not stop"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(st.success());
    let recorded = decode(&std::fs::read(&recording).unwrap()).unwrap().frames;
    assert_eq!(recorded.len(), published.len());
    for (a, b) in recorded.iter().zip(&published) {
        assert_eq!(a.iter().collect::<Vec<_>>(), b.iter().collect::<Vec<_>>());
    }
    // A refused client: status 1 and the server's reason.
    let forged = token(&secret, "r", "somebody-else");
    let out = fba()
        .args([
            "client", "--server", &url, "--room", "r", "--name", "eve", "--token", &forged,
        ])
        .arg("--publish")
        .arg(&input)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not valid for this room and name") && err.contains("code 12"),
        "{err}"
    );
    // The relay is still there, and stops on SIGTERM.
    signal(&serve.0, "-TERM");
    let t = Instant::now();
    while serve.0.try_wait().unwrap().is_none() {
        assert!(t.elapsed() < Duration::from_secs(10), "relay did not stop");
        std::thread::sleep(Duration::from_millis(50));
    }
}
