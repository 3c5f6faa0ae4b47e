//! A skinned mesh: positions in the default posture, triangles, four joint influences per vertex.
//!
//! The one representation every body surface takes in fba, whether generated ([`crate::default_body`]),
//! read from a BDP file, skinned ([`crate::skin`]), drawn ([`crate::render`]) or exported as glTF;
//! with the helpers they share: influence normalisation, vertex normals, bounds and volume.

use serde::{Deserialize, Serialize};

/// Most vertices a mesh may have.
pub const MAX_VERTICES: usize = 1 << 20;

/// A triangle mesh bound to the H-Anim skeleton.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    /// Vertex positions in the default posture, metres.
    pub positions: Vec<[f32; 3]>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Up to four joints (H-Anim joint indices) influencing each vertex.
    pub joints: Vec<[u16; 4]>,
    /// Their weights, summing to 1.
    pub weights: Vec<[f32; 4]>,
}

impl Mesh {
    /// Checks sizes, indices and weights.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if n > MAX_VERTICES {
            return Err(format!(
                "{n} vertices, more than the {MAX_VERTICES} allowed"
            ));
        }
        if self.joints.len() != n || self.weights.len() != n {
            return Err(format!(
                "{n} positions but {} joint sets and {} weight sets",
                self.joints.len(),
                self.weights.len()
            ));
        }
        if let Some((i, t)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
        {
            return Err(format!("triangle {i} {t:?} refers to a vertex beyond {n}"));
        }
        if let Some(i) = self
            .positions
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(format!("vertex {i} is not finite"));
        }
        if let Some(i) = self.joints.iter().position(|js| {
            js.iter()
                .any(|&j| j as usize >= crate::skeleton::NUM_JOINTS)
        }) {
            return Err(format!(
                "vertex {i} names a joint beyond the {} of the skeleton",
                crate::skeleton::NUM_JOINTS
            ));
        }
        if let Some(i) = self.weights.iter().position(|w| {
            !w.iter().all(|v| v.is_finite() && *v >= 0.0)
                || (w.iter().sum::<f32>() - 1.0).abs() > 1e-3
        }) {
            return Err(format!(
                "weights of vertex {i} are not non-negative with sum 1"
            ));
        }
        Ok(())
    }
}

/// Denominator of the weights [`normalize_influences`] writes: every weight is a multiple of
/// 2⁻¹⁶, so four of them add up to exactly 1 in `f32` (glTF validators check the sum in `f32`
/// with a tolerance of 2·10⁻⁷ per weight).
pub const WEIGHT_DENOMINATOR: u32 = 1 << 16;

/// Turns any list of `(joint, weight)` influences into a mesh's four: duplicates merged,
/// non-finite, negative and zero weights dropped, the four largest kept (ties to the lower joint),
/// scaled to sum to 1 and rounded to multiples of 1/[`WEIGHT_DENOMINATOR`] whose sum is exactly 1.
/// Unused slots are joint 0 with weight 0, after the used ones. With no usable weight at all the
/// vertex follows joint 0 (`HumanoidRoot`) alone.
pub fn normalize_influences(influences: &[(usize, f64)]) -> ([u16; 4], [f32; 4]) {
    let mut merged: Vec<(usize, f64)> = Vec::with_capacity(influences.len());
    for &(j, w) in influences {
        if !(w.is_finite() && w > 0.0 && j < crate::skeleton::NUM_JOINTS) {
            continue;
        }
        match merged.iter_mut().find(|(k, _)| *k == j) {
            Some((_, v)) => *v += w,
            None => merged.push((j, w)),
        }
    }
    merged.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    merged.truncate(4);
    let total: f64 = merged.iter().map(|(_, w)| w).sum();
    if merged.is_empty() || !(total > 0.0 && total.is_finite()) {
        return ([0; 4], [1.0, 0.0, 0.0, 0.0]);
    }
    let den = f64::from(WEIGHT_DENOMINATOR);
    let mut q: Vec<(usize, i64)> = merged
        .iter()
        .map(|&(j, w)| (j, (w / total * den).round() as i64))
        .collect();
    let sum: i64 = q.iter().map(|(_, v)| v).sum();
    // The largest weight absorbs the rounding (at most 2 units): it stays the largest.
    q[0].1 += i64::from(WEIGHT_DENOMINATOR) - sum;
    let mut joints = [0u16; 4];
    let mut weights = [0f32; 4];
    for (slot, &(j, v)) in q.iter().filter(|(_, v)| *v > 0).enumerate() {
        joints[slot] = j as u16;
        weights[slot] = v as f32 / WEIGHT_DENOMINATOR as f32;
    }
    (joints, weights)
}

/// Unit vertex normals of a triangle mesh: the area-weighted sum of the normals of the triangles
/// around each vertex (counter-clockwise triangles give outward normals). A vertex on no
/// triangle, or only on degenerate ones, gets `+Y`. Triangles naming a vertex beyond `positions`
/// are ignored.
pub fn normals_of(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut acc = vec![[0f32; 3]; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let (Some(pa), Some(pb), Some(pc)) = (positions.get(a), positions.get(b), positions.get(c))
        else {
            continue;
        };
        let e1 = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
        let e2 = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
        // Twice the area times the unit normal.
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for v in [a, b, c] {
            for k in 0..3 {
                acc[v][k] += n[k];
            }
        }
    }
    acc.iter()
        .map(|n| {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if len > 0.0 && len.is_finite() {
                [n[0] / len, n[1] / len, n[2] / len]
            } else {
                [0.0, 1.0, 0.0]
            }
        })
        .collect()
}

impl Mesh {
    /// Unit vertex normals in the default posture ([`normals_of`]).
    pub fn vertex_normals(&self) -> Vec<[f32; 3]> {
        normals_of(&self.positions, &self.triangles)
    }

    /// Smallest and largest coordinate of the positions (`None` for an empty mesh).
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        }))
    }

    /// Signed volume enclosed by the triangles, m³: positive when they are counter-clockwise seen
    /// from outside, as [`Mesh::triangles`] requires, for a mesh of closed surfaces.
    pub fn signed_volume(&self) -> f64 {
        let p = |i: u32| {
            self.positions
                .get(i as usize)
                .map_or([0.0; 3], |v| v.map(f64::from))
        };
        self.triangles
            .iter()
            .map(|t| {
                let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }
}
