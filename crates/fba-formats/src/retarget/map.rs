//! Which source joint drives which H-Anim joint.
//!
//! [`JointMap::auto`] recognises the rigs of `../shared/data/bvh` (Bandai Namco, ManipNet hands)
//! and common ones (CMU/ASF names, Mixamo `mixamorig:` names, generic `LeftUpLeg`-style names) by
//! the tables of [`super::names`]. The joints between the hips and the head are spread over the
//! H-Anim vertebrae by their count. A map file (`--map FILE`) overrides entries: one
//! `SOURCE HANIM` pair per line, `SOURCE -` to leave a joint unmapped, `#` comments.
//!
//! The rule for what does not map (reported, never silent): a source joint without an H-Anim
//! counterpart adds its motion to the nearest mapped joint above it only through positions —
//! fba reproduces the mapped joints' positions, and reports how far the unmapped ones end up
//! from where the source has them. An H-Anim joint the source lacks keeps the default posture
//! (between two mapped joints it lies on the segment joining them).

use super::RetargetError;
use super::names::{self, HAND_ONLY, HEAD, HIPS, LIMBS, Side, normalise};
use crate::bvh::Bvh;
use fba_body::skeleton::{self, is_ancestor_or_self, joint_index};

/// Source joint index → H-Anim joint index, for the mapped joints.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct JointMap {
    /// `(source joint, H-Anim joint)` pairs, in source order.
    pub pairs: Vec<(usize, usize)>,
    /// What recognised the rig (for reports).
    pub rig: String,
}

impl JointMap {
    /// The H-Anim joint of source joint `s`.
    pub fn hanim_of(&self, s: usize) -> Option<usize> {
        self.pairs.iter().find(|p| p.0 == s).map(|p| p.1)
    }

    /// The source joint of H-Anim joint `h`.
    pub fn source_of(&self, h: usize) -> Option<usize> {
        self.pairs.iter().find(|p| p.1 == h).map(|p| p.0)
    }

    /// Recognises the rig by its joint names. `side` says which hand a side-less hand rig is.
    pub fn auto(bvh: &Bvh, side: Side) -> Result<JointMap, RetargetError> {
        let norm: Vec<String> = bvh.joints.iter().map(|j| normalise(&j.name)).collect();
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        let put = |s: usize, h: &str, pairs: &mut Vec<(usize, usize)>| {
            if let Some(h) = joint_index(h)
                && !pairs.iter().any(|p| p.0 == s || p.1 == h)
            {
                pairs.push((s, h));
            }
        };
        let mut rig = "generic names";
        // Limbs and fingers that name their side.
        for (s, n) in norm.iter().enumerate() {
            for (h, left, right) in LIMBS {
                if left.contains(&n.as_str()) {
                    put(s, &format!("l_{h}"), &mut pairs);
                } else if right.contains(&n.as_str()) {
                    put(s, &format!("r_{h}"), &mut pairs);
                }
            }
            for (side_word, prefix) in [
                ("lefthand", "l_"),
                ("righthand", "r_"),
                ("lhand", "l_"),
                ("rhand", "r_"),
            ] {
                if let Some(rest) = n.strip_prefix(side_word) {
                    for (h, alts) in names::FINGERS {
                        if alts.contains(&rest) {
                            put(s, &format!("{prefix}{h}"), &mut pairs);
                        }
                    }
                }
            }
            if n == "lthumb" {
                put(s, "l_thumb1", &mut pairs);
            } else if n == "rthumb" {
                put(s, "r_thumb1", &mut pairs);
            }
        }
        if norm.iter().any(|n| n == "upperarml" || n == "upperlegr") {
            rig = "Bandai Namco names";
        } else if bvh.joints.iter().any(|j| j.name.starts_with("mixamorig")) {
            rig = "Mixamo names";
        } else if norm
            .iter()
            .any(|n| n == "lhumerus" || n == "lhipjoint" || n == "lfemur")
        {
            rig = "CMU/ASF names";
        }
        // Side-less hand rigs.
        let prefix = match side {
            Side::Left => "l_",
            Side::Right => "r_",
        };
        if norm.iter().any(|n| n == "wrist") && norm.iter().any(|n| n == "indexmcp") {
            rig = "ManipNet hand names";
            for (s, n) in norm.iter().enumerate() {
                if let Some((_, h)) = HAND_ONLY.iter().find(|(k, _)| k == n) {
                    put(s, &format!("{prefix}{h}"), &mut pairs);
                }
            }
        }
        // Hips, head, and the spine and neck between them.
        let hips = HIPS.iter().find_map(|h| norm.iter().position(|n| n == h));
        let head = HEAD.iter().find_map(|h| norm.iter().position(|n| n == h));
        if let Some(h) = hips {
            put(h, "HumanoidRoot", &mut pairs);
        }
        if let Some(hd) = head {
            put(hd, "skullbase", &mut pairs);
            if let Some(hp) = hips {
                let mut chain = Vec::new();
                let mut j = bvh.joints[hd].parent;
                while let Some(x) = j {
                    if x == hp {
                        break;
                    }
                    chain.push(x);
                    j = bvh.joints[x].parent;
                }
                if j == Some(hp) {
                    chain.reverse();
                    let (neck, spine): (Vec<usize>, Vec<usize>) =
                        chain.into_iter().partition(|&x| norm[x].contains("neck"));
                    for (&s, h) in spine.iter().zip(names::spine_targets(spine.len())) {
                        put(s, h, &mut pairs);
                    }
                    for (&s, h) in neck.iter().zip(names::neck_targets(neck.len())) {
                        put(s, h, &mut pairs);
                    }
                }
            }
        }
        pairs.sort();
        let map = JointMap {
            pairs,
            rig: rig.to_string(),
        };
        if map.pairs.is_empty() {
            return Err(RetargetError::NoJointMaps(
                bvh.joints
                    .iter()
                    .map(|j| j.name.clone())
                    .take(8)
                    .collect::<Vec<_>>()
                    .join(", "),
            ));
        }
        map.check(bvh)?;
        Ok(map)
    }

    /// Applies a map file: `SOURCE HANIM` per line overrides, `SOURCE -` unmaps, `#` comments.
    pub fn apply_file(&mut self, bvh: &Bvh, text: &str) -> Result<(), RetargetError> {
        for (i, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split_whitespace().collect();
            let bad = |msg: String| RetargetError::MapFile {
                line: i + 1,
                message: msg,
            };
            if f.len() != 2 {
                return Err(bad(format!(
                    "expected `SOURCE HANIM` or `SOURCE -`, found {line:?}"
                )));
            }
            let s = bvh
                .joint_index(f[0])
                .ok_or_else(|| bad(format!("the BVH has no joint {:?}", f[0])))?;
            self.pairs.retain(|p| p.0 != s);
            if f[1] != "-" {
                let h = joint_index(f[1]).ok_or_else(|| {
                    bad(format!(
                        "{:?} is not an H-Anim joint name (e.g. l_knee, vt6, HumanoidRoot)",
                        f[1]
                    ))
                })?;
                self.pairs.retain(|p| p.1 != h);
                self.pairs.push((s, h));
            }
        }
        self.pairs.sort();
        self.rig = format!("{} with a map file", self.rig);
        if self.pairs.is_empty() {
            return Err(RetargetError::NoJointMaps(
                "the map file unmapped every joint".into(),
            ));
        }
        self.check(bvh)
    }

    /// The nearest mapped source ancestor of source joint `s`.
    pub fn mapped_parent(&self, bvh: &Bvh, s: usize) -> Option<usize> {
        let mut j = bvh.joints[s].parent;
        while let Some(x) = j {
            if self.hanim_of(x).is_some() {
                return Some(x);
            }
            j = bvh.joints[x].parent;
        }
        None
    }

    /// The mapped tree must be the same in both skeletons: the nearest mapped ancestor of every
    /// mapped joint maps to an H-Anim ancestor of its H-Anim joint, and only one mapped joint has
    /// no mapped ancestor.
    fn check(&self, bvh: &Bvh) -> Result<(), RetargetError> {
        let mut tops = Vec::new();
        for &(s, h) in &self.pairs {
            match self.mapped_parent(bvh, s) {
                Some(a) => {
                    let ha = self.hanim_of(a).expect("mapped");
                    if !is_ancestor_or_self(ha, h) || ha == h {
                        return Err(RetargetError::Hierarchy(format!(
                            "{} ({}) is below {} ({}) in the BVH, but {} is not below {} in H-Anim",
                            bvh.joints[s].name,
                            skeleton::default_joints()[h].name,
                            bvh.joints[a].name,
                            skeleton::default_joints()[ha].name,
                            skeleton::default_joints()[h].name,
                            skeleton::default_joints()[ha].name
                        )));
                    }
                }
                None => tops.push(s),
            }
        }
        if tops.len() > 1 {
            return Err(RetargetError::Hierarchy(format!(
                "mapped joints {} have no mapped joint above them: map a common ancestor",
                tops.iter()
                    .map(|&s| bvh.joints[s].name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        Ok(())
    }
}
