//! `fba`: the command line over the fba libraries. Thin: parsing, printing, exit codes.
//!
//! Exit status: 0 on success, 1 for bad arguments or bad input (one line naming the file and
//! the position), 2 for internal errors.

mod animate;
mod chat;
mod commands;
mod corpus;
mod motion;
mod net;
mod track;
mod viewer_feed;
mod world;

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
    /// The demo world: three live avatars (walking, chatting, tracked) in a relay room, with
    /// the viewer's URL and a table of kbps and error per avatar (--codec: the codec table).
    ///
    /// Starts a relay in the process on 127.0.0.1 (--port, or a free port when it is taken)
    /// and puts three avatars into room `demo`: one walking a circle (motor skills), one
    /// chatting actor replaying a built-in conversation, one driven through the IK by synthetic
    /// trackers, each coded live by the bandwidth-driven encoder. Prints the browser viewer's
    /// URL and, every second, the kbit/s a subscriber receives and the p99 vertex error (cm) of
    /// the decoded stream against each avatar's source frames. Ctrl-C (or --seconds) ends it
    /// with a summary. Nothing to download; all traffic stays on 127.0.0.1.
    ///
    /// With --codec: a built-in motion encoded at several quantisers, size and error per
    /// quantiser.
    Demo {
        /// Print the codec table (several quantisers, size and error) instead of the world.
        #[arg(long)]
        codec: bool,
        /// Seconds to run [default: until Ctrl-C; with --codec, 10 s of motion].
        #[arg(long)]
        seconds: Option<f64>,
        /// Frames per second (the world: 5 to 60).
        #[arg(long, default_value_t = 25.0)]
        fps: f64,
        /// With --codec: animate only the 66-BAP subset (a 22-joint mocap skeleton) instead of
        /// all 186.
        #[arg(long, requires = "codec")]
        subset: bool,
        /// The relay's port; a free one when it is taken.
        #[arg(long, default_value_t = world::DEFAULT_PORT, conflicts_with = "codec")]
        port: u16,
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
        /// Frames from one intra plane to the next [default: 4 s of frames; with --kbps 2 s;
        /// with --low-delay and no --kbps 1 s].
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
        /// Coding mode: predictive (frame by frame) or segment (16-frame DCT segments, one
        /// segment of latency).
        #[arg(long, value_enum, default_value_t = commands::CodingMode::Predictive)]
        mode: commands::CodingMode,
        /// Low delay (predictive mode): write each frame's plane as the frame comes, choosing
        /// ranges and, with --kbps, the quantiser from the frames already seen, as a live sender
        /// must. Without it (--offline) the encoder looks ahead one intra period.
        #[arg(long, conflicts_with = "offline")]
        low_delay: bool,
        /// Offline (the default): look ahead one intra period, choosing ranges and, with
        /// --kbps, the quantiser, mask and subsampling from the period's own frames.
        #[arg(long)]
        offline: bool,
        /// How each frame's quantised levels are picked (predictive mode): joint, for the
        /// smallest error on the body (object space), or nearest, each BAP rounded alone.
        #[arg(long, value_enum, default_value_t = commands::Levels::Joint)]
        levels: commands::Levels,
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
        /// Coding mode of a single-file eval (--corpus evaluates both modes).
        #[arg(long, value_enum, default_value_t = commands::CodingMode::Predictive)]
        mode: commands::CodingMode,
        /// Level choice of a single-file eval, as `fba encode --levels` (--corpus: fba's rows
        /// joint, plain_mpeg4 nearest).
        #[arg(long, value_enum, default_value_t = commands::Levels::Joint)]
        levels: commands::Levels,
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
    /// Run a motor skill (walk, pick, breathe, bend) and write the body's BAPs.
    Animate {
        #[command(flatten)]
        args: animate::AnimateArgs,
        /// Output .fba, .bvh, .bap or .glb file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Talk with the autonomous actor: lines from standard input, replies on standard output,
    /// its body (gestures, gaze, idle behaviour) written as BAPs.
    ///
    /// Offline, each reply is performed to its end before the next line is read, and the same
    /// seed and lines give the same motion (-o). With --server the actor is live in a relay
    /// room: it runs in real time at --fps (idle behaviour between turns), each frame coded by
    /// the low-delay encoder and sent at once, so a viewer of the room sees it; a line is
    /// answered as soon as it is typed and the gestures start with the next frame. At the end
    /// of input (or when the actor closes the conversation) it finishes the last reply and an
    /// idle moment, then leaves the room; Ctrl-C leaves at once. -o then writes the frames it
    /// published.
    Chat {
        /// Seed: the same seed and lines replay the same conversation and motion.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// An Eliza script to use instead of the built-in one.
        #[arg(long)]
        script: Option<PathBuf>,
        /// Frames per second of the body.
        #[arg(long, default_value_t = 25.0)]
        fps: f64,
        /// Output .fba, .bvh, .bap or .glb file of the body's motion.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Perform live in a room of this relay (ws://host:port), frame by frame.
        #[arg(long, requires_all = ["room", "token"])]
        server: Option<String>,
        /// Relay room.
        #[arg(long, requires = "server")]
        room: Option<String>,
        /// Access token for the room (`fba token`).
        #[arg(long, requires = "server")]
        token: Option<String>,
        /// Participant name in the room.
        #[arg(long, default_value = "actor")]
        name: String,
        /// Publish at most N kbit/s (bandwidth-driven encoding).
        #[arg(long, value_name = "N", requires = "server")]
        kbps: Option<f64>,
    },
    /// Drive the body from 6-DOF trackers through full-body IK: a JSON-lines file, live VMC
    /// (OSC over UDP), or readings synthesised from a BVH clip.
    Track(track::TrackArgs),
    /// Describe an FBA elementary stream: frames, planes, sizes, masks, ranges.
    Inspect {
        /// Input .fba file.
        input: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run a relay: rooms of participants sending each other their streams, the browser
    /// viewer at `/`, counters at `/stats` (docs/PROTOCOL.md).
    Serve {
        /// Address to listen on.
        #[arg(long, default_value = net::DEFAULT_LISTEN)]
        listen: String,
        /// File with the secret access tokens are made with [default: a new random one, in a
        /// file the output names].
        #[arg(long)]
        secret: Option<PathBuf>,
        /// Share rooms with other relay nodes through this NATS server (nats://host:port).
        #[arg(long)]
        nats: Option<String>,
        /// Messages per second a connection may send.
        #[arg(long)]
        max_messages_per_second: Option<u32>,
    },
    /// Print an access token for a room and a participant name.
    Token {
        /// The relay's secret file.
        #[arg(long)]
        secret: PathBuf,
        /// Room.
        #[arg(long)]
        room: String,
        /// Participant name.
        #[arg(long)]
        name: String,
        /// Seconds the token is valid.
        #[arg(long, default_value_t = net::DEFAULT_TTL)]
        ttl: u64,
    },
    /// Join a room of a relay: publish a motion live at its frame rate, record a participant,
    /// or both.
    Client {
        /// Relay URL (ws://host:port).
        #[arg(long)]
        server: String,
        /// Room.
        #[arg(long)]
        room: String,
        /// Participant name.
        #[arg(long)]
        name: String,
        /// Access token (`fba token`).
        #[arg(long)]
        token: String,
        /// Motion to publish (.bvh, .bap or .fba).
        #[arg(long)]
        publish: Option<PathBuf>,
        /// Publish the motion again and again.
        #[arg(long)]
        r#loop: bool,
        /// Publish at most N kbit/s (bandwidth-driven encoding).
        #[arg(long, value_name = "N")]
        kbps: Option<f64>,
        /// Record a participant's stream into this .fba file (until the connection ends or
        /// SIGINT/SIGTERM, which complete the file).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Whom to record [default: the first participant heard].
        #[arg(long)]
        from: Option<String>,
    },
    /// Load a relay with synthetic participants; measure deliveries, latency, drops, memory,
    /// and the same pattern through nats-server as the baseline.
    Loadtest {
        /// Relay URL (ws://host:port).
        #[arg(long)]
        server: String,
        /// The relay's secret file (for the participants' tokens).
        #[arg(long)]
        secret: PathBuf,
        /// Publishers (each also receives everyone else).
        #[arg(long, default_value_t = 10)]
        publishers: usize,
        /// Receive-only participants.
        #[arg(long, default_value_t = 0)]
        subscribers: usize,
        /// Seconds to run.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Frames per second of each publisher.
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// Saturated fan-out: one publisher sends SIZE-byte messages as fast as it can.
        #[arg(long)]
        saturate: bool,
        /// Message size for --saturate.
        #[arg(long, default_value_t = 64)]
        size: usize,
        /// Run the same pattern through this NATS server too (nats://host:port).
        #[arg(long)]
        nats: Option<String>,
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
        codec: false,
        seconds: None,
        fps: 25.0,
        subset: false,
        port: world::DEFAULT_PORT,
    });
    match command {
        Command::Demo {
            codec: true,
            seconds,
            fps,
            subset,
            ..
        } => commands::demo(seconds.unwrap_or(10.0), fps, subset),
        Command::Demo {
            seconds, fps, port, ..
        } => world::demo_world(world::WorldArgs { seconds, fps, port }),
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
            mode,
            low_delay,
            offline: _,
            levels,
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
            commands::RateArgs {
                kbps,
                max_error,
                mode,
                low_delay,
                levels,
            },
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
            mode,
            levels,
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
            (None, Some(input)) => commands::eval(&input, quant, mode, levels, json, &bvh.input()),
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
        Command::Serve {
            listen,
            secret,
            nats,
            max_messages_per_second,
        } => net::serve(
            net::ServeArgs {
                listen,
                secret,
                nats,
                max_messages_per_second,
            },
            Some(viewer_feed::viewer()),
        ),
        Command::Token {
            secret,
            room,
            name,
            ttl,
        } => net::token_cmd(&secret, &room, &name, ttl),
        Command::Client {
            server,
            room,
            name,
            token,
            publish,
            r#loop,
            kbps,
            record,
            from,
        } => net::client_cmd(net::ClientArgs {
            server,
            room,
            name,
            token,
            publish,
            looped: r#loop,
            kbps,
            record,
            from,
        }),
        Command::Loadtest {
            server,
            secret,
            publishers,
            subscribers,
            seconds,
            fps,
            saturate,
            size,
            nats,
        } => net::loadtest(net::LoadArgs {
            server,
            secret,
            publishers,
            subscribers,
            seconds,
            fps,
            saturate,
            size,
            nats,
        }),
        Command::Track(args) => track::run(&args),
        Command::Animate { args, output } => animate::animate(&args, &output),
        Command::Chat {
            seed,
            script,
            fps,
            output,
            server,
            room,
            token,
            name,
            kbps,
        } => chat::chat(
            seed,
            script.as_deref(),
            output.as_deref(),
            fps,
            match (server, room, token) {
                (Some(server), Some(room), Some(token)) => Some(chat::Publish {
                    server,
                    room,
                    name,
                    token,
                    kbps,
                }),
                _ => None,
            },
        ),
    }
}
