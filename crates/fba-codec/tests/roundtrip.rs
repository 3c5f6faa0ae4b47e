//! Encode → decode round trips on the shared samples and on random motion (proptest), chunking
//! independence, and the golden CRCs of the samples at `bap_quant` 1.

mod common;

use common::{round_trip, sample_files};
use fba_codec::{Decoded, EncoderConfig, StreamingDecoder, decode, encode};
use fba_core::{BapFrame, BapId};
use proptest::prelude::*;

fn cfg(q: u8, fps: f64) -> EncoderConfig {
    EncoderConfig {
        bap_quant: q,
        frame_rate: fps,
        ..Default::default()
    }
}

#[test]
fn samples_round_trip_at_every_tested_quantiser() {
    for (name, file) in sample_files() {
        for q in [0u8, 1, 2, 5, 12, 31] {
            for (starts, skip) in [(true, false), (false, true)] {
                let c = EncoderConfig {
                    plane_start_codes: starts,
                    skip_unchanged: skip,
                    ..cfg(q, file.frame_rate)
                };
                let (_bytes, report) = round_trip(&file.frames, &c);
                assert_eq!(report.frames as usize, file.frames.len(), "{name}");
            }
        }
    }
}

fn golden_path() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/samples_q1.crc32")
}

/// Any change to the bytes fba writes must be deliberate: regenerate with `FBA_BLESS=1`.
#[test]
fn golden_crcs_at_q1() {
    let mut lines = Vec::new();
    for (name, file) in sample_files() {
        let (bytes, _) = encode(&file.frames, &cfg(1, file.frame_rate)).unwrap();
        lines.push(format!(
            "{name}: {:08x} {}",
            crc32fast::hash(&bytes),
            bytes.len()
        ));
    }
    if lines.is_empty() {
        return;
    }
    let text = lines.join("\n") + "\n";
    if std::env::var_os("FBA_BLESS").is_some() {
        std::fs::create_dir_all(golden_path().parent().unwrap()).unwrap();
        std::fs::write(golden_path(), &text).unwrap();
        return;
    }
    let want =
        std::fs::read_to_string(golden_path()).expect("golden file; create it with FBA_BLESS=1");
    assert_eq!(
        text, want,
        "the encoded bytes changed: if deliberate, rerun with FBA_BLESS=1"
    );
}

fn decode_chunked(bytes: &[u8], cuts: &[usize]) -> Vec<BapFrame> {
    let mut dec = StreamingDecoder::new();
    let mut out = Vec::new();
    let mut at = 0;
    let mut bounds: Vec<usize> = cuts.iter().map(|&c| c % (bytes.len() + 1)).collect();
    bounds.sort();
    bounds.push(bytes.len());
    for b in bounds {
        let mut rest = &bytes[at..b.max(at)];
        at = b.max(at);
        loop {
            let (used, ev) = dec.update(rest).unwrap();
            rest = &rest[used..];
            match ev {
                Decoded::Frame(_) => out.push(dec.frame().clone()),
                Decoded::NeedMoreData if rest.is_empty() => break,
                Decoded::NeedMoreData => {}
                Decoded::End => break,
            }
        }
    }
    dec.finish().unwrap();
    out
}

#[test]
fn chunking_whole_byte_by_byte_and_random_give_the_same_frames() {
    for (name, file) in sample_files() {
        let (bytes, _) = encode(&file.frames, &cfg(3, file.frame_rate)).unwrap();
        let whole = decode(&bytes).unwrap().frames;
        let ones: Vec<usize> = (0..bytes.len()).collect();
        assert_eq!(decode_chunked(&bytes, &ones), whole, "{name} byte by byte");
        let mut seed = 0x9E37_79B9u64;
        let random: Vec<usize> = (0..20)
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                seed as usize
            })
            .collect();
        assert_eq!(decode_chunked(&bytes, &random), whole, "{name} random cuts");
    }
}

/// A random motion: a subset of BAPs, each a bounded random walk.
fn motion() -> impl Strategy<Value = (Vec<BapFrame>, u8, Option<u32>, bool, bool)> {
    (
        proptest::collection::btree_set(1u16..=296, 1..24),
        1usize..70,
        0u8..=31,
        proptest::option::of(1u32..40),
        any::<bool>(),
        any::<bool>(),
        any::<u64>(),
    )
        .prop_map(|(ids, n, q, period, starts, skip, seed)| {
            let mut s = seed | 1;
            let mut next = move || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                s
            };
            let ids: Vec<BapId> = ids.into_iter().map(|i| BapId::new(i).unwrap()).collect();
            let mut vals: Vec<i64> = ids
                .iter()
                .map(|_| (next() % 200_001) as i64 - 100_000)
                .collect();
            let frames = (0..n)
                .map(|t| {
                    let mut f = BapFrame::new(t as u32);
                    for (i, &id) in ids.iter().enumerate() {
                        let hold = next() % 4 == 0;
                        if !hold {
                            vals[i] += (next() % 8001) as i64 - 4000;
                        }
                        let v = if id.is_extension() {
                            vals[i].clamp(-1800, 1800)
                        } else {
                            vals[i].clamp(-300_000, 300_000)
                        };
                        // Some BAPs are absent from some frames (they hold their value).
                        if t == 0 || next() % 7 != 0 {
                            f.set(id, v as i32);
                        }
                    }
                    f
                })
                .collect();
            (frames, q, period, starts, skip)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

    #[test]
    fn random_motion_round_trips((frames, q, period, starts, skip) in motion()) {
        let c = EncoderConfig { bap_quant: q, intra_period: period, plane_start_codes: starts, skip_unchanged: skip, ..cfg(q, 30.0) };
        let (bytes, _) = round_trip(&frames, &c);
        let cuts = [bytes.len() / 3, bytes.len() / 2, 7];
        prop_assert_eq!(decode_chunked(&bytes, &cuts), decode(&bytes).unwrap().frames);
    }
}

/// Regression (found in review): P planes whose bits read as a start code, and the short-P-plane
/// guard losing the skipped frames after it. Two seeded searches exercise both guards; every
/// stream must decode to all its frames, each value within half a step.
#[test]
fn start_code_guards_keep_every_frame() {
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut range = move |lo: i64, hi: i64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        lo + (seed % (hi - lo + 1) as u64) as i64
    };
    let check = |frames: &[BapFrame], c: &EncoderConfig| -> (u64, u64) {
        let (bytes, report) = encode(frames, c).unwrap();
        let back = decode(&bytes).unwrap_or_else(|e| panic!("{e} for {frames:?}"));
        assert_eq!(back.frames.len(), frames.len(), "frames lost: {frames:?}");
        for (g, w) in back.frames.iter().zip(frames) {
            for (id, v) in w.iter() {
                // Modulo a full turn: values beyond ±π may be wrapped (the same rotation).
                let e = (g.get(id).unwrap() as f64 - v as f64).abs();
                let turn = fba_core::bap::FULL_TURN;
                let err = (e - (e / turn).round() * turn).abs().round() as i64;
                assert!(
                    err <= fba_codec::quant::qstep(id, c.bap_quant) / 2,
                    "{id}: {err}"
                );
            }
        }
        (report.stuffing_guard_intra, report.start_code_guard_intra)
    };
    // A: coarse quantisers and held frames make short P planes and skips after them.
    let mut literal = 0;
    for _ in 0..4000 {
        let q = [31u8, 30, 25, 20][range(0, 3) as usize];
        let id = BapId::new(range(1, 5) as u16).unwrap();
        let mut v = range(-20_000, 20_000) as i32;
        let frames: Vec<BapFrame> = (0..range(3, 14) as u32)
            .map(|i| {
                if range(0, 1) == 0 {
                    v += range(-9000, 9000) as i32;
                }
                let mut f = BapFrame::new(i);
                f.set(id, v);
                f
            })
            .collect();
        let c = EncoderConfig {
            bap_quant: q,
            intra_period: Some(range(2, 6) as u32),
            skip_unchanged: true,
            ..cfg(q, 25.0)
        };
        literal += check(&frames, &c).0;
    }
    // B: the widest P alphabets with the largest jump code as long runs of zeros.
    let mut emulated = 0;
    for _ in 0..4000 {
        let ids: Vec<BapId> = (0..range(1, 4) as u16)
            .map(|i| BapId::new(38 + i).unwrap())
            .collect();
        let mut f = [BapFrame::new(0), BapFrame::new(1), BapFrame::new(2)];
        for &id in &ids {
            let a = range(-1860, 1860) * 170;
            let d = if range(0, 1) == 0 {
                1860 * 170
            } else {
                range(-1860, 1860) * 170
            };
            let b = (a + d).clamp(-1860 * 340, 1860 * 340);
            f[0].set(id, a as i32);
            f[1].set(id, b as i32);
            f[2].set(id, b as i32);
        }
        emulated += check(
            &f,
            &EncoderConfig {
                bap_quant: 1,
                intra_period: Some(3),
                ..cfg(1, 25.0)
            },
        )
        .1;
    }
    eprintln!("guards fired: {literal} literal-stuffing planes, {emulated} emulated start codes");
    assert!(
        literal > 0 && emulated > 0,
        "both guards must be exercised ({literal}, {emulated})"
    );
}
