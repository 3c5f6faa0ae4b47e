//! Fixed-length syntax of the FBA stream: plane header and intra BAP header (both modes).
//!
//! `spec/MPEG4_BODY.md` §3.2 (plane header) and §3.3 (BAP part), with DECISIONS §5 (ranges on
//! every intra plane), §9 (*Range-set markers*, *Frame rate*, *skip_frames*). BAPs only: a plane
//! whose `fba_object_mask` announces FAPs is reported as unsupported.

use crate::error::DecodeError;
use crate::quant::{MAX_BAP_QUANT, MAX_RANGE_V};
use fba_core::bits::{BitReader, BitWriter, EndOfData};
use fba_core::{BapGroup, BapMask, GROUPS, NUM_GROUPS};

/// `fba_object_mask` bit for FAPs (value 1).
pub const PARAMSET_FAP: u32 = 1;
/// `fba_object_mask` bit for BAPs (value 2).
pub const PARAMSET_BAP: u32 = 2;

/// Frame rate as coded: `frame_rate + seconds/16`, times 1000/1001 when `frequency_offset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRate {
    /// Whole frames per second (8 bits).
    pub frame_rate: u8,
    /// Sixteenths of a frame per second (4 bits).
    pub seconds: u8,
    /// The 1000/1001 factor (1 bit).
    pub frequency_offset: bool,
}

impl FrameRate {
    /// Frames per second.
    pub fn fps(&self) -> f64 {
        let f = self.frame_rate as f64 + self.seconds as f64 / 16.0;
        if self.frequency_offset {
            f * 1000.0 / 1001.0
        } else {
            f
        }
    }

    /// The coded rate closest to `fps`, preferring no frequency offset on ties. `None` outside
    /// what 8 + 4 bits can carry (1/16 to 255 15/16 fps).
    pub fn nearest(fps: f64) -> Option<FrameRate> {
        if !fps.is_finite() || fps <= 0.0 {
            return None;
        }
        let mut best: Option<(f64, FrameRate)> = None;
        for offset in [false, true] {
            let base = if offset { fps * 1001.0 / 1000.0 } else { fps };
            let sixteenths = (base * 16.0).round();
            if !(1.0..=(255.0 * 16.0 + 15.0)).contains(&sixteenths) {
                continue;
            }
            let s = sixteenths as u32;
            let r = FrameRate {
                frame_rate: (s / 16) as u8,
                seconds: (s % 16) as u8,
                frequency_offset: offset,
            };
            let err = (r.fps() - fps).abs();
            if best.is_none_or(|(e, _)| err < e - 1e-12) {
                best = Some((err, r));
            }
        }
        best.map(|(_, r)| r)
    }
}

/// Time code (reported, not used to place frames: DECISIONS §9 *Frame rate*).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TimeCode {
    /// Hours (5 bits).
    pub hours: u8,
    /// Minutes (6 bits).
    pub minutes: u8,
    /// Seconds (6 bits).
    pub seconds: u8,
}

/// `fba_object_plane_header()` for a BAP-only plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlaneHeader {
    /// `is_intra`.
    pub is_intra: bool,
    /// `is_frame_rate` and its fields (intra planes only).
    pub frame_rate: Option<FrameRate>,
    /// `is_time_code` and its fields (intra planes only).
    pub time_code: Option<TimeCode>,
    /// Frames skipped before this plane (repeats of the previous frame).
    pub skip_frames: u32,
}

fn end(what: &'static str) -> impl Fn(EndOfData) -> DecodeError {
    move |e| DecodeError::Truncated {
        what,
        bit: e.at_bit,
    }
}

impl PlaneHeader {
    /// Reads a plane header (after any plane start code). `base` is the absolute bit offset of
    /// the reader's data; `max_skip` bounds `skip_frames`.
    pub fn read(
        r: &mut BitReader<'_>,
        base: u64,
        max_skip: u32,
    ) -> Result<PlaneHeader, DecodeError> {
        let at = |r: &BitReader<'_>| base + r.pos();
        let is_intra = r.read_bit().map_err(end("is_intra"))?;
        let mask_at = at(r);
        let paramset = r.read_bits_leq32(2).map_err(end("fba_object_mask"))?;
        if paramset & PARAMSET_FAP != 0 {
            return Err(DecodeError::Unsupported {
                what: "face animation parameters (fba_object_mask with FAPs)",
                bit: mask_at,
            });
        }
        if paramset & PARAMSET_BAP == 0 {
            return Err(DecodeError::malformed_because(
                "fba_object_mask",
                mask_at,
                "no parameter set".into(),
            ));
        }
        let mut h = PlaneHeader {
            is_intra,
            frame_rate: None,
            time_code: None,
            skip_frames: 0,
        };
        if is_intra {
            if r.read_bit().map_err(end("is_frame_rate"))? {
                let fr_at = at(r);
                let frame_rate = r.read_bits_leq32(8).map_err(end("frame_rate"))? as u8;
                let seconds = r.read_bits_leq32(4).map_err(end("seconds"))? as u8;
                let frequency_offset = r.read_bit().map_err(end("frequency_offset"))?;
                if frame_rate == 0 && seconds == 0 {
                    return Err(DecodeError::malformed_because(
                        "frame_rate",
                        fr_at,
                        "0 frames per second".into(),
                    ));
                }
                h.frame_rate = Some(FrameRate {
                    frame_rate,
                    seconds,
                    frequency_offset,
                });
            }
            if r.read_bit().map_err(end("is_time_code"))? {
                let hours = r.read_bits_leq32(5).map_err(end("time_code_hours"))? as u8;
                let minutes = r.read_bits_leq32(6).map_err(end("time_code_minutes"))? as u8;
                let m_at = at(r);
                if !r.read_bit().map_err(end("marker_bit"))? {
                    return Err(DecodeError::malformed("marker_bit", m_at));
                }
                let seconds = r.read_bits_leq32(6).map_err(end("time_code_seconds"))? as u8;
                h.time_code = Some(TimeCode {
                    hours,
                    minutes,
                    seconds,
                });
            }
        }
        if r.read_bit().map_err(end("skip_frames"))? {
            let mut total: u32 = 0;
            loop {
                let v_at = at(r);
                let v = r
                    .read_bits_leq32(4)
                    .map_err(end("number_of_frames_to_skip"))?;
                total += v;
                if total > max_skip {
                    return Err(DecodeError::Limit {
                        what: "skip_frames",
                        bit: v_at,
                    });
                }
                if v != 15 {
                    break;
                }
            }
            h.skip_frames = total;
        }
        Ok(h)
    }

    /// Writes the header.
    pub fn write(&self, w: &mut BitWriter) {
        w.write_bit(self.is_intra);
        w.write_bits(PARAMSET_BAP, 2);
        if self.is_intra {
            match self.frame_rate {
                Some(f) => {
                    w.write_bit(true);
                    w.write_bits(f.frame_rate as u32, 8);
                    w.write_bits(f.seconds as u32, 4);
                    w.write_bit(f.frequency_offset);
                }
                None => w.write_bit(false),
            }
            match self.time_code {
                Some(t) => {
                    w.write_bit(true);
                    w.write_bits(t.hours as u32, 5);
                    w.write_bits(t.minutes as u32, 6);
                    w.write_bit(true);
                    w.write_bits(t.seconds as u32, 6);
                }
                None => w.write_bit(false),
            }
        }
        if self.skip_frames == 0 {
            w.write_bit(false);
        } else {
            w.write_bit(true);
            let mut left = self.skip_frames;
            loop {
                let v = left.min(15);
                w.write_bits(v, 4);
                left -= v;
                if v != 15 {
                    break;
                }
            }
        }
    }
}

/// One range set (`i_max`, `i_min`, `p_max`, `p_min`): a 5-bit `v` per BAP.
pub type RangeSet = [u8; fba_core::NUM_BAPS];

/// The four range sets, in their order in the stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RangeKind {
    /// `is_i_new_max`.
    IntraMax = 0,
    /// `is_i_new_min`.
    IntraMin = 1,
    /// `is_p_new_max`.
    InterMax = 2,
    /// `is_p_new_min`.
    InterMin = 3,
}

/// The intra BAP header (MPEG4_BODY §3.3).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IntraBapHeader {
    /// `bap_quant`, 0..=31.
    pub bap_quant: u8,
    /// The coded BAPs (from the 24 `bap_mask_type`s and mask bits).
    pub mask: BapMask,
    /// `suggested_gender`.
    pub suggested_gender: bool,
    /// `coding_type`: 0 predictive, 1 DCT segments.
    pub coding_type: u8,
    /// The range sets present, as `v` per BAP (masked BAPs only are meaningful), in the order
    /// i_max, i_min, p_max, p_min; `None` when not re-sent.
    pub ranges: [Option<Box<RangeSet>>; 4],
}

/// `bap_mask_type` values (MPEG4_BODY §3.3).
pub mod mask_type {
    /// No BAP of the group is coded.
    pub const NONE: u32 = 0;
    /// A mask bit per member follows.
    pub const SOME: u32 = 1;
    /// Reserved (an error).
    pub const RESERVED: u32 = 2;
    /// Every member is coded.
    pub const ALL: u32 = 3;
}

impl IntraBapHeader {
    /// Reads the header. `base` is the absolute bit offset of the reader's data.
    ///
    /// Reads a group's marker and mask type, its mask bits, and a range set's marker with the
    /// values up to the next marker, each as one field; when such a read runs out of data, the
    /// group or chunk is read again field by field, so that errors name the same element and
    /// bit as reading every field on its own.
    pub fn read(r: &mut BitReader<'_>, base: u64) -> Result<IntraBapHeader, DecodeError> {
        let at = |r: &BitReader<'_>| base + r.pos();
        let bap_quant = r.read_bits_leq32(5).map_err(end("bap_quant"))? as u8;
        let mut mask = BapMask::empty();
        for g in &GROUPS {
            let m_at = at(r);
            let Ok(head) = r.read_bits_leq32(3) else {
                read_group_mask(r, base, g, &mut mask)?;
                continue;
            };
            if head >> 2 == 0 {
                return Err(marker_before_mask_type(g, m_at));
            }
            match head & 3 {
                mask_type::NONE => {}
                mask_type::SOME => {
                    let n = g.members.len() as u32;
                    let Ok(bits) = r.read_bits_leq32(n) else {
                        read_mask_bits(r, g, &mut mask)?;
                        continue;
                    };
                    for (i, &b) in g.members.iter().enumerate() {
                        if bits >> (n - 1 - i as u32) & 1 != 0 {
                            mask.insert(b);
                        }
                    }
                }
                mask_type::ALL => {
                    for &b in g.members {
                        mask.insert(b);
                    }
                }
                _ => return Err(reserved_mask_type(g, m_at + 1)),
            }
        }
        let suggested_gender = r.read_bit().map_err(end("suggested_gender"))?;
        // 0 predictive, 1 segment mode ([`crate::segment`]); the range sets follow in both.
        let coding_type = r.read_bit().map_err(end("coding_type"))? as u8;
        let mut flags = [false; 4];
        for f in &mut flags {
            *f = r.read_bit().map_err(end("is_new_range"))?;
        }
        let mut ranges: [Option<Box<RangeSet>>; 4] = Default::default();
        let chunks = if flags.contains(&true) {
            range_chunks(&mask)
        } else {
            Vec::new()
        };
        for (set, &flag) in ranges.iter_mut().zip(flags.iter()) {
            if !flag {
                continue;
            }
            let mut values = Box::new([0u8; fba_core::NUM_BAPS]);
            for c in &chunks {
                let m_at = at(r);
                let n = 1 + 5 * c.count as u32;
                let Ok(bits) = r.read_bits_leq32(n) else {
                    read_range_chunk(r, base, c, &mut values)?;
                    continue;
                };
                if bits >> (n - 1) == 0 {
                    return Err(marker_in_range_set(c.group, m_at));
                }
                for (i, &slot) in c.slots[..c.count as usize].iter().enumerate() {
                    values[slot as usize] =
                        (bits >> (5 * (c.count as u32 - 1 - i as u32)) & 31) as u8;
                }
            }
            *set = Some(values);
        }
        debug_assert!(bap_quant <= MAX_BAP_QUANT);
        Ok(IntraBapHeader {
            bap_quant,
            mask,
            suggested_gender,
            coding_type,
            ranges,
        })
    }

    /// Writes the header.
    pub fn write(&self, w: &mut BitWriter) {
        w.write_bits(self.bap_quant as u32, 5);
        for g in &GROUPS {
            w.write_bit(true);
            let n = g.members.iter().filter(|&&b| self.mask.contains(b)).count();
            if n == 0 {
                w.write_bits(mask_type::NONE, 2);
            } else if n == g.members.len() {
                w.write_bits(mask_type::ALL, 2);
            } else {
                w.write_bits(mask_type::SOME, 2);
                for &b in g.members {
                    w.write_bit(self.mask.contains(b));
                }
            }
        }
        w.write_bit(self.suggested_gender);
        w.write_bit(self.coding_type == 1);
        for set in &self.ranges {
            w.write_bit(set.is_some());
        }
        for values in self.ranges.iter().flatten() {
            for g in &GROUPS {
                for (j, &b) in g.members.iter().enumerate() {
                    if j % 4 == 0 {
                        w.write_bit(true);
                    }
                    if self.mask.contains(b) {
                        debug_assert!(values[b.slot()] as u32 <= MAX_RANGE_V);
                        w.write_bits(values[b.slot()] as u32, 5);
                    }
                }
            }
        }
    }
}

/// The members of one group between two range-set markers (members 4j .. 4j + 3) that are coded.
struct RangeChunk {
    /// The group's number (for errors).
    group: u8,
    /// Slots of the coded members, in order; `count` of them are used.
    slots: [u16; 4],
    count: u8,
}

/// Every group's chunks of 4 members, each with a marker before it (MPEG4_BODY §3.3, DECISIONS
/// §9 *Range-set markers*), in stream order.
fn range_chunks(mask: &BapMask) -> Vec<RangeChunk> {
    let mut out = Vec::with_capacity(GROUPS.iter().map(|g| g.members.len().div_ceil(4)).sum());
    for g in &GROUPS {
        for members in g.members.chunks(4) {
            let mut c = RangeChunk {
                group: g.number,
                slots: [0; 4],
                count: 0,
            };
            for &b in members.iter().filter(|&&b| mask.contains(b)) {
                c.slots[c.count as usize] = b.slot() as u16;
                c.count += 1;
            }
            out.push(c);
        }
    }
    out
}

fn marker_before_mask_type(g: &BapGroup, bit: u64) -> DecodeError {
    DecodeError::malformed_because(
        "marker_bit",
        bit,
        format!("before bap_mask_type of group {}", g.number),
    )
}

fn reserved_mask_type(g: &BapGroup, bit: u64) -> DecodeError {
    DecodeError::malformed_because(
        "bap_mask_type",
        bit,
        format!("reserved value 2 for group {}", g.number),
    )
}

fn marker_in_range_set(group: u8, bit: u64) -> DecodeError {
    DecodeError::malformed_because("marker_bit", bit, format!("in a range set, group {group}"))
}

/// One group's marker, mask type and mask, field by field (near the end of the data).
fn read_group_mask(
    r: &mut BitReader<'_>,
    base: u64,
    g: &BapGroup,
    mask: &mut BapMask,
) -> Result<(), DecodeError> {
    let m_at = base + r.pos();
    if !r.read_bit().map_err(end("marker_bit"))? {
        return Err(marker_before_mask_type(g, m_at));
    }
    let t_at = base + r.pos();
    match r.read_bits_leq32(2).map_err(end("bap_mask_type"))? {
        mask_type::NONE => Ok(()),
        mask_type::SOME => read_mask_bits(r, g, mask),
        mask_type::ALL => {
            for &b in g.members {
                mask.insert(b);
            }
            Ok(())
        }
        _ => Err(reserved_mask_type(g, t_at)),
    }
}

/// One group's mask bits, bit by bit (near the end of the data).
fn read_mask_bits(
    r: &mut BitReader<'_>,
    g: &BapGroup,
    mask: &mut BapMask,
) -> Result<(), DecodeError> {
    for &b in g.members {
        if r.read_bit().map_err(end("bap_mask"))? {
            mask.insert(b);
        }
    }
    Ok(())
}

/// One range-set chunk, marker and values field by field (near the end of the data).
fn read_range_chunk(
    r: &mut BitReader<'_>,
    base: u64,
    c: &RangeChunk,
    values: &mut RangeSet,
) -> Result<(), DecodeError> {
    let m_at = base + r.pos();
    if !r.read_bit().map_err(end("marker_bit"))? {
        return Err(marker_in_range_set(c.group, m_at));
    }
    for &slot in &c.slots[..c.count as usize] {
        values[slot as usize] = r.read_bits_leq32(5).map_err(end("bap_range"))? as u8;
    }
    Ok(())
}

/// Bits of the fixed part of an intra BAP header with `mask` and all four range sets, for
/// pricing decisions without writing.
pub fn intra_header_bits(mask: &BapMask) -> u64 {
    let mut bits = 5 + 2 + 4;
    let mut markers = 0;
    for g in &GROUPS {
        bits += 3;
        let n = g.members.iter().filter(|&&b| mask.contains(b)).count();
        if n != 0 && n != g.members.len() {
            bits += g.members.len() as u64;
        }
        markers += g.members.len().div_ceil(4) as u64;
    }
    bits + 4 * (markers + 5 * mask.count() as u64)
}

const _: () = assert!(NUM_GROUPS == 24);

#[cfg(test)]
mod tests {
    use super::*;

    /// The field-by-field reader that [`IntraBapHeader::read`] replaced: its reference.
    fn read_field_by_field(
        r: &mut BitReader<'_>,
        base: u64,
    ) -> Result<IntraBapHeader, DecodeError> {
        let at = |r: &BitReader<'_>| base + r.pos();
        let bap_quant = r.read_bits_leq32(5).map_err(end("bap_quant"))? as u8;
        let mut mask = BapMask::empty();
        for g in &GROUPS {
            let m_at = at(r);
            if !r.read_bit().map_err(end("marker_bit"))? {
                return Err(DecodeError::malformed_because(
                    "marker_bit",
                    m_at,
                    format!("before bap_mask_type of group {}", g.number),
                ));
            }
            let t_at = at(r);
            match r.read_bits_leq32(2).map_err(end("bap_mask_type"))? {
                mask_type::NONE => {}
                mask_type::SOME => {
                    for &b in g.members {
                        if r.read_bit().map_err(end("bap_mask"))? {
                            mask.insert(b);
                        }
                    }
                }
                mask_type::ALL => {
                    for &b in g.members {
                        mask.insert(b);
                    }
                }
                _ => {
                    return Err(DecodeError::malformed_because(
                        "bap_mask_type",
                        t_at,
                        format!("reserved value 2 for group {}", g.number),
                    ));
                }
            }
        }
        let suggested_gender = r.read_bit().map_err(end("suggested_gender"))?;
        // 0 predictive, 1 segment mode ([`crate::segment`]); the range sets follow in both.
        let coding_type = r.read_bit().map_err(end("coding_type"))? as u8;
        let mut flags = [false; 4];
        for f in &mut flags {
            *f = r.read_bit().map_err(end("is_new_range"))?;
        }
        let mut ranges: [Option<Box<RangeSet>>; 4] = Default::default();
        for (set, &flag) in ranges.iter_mut().zip(flags.iter()) {
            if !flag {
                continue;
            }
            let mut values = Box::new([0u8; fba_core::NUM_BAPS]);
            for g in &GROUPS {
                for (j, &b) in g.members.iter().enumerate() {
                    if j % 4 == 0 {
                        let m_at = at(r);
                        if !r.read_bit().map_err(end("marker_bit"))? {
                            return Err(DecodeError::malformed_because(
                                "marker_bit",
                                m_at,
                                format!("in a range set, group {}", g.number),
                            ));
                        }
                    }
                    if mask.contains(b) {
                        values[b.slot()] = r.read_bits_leq32(5).map_err(end("bap_range"))? as u8;
                    }
                }
            }
            *set = Some(values);
        }
        debug_assert!(bap_quant <= MAX_BAP_QUANT);
        Ok(IntraBapHeader {
            bap_quant,
            mask,
            suggested_gender,
            coding_type,
            ranges,
        })
    }

    /// A header over `mask` with all four range sets, `v` values from `seed`.
    fn header(mask: BapMask, seed: u64, sets: [bool; 4]) -> IntraBapHeader {
        let mut x = seed | 1;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % 32) as u8
        };
        let mut ranges: [Option<Box<RangeSet>>; 4] = Default::default();
        for (set, &on) in ranges.iter_mut().zip(&sets) {
            if on {
                let mut v = Box::new([0u8; fba_core::NUM_BAPS]);
                for b in mask.iter() {
                    v[b.slot()] = next();
                }
                *set = Some(v);
            }
        }
        IntraBapHeader {
            bap_quant: next(),
            mask,
            suggested_gender: seed % 3 == 0,
            coding_type: (seed % 2) as u8,
            ranges,
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 500, ..Default::default() })]

        #[test]
        fn intra_header_reads_like_field_by_field(
            groups in proptest::collection::vec(0u8..4, NUM_GROUPS),
            some in proptest::collection::vec(proptest::prelude::any::<bool>(), fba_core::NUM_BAPS),
            seed in proptest::prelude::any::<u64>(),
            sets in proptest::prelude::any::<[bool; 4]>(),
            cut in proptest::prelude::any::<proptest::sample::Index>(),
            flip in proptest::option::of(proptest::prelude::any::<proptest::sample::Index>()),
            start in 0u64..9,
        ) {
            // Groups coded not at all, in part, fully (0 and 3 also stand for reserved type 2).
            let mut mask = BapMask::empty();
            for (g, &kind) in GROUPS.iter().zip(&groups) {
                for &b in g.members {
                    if kind == 3 || (kind == 1 && some[b.slot()]) {
                        mask.insert(b);
                    }
                }
            }
            let h = header(mask, seed, sets);
            let mut w = BitWriter::new();
            for _ in 0..start {
                w.write_bit(true);
            }
            h.write(&mut w);
            let bits = w.bit_pos();
            let mut bytes = w.into_bytes();
            // Every outcome: whole, cut short, one bit flipped (markers, reserved types, …).
            if let Some(f) = flip {
                let i = start + f.index((bits - start) as usize) as u64;
                bytes[(i / 8) as usize] ^= 0x80 >> (i % 8);
            }
            let keep = cut.index(bytes.len() + 1);
            let data = &bytes[..keep.max(bytes.len() * (groups[0] as usize % 2))];
            let (mut r1, mut r2) = (BitReader::new(data), BitReader::new(data));
            r1.seek(start);
            r2.seek(start);
            let a = IntraBapHeader::read(&mut r1, 1000).map_err(|e| format!("{e:?}"));
            let b = read_field_by_field(&mut r2, 1000).map_err(|e| format!("{e:?}"));
            proptest::prop_assert_eq!(&a, &b);
            if a.is_ok() {
                proptest::prop_assert_eq!(r1.pos(), r2.pos());
            }
            if flip.is_none() && data.len() == bytes.len() {
                proptest::prop_assert_eq!(a.unwrap(), h);
            }
        }
    }

    #[test]
    fn frame_rates() {
        let r = FrameRate::nearest(25.0).unwrap();
        assert_eq!(
            r,
            FrameRate {
                frame_rate: 25,
                seconds: 0,
                frequency_offset: false
            }
        );
        let r = FrameRate::nearest(30000.0 / 1001.0).unwrap();
        assert_eq!(
            r,
            FrameRate {
                frame_rate: 30,
                seconds: 0,
                frequency_offset: true
            }
        );
        let r = FrameRate::nearest(12.5).unwrap();
        assert_eq!(
            r,
            FrameRate {
                frame_rate: 12,
                seconds: 8,
                frequency_offset: false
            }
        );
        assert!(FrameRate::nearest(0.0).is_none());
        assert!(FrameRate::nearest(1000.0).is_none());
    }

    #[test]
    fn header_round_trip() {
        for skip in [0u32, 1, 14, 15, 16, 30, 31, 100] {
            let h = PlaneHeader {
                is_intra: skip % 2 == 0,
                frame_rate: (skip % 2 == 0).then_some(FrameRate {
                    frame_rate: 30,
                    seconds: 3,
                    frequency_offset: true,
                }),
                time_code: (skip == 30).then_some(TimeCode {
                    hours: 1,
                    minutes: 2,
                    seconds: 3,
                }),
                skip_frames: skip,
            };
            let mut w = BitWriter::new();
            h.write(&mut w);
            let bytes = w.into_bytes();
            let mut r = BitReader::new(&bytes);
            assert_eq!(PlaneHeader::read(&mut r, 0, 1000).unwrap(), h);
        }
    }
}
