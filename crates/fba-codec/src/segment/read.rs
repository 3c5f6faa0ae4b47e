//! Reading segment data (the decoder's half of [`super::write_segment_data`]): the segment
//! length and one block per coded BAP, with every count and magnitude checked before use
//! (STYLE §2), and the reconstruction of the frames.

use super::block::{ACS, BlockError, read_block};
use super::{SEG_LENGTH, Steps, dct, tables};
use crate::error::DecodeError;
use fba_core::BapId;
use fba_core::bits::{BitReader, EmulationReader, EndOfData};

/// Decoding state of one coded BAP in segment mode.
#[derive(Clone, Debug)]
pub(crate) struct SegBap {
    pub id: BapId,
    pub steps: Steps,
    /// The DC level of the previous segment (the inter prediction, DECISIONS §7).
    pub dc_level: i64,
}

/// A decoded segment: its length and, per coded BAP, the new DC level and the 16 values
/// (before any placement offset).
pub(crate) struct DecodedSegment {
    pub len: usize,
    pub dc_levels: Vec<i64>,
    pub values: Vec<[i64; SEG_LENGTH]>,
}

fn end(e: EndOfData, base: u64) -> DecodeError {
    DecodeError::Truncated {
        what: "segment data",
        bit: base + e.at_bit,
    }
}

/// Reads the segment data of one plane for `baps` (in coding order) and reconstructs it. On
/// error nothing is changed (the caller commits the result).
pub(crate) fn read_segment(
    r: &mut BitReader<'_>,
    base: u64,
    intra: bool,
    baps: &[SegBap],
) -> Result<DecodedSegment, DecodeError> {
    let mut er = EmulationReader::new();
    let m_at = base + r.pos();
    if er.read_bits(r, 1).map_err(|e| end(e, base))? != 1 {
        return Err(DecodeError::malformed_because(
            "segment_marker",
            m_at,
            "must be 1".into(),
        ));
    }
    let short = er.read_bits(r, 1).map_err(|e| end(e, base))? == 1;
    let len = if short {
        let l_at = base + r.pos();
        let v = er.read_bits(r, 4).map_err(|e| end(e, base))? as usize;
        if v == SEG_LENGTH - 1 {
            return Err(DecodeError::malformed_because(
                "segment_length_minus1",
                l_at,
                "15 (a full segment is sent with is_short_segment 0)".into(),
            ));
        }
        v + 1
    } else {
        SEG_LENGTH
    };
    let dc_table = if intra {
        tables::dc_intra()
    } else {
        tables::dc_inter()
    };
    let mut dc_levels = Vec::with_capacity(baps.len());
    let mut values = Vec::with_capacity(baps.len());
    for b in baps {
        let at = base + r.pos();
        let (dc, ac) =
            read_block(&mut er, r, base, dc_table, tables::ac()).map_err(|e| match e {
                BlockError::End(e) => end(e, base),
                BlockError::Malformed(what, bit) => DecodeError::malformed_because(
                    what,
                    bit,
                    format!("no such code in the block of {}", b.id),
                ),
            })?;
        let dc_level = if intra { dc } else { b.dc_level + dc };
        let mut c = [0i64; SEG_LENGTH];
        c[0] = dc_level.saturating_mul(b.steps.dc);
        for (ck, &a) in c[1..].iter_mut().zip(&ac) {
            *ck = a.saturating_mul(b.steps.ac);
        }
        if c.iter().any(|v| v.abs() > dct::MAX_COEF_ABS) {
            return Err(DecodeError::malformed_because(
                "segment block",
                at,
                format!("a coefficient of {} beyond ±2^34", b.id),
            ));
        }
        dc_levels.push(dc_level);
        values.push(dct::inverse(&c));
    }
    let end_pos = er.finish(r, 0);
    if let Some(p) = end_pos.stuffing_violation_at {
        return Err(DecodeError::malformed_because(
            "segment data",
            base + p,
            "0 where a stuffing 1 must follow 22 zeros".into(),
        ));
    }
    debug_assert!(values.len() == baps.len() && ACS == SEG_LENGTH - 1);
    Ok(DecodedSegment {
        len,
        dc_levels,
        values,
    })
}
