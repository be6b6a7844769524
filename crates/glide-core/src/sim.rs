//! The simulation loop: solver steps clamped to sample hits and time events, zero-crossing location on the
//! dense output, event handling, discrete updates, logging on the output grid, NaN/Inf detection.

use crate::block::{BlockError, Cx, Event, Outputs, StateMut, ZcDirection};
use crate::context::{Bufs, Context, Events, Scratch, Signals};
use crate::error::SimError;
use crate::kernel::{self, Reads};
use crate::model::{Exec, Model, Rate, Slot};
use crate::record::Recording;
use crate::solver::{self, Method, SolverOptions};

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

enum Halt {
    Fail(SimError),
    Stop(String),
}

impl From<SimError> for Halt {
    fn from(e: SimError) -> Self {
        Halt::Fail(e)
    }
}

fn block_err(s: &Slot, t: f64, e: BlockError) -> Halt {
    if e.stop {
        Halt::Stop(format!("{}: {}", s.name, e.message))
    } else {
        Halt::Fail(SimError::Block {
            block: s.name.clone(),
            time: t,
            message: e.message,
        })
    }
}

#[inline(always)]
fn gather(m: &Model, s: &Slot, u: &mut [f64], y: &[f64]) {
    for c in &m.gathers[s.gather.clone()] {
        if c.len == 1 {
            u[c.dst] = y[c.src];
        } else {
            u[c.dst..c.dst + c.len].copy_from_slice(&y[c.src..c.src + c.len]);
        }
    }
}

/// A block context reading inputs from the whole signal buffer `y` (for every call but `outputs`).
#[inline(always)]
fn make_cx<'a>(
    s: &'a Slot,
    t: f64,
    major: bool,
    b: &'a Bufs,
    x: &'a [f64],
    y: &'a [f64],
) -> Cx<'a> {
    Cx {
        t,
        major,
        hit: true,
        s,
        b,
        x,
        y_lo: y,
        y_hi: &[],
        hi_start: y.len(),
    }
}

#[inline(always)]
fn eval_outputs(
    m: &Model,
    b: usize,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    major: bool,
    stage: bool,
) -> Result<(), Halt> {
    let s = &m.slots[b];
    if s.time_only {
        // Outputs of the time alone: those of the last evaluation if it was at this time and computed
        // what is needed now (every port read anywhere, or a stage's).
        if sig.out_t[b].to_bits() == t.to_bits() && (stage || sig.out_full[b]) {
            return Ok(());
        }
        sig.out_t[b] = f64::NAN;
    }
    let Signals { y, b: bufs, .. } = sig;
    if let Some((a, e)) = s.kout {
        run_kernel_outputs(m, a, e, y, bufs, x);
        return Ok(());
    }
    gather(m, s, &mut bufs.u, y);
    // Split the signal buffer around the block's outputs: inputs are read in place from the rest.
    let (lo, rest) = y.split_at_mut(s.y.start);
    let (mine, hi) = rest.split_at_mut(s.y.len());
    let cx = Cx {
        t,
        major,
        hit: true,
        s,
        b: bufs,
        x,
        y_lo: lo,
        y_hi: hi,
        hi_start: s.y.end,
    };
    let mut out = Outputs {
        y: mine,
        r: &s.out_ports,
        need: Some(if stage {
            &*s.stage_ports
        } else {
            &*s.read_ports
        }),
    };
    let r = s.block.outputs(&cx, &mut out);
    if s.time_only && r.is_ok() {
        sig.out_t[b] = t;
        sig.out_full[b] = !stage || s.stage_full;
    }
    r.map_err(|e| block_err(s, t, e))
}

#[inline(always)]
fn run_kernel_outputs(m: &Model, a: u32, e: u32, y: &mut [f64], bufs: &Bufs, x: &[f64]) {
    let r = Reads::of(x, bufs);
    kernel::run_outputs(
        &m.kernels.ops[a as usize..e as usize],
        &m.kernels.terms,
        y,
        &r,
    );
}

/// Outputs of the continuous blocks (discrete outputs are held).
fn outputs_cont(m: &Model, sig: &mut Signals, t: f64, x: &[f64], major: bool) -> Result<(), Halt> {
    run_plan(m, &m.cont_plan, sig, (t, major, false), x)
}

/// Outputs a solver stage needs: those of [`Model::stage_plan`] (the blocks that feed the derivatives and
/// zero crossings), at a minor time.
fn outputs_stage(m: &Model, sig: &mut Signals, t: f64, x: &[f64]) -> Result<(), Halt> {
    run_plan(m, &m.stage_plan, sig, (t, false, true), x)
}

/// Runs an output plan at `(t, major, stage)`.
#[inline(always)]
fn run_plan(
    m: &Model,
    plan: &[Exec],
    sig: &mut Signals,
    (t, major, stage): (f64, bool, bool),
    x: &[f64],
) -> Result<(), Halt> {
    // All inline: one batch, in a small frame.
    if let [Exec::Kernels(a, e)] = *plan {
        run_kernel_outputs(m, a, e, &mut sig.y, &sig.b, x);
        return Ok(());
    }
    for e in plan {
        match *e {
            Exec::Kernels(a, e) => run_kernel_outputs(m, a, e, &mut sig.y, &sig.b, x),
            Exec::Block(b) => eval_outputs(m, b, sig, t, x, major, stage)?,
        }
    }
    Ok(())
}

/// Outputs at a major time: continuous blocks and the discrete blocks whose rate hits now, in sorted order.
fn outputs_major(
    m: &Model,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    hits: &[bool],
) -> Result<(), Halt> {
    if !hits.iter().any(|&h| h) {
        return outputs_cont(m, sig, t, x, true);
    }
    for &b in &m.eval_order {
        match m.slots[b].rate {
            Rate::Continuous => eval_outputs(m, b, sig, t, x, true, false)?,
            Rate::Discrete(r) if hits[r] => eval_outputs(m, b, sig, t, x, true, false)?,
            _ => {}
        }
    }
    Ok(())
}

#[inline(always)]
fn run_kernel_derivatives(m: &Model, a: u32, e: u32, sig: &Signals, x: &[f64], dx: &mut [f64]) {
    let r = Reads::of(x, &sig.b);
    let ops = &m.kernels.ops[a as usize..e as usize];
    kernel::run_derivatives(ops, &m.kernels.terms, dx, &sig.y, &r);
}

fn derivs(m: &Model, sig: &mut Signals, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Halt> {
    // All inline: one batch, in a small frame.
    if let [Exec::Kernels(a, e)] = *m.deriv_plan {
        run_kernel_derivatives(m, a, e, sig, x, dx);
        return Ok(());
    }
    derivs_plan(m, sig, t, x, dx)
}

#[inline(always)]
fn derivs_plan(
    m: &Model,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    dx: &mut [f64],
) -> Result<(), Halt> {
    for e in &m.deriv_plan {
        let b = match *e {
            Exec::Kernels(a, e) => {
                run_kernel_derivatives(m, a, e, sig, x, dx);
                continue;
            }
            Exec::Block(b) => b,
        };
        let s = &m.slots[b];
        let Signals { y, b: bufs, .. } = sig;
        gather(m, s, &mut bufs.u, y);
        let cx = make_cx(s, t, false, bufs, x, y);
        s.block
            .derivatives(&cx, &mut dx[s.x.clone()])
            .map_err(|e| block_err(s, t, e))?;
    }
    Ok(())
}

fn zcs(m: &Model, sig: &mut Signals, t: f64, x: &[f64], z: &mut [f64]) {
    for &b in &m.with_zc {
        let s = &m.slots[b];
        let Signals { y, b: bufs, .. } = sig;
        gather(m, s, &mut bufs.u, y);
        let cx = make_cx(s, t, false, bufs, x, y);
        s.block.zero_crossings(&cx, &mut z[s.zc.clone()]);
    }
}

/// Calls `f` with a copy of block `b`'s states, then writes the copy back.
#[allow(clippy::too_many_arguments)]
fn with_states(
    m: &Model,
    b: usize,
    t: f64,
    x: &mut [f64],
    sig: &mut Signals,
    scr: &mut Scratch,
    f: &mut dyn FnMut(&Cx<'_>, &mut StateMut<'_>) -> Result<(), BlockError>,
) -> Result<(), Halt> {
    let s = &m.slots[b];
    let (nx, nd, nw) = (s.x.len(), s.xd.len(), s.work.len());
    copy_small(&mut scr.x[..nx], &x[s.x.clone()]);
    copy_small(&mut scr.xd[..nd], &sig.b.xd[s.xd.clone()]);
    copy_small(&mut scr.work[..nw], &sig.b.work[s.work.clone()]);
    {
        let Signals { y, b: bufs, .. } = &mut *sig;
        gather(m, s, &mut bufs.u, y);
        let cx = make_cx(s, t, true, bufs, x, y);
        let mut st = StateMut {
            x: &mut scr.x[..nx],
            xd: &mut scr.xd[..nd],
            work: &mut scr.work[..nw],
        };
        f(&cx, &mut st).map_err(|e| block_err(s, t, e))?;
    }
    copy_small(&mut x[s.x.clone()], &scr.x[..nx]);
    copy_small(&mut sig.b.xd[s.xd.clone()], &scr.xd[..nd]);
    copy_small(&mut sig.b.work[s.work.clone()], &scr.work[..nw]);
    Ok(())
}

/// Copies a slice; for the handful of values most blocks and models have, a short loop beats a `memcpy`
/// call.
#[inline]
fn copy_small(dst: &mut [f64], src: &[f64]) {
    if dst.len() > 32 {
        dst.copy_from_slice(src);
        return;
    }
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

#[inline]
fn sgn(z: f64) -> i8 {
    if z > 0.0 {
        1
    } else if z < 0.0 {
        -1
    } else {
        0
    }
}

/// Whether a zero-crossing function with last nonzero sign `base` has crossed, given its new value.
#[inline]
fn crossed(base: i8, z: f64, dir: ZcDirection) -> Option<ZcDirection> {
    let s = sgn(z);
    // `base` ±2: the function was just handled crossing to that side, and a value of exactly 0 stays on
    // it (as FMI's z ≤ 0 domain does), so an event that leaves it at 0 does not fire again and again.
    if base.abs() == 2 && s == 0 {
        return None;
    }
    if base < 0 && s >= 0 && dir != ZcDirection::Falling {
        Some(ZcDirection::Rising)
    } else if base > 0 && s <= 0 && dir != ZcDirection::Rising {
        Some(ZcDirection::Falling)
    } else {
        None
    }
}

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

fn log_row(m: &Model, rec: &mut Recording, t: f64, y: &[f64], cap: usize) {
    if rec.time.len() >= cap {
        return;
    }
    rec.time.push(t);
    // One capacity check for the row, not one per value (the buffer is reserved for the whole run).
    rec.data.extend(m.log_src.iter().map(|&i| y[i]));
    // The sinks logged at their own interval: a row at least that long after their last; the others are
    // held as the latest not kept, which the run's end keeps if it is its last (`OwnTable::finish`).
    for (o, tab) in m.log_own.iter().zip(&mut rec.own) {
        let due = tab
            .time
            .last()
            .is_none_or(|&l| t - l >= o.interval * (1.0 - 1e-9));
        if due && tab.time.len() < tab.cap {
            tab.time.push(t);
            tab.data.extend(o.src.iter().map(|&i| y[i]));
            tab.tail_t = f64::NAN;
        } else {
            tab.tail_t = t;
            for (v, &i) in tab.tail.iter_mut().zip(&o.src) {
                *v = y[i];
            }
        }
    }
}

/// Whether every value is finite. A short buffer (≤ 16 values) takes one branch-free pass,
/// `Σ (v − v) == 0` (`∞ − ∞` and NaN are NaN); a long one an early-exit scalar loop, since the sum's chain
/// of dependent additions would cost its latency per element. Both read one value at a time: the values
/// were stored one by one just before, and wide (vectorised) loads would miss store-to-load forwarding.
#[inline(always)]
#[allow(clippy::eq_op)]
fn all_finite(v: &[f64]) -> bool {
    if v.len() <= 16 {
        v.iter().fold(0.0, |a, &z| a + (z - z)) == 0.0
    } else {
        v.iter().all(|z| z.is_finite())
    }
}

/// NaN and ±∞ in the states, outputs and discrete states; the search for the culprit (and its message) is
/// kept out of line.
#[inline(always)]
fn check_finite(m: &Model, t: f64, x: &[f64], sig: &Signals) -> Result<(), SimError> {
    if all_finite(x) && all_finite(&sig.y) && all_finite(&sig.b.xd) {
        return Ok(());
    }
    nonfinite(m, t, x, sig)
}

#[cold]
#[inline(never)]
fn nonfinite(m: &Model, t: f64, x: &[f64], sig: &Signals) -> Result<(), SimError> {
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        let (block, signal) = m.state_name(i);
        return Err(SimError::NonFinite {
            what: "state",
            block,
            signal,
            value: x[i],
            time: t,
        });
    }
    for &b in &m.order {
        let s = &m.slots[b];
        if let Some(k) = sig.y[s.y.clone()].iter().position(|v| !v.is_finite()) {
            let i = s.y.start + k;
            let (bi, signal) = m.output_name(i);
            return Err(SimError::NonFinite {
                what: "output",
                block: m.slots[bi].name.clone(),
                signal,
                value: sig.y[i],
                time: t,
            });
        }
        if let Some(k) = sig.b.xd[s.xd.clone()].iter().position(|v| !v.is_finite()) {
            return Err(SimError::NonFinite {
                what: "discrete state",
                block: s.name.clone(),
                signal: format!("xd[{k}]"),
                value: sig.b.xd[s.xd.start + k],
                time: t,
            });
        }
    }
    Ok(())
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
        },
        Err(Halt::Stop(msg)) => RunOutcome {
            stats,
            error: None,
            stopped: Some(msg),
        },
        Err(Halt::Fail(e)) => RunOutcome {
            stats,
            error: Some(e),
            stopped: None,
        },
    }
}

struct Major<'a> {
    m: &'a Model,
    p: &'a Plan,
    grid_i: usize,
    /// The model has no discrete rates, zero crossings or major-step hooks: a major time without a due
    /// time event only computes outputs, checks them and logs.
    lean: bool,
    /// `grid_time(grid_i)`, kept so the step loop does not convert and multiply at every check.
    grid_t: f64,
}

impl Major<'_> {
    fn grid_time(&self, i: usize) -> f64 {
        self.p.start + i as f64 * self.p.interval
    }

    /// Logs the grid point that falls on time `t`, if one does.
    #[inline(always)]
    fn log_grid(&mut self, t: f64, snap: f64, y: &[f64], rec: &mut Recording) {
        if self.grid_i < self.p.rows {
            let g = self.grid_t;
            if (g - t).abs() <= snap.max(1e-9 * self.p.interval) {
                log_row(self.m, rec, g, y, self.p.rows);
                self.next_grid();
            }
        }
    }

    /// The time a step ending at `t1` ends at: the next grid point if `t1` is within rounding of it, so the
    /// logged time is the time the outputs are computed at.
    #[inline(always)]
    fn snap(&self, t1: f64) -> f64 {
        if self.grid_i < self.p.rows
            && (self.grid_t - t1).abs() <= 8.0 * f64::EPSILON * t1.abs().max(1.0)
        {
            self.grid_t
        } else {
            t1
        }
    }

    /// Logs the grid points strictly inside the step of length `h` from `(t, x)` that ends at `t_e`, from the
    /// dense output (whose stages are in `w`).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn log_inside(
        &mut self,
        t: f64,
        h: f64,
        t_e: f64,
        x: &[f64],
        w: &mut solver::Work,
        sig: &mut Signals,
        rec: &mut Recording,
    ) -> Result<(), Halt> {
        let p = self.p;
        while self.grid_i < p.rows {
            let g = self.grid_t;
            if g >= t_e - 8.0 * f64::EPSILON * t_e.abs().max(1.0) - 1e-9 * p.interval {
                break;
            }
            let th = ((g - t) / h).clamp(0.0, 1.0);
            solver::interpolate(p.method, th, h, x, &w.x1, &w.k, &mut w.xi);
            outputs_cont(self.m, sig, g, &w.xi, false)?;
            log_row(self.m, rec, g, &sig.y, p.rows);
            self.next_grid();
        }
        Ok(())
    }

    /// Moves to the next grid point.
    fn next_grid(&mut self) {
        self.grid_i += 1;
        self.grid_t = self.grid_time(self.grid_i);
    }

    fn next_hit(&self, ev: &Events, r: usize) -> f64 {
        self.m.hit_time(r, ev.next_k[r])
    }

    /// The event iteration at a major time: handle the time events due and the zero crossings found,
    /// re-evaluate the outputs, and repeat while the handling itself makes functions cross.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn events(
        &mut self,
        t: f64,
        first: bool,
        snap: f64,
        x: &mut [f64],
        sig: &mut Signals,
        ev: &mut Events,
        scr: &mut Scratch,
        stats: &mut RunStats,
    ) -> Result<(), Halt> {
        let m = self.m;
        let has_zc = m.n_zc > 0;
        // Event iteration: handle the time events due now and the zero crossings found, re-evaluate, and
        // repeat while the handling itself makes functions cross (a reset signal switched by another
        // block's event, say), as FMI's event iteration does.
        let mut round = 0;
        loop {
            let mut any = false;
            if has_zc {
                zcs(m, sig, t, x, &mut ev.z);
                for i in 0..m.n_zc {
                    ev.fired[i] = if first {
                        None
                    } else {
                        crossed(ev.sign[i], ev.z[i], m.zc_dirs[i])
                    };
                    any |= ev.fired[i].is_some();
                }
            }
            let te_due = round == 0 && ev.te.iter().any(|&te| te <= t + snap);
            if !(any || te_due) {
                break;
            }
            round += 1;
            if round > 100 {
                return Err(Halt::Fail(SimError::EventIteration {
                    time: t,
                    iterations: round - 1,
                }));
            }
            for &b in m.order.iter() {
                let s = &m.slots[b];
                if s.zc.is_empty() && !s.iface.time_events {
                    continue;
                }
                let ti = m.with_te.iter().position(|&k| k == b);
                let due = te_due && ti.is_some_and(|i| ev.te[i] <= t + snap);
                let fired = &ev.fired[s.zc.clone()];
                if !due && fired.iter().all(Option::is_none) {
                    continue;
                }
                stats.time_events += u64::from(due);
                stats.zero_crossings += fired.iter().filter(|f| f.is_some()).count() as u64;
                let e = Event {
                    time_event: due,
                    crossings: fired,
                };
                with_states(m, b, t, x, sig, scr, &mut |cx, st| {
                    s.block.event(cx, &e, st)
                })?;
                if let Some(i) = ti
                    && due
                {
                    ev.te[i] = f64::INFINITY;
                    ev.te_handled[i] = true;
                }
            }
            // The crossings just handled now have the sign they crossed to.
            for i in 0..m.n_zc {
                match ev.fired[i].take() {
                    Some(ZcDirection::Rising) => ev.sign[i] = 2,
                    Some(ZcDirection::Falling) => ev.sign[i] = -2,
                    _ => {}
                }
            }
            outputs_major(m, sig, t, x, &ev.hits)?;
        }
        Ok(())
    }

    /// Everything that happens at a major time `t` with states `x`: sample hits, time and state events,
    /// logging, discrete updates, major-step hooks.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        t: f64,
        first: bool,
        x: &mut [f64],
        sig: &mut Signals,
        ev: &mut Events,
        scr: &mut Scratch,
        rec: &mut Recording,
        stats: &mut RunStats,
    ) -> Result<(), Halt> {
        let m = self.m;
        let snap = 8.0 * f64::EPSILON * t.abs().max(1.0);
        if self.lean && !first && ev.te.iter().all(|&te| te > t + snap) {
            // Nothing but continuous outputs to do here (no rates, crossings, hooks or due time events):
            // what the general path below does in that case, without its empty passes.
            outputs_cont(m, sig, t, x, true)?;
            check_finite(m, t, x, sig)?;
            self.log_grid(t, snap, &sig.y, rec);
            return Ok(());
        }
        for r in 0..m.rates.len() {
            ev.hits[r] = self.next_hit(ev, r) <= t + snap;
            stats.sample_hits += u64::from(ev.hits[r]);
        }
        outputs_major(m, sig, t, x, &ev.hits)?;
        // Event iteration, when a function may have crossed or a time event is due.
        if m.n_zc > 0 || ev.te.iter().any(|&te| te <= t + snap) {
            self.events(t, first, snap, x, sig, ev, scr, stats)?;
        }
        // New baseline: the last nonzero sign of every function (crossings handled above set theirs).
        for i in 0..m.n_zc {
            let s = sgn(ev.z[i]);
            if s != 0 {
                ev.sign[i] = s;
            }
            ev.z_base[i] = ev.z[i];
        }
        check_finite(m, t, x, sig)?;
        self.log_grid(t, snap, &sig.y, rec);
        // Discrete updates of the blocks that hit.
        for &b in &m.update_blocks {
            let s = &m.slots[b];
            let Rate::Discrete(r) = s.rate else { continue };
            if !ev.hits[r] {
                continue;
            }
            with_states(m, b, t, x, sig, scr, &mut |cx, st| {
                s.block.update(cx, st.xd)
            })?;
        }
        for &b in &m.with_work {
            let s = &m.slots[b];
            if let Rate::Discrete(r) = s.rate
                && !ev.hits[r]
            {
                continue;
            }
            with_states(m, b, t, x, sig, scr, &mut |cx, st| {
                s.block.major_step(cx, st.work)
            })?;
        }
        for r in 0..m.rates.len() {
            if ev.hits[r] {
                ev.next_k[r] += 1;
            }
        }
        // A block is asked for its next time event at the start and after each of its own time events.
        for (i, &b) in m.with_te.iter().enumerate() {
            if !std::mem::take(&mut ev.te_handled[i]) {
                continue;
            }
            let s = &m.slots[b];
            let cx = make_cx(s, t, true, &sig.b, x, &sig.y);
            ev.te[i] = match s.block.next_time_event(&cx) {
                Some(te) if te > t + snap => te,
                Some(te) if te.is_nan() => {
                    return Err(Halt::Fail(SimError::Block {
                        block: s.name.clone(),
                        time: t,
                        message: "scheduled a time event at NaN".into(),
                    }));
                }
                _ => f64::INFINITY,
            };
        }
        Ok(())
    }
}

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
    // Reset.
    let mut t = p.start;
    *ctx_t = t;
    x.fill(0.0);
    sig.y.fill(0.0);
    sig.forget_outputs();
    sig.b.u.fill(0.0);
    sig.b.xd.fill(0.0);
    sig.b.work.fill(0.0);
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
    // Initial states, then constant outputs.
    for &b in &m.order {
        let s = &m.slots[b];
        with_states(m, b, t, x, sig, scr, &mut |cx, st| {
            s.block.initialize(cx, st)
        })?;
    }
    for &b in &m.const_order {
        eval_outputs(m, b, sig, t, x, true, false)?;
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
    let mut major = Major {
        m,
        p: &p,
        grid_i: 0,
        lean: m.is_lean(),
        grid_t: p.start,
    };
    major.run(t, true, x, sig, ev, scr, rec, stats)?;
    if !obs.on_step(t) {
        return Err(Halt::Stop("cancelled".into()));
    }

    let tab = p.method.tableau();
    let variable = p.method.is_variable();
    if !variable
        && major.lean
        && let Some((out, der)) = m.inline_passes()
    {
        let r = run_inline_fixed(
            m,
            &p,
            (out, der),
            t,
            ctx_t,
            x,
            sig,
            w,
            ev,
            scr,
            rec,
            stats,
            obs,
            &mut major,
        );
        stats.step = p.h_fixed;
        return r;
    }
    let nx = x.len();
    let mut h = if variable {
        o.solver.initial_step.unwrap_or(0.0)
    } else {
        p.h_fixed
    };
    let q = f64::from(tab.err_order);
    let mut rhs_evals = 0u64;
    let mut last_worst = 0;
    while t < p.stop {
        // Where this step must land: stop time, next sample hit, next time event, next grid point (fixed step).
        let mut target = p.stop;
        for r in 0..m.rates.len() {
            target = target.min(major.next_hit(ev, r));
        }
        for &te in &ev.te {
            target = target.min(te);
        }
        if !variable && major.grid_i < p.rows {
            target = target.min(major.grid_t);
        }
        // k1 = f(t, x); the outputs at (t, x) are valid after the major step.
        derivs(m, sig, t, x, &mut w.k[0])?;
        rhs_evals += 1;
        if variable && h == 0.0 {
            // Initial step as in MATLAB's ode45: based on the size of f relative to the state.
            let thresh = p.atol / p.rtol;
            let mut rh: f64 = 0.0;
            for i in 0..nx {
                rh = rh.max(w.k[0][i].abs() / x[i].abs().max(thresh));
            }
            let pow = 1.0 / (q + 1.0);
            rh /= 0.8 * p.rtol.powf(pow);
            h = p.max_step.min(target - t);
            if h * rh > 1.0 {
                h = 1.0 / rh;
            }
            h = h.max(16.0 * f64::EPSILON * t.abs().max(1.0));
        }
        let mut rejected_here = false;
        let (h_step, t1, err) = loop {
            // A variable step the error control wants below the minimum means the tolerance cannot be met.
            if variable {
                let min_step = p.min_step.unwrap_or(16.0 * f64::EPSILON * t.abs().max(1.0));
                if h < min_step {
                    let (block, state) = m.state_name(last_worst);
                    return Err(Halt::Fail(SimError::StepTooSmall {
                        time: t,
                        step: h,
                        min_step,
                        block,
                        state,
                    }));
                }
            }
            let h_try = if variable { h.min(p.max_step) } else { h };
            let land = if variable {
                t + 1.1 * h_try >= target
            } else {
                t + h_try >= target - 1e-9 * h_try
            };
            let (h_step, t1) = if land {
                (target - t, target)
            } else {
                (h_try, t + h_try)
            };
            let mut f = |tt: f64, xx: &[f64], dx: &mut [f64]| -> Result<(), Halt> {
                outputs_stage(m, sig, tt, xx)?;
                derivs(m, sig, tt, xx, dx)
            };
            let (err, worst) = solver::rk_step(tab, &mut f, t, h_step, x, w, (p.rtol, p.atol))?;
            last_worst = worst;
            rhs_evals += tab.stages as u64 - 1;
            if !variable || err <= 1.0 {
                break (h_step, t1, err);
            }
            stats.rejected += 1;
            rejected_here = true;
            let factor = if err.is_finite() {
                (0.9 * err.powf(-1.0 / (q + 1.0))).clamp(0.1, 0.5)
            } else {
                0.1
            };
            h = h_step * factor;
            // Outputs at (t, x) were overwritten by the stages; k1 is unchanged.
        };
        stats.steps += 1;
        stats.step = h_step;
        if variable {
            let grow = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-1.0 / (q + 1.0))).clamp(0.2, 5.0)
            };
            h = h_step * if rejected_here { grow.min(1.0) } else { grow };
        }
        // Zero crossings inside the step: locate the first on the dense output.
        let mut theta_e = 1.0;
        if m.n_zc > 0 {
            outputs_cont(m, sig, t1, &w.x1, false)?;
            zcs(m, sig, t1, &w.x1, &mut ev.zhi);
            let fires = |ev: &Events, z: &[f64]| {
                (0..m.n_zc).any(|i| crossed(ev.sign_lo[i], z[i], m.zc_dirs[i]).is_some())
            };
            ev.sign_lo.copy_from_slice(&ev.sign);
            ev.zlo.copy_from_slice(&ev.z_base);
            let zhi = std::mem::take(&mut ev.zhi);
            let any = fires(ev, &zhi);
            ev.zhi = zhi;
            if any {
                let (mut lo, mut hi) = (0.0f64, 1.0f64);
                let tol = p.zc_tol.max(4.0 * f64::EPSILON * t1.abs().max(1.0));
                let mut it = 0;
                while (hi - lo) * h_step > tol && it < 200 {
                    let mut th = hi;
                    if it % 2 == 0 {
                        for i in 0..m.n_zc {
                            if crossed(ev.sign_lo[i], ev.zhi[i], m.zc_dirs[i]).is_some() {
                                let (a, b) = (ev.zlo[i], ev.zhi[i]);
                                let est = if a != b {
                                    lo + (hi - lo) * a / (a - b)
                                } else {
                                    hi
                                };
                                th = th.min(est);
                            }
                        }
                        // Keep the secant point strictly inside so the bracket always shrinks.
                        let margin = 1e-3 * (hi - lo);
                        th = th.clamp(lo + margin, hi - margin);
                    } else {
                        th = 0.5 * (lo + hi);
                    }
                    solver::interpolate(p.method, th, h_step, x, &w.x1, &w.k, &mut w.xi);
                    let tm = t + th * h_step;
                    outputs_cont(m, sig, tm, &w.xi, false)?;
                    zcs(m, sig, tm, &w.xi, &mut ev.z);
                    let z = std::mem::take(&mut ev.z);
                    let left = fires(ev, &z);
                    ev.z = z;
                    if left {
                        hi = th;
                        ev.zhi.copy_from_slice(&ev.z);
                    } else {
                        lo = th;
                        ev.zlo.copy_from_slice(&ev.z);
                        for i in 0..m.n_zc {
                            let s = sgn(ev.z[i]);
                            if s != 0 {
                                ev.sign_lo[i] = s;
                            }
                        }
                    }
                    it += 1;
                }
                theta_e = hi;
            }
        }
        let t_e = if theta_e < 1.0 {
            t + theta_e * h_step
        } else {
            t1
        };
        // A step that ends within rounding of a grid point ends exactly on it (not one cut at a crossing).
        let t_e = if theta_e >= 1.0 { major.snap(t_e) } else { t_e };
        major.log_inside(t, h_step, t_e, x, w, sig, rec)?;
        if theta_e < 1.0 {
            solver::interpolate(p.method, theta_e, h_step, x, &w.x1, &w.k, &mut w.xi);
            std::mem::swap(x, &mut w.xi);
        } else {
            // The new state becomes the state: a buffer swap, not a copy (no store-to-load round trip
            // on the step's critical path).
            std::mem::swap(x, &mut w.x1);
        }
        t = t_e;
        *ctx_t = t;
        major.run(t, false, x, sig, ev, scr, rec, stats)?;
        if !obs.on_step(t) {
            stats.rhs_evals = rhs_evals;
            return Err(Halt::Stop("cancelled".into()));
        }
    }
    stats.rhs_evals = rhs_evals;
    if !variable {
        stats.step = p.h_fixed;
    }
    Ok(())
}

/// The step loop of [`run`] for a fixed-step method and a lean model whose continuous outputs and
/// derivatives are each one inline batch: the same steps, in the same order and arithmetic (the results are
/// bitwise those of the general loop), without the general loop's variable-step, zero-crossing and
/// block-call paths. A major time with a time event due goes through [`Major::run`] as in the general loop.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn run_inline_fixed(
    m: &Model,
    p: &Plan,
    (out, der): ((u32, u32), (u32, u32)),
    mut t: f64,
    ctx_t: &mut f64,
    x: &mut Vec<f64>,
    sig: &mut Signals,
    w: &mut solver::Work,
    ev: &mut Events,
    scr: &mut Scratch,
    rec: &mut Recording,
    stats: &mut RunStats,
    obs: &mut dyn Observer,
    major: &mut Major<'_>,
) -> Result<(), Halt> {
    let tab = p.method.tableau();
    let h = p.h_fixed;
    let out_ops = &m.kernels.ops[out.0 as usize..out.1 as usize];
    let der_ops = &m.kernels.ops[der.0 as usize..der.1 as usize];
    let terms = &m.kernels.terms[..];
    while t < p.stop {
        let mut target = p.stop;
        for &te in &ev.te {
            target = target.min(te);
        }
        if major.grid_i < p.rows {
            target = target.min(major.grid_t);
        }
        {
            let r = Reads::of(x, &sig.b);
            kernel::run_derivatives(der_ops, terms, &mut w.k[0], &sig.y, &r);
        }
        let land = t + h >= target - 1e-9 * h;
        let (h_step, t1) = if land {
            (target - t, target)
        } else {
            (h, t + h)
        };
        let mut f = |_tt: f64, xx: &[f64], dx: &mut [f64]| -> Result<(), Halt> {
            let r = Reads::of(xx, &sig.b);
            kernel::run_outputs(out_ops, terms, &mut sig.y, &r);
            let r = Reads::of(xx, &sig.b);
            kernel::run_derivatives(der_ops, terms, dx, &sig.y, &r);
            Ok(())
        };
        solver::rk_step(tab, &mut f, t, h_step, x, w, (p.rtol, p.atol))?;
        stats.rhs_evals += tab.stages as u64;
        stats.steps += 1;
        stats.step = h_step;
        let t_e = major.snap(t1);
        major.log_inside(t, h_step, t_e, x, w, sig, rec)?;
        std::mem::swap(x, &mut w.x1);
        t = t_e;
        *ctx_t = t;
        let snap = 8.0 * f64::EPSILON * t.abs().max(1.0);
        if ev.te.iter().all(|&te| te > t + snap) {
            // The lean major step of `Major::run`.
            let r = Reads::of(x, &sig.b);
            kernel::run_outputs(out_ops, terms, &mut sig.y, &r);
            check_finite(m, t, x, sig)?;
            major.log_grid(t, snap, &sig.y, rec);
        } else {
            major.run(t, false, x, sig, ev, scr, rec, stats)?;
        }
        if !obs.on_step(t) {
            return Err(Halt::Stop("cancelled".into()));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
