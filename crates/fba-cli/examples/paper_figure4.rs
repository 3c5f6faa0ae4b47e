//! The paper's Figure 4: bit rate against the global quantiser, for the MPEG-4 `bap_pred_scale`
//! table (`QuantScaling::Standard`) and the paper's linear scaling (`QuantScaling::Linear`,
//! step = Quantum(i) · Q), with and without BAP masking.
//!
//! ```sh
//! cargo run --release -p fba-cli --example paper_figure4 [-- --corpus DIR --out DIR]
//! ```
//!
//! Defaults: the 27 Bandai Namco clips at `../shared/data/bvh/bandai_namco` (relative to the
//! repository root) and `docs/figures`. Without the corpus it uses the built-in demo motion
//! (186 BAPs, 250 frames at 25 fps) and says so.
//!
//! For every Q in 1..=31, both scalings and two masking modes it encodes every clip and sums
//! the bytes; kbps = Σ 8·bytes / Σ duration / 1000 (`docs/EVALUATION.md`). Masking codes only
//! the BAPs that move: a BAP whose values stay within one step (at that Q and scaling) of its
//! first value is left out. The Standard streams are decoded and their largest angle error is
//! measured; the Linear streams cannot be decoded by a standard decoder (DECISIONS §1), so their
//! error is the quantiser's bound, half a step (the bound is printed for Standard too, as a
//! check). Writes `figure4_rate_vs_quant.svg` and `figure4_rate_vs_error.svg`.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use fba_codec::quant::QuantScaling;
use fba_codec::{EncoderConfig, decode, encode};
use fba_core::bap::FULL_TURN;
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::frame::hold_absent;
use fba_core::{BapFrame, BapMask, Unit};
use fba_formats::retarget::{RetargetOptions, Side, bvh_to_bap};
use fba_formats::{read_bap, read_bvh};
use plotters::prelude::*;

const QS: std::ops::RangeInclusive<u8> = 1..=31;
const SCALINGS: [QuantScaling; 2] = [QuantScaling::Standard, QuantScaling::Linear];
/// Degrees per BAP angle unit (1e-5 rad).
const DEG_PER_UNIT: f64 = 1e-5 * 180.0 / std::f64::consts::PI;

/// One clip: held frames (every BAP set in every frame) and its frame rate.
struct Clip {
    name: String,
    frames: Vec<BapFrame>,
    fps: f64,
}

impl Clip {
    fn seconds(&self) -> f64 {
        self.frames.len() as f64 / self.fps
    }

    /// The BAPs the clip animates (set in its last, held frame).
    fn animated(&self) -> BapMask {
        self.frames.last().map(|f| *f.mask()).unwrap_or_default()
    }

    /// Largest |v − v_first| of every BAP, by slot.
    fn spans(&self) -> Vec<i64> {
        let mut span = vec![0i64; fba_core::NUM_BAPS];
        let first = &self.frames[0];
        for f in &self.frames {
            for (id, v) in f.iter() {
                let d = (v as i64 - first.value_or_default(id) as i64).abs();
                span[id.slot()] = span[id.slot()].max(d);
            }
        }
        span
    }

    /// Largest |v| of every BAP, by slot.
    fn peaks(&self) -> Vec<i64> {
        let mut peak = vec![0i64; fba_core::NUM_BAPS];
        for f in &self.frames {
            for (id, v) in f.iter() {
                peak[id.slot()] = peak[id.slot()].max((v as i64).abs());
            }
        }
        peak
    }
}

/// One encode: bytes, and for Standard the measured errors.
#[derive(Clone, Copy, Default)]
struct Cell {
    bytes: u64,
    /// Largest angle error over all BAPs of the input, degrees (Standard only).
    angle_deg: f64,
    /// Largest angle error over the coded BAPs only, degrees (Standard only).
    coded_angle_deg: f64,
    /// Largest root-translation error, mm (Standard only).
    mm: f64,
    /// Quantiser bound: half the largest step of a coded angle BAP, degrees.
    bound_deg: f64,
    /// BAPs coded / left out by the mask.
    coded: u64,
    left_out: u64,
    clipped: u64,
    wrapped: u64,
}

impl Cell {
    fn add(&mut self, o: &Cell) {
        self.bytes += o.bytes;
        self.angle_deg = self.angle_deg.max(o.angle_deg);
        self.coded_angle_deg = self.coded_angle_deg.max(o.coded_angle_deg);
        self.mm = self.mm.max(o.mm);
        self.bound_deg = self.bound_deg.max(o.bound_deg);
        self.coded += o.coded;
        self.left_out += o.left_out;
        self.clipped += o.clipped;
        self.wrapped += o.wrapped;
    }
}

/// Which BAPs are coded.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Masking {
    /// Every BAP the input animates.
    None,
    /// The BAPs that move: left out when every value stays within one step of the first.
    Moving,
    /// Left out only when every value stays within half a step of 0: such a BAP quantises to
    /// level 0 in every plane, so leaving it out decodes to the same 0 (no extra error).
    OffZero,
}

const MASKINGS: [Masking; 3] = [Masking::None, Masking::Moving, Masking::OffZero];

/// Index of a cell: [q − 1][scaling][masking].
type Grid = Vec<[[Cell; 3]; 2]>;

fn empty_grid() -> Grid {
    vec![[[Cell::default(); 3]; 2]; QS.count()]
}

/// An angle difference in BAP units, taken modulo a full turn (the encoder may wrap).
fn angle_diff(a: i64, b: i64) -> f64 {
    let d = (a - b) as f64;
    (d - (d / FULL_TURN).round() * FULL_TURN).abs()
}

fn run_clip(clip: &Clip) -> Result<Grid, String> {
    let animated = clip.animated();
    let span = clip.spans();
    let peak = clip.peaks();
    let mut grid = empty_grid();
    for q in QS {
        for (si, &scaling) in SCALINGS.iter().enumerate() {
            for (mi, &masking) in MASKINGS.iter().enumerate() {
                let mut mask = animated;
                for id in animated.iter() {
                    let step = scaling.qstep(id, q);
                    let out = match masking {
                        Masking::None => false,
                        Masking::Moving => span[id.slot()] <= step,
                        Masking::OffZero => peak[id.slot()] <= step / 2,
                    };
                    if out {
                        mask.remove(id);
                    }
                }
                let cfg = EncoderConfig {
                    bap_quant: q,
                    frame_rate: clip.fps,
                    mask: (masking != Masking::None).then_some(mask),
                    scaling,
                    ..Default::default()
                };
                let (bytes, report) =
                    encode(&clip.frames, &cfg).map_err(|e| format!("{}: {e}", clip.name))?;
                let bound = mask
                    .iter()
                    .filter(|id| id.info().unit == Unit::Angle)
                    .map(|id| (scaling.qstep(id, q) / 2) as f64 * DEG_PER_UNIT)
                    .fold(0.0, f64::max);
                let mut cell = Cell {
                    bytes: bytes.len() as u64,
                    bound_deg: bound,
                    coded: mask.count() as u64,
                    left_out: (animated.count() - mask.count()) as u64,
                    clipped: report.clipped,
                    wrapped: report.wrapped,
                    ..Default::default()
                };
                if scaling == QuantScaling::Standard {
                    let back = decode(&bytes).map_err(|e| format!("{}: decode: {e}", clip.name))?;
                    if back.frames.len() != clip.frames.len() {
                        return Err(format!(
                            "{}: {} frames decoded of {}",
                            clip.name,
                            back.frames.len(),
                            clip.frames.len()
                        ));
                    }
                    for (a, b) in clip.frames.iter().zip(&back.frames) {
                        for (id, v) in a.iter() {
                            let got = b.value_or_default(id) as i64;
                            match id.info().unit {
                                Unit::Angle => {
                                    let e = angle_diff(got, v as i64) * DEG_PER_UNIT;
                                    cell.angle_deg = cell.angle_deg.max(e);
                                    if mask.contains(id) {
                                        cell.coded_angle_deg = cell.coded_angle_deg.max(e);
                                    }
                                }
                                Unit::Millimetre => {
                                    cell.mm = cell.mm.max((got - v as i64).abs() as f64);
                                }
                                Unit::Extension => {}
                            }
                        }
                    }
                }
                grid[q as usize - 1][si][mi] = cell;
            }
        }
    }
    Ok(grid)
}

fn load_corpus(dir: &Path) -> Result<Vec<Clip>, String> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("bvh") | Some("bap")
            )
        })
        .collect();
    paths.sort();
    let mut clips = Vec::new();
    for p in paths {
        let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let (frames, fps) = if p.extension().is_some_and(|e| e == "bvh") {
            let bvh = read_bvh(&text).map_err(|e| format!("{}: {e}", p.display()))?;
            let opts = RetargetOptions {
                side: if name.to_ascii_lowercase().contains("right") {
                    Side::Right
                } else {
                    Side::Left
                },
                ..Default::default()
            };
            let r = bvh_to_bap(&bvh, &opts).map_err(|e| format!("{}: {e}", p.display()))?;
            (r.frames, r.fps)
        } else {
            let f = read_bap(&text).map_err(|e| format!("{}: {e}", p.display()))?;
            (f.frames, f.frame_rate)
        };
        if frames.is_empty() {
            continue;
        }
        clips.push(Clip {
            name,
            frames: hold_absent(&frames),
            fps,
        });
    }
    Ok(clips)
}

/// A curve: label, scaling index, masking index, colour.
type Curve = (&'static str, usize, usize, RGBColor);

const BLUE: RGBColor = RGBColor(0, 90, 181);
const RED: RGBColor = RGBColor(220, 50, 32);
const LIGHT_BLUE: RGBColor = RGBColor(100, 170, 235);
const ORANGE: RGBColor = RGBColor(240, 140, 40);

/// Figure 1: no masking and the "moving BAPs" masking.
const CURVES_Q: [Curve; 4] = [
    ("bap_pred_scale, masked (moving BAPs)", 0, 1, LIGHT_BLUE),
    ("linear, masked (moving BAPs)", 1, 1, ORANGE),
    ("bap_pred_scale (standard), all BAPs", 0, 0, BLUE),
    ("linear, step × Q (paper), all BAPs", 1, 0, RED),
];

/// Figure 2: no masking and the lossless "off zero" masking (the "moving" masking has no
/// comparable error: a left-out BAP decodes as 0).
const CURVES_E: [Curve; 4] = [
    ("bap_pred_scale, masked (BAPs off zero)", 0, 2, LIGHT_BLUE),
    ("linear, masked (BAPs off zero)", 1, 2, ORANGE),
    ("bap_pred_scale (standard), all BAPs", 0, 0, BLUE),
    ("linear, step × Q (paper), all BAPs", 1, 0, RED),
];

fn kbps(c: &Cell, seconds: f64) -> f64 {
    8.0 * c.bytes as f64 / seconds / 1000.0
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draws one figure; `x` maps (Q, cell) to the abscissa.
fn plot(
    path: &Path,
    grid: &Grid,
    seconds: f64,
    title: &str,
    curves: &[Curve],
    by_error: bool,
    note: &[&str],
) -> DrawResult {
    let x_of = |q: u8, c: &Cell| if by_error { c.bound_deg } else { q as f64 };
    let root = SVGBackend::new(path, (900, 580)).into_drawing_area();
    root.fill(&WHITE)?;
    let cells = || {
        curves
            .iter()
            .flat_map(|&(_, si, mi, _)| QS.map(move |q| (q, &grid[q as usize - 1][si][mi])))
    };
    let ymax = cells().map(|(_, c)| kbps(c, seconds)).fold(0.0, f64::max);
    let ymax = (ymax / 2.0).ceil() * 2.0;
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, ("sans-serif", 20))
        .margin(18)
        .x_label_area_size(50)
        .y_label_area_size(60);
    // The two coordinate types (linear, log) share one drawing routine.
    macro_rules! finish {
        ($chart:expr, $x_desc:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc($x_desc)
                .x_labels(if by_error { 30 } else { 16 })
                .x_label_formatter(&|x: &f64| {
                    if by_error {
                        // Label only 1, 2 and 5 of each decade.
                        let mantissa = x / 10f64.powf(x.log10().floor());
                        if [1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 0.01) {
                            let s = format!("{x:.2}");
                            s.trim_end_matches('0').trim_end_matches('.').to_string()
                        } else {
                            String::new()
                        }
                    } else {
                        format!("{x:.0}")
                    }
                })
                .y_desc("bit rate (kbit/s)")
                .y_labels(ymax as usize + 1)
                .y_label_formatter(&|y| format!("{y:.0}"))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .light_line_style(if by_error {
                    WHITE
                } else {
                    RGBColor(235, 235, 235)
                })
                .draw()?;
            for &(label, si, mi, colour) in curves {
                let pts: Vec<(f64, f64)> = QS
                    .map(|q| {
                        let c = &grid[q as usize - 1][si][mi];
                        (x_of(q, c), kbps(c, seconds))
                    })
                    .collect();
                let width = if mi == 0 { 3 } else { 2 };
                // Unmasked linear on top with bigger crosses: at equal steps it coincides with
                // the standard curve.
                let size = if mi == 0 { 6 } else { 4 };
                let line = ShapeStyle::from(colour).stroke_width(width);
                let series = chart.draw_series(LineSeries::new(pts.clone(), line))?;
                if si == 0 {
                    series.label(label).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(-6, 0), (18, 0)], line)
                            + Circle::new((6, 0), 3, ShapeStyle::from(colour).filled())
                    });
                    chart.draw_series(
                        pts.iter()
                            .map(|&p| Circle::new(p, 3, ShapeStyle::from(colour).filled())),
                    )?;
                } else {
                    series.label(label).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(-6, 0), (18, 0)], line)
                            + Cross::new((6, 0), size, ShapeStyle::from(colour).stroke_width(2))
                    });
                    chart.draw_series(
                        pts.iter().map(|&p| {
                            Cross::new(p, size, ShapeStyle::from(colour).stroke_width(2))
                        }),
                    )?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .margin(12)
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .draw()?;
        }};
    }
    if by_error {
        let xmin = cells()
            .map(|(_, c)| c.bound_deg)
            .fold(f64::INFINITY, f64::min)
            * 0.8;
        let xmax = cells().map(|(_, c)| c.bound_deg).fold(0.0, f64::max) * 1.25;
        let chart = builder.build_cartesian_2d((xmin..xmax).log_scale(), 0.0..ymax)?;
        finish!(
            chart,
            "largest angle error = half the largest step (degrees, log scale)"
        );
    } else {
        let chart = builder.build_cartesian_2d(0.0..32.0, 0.0..ymax)?;
        finish!(chart, "global quantiser Q (bap_quant)");
    }
    for (i, line) in note.iter().enumerate() {
        root.draw(&Text::new(
            line.to_string(),
            (96, 448 + 18 * i as i32),
            ("sans-serif", 14).into_font().color(&RGBColor(60, 60, 60)),
        ))?;
    }
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let repo = repo.canonicalize().unwrap_or(repo);
    let mut corpus = repo.join("../shared/data/bvh/bandai_namco");
    let mut out = repo.join("docs/figures");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--corpus" => corpus = args.next().ok_or("--corpus needs a directory")?.into(),
            "--out" => out = args.next().ok_or("--out needs a directory")?.into(),
            "-h" | "--help" => {
                println!("paper_figure4 [--corpus DIR] [--out DIR]");
                return Ok(());
            }
            _ => return Err(format!("unknown argument {a}").into()),
        }
    }

    let t0 = Instant::now();
    let (clips, what) = if corpus.is_dir() {
        let corpus = corpus.canonicalize().unwrap_or(corpus);
        let clips = load_corpus(&corpus)?;
        if clips.is_empty() {
            return Err(format!("{}: no .bvh or .bap clips", corpus.display()).into());
        }
        let what = format!("{} clips of {}", clips.len(), corpus.display());
        (clips, what)
    } else {
        println!(
            "{}: not found; using the built-in demo motion (DemoBody::Full, 250 frames at 25 fps)",
            corpus.display()
        );
        let clip = Clip {
            name: "demo".into(),
            frames: hold_absent(&demo_motion(DemoBody::Full, 250, 25.0)),
            fps: 25.0,
        };
        (vec![clip], "the built-in demo motion".to_string())
    };
    let frames: usize = clips.iter().map(|c| c.frames.len()).sum();
    let seconds: f64 = clips.iter().map(Clip::seconds).sum();
    let tracks: usize = clips.iter().map(|c| c.animated().count()).sum();
    println!(
        "corpus: {what}: {frames} frames, {seconds:.1} s, {tracks} animated BAP tracks \
         (loaded in {:.1} s)",
        t0.elapsed().as_secs_f64()
    );

    // Clips in parallel, one worker per core.
    let total = Mutex::new(empty_grid());
    let next = AtomicUsize::new(0);
    let failure = Mutex::new(None::<String>);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(clip) = clips.get(i) else { break };
                    match run_clip(clip) {
                        Ok(g) => {
                            let mut t = total.lock().unwrap();
                            for (a, b) in t.iter_mut().zip(&g) {
                                for (a, b) in a.iter_mut().zip(b) {
                                    for (a, b) in a.iter_mut().zip(b) {
                                        a.add(b);
                                    }
                                }
                            }
                        }
                        Err(e) => {
                            *failure.lock().unwrap() = Some(e);
                            break;
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().unwrap() {
        return Err(e.into());
    }
    let grid = total.into_inner().unwrap();
    println!(
        "encoded {} streams in {:.1} s\n",
        clips.len() * QS.count() * SCALINGS.len() * MASKINGS.len(),
        t0.elapsed().as_secs_f64()
    );

    println!(
        "kbps = Σ 8·bytes / Σ duration / 1000. 'mask' = code only the BAPs that move (left out \
         when within one step of the first value). Max angle error in degrees: standard = \
         measured on the decoded stream (every input angle, no mask); linear = the quantiser's \
         bound, half the largest step of a coded angle BAP (its streams cannot be decoded).\n"
    );
    println!(
        "| Q | scale std | scale lin | kbps std | kbps lin | kbps std+mask | kbps lin+mask \
         | max err std (°) | max err lin (°) |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for q in QS {
        let r = &grid[q as usize - 1];
        println!(
            "| {q} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} |",
            QuantScaling::Standard.scale(q),
            QuantScaling::Linear.scale(q),
            kbps(&r[0][0], seconds),
            kbps(&r[1][0], seconds),
            kbps(&r[0][1], seconds),
            kbps(&r[1][1], seconds),
            r[0][0].angle_deg,
            r[1][0].bound_deg,
        );
    }

    println!(
        "\nMasking detail. 'left out' = BAP tracks left out over the corpus (of {tracks}). \
         'moving' = the masking above; its decoded error is over every input angle (a left-out \
         BAP decodes as 0, the default posture) and over the coded BAPs only. 'off zero' = \
         leave out only BAPs within half a step of 0 throughout (decodes the same as coding \
         them). 'bound std' = half the largest step, for comparison with the measured error.\n"
    );
    println!(
        "| Q | left out moving std / lin | moving std decoded: all / coded (°) \
         | left out off-zero std / lin | kbps std off-zero | kbps lin off-zero \
         | off-zero std decoded (°) | bound std (°) |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
    for q in QS {
        let r = &grid[q as usize - 1];
        println!(
            "| {q} | {} / {} | {:.3} / {:.3} | {} / {} | {:.2} | {:.2} | {:.3} | {:.3} |",
            r[0][1].left_out,
            r[1][1].left_out,
            r[0][1].angle_deg,
            r[0][1].coded_angle_deg,
            r[0][2].left_out,
            r[1][2].left_out,
            kbps(&r[0][2], seconds),
            kbps(&r[1][2], seconds),
            r[0][2].angle_deg,
            r[0][0].bound_deg,
        );
    }
    let all = || grid.iter().flat_map(|r| r.iter().flatten());
    let clipped: u64 = all().map(|c| c.clipped).sum();
    let wrapped: u64 = all().map(|c| c.wrapped).sum();
    let mm = grid.iter().map(|r| r[0][0].mm).fold(0.0, f64::max);
    println!(
        "\nover all {} encodes: {clipped} values clipped, {wrapped} angles wrapped; largest root \
         translation error (standard, no mask, any Q): {mm} mm",
        clips.len() * QS.count() * SCALINGS.len() * MASKINGS.len()
    );
    for q in QS {
        for (si, s) in ["standard", "linear"].iter().enumerate() {
            for (mi, m) in ["no mask", "moving", "off zero"].iter().enumerate() {
                let c = &grid[q as usize - 1][si][mi];
                if c.clipped > 0 {
                    println!("  clipped: Q {q}, {s}, {m}: {}", c.clipped);
                }
            }
        }
    }

    // Equal error: where both tables reach the same scale, the steps are the same.
    println!("\nscales both tables reach (the same steps), no mask:");
    println!("| scale | standard Q | linear Q | bytes standard | bytes linear | kbps |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for q in QS {
        let s = QuantScaling::Standard.scale(q);
        if s <= 31 {
            let std = &grid[q as usize - 1][0][0];
            let lin = &grid[s as usize - 1][1][0];
            println!(
                "| {s} | {q} | {s} | {} | {} | {:.3} |",
                std.bytes,
                lin.bytes,
                kbps(std, seconds)
            );
        }
    }

    std::fs::create_dir_all(&out)?;
    let f1 = out.join("figure4_rate_vs_quant.svg");
    let f2 = out.join("figure4_rate_vs_error.svg");
    let short = if clips.len() > 1 {
        format!("{} clips, {:.0} s", clips.len(), seconds)
    } else {
        "demo motion".to_string()
    };
    plot(
        &f1,
        &grid,
        seconds,
        &format!("Bit rate vs global quantiser Q ({short})"),
        &CURVES_Q,
        false,
        &[
            "At equal Q the table's steps are up to 4.1× coarser (scale 127 vs 31),",
            "so this view favours bap_pred_scale: compare at equal error instead.",
        ],
    )?;
    plot(
        &f2,
        &grid,
        seconds,
        &format!("Bit rate vs largest angle error ({short})"),
        &CURVES_E,
        true,
        &[
            "Where both reach the same step, the streams are the same size to the byte;",
            "linear stops at scale 31, bap_pred_scale goes on to 127 (lower rates, larger error).",
        ],
    )?;
    println!(
        "\nwrote {} and {} ({:.1} s in all)",
        f1.display(),
        f2.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
