//! `glide serve`: a local web page for high-level control of the Isoglide3, as the seed paper's interface:
//! jog the platform with live inverse kinematics, choose a trajectory and a controller diagram, run it
//! (through this same `glide` binary, so runs, blocks and error messages are the CLI's) and see its plots
//! and animation. A small HTTP/1.1 server on the standard library, bound to 127.0.0.1 by default.

use crate::cli::Exit;
use crate::cli::bad;
use crate::cli::ig3::RobotArgs;
use glide_core::Registry;
use std::io::Write;
use std::path::{Path, PathBuf};

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use glide_diagram::tree::{self, Kind, Node};
use serde_json::{Value, json};

/// Options of `glide serve`.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Port (0: any free port; the URL is printed).
    #[arg(long, default_value_t = 8765)]
    port: u16,
    /// Address to bind; anything but 127.0.0.1 / localhost exposes the page to the network.
    #[arg(long, default_value = "127.0.0.1")]
    host: String,
    /// Directory of the controller diagrams the page offers.
    #[arg(long, default_value = "diagrams")]
    diagrams: PathBuf,
}

const PAGE: &str = include_str!("assets/control.html");
const PAGE_JS: &str = include_str!("assets/control.js");

struct Server {
    robot: glide_ig3::Robot,
    diagrams: PathBuf,
    runs: PathBuf,
    next_run: AtomicUsize,
    exe: PathBuf,
}

/// Runs the server until the process is stopped.
pub fn serve(_reg: &Registry, a: ServeArgs) -> Exit {
    let robot = match crate::cli::robot_of(&a.robot) {
        Ok(r) => r,
        Err(m) => {
            return bad(m);
        }
    };
    if !a.diagrams.is_dir() {
        eprintln!(
            "error: --diagrams {}: not a directory",
            a.diagrams.display()
        );
        return Exit::BadInput;
    }
    let exe = match std::env::current_exe() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot find the glide executable to run diagrams with: {e}");
            return Exit::BadInput;
        }
    };
    let listener = match TcpListener::bind((a.host.as_str(), a.port)) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: cannot listen on {}:{}: {e}", a.host, a.port);
            return Exit::BadInput;
        }
    };
    let port = listener.local_addr().map(|s| s.port()).unwrap_or(a.port);
    let runs = std::env::temp_dir().join(format!("glide-serve-{}", std::process::id()));
    let server = Arc::new(Server {
        robot,
        diagrams: a.diagrams.clone(),
        runs,
        next_run: AtomicUsize::new(1),
        exe,
    });
    // Written, not printed: a closed stdout must not stop the server.
    let mut o = std::io::stdout();
    let _ = writeln!(o, "Glide control page: http://{}:{port}/", a.host);
    let _ = writeln!(
        o,
        "(runs are written under {}; Ctrl-C stops)",
        server.runs.display()
    );
    let _ = o.flush();
    // Ctrl-C / SIGTERM: stop accepting, remove the run directories, exit 130 (a second signal exits at once).
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    crate::cli::install_interrupt(&stop);
    if let Err(e) = listener.set_nonblocking(true) {
        return bad(e);
    }
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                let _ = stream.set_nonblocking(false);
                let s = Arc::clone(&server);
                std::thread::spawn(move || {
                    let _ = handle(&s, stream);
                });
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(20)),
        }
    }
    let _ = std::fs::remove_dir_all(&server.runs);
    Exit::Interrupted
}

struct Request {
    method: String,
    path: String,
    query: BTreeMap<String, String>,
    body: Vec<u8>,
}

fn read_request(stream: &TcpStream) -> std::io::Result<Option<Request>> {
    let mut rd = BufReader::new(stream);
    let mut line = String::new();
    if rd.read_line(&mut line)? == 0 {
        return Ok(None);
    }
    let mut parts = line.split_whitespace();
    let method = parts.next().unwrap_or("").to_string();
    let target = parts.next().unwrap_or("/").to_string();
    let mut length = 0usize;
    loop {
        let mut h = String::new();
        if rd.read_line(&mut h)? == 0 || h == "\r\n" || h == "\n" {
            break;
        }
        if let Some((k, v)) = h.split_once(':')
            && k.trim().eq_ignore_ascii_case("content-length")
        {
            length = v.trim().parse().unwrap_or(0);
        }
    }
    if length > 1 << 20 {
        return Ok(None);
    }
    let mut body = vec![0; length];
    rd.read_exact(&mut body)?;
    let (path, q) = target.split_once('?').unwrap_or((&target, ""));
    let query = q
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (decode(k), decode(v)))
        .collect();
    Ok(Some(Request {
        method,
        path: decode(path),
        query,
        body,
    }))
}

/// Percent-decoding (and `+` as space) of a URL component.
fn decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => {
                match std::str::from_utf8(&b[i + 1..i + 3])
                    .ok()
                    .and_then(|h| u8::from_str_radix(h, 16).ok())
                {
                    Some(v) => {
                        out.push(v);
                        i += 2;
                    }
                    None => out.push(b'%'),
                }
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn respond(mut stream: &TcpStream, status: &str, ctype: &str, body: &[u8]) -> std::io::Result<()> {
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(body)?;
    stream.flush()
}

fn json_response(stream: &TcpStream, v: &Value) -> std::io::Result<()> {
    respond(
        stream,
        "200 OK",
        "application/json",
        v.to_string().as_bytes(),
    )
}

fn handle(s: &Server, stream: TcpStream) -> std::io::Result<()> {
    let Some(req) = read_request(&stream)? else {
        return respond(&stream, "400 Bad Request", "text/plain", b"bad request");
    };
    match (req.method.as_str(), req.path.as_str()) {
        ("GET", "/") => {
            let page = PAGE
                .replace("/*VIEWER_CSS*/", glide_anim::html::VIEWER_CSS)
                .replace("/*VIEWER_JS*/", glide_anim::html::VIEWER_JS)
                .replace("/*CONTROL_JS*/", PAGE_JS);
            respond(
                &stream,
                "200 OK",
                "text/html; charset=utf-8",
                page.as_bytes(),
            )
        }
        ("GET", "/api/robot") => json_response(&stream, &robot_json(&s.robot)),
        ("GET", "/api/ik") => json_response(&stream, &ik(s, &req.query)),
        ("GET", "/api/pose") => json_response(&stream, &pose(s, &req.query)),
        ("GET", "/api/diagrams") => json_response(&stream, &diagrams(&s.diagrams)),
        ("POST", "/api/run") => {
            let v = match serde_json::from_slice::<Value>(&req.body) {
                Ok(v) => run(s, &v),
                Err(e) => json!({"ok": false, "errors": format!("the request is not JSON: {e}")}),
            };
            json_response(&stream, &v)
        }
        ("GET", p) if p.starts_with("/runs/") => {
            let rest = &p["/runs/".len()..];
            let Some((id, file)) = rest.split_once('/') else {
                return respond(&stream, "404 Not Found", "text/plain", b"not found");
            };
            let ok = id.chars().all(|c| c.is_ascii_digit())
                && !file.is_empty()
                && file
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
                && !file.starts_with('.');
            let path = s.runs.join(format!("run-{id}")).join(file);
            match (ok, std::fs::read(&path)) {
                (true, Ok(bytes)) => {
                    let ctype = match Path::new(file).extension().and_then(|e| e.to_str()) {
                        Some("png") => "image/png",
                        Some("svg") => "image/svg+xml",
                        Some("html") => "text/html; charset=utf-8",
                        Some("json") => "application/json",
                        Some("csv") => "text/csv",
                        _ => "application/octet-stream",
                    };
                    respond(&stream, "200 OK", ctype, &bytes)
                }
                _ => respond(&stream, "404 Not Found", "text/plain", b"not found"),
            }
        }
        _ => respond(&stream, "404 Not Found", "text/plain", b"not found"),
    }
}

fn robot_json(r: &glide_ig3::Robot) -> Value {
    json!({"name": r.name, "home": r.home, "stroke": r.stroke, "l1": r.l1, "l2": r.l2, "l": r.l, "d": r.d,
           "branch": r.branch})
}

fn query_point(q: &BTreeMap<String, String>) -> Result<[f64; 3], Value> {
    let mut p = [0.0; 3];
    for (i, k) in ["x", "y", "z"].iter().enumerate() {
        match q.get(*k).map(|v| v.trim().parse::<f64>()) {
            Some(Ok(v)) if v.is_finite() => p[i] = v,
            _ => {
                return Err(
                    json!({"ok": false, "error": format!("`{k}` must be a finite number in metres")}),
                );
            }
        }
    }
    Ok(p)
}

/// The robot's bodies at a platform position, as one frame of viewer data: the multibody mechanism
/// assembled there (so the drawing is the model a run simulates, not a separate sketch).
fn pose(s: &Server, q: &BTreeMap<String, String>) -> Value {
    let p = match query_point(q) {
        Ok(p) => p,
        Err(e) => return e,
    };
    let built = glide_ig3::dynamics::mechanism_spec(&s.robot, p)
        .map_err(|e| e.to_string())
        .and_then(|spec| glide_multibody::Mechanism::new(&spec).map_err(|e| e.to_string()));
    let mech = match built {
        Ok(m) => m,
        Err(e) => return json!({"ok": false, "error": e}),
    };
    let mut d = glide_multibody::Data::new(&mech);
    d.q.copy_from_slice(mech.q0());
    mech.fk(&mut d);
    let mut row = Vec::new();
    for b in 1..mech.bodies().len() {
        let r = nalgebra::Rotation3::from_matrix_unchecked(d.rot[b]);
        let qu = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
        let x = d.pos[b];
        row.extend([x.x, x.y, x.z, qu.w, qu.i, qu.j, qu.k]);
    }
    let scene = match glide_anim::Scene::of_mechanism(&mech, "jog", Some("platform"), false) {
        Ok(sc) => sc,
        Err(e) => return json!({"ok": false, "error": e}),
    };
    let motion = glide_anim::Motion {
        time: vec![0.0],
        poses: vec![row],
        reference: Vec::new(),
    };
    json!({"ok": true, "view": glide_anim::html::viewer_data(&scene, &motion)})
}

fn ik(s: &Server, q: &BTreeMap<String, String>) -> Value {
    let p = match query_point(q) {
        Ok(p) => p,
        Err(e) => return e,
    };
    match glide_ig3::ik(&s.robot, p) {
        Ok(pose) => json!({"ok": true, "pose": crate::cli::pose_json(&s.robot, &pose)}),
        Err(e) => json!({"ok": false, "error": e.to_string()}),
    }
}

/// Block types whose scalar numbers the page offers for editing.
const TUNABLE: [&str; 3] = ["PID", "Gain", "Circle"];
/// Trajectory block types the page can put in place of a diagram's trajectory.
const TRAJECTORIES: [&str; 3] = ["Circle", "Line", "Waypoints"];

/// What the page needs to know about a diagram: its trajectory block, the blocks assembled at the
/// trajectory's start, and its editable numbers.
struct DiagramInfo {
    file: String,
    trajectory: String,
    initial: Vec<String>,
    params: Vec<(String, f64)>,
    stop_time: Option<f64>,
}

fn diagram_info(path: &Path) -> Option<DiagramInfo> {
    let text = std::fs::read_to_string(path).ok()?;
    let doc = tree::parse(&text).ok()?;
    let Some(Node {
        kind: Kind::Map(blocks),
        ..
    }) = doc.field("blocks")
    else {
        return None;
    };
    let mut trajectory = None;
    let mut initial = Vec::new();
    let mut params = Vec::new();
    let mut has_robot = false;
    for (k, b) in blocks {
        let Kind::Str(name) = &k.kind else { continue };
        let Kind::Struct(Some(ty), fields) = &b.kind else {
            continue;
        };
        if TRAJECTORIES.contains(&ty.as_str()) && trajectory.is_none() {
            trajectory = Some(name.clone());
        }
        if ty == "Ig3Mechanism" {
            has_robot = true;
        }
        if (ty == "Ig3Mechanism" || ty == "Ig3InverseDynamics") && b.field("initial").is_some() {
            initial.push(name.clone());
        }
        if TUNABLE.contains(&ty.as_str()) {
            for (f, _, v) in fields {
                if let Kind::Num(x) = v.kind {
                    params.push((format!("{name}.{f}"), x));
                }
            }
        }
    }
    let stop_time = doc.field("stop_time").and_then(|n| match n.kind {
        Kind::Num(x) => Some(x),
        _ => None,
    });
    Some(DiagramInfo {
        file: path.file_name()?.to_str()?.to_string(),
        trajectory: trajectory.filter(|_| has_robot)?,
        initial,
        params,
        stop_time,
    })
}

fn diagram_list(dir: &Path) -> Vec<DiagramInfo> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    files
        .iter()
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.ends_with(".ron") && n.matches('.').count() == 1)
        })
        .filter_map(|p| diagram_info(p))
        .collect()
}

fn diagrams(dir: &Path) -> Value {
    let list: Vec<Value> = diagram_list(dir)
        .into_iter()
        .map(|d| {
            json!({
                "file": d.file,
                "trajectory": d.trajectory,
                "params": d.params.iter().map(|(k, v)| json!({"key": k, "value": v})).collect::<Vec<_>>(),
                "stop_time": d.stop_time,
            })
        })
        .collect();
    json!(list)
}

fn num(v: &Value, key: &str) -> Result<f64, String> {
    v.get(key)
        .and_then(Value::as_f64)
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("trajectory: `{key}` must be a number"))
}

fn point(v: &Value, key: &str) -> Result<[f64; 3], String> {
    let a = v
        .get(key)
        .and_then(Value::as_array)
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("trajectory: `{key}` must be three numbers"))?;
    let mut p = [0.0; 3];
    for (i, x) in a.iter().enumerate() {
        p[i] = x
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("trajectory: `{key}` must be three numbers"))?;
    }
    Ok(p)
}

fn ron_point(p: [f64; 3]) -> String {
    format!("({:?}, {:?}, {:?})", p[0], p[1], p[2])
}

/// The trajectory block's RON text and its start point.
fn trajectory_block(t: &Value) -> Result<(String, [f64; 3]), String> {
    match t.get("kind").and_then(Value::as_str) {
        Some("circle") => {
            let c = point(t, "center")?;
            let r = num(t, "radius")?;
            let period = num(t, "period")?;
            Ok((
                format!(
                    "Circle(center: {}, radius: {r:?}, plane: \"xy\", period: {period:?}, ramp: 1.0)",
                    ron_point(c)
                ),
                [c[0], c[1] + r, c[2]],
            ))
        }
        Some("line") => {
            let a = point(t, "from")?;
            let b = point(t, "to")?;
            let d = num(t, "duration")?;
            Ok((
                format!(
                    "Line(from: {}, to: {}, start: 0.5, duration: {d:?})",
                    ron_point(a),
                    ron_point(b)
                ),
                a,
            ))
        }
        Some("waypoints") => {
            let pts = t
                .get("points")
                .and_then(Value::as_array)
                .ok_or("trajectory: `points` must be a list of [x, y, z]")?;
            let mut rows = Vec::new();
            for p in pts {
                let w = point(&json!({ "p": p }), "p")?;
                rows.push(w);
            }
            if rows.len() < 2 {
                return Err("trajectory: waypoints need at least two points".into());
            }
            let dt = num(t, "segment")?;
            let times: Vec<String> = (0..rows.len())
                .map(|i| format!("{:?}", 0.5 + dt * i as f64))
                .collect();
            let text: Vec<String> = rows
                .iter()
                .map(|p| format!("[{:?}, {:?}, {:?}]", p[0], p[1], p[2]))
                .collect();
            Ok((
                format!(
                    "Waypoints(points: [{}], times: [{}])",
                    text.join(", "),
                    times.join(", ")
                ),
                rows[0],
            ))
        }
        _ => Err("trajectory: `kind` must be circle, line or waypoints".into()),
    }
}

fn run(s: &Server, req: &Value) -> Value {
    let fail = |m: String| json!({"ok": false, "errors": m});
    let Some(file) = req.get("diagram").and_then(Value::as_str) else {
        return fail("`diagram` is missing".into());
    };
    let Some(info) = diagram_list(&s.diagrams)
        .into_iter()
        .find(|d| d.file == file)
    else {
        return fail(format!(
            "no controller diagram `{file}` in {}",
            s.diagrams.display()
        ));
    };
    let mut args: Vec<String> = Vec::new();
    if let Some(t) = req.get("trajectory").filter(|t| !t.is_null()) {
        let (block, start) = match trajectory_block(t) {
            Ok(x) => x,
            Err(m) => return fail(m),
        };
        args.push("--replace".into());
        args.push(format!("{}={block}", info.trajectory));
        for b in &info.initial {
            args.push("--set".into());
            args.push(format!("{b}.initial={}", ron_point(start)));
        }
    }
    if let Some(p) = req.get("params").and_then(Value::as_object) {
        for (k, v) in p {
            let Some(x) = v.as_f64() else {
                return fail(format!("parameter `{k}` must be a number"));
            };
            args.push("--set".into());
            args.push(format!("{k}={x:?}"));
        }
    }
    if let Some(t) = req.get("stop_time").and_then(Value::as_f64) {
        args.push("--stop-time".into());
        args.push(format!("{t}"));
    }
    let id = s.next_run.fetch_add(1, Ordering::Relaxed);
    let out = s.runs.join(format!("run-{id}"));
    let mut cmd = std::process::Command::new(&s.exe);
    cmd.arg("run")
        .arg(s.diagrams.join(file))
        .arg("--out")
        .arg(&out)
        .args(&args)
        .stdin(std::process::Stdio::null());
    let output = match cmd.output() {
        Ok(o) => o,
        Err(e) => return fail(format!("cannot start {}: {e}", s.exe.display())),
    };
    let code = output.status.code().unwrap_or(-1);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let metrics: Value = std::fs::read_to_string(out.join("metrics.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let plots: Vec<String> = [
        "tracking_error.png",
        "path.png",
        "slider_positions.png",
        "voltages.png",
    ]
    .iter()
    .filter(|f| out.join(f).exists())
    .map(|f| format!("/runs/{id}/{f}"))
    .collect();
    let animation = glide_anim::animations_in(&out)
        .ok()
        .and_then(|a| a.first().cloned())
        .and_then(|stem| glide_anim::read_results(&out, &stem).ok())
        .map(|(scene, motion)| glide_anim::html::viewer_data(&scene, &motion.decimate(0.02)))
        .unwrap_or(Value::Null);
    let mut command = vec![
        "glide".to_string(),
        "run".into(),
        format!("diagrams/{file}"),
    ];
    command.extend(args.iter().map(|a| {
        if a.contains([' ', '(', '"']) {
            format!("'{a}'")
        } else {
            a.clone()
        }
    }));
    json!({
        "ok": code == 0,
        "exit_code": code,
        "errors": stderr,
        "log": stdout,
        "command": command.join(" "),
        "metrics": metrics,
        "plots": plots,
        "animation": animation,
        "run": id,
    })
}
