//! Low-delay encoding (`EncoderConfig::low_delay`): every frame's plane leaves the encoder when
//! the frame arrives, decodes within half a step, and holds the bit rate from the frames seen.

use fba_codec::{Decoded, Encoder, EncoderConfig, StreamingDecoder, decode, quant::qstep};
use fba_core::BapFrame;
use fba_core::demo::{DemoBody, demo_motion};

#[test]
fn low_delay_decodes_within_half_a_step() {
    let fps = 25.0;
    let frames = demo_motion(DemoBody::Full, 300, fps);
    for q in [1u8, 2, 8, 31] {
        let cfg = EncoderConfig {
            bap_quant: q,
            frame_rate: fps,
            low_delay: true,
            ..Default::default()
        };
        let (bytes, report) = fba_codec::encode(&frames, &cfg).unwrap();
        let back = decode(&bytes).unwrap();
        assert_eq!(back.frames.len(), frames.len(), "q {q}");
        assert_eq!(report.clipped, 0);
        for (t, (a, b)) in frames.iter().zip(&back.frames).enumerate() {
            for (id, v) in a.iter() {
                let d = (b.value_or_default(id) as i64 - v as i64).abs();
                assert!(
                    d <= qstep(id, q) / 2,
                    "q {q} frame {t} {}: {v} decoded {}",
                    id.info().name,
                    b.value_or_default(id)
                );
            }
        }
    }
}

/// Every frame's plane leaves the encoder with that frame: after frame `t` is pushed, the bytes
/// taken so far decode to at least `t` frames (the last plane's partial byte may wait for the
/// next one), against one intra period of delay offline. With a rate, skipped frames (repeats)
/// are counted only when the next plane arrives.
#[test]
fn low_delay_output_follows_each_frame() {
    let fps = 25.0;
    let frames = demo_motion(DemoBody::Subset66, 120, fps);
    for (low_delay, target) in [(true, None), (true, Some(8.0)), (false, None)] {
        let mut enc = Encoder::new(EncoderConfig {
            frame_rate: fps,
            low_delay,
            target_kbps: target,
            ..Default::default()
        })
        .unwrap();
        let mut dec = StreamingDecoder::new();
        let mut pending: Vec<u8> = Vec::new();
        let mut decoded = 0usize;
        let mut worst_lag = 0usize;
        for (t, f) in frames.iter().enumerate() {
            enc.push_frame(f).unwrap();
            pending.extend(enc.take_bytes());
            loop {
                let (used, ev) = dec.update(&pending).unwrap();
                pending.drain(..used);
                match ev {
                    Decoded::Frame(_) => decoded += 1,
                    Decoded::NeedMoreData | Decoded::End => break,
                }
            }
            worst_lag = worst_lag.max(t + 1 - decoded);
        }
        if low_delay && target.is_none() {
            assert!(worst_lag <= 1, "{worst_lag} frames behind");
        } else if low_delay {
            // Frames skipped for the rate are repeats of the one shown, announced by the next
            // plane: the picture is not late, the count is.
            assert!(
                worst_lag <= 1 + 8,
                "target {target:?}: {worst_lag} frames behind"
            );
        } else {
            assert!(worst_lag >= 24, "offline buffers a period: {worst_lag}");
        }
    }
}

/// With a rate and no look-ahead: the stream stays near the target once the first periods have
/// shown the motion, every frame is decoded, and BAPs that do not move are left out.
#[test]
fn low_delay_rate_stays_near_the_target() {
    let fps = 25.0;
    let frames = demo_motion(DemoBody::Full, 500, fps);
    for target in [4.0, 16.0, 32.0] {
        let cfg = EncoderConfig {
            frame_rate: fps,
            low_delay: true,
            target_kbps: Some(target),
            ..Default::default()
        };
        let (bytes, report) = fba_codec::encode(&frames, &cfg).unwrap();
        let back = decode(&bytes).unwrap();
        assert_eq!(back.frames.len(), frames.len());
        let kbps = 8.0 * bytes.len() as f64 / (frames.len() as f64 / fps) / 1000.0;
        assert!(
            kbps <= target * 1.15 && (kbps >= target * 0.85 || report.rate_quants[1] > 0),
            "target {target}: {kbps:.2} kbps, quants {:?}",
            report.rate_quants
        );
    }
}

/// Codes `frames` frame by frame at `cfg` (bytes counted when `take_bytes` hands them out),
/// checks that every frame decodes, and returns the worst 2-second window over `target` kbit/s.
fn worst_window(frames: &[BapFrame], cfg: &EncoderConfig, target: f64) -> f64 {
    let mut enc = Encoder::new(cfg.clone()).unwrap();
    let (mut sizes, mut out) = (Vec::new(), Vec::new());
    for f in frames {
        enc.push_frame(f).unwrap();
        let b = enc.take_bytes();
        sizes.push(b.len());
        out.extend(b);
    }
    out.extend(enc.finish().unwrap().0);
    assert_eq!(decode(&out).unwrap().frames.len(), frames.len());
    fba_codec::worst_window_kbps(&sizes, cfg.frame_rate, 2.0) / target
}

/// With a rate and no look-ahead, no 2-second window of output (bytes counted when
/// `take_bytes` hands them out, frame by frame) goes over the target by more than 10 %, on
/// generated motion with known content: a still body, one arm waving, the whole body moving.
#[test]
fn low_delay_windows_stay_within_the_target() {
    let fps = 25.0;
    let still = vec![demo_motion(DemoBody::Full, 1, fps)[0].clone(); 400];
    let mut arm = demo_motion(DemoBody::Full, 400, fps);
    // Only the right arm moves: every other BAP keeps its first value.
    let first = arm[0].clone();
    for f in arm.iter_mut() {
        let ids: Vec<_> = f.iter().map(|(id, _)| id).collect();
        for id in ids {
            if !id.info().name.starts_with("r_") || id.info().name.contains("hip") {
                f.set(id, first.value_or_default(id));
            }
        }
    }
    let full = demo_motion(DemoBody::Full, 400, fps);
    for (name, frames) in [("still", &still), ("arm", &arm), ("full", &full)] {
        for target in [2.0, 4.0, 8.0, 16.0, 32.0] {
            let cfg = EncoderConfig {
                frame_rate: fps,
                low_delay: true,
                target_kbps: Some(target),
                ..Default::default()
            };
            let ratio = worst_window(frames, &cfg, target);
            assert!(
                ratio <= 1.10,
                "{name} at {target} kbit/s: worst window {ratio:.3}×"
            );
        }
    }
}

/// With a rate and nothing seen yet, the first period is priced on a stand-in history of
/// typical motion, so a moving body is not coded at the coarsest quantiser until a real
/// history exists: its first second decodes about as closely as the seconds after it.
#[test]
fn low_delay_first_period_is_not_a_blind_guess() {
    let fps = 25.0;
    let frames = demo_motion(DemoBody::Full, 250, fps);
    for target in [8.0, 16.0] {
        let cfg = EncoderConfig {
            frame_rate: fps,
            low_delay: true,
            target_kbps: Some(target),
            ..Default::default()
        };
        let (bytes, _) = fba_codec::encode(&frames, &cfg).unwrap();
        let back = decode(&bytes).unwrap();
        let mean_err = |range: std::ops::Range<usize>| {
            let (mut sum, mut n) = (0.0, 0usize);
            for i in range {
                for (id, v) in frames[i].iter() {
                    let d = back.frames[i].value_or_default(id);
                    sum += (v as f64 - d as f64).abs();
                    n += 1;
                }
            }
            sum / n as f64
        };
        let (start, rest) = (mean_err(0..25), mean_err(25..250));
        eprintln!("{target} kbit/s: first second {start:.0}, later {rest:.0} (1e-5 rad / mm)");
        assert!(
            start <= 2.0 * rest,
            "{target} kbit/s: first second's mean error {start:.0} against {rest:.0} later"
        );
    }
}

/// A long clip at a rate so low that most BAPs are left out as still: when they start to move
/// they come back at the next intra plane, which is then larger than the one before; the window
/// check expects that (before, `dance-short` at 2 kbit/s with joint levels reached 1.10 × the
/// target). Low delay, both level choices, windows by emission.
#[test]
fn low_delay_windows_hold_when_left_out_baps_return() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/bvh/bandai_namco/dataset-1_dance-short_normal_001.bvh");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!(
            "skipped: {} not found (the shared data is not beside this checkout)",
            path.display()
        );
        return;
    };
    let src = fba_formats::bvh::read_bvh(&text).unwrap();
    let r = fba_formats::retarget::bvh_to_bap(&src, &Default::default()).unwrap();
    let frames = fba_core::frame::hold_absent(&r.frames);
    let body = r.bdp.skeleton();
    let sens = fba_codec::SensitivityRef(std::sync::Arc::new(
        fba_body::metric::VertexSensitivity::animated(body.clone()),
    ));
    for joint in [false, true] {
        let target = 2.0;
        let cfg = EncoderConfig {
            frame_rate: r.fps,
            low_delay: true,
            target_kbps: Some(target),
            weights: Some(fba_body::metric::lever_arms(&body)),
            sensitivity: joint.then(|| sens.clone()),
            ..Default::default()
        };
        let ratio = worst_window(&frames, &cfg, target);
        eprintln!("joint {joint}: worst window {ratio:.4}×");
        assert!(ratio <= 1.08, "joint {joint}: worst window {ratio:.4}×");
    }
}
