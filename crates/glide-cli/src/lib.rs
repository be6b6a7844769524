//! The `glide` command line: `run`, `check`, `graph` and `blocks`.
//!
//! Exit codes: 0 success, 1 the simulation failed (results so far are written), 2 bad input (diagram, options
//! or files).
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use glide_core::{BlockDoc, Context, Method, Observer, Registry, RunOutcome, simulate};
use glide_diagram::{LoadOptions, Loaded, load_file};

/// Exit code of a successful command.
pub const EXIT_OK: u8 = 0;
/// Exit code of a simulation that failed (NaN, step too small, a block error).
pub const EXIT_SIM_FAILED: u8 = 1;
/// Exit code of bad input: a malformed diagram, unknown block, bad option, unreadable file.
pub const EXIT_BAD_INPUT: u8 = 2;

const AFTER_HELP: &str = "Exit codes:\n  0  success\n  1  the simulation failed (results computed so far are written)\n  2  bad input: malformed diagram, unknown block type, bad parameter or option, unreadable file";

#[derive(Parser, Debug)]
#[command(name = "glide", version, about = "Glide: block-diagram simulation of controlled mechanisms", after_help = AFTER_HELP)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Simulate a diagram; writes one CSV per scope and summary.json into the output directory.
    #[command(after_help = AFTER_HELP)]
    Run {
        /// Diagram file (.ron).
        file: PathBuf,
        /// Output directory [default: out/<diagram name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Stop time in seconds (overrides the file).
        #[arg(long)]
        stop_time: Option<f64>,
        /// Solver: euler, rk4, ode23, ode45 (overrides the file).
        #[arg(long)]
        solver: Option<String>,
        /// Fixed step in seconds (overrides the file).
        #[arg(long)]
        step: Option<f64>,
        /// Parameter override `block.param=value` (RON value), repeatable.
        #[arg(long = "set", value_name = "BLOCK.PARAM=VALUE")]
        set: Vec<String>,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Load and compile a diagram without running it.
    #[command(after_help = AFTER_HELP)]
    Check {
        /// Diagram file (.ron).
        file: PathBuf,
        /// Parameter override `block.param=value`, repeatable.
        #[arg(long = "set", value_name = "BLOCK.PARAM=VALUE")]
        set: Vec<String>,
    },
    /// Print the diagram as Graphviz DOT (blocks in execution order, feedthrough edges solid).
    Graph {
        /// Diagram file (.ron).
        file: PathBuf,
    },
    /// Isoglide3 robot: inverse and forward kinematics, workspace.
    Ig3 {
        #[command(subcommand)]
        cmd: Ig3Cmd,
    },
    /// List block types, or document one.
    Blocks {
        /// A block type to document.
        r#type: Option<String>,
        /// Machine-readable JSON.
        #[arg(long)]
        json: bool,
        /// The block reference as Markdown (this is docs/blocks.md).
        #[arg(long, conflicts_with = "json")]
        markdown: bool,
    },
}

#[derive(clap::Args, Debug)]
struct RobotArgs {
    /// Robot file (RON) [default: the built-in design, as diagrams/robots/isoglide3.ron].
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Override a robot number: l1, l2, l, d, home, stroke, branch (e.g. `--set l1=0.6`), repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Assembly branch per leg, e.g. `1,-1,1`.
    #[arg(long, allow_hyphen_values = true)]
    branch: Option<String>,
}

#[derive(Subcommand, Debug)]
enum Ig3Cmd {
    /// Inverse kinematics: slider positions, passive angles and margins for a platform position.
    #[command(after_help = AFTER_HELP)]
    Ik {
        /// x, m.
        #[arg(allow_negative_numbers = true)]
        x: f64,
        /// y, m.
        #[arg(allow_negative_numbers = true)]
        y: f64,
        /// z, m.
        #[arg(allow_negative_numbers = true)]
        z: f64,
        #[command(flatten)]
        robot: RobotArgs,
        /// One JSON object: {"p", "d", "theta", "margin", ...}.
        #[arg(long)]
        json: bool,
    },
    /// Forward kinematics: platform position, passive angles and margins for slider positions.
    #[command(after_help = AFTER_HELP)]
    Fk {
        /// d1, m.
        #[arg(allow_negative_numbers = true)]
        d1: f64,
        /// d2, m.
        #[arg(allow_negative_numbers = true)]
        d2: f64,
        /// d3, m.
        #[arg(allow_negative_numbers = true)]
        d3: f64,
        #[command(flatten)]
        robot: RobotArgs,
        /// One JSON object: {"p", "d", "theta", "margin", ...}.
        #[arg(long)]
        json: bool,
    },
    /// The workspace on a grid: volume, bounding box, CSV point cloud, PNG margin maps.
    Workspace {
        /// Grid spacing, m.
        #[arg(long, default_value_t = 0.01)]
        resolution: f64,
        /// Minimum leg margin |sin(θi2 - θi1)| for a point to count.
        #[arg(long, default_value_t = 0.2)]
        margin: f64,
        /// Point the slice planes pass through, `x,y,z` [default: the home pose].
        #[arg(long, allow_hyphen_values = true)]
        slice: Option<String>,
        /// Output directory [default: out/ig3_workspace].
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        robot: RobotArgs,
    },
}

fn parse_list(s: &str, what: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("{what}: `{t}` is not a number"))
        })
        .collect()
}

fn robot_of(a: &RobotArgs) -> Result<glide_ig3::Robot, String> {
    let mut r = match &a.robot {
        Some(p) => glide_ig3::Robot::load(p).map_err(|e| e.to_string())?,
        None => glide_ig3::Robot::default(),
    };
    for s in &a.set {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| format!("--set {s}: expected NAME=VALUE"))?;
        let vals = parse_list(
            v.trim()
                .trim_start_matches(['[', '('])
                .trim_end_matches([']', ')']),
            &format!("--set {k}"),
        )?;
        r.set(k.trim(), &vals).map_err(|e| e.to_string())?;
    }
    if let Some(b) = &a.branch {
        let v = parse_list(b, "--branch")?;
        r.set("branch", &v).map_err(|e| e.to_string())?;
    }
    Ok(r)
}

fn pose_json(r: &glide_ig3::Robot, pose: &glide_ig3::Pose) -> serde_json::Value {
    serde_json::json!({
        "p": pose.p,
        "d": pose.d,
        "theta": pose.theta,
        "margin": pose.margin,
        "min_margin": pose.min_margin(),
        "reach": pose.reach,
        "branch": r.branch,
    })
}

fn print_pose(r: &glide_ig3::Robot, pose: &glide_ig3::Pose, json: bool) {
    if json {
        println!("{}", pose_json(r, pose));
        return;
    }
    println!("robot: {}", r.name);
    println!(
        "p      = ({:.6}, {:.6}, {:.6}) m",
        pose.p[0], pose.p[1], pose.p[2]
    );
    println!(
        "d      = ({:.6}, {:.6}, {:.6}) m",
        pose.d[0], pose.d[1], pose.d[2]
    );
    for i in 0..3 {
        println!(
            "leg {}: θ{}1 = {:+.6} rad, θ{}2 = {:+.6} rad, reach {:.6} m, margin {:.6} (branch {:+})",
            i + 1,
            i + 1,
            pose.theta[i][0],
            i + 1,
            pose.theta[i][1],
            pose.reach[i],
            pose.margin[i],
            r.branch[i]
        );
    }
    println!("minimum margin {:.6}", pose.min_margin());
}

fn ig3(cmd: Ig3Cmd) -> u8 {
    let bad = |m: String| {
        eprintln!("error: {m}");
        EXIT_BAD_INPUT
    };
    match cmd {
        Ig3Cmd::Ik {
            x,
            y,
            z,
            robot,
            json,
        }
        | Ig3Cmd::Fk {
            d1: x,
            d2: y,
            d3: z,
            robot,
            json,
        } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            match glide_ig3::ik(&r, [x, y, z]) {
                Ok(pose) => {
                    print_pose(&r, &pose, json);
                    EXIT_OK
                }
                Err(e) => bad(e.to_string()),
            }
        }
        Ig3Cmd::Workspace {
            resolution,
            margin,
            slice,
            out,
            robot,
        } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            if !(resolution.is_finite() && resolution > 0.0) {
                return bad(format!("--resolution must be > 0, got {resolution}"));
            }
            if !(0.0..=1.0).contains(&margin) {
                return bad(format!("--margin must be in [0, 1], got {margin}"));
            }
            let cells = (0..3)
                .map(|i| (2.0 * r.stroke[i] / resolution).round().max(1.0))
                .product::<f64>();
            if cells > 2e9 {
                return bad(format!(
                    "a grid of {cells:.0} cells is too large; use a coarser --resolution"
                ));
            }
            let at = match slice.as_deref().map(|s| parse_list(s, "--slice")) {
                None => r.home,
                Some(Ok(v)) if v.len() == 3 => [v[0], v[1], v[2]],
                Some(Ok(v)) => return bad(format!("--slice needs x,y,z, got {} numbers", v.len())),
                Some(Err(m)) => return bad(m),
            };
            let dir = out.unwrap_or_else(|| PathBuf::from("out/ig3_workspace"));
            if let Err(e) = std::fs::create_dir_all(&dir) {
                return bad(format!("cannot create {}: {e}", dir.display()));
            }
            let t0 = Instant::now();
            let ws = glide_ig3::workspace::Workspace::compute(&r, resolution, margin);
            let n = ws.count();
            let elapsed = t0.elapsed();
            println!("robot: {}", r.name);
            println!(
                "grid {}×{}×{} cells of {resolution} m over the stroke box, margin ≥ {margin}: computed in {:.1} ms",
                ws.n[0],
                ws.n[1],
                ws.n[2],
                elapsed.as_secs_f64() * 1e3
            );
            println!(
                "workspace: {n} cells, volume {:.6} m^3 ({:.1} L)",
                ws.volume(),
                ws.volume() * 1e3
            );
            match ws.bounding_box() {
                Some((lo, hi)) => println!(
                    "bounding box (cell centres): x [{:.3}, {:.3}], y [{:.3}, {:.3}], z [{:.3}, {:.3}] m",
                    lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
                ),
                None => println!("bounding box: empty workspace"),
            }
            let csv = dir.join("workspace.csv");
            if let Err(e) = ws.write_csv(&csv) {
                return bad(format!("cannot write {}: {e}", csv.display()));
            }
            println!("wrote {}", csv.display());
            match ws.write_slices(&dir, at) {
                Ok(files) => {
                    for f in files {
                        println!(
                            "wrote {} (slice through ({:.3}, {:.3}, {:.3}))",
                            f.display(),
                            at[0],
                            at[1],
                            at[2]
                        );
                    }
                    EXIT_OK
                }
                Err(e) => bad(format!("cannot write slices: {e}")),
            }
        }
    }
}

/// The registry of every block type the CLI knows.
pub fn registry() -> Registry {
    let mut reg = Registry::new();
    // Both registrations are of fixed, distinct names; a failure here is a programming error caught by tests.
    if let Err(e) =
        glide_blocks::register(&mut reg).and_then(|()| glide_ig3::blocks::register(&mut reg))
    {
        eprintln!("internal error: {e}");
    }
    for (name, doc) in glide_diagram::builtin_docs() {
        if let Err(e) = reg.reserve(name, doc) {
            eprintln!("internal error: {e}");
        }
    }
    reg
}

/// Runs the command line with the process arguments.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                EXIT_BAD_INPUT
            } else {
                EXIT_OK
            };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    ExitCode::from(dispatch(cli))
}

fn dispatch(cli: Cli) -> u8 {
    let reg = registry();
    match cli.cmd {
        Cmd::Run {
            file,
            out,
            stop_time,
            solver,
            step,
            set,
            quiet,
        } => run(&reg, &file, out, stop_time, solver, step, set, quiet),
        Cmd::Check { file, set } => match load(&reg, &file, set) {
            Ok(l) => {
                println!(
                    "{}: ok: {} blocks, {} connections, {} continuous and {} discrete states, {} rates; solver {}",
                    file.display(),
                    l.model.len(),
                    l.links.len(),
                    l.model.n_continuous_states(),
                    l.model.n_discrete_states(),
                    l.model.rates().len(),
                    l.options.solver.method
                );
                EXIT_OK
            }
            Err(code) => code,
        },
        Cmd::Graph { file } => match load(&reg, &file, Vec::new()) {
            Ok(l) => {
                print!("{}", dot(&l));
                EXIT_OK
            }
            Err(code) => code,
        },
        Cmd::Ig3 { cmd } => ig3(cmd),
        Cmd::Blocks { markdown: true, .. } => {
            print!("{}", blocks_markdown(&reg));
            EXIT_OK
        }
        Cmd::Blocks { r#type, json, .. } => blocks(&reg, r#type.as_deref(), json),
    }
}

fn load(reg: &Registry, file: &Path, set: Vec<String>) -> Result<Loaded, u8> {
    load_file(file, reg, &LoadOptions { overrides: set }).map_err(|e| {
        eprint!("{}", e.render());
        eprintln!(
            "error: {} problem(s) in {}",
            e.diagnostics.len(),
            file.display()
        );
        EXIT_BAD_INPUT
    })
}

struct Progress {
    start: Instant,
    stop: f64,
    t0: f64,
    bar: Option<indicatif::ProgressBar>,
    enabled: bool,
    n: u32,
}

impl Observer for Progress {
    fn on_step(&mut self, t: f64) -> bool {
        self.n = self.n.wrapping_add(1);
        if !self.enabled || !self.n.is_multiple_of(256) {
            return true;
        }
        let elapsed = self.start.elapsed();
        let span = (self.stop - self.t0).max(f64::MIN_POSITIVE);
        let frac = ((t - self.t0) / span).clamp(0.0, 1.0);
        if self.bar.is_none() && elapsed > Duration::from_secs(1) {
            let bar = indicatif::ProgressBar::new(1000);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            self.bar = Some(bar);
        }
        if let Some(b) = &self.bar {
            // Remaining wall time from the average rate so far (simulated time per wall second).
            let eta = if frac > 0.0 {
                elapsed.as_secs_f64() * (1.0 - frac) / frac
            } else {
                f64::NAN
            };
            b.set_message(format!("t = {t:.3} s, about {eta:.0} s left"));
            b.set_position((frac * 1000.0) as u64);
        }
        true
    }
}

#[allow(clippy::too_many_arguments)]
fn run(
    reg: &Registry,
    file: &Path,
    out: Option<PathBuf>,
    stop_time: Option<f64>,
    solver: Option<String>,
    step: Option<f64>,
    set: Vec<String>,
    quiet: bool,
) -> u8 {
    let loaded = match load(reg, file, set) {
        Ok(l) => l,
        Err(c) => return c,
    };
    let mut opts = loaded.options;
    if let Some(t) = stop_time {
        opts.stop_time = t;
    }
    if let Some(s) = solver {
        match s.parse::<Method>() {
            Ok(m) => opts.solver.method = m,
            Err(e) => {
                eprintln!("error: --solver: {e}");
                return EXIT_BAD_INPUT;
            }
        }
    }
    if let Some(h) = step {
        opts.solver.step = Some(h);
    }
    let out_dir = out.unwrap_or_else(|| PathBuf::from("out").join(&loaded.name));
    if let Err(e) = std::fs::create_dir_all(&out_dir) {
        eprintln!(
            "error: cannot create output directory {}: {e}",
            out_dir.display()
        );
        return EXIT_BAD_INPUT;
    }
    let mut ctx = Context::new(&loaded.model);
    let mut progress = Progress {
        start: Instant::now(),
        stop: opts.stop_time,
        t0: opts.start_time,
        bar: None,
        enabled: !quiet && std::io::stderr().is_terminal(),
        n: 0,
    };
    let started = Instant::now();
    let outcome = simulate(&loaded.model, &mut ctx, &opts, &mut progress);
    let wall = started.elapsed().as_secs_f64();
    if let Some(b) = progress.bar.take() {
        b.finish_and_clear();
    }
    if let Some(glide_core::SimError::Options(m)) = &outcome.error {
        eprintln!("error: {m}");
        return EXIT_BAD_INPUT;
    }
    let written = save_results(&loaded, &ctx, &out_dir);
    let summary = summary_json(&loaded, &opts, &outcome, wall, &written);
    let summary_path = out_dir.join("summary.json");
    if let Err(e) = std::fs::write(
        &summary_path,
        serde_json::to_string_pretty(&summary).unwrap_or_default() + "\n",
    ) {
        eprintln!("error: cannot write {}: {e}", summary_path.display());
    }
    let simulated = outcome.stats.t_end - opts.start_time;
    if !quiet {
        let s = &outcome.stats;
        let mut o = std::io::stdout().lock();
        let _ = writeln!(
            o,
            "{}: simulated {simulated:.6} s with {}",
            loaded.name, opts.solver.method
        );
        let _ = writeln!(
            o,
            "  steps {} (rejected {}), derivative evaluations {}, zero crossings {}, time events {}, sample hits {}",
            s.steps, s.rejected, s.rhs_evals, s.zero_crossings, s.time_events, s.sample_hits
        );
        let rtf = if wall > 0.0 {
            simulated / wall
        } else {
            f64::INFINITY
        };
        let _ = writeln!(
            o,
            "  wall time {:.3} ms, real-time factor {rtf:.1}",
            wall * 1e3
        );
        for p in &written {
            let _ = writeln!(o, "  wrote {}", p.display());
        }
        let _ = writeln!(o, "  wrote {}", summary_path.display());
        if let Some(m) = &outcome.stopped {
            let _ = writeln!(o, "  stopped early: {m}");
        }
    }
    match outcome.error {
        Some(e) => {
            eprintln!("error: simulation failed: {e}");
            eprintln!(
                "note: results up to t = {} are in {}",
                outcome.stats.t_end,
                out_dir.display()
            );
            EXIT_SIM_FAILED
        }
        None => EXIT_OK,
    }
}

fn save_results(l: &Loaded, ctx: &Context, dir: &Path) -> Vec<PathBuf> {
    let rec = ctx.recording();
    let mut written = Vec::new();
    for i in 0..l.model.len() {
        if let Some(log) = rec.group(Some(i)) {
            match l.model.block_impl(i).save(&log, dir) {
                Ok(p) => written.extend(p),
                Err(e) => eprintln!("error: block `{}`: {e}", l.model.block(i).name),
            }
        }
    }
    if let Some(log) = rec.group(None) {
        let path = dir.join("log.csv");
        match glide_blocks::sinks::write_csv(&path, &log) {
            Ok(()) => written.push(path),
            Err(e) => eprintln!("error: cannot write {}: {e}", path.display()),
        }
    }
    written
}

fn summary_json(
    l: &Loaded,
    o: &glide_core::SimOptions,
    r: &RunOutcome,
    wall: f64,
    files: &[PathBuf],
) -> serde_json::Value {
    let s = &r.stats;
    let simulated = s.t_end - o.start_time;
    serde_json::json!({
        "diagram": l.name,
        "solver": o.solver.method.to_string(),
        "start_time": o.start_time,
        "stop_time": o.stop_time,
        "t_end": s.t_end,
        "steps": s.steps,
        "rejected_steps": s.rejected,
        "rhs_evals": s.rhs_evals,
        "zero_crossings": s.zero_crossings,
        "time_events": s.time_events,
        "sample_hits": s.sample_hits,
        "rows": s.rows,
        "wall_time_s": wall,
        "real_time_factor": if wall > 0.0 { simulated / wall } else { f64::INFINITY },
        "status": if r.error.is_some() { "failed" } else if r.stopped.is_some() { "stopped" } else { "ok" },
        "error": r.error.as_ref().map(|e| e.to_string()),
        "stopped": r.stopped,
        "files": files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    })
}

fn dot_id(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

/// The diagram as Graphviz DOT: one node per block (name, type, execution index), one edge per connection,
/// solid when the destination input has direct feedthrough, dashed otherwise.
fn dot(l: &Loaded) -> String {
    let mut s = format!(
        "digraph {} {{\n  rankdir=LR;\n  node [shape=box, fontname=\"Helvetica\"];\n",
        dot_id(&l.name)
    );
    let order = l.model.execution_order();
    for (i, b) in l.blocks.iter().enumerate() {
        let pos = order.iter().position(|&k| k == i).unwrap_or(0);
        let st = l.model.sample_time(i);
        s += &format!(
            "  {} [label=\"{}\\n{} #{}\\n{}\"];\n",
            dot_id(&b.name),
            b.name,
            b.type_name,
            pos + 1,
            st
        );
    }
    for link in &l.links {
        let dst = l.model.block_index(&link.dst.block);
        let ft = dst.is_some_and(|d| {
            let info = l.model.block(d);
            let port = link.dst.port.as_deref();
            info.interface
                .inputs
                .iter()
                .enumerate()
                .find(|(k, p)| {
                    port.is_none_or(|q| q == p.name || q.parse::<usize>().ok() == Some(k + 1))
                })
                .is_some_and(|(_, p)| p.feedthrough)
        });
        s += &format!(
            "  {} -> {} [label={}{}];\n",
            dot_id(&link.src.block),
            dot_id(&link.dst.block),
            dot_id(&format!("{} → {}", link.src, link.dst)),
            if ft { "" } else { ", style=dashed" }
        );
    }
    s += "}\n";
    s
}

fn doc_json(name: &str, d: &BlockDoc) -> serde_json::Value {
    serde_json::json!({
        "type": name,
        "category": d.category,
        "summary": d.summary,
        "params": d.params.iter().map(|p| serde_json::json!({"name": p.name, "type": p.kind, "default": p.default, "units": p.units, "meaning": p.meaning})).collect::<Vec<_>>(),
        "inputs": d.inputs.iter().map(|p| serde_json::json!({"name": p.name, "width": p.width, "meaning": p.meaning})).collect::<Vec<_>>(),
        "outputs": d.outputs.iter().map(|p| serde_json::json!({"name": p.name, "width": p.width, "meaning": p.meaning})).collect::<Vec<_>>(),
        "sample_time": d.sample_time,
        "feedthrough": d.feedthrough,
    })
}

/// The block reference in Markdown, grouped by category (docs/blocks.md is this text).
pub fn blocks_markdown(reg: &Registry) -> String {
    let esc = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    let mut cats: Vec<&str> = reg.types().map(|t| t.doc.category).collect();
    cats.sort_unstable();
    cats.dedup();
    let mut s = String::from(
        "# Block reference\n\nGenerated from the block registry by `cargo run -- blocks --markdown > docs/blocks.md`; a test fails \
         when this file is out of date. `glide blocks TYPE` prints the same for one type.\n",
    );
    for c in &cats {
        let names: Vec<&str> = reg
            .types()
            .filter(|t| t.doc.category == *c)
            .map(|t| t.name.as_str())
            .collect();
        s += &format!(
            "\n- **{c}**: {}",
            names
                .iter()
                .map(|n| format!("[{n}](#{})", n.to_lowercase()))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    s += "\n";
    for c in cats {
        s += &format!("\n## {c}\n");
        for bt in reg.types().filter(|t| t.doc.category == c) {
            let d = &bt.doc;
            s += &format!(
                "\n### {}\n\n{}\n\n",
                bt.name,
                d.summary.split_whitespace().collect::<Vec<_>>().join(" ")
            );
            if !d.params.is_empty() {
                s += "| parameter | type | default | units | meaning |\n| --- | --- | --- | --- | --- |\n";
                for p in &d.params {
                    s += &format!(
                        "| `{}` | {} | {} | {} | {} |\n",
                        p.name,
                        esc(p.kind),
                        esc(p.default),
                        esc(p.units),
                        esc(p.meaning)
                    );
                }
                s += "\n";
            }
            let ports = |v: &[glide_core::PortDoc]| {
                if v.is_empty() {
                    "none".to_string()
                } else {
                    v.iter()
                        .map(|p| {
                            format!("`{}` ({}) {}", p.name, p.width, p.meaning)
                                .trim_end()
                                .to_string()
                        })
                        .collect::<Vec<_>>()
                        .join("; ")
                }
            };
            s += &format!(
                "Inputs: {}. Outputs: {}.\n\nSample time: {}. Direct feedthrough: {}.\n",
                ports(&d.inputs),
                ports(&d.outputs),
                d.sample_time,
                d.feedthrough
            );
        }
    }
    s
}

/// Human-readable documentation of one block type.
pub fn doc_text(name: &str, d: &BlockDoc) -> String {
    let mut s = format!("{name} ({})\n\n{}\n\nParameters:\n", d.category, d.summary);
    if d.params.is_empty() {
        s += "  none\n";
    }
    for p in &d.params {
        let units = if p.units.is_empty() {
            String::new()
        } else {
            format!(" [{}]", p.units)
        };
        s += &format!(
            "  {:<12} {} = {}{units}: {}\n",
            p.name, p.kind, p.default, p.meaning
        );
    }
    s += "Inputs:\n";
    if d.inputs.is_empty() {
        s += "  none\n";
    }
    for p in &d.inputs {
        s += &format!("  {:<12} width {}: {}\n", p.name, p.width, p.meaning);
    }
    s += "Outputs:\n";
    if d.outputs.is_empty() {
        s += "  none\n";
    }
    for p in &d.outputs {
        s += &format!("  {:<12} width {}: {}\n", p.name, p.width, p.meaning);
    }
    s += &format!(
        "Sample time: {}\nDirect feedthrough: {}\n",
        d.sample_time, d.feedthrough
    );
    s
}

fn blocks(reg: &Registry, ty: Option<&str>, json: bool) -> u8 {
    match ty {
        Some(t) => match reg.get(t) {
            Ok(bt) => {
                if json {
                    println!(
                        "{}",
                        serde_json::to_string_pretty(&doc_json(&bt.name, &bt.doc))
                            .unwrap_or_default()
                    );
                } else {
                    print!("{}", doc_text(&bt.name, &bt.doc));
                }
                EXIT_OK
            }
            Err(e) => {
                eprintln!("error: {e}");
                EXIT_BAD_INPUT
            }
        },
        None => {
            if json {
                let all: Vec<_> = reg.types().map(|bt| doc_json(&bt.name, &bt.doc)).collect();
                println!("{}", serde_json::to_string_pretty(&all).unwrap_or_default());
            } else {
                for bt in reg.types() {
                    let first = bt
                        .doc
                        .summary
                        .split(". ")
                        .next()
                        .unwrap_or("")
                        .trim_end_matches('.');
                    let d = &bt.doc;
                    let params: Vec<String> = d
                        .params
                        .iter()
                        .map(|p| format!("{}={}", p.name, p.default))
                        .collect();
                    let ports = |v: &[glide_core::PortDoc]| {
                        if v.is_empty() {
                            "-".to_string()
                        } else {
                            v.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
                        }
                    };
                    println!("{} ({}): {first}", bt.name, d.category);
                    println!(
                        "    params: {}",
                        if params.is_empty() {
                            "-".to_string()
                        } else {
                            params.join(", ")
                        }
                    );
                    println!(
                        "    inputs: {}; outputs: {}; sample time: {}",
                        ports(&d.inputs),
                        ports(&d.outputs),
                        d.sample_time
                    );
                }
                println!("\n`glide blocks TYPE` documents one type in full.");
            }
            EXIT_OK
        }
    }
}
