//! The interface between a body and the encoder's joint level choice: how far each BAP moves
//! the points of the body that the error is measured on. `fba-body` implements it
//! (`metric::VertexSensitivity`), `fba-codec` uses it (`EncoderConfig::sensitivity`); neither
//! crate needs the other.

use crate::{BapFrame, BapId};

/// How a change of each BAP moves the body's measured points.
pub trait Sensitivity: Send + Sync {
    /// Fills `out` with, for each of `ids` in order, the displacement of each measured point
    /// per unit of that BAP (1e-5 rad or 1 mm) at the pose of `frame`, linearised: `3 × points`
    /// numbers per BAP (x, y, z per point), in one length unit. Returns the number of points.
    fn jacobian(&self, frame: &BapFrame, ids: &[BapId], out: &mut Vec<f64>) -> usize;
}
