//! Start codes and the rule for finding them at a plane boundary.
//!
//! Values: `spec/MPEG4_BODY.md` §3.1; user data 0x1B2 for placement records: DECISIONS §1b.
//! Alignment: DECISIONS §9 *Start-code alignment*: `next_start_code()` is a `0` then `1`s to the
//! byte boundary, or 0x7F when aligned; a reader also accepts an aligned start code without the
//! 0x7F, and takes a start code at a plane boundary only when the bits up to the byte boundary
//! are exactly that stuffing pattern.

use super::{BitReader, EndOfData};

/// `fba_object_start_code` 0x000001BA (last byte).
pub const FBA_OBJECT: u8 = 0xBA;
/// `fba_object_plane_start_code` 0x000001BB.
pub const FBA_OBJECT_PLANE: u8 = 0xBB;
/// `visual_object_sequence_end_code` 0x000001B1, the end of an FBA stream.
pub const END: u8 = 0xB1;
/// `user_data_start_code` 0x000001B2.
pub const USER_DATA: u8 = 0xB2;
/// Legacy object start code 0x00000101, accepted on reading (MPEG4_BODY §3.1).
pub const FBA_OBJECT_OLD: u8 = 0x01;
/// Legacy plane start code 0x00000103, accepted on reading.
pub const FBA_OBJECT_PLANE_OLD: u8 = 0x03;

/// A start code found at a plane boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Found {
    /// The code's last byte (0xBB, 0xB1, …).
    pub code: u8,
    /// Bit position just after the 32-bit code.
    pub after: u64,
}

/// True when `bytes` begin with the start-code prefix 0x000001.
pub fn is_prefix(bytes: &[u8]) -> bool {
    bytes.len() >= 3 && bytes[0] == 0 && bytes[1] == 0 && bytes[2] == 1
}

/// Looks for a start code at the reader's position without moving it.
///
/// `Ok(None)` when the bits there are not `next_start_code()` stuffing followed by a start code
/// (the next plane header follows directly); `Err` when the input ends before that is decided.
pub fn probe(r: &BitReader<'_>) -> Result<Option<Found>, EndOfData> {
    let pos = r.pos();
    let data = r.data();
    let mut byte = pos.div_ceil(8);
    if pos % 8 != 0 {
        // The bits to the boundary must be 0 then 1s.
        let mut t = r.clone();
        let (bits, n) = t.read_to_boundary()?;
        if bits != (1u32 << (n - 1)) - 1 {
            return Ok(None);
        }
    }
    let need = |b: u64, n: u64| -> Result<&[u8], EndOfData> {
        let start = b as usize;
        data.get(start..start + n as usize)
            .ok_or(EndOfData { at_bit: 8 * b })
    };
    if pos % 8 == 0 {
        let first = need(byte, 1)?[0];
        if first == 0x7F {
            byte += 1;
        } else if first != 0 {
            return Ok(None);
        }
    }
    let head = need(byte, 3)?;
    if !is_prefix(head) {
        return Ok(None);
    }
    let code = need(byte, 4)?[3];
    Ok(Some(Found {
        code,
        after: 8 * (byte + 4),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probe_rules() {
        let d = [0x7F, 0, 0, 1, 0xBB];
        assert_eq!(
            probe(&BitReader::new(&d)),
            Ok(Some(Found {
                code: 0xBB,
                after: 40
            }))
        );
        let d = [0, 0, 1, 0xB1];
        assert_eq!(
            probe(&BitReader::new(&d)),
            Ok(Some(Found {
                code: 0xB1,
                after: 32
            }))
        );
        // 3 bits into a byte whose rest is 0 1111: stuffing.
        let d = [0b1010_1111, 0, 0, 1, 0xB1];
        let mut r = BitReader::new(&d);
        r.seek(3);
        assert_eq!(
            probe(&r),
            Ok(Some(Found {
                code: 0xB1,
                after: 40
            }))
        );
        // Not the stuffing pattern: a plane header follows.
        let d = [0b1010_1011, 0, 0, 1, 0xB1];
        let mut r = BitReader::new(&d);
        r.seek(3);
        assert_eq!(probe(&r), Ok(None));
        // Undecidable yet.
        let d = [0x7F, 0, 0];
        assert!(probe(&BitReader::new(&d)).is_err());
        let d = [0xD1, 0x90];
        assert_eq!(probe(&BitReader::new(&d)), Ok(None));
    }
}
