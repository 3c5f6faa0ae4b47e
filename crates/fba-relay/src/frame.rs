//! The relay's wire protocol, version 1 (docs/PROTOCOL.md): one message per WebSocket binary
//! message, an 8-byte header, then the body of its kind.
//!
//! This file only turns bytes into messages and back; what the messages mean is `server.rs`'s.
//! Framing is checked before parsing (STYLE §2): the length against the limit, then the
//! version, the kind and the declared body length, and only then the body, through a bounded
//! cursor that never reads past the end and never allocates more than the message's own size.
//! Plane payloads are [`Bytes`] slices of the received message: forwarding one costs no copy.

use bytes::{BufMut, Bytes, BytesMut};

/// Protocol version this crate speaks.
pub const VERSION: u8 = 1;
/// Header: `u8 version`, `u8 kind`, `u16 flags` (0), `u32 body length`, little-endian.
pub const HEADER_BYTES: usize = 8;
/// Longest room name, in bytes of UTF-8.
pub const MAX_ROOM_BYTES: usize = 64;
/// Longest participant name, in bytes of UTF-8.
pub const MAX_NAME_BYTES: usize = 64;
/// Longest access token.
pub const MAX_TOKEN_BYTES: usize = 256;
/// Longest error message.
pub const MAX_ERROR_MESSAGE_BYTES: usize = 1024;
/// Most participants one `welcome` lists.
pub const MAX_WELCOME_PARTICIPANTS: usize = 4096;

/// Plane flag: the plane's bits begin with a start code (the receiver writes
/// `next_start_code()` stuffing before them; fba_codec::planes).
pub const PLANE_START_CODE: u8 = 1;
/// Plane flag: an intra plane after a start code, where a decoder can start.
pub const PLANE_INTRA: u8 = 2;

/// Message kinds (the header's second byte).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// Client: room, name, token, what it wants.
    Hello = 0x01,
    /// Client: its body definition (`.bdp.json` bytes).
    Bdp = 0x02,
    /// Client: one object plane of its stream.
    Plane = 0x03,
    /// Client: leaving.
    Leave = 0x04,
    /// Server: the client's id and the room's participants.
    Welcome = 0x81,
    /// Server: a participant joined.
    Join = 0x82,
    /// Server: a participant left.
    Left = 0x83,
    /// Server: a plane of a publisher.
    PeerPlane = 0x84,
    /// Server: a publisher's body definition.
    PeerBdp = 0x85,
    /// Server: an error; the server closes the connection after it.
    Error = 0x86,
}

impl Kind {
    fn from_u8(k: u8) -> Option<Kind> {
        Some(match k {
            0x01 => Kind::Hello,
            0x02 => Kind::Bdp,
            0x03 => Kind::Plane,
            0x04 => Kind::Leave,
            0x81 => Kind::Welcome,
            0x82 => Kind::Join,
            0x83 => Kind::Left,
            0x84 => Kind::PeerPlane,
            0x85 => Kind::PeerBdp,
            0x86 => Kind::Error,
            _ => return None,
        })
    }
}

/// Why a message was refused. Each maps to an error code ([`FrameError::code`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Fewer bytes than the header.
    #[error("message of {0} bytes is shorter than the 8-byte header")]
    Short(usize),
    /// More bytes than the limit.
    #[error("message of {len} bytes exceeds the limit of {max}")]
    TooLarge {
        /// Its length.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// Another protocol version.
    #[error("protocol version {0} (this relay speaks {VERSION})")]
    Version(u8),
    /// Unknown kind, or a kind the other side does not send.
    #[error("unexpected message kind 0x{0:02x}")]
    Kind(u8),
    /// Header flags not 0.
    #[error("header flags 0x{0:04x} (must be 0)")]
    Flags(u16),
    /// Declared body length differs from the message's.
    #[error("declared body length {declared} but {actual} bytes follow the header")]
    Length {
        /// Declared.
        declared: usize,
        /// Actual.
        actual: usize,
    },
    /// The body does not parse.
    #[error("malformed {0}")]
    Malformed(&'static str),
}

/// What a subscriber wants of the publishers' streams.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Wants {
    /// At most this many kbit/s per publisher; 0: the stream as published.
    pub kbps: u32,
    /// Only these BAP groups (bit `g-1` for group `g`); [`Wants::ALL_GROUPS`]: all.
    pub groups: u32,
}

impl Wants {
    /// All 24 groups.
    pub const ALL_GROUPS: u32 = (1 << fba_core::NUM_GROUPS) - 1;
    /// The streams as published.
    pub const AS_PUBLISHED: Wants = Wants {
        kbps: 0,
        groups: Wants::ALL_GROUPS,
    };

    /// True when the streams are wanted as published (no re-encoding).
    pub fn is_as_published(&self) -> bool {
        self.kbps == 0 && self.groups & Wants::ALL_GROUPS == Wants::ALL_GROUPS
    }
}

/// The client's first message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Hello {
    /// Room name (1..=64 bytes).
    pub room: String,
    /// Participant name (1..=64 bytes), unique in the room.
    pub name: String,
    /// Access token (token.rs).
    pub token: String,
    /// What it wants of the others' streams.
    pub wants: Wants,
}

/// One object plane.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plane {
    /// The publisher's plane sequence number (+1 per plane).
    pub seq: u32,
    /// The publisher's timestamp, microseconds since the Unix epoch.
    pub timestamp_us: u64,
    /// [`PLANE_START_CODE`], [`PLANE_INTRA`].
    pub flags: u8,
    /// Unused low bits of the last byte of `bits` (0..=7).
    pub pad_bits: u8,
    /// The plane's bits, left-aligned.
    pub bits: Bytes,
}

impl Plane {
    /// Bits of the plane.
    pub fn bit_len(&self) -> u64 {
        (8 * self.bits.len() as u64).saturating_sub(self.pad_bits as u64)
    }
    /// A decoder can start at this plane.
    pub fn is_intra(&self) -> bool {
        self.flags & PLANE_INTRA != 0
    }
}

/// Bytes of a plane body before its bits: seq, timestamp, flags, pad.
pub const PLANE_HEAD_BYTES: usize = 4 + 8 + 1 + 1;

/// A participant as `welcome` and `join` list it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Participant {
    /// Its id in the room (as this relay node numbers them).
    pub id: u16,
    /// Its name.
    pub name: String,
}

/// A message from a client.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ClientMsg {
    /// The first message.
    Hello(Hello),
    /// Its `.bdp.json`.
    Bdp(Bytes),
    /// A plane.
    Plane(Plane),
    /// Leaving.
    Leave,
}

/// A message from the server.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ServerMsg {
    /// Your id and the room's other participants.
    Welcome {
        /// Your id.
        you: u16,
        /// The others.
        participants: Vec<Participant>,
    },
    /// Somebody joined.
    Join(Participant),
    /// Somebody left.
    Left {
        /// Their id.
        id: u16,
    },
    /// A publisher's body.
    PeerBdp {
        /// The publisher.
        publisher: u16,
        /// `.bdp.json` bytes.
        json: Bytes,
    },
    /// A publisher's plane.
    PeerPlane {
        /// The publisher.
        publisher: u16,
        /// The plane.
        plane: Plane,
    },
    /// An error; the connection closes after it.
    Error {
        /// Error code (docs/PROTOCOL.md).
        code: u16,
        /// What went wrong.
        message: String,
    },
}

/// Checks the header of `msg` (length limit, version, kind, flags, body length) and returns
/// the kind and the body.
pub fn check(msg: &Bytes, max_len: usize) -> Result<(Kind, Bytes), FrameError> {
    if msg.len() > max_len {
        return Err(FrameError::TooLarge {
            len: msg.len(),
            max: max_len,
        });
    }
    if msg.len() < HEADER_BYTES {
        return Err(FrameError::Short(msg.len()));
    }
    if msg[0] != VERSION {
        return Err(FrameError::Version(msg[0]));
    }
    let kind = Kind::from_u8(msg[1]).ok_or(FrameError::Kind(msg[1]))?;
    let flags = u16::from_le_bytes([msg[2], msg[3]]);
    if flags != 0 {
        return Err(FrameError::Flags(flags));
    }
    let declared = u32::from_le_bytes([msg[4], msg[5], msg[6], msg[7]]) as usize;
    let actual = msg.len() - HEADER_BYTES;
    if declared != actual {
        return Err(FrameError::Length { declared, actual });
    }
    Ok((kind, msg.slice(HEADER_BYTES..)))
}

/// A bounded reader over a body.
struct Cursor {
    b: Bytes,
    at: usize,
}

impl Cursor {
    fn take(&mut self, n: usize, what: &'static str) -> Result<Bytes, FrameError> {
        if self.b.len() - self.at < n {
            return Err(FrameError::Malformed(what));
        }
        let s = self.b.slice(self.at..self.at + n);
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self, what: &'static str) -> Result<u8, FrameError> {
        Ok(self.take(1, what)?[0])
    }
    fn u16(&mut self, what: &'static str) -> Result<u16, FrameError> {
        let s = self.take(2, what)?;
        Ok(u16::from_le_bytes([s[0], s[1]]))
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, FrameError> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self, what: &'static str) -> Result<u64, FrameError> {
        let s = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(&s);
        Ok(u64::from_le_bytes(a))
    }
    fn string(&mut self, max: usize, what: &'static str) -> Result<String, FrameError> {
        let n = self.u16(what)? as usize;
        if n > max {
            return Err(FrameError::Malformed(what));
        }
        let s = self.take(n, what)?;
        String::from_utf8(s.to_vec()).map_err(|_| FrameError::Malformed(what))
    }
    fn rest(&mut self) -> Bytes {
        let s = self.b.slice(self.at..);
        self.at = self.b.len();
        s
    }
    fn end(&self, what: &'static str) -> Result<(), FrameError> {
        if self.at == self.b.len() {
            Ok(())
        } else {
            Err(FrameError::Malformed(what))
        }
    }
}

fn plane_body(c: &mut Cursor) -> Result<Plane, FrameError> {
    let seq = c.u32("plane seq")?;
    let timestamp_us = c.u64("plane timestamp")?;
    let flags = c.u8("plane flags")?;
    let pad_bits = c.u8("plane pad_bits")?;
    let bits = c.rest();
    if flags & !(PLANE_START_CODE | PLANE_INTRA) != 0
        || (flags & PLANE_INTRA != 0 && flags & PLANE_START_CODE == 0)
    {
        return Err(FrameError::Malformed("plane flags"));
    }
    if pad_bits > 7 || bits.is_empty() || bits[bits.len() - 1] & ((1u16 << pad_bits) - 1) as u8 != 0
    {
        return Err(FrameError::Malformed("plane pad_bits"));
    }
    if flags & PLANE_START_CODE != 0 && !fba_core::bits::start_code::is_prefix(&bits) {
        return Err(FrameError::Malformed("plane start code"));
    }
    Ok(Plane {
        seq,
        timestamp_us,
        flags,
        pad_bits,
        bits,
    })
}

/// Parses the body of a client's `Plane` message (what follows the header).
pub fn parse_plane_body(body: &Bytes) -> Result<Plane, FrameError> {
    let mut c = Cursor {
        b: body.clone(),
        at: 0,
    };
    plane_body(&mut c)
}

/// Parses a client message (header checked first).
pub fn parse_client(msg: &Bytes, max_len: usize) -> Result<ClientMsg, FrameError> {
    let (kind, body) = check(msg, max_len)?;
    let mut c = Cursor { b: body, at: 0 };
    let m = match kind {
        Kind::Hello => {
            let room = c.string(MAX_ROOM_BYTES, "hello room")?;
            let name = c.string(MAX_NAME_BYTES, "hello name")?;
            let token = c.string(MAX_TOKEN_BYTES, "hello token")?;
            let kbps = c.u32("hello kbps")?;
            let groups = c.u32("hello groups")?;
            c.end("hello")?;
            if room.is_empty() || name.is_empty() || groups & !Wants::ALL_GROUPS != 0 {
                return Err(FrameError::Malformed("hello"));
            }
            ClientMsg::Hello(Hello {
                room,
                name,
                token,
                wants: Wants { kbps, groups },
            })
        }
        Kind::Bdp => ClientMsg::Bdp(c.rest()),
        Kind::Plane => ClientMsg::Plane(plane_body(&mut c)?),
        Kind::Leave => {
            c.end("leave")?;
            ClientMsg::Leave
        }
        k => return Err(FrameError::Kind(k as u8)),
    };
    Ok(m)
}

/// Parses a server message (header checked first).
pub fn parse_server(msg: &Bytes, max_len: usize) -> Result<ServerMsg, FrameError> {
    let (kind, body) = check(msg, max_len)?;
    let mut c = Cursor { b: body, at: 0 };
    let m = match kind {
        Kind::Welcome => {
            let you = c.u16("welcome id")?;
            let n = c.u16("welcome count")? as usize;
            if n > MAX_WELCOME_PARTICIPANTS {
                return Err(FrameError::Malformed("welcome count"));
            }
            let mut participants = Vec::with_capacity(n.min(c.b.len() / 4));
            for _ in 0..n {
                let id = c.u16("welcome participant id")?;
                let name = c.string(MAX_NAME_BYTES, "welcome participant name")?;
                participants.push(Participant { id, name });
            }
            c.end("welcome")?;
            ServerMsg::Welcome { you, participants }
        }
        Kind::Join => {
            let id = c.u16("join id")?;
            let name = c.string(MAX_NAME_BYTES, "join name")?;
            c.end("join")?;
            ServerMsg::Join(Participant { id, name })
        }
        Kind::Left => {
            let id = c.u16("leave id")?;
            c.end("leave")?;
            ServerMsg::Left { id }
        }
        Kind::PeerBdp => {
            let publisher = c.u16("bdp publisher")?;
            ServerMsg::PeerBdp {
                publisher,
                json: c.rest(),
            }
        }
        Kind::PeerPlane => {
            let publisher = c.u16("plane publisher")?;
            ServerMsg::PeerPlane {
                publisher,
                plane: plane_body(&mut c)?,
            }
        }
        Kind::Error => {
            let code = c.u16("error code")?;
            let message = c.string(MAX_ERROR_MESSAGE_BYTES, "error message")?;
            c.end("error")?;
            ServerMsg::Error { code, message }
        }
        k => return Err(FrameError::Kind(k as u8)),
    };
    Ok(m)
}

fn header(out: &mut BytesMut, kind: Kind, body_len: usize) {
    out.put_u8(VERSION);
    out.put_u8(kind as u8);
    out.put_u16_le(0);
    out.put_u32_le(body_len as u32);
}

fn put_str(out: &mut BytesMut, s: &str, max: usize) {
    let s = &s.as_bytes()[..s.len().min(max)];
    out.put_u16_le(s.len() as u16);
    out.put_slice(s);
}

fn put_plane(out: &mut BytesMut, p: &Plane) {
    out.put_u32_le(p.seq);
    out.put_u64_le(p.timestamp_us);
    out.put_u8(p.flags);
    out.put_u8(p.pad_bits);
    out.put_slice(&p.bits);
}

/// Writes a message with the header in front of `body`.
fn message(kind: Kind, body: impl FnOnce(&mut BytesMut)) -> Bytes {
    let mut out = BytesMut::with_capacity(64);
    header(&mut out, kind, 0);
    body(&mut out);
    let len = (out.len() - HEADER_BYTES) as u32;
    out[4..8].copy_from_slice(&len.to_le_bytes());
    out.freeze()
}

/// Encodes a client message.
pub fn encode_client(m: &ClientMsg) -> Bytes {
    match m {
        ClientMsg::Hello(h) => message(Kind::Hello, |o| {
            put_str(o, &h.room, MAX_ROOM_BYTES);
            put_str(o, &h.name, MAX_NAME_BYTES);
            put_str(o, &h.token, MAX_TOKEN_BYTES);
            o.put_u32_le(h.wants.kbps);
            o.put_u32_le(h.wants.groups);
        }),
        ClientMsg::Bdp(j) => message(Kind::Bdp, |o| o.put_slice(j)),
        ClientMsg::Plane(p) => message(Kind::Plane, |o| put_plane(o, p)),
        ClientMsg::Leave => message(Kind::Leave, |_| {}),
    }
}

/// Encodes a server message.
pub fn encode_server(m: &ServerMsg) -> Bytes {
    match m {
        ServerMsg::Welcome { you, participants } => message(Kind::Welcome, |o| {
            o.put_u16_le(*you);
            let n = participants.len().min(MAX_WELCOME_PARTICIPANTS);
            o.put_u16_le(n as u16);
            for p in &participants[..n] {
                o.put_u16_le(p.id);
                put_str(o, &p.name, MAX_NAME_BYTES);
            }
        }),
        ServerMsg::Join(p) => message(Kind::Join, |o| {
            o.put_u16_le(p.id);
            put_str(o, &p.name, MAX_NAME_BYTES);
        }),
        ServerMsg::Left { id } => message(Kind::Left, |o| o.put_u16_le(*id)),
        ServerMsg::PeerBdp { publisher, json } => message(Kind::PeerBdp, |o| {
            o.put_u16_le(*publisher);
            o.put_slice(json);
        }),
        ServerMsg::PeerPlane { publisher, plane } => message(Kind::PeerPlane, |o| {
            o.put_u16_le(*publisher);
            put_plane(o, plane);
        }),
        ServerMsg::Error { code, message: m } => message(Kind::Error, |o| {
            o.put_u16_le(*code);
            put_str(o, m, MAX_ERROR_MESSAGE_BYTES);
        }),
    }
}

/// A `PeerPlane` message for `publisher` from the body of a client's `Plane` message
/// (`plane_body`: everything after the client header), with one copy.
pub fn peer_plane_from_body(publisher: u16, plane_body: &[u8]) -> Bytes {
    let mut out = BytesMut::with_capacity(HEADER_BYTES + 2 + plane_body.len());
    header(&mut out, Kind::PeerPlane, 2 + plane_body.len());
    out.put_u16_le(publisher);
    out.put_slice(plane_body);
    out.freeze()
}

/// The plane inside a `PeerPlane` message made by [`peer_plane_from_body`] or
/// [`encode_server`] (no checks: for the relay's own messages).
pub fn plane_of_peer_message(msg: &Bytes) -> Option<Plane> {
    match parse_server(msg, usize::MAX) {
        Ok(ServerMsg::PeerPlane { plane, .. }) => Some(plane),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const MAX: usize = 1 << 16;

    fn plane(bits: Vec<u8>, pad: u8, flags: u8) -> Plane {
        Plane {
            seq: 7,
            timestamp_us: 123_456_789,
            flags,
            pad_bits: pad,
            bits: Bytes::from(bits),
        }
    }

    #[test]
    fn round_trips() {
        let msgs = [
            ClientMsg::Hello(Hello {
                room: "lobby".into(),
                name: "ann".into(),
                token: "1.2.ab".into(),
                wants: Wants { kbps: 4, groups: 3 },
            }),
            ClientMsg::Bdp(Bytes::from_static(b"{}")),
            ClientMsg::Plane(plane(vec![0, 0, 1, 0xBB, 0x80], 7, 3)),
            ClientMsg::Plane(plane(vec![0x5A, 0xC0], 6, 0)),
            ClientMsg::Leave,
        ];
        for m in &msgs {
            assert_eq!(&parse_client(&encode_client(m), MAX).unwrap(), m);
        }
        let msgs = [
            ServerMsg::Welcome {
                you: 3,
                participants: vec![Participant {
                    id: 1,
                    name: "bob".into(),
                }],
            },
            ServerMsg::Join(Participant {
                id: 9,
                name: "é".into(),
            }),
            ServerMsg::Left { id: 9 },
            ServerMsg::PeerBdp {
                publisher: 2,
                json: Bytes::from_static(b"{}"),
            },
            ServerMsg::PeerPlane {
                publisher: 2,
                plane: plane(vec![0x40], 0, 0),
            },
            ServerMsg::Error {
                code: 11,
                message: "forged token".into(),
            },
        ];
        for m in &msgs {
            assert_eq!(&parse_server(&encode_server(m), MAX).unwrap(), m);
        }
    }

    #[test]
    fn peer_plane_from_a_client_body() {
        let p = plane(vec![0x12, 0x30], 4, 0);
        let client = encode_client(&ClientMsg::Plane(p.clone()));
        let peer = peer_plane_from_body(5, &client[HEADER_BYTES..]);
        assert_eq!(
            parse_server(&peer, MAX).unwrap(),
            ServerMsg::PeerPlane {
                publisher: 5,
                plane: p
            }
        );
    }

    #[test]
    fn header_errors() {
        let ok = encode_client(&ClientMsg::Leave);
        assert_eq!(
            parse_client(&Bytes::from_static(&[1, 4]), MAX),
            Err(FrameError::Short(2))
        );
        let mut v = ok.to_vec();
        v[0] = 2;
        assert_eq!(
            parse_client(&Bytes::from(v), MAX),
            Err(FrameError::Version(2))
        );
        let mut v = ok.to_vec();
        v[1] = 0x81;
        assert_eq!(
            parse_client(&Bytes::from(v), MAX),
            Err(FrameError::Kind(0x81))
        );
        let mut v = ok.to_vec();
        v[4] = 1;
        assert!(matches!(
            parse_client(&Bytes::from(v), MAX),
            Err(FrameError::Length { .. })
        ));
        let big = Bytes::from(vec![0u8; MAX + 1]);
        assert!(matches!(
            parse_client(&big, MAX),
            Err(FrameError::TooLarge { .. })
        ));
        // Pad bits that are not zero, intra without start code.
        let bad = encode_client(&ClientMsg::Plane(plane(vec![0xFF], 3, 0)));
        assert_eq!(
            parse_client(&bad, MAX),
            Err(FrameError::Malformed("plane pad_bits"))
        );
        let bad = encode_client(&ClientMsg::Plane(plane(vec![0, 0, 1, 0xBB], 0, 2)));
        assert_eq!(
            parse_client(&bad, MAX),
            Err(FrameError::Malformed("plane flags"))
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

        /// Any bytes: an error or a message, never a panic; a message re-encodes to the same
        /// bytes (the parser accepts exactly one spelling of each message).
        #[test]
        fn any_bytes_parse_or_fail_cleanly(data in proptest::collection::vec(any::<u8>(), 0..200)) {
            let b = Bytes::from(data.clone());
            if let Ok(m) = parse_client(&b, 150) {
                prop_assert_eq!(encode_client(&m).to_vec(), data.clone());
            }
            if let Ok(m) = parse_server(&b, 150) {
                prop_assert_eq!(encode_server(&m).to_vec(), data);
            }
        }

        /// Valid headers with random bodies: exercises the body parsers, not just the header.
        #[test]
        fn random_bodies(kind in prop_oneof![Just(1u8), Just(2), Just(3), Just(4), Just(0x81), Just(0x82), Just(0x83), Just(0x84), Just(0x85), Just(0x86)],
                         body in proptest::collection::vec(any::<u8>(), 0..120)) {
            let mut v = vec![VERSION, kind, 0, 0];
            v.extend_from_slice(&(body.len() as u32).to_le_bytes());
            v.extend_from_slice(&body);
            let b = Bytes::from(v.clone());
            if let Ok(m) = parse_client(&b, MAX) {
                prop_assert_eq!(encode_client(&m).to_vec(), v.clone());
            }
            if let Ok(m) = parse_server(&b, MAX) {
                prop_assert_eq!(encode_server(&m).to_vec(), v);
            }
        }

        #[test]
        fn planes_round_trip(seq in any::<u32>(), ts in any::<u64>(), bits in proptest::collection::vec(any::<u8>(), 1..60), pad in 0u8..8) {
            let mut bits = bits;
            let last = bits.len() - 1;
            bits[last] &= 0xFFu8 << pad;
            let p = Plane { seq, timestamp_us: ts, flags: 0, pad_bits: pad, bits: Bytes::from(bits) };
            let m = ServerMsg::PeerPlane { publisher: 1, plane: p };
            prop_assert_eq!(parse_server(&encode_server(&m), MAX).unwrap(), m);
        }
    }
}
