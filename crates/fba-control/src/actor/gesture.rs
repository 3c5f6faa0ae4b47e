//! Gestures: the body's part of a reply. Each [`Gesture`] is an additive posture layer over a
//! normalised time `τ ∈ [0, 1]`, eased in and out so that it starts and ends at rest (no pop):
//! head nods and shakes, a shrug, a wave, pointing toward the user, a thinking pose (hand to
//! the chin), a questioning head tilt. Arm gestures place the hand with the skills' two-bone
//! solver; the gaze toward the user is computed here too.

use crate::skills::bend::Envelope;
use crate::skills::limb::solve_two_bone;
use crate::skills::{Posture, RAD_PER_UNIT, bap};
use fba_body::skeleton::{Skeleton, joint_index};
use glam::DVec3;

/// Where the user stands (world, m): in front of the actor, eyes at 1.6 m.
pub const USER: DVec3 = DVec3::new(0.0, 1.6, 1.5);

/// A gesture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Gesture {
    /// Two nods of the head.
    Nod,
    /// A head shake.
    HeadShake,
    /// Shoulders up, forearms out, palms up.
    Shrug,
    /// The right hand raised beside the head, waving.
    Wave,
    /// The right arm points at the user.
    Point,
    /// Right hand to the chin, head tilted, gaze up and aside.
    Think,
    /// A questioning tilt of the head toward the user.
    Tilt,
}

impl Gesture {
    /// Seconds the gesture takes.
    pub fn duration(self) -> f64 {
        match self {
            Gesture::Nod => 0.9,
            Gesture::HeadShake => 1.1,
            Gesture::Shrug => 1.3,
            Gesture::Wave => 2.0,
            Gesture::Point => 1.5,
            Gesture::Think => 1.8,
            Gesture::Tilt => 1.0,
        }
    }

    /// The body part it occupies: 0 the head, 1 the arms (gestures of one part do not overlap).
    pub fn channel(self) -> usize {
        match self {
            Gesture::Nod | Gesture::HeadShake | Gesture::Tilt => 0,
            _ => 1,
        }
    }

    /// A lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Gesture::Nod => "nod",
            Gesture::HeadShake => "head shake",
            Gesture::Shrug => "shrug",
            Gesture::Wave => "wave",
            Gesture::Point => "point",
            Gesture::Think => "thinking pose",
            Gesture::Tilt => "head tilt",
        }
    }
}

fn j(n: &str) -> usize {
    joint_index(n).unwrap_or(0)
}

/// Shoulder flexion, abduct, twist and elbow flexion of the right arm putting its grasp point
/// (between wrist and middle knuckle) at `target` from the default posture.
fn right_arm_to(skel: &Skeleton, target: DVec3) -> Posture {
    let (sh, el) = (j("r_shoulder"), j("r_elbow"));
    let grasp = 0.5 * (skel.centre(j("r_wrist")) + skel.centre(j("r_middle1")));
    let sol = solve_two_bone(
        skel.bone(el),
        grasp - skel.centre(el),
        target - skel.centre(sh),
        0.0,
        false,
        0.02,
    );
    let mut p = Posture::new();
    p.set_rot(bap(33), sol.flexion);
    p.set_rot(bap(35), sol.abduct);
    p.set_rot(bap(37), sol.twist);
    p.set_rot(bap(39), sol.hinge);
    p
}

/// Right-hand finger flexion (radians, positive curls) for index, middle, ring, pinky, thumb.
fn right_fingers(p: &mut Posture, curl: [f64; 5]) {
    for (f, c) in ["index", "middle", "ring", "pinky"].iter().zip(curl) {
        for seg in 1..=3 {
            if let Some(b) = fba_core::BapId::from_name(&format!("r_{f}{seg}_flexion")) {
                p.set(b, c / RAD_PER_UNIT);
            }
        }
    }
    for seg in 1..=3 {
        if let Some(b) = fba_core::BapId::from_name(&format!("r_thumb{seg}_flexion")) {
            p.set(b, 0.6 * curl[4] / RAD_PER_UNIT);
        }
    }
}

fn scaled(p: &Posture, w: f64) -> Posture {
    Posture::new().mix(p, w)
}

/// The layer of `g` at normalised time `tau` (0 to 1; rest outside).
pub fn gesture_posture(skel: &Skeleton, g: Gesture, tau: f64) -> Posture {
    let mut p = Posture::new();
    if !(0.0..=1.0).contains(&tau) {
        return p;
    }
    let d = g.duration();
    let env = Envelope {
        attack: 0.25 * d,
        hold: 0.45 * d,
        release: 0.3 * d,
    }
    .at(tau * d);
    let tau_pi = std::f64::consts::TAU * tau;
    match g {
        Gesture::Nod => {
            let a = 0.22 * (0.5 - 0.5 * (2.0 * tau_pi).cos());
            p.set_rot(bap(50), a);
            p.set_rot(bap(53), 0.4 * a);
        }
        Gesture::HeadShake => {
            let a = 0.35 * (2.5 * tau_pi).sin() * (tau_pi / 2.0).sin();
            p.set_rot(bap(49), a);
            p.set_rot(bap(52), 0.3 * a);
        }
        Gesture::Tilt => {
            p.set_rot(bap(48), 0.14 * env);
            p.set_rot(bap(50), -0.05 * env);
        }
        Gesture::Shrug => {
            let a = env;
            p.set_rot(bap(24), 0.2 * a);
            p.set_rot(bap(25), -0.2 * a);
            p.set_rot(bap(38), -1.1 * a);
            p.set_rot(bap(39), -1.1 * a);
            p.set_rot(bap(34), 0.25 * a);
            p.set_rot(bap(35), -0.25 * a);
            p.set_rot(bap(40), -a);
            p.set_rot(bap(41), 1.0 * a);
            p.set_rot(bap(48), 0.1 * a);
        }
        Gesture::Wave => {
            let sway = 0.08 * (3.0 * tau_pi).sin();
            let arm = right_arm_to(skel, DVec3::new(-0.42 + sway, 1.62, 0.12));
            p = scaled(&arm, env);
            right_fingers(&mut p, [0.1 * env; 5]);
        }
        Gesture::Point => {
            let shoulder = skel.centre(j("r_shoulder"));
            let dir = (USER - shoulder).normalize();
            let arm = right_arm_to(skel, shoulder + dir * 0.52 + DVec3::new(-0.05, 0.0, 0.0));
            p = scaled(&arm, env);
            right_fingers(&mut p, [0.05 * env, 1.3 * env, 1.3 * env, 1.3 * env, env]);
        }
        Gesture::Think => {
            let arm = right_arm_to(skel, DVec3::new(-0.02, 1.47, 0.14));
            p = scaled(&arm, env);
            right_fingers(&mut p, [0.7 * env; 5]);
            p.set_rot(bap(48), 0.12 * env);
            p.set_rot(bap(49), 0.25 * env);
            p.set_rot(bap(50), -0.15 * env);
        }
    }
    p
}

/// Head turn (yaw about +Y) and pitch (about +X, > 0 looks down) that look from the default
/// head at `target`.
pub fn look_at(skel: &Skeleton, target: DVec3) -> (f64, f64) {
    let eye = skel.centre(j("skullbase")) + DVec3::new(0.0, 0.07, 0.08);
    let d = target - eye;
    let yaw = d.x.atan2(d.z);
    let pitch = (-d.y).atan2((d.x * d.x + d.z * d.z).sqrt());
    (yaw, pitch)
}

/// The gaze layer: yaw and pitch shared between the neck (vc1) and the skull base.
pub fn gaze_posture(yaw: f64, pitch: f64) -> Posture {
    let mut p = Posture::new();
    p.set_rot(bap(49), 0.7 * yaw);
    p.set_rot(bap(52), 0.3 * yaw);
    p.set_rot(bap(50), 0.7 * pitch);
    p.set_rot(bap(53), 0.3 * pitch);
    p
}
