//! Frequency models: descending cumulative tables (MPEG4_BODY §3.4).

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
}

/// An adaptive model: starts uniform, `freq[k] += 1` after each symbol, halved
/// (`freq = (freq + 1) div 2`) when the total is 16383 before an update (DECISIONS §9
/// *Adaptation*). Stores only the cumulative table (`n + 1` entries).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdaptiveModel {
    cumul: Vec<u16>,
}

impl AdaptiveModel {
    /// A uniform model over `n` symbols, 1 ≤ n ≤ 16383.
    pub fn new(n: u32) -> AdaptiveModel {
        debug_assert!((1..=MAX_CUMUL).contains(&n));
        AdaptiveModel {
            cumul: (0..=n).rev().map(|c| c as u16).collect(),
        }
    }

    /// Bytes of state this model holds.
    pub fn heap_bytes(&self) -> usize {
        self.cumul.capacity() * std::mem::size_of::<u16>()
    }

    /// The frequency of symbol `k`.
    pub fn freq(&self, k: usize) -> u32 {
        (self.cumul[k] - self.cumul[k + 1]) as u32
    }

    /// Counts one occurrence of symbol `k`.
    #[inline]
    pub fn update(&mut self, k: usize) {
        if self.cumul[0] as u32 == MAX_CUMUL {
            self.halve();
        }
        for c in &mut self.cumul[..=k] {
            *c += 1;
        }
    }

    fn halve(&mut self) {
        let n = self.cumul.len() - 1;
        let mut acc = 0u16;
        for j in (0..n).rev() {
            let f = self.cumul[j] - self.cumul[j + 1];
            self.cumul[j + 1] = acc;
            acc += f.div_ceil(2);
            // cumul[j] is rewritten on the next step (or below for j = 0).
            if j == 0 {
                self.cumul[0] = acc;
            }
        }
        if n == 0 {
            self.cumul[0] = 0;
        }
    }
}

impl Model for AdaptiveModel {
    fn len(&self) -> usize {
        self.cumul.len() - 1
    }
    #[inline]
    fn total(&self) -> u32 {
        self.cumul[0] as u32
    }
    #[inline]
    fn bounds(&self, k: usize) -> (u32, u32) {
        (self.cumul[k + 1] as u32, self.cumul[k] as u32)
    }
    #[inline]
    fn find(&self, cum: u32) -> usize {
        // First index whose cumul is ≤ cum, minus one (the table is descending).
        let cum = cum as u16;
        self.cumul.partition_point(|&c| c > cum) - 1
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
