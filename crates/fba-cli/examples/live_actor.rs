//! Low-delay rate control on the chatting actor: idle behaviour, then gestures timed to its
//! replies, coded live at a target rate; prints the rate, the p99 / max vertex error (3 cm shell,
//! default body, every joint) and what the rate control did (BENCHMARKS.md, *low delay*).
//!
//! ```sh
//! cargo run --release -p fba-cli --example live_actor            # 40 s, 186 BAPs, 6 kbit/s
//! cargo run --release -p fba-cli --example live_actor -- FILE.bap [KBPS]
//! ```
//!
//! With a `.bap` file (e.g. `fba chat --seed 1 -o FILE.bap` from piped lines), its frames and
//! mask are coded instead of the built-in conversation.

use fba_body::metric::{ErrorAccumulator, lever_arms};
use fba_body::skeleton::{NUM_JOINTS, Skeleton};
use fba_codec::{EncoderConfig, decode, worst_window_kbps};
use fba_control::actor::Actor;
use fba_core::BapFrame;
use fba_core::demo::DemoBody;

/// The built-in conversation: 40 s at 25 fps, every standard BAP coded (as in `fba demo`).
fn conversation(fps: f64) -> Vec<BapFrame> {
    let mask = DemoBody::Full.mask();
    let mut actor = Actor::with_default_script(1).expect("the built-in script");
    let lines = [
        "Hello, who are you?",
        "I feel a bit tired today",
        "Do you like dancing?",
        "yes",
        "no",
        "maybe",
        "bye",
    ];
    actor.converse(&lines, 1000, fps, &mask, 2.0)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (frames, fps, kbps) = match args.first() {
        Some(path) => {
            let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
            let f = fba_formats::read_bap(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
            let kbps = args.get(1).map(|k| k.parse().expect("KBPS")).unwrap_or(6.0);
            (fba_core::frame::hold_absent(&f.frames), f.frame_rate, kbps)
        }
        None => (conversation(25.0), 25.0, 6.0),
    };
    let body = Skeleton::hanim();
    // Both level choices in one run: each BAP rounded alone, and the joint choice live
    // senders use (`fba client --publish`, `fba chat --server`, the demo world).
    for (name, joint) in [("nearest", false), ("joint", true)] {
        let cfg = EncoderConfig {
            frame_rate: fps,
            low_delay: true,
            target_kbps: Some(kbps),
            weights: Some(lever_arms(&body)),
            sensitivity: joint.then(|| {
                fba_codec::SensitivityRef(std::sync::Arc::new(
                    fba_body::metric::VertexSensitivity::animated(body.clone()),
                ))
            }),
            ..Default::default()
        };
        let mut enc = fba_codec::Encoder::new(cfg).expect("config");
        let (mut sizes, mut out) = (Vec::new(), Vec::new());
        for f in &frames {
            enc.push_frame(f).expect("encode");
            let b = enc.take_bytes();
            sizes.push(b.len());
            out.extend(b);
        }
        let (rest, rep) = enc.finish().expect("finish");
        out.extend(rest);
        let back = decode(&out).expect("decode");
        let mut acc = ErrorAccumulator::new((0..NUM_JOINTS).collect());
        for (r, d) in frames.iter().zip(&back.frames) {
            acc.add(&body, r, d);
        }
        let e = acc.stats();
        println!(
            "{name} levels: {} frames, {} BAPs, target {kbps} kbit/s: {:.2} kbit/s, worst 2-s \
             window {:.2}× the target; p99 {:.2} cm, max {:.2} cm; intra planes {}, frames \
             repeated {} (for the window {}), BAPs held {}, levels held to their range {}",
            frames.len(),
            frames[0].mask().count(),
            8.0 * out.len() as f64 / (frames.len() as f64 / fps) / 1000.0,
            worst_window_kbps(&sizes, fps, 2.0) / kbps,
            e.p99_cm,
            e.max_cm,
            rep.intra_planes,
            rep.skipped_frames,
            rep.window_skips,
            rep.window_holds,
            rep.catch_up
        );
    }
}
