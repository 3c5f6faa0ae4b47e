//! Every limit of the relay, as a named constant and a [`Config`] field (STYLE §8).
//!
//! The WebSocket library's own defaults allow 64 MiB messages and an unbounded write buffer;
//! each of its limits is set here instead, for the relay socket and the pose feed alike.

use std::sync::Arc;
use std::time::Duration;

use crate::viewer::Viewer;

/// Largest message a client may send, in bytes (a BDP with a mesh is the largest).
pub const DEFAULT_MAX_MESSAGE_BYTES: usize = 1 << 20;
/// Participants in one room.
pub const DEFAULT_MAX_PARTICIPANTS_PER_ROOM: usize = 128;
/// Rooms on one relay node.
pub const DEFAULT_MAX_ROOMS: usize = 256;
/// Open connections (relay and pose feed) on one node.
pub const DEFAULT_MAX_CONNECTIONS: usize = 2048;
/// Messages per second a connection may send (sustained; bursts up to one second's worth).
pub const DEFAULT_MAX_MESSAGES_PER_SECOND: u32 = 1000;
/// Planes queued for one subscriber before its planes of a publisher are dropped up to that
/// publisher's next intra plane.
pub const DEFAULT_SUBSCRIBER_QUEUE_PLANES: usize = 512;
/// Other messages (joins, leaves, bodies) queued for one subscriber before it is disconnected
/// as too slow.
pub const DEFAULT_SUBSCRIBER_QUEUE_CONTROL: usize = 4096;
/// Pose records queued for one browser before newer ones are dropped.
pub const DEFAULT_POSE_QUEUE: usize = 256;
/// Time a client has to send its hello.
pub const DEFAULT_HELLO_TIMEOUT: Duration = Duration::from_secs(5);
/// Planes kept per publisher from its latest intra plane for joiners; a longer run is dropped
/// (joiners then wait for the next intra plane).
pub const MAX_INTRA_RUN_PLANES: usize = 2048;
/// Messages written to a socket in one batch (then flushed).
pub const WRITE_BATCH: usize = 256;
/// WebSocket: how far beyond the protocol's message limit the socket still reads a message,
/// so that a message just over the limit gets a `TOO_LARGE` error instead of a bare close.
pub const WS_SLACK_BYTES: usize = 64 * 1024;
/// WebSocket: read buffer.
pub const WS_READ_BUFFER_BYTES: usize = 64 * 1024;
/// WebSocket: bytes buffered before a write goes to the socket.
pub const WS_WRITE_BUFFER_BYTES: usize = 64 * 1024;
/// WebSocket: most bytes buffered for writing (a write beyond it fails instead of growing).
pub const WS_MAX_WRITE_BUFFER_BYTES: usize = 4 << 20;
/// The window over which a publisher's rate is measured for the pose feed.
pub const RATE_WINDOW: Duration = Duration::from_secs(2);

/// The relay's settings.
#[derive(Clone)]
pub struct Config {
    /// The secret tokens are verified with (token.rs); at least
    /// [`MIN_SECRET_BYTES`](crate::token::MIN_SECRET_BYTES).
    pub secret: Vec<u8>,
    /// [`DEFAULT_MAX_MESSAGE_BYTES`].
    pub max_message_bytes: usize,
    /// [`DEFAULT_MAX_PARTICIPANTS_PER_ROOM`].
    pub max_participants_per_room: usize,
    /// [`DEFAULT_MAX_ROOMS`].
    pub max_rooms: usize,
    /// [`DEFAULT_MAX_CONNECTIONS`].
    pub max_connections: usize,
    /// [`DEFAULT_MAX_MESSAGES_PER_SECOND`].
    pub max_messages_per_second: u32,
    /// [`DEFAULT_SUBSCRIBER_QUEUE_PLANES`].
    pub subscriber_queue_planes: usize,
    /// [`DEFAULT_SUBSCRIBER_QUEUE_CONTROL`].
    pub subscriber_queue_control: usize,
    /// [`DEFAULT_POSE_QUEUE`].
    pub pose_queue: usize,
    /// [`DEFAULT_HELLO_TIMEOUT`].
    pub hello_timeout: Duration,
    /// NATS server URL for scale-out (nats.rs); `None`: a single node.
    pub nats_url: Option<String>,
    /// The browser viewer (static files, bodies, poses); `None`: no viewer routes.
    pub viewer: Option<Arc<dyn Viewer>>,
}

impl Config {
    /// Defaults with this secret.
    pub fn new(secret: Vec<u8>) -> Config {
        Config {
            secret,
            max_message_bytes: DEFAULT_MAX_MESSAGE_BYTES,
            max_participants_per_room: DEFAULT_MAX_PARTICIPANTS_PER_ROOM,
            max_rooms: DEFAULT_MAX_ROOMS,
            max_connections: DEFAULT_MAX_CONNECTIONS,
            max_messages_per_second: DEFAULT_MAX_MESSAGES_PER_SECOND,
            subscriber_queue_planes: DEFAULT_SUBSCRIBER_QUEUE_PLANES,
            subscriber_queue_control: DEFAULT_SUBSCRIBER_QUEUE_CONTROL,
            pose_queue: DEFAULT_POSE_QUEUE,
            hello_timeout: DEFAULT_HELLO_TIMEOUT,
            nats_url: None,
            viewer: None,
        }
    }
}

impl std::fmt::Debug for Config {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Config")
            .field("secret", &"<hidden>")
            .field("max_message_bytes", &self.max_message_bytes)
            .field("max_participants_per_room", &self.max_participants_per_room)
            .field("max_rooms", &self.max_rooms)
            .field("max_connections", &self.max_connections)
            .field("max_messages_per_second", &self.max_messages_per_second)
            .field("subscriber_queue_planes", &self.subscriber_queue_planes)
            .field("nats_url", &self.nats_url)
            .field("viewer", &self.viewer.is_some())
            .finish()
    }
}

/// WebSocket limits for a client of the relay (the same constants).
pub fn client_ws_config(
    max_message_bytes: usize,
) -> tokio_tungstenite::tungstenite::protocol::WebSocketConfig {
    tokio_tungstenite::tungstenite::protocol::WebSocketConfig::default()
        .read_buffer_size(WS_READ_BUFFER_BYTES)
        .write_buffer_size(WS_WRITE_BUFFER_BYTES)
        .max_write_buffer_size(WS_MAX_WRITE_BUFFER_BYTES)
        .max_message_size(Some(max_message_bytes + WS_SLACK_BYTES))
        .max_frame_size(Some(max_message_bytes + WS_SLACK_BYTES))
        .accept_unmasked_frames(false)
}

/// Error codes of `error` messages and of the pose feed (docs/PROTOCOL.md).
pub mod code {
    /// The message does not parse.
    pub const MALFORMED: u16 = 1;
    /// The message exceeds the size limit.
    pub const TOO_LARGE: u16 = 2;
    /// Another protocol version.
    pub const VERSION: u16 = 3;
    /// A message out of order (a plane before hello, a second hello, text instead of binary).
    pub const UNEXPECTED: u16 = 4;
    /// No hello within the time limit.
    pub const HELLO_TIMEOUT: u16 = 5;
    /// No token.
    pub const TOKEN_MISSING: u16 = 10;
    /// Malformed token.
    pub const TOKEN_MALFORMED: u16 = 11;
    /// The token is not valid for this room and name (forged, or another server's).
    pub const TOKEN_INVALID: u16 = 12;
    /// The token has expired.
    pub const TOKEN_EXPIRED: u16 = 13;
    /// The room has its maximum of participants.
    pub const ROOM_FULL: u16 = 20;
    /// The node has its maximum of rooms.
    pub const TOO_MANY_ROOMS: u16 = 21;
    /// The name is already in the room.
    pub const NAME_TAKEN: u16 = 22;
    /// The node has its maximum of connections.
    pub const SERVER_FULL: u16 = 23;
    /// More messages per second than allowed.
    pub const RATE_LIMIT: u16 = 30;
    /// The subscriber did not read its messages.
    pub const TOO_SLOW: u16 = 31;
    /// The node is shutting down.
    pub const SHUTDOWN: u16 = 50;
}
