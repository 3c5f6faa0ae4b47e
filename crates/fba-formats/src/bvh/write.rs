//! The BVH writer: the usual layout (tab indentation, one frame per line) with every number
//! printed so that it reads back to the same `f64`, bit for bit.
//!
//! Numbers use Rust's shortest round-trip formatting: `{}` (plain decimal, such as `86.083` or
//! `-0`) for zero and magnitudes in `[1e-5, 1e16)`, and `{:e}` (such as `1.87007e-5`) outside
//! it, so that no number is written with hundreds of digits. Both forms read back exactly with
//! any correctly rounding reader (ours, Python's `float`, C's `strtod`).

use std::fmt::Write as _;
use std::io::{self, Write};

use super::Bvh;

/// Bytes of frame text gathered before [`write_bvh_to`] hands them to the writer.
const CHUNK_BYTES: usize = 64 * 1024;

/// Writes `b` as BVH text.
///
/// The output reads back with [`read_bvh`](super::read_bvh) to data equal to `b`, every number
/// bit-identical, when `b` satisfies the invariants of [`Bvh`] (see [`Bvh::validate`]); data
/// from the reader always does. For data that does not, the output is unspecified (but this
/// does not panic).
pub fn write_bvh(b: &Bvh) -> String {
    let mut out = String::with_capacity(4096 + b.frames.len() * 10);
    write_hierarchy(&mut out, b);
    for row in rows(b) {
        write_row(&mut out, row);
    }
    out
}

/// Writes `b` as BVH text to `w`, the same text as [`write_bvh`], in chunks of about 64 KiB.
pub fn write_bvh_to(mut w: impl Write, b: &Bvh) -> io::Result<()> {
    let mut out = String::with_capacity(CHUNK_BYTES + 4096);
    write_hierarchy(&mut out, b);
    for row in rows(b) {
        write_row(&mut out, row);
        if out.len() >= CHUNK_BYTES {
            w.write_all(out.as_bytes())?;
            out.clear();
        }
    }
    w.write_all(out.as_bytes())?;
    w.flush()
}

/// The whole frames of `b`.
fn rows(b: &Bvh) -> impl Iterator<Item = &[f64]> {
    let n = b.num_frames() * b.num_channels;
    b.frames[..n].chunks_exact(b.num_channels.max(1))
}

/// Appends `v` so that it parses back to the same bits (see the module docs).
fn push_num(out: &mut String, v: f64) {
    let a = v.abs();
    // `fmt::Write` for `String` cannot fail.
    let _ = if v == 0.0 || (1e-5..1e16).contains(&a) {
        write!(out, "{v}")
    } else {
        write!(out, "{v:e}")
    };
}

fn indent(out: &mut String, depth: usize) {
    for _ in 0..depth {
        out.push('\t');
    }
}

fn push_vec3(out: &mut String, v: &[f64; 3]) {
    for x in v {
        out.push(' ');
        push_num(out, *x);
    }
}

fn write_hierarchy(out: &mut String, b: &Bvh) {
    out.push_str("HIERARCHY\n");
    // The joints whose `}` is still to come, outermost first.
    let mut open: Vec<usize> = Vec::new();
    let close = |out: &mut String, open: &mut Vec<usize>| {
        if let Some(j) = open.pop() {
            let depth = open.len();
            if let Some(end) = &b.joints[j].end_site {
                indent(out, depth + 1);
                out.push_str("End Site\n");
                indent(out, depth + 1);
                out.push_str("{\n");
                indent(out, depth + 2);
                out.push_str("OFFSET");
                push_vec3(out, end);
                out.push('\n');
                indent(out, depth + 1);
                out.push_str("}\n");
            }
            indent(out, depth);
            out.push_str("}\n");
        }
    };
    for (i, j) in b.joints.iter().enumerate() {
        while open.last().is_some_and(|&top| Some(top) != j.parent) {
            close(out, &mut open);
        }
        let depth = open.len();
        indent(out, depth);
        out.push_str(if open.is_empty() { "ROOT " } else { "JOINT " });
        out.push_str(&j.name);
        out.push('\n');
        indent(out, depth);
        out.push_str("{\n");
        indent(out, depth + 1);
        out.push_str("OFFSET");
        push_vec3(out, &j.offset);
        out.push('\n');
        indent(out, depth + 1);
        let _ = write!(out, "CHANNELS {}", j.channels.len());
        for c in &j.channels {
            out.push(' ');
            out.push_str(c.name());
        }
        out.push('\n');
        open.push(i);
    }
    while !open.is_empty() {
        close(out, &mut open);
    }
    let _ = write!(out, "MOTION\nFrames: {}\nFrame Time: ", b.num_frames());
    push_num(out, b.frame_time);
    out.push('\n');
}

fn write_row(out: &mut String, row: &[f64]) {
    for (k, v) in row.iter().enumerate() {
        if k > 0 {
            out.push(' ');
        }
        push_num(out, *v);
    }
    out.push('\n');
}
