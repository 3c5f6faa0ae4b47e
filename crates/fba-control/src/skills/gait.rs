//! Measurements of a walk, the same for the engine's output and for motion capture (so the two
//! can be compared): speed, step length, cadence, stance-foot slide per step and ground
//! penetration, from forward kinematics of the frames.
//!
//! Contact: a foot is in stance while its toe (`*_metatarsal`) is within
//! [`GaitOptions::contact_height`] of the ground; each maximal run of such frames (at least
//! three) is one stance. Slide: the horizontal path length of the toe during a stance. A step
//! joins two successive stances of opposite feet: its length is the distance between the toes
//! at mid-stance measured along the root's direction of travel (so the step width does not
//! count), its duration the time between the stances' first frames. The first and last
//! [`GaitOptions::trim`] stances (starting and stopping) are left out of speed, length and
//! cadence. Speed: the root's distance along its path (chords between successive stances of
//! the same foot) over the time.

use fba_body::pose::forward_kinematics;
use fba_body::skeleton::{Skeleton, joint_index};
use fba_core::BapFrame;
use glam::DVec3;

/// How to measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitOptions {
    /// Toe height above the ground that counts as contact, m.
    pub contact_height: f64,
    /// Stances left out at each end.
    pub trim: usize,
    /// The ground height, m; `None`: the lowest toe height of the clip.
    pub ground: Option<f64>,
}

impl Default for GaitOptions {
    fn default() -> Self {
        GaitOptions {
            contact_height: 0.02,
            trim: 1,
            ground: None,
        }
    }
}

/// What [`analyse`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitStats {
    /// Root speed over the retained steps, m/s.
    pub speed: f64,
    /// Mean step length, m.
    pub step_length: f64,
    /// Steps per minute.
    pub cadence: f64,
    /// Steps retained.
    pub steps: usize,
    /// Toe slide of every stance (all stances, trimmed or not), m.
    pub slides: Vec<f64>,
    /// Deepest foot point below the ground, m (0 when none).
    pub penetration: f64,
    /// Thigh height of the body: rest hip height above the rest lowest foot point, m.
    pub thigh_height: f64,
}

impl GaitStats {
    /// Mean slide per stance, m.
    pub fn mean_slide(&self) -> f64 {
        if self.slides.is_empty() {
            0.0
        } else {
            self.slides.iter().sum::<f64>() / self.slides.len() as f64
        }
    }

    /// Largest slide of a stance, m.
    pub fn max_slide(&self) -> f64 {
        self.slides.iter().copied().fold(0.0, f64::max)
    }
}

struct Stance {
    foot: usize,
    start: usize,
    mid_toe: DVec3,
}

fn horiz(v: DVec3) -> DVec3 {
    DVec3::new(v.x, 0.0, v.z)
}

/// Measures the walk in `frames` (every frame complete: hold absent BAPs first) on `skel`.
/// `None` when fewer than two steps remain after trimming.
pub fn analyse(
    skel: &Skeleton,
    frames: &[BapFrame],
    fps: f64,
    opts: &GaitOptions,
) -> Option<GaitStats> {
    let j = |n: &str| joint_index(n).unwrap_or(0);
    let toes = [j("l_metatarsal"), j("r_metatarsal")];
    let foot_points = [
        j("l_subtalar"),
        j("l_midtarsal"),
        j("l_metatarsal"),
        j("r_subtalar"),
        j("r_midtarsal"),
        j("r_metatarsal"),
    ];
    let hip_y = 0.5 * (skel.centre(j("l_hip")).y + skel.centre(j("r_hip")).y);
    let rest_low = foot_points
        .iter()
        .map(|&p| skel.centre(p).y)
        .fold(f64::MAX, f64::min);
    let poses: Vec<_> = frames.iter().map(|f| forward_kinematics(skel, f)).collect();
    if poses.len() < 3 || fps <= 0.0 {
        return None;
    }
    let ground = opts.ground.unwrap_or_else(|| {
        poses
            .iter()
            .flat_map(|p| toes.iter().map(move |&t| p.position[t].y))
            .fold(f64::MAX, f64::min)
    });
    let penetration = poses
        .iter()
        .flat_map(|p| foot_points.iter().map(move |&t| ground - p.position[t].y))
        .fold(0.0, f64::max);
    let mut stances = Vec::new();
    let mut slides = Vec::new();
    for (foot, &toe) in toes.iter().enumerate() {
        let contact: Vec<bool> = poses
            .iter()
            .map(|p| p.position[toe].y < ground + opts.contact_height)
            .collect();
        let mut i = 0;
        while i < contact.len() {
            if !contact[i] {
                i += 1;
                continue;
            }
            let start = i;
            while i < contact.len() && contact[i] {
                i += 1;
            }
            if i - start >= 3 {
                let slide: f64 = (start + 1..i)
                    .map(|k| horiz(poses[k].position[toe] - poses[k - 1].position[toe]).length())
                    .sum();
                slides.push(slide);
                stances.push(Stance {
                    foot,
                    start,
                    mid_toe: poses[(start + i - 1) / 2].position[toe],
                });
            }
        }
    }
    stances.sort_by_key(|s| s.start);
    if stances.len() < 2 * opts.trim + 3 {
        return None;
    }
    let kept = &stances[opts.trim..stances.len() - opts.trim];
    let (mut lengths, mut n_steps) = (Vec::new(), 0usize);
    for w in kept.windows(2) {
        if w[0].foot == w[1].foot {
            continue;
        }
        let travel = horiz(poses[w[1].start].position[0] - poses[w[0].start].position[0]);
        let dir = if travel.length() > 1e-6 {
            travel.normalize()
        } else {
            continue;
        };
        lengths.push(horiz(w[1].mid_toe - w[0].mid_toe).dot(dir));
        n_steps += 1;
    }
    if n_steps < 2 {
        return None;
    }
    let (first, last) = (kept[0].start, kept[kept.len() - 1].start);
    let secs = (last - first) as f64 / fps;
    // Distance along the path: chords between the root at successive stances of the same foot
    // (the same phase of the sway, so its zigzag does not count; a turn's arc barely differs).
    let mut dist = 0.0;
    let mut prev: [Option<usize>; 2] = [None, None];
    let mut per_foot = [0.0f64; 2];
    for st in kept {
        if let Some(p) = prev[st.foot] {
            per_foot[st.foot] += horiz(poses[st.start].position[0] - poses[p].position[0]).length();
        }
        prev[st.foot] = Some(st.start);
    }
    // Each foot's chords cover its own first-to-last span: distance over the sum of the spans.
    let mut spans = 0.0;
    for (f, chords) in per_foot.iter().enumerate() {
        let starts: Vec<usize> = kept
            .iter()
            .filter(|s| s.foot == f)
            .map(|s| s.start)
            .collect();
        if let (Some(a), Some(b)) = (starts.first(), starts.last()) {
            if b > a {
                dist += chords;
                spans += (b - a) as f64 / fps;
            }
        }
    }
    if spans <= 0.0 {
        return None;
    }
    let speed = dist / spans;
    Some(GaitStats {
        speed,
        step_length: lengths.iter().sum::<f64>() / lengths.len() as f64,
        cadence: 60.0 * (kept.len() - 1) as f64 / secs,
        steps: n_steps,
        slides,
        penetration,
        thigh_height: hip_y - rest_low,
    })
}
