//! A built-in, project-made full-body motion for `fba demo`, examples and benchmarks.
//!
//! Each animated BAP follows a sum of two sinusoids (amplitude, frequency and phase derived
//! from its index by a fixed hash), so the motion is smooth, deterministic and licence-clean:
//! limbs, spine, head and fingers moving, and the root walking slowly forward.

use crate::bap::{BapId, NUM_STANDARD_BAPS, Unit};
use crate::frame::{BapFrame, BapMask};

/// Which BAPs the demo animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DemoBody {
    /// All 186 standard BAPs.
    Full,
    /// 66 BAPs: pelvis, legs, arms, five spine joints, the neck and head, and the root —
    /// roughly what a 22-joint motion-capture skeleton drives.
    Subset66,
}

/// The BAPs of the 66-BAP subset, by index.
pub const SUBSET_66: [u16; 66] = [
    1, 2, 3, // sacroiliac
    4, 5, 6, 7, 8, 9, // hips
    10, 11, 12, 13, // knees
    14, 15, 16, 17, // ankles
    22, 23, // metatarsals (toes)
    24, 25, 26, 27, // sternoclavicular
    32, 33, 34, 35, 36, 37, // shoulders
    38, 39, 40, 41, // elbows
    42, 43, 44, 45, 46, 47, // wrists
    48, 49, 50, // skullbase
    54, 55, 56, // vc2
    69, 70, 71, // vc7
    72, 73, 74, // vt1
    87, 88, 89, // vt6
    108, 109, 110, // vl1
    114, 115, 116, // vl3
    181, 182, 183, 184, 185, 186, // root
];

impl DemoBody {
    /// The animated BAPs.
    pub fn mask(self) -> BapMask {
        let mut m = BapMask::empty();
        match self {
            DemoBody::Full => (1..=NUM_STANDARD_BAPS as u16)
                .for_each(|i| m.insert(BapId::new(i).expect("standard BAP"))),
            DemoBody::Subset66 => SUBSET_66
                .iter()
                .for_each(|&i| m.insert(BapId::new(i).expect("listed BAP"))),
        }
        m
    }
}

fn hash(i: u16, salt: u32) -> f64 {
    let mut x = (i as u32).wrapping_mul(0x9E37_79B9) ^ salt.wrapping_mul(0x85EB_CA6B);
    x ^= x >> 15;
    x = x.wrapping_mul(0x2C1B_3C6D);
    x ^= x >> 12;
    (x & 0xFFFF) as f64 / 65535.0
}

/// `frames` frames of the demo motion at `fps`.
pub fn demo_motion(body: DemoBody, frames: u32, fps: f64) -> Vec<BapFrame> {
    let mask = body.mask();
    let ids: Vec<BapId> = mask.iter().collect();
    (0..frames)
        .map(|n| {
            let t = n as f64 / fps;
            let mut f = BapFrame::new(n);
            for &id in &ids {
                let i = id.index();
                let v = match (i, id.info().unit) {
                    // Root: walk forward at 0.4 m/s, sway sideways, bob up and down (mm).
                    (181, _) => 20.0 * (2.0 * std::f64::consts::PI * 1.6 * t).sin(),
                    (182, _) => 40.0 * (2.0 * std::f64::consts::PI * 0.8 * t).sin(),
                    (183, _) => 400.0 * t,
                    (_, Unit::Angle) => {
                        // Up to 0.6 rad at the big joints, less at fingers and spine.
                        let big = matches!(i, 4..=15 | 32..=39);
                        let amp = if big { 60_000.0 } else { 15_000.0 } * (0.4 + 0.6 * hash(i, 1));
                        let f1 = 0.3 + 0.9 * hash(i, 2);
                        let f2 = 1.1 + 1.5 * hash(i, 3);
                        let ph = std::f64::consts::TAU * hash(i, 4);
                        let w = 2.0 * std::f64::consts::PI;
                        amp * (w * f1 * t + ph).sin() + 0.25 * amp * (w * f2 * t + 2.0 * ph).sin()
                    }
                    _ => 0.0,
                };
                f.set(id, v.round() as i32);
            }
            f
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_is_smooth_and_complete() {
        let m = demo_motion(DemoBody::Full, 250, 25.0);
        assert_eq!(m.len(), 250);
        assert_eq!(m[0].mask().count(), 186);
        assert_eq!(DemoBody::Subset66.mask().count(), 66);
        for w in m.windows(2) {
            for (id, v) in w[1].iter() {
                let d = (v - w[0].get(id).unwrap()).abs();
                assert!(d < 20_000, "{id} jumps by {d}");
            }
        }
    }
}
