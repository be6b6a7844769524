//! Discrete blocks: UnitDelay, ZeroOrderHold, DiscreteIntegrator, Quantizer, RateTransition.

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    Params, PortDoc, SampleTime, StateMut,
};

use glide_core::kernel::KernelBuilder;

use crate::{copy_of, expand_width, sample_time, sample_time_doc};

/// The discrete states from parameter 0, `initial` (one value for all, or one per state).
fn initial_states(cx: &Cx<'_>, s: &mut StateMut<'_>) {
    let x0 = cx.param(0);
    for (i, x) in s.xd.iter_mut().enumerate() {
        *x = crate::at(x0, i);
    }
}

/// `y[k] = x[k]`, `x[k+1] = u[k]`: delays its input by one sample.
#[derive(Debug, Clone)]
pub struct UnitDelay {
    /// Initial output (scalar or one per element).
    pub initial: Vec<f64>,
    /// Sample time; must resolve to a discrete rate.
    pub sample_time: SampleTime,
}

impl Block for UnitDelay {
    fn interface(&self) -> Interface {
        crate::siso(false)
            .sample_time(self.sample_time)
            .param("initial", self.initial.clone())
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        expand_width("`initial`", self.initial.len(), w[0])?;
        Ok(Layout::outputs(vec![w[0]]).discrete("x", w[0]))
    }

    fn assumed_input_widths(&self, _known: &[Option<usize>]) -> Option<Vec<usize>> {
        Some(vec![self.initial.len()])
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        initial_states(cx, s);
        Ok(())
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        for i in 0..kb.output_width(0) {
            let x = kb.discrete_state(i);
            kb.output(0, i, copy_of(kb, x));
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0).copy_from_slice(cx.xd());
        Ok(())
    }

    fn update(&self, cx: &Cx<'_>, xd: &mut [f64]) -> Result<(), BlockError> {
        xd.copy_from_slice(cx.input(0));
        Ok(())
    }
}

pub(crate) fn unit_delay_doc() -> BlockDoc {
    BlockDoc {
        category: "Discrete",
        summary: "Delays its input by one sample period: y[k] = u[k-1], y[0] = initial.",
        params: vec![
            ParamDoc {
                name: "initial",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "output before the first update",
                tunable: true,
                check: Check::Finite,
            },
            sample_time_doc("-1 (must resolve to discrete)"),
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n (inherited)",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "input one sample ago",
        }],
        sample_time: "discrete: give `sample_time` or drive it from a discrete block",
        feedthrough: "none",
        other_tunables: "",
    }
}

pub(crate) fn build_unit_delay(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let initial = p.vector_default("initial")?;
    if initial.is_empty() || initial.iter().any(|x| !x.is_finite()) {
        return Err(ParamError::param(
            "initial",
            p.span("initial"),
            "must be one or more finite numbers",
        ));
    }
    let st = sample_time(p, SampleTime::Inherited)?;
    if matches!(st, SampleTime::Continuous | SampleTime::Constant) {
        return Err(ParamError::param(
            "sample_time",
            p.span("sample_time"),
            "a unit delay needs a discrete sample time",
        ));
    }
    Ok(Box::new(UnitDelay {
        initial,
        sample_time: st,
    }))
}

/// Samples its input at each hit and holds it until the next.
#[derive(Debug, Clone)]
pub struct ZeroOrderHold {
    /// Sample time; must be discrete.
    pub sample_time: SampleTime,
}

impl Block for ZeroOrderHold {
    fn interface(&self) -> Interface {
        crate::siso(true).sample_time(self.sample_time)
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        for i in 0..kb.output_width(0) {
            let u = kb.input(0, i);
            kb.output(0, i, copy_of(kb, u));
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0).copy_from_slice(cx.input(0));
        Ok(())
    }
}

pub(crate) fn zoh_doc() -> BlockDoc {
    BlockDoc {
        category: "Discrete",
        summary: "Zero-order hold: samples its input at every sample hit and holds the value in between.",
        params: vec![sample_time_doc("required, discrete")],
        inputs: vec![PortDoc {
            name: "u",
            width: "n (inherited)",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "held sample",
        }],
        sample_time: "discrete",
        feedthrough: "u (at sample hits)",
        other_tunables: "",
    }
}

pub(crate) fn build_zoh(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    match p.sample_time_or("sample_time", SampleTime::Inherited)? {
        st @ SampleTime::Discrete { .. } => Ok(Box::new(ZeroOrderHold { sample_time: st })),
        _ => Err(ParamError::param(
            "sample_time",
            p.span("sample_time"),
            "a zero-order hold needs a discrete sample time, e.g. `sample_time: 0.001`",
        )),
    }
}

/// Integration method of the discrete integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntegrationMethod {
    /// `y[k] = x[k]`, `x[k+1] = x[k] + K T u[k]`.
    ForwardEuler,
    /// `y[k] = x[k] + K T u[k]`, `x[k+1] = y[k]`.
    BackwardEuler,
    /// `y[k] = x[k] + K T/2 u[k]`, `x[k+1] = y[k] + K T/2 u[k]`.
    Trapezoidal,
}

impl IntegrationMethod {
    /// Parses `forward_euler`, `backward_euler`, `trapezoidal` (also `fe`, `be`, `tr`).
    pub fn parse(p: &Params, name: &str) -> Result<IntegrationMethod, ParamError> {
        Ok(
            match p.choice(
                name,
                &[
                    "forward_euler",
                    "backward_euler",
                    "trapezoidal",
                    "fe",
                    "be",
                    "tr",
                ],
                "forward_euler",
            )? {
                "backward_euler" | "be" => IntegrationMethod::BackwardEuler,
                "trapezoidal" | "tr" => IntegrationMethod::Trapezoidal,
                _ => IntegrationMethod::ForwardEuler,
            },
        )
    }

    /// The share of the current input that reaches the output in the same sample: 0, 1 or 1/2.
    pub fn direct(self) -> f64 {
        match self {
            IntegrationMethod::ForwardEuler => 0.0,
            IntegrationMethod::BackwardEuler => 1.0,
            IntegrationMethod::Trapezoidal => 0.5,
        }
    }
}

/// Discrete-time integrator `K T / (z - 1)` (forward Euler), `K T z / (z - 1)` (backward Euler) or
/// `K T/2 (z + 1) / (z - 1)` (trapezoidal); the state starts at `initial`.
#[derive(Debug, Clone)]
pub struct DiscreteIntegrator {
    /// Method.
    pub method: IntegrationMethod,
    /// Gain K.
    pub gain: f64,
    /// Initial state.
    pub initial: Vec<f64>,
    /// Sample time (discrete).
    pub sample_time: SampleTime,
}

impl DiscreteIntegrator {
    fn period(&self) -> f64 {
        match self.sample_time {
            SampleTime::Discrete { period, .. } => period,
            _ => f64::NAN,
        }
    }
}

impl Block for DiscreteIntegrator {
    fn interface(&self) -> Interface {
        let ft = self.method != IntegrationMethod::ForwardEuler;
        crate::siso(ft)
            .sample_time(self.sample_time)
            .param("gain", vec![self.gain])
            .param("initial", self.initial.clone())
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        expand_width("`initial`", self.initial.len(), w[0])?;
        Ok(Layout::outputs(vec![w[0]]).discrete("x", w[0]))
    }

    fn assumed_input_widths(&self, _known: &[Option<usize>]) -> Option<Vec<usize>> {
        Some(vec![self.initial.len()])
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        let x0 = cx.param(1);
        for (i, x) in s.xd.iter_mut().enumerate() {
            *x = crate::at(x0, i);
        }
        Ok(())
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let kt = cx.scalar(0) * self.period() * self.method.direct();
        let (x, u) = (cx.xd(), cx.input(0));
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            *yi = x[i] + kt * u[i];
        }
        Ok(())
    }

    fn update(&self, cx: &Cx<'_>, xd: &mut [f64]) -> Result<(), BlockError> {
        let kt = cx.scalar(0) * self.period();
        let u = cx.input(0);
        for (i, x) in xd.iter_mut().enumerate() {
            *x += kt * u[i];
        }
        Ok(())
    }
}

pub(crate) fn discrete_integrator_doc() -> BlockDoc {
    BlockDoc {
        category: "Discrete",
        summary: "Discrete-time integrator K T/(z-1) (forward Euler), K T z/(z-1) (backward Euler) or \
                  K T/2 (z+1)/(z-1) (trapezoidal), with the state starting at `initial`.",
        params: vec![
            ParamDoc {
                name: "method",
                kind: "string",
                default: "\"forward_euler\"",
                units: "",
                meaning: "forward_euler, backward_euler or trapezoidal",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "gain",
                kind: "number",
                default: "1",
                units: "",
                meaning: "gain K",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "initial",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "initial state",
                tunable: true,
                check: Check::Finite,
            },
            sample_time_doc("required, discrete"),
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the integral",
        }],
        sample_time: "discrete",
        feedthrough: "u for backward Euler and trapezoidal",
        other_tunables: "",
    }
}

pub(crate) fn build_discrete_integrator(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let method = IntegrationMethod::parse(p, "method")?;
    let st = match p.sample_time_or("sample_time", SampleTime::Inherited)? {
        st @ SampleTime::Discrete { .. } => st,
        _ => {
            return Err(ParamError::param(
                "sample_time",
                p.span("sample_time"),
                "a discrete integrator needs a discrete sample time",
            ));
        }
    };
    let initial = p.vector_default("initial")?;
    if initial.is_empty() || initial.iter().any(|x| !x.is_finite()) {
        return Err(ParamError::param(
            "initial",
            p.span("initial"),
            "must be one or more finite numbers",
        ));
    }
    Ok(Box::new(DiscreteIntegrator {
        method,
        gain: p.number_default("gain")?,
        initial,
        sample_time: st,
    }))
}

/// Rounds its input to a multiple of `interval`.
#[derive(Debug, Clone)]
pub struct Quantizer {
    /// Quantization interval (> 0).
    pub interval: f64,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Quantizer {
    fn interface(&self) -> Interface {
        crate::siso(true)
            .sample_time(self.sample_time)
            .param("interval", vec![self.interval])
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let q = cx.scalar(0);
        for (yi, ui) in y.port(0).iter_mut().zip(cx.input(0)) {
            *yi = q * (ui / q).round();
        }
        Ok(())
    }
}

pub(crate) fn quantizer_doc() -> BlockDoc {
    BlockDoc {
        category: "Discrete",
        summary: "Rounds its input to the nearest multiple of `interval` (ties away from zero).",
        params: vec![
            ParamDoc {
                name: "interval",
                kind: "number",
                default: "0.5",
                units: "",
                meaning: "quantization step",
                tunable: true,
                check: Check::Positive,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "quantized input",
        }],
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_quantizer(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let interval = p.number_default("interval")?;
    Ok(Box::new(Quantizer {
        interval,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// Moves a signal between rates deterministically (Simulink's Rate Transition, data integrity and
/// determinism on): at its own rate, the slower of the two, it either samples its input and holds it
/// (`hold`: a fast signal read by a slow block, or a slow signal read without delay), or outputs what it
/// sampled one period before (`delay`: a slow signal handed to a fast block a whole slow period late,
/// as a real-time multitasking system must).
#[derive(Debug, Clone)]
pub struct RateTransition {
    /// Output the previous hit's sample (else the current one).
    pub delay: bool,
    /// Output before the first sample arrives, with `delay` (scalar or one per element).
    pub initial: Vec<f64>,
    /// Sample time; must be discrete.
    pub sample_time: SampleTime,
}

impl Block for RateTransition {
    fn interface(&self) -> Interface {
        crate::siso(!self.delay)
            .sample_time(self.sample_time)
            .param("initial", self.initial.clone())
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        expand_width("`initial`", self.initial.len(), w[0])?;
        let l = Layout::outputs(vec![w[0]]);
        Ok(if self.delay { l.discrete("x", w[0]) } else { l })
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        initial_states(cx, s);
        Ok(())
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        if self.delay {
            y.port(0).copy_from_slice(cx.xd());
        } else {
            y.port(0).copy_from_slice(cx.input(0));
        }
        Ok(())
    }

    fn update(&self, cx: &Cx<'_>, xd: &mut [f64]) -> Result<(), BlockError> {
        xd.copy_from_slice(cx.input(0));
        Ok(())
    }
}

pub(crate) fn rate_transition_doc() -> BlockDoc {
    BlockDoc {
        category: "Discrete",
        summary: "Moves a signal between sample rates deterministically (Simulink's Rate Transition). It runs at \
                  its own discrete rate, which should be the slower of the two: `mode: \"hold\"` samples the \
                  input at each hit and holds it (fast to slow, or slow to fast without delay); `mode: \
                  \"delay\"` outputs the sample of the previous hit, `initial` before it (slow to fast with the \
                  one-period delay a multitasking real-time target needs). Glide runs every rate in one \
                  thread, so data integrity needs no buffers; the choice is only about timing.",
        params: vec![
            ParamDoc {
                name: "mode",
                kind: "string",
                default: "\"hold\"",
                units: "",
                meaning: "hold or delay",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "initial",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "output before the first sample, with delay",
                tunable: true,
                check: Check::Finite,
            },
            sample_time_doc("required, discrete"),
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "the signal at its rate",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the signal at the block's rate",
        }],
        sample_time: "discrete",
        feedthrough: "u with hold, none with delay",
        other_tunables: "",
    }
}

pub(crate) fn build_rate_transition(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let delay = p.choice_default("mode", &["hold", "delay"])? == "delay";
    let sample_time = match p.sample_time_or("sample_time", SampleTime::Inherited)? {
        st @ SampleTime::Discrete { .. } => st,
        _ => {
            return Err(ParamError::param(
                "sample_time",
                p.span("sample_time"),
                "a rate transition needs the discrete rate it runs at (the slower one), e.g. `sample_time: 0.01`",
            ));
        }
    };
    Ok(Box::new(RateTransition {
        delay,
        initial: p.vector_default("initial")?,
        sample_time,
    }))
}
