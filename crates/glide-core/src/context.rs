//! The per-run context: time, states, signal buffers, parameters, solver buffers and the recording.

use std::any::Any;
use std::cell::RefCell;

use crate::block::ZcDirection;
use crate::error::SimError;
use crate::model::Model;
use crate::record::{OwnTable, Recording};
use crate::solver::Work;

/// Signal-side buffers: block outputs `y` (written by `outputs`) apart from what blocks read through `Cx`.
#[derive(Debug)]
pub(crate) struct Signals {
    pub y: Vec<f64>,
    pub b: Bufs,
    /// Per block, the time its outputs were last computed at, for blocks whose outputs depend on the time
    /// alone (NaN: none to reuse), and whether that evaluation computed every port read anywhere (not
    /// only those a solver stage needs).
    pub out_t: Vec<f64>,
    pub out_full: Vec<bool>,
    /// The algebraic-loop solver's guesses, residuals, Jacobian and pivots, sized for the widest loop.
    pub loops: LoopBufs,
    /// The output and gathered-input directions of a tangent pass (`sim::eval::tangents`).
    pub tan: TangentBufs,
}

/// Buffers of a tangent pass: a direction for every signal value and every gathered input.
#[derive(Debug, Clone, Default)]
pub(crate) struct TangentBufs {
    pub y: Vec<f64>,
    pub u: Vec<f64>,
}

/// Buffers of the algebraic-loop solver (`sim::eval::solve_loops`).
#[derive(Debug, Clone, Default)]
pub(crate) struct LoopBufs {
    pub z: Vec<f64>,
    pub r: Vec<f64>,
    pub r1: Vec<f64>,
    pub jac: Vec<f64>,
    pub piv: Vec<usize>,
    /// A trial point, the step, and the matrix factored for it (`jac`'s copy, or `JᵀJ + μI`).
    pub zt: Vec<f64>,
    pub dz: Vec<f64>,
    pub a: Vec<f64>,
}

impl LoopBufs {
    /// Buffers for loops of up to `n` guesses.
    pub fn new(n: usize) -> Self {
        LoopBufs {
            z: vec![0.0; n],
            r: vec![0.0; n],
            r1: vec![0.0; n],
            jac: vec![0.0; n * n],
            piv: vec![0; n],
            zt: vec![0.0; n],
            dz: vec![0.0; n],
            a: vec![0.0; n * n],
        }
    }
}

impl Signals {
    /// Forgets the outputs kept for reuse, at the start of every run (parameters change only between
    /// runs, so nothing else can make them stale).
    pub fn forget_outputs(&mut self) {
        self.out_t.fill(f64::NAN);
    }
}

/// One block's per-run state of its own type ([`crate::Block::new_run_state`]).
pub(crate) type RunState = RefCell<Box<dyn Any + Send>>;

/// The buffers a block reads through its context: gathered inputs, discrete states, work, parameters,
/// and per block its per-run state of its own type, if it has one.
#[derive(Debug)]
pub(crate) struct Bufs {
    pub u: Vec<f64>,
    pub xd: Vec<f64>,
    pub work: Vec<f64>,
    pub p: Vec<f64>,
    pub run: Vec<Option<RunState>>,
    /// The conditional groups' state in this run.
    pub cond: CondRun,
    /// The run's stop time (set when it starts).
    pub stop_time: f64,
}

/// The conditional groups' state during a run (`sim::major::Major::conditions`).
#[derive(Debug, Clone, Default)]
pub(crate) struct CondRun {
    /// Per group, whether it executes now: its enable is positive (or it has none) and its parent's
    /// group is active. Fixed between major times.
    pub active: Vec<bool>,
    /// Per group, `active` for a group without a trigger (one that runs at every step while enabled).
    pub running: Vec<bool>,
    /// Per group, the last major time it ran (−∞: never).
    pub last: Vec<f64>,
    /// Per trigger element, its value at the last major time (NaN: none yet).
    pub prev: Vec<f64>,
    /// Per trigger element, +1 (−1) if it reached zero by a rise (fall) that counted, else 0.
    pub at_zero: Vec<i8>,
}

impl CondRun {
    /// State for `model`'s groups.
    pub fn new(model: &Model) -> Self {
        let n = model.conds.len();
        CondRun {
            active: vec![false; n],
            running: vec![false; n],
            last: vec![f64::NEG_INFINITY; n],
            prev: vec![f64::NAN; model.trig_width],
            at_zero: vec![0; model.trig_width],
        }
    }

    /// Back to the start of a run: nothing active, nothing run, no trigger value seen.
    pub fn reset(&mut self) {
        self.active.fill(false);
        self.running.fill(false);
        self.last.fill(f64::NEG_INFINITY);
        self.prev.fill(f64::NAN);
        self.at_zero.fill(0);
    }
}

/// Event bookkeeping.
#[derive(Debug, Clone)]
pub(crate) struct Events {
    /// Zero-crossing function values, as last evaluated.
    pub z: Vec<f64>,
    /// Their values at the last major time (the start of the step being taken).
    pub z_start: Vec<f64>,
    /// Each function's last nonzero sign (±2 just after a crossing to that side was handled).
    pub sign: Vec<i8>,
    /// While a crossing is located: the values and last nonzero signs at the bracket's left end, and the
    /// values at its right end.
    pub z_left: Vec<f64>,
    pub z_right: Vec<f64>,
    pub sign_left: Vec<i8>,
    /// The direction each function crossed in at this major time, if it did.
    pub fired: Vec<Option<ZcDirection>>,
    /// Each time-event block's next event time (∞: none).
    pub te: Vec<f64>,
    /// Time-event blocks whose event was just handled: asked for their next event at the end of the major
    /// time.
    pub te_handled: Vec<bool>,
    pub hits: Vec<bool>,
    pub next_k: Vec<u64>,
    /// The functions whose crossing was handled at this major time.
    pub handled: Vec<bool>,
    /// A state and its derivative a moment after an event (`sim::major::Major::settle`).
    pub x_after: Vec<f64>,
    pub dx_after: Vec<f64>,
}

/// Copies of one block's states handed to `initialize`, `update`, `event` and `major_step`.
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    pub x: Vec<f64>,
    pub xd: Vec<f64>,
    pub work: Vec<f64>,
}

/// Everything that changes during a run of a [`Model`]: time, states, signals, parameters, solver buffers,
/// the recording, and the blocks' per-run states of their own types ([`crate::Block::new_run_state`]).
/// Create one per concurrent run; reuse it for consecutive runs (buffers are kept, so repeated runs do not
/// allocate). It is `Send`: a context may move to another thread between runs.
#[derive(Debug)]
pub struct Context {
    pub(crate) model_id: u64,
    pub(crate) t: f64,
    pub(crate) x: Vec<f64>,
    pub(crate) sig: Signals,
    pub(crate) w: Work,
    pub(crate) ev: Events,
    pub(crate) scr: Scratch,
    pub(crate) rec: Recording,
}

impl Context {
    /// A fresh context for `model`, with the model's parameter values.
    pub fn new(model: &Model) -> Self {
        let n_te = model.with_te.len();
        let nr = model.rates.len();
        let nz = model.n_zc;
        Context {
            model_id: model.id,
            t: 0.0,
            x: vec![0.0; model.n_x],
            sig: Signals {
                y: vec![0.0; model.n_y],
                b: Bufs {
                    u: vec![0.0; model.n_u],
                    xd: vec![0.0; model.n_xd],
                    work: vec![0.0; model.n_work],
                    p: model.params.clone(),
                    run: model
                        .slots
                        .iter()
                        .map(|s| s.block.new_run_state().map(RefCell::new))
                        .collect(),
                    cond: CondRun::new(model),
                    stop_time: f64::INFINITY,
                },
                out_t: vec![f64::NAN; model.slots.len()],
                out_full: vec![false; model.slots.len()],
                loops: LoopBufs::new(model.loop_width()),
                tan: TangentBufs {
                    y: vec![0.0; model.n_y],
                    u: vec![0.0; model.n_u],
                },
            },
            w: Work::new(model.n_x),
            ev: Events {
                z: vec![0.0; nz],
                z_start: vec![0.0; nz],
                sign: vec![0; nz],
                z_left: vec![0.0; nz],
                z_right: vec![0.0; nz],
                sign_left: vec![0; nz],
                fired: vec![None; nz],
                handled: vec![false; nz],
                x_after: vec![0.0; model.n_x],
                dx_after: vec![0.0; model.n_x],
                te: vec![f64::INFINITY; n_te],
                te_handled: vec![false; n_te],
                hits: vec![false; model.n_hits],
                next_k: vec![0; nr],
            },
            scr: Scratch {
                x: vec![0.0; model.max_local],
                xd: vec![0.0; model.max_local],
                work: vec![0.0; model.max_local],
            },
            rec: Recording {
                names: model.log_names.clone(),
                groups: model.log_groups.clone(),
                time: Vec::new(),
                data: Vec::new(),
                own: model
                    .log_own
                    .iter()
                    .map(|o| OwnTable::new(o.label.clone(), Some(o.block), o.names.clone()))
                    .collect(),
            },
        }
    }

    /// Sets a parameter for this run only (the model is unchanged), with the block's validation.
    pub fn set_param(&mut self, model: &Model, name: &str, value: &[f64]) -> Result<(), SimError> {
        self.check_model(model)?;
        let r = model.param_ref(name)?;
        model.check_param(r, name, value)?;
        self.sig.b.p[r.range.0..r.range.1].copy_from_slice(value);
        Ok(())
    }

    /// This context's value of a parameter.
    pub fn param(&self, model: &Model, name: &str) -> Result<&[f64], SimError> {
        self.check_model(model)?;
        let r = model.param_ref(name)?;
        Ok(&self.sig.b.p[r.range.0..r.range.1])
    }

    /// Resets every parameter to the model's values.
    pub fn reset_params(&mut self, model: &Model) {
        self.sig.b.p.copy_from_slice(&model.params);
    }

    pub(crate) fn check_model(&self, model: &Model) -> Result<(), SimError> {
        if self.model_id != model.id {
            return Err(SimError::Options(
                "this context was created for a different model".into(),
            ));
        }
        Ok(())
    }

    /// Time reached by the last run.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Continuous states at the end of the last run.
    pub fn continuous_states(&self) -> &[f64] {
        &self.x
    }

    /// Discrete states at the end of the last run.
    pub fn discrete_states(&self) -> &[f64] {
        &self.sig.b.xd
    }

    /// The value of an output at the end of the last run, by `block.port`; `None` for an unknown block or
    /// port, and for a port that no block reads and the recording does not log (it is not computed; log
    /// it to read it).
    pub fn output(&self, model: &Model, block: &str, port: &str) -> Option<&[f64]> {
        let b = model.block_index(block)?;
        let s = &model.slots[b];
        let p = s.iface.outputs.iter().position(|d| d.name == port)?;
        if !s.read_ports.get(p).copied().unwrap_or(true) {
            return None;
        }
        let offs = &model.offsets[s.y_off.clone()];
        Some(&self.sig.y[s.y.start + offs[p]..s.y.start + offs[p + 1]])
    }

    /// Every block's notes about the last run (see [`crate::Block::notes`]), with the block's name.
    pub fn notes(&self, model: &Model) -> Vec<(String, crate::BlockNote)> {
        let mut out = Vec::new();
        for s in &model.slots {
            for n in s.block.notes(&self.sig.b.work[s.work.clone()]) {
                out.push((s.name.clone(), n));
            }
        }
        out
    }

    /// Every block's metrics of the last run (see [`crate::Block::metrics`]), with the block's name.
    pub fn metrics(&self, model: &Model) -> Vec<(String, String, crate::Metric)> {
        let mut out = Vec::new();
        for s in &model.slots {
            for (n, m) in s.block.metrics(&self.sig.b.work[s.work.clone()]) {
                out.push((s.name.clone(), n, m));
            }
        }
        out
    }

    /// Signals logged by the last run.
    pub fn recording(&self) -> &Recording {
        &self.rec
    }

    /// Takes the recording out of the context (the next run allocates a new one).
    pub fn take_recording(&mut self) -> Recording {
        let names = self.rec.names.clone();
        let groups = self.rec.groups.clone();
        let own = self.rec.own.iter().map(OwnTable::emptied).collect();
        std::mem::replace(
            &mut self.rec,
            Recording {
                names,
                groups,
                time: Vec::new(),
                data: Vec::new(),
                own,
            },
        )
    }
}
