// Unit tests of feed.js, the viewer's reading of the relay's pose feed (docs/PROTOCOL.md), with
// Node's own test runner: `node --test viewer/test/feed.test.js` (scripts/test runs it). Not
// embedded in the binary: build.rs takes only the files directly in viewer/.

import { test } from "node:test";
import assert from "node:assert/strict";
import { POSE_HEADER_BYTES, checkParticipant, parsePose, poseUrl, roomOf } from "../feed.js";

/** A pose message as the relay writes it: header, root, one quaternion per joint. */
function message(id, seq, kbps, root, quats) {
  const n = quats.length;
  const b = new ArrayBuffer(POSE_HEADER_BYTES + 12 + 16 * n);
  const v = new DataView(b);
  v.setUint8(0, 1);
  v.setUint16(2, id, true);
  v.setUint32(4, seq, true);
  v.setFloat32(8, kbps, true);
  root.forEach((x, i) => v.setFloat32(12 + 4 * i, x, true));
  quats.flat().forEach((x, i) => v.setFloat32(24 + 4 * i, x, true));
  return b;
}

test("a pose message is read field by field, little-endian", () => {
  const q = [
    [0, 0, 0, 1],
    [0.5, -0.5, 0.5, 0.5],
  ];
  const p = parsePose(message(513, 70000, 12.5, [0.25, 0.875, -3], q), (id) => (id === 513 ? 2 : undefined));
  assert.equal(p.id, 513);
  assert.equal(p.seq, 70000);
  assert.equal(p.kbps, 12.5);
  assert.deepEqual(p.root, [0.25, 0.875, -3]);
  assert.deepEqual([...p.quats], q.flat());
  assert.equal(p.unknown, false);
});

test("a pose of a participant not announced yet is skipped, not an error", () => {
  const p = parsePose(message(7, 1, 1, [0, 0, 0], [[0, 0, 0, 1]]), () => undefined);
  assert.equal(p.unknown, true);
  assert.equal(p.quats, null);
});

test("wrong lengths and kinds are refused with a reason", () => {
  const m = message(1, 1, 1, [0, 0, 0], [[0, 0, 0, 1]]);
  assert.throws(() => parsePose(m, () => 2), /expected 56 for 2 joints/);
  assert.throws(() => parsePose(m.slice(0, 20), () => 1), /too short/);
  const bad = m.slice(0);
  new DataView(bad).setUint8(0, 9);
  assert.throws(() => parsePose(bad, () => 1), /kind 9/);
});

test("room, token and the feed's URL come from the page's address", () => {
  const loc = { protocol: "http:", host: "127.0.0.1:8000", search: "?room=a%20b&token=1.2.x" };
  const { room, token } = roomOf(loc);
  assert.equal(room, "a b");
  assert.equal(token, "1.2.x");
  assert.equal(poseUrl(loc, room, token), "ws://127.0.0.1:8000/room/a%20b/pose?token=1.2.x");
  assert.equal(poseUrl({ ...loc, protocol: "https:" }, "r", "t"), "wss://127.0.0.1:8000/room/r/pose?token=t");
  assert.equal(roomOf({ search: "" }).room, "lobby");
});

test("participant records are checked", () => {
  const p = { id: 3, name: "ann", body_url: "/room/r/body/3.glb", joints: ["HumanoidRoot"] };
  assert.equal(checkParticipant(p), p);
  assert.throws(() => checkParticipant({ ...p, id: "3" }), /malformed participant/);
  assert.throws(() => checkParticipant({ ...p, joints: null }), /malformed participant/);
});
