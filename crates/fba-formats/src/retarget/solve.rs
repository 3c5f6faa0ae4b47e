//! The retargeting solver: body definition from the source skeleton, BAP values per frame, and
//! the way back to BVH. See the [module docs](super).

use super::{JointMap, RetargetError, Side};
use crate::bvh::{self, Bvh, Channel, Joint};
use fba_body::axes::{Motion, motion};
use fba_body::bdp::Bdp;
use fba_body::linalg::solve_dense;
use fba_body::pose::{RAD_PER_UNIT, local_rotation_with};
use fba_body::skeleton::{self, NUM_JOINTS, Skeleton, default_joints};
use fba_core::{BapFrame, BapId, NUM_BAPS};
use glam::{DMat3, DVec3};

/// How to retarget.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RetargetOptions {
    /// Metres per BVH unit; `None`: guessed (see [`RetargetReport::scale`]).
    pub scale: Option<f64>,
    /// Which hand a side-less hand rig is.
    pub side: Side,
    /// A map file's text, applied over the automatic map.
    pub map_file: Option<String>,
}

/// What the retargeting did and how exact it is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RetargetReport {
    /// What recognised the rig.
    pub rig: String,
    /// `(source joint, H-Anim joint)` for every mapped joint.
    pub mapped: Vec<(String, String)>,
    /// Source joints without an H-Anim counterpart.
    pub unmapped_source: Vec<String>,
    /// Number of H-Anim joints the source lacks (they keep the default posture).
    pub hanim_without_source: usize,
    /// Metres per BVH unit used, and whether it was guessed.
    pub scale: f64,
    /// True when [`Self::scale`] was guessed from the skeleton's size.
    pub scale_guessed: bool,
    /// Largest distance between a mapped joint and its source, over all frames (unquantised
    /// values, world space), cm.
    pub max_position_error_cm: f64,
    /// The joint where that happened.
    pub worst_joint: String,
    /// Largest change of a mapped bone's length over the clip (stretching source data), cm.
    pub max_stretch_cm: f64,
}

/// A retargeted motion.
#[derive(Clone, Debug)]
pub struct Retargeted {
    /// The body built from the source skeleton.
    pub bdp: Bdp,
    /// Its skeleton.
    pub skeleton: Skeleton,
    /// BAP frames (integers: 1e-5 rad, mm), every solved BAP set.
    pub frames: Vec<BapFrame>,
    /// The unquantised values, per frame, indexed by BAP index (0 unused).
    pub values: Vec<Box<[f64; NUM_BAPS + 1]>>,
    /// Frames per second.
    pub fps: f64,
    /// Report.
    pub report: RetargetReport,
}

type Values = [f64; NUM_BAPS + 1];

fn mat(m: &bvh::fk::Mat3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(m[0][0], m[1][0], m[2][0]),
        DVec3::new(m[0][1], m[1][1], m[2][1]),
        DVec3::new(m[0][2], m[1][2], m[2][2]),
    )
}

fn rot_baps(j: usize) -> Vec<BapId> {
    default_joints()[j]
        .baps
        .iter()
        .map(|&b| BapId::new(b).expect("valid"))
        .filter(|b| matches!(motion(*b), Motion::Rotation(_)))
        .collect()
}

fn axis_of(b: BapId) -> DVec3 {
    match motion(b) {
        Motion::Rotation(a) => a,
        _ => DVec3::ZERO,
    }
}

/// Angles (radians) about `axes`, in order, whose product is closest to `target`, starting
/// from `init`.
fn fit_rotation(axes: &[DVec3], target: DMat3, init: &[f64]) -> Vec<f64> {
    let n = axes.len();
    if n == 0 {
        return Vec::new();
    }
    let compose = |th: &[f64]| {
        axes.iter().zip(th).fold(DMat3::IDENTITY, |m, (a, t)| {
            m * DMat3::from_axis_angle(*a, *t)
        })
    };
    let cost = |th: &[f64]| {
        let d = compose(th) - target;
        d.x_axis.length_squared() + d.y_axis.length_squared() + d.z_axis.length_squared()
    };
    let gn = |start: Vec<f64>| -> Vec<f64> {
        let mut th = start;
        let mut mu = 1e-6;
        let mut c = cost(&th);
        for _ in 0..60 {
            // Jacobian of the 9 entries.
            let mut jac = vec![[0.0; 9]; n];
            for (i, col) in jac.iter_mut().enumerate() {
                let mut m = DMat3::IDENTITY;
                for (k, (a, t)) in axes.iter().zip(&th).enumerate() {
                    let r = DMat3::from_axis_angle(*a, *t);
                    m = if k == i {
                        let skew = DMat3::from_cols(
                            a.cross(DVec3::X),
                            a.cross(DVec3::Y),
                            a.cross(DVec3::Z),
                        );
                        m * skew * r
                    } else {
                        m * r
                    };
                }
                *col = m.to_cols_array();
            }
            let res: [f64; 9] = (compose(&th) - target).to_cols_array();
            let mut ata = vec![0.0; n * n];
            let mut atb = vec![0.0; n];
            for i in 0..n {
                for k in 0..n {
                    ata[i * n + k] = (0..9).map(|e| jac[i][e] * jac[k][e]).sum();
                }
                ata[i * n + i] += mu;
                atb[i] = -(0..9).map(|e| jac[i][e] * res[e]).sum::<f64>();
            }
            let Some(d) = solve_dense(ata, atb, n) else {
                break;
            };
            let cand: Vec<f64> = th.iter().zip(&d).map(|(t, d)| t + d).collect();
            let cc = cost(&cand);
            if cc < c {
                th = cand;
                let done = c - cc < 1e-30;
                c = cc;
                mu = (mu / 4.0).max(1e-15);
                if done || c < 1e-28 {
                    break;
                }
            } else {
                mu *= 8.0;
                if mu > 1e6 {
                    break;
                }
            }
        }
        th
    };
    let mut best = gn(init.to_vec());
    if n == 3 && cost(&best) > 1e-20 {
        let h = std::f64::consts::FRAC_PI_2;
        for a in [-h, 0.0, h] {
            for b in [-h * 0.9, 0.0, h * 0.9] {
                for c in [-h, 0.0, h, 2.0 * h] {
                    let t = gn(vec![a, b, c]);
                    if cost(&t) < cost(&best) {
                        best = t;
                    }
                }
            }
        }
    }
    best
}

/// Kabsch: the rotation `C` minimising Σ w·|C·u − v|² for unit vectors.
fn kabsch(pairs: &[(DVec3, DVec3, f64)]) -> DMat3 {
    match pairs {
        [] => DMat3::IDENTITY,
        [(u, v, _)] => shortest_turn(*u, *v),
        _ => {
            // Maximise tr(Cᵀ H) with H = Σ w v uᵀ, by polar decomposition through iteration.
            let mut h = DMat3::ZERO;
            for (u, v, w) in pairs {
                h += DMat3::from_cols(*v * u.x, *v * u.y, *v * u.z) * *w;
            }
            // Start from the shortest turn of the heaviest pair, then refine with Newton's polar
            // iteration on H (converges to the orthogonal factor).
            let mut c = h;
            if c.determinant().abs() < 1e-12 {
                let (u, v, _) = pairs
                    .iter()
                    .max_by(|a, b| a.2.total_cmp(&b.2))
                    .expect("non-empty");
                let base = shortest_turn(*u, *v);
                // Rank-deficient (collinear directions): the shortest turn is as good as any.
                return base;
            }
            for _ in 0..100 {
                let next = (c + c.inverse().transpose()) * 0.5;
                if (next - c)
                    .to_cols_array()
                    .iter()
                    .map(|x| x.abs())
                    .fold(0.0, f64::max)
                    < 1e-15
                {
                    c = next;
                    break;
                }
                c = next;
            }
            if c.determinant() < 0.0 {
                // A reflection is not a rotation: fall back to the heaviest pair.
                let (u, v, _) = pairs
                    .iter()
                    .max_by(|a, b| a.2.total_cmp(&b.2))
                    .expect("non-empty");
                return shortest_turn(*u, *v);
            }
            c
        }
    }
}

/// For a joint whose mapped children include a left/right pair (the pelvis with its hips, the
/// chest with its clavicles), the frame that puts the unpaired child (the spine, the neck) — or
/// the pair's middle — exactly on the source's direction and turns the left–right axis about it
/// onto the source's. A plain least-squares fit can mirror left and right when a rig's rest pose
/// puts the pair at other angles than H-Anim does (the Bandai Namco chest).
fn symmetric_frame(kids: &[usize], pairs: &[(DVec3, DVec3, f64)]) -> Option<DMat3> {
    let names: Vec<&str> = kids.iter().map(|&k| default_joints()[k].name).collect();
    let (l, r) = names.iter().enumerate().find_map(|(i, n)| {
        let rest = n.strip_prefix("l_")?;
        let j = names
            .iter()
            .position(|m| m.strip_prefix("r_") == Some(rest))?;
        Some((i, j))
    })?;
    let unpaired: Vec<usize> = (0..kids.len())
        .filter(|&i| !names[i].starts_with("l_") && !names[i].starts_with("r_"))
        .collect();
    let (up, vp) = match unpaired.as_slice() {
        [k] => (pairs[*k].0, pairs[*k].1),
        _ => (
            (pairs[l].0 + pairs[r].0).normalize_or_zero(),
            (pairs[l].1 + pairs[r].1).normalize_or_zero(),
        ),
    };
    if up.length() < 0.5 || vp.length() < 0.5 {
        return None;
    }
    let c1 = shortest_turn(up, vp);
    let flat = |x: DVec3| (x - vp * x.dot(vp)).normalize_or_zero();
    let a = flat(c1 * (pairs[l].0 - pairs[r].0));
    let b = flat(pairs[l].1 - pairs[r].1);
    if a.length() < 0.5 || b.length() < 0.5 {
        return Some(c1);
    }
    let angle = a.cross(b).dot(vp).atan2(a.dot(b));
    Some(DMat3::from_axis_angle(vp, angle) * c1)
}

fn shortest_turn(u: DVec3, v: DVec3) -> DMat3 {
    let (u, v) = (u.normalize_or_zero(), v.normalize_or_zero());
    let axis = u.cross(v);
    let s = axis.length();
    let c = u.dot(v);
    if s < 1e-12 {
        if c > 0.0 {
            return DMat3::IDENTITY;
        }
        let perp = if u.x.abs() < 0.9 {
            u.cross(DVec3::X)
        } else {
            u.cross(DVec3::Y)
        }
        .normalize();
        return DMat3::from_axis_angle(perp, std::f64::consts::PI);
    }
    DMat3::from_axis_angle(axis / s, s.atan2(c))
}

/// Per-chain solving plan (fixed for the clip).
struct Chain {
    /// Unknown BAPs.
    unknowns: Vec<BapId>,
    /// Mapped joints whose positions are targets.
    targets: Vec<usize>,
    /// Joints to evaluate, parents first.
    eval: Vec<usize>,
}

fn path_down(from: usize, to: usize) -> Vec<usize> {
    // Joints strictly below `from` down to `to` inclusive.
    let mut p = Vec::new();
    let mut j = Some(to);
    while let Some(x) = j {
        if x == from {
            break;
        }
        p.push(x);
        j = skeleton::parent(x);
    }
    p.reverse();
    p
}

/// Retargets a BVH clip onto H-Anim.
pub fn bvh_to_bap(src: &Bvh, opts: &RetargetOptions) -> Result<Retargeted, RetargetError> {
    let map = match &opts.map_file {
        None => JointMap::auto(src, opts.side)?,
        Some(text) => {
            // A map file may map a rig fba does not recognise at all.
            let mut m = JointMap::auto(src, opts.side).unwrap_or_default();
            m.apply_file(src, text)?;
            m
        }
    };
    let nf = src.num_frames();
    if nf == 0 {
        return Err(RetargetError::Motion("the BVH has no frames".into()));
    }
    let defaults = Skeleton::hanim();
    let hsrc: Vec<Option<usize>> = (0..NUM_JOINTS).map(|h| map.source_of(h)).collect();
    let mapped = |h: usize| hsrc[h].is_some();
    // Nearest mapped H-Anim ancestor; must match the BVH's tree.
    let mapped_parent_h = |h: usize| {
        let mut j = skeleton::parent(h);
        while let Some(x) = j {
            if mapped(x) {
                return Some(x);
            }
            j = skeleton::parent(x);
        }
        None
    };
    for &(s, h) in &map.pairs {
        let a = map.mapped_parent(src, s).and_then(|a| map.hanim_of(a));
        if a != mapped_parent_h(h) {
            return Err(RetargetError::Hierarchy(format!(
                "{} maps to {}, whose nearest mapped H-Anim ancestor is {}, but its nearest mapped BVH ancestor maps to {}",
                src.joints[s].name,
                default_joints()[h].name,
                mapped_parent_h(h)
                    .map(|x| default_joints()[x].name)
                    .unwrap_or("nothing"),
                a.map(|x| default_joints()[x].name).unwrap_or("nothing")
            )));
        }
    }
    let world0 = bvh::world_transforms(src, 0);
    // Local rest vectors from each mapped joint's mapped parent, in the parent's source frame.
    let local_vec = |w: &[bvh::fk::Transform], a: usize, b: usize| {
        let (ta, tb) = (&w[a], &w[b]);
        let d = DVec3::from_array(tb.translation) - DVec3::from_array(ta.translation);
        mat(&ta.rotation).transpose() * d
    };
    let mut o: Vec<DVec3> = vec![DVec3::ZERO; NUM_JOINTS];
    for &(s, h) in &map.pairs {
        if let Some(a) = map.mapped_parent(src, s) {
            o[h] = local_vec(&world0, a, s);
        }
    }
    // Scale: the skeleton's size against H-Anim's, snapped to a common unit when close.
    let (mut lh, mut ls) = (0.0, 0.0);
    for &(_, h) in &map.pairs {
        if let Some(a) = mapped_parent_h(h) {
            lh += (defaults.centre(h) - defaults.centre(a)).length();
            ls += o[h].length();
        }
    }
    let (scale, guessed) = match opts.scale {
        Some(s) => (s, false),
        None => {
            let fit = if ls > 0.0 { lh / ls } else { 1.0 };
            let snapped = [1.0, 0.1, 0.01, 0.001, 0.0254]
                .into_iter()
                .find(|u| (fit / u - 1.0).abs() < 0.35);
            (snapped.unwrap_or(fit), true)
        }
    };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(RetargetError::Motion(format!(
            "scale {scale} is not a positive number"
        )));
    }
    // C per mapped joint: H-Anim default directions of its mapped children onto the source's.
    let mut c: Vec<DMat3> = vec![DMat3::IDENTITY; NUM_JOINTS];
    // H-Anim world rotation of each mapped joint in the first frame.
    let mut w0r: Vec<DMat3> = vec![DMat3::IDENTITY; NUM_JOINTS];
    for h in 0..NUM_JOINTS {
        if !mapped(h) {
            continue;
        }
        let kids: Vec<usize> = (0..NUM_JOINTS)
            .filter(|&k| mapped(k) && mapped_parent_h(k) == Some(h) && o[k].length() > 1e-9)
            .collect();
        let pairs: Vec<(DVec3, DVec3, f64)> = kids
            .iter()
            .map(|&k| {
                (
                    (defaults.centre(k) - defaults.centre(h)).normalize_or_zero(),
                    o[k].normalize(),
                    o[k].length(),
                )
            })
            .collect();
        // A joint with two BAPs aims its bone by turning it about its inner axis (the
        // last BAP, applied first) and then the outer one: every direction is reachable only when
        // the bone is perpendicular to the inner axis. When the H-Anim bone is within about 11°
        // of that (the clavicles), lay it exactly perpendicular, so that motions at
        // the edge of the range (a clavicle pushed straight forward) stay exact.
        let baps = rot_baps(h);
        let mut pairs = pairs;
        if baps.len() == 2 && pairs.len() == 1 {
            let inner = axis_of(*baps.last().expect("non-empty"));
            let u = pairs[0].0;
            if u.dot(inner).abs() < 0.2 {
                pairs[0].0 = (u - inner * u.dot(inner)).normalize();
            }
        }
        c[h] = if pairs.is_empty() {
            mapped_parent_h(h).map(|p| c[p]).unwrap_or(DMat3::IDENTITY)
        } else if let Some(c_sym) = symmetric_frame(&kids, &pairs) {
            c_sym
        } else if let [(u, v, _)] = pairs.as_slice() {
            // One child: the bone fixes two degrees of the frame, not the twist about the bone,
            // and a rig's rest pose says little about it (the Bandai Namco legs point up at rest
            // and are flipped by the motion). Take the twist from the first frame instead: there
            // the joint turns the H-Anim bone onto the source's by the shortest turn from its
            // parent's frame, so a standing start has untwisted limbs.
            let wp = mapped_parent_h(h)
                .map(|p| w0r[p])
                .unwrap_or(DMat3::IDENTITY);
            let q = mat(&world0[hsrc[h].expect("mapped")].rotation);
            let d = (q * *v).normalize_or_zero();
            let local = shortest_turn(*u, wp.transpose() * d);
            q.transpose() * wp * local
        } else {
            kabsch(&pairs)
        };
        w0r[h] = mat(&world0[hsrc[h].expect("mapped")].rotation) * c[h];
    }
    // The body: mapped joints at the source geometry turned into the H-Anim posture, joints
    // between them on the segments, the rest at default offsets.
    let mut skel = Skeleton::hanim();
    let top = (0..NUM_JOINTS)
        .find(|&h| mapped(h))
        .expect("a mapped joint");
    if top == 0 {
        let y = world0[hsrc[0].expect("mapped")].translation[1] * scale;
        skel.set_centre(0, DVec3::new(0.0, y, 0.0));
    }
    let mut placed = [false; NUM_JOINTS];
    placed[0] = true;
    for (h, &oh) in o.iter().enumerate().skip(1) {
        if mapped(h) && h != top {
            let a = mapped_parent_h(h).expect("below the top");
            let cb = skel.centre(a) + c[a].transpose() * (oh * scale);
            let path = path_down(a, h);
            let total: f64 = path.iter().map(|&x| defaults.bone(x).length()).sum();
            let mut acc = 0.0;
            for &x in &path {
                acc += defaults.bone(x).length();
                let f = if total > 0.0 { acc / total } else { 1.0 };
                skel.set_centre(x, skel.centre(a) + (cb - skel.centre(a)) * f);
                placed[x] = true;
            }
        }
    }
    // Joints no segment placed (and the top of a rig that starts below the root) keep their
    // default offset from their parent.
    for (h, &done) in placed.iter().enumerate().skip(1) {
        let default_offset = if h == top { top != 0 } else { !done };
        if default_offset {
            let p = skeleton::parent(h).expect("not the root");
            let centre = skel.centre(p) + defaults.bone(h);
            skel.set_centre(h, centre);
        }
    }
    // Chains: a mapped joint with the mapped joints below it that have fewer than three BAPs.
    let children_of = |h: usize| {
        (0..NUM_JOINTS)
            .filter(move |&k| mapped(k) && mapped_parent_h(k) == Some(h))
            .collect::<Vec<_>>()
    };
    // A joint with fewer than three BAPs can still aim its one mapped child by itself when two of
    // its axes are well away from that bone (a clavicle, turning about Z and Y, aiming a bone
    // along X). A knee or an elbow (flexion about X, twist about the bone's own Y) cannot: the
    // three-BAP joint above it must turn with it.
    let self_sufficient = |k: usize| {
        let kids = children_of(k);
        if kids.len() != 1 {
            return false;
        }
        let d = (skel.centre(kids[0]) - skel.centre(k)).normalize_or_zero();
        let axes: Vec<DVec3> = rot_baps(k)
            .iter()
            .map(|&b| axis_of(b))
            .filter(|a| a.dot(d).abs() < 0.9)
            .collect();
        axes.len() >= 2 && axes[0].cross(axes[1]).length() > 0.5
    };
    let mut in_chain = [false; NUM_JOINTS];
    let mut chains: Vec<Chain> = Vec::new();
    for h in 0..NUM_JOINTS {
        if !mapped(h) || in_chain[h] || h == 0 {
            continue;
        }
        let mut joints = vec![h];
        let mut i = 0;
        while i < joints.len() {
            let j = joints[i];
            for k in children_of(j) {
                if rot_baps(k).len() < 3 && !children_of(k).is_empty() && !self_sufficient(k) {
                    joints.push(k);
                }
            }
            i += 1;
        }
        let mut unknowns = Vec::new();
        let mut targets = Vec::new();
        let mut eval = Vec::new();
        for &j in &joints {
            in_chain[j] = true;
            unknowns.extend(rot_baps(j));
            // Joints between a chain joint and its mapped children stay in the default posture:
            // the BDP lays them on the straight segment, where extra angles would only make the
            // fully stretched segment a singular point of the solve.
            targets.extend(children_of(j));
        }
        unknowns.sort();
        unknowns.dedup();
        for &t in &targets {
            for x in path_down(skeleton::parent(h).unwrap_or(0), t) {
                if !eval.contains(&x) {
                    eval.push(x);
                }
            }
        }
        if !eval.contains(&h) {
            eval.push(h);
        }
        eval.sort();
        chains.push(Chain {
            unknowns,
            targets,
            eval,
        });
    }
    // Solve frame by frame.
    let root_baps: Vec<BapId> = [184u16, 185, 186]
        .iter()
        .map(|&i| BapId::new(i).expect("root"))
        .collect();
    let mut values: Vec<Box<Values>> = Vec::with_capacity(nf);
    let mut prev: Box<Values> = Box::new([0.0; NUM_BAPS + 1]);
    let mut report = RetargetReport {
        rig: map.rig.clone(),
        scale,
        scale_guessed: guessed,
        ..Default::default()
    };
    let mut solved_mask = vec![false; NUM_BAPS + 1];
    for f in 0..nf {
        let w = bvh::world_transforms(src, f);
        let target_p =
            |h: usize| DVec3::from_array(w[hsrc[h].expect("mapped")].translation) * scale;
        let target_r = |h: usize| mat(&w[hsrc[h].expect("mapped")].rotation) * c[h];
        let mut v: Box<Values> = prev.clone();
        // The root: orientation and translation in closed form.
        let rw = target_r(top);
        let th = fit_rotation(
            &root_baps.iter().map(|&b| axis_of(b)).collect::<Vec<_>>(),
            rw,
            &root_baps
                .iter()
                .map(|b| v[b.index() as usize] * RAD_PER_UNIT)
                .collect::<Vec<_>>(),
        );
        for (b, t) in root_baps.iter().zip(&th) {
            v[b.index() as usize] = t / RAD_PER_UNIT;
            solved_mask[b.index() as usize] = true;
        }
        let rroot = local_rotation_with(0, |b| v[b.index() as usize]);
        let t = target_p(top) - skel.centre(0) - rroot * (skel.centre(top) - skel.centre(0));
        for (i, comp) in [(182usize, t.x), (181, t.y), (183, t.z)] {
            v[i] = comp * 1000.0;
            solved_mask[i] = true;
        }
        // Current world transforms (all joints), kept up to date chain by chain.
        let mut rot = vec![DMat3::IDENTITY; NUM_JOINTS];
        let mut pos = vec![DVec3::ZERO; NUM_JOINTS];
        let eval_joint = |j: usize, v: &Values, rot: &mut Vec<DMat3>, pos: &mut Vec<DVec3>| {
            eval_joint(&skel, j, v, rot, pos)
        };
        // Orientation transfer for every mapped joint below the root (the init, and the answer for
        // joints with no mapped joint below).
        let mut ot: Box<Values> = v.clone();
        for j in 0..NUM_JOINTS {
            if j != 0 && mapped(j) && j != top {
                let parent_world = {
                    // Rotations between the mapped parent and j are zero at the init.
                    let a = mapped_parent_h(j).expect("below the top");
                    target_r(a)
                };
                let local = parent_world.transpose() * target_r(j);
                let baps = rot_baps(j);
                let init: Vec<f64> = baps
                    .iter()
                    .map(|b| v[b.index() as usize] * RAD_PER_UNIT)
                    .collect();
                let th = fit_rotation(
                    &baps.iter().map(|&b| axis_of(b)).collect::<Vec<_>>(),
                    local,
                    &init,
                );
                for (b, t) in baps.iter().zip(&th) {
                    ot[b.index() as usize] = t / RAD_PER_UNIT;
                    solved_mask[b.index() as usize] = true;
                }
            }
        }
        if top != 0 {
            for b in rot_baps(top) {
                ot[b.index() as usize] = 0.0;
            }
        }
        for (k, x) in ot.iter().enumerate() {
            if f == 0 || !in_chain_bap(&chains, k) {
                v[k] = *x;
            }
        }
        for j in 0..NUM_JOINTS {
            eval_joint(j, &v, &mut rot, &mut pos);
        }
        for ch in &chains {
            for b in &ch.unknowns {
                solved_mask[b.index() as usize] = true;
            }
            let targets: Vec<DVec3> = ch.targets.iter().map(|&t| target_p(t)).collect();
            let first = solve_chain(
                ch,
                &skel,
                &targets,
                &ot,
                v.clone(),
                rot.clone(),
                pos.clone(),
            );
            let mut best = first;
            if best.3 > 1e-5 {
                // Stuck (a singular parametrisation, or the wrong branch of an angle): try other
                // starts and keep the best.
                let mut starts: Vec<Box<Values>> = Vec::new();
                let mut s0 = v.clone();
                for b in &ch.unknowns {
                    s0[b.index() as usize] = ot[b.index() as usize];
                }
                starts.push(s0.clone());
                for b in &ch.unknowns {
                    for d in [-90_000.0, 90_000.0, 180_000.0] {
                        let mut s1 = s0.clone();
                        s1[b.index() as usize] += d;
                        starts.push(s1);
                    }
                }
                for st in starts {
                    let cand = solve_chain(ch, &skel, &targets, &ot, st, rot.clone(), pos.clone());
                    if cand.3 < best.3 {
                        best = cand;
                    }
                    if best.3 < 1e-11 {
                        break;
                    }
                }
            }
            (v, rot, pos) = (best.0, best.1, best.2);
        }
        // Everything below, including unmapped joints, from the final values.
        for j in 0..NUM_JOINTS {
            eval_joint(j, &v, &mut rot, &mut pos);
        }
        for h in (0..NUM_JOINTS).filter(|&h| mapped(h)) {
            let e = (pos[h] - target_p(h)).length() * 100.0;
            if e > report.max_position_error_cm {
                report.max_position_error_cm = e;
                report.worst_joint = default_joints()[h].name.to_string();
            }
            if let Some(a) = mapped_parent_h(h) {
                let cur = local_vec(&w, hsrc[a].expect("mapped"), hsrc[h].expect("mapped"));
                report.max_stretch_cm = report
                    .max_stretch_cm
                    .max((cur.length() - o[h].length()).abs() * scale * 100.0);
            }
        }
        prev = v.clone();
        values.push(v);
    }
    // Integer frames with every solved BAP set.
    let frames: Vec<BapFrame> = values
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let mut fr = BapFrame::new(i as u32);
            for id in BapId::all() {
                if solved_mask[id.index() as usize] {
                    fr.set(
                        id,
                        v[id.index() as usize]
                            .round()
                            .clamp(i32::MIN as f64, i32::MAX as f64) as i32,
                    );
                }
            }
            fr
        })
        .collect();
    report.mapped = map
        .pairs
        .iter()
        .map(|&(s, h)| {
            (
                src.joints[s].name.clone(),
                default_joints()[h].name.to_string(),
            )
        })
        .collect();
    report.unmapped_source = (0..src.joints.len())
        .filter(|&s| map.hanim_of(s).is_none())
        .map(|s| src.joints[s].name.clone())
        .collect();
    report.hanim_without_source = NUM_JOINTS - map.pairs.len();
    let name = src.joints[0].name.clone();
    let mut bdp = Bdp::from_skeleton(name, &skel);
    bdp.source_unit_m = Some(scale);
    Ok(Retargeted {
        bdp,
        skeleton: skel,
        frames,
        values,
        fps: src.fps(),
        report,
    })
}

/// Damped Gauss–Newton on one chain from `v`: returns the values, the updated transforms and the
/// largest remaining position error (m).
#[allow(clippy::too_many_arguments)]
fn solve_chain(
    ch: &Chain,
    skel: &Skeleton,
    targets: &[DVec3],
    ot: &Values,
    mut v: Box<Values>,
    mut rot: Vec<DMat3>,
    mut pos: Vec<DVec3>,
) -> (Box<Values>, Vec<DMat3>, Vec<DVec3>, f64) {
    let n = ch.unknowns.len();
    let ti_of = |t: usize| ch.targets.iter().position(|&x| x == t).expect("a target");
    let eval_joint = |j: usize, v: &Values, rot: &mut Vec<DMat3>, pos: &mut Vec<DVec3>| {
        eval_joint(skel, j, v, rot, pos)
    };
    let m = ch.targets.len();
    // Two passes: pulled gently toward the orientation transfer (which settles the twists a
    // position cannot), then without the pull, so nothing trades position for it.
    let mut lambda = 1e-10;
    let mut mu = 1e-9;
    let residual = |pos: &[DVec3]| -> Vec<f64> {
        ch.targets
            .iter()
            .flat_map(|&t| (pos[t] - targets[ti_of(t)]).to_array())
            .collect()
    };
    let cost = |r: &[f64], v: &Values, lambda: f64| -> f64 {
        r.iter().map(|x| x * x).sum::<f64>()
            + lambda
                * ch.unknowns
                    .iter()
                    .map(|b| {
                        ((v[b.index() as usize] - ot[b.index() as usize]) * RAD_PER_UNIT).powi(2)
                    })
                    .sum::<f64>()
    };
    for &j in &ch.eval {
        eval_joint(j, &v, &mut rot, &mut pos);
    }
    let mut r = residual(&pos);
    let mut c0 = cost(&r, &v, lambda);
    for it in 0..160 {
        if it == 100 || (lambda > 0.0 && it > 3 && r.iter().all(|x| x.abs() < 1e-12)) {
            if lambda == 0.0 {
                break;
            }
            lambda = 0.0;
            mu = 1e-12;
            c0 = cost(&r, &v, 0.0);
        }
        // Jacobian: d pos[t] / d θ_b = a_world × (pos[t] − pos[J]).
        let mut jac = vec![0.0; 3 * m * n];
        for (ui, b) in ch.unknowns.iter().enumerate() {
            let jnt = skeleton::joint_of(*b).expect("rotation BAP has a joint");
            let parent_rot = skeleton::parent(jnt)
                .map(|p| rot[p])
                .unwrap_or(DMat3::IDENTITY);
            let mut pre = DMat3::IDENTITY;
            for bb in rot_baps(jnt) {
                if bb == *b {
                    break;
                }
                pre *= DMat3::from_axis_angle(axis_of(bb), v[bb.index() as usize] * RAD_PER_UNIT);
            }
            let a = parent_rot * pre * axis_of(*b);
            for (ti, &t) in ch.targets.iter().enumerate() {
                if skeleton::is_ancestor_or_self(jnt, t) && jnt != t {
                    let d = a.cross(pos[t] - pos[jnt]);
                    for k in 0..3 {
                        jac[(3 * ti + k) * n + ui] = d[k];
                    }
                }
            }
        }
        let mut ata = vec![0.0; n * n];
        let mut atb = vec![0.0; n];
        for i in 0..n {
            for k in 0..n {
                ata[i * n + k] = (0..3 * m).map(|e| jac[e * n + i] * jac[e * n + k]).sum();
            }
            ata[i * n + i] += lambda + mu;
            let b = ch.unknowns[i].index() as usize;
            atb[i] = -(0..3 * m).map(|e| jac[e * n + i] * r[e]).sum::<f64>()
                - lambda * (v[b] - ot[b]) * RAD_PER_UNIT;
        }
        let Some(d) = solve_dense(ata, atb, n) else {
            break;
        };
        let mut cand = v.clone();
        for (i, b) in ch.unknowns.iter().enumerate() {
            cand[b.index() as usize] += d[i] / RAD_PER_UNIT;
        }
        let (mut crot, mut cpos) = (rot.clone(), pos.clone());
        for &j in &ch.eval {
            eval_joint(j, &cand, &mut crot, &mut cpos);
        }
        let cr = residual(&cpos);
        let cc = cost(&cr, &cand, lambda);
        if cc <= c0 {
            let gain = c0 - cc;
            v = cand;
            rot = crot;
            pos = cpos;
            r = cr;
            c0 = cc;
            mu = (mu / 5.0).max(1e-15);
            let exact = r.iter().all(|x| x.abs() < 1e-12);
            let stalled = gain <= 1e-10 * c0.max(1e-300);
            if lambda == 0.0 && (exact || stalled) {
                break;
            }
            if lambda > 0.0 && stalled && it > 3 {
                lambda = 0.0;
                mu = 1e-12;
                c0 = cost(&r, &v, 0.0);
            }
        } else {
            mu *= 10.0;
            if mu > 1e6 {
                if lambda == 0.0 {
                    break;
                }
                lambda = 0.0;
                mu = 1e-12;
                c0 = cost(&r, &v, 0.0);
            }
        }
    }

    let rmax = r.iter().fold(0f64, |a, x| a.max(x.abs()));
    (v, rot, pos, rmax)
}

/// World transform of joint `j` from its parent's (already current) and the values.
fn eval_joint(skel: &Skeleton, j: usize, v: &Values, rot: &mut [DMat3], pos: &mut [DVec3]) {
    let local = local_rotation_with(j, |b| v[b.index() as usize]);
    match skeleton::parent(j) {
        None => {
            rot[j] = local;
            pos[j] = skel.centre(0) + DVec3::new(v[182], v[181], v[183]) * 1e-3;
        }
        Some(p) => {
            pos[j] = pos[p] + rot[p] * skel.bone(j);
            rot[j] = rot[p] * local;
        }
    }
}

fn in_chain_bap(chains: &[Chain], k: usize) -> bool {
    chains
        .iter()
        .any(|c| c.unknowns.iter().any(|b| b.index() as usize == k))
}

/// The H-Anim joint names as a BVH skeleton with `skel`'s bones, in units of `unit` metres.
fn hanim_joints(skel: &Skeleton, unit: f64) -> Vec<Joint> {
    let joints = default_joints();
    (0..NUM_JOINTS)
        .map(|j| {
            let leaf = !(0..NUM_JOINTS).any(|k| joints[k].parent == Some(j));
            let (offset, channels) = if j == 0 {
                (
                    (skel.centre(0) / unit).to_array(),
                    vec![
                        Channel::Xposition,
                        Channel::Yposition,
                        Channel::Zposition,
                        Channel::Zrotation,
                        Channel::Xrotation,
                        Channel::Yrotation,
                    ],
                )
            } else {
                (
                    (skel.bone(j) / unit).to_array(),
                    vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
                )
            };
            Joint {
                name: joints[j].name.to_string(),
                parent: joints[j].parent,
                offset,
                channels,
                end_site: leaf.then_some([0.0; 3]),
            }
        })
        .collect()
}

/// `R = Rz(a)·Rx(b)·Ry(c)` → (a, b, c) in degrees.
fn euler_zxy(m: DMat3) -> [f64; 3] {
    let e = |r: usize, c: usize| m.col(c)[r];
    let sb = e(2, 1).clamp(-1.0, 1.0);
    let b = sb.asin();
    if (1.0 - sb.abs()) < 1e-12 {
        let a = e(1, 0).atan2(e(0, 0));
        return [a.to_degrees(), b.to_degrees(), 0.0];
    }
    let a = (-e(0, 1)).atan2(e(1, 1));
    let c = (-e(2, 0)).atan2(e(2, 2));
    [a.to_degrees(), b.to_degrees(), c.to_degrees()]
}

/// Writes BAP values (per frame, by BAP index, BAP units) on `skel` as a BVH of the H-Anim
/// skeleton, lengths in units of `unit` metres (0.01 for centimetres).
pub fn bap_to_bvh(frames: &[impl Fn(BapId) -> f64], skel: &Skeleton, fps: f64, unit: f64) -> Bvh {
    let joints = hanim_joints(skel, unit);
    let num_channels: usize = joints.iter().map(|j| j.channels.len()).sum();
    let mut data = Vec::with_capacity(frames.len() * num_channels);
    for value in frames {
        for j in 0..NUM_JOINTS {
            let r = local_rotation_with(j, value);
            if j == 0 {
                let t = DVec3::new(value(bid(182)), value(bid(181)), value(bid(183))) * 1e-3;
                data.extend(((skel.centre(0) + t) / unit).to_array());
            }
            data.extend(euler_zxy(r));
        }
    }
    Bvh {
        joints,
        frame_time: 1.0 / fps,
        frames: data,
        num_channels,
    }
}

fn bid(i: u16) -> BapId {
    BapId::new(i).expect("valid BAP")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kabsch_recovers_a_rotation() {
        let r = DMat3::from_axis_angle(DVec3::new(0.3, -0.5, 0.8).normalize(), 1.9);
        let us = [
            DVec3::new(0.0, 0.93, 0.37),
            DVec3::new(0.7, 0.57, 0.41),
            DVec3::new(-0.7, 0.57, 0.41),
        ];
        let pairs: Vec<_> = us
            .iter()
            .map(|u| (u.normalize(), r * u.normalize(), 1.0))
            .collect();
        let c = kabsch(&pairs);
        assert!(
            (c - r).to_cols_array().iter().all(|x| x.abs() < 1e-9),
            "{c:?} vs {r:?}"
        );
        // The Bandai chest: H-Anim left (+X) must go to the rig's +Z; least squares mirrors it,
        // the symmetric frame does not.
        let src = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.93, -0.02, 0.36),
            DVec3::new(0.93, -0.02, -0.36),
        ];
        let pairs: Vec<_> = us
            .iter()
            .zip(&src)
            .map(|(u, v)| (u.normalize(), v.normalize(), 1.0))
            .collect();
        let kids = ["vc4", "l_sternoclavicular", "r_sternoclavicular"]
            .map(|n| skeleton::joint_index(n).unwrap());
        let c = symmetric_frame(&kids, &pairs).unwrap();
        assert!((c * DVec3::X).z > 0.9, "{:?}", c * DVec3::X);
        assert!(
            (c * us[0].normalize() - src[0]).length() < 1e-12,
            "the neck is exact"
        );
    }
}
