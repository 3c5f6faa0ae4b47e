//! Experiment: object-space joint rounding vs per-BAP rounding (open loop, random lattice offsets).
use fba_body::metric::ErrorAccumulator;
use fba_body::pose::forward_kinematics;
use fba_body::skeleton::joint_index;
use fba_codec::quant::qstep;
use fba_core::BapFrame;
use fba_core::frame::hold_absent;
use fba_formats::read_bvh;
use fba_formats::retarget::{RetargetOptions, bvh_to_bap};

fn main() {
    let q: u8 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let passes: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2);
    let dir = std::path::Path::new("../shared/data/bvh/bandai_namco");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    files.sort();
    let mut state = 12345u64;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut p_a, mut p_b, mut m_a, mut m_b, mut flips, mut n) =
        (0.0, 0.0, 0f64, 0f64, 0u64, 0usize);
    for p in files {
        let src = read_bvh(&std::fs::read_to_string(&p).unwrap()).unwrap();
        let r = bvh_to_bap(&src, &RetargetOptions::default()).unwrap();
        let body = r.bdp.skeleton();
        let joints: Vec<_> = r
            .report
            .mapped
            .iter()
            .filter_map(|(_, h)| joint_index(h))
            .collect();
        let frames = hold_absent(&r.frames);
        let mut acc_a = ErrorAccumulator::new(joints.clone());
        let mut acc_b = ErrorAccumulator::new(joints.clone());
        for f in &frames {
            let ids: Vec<_> = f.iter().map(|(id, _)| id).collect();
            let mut a = f.clone();
            let mut alt = Vec::new();
            for &id in &ids {
                let s = qstep(id, q) as f64;
                let x = f.value_or_default(id) as f64;
                let o = (rnd() * s).floor();
                let l = ((x - o) / s).round();
                let v = o + l * s;
                a.set(id, v as i32);
                let other = if x > v { v + s } else { v - s };
                alt.push(other as i32);
            }
            let refp = forward_kinematics(&body, f);
            let cost = |d: &BapFrame| {
                let dp = forward_kinematics(&body, d);
                let mut c = 0.0;
                for &j in &joints {
                    let cj = dp.position[j];
                    let rj = dp.rotation[j];
                    let cr = refp.position[j];
                    let rr = refp.rotation[j];
                    for ax in [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z] {
                        let vd = dp.to_object(cj + rj * (ax * 0.03));
                        let vr = refp.to_object(cr + rr * (ax * 0.03));
                        c += (vd - vr).length_squared();
                    }
                }
                c
            };
            let mut b = a.clone();
            let mut best = cost(&b);
            for _ in 0..passes {
                let mut changed = false;
                for (k, &id) in ids.iter().enumerate() {
                    let cur = b.value_or_default(id);
                    let orig = a.value_or_default(id);
                    let try_v = if cur == orig { alt[k] } else { orig };
                    b.set(id, try_v);
                    let c = cost(&b);
                    if c < best {
                        best = c;
                        changed = true;
                        flips += 1;
                    } else {
                        b.set(id, cur);
                    }
                }
                if !changed {
                    break;
                }
            }
            acc_a.add(&body, f, &a);
            acc_b.add(&body, f, &b);
            n += ids.len();
        }
        let (sa, sb) = (acc_a.stats(), acc_b.stats());
        println!(
            "{:40} p99 {:.4} -> {:.4}  max {:.4} -> {:.4}",
            p.file_stem().unwrap().to_string_lossy(),
            sa.p99_cm,
            sb.p99_cm,
            sa.max_cm,
            sb.max_cm
        );
        p_a += sa.p99_cm / 27.0;
        p_b += sb.p99_cm / 27.0;
        m_a = m_a.max(sa.max_cm);
        m_b = m_b.max(sb.max_cm);
    }
    println!(
        "q{q}: mean p99 {p_a:.4} -> {p_b:.4}, max {m_a:.4} -> {m_b:.4}, flips {:.1} %",
        100.0 * flips as f64 / n as f64
    );
}
