//! The VREng sample files (`shared/data/bap`, see its README): every `.bap` reads with the
//! expected frame count and survives write → read; the `.fap` files are refused.

mod common;

use fba_core::BapId;
use fba_formats::bap_text::MASK_ENTRIES_GRETA;
use fba_formats::{BapTextError, WriteOptions, read_bap, read_bap_from, write_bap};
use std::io::BufReader;

const EXPECTED: &[(&str, usize)] = &[
    ("bye.bap", 171),
    ("hi.bap", 49),
    ("nak.bap", 130),
    ("sit.bap", 19),
    ("pivot.bap", 19),
    ("bof.bap", 59),
    ("clap.bap", 59),
    ("pause.bap", 1),
];

fn sample(name: &str) -> Option<String> {
    let p = common::samples_dir().join(name);
    match std::fs::read_to_string(&p) {
        Ok(s) => Some(s),
        Err(e) => {
            eprintln!("skipping {name}: cannot read {}: {e}", p.display());
            None
        }
    }
}

#[test]
fn every_sample_reads_with_its_frame_count() {
    let Some(paths) = common::files(&common::samples_dir(), ".bap") else {
        return;
    };
    assert_eq!(paths.len(), EXPECTED.len(), "{paths:?}");
    for (name, frames) in EXPECTED {
        let Some(text) = sample(name) else { continue };
        let f = read_bap(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(f.frames.len(), *frames, "{name}");
        assert_eq!(f.mask_entries, 186, "{name}");
        assert!(f.warnings.is_empty(), "{name}: {:?}", f.warnings);
        for (i, fr) in f.frames.iter().enumerate() {
            assert_eq!(fr.number as usize, i, "{name}: frames are numbered 0, 1, …");
        }
    }
}

#[test]
fn sample_headers_and_contents() {
    let id = |i| BapId::new(i).unwrap();
    if let Some(t) = sample("pivot.bap") {
        // Starts with `# bap 186 RT_BODY_TILT`.
        let f = read_bap(&t).unwrap();
        assert_eq!((f.version.as_str(), f.name.as_str()), ("3.2", "pivot.bap"));
        assert_eq!(f.frame_rate, 10.0);
        assert_eq!(f.frames[18].get(id(184)), Some(50_000));
        assert!(f.frames.iter().all(|fr| fr.mask().count() == 1));
    }
    if let Some(t) = sample("hi.bap") {
        let f = read_bap(&t).unwrap();
        assert_eq!(f.name, "hello.bap"); // the name field is not the file name
        assert_eq!(f.frame_rate, 15.0);
        assert_eq!(f.frames[0].mask().count(), 20);
    }
    if let Some(t) = sample("sit.bap") {
        let f = read_bap(&t).unwrap();
        let last = &f.frames[18];
        let set: Vec<u16> = last.mask().iter().map(|b| b.index()).collect();
        assert_eq!(set, [4, 5, 10, 11, 181, 182]);
        assert_eq!(last.get(id(181)), Some(-90));
        assert_eq!(last.get(id(182)), Some(90));
    }
    if let Some(t) = sample("bof.bap") {
        // The mask changes from frame to frame; frames keep their own masks.
        let f = read_bap(&t).unwrap();
        assert_eq!(f.version, "3.1");
        assert_eq!(f.frame_rate, 30.0);
        let masks: std::collections::HashSet<_> = f.frames.iter().map(|fr| *fr.mask()).collect();
        assert!(masks.len() > 1);
        let union = f
            .frames
            .iter()
            .fold(fba_core::BapMask::empty(), |m, fr| m.union(fr.mask()));
        assert_eq!(union.count(), 67);
    }
    if let Some(t) = sample("pause.bap") {
        let f = read_bap(&t).unwrap();
        assert_eq!(f.frames[0].mask().count(), 186);
        assert!(f.frames[0].iter().all(|(_, v)| v == 0));
    }
}

#[test]
fn fap_files_are_refused() {
    for name in ["joy.fap", "jag.fap"] {
        let Some(t) = sample(name) else { continue };
        match read_bap(&t) {
            Err(e @ BapTextError::FaceNotSupported { .. }) => {
                assert_eq!(e.line(), Some(2), "{name}: the first mask line");
                assert!(
                    e.to_string()
                        .contains("face animation (.fap) is not supported yet")
                );
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn samples_survive_write_then_read() {
    for (name, _) in EXPECTED {
        let Some(t) = sample(name) else { continue };
        let f = read_bap(&t).unwrap();
        for greta in [false, true] {
            let opts = WriteOptions {
                greta,
                ..WriteOptions::default()
            };
            let out = write_bap(&f, &opts).unwrap();
            let back = read_bap(&out).unwrap();
            assert!(common::same_frames(&f.frames, &back.frames), "{name}");
            assert_eq!(back.name, f.name);
            assert_eq!(back.frame_rate, f.frame_rate);
            assert!(back.warnings.is_empty(), "{name}: {:?}", back.warnings);
            // No extension BAP in the samples: 3.1 with 186 entries, or Greta's 295.
            assert_eq!(back.version, "3.1");
            assert_eq!(
                back.mask_entries,
                if greta { MASK_ENTRIES_GRETA } else { 186 }
            );
            assert!(!out.lines().any(|l| l.starts_with('#')));
        }
    }
}

#[test]
fn reading_does_not_depend_on_chunking() {
    for (name, _) in EXPECTED {
        let Some(t) = sample(name) else { continue };
        let whole = read_bap(&t).unwrap();
        for cap in [1, 7, 64, 4096] {
            let r = BufReader::with_capacity(cap, t.as_bytes());
            assert_eq!(
                read_bap_from(r).unwrap(),
                whole,
                "{name}, {cap}-byte chunks"
            );
        }
    }
}
