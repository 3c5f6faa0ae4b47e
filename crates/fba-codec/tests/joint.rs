//! Joint level choice (`EncoderConfig::sensitivity`): the levels of a frame chosen together
//! for the smallest object-space error. Measured with the error metric of EVALUATION.md on
//! generated motion of the default body.

use std::sync::Arc;

use fba_body::metric::{ErrorAccumulator, VertexSensitivity, measured_joints};
use fba_body::skeleton::Skeleton;
use fba_codec::{EncoderConfig, JOINT_MAX_QUANT, SensitivityRef, decode, encode, quant::qstep};
use fba_core::BapFrame;
use fba_core::demo::{DemoBody, demo_motion};

fn sensitivity(body: &Skeleton, frames: &[BapFrame]) -> SensitivityRef {
    SensitivityRef(Arc::new(VertexSensitivity::new(
        body.clone(),
        measured_joints(frames[0].mask()),
    )))
}

/// Bytes, p99 and max vertex error (cm), and the decoded frames.
fn run(frames: &[BapFrame], cfg: &EncoderConfig) -> (usize, f64, f64, Vec<BapFrame>) {
    let body = Skeleton::hanim();
    let (bytes, _) = encode(frames, cfg).unwrap();
    let back = decode(&bytes).unwrap().frames;
    let mut acc = ErrorAccumulator::new(measured_joints(frames[0].mask()));
    for (r, d) in frames.iter().zip(&back) {
        acc.add(&body, r, d);
    }
    let e = acc.stats();
    (bytes.len(), e.p99_cm, e.max_cm, back)
}

/// At every step up to `JOINT_MAX_QUANT`, offline and live: a lower p99 and max; at `bap_quant`
/// 1 within 2 % of the bits, and at 2, 4 and 8 both fewer bits and a lower p99 than rounding
/// at half the step (the rate–distortion curve moves down, not just along).
#[test]
fn joint_levels_lower_the_vertex_error_at_a_few_more_bits() {
    let fps = 25.0;
    let frames = demo_motion(DemoBody::Full, 250, fps);
    let body = Skeleton::hanim();
    for low_delay in [false, true] {
        let mut finer: Option<(usize, f64)> = None;
        for q in [1u8, 2, 4, 8] {
            let plain = EncoderConfig {
                bap_quant: q,
                frame_rate: fps,
                low_delay,
                ..Default::default()
            };
            let joint = EncoderConfig {
                sensitivity: Some(sensitivity(&body, &frames)),
                ..plain.clone()
            };
            let (b0, p0, m0, _) = run(&frames, &plain);
            let (b1, p1, m1, back) = run(&frames, &joint);
            eprintln!(
                "q{q} low delay {low_delay}: {b0} -> {b1} bytes, p99 {p0:.4} -> {p1:.4} cm, \
                 max {m0:.4} -> {m1:.4} cm"
            );
            assert!(p1 <= 0.85 * p0, "q{q}: p99 {p0:.4} -> {p1:.4}");
            assert!(m1 <= m0, "q{q}: max {m0:.4} -> {m1:.4}");
            match finer {
                None => assert!(b1 as f64 <= 1.02 * b0 as f64, "q{q}: {b0} -> {b1} bytes"),
                Some((bf, pf)) => assert!(
                    b1 < bf && p1 < pf,
                    "q{q} joint {b1} bytes / p99 {p1:.4} against rounding at half the step \
                     {bf} / {pf:.4}"
                ),
            }
            finer = Some((b0, p0));
            // Every level within one step of the nearest: each value within 1.5 steps.
            for (f, d) in frames.iter().zip(&back) {
                for (id, v) in f.iter() {
                    let s = qstep(id, q);
                    let e = (v as i64 - d.value_or_default(id) as i64).abs();
                    assert!(
                        2 * e <= 3 * s,
                        "q{q} frame {} BAP {}: off by {e}, step {s}",
                        f.number,
                        id.index()
                    );
                }
            }
        }
    }
}

#[test]
fn joint_levels_leave_coarse_steps_alone() {
    let fps = 25.0;
    let frames = demo_motion(DemoBody::Full, 100, fps);
    let body = Skeleton::hanim();
    for q in [JOINT_MAX_QUANT + 1, 16, 31] {
        let plain = EncoderConfig {
            bap_quant: q,
            frame_rate: fps,
            ..Default::default()
        };
        let joint = EncoderConfig {
            sensitivity: Some(sensitivity(&body, &frames)),
            ..plain.clone()
        };
        assert_eq!(
            encode(&frames, &plain).unwrap().0,
            encode(&frames, &joint).unwrap().0,
            "q{q}"
        );
    }
}
