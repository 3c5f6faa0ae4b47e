//! The adaptive arithmetic coder (MPEG4_BODY §3.4, DECISIONS §9): hand-computed streams, and
//! properties over random alphabets and symbol sequences — long zero runs (stuffing), model
//! rescales, the bit counter agreeing with the writer, and the exact rewind.

use fba_codec::arith::{AdaptiveModel, ArithDecoder, ArithEncoder, Model, UniformModel};
use fba_core::bits::{BitCounter, BitReader, BitSink, BitWriter};
use proptest::prelude::*;

fn bits_of(w: &BitWriter) -> String {
    let bytes = w.as_bytes();
    (0..w.bit_pos())
        .map(|i| {
            if bytes[(i / 8) as usize] & (0x80 >> (i % 8)) != 0 {
                '1'
            } else {
                '0'
            }
        })
        .collect()
}

fn encode_uniform(n: u32, symbols: &[usize]) -> BitWriter {
    let mut w = BitWriter::new();
    let mut e = ArithEncoder::new();
    for &k in symbols {
        e.encode(&mut w, &UniformModel::new(n), k);
    }
    e.flush(&mut w);
    w
}

#[test]
fn hand_computed_streams() {
    // n = 2, symbol 0 owns [1, 2): high = 0 + 65536·2/2 − 1 = 65535, low = 65536·1/2 = 32768.
    // low ≥ q2: emit 1, low = 0, high = 32767, doubled to 0..65535: no more shifts.
    // Flush: pending = 1, low < q1: emit 0 then the pending 1. Stream: 1 01.
    assert_eq!(bits_of(&encode_uniform(2, &[0])), "101");
    // n = 2, symbol 1 owns [0, 1): high = 32767 < q2: emit 0. Flush: 01. Stream: 0 01.
    assert_eq!(bits_of(&encode_uniform(2, &[1])), "001");
    // n = 3, symbol 1 owns [1, 2): high = 131072/3 − 1 = 43689, low = 65536/3 = 21845.
    // q1 ≤ low and high < q3: pending = 1, low = 5461 → 10922, high = 27305 → 54611.
    // Flush: pending = 2, low < q1: emit 0 then 1 1. Stream: 011.
    assert_eq!(bits_of(&encode_uniform(3, &[1])), "011");
    // A one-symbol alphabet costs nothing; the flush alone is 01.
    assert_eq!(bits_of(&encode_uniform(1, &[0, 0, 0])), "01");
    // 22 times symbol 1 of n = 2: 22 zeros, the stuffed 1 (DECISIONS §9), then the flush 01.
    let w = encode_uniform(2, &[1; 22]);
    assert_eq!(bits_of(&w), format!("{}1{}", "0".repeat(22), "01"));
    // And the decoder drops the stuffed bit, then rewinds to just after the flush.
    let mut w = w;
    w.write_bits(0xFFFF, 16);
    let bytes = w.as_bytes().to_vec();
    let mut r = BitReader::new(&bytes);
    let mut d = ArithDecoder::start(&mut r).unwrap();
    for _ in 0..22 {
        assert_eq!(d.decode(&mut r, &UniformModel::new(2)), Ok(1));
    }
    assert_eq!(d.finish(&mut r).end_pos, 25);
}

/// Encodes `symbols` (each `(n, k)`) with adaptive models keyed by `n`, then `tail` marker bits,
/// decodes them back and checks the reader stands exactly at the marker after the rewind.
fn round_trip(symbols: &[(u32, usize)], adaptive: bool) -> Result<(), TestCaseError> {
    let mut models: std::collections::HashMap<u32, AdaptiveModel> = Default::default();
    let mut w = BitWriter::new();
    let mut counter = BitCounter::new();
    let mut e = ArithEncoder::new();
    let mut ec = ArithEncoder::new();
    for &(n, k) in symbols {
        if adaptive {
            let m = models.entry(n).or_insert_with(|| AdaptiveModel::new(n));
            e.encode(&mut w, m, k);
            ec.encode(&mut counter, m, k);
            m.update(k);
        } else {
            e.encode(&mut w, &UniformModel::new(n), k);
            ec.encode(&mut counter, &UniformModel::new(n), k);
        }
    }
    e.flush(&mut w);
    ec.flush(&mut counter);
    prop_assert_eq!(
        counter.bit_len(),
        w.bit_pos(),
        "the counter prices exactly what the writer writes"
    );
    let end = w.bit_pos();
    // A following fixed-length field, then enough bits for the look-ahead.
    w.write_bits(0b1011_0011, 8);
    w.write_bits(0xFFFF, 16);
    let bytes = w.into_bytes();
    let mut r = BitReader::new(&bytes);
    let mut d = ArithDecoder::start(&mut r).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let mut models: std::collections::HashMap<u32, AdaptiveModel> = Default::default();
    for &(n, k) in symbols {
        let got = if adaptive {
            let m = models.entry(n).or_insert_with(|| AdaptiveModel::new(n));
            let got = d
                .decode(&mut r, m)
                .map_err(|e| TestCaseError::fail(format!("{e:?}")))?;
            m.update(got);
            got
        } else {
            d.decode(&mut r, &UniformModel::new(n))
                .map_err(|e| TestCaseError::fail(format!("{e:?}")))?
        };
        prop_assert_eq!(got, k);
    }
    let seg = d.finish(&mut r);
    prop_assert_eq!(seg.stuffing_violation_at, None);
    prop_assert_eq!(seg.end_pos, end, "rewind lands on the segment's true end");
    prop_assert_eq!(r.read_bits_leq32(8).unwrap(), 0b1011_0011);
    Ok(())
}

#[test]
fn long_zero_runs_and_rescales() {
    // The last symbol sits at the bottom of the interval: repeating it under an adaptive model
    // gives ever longer runs of zeros (stuffing every 22) and pushes the total past 16383
    // (rescales).
    for n in [2u32, 3, 5, 61, 3721] {
        let syms: Vec<(u32, usize)> = (0..40_000)
            .map(|i| (n, if i % 997 == 0 { 0 } else { n as usize - 1 }))
            .collect();
        round_trip(&syms, true).unwrap();
    }
    // Many symbols in a uniform two-symbol model: a long literal run of zeros.
    round_trip(&vec![(2, 1); 500], false).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn random_alphabets_and_sequences(
        seq in proptest::collection::vec((1u32..3722, any::<u32>()), 0..400),
        adaptive in any::<bool>(),
        skew in 0u32..4,
    ) {
        // Skewed draws make some models sharply peaked (long runs, rescales when repeated).
        let symbols: Vec<(u32, usize)> = seq
            .into_iter()
            .map(|(n, r)| {
                let n = if skew == 0 { n } else { 1 + n % (1 << (2 * skew)) };
                let k = if r % 5 == 0 { r % n } else { (n - 1).min(r % 3) };
                (n, k as usize)
            })
            .collect();
        round_trip(&symbols, adaptive)?;
    }

    #[test]
    fn one_model_many_symbols(n in 1u32..200, picks in proptest::collection::vec(any::<u16>(), 1..3000)) {
        let symbols: Vec<(u32, usize)> = picks.into_iter().map(|p| (n, p as usize % n as usize)).collect();
        round_trip(&symbols, true)?;
    }
}

#[test]
fn uniform_model_is_the_initial_adaptive_model() {
    for n in [1u32, 2, 7, 3721] {
        let u = UniformModel::new(n);
        let a = AdaptiveModel::new(n);
        assert_eq!(u.total(), a.total());
        for k in (0..n as usize).step_by(1 + n as usize / 50) {
            assert_eq!(u.bounds(k), a.bounds(k));
        }
    }
}
