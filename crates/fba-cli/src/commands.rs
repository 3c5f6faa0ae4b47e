//! The subcommands. Each reads its inputs, calls the libraries, prints a summary.

use crate::motion::{BvhInput, bdp_path, find_bdp, read_motion, write_bdp, write_motion};
use anyhow::{Context, Result, bail};
use fba_body::metric::ErrorAccumulator;
use fba_codec::segment::{SEG_LENGTH, SegmentConfig, SegmentReport, encode_segments};
use fba_codec::{
    Decoder, EncodeReport, EncoderConfig, decode as decode_bytes, encode as encode_frames,
};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::frame::hold_absent;
use fba_core::{BapFrame, GROUPS, Unit};
use serde_json::json;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// `println!` that ends the program quietly when stdout is closed (`fba inspect x | head`).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout(), $($t)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
            return Err(anyhow::Error::new(e).context("cannot write to standard output"));
        }
    }};
}

/// Quantisers shown by `fba demo`.
const DEMO_QUANTS: [u8; 9] = [1, 2, 4, 8, 12, 16, 20, 25, 31];

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = BufWriter::new(
        File::create(path).with_context(|| format!("{}: cannot create", path.display()))?,
    );
    f.write_all(bytes)
        .and_then(|_| f.flush())
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// Largest error between held input and decoded frames: (angle degrees, translation mm).
fn max_errors(input: &[BapFrame], decoded: &[BapFrame]) -> (f64, f64) {
    let (mut ang, mut mm) = (0f64, 0f64);
    for (a, b) in hold_absent(input).iter().zip(decoded) {
        for (id, v) in a.iter() {
            let e = (b.get(id).unwrap_or(0) as f64 - v as f64).abs();
            match id.info().unit {
                Unit::Angle => ang = ang.max(e * 1e-5_f64.to_degrees()),
                Unit::Millimetre => mm = mm.max(e),
                Unit::Extension => {}
            }
        }
    }
    (ang, mm)
}

pub fn demo(seconds: f64, fps: f64, subset: bool) -> Result<()> {
    if !(seconds > 0.0 && seconds <= 3600.0) {
        bail!("--seconds must be in (0, 3600], got {seconds}");
    }
    if !(fps > 0.0 && fps <= 255.0) {
        bail!("--fps must be in (0, 255], got {fps}");
    }
    let body = if subset {
        DemoBody::Subset66
    } else {
        DemoBody::Full
    };
    let n = (seconds * fps).round().max(1.0) as u32;
    let frames = demo_motion(body, n, fps);
    let bafs = body.mask().count();
    say!(
        "fba demo: built-in full-body motion, {n} frames at {fps} fps ({seconds} s), {bafs} BAPs animated"
    );
    say!("predictive mode, adaptive arithmetic coding, one intra plane per second\n");
    say!(
        "{:>5} {:>8} {:>10} {:>8} {:>14} {:>12}",
        "quant",
        "bytes",
        "bits/frame",
        "kbps",
        "max err (deg)",
        "max err (mm)"
    );
    for q in DEMO_QUANTS {
        let cfg = EncoderConfig {
            bap_quant: q,
            frame_rate: fps,
            ..Default::default()
        };
        let (bytes, _) = encode_frames(&frames, &cfg)?;
        let back = decode_bytes(&bytes)?;
        let (ang, mm) = max_errors(&frames, &back.frames);
        let bits = 8.0 * bytes.len() as f64;
        say!(
            "{:>5} {:>8} {:>10.1} {:>8.2} {:>14.3} {:>12.1}",
            q,
            bytes.len(),
            bits / n as f64,
            bits / (n as f64 / fps) / 1000.0,
            ang,
            mm
        );
    }
    say!(
        "\nraw 32-bit floats would take {} bits/frame ({:.1} kbps)",
        32 * bafs,
        32.0 * bafs as f64 * fps / 1000.0
    );
    Ok(())
}

fn report_notes(r: &EncodeReport) -> Vec<String> {
    [
        (r.clipped, "values clipped: outside every codable range"),
        (r.wrapped, "angles wrapped to (-pi, pi] (the same rotation)"),
        (
            r.quant_fallbacks,
            "intra periods coded at quant 1: quant 0 cannot hold their values",
        ),
        (
            r.overflow_intra,
            "intra planes added where a frame-to-frame change overflowed the P range",
        ),
        (
            r.placements,
            "placement records re-base the root translation (DECISIONS 1b)",
        ),
    ]
    .into_iter()
    .filter(|(n, _)| *n > 0)
    .map(|(n, what)| format!("{n} {what}"))
    .collect()
}

/// `--mode`: how `fba encode` and `fba eval` code the motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum CodingMode {
    /// Predictive mode: every frame coded as it comes, adaptive arithmetic coding.
    #[default]
    Predictive,
    /// Segment mode: 16-frame DCT segments, variable-length codes (coding_type 1).
    Segment,
}

impl CodingMode {
    /// The name used in reports and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            CodingMode::Predictive => "predictive",
            CodingMode::Segment => "segment",
        }
    }
}

/// `--levels`: how the encoder picks each frame's quantised levels (predictive mode).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Levels {
    /// Together, for the smallest error where the body shows it (object space): each level
    /// within one step of its input, chosen so that the errors along a chain cancel.
    #[default]
    Joint,
    /// Each BAP rounded to its nearest level (plain MPEG-4 encoding).
    Nearest,
}

/// `--kbps`, `--max-error` and `--mode`.
#[derive(Clone, Copy, Debug, Default)]
pub struct RateArgs {
    /// Target bit rate.
    pub kbps: Option<f64>,
    /// Largest 99th-percentile vertex error, cm.
    pub max_error: Option<f64>,
    /// Coding mode.
    pub mode: CodingMode,
    /// Predictive mode without look-ahead ([`EncoderConfig::low_delay`]).
    pub low_delay: bool,
    /// Level choice ([`EncoderConfig::sensitivity`]).
    pub levels: Levels,
}

/// The segment encoder's settings from the predictive ones (the fields both modes share).
pub fn segment_config(cfg: &EncoderConfig) -> SegmentConfig {
    SegmentConfig {
        bap_quant: cfg.bap_quant,
        intra_period: cfg.intra_period,
        frame_rate: cfg.frame_rate,
        plane_start_codes: cfg.plane_start_codes,
        mask: cfg.mask,
        target_kbps: cfg.target_kbps,
    }
}

/// What either encoder did, for the summary line.
enum Report {
    Predictive(EncodeReport),
    Segment(SegmentReport),
}

/// Encodes `frames` at `cfg` in `mode`.
fn encode_in(
    frames: &[BapFrame],
    cfg: &EncoderConfig,
    mode: CodingMode,
) -> Result<(Vec<u8>, Report)> {
    Ok(match mode {
        CodingMode::Predictive => {
            let (b, r) = encode_frames(frames, cfg)?;
            (b, Report::Predictive(r))
        }
        CodingMode::Segment => {
            let (b, r) = encode_segments(frames, &segment_config(cfg))?;
            (b, Report::Segment(r))
        }
    })
}

/// Encodes at `cfg` and measures the object-space error on `body`.
fn measure(
    m: &crate::motion::Motion,
    cfg: &EncoderConfig,
    mode: CodingMode,
) -> Result<(Vec<u8>, fba_body::ErrorStats)> {
    let (bytes, _) = encode_in(&m.frames, cfg, mode)?;
    let back = decode_bytes(&bytes).context("decoding fba's own stream")?;
    let body = m.skeleton();
    let reference = hold_absent(&m.frames);
    let mut acc = ErrorAccumulator::new(m.measured_joints(&reference));
    for (r, d) in reference.iter().zip(&back.frames) {
        acc.add(&body, r, d);
    }
    Ok((bytes, acc.stats()))
}

/// The coarsest quantiser whose 99th-percentile error stays under `cm` (the error grows with
/// the quantiser, so the smallest such stream is found by halving).
fn quant_for_error(
    m: &crate::motion::Motion,
    base: &EncoderConfig,
    cm: f64,
    mode: CodingMode,
) -> Result<(u8, fba_body::ErrorStats)> {
    let at = |q: u8| {
        measure(
            m,
            &EncoderConfig {
                bap_quant: q,
                ..base.clone()
            },
            mode,
        )
        .map(|(_, e)| e)
    };
    let e1 = at(1)?;
    if e1.p99_cm > cm {
        let e0 = at(0)?;
        if e0.p99_cm > cm {
            bail!(
                "the finest coding leaves a p99 error of {:.4} cm, above --max-error {cm} \
                 (bap_quant 1; unquantised coding, bap_quant 0, holds only ±1860 units and \
                 falls back to 1 for such motion)",
                e0.p99_cm.min(e1.p99_cm)
            );
        }
        return Ok((0, e0));
    }
    let (mut lo, mut hi, mut best) = (2u8, 31u8, (1u8, e1));
    while lo <= hi {
        let q = lo + (hi - lo) / 2;
        let e = at(q)?;
        if e.p99_cm <= cm {
            best = (q, e);
            lo = q + 1;
        } else {
            hi = q - 1;
        }
    }
    Ok(best)
}

#[allow(clippy::too_many_arguments)]
pub fn encode(
    input: &Path,
    output: &Path,
    quant: u8,
    intra_period: Option<u32>,
    skip: bool,
    starts: bool,
    fps: Option<f64>,
    bvh: &BvhInput,
    rate: RateArgs,
) -> Result<()> {
    if same_file(input, output) {
        bail!("{}: output would overwrite the input", output.display());
    }
    let m = read_motion(input, bvh)?;
    if let Some(r) = &m.retarget {
        report_retarget(input, r);
    }
    let frame_rate = fps.unwrap_or(m.fps);
    let mode = rate.mode;
    if mode == CodingMode::Segment && skip {
        bail!(
            "--skip-unchanged applies to predictive mode only (segment mode codes held values in its DCT)"
        );
    }
    let cfg = EncoderConfig {
        bap_quant: quant,
        intra_period,
        frame_rate,
        plane_start_codes: starts,
        skip_unchanged: skip,
        low_delay: rate.low_delay,
        ..Default::default()
    };
    if rate.low_delay && mode == CodingMode::Segment {
        bail!("--low-delay applies to predictive mode (segment mode has one segment of delay)");
    }
    let mut cfg = cfg;
    if rate.levels == Levels::Joint && mode == CodingMode::Predictive {
        cfg.sensitivity = Some(m.sensitivity());
    }
    let mut quant = quant;
    if let Some(kbps) = rate.kbps {
        if !(kbps.is_finite() && kbps > 0.0) {
            bail!("--kbps must be a positive number, got {kbps}");
        }
        let body = m.bdp.as_ref().map(|b| b.skeleton()).unwrap_or_default();
        cfg.target_kbps = Some(kbps);
        cfg.weights = Some(fba_body::metric::lever_arms(&body));
    }
    if let Some(cm) = rate.max_error {
        if !(cm.is_finite() && cm > 0.0) {
            bail!("--max-error must be a positive number of centimetres, got {cm}");
        }
        let (q, e) =
            quant_for_error(&m, &cfg, cm, mode).with_context(|| input.display().to_string())?;
        say!(
            "--max-error {cm} cm: quant {q} (p99 {:.4} cm, max {:.4} cm)",
            e.p99_cm,
            e.max_cm
        );
        cfg.bap_quant = q;
        quant = q;
    }
    let (bytes, report) =
        encode_in(&m.frames, &cfg, mode).with_context(|| input.display().to_string())?;
    write_file(output, &bytes)?;
    if let Some(bdp) = &m.bdp {
        let p = bdp_path(output);
        write_bdp(&p, bdp)?;
        say!("body: {}", p.display());
    }
    let n = m.frames.len().max(1) as f64;
    let baps = hold_absent(&m.frames)
        .last()
        .map(|f| f.mask().count())
        .unwrap_or(0);
    let planes = match &report {
        Report::Predictive(r) => format!(
            "{} planes ({} intra, {} skipped frames)",
            r.planes, r.intra_planes, r.skipped_frames
        ),
        Report::Segment(r) => format!(
            "{} segments of {SEG_LENGTH} frames ({} intra)",
            r.segments, r.intra_segments
        ),
    };
    say!(
        "{} -> {}: {} mode, {} frames at {} fps, {} BAPs, quant {}, {} bytes, {:.1} bits/frame, {:.2} kbps, {planes}",
        input.display(),
        output.display(),
        mode.as_str(),
        m.frames.len(),
        frame_rate,
        baps,
        if rate.kbps.is_some() {
            "per intra period".to_owned()
        } else {
            quant.to_string()
        },
        bytes.len(),
        8.0 * bytes.len() as f64 / n,
        8.0 * bytes.len() as f64 * frame_rate / n / 1000.0,
    );
    let report = match report {
        Report::Predictive(r) => r,
        Report::Segment(r) => {
            if let Some(kbps) = rate.kbps {
                say!(
                    "rate control at {kbps} kbps: bap_quant per intra period {}",
                    quant_use(&r.rate_quants)
                );
            }
            if r.clipped > 0 {
                eprintln!("fba: note: {} coefficient levels clamped", r.clipped);
            }
            return Ok(());
        }
    };
    if let Some(kbps) = rate.kbps {
        let used: Vec<String> = report
            .rate_quants
            .iter()
            .enumerate()
            .filter(|(_, n)| **n > 0)
            .map(|(q, n)| format!("{q}×{n}"))
            .collect();
        say!(
            "rate control at {kbps} kbps: bap_quant per intra period {}",
            used.join(", ")
        );
    }
    if cfg.sensitivity.is_some() {
        let coded = report.chosen_levels.max(1);
        say!(
            "levels: joint choice, {} of {} moved off the nearest ({:.1} %)",
            report.joint_levels,
            report.chosen_levels,
            100.0 * report.joint_levels as f64 / coded as f64
        );
    }
    for note in report_notes(&report) {
        eprintln!("fba: note: {note}");
    }
    Ok(())
}

/// `q×n` for every quantiser used.
fn quant_use(counts: &[u32; 32]) -> String {
    let used: Vec<String> = counts
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(q, n)| format!("{q}×{n}"))
        .collect();
    used.join(", ")
}

fn report_retarget(input: &Path, r: &fba_formats::retarget::RetargetReport) {
    eprintln!(
        "fba: {}: {} ({} joints mapped onto H-Anim, {} m per unit{}), largest position error {:.2e} cm",
        input.display(),
        r.rig,
        r.mapped.len(),
        r.scale,
        if r.scale_guessed { ", guessed" } else { "" },
        r.max_position_error_cm
    );
    if !r.unmapped_source.is_empty() {
        eprintln!(
            "fba: {}: joints without an H-Anim counterpart (reproduced through the joints above them only): {}",
            input.display(),
            r.unmapped_source.join(", ")
        );
    }
}

pub fn decode(input: &Path, output: &Path, bdp: Option<&Path>, greta: bool) -> Result<()> {
    if same_file(input, output) {
        bail!("{}: output would overwrite the input", output.display());
    }
    let mut m = read_motion(input, &BvhInput::default())?;
    if bdp.is_some() {
        m.bdp = find_bdp(input, bdp)?;
    }
    let n = m.frames.len();
    write_motion(output, m.frames, m.fps, m.bdp.as_ref(), greta)?;
    say!(
        "{} -> {}: {} frames at {} fps",
        input.display(),
        output.display(),
        n,
        m.fps
    );
    Ok(())
}

pub fn convert(input: &Path, output: &Path, bdp: Option<&Path>, bvh: &BvhInput) -> Result<()> {
    if same_file(input, output) {
        bail!("{}: output would overwrite the input", output.display());
    }
    let mut m = read_motion(input, bvh)?;
    if let Some(r) = &m.retarget {
        report_retarget(input, r);
    }
    if m.bdp.is_none() || bdp.is_some() {
        m.bdp = find_bdp(input, bdp)?;
    }
    if let (Some(b), true) = (
        &m.bdp,
        output
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("bap")),
    ) {
        let p = bdp_path(output);
        write_bdp(&p, b)?;
        say!("body: {}", p.display());
    }
    let n = m.frames.len();
    write_motion(output, m.frames, m.fps, m.bdp.as_ref(), false)?;
    say!(
        "{} -> {}: {} frames at {} fps",
        input.display(),
        output.display(),
        n,
        m.fps
    );
    Ok(())
}

pub fn eval(
    input: &Path,
    quant: u8,
    mode: CodingMode,
    levels: Levels,
    as_json: bool,
    bvh: &BvhInput,
) -> Result<()> {
    let m = read_motion(input, bvh)?;
    if m.frames.is_empty() {
        bail!("{}: no frames to evaluate", input.display());
    }
    let joint = levels == Levels::Joint && mode == CodingMode::Predictive;
    let cfg = EncoderConfig {
        bap_quant: quant,
        frame_rate: m.fps,
        sensitivity: joint.then(|| m.sensitivity()),
        ..Default::default()
    };
    let (bytes, e) = measure(&m, &cfg, mode).with_context(|| input.display().to_string())?;
    let n = m.frames.len() as f64;
    let bits = 8.0 * bytes.len() as f64;
    let kbps = bits / (n / m.fps) / 1000.0;
    if as_json {
        let v = json!({
            "file": input.display().to_string(),
            "mode": mode.as_str(),
            "quant": quant,
            "levels": if joint { "joint" } else { "nearest" },
            "frames": m.frames.len(),
            "fps": m.fps,
            "bytes": bytes.len(),
            "bits_per_frame": bits / n,
            "kbps": kbps,
            "max_error_cm": e.max_cm,
            "p99_error_cm": e.p99_cm,
            "mean_error_cm": e.mean_cm,
            "max_angle_error_deg": e.max_angle_deg,
        });
        say!("{}", serde_json::to_string(&v)?);
        return Ok(());
    }
    say!(
        "{}: {} frames at {} fps, {} mode, quant {quant}, {} levels",
        input.display(),
        m.frames.len(),
        m.fps,
        mode.as_str(),
        if joint { "joint" } else { "nearest" }
    );
    say!(
        "  bytes {}, {:.1} bits/frame, {:.2} kbps",
        bytes.len(),
        bits / n,
        kbps
    );
    say!(
        "  vertex error (3 cm shell, object space): max {:.4} cm, p99 {:.4} cm, mean {:.4} cm",
        e.max_cm,
        e.p99_cm,
        e.mean_cm
    );
    say!("  largest angle error {:.3} deg", e.max_angle_deg);
    Ok(())
}

pub fn inspect(input: &Path, as_json: bool) -> Result<()> {
    let bytes =
        std::fs::read(input).with_context(|| format!("{}: cannot read", input.display()))?;
    let mut dec = Decoder::new(bytes.as_slice());
    let mut intra_quants: Vec<u8> = Vec::new();
    let (mut plane_bits, mut intra_bits) = (0u64, 0u64);
    // coding_type of the intra planes seen: bit 0 predictive, bit 1 segment mode.
    let mut coding_types = 0u8;
    while let Some(info) = dec
        .next_frame_info()
        .with_context(|| input.display().to_string())?
    {
        if let Some(p) = info.plane {
            plane_bits += p.bits;
            if p.is_intra {
                intra_bits += p.bits;
                if let Some(i) = dec.core().intra_info() {
                    intra_quants.push(i.bap_quant);
                    coding_types |= 1 << i.coding_type.min(1);
                }
            }
        }
    }
    let core = dec.core();
    let stats = core.stats();
    let fps = core.frame_rate().map(|r| r.fps());
    let frames = stats.frames;
    let duration = fps.map(|f| frames as f64 / f);
    let bits = 8.0 * bytes.len() as f64;
    let kbps = duration.filter(|&d| d > 0.0).map(|d| bits / d / 1000.0);
    let intra = core.intra_info();
    let mode = match coding_types {
        2 => "segment",
        3 => "mixed",
        _ => "predictive",
    };
    // Segment mode waits for whole segments: 16 frames, plus coding time.
    let latency = match (coding_types & 2 != 0, fps) {
        (false, _) => "one frame (predictive mode: each plane decodes as it arrives)".to_owned(),
        (true, Some(f)) => format!(
            "one segment: {SEG_LENGTH} frames ({:.0} ms at {f:.3} fps) plus coding time",
            1000.0 * SEG_LENGTH as f64 / f
        ),
        (true, None) => format!("one segment: {SEG_LENGTH} frames plus coding time"),
    };
    let latency_frames = if coding_types & 2 != 0 { SEG_LENGTH } else { 1 };
    let mut quants = intra_quants.clone();
    quants.sort();
    quants.dedup();
    let groups: Vec<(u8, &str, Vec<u16>)> = GROUPS
        .iter()
        .filter_map(|g| {
            let ids: Vec<u16> = intra?.mask.in_group(g).map(|b| b.index()).collect();
            (!ids.is_empty()).then_some((g.number, g.name, ids))
        })
        .collect();
    if as_json {
        let v = json!({
            "file": input.display().to_string(),
            "mode": mode,
            "latency_frames": latency_frames,
            "latency_ms": fps.map(|f| 1000.0 * latency_frames as f64 / f),
            "bytes": bytes.len(),
            "frames": frames,
            "fps": fps,
            "duration_s": duration,
            "planes": stats.planes,
            "intra_planes": stats.intra_planes,
            "p_planes": stats.planes - stats.intra_planes,
            "skipped_frames": stats.skipped_frames,
            "plane_start_codes": stats.plane_start_codes,
            "placements": stats.placements,
            "bits_per_frame": if frames > 0 { bits / frames as f64 } else { 0.0 },
            "kbps": kbps,
            "intra_plane_bits": intra_bits,
            "p_plane_bits": plane_bits - intra_bits,
            "bap_quant": quants,
            "coded_baps": intra.map(|i| i.mask.count()).unwrap_or(0),
            "groups": groups.iter().map(|(n, name, ids)| json!({"group": n, "name": name, "baps": ids})).collect::<Vec<_>>(),
            "ranges": intra.filter(|i| i.coding_type == 0).map(|i| i.ranges.iter().map(|(id, r)| json!({"bap": id.index(), "name": id.info().name, "i_min": r[0], "i_max": r[1], "p_min": r[2], "p_max": r[3]})).collect::<Vec<_>>()),
        });
        say!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    say!(
        "{}: MPEG-4 FBA elementary stream, BAPs, {mode} mode",
        input.display()
    );
    say!("  bytes            {}", bytes.len());
    match (fps, duration) {
        (Some(f), Some(d)) => say!("  frames           {frames} at {f:.3} fps ({d:.2} s)"),
        _ => say!("  frames           {frames} (no frame rate sent)"),
    }
    say!(
        "  planes           {} ({} intra, {} P), {} skipped frames, {} plane start codes, {} placement records",
        stats.planes,
        stats.intra_planes,
        stats.planes - stats.intra_planes,
        stats.skipped_frames,
        stats.plane_start_codes,
        stats.placements
    );
    if frames > 0 {
        say!("  bits/frame       {:.1}", bits / frames as f64);
    }
    if let Some(k) = kbps {
        say!("  kbps             {k:.2}");
    }
    say!(
        "  intra/P bits     {intra_bits} / {}",
        plane_bits - intra_bits
    );
    say!(
        "  bap_quant        {}",
        quants
            .iter()
            .map(|q| q.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    say!("  latency          {latency}");
    if let Some(i) = intra {
        say!(
            "  coded BAPs       {} (last intra plane), per group:",
            i.mask.count()
        );
        for (n, name, ids) in &groups {
            let list = ids
                .iter()
                .map(|b| b.to_string())
                .collect::<Vec<_>>()
                .join(" ");
            say!("    {n:>2} {name:<20} {:>2}: {list}", ids.len());
        }
        if i.coding_type == 1 {
            return Ok(());
        }
        say!("  ranges (levels, last intra plane): BAP name i_min..i_max p_min..p_max");
        for (id, r) in &i.ranges {
            say!(
                "    {:>3} {:<28} {:>6}..{:<6} {:>6}..{:<6}",
                id.index(),
                id.info().name,
                r[0],
                r[1],
                r[2],
                r[3]
            );
        }
    }
    Ok(())
}

pub fn snapshot(
    input: &Path,
    output: &Path,
    frames: usize,
    bdp: Option<&Path>,
    follow: bool,
    bvh: &BvhInput,
) -> Result<()> {
    use fba_body::render::{Framing, SnapshotOptions, sample_frames, snapshot as render};
    if same_file(input, output) {
        bail!("{}: output would overwrite the input", output.display());
    }
    let mut m = read_motion(input, bvh)?;
    if bdp.is_some() || m.bdp.is_none() {
        m.bdp = find_bdp(input, bdp)?.or(m.bdp);
    }
    if m.frames.is_empty() {
        bail!("{}: no frames to draw", input.display());
    }
    let (skel, mesh) = crate::motion::body(m.bdp.as_ref());
    let held = hold_absent(&m.frames);
    let idx = sample_frames(held.len(), frames.clamp(1, 256));
    let poses: Vec<_> = idx
        .iter()
        .map(|&i| fba_body::pose::forward_kinematics(&skel, &held[i]))
        .collect();
    let opts = SnapshotOptions {
        framing: if follow {
            Framing::FollowRoot
        } else {
            Framing::Fixed
        },
        ..Default::default()
    };
    let img = render(&mesh, &skel, &poses, &opts).with_context(|| output.display().to_string())?;
    img.save_png(output)
        .with_context(|| format!("{}: cannot write", output.display()))?;
    say!(
        "{} -> {}: frames {} (front and side views), {}x{} pixels",
        input.display(),
        output.display(),
        idx.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        img.width,
        img.height
    );
    Ok(())
}
