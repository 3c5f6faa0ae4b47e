//! Re-derives the code tables of segment mode (`src/segment/code_lengths.rs`) from coefficient
//! statistics, and checks them on clips that took no part in the design.
//!
//! Design set: the 19 `dataset-1_*` Bandai Namco clips of `../shared/data/bvh/bandai_namco`
//! (30 fps, full body). Check set: the 8 `dataset-2_*` clips and the 6 ManipNet hand takes
//! (120 fps). Each clip is retargeted onto H-Anim (`bvh_to_bap`), cut into segments with one
//! intra segment per second, and quantised at bap_quant 1, 2, 3, 4, 6, 8, 12, 16, 20, 24, 31;
//! the symbols of every block are counted (the symbols do not depend on the tables). Each table
//! is then a Huffman code over the counts plus one (so that every symbol the syntax allows has a
//! code), limited to 24 bits by halving the counts until it fits.
//!
//! ```sh
//! cargo run -p fba-codec --release --example segment_tables            # statistics only
//! cargo run -p fba-codec --release --example segment_tables -- --write # and rewrite the tables
//! ```

use fba_codec::segment::block::{
    AC_SYMBOLS, ACS, DC_SYMBOLS, END_OF_SEGMENT, ac_symbol, dc_symbol,
};
use fba_codec::segment::{SEG_LENGTH, Steps, quantise_segment, tables};
use fba_core::frame::hold_absent;
use fba_core::{BapFrame, GROUPS};
use fba_formats::read_bvh_from;
use fba_formats::retarget::{RetargetOptions, Side, bvh_to_bap};
use std::collections::BinaryHeap;
use std::path::{Path, PathBuf};

const QUANTS: [u8; 11] = [1, 2, 3, 4, 6, 8, 12, 16, 20, 24, 31];
const MAX_LEN: u8 = 24;

#[derive(Clone)]
struct Counts {
    dc_intra: Vec<u64>,
    dc_inter: Vec<u64>,
    ac: Vec<u64>,
}

impl Counts {
    fn new() -> Counts {
        Counts {
            dc_intra: vec![0; DC_SYMBOLS],
            dc_inter: vec![0; DC_SYMBOLS],
            ac: vec![0; AC_SYMBOLS],
        }
    }
}

fn clips(dir: &Path, prefix: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.retain(|p| {
        let n = p.file_name().unwrap().to_string_lossy().into_owned();
        n.starts_with(prefix) && n.ends_with(".bvh") && !n.contains("_object_")
    });
    v.sort();
    v
}

fn motion(path: &Path) -> (Vec<BapFrame>, f64) {
    let f = std::fs::File::open(path).expect("open clip");
    let src = read_bvh_from(std::io::BufReader::new(f)).expect("read BVH");
    let name = path.to_string_lossy().to_ascii_lowercase();
    let opts = RetargetOptions {
        side: if name.contains("right") {
            Side::Right
        } else {
            Side::Left
        },
        ..Default::default()
    };
    let r = bvh_to_bap(&src, &opts).expect("retarget");
    (hold_absent(&r.frames), r.fps)
}

/// Counts the symbols of `frames` coded at `q` with one intra segment per second.
fn count(frames: &[BapFrame], fps: f64, q: u8, c: &mut Counts) {
    let Some(last) = frames.last() else { return };
    let mask = *last.mask();
    let period = ((fps.ceil() / SEG_LENGTH as f64).ceil() as usize).max(1);
    let ids: Vec<_> = GROUPS.iter().flat_map(|g| mask.in_group(g)).collect();
    let mut prev = vec![0i64; ids.len()];
    for (s, seg) in frames.chunks(SEG_LENGTH).enumerate() {
        let intra = s % period == 0;
        for (i, &id) in ids.iter().enumerate() {
            let hold = seg[seg.len() - 1].value_or_default(id) as f64;
            let x =
                std::array::from_fn(|n| seg.get(n).map_or(hold, |f| f.value_or_default(id) as f64));
            let (dc, ac, _) = quantise_segment(&x, Steps::of(id, q));
            let coded = if intra { dc } else { dc - prev[i] };
            prev[i] = dc;
            count_block(coded, &ac, intra, c);
        }
    }
}

fn count_block(dc: i64, ac: &[i64; ACS], intra: bool, c: &mut Counts) {
    let last = ac.iter().rposition(|&v| v != 0);
    let t = if intra {
        &mut c.dc_intra
    } else {
        &mut c.dc_inter
    };
    t[dc_symbol(dc, last.is_some())] += 1;
    let Some(last) = last else { return };
    let mut run = 0;
    for &v in &ac[..=last] {
        if v == 0 {
            run += 1;
        } else {
            c.ac[ac_symbol(run, v)] += 1;
            run = 0;
        }
    }
    if last + 1 < ACS {
        c.ac[END_OF_SEGMENT] += 1;
    }
}

/// Huffman code lengths over `counts + 1`, at most [`MAX_LEN`] bits.
fn huffman(counts: &[u64]) -> Vec<u8> {
    let mut w: Vec<u64> = counts.iter().map(|&c| c + 1).collect();
    loop {
        let lens = huffman_lengths(&w);
        if lens.iter().all(|&l| l <= MAX_LEN) {
            return lens;
        }
        for x in &mut w {
            *x = *x / 2 + 1;
        }
    }
}

fn huffman_lengths(w: &[u64]) -> Vec<u8> {
    // Nodes: leaves 0..n, then internal nodes; parent links give the depths. Ties break on the
    // node number, so the result is deterministic.
    let n = w.len();
    let mut parent = vec![usize::MAX; 2 * n];
    let mut heap: BinaryHeap<std::cmp::Reverse<(u64, usize)>> = w
        .iter()
        .enumerate()
        .map(|(i, &x)| std::cmp::Reverse((x, i)))
        .collect();
    let mut next = n;
    while heap.len() > 1 {
        let std::cmp::Reverse((a, i)) = heap.pop().unwrap();
        let std::cmp::Reverse((b, j)) = heap.pop().unwrap();
        parent[i] = next;
        parent[j] = next;
        heap.push(std::cmp::Reverse((a + b, next)));
        next += 1;
    }
    (0..n)
        .map(|i| {
            let (mut d, mut k) = (0u8, i);
            while parent[k] != usize::MAX {
                d += 1;
                k = parent[k];
            }
            d.max(1)
        })
        .collect()
}

/// Bits of the symbols (codes only, no sign or mantissa bits) with the given lengths, and the
/// empirical entropy (the best any code could do on these counts).
fn cost(counts: &[u64], lens: impl Fn(usize) -> u32) -> (f64, f64) {
    let total: u64 = counts.iter().sum();
    let bits: f64 = counts
        .iter()
        .enumerate()
        .map(|(s, &c)| c as f64 * lens(s) as f64)
        .sum();
    let h: f64 = counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| -(c as f64) * (c as f64 / total as f64).log2())
        .sum();
    (bits, h)
}

fn fmt(name: &str, v: &[u8]) -> String {
    let mut s = format!(
        "/// Code length per symbol.\npub const {name}: [u8; {}] = [\n",
        v.len()
    );
    for row in v.chunks(24) {
        let items: Vec<String> = row.iter().map(|x| x.to_string()).collect();
        s += &format!("    {},\n", items.join(", "));
    }
    s + "];\n"
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh");
    let bn = root.join("bandai_namco");
    let design = clips(&bn, "dataset-1_");
    let mut check = clips(&bn, "dataset-2_");
    check.extend(clips(&root.join("manipnet_hands"), ""));
    if design.is_empty() {
        eprintln!("skipped: no clips under {}", root.display());
        return;
    }
    let stats = |set: &[PathBuf]| {
        let mut c = Counts::new();
        for p in set {
            let (frames, fps) = motion(p);
            for q in QUANTS {
                count(&frames, fps, q, &mut c);
            }
        }
        c
    };
    let d = stats(&design);
    let k = stats(&check);
    let new = [huffman(&d.dc_intra), huffman(&d.dc_inter), huffman(&d.ac)];
    println!("design clips: {}", design.len());
    for p in &design {
        println!("  {}", p.file_name().unwrap().to_string_lossy());
    }
    println!("check clips: {}", check.len());
    for p in &check {
        println!("  {}", p.file_name().unwrap().to_string_lossy());
    }
    println!("\ntable        set     symbols   bits(new)  bits(in source)  entropy   new/entropy");
    let fixed = [tables::dc_intra(), tables::dc_inter(), tables::ac()];
    for (i, name) in ["dc_intra", "dc_inter", "ac"].iter().enumerate() {
        for (set, c) in [("design", &d), ("check", &k)] {
            let counts = [&c.dc_intra, &c.dc_inter, &c.ac][i];
            let (bits, h) = cost(counts, |s| new[i][s] as u32);
            let (now, _) = cost(counts, |s| fixed[i].len(s));
            let n: u64 = counts.iter().sum();
            println!(
                "{name:<12} {set:<7} {n:>9} {bits:>11.0} {now:>16.0} {h:>9.0}   {:.4}",
                bits / h.max(1.0)
            );
        }
    }
    if std::env::args().any(|a| a == "--write") {
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/segment/code_lengths.rs");
        let mut s = String::from(
            "//! The code lengths of segment mode's three VLC tables, generated by\n\
             //! `cargo run -p fba-codec --release --example segment_tables -- --write` from the\n\
             //! coefficient statistics of the 19 `dataset-1_*` Bandai Namco clips at bap_quant 1 to\n\
             //! 31 (BENCHMARKS.md *Segment mode*). Do not edit by hand: re-run the generator.\n\n",
        );
        s += &fmt("DC_INTRA_LENGTHS", &new[0]);
        s += &fmt("DC_INTER_LENGTHS", &new[1]);
        s += &fmt("AC_LENGTHS", &new[2]);
        std::fs::write(&out, s).expect("write tables");
        println!("\nwrote {}", out.display());
    }
}
