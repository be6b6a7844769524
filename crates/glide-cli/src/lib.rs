//! The `glide` command line: `run`, `check`, `graph`, `blocks`, `ig3`, `mech`, `sweep`, `animate` and `serve`.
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

mod anim;
mod fmu;
mod mech;
mod serve;
use glide_core::{BlockDoc, Context, Method, Observer, Registry, RunOutcome, simulate};
use glide_diagram::{LoadOptions, Loaded, load_file};

/// Exit code of a successful command.
pub const EXIT_OK: u8 = 0;
/// Exit code of a simulation that failed (NaN, step too small, a block error).
pub const EXIT_SIM_FAILED: u8 = 1;
/// Exit code of bad input: a malformed diagram, unknown block, bad option, unreadable file.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run or sweep stopped by Ctrl-C (SIGINT) or SIGTERM; what was computed is written.
pub const EXIT_INTERRUPTED: u8 = 130;

pub(crate) const AFTER_HELP: &str = "Exit codes:\n  0  success\n  1  the simulation failed (results computed so far are written)\n  2  bad input: malformed diagram, unknown block type, bad parameter or option, unreadable file\n  130  interrupted (Ctrl-C, SIGTERM): a run writes its results so far, a sweep every finished case";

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
        /// Solver: euler, heun, ode3, kutta3, rk4, ode23, ode45 (overrides the file).
        #[arg(long)]
        solver: Option<String>,
        /// Fixed step in seconds (overrides the file).
        #[arg(long)]
        step: Option<f64>,
        /// Parameter override `block.param=value` (RON value), repeatable.
        #[arg(long = "set", value_name = "BLOCK.PARAM=VALUE")]
        set: Vec<String>,
        /// Replace a block, keeping its name and connections: `block=Type(param: value, ...)`, repeatable.
        #[arg(long = "replace", value_name = "BLOCK=TYPE(...)")]
        replace: Vec<String>,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Call every block through its methods instead of the inline kernels of the simple blocks (a
        /// check: the results are bitwise the same, the run slower).
        #[arg(long)]
        no_inline_kernels: bool,
    },
    /// Load and compile a diagram without running it.
    #[command(after_help = AFTER_HELP)]
    Check {
        /// Diagram file (.ron).
        file: PathBuf,
        /// Parameter override `block.param=value`, repeatable.
        #[arg(long = "set", value_name = "BLOCK.PARAM=VALUE")]
        set: Vec<String>,
        /// Replace a block, keeping its name and connections: `block=Type(param: value, ...)`, repeatable.
        #[arg(long = "replace", value_name = "BLOCK=TYPE(...)")]
        replace: Vec<String>,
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
    /// Multibody mechanisms (.mech.ron files).
    Mech {
        #[command(subcommand)]
        cmd: MechCmd,
    },
    /// FMUs: `info` (interfaces, variables, default experiment) and `simulate` (one FMU on its own, CSV).
    Fmu {
        #[command(subcommand)]
        cmd: fmu::FmuCmd,
    },
    /// Animation files (HTML, glTF) and PNG stills from a run's `Animation` block results.
    #[command(after_help = AFTER_HELP)]
    Animate(anim::AnimateArgs),
    /// A local web page to jog the Isoglide3 and run its diagrams (live IK, trajectories, plots, animation).
    #[command(after_help = AFTER_HELP)]
    Serve(serve::ServeArgs),
    /// Parameter sweeps and Monte Carlo runs of one compiled diagram, on all cores or sharded.
    Sweep(SweepArgs),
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

#[derive(Subcommand, Debug)]
enum MechCmd {
    /// Independent coordinates, rank and redundancy, mass matrix, bias forces, accelerations, reactions.
    #[command(after_help = AFTER_HELP)]
    Inspect {
        /// Mechanism file (.mech.ron).
        file: PathBuf,
        /// Independent coordinates (in the listed order) [default: the assembled configuration].
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        q: Option<Vec<f64>>,
        /// Their rates [default: the initial velocities].
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        qd: Option<Vec<f64>>,
        /// Forces of the actuated joints, file order [default: 0].
        #[arg(long, num_args = 1.., allow_negative_numbers = true)]
        tau: Option<Vec<f64>>,
        /// One JSON object.
        #[arg(long)]
        json: bool,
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
    /// Dynamics at a pose: forward (platform acceleration for slider forces) or inverse (slider forces for a
    /// platform acceleration), with the 3×3 mass matrix in P and the static forces holding the pose.
    #[command(after_help = AFTER_HELP)]
    Dynamics {
        /// Platform position, m.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true, required = true)]
        pose: Vec<f64>,
        /// Platform velocity, m/s [default: 0].
        #[arg(long, num_args = 3, value_names = ["VX", "VY", "VZ"], allow_negative_numbers = true)]
        vel: Option<Vec<f64>>,
        /// Slider forces, N: forward dynamics.
        #[arg(long, num_args = 3, value_names = ["F1", "F2", "F3"], allow_negative_numbers = true, conflicts_with = "accel")]
        force: Option<Vec<f64>>,
        /// Platform acceleration, m/s²: inverse dynamics [default: 0].
        #[arg(long, num_args = 3, value_names = ["AX", "AY", "AZ"], allow_negative_numbers = true)]
        accel: Option<Vec<f64>>,
        #[command(flatten)]
        robot: RobotArgs,
        /// One JSON object: {"mass_matrix", "static_force", "accel" | "force"}.
        #[arg(long)]
        json: bool,
    },
    /// Write the robot as a multibody mechanism file (.mech.ron), assembled at a pose.
    Mech {
        /// Platform position to assemble at, m [default: home].
        #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true)]
        pose: Option<Vec<f64>>,
        /// Output file [default: standard output].
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        robot: RobotArgs,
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

#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true, after_help = AFTER_HELP)]
struct SweepArgs {
    #[command(subcommand)]
    cmd: Option<SweepCmd>,
    #[command(flatten)]
    spec: Option<SweepSpec>,
}

#[derive(clap::Args, Debug, Clone)]
struct SweepSpec {
    /// Diagram file (.ron), or a sweep file `Sweep(diagram: "...", params: [...], ...)`.
    file: PathBuf,
    /// Swept parameter: `block.param=START:STOP:STEP` or `block.param=v1,v2,...` (repeatable).
    #[arg(long = "param", value_name = "BLOCK.PARAM=VALUES")]
    params: Vec<String>,
    /// Every combination of the values (the default).
    #[arg(long, conflicts_with = "random")]
    grid: bool,
    /// N random cases, each parameter uniform over its range.
    #[arg(long, value_name = "N")]
    random: Option<usize>,
    /// Sweep seed: random cases and the seeds of noise blocks derive from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Metric `NAME=f(signal[, t0, t1])`, f in rms, max, min, mean, final; `f(abs(signal))` too (repeatable).
    #[arg(long = "metric", value_name = "NAME=EXPR")]
    metrics: Vec<String>,
    /// Parameter override applied to every case, as for `glide run` (repeatable).
    #[arg(long = "set", value_name = "BLOCK.PARAM=VALUE")]
    set: Vec<String>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Output directory (summary.csv, or the manifest for `plan`).
    #[arg(long)]
    out: PathBuf,
    /// Also write every case's outputs (scope CSVs and plots, log.csv) to OUT/runs/case-NNNNN/.
    #[arg(long)]
    keep_runs: bool,
}

#[derive(Subcommand, Debug)]
enum SweepCmd {
    /// Write the manifest of every case into --out, for `sweep run --shard` on a cluster.
    Plan(SweepSpec),
    /// Run one shard of a planned sweep: `--shard I/K`, or `--shard K` with I from SLURM_ARRAY_TASK_ID or
    /// JOB_COMPLETION_INDEX. Writes shard-I-of-K.csv atomically; a shard already written is skipped.
    Run {
        /// Directory holding manifest.txt.
        dir: PathBuf,
        /// `I/K` or `K`.
        #[arg(long)]
        shard: String,
        /// Worker threads [default: all cores].
        #[arg(long)]
        jobs: Option<usize>,
        /// Also write every case's outputs to DIR/runs/case-NNNNN/.
        #[arg(long)]
        keep_runs: bool,
    },
    /// Combine the shards into summary.csv (the same bytes a single-machine sweep writes).
    Merge {
        /// Directory holding manifest.txt and the shards.
        dir: PathBuf,
    },
}

/// A planned sweep as stored in manifest.txt (one item per line; values written to read back exactly).
struct Manifest {
    diagram: PathBuf,
    sets: Vec<String>,
    metrics: Vec<String>,
    seed: u64,
    axes: Vec<String>,
    cases: Vec<Vec<f64>>,
}

impl Manifest {
    fn write(&self, path: &Path) -> std::io::Result<()> {
        let mut s = String::from("glide-sweep 1\n");
        s += &format!("diagram {}\nseed {}\n", self.diagram.display(), self.seed);
        for x in &self.sets {
            s += &format!("set {x}\n");
        }
        for x in &self.metrics {
            s += &format!("metric {x}\n");
        }
        for x in &self.axes {
            s += &format!("param {x}\n");
        }
        for c in &self.cases {
            s += &format!(
                "case {}\n",
                c.iter()
                    .map(|v| format!("{v:?}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, s)?;
        std::fs::rename(tmp, path)
    }

    fn read(path: &Path) -> Result<Manifest, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut m = Manifest {
            diagram: PathBuf::new(),
            sets: vec![],
            metrics: vec![],
            seed: 0,
            axes: vec![],
            cases: vec![],
        };
        for (i, line) in text.lines().enumerate() {
            let bad = || format!("{}:{}: cannot read `{line}`", path.display(), i + 1);
            let (k, v) = line.split_once(' ').ok_or_else(bad)?;
            match k {
                "glide-sweep" if v == "1" => {}
                "diagram" => m.diagram = PathBuf::from(v),
                "seed" => m.seed = v.parse().map_err(|_| bad())?,
                "set" => m.sets.push(v.to_string()),
                "metric" => m.metrics.push(v.to_string()),
                "param" => m.axes.push(v.to_string()),
                "case" => m.cases.push(
                    v.split(' ')
                        .map(|x| x.parse::<f64>().map_err(|_| bad()))
                        .collect::<Result<_, _>>()?,
                ),
                _ => return Err(bad()),
            }
        }
        Ok(m)
    }
}

/// A sweep described in RON, next to its diagram.
#[derive(serde::Deserialize, Debug, Default)]
#[serde(rename = "Sweep", deny_unknown_fields, default)]
struct SweepFile {
    /// The diagram, relative to the sweep file.
    diagram: String,
    /// `block.param=values` specifications.
    params: Vec<String>,
    /// Random cases instead of the grid.
    random: Option<usize>,
    /// Sweep seed.
    seed: u64,
    /// Metric specifications.
    metrics: Vec<String>,
    /// Overrides for every case.
    set: Vec<String>,
    /// Write every case's outputs too.
    keep_runs: bool,
}

/// Folds a sweep file named on the command line into the specification (command-line items are added).
fn resolve_sweep_file(spec: &SweepSpec) -> Result<SweepSpec, String> {
    let text =
        std::fs::read_to_string(&spec.file).map_err(|e| format!("{}: {e}", spec.file.display()))?;
    if !text
        .trim_start()
        .trim_start_matches(['/', '*'])
        .contains("Sweep(")
        || text.contains("Diagram(")
    {
        return Ok(spec.clone());
    }
    let f: SweepFile = ron::from_str(&text).map_err(|e| {
        format!(
            "{}:{}:{}: {}",
            spec.file.display(),
            e.span.start.line,
            e.span.start.col,
            e.code
        )
    })?;
    let dir = spec.file.parent().unwrap_or(Path::new("."));
    let mut out = spec.clone();
    out.file = dir.join(&f.diagram);
    out.params = f
        .params
        .into_iter()
        .chain(spec.params.iter().cloned())
        .collect();
    out.metrics = f
        .metrics
        .into_iter()
        .chain(spec.metrics.iter().cloned())
        .collect();
    out.set = f.set.into_iter().chain(spec.set.iter().cloned()).collect();
    if spec.random.is_none() {
        out.random = f.random;
    }
    if spec.seed == 0 {
        out.seed = f.seed;
    }
    out.keep_runs |= f.keep_runs;
    Ok(out)
}

/// Resolves the sweep file (if any) and lists every case; returns the manifest and the resolved specification.
fn sweep_plan(spec: &SweepSpec) -> Result<(Manifest, SweepSpec), String> {
    let resolved = resolve_sweep_file(spec)?;
    let spec = &resolved;
    if spec.params.is_empty() {
        return Err("a sweep needs at least one --param (or `params` in a sweep file)".into());
    }
    let axes: Vec<glide_sweep::Axis> = spec
        .params
        .iter()
        .map(|p| glide_sweep::Axis::parse(p))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    for m in &spec.metrics {
        glide_sweep::Metric::parse(m).map_err(|e| e.to_string())?;
    }
    let mode = match spec.random {
        Some(0) => return Err("--random N: N must be at least 1".into()),
        Some(n) => glide_sweep::Mode::Random { n, seed: spec.seed },
        None => glide_sweep::Mode::Grid,
    };
    let cases = glide_sweep::cases(&axes, mode).map_err(|e| e.to_string())?;
    let diagram = spec
        .file
        .canonicalize()
        .map_err(|e| format!("{}: {e}", spec.file.display()))?;
    let m = Manifest {
        diagram,
        sets: spec.set.clone(),
        metrics: spec.metrics.clone(),
        seed: spec.seed,
        axes: axes.iter().map(|a| a.name.clone()).collect(),
        cases,
    };
    Ok((m, resolved))
}

/// What one sweep execution produced.
struct SweepOut {
    header: String,
    rows: String,
    /// Cases that finished (ok, stopped or failed).
    finished: usize,
    failed: usize,
    /// Ctrl-C stopped the sweep before every case ran.
    interrupted: bool,
}

/// Installs a Ctrl-C (SIGINT, SIGTERM) handler that sets `flag`; a second Ctrl-C kills the process as usual.
fn install_interrupt(flag: &std::sync::Arc<std::sync::atomic::AtomicBool>) {
    #[cfg(unix)]
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Order matters: the conditional shutdown sees the flag the first handler has not set yet.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, flag.clone());
        let _ = signal_hook::flag::register(sig, flag.clone());
    }
    #[cfg(not(unix))]
    let _ = flag;
}

/// Runs `range` of a manifest's cases; returns the summary header and the rows.
fn sweep_exec(
    reg: &Registry,
    m: &Manifest,
    range: std::ops::Range<usize>,
    jobs: Option<usize>,
    quiet: bool,
    keep_runs: Option<&Path>,
) -> Result<SweepOut, u8> {
    let loaded = load(reg, &m.diagram, (m.sets.clone(), Vec::new()))?;
    let metrics: Vec<glide_sweep::Metric> = m
        .metrics
        .iter()
        .map(|x| glide_sweep::Metric::parse(x))
        .collect::<Result<_, _>>()
        .map_err(|e| {
            eprintln!("error: {e}");
            EXIT_BAD_INPUT
        })?;
    let sweep = glide_sweep::Sweep {
        model: &loaded.model,
        options: loaded.options,
        axes: m
            .axes
            .iter()
            .map(|a| glide_sweep::Axis {
                name: a.clone(),
                values: vec![],
            })
            .collect(),
        metrics,
        seed: m.seed,
    };
    let jobs = match jobs {
        Some(0) => {
            eprintln!("error: --jobs 0: need at least one worker thread");
            return Err(EXIT_BAD_INPUT);
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let cancel = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    install_interrupt(&cancel);
    let counts = glide_sweep::Counters::default();
    let total = range.len();
    let show = !quiet && std::io::stderr().is_terminal();
    let finished = std::sync::atomic::AtomicBool::new(false);
    let results = std::thread::scope(|s| {
        let (c, fin) = (&counts, &finished);
        if show {
            s.spawn(move || {
                let bar = indicatif::ProgressBar::new(total as u64);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:40} {pos}/{len} cases, {msg}, eta {eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                while !fin.load(std::sync::atomic::Ordering::Relaxed) {
                    let ord = std::sync::atomic::Ordering::Relaxed;
                    bar.set_position(c.done.load(ord) as u64);
                    bar.set_message(format!("{} failed", c.failed.load(ord)));
                    std::thread::sleep(Duration::from_millis(100));
                }
                bar.finish_and_clear();
            });
        }
        let loaded = &loaded;
        let keep = |i: usize, ctx: &Context| {
            if let Some(dir) = keep_runs {
                let d = dir.join("runs").join(format!("case-{i:05}"));
                match std::fs::create_dir_all(&d) {
                    Ok(()) => {
                        save_results(loaded, ctx, &d);
                    }
                    Err(e) => eprintln!("error: cannot create {}: {e}", d.display()),
                }
            }
        };
        let keep: Option<&glide_sweep::KeepFn<'_>> = keep_runs.map(|_| &keep as _);
        let r = sweep.run(&m.cases, range, jobs, &cancel, &counts, keep);
        finished.store(true, std::sync::atomic::Ordering::Relaxed);
        r
    });
    let results = results.map_err(|e| {
        eprintln!("error: {e}");
        EXIT_BAD_INPUT
    })?;
    let failed = results.iter().filter(|r| r.status == "failed").count();
    Ok(SweepOut {
        header: sweep.header(),
        rows: glide_sweep::rows(&results),
        finished: results.len(),
        failed,
        interrupted: results.len() < total,
    })
}

fn sweep(reg: &Registry, a: SweepArgs) -> u8 {
    let bad = |m: String| {
        eprintln!("error: {m}");
        EXIT_BAD_INPUT
    };
    match (a.cmd, a.spec) {
        (Some(SweepCmd::Plan(spec)), _) => {
            let (m, spec) = match sweep_plan(&spec) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            if let Err(e) = std::fs::create_dir_all(&spec.out)
                .and_then(|()| m.write(&spec.out.join("manifest.txt")))
            {
                return bad(format!("cannot write the manifest: {e}"));
            }
            println!(
                "planned {} cases in {}",
                m.cases.len(),
                spec.out.join("manifest.txt").display()
            );
            EXIT_OK
        }
        (
            Some(SweepCmd::Run {
                dir,
                shard,
                jobs,
                keep_runs,
            }),
            _,
        ) => {
            let (i, k) = match shard.split_once('/') {
                Some((i, k)) => (i.parse::<usize>().ok(), k.parse::<usize>().ok()),
                None => {
                    let env = std::env::var("SLURM_ARRAY_TASK_ID")
                        .or_else(|_| std::env::var("JOB_COMPLETION_INDEX"))
                        .ok();
                    (env.and_then(|v| v.parse().ok()), shard.parse().ok())
                }
            };
            let (Some(i), Some(k)) = (i, k) else {
                return bad(format!(
                    "--shard {shard}: expected I/K, or K with SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX set"
                ));
            };
            if k == 0 || i >= k {
                return bad(format!("--shard {i}/{k}: need 0 <= I < K"));
            }
            let m = match Manifest::read(&dir.join("manifest.txt")) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            let path = dir.join(format!("shard-{i}-of-{k}.csv"));
            if path.exists() {
                println!("{} exists: shard {i}/{k} already done", path.display());
                return EXIT_OK;
            }
            let n = m.cases.len();
            let range = i * n / k..(i + 1) * n / k;
            let keep = keep_runs.then_some(dir.as_path());
            let out = match sweep_exec(reg, &m, range.clone(), jobs, false, keep) {
                Ok(x) => x,
                Err(c) => return c,
            };
            let failed = out.failed;
            if out.interrupted {
                // Not the shard file: a retry must run this shard again. The finished rows are kept aside.
                let partial = dir.join(format!("shard-{i}-of-{k}.partial.csv"));
                let _ = std::fs::write(&partial, &out.rows);
                eprintln!(
                    "interrupted: {} of {} cases of shard {i}/{k} finished; rows kept in {}",
                    out.finished,
                    range.len(),
                    partial.display()
                );
                return EXIT_INTERRUPTED;
            }
            let tmp = path.with_extension("tmp");
            if let Err(e) =
                std::fs::write(&tmp, out.rows).and_then(|()| std::fs::rename(&tmp, &path))
            {
                return bad(format!("cannot write {}: {e}", path.display()));
            }
            println!(
                "shard {i}/{k}: cases {}..{} ({failed} failed) in {}",
                range.start,
                range.end,
                path.display()
            );
            EXIT_OK
        }
        (Some(SweepCmd::Merge { dir }), _) => {
            let m = match Manifest::read(&dir.join("manifest.txt")) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            let mut shards: Vec<(usize, usize, PathBuf)> = Vec::new();
            if let Ok(entries) = std::fs::read_dir(&dir) {
                for e in entries.flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if let Some(rest) = name
                        .strip_prefix("shard-")
                        .and_then(|r| r.strip_suffix(".csv"))
                        && let Some((i, k)) = rest.split_once("-of-")
                        && let (Ok(i), Ok(k)) = (i.parse(), k.parse())
                    {
                        shards.push((i, k, e.path()));
                    }
                }
            }
            let Some(&(_, k, _)) = shards.first() else {
                return bad(format!("no shard files in {}", dir.display()));
            };
            if shards.iter().any(|s| s.1 != k) {
                let mut ks: Vec<usize> = shards.iter().map(|s| s.1).collect();
                ks.sort_unstable();
                ks.dedup();
                return bad(format!(
                    "{} holds shards of different K ({ks:?}); keep one sharding per directory",
                    dir.display()
                ));
            }
            shards.sort();
            let missing: Vec<usize> = (0..k)
                .filter(|i| !shards.iter().any(|s| s.0 == *i))
                .collect();
            if !missing.is_empty() {
                return bad(format!("shards {missing:?} of {k} are missing"));
            }
            let metrics: Vec<glide_sweep::Metric> = match m
                .metrics
                .iter()
                .map(|x| glide_sweep::Metric::parse(x))
                .collect::<Result<_, _>>()
            {
                Ok(v) => v,
                Err(e) => return bad(e.to_string()),
            };
            let header = glide_sweep::header(m.axes.iter().map(String::as_str), &metrics);
            let mut out = header + "\n";
            for (_, _, p) in &shards {
                match std::fs::read_to_string(p) {
                    Ok(t) => out += &t,
                    Err(e) => return bad(format!("{}: {e}", p.display())),
                }
            }
            let path = dir.join("summary.csv");
            if let Err(e) = std::fs::write(&path, out) {
                return bad(format!("cannot write {}: {e}", path.display()));
            }
            println!("merged {k} shards into {}", path.display());
            EXIT_OK
        }
        (None, Some(spec)) => {
            let (m, spec) = match sweep_plan(&spec) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            let t0 = Instant::now();
            let keep = spec.keep_runs.then_some(spec.out.as_path());
            let out = match sweep_exec(reg, &m, 0..m.cases.len(), spec.jobs, false, keep) {
                Ok(x) => x,
                Err(c) => return c,
            };
            let failed = out.failed;
            if let Err(e) = std::fs::create_dir_all(&spec.out) {
                return bad(format!("cannot create {}: {e}", spec.out.display()));
            }
            let path = spec.out.join("summary.csv");
            if let Err(e) = std::fs::write(&path, out.header + "\n" + &out.rows) {
                return bad(format!("cannot write {}: {e}", path.display()));
            }
            if out.interrupted {
                eprintln!(
                    "interrupted: {} of {} cases finished ({failed} failed); wrote them to {}",
                    out.finished,
                    m.cases.len(),
                    path.display()
                );
                return EXIT_INTERRUPTED;
            }
            println!(
                "{} cases ({failed} failed) in {:.3} s; wrote {}",
                m.cases.len(),
                t0.elapsed().as_secs_f64(),
                path.display()
            );
            EXIT_OK
        }
        (None, None) => bad("give a diagram file and --param, or one of plan, run, merge".into()),
    }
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
        Ig3Cmd::Dynamics {
            pose,
            vel,
            force,
            accel,
            robot,
            json,
        } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            let three = |v: &[f64]| [v[0], v[1], v[2]];
            mech::ig3_dynamics(
                &r,
                three(&pose),
                vel.as_deref().map_or([0.0; 3], three),
                force.as_deref().map(three),
                accel.as_deref().map(three),
                json,
            )
        }
        Ig3Cmd::Mech { pose, out, robot } => {
            let r = match robot_of(&robot) {
                Ok(r) => r,
                Err(m) => return bad(m),
            };
            let p = pose.map_or(r.home, |v| [v[0], v[1], v[2]]);
            mech::ig3_mech_file(&r, p, out.as_deref())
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
    // The registrations are of fixed, distinct names; a failure here is a programming error caught by tests.
    if let Err(e) = glide_blocks::register(&mut reg)
        .and_then(|()| glide_multibody::block::register(&mut reg))
        .and_then(|()| glide_ig3::blocks::register(&mut reg))
        .and_then(|()| glide_anim::register(&mut reg))
        .and_then(|()| glide_fmi::register(&mut reg))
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
            replace,
            quiet,
            no_inline_kernels,
        } => run(
            &reg,
            &file,
            out,
            stop_time,
            solver,
            step,
            (set, replace),
            quiet,
            no_inline_kernels,
        ),
        Cmd::Check { file, set, replace } => match load(&reg, &file, (set, replace)) {
            Ok(l) => {
                // Whether a step calls no block at all (every block inline, fixed step, nothing at major steps).
                let fast = l.model.inline_step_loop() && !l.options.solver.method.is_variable();
                println!(
                    "{}: ok: {} blocks ({} inline), {} connections, {} continuous and {} discrete states, {} rates; solver {}{}",
                    file.display(),
                    l.model.len(),
                    l.model.inline_kernel_blocks().len(),
                    l.links.len(),
                    l.model.n_continuous_states(),
                    l.model.n_discrete_states(),
                    l.model.rates().len(),
                    l.options.solver.method,
                    if fast { " (inline step loop)" } else { "" }
                );
                EXIT_OK
            }
            Err(code) => code,
        },
        Cmd::Graph { file } => match load(&reg, &file, (Vec::new(), Vec::new())) {
            Ok(l) => {
                print!("{}", dot(&l));
                EXIT_OK
            }
            Err(code) => code,
        },
        Cmd::Ig3 { cmd } => ig3(cmd),
        Cmd::Mech {
            cmd:
                MechCmd::Inspect {
                    file,
                    q,
                    qd,
                    tau,
                    json,
                },
        } => mech::inspect(&file, q, qd, tau, json),
        Cmd::Sweep(args) => sweep(&reg, args),
        Cmd::Animate(args) => anim::animate(args),
        Cmd::Fmu { cmd } => fmu::fmu(cmd),
        Cmd::Serve(args) => serve::serve(&reg, args),
        Cmd::Blocks { markdown: true, .. } => {
            print!("{}", blocks_markdown(&reg));
            EXIT_OK
        }
        Cmd::Blocks { r#type, json, .. } => blocks(&reg, r#type.as_deref(), json),
    }
}

/// `--set` overrides and `--replace` replacements.
type Edits = (Vec<String>, Vec<String>);

fn load(reg: &Registry, file: &Path, (set, replace): Edits) -> Result<Loaded, u8> {
    load_with(reg, file, (set, replace), false)
}

fn load_with(
    reg: &Registry,
    file: &Path,
    (set, replace): Edits,
    no_inline_kernels: bool,
) -> Result<Loaded, u8> {
    let opts = LoadOptions {
        overrides: set,
        replace,
        no_inline_kernels,
    };
    load_file(file, reg, &opts).map_err(|e| {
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
    /// Set by Ctrl-C: the run ends at the next major step and keeps its results.
    interrupt: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Observer for Progress {
    fn on_step(&mut self, t: f64) -> bool {
        if self.interrupt.load(std::sync::atomic::Ordering::Relaxed) {
            return false;
        }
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
    set: Edits,
    quiet: bool,
    no_inline_kernels: bool,
) -> u8 {
    let loaded = match load_with(reg, file, set, no_inline_kernels) {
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
        interrupt: std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    };
    install_interrupt(&progress.interrupt);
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
    let notes = ctx.notes(&loaded.model);
    let mut summary = summary_json(&loaded, &opts, &outcome, wall, &written);
    summary["notes"] = notes
        .iter()
        .map(|(b, n)| serde_json::json!({"block": b, "warning": n.warning, "message": n.message}))
        .collect();
    let metrics = ctx.metrics(&loaded.model);
    let mut metrics_path = None;
    if !metrics.is_empty() {
        let wall_rtf = if wall > 0.0 {
            (outcome.stats.t_end - opts.start_time) / wall
        } else {
            f64::INFINITY
        };
        let mut obj = serde_json::Map::new();
        for (b, n, m) in &metrics {
            let dup = metrics.iter().filter(|(_, n2, _)| n2 == n).count() > 1;
            let key = if dup { format!("{b}.{n}") } else { n.clone() };
            let v = match m {
                glide_core::Metric::Number(x) => serde_json::json!(x),
                glide_core::Metric::Vector(v) => serde_json::json!(v),
                glide_core::Metric::Flag(f) => serde_json::json!(f),
            };
            obj.insert(key, v);
        }
        obj.insert("real_time_factor".into(), serde_json::json!(wall_rtf));
        obj.insert("wall_time_s".into(), serde_json::json!(wall));
        obj.insert(
            "simulated_s".into(),
            serde_json::json!(outcome.stats.t_end - opts.start_time),
        );
        let path = out_dir.join("metrics.json");
        let text = serde_json::to_string_pretty(&serde_json::Value::Object(obj.clone()))
            .unwrap_or_default();
        match std::fs::write(&path, text + "\n") {
            Ok(()) => metrics_path = Some((path, obj)),
            Err(e) => eprintln!("error: cannot write {}: {e}", path.display()),
        }
    }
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
        for (b, n) in notes.iter().filter(|(_, n)| !n.warning) {
            let _ = writeln!(o, "  note: block `{b}`: {}", n.message);
        }
        if let Some((p, obj)) = &metrics_path {
            for (k, v) in obj {
                let _ = writeln!(o, "  {k}: {v}");
            }
            let _ = writeln!(o, "  wrote {}", p.display());
        }
    }
    for (b, n) in notes.iter().filter(|(_, n)| n.warning) {
        eprintln!("warning: block `{b}`: {}", n.message);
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
        None if progress
            .interrupt
            .load(std::sync::atomic::Ordering::Relaxed) =>
        {
            eprintln!(
                "interrupted at t = {}; results so far are in {}",
                outcome.stats.t_end,
                out_dir.display()
            );
            EXIT_INTERRUPTED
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
