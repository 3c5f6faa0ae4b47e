//! The 16-point DCT of segment mode: an orthonormal DCT-II for the encoder (in `f64`) and its
//! inverse, the DCT-III, in fixed point for the decoder, so that every decoder reconstructs
//! exactly the same values (the inter-segment DC prediction runs in levels, but the output frames
//! and the golden CRCs need a bit-exact inverse).
//!
//! `spec/MPEG4_BODY.md` §3.7 and DECISIONS §7 fix only "a 16-point DCT per BAP"; the scaling and
//! the fixed-point rule are fba's (`docs/COMPLIANCE.md` *Segment mode*):
//!
//! * forward: `C_k = c_k · Σ_n x_n · cos(π (2n + 1) k / 32)`, `c_0 = √(1/16)`, `c_k = √(2/16)`;
//! * inverse: `x_n = (Σ_k IDCT_TABLE[k][n] · Ĉ_k + 2^23) >> 24` (arithmetic shift, i.e. floor),
//!   where `IDCT_TABLE[k][n] = round(2^24 · c_k · cos(π (2n + 1) k / 32))`.
//!
//! Both are checked against the `rustdct` crate in the tests.

use std::sync::OnceLock;

/// Points of the transform: the segment length (`SEG_LENGTH`, MPEG4_BODY §3.7).
pub const N: usize = 16;

/// Fractional bits of [`IDCT_TABLE`].
pub const IDCT_SHIFT: u32 = 24;

/// `round(2^24 · c_k · cos(π (2n + 1) k / 32))`, row `k` (frequency), column `n` (frame).
/// Fixed in the source so that the decoder does not depend on the platform's `cos`; a test
/// re-derives every entry.
pub const IDCT_TABLE: [[i64; N]; N] = [
    [
        4194304, 4194304, 4194304, 4194304, 4194304, 4194304, 4194304, 4194304, 4194304, 4194304,
        4194304, 4194304, 4194304, 4194304, 4194304, 4194304,
    ],
    [
        5903079, 5676227, 5231241, 4585221, 3762994, 2796156, 1721865, 581403, -581403, -1721865,
        -2796156, -3762994, -4585221, -5231241, -5676227, -5903079,
    ],
    [
        5817667, 4931980, 3295444, 1157206, -1157206, -3295444, -4931980, -5817667, -5817667,
        -4931980, -3295444, -1157206, 1157206, 3295444, 4931980, 5817667,
    ],
    [
        5676227, 3762994, 581403, -2796156, -5231241, -5903079, -4585221, -1721865, 1721865,
        4585221, 5903079, 5231241, 2796156, -581403, -3762994, -5676227,
    ],
    [
        5480122, 2269941, -2269941, -5480122, -5480122, -2269941, 2269941, 5480122, 5480122,
        2269941, -2269941, -5480122, -5480122, -2269941, 2269941, 5480122,
    ],
    [
        5231241, 581403, -4585221, -5676227, -1721865, 3762994, 5903079, 2796156, -2796156,
        -5903079, -3762994, 1721865, 5676227, 4585221, -581403, -5231241,
    ],
    [
        4931980, -1157206, -5817667, -3295444, 3295444, 5817667, 1157206, -4931980, -4931980,
        1157206, 5817667, 3295444, -3295444, -5817667, -1157206, 4931980,
    ],
    [
        4585221, -2796156, -5676227, 581403, 5903079, 1721865, -5231241, -3762994, 3762994,
        5231241, -1721865, -5903079, -581403, 5676227, 2796156, -4585221,
    ],
    [
        4194304, -4194304, -4194304, 4194304, 4194304, -4194304, -4194304, 4194304, 4194304,
        -4194304, -4194304, 4194304, 4194304, -4194304, -4194304, 4194304,
    ],
    [
        3762994, -5231241, -1721865, 5903079, -581403, -5676227, 2796156, 4585221, -4585221,
        -2796156, 5676227, 581403, -5903079, 1721865, 5231241, -3762994,
    ],
    [
        3295444, -5817667, 1157206, 4931980, -4931980, -1157206, 5817667, -3295444, -3295444,
        5817667, -1157206, -4931980, 4931980, 1157206, -5817667, 3295444,
    ],
    [
        2796156, -5903079, 3762994, 1721865, -5676227, 4585221, 581403, -5231241, 5231241, -581403,
        -4585221, 5676227, -1721865, -3762994, 5903079, -2796156,
    ],
    [
        2269941, -5480122, 5480122, -2269941, -2269941, 5480122, -5480122, 2269941, 2269941,
        -5480122, 5480122, -2269941, -2269941, 5480122, -5480122, 2269941,
    ],
    [
        1721865, -4585221, 5903079, -5231241, 2796156, 581403, -3762994, 5676227, -5676227,
        3762994, -581403, -2796156, 5231241, -5903079, 4585221, -1721865,
    ],
    [
        1157206, -3295444, 4931980, -5817667, 5817667, -4931980, 3295444, -1157206, -1157206,
        3295444, -4931980, 5817667, -5817667, 4931980, -3295444, 1157206,
    ],
    [
        581403, -1721865, 2796156, -3762994, 4585221, -5231241, 5676227, -5903079, 5903079,
        -5676227, 5231241, -4585221, 3762994, -2796156, 1721865, -581403,
    ],
];

/// The basis in `f64`: `c_k · cos(π (2n + 1) k / 32)`, `[k][n]`.
fn basis() -> &'static [[f64; N]; N] {
    static BASIS: OnceLock<[[f64; N]; N]> = OnceLock::new();
    BASIS.get_or_init(|| {
        std::array::from_fn(|k| {
            let c = if k == 0 {
                (1.0 / N as f64).sqrt()
            } else {
                (2.0 / N as f64).sqrt()
            };
            std::array::from_fn(|n| {
                c * (std::f64::consts::PI * (2 * n + 1) as f64 * k as f64 / (2 * N) as f64).cos()
            })
        })
    })
}

/// Orthonormal DCT-II of one segment (encoder side).
pub fn forward(x: &[f64; N]) -> [f64; N] {
    let b = basis();
    std::array::from_fn(|k| b[k].iter().zip(x).map(|(c, v)| c * v).sum())
}

/// Orthonormal DCT-III in `f64` (the exact inverse of [`forward`]), for the encoder's estimates.
pub fn inverse_f64(c: &[f64; N]) -> [f64; N] {
    let b = basis();
    std::array::from_fn(|n| (0..N).map(|k| b[k][n] * c[k]).sum())
}

/// Largest coefficient magnitude the fixed-point inverse takes: with it the sum below stays
/// under 2^61 (`16 · 2^34 · 2^23`). A coefficient of i32 values is below 2^33 (`4 · 2^31`).
pub const MAX_COEF_ABS: i64 = 1 << 34;

/// The decoder's inverse: reconstructed coefficients (each |Ĉ_k| ≤ [`MAX_COEF_ABS`]) to values.
#[inline]
pub fn inverse(c: &[i64; N]) -> [i64; N] {
    debug_assert!(c.iter().all(|v| v.abs() <= MAX_COEF_ABS));
    let mut acc = [1i64 << (IDCT_SHIFT - 1); N];
    for (row, &ck) in IDCT_TABLE.iter().zip(c) {
        if ck == 0 {
            continue;
        }
        for (a, &t) in acc.iter_mut().zip(row) {
            *a += t * ck;
        }
    }
    acc.map(|a| a >> IDCT_SHIFT)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustdct::DctPlanner;

    #[test]
    fn table_is_the_rounded_basis() {
        let b = basis();
        for k in 0..N {
            for n in 0..N {
                let want = (b[k][n] * (1u64 << IDCT_SHIFT) as f64).round() as i64;
                assert_eq!(IDCT_TABLE[k][n], want, "entry [{k}][{n}]");
            }
        }
    }

    fn sample(seed: u64) -> [f64; N] {
        let mut s = seed | 1;
        std::array::from_fn(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 600_001) as f64 - 300_000.0
        })
    }

    #[test]
    fn forward_matches_rustdct() {
        let dct = DctPlanner::new().plan_dct2(N);
        for seed in 0..50 {
            let x = sample(seed);
            let mut buf = x.to_vec();
            dct.process_dct2(&mut buf);
            // rustdct: X_k = Σ x_n cos(π k (2n + 1) / 2N), unnormalised.
            let ours = forward(&x);
            for k in 0..N {
                let c = if k == 0 {
                    (1.0 / N as f64).sqrt()
                } else {
                    (2.0 / N as f64).sqrt()
                };
                assert!(
                    (ours[k] - c * buf[k]).abs() < 1e-6 * (1.0 + buf[k].abs()),
                    "k {k}"
                );
            }
        }
    }

    #[test]
    fn inverse_matches_rustdct() {
        let dct3 = DctPlanner::new().plan_dct3(N);
        for seed in 0..50 {
            let x = sample(seed);
            let c = forward(&x).map(|v| v.round() as i64);
            // rustdct DCT-III: x_n = X_0 / 2 + Σ_k≥1 X_k cos(π (2n + 1) k / 2N).
            let mut buf: Vec<f64> = (0..N)
                .map(|k| {
                    let ck = if k == 0 {
                        2.0 * (1.0 / N as f64).sqrt()
                    } else {
                        (2.0 / N as f64).sqrt()
                    };
                    ck * c[k] as f64
                })
                .collect();
            dct3.process_dct3(&mut buf);
            let ours = inverse(&c);
            let back = inverse_f64(&c.map(|v| v as f64));
            for n in 0..N {
                // Fixed point: within one unit of the exact inverse (table rounding is
                // Σ|Ĉ| · 2^-25 at most, under 0.2 units here, plus the rounding).
                assert!(
                    (ours[n] as f64 - buf[n]).abs() <= 1.0,
                    "n {n}: {} vs {}",
                    ours[n],
                    buf[n]
                );
                assert!((back[n] - buf[n]).abs() < 1e-6 * (1.0 + buf[n].abs()));
                // And the transform pair: within rounding of the coefficients of x.
                assert!((ours[n] as f64 - x[n]).abs() <= 4.0, "n {n}");
            }
        }
    }

    #[test]
    fn inverse_takes_the_extremes_without_overflow() {
        let c = [MAX_COEF_ABS; N];
        let _ = inverse(&c);
        let c = std::array::from_fn(|k| {
            if k % 2 == 0 {
                MAX_COEF_ABS
            } else {
                -MAX_COEF_ABS
            }
        });
        let _ = inverse(&c);
    }
}
