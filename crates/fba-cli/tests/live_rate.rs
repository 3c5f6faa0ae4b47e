//! Low-delay rate control on the content live avatars send: the chatting actor (idle
//! breathing and glances, then gestures timed to its replies), 186 BAPs at 6 kbit/s as in the
//! demo world. A gesture after a still moment is what a history-priced live encoder predicts
//! worst; this holds the 2-second windows and the error together.

use fba_body::metric::{ErrorAccumulator, lever_arms};
use fba_body::skeleton::{NUM_JOINTS, Skeleton};
use fba_codec::{Encoder, EncoderConfig, decode};
use fba_control::actor::Actor;
use fba_core::demo::DemoBody;

#[test]
fn a_chatting_actor_keeps_its_windows_and_its_gestures_at_6_kbps() {
    let fps = 25.0;
    let mask = DemoBody::Full.mask();
    let mut actor = Actor::with_default_script(1).unwrap();
    let lines = [
        "Hello, who are you?",
        "I feel a little tired today.",
        "Maybe I work too much.",
        "Yes, I think so.",
    ];
    let frames = actor.converse(&lines, 600, fps, &mask, 2.0);
    let body = Skeleton::hanim();
    let target = 6.0;
    let mut enc = Encoder::new(EncoderConfig {
        frame_rate: fps,
        low_delay: true,
        target_kbps: Some(target),
        weights: Some(lever_arms(&body)),
        ..Default::default()
    })
    .unwrap();
    let (mut sizes, mut out) = (Vec::new(), Vec::new());
    for f in &frames {
        enc.push_frame(f).unwrap();
        let b = enc.take_bytes();
        sizes.push(b.len());
        out.extend(b);
    }
    out.extend(enc.finish().unwrap().0);
    let back = decode(&out).unwrap();
    assert_eq!(back.frames.len(), frames.len());
    let ratio = fba_codec::worst_window_kbps(&sizes, fps, 2.0) / target;
    assert!(ratio <= 1.10, "worst 2-s window {ratio:.3}× the target");
    let mut acc = ErrorAccumulator::new((0..NUM_JOINTS).collect());
    for (r, d) in frames.iter().zip(&back.frames) {
        acc.add(&body, r, d);
    }
    let e = acc.stats();
    // Measured 1.2 cm on this 24-s conversation; before the first period was made whole for
    // large intra planes, the greeting's wave was repeated away (p99 47 cm, max 110 cm).
    assert!(
        e.p99_cm <= 3.0,
        "p99 {:.2} cm, max {:.2} cm",
        e.p99_cm,
        e.max_cm
    );
}
