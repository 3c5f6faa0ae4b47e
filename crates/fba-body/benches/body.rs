//! Body speed: forward kinematics, skinning and drawing per frame (issue: the default body).
//!
//! The frames are the built-in full-body demo motion (`fba_core::demo`, all 186 standard BAPs
//! animated), on the H-Anim default skeleton with the generated default mesh
//! ([`default_mesh`]).
//!
//! * `fk/full_186`: [`forward_kinematics`] of one frame (94 joints). Throughput is in frames.
//! * `skin/default_mesh`: [`skin_into`] of the default mesh for one pose (FK not included), into
//!   a reused buffer; `skin/joint_matrices` is its per-pose setup alone.
//! * `fk_and_skin/default_mesh`: both, what a player does per displayed frame.
//! * `snapshot/one_frame_360`: [`snapshot`] of one pose, front and side view, 360 px high with
//!   the default 3×3 supersampling (what `fba snapshot` pays per sampled frame).
//!
//! Run: `cargo bench -p fba-body --bench body -- --warm-up-time 1 --measurement-time 3`.

use criterion::{Criterion, Throughput};
use fba_body::default_body::default_mesh;
use fba_body::pose::forward_kinematics;
use fba_body::render::{SnapshotOptions, snapshot};
use fba_body::skeleton::Skeleton;
use fba_body::skin::{joint_matrices, skin_into};
use fba_core::demo::{DemoBody, demo_motion};
use std::hint::black_box;

/// Frames of the demo clip cycled through: 10 s at 25 fps.
const FRAMES: u32 = 250;

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let skel = Skeleton::hanim();
    let mesh = default_mesh();
    let frames = demo_motion(DemoBody::Full, FRAMES, 25.0);
    let poses: Vec<_> = frames
        .iter()
        .map(|f| forward_kinematics(&skel, f))
        .collect();
    println!(
        "default mesh: {} vertices, {} triangles; {} frames of {} BAPs",
        mesh.positions.len(),
        mesh.triangles.len(),
        frames.len(),
        frames[0].mask().count()
    );

    let mut g = c.benchmark_group("fk");
    g.throughput(Throughput::Elements(1));
    let mut i = 0;
    g.bench_function("full_186", |b| {
        b.iter(|| {
            i = (i + 1) % frames.len();
            black_box(forward_kinematics(&skel, black_box(&frames[i])))
        })
    });
    g.finish();

    let mut g = c.benchmark_group("skin");
    g.throughput(Throughput::Elements(1));
    let mut out = Vec::new();
    g.bench_function("default_mesh", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            skin_into(mesh, &skel, black_box(&poses[i]), &mut out);
            black_box(out.len())
        })
    });
    g.bench_function("joint_matrices", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(joint_matrices(&skel, black_box(&poses[i])))
        })
    });
    g.finish();

    let mut g = c.benchmark_group("fk_and_skin");
    g.throughput(Throughput::Elements(1));
    g.bench_function("default_mesh", |b| {
        b.iter(|| {
            i = (i + 1) % frames.len();
            let pose = forward_kinematics(&skel, black_box(&frames[i]));
            skin_into(mesh, &skel, &pose, &mut out);
            black_box(out.len())
        })
    });
    g.finish();

    let mut g = c.benchmark_group("snapshot");
    g.throughput(Throughput::Elements(1));
    g.sample_size(10);
    let opts = SnapshotOptions::default();
    g.bench_function("one_frame_360", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(snapshot(
                mesh,
                &skel,
                std::slice::from_ref(&poses[i]),
                &opts,
            ))
        })
    });
    g.finish();

    c.final_summary();
}
