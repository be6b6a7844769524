//! Typed errors of compilation and simulation, carrying the blocks, ports and times they concern.

/// What a compile error is about, as an index into what was given to the [`crate::DiagramBuilder`]; a front
/// end maps it to a file position.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Subject {
    /// The `i`-th block added.
    Block(usize),
    /// The `i`-th connection.
    Link(usize),
    /// The `i`-th logged signal.
    Log(usize),
    /// The diagram as a whole.
    Diagram,
}

/// The class of a compile error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompileErrorKind {
    /// Two blocks with one name.
    DuplicateName,
    /// A connection names a block that does not exist.
    UnknownBlock,
    /// A connection names a port that does not exist, or an element range outside the port.
    BadConnection,
    /// An input port with nothing connected, or elements connected twice.
    Unconnected,
    /// Widths that do not agree.
    WidthMismatch,
    /// The block rejected its input widths.
    Configure,
    /// Widths that propagation could not determine.
    UnresolvedWidth,
    /// A sample time that cannot be resolved or is invalid.
    SampleTime,
    /// A cycle of direct-feedthrough connections.
    AlgebraicLoop,
    /// A parameter problem.
    Param,
    /// A conditional (enabled or triggered) group that is not well formed.
    Conditional,
}

/// A problem found while compiling a diagram.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct CompileError {
    /// Class of the problem.
    pub kind: CompileErrorKind,
    /// The element the problem is reported at.
    pub subject: Subject,
    /// Other elements involved (e.g. every connection of an algebraic loop).
    pub related: Vec<Subject>,
    /// Human-readable message naming blocks and ports.
    pub message: String,
}

impl CompileError {
    pub(crate) fn new(
        kind: CompileErrorKind,
        subject: Subject,
        message: impl Into<String>,
    ) -> Self {
        CompileError {
            kind,
            subject,
            related: Vec::new(),
            message: message.into(),
        }
    }
}

/// A problem that stopped a simulation.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A block's callback failed.
    #[error("block `{block}` failed at t = {time}: {message}")]
    Block {
        /// Block name.
        block: String,
        /// Simulation time.
        time: f64,
        /// The block's message.
        message: String,
    },
    /// A signal or state became NaN or infinite.
    #[error("{what} `{block}.{signal}` became {value} at t = {time}")]
    NonFinite {
        /// `output` or `state`.
        what: &'static str,
        /// Block name.
        block: String,
        /// Signal name with element, e.g. `y[0]`.
        signal: String,
        /// The value (NaN or ±inf).
        value: f64,
        /// Simulation time.
        time: f64,
    },
    /// The variable-step solver could not meet its tolerance without going below the minimum step.
    #[error(
        "step size {step:e} s fell below the minimum {min_step:e} s at t = {time}; the state limiting the step is `{block}.{state}`"
    )]
    StepTooSmall {
        /// Simulation time.
        time: f64,
        /// The step that was needed.
        step: f64,
        /// The minimum allowed.
        min_step: f64,
        /// Block owning the state with the largest error.
        block: String,
        /// State name with element.
        state: String,
    },
    /// An implicit method's iteration matrix `I − γ h J` is singular at a fixed step.
    #[error(
        "the implicit solver's iteration matrix is singular at t = {time} with step {step:e} s"
    )]
    Singular {
        /// Simulation time.
        time: f64,
        /// The step.
        step: f64,
    },
    /// Newton's method of an implicit fixed-step method did not converge, even with a fresh Jacobian.
    #[error(
        "the implicit solver's Newton iteration did not converge at t = {time} with step {step:e} s (last update {update:e} of the tolerance, largest at `{block}.{state}`); try a smaller step"
    )]
    NewtonFailed {
        /// Simulation time.
        time: f64,
        /// The step.
        step: f64,
        /// The last Newton update's size relative to the tolerance.
        update: f64,
        /// Block owning the state with the largest update.
        block: String,
        /// State name with element.
        state: String,
    },
    /// Newton's method on a solved algebraic loop did not converge.
    #[error(
        "the algebraic loop through {blocks} did not converge at t = {time} (residual {residual:e} after {iterations} iterations)"
    )]
    AlgebraicLoop {
        /// The loop's blocks.
        blocks: String,
        /// Simulation time.
        time: f64,
        /// The largest residual left.
        residual: f64,
        /// Newton iterations made.
        iterations: usize,
    },
    /// Events kept triggering each other at one time.
    #[error("event iteration at t = {time} did not settle after {iterations} rounds")]
    EventIteration {
        /// Simulation time.
        time: f64,
        /// Rounds attempted.
        iterations: usize,
    },
    /// A parameter could not be set.
    #[error("parameter `{name}`: {message}")]
    Param {
        /// `block.param`.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// Options that cannot work.
    #[error("invalid simulation options: {0}")]
    Options(String),
}
