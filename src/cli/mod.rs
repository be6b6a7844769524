//! The `glide` command line: `run`, `check`, `graph`, `blocks`, `ig3`, `mech`, `sweep`, `animate` and `serve`.
//!
//! Exit codes: 0 success, 1 the simulation failed (results so far are written), 2 bad input (diagram, options
//! or files), 70 an internal error, 130 interrupted.

use crate::cli::ig3::{pose_json, robot_of};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// `println!` to stdout that never panics: a closed pipe (`glide blocks | head`) ends the output quietly.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

/// `print!` to stdout that never panics (see [`outln`]).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout().lock(), $($t)*);
    }};
}

mod anim;
mod blocks;
mod fmu;
mod graph;
mod ig3;
mod mech;
mod run;
mod serve;
mod sweep;

use std::process::ExitCode;

use ig3::Ig3Cmd;
use mech::MechCmd;
use sweep::SweepArgs;

/// How a command ended. The one place where outcomes map to exit codes ([`Exit::code`]) and where the
/// codes are documented for `--help` ([`AFTER_HELP`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Exit {
    /// Success.
    Ok,
    /// The simulation failed (NaN, step too small, a block error); results computed so far are written.
    SimFailed,
    /// Bad input: a malformed diagram, unknown block, bad parameter or option, unreadable file.
    BadInput,
    /// An internal error: a bug in Glide itself (a block type registered twice), not the input.
    Internal,
    /// A run or sweep stopped by Ctrl-C (SIGINT) or SIGTERM; what was computed is written.
    Interrupted,
}

impl Exit {
    /// The process exit code.
    pub(crate) fn code(self) -> u8 {
        match self {
            Exit::Ok => 0,
            Exit::SimFailed => 1,
            Exit::BadInput => 2,
            Exit::Internal => 70,
            Exit::Interrupted => 130,
        }
    }
}

/// Prints `error: {m}` and gives [`Exit::BadInput`]: how every command refuses its input.
pub(crate) fn bad(m: impl std::fmt::Display) -> Exit {
    eprintln!("error: {m}");
    Exit::BadInput
}

pub(crate) const AFTER_HELP: &str = "Exit codes:\n  0  success\n  1  the simulation failed (results computed so far are written)\n  2  bad input: malformed diagram, unknown block type, bad parameter or option, unreadable file\n  70  internal error (a bug in Glide, not in the input)\n  130  interrupted (Ctrl-C, SIGTERM): a run writes its results so far, a sweep every finished case";

#[derive(Parser, Debug)]
#[command(name = "glide", version, about = "Glide: block-diagram simulation of controlled mechanisms", after_help = AFTER_HELP)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Simulate a diagram; writes one CSV per scope and summary.json into the output directory.
    #[command(after_help = AFTER_HELP)]
    Run {
        /// Diagram file (.ron).
        file: PathBuf,
        /// Output directory [default: out/<diagram name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Stop time in seconds (overrides the file).
        #[arg(long)]
        stop_time: Option<f64>,
        /// Solver: euler, heun, ode3, kutta3, rk4, ode1be, ode23, ode45, ode23s, ode15s (overrides the file).
        #[arg(long)]
        solver: Option<String>,
        /// Fixed step in seconds (overrides the file).
        #[arg(long)]
        step: Option<f64>,
        /// Parameter override `block.param=value` (RON value), repeatable.
        #[arg(long = "set", value_name = "BLOCK.PARAM=VALUE")]
        set: Vec<String>,
        /// Replace a block, keeping its name and connections: `block=Type(param: value, ...)`, repeatable.
        #[arg(long = "replace", value_name = "BLOCK=TYPE(...)")]
        replace: Vec<String>,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
        /// Call every block through its methods instead of the inline kernels of the simple blocks (a
        /// check: the results are bitwise the same, the run slower).
        #[arg(long)]
        no_inline_kernels: bool,
    },
    /// Load and compile a diagram without running it.
    #[command(after_help = AFTER_HELP)]
    Check {
        /// Diagram file (.ron).
        file: PathBuf,
        /// Parameter override `block.param=value`, repeatable.
        #[arg(long = "set", value_name = "BLOCK.PARAM=VALUE")]
        set: Vec<String>,
        /// Replace a block, keeping its name and connections: `block=Type(param: value, ...)`, repeatable.
        #[arg(long = "replace", value_name = "BLOCK=TYPE(...)")]
        replace: Vec<String>,
    },
    /// Print the diagram as Graphviz DOT (blocks in execution order, feedthrough edges solid).
    Graph {
        /// Diagram file (.ron).
        file: PathBuf,
    },
    /// Isoglide3 robot: inverse and forward kinematics, workspace.
    Ig3 {
        #[command(subcommand)]
        cmd: Ig3Cmd,
    },
    /// Multibody mechanisms (.mech.ron files).
    Mech {
        #[command(subcommand)]
        cmd: MechCmd,
    },
    /// FMUs: `info` (interfaces, variables, default experiment) and `simulate` (one FMU on its own, CSV).
    Fmu {
        #[command(subcommand)]
        cmd: fmu::FmuCmd,
    },
    /// Animation files (HTML, glTF) and PNG stills from a run's `Animation` block results.
    #[command(after_help = AFTER_HELP)]
    Animate(anim::AnimateArgs),
    /// A local web page to jog the Isoglide3 and run its diagrams (live IK, trajectories, plots, animation).
    #[command(after_help = AFTER_HELP)]
    Serve(serve::ServeArgs),
    /// Parameter sweeps and Monte Carlo runs of one compiled diagram, on all cores or sharded.
    Sweep(SweepArgs),
    /// List block types, or document one.
    Blocks {
        /// A block type to document.
        r#type: Option<String>,
        /// Machine-readable JSON.
        #[arg(long)]
        json: bool,
        /// The block reference as Markdown (this is docs/blocks.md).
        #[arg(long, conflicts_with = "json")]
        markdown: bool,
    },
}

/// Runs the command line with the process arguments.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                Exit::BadInput
            } else {
                Exit::Ok
            };
            let _ = e.print();
            return ExitCode::from(code.code());
        }
    };
    ExitCode::from(dispatch(cli).code())
}

fn dispatch(cli: Cli) -> Exit {
    let reg = match glide::registry() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("internal error: {e}");
            return Exit::Internal;
        }
    };
    match cli.cmd {
        Cmd::Run {
            file,
            out,
            stop_time,
            solver,
            step,
            set,
            replace,
            quiet,
            no_inline_kernels,
        } => run::run(
            &reg,
            &file,
            out,
            stop_time,
            solver,
            step,
            (set, replace),
            quiet,
            no_inline_kernels,
        ),
        Cmd::Check { file, set, replace } => match run::load(&reg, &file, (set, replace)) {
            Ok(l) => {
                // Whether a step calls no block at all (every block inline, fixed step, nothing at major steps).
                let fast = l.model.inline_step_loop() && !l.options.solver.method.is_variable();
                outln!(
                    "{}: ok: {} blocks ({} inline), {} connections, {} continuous and {} discrete states, {} rates; solver {}{}",
                    file.display(),
                    l.model.len(),
                    l.model.inline_kernel_blocks().len(),
                    l.links.len(),
                    l.model.n_continuous_states(),
                    l.model.n_discrete_states(),
                    l.model.rates().len(),
                    l.options.solver.method,
                    if fast { " (inline step loop)" } else { "" }
                );
                if l.options.solver.method.is_implicit() && l.model.n_continuous_states() > 0 {
                    let j = glide::core::solver::jacobian_info(&l.model);
                    outln!(
                        "  Jacobian: {} states, {} nonzeros, {} evaluations per Jacobian, {}",
                        j.states,
                        j.nonzeros,
                        j.column_groups,
                        if j.banded {
                            format!(
                                "band LU (bandwidths {}, {}){}",
                                j.band.0,
                                j.band.1,
                                if j.reordered {
                                    " after reverse Cuthill-McKee reordering"
                                } else {
                                    ""
                                }
                            )
                        } else {
                            "dense LU".into()
                        }
                    );
                }
                Exit::Ok
            }
            Err(code) => code,
        },
        Cmd::Graph { file } => match run::load(&reg, &file, (Vec::new(), Vec::new())) {
            Ok(l) => {
                out!("{}", graph::dot(&l));
                Exit::Ok
            }
            Err(code) => code,
        },
        Cmd::Ig3 { cmd } => ig3::ig3(cmd),
        Cmd::Mech {
            cmd:
                MechCmd::Inspect {
                    file,
                    q,
                    qd,
                    tau,
                    json,
                },
        } => mech::inspect(&file, q, qd, tau, json),
        Cmd::Sweep(args) => sweep::sweep(&reg, args),
        Cmd::Animate(args) => anim::animate(args),
        Cmd::Fmu { cmd } => fmu::fmu(cmd),
        Cmd::Serve(args) => serve::serve(&reg, args),
        Cmd::Blocks { markdown: true, .. } => {
            out!("{}", blocks::blocks_markdown(&reg));
            Exit::Ok
        }
        Cmd::Blocks { r#type, json, .. } => blocks::blocks(&reg, r#type.as_deref(), json),
    }
}

/// Installs a Ctrl-C (SIGINT, SIGTERM) handler that sets `flag`; a second Ctrl-C kills the process as usual.
pub(crate) fn install_interrupt(flag: &std::sync::Arc<std::sync::atomic::AtomicBool>) {
    #[cfg(unix)]
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Order matters: the conditional shutdown sees the flag the first handler has not set yet.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, flag.clone());
        let _ = signal_hook::flag::register(sig, flag.clone());
    }
    #[cfg(not(unix))]
    let _ = flag;
}
