//! The relay node: its HTTP routes, its rooms, and [`run`], which serves a listener until a
//! shutdown signal (STYLE §8: the caller binds, so tests use `127.0.0.1:0`).
//!
//! Routes: `GET /ws` (the relay protocol, docs/PROTOCOL.md), `GET /stats` (counters, drops,
//! memory), and with a [`Viewer`](crate::viewer::Viewer): `GET /room/{room}/pose?token=T` (the
//! browsers' pose feed), `GET /room/{room}/body/{id}.glb` (each participant's body) and every
//! other path from [`Viewer::asset`](crate::viewer::Viewer::asset).

use std::collections::HashMap;
use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use axum::Router;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::serve::ListenerExt;
use futures_util::{SinkExt, StreamExt};
use tokio::net::TcpListener;
use tokio::sync::{Semaphore, mpsc, watch};

use crate::config::{
    Config, WS_MAX_WRITE_BUFFER_BYTES, WS_READ_BUFFER_BYTES, WS_SLACK_BYTES, WS_WRITE_BUFFER_BYTES,
    code,
};
use crate::connection;
use crate::nats::Bridge;
use crate::room::{PoseOut, PoseSub, Refusal, Room, Stats};
use crate::token;

/// Why the relay could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The secret is too short.
    #[error("the secret must have at least {} bytes", token::MIN_SECRET_BYTES)]
    Secret,
    /// Connecting to NATS failed.
    #[error("cannot connect to NATS at {url}: {reason}")]
    Nats {
        /// The URL.
        url: String,
        /// Why.
        reason: String,
    },
    /// Serving failed.
    #[error("serving failed: {0}")]
    Io(#[from] std::io::Error),
}

/// What every connection of a node shares.
pub(crate) struct Shared {
    pub config: Config,
    pub rooms: std::sync::Mutex<HashMap<String, Arc<Room>>>,
    pub stats: Stats,
    pub connections: Arc<Semaphore>,
    pub shutdown: watch::Sender<bool>,
    pub nats: Option<Bridge>,
    next_viewer: AtomicU64,
}

impl Shared {
    /// The room of that name, created if needed (within the room limit).
    pub fn room(&self, name: &str) -> Result<Arc<Room>, Refusal> {
        let mut rooms = self.rooms.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(r) = rooms.get(name) {
            return Ok(r.clone());
        }
        if rooms.len() >= self.config.max_rooms {
            return Err((
                code::TOO_MANY_ROOMS,
                format!(
                    "this relay has its maximum of {} rooms",
                    self.config.max_rooms
                ),
            ));
        }
        let r = Arc::new(Room::new(name));
        rooms.insert(name.to_string(), r.clone());
        if let Some(n) = &self.nats {
            n.open_room(name);
        }
        Ok(r)
    }

    /// The room if it exists.
    pub fn existing_room(&self, name: &str) -> Option<Arc<Room>> {
        let rooms = self.rooms.lock().unwrap_or_else(|e| e.into_inner());
        rooms.get(name).cloned()
    }

    /// Forgets a room nobody local is in any more.
    pub fn forget_room_if_empty(&self, name: &str) {
        let mut rooms = self.rooms.lock().unwrap_or_else(|e| e.into_inner());
        let empty = rooms.get(name).is_some_and(|r| {
            let s = r.lock();
            s.viewers.is_empty()
                && s.members
                    .values()
                    .all(|m| m.origin != crate::room::Origin::Local)
        });
        if empty {
            rooms.remove(name);
            if let Some(n) = &self.nats {
                n.close_room(name);
            }
        }
    }
}

/// Serves `listener` until `shutdown` completes; then tells every client and returns.
pub async fn run(
    listener: TcpListener,
    config: Config,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    if config.secret.len() < token::MIN_SECRET_BYTES {
        return Err(ServeError::Secret);
    }
    let (stop_tx, _) = watch::channel(false);
    let nats = match &config.nats_url {
        Some(url) => Some(
            Bridge::connect(url)
                .await
                .map_err(|reason| ServeError::Nats {
                    url: url.clone(),
                    reason,
                })?,
        ),
        None => None,
    };
    let shared = Arc::new(Shared {
        connections: Arc::new(Semaphore::new(config.max_connections)),
        config,
        rooms: Default::default(),
        stats: Stats::default(),
        shutdown: stop_tx,
        nats,
        next_viewer: AtomicU64::new(1),
    });
    if let Some(n) = &shared.nats {
        n.start(Arc::downgrade(&shared));
    }
    let app = Router::new()
        .route("/ws", get(relay_ws))
        .route("/stats", get(stats))
        .route("/room/{room}/pose", get(pose_ws))
        .route("/room/{room}/body/{file}", get(body))
        .fallback(get(asset))
        .with_state(shared.clone());
    let stopper = shared.clone();
    // Planes are small and latency matters: no Nagle delay on any socket.
    let listener = listener.tap_io(|tcp| {
        let _ = tcp.set_nodelay(true);
    });
    let res = axum::serve(listener, app)
        .with_graceful_shutdown(async move {
            shutdown.await;
            let _ = stopper.shutdown.send(true);
        })
        .await;
    // Upgraded connections outlive the HTTP server: give them a moment to send their errors.
    tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    res.map_err(ServeError::Io)
}

fn limit(ws: WebSocketUpgrade, cfg: &Config) -> WebSocketUpgrade {
    ws.read_buffer_size(WS_READ_BUFFER_BYTES)
        .write_buffer_size(WS_WRITE_BUFFER_BYTES)
        .max_write_buffer_size(WS_MAX_WRITE_BUFFER_BYTES)
        .max_message_size(cfg.max_message_bytes + WS_SLACK_BYTES)
        .max_frame_size(cfg.max_message_bytes + WS_SLACK_BYTES)
        .accept_unmasked_frames(false)
}

async fn relay_ws(ws: WebSocketUpgrade, State(shared): State<Arc<Shared>>) -> Response {
    let Ok(permit) = shared.connections.clone().try_acquire_owned() else {
        return (StatusCode::SERVICE_UNAVAILABLE, "relay full").into_response();
    };
    let s = shared.clone();
    limit(ws, &shared.config).on_upgrade(move |socket| async move {
        connection::serve(socket, s).await;
        drop(permit);
    })
}

/// Resident memory of this process in bytes (Linux), 0 where unknown.
pub fn resident_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|k| k.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}

async fn stats(State(shared): State<Arc<Shared>>) -> Response {
    let s = &shared.stats;
    let rooms: Vec<serde_json::Value> = {
        let rooms = shared.rooms.lock().unwrap_or_else(|e| e.into_inner());
        rooms.values().map(|r| r.lock().stats_json()).collect()
    };
    let v = serde_json::json!({
        "connections": s.connections.load(Ordering::Relaxed),
        "planes_in": s.planes_in.load(Ordering::Relaxed),
        "deliveries": s.deliveries.load(Ordering::Relaxed),
        "drops": s.drops.load(Ordering::Relaxed),
        "skipped_before_intra": s.skipped_before_intra.load(Ordering::Relaxed),
        "pose_records": s.pose_records.load(Ordering::Relaxed),
        "pose_drops": s.pose_drops.load(Ordering::Relaxed),
        "reencoded_planes": s.reencoded_planes.load(Ordering::Relaxed),
        "refused": s.refused.load(Ordering::Relaxed),
        "nats": shared.nats.is_some(),
        "resident_bytes": resident_bytes(),
        "rooms": rooms,
    });
    ([(header::CONTENT_TYPE, "application/json")], v.to_string()).into_response()
}

async fn asset(State(shared): State<Arc<Shared>>, uri: Uri) -> Response {
    let Some(viewer) = shared.config.viewer.as_ref() else {
        return (StatusCode::NOT_FOUND, "no viewer on this relay").into_response();
    };
    match viewer.asset(uri.path()) {
        Some((bytes, mime)) => ([(header::CONTENT_TYPE, mime)], bytes).into_response(),
        None => (StatusCode::NOT_FOUND, "not found").into_response(),
    }
}

async fn body(
    State(shared): State<Arc<Shared>>,
    Path((room, file)): Path<(String, String)>,
) -> Response {
    let id = file
        .strip_suffix(".glb")
        .and_then(|n| n.parse::<u16>().ok());
    let body = id.and_then(|id| shared.existing_room(&room).and_then(|r| r.lock().body(id)));
    match body {
        Some(b) => (
            [(header::CONTENT_TYPE, "model/gltf-binary")],
            b.glb.as_ref().clone(),
        )
            .into_response(),
        None => (StatusCode::NOT_FOUND, "no such participant").into_response(),
    }
}

/// Query of the pose feed.
#[derive(serde::Deserialize)]
struct PoseQuery {
    token: Option<String>,
    name: Option<String>,
}

async fn pose_ws(
    ws: WebSocketUpgrade,
    State(shared): State<Arc<Shared>>,
    Path(room): Path<String>,
    Query(q): Query<PoseQuery>,
) -> Response {
    if shared.config.viewer.is_none() {
        return (StatusCode::NOT_FOUND, "no viewer on this relay").into_response();
    }
    let Ok(permit) = shared.connections.clone().try_acquire_owned() else {
        return (StatusCode::SERVICE_UNAVAILABLE, "relay full").into_response();
    };
    let s = shared.clone();
    limit(ws, &shared.config).on_upgrade(move |socket| async move {
        pose_feed(socket, s, room, q).await;
        drop(permit);
    })
}

fn error_json(c: u16, m: &str) -> String {
    format!(
        r#"{{"type":"error","code":{c},"message":{}}}"#,
        crate::room::json_str(m)
    )
}

async fn pose_feed(socket: WebSocket, shared: Arc<Shared>, room_name: String, q: PoseQuery) {
    let (mut sink, mut stream) = socket.split();
    let name = q.name.unwrap_or_else(|| "viewer".into());
    let tok = q.token.unwrap_or_default();
    if let Err(e) = token::verify(
        &shared.config.secret,
        &tok,
        &room_name,
        &name,
        token::now_secs(),
    ) {
        shared.stats.refused.fetch_add(1, Ordering::Relaxed);
        let _ = sink
            .send(Message::Text(
                error_json(connection::token_code(&e), &e.to_string()).into(),
            ))
            .await;
        let _ = sink.send(Message::Close(None)).await;
        return;
    }
    let room = match shared.room(&room_name) {
        Ok(r) => r,
        Err((c, m)) => {
            let _ = sink.send(Message::Text(error_json(c, &m).into())).await;
            let _ = sink.send(Message::Close(None)).await;
            return;
        }
    };
    let (tx, mut rx) = mpsc::channel(shared.config.pose_queue);
    let vid = shared.next_viewer.fetch_add(1, Ordering::Relaxed);
    let welcome = {
        let mut r = room.lock();
        let w = r.viewer_welcome(&shared.config);
        r.viewers.push(PoseSub { id: vid, tx });
        r.start_decoding_all();
        w
    };
    let mut ok = sink.send(Message::Text(welcome.into())).await.is_ok();
    let mut shutdown = shared.shutdown.subscribe();
    while ok {
        tokio::select! {
            m = rx.recv() => {
                let Some(m) = m else { break };
                let msg = match m {
                    PoseOut::Text(t) => Message::Text(t.into()),
                    PoseOut::Binary(b) => Message::Binary(b),
                };
                ok = sink.feed(msg).await.is_ok();
                while ok {
                    match rx.try_recv() {
                        Ok(PoseOut::Text(t)) => ok = sink.feed(Message::Text(t.into())).await.is_ok(),
                        Ok(PoseOut::Binary(b)) => ok = sink.feed(Message::Binary(b)).await.is_ok(),
                        Err(_) => break,
                    }
                }
                ok = ok && sink.flush().await.is_ok();
            }
            m = stream.next() => match m {
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                _ => {}
            },
            _ = shutdown.changed() => {
                let _ = sink.send(Message::Text(error_json(code::SHUTDOWN, "the relay is shutting down").into())).await;
                break;
            }
        }
    }
    room.lock().viewers.retain(|v| v.id != vid);
    shared.forget_room_if_empty(&room_name);
}
