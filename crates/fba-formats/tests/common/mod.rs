//! Shared helpers: where the sample and vector files live, and frame comparisons.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};

use fba_core::BapFrame;

/// `/work/shared/data/bap`, relative to this crate.
pub fn samples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bap")
}

/// `/work/shared/spec/vectors`, relative to this crate.
pub fn vectors_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/spec/vectors")
}

/// The files in `dir` whose names end in `suffix`, sorted; `None` (with the reason on stderr)
/// when the directory is absent.
pub fn files(dir: &Path, suffix: &str) -> Option<Vec<PathBuf>> {
    let rd = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) => {
            eprintln!("skipping: cannot read {}: {e}", dir.display());
            return None;
        }
    };
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(suffix))
        })
        .collect();
    v.sort();
    Some(v)
}

/// Whether two frame lists agree in frame numbers, masks and values.
pub fn same_frames(a: &[BapFrame], b: &[BapFrame]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.number == y.number && x.mask() == y.mask() && x.iter().eq(y.iter()))
}
