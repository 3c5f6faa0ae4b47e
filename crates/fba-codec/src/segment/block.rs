//! One BAP's coefficient block in a segment: the DC symbol, then the ACs as (zero run, size)
//! symbols up to the end-of-segment symbol (DECISIONS §7; every field in `docs/COMPLIANCE.md`
//! *Segment mode*).
//!
//! ```text
//! dc_symbol            VLC (DC_INTRA or DC_INTER)  2·dc_size + has_ac, dc_size 0..=35
//! if dc_size > 0:
//!     dc_sign          1   1 = negative
//!     dc_mantissa      dc_size − 1 bits: |dc| without its leading 1
//! if has_ac:
//!     repeat:
//!         ac_symbol    VLC (AC)  0 = end_of_segment, else 1 + 35·run + (size − 1),
//!                                run 0..=14 zeros before the coefficient, size 1..=35
//!         if not end_of_segment:
//!             ac_sign 1, ac_mantissa size − 1 bits
//!     until end_of_segment, or the coefficient just read is AC 15 (then no end_of_segment)
//! ```
//!
//! `dc` is the DC level of an intra segment, or the difference of the DC level to the previous
//! segment's for an inter segment. `has_ac = 1` promises at least one non-zero AC, so an
//! end_of_segment never follows directly.

use super::vlc::{VlcError, VlcTable};
use fba_core::bits::{BitReader, BitSink, EmulationGuard, EmulationReader, EndOfData};

/// Largest size category: levels are below 2^35 in magnitude.
pub const MAX_SIZE: u32 = 35;
/// Number of DC symbols.
pub const DC_SYMBOLS: usize = 2 * (MAX_SIZE as usize + 1);
/// Number of AC symbols: end_of_segment, then 15 runs × 35 sizes.
pub const AC_SYMBOLS: usize = 1 + 15 * MAX_SIZE as usize;
/// The end_of_segment symbol.
pub const END_OF_SEGMENT: usize = 0;
/// Largest level magnitude: `2^35 − 1`.
pub const MAX_LEVEL: i64 = (1 << MAX_SIZE) - 1;
/// ACs per block.
pub const ACS: usize = super::dct::N - 1;

/// One block's levels: the DC value (level, or difference for inter segments) and the ACs.
pub type Block = (i64, [i64; ACS]);

/// Size category: bits of |v| (0 for 0).
#[inline]
pub fn size_of(v: i64) -> u32 {
    64 - v.unsigned_abs().leading_zeros()
}

/// The DC symbol of a block.
#[inline]
pub fn dc_symbol(dc: i64, has_ac: bool) -> usize {
    2 * size_of(dc) as usize + has_ac as usize
}

/// The AC symbol of a coefficient after `run` zeros.
#[inline]
pub fn ac_symbol(run: usize, level: i64) -> usize {
    1 + MAX_SIZE as usize * run + (size_of(level) as usize - 1)
}

/// Why a block could not be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockError {
    /// The data ended.
    End(EndOfData),
    /// A malformed element (name) at the bit position where it starts.
    Malformed(&'static str, u64),
}

impl From<EndOfData> for BlockError {
    fn from(e: EndOfData) -> Self {
        BlockError::End(e)
    }
}

fn put_magnitude<S: BitSink + ?Sized>(g: &mut EmulationGuard, s: &mut S, v: i64) {
    let size = size_of(v);
    g.put_bits(s, (v < 0) as u32, 1);
    let m = v.unsigned_abs() & ((1u64 << (size - 1)) - 1);
    let n = size - 1;
    if n > 32 {
        g.put_bits(s, (m >> 32) as u32, n - 32);
        g.put_bits(s, m as u32, 32);
    } else if n > 0 {
        g.put_bits(s, m as u32, n);
    }
}

fn read_magnitude(
    er: &mut EmulationReader,
    r: &mut BitReader<'_>,
    size: u32,
) -> Result<i64, EndOfData> {
    let negative = er.read_bits(r, 1)? == 1;
    let n = size - 1;
    let m = if n > 32 {
        let hi = er.read_bits(r, n - 32)? as u64;
        (hi << 32) | er.read_bits(r, 32)? as u64
    } else if n > 0 {
        er.read_bits(r, n)? as u64
    } else {
        0
    };
    let v = ((1u64 << n) | m) as i64;
    Ok(if negative { -v } else { v })
}

/// Writes one block. Every level must be within ±[`MAX_LEVEL`].
pub fn write_block<S: BitSink + ?Sized>(
    g: &mut EmulationGuard,
    s: &mut S,
    dc_table: &VlcTable,
    ac_table: &VlcTable,
    dc: i64,
    ac: &[i64; ACS],
) {
    let last = ac.iter().rposition(|&v| v != 0);
    dc_table.write(g, s, dc_symbol(dc, last.is_some()));
    if dc != 0 {
        put_magnitude(g, s, dc);
    }
    let Some(last) = last else { return };
    let mut run = 0;
    for &v in ac.iter().take(last + 1) {
        if v == 0 {
            run += 1;
            continue;
        }
        ac_table.write(g, s, ac_symbol(run, v));
        put_magnitude(g, s, v);
        run = 0;
    }
    if last + 1 < ACS {
        ac_table.write(g, s, END_OF_SEGMENT);
    }
}

/// Bits of one block, for pricing.
pub fn block_bits(dc_table: &VlcTable, ac_table: &VlcTable, dc: i64, ac: &[i64; ACS]) -> u64 {
    let mut c = fba_core::bits::BitCounter::new();
    write_block(
        &mut EmulationGuard::new(),
        &mut c,
        dc_table,
        ac_table,
        dc,
        ac,
    );
    c.bit_len()
}

/// Reads one block: the DC value (level or difference) and the AC levels. `base` is the
/// absolute bit offset of `r`'s data (for errors).
pub fn read_block(
    er: &mut EmulationReader,
    r: &mut BitReader<'_>,
    base: u64,
    dc_table: &VlcTable,
    ac_table: &VlcTable,
) -> Result<(i64, [i64; ACS]), BlockError> {
    let at = base + r.pos();
    let sym = dc_table
        .read(er, r)
        .map_err(|e| vlc_err(e, "dc_symbol", at))?;
    let (size, has_ac) = ((sym / 2) as u32, sym % 2 == 1);
    let dc = if size > 0 {
        read_magnitude(er, r, size)?
    } else {
        0
    };
    let mut ac = [0i64; ACS];
    if !has_ac {
        return Ok((dc, ac));
    }
    let mut pos = 0usize;
    let mut first = true;
    loop {
        let at = base + r.pos();
        let sym = ac_table
            .read(er, r)
            .map_err(|e| vlc_err(e, "ac_symbol", at))?;
        if sym == END_OF_SEGMENT {
            if first {
                return Err(BlockError::Malformed("end_of_segment", at));
            }
            return Ok((dc, ac));
        }
        let run = (sym - 1) / MAX_SIZE as usize;
        let size = ((sym - 1) % MAX_SIZE as usize) as u32 + 1;
        pos += run;
        if pos >= ACS {
            return Err(BlockError::Malformed("ac_symbol", at));
        }
        ac[pos] = read_magnitude(er, r, size)?;
        pos += 1;
        first = false;
        if pos == ACS {
            return Ok((dc, ac));
        }
    }
}

fn vlc_err(e: VlcError, what: &'static str, at: u64) -> BlockError {
    match e {
        VlcError::End(e) => BlockError::End(e),
        VlcError::NoCode => BlockError::Malformed(what, at),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fba_core::bits::BitWriter;
    use proptest::prelude::*;

    fn tables() -> (&'static VlcTable, &'static VlcTable) {
        (super::super::tables::dc_inter(), super::super::tables::ac())
    }

    fn level() -> impl Strategy<Value = i64> {
        prop_oneof![
            3 => Just(0i64),
            3 => -40i64..40,
            1 => -MAX_LEVEL..=MAX_LEVEL,
        ]
    }

    proptest! {
        #[test]
        fn blocks_round_trip(dc in level(), ac in proptest::array::uniform15(level()), pre in 0u64..9) {
            let (d, a) = tables();
            let mut w = BitWriter::new();
            for _ in 0..pre { w.write_bit(true); }
            let mut g = EmulationGuard::new();
            write_block(&mut g, &mut w, d, a, dc, &ac);
            let bits = w.bit_pos() - pre;
            prop_assert_eq!(bits, block_bits(d, a, dc, &ac));
            let bytes = w.into_bytes();
            let mut r = BitReader::new(&bytes);
            r.seek(pre);
            let mut er = EmulationReader::new();
            let got = read_block(&mut er, &mut r, 0, d, a).unwrap();
            prop_assert_eq!(got, (dc, ac));
            prop_assert_eq!(r.pos(), pre + bits);
        }
    }

    #[test]
    fn sizes() {
        assert_eq!(size_of(0), 0);
        assert_eq!(size_of(1), 1);
        assert_eq!(size_of(-1), 1);
        assert_eq!(size_of(2), 2);
        assert_eq!(size_of(MAX_LEVEL), MAX_SIZE);
        assert_eq!(ac_symbol(14, MAX_LEVEL), AC_SYMBOLS - 1);
        assert_eq!(dc_symbol(-MAX_LEVEL, true), DC_SYMBOLS - 1);
    }
}
