//! The H-Anim default skeleton and a body's skeleton.
//!
//! Source: `spec/hanim_joints.csv` (H-Anim 200x LOA3, MPEG4_BODY §5): 94 joints with parent,
//! centre (metres; Y up, X the body's left, Z forward) and the BAPs that drive each joint. In the
//! default posture every joint frame is parallel to the world frame, so a joint's centre minus its
//! parent's is the bone in world coordinates.

use crate::hanim_table::HANIM_JOINTS;
use fba_core::BapId;
use glam::DVec3;

/// Number of joints of the H-Anim default skeleton.
pub const NUM_JOINTS: usize = 94;

/// One joint of the default skeleton.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDef {
    /// H-Anim name (`l_elbow`).
    pub name: &'static str,
    /// Index of the parent in [`HANIM_JOINTS`], `None` for `HumanoidRoot`.
    pub parent: Option<usize>,
    /// Centre in the default posture, metres.
    pub centre: [f64; 3],
    /// BAP indices acting on this joint, ascending.
    pub baps: &'static [u16],
}

/// A joint, by its index in the skeleton.
pub type JointId = usize;

/// The default skeleton.
pub fn default_joints() -> &'static [JointDef; NUM_JOINTS] {
    &HANIM_JOINTS
}

/// Index of the joint named `name`.
pub fn joint_index(name: &str) -> Option<JointId> {
    HANIM_JOINTS.iter().position(|j| j.name == name)
}

/// The joint a BAP acts on (`None` for extension BAPs).
pub fn joint_of(bap: BapId) -> Option<JointId> {
    let name = bap.info().joint;
    if name.is_empty() {
        None
    } else {
        joint_index(name)
    }
}

/// A body's skeleton: the default hierarchy with this body's joint centres (default posture).
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    centres: Vec<DVec3>,
}

impl Default for Skeleton {
    fn default() -> Self {
        Skeleton::hanim()
    }
}

impl Skeleton {
    /// The H-Anim default body.
    pub fn hanim() -> Skeleton {
        Skeleton {
            centres: HANIM_JOINTS
                .iter()
                .map(|j| DVec3::from_array(j.centre))
                .collect(),
        }
    }

    /// A skeleton with the given centres, one per joint of [`HANIM_JOINTS`].
    pub fn from_centres(centres: Vec<DVec3>) -> Option<Skeleton> {
        (centres.len() == NUM_JOINTS && centres.iter().all(|c| c.is_finite()))
            .then_some(Skeleton { centres })
    }

    /// Centre of joint `j` in the default posture.
    pub fn centre(&self, j: JointId) -> DVec3 {
        self.centres[j]
    }

    /// All centres.
    pub fn centres(&self) -> &[DVec3] {
        &self.centres
    }

    /// Sets a centre (used when building a body definition).
    pub fn set_centre(&mut self, j: JointId, c: DVec3) {
        self.centres[j] = c;
    }

    /// The bone from the parent's centre to joint `j`'s, in the default posture (zero for the root).
    pub fn bone(&self, j: JointId) -> DVec3 {
        match HANIM_JOINTS[j].parent {
            Some(p) => self.centres[j] - self.centres[p],
            None => DVec3::ZERO,
        }
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Always false: a skeleton has its 94 joints.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Height of the highest joint above the lowest in the default posture, metres.
    pub fn height(&self) -> f64 {
        let (lo, hi) = self
            .centres
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), c| {
                (lo.min(c.y), hi.max(c.y))
            });
        hi - lo
    }
}

/// Parent of joint `j`.
pub fn parent(j: JointId) -> Option<JointId> {
    HANIM_JOINTS[j].parent
}

/// Children of joint `j`, in file order.
pub fn children(j: JointId) -> impl Iterator<Item = JointId> {
    (0..NUM_JOINTS).filter(move |&c| HANIM_JOINTS[c].parent == Some(j))
}

/// True when `a` is `b` or an ancestor of `b`.
pub fn is_ancestor_or_self(a: JointId, b: JointId) -> bool {
    let mut j = Some(b);
    while let Some(x) = j {
        if x == a {
            return true;
        }
        j = HANIM_JOINTS[x].parent;
    }
    false
}
