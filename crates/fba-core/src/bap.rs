//! The 296 Body Animation Parameters.
//!
//! Source: `spec/bap_table.csv` (index, name, joint, axis, group from the reference-derived
//! tables, `spec/MPEG4_BODY.md` §2) with the quantisation step of `spec/DECISIONS.md` §1
//! (`fba_step`). Indices are 1-based, as in the standard.

use crate::bap_table::BAP_TABLE;

/// Number of BAPs: 186 standard plus 110 extension BAPs (MPEG4_BODY §2.5).
pub const NUM_BAPS: usize = 296;
/// Number of standard BAPs (1..=186); 187..=296 are extension BAPs.
pub const NUM_STANDARD_BAPS: usize = 186;

/// What a BAP moves, in the H-Anim frame (X = the body's left, Y = up, Z = forward).
///
/// Rotations are about the joint's axis in the sign given; translations move the root.
/// Source: visage `BAPRotationAxis` as recorded in `spec/bap_table.csv`. The finger axes
/// (BAPs 123–180) are replaced by geometry-derived axes in `fba-body` (DECISIONS §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Rotation about +X.
    RotX,
    /// Rotation about −X.
    RotNegX,
    /// Rotation about +Y.
    RotY,
    /// Rotation about −Y.
    RotNegY,
    /// Rotation about +Z.
    RotZ,
    /// Rotation about −Z.
    RotNegZ,
    /// Translation along +X (lateral).
    TransX,
    /// Translation along +Y (vertical).
    TransY,
    /// Translation along +Z (frontal).
    TransZ,
    /// Extension BAP: meaning defined by the application.
    Extension,
}

impl Axis {
    /// The notation of `bap_table.csv`: `+X`, `-Y`, `T+Z`, or empty for extension BAPs.
    pub fn as_str(self) -> &'static str {
        match self {
            Axis::RotX => "+X",
            Axis::RotNegX => "-X",
            Axis::RotY => "+Y",
            Axis::RotNegY => "-Y",
            Axis::RotZ => "+Z",
            Axis::RotNegZ => "-Z",
            Axis::TransX => "T+X",
            Axis::TransY => "T+Y",
            Axis::TransZ => "T+Z",
            Axis::Extension => "",
        }
    }

    /// True for the three root translations.
    pub fn is_translation(self) -> bool {
        matches!(self, Axis::TransX | Axis::TransY | Axis::TransZ)
    }
}

/// The unit of a BAP value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    /// 1e-5 radian (MPEG4_BODY §2.4, DECISIONS §3).
    Angle,
    /// Millimetre (root translations 181–183).
    Millimetre,
    /// Extension BAPs: no source defines a unit.
    Extension,
}

impl Unit {
    /// The notation of `bap_table.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::Angle => "1e-5 rad",
            Unit::Millimetre => "mm",
            Unit::Extension => "implementation-defined (extension BAP)",
        }
    }
}

/// One row of the BAP table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BapInfo {
    /// 1-based index, as in the standard.
    pub index: u16,
    /// Standard name (`l_elbow_flexion`), or `extension_bap_N`.
    pub name: &'static str,
    /// The H-Anim joint it acts on; empty for extension BAPs.
    pub joint: &'static str,
    /// Rotation or translation axis.
    pub axis: Axis,
    /// BAP group, 1..=24 (MPEG4_BODY §2.5).
    pub group: u8,
    /// The step of the sources' "standard" table (MPEG4_BODY §2.3); kept for reference and for
    /// the paper's linear-quantisation comparison.
    pub standard_step: u16,
    /// The quantisation step fba codes with, `Quantum(i)` (DECISIONS §1).
    pub step: u16,
    /// Unit of the value.
    pub unit: Unit,
}

/// A BAP, by its 1-based index (1..=296). Always valid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BapId(u16);

impl BapId {
    /// The BAP with 1-based `index`, or `None` outside 1..=296.
    pub const fn new(index: u16) -> Option<BapId> {
        if index >= 1 && index as usize <= NUM_BAPS {
            Some(BapId(index))
        } else {
            None
        }
    }

    /// The BAP at 0-based position `i` (0..296). Panics outside; for internal tables.
    pub(crate) const fn from_zero_based(i: usize) -> BapId {
        assert!(i < NUM_BAPS);
        BapId(i as u16 + 1)
    }

    /// Looks a BAP up by its standard name.
    pub fn from_name(name: &str) -> Option<BapId> {
        BAP_TABLE
            .iter()
            .position(|b| b.name == name)
            .map(BapId::from_zero_based)
    }

    /// Iterates over all 296 BAPs in index order.
    pub fn all() -> impl Iterator<Item = BapId> + Clone {
        (1..=NUM_BAPS as u16).map(BapId)
    }

    /// 1-based index.
    pub const fn index(self) -> u16 {
        self.0
    }

    /// 0-based position, for arrays.
    pub const fn slot(self) -> usize {
        self.0 as usize - 1
    }

    /// The table row.
    pub fn info(self) -> &'static BapInfo {
        &BAP_TABLE[self.slot()]
    }

    /// True for extension BAPs 187..=296.
    pub const fn is_extension(self) -> bool {
        self.0 as usize > NUM_STANDARD_BAPS
    }

    /// True when the BAP is an angle in 1e-5 rad (so a value and that value ± 2π·1e5 are the
    /// same rotation).
    pub fn is_angle(self) -> bool {
        self.info().unit == Unit::Angle
    }
}

impl std::fmt::Display for BapId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "BAP {} ({})", self.0, self.info().name)
    }
}

/// The full table, in index order.
pub fn table() -> &'static [BapInfo; NUM_BAPS] {
    &BAP_TABLE
}

/// One full turn in BAP angle units (2π · 1e5).
pub const FULL_TURN: f64 = 2.0 * std::f64::consts::PI * 1e5;

/// π in BAP angle units, rounded down: the largest value of the wrapped range (−π, π].
pub const HALF_TURN: i64 = 314_159;

/// Wraps an angle in 1e-5 rad into (−π, π], the same rotation. Returns the input when it is
/// already in range.
pub fn wrap_angle(v: i64) -> i64 {
    if v > -HALF_TURN && v <= HALF_TURN {
        return v;
    }
    let turn = FULL_TURN;
    let mut w = v as f64 - (v as f64 / turn).round() * turn;
    if w <= -(HALF_TURN as f64) {
        w += turn;
    }
    if w > HALF_TURN as f64 {
        w -= turn;
    }
    w.round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip() {
        for id in BapId::all() {
            assert_eq!(BapId::new(id.index()), Some(id));
            assert_eq!(id.info().index, id.index());
            assert_eq!(BapId::from_name(id.info().name), Some(id));
        }
        assert_eq!(BapId::new(0), None);
        assert_eq!(BapId::new(297), None);
    }

    #[test]
    fn wrap_is_same_rotation() {
        for v in [
            0i64, 314_159, -314_158, 400_000, -400_000, 1_000_000, -2_000_000,
        ] {
            let w = wrap_angle(v);
            assert!(w > -HALF_TURN - 1 && w <= HALF_TURN + 1, "{v} -> {w}");
            let turns = (v - w) as f64 / FULL_TURN;
            assert!((turns - turns.round()).abs() < 1e-4, "{v} -> {w}");
        }
        assert_eq!(wrap_angle(1234), 1234);
    }
}
