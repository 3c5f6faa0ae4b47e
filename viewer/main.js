// The fba viewer's scene: every participant of the room as a skinned body (its GLB from the
// relay, cloned with SkeletonUtils when several share one body) on a floor, posed by the relay's
// pose feed (feed.js), with a name label showing live kbps, an orbit camera that follows the
// group, and a status overlay. `window.fbaViewer` exposes what tests read.

import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { clone as cloneSkinned } from "three/addons/utils/SkeletonUtils.js";
import { CSS2DRenderer, CSS2DObject } from "three/addons/renderers/CSS2DRenderer.js";
import { checkParticipant, connect, parsePose, poseUrl, roomOf } from "./feed.js";

/** Metres between neighbouring avatars' places on the floor. */
const SPACING_M = 1.2;
/** Body tints, by place: avatars of the same body stay apart by colour. */
const TINTS = [0xd8c2a8, 0xa8c8d8, 0xc8d8a8, 0xd8a8b8, 0xc0b0e0, 0xe0d090];

/** Set when the scene must be drawn again. */
let needsRender = true;

const state = {
  state: "connecting",
  room: "",
  participants: [],
  framesApplied: 0,
  lastError: null,
};
window.fbaViewer = state;

// --- the scene ---------------------------------------------------------------------------

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.shadowMap.enabled = true;
document.body.appendChild(renderer.domElement);

const labels = new CSS2DRenderer();
labels.setSize(window.innerWidth, window.innerHeight);
labels.domElement.style.position = "absolute";
labels.domElement.style.top = "0";
labels.domElement.style.pointerEvents = "none";
document.body.appendChild(labels.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1d2630);
scene.fog = new THREE.Fog(0x1d2630, 12, 30);

const camera = new THREE.PerspectiveCamera(45, window.innerWidth / window.innerHeight, 0.05, 100);
camera.position.set(2.4, 2.0, 6.2);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0.95, 0);
controls.enableDamping = true;
controls.update();

scene.add(new THREE.HemisphereLight(0xdfe8f0, 0x404550, 1.4));
const sun = new THREE.DirectionalLight(0xffffff, 2.0);
sun.position.set(3, 6, 4);
sun.castShadow = true;
sun.shadow.mapSize.set(1024, 1024);
for (const k of ["left", "bottom"]) sun.shadow.camera[k] = -6;
for (const k of ["right", "top"]) sun.shadow.camera[k] = 6;
scene.add(sun);
scene.add(sun.target);

/** The floor: one-metre tiles from a small canvas texture (drawn lines vanish in software GL). */
function floorTexture() {
  const c = document.createElement("canvas");
  c.width = c.height = 128;
  const g = c.getContext("2d");
  g.fillStyle = "#5d666f";
  g.fillRect(0, 0, 128, 128);
  g.fillStyle = "#454d55";
  g.fillRect(0, 0, 128, 3);
  g.fillRect(0, 0, 3, 128);
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  t.wrapS = t.wrapT = THREE.RepeatWrapping;
  t.repeat.set(60, 60);
  t.anisotropy = renderer.capabilities.getMaxAnisotropy();
  return t;
}
const floor = new THREE.Mesh(
  new THREE.PlaneGeometry(60, 60),
  new THREE.MeshStandardMaterial({ map: floorTexture(), roughness: 0.95 }),
);
floor.rotation.x = -Math.PI / 2;
floor.receiveShadow = true;
scene.add(floor);

window.addEventListener("resize", () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  labels.setSize(window.innerWidth, window.innerHeight);
  needsRender = true;
});
controls.addEventListener("change", () => {
  needsRender = true;
});

// --- avatars -----------------------------------------------------------------------------

const loader = new GLTFLoader();
/** body_url → Promise of the loaded glTF: loaded once per URL, cloned (SkeletonUtils) per avatar. */
const bodies = new Map();
/** participant id → avatar. */
const avatars = new Map();

function loadBody(url) {
  if (!bodies.has(url)) {
    const p = loader.loadAsync(url);
    p.catch(() => bodies.delete(url)); // a failed load is retried by the next participant
    bodies.set(url, p);
  }
  return bodies.get(url);
}

/** The lowest floor place no avatar holds. */
function freePlace() {
  const taken = new Set([...avatars.values()].map((a) => a.place));
  let i = 0;
  while (taken.has(i)) i++;
  return i;
}

/** x of place i: 0, +1, −1, +2, −2, … spacings. */
function placeX(i) {
  const k = Math.ceil(i / 2);
  return (i % 2 === 1 ? k : -k) * SPACING_M;
}

function publish() {
  needsRender = true;
  state.participants = [...avatars.values()].map((a) => a.view);
  showStatus();
}

function addParticipant(raw) {
  const p = checkParticipant(raw);
  removeParticipant(p.id);
  const group = new THREE.Group();
  const place = freePlace();
  group.position.x = placeX(place);
  group.name = `participant ${p.id}`;
  scene.add(group);
  const div = document.createElement("div");
  div.className = "label";
  div.dataset.id = String(p.id);
  const name = document.createElement("span");
  name.textContent = p.name;
  const kbps = document.createElement("span");
  kbps.className = "kbps";
  kbps.textContent = "– kbps";
  div.append(name, kbps);
  const label = new CSS2DObject(div);
  label.position.set(0, 1.95, 0);
  group.add(label);
  const avatar = { p, group, place, label, kbpsEl: kbps, bones: null, pending: null, removed: false };
  // What window.fbaViewer.participants shows of it, kept up to date.
  avatar.view = { id: p.id, name: p.name, joints: p.joints.length, loaded: false, height: 0, frames: 0, kbps: 0 };
  avatars.set(p.id, avatar);
  publish();
  loadBody(p.body_url)
    .then((gltf) => {
      if (avatar.removed) return;
      const body = cloneSkinned(gltf.scene);
      const tint = new THREE.Color(TINTS[place % TINTS.length]);
      const bounds = new THREE.Box3();
      body.traverse((o) => {
        if (o.isMesh) {
          if (!o.geometry.boundingBox) o.geometry.computeBoundingBox();
          bounds.union(o.geometry.boundingBox);
          o.material = o.material.clone();
          o.material.color.copy(tint);
          o.castShadow = true;
          o.frustumCulled = false; // the bind-pose bounds do not follow the root's walk
        }
      });
      group.add(body);
      const bones = p.joints.map((n) => body.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(n)) || null);
      const missing = p.joints.filter((_, i) => bones[i] === null);
      if (missing.length > 0) fail(`body of ${p.name}: no bone named ${missing.slice(0, 3).join(", ")}`);
      avatar.bones = bones;
      avatar.view.loaded = true;
      avatar.view.height = bounds.max.y - bounds.min.y; // the body's rest height, metres
      // The label rides on the head when the body has one.
      const head = body.getObjectByName("skullbase");
      if (head) {
        group.remove(label);
        head.add(label);
        label.position.set(0, 0.32, 0);
      }
      if (avatar.pending) applyPose(avatar, avatar.pending);
      publish();
    })
    .catch((e) => fail(`body of ${p.name} (${p.body_url}): ${e.message || e}`));
}

function removeParticipant(id) {
  const a = avatars.get(id);
  if (!a) return;
  a.removed = true;
  a.label.element.remove();
  a.label.removeFromParent();
  scene.remove(a.group);
  a.group.traverse((o) => {
    if (o.isMesh) o.material.dispose();
  });
  avatars.delete(id);
  // The relay may give the id, and so the URL, to somebody else later: forget the body.
  if (![...avatars.values()].some((o) => o.p.body_url === a.p.body_url)) bodies.delete(a.p.body_url);
  publish();
}

function applyPose(a, pose) {
  a.view.kbps = pose.kbps;
  a.kbpsEl.textContent = `${pose.kbps.toFixed(1)} kbps`;
  if (a.bones === null) {
    a.pending = pose;
    return;
  }
  a.pending = null;
  const q = pose.quats;
  a.bones.forEach((b, i) => {
    if (b) b.quaternion.set(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
  });
  if (a.bones[0]) a.bones[0].position.set(pose.root[0], pose.root[1], pose.root[2]);
  a.view.frames++;
  state.framesApplied++;
  needsRender = true;
}

// --- status ------------------------------------------------------------------------------

const statusEl = document.getElementById("status");
const statusLine = document.getElementById("status-line");
const statusError = document.getElementById("status-error");
let statusDirty = true;

function showStatus() {
  statusDirty = true;
}

function drawStatus() {
  if (!statusDirty) return;
  statusDirty = false;
  const n = avatars.size;
  statusEl.dataset.state = state.state;
  statusEl.dataset.participants = String(n);
  statusEl.dataset.frames = String(state.framesApplied);
  statusLine.textContent = `${state.state} · room ${state.room} · ${n} participant${n === 1 ? "" : "s"} · ${state.framesApplied} frames`;
  statusError.textContent = state.lastError || "";
}

function fail(message) {
  state.lastError = message;
  console.warn(`fba viewer: ${message}`);
  showStatus();
}

// --- the feed ----------------------------------------------------------------------------

const { room, token } = roomOf(window.location);
state.room = room;
connect(poseUrl(window.location, room, token), {
  open() {
    state.state = "connected";
    showStatus();
  },
  welcome(msg) {
    for (const id of [...avatars.keys()]) removeParticipant(id);
    for (const p of msg.participants || []) {
      try {
        addParticipant(p);
      } catch (e) {
        fail(e.message);
      }
    }
  },
  join(p) {
    try {
      addParticipant(p);
    } catch (e) {
      fail(e.message);
    }
  },
  leave(id) {
    removeParticipant(id);
  },
  error(code, message) {
    state.state = "error";
    fail(`${code}: ${message}`);
  },
  pose(buffer) {
    try {
      const pose = parsePose(buffer, (id) => avatars.get(id)?.p.joints.length);
      if (!pose.unknown) applyPose(avatars.get(pose.id), pose);
      showStatus();
    } catch (e) {
      fail(e.message);
    }
  },
  close(ev, willRetry) {
    if (state.state !== "error") state.state = willRetry ? "connecting" : "closed";
    if (ev.code !== 1000 && ev.code !== 1005 && ev.reason) fail(`connection closed: ${ev.code} ${ev.reason}`);
    showStatus();
  },
});

// --- the frame loop ----------------------------------------------------------------------

const centre = new THREE.Vector3();
const root = new THREE.Vector3();

/** Moves camera and target together toward the avatars' centre, keeping the user's orbit. */
function follow() {
  let n = 0;
  centre.set(0, 0, 0);
  for (const a of avatars.values()) {
    if (a.bones && a.bones[0]) {
      a.bones[0].getWorldPosition(root);
      centre.add(root);
      n++;
    }
  }
  if (n === 0) return;
  centre.divideScalar(n);
  centre.y = 0.95;
  const step = centre.sub(controls.target).multiplyScalar(0.08);
  if (step.lengthSq() < 1e-10) return;
  needsRender = true;
  controls.target.add(step);
  camera.position.add(step);
  sun.target.position.set(controls.target.x, 0, controls.target.z);
  sun.position.set(controls.target.x + 3, 6, controls.target.z + 4);
}

// Draws only when something changed (a pose, a join or leave, the camera): an idle room costs
// nothing, and a software-rendered headless browser keeps up.
renderer.setAnimationLoop(() => {
  follow();
  if (controls.update()) needsRender = true;
  if (needsRender) {
    needsRender = false;
    renderer.render(scene, camera);
    labels.render(scene, camera);
  }
  drawStatus();
});
