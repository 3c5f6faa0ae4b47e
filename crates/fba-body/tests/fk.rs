//! Forward kinematics of known postures, and the finger axes of DECISIONS §2.

use fba_body::pose::forward_kinematics;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_core::{BapFrame, BapId};
use glam::DVec3;

fn pose_with(baps: &[(&str, i32)]) -> fba_body::Pose {
    let mut f = BapFrame::new(0);
    for &(name, v) in baps {
        f.set(
            BapId::from_name(name).unwrap_or_else(|| panic!("{name}")),
            v,
        );
    }
    forward_kinematics(&Skeleton::hanim(), &f)
}

fn at(p: &fba_body::Pose, joint: &str) -> DVec3 {
    p.position[joint_index(joint).unwrap()]
}

const QUARTER: i32 = 157_080; // π/2 in 1e-5 rad

#[test]
fn default_posture_is_the_skeleton() {
    let p = pose_with(&[]);
    for (j, c) in Skeleton::hanim().centres().iter().enumerate() {
        assert!((p.position[j] - *c).length() < 1e-12);
    }
}

#[test]
fn elbow_flexion_of_90_degrees_puts_the_wrist_in_front_of_the_elbow() {
    let p = pose_with(&[("r_elbow_flexion", QUARTER)]);
    let forearm = Skeleton::hanim()
        .bone(joint_index("r_wrist").unwrap())
        .length();
    let d = at(&p, "r_wrist") - at(&p, "r_elbow");
    // The forearm, 0.27 m long, now points forward: its length is kept, its drop is gone.
    assert!((d.length() - forearm).abs() < 1e-12);
    assert!(d.z > 0.99 * forearm - 0.02 && d.y.abs() < 0.03, "{d}");
    // The upper arm has not moved.
    assert!((at(&p, "r_elbow") - at(&pose_with(&[]), "r_elbow")).length() < 1e-12);
}

#[test]
fn shoulder_abduction_raises_the_arm_sideways() {
    // +Z rotation for the left arm (hanging along −Y) swings it toward +X: outward.
    let l = pose_with(&[("l_shoulder_abduct", QUARTER)]);
    let d = at(&l, "l_elbow") - at(&l, "l_shoulder");
    assert!(d.x > 0.25 && d.y.abs() < 0.05, "left {d}");
}

#[test]
fn hip_flexion_lifts_the_leg_forward_and_root_translation_moves_everything() {
    let p = pose_with(&[("l_hip_flexion", QUARTER)]);
    let d = at(&p, "l_knee") - at(&p, "l_hip");
    assert!(d.z > 0.4, "{d}");
    let t = pose_with(&[
        ("HumanoidRoot_tr_frontal", 1000),
        ("HumanoidRoot_tr_vertical", -500),
    ]);
    let d = at(&t, "skullbase") - at(&pose_with(&[]), "skullbase");
    assert!((d - DVec3::new(0.0, -0.5, 1.0)).length() < 1e-12, "{d}");
}

#[test]
fn body_turn_turns_about_the_vertical() {
    let p = pose_with(&[("HumanoidRoot_rt_body_turn", QUARTER)]);
    let base = pose_with(&[]);
    for j in ["skullbase", "l_wrist", "r_ankle"] {
        assert!(
            (at(&p, j).y - at(&base, j).y).abs() < 1e-12,
            "{j} keeps its height"
        );
    }
    // The left hand (at +X) moves to −Z when turning +90° about +Y.
    assert!(at(&p, "l_wrist").z < -0.1);
}

/// DECISIONS §2: a positive flexion curls every finger toward its palm. The left palm faces −X
/// (the thigh), the right +X.
#[test]
fn finger_flexion_curls_toward_the_palm() {
    for side in ["l", "r"] {
        let palm = if side == "l" { -1.0 } else { 1.0 };
        for finger in ["index", "middle", "ring", "pinky"] {
            for seg in ["1", "2", "3"] {
                let bap = format!("{side}_{finger}{seg}_flexion");
                let tip_joint = format!("{side}_{finger}3");
                let base = pose_with(&[]);
                let bent = pose_with(&[(bap.as_str(), 50_000)]);
                let moved = at(&bent, &tip_joint) - at(&base, &tip_joint);
                let moved = if seg == "3" {
                    // The last joint moves only its (virtual) tip: use its frame's −Y direction.
                    let j = joint_index(&tip_joint).unwrap();
                    bent.rotation[j] * DVec3::NEG_Y - DVec3::NEG_Y
                } else {
                    moved
                };
                assert!(moved.x * palm > 0.0, "{bap}: moved {moved}");
            }
        }
        // The thumb points forward: its flexion turns its tip toward the palm too.
        let bap = format!("{side}_thumb2_flexion");
        let j = joint_index(&format!("{side}_thumb3")).unwrap();
        let moved = at(
            &pose_with(&[(bap.as_str(), 50_000)]),
            &format!("{side}_thumb3"),
        ) - at(&pose_with(&[]), &format!("{side}_thumb3"));
        assert!(moved.x * palm > 0.0, "{bap}: moved {moved} (joint {j})");
    }
}
