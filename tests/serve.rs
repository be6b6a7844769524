//! `glide serve`'s HTTP API without a browser: IK answers equal `glide ig3 ik`, bad requests get reasons
//! (never a crash), runs report the CLI's errors, and files outside a run directory are not served.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::Command;

use serde_json::{Value, json};

mod common;
use common::start_server as start;

/// (status code, body) of one request as the control page sends it (its own `Host` and `Origin`).
fn request(port: u16, method: &str, path: &str, body: &str) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&raw[..split]);
    let code = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (code, raw[split + 4..].to_vec())
}

fn get_json(port: u16, path: &str) -> Value {
    let (code, body) = request(port, "GET", path, "");
    assert_eq!(code, 200, "{path}: {}", String::from_utf8_lossy(&body));
    serde_json::from_slice(&body).unwrap()
}

#[test]
fn ik_answers_are_the_cli_s_and_bad_requests_get_reasons() {
    let s = start();
    let r = get_json(s.1, "/api/ik?x=0.62&y=0.41&z=0.35");
    let cli = Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(["ig3", "ik", "0.62", "0.41", "0.35", "--json"])
        .output()
        .unwrap();
    let want: Value = serde_json::from_slice(&cli.stdout).unwrap();
    assert_eq!(r, json!({"ok": true, "pose": want}));

    let r = get_json(s.1, "/api/ik?x=0.5&y=1.9&z=0.35");
    assert_eq!(r["ok"], false);
    assert!(
        r["error"].as_str().unwrap().contains("outside its stroke"),
        "{r}"
    );
    for q in ["x=abc&y=0&z=0", "y=0&z=0", "x=NaN&y=0&z=0", "x=%zz&y=0&z=0"] {
        let r = get_json(s.1, &format!("/api/ik?{q}"));
        assert_eq!(r["ok"], false, "{q}");
        assert!(
            r["error"].as_str().unwrap().contains("finite number"),
            "{q}: {r}"
        );
    }

    // The robot drawn at a pose is the mechanism assembled there: its platform sits at P.
    let v = get_json(s.1, "/api/pose?x=0.62&y=0.41&z=0.35");
    assert_eq!(v["ok"], true);
    let names: Vec<&str> = v["view"]["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    let k = names.iter().position(|n| *n == "platform").unwrap();
    for (c, want) in [0.62, 0.41, 0.35].iter().enumerate() {
        assert!((v["view"]["poses"][0][7 * k + c].as_f64().unwrap() - want).abs() < 1e-6);
    }
    assert_eq!(get_json(s.1, "/api/pose?x=2&y=0.25&z=0.35")["ok"], false);

    // The controller diagrams on offer are those with a trajectory block and an Isoglide3 mechanism.
    let d = get_json(s.1, "/api/diagrams");
    let files: Vec<&str> = d
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["file"].as_str().unwrap())
        .collect();
    assert!(
        files.contains(&"isoglide3_circle.ron") && files.contains(&"isoglide3_circle_ctc.ron"),
        "{files:?}"
    );
    assert!(!files.iter().any(|f| f.contains("four_bar")));

    for (body, msg) in [
        ("not json", "not JSON"),
        ("{}", "`diagram` is missing"),
        (r#"{"diagram": "../secret.ron"}"#, "no controller diagram"),
        (
            r#"{"diagram": "isoglide3_circle.ron", "trajectory": {"kind": "spiral"}}"#,
            "circle, line or waypoints",
        ),
        (
            r#"{"diagram": "isoglide3_circle.ron", "trajectory": {"kind": "circle", "center": [0, 0], "radius": 0.1, "period": 5}}"#,
            "three numbers",
        ),
        (
            r#"{"diagram": "isoglide3_circle.ron", "params": {"pid.p": "high"}}"#,
            "must be a number",
        ),
    ] {
        let (code, text) = request(s.1, "POST", "/api/run", body);
        assert_eq!(code, 400);
        let r: Value = serde_json::from_slice(&text).unwrap();
        assert_eq!(r["ok"], false, "{body}");
        assert!(r["errors"].as_str().unwrap().contains(msg), "{body}: {r}");
    }
    // A parameter the diagram does not offer is refused before anything runs, naming those it offers.
    let (code, text) = request(
        s.1,
        "POST",
        "/api/run",
        r#"{"diagram": "isoglide3_circle.ron", "params": {"pid.q": 1}, "stop_time": 0.1}"#,
    );
    let r: Value = serde_json::from_slice(&text).unwrap();
    assert_eq!((code, &r["ok"]), (400, &json!(false)));
    let e = r["errors"].as_str().unwrap();
    assert!(
        e.contains("`pid.q` is not a tunable parameter") && e.contains("pid.p"),
        "{r}"
    );

    assert_eq!(request(s.1, "GET", "/runs/1/../../etc/passwd", "").0, 404);
    assert_eq!(request(s.1, "GET", "/runs/x/metrics.json", "").0, 404);
    assert_eq!(request(s.1, "GET", "/nothing", "").0, 404);
    // Still serving after all that.
    assert_eq!(
        get_json(s.1, "/api/robot")["home"],
        json!([0.5, 0.25, 0.35])
    );
}

#[test]
fn a_line_run_through_the_api_tracks_and_serves_its_files() {
    let s = start();
    let body = json!({"diagram": "isoglide3_circle.ron",
        "trajectory": {"kind": "line", "from": [0.5, 0.25, 0.35], "to": [0.6, 0.3, 0.4], "duration": 1.0},
        "params": {"pid.p": 10000.0}, "stop_time": 2.0});
    let (_, text) = request(s.1, "POST", "/api/run", &body.to_string());
    let r: Value = serde_json::from_slice(&text).unwrap();
    assert_eq!(r["ok"], true, "{r}");
    assert!(r["metrics"]["max_error_m"].as_f64().unwrap() < 2e-3);
    assert!(
        r["command"]
            .as_str()
            .unwrap()
            .contains("--replace 'circle=Line(")
    );
    assert!(
        r["command"]
            .as_str()
            .unwrap()
            .contains("robot.initial=(0.5, 0.25, 0.35)")
    );
    // The animation data ends at the line's end point (the reference) within the tracking error.
    let a = &r["animation"];
    let refs = a["reference"].as_array().unwrap();
    let last = refs.last().unwrap();
    assert!((last[0].as_f64().unwrap() - 0.6).abs() < 1e-6);
    let plot = r["plots"][0].as_str().unwrap();
    let (code, png) = request(s.1, "GET", plot, "");
    assert_eq!(code, 200);
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 1000);
}
