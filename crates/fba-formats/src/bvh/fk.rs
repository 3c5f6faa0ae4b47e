//! Forward kinematics on a BVH file's own skeleton, in `f64` with a tiny 3×3 matrix type of its
//! own (no linear-algebra dependency).
//!
//! # Convention
//!
//! Column vectors; a joint's world transform is `world(parent) · T · R`, where
//!
//! * `T` translates by the joint's `OFFSET`, except that **position channels replace the
//!   offset**, component by component: a joint with `Xposition Yposition Zposition` sits at the
//!   channel values in its parent's frame, and a joint with only `Yposition` keeps the offset's
//!   x and z. This is what Python's `bvhio` does (its parser starts from the offset and
//!   overwrites the components that have channels), and what Blender's importer does for the
//!   root ([`PositionChannels::ReplaceOffset`], the default). For the usual files with position channels on the root only and a zero root
//!   offset, adding instead ([`PositionChannels::AddToOffset`]) gives the same result.
//! * `R` is the product of the joint's rotation channels in the order listed, as intrinsic
//!   rotations, angles in degrees: `CHANNELS 3 Zrotation Xrotation Yrotation` gives
//!   `R = Rz · Rx · Ry`. The elementary rotations are right-handed: `Rz(90°)` takes +X to +Y.
//!
//! An End Site sits at `world(joint) · OFFSET(end site)`.
//!
//! The Bandai Namco clips need the replacing rule: they carry position channels on every joint,
//! equal (to about 1e-5) to the joint's offset on all joints but the hips, whose channels hold
//! the pelvis height (about 86 cm) where the offset says 94 cm; adding would double every bone.

use super::{Bvh, Channel};

/// A 3×3 matrix, row-major: `m[row][column]`.
pub type Mat3 = [[f64; 3]; 3];

/// The identity matrix.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// `a · b`.
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    m
}

/// `m · v`.
pub fn mat_vec(m: &Mat3, v: &[f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// The right-handed rotation by `degrees` about axis `axis` (0 = X, 1 = Y, 2 = Z; anything
/// else is taken as Z).
pub fn rotation(axis: usize, degrees: f64) -> Mat3 {
    let (s, c) = degrees.to_radians().sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// A rigid transform: `p ↦ rotation · p + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// The rotation, row-major.
    pub rotation: Mat3,
    /// The translation.
    pub translation: [f64; 3],
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Transform = Transform {
        rotation: IDENTITY,
        translation: [0.0; 3],
    };

    /// `self · other`: first `other`, then `self`.
    pub fn then_local(&self, other: &Transform) -> Transform {
        let t = mat_vec(&self.rotation, &other.translation);
        Transform {
            rotation: mat_mul(&self.rotation, &other.rotation),
            translation: [
                self.translation[0] + t[0],
                self.translation[1] + t[1],
                self.translation[2] + t[2],
            ],
        }
    }

    /// The image of point `p`.
    pub fn apply(&self, p: &[f64; 3]) -> [f64; 3] {
        let r = mat_vec(&self.rotation, p);
        [
            r[0] + self.translation[0],
            r[1] + self.translation[1],
            r[2] + self.translation[2],
        ]
    }
}

/// How position channels combine with a joint's `OFFSET` (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PositionChannels {
    /// A position channel's value replaces that component of the offset (`bvhio`).
    #[default]
    ReplaceOffset,
    /// A position channel's value is added to that component of the offset.
    AddToOffset,
}

/// The transform of joint `joint` relative to its parent, from its offset and the channel
/// values `values` (the joint's slice of a frame row).
pub fn local_transform(
    offset: &[f64; 3],
    channels: &[Channel],
    values: &[f64],
    positions: PositionChannels,
) -> Transform {
    let mut t = *offset;
    let mut r = IDENTITY;
    for (c, v) in channels.iter().zip(values) {
        if c.is_position() {
            match positions {
                PositionChannels::ReplaceOffset => t[c.axis()] = *v,
                PositionChannels::AddToOffset => t[c.axis()] += *v,
            }
        } else {
            r = mat_mul(&r, &rotation(c.axis(), *v));
        }
    }
    Transform {
        rotation: r,
        translation: t,
    }
}

/// The world transform of every joint in frame `frame` ([`PositionChannels::ReplaceOffset`]).
///
/// # Panics
///
/// If `frame >= b.num_frames()`.
pub fn world_transforms(b: &Bvh, frame: usize) -> Vec<Transform> {
    world_transforms_with(b, frame, PositionChannels::default())
}

/// The world transform of every joint in frame `frame`, with position channels combined as
/// `positions` says.
///
/// # Panics
///
/// If `frame >= b.num_frames()`.
pub fn world_transforms_with(b: &Bvh, frame: usize, positions: PositionChannels) -> Vec<Transform> {
    let row = b.frame(frame);
    let mut world: Vec<Transform> = Vec::with_capacity(b.joints.len());
    let mut k = 0;
    for j in &b.joints {
        let n = j.channels.len();
        let values = row.get(k..k + n).unwrap_or(&[]);
        k += n;
        let local = local_transform(&j.offset, &j.channels, values, positions);
        // A parent after its child breaks the invariants of `Bvh`: take the world frame then.
        let parent = j
            .parent
            .and_then(|p| world.get(p))
            .unwrap_or(&Transform::IDENTITY);
        world.push(parent.then_local(&local));
    }
    world
}

/// The world position of every joint in frame `frame` (the convention of the [module
/// docs](self)).
///
/// # Panics
///
/// If `frame >= b.num_frames()`.
pub fn world_positions(b: &Bvh, frame: usize) -> Vec<[f64; 3]> {
    world_positions_with(b, frame, PositionChannels::default())
}

/// The world position of every joint in frame `frame`, with position channels combined as
/// `positions` says.
///
/// # Panics
///
/// If `frame >= b.num_frames()`.
pub fn world_positions_with(b: &Bvh, frame: usize, positions: PositionChannels) -> Vec<[f64; 3]> {
    world_transforms_with(b, frame, positions)
        .iter()
        .map(|t| t.translation)
        .collect()
}

/// The world position of each joint's End Site in frame `frame` (`None` for joints without
/// one), indexed like [`Bvh::joints`].
///
/// # Panics
///
/// If `frame >= b.num_frames()`.
pub fn end_site_positions(b: &Bvh, frame: usize) -> Vec<Option<[f64; 3]>> {
    world_transforms(b, frame)
        .iter()
        .zip(&b.joints)
        .map(|(t, j)| j.end_site.as_ref().map(|e| t.apply(e)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn elementary_rotations_are_right_handed() {
        let x = [1.0, 0.0, 0.0];
        let y = [0.0, 1.0, 0.0];
        let z = [0.0, 0.0, 1.0];
        assert!(close(mat_vec(&rotation(2, 90.0), &x), y));
        assert!(close(mat_vec(&rotation(0, 90.0), &y), z));
        assert!(close(mat_vec(&rotation(1, 90.0), &z), x));
    }

    #[test]
    fn rotations_compose_in_listed_order() {
        // Z then X listed: R = Rz · Rx. Rx(90) takes Y to Z, Rz(90) leaves Z alone.
        let t = local_transform(
            &[0.0; 3],
            &[Channel::Zrotation, Channel::Xrotation],
            &[90.0, 90.0],
            PositionChannels::ReplaceOffset,
        );
        assert!(close(
            mat_vec(&t.rotation, &[0.0, 1.0, 0.0]),
            [0.0, 0.0, 1.0]
        ));
        // And X (Rx · Rz): Rz takes Y to -X, Rx leaves X alone.
        let t = local_transform(
            &[0.0; 3],
            &[Channel::Xrotation, Channel::Zrotation],
            &[90.0, 90.0],
            PositionChannels::ReplaceOffset,
        );
        assert!(close(
            mat_vec(&t.rotation, &[0.0, 1.0, 0.0]),
            [-1.0, 0.0, 0.0]
        ));
    }

    #[test]
    fn position_channels_replace_or_add_per_component() {
        let off = [1.0, 2.0, 3.0];
        let ch = [Channel::Yposition];
        let r = local_transform(&off, &ch, &[10.0], PositionChannels::ReplaceOffset);
        let a = local_transform(&off, &ch, &[10.0], PositionChannels::AddToOffset);
        assert_eq!(r.translation, [1.0, 10.0, 3.0]);
        assert_eq!(a.translation, [1.0, 12.0, 3.0]);
    }
}
