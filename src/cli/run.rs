//! `glide run` and `glide check`: a diagram loaded, compiled and simulated with a progress bar; the
//! sinks' files, `log.csv`, `summary.json` and `metrics.json` written, also after a failed run.

use crate::cli::Exit;
use crate::cli::bad;
use glide_core::{Context, Method, Observer, Registry, RunOutcome, simulate};
use glide_diagram::{LoadOptions, Loaded, load_file};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// `--set` overrides and `--replace` replacements.
pub(crate) type Edits = (Vec<String>, Vec<String>);

pub(crate) fn load(reg: &Registry, file: &Path, (set, replace): Edits) -> Result<Loaded, Exit> {
    load_with(reg, file, (set, replace), false)
}

pub(crate) fn load_with(
    reg: &Registry,
    file: &Path,
    (set, replace): Edits,
    no_inline_kernels: bool,
) -> Result<Loaded, Exit> {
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
        Exit::BadInput
    })
}

pub(crate) struct Progress {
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
pub(crate) fn run(
    reg: &Registry,
    file: &Path,
    out: Option<PathBuf>,
    stop_time: Option<f64>,
    solver: Option<String>,
    step: Option<f64>,
    set: Edits,
    quiet: bool,
    no_inline_kernels: bool,
) -> Exit {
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
                return Exit::BadInput;
            }
        }
    }
    if let Some(h) = step {
        opts.solver.step = Some(h);
    }
    let out_dir = out.unwrap_or_else(|| PathBuf::from("out").join(&loaded.name));
    if let Err(m) = check_output_files(&loaded) {
        return bad(format!("{}: {m}", file.display()));
    }
    if let Err(e) = std::fs::create_dir_all(&out_dir) {
        eprintln!(
            "error: cannot create output directory {}: {e}",
            out_dir.display()
        );
        return Exit::BadInput;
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
    crate::cli::install_interrupt(&progress.interrupt);
    let started = Instant::now();
    let outcome = simulate(&loaded.model, &mut ctx, &opts, &mut progress);
    let wall = started.elapsed().as_secs_f64();
    if let Some(b) = progress.bar.take() {
        b.finish_and_clear();
    }
    if let Some(glide_core::SimError::Options(m)) = &outcome.error {
        return bad(m);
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
        if opts.solver.method.is_implicit() {
            let _ = writeln!(
                o,
                "  Jacobians {} ({} derivative evaluations for them), LU factorisations {}",
                s.jacobians, s.jacobian_evals, s.lu_factorizations
            );
        }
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
            Exit::SimFailed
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
            Exit::Interrupted
        }
        None => Exit::Ok,
    }
}

/// The files a run writes itself into its output directory, beside the blocks' own.
pub(crate) const RUN_FILES: [&str; 3] = ["summary.json", "metrics.json", "log.csv"];

/// Refuses, before the run, two blocks that would write one file, and a block file named like one the run
/// writes itself ([`RUN_FILES`]): one would overwrite the other's results.
pub(crate) fn check_output_files(l: &Loaded) -> Result<(), String> {
    let mut by_file: std::collections::HashMap<String, &str> = std::collections::HashMap::new();
    for (block, f) in l.model.output_files() {
        if RUN_FILES.contains(&f.as_str()) {
            return Err(format!(
                "block `{block}` would write `{f}`, which the run writes itself; give it another `file`"
            ));
        }
        if let Some(other) = by_file.insert(f.clone(), block) {
            return Err(format!(
                "blocks `{other}` and `{block}` would both write `{f}`; give one another `file` or name"
            ));
        }
    }
    Ok(())
}

pub(crate) fn save_results(l: &Loaded, ctx: &Context, dir: &Path) -> Vec<PathBuf> {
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

pub(crate) fn summary_json(
    l: &Loaded,
    o: &glide_core::SimOptions,
    r: &RunOutcome,
    wall: f64,
    files: &[PathBuf],
) -> serde_json::Value {
    let s = &r.stats;
    let simulated = s.t_end - o.start_time;
    let mut summary = serde_json::json!({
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
        // "terminated": a block ended the run at its request (a Stop block, an FMU that asked to
        // terminate); "stopped": interrupted.
        "status": if r.error.is_some() {
            "failed"
        } else if r.stopped_by.is_some() {
            "terminated"
        } else if r.stopped.is_some() {
            "stopped"
        } else {
            "ok"
        },
        "error": r.error.as_ref().map(|e| e.to_string()),
        "stopped": r.stopped,
        "files": files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    // An implicit method's linear-algebra work (absent for the explicit methods, which do none).
    if o.solver.method.is_implicit() {
        summary["jacobians"] = s.jacobians.into();
        summary["jacobian_evals"] = s.jacobian_evals.into();
        summary["lu_factorizations"] = s.lu_factorizations.into();
    }
    summary
}
