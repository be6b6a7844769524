//! Browser end-to-end tests: the HTML animation and the `glide serve` control page in headless Chromium,
//! driven through ChromeDriver's WebDriver protocol (a small client on std's TCP below).
//!
//! Needs Debian's `chromium` and `chromium-driver` (`scripts/install-browser.sh`, which `.ci/run` calls). Without
//! them the tests say so and pass, unless `GLIDE_BROWSER_TESTS=require` (set by `.ci/run`), where they fail.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

mod common;
use common::start_server;

const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
const CHROMIUM: &str = "/usr/bin/chromium";

fn glide() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glide"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One HTTP/1.1 request with a JSON body; returns the JSON response.
fn http(port: u16, method: &str, path: &str, body: Option<&Value>) -> Result<Value, String> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).map_err(|e| e.to_string())?;
    s.set_read_timeout(Some(Duration::from_secs(300))).ok();
    s.set_write_timeout(Some(Duration::from_secs(30))).ok();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .map_err(|e| e.to_string())?;
    // Read by Content-Length or chunks: ChromeDriver keeps the connection open.
    let mut rd = BufReader::new(s);
    let mut line = String::new();
    let (mut length, mut chunked) = (None, false);
    rd.read_line(&mut line).map_err(|e| e.to_string())?;
    loop {
        line.clear();
        if rd.read_line(&mut line).map_err(|e| e.to_string())? == 0 || line.trim().is_empty() {
            break;
        }
        let l = line.to_ascii_lowercase();
        if let Some(v) = l.strip_prefix("content-length:") {
            length = v.trim().parse::<usize>().ok();
        }
        if l.starts_with("transfer-encoding:") && l.contains("chunked") {
            chunked = true;
        }
    }
    let mut raw = Vec::new();
    if chunked {
        loop {
            line.clear();
            rd.read_line(&mut line).map_err(|e| e.to_string())?;
            let n = usize::from_str_radix(line.trim(), 16).map_err(|e| e.to_string())?;
            let mut chunk = vec![0; n + 2];
            rd.read_exact(&mut chunk).map_err(|e| e.to_string())?;
            if n == 0 {
                break;
            }
            raw.extend_from_slice(&chunk[..n]);
        }
    } else if let Some(n) = length {
        raw.resize(n, 0);
        rd.read_exact(&mut raw).map_err(|e| e.to_string())?;
    } else {
        rd.read_to_end(&mut raw).map_err(|e| e.to_string())?;
    }
    let body = String::from_utf8_lossy(&raw).into_owned();
    serde_json::from_str(&body).map_err(|e| format!("{e}: {body}"))
}

struct Browser {
    driver: Child,
    port: u16,
    session: String,
    _profile: TempDir,
}

struct TempDir(PathBuf);
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
fn tempdir(tag: &str) -> TempDir {
    let p = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-browser-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).unwrap();
    TempDir(p)
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

impl Browser {
    /// A headless Chromium session, or `None` (with a message) when the browser is not installed.
    fn start(tag: &str) -> Option<Browser> {
        if !(Path::new(CHROMEDRIVER).exists() && Path::new(CHROMIUM).exists()) {
            let msg = format!(
                "{CHROMIUM} / {CHROMEDRIVER} not installed: run scripts/install-browser.sh (as .ci/run does)"
            );
            if std::env::var("GLIDE_BROWSER_TESTS").as_deref() == Ok("require") {
                panic!("{msg}");
            }
            eprintln!("skipping the browser test: {msg}");
            return None;
        }
        let port = free_port();
        let driver = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let t0 = Instant::now();
        while http(port, "GET", "/status", None).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "chromedriver did not come up"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        let profile = tempdir(tag);
        let caps = json!({"capabilities": {"alwaysMatch": {
            "goog:chromeOptions": {"binary": CHROMIUM, "args": [
                "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-quic",
                "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--window-size=1280,1100", format!("--user-data-dir={}", profile.0.display())]},
            "goog:loggingPrefs": {"browser": "ALL"}}}});
        let s = http(port, "POST", "/session", Some(&caps)).expect("a session");
        let session = s["value"]["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {s}"))
            .to_string();
        Some(Browser {
            driver,
            port,
            session,
            _profile: profile,
        })
    }

    fn cmd(&self, method: &str, what: &str, body: Option<Value>) -> Value {
        let path = format!("/session/{}/{what}", self.session);
        let v = http(self.port, method, &path, body.as_ref()).expect("webdriver answers");
        if let (Some(e), Some(m)) = (
            v["value"].get("error").and_then(Value::as_str),
            v["value"].get("message").and_then(Value::as_str),
        ) {
            panic!("webdriver {what}: {e}: {m}");
        }
        v["value"].clone()
    }

    fn goto(&self, url: &str) {
        self.cmd("POST", "url", Some(json!({ "url": url })));
    }

    fn js(&self, script: &str) -> Value {
        self.cmd(
            "POST",
            "execute/sync",
            Some(json!({"script": script, "args": []})),
        )
    }

    /// Waits until `cond` (a JS expression) is true.
    fn wait(&self, cond: &str, secs: u64) {
        let t0 = Instant::now();
        loop {
            if self.js(&format!("return !!({cond});")) == json!(true) {
                return;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(secs),
                "timed out waiting for `{cond}`"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Console messages of level SEVERE (errors) since the last call.
    fn console_errors(&self) -> Vec<String> {
        let v = self.cmd("POST", "se/log", Some(json!({"type": "browser"})));
        v.as_array()
            .map(|a| {
                a.iter()
                    .filter(|e| e["level"] == "SEVERE")
                    .map(|e| e["message"].as_str().unwrap_or("").to_string())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// A screenshot, decoded: (width, height, RGBA).
    fn screenshot(&self) -> image::RgbaImage {
        let b64 = self.cmd("GET", "screenshot", None);
        let bytes = base64_decode(b64.as_str().expect("base64"));
        image::load_from_memory(&bytes).expect("a PNG").to_rgba8()
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = http(
            self.port,
            "DELETE",
            &format!("/session/{}", self.session),
            None,
        );
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let clean: Vec<u8> = s
        .bytes()
        .filter(|c| !c.is_ascii_whitespace() && *c != b'=')
        .collect();
    let mut out = Vec::with_capacity(clean.len() * 3 / 4);
    for ch in clean.chunks(4) {
        let n = ch
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &c)| n | (val(c) as u32) << (18 - 6 * i));
        out.push((n >> 16) as u8);
        if ch.len() > 2 {
            out.push((n >> 8) as u8);
        }
        if ch.len() > 3 {
            out.push(n as u8);
        }
    }
    out
}

/// Share of pixels in the screenshot's region that differ from the page and viewer backgrounds.
fn drawn_share(img: &image::RgbaImage) -> (f64, usize) {
    let mut drawn = 0usize;
    let mut colors = std::collections::HashSet::new();
    for p in img.pixels() {
        let [r, g, b, _] = p.0;
        colors.insert((r, g, b));
        let bg = (r, g, b) == (255, 255, 255) || (r, g, b) == (247, 247, 244);
        if !bg {
            drawn += 1;
        }
    }
    (
        drawn as f64 / (img.width() * img.height()) as f64,
        colors.len(),
    )
}

/// The last row of the animation CSV (time, then 7 values per body).
fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn the_html_animation_draws_without_console_errors_and_its_time_slider_moves_the_bodies() {
    let Some(b) = Browser::start("anim") else {
        return;
    };
    let out = tempdir("anim-out");
    let st = glide()
        .current_dir(root())
        .args([
            "run",
            "diagrams/isoglide3_circle.ron",
            "--stop-time",
            "2",
            "-q",
            "--out",
        ])
        .arg(&out.0)
        .status()
        .unwrap();
    assert!(st.success());
    let html = out.0.join("animation.html");
    let text = std::fs::read_to_string(&html).unwrap();
    // Self-contained: no network when opened.
    for bad in ["http://", "https://", "<link", "src=\""] {
        assert!(!text.contains(bad), "the page refers to `{bad}`");
    }
    b.goto(&format!("file://{}", html.display()));
    b.wait("window.glideViewer", 20);
    assert_eq!(b.console_errors(), Vec::<String>::new());

    let shot = b.screenshot();
    let (share, colors) = drawn_share(&shot);
    assert!(
        share > 0.02 && colors > 20,
        "blank screenshot: {share} drawn, {colors} colours"
    );

    // Frame 0, then the slider to the last frame.
    let s0 = b.js("return window.glideViewer.state();");
    assert_eq!(s0["frame"], 0);
    assert!(s0["triangles"].as_u64().unwrap() > 50);
    let pixels0 = b.js("return document.querySelector('.gv-canvas').toDataURL();");
    let last = b.js(
        "var s = document.querySelector('.gv-time'); s.value = s.max; \
         s.dispatchEvent(new Event('input')); return parseInt(s.max, 10);",
    );
    let s1 = b.js("return window.glideViewer.state();");
    assert_eq!(s1["frame"], last);
    let pixels1 = b.js("return document.querySelector('.gv-canvas').toDataURL();");
    assert_ne!(pixels0, pixels1, "the slider did not redraw");
    // The platform moved, to where the logged poses put it (the CSV the page was made from; f32 in the page).
    let rows = csv_rows(&out.0.join("animation.csv"));
    let names: Vec<String> = s1["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap().to_string())
        .collect();
    let k = names.iter().position(|n| n == "platform").unwrap();
    let (p0, p1) = (&s0["bodies"][k]["position"], &s1["bodies"][k]["position"]);
    let logged = &rows[rows.len() - 1][1 + 7 * k..4 + 7 * k];
    let mut moved: f64 = 0.0;
    for c in 0..3 {
        let (a, z) = (p0[c].as_f64().unwrap(), p1[c].as_f64().unwrap());
        moved = moved.max((z - a).abs());
        assert!(
            (z - logged[c]).abs() < 1e-6,
            "platform {c}: page {z}, log {}",
            logged[c]
        );
    }
    assert!(moved > 0.01, "the platform did not move ({moved} m)");
    assert!(
        b.js("return document.querySelector('.gv-readout').textContent;")
            .as_str()
            .unwrap()
            .contains("tracking error")
    );

    // Inertia ellipsoids instead of hulls.
    b.js(
        "var v = document.querySelector('.gv-view'); v.value = 'ellipsoid'; \
         v.dispatchEvent(new Event('change'));",
    );
    let s2 = b.js("return window.glideViewer.state();");
    assert_eq!(s2["view"], "ellipsoid");
    assert_ne!(s2["triangles"], s1["triangles"]);
    // Orbit (drag), pan (shift-drag) and zoom (wheel) move the camera and redraw.
    let cam = b.js(
        "var v = window.glideViewer, c = v.canvas, r = c.getBoundingClientRect(); \
         var before = [v.az, v.el, v.dist, v.target[0]]; \
         var ev = function (t, x, y, shift) { c.dispatchEvent(new PointerEvent(t, {clientX: r.left + x, \
           clientY: r.top + y, button: 0, shiftKey: shift, pointerId: 1, bubbles: true})); }; \
         ev('pointerdown', 100, 100, false); ev('pointermove', 160, 130, false); ev('pointerup', 160, 130, false); \
         var orbit = [v.az, v.el]; \
         ev('pointerdown', 100, 100, true); ev('pointermove', 140, 100, true); ev('pointerup', 140, 100, true); \
         var pan = v.target[0]; \
         c.dispatchEvent(new WheelEvent('wheel', {deltaY: 300, bubbles: true, cancelable: true})); \
         return {before: before, orbit: orbit, pan: pan, dist: v.dist};",
    );
    assert_ne!(
        cam["orbit"][0], cam["before"][0],
        "drag did not orbit: {cam}"
    );
    assert_ne!(
        cam["orbit"][1], cam["before"][1],
        "drag did not orbit: {cam}"
    );
    assert_ne!(
        cam["pan"], cam["before"][3],
        "shift-drag did not pan: {cam}"
    );
    assert!(
        cam["dist"].as_f64().unwrap() > cam["before"][2].as_f64().unwrap(),
        "wheel did not zoom out: {cam}"
    );
    // Play runs the clock forward.
    // At 4× speed, playing for a wall-clock interval advances simulated time about four times as much.
    b.js(
        "var s = document.querySelector('.gv-speed'); s.value = '4'; s.dispatchEvent(new Event('change')); \
         window.glideViewer.setFrame(0); window.__t0 = performance.now(); \
         document.querySelector('.gv-play').click();",
    );
    b.wait("window.glideViewer.state().time > 1.0", 20);
    let rate = b
        .js("return window.glideViewer.state().time / ((performance.now() - window.__t0) / 1000);");
    assert!(
        rate.as_f64().unwrap() > 2.0,
        "playback at 4× ran at {rate}× real time"
    );
    assert_eq!(b.console_errors(), Vec::<String>::new());
}

#[test]
fn the_control_page_jogs_with_the_cli_s_ik_refuses_unreachable_poses_and_runs_a_circle() {
    let Some(b) = Browser::start("serve") else {
        return;
    };
    let server = start_server();
    b.goto(&format!("http://127.0.0.1:{}/", server.1));
    b.wait("window.glideControl && window.glideControl.ready", 20);
    // The page jogs to the home pose as it loads: wait for that, or its completion could pass for the
    // first jog's below (a race seen once in CI).
    b.wait("window.glideControl.ikDone >= 1", 20);

    // Jog to a reachable pose: the page shows what `glide ig3 ik` computes.
    let jog = |x: f64, y: f64, z: f64| {
        let n = b.js("return window.glideControl.ikDone;").as_u64().unwrap();
        b.js(&format!(
            "['x','y','z'].forEach(function (k, i) {{ var e = document.getElementById('jog-' + k); \
             e.value = [{x}, {y}, {z}][i]; e.dispatchEvent(new Event('input')); }});"
        ));
        b.wait(&format!("window.glideControl.ikDone >= {}", n + 1), 20);
    };
    jog(0.55, 0.3, 0.4);
    let cli = glide()
        .args(["ig3", "ik", "0.55", "0.3", "0.4", "--json"])
        .output()
        .unwrap();
    let want: Value = serde_json::from_slice(&cli.stdout).unwrap();
    let cell = |id: &str| -> f64 {
        b.js(&format!(
            "return document.getElementById('{id}').textContent;"
        ))
        .as_str()
        .unwrap()
        .parse()
        .unwrap()
    };
    for i in 0..3 {
        let d = want["d"][i].as_f64().unwrap();
        assert!((cell(&format!("ik-d{}", i + 1)) - d).abs() <= 5e-7);
        for j in 0..2 {
            let t = want["theta"][i][j].as_f64().unwrap();
            assert!((cell(&format!("ik-t{}{}", i + 1, j + 1)) - t).abs() <= 5e-7);
        }
        let m = want["margin"][i].as_f64().unwrap();
        assert!((cell(&format!("ik-m{}", i + 1)) - m).abs() <= 5e-7);
    }
    assert_eq!(
        b.js("return document.getElementById('ik-error').classList.contains('hidden');"),
        json!(true)
    );
    // The robot is drawn there: the multibody model assembled at the pose puts its platform at P.
    let bodies = b.js("return window.jogViewer.state().bodies;");
    let platform = bodies
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == "platform")
        .unwrap();
    for (c, want) in [0.55, 0.3, 0.4].iter().enumerate() {
        let got = platform["position"][c].as_f64().unwrap();
        assert!((got - want).abs() < 1e-6, "platform {c}: {got} vs {want}");
    }

    // An unreachable pose is refused with the CLI's reason.
    jog(2.0, 0.25, 0.35);
    let cli = glide()
        .args(["ig3", "ik", "2", "0.25", "0.35"])
        .output()
        .unwrap();
    assert_eq!(cli.status.code(), Some(2));
    let reason = String::from_utf8_lossy(&cli.stderr)
        .trim()
        .trim_start_matches("error: ")
        .to_string();
    let shown = b.js("return document.getElementById('ik-error').textContent;");
    assert_eq!(shown.as_str().unwrap(), format!("unreachable: {reason}"));
    assert_eq!(
        b.js("return document.getElementById('ik-error').classList.contains('hidden');"),
        json!(false)
    );

    // A short circle run with the PID diagram completes and shows its plots and animation.
    b.js(
        "document.getElementById('diagram').value = 'isoglide3_circle.ron'; \
         document.getElementById('diagram').dispatchEvent(new Event('change')); \
         document.getElementById('trajectory').value = 'circle'; \
         document.getElementById('c-r').value = '0.2'; \
         document.getElementById('stop-time').value = '2'; \
         document.getElementById('run-button').click();",
    );
    b.wait("window.glideControl.runDone >= 1", 300);
    let status = b.js("return document.getElementById('run-status').textContent;");
    let errors = b.js("return document.getElementById('run-error').textContent;");
    assert_eq!(status, json!("done"), "run failed: {errors}");
    let metrics = b.js("return document.getElementById('run-metrics').textContent;");
    assert!(metrics.as_str().unwrap().contains("max_error_m"));
    let run = b.js("return window.glideControl.lastRun;");
    assert!(run["metrics"]["max_error_m"].as_f64().unwrap() < 2e-3);
    assert!(run["command"].as_str().unwrap().contains("radius: 0.2"));
    b.wait(
        "Array.prototype.every.call(document.querySelectorAll('#plots img'), \
         function (i) { return i.complete && i.naturalWidth > 0; }) && \
         document.querySelectorAll('#plots img').length >= 2",
        20,
    );
    b.wait("document.querySelector('#run-viewer .gv-canvas')", 10);
    assert_eq!(b.console_errors(), Vec::<String>::new());

    // A run the CLI refuses shows the CLI's error.
    b.js("document.getElementById('trajectory').value = 'line'; \
         document.getElementById('trajectory').dispatchEvent(new Event('change')); \
         document.getElementById('l-x1').value = '3'; \
         document.getElementById('run-button').click();");
    b.wait("window.glideControl.runDone >= 2", 300);
    let err = b.js("return document.getElementById('run-error').textContent;");
    assert!(
        err.as_str().unwrap().contains("cannot reach")
            || err.as_str().unwrap().contains("outside its stroke"),
        "{err}"
    );
}
