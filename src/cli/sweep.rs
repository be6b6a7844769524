//! `glide sweep`: parameter sweeps and Monte Carlo runs of one compiled diagram, from flags or a RON sweep
//! file, on all cores or sharded (`plan`, `run --shard`, `merge`); Ctrl-C keeps the finished rows.

use crate::cli::bad;
use crate::cli::run::{load, save_results};
use crate::cli::{AFTER_HELP, Exit};
use clap::Subcommand;
use glide_core::{Context, Registry};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true, after_help = AFTER_HELP)]
pub(crate) struct SweepArgs {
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
    /// Sweep seed: random cases and the seeds of noise blocks derive from it [default: the sweep file's,
    /// else 0].
    #[arg(long)]
    seed: Option<u64>,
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

use glide_sweep::{Manifest, Shard};

/// Whether `dir` can take the run's files: created if missing, and a probe file written and removed.
fn writable(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let probe = dir.join(".glide-write-probe");
    std::fs::write(&probe, b"")?;
    std::fs::remove_file(probe)
}

/// Writes a manifest next to its shards, atomically (a temporary file renamed).
fn write_manifest(m: &Manifest, path: &Path) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, m.to_text())?;
    std::fs::rename(tmp, path)
}

/// Reads a manifest file.
fn read_manifest(path: &Path) -> Result<Manifest, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Manifest::parse(&text, &path.display().to_string()).map_err(|e| e.to_string())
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
    /// Sweep seed (a `--seed` given on the command line wins, 0 included).
    seed: Option<u64>,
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
    // A sweep file by its top-level name; anything else is taken as the diagram itself.
    if glide_diagram::tree::top_level_name(&text) != Some("Sweep") {
        return Ok(spec.clone());
    }
    // `seed: 7` and `random: 500` as well as `Some(..)`.
    let opts =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let f: SweepFile = opts.from_str(&text).map_err(|e| {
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
    out.seed = spec.seed.or(f.seed);
    out.keep_runs |= f.keep_runs;
    Ok(out)
}

/// Resolves the sweep file (if any) and lists every case; returns the manifest and the resolved specification.
fn sweep_plan(spec: &SweepSpec) -> Result<(Manifest, SweepSpec), String> {
    let resolved = resolve_sweep_file(spec)?;
    let spec = &resolved;
    let diagram = spec
        .file
        .canonicalize()
        .map_err(|e| format!("{}: {e}", spec.file.display()))?;
    let m = Manifest::plan(
        diagram,
        &spec.set,
        &spec.metrics,
        &spec.params,
        spec.random,
        spec.seed.unwrap_or(0),
    )
    .map_err(|e| e.to_string())?;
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

/// Runs `range` of a manifest's cases; returns the summary header and the rows.
fn sweep_exec(
    reg: &Registry,
    m: &Manifest,
    range: std::ops::Range<usize>,
    jobs: Option<usize>,
    quiet: bool,
    keep_runs: Option<&Path>,
) -> Result<SweepOut, Exit> {
    let loaded = load(reg, &m.diagram, (m.sets.clone(), Vec::new()))?;
    if keep_runs.is_some() {
        crate::cli::run::check_output_files(&loaded)
            .map_err(|e| bad(format!("{}: {e}", m.diagram.display())))?;
    }
    let metrics: Vec<glide_sweep::Metric> = m
        .metrics
        .iter()
        .map(|x| glide_sweep::Metric::parse(x))
        .collect::<Result<_, _>>()
        .map_err(bad)?;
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
    // Never more worker threads than cores or cases: `--jobs 100000` must not spawn 100 000 threads.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = match jobs {
        Some(0) => return Err(bad("--jobs 0: need at least one worker thread")),
        Some(n) => n.min(cores),
        None => cores,
    }
    .min(range.len().max(1));
    let cancel = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    crate::cli::install_interrupt(&cancel);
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
    let results = results.map_err(bad)?;
    let failed = results.iter().filter(|r| r.status == "failed").count();
    Ok(SweepOut {
        header: sweep.header(),
        rows: glide_sweep::rows(&results),
        finished: results.len(),
        failed,
        interrupted: results.len() < total,
    })
}

pub(crate) fn sweep(reg: &Registry, a: SweepArgs) -> Exit {
    match (a.cmd, a.spec) {
        (Some(SweepCmd::Plan(spec)), _) => {
            let (m, spec) = match sweep_plan(&spec) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            if let Err(e) = std::fs::create_dir_all(&spec.out)
                .and_then(|()| write_manifest(&m, &spec.out.join("manifest.txt")))
            {
                return bad(format!("cannot write the manifest: {e}"));
            }
            outln!(
                "planned {} cases in {}",
                m.cases.len(),
                spec.out.join("manifest.txt").display()
            );
            Exit::Ok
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
            let task = std::env::var("SLURM_ARRAY_TASK_ID")
                .or_else(|_| std::env::var("JOB_COMPLETION_INDEX"))
                .ok();
            let sh = match Shard::parse(&shard, task.as_deref()) {
                Ok(s) => s,
                Err(e) => return bad(e.to_string()),
            };
            let (i, k) = (sh.index, sh.count);
            let m = match read_manifest(&dir.join("manifest.txt")) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            let path = dir.join(sh.file_name());
            if path.exists() {
                outln!("{} exists: shard {i}/{k} already done", path.display());
                return Exit::Ok;
            }
            let range = sh.range(m.cases.len());
            if let Err(e) = writable(&dir) {
                return bad(format!("cannot write to {}: {e}", dir.display()));
            }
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
                return Exit::Interrupted;
            }
            let tmp = path.with_extension("tmp");
            if let Err(e) =
                std::fs::write(&tmp, out.rows).and_then(|()| std::fs::rename(&tmp, &path))
            {
                return bad(format!("cannot write {}: {e}", path.display()));
            }
            outln!(
                "shard {i}/{k}: cases {}..{} ({failed} failed) in {}",
                range.start,
                range.end,
                path.display()
            );
            Exit::Ok
        }
        (Some(SweepCmd::Merge { dir }), _) => {
            let m = match read_manifest(&dir.join("manifest.txt")) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            let mut shards: Vec<(Shard, String)> = Vec::new();
            if let Ok(entries) = std::fs::read_dir(&dir) {
                for e in entries.flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if let Some(sh) = Shard::of_file_name(&name) {
                        match std::fs::read_to_string(e.path()) {
                            Ok(t) => shards.push((sh, t)),
                            Err(err) => return bad(format!("{}: {err}", e.path().display())),
                        }
                    }
                }
            }
            let out = match glide_sweep::merge(&m, &mut shards) {
                Ok(o) => o,
                Err(e) => return bad(format!("{}: {e}", dir.display())),
            };
            let k = shards[0].0.count;
            let path = dir.join("summary.csv");
            if let Err(e) = std::fs::write(&path, out) {
                return bad(format!("cannot write {}: {e}", path.display()));
            }
            outln!("merged {k} shards into {}", path.display());
            Exit::Ok
        }
        (None, Some(spec)) => {
            let (m, spec) = match sweep_plan(&spec) {
                Ok(m) => m,
                Err(e) => return bad(e),
            };
            let t0 = Instant::now();
            // An output directory that cannot take the summary is refused before any case runs.
            let path = spec.out.join("summary.csv");
            if let Err(e) = writable(&spec.out) {
                return bad(format!("cannot write to {}: {e}", spec.out.display()));
            }
            let keep = spec.keep_runs.then_some(spec.out.as_path());
            let out = match sweep_exec(reg, &m, 0..m.cases.len(), spec.jobs, false, keep) {
                Ok(x) => x,
                Err(c) => return c,
            };
            let failed = out.failed;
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
                return Exit::Interrupted;
            }
            outln!(
                "{} cases ({failed} failed) in {:.3} s; wrote {}",
                m.cases.len(),
                t0.elapsed().as_secs_f64(),
                path.display()
            );
            Exit::Ok
        }
        (None, None) => bad("give a diagram file and --param, or one of plan, run, merge"),
    }
}
