//! Continuous blocks: Integrator with limits, external reset and external initial condition.

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Event, Interface, Layout, Outputs, ParamDoc,
    ParamError, Params, PortDecl, PortDoc, SampleTime, StateMut, Tangent, Width, ZcDirection,
};

use glide_core::kernel::KernelBuilder;

use crate::{at, copy_of, expand_width};

/// When an external reset fires.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reset {
    /// No reset port.
    None,
    /// The reset signal crosses zero upwards.
    Rising,
    /// The reset signal crosses zero downwards.
    Falling,
    /// Either.
    Either,
}

/// `dx/dt = u`, `y = x`, with optional saturation limits, external reset and external initial condition
/// (Simulink's Integrator block).
#[derive(Debug, Clone)]
pub struct Integrator {
    /// Initial condition (scalar or one per element).
    pub initial: Vec<f64>,
    /// Upper limits (`inf` for none).
    pub upper: Vec<f64>,
    /// Lower limits (`-inf` for none).
    pub lower: Vec<f64>,
    /// External reset.
    pub reset: Reset,
    /// Whether the value after a reset comes from the `x0` input port.
    pub external_ic: bool,
}

impl Integrator {
    /// A plain integrator from `x0`.
    pub fn new(x0: f64) -> Self {
        Integrator {
            initial: vec![x0],
            upper: vec![f64::INFINITY],
            lower: vec![f64::NEG_INFINITY],
            reset: Reset::None,
            external_ic: false,
        }
    }

    #[inline]
    fn has_upper(&self) -> bool {
        self.upper.iter().any(|v| v.is_finite())
    }

    #[inline]
    fn has_lower(&self) -> bool {
        self.lower.iter().any(|v| v.is_finite())
    }

    fn reset_port(&self) -> Option<usize> {
        (self.reset != Reset::None).then_some(1)
    }

    fn ic_port(&self) -> Option<usize> {
        self.external_ic
            .then_some(1 + usize::from(self.reset != Reset::None))
    }
}

impl Block for Integrator {
    fn interface(&self) -> Interface {
        let mut ins = vec![PortDecl::input("u", Width::Inherited, false)];
        if self.reset != Reset::None {
            ins.push(PortDecl::input("reset", Width::Inherited, false));
        }
        if self.external_ic {
            ins.push(PortDecl::input("x0", Width::Inherited, false));
        }
        Interface::new(ins, vec![PortDecl::output("y", Width::Inherited)])
            .sample_time(SampleTime::Continuous)
            .param("initial", self.initial.clone())
            .param("upper", self.upper.clone())
            .param("lower", self.lower.clone())
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w[0];
        expand_width("`initial`", self.initial.len(), n)?;
        expand_width("`upper`", self.upper.len(), n)?;
        expand_width("`lower`", self.lower.len(), n)?;
        if let Some(p) = self.reset_port() {
            expand_width("the `reset` input", w[p], n)?;
        }
        if let Some(p) = self.ic_port() {
            expand_width("the `x0` input", w[p], n)?;
        }
        let mut zc = Vec::new();
        if self.has_upper() {
            zc.extend(std::iter::repeat_n(ZcDirection::Rising, n));
        }
        if self.has_lower() {
            zc.extend(std::iter::repeat_n(ZcDirection::Falling, n));
        }
        if let Some(p) = self.reset_port() {
            let d = match self.reset {
                Reset::Rising => ZcDirection::Rising,
                Reset::Falling => ZcDirection::Falling,
                _ => ZcDirection::Either,
            };
            zc.extend(std::iter::repeat_n(d, w[p]));
        }
        Ok(Layout::outputs(vec![n])
            .continuous("x", n)
            .zero_crossings(zc))
    }

    fn assumed_input_widths(&self, _known: &[Option<usize>]) -> Option<Vec<usize>> {
        let n = self
            .initial
            .len()
            .max(self.upper.len())
            .max(self.lower.len());
        let mut w = vec![n];
        if self.reset_port().is_some() {
            w.push(n);
        }
        if self.ic_port().is_some() {
            w.push(n);
        }
        Some(w)
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        let (x0, up, lo) = (cx.param(0), cx.param(1), cx.param(2));
        for (i, x) in s.x.iter_mut().enumerate() {
            *x = at(x0, i).clamp(at(lo, i), at(up, i).max(at(lo, i)));
        }
        Ok(())
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        // Without limits: `y = x` and `ẋ = u` (the limited integrator's clamp and stop are left to the
        // block).
        if self.has_upper() || self.has_lower() {
            return;
        }
        for i in 0..kb.n_states() {
            let (x, u) = (kb.state(i), kb.input(0, i));
            kb.output(0, i, copy_of(kb, x));
            kb.derivative(i, copy_of(kb, u));
        }
    }

    #[inline]
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let x = cx.x();
        if !self.has_upper() && !self.has_lower() {
            for (yi, xi) in y.port(0).iter_mut().zip(x) {
                *yi = *xi;
            }
            return Ok(());
        }
        let (up, lo) = (cx.param(1), cx.param(2));
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            *yi = x[i].min(at(up, i)).max(at(lo, i));
        }
        Ok(())
    }

    #[inline]
    fn derivatives(&self, cx: &Cx<'_>, dx: &mut [f64]) -> Result<(), BlockError> {
        let u = cx.input(0);
        if !self.has_upper() && !self.has_lower() {
            for (d, ui) in dx.iter_mut().zip(u) {
                *d = *ui;
            }
            return Ok(());
        }
        let (up, lo) = (cx.param(1), cx.param(2));
        let x = cx.x();
        for (i, d) in dx.iter_mut().enumerate() {
            let ui = u[i];
            *d = if (x[i] >= at(up, i) && ui > 0.0) || (x[i] <= at(lo, i) && ui < 0.0) {
                0.0
            } else {
                ui
            };
        }
        Ok(())
    }

    fn tangent(&self, cx: &Cx<'_>, t: &Tangent<'_>, dy: &mut Outputs<'_>, ddx: &mut [f64]) -> bool {
        // y = x (clamped to the limits: 1 inside, 0 at a limit), x' = u (0 where a limit holds it).
        let (x, u, dx, du) = (cx.x(), cx.input(0), t.x(), t.input(0));
        let limited = self.has_upper() || self.has_lower();
        let (up, lo) = if limited {
            (cx.param(1), cx.param(2))
        } else {
            (&[f64::INFINITY][..], &[f64::NEG_INFINITY][..])
        };
        for (i, yi) in dy.port(0).iter_mut().enumerate() {
            let inside = x[i] < at(up, i) && x[i] > at(lo, i);
            *yi = if inside || !limited { dx[i] } else { 0.0 };
        }
        for (i, d) in ddx.iter_mut().enumerate() {
            let held = (x[i] >= at(up, i) && u[i] > 0.0) || (x[i] <= at(lo, i) && u[i] < 0.0);
            *d = if held { 0.0 } else { du[i] };
        }
        true
    }

    fn zero_crossings(&self, cx: &Cx<'_>, z: &mut [f64]) {
        let x = cx.x();
        let n = x.len();
        let mut k = 0;
        if self.has_upper() {
            for i in 0..n {
                z[k] = x[i] - at(cx.param(1), i);
                k += 1;
            }
        }
        if self.has_lower() {
            for i in 0..n {
                z[k] = x[i] - at(cx.param(2), i);
                k += 1;
            }
        }
        if let Some(p) = self.reset_port() {
            for &r in cx.input(p) {
                z[k] = r;
                k += 1;
            }
        }
    }

    fn event(&self, cx: &Cx<'_>, ev: &Event<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        let n = s.x.len();
        let (up, lo) = (cx.param(1), cx.param(2));
        let mut k = 0;
        let limit = |k: &mut usize, s: &mut StateMut<'_>| {
            for i in 0..n {
                if ev.crossings[*k].is_some() {
                    s.x[i] = s.x[i].clamp(at(lo, i), at(up, i));
                }
                *k += 1;
            }
        };
        if self.has_upper() {
            limit(&mut k, s);
        }
        if self.has_lower() {
            limit(&mut k, s);
        }
        if let Some(p) = self.reset_port() {
            let w = cx.input(p).len();
            let fired = |i: usize| ev.crossings[k + if w == 1 { 0 } else { i }].is_some();
            let ic = match self.ic_port() {
                Some(q) => cx.input(q),
                None => cx.param(0),
            };
            for i in 0..n {
                if fired(i) {
                    s.x[i] = at(ic, i).clamp(at(lo, i), at(up, i));
                }
            }
        }
        Ok(())
    }
}

pub(crate) fn integrator_doc() -> BlockDoc {
    BlockDoc {
        category: "Continuous",
        summary: "Integrates its input: dx/dt = u, y = x. Optional saturation limits hold the state at a limit \
                  while the input pushes outward (limit hits are located as zero crossings). An external reset \
                  (`reset: \"rising\" | \"falling\" | \"either\"`) adds a `reset` port; when that signal crosses \
                  zero the state is set to `initial`, or to the `x0` input when `ic_source: \"external\"` (at the \
                  start time `initial` applies).",
        params: vec![
            ParamDoc {
                name: "initial",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "initial condition",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "upper",
                kind: "number or vector",
                default: "inf",
                units: "",
                meaning: "upper saturation limit (whether a limit exists is fixed at load)",
                tunable: true,
                check: Check::NotNan,
            },
            ParamDoc {
                name: "lower",
                kind: "number or vector",
                default: "-inf",
                units: "",
                meaning: "lower saturation limit (whether a limit exists is fixed at load)",
                tunable: true,
                check: Check::NotNan,
            },
            ParamDoc {
                name: "reset",
                kind: "string",
                default: "\"none\"",
                units: "",
                meaning: "none, rising, falling or either",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "ic_source",
                kind: "string",
                default: "\"internal\"",
                units: "",
                meaning: "internal or external (adds the x0 port)",
                tunable: false,
                check: Check::Any,
            },
        ],
        inputs: vec![
            PortDoc {
                name: "u",
                width: "n (inherited)",
                meaning: "the derivative",
            },
            PortDoc {
                name: "reset",
                width: "1 or n",
                meaning: "reset trigger (only with `reset`)",
            },
            PortDoc {
                name: "x0",
                width: "1 or n",
                meaning: "value after a reset (only with ic_source external)",
            },
        ],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the state",
        }],
        sample_time: "continuous",
        feedthrough: "none",
        other_tunables: "",
    }
}

pub(crate) fn build_integrator(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let initial = p.vector_default("initial")?;
    let upper = p.vector_default("upper")?;
    let lower = p.vector_default("lower")?;
    for (n, v) in [("initial", &initial), ("upper", &upper), ("lower", &lower)] {
        if v.is_empty() || v.iter().any(|x| x.is_nan()) {
            return Err(ParamError::param(
                n,
                p.span(n),
                "must be one or more numbers",
            ));
        }
    }
    if initial.iter().any(|x| !x.is_finite()) {
        return Err(ParamError::param(
            "initial",
            p.span("initial"),
            "must be finite",
        ));
    }
    let n = initial.len().max(upper.len()).max(lower.len());
    for i in 0..n {
        if at(&lower, i.min(lower.len() - 1)) > at(&upper, i.min(upper.len() - 1)) {
            return Err(ParamError::param(
                "lower",
                p.span("lower"),
                "must not exceed `upper`",
            ));
        }
    }
    let reset = match p.choice_default("reset", &["none", "rising", "falling", "either"])? {
        "rising" => Reset::Rising,
        "falling" => Reset::Falling,
        "either" => Reset::Either,
        _ => Reset::None,
    };
    let external_ic = p.choice_default("ic_source", &["internal", "external"])? == "external";
    if external_ic && reset == Reset::None {
        return Err(ParamError::param(
            "ic_source",
            p.span("ic_source"),
            "an external initial condition is read at resets; set `reset` too",
        ));
    }
    Ok(Box::new(Integrator {
        initial,
        upper,
        lower,
        reset,
        external_ic,
    }))
}

/// The time derivative of its input, estimated from the last major step: `(u(t) - u(t_prev)) / (t - t_prev)`,
/// as Simulink's Derivative block (0 at the start).
#[derive(Debug, Clone, Default)]
pub struct Derivative;

impl Block for Derivative {
    fn interface(&self) -> Interface {
        crate::siso(true)
            .sample_time(SampleTime::Continuous)
            .with_major_steps()
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![w[0]]).work(w[0] + 2))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let u = cx.input(0);
        let w = cx.work();
        let n = u.len();
        let (t_prev, started) = (w[n], w[n + 1] > 0.5);
        let dt = cx.t() - t_prev;
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            *yi = if started && dt > 0.0 {
                (u[i] - w[i]) / dt
            } else {
                0.0
            };
        }
        Ok(())
    }

    fn major_step(&self, cx: &Cx<'_>, work: &mut [f64]) -> Result<(), BlockError> {
        let u = cx.input(0);
        let n = u.len();
        work[..n].copy_from_slice(u);
        work[n] = cx.t();
        work[n + 1] = 1.0;
        Ok(())
    }
}

pub(crate) fn derivative_doc() -> BlockDoc {
    BlockDoc {
        category: "Continuous",
        summary: "Approximates du/dt by the difference quotient since the last major step (Simulink's \
                  Derivative block); 0 at the start. Exact for inputs linear in time.",
        params: vec![],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "du/dt estimate",
        }],
        sample_time: "continuous",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_derivative(_p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Derivative))
}

/// Delays its input by `delay` seconds: a ring buffer of `(t, u)` samples taken at major steps, read with
/// linear interpolation at `t - delay`; `initial` before the delay has elapsed.
#[derive(Debug, Clone)]
pub struct TransportDelay {
    /// Delay in s (> 0).
    pub delay: f64,
    /// Output before `t - delay` reaches the start time.
    pub initial: f64,
    /// Buffer capacity in samples.
    pub capacity: usize,
}

impl TransportDelay {
    /// Work layout: [count, head, then capacity rows of (t, u...)].
    fn row(&self, w: &[f64], n: usize, k: usize) -> usize {
        // k-th oldest sample.
        let count = w[0] as usize;
        let head = w[1] as usize;
        let idx = (head + self.capacity - count + k) % self.capacity;
        2 + idx * (n + 1)
    }
}

impl Block for TransportDelay {
    fn interface(&self) -> Interface {
        crate::siso(false)
            .sample_time(SampleTime::Continuous)
            .with_major_steps()
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![w[0]]).work(2 + self.capacity * (w[0] + 1)))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let w = cx.work();
        let y = y.port(0);
        let n = y.len();
        let count = w[0] as usize;
        let target = cx.t() - self.delay;
        if count == 0 || target < w[self.row(w, n, 0)] {
            y.fill(self.initial);
            return Ok(());
        }
        // Binary search for the last sample at or before the target.
        let (mut lo, mut hi) = (0, count - 1);
        if target >= w[self.row(w, n, hi)] {
            let r = self.row(w, n, hi);
            y.copy_from_slice(&w[r + 1..r + 1 + n]);
            return Ok(());
        }
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if w[self.row(w, n, mid)] <= target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (a, b) = (self.row(w, n, lo), self.row(w, n, hi));
        let f = (target - w[a]) / (w[b] - w[a]);
        for i in 0..n {
            y[i] = w[a + 1 + i] + f * (w[b + 1 + i] - w[a + 1 + i]);
        }
        Ok(())
    }

    fn major_step(&self, cx: &Cx<'_>, work: &mut [f64]) -> Result<(), BlockError> {
        let u = cx.input(0);
        let n = u.len();
        let count = work[0] as usize;
        if count == self.capacity {
            // The oldest sample is about to be overwritten: it must no longer be needed.
            let second = self.row(work, n, 1.min(count - 1));
            if work[second] > cx.t() - self.delay {
                return Err(BlockError::new(format!(
                    "the delay buffer of {} samples holds less than the {} s delay at this step size; raise `buffer`",
                    self.capacity, self.delay
                )));
            }
        }
        if count > 0 && work[self.row(work, n, count - 1)] >= cx.t() {
            return Ok(()); // the same major time again (events): keep the first sample
        }
        let head = work[1] as usize;
        let r = 2 + head * (n + 1);
        work[r] = cx.t();
        work[r + 1..r + 1 + n].copy_from_slice(u);
        work[1] = ((head + 1) % self.capacity) as f64;
        work[0] = (count + 1).min(self.capacity) as f64;
        Ok(())
    }
}

pub(crate) fn transport_delay_doc() -> BlockDoc {
    BlockDoc {
        category: "Continuous",
        summary: "Delays its input by `delay` seconds: y(t) = u(t - delay), linearly interpolated between the \
                  samples taken at major steps, and `initial` until the delay has elapsed. The buffer holds \
                  `buffer` samples; a run whose steps are too small for it fails with a clear message.",
        params: vec![
            ParamDoc {
                name: "delay",
                kind: "number",
                default: "1",
                units: "s",
                meaning: "the delay, > 0",
                tunable: false,
                check: Check::Positive,
            },
            ParamDoc {
                name: "initial",
                kind: "number",
                default: "0",
                units: "",
                meaning: "output before the delay has elapsed",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "buffer",
                kind: "whole number",
                default: "4096",
                units: "samples",
                meaning: "buffer capacity",
                tunable: false,
                check: Check::Whole,
            },
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "delayed input",
        }],
        sample_time: "continuous",
        feedthrough: "none",
        other_tunables: "",
    }
}

pub(crate) fn build_transport_delay(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let delay = p.number_default("delay")?;
    let capacity = p.count_default("buffer")?;
    if !(2..=10_000_000).contains(&capacity) {
        return Err(ParamError::param(
            "buffer",
            p.span("buffer"),
            format!("must be between 2 and 10 000 000, got {capacity}"),
        ));
    }
    Ok(Box::new(TransportDelay {
        delay,
        initial: p.number_default("initial")?,
        capacity,
    }))
}
