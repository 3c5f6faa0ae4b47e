//! A fixed workload for instruction counts (`valgrind --tool=callgrind`), EVALUATION.md *Speed*.
//!
//! Encodes the built-in demo motion once (250 frames at 25 fps, default `EncoderConfig`), then
//! runs `N` iterations of: decode the whole stream with `StreamingDecoder` (frames by reference),
//! the raw-`f32` baseline (the same frames read from one float per BAP into a `BapFrame`) and,
//! with `--encode`, one encode of the 250 frames; with `--pull`, one decode with the pull
//! `Decoder` over the slice. Each part is its own non-inlined function, so
//! `callgrind_annotate --inclusive=yes` splits the counts per part within one run; the difference
//! between runs at two `N` gives the per-iteration cost.
//!
//! ```text
//! cargo build --release -p fba-codec --example decode_loop
//! valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.1 target/release/examples/decode_loop 1
//! valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.11 target/release/examples/decode_loop 11
//! ```
//!
//! Usage: `decode_loop [N=100] [66|186] [--q Q] [--encode] [--pull]`.

use fba_codec::{Decoded, Decoder, EncoderConfig, StreamingDecoder, encode};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::{BapFrame, BapId};
use std::hint::black_box;

const FRAMES: u32 = 250;
const FPS: f64 = 25.0;

#[inline(never)]
fn decode_all(bytes: &[u8]) -> u64 {
    let mut dec = StreamingDecoder::new();
    let mut rest = bytes;
    let mut frames = 0;
    loop {
        let (used, ev) = dec.update(rest).expect("demo stream decodes");
        rest = &rest[used..];
        match ev {
            Decoded::Frame(_) => {
                black_box(dec.frame());
                frames += 1;
            }
            Decoded::End => break,
            Decoded::NeedMoreData => assert!(!rest.is_empty(), "stream ended without end code"),
        }
    }
    frames
}

#[inline(never)]
fn decode_pull_all(bytes: &[u8]) -> u64 {
    let mut dec = Decoder::new(bytes);
    let mut frames = 0;
    while dec
        .next_frame_info()
        .expect("demo stream decodes")
        .is_some()
    {
        black_box(dec.frame());
        frames += 1;
    }
    frames
}

#[inline(never)]
fn raw_all(raw: &[u8], ids: &[BapId]) -> u64 {
    let mut frame = BapFrame::new(0);
    let mut frames = 0;
    for chunk in raw.chunks_exact(4 * ids.len()) {
        for (&id, v) in ids.iter().zip(chunk.chunks_exact(4)) {
            let v = f32::from_le_bytes([v[0], v[1], v[2], v[3]]);
            frame.set(id, v.round() as i32);
        }
        frame.number = frames as u32;
        black_box(&frame);
        frames += 1;
    }
    frames
}

#[inline(never)]
fn encode_all(frames: &[BapFrame], cfg: &EncoderConfig) -> usize {
    encode(frames, cfg).expect("demo encodes").0.len()
}

fn main() {
    let mut n = 100u32;
    let mut body = DemoBody::Subset66;
    let mut q = fba_codec::DEFAULT_BAP_QUANT;
    let mut with_encode = false;
    let mut with_pull = false;
    let mut args = std::env::args().skip(1);
    let mut first = true;
    while let Some(a) = args.next() {
        match a.as_str() {
            "66" if !first => body = DemoBody::Subset66,
            "186" if !first => body = DemoBody::Full,
            "--encode" => with_encode = true,
            "--pull" => with_pull = true,
            "--q" => {
                q = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--q 0..=31")
            }
            _ if first => n = a.parse().expect("N: a number of iterations"),
            _ => panic!("usage: decode_loop [N] [66|186] [--q Q] [--encode] [--pull]"),
        }
        first = false;
    }
    let frames = demo_motion(body, FRAMES, FPS);
    let cfg = EncoderConfig {
        bap_quant: q,
        frame_rate: FPS,
        ..Default::default()
    };
    let bytes = encode(&frames, &cfg).expect("demo encodes").0;
    let ids: Vec<BapId> = body.mask().iter().collect();
    let raw: Vec<u8> = frames
        .iter()
        .flat_map(|f| {
            ids.iter()
                .flat_map(|&id| (f.value_or_default(id) as f32).to_le_bytes())
        })
        .collect();
    let (mut dec, mut pull, mut base, mut enc) = (0u64, 0u64, 0u64, 0usize);
    for _ in 0..n {
        dec += decode_all(black_box(&bytes));
        if with_pull {
            pull += decode_pull_all(black_box(&bytes));
        }
        base += raw_all(black_box(&raw), &ids);
        if with_encode {
            enc += encode_all(black_box(&frames), &cfg);
        }
    }
    println!(
        "{} BAPs, bap_quant {q}, {} B stream: {n} iterations, {dec} frames decoded, {pull} pulled, {base} raw, \
         {enc} B encoded",
        ids.len(),
        bytes.len()
    );
}
