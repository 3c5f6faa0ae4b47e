//! Real `fba` processes for the relay tests (tests/net.rs, tests/chat_live.rs): the binary, a
//! child killed on drop, signals, tokens, a relay on 127.0.0.1:0, and lines of a child's output
//! read on a thread of their own so that every wait is bounded.

// Each test crate includes this module and uses a part of it.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The `fba` binary under test.
pub fn fba() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fba"))
}

/// Kills a child on drop (a failing test leaves no process behind).
pub struct Proc(pub Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Sends `sig` (`-TERM`, `-INT`) to a child.
pub fn signal(child: &Child, sig: &str) {
    let _ = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status();
}

/// Waits for a child to exit, up to `limit`.
pub fn wait_exit(p: &mut Proc, what: &str, limit: Duration) -> ExitStatus {
    let t = Instant::now();
    loop {
        if let Some(st) = p.0.try_wait().unwrap() {
            return st;
        }
        assert!(t.elapsed() < limit, "{what} did not exit within {limit:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// An access token of `fba token` for `room` and `name`, valid ten minutes.
pub fn token(secret: &Path, room: &str, name: &str) -> String {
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

/// The lines of a child's output, read on a thread of their own.
pub fn lines_of(r: impl Read + Send + 'static) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(r).lines() {
            let Ok(l) = l else { break };
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

/// Waits for a line containing `what`, up to `limit`.
pub fn wait_line(rx: &mpsc::Receiver<String>, what: &str, limit: Duration) -> String {
    let t = Instant::now();
    let mut seen = Vec::new();
    while let Some(left) = limit.checked_sub(t.elapsed()) {
        match rx.recv_timeout(left) {
            Ok(l) if l.contains(what) => return l,
            Ok(l) => seen.push(l),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                panic!("the output ended without a line with {what:?}; it said: {seen:?}")
            }
            Err(mpsc::RecvTimeoutError::Timeout) => break,
        }
    }
    panic!("no line with {what:?} within {limit:?}; the output said: {seen:?}");
}

/// `fba serve` on 127.0.0.1:0 with `secret`, up within `limit`; the process and its URL.
pub fn relay(secret: &Path, limit: Duration) -> (Proc, String) {
    let mut serve = Proc(
        fba()
            .args(["serve", "--listen", "127.0.0.1:0", "--secret"])
            .arg(secret)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let lines = lines_of(serve.0.stdout.take().unwrap());
    let line = wait_line(&lines, "listening on", limit);
    let addr = line
        .split_whitespace()
        .nth(4)
        .unwrap()
        .trim_end_matches(',')
        .to_string();
    assert!(addr.starts_with("127.0.0.1:"), "{line}");
    (serve, format!("ws://{addr}"))
}

/// `fba client --record out --from from` in room `room` as `rec`, in the room within `limit`.
pub fn recorder(
    url: &str,
    secret: &Path,
    room: &str,
    from: &str,
    out: &Path,
    limit: Duration,
) -> Proc {
    let mut rec = Proc(
        fba()
            .args(["client", "--server", url, "--room", room, "--name", "rec"])
            .arg("--token")
            .arg(token(secret, room, "rec"))
            .arg("--record")
            .arg(out)
            .args(["--from", from])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let err = lines_of(rec.0.stderr.take().unwrap());
    wait_line(&err, &format!("joined room {room}"), limit);
    rec
}
