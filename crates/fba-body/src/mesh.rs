//! A skinned mesh: positions in the default posture, triangles, four joint influences per vertex.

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
