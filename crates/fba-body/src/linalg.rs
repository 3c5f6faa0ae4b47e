//! Small dense linear algebra shared by the solvers that fit joint angles (retargeting in
//! `fba-formats`, inverse kinematics in `fba-control`).

/// Solves `A x = b` for a small dense `n`×`n` system (`a` row-major) by Gaussian elimination
/// with partial pivoting. `None` when a pivot is (numerically) zero or not a number, or the
/// solution is not finite.
pub fn solve_dense(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    for c in 0..n {
        let p = (c..n).max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))?;
        let pivot = a[p * n + c].abs();
        if pivot.is_nan() || pivot <= 1e-300 {
            return None;
        }
        if p != c {
            for k in 0..n {
                a.swap(c * n + k, p * n + k);
            }
            b.swap(c, p);
        }
        for r in c + 1..n {
            let f = a[r * n + c] / a[c * n + c];
            if f != 0.0 {
                for k in c..n {
                    a[r * n + k] -= f * a[c * n + k];
                }
                b[r] -= f * b[c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| a[c * n + k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c * n + c];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::solve_dense;

    #[test]
    fn solves_a_system_that_needs_pivoting_and_refuses_a_singular_one() {
        // 0 on the first pivot: rows swap.
        let x = solve_dense(vec![0.0, 2.0, 3.0, 1.0], vec![4.0, 5.0], 2).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-12 && (x[1] - 2.0).abs() < 1e-12,
            "{x:?}"
        );
        assert!(solve_dense(vec![1.0, 2.0, 2.0, 4.0], vec![1.0, 2.0], 2).is_none());
        assert!(solve_dense(vec![f64::NAN, 0.0, 0.0, 1.0], vec![1.0, 1.0], 2).is_none());
    }
}
