//! The three code tables of segment mode, built once from the generated code lengths
//! (`code_lengths` in the parent module): DC of intra segments, DC differences of inter segments, and the
//! (run, size) / end_of_segment symbols of the ACs (DECISIONS §7; `docs/COMPLIANCE.md`
//! *Segment mode*).

use super::block::{AC_SYMBOLS, DC_SYMBOLS};
use super::code_lengths::{AC_LENGTHS, DC_INTER_LENGTHS, DC_INTRA_LENGTHS};
use super::vlc::VlcTable;
use std::sync::OnceLock;

const _: () = assert!(DC_INTRA_LENGTHS.len() == DC_SYMBOLS);
const _: () = assert!(DC_INTER_LENGTHS.len() == DC_SYMBOLS);
const _: () = assert!(AC_LENGTHS.len() == AC_SYMBOLS);

/// The DC table of intra segments.
pub fn dc_intra() -> &'static VlcTable {
    static T: OnceLock<VlcTable> = OnceLock::new();
    T.get_or_init(|| VlcTable::from_lengths(&DC_INTRA_LENGTHS))
}

/// The DC table of inter segments (differences to the previous segment's DC level).
pub fn dc_inter() -> &'static VlcTable {
    static T: OnceLock<VlcTable> = OnceLock::new();
    T.get_or_init(|| VlcTable::from_lengths(&DC_INTER_LENGTHS))
}

/// The AC table.
pub fn ac() -> &'static VlcTable {
    static T: OnceLock<VlcTable> = OnceLock::new();
    T.get_or_init(|| VlcTable::from_lengths(&AC_LENGTHS))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_is_complete_with_a_code_for_every_symbol() {
        // Complete: every bit pattern decodes, so garbage can only fail on a field's value, and
        // every symbol (any level the syntax allows) can be written.
        for t in [dc_intra(), dc_inter(), ac()] {
            assert!(t.is_complete());
            assert!((0..t.symbols()).all(|s| t.len(s) > 0));
        }
    }
}
