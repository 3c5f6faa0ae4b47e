//! The subcommands. Each reads its inputs, calls the libraries, prints a summary.

use anyhow::{Context, Result, bail};
use fba_codec::{
    Decoder, EncodeReport, EncoderConfig, decode as decode_bytes, encode as encode_frames,
};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::frame::hold_absent;
use fba_core::{BapFrame, GROUPS, Unit};
use fba_formats::{BapFile, WriteOptions, read_bap_from, write_bap};
use serde_json::json;
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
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

fn read_bap_file(path: &Path) -> Result<BapFile> {
    let f = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let file = read_bap_from(BufReader::new(f)).with_context(|| path.display().to_string())?;
    for w in &file.warnings {
        eprintln!("fba: warning: {}: {w}", path.display());
    }
    Ok(file)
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
    let mut notes = Vec::new();
    if r.clipped > 0 {
        notes.push(format!(
            "{} values clipped: outside every codable range",
            r.clipped
        ));
    }
    if r.wrapped > 0 {
        notes.push(format!(
            "{} angles wrapped to (-pi, pi] (the same rotation)",
            r.wrapped
        ));
    }
    if r.quant_fallbacks > 0 {
        notes.push(format!(
            "{} intra periods coded at quant 1: quant 0 cannot hold their values",
            r.quant_fallbacks
        ));
    }
    if r.overflow_intra > 0 {
        notes.push(format!(
            "{} intra planes added where a frame-to-frame change overflowed the P range",
            r.overflow_intra
        ));
    }
    if r.placements > 0 {
        notes.push(format!(
            "{} placement records re-base the root translation (DECISIONS 1b)",
            r.placements
        ));
    }
    notes
}

pub fn encode(
    input: &Path,
    output: &Path,
    quant: u8,
    intra_period: Option<u32>,
    skip: bool,
    starts: bool,
    fps: Option<f64>,
) -> Result<()> {
    if same_file(input, output) {
        bail!("{}: output would overwrite the input", output.display());
    }
    let file = read_bap_file(input)?;
    let frame_rate = fps.unwrap_or(file.frame_rate);
    let cfg = EncoderConfig {
        bap_quant: quant,
        intra_period,
        frame_rate,
        plane_start_codes: starts,
        skip_unchanged: skip,
        mask: None,
    };
    let (bytes, report) =
        encode_frames(&file.frames, &cfg).with_context(|| input.display().to_string())?;
    write_file(output, &bytes)?;
    let n = file.frames.len().max(1) as f64;
    let baps = hold_absent(&file.frames)
        .last()
        .map(|f| f.mask().count())
        .unwrap_or(0);
    say!(
        "{} -> {}: {} frames at {} fps, {} BAPs, quant {}, {} bytes, {:.1} bits/frame, {:.2} kbps, {} planes ({} intra, {} skipped frames)",
        input.display(),
        output.display(),
        file.frames.len(),
        frame_rate,
        baps,
        quant,
        bytes.len(),
        8.0 * bytes.len() as f64 / n,
        8.0 * bytes.len() as f64 * frame_rate / n / 1000.0,
        report.planes,
        report.intra_planes,
        report.skipped_frames
    );
    for note in report_notes(&report) {
        eprintln!("fba: note: {note}");
    }
    Ok(())
}

pub fn decode(input: &Path, output: &Path, greta: bool, name: Option<String>) -> Result<()> {
    if same_file(input, output) {
        bail!("{}: output would overwrite the input", output.display());
    }
    let f = File::open(input).with_context(|| format!("{}: cannot open", input.display()))?;
    let mut dec = Decoder::new(BufReader::new(f));
    let mut frames = Vec::new();
    while let Some(frame) = dec
        .next_frame()
        .with_context(|| input.display().to_string())?
    {
        frames.push(frame);
    }
    let fps = match dec.core().frame_rate() {
        Some(r) => r.fps(),
        None => {
            eprintln!(
                "fba: warning: {}: the stream sends no frame rate; writing {} fps",
                input.display(),
                fba_codec::DEFAULT_FRAME_RATE
            );
            fba_codec::DEFAULT_FRAME_RATE
        }
    };
    let name = name.unwrap_or_else(|| {
        output
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "fba".into())
    });
    let text = write_bap(
        &BapFile::new(name, fps, frames),
        &WriteOptions {
            greta,
            version: None,
        },
    )
    .with_context(|| output.display().to_string())?;
    write_file(output, text.as_bytes())?;
    say!(
        "{} -> {}: {} frames at {} fps",
        input.display(),
        output.display(),
        dec.core().stats().frames,
        fps
    );
    Ok(())
}

pub fn inspect(input: &Path, as_json: bool) -> Result<()> {
    let bytes =
        std::fs::read(input).with_context(|| format!("{}: cannot read", input.display()))?;
    let mut dec = Decoder::new(bytes.as_slice());
    let mut intra_quants: Vec<u8> = Vec::new();
    let (mut plane_bits, mut intra_bits) = (0u64, 0u64);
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
            "mode": "predictive",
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
            "ranges": intra.map(|i| i.ranges.iter().map(|(id, r)| json!({"bap": id.index(), "name": id.info().name, "i_min": r[0], "i_max": r[1], "p_min": r[2], "p_max": r[3]})).collect::<Vec<_>>()),
        });
        say!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    say!(
        "{}: MPEG-4 FBA elementary stream, BAPs, predictive mode",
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
    say!("  latency          one frame (predictive mode)");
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
