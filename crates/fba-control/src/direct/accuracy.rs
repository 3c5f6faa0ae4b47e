//! How close a reconstruction is to the motion it came from: joint position and angle errors.
//!
//! The figures of the direct-control benchmark (BENCHMARKS.md "Direct control"): both motions
//! are posed on the same body with forward kinematics and compared joint by joint in world
//! space (trackers give world positions, so a root error counts): the distance between the two
//! centres, in cm (mean and 95th percentile over every frame and joint), and the angle of the
//! turn between the two world rotations of each joint, in degrees (mean).

use super::ik::Values;
use fba_body::pose::forward_kinematics_with;
use fba_body::skeleton::{JointId, Skeleton};

/// Accumulated errors.
#[derive(Clone, Debug, Default)]
pub struct Accuracy {
    pos_cm: Vec<f64>,
    angle_deg_sum: f64,
    angles: usize,
}

/// A summary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AccuracyStats {
    /// Mean joint position error, cm.
    pub mean_cm: f64,
    /// 95th percentile of the joint position errors, cm.
    pub p95_cm: f64,
    /// Mean joint angle error, degrees.
    pub mean_deg: f64,
    /// Number of joint positions compared.
    pub samples: usize,
}

impl Accuracy {
    /// An empty accumulator.
    pub fn new() -> Accuracy {
        Accuracy::default()
    }

    /// Compares one frame at `joints`.
    pub fn add(&mut self, skel: &Skeleton, reference: &Values, got: &Values, joints: &[JointId]) {
        let a = forward_kinematics_with(skel, |b| reference[b.index() as usize]);
        let b = forward_kinematics_with(skel, |b| got[b.index() as usize]);
        for &j in joints {
            self.pos_cm
                .push((a.position[j] - b.position[j]).length() * 100.0);
            let d = a.rotation[j].transpose() * b.rotation[j];
            let c = ((d.x_axis.x + d.y_axis.y + d.z_axis.z - 1.0) / 2.0).clamp(-1.0, 1.0);
            self.angle_deg_sum += c.acos().to_degrees();
            self.angles += 1;
        }
    }

    /// Merges another accumulator.
    pub fn merge(&mut self, o: &Accuracy) {
        self.pos_cm.extend_from_slice(&o.pos_cm);
        self.angle_deg_sum += o.angle_deg_sum;
        self.angles += o.angles;
    }

    /// The summary.
    pub fn stats(&self) -> AccuracyStats {
        let n = self.pos_cm.len();
        if n == 0 {
            return AccuracyStats::default();
        }
        let mut v = self.pos_cm.clone();
        let k = ((n as f64 * 0.95).ceil() as usize).clamp(1, n) - 1;
        let (_, p95, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
        AccuracyStats {
            mean_cm: self.pos_cm.iter().sum::<f64>() / n as f64,
            p95_cm: *p95,
            mean_deg: self.angle_deg_sum / self.angles.max(1) as f64,
            samples: n,
        }
    }
}

/// The result of [`reconstruct`].
#[derive(Clone, Debug)]
pub struct Reconstruction {
    /// The BAP frames the controller emitted, one per input frame.
    pub frames: Vec<fba_core::BapFrame>,
    /// Their unquantised values.
    pub values: Vec<Box<Values>>,
    /// Errors against the source.
    pub accuracy: Accuracy,
}

/// Synthesises readings of `source` (values per frame on `skel`) with `synth`, calibrates on
/// the synthetic calibration segment (the body known: scale 1), drives a [`super::DirectControl`]
/// with the trackers of `synth.roles` and compares every frame at `joints`.
pub fn reconstruct(
    skel: &Skeleton,
    source: &[Box<Values>],
    fps: f64,
    joints: &[JointId],
    synth: &super::synth::SynthOptions,
    ik: super::ik::IkOptions,
) -> Reconstruction {
    reconstruct_with(skel, source, fps, joints, synth, ik, super::Legs::default())
}

/// [`reconstruct`] with the untracked legs driven as `legs` says.
pub fn reconstruct_with(
    skel: &Skeleton,
    source: &[Box<Values>],
    fps: f64,
    joints: &[JointId],
    synth: &super::synth::SynthOptions,
    ik: super::ik::IkOptions,
    legs: super::Legs,
) -> Reconstruction {
    let s = super::synth::synthesize(skel, source, fps, synth);
    let cal = if s.calibration.is_empty() {
        super::calibrate::Calibration::identity()
    } else {
        super::calibrate::Calibration::from_pose(
            skel,
            synth.calibration_pose,
            &s.calibration,
            Some(1.0),
        )
        .unwrap_or_default()
    };
    let mut ctl = super::DirectControl::new(skel.clone(), cal, ik)
        .with_roles(&synth.roles)
        .with_legs(legs);
    let mut acc = Accuracy::new();
    let mut frames = Vec::with_capacity(source.len());
    let mut values = Vec::with_capacity(source.len());
    for (f, src) in s.frames.iter().zip(source) {
        frames.push(ctl.step(f));
        let v = Box::new(*ctl.ik().values());
        acc.add(skel, src, &v, joints);
        values.push(v);
    }
    Reconstruction {
        frames,
        values,
        accuracy: acc,
    }
}

/// Values of BAP frames (absent BAPs hold their last value, as in the stream).
pub fn frame_values(frames: &[fba_core::BapFrame]) -> Vec<Box<Values>> {
    let mut cur = Box::new([0.0; fba_core::NUM_BAPS + 1]);
    frames
        .iter()
        .map(|f| {
            for (id, v) in f.iter() {
                cur[id.index() as usize] = v as f64;
            }
            cur.clone()
        })
        .collect()
}
