//! Any bytes: the decoder returns frames or an error, never panics, hangs or grows without bound.
#![no_main]

use fba_codec::{Decoder, Limits};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let limits = Limits { max_frames: 100_000, ..Limits::default() };
    let mut dec = Decoder::with_limits(data, limits);
    while let Ok(Some(_)) = dec.next_frame_info() {}
});
