//! Fuzz target for the ASCII `.bap` reader (`fba_formats::bap_text`): any input is read without
//! panicking, and whatever reads is written and read back to the same frames.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The byte reader must agree with the text reader on every input.
    let from_bytes = fba_formats::read_bap_from(data);
    let Ok(s) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(file) = fba_formats::read_bap(s) else {
        assert!(from_bytes.is_err());
        return;
    };
    assert_eq!(from_bytes.ok().as_ref(), Some(&file));
    for greta in [false, true] {
        let opts = fba_formats::WriteOptions {
            greta,
            version: None,
        };
        // Writing may refuse (BAP 296 in Greta mode, a rate the header shows as 0).
        let Ok(out) = fba_formats::write_bap(&file, &opts) else {
            continue;
        };
        let back = fba_formats::read_bap(&out).expect("written text reads back");
        assert_eq!(back.frames, file.frames);
        assert_eq!(
            fba_formats::write_bap(&back, &opts).expect("rewrites"),
            out,
            "writing is stable"
        );
    }
});
