//! Calibration: from what the sensors read to where the avatar's joints should be.
//!
//! A sensor is strapped somewhere on its segment, turned some way, on a user whose size is not
//! the avatar's. Calibration finds, per sensor, its *mount* — its offset and rotation in the
//! frame of the joint it measures — and one *scale* from the user's body to the avatar's:
//!
//! * **from a short T-pose** ([`Calibration::from_pose`]): the user holds a known posture (a
//!   T-pose, or the H-Anim default posture) for about a second; the averaged readings against
//!   the avatar's joints in that posture give each mount. The scale is the ratio of the avatar's
//!   head height above its feet to the user's (head tracker above the foot trackers, or above
//!   the floor), unless a scale is given;
//! * **from a BDP** ([`Calibration::from_bodies`]): the user's body definition gives the scale
//!   (the ratio of heights), the sensors being taken as mounted on the joints themselves.
//!
//! Applying a calibration ([`Calibration::goals`]): joint rotation = sensor rotation · mount
//! rotation⁻¹, joint centre = sensor position · scale − joint rotation · mount offset (offsets in
//! avatar units). Without calibration ([`Calibration::identity`]) readings are the joints'.

use super::ik::{Goals, JointGoal, Values};
use super::tracker::{NUM_ROLES, Role, TrackerFrame};
use fba_body::pose::forward_kinematics_with;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_core::{BapId, NUM_BAPS};
use glam::{DMat3, DQuat, DVec3};

/// Where a sensor sits in the frame of its joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mount {
    /// The sensor's origin in the joint's frame, metres (avatar units).
    pub offset: DVec3,
    /// The sensor's orientation in the joint's frame.
    pub rotation: DQuat,
}

impl Mount {
    /// A sensor exactly on its joint.
    pub const IDENTITY: Mount = Mount {
        offset: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
    };
}

/// Why a calibration could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibrationError {
    /// No frame to calibrate from.
    #[error("no calibration frames")]
    NoFrames,
    /// A body or reading that gives no usable size.
    #[error("cannot estimate the scale: {0}")]
    Scale(String),
}

/// The posture the user holds while calibrating.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibrationPose {
    /// Arms straight out to the sides, palms down.
    TPose,
    /// The H-Anim default posture: arms hanging, palms toward the thighs.
    Default,
}

impl CalibrationPose {
    /// The posture's BAP values.
    pub fn values(self) -> Box<Values> {
        let mut v = Box::new([0.0; NUM_BAPS + 1]);
        if self == CalibrationPose::TPose {
            // Abduct each shoulder 90° outward: the sign that moves the wrist away from the body.
            for (name, out) in [("l_shoulder_abduct", 1.0), ("r_shoulder_abduct", -1.0)] {
                let b = BapId::from_name(name).expect("shoulder BAP");
                let sign = abduct_sign(b, out);
                v[b.index() as usize] = sign * std::f64::consts::FRAC_PI_2 / 1e-5;
            }
        }
        v
    }
}

/// The sign of `b` that moves the wrist of its arm toward `out` (+1: +X, the body's left).
fn abduct_sign(b: BapId, out: f64) -> f64 {
    let skel = Skeleton::hanim();
    let wrist = if b.info().name.starts_with("l_") {
        "l_wrist"
    } else {
        "r_wrist"
    };
    let w = joint_index(wrist).expect("wrist");
    let p = forward_kinematics_with(&skel, |x| if x == b { 30_000.0 } else { 0.0 });
    let rest = skel.centre(w);
    if (p.position[w].x - rest.x) * out > 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// A calibration: scale and mounts.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// Avatar metres per user metre.
    pub scale: f64,
    /// Each role's mount; `None`: on the joint.
    pub mounts: [Option<Mount>; NUM_ROLES],
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration::identity()
    }
}

fn mean_pose(frames: &[TrackerFrame], role: Role) -> Option<(DVec3, DQuat)> {
    let ps: Vec<_> = frames.iter().filter_map(|f| f.get(role)).collect();
    if ps.is_empty() {
        return None;
    }
    let p = ps.iter().map(|x| x.position).sum::<DVec3>() / ps.len() as f64;
    // Quaternion mean: sum with signs aligned to the first, normalised (fine for small spreads).
    let q0 = ps[0].orientation;
    let q = ps
        .iter()
        .map(|x| {
            if x.orientation.dot(q0) < 0.0 {
                -x.orientation
            } else {
                x.orientation
            }
        })
        .fold(DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0), |a, b| a + b)
        .normalize();
    Some((p, q))
}

impl Calibration {
    /// Readings are the joints' own frames, at the avatar's size.
    pub fn identity() -> Calibration {
        Calibration {
            scale: 1.0,
            mounts: [None; NUM_ROLES],
        }
    }

    /// Scale from two bodies (the user's and the avatar's), sensors on the joints.
    pub fn from_bodies(
        user: &Skeleton,
        avatar: &Skeleton,
    ) -> Result<Calibration, CalibrationError> {
        let (hu, ha) = (user.height(), avatar.height());
        if !(hu > 0.1 && ha > 0.1) {
            return Err(CalibrationError::Scale(format!(
                "body heights {hu:.3} m and {ha:.3} m"
            )));
        }
        Ok(Calibration {
            scale: ha / hu,
            ..Calibration::identity()
        })
    }

    /// Calibrates from `frames` of the user holding `pose`, for the avatar `skel`. `scale`:
    /// avatar metres per user metre when known (e.g. from the user's BDP), else estimated.
    pub fn from_pose(
        skel: &Skeleton,
        pose: CalibrationPose,
        frames: &[TrackerFrame],
        scale: Option<f64>,
    ) -> Result<Calibration, CalibrationError> {
        if frames.is_empty() {
            return Err(CalibrationError::NoFrames);
        }
        let values = pose.values();
        let fk = forward_kinematics_with(skel, |b| values[b.index() as usize]);
        let joint = |r: Role| joint_index(r.joint_name()).expect("role joint");
        let scale = match scale {
            Some(s) if s.is_finite() && s > 0.0 => s,
            Some(s) => return Err(CalibrationError::Scale(format!("scale {s}"))),
            None => {
                let head = mean_pose(frames, Role::Head)
                    .ok_or_else(|| CalibrationError::Scale("no head tracker".into()))?
                    .0;
                let feet: Vec<DVec3> = [Role::LeftFoot, Role::RightFoot]
                    .iter()
                    .filter_map(|r| mean_pose(frames, *r).map(|p| p.0))
                    .collect();
                let ah = fk.position[joint(Role::Head)].y;
                let (user, avatar) = if feet.is_empty() {
                    (head.y, ah)
                } else {
                    let fy = feet.iter().map(|p| p.y).sum::<f64>() / feet.len() as f64;
                    let ay = (fk.position[joint(Role::LeftFoot)].y
                        + fk.position[joint(Role::RightFoot)].y)
                        / 2.0;
                    (head.y - fy, ah - ay)
                };
                if !(user > 0.1 && avatar > 0.1) {
                    return Err(CalibrationError::Scale(format!(
                        "head {user:.3} m above the feet or floor"
                    )));
                }
                avatar / user
            }
        };
        let mut mounts = [None; NUM_ROLES];
        for r in Role::ALL {
            if let Some((p, q)) = mean_pose(frames, r) {
                let jj = joint(r);
                let rj = DQuat::from_mat3(&fk.rotation[jj]).normalize();
                mounts[r.index()] = Some(Mount {
                    offset: rj.inverse() * (p * scale - fk.position[jj]),
                    rotation: (rj.inverse() * q).normalize(),
                });
            }
        }
        Ok(Calibration { scale, mounts })
    }

    /// The joint goals of one frame of readings.
    pub fn goals(&self, f: &TrackerFrame) -> Goals {
        let mut g: Goals = [None; NUM_ROLES];
        for r in f.roles() {
            let s = f.get(r).expect("seen");
            let m = self.mounts[r.index()].unwrap_or(Mount::IDENTITY);
            let rq = (s.orientation * m.rotation.inverse()).normalize();
            g[r.index()] = Some(JointGoal {
                position: s.position * self.scale - rq * m.offset,
                rotation: DMat3::from_quat(rq),
            });
        }
        g
    }
}
