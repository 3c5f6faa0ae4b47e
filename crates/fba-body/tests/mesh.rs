//! The generated default body surface: size, closed and outward-wound surfaces, proportions,
//! skin weights, and fitting to other skeletons.

use fba_body::Bdp;
use fba_body::default_body::{body_of, default_mesh, default_mesh_for};
use fba_body::mesh::{Mesh, normalize_influences};
use fba_body::skeleton::{NUM_JOINTS, Skeleton, default_joints, joint_index};
use glam::DVec3;
use std::collections::HashMap;

#[test]
fn default_mesh_is_valid_and_of_the_promised_size() {
    let m = default_mesh();
    m.validate().unwrap();
    let (v, t) = (m.positions.len(), m.triangles.len());
    assert!((5_000..=20_000).contains(&t), "{t} triangles");
    assert!(v > 4_000, "{v} vertices");
    assert!(std::ptr::eq(m, default_mesh()), "built once");
    assert_eq!(&default_mesh_for(&Skeleton::hanim()), m);
}

#[test]
fn surfaces_are_closed_and_wound_outward() {
    let m = default_mesh();
    // Every directed edge has exactly one opposite: closed, consistently oriented surfaces.
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        assert_eq!(n, 1, "edge {a}->{b} used {n} times");
        assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}->{b} has no twin");
    }
    // Outward: positive enclosed volume, about a person's (overlaps count twice).
    let vol = m.signed_volume();
    assert!((0.05..0.11).contains(&vol), "volume {vol} m³");
    // Every normal at the head's top points up, every normal at the soles down.
    let n = m.vertex_normals();
    let (lo, hi) = m.bounds().unwrap();
    for (p, n) in m.positions.iter().zip(&n) {
        if p[1] > hi[1] - 0.003 {
            assert!(n[1] > 0.9, "{p:?} {n:?}");
        }
        if p[1] < lo[1] + 0.001 {
            assert!(n[1] < -0.5, "{p:?} {n:?}");
        }
    }
}

#[test]
fn proportions_follow_the_skeleton() {
    let m = default_mesh();
    let (lo, hi) = m.bounds().unwrap();
    // Standing on the ground, about 1.77 m tall, arms at the sides, feet forward.
    assert!(lo[1].abs() < 0.005, "{lo:?}");
    assert!((1.72..1.80).contains(&hi[1]), "{hi:?}");
    assert!(
        (0.22..0.30).contains(&hi[0]) && (hi[0] + lo[0]).abs() < 0.01,
        "{lo:?} {hi:?}"
    );
    assert!(
        (0.12..0.16).contains(&hi[2]) && (-0.16..-0.10).contains(&lo[2]),
        "{lo:?} {hi:?}"
    );
    // Every joint centre of the body (not the eyes) is inside the surface's box, and near
    // vertices weighted to it.
    let skel = Skeleton::hanim();
    for (j, def) in default_joints().iter().enumerate() {
        if def.baps.is_empty() {
            continue;
        }
        let c = skel.centre(j);
        let nearest = m
            .positions
            .iter()
            .zip(&m.joints)
            .zip(&m.weights)
            .filter(|((_, js), ws)| {
                js.iter()
                    .zip(*ws)
                    .any(|(&x, &w)| x as usize == j && w > 0.1)
            })
            .map(|((p, _), _)| (DVec3::from_array(p.map(f64::from)) - c).length())
            .fold(f64::MAX, f64::min);
        // (The widest part, the torso, is about 0.17 m from the spine to the side.)
        assert!(
            nearest < 0.18,
            "{}: nearest vertex it moves is {nearest} m away",
            def.name
        );
    }
}

#[test]
fn weights_blend_smoothly_across_joints() {
    let m = default_mesh();
    for (js, ws) in m.joints.iter().zip(&m.weights) {
        // Exactly 1 in f32, in the order a glTF validator adds them.
        assert_eq!(((ws[0] + ws[1]) + ws[2]) + ws[3], 1.0);
        for k in 0..4 {
            assert!((js[k] as usize) < NUM_JOINTS);
            if ws[k] == 0.0 {
                assert_eq!(js[k], 0, "unused slots name joint 0");
            }
        }
    }
    let weight = |v: usize, j: usize| -> f32 {
        (0..4)
            .filter(|&k| m.joints[v][k] as usize == j)
            .map(|k| m.weights[v][k])
            .sum()
    };
    // Each bending joint has vertices shared about evenly with its neighbours.
    for name in [
        "l_shoulder",
        "l_elbow",
        "r_elbow",
        "l_wrist",
        "l_hip",
        "l_knee",
        "r_knee",
        "l_ankle",
        "vl3",
        "vt6",
        "vc4",
        "skullbase",
        "l_index2",
        "r_middle3",
        "l_thumb2",
        "l_metatarsal",
    ] {
        let j = joint_index(name).unwrap();
        let shared = (0..m.positions.len())
            .filter(|&v| (0.3..0.7).contains(&weight(v, j)))
            .count();
        assert!(shared >= 10, "{name}: {shared} blended vertices");
    }
    // No weight jumps by more than 0.75 along an edge.
    let mut worst: f32 = 0.0;
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            for s in 0..4 {
                let j = m.joints[a][s] as usize;
                worst = worst.max((weight(a, j) - weight(b, j)).abs());
            }
        }
    }
    assert!(worst <= 0.75, "a weight jumps by {worst} along an edge");
    // Head vertices follow the skull; the hands' palms follow the wrists.
    let head = joint_index("skullbase").unwrap();
    let top = (0..m.positions.len())
        .max_by(|&a, &b| m.positions[a][1].total_cmp(&m.positions[b][1]))
        .unwrap();
    assert_eq!(weight(top, head), 1.0);
}

#[test]
fn a_scaled_skeleton_gives_the_scaled_mesh() {
    let s = 1.1;
    let big = Skeleton::from_centres(Skeleton::hanim().centres().iter().map(|c| *c * s).collect())
        .unwrap();
    let m = default_mesh_for(&big);
    let d = default_mesh();
    assert_eq!(m.triangles, d.triangles);
    for (a, b) in m.positions.iter().zip(&d.positions) {
        for k in 0..3 {
            assert!((a[k] - b[k] * s as f32).abs() < 2e-5, "{a:?} vs {b:?}");
        }
    }
    // The same weights (up to rounding, which may reorder equal ones).
    let weight = |m: &Mesh, v: usize, j: u16| -> f32 {
        (0..4)
            .filter(|&k| m.joints[v][k] == j && m.weights[v][k] > 0.0)
            .map(|k| m.weights[v][k])
            .sum()
    };
    for v in 0..m.positions.len() {
        for &j in m.joints[v].iter().chain(&d.joints[v]) {
            assert!(
                (weight(&m, v, j) - weight(d, v, j)).abs() < 1e-3,
                "vertex {v} at {:?}: {:?} {:?} vs {:?} {:?}",
                d.positions[v],
                m.joints[v],
                m.weights[v],
                d.joints[v],
                d.weights[v]
            );
        }
    }
}

#[test]
fn a_bdp_with_longer_shins_gets_longer_legs() {
    let mut skel = Skeleton::hanim();
    // Lower everything from the knees up by 8 cm... i.e. lengthen the thighs: knees and below
    // stay, the rest of the body rises.
    let knees: Vec<usize> = default_joints()
        .iter()
        .enumerate()
        .filter(|(_, d)| {
            !["knee", "ankle", "subtalar", "midtarsal", "metatarsal"]
                .iter()
                .any(|n| d.name.ends_with(n))
        })
        .map(|(j, _)| j)
        .collect();
    for j in knees {
        skel.set_centre(j, skel.centre(j) + DVec3::Y * 0.08);
    }
    let bdp = Bdp::from_skeleton("tall", &skel);
    let (s, m) = body_of(&bdp);
    assert_eq!(s, skel);
    m.validate().unwrap();
    assert_eq!(m.triangles, default_mesh().triangles);
    let (lo, hi) = m.bounds().unwrap();
    let (lo0, hi0) = default_mesh().bounds().unwrap();
    assert!((lo[1] - lo0[1]).abs() < 0.002, "feet stay on the ground");
    let grow = hi[1] - hi0[1];
    assert!((0.07..0.10).contains(&grow), "{grow}");
    // A BDP's own mesh is used as it is.
    let own = Mesh {
        positions: vec![[0.0; 3]; 3],
        triangles: vec![[0, 1, 2]],
        joints: vec![[0; 4]; 3],
        weights: vec![[1.0, 0.0, 0.0, 0.0]; 3],
    };
    let bdp = Bdp {
        mesh: Some(own.clone()),
        ..Bdp::default()
    };
    assert_eq!(body_of(&bdp).1, own);
}

#[test]
fn degenerate_skeletons_still_give_finite_valid_meshes() {
    for c in [DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0)] {
        let skel = Skeleton::from_centres(vec![c; NUM_JOINTS]).unwrap();
        let m = default_mesh_for(&skel);
        m.validate().unwrap();
        assert_eq!(m.triangles.len(), default_mesh().triangles.len());
    }
}

#[test]
fn influences_are_normalised_exactly() {
    let (j, w) = normalize_influences(&[(3, 0.2), (5, 0.1), (3, 0.2), (7, f64::NAN), (9, -1.0)]);
    assert_eq!(j, [3, 5, 0, 0]);
    assert_eq!(w[0] + w[1], 1.0);
    assert!((w[0] - 0.8).abs() < 1e-4);
    let (j, w) = normalize_influences(&[(1, 0.1), (2, 0.2), (3, 0.3), (4, 0.25), (5, 0.15)]);
    assert_eq!(j, [3, 4, 2, 5]);
    assert_eq!(((w[0] + w[1]) + w[2]) + w[3], 1.0);
    assert_eq!(normalize_influences(&[]), ([0; 4], [1.0, 0.0, 0.0, 0.0]));
    assert_eq!(
        normalize_influences(&[(500, 1.0)]),
        ([0; 4], [1.0, 0.0, 0.0, 0.0])
    );
}
