//! Placement records: fba's user data that re-bases the root translation (DECISIONS §1b).
//!
//! With step 2 mm an intra plane holds a root translation only within ±3.72 m of the origin. When
//! a motion is out of that reach at an intra plane, the encoder writes, byte-aligned and directly
//! before the intra plane's `fba_object_plane_start_code`, the user data
//! `0x000001B2 "fba-placement 1 X Y Z"` (signed decimal mm: lateral X = BAP 182, vertical Y =
//! BAP 181, frontal Z = BAP 183) and codes the root translation relative to it. The decoder adds
//! the offset to the coded root translations of every following plane until the next record.
//! This is an fba extension; other user data is skipped.

use fba_core::BapId;

/// The payload prefix that marks a placement record.
pub const PREFIX: &[u8] = b"fba-placement";

/// The placement offsets, in mm, per root translation BAP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Placement {
    /// Lateral (BAP 182, X).
    pub x: i64,
    /// Vertical (BAP 181, Y).
    pub y: i64,
    /// Frontal (BAP 183, Z).
    pub z: i64,
}

/// BAP 181, `HumanoidRoot_tr_vertical`.
pub const TR_VERTICAL: u16 = 181;
/// BAP 182, `HumanoidRoot_tr_lateral`.
pub const TR_LATERAL: u16 = 182;
/// BAP 183, `HumanoidRoot_tr_frontal`.
pub const TR_FRONTAL: u16 = 183;

impl Placement {
    /// The offset for `bap`: 0 except for the three root translations.
    #[inline]
    pub fn offset(&self, bap: BapId) -> i64 {
        match bap.index() {
            TR_VERTICAL => self.y,
            TR_LATERAL => self.x,
            TR_FRONTAL => self.z,
            _ => 0,
        }
    }

    /// Sets the offset of a root translation BAP (ignored for other BAPs).
    pub fn set(&mut self, bap: BapId, v: i64) {
        match bap.index() {
            TR_VERTICAL => self.y = v,
            TR_LATERAL => self.x = v,
            TR_FRONTAL => self.z = v,
            _ => {}
        }
    }

    /// The user-data payload (after the start code).
    pub fn to_payload(&self) -> Vec<u8> {
        format!("fba-placement 1 {} {} {}", self.x, self.y, self.z).into_bytes()
    }
}

/// What a user-data payload is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UserData {
    /// A placement record.
    Placement(Placement),
    /// Some other user data (skipped).
    Other,
}

/// Parses a user-data payload. `Err` carries what is wrong with a payload that starts with
/// `fba-placement` but is not a valid version-1 record.
pub fn parse(payload: &[u8]) -> Result<UserData, String> {
    let Some(rest) = payload.strip_prefix(PREFIX) else {
        return Ok(UserData::Other);
    };
    let text =
        std::str::from_utf8(rest).map_err(|_| "placement record is not ASCII".to_string())?;
    let Some(text) = text.strip_prefix(' ') else {
        return Err("placement record: expected a space after fba-placement".into());
    };
    let fields: Vec<&str> = text.split(' ').collect();
    if fields.first() != Some(&"1") {
        return Err(format!(
            "placement record version {:?} (only 1 is known)",
            fields.first().unwrap_or(&"")
        ));
    }
    if fields.len() != 4 {
        return Err(format!(
            "placement record has {} fields after the version (expected X Y Z)",
            fields.len() - 1
        ));
    }
    let num = |s: &str| -> Result<i64, String> {
        let digits = s.strip_prefix('-').unwrap_or(s);
        if digits.is_empty() || digits.len() > 12 || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(format!(
                "placement record: {s:?} is not a decimal number of mm"
            ));
        }
        s.parse::<i64>()
            .map_err(|e| format!("placement record: {s:?}: {e}"))
    };
    Ok(UserData::Placement(Placement {
        x: num(fields[1])?,
        y: num(fields[2])?,
        z: num(fields[3])?,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records() {
        let p = Placement {
            x: 0,
            y: -1000,
            z: 4000,
        };
        assert_eq!(p.to_payload(), b"fba-placement 1 0 -1000 4000");
        assert_eq!(parse(&p.to_payload()), Ok(UserData::Placement(p)));
        assert_eq!(parse(b"hello"), Ok(UserData::Other));
        assert!(parse(b"fba-placement 2 0 0 0").is_err());
        assert!(parse(b"fba-placement 1 0 0").is_err());
        assert!(parse(b"fba-placement 1 0 0 0 ").is_err());
        assert!(parse(b"fba-placement 1  0 0 0").is_err());
        assert!(parse(b"fba-placement 1 0 0 +5").is_err());
    }
}
