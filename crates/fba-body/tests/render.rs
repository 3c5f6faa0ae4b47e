//! The software renderer: where the default body lands in the front and side views, a posed arm
//! changing the silhouette, determinism, PNG output and limits.

use fba_body::default_body::default_mesh;
use fba_body::pose::forward_kinematics;
use fba_body::render::{
    BACKGROUND, FLOOR, Framing, GROUND_LINE, GUTTER, RenderError, RgbImage, SnapshotOptions,
    sample_frames, snapshot,
};
use fba_body::{Pose, skeleton::Skeleton};
use fba_core::{BapFrame, BapId};

const H: u32 = 360;

fn pose_with(baps: &[(&str, i32)]) -> Pose {
    let mut f = BapFrame::new(0);
    for &(name, v) in baps {
        f.set(
            BapId::from_name(name).unwrap_or_else(|| panic!("{name}")),
            v,
        );
    }
    forward_kinematics(&Skeleton::hanim(), &f)
}

fn draw(poses: &[Pose], columns: usize) -> RgbImage {
    let opts = SnapshotOptions {
        view_height: H,
        columns,
        ..Default::default()
    };
    snapshot(default_mesh(), &Skeleton::hanim(), poses, &opts).unwrap()
}

fn near(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
    a.iter()
        .zip(b)
        .all(|(&x, y)| (i32::from(x) - i32::from(y)).abs() <= tol)
}

fn is_body(c: [u8; 3]) -> bool {
    ![BACKGROUND, FLOOR, GROUND_LINE, GUTTER]
        .iter()
        .any(|&k| near(c, k, 14))
}

/// Columns `[from, to)` of `img` whose pixels in row `y` are body, as (first, last).
fn body_span(img: &RgbImage, y: u32, from: u32, to: u32) -> Option<(u32, u32)> {
    let xs: Vec<u32> = (from..to)
        .filter(|&x| is_body(img.get(x, y).unwrap()))
        .collect();
    Some((*xs.first()?, *xs.last()?))
}

/// Runs of gutter colour along the top row: the separators between views and frames.
fn gutter_runs(img: &RgbImage) -> Vec<(u32, u32)> {
    let mut runs = Vec::new();
    let mut x = 0;
    while x < img.width {
        if img.get(x, 0) == Some(GUTTER) {
            let start = x;
            while x < img.width && img.get(x, 0) == Some(GUTTER) {
                x += 1;
            }
            runs.push((start, x));
        } else {
            x += 1;
        }
    }
    runs
}

/// The row of the ground line (y = 0) and pixels per metre, read off a front view holding the
/// default posture in columns `[from, to)`.
fn vertical_scale(img: &RgbImage, from: u32, to: u32) -> (f64, f64) {
    let ground = (0..img.height)
        .filter(|&y| img.get(from + 1, y) == Some(GROUND_LINE))
        .map(f64::from)
        .sum::<f64>()
        / (0..img.height)
            .filter(|&y| img.get(from + 1, y) == Some(GROUND_LINE))
            .count() as f64;
    let top = (0..img.height)
        .find(|&y| body_span(img, y, from, to).is_some())
        .unwrap();
    let height = f64::from(default_mesh().bounds().unwrap().1[1]);
    (ground, (ground - f64::from(top)) / height)
}

fn row_of(ground: f64, scale: f64, y: f64) -> u32 {
    (ground - y * scale).round() as u32
}

#[test]
fn the_default_posture_in_front_and_side_view() {
    let img = draw(&[pose_with(&[])], 1);
    let runs = gutter_runs(&img);
    assert_eq!(
        runs.len(),
        1,
        "one separator between the two views: {runs:?}"
    );
    let sep = runs[0].0;
    assert_eq!(runs[0].1 - sep, 1);
    assert!((0..img.height).all(|y| img.get(sep, y) == Some(GUTTER)));
    for (x, y) in [(0, 0), (sep - 1, 0), (sep + 1, 0), (img.width - 1, 0)] {
        assert_eq!(img.get(x, y), Some(BACKGROUND), "corner ({x}, {y})");
    }
    let (ground, scale) = vertical_scale(&img, 0, sep);
    // Pixels per metre: 90 % of the view for the body's 1.77 m.
    assert!((scale - 0.9 * f64::from(H) / 1.766).abs() < 6.0, "{scale}");
    assert!(ground > f64::from(H) * 0.9, "{ground}");
    // The head is at the top, in the middle of the front view.
    let top = (0..img.height)
        .find(|&y| body_span(&img, y, 0, sep).is_some())
        .unwrap();
    assert!(top < H / 10, "{top}");
    let (l, r) = body_span(&img, top + 3, 0, sep).unwrap();
    let centre = f64::from(l + r) / 2.0;
    assert!(
        (centre - f64::from(sep) / 2.0).abs() < 0.05 * f64::from(sep),
        "{centre}"
    );
    // The feet reach the ground line.
    let bottom = (0..img.height)
        .rev()
        .find(|&y| body_span(&img, y, 0, sep).is_some())
        .unwrap();
    assert!(
        (f64::from(bottom) - ground).abs() < 3.0,
        "{bottom} vs {ground}"
    );
    // Front view: the body's left arm (warm) is on the picture's right, its right (cool) on
    // the left.
    let y = row_of(ground, scale, 1.2);
    let (l, r) = body_span(&img, y, 0, sep).unwrap();
    let (cl, cr) = (img.get(l + 2, y).unwrap(), img.get(r - 2, y).unwrap());
    assert!(cr[0] > cr[2] && cl[2] > cl[0], "{cl:?} {cr:?}");
    // Arms at the sides: about 0.5 m across at the elbows.
    let width = f64::from(r - l) / scale;
    assert!((0.42..0.56).contains(&width), "{width}");
    // Side view: the body faces left. The feet reach further forward (left) of the shin than
    // behind it.
    let (shin_l, shin_r) =
        body_span(&img, row_of(ground, scale, 0.25), sep + 1, img.width).unwrap();
    let (foot_l, foot_r) =
        body_span(&img, row_of(ground, scale, 0.012), sep + 1, img.width).unwrap();
    let shin = f64::from(shin_l + shin_r) / 2.0;
    let ahead = shin - f64::from(foot_l);
    let behind = f64::from(foot_r) - shin;
    assert!(
        ahead > behind + 0.05 * scale,
        "ahead {ahead} px, behind {behind} px"
    );
    // And the nose is at the front of the head.
    let (head_l, head_r) =
        body_span(&img, row_of(ground, scale, 1.62), sep + 1, img.width).unwrap();
    let (neck_l, neck_r) =
        body_span(&img, row_of(ground, scale, 1.53), sep + 1, img.width).unwrap();
    assert!(
        head_l + 5 < neck_l && head_r >= neck_r,
        "{head_l}..{head_r} {neck_l}..{neck_r}"
    );
}

#[test]
fn an_abducted_arm_changes_the_silhouette() {
    let poses = [pose_with(&[]), pose_with(&[("l_shoulder_abduct", 157_080)])];
    let img = draw(&poses, 2);
    let path = std::env::temp_dir().join("fba-render-abduct.png");
    img.save_png(&path).unwrap();
    eprintln!("wrote {}", path.display());
    // Runs along the top: separator, gutter, separator.
    let runs = gutter_runs(&img);
    assert_eq!(runs.len(), 3, "{runs:?}");
    let front0 = (0, runs[0].0);
    let front1 = (runs[1].1, runs[2].0);
    assert_eq!(
        front0.1 - front0.0,
        front1.1 - front1.0,
        "same framing for both frames"
    );
    let (ground, scale) = vertical_scale(&img, front0.0, front0.1);
    let span = |front: (u32, u32), y: f64| {
        let (l, r) = body_span(&img, row_of(ground, scale, y), front.0, front.1).unwrap();
        (f64::from(l - front.0), f64::from(r - front.0))
    };
    // At shoulder height the left arm now reaches 0.55 m further to the picture's right; the
    // right side is unchanged.
    let (l0, r0) = span(front0, 1.43);
    let (l1, r1) = span(front1, 1.43);
    assert!(r1 - r0 > 0.55 * scale, "{r0} -> {r1}");
    assert!((l1 - l0).abs() <= 1.0, "{l0} -> {l1}");
    // At y = 1.0 the hanging forearm is gone: the torso is the right edge there.
    let (_, r0) = span(front0, 1.0);
    let (_, r1) = span(front1, 1.0);
    assert!(r0 - r1 > 0.04 * scale, "{r0} -> {r1}");
}

#[test]
fn output_is_deterministic_and_writes_as_png() {
    let poses = [pose_with(&[("r_elbow_flexion", 100_000)])];
    let a = draw(&poses, 1);
    let b = draw(&poses, 1);
    assert_eq!(a, b);
    let png = a.to_png().unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let decoder = png::Decoder::new(std::io::Cursor::new(png));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (a.width, a.height));
    assert_eq!(&buf[..info.buffer_size()], &a.pixels[..]);
}

#[test]
fn a_region_frames_a_close_up_of_the_hand() {
    let opts = SnapshotOptions {
        view_height: 200,
        framing: Framing::Region {
            min: [0.12, 0.62, -0.15],
            max: [0.28, 0.92, 0.1],
        },
        ..Default::default()
    };
    let img = snapshot(default_mesh(), &Skeleton::hanim(), &[pose_with(&[])], &opts).unwrap();
    let body = img
        .pixels
        .chunks_exact(3)
        .filter(|c| is_body([c[0], c[1], c[2]]))
        .count();
    let all = (img.width * img.height) as usize;
    assert!(body > all / 10 && body < all * 9 / 10, "{body} of {all}");
}

#[test]
fn limits_and_frame_sampling() {
    let skel = Skeleton::hanim();
    let m = default_mesh();
    let ok = SnapshotOptions::default();
    assert!(matches!(
        snapshot(m, &skel, &[], &ok),
        Err(RenderError::NoFrames)
    ));
    let p = [pose_with(&[])];
    for bad in [
        SnapshotOptions {
            view_height: 0,
            ..ok
        },
        SnapshotOptions {
            supersample: 9,
            ..ok
        },
    ] {
        assert!(matches!(
            snapshot(m, &skel, &p, &bad),
            Err(RenderError::Limit(_))
        ));
    }
    let many = vec![pose_with(&[]); 257];
    assert!(matches!(
        snapshot(m, &skel, &many, &ok),
        Err(RenderError::Limit(_))
    ));
    assert_eq!(sample_frames(10, 4), vec![0, 3, 6, 9]);
    assert_eq!(sample_frames(3, 10), vec![0, 1, 2]);
    assert_eq!(sample_frames(5, 1), vec![0]);
    assert!(sample_frames(0, 4).is_empty());
}
