//! Codec speed and decoder state (issue 2; EVALUATION.md *Speed*).
//!
//! The built-in demo motion (`fba_core::demo`), 10 s at 25 fps (250 frames), for the full body
//! (186 BAPs) and the 66-BAP subset (about a 22-joint capture skeleton), encoded with the default
//! [`EncoderConfig`] (`bap_quant` 2, an intra plane every `DEFAULT_INTRA_SECONDS`) unless a variant says otherwise.
//!
//! * `decode/*`: [`StreamingDecoder`] fed the whole stream at once, looping on `update` until
//!   [`Decoded::End`], reading each frame by reference (no clone). Throughput is in frames.
//! * `decode_pull/*`: the pull [`Decoder`] over a byte slice (8 KiB reads), frames by reference.
//! * `raw_f32/*`: the baseline, measured in the same run: the same frames read from a raw
//!   little-endian `f32` buffer (one float per animated BAP per frame) into a [`BapFrame`] with
//!   `set`, i.e. the cost of just filling the output frames.
//! * `encode/*`: [`encode`] of the 250 frames; `raw_f32_write/*` is its baseline (frames to raw
//!   floats).
//!
//! Before the benchmarks, `main` prints the stream sizes and the decoder state per stream.
//!
//! Run: `cargo bench -p fba-codec --bench codec -- --warm-up-time 1 --measurement-time 3`.

use criterion::{BenchmarkId, Criterion, Throughput};
use fba_codec::{Decoded, Decoder, EncoderConfig, FrameInfo, IntraInfo, StreamingDecoder, encode};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::{BapFrame, BapId};
use std::hint::black_box;

/// Frames of every clip: 10 s at 25 fps.
const FRAMES: u32 = 250;
/// Frame rate of the clips.
const FPS: f64 = 25.0;

/// One benchmark input: a body, a quantiser, its frames and its stream.
struct Clip {
    name: &'static str,
    bap_quant: u8,
    ids: Vec<BapId>,
    frames: Vec<BapFrame>,
    bytes: Vec<u8>,
    raw: Vec<u8>,
}

impl Clip {
    fn new(name: &'static str, body: DemoBody, bap_quant: u8) -> Clip {
        let frames = demo_motion(body, FRAMES, FPS);
        let bytes = encode(&frames, &config(bap_quant)).expect("demo encodes").0;
        let ids: Vec<BapId> = body.mask().iter().collect();
        let raw = raw_f32_write(&frames, &ids);
        Clip {
            name,
            bap_quant,
            ids,
            frames,
            bytes,
            raw,
        }
    }

    fn label(&self) -> String {
        format!("{}/q{}", self.name, self.bap_quant)
    }
}

fn config(bap_quant: u8) -> EncoderConfig {
    EncoderConfig {
        bap_quant,
        frame_rate: FPS,
        ..Default::default()
    }
}

fn clips() -> Vec<Clip> {
    vec![
        Clip::new("full186", DemoBody::Full, 2),
        Clip::new("subset66", DemoBody::Subset66, 2),
        Clip::new("subset66", DemoBody::Subset66, 1),
        Clip::new("subset66", DemoBody::Subset66, 8),
    ]
}

/// Decodes the whole stream with the push decoder fed the whole slice; returns the frames seen
/// and calls `each` after every frame.
fn decode_stream(bytes: &[u8], mut each: impl FnMut(&StreamingDecoder, &FrameInfo)) -> u32 {
    let mut dec = StreamingDecoder::new();
    let mut rest = bytes;
    let mut frames = 0;
    loop {
        let (used, ev) = dec.update(rest).expect("demo stream decodes");
        rest = &rest[used..];
        match ev {
            Decoded::Frame(info) => {
                black_box(dec.frame());
                frames += 1;
                each(&dec, &info);
            }
            Decoded::End => break,
            Decoded::NeedMoreData => assert!(!rest.is_empty(), "stream ended without end code"),
        }
    }
    frames
}

/// Decodes with the pull decoder over the slice, frames by reference.
fn decode_pull(bytes: &[u8]) -> u32 {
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

/// The raw baseline's stream: one little-endian `f32` per animated BAP per frame, in index order.
fn raw_f32_write(frames: &[BapFrame], ids: &[BapId]) -> Vec<u8> {
    let mut out = Vec::with_capacity(frames.len() * ids.len() * 4);
    for f in frames {
        for &id in ids {
            out.extend_from_slice(&(f.value_or_default(id) as f32).to_le_bytes());
        }
    }
    out
}

/// The raw baseline's decoder: floats back into one reused [`BapFrame`], read by reference.
fn raw_f32_read(raw: &[u8], ids: &[BapId]) -> u32 {
    let mut frame = BapFrame::new(0);
    let mut frames = 0;
    for chunk in raw.chunks_exact(4 * ids.len()) {
        for (&id, v) in ids.iter().zip(chunk.chunks_exact(4)) {
            let v = f32::from_le_bytes([v[0], v[1], v[2], v[3]]);
            frame.set(id, v.round() as i32);
        }
        frame.number = frames;
        black_box(&frame);
        frames += 1;
    }
    frames
}

/// Heap bytes of the last intra plane's parameters (the ranges table), which
/// [`StreamingDecoder::state_bytes`] does not count.
fn intra_info_bytes(info: Option<&IntraInfo>) -> usize {
    info.map_or(0, |i| {
        i.ranges.capacity() * std::mem::size_of_val(&i.ranges[0])
    })
}

/// Prints stream sizes and decoder state per stream (not timed).
fn report() {
    println!("== fba-codec bench: streams and decoder state ==");
    println!(
        "size_of::<StreamingDecoder>() = {} B (includes the output BapFrame)",
        std::mem::size_of::<StreamingDecoder>()
    );
    println!(
        "size_of::<BapFrame>()         = {} B",
        std::mem::size_of::<BapFrame>()
    );
    println!(
        "{:<14} {:>5} {:>7} {:>10} {:>8} {:>12} {:>11} {:>12} {:>11}",
        "clip",
        "baps",
        "bytes",
        "bytes/frm",
        "kbps",
        "state_bytes",
        "intra_info",
        "total_state",
        "input_buf"
    );
    let mut plane_bits = Vec::new();
    for c in clips() {
        let n = c.ids.len();
        let mut max_state = 0usize;
        let mut max_info = 0usize;
        // (planes, bits) of intra and of P planes.
        let mut planes = [(0u64, 0u64); 2];
        let frames = decode_stream(&c.bytes, |d, info| {
            max_state = max_state.max(d.state_bytes());
            max_info = max_info.max(intra_info_bytes(d.intra_info()));
            if let Some(p) = info.plane {
                let e = &mut planes[usize::from(!p.is_intra)];
                e.0 += 1;
                e.1 += p.bits;
            }
        });
        plane_bits.push((c.label(), planes));
        assert_eq!(frames, FRAMES);
        let secs = frames as f64 / FPS;
        let total = std::mem::size_of::<StreamingDecoder>() + max_state + max_info;
        println!(
            "{:<14} {:>5} {:>7} {:>10.1} {:>8.2} {:>12} {:>11} {:>12} {:>11}",
            c.label(),
            n,
            c.bytes.len(),
            c.bytes.len() as f64 / frames as f64,
            8.0 * c.bytes.len() as f64 / secs / 1000.0,
            max_state,
            max_info,
            total,
            c.bytes.len()
        );
    }
    println!(
        "state_bytes: max over the stream of StreamingDecoder::state_bytes(), sampled after \
         every frame; intra_info: IntraInfo::ranges heap; total_state = size_of + both; \
         input_buf: the whole stream, buffered when fed in one slice"
    );
    for (label, [(ni, bi), (np, bp)]) in plane_bits {
        println!(
            "{label}: {ni} intra planes, {:.0} bits each; {np} P planes, {:.0} bits each",
            bi as f64 / ni.max(1) as f64,
            bp as f64 / np.max(1) as f64
        );
    }
    for c in clips().iter().take(2) {
        println!(
            "raw f32 baseline {}: {} B ({:.1} B/frame, {:.2} kbps)",
            c.label(),
            c.raw.len(),
            c.raw.len() as f64 / FRAMES as f64,
            8.0 * c.raw.len() as f64 / (FRAMES as f64 / FPS) / 1000.0
        );
    }
    println!();
}

fn bench_decode(c: &mut Criterion) {
    let clips = clips();
    let mut g = c.benchmark_group("decode");
    g.throughput(Throughput::Elements(FRAMES as u64));
    for clip in &clips {
        g.bench_with_input(BenchmarkId::from_parameter(clip.label()), clip, |b, c| {
            b.iter(|| decode_stream(black_box(&c.bytes), |_, _| {}))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("decode_pull");
    g.throughput(Throughput::Elements(FRAMES as u64));
    let clip = &clips[1];
    g.bench_with_input(BenchmarkId::from_parameter(clip.label()), clip, |b, c| {
        b.iter(|| decode_pull(black_box(&c.bytes)))
    });
    g.finish();

    let mut g = c.benchmark_group("raw_f32");
    g.throughput(Throughput::Elements(FRAMES as u64));
    for clip in clips.iter().take(2) {
        g.bench_with_input(BenchmarkId::from_parameter(clip.name), clip, |b, c| {
            b.iter(|| raw_f32_read(black_box(&c.raw), &c.ids))
        });
    }
    g.finish();
}

fn bench_encode(c: &mut Criterion) {
    let clips = clips();
    let mut g = c.benchmark_group("encode");
    g.throughput(Throughput::Elements(FRAMES as u64));
    for clip in &clips {
        g.bench_with_input(BenchmarkId::from_parameter(clip.label()), clip, |b, c| {
            let cfg = config(c.bap_quant);
            b.iter(|| encode(black_box(&c.frames), &cfg).expect("demo encodes"))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("raw_f32_write");
    g.throughput(Throughput::Elements(FRAMES as u64));
    for clip in clips.iter().take(2) {
        g.bench_with_input(BenchmarkId::from_parameter(clip.name), clip, |b, c| {
            b.iter(|| raw_f32_write(black_box(&c.frames), &c.ids))
        });
    }
    g.finish();
}

/// Rate-controlled encoding (`EncoderConfig::target_kbps`) of the same clips, next to the plain
/// encode of the group above, measured in the same run.
fn bench_encode_rate(c: &mut Criterion) {
    let clips = clips();
    let mut g = c.benchmark_group("encode_kbps");
    g.throughput(Throughput::Elements(FRAMES as u64));
    for clip in clips.iter().take(2) {
        for kbps in [4.0, 8.0] {
            let id = format!("{}_{kbps}kbps", clip.name);
            g.bench_with_input(BenchmarkId::from_parameter(id), clip, |b, c| {
                let cfg = EncoderConfig {
                    target_kbps: Some(kbps),
                    ..config(c.bap_quant)
                };
                b.iter(|| encode(black_box(&c.frames), &cfg).expect("demo encodes"))
            });
        }
    }
    g.finish();
}

/// Joint level choice (`EncoderConfig::sensitivity`, on the default body's vertices of the
/// animated joints) against rounding, at a fixed quantiser and under a rate, in the same run.
fn bench_encode_joint(c: &mut Criterion) {
    let clips = clips();
    let mut g = c.benchmark_group("encode_joint");
    g.throughput(Throughput::Elements(FRAMES as u64));
    for clip in clips.iter().take(3) {
        let sens = fba_codec::SensitivityRef(std::sync::Arc::new(
            fba_body::metric::VertexSensitivity::new(
                fba_body::skeleton::Skeleton::hanim(),
                fba_body::metric::measured_joints(clip.frames[0].mask()),
            ),
        ));
        for (name, kbps) in [("", None), ("_8kbps", Some(8.0))] {
            let id = format!("{}{name}", clip.label());
            g.bench_with_input(BenchmarkId::from_parameter(id), clip, |b, c| {
                let cfg = EncoderConfig {
                    target_kbps: kbps,
                    sensitivity: Some(sens.clone()),
                    ..config(c.bap_quant)
                };
                b.iter(|| encode(black_box(&c.frames), &cfg).expect("demo encodes"))
            });
        }
    }
    g.finish();
}

fn main() {
    report();
    let mut c = Criterion::default().configure_from_args();
    bench_decode(&mut c);
    bench_encode(&mut c);
    bench_encode_rate(&mut c);
    bench_encode_joint(&mut c);
    c.final_summary();
}
