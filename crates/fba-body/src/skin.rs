//! Linear-blend skinning: a mesh bound in the default posture, moved by a pose.
//!
//! Between forward kinematics (joint transforms) and everything that shows a body — the
//! software renderer, glTF export, the object-space error of skinned vertices — sits one
//! formula:
//!
//! `v' = Σᵢ wᵢ · (Rwᵢ · (v − cᵢ) + pᵢ)`
//!
//! where `cᵢ` is joint `i`'s centre in the default posture of the skeleton the mesh is bound
//! to, and `Rwᵢ`, `pᵢ` its world rotation and position in the pose. In the default posture every
//! `Rwᵢ` is the identity and `pᵢ = cᵢ`, so the mesh is unchanged. The per-joint part is folded
//! into one 3×4 matrix per joint ([`joint_matrices`]), so a vertex costs at most four
//! matrix–vector products.

use crate::mesh::{Mesh, normals_of};
use crate::pose::Pose;
use crate::skeleton::Skeleton;
use glam::DVec3;

/// A joint's skinning transform, row-major 3×4: `v' = M · [v; 1]`.
pub type JointMatrix = [[f32; 4]; 3];

const IDENTITY: JointMatrix = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
];

/// The skinning transform of every joint of `skel`: `[Rw | p − Rw·c]`. Joints the pose lacks
/// (a pose with fewer joints than the skeleton) keep the identity.
pub fn joint_matrices(skel: &Skeleton, pose: &Pose) -> Vec<JointMatrix> {
    (0..skel.len())
        .map(|j| {
            let (Some(r), Some(p)) = (pose.rotation.get(j), pose.position.get(j)) else {
                return IDENTITY;
            };
            let t: DVec3 = *p - *r * skel.centre(j);
            let row = |i: usize| {
                [
                    r.x_axis[i] as f32,
                    r.y_axis[i] as f32,
                    r.z_axis[i] as f32,
                    t[i] as f32,
                ]
            };
            [row(0), row(1), row(2)]
        })
        .collect()
}

/// The mesh's vertex positions in `pose` (see the module docs). `skel` is the skeleton the mesh
/// is bound to (whose centres the pose was computed from).
pub fn skin(mesh: &Mesh, skel: &Skeleton, pose: &Pose) -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    skin_into(mesh, skel, pose, &mut out);
    out
}

/// [`skin`] into a buffer that is reused (cleared first).
pub fn skin_into(mesh: &Mesh, skel: &Skeleton, pose: &Pose, out: &mut Vec<[f32; 3]>) {
    skin_with_matrices(mesh, &joint_matrices(skel, pose), out);
}

/// [`skin`] with precomputed [`joint_matrices`]. Influences naming a joint without a matrix
/// are skipped; missing joint or weight sets leave the vertex where it is.
pub fn skin_with_matrices(mesh: &Mesh, matrices: &[JointMatrix], out: &mut Vec<[f32; 3]>) {
    out.clear();
    out.reserve(mesh.positions.len());
    for (i, v) in mesh.positions.iter().enumerate() {
        let (Some(js), Some(ws)) = (mesh.joints.get(i), mesh.weights.get(i)) else {
            out.push(*v);
            continue;
        };
        let mut acc = [0f32; 3];
        for (&j, &w) in js.iter().zip(ws) {
            if w == 0.0 {
                continue;
            }
            let Some(m) = matrices.get(j as usize) else {
                continue;
            };
            for (a, row) in acc.iter_mut().zip(m) {
                *a += w * (row[0] * v[0] + row[1] * v[1] + row[2] * v[2] + row[3]);
            }
        }
        out.push(acc);
    }
}

/// The skinned positions and their unit vertex normals ([`normals_of`] the skinned positions).
pub fn skin_with_normals(
    mesh: &Mesh,
    skel: &Skeleton,
    pose: &Pose,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let p = skin(mesh, skel, pose);
    let n = normals_of(&p, &mesh.triangles);
    (p, n)
}
