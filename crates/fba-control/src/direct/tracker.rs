//! Tracker readings: the vocabulary of direct control, and the JSON-lines file that carries them.
//!
//! A tracker is a 6-DOF sensor strapped to one body segment (a Flock-of-Birds receiver, a VR
//! headset or controller, a Vive tracker). Each reading is a position in metres and an
//! orientation as a unit quaternion, in fba's world frame: Y up, X the body's left, Z forward
//! (H-Anim), right-handed. Readings from tools with other conventions are converted on input
//! (see [`super::vmc`] for Unity's left-handed frame).
//!
//! # The JSON-lines format (`.jsonl`)
//!
//! One JSON object per line, one line per instant; blank lines are ignored. An optional first
//! line `{"format": "fba-trackers", "version": 1}` names the format. Every other line is
//!
//! ```json
//! {"t": 0.0333, "head": {"p": [0.0, 1.62, 0.03], "q": [0, 0, 0, 1]}, "l_hand": {"p": [0.2, 0.87, -0.05], "q": [0, 0, 0, 1]}}
//! ```
//!
//! * `t`: seconds, finite, strictly increasing from line to line;
//! * one member per tracker present at that instant, named by its role ([`Role::name`]):
//!   `head`, `l_hand`, `r_hand`, `pelvis`, `l_foot`, `r_foot`, and optionally `l_elbow`,
//!   `r_elbow`, `l_knee`, `r_knee`, `chest`;
//! * `p`: position `[x, y, z]` in metres (each within ±[`MAX_COORD_M`]); `q`: orientation
//!   `[x, y, z, w]`, normalised on reading (a norm outside 0.5–2 is an error, not a rounding).
//!
//! A tracker absent from a line is not seen at that instant (a dropout); the solver holds or
//! falls back as [`super::ik`] describes. Errors name the 1-based line. [`JsonLinesReader`]
//! reports a bad line and goes on with the next one, so one bad reading never stops a stream;
//! [`read_jsonl`] stops at the first.

use glam::{DMat3, DQuat, DVec3};
use serde_json::Value;
use std::io::BufRead;

/// Largest absolute coordinate accepted, metres.
pub const MAX_COORD_M: f64 = 1000.0;
/// Longest line the reader accepts, bytes.
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// The `format` of the optional header line.
pub const FORMAT: &str = "fba-trackers";
/// The version this build reads and writes.
pub const VERSION: u64 = 1;

/// Number of tracker roles.
pub const NUM_ROLES: usize = 11;

/// Where a tracker sits on the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// On the head (a headset): drives the skull base.
    Head,
    /// On the back of the left hand (a controller): drives the left wrist.
    LeftHand,
    /// On the back of the right hand.
    RightHand,
    /// On the pelvis (a belt): drives the body root.
    Pelvis,
    /// On the left foot: drives the left ankle.
    LeftFoot,
    /// On the right foot.
    RightFoot,
    /// On the left upper arm near the elbow: a pole hint for the left arm.
    LeftElbow,
    /// Right elbow.
    RightElbow,
    /// On the left thigh near the knee: a pole hint for the left leg.
    LeftKnee,
    /// Right knee.
    RightKnee,
    /// On the sternum: splits the spine's bend.
    Chest,
}

impl Role {
    /// Every role, in the order of [`Role::index`].
    pub const ALL: [Role; NUM_ROLES] = [
        Role::Head,
        Role::LeftHand,
        Role::RightHand,
        Role::Pelvis,
        Role::LeftFoot,
        Role::RightFoot,
        Role::LeftElbow,
        Role::RightElbow,
        Role::LeftKnee,
        Role::RightKnee,
        Role::Chest,
    ];

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Role::Head => "head",
            Role::LeftHand => "l_hand",
            Role::RightHand => "r_hand",
            Role::Pelvis => "pelvis",
            Role::LeftFoot => "l_foot",
            Role::RightFoot => "r_foot",
            Role::LeftElbow => "l_elbow",
            Role::RightElbow => "r_elbow",
            Role::LeftKnee => "l_knee",
            Role::RightKnee => "r_knee",
            Role::Chest => "chest",
        }
    }

    /// The role named `name` ([`Role::name`], or a common alias such as `LeftHand`, `hips`,
    /// `waist`), compared without case, `_` or `-`.
    pub fn from_name(name: &str) -> Option<Role> {
        let n: String = name
            .chars()
            .filter(|c| *c != '_' && *c != '-' && *c != ' ')
            .flat_map(char::to_lowercase)
            .collect();
        Some(match n.as_str() {
            "head" | "hmd" => Role::Head,
            "lhand" | "lefthand" | "handl" | "lwrist" | "leftwrist" => Role::LeftHand,
            "rhand" | "righthand" | "handr" | "rwrist" | "rightwrist" => Role::RightHand,
            "pelvis" | "hips" | "hip" | "waist" | "root" => Role::Pelvis,
            "lfoot" | "leftfoot" | "footl" | "lankle" | "leftankle" => Role::LeftFoot,
            "rfoot" | "rightfoot" | "footr" | "rankle" | "rightankle" => Role::RightFoot,
            "lelbow" | "leftelbow" | "elbowl" => Role::LeftElbow,
            "relbow" | "rightelbow" | "elbowr" => Role::RightElbow,
            "lknee" | "leftknee" | "kneel" => Role::LeftKnee,
            "rknee" | "rightknee" | "kneer" => Role::RightKnee,
            "chest" | "sternum" | "upperchest" => Role::Chest,
            _ => return None,
        })
    }

    /// Position in [`Role::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The H-Anim joint whose frame this tracker measures (after calibration).
    pub fn joint_name(self) -> &'static str {
        match self {
            Role::Head => "skullbase",
            Role::LeftHand => "l_wrist",
            Role::RightHand => "r_wrist",
            Role::Pelvis => "HumanoidRoot",
            Role::LeftFoot => "l_ankle",
            Role::RightFoot => "r_ankle",
            Role::LeftElbow => "l_elbow",
            Role::RightElbow => "r_elbow",
            Role::LeftKnee => "l_knee",
            Role::RightKnee => "r_knee",
            Role::Chest => "vt6",
        }
    }
}

/// One reading of one tracker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerPose {
    /// Position, metres (world frame).
    pub position: DVec3,
    /// Orientation (world frame), unit.
    pub orientation: DQuat,
}

impl TrackerPose {
    /// A pose from a position and a rotation matrix.
    pub fn new(position: DVec3, rotation: DMat3) -> TrackerPose {
        TrackerPose {
            position,
            orientation: DQuat::from_mat3(&rotation).normalize(),
        }
    }

    /// The orientation as a matrix.
    pub fn rotation(&self) -> DMat3 {
        DMat3::from_quat(self.orientation)
    }

    /// Checks a reading from outside: finite, within [`MAX_COORD_M`], a quaternion near unit
    /// length (normalised here). `Err` says what is wrong.
    pub fn checked(position: [f64; 3], quat: [f64; 4]) -> Result<TrackerPose, String> {
        if !position
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_COORD_M)
        {
            return Err(format!(
                "position {position:?} is not finite metres within ±{MAX_COORD_M}"
            ));
        }
        if !quat.iter().all(|v| v.is_finite()) {
            return Err(format!("orientation {quat:?} is not finite"));
        }
        let q = DQuat::from_array(quat);
        let n = q.length();
        if !(0.5..=2.0).contains(&n) {
            return Err(format!(
                "orientation {quat:?} has norm {n:.3}, not a unit quaternion [x, y, z, w]"
            ));
        }
        Ok(TrackerPose {
            position: DVec3::from_array(position),
            orientation: q / n,
        })
    }
}

/// Every tracker seen at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerFrame {
    /// Seconds.
    pub time: f64,
    /// The reading of each role, by [`Role::index`]; `None`: not seen.
    pub poses: [Option<TrackerPose>; NUM_ROLES],
}

impl TrackerFrame {
    /// A frame with no reading.
    pub fn new(time: f64) -> TrackerFrame {
        TrackerFrame {
            time,
            poses: [None; NUM_ROLES],
        }
    }

    /// The reading of `role`.
    pub fn get(&self, role: Role) -> Option<&TrackerPose> {
        self.poses[role.index()].as_ref()
    }

    /// Sets (or clears) the reading of `role`.
    pub fn set(&mut self, role: Role, pose: Option<TrackerPose>) {
        self.poses[role.index()] = pose;
    }

    /// The roles seen.
    pub fn roles(&self) -> impl Iterator<Item = Role> + '_ {
        Role::ALL.into_iter().filter(|r| self.get(*r).is_some())
    }

    /// This frame as one line of the JSON-lines format (no newline).
    pub fn to_json_line(&self) -> String {
        let mut m = serde_json::Map::new();
        m.insert("t".into(), Value::from(self.time));
        for r in self.roles() {
            let p = self.get(r).expect("seen");
            let q = p.orientation.to_array();
            m.insert(
                r.name().into(),
                serde_json::json!({"p": p.position.to_array(), "q": q}),
            );
        }
        Value::Object(m).to_string()
    }
}

/// Why a tracker file line was rejected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TrackerError {
    /// A line that is not a valid reading.
    #[error("line {line}: {message}")]
    Line {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Reading failed.
    #[error("read error after line {line}: {message}")]
    Io {
        /// The last line read.
        line: usize,
        /// The I/O error.
        message: String,
    },
}

fn vec_of<const N: usize>(v: &Value, what: &str) -> Result<[f64; N], String> {
    let a = v
        .as_array()
        .ok_or_else(|| format!("{what} is not an array of {N} numbers"))?;
    if a.len() != N {
        return Err(format!("{what} has {} numbers, expected {N}", a.len()));
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x
            .as_f64()
            .ok_or_else(|| format!("{what} holds {x}, not a number"))?;
    }
    Ok(out)
}

/// Parses one line. `Ok(None)`: a blank line or the header.
fn parse_line(text: &str, header_allowed: bool) -> Result<Option<TrackerFrame>, String> {
    let t = text.trim();
    if t.is_empty() {
        return Ok(None);
    }
    let v: Value = serde_json::from_str(t).map_err(|e| format!("not JSON: {e}"))?;
    let obj = v
        .as_object()
        .ok_or("not a JSON object (one reading per line)")?;
    if let Some(f) = obj.get("format") {
        if !header_allowed {
            return Err("a header line (\"format\") is only allowed first".into());
        }
        if f.as_str() != Some(FORMAT) {
            return Err(format!("\"format\" is {f}, expected {FORMAT:?}"));
        }
        match obj.get("version").and_then(Value::as_u64) {
            Some(VERSION) => {}
            other => {
                return Err(format!(
                    "version {other:?} is not supported (this build reads version {VERSION})"
                ));
            }
        }
        return Ok(None);
    }
    let time = obj
        .get("t")
        .ok_or("no \"t\" (seconds)")?
        .as_f64()
        .filter(|t| t.is_finite())
        .ok_or("\"t\" is not a finite number of seconds")?;
    let mut frame = TrackerFrame::new(time);
    for (k, val) in obj {
        if k == "t" {
            continue;
        }
        let role = Role::from_name(k)
            .filter(|r| r.name() == k)
            .ok_or_else(|| format!("unknown tracker {k:?} (roles: head, l_hand, r_hand, pelvis, l_foot, r_foot, l_elbow, r_elbow, l_knee, r_knee, chest)"))?;
        let o = val
            .as_object()
            .ok_or_else(|| format!("{k}: not an object {{\"p\": [..], \"q\": [..]}}"))?;
        if let Some(extra) = o.keys().find(|x| *x != "p" && *x != "q") {
            return Err(format!("{k}: unknown member {extra:?}"));
        }
        let p = vec_of::<3>(o.get("p").ok_or_else(|| format!("{k}: no \"p\""))?, "p")
            .map_err(|e| format!("{k}: {e}"))?;
        let q = vec_of::<4>(o.get("q").ok_or_else(|| format!("{k}: no \"q\""))?, "q")
            .map_err(|e| format!("{k}: {e}"))?;
        let pose = TrackerPose::checked(p, q).map_err(|e| format!("{k}: {e}"))?;
        frame.set(role, Some(pose));
    }
    Ok(Some(frame))
}

/// Reads tracker frames line by line. Each item is a frame or the error of one line; the
/// reader goes on after an error (a stream survives bad readings). Timestamps must increase:
/// a line whose `t` is not later than the last accepted one is an error.
pub struct JsonLinesReader<R> {
    input: R,
    line: usize,
    last_time: Option<f64>,
    seen_data: bool,
    buf: Vec<u8>,
    done: bool,
}

impl<R: BufRead> JsonLinesReader<R> {
    /// Reads from `input`.
    pub fn new(input: R) -> JsonLinesReader<R> {
        JsonLinesReader {
            input,
            line: 0,
            last_time: None,
            seen_data: false,
            buf: Vec::new(),
            done: false,
        }
    }

    /// Reads one line into `buf`, at most [`MAX_LINE_BYTES`] kept; `Ok(false)` at the end.
    fn read_line(&mut self) -> std::io::Result<(bool, bool)> {
        self.buf.clear();
        let mut too_long = false;
        loop {
            let chunk = self.input.fill_buf()?;
            if chunk.is_empty() {
                return Ok((!self.buf.is_empty() || too_long, too_long));
            }
            let (take, end) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i + 1, true),
                None => (chunk.len(), false),
            };
            let room = MAX_LINE_BYTES.saturating_sub(self.buf.len());
            if take > room {
                too_long = true;
                self.buf.extend_from_slice(&chunk[..room]);
            } else {
                self.buf.extend_from_slice(&chunk[..take]);
            }
            self.input.consume(take);
            if end {
                return Ok((true, too_long));
            }
        }
    }
}

impl<R: BufRead> Iterator for JsonLinesReader<R> {
    type Item = Result<TrackerFrame, TrackerError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let (got, too_long) = match self.read_line() {
                Ok(x) => x,
                Err(e) => {
                    self.done = true;
                    return Some(Err(TrackerError::Io {
                        line: self.line,
                        message: e.to_string(),
                    }));
                }
            };
            if !got {
                self.done = true;
                return None;
            }
            self.line += 1;
            let line = self.line;
            let err = |message: String| Some(Err(TrackerError::Line { line, message }));
            if too_long {
                return err(format!("longer than {MAX_LINE_BYTES} bytes"));
            }
            let Ok(text) = std::str::from_utf8(&self.buf) else {
                return err("not UTF-8".into());
            };
            match parse_line(text, !self.seen_data) {
                Err(m) => return err(m),
                Ok(None) => {
                    if !text.trim().is_empty() {
                        self.seen_data = true;
                    }
                }
                Ok(Some(f)) => {
                    self.seen_data = true;
                    if let Some(last) = self.last_time
                        && f.time <= last
                    {
                        return err(format!(
                            "time {} is not after the previous reading's {last}",
                            f.time
                        ));
                    }
                    self.last_time = Some(f.time);
                    return Some(Ok(f));
                }
            }
        }
        None
    }
}

/// Reads a whole JSON-lines text, stopping at the first bad line.
pub fn read_jsonl(text: &str) -> Result<Vec<TrackerFrame>, TrackerError> {
    JsonLinesReader::new(text.as_bytes()).collect()
}

/// Writes frames as JSON-lines text, with the header line.
pub fn write_jsonl(frames: &[TrackerFrame]) -> String {
    let mut s = format!("{{\"format\": \"{FORMAT}\", \"version\": {VERSION}}}\n");
    for f in frames {
        s.push_str(&f.to_json_line());
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let mut f = TrackerFrame::new(0.5);
        f.set(
            Role::LeftHand,
            Some(TrackerPose::new(
                DVec3::new(0.2, 0.9, -0.05),
                DMat3::from_rotation_y(0.3),
            )),
        );
        let back = read_jsonl(&write_jsonl(std::slice::from_ref(&f))).unwrap();
        assert_eq!(back.len(), 1);
        let p = back[0].get(Role::LeftHand).unwrap();
        assert!((p.position - f.get(Role::LeftHand).unwrap().position).length() < 1e-12);
        assert!(back[0].get(Role::Head).is_none());
        for r in Role::ALL {
            assert_eq!(Role::from_name(r.name()), Some(r));
        }
    }

    #[test]
    fn errors_name_the_line_and_the_stream_goes_on() {
        let text = "{\"format\": \"fba-trackers\", \"version\": 1}\n\n{\"t\": 0, \"head\": {\"p\": [0,1.6,0], \"q\": [0,0,0,1]}}\n{\"t\": 1, \"head\": {\"p\": [0,1.6], \"q\": [0,0,0,1]}}\n{\"t\": 0}\n{\"t\": 2, \"nose\": {}}\n{\"t\": 3}\n";
        let items: Vec<_> = JsonLinesReader::new(text.as_bytes()).collect();
        assert_eq!(items.len(), 5);
        assert!(items[0].is_ok());
        let msg = |i: usize| items[i].as_ref().unwrap_err().to_string();
        assert!(
            msg(1).starts_with("line 4:") && msg(1).contains("p has 2"),
            "{}",
            msg(1)
        );
        assert!(
            msg(2).starts_with("line 5:") && msg(2).contains("not after"),
            "{}",
            msg(2)
        );
        assert!(
            msg(3).starts_with("line 6:") && msg(3).contains("nose"),
            "{}",
            msg(3)
        );
        assert!(items[4].as_ref().is_ok_and(|f| f.time == 3.0));
        let e = read_jsonl(text).unwrap_err();
        assert!(matches!(e, TrackerError::Line { line: 4, .. }), "{e}");
    }
}
