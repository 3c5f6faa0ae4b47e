//! Any bytes: the tracker JSON-lines reader and the VMC/OSC parser give readings or errors,
//! never a panic; every reading they give is finite with a unit quaternion, and the frames the
//! JSON-lines reader accepts write and read back.
#![no_main]

use fba_control::direct::tracker::{JsonLinesReader, TrackerFrame, read_jsonl, write_jsonl};
use fba_control::direct::vmc::{VmcReceiver, parse_packet};
use libfuzzer_sys::fuzz_target;

fn check(f: &TrackerFrame) {
    assert!(f.time.is_finite());
    for r in f.roles() {
        let p = f.get(r).expect("seen");
        assert!(p.position.is_finite());
        assert!((p.orientation.length() - 1.0).abs() < 1e-9);
    }
}

fuzz_target!(|data: &[u8]| {
    let frames: Vec<TrackerFrame> = JsonLinesReader::new(data).filter_map(Result::ok).collect();
    for f in &frames {
        check(f);
    }
    if !frames.is_empty() {
        let back = read_jsonl(&write_jsonl(&frames)).expect("fba's own tracker text reads");
        assert_eq!(back.len(), frames.len());
    }
    let _ = parse_packet(data);
    if let Ok(Some(f)) = VmcReceiver::new().feed(data, 0.0) {
        check(&f);
    }
});
