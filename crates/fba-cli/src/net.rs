//! The networked commands: `fba serve`, `fba token`, `fba client` and `fba loadtest`.
//!
//! Thin over fba-relay (server, client, tokens) and fba-codec (encoder, plane splitter): they
//! parse options, read and write files, pace frames and print. The relay itself lives in
//! `crates/fba-relay`; the wire protocol is docs/PROTOCOL.md.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use bytes::Bytes;
use fba_codec::planes::{PlaneBits, PlaneSplitter, StreamAssembler};
use fba_codec::{Encoder, EncoderConfig};
use fba_core::BapFrame;
use fba_relay::client::{self, Receiver, Sender};
use fba_relay::frame::{
    self, ClientMsg, HEADER_BYTES, Hello, PLANE_INTRA, PLANE_START_CODE, Plane, ServerMsg, Wants,
};
use fba_relay::{Config, token};

/// Default listening address of `fba serve`.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:7000";
/// Default token lifetime of `fba token`, seconds.
pub const DEFAULT_TTL: u64 = 24 * 3600;
/// Bytes of a generated secret.
const SECRET_BYTES: usize = 32;
/// Messages a client may have in flight to the server before it flushes.
const CLIENT_BATCH: usize = 64;

pub(crate) fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

/// Reads a secret file (its bytes, without a trailing newline).
pub fn read_secret(path: &Path) -> Result<Vec<u8>> {
    let mut s = std::fs::read(path)
        .with_context(|| format!("{}: cannot read the secret", path.display()))?;
    while s.last().is_some_and(|b| b.is_ascii_whitespace()) {
        s.pop();
    }
    if s.len() < token::MIN_SECRET_BYTES {
        bail!(
            "{}: the secret must have at least {} bytes",
            path.display(),
            token::MIN_SECRET_BYTES
        );
    }
    Ok(s)
}

pub(crate) fn random_secret() -> Result<String> {
    let mut b = [0u8; SECRET_BYTES];
    let mut f = std::fs::File::open("/dev/urandom").context("cannot open /dev/urandom")?;
    std::io::Read::read_exact(&mut f, &mut b).context("cannot read /dev/urandom")?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Resolves on SIGINT or SIGTERM.
pub(crate) async fn interrupted() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let mut term = match signal(SignalKind::terminate()) {
            Ok(s) => s,
            Err(_) => return std::future::pending().await,
        };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// Options of `fba serve`.
pub struct ServeArgs {
    /// Address to listen on.
    pub listen: String,
    /// Secret file; `None`: a new random secret, written to a file the output names.
    pub secret: Option<PathBuf>,
    /// NATS URL for scale-out.
    pub nats: Option<String>,
    /// Messages per second per connection.
    pub max_messages_per_second: Option<u32>,
}

/// `fba serve`.
pub fn serve(a: ServeArgs, viewer: Option<Arc<dyn fba_relay::viewer::Viewer>>) -> Result<()> {
    let (secret, secret_path) = match &a.secret {
        Some(p) => (read_secret(p)?, p.clone()),
        None => {
            let s = random_secret()?;
            let p = std::env::temp_dir().join(format!("fba-relay-{}.secret", std::process::id()));
            std::fs::write(&p, &s).with_context(|| format!("{}: cannot write", p.display()))?;
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600));
            }
            eprintln!(
                "fba serve: no --secret given: generated one in {}",
                p.display()
            );
            (s.into_bytes(), p)
        }
    };
    let mut config = Config::new(secret.clone());
    config.nats_url = a.nats.clone();
    config.viewer = viewer;
    if let Some(n) = a.max_messages_per_second {
        config.max_messages_per_second = n;
    }
    let rt = runtime()?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(&a.listen)
            .await
            .with_context(|| format!("cannot listen on {}", a.listen))?;
        let addr = listener.local_addr()?;
        let viewer_token =
            token::issue(&secret, "lobby", "viewer", token::now_secs() + DEFAULT_TTL);
        println!(
            "fba relay listening on {addr}{}",
            match &a.nats {
                Some(u) => format!(", sharing rooms through NATS at {u}"),
                None => String::new(),
            }
        );
        println!("  relay protocol: ws://{addr}/ws   counters: http://{addr}/stats");
        println!(
            "  tokens: fba token --secret {} --room ROOM --name NAME",
            secret_path.display()
        );
        println!("  viewer of room lobby: http://{addr}/?room=lobby&token={viewer_token}");
        std::io::stdout().flush().ok();
        fba_relay::run(listener, config, interrupted())
            .await
            .context("relay")?;
        Ok(())
    })
}

/// `fba token`.
pub fn token_cmd(secret: &Path, room: &str, name: &str, ttl: u64) -> Result<()> {
    let s = read_secret(secret)?;
    println!("{}", token::issue(&s, room, name, token::now_secs() + ttl));
    Ok(())
}

/// Options of `fba client`.
pub struct ClientArgs {
    /// Server URL.
    pub server: String,
    /// Room.
    pub room: String,
    /// Participant name.
    pub name: String,
    /// Access token.
    pub token: String,
    /// Motion to publish.
    pub publish: Option<PathBuf>,
    /// Publish it again and again.
    pub looped: bool,
    /// Publish at most this rate (bandwidth-driven encoding).
    pub kbps: Option<f64>,
    /// Record a participant to this file.
    pub record: Option<PathBuf>,
    /// Whom to record (default: the first publisher heard).
    pub from: Option<String>,
}

fn now_us() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

pub(crate) fn plane_msg(seq: u32, p: &PlaneBits) -> ClientMsg {
    ClientMsg::Plane(Plane {
        seq,
        timestamp_us: now_us(),
        flags: (p.starts_with_start_code as u8 * PLANE_START_CODE)
            | (p.is_intra as u8 * PLANE_INTRA),
        pad_bits: p.pad_bits(),
        bits: Bytes::from(p.bytes.clone()),
    })
}

/// `fba client`.
pub fn client_cmd(a: ClientArgs) -> Result<()> {
    if a.publish.is_none() && a.record.is_none() {
        bail!("fba client: give --publish IN or --record OUT (or both)");
    }
    // Read the motion before connecting: a bad file fails before the room sees anyone.
    let source = match &a.publish {
        Some(p) => Some(Source::open(p, a.kbps, a.looped)?),
        None => None,
    };
    let rt = runtime()?;
    rt.block_on(async move {
        let bdp = source.as_ref().and_then(Source::bdp);
        let (tx, rx, welcome) =
            join("fba client", &a.server, &a.room, &a.name, &a.token, bdp).await?;
        let recorder = a.record.clone().map(|out| {
            let from = a.from.clone();
            let known = welcome.participants.clone();
            tokio::spawn(record(rx, out, from, known))
        });
        let publisher = source.map(|s| tokio::spawn(publish(tx, s)));
        // The publisher stops at a signal; the recorder handles signals itself (it completes
        // its file first).
        if let Some(p) = publisher {
            tokio::select! {
                r = p => r.context("publisher")??,
                _ = interrupted() => {}
            }
        }
        if let Some(r) = recorder {
            r.await.context("recorder")??;
        }
        Ok(())
    })
}

/// The planes to publish.
enum Source {
    /// The planes of an .fba file, as they are.
    Planes {
        planes: Vec<PlaneBits>,
        fps: f64,
        looped: bool,
        bdp: Option<String>,
    },
    /// Frames to encode live.
    Frames {
        frames: Vec<BapFrame>,
        fps: f64,
        looped: bool,
        kbps: Option<f64>,
        bdp: Option<String>,
    },
}

impl Source {
    /// The body definition (BDP JSON) of the motion, when it has one.
    fn bdp(&self) -> Option<String> {
        match self {
            Source::Planes { bdp, .. } | Source::Frames { bdp, .. } => bdp.clone(),
        }
    }

    fn open(path: &Path, kbps: Option<f64>, looped: bool) -> Result<Source> {
        let is_fba = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("fba"));
        if is_fba && kbps.is_none() {
            let bytes =
                std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
            let mut split = PlaneSplitter::new();
            let planes = split
                .push(&bytes)
                .with_context(|| path.display().to_string())?;
            let fps = split
                .decoder()
                .frame_rate()
                .map(|r| r.fps())
                .unwrap_or(fba_codec::DEFAULT_FRAME_RATE);
            if planes.is_empty() {
                bail!("{}: no planes", path.display());
            }
            let bdp = bdp_beside(path);
            return Ok(Source::Planes {
                planes,
                fps,
                looped,
                bdp,
            });
        }
        let m = crate::motion::read_motion(path, &crate::motion::BvhInput::default())?;
        if m.frames.is_empty() {
            bail!("{}: no frames", path.display());
        }
        let bdp = m
            .bdp
            .as_ref()
            .map(|b| b.to_json())
            .or_else(|| bdp_beside(path));
        Ok(Source::Frames {
            frames: m.frames,
            fps: m.fps,
            looped,
            kbps,
            bdp,
        })
    }
}

/// `NAME.bdp.json` beside `NAME.ext`, if there is one.
fn bdp_beside(path: &Path) -> Option<String> {
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    std::fs::read_to_string(path.with_file_name(format!("{stem}.bdp.json"))).ok()
}

/// Joins a relay room as `name`: the hello, the welcome, then the body definition (BDP JSON)
/// when the motion has one. Says so on standard error, prefixed with `who` (`fba client`).
pub(crate) async fn join(
    who: &str,
    server: &str,
    room: &str,
    name: &str,
    token: &str,
    bdp: Option<String>,
) -> Result<(Sender, Receiver, client::Welcome)> {
    let hello = Hello {
        room: room.into(),
        name: name.into(),
        token: token.into(),
        wants: Wants::AS_PUBLISHED,
    };
    let (mut tx, rx, welcome) =
        client::connect(server, hello, fba_relay::config::DEFAULT_MAX_MESSAGE_BYTES).await?;
    eprintln!(
        "{who}: joined room {room} as {name} (id {}), {} others there",
        welcome.you,
        welcome.participants.len()
    );
    if let Some(j) = bdp {
        tx.send(&ClientMsg::Bdp(Bytes::from(j))).await?;
    }
    Ok((tx, rx, welcome))
}

/// Publishes frames as they are made: the low-delay encoder codes each frame when it comes
/// (ranges and, with a target rate, the quantiser from the frames already seen, as a live
/// sender must) and its plane leaves as soon as it exists. `fba client --publish` of motion and
/// `fba chat --server` publish through it.
pub(crate) struct LivePublisher {
    enc: Encoder,
    split: PlaneSplitter,
    seq: u32,
}

impl LivePublisher {
    /// A publisher of frames at `fps`, within `kbps` kbit/s when given.
    pub(crate) fn new(fps: f64, kbps: Option<f64>) -> Result<LivePublisher> {
        let cfg = EncoderConfig {
            frame_rate: fps,
            target_kbps: kbps,
            low_delay: true,
            ..EncoderConfig::default()
        };
        Ok(LivePublisher {
            enc: Encoder::new(cfg)?,
            split: PlaneSplitter::new(),
            seq: 0,
        })
    }

    /// Codes `frame` and sends the planes it completes.
    pub(crate) async fn send_frame(&mut self, tx: &mut Sender, frame: &BapFrame) -> Result<()> {
        self.enc.push_frame(frame)?;
        let bytes = self.enc.take_bytes();
        send_planes(tx, &mut self.split, &mut self.seq, &bytes).await
    }

    /// Ends the stream (what the encoder still holds, and the end code); the planes sent in all.
    pub(crate) async fn finish(self, tx: &mut Sender) -> Result<u32> {
        let LivePublisher {
            enc,
            mut split,
            mut seq,
        } = self;
        let (rest, _) = enc.finish()?;
        send_planes(tx, &mut split, &mut seq, &rest).await?;
        Ok(seq)
    }
}

/// Splits `bytes` of a stream into planes and sends each, numbering them from `seq` on.
async fn send_planes(
    tx: &mut Sender,
    split: &mut PlaneSplitter,
    seq: &mut u32,
    bytes: &[u8],
) -> Result<()> {
    for p in split.push(bytes)? {
        tx.send(&plane_msg(*seq, &p)).await?;
        *seq = seq.wrapping_add(1);
    }
    Ok(())
}

/// Publishes at the frame rate: each plane at its frame's time.
async fn publish(mut tx: Sender, src: Source) -> Result<()> {
    let t0 = Instant::now();
    let mut seq = 0u32;
    let mut sent_frames = 0u64;
    let send_at = |frame: u64, fps: f64| t0 + Duration::from_secs_f64(frame as f64 / fps);
    match src {
        Source::Planes {
            planes,
            fps,
            looped,
            ..
        } => loop {
            let base = sent_frames;
            for p in &planes {
                tokio::time::sleep_until(send_at(base + p.frame as u64, fps).into()).await;
                tx.send(&plane_msg(seq, p)).await?;
                seq = seq.wrapping_add(1);
                sent_frames = base + (p.frame + 1) as u64;
            }
            if !looped {
                break;
            }
        },
        Source::Frames {
            frames,
            fps,
            looped,
            kbps,
            ..
        } => {
            // Live: each frame's plane leaves with the frame (no intra period of look-ahead).
            let mut live = LivePublisher::new(fps, kbps)?;
            for i in 0u64.. {
                if !looped && i as usize >= frames.len() {
                    break;
                }
                tokio::time::sleep_until(send_at(i, fps).into()).await;
                live.send_frame(&mut tx, &frames[i as usize % frames.len()])
                    .await?;
            }
            seq = live.finish(&mut tx).await?;
        }
    }
    eprintln!("fba client: published {seq} planes");
    tx.leave().await?;
    Ok(())
}

/// Records one participant's planes into `out` until the connection ends or a signal.
async fn record(
    mut rx: Receiver,
    out: PathBuf,
    from: Option<String>,
    known: Vec<frame::Participant>,
) -> Result<()> {
    let mut names: std::collections::HashMap<u16, String> =
        known.into_iter().map(|p| (p.id, p.name)).collect();
    let file =
        std::fs::File::create(&out).with_context(|| format!("{}: cannot create", out.display()))?;
    let mut w = std::io::BufWriter::new(file);
    let mut asm = StreamAssembler::new();
    let mut who: Option<u16> = None;
    let mut planes = 0u64;
    let mut last_seq: Option<u32> = None;
    let mut gaps = 0u64;
    let result = loop {
        let m = tokio::select! {
            m = rx.recv() => m,
            _ = interrupted() => break Ok(()),
        };
        match m {
            Ok(Some(ServerMsg::Join(p))) => {
                names.insert(p.id, p.name);
            }
            Ok(Some(ServerMsg::PeerPlane { publisher, plane })) => {
                let wanted = match (&from, who) {
                    (_, Some(w)) => w == publisher,
                    (Some(n), None) => names.get(&publisher) == Some(n),
                    (None, None) => true,
                };
                if !wanted || (who.is_none() && !plane.is_intra()) {
                    continue;
                }
                who = Some(publisher);
                if let Some(l) = last_seq {
                    if plane.seq != l.wrapping_add(1) {
                        gaps += 1;
                    }
                }
                last_seq = Some(plane.seq);
                asm.push_bits(
                    &plane.bits,
                    plane.bit_len(),
                    plane.flags & PLANE_START_CODE != 0,
                );
                // Flushed plane by plane: the file grows as the stream arrives.
                w.write_all(&asm.take_complete_bytes())?;
                w.flush()?;
                planes += 1;
            }
            Ok(Some(_)) => {}
            Ok(None) => break Ok(()),
            Err(e) => break Err(e),
        }
    };
    w.write_all(&asm.finish())?;
    w.flush()?;
    eprintln!(
        "fba client: recorded {planes} planes{} into {}{}",
        who.and_then(|id| names.get(&id))
            .map(|n| format!(" of {n}"))
            .unwrap_or_default(),
        out.display(),
        if gaps > 0 {
            format!(" ({gaps} gaps: planes were dropped)")
        } else {
            String::new()
        }
    );
    result.map_err(Into::into)
}

/// Options of `fba loadtest`.
pub struct LoadArgs {
    /// Relay URL.
    pub server: String,
    /// Secret file (for the participants' tokens).
    pub secret: PathBuf,
    /// Publishers (each also receives everyone else).
    pub publishers: usize,
    /// Receive-only participants.
    pub subscribers: usize,
    /// Seconds to run.
    pub seconds: f64,
    /// Frames per second of each publisher.
    pub fps: f64,
    /// Saturated fan-out: one publisher sends `size`-byte messages as fast as it can.
    pub saturate: bool,
    /// Message size in saturated mode.
    pub size: usize,
    /// The same pattern through this NATS server directly, as the baseline.
    pub nats: Option<String>,
}

/// What one side of a load run measured.
#[derive(Default)]
struct Tally {
    deliveries: u64,
    latencies_us: Vec<u32>,
}

fn percentile(sorted: &[u32], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i] as f64 / 1000.0
}

fn report(what: &str, t: &mut Tally, seconds: f64) {
    t.latencies_us.sort_unstable();
    println!(
        "{what:<7} deliveries/s {:>10.0}   latency ms p50 {:.3} p90 {:.3} p99 {:.3}   ({} deliveries)",
        t.deliveries as f64 / seconds,
        percentile(&t.latencies_us, 0.5),
        percentile(&t.latencies_us, 0.9),
        percentile(&t.latencies_us, 0.99),
        t.deliveries
    );
}

/// Reads the relay's `/stats`.
async fn relay_stats(server: &str) -> Option<serde_json::Value> {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let host = server.split("://").last()?.split('/').next()?.to_string();
    let mut s = tokio::net::TcpStream::connect(&host).await.ok()?;
    s.write_all(format!("GET /stats HTTP/1.0\r\nHost: {host}\r\n\r\n").as_bytes())
        .await
        .ok()?;
    let mut buf = Vec::new();
    s.read_to_end(&mut buf).await.ok()?;
    let text = String::from_utf8_lossy(&buf);
    serde_json::from_str(text.split("\r\n\r\n").nth(1)?).ok()
}

/// The planes of the synthetic motion (fba_core::demo), encoded once.
fn demo_planes(fps: f64) -> Result<Vec<Bytes>> {
    let frames =
        fba_core::demo::demo_motion(fba_core::demo::DemoBody::Subset66, (fps * 10.0) as u32, fps);
    let (bytes, _) = fba_codec::encode(
        &frames,
        &EncoderConfig {
            frame_rate: fps,
            ..Default::default()
        },
    )?;
    let planes = PlaneSplitter::new().push(&bytes)?;
    // Encoded client plane messages with timestamp 0 (patched at send time).
    Ok(planes
        .iter()
        .enumerate()
        .map(|(i, p)| frame::encode_client(&plane_msg(i as u32, p)))
        .collect())
}

/// Timestamp offset inside a client `plane` message: header, then `u32 seq`.
const TS_AT: usize = HEADER_BYTES + 4;

fn stamp(msg: &Bytes, seq: u32) -> Bytes {
    let mut v = msg.to_vec();
    v[HEADER_BYTES..HEADER_BYTES + 4].copy_from_slice(&seq.to_le_bytes());
    v[TS_AT..TS_AT + 8].copy_from_slice(&now_us().to_le_bytes());
    Bytes::from(v)
}

/// The timestamp of a server `plane` message (header, u16 publisher, u32 seq, u64 ts).
fn ts_of_peer(b: &[u8]) -> Option<u64> {
    let at = HEADER_BYTES + 2 + 4;
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// `fba loadtest`.
pub fn loadtest(a: LoadArgs) -> Result<()> {
    let secret = read_secret(&a.secret)?;
    let rt = runtime()?;
    rt.block_on(async move {
        let before = relay_stats(&a.server).await;
        let mut relay = if a.saturate {
            relay_saturated(&a, &secret).await?
        } else {
            relay_room(&a, &secret).await?
        };
        let after = relay_stats(&a.server).await;
        if a.saturate {
            println!(
                "saturated fan-out: 1 publisher, {} subscribers, {}-byte messages, {} s",
                a.subscribers, a.size, a.seconds
            );
        } else {
            println!(
                "room: {} publishers at {} fps (everyone receives everyone) + {} subscribers, {} s",
                a.publishers, a.fps, a.subscribers, a.seconds
            );
        }
        report("relay", &mut relay, a.seconds);
        if let (Some(b), Some(f)) = (&before, &after) {
            let d = |k: &str| f[k].as_u64().unwrap_or(0) - b[k].as_u64().unwrap_or(0);
            println!(
                "relay   drops {}   deliveries counted by the relay {}   resident memory {:.1} MiB",
                d("drops"),
                d("deliveries"),
                f["resident_bytes"].as_u64().unwrap_or(0) as f64 / (1 << 20) as f64
            );
        }
        if let Some(url) = &a.nats {
            let mut n = if a.saturate {
                nats_saturated(&a, url).await?
            } else {
                nats_room(&a, url).await?
            };
            report("nats", &mut n, a.seconds);
        }
        Ok(())
    })
}

async fn join_load(a: &LoadArgs, secret: &[u8], name: &str) -> Result<(Sender, Receiver, u16)> {
    let room = "loadtest";
    let hello = Hello {
        room: room.into(),
        name: name.into(),
        token: token::issue(secret, room, name, token::now_secs() + 3600),
        wants: Wants::AS_PUBLISHED,
    };
    let (tx, rx, w) = client::connect(
        &a.server,
        hello,
        fba_relay::config::DEFAULT_MAX_MESSAGE_BYTES,
    )
    .await?;
    Ok((tx, rx, w.you))
}

/// Counts planes until `stop`; records latencies after `warm`.
/// When publisher `i` of `n` sends its `k`-th frame at `fps`, from `start` until `stop`: the
/// publishers spread over the frame interval, as independent clients would be. The relay run and
/// the nats-server baseline use the same schedule, so they carry the same message pattern.
fn schedule(
    i: usize,
    n: usize,
    fps: f64,
    start: Instant,
    stop: Instant,
) -> impl Iterator<Item = (u64, Instant)> {
    let offset = Duration::from_secs_f64(i as f64 / n as f64 / fps);
    (0u64..)
        .map(move |k| (k, start + offset + Duration::from_secs_f64(k as f64 / fps)))
        .take_while(move |&(_, at)| at < stop)
}

async fn count(mut rx: Receiver, stop: Instant, warm: Instant, latency: bool) -> Tally {
    let mut t = Tally::default();
    loop {
        let left = stop.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        let m = match tokio::time::timeout(left, rx.recv_raw()).await {
            Ok(Ok(Some(m))) => m,
            _ => break,
        };
        if m.len() > 1 && m[1] == frame::Kind::PeerPlane as u8 {
            t.deliveries += 1;
            if latency && Instant::now() >= warm {
                if let Some(ts) = ts_of_peer(&m) {
                    t.latencies_us
                        .push(now_us().saturating_sub(ts).min(u32::MAX as u64) as u32);
                }
            }
        }
    }
    t
}

fn merge(ts: Vec<Tally>) -> Tally {
    let mut all = Tally::default();
    for t in ts {
        all.deliveries += t.deliveries;
        all.latencies_us.extend(t.latencies_us);
    }
    all
}

async fn relay_room(a: &LoadArgs, secret: &[u8]) -> Result<Tally> {
    let planes = Arc::new(demo_planes(a.fps)?);
    let mut senders = Vec::new();
    let mut receivers = Vec::new();
    for i in 0..a.publishers {
        let (tx, rx, _) = join_load(a, secret, &format!("p{i}")).await?;
        senders.push(tx);
        receivers.push(rx);
    }
    let mut quiet = Vec::new();
    for i in 0..a.subscribers {
        let (tx, rx, _) = join_load(a, secret, &format!("s{i}")).await?;
        receivers.push(rx);
        quiet.push(tx);
    }
    let start = Instant::now() + Duration::from_millis(200);
    let stop = start + Duration::from_secs_f64(a.seconds);
    let warm = start + Duration::from_secs(1);
    let counters: Vec<_> = receivers
        .into_iter()
        .map(|rx| tokio::spawn(count(rx, stop, warm, true)))
        .collect();
    let n = a.publishers.max(1);
    let fps = a.fps;
    let pubs: Vec<_> = senders
        .into_iter()
        .enumerate()
        .map(|(i, mut tx)| {
            let planes = planes.clone();
            tokio::spawn(async move {
                for (k, at) in schedule(i, n, fps, start, stop) {
                    tokio::time::sleep_until(at.into()).await;
                    let msg = stamp(&planes[k as usize % planes.len()], k as u32);
                    if tx.send_raw(msg).await.is_err() {
                        break;
                    }
                }
                tx
            })
        })
        .collect();
    let mut keep = Vec::new();
    for p in pubs {
        keep.push(p.await?);
    }
    let mut ts = Vec::new();
    for c in counters {
        ts.push(c.await?);
    }
    for tx in keep.into_iter().chain(quiet) {
        let _ = tx.leave().await;
    }
    Ok(merge(ts))
}

/// A 64-byte (or `size`) plane message flagged intra, so that a dropped one costs only itself.
fn saturated_msg(size: usize) -> Bytes {
    let bits_len = size
        .saturating_sub(HEADER_BYTES + frame::PLANE_HEAD_BYTES)
        .max(4);
    let mut bits = vec![0x55u8; bits_len];
    bits[..4].copy_from_slice(&[0, 0, 1, 0xBB]);
    frame::encode_client(&ClientMsg::Plane(Plane {
        seq: 0,
        timestamp_us: 0,
        flags: PLANE_START_CODE | PLANE_INTRA,
        pad_bits: 0,
        bits: Bytes::from(bits),
    }))
}

async fn relay_saturated(a: &LoadArgs, secret: &[u8]) -> Result<Tally> {
    let (mut tx, _prx, _) = join_load(a, secret, "pub").await?;
    let mut receivers = Vec::new();
    let mut keep = Vec::new();
    for i in 0..a.subscribers {
        let (stx, rx, _) = join_load(a, secret, &format!("s{i}")).await?;
        receivers.push(rx);
        keep.push(stx);
    }
    let start = Instant::now();
    let stop = start + Duration::from_secs_f64(a.seconds);
    let counters: Vec<_> = receivers
        .into_iter()
        .map(|rx| tokio::spawn(count(rx, stop, start, false)))
        .collect();
    let msg = saturated_msg(a.size);
    let publisher = tokio::spawn(async move {
        let mut n = 0u64;
        while Instant::now() < stop {
            for _ in 0..CLIENT_BATCH {
                if tx.feed_raw(msg.clone()).await.is_err() {
                    return n;
                }
                n += 1;
            }
            if tx.flush().await.is_err() {
                return n;
            }
        }
        let _ = tx.leave().await;
        n
    });
    let sent = publisher.await?;
    let mut ts = Vec::new();
    for c in counters {
        ts.push(c.await?);
    }
    println!(
        "relay   published {:.0} messages/s",
        sent as f64 / a.seconds
    );
    for k in keep {
        let _ = k.leave().await;
    }
    Ok(merge(ts))
}

async fn nats_room(a: &LoadArgs, url: &str) -> Result<Tally> {
    use futures_util::StreamExt;
    let planes = Arc::new(demo_planes(a.fps)?);
    let subject = "fba.loadtest.room";
    let mut clients = Vec::new();
    let mut subs = Vec::new();
    for _ in 0..a.publishers + a.subscribers {
        let c = async_nats::ConnectOptions::new()
            .no_echo()
            .connect(url)
            .await?;
        subs.push(c.subscribe(subject).await?);
        clients.push(c);
    }
    for c in &clients {
        c.flush().await?;
    }
    let start = Instant::now() + Duration::from_millis(200);
    let stop = start + Duration::from_secs_f64(a.seconds);
    let warm = start + Duration::from_secs(1);
    let counters: Vec<_> = subs
        .into_iter()
        .map(|mut s| {
            tokio::spawn(async move {
                let mut t = Tally::default();
                loop {
                    let left = stop.saturating_duration_since(Instant::now());
                    let Ok(Some(m)) = tokio::time::timeout(left, s.next()).await else {
                        break;
                    };
                    t.deliveries += 1;
                    if Instant::now() >= warm {
                        if let Some(ts) = m.payload.get(TS_AT..TS_AT + 8) {
                            let ts = u64::from_le_bytes(ts.try_into().unwrap_or([0; 8]));
                            t.latencies_us
                                .push(now_us().saturating_sub(ts).min(u32::MAX as u64) as u32);
                        }
                    }
                }
                t
            })
        })
        .collect();
    let n = a.publishers.max(1);
    let fps = a.fps;
    let pubs: Vec<_> = clients
        .into_iter()
        .take(a.publishers)
        .enumerate()
        .map(|(i, c)| {
            let planes = planes.clone();
            tokio::spawn(async move {
                for (k, at) in schedule(i, n, fps, start, stop) {
                    tokio::time::sleep_until(at.into()).await;
                    let msg = stamp(&planes[k as usize % planes.len()], k as u32);
                    if c.publish(subject, msg).await.is_err() {
                        break;
                    }
                    let _ = c.flush().await;
                }
            })
        })
        .collect();
    for p in pubs {
        p.await?;
    }
    let mut ts = Vec::new();
    for c in counters {
        ts.push(c.await?);
    }
    Ok(merge(ts))
}

async fn nats_saturated(a: &LoadArgs, url: &str) -> Result<Tally> {
    use futures_util::StreamExt;
    let subject = "fba.loadtest.fanout";
    let mut subs = Vec::new();
    let mut keep = Vec::new();
    for _ in 0..a.subscribers {
        let c = async_nats::connect(url).await?;
        subs.push(c.subscribe(subject).await?);
        c.flush().await?;
        keep.push(c);
    }
    let p = async_nats::connect(url).await?;
    let start = Instant::now();
    let stop = start + Duration::from_secs_f64(a.seconds);
    let counters: Vec<_> = subs
        .into_iter()
        .map(|mut s| {
            tokio::spawn(async move {
                let mut t = Tally::default();
                loop {
                    let left = stop.saturating_duration_since(Instant::now());
                    let Ok(Some(_)) = tokio::time::timeout(left, s.next()).await else {
                        break;
                    };
                    t.deliveries += 1;
                }
                t
            })
        })
        .collect();
    let msg = Bytes::from(vec![0x55u8; a.size]);
    let mut sent = 0u64;
    while Instant::now() < stop {
        for _ in 0..CLIENT_BATCH {
            p.publish(subject, msg.clone()).await?;
            sent += 1;
        }
    }
    let mut ts = Vec::new();
    for c in counters {
        ts.push(c.await?);
    }
    println!(
        "nats    published {:.0} messages/s",
        sent as f64 / a.seconds
    );
    drop(keep);
    Ok(merge(ts))
}
