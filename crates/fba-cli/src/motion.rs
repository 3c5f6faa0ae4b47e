//! Reading and writing motion by file extension: `.bap`, `.bvh`, `.fba`, and the body
//! definition (`.bdp.json`) that travels with a motion retargeted from BVH.

use anyhow::{Context, Result, bail};
use fba_body::bdp::Bdp;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_codec::Decoder;
use fba_core::{BapFrame, BapId};
use fba_formats::retarget::{RetargetOptions, RetargetReport, Side, bap_to_bvh, bvh_to_bap};
use fba_formats::{BapFile, WriteOptions, read_bap_from, read_bvh_from, write_bap, write_bvh_to};
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Centimetres: the unit of BVH written for a body that does not say.
pub const DEFAULT_BVH_UNIT_M: f64 = 0.01;

/// How to read BVH.
#[derive(Clone, Debug, Default)]
pub struct BvhInput {
    /// `--map FILE`.
    pub map: Option<PathBuf>,
    /// `--scale M`: metres per BVH unit.
    pub scale: Option<f64>,
    /// `--side`: which hand a side-less hand rig is (else guessed from the file name).
    pub side: Option<Side>,
}

/// A motion read from a file.
pub struct Motion {
    /// Frames (integers), as the file or the retargeting gives them.
    pub frames: Vec<BapFrame>,
    /// Frames per second.
    pub fps: f64,
    /// The body, when the input defines one (BVH) or one was found beside it.
    pub bdp: Option<Bdp>,
    /// The H-Anim joints that carry the source's joints (BVH), for error measurement.
    pub mapped_joints: Option<Vec<usize>>,
    /// What the retargeting did (BVH).
    pub retarget: Option<RetargetReport>,
}

impl Motion {
    /// The skeleton errors are measured on: the motion's body, else the default body.
    pub fn skeleton(&self) -> Skeleton {
        self.bdp.as_ref().map(|b| b.skeleton()).unwrap_or_default()
    }

    /// Joint level choice for this motion: how each BAP moves the measured joints' virtual
    /// vertices on its body (`EncoderConfig::sensitivity`).
    pub fn sensitivity(&self) -> fba_codec::SensitivityRef {
        let reference = fba_core::frame::hold_absent(&self.frames);
        fba_codec::SensitivityRef(std::sync::Arc::new(
            fba_body::metric::VertexSensitivity::new(
                self.skeleton(),
                self.measured_joints(&reference),
            ),
        ))
    }

    /// The joints errors are measured at: the mapped joints (BVH), else those the animated
    /// BAPs drive (`reference` is the held input).
    pub fn measured_joints(&self, reference: &[BapFrame]) -> Vec<usize> {
        self.mapped_joints.clone().unwrap_or_else(|| {
            fba_body::metric::measured_joints(
                reference
                    .last()
                    .map(|f| f.mask())
                    .unwrap_or(&fba_core::BapMask::empty()),
            )
        })
    }
}

fn ext(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// `walk.fba` → `walk.bdp.json`.
pub fn bdp_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "body".into());
    path.with_file_name(format!("{stem}.bdp.json"))
}

/// Reads a BDP file.
pub fn read_bdp(path: &Path) -> Result<Bdp> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    Bdp::from_json(&text).with_context(|| path.display().to_string())
}

/// Writes a BDP file.
pub fn write_bdp(path: &Path, bdp: &Bdp) -> Result<()> {
    std::fs::write(path, bdp.to_json()).with_context(|| format!("{}: cannot write", path.display()))
}

/// The body to use for `input`: `--bdp FILE`, else `INPUT.bdp.json` beside it when present.
pub fn find_bdp(input: &Path, explicit: Option<&Path>) -> Result<Option<Bdp>> {
    if let Some(p) = explicit {
        return read_bdp(p).map(Some);
    }
    let beside = bdp_path(input);
    if beside.exists() {
        read_bdp(&beside).map(Some)
    } else {
        Ok(None)
    }
}

/// Reads `.bap`, `.bvh` or `.fba`.
pub fn read_motion(path: &Path, bvh: &BvhInput) -> Result<Motion> {
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let open = || File::open(path).with_context(|| format!("{}: cannot open", path.display()));
    match ext(path).as_str() {
        // .fap reaches the text reader, which says face animation is not supported yet.
        "bap" | "fap" => {
            let f: BapFile = read_bap_from(BufReader::new(open()?))
                .with_context(|| path.display().to_string())?;
            for w in &f.warnings {
                eprintln!("fba: warning: {}: {w}", path.display());
            }
            Ok(Motion {
                frames: f.frames,
                fps: f.frame_rate,
                bdp: None,
                mapped_joints: None,
                retarget: None,
            })
        }
        "bvh" => {
            let src = read_bvh_from(BufReader::new(open()?))
                .with_context(|| path.display().to_string())?;
            let lower = name.to_ascii_lowercase();
            let side = bvh.side.unwrap_or(if lower.contains("right") {
                Side::Right
            } else {
                Side::Left
            });
            let map_file = match &bvh.map {
                Some(p) => Some(
                    std::fs::read_to_string(p)
                        .with_context(|| format!("{}: cannot read", p.display()))?,
                ),
                None => None,
            };
            let opts = RetargetOptions {
                scale: bvh.scale,
                side,
                map_file,
            };
            let r = bvh_to_bap(&src, &opts).with_context(|| path.display().to_string())?;
            let mapped = r
                .report
                .mapped
                .iter()
                .filter_map(|(_, h)| joint_index(h))
                .collect();
            Ok(Motion {
                frames: r.frames,
                fps: r.fps,
                bdp: Some(r.bdp),
                mapped_joints: Some(mapped),
                retarget: Some(r.report),
            })
        }
        "fba" => {
            let mut dec = Decoder::new(BufReader::new(open()?));
            let mut frames = Vec::new();
            while let Some(f) = dec
                .next_frame()
                .with_context(|| path.display().to_string())?
            {
                frames.push(f);
            }
            let fps = match dec.core().frame_rate() {
                Some(r) => r.fps(),
                None => {
                    eprintln!(
                        "fba: warning: {}: the stream sends no frame rate; using {} fps",
                        path.display(),
                        fba_codec::DEFAULT_FRAME_RATE
                    );
                    fba_codec::DEFAULT_FRAME_RATE
                }
            };
            Ok(Motion {
                frames,
                fps,
                bdp: find_bdp(path, None)?,
                mapped_joints: None,
                retarget: None,
            })
        }
        other => bail!(
            "{}: unknown input type {other:?} (expected .bap, .bvh or .fba)",
            path.display()
        ),
    }
}

fn create(path: &Path) -> Result<BufWriter<File>> {
    Ok(BufWriter::new(File::create(path).with_context(|| {
        format!("{}: cannot create", path.display())
    })?))
}

/// Writes frames as `.bap`, `.bvh` or `.glb` (on `bdp`'s body, or the default body).
pub fn write_motion(
    path: &Path,
    frames: Vec<BapFrame>,
    fps: f64,
    bdp: Option<&Bdp>,
    greta: bool,
) -> Result<()> {
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fba".into());
    match ext(path).as_str() {
        "bap" => {
            let text = write_bap(
                &BapFile::new(name, fps, frames),
                &WriteOptions {
                    greta,
                    version: None,
                },
            )
            .with_context(|| path.display().to_string())?;
            let mut w = create(path)?;
            w.write_all(text.as_bytes())
                .and_then(|_| w.flush())
                .with_context(|| format!("{}: cannot write", path.display()))
        }
        "bvh" => {
            let skel = bdp.map(Bdp::skeleton).unwrap_or_else(Skeleton::hanim);
            let unit = bdp
                .and_then(|b| b.source_unit_m)
                .unwrap_or(DEFAULT_BVH_UNIT_M);
            let values: Vec<_> = frames
                .iter()
                .map(|f| move |b: BapId| f.value_or_default(b) as f64)
                .collect();
            let out = bap_to_bvh(&values, &skel, fps, unit);
            let mut w = create(path)?;
            write_bvh_to(&mut w, &out)
                .and_then(|_| w.flush())
                .with_context(|| format!("{}: cannot write", path.display()))
        }
        "glb" => write_glb(path, &frames, fps, bdp),
        other => bail!(
            "{}: unknown output type {other:?} (expected .bap, .bvh or .glb)",
            path.display()
        ),
    }
}

/// The body to draw: the BDP's own mesh, or the default mesh fitted to its skeleton.
pub fn body(bdp: Option<&Bdp>) -> (Skeleton, fba_body::mesh::Mesh) {
    match bdp {
        Some(b) => fba_body::default_body::body_of(b),
        None => (
            Skeleton::hanim(),
            fba_body::default_body::default_mesh().clone(),
        ),
    }
}

fn write_glb(path: &Path, frames: &[BapFrame], fps: f64, bdp: Option<&Bdp>) -> Result<()> {
    let (skel, mesh) = body(bdp);
    let held = fba_core::frame::hold_absent(frames);
    let bytes = fba_formats::gltf::write_glb(&mesh, &skel, &held, fps)
        .with_context(|| path.display().to_string())?;
    let mut w = create(path)?;
    w.write_all(&bytes)
        .and_then(|_| w.flush())
        .with_context(|| format!("{}: cannot write", path.display()))
}
