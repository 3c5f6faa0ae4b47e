//! `fba chat --server` as real processes on 127.0.0.1: a relay, a recorder of the room and the
//! live actor with a piped standard input. The recorder must have received the actor's frames
//! while the conversation is still going on (live, not published after the end), the actor must
//! leave by itself once its input ends, and the recording must decode to the frames it wrote
//! with -o, the greeting's wave moving the right arm.

mod support;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use fba_codec::decode;
use fba_codec::planes::PlaneSplitter;
use fba_core::{BapFrame, BapId};
use support::{Proc, fba, lines_of, recorder, relay, signal, token, wait_exit, wait_line};

/// Longest any single step may take.
const STEP: Duration = Duration::from_secs(10);
/// The whole test.
const TOTAL: Duration = Duration::from_secs(30);

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fba-chat-live-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Planes in the recording so far (the recorder flushes plane by plane).
fn planes_recorded(path: &Path) -> usize {
    let bytes = std::fs::read(path).unwrap_or_default();
    PlaneSplitter::new()
        .push(&bytes)
        .map(|p| p.len())
        .unwrap_or(0)
}

fn range_of(frames: &[BapFrame], b: BapId) -> i64 {
    let vs = frames.iter().map(|f| f.value_or_default(b) as i64);
    vs.clone().max().unwrap_or(0) - vs.min().unwrap_or(0)
}

#[test]
fn chat_performs_live_in_a_relay_room_turn_by_turn() {
    let start = Instant::now();
    let secret = tmp("secret");
    std::fs::write(&secret, "a test secret that is long enough\n").unwrap();
    let (mut serve, url) = relay(&secret, STEP);

    // The recorder of the actor, in the room first.
    let recording = tmp("rec.fba");
    let mut rec = recorder(&url, &secret, "r", "actor", &recording, STEP);

    // The live actor.
    let performed = tmp("performed.fba");
    let mut chat = Proc(
        fba()
            .args([
                "chat", "--seed", "1", "--server", &url, "--room", "r", "--name", "actor",
                "--token",
            ])
            .arg(token(&secret, "r", "actor"))
            .arg("-o")
            .arg(&performed)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut stdin = chat.0.stdin.take().unwrap();
    let replies = lines_of(chat.0.stdout.take().unwrap());
    let chat_err = lines_of(chat.0.stderr.take().unwrap());
    wait_line(&chat_err, "joined room r as actor", STEP);
    let greeting = wait_line(&replies, "actor:", STEP);

    // A line typed: answered at once, while the body keeps streaming.
    stdin.write_all(b"hello\n").unwrap();
    stdin.flush().unwrap();
    let t = Instant::now();
    let reply = wait_line(&replies, "actor:", STEP);
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "the reply took {:?}",
        t.elapsed()
    );
    // Live: the recorder has the actor's planes before the conversation ends.
    let t = Instant::now();
    while planes_recorded(&recording) < 10 {
        assert!(
            t.elapsed() < STEP,
            "the recorder received only {} planes while the chat went on",
            planes_recorded(&recording)
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // A second line, written only once the recording has grown.
    stdin.write_all(b"I remember my mother\n").unwrap();
    stdin.flush().unwrap();
    wait_line(&replies, "actor:", STEP);
    let before_end = planes_recorded(&recording);
    drop(stdin);

    // The end of input: the actor finishes its reply and an idle moment, then leaves.
    let st = wait_exit(&mut chat, "fba chat", Duration::from_secs(15));
    let err: Vec<String> = chat_err.try_iter().collect();
    assert!(st.success(), "fba chat failed: {err:?}");
    assert!(
        err.iter().any(|l| l.contains("left room r")),
        "fba chat did not leave the room: {err:?}"
    );
    std::thread::sleep(Duration::from_millis(300));
    signal(&rec.0, "-TERM");
    assert!(wait_exit(&mut rec, "the recorder", STEP).success());

    let recorded = decode(&std::fs::read(&recording).unwrap()).unwrap().frames;
    assert!(
        recorded.len() > before_end,
        "frames kept coming after the last line: {} then {}",
        before_end,
        recorded.len()
    );
    // At 25 fps, the greeting, two replies and the idle tails take some seconds.
    assert!(recorded.len() >= 75, "{} frames", recorded.len());
    // -o has the frames that were published, one for one.
    let written = decode(&std::fs::read(&performed).unwrap()).unwrap().frames;
    assert_eq!(written.len(), recorded.len());
    // The greeting waves the right arm (shoulder flexion, BAP 33; elbow, BAP 39): more than
    // 0.3 rad of motion (1e-5 rad per BAP unit).
    let arm = [33u16, 39].map(|i| range_of(&recorded, BapId::new(i).unwrap()));
    assert!(
        arm.iter().any(|&r| r > 30_000),
        "right arm ranges {arm:?} (greeting {greeting:?}, reply {reply:?})"
    );
    // The recording decodes to the performed motion within the coding error (0.05 rad).
    for (a, b) in recorded.iter().zip(&written) {
        for i in [33u16, 39, 49, 50] {
            let id = BapId::new(i).unwrap();
            let d = (a.value_or_default(id) - b.value_or_default(id)).abs();
            assert!(d < 5_000, "BAP {i} differs by {d} at frame {}", a.number);
        }
    }
    signal(&serve.0, "-TERM");
    wait_exit(&mut serve, "the relay", STEP);
    assert!(start.elapsed() < TOTAL, "took {:?}", start.elapsed());
}
