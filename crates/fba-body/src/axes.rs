//! The rotation axis of every BAP, with the finger axes of DECISIONS §2.
//!
//! `bap_table.csv` holds visage's axes (MPEG4_BODY §2.2). For the fingers (BAPs 123–180) they
//! assume a palms-back pose; in the H-Anim default pose the palms face the thighs (the left palm
//! looks along −X, the right along +X) and the fingers hang down (−Y), so fba derives the finger
//! axes from that geometry (Greta's choice: flexion about Z, pivot about X), with signs such that
//! a positive flexion curls a finger toward its palm. The thumb points forward (+Z) along the
//! side of the palm: its flexion turns about Y toward the palm, its pivot about X toward the
//! fingers, its twist about its own length (Z). Every override is in [`finger_override`], the one
//! place that lists them; a test in `tests/fk.rs` proves the curl.

use fba_core::BapId;
use fba_core::bap::Axis;
use glam::DVec3;

/// What a BAP does to its joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Rotation about this unit axis (positive angle, right-hand rule), in the joint's frame.
    Rotation(DVec3),
    /// Translation of the root along this unit axis.
    Translation(DVec3),
    /// An extension BAP: no defined motion.
    None,
}

/// DECISIONS §2: the geometry-derived axis of a finger BAP, `None` for every other BAP.
pub fn finger_override(bap: BapId) -> Option<Axis> {
    let i = bap.index();
    if !(123..=180).contains(&i) {
        return None;
    }
    let left = i % 2 == 1;
    let name = bap.info().name;
    let thumb = name.contains("thumb");
    Some(if thumb {
        if name.ends_with("_flexion") {
            if left { Axis::RotNegY } else { Axis::RotY }
        } else if name.ends_with("_pivot") {
            Axis::RotX
        } else {
            Axis::RotZ // thumb1_twisting: about the thumb's length
        }
    } else if name.ends_with("_flexion") {
        if left { Axis::RotNegZ } else { Axis::RotZ }
    } else if name.ends_with("_pivot") {
        Axis::RotNegX // spreads every finger's tip forward (toward the thumb side)
    } else {
        bap.info().axis // *1_twisting: about the finger's length, as in the table (−Y)
    })
}

/// The axis fba uses for `bap`: the table's, or the finger override.
pub fn axis(bap: BapId) -> Axis {
    finger_override(bap).unwrap_or(bap.info().axis)
}

/// What `bap` does, as a unit vector.
pub fn motion(bap: BapId) -> Motion {
    match axis(bap) {
        Axis::RotX => Motion::Rotation(DVec3::X),
        Axis::RotNegX => Motion::Rotation(-DVec3::X),
        Axis::RotY => Motion::Rotation(DVec3::Y),
        Axis::RotNegY => Motion::Rotation(-DVec3::Y),
        Axis::RotZ => Motion::Rotation(DVec3::Z),
        Axis::RotNegZ => Motion::Rotation(-DVec3::Z),
        Axis::TransX => Motion::Translation(DVec3::X),
        Axis::TransY => Motion::Translation(DVec3::Y),
        Axis::TransZ => Motion::Translation(DVec3::Z),
        Axis::Extension => Motion::None,
    }
}
