//! `fba`: the command line over the fba libraries. Thin: parsing, printing, exit codes.
//!
//! Exit status: 0 on success, 1 for bad arguments or bad input (one line naming the file and
//! the position), 2 for internal errors.

mod commands;
mod corpus;
mod motion;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// MPEG-4 body animation (FBA/BAP) at very low bit rates.
#[derive(Parser, Debug)]
#[command(name = "fba", version, about, long_about = None)]
struct Cli {
    /// What to do; without one, `fba` runs `demo`.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Encode a built-in full-body motion at several quantisers and print size and error.
    Demo {
        /// Seconds of motion.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Frames per second.
        #[arg(long, default_value_t = 25.0)]
        fps: f64,
        /// Animate only the 66-BAP subset (a 22-joint mocap skeleton) instead of all 186.
        #[arg(long)]
        subset: bool,
    },
    /// Encode motion (.bap text or .bvh motion capture) into an FBA elementary stream (.fba).
    ///
    /// From BVH, the skeleton is retargeted onto H-Anim and the body it defines is written
    /// beside the output as OUT.bdp.json.
    Encode {
        /// Input .bap or .bvh file.
        input: PathBuf,
        /// Output .fba file.
        #[arg(short, long)]
        output: PathBuf,
        /// Global quantiser bap_quant, 0 (unquantised) to 31 (coarsest).
        #[arg(short, long, default_value_t = fba_codec::DEFAULT_BAP_QUANT, value_parser = clap::value_parser!(u8).range(0..=31))]
        quant: u8,
        /// Frames from one intra plane to the next [default: one second of frames].
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        intra_period: Option<u32>,
        /// Code frames equal to the previous one after quantisation as skipped frames.
        #[arg(long)]
        skip_unchanged: bool,
        /// Leave out plane start codes (the layout of the reference-derived encoder).
        #[arg(long)]
        no_plane_start_codes: bool,
        /// Frame rate to code, overriding the input's.
        #[arg(long)]
        fps: Option<f64>,
        /// Bandwidth-driven encoding: stay within N kbit/s (per intra period: leaves out the
        /// BAPs that do not move, picks the finest quantiser that fits; below what quantiser 31
        /// reaches, skips held frames and drops the BAPs that move the body least).
        #[arg(long, value_name = "N", conflicts_with = "max_error")]
        kbps: Option<f64>,
        /// The smallest stream whose 99th-percentile vertex error (3 cm shell, object space)
        /// stays under CM centimetres (searches the quantiser).
        #[arg(long, value_name = "CM")]
        max_error: Option<f64>,
        #[command(flatten)]
        bvh: BvhArgs,
    },
    /// Decode an FBA elementary stream into .bap text, .bvh, or a skinned .glb.
    Decode {
        /// Input .fba file.
        input: PathBuf,
        /// Output .bap, .bvh or .glb file.
        #[arg(short, long)]
        output: PathBuf,
        /// The body (.bdp.json) [default: INPUT.bdp.json beside the input when present, else the
        /// generic default body].
        #[arg(long)]
        bdp: Option<PathBuf>,
        /// Write Greta-compatible .bap text (at most 295 mask entries, no comments).
        #[arg(long)]
        greta: bool,
    },
    /// Convert motion between .bvh, .bap and .glb without coding it.
    ///
    /// BVH to .bap also writes OUT.bdp.json (the body built from the BVH skeleton); .bap to BVH
    /// uses it (or --bdp), so BVH -> .bap -> BVH reproduces the source.
    Convert {
        /// Input .bvh or .bap file.
        input: PathBuf,
        /// Output .bap, .bvh or .glb file.
        output: PathBuf,
        /// The body for .bap input [default: INPUT.bdp.json when present].
        #[arg(long)]
        bdp: Option<PathBuf>,
        #[command(flatten)]
        bvh: BvhArgs,
    },
    /// Encode and decode a motion and report size and error (virtual vertices, object space).
    ///
    /// With --corpus DIR: every .bvh and .bap file under DIR against the baselines of
    /// docs/EVALUATION.md (raw floats, the paper's masked floats, plain MPEG-4, zstd -19 and
    /// xz -9 of the text, fba's default, a bap_quant sweep, rate-control targets and the
    /// entropy floor), per clip and in total.
    Eval {
        /// Input .bvh or .bap file (not with --corpus).
        #[arg(required_unless_present = "corpus", conflicts_with = "corpus")]
        input: Option<PathBuf>,
        /// Evaluate every .bvh and .bap file under this directory (recursively) with every
        /// baseline; files that cannot be read or retargeted are skipped with a note.
        #[arg(long, value_name = "DIR")]
        corpus: Option<PathBuf>,
        /// Global quantiser bap_quant (with --corpus: of fba_default, plain_mpeg4 and
        /// entropy_floor).
        #[arg(short, long, default_value_t = fba_codec::DEFAULT_BAP_QUANT, value_parser = clap::value_parser!(u8).range(0..=31))]
        quant: u8,
        /// Print JSON instead of text (with --corpus: one object per line per clip and method,
        /// then one total per method).
        #[arg(long)]
        json: bool,
        /// With --corpus: write rd.svg, rd_max.svg (error against kbit/s) and summary.md here.
        #[arg(long, value_name = "DIR", requires = "corpus")]
        report: Option<PathBuf>,
        #[command(flatten)]
        bvh: BvhArgs,
    },
    /// Draw the skinned body at evenly spaced frames, front and side views, into a PNG.
    Snapshot {
        /// Input .fba, .bvh or .bap file.
        input: PathBuf,
        /// Output .png file.
        #[arg(short, long)]
        output: PathBuf,
        /// Number of frames to draw.
        #[arg(long, default_value_t = 6)]
        frames: usize,
        /// The body (.bdp.json) [default: INPUT.bdp.json when present].
        #[arg(long)]
        bdp: Option<PathBuf>,
        /// Centre each frame on the body instead of one fixed framing for the whole motion.
        #[arg(long)]
        follow: bool,
        #[command(flatten)]
        bvh: BvhArgs,
    },
    /// Describe an FBA elementary stream: frames, planes, sizes, masks, ranges.
    Inspect {
        /// Input .fba file.
        input: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Options for BVH input.
#[derive(clap::Args, Debug, Clone)]
struct BvhArgs {
    /// Joint map file for BVH input: `SOURCE HANIM` per line, `SOURCE -` to leave one out.
    #[arg(long)]
    map: Option<PathBuf>,
    /// Metres per BVH unit [default: guessed from the skeleton's size, e.g. 0.01 for cm].
    #[arg(long)]
    scale: Option<f64>,
    /// Which hand a BVH of one hand with side-less names is [default: from the file name].
    #[arg(long, value_parser = ["left", "right"])]
    side: Option<String>,
}

impl BvhArgs {
    fn input(&self) -> motion::BvhInput {
        motion::BvhInput {
            map: self.map.clone(),
            scale: self.scale,
            side: self.side.as_deref().map(|s| {
                if s == "right" {
                    fba_formats::retarget::Side::Right
                } else {
                    fba_formats::retarget::Side::Left
                }
            }),
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    std::panic::set_hook(Box::new(|info| {
        eprintln!("fba: internal error: {info}");
        eprintln!("fba: this is a bug; please report it with the command and input that caused it");
    }));
    let result = std::panic::catch_unwind(|| run(cli));
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("fba: {e:#}");
            ExitCode::from(1)
        }
        Err(_) => ExitCode::from(2),
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let command = cli.command.unwrap_or(Command::Demo {
        seconds: 10.0,
        fps: 25.0,
        subset: false,
    });
    match command {
        Command::Demo {
            seconds,
            fps,
            subset,
        } => commands::demo(seconds, fps, subset),
        Command::Encode {
            input,
            output,
            quant,
            intra_period,
            skip_unchanged,
            no_plane_start_codes,
            fps,
            kbps,
            max_error,
            bvh,
        } => commands::encode(
            &input,
            &output,
            quant,
            intra_period,
            skip_unchanged,
            !no_plane_start_codes,
            fps,
            &bvh.input(),
            commands::RateArgs { kbps, max_error },
        ),
        Command::Decode {
            input,
            output,
            bdp,
            greta,
        } => commands::decode(&input, &output, bdp.as_deref(), greta),
        Command::Convert {
            input,
            output,
            bdp,
            bvh,
        } => commands::convert(&input, &output, bdp.as_deref(), &bvh.input()),
        Command::Eval {
            input,
            corpus,
            quant,
            json,
            report,
            bvh,
        } => match (corpus, input) {
            (Some(dir), _) => corpus::eval_corpus(&corpus::CorpusOptions {
                dir: &dir,
                quant,
                json,
                report: report.as_deref(),
                bvh: &bvh.input(),
            }),
            // clap drops `requires` when the input, which conflicts with --corpus, is given.
            (None, Some(_)) if report.is_some() => anyhow::bail!("--report needs --corpus DIR"),
            (None, Some(input)) => commands::eval(&input, quant, json, &bvh.input()),
            (None, None) => anyhow::bail!("fba eval: give an input file or --corpus DIR"),
        },
        Command::Snapshot {
            input,
            output,
            frames,
            bdp,
            follow,
            bvh,
        } => commands::snapshot(
            &input,
            &output,
            frames,
            bdp.as_deref(),
            follow,
            &bvh.input(),
        ),
        Command::Inspect { input, json } => commands::inspect(&input, json),
    }
}
