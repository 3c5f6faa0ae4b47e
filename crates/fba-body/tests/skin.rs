//! Linear-blend skinning of the default body: rest pose, rigid parts, the formula itself.

use fba_body::default_body::default_mesh;
use fba_body::mesh::Mesh;
use fba_body::pose::forward_kinematics;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_body::skin::{joint_matrices, skin, skin_into, skin_with_normals};
use fba_body::{Pose, default_body::default_mesh_for};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::{BapFrame, BapId};
use glam::{DMat3, DVec3};

fn frame_with(baps: &[(&str, i32)]) -> BapFrame {
    let mut f = BapFrame::new(0);
    for &(name, v) in baps {
        f.set(BapId::from_name(name).unwrap(), v);
    }
    f
}

fn v3(p: [f32; 3]) -> DVec3 {
    DVec3::from_array(p.map(f64::from))
}

/// Vertices that follow `joint` alone.
fn rigid_on(m: &Mesh, joint: &str) -> Vec<usize> {
    let j = joint_index(joint).unwrap() as u16;
    (0..m.positions.len())
        .filter(|&v| m.joints[v][0] == j && m.weights[v][0] == 1.0)
        .collect()
}

#[test]
fn the_default_posture_leaves_the_mesh_unchanged() {
    let skel = Skeleton::hanim();
    let pose = forward_kinematics(&skel, &BapFrame::new(0));
    let m = default_mesh();
    let p = skin(m, &skel, &pose);
    assert_eq!(p.len(), m.positions.len());
    for (a, b) in p.iter().zip(&m.positions) {
        assert!((v3(*a) - v3(*b)).length() < 1e-6);
    }
}

#[test]
fn root_translation_moves_every_vertex() {
    let skel = Skeleton::hanim();
    let f = frame_with(&[
        ("HumanoidRoot_tr_vertical", 100),
        ("HumanoidRoot_tr_frontal", -250),
    ]);
    let p = skin(default_mesh(), &skel, &forward_kinematics(&skel, &f));
    for (a, b) in p.iter().zip(&default_mesh().positions) {
        let d = v3(*a) - v3(*b);
        assert!((d - DVec3::new(0.0, 0.1, -0.25)).length() < 1e-5, "{d}");
    }
}

#[test]
fn a_bent_elbow_carries_the_hand_rigidly_and_leaves_the_head() {
    let skel = Skeleton::hanim();
    let pose = forward_kinematics(&skel, &frame_with(&[("l_elbow_flexion", 157_080)]));
    let m = default_mesh();
    let p = skin(m, &skel, &pose);
    let wrist = joint_index("l_wrist").unwrap();
    let palm = rigid_on(m, "l_wrist");
    assert!(palm.len() > 100);
    for &v in &palm {
        let want =
            pose.rotation[wrist] * (v3(m.positions[v]) - skel.centre(wrist)) + pose.position[wrist];
        assert!((v3(p[v]) - want).length() < 1e-5);
    }
    // The forearm now points forward: the hand is in front of the elbow.
    let z: f64 = palm.iter().map(|&v| f64::from(p[v][2])).sum::<f64>() / palm.len() as f64;
    assert!(z > 0.15, "{z}");
    for v in rigid_on(m, "skullbase") {
        assert_eq!(p[v], m.positions[v]);
    }
}

#[test]
fn skinning_is_the_weighted_sum_of_joint_transforms() {
    let skel = Skeleton::hanim();
    let m = default_mesh();
    let frames = demo_motion(DemoBody::Full, 40, 25.0);
    let pose = forward_kinematics(&skel, &frames[37]);
    let p = skin(m, &skel, &pose);
    for v in (0..m.positions.len()).step_by(7) {
        let mut want = DVec3::ZERO;
        for k in 0..4 {
            let j = m.joints[v][k] as usize;
            let w = f64::from(m.weights[v][k]);
            want +=
                w * (pose.rotation[j] * (v3(m.positions[v]) - skel.centre(j)) + pose.position[j]);
        }
        assert!((v3(p[v]) - want).length() < 2e-5, "vertex {v}");
    }
    // Reusing a buffer gives the same, and normals are unit vectors.
    let mut buf = vec![[9.0; 3]; 3];
    skin_into(m, &skel, &pose, &mut buf);
    assert_eq!(buf, p);
    let (_, n) = skin_with_normals(m, &skel, &pose);
    assert!(n.iter().all(|n| (v3(*n).length() - 1.0).abs() < 1e-4));
}

#[test]
fn rigid_parts_keep_their_shape_in_any_pose() {
    let skel = Skeleton::hanim();
    let m = default_mesh();
    let frames = demo_motion(DemoBody::Full, 30, 25.0);
    let pose = forward_kinematics(&skel, &frames[29]);
    let p = skin(m, &skel, &pose);
    for joint in ["skullbase", "l_wrist", "r_knee", "l_index3"] {
        let vs = rigid_on(m, joint);
        assert!(vs.len() > 10, "{joint}");
        for w in vs.windows(2).step_by(3) {
            let before = (v3(m.positions[w[0]]) - v3(m.positions[w[1]])).length();
            let after = (v3(p[w[0]]) - v3(p[w[1]])).length();
            assert!((before - after).abs() < 1e-5, "{joint}");
        }
    }
}

#[test]
fn a_fitted_body_skins_on_its_own_skeleton() {
    // Longer forearms: the wrist 5 cm lower. The fitted mesh in its default posture is itself.
    let mut skel = Skeleton::hanim();
    let descendants: Vec<usize> = (0..skel.len())
        .filter(|&j| fba_body::skeleton::is_ancestor_or_self(joint_index("l_wrist").unwrap(), j))
        .collect();
    for j in descendants {
        skel.set_centre(j, skel.centre(j) - DVec3::Y * 0.05);
    }
    let m = default_mesh_for(&skel);
    let p = skin(&m, &skel, &forward_kinematics(&skel, &BapFrame::new(0)));
    for (a, b) in p.iter().zip(&m.positions) {
        assert!((v3(*a) - v3(*b)).length() < 1e-6);
    }
}

#[test]
fn short_poses_and_bad_indices_do_not_panic() {
    let skel = Skeleton::hanim();
    let pose = Pose {
        rotation: vec![DMat3::IDENTITY; 3],
        position: vec![DVec3::ZERO; 3],
    };
    assert_eq!(joint_matrices(&skel, &pose).len(), skel.len());
    let p = skin(default_mesh(), &skel, &pose);
    assert_eq!(p.len(), default_mesh().positions.len());
    let m = Mesh {
        positions: vec![[1.0, 2.0, 3.0]; 2],
        triangles: vec![],
        joints: vec![[500, 0, 0, 0]],
        weights: vec![[1.0, 0.0, 0.0, 0.0]],
    };
    let p = skin(&m, &skel, &forward_kinematics(&skel, &BapFrame::new(0)));
    assert_eq!(p, vec![[0.0; 3], [1.0, 2.0, 3.0]]);
}
