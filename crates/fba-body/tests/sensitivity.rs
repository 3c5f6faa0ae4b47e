//! The vertex sensitivity behind the codec's joint level choice agrees with forward
//! kinematics: each row is the object-space motion of the virtual vertices per BAP unit.

use fba_body::metric::{SHELL_M, VertexSensitivity};
use fba_body::pose::forward_kinematics;
use fba_body::skeleton::{NUM_JOINTS, Skeleton};
use fba_core::demo::{DemoBody, demo_motion};
use fba_core::{BapFrame, BapId};
use glam::DVec3;

fn vertices(body: &Skeleton, f: &BapFrame, joints: &[usize]) -> Vec<DVec3> {
    let pose = forward_kinematics(body, f);
    joints
        .iter()
        .flat_map(|&j| {
            let (r, c) = (pose.rotation[j], pose.position[j]);
            [DVec3::X, DVec3::Y, DVec3::Z].map(|a| pose.to_object(c + r * (a * SHELL_M)))
        })
        .collect()
}

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    let body = Skeleton::hanim();
    let joints: Vec<usize> = (0..NUM_JOINTS).collect();
    let sens = VertexSensitivity::new(body.clone(), joints.clone());
    let frames = demo_motion(DemoBody::Full, 40, 25.0);
    let f = &frames[33];
    let ids: Vec<BapId> = f.iter().map(|(id, _)| id).collect();
    let mut jac = Vec::new();
    let dim = 3 * sens.jacobian_into(f, &ids, &mut jac);
    assert_eq!(jac.len(), dim * ids.len());
    let base = vertices(&body, f, &joints);
    let h = 20; // 2e-4 rad: small enough for the linearisation, large for f64
    let mut checked = 0;
    for (i, &id) in ids.iter().enumerate() {
        let mut g = f.clone();
        g.set(id, f.value_or_default(id) + h);
        let moved = vertices(&body, &g, &joints);
        let row = &jac[i * dim..(i + 1) * dim];
        for (k, (a, b)) in base.iter().zip(&moved).enumerate() {
            let fd = (*b - *a) * 100.0 / h as f64; // cm per unit
            let an = DVec3::new(row[3 * k], row[3 * k + 1], row[3 * k + 2]);
            assert!(
                (fd - an).length() <= 1e-3 * fd.length().max(1e-7) + 1e-9,
                "BAP {} point {k}: finite difference {fd:?}, Jacobian {an:?}",
                id.index()
            );
            checked += (fd.length() > 0.0) as usize;
        }
    }
    assert!(checked > 100, "only {checked} moving points checked");
    // Without a joint list: the joints the frame's BAPs drive, the same numbers for them.
    let driven = fba_body::metric::measured_joints(f.mask());
    let mut a = Vec::new();
    let mut b = Vec::new();
    let n = VertexSensitivity::animated(body.clone()).jacobian_into(f, &ids, &mut a);
    VertexSensitivity::new(body, driven.clone()).jacobian_into(f, &ids, &mut b);
    assert_eq!(n, 3 * driven.len());
    assert_eq!(a, b);
}
