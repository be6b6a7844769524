//! Evaluating the blocks at one time: output plans (inline batches and block calls), derivatives,
//! zero-crossing functions, the callbacks that change a block's states, logging a row, and the finiteness
//! check.

use super::Halt;
use crate::block::{BlockError, Cx, Outputs, StateMut, Tangent};
use crate::context::{Bufs, Scratch, Signals};
use crate::error::SimError;
use crate::kernel::{self, Reads};
use crate::model::{Exec, Model, NO_COND, Rate, Slot};
use crate::record::Recording;

/// The halt a block's error makes: a stop it asked for, or a failure naming it.
pub(super) fn block_err(s: &Slot, t: f64, e: BlockError) -> Halt {
    if e.stop {
        Halt::Stop(format!("{}: {}", s.name, e.message), Some(s.name.clone()))
    } else {
        Halt::Fail(SimError::Block {
            block: s.name.clone(),
            time: t,
            message: e.message,
        })
    }
}

/// The values at block `b`'s first input (gathered first if they are assembled from several sources).
pub(super) fn first_input<'a>(m: &Model, b: usize, sig: &'a mut Signals) -> &'a [f64] {
    let s = &m.slots[b];
    let Signals { y, b: bufs, .. } = sig;
    gather(m, s, &mut bufs.u, y);
    let p = s.pins[0];
    if p.direct {
        &y[p.a..p.b]
    } else {
        &bufs.u[p.a..p.b]
    }
}

/// Whether block `s` is in a conditional group that is not executing now (disabled, or its parent is).
#[inline(always)]
pub(super) fn idle(s: &Slot, b: &Bufs) -> bool {
    s.cond != NO_COND && !b.cond.active[s.cond as usize]
}

#[inline(always)]
pub(super) fn gather(m: &Model, s: &Slot, u: &mut [f64], y: &[f64]) {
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
pub(super) fn make_cx<'a>(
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
pub(super) fn eval_outputs(
    m: &Model,
    b: usize,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    major: bool,
    stage: bool,
) -> Result<(), Halt> {
    if idle(&m.slots[b], &sig.b) {
        // Disabled: the outputs hold (or were reset when it was disabled).
        return Ok(());
    }
    eval_outputs_always(m, b, sig, t, x, major, stage)
}

/// [`eval_outputs`] whether or not the block's conditional group runs now (a constant block's outputs at
/// the start of a run).
#[inline(always)]
pub(super) fn eval_outputs_always(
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
pub(super) fn outputs_cont(
    m: &Model,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    major: bool,
) -> Result<(), Halt> {
    run_plan(m, &m.cont_plan, sig, (t, major, false), x)
}

/// Outputs a solver stage needs: those of [`Model::stage_plan`] (the blocks that feed the derivatives and
/// zero crossings), at a minor time.
pub(super) fn outputs_stage(m: &Model, sig: &mut Signals, t: f64, x: &[f64]) -> Result<(), Halt> {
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
    run_plan_once(m, plan, sig, (t, major, stage), x)?;
    if !m.loops.is_empty() {
        // Solve the loops, then evaluate again with the solutions, so what follows a loop sees them.
        solve_loops(m, sig, (t, major, stage), x, None)?;
        run_plan_once(m, plan, sig, (t, major, stage), x)?;
    }
    Ok(())
}

/// One pass over `plan`.
#[inline(always)]
fn run_plan_once(
    m: &Model,
    plan: &[Exec],
    sig: &mut Signals,
    (t, major, stage): (f64, bool, bool),
    x: &[f64],
) -> Result<(), Halt> {
    for e in plan {
        match *e {
            Exec::Kernels(a, e) => run_kernel_outputs(m, a, e, &mut sig.y, &sig.b, x),
            Exec::Block(b) => eval_outputs(m, b, sig, t, x, major, stage)?,
        }
    }
    Ok(())
}

/// Newton iterations of one loop solve before it fails.
const LOOP_ITERATIONS: usize = 50;
/// Halvings of a Newton step tried before the Levenberg–Marquardt fallback.
const LINE_SEARCH: usize = 8;
/// Tenfold increases of the Levenberg–Marquardt damping tried before the solve stalls.
const LM_TRIES: usize = 12;

/// Solves every algebraic loop at `(t, x)`: Newton's method on the guesses `z` (the `Tear` blocks'
/// outputs) for `F(z) = value(z) − z = 0`, where `value` is what the torn connections carry when the loop's
/// blocks are evaluated from `z`, with a forward-difference Jacobian of `F`. Globalised as a trust-region
/// method would be: a Newton step that does not reduce `‖F‖` is halved (backtracking line search), and if
/// no halving helps or the Jacobian is singular, a Levenberg–Marquardt step `(JᵀJ + μI) Δz = −JᵀF` with
/// growing damping `μ` (a gradient step in the limit) is taken instead. Starts from the last solution;
/// converged when every residual is below 1e-10 of its guess's size (or of 1). Leaves the guesses at the
/// solution and the loop's blocks evaluated from it. A discrete block on a loop is evaluated only at its
/// sample hits (`hits`, at a major time), as everywhere: between them it holds. Out of line and cold: a
/// model without loops never calls it, and its passes stay as compact as before.
#[cold]
#[inline(never)]
pub(super) fn solve_loops(
    m: &Model,
    sig: &mut Signals,
    (t, major, stage): (f64, bool, bool),
    x: &[f64],
    hits: Option<&[bool]>,
) -> Result<(), Halt> {
    for l in &m.loops {
        let mut b = std::mem::take(&mut sig.loops);
        let result = solve_loop(m, l, sig, &mut b, (t, major, stage), x, hits);
        sig.loops = b;
        result?;
    }
    Ok(())
}

/// `‖v‖²`.
fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum()
}

/// Solves loop `l` (see [`solve_loops`]) with the buffers `b`.
#[allow(clippy::too_many_arguments)]
fn solve_loop(
    m: &Model,
    l: &crate::model::AlgLoop,
    sig: &mut Signals,
    b: &mut crate::context::LoopBufs,
    (t, major, stage): (f64, bool, bool),
    x: &[f64],
    hits: Option<&[bool]>,
) -> Result<(), Halt> {
    let w = l.width;
    let fail = |residual: f64, iterations: usize| {
        Halt::Fail(SimError::AlgebraicLoop {
            blocks: l.names.clone(),
            time: t,
            residual,
            iterations,
        })
    };
    let crate::context::LoopBufs {
        z,
        r,
        r1,
        jac,
        piv,
        zt,
        dz,
        a,
    } = b;
    let (z, r, r1, zt, dz) = (
        &mut z[..w],
        &mut r[..w],
        &mut r1[..w],
        &mut zt[..w],
        &mut dz[..w],
    );
    let (jac, a, piv) = (&mut jac[..w * w], &mut a[..w * w], &mut piv[..w]);
    read_guesses(m, l, sig, z);
    evaluate_loop(m, l, sig, (t, major, stage), x, hits)?;
    let mut worst = residual(m, l, sig, z, r);
    for it in 0..LOOP_ITERATIONS {
        if worst <= 1e-10 {
            return Ok(());
        }
        // The Jacobian of F by columns: each guess moved alone.
        for k in 0..w {
            let zk = z[k];
            let del = (zk + 1.490_116_119_384_765_6e-8 * zk.abs().max(1.0)) - zk;
            z[k] = zk + del;
            write_guesses(m, l, sig, z);
            evaluate_loop(m, l, sig, (t, major, stage), x, hits)?;
            residual(m, l, sig, z, r1);
            for i in 0..w {
                jac[i * w + k] = (r1[i] - r[i]) / del;
            }
            z[k] = zk;
        }
        let f0 = norm2(r);
        // A trial point z + λ Δz: evaluated, its residual in r1; whether it reduces ‖F‖ enough.
        let mut trial = |sig: &mut Signals, lambda: f64, z: &[f64], dz: &[f64], r1: &mut [f64]| {
            for i in 0..w {
                zt[i] = z[i] + lambda * dz[i];
            }
            write_guesses(m, l, sig, zt);
            evaluate_loop(m, l, sig, (t, major, stage), x, hits)?;
            let wt = residual(m, l, sig, zt, r1);
            let ok = norm2(r1) <= (1.0 - 1e-4 * lambda) * f0 || wt <= 1e-10;
            Ok::<_, Halt>((ok, wt))
        };
        let mut accepted = None;
        // Newton's step, halved until ‖F‖ decreases.
        a.copy_from_slice(jac);
        if glide_math::linalg::lu(a, w, piv) {
            for i in 0..w {
                dz[i] = -r[i];
            }
            glide_math::linalg::lu_solve(a, w, piv, dz);
            let mut lambda = 1.0;
            for _ in 0..LINE_SEARCH {
                let (ok, wt) = trial(sig, lambda, z, dz, r1)?;
                if ok {
                    accepted = Some((lambda, wt));
                    break;
                }
                lambda *= 0.5;
            }
        }
        // Levenberg–Marquardt: (JᵀJ + μI) Δz = −JᵀF, μ growing until ‖F‖ decreases.
        if accepted.is_none() {
            let scale = (0..w)
                .map(|k| (0..w).map(|i| jac[i * w + k].powi(2)).sum::<f64>())
                .fold(0.0, f64::max)
                .max(1e-300);
            let mut mu = 1e-3 * scale;
            for _ in 0..LM_TRIES {
                for i in 0..w {
                    for j in 0..w {
                        a[i * w + j] = (0..w).map(|k| jac[k * w + i] * jac[k * w + j]).sum::<f64>()
                            + if i == j { mu } else { 0.0 };
                    }
                    dz[i] = -(0..w).map(|k| jac[k * w + i] * r[k]).sum::<f64>();
                }
                if glide_math::linalg::lu(a, w, piv) {
                    glide_math::linalg::lu_solve(a, w, piv, dz);
                    let (ok, wt) = trial(sig, 1.0, z, dz, r1)?;
                    if ok {
                        accepted = Some((1.0, wt));
                        break;
                    }
                }
                mu *= 10.0;
            }
        }
        let Some((_, wt)) = accepted else {
            // No step reduces the residual: a local minimum of ‖F‖ that is no root.
            write_guesses(m, l, sig, z);
            evaluate_loop(m, l, sig, (t, major, stage), x, hits)?;
            return Err(fail(worst, it));
        };
        // The trial point is the new guess, its blocks evaluated from it and its residual known.
        z.copy_from_slice(zt);
        r.copy_from_slice(r1);
        worst = wt;
    }
    if worst <= 1e-10 {
        return Ok(());
    }
    Err(fail(worst, LOOP_ITERATIONS))
}

/// Evaluates the loop's blocks in order from the current guesses: the continuous ones, and the discrete
/// ones whose rate hits now.
fn evaluate_loop(
    m: &Model,
    l: &crate::model::AlgLoop,
    sig: &mut Signals,
    (t, major, stage): (f64, bool, bool),
    x: &[f64],
    hits: Option<&[bool]>,
) -> Result<(), Halt> {
    for &b in &l.blocks {
        let due = match m.slots[b].rate {
            Rate::Continuous => true,
            Rate::Discrete(r) => hits.is_some_and(|h| h[r]),
            Rate::Constant => false,
        };
        if due {
            eval_outputs(m, b, sig, t, x, major, stage)?;
        }
    }
    Ok(())
}

/// The guesses: the `Tear` blocks' outputs, in order.
fn read_guesses(m: &Model, l: &crate::model::AlgLoop, sig: &Signals, z: &mut [f64]) {
    let mut k = 0;
    for &t in &l.tears {
        let y = &sig.y[m.slots[t].y.clone()];
        z[k..k + y.len()].copy_from_slice(y);
        k += y.len();
    }
}

/// Writes the guesses into the `Tear` blocks' outputs.
fn write_guesses(m: &Model, l: &crate::model::AlgLoop, sig: &mut Signals, z: &[f64]) {
    let mut k = 0;
    for &t in &l.tears {
        let r = m.slots[t].y.clone();
        let n = r.len();
        sig.y[r].copy_from_slice(&z[k..k + n]);
        k += n;
    }
}

/// `F(z) = value − z` into `r`, the torn connections' values read at the `Tear` blocks' inputs; gives
/// the largest residual relative to its guess's size (or 1).
fn residual(
    m: &Model,
    l: &crate::model::AlgLoop,
    sig: &mut Signals,
    z: &[f64],
    r: &mut [f64],
) -> f64 {
    let mut k = 0;
    let mut worst: f64 = 0.0;
    for &t in &l.tears {
        let v = first_input(m, t, sig);
        for (i, &vi) in v.iter().enumerate() {
            r[k + i] = vi - z[k + i];
            let rel = r[k + i].abs() / z[k + i].abs().max(1.0);
            if rel > worst || rel.is_nan() {
                worst = rel;
            }
        }
        k += v.len();
    }
    worst
}

/// Outputs at a major time: continuous blocks and the discrete blocks whose rate hits now, in sorted order.
pub(super) fn outputs_major(
    m: &Model,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    hits: &[bool],
) -> Result<(), Halt> {
    if !hits.iter().any(|&h| h) {
        return outputs_cont(m, sig, t, x, true);
    }
    let once = |sig: &mut Signals| -> Result<(), Halt> {
        for &b in &m.eval_order {
            match m.slots[b].rate {
                Rate::Continuous => eval_outputs(m, b, sig, t, x, true, false)?,
                Rate::Discrete(r) if hits[r] => eval_outputs(m, b, sig, t, x, true, false)?,
                _ => {}
            }
        }
        Ok(())
    };
    once(sig)?;
    if !m.loops.is_empty() {
        solve_loops(m, sig, (t, true, false), x, Some(hits))?;
        once(sig)?;
    }
    Ok(())
}

#[inline(always)]
fn run_kernel_derivatives(m: &Model, a: u32, e: u32, sig: &Signals, x: &[f64], dx: &mut [f64]) {
    let r = Reads::of(x, &sig.b);
    let ops = &m.kernels.ops[a as usize..e as usize];
    kernel::run_derivatives(ops, &m.kernels.terms, dx, &sig.y, &r);
}

pub(super) fn derivs(
    m: &Model,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    dx: &mut [f64],
) -> Result<(), Halt> {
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
        if idle(s, &sig.b) {
            // Disabled: its continuous states are frozen.
            dx[s.x.clone()].fill(0.0);
            continue;
        }
        let Signals { y, b: bufs, .. } = sig;
        gather(m, s, &mut bufs.u, y);
        let cx = make_cx(s, t, false, bufs, x, y);
        s.block
            .derivatives(&cx, &mut dx[s.x.clone()])
            .map_err(|e| block_err(s, t, e))?;
    }
    Ok(())
}

/// `out = J v` at `(t, x)`, `J = ∂ẋ/∂x`, through the blocks' tangents ([`crate::Block::tangent`]) in the
/// stage plan's order, the outputs already evaluated at `(t, x)`; `false` if a block gives none. Blocks
/// outside the stage plan (discrete, constant, sinks) hold their outputs at a stage: their tangent is zero,
/// as a source's and a disabled block's are.
pub(super) fn tangents(
    m: &Model,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    v: &[f64],
    out: &mut [f64],
) -> bool {
    sig.tan.y.fill(0.0);
    out.fill(0.0);
    // The outputs' tangents in order, then the state derivatives' from the final input directions (a
    // block without feedthrough, an Integrator, may come before what feeds it).
    for derivatives in [false, true] {
        for &b in &m.stage_blocks {
            let s = &m.slots[b];
            if (derivatives && s.x.is_empty())
                || idle(s, &sig.b)
                || (s.pins.is_empty() && s.x.is_empty())
            {
                continue;
            }
            if !tangent_of(m, s, sig, t, x, v, out) {
                return false;
            }
        }
    }
    true
}

/// Block `s`'s tangent at `(t, x)` along `v`: its output directions into the tangent buffer, its state
/// derivatives' into `out`.
fn tangent_of(
    m: &Model,
    s: &Slot,
    sig: &mut Signals,
    t: f64,
    x: &[f64],
    v: &[f64],
    out: &mut [f64],
) -> bool {
    let Signals {
        y, b: bufs, tan, ..
    } = sig;
    gather(m, s, &mut bufs.u, y);
    gather(m, s, &mut tan.u, &tan.y);
    let cx = make_cx(s, t, false, bufs, x, y);
    let (lo, rest) = tan.y.split_at_mut(s.y.start);
    let (mine, hi) = rest.split_at_mut(s.y.len());
    let tg = Tangent {
        s,
        x: v,
        u: &tan.u,
        y_lo: lo,
        y_hi: hi,
        hi_start: s.y.end,
    };
    let mut dy = Outputs {
        y: mine,
        r: &s.out_ports,
        need: None,
    };
    s.block.tangent(&cx, &tg, &mut dy, &mut out[s.x.clone()])
}

pub(super) fn zcs(m: &Model, sig: &mut Signals, t: f64, x: &[f64], z: &mut [f64]) {
    for &b in &m.with_zc {
        let s = &m.slots[b];
        if idle(s, &sig.b) {
            // Disabled: its functions keep their values, so nothing crosses.
            continue;
        }
        let Signals { y, b: bufs, .. } = sig;
        gather(m, s, &mut bufs.u, y);
        let cx = make_cx(s, t, false, bufs, x, y);
        s.block.zero_crossings(&cx, &mut z[s.zc.clone()]);
    }
}

/// Calls `f` with a copy of block `b`'s states, then writes the copy back.
#[allow(clippy::too_many_arguments)]
pub(super) fn with_states(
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
pub(super) fn copy_small(dst: &mut [f64], src: &[f64]) {
    if dst.len() > 32 {
        dst.copy_from_slice(src);
        return;
    }
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

pub(super) fn log_row(m: &Model, rec: &mut Recording, t: f64, y: &[f64], cap: usize) {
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
pub(super) fn check_finite(m: &Model, t: f64, x: &[f64], sig: &Signals) -> Result<(), SimError> {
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
