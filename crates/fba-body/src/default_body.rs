//! The generic default body surface: a licence-clean humanoid mesh generated in code.
//!
//! A BDP may carry no mesh, and fba ships no third-party model, so the decoder needs a surface
//! of its own to skin, draw and export. [`default_mesh_for`] builds it around any skeleton's
//! joint centres in the default posture (Y up, X the body's left, Z forward, arms hanging with the
//! palms toward the thighs): every part is a closed tube swept through cross-sections placed
//! relative to the joints — the torso through elliptical (slightly boxy) sections whose heights
//! follow the hips, shoulders and neck; neck, arms, legs and feet along their bones; a palm and
//! five fingers of three segments per hand; an ellipsoid head with jaw, nose and ears. Parts
//! overlap where they meet instead of being welded, every triangle is counter-clockwise seen from
//! outside, and radii scale with the lengths of the bones they surround, so a uniformly scaled
//! skeleton gives the uniformly scaled mesh.
//!
//! Skin weights: each part names the chain of joints along it, each joint owning the stretch from
//! its centre to its child's. A vertex's weights are that partition of the chain smoothed by a
//! box filter (a smoothstep ramp across each joint, a few centimetres wide), which blends
//! neighbouring joints smoothly and sums to 1 by construction; the upper torso also blends into
//! the shoulder girdle (sterno- and acromioclavicular joints). At most four influences are kept ([`normalize_influences`]).
//!
//! [`default_mesh`] is the H-Anim default body's, built once.

use crate::mesh::{Mesh, normalize_influences};
use crate::skeleton::{JointId, Skeleton, joint_index};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, TAU};
use std::sync::OnceLock;

/// The default body's surface: [`default_mesh_for`] the H-Anim default skeleton, built on first
/// use.
pub fn default_mesh() -> &'static Mesh {
    static MESH: OnceLock<Mesh> = OnceLock::new();
    MESH.get_or_init(|| default_mesh_for(&Skeleton::hanim()))
}

/// The default body's surface fitted to `skel`: the same topology (vertex and triangle counts
/// and order) generated around `skel`'s joint centres. For a skeleton far from humanoid the
/// surface is still finite and valid, if odd-looking.
pub fn default_mesh_for(skel: &Skeleton) -> Mesh {
    let mut g = Generator::new(skel);
    g.torso();
    g.neck_and_head();
    for side in [Side::Left, Side::Right] {
        g.arm(side);
        g.hand(side);
        g.leg(side);
        g.foot(side);
    }
    g.b.mesh
}

/// A body's skeleton and surface from its BDP: the BDP's own mesh when it has one, else the
/// default surface fitted to its skeleton.
pub fn body_of(bdp: &crate::Bdp) -> (Skeleton, Mesh) {
    let skel = bdp.skeleton();
    let mesh = match &bdp.mesh {
        Some(m) => m.clone(),
        None if skel == Skeleton::hanim() => default_mesh().clone(),
        None => default_mesh_for(&skel),
    };
    (skel, mesh)
}

/// Index of an H-Anim joint this module names.
fn jid(name: &str) -> JointId {
    joint_index(name).expect("default_body names H-Anim joints only")
}

#[derive(Clone, Copy, PartialEq)]
enum Side {
    Left,
    Right,
}

impl Side {
    fn prefix(self) -> &'static str {
        match self {
            Side::Left => "l_",
            Side::Right => "r_",
        }
    }
    /// +1 toward this side's outside (X is the body's left).
    fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// A cross-section: an (super)ellipse of centre `c` and semi-axis vectors `u`, `v`.
#[derive(Clone, Copy, Debug)]
struct Section {
    c: DVec3,
    u: DVec3,
    v: DVec3,
}

impl Section {
    fn lerp(a: &Section, b: &Section, t: f64) -> Section {
        Section {
            c: a.c.lerp(b.c, t),
            u: a.u.lerp(b.u, t),
            v: a.v.lerp(b.v, t),
        }
    }
    fn scaled(&self, c: DVec3, s: f64) -> Section {
        Section {
            c,
            u: self.u * s,
            v: self.v * s,
        }
    }
}

/// A dome closing a tube: `rings` rings on an elliptic profile, then a pole `depth` beyond the
/// end section.
#[derive(Clone, Copy)]
struct Cap {
    depth: f64,
    rings: usize,
}

/// A closed tube through `sections`, with `around` vertices per ring and `along` rings per span.
struct Tube {
    sections: Vec<Section>,
    around: usize,
    along: usize,
    /// Superellipse exponent of the rings (2: ellipse; larger: boxier).
    exponent: f64,
    start: Cap,
    end: Cap,
    /// Direction of the tube when it has a single section.
    axis: DVec3,
}

/// Skin weights of a vertex from its default-posture position.
type Weigh<'a> = dyn Fn(DVec3) -> Vec<(JointId, f64)> + 'a;

#[derive(Default)]
struct Builder {
    mesh: Mesh,
}

impl Builder {
    fn vertex(&mut self, p: DVec3, weigh: &Weigh) -> u32 {
        let (joints, weights) = normalize_influences(&weigh(p));
        self.mesh.positions.push(p.as_vec3().to_array());
        self.mesh.joints.push(joints);
        self.mesh.weights.push(weights);
        (self.mesh.positions.len() - 1) as u32
    }

    fn tube(&mut self, t: &Tube, weigh: &Weigh) {
        let Some((first, last)) = t.sections.first().zip(t.sections.last()) else {
            return;
        };
        // Sections with the interpolated ones between them.
        let mut secs = Vec::with_capacity(t.sections.len() * t.along.max(1));
        for w in t.sections.windows(2) {
            for k in 0..t.along.max(1) {
                secs.push(Section::lerp(
                    &w[0],
                    &w[1],
                    k as f64 / t.along.max(1) as f64,
                ));
            }
        }
        secs.push(*last);
        let dir = |a: DVec3, b: DVec3| (b - a).normalize_or(t.axis.normalize_or(DVec3::Y));
        let (d0, d1) = if t.sections.len() > 1 {
            (
                dir(first.c, t.sections[1].c),
                dir(t.sections[t.sections.len() - 2].c, last.c),
            )
        } else {
            let a = t.axis.normalize_or(DVec3::Y);
            (a, a)
        };
        // Rings from the start pole to the end pole.
        let mut rings: Vec<Section> = Vec::new();
        for i in (1..=t.start.rings).rev() {
            let phi = i as f64 * FRAC_PI_2 / (t.start.rings + 1) as f64;
            rings.push(first.scaled(first.c - d0 * (t.start.depth * phi.sin()), phi.cos()));
        }
        rings.extend_from_slice(&secs);
        for i in 1..=t.end.rings {
            let phi = i as f64 * FRAC_PI_2 / (t.end.rings + 1) as f64;
            rings.push(last.scaled(last.c + d1 * (t.end.depth * phi.sin()), phi.cos()));
        }
        let flip = first.u.cross(first.v).dot(d0) < 0.0;
        let n = t.around.max(3);
        let pole0 = self.vertex(first.c - d0 * t.start.depth, weigh);
        let base = self.mesh.positions.len() as u32;
        for r in &rings {
            for k in 0..n {
                let th = TAU * k as f64 / n as f64;
                let e = 2.0 / t.exponent;
                let (c, s) = (th.cos(), th.sin());
                let (x, y) = (c.signum() * c.abs().powf(e), s.signum() * s.abs().powf(e));
                self.vertex(r.c + r.u * x + r.v * y, weigh);
            }
        }
        let pole1 = self.vertex(last.c + d1 * t.end.depth, weigh);
        let n32 = n as u32;
        let at = |r: usize, k: usize| base + (r as u32) * n32 + (k % n) as u32;
        let mut tris = Vec::with_capacity(2 * n * rings.len());
        for k in 0..n {
            tris.push([pole0, at(0, k + 1), at(0, k)]);
        }
        for r in 0..rings.len() - 1 {
            for k in 0..n {
                let (a, b, c, d) = (at(r, k), at(r, k + 1), at(r + 1, k + 1), at(r + 1, k));
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            }
        }
        let l = rings.len() - 1;
        for k in 0..n {
            tris.push([at(l, k), at(l, k + 1), pole1]);
        }
        if flip {
            tris.iter_mut().for_each(|t| t.swap(1, 2));
        }
        self.mesh.triangles.extend(tris);
    }

    fn ellipsoid(&mut self, c: DVec3, r: DVec3, around: usize, rings: usize, weigh: &Weigh) {
        self.tube(
            &Tube {
                sections: vec![Section {
                    c,
                    u: DVec3::X * r.x,
                    v: DVec3::Z * r.z,
                }],
                around,
                along: 1,
                exponent: 2.0,
                start: Cap { depth: r.y, rings },
                end: Cap { depth: r.y, rings },
                axis: DVec3::Y,
            },
            weigh,
        );
    }
}

/// 0 below −1, 1 above 1, a smooth ramp between.
fn ramp(x: f64) -> f64 {
    let t = ((x + 1.0) * 0.5).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A chain of joints along a scalar parameter: joint `bands[i].0` owns the parameters from
/// `bands[i].1` to the next band's start (the first band reaches down to −∞, the last up to +∞),
/// smoothed over ±`width`.
struct Bands {
    bands: Vec<(JointId, f64)>,
    width: f64,
}

impl Bands {
    fn weights(&self, s: f64) -> Vec<(JointId, f64)> {
        let w = self.width.max(1e-9);
        let up = |i: usize| {
            if i == 0 {
                1.0
            } else if i >= self.bands.len() {
                0.0
            } else {
                ramp((s - self.bands[i].1) / w)
            }
        };
        (0..self.bands.len())
            .map(|i| (self.bands[i].0, (up(i) - up(i + 1)).max(0.0)))
            .filter(|(_, w)| *w > 1e-6)
            .collect()
    }
}

/// Arc-length parameter of the point of a polyline nearest to `p`, extended past both ends
/// along the end segments.
fn polyline_param(pts: &[DVec3], p: DVec3) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    let mut start = 0.0;
    for (i, w) in pts.windows(2).enumerate() {
        let d = w[1] - w[0];
        let len = d.length();
        let t = if len > 0.0 {
            (p - w[0]).dot(d) / (len * len)
        } else {
            0.0
        };
        let tc = t.clamp(0.0, 1.0);
        let dist = (w[0] + d * tc - p).length_squared();
        let tt = if (i == 0 && t < 0.0) || (i + 2 == pts.len() && t > 1.0) {
            t
        } else {
            tc
        };
        // Near-ties (a vertex as near to both bones of a bend) go to the earlier segment,
        // whatever the rounding: the weights must not depend on the skeleton's scale.
        if dist < best.0 * (1.0 - 1e-9) {
            best = (dist, start + tt * len);
        }
        start += len;
    }
    best.1
}

/// Cumulative arc lengths of a polyline's points.
fn arc_lengths(pts: &[DVec3]) -> Vec<f64> {
    let mut s = vec![0.0];
    for w in pts.windows(2) {
        let last = *s.last().unwrap_or(&0.0);
        s.push(last + (w[1] - w[0]).length());
    }
    s
}

/// Sections along a polyline of joint centres: `(span, t, ru, rv, offset)` places a section at
/// `t` of the way along span `span`, with semi-axes `ru` on the side axis (orthogonalised `side`)
/// and `rv` on the axis completing it (`tangent × u`), the centre moved by `offset`.
fn along(pts: &[DVec3], side: DVec3, spec: &[(usize, f64, f64, f64, DVec3)]) -> Vec<Section> {
    spec.iter()
        .filter_map(|&(span, t, ru, rv, offset)| {
            let a = *pts.get(span)?;
            let b = *pts.get(span + 1)?;
            let tangent = if t <= 0.0 && span > 0 {
                ((b - a).normalize_or_zero() + (a - pts[span - 1]).normalize_or_zero())
                    .normalize_or(DVec3::NEG_Y)
            } else if t >= 1.0 && span + 2 < pts.len() {
                ((b - a).normalize_or_zero() + (pts[span + 2] - b).normalize_or_zero())
                    .normalize_or(DVec3::NEG_Y)
            } else {
                (b - a).normalize_or(DVec3::NEG_Y)
            };
            let u = (side - tangent * side.dot(tangent)).normalize_or(DVec3::X);
            let v = tangent.cross(u);
            Some(Section {
                c: a.lerp(b, t) + offset,
                u: u * ru,
                v: v * rv,
            })
        })
        .collect()
}

/// Ratio of `a` to `b`, kept in a sane range.
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 && a.is_finite() {
        (a / b).clamp(0.05, 20.0)
    } else {
        1.0
    }
}

struct Generator<'a> {
    skel: &'a Skeleton,
    hanim: Skeleton,
    /// Overall scale: this body's height over the default body's.
    k: f64,
    b: Builder,
}

/// Spine joints from the lowest vertebra to the skull, in H-Anim order.
const SPINE: [&str; 25] = [
    "vl5",
    "vl4",
    "vl3",
    "vl2",
    "vl1",
    "vt12",
    "vt11",
    "vt10",
    "vt9",
    "vt8",
    "vt7",
    "vt6",
    "vt5",
    "vt4",
    "vt3",
    "vt2",
    "vt1",
    "vc7",
    "vc6",
    "vc5",
    "vc4",
    "vc3",
    "vc2",
    "vc1",
    "skullbase",
];

impl<'a> Generator<'a> {
    fn new(skel: &'a Skeleton) -> Generator<'a> {
        let hanim = Skeleton::hanim();
        let k = ratio(skel.height(), hanim.height());
        Generator {
            skel,
            hanim,
            k,
            b: Builder::default(),
        }
    }

    fn c(&self, name: &str) -> DVec3 {
        self.skel.centre(jid(name))
    }

    fn c0(&self, name: &str) -> DVec3 {
        self.hanim.centre(jid(name))
    }

    fn mid(&self, skel: &Skeleton, a: &str, b: &str) -> DVec3 {
        (skel.centre(jid(a)) + skel.centre(jid(b))) * 0.5
    }

    /// Depth (Z) of the spine at height `y`, interpolated between the vertebrae.
    fn spine_z(skel: &Skeleton, y: f64) -> f64 {
        let pts: Vec<DVec3> = SPINE.iter().map(|n| skel.centre(jid(n))).collect();
        if y <= pts[0].y {
            return pts[0].z;
        }
        for w in pts.windows(2) {
            if y <= w[1].y && w[1].y > w[0].y {
                let t = (y - w[0].y) / (w[1].y - w[0].y);
                return w[0].z + t * (w[1].z - w[0].z);
            }
        }
        pts[pts.len() - 1].z
    }

    fn torso(&mut self) {
        let (s0, s1) = (&self.hanim, self.skel);
        let hip0 = self.mid(s0, "l_hip", "r_hip");
        let hip1 = self.mid(s1, "l_hip", "r_hip");
        let sh0 = self.mid(s0, "l_shoulder", "r_shoulder");
        let sh1 = self.mid(s1, "l_shoulder", "r_shoulder");
        let (nk0, nk1) = (self.c0("vc7"), self.c("vc7"));
        let hip_w = ratio(
            (self.c("l_hip") - self.c("r_hip")).length(),
            (self.c0("l_hip") - self.c0("r_hip")).length(),
        );
        let sh_w = ratio(
            (self.c("l_shoulder") - self.c("r_shoulder")).length(),
            (self.c0("l_shoulder") - self.c0("r_shoulder")).length(),
        );
        let k = self.k;
        // Default-body height → this body's height (piecewise linear through hips, shoulders,
        // neck), and how far up from hips (0) to shoulders (1) it is.
        let map = |y: f64| -> (f64, f64) {
            if y <= hip0.y {
                (hip1.y + (y - hip0.y) * k, 0.0)
            } else if y <= sh0.y {
                let t = (y - hip0.y) / (sh0.y - hip0.y);
                (hip1.y + t * (sh1.y - hip1.y), t)
            } else if y <= nk0.y {
                let t = (y - sh0.y) / (nk0.y - sh0.y);
                (sh1.y + t * (nk1.y - sh1.y), 1.0)
            } else {
                (nk1.y + (y - nk0.y) * k, 1.0)
            }
        };
        // Default-body sections: height, half width (X), half depth (Z), centre depth.
        const TORSO: [(f64, f64, f64, f64); 13] = [
            (0.815, 0.110, 0.080, -0.005),
            (0.850, 0.150, 0.100, -0.010),
            (0.905, 0.168, 0.110, -0.012),
            (0.970, 0.160, 0.105, -0.010),
            (1.050, 0.136, 0.094, 0.000),
            (1.130, 0.135, 0.095, 0.004),
            (1.220, 0.148, 0.104, 0.008),
            (1.310, 0.160, 0.110, 0.008),
            (1.380, 0.170, 0.106, 0.000),
            (1.430, 0.186, 0.092, -0.012),
            (1.462, 0.165, 0.078, -0.018),
            (1.492, 0.115, 0.066, -0.020),
            (1.515, 0.070, 0.058, -0.020),
        ];
        let sections: Vec<Section> = TORSO
            .iter()
            .map(|&(y0, hw, hd, z0)| {
                let (y, t) = map(y0);
                let x = hip1.x + t * (sh1.x - hip1.x);
                let wscale = hip_w + t * (sh_w - hip_w);
                let z = Self::spine_z(s1, y) + (z0 - Self::spine_z(s0, y0)) * k;
                Section {
                    c: DVec3::new(x, y, z),
                    u: DVec3::X * (hw * wscale),
                    v: DVec3::NEG_Z * (hd * k),
                }
            })
            .collect();
        // Weights: pelvis, root, then each vertebra up to the neck, by height; the upper outer
        // torso blends into the shoulder girdle.
        let mut bands = vec![
            (jid("sacroiliac"), f64::NEG_INFINITY),
            (
                jid("HumanoidRoot"),
                hip1.y + 0.35 * (self.c("vl5").y - hip1.y),
            ),
        ];
        bands.extend(SPINE[..18].iter().map(|n| (jid(n), self.c(n).y)));
        let spine = Bands {
            bands,
            width: 0.04 * k,
        };
        let half_sh = 0.5 * (self.c("l_shoulder") - self.c("r_shoulder")).length();
        let girdle_l = (jid("l_sternoclavicular"), jid("l_acromioclavicular"));
        let girdle_r = (jid("r_sternoclavicular"), jid("r_acromioclavicular"));
        let mid_x = sh1.x;
        let sh_y = sh1.y;
        let weigh = move |p: DVec3| {
            let mut w = spine.weights(p.y);
            let ax = (p.x - mid_x).abs();
            let lateral = ramp((ax - 0.6 * half_sh) / (0.25 * half_sh));
            let vertical = ramp((p.y - (sh_y - 0.11 * k)) / (0.05 * k));
            let f = lateral * vertical;
            if f > 0.0 {
                // The inner part follows the sternoclavicular joint, the outer the
                // acromioclavicular.
                let outer = ramp((ax - 0.6 * half_sh) / (0.2 * half_sh));
                let (sterno, acromio) = if p.x >= mid_x { girdle_l } else { girdle_r };
                w.iter_mut().for_each(|(_, v)| *v *= 1.0 - f);
                w.push((sterno, f * (1.0 - outer)));
                w.push((acromio, f * outer));
            }
            w
        };
        self.b.tube(
            &Tube {
                sections,
                around: 32,
                along: 4,
                exponent: 2.5,
                start: Cap {
                    depth: 0.04 * k,
                    rings: 3,
                },
                end: Cap {
                    depth: 0.025 * k,
                    rings: 2,
                },
                axis: DVec3::Y,
            },
            &weigh,
        );
    }

    fn neck_and_head(&mut self) {
        let k = self.k;
        let (vc7, sk) = (self.c("vc7"), self.c("skullbase"));
        let fwd = |z: f64| DVec3::Z * (z * k);
        let neck_pts = [vc7 - DVec3::Y * (0.035 * k), sk];
        let sections = along(
            &neck_pts,
            DVec3::X,
            &[
                (0, 0.0, 0.062 * k, 0.062 * k, fwd(0.015)),
                (0, 0.5, 0.056 * k, 0.056 * k, fwd(0.005)),
                (0, 1.0, 0.054 * k, 0.056 * k, fwd(-0.02)),
            ],
        );
        let mut bands = vec![(jid("vt1"), f64::NEG_INFINITY)];
        bands.extend(SPINE[17..].iter().map(|n| (jid(n), self.c(n).y)));
        let neck = Bands {
            bands,
            width: 0.025 * k,
        };
        self.b.tube(
            &Tube {
                sections,
                around: 24,
                along: 6,
                exponent: 2.0,
                start: Cap {
                    depth: 0.02 * k,
                    rings: 1,
                },
                end: Cap {
                    depth: 0.02 * k,
                    rings: 1,
                },
                axis: DVec3::Y,
            },
            &move |p: DVec3| neck.weights(p.y),
        );
        let head = jid("skullbase");
        let w = move |_: DVec3| vec![(head, 1.0)];
        let at = |x: f64, y: f64, z: f64| sk + DVec3::new(x, y, z) * k;
        // The head: sections from the chin to the crown (height above the skull base, half
        // width, front and back depth; default body), then a nose and ears.
        const HEAD: [(f64, f64, f64, f64); 8] = [
            (-0.072, 0.028, 0.092, 0.040),
            (-0.058, 0.045, 0.100, 0.000),
            (-0.035, 0.058, 0.104, -0.055),
            (-0.010, 0.068, 0.106, -0.075),
            (0.015, 0.074, 0.108, -0.085),
            (0.045, 0.077, 0.106, -0.090),
            (0.080, 0.074, 0.095, -0.088),
            (0.106, 0.064, 0.078, -0.078),
        ];
        let sk0 = self.c0("skullbase");
        let sections = HEAD
            .iter()
            .map(|&(dy, hw, front, back)| Section {
                c: at(0.0, dy, 0.5 * (front + back) - sk0.z),
                u: DVec3::X * (hw * k),
                v: DVec3::NEG_Z * (0.5 * (front - back) * k),
            })
            .collect();
        self.b.tube(
            &Tube {
                sections,
                around: 36,
                along: 2,
                exponent: 2.2,
                start: Cap {
                    depth: 0.01 * k,
                    rings: 2,
                },
                end: Cap {
                    depth: 0.042 * k,
                    rings: 4,
                },
                axis: DVec3::Y,
            },
            &w,
        );
        self.b.ellipsoid(
            at(0.0, -0.006, 0.09),
            DVec3::new(0.011, 0.021, 0.016) * k,
            12,
            4,
            &w,
        );
        for s in [1.0, -1.0] {
            self.b.ellipsoid(
                at(0.074 * s, 0.008, -0.03),
                DVec3::new(0.012, 0.028, 0.017) * k,
                12,
                4,
                &w,
            );
        }
    }

    fn arm(&mut self, side: Side) {
        let p = side.prefix();
        let n = |s: &str| format!("{p}{s}");
        let pts = [
            self.c(&n("shoulder")),
            self.c(&n("elbow")),
            self.c(&n("wrist")),
        ];
        let ka = ratio(
            (pts[1] - pts[0]).length(),
            (self.c0(&n("elbow")) - self.c0(&n("shoulder"))).length(),
        );
        let z = DVec3::ZERO;
        let sections = along(
            &pts,
            DVec3::X,
            &[
                (0, 0.0, 0.056 * ka, 0.058 * ka, z),
                (0, 0.25, 0.050 * ka, 0.052 * ka, z),
                (0, 0.6, 0.041 * ka, 0.044 * ka, z),
                (0, 1.0, 0.036 * ka, 0.039 * ka, z),
                (1, 0.3, 0.035 * ka, 0.041 * ka, z),
                (1, 0.7, 0.029 * ka, 0.035 * ka, z),
                (1, 1.0, 0.022 * ka, 0.029 * ka, z),
            ],
        );
        let s = arc_lengths(&pts);
        let bands = Bands {
            bands: vec![
                (jid(&n("acromioclavicular")), f64::NEG_INFINITY),
                (jid(&n("shoulder")), -0.015 * ka),
                (jid(&n("elbow")), s[1]),
                (jid(&n("wrist")), s[2]),
            ],
            width: 0.04 * ka,
        };
        self.b.tube(
            &Tube {
                sections,
                around: 20,
                along: 4,
                exponent: 2.0,
                start: Cap {
                    depth: 0.05 * ka,
                    rings: 3,
                },
                end: Cap {
                    depth: 0.012 * ka,
                    rings: 1,
                },
                axis: DVec3::NEG_Y,
            },
            &move |q: DVec3| bands.weights(polyline_param(&pts, q)),
        );
    }

    fn hand(&mut self, side: Side) {
        let p = side.prefix();
        let n = |s: &str| format!("{p}{s}");
        let wrist = self.c(&n("wrist"));
        let knuckles = ["index1", "middle1", "ring1", "pinky1"].map(|f| self.c(&n(f)));
        let kn = knuckles.iter().copied().sum::<DVec3>() * 0.25;
        let kh = ratio(
            (self.c(&n("middle1")) - wrist).length(),
            (self.c0(&n("middle1")) - self.c0(&n("wrist"))).length(),
        );
        // The palm: thin across the palm's normal, wide from the pinky to the index.
        let down = (kn - wrist).normalize_or(DVec3::NEG_Y);
        let across = (knuckles[0] - knuckles[3]).normalize_or(DVec3::Z);
        let across = (across - down * across.dot(down)).normalize_or(DVec3::Z);
        let normal = down.cross(across).normalize_or(DVec3::X);
        let width = (knuckles[0] - knuckles[3]).length();
        let sec = |t: f64, thick: f64, half_w: f64| Section {
            c: wrist.lerp(kn, t),
            u: normal * (thick * kh),
            v: across * half_w,
        };
        let sections = vec![
            sec(-0.08, 0.020, 0.030 * kh),
            sec(0.35, 0.018, 0.5 * width + 0.006 * kh),
            sec(0.75, 0.017, 0.5 * width + 0.010 * kh),
            sec(1.0, 0.013, 0.5 * width + 0.009 * kh),
        ];
        let wj = jid(&n("wrist"));
        self.b.tube(
            &Tube {
                sections,
                around: 24,
                along: 2,
                exponent: 3.0,
                start: Cap {
                    depth: 0.01 * kh,
                    rings: 1,
                },
                end: Cap {
                    depth: 0.011 * kh,
                    rings: 2,
                },
                axis: down,
            },
            &move |_: DVec3| vec![(wj, 1.0)],
        );
        // Fingers: (name, base radius, tip radius).
        for (f, r0, r1) in [
            ("index", 0.0095, 0.0080),
            ("middle", 0.0098, 0.0082),
            ("ring", 0.0092, 0.0078),
            ("pinky", 0.0082, 0.0070),
            ("thumb", 0.0170, 0.0105),
        ] {
            let thumb = f == "thumb";
            let first = if thumb { 1 } else { 0 };
            let j: Vec<JointId> = (first..4).map(|i| jid(&n(&format!("{f}{i}")))).collect();
            let c: Vec<DVec3> = j.iter().map(|&x| self.skel.centre(x)).collect();
            // c: [f0,] f1, f2, f3; the tip continues the last segment.
            let (c1, c2, c3) = (c[c.len() - 3], c[c.len() - 2], c[c.len() - 1]);
            let (r0, r1) = (r0 * kh, r1 * kh);
            let tip_len = (c3 - c2).length() * if thumb { 1.1 } else { 0.9 };
            let tip = c3 + (c3 - c2).normalize_or(down) * (tip_len - r1).max(0.0);
            let pts = [c1, c2, c3, tip];
            let rmid = if thumb { 0.0130 * kh } else { 0.5 * (r0 + r1) };
            let sections = along(
                &pts,
                normal,
                &[
                    (0, 0.0, r0, r0, DVec3::ZERO),
                    (0, 0.5, 0.5 * (r0 + rmid), 0.5 * (r0 + rmid), DVec3::ZERO),
                    (0, 1.0, rmid, rmid, DVec3::ZERO),
                    (1, 1.0, 0.5 * (rmid + r1), 0.5 * (rmid + r1), DVec3::ZERO),
                    (2, 1.0, r1, r1, DVec3::ZERO),
                ],
            );
            let s = arc_lengths(&pts);
            let (base, j1, j2, j3) = if thumb {
                (wj, j[0], j[1], j[2])
            } else {
                (j[0], j[1], j[2], j[3])
            };
            let bands = Bands {
                bands: vec![(base, f64::NEG_INFINITY), (j1, 0.0), (j2, s[1]), (j3, s[2])],
                width: (if thumb { 0.015 } else { 0.012 }) * kh,
            };
            self.b.tube(
                &Tube {
                    sections,
                    around: 10,
                    along: 3,
                    exponent: 2.0,
                    start: Cap {
                        depth: r0,
                        rings: 1,
                    },
                    end: Cap {
                        depth: r1,
                        rings: 2,
                    },
                    axis: down,
                },
                &move |q: DVec3| bands.weights(polyline_param(&pts, q)),
            );
        }
    }

    fn leg(&mut self, side: Side) {
        let p = side.prefix();
        let n = |s: &str| format!("{p}{s}");
        let pts = [self.c(&n("hip")), self.c(&n("knee")), self.c(&n("ankle"))];
        let kl = ratio(
            (pts[1] - pts[0]).length(),
            (self.c0(&n("knee")) - self.c0(&n("hip"))).length(),
        );
        let out = DVec3::X * side.sign();
        let back = |z: f64| DVec3::Z * (-z * kl);
        let sections = along(
            &pts,
            DVec3::X,
            &[
                (0, 0.0, 0.080 * kl, 0.082 * kl, out * (0.004 * kl)),
                (0, 0.2, 0.076 * kl, 0.080 * kl, DVec3::ZERO),
                (0, 0.55, 0.066 * kl, 0.068 * kl, DVec3::ZERO),
                (0, 0.88, 0.053 * kl, 0.055 * kl, DVec3::ZERO),
                (0, 1.0, 0.049 * kl, 0.052 * kl, DVec3::ZERO),
                (1, 0.28, 0.050 * kl, 0.056 * kl, back(0.008)),
                (1, 0.7, 0.038 * kl, 0.040 * kl, DVec3::ZERO),
                (1, 1.0, 0.033 * kl, 0.034 * kl, DVec3::ZERO),
            ],
        );
        let s = arc_lengths(&pts);
        let bands = Bands {
            bands: vec![
                (jid("sacroiliac"), f64::NEG_INFINITY),
                (jid(&n("hip")), 0.0),
                (jid(&n("knee")), s[1]),
                (jid(&n("ankle")), s[2]),
            ],
            width: 0.05 * kl,
        };
        self.b.tube(
            &Tube {
                sections,
                around: 24,
                along: 4,
                exponent: 2.0,
                start: Cap {
                    depth: 0.06 * kl,
                    rings: 3,
                },
                end: Cap {
                    depth: 0.025 * kl,
                    rings: 2,
                },
                axis: DVec3::NEG_Y,
            },
            &move |q: DVec3| bands.weights(polyline_param(&pts, q)),
        );
    }

    fn foot(&mut self, side: Side) {
        let p = side.prefix();
        let n = |s: &str| format!("{p}{s}");
        let ankle = self.c(&n("ankle"));
        let sub = self.c(&n("subtalar"));
        let midt = self.c(&n("midtarsal"));
        let meta = self.c(&n("metatarsal"));
        let kf = ratio(
            (meta - ankle).length(),
            (self.c0(&n("metatarsal")) - self.c0(&n("ankle"))).length(),
        );
        // The sole lies on the lowest of the foot joints; the foot runs from behind the ankle
        // to past the ball (the metatarsal joint).
        let sole = sub.y.min(midt.y).min(meta.y);
        let fwd = DVec3::new(meta.x - ankle.x, 0.0, meta.z - ankle.z).normalize_or(DVec3::Z);
        let up = DVec3::Y;
        let out = fwd.cross(up) * -side.sign(); // toward the body's outside
        let at = |base: DVec3, dz: f64, h: f64, dx: f64| {
            DVec3::new(base.x, sole, base.z) + fwd * (dz * kf) + up * (h * kf) + out * (dx * kf)
        };
        let sec = |c: DVec3, hw: f64, hh: f64| Section {
            c,
            u: out * (hw * kf),
            v: up * (hh * kf),
        };
        let sections = vec![
            sec(at(ankle, -0.025, 0.036, 0.000), 0.031, 0.036),
            sec(at(ankle, 0.000, 0.046, 0.000), 0.036, 0.046),
            sec(at(midt, -0.035, 0.040, 0.002), 0.040, 0.040),
            sec(at(midt, 0.010, 0.030, 0.004), 0.043, 0.030),
            sec(at(meta, 0.000, 0.019, 0.004), 0.046, 0.019),
            sec(at(meta, 0.040, 0.013, 0.000), 0.042, 0.013),
        ];
        let s = |c: DVec3| (c - ankle).dot(fwd);
        let bands = Bands {
            bands: vec![
                (jid(&n("ankle")), f64::NEG_INFINITY),
                (jid(&n("subtalar")), s(sub)),
                (jid(&n("midtarsal")), s(midt)),
                (jid(&n("metatarsal")), s(meta)),
            ],
            width: 0.03 * kf,
        };
        self.b.tube(
            &Tube {
                sections,
                around: 20,
                along: 4,
                exponent: 2.6,
                start: Cap {
                    depth: 0.028 * kf,
                    rings: 3,
                },
                end: Cap {
                    depth: 0.025 * kf,
                    rings: 3,
                },
                axis: fwd,
            },
            &move |q: DVec3| bands.weights(s(q)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_partition_unity_and_blend() {
        let b = Bands {
            bands: vec![(1, f64::NEG_INFINITY), (2, 0.0), (3, 0.1)],
            width: 0.02,
        };
        for i in -50..=50 {
            let s = i as f64 * 0.005;
            let w = b.weights(s);
            let sum: f64 = w.iter().map(|x| x.1).sum();
            assert!((sum - 1.0).abs() < 1e-9, "{s}: {w:?}");
        }
        assert_eq!(b.weights(-0.5), vec![(1, 1.0)]);
        assert_eq!(b.weights(0.05), vec![(2, 1.0)]);
        assert_eq!(b.weights(0.5), vec![(3, 1.0)]);
        let at_joint = b.weights(0.0);
        assert!((at_joint[0].1 - 0.5).abs() < 1e-9, "{at_joint:?}");
    }

    #[test]
    fn polyline_param_extends_past_the_ends() {
        let pts = [DVec3::ZERO, DVec3::NEG_Y, DVec3::new(0.0, -2.0, 0.0)];
        assert!((polyline_param(&pts, DVec3::new(0.3, 0.5, 0.0)) + 0.5).abs() < 1e-12);
        assert!((polyline_param(&pts, DVec3::new(0.3, -1.5, 0.0)) - 1.5).abs() < 1e-12);
        assert!((polyline_param(&pts, DVec3::new(0.0, -2.5, 0.1)) - 2.5).abs() < 1e-12);
    }
}
