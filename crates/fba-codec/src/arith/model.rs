//! Frequency models: descending cumulative tables (MPEG4_BODY §3.4).
//!
//! Besides the table, the coder needs `len·cumul[j] div total` (the new interval) and, to
//! decode, the symbol whose interval holds the code. The spec computes
//! `cum = ((code − low + 1)·total − 1) div len`, searches `cum` in the table, and divides twice
//! by `total`: three divisions per symbol, one after the other. [`Model::locate`] and
//! [`Model::scale`] let a model do that its own way, with the same results:
//!
//! * `cum ≥ c` ⇔ `code − low ≥ len·c div total` for every integer `c` (so the symbol is the one
//!   whose scaled interval holds `code − low`, and no `cum` is needed), and
//! * [`AdaptiveModel`] keeps a reciprocal of its total, so that `div total` is a multiplication
//!   ([`Reciprocal`]), and searches outward from the symbol it coded last instead of bisecting
//!   the whole table (BENCHMARKS.md *Codec speed and state*). Each P-plane symbol is the
//!   quantised change of one BAP since the previous plane, and motion is smooth: on the demo
//!   motion and the shared `.bap` samples the next symbol is on average 0.4 to 6 table entries
//!   from the last one, while the tables have 30 to 3721 entries; the most frequent symbol is a
//!   worse guess on smooth motion and no better on the samples.
//! * [`AdaptiveModel`] also stores its table split at the middle symbol, so that counting a
//!   symbol changes the entries between it and the middle instead of all those before it (see
//!   the type).

use super::MAX_CUMUL;

/// A model over symbols `0..len()`: symbol `k` owns `[cumul(k+1), cumul(k))` of `[0, total)`.
pub trait Model {
    /// Number of symbols.
    fn len(&self) -> usize;
    /// `cumul[0]`, the total frequency. Always ≥ 1 and ≤ 16383.
    fn total(&self) -> u32;
    /// `(cumul[k+1], cumul[k])`, the interval of symbol `k < len()`.
    fn bounds(&self, k: usize) -> (u32, u32);
    /// The symbol `k` with `cumul[k+1] ≤ cum < cumul[k]`; `cum < total()`.
    fn find(&self, cum: u32) -> usize;
    /// True for a one-symbol model, which costs no bits.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The decoder's step: for `x = code − low < len`, where `len = high − low + 1` is the
    /// length of the coder's interval, the symbol `k` with `cumul[k+1] ≤ cum < cumul[k]`
    /// (`cum = ((x + 1)·total − 1) div len`) and its scaled interval
    /// `(len·cumul[k+1] div total, len·cumul[k] div total)`, which holds `x`.
    ///
    /// The default computes exactly that; an implementation may find `k` another way but must
    /// return the same.
    #[inline]
    fn locate(&self, x: u32, len: u32) -> (usize, u32, u32) {
        let total = self.total();
        let cum = ((x + 1) * total - 1) / len;
        let k = self.find(cum);
        let (lo, hi) = self.bounds(k);
        (k, len * lo / total, len * hi / total)
    }

    /// The encoder's step: `(len·cumul[k+1] div total, len·cumul[k] div total)` for symbol `k`
    /// and an interval of length `len` ≤ 65536.
    #[inline]
    fn scale(&self, k: usize, len: u32) -> (u32, u32) {
        let total = self.total();
        let (lo, hi) = self.bounds(k);
        (len * lo / total, len * hi / total)
    }
}

/// Exact division by a model total as a multiplication and a shift.
///
/// Lemire, Kaser and Kurz, *Faster remainder by direct computation* (2019), Theorem 1: if
/// `2^F ≤ c·d ≤ 2^F + 2^(F−N)` then `n div d = (c·n) >> F` for every `n < 2^N`. Here the
/// dividends are `len·cumul[j]` < 2^16 · 2^14 = 2^30 (N = 30) and F = 46, so `c = ⌈2^46 / d⌉`,
/// with `c·d` in `[2^46, 2^46 + d)`, is exact for every total `d` ≤ 16383 < 2^16 (a test checks
/// the condition for all of them). The division that computes `c` happens once per model update,
/// off the decoder's chain of dependent steps; the two per symbol become multiplications.
///
/// Products stay below 2^64 when `n div d` ≤ 2^16 (`cumul[j] ≤ total`): `c·n` <
/// `2^46·(n/d) + n` ≤ 2^62 + 2^30.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reciprocal(u64);

impl Reciprocal {
    const SHIFT: u32 = 46;

    /// The reciprocal of `d`, 1 ≤ d ≤ 16383.
    #[inline]
    pub fn new(d: u32) -> Reciprocal {
        debug_assert!((1..=MAX_CUMUL).contains(&d));
        Reciprocal((1u64 << Self::SHIFT).div_ceil(d as u64))
    }

    /// `n div d`, for `n` < 2^30 with `n div d` ≤ 65536.
    #[inline]
    pub fn quotient(self, n: u32) -> u32 {
        ((n as u64 * self.0) >> Self::SHIFT) as u32
    }
}

/// The initial model: every frequency 1, so `cumul[j] = n − j`. Intra symbols use it as it is
/// (DECISIONS §9 *Models*), so it needs no table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UniformModel {
    n: u32,
}

impl UniformModel {
    /// A model over `n` symbols, 1 ≤ n ≤ 16383.
    pub fn new(n: u32) -> UniformModel {
        debug_assert!((1..=MAX_CUMUL).contains(&n));
        UniformModel { n }
    }
}

impl Model for UniformModel {
    fn len(&self) -> usize {
        self.n as usize
    }
    #[inline]
    fn total(&self) -> u32 {
        self.n
    }
    #[inline]
    fn bounds(&self, k: usize) -> (u32, u32) {
        let k = k as u32;
        (self.n - k - 1, self.n - k)
    }
    #[inline]
    fn find(&self, cum: u32) -> usize {
        (self.n - 1 - cum) as usize
    }

    /// The spec's computation, with the two divisions by `n` done as multiplications by its
    /// [`Reciprocal`], whose one division depends on `n` alone: it need not wait for the
    /// decoder's state.
    #[inline]
    fn locate(&self, x: u32, len: u32) -> (usize, u32, u32) {
        let cum = ((x + 1) * self.n - 1) / len;
        let r = Reciprocal::new(self.n);
        let k = (self.n - 1 - cum) as usize;
        (k, r.quotient(len * cum), r.quotient(len * (cum + 1)))
    }

    #[inline]
    fn scale(&self, k: usize, len: u32) -> (u32, u32) {
        let r = Reciprocal::new(self.n);
        let (lo, hi) = self.bounds(k);
        (r.quotient(len * lo), r.quotient(len * hi))
    }
}

/// An adaptive model: starts uniform, `freq[k] += 1` after each symbol, halved
/// (`freq = (freq + 1) div 2`) when the total is 16383 before an update (DECISIONS §9
/// *Adaptation*), plus, for speed, the reciprocal of the total and the last symbol counted
/// (where the decoder's search starts).
///
/// The cumulative table `cumul[0..=n]` (descending, `cumul[0]` the total) is stored split at a
/// pivot `m`, the middle symbol, which is level 0 of a symmetric range: at and after the pivot
/// as it is, `cumul[j]`; before it as `total − cumul[j]`, the count of the symbols before `j`.
/// Counting symbol `k` then changes only the entries between `k` and the pivot (`cumul[j] += 1`
/// for `j ≤ k` leaves `total − cumul[j]` alone below `k`), and the symbols of smooth motion, small
/// changes, lie near the pivot. On the demo motion at `bap_quant` 2 the symbol is within 16 of
/// the pivot in 88 % of the updates, which then write one masked block of 16 entries, where the
/// plain table's `cumul[0..=k] += 1` took 2.5 blocks on average (and a loop of varying length).
/// A lookup costs a comparison and a subtraction more.
#[derive(Clone, Debug)]
pub struct AdaptiveModel {
    /// `total − cumul[j]` for `j < pivot`, `cumul[j]` for `pivot ≤ j ≤ n`, then zeros: room for
    /// a whole block from any entry.
    table: Vec<u16>,
    /// Symbols.
    n: u32,
    /// `n div 2`.
    pivot: u32,
    /// `cumul[0]`.
    total: u32,
    /// Of `total`.
    recip: Reciprocal,
    /// The symbol of the latest update (the middle one before any).
    last: u32,
}

/// Models are equal when their tables are: the reciprocal follows from the table, and the last
/// symbol only steers the search.
impl PartialEq for AdaptiveModel {
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n && self.total == other.total && self.table == other.table
    }
}

impl Eq for AdaptiveModel {}

impl AdaptiveModel {
    /// A uniform model over `n` symbols, 1 ≤ n ≤ 16383.
    pub fn new(n: u32) -> AdaptiveModel {
        let mut m = AdaptiveModel {
            table: Vec::new(),
            n: 0,
            pivot: 0,
            total: 0,
            recip: Reciprocal::new(1),
            last: 0,
        };
        m.reset(n);
        m
    }

    /// Makes this the uniform model over `n` symbols, 1 ≤ n ≤ 16383, reusing the table's memory.
    pub fn reset(&mut self, n: u32) {
        debug_assert!((1..=MAX_CUMUL).contains(&n));
        self.n = n;
        self.pivot = n / 2;
        self.total = n;
        self.table.clear();
        // Exactly: a table reused at every intra plane should not grow by doubling.
        let len = n as usize + 1 + BLOCK;
        self.table.reserve_exact(len);
        // cumul[j] = n − j: stored as j before the pivot, n − j from it on, then zeros.
        let (n16, pivot) = (n as u16, self.pivot as u16);
        self.table.extend(0..pivot);
        self.table
            .extend((pivot..len as u16).map(|j| n16.saturating_sub(j)));
        self.recip = Reciprocal::new(n);
        // The pivot: no change.
        self.last = self.pivot;
    }

    /// Bytes of state this model holds.
    pub fn heap_bytes(&self) -> usize {
        self.table.capacity() * std::mem::size_of::<u16>()
    }

    /// `cumul[j]`, `j ≤ n`.
    #[inline]
    fn cumul(&self, j: usize) -> u32 {
        let t = self.table[j] as u32;
        if j < self.pivot as usize {
            self.total - t
        } else {
            t
        }
    }

    /// The frequency of symbol `k`.
    pub fn freq(&self, k: usize) -> u32 {
        self.cumul(k) - self.cumul(k + 1)
    }

    /// Counts one occurrence of symbol `k`: `cumul[0..=k] += 1`, which in the split table is
    /// `+1` on the entries from the pivot to `k` (`k ≥ pivot`) or from `k + 1` to the pivot
    /// (`k < pivot`), a masked block of 16 entries at a time.
    #[inline]
    pub fn update(&mut self, k: usize) {
        assert!(k < self.n as usize);
        if self.total == MAX_CUMUL {
            self.halve();
        }
        self.total += 1;
        let pivot = self.pivot as usize;
        let (from, to) = if k >= pivot {
            (pivot, k + 1)
        } else {
            (k + 1, pivot)
        };
        // Entries left to count; below 16384, so an i16 (SSE2 compares i16 lanes).
        let mut left = (to - from) as i16;
        // Whole blocks: the table has BLOCK entries of room after entry n. One block always (the
        // common case, without a branch on the length), more if needed.
        for block in self.table[from..].chunks_exact_mut(BLOCK) {
            for (j, c) in (0i16..).zip(block) {
                *c += u16::from(j < left);
            }
            left -= BLOCK as i16;
            if left <= 0 {
                break;
            }
        }
        self.recip = Reciprocal::new(self.total);
        self.last = k as u32;
    }

    fn halve(&mut self) {
        let n = self.n as usize;
        let freqs: Vec<u32> = (0..n).map(|k| self.freq(k)).collect();
        let mut acc = 0;
        let mut cumul = vec![0u32; n + 1];
        for j in (0..n).rev() {
            acc += freqs[j].div_ceil(2);
            cumul[j] = acc;
        }
        self.total = acc;
        let pivot = self.pivot as usize;
        for (j, &c) in cumul.iter().enumerate() {
            self.table[j] = if j < pivot { acc - c } else { c } as u16;
        }
    }

    /// `len·cumul[j] div total`.
    #[inline]
    fn scaled(&self, len: u32, j: usize) -> u32 {
        self.recip.quotient(len * self.cumul(j))
    }

    /// The `(k, f(k + 1), f(k))` of [`Model::locate`] given `f(a) > x ≥ f(b)`, `a < b`.
    #[inline]
    fn bisect(&self, x: u32, len: u32, a: (usize, u32), b: (usize, u32)) -> (usize, u32, u32) {
        let ((mut a, mut fa), (mut b, mut fb)) = (a, b);
        while b - a > 1 {
            let m = (a + b) / 2;
            let fm = self.scaled(len, m);
            if fm > x {
                (a, fa) = (m, fm);
            } else {
                (b, fb) = (m, fm);
            }
        }
        (a, fb, fa)
    }
}

/// Entries of an [`AdaptiveModel`] table that an update handles at once (two SSE2 registers).
const BLOCK: usize = 16;

impl Model for AdaptiveModel {
    fn len(&self) -> usize {
        self.n as usize
    }
    #[inline]
    fn total(&self) -> u32 {
        self.total
    }
    #[inline]
    fn bounds(&self, k: usize) -> (u32, u32) {
        (self.cumul(k + 1), self.cumul(k))
    }
    #[inline]
    fn find(&self, cum: u32) -> usize {
        // The last index whose cumul is > cum (the table is descending; cumul[0] > cum).
        let (mut a, mut b) = (0, self.n as usize);
        while b - a > 1 {
            let m = (a + b) / 2;
            if self.cumul(m) > cum {
                a = m;
            } else {
                b = m;
            }
        }
        a
    }

    /// Searches outward from the last symbol. With `f(j) = len·cumul[j] div total`, falling from
    /// `f(0) = len` to `f(n) = 0`, `k + 1` is the first `j` with `f(j) ≤ x` (module doc). Steps
    /// of 1, 2, 4, … from the start bracket it, then bisection finds it: as few probes as a
    /// linear scan for the usual near symbols, `2·log2(distance)` for far ones.
    #[inline]
    fn locate(&self, x: u32, len: u32) -> (usize, u32, u32) {
        let n = self.n as usize;
        let s = self.last as usize;
        let f_up = self.scaled(len, s + 1);
        if x < f_up {
            // k > s: gallop towards symbol n − 1 from a = s + 1 (f(a) > x); f(n) = 0 ≤ x.
            let (mut a, mut fa) = (s + 1, f_up);
            let mut step = 1;
            loop {
                let b = (a + step).min(n);
                let fb = self.scaled(len, b);
                if fb <= x {
                    return self.bisect(x, len, (a, fa), (b, fb));
                }
                (a, fa) = (b, fb);
                step *= 2;
            }
        }
        let f_s = self.scaled(len, s);
        if x < f_s {
            return (s, f_up, f_s);
        }
        // k < s: gallop towards symbol 0 from b = s (f(b) ≤ x); f(0) = len > x.
        let (mut b, mut fb) = (s, f_s);
        let mut step = 1;
        loop {
            let a = b.saturating_sub(step);
            let fa = self.scaled(len, a);
            if fa > x {
                return self.bisect(x, len, (a, fa), (b, fb));
            }
            (b, fb) = (a, fa);
            step *= 2;
        }
    }

    #[inline]
    fn scale(&self, k: usize, len: u32) -> (u32, u32) {
        (self.scaled(len, k + 1), self.scaled(len, k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_matches_adaptive_start() {
        let u = UniformModel::new(7);
        let a = AdaptiveModel::new(7);
        for k in 0..7 {
            assert_eq!(u.bounds(k), a.bounds(k));
        }
        for c in 0..7 {
            assert_eq!(u.find(c), a.find(c));
        }
    }

    #[test]
    fn update_and_halve() {
        let mut m = AdaptiveModel::new(3);
        m.update(1);
        assert_eq!((m.freq(0), m.freq(1), m.freq(2)), (1, 2, 1));
        assert_eq!(m.total(), 4);
        // Push the total to the limit, then one more update halves first.
        while m.total() < MAX_CUMUL {
            m.update(2);
        }
        let before: Vec<u32> = (0..3).map(|k| m.freq(k)).collect();
        m.update(0);
        let after: Vec<u32> = (0..3).map(|k| m.freq(k)).collect();
        assert_eq!(after[0], before[0].div_ceil(2) + 1);
        assert_eq!(after[1], before[1].div_ceil(2));
        assert_eq!(after[2], before[2].div_ceil(2));
        assert_eq!(m.total(), after.iter().sum::<u32>());
    }

    #[test]
    fn reciprocal_is_exact_for_every_total() {
        // The condition of the theorem, for every possible total: 2^46 ≤ c·d ≤ 2^46 + 2^16.
        for d in 1..=MAX_CUMUL {
            let c = Reciprocal::new(d).0 as u128;
            let p = c * d as u128;
            assert!(((1 << 46)..=(1 << 46) + (1 << 16)).contains(&p), "d = {d}");
        }
        // And the divisions themselves at the edges, for a spread of totals.
        for d in (1..=MAX_CUMUL)
            .step_by(7)
            .chain([2, 3, 4096, 8191, 16382, 16383])
        {
            let r = Reciprocal::new(d);
            for len in [1u32, 16385, 32768, 49151, 65535, 65536] {
                for c in [0, 1, d / 3, d / 2, d - 1, d] {
                    let n = len * c;
                    assert_eq!(r.quotient(n), n / d, "{len}·{c} / {d}");
                    if n > 0 {
                        assert_eq!(r.quotient(n - 1), (n - 1) / d);
                    }
                }
            }
        }
    }

    /// The spec's decoder step, for comparison with [`Model::locate`].
    fn spec_locate(m: &AdaptiveModel, x: u32, len: u32) -> (usize, u32, u32) {
        let total = m.total();
        let cum = ((x + 1) * total - 1) / len;
        let k = m.find(cum);
        let (lo, hi) = m.bounds(k);
        (k, len * lo / total, len * hi / total)
    }

    proptest::proptest! {
        #[test]
        fn locate_and_scale_match_the_spec(
            n in 1u32..200,
            updates in proptest::collection::vec(proptest::prelude::any::<u16>(), 0..400),
            skew in 0u32..3,
            probes in proptest::collection::vec((16385u32..=65536, proptest::prelude::any::<u32>()), 1..50),
        ) {
            let mut m = AdaptiveModel::new(n);
            for (i, u) in updates.iter().enumerate() {
                // Skewed models peak somewhere, and are searched far from their last symbol.
                let k = if skew > 0 && i % 4 != 0 { (n - 1) / (skew + 1) } else { *u as u32 % n };
                m.update(k as usize);
                for &(len, x) in &probes {
                    let x = x % len;
                    proptest::prop_assert_eq!(m.locate(x, len), spec_locate(&m, x, len));
                }
            }
            for &(len, _) in &probes {
                for k in 0..n as usize {
                    let (lo, hi) = m.bounds(k);
                    let t = m.total();
                    proptest::prop_assert_eq!(m.scale(k, len), (len * lo / t, len * hi / t));
                }
            }
        }
    }

    /// The plain model of the spec: a descending cumulative table, updated entry by entry.
    struct Plain {
        cumul: Vec<u32>,
    }

    impl Plain {
        fn new(n: u32) -> Plain {
            Plain {
                cumul: (0..=n).rev().collect(),
            }
        }

        fn update(&mut self, k: usize) {
            if self.cumul[0] == MAX_CUMUL {
                let n = self.cumul.len() - 1;
                let freqs: Vec<u32> = (0..n).map(|j| self.cumul[j] - self.cumul[j + 1]).collect();
                let mut acc = 0;
                for j in (0..n).rev() {
                    acc += freqs[j].div_ceil(2);
                    self.cumul[j] = acc;
                }
            }
            for c in &mut self.cumul[..=k] {
                *c += 1;
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn split_table_is_the_plain_table(
            n in 1u32..300,
            updates in proptest::collection::vec((proptest::prelude::any::<u16>(), 1usize..40), 0..60),
        ) {
            // Runs of one symbol, far from the pivot too, some long enough to halve the table.
            let (mut m, mut p) = (AdaptiveModel::new(n), Plain::new(n));
            for &(k, times) in &updates {
                let k = k as usize % n as usize;
                for _ in 0..times * if k % 7 == 0 { 400 } else { 1 } {
                    m.update(k);
                    p.update(k);
                }
                proptest::prop_assert_eq!(m.total(), p.cumul[0]);
                for j in 0..n as usize {
                    proptest::prop_assert_eq!(m.bounds(j), (p.cumul[j + 1], p.cumul[j]));
                }
                for cum in (0..m.total()).step_by(1 + m.total() as usize / 64) {
                    let want = p.cumul.iter().position(|&c| c <= cum).unwrap() - 1;
                    proptest::prop_assert_eq!(m.find(cum), want);
                }
            }
        }

        #[test]
        fn uniform_locate_and_scale_match_the_spec(
            n in 1u32..=MAX_CUMUL,
            len in 16385u32..=65536,
            x in proptest::prelude::any::<u32>(),
        ) {
            let u = UniformModel::new(n);
            let x = x % len;
            let cum = ((x + 1) * n - 1) / len;
            let k = (n - 1 - cum) as usize;
            proptest::prop_assert_eq!(u.locate(x, len), (k, len * cum / n, len * (cum + 1) / n));
            proptest::prop_assert_eq!(u.scale(k, len), (len * cum / n, len * (cum + 1) / n));
        }
    }

    #[test]
    fn locate_at_the_table_ends_and_after_halving() {
        let mut m = AdaptiveModel::new(5);
        for _ in 0..40_000 {
            m.update(2);
        }
        m.update(0);
        m.update(4);
        for len in [16385, 40000, 65536] {
            for x in (0..len).step_by(97).chain([0, len - 1]) {
                assert_eq!(m.locate(x, len), spec_locate(&m, x, len));
            }
        }
    }

    #[test]
    fn one_symbol_model() {
        let mut m = AdaptiveModel::new(1);
        assert_eq!(m.bounds(0), (0, 1));
        for _ in 0..20_000 {
            m.update(0);
        }
        assert!(m.total() <= MAX_CUMUL);
        assert_eq!(m.find(0), 0);
    }
}
