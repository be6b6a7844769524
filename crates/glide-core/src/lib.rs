//! Glide engine core: the block interface, diagram compilation, run contexts, solvers and the simulation loop.
//!
//! The core knows no files, no RON and no command line. A [`DiagramBuilder`] collects blocks (anything that
//! implements [`Block`]) and connections; [`DiagramBuilder::compile`] resolves port widths and sample times,
//! sorts the blocks by direct feedthrough and detects algebraic loops, and yields an immutable, `Send + Sync`
//! [`Model`]. Everything that changes during a run lives in a [`Context`]; [`simulate`] owns the loop: solver
//! steps, sample hits, zero crossings, time events and logging on an output grid.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod block;
mod compile;
mod context;
mod error;
pub mod harness;
pub mod kernel;
mod model;
mod params;
mod record;
mod registry;
mod sample;
mod sim;
pub mod solver;

pub use block::{
    Block, BlockError, BlockNote, Cx, Event, Interface, Layout, Metric, Outputs, ParamDecl,
    PortDecl, StateMut, Tangent, VarDecl, Width, ZcDirection,
};
pub use compile::{CondOutput, Conditional, DiagramBuilder, Edge, Endpoint};
pub use context::Context;
pub use error::{CompileError, CompileErrorKind, SimError, Subject};
pub use model::{BlockInfo, Model, ParamRef};
pub use params::{Check, ParamError, ParamValue, Params, Span, Spanned, literal_default};
pub use record::{BlockLog, Recording, fmt_number};
pub use registry::{
    BlockDoc, BlockType, BuildError, Declared, Factory, ParamDoc, PortDoc, Registry, RegistryError,
};
pub use sample::SampleTime;
pub use sim::{Observer, RunOutcome, RunStats, SimOptions, simulate};
pub use solver::{Method, SolverOptions};
