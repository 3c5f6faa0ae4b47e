//! Any text as a joint-map file over a small rig: an error naming the line, or a map, never a
//! panic.
#![no_main]

use fba_formats::bvh::read_bvh;
use fba_formats::retarget::{JointMap, Side};
use libfuzzer_sys::fuzz_target;

const RIG: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT LeftUpLeg\n {\n  OFFSET 9 -6 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT LeftLeg\n  {\n   OFFSET 0 -42 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 -40 0\n   }\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033\n0 95 0 0 0 0 0 0 0 10 0 0\n";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let bvh = read_bvh(RIG).expect("the rig reads");
    let mut map = JointMap::auto(&bvh, Side::Left).unwrap_or_default();
    let _ = map.apply_file(&bvh, text);
});
