//! The major time: sample hits, event iteration over time events and zero crossings, the finiteness
//! check, logging on the output grid, discrete updates, major-step hooks and the next time events.

use super::eval::{
    check_finite, derivs, first_input, idle, log_row, make_cx, outputs_cont, outputs_major,
    outputs_stage, with_states, zcs,
};
use super::{Halt, Plan, RunStats};
use crate::block::{Event, ZcDirection};
use crate::compile::{CondGroup, Edge};
use crate::context::{Events, Scratch, Signals};
use crate::error::SimError;
use crate::model::{Model, Rate};
use crate::record::Recording;
use crate::solver;

/// The sign of a zero-crossing function's value: 1, −1 or 0.
#[inline]
pub(super) fn sgn(z: f64) -> i8 {
    if z > 0.0 {
        1
    } else if z < 0.0 {
        -1
    } else {
        0
    }
}

/// The sign kept for a zero-crossing function just handled crossing upwards ([`crossed`]: a value of
/// exactly 0 then counts as positive). Any positive sign counts as positive.
const JUST_ROSE: i8 = 2;
/// Likewise for a function just handled crossing downwards.
const JUST_FELL: i8 = -2;

/// Whether a zero-crossing function with last nonzero sign `base` has crossed, given its new value.
#[inline]
pub(super) fn crossed(base: i8, z: f64, dir: ZcDirection) -> Option<ZcDirection> {
    let s = sgn(z);
    // A value of exactly 0 stays on the side a crossing was just handled to (as FMI's z ≤ 0 domain
    // does), so an event that leaves it at 0 does not fire again and again.
    if (base == JUST_ROSE || base == JUST_FELL) && s == 0 {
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

/// The output grid's position and what a major time needs of the run's plan.
pub(super) struct Major<'a> {
    pub(super) m: &'a Model,
    pub(super) p: &'a Plan,
    /// The next grid point to log.
    pub(super) grid_i: usize,
    /// The model has no discrete rates, zero crossings or major-step hooks: a major time without a due
    /// time event only computes outputs, checks them and logs.
    pub(super) lean: bool,
    /// `grid_time(grid_i)`, kept so the step loop does not convert and multiply at every check.
    pub(super) grid_t: f64,
}

impl Major<'_> {
    fn grid_time(&self, i: usize) -> f64 {
        self.p.start + i as f64 * self.p.interval
    }

    /// Logs the grid point that falls on time `t`, if one does.
    #[inline(always)]
    pub(super) fn log_grid(&mut self, t: f64, snap: f64, y: &[f64], rec: &mut Recording) {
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
    pub(super) fn snap(&self, t1: f64) -> f64 {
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
    pub(super) fn log_inside(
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
            w.interpolate(p.method, th, h, x);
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

    pub(super) fn next_hit(&self, ev: &Events, r: usize) -> f64 {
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
                if idle(s, &sig.b) {
                    // A disabled block's time event passes unhandled; it is asked for its next one.
                    if let Some(i) = ti
                        && due
                    {
                        ev.te[i] = f64::INFINITY;
                        ev.te_handled[i] = true;
                    }
                    continue;
                }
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
                ev.handled[i] |= ev.fired[i].is_some();
                match ev.fired[i].take() {
                    Some(ZcDirection::Rising) => ev.sign[i] = JUST_ROSE,
                    Some(ZcDirection::Falling) => ev.sign[i] = JUST_FELL,
                    _ => {}
                }
            }
            outputs_major(m, sig, t, x, &ev.hits)?;
            if !m.conds.is_empty() {
                self.conditions(t, first, x, sig, ev, scr)?;
            }
        }
        Ok(())
    }

    /// The conditional groups at a major time `t`, after its outputs: each group's enable read from its
    /// control block's input (outermost group first, so a group inside a disabled one is disabled), the
    /// transitions applied (states reset on enabling where asked, outputs reset on disabling where asked),
    /// each trigger's edges detected (its rate hits when one fires while the group is enabled), and the
    /// outputs evaluated again after any change, until nothing changes.
    #[allow(clippy::too_many_arguments)]
    fn conditions(
        &mut self,
        t: f64,
        first: bool,
        x: &mut [f64],
        sig: &mut Signals,
        ev: &mut Events,
        scr: &mut Scratch,
    ) -> Result<(), Halt> {
        let m = self.m;
        for _round in 0..COND_ROUNDS {
            let mut changed = false;
            for (g, c) in m.conds.iter().enumerate() {
                let parent = c.parent.is_none_or(|p| sig.b.cond.active[p]);
                let own = c
                    .enable
                    .is_none_or(|b| first_input(m, b, sig).iter().any(|&v| v > 0.0));
                let now = own && parent;
                if now != sig.b.cond.active[g] {
                    changed = true;
                    sig.b.cond.active[g] = now;
                    sig.b.cond.running[g] = now && c.trigger.is_none();
                    if now && c.reset_states && !first {
                        reset_members(m, c, t, x, sig, scr)?;
                    }
                    if !now {
                        for (b, init, reset) in &c.outputs {
                            if *reset {
                                write_initial(m, *b, init, &mut sig.y);
                            }
                        }
                    }
                }
                if now && c.trigger.is_none() {
                    sig.b.cond.last[g] = t;
                }
                if let (Some((b, edge)), Some(r)) = (c.trigger, c.rate) {
                    let fired = triggered(m, b, edge, c.trig_at, sig);
                    if fired && now && !ev.hits[r] {
                        ev.hits[r] = true;
                        sig.b.cond.last[g] = t;
                        changed = true;
                    }
                }
            }
            if !changed {
                return Ok(());
            }
            outputs_major(m, sig, t, x, &ev.hits)?;
        }
        Ok(())
    }

    /// After handled crossings at `t`: each handled function's baseline sign is the one it has a moment
    /// later, `t + δ` along the derivative (δ four zero-crossing tolerances), as CVODE's root finding
    /// takes it after a restart. An event that reverses a function's motion (a bounce: the height, located
    /// a hair below zero, rises again at once) so does not count the way back through zero as a second
    /// event. Costs one derivative evaluation and one of the outputs, at events only.
    #[cold]
    #[inline(never)]
    fn settle(
        &mut self,
        t: f64,
        x: &[f64],
        sig: &mut Signals,
        ev: &mut Events,
        stats: &mut RunStats,
    ) -> Result<(), Halt> {
        let m = self.m;
        let delta = (4.0 * self.p.zc_tol).max(16.0 * f64::EPSILON * t.abs().max(1.0));
        let mut dx = std::mem::take(&mut ev.dx_after);
        let mut xa = std::mem::take(&mut ev.x_after);
        let r = (|| -> Result<(), Halt> {
            stats.rhs_evals += 1;
            derivs(m, sig, t, x, &mut dx)?;
            for i in 0..xa.len() {
                xa[i] = x[i] + delta * dx[i];
            }
            outputs_stage(m, sig, t + delta, &xa)?;
            zcs(m, sig, t + delta, &xa, &mut ev.z_right);
            for i in 0..m.n_zc {
                let s = sgn(ev.z_right[i]);
                if std::mem::take(&mut ev.handled[i]) && s != 0 {
                    ev.sign[i] = s;
                }
            }
            // The outputs at (t, x) again, for the checks and the log.
            outputs_major(m, sig, t, x, &ev.hits)
        })();
        ev.dx_after = dx;
        ev.x_after = xa;
        r
    }

    /// Everything that happens at a major time `t` with states `x`: sample hits, time and state events,
    /// logging, discrete updates, major-step hooks.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run(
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
        // Triggered groups hit when their trigger fires (`conditions`).
        ev.hits[m.rates.len()..].fill(false);
        outputs_major(m, sig, t, x, &ev.hits)?;
        if !m.conds.is_empty() {
            self.conditions(t, first, x, sig, ev, scr)?;
        }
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
            ev.z_start[i] = ev.z[i];
        }
        if ev.handled.iter().any(|&h| h) {
            self.settle(t, x, sig, ev, stats)?;
        }
        check_finite(m, t, x, sig)?;
        self.log_grid(t, snap, &sig.y, rec);
        // Discrete updates of the blocks that hit.
        for &b in &m.update_blocks {
            let s = &m.slots[b];
            let Rate::Discrete(r) = s.rate else { continue };
            if !ev.hits[r] || idle(s, &sig.b) {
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
            if idle(s, &sig.b) {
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

/// Rounds of [`Major::conditions`] at one major time: a group's enable may come from another group's
/// outputs, so a change can change another; a cycle of them stops here.
const COND_ROUNDS: usize = 8;

/// Whether the trigger signal at block `b`'s first input has an edge of kind `edge` since the last major
/// time, in any element (Simulink's rules: a rise from negative to zero or positive, or from zero to
/// positive unless that zero was reached by a rise; a fall likewise). Keeps the values for the next time.
fn triggered(m: &Model, b: usize, edge: Edge, at: usize, sig: &mut Signals) -> bool {
    let n = m.slots[b].input_widths.first().copied().unwrap_or(0);
    let mut fired = false;
    for i in 0..n {
        let now = first_input(m, b, sig)[i];
        let c = &mut sig.b.cond;
        let (prev, z) = (c.prev[at + i], &mut c.at_zero[at + i]);
        c.prev[at + i] = now;
        if prev.is_nan() {
            continue;
        }
        let rise = (prev < 0.0 && now >= 0.0) || (prev == 0.0 && now > 0.0 && *z != 1);
        let fall = (prev > 0.0 && now <= 0.0) || (prev == 0.0 && now < 0.0 && *z != -1);
        if now != 0.0 {
            *z = 0;
        } else if rise {
            *z = 1;
        } else if fall {
            *z = -1;
        }
        fired |= match edge {
            Edge::Rising => rise,
            Edge::Falling => fall,
            Edge::Either => rise || fall,
        };
    }
    fired
}

/// Sets every member of group `c` back to its initial states, as at the start of a run (on enabling a
/// group whose states reset).
fn reset_members(
    m: &Model,
    c: &CondGroup,
    t: f64,
    x: &mut [f64],
    sig: &mut Signals,
    scr: &mut Scratch,
) -> Result<(), Halt> {
    for &b in &c.members {
        let s = &m.slots[b];
        x[s.x.clone()].fill(0.0);
        sig.b.xd[s.xd.clone()].fill(0.0);
        sig.b.work[s.work.clone()].fill(0.0);
        sig.out_t[b] = f64::NAN;
        with_states(m, b, t, x, sig, scr, &mut |cx, st| {
            s.block.initialize(cx, st)
        })?;
    }
    Ok(())
}

/// Writes a group output's initial value (one value for every element, or one per element) into block
/// `b`'s outputs.
pub(super) fn write_initial(m: &Model, b: usize, init: &[f64], y: &mut [f64]) {
    let r = m.slots[b].y.clone();
    if init.len() == 1 {
        y[r].fill(init[0]);
    } else {
        y[r].copy_from_slice(init);
    }
}
