//! Segment mode (`coding_type = 1`): round trip within the documented bound, chunking
//! independence, truncation and garbage, partial final segments, intra/inter switching, the
//! encoder's status and golden CRCs.

mod common;

use common::sample_files;
use fba_codec::segment::{
    EncodeStatus, SEG_LENGTH, SegmentConfig, SegmentEncoder, Steps, encode_segments,
    value_error_bound,
};
use fba_codec::{Decoded, StreamingDecoder, decode};
use fba_core::frame::hold_absent;
use fba_core::{BapFrame, BapId, BapMask};
use proptest::prelude::*;

fn cfg(q: u8, fps: f64) -> SegmentConfig {
    SegmentConfig {
        bap_quant: q,
        frame_rate: fps,
        ..Default::default()
    }
}

/// Encodes, decodes, and checks count, masks and every value against the bound of its steps.
fn round_trip(frames: &[BapFrame], c: &SegmentConfig) -> Vec<u8> {
    let (bytes, report) = encode_segments(frames, c).unwrap();
    assert_eq!(report.clipped, 0);
    let back = decode(&bytes).unwrap();
    let want = hold_absent(frames);
    assert_eq!(back.frames.len(), want.len());
    let last_mask = want.last().map(|f| *f.mask()).unwrap_or(BapMask::empty());
    let max_abs = want
        .iter()
        .flat_map(|f| f.iter().map(|(_, v)| (v as f64).abs()))
        .fold(0.0, f64::max);
    for (i, (g, w)) in back.frames.iter().zip(&want).enumerate() {
        assert_eq!(g.number as usize, i);
        assert!(w.mask().is_subset(g.mask()), "frame {i} lost a BAP");
        assert!(g.mask().is_subset(&last_mask));
        for (id, v) in w.iter() {
            let got = g.get(id).unwrap() as f64;
            let bound = value_error_bound(Steps::of(id, c.bap_quant), max_abs);
            assert!(
                (got - v as f64).abs() <= bound,
                "frame {i} {id}: {got} vs {v} (bound {bound})"
            );
        }
    }
    bytes
}

fn knee() -> BapId {
    BapId::from_name("l_knee_flexion").unwrap()
}

fn walk(n: u32, ids: &[BapId]) -> Vec<BapFrame> {
    (0..n)
        .map(|i| {
            let mut f = BapFrame::new(i);
            for (k, &id) in ids.iter().enumerate() {
                let t = i as f64 / 30.0;
                f.set(id, (40_000.0 * (t * 3.0 + k as f64).sin()) as i32);
            }
            f
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..Default::default() })]

    /// Any values, any quantiser: every decoded value within the documented bound.
    #[test]
    fn round_trip_within_the_bound(
        q in 0u8..=31,
        values in proptest::collection::vec(proptest::collection::vec(-2_000_000i32..2_000_000, 3), 1..60),
        period in 1u32..40,
    ) {
        let ids = [knee(), BapId::new(181).unwrap(), BapId::new(200).unwrap()];
        let frames: Vec<BapFrame> = values
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let mut f = BapFrame::new(i as u32);
                for (id, &x) in ids.iter().zip(v) {
                    f.set(*id, x);
                }
                f
            })
            .collect();
        round_trip(&frames, &SegmentConfig { intra_period: Some(period), ..cfg(q, 30.0) });
    }

    /// The per-coefficient bound: |C − level · step| ≤ step / 2 for every coefficient.
    #[test]
    fn coefficients_within_half_a_step(
        x in proptest::array::uniform16(-400_000i64..400_000),
        q in 0u8..=31,
    ) {
        let steps = Steps::of(knee(), q);
        let xf = x.map(|v| v as f64);
        let c = fba_codec::segment::dct::forward(&xf);
        let (dc, ac, clipped) = fba_codec::segment::quantise_segment(&xf, steps);
        prop_assert!(!clipped);
        prop_assert!((c[0] - (dc * steps.dc) as f64).abs() <= steps.dc as f64 / 2.0);
        for k in 1..SEG_LENGTH {
            prop_assert!((c[k] - (ac[k - 1] * steps.ac) as f64).abs() <= steps.ac as f64 / 2.0);
        }
    }

    /// The same frames however the input is cut.
    #[test]
    fn chunking_independence(cuts in proptest::collection::vec(any::<usize>(), 0..12), q in 1u8..8) {
        let frames = walk(70, &[knee(), BapId::new(39).unwrap(), BapId::new(181).unwrap()]);
        let (bytes, _) = encode_segments(&frames, &cfg(q, 30.0)).unwrap();
        let whole = decode(&bytes).unwrap().frames;
        prop_assert_eq!(decode_chunked(&bytes, &cuts), whole);
    }
}

fn decode_chunked(bytes: &[u8], cuts: &[usize]) -> Vec<BapFrame> {
    let mut bounds: Vec<usize> = cuts.iter().map(|&c| c % (bytes.len() + 1)).collect();
    bounds.sort();
    bounds.push(bytes.len());
    let mut dec = StreamingDecoder::new();
    let (mut out, mut at) = (Vec::new(), 0);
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
    assert!(dec.is_finished());
    out
}

#[test]
fn byte_by_byte_equals_whole() {
    let frames = walk(100, &[knee(), BapId::new(38).unwrap()]);
    let (bytes, _) = encode_segments(&frames, &cfg(2, 30.0)).unwrap();
    let cuts: Vec<usize> = (0..bytes.len()).collect();
    assert_eq!(
        decode_chunked(&bytes, &cuts),
        decode(&bytes).unwrap().frames
    );
}

#[test]
fn partial_final_segments_of_every_length() {
    for tail in 0..SEG_LENGTH as u32 {
        for whole in [0u32, 1, 3] {
            let n = whole * SEG_LENGTH as u32 + tail;
            if n == 0 {
                continue;
            }
            let frames = walk(n, &[knee(), BapId::new(184).unwrap()]);
            let bytes = round_trip(&frames, &cfg(1, 30.0));
            let back = decode(&bytes).unwrap();
            assert_eq!(back.frames.len() as u32, n, "{whole} segments + {tail}");
            assert_eq!(back.stats.planes, n.div_ceil(SEG_LENGTH as u32) as u64);
        }
    }
}

#[test]
fn intra_and_inter_segments_mix() {
    let frames = walk(16 * 7 + 5, &[knee(), BapId::new(38).unwrap()]);
    for (period, intra) in [(16u32, 8u64), (32, 4), (48, 3), (1000, 1)] {
        let c = SegmentConfig {
            intra_period: Some(period),
            ..cfg(2, 30.0)
        };
        let bytes = round_trip(&frames, &c);
        let s = decode(&bytes).unwrap().stats;
        assert_eq!((s.planes, s.intra_planes), (8, intra), "period {period}");
    }
    // A BAP that starts moving later forces an intra segment there.
    let mut frames = walk(80, &[knee()]);
    for f in &mut frames[40..] {
        f.set(BapId::new(39).unwrap(), 5000);
    }
    let c = SegmentConfig {
        intra_period: Some(1000),
        ..cfg(2, 30.0)
    };
    let bytes = round_trip(&frames, &c);
    assert_eq!(decode(&bytes).unwrap().stats.intra_planes, 2);
}

#[test]
fn the_encoder_needs_a_full_segment() {
    let mut enc = SegmentEncoder::new(cfg(3, 25.0)).unwrap();
    let frames = walk(40, &[knee()]);
    let mut coded = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        match enc.push_frame(f).unwrap() {
            EncodeStatus::NeedMoreData => assert!((i + 1) % SEG_LENGTH != 0),
            EncodeStatus::Coded(s) => {
                assert_eq!((i + 1) % SEG_LENGTH, 0);
                assert_eq!(s.frames as usize, SEG_LENGTH);
                coded.push(s);
            }
        }
    }
    assert_eq!(coded.len(), 2);
    assert!(coded[0].is_intra && !coded[1].is_intra);
    // Bytes taken live plus the rest decode to every frame.
    let mut bytes = enc.take_bytes();
    let (rest, report) = enc.finish().unwrap();
    bytes.extend(rest);
    assert_eq!(report.segments, 3);
    assert_eq!(report.bytes as usize, bytes.len());
    assert_eq!(decode(&bytes).unwrap().frames.len(), 40);
}

#[test]
fn inspect_facts_come_through_the_decoder() {
    let frames = walk(40, &[knee()]);
    let (bytes, _) = encode_segments(&frames, &cfg(5, 30.0)).unwrap();
    let mut dec = fba_codec::Decoder::new(bytes.as_slice());
    let mut firsts = 0;
    while let Some(info) = dec.next_frame_info().unwrap() {
        if let Some(p) = info.plane {
            firsts += 1;
            assert_eq!(p.frames as usize, if info.number < 32 { 16 } else { 8 });
        }
    }
    assert_eq!(firsts, 3);
    let intra = dec.core().intra_info().unwrap();
    assert_eq!((intra.coding_type, intra.bap_quant), (1, 5));
}

#[test]
fn truncation_at_every_byte_never_panics_nor_invents_frames() {
    let frames = walk(
        50,
        &[knee(), BapId::new(38).unwrap(), BapId::new(181).unwrap()],
    );
    let (bytes, _) = encode_segments(&frames, &cfg(2, 30.0)).unwrap();
    let whole = decode(&bytes).unwrap().frames;
    for cut in 0..bytes.len() {
        let data = &bytes[..cut];
        let mut dec = StreamingDecoder::new();
        let mut got = Vec::new();
        let mut rest = data;
        loop {
            match dec.update(rest) {
                Ok((used, ev)) => {
                    rest = &rest[used..];
                    match ev {
                        Decoded::Frame(_) => got.push(dec.frame().clone()),
                        Decoded::NeedMoreData if rest.is_empty() => break,
                        Decoded::NeedMoreData => {}
                        Decoded::End => break,
                    }
                }
                Err(e) => panic!("cut at {cut}: {e}"),
            }
        }
        assert!(dec.finish().is_err(), "cut at {cut} must be incomplete");
        // Whatever came out is a prefix of the real frames, in whole segments (all of them
        // when only the end code is missing).
        assert_eq!(got[..], whole[..got.len()], "cut at {cut}");
        assert!(
            got.len() % SEG_LENGTH == 0 || got.len() == whole.len(),
            "cut at {cut}: {}",
            got.len()
        );
    }
}

#[test]
fn garbage_never_panics() {
    let frames = walk(48, &[knee(), BapId::new(38).unwrap()]);
    let (bytes, _) = encode_segments(&frames, &cfg(2, 30.0)).unwrap();
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    for _ in 0..3000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let mut b = bytes.clone();
        // Flip a few bits after the object start code, or overwrite a run with noise.
        for k in 0..(1 + x % 4) {
            let i = 4 + ((x >> (8 * k)) as usize % (b.len() - 4));
            b[i] ^= 1 << ((x >> (3 + k)) % 8);
        }
        if x % 5 == 0 {
            let i = 4 + (x as usize >> 7) % (b.len() - 4);
            for (j, v) in b[i..].iter_mut().take(9).enumerate() {
                *v = (x >> j) as u8;
            }
        }
        let _ = decode(&b);
    }
}

#[test]
fn samples_round_trip_and_golden_crcs() {
    // fba's segment-mode bytes for the shared `.bap` samples at bap_quant 1; regenerate with
    // FBA_BLESS=1 when a change is deliberate.
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/segment_q1.crc32");
    let mut lines = Vec::new();
    for (name, file) in sample_files() {
        let bytes = round_trip(&file.frames, &cfg(1, file.frame_rate));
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
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path).expect("golden file; create it with FBA_BLESS=1");
    assert_eq!(
        text, want,
        "segment-mode bytes changed: if deliberate, rerun with FBA_BLESS=1"
    );
}

#[test]
fn rate_control_follows_the_target() {
    let ids: Vec<BapId> = (1..=60).filter_map(BapId::new).collect();
    let frames = walk(300, &ids);
    let mut last = f64::MAX;
    for kbps in [40.0, 15.0, 6.0] {
        let c = SegmentConfig {
            target_kbps: Some(kbps),
            ..cfg(2, 30.0)
        };
        let (bytes, report) = encode_segments(&frames, &c).unwrap();
        let got = 8.0 * bytes.len() as f64 / (300.0 / 30.0) / 1000.0;
        assert!(got <= last, "{kbps} kbps: {got}");
        last = got;
        // Within the target, unless even bap_quant 31 is over it.
        assert!(
            got <= kbps * 1.15 || report.rate_quants[31] > 0,
            "{kbps}: {got}"
        );
        assert_eq!(decode(&bytes).unwrap().frames.len(), 300);
    }
}

#[test]
fn a_stream_may_switch_modes_at_an_intra_plane() {
    // Predictive planes, then segments: the predictive stream without its end code (its
    // next_start_code() stuffing kept), then the segment stream's planes (without its object
    // start code and the 0x7F stuffing after it), which begin with a plane start code.
    let frames = walk(40, &[knee(), BapId::new(38).unwrap()]);
    let (p, _) = fba_codec::encode(&frames, &fba_codec::EncoderConfig::default()).unwrap();
    let (s, _) = encode_segments(&frames, &cfg(2, 30.0)).unwrap();
    assert_eq!(&s[4..8], &[0x7F, 0, 0, 1]);
    let mut both = p[..p.len() - 4].to_vec();
    both.extend_from_slice(&s[5..]);
    let back = decode(&both).unwrap();
    let (pp, ss) = (decode(&p).unwrap().frames, decode(&s).unwrap().frames);
    assert_eq!(back.frames.len(), 80);
    for (i, (a, b)) in back.frames.iter().zip(pp.iter().chain(&ss)).enumerate() {
        assert_eq!(
            a.iter().collect::<Vec<_>>(),
            b.iter().collect::<Vec<_>>(),
            "frame {i}"
        );
    }
}
