//! Embeds the browser viewer (`viewer/` at the workspace root) in the `fba` binary, so that
//! `fba serve` serves it from any directory.
//!
//! The viewer's own files (`index.html`, `*.js`, `*.css` directly in `viewer/`) are always
//! embedded. three.js comes from npm (`viewer/package-lock.json`) and lives in
//! `viewer/node_modules`, which a fresh clone does not have: when
//! `viewer/node_modules/three/build/three.module.js` exists, its build files and the addons the
//! page imports are embedded under `/three/`; otherwise the page at `/` is replaced by one that
//! says to run `npm ci --prefix viewer` and rebuild, so `cargo build` still works on a fresh
//! machine. The result is `$OUT_DIR/viewer_assets.rs`, a table `(url path, file, MIME type)`
//! included by `src/viewer_feed.rs`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// three.js files the page's import map points at: (path under `node_modules/three`, URL path).
const THREE_FILES: [(&str, &str); 7] = [
    ("build/three.module.js", "/three/three.module.js"),
    ("build/three.core.js", "/three/three.core.js"),
    (
        "examples/jsm/loaders/GLTFLoader.js",
        "/three/addons/loaders/GLTFLoader.js",
    ),
    (
        "examples/jsm/utils/BufferGeometryUtils.js",
        "/three/addons/utils/BufferGeometryUtils.js",
    ),
    (
        "examples/jsm/utils/SkeletonUtils.js",
        "/three/addons/utils/SkeletonUtils.js",
    ),
    (
        "examples/jsm/controls/OrbitControls.js",
        "/three/addons/controls/OrbitControls.js",
    ),
    (
        "examples/jsm/renderers/CSS2DRenderer.js",
        "/three/addons/renderers/CSS2DRenderer.js",
    ),
];

fn mime(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        _ => "application/octet-stream",
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let viewer = manifest.join("../../viewer");
    let three = viewer.join("node_modules/three");
    println!("cargo:rerun-if-changed={}", viewer.display());
    println!(
        "cargo:rerun-if-changed={}",
        three.join("package.json").display()
    );

    // (url path, absolute file, mime)
    let mut assets: Vec<(String, PathBuf, &'static str)> = Vec::new();
    let mut own: Vec<PathBuf> = std::fs::read_dir(&viewer)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    own.sort();
    for p in own {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !p.is_file() || !matches!(ext, "html" | "js" | "css" | "png" | "svg") {
            continue;
        }
        println!("cargo:rerun-if-changed={}", p.display());
        let name = p.file_name().and_then(|n| n.to_str()).expect("utf-8 name");
        assets.push((format!("/{name}"), p.clone(), mime(&p)));
    }
    let have_three = THREE_FILES.iter().all(|(f, _)| three.join(f).is_file());
    if have_three {
        for (file, url) in THREE_FILES {
            let p = three.join(file);
            println!("cargo:rerun-if-changed={}", p.display());
            assets.push((url.to_string(), p.clone(), mime(&p)));
        }
    } else {
        println!(
            "cargo:warning=viewer/node_modules/three is missing: `fba serve` will show a page \
             asking for `npm ci --prefix viewer` and a rebuild"
        );
    }

    let mut out = String::new();
    out.push_str(
        "/// The embedded viewer files: (URL path, bytes, MIME type). Written by build.rs.\n",
    );
    out.push_str("pub static ASSETS: &[(&str, &[u8], &str)] = &[\n");
    for (url, path, mime) in &assets {
        if url == "/index.html" && !have_three {
            continue;
        }
        let abs = path.canonicalize().expect("an existing file");
        writeln!(
            out,
            "    ({url:?}, include_bytes!({:?}), {mime:?}),",
            abs.display().to_string()
        )
        .expect("write to String");
    }
    if !have_three {
        writeln!(
            out,
            "    (\"/index.html\", {:?}.as_bytes(), \"text/html; charset=utf-8\"),",
            MISSING_THREE_PAGE
        )
        .expect("write to String");
    }
    out.push_str("];\n");
    writeln!(
        out,
        "/// Whether three.js was embedded (viewer/node_modules/three was present at build time).\n\
         #[allow(dead_code)] // only the tests read it\n\
         pub const HAVE_THREE: bool = {have_three};"
    )
    .expect("write to String");
    let dest =
        PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("viewer_assets.rs");
    std::fs::write(&dest, out).expect("write viewer_assets.rs");
}

/// The page served at `/` when the binary was built without three.js.
const MISSING_THREE_PAGE: &str = "<!doctype html>
<html lang=\"en\"><head><meta charset=\"utf-8\"><title>fba viewer: not built</title></head>
<body style=\"font-family: sans-serif; max-width: 40em; margin: 3em auto\">
<h1>The fba viewer was built without three.js</h1>
<p>This <code>fba</code> binary was built on a checkout without <code>viewer/node_modules</code>.
From the checkout, run</p>
<pre>npm ci --prefix viewer
cargo build --release</pre>
<p>and start <code>fba serve</code> again.</p>
<p id=\"status\" data-state=\"unbuilt\">viewer not built</p>
</body></html>
";
