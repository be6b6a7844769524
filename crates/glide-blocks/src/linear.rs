//! Linear time-invariant blocks: StateSpace, TransferFunction, FirstOrderLag (continuous), and
//! DiscreteStateSpace, DiscreteTransferFunction, DiscreteFilter (discrete), all on one state-space core;
//! transfer functions are realised in controllable canonical form.

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    Params, PortDecl, PortDoc, SampleTime, StateMut, Tangent, Width,
};

use glide_core::kernel::{Affine, KernelBuilder, Post};

use crate::{copy_of, sample_time, sample_time_doc};

/// `x' = A x + B u, y = C x + D u` (continuous) or `x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]`
/// (discrete), matrices row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Lti {
    /// States.
    pub n: usize,
    /// Inputs.
    pub m: usize,
    /// Outputs.
    pub p: usize,
    /// n × n.
    pub a: Vec<f64>,
    /// n × m.
    pub b: Vec<f64>,
    /// p × n.
    pub c: Vec<f64>,
    /// p × m.
    pub d: Vec<f64>,
    /// Initial state (n).
    pub x0: Vec<f64>,
    /// Whether `A` is in companion form (ones above the diagonal, a dense last row) and `B = e_n`, as
    /// `from_tf` builds it: the derivative then needs only the last row.
    pub companion: bool,
}

impl Lti {
    /// The controllable canonical realisation of `num(s) / den(s)` (coefficients in descending powers);
    /// improper or degenerate transfer functions are errors.
    pub fn from_tf(num: &[f64], den: &[f64]) -> Result<Lti, String> {
        let den: Vec<f64> = den.iter().copied().skip_while(|&x| x == 0.0).collect();
        let num: Vec<f64> = num.iter().copied().skip_while(|&x| x == 0.0).collect();
        if den.is_empty() {
            return Err("the denominator is zero".into());
        }
        if num.len() > den.len() {
            return Err(format!(
                "improper transfer function: numerator degree {} exceeds denominator degree {}",
                num.len() - 1,
                den.len() - 1
            ));
        }
        let n = den.len() - 1;
        let lead = den[0];
        let d: Vec<f64> = den.iter().map(|x| x / lead).collect();
        let mut c = vec![0.0; n + 1 - num.len()];
        c.extend(num.iter().map(|x| x / lead));
        // Companion form: x_j' = x_{j+1}, x_n' = -Σ d_k x_{n+1-k} + u; y = c0 u + Σ (c_k - c0 d_k) x_{n+1-k}.
        let mut a = vec![0.0; n * n];
        for j in 0..n.saturating_sub(1) {
            a[j * n + j + 1] = 1.0;
        }
        for k in 1..=n {
            if n > 0 {
                a[(n - 1) * n + (n - k)] = -d[k];
            }
        }
        let mut b = vec![0.0; n];
        if n > 0 {
            b[n - 1] = 1.0;
        }
        let cm: Vec<f64> = (0..n).map(|j| c[n - j] - c[0] * d[n - j]).collect();
        Ok(Lti {
            n,
            m: 1,
            p: 1,
            a,
            b,
            c: cm,
            d: vec![c[0]],
            x0: vec![0.0; n],
            companion: true,
        })
    }

    /// Reads `A`, `B`, `C`, `D` (and `initial`) from parameters, checking their shapes.
    pub fn from_params(p: &Params) -> Result<Lti, ParamError> {
        let get = |name: &str| {
            p.matrix(name)?
                .ok_or_else(|| ParamError::param(name, None, "is required but missing"))
        };
        let (ar, ac, a) = get("A")?;
        if ar != ac {
            return Err(ParamError::param(
                "A",
                p.span("A"),
                format!("must be square, got {ar}×{ac}"),
            ));
        }
        let n = ar;
        let (br, m, b) = get("B")?;
        if br != n {
            return Err(ParamError::param(
                "B",
                p.span("B"),
                format!("must have {n} rows (as A), got {br}"),
            ));
        }
        let (pr, cc, c) = get("C")?;
        if cc != n {
            return Err(ParamError::param(
                "C",
                p.span("C"),
                format!("must have {n} columns (as A), got {cc}"),
            ));
        }
        let (dr, dc, d) = match p.matrix("D")? {
            Some(v) => v,
            None => (pr, m, vec![0.0; pr * m]),
        };
        if (dr, dc) != (pr, m) && !(dr * dc == 1 && d[0] == 0.0) {
            return Err(ParamError::param(
                "D",
                p.span("D"),
                format!("must be {pr}×{m} (rows of C × columns of B), got {dr}×{dc}"),
            ));
        }
        let d = if (dr, dc) == (pr, m) {
            d
        } else {
            vec![0.0; pr * m]
        };
        if a.iter()
            .chain(&b)
            .chain(&c)
            .chain(&d)
            .any(|v| !v.is_finite())
        {
            return Err(ParamError::block("matrix entries must be finite"));
        }
        let x0 = p.vector_default("initial")?;
        let x0 = match x0.len() {
            1 => vec![x0[0]; n],
            k if k == n => x0,
            k => {
                return Err(ParamError::param(
                    "initial",
                    p.span("initial"),
                    format!("must have 1 or {n} values, got {k}"),
                ));
            }
        };
        Ok(Lti {
            n,
            m,
            p: pr,
            a,
            b,
            c,
            d,
            x0,
            companion: false,
        })
    }

    fn feedthrough(&self) -> bool {
        self.d.iter().any(|&v| v != 0.0)
    }

    /// `y = C x + D u`.
    #[inline]
    fn output(&self, x: &[f64], u: &[f64], y: &mut [f64]) {
        if let ([yi], [ui], [di]) = (&mut *y, u, self.d.as_slice()) {
            // Single input and output: one row.
            *yi = self.c.iter().zip(x).map(|(a, b)| a * b).sum::<f64>() + di * ui;
            return;
        }
        for (i, yi) in y.iter_mut().enumerate() {
            let mut s = 0.0;
            for j in 0..self.n {
                s += self.c[i * self.n + j] * x[j];
            }
            for j in 0..self.m {
                s += self.d[i * self.m + j] * u[j];
            }
            *yi = s;
        }
    }

    /// `A x + B u`.
    #[inline]
    fn step(&self, x: &[f64], u: &[f64], out: &mut [f64]) {
        if self.companion && self.n > 0 {
            let n = self.n;
            out[..n - 1].copy_from_slice(&x[1..n]);
            let last = &self.a[(n - 1) * n..];
            out[n - 1] = last.iter().zip(x).map(|(a, b)| a * b).sum::<f64>() + u[0];
            return;
        }
        for (i, o) in out.iter_mut().enumerate() {
            let mut s = 0.0;
            for j in 0..self.n {
                s += self.a[i * self.n + j] * x[j];
            }
            for j in 0..self.m {
                s += self.b[i * self.m + j] * u[j];
            }
            *o = s;
        }
    }
}

/// A continuous (sample time `None`) or discrete linear block.
#[derive(Debug, Clone)]
pub struct LtiBlock {
    /// The system.
    pub sys: Lti,
    /// `None` for continuous, else the discrete sample time.
    pub sample_time: Option<SampleTime>,
    /// A first-order lag's initial output: then the tunable `initial` is this output (the state starts at
    /// it divided by the output gain) rather than the state itself.
    pub initial_output: Option<f64>,
}

impl Block for LtiBlock {
    fn interface(&self) -> Interface {
        let st = self.sample_time.unwrap_or(SampleTime::Continuous);
        Interface::new(
            vec![PortDecl::input(
                "u",
                Width::Fixed(self.sys.m),
                self.sys.feedthrough(),
            )],
            vec![PortDecl::output("y", Width::Fixed(self.sys.p))],
        )
        .sample_time(st)
        .param(
            "initial",
            match self.initial_output {
                Some(y0) => vec![y0],
                None => self.sys.x0.clone(),
            },
        )
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        let l = Layout::outputs(vec![self.sys.p]);
        Ok(if self.sample_time.is_some() {
            l.discrete("x", self.sys.n)
        } else {
            l.continuous("x", self.sys.n)
        })
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        let x0 = cx.param(0);
        if let Some(c) = self.initial_output.map(|_| self.sys.c[0]) {
            s.x[0] = if c != 0.0 { x0[0] / c } else { 0.0 };
        } else if self.sample_time.is_some() {
            s.xd.copy_from_slice(x0)
        } else {
            s.x.copy_from_slice(x0)
        }
        Ok(())
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        // Continuous only (a discrete block's outputs read its discrete state at hits; not worth it).
        if self.sample_time.is_some() {
            return;
        }
        let s = &self.sys;
        let (n, m) = (s.n, s.m);
        let lin = |kb: &mut KernelBuilder<'_>, init: f64, xs: &[f64], us: &[f64]| {
            let mut terms = Vec::with_capacity(n + m);
            for (j, &a) in xs.iter().enumerate() {
                terms.push((kb.literal(a), kb.state(j)));
            }
            for (j, &b) in us.iter().enumerate() {
                terms.push((kb.literal(b), kb.input(0, j)));
            }
            Affine {
                init,
                terms,
                post: Post::None,
            }
        };
        // `Lti::output`: the single-input single-output row is `sum(c x) + d u` (starting at −0), the
        // general rows start at 0.
        for i in 0..s.p {
            let init = if s.p == 1 && m == 1 { -0.0 } else { 0.0 };
            let e = lin(kb, init, &s.c[i * n..(i + 1) * n], &s.d[i * m..(i + 1) * m]);
            kb.output(0, i, e);
        }
        // `Lti::step`: the companion form's shifted states and last row, or the general rows.
        if s.companion && n > 0 {
            for i in 0..n - 1 {
                let x = kb.state(i + 1);
                kb.derivative(i, copy_of(kb, x));
            }
            let mut e = lin(kb, -0.0, &s.a[(n - 1) * n..], &[]);
            e.terms.push((kb.literal(1.0), kb.input(0, 0)));
            kb.derivative(n - 1, e);
        } else {
            for i in 0..n {
                let e = lin(kb, 0.0, &s.a[i * n..(i + 1) * n], &s.b[i * m..(i + 1) * m]);
                kb.derivative(i, e);
            }
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let x = if self.sample_time.is_some() {
            cx.xd()
        } else {
            cx.x()
        };
        self.sys.output(x, cx.input(0), y.port(0));
        Ok(())
    }

    fn derivatives(&self, cx: &Cx<'_>, dx: &mut [f64]) -> Result<(), BlockError> {
        self.sys.step(cx.x(), cx.input(0), dx);
        Ok(())
    }

    fn tangent(
        &self,
        _cx: &Cx<'_>,
        t: &Tangent<'_>,
        dy: &mut Outputs<'_>,
        ddx: &mut [f64],
    ) -> bool {
        // Linear: C v + D du and A v + B du.
        if self.sample_time.is_some() {
            return false;
        }
        self.sys.output(t.x(), t.input(0), dy.port(0));
        self.sys.step(t.x(), t.input(0), ddx);
        true
    }

    fn update(&self, cx: &Cx<'_>, xd: &mut [f64]) -> Result<(), BlockError> {
        self.sys.step(cx.xd(), cx.input(0), xd);
        Ok(())
    }
}

fn discrete_time(p: &Params) -> Result<SampleTime, ParamError> {
    match sample_time(p, SampleTime::Inherited)? {
        SampleTime::Continuous | SampleTime::Constant => Err(ParamError::param(
            "sample_time",
            p.span("sample_time"),
            "a discrete block needs a discrete or inherited sample time",
        )),
        st => Ok(st),
    }
}

fn tf_from(p: &Params, default_den: &[f64]) -> Result<Lti, ParamError> {
    let num = p.vector_default("num")?;
    let den = p.vector_or("den", default_den)?;
    if num.iter().chain(&den).any(|v| !v.is_finite()) {
        return Err(ParamError::param(
            "num",
            p.span("num"),
            "coefficients must be finite",
        ));
    }
    let mut sys = Lti::from_tf(&num, &den).map_err(|m| {
        let which = if m.contains("denominator is zero") {
            "den"
        } else {
            "num"
        };
        ParamError::param(which, p.span(which), m)
    })?;
    sys.x0 = initial_state(p, sys.n)?;
    Ok(sys)
}

/// The `initial` state of an `n`-state transfer function: one value for every state, or `n` values.
fn initial_state(p: &Params, n: usize) -> Result<Vec<f64>, ParamError> {
    let x0 = p.vector_default("initial")?;
    match x0.len() {
        1 => Ok(vec![x0[0]; n]),
        k if k == n => Ok(x0),
        k => Err(ParamError::param(
            "initial",
            p.span("initial"),
            format!("must have 1 or {n} values, got {k}"),
        )),
    }
}

pub(crate) fn build_state_space(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(LtiBlock {
        sys: Lti::from_params(p)?,
        sample_time: None,
        initial_output: None,
    }))
}

pub(crate) fn build_transfer_function(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(LtiBlock {
        sys: tf_from(p, &[1.0, 1.0])?,
        sample_time: None,
        initial_output: None,
    }))
}

pub(crate) fn build_first_order_lag(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let k = p.number_default("gain")?;
    let tau = p.number_default("tau")?;
    let mut sys = Lti::from_tf(&[k], &[tau, 1.0]).map_err(ParamError::block)?;
    // The canonical realisation has y = (k / tau) x: start the state so that y(0) = initial.
    let y0 = p.number_default("initial")?;
    sys.x0 = vec![if sys.c[0] != 0.0 { y0 / sys.c[0] } else { 0.0 }];
    Ok(Box::new(LtiBlock {
        sys,
        sample_time: None,
        initial_output: Some(y0),
    }))
}

pub(crate) fn build_discrete_state_space(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(LtiBlock {
        sys: Lti::from_params(p)?,
        sample_time: Some(discrete_time(p)?),
        initial_output: None,
    }))
}

pub(crate) fn build_discrete_tf(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(LtiBlock {
        sys: tf_from(p, &[1.0, -0.5])?,
        sample_time: Some(discrete_time(p)?),
        initial_output: None,
    }))
}

/// Simulink's Discrete Filter: coefficients in ascending powers of z⁻¹, padded to equal length so that
/// multiplying by z^n gives the same arrays in descending powers of z.
pub(crate) fn build_discrete_filter(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let mut num = p.vector_default("num")?;
    let mut den = p.vector_or("den", &[1.0, -0.5])?;
    if den.first().is_none_or(|&x| x == 0.0) {
        return Err(ParamError::param(
            "den",
            p.span("den"),
            "the first denominator coefficient (of z^0) must be nonzero",
        ));
    }
    if num.iter().chain(&den).any(|v| !v.is_finite()) {
        return Err(ParamError::param(
            "num",
            p.span("num"),
            "coefficients must be finite",
        ));
    }
    let len = num.len().max(den.len());
    num.resize(len, 0.0);
    den.resize(len, 0.0);
    let mut sys =
        Lti::from_tf(&num, &den).map_err(|m| ParamError::param("den", p.span("den"), m))?;
    sys.x0 = initial_state(p, sys.n)?;
    Ok(Box::new(LtiBlock {
        sys,
        sample_time: Some(discrete_time(p)?),
        initial_output: None,
    }))
}

fn lti_doc(summary: &'static str, params: Vec<ParamDoc>, discrete: bool) -> BlockDoc {
    let mut params = params;
    if discrete {
        params.push(sample_time_doc("-1 (must resolve to discrete)"));
    }
    BlockDoc {
        category: if discrete { "Discrete" } else { "Continuous" },
        summary,
        params,
        inputs: vec![PortDoc {
            name: "u",
            width: "m (1 for transfer functions)",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "p (1 for transfer functions)",
            meaning: "output",
        }],
        sample_time: if discrete { "discrete" } else { "continuous" },
        feedthrough: "u when D ≠ 0 (a proper but not strictly proper transfer function), else none",
        other_tunables: "",
    }
}

fn ss_params() -> Vec<ParamDoc> {
    vec![
        ParamDoc {
            name: "A",
            kind: "matrix n×n",
            default: "required",
            units: "",
            meaning: "state matrix",
            tunable: false,
            check: Check::Any,
        },
        ParamDoc {
            name: "B",
            kind: "matrix n×m",
            default: "required",
            units: "",
            meaning: "input matrix",
            tunable: false,
            check: Check::Any,
        },
        ParamDoc {
            name: "C",
            kind: "matrix p×n",
            default: "required",
            units: "",
            meaning: "output matrix",
            tunable: false,
            check: Check::Any,
        },
        ParamDoc {
            name: "D",
            kind: "matrix p×m",
            default: "0",
            units: "",
            meaning: "feedthrough matrix",
            tunable: false,
            check: Check::Any,
        },
        ParamDoc {
            name: "initial",
            kind: "number or vector(n)",
            default: "0",
            units: "",
            meaning: "initial state",
            tunable: true,
            check: Check::Finite,
        },
    ]
}

fn tf_params(var: &'static str) -> Vec<ParamDoc> {
    vec![
        ParamDoc {
            name: "num",
            kind: "vector",
            default: "[1]",
            units: "",
            meaning: var,
            tunable: false,
            check: Check::Any,
        },
        ParamDoc {
            name: "den",
            kind: "vector",
            default: "see summary",
            units: "",
            meaning: "denominator coefficients, same order",
            tunable: false,
            check: Check::Any,
        },
        ParamDoc {
            name: "initial",
            kind: "number or vector(n)",
            default: "0",
            units: "",
            meaning: "initial state of the canonical realisation",
            tunable: true,
            check: Check::Finite,
        },
    ]
}

pub(crate) fn state_space_doc() -> BlockDoc {
    lti_doc(
        "Continuous linear system x' = A x + B u, y = C x + D u.",
        ss_params(),
        false,
    )
}

pub(crate) fn transfer_function_doc() -> BlockDoc {
    lti_doc(
        "Continuous transfer function num(s)/den(s), coefficients in descending powers of s (default 1/(s+1)); \
         proper only. Realised in controllable canonical form.",
        tf_params("numerator coefficients, descending powers of s"),
        false,
    )
}

pub(crate) fn first_order_lag_doc() -> BlockDoc {
    BlockDoc {
        category: "Continuous",
        summary: "First-order lag gain / (tau s + 1).",
        params: vec![
            ParamDoc {
                name: "gain",
                kind: "number",
                default: "1",
                units: "",
                meaning: "static gain",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "tau",
                kind: "number",
                default: "1",
                units: "s",
                meaning: "time constant, > 0",
                tunable: false,
                check: Check::Positive,
            },
            ParamDoc {
                name: "initial",
                kind: "number",
                default: "0",
                units: "",
                meaning: "initial output",
                tunable: true,
                check: Check::Finite,
            },
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "1",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "1",
            meaning: "output",
        }],
        sample_time: "continuous",
        feedthrough: "none",
        other_tunables: "",
    }
}

pub(crate) fn discrete_state_space_doc() -> BlockDoc {
    lti_doc(
        "Discrete linear system x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k].",
        ss_params(),
        true,
    )
}

pub(crate) fn discrete_tf_doc() -> BlockDoc {
    lti_doc(
        "Discrete transfer function num(z)/den(z), coefficients in descending powers of z (default 1/(z-0.5)); proper only.",
        tf_params("numerator coefficients, descending powers of z"),
        true,
    )
}

pub(crate) fn discrete_filter_doc() -> BlockDoc {
    lti_doc(
        "Discrete filter (FIR or IIR) num(z⁻¹)/den(z⁻¹), coefficients in ascending powers of z⁻¹ as in \
         Simulink's Discrete Filter (default 1/(1-0.5 z⁻¹)); `den: [1]` gives an FIR filter.",
        tf_params("numerator coefficients, ascending powers of z^-1"),
        true,
    )
}
