//! The compiled skeleton against `../shared/spec/hanim_joints.csv`, row by row; BAP ↔ joint
//! consistency with the BAP table.

use fba_body::skeleton::{NUM_JOINTS, default_joints, joint_of};
use fba_core::BapId;
use std::path::PathBuf;

#[test]
fn skeleton_matches_csv() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/spec/hanim_joints.csv");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!(
            "skipped: {} not found (the shared spec is not beside this checkout)",
            path.display()
        );
        return;
    };
    let joints = default_joints();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "joint,parent,center_x,center_y,center_z,baps"
    );
    let mut n = 0;
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let j = &joints[i];
        assert_eq!(j.name, f[0]);
        assert_eq!(
            j.parent.map(|p| joints[p].name).unwrap_or(""),
            f[1],
            "parent of {}",
            f[0]
        );
        for k in 0..3 {
            assert_eq!(
                j.centre[k],
                f[2 + k].parse::<f64>().unwrap(),
                "centre of {}",
                f[0]
            );
        }
        let baps: Vec<u16> = f[5]
            .split_whitespace()
            .map(|b| b.parse().unwrap())
            .collect();
        assert_eq!(j.baps, baps.as_slice(), "BAPs of {}", f[0]);
        n += 1;
    }
    assert_eq!(n, NUM_JOINTS);
}

#[test]
fn every_standard_bap_has_its_joint() {
    for id in BapId::all().filter(|b| !b.is_extension()) {
        let j = joint_of(id).unwrap_or_else(|| panic!("{id} has no joint"));
        assert!(default_joints()[j].baps.contains(&id.index()), "{id}");
    }
    for (i, j) in default_joints().iter().enumerate() {
        assert!(j.parent.is_none_or(|p| p < i), "parents come first");
        assert!(j.baps.windows(2).all(|w| w[0] < w[1]));
    }
}
