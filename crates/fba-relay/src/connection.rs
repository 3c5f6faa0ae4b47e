//! One client's WebSocket: the hello and its checks, then the read loop (BDP, planes, leave)
//! and a writer task that drains the client's queue in batches.
//!
//! Kept apart from the framing (frame.rs) and the room logic (room.rs), as mini-redis keeps
//! `connection.rs` apart from `frame.rs`. A malformed, oversized or unexpected message, a bad
//! token or a broken limit ends this connection only, with an `error` message carrying its code.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use axum::extract::ws::{Message, WebSocket};
use bytes::Bytes;
use futures_util::{SinkExt, StreamExt};
use tokio::sync::mpsc;

use crate::config::{WRITE_BATCH, code};
use crate::frame::{self, ClientMsg, FrameError, HEADER_BYTES, ServerMsg};
use crate::room::{Origin, Out, Subscriber};
use crate::server::Shared;
use crate::token::{self, TokenError};

/// The error code of a framing error.
pub(crate) fn frame_code(e: &FrameError) -> u16 {
    match e {
        FrameError::TooLarge { .. } => code::TOO_LARGE,
        FrameError::Version(_) => code::VERSION,
        _ => code::MALFORMED,
    }
}

/// The error code of a token error.
pub(crate) fn token_code(e: &TokenError) -> u16 {
    match e {
        TokenError::Missing => code::TOKEN_MISSING,
        TokenError::Malformed => code::TOKEN_MALFORMED,
        TokenError::Forged => code::TOKEN_INVALID,
        TokenError::Expired => code::TOKEN_EXPIRED,
    }
}

/// Messages per second, sustained, with bursts of one second's worth.
pub(crate) struct RateLimit {
    rate: f64,
    allowance: f64,
    last: Instant,
}

impl RateLimit {
    pub fn new(per_second: u32) -> RateLimit {
        RateLimit {
            rate: per_second as f64,
            allowance: per_second as f64,
            last: Instant::now(),
        }
    }
    /// Takes one message; false when over the limit.
    pub fn take(&mut self) -> bool {
        let now = Instant::now();
        let dt = now.duration_since(self.last).as_secs_f64();
        self.last = now;
        self.allowance = (self.allowance + dt * self.rate).min(self.rate);
        if self.allowance < 1.0 {
            return false;
        }
        self.allowance -= 1.0;
        true
    }
}

/// Writes the queue to the socket: one message, then whatever else is queued (up to
/// [`WRITE_BATCH`]) before one flush. Ends at a `Close` or when the socket fails.
async fn writer(
    mut sink: futures_util::stream::SplitSink<WebSocket, Message>,
    mut rx: mpsc::UnboundedReceiver<Out>,
    queued_planes: Arc<AtomicUsize>,
    queued_control: Arc<AtomicUsize>,
) {
    let mut batch = Vec::with_capacity(WRITE_BATCH);
    while let Some(first) = rx.recv().await {
        batch.push(first);
        while batch.len() < WRITE_BATCH {
            match rx.try_recv() {
                Ok(m) => batch.push(m),
                Err(_) => break,
            }
        }
        let mut close = None;
        for m in batch.drain(..) {
            let msg = match m {
                Out::Plane(b) => {
                    queued_planes.fetch_sub(1, Ordering::Relaxed);
                    b
                }
                Out::Control(b) => {
                    queued_control.fetch_sub(1, Ordering::Relaxed);
                    b
                }
                Out::Close(c, text) => {
                    close = Some(frame::encode_server(&ServerMsg::Error {
                        code: c,
                        message: text,
                    }));
                    break;
                }
            };
            if sink.feed(Message::Binary(msg)).await.is_err() {
                return;
            }
        }
        if let Some(err) = close {
            let _ = sink.feed(Message::Binary(err)).await;
            let _ = sink.flush().await;
            let _ = sink.send(Message::Close(None)).await;
            return;
        }
        if sink.flush().await.is_err() {
            return;
        }
    }
    let _ = sink.send(Message::Close(None)).await;
}

/// Serves one relay client.
pub(crate) async fn serve(socket: WebSocket, shared: Arc<Shared>) {
    let (sink, mut stream) = socket.split();
    let (tx, rx) = mpsc::unbounded_channel();
    let queued_planes = Arc::new(AtomicUsize::new(0));
    let queued_control = Arc::new(AtomicUsize::new(0));
    let writer_task = tokio::spawn(writer(
        sink,
        rx,
        queued_planes.clone(),
        queued_control.clone(),
    ));
    let cfg = &shared.config;
    let refuse = |c: u16, m: String| {
        shared.stats.refused.fetch_add(1, Ordering::Relaxed);
        let _ = tx.send(Out::Close(c, m));
    };
    // The hello.
    let first = tokio::time::timeout(cfg.hello_timeout, stream.next()).await;
    let hello = match first {
        Err(_) => {
            refuse(code::HELLO_TIMEOUT, "no hello in time".into());
            let _ = writer_task.await;
            return;
        }
        Ok(None) | Ok(Some(Err(_))) => {
            drop(tx);
            let _ = writer_task.await;
            return;
        }
        Ok(Some(Ok(Message::Binary(b)))) => match frame::parse_client(&b, cfg.max_message_bytes) {
            Ok(ClientMsg::Hello(h)) => h,
            Ok(_) => {
                refuse(code::UNEXPECTED, "the first message must be hello".into());
                let _ = writer_task.await;
                return;
            }
            Err(e) => {
                refuse(frame_code(&e), e.to_string());
                let _ = writer_task.await;
                return;
            }
        },
        Ok(Some(Ok(_))) => {
            refuse(code::UNEXPECTED, "binary messages only".into());
            let _ = writer_task.await;
            return;
        }
    };
    if let Err(e) = token::verify(
        &cfg.secret,
        &hello.token,
        &hello.room,
        &hello.name,
        token::now_secs(),
    ) {
        refuse(token_code(&e), e.to_string());
        let _ = writer_task.await;
        return;
    }
    let room = match shared.room(&hello.room) {
        Ok(r) => r,
        Err((c, m)) => {
            refuse(c, m);
            let _ = writer_task.await;
            return;
        }
    };
    let sub = Subscriber {
        tx: tx.clone(),
        queued_planes,
        queued_control,
        wants: hello.wants,
        waiting: Default::default(),
        drops: 0,
        cap_planes: cfg.subscriber_queue_planes,
        cap_control: cfg.subscriber_queue_control,
    };
    let joined = room
        .lock()
        .join(&hello.name, Origin::Local, Some(sub), cfg, &shared.stats);
    let id = match joined {
        Ok(id) => id,
        Err((c, m)) => {
            refuse(c, m);
            let _ = writer_task.await;
            shared.forget_room_if_empty(&hello.room);
            return;
        }
    };
    shared.stats.connections.fetch_add(1, Ordering::Relaxed);
    if let Some(n) = &shared.nats {
        n.member(&hello.room, id, &hello.name);
    }
    let mut rate = RateLimit::new(cfg.max_messages_per_second);
    let mut shutdown = shared.shutdown.subscribe();
    loop {
        let next = tokio::select! {
            m = stream.next() => m,
            _ = shutdown.changed() => {
                let _ = tx.send(Out::Close(code::SHUTDOWN, "the relay is shutting down".into()));
                break;
            }
        };
        let b = match next {
            None | Some(Err(_)) => break,
            Some(Ok(Message::Binary(b))) => b,
            Some(Ok(Message::Close(_))) => break,
            Some(Ok(Message::Ping(_) | Message::Pong(_))) => continue,
            Some(Ok(Message::Text(_))) => {
                refuse(code::UNEXPECTED, "binary messages only".into());
                break;
            }
        };
        if !rate.take() {
            refuse(
                code::RATE_LIMIT,
                format!(
                    "more than {} messages per second",
                    cfg.max_messages_per_second
                ),
            );
            break;
        }
        match frame::parse_client(&b, cfg.max_message_bytes) {
            Ok(ClientMsg::Plane(p)) => {
                let msg = frame::peer_plane_from_body(id, &b[HEADER_BYTES..]);
                room.lock().plane(id, msg, &p, cfg, &shared.stats);
                if let Some(n) = &shared.nats {
                    n.plane(&hello.room, id, Bytes::copy_from_slice(&b[HEADER_BYTES..]));
                }
            }
            Ok(ClientMsg::Bdp(json)) => {
                room.lock().bdp(id, json.clone(), cfg);
                if let Some(n) = &shared.nats {
                    n.bdp(&hello.room, id, json);
                }
            }
            Ok(ClientMsg::Leave) => break,
            Ok(ClientMsg::Hello(_)) => {
                refuse(code::UNEXPECTED, "a second hello".into());
                break;
            }
            Err(e) => {
                refuse(frame_code(&e), e.to_string());
                break;
            }
        }
    }
    {
        let mut r = room.lock();
        r.leave(id);
        r.prune_variants();
    }
    if let Some(n) = &shared.nats {
        n.left(&hello.room, id);
    }
    shared.stats.connections.fetch_sub(1, Ordering::Relaxed);
    shared.forget_room_if_empty(&hello.room);
    drop(tx);
    let _ = writer_task.await;
}
