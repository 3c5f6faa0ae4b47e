//! Shared helpers of the codec tests.
#![allow(dead_code)]

use fba_codec::{EncodeReport, EncoderConfig, decode, encode, quant::qstep};
use fba_core::BapFrame;
use fba_core::bap::FULL_TURN;
use fba_core::frame::hold_absent;
use std::path::PathBuf;

/// `../shared/<rel>` beside the checkout, or `None` with a printed reason.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared")
        .join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} not found (the shared data is not beside this checkout)",
            p.display()
        );
        None
    }
}

/// Every `.bap` text file of the shared samples and of the vectors' inputs, read.
pub fn sample_files() -> Vec<(String, fba_formats::BapFile)> {
    let mut out = Vec::new();
    for (dir, filter) in [("data/bap", ".bap"), ("spec/vectors", ".bap")] {
        let Some(d) = shared(dir) else { continue };
        let mut names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .collect();
        names.sort();
        for p in names {
            let n = p.file_name().unwrap().to_string_lossy().to_string();
            if !n.ends_with(filter) || n.ends_with(".decoded.bap") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            out.push((n, fba_formats::read_bap(&text).unwrap()));
        }
    }
    out
}

/// Encodes, decodes and checks the decoded frames against the held input: same count, same
/// masks, every value within half a step (angles modulo a full turn when the encoder wrapped).
pub fn round_trip(frames: &[BapFrame], cfg: &EncoderConfig) -> (Vec<u8>, EncodeReport) {
    let (bytes, report) = encode(frames, cfg).unwrap_or_else(|e| panic!("encode: {e}"));
    let back = decode(&bytes).unwrap_or_else(|e| panic!("decode: {e}"));
    let want = hold_absent(frames);
    assert_eq!(back.frames.len(), want.len(), "frame count");
    assert_eq!(back.stats.frames, want.len() as u64);
    assert_eq!(report.clipped, 0, "nothing should need clipping here");
    for (i, (g, w)) in back.frames.iter().zip(&want).enumerate() {
        assert_eq!(g.number as usize, i);
        assert_eq!(g.mask(), w.mask(), "mask of frame {i}");
        for (id, v) in w.iter() {
            let q = if cfg.bap_quant == 0 && report.quant_fallbacks > 0 {
                1
            } else {
                cfg.bap_quant
            };
            let half = qstep(id, q) / 2;
            let got = g.get(id).unwrap() as i64;
            let mut err = (got - v as i64).abs();
            if id.is_angle() && report.wrapped > 0 {
                let turns = (err as f64 / FULL_TURN).round();
                err = (err as f64 - turns * FULL_TURN).abs().round() as i64;
            }
            if cfg.bap_quant == 0 && report.quant_fallbacks == 0 {
                assert_eq!(err, 0, "{id} frame {i}: unquantised must be exact");
            }
            // With a fallback some periods are exact and some at step 1: bound by the coarser.
            assert!(
                err <= half.max(0),
                "{id} frame {i}: {got} vs {v} (err {err} > {half})"
            );
        }
    }
    (bytes, report)
}
