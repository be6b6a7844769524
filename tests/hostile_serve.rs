//! The hostile corpus for the control page (`glide serve`): requests for other hosts and from other
//! origins, parameters that are not the diagram's, oversized and idle connections, and runs that must be
//! bounded, cancelled and ended with the server. Each test drives the real server over TCP.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

mod common;
use common::{Server, start_server, start_server_with};

/// (status code, head, body) of one request with the given extra header lines.
fn request(port: u16, head: &str, body: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    write!(s, "{head}\r\nContent-Length: {}\r\n\r\n{body}", body.len()).unwrap();
    read_response(&mut s)
}

fn read_response(s: &mut TcpStream) -> (u16, String, Vec<u8>) {
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no response head in {:?}", String::from_utf8_lossy(&raw)));
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let code = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (code, head, raw[split + 4..].to_vec())
}

/// A request as the page sends it: its own Host, and its Origin on a POST.
fn own(port: u16, method: &str, path: &str, body: &str) -> (u16, Value) {
    let origin = if method == "POST" {
        format!("\r\nOrigin: http://127.0.0.1:{port}")
    } else {
        String::new()
    };
    let (code, _, b) = request(
        port,
        &format!("{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}{origin}"),
        body,
    );
    (code, serde_json::from_slice(&b).unwrap_or(Value::Null))
}

fn status(port: u16) -> Value {
    own(port, "GET", "/api/status", "").1
}

/// The server's resident memory in KiB and its thread count, from /proc.
fn memory_and_threads(pid: u32) -> (u64, u64) {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap()
    };
    (field("VmRSS:"), field("Threads:"))
}

/// Whether a process is still running (a zombie, exited but not reaped, counts as ended).
fn running(pid: u64) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            s.rsplit_once(')')
                .is_some_and(|(_, rest)| !rest.trim_start().starts_with('Z'))
        })
        .unwrap_or(false)
}

fn wait_for(what: &str, secs: u64, mut cond: impl FnMut() -> bool) {
    let until = Instant::now() + Duration::from_secs(secs);
    while !cond() {
        assert!(Instant::now() < until, "waited {secs} s for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn requests_for_another_host_or_from_another_origin_are_refused() {
    let mut s = start_server();
    let port = s.1;
    let runs = s.runs_dir();
    // DNS rebinding: a name that resolves to 127.0.0.1 still says its own name in Host.
    for host in [
        "evil.example".to_string(),
        format!("evil.example:{port}"),
        format!("127.0.0.1:{}", port.wrapping_add(1)),
        String::new(),
    ] {
        let (code, _, body) = request(
            port,
            &format!("GET /api/robot HTTP/1.1\r\nHost: {host}"),
            "",
        );
        assert_eq!(code, 403, "Host `{host}`");
        assert!(String::from_utf8_lossy(&body).contains("answers requests for"));
    }
    assert_eq!(own(port, "GET", "/api/robot", "").0, 200);
    let (code, _, _) = request(
        port,
        &format!("GET / HTTP/1.1\r\nHost: localhost:{port}"),
        "",
    );
    assert_eq!(code, 200);

    // Cross-site: a page elsewhere posting to the server carries its own Origin.
    let run = r#"{"diagram": "isoglide3_circle.ron", "stop_time": 0.2}"#;
    for extra in [
        "\r\nOrigin: http://evil.example".to_string(),
        format!("\r\nOrigin: http://evil.example:{port}"),
        "\r\nOrigin: null".to_string(),
        String::new(),
        "\r\nX-Glide-Token: 0123456789abcdef0123456789abcdef".to_string(),
    ] {
        let (code, _, body) = request(
            port,
            &format!("POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{port}{extra}"),
            run,
        );
        assert_eq!(code, 403, "{extra:?}: {}", String::from_utf8_lossy(&body));
    }
    assert_eq!(std::fs::read_dir(&runs).unwrap().count(), 0, "nothing ran");

    // The page's own token lets a client without an Origin (a script) in.
    let (_, _, page) = request(
        port,
        &format!("GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}"),
        "",
    );
    let page = String::from_utf8(page).unwrap();
    let token = page
        .split("name=\"glide-token\" content=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .unwrap();
    assert_eq!(token.len(), 32);
    let (code, _, body) = request(
        port,
        &format!("POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX-Glide-Token: {token}"),
        run,
    );
    let r: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!((code, &r["ok"]), (200, &json!(true)), "{r}");
    // A second server has another token.
    let mut t = start_server();
    let _ = t.runs_dir();
    let (_, _, page2) = request(
        t.1,
        &format!("GET / HTTP/1.1\r\nHost: 127.0.0.1:{}", t.1),
        "",
    );
    assert!(!String::from_utf8(page2).unwrap().contains(token));
}

#[test]
fn request_parameters_must_be_the_diagram_s_tunable_numbers() {
    let mut s = start_server();
    let port = s.1;
    let runs = s.runs_dir();
    let long_points: Vec<[f64; 3]> = (0..1001).map(|_| [0.5, 0.25, 0.35]).collect();
    for (body, why) in [
        // A key ending in a RON comment once pointed the robot file at any file on the machine.
        (
            json!({"diagram": "isoglide3_circle.ron",
                   "params": {"robot.robot=\"/etc/passwd\")//": 1.0}}),
            "is not a tunable parameter",
        ),
        (
            json!({"diagram": "isoglide3_circle.ron", "params": {"robot.robot": 1.0}}),
            "is not a tunable parameter",
        ),
        (
            json!({"diagram": "isoglide3_circle.ron", "params": {"pid.p": "1e3"}}),
            "must be a number",
        ),
        (
            json!({"diagram": "isoglide3_circle.ron", "params": [1, 2]}),
            "`params` must be an object",
        ),
        (
            json!({"diagram": "isoglide3_circle.ron", "stop_time": 1e9}),
            "at most 120 s of simulated time",
        ),
        (
            json!({"diagram": "isoglide3_circle.ron", "stop_time": -1}),
            "positive number",
        ),
        (
            json!({"diagram": "isoglide3_circle.ron",
                   "trajectory": {"kind": "waypoints", "points": long_points, "segment": 0.1}}),
            "at most 1000 waypoints",
        ),
    ] {
        let (code, r) = own(port, "POST", "/api/run", &body.to_string());
        assert_eq!((code, &r["ok"]), (400, &json!(false)), "{body}: {r}");
        assert!(r["errors"].as_str().unwrap().contains(why), "{body}: {r}");
    }
    // A diagram's tunable parameters are those /api/diagrams lists, and they are accepted.
    let (_, list) = own(port, "GET", "/api/diagrams", "");
    let circle = list
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["file"] == "isoglide3_circle.ron")
        .unwrap();
    assert!(
        circle["params"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["key"] == "pid.p")
    );
    assert_eq!(std::fs::read_dir(&runs).unwrap().count(), 0, "nothing ran");
}

/// The test binary itself, run as a helper: holds `GLIDE_IDLE_CONNECTIONS` idle connections to the
/// port in `GLIDE_IDLE_PORT`, says `ready` on stdout, and keeps them until its stdin closes. Two
/// helpers hold 20 000 (one process may hold only 20 000 descriptors here, its own files included).
#[test]
#[ignore = "a helper process of connections_are_bounded_in_size_number_and_time"]
fn idle_connection_helper() {
    let (Ok(port), Ok(n)) = (
        std::env::var("GLIDE_IDLE_PORT"),
        std::env::var("GLIDE_IDLE_CONNECTIONS"),
    ) else {
        return;
    };
    let (port, n): (u16, usize) = (port.parse().unwrap(), n.parse().unwrap());
    // From 50 threads: a connection whose SYN the full listen queue dropped waits a second for its
    // retransmission, and those waits overlap.
    let held: Vec<TcpStream> = std::thread::scope(|sc| {
        let hs: Vec<_> = (0..50)
            .map(|_| {
                sc.spawn(move || {
                    (0..n / 50)
                        .filter_map(|_| TcpStream::connect(("127.0.0.1", port)).ok())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    println!("ready {}", held.len());
    let _ = std::io::stdout().flush();
    let _ = std::io::stdin().read(&mut [0u8; 1]);
}

#[test]
fn connections_are_bounded_in_size_number_and_time() {
    let s = start_server();
    let port = s.1;
    let pid = s.0.id();

    // A 300 MB header line: answered 431 after 16 KiB, the rest never read into memory.
    let mut c = TcpStream::connect(("127.0.0.1", port)).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    c.set_write_timeout(Some(Duration::from_secs(10))).unwrap();
    let chunk = vec![b'a'; 1 << 20];
    let _ = write!(
        c,
        "GET /api/robot HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX-Long: "
    );
    let mut sent = 0usize;
    while sent < 300 << 20 && c.write_all(&chunk).is_ok() {
        sent += chunk.len();
    }
    assert!(sent < 300 << 20, "the server read all {sent} bytes");
    let mut answer = Vec::new();
    let _ = c.read_to_end(&mut answer);
    assert!(
        String::from_utf8_lossy(&answer).starts_with("HTTP/1.1 431"),
        "{:?}",
        String::from_utf8_lossy(&answer[..answer.len().min(200)])
    );

    // A body larger than 1 MiB is refused from its Content-Length, before it is sent.
    let mut c = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(
        c,
        "POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\nContent-Length: 300000000\r\n\r\n"
    )
    .unwrap();
    assert_eq!(read_response(&mut c).0, 413);
    // Chunked bodies are not read at all.
    let (code, _, _) = request(
        port,
        &format!("POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nTransfer-Encoding: chunked"),
        "",
    );
    assert_eq!(code, 501);

    // 20 000 idle connections, from two helper processes.
    let mut helpers: Vec<_> = (0..2)
        .map(|_| {
            Command::new(std::env::current_exe().unwrap())
                .args([
                    "--exact",
                    "idle_connection_helper",
                    "--ignored",
                    "--nocapture",
                ])
                .env("GLIDE_IDLE_PORT", port.to_string())
                .env("GLIDE_IDLE_CONNECTIONS", "10000")
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let mut held = 0;
    for h in &mut helpers {
        let mut out = BufReader::new(h.stdout.take().unwrap());
        let mut line = String::new();
        while !line.starts_with("ready") {
            line.clear();
            assert!(out.read_line(&mut line).unwrap() > 0, "helper ended");
        }
        held += line.trim()["ready ".len()..].parse::<usize>().unwrap();
    }
    assert!(
        held >= 19_000,
        "the helpers could connect only {held} times"
    );
    // Other clients are still served, and the server holds at most 64 connections' threads.
    for _ in 0..20 {
        assert_eq!(own(port, "GET", "/api/robot", "").0, 200);
    }
    let (rss_kib, threads) = memory_and_threads(pid);
    assert!(threads <= 64 + 8, "{threads} threads");
    assert!(rss_kib < 256 * 1024, "{rss_kib} KiB resident");
    for mut h in helpers {
        drop(h.stdin.take());
        h.wait().unwrap();
    }

    // A client that starts a request and stops is answered 408 when its time is up (10 s).
    let mut c = TcpStream::connect(("127.0.0.1", port)).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(c, "GET /api/robot HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n").unwrap();
    let t = Instant::now();
    assert_eq!(read_response(&mut c).0, 408);
    assert!(t.elapsed() < Duration::from_secs(20));
    assert_eq!(own(port, "GET", "/api/robot", "").0, 200);
}

/// A diagrams directory with the circle diagram, its robot file given by absolute path.
fn diagrams_dir(tag: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-serve-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams");
    let text = std::fs::read_to_string(root.join("isoglide3_circle.ron"))
        .unwrap()
        .replace(
            "\"robots/isoglide3.ron\"",
            &format!("{:?}", root.join("robots/isoglide3.ron")),
        );
    std::fs::write(d.join("circle.ron"), text).unwrap();
    d
}

/// Starts a long run (`stop_time` seconds of the circle) without reading its answer; gives the connection.
fn start_run(port: u16, stop_time: f64) -> TcpStream {
    let body = json!({"diagram": "circle.ron", "stop_time": stop_time}).to_string();
    let mut c = TcpStream::connect(("127.0.0.1", port)).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    write!(
        c,
        "POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    c
}

/// The process id of the one run going on.
fn running_pid(port: u16) -> u64 {
    let mut pid = 0;
    wait_for("a run to start", 20, || {
        let st = status(port);
        pid = st["runs"][0]["pid"].as_u64().unwrap_or(0);
        pid != 0
    });
    pid
}

#[test]
fn runs_are_bounded_cancelled_and_ended_with_the_server() {
    let d = diagrams_dir("runs");
    let dir = d.to_str().unwrap();
    let mut s: Server = start_server_with(&[
        "--diagrams",
        dir,
        "--max-runs",
        "1",
        "--max-stop-time",
        "100000",
    ]);
    let port = s.1;
    let runs = s.runs_dir();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&runs).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700, "{}", runs.display());
    }
    assert!(
        runs.file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .starts_with("glide-serve-")
    );

    // At most one run at once: the second is answered 429 with Retry-After.
    let first = start_run(port, 300.0);
    let pid = running_pid(port);
    let (code, head, body) = request(
        port,
        &format!(
            "POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}"
        ),
        r#"{"diagram": "circle.ron", "stop_time": 0.1}"#,
    );
    assert_eq!(code, 429, "{}", String::from_utf8_lossy(&body));
    assert!(head.contains("Retry-After: 5"));

    // The client goes away: its run is ended.
    drop(first);
    wait_for("the cancelled run to end", 10, || !running(pid));
    wait_for("the server to forget it", 5, || {
        status(port)["runs"].as_array().unwrap().is_empty()
    });

    // Stopping the server ends the run going on and removes the run directories.
    let _second = start_run(port, 300.0);
    let pid = running_pid(port);
    Command::new("kill")
        .args(["-TERM", &s.0.id().to_string()])
        .status()
        .unwrap();
    let mut code = None;
    wait_for("the server to stop", 10, || {
        code = s.0.try_wait().unwrap().map(|st| st.code());
        code.is_some()
    });
    assert_eq!(code.unwrap(), Some(130));
    assert!(!running(pid), "run {pid} outlived the server");
    assert!(!runs.exists(), "{} left behind", runs.display());
}

#[test]
fn runs_past_their_time_or_output_bound_are_ended() {
    let d = diagrams_dir("bounds");
    let dir = d.to_str().unwrap();
    let s = start_server_with(&[
        "--diagrams",
        dir,
        "--max-run-seconds",
        "1",
        "--max-stop-time",
        "100000",
    ]);
    let t = Instant::now();
    let mut c = start_run(s.1, 300.0);
    let (code, _, body) = read_response(&mut c);
    let r: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!((code, &r["ok"]), (200, &json!(false)), "{r}");
    assert!(
        r["errors"].as_str().unwrap().contains("stopped after 1 s"),
        "{r}"
    );
    assert!(t.elapsed() < Duration::from_secs(10));
    drop(s);

    // The circle's plots, CSV and animation are far more than 10 kB.
    let s = start_server_with(&["--diagrams", dir, "--max-output", "10000"]);
    let mut c = start_run(s.1, 0.5);
    let (_, _, body) = read_response(&mut c);
    let r: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(r["ok"], false, "{r}");
    assert!(
        r["errors"]
            .as_str()
            .unwrap()
            .contains("wrote more than 10000 bytes"),
        "{r}"
    );
}
