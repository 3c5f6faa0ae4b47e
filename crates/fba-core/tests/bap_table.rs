//! Checks every row of the compiled BAP table against `../shared/spec/bap_table.csv`.
//! Skips, with a printed reason, when the shared spec is not beside the checkout.

use fba_core::{BapId, bap};
use std::path::PathBuf;

fn csv_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/spec/bap_table.csv")
}

#[test]
fn table_matches_csv() {
    let path = csv_path();
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!(
            "skipped: {} not found (the shared spec is not beside this checkout)",
            path.display()
        );
        return;
    };
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap().trim(),
        "index,name,joint,axis,group,quant_step,unit,fba_step"
    );
    let mut n = 0;
    for (row, line) in lines.enumerate() {
        let f: Vec<&str> = line.trim_end().split(',').collect();
        assert_eq!(f.len(), 8, "row {row}: {line}");
        let index: u16 = f[0].parse().unwrap();
        let info = BapId::new(index).expect("index in 1..=296").info();
        assert_eq!(info.index, index);
        assert_eq!(info.name, f[1], "name of BAP {index}");
        assert_eq!(info.joint, f[2], "joint of BAP {index}");
        assert_eq!(info.axis.as_str(), f[3], "axis of BAP {index}");
        assert_eq!(info.group.to_string(), f[4], "group of BAP {index}");
        assert_eq!(
            info.standard_step.to_string(),
            f[5],
            "quant_step of BAP {index}"
        );
        assert_eq!(info.unit.as_str(), f[6], "unit of BAP {index}");
        assert_eq!(info.step.to_string(), f[7], "fba_step of BAP {index}");
        n += 1;
    }
    assert_eq!(n, bap::NUM_BAPS);
}

#[test]
fn decision_1_steps() {
    // DECISIONS §1: 170 where the standard table says 64 or 128; 2 for 181..=183; else equal.
    for b in bap::table() {
        let want = match (b.index, b.standard_step) {
            (181..=183, _) => 2,
            (_, 64 | 128) => 170,
            (_, s) => s,
        };
        assert_eq!(b.step, want, "BAP {}", b.index);
    }
}
