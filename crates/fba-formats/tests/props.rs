//! Properties: the reader never panics (random text, random bytes, mutated samples), and
//! write → read gives the frames back (generated files with extension BAPs, any i32 value).

mod common;

use std::io::BufReader;
use std::sync::OnceLock;

use fba_core::{BapFrame, BapId, NUM_BAPS};
use fba_formats::{BapFile, WriteOptions, read_bap, read_bap_from, write_bap};
use proptest::prelude::*;

/// The sample and vector texts, read once (empty when the directories are absent).
fn corpus() -> &'static [String] {
    static CORPUS: OnceLock<Vec<String>> = OnceLock::new();
    CORPUS.get_or_init(|| {
        let mut v = Vec::new();
        for (dir, suffix) in [
            (common::samples_dir(), ".bap"),
            (common::samples_dir(), ".fap"),
            (common::vectors_dir(), ".bap"),
        ] {
            for p in common::files(&dir, suffix).unwrap_or_default() {
                if let Ok(t) = std::fs::read_to_string(&p) {
                    v.push(t);
                }
            }
        }
        v
    })
}

/// If `text` reads, writing it and reading it again gives the same frames.
fn check_round_trip(text: &str) {
    let Ok(file) = read_bap(text) else { return };
    for greta in [false, true] {
        let opts = WriteOptions {
            greta,
            version: None,
        };
        // Writing may refuse (BAP 296 in Greta mode, a rate that shows as 0), never panic.
        let Ok(out) = write_bap(&file, &opts) else {
            continue;
        };
        let back = read_bap(&out).unwrap_or_else(|e| panic!("{e}\n{out}"));
        assert!(common::same_frames(&file.frames, &back.frames));
        assert_eq!(write_bap(&back, &opts).unwrap(), out, "writing is stable");
    }
}

/// A frame with a random mask (extension BAPs included) and any i32 values.
fn arb_frame() -> impl Strategy<Value = BapFrame> {
    (
        any::<u32>(),
        prop::collection::vec((1..=NUM_BAPS as u16, any::<i32>()), 0..40),
        prop::bool::weighted(0.3),
    )
        .prop_map(|(number, set, all)| {
            let mut f = BapFrame::new(number);
            for (i, v) in set {
                f.set(BapId::new(i).unwrap(), v);
            }
            if all {
                for id in BapId::all().take(186) {
                    f.set(id, id.index() as i32 * 3 - 400);
                }
            }
            f
        })
}

fn arb_file() -> impl Strategy<Value = BapFile> {
    (
        "[A-Za-z0-9_.-]{1,12}",
        prop_oneof![
            Just(25.0),
            Just(29.97),
            (1u32..=100_000).prop_map(|k| f64::from(k) / 100.0),
        ],
        prop::collection::vec(arb_frame(), 0..12),
    )
        .prop_map(|(name, fps, frames)| BapFile::new(name, fps, frames))
}

/// One edit of a text.
#[derive(Clone, Debug)]
enum Edit {
    /// Delete up to a few bytes.
    Delete(usize, usize),
    /// Insert a snippet.
    Insert(usize, String),
    /// Replace a byte by a printable character.
    Replace(usize, char),
    /// Replace the digit nearest a position by another digit (the structure mostly survives).
    Digit(usize, u8),
    /// Insert a comment or blank line before a line.
    CommentLine(usize, String),
    /// Insert spaces or tabs next to a space.
    Whitespace(usize, String),
    /// Duplicate a line.
    DuplicateLine(usize),
    /// Delete a line and the next (a whole frame, if it starts at a mask line).
    DeleteTwoLines(usize),
}

/// Edits that break the structure as often as not.
fn arb_rough_edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 0usize..8).prop_map(|(a, n)| Edit::Delete(a, n)),
        (
            any::<usize>(),
            "[0-9 \t\r\n#.x+-]{0,12}|2147483648|4294967296|1e400|nan"
        )
            .prop_map(|(a, s)| Edit::Insert(a, s)),
        (any::<usize>(), prop::char::range(' ', '~')).prop_map(|(a, c)| Edit::Replace(a, c)),
        any::<usize>().prop_map(Edit::DuplicateLine),
        any::<usize>().prop_map(Edit::DeleteTwoLines),
    ]
}

/// Edits that mostly keep a file readable.
fn arb_gentle_edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 0u8..10).prop_map(|(a, d)| Edit::Digit(a, d)),
        (any::<usize>(), "(#[ -~]{0,20})?\r?").prop_map(|(a, s)| Edit::CommentLine(a, s)),
        (any::<usize>(), "[ \t]{1,3}").prop_map(|(a, s)| Edit::Whitespace(a, s)),
    ]
}

fn lines_of(b: &[u8]) -> Vec<Vec<u8>> {
    b.split_inclusive(|&c| c == b'\n')
        .map(<[u8]>::to_vec)
        .collect()
}

/// Applies `edits` to ASCII `text` (positions taken modulo the length).
fn mutate(text: &str, edits: &[Edit]) -> String {
    let mut b: Vec<u8> = text.as_bytes().to_vec();
    for e in edits {
        let at = |a: usize, len: usize| a % (len + 1);
        match e {
            Edit::Delete(a, n) => {
                let s = at(*a, b.len());
                let end = (s + n).min(b.len());
                b.drain(s..end);
            }
            Edit::Insert(a, s) => {
                let p = at(*a, b.len());
                b.splice(p..p, s.bytes());
            }
            Edit::Replace(a, c) => {
                if !b.is_empty() {
                    let p = a % b.len();
                    b[p] = *c as u8;
                }
            }
            Edit::Digit(a, d) => {
                if !b.is_empty() {
                    let p = a % b.len();
                    if let Some(q) = (p..b.len()).chain(0..p).find(|&q| b[q].is_ascii_digit()) {
                        b[q] = b'0' + d;
                    }
                }
            }
            Edit::Whitespace(a, s) => {
                if !b.is_empty() {
                    let p = a % b.len();
                    if let Some(q) = (p..b.len()).chain(0..p).find(|&q| b[q] == b' ') {
                        b.splice(q..q, s.bytes());
                    }
                }
            }
            Edit::CommentLine(a, s) => {
                let mut lines = lines_of(&b);
                let i = at(*a, lines.len());
                lines.insert(i, format!("{s}\n").into_bytes());
                b = lines.concat();
            }
            Edit::DuplicateLine(a) => {
                let mut lines = lines_of(&b);
                if !lines.is_empty() {
                    let i = a % lines.len();
                    let l = lines[i].clone();
                    lines.insert(i, l);
                    b = lines.concat();
                }
            }
            Edit::DeleteTwoLines(a) => {
                let mut lines = lines_of(&b);
                if !lines.is_empty() {
                    let i = a % lines.len();
                    let end = (i + 2).min(lines.len());
                    lines.drain(i..end);
                    b = lines.concat();
                }
            }
        }
    }
    String::from_utf8(b).unwrap_or_default()
}

proptest! {
    #[test]
    fn random_text_never_panics(s in any::<String>()) {
        let _ = read_bap(&s);
        check_round_trip(&s);
    }

    #[test]
    fn random_bytes_never_panic(b in prop::collection::vec(any::<u8>(), 0..2000)) {
        let _ = read_bap_from(&b[..]);
    }

    #[test]
    fn bap_like_text_never_panics(
        s in "(3\\.[12] [a-z]{1,3} [0-9.]{1,4} [0-9]{1,2}\n)?([01 \t#\r\n]{0,700}|[0-9 \t\r\n-]{0,60}){0,6}"
    ) {
        let _ = read_bap(&s);
        check_round_trip(&s);
    }

    #[test]
    fn mutated_samples_never_panic(
        which in any::<usize>(),
        edits in prop::collection::vec(prop_oneof![arb_rough_edit(), arb_gentle_edit()], 1..5),
    ) {
        let corpus = corpus();
        if corpus.is_empty() {
            return Ok(());
        }
        let text = mutate(&corpus[which % corpus.len()], &edits);
        let _ = read_bap(&text);
        check_round_trip(&text);
    }

    #[test]
    fn gently_mutated_samples_round_trip(
        which in any::<usize>(),
        edits in prop::collection::vec(arb_gentle_edit(), 1..5),
    ) {
        let corpus = corpus();
        if corpus.is_empty() {
            return Ok(());
        }
        let text = mutate(&corpus[which % corpus.len()], &edits);
        let _ = read_bap(&text);
        check_round_trip(&text);
    }

    #[test]
    fn write_then_read_is_identical(file in arb_file()) {
        let out = write_bap(&file, &WriteOptions::default()).unwrap();
        let back = read_bap(&out).unwrap();
        prop_assert_eq!(&back.frames, &file.frames);
        prop_assert_eq!(&back.name, &file.name);
        prop_assert_eq!(back.frame_rate, file.frame_rate);
        let ext = file.frames.iter().any(|f| f.mask().has_extension());
        prop_assert_eq!(back.version.as_str(), if ext { "3.2" } else { "3.1" });
        let want_entries = match (ext, file.frames.is_empty()) {
            (_, true) => 0,
            (true, _) => 296,
            (false, _) => 186,
        };
        prop_assert_eq!(back.mask_entries, want_entries);
        prop_assert_eq!(&back.version, &file.version);
        let rising = file.frames.windows(2).all(|w| w[0].number < w[1].number);
        prop_assert_eq!(back.warnings.is_empty(), rising, "{:?}", back.warnings);
        prop_assert_eq!(write_bap(&back, &WriteOptions::default()).unwrap(), out);
    }

    #[test]
    fn greta_write_then_read_is_identical(file in arb_file()) {
        let has_296 = file
            .frames
            .iter()
            .any(|f| f.get(BapId::new(296).unwrap()).is_some());
        let opts = WriteOptions { greta: true, version: None };
        match write_bap(&file, &opts) {
            Err(e) => prop_assert!(has_296, "{e}"),
            Ok(out) => {
                prop_assert!(!has_296);
                prop_assert!(!out.lines().any(|l| l.trim_start().starts_with('#')));
                for l in out.lines().skip(1).step_by(2) {
                    prop_assert!(l.split(' ').count() <= 295);
                }
                let back = read_bap(&out).unwrap();
                prop_assert_eq!(&back.frames, &file.frames);
            }
        }
    }

    #[test]
    fn reading_does_not_depend_on_chunking(file in arb_file(), cap in 1usize..300) {
        let out = write_bap(&file, &WriteOptions::default()).unwrap();
        let whole = read_bap(&out).unwrap();
        let chunked = read_bap_from(BufReader::with_capacity(cap, out.as_bytes())).unwrap();
        prop_assert_eq!(chunked, whole);
    }
}
