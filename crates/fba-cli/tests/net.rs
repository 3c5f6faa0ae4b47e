//! `fba serve`, `fba token` and `fba client` as real processes on 127.0.0.1: a publisher and a
//! recorder through a relay, the recording decoding to exactly the published frames, and a
//! refused client exiting with status 1 and the server's reason.

mod support;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use fba_codec::{EncoderConfig, decode, encode};
use fba_core::demo::{DemoBody, demo_motion};
use support::{fba, recorder, relay, signal, token, wait_exit};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fba-net-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn publish_and_record_through_a_relay_and_refuse_a_bad_token() {
    let secret = tmp("secret");
    std::fs::write(&secret, "a test secret that is long enough\n").unwrap();
    // The token command.
    let t = token(&secret, "r", "pub");
    assert!(t.starts_with("1.") && t.len() > 70, "{t}");
    // The relay.
    let (mut serve, url) = relay(&secret, Duration::from_secs(20));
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
    let mut rec = recorder(
        &url,
        &secret,
        "r",
        "pub",
        &recording,
        Duration::from_secs(20),
    );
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
    let st = wait_exit(&mut rec, "the recorder", Duration::from_secs(10));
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
    wait_exit(&mut serve, "the relay", Duration::from_secs(10));
}
