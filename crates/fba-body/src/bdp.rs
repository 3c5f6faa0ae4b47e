//! Body Definition Parameters: a particular body.
//!
//! MPEG-4's BDP (`spec/MPEG4_BODY.md` §4.5) carries a body's scene graph and deformation tables;
//! fba's [`Bdp`] carries what its decoder needs: joint centres of the default posture (segment
//! lengths and proportions) overriding the H-Anim defaults, and optionally a skinned mesh. Anything
//! absent falls back to the generic default body.
//!
//! File format `NAME.bdp.json` (version 1):
//!
//! ```json
//! {
//!   "format": "fba-bdp",
//!   "version": 1,
//!   "name": "walk",
//!   "joints": { "l_knee": [0.104, 0.4867, 0.0308], "l_ankle": [0.1101, 0.0656, -0.0736] },
//!   "mesh": null,
//!   "source_unit_m": 0.01
//! }
//! ```
//!
//! `joints` maps H-Anim joint names to default-posture centres in metres (Y up, X the body's
//! left, Z forward); unknown names, non-finite numbers and other formats or versions are errors.
//! `mesh`, when present, is `{"positions": [[x,y,z],…], "triangles": [[a,b,c],…],
//! "joints": [[j,j,j,j],…], "weights": [[w,w,w,w],…]}` with joint indices into the H-Anim joint
//! list (file order of `spec/hanim_joints.csv`), four influences per vertex, weights summing to 1.
//! `source_unit_m` (optional) is the metres per unit of the BVH the body was built from, used
//! when writing BVH for it.

use crate::mesh::Mesh;
use crate::skeleton::{NUM_JOINTS, Skeleton, default_joints, joint_index};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The `format` field of a BDP file.
pub const FORMAT: &str = "fba-bdp";
/// The version this build reads and writes.
pub const VERSION: u32 = 1;
/// Largest BDP file fba reads (a mesh of 20 000 triangles is about 3 MB of JSON).
pub const MAX_BDP_BYTES: usize = 64 * 1024 * 1024;

/// A body definition.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bdp {
    /// A name for the body.
    pub name: String,
    /// Joint centres overriding the defaults, by H-Anim joint index.
    pub centres: BTreeMap<usize, DVec3>,
    /// A skinned mesh; `None`: the generic default body's.
    pub mesh: Option<Mesh>,
    /// Metres per unit of the motion capture file the body came from (0.01 for centimetres), so
    /// that BVH written for this body uses the source's units.
    pub source_unit_m: Option<f64>,
}

/// Why a BDP file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum BdpError {
    /// Not valid JSON, or not the shape of a BDP file.
    #[error("line {line}, column {column}: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde said.
        message: String,
    },
    /// Valid JSON with a wrong value.
    #[error("{0}")]
    Invalid(String),
    /// Too large.
    #[error("BDP file of {0} bytes is larger than the {MAX_BDP_BYTES}-byte limit")]
    TooLarge(usize),
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    version: u32,
    #[serde(default)]
    name: String,
    #[serde(default)]
    joints: BTreeMap<String, [f64; 3]>,
    #[serde(default)]
    mesh: Option<Mesh>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source_unit_m: Option<f64>,
}

impl Bdp {
    /// The skeleton of this body: defaults with the overrides applied.
    pub fn skeleton(&self) -> Skeleton {
        let mut s = Skeleton::hanim();
        for (&j, &c) in &self.centres {
            s.set_centre(j, c);
        }
        s
    }

    /// A BDP that gives every joint of `skel` explicitly.
    pub fn from_skeleton(name: impl Into<String>, skel: &Skeleton) -> Bdp {
        Bdp {
            name: name.into(),
            centres: (0..NUM_JOINTS).map(|j| (j, skel.centre(j))).collect(),
            mesh: None,
            source_unit_m: None,
        }
    }

    /// Reads a BDP file's text.
    pub fn from_json(text: &str) -> Result<Bdp, BdpError> {
        if text.len() > MAX_BDP_BYTES {
            return Err(BdpError::TooLarge(text.len()));
        }
        let f: File = serde_json::from_str(text).map_err(|e| BdpError::Json {
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        if f.format != FORMAT {
            return Err(BdpError::Invalid(format!(
                "\"format\" is {:?}, expected {FORMAT:?}",
                f.format
            )));
        }
        if f.version != VERSION {
            return Err(BdpError::Invalid(format!(
                "version {} is not supported (this build reads version {VERSION})",
                f.version
            )));
        }
        let mut centres = BTreeMap::new();
        for (name, c) in f.joints {
            let j = joint_index(&name).ok_or_else(|| {
                BdpError::Invalid(format!(
                    "unknown joint {name:?} (names are H-Anim's, e.g. \"l_knee\")"
                ))
            })?;
            if !c.iter().all(|v| v.is_finite() && v.abs() < 1e4) {
                return Err(BdpError::Invalid(format!(
                    "centre of {name} is not a finite position in metres: {c:?}"
                )));
            }
            centres.insert(j, DVec3::from_array(c));
        }
        if let Some(u) = f.source_unit_m
            && !(u.is_finite() && u > 0.0)
        {
            return Err(BdpError::Invalid(format!(
                "\"source_unit_m\" must be a positive number of metres, not {u}"
            )));
        }
        if let Some(m) = &f.mesh {
            m.validate()
                .map_err(|e| BdpError::Invalid(format!("mesh: {e}")))?;
        }
        Ok(Bdp {
            name: f.name,
            centres,
            mesh: f.mesh,
            source_unit_m: f.source_unit_m,
        })
    }

    /// The file text.
    pub fn to_json(&self) -> String {
        let joints = default_joints();
        let f = File {
            format: FORMAT.into(),
            version: VERSION,
            name: self.name.clone(),
            joints: self
                .centres
                .iter()
                .map(|(&j, c)| (joints[j].name.to_string(), c.to_array()))
                .collect(),
            mesh: self.mesh.clone(),
            source_unit_m: self.source_unit_m,
        };
        serde_json::to_string_pretty(&f).expect("a BDP always serialises") + "\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors() {
        let mut b = Bdp {
            name: "x".into(),
            ..Default::default()
        };
        b.centres
            .insert(joint_index("l_knee").unwrap(), DVec3::new(0.1, 0.5, 0.03));
        let text = b.to_json();
        assert_eq!(Bdp::from_json(&text).unwrap(), b);
        let e = Bdp::from_json(&text.replace("l_knee", "l_kne"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown joint \"l_kne\""), "{e}");
        let e = Bdp::from_json(&text.replace("\"version\": 1", "\"version\": 9"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("version 9"), "{e}");
        let e = Bdp::from_json(
            "{\"format\": \"fba-bdp\",\n \"version\": 1, \"joints\": {\"l_knee\": [1, 2]}}",
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("line 2"), "{e}");
        let e = Bdp::from_json(
            "{\"format\": \"fba-bdp\", \"version\": 1, \"joints\": {\"l_knee\": [1e400, 2, 3]}}",
        )
        .unwrap_err()
        .to_string();
        assert!(!e.is_empty());
        assert_eq!(Bdp::default().skeleton(), Skeleton::hanim());
    }
}
