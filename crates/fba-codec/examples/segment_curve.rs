//! Bit rate against the quantiser, Q = 1..31, of segment mode and predictive mode on the shared
//! full-body corpus (the 27 Bandai Namco clips, 30 fps), beside the published sign-language
//! figures of segment (DCT) mode (EVALUATION.md: 12.08 kbps at Q = 1 to 3.33 kbps at Q = 31,
//! 20 fps). kbps = 8 · Σ bytes / Σ duration / 1000. Writes the SVG figure when given a path.
//!
//! ```sh
//! cargo run -p fba-codec --release --example segment_curve -- docs/figures/segment_kbps_q.svg
//! ```

use fba_codec::segment::{SegmentConfig, encode_segments};
use fba_codec::{EncoderConfig, encode};
use fba_core::frame::hold_absent;
use fba_formats::read_bvh_from;
use fba_formats::retarget::{RetargetOptions, bvh_to_bap};
use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh/bandai_namco");
    let Ok(rd) = std::fs::read_dir(&dir) else {
        eprintln!("skipped: {} not found", dir.display());
        return;
    };
    let mut paths: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.retain(|p| p.extension().is_some_and(|e| e == "bvh"));
    paths.sort();
    let clips: Vec<_> = paths
        .iter()
        .map(|p| {
            let src =
                read_bvh_from(std::io::BufReader::new(std::fs::File::open(p).unwrap())).unwrap();
            let r = bvh_to_bap(&src, &RetargetOptions::default()).unwrap();
            (hold_absent(&r.frames), r.fps)
        })
        .collect();
    let seconds: f64 = clips.iter().map(|(f, fps)| f.len() as f64 / fps).sum();
    println!("{} clips, {:.1} s", clips.len(), seconds);
    println!("Q   segment kbps   predictive kbps");
    let mut rows = Vec::new();
    for q in 1..=31u8 {
        let (mut seg, mut pred) = (0usize, 0usize);
        for (frames, fps) in &clips {
            let s = SegmentConfig {
                bap_quant: q,
                frame_rate: *fps,
                ..Default::default()
            };
            seg += encode_segments(frames, &s).unwrap().0.len();
            let p = EncoderConfig {
                bap_quant: q,
                frame_rate: *fps,
                ..Default::default()
            };
            pred += encode(frames, &p).unwrap().0.len();
        }
        let (ks, kp) = (
            8.0 * seg as f64 / seconds / 1000.0,
            8.0 * pred as f64 / seconds / 1000.0,
        );
        println!("{q:>2}  {ks:>12.2}  {kp:>16.2}");
        rows.push((q, ks, kp));
    }
    if let Some(out) = std::env::args().nth(1) {
        std::fs::write(&out, svg(&rows)).unwrap();
        println!("wrote {out}");
    }
}

/// A plain SVG line chart: kbps (log scale) against Q.
fn svg(rows: &[(u8, f64, f64)]) -> String {
    let (w, h, l, r, t, b) = (640.0, 420.0, 60.0, 20.0, 40.0, 50.0);
    let (ymin, ymax) = (1.0f64, 100.0f64);
    let x = |q: f64| l + (q - 1.0) / 30.0 * (w - l - r);
    let y = |k: f64| {
        t + (ymax.log10() - k.max(ymin).log10()) / (ymax.log10() - ymin.log10()) * (h - t - b)
    };
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(
        s,
        r#"<rect width="{w}" height="{h}" fill="white"/><text x="{}" y="20" text-anchor="middle" font-size="14">kbit/s against bap_quant: fba on the 27 Bandai Namco clips (30 fps) and the published sign-language DCT figures (20 fps)</text>"#,
        w / 2.0
    );
    for k in [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0] {
        let _ = write!(
            s,
            r##"<line x1="{l}" x2="{}" y1="{y0}" y2="{y0}" stroke="#ddd"/><text x="{}" y="{}" text-anchor="end">{k}</text>"##,
            w - r,
            l - 6.0,
            y(k) + 4.0,
            y0 = y(k)
        );
    }
    for q in [1, 4, 8, 12, 16, 20, 24, 28, 31] {
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{q}</text>"#,
            x(q as f64),
            h - b + 18.0
        );
    }
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">bap_quant Q</text><text x="14" y="{}" transform="rotate(-90 14 {})" text-anchor="middle">kbit/s (log)</text>"#,
        (w + l) / 2.0,
        h - 12.0,
        h / 2.0,
        h / 2.0
    );
    let line = |pts: Vec<(f64, f64)>, color: &str, dash: &str| {
        let d: Vec<String> = pts
            .iter()
            .map(|&(q, k)| format!("{:.1},{:.1}", x(q), y(k)))
            .collect();
        format!(
            r#"<polyline fill="none" stroke="{color}" stroke-width="2" stroke-dasharray="{dash}" points="{}"/>"#,
            d.join(" ")
        )
    };
    s += &line(
        rows.iter().map(|&(q, k, _)| (q as f64, k)).collect(),
        "#8c00aa",
        "",
    );
    s += &line(
        rows.iter().map(|&(q, _, k)| (q as f64, k)).collect(),
        "#0040ff",
        "",
    );
    s += &line(vec![(1.0, 12.08), (31.0, 3.33)], "#e07000", "6,4");
    let legend = [
        ("#8c00aa", "fba segment mode (this corpus)"),
        ("#0040ff", "fba predictive mode (this corpus)"),
        (
            "#e07000",
            "published DCT mode, sign language, 20 fps (end points only)",
        ),
    ];
    for (i, (c, name)) in legend.iter().enumerate() {
        let yy = t + 14.0 + 16.0 * i as f64;
        let _ = write!(
            s,
            r#"<line x1="{}" x2="{}" y1="{yy}" y2="{yy}" stroke="{c}" stroke-width="2"/><text x="{}" y="{}">{name}</text>"#,
            w - 330.0,
            w - 305.0,
            w - 300.0,
            yy + 4.0
        );
    }
    s + "</svg>\n"
}
