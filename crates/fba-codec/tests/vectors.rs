//! Decoder conformance: every stream of `../shared/spec/vectors/` decodes to exactly the frames of
//! its `.decoded.bap` (DECISIONS; vectors/README.md). Also fed byte by byte.
//! Skips, with a printed reason, when the shared spec is not beside the checkout.

use fba_codec::{Decoded, EncoderConfig, StreamingDecoder, decode, encode};
use fba_core::BapFrame;
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/spec/vectors")
}

fn vectors() -> Option<Vec<String>> {
    let d = dir();
    let Ok(rd) = std::fs::read_dir(&d) else {
        eprintln!(
            "skipped: {} not found (the shared spec is not beside this checkout)",
            d.display()
        );
        return None;
    };
    let mut names: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter_map(|n| n.strip_suffix(".fba").map(str::to_owned))
        .collect();
    names.sort();
    assert!(!names.is_empty(), "no .fba vectors in {}", d.display());
    Some(names)
}

fn expected(name: &str) -> (Vec<BapFrame>, f64) {
    let text = std::fs::read_to_string(dir().join(format!("{name}.decoded.bap"))).unwrap();
    let f = fba_formats::read_bap(&text).unwrap();
    (f.frames, f.frame_rate)
}

fn compare(name: &str, got: &[BapFrame], want: &[BapFrame]) {
    assert_eq!(got.len(), want.len(), "{name}: frame count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.number, w.number, "{name}: frame number at {i}");
        assert_eq!(g.mask(), w.mask(), "{name}: mask of frame {i}");
        assert_eq!(g, w, "{name}: values of frame {i}");
    }
}

#[test]
fn every_vector_decodes_exactly() {
    let Some(names) = vectors() else { return };
    for name in &names {
        let bytes = std::fs::read(dir().join(format!("{name}.fba"))).unwrap();
        let got = decode(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (want, fps) = expected(name);
        compare(name, &got.frames, &want);
        let got_fps = got.fps.expect("vectors send a frame rate");
        assert!(
            (got_fps - fps).abs() < 0.01,
            "{name}: fps {got_fps} vs {fps}"
        );
    }
}

#[test]
fn every_vector_decodes_byte_by_byte() {
    let Some(names) = vectors() else { return };
    for name in &names {
        let bytes = std::fs::read(dir().join(format!("{name}.fba"))).unwrap();
        let mut dec = StreamingDecoder::new();
        let mut got = Vec::new();
        'outer: for b in bytes.chunks(1) {
            let mut rest = b;
            loop {
                let (used, ev) = dec.update(rest).unwrap_or_else(|e| panic!("{name}: {e}"));
                rest = &rest[used..];
                match ev {
                    Decoded::Frame(_) => got.push(dec.frame().clone()),
                    Decoded::End => break 'outer,
                    Decoded::NeedMoreData if rest.is_empty() => break,
                    Decoded::NeedMoreData => {}
                }
            }
        }
        dec.finish().unwrap();
        compare(name, &got, &expected(name).0);
    }
}

/// Not required by the vectors (ranges, intra placement and skipping are encoder choices), but a
/// strong check of the writer: with each vector's options, fba's encoder writes the same bytes.
#[test]
fn encoder_reproduces_every_vector_with_its_options() {
    let Some(names) = vectors() else { return };
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir().join("index.json")).unwrap()).unwrap();
    for name in &names {
        let entry = index
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name.as_str())
            .expect("vector in index.json");
        let opts = &entry["options"];
        let text = std::fs::read_to_string(dir().join(format!("{name}.bap"))).unwrap();
        let input = fba_formats::read_bap(&text).unwrap();
        let cfg = EncoderConfig {
            bap_quant: opts["bap_quant"].as_u64().unwrap_or(1) as u8,
            intra_period: opts["intra_period"].as_u64().map(|p| p as u32),
            frame_rate: input.frame_rate,
            plane_start_codes: opts["plane_start_codes"].as_bool().unwrap_or(true),
            skip_unchanged: opts["use_skip"].as_bool().unwrap_or(false),
            ..Default::default()
        };
        let (ours, _) = encode(&input.frames, &cfg).unwrap();
        let theirs = std::fs::read(dir().join(format!("{name}.fba"))).unwrap();
        assert_eq!(ours, theirs, "{name}: fba's bytes differ from the vector's");
    }
}
