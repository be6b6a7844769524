//! What the step loop runs: the blocks' inline kernels compiled to operations, which ports are read at the
//! solver's stages and at all, and the evaluation plans (batches of inline operations and block calls) of
//! the compiled [`Model`].

use super::layout::{Buffers, LogPlan};
use super::rates::base_tick;
use crate::kernel::{self, Affine, KernelBuilder, Kernels, Literals};
use crate::model::{Exec, Gather, Model, Rate, Slot, next_model_id};

/// Compiles each block's inline kernel into operations (a block whose kernel is incomplete or out of
/// range stays called); returns them and the number of hidden signal slots their intermediate values
/// take after the blocks' outputs. Literal coefficients are appended to the parameters.
pub(super) fn compile_kernels(buf: &mut Buffers, skip: &[bool]) -> (Kernels, usize) {
    let mut kernels = Kernels::default();
    let mut n_scratch = 0;
    let mut lits = Literals::default();
    let (ny, np) = (buf.n_y, buf.params.len());
    for s in &mut buf.slots {
        // A conditionally executed block is called, so the engine can skip it.
        if skip[s.index] {
            continue;
        }
        let mut kb = KernelBuilder {
            pins: &s.pins,
            gathers: &buf.gathers[s.gather.clone()],
            input_widths: &s.input_widths,
            out_ports: &s.out_ports,
            pars: &s.pars,
            x: (s.x.start, s.x.end),
            xd: (s.xd.start, s.xd.end),
            work: (s.work.start, s.work.end),
            outs: vec![None; s.y.len()],
            ders: vec![None; s.x.len()],
            valid: true,
            nothing: false,
            scratch_base: ny + n_scratch,
            scratch: Vec::new(),
        };
        s.block.kernel(&mut kb);
        // An index out of range (a bug in the block's kernel) drops the kernel: the block is called.
        let (valid, nothing, outs, ders) = (kb.valid, kb.nothing, kb.outs, kb.ders);
        let scratch: Vec<Option<Affine>> = kb.scratch.into_iter().map(Some).collect();
        if !valid {
            continue;
        }
        if nothing {
            // An empty batch: nothing to call.
            let n = kernels.ops.len() as u32;
            s.kout = Some((n, n));
            continue;
        }
        if !scratch.is_empty() {
            // Intermediate values, then every output, in one range; the derivatives may read the
            // intermediate values only because the outputs kernel runs (it always does, first).
            if outs.iter().any(Option::is_none) {
                continue;
            }
            let (op0, term0) = (kernels.ops.len(), kernels.terms.len());
            let base = ny + n_scratch;
            let Some((a, _)) = kernels.push(&scratch, base, &mut lits, np) else {
                continue;
            };
            let Some((_, e)) = kernels.push(&outs, s.y.start, &mut lits, np) else {
                kernels.ops.truncate(op0);
                kernels.terms.truncate(term0);
                continue;
            };
            s.kout = Some((a, e));
            n_scratch += scratch.len();
            if ders.iter().any(Option::is_some) {
                s.kder = kernels.push(&ders, s.x.start, &mut lits, np);
            }
            continue;
        }
        if outs.iter().any(Option::is_some) {
            s.kout = kernels.push(&outs, s.y.start, &mut lits, np);
        }
        if ders.iter().any(Option::is_some) {
            s.kder = kernels.push(&ders, s.x.start, &mut lits, np);
        }
    }
    buf.params.extend_from_slice(&lits.values);
    (kernels, n_scratch)
}

/// Marks, per block and output port, whether a block evaluated at the solver's stages reads it and
/// whether anything reads it at all (a block or the recording); returns which blocks the stages evaluate.
pub(super) fn mark_read_ports(buf: &mut Buffers, log: &LogPlan, loops: &[usize]) -> Vec<bool> {
    let (need, read) = stage_blocks(&buf.slots, &buf.gathers, loops);
    let logged: Vec<usize> = log
        .src
        .iter()
        .chain(log.own.iter().flat_map(|o| &o.src))
        .copied()
        .collect();
    let read_any = read_signals(&buf.slots, &buf.gathers, &logged);
    for s in &mut buf.slots {
        let base = s.y.start;
        let ports = |read: &[bool]| {
            s.out_ports
                .iter()
                .map(|&(a, e)| read[base + a..base + e].iter().any(|&r| r))
                .collect()
        };
        s.stage_ports = ports(&read);
        s.read_ports = ports(&read_any);
        s.stage_full = s.stage_ports == s.read_ports;
    }
    need
}

/// The compiled model: the evaluation plans of each pass (major outputs, stages, derivatives), the block
/// lists of the other callbacks, the discrete rates' ticks, and everything laid out before.
pub(super) fn assemble(
    buf: Buffers,
    mut kernels: Kernels,
    n_scratch: usize,
    log: LogPlan,
    (eval, order): (Vec<usize>, Vec<usize>),
    rates: Vec<(f64, f64)>,
    stage_needed: &[bool],
) -> Model {
    let slots = &buf.slots;
    let by_order = |f: &dyn Fn(&Slot) -> bool| -> Vec<usize> {
        order.iter().copied().filter(|&b| f(&slots[b])).collect()
    };
    let by_eval = |f: &dyn Fn(&Slot) -> bool| -> Vec<usize> {
        eval.iter().copied().filter(|&b| f(&slots[b])).collect()
    };
    let cont_order = by_eval(&|s| s.rate == Rate::Continuous);
    let stage_order: Vec<usize> = cont_order
        .iter()
        .copied()
        .filter(|&b| stage_needed[b])
        .collect();
    let const_order = by_eval(&|s| s.rate == Rate::Constant);
    let update_blocks = by_order(&|s| matches!(s.rate, Rate::Discrete(_)) && !s.xd.is_empty());
    let with_x = by_order(&|s| !s.x.is_empty());
    let with_zc = by_order(&|s| !s.zc.is_empty());
    let with_te = by_order(&|s| s.iface.time_events);
    let with_work = by_order(&|s| s.iface.major_steps);
    let ticks = base_tick(&rates).map(|b| {
        (
            b,
            rates
                .iter()
                .map(|&(p, o)| ((p / b).round() as u64, (o / b).round() as u64))
                .collect(),
        )
    });
    let cont_plan = plan(&mut kernels, slots, &cont_order, &|s| s.kout);
    let stage_plan = plan(&mut kernels, slots, &stage_order, &|s| s.kout);
    for e in cont_plan.iter().chain(&stage_plan) {
        if let Exec::Kernels(a, e) = *e {
            kernel::chain(&mut kernels.ops[a as usize..e as usize]);
        }
    }
    let deriv_plan = plan(&mut kernels, slots, &with_x, &|s| s.kder);
    Model {
        id: next_model_id(),
        loops: Vec::new(),
        kernels,
        cont_plan,
        stage_plan,
        deriv_plan,
        stage_blocks: stage_order,
        ticks,
        slots: buf.slots,
        offsets: buf.offsets,
        gathers: buf.gathers,
        order,
        eval_order: eval,
        const_order,
        rates,
        update_blocks,
        with_zc,
        with_te,
        with_work,
        n_x: buf.n_x,
        n_xd: buf.n_xd,
        n_y: buf.n_y + n_scratch,
        n_u: buf.n_u,
        n_work: buf.n_work,
        n_zc: buf.n_zc,
        max_local: buf.max_local,
        params: buf.params,
        zc_dirs: buf.zc_dirs,
        log_names: log.names,
        log_src: log.src,
        log_groups: log.groups,
        log_own: log.own,
        conds: Vec::new(),
        n_hits: 0,
        trig_width: 0,
    }
}

/// An evaluation plan over `list`: each block's kernel operations (`pick`) copied into one contiguous run
/// per batch of consecutive inline blocks (blocks' own ranges follow slot order, plans follow evaluation
/// order), and a call for every other block.
fn plan(
    kernels: &mut Kernels,
    slots: &[Slot],
    list: &[usize],
    pick: &dyn Fn(&Slot) -> Option<(u32, u32)>,
) -> Vec<Exec> {
    let mut v: Vec<Exec> = Vec::new();
    for &b in list {
        let Some((a, e)) = pick(&slots[b]) else {
            v.push(Exec::Block(b));
            continue;
        };
        let start = kernels.ops.len() as u32;
        kernels.ops.extend_from_within(a as usize..e as usize);
        let end = kernels.ops.len() as u32;
        match v.last_mut() {
            Some(Exec::Kernels(_, last)) if *last == start => *last = end,
            _ => v.push(Exec::Kernels(start, end)),
        }
    }
    v
}

/// Which blocks a solver stage must evaluate, and which signal values they read: the continuous blocks with
/// continuous states or zero-crossing functions, and every continuous block whose outputs reach them
/// (through any chain of continuous blocks). The others, sinks and the branches that feed only sinks or
/// discrete blocks, are read at major times only (discrete blocks sample there, and logging and the dense
/// output evaluate everything), so the stages skip them, as Simulink skips them in minor time steps. Their
/// outputs are recomputed at every major time.
fn stage_blocks(slots: &[Slot], gathers: &[Gather], loops: &[usize]) -> (Vec<bool>, Vec<bool>) {
    // The block writing each signal value.
    let n_sig = slots.iter().map(|s| s.y.end).max().unwrap_or(0);
    let mut owner = vec![usize::MAX; n_sig];
    for (b, s) in slots.iter().enumerate() {
        owner[s.y.clone()].fill(b);
    }
    let mut need = vec![false; slots.len()];
    let mut read = vec![false; n_sig];
    let mut stack: Vec<usize> = (0..slots.len())
        .filter(|&b| {
            let s = &slots[b];
            s.rate == Rate::Continuous && !(s.x.is_empty() && s.zc.is_empty())
        })
        // A solved loop is solved at the stages too: its blocks and what feeds them.
        .chain(loops.iter().copied())
        .collect();
    for &b in &stack {
        need[b] = true;
    }
    while let Some(b) = stack.pop() {
        // Every input, direct or gathered (a block's derivatives may read any of them).
        for i in input_signals(&slots[b], gathers) {
            let Some(&src) = owner.get(i) else { continue };
            read[i] = true;
            if src != usize::MAX && !need[src] && slots[src].rate == Rate::Continuous {
                need[src] = true;
                stack.push(src);
            }
        }
    }
    (need, read)
}

/// The signal values block `s` reads: its direct inputs in place and its gathered ones.
fn input_signals<'a>(s: &'a Slot, gathers: &'a [Gather]) -> impl Iterator<Item = usize> + 'a {
    let direct = s.pins.iter().filter(|p| p.direct).map(|p| p.a..p.b);
    let gathered = gathers[s.gather.clone()]
        .iter()
        .map(|c| c.src..c.src + c.len);
    direct.chain(gathered).flatten()
}

/// Which signal values any block reads (an input, direct or gathered, of a block of any rate) or the
/// recording logs. An output port with none of its values read is not computed, at any time: as Drake
/// evaluates an output port only when something asks for it.
fn read_signals(slots: &[Slot], gathers: &[Gather], logged: &[usize]) -> Vec<bool> {
    let n_sig = slots.iter().map(|s| s.y.end).max().unwrap_or(0);
    let mut read = vec![false; n_sig];
    for s in slots {
        for i in input_signals(s, gathers) {
            if let Some(r) = read.get_mut(i) {
                *r = true;
            }
        }
    }
    for &i in logged {
        if let Some(r) = read.get_mut(i) {
            *r = true;
        }
    }
    read
}
