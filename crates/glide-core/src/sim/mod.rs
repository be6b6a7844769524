//! The simulation loop: solver steps clamped to sample hits and time events, zero-crossing location on the
//! dense output, event handling, discrete updates, logging on the output grid, NaN/Inf detection.
//!
//! A run is a sequence of passes: the plan of the run (`plan`), the context's reset (`reset`), the blocks'
//! start (`start_blocks`), the first major time, then the step loop (`step`) of steps ending in major
//! times (`major`); `eval` evaluates the blocks at one time.

mod eval;
mod major;
mod step;

use crate::context::{Context, Events, Scratch, Signals};
use crate::error::SimError;
use crate::model::Model;
use crate::record::Recording;
use crate::solver::{self, Method, SolverOptions};
use eval::{make_cx, with_states};
use major::Major;

/// What to simulate: time span, solver and output grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// Start time.
    pub start_time: f64,
    /// Stop time.
    pub stop_time: f64,
    /// Solver settings.
    pub solver: SolverOptions,
    /// Spacing of the output grid on which signals are logged. Default: the step of a fixed-step solver,
    /// else (stop − start)/1000.
    pub output_interval: Option<f64>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            start_time: 0.0,
            stop_time: 10.0,
            solver: SolverOptions::default(),
            output_interval: None,
        }
    }
}

/// Counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Accepted solver steps.
    pub steps: u64,
    /// Rejected solver steps (variable-step methods).
    pub rejected: u64,
    /// Evaluations of the state derivatives (each with the outputs it needs).
    pub rhs_evals: u64,
    /// Zero-crossing events handled.
    pub zero_crossings: u64,
    /// Time events handled.
    pub time_events: u64,
    /// Discrete sample hits processed (one per rate per hit time).
    pub sample_hits: u64,
    /// Rows logged.
    pub rows: u64,
    /// Time reached.
    pub t_end: f64,
    /// Fixed step used, or the last step of a variable-step method.
    pub step: f64,
    /// Jacobians formed by an implicit method.
    pub jacobians: u64,
    /// The derivative evaluations those Jacobians took, counted in `rhs_evals` too: by finite differences
    /// one per group of columns that share no row; from the blocks' exact tangents none (ode23s: one, for
    /// ∂f/∂t).
    pub jacobian_evals: u64,
    /// LU factorisations of an implicit method's iteration matrix.
    pub lu_factorizations: u64,
}

/// Result of [`simulate`]: statistics, and why the run ended early if it did. The recording stays in the
/// context and holds everything logged up to the end, also after a failure.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// Counters.
    pub stats: RunStats,
    /// The failure that ended the run, if any.
    pub error: Option<SimError>,
    /// A normal early end: a block asked to stop (`block: message`) or the observer cancelled.
    pub stopped: Option<String>,
    /// The block that asked the run to end (a Stop block, an FMU that asked to terminate), when one did;
    /// `None` when the run was cancelled or did not end early.
    pub stopped_by: Option<String>,
}

impl RunOutcome {
    /// Whether the run ended without error.
    pub fn is_ok(&self) -> bool {
        self.error.is_none()
    }
}

/// Watches a run; called after every major step.
pub trait Observer {
    /// Return `false` to stop the run (it ends normally, with `stopped` set).
    fn on_step(&mut self, t: f64) -> bool;
}

impl Observer for () {
    fn on_step(&mut self, _t: f64) -> bool {
        true
    }
}

/// Why a run ended before its stop time: a failure, or a normal early end (a block's stop, a cancel).
enum Halt {
    Fail(SimError),
    /// An early end: a block's request (its name), or the observer's cancellation (`None`).
    Stop(String, Option<String>),
}

impl From<SimError> for Halt {
    fn from(e: SimError) -> Self {
        Halt::Fail(e)
    }
}

/// The run's settings, checked and resolved from its options: step, grid, span and tolerances.
struct Plan {
    method: Method,
    h_fixed: f64,
    max_step: f64,
    min_step: Option<f64>,
    interval: f64,
    start: f64,
    stop: f64,
    rows: usize,
    rtol: f64,
    atol: f64,
    zc_tol: f64,
}

/// Checks `o` against `m` and resolves its defaults (fixed step, maximum step, output interval, rows).
fn plan(m: &Model, o: &SimOptions) -> Result<Plan, SimError> {
    let bad = |s: String| SimError::Options(s);
    if !(o.start_time.is_finite() && o.stop_time.is_finite()) {
        return Err(bad("start and stop time must be finite".into()));
    }
    if o.stop_time < o.start_time {
        return Err(bad(format!(
            "stop time {} is before start time {}",
            o.stop_time, o.start_time
        )));
    }
    o.solver.validate().map_err(bad)?;
    let span = o.stop_time - o.start_time;
    let fastest = m.rates.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
    let h_fixed = o.solver.step.unwrap_or(if fastest.is_finite() {
        fastest
    } else {
        (span / 1000.0).max(1e-12)
    });
    let max_step = o.solver.max_step.unwrap_or((span / 50.0).max(1e-12));
    let interval = match o.output_interval {
        Some(i) if !(i.is_finite() && i > 0.0) => {
            return Err(bad(format!("output interval must be > 0, got {i}")));
        }
        Some(i) => i,
        None if o.solver.method.is_variable() => (span / 1000.0).max(1e-12),
        None => h_fixed,
    };
    let rows = (span / interval + 1e-9).floor() + 1.0;
    let cols = m.log_names.len() as f64 + 1.0;
    if rows * cols > 4e8 {
        return Err(bad(format!(
            "logging {rows} rows of {cols} columns would need {:.1} GB; increase the output interval",
            rows * cols * 8e-9
        )));
    }
    Ok(Plan {
        method: o.solver.method,
        h_fixed,
        max_step,
        min_step: o.solver.min_step,
        interval,
        start: o.start_time,
        stop: o.stop_time,
        rows: rows as usize,
        rtol: o.solver.rel_tol,
        atol: o.solver.abs_tol,
        zc_tol: o.solver.zc_tol,
    })
}

/// Runs `model` in `ctx` from `opts.start_time` to `opts.stop_time`. The context is reset first (states,
/// recording); its parameter values are used as they are.
pub fn simulate(
    model: &Model,
    ctx: &mut Context,
    opts: &SimOptions,
    obs: &mut dyn Observer,
) -> RunOutcome {
    let mut stats = RunStats::default();
    let r = run(model, ctx, opts, obs, &mut stats);
    // Terminate every block, also after a failure.
    for &b in &model.order {
        let s = &model.slots[b];
        let cx = make_cx(s, ctx.t, true, &ctx.sig.b, &ctx.x, &ctx.sig.y);
        s.block.terminate(&cx);
    }
    stats.t_end = ctx.t;
    stats.rows = ctx.rec.time.len() as u64;
    for tab in &mut ctx.rec.own {
        tab.finish();
    }
    match r {
        Ok(()) => RunOutcome {
            stats,
            error: None,
            stopped: None,
            stopped_by: None,
        },
        Err(Halt::Stop(msg, by)) => RunOutcome {
            stats,
            error: None,
            stopped: Some(msg),
            stopped_by: by,
        },
        Err(Halt::Fail(e)) => RunOutcome {
            stats,
            error: Some(e),
            stopped: None,
            stopped_by: None,
        },
    }
}

/// The parts of a context a run works on, borrowed together by the step loop's passes.
struct RunBufs<'a> {
    t: &'a mut f64,
    x: &'a mut Vec<f64>,
    sig: &'a mut Signals,
    w: &'a mut solver::Work,
    ev: &'a mut Events,
    scr: &'a mut Scratch,
    rec: &'a mut Recording,
}

/// One run of `m` in `ctx`: plan, reset, the blocks' start, the first major time, then the step loop
/// (the inline one for a lean fixed-step model whose passes are each one inline batch).
fn run(
    m: &Model,
    ctx: &mut Context,
    o: &SimOptions,
    obs: &mut dyn Observer,
    stats: &mut RunStats,
) -> Result<(), Halt> {
    ctx.check_model(m)?;
    let p = plan(m, o)?;
    let Context {
        t: ctx_t,
        x,
        sig,
        w,
        ev,
        scr,
        rec,
        ..
    } = ctx;
    let t = p.start;
    *ctx_t = t;
    reset(m, &p, x, sig, ev, rec);
    start_blocks(m, t, x, sig, ev, scr)?;
    let mut major = Major {
        m,
        p: &p,
        grid_i: 0,
        lean: m.is_lean(),
        grid_t: p.start,
    };
    major.run(t, true, x, sig, ev, scr, rec, stats)?;
    if !obs.on_step(t) {
        return Err(Halt::Stop("cancelled".into(), None));
    }
    let mut b = RunBufs {
        t: ctx_t,
        x,
        sig,
        w,
        ev,
        scr,
        rec,
    };
    if p.method.is_implicit() {
        b.w.stiff.ensure(m);
        if !o.solver.analytic_jacobian {
            b.w.stiff.finite_differences_only();
        }
    }
    if p.method == solver::Method::Ode15s {
        b.w.bdf.ensure(m.n_x);
    }
    if !p.method.is_variable()
        && !p.method.is_implicit()
        && major.lean
        && let Some(passes) = m.inline_passes()
    {
        let r = step::run_inline_fixed(&mut major, passes, t, &mut b, stats, obs);
        stats.step = p.h_fixed;
        return r;
    }
    let r = step::step_loop(&mut major, t, o.solver.initial_step, &mut b, stats, obs);
    stats.jacobians = b.w.stiff.jacobians;
    stats.jacobian_evals = b.w.stiff.jacobian_evals;
    stats.lu_factorizations = b.w.stiff.factorizations;
    r
}

/// Resets the context for a run from `p.start`: states, signals, work, events, the recording (reserved
/// for the whole run, so logging does not allocate) and the next sample hit of every rate.
fn reset(
    m: &Model,
    p: &Plan,
    x: &mut [f64],
    sig: &mut Signals,
    ev: &mut Events,
    rec: &mut Recording,
) {
    let t = p.start;
    x.fill(0.0);
    sig.y.fill(0.0);
    sig.forget_outputs();
    sig.b.u.fill(0.0);
    sig.b.xd.fill(0.0);
    sig.b.work.fill(0.0);
    sig.b.cond.reset();
    sig.b.stop_time = p.stop;
    for c in &m.conds {
        for (b, init, _) in &c.outputs {
            major::write_initial(m, *b, init, &mut sig.y);
        }
    }
    ev.sign.fill(0);
    ev.fired.fill(None);
    ev.te.fill(f64::INFINITY);
    ev.te_handled.fill(false);
    rec.time.clear();
    rec.data.clear();
    rec.time.reserve_exact(p.rows);
    rec.data.reserve_exact(p.rows * m.log_src.len());
    for (o, tab) in m.log_own.iter().zip(&mut rec.own) {
        // Rows at least `interval` apart over the grid's span, plus the first and the last.
        let span = p.interval * p.rows.saturating_sub(1) as f64;
        let cap = ((span / o.interval).floor() as usize + 2).min(p.rows);
        tab.time.clear();
        tab.data.clear();
        tab.time.reserve_exact(cap);
        tab.data.reserve_exact(cap * o.src.len());
        tab.cap = cap;
        tab.tail_t = f64::NAN;
        tab.tail.clear();
        tab.tail.resize(o.src.len(), 0.0);
    }
    for r in 0..m.rates.len() {
        let (period, offset) = m.rates[r];
        let mut k = ((t - offset) / period).ceil().max(0.0) as u64;
        while k > 0 && m.hit_time(r, k - 1) >= t {
            k -= 1;
        }
        ev.next_k[r] = k;
    }
}

/// Starts the blocks at time `t`: their initial states, the constant blocks' outputs, and each time-event
/// block's first event.
fn start_blocks(
    m: &Model,
    t: f64,
    x: &mut [f64],
    sig: &mut Signals,
    ev: &mut Events,
    scr: &mut Scratch,
) -> Result<(), Halt> {
    for &b in &m.order {
        let s = &m.slots[b];
        with_states(m, b, t, x, sig, scr, &mut |cx, st| {
            s.block.initialize(cx, st)
        })?;
    }
    for &b in &m.const_order {
        // A constant in a conditional subsystem is the same constant whenever the subsystem runs.
        eval::eval_outputs_always(m, b, sig, t, x, true, false)?;
    }
    for (i, &b) in m.with_te.iter().enumerate() {
        let s = &m.slots[b];
        let cx = make_cx(s, t, true, &sig.b, x, &sig.y);
        ev.te[i] = s
            .block
            .next_time_event(&cx)
            .filter(|&te| te > t)
            .unwrap_or(f64::INFINITY);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::major::crossed;
    use crate::block::ZcDirection;

    #[test]
    fn crossing_rules() {
        use ZcDirection::*;
        assert_eq!(crossed(-1, 0.5, Either), Some(Rising));
        assert_eq!(crossed(-1, 0.0, Rising), Some(Rising));
        assert_eq!(crossed(1, -0.5, Rising), None);
        assert_eq!(crossed(1, -0.5, Falling), Some(Falling));
        assert_eq!(crossed(0, 1.0, Either), None);
    }
}
