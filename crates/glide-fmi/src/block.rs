//! The `Fmu` block: an FMU's inputs and outputs as ports, its parameters as tunable block parameters.
//! Model exchange: its continuous states are integrated by Glide's solver, event indicators are zero
//! crossings, time events and event iteration follow the standard, `completedIntegratorStep` after every
//! accepted step. Co-simulation: `doStep` at the block's sample time, inputs held between steps.
//!
//! A compiled diagram is shared by runs; each run (context) gets its own FMU instance, created in
//! `initialize` and freed in `terminate`, held in the context as the block's per-run state.

use std::any::Any;
use std::path::Path;
use std::sync::Arc;

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Event, Interface, Layout, Outputs, ParamDoc,
    ParamError, ParamValue, Params, PortDecl, PortDoc, Registry, RegistryError, SampleTime,
    StateMut, Width, ZcDirection,
};

use crate::error::FmiError;
use crate::ffi::{Instance, Kind, VarSet};
use crate::md::ModelDescription;
use crate::unpack::Fmu;
use crate::unpack::Limits;

/// Registers `Fmu`.
pub fn register(reg: &mut Registry) -> Result<(), RegistryError> {
    reg.register("Fmu", doc(), build)
}

/// A port name for an FMU variable: letters, digits and `_` (others become `_`).
pub fn port_name(var: &str) -> String {
    var.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn doc() -> BlockDoc {
    BlockDoc {
        category: "FMI",
        summary: "An FMU (FMI 2.0 or 3.0) as a block. One input port per numeric input variable and one output port \
                  per output (named after the variable, other characters than letters, digits and `_` as `_`); \
                  Integer and Boolean values are carried as numbers. Direct feedthrough comes from the ModelStructure \
                  dependencies. Parameters (causality parameter, fixed or tunable) are block parameters of the same \
                  name, settable with `parameters: {...}` and `--set block.parameters=...`. ModelExchange: states \
                  integrated by the diagram's solver, event indicators as zero crossings, time events, event \
                  iteration. CoSimulation: doStep every `step` seconds. Each run has its own instance.",
        params: vec![
            ParamDoc {
                name: "path",
                kind: "string",
                default: "required",
                units: "",
                meaning: "the .fmu file, relative to the diagram",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "interface",
                kind: "string",
                default: "CoSimulation if offered",
                units: "",
                meaning: "\"CoSimulation\" or \"ModelExchange\"",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "parameters",
                kind: "map",
                default: "{}",
                units: "",
                meaning: "values of FMU parameters and start values by variable name, e.g. {\"k\": 2.0}",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "step",
                kind: "number",
                default: "the FMU's DefaultExperiment stepSize, else 1e-3",
                units: "s",
                meaning: "CoSimulation communication step (the block's sample time)",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "tolerance",
                kind: "number",
                default: "the FMU's DefaultExperiment tolerance, else none",
                units: "",
                meaning: "CoSimulation: the relative tolerance the FMU's own solver is given at initialisation (the run's stop time is always given)",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "max_unpacked",
                kind: "number",
                default: "2147483648 (2 GiB)",
                units: "bytes",
                meaning: "the most the archive may unpack to; a larger one is refused before anything is written",
                tunable: false,
                check: Check::Whole,
            },
            ParamDoc {
                name: "max_entries",
                kind: "whole number",
                default: "65536",
                units: "",
                meaning: "the most entries the archive may hold",
                tunable: false,
                check: Check::Whole,
            },
        ],
        inputs: vec![PortDoc {
            name: "<input variable>",
            width: "1",
            meaning: "one per numeric input of the FMU, model-description order",
        }],
        outputs: vec![PortDoc {
            name: "<output variable>",
            width: "1",
            meaning: "one per numeric output of the FMU, model-description order",
        }],
        sample_time: "ModelExchange: continuous; CoSimulation: discrete, period `step`",
        feedthrough: "from the ModelStructure: an output listed without `dependencies` depends on every input",
        other_tunables: "every tunable parameter of the FMU, by variable name (`glide fmu info` lists them)",
    }
}

/// One run's instance and what it needs between calls.
struct Inst {
    inst: Instance,
    u: Vec<f64>,
    /// What each input holds in the FMU: its start value until written, then the last value written.
    /// An input is written only when its value changes.
    u_set: Vec<f64>,
    /// The time and states last handed to the FMU (model exchange; NaN time, `x_known` false: none), so a
    /// call repeating them is left out.
    t_set: f64,
    x_set: Vec<f64>,
    x_known: bool,
    next_time: Option<f64>,
    /// The FMU asked for event mode after an accepted step (a step event): signalled to the engine by the
    /// block's extra zero-crossing function, so the event is handled at once, states included.
    step_event: bool,
    /// An error seen where the engine cannot take one (zero-crossing functions); reported at the next call.
    pending: Option<FmiError>,
}

/// An FMU block.
pub struct FmuBlock {
    name: String,
    fmu: Arc<Fmu>,
    /// The tolerance a co-simulation FMU is given (else its DefaultExperiment's, if any).
    tolerance: Option<f64>,
    /// Per input, a set of that input alone (written one by one, only when it changes).
    in_one: Vec<VarSet>,
    /// Per input, its start value (what the FMU holds before any write).
    in_start: Vec<f64>,
    /// Per input, whether it is discrete (an integer, Boolean or enumeration, or variability discrete):
    /// model exchange sets those only in event mode.
    in_discrete: Vec<bool>,
    /// Per tunable parameter, its start value and whether the diagram gave it.
    param_start: Vec<f64>,
    param_given: Vec<bool>,
    kind: Kind,
    step: f64,
    inputs: Vec<usize>,
    outputs: Vec<usize>,
    out_set: VarSet,
    feedthrough: Vec<bool>,
    params: Vec<(usize, f64)>,
    /// Start values given in `parameters` for non-parameter variables (inputs, states): set before
    /// initialisation.
    starts: Vec<(usize, f64)>,
    start_set: VarSet,
    nx: usize,
    nz: usize,
}

/// The block's per-run state: the run's FMU instance, from `initialize` to `terminate`.
#[derive(Default)]
struct RunInstance(Option<Inst>);

impl std::fmt::Debug for FmuBlock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FmuBlock({}, {:?})", self.name, self.kind)
    }
}

fn build(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let Some(path) = p.path("path")? else {
        return Err(ParamError::block(
            "needs `path`: the .fmu file, relative to the diagram",
        ));
    };
    let kind = match p.string("interface")? {
        None => None,
        Some("CoSimulation" | "cs") => Some(Kind::CoSimulation),
        Some("ModelExchange" | "me") => Some(Kind::ModelExchange),
        Some(other) => {
            return Err(ParamError::param(
                "interface",
                p.span("interface"),
                format!("`{other}`: expected \"CoSimulation\" or \"ModelExchange\""),
            ));
        }
    };
    let mut given: Vec<(String, f64, Option<glide_core::Span>)> = Vec::new();
    if let Some(v) = p.get("parameters") {
        let ParamValue::Map(items) = &v.value else {
            return Err(ParamError::param(
                "parameters",
                Some(v.span),
                format!(
                    "expected a map {{\"name\": value, ...}}, found {}",
                    v.value.kind()
                ),
            ));
        };
        for (k, val) in items {
            let x = match &val.value {
                ParamValue::Number(x) => *x,
                ParamValue::Bool(b) => *b as i32 as f64,
                other => {
                    return Err(ParamError::param(
                        "parameters",
                        Some(val.span),
                        format!(
                            "`{k}`: expected a number or boolean, found {}",
                            other.kind()
                        ),
                    ));
                }
            };
            given.push((k.clone(), x, Some(val.span)));
        }
    }
    let step = p.number("step")?;
    let d = Limits::default();
    let limits = Limits {
        max_unpacked: p.count_or("max_unpacked", d.max_unpacked as usize)? as u64,
        max_entries: p.count_default("max_entries")?,
    };
    let tolerance = p.number("tolerance")?;
    if let Some(t) = tolerance
        && !(t.is_finite() && t > 0.0)
    {
        return Err(ParamError::param(
            "tolerance",
            p.span("tolerance"),
            format!("must be a positive number, got {t}"),
        ));
    }
    FmuBlock::open_with(&path, kind, &given, step, limits)
        .map(|b| Box::new(b.with_tolerance(tolerance)) as Box<dyn Block>)
        .map_err(|e| ParamError::param(e.0, p.span(e.0).or(e.2), e.1))
}

impl FmuBlock {
    /// Opens `path` with `kind` (default: co-simulation if offered), the given parameter and start values,
    /// and the co-simulation `step`. Errors: (the parameter to blame, the message, a span).
    pub fn open(
        path: &Path,
        kind: Option<Kind>,
        given: &[(String, f64, Option<glide_core::Span>)],
        step: Option<f64>,
    ) -> Result<FmuBlock, (&'static str, String, Option<glide_core::Span>)> {
        FmuBlock::open_with(path, kind, given, step, Limits::default())
    }

    /// [`FmuBlock::open`], unpacking within `limits`.
    pub fn open_with(
        path: &Path,
        kind: Option<Kind>,
        given: &[(String, f64, Option<glide_core::Span>)],
        step: Option<f64>,
        limits: Limits,
    ) -> Result<FmuBlock, (&'static str, String, Option<glide_core::Span>)> {
        let fmu = Fmu::open_with(path, limits).map_err(|e| ("path", e.to_string(), None))?;
        let md = &fmu.md;
        let kind = kind.unwrap_or(if md.co_simulation.is_some() {
            Kind::CoSimulation
        } else {
            Kind::ModelExchange
        });
        fmu.identifier(kind)
            .map_err(|e| ("interface", e.to_string(), None))?;
        // The binary must exist and have the functions before any run.
        let lib = fmu
            .library(kind, false)
            .map_err(|e| ("path", e.to_string(), None))?;
        crate::ffi::check_library(md, &lib, kind).map_err(|e| ("path", e.to_string(), None))?;
        let inputs = md.inputs();
        let outputs = md.output_vars();
        let feedthrough = inputs
            .iter()
            .map(|&i| outputs.iter().any(|&o| md.depends(o, i)))
            .collect();
        let mut params = Vec::new();
        for (i, v) in md.variables.iter().enumerate() {
            if v.causality == "parameter"
                && matches!(v.variability.as_str(), "fixed" | "tunable")
                && v.ty.numeric()
            {
                let start = v.start.as_deref().and_then(parse_start).unwrap_or(0.0);
                params.push((i, start));
            }
        }
        let param_start: Vec<f64> = params.iter().map(|p| p.1).collect();
        let mut param_given = vec![false; params.len()];
        let mut starts = Vec::new();
        for (name, x, span) in given {
            let Some(i) = md.variable(name) else {
                let known: Vec<&str> = md
                    .variables
                    .iter()
                    .filter(|v| {
                        matches!(v.causality.as_str(), "parameter" | "input") || v.start.is_some()
                    })
                    .map(|v| v.name.as_str())
                    .collect();
                return Err((
                    "parameters",
                    format!(
                        "the FMU has no variable `{name}` (settable: {})",
                        known.join(", ")
                    ),
                    *span,
                ));
            };
            let v = &md.variables[i];
            if !v.ty.numeric() {
                return Err((
                    "parameters",
                    format!("`{name}` is not a numeric variable"),
                    *span,
                ));
            }
            let whole = x.is_finite() && x.fract() == 0.0;
            match v.ty {
                crate::md::VarType::Int32 if !whole => {
                    return Err((
                        "parameters",
                        format!("`{name}` is an integer variable; {x} is not a whole number"),
                        *span,
                    ));
                }
                crate::md::VarType::Boolean if *x != 0.0 && *x != 1.0 => {
                    return Err((
                        "parameters",
                        format!(
                            "`{name}` is a Boolean variable; give true, false, 1 or 0, not {x}"
                        ),
                        *span,
                    ));
                }
                _ => {}
            }
            if v.variability == "constant" || v.causality == "output" && v.start.is_none() {
                return Err((
                    "parameters",
                    format!("`{name}` ({} {}) cannot be set", v.variability, v.causality),
                    *span,
                ));
            }
            match params.iter().position(|(k, _)| *k == i) {
                Some(k) => {
                    params[k].1 = *x;
                    param_given[k] = true;
                }
                None => starts.push((i, *x)),
            }
        }
        let step = step.or(md.experiment.step).unwrap_or(1e-3);
        if kind == Kind::CoSimulation && !(step.is_finite() && step > 0.0) {
            return Err((
                "step",
                format!("must be a positive number of seconds, got {step}"),
                None,
            ));
        }
        let sidx: Vec<usize> = starts.iter().map(|p| p.0).collect();
        let nx = if kind == Kind::ModelExchange {
            md.derivatives.len()
        } else {
            0
        };
        let nz = if kind == Kind::ModelExchange {
            md.n_event_indicators
        } else {
            0
        };
        let in_one = inputs.iter().map(|&i| VarSet::new(md, &[i])).collect();
        let in_start = inputs
            .iter()
            .map(|&i| {
                md.variables[i]
                    .start
                    .as_deref()
                    .and_then(parse_start)
                    .unwrap_or(f64::NAN)
            })
            .collect();
        let in_discrete = inputs
            .iter()
            .map(|&i| {
                let v = &md.variables[i];
                v.variability == "discrete"
                    || !matches!(
                        v.ty,
                        crate::md::VarType::Float64 | crate::md::VarType::Float32
                    )
            })
            .collect();
        Ok(FmuBlock {
            name: md.model_name.clone(),
            tolerance: None,
            in_discrete,
            in_one,
            in_start,
            param_start,
            param_given,
            out_set: VarSet::new(md, &outputs),
            start_set: VarSet::new(md, &sidx),
            inputs,
            outputs,
            feedthrough,
            params,
            starts,
            kind,
            step,
            nx,
            nz,
            fmu: Arc::new(fmu),
        })
    }

    /// Gives a co-simulation FMU this tolerance at initialisation (instead of its DefaultExperiment's).
    pub fn with_tolerance(mut self, tol: Option<f64>) -> FmuBlock {
        if tol.is_some() {
            self.tolerance = tol;
        }
        self
    }

    /// The model description.
    pub fn model_description(&self) -> &ModelDescription {
        &self.fmu.md
    }

    /// Runs `f` on this run's FMU instance (an error the zero-crossing functions kept is reported first).
    fn with<R>(
        &self,
        cx: &Cx<'_>,
        f: impl FnOnce(&mut Inst) -> Result<R, FmiError>,
    ) -> Result<R, BlockError> {
        let mut state = cx.run_state::<RunInstance>();
        let Some(g) = state.as_mut().and_then(|s| s.0.as_mut()) else {
            return Err(BlockError::new(format!(
                "FMU `{}`: no instance for this run",
                self.name
            )));
        };
        if let Some(e) = g.pending.take() {
            return Err(BlockError::new(e.to_string()));
        }
        f(g).map_err(|e| {
            if e.terminated {
                // The FMU's own request: the run ends here, successfully.
                BlockError::stop(format!(
                    "FMU `{}` asked to terminate the simulation at t = {} ({})",
                    self.name,
                    cx.t(),
                    e.function
                ))
            } else {
                BlockError::new(e.to_string())
            }
        })
    }

    /// Writes the inputs whose values changed since they were last written (or, before any write, differ
    /// from their start values): FMPy writes nothing it is not given, and some FMUs react to every write.
    /// In model exchange outside event mode (`discrete` false), the discrete inputs wait for an event.
    fn set_inputs(&self, cx: &Cx<'_>, g: &mut Inst, discrete: bool) -> Result<(), FmiError> {
        for k in 0..self.inputs.len() {
            if self.in_discrete[k] && !discrete {
                continue;
            }
            let v = cx.input(k)[0];
            if v.to_bits() != g.u_set[k].to_bits() {
                g.u[0] = v;
                g.inst.set(&self.in_one[k], &g.u[..1])?;
                g.u_set[k] = v;
            }
        }
        Ok(())
    }

    /// Model exchange: time, states and inputs into the FMU, each only if it differs from what the FMU
    /// was last given.
    fn set_continuous(&self, cx: &Cx<'_>, g: &mut Inst) -> Result<(), FmiError> {
        let t = cx.t();
        if t.to_bits() != g.t_set.to_bits() {
            g.inst.set_time(t)?;
            g.t_set = t;
        }
        if self.nx > 0 {
            let x = cx.x();
            if !g.x_known || x != &g.x_set[..] {
                g.inst.set_states(x)?;
                g.x_set.copy_from_slice(x);
                g.x_known = true;
            }
        }
        self.set_inputs(cx, g, false)
    }

    /// Whether a discrete input's value differs from what the FMU holds (model exchange: it is handed over
    /// in an event).
    fn discrete_inputs_changed(&self, cx: &Cx<'_>, g: &Inst) -> bool {
        (0..self.inputs.len())
            .any(|k| self.in_discrete[k] && cx.input(k)[0].to_bits() != g.u_set[k].to_bits())
    }
}

fn parse_start(s: &str) -> Option<f64> {
    match s.trim() {
        "true" => Some(1.0),
        "false" => Some(0.0),
        t => t.parse().ok(),
    }
}

impl Block for FmuBlock {
    fn new_run_state(&self) -> Option<Box<dyn Any + Send>> {
        Some(Box::new(RunInstance::default()))
    }

    fn interface(&self) -> Interface {
        let md = &self.fmu.md;
        let ins = self
            .inputs
            .iter()
            .zip(&self.feedthrough)
            .zip(&self.in_start)
            .map(|((&i, &ft), &start)| {
                let p = PortDecl::input(&port_name(&md.variables[i].name), Width::Fixed(1), ft);
                // An input with a start value may be left unconnected: it keeps that value (and the FMU
                // is never written it).
                if start.is_nan() {
                    p
                } else {
                    p.optional(vec![start])
                }
            })
            .collect();
        let outs = self
            .outputs
            .iter()
            .map(|&o| {
                let port = PortDecl::output(&port_name(&md.variables[o].name), Width::Fixed(1));
                // The inputs this output depends on, from the ModelStructure (states do not count here).
                match md
                    .outputs
                    .iter()
                    .find(|u| u.index == o)
                    .and_then(|u| u.deps.as_ref())
                {
                    None => port,
                    Some(d) => port.depending_on(
                        (0..self.inputs.len())
                            .filter(|&k| d.contains(&self.inputs[k]))
                            .collect(),
                    ),
                }
            })
            .collect();
        let mut f = Interface::new(ins, outs);
        for &(i, v) in &self.params {
            f = f.param(&md.variables[i].name, vec![v]);
        }
        match self.kind {
            Kind::CoSimulation => f.sample_time(SampleTime::Discrete {
                period: self.step,
                offset: 0.0,
            }),
            Kind::ModelExchange => f
                .sample_time(SampleTime::Continuous)
                .with_time_events()
                .with_major_steps(),
        }
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        let mut l = Layout::outputs(vec![1; self.outputs.len()]);
        match self.kind {
            Kind::CoSimulation => l = l.discrete("steps", 1),
            Kind::ModelExchange => {
                if self.nx > 0 {
                    l = l.continuous("x", self.nx);
                }
                // The FMU's event indicators, then one function that falls when the FMU asks for a step event.
                l = l
                    .zero_crossings((0..self.nz).map(|_| ZcDirection::Either))
                    .zero_crossings([ZcDirection::Falling]);
            }
        }
        Ok(l)
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        let md = &self.fmu.md;
        let once = match self.kind {
            Kind::CoSimulation => md.co_simulation.as_ref(),
            Kind::ModelExchange => md.model_exchange.as_ref(),
        }
        .is_some_and(|i| i.once_per_process);
        let err = |e: FmiError| BlockError::new(e.to_string());
        let lib = self.fmu.library(self.kind, once).map_err(err)?;
        let scratch = md.variables.len().max(1);
        let mut inst = Instance::new(
            md,
            &lib,
            &self.fmu.resources(),
            self.kind,
            &self.name,
            scratch,
        )
        .map_err(err)?;
        // Start values before initialisation mode (as the standard orders for inputs and states).
        if !self.starts.is_empty() {
            let v: Vec<f64> = self.starts.iter().map(|p| p.1).collect();
            inst.set(&self.start_set, &v).map_err(err)?;
        }
        // Parameters: only those the diagram gave or a run changed (FMPy writes nothing unless asked).
        let asked: Vec<usize> = (0..self.params.len())
            .filter(|&k| {
                self.param_given[k] || cx.scalar(k).to_bits() != self.param_start[k].to_bits()
            })
            .collect();
        if !asked.is_empty() {
            let idx: Vec<usize> = asked.iter().map(|&k| self.params[k].0).collect();
            let v: Vec<f64> = asked.iter().map(|&k| cx.scalar(k)).collect();
            inst.set(&VarSet::new(md, &idx), &v).map_err(err)?;
        }
        // The run's stop time, and for co-simulation the tolerance (the block's, else the
        // DefaultExperiment's), as FMPy passes them.
        let tol = match self.kind {
            Kind::CoSimulation => self.tolerance.or(md.experiment.tolerance),
            Kind::ModelExchange => None,
        };
        let stop = Some(cx.stop_time()).filter(|s| s.is_finite());
        inst.enter_initialization(cx.t(), stop, tol).map_err(err)?;
        inst.exit_initialization().map_err(err)?;
        let mut next_time = None;
        if self.kind == Kind::ModelExchange {
            let r = inst.event_iteration().map_err(err)?;
            next_time = r.next_time;
            if self.nx > 0 {
                inst.states(s.x).map_err(err)?;
            }
        }
        let g = Inst {
            inst,
            u: vec![0.0; self.inputs.len().max(1)],
            u_set: self.in_start.clone(),
            t_set: f64::NAN,
            // The states the FMU was initialised to are the states it holds.
            x_set: s.x.to_vec(),
            x_known: self.kind == Kind::ModelExchange && self.nx > 0,
            next_time,
            step_event: false,
            pending: None,
        };
        let mut state = cx.run_state::<RunInstance>().ok_or_else(|| {
            BlockError::new(format!(
                "FMU `{}`: the context holds no instance slot",
                self.name
            ))
        })?;
        // A reused context's last instance was freed in `terminate`; one left by an aborted run goes now.
        state.0 = Some(g);
        Ok(())
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        if self.outputs.is_empty() {
            return Ok(());
        }
        self.with(cx, |g| {
            match self.kind {
                Kind::ModelExchange => self.set_continuous(cx, g)?,
                Kind::CoSimulation => {
                    if self.feedthrough.iter().any(|&f| f) {
                        self.set_inputs(cx, g, true)?;
                    }
                }
            }
            g.inst.get(&self.out_set, y.all())
        })
    }

    fn derivatives(&self, cx: &Cx<'_>, dx: &mut [f64]) -> Result<(), BlockError> {
        if self.nx == 0 {
            return Ok(());
        }
        self.with(cx, |g| {
            self.set_continuous(cx, g)?;
            g.inst.derivatives(dx)
        })
    }

    fn zero_crossings(&self, cx: &Cx<'_>, z: &mut [f64]) {
        let mut state = cx.run_state::<RunInstance>();
        let Some(g) = state.as_mut().and_then(|s| s.0.as_mut()) else {
            return;
        };
        let n = self.nz;
        z[n] = if g.step_event { -1.0 } else { 1.0 };
        let r = if n == 0 {
            Ok(())
        } else {
            self.set_continuous(cx, g)
                .and_then(|()| g.inst.indicators(&mut z[..n]))
        };
        if let Err(e) = r {
            z.fill(f64::NAN);
            g.pending = Some(e);
        }
    }

    fn next_time_event(&self, cx: &Cx<'_>) -> Option<f64> {
        cx.run_state::<RunInstance>()?.0.as_ref()?.next_time
    }

    fn event(&self, cx: &Cx<'_>, _ev: &Event<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        if self.kind != Kind::ModelExchange {
            return Ok(());
        }
        self.with(cx, |g| {
            let t = cx.t();
            if t.to_bits() != g.t_set.to_bits() {
                g.inst.set_time(t)?;
                g.t_set = t;
            }
            if self.nx > 0 && (!g.x_known || s.x != &g.x_set[..]) {
                g.inst.set_states(s.x)?;
                g.x_set.copy_from_slice(s.x);
                g.x_known = true;
            }
            self.set_inputs(cx, g, false)?;
            g.inst.enter_event_mode()?;
            // Discrete inputs go in now, in event mode, as the standard allows.
            self.set_inputs(cx, g, true)?;
            let r = g.inst.event_iteration()?;
            g.next_time = r.next_time;
            g.step_event = false;
            if r.states_changed && self.nx > 0 {
                // The FMU's new states: what it holds now.
                g.inst.states(s.x)?;
                g.x_set.copy_from_slice(s.x);
            }
            Ok(())
        })
    }

    fn major_step(&self, cx: &Cx<'_>, _work: &mut [f64]) -> Result<(), BlockError> {
        if self.kind != Kind::ModelExchange {
            return Ok(());
        }
        self.with(cx, |g| {
            self.set_continuous(cx, g)?;
            // A step event, or a discrete input that changed (it may be set only in event mode): the extra
            // zero-crossing function falls, and the engine handles the event at the start of the next step
            // (within its zero-crossing tolerance of now), where the states may be reinitialised.
            if g.inst.completed_step()? || self.discrete_inputs_changed(cx, g) {
                g.step_event = true;
            }
            Ok(())
        })
    }

    fn update(&self, cx: &Cx<'_>, xd: &mut [f64]) -> Result<(), BlockError> {
        // Never past the stop time, which the FMU was given: the last step is shortened to end there, and
        // at the stop time itself there is none to take (nothing reads its outputs).
        let t = cx.t();
        let h = self.step.min(cx.stop_time() - t);
        if h <= 16.0 * f64::EPSILON * t.abs().max(1.0) {
            return Ok(());
        }
        self.with(cx, |g| {
            self.set_inputs(cx, g, true)?;
            g.inst.do_step(t, h)
        })?;
        xd[0] += 1.0;
        Ok(())
    }

    fn terminate(&self, cx: &Cx<'_>) {
        if let Some(mut state) = cx.run_state::<RunInstance>() {
            state.0 = None;
        }
    }
}
