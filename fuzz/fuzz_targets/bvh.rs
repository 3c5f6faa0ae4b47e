//! Fuzz target for the BVH reader (`fba_formats::bvh`): any input is read without panicking,
//! the byte reader agrees with the text reader, and whatever reads is written and read back to
//! bit-identical data, with the writer stable on its own output.
#![no_main]

use fba_formats::bvh::{Bvh, read_bvh, read_bvh_from, write_bvh};
use libfuzzer_sys::fuzz_target;

/// The data with every number as its bits, so that -0 and 0 differ.
fn bits(b: &Bvh) -> impl PartialEq + std::fmt::Debug {
    let v3 = |v: &[f64; 3]| v.map(f64::to_bits);
    (
        b.joints
            .iter()
            .map(|j| {
                (
                    j.name.clone(),
                    j.parent,
                    v3(&j.offset),
                    j.channels.clone(),
                    j.end_site.as_ref().map(v3),
                )
            })
            .collect::<Vec<_>>(),
        b.frame_time.to_bits(),
        b.num_channels,
        b.frames.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
    )
}

fuzz_target!(|data: &[u8]| {
    let from_bytes = read_bvh_from(data);
    let Ok(text) = std::str::from_utf8(data) else {
        assert!(from_bytes.is_err());
        return;
    };
    let Ok(b) = read_bvh(text) else {
        assert!(from_bytes.is_err());
        return;
    };
    assert_eq!(from_bytes.ok().as_ref().map(bits), Some(bits(&b)));
    assert!(b.validate().is_ok(), "read data breaks the invariants");
    let out = write_bvh(&b);
    let back = read_bvh(&out).expect("written text reads back");
    assert_eq!(bits(&back), bits(&b));
    assert_eq!(write_bvh(&back), out, "writing is stable");
});
