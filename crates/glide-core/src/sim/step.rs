//! The step loop: where each step must land, the initial and next step sizes, the error-controlled step,
//! zero-crossing location on the dense output; and the inline step loop of lean fixed-step models.

use super::eval::{derivs, outputs_cont, outputs_stage, zcs};
use super::major::{Major, crossed, sgn};
use super::{Halt, Observer, Plan, RunBufs, RunStats};
use crate::error::SimError;
use crate::kernel::{self, Reads};
use crate::model::Model;
use crate::solver::bdf::BdfStep;
use crate::solver::stiff::{self, Attempt};
use crate::solver::{self, Method};

/// The general step loop from the major time `t` to the stop time: each step lands on the next sample
/// hit, time event, stop time (and, fixed-step, grid point), is cut at the first zero crossing inside it,
/// logs the grid points it passes and ends in a major time.
pub(super) fn step_loop(
    major: &mut Major<'_>,
    mut t: f64,
    initial_step: Option<f64>,
    b: &mut RunBufs<'_>,
    stats: &mut RunStats,
    obs: &mut dyn Observer,
) -> Result<(), Halt> {
    let (m, p) = (major.m, major.p);
    let variable = p.method.is_variable();
    let mut h = if variable {
        initial_step.unwrap_or(0.0)
    } else {
        p.h_fixed
    };
    let mut last_worst = 0;
    let multistep = p.method == Method::Ode15s;
    while t < p.stop {
        let target = step_target(major, b, variable);
        // k1 = f(t, x); the outputs at (t, x) are valid after the major step. A multistep method needs it
        // only to start its history. Counted before the call: a run that fails keeps an honest count.
        if !multistep || b.w.bdf.restarting() {
            stats.rhs_evals += 1;
            derivs(m, b.sig, t, b.x, &mut b.w.k[0])?;
        }
        if variable && h == 0.0 {
            h = first_step(p, t, target, b);
        }
        let step = if multistep {
            multistep_step(m, p, t, target, h, b, stats)
        } else {
            error_controlled_step(m, p, t, target, &mut h, &mut last_worst, b, stats)
        };
        stats.rhs_evals += step.1;
        let (h_step, t1) = step.0?;
        // Zero crossings inside the step: locate the first on the dense output.
        let theta_e = if m.n_zc > 0 {
            locate_crossing(m, p, t, h_step, t1, b)?
        } else {
            1.0
        };
        // A multistep history does not reach across a discontinuity: a step that ends at a sample hit,
        // a time event or an event restarts it.
        if multistep && (theta_e < 1.0 || t1 == target) {
            b.w.bdf.restart();
        }
        let t_e = if theta_e < 1.0 {
            t + theta_e * h_step
        } else {
            // A step that ends within rounding of a grid point ends exactly on it (not one cut at a
            // crossing).
            major.snap(t1)
        };
        major.log_inside(t, h_step, t_e, b.x, b.w, b.sig, b.rec)?;
        if theta_e < 1.0 {
            b.w.interpolate(p.method, theta_e, h_step, b.x);
            std::mem::swap(b.x, &mut b.w.xi);
        } else {
            // The new state becomes the state: a buffer swap, not a copy (no store-to-load round trip
            // on the step's critical path).
            std::mem::swap(b.x, &mut b.w.x1);
        }
        t = t_e;
        *b.t = t;
        major.run(t, false, b.x, b.sig, b.ev, b.scr, b.rec, stats)?;
        if !obs.on_step(t) {
            return Err(Halt::Stop("cancelled".into(), None));
        }
    }
    if !variable {
        stats.step = p.h_fixed;
    }
    Ok(())
}

/// Where the step from the current major time must land: the stop time, the next sample hit, the next
/// time event and, for a fixed-step method, the next grid point, whichever comes first.
#[inline(always)]
fn step_target(major: &Major<'_>, b: &RunBufs<'_>, variable: bool) -> f64 {
    let (m, p) = (major.m, major.p);
    let mut target = p.stop;
    for r in 0..m.rates.len() {
        target = target.min(major.next_hit(b.ev, r));
    }
    for &te in &b.ev.te {
        target = target.min(te);
    }
    if !variable && major.grid_i < p.rows {
        target = target.min(major.grid_t);
    }
    target
}

/// The first step of a variable-step method, as MATLAB's ode45 chooses it: from the size of the
/// derivative `k1` relative to the state, limited by the maximum step and the distance to `target`.
fn first_step(p: &Plan, t: f64, target: f64, b: &RunBufs<'_>) -> f64 {
    let q = f64::from(p.method.err_order());
    let thresh = p.atol / p.rtol;
    let mut rh: f64 = 0.0;
    for i in 0..b.x.len() {
        rh = rh.max(b.w.k[0][i].abs() / b.x[i].abs().max(thresh));
    }
    let pow = 1.0 / (q + 1.0);
    rh /= 0.8 * p.rtol.powf(pow);
    let mut h = p.max_step.min(target - t);
    if h * rh > 1.0 {
        h = 1.0 / rh;
    }
    h.max(16.0 * f64::EPSILON * t.abs().max(1.0))
}

/// One accepted step from `(t, x)` towards `target` (the new state in `w.x1`): a variable-step method
/// retries with a smaller step while the error estimate exceeds the tolerance, and leaves the next step's
/// size in `h`. Gives the step and its end time, and the derivative evaluations it made (counted also
/// when it fails).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn error_controlled_step(
    m: &Model,
    p: &Plan,
    t: f64,
    target: f64,
    h: &mut f64,
    last_worst: &mut usize,
    b: &mut RunBufs<'_>,
    stats: &mut RunStats,
) -> (Result<(f64, f64), Halt>, u64) {
    let variable = p.method.is_variable();
    let q = f64::from(p.method.err_order());
    let mut evals = 0u64;
    let mut rejected_here = false;
    // An implicit method's trial step may leave the region where a block can evaluate (a mechanism's
    // assembly out of reach): as CVODE treats a recoverable failure, the step is retried smaller, and
    // the block's error stands only if no step above the minimum succeeds.
    let mut recovered: Option<SimError> = None;
    b.w.stiff.new_step();
    let (h_step, t1, err) = loop {
        // A variable step the error control wants below the minimum means the tolerance cannot be met.
        if variable {
            let min_step = p.min_step.unwrap_or(16.0 * f64::EPSILON * t.abs().max(1.0));
            if *h < min_step {
                // A block that failed at every smaller trial step is the reason.
                if let Some(e) = recovered.take() {
                    return (Err(Halt::Fail(e)), evals);
                }
                let (block, state) = m.state_name(*last_worst);
                let e = SimError::StepTooSmall {
                    time: t,
                    step: *h,
                    min_step,
                    block,
                    state,
                };
                return (Err(Halt::Fail(e)), evals);
            }
        }
        let h_try = if variable { h.min(p.max_step) } else { *h };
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
        let tol = (p.rtol, p.atol);
        let (err, worst) = match p.method.tableau() {
            Some(tab) => {
                let sig = &mut *b.sig;
                let mut f = |tt: f64, xx: &[f64], dx: &mut [f64]| -> Result<(), Halt> {
                    outputs_stage(m, sig, tt, xx)?;
                    derivs(m, sig, tt, xx, dx)
                };
                match solver::rk_step(tab, &mut f, t, h_step, b.x, b.w, tol) {
                    Ok(r) => {
                        evals += tab.stages as u64 - 1;
                        r
                    }
                    Err(e) => return (Err(e), evals),
                }
            }
            None => match implicit_attempt(m, p, t, h_step, *last_worst, &mut recovered, b) {
                (Ok(r), n) => {
                    evals += n;
                    r
                }
                (Err(e), n) => return (Err(e), evals + n),
            },
        };
        *last_worst = worst;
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
        *h = h_step * factor;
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
        *h = h_step * if rejected_here { grow.min(1.0) } else { grow };
    }
    (Ok((h_step, t1)), evals)
}

/// One trial step of an implicit method (ode23s, ode1be) from `(t, x)` of length `h_step`, the new state
/// in `w.x1`: its scaled error and worst state. A singular iteration matrix or a block that cannot evaluate
/// at the trial state makes a variable step fail its error test (the block's error kept in `recovered`);
/// at a fixed step they, and a Newton iteration that does not converge, end the run. Kept out of line, so
/// the explicit methods' step stays as lean as before. Gives the derivative evaluations made.
#[inline(never)]
fn implicit_attempt(
    m: &Model,
    p: &Plan,
    t: f64,
    h_step: f64,
    last_worst: usize,
    recovered: &mut Option<SimError>,
    b: &mut RunBufs<'_>,
) -> (Result<(f64, usize), Halt>, u64) {
    let variable = p.method.is_variable();
    let tol = (p.rtol, p.atol);
    let mut f = ModelRhs { m, sig: b.sig };
    let made = if p.method == Method::Ode23s {
        stiff::ode23s_step(&mut f, t, h_step, b.x, b.w, tol)
    } else {
        stiff::backward_euler_step(&mut f, t, h_step, b.x, b.w, tol)
    };
    let (attempt, evals) = match made {
        Ok((a, n)) => (Ok(a), n),
        Err(e) => (Err(e), 0),
    };
    let r = match attempt {
        Ok(Attempt::Made(err, worst)) => Ok((err, worst)),
        // A singular iteration matrix: a smaller step moves it towards the identity.
        Ok(Attempt::Singular) if variable => Ok((f64::INFINITY, last_worst)),
        Err(Halt::Fail(e @ SimError::Block { .. })) if variable => {
            *recovered = Some(e);
            Ok((f64::INFINITY, last_worst))
        }
        Ok(Attempt::Singular) => Err(Halt::Fail(SimError::Singular {
            time: t,
            step: h_step,
        })),
        Ok(Attempt::NoConvergence(size, worst)) => {
            let (block, state) = m.state_name(worst);
            Err(Halt::Fail(SimError::NewtonFailed {
                time: t,
                step: h_step,
                update: size,
                block,
                state,
            }))
        }
        Err(e) => Err(e),
    };
    (r, evals)
}

/// The model as the implicit solvers see it: its derivatives at a stage, and the Jacobian–vector products
/// of its blocks' tangents where every block gives them (a solved algebraic loop does not).
struct ModelRhs<'a> {
    m: &'a Model,
    sig: &'a mut super::Signals,
}

impl solver::Rhs<Halt> for ModelRhs<'_> {
    fn f(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Halt> {
        stage_derivs(self.m, self.sig, t, x, dx)
    }

    fn tangents_at(&mut self, t: f64, x: &[f64]) -> Result<bool, Halt> {
        if !self.m.loops.is_empty() {
            return Ok(false);
        }
        outputs_stage(self.m, self.sig, t, x)?;
        Ok(true)
    }

    fn jv(&mut self, t: f64, x: &[f64], v: &[f64], out: &mut [f64]) -> Result<bool, Halt> {
        Ok(super::eval::tangents(self.m, self.sig, t, x, v, out))
    }
}

/// The derivatives at a solver stage `(t, x)` for the implicit methods (the outputs they need, then the
/// derivatives), out of line: called from there too, `outputs_stage` was no longer inlined into the
/// explicit methods' stages, which cost the Isoglide3's motion 2 % (measured).
#[inline(never)]
fn stage_derivs(
    m: &Model,
    sig: &mut super::Signals,
    t: f64,
    x: &[f64],
    dx: &mut [f64],
) -> Result<(), Halt> {
    outputs_stage(m, sig, t, x)?;
    derivs(m, sig, t, x, dx)
}

/// One accepted `ode15s` step from `(t, x)` towards `target` (the new state in `w.x1`), `h_first` the
/// first step to try when its history starts: the method controls its own step size and order. A block
/// that fails in a trial step is retried at a quarter of the step, and its error stands only below the
/// minimum step. Gives the step and its end time, and the derivative evaluations made.
fn multistep_step(
    m: &Model,
    p: &Plan,
    t: f64,
    target: f64,
    h_first: f64,
    b: &mut RunBufs<'_>,
    stats: &mut RunStats,
) -> (Result<(f64, f64), Halt>, u64) {
    let min_step = p.min_step.unwrap_or(16.0 * f64::EPSILON * t.abs().max(1.0));
    let mut f = ModelRhs { m, sig: b.sig };
    let solver::Work {
        k, x1, stiff, bdf, ..
    } = &mut *b.w;
    let mut evals = 0;
    loop {
        let limits = (p.rtol, p.atol, p.max_step, min_step);
        let r = bdf.step(&mut f, stiff, (t, target), b.x, &k[0], h_first, limits, x1);
        match r {
            Ok((BdfStep::Made(h_step, t1), e, rejected)) => {
                evals += e;
                stats.steps += 1;
                stats.rejected += rejected;
                stats.step = h_step;
                return (Ok((h_step, t1)), evals);
            }
            Ok((BdfStep::TooSmall(step, worst), e, rejected)) => {
                evals += e;
                stats.rejected += rejected;
                let (block, state) = m.state_name(worst);
                let e = SimError::StepTooSmall {
                    time: t,
                    step,
                    min_step,
                    block,
                    state,
                };
                return (Err(Halt::Fail(e)), evals);
            }
            Err(Halt::Fail(e @ SimError::Block { .. })) => {
                stats.rejected += 1;
                if !bdf.shrink(0.25, min_step) {
                    return (Err(Halt::Fail(e)), evals);
                }
            }
            Err(e) => return (Err(e), evals),
        }
    }
}

/// The fraction of the step `(t, t + h_step]` at which the first zero-crossing function crosses (1: none
/// crosses), located on the dense output by alternating secant and bisection steps to the crossing
/// tolerance. The bracket's values are kept in `ev.z_left` and `ev.z_right`.
#[inline(never)]
fn locate_crossing(
    m: &Model,
    p: &Plan,
    t: f64,
    h_step: f64,
    t1: f64,
    b: &mut RunBufs<'_>,
) -> Result<f64, Halt> {
    let (x, sig, w, ev) = (&*b.x, &mut *b.sig, &mut *b.w, &mut *b.ev);
    outputs_cont(m, sig, t1, &w.x1, false)?;
    zcs(m, sig, t1, &w.x1, &mut ev.z_right);
    let fires = |sign_left: &[i8], z: &[f64]| {
        (0..m.n_zc).any(|i| crossed(sign_left[i], z[i], m.zc_dirs[i]).is_some())
    };
    ev.sign_left.copy_from_slice(&ev.sign);
    ev.z_left.copy_from_slice(&ev.z_start);
    if !fires(&ev.sign_left, &ev.z_right) {
        return Ok(1.0);
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let tol = p.zc_tol.max(4.0 * f64::EPSILON * t1.abs().max(1.0));
    let mut it = 0;
    while (hi - lo) * h_step > tol && it < 200 {
        let mut th = hi;
        if it % 2 == 0 {
            for i in 0..m.n_zc {
                if crossed(ev.sign_left[i], ev.z_right[i], m.zc_dirs[i]).is_some() {
                    let (a, b) = (ev.z_left[i], ev.z_right[i]);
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
        w.interpolate(p.method, th, h_step, x);
        let tm = t + th * h_step;
        outputs_cont(m, sig, tm, &w.xi, false)?;
        zcs(m, sig, tm, &w.xi, &mut ev.z);
        if fires(&ev.sign_left, &ev.z) {
            hi = th;
            ev.z_right.copy_from_slice(&ev.z);
        } else {
            lo = th;
            ev.z_left.copy_from_slice(&ev.z);
            for i in 0..m.n_zc {
                let s = sgn(ev.z[i]);
                if s != 0 {
                    ev.sign_left[i] = s;
                }
            }
        }
        it += 1;
    }
    Ok(hi)
}

/// The step loop of [`step_loop`] for a fixed-step method and a lean model whose continuous outputs and
/// derivatives are each one inline batch: the same steps, in the same order and arithmetic (the results
/// are bitwise those of the general loop), without the general loop's variable-step, zero-crossing and
/// block-call paths. A major time with a time event due goes through [`Major::run`] as in the general
/// loop.
#[inline(never)]
pub(super) fn run_inline_fixed(
    major: &mut Major<'_>,
    (out, der): ((u32, u32), (u32, u32)),
    mut t: f64,
    b: &mut RunBufs<'_>,
    stats: &mut RunStats,
    obs: &mut dyn Observer,
) -> Result<(), Halt> {
    let (m, p) = (major.m, major.p);
    let Some(tab) = p.method.tableau() else {
        return Err(Halt::Fail(SimError::Options(
            "the inline step loop runs explicit methods only".into(),
        )));
    };
    let h = p.h_fixed;
    let out_ops = &m.kernels.ops[out.0 as usize..out.1 as usize];
    let der_ops = &m.kernels.ops[der.0 as usize..der.1 as usize];
    let terms = &m.kernels.terms[..];
    let (ctx_t, x, sig, w, ev, scr, rec) = (
        &mut *b.t,
        &mut *b.x,
        &mut *b.sig,
        &mut *b.w,
        &mut *b.ev,
        &mut *b.scr,
        &mut *b.rec,
    );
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
            super::eval::check_finite(m, t, x, sig)?;
            major.log_grid(t, snap, &sig.y, rec);
        } else {
            major.run(t, false, x, sig, ev, scr, rec, stats)?;
        }
        if !obs.on_step(t) {
            return Err(Halt::Stop("cancelled".into(), None));
        }
    }
    Ok(())
}
