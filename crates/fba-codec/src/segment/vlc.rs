//! Variable-length codes of segment mode: canonical prefix codes built from a table of code
//! lengths, written through the start-code emulation guard.
//!
//! DECISIONS §7 leaves the code tables to fba. Each table in [`super::tables`] is a list of code
//! lengths, one per symbol; the codes follow from it by the canonical rule (symbols sorted by
//! length, then by number, each code the previous plus one, shifted left when the length grows),
//! and are then complemented bit by bit, so that the shortest code is all ones: the frequent
//! symbols (an unchanged BAP, the end of a segment) then add no zeros towards the 22 after which
//! the emulation guard must stuff a `1` (`spec/MPEG4_BODY.md` §3.4, DECISIONS §9 *Stuffing*).

use fba_core::bits::{BitReader, BitSink, EmulationGuard, EmulationReader, EndOfData};

/// Longest code any table may hold.
pub const MAX_CODE_LEN: usize = 24;

/// A canonical prefix code over symbols `0..n`.
#[derive(Clone, Debug)]
pub struct VlcTable {
    /// Per symbol: (code, length); length 0 for a symbol without a code.
    codes: Vec<(u32, u8)>,
    /// Per length `l`: the first canonical (uncomplemented) code of that length.
    first_code: [u32; MAX_CODE_LEN + 1],
    /// Per length: the index in `sorted` of its first symbol.
    first_index: [u16; MAX_CODE_LEN + 1],
    /// Per length: how many symbols have it.
    count: [u16; MAX_CODE_LEN + 1],
    /// Symbols sorted by (length, symbol).
    sorted: Vec<u16>,
    max_len: u8,
}

/// A bit pattern that is no code of the table (possible only when the table is incomplete) or
/// the data ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VlcError {
    /// The data ended inside a code.
    End(EndOfData),
    /// No symbol has this code.
    NoCode,
}

impl From<EndOfData> for VlcError {
    fn from(e: EndOfData) -> Self {
        VlcError::End(e)
    }
}

impl VlcTable {
    /// Builds the code from per-symbol lengths (0: no code). Lengths over [`MAX_CODE_LEN`] or a
    /// set of lengths that over-fills the code space (Kraft sum above 1) are a programming error
    /// in the fixed tables, caught by the tests.
    pub fn from_lengths(lengths: &[u8]) -> VlcTable {
        let mut count = [0u16; MAX_CODE_LEN + 1];
        for &l in lengths {
            assert!((l as usize) <= MAX_CODE_LEN, "code length {l}");
            if l > 0 {
                count[l as usize] += 1;
            }
        }
        let mut sorted: Vec<u16> = (0..lengths.len() as u16)
            .filter(|&s| lengths[s as usize] > 0)
            .collect();
        sorted.sort_by_key(|&s| (lengths[s as usize], s));
        let mut first_code = [0u32; MAX_CODE_LEN + 1];
        let mut first_index = [0u16; MAX_CODE_LEN + 1];
        let (mut code, mut index) = (0u32, 0u16);
        for l in 1..=MAX_CODE_LEN {
            code <<= 1;
            first_code[l] = code;
            first_index[l] = index;
            code += count[l] as u32;
            index += count[l];
            assert!(
                code <= 1 << l,
                "lengths over-fill the code space at length {l}"
            );
        }
        let mut codes = vec![(0u32, 0u8); lengths.len()];
        let mut next = first_code;
        for &s in &sorted {
            let l = lengths[s as usize] as usize;
            let c = next[l];
            next[l] += 1;
            codes[s as usize] = (!c & ((1u32 << l) - 1), l as u8);
        }
        let max_len = lengths.iter().copied().max().unwrap_or(0);
        VlcTable {
            codes,
            first_code,
            first_index,
            count,
            sorted,
            max_len,
        }
    }

    /// Number of symbols.
    pub fn symbols(&self) -> usize {
        self.codes.len()
    }

    /// The code length of `symbol` (0: none).
    #[inline]
    pub fn len(&self, symbol: usize) -> u32 {
        self.codes[symbol].1 as u32
    }

    /// The code of `symbol` as written (complemented canonical code) and its length.
    pub fn code(&self, symbol: usize) -> (u32, u32) {
        let (c, l) = self.codes[symbol];
        (c, l as u32)
    }

    /// True when every bit pattern starts with a code (Kraft sum exactly 1).
    pub fn is_complete(&self) -> bool {
        let mut kraft = 0u64;
        for l in 1..=MAX_CODE_LEN {
            kraft += (self.count[l] as u64) << (MAX_CODE_LEN - l);
        }
        kraft == 1 << MAX_CODE_LEN
    }

    /// Writes `symbol`, which must have a code.
    #[inline]
    pub fn write<S: BitSink + ?Sized>(&self, g: &mut EmulationGuard, sink: &mut S, symbol: usize) {
        let (c, l) = self.codes[symbol];
        debug_assert!(l > 0, "symbol {symbol} has no code");
        g.put_bits(sink, c, l as u32);
    }

    /// Reads one symbol.
    #[inline]
    pub fn read(&self, er: &mut EmulationReader, r: &mut BitReader<'_>) -> Result<usize, VlcError> {
        let mut code = 0u32;
        for l in 1..=self.max_len as usize {
            // Codes are written complemented: undo it bit by bit.
            code = (code << 1) | !er.read_bit(r)? as u32;
            let k = code.wrapping_sub(self.first_code[l]);
            if k < self.count[l] as u32 {
                return Ok(self.sorted[self.first_index[l] as usize + k as usize] as usize);
            }
        }
        Err(VlcError::NoCode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fba_core::bits::BitWriter;

    #[test]
    fn canonical_codes_round_trip() {
        let lengths = [2u8, 2, 3, 3, 3, 4, 4, 0];
        let t = VlcTable::from_lengths(&lengths);
        assert!(t.is_complete()); // 2·¼ + 3·⅛ + 2·¹⁄₁₆ = 1
        assert_eq!(t.code(0), (0b11, 2));
        assert_eq!(t.code(1), (0b10, 2));
        assert_eq!(t.code(2), (0b011, 3));
        let syms = [0usize, 6, 3, 1, 5, 2, 4, 4, 0];
        let mut w = BitWriter::new();
        let mut g = EmulationGuard::new();
        for &s in &syms {
            t.write(&mut g, &mut w, s);
        }
        let bytes = w.into_bytes();
        let mut r = BitReader::new(&bytes);
        let mut er = EmulationReader::new();
        for &s in &syms {
            assert_eq!(t.read(&mut er, &mut r).unwrap(), s);
        }
    }

    #[test]
    fn incomplete_table_reports_no_code() {
        // Lengths 1 and 2: the complemented codes are 1 and 01; 00 is no code.
        let t = VlcTable::from_lengths(&[1, 2]);
        let data = [0x00u8];
        let mut r = BitReader::new(&data);
        assert_eq!(
            t.read(&mut EmulationReader::new(), &mut r),
            Err(VlcError::NoCode)
        );
    }
}
