//! The analytic two-bone limb solver and the rotation decompositions the skills share.
//!
//! Legs and arms have the same structure in the BAP table: a root joint turned by flexion
//! (about X), abduction (about Z) and twisting (about Y), composed in that order (ascending BAP
//! index, `fba_body::pose`), and a hinge (knee, elbow) flexing about X. [`solve_two_bone`] puts
//! the end of such a limb (ankle, palm) on a target exactly when it is in reach — the hinge from
//! the law of cosines in the hinge's own plane, then the root from two angle equations — and
//! stretches toward it otherwise. Written for the skills; `direct/` has its own full-body IK.

use glam::{DMat3, DVec3};

/// A two-bone solution: angles in radians about the joints' positive axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBone {
    /// Root flexion, about X.
    pub flexion: f64,
    /// Root abduction, about Z.
    pub abduct: f64,
    /// Root twist, about Y (as given).
    pub twist: f64,
    /// Hinge flexion, about X.
    pub hinge: f64,
    /// Whether the target was within reach (else the limb points at it, stretched).
    pub reached: bool,
}

impl TwoBone {
    /// The root's local rotation `Rx·Rz·Ry`.
    pub fn root_rotation(&self) -> DMat3 {
        DMat3::from_rotation_x(self.flexion)
            * DMat3::from_rotation_z(self.abduct)
            * DMat3::from_rotation_y(self.twist)
    }

    /// Where the end lands, in the root's parent frame, relative to the root joint.
    pub fn end(&self, upper: DVec3, lower: DVec3) -> DVec3 {
        self.root_rotation() * (upper + DMat3::from_rotation_x(self.hinge) * lower)
    }
}

/// Wraps an angle into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - (a / t).round() * t;
    if w <= -std::f64::consts::PI { w + t } else { w }
}

/// Solves a two-bone limb: `upper` is the bone from the root joint to the hinge, `lower` from the
/// hinge to the end, both in the default posture (joint frames parallel to the parent's);
/// `target` is the end's goal in the root's parent frame relative to the root joint; `twist` is
/// the root twist to use (it picks the plane the hinge bends in); `hinge_positive` says which
/// way the hinge bends (true for the knee: the ankle goes back; false for the elbow).
/// `min_stretch` keeps the hinge at least this far (radians) from fully straight.
pub fn solve_two_bone(
    upper: DVec3,
    lower: DVec3,
    target: DVec3,
    twist: f64,
    hinge_positive: bool,
    min_stretch: f64,
) -> TwoBone {
    let d2 = target.length_squared();
    // |u + Rx(θ)·l|² = |u|² + |l|² + 2(ux·lx + A·cosθ + B·sinθ)
    let a = upper.y * lower.y + upper.z * lower.z;
    let b = upper.z * lower.y - upper.y * lower.z;
    let k = (d2 - upper.length_squared() - lower.length_squared()) / 2.0 - upper.x * lower.x;
    let r = (a * a + b * b).sqrt();
    let phi = b.atan2(a); // the straight hinge: the largest reach
    let mut reached = true;
    let mut alpha = if r > 0.0 {
        let c = k / r;
        if !(-1.0..=1.0).contains(&c) {
            reached = false;
        }
        c.clamp(-1.0, 1.0).acos()
    } else {
        0.0
    };
    if alpha < min_stretch {
        alpha = min_stretch;
        reached = reached && min_stretch == 0.0;
    }
    let hinge = wrap(if hinge_positive {
        phi + alpha
    } else {
        phi - alpha
    });
    let u = DMat3::from_rotation_y(twist) * (upper + DMat3::from_rotation_x(hinge) * lower);
    let dir = if d2 > 0.0 {
        target / d2.sqrt()
    } else {
        DVec3::NEG_Y
    };
    let d = dir * u.length();
    // Rz(β): x' = ux·cosβ − uy·sinβ must equal d.x.
    let rr = (u.x * u.x + u.y * u.y).sqrt();
    let ph = u.y.atan2(u.x);
    let abduct = if rr > 1e-12 {
        let c = (d.x / rr).clamp(-1.0, 1.0).acos();
        let (b1, b2) = (wrap(c - ph), wrap(-c - ph));
        if b1.abs() <= b2.abs() { b1 } else { b2 }
    } else {
        0.0
    };
    let q = DMat3::from_rotation_z(abduct) * u;
    let flexion = wrap(d.z.atan2(d.y) - q.z.atan2(q.y));
    TwoBone {
        flexion,
        abduct,
        twist,
        hinge,
        reached,
    }
}

/// Decomposes `m = Rx(a)·Ry(b)·Rz(c)` into `(a, b, c)`.
pub fn euler_xyz(m: &DMat3) -> (f64, f64, f64) {
    let e = |row: usize, col: usize| m.col(col)[row];
    let b = e(0, 2).clamp(-1.0, 1.0).asin();
    let c = (-e(0, 1)).atan2(e(0, 0));
    let a = (-e(1, 2)).atan2(e(2, 2));
    (a, b, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip() {
        for (a, b, c) in [(0.3, -0.2, 0.1), (-1.0, 0.5, 2.0), (0.0, 0.0, 0.0)] {
            let m =
                DMat3::from_rotation_x(a) * DMat3::from_rotation_y(b) * DMat3::from_rotation_z(c);
            let (x, y, z) = euler_xyz(&m);
            assert!((x - a).abs() < 1e-9 && (y - b).abs() < 1e-9 && (z - c).abs() < 1e-9);
        }
    }

    #[test]
    fn reaches_reachable_targets() {
        let upper = DVec3::new(0.008, -0.426, 0.031);
        let lower = DVec3::new(0.006, -0.421, -0.104);
        for t in [
            DVec3::new(0.0, -0.8, 0.1),
            DVec3::new(0.1, -0.6, 0.3),
            DVec3::new(-0.05, -0.7, -0.2),
        ] {
            let s = solve_two_bone(upper, lower, t, 0.2, true, 0.0);
            assert!(s.reached);
            assert!((s.end(upper, lower) - t).length() < 1e-9, "{t}");
        }
        let far = solve_two_bone(upper, lower, DVec3::new(0.0, -2.0, 0.0), 0.0, true, 0.0);
        assert!(!far.reached);
    }
}
