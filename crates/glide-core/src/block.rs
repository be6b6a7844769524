//! The FMI-style block interface: what a block declares (ports, parameters, states, sample time, feedthrough)
//! and the callbacks the engine calls to compute (outputs, derivatives, updates, zero crossings, events).

use std::any::Any;
use std::cell::RefMut;
use std::fmt;
use std::path::{Path, PathBuf};

use crate::context::Bufs;
use crate::kernel::KernelBuilder;
use crate::model::{Pin, Slot};
use crate::params::Check;
use crate::record::BlockLog;
use crate::sample::SampleTime;

/// The width of a port or variable: known now, or taken from what the block is connected to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// Exactly this many elements.
    Fixed(usize),
    /// Resolved at compile time by propagation (see [`Block::configure`]).
    Inherited,
}

/// One input or output port.
#[derive(Clone, Debug, PartialEq)]
pub struct PortDecl {
    /// Port name, unique among the block's inputs (or outputs).
    pub name: String,
    /// Declared width.
    pub width: Width,
    /// For inputs: whether the outputs at time `t` depend on this input at time `t`. Ignored for outputs.
    pub feedthrough: bool,
    /// For outputs: the inputs (indices) this output depends on directly, when narrower than every
    /// feedthrough input (as an FMU's ModelStructure says). `None`: all of them. Lets the engine order a
    /// diagram that loops through the block without looping through a dependency (it then evaluates the
    /// block's outputs more than once per pass). Ignored for inputs.
    pub depends_on: Option<Vec<usize>>,
    /// For inputs: the value the input reads when nothing is connected to it (an FMU input keeps its start
    /// value); `None`: it must be connected. Ignored for outputs.
    pub default: Option<Vec<f64>>,
}

impl PortDecl {
    /// An input port.
    pub fn input(name: &str, width: Width, feedthrough: bool) -> Self {
        PortDecl {
            name: name.to_string(),
            width,
            feedthrough,
            depends_on: None,
            default: None,
        }
    }

    /// An output port.
    pub fn output(name: &str, width: Width) -> Self {
        PortDecl {
            name: name.to_string(),
            width,
            feedthrough: false,
            depends_on: None,
            default: None,
        }
    }

    /// An input that may be left unconnected, reading `value` then (see [`PortDecl::default`]).
    pub fn optional(mut self, value: Vec<f64>) -> Self {
        self.default = Some(value);
        self
    }

    /// An output that depends directly only on the given inputs (see [`PortDecl::depends_on`]).
    pub fn depending_on(mut self, inputs: Vec<usize>) -> Self {
        self.depends_on = Some(inputs);
        self
    }
}

/// A numeric parameter exposed to the engine: readable and settable by name on a compiled model and on each
/// run context (like `fmi2SetReal` on a parameter), read by the block through [`Cx::param`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    /// Parameter name, unique within the block.
    pub name: String,
    /// Initial value; its length is the parameter's fixed width.
    pub value: Vec<f64>,
    /// What a new value's numbers must be. The block type's declaration ([`crate::ParamDoc::check`])
    /// decides it for a block added with [`crate::DiagramBuilder::add_declared`] (as the diagram loader
    /// adds every block); otherwise finite.
    pub check: Check,
}

impl ParamDecl {
    /// A parameter with its initial value, checked as finite unless its block type declares otherwise.
    pub fn new(name: &str, value: Vec<f64>) -> Self {
        ParamDecl {
            name: name.to_string(),
            value,
            check: Check::Finite,
        }
    }
}

/// A named state variable with its width.
#[derive(Clone, Debug, PartialEq)]
pub struct VarDecl {
    /// Variable name, e.g. `x`.
    pub name: String,
    /// Number of elements.
    pub width: usize,
}

impl VarDecl {
    /// A named variable.
    pub fn new(name: &str, width: usize) -> Self {
        VarDecl {
            name: name.to_string(),
            width,
        }
    }
}

/// Which sign changes of a zero-crossing function are events.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZcDirection {
    /// From negative to zero or positive.
    Rising,
    /// From positive to zero or negative.
    Falling,
    /// Either way.
    Either,
}

/// What a block declares before anything is connected.
#[derive(Clone, Debug, PartialEq)]
pub struct Interface {
    /// Input ports, in order.
    pub inputs: Vec<PortDecl>,
    /// Output ports, in order.
    pub outputs: Vec<PortDecl>,
    /// Numeric parameters held in the run context.
    pub params: Vec<ParamDecl>,
    /// When the block runs.
    pub sample_time: SampleTime,
    /// Whether the engine logs this block's inputs on the output grid (scopes and other sinks).
    pub logs_inputs: bool,
    /// With [`Interface::logs_inputs`], the interval the block needs its inputs at, if coarser than the
    /// output grid (an animation's frame period): the engine then keeps them in a table of their own, at
    /// the first grid time at least this long after the last row kept, and at the last grid time.
    pub log_interval: Option<f64>,
    /// Whether the outputs are a function of the time and the parameters alone: no inputs, no states or
    /// work, the same at major and minor times (a sine, a trajectory). The engine then reuses them when a
    /// block is asked again at the time it was last evaluated at (two solver stages at one time, a step's
    /// last stage and its major time).
    pub time_only: bool,
    /// Whether the block schedules time events through [`Block::next_time_event`].
    pub time_events: bool,
    /// Whether the engine calls [`Block::major_step`] after every major step (for work memory that follows
    /// the solution, e.g. a delay line).
    pub major_steps: bool,
    /// Whether the block reads when the blocks feeding its inputs last ran ([`Cx::input_last_run`]), as a
    /// `Merge` of conditional subsystems' outputs does.
    pub merges: bool,
}

impl Interface {
    /// An interface with the given ports, no parameters, inherited sample time.
    pub fn new(inputs: Vec<PortDecl>, outputs: Vec<PortDecl>) -> Self {
        Interface {
            inputs,
            outputs,
            params: Vec::new(),
            sample_time: SampleTime::Inherited,
            logs_inputs: false,
            log_interval: None,
            time_only: false,
            time_events: false,
            major_steps: false,
            merges: false,
        }
    }

    /// Sets the sample time.
    pub fn sample_time(mut self, st: SampleTime) -> Self {
        self.sample_time = st;
        self
    }

    /// Adds a numeric parameter.
    pub fn param(mut self, name: &str, value: Vec<f64>) -> Self {
        self.params.push(ParamDecl::new(name, value));
        self
    }

    /// Marks the block as a sink whose inputs are logged.
    pub fn logging(mut self) -> Self {
        self.logs_inputs = true;
        self
    }

    /// Marks the block as a sink whose inputs are logged at most every `interval` seconds of the output
    /// grid (see [`Interface::log_interval`]): a sink that writes 50 frames per second keeps 50 rows per
    /// second, not one per grid time.
    pub fn logging_every(mut self, interval: f64) -> Self {
        self.logs_inputs = true;
        self.log_interval = Some(interval);
        self
    }

    /// Marks the outputs as a function of the time and the parameters alone (see
    /// [`Interface::time_only`]). Ignored for a block with inputs, states or work memory.
    pub fn time_only(mut self) -> Self {
        self.time_only = true;
        self
    }

    /// Marks the block as scheduling time events.
    pub fn with_time_events(mut self) -> Self {
        self.time_events = true;
        self
    }

    /// Asks for [`Block::major_step`] calls after every major step.
    pub fn with_major_steps(mut self) -> Self {
        self.major_steps = true;
        self
    }

    /// Marks the block as reading when its inputs' sources last ran (see [`Interface::merges`]).
    pub fn merging(mut self) -> Self {
        self.merges = true;
        self
    }
}

/// What a block has once its input widths are known.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Layout {
    /// Width of each output port.
    pub outputs: Vec<usize>,
    /// Continuous states (integrated by the solver).
    pub continuous: Vec<VarDecl>,
    /// Discrete states (changed only by [`Block::update`] and events).
    pub discrete: Vec<VarDecl>,
    /// One entry per zero-crossing function.
    pub zero_crossings: Vec<ZcDirection>,
    /// Work memory in `f64`s: block-private data changed only at major steps and events.
    pub work: usize,
}

impl Layout {
    /// A layout with these output widths and nothing else.
    pub fn outputs(outputs: Vec<usize>) -> Self {
        Layout {
            outputs,
            ..Layout::default()
        }
    }

    /// Adds a continuous state.
    pub fn continuous(mut self, name: &str, width: usize) -> Self {
        self.continuous.push(VarDecl::new(name, width));
        self
    }

    /// Adds a discrete state.
    pub fn discrete(mut self, name: &str, width: usize) -> Self {
        self.discrete.push(VarDecl::new(name, width));
        self
    }

    /// Adds zero-crossing functions.
    pub fn zero_crossings(mut self, dirs: impl IntoIterator<Item = ZcDirection>) -> Self {
        self.zero_crossings.extend(dirs);
        self
    }

    /// Sets the work-memory size.
    pub fn work(mut self, n: usize) -> Self {
        self.work = n;
        self
    }

    /// Total continuous-state width.
    pub fn n_continuous(&self) -> usize {
        self.continuous.iter().map(|v| v.width).sum()
    }

    /// Total discrete-state width.
    pub fn n_discrete(&self) -> usize {
        self.discrete.iter().map(|v| v.width).sum()
    }
}

/// An error raised by a block while computing; the engine adds the block's name and the time.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct BlockError {
    /// What went wrong.
    pub message: String,
    /// Whether this error means "stop the run successfully" (a Stop block) rather than failure.
    pub stop: bool,
}

impl BlockError {
    /// A failure with a message.
    pub fn new(message: impl Into<String>) -> Self {
        BlockError {
            message: message.into(),
            stop: false,
        }
    }

    /// A request to end the run normally (not a failure).
    pub fn stop(message: impl Into<String>) -> Self {
        BlockError {
            message: message.into(),
            stop: true,
        }
    }
}

/// The values of input pin `p`: gathered into `u`, or in place in the signal buffer split around a block's
/// own outputs (`lo` below them, `hi` from `hi_start` on).
#[inline(always)]
fn pin_values<'a>(
    p: Pin,
    u: &'a [f64],
    lo: &'a [f64],
    hi: &'a [f64],
    hi_start: usize,
) -> &'a [f64] {
    if !p.direct {
        &u[p.a..p.b]
    } else if p.b <= lo.len() {
        &lo[p.a..p.b]
    } else {
        &hi[p.a - hi_start..p.b - hi_start]
    }
}

/// What a block can read while computing: time, its inputs, states, work memory and parameters.
///
/// Accessors slice the run's buffers on demand, so a block pays only for what it reads.
#[derive(Debug)]
pub struct Cx<'a> {
    pub(crate) t: f64,
    pub(crate) major: bool,
    pub(crate) hit: bool,
    pub(crate) s: &'a Slot,
    pub(crate) b: &'a Bufs,
    pub(crate) x: &'a [f64],
    /// The signal buffer below the block's own outputs (all of it outside `outputs`).
    pub(crate) y_lo: &'a [f64],
    /// The signal buffer above the block's own outputs, starting at `hi_start`.
    pub(crate) y_hi: &'a [f64],
    pub(crate) hi_start: usize,
}

impl<'a> Cx<'a> {
    /// Simulation time.
    #[inline(always)]
    pub fn t(&self) -> f64 {
        self.t
    }

    /// The run's stop time (an FMU is told it when it is initialised).
    #[inline]
    pub fn stop_time(&self) -> f64 {
        self.b.stop_time
    }

    /// Whether this is a major time step (a step end the solver accepted, or an event), not a solver stage or
    /// an interpolated point.
    #[inline(always)]
    pub fn is_major(&self) -> bool {
        self.major
    }

    /// Whether this call is at one of the block's own sample hits (always true for continuous blocks).
    #[inline(always)]
    pub fn is_hit(&self) -> bool {
        self.hit
    }

    /// Whether output port `i` is ever read: by a block, or by the recording (a logged port). Fixed when the
    /// model is compiled. A block may skip, at its major steps too, work whose only use is an unread port
    /// (its values there are never seen; [`Outputs::needed`] says the same during `outputs`).
    #[inline(always)]
    pub fn output_read(&self, i: usize) -> bool {
        self.s.read_ports.get(i).copied().unwrap_or(true)
    }

    /// Input port `i`.
    #[inline(always)]
    pub fn input(&self, i: usize) -> &'a [f64] {
        pin_values(
            self.s.pins[i],
            &self.b.u,
            self.y_lo,
            self.y_hi,
            self.hi_start,
        )
    }

    /// Number of input ports.
    #[inline(always)]
    pub fn n_inputs(&self) -> usize {
        self.s.pins.len()
    }

    /// Continuous states.
    #[inline(always)]
    pub fn x(&self) -> &'a [f64] {
        &self.x[self.s.x.clone()]
    }

    /// Discrete states.
    #[inline(always)]
    pub fn xd(&self) -> &'a [f64] {
        &self.b.xd[self.s.xd.clone()]
    }

    /// Work memory.
    #[inline(always)]
    pub fn work(&self) -> &'a [f64] {
        &self.b.work[self.s.work.clone()]
    }

    /// Parameter `i` (in declaration order).
    #[inline(always)]
    pub fn param(&self, i: usize) -> &'a [f64] {
        let (a, b) = self.s.pars[i];
        &self.b.p[a..b]
    }

    /// All of the block's parameter values, concatenated in declaration order (one bounds check for blocks
    /// that read many scalar parameters).
    #[inline(always)]
    pub fn params(&self) -> &'a [f64] {
        &self.b.p[self.s.p.clone()]
    }

    /// First element of parameter `i`.
    #[inline(always)]
    pub fn scalar(&self, i: usize) -> f64 {
        self.b.p[self.s.pars[i].0]
    }

    /// When the block feeding input `i` last ran, for a block declared [`Interface::merging`]: the current
    /// time for a block that runs unconditionally or in an enabled subsystem enabled now, the last major
    /// time its enabled subsystem was enabled or its triggered subsystem fired otherwise, and −∞ before
    /// it first ran. For any other block, the current time.
    #[inline]
    pub fn input_last_run(&self, i: usize) -> f64 {
        match self.s.in_conds.get(i) {
            Some(&g) if g != crate::model::NO_COND => {
                let g = g as usize;
                if self.b.cond.running[g] {
                    self.t
                } else {
                    self.b.cond.last[g]
                }
            }
            _ => self.t,
        }
    }

    /// The block's per-run state (made by [`Block::new_run_state`] when the context was created), borrowed
    /// for this call. `None` if the block made none, it is of another type than `T`, or it is borrowed
    /// already (a callback that asks twice without dropping the first borrow).
    #[inline]
    pub fn run_state<T: Any>(&self) -> Option<RefMut<'a, T>> {
        let cell = self.b.run.get(self.s.index)?.as_ref()?;
        RefMut::filter_map(cell.try_borrow_mut().ok()?, |b| b.downcast_mut::<T>()).ok()
    }
}

/// The directions a block's tangent ([`Block::tangent`]) is taken along: of its continuous states and of
/// its inputs.
#[derive(Debug)]
pub struct Tangent<'a> {
    pub(crate) s: &'a Slot,
    /// The direction of every state of the model.
    pub(crate) x: &'a [f64],
    /// Gathered input directions.
    pub(crate) u: &'a [f64],
    /// The output directions below and above the block's own.
    pub(crate) y_lo: &'a [f64],
    pub(crate) y_hi: &'a [f64],
    pub(crate) hi_start: usize,
}

impl<'a> Tangent<'a> {
    /// The direction of the block's continuous states.
    #[inline]
    pub fn x(&self) -> &'a [f64] {
        &self.x[self.s.x.clone()]
    }

    /// The direction of input port `i`.
    #[inline]
    pub fn input(&self, i: usize) -> &'a [f64] {
        pin_values(self.s.pins[i], self.u, self.y_lo, self.y_hi, self.hi_start)
    }
}

/// Output ports being written.
#[derive(Debug)]
pub struct Outputs<'a> {
    pub(crate) y: &'a mut [f64],
    pub(crate) r: &'a [(usize, usize)],
    /// Which ports are read: at a solver stage those a block evaluated there reads, at a major time those
    /// any block reads or the recording logs (`None`: all are read).
    pub(crate) need: Option<&'a [bool]>,
}

impl Outputs<'_> {
    /// Whether output port `i` is read before the block's next evaluation. At a solver stage it is `false`
    /// for a port that reaches no derivative or zero crossing (it feeds sinks or discrete blocks, which
    /// read it at major times); at any time it is `false` for a port no block reads and the recording does
    /// not log, whose values nobody ever reads (`Context::output` reports it as not computed). A block may
    /// skip computing such a port.
    #[inline(always)]
    pub fn needed(&self, i: usize) -> bool {
        self.need.is_none_or(|n| n[i])
    }

    /// Output port `i`.
    #[inline(always)]
    pub fn port(&mut self, i: usize) -> &mut [f64] {
        let (a, b) = self.r[i];
        &mut self.y[a..b]
    }

    /// All outputs, ports concatenated.
    #[inline(always)]
    pub fn all(&mut self) -> &mut [f64] {
        self.y
    }
}

/// States a block may change in `initialize` and `event`. They start as the current values.
#[derive(Debug)]
pub struct StateMut<'a> {
    /// Continuous states.
    pub x: &'a mut [f64],
    /// Discrete states.
    pub xd: &'a mut [f64],
    /// Work memory.
    pub work: &'a mut [f64],
}

/// Why [`Block::event`] is called.
#[derive(Debug)]
pub struct Event<'a> {
    /// The block's time event (from [`Block::next_time_event`]) is due now.
    pub time_event: bool,
    /// For each of the block's zero-crossing functions: the direction it crossed in, if it fired.
    pub crossings: &'a [Option<ZcDirection>],
}

/// A message a block leaves about a finished run (read from its final work memory), e.g. a mechanism that
/// came near a singular configuration. Front ends print them after the run.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockNote {
    /// A warning (something the user should look at) rather than information.
    pub warning: bool,
    /// The message.
    pub message: String,
}

/// A named result a block computed over a run (a tracking error, a peak current), read from its final work
/// memory. Front ends collect them into `metrics.json`.
#[derive(Clone, Debug, PartialEq)]
pub enum Metric {
    /// A number.
    Number(f64),
    /// A vector of numbers (e.g. one per axis).
    Vector(Vec<f64>),
    /// A yes/no result.
    Flag(bool),
}

/// A block: declares its interface, then computes when the engine calls it.
///
/// Blocks are immutable during a run (`&self` everywhere, `Send + Sync`); all changing data lives in the run
/// context and is handed to the callbacks. Default implementations do nothing, so a block implements only
/// what it has.
pub trait Block: Send + Sync + fmt::Debug {
    /// Ports, parameters, sample time and flags. Called once when the diagram is compiled.
    fn interface(&self) -> Interface;

    /// Output widths, states, zero crossings and work size, once the input widths are known. The default
    /// gives every `Inherited` output the width of input 0 and declares nothing else.
    fn configure(&self, input_widths: &[usize]) -> Result<Layout, String> {
        let iface = self.interface();
        let mut outs = Vec::with_capacity(iface.outputs.len());
        for p in &iface.outputs {
            outs.push(match p.width {
                Width::Fixed(n) => n,
                Width::Inherited => *input_widths.first().ok_or_else(|| {
                    format!(
                        "output `{}` inherits its width but the block has no input",
                        p.name
                    )
                })?,
            });
        }
        Ok(Layout::outputs(outs))
    }

    /// Input widths to assume when a feedback loop leaves some undetermined (`known` holds those already
    /// found). The compiler configures the block with them, propagates, and once the real widths are known
    /// requires [`Block::configure`] to give the same layout, so a wrong guess is reported, never used. The
    /// default assumes the widest known input for the unknown ones (right for element-wise blocks); an
    /// Integrator assumes the width of its initial condition.
    fn assumed_input_widths(&self, known: &[Option<usize>]) -> Option<Vec<usize>> {
        let widest = known.iter().flatten().copied().max()?;
        Some(known.iter().map(|w| w.unwrap_or(widest)).collect())
    }

    /// The block's per-run state, of a type of its own, for what a run changes and numbers cannot hold (an
    /// FMU instance, a mechanism's evaluation buffers), in the manner of Drake's abstract state or
    /// MuJoCo's `mjData`. Called once for every [`crate::Context`] created, which owns the state and drops
    /// it with itself; every callback reaches it through [`Cx::run_state`]. A context may serve many
    /// consecutive runs: [`Block::initialize`] resets what a run must not inherit. Default: none.
    fn new_run_state(&self) -> Option<Box<dyn Any + Send>> {
        None
    }

    /// Sets initial states and work memory (all zero on entry).
    fn initialize(&self, _cx: &Cx<'_>, _s: &mut StateMut<'_>) -> Result<(), BlockError> {
        Ok(())
    }

    /// Computes the outputs at `cx.t()`.
    ///
    /// Called at every major time, at interpolated output times, and at the solver's stages only if the
    /// block has continuous states or zero crossings or its outputs reach such a block through continuous
    /// blocks (a sink, or a branch that feeds only sinks and discrete blocks, is skipped at the stages).
    /// Outputs must be a function of time, states and inputs, so the skipped calls change no result.
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError>;

    /// States the block's outputs and/or state derivatives as affine expressions the engine runs inline,
    /// once the layout is known (see [`crate::kernel`]). They must give bitwise what [`Block::outputs`] and
    /// [`Block::derivatives`] give in every context; a part left incomplete (an output element or a
    /// derivative not stated) is called as usual. Default: none.
    fn kernel(&self, _k: &mut KernelBuilder<'_>) {}

    /// Computes the time derivatives of the continuous states.
    fn derivatives(&self, _cx: &Cx<'_>, _dx: &mut [f64]) -> Result<(), BlockError> {
        Ok(())
    }

    /// Which of the block's own continuous states each derivative depends on directly, as `(row, column)`
    /// pairs of state indices within the block (derivative `row` depends on state `column`); `None` (the
    /// default) for all of them. An implicit solver forms the model's Jacobian from it and the diagram's
    /// connections with one evaluation per group of columns that share no row, and factors it as a band
    /// matrix when it is one: a block with many sparsely coupled states (a discretised PDE) declares it.
    fn state_sparsity(&self) -> Option<Vec<(usize, usize)>> {
        None
    }

    /// Forward-mode derivatives, for the implicit solvers' exact Jacobian: with the block's continuous
    /// states moving along `t.x()` and its inputs along `t.input(i)`, the resulting rates of change of its
    /// outputs (into `dy`, port by port as `outputs` writes them) and of its state derivatives (into
    /// `ddx`), at the point `cx` describes. They are linear in the directions: a Jacobian–vector product.
    /// Return `false` (the default) when the block does not give them: the solver then forms the whole
    /// Jacobian by finite differences. Called at solver stages only. A block without inputs or continuous
    /// states (a source) is never asked: its tangent is zero.
    fn tangent(
        &self,
        _cx: &Cx<'_>,
        _t: &Tangent<'_>,
        _dy: &mut Outputs<'_>,
        _ddx: &mut [f64],
    ) -> bool {
        false
    }

    /// Discrete update at a sample hit: `xd` holds the current discrete states; write the next ones.
    fn update(&self, _cx: &Cx<'_>, _xd: &mut [f64]) -> Result<(), BlockError> {
        Ok(())
    }

    /// Values of the zero-crossing functions.
    fn zero_crossings(&self, _cx: &Cx<'_>, _z: &mut [f64]) {}

    /// The next time (`> cx.t()`) at which the block needs an event, if any. Only called when the interface
    /// sets `time_events`: at the start of a run and after each of the block's own time events.
    fn next_time_event(&self, _cx: &Cx<'_>) -> Option<f64> {
        None
    }

    /// Handles a time event or zero crossings at `cx.t()`: may reset states and work memory.
    fn event(
        &self,
        _cx: &Cx<'_>,
        _ev: &Event<'_>,
        _s: &mut StateMut<'_>,
    ) -> Result<(), BlockError> {
        Ok(())
    }

    /// Called after every major step (accepted step, sample hit or event) to update work memory, e.g. a
    /// delay line. Only called when the interface sets `major_steps` (discrete blocks: at their hits).
    fn major_step(&self, _cx: &Cx<'_>, _work: &mut [f64]) -> Result<(), BlockError> {
        Ok(())
    }

    /// Called once when a run ends, successfully or not.
    fn terminate(&self, _cx: &Cx<'_>) {}

    /// Notes about the finished run, from the block's final work memory. The default has none.
    fn notes(&self, _work: &[f64]) -> Vec<BlockNote> {
        Vec::new()
    }

    /// Named results of the finished run, from the block's final work memory. The default has none.
    fn metrics(&self, _work: &[f64]) -> Vec<(String, Metric)> {
        Vec::new()
    }

    /// The names of the files [`Block::save`] writes into the output directory for a block named
    /// `label`, known before the run so a front end can refuse two blocks that would write one file, or a
    /// block file named like one the front end writes itself. The default writes none.
    fn output_files(&self, _label: &str) -> Vec<String> {
        Vec::new()
    }

    /// Writes the block's results (for sinks: its logged inputs) into `dir`, returning the files written.
    /// Called by the front end after a run, also after a failed one.
    fn save(&self, _log: &BlockLog<'_>, _dir: &Path) -> Result<Vec<PathBuf>, String> {
        Ok(Vec::new())
    }
}
