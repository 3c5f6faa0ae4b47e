//! Reader behaviour on hand-made inputs: what is accepted, what is warned about, and the error
//! (with its line number) for each kind of bad input.

use fba_core::BapId;
use fba_formats::bap_text::{LimitKind, SyntaxError};
use fba_formats::{
    BapFile, BapTextError, ReadLimits, read_bap, read_bap_from, read_bap_with_limits,
};

/// A mask line of `n` entries with the BAPs in `set` on, separated by `sep`.
fn mask_sep(n: usize, set: &[usize], sep: &str) -> String {
    (1..=n)
        .map(|i| if set.contains(&i) { "1" } else { "0" })
        .collect::<Vec<_>>()
        .join(sep)
}

fn mask(n: usize, set: &[usize]) -> String {
    mask_sep(n, set, " ")
}

fn ok(text: &str) -> BapFile {
    read_bap(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn err(text: &str) -> BapTextError {
    match read_bap(text) {
        Ok(f) => panic!("accepted: {f:?}"),
        Err(e) => e,
    }
}

fn id(i: u16) -> BapId {
    BapId::new(i).unwrap()
}

#[test]
fn minimal_file() {
    let f = ok(&format!("3.1 a 25 1\n{}\n0 5 -6\n", mask(186, &[1, 186])));
    assert_eq!(f.version, "3.1");
    assert_eq!(f.name, "a");
    assert_eq!(f.frame_rate, 25.0);
    assert_eq!(f.mask_entries, 186);
    assert_eq!(f.frames.len(), 1);
    assert_eq!(f.frames[0].number, 0);
    assert_eq!(f.frames[0].get(id(1)), Some(5));
    assert_eq!(f.frames[0].get(id(186)), Some(-6));
    assert_eq!(f.frames[0].mask().count(), 2);
    assert!(f.warnings.is_empty());
}

#[test]
fn comments_blank_lines_tabs_crlf_and_bom_are_accepted() {
    let text = format!(
        "\u{feff}# first\r\n\r\n  # indented comment\r\n3.2\tx\t12.5\t2\r\n{}\r\n# between mask and values\r\n\r\n0\t7 \t 8\r\n{}\r\n1 9\r\n# trailing\r\n",
        mask_sep(186, &[3, 4], "\t"),
        mask_sep(186, &[4], "  ")
    );
    let f = ok(&text);
    assert_eq!(f.name, "x");
    assert_eq!(f.frame_rate, 12.5);
    assert_eq!(f.frames.len(), 2);
    assert_eq!(f.frames[0].get(id(3)), Some(7));
    assert_eq!(
        f.frames[1].get(id(3)),
        None,
        "absent BAPs are not filled in"
    );
    assert_eq!(f.frames[1].get(id(4)), Some(9));
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
}

#[test]
fn last_line_without_newline() {
    let f = ok(&format!("3.1 a 25 1\n{}\n0 5", mask(186, &[2])));
    assert_eq!(f.frames[0].get(id(2)), Some(5));
}

#[test]
fn mask_lengths_186_295_296() {
    let f = ok(&format!("3.2 a 25 1\n{}\n0 1 2\n", mask(296, &[187, 296])));
    assert_eq!(f.mask_entries, 296);
    assert_eq!(f.frames[0].get(id(296)), Some(2));
    assert!(f.frames[0].mask().has_extension());

    let f = ok(&format!("3.2 a 25 1\n{}\n0 1\n", mask(295, &[295])));
    assert_eq!(f.mask_entries, 295);
    assert_eq!(f.frames[0].get(id(295)), Some(1));
    assert_eq!(
        f.frames[0].get(id(296)),
        None,
        "missing trailing entries are 0"
    );
}

#[test]
fn i32_extremes_and_signs() {
    let f = ok(&format!(
        "3.1 a 25 1\n{}\n4294967295 2147483647 -2147483648 +5\n",
        mask(186, &[1, 2, 3])
    ));
    assert_eq!(f.frames[0].number, u32::MAX);
    assert_eq!(f.frames[0].get(id(1)), Some(i32::MAX));
    assert_eq!(f.frames[0].get(id(2)), Some(i32::MIN));
    assert_eq!(f.frames[0].get(id(3)), Some(5));
}

#[test]
fn empty_mask_frame() {
    let f = ok(&format!("3.1 a 25 1\n{}\n0\n", mask(186, &[])));
    assert_eq!(f.frames.len(), 1);
    assert!(f.frames[0].mask().is_empty());
}

#[test]
fn header_frame_count_mismatch_is_a_warning() {
    let frame = |n| format!("{}\n{n} 1\n", mask(186, &[1]));
    let body: String = (0..9).map(frame).collect();
    let f = ok(&format!("3.1 a 25 10\n{body}"));
    assert_eq!(f.frames.len(), 9);
    assert_eq!(f.warnings, ["header says 10 frames, file has 9"]);

    let f = ok("3.1 a 25 1\n");
    assert_eq!(f.frames.len(), 0);
    assert_eq!(f.mask_entries, 0);
    assert_eq!(f.warnings, ["header says 1 frame, file has 0"]);
}

#[test]
fn other_warnings() {
    // A name with spaces, a version other than 3.1/3.2, mixed mask lengths, frame numbers that
    // do not rise: each reported once.
    let text = format!(
        "3.0 my walk 25 4\n{m186}\n0 1\n{m296}\n5 1\n{m186}\n5 1\n{m186}\n2 1\n",
        m186 = mask(186, &[1]),
        m296 = mask(296, &[1]),
    );
    let f = ok(&text);
    assert_eq!(f.name, "my walk");
    assert_eq!(f.mask_entries, 296);
    assert_eq!(
        f.warnings,
        [
            "line 1: version \"3.0\" is not 3.1 or 3.2; read as body animation",
            "line 1: header has 5 fields; the name is read as \"my walk\"",
            "line 4: mask lines have different lengths (186 entries, then 296)",
            "line 7: frame numbers do not rise (frame 5 follows frame 5; 2 times in all)",
        ]
    );
    let numbers: Vec<u32> = f.frames.iter().map(|f| f.number).collect();
    assert_eq!(numbers, [0, 5, 5, 2], "frame numbers are kept as written");
}

#[test]
fn greta_version_2_1_body_file_is_read_with_a_warning() {
    let f = ok(&format!("2.1 greta 25 1\n{}\n0 3\n", mask(295, &[10])));
    assert_eq!(f.version, "2.1");
    assert_eq!(f.frames[0].get(id(10)), Some(3));
    assert_eq!(f.warnings.len(), 1);
    assert!(f.warnings[0].contains("Greta"), "{:?}", f.warnings);
}

#[test]
fn face_animation_is_refused() {
    let fap = format!("2.1 joy.fap 10 1\n{}\n0 5\n", mask(68, &[31]));
    let e = err(&fap);
    assert!(
        matches!(e, BapTextError::FaceNotSupported { line: 2 }),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "line 2: face animation (.fap) is not supported yet"
    );
    // 68 entries under a body version too.
    let e = err(&format!("3.1 x 10 1\n# c\n{}\n0 5\n", mask(68, &[31])));
    assert!(
        matches!(e, BapTextError::FaceNotSupported { line: 3 }),
        "{e:?}"
    );
    // A 2.x version with a mask that is no body mask, or with no frames at all.
    let e = err(&format!("2.0 x 10 1\n{}\n0 5\n", mask(100, &[31])));
    assert!(
        matches!(e, BapTextError::FaceNotSupported { line: 1 }),
        "{e:?}"
    );
    let e = err("# c\n2.2 x 10 0\n");
    assert!(
        matches!(e, BapTextError::FaceNotSupported { line: 2 }),
        "{e:?}"
    );
}

/// The error's line and message.
fn msg(text: &str) -> (Option<usize>, String) {
    let e = err(text);
    (e.line(), e.to_string())
}

#[test]
fn mask_line_errors() {
    let text = format!(
        "# c\n3.1 a 25 2\n{}\n0 1\n\n# c\n{}\n1 1\n",
        mask(186, &[1]),
        mask(185, &[1])
    );
    assert_eq!(
        msg(&text),
        (
            Some(7),
            "line 7: mask line has 185 entries (expected 186, 295 or 296)".into()
        )
    );
    let bad = mask(186, &[]).replacen("0 0 0 0 0", "0 0 0 0 2", 1);
    assert_eq!(
        msg(&format!("3.1 a 25 1\n{bad}\n0\n")),
        (
            Some(2),
            "line 2: mask entry 5 is \"2\" (expected 0 or 1)".into()
        )
    );
    let bad = mask(186, &[]).replacen("0 0 0", "0 00 0", 1);
    let e = err(&format!("3.1 a 25 1\n{bad}\n0\n"));
    assert!(matches!(
        e.syntax(),
        Some(SyntaxError::MaskEntry { index: 2, .. })
    ));
    assert_eq!(
        msg(&format!("3.1 a 25 1\n{}\n", mask(297, &[]))).1,
        "line 2: mask line has 297 entries (expected 186, 295 or 296)"
    );
}

#[test]
fn values_line_errors() {
    let m4 = mask(186, &[1, 2, 3, 4]);
    let head = "3.1 a 25 2\n";
    let good = format!("{m4}\n0 1 2 3 4\n");
    assert_eq!(
        msg(&format!("{head}{good}\n{m4}\n1 1 2 3\n")),
        (
            Some(6),
            "line 6: values line has 3 values for 4 set BAPs".into()
        )
    );
    assert_eq!(
        msg(&format!("{head}{m4}\n0 1 2 3 4 5\n")).1,
        "line 3: values line has 5 values for 4 set BAPs"
    );
    let m1 = mask(186, &[1]);
    assert_eq!(
        msg(&format!("{head}{m1}\n0 12x\n")),
        (Some(3), "line 3: value \"12x\" is not an integer".into())
    );
    assert_eq!(
        msg(&format!("{head}{m1}\n0 1.5\n")).1,
        "line 3: value \"1.5\" is not an integer"
    );
    assert_eq!(
        msg(&format!("{head}{m1}\n0 2147483648\n")).1,
        "line 3: value \"2147483648\" is outside the i32 range"
    );
    assert_eq!(
        msg(&format!("{head}{m1}\n0 -2147483649\n")).1,
        "line 3: value \"-2147483649\" is outside the i32 range"
    );
    for bad in ["x", "-1", "1.0", "4294967296"] {
        assert_eq!(
            msg(&format!("{head}{m1}\n{bad} 1\n")).1,
            format!("line 3: frame number \"{bad}\" is not an integer in 0..=4294967295")
        );
    }
    assert_eq!(
        msg(&format!("# c\n{head}{m1}\n")),
        (
            Some(3),
            "line 3: mask line has no values line after it (end of input)".into()
        )
    );
}

#[test]
fn header_errors() {
    assert_eq!(
        msg(""),
        (
            Some(1),
            "line 1: no header line `<version> <name> <frame_rate> <num_frames>` (the input is empty or holds only comments)".into()
        )
    );
    assert!(matches!(
        err("# only\n\n# comments\n").syntax(),
        Some(SyntaxError::NoHeader)
    ));
    assert_eq!(
        msg("3.1 a 25\n").1,
        "line 1: header has 3 fields (expected `<version> <name> <frame_rate> <num_frames>`)"
    );
    assert_eq!(
        msg(&format!("{}\n0 1\n", mask(186, &[1]))).1,
        "line 1: expected the header `<version> <name> <frame_rate> <num_frames>`, found a mask line"
    );
    assert_eq!(
        msg("v3.1 a 25 1\n").1,
        "line 1: version \"v3.1\" is not a number like 3.1"
    );
    for bad in ["abc", "nan", "NaN", "25fps"] {
        assert_eq!(
            msg(&format!("3.1 a {bad} 1\n")).1,
            format!("line 1: frame rate \"{bad}\" is not a number")
        );
    }
    for bad in ["0", "-25", "inf", "-inf", "1000.5", "1e9", "0.0"] {
        assert_eq!(
            msg(&format!("3.1 a {bad} 1\n")).1,
            format!("line 1: frame rate \"{bad}\" is out of range (expected 0 < rate <= 1000)")
        );
    }
    assert_eq!(ok("3.1 a 1000 0\n").frame_rate, 1000.0);
    assert_eq!(ok("3.1 a 0.0625 0\n").frame_rate, 0.0625);
    for bad in ["-1", "1.5", "x"] {
        assert_eq!(
            msg(&format!("3.1 a 25 {bad}\n")).1,
            format!("line 1: frame count \"{bad}\" is not a non-negative integer")
        );
    }
}

#[test]
fn long_fields_are_shortened_in_messages() {
    let long = "9".repeat(1000);
    let m = msg(&format!("3.1 a 25 1\n{}\n0 {long}\n", mask(186, &[1]))).1;
    assert!(m.len() < 100, "{m}");
    assert!(m.contains('…'));
}

#[test]
fn limits() {
    let frame = |n| format!("{}\n{n} 1\n", mask(186, &[1]));
    let text = format!("3.1 a 25 3\n{}{}{}", frame(0), frame(1), frame(2));
    let limits = ReadLimits {
        max_frames: 2,
        ..ReadLimits::default()
    };
    let e = read_bap_with_limits(&text, &limits).unwrap_err();
    assert!(
        matches!(
            e,
            BapTextError::Limit {
                line: 6,
                limit: LimitKind::Frames(2)
            }
        ),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "line 6: more than 2 frames");

    let limits = ReadLimits {
        max_line_bytes: 100,
        ..ReadLimits::default()
    };
    let e = read_bap_with_limits(&text, &limits).unwrap_err();
    assert!(
        matches!(
            e,
            BapTextError::Limit {
                line: 2,
                limit: LimitKind::LineBytes(100)
            }
        ),
        "{e:?}"
    );
    // Comment lines count too.
    let e = read_bap_with_limits(&format!("#{}\n", "x".repeat(100)), &limits).unwrap_err();
    assert!(matches!(e, BapTextError::Limit { line: 1, .. }), "{e:?}");

    let limits = ReadLimits {
        max_input_bytes: text.len() as u64 - 1,
        ..ReadLimits::default()
    };
    let e = read_bap_with_limits(&text, &limits).unwrap_err();
    assert!(
        matches!(
            e,
            BapTextError::Limit {
                line: 7,
                limit: LimitKind::InputBytes(_)
            }
        ),
        "{e:?}"
    );
    let limits = ReadLimits {
        max_input_bytes: text.len() as u64,
        ..ReadLimits::default()
    };
    assert!(read_bap_with_limits(&text, &limits).is_ok());
}

#[test]
fn reader_errors_not_utf8_and_io() {
    let mut bytes = format!("3.1 a 25 1\n{}\n0 ", mask(186, &[1])).into_bytes();
    bytes.extend_from_slice(b"\xff\xfe\n");
    let e = read_bap_from(&bytes[..]).unwrap_err();
    assert_eq!(e.to_string(), "line 3: line is not valid UTF-8");

    struct Failing;
    impl std::io::Read for Failing {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk on fire"))
        }
    }
    let e = read_bap_from(std::io::BufReader::new(Failing)).unwrap_err();
    assert!(matches!(e, BapTextError::Io(_)));
    assert_eq!(e.line(), None);
    assert_eq!(e.to_string(), "reading .bap text: disk on fire");
}
