//! Segment mode speed: decode (and encode) time per frame of 16-frame DCT segments, for the
//! built-in full 186-BAP demo motion at bap_quant 2 (EVALUATION.md *Speed*), with predictive
//! mode on the same frames through the same `decode` call as the same-run baseline.

use criterion::{Criterion, Throughput};
use fba_codec::segment::{SegmentConfig, encode_segments};
use fba_codec::{EncoderConfig, decode, encode};
use fba_core::demo::{DemoBody, demo_motion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let frames = demo_motion(DemoBody::Full, 250, 25.0);
    let cfg = SegmentConfig {
        bap_quant: 2,
        frame_rate: 25.0,
        ..Default::default()
    };
    let (bytes, _) = encode_segments(&frames, &cfg).unwrap();
    let mut g = c.benchmark_group("segment");
    g.throughput(Throughput::Elements(frames.len() as u64));
    g.bench_function("decode_186_baps_q2", |b| {
        b.iter(|| decode(black_box(&bytes)).unwrap())
    });
    let pcfg = EncoderConfig {
        bap_quant: 2,
        frame_rate: 25.0,
        ..Default::default()
    };
    let (pbytes, _) = encode(&frames, &pcfg).unwrap();
    g.bench_function("predictive_decode_186_baps_q2", |b| {
        b.iter(|| decode(black_box(&pbytes)).unwrap())
    });
    g.bench_function("encode_186_baps_q2", |b| {
        b.iter(|| encode_segments(black_box(&frames), &cfg).unwrap())
    });
    g.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
