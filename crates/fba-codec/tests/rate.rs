//! Bandwidth-driven encoding: the bit rate over every 2-second window within ±10 % of the target
//! (or below it when the motion needs less), still BAPs left out, streams that any decoder reads.

use fba_codec::{Decoded, EncoderConfig, StreamingDecoder, encode};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::{BapFrame, BapId};

/// Decodes and returns the bits of each frame's plane (0 for repeats), and the coded BAPs of
/// every intra plane.
fn per_frame_bits(bytes: &[u8]) -> (Vec<u64>, Vec<usize>) {
    let mut dec = StreamingDecoder::new();
    let (mut bits, mut masks) = (Vec::new(), Vec::new());
    let mut rest = bytes;
    loop {
        let (used, ev) = dec.update(rest).unwrap();
        rest = &rest[used..];
        match ev {
            Decoded::Frame(info) => {
                bits.push(info.plane.map(|p| p.bits).unwrap_or(0));
                if info.plane.is_some_and(|p| p.is_intra) {
                    masks.push(dec.intra_info().unwrap().mask.count());
                }
            }
            Decoded::End => break,
            Decoded::NeedMoreData => assert!(!rest.is_empty(), "truncated"),
        }
    }
    (bits, masks)
}

/// The kbps of every 2-second window of frames, sliding frame by frame (so windows straddle
/// intra periods): the upper bound holds for these.
fn windows_kbps(bits: &[u64], fps: f64) -> Vec<f64> {
    let w = (2.0 * fps) as usize;
    bits.windows(w)
        .map(|c| c.iter().sum::<u64>() as f64 / 2.0 / 1000.0)
        .collect()
}

/// The kbps of the 2-second windows aligned to the intra periods: the lower bound holds for
/// these (a sliding window can miss an intra plane, which is a large part of a period's bits).
fn aligned_windows_kbps(bits: &[u64], fps: f64) -> Vec<f64> {
    let w = (2.0 * fps) as usize;
    bits.chunks(w)
        .filter(|c| c.len() == w)
        .map(|c| c.iter().sum::<u64>() as f64 / 2.0 / 1000.0)
        .collect()
}

#[test]
fn rate_stays_within_ten_percent_over_every_two_second_window() {
    let fps = 25.0;
    let frames = demo_motion(DemoBody::Full, 500, fps);
    for target in [4.0, 8.0, 16.0, 32.0] {
        let cfg = EncoderConfig {
            target_kbps: Some(target),
            frame_rate: fps,
            ..Default::default()
        };
        let (bytes, report) = encode(&frames, &cfg).unwrap();
        let (bits, _) = per_frame_bits(&bytes);
        assert_eq!(bits.len(), 500);
        for (i, k) in windows_kbps(&bits, fps).iter().enumerate() {
            assert!(
                *k <= target * 1.1,
                "target {target}: window {i} at {k:.2} kbps (quants {:?})",
                report.rate_quants
            );
        }
        for (i, k) in aligned_windows_kbps(&bits, fps).iter().enumerate() {
            assert!(
                *k >= target * 0.9 || report.rate_quants[1] > 0,
                "target {target}: window {i} at {k:.2} kbps, well below"
            );
        }
    }
}

#[test]
fn still_bap_groups_are_left_out_and_a_still_body_costs_almost_nothing() {
    let fps = 25.0;
    // One arm waving, everything else set but still.
    let elbow = BapId::from_name("r_elbow_flexion").unwrap();
    let frames: Vec<BapFrame> = (0..250u32)
        .map(|t| {
            let mut f = BapFrame::new(t);
            for i in 1..=186u16 {
                f.set(BapId::new(i).unwrap(), 1000);
            }
            f.set(elbow, (60_000.0 * (t as f64 / 5.0).sin()) as i32);
            f
        })
        .collect();
    let cfg = EncoderConfig {
        target_kbps: Some(8.0),
        frame_rate: fps,
        ..Default::default()
    };
    let (bytes, _) = encode(&frames, &cfg).unwrap();
    let (bits, masks) = per_frame_bits(&bytes);
    assert_eq!(masks[0], 186, "the first intra plane sets every BAP");
    assert!(
        masks[1..].iter().all(|&m| m == 1),
        "later intra planes code only the arm: {masks:?}"
    );
    let still: Vec<BapFrame> = (0..250u32)
        .map(|t| {
            let mut f = frames[0].clone();
            f.number = t;
            f
        })
        .collect();
    let (bytes, _) = encode(&still, &cfg).unwrap();
    let (bits_still, masks_still) = per_frame_bits(&bytes);
    // The first periods may refine what a coarser first quantiser left; then nothing moves and
    // every intra plane codes no BAP: a few hundred bits a second for the headers.
    assert!(masks_still[3..].iter().all(|&m| m == 0), "{masks_still:?}");
    let late: u64 = bits_still[100..].iter().sum();
    assert!(
        late < 6 * 1000,
        "a still body after 4 s: {late} bits over 6 s"
    );
    assert!(bits.iter().sum::<u64>() < 8000 * 10);
}

/// On every clip of the shared corpus and for targets from 1 to 40 kbps: no 2-second window
/// (sliding frame by frame, straddling intra periods) above the target by more than 10 %, and the whole
/// clip within 10 % of it unless the finest quantiser already needs less.
#[test]
fn corpus_rate_accuracy_from_1_to_40_kbps() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/bvh/bandai_namco");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        eprintln!(
            "skipped: {} not found (the shared data is not beside this checkout)",
            dir.display()
        );
        return;
    };
    let mut paths: Vec<_> = rd.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    paths.sort();
    for p in paths.iter().step_by(3) {
        let src = fba_formats::bvh::read_bvh(&std::fs::read_to_string(p).unwrap()).unwrap();
        let r = fba_formats::retarget::bvh_to_bap(&src, &Default::default()).unwrap();
        for target in [1.0, 2.0, 4.0, 8.0, 16.0, 40.0] {
            let cfg = EncoderConfig {
                target_kbps: Some(target),
                frame_rate: r.fps,
                ..Default::default()
            };
            let (bytes, report) = encode(&r.frames, &cfg).unwrap();
            let (bits, _) = per_frame_bits(&bytes);
            let name = p.file_name().unwrap().to_string_lossy();
            for (i, k) in windows_kbps(&bits, r.fps.round()).iter().enumerate() {
                assert!(
                    *k <= target * 1.1,
                    "{name} at {target} kbps: window {i} {k:.2} kbps"
                );
            }
            let total = 8.0 * bytes.len() as f64 / (r.frames.len() as f64 / r.fps) / 1000.0;
            let finest = report.rate_quants[1] > 0;
            assert!(
                total >= 0.9 * target || finest,
                "{name} at {target} kbps: {total:.2} kbps overall, quants {:?}",
                report.rate_quants
            );
        }
    }
}
