//! glTF 2.0 export: a skinned body and its motion in one binary `.glb` file.
//!
//! glTF is what every 3D viewer, engine and DCC tool reads, so it is how a decoded FBA stream
//! leaves fba for the rest of the world (`fba decode IN.fba -o OUT.glb`). [`write_glb`] writes:
//!
//! * one mesh primitive (triangles) with `POSITION` (with `min`/`max`), `NORMAL`, `JOINTS_0`
//!   (unsigned short) and `WEIGHTS_0` (float; the four weights of a vertex are multiples of
//!   2⁻¹⁶ that sum to exactly 1, [`fba_body::mesh::normalize_influences`]), and one material;
//! * the 94 H-Anim joints as nodes 0–93 in the H-Anim hierarchy (node `j` is joint `j` of
//!   `spec/hanim_joints.csv`, named after it). A node's `translation` is its bone in the default
//!   posture (the root's is its centre) and its rotation the identity, so the default posture is
//!   the bind pose; node 94 holds the mesh and the skin, whose `inverseBindMatrices` translate
//!   by minus each joint's centre;
//! * when there are frames, one animation: a `rotation` channel (unit quaternions, sign kept
//!   continuous) for every joint whose rotation ever leaves the identity, and a `translation`
//!   channel for the root, all `LINEAR`. The time of frame `i` is `frames[i].number / fps` when
//!   the frame numbers increase strictly, `i / fps` otherwise.
//!
//! Joint rotations follow fba's composition ([`fba_body::pose`]): node rotation = the joint's
//! local rotation, so glTF's `world = parent · T(bone) · R(local)` is exactly fba's forward
//! kinematics, and glTF skinning is [`fba_body::skin`]. Layout rules of the GLB container
//! (`glTF` magic, version 2, a JSON chunk padded with spaces and a BIN chunk padded with zeros
//! to 4 bytes) are kept, every buffer view starts on a 4-byte boundary, and no view is shared
//! by two vertex attributes, so none needs a `byteStride`. [`read_glb`] splits a GLB back into
//! its JSON and binary chunk, checking that container.

use fba_body::Skeleton;
use fba_body::mesh::{Mesh, normalize_influences};
use fba_body::pose::{local_rotation_with, root_translation_with};
use fba_body::skeleton::{NUM_JOINTS, children, default_joints};
use fba_core::BapFrame;
use glam::{DMat3, DQuat, DVec3};
use serde_json::{Value, json};

/// Most frames [`write_glb`] exports.
pub const MAX_FRAMES: usize = 1 << 18;
/// `glTF`, the first four bytes of a GLB file (little-endian u32).
pub const GLB_MAGIC: u32 = 0x4654_6C67;
/// The GLB container version fba writes and reads.
pub const GLB_VERSION: u32 = 2;
/// Type of the JSON chunk (`JSON`).
pub const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Type of the binary chunk (`BIN\0`).
pub const CHUNK_BIN: u32 = 0x004E_4942;

const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// Why a GLB could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// The mesh fails [`Mesh::validate`] or has no triangle.
    #[error("mesh: {0}")]
    InvalidMesh(String),
    /// The frame rate is not a positive finite number.
    #[error("frame rate {0} is not a positive number")]
    InvalidFrameRate(f64),
    /// Too many frames, or a file beyond GLB's 4 GiB.
    #[error("{0}")]
    Limit(String),
    /// Not a well-formed GLB container.
    #[error("malformed GLB: {0}")]
    Malformed(String),
}

/// The two chunks of a GLB file.
#[derive(Clone, Debug, PartialEq)]
pub struct Glb<'a> {
    /// The glTF JSON document.
    pub json: Value,
    /// The binary chunk (empty when the file has none), padding included.
    pub bin: &'a [u8],
}

/// Joint rotations and root positions of every frame, as glTF animates them.
struct Samples {
    times: Vec<f32>,
    /// Per joint, per frame: a unit quaternion `[x, y, z, w]`.
    rotations: Vec<Vec<[f32; 4]>>,
    /// Per joint: whether its rotation ever leaves the identity.
    moves: Vec<bool>,
    /// The root's translation (its position) per frame.
    root: Vec<[f32; 3]>,
}

fn samples(skel: &Skeleton, frames: &[BapFrame], fps: f64) -> Result<Samples, GltfError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(GltfError::InvalidFrameRate(fps));
    }
    let by_number = frames.windows(2).all(|w| w[0].number < w[1].number);
    let time = |i: usize, f: &BapFrame| {
        let n = if by_number {
            f64::from(f.number)
        } else {
            i as f64
        };
        (n / fps) as f32
    };
    let mut times: Vec<f32> = frames.iter().enumerate().map(|(i, f)| time(i, f)).collect();
    if !times.windows(2).all(|w| w[0] < w[1]) {
        times = (0..frames.len()).map(|i| (i as f64 / fps) as f32).collect();
    }
    if !times.windows(2).all(|w| w[0] < w[1]) || !times.iter().all(|t| t.is_finite()) {
        return Err(GltfError::Limit(format!(
            "{} frames at {fps} frames/s cannot be given increasing times",
            frames.len()
        )));
    }
    let mut rotations: Vec<Vec<[f32; 4]>> = (0..NUM_JOINTS)
        .map(|_| Vec::with_capacity(frames.len()))
        .collect();
    let mut moves = vec![false; NUM_JOINTS];
    let mut root = Vec::with_capacity(frames.len());
    for f in frames {
        let value = |id| f64::from(f.value_or_default(id));
        for (j, track) in rotations.iter_mut().enumerate() {
            let r: DMat3 = local_rotation_with(j, value);
            let mut q = DQuat::from_mat3(&r).normalize();
            if !q.is_finite() {
                q = DQuat::IDENTITY;
            }
            if let Some(prev) = track.last() {
                let p = DQuat::from_array(prev.map(f64::from));
                if p.dot(q) < 0.0 {
                    q = -q;
                }
            }
            if (q.w.abs() - 1.0).abs() > 1e-12 {
                moves[j] = true;
            }
            track.push(q.to_array().map(|v| v as f32));
        }
        let p: DVec3 = skel.centre(0) + root_translation_with(value);
        root.push(p.as_vec3().to_array());
    }
    Ok(Samples {
        times,
        rotations,
        moves,
        root,
    })
}

/// The binary chunk being built, with its buffer views and accessors.
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    /// Adds a buffer view over `bytes` (starting on a 4-byte boundary) and an accessor over all
    /// of it; returns the accessor's index.
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        bytes: Vec<u8>,
        target: Option<u32>,
        component: u32,
        count: usize,
        kind: &str,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        while self.data.len() % 4 != 0 {
            self.data.push(0);
        }
        let mut view = json!({
            "buffer": 0,
            "byteOffset": self.data.len(),
            "byteLength": bytes.len(),
        });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.data.extend_from_slice(&bytes);
        self.views.push(view);
        let mut acc = json!({
            "bufferView": self.views.len() - 1,
            "componentType": component,
            "count": count,
            "type": kind,
        });
        if let Some((min, max)) = bounds {
            acc["min"] = json!(min);
            acc["max"] = json!(max);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn add_f32<const N: usize>(
        &mut self,
        items: &[[f32; N]],
        target: Option<u32>,
        kind: &str,
        with_bounds: bool,
    ) -> usize {
        let bytes: Vec<u8> = items
            .iter()
            .flat_map(|v| v.iter().flat_map(|x| x.to_le_bytes()))
            .collect();
        let bounds = with_bounds.then(|| {
            let mut min = vec![f32::INFINITY; N];
            let mut max = vec![f32::NEG_INFINITY; N];
            for v in items {
                for k in 0..N {
                    min[k] = min[k].min(v[k]);
                    max[k] = max[k].max(v[k]);
                }
            }
            (min, max)
        });
        self.add(bytes, target, FLOAT, items.len(), kind, bounds)
    }
}

/// A GLB file of `mesh` (bound to `skel` in the default posture) animated by `frames` at `fps`
/// frames per second (see the module docs). BAPs absent from a frame are 0 (the default
/// posture): hold them first ([`fba_core::frame::hold_absent`]) if the stream leaves them out.
/// With no frames the file has no animation.
pub fn write_glb(
    mesh: &Mesh,
    skel: &Skeleton,
    frames: &[BapFrame],
    fps: f64,
) -> Result<Vec<u8>, GltfError> {
    mesh.validate().map_err(GltfError::InvalidMesh)?;
    if mesh.triangles.is_empty() {
        return Err(GltfError::InvalidMesh("no triangles".into()));
    }
    if frames.len() > MAX_FRAMES {
        return Err(GltfError::Limit(format!(
            "{} frames, more than the {MAX_FRAMES} a GLB export takes",
            frames.len()
        )));
    }
    let mut bin = Bin::default();

    // The mesh.
    let n = mesh.positions.len();
    let position = bin.add_f32(&mesh.positions, Some(ARRAY_BUFFER), "VEC3", true);
    let normal = bin.add_f32(&mesh.vertex_normals(), Some(ARRAY_BUFFER), "VEC3", false);
    let (joints, weights): (Vec<[u16; 4]>, Vec<[f32; 4]>) = mesh
        .joints
        .iter()
        .zip(&mesh.weights)
        .map(|(j, w)| {
            let pairs: Vec<(usize, f64)> = (0..4)
                .map(|k| (usize::from(j[k]), f64::from(w[k])))
                .collect();
            normalize_influences(&pairs)
        })
        .unzip();
    let joint_bytes = joints
        .iter()
        .flat_map(|v| v.iter().flat_map(|x| x.to_le_bytes()))
        .collect();
    let joints_0 = bin.add(
        joint_bytes,
        Some(ARRAY_BUFFER),
        UNSIGNED_SHORT,
        n,
        "VEC4",
        None,
    );
    let weights_0 = bin.add_f32(&weights, Some(ARRAY_BUFFER), "VEC4", false);
    let flat = mesh.triangles.iter().flatten();
    let (index_bytes, index_type): (Vec<u8>, u32) = if n < usize::from(u16::MAX) {
        (
            flat.flat_map(|&i| (i as u16).to_le_bytes()).collect(),
            UNSIGNED_SHORT,
        )
    } else {
        (flat.flat_map(|&i| i.to_le_bytes()).collect(), UNSIGNED_INT)
    };
    let indices = bin.add(
        index_bytes,
        Some(ELEMENT_ARRAY_BUFFER),
        index_type,
        mesh.triangles.len() * 3,
        "SCALAR",
        None,
    );

    // The skeleton: nodes 0..94, bind pose = default posture.
    let inverse_bind: Vec<[f32; 16]> = (0..NUM_JOINTS)
        .map(|j| {
            let c = skel.centre(j).as_vec3();
            let mut m = [0f32; 16];
            m[0] = 1.0;
            m[5] = 1.0;
            m[10] = 1.0;
            m[15] = 1.0;
            m[12] = -c.x;
            m[13] = -c.y;
            m[14] = -c.z;
            m
        })
        .collect();
    let inverse_bind = bin.add_f32(&inverse_bind, None, "MAT4", false);
    let mut nodes: Vec<Value> = default_joints()
        .iter()
        .enumerate()
        .map(|(j, def)| {
            let t = if j == 0 { skel.centre(0) } else { skel.bone(j) };
            let mut node = json!({
                "name": def.name,
                "translation": t.as_vec3().to_array(),
            });
            let kids: Vec<usize> = children(j).collect();
            if !kids.is_empty() {
                node["children"] = json!(kids);
            }
            node
        })
        .collect();
    let body = nodes.len();
    nodes.push(json!({"name": "body", "mesh": 0, "skin": 0}));

    let mut doc = json!({
        "asset": {"version": "2.0", "generator": concat!("fba ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": "fba", "nodes": [0, body]}],
        "nodes": nodes,
        "materials": [{
            "name": "skin",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.80, 0.72, 0.62, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.8,
            },
        }],
        "meshes": [{
            "name": "body",
            "primitives": [{
                "attributes": {
                    "POSITION": position,
                    "NORMAL": normal,
                    "JOINTS_0": joints_0,
                    "WEIGHTS_0": weights_0,
                },
                "indices": indices,
                "material": 0,
            }],
        }],
        "skins": [{
            "name": "H-Anim",
            "inverseBindMatrices": inverse_bind,
            "joints": (0..NUM_JOINTS).collect::<Vec<_>>(),
            "skeleton": 0,
        }],
    });

    // The motion.
    if !frames.is_empty() {
        let s = samples(skel, frames, fps)?;
        let times: Vec<[f32; 1]> = s.times.iter().map(|&t| [t]).collect();
        let input = bin.add_f32(&times, None, "SCALAR", true);
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let root = bin.add_f32(&s.root, None, "VEC3", false);
        samplers.push(json!({"input": input, "output": root, "interpolation": "LINEAR"}));
        channels.push(json!({"sampler": 0, "target": {"node": 0, "path": "translation"}}));
        for (j, track) in s.rotations.iter().enumerate() {
            if !s.moves[j] {
                continue;
            }
            let out = bin.add_f32(track, None, "VEC4", false);
            channels.push(json!({
                "sampler": samplers.len(),
                "target": {"node": j, "path": "rotation"},
            }));
            samplers.push(json!({"input": input, "output": out, "interpolation": "LINEAR"}));
        }
        doc["animations"] = json!([{"name": "fba", "samplers": samplers, "channels": channels}]);
    }

    while bin.data.len() % 4 != 0 {
        bin.data.push(0);
    }
    doc["buffers"] = json!([{"byteLength": bin.data.len()}]);
    doc["bufferViews"] = Value::Array(bin.views);
    doc["accessors"] = Value::Array(bin.accessors);
    let mut text = serde_json::to_vec(&doc).map_err(|e| GltfError::Limit(e.to_string()))?;
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.data.len();
    let total32 = u32::try_from(total)
        .map_err(|_| GltfError::Limit(format!("a GLB of {total} bytes exceeds 4 GiB")))?;
    let mut out = Vec::with_capacity(total);
    for v in [GLB_MAGIC, GLB_VERSION, total32] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.data.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
    out.extend_from_slice(&bin.data);
    Ok(out)
}

/// Splits a GLB file into its JSON document and binary chunk, checking the container: magic,
/// version 2, the declared length, 4-byte-aligned chunk lengths, a JSON chunk first. Chunks of
/// unknown types after them are skipped, as the format requires.
pub fn read_glb(bytes: &[u8]) -> Result<Glb<'_>, GltfError> {
    let bad = |m: &str| GltfError::Malformed(m.to_string());
    let u32_at = |at: usize| -> Result<u32, GltfError> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or_else(|| bad("truncated"))
    };
    if u32_at(0)? != GLB_MAGIC {
        return Err(bad("no glTF magic"));
    }
    let version = u32_at(4)?;
    if version != GLB_VERSION {
        return Err(GltfError::Malformed(format!(
            "container version {version}, expected 2"
        )));
    }
    let length = u32_at(8)? as usize;
    if length != bytes.len() {
        return Err(GltfError::Malformed(format!(
            "header says {length} bytes, the file has {}",
            bytes.len()
        )));
    }
    let mut at = 12;
    let mut json = None;
    let mut bin: &[u8] = &[];
    while at < length {
        let len = u32_at(at)? as usize;
        let kind = u32_at(at + 4)?;
        let body = (at + 8)
            .checked_add(len)
            .and_then(|end| bytes.get(at + 8..end))
            .ok_or_else(|| bad("chunk runs past the end"))?;
        if len % 4 != 0 {
            return Err(GltfError::Malformed(format!(
                "chunk at byte {at} has length {len}, not a multiple of 4"
            )));
        }
        match (kind, json.is_some()) {
            (CHUNK_JSON, false) => {
                json = Some(
                    serde_json::from_slice(body)
                        .map_err(|e| GltfError::Malformed(format!("JSON chunk: {e}")))?,
                );
            }
            (_, false) => return Err(bad("the first chunk is not JSON")),
            (CHUNK_JSON, true) => return Err(bad("two JSON chunks")),
            (CHUNK_BIN, true) => bin = body,
            _ => {}
        }
        at += 8 + len;
    }
    Ok(Glb {
        json: json.ok_or_else(|| bad("no JSON chunk"))?,
        bin,
    })
}
