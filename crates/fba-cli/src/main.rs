//! `fba`: the command line over the fba libraries. Thin: parsing, printing, exit codes.
//!
//! Exit status: 0 on success, 1 for bad arguments or bad input (one line naming the file and
//! the position), 2 for internal errors.

mod commands;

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
    /// Encode a .bap text file into an FBA elementary stream (.fba).
    Encode {
        /// Input .bap file.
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
        /// Frame rate to code, overriding the file's header.
        #[arg(long)]
        fps: Option<f64>,
    },
    /// Decode an FBA elementary stream into a .bap text file.
    Decode {
        /// Input .fba file.
        input: PathBuf,
        /// Output .bap file.
        #[arg(short, long)]
        output: PathBuf,
        /// Write Greta-compatible text (at most 295 mask entries, no comments).
        #[arg(long)]
        greta: bool,
        /// Name field of the .bap header [default: the output file's stem].
        #[arg(long)]
        name: Option<String>,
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
        } => commands::encode(
            &input,
            &output,
            quant,
            intra_period,
            skip_unchanged,
            !no_plane_start_codes,
            fps,
        ),
        Command::Decode {
            input,
            output,
            greta,
            name,
        } => commands::decode(&input, &output, greta, name),
        Command::Inspect { input, json } => commands::inspect(&input, json),
    }
}
