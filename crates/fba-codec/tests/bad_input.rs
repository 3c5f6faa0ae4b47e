//! Bad input never panics, hangs or allocates without bound: truncation at every byte, random
//! bit flips and random bytes give an error or valid frames (STYLE §2).

mod common;

use fba_codec::{DecodeError, Decoder, EncoderConfig, Limits, decode, encode};
use fba_core::demo::{DemoBody, demo_motion};
use proptest::prelude::*;

fn sample_stream() -> Vec<u8> {
    let frames = demo_motion(DemoBody::Subset66, 40, 25.0);
    encode(
        &frames,
        &EncoderConfig {
            intra_period: Some(15),
            ..Default::default()
        },
    )
    .unwrap()
    .0
}

/// Decodes everything, returning frames decoded before any error; asserts the frame count stays
/// within what the bytes could produce.
fn decode_all(bytes: &[u8]) -> (usize, Option<DecodeError>) {
    let limits = Limits {
        max_frames: 10_000,
        ..Limits::default()
    };
    let mut dec = Decoder::with_limits(bytes, limits);
    let mut n = 0;
    loop {
        match dec.next_frame_info() {
            Ok(Some(_)) => n += 1,
            Ok(None) => return (n, None),
            Err(e) => return (n, Some(e)),
        }
    }
}

#[test]
fn truncated_at_every_byte_is_an_error_not_a_panic() {
    let bytes = sample_stream();
    let full = decode(&bytes).unwrap().frames.len();
    for cut in 0..bytes.len() {
        let (n, err) = decode_all(&bytes[..cut]);
        let err = err.unwrap_or_else(|| panic!("cut at {cut}: no error"));
        assert!(n <= full);
        let msg = err.to_string();
        assert!(
            msg.contains("truncated") || msg.contains("malformed"),
            "cut at {cut}: {msg}"
        );
    }
}

#[test]
fn every_single_bit_flip_is_handled() {
    let frames = demo_motion(DemoBody::Subset66, 12, 25.0);
    let bytes = encode(
        &frames,
        &EncoderConfig {
            intra_period: Some(5),
            ..Default::default()
        },
    )
    .unwrap()
    .0;
    for bit in 0..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[bit / 8] ^= 0x80 >> (bit % 8);
        let _ = decode_all(&b);
    }
}

#[test]
fn errors_name_the_element_and_bit() {
    let mut bytes = sample_stream();
    // Byte 9 holds is_intra, fba_object_mask and is_frame_rate of the first plane (after
    // 00 00 01 BA 7F 00 00 01 BB): set fba_object_mask to 0.
    bytes[9] &= 0b1001_1111;
    let err = decode(&bytes).unwrap_err().to_string();
    assert_eq!(err, "malformed fba_object_mask at bit 73: no parameter set");
    let err = decode(b"RIFF....").unwrap_err().to_string();
    assert!(
        err.starts_with("malformed fba_object_start_code at bit 0"),
        "{err}"
    );
    let mut bytes = sample_stream();
    bytes[9] |= 0b0010_0000; // FAPs announced
    let err = decode(&bytes).unwrap_err().to_string();
    assert!(
        err.starts_with("unsupported face animation parameters"),
        "{err}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..600)) {
        let mut b = vec![0, 0, 1, 0xBA];
        b.extend_from_slice(&tail);
        let _ = decode_all(&b);
        let _ = decode_all(&tail);
    }

    #[test]
    fn random_flips_never_panic(flips in proptest::collection::vec((any::<usize>(), 0u8..8), 1..12)) {
        let mut b = sample_stream();
        let n = b.len();
        for (i, bit) in flips {
            b[i % n] ^= 1 << bit;
        }
        let _ = decode_all(&b);
    }

    #[test]
    fn random_bytes_after_a_valid_intra_plane(tail in proptest::collection::vec(any::<u8>(), 0..300)) {
        let mut b = sample_stream();
        b.truncate(120);
        b.extend_from_slice(&tail);
        let _ = decode_all(&b);
    }
}

#[test]
fn huge_skip_counts_hit_the_limit() {
    use fba_codec::syntax::{FrameRate, PlaneHeader};
    use fba_core::bits::BitWriter;
    let mut w = BitWriter::new();
    w.write_start_code_aligned(0xBA);
    let fr = FrameRate {
        frame_rate: 25,
        seconds: 0,
        frequency_offset: false,
    };
    PlaneHeader {
        is_intra: true,
        frame_rate: Some(fr),
        time_code: None,
        skip_frames: 10_000_000,
    }
    .write(&mut w);
    let bytes = w.into_bytes();
    assert!(bytes.len() > 300_000);
    let (n, err) = decode_all(&bytes);
    assert_eq!(n, 0);
    assert_eq!(
        err.expect("an error").to_string(),
        "limit exceeded: skip_frames at bit 57651"
    );
}
