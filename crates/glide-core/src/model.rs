//! The compiled, immutable model: blocks with their resolved layout, execution order and logging plan.

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::block::{Block, Interface, Layout, ZcDirection};
use crate::error::SimError;
use crate::kernel::Kernels;
use crate::sample::SampleTime;

/// How a block is scheduled after compilation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Rate {
    Continuous,
    Discrete(usize),
    Constant,
}

/// One block in a compiled model with its offsets into the context's buffers. What the step loop reads
/// comes first (`repr(C)` keeps that order), the descriptive rest after.
#[derive(Debug)]
#[repr(C)]
pub(crate) struct Slot {
    /// The block's index in the model (its place in `Model::slots` and in the context's per-block tables).
    pub(crate) index: usize,
    pub(crate) block: Box<dyn Block>,
    /// The block's output and derivative kernels (ranges of `Model::kernels.ops`), if it has them.
    pub(crate) kout: Option<(u32, u32)>,
    pub(crate) kder: Option<(u32, u32)>,
    pub(crate) rate: Rate,
    /// The innermost conditional group the block is in ([`NO_COND`]: none).
    pub(crate) cond: u32,
    pub(crate) gather: Range<usize>,
    /// Where each input port is read from.
    pub(crate) pins: Box<[Pin]>,
    /// Range of each output port relative to the block's first output.
    pub(crate) out_ports: Box<[(usize, usize)]>,
    /// Per output port, whether a block evaluated at the solver's stages reads it.
    pub(crate) stage_ports: Box<[bool]>,
    /// Whether the outputs depend on the time (and parameters) alone: reused at a repeated time.
    pub(crate) time_only: bool,
    /// Whether a solver stage's evaluation computes every port read anywhere (`stage_ports` is
    /// `read_ports`), so a major time can reuse it.
    pub(crate) stage_full: bool,
    /// Per output port, whether any block reads it or it is logged: the others are never computed.
    pub(crate) read_ports: Box<[bool]>,
    /// Absolute range in the parameter buffer of each parameter.
    pub(crate) pars: Box<[(usize, usize)]>,
    pub(crate) y: Range<usize>,
    pub(crate) y_off: Range<usize>,
    pub(crate) p: Range<usize>,
    pub(crate) p_off: Range<usize>,
    pub(crate) x: Range<usize>,
    pub(crate) xd: Range<usize>,
    pub(crate) work: Range<usize>,
    pub(crate) zc: Range<usize>,
    pub(crate) name: String,
    pub(crate) iface: Interface,
    pub(crate) layout: Layout,
    pub(crate) input_widths: Vec<usize>,
    /// For a block that merges ([`Interface::merges`]), per input port the conditional group of the block
    /// feeding it ([`NO_COND`]: none); empty otherwise.
    pub(crate) in_conds: Box<[u32]>,
}

/// [`Slot::cond`] of a block outside every conditional group.
pub(crate) const NO_COND: u32 = u32::MAX;

/// One entry of an evaluation plan: a batch of kernel operations, or a block called through its methods.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Exec {
    Kernels(u32, u32),
    Block(usize),
}

/// Where an input port's values are: in place in the signal buffer (`direct`, fed by one contiguous source)
/// or gathered into the input buffer (assembled from several sources).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pin {
    pub direct: bool,
    pub a: usize,
    pub b: usize,
}

/// A contiguous copy from the signal buffer into a block's input buffer (part of a gathered input).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Gather {
    pub dst: usize,
    pub src: usize,
    pub len: usize,
}

static NEXT_ID: AtomicU64 = AtomicU64::new(1);

pub(crate) fn next_model_id() -> u64 {
    NEXT_ID.fetch_add(1, Ordering::Relaxed)
}

/// A compiled diagram. Immutable during runs and `Send + Sync`: many [`crate::Context`]s of one model can run
/// in parallel. Parameters have default values here; each context holds its own copy.
#[derive(Debug)]
pub struct Model {
    pub(crate) id: u64,
    /// The algebraic loops solved at every evaluation (empty unless the diagram opted in and has some).
    pub(crate) loops: Vec<AlgLoop>,
    pub(crate) slots: Vec<Slot>,
    pub(crate) offsets: Vec<usize>,
    /// The gathered inputs' copies, each block's range (`Slot::gather`) in block order.
    pub(crate) gathers: Vec<Gather>,
    pub(crate) order: Vec<usize>,
    /// Output evaluation order: `order`, or with a block repeated where port-level dependencies need it.
    pub(crate) eval_order: Vec<usize>,
    /// The continuous blocks in output order, with consecutive kernel blocks merged into one batch of operations.
    pub(crate) cont_plan: Vec<Exec>,
    /// The part of `cont_plan` the solver's stages evaluate: the blocks with continuous states or
    /// zero-crossing functions and the continuous blocks upstream of them (`compile::plans::stage_blocks`).
    pub(crate) stage_plan: Vec<Exec>,
    /// The blocks with continuous states, in order, likewise.
    pub(crate) deriv_plan: Vec<Exec>,
    /// The blocks of `stage_plan`, one by one in its order (a tangent pass calls each).
    pub(crate) stage_blocks: Vec<usize>,
    pub(crate) kernels: Kernels,
    pub(crate) const_order: Vec<usize>,
    pub(crate) rates: Vec<(f64, f64)>,
    /// Hit times in ticks of the fundamental sample time `(base, [(period_ticks, offset_ticks)])`, when the
    /// rates are commensurate: coincident hits of different rates then share one exact time.
    pub(crate) ticks: Option<(f64, Vec<(u64, u64)>)>,
    pub(crate) update_blocks: Vec<usize>,
    pub(crate) with_zc: Vec<usize>,
    pub(crate) with_te: Vec<usize>,
    pub(crate) with_work: Vec<usize>,
    pub(crate) n_x: usize,
    pub(crate) n_xd: usize,
    pub(crate) n_y: usize,
    pub(crate) n_u: usize,
    pub(crate) n_work: usize,
    pub(crate) n_zc: usize,
    pub(crate) max_local: usize,
    pub(crate) params: Vec<f64>,
    pub(crate) zc_dirs: Vec<ZcDirection>,
    pub(crate) log_names: Vec<String>,
    pub(crate) log_src: Vec<usize>,
    pub(crate) log_groups: Vec<(String, Option<usize>, Range<usize>)>,
    /// Sinks logged at their own interval: each its own table.
    pub(crate) log_own: Vec<OwnLog>,
    /// The conditional groups (enabled and triggered subsystems), outermost first.
    pub(crate) conds: Vec<crate::compile::CondGroup>,
    /// The sample-hit flags: one per periodic rate (`rates`), then one per triggered group.
    pub(crate) n_hits: usize,
    /// The trigger signals' total width (their previous values' places in the context).
    pub(crate) trig_width: usize,
}

/// An algebraic loop solved at every evaluation: the `Tear` blocks standing in for its torn connections
/// (their outputs are the guesses), the loop's other blocks in execution order, and the guesses' width.
#[derive(Clone, Debug)]
pub(crate) struct AlgLoop {
    pub tears: Vec<usize>,
    pub blocks: Vec<usize>,
    pub width: usize,
    /// The loop's block names, for errors.
    pub names: String,
}

/// The plan of one sink logged at its own interval ([`crate::Interface::logging_every`]).
#[derive(Clone, Debug)]
pub(crate) struct OwnLog {
    pub(crate) label: String,
    pub(crate) block: usize,
    pub(crate) names: Vec<String>,
    /// The logged values' places in the signal buffer.
    pub(crate) src: Vec<usize>,
    pub(crate) interval: f64,
}

/// A parameter located in a model: where its values live in a context.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamRef {
    /// Index of the block.
    pub block: usize,
    /// Index of the parameter within the block.
    pub index: usize,
    pub(crate) range: (usize, usize),
}

/// A read-only description of one compiled block.
#[derive(Debug, Clone, Copy)]
pub struct BlockInfo<'a> {
    /// Block name.
    pub name: &'a str,
    /// Declared interface.
    pub interface: &'a Interface,
    /// Resolved layout.
    pub layout: &'a Layout,
    /// Widths of the inputs.
    pub input_widths: &'a [usize],
    /// Resolved sample time.
    pub sample_time: SampleTime,
}

impl Model {
    /// Records the loops the compiler tore, their blocks put in execution order.
    pub(crate) fn set_loops(&mut self, torn: Vec<crate::compile::TornLoop>) {
        self.loops = torn
            .into_iter()
            .map(|l| {
                let blocks: Vec<usize> = self
                    .order
                    .iter()
                    .copied()
                    .filter(|b| l.blocks.contains(b))
                    .collect();
                let width = l.tears.iter().map(|&t| self.slots[t].y.len()).sum();
                let names = blocks
                    .iter()
                    .map(|&b| self.slots[b].name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ");
                AlgLoop {
                    tears: l.tears,
                    blocks,
                    width,
                    names,
                }
            })
            .collect();
    }

    /// The widest solved loop's guesses (the size of the loop solver's buffers).
    pub(crate) fn loop_width(&self) -> usize {
        self.loops.iter().map(|l| l.width).max().unwrap_or(0)
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether the model has no blocks.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Names of the blocks whose outputs or state derivatives run as inline kernels (see
    /// [`crate::kernel`]), in model order.
    pub fn inline_kernel_blocks(&self) -> Vec<&str> {
        self.slots
            .iter()
            .filter(|s| s.kout.is_some() || s.kder.is_some())
            .map(|s| s.name.as_str())
            .collect()
    }

    /// Whether the model has no discrete rates, zero crossings or major-step hooks: a major time without a
    /// due time event then only computes the continuous outputs, checks them and logs.
    pub(crate) fn is_lean(&self) -> bool {
        self.rates.is_empty()
            && self.conds.is_empty()
            && self.n_zc == 0
            && self.with_work.is_empty()
            && self.update_blocks.is_empty()
    }

    /// The operation ranges of the continuous outputs and of the derivatives when each pass is one inline
    /// batch (or empty).
    pub(crate) fn inline_passes(&self) -> Option<((u32, u32), (u32, u32))> {
        fn batch(plan: &[Exec]) -> Option<(u32, u32)> {
            match *plan {
                [] => Some((0, 0)),
                [Exec::Kernels(a, e)] => Some((a, e)),
                _ => None,
            }
        }
        Some((batch(&self.cont_plan)?, batch(&self.deriv_plan)?))
    }

    /// Whether fixed-step runs of this model take the engine's inline step loop: the model is lean (no
    /// discrete rates, zero crossings or major-step hooks) and every continuous output and derivative runs
    /// as an inline kernel, so a step calls no block. Its results are bitwise those of the general loop.
    pub fn inline_step_loop(&self) -> bool {
        self.is_lean() && self.inline_passes().is_some()
    }

    /// Index of a block by name.
    pub fn block_index(&self, name: &str) -> Option<usize> {
        self.slots.iter().position(|s| s.name == name)
    }

    /// Every block's output files (`Block::output_files`): `(block name, file name)`, blocks in order.
    pub fn output_files(&self) -> Vec<(&str, String)> {
        self.slots
            .iter()
            .flat_map(|s| {
                s.block
                    .output_files(&s.name)
                    .into_iter()
                    .map(move |f| (s.name.as_str(), f))
            })
            .collect()
    }

    /// Description of block `i`.
    pub fn block(&self, i: usize) -> BlockInfo<'_> {
        let s = &self.slots[i];
        BlockInfo {
            name: &s.name,
            interface: &s.iface,
            layout: &s.layout,
            input_widths: &s.input_widths,
            sample_time: self.sample_time(i),
        }
    }

    /// The block object itself (e.g. to call [`Block::save`]).
    pub fn block_impl(&self, i: usize) -> &dyn Block {
        self.slots[i].block.as_ref()
    }

    /// Resolved sample time of block `i`.
    pub fn sample_time(&self, i: usize) -> SampleTime {
        match self.slots[i].rate {
            Rate::Continuous => SampleTime::Continuous,
            Rate::Constant => SampleTime::Constant,
            Rate::Discrete(r) if r >= self.rates.len() => SampleTime::Triggered,
            Rate::Discrete(r) => SampleTime::Discrete {
                period: self.rates[r].0,
                offset: self.rates[r].1,
            },
        }
    }

    /// Block indices in execution (sorted) order.
    pub fn execution_order(&self) -> &[usize] {
        &self.order
    }

    /// Time of hit `k` of rate `r`: `offset + k * period`, computed in ticks of the fundamental sample time
    /// when the rates are commensurate.
    pub fn hit_time(&self, r: usize, k: u64) -> f64 {
        match &self.ticks {
            Some((base, t)) => (t[r].1 + k * t[r].0) as f64 * base,
            None => self.rates[r].1 + k as f64 * self.rates[r].0,
        }
    }

    /// The fundamental sample time, if the discrete rates are commensurate.
    pub fn base_tick(&self) -> Option<f64> {
        self.ticks.as_ref().map(|t| t.0)
    }

    /// Distinct discrete rates `(period, offset)`.
    pub fn rates(&self) -> &[(f64, f64)] {
        &self.rates
    }

    /// Total continuous-state width.
    pub fn n_continuous_states(&self) -> usize {
        self.n_x
    }

    /// Total discrete-state width.
    pub fn n_discrete_states(&self) -> usize {
        self.n_xd
    }

    /// Names of the logged columns, in recording order.
    pub fn logged_names(&self) -> &[String] {
        &self.log_names
    }

    /// Finds a parameter by `block.param`.
    pub fn param_ref(&self, name: &str) -> Result<ParamRef, SimError> {
        let err = |m: String| SimError::Param {
            name: name.to_string(),
            message: m,
        };
        let (b, p) = name
            .rsplit_once('.')
            .ok_or_else(|| err("expected `block.param`".into()))?;
        let bi = self
            .block_index(b)
            .ok_or_else(|| err(format!("no block `{b}`")))?;
        let s = &self.slots[bi];
        let pi = s
            .iface
            .params
            .iter()
            .position(|d| d.name == p)
            .ok_or_else(|| {
                let known: Vec<&str> = s.iface.params.iter().map(|d| d.name.as_str()).collect();
                err(format!(
                    "block `{b}` has no tunable parameter `{p}`; tunable: {}",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ))
            })?;
        let offs = &self.offsets[s.p_off.clone()];
        Ok(ParamRef {
            block: bi,
            index: pi,
            range: (s.p.start + offs[pi], s.p.start + offs[pi + 1]),
        })
    }

    /// Default value of a parameter.
    pub fn param(&self, name: &str) -> Result<&[f64], SimError> {
        let r = self.param_ref(name)?;
        Ok(&self.params[r.range.0..r.range.1])
    }

    /// Names of every tunable parameter, `block.param`.
    pub fn param_names(&self) -> Vec<String> {
        self.slots
            .iter()
            .flat_map(|s| {
                s.iface
                    .params
                    .iter()
                    .map(move |p| format!("{}.{}", s.name, p.name))
            })
            .collect()
    }

    pub(crate) fn check_param(
        &self,
        r: ParamRef,
        name: &str,
        value: &[f64],
    ) -> Result<(), SimError> {
        let want = r.range.1 - r.range.0;
        if value.len() != want {
            return Err(SimError::Param {
                name: name.to_string(),
                message: format!("expected {want} value(s), got {}", value.len()),
            });
        }
        let check = self.slots[r.block].iface.params[r.index].check;
        value
            .iter()
            .try_for_each(|&x| check.verify(x))
            .map_err(|m| SimError::Param {
                name: name.to_string(),
                message: m,
            })
    }

    /// Sets a parameter's default value (before any run), checked as its declaration says.
    pub fn set_param(&mut self, name: &str, value: &[f64]) -> Result<(), SimError> {
        let r = self.param_ref(name)?;
        self.check_param(r, name, value)?;
        self.params[r.range.0..r.range.1].copy_from_slice(value);
        Ok(())
    }

    /// Which block owns continuous-state element `i`, and the element's name.
    pub(crate) fn state_name(&self, i: usize) -> (String, String) {
        for s in &self.slots {
            if s.x.contains(&i) {
                let mut k = i - s.x.start;
                for v in &s.layout.continuous {
                    if k < v.width {
                        return (s.name.clone(), format!("{}[{k}]", v.name));
                    }
                    k -= v.width;
                }
            }
        }
        ("?".into(), format!("x[{i}]"))
    }

    /// Which block owns output element `i` of the signal buffer, and the element's name.
    pub(crate) fn output_name(&self, i: usize) -> (usize, String) {
        for (bi, s) in self.slots.iter().enumerate() {
            if s.y.contains(&i) {
                let k = i - s.y.start;
                let offs = &self.offsets[s.y_off.clone()];
                for (pi, port) in s.iface.outputs.iter().enumerate() {
                    if k < offs[pi + 1] {
                        return (bi, format!("{}[{}]", port.name, k - offs[pi]));
                    }
                }
            }
        }
        (0, format!("y[{i}]"))
    }
}
