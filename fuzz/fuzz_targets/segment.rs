//! Segment mode end to end: arbitrary frames are encoded in segment mode (quantiser, intra
//! period and values from the input), decoded whole and chunk by chunk (same frames, every value
//! within the documented bound), then the stream is damaged with the rest of the input (bit
//! flips, a cut) and decoded again, which must never panic. This makes segment streams reachable
//! for the decoder whatever the decoder target's corpus holds.
#![no_main]

use fba_codec::segment::{SegmentConfig, Steps, encode_segments, value_error_bound};
use fba_codec::{Decoded, Limits, StreamingDecoder, decode};
use fba_core::{BapFrame, BapId};
use libfuzzer_sys::fuzz_target;

const IDS: [u16; 4] = [10, 38, 181, 200];

fn chunked(bytes: &[u8], chunk: usize) -> Option<Vec<BapFrame>> {
    let mut dec = StreamingDecoder::with_limits(Limits {
        max_frames: 20_000,
        ..Limits::default()
    });
    let mut out = Vec::new();
    for piece in bytes.chunks(chunk.max(1)) {
        let mut rest = piece;
        loop {
            let (used, ev) = dec.update(rest).ok()?;
            rest = &rest[used..];
            match ev {
                Decoded::Frame(_) => out.push(dec.frame().clone()),
                Decoded::End => return Some(out),
                Decoded::NeedMoreData if rest.is_empty() => break,
                Decoded::NeedMoreData => {}
            }
        }
    }
    dec.finish().ok().map(|_| out)
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (head, rest) = data.split_at(4);
    let q = head[0] % 32;
    let period = 1 + head[1] as u32;
    let nframes = (head[2] as usize).min(rest.len() / 8);
    let (values, damage) = rest.split_at(nframes * 8);
    let frames: Vec<BapFrame> = values
        .chunks(8)
        .enumerate()
        .map(|(i, v)| {
            let mut f = BapFrame::new(i as u32);
            for (k, &id) in IDS.iter().enumerate() {
                // 16-bit values scaled up to about ±2^23: angles, translations, extensions.
                let x = i16::from_le_bytes([v[2 * k], v[2 * k + 1]]) as i32 * 128;
                f.set(BapId::new(id).unwrap(), x);
            }
            f
        })
        .collect();
    let cfg = SegmentConfig {
        bap_quant: q,
        intra_period: Some(period),
        frame_rate: 30.0,
        ..Default::default()
    };
    let (bytes, _) = encode_segments(&frames, &cfg).expect("segment encode");
    let whole = decode(&bytes)
        .expect("decode of fba's own segment stream")
        .frames;
    assert_eq!(whole.len(), frames.len());
    let max_abs = frames
        .iter()
        .flat_map(|f| f.iter().map(|(_, v)| (v as f64).abs()))
        .fold(0.0, f64::max);
    for (a, b) in frames.iter().zip(&whole) {
        for (id, v) in a.iter() {
            let e = (b.get(id).unwrap() as f64 - v as f64).abs();
            assert!(
                e <= value_error_bound(Steps::of(id, q), max_abs),
                "{id}: error {e}"
            );
        }
    }
    assert_eq!(
        chunked(&bytes, 1 + head[3] as usize % 13).as_deref(),
        Some(&whole[..])
    );
    // Damage: flip bits picked by the rest of the input, cut at a byte it picks.
    let mut bad = bytes.clone();
    for pair in damage.chunks(2) {
        let i = 4 + pair[0] as usize * 7 % bad.len().saturating_sub(4).max(1);
        if i < bad.len() {
            bad[i] ^= 1 << (pair.get(1).copied().unwrap_or(0) % 8);
        }
    }
    let cut = damage
        .first()
        .map_or(bad.len(), |&c| bad.len() - (c as usize % bad.len().max(1)));
    let _ = decode(&bad[..cut]);
    let _ = chunked(&bad[..cut], 1 + head[3] as usize % 7);
});
