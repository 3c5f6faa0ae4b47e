//! The conformance vectors (`shared/spec/vectors`): every `.bap` reads, and the writer gives
//! every file back byte for byte (the layout of `*.decoded.bap` is the writer's layout).

mod common;

use fba_formats::{BapVersion, WriteOptions, read_bap, write_bap};

fn vectors() -> Option<Vec<(String, String)>> {
    let paths = common::files(&common::vectors_dir(), ".bap")?;
    assert!(!paths.is_empty(), "no .bap in the vectors directory");
    Some(
        paths
            .into_iter()
            .map(|p| {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                let text = std::fs::read_to_string(&p).unwrap();
                (name, text)
            })
            .collect(),
    )
}

#[test]
fn every_vector_reads() {
    let Some(v) = vectors() else { return };
    let decoded = v
        .iter()
        .filter(|(n, _)| n.ends_with(".decoded.bap"))
        .count();
    assert_eq!(decoded, 9);
    for (name, text) in &v {
        let f = read_bap(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(f.warnings.is_empty(), "{name}: {:?}", f.warnings);
        assert!(!f.frames.is_empty(), "{name}");
    }
}

#[test]
fn decoded_vectors_write_back_byte_for_byte() {
    let Some(v) = vectors() else { return };
    for (name, text) in v.iter().filter(|(n, _)| n.ends_with(".decoded.bap")) {
        let f = read_bap(text).unwrap();
        let out = write_bap(&f, &WriteOptions::default()).unwrap();
        assert!(out == *text, "{name}: write(read(x)) differs from x");
    }
}

#[test]
fn input_vectors_write_back_byte_for_byte() {
    let Some(v) = vectors() else { return };
    for (name, text) in v.iter().filter(|(n, _)| !n.ends_with(".decoded.bap")) {
        let f = read_bap(text).unwrap();
        let out = write_bap(&f, &WriteOptions::default()).unwrap();
        assert!(out == *text, "{name}: write(read(x)) differs from x");
    }
}

#[test]
fn extension_vector_is_3_2_at_29_97() {
    let Some(v) = vectors() else { return };
    let Some((_, text)) = v
        .iter()
        .find(|(n, _)| n == "v05_extension_2997.decoded.bap")
    else {
        panic!("v05_extension_2997.decoded.bap missing");
    };
    let f = read_bap(text).unwrap();
    assert_eq!(f.version, "3.2");
    assert_eq!(f.name, "v05_extension_2997");
    assert_eq!(f.frame_rate, 29.97);
    assert_eq!(f.mask_entries, 296);
    assert_eq!(f.frames.len(), 8);
    assert_eq!(BapVersion::for_frames(&f.frames), BapVersion::V3_2);
    // The header shows 30000/1001 as 29.97 too.
    let exact = fba_formats::BapFile {
        frame_rate: 30000.0 / 1001.0,
        ..f.clone()
    };
    assert_eq!(write_bap(&exact, &WriteOptions::default()).unwrap(), *text);
}
