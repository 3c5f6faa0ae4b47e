//! [`BapFrame`]: one posture of the body, and [`BapMask`]: a set of BAPs.
//!
//! A frame holds a value for every BAP that is *set* in it. A BAP that is not set keeps its last
//! value, and before its first value it is 0, the default posture (DECISIONS §4); see
//! [`BapFrame::hold_from`].

use crate::bap::{BapId, NUM_BAPS};
use crate::group::BapGroup;

const WORDS: usize = NUM_BAPS.div_ceil(64);

/// A set of BAPs (one bit per BAP, 296 bits).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BapMask([u64; WORDS]);

impl BapMask {
    /// The empty set.
    pub const fn empty() -> BapMask {
        BapMask([0; WORDS])
    }

    /// All 296 BAPs.
    pub fn all() -> BapMask {
        let mut m = BapMask::empty();
        for id in BapId::all() {
            m.insert(id);
        }
        m
    }

    /// Whether `id` is in the set.
    #[inline]
    pub fn contains(&self, id: BapId) -> bool {
        let s = id.slot();
        self.0[s / 64] & (1 << (s % 64)) != 0
    }

    /// Adds `id`.
    #[inline]
    pub fn insert(&mut self, id: BapId) {
        let s = id.slot();
        self.0[s / 64] |= 1 << (s % 64);
    }

    /// Removes `id`.
    #[inline]
    pub fn remove(&mut self, id: BapId) {
        let s = id.slot();
        self.0[s / 64] &= !(1 << (s % 64));
    }

    /// Sets membership of `id`.
    pub fn set(&mut self, id: BapId, on: bool) {
        if on { self.insert(id) } else { self.remove(id) }
    }

    /// Number of BAPs in the set.
    pub fn count(&self) -> usize {
        self.0.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// True when no BAP is in the set.
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(|&w| w == 0)
    }

    /// The union of both sets.
    pub fn union(&self, other: &BapMask) -> BapMask {
        let mut m = *self;
        for (a, b) in m.0.iter_mut().zip(other.0.iter()) {
            *a |= b;
        }
        m
    }

    /// True when every member of `self` is in `other`.
    pub fn is_subset(&self, other: &BapMask) -> bool {
        self.0.iter().zip(other.0.iter()).all(|(a, b)| a & !b == 0)
    }

    /// The members in index order.
    pub fn iter(&self) -> impl Iterator<Item = BapId> + '_ {
        BapId::all().filter(move |&id| self.contains(id))
    }

    /// The members of `group` in the set, in coding order.
    pub fn in_group<'a>(&'a self, group: &'static BapGroup) -> impl Iterator<Item = BapId> + 'a {
        group
            .members
            .iter()
            .copied()
            .filter(move |&id| self.contains(id))
    }

    /// True when the set holds an extension BAP (187..=296).
    pub fn has_extension(&self) -> bool {
        self.iter().any(|id| id.is_extension())
    }
}

/// One posture: a value for each BAP that is set, with its frame number.
///
/// Values are integers in the BAP's unit (1e-5 rad for angles, mm for root translations).
#[derive(Clone, PartialEq, Eq)]
pub struct BapFrame {
    /// Frame number, 0-based, at the stream's frame rate.
    pub number: u32,
    values: [i32; NUM_BAPS],
    mask: BapMask,
}

impl std::fmt::Debug for BapFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut m = f.debug_map();
        for id in self.mask.iter() {
            m.entry(&id.index(), &self.values[id.slot()]);
        }
        m.finish()?;
        write!(f, " @ frame {}", self.number)
    }
}

impl BapFrame {
    /// A frame with no BAP set.
    pub fn new(number: u32) -> BapFrame {
        BapFrame {
            number,
            values: [0; NUM_BAPS],
            mask: BapMask::empty(),
        }
    }

    /// The value of `id`, if set.
    #[inline]
    pub fn get(&self, id: BapId) -> Option<i32> {
        self.mask.contains(id).then(|| self.values[id.slot()])
    }

    /// The value of `id`, or 0 (the default posture) when it is not set.
    #[inline]
    pub fn value_or_default(&self, id: BapId) -> i32 {
        if self.mask.contains(id) {
            self.values[id.slot()]
        } else {
            0
        }
    }

    /// Sets `id` to `value`.
    #[inline]
    pub fn set(&mut self, id: BapId, value: i32) {
        self.values[id.slot()] = value;
        self.mask.insert(id);
    }

    /// Unsets `id`.
    pub fn clear(&mut self, id: BapId) {
        self.values[id.slot()] = 0;
        self.mask.remove(id);
    }

    /// The set BAPs.
    pub fn mask(&self) -> &BapMask {
        &self.mask
    }

    /// The set BAPs with their values, in index order.
    pub fn iter(&self) -> impl Iterator<Item = (BapId, i32)> + '_ {
        self.mask.iter().map(|id| (id, self.values[id.slot()]))
    }

    /// Fills every BAP that is set in `previous` but not in `self` with its value there
    /// (DECISIONS §4: an absent BAP keeps its last value). The result's mask is the union.
    pub fn hold_from(&mut self, previous: &BapFrame) {
        for id in previous.mask.iter() {
            if !self.mask.contains(id) {
                self.set(id, previous.values[id.slot()]);
            }
        }
    }
}

/// Turns a sequence of frames in which a BAP may be absent into postures: every frame carries
/// every BAP set so far, absent ones holding their last value (DECISIONS §4).
pub fn hold_absent(frames: &[BapFrame]) -> Vec<BapFrame> {
    let mut out: Vec<BapFrame> = Vec::with_capacity(frames.len());
    for f in frames {
        let mut f = f.clone();
        if let Some(prev) = out.last() {
            f.hold_from(prev);
        }
        out.push(f);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_ops() {
        let a = BapId::new(1).unwrap();
        let z = BapId::new(296).unwrap();
        let mut m = BapMask::empty();
        m.insert(a);
        m.insert(z);
        assert_eq!(m.count(), 2);
        assert!(m.has_extension());
        assert_eq!(m.iter().collect::<Vec<_>>(), [a, z]);
        m.remove(z);
        assert!(!m.has_extension());
        assert!(m.is_subset(&BapMask::all()));
        assert_eq!(BapMask::all().count(), 296);
    }

    #[test]
    fn hold_keeps_last_value() {
        let a = BapId::new(4).unwrap();
        let b = BapId::new(5).unwrap();
        let mut f0 = BapFrame::new(0);
        f0.set(a, 10);
        let mut f1 = BapFrame::new(1);
        f1.set(b, 20);
        let held = hold_absent(&[f0, f1]);
        assert_eq!(held[1].get(a), Some(10));
        assert_eq!(held[1].get(b), Some(20));
        assert_eq!(held[0].get(b), None);
    }
}
