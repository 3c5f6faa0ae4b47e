//! Pictures of a moving body, drawn in software: `fba snapshot`'s engine.
//!
//! A quick look at a motion should need no GPU, no display and no viewer, and should come out
//! the same on every machine, so fba rasterises the skinned mesh itself: orthographic
//! projection, a z-buffer, back faces culled, Lambert shading of interpolated vertex normals
//! under one directional light, supersampled and box-filtered. [`snapshot`] draws each given
//! pose twice, side by side — the **front view** (camera in front of the body, at +Z, looking
//! back along −Z: the body's left is on the picture's right) and the **side view** (camera at
//! the body's left, +X, looking along −X: the body faces the picture's left) — and lays the
//! frames out left to right, top to bottom, in a grid of thin gutters. No labels.
//!
//! Framing is fixed across frames (by default it fits the bounding box of the whole motion and
//! the ground, y = 0, drawn as a line over a slightly darker floor), so motion through space
//! shows. Limbs are tinted by side: the body's left warm, its right cool, the rest neutral.
//! Output is deterministic: the same inputs give the same bytes.

use crate::mesh::{Mesh, normals_of};
use crate::pose::Pose;
use crate::skeleton::{Skeleton, default_joints};
use crate::skin::skin;
use std::io::Write;
use std::path::Path;

/// Most poses one snapshot draws.
pub const MAX_FRAMES: usize = 256;
/// Largest [`SnapshotOptions::view_height`], pixels.
pub const MAX_VIEW_HEIGHT: u32 = 4096;
/// Most pixels a snapshot may have (width × height).
pub const MAX_PIXELS: u64 = 1 << 26;
/// Largest [`SnapshotOptions::supersample`].
pub const MAX_SUPERSAMPLE: u32 = 4;

/// Background of a view.
pub const BACKGROUND: [u8; 3] = [244, 244, 240];
/// Below the ground line.
pub const FLOOR: [u8; 3] = [226, 225, 219];
/// The ground line.
pub const GROUND_LINE: [u8; 3] = [110, 110, 106];
/// Between views and frames.
pub const GUTTER: [u8; 3] = [196, 199, 205];

const SKIN_CENTRE: [f32; 3] = [206.0, 196.0, 182.0];
const SKIN_LEFT: [f32; 3] = [220.0, 168.0, 136.0];
const SKIN_RIGHT: [f32; 3] = [150.0, 172.0, 210.0];
const AMBIENT: f32 = 0.30;
const DIFFUSE: f32 = 0.70;
/// Light direction in view coordinates (right, up, toward the camera): from the upper left,
/// in front.
const LIGHT: [f32; 3] = [-0.45, 0.62, 0.64];
/// Margin above and below the framed box, as a fraction of the view height.
const MARGIN: f64 = 0.05;

/// An 8-bit RGB picture, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width × height` RGB triples, row by row from the top.
    pub pixels: Vec<u8>,
}

impl RgbImage {
    /// A `width × height` picture filled with `colour`.
    pub fn new(width: u32, height: u32, colour: [u8; 3]) -> RgbImage {
        RgbImage {
            width,
            height,
            pixels: colour.repeat(width as usize * height as usize),
        }
    }

    /// The colour at column `x`, row `y` (`None` outside).
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]])
    }

    fn put(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            self.pixels[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Writes the picture as PNG (8-bit RGB).
    pub fn write_png<W: Write>(&self, w: W) -> Result<(), RenderError> {
        let mut enc = png::Encoder::new(w, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let png_err = |e: png::EncodingError| RenderError::Png(e.to_string());
        let mut writer = enc.write_header().map_err(png_err)?;
        writer.write_image_data(&self.pixels).map_err(png_err)?;
        writer.finish().map_err(png_err)
    }

    /// The PNG file's bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, RenderError> {
        let mut v = Vec::new();
        self.write_png(&mut v)?;
        Ok(v)
    }

    /// Writes the PNG file at `path`.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<(), RenderError> {
        let f = std::fs::File::create(path)?;
        let mut w = std::io::BufWriter::new(f);
        self.write_png(&mut w)?;
        w.flush()?;
        Ok(())
    }
}

/// Why a snapshot could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No pose to draw.
    #[error("no frame to draw")]
    NoFrames,
    /// Options out of range, or a picture beyond the limits.
    #[error("{0}")]
    Limit(String),
    /// The PNG encoder failed.
    #[error("PNG: {0}")]
    Png(String),
    /// Writing the file failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Which box of space each view shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Framing {
    /// The bounding box of the whole motion (every drawn pose) and the ground: the body moves
    /// through a fixed frame.
    Fixed,
    /// The same scale, but each frame centred horizontally on its root: for motions that
    /// travel far.
    FollowRoot,
    /// A given box (world coordinates, metres): a close-up, e.g. of a hand.
    Region {
        /// Lowest corner.
        min: [f64; 3],
        /// Highest corner.
        max: [f64; 3],
    },
}

/// How [`snapshot`] draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SnapshotOptions {
    /// Height of every view, pixels (1 ..= [`MAX_VIEW_HEIGHT`]).
    pub view_height: u32,
    /// Frames per row of the grid (at least 1).
    pub columns: usize,
    /// Samples per pixel along each axis (1 ..= [`MAX_SUPERSAMPLE`]).
    pub supersample: u32,
    /// Which box of space the views show.
    pub framing: Framing,
}

impl Default for SnapshotOptions {
    fn default() -> Self {
        SnapshotOptions {
            view_height: 360,
            columns: 4,
            supersample: 3,
            framing: Framing::Fixed,
        }
    }
}

/// A camera of the two views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// At +Z looking along −Z: screen right is +X.
    Front,
    /// At +X looking along −X: screen right is −Z.
    Side,
}

impl View {
    /// Screen-horizontal coordinate of a world point.
    fn h(self, p: [f32; 3]) -> f32 {
        match self {
            View::Front => p[0],
            View::Side => -p[2],
        }
    }
    /// Distance toward the camera.
    fn depth(self, p: [f32; 3]) -> f32 {
        match self {
            View::Front => p[2],
            View::Side => p[0],
        }
    }
    /// World direction toward the camera.
    fn toward(self) -> [f32; 3] {
        match self {
            View::Front => [0.0, 0.0, 1.0],
            View::Side => [1.0, 0.0, 0.0],
        }
    }
    /// World direction of screen right.
    fn right(self) -> [f32; 3] {
        match self {
            View::Front => [1.0, 0.0, 0.0],
            View::Side => [0.0, 0.0, -1.0],
        }
    }
}

/// `n` frame indices spread evenly over `0..count`, first and last included (all of them when
/// `n ≥ count`; the first alone when `n == 1`).
pub fn sample_frames(count: usize, n: usize) -> Vec<usize> {
    if count == 0 || n == 0 {
        return Vec::new();
    }
    if n >= count {
        return (0..count).collect();
    }
    if n == 1 {
        return vec![0];
    }
    (0..n)
        .map(|k| ((k as f64) * (count - 1) as f64 / (n - 1) as f64).round() as usize)
        .collect()
}

/// Where a view's box lands on its panel.
#[derive(Clone, Copy, Debug)]
struct Frame {
    /// Pixels per metre.
    scale: f64,
    /// World horizontal coordinate at the panel's left edge (before the per-frame shift).
    h0: f64,
    /// World height at the panel's top edge.
    y_top: f64,
    /// Panel width, pixels.
    width: u32,
}

/// Draws `poses` of the body (`mesh` bound to `skel`) in front and side view, frame by frame
/// in a grid (see the module docs). `poses` are typically [`crate::forward_kinematics`] of the
/// frames picked by [`sample_frames`].
pub fn snapshot(
    mesh: &Mesh,
    skel: &Skeleton,
    poses: &[Pose],
    opts: &SnapshotOptions,
) -> Result<RgbImage, RenderError> {
    if poses.is_empty() {
        return Err(RenderError::NoFrames);
    }
    if poses.len() > MAX_FRAMES {
        return Err(RenderError::Limit(format!(
            "{} frames, more than the {MAX_FRAMES} a snapshot draws",
            poses.len()
        )));
    }
    if !(1..=MAX_VIEW_HEIGHT).contains(&opts.view_height) {
        return Err(RenderError::Limit(format!(
            "view height {} is not in 1..={MAX_VIEW_HEIGHT}",
            opts.view_height
        )));
    }
    if !(1..=MAX_SUPERSAMPLE).contains(&opts.supersample) {
        return Err(RenderError::Limit(format!(
            "supersampling {} is not in 1..={MAX_SUPERSAMPLE}",
            opts.supersample
        )));
    }
    let skinned: Vec<Vec<[f32; 3]>> = poses.iter().map(|p| skin(mesh, skel, p)).collect();
    let roots: Vec<[f32; 3]> = poses
        .iter()
        .map(|p| {
            p.position
                .first()
                .map_or([0.0; 3], |r| r.as_vec3().to_array())
        })
        .collect();
    let h = opts.view_height;
    let frames = [View::Front, View::Side].map(|v| framing(v, &skinned, &roots, h, opts.framing));
    let gutter = (h / 60).max(3);
    let cell_w = frames[0].width + 1 + frames[1].width;
    let cols = opts.columns.clamp(1, poses.len());
    let rows = poses.len().div_ceil(cols);
    let width = cols as u64 * u64::from(cell_w) + (cols as u64 - 1) * u64::from(gutter);
    let height = rows as u64 * u64::from(h) + (rows as u64 - 1) * u64::from(gutter);
    if width * height > MAX_PIXELS || width > u64::from(u32::MAX) || height > u64::from(u32::MAX) {
        return Err(RenderError::Limit(format!(
            "a {width}×{height} picture is larger than the {MAX_PIXELS} pixels allowed"
        )));
    }
    let mut img = RgbImage::new(width as u32, height as u32, GUTTER);
    let tints = tints(mesh);
    for (i, (pos, root)) in skinned.iter().zip(&roots).enumerate() {
        let normals = normals_of(pos, &mesh.triangles);
        let x0 = (i % cols) as u32 * (cell_w + gutter);
        let y0 = (i / cols) as u32 * (h + gutter);
        let mut x = x0;
        for (view, frame) in [View::Front, View::Side].into_iter().zip(frames) {
            let shift = match opts.framing {
                Framing::FollowRoot => f64::from(view.h(*root)),
                _ => 0.0,
            };
            let panel = Panel {
                view,
                frame,
                shift,
                height: h,
                ss: opts.supersample,
            };
            panel.draw(mesh, pos, &normals, &tints, &mut img, x, y0);
            x += frame.width + 1;
        }
    }
    Ok(img)
}

/// The box a view shows and the panel it needs.
fn framing(
    view: View,
    skinned: &[Vec<[f32; 3]>],
    roots: &[[f32; 3]],
    height: u32,
    framing: Framing,
) -> Frame {
    let (mut hmin, mut hmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, 0.0f64, f64::MIN);
    match framing {
        Framing::Region { min, max } => {
            let corners = [min, max].map(|c| c.map(|v| v as f32));
            for c in corners {
                hmin = hmin.min(f64::from(view.h(c)));
                hmax = hmax.max(f64::from(view.h(c)));
            }
            ymin = min[1].min(max[1]);
            ymax = min[1].max(max[1]);
        }
        _ => {
            for (pos, root) in skinned.iter().zip(roots) {
                let shift = if framing == Framing::FollowRoot {
                    f64::from(view.h(*root))
                } else {
                    0.0
                };
                for &p in pos {
                    let hp = f64::from(view.h(p)) - shift;
                    if hp.is_finite() && p[1].is_finite() {
                        hmin = hmin.min(hp);
                        hmax = hmax.max(hp);
                        ymin = ymin.min(f64::from(p[1]));
                        ymax = ymax.max(f64::from(p[1]));
                    }
                }
            }
        }
    }
    if hmin > hmax || !hmin.is_finite() || !hmax.is_finite() {
        (hmin, hmax) = (-0.5, 0.5);
    }
    if ymax <= ymin || !ymax.is_finite() || !ymin.is_finite() {
        ymax = ymin + 1.0;
    }
    let hpx = f64::from(height);
    let mut scale = hpx * (1.0 - 2.0 * MARGIN) / (ymax - ymin);
    let max_w = 8.0 * hpx;
    if (hmax - hmin) * scale + 2.0 * MARGIN * hpx > max_w {
        scale = (max_w - 2.0 * MARGIN * hpx) / (hmax - hmin);
    }
    let content = (hmax - hmin) * scale;
    let width = (content + 2.0 * MARGIN * hpx)
        .max(0.3 * hpx)
        .ceil()
        .max(1.0);
    let pad = (width - content) / 2.0;
    let y_mid = (ymin + ymax) / 2.0;
    Frame {
        scale,
        h0: hmin - pad / scale,
        y_top: y_mid + hpx / 2.0 / scale,
        width: width as u32,
    }
}

/// Per-vertex colour: the side of the joint with the largest weight.
fn tints(mesh: &Mesh) -> Vec<[f32; 3]> {
    let joints = default_joints();
    (0..mesh.positions.len())
        .map(|i| {
            let (Some(js), Some(ws)) = (mesh.joints.get(i), mesh.weights.get(i)) else {
                return SKIN_CENTRE;
            };
            let mut best = 0;
            for k in 1..4 {
                if ws[k] > ws[best] {
                    best = k;
                }
            }
            // Limbs by side; the shoulder girdle belongs with the trunk.
            match joints.get(js[best] as usize).map(|j| j.name) {
                Some(n) if n.ends_with("clavicular") => SKIN_CENTRE,
                Some(n) if n.starts_with("l_") => SKIN_LEFT,
                Some(n) if n.starts_with("r_") => SKIN_RIGHT,
                _ => SKIN_CENTRE,
            }
        })
        .collect()
}

struct Panel {
    view: View,
    frame: Frame,
    shift: f64,
    height: u32,
    ss: u32,
}

impl Panel {
    /// Draws the body into the panel whose top-left pixel of `img` is (`x0`, `y0`).
    #[allow(clippy::too_many_arguments)]
    fn draw(
        &self,
        mesh: &Mesh,
        pos: &[[f32; 3]],
        normals: &[[f32; 3]],
        tints: &[[f32; 3]],
        img: &mut RgbImage,
        x0: u32,
        y0: u32,
    ) {
        let ss = self.ss as usize;
        let (w, h) = (self.frame.width as usize * ss, self.height as usize * ss);
        let s = self.frame.scale * ss as f64;
        let to_screen = |p: [f32; 3]| -> [f32; 3] {
            [
                ((f64::from(self.view.h(p)) - self.shift - self.frame.h0) * s) as f32,
                ((self.frame.y_top - f64::from(p[1])) * s) as f32,
                self.view.depth(p),
            ]
        };
        // Background, floor and ground line.
        let ground = (self.frame.y_top * s) as f32;
        let line = (1.5 * ss as f32).max(1.0);
        let mut colour: Vec<[f32; 3]> = (0..h)
            .map(|r| {
                let y = r as f32 + 0.5;
                let c = if (y - ground).abs() <= line / 2.0 {
                    GROUND_LINE
                } else if y > ground {
                    FLOOR
                } else {
                    BACKGROUND
                };
                c.map(f32::from)
            })
            .flat_map(|c| std::iter::repeat_n(c, w))
            .collect();
        let mut zbuf = vec![f32::NEG_INFINITY; w * h];
        let screen: Vec<[f32; 3]> = pos.iter().map(|&p| to_screen(p)).collect();
        let toward = self.view.toward();
        let right = self.view.right();
        let norm = (LIGHT[0] * LIGHT[0] + LIGHT[1] * LIGHT[1] + LIGHT[2] * LIGHT[2]).sqrt();
        // The light in world coordinates.
        let light: [f32; 3] = std::array::from_fn(|k| {
            (LIGHT[0] * right[k] + LIGHT[1] * [0.0, 1.0, 0.0][k] + LIGHT[2] * toward[k]) / norm
        });
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| i as usize);
            let (Some(&pa), Some(&pb), Some(&pc)) = (screen.get(a), screen.get(b), screen.get(c))
            else {
                continue;
            };
            // Back faces: the world-space normal looks away from the camera.
            let (wa, wb, wc) = (pos[a], pos[b], pos[c]);
            let e1 = [wb[0] - wa[0], wb[1] - wa[1], wb[2] - wa[2]];
            let e2 = [wc[0] - wa[0], wc[1] - wa[1], wc[2] - wa[2]];
            let n = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            if dot(n, toward) <= 0.0 {
                continue;
            }
            let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (pb[1] - pa[1]);
            if area == 0.0 || !area.is_finite() {
                continue;
            }
            let xmin = pa[0].min(pb[0]).min(pc[0]).floor().max(0.0) as usize;
            let xmax = (pa[0].max(pb[0]).max(pc[0]).ceil().min(w as f32)).max(0.0) as usize;
            let ymin = pa[1].min(pb[1]).min(pc[1]).floor().max(0.0) as usize;
            let ymax = (pa[1].max(pb[1]).max(pc[1]).ceil().min(h as f32)).max(0.0) as usize;
            let edge = |p: [f32; 3], q: [f32; 3], x: f32, y: f32| {
                (q[0] - p[0]) * (y - p[1]) - (x - p[0]) * (q[1] - p[1])
            };
            for py in ymin..ymax {
                let y = py as f32 + 0.5;
                for px in xmin..xmax {
                    let x = px as f32 + 0.5;
                    let b0 = edge(pb, pc, x, y) / area;
                    let b1 = edge(pc, pa, x, y) / area;
                    let b2 = edge(pa, pb, x, y) / area;
                    if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                        continue;
                    }
                    let z = b0 * pa[2] + b1 * pb[2] + b2 * pc[2];
                    let i = py * w + px;
                    if z <= zbuf[i] {
                        continue;
                    }
                    zbuf[i] = z;
                    let (na, nb, nc) = (normals[a], normals[b], normals[c]);
                    let nrm: [f32; 3] =
                        std::array::from_fn(|k| b0 * na[k] + b1 * nb[k] + b2 * nc[k]);
                    let len = dot(nrm, nrm).sqrt().max(1e-12);
                    let lambert = (dot(nrm, light) / len).max(0.0);
                    let shade = AMBIENT + DIFFUSE * lambert;
                    let (ta, tb, tc) = (tints[a], tints[b], tints[c]);
                    colour[i] =
                        std::array::from_fn(|k| (b0 * ta[k] + b1 * tb[k] + b2 * tc[k]) * shade);
                }
            }
        }
        // Box filter down to the panel's pixels.
        let inv = 1.0 / (ss * ss) as f32;
        for r in 0..self.height as usize {
            for col in 0..self.frame.width as usize {
                let mut acc = [0f32; 3];
                for dy in 0..ss {
                    for dx in 0..ss {
                        let c = colour[(r * ss + dy) * w + col * ss + dx];
                        acc.iter_mut().zip(c).for_each(|(a, v)| *a += v);
                    }
                }
                let px = acc.map(|v| (v * inv).round().clamp(0.0, 255.0) as u8);
                img.put(x0 + col as u32, y0 + r as u32, px);
            }
        }
    }
}
