//! Runs started from the control page: a request checked against the diagram's tunable numbers and the
//! server's bounds, one `glide run` child per run in its own directory, watched until it ends, its
//! client goes away, it passes a bound, or the server stops.

use std::io::Read;
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use super::api::{self, DiagramInfo};

/// The most bytes of a child's stdout or stderr kept for the answer (the rest is read and dropped).
const MAX_CAPTURE: usize = 64 * 1024;
/// How often a running child, its client and its output are looked at.
const POLL: Duration = Duration::from_millis(20);

/// The bounds on runs, from `glide serve`'s options.
#[derive(Clone, Debug)]
pub(super) struct RunLimits {
    /// Runs at once; a request beyond is answered 429.
    pub max_runs: usize,
    /// The longest simulated time a request may ask for, in seconds.
    pub max_stop_time: f64,
    /// The longest a run may take, in wall-clock seconds.
    pub max_seconds: f64,
    /// The most bytes a run may write.
    pub max_output: u64,
    /// Finished run directories kept (older ones are removed).
    pub keep: usize,
}

/// One run going on.
#[derive(Clone, Debug)]
struct Active {
    id: usize,
    pid: u32,
    started: Instant,
}

/// The runs of one server: their directory (new, unpredictable, 0700, removed when the server stops)
/// and the ones going on.
pub(super) struct Runs {
    root: tempfile::TempDir,
    next: AtomicUsize,
    active: Mutex<Vec<Active>>,
    /// The bounds.
    pub limits: RunLimits,
}

/// How a request for a run ended: the status line and the JSON answer, or nothing when the client left.
pub(super) type Answer = Option<(&'static str, Value)>;

impl Runs {
    /// Makes the runs directory under the system's temporary directory.
    pub fn new(limits: RunLimits) -> std::io::Result<Runs> {
        let mut builder = tempfile::Builder::new();
        builder.prefix("glide-serve-");
        // Only this user may list or write it (the default would follow the umask, often 0755).
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o700));
        }
        let root = builder.tempdir()?;
        Ok(Runs {
            root,
            next: AtomicUsize::new(1),
            active: Mutex::new(Vec::new()),
            limits,
        })
    }

    /// Where the runs are written.
    pub fn root(&self) -> &Path {
        self.root.path()
    }

    /// The directory of run `id`.
    pub fn dir(&self, id: &str) -> PathBuf {
        self.root.path().join(format!("run-{id}"))
    }

    /// The runs going on, as `/api/status` gives them.
    pub fn status(&self) -> Value {
        let active = self.active.lock().map(|a| a.clone()).unwrap_or_default();
        let l = &self.limits;
        json!({
            "runs": active.iter().map(|a| json!({"run": a.id, "pid": a.pid,
                "seconds": a.started.elapsed().as_secs_f64()})).collect::<Vec<_>>(),
            "limits": {"max_runs": l.max_runs, "max_stop_time": l.max_stop_time,
                "max_run_seconds": l.max_seconds, "max_output_bytes": l.max_output},
        })
    }

    /// The number of runs going on.
    pub fn going(&self) -> usize {
        self.active.lock().map(|a| a.len()).unwrap_or(0)
    }

    /// Removes finished run directories past the newest [`RunLimits::keep`].
    fn prune(&self) {
        let active: Vec<usize> = self
            .active
            .lock()
            .map(|a| a.iter().map(|r| r.id).collect())
            .unwrap_or_default();
        let mut ids: Vec<usize> = std::fs::read_dir(self.root.path())
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .filter_map(|e| e.file_name().to_str()?.strip_prefix("run-")?.parse().ok())
                    .filter(|id| !active.contains(id))
                    .collect()
            })
            .unwrap_or_default();
        ids.sort_unstable();
        let excess = ids.len().saturating_sub(self.limits.keep);
        for id in &ids[..excess] {
            let _ = std::fs::remove_dir_all(self.dir(&id.to_string()));
        }
    }
}

/// Everything a run needs from the server.
pub(super) struct RunContext<'a> {
    /// The runs.
    pub runs: &'a Runs,
    /// The diagrams directory.
    pub diagrams: &'a Path,
    /// The `glide` executable.
    pub exe: &'a Path,
    /// Set when the server is stopping.
    pub stop: &'a AtomicBool,
}

/// Answers one `POST /api/run`: checks the request, runs it, and reports the result (or nothing when the
/// client went away and the run was cancelled).
pub(super) fn run(cx: &RunContext<'_>, client: &TcpStream, req: &Value) -> Answer {
    let (file, args) = match run_args(cx, req) {
        Ok(x) => x,
        Err(m) => return Some(("400 Bad Request", json!({"ok": false, "errors": m}))),
    };
    let runs = cx.runs;
    let id = runs.next.fetch_add(1, Ordering::Relaxed);
    let out = runs.dir(&id.to_string());
    if let Err(e) = std::fs::create_dir(&out) {
        return Some((
            "500 Internal Server Error",
            json!({"ok": false, "errors": format!("cannot make the run directory: {e}")}),
        ));
    }
    let mut cmd = Command::new(cx.exe);
    cmd.arg("run")
        .arg(cx.diagrams.join(&file))
        .arg("--out")
        .arg(&out)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // The slot is taken and the child started under one lock, so no more than `max_runs` ever run.
    let child = {
        let Ok(mut active) = runs.active.lock() else {
            return Some(("500 Internal Server Error", json!({"ok": false})));
        };
        if active.len() >= runs.limits.max_runs {
            let _ = std::fs::remove_dir(&out);
            return Some((
                "429 Too Many Requests",
                json!({"ok": false, "errors": format!(
                    "{} runs are going on, the most this server takes at once (--max-runs); try again when one ends",
                    active.len())}),
            ));
        }
        match cmd.spawn() {
            Ok(c) => {
                active.push(Active {
                    id,
                    pid: c.id(),
                    started: Instant::now(),
                });
                c
            }
            Err(e) => {
                return Some((
                    "500 Internal Server Error",
                    json!({"ok": false, "errors": format!("cannot start {}: {e}", cx.exe.display())}),
                ));
            }
        }
    };
    let ended = watch(cx, client, child, &out);
    if let Ok(mut a) = runs.active.lock() {
        a.retain(|r| r.id != id);
    }
    let answer = match ended {
        Ended::Cancelled => None,
        Ended::Exited {
            code,
            stdout,
            stderr,
        } => Some((
            "200 OK",
            report(id, &file, &args, &out, code, stdout, stderr),
        )),
        Ended::Stopped {
            why,
            stdout,
            stderr,
        } => {
            let mut r = report(id, &file, &args, &out, -1, stdout, stderr);
            r["errors"] = Value::String(format!(
                "{why}\n{}",
                r["errors"].as_str().unwrap_or_default()
            ));
            Some(("200 OK", r))
        }
    };
    runs.prune();
    answer
}

/// How a watched child ended.
enum Ended {
    /// It exited by itself.
    Exited {
        code: i32,
        stdout: String,
        stderr: String,
    },
    /// It was ended for a reason the answer gives.
    Stopped {
        why: String,
        stdout: String,
        stderr: String,
    },
    /// Its client went away; it was ended and no answer is owed.
    Cancelled,
}

/// Waits for `child`, ending it when its client goes away, the server stops, or it passes the
/// wall-clock or output bound.
fn watch(cx: &RunContext<'_>, client: &TcpStream, mut child: Child, out: &Path) -> Ended {
    let stdout = capture(child.stdout.take());
    let stderr = capture(child.stderr.take());
    let limits = &cx.runs.limits;
    let started = Instant::now();
    let mut last_size_check = started;
    let why = loop {
        match child.try_wait() {
            Ok(Some(_)) if dir_size(out, 2) > limits.max_output => {
                // It ended before the last look at its size: what it wrote over the bound goes.
                let _ = std::fs::remove_dir_all(out);
                return Ended::Stopped {
                    why: over_output(limits.max_output),
                    stdout: join(stdout),
                    stderr: join(stderr),
                };
            }
            Ok(Some(status)) => {
                return Ended::Exited {
                    code: status.code().unwrap_or(-1),
                    stdout: join(stdout),
                    stderr: join(stderr),
                };
            }
            Ok(None) => {}
            Err(e) => break Some(format!("cannot wait for the run: {e}")),
        }
        if cx.stop.load(Ordering::Relaxed) {
            break Some("the server is stopping".to_string());
        }
        if client_gone(client) {
            break None;
        }
        if started.elapsed().as_secs_f64() > limits.max_seconds {
            break Some(format!(
                "the run was stopped after {} s, the most a run may take (--max-run-seconds)",
                limits.max_seconds
            ));
        }
        if last_size_check.elapsed() >= Duration::from_millis(200) {
            last_size_check = Instant::now();
            if dir_size(out, 2) > limits.max_output {
                break Some(over_output(limits.max_output));
            }
        }
        std::thread::sleep(POLL);
    };
    let _ = child.kill();
    let _ = child.wait();
    match why {
        None => Ended::Cancelled,
        Some(why) => Ended::Stopped {
            why,
            stdout: join(stdout),
            stderr: join(stderr),
        },
    }
}

fn over_output(max: u64) -> String {
    format!(
        "the run was stopped: it wrote more than {max} bytes, the most a run may write (--max-output)"
    )
}

/// Reads a child's pipe on its own thread: the first [`MAX_CAPTURE`] bytes kept, the rest drained.
fn capture<R: Read + Send + 'static>(pipe: Option<R>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let Some(mut p) = pipe else {
            return String::new();
        };
        let mut kept = Vec::new();
        let _ = (&mut p).take(MAX_CAPTURE as u64).read_to_end(&mut kept);
        let dropped = std::io::copy(&mut p, &mut std::io::sink()).unwrap_or(0);
        let mut s = String::from_utf8_lossy(&kept).into_owned();
        if dropped > 0 {
            s.push_str(&format!("\n... and {dropped} more bytes"));
        }
        s
    })
}

fn join(h: std::thread::JoinHandle<String>) -> String {
    h.join().unwrap_or_default()
}

/// Whether the client closed its connection (a waiting browser keeps it open).
fn client_gone(client: &TcpStream) -> bool {
    if client.set_nonblocking(true).is_err() {
        return true;
    }
    let r = client.peek(&mut [0u8; 1]);
    let _ = client.set_nonblocking(false);
    match r {
        Ok(0) => true,
        Ok(_) => false,
        Err(e) => e.kind() != std::io::ErrorKind::WouldBlock,
    }
}

/// The bytes of the regular files under `dir`, `depth` levels down (links are not followed).
fn dir_size(dir: &Path, depth: usize) -> u64 {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return 0;
    };
    rd.filter_map(|e| e.ok())
        .map(|e| match e.metadata() {
            Ok(m) if m.is_file() => m.len(),
            Ok(m) if m.is_dir() && depth > 0 => dir_size(&e.path(), depth - 1),
            _ => 0,
        })
        .sum()
}

/// The diagram file and the `glide run` arguments a request asks for, each part checked: the diagram is
/// one on offer, every parameter is one of its tunable numbers with a finite number, the trajectory is
/// well formed and the stop time within the bound.
fn run_args(cx: &RunContext<'_>, req: &Value) -> Result<(String, Vec<String>), String> {
    let Some(file) = req.get("diagram").and_then(Value::as_str) else {
        return Err("`diagram` is missing".into());
    };
    let Some(info) = api::diagram_list(cx.diagrams)
        .into_iter()
        .find(|d| d.file == file)
    else {
        return Err(format!(
            "no controller diagram `{file}` in {}",
            cx.diagrams.display()
        ));
    };
    let mut args: Vec<String> = Vec::new();
    if let Some(t) = req.get("trajectory").filter(|t| !t.is_null()) {
        let (block, start) = api::trajectory_block(t)?;
        args.push("--replace".into());
        args.push(format!("{}={block}", info.trajectory));
        for b in &info.initial {
            args.push("--set".into());
            args.push(format!("{b}.initial={}", api::ron_point(start)));
        }
    }
    if let Some(p) = req.get("params").filter(|p| !p.is_null()) {
        let Some(p) = p.as_object() else {
            return Err("`params` must be an object of numbers".into());
        };
        for (k, v) in p {
            let x = checked_param(&info, k, v)?;
            args.push("--set".into());
            args.push(format!("{k}={x:?}"));
        }
    }
    let stop = match req.get("stop_time").filter(|t| !t.is_null()) {
        Some(t) => Some(
            t.as_f64()
                .filter(|t| t.is_finite() && *t > 0.0)
                .ok_or("`stop_time` must be a positive number of seconds")?,
        ),
        None => None,
    };
    let effective = stop.or(info.stop_time).unwrap_or(0.0);
    let max = cx.runs.limits.max_stop_time;
    if effective > max {
        return Err(format!(
            "a stop time of {effective} s is longer than this server runs (at most {max} s of simulated time, --max-stop-time)"
        ));
    }
    if let Some(t) = stop {
        args.push("--stop-time".into());
        args.push(format!("{t:?}"));
    }
    Ok((info.file, args))
}

/// A request's parameter checked against the diagram's tunable numbers: a known name, a finite number.
fn checked_param(info: &DiagramInfo, key: &str, v: &Value) -> Result<f64, String> {
    if !info.params.iter().any(|(k, _)| k == key) {
        let known: Vec<&str> = info.params.iter().map(|(k, _)| k.as_str()).collect();
        let shown: String = key.chars().take(80).collect();
        return Err(format!(
            "`{shown}` is not a tunable parameter of {}; its tunable parameters: {}",
            info.file,
            known.join(", ")
        ));
    }
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("parameter `{key}` must be a number"))
}

/// The answer for a finished run: its exit code, messages, metrics, plots and animation.
fn report(
    id: usize,
    file: &str,
    args: &[String],
    out: &Path,
    code: i32,
    stdout: String,
    stderr: String,
) -> Value {
    let metrics: Value = tree_json(&out.join("metrics.json"));
    let plots: Vec<String> = [
        "tracking_error.png",
        "path.png",
        "slider_positions.png",
        "voltages.png",
    ]
    .iter()
    .filter(|f| out.join(f).is_file())
    .map(|f| format!("/runs/{id}/{f}"))
    .collect();
    let animation = glide_anim::animations_in(out)
        .ok()
        .and_then(|a| a.first().cloned())
        .and_then(|stem| glide_anim::read_results(out, &stem).ok())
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

/// A small JSON file the run wrote, or null.
fn tree_json(path: &Path) -> Value {
    glide_diagram::tree::read_text(path, 1 << 20)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null)
}
