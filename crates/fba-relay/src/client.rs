//! A client of the relay protocol: connect, hello, then send and receive messages.
//!
//! Used by `fba client`, `fba loadtest` and the tests; a program in another language follows
//! docs/PROTOCOL.md instead. The two halves ([`Sender`], [`Receiver`]) work from separate tasks.

use bytes::Bytes;
use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

use crate::config::client_ws_config;
use crate::frame::{self, ClientMsg, FrameError, Hello, Participant, ServerMsg};

type Ws = WebSocketStream<MaybeTlsStream<TcpStream>>;

/// Why a client operation failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The connection could not be made.
    #[error("cannot connect to {url}: {reason}")]
    Connect {
        /// The URL.
        url: String,
        /// Why.
        reason: String,
    },
    /// The server refused or closed with an error message.
    #[error("refused by the relay: {message} (code {code})")]
    Refused {
        /// Error code (docs/PROTOCOL.md).
        code: u16,
        /// The server's reason.
        message: String,
    },
    /// The server sent something that does not parse.
    #[error("bad message from the relay: {0}")]
    Protocol(#[from] FrameError),
    /// The connection ended.
    #[error("connection closed")]
    Closed,
    /// The socket failed.
    #[error("socket error: {0}")]
    Socket(String),
}

/// What the server said on joining.
#[derive(Clone, Debug)]
pub struct Welcome {
    /// This client's id in the room.
    pub you: u16,
    /// The other participants.
    pub participants: Vec<Participant>,
}

/// The sending half.
pub struct Sender {
    sink: SplitSink<Ws, Message>,
}

/// The receiving half.
pub struct Receiver {
    stream: SplitStream<Ws>,
    max: usize,
}

/// The WebSocket URL of the relay protocol for a server URL (`ws://host:port` gets `/ws`).
pub fn relay_url(server: &str) -> String {
    let s = server.trim_end_matches('/');
    let s = if let Some(rest) = s.strip_prefix("http://") {
        format!("ws://{rest}")
    } else if !s.contains("://") {
        format!("ws://{s}")
    } else {
        s.to_string()
    };
    let after_scheme = s.split_once("://").map(|(_, r)| r).unwrap_or(&s);
    if after_scheme.contains('/') {
        s
    } else {
        format!("{s}/ws")
    }
}

/// Connects, sends `hello` and waits for the welcome (or the refusal).
pub async fn connect(
    server: &str,
    hello: Hello,
    max_message_bytes: usize,
) -> Result<(Sender, Receiver, Welcome), ClientError> {
    let url = relay_url(server);
    let (ws, _) = tokio_tungstenite::connect_async_with_config(
        url.as_str(),
        Some(client_ws_config(max_message_bytes)),
        true,
    )
    .await
    .map_err(|e| ClientError::Connect {
        url: url.clone(),
        reason: e.to_string(),
    })?;
    let (sink, stream) = ws.split();
    let mut tx = Sender { sink };
    let mut rx = Receiver {
        stream,
        max: max_message_bytes,
    };
    tx.send(&ClientMsg::Hello(hello)).await?;
    match rx.recv().await? {
        Some(ServerMsg::Welcome { you, participants }) => {
            Ok((tx, rx, Welcome { you, participants }))
        }
        Some(_) => Err(ClientError::Protocol(FrameError::Malformed(
            "first server message (not welcome)",
        ))),
        None => Err(ClientError::Closed),
    }
}

impl Sender {
    /// Sends one message.
    pub async fn send(&mut self, m: &ClientMsg) -> Result<(), ClientError> {
        self.send_raw(frame::encode_client(m)).await
    }

    /// Sends encoded bytes as one message (for tests of malformed input, and the load tool).
    pub async fn send_raw(&mut self, b: Bytes) -> Result<(), ClientError> {
        self.sink
            .send(Message::Binary(b))
            .await
            .map_err(|e| ClientError::Socket(e.to_string()))
    }

    /// Queues a message without flushing (then [`flush`](Self::flush)).
    pub async fn feed_raw(&mut self, b: Bytes) -> Result<(), ClientError> {
        self.sink
            .feed(Message::Binary(b))
            .await
            .map_err(|e| ClientError::Socket(e.to_string()))
    }

    /// Flushes queued messages.
    pub async fn flush(&mut self) -> Result<(), ClientError> {
        self.sink
            .flush()
            .await
            .map_err(|e| ClientError::Socket(e.to_string()))
    }

    /// Says goodbye and closes.
    pub async fn leave(mut self) -> Result<(), ClientError> {
        let _ = self.send(&ClientMsg::Leave).await;
        let _ = self.sink.close().await;
        Ok(())
    }
}

impl Receiver {
    /// The next raw binary message; `None` when the connection ends.
    pub async fn recv_raw(&mut self) -> Result<Option<Bytes>, ClientError> {
        loop {
            match self.stream.next().await {
                None => return Ok(None),
                Some(Err(e)) => {
                    use tokio_tungstenite::tungstenite::Error as E;
                    return match e {
                        E::ConnectionClosed | E::AlreadyClosed => Ok(None),
                        E::Protocol(_) | E::Io(_) => Ok(None),
                        e => Err(ClientError::Socket(e.to_string())),
                    };
                }
                Some(Ok(Message::Binary(b))) => return Ok(Some(b)),
                Some(Ok(Message::Close(_))) => return Ok(None),
                Some(Ok(_)) => continue,
            }
        }
    }

    /// The next message; a server `error` becomes [`ClientError::Refused`]; `None` when the
    /// connection ends.
    pub async fn recv(&mut self) -> Result<Option<ServerMsg>, ClientError> {
        let Some(b) = self.recv_raw().await? else {
            return Ok(None);
        };
        match frame::parse_server(&b, self.max)? {
            ServerMsg::Error { code, message } => Err(ClientError::Refused { code, message }),
            m => Ok(Some(m)),
        }
    }
}
