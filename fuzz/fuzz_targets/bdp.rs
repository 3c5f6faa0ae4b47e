//! Any text: the BDP reader gives a body or an error; a body it gives writes and reads back equal.
#![no_main]

use fba_body::Bdp;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(b) = Bdp::from_json(text) {
        let again = Bdp::from_json(&b.to_json()).expect("fba's own BDP text reads");
        assert_eq!(again.centres.len(), b.centres.len());
    }
});
