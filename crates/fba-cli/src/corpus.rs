//! `fba eval --corpus DIR`: every clip of a corpus, in one run, against the baselines of
//! `docs/EVALUATION.md` (issue 4).
//!
//! For each `.bvh` / `.bap` file under DIR (recursively) and for the whole corpus, each method
//! reports bytes, bits/frame, kbit/s and the virtual-vertex error (max, p99, mean, cm) plus the
//! largest angle error. The methods ([`Method`]):
//!
//! | method | what is counted | error |
//! |---|---|---|
//! | `raw_f32` | 32 bits per animated BAP per frame | f32 rounding of the values (rad, m) |
//! | `paper_masked_f32` | per frame a 24-bit group mask, then 32 bits per animated BAP of every group that changed since the previous frame (all groups in frame 0) | as `raw_f32` |
//! | `plain_mpeg4` | the `.fba` stream of the linear reference: fixed mask of all animated BAPs, one `bap_quant` (`--quant`), an intra plane every second, no skipped frames, no rate control | decoded |
//! | `zstd19_text`, `xz9_text` | `zstd -19` / `xz -9` of the `.bap` text of the held frames | 0: the text is exact (checked by decompressing and parsing it) |
//! | `fba_default` | `fba encode --quant Q` with no other option | decoded |
//! | `fba_q{Q}` | fba at `bap_quant` Q ∈ [`SWEEP_QUANTS`], for the rate–distortion curve | decoded |
//! | `fba_kbps{N}` | fba with rate control at N kbit/s ∈ [`TARGET_KBPS`] | decoded |
//! | `seg_q{Q}` | fba's segment mode (16-frame DCT segments, `--mode segment`) at `bap_quant` Q ∈ [`SEG_SWEEP_QUANTS`] | decoded |
//! | `seg_kbps{N}` | segment mode with rate control at N kbit/s ∈ [`TARGET_KBPS`] | decoded |
//! | `entropy_floor` | Σ −log2 p of the quantised closed-loop levels of `plain_mpeg4`, p from the clip's own histogram per BAP and plane kind (intra values, P residuals); no headers, masks or ranges | as `plain_mpeg4` |
//!
//! The entropy floor is a floor for a *memoryless per-BAP* coder of those levels, not for every
//! coder: a coder with context across frames or BAPs, or other quantisation choices, can go
//! below it.
//!
//! Corpus totals: Σ bytes; bits/frame = 8·Σbytes / Σframes; kbit/s = 8·Σbytes / Σduration / 1000;
//! max error = max over clips; **p99 = mean of the per-clip p99** (as in the ACL anchors of
//! EVALUATION.md); mean = frame-weighted mean of the per-clip means; max angle = max over clips.

use crate::motion::{BvhInput, read_motion};
use anyhow::{Context, Result, anyhow, bail};
use fba_body::metric::{ErrorAccumulator, ErrorStats};
use fba_body::skeleton::{JointId, Skeleton};
use fba_codec::{Decoder, EncoderConfig, decode, encode};
use fba_core::frame::hold_absent;
use fba_core::{BapFrame, BapId, BapMask, GROUPS, NUM_BAPS, Unit};
use fba_formats::{BapFile, WriteOptions, read_bap_from, write_bap};
use serde_json::{Value, json};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// `bap_quant` values of the fba rate–distortion sweep (`fba_q{Q}`).
pub const SWEEP_QUANTS: [u8; 6] = [1, 2, 4, 8, 16, 31];

/// `bap_quant` values of the segment-mode sweep (`seg_q{Q}`): finer steps at the fine end,
/// where segment mode's p99 reaches the 0.5 cm of the issue-5 comparison.
pub const SEG_SWEEP_QUANTS: [u8; 9] = [1, 2, 3, 4, 6, 8, 12, 16, 31];

/// Rate-control targets in kbit/s (`fba_kbps{N}`, `seg_kbps{N}`).
pub const TARGET_KBPS: [f64; 4] = [2.0, 4.0, 8.0, 16.0];

/// What `fba eval --corpus` is asked to do.
pub struct CorpusOptions<'a> {
    /// The corpus directory, searched recursively for `.bvh` and `.bap`.
    pub dir: &'a Path,
    /// `bap_quant` of `plain_mpeg4`, `fba_default` and `entropy_floor`.
    pub quant: u8,
    /// One JSON object per line instead of a table.
    pub json: bool,
    /// Where to write `rd.svg`, `rd_max.svg` and `summary.md`.
    pub report: Option<&'a Path>,
    /// How to read BVH.
    pub bvh: &'a BvhInput,
}

/// How a method codes the motion (the `mode` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Floats, no coding.
    Raw,
    /// The paper's group-masked floats.
    Masked,
    /// General-purpose compression of the text.
    Text,
    /// An fba / MPEG-4 predictive stream.
    Predictive,
    /// An fba segment-mode stream (`coding_type = 1`).
    Segment,
    /// An information-theoretic estimate, not a stream.
    Entropy,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Raw => "raw",
            Mode::Masked => "masked",
            Mode::Text => "text",
            Mode::Predictive => "predictive",
            Mode::Segment => "segment",
            Mode::Entropy => "entropy",
        }
    }
}

/// One method's result on one clip.
#[derive(Clone, Debug)]
struct Row {
    method: String,
    mode: Mode,
    /// The `bap_quant` it codes at, when it has one.
    quant: Option<u8>,
    /// Predictive rows: "joint" (`EncoderConfig::sensitivity`, applied up to
    /// `JOINT_MAX_QUANT`) or "nearest"; other rows none.
    levels: Option<&'static str>,
    bytes: u64,
    err: ErrorStats,
}

/// One evaluated clip.
struct Clip {
    /// Path relative to the corpus directory.
    name: String,
    path: PathBuf,
    frames: u64,
    fps: f64,
    rows: Vec<Row>,
}

impl Clip {
    fn duration(&self) -> f64 {
        self.frames as f64 / self.fps
    }
}

/// A method's totals over the corpus.
#[derive(Clone, Debug)]
struct Total {
    method: String,
    mode: Mode,
    quant: Option<u8>,
    clips: u64,
    bytes: u64,
    frames: u64,
    duration: f64,
    max_cm: f64,
    p99_sum: f64,
    mean_weighted: f64,
    max_deg: f64,
}

impl Total {
    fn bits_per_frame(&self) -> f64 {
        8.0 * self.bytes as f64 / self.frames.max(1) as f64
    }
    fn kbps(&self) -> f64 {
        8.0 * self.bytes as f64 / self.duration / 1000.0
    }
    fn p99(&self) -> f64 {
        self.p99_sum / self.clips.max(1) as f64
    }
    fn mean(&self) -> f64 {
        self.mean_weighted / self.frames.max(1) as f64
    }
}

/// Measures decoded frames against the held input on the clip's body.
struct Meter {
    body: Skeleton,
    joints: Vec<JointId>,
    reference: Vec<BapFrame>,
}

impl Meter {
    fn measure(&self, decoded: &[BapFrame]) -> Result<ErrorStats> {
        if decoded.len() != self.reference.len() {
            bail!(
                "decoded {} frames, expected {}",
                decoded.len(),
                self.reference.len()
            );
        }
        let mut acc = ErrorAccumulator::new(self.joints.clone());
        for (r, d) in self.reference.iter().zip(decoded) {
            acc.add(&self.body, r, d);
        }
        Ok(acc.stats())
    }
}

/// `.bvh` and `.bap` files under `dir`, recursively, sorted by path.
fn clip_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries =
            std::fs::read_dir(&d).with_context(|| format!("{}: cannot list", d.display()))?;
        for e in entries {
            let p = e
                .with_context(|| format!("{}: cannot list", d.display()))?
                .path();
            if p.is_dir() {
                stack.push(p);
            } else if p
                .extension()
                .map(|e| e.eq_ignore_ascii_case("bvh") || e.eq_ignore_ascii_case("bap"))
                .unwrap_or(false)
            {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// A value as the 32-bit float of its physical quantity (rad, m), and back to BAP units.
fn through_f32(id: BapId, v: i32) -> i32 {
    let scale = match id.info().unit {
        Unit::Angle => 1e-5,
        Unit::Millimetre => 1e-3,
        Unit::Extension => 1.0,
    };
    let f = (v as f64 * scale) as f32;
    (f as f64 / scale).round() as i32
}

/// Bits of the paper's masked float message: per frame 24 mask bits, then 32 bits per animated
/// BAP of each group with a BAP that changed since the previous frame (every group in frame 0).
fn masked_bits(held: &[BapFrame], animated: &BapMask) -> u64 {
    let mut bits = 0u64;
    for (t, f) in held.iter().enumerate() {
        bits += GROUPS.len() as u64;
        for g in GROUPS.iter() {
            let members: Vec<BapId> = animated.in_group(g).collect();
            let changed = t == 0 || members.iter().any(|&id| f.get(id) != held[t - 1].get(id));
            if changed {
                bits += 32 * members.len() as u64;
            }
        }
    }
    bits
}

/// Zeroth-order empirical entropy, in bits, of the quantised levels of an fba stream: one
/// symbol stream per BAP and plane kind (intra values, P residuals), p from its own histogram.
fn entropy_bits(stream: &[u8]) -> Result<f64> {
    let mut hist: HashMap<(u16, bool), HashMap<i64, u64>> = HashMap::new();
    let mut prev = vec![0i64; NUM_BAPS + 1];
    let mut dec = Decoder::new(stream);
    while let Some(info) = dec.next_frame_info()? {
        let Some(plane) = info.plane else {
            continue; // a repeat: no symbols
        };
        let core = dec.core();
        let intra = core
            .intra_info()
            .ok_or_else(|| anyhow!("a P plane before any intra plane"))?;
        let placement = core.placement();
        let frame = dec.frame();
        for id in intra.mask.iter() {
            let step = fba_codec::quant::qstep(id, intra.bap_quant).max(1) as f64;
            let v = frame.value_or_default(id) as i64 - placement.offset(id);
            let k = id.index() as usize;
            let level = if plane.is_intra {
                (v as f64 / step).round() as i64
            } else {
                ((v - prev[k]) as f64 / step).round() as i64
            };
            prev[k] = v;
            *hist
                .entry((id.index(), plane.is_intra))
                .or_default()
                .entry(level)
                .or_default() += 1;
        }
    }
    let mut bits = 0.0;
    for h in hist.values() {
        let n: u64 = h.values().sum();
        let n = n as f64;
        for &c in h.values() {
            let c = c as f64;
            bits -= c * (c / n).log2();
        }
    }
    Ok(bits)
}

/// Encodes, decodes and measures one fba configuration.
fn fba_row(
    meter: &Meter,
    cfg: &EncoderConfig,
    method: String,
    quant: Option<u8>,
) -> Result<(Row, Vec<u8>)> {
    let (bytes, _) = encode(&meter.reference, cfg).with_context(|| format!("{method}: encode"))?;
    let back = decode(&bytes).with_context(|| format!("{method}: decoding fba's own stream"))?;
    let err = meter
        .measure(&back.frames)
        .with_context(|| method.clone())?;
    Ok((
        Row {
            method,
            mode: Mode::Predictive,
            quant,
            levels: Some(if cfg.sensitivity.is_some() {
                "joint"
            } else {
                "nearest"
            }),
            bytes: bytes.len() as u64,
            err,
        },
        bytes,
    ))
}

/// Encodes (segment mode), decodes and measures one configuration.
fn segment_row(
    meter: &Meter,
    cfg: &EncoderConfig,
    method: String,
    quant: Option<u8>,
) -> Result<Row> {
    let seg = crate::commands::segment_config(cfg);
    let (bytes, _) = fba_codec::segment::encode_segments(&meter.reference, &seg)
        .with_context(|| format!("{method}: encode"))?;
    let back = decode(&bytes).with_context(|| format!("{method}: decoding fba's own stream"))?;
    let err = meter
        .measure(&back.frames)
        .with_context(|| method.clone())?;
    Ok(Row {
        method,
        mode: Mode::Segment,
        quant,
        levels: None,
        bytes: bytes.len() as u64,
        err,
    })
}

/// Compresses `text` with `zstd -19` or `xz -9`, decompresses it and returns (bytes, text).
fn compress_text(text: &[u8], xz: bool) -> Result<(usize, Vec<u8>)> {
    if xz {
        let mut enc = xz2::write::XzEncoder::new(Vec::new(), 9);
        enc.write_all(text)?;
        let packed = enc.finish()?;
        let mut back = Vec::with_capacity(text.len());
        xz2::read::XzDecoder::new(packed.as_slice()).read_to_end(&mut back)?;
        Ok((packed.len(), back))
    } else {
        let packed = zstd::bulk::compress(text, 19)?;
        let back = zstd::bulk::decompress(&packed, text.len())?;
        Ok((packed.len(), back))
    }
}

/// Every method on one clip.
fn eval_clip(meter: &Meter, name: &str, fps: f64, quant: u8) -> Result<Vec<Row>> {
    let held = &meter.reference;
    let frames = held.len() as u64;
    let animated = held.last().map(|f| *f.mask()).unwrap_or(BapMask::empty());
    let mut rows = Vec::new();

    // 1. Raw floats, and 2. the paper's masked floats: the same values, so the same error.
    let floats: Vec<BapFrame> = held
        .iter()
        .map(|f| {
            let mut g = BapFrame::new(f.number);
            for (id, v) in f.iter() {
                g.set(id, through_f32(id, v));
            }
            g
        })
        .collect();
    let float_err = meter.measure(&floats)?;
    rows.push(Row {
        method: "raw_f32".into(),
        mode: Mode::Raw,
        quant: None,
        levels: None,
        bytes: 4 * animated.count() as u64 * frames,
        err: float_err,
    });
    rows.push(Row {
        method: "paper_masked_f32".into(),
        mode: Mode::Masked,
        quant: None,
        levels: None,
        bytes: masked_bits(held, &animated).div_ceil(8),
        err: float_err,
    });

    // 3. Plain MPEG-4: the linear reference.
    let plain = EncoderConfig {
        bap_quant: quant,
        frame_rate: fps,
        // One second of frames, spelled out: `None` now means the encoder's own spacing
        // (DEFAULT_INTRA_SECONDS), which is not the linear reference.
        intra_period: Some(fps.ceil().max(1.0) as u32),
        plane_start_codes: true,
        skip_unchanged: false,
        mask: Some(animated),
        scaling: fba_codec::quant::QuantScaling::Standard,
        target_kbps: None,
        ..Default::default()
    };
    let (plain_row, plain_stream) = fba_row(meter, &plain, "plain_mpeg4".into(), Some(quant))?;
    let plain_err = plain_row.err;
    rows.push(plain_row);

    // 4. zstd -19 and xz -9 of the .bap text.
    let text = write_bap(
        &BapFile::new(name, fps, held.clone()),
        &WriteOptions::default(),
    )
    .context("writing .bap text")?;
    for (method, xz) in [("zstd19_text", false), ("xz9_text", true)] {
        let (bytes, back) = compress_text(text.as_bytes(), xz).with_context(|| method)?;
        let parsed = read_bap_from(back.as_slice()).with_context(|| method)?;
        let err = meter.measure(&hold_absent(&parsed.frames))?;
        rows.push(Row {
            method: method.into(),
            mode: Mode::Text,
            quant: None,
            levels: None,
            bytes: bytes as u64,
            err,
        });
    }

    // 5. fba's default, the quantiser sweep and the rate-controlled targets: `fba encode`'s
    // joint level choice on the clip's measured vertices (plain_mpeg4 rounds each BAP).
    let joint = Some(fba_codec::SensitivityRef(std::sync::Arc::new(
        fba_body::metric::VertexSensitivity::new(meter.body.clone(), meter.joints.clone()),
    )));
    let default = EncoderConfig {
        bap_quant: quant,
        frame_rate: fps,
        sensitivity: joint.clone(),
        ..Default::default()
    };
    rows.push(fba_row(meter, &default, "fba_default".into(), Some(quant))?.0);
    for q in SWEEP_QUANTS {
        let cfg = EncoderConfig {
            bap_quant: q,
            frame_rate: fps,
            sensitivity: joint.clone(),
            ..Default::default()
        };
        rows.push(fba_row(meter, &cfg, format!("fba_q{q}"), Some(q))?.0);
    }
    for kbps in TARGET_KBPS {
        let cfg = EncoderConfig {
            frame_rate: fps,
            target_kbps: Some(kbps),
            sensitivity: joint.clone(),
            ..Default::default()
        };
        rows.push(fba_row(meter, &cfg, format!("fba_kbps{kbps}"), None)?.0);
    }
    // Segment mode, on the same rate-distortion plot.
    for q in SEG_SWEEP_QUANTS {
        let cfg = EncoderConfig {
            bap_quant: q,
            frame_rate: fps,
            ..Default::default()
        };
        rows.push(segment_row(meter, &cfg, format!("seg_q{q}"), Some(q))?);
    }
    for kbps in TARGET_KBPS {
        let cfg = EncoderConfig {
            frame_rate: fps,
            target_kbps: Some(kbps),
            ..Default::default()
        };
        rows.push(segment_row(meter, &cfg, format!("seg_kbps{kbps}"), None)?);
    }

    // 6. The entropy floor of plain_mpeg4's levels.
    let h = entropy_bits(&plain_stream).context("entropy of plain_mpeg4's levels")?;
    rows.push(Row {
        method: "entropy_floor".into(),
        mode: Mode::Entropy,
        quant: Some(quant),
        levels: None,
        bytes: (h / 8.0).ceil() as u64,
        err: plain_err,
    });
    Ok(rows)
}

fn json_row(clip: &Clip, r: &Row) -> Value {
    let n = clip.frames as f64;
    let bits = 8.0 * r.bytes as f64;
    json!({
        "clip": clip.name,
        "file": clip.path.display().to_string(),
        "method": r.method,
        "mode": r.mode.as_str(),
        "quant": r.quant,
        "levels": r.levels,
        "frames": clip.frames,
        "fps": clip.fps,
        "bytes": r.bytes,
        "bits_per_frame": bits / n,
        "kbps": bits / clip.duration() / 1000.0,
        "max_error_cm": r.err.max_cm,
        "p99_error_cm": r.err.p99_cm,
        "mean_error_cm": r.err.mean_cm,
        "max_angle_error_deg": r.err.max_angle_deg,
    })
}

fn json_total(dir: &Path, t: &Total) -> Value {
    json!({
        "total": true,
        "file": dir.display().to_string(),
        "clips": t.clips,
        "method": t.method,
        "mode": t.mode.as_str(),
        "quant": t.quant,
        "frames": t.frames,
        "fps": t.frames as f64 / t.duration,
        "bytes": t.bytes,
        "bits_per_frame": t.bits_per_frame(),
        "kbps": t.kbps(),
        "max_error_cm": t.max_cm,
        "p99_error_cm": t.p99(),
        "p99_of": "mean of per-clip p99",
        "mean_error_cm": t.mean(),
        "max_angle_error_deg": t.max_deg,
    })
}

fn totals(clips: &[Clip]) -> Vec<Total> {
    let mut out: Vec<Total> = Vec::new();
    for c in clips {
        for r in &c.rows {
            let t = match out.iter_mut().find(|t| t.method == r.method) {
                Some(t) => t,
                None => {
                    out.push(Total {
                        method: r.method.clone(),
                        mode: r.mode,
                        quant: r.quant,
                        clips: 0,
                        bytes: 0,
                        frames: 0,
                        duration: 0.0,
                        max_cm: 0.0,
                        p99_sum: 0.0,
                        mean_weighted: 0.0,
                        max_deg: 0.0,
                    });
                    out.last_mut().expect("just pushed")
                }
            };
            t.clips += 1;
            t.bytes += r.bytes;
            t.frames += c.frames;
            t.duration += c.duration();
            t.max_cm = t.max_cm.max(r.err.max_cm);
            t.p99_sum += r.err.p99_cm;
            t.mean_weighted += r.err.mean_cm * c.frames as f64;
            t.max_deg = t.max_deg.max(r.err.max_angle_deg);
        }
    }
    out
}

/// The totals as a Markdown table (also the text output).
fn totals_table(ts: &[Total]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| method | bytes | bits/frame | kbit/s | max (cm) | p99 (cm) | mean (cm) | max angle (°) |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|");
    for t in ts {
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.2} | {:.4} | {:.4} | {:.4} | {:.3} |",
            t.method,
            t.bytes,
            t.bits_per_frame(),
            t.kbps(),
            t.max_cm,
            t.p99(),
            t.mean(),
            t.max_deg
        );
    }
    s
}

/// ACL v2.1.0 on the 27 Bandai Namco clips (EVALUATION.md): (bits/frame, mean per-clip p99 cm,
/// max cm), at 30 fps.
const ACL_BANDAI: [(f64, f64, f64); 5] = [
    (740.0, 0.010, 0.04),
    (580.0, 0.047, 0.085),
    (513.0, 0.093, 0.180),
    (425.0, 0.228, 0.461),
    (359.0, 0.452, 0.830),
];

/// Whether the ACL anchors, measured on the Bandai Namco clips, belong in this corpus' figure.
fn acl_applies(dir: &Path, clips: &[Clip]) -> bool {
    let name = dir
        .canonicalize()
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_default();
    name == "bandai_namco" && clips.len() == 27
}

/// Whether a method is a point of the fba curves (`fba_q{Q}`, `fba_kbps{N}`).
fn is_sweep(method: &str) -> bool {
    ["fba_q", "fba_kbps", "seg_q", "seg_kbps"]
        .iter()
        .any(|p| method.starts_with(p))
}

/// Log-axis ticks: 1, 2 and 5 times the powers of ten within `[lo, hi]`.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let mut v = Vec::new();
    let mut e = lo.log10().floor() as i32;
    while 10f64.powi(e) <= hi {
        for m in [1.0, 2.0, 5.0] {
            let t = m * 10f64.powi(e);
            if t >= lo && t <= hi {
                v.push(t);
            }
        }
        e += 1;
    }
    v
}

/// A tick value without trailing noise: `0.05`, `2`, `20`.
fn tick_label(v: f64) -> String {
    let digits = (-v.log10().floor()).max(0.0) as usize;
    format!("{v:.digits$}")
}

/// Which error a figure plots.
#[derive(Clone, Copy)]
enum Axis {
    P99,
    Max,
}

/// Draws error against kbit/s (log–log) for the totals into `path`.
fn rd_svg(path: &Path, ts: &[Total], axis: Axis, title: &str, acl: bool) -> Result<()> {
    use plotters::prelude::*;
    let err = |t: &Total| match axis {
        Axis::P99 => t.p99(),
        Axis::Max => t.max_cm,
    };
    let label = match axis {
        Axis::P99 => "p99 vertex error, cm (mean of per-clip p99)",
        Axis::Max => "max vertex error, cm",
    };
    let acl_pts: Vec<(f64, f64)> = if acl {
        ACL_BANDAI
            .iter()
            .map(|&(b, p, m)| {
                (
                    b * 30.0 / 1000.0,
                    match axis {
                        Axis::P99 => p,
                        Axis::Max => m,
                    },
                )
            })
            .collect()
    } else {
        Vec::new()
    };
    let lossy: Vec<(f64, f64)> = ts
        .iter()
        .map(|t| (t.kbps(), err(t)))
        .filter(|p| p.1 > 0.0)
        .chain(acl_pts.iter().copied())
        .collect();
    let all_x: Vec<f64> = ts
        .iter()
        .map(|t| t.kbps())
        .chain(acl_pts.iter().map(|p| p.0))
        .filter(|x| *x > 0.0)
        .collect();
    if all_x.is_empty() {
        bail!("nothing to plot");
    }
    let xmin = all_x.iter().copied().fold(f64::INFINITY, f64::min) * 0.7;
    let xmax = all_x.iter().copied().fold(0.0, f64::max) * 1.5;
    let ymin_data = lossy.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let ymax_data = lossy.iter().map(|p| p.1).fold(0.0, f64::max);
    let (ymin, ymax) = if ymin_data.is_finite() && ymax_data > 0.0 {
        (ymin_data / 4.0, ymax_data * 2.0)
    } else {
        (1e-3, 1.0)
    };
    let floor = ymin * 1.25; // where the lossless methods sit
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (960, 640)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(
                (xmin..xmax).log_scale().with_key_points(ticks(xmin, xmax)),
                (ymin..ymax).log_scale().with_key_points(ticks(ymin, ymax)),
            )?;
        chart
            .configure_mesh()
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .x_desc("kbit/s (8 x total bytes / total duration)")
            .y_desc(label)
            .draw()?;
        let pts = |prefix: &str| -> Vec<(f64, f64)> {
            let mut v: Vec<(f64, f64)> = ts
                .iter()
                .filter(|t| t.method.starts_with(prefix))
                .map(|t| (t.kbps(), err(t)))
                .filter(|p| p.1 > 0.0)
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        };
        let curves: [(&str, String, RGBColor); 4] = [
            (
                "fba_q",
                "fba predictive, bap_quant 1..31 sweep".to_owned(),
                BLUE,
            ),
            (
                "fba_kbps",
                "fba predictive, rate control (target kbit/s)".to_owned(),
                RED,
            ),
            (
                "seg_q",
                "fba segment mode, bap_quant 1..31 sweep".to_owned(),
                RGBColor(140, 0, 170),
            ),
            (
                "seg_kbps",
                "fba segment mode, rate control".to_owned(),
                RGBColor(230, 120, 0),
            ),
        ];
        for (prefix, name, color) in curves {
            let p = pts(prefix);
            if p.is_empty() {
                continue;
            }
            chart
                .draw_series(LineSeries::new(p.clone(), color.stroke_width(2)))?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            chart.draw_series(p.iter().map(|&q| Circle::new(q, 4, color.filled())))?;
        }
        if !acl_pts.is_empty() {
            let green = RGBColor(0, 140, 60);
            chart
                .draw_series(LineSeries::new(acl_pts.clone(), green.stroke_width(2)))?
                .label("ACL v2.1.0 on these clips (EVALUATION.md anchors, 30 fps)")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], green));
            chart.draw_series(
                acl_pts
                    .iter()
                    .map(|&q| TriangleMarker::new(q, 5, green.filled())),
            )?;
        }
        let mut labels: Vec<((f64, f64), String, bool)> = Vec::new();
        let mut lossless: Vec<String> = Vec::new();
        for t in ts.iter().filter(|t| t.kbps() > 0.0) {
            let e = err(t);
            let sweep = is_sweep(&t.method);
            if e <= 0.0 {
                lossless.push(format!("{} {:.1}", t.method, t.kbps()));
                chart.draw_series(std::iter::once(Cross::new(
                    (t.kbps(), floor),
                    5,
                    RGBColor(110, 110, 110).stroke_width(2),
                )))?;
                continue;
            }
            let name = if sweep {
                t.method.trim_start_matches("fba_").to_owned()
            } else {
                t.method.clone()
            };
            if !sweep {
                chart.draw_series(std::iter::once(Cross::new(
                    (t.kbps(), e),
                    5,
                    BLACK.stroke_width(2),
                )))?;
            }
            // Methods at the same point share one label ("plain_mpeg4 = fba_default = q2"),
            // those within 3 % of it too ("q1 / kbps16"), so that no two labels overlap.
            let p = (t.kbps(), e);
            let near = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b;
            match labels
                .iter_mut()
                .find(|l| near(l.0.0, p.0, 0.03) && near(l.0.1, p.1, 0.03))
            {
                Some(l) => {
                    let exact = near(l.0.0, p.0, 1e-9) && near(l.0.1, p.1, 1e-9);
                    l.1 += if exact { " = " } else { " / " };
                    l.1 += &name;
                    l.2 &= sweep;
                }
                None => labels.push((p, name, sweep)),
            }
        }
        for (p, text, sweep) in labels {
            let offset = if sweep { (7, 2) } else { (8, -16) };
            chart.draw_series(std::iter::once(
                EmptyElement::at(p) + Text::new(text, offset, ("sans-serif", 12).into_font()),
            ))?;
        }
        if !lossless.is_empty() {
            chart.draw_series(std::iter::once(
                EmptyElement::at((xmin, floor))
                    + Text::new(
                        format!("error 0 (x on this line), kbit/s: {}", lossless.join(", ")),
                        (8, -18),
                        ("sans-serif", 12).into_font().color(&RGBColor(80, 80, 80)),
                    ),
            ))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow!("{}: cannot draw: {e}", path.display()))
}

/// Writes `rd.svg`, `rd_max.svg` and `summary.md` into `dir`.
fn write_report(dir: &Path, corpus: &Path, quant: u8, clips: &[Clip], ts: &[Total]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let acl = acl_applies(corpus, clips);
    let name = corpus.display();
    rd_svg(
        &dir.join("rd.svg"),
        ts,
        Axis::P99,
        &format!("{name}: p99 error against bit rate"),
        acl,
    )?;
    rd_svg(
        &dir.join("rd_max.svg"),
        ts,
        Axis::Max,
        &format!("{name}: max error against bit rate"),
        acl,
    )?;
    let frames: u64 = clips.iter().map(|c| c.frames).sum();
    let seconds: f64 = clips.iter().map(Clip::duration).sum();
    let mut s = String::new();
    let _ = writeln!(s, "# Corpus evaluation: {name}\n");
    let _ = writeln!(
        s,
        "`fba eval --corpus {name} --quant {quant}`: {} clips, {frames} frames, {seconds:.1} s. \
         Error: virtual vertices 3 cm from each measured joint, object space (EVALUATION.md). \
         Totals: bits/frame = 8·Σbytes/Σframes, kbit/s = 8·Σbytes/Σduration/1000, max = max over \
         clips, p99 = mean of the per-clip p99, mean = frame-weighted.\n",
        clips.len()
    );
    s += &totals_table(ts);
    let _ = writeln!(
        s,
        "\n`entropy_floor` is the zeroth-order entropy of `plain_mpeg4`'s quantised levels per BAP \
         and plane kind, without headers, masks or ranges: a floor for a memoryless per-BAP coder \
         of those levels, not for every coder.\n"
    );
    let _ = writeln!(s, "![p99 error against kbit/s](rd.svg)\n");
    let _ = writeln!(s, "## Bits per frame per clip\n");
    let methods: Vec<&str> = ts.iter().map(|t| t.method.as_str()).collect();
    let _ = writeln!(s, "| clip | frames | {} |", methods.join(" | "));
    let _ = writeln!(s, "|---|---:|{}", "---:|".repeat(methods.len()));
    for c in clips {
        let cells: Vec<String> = c
            .rows
            .iter()
            .map(|r| format!("{:.1}", 8.0 * r.bytes as f64 / c.frames as f64))
            .collect();
        let _ = writeln!(s, "| {} | {} | {} |", c.name, c.frames, cells.join(" | "));
    }
    let _ = writeln!(s, "\n## p99 error (cm) per clip\n");
    let _ = writeln!(s, "| clip | {} |", methods.join(" | "));
    let _ = writeln!(s, "|---|{}", "---:|".repeat(methods.len()));
    for c in clips {
        let cells: Vec<String> = c
            .rows
            .iter()
            .map(|r| format!("{:.4}", r.err.p99_cm))
            .collect();
        let _ = writeln!(s, "| {} | {} |", c.name, cells.join(" | "));
    }
    let p = dir.join("summary.md");
    std::fs::write(&p, s).with_context(|| format!("{}: cannot write", p.display()))
}

/// `fba eval --corpus DIR`.
pub fn eval_corpus(opts: &CorpusOptions) -> Result<()> {
    let files = clip_files(opts.dir)?;
    if files.is_empty() {
        bail!("{}: no .bvh or .bap files", opts.dir.display());
    }
    let bar = indicatif::ProgressBar::new(files.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} clips, {elapsed} (eta {eta}) {msg}",
        )
        .map_err(|e| anyhow!("progress bar: {e}"))?,
    );
    let mut clips = Vec::new();
    let mut skipped = 0;
    let stdout = std::io::stdout();
    for path in &files {
        let name = path
            .strip_prefix(opts.dir)
            .unwrap_or(path)
            .display()
            .to_string();
        bar.set_message(name.clone());
        let m = match bar.suspend(|| read_motion(path, opts.bvh)) {
            Ok(m) if !m.frames.is_empty() => m,
            Ok(_) => {
                bar.suspend(|| eprintln!("fba: note: skipping {name}: no frames"));
                skipped += 1;
                bar.inc(1);
                continue;
            }
            Err(e) => {
                bar.suspend(|| eprintln!("fba: note: skipping {name}: {e:#}"));
                skipped += 1;
                bar.inc(1);
                continue;
            }
        };
        let reference = hold_absent(&m.frames);
        let joints = m.measured_joints(&reference);
        let meter = Meter {
            body: m.skeleton(),
            joints,
            reference,
        };
        let rows = eval_clip(&meter, &name, m.fps, opts.quant).with_context(|| name.clone())?;
        let clip = Clip {
            name,
            path: path.clone(),
            frames: meter.reference.len() as u64,
            fps: m.fps,
            rows,
        };
        if opts.json {
            let mut out = stdout.lock();
            for r in &clip.rows {
                writeln!(out, "{}", json_row(&clip, r))?;
            }
        }
        clips.push(clip);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if clips.is_empty() {
        bail!(
            "{}: no clip could be read ({skipped} skipped)",
            opts.dir.display()
        );
    }
    let ts = totals(&clips);
    let mut out = stdout.lock();
    if opts.json {
        for t in &ts {
            writeln!(out, "{}", json_total(opts.dir, t))?;
        }
    } else {
        let frames: u64 = clips.iter().map(|c| c.frames).sum();
        let seconds: f64 = clips.iter().map(Clip::duration).sum();
        writeln!(
            out,
            "{}: {} clips ({skipped} skipped), {frames} frames, {seconds:.1} s; quant {} for plain_mpeg4, fba_default, entropy_floor",
            opts.dir.display(),
            clips.len(),
            opts.quant
        )?;
        writeln!(
            out,
            "error: virtual vertices (3 cm shell, object space); totals: p99 = mean of per-clip p99, mean frame-weighted, max over clips\n"
        )?;
        write!(out, "{}", totals_table(&ts))?;
    }
    if let Some(dir) = opts.report {
        write_report(dir, opts.dir, opts.quant, &clips, &ts)?;
        if !opts.json {
            writeln!(out, "\nreport: {}", dir.join("summary.md").display())?;
        }
    }
    Ok(())
}
