//! Direct control (Capin & Thalmann §3.1): 6-DOF trackers on the body drive the avatar's joints
//! through full-body inverse kinematics.
//!
//! A Flock-of-Birds-style setup puts 4–6 sensors on the body (head, hands, pelvis, feet; a
//! headset and two controllers are the 3-sensor case). Readings come from a JSON-lines file
//! ([`tracker`]) or live as VMC-protocol OSC over UDP ([`vmc`]); [`calibrate`] maps them to
//! joint goals on the avatar's body; [`ik`] solves the BAPs; [`DirectControl`] ties the three
//! together frame by frame, holding a tracker through a short dropout. [`synth`] makes readings
//! from a captured motion and [`accuracy`] measures how well the motion comes back.
//!
//! With no pelvis and no foot tracker (the headset-and-controllers case) the legs can come from
//! [`legs`] ([`Legs::FromHead`], `fba track --legs from-head`): a strictly causal estimator (current and past
//! readings only, no look-ahead) that follows the head's travel, counts steps from its vertical
//! bob, tells the feet apart by the arm swing, plants the stance foot and swings the other to a
//! footfall predicted with the gait engine's step relation, then gives pelvis and ankle goals to
//! the IK as if trackers had measured them. The default, [`Legs::Standing`], keeps the IK's own
//! fallback (pelvis below the head, feet below the hips): on the shared clips the estimator
//! gains little with exact readings (9.03 → 8.98 cm mean joint error) and loses with 1 cm of
//! noise (9.34 → 9.71 cm), which breaks its step detector (BENCHMARKS.md, *Direct control*). Any pelvis or foot goal in a frame turns the
//! estimator off for that frame, so setups with those trackers are solved as before.
//!
//! ```
//! use fba_control::direct::{DirectControl, calibrate::Calibration, ik::IkOptions};
//! use fba_control::direct::tracker::{Role, TrackerFrame, TrackerPose};
//! use fba_body::skeleton::{Skeleton, joint_index};
//! use glam::{DMat3, DVec3};
//!
//! let body = Skeleton::hanim();
//! let mut ctl = DirectControl::new(body.clone(), Calibration::identity(), IkOptions::default());
//! // A head tracker 5 cm lower and 10 cm further forward than the default posture's head.
//! let head = body.centre(joint_index("skullbase").unwrap()) + DVec3::new(0.0, -0.05, 0.1);
//! let mut f = TrackerFrame::new(0.0);
//! f.set(Role::Head, Some(TrackerPose::new(head, DMat3::IDENTITY)));
//! let bap = ctl.step(&f);
//! assert!(bap.mask().count() > 30);
//! let reached = ctl.ik().positions()[joint_index("skullbase").unwrap()];
//! assert!((reached - head).length() < 1e-3);
//! ```

pub mod accuracy;
pub mod calibrate;
pub mod ik;
pub mod legs;
pub mod synth;
pub mod tracker;
pub mod vmc;

use calibrate::Calibration;
use fba_body::skeleton::Skeleton;
use fba_core::BapFrame;
use ik::{Goals, Ik, IkOptions, JointGoal};
use legs::{LegEstimator, LowerBody};
use tracker::{NUM_ROLES, Role, TrackerFrame};

/// How long a tracker that stopped reporting is held at its last goal before the solver treats
/// it as absent, seconds.
pub const DEFAULT_HOLD_S: f64 = 0.25;

/// What drives the legs when no pelvis or foot tracker does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Legs {
    /// In a frame with a head goal and no pelvis or foot goal (after holding),
    /// [`legs::LegEstimator`] walks the legs after the head; otherwise trackers drive them.
    FromHead,
    /// The default, the IK's own fallback: the pelvis hangs below the head, the feet stand
    /// below the hips.
    #[default]
    Standing,
}

/// Trackers → BAP frames, frame by frame.
#[derive(Clone, Debug)]
pub struct DirectControl {
    calibration: Calibration,
    ik: Ik,
    /// Roles used (others in the readings are ignored).
    roles: [bool; NUM_ROLES],
    last: [Option<(JointGoal, f64)>; NUM_ROLES],
    hold_s: f64,
    frames: u32,
    legs: Legs,
    estimator: LegEstimator,
    /// The estimator ran on the previous frame (else it restarts).
    estimating: bool,
    lower: Option<LowerBody>,
}

impl DirectControl {
    /// A controller for the avatar `skel`.
    pub fn new(skel: Skeleton, calibration: Calibration, opts: IkOptions) -> DirectControl {
        let estimator = LegEstimator::new(&skel, opts.ground_y);
        DirectControl {
            calibration,
            ik: Ik::new(skel, opts),
            roles: [true; NUM_ROLES],
            last: [None; NUM_ROLES],
            hold_s: DEFAULT_HOLD_S,
            frames: 0,
            legs: Legs::default(),
            estimator,
            estimating: false,
            lower: None,
        }
    }

    /// Chooses what drives untracked legs (default [`Legs::Standing`]).
    pub fn with_legs(mut self, legs: Legs) -> DirectControl {
        self.legs = legs;
        self
    }

    /// The lower body the estimator gave the last frame (`None` when trackers drove it or the
    /// estimator is off).
    pub fn lower_body(&self) -> Option<&LowerBody> {
        self.lower.as_ref()
    }

    /// Uses only these trackers.
    pub fn with_roles(mut self, roles: &[Role]) -> DirectControl {
        self.roles = [false; NUM_ROLES];
        for r in roles {
            self.roles[r.index()] = true;
        }
        self
    }

    /// Holds a lost tracker this long (seconds) before falling back.
    pub fn with_hold(mut self, seconds: f64) -> DirectControl {
        self.hold_s = seconds.max(0.0);
        self
    }

    /// The solver (its current pose).
    pub fn ik(&self) -> &Ik {
        &self.ik
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Replaces the calibration.
    pub fn set_calibration(&mut self, c: Calibration) {
        self.calibration = c;
    }

    /// Solves one frame of readings; returns the next BAP frame (numbered from 0).
    pub fn step(&mut self, f: &TrackerFrame) -> BapFrame {
        let fresh = self.calibration.goals(f);
        let mut goals: Goals = [None; NUM_ROLES];
        for r in Role::ALL {
            let i = r.index();
            if !self.roles[i] {
                continue;
            }
            if let Some(g) = fresh[i] {
                self.last[i] = Some((g, f.time));
                goals[i] = Some(g);
            } else if let Some((g, t)) = self.last[i] {
                if f.time - t <= self.hold_s {
                    goals[i] = Some(g);
                } else {
                    self.last[i] = None;
                }
            }
        }
        self.lower = None;
        let untracked = [Role::Pelvis, Role::LeftFoot, Role::RightFoot]
            .iter()
            .all(|r| goals[r.index()].is_none());
        match goals[Role::Head.index()] {
            Some(head) if self.legs == Legs::FromHead && untracked => {
                if !self.estimating {
                    self.estimator.reset();
                }
                let hands = [
                    goals[Role::LeftHand.index()],
                    goals[Role::RightHand.index()],
                ];
                let lb = self.estimator.update(f.time, &head, hands);
                goals[Role::Pelvis.index()] = Some(lb.pelvis);
                goals[Role::LeftFoot.index()] = Some(lb.feet[0]);
                goals[Role::RightFoot.index()] = Some(lb.feet[1]);
                self.lower = Some(lb);
                self.estimating = true;
            }
            _ => self.estimating = false,
        }
        self.ik.solve(&goals);
        let out = self.ik.frame(self.frames);
        self.frames = self.frames.saturating_add(1);
        out
    }
}
