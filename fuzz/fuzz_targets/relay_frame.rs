//! Any bytes as a relay message (crates/fba-relay/src/frame.rs): the parsers return a message
//! or an error, never panic, and a message they accept re-encodes to exactly the same bytes.
#![no_main]

use bytes::Bytes;
use fba_relay::frame::{encode_client, encode_server, parse_client, parse_server};
use libfuzzer_sys::fuzz_target;

/// A limit below the input sizes the fuzzer tries, so the size check is exercised too.
const MAX: usize = 4096;

fuzz_target!(|data: &[u8]| {
    let b = Bytes::copy_from_slice(data);
    if let Ok(m) = parse_client(&b, MAX) {
        assert_eq!(&encode_client(&m)[..], data);
    }
    if let Ok(m) = parse_server(&b, MAX) {
        assert_eq!(&encode_server(&m)[..], data);
    }
});
