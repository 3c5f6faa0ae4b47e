// The relay's pose feed (docs/PROTOCOL.md), apart from drawing: the WebSocket URL, the text
// messages (welcome, join, leave, error) and the binary pose records, checked before use.
//
// Binary pose message, little-endian: u8 kind = 1, u8 0, u16 participant id, u32 frame seq,
// f32 kbps, then the record fba writes (crates/fba-cli/src/viewer_feed.rs): f32 root position
// x, y, z in metres (the GLB root node's translation), then per joint of the participant's
// `joints` a unit quaternion x, y, z, w, the joint's rotation relative to its parent.

/** Kind byte of a pose message. */
export const KIND_POSE = 1;
/** Bytes before the pose record: kind, 0, id, seq, kbps. */
export const POSE_HEADER_BYTES = 12;

/** The room and token the page was opened with (`/?room=R&token=T`). */
export function roomOf(location) {
  const q = new URLSearchParams(location.search);
  return { room: q.get("room") || "lobby", token: q.get("token") || "" };
}

/** The pose feed's WebSocket URL for `room` on the server the page came from. */
export function poseUrl(location, room, token) {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${location.host}/room/${encodeURIComponent(room)}/pose?token=${encodeURIComponent(token)}`;
}

/**
 * Parses a binary pose message. `jointsOf(id)` gives the number of joints of participant `id`
 * (undefined when unknown). Returns `{ id, seq, kbps, root: [x, y, z], quats: Float32Array }`
 * or throws an Error saying what is wrong.
 */
export function parsePose(buffer, jointsOf) {
  const v = new DataView(buffer);
  if (v.byteLength < POSE_HEADER_BYTES + 12) throw new Error(`pose message of ${v.byteLength} bytes is too short`);
  const kind = v.getUint8(0);
  if (kind !== KIND_POSE) throw new Error(`binary message of kind ${kind}, expected ${KIND_POSE}`);
  const id = v.getUint16(2, true);
  const seq = v.getUint32(4, true);
  const kbps = v.getFloat32(8, true);
  const n = jointsOf(id);
  if (n === undefined) return { id, seq, kbps, root: null, quats: null, unknown: true };
  const want = POSE_HEADER_BYTES + 12 + 16 * n;
  if (v.byteLength !== want) {
    throw new Error(`pose of participant ${id}: ${v.byteLength} bytes, expected ${want} for ${n} joints`);
  }
  const root = [v.getFloat32(12, true), v.getFloat32(16, true), v.getFloat32(20, true)];
  const quats = new Float32Array(4 * n);
  for (let i = 0; i < 4 * n; i++) quats[i] = v.getFloat32(24 + 4 * i, true);
  return { id, seq, kbps, root, quats, unknown: false };
}

/** Checks a participant record of a welcome or join message. */
export function checkParticipant(p) {
  if (!p || !Number.isInteger(p.id) || typeof p.name !== "string" || typeof p.body_url !== "string" || !Array.isArray(p.joints)) {
    throw new Error(`malformed participant ${JSON.stringify(p)}`);
  }
  return p;
}

/**
 * Connects to the feed and calls `on.open()`, `on.welcome(msg)`, `on.join(p)`, `on.leave(id)`,
 * `on.error(code, message)`, `on.pose(buffer)`, `on.close(event)`. Reconnects with a growing
 * delay after a close, unless the server sent an error (a refused token stays refused).
 */
export function connect(url, on) {
  let delay = 1000;
  let refused = false;
  const open = () => {
    const ws = new WebSocket(url);
    ws.binaryType = "arraybuffer";
    ws.onopen = () => {
      delay = 1000;
      on.open();
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data !== "string") {
        on.pose(ev.data);
        return;
      }
      let msg;
      try {
        msg = JSON.parse(ev.data);
      } catch (e) {
        on.error("bad_json", `unreadable message from the server: ${e.message}`);
        return;
      }
      switch (msg.type) {
        case "welcome":
          on.welcome(msg);
          break;
        case "join":
          on.join(msg);
          break;
        case "leave":
          on.leave(msg.id);
          break;
        case "error":
          refused = true;
          on.error(msg.code, msg.message);
          break;
        default:
          break; // a later protocol version's message: ignore it
      }
    };
    ws.onclose = (ev) => {
      on.close(ev, !refused);
      if (!refused) {
        setTimeout(open, delay);
        delay = Math.min(2 * delay, 10000);
      }
    };
  };
  open();
}
