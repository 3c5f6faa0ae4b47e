//! Writer behaviour: version choice (DECISIONS §8), layout, header fields, Greta mode and the
//! writer's errors.

use fba_core::{BapFrame, BapId};
use fba_formats::bap_text::{format_frame_rate, header_name};
use fba_formats::{
    BapFile, BapVersion, BapWriteError, WriteOptions, read_bap, write_bap, write_bap_to,
};

fn id(i: u16) -> BapId {
    BapId::new(i).unwrap()
}

fn frame(number: u32, set: &[(u16, i32)]) -> BapFrame {
    let mut f = BapFrame::new(number);
    for &(i, v) in set {
        f.set(id(i), v);
    }
    f
}

const DEFAULT: WriteOptions = WriteOptions {
    greta: false,
    version: None,
};
const GRETA: WriteOptions = WriteOptions {
    greta: true,
    version: None,
};

/// Number of entries on each mask line (the lines after the header, every other one).
fn mask_lengths(text: &str) -> Vec<usize> {
    text.lines()
        .skip(1)
        .step_by(2)
        .map(|l| l.split(' ').count())
        .collect()
}

#[test]
fn standard_baps_only_is_3_1_with_186_entries() {
    let file = BapFile::new(
        "walk",
        25.0,
        vec![frame(0, &[(1, 5), (186, -7)]), frame(1, &[])],
    );
    assert_eq!(file.version, "3.1");
    assert_eq!(file.mask_entries, 186);
    let out = write_bap(&file, &DEFAULT).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "3.1 walk 25 2");
    assert_eq!(lines[2], "0 5 -7");
    assert_eq!(lines[4], "1", "an empty frame's values line is its number");
    assert_eq!(mask_lengths(&out), [186, 186]);
    assert!(lines[1].starts_with("1 0 0 ") && lines[1].ends_with(" 0 1"));
    assert!(out.ends_with('\n') && !out.contains(" \n") && !out.contains('\r'));
}

#[test]
fn an_extension_bap_makes_it_3_2_with_296_entries() {
    let file = BapFile::new("x", 30.0, vec![frame(0, &[(1, 5)]), frame(1, &[(187, 3)])]);
    assert_eq!(file.version, "3.2");
    let out = write_bap(&file, &DEFAULT).unwrap();
    assert!(out.starts_with("3.2 x 30 2\n"));
    assert_eq!(mask_lengths(&out), [296, 296]);
    let back = read_bap(&out).unwrap();
    assert_eq!(back.frames, file.frames);
    assert_eq!(back.mask_entries, 296);
}

#[test]
fn forced_versions() {
    let std_only = BapFile::new("x", 30.0, vec![frame(0, &[(1, 5)])]);
    let opts = WriteOptions {
        version: Some(BapVersion::V3_2),
        ..DEFAULT
    };
    let out = write_bap(&std_only, &opts).unwrap();
    assert!(out.starts_with("3.2 "));
    assert_eq!(mask_lengths(&out), [296]);

    let ext = BapFile::new("x", 30.0, vec![frame(4, &[(1, 5)]), frame(5, &[(200, 1)])]);
    let opts = WriteOptions {
        version: Some(BapVersion::V3_1),
        ..DEFAULT
    };
    let e = write_bap(&ext, &opts).unwrap_err();
    assert!(
        matches!(
            e,
            BapWriteError::ExtensionIn31 {
                bap: 200,
                number: 5
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "version 3.1 has 186 mask entries, but BAP 200 is set in frame 5"
    );
}

#[test]
fn greta_mode_writes_295_entries_and_no_comments() {
    let file = BapFile::new("g", 25.0, vec![frame(0, &[(1, 1)]), frame(1, &[(295, 2)])]);
    let out = write_bap(&file, &GRETA).unwrap();
    assert!(out.starts_with("3.2 g 25 2\n"), "extension BAP 295 → 3.2");
    assert_eq!(mask_lengths(&out), [295, 295]);
    assert!(!out.lines().any(|l| l.trim_start().starts_with('#')));
    assert_eq!(read_bap(&out).unwrap().frames, file.frames);

    let std_only = BapFile::new("g", 25.0, vec![frame(0, &[(1, 1)])]);
    let out = write_bap(&std_only, &GRETA).unwrap();
    assert!(out.starts_with("3.1 g 25 1\n"));
    assert_eq!(mask_lengths(&out), [295]);
}

#[test]
fn greta_mode_refuses_bap_296() {
    let file = BapFile::new("g", 25.0, vec![frame(0, &[(1, 1)]), frame(7, &[(296, 2)])]);
    let e = write_bap(&file, &GRETA).unwrap_err();
    assert!(
        matches!(
            e,
            BapWriteError::Bap296InGreta {
                index: 1,
                number: 7
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "BAP 296 cannot be written in Greta mode (it is set in frame 7)"
    );
    // Outside Greta mode it is fine.
    assert!(write_bap(&file, &DEFAULT).is_ok());
}

#[test]
fn frame_rate_display() {
    assert_eq!(format_frame_rate(25.0), "25");
    assert_eq!(format_frame_rate(1000.0), "1000");
    assert_eq!(format_frame_rate(30000.0 / 1001.0), "29.97");
    assert_eq!(format_frame_rate(24000.0 / 1001.0), "23.98");
    assert_eq!(format_frame_rate(12.5), "12.5");
    assert_eq!(format_frame_rate(0.0625), "0.06");
    assert_eq!(format_frame_rate(24.999), "25");
    assert_eq!(format_frame_rate(15.1), "15.1");
}

#[test]
fn frame_rates_that_cannot_be_written() {
    for fps in [f64::NAN, f64::INFINITY, 0.0, -25.0, 0.004, 1000.01, 5000.0] {
        let file = BapFile::new("x", fps, vec![]);
        let e = write_bap(&file, &DEFAULT).unwrap_err();
        assert!(matches!(e, BapWriteError::FrameRate { .. }), "{fps}: {e:?}");
    }
    // 0.005 shows as 0.01, which reads back.
    let file = BapFile::new("x", 0.005, vec![]);
    assert!(
        write_bap(&file, &DEFAULT)
            .unwrap()
            .starts_with("3.1 x 0.01 0\n")
    );
}

#[test]
fn names_with_whitespace_become_underscores() {
    assert_eq!(header_name("my walk\tcycle"), "my_walk_cycle");
    assert_eq!(header_name(""), "_");
    assert_eq!(header_name("hello.bap"), "hello.bap");
    let file = BapFile::new("a b", 25.0, vec![]);
    let out = write_bap(&file, &DEFAULT).unwrap();
    assert_eq!(out, "3.1 a_b 25 0\n");
    assert_eq!(read_bap(&out).unwrap().name, "a_b");
    let file = BapFile::new("", 25.0, vec![]);
    assert_eq!(
        read_bap(&write_bap(&file, &DEFAULT).unwrap()).unwrap().name,
        "_"
    );
}

#[test]
fn frames_are_written_as_they_are() {
    // Absent BAPs are not filled in, frame numbers are kept (even when they do not rise).
    let file = BapFile::new(
        "x",
        25.0,
        vec![frame(10, &[(1, 1), (2, 2)]), frame(3, &[(2, 5)])],
    );
    let back = read_bap(&write_bap(&file, &DEFAULT).unwrap()).unwrap();
    assert_eq!(back.frames, file.frames);
    assert_eq!(back.frames[1].get(id(1)), None);
}

#[test]
fn write_bap_to_matches_write_bap() {
    let file = BapFile::new("x", 25.0, vec![frame(0, &[(1, 1), (250, -2)])]);
    let mut buf = Vec::new();
    write_bap_to(&mut buf, &file, &DEFAULT).unwrap();
    assert_eq!(
        String::from_utf8(buf).unwrap(),
        write_bap(&file, &DEFAULT).unwrap()
    );
}
