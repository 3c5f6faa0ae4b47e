//! The relay over real loopback sockets: round trip, late join, slow subscribers, refusals,
//! per-subscriber bandwidth, two nodes over a real nats-server. Every test is bounded in time.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use bytes::Bytes;
use fba_codec::planes::{PlaneBits, PlaneSplitter, StreamAssembler};
use fba_codec::{EncoderConfig, decode, encode};
use fba_core::BapFrame;
use fba_core::demo::{DemoBody, demo_motion};
use fba_relay::client::{self, ClientError, Receiver, Sender};
use fba_relay::config::code;
use fba_relay::frame::{
    self, ClientMsg, HEADER_BYTES, Hello, PLANE_INTRA, PLANE_START_CODE, Plane, ServerMsg, Wants,
};
use fba_relay::{Config, token};
use tokio::net::TcpListener;
use tokio::sync::oneshot;

const SECRET: &[u8] = b"test secret of at least sixteen bytes";
const LIMIT: Duration = Duration::from_secs(60);
const MAX: usize = fba_relay::config::DEFAULT_MAX_MESSAGE_BYTES;

struct Node {
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

impl Node {
    fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }
    async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        let _ = tokio::time::timeout(Duration::from_secs(5), self.task).await;
    }
    async fn stats(&self) -> serde_json::Value {
        use tokio::io::{AsyncReadExt, AsyncWriteExt};
        let mut s = tokio::net::TcpStream::connect(self.addr).await.unwrap();
        s.write_all(b"GET /stats HTTP/1.0\r\nHost: x\r\n\r\n")
            .await
            .unwrap();
        let mut buf = Vec::new();
        s.read_to_end(&mut buf).await.unwrap();
        let text = String::from_utf8_lossy(&buf);
        let body = text.split("\r\n\r\n").nth(1).unwrap_or("{}");
        serde_json::from_str(body).unwrap()
    }
}

async fn start(mut config: Config) -> Node {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = oneshot::channel();
    config.secret = SECRET.to_vec();
    let task = tokio::spawn(async move {
        fba_relay::run(listener, config, async {
            let _ = rx.await;
        })
        .await
        .unwrap();
    });
    Node {
        addr,
        stop: Some(tx),
        task,
    }
}

fn cfg() -> Config {
    let mut c = Config::new(SECRET.to_vec());
    c.max_messages_per_second = 1_000_000;
    c
}

fn hello(room: &str, name: &str) -> Hello {
    Hello {
        room: room.into(),
        name: name.into(),
        token: token::issue(SECRET, room, name, token::now_secs() + 600),
        wants: Wants::AS_PUBLISHED,
    }
}

async fn join(node: &Node, room: &str, name: &str) -> (Sender, Receiver, client::Welcome) {
    client::connect(&node.url(), hello(room, name), MAX)
        .await
        .unwrap()
}

/// A motion, its stream and the stream's planes.
fn motion(frames: u32) -> (Vec<u8>, Vec<PlaneBits>, Vec<BapFrame>) {
    let f = demo_motion(DemoBody::Subset66, frames, 30.0);
    let cfg = EncoderConfig {
        frame_rate: 30.0,
        ..Default::default()
    };
    let (bytes, _) = encode(&f, &cfg).unwrap();
    let planes = PlaneSplitter::new().push(&bytes).unwrap();
    let decoded = decode(&bytes).unwrap().frames;
    (bytes, planes, decoded)
}

fn plane_msg(seq: u32, p: &PlaneBits) -> ClientMsg {
    ClientMsg::Plane(Plane {
        seq,
        timestamp_us: 0,
        flags: (p.starts_with_start_code as u8 * PLANE_START_CODE)
            | (p.is_intra as u8 * PLANE_INTRA),
        pad_bits: p.pad_bits(),
        bits: Bytes::from(p.bytes.clone()),
    })
}

/// Receives until `n` planes of `publisher` came (other messages are collected too).
async fn planes_of(rx: &mut Receiver, publisher: u16, n: usize) -> (Vec<Plane>, Vec<ServerMsg>) {
    let mut planes = Vec::new();
    let mut other = Vec::new();
    while planes.len() < n {
        match rx.recv().await.unwrap() {
            Some(ServerMsg::PeerPlane {
                publisher: p,
                plane,
            }) if p == publisher => planes.push(plane),
            Some(m) => other.push(m),
            None => break,
        }
    }
    (planes, other)
}

fn frames_of(planes: &[Plane]) -> Vec<BapFrame> {
    let mut asm = StreamAssembler::new();
    for p in planes {
        asm.push_bits(&p.bits, p.bit_len(), p.flags & PLANE_START_CODE != 0);
    }
    decode(&asm.finish()).unwrap().frames
}

fn same(a: &[BapFrame], b: &[BapFrame]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            x.iter().collect::<Vec<_>>(),
            y.iter().collect::<Vec<_>>(),
            "frame {}",
            x.number
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn publish_subscribe_round_trip_decodes_to_the_published_frames() {
    tokio::time::timeout(LIMIT, async {
        let node = start(cfg()).await;
        let (_btx, mut brx, _) = join(&node, "r", "bob").await;
        let (mut atx, _arx, aw) = join(&node, "r", "ann").await;
        let (_, planes, decoded) = motion(200);
        atx.send(&ClientMsg::Bdp(Bytes::from_static(b"{\"v\":1}")))
            .await
            .unwrap();
        for (i, p) in planes.iter().enumerate() {
            atx.send(&plane_msg(i as u32, p)).await.unwrap();
        }
        let (got, other) = planes_of(&mut brx, aw.you, planes.len()).await;
        assert!(
            other
                .iter()
                .any(|m| matches!(m, ServerMsg::Join(p) if p.name == "ann"))
        );
        assert!(
            other
                .iter()
                .any(|m| matches!(m, ServerMsg::PeerBdp { json, .. } if &json[..] == b"{\"v\":1}"))
        );
        assert_eq!(got.len(), planes.len());
        for (i, p) in got.iter().enumerate() {
            assert_eq!(p.seq, i as u32);
        }
        same(&frames_of(&got), &decoded);
        node.stop().await;
    })
    .await
    .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_late_joiner_decodes_from_its_first_delivered_plane() {
    tokio::time::timeout(LIMIT, async {
        let node = start(cfg()).await;
        let (mut atx, _arx, aw) = join(&node, "r", "ann").await;
        // A first subscriber, so that we know when the relay has the first half.
        let (_btx, mut brx, _) = join(&node, "r", "bob").await;
        let (_, planes, decoded) = motion(300);
        atx.send(&ClientMsg::Bdp(Bytes::from_static(b"{}")))
            .await
            .unwrap();
        let half = 170;
        for (i, p) in planes[..half].iter().enumerate() {
            atx.send(&plane_msg(i as u32, p)).await.unwrap();
        }
        planes_of(&mut brx, aw.you, half).await;
        let t0 = Instant::now();
        let (_ctx, mut crx, cw) = join(&node, "r", "cat").await;
        assert!(
            cw.participants
                .iter()
                .any(|p| p.name == "ann" && p.id == aw.you)
        );
        // The BDP comes before the planes, and the first plane is the latest intra plane.
        let first = match crx.recv().await.unwrap() {
            Some(ServerMsg::PeerBdp { publisher, .. }) => {
                assert_eq!(publisher, aw.you);
                match crx.recv().await.unwrap() {
                    Some(ServerMsg::PeerPlane { plane, .. }) => plane,
                    m => panic!("expected a plane, got {m:?}"),
                }
            }
            m => panic!("expected the BDP, got {m:?}"),
        };
        assert!(first.is_intra());
        let k = planes[..half].iter().rposition(|p| p.is_intra).unwrap();
        assert_eq!(first.seq, k as u32);
        // Decodable at once: the kept run alone decodes.
        let mut got = vec![first];
        let (rest, _) = planes_of(&mut crx, aw.you, half - k - 1).await;
        got.extend(rest);
        let early = frames_of(&got);
        let join_to_frame = t0.elapsed();
        assert!(!early.is_empty());
        assert!(join_to_frame < Duration::from_secs(1), "{join_to_frame:?}");
        eprintln!("join to first decoded frame: {join_to_frame:?}");
        for (i, p) in planes[half..].iter().enumerate() {
            atx.send(&plane_msg((half + i) as u32, p)).await.unwrap();
        }
        let (rest, _) = planes_of(&mut crx, aw.you, planes.len() - half).await;
        got.extend(rest);
        let from = planes[k].frame as usize;
        same(&frames_of(&got), &decoded[from..]);
        node.stop().await;
    })
    .await
    .unwrap();
}

/// Synthetic planes the relay cannot tell from real ones (it never reads the bits): large, so
/// that socket buffers fill, an intra plane every `period`.
fn big_plane(seq: u32, period: u32) -> ClientMsg {
    let intra = seq % period == 0;
    let mut bits = vec![0x55u8; 16 * 1024];
    if intra {
        bits[..4].copy_from_slice(&[0, 0, 1, 0xBB]);
    }
    ClientMsg::Plane(Plane {
        seq,
        timestamp_us: 0,
        flags: if intra {
            PLANE_START_CODE | PLANE_INTRA
        } else {
            0
        },
        pad_bits: 0,
        bits: Bytes::from(bits),
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_subscriber_loses_planes_up_to_an_intra_plane_and_a_healthy_one_gets_all() {
    tokio::time::timeout(LIMIT, async {
        let mut c = cfg();
        c.subscriber_queue_planes = 64;
        let node = start(c).await;
        let (_stx, mut stalled, _) = join(&node, "r", "stalled").await;
        let (_htx, mut healthy, _) = join(&node, "r", "healthy").await;
        let (mut atx, _arx, aw) = join(&node, "r", "ann").await;
        // Drain the join messages of the stalled one, then stop reading it.
        let _ = stalled.recv().await.unwrap(); // join of healthy
        let _ = stalled.recv().await.unwrap(); // join of ann
        let n = 1500u32;
        let period = 25;
        let reader = tokio::spawn(async move {
            let (planes, _) = planes_of(&mut healthy, aw.you, n as usize).await;
            planes
        });
        let t = Instant::now();
        for seq in 0..n {
            atx.send(&big_plane(seq, period)).await.unwrap();
            // A pace the healthy subscriber keeps up with (about 8 MB/s), the stalled one not.
            if seq % 4 == 3 {
                tokio::time::sleep(Duration::from_millis(2)).await;
            }
        }
        let publish_time = t.elapsed();
        let got = reader.await.unwrap();
        assert_eq!(got.len(), n as usize);
        assert!(got.iter().enumerate().all(|(i, p)| p.seq == i as u32));
        let stats = node.stats().await;
        let drops = stats["drops"].as_u64().unwrap();
        assert!(drops > 0, "{stats}");
        // Now read the stalled one: each gap is followed by an intra plane.
        let mut last: Option<u32> = None;
        let mut received = 0u64;
        loop {
            let m = tokio::time::timeout(Duration::from_secs(2), stalled.recv()).await;
            let Ok(Ok(Some(ServerMsg::PeerPlane { plane, .. }))) = m else {
                break;
            };
            received += 1;
            if let Some(l) = last {
                if plane.seq != l + 1 {
                    assert!(plane.is_intra(), "resumed at seq {} after {l}", plane.seq);
                    assert_eq!(plane.seq % period, 0);
                }
            }
            last = Some(plane.seq);
        }
        assert_eq!(received + drops, n as u64, "every plane delivered or counted");
        eprintln!("published {n} planes of 16 KiB in {publish_time:?}; stalled subscriber: {received} delivered, {drops} dropped");
        node.stop().await;
    })
    .await
    .unwrap();
}

async fn refused(node: &Node, h: Hello) -> u16 {
    match client::connect(&node.url(), h, MAX).await {
        Err(ClientError::Refused { code, .. }) => code,
        Err(e) => panic!("expected a refusal, got {e}"),
        Ok(_) => panic!("expected a refusal, was let in"),
    }
}

/// Connects raw, sends a valid hello and then `bytes`; returns the error code the relay sent.
async fn close_code_after(node: &Node, name: &str, bytes: Bytes) -> Option<u16> {
    let (mut tx, mut rx, _) = join(node, "r", name).await;
    tx.send_raw(bytes).await.ok()?;
    loop {
        match rx.recv().await {
            Err(ClientError::Refused { code, .. }) => return Some(code),
            Ok(Some(_)) => continue,
            _ => return None,
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_tokens_and_bad_messages_are_refused_with_their_code_and_the_rest_carries_on() {
    tokio::time::timeout(LIMIT, async {
        let node = start(cfg()).await;
        let (mut atx, _arx, aw) = join(&node, "r", "ann").await;
        let (_btx, mut brx, _) = join(&node, "r", "bob").await;
        let mut h = hello("r", "eve");
        h.token = String::new();
        assert_eq!(refused(&node, h).await, code::TOKEN_MISSING);
        let mut h = hello("r", "eve");
        h.token = token::issue(b"somebody else's secret", "r", "eve", token::now_secs() + 60);
        assert_eq!(refused(&node, h).await, code::TOKEN_INVALID);
        let mut h = hello("r", "eve");
        h.token = token::issue(SECRET, "r", "eve", token::now_secs() - 1);
        assert_eq!(refused(&node, h).await, code::TOKEN_EXPIRED);
        let mut h = hello("r", "eve");
        h.token = hello("r", "ann").token; // someone else's token
        assert_eq!(refused(&node, h).await, code::TOKEN_INVALID);
        assert_eq!(refused(&node, hello("r", "ann")).await, code::NAME_TAKEN);
        // Garbage, a wrong version, an oversized message, a second hello.
        assert_eq!(
            close_code_after(&node, "g1", Bytes::from_static(b"\x01\xff garbage")).await,
            Some(code::MALFORMED)
        );
        assert_eq!(
            close_code_after(&node, "g2", Bytes::from_static(&[9, 3, 0, 0, 0, 0, 0, 0])).await,
            Some(code::VERSION)
        );
        let mut big = vec![0u8; MAX + 1];
        big[..8].copy_from_slice(&[1, 3, 0, 0, 0, 0, 0, 0]);
        assert_eq!(
            close_code_after(&node, "g3", Bytes::from(big)).await,
            Some(code::TOO_LARGE)
        );
        let h2 = frame::encode_client(&ClientMsg::Hello(hello("r", "g4")));
        assert_eq!(close_code_after(&node, "g4", h2).await, Some(code::UNEXPECTED));
        // A truncated plane.
        let p = frame::encode_client(&big_plane(1, 10));
        let mut cut = p[..18].to_vec(); // inside the plane's fixed fields
        cut[4..8].copy_from_slice(&10u32.to_le_bytes());
        assert_eq!(
            close_code_after(&node, "g5", Bytes::from(cut)).await,
            Some(code::MALFORMED)
        );
        // Garbage as the hello itself.
        let url = client::relay_url(&node.url());
        let (mut ws, _) = tokio_tungstenite::connect_async(url.as_str()).await.unwrap();
        use futures_util::{SinkExt, StreamExt};
        ws.send(tokio_tungstenite::tungstenite::Message::Binary(Bytes::from_static(b"nonsense")))
            .await
            .unwrap();
        let m = ws.next().await.unwrap().unwrap().into_data();
        assert!(matches!(frame::parse_server(&m, MAX), Ok(ServerMsg::Error { code: c, .. }) if c == code::VERSION));
        // The room goes on: ann's planes still reach bob.
        let (_, planes, _) = motion(30);
        for (i, p) in planes.iter().enumerate() {
            atx.send(&plane_msg(i as u32, p)).await.unwrap();
        }
        let (got, _) = planes_of(&mut brx, aw.you, planes.len()).await;
        assert_eq!(got.len(), planes.len());
        assert!(node.stats().await["refused"].as_u64().unwrap() >= 10);
        node.stop().await;
    })
    .await
    .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rate_and_room_limits_refuse_with_their_codes() {
    tokio::time::timeout(LIMIT, async {
        let mut c = cfg();
        c.max_messages_per_second = 20;
        c.max_participants_per_room = 2;
        let node = start(c).await;
        let (mut atx, mut arx, _) = join(&node, "r", "ann").await;
        let (_btx, _brx, _) = join(&node, "r", "bob").await;
        assert_eq!(refused(&node, hello("r", "cat")).await, code::ROOM_FULL);
        let (_, planes, _) = motion(60);
        for (i, p) in planes.iter().enumerate() {
            if atx.send(&plane_msg(i as u32, p)).await.is_err() {
                break;
            }
        }
        let code_seen = loop {
            match arx.recv().await {
                Ok(Some(_)) => continue,
                Err(ClientError::Refused { code: c, .. }) => break Some(c),
                _ => break None,
            }
        };
        assert_eq!(code_seen, Some(code::RATE_LIMIT));
        // The refusal arrives as the error message: reconnecting tells us ann is gone.
        let stats = node.stats().await;
        assert!(stats["refused"].as_u64().unwrap() >= 2, "{stats}");
        node.stop().await;
    })
    .await
    .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_subscriber_asking_for_few_kbps_gets_a_re_encoded_stream_near_that_rate() {
    tokio::time::timeout(LIMIT, async {
        let node = start(cfg()).await;
        let (mut atx, _arx, aw) = join(&node, "r", "ann").await;
        let kbps = 4;
        let mut h = hello("r", "slow");
        h.wants = Wants {
            kbps,
            groups: Wants::ALL_GROUPS,
        };
        let (_stx, mut srx, _) = client::connect(&node.url(), h, MAX).await.unwrap();
        let (_ftx, mut frx, _) = join(&node, "r", "full").await;
        let f = demo_motion(DemoBody::Full, 300, 30.0);
        let (bytes, _) = encode(
            &f,
            &EncoderConfig {
                frame_rate: 30.0,
                bap_quant: 1,
                ..Default::default()
            },
        )
        .unwrap();
        let planes = PlaneSplitter::new().push(&bytes).unwrap();
        for (i, p) in planes.iter().enumerate() {
            atx.send(&plane_msg(i as u32, p)).await.unwrap();
        }
        let (full, _) = planes_of(&mut frx, aw.you, planes.len()).await;
        assert_eq!(full.len(), planes.len());
        // The re-encoder works a period (one second) at a time: what it has sent covers the
        // first 9 of the 10 seconds at least.
        let mut got = Vec::new();
        while let Ok(Ok(Some(m))) = tokio::time::timeout(Duration::from_secs(3), srx.recv()).await {
            if let ServerMsg::PeerPlane { plane, .. } = m {
                got.push(plane);
            }
        }
        assert!(got[0].is_intra());
        let frames = frames_of(&got);
        assert!(frames.len() >= 240, "{} frames", frames.len());
        let bits: u64 = got.iter().map(|p| p.bit_len()).sum();
        let rate = bits as f64 / (frames.len() as f64 / 30.0) / 1000.0;
        let full_bits: u64 = full.iter().map(|p| p.bit_len()).sum();
        let full_rate = full_bits as f64 / 10.0 / 1000.0;
        eprintln!("asked {kbps} kbit/s: got {rate:.2} kbit/s over {} frames (published {full_rate:.1} kbit/s)", frames.len());
        assert!(full_rate > 3.0 * kbps as f64);
        assert!(rate <= kbps as f64 * 1.15, "{rate}");
        assert!(rate >= kbps as f64 * 0.3, "{rate}");
        node.stop().await;
    })
    .await
    .unwrap();
}

/// A real nats-server on a free port, or `None` (with the reason printed) when there is none.
struct Nats(std::process::Child, u16);

impl Drop for Nats {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn nats_server() -> Option<Nats> {
    let path = std::process::Command::new("sh")
        .args(["-c", "command -v nats-server"])
        .output()
        .ok()
        .filter(|o| o.status.success())?;
    let path = String::from_utf8_lossy(&path.stdout).trim().to_string();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let child = std::process::Command::new(path)
        .args(["-a", "127.0.0.1", "-p", &port.to_string()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .ok()?;
    for _ in 0..100 {
        if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
            return Some(Nats(child, port));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_nodes_over_a_real_nats_server_share_a_room() {
    let Some(nats) = nats_server() else {
        eprintln!("skipped: no nats-server on PATH (apt-get install -y nats-server)");
        return;
    };
    tokio::time::timeout(LIMIT, async {
        let url = format!("nats://127.0.0.1:{}", nats.1);
        let mut c = cfg();
        c.nats_url = Some(url.clone());
        let n1 = start(c.clone()).await;
        let n2 = start(c).await;
        let (_, planes, decoded) = motion(300);
        // ann publishes on node 1 before anybody is on node 2.
        let (mut atx, mut arx, aw) = join(&n1, "r", "ann").await;
        atx.send(&ClientMsg::Bdp(Bytes::from_static(b"{\"ann\":1}")))
            .await
            .unwrap();
        let half = 100;
        for (i, p) in planes[..half].iter().enumerate() {
            atx.send(&plane_msg(i as u32, p)).await.unwrap();
        }
        tokio::time::sleep(Duration::from_millis(300)).await;
        // bob joins node 2: the room's state comes over NATS.
        let (_btx, mut brx, _bw) = join(&n2, "r", "bob").await;
        // ann on node 1 sees bob join.
        let m = tokio::time::timeout(Duration::from_secs(5), async {
            loop {
                if let Some(ServerMsg::Join(p)) = arx.recv().await.unwrap() {
                    break p;
                }
            }
        })
        .await
        .expect("ann sees bob join");
        assert_eq!(m.name, "bob");
        let mut ann_on_2 = None;
        let mut bdp = false;
        let mut got: Vec<Plane> = Vec::new();
        let t = Instant::now();
        let mut sent_rest = false;
        while got.last().map(|p| p.seq as usize + 1) != Some(planes.len()) {
            assert!(
                t.elapsed() < Duration::from_secs(20),
                "only {} planes",
                got.len()
            );
            if !sent_rest && ann_on_2.is_some() {
                for (i, p) in planes[half..].iter().enumerate() {
                    atx.send(&plane_msg((half + i) as u32, p)).await.unwrap();
                }
                sent_rest = true;
            }
            let m = tokio::time::timeout(Duration::from_secs(5), brx.recv()).await;
            match m.expect("messages from node 1").unwrap() {
                Some(ServerMsg::Join(p)) if p.name == "ann" => ann_on_2 = Some(p.id),
                Some(ServerMsg::PeerBdp { publisher, json }) => {
                    assert_eq!(Some(publisher), ann_on_2);
                    assert_eq!(&json[..], b"{\"ann\":1}");
                    bdp = true;
                }
                Some(ServerMsg::PeerPlane { publisher, plane }) => {
                    assert_eq!(Some(publisher), ann_on_2);
                    if got.is_empty() {
                        assert!(plane.is_intra());
                    } else {
                        assert_eq!(plane.seq, got.last().unwrap().seq + 1);
                    }
                    got.push(plane);
                }
                Some(_) => {}
                None => panic!("node 2 closed"),
            }
        }
        assert!(bdp);
        let from = planes[got[0].seq as usize].frame as usize;
        same(&frames_of(&got), &decoded[from..]);
        let _ = aw;
        n1.stop().await;
        n2.stop().await;
    })
    .await
    .unwrap();
    drop(nats);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_tells_clients() {
    tokio::time::timeout(LIMIT, async {
        let node = start(cfg()).await;
        let (_atx, mut arx, _) = join(&node, "r", "ann").await;
        node.stop().await;
        let r = tokio::time::timeout(Duration::from_secs(5), arx.recv())
            .await
            .unwrap();
        assert!(
            matches!(r, Err(ClientError::Refused { code: c, .. }) if c == code::SHUTDOWN)
                || matches!(r, Ok(None))
        );
    })
    .await
    .unwrap();
}

#[test]
fn header_bytes_match_the_protocol_document() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/PROTOCOL.md"
    ))
    .expect("docs/PROTOCOL.md");
    assert!(doc.contains(&format!("{HEADER_BYTES}-byte header")));
    for (name, c) in [
        ("TOKEN_MISSING", code::TOKEN_MISSING),
        ("TOKEN_INVALID", code::TOKEN_INVALID),
        ("TOKEN_EXPIRED", code::TOKEN_EXPIRED),
        ("TOO_LARGE", code::TOO_LARGE),
        ("MALFORMED", code::MALFORMED),
        ("ROOM_FULL", code::ROOM_FULL),
        ("RATE_LIMIT", code::RATE_LIMIT),
    ] {
        assert!(
            doc.contains(&format!("| {c} | `{name}`")),
            "{name} = {c} in PROTOCOL.md"
        );
    }
}
