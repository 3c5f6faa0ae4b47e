//! `fba encode --max-error CM` on every clip of `../shared/data/bvh/`: the stream it writes,
//! decoded and measured here independently of the command's own search (the clip retargeted
//! again, the `.fba` decoded, the EVALUATION.md vertex metric on the retargeted body), keeps its
//! 99th-percentile vertex error at or under CM.

use std::path::{Path, PathBuf};
use std::process::Command;

use fba_body::metric::ErrorAccumulator;
use fba_body::skeleton::joint_index;
use fba_core::frame::hold_absent;
use fba_formats::read_bvh;
use fba_formats::retarget::{RetargetOptions, Side, bvh_to_bap};

fn clips(dir: &Path, out: &mut Vec<PathBuf>) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                clips(&p, out);
            } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh")) {
                out.push(p);
            }
        }
    }
}

#[test]
fn max_error_holds_on_every_shared_clip() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh");
    let mut files = Vec::new();
    clips(&dir, &mut files);
    if files.is_empty() {
        eprintln!(
            "skipped: no BVH clips under {} (the shared data is not beside this checkout)",
            dir.display()
        );
        return;
    }
    files.sort();
    let tmp = std::env::temp_dir().join(format!("fba-max-error-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let cm = 0.5;
    let mut checked = 0;
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        // The same side rule as `fba encode` (a file named *right* is a right hand).
        let side = if name.to_ascii_lowercase().contains("right") {
            Side::Right
        } else {
            Side::Left
        };
        let src = read_bvh(&std::fs::read_to_string(f).unwrap()).unwrap();
        let r = match bvh_to_bap(
            &src,
            &RetargetOptions {
                side,
                ..Default::default()
            },
        ) {
            Ok(r) => r,
            Err(e) => {
                // An object track (a cup, a mug) has no joint on a body: `fba encode` refuses it.
                eprintln!("{name}: not a body ({e}), not encoded");
                continue;
            }
        };
        let out = tmp.join("clip.fba");
        let st = Command::new(env!("CARGO_BIN_EXE_fba"))
            .arg("encode")
            .arg(f)
            .arg("-o")
            .arg(&out)
            .arg("--max-error")
            .arg(cm.to_string())
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        let body = r.bdp.skeleton();
        let joints: Vec<usize> = r
            .report
            .mapped
            .iter()
            .filter_map(|(_, h)| joint_index(h))
            .collect();
        let reference = hold_absent(&r.frames);
        let decoded = fba_codec::decode(&std::fs::read(&out).unwrap())
            .unwrap()
            .frames;
        assert_eq!(decoded.len(), reference.len(), "{name}");
        let mut acc = ErrorAccumulator::new(joints);
        for (a, b) in reference.iter().zip(&decoded) {
            acc.add(&body, a, b);
        }
        let e = acc.stats();
        assert!(
            e.p99_cm <= cm + 1e-9,
            "{name}: p99 {:.4} cm over --max-error {cm}",
            e.p99_cm
        );
        checked += 1;
    }
    eprintln!("--max-error {cm}: held on {checked} clips");
    assert!(checked > 0, "no clip retargeted");
    let _ = std::fs::remove_dir_all(&tmp);
}
