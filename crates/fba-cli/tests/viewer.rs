//! The browser viewer end to end, with real components only: the `fba serve` binary on
//! loopback, two `fba client --publish` participants, and headless Debian Chromium driven over
//! the DevTools protocol. It checks what a person opening the page would see: the page connects,
//! both participants appear as bodies (their GLBs load and poses are applied), each with its own
//! body (one sent a BDP 1.25 times as tall), labels carry live kbps, the bodies move (two
//! screenshots differ where a body is), participants that leave disappear (their pixels go), the
//! page logs no error, and a page with a forged token shows the relay's refusal.
//!
//! Skips with a printed reason when Chromium is absent, or when the binary was built without
//! three.js (`viewer/node_modules` missing) outside CI; `scripts/test` installs both. Set
//! `FBA_VIEWER_SCREENSHOT=PATH` to keep the screenshot with both bodies.

use fba_body::{Bdp, Skeleton};
use fba_core::demo::{DemoBody, demo_motion};
use fba_formats::bap_text::{BapFile, WriteOptions, write_bap};
use serde_json::{Value, json};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const ROOM: &str = "viewer-test";
/// Bob's body is the default one scaled by this.
const TALL: f64 = 1.25;
/// The longest the page may take to show both bodies moving.
const PAGE_TIMEOUT: Duration = Duration::from_secs(90);
/// Screenshot size (CSS pixels, device scale 1).
const WIDTH: u32 = 960;
const HEIGHT: u32 = 600;
/// Rows of the status overlay, left out of the pixel checks (its text changes every frame).
const OVERLAY_ROWS: u32 = 60;

/// Children killed when the test ends, however it ends.
struct Procs(Vec<(String, Child)>);

impl Drop for Procs {
    fn drop(&mut self) {
        for (_, c) in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn chromium() -> Option<PathBuf> {
    let p = PathBuf::from("/usr/bin/chromium");
    if p.exists() {
        return Some(p);
    }
    std::env::var_os("PATH").and_then(|path| {
        std::env::split_paths(&path)
            .map(|d| d.join("chromium"))
            .find(|p| p.exists())
    })
}

fn fba() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fba"))
}

fn run_fba(args: &[&str]) -> String {
    let out = fba().args(args).output().expect("run fba");
    assert!(
        out.status.success(),
        "fba {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .expect("utf-8")
        .trim()
        .to_string()
}

fn spawn(procs: &mut Procs, name: &str, dir: &Path, cmd: &mut Command) {
    let log = |s: &str| std::fs::File::create(dir.join(format!("{name}.{s}"))).unwrap();
    let child = cmd
        .stdin(Stdio::null())
        .stdout(log("out"))
        .stderr(log("err"))
        .spawn()
        .unwrap_or_else(|e| panic!("start {name}: {e}"));
    procs.0.push((name.to_string(), child));
}

fn logs(dir: &Path) -> String {
    let mut s = String::new();
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("out" | "err")))
        .collect();
    files.sort();
    for p in files {
        let t = std::fs::read_to_string(&p).unwrap_or_default();
        let tail: String = t
            .lines()
            .rev()
            .take(15)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect::<Vec<_>>()
            .join("\n");
        s += &format!(
            "--- {} ---\n{tail}\n",
            p.file_name().unwrap().to_string_lossy()
        );
    }
    s
}

/// A GET over plain HTTP/1.1: (status, body).
fn http_get(port: u16, path: &str) -> std::io::Result<(u16, Vec<u8>)> {
    let mut s = TcpStream::connect(("127.0.0.1", port))?;
    s.set_read_timeout(Some(Duration::from_secs(10)))?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )?;
    let mut buf = Vec::new();
    s.read_to_end(&mut buf)?;
    let end = buf
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .ok_or_else(|| std::io::Error::other("no header end"))?;
    let head = String::from_utf8_lossy(&buf[..end]).to_string();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| std::io::Error::other(format!("bad status line {head:?}")))?;
    Ok((status, buf[end + 4..].to_vec()))
}

/// The DevTools protocol over the browser's WebSocket, one page session (flat mode).
struct Cdp {
    ws: tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>,
    next_id: u64,
    session: Option<String>,
    /// Every event received, in order.
    events: Vec<Value>,
}

impl Cdp {
    fn connect(url: &str) -> Cdp {
        let (ws, _) = tungstenite::connect(url).expect("connect to DevTools");
        if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        }
        Cdp {
            ws,
            next_id: 1,
            session: None,
            events: Vec::new(),
        }
    }

    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let mut msg = json!({"id": id, "method": method, "params": params});
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        self.ws
            .send(tungstenite::Message::text(msg.to_string()))
            .expect("send to DevTools");
        loop {
            let m = self.ws.read().expect("read from DevTools");
            let tungstenite::Message::Text(t) = m else {
                continue;
            };
            let v: Value = serde_json::from_str(t.as_str()).expect("DevTools sends JSON");
            if v["id"].as_u64() == Some(id) {
                if let Some(e) = v.get("error") {
                    panic!("DevTools {method}: {e}");
                }
                return v["result"].clone();
            }
            if v.get("method").is_some() {
                self.events.push(v);
            }
        }
    }

    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true}),
        );
        if let Some(e) = r.get("exceptionDetails") {
            panic!("evaluate {expr}: {e}");
        }
        r["result"]["value"].clone()
    }

    fn screenshot(&mut self) -> Image {
        let r = self.call("Page.captureScreenshot", json!({"format": "png"}));
        let b64 = r["data"].as_str().expect("screenshot data");
        let png = data_encoding::BASE64
            .decode(b64.as_bytes())
            .expect("base64");
        Image::from_png(&png)
    }

    /// Console errors, uncaught exceptions and error log entries seen so far.
    fn errors(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|e| match e["method"].as_str()? {
                "Runtime.consoleAPICalled" if e["params"]["type"] == "error" => {
                    Some(format!("console.error {}", e["params"]["args"]))
                }
                "Runtime.exceptionThrown" => {
                    Some(format!("exception {}", e["params"]["exceptionDetails"]))
                }
                "Log.entryAdded" if e["params"]["entry"]["level"] == "error" => {
                    Some(format!("log {}", e["params"]["entry"]))
                }
                _ => None,
            })
            .collect()
    }
}

/// An RGB screenshot.
struct Image {
    png: Vec<u8>,
    width: u32,
    height: u32,
    rgb: Vec<[u8; 3]>,
}

impl Image {
    fn from_png(png: &[u8]) -> Image {
        let mut dec = png::Decoder::new(png);
        dec.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = dec.read_info().expect("a PNG");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("PNG frame");
        let ch = info.color_type.samples();
        let rgb = buf[..info.buffer_size()]
            .chunks_exact(ch)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        Image {
            png: png.to_vec(),
            width: info.width,
            height: info.height,
            rgb,
        }
    }

    /// Pixels below the status overlay.
    fn scene(&self) -> impl Iterator<Item = [u8; 3]> + '_ {
        self.rgb[(OVERLAY_ROWS * self.width) as usize..]
            .iter()
            .copied()
    }
}

/// A skin-coloured pixel of the avatar in the first place (tint 0xd8c2a8 under white light):
/// red well above blue. The sky (0x1d2630), the floor tiles (0x5d666f, 0x454d55) and the labels
/// are all bluish or grey, so such pixels are a body.
fn warm(p: [u8; 3]) -> bool {
    p[0] > 90 && i32::from(p[0]) - i32::from(p[2]) > 25
}

fn differs(a: [u8; 3], b: [u8; 3]) -> bool {
    (0..3)
        .map(|k| (i32::from(a[k]) - i32::from(b[k])).abs())
        .sum::<i32>()
        > 40
}

/// The page's `window.fbaViewer`, polled until `done` holds or the time is up.
fn wait_for(cdp: &mut Cdp, dir: &Path, what: &str, done: impl Fn(&Value) -> bool) -> Value {
    let start = Instant::now();
    loop {
        let v = cdp.eval("JSON.stringify(window.fbaViewer ?? null)");
        let v: Value = serde_json::from_str(v.as_str().unwrap_or("null")).unwrap_or(Value::Null);
        if done(&v) {
            return v;
        }
        if start.elapsed() > PAGE_TIMEOUT {
            panic!(
                "the page did not show {what} within {PAGE_TIMEOUT:?}: fbaViewer = {v}\n\
                 page errors: {:?}\n{}",
                cdp.errors(),
                logs(dir)
            );
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

fn participant<'a>(v: &'a Value, name: &str) -> Option<&'a Value> {
    v["participants"]
        .as_array()?
        .iter()
        .find(|p| p["name"] == name)
}

#[test]
fn viewer_in_headless_chromium_shows_the_room_live() {
    let Some(chromium) = chromium() else {
        println!("skipped: no chromium (apt-get install chromium; scripts/test installs it)");
        return;
    };
    let dir = std::env::temp_dir().join(format!("fba-viewer-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut procs = Procs(Vec::new());

    // The relay, on a port of our choosing.
    let secret = dir.join("secret");
    std::fs::write(&secret, "viewer test secret, 32 bytes or more of it\n").unwrap();
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let listen = format!("127.0.0.1:{port}");
    spawn(
        &mut procs,
        "serve",
        &dir,
        fba()
            .args(["serve", "--listen", &listen, "--secret"])
            .arg(&secret),
    );
    let start = Instant::now();
    let index = loop {
        match http_get(port, "/") {
            Ok((200, body)) => break String::from_utf8_lossy(&body).into_owned(),
            Ok((code, _)) => panic!("GET / answered {code}\n{}", logs(&dir)),
            Err(_) if start.elapsed() < Duration::from_secs(20) => {
                std::thread::sleep(Duration::from_millis(100))
            }
            Err(e) => panic!("fba serve did not answer on {listen}: {e}\n{}", logs(&dir)),
        }
    };
    if index.contains("data-state=\"unbuilt\"") {
        let why = "fba was built without three.js: run `npm ci --prefix viewer` and rebuild";
        assert!(std::env::var_os("CI").is_none(), "{why}");
        println!("skipped: {why}");
        return;
    }
    assert!(index.contains("importmap"), "{index}");

    // Two participants publishing the demo motion, over and over.
    // Alice has the default body; Bob's motion comes with a body 1.25 times as tall
    // (tall.bdp.json beside tall.bap, which `fba client` sends).
    let frames = demo_motion(DemoBody::Full, 250, 25.0);
    let text = write_bap(
        &BapFile::new("demo", 25.0, frames),
        &WriteOptions::default(),
    )
    .unwrap();
    let motions = [dir.join("demo.bap"), dir.join("tall.bap")];
    for m in &motions {
        std::fs::write(m, &text).unwrap();
    }
    let mut tall = Skeleton::hanim();
    for j in 0..tall.len() {
        tall.set_centre(j, tall.centre(j) * TALL);
    }
    std::fs::write(
        dir.join("tall.bdp.json"),
        Bdp::from_skeleton("tall", &tall).to_json(),
    )
    .unwrap();
    let server = format!("ws://{listen}");
    let token = |name: &str| {
        run_fba(&[
            "token",
            "--secret",
            secret.to_str().unwrap(),
            "--room",
            ROOM,
            "--name",
            name,
        ])
    };
    for (name, motion) in ["alice", "bob"].into_iter().zip(&motions) {
        let t = token(name);
        spawn(
            &mut procs,
            name,
            &dir,
            fba()
                .args([
                    "client", "--server", &server, "--room", ROOM, "--name", name,
                ])
                .args(["--token", &t, "--loop", "--publish"])
                .arg(motion),
        );
    }

    // Headless Chromium, DevTools on a port it chooses and writes into its profile.
    let profile = dir.join("chromium-profile");
    spawn(
        &mut procs,
        "chromium",
        &dir,
        Command::new(&chromium)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                // WebGL on the CPU (SwiftShader): our own page, trusted content.
                "--enable-unsafe-swiftshader",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--window-size={WIDTH},{HEIGHT}"))
            .arg("about:blank"),
    );
    let start = Instant::now();
    let devtools = loop {
        if let Ok(s) = std::fs::read_to_string(profile.join("DevToolsActivePort"))
            && let [port, path] = s.lines().collect::<Vec<_>>()[..]
        {
            break format!("ws://127.0.0.1:{port}{path}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "chromium wrote no DevToolsActivePort\n{}",
            logs(&dir)
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut cdp = Cdp::connect(&devtools);
    let target = cdp.call("Target.createTarget", json!({"url": "about:blank"}));
    let attached = cdp.call(
        "Target.attachToTarget",
        json!({"targetId": target["targetId"], "flatten": true}),
    );
    cdp.session = Some(attached["sessionId"].as_str().unwrap().to_string());
    for m in ["Runtime.enable", "Log.enable", "Page.enable"] {
        cdp.call(m, json!({}));
    }
    cdp.call(
        "Emulation.setDeviceMetricsOverride",
        json!({"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": false}),
    );
    let viewer_token = token("viewer");
    let url = format!("http://{listen}/?room={ROOM}&token={viewer_token}");
    cdp.call("Page.navigate", json!({"url": url}));

    // Both bodies loaded and moving, with live kbps.
    let v = wait_for(&mut cdp, &dir, "both bodies moving", |v| {
        v["state"] == "connected"
            && ["alice", "bob"].iter().all(|n| {
                participant(v, n)
                    .is_some_and(|p| p["loaded"] == true && p["frames"].as_u64().unwrap_or(0) >= 25)
            })
    });
    assert_eq!(v["lastError"], Value::Null, "{v}");
    for n in ["alice", "bob"] {
        let p = participant(&v, n).unwrap();
        assert_eq!(p["joints"], 94, "{p}");
        let kbps = p["kbps"].as_f64().unwrap();
        assert!(kbps > 0.1 && kbps < 1000.0, "{n}: {kbps} kbps");
    }
    // Each is drawn with its own body: the default one, and the one of Bob's BDP.
    let height = |n: &str| participant(&v, n).unwrap()["height"].as_f64().unwrap();
    let ratio = height("bob") / height("alice");
    assert!(
        (1.5..2.1).contains(&height("alice")) && (ratio - TALL).abs() < 0.02,
        "body heights: alice {} m, bob {} m",
        height("alice"),
        height("bob")
    );
    let status = cdp.eval(
        "[document.getElementById('status').dataset.participants, \
          ...[...document.querySelectorAll('.label')].map(e => e.textContent)]",
    );
    assert_eq!(status[0], "2", "{status}");
    for n in ["alice", "bob"] {
        assert!(
            status.as_array().unwrap()[1..].iter().any(|l| {
                let l = l.as_str().unwrap_or("");
                l.starts_with(n) && l.ends_with(" kbps") && !l.contains('–')
            }),
            "no label `{n} N kbps` in {status}"
        );
    }

    // Two moments of the room, then the room once everybody left.
    let a = cdp.screenshot();
    std::thread::sleep(Duration::from_millis(800));
    let b = cdp.screenshot();
    assert_eq!((a.width, a.height), (WIDTH, HEIGHT));
    if let Some(p) = std::env::var_os("FBA_VIEWER_SCREENSHOT") {
        std::fs::write(p, &a.png).unwrap();
    }
    std::fs::write(dir.join("room.png"), &a.png).unwrap();
    for (name, c) in &mut procs.0 {
        if name == "alice" || name == "bob" {
            c.kill().unwrap();
            c.wait().unwrap();
        }
    }
    let v = wait_for(&mut cdp, &dir, "both participants leaving", |v| {
        v["participants"].as_array().is_some_and(|p| p.is_empty())
    });
    std::thread::sleep(Duration::from_millis(500));
    let empty = cdp.screenshot();
    std::fs::write(dir.join("empty.png"), &empty.png).unwrap();

    // The first-placed body (skin-tinted) is on screen, and it is a body: its pixels go when
    // the participants leave.
    let warm_a = a.scene().filter(|&p| warm(p)).count();
    let warm_empty = empty.scene().filter(|&p| warm(p)).count();
    println!("skin-tinted pixels: {warm_a} in the room, {warm_empty} once it is empty");
    assert!(
        warm_a > 400 && warm_empty < 20,
        "skin-tinted pixels: {warm_a} in the room, {warm_empty} once it is empty (see {})",
        dir.display()
    );
    assert!(
        a.scene()
            .zip(empty.scene())
            .filter(|&(x, y)| differs(x, y))
            .count()
            > 2 * warm_a / 3
    );
    // The bodies move: where a body is, the two moments differ.
    let moved = a
        .scene()
        .zip(b.scene())
        .filter(|&(x, y)| (warm(x) || warm(y)) && differs(x, y))
        .count();
    println!("body pixels changed between two moments: {moved}");
    assert!(
        moved > 50,
        "only {moved} body pixels changed between two moments 0.8 s apart"
    );
    assert!(v["framesApplied"].as_u64().unwrap() >= 50, "{v}");
    let errors = cdp.errors();
    assert!(errors.is_empty(), "the page logged errors: {errors:#?}");
    assert_eq!(v["lastError"], Value::Null, "{v}");

    // A page with a forged token is refused, and says why.
    let forged = format!("http://{listen}/?room={ROOM}&token=1.99999999999.00ff");
    cdp.call("Page.navigate", json!({"url": forged}));
    let v = wait_for(&mut cdp, &dir, "the refusal of a forged token", |v| {
        v["state"] == "error"
    });
    let e = v["lastError"].as_str().unwrap_or("");
    assert!(e.contains("token"), "{v}");
    let shown = cdp.eval("document.getElementById('status').textContent");
    assert!(shown.as_str().unwrap_or("").contains(e), "{shown}");
    cdp.session = None;
    let _ = cdp.call("Browser.close", json!({}));
    drop(procs);
    let _ = std::fs::remove_dir_all(&dir);
}
