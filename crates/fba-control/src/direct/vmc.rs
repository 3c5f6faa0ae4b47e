//! Live trackers over UDP: the VMC protocol's OSC messages, parsed by a small checked OSC
//! reader.
//!
//! VMC (Virtual Motion Capture) is the OSC dialect tracking tools already speak. fba reads
//! `/VMC/Ext/Tra/Pos` (a tracker), `/VMC/Ext/Hmd/Pos` (the headset: the head) and
//! `/VMC/Ext/Con/Pos` (a controller), each with arguments `(s serial, f px, f py, f pz, f qx,
//! f qy, f qz, f qw)`, and `/VMC/Ext/T (f time)`; other addresses are ignored. VMC uses Unity's
//! left-handed frame (X right, Y up, Z forward, metres); fba's is right-handed with X the body's
//! left, so a reading converts by mirroring X: `p = (−px, py, pz)`, `q = (qx, −qy, −qz, qw)`.
//! A serial names its role ([`Role::from_name`]: `head`, `LeftHand`, `l_foot`, `hips`, …) or is
//! mapped by [`VmcReceiver::map_serial`]; `/VMC/Ext/Hmd/Pos` is the head whatever its serial.
//!
//! One OSC packet — a message or a bundle, whose elements are applied in order — is one instant:
//! [`VmcReceiver::feed`] returns a [`TrackerFrame`] of the trackers the packet carried, timed by
//! the packet's `/VMC/Ext/T`, else the bundle's time tag, else the receive time.
//!
//! OSC 1.0 syntax (the parser's checks): a packet is a message, starting with `/`, or a bundle,
//! starting with `#bundle\0`, then an 8-byte time tag and elements, each an `int32` byte count
//! (positive, a multiple of 4, within the packet) and a packet. A message is an address and a
//! type tag string `,…`, each NUL-terminated and padded to 4 bytes, then the arguments: `i` `f`
//! (4 bytes, big-endian), `h` `d` `t` (8), `s` `S` (padded string), `b` (int32 length, bytes,
//! padding), `T` `F` `N` `I` (none). Anything else, truncation, nesting deeper than
//! [`MAX_DEPTH`] or more than [`MAX_ELEMENTS`] elements is an [`OscError`], never a panic.

use super::tracker::{Role, TrackerFrame, TrackerPose};
use std::collections::HashMap;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// Deepest bundle nesting accepted.
pub const MAX_DEPTH: usize = 8;
/// Most elements (messages and bundles) in one packet.
pub const MAX_ELEMENTS: usize = 1024;
/// Largest packet read, bytes (a UDP datagram).
pub const MAX_PACKET: usize = 65_536;

/// Why an OSC packet was rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OscError {
    /// Not OSC: bad syntax at a byte offset.
    #[error("malformed OSC {what} at byte {offset}")]
    Malformed {
        /// The syntax element.
        what: &'static str,
        /// Byte offset in the packet.
        offset: usize,
    },
    /// Valid OSC, but a VMC message with wrong arguments or values.
    #[error("{address}: {message}")]
    Vmc {
        /// The OSC address.
        address: String,
        /// What is wrong.
        message: String,
    },
    /// Too deep or too many elements.
    #[error("OSC packet over the limit: {0}")]
    Limit(&'static str),
}

/// One OSC argument.
#[derive(Clone, Debug, PartialEq)]
pub enum OscArg {
    /// `i`.
    Int(i32),
    /// `f`.
    Float(f32),
    /// `s` or `S`.
    Str(String),
    /// `b`.
    Blob(Vec<u8>),
    /// `h`.
    Long(i64),
    /// `d`.
    Double(f64),
    /// `t`: NTP time tag.
    Time(u64),
    /// `T` / `F`.
    Bool(bool),
    /// `N`.
    Nil,
    /// `I`.
    Impulse,
}

/// One OSC message.
#[derive(Clone, Debug, PartialEq)]
pub struct OscMessage {
    /// Address pattern.
    pub address: String,
    /// Arguments.
    pub args: Vec<OscArg>,
}

/// A packet: a message or a bundle.
#[derive(Clone, Debug, PartialEq)]
pub enum OscPacket {
    /// A message.
    Message(OscMessage),
    /// A bundle: time tag and elements.
    Bundle(u64, Vec<OscPacket>),
}

struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
    base: usize,
}

impl<'a> Cursor<'a> {
    fn err(&self, what: &'static str) -> OscError {
        OscError::Malformed {
            what,
            offset: self.base + self.at,
        }
    }
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], OscError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                let s = &self.b[self.at..e];
                self.at = e;
                Ok(s)
            }
            None => Err(self.err(what)),
        }
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, OscError> {
        let s = self.take(4, what)?;
        Ok(u32::from_be_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self, what: &'static str) -> Result<u64, OscError> {
        let hi = self.u32(what)? as u64;
        let lo = self.u32(what)? as u64;
        Ok(hi << 32 | lo)
    }
    fn string(&mut self, what: &'static str) -> Result<String, OscError> {
        let rest = &self.b[self.at..];
        let n = rest
            .iter()
            .position(|&c| c == 0)
            .ok_or_else(|| self.err(what))?;
        let s = std::str::from_utf8(&rest[..n])
            .map_err(|_| self.err(what))?
            .to_string();
        let padded = (n + 4) & !3;
        self.take(padded, what)?;
        Ok(s)
    }
}

/// Parses one OSC packet.
pub fn parse_packet(bytes: &[u8]) -> Result<OscPacket, OscError> {
    let mut count = 0;
    parse_at(bytes, 0, 0, &mut count)
}

fn parse_at(b: &[u8], base: usize, depth: usize, count: &mut usize) -> Result<OscPacket, OscError> {
    *count += 1;
    if *count > MAX_ELEMENTS {
        return Err(OscError::Limit("too many elements"));
    }
    let mut c = Cursor { b, at: 0, base };
    if b.len() % 4 != 0 {
        return Err(c.err("packet size (not a multiple of 4)"));
    }
    if b.starts_with(b"#bundle\0") {
        if depth >= MAX_DEPTH {
            return Err(OscError::Limit("bundles nested too deep"));
        }
        c.take(8, "bundle header")?;
        let tag = c.u64("bundle time tag")?;
        let mut elems = Vec::new();
        while c.at < b.len() {
            let n = c.u32("bundle element size")? as usize;
            if n == 0 || n % 4 != 0 {
                return Err(c.err("bundle element size"));
            }
            let start = c.at;
            let body = c.take(n, "bundle element")?;
            elems.push(parse_at(body, base + start, depth + 1, count)?);
        }
        return Ok(OscPacket::Bundle(tag, elems));
    }
    if b.first() != Some(&b'/') {
        return Err(c.err("address (must start with '/')"));
    }
    let address = c.string("address")?;
    let mut args = Vec::new();
    if c.at == b.len() {
        // OSC 1.0 allows a message without a type tag string: no arguments.
        return Ok(OscPacket::Message(OscMessage { address, args }));
    }
    let tags = c.string("type tag string")?;
    let Some(tags) = tags.strip_prefix(',') else {
        return Err(c.err("type tag string (must start with ',')"));
    };
    for t in tags.chars() {
        args.push(match t {
            'i' => OscArg::Int(c.u32("int32 argument")? as i32),
            'f' => OscArg::Float(f32::from_bits(c.u32("float32 argument")?)),
            'h' => OscArg::Long(c.u64("int64 argument")? as i64),
            'd' => OscArg::Double(f64::from_bits(c.u64("float64 argument")?)),
            't' => OscArg::Time(c.u64("time tag argument")?),
            's' | 'S' => OscArg::Str(c.string("string argument")?),
            'b' => {
                let n = c.u32("blob size")? as usize;
                let data = c.take(n, "blob")?.to_vec();
                let pad = (4 - n % 4) % 4;
                c.take(pad, "blob padding")?;
                OscArg::Blob(data)
            }
            'T' => OscArg::Bool(true),
            'F' => OscArg::Bool(false),
            'N' => OscArg::Nil,
            'I' => OscArg::Impulse,
            _ => return Err(c.err("type tag (unknown type)")),
        });
    }
    if c.at != b.len() {
        return Err(c.err("message end (bytes after the arguments)"));
    }
    Ok(OscPacket::Message(OscMessage { address, args }))
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(s.as_bytes());
    out.push(0);
    while out.len() % 4 != 0 {
        out.push(0);
    }
}

/// Encodes a message (for senders and tests).
pub fn encode_message(m: &OscMessage) -> Vec<u8> {
    let mut out = Vec::new();
    put_str(&mut out, &m.address);
    let mut tags = String::from(",");
    let mut data = Vec::new();
    for a in &m.args {
        match a {
            OscArg::Int(v) => {
                tags.push('i');
                data.extend_from_slice(&v.to_be_bytes());
            }
            OscArg::Float(v) => {
                tags.push('f');
                data.extend_from_slice(&v.to_bits().to_be_bytes());
            }
            OscArg::Str(s) => {
                tags.push('s');
                put_str(&mut data, s);
            }
            OscArg::Blob(b) => {
                tags.push('b');
                data.extend_from_slice(&(b.len() as u32).to_be_bytes());
                data.extend_from_slice(b);
                while data.len() % 4 != 0 {
                    data.push(0);
                }
            }
            OscArg::Long(v) => {
                tags.push('h');
                data.extend_from_slice(&v.to_be_bytes());
            }
            OscArg::Double(v) => {
                tags.push('d');
                data.extend_from_slice(&v.to_bits().to_be_bytes());
            }
            OscArg::Time(v) => {
                tags.push('t');
                data.extend_from_slice(&v.to_be_bytes());
            }
            OscArg::Bool(true) => tags.push('T'),
            OscArg::Bool(false) => tags.push('F'),
            OscArg::Nil => tags.push('N'),
            OscArg::Impulse => tags.push('I'),
        }
    }
    put_str(&mut out, &tags);
    out.extend_from_slice(&data);
    out
}

/// Encodes a bundle of already encoded elements.
pub fn encode_bundle(time_tag: u64, elements: &[Vec<u8>]) -> Vec<u8> {
    let mut out = b"#bundle\0".to_vec();
    out.extend_from_slice(&time_tag.to_be_bytes());
    for e in elements {
        out.extend_from_slice(&(e.len() as u32).to_be_bytes());
        out.extend_from_slice(e);
    }
    out
}

/// The VMC message of one tracker reading (fba frame in, Unity frame on the wire).
pub fn tracker_message(serial: &str, pose: &TrackerPose) -> OscMessage {
    let p = pose.position;
    let q = pose.orientation;
    OscMessage {
        address: "/VMC/Ext/Tra/Pos".into(),
        args: std::iter::once(OscArg::Str(serial.into()))
            .chain(
                [-p.x, p.y, p.z, q.x, -q.y, -q.z, q.w]
                    .into_iter()
                    .map(|v| OscArg::Float(v as f32)),
            )
            .collect(),
    }
}

/// One frame as a VMC bundle: a `/VMC/Ext/T` and one tracker message per role, serials the
/// role names.
pub fn frame_bundle(f: &TrackerFrame) -> Vec<u8> {
    let mut el = vec![encode_message(&OscMessage {
        address: "/VMC/Ext/T".into(),
        args: vec![OscArg::Float(f.time as f32)],
    })];
    for r in f.roles() {
        el.push(encode_message(&tracker_message(
            r.name(),
            f.get(r).expect("seen"),
        )));
    }
    encode_bundle(1, &el)
}

/// Turns VMC packets into tracker frames.
#[derive(Clone, Debug, Default)]
pub struct VmcReceiver {
    serials: HashMap<String, Role>,
    last_time: Option<f64>,
}

/// NTP time tag → seconds (the immediate tag 1 gives `None`).
fn tag_seconds(tag: u64) -> Option<f64> {
    (tag > 1).then(|| (tag >> 32) as f64 + (tag & 0xFFFF_FFFF) as f64 / 4_294_967_296.0)
}

impl VmcReceiver {
    /// A receiver that knows serials by role name.
    pub fn new() -> VmcReceiver {
        VmcReceiver::default()
    }

    /// Maps a tracker serial to a role.
    pub fn map_serial(&mut self, serial: impl Into<String>, role: Role) {
        self.serials.insert(serial.into(), role);
    }

    fn role_of(&self, serial: &str) -> Option<Role> {
        self.serials
            .get(serial)
            .copied()
            .or_else(|| Role::from_name(serial))
    }

    /// Reads one packet received at `now` seconds. `Ok(None)`: valid, but no tracker in it.
    /// A frame's time never goes backward: a stale time becomes the last one plus a microsecond.
    pub fn feed(&mut self, bytes: &[u8], now: f64) -> Result<Option<TrackerFrame>, OscError> {
        let p = parse_packet(bytes)?;
        let mut frame = TrackerFrame::new(now);
        let mut time = None;
        let mut any = false;
        self.apply(&p, &mut frame, &mut time, &mut any)?;
        if !any {
            return Ok(None);
        }
        let mut t = time.unwrap_or(now);
        if !t.is_finite() {
            t = now;
        }
        if let Some(last) = self.last_time
            && t <= last
        {
            t = last + 1e-6;
        }
        self.last_time = Some(t);
        frame.time = t;
        Ok(Some(frame))
    }

    fn apply(
        &self,
        p: &OscPacket,
        frame: &mut TrackerFrame,
        time: &mut Option<f64>,
        any: &mut bool,
    ) -> Result<(), OscError> {
        match p {
            OscPacket::Bundle(tag, elems) => {
                if time.is_none() {
                    *time = tag_seconds(*tag);
                }
                for e in elems {
                    self.apply(e, frame, time, any)?;
                }
            }
            OscPacket::Message(m) => {
                let bad = |message: String| OscError::Vmc {
                    address: m.address.clone(),
                    message,
                };
                match m.address.as_str() {
                    "/VMC/Ext/T" => {
                        if let Some(OscArg::Float(t)) = m.args.first() {
                            *time = Some(*t as f64);
                        }
                    }
                    "/VMC/Ext/Tra/Pos" | "/VMC/Ext/Hmd/Pos" | "/VMC/Ext/Con/Pos" => {
                        let [OscArg::Str(serial), rest @ ..] = m.args.as_slice() else {
                            return Err(bad("first argument is not the serial string".into()));
                        };
                        let mut v = [0f64; 7];
                        if rest.len() < 7 {
                            return Err(bad(format!("{} numbers, expected 7", rest.len())));
                        }
                        for (o, a) in v.iter_mut().zip(rest) {
                            *o = match a {
                                OscArg::Float(x) => *x as f64,
                                OscArg::Double(x) => *x,
                                other => {
                                    return Err(bad(format!("argument {other:?} is not a number")));
                                }
                            };
                        }
                        let role = if m.address == "/VMC/Ext/Hmd/Pos" {
                            Some(Role::Head)
                        } else {
                            self.role_of(serial)
                        };
                        let Some(role) = role else {
                            return Ok(()); // an unmapped serial: not ours
                        };
                        let pose =
                            TrackerPose::checked([-v[0], v[1], v[2]], [v[3], -v[4], -v[5], v[6]])
                                .map_err(bad)?;
                        frame.set(role, Some(pose));
                        *any = true;
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
}

/// When to stop receiving.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReceiveBound {
    /// After this many frames.
    pub frames: Option<usize>,
    /// After this long.
    pub seconds: Option<f64>,
}

/// What [`receive`] saw.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReceiveReport {
    /// Packets read.
    pub packets: usize,
    /// Packets rejected, with the first few reasons.
    pub rejected: usize,
    /// Up to ten reasons.
    pub reasons: Vec<String>,
}

/// Receives VMC packets on `socket` until `bound`, calling `on_frame` for each frame. A bad
/// packet is counted and skipped: it never stops the stream. Returns on the bound or an I/O
/// error other than a timeout.
pub fn receive(
    socket: &UdpSocket,
    receiver: &mut VmcReceiver,
    bound: ReceiveBound,
    mut on_frame: impl FnMut(TrackerFrame),
) -> std::io::Result<ReceiveReport> {
    let start = Instant::now();
    let mut buf = vec![0u8; MAX_PACKET];
    let mut frames = 0usize;
    let mut report = ReceiveReport::default();
    socket.set_read_timeout(Some(Duration::from_millis(50)))?;
    loop {
        if bound.frames.is_some_and(|n| frames >= n) {
            break;
        }
        let elapsed = start.elapsed().as_secs_f64();
        if bound.seconds.is_some_and(|s| elapsed >= s) {
            break;
        }
        match socket.recv(&mut buf) {
            Ok(n) => {
                report.packets += 1;
                match receiver.feed(&buf[..n], start.elapsed().as_secs_f64()) {
                    Ok(Some(f)) => {
                        frames += 1;
                        on_frame(f);
                    }
                    Ok(None) => {}
                    Err(e) => {
                        report.rejected += 1;
                        if report.reasons.len() < 10 {
                            report.reasons.push(e.to_string());
                        }
                    }
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DMat3, DVec3};

    #[test]
    fn round_trip_through_unity_frame() {
        let pose = TrackerPose::new(
            DVec3::new(0.2, 1.1, 0.3),
            DMat3::from_rotation_y(0.7) * DMat3::from_rotation_x(0.2),
        );
        let mut f = TrackerFrame::new(2.5);
        f.set(Role::LeftFoot, Some(pose));
        let mut rx = VmcReceiver::new();
        let got = rx.feed(&frame_bundle(&f), 0.0).unwrap().unwrap();
        assert!((got.time - 2.5).abs() < 1e-6);
        let p = got.get(Role::LeftFoot).unwrap();
        assert!((p.position - pose.position).length() < 1e-6);
        assert!(p.orientation.dot(pose.orientation).abs() > 1.0 - 1e-9);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        let good = frame_bundle(&TrackerFrame::new(0.0));
        for n in 0..good.len() {
            let _ = parse_packet(&good[..n]);
        }
        let mut x: u32 = 7;
        for _ in 0..2000 {
            let len = (x % 64) as usize;
            let bytes: Vec<u8> = (0..len)
                .map(|_| {
                    x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
                    (x >> 16) as u8
                })
                .collect();
            let _ = parse_packet(&bytes);
            let mut b2 = b"#bundle\0".to_vec();
            b2.extend_from_slice(&bytes);
            let _ = VmcReceiver::new().feed(&b2, 0.0);
        }
        assert!(matches!(
            parse_packet(b"abc\0"),
            Err(OscError::Malformed { offset: 0, .. })
        ));
        let mut deep = encode_message(&OscMessage {
            address: "/a".into(),
            args: vec![],
        });
        for _ in 0..20 {
            deep = encode_bundle(1, &[deep]);
        }
        assert_eq!(
            parse_packet(&deep),
            Err(OscError::Limit("bundles nested too deep"))
        );
    }
}
