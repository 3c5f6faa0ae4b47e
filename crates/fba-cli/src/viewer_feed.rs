//! The browser viewer's side of `fba serve`: fba-relay never knows about skeletons
//! (ARCHITECTURE.md, rules of direction), so the binary implements its
//! [`Viewer`](fba_relay::viewer::Viewer) hook with fba-body and fba-formats.
//!
//! * [`Viewer::asset`]: the files of `viewer/`, embedded at build time by `build.rs` (three.js
//!   under `/three/`), so `fba serve` works from any directory.
//! * [`Viewer::body`]: a participant's body (its `.bdp.json`, else the default body) as a GLB
//!   without animation ([`fba_formats::gltf::write_glb`] with no frames): nodes 0–93 are the
//!   H-Anim joints, named after them, each with its default-posture bone as `translation` (the
//!   root's is its centre) and the identity rotation, so the rest pose is the default posture.
//! * [`Viewer::pose`]: per frame, the root joint's position (node 0's `translation`: its
//!   default centre plus BAPs 182, 181, 183 — X, Y, Z — in metres), then per joint its local
//!   rotation [`fba_body::pose::local_rotation_with`] as a unit quaternion. Because every rest
//!   rotation is the identity, that local rotation *is* the node's `rotation`, and glTF's
//!   `world = parent · T(bone) · R(local)` is fba's forward kinematics; both use fba's axes
//!   (Y up, X the body's left, Z forward), which are glTF's, so nothing is converted.
//!
//! BAPs absent from a frame are taken as 0 (the default posture): the relay hands over
//! postures, with absent BAPs held ([`fba_core::frame::hold_absent`]).

use fba_body::Bdp;
use fba_body::default_body::body_of;
use fba_body::pose::{local_rotation_with, root_translation_with};
use fba_body::skeleton::{JointId, Skeleton, default_joints};
use fba_core::BapFrame;
use fba_relay::viewer::{Viewer, ViewerBody};
use glam::DQuat;
use std::sync::{Arc, OnceLock};

mod assets {
    include!(concat!(env!("OUT_DIR"), "/viewer_assets.rs"));
}

/// The viewer hook `fba serve` gives the relay.
pub fn viewer() -> Arc<dyn Viewer> {
    Arc::new(FbaViewer::default())
}

/// [`Viewer`] over fba-body: see the module docs.
#[derive(Default)]
pub struct FbaViewer {
    /// The default body, built on first use (every participant without a BDP shares it).
    default_body: OnceLock<Result<ViewerBody, String>>,
}

/// The bytes of a pose record for a body of `joints` joints: root translation, then a
/// quaternion per joint.
pub fn pose_record_len(joints: usize) -> usize {
    12 + 16 * joints
}

/// What [`FbaViewer::pose`] needs of a body it built: the skeleton, and the H-Anim joint of
/// each name of [`ViewerBody::joints`] (found once, not per frame).
struct PoseBody {
    skel: Skeleton,
    joint_ids: Vec<Option<JointId>>,
}

fn build_body(bdp: &Bdp) -> Result<ViewerBody, String> {
    let (skel, mesh) = body_of(bdp);
    let glb = fba_formats::gltf::write_glb(&mesh, &skel, &[], 25.0).map_err(|e| e.to_string())?;
    let joints: Vec<String> = default_joints()
        .iter()
        .map(|j| j.name.to_string())
        .collect();
    let joint_ids = joints.iter().map(|n| fba_body::joint_index(n)).collect();
    Ok(ViewerBody {
        glb: Arc::new(glb),
        joints,
        handle: Arc::new(PoseBody { skel, joint_ids }),
    })
}

impl Viewer for FbaViewer {
    fn asset(&self, path: &str) -> Option<(&'static [u8], &'static str)> {
        let path = path.split(['?', '#']).next().unwrap_or("");
        let path = match path {
            "" | "/" => "/index.html",
            p if p.starts_with('/') => p,
            p => return self.asset(&format!("/{p}")),
        };
        assets::ASSETS
            .iter()
            .find(|(url, _, _)| *url == path)
            .map(|&(_, bytes, mime)| (bytes, mime))
    }

    fn body(&self, bdp_json: Option<&[u8]>) -> Result<ViewerBody, String> {
        match bdp_json {
            None => self
                .default_body
                .get_or_init(|| build_body(&Bdp::default()))
                .clone(),
            Some(bytes) => {
                let text = std::str::from_utf8(bytes)
                    .map_err(|e| format!("body definition is not UTF-8: {e}"))?;
                let bdp = Bdp::from_json(text).map_err(|e| format!("body definition: {e}"))?;
                build_body(&bdp)
            }
        }
    }

    fn pose(&self, body: &ViewerBody, frame: &BapFrame, out: &mut Vec<u8>) {
        let fallback;
        let pb: &PoseBody = match body.handle.downcast_ref::<PoseBody>() {
            Some(pb) if pb.joint_ids.len() == body.joints.len() => pb,
            _ => {
                // A body this viewer did not build: pose it on the default skeleton.
                fallback = PoseBody {
                    skel: Skeleton::hanim(),
                    joint_ids: body
                        .joints
                        .iter()
                        .map(|n| fba_body::joint_index(n))
                        .collect(),
                };
                &fallback
            }
        };
        let value = |id| f64::from(frame.value_or_default(id));
        out.reserve(pose_record_len(body.joints.len()));
        let root = pb.skel.centre(0) + root_translation_with(value);
        for v in root.as_vec3().to_array() {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for &id in &pb.joint_ids {
            let q = match id {
                Some(j) => {
                    let q = DQuat::from_mat3(&local_rotation_with(j, value)).normalize();
                    if q.is_finite() { q } else { DQuat::IDENTITY }
                }
                None => DQuat::IDENTITY,
            };
            for v in q.as_quat().to_array() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fba_body::forward_kinematics;
    use fba_core::demo::{DemoBody, demo_motion};
    use fba_formats::gltf::read_glb;
    use glam::{DMat4, DVec3, Quat, Vec3};
    use serde_json::Value;

    /// A body unlike the default: every centre scaled by 1.1 and the left forearm 3 cm longer.
    fn odd_bdp() -> Bdp {
        let mut skel = Skeleton::hanim();
        for j in 0..skel.len() {
            skel.set_centre(j, skel.centre(j) * 1.1);
        }
        let wrist = fba_body::joint_index("l_wrist").unwrap();
        let sub: Vec<usize> = (0..skel.len())
            .filter(|&k| fba_body::skeleton::is_ancestor_or_self(wrist, k))
            .collect();
        for k in sub {
            skel.set_centre(k, skel.centre(k) + DVec3::new(0.0, -0.03, 0.0));
        }
        Bdp::from_skeleton("odd", &skel)
    }

    fn f32s(bytes: &[u8]) -> Vec<f32> {
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    /// The GLB's joint nodes as glTF defines them: name, children, rest translation and
    /// rotation (the rotation must be the identity for the pose record to be the node's).
    struct RestNode {
        name: String,
        children: Vec<usize>,
        translation: Vec3,
        rotation: Quat,
    }

    fn rest_nodes(glb: &[u8]) -> (Vec<RestNode>, Vec<usize>) {
        let doc = read_glb(glb).unwrap().json;
        let skin_joints: Vec<usize> = doc["skins"][0]["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let num =
            |v: &Value, k: usize, d: f32| v.get(k).and_then(Value::as_f64).map_or(d, |x| x as f32);
        let nodes = doc["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| {
                let t = &n["translation"];
                let r = &n["rotation"];
                RestNode {
                    name: n["name"].as_str().unwrap_or("").to_string(),
                    children: n["children"]
                        .as_array()
                        .map(|c| c.iter().map(|v| v.as_u64().unwrap() as usize).collect())
                        .unwrap_or_default(),
                    translation: Vec3::new(num(t, 0, 0.0), num(t, 1, 0.0), num(t, 2, 0.0)),
                    rotation: Quat::from_xyzw(
                        num(r, 0, 0.0),
                        num(r, 1, 0.0),
                        num(r, 2, 0.0),
                        num(r, 3, 1.0),
                    ),
                }
            })
            .collect();
        assert!(
            doc.get("animations").is_none(),
            "the viewer's GLB is not animated"
        );
        (nodes, skin_joints)
    }

    /// World positions of the skin's joints after applying `record` the way the page does
    /// (bone by name: position of the root, quaternion of every listed joint), with glTF's
    /// `world = parent · T · R` from the scene root.
    fn apply_record(glb: &[u8], joints: &[String], record: &[u8]) -> Vec<(String, DVec3)> {
        let (mut nodes, skin_joints) = rest_nodes(glb);
        let v = f32s(record);
        assert_eq!(v.len(), 3 + 4 * joints.len(), "record length");
        for (k, name) in joints.iter().enumerate() {
            let n = nodes
                .iter_mut()
                .find(|n| &n.name == name)
                .unwrap_or_else(|| panic!("joint {name} is no node of the GLB"));
            assert!(
                n.rotation.angle_between(Quat::IDENTITY) < 1e-6,
                "{name} has a rest rotation: the record would need it composed in"
            );
            let q = &v[3 + 4 * k..7 + 4 * k];
            n.rotation = Quat::from_xyzw(q[0], q[1], q[2], q[3]);
            if k == 0 {
                n.translation = Vec3::new(v[0], v[1], v[2]);
            }
        }
        let mut world = vec![None; nodes.len()];
        let mut stack = vec![(skin_joints[0], DMat4::IDENTITY)];
        while let Some((i, parent)) = stack.pop() {
            let n = &nodes[i];
            let m = parent
                * DMat4::from_rotation_translation(n.rotation.as_dquat(), n.translation.as_dvec3());
            world[i] = Some(m);
            stack.extend(n.children.iter().map(|&c| (c, m)));
        }
        skin_joints
            .iter()
            .map(|&i| {
                let m = world[i].expect("every skin joint hangs under the skeleton root");
                (nodes[i].name.clone(), m.w_axis.truncate())
            })
            .collect()
    }

    #[test]
    fn pose_on_the_glb_rest_skeleton_is_fba_forward_kinematics() {
        let v = FbaViewer::default();
        let bdp = odd_bdp();
        let body = v.body(Some(bdp.to_json().as_bytes())).unwrap();
        assert_eq!(body.joints.len(), 94);
        let frames = demo_motion(DemoBody::Full, 60, 25.0);
        let skel = bdp.skeleton();
        let mut worst = 0f64;
        for f in [&frames[7], &frames[59]] {
            let mut rec = Vec::new();
            v.pose(&body, f, &mut rec);
            assert_eq!(rec.len(), pose_record_len(body.joints.len()));
            let posed = apply_record(&body.glb, &body.joints, &rec);
            let fk = forward_kinematics(&skel, f);
            assert_eq!(posed.len(), 94);
            for (j, (name, p)) in posed.iter().enumerate() {
                assert_eq!(
                    name,
                    default_joints()[j].name,
                    "skin joint order is H-Anim's"
                );
                worst = worst.max((*p - fk.position[j]).length());
            }
            // The motion really moves the body: the test would catch a record of rest poses.
            let rest = forward_kinematics(&skel, &BapFrame::new(0));
            let moved = (0..94)
                .map(|j| (fk.position[j] - rest.position[j]).length())
                .fold(0f64, f64::max);
            assert!(
                moved > 0.2,
                "the demo frame moves a joint by {moved} m only"
            );
        }
        assert!(worst < 2e-5, "GLB pose differs from fba's FK by {worst} m");
    }

    #[test]
    fn default_body_is_shared_and_a_bad_bdp_is_refused() {
        let v = FbaViewer::default();
        let a = v.body(None).unwrap();
        let b = v.body(None).unwrap();
        assert!(Arc::ptr_eq(&a.glb, &b.glb));
        let (nodes, _) = rest_nodes(&a.glb);
        assert_eq!(nodes[0].name, "HumanoidRoot");
        assert_eq!(
            a.joints,
            nodes[..94]
                .iter()
                .map(|n| n.name.clone())
                .collect::<Vec<_>>()
        );
        let e = v.body(Some(b"{\"format\": \"x\"}")).err().unwrap();
        assert!(e.contains("body definition"), "{e}");
        assert!(v.body(Some(&[0xff, 0xfe])).is_err());
        // The root translation is BAPs 182, 181, 183 (mm) on the root's default centre.
        let mut f = BapFrame::new(0);
        for (i, mm) in [(181, 100), (182, -250), (183, 1000)] {
            f.set(fba_core::BapId::new(i).unwrap(), mm);
        }
        let mut rec = Vec::new();
        v.pose(&a, &f, &mut rec);
        let r = f32s(&rec[..12]);
        let c = Skeleton::hanim().centre(0).as_vec3();
        let want = c + Vec3::new(-0.25, 0.1, 1.0);
        assert!(
            (Vec3::new(r[0], r[1], r[2]) - want).length() < 1e-6,
            "{r:?}"
        );
    }

    /// The module specifiers a JavaScript file imports (`import … from "x"`, `import "x"`).
    fn imports(js: &str) -> Vec<String> {
        let mut out = Vec::new();
        for line in js.lines() {
            let l = line.trim_start();
            if !(l.starts_with("import ") || l.starts_with("export ") || l.starts_with("} from ")) {
                continue;
            }
            let at = match (l.find("from "), l.starts_with("import ")) {
                (Some(i), _) => i + 5,
                (None, true) => 7,
                _ => continue,
            };
            let rest = l[at..].trim_start();
            let Some(q) = rest.chars().next().filter(|c| *c == '"' || *c == '\'') else {
                continue;
            };
            if let Some(end) = rest[1..].find(q) {
                out.push(rest[1..1 + end].to_string());
            }
        }
        out
    }

    /// `spec` imported by the module at URL `from`, through the page's import map.
    fn resolve(map: &serde_json::Map<String, Value>, from: &str, spec: &str) -> String {
        if spec.starts_with("./") || spec.starts_with("../") {
            let mut parts: Vec<&str> = from.split('/').collect();
            parts.pop();
            for seg in spec.split('/') {
                match seg {
                    "." => {}
                    ".." => {
                        parts.pop();
                    }
                    s => parts.push(s),
                }
            }
            return parts.join("/");
        }
        if let Some(url) = map.get(spec).and_then(Value::as_str) {
            return url.to_string();
        }
        let (prefix, url) = map
            .iter()
            .filter(|(k, _)| k.ends_with('/') && spec.starts_with(k.as_str()))
            .max_by_key(|(k, _)| k.len())
            .unwrap_or_else(|| panic!("{from} imports {spec}, which the import map does not map"));
        format!("{}{}", url.as_str().unwrap(), &spec[prefix.len()..])
    }

    #[test]
    fn assets_are_embedded() {
        let v = FbaViewer::default();
        let (index, mime) = v.asset("/").unwrap();
        assert!(mime.starts_with("text/html"));
        assert_eq!(v.asset("/index.html").unwrap().0, index);
        assert_eq!(v.asset("index.html?room=x").unwrap().0, index);
        assert!(v.asset("/nope.js").is_none());
        assert!(v.asset("/../Cargo.toml").is_none());
        let page = std::str::from_utf8(index).unwrap();
        if !assets::HAVE_THREE {
            assert!(page.contains("npm ci --prefix viewer"));
            return;
        }
        // Every module reachable from the page, through its import map, is embedded.
        let map_start = page
            .find("<script type=\"importmap\">")
            .expect("an import map")
            + 26;
        let map_end = map_start + page[map_start..].find("</script>").unwrap();
        let map: Value = serde_json::from_str(&page[map_start..map_end]).unwrap();
        let map = map["imports"].as_object().unwrap();
        let mut todo = vec!["/main.js".to_string()];
        let mut seen = std::collections::BTreeSet::new();
        while let Some(url) = todo.pop() {
            if !seen.insert(url.clone()) {
                continue;
            }
            let (js, mime) = v
                .asset(&url)
                .unwrap_or_else(|| panic!("{url} is not embedded"));
            assert!(mime.starts_with("text/javascript"), "{url}: {mime}");
            for spec in imports(std::str::from_utf8(js).unwrap()) {
                todo.push(resolve(map, &url, &spec));
            }
        }
        for url in [
            "/main.js",
            "/feed.js",
            "/three/three.module.js",
            "/three/three.core.js",
            "/three/addons/loaders/GLTFLoader.js",
            "/three/addons/utils/SkeletonUtils.js",
            "/three/addons/controls/OrbitControls.js",
            "/three/addons/renderers/CSS2DRenderer.js",
        ] {
            assert!(
                seen.contains(url),
                "{url} not reached from the page: {seen:?}"
            );
        }
        assert!(page.contains("/main.js") && page.contains("/viewer.css"));
        assert!(v.asset("/viewer.css").is_some());
    }
}
