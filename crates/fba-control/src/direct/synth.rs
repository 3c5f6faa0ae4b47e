//! Synthetic tracker readings: what sensors on a captured body would have read.
//!
//! To measure direct control offline, fba poses a motion (typically a BVH clip retargeted onto
//! the body its BDP defines, whose joints then sit exactly where the capture's do) and reads off
//! each tracked joint's frame through a sensor mount, optionally corrupted the ways real trackers
//! are: Gaussian noise on position and orientation, a mount that slipped after calibration,
//! latency, dropouts. All randomness comes from the seed. A calibration segment of the user
//! holding the calibration posture, read through the same (unslipped) mounts, comes first.

use super::calibrate::{CalibrationPose, Mount};
use super::ik::Values;
use super::tracker::{NUM_ROLES, Role, TrackerFrame, TrackerPose};
use fba_body::pose::forward_kinematics_with;
use fba_body::skeleton::{Skeleton, joint_index};
use glam::{DQuat, DVec3};

/// How to synthesise.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthOptions {
    /// The trackers worn.
    pub roles: Vec<Role>,
    /// Position noise, standard deviation per axis, metres.
    pub noise_m: f64,
    /// Orientation noise, standard deviation per axis of a small random turn, radians.
    pub noise_rad: f64,
    /// Sensors mounted off their joints ([`default_mount`]) rather than on them.
    pub offset_mounts: bool,
    /// After calibration every mount slips by this distance, metres, in a seeded direction.
    pub slip_m: f64,
    /// ... and turns by this angle, radians, about a seeded axis.
    pub slip_rad: f64,
    /// Readings arrive this many frames late (the reading of frame `i` is of frame `i − k`).
    pub latency_frames: usize,
    /// Expected dropouts per tracker per second.
    pub dropouts_per_s: f64,
    /// Length of each dropout, seconds.
    pub dropout_s: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Length of the calibration segment, seconds.
    pub calibration_s: f64,
    /// The posture held during calibration.
    pub calibration_pose: CalibrationPose,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            roles: SIX.to_vec(),
            noise_m: 0.0,
            noise_rad: 0.0,
            offset_mounts: true,
            slip_m: 0.0,
            slip_rad: 0.0,
            latency_frames: 0,
            dropouts_per_s: 0.0,
            dropout_s: 0.0,
            seed: 1,
            calibration_s: 1.0,
            calibration_pose: CalibrationPose::TPose,
        }
    }
}

/// The six trackers of a full-body setup.
pub const SIX: [Role; 6] = [
    Role::Head,
    Role::LeftHand,
    Role::RightHand,
    Role::Pelvis,
    Role::LeftFoot,
    Role::RightFoot,
];
/// Head and hands: a headset and two controllers.
pub const THREE: [Role; 3] = [Role::Head, Role::LeftHand, Role::RightHand];

/// A plausible place for each sensor on its segment (in the joint's frame, metres): a headset
/// in front of the eyes, controllers on the backs of the hands, a belt clip at the back of the
/// pelvis, straps on the insteps, bands above the elbows and knees and on the sternum. Each is
/// turned a little, as a strap sits.
pub fn default_mount(role: Role) -> Mount {
    let (o, axis, deg): (DVec3, DVec3, f64) = match role {
        Role::Head => (DVec3::new(0.0, 0.09, 0.11), DVec3::X, 12.0),
        Role::LeftHand => (DVec3::new(0.035, -0.05, 0.0), DVec3::Z, 80.0),
        Role::RightHand => (DVec3::new(-0.035, -0.05, 0.0), DVec3::Z, -80.0),
        Role::Pelvis => (DVec3::new(0.0, 0.08, -0.12), DVec3::Y, 180.0),
        Role::LeftFoot => (DVec3::new(0.0, 0.04, 0.07), DVec3::X, -30.0),
        Role::RightFoot => (DVec3::new(0.0, 0.04, 0.07), DVec3::X, -30.0),
        Role::LeftElbow => (DVec3::new(0.04, 0.05, 0.0), DVec3::Y, 20.0),
        Role::RightElbow => (DVec3::new(-0.04, 0.05, 0.0), DVec3::Y, -20.0),
        Role::LeftKnee => (DVec3::new(0.0, 0.06, 0.05), DVec3::X, 10.0),
        Role::RightKnee => (DVec3::new(0.0, 0.06, 0.05), DVec3::X, 10.0),
        Role::Chest => (DVec3::new(0.0, 0.0, 0.12), DVec3::Y, 5.0),
    };
    Mount {
        offset: o,
        rotation: DQuat::from_axis_angle(axis, deg.to_radians()),
    }
}

/// A small seeded generator (SplitMix64) with Gaussian draws: no dependency, reproducible.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// From a seed.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// A vector of three standard normals.
    pub fn normal3(&mut self) -> DVec3 {
        DVec3::new(self.normal(), self.normal(), self.normal())
    }

    /// A uniformly random unit vector.
    pub fn unit(&mut self) -> DVec3 {
        loop {
            let v = self.normal3();
            if v.length() > 1e-6 {
                return v.normalize();
            }
        }
    }
}

/// Synthesised readings.
#[derive(Clone, Debug)]
pub struct Synthesized {
    /// The calibration segment (times before 0).
    pub calibration: Vec<TrackerFrame>,
    /// One frame of readings per input frame, at `i / fps` seconds.
    pub frames: Vec<TrackerFrame>,
    /// The true mounts (before any slip).
    pub mounts: [Option<Mount>; NUM_ROLES],
}

#[allow(clippy::too_many_arguments)] // one reading: the body, the pose, the sensors and their corruption
fn read(
    skel: &Skeleton,
    values: &Values,
    roles: &[Role],
    mounts: &[Option<Mount>; NUM_ROLES],
    slip: &[Option<Mount>; NUM_ROLES],
    rng: &mut Rng,
    opts: &SynthOptions,
    time: f64,
) -> TrackerFrame {
    let fk = forward_kinematics_with(skel, |b| values[b.index() as usize]);
    let mut f = TrackerFrame::new(time);
    for &r in roles {
        let jj = joint_index(r.joint_name()).expect("role joint");
        let rj = glam::DQuat::from_mat3(&fk.rotation[jj]).normalize();
        let mut m = mounts[r.index()].unwrap_or(Mount::IDENTITY);
        if let Some(s) = slip[r.index()] {
            m.offset += s.offset;
            m.rotation = (s.rotation * m.rotation).normalize();
        }
        let mut p = fk.position[jj] + rj * m.offset;
        let mut q = (rj * m.rotation).normalize();
        if opts.noise_m > 0.0 {
            p += rng.normal3() * opts.noise_m;
        }
        if opts.noise_rad > 0.0 {
            let w = rng.normal3() * opts.noise_rad;
            q = (DQuat::from_scaled_axis(w) * q).normalize();
        }
        f.set(
            r,
            Some(TrackerPose {
                position: p,
                orientation: q,
            }),
        );
    }
    f
}

/// Synthesises readings of `frames` (BAP values per frame) posed on `skel` at `fps`.
pub fn synthesize(
    skel: &Skeleton,
    frames: &[Box<Values>],
    fps: f64,
    opts: &SynthOptions,
) -> Synthesized {
    let fps = if fps.is_finite() && fps > 0.0 {
        fps
    } else {
        30.0
    };
    let mut rng = Rng::new(opts.seed);
    let mut mounts = [None; NUM_ROLES];
    for &r in &opts.roles {
        mounts[r.index()] = Some(if opts.offset_mounts {
            default_mount(r)
        } else {
            Mount::IDENTITY
        });
    }
    let none = [None; NUM_ROLES];
    let nc = (opts.calibration_s.max(0.0) * fps).round() as usize;
    let pose = opts.calibration_pose.values();
    let calibration = (0..nc)
        .map(|i| {
            let t = (i as f64 - nc as f64) / fps;
            read(skel, &pose, &opts.roles, &mounts, &none, &mut rng, opts, t)
        })
        .collect();
    let mut slip = [None; NUM_ROLES];
    if opts.slip_m > 0.0 || opts.slip_rad > 0.0 {
        for &r in &opts.roles {
            slip[r.index()] = Some(Mount {
                offset: rng.unit() * opts.slip_m,
                rotation: DQuat::from_axis_angle(rng.unit(), opts.slip_rad),
            });
        }
    }
    // Dropouts: per tracker, a Poisson process of gaps.
    let mut gap_left = [0usize; NUM_ROLES];
    let p_start = 1.0 - (-opts.dropouts_per_s.max(0.0) / fps).exp();
    let gap_frames = (opts.dropout_s.max(0.0) * fps).round().max(1.0) as usize;
    let mut out = Vec::with_capacity(frames.len());
    for i in 0..frames.len() {
        let src = i.saturating_sub(opts.latency_frames);
        let mut f = read(
            skel,
            &frames[src],
            &opts.roles,
            &mounts,
            &slip,
            &mut rng,
            opts,
            i as f64 / fps,
        );
        if p_start > 0.0 {
            for &r in &opts.roles {
                if gap_left[r.index()] == 0 && rng.uniform() < p_start {
                    gap_left[r.index()] = gap_frames;
                }
                if gap_left[r.index()] > 0 {
                    gap_left[r.index()] -= 1;
                    f.set(r, None);
                }
            }
        }
        out.push(f);
    }
    Synthesized {
        calibration,
        frames: out,
        mounts,
    }
}
