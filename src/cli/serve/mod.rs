//! `glide serve`: a local web page for high-level control of the Isoglide3, as the seed paper's interface:
//! jog the platform with live inverse kinematics, choose a trajectory and a controller diagram, run it
//! (through this same `glide` binary, so runs, blocks and error messages are the CLI's) and see its plots
//! and animation. A small HTTP/1.1 server on the standard library, bound to 127.0.0.1 by default, that
//! answers only requests addressed to itself and holds every connection and run within bounds.

mod api;
mod http;
mod runs;

use std::collections::VecDeque;
use std::hash::{BuildHasher, Hasher};
use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::cli::Exit;
use crate::cli::bad;
use crate::cli::ig3::RobotArgs;
use glide_core::Registry;
use http::{NoRequest, Request, respond, respond_json};
use runs::{RunContext, RunLimits, Runs};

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
    /// A further name the page may be reached by (`Host` header), e.g. the machine's name when bound to
    /// another address; may be given more than once. The bound address and `localhost` are always
    /// accepted.
    #[arg(long = "allow-host", value_name = "NAME")]
    allow_host: Vec<String>,
    /// Directory of the controller diagrams the page offers.
    #[arg(long, default_value = "diagrams")]
    diagrams: PathBuf,
    /// Runs at once; a request beyond gets 429 Too Many Requests.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=16))]
    max_runs: u32,
    /// The longest simulated time a request may ask for, in seconds.
    #[arg(long, default_value_t = 120.0)]
    max_stop_time: f64,
    /// The longest a run may take, in wall-clock seconds; it is ended after that.
    #[arg(long, default_value_t = 300.0)]
    max_run_seconds: f64,
    /// The most bytes one run may write; it is ended when it writes more.
    #[arg(long, default_value_t = 256 << 20)]
    max_output: u64,
    /// Finished runs whose files are kept (the oldest are removed).
    #[arg(long, default_value_t = 16)]
    keep_runs: usize,
}

const PAGE: &str = include_str!("assets/control.html");
const PAGE_JS: &str = include_str!("assets/control.js");

/// Threads serving connections, started with the server. With each request bounded ([`http::MAX_HEAD`],
/// [`http::MAX_BODY`]) and [`MAX_QUEUED`] connections at most waiting for a thread, the server's memory
/// stays below about 32 × 3 MiB plus the answers being written, whatever the number of clients.
const WORKERS: usize = 32;
/// Accepted connections waiting for a thread; past that the oldest waiting one is closed.
const MAX_QUEUED: usize = 64;
/// Stack of a connection's thread.
const CONN_STACK: usize = 2 << 20;

/// The server: what it serves, to whom, and its runs.
struct Server {
    robot: glide_ig3::Robot,
    diagrams: PathBuf,
    exe: PathBuf,
    runs: Runs,
    /// The `Host` values accepted, `name:port`, lower case.
    hosts: Vec<String>,
    /// The token the page carries in state-changing requests (`X-Glide-Token`).
    token: String,
    /// Set by SIGINT / SIGTERM.
    stop: Arc<AtomicBool>,
    conns: Conns,
}

/// The connections: those accepted and waiting for a thread, and those whose request a thread is
/// still reading (the first to be dropped when every thread is taken and a new client comes).
#[derive(Default)]
struct Conns {
    queue: Mutex<VecDeque<TcpStream>>,
    ready: Condvar,
    idle: AtomicUsize,
    next: AtomicU64,
    reading: Mutex<VecDeque<(u64, TcpStream)>>,
}

/// Runs the server until SIGINT or SIGTERM; then ends every run, removes the run directories and exits 130.
pub fn serve(_reg: &Registry, a: ServeArgs) -> Exit {
    let mut server = match start(&a) {
        Ok(s) => s,
        Err(m) => return bad(m),
    };
    let listener = match TcpListener::bind((a.host.as_str(), a.port)) {
        Ok(l) => l,
        Err(e) => return bad(format!("cannot listen on {}:{}: {e}", a.host, a.port)),
    };
    let port = listener.local_addr().map(|s| s.port()).unwrap_or(a.port);
    server.hosts = allowed_hosts(&a.host, &a.allow_host, port);
    let server = Arc::new(server);
    // Written, not printed: a closed stdout must not stop the server.
    let mut o = std::io::stdout();
    let _ = writeln!(o, "Glide control page: http://{}:{port}/", a.host);
    let _ = writeln!(
        o,
        "(runs are written under {}; Ctrl-C stops)",
        server.runs.root().display()
    );
    let _ = o.flush();
    // Accepting blocks on its own thread (polling a non-blocking listener delays every connection by
    // the polling interval); this thread waits for the stop flag and then ends the runs.
    for i in 0..=WORKERS {
        let s = Arc::clone(&server);
        let b = std::thread::Builder::new().stack_size(CONN_STACK);
        let started = if i == WORKERS {
            let listener = match listener.try_clone() {
                Ok(l) => l,
                Err(e) => return bad(format!("cannot start the server: {e}")),
            };
            b.name("glide-serve-accept".into())
                .spawn(move || accept_connections(&s, &listener))
        } else {
            b.name("glide-serve-worker".into())
                .spawn(move || serve_connections(&s))
        };
        if let Err(e) = started {
            return bad(format!("cannot start the server: {e}"));
        }
    }
    while !server.stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
    shut_down(&server);
    Exit::Interrupted
}

/// Checks the options and makes the server (its `hosts` are filled in once the port is known).
fn start(a: &ServeArgs) -> Result<Server, String> {
    let robot = crate::cli::robot_of(&a.robot)?;
    if !a.diagrams.is_dir() {
        return Err(format!(
            "--diagrams {}: not a directory",
            a.diagrams.display()
        ));
    }
    for (name, v) in [
        ("--max-stop-time", a.max_stop_time),
        ("--max-run-seconds", a.max_run_seconds),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("{name} must be a positive number of seconds"));
        }
    }
    let exe = std::env::current_exe()
        .map_err(|e| format!("cannot find the glide executable to run diagrams with: {e}"))?;
    let limits = RunLimits {
        max_runs: a.max_runs as usize,
        max_stop_time: a.max_stop_time,
        max_seconds: a.max_run_seconds,
        max_output: a.max_output,
        keep: a.keep_runs.max(1),
    };
    let runs = Runs::new(limits).map_err(|e| format!("cannot make the runs directory: {e}"))?;
    // SIGINT / SIGTERM only set the flag: the accept loop then ends every child before the server exits,
    // however many signals come.
    let stop = Arc::new(AtomicBool::new(false));
    #[cfg(unix)]
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, stop.clone());
    }
    Ok(Server {
        robot,
        diagrams: a.diagrams.clone(),
        exe,
        runs,
        hosts: Vec::new(),
        token: token(),
        stop,
        conns: Conns::default(),
    })
}

/// The `Host` values a request may carry: the bound address, the loopback names and `--allow-host`
/// names, each with the port.
fn allowed_hosts(bound: &str, extra: &[String], port: u16) -> Vec<String> {
    let mut names: Vec<String> = vec![bound.to_string(), "localhost".into(), "127.0.0.1".into()];
    if bound == "::1" {
        names.push("[::1]".into());
    }
    names.extend(extra.iter().cloned());
    names
        .iter()
        .map(|n| format!("{}:{port}", n.to_ascii_lowercase()))
        .collect()
}

/// 128 random bits as hex, from the standard library's randomly keyed hasher (seeded by the system's
/// random source), so no further crate is needed.
fn token() -> String {
    let half = || {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u128(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0),
        );
        h.finish()
    };
    format!("{:016x}{:016x}", half(), half())
}

/// Accepts connections until the stop flag is set and queues them for the [`WORKERS`]: at most
/// [`MAX_QUEUED`] wait (the oldest waiting is closed past that), and when no thread is free the
/// connection that has been sending its request longest is dropped, so a client that connects and
/// idles holds a thread only until others come.
fn accept_connections(server: &Server, listener: &TcpListener) {
    let c = &server.conns;
    while !server.stop.load(Ordering::Relaxed) {
        let stream = match listener.accept() {
            Ok((stream, _)) => stream,
            Err(_) => {
                // Out of file descriptors, or a connection reset before it was taken: try again shortly.
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        };
        if let Ok(mut q) = c.queue.lock() {
            if q.len() >= MAX_QUEUED {
                q.pop_front();
            }
            q.push_back(stream);
        }
        c.ready.notify_one();
        if c.idle.load(Ordering::Acquire) == 0 {
            drop_oldest_reading(c);
        }
    }
}

/// A worker: takes queued connections one after another and serves each.
fn serve_connections(server: &Server) {
    let c = &server.conns;
    loop {
        let stream = {
            let Ok(mut q) = c.queue.lock() else { return };
            loop {
                if let Some(s) = q.pop_front() {
                    break s;
                }
                c.idle.fetch_add(1, Ordering::AcqRel);
                let woken = c.ready.wait(q);
                c.idle.fetch_sub(1, Ordering::AcqRel);
                let Ok(w) = woken else { return };
                q = w;
            }
        };
        connection(server, stream);
    }
}

/// Drops the connection that has been sending its request longest, if any.
fn drop_oldest_reading(c: &Conns) {
    if let Some((_, s)) = c.reading.lock().ok().and_then(|mut w| w.pop_front()) {
        let _ = s.shutdown(std::net::Shutdown::Both);
    }
}

/// Ends every run (their watchers see the stop flag), waits for them a few seconds at most, and removes
/// the run directories.
fn shut_down(server: &Server) {
    let until = Instant::now() + Duration::from_secs(5);
    while server.runs.going() > 0 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = std::fs::remove_dir_all(server.runs.root());
}

/// Serves one connection: its request (read while it is listed as reading), then the answer.
fn connection(s: &Server, stream: TcpStream) {
    let id = s.conns.next.fetch_add(1, Ordering::Relaxed);
    if let (Ok(clone), Ok(mut w)) = (stream.try_clone(), s.conns.reading.lock()) {
        w.push_back((id, clone));
    }
    let req = http::read_request(&stream, Instant::now() + http::REQUEST_TIME);
    if let Ok(mut w) = s.conns.reading.lock() {
        w.retain(|(i, _)| *i != id);
    }
    let _ = match req {
        Ok(req) => handle(s, &stream, &req),
        Err(NoRequest::Gone) => Ok(()),
        Err(NoRequest::Refused(status, why)) => respond(
            &stream,
            status,
            "text/plain; charset=utf-8",
            &[],
            why.as_bytes(),
        ),
    };
}

/// Refuses a request not addressed to this server (`Host`), and a state-changing one that is not from
/// its own page (an `Origin` that is not the server's, or neither `Origin` nor the page's token).
fn guard(s: &Server, req: &Request) -> Result<(), String> {
    let host = req.header("host").unwrap_or("").to_ascii_lowercase();
    if !s.hosts.contains(&host) {
        return Err(format!(
            "this server answers requests for {} only, not for `{}`",
            s.hosts.join(", "),
            host.chars().take(100).collect::<String>()
        ));
    }
    if req.method == "GET" || req.method == "HEAD" {
        return Ok(());
    }
    let origin = req.header("origin").map(str::to_ascii_lowercase);
    let token = req.header("x-glide-token");
    match (origin, token) {
        (Some(o), _) if !s.hosts.iter().any(|h| o == format!("http://{h}")) => Err(format!(
            "requests from `{}` may not change anything here",
            o.chars().take(100).collect::<String>()
        )),
        (Some(_), _) => Ok(()),
        (None, Some(t)) if t == s.token => Ok(()),
        _ => Err(
            "a request that changes something must come from the control page (Origin) or carry its token (X-Glide-Token)"
                .into(),
        ),
    }
}

/// Answers one request.
fn handle(s: &Server, stream: &TcpStream, req: &Request) -> std::io::Result<()> {
    if let Err(why) = guard(s, req) {
        return respond(
            stream,
            "403 Forbidden",
            "text/plain; charset=utf-8",
            &[],
            why.as_bytes(),
        );
    }
    let ok = |v: &Value| respond_json(stream, "200 OK", &[], v);
    match (req.method.as_str(), req.path.as_str()) {
        ("GET", "/") => {
            let page = PAGE
                .replace("/*VIEWER_CSS*/", glide_anim::html::VIEWER_CSS)
                .replace("/*VIEWER_JS*/", glide_anim::html::VIEWER_JS)
                .replace("/*CONTROL_JS*/", PAGE_JS)
                .replace("GLIDE_TOKEN", &s.token);
            respond(
                stream,
                "200 OK",
                "text/html; charset=utf-8",
                &[],
                page.as_bytes(),
            )
        }
        ("GET", "/api/robot") => ok(&api::robot_json(&s.robot)),
        ("GET", "/api/ik") => ok(&api::ik(&s.robot, &req.query)),
        ("GET", "/api/pose") => ok(&api::pose(&s.robot, &req.query)),
        ("GET", "/api/diagrams") => ok(&api::diagrams(&s.diagrams)),
        ("GET", "/api/status") => ok(&s.runs.status()),
        ("POST", "/api/run") => {
            let answer = match serde_json::from_slice::<Value>(&req.body) {
                Ok(v) => {
                    let cx = RunContext {
                        runs: &s.runs,
                        diagrams: &s.diagrams,
                        exe: &s.exe,
                        stop: &s.stop,
                    };
                    runs::run(&cx, stream, &v)
                }
                Err(e) => Some((
                    "400 Bad Request",
                    json!({"ok": false, "errors": format!("the request is not JSON: {e}")}),
                )),
            };
            match answer {
                Some((status, v)) if status.starts_with("429") => {
                    respond_json(stream, status, &[("Retry-After", "5")], &v)
                }
                Some((status, v)) => respond_json(stream, status, &[], &v),
                None => Ok(()),
            }
        }
        ("GET", p) if p.starts_with("/runs/") => run_file(s, stream, &p["/runs/".len()..]),
        _ => respond(stream, "404 Not Found", "text/plain", &[], b"not found"),
    }
}

/// Serves `ID/FILE` of a run: a plain file name in a run's directory, a regular file.
fn run_file(s: &Server, stream: &TcpStream, rest: &str) -> std::io::Result<()> {
    let not_found = || respond(stream, "404 Not Found", "text/plain", &[], b"not found");
    let Some((id, file)) = rest.split_once('/') else {
        return not_found();
    };
    let ok = !id.is_empty()
        && id.chars().all(|c| c.is_ascii_digit())
        && !file.is_empty()
        && file
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        && !file.starts_with('.');
    let path = s.runs.dir(id).join(file);
    let regular = ok && std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file());
    match (regular, std::fs::read(&path)) {
        (true, Ok(bytes)) => {
            let ctype = match Path::new(file).extension().and_then(|e| e.to_str()) {
                Some("png") => "image/png",
                Some("svg") => "image/svg+xml",
                Some("html") => "text/html; charset=utf-8",
                Some("json") => "application/json",
                Some("csv") => "text/csv",
                _ => "application/octet-stream",
            };
            respond(stream, "200 OK", ctype, &[], &bytes)
        }
        _ => not_found(),
    }
}
