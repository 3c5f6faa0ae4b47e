//! Scale-out: several relay nodes share rooms through a NATS server.
//!
//! Each node has a random 64-bit id. For every room it has open it subscribes to
//! `fba.r.<room in hex>` and publishes there what its local participants do (join, BDP, plane,
//! leave), each in a small envelope: `u8 type`, `u64 node`, `u16 id` (the participant's id on
//! its node), `u16 room length`, the room, the payload. A remote participant becomes a member of
//! the local room with an id of this node's own, so the local subscribers see one room
//! (room.rs does not care where a plane came from). When a node opens a room it asks the others
//! (`SYNC` on the room subject); each answers on `fba.n.<asking node>` with its local
//! participants, their BDPs and the planes from their latest intra plane, so a participant on
//! node 2 can decode one on node 1 at once (join across nodes). Planes that arrive twice (the
//! answer and the live stream overlap) are dropped by sequence number.

use std::collections::HashMap;
use std::sync::Weak;

use bytes::{BufMut, Bytes, BytesMut};
use futures_util::StreamExt;
use tokio::sync::mpsc;

use crate::frame;
use crate::room::Origin;
use crate::server::Shared;

const MEMBER: u8 = 1;
const BDP: u8 = 2;
const PLANE: u8 = 3;
const LEFT: u8 = 4;
const SYNC: u8 = 5;

/// Envelope bytes before the room name.
const ENVELOPE_HEAD: usize = 1 + 8 + 2 + 2;

enum Cmd {
    Open(String),
    Close(String),
    Publish {
        room: String,
        kind: u8,
        id: u16,
        payload: Bytes,
    },
}

/// This node's link to NATS.
pub(crate) struct Bridge {
    client: async_nats::Client,
    node: u64,
    tx: mpsc::UnboundedSender<Cmd>,
    rx: std::sync::Mutex<Option<mpsc::UnboundedReceiver<Cmd>>>,
}

fn room_subject(room: &str) -> String {
    let hex: String = room.bytes().map(|b| format!("{b:02x}")).collect();
    format!("fba.r.{hex}")
}

fn node_subject(node: u64) -> String {
    format!("fba.n.{node:016x}")
}

fn envelope(kind: u8, node: u64, id: u16, room: &str, payload: &[u8]) -> Bytes {
    let mut b = BytesMut::with_capacity(ENVELOPE_HEAD + room.len() + payload.len());
    b.put_u8(kind);
    b.put_u64_le(node);
    b.put_u16_le(id);
    b.put_u16_le(room.len() as u16);
    b.put_slice(room.as_bytes());
    b.put_slice(payload);
    b.freeze()
}

struct Envelope {
    kind: u8,
    node: u64,
    id: u16,
    room: String,
    payload: Bytes,
}

fn parse_envelope(b: &Bytes) -> Option<Envelope> {
    if b.len() < ENVELOPE_HEAD {
        return None;
    }
    let kind = b[0];
    let node = u64::from_le_bytes(b[1..9].try_into().ok()?);
    let id = u16::from_le_bytes([b[9], b[10]]);
    let n = u16::from_le_bytes([b[11], b[12]]) as usize;
    if n > frame::MAX_ROOM_BYTES || b.len() < ENVELOPE_HEAD + n {
        return None;
    }
    let room = std::str::from_utf8(&b[ENVELOPE_HEAD..ENVELOPE_HEAD + n])
        .ok()?
        .to_string();
    Some(Envelope {
        kind,
        node,
        id,
        room,
        payload: b.slice(ENVELOPE_HEAD + n..),
    })
}

fn random_node_id() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0),
    );
    h.write_u32(std::process::id());
    h.finish()
}

impl Bridge {
    /// Connects to the NATS server.
    pub async fn connect(url: &str) -> Result<Bridge, String> {
        let client = async_nats::connect(url).await.map_err(|e| e.to_string())?;
        let (tx, rx) = mpsc::unbounded_channel();
        Ok(Bridge {
            client,
            node: random_node_id(),
            tx,
            rx: std::sync::Mutex::new(Some(rx)),
        })
    }

    /// Starts the tasks: the publisher of this node's events and the reader of answers.
    pub fn start(&self, shared: Weak<Shared>) {
        let Some(mut rx) = self.rx.lock().unwrap_or_else(|e| e.into_inner()).take() else {
            return;
        };
        let client = self.client.clone();
        let node = self.node;
        let sh = shared.clone();
        let c2 = client.clone();
        tokio::spawn(async move {
            if let Ok(mut sub) = c2.subscribe(node_subject(node)).await {
                while let Some(m) = sub.next().await {
                    if !handle(&sh, &c2, node, &m.payload).await {
                        break;
                    }
                }
            }
        });
        tokio::spawn(async move {
            let mut subs: HashMap<String, tokio::task::JoinHandle<()>> = HashMap::new();
            while let Some(cmd) = rx.recv().await {
                match cmd {
                    Cmd::Open(room) => {
                        let Ok(mut sub) = client.subscribe(room_subject(&room)).await else {
                            continue;
                        };
                        let (sh, c) = (shared.clone(), client.clone());
                        subs.insert(
                            room.clone(),
                            tokio::spawn(async move {
                                while let Some(m) = sub.next().await {
                                    if !handle(&sh, &c, node, &m.payload).await {
                                        break;
                                    }
                                }
                            }),
                        );
                        let _ = client
                            .publish(room_subject(&room), envelope(SYNC, node, 0, &room, &[]))
                            .await;
                    }
                    Cmd::Close(room) => {
                        if let Some(t) = subs.remove(&room) {
                            t.abort();
                        }
                    }
                    Cmd::Publish {
                        room,
                        kind,
                        id,
                        payload,
                    } => {
                        let _ = client
                            .publish(
                                room_subject(&room),
                                envelope(kind, node, id, &room, &payload),
                            )
                            .await;
                    }
                }
            }
        });
    }

    fn publish(&self, room: &str, kind: u8, id: u16, payload: Bytes) {
        let _ = self.tx.send(Cmd::Publish {
            room: room.to_string(),
            kind,
            id,
            payload,
        });
    }

    /// Subscribes to a room and asks the other nodes for its state.
    pub fn open_room(&self, room: &str) {
        let _ = self.tx.send(Cmd::Open(room.to_string()));
    }
    /// Unsubscribes from a room.
    pub fn close_room(&self, room: &str) {
        let _ = self.tx.send(Cmd::Close(room.to_string()));
    }
    /// A local participant joined.
    pub fn member(&self, room: &str, id: u16, name: &str) {
        self.publish(room, MEMBER, id, Bytes::copy_from_slice(name.as_bytes()));
    }
    /// A local participant's BDP.
    pub fn bdp(&self, room: &str, id: u16, json: Bytes) {
        self.publish(room, BDP, id, json);
    }
    /// A local participant's plane (the body of its `Plane` message).
    pub fn plane(&self, room: &str, id: u16, body: Bytes) {
        self.publish(room, PLANE, id, body);
    }
    /// A local participant left.
    pub fn left(&self, room: &str, id: u16) {
        self.publish(room, LEFT, id, Bytes::new());
    }
}

/// Handles one envelope from another node; false when the node is gone.
async fn handle(shared: &Weak<Shared>, client: &async_nats::Client, node: u64, b: &Bytes) -> bool {
    let Some(sh) = shared.upgrade() else {
        return false;
    };
    let Some(e) = parse_envelope(b) else {
        return true;
    };
    if e.node == node {
        return true;
    }
    let Some(room) = sh.existing_room(&e.room) else {
        return true;
    };
    let origin = Origin::Remote {
        node: e.node,
        id: e.id,
    };
    match e.kind {
        SYNC => {
            let state = room.lock().local_state();
            let to = node_subject(e.node);
            for (id, name, bdp, run) in state {
                let _ = client
                    .publish(
                        to.clone(),
                        envelope(MEMBER, node, id, &e.room, name.as_bytes()),
                    )
                    .await;
                if let Some(j) = bdp {
                    let _ = client
                        .publish(to.clone(), envelope(BDP, node, id, &e.room, &j))
                        .await;
                }
                for msg in run {
                    // A PeerPlane message: header, u16 publisher, then the plane body.
                    if msg.len() > frame::HEADER_BYTES + 2 {
                        let body = &msg[frame::HEADER_BYTES + 2..];
                        let _ = client
                            .publish(to.clone(), envelope(PLANE, node, id, &e.room, body))
                            .await;
                    }
                }
            }
        }
        MEMBER => {
            let mut r = room.lock();
            if r.remote_id(e.node, e.id).is_none() {
                let name = String::from_utf8_lossy(&e.payload).into_owned();
                let _ = r.join(&name, origin, None, &sh.config, &sh.stats);
            }
        }
        BDP => {
            let mut r = room.lock();
            if let Some(id) = r.remote_id(e.node, e.id) {
                r.bdp(id, e.payload, &sh.config);
            }
        }
        PLANE => {
            if let Ok(plane) = frame::parse_plane_body(&e.payload) {
                let mut r = room.lock();
                if let Some(id) = r.remote_id(e.node, e.id) {
                    let msg = frame::peer_plane_from_body(id, &e.payload);
                    r.plane(id, msg, &plane, &sh.config, &sh.stats);
                }
            }
        }
        LEFT => {
            let mut r = room.lock();
            if let Some(id) = r.remote_id(e.node, e.id) {
                r.leave(id);
                r.prune_variants();
            }
        }
        _ => {}
    }
    true
}
