//! Any bytes: the GLB reader returns its chunks or an error, never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = fba_formats::read_glb(data);
});
