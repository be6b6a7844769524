//! Math blocks: Gain (scalar, element-wise or matrix) and Sum (sign list, scalar expansion).

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    ParamValue, Params, PortDecl, PortDoc, SampleTime, Tangent, Width,
};

use glide_core::kernel::{Affine, KernelBuilder};

use crate::{bcast, sample_time, sample_time_doc};

/// `y = k u` with `k` a scalar, a vector (element-wise) or a matrix (`rows × cols`, row-major).
#[derive(Debug, Clone)]
pub struct Gain {
    /// Gain values, row-major for a matrix.
    pub k: Vec<f64>,
    /// `Some((rows, cols))` for matrix multiplication.
    pub matrix: Option<(usize, usize)>,
    /// Sample time (inherited by default).
    pub sample_time: SampleTime,
}

impl Gain {
    /// A scalar gain.
    pub fn scalar(k: f64) -> Self {
        Gain {
            k: vec![k],
            matrix: None,
            sample_time: SampleTime::Inherited,
        }
    }
}

impl Block for Gain {
    fn interface(&self) -> Interface {
        crate::siso(true)
            .sample_time(self.sample_time)
            .param("k", self.k.clone())
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w[0];
        match self.matrix {
            Some((r, c)) => {
                if n != c {
                    return Err(format!(
                        "matrix gain is {r}×{c} but the input has width {n}; it needs width {c}"
                    ));
                }
                Ok(Layout::outputs(vec![r]))
            }
            None if self.k.len() == 1 => Ok(Layout::outputs(vec![n])),
            None => {
                if n != 1 && n != self.k.len() {
                    return Err(format!(
                        "element-wise gain has {} elements but the input has width {n}",
                        self.k.len()
                    ));
                }
                Ok(Layout::outputs(vec![self.k.len()]))
            }
        }
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        // The three cases of `outputs`, term for term.
        let (nu, nk) = (kb.input_widths()[0], kb.param_len(0));
        for i in 0..kb.output_width(0) {
            let terms = match self.matrix {
                Some((_, c)) => (0..c)
                    .map(|j| (kb.param(0, i * c + j), kb.input(0, j)))
                    .collect(),
                None => vec![(kb.param(0, bcast(nk, i)), kb.input(0, bcast(nu, i)))],
            };
            kb.output(0, i, Affine::sum(terms));
        }
    }

    #[inline]
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        self.apply(cx.param(0), cx.input(0), y.port(0));
        Ok(())
    }

    fn tangent(&self, cx: &Cx<'_>, t: &Tangent<'_>, dy: &mut Outputs<'_>, _: &mut [f64]) -> bool {
        // Linear: the tangent is the gain applied to the input's direction.
        self.apply(cx.param(0), t.input(0), dy.port(0));
        true
    }
}

impl Gain {
    /// `y = k u` for the gain values `k`.
    #[inline]
    fn apply(&self, k: &[f64], u: &[f64], y: &mut [f64]) {
        // Scalar gain on a scalar signal: the common case, without loop set-up.
        if let ([yi], [ui], [ki]) = (&mut *y, u, k) {
            *yi = ki * ui;
            return;
        }
        match self.matrix {
            Some((_, c)) => {
                for (i, yi) in y.iter_mut().enumerate() {
                    *yi = k[i * c..(i + 1) * c]
                        .iter()
                        .zip(u)
                        .map(|(a, b)| a * b)
                        .sum();
                }
            }
            None if k.len() == 1 => {
                let k = k[0];
                for (yi, ui) in y.iter_mut().zip(u) {
                    *yi = k * ui;
                }
            }
            None => {
                for (i, yi) in y.iter_mut().enumerate() {
                    *yi = k[i] * crate::at(u, i);
                }
            }
        }
    }
}

pub(crate) fn gain_doc() -> BlockDoc {
    BlockDoc {
        category: "Math",
        summary: "Multiplies its input by a gain: a scalar, a vector (element-wise) or a matrix given as a list \
                  of rows (y = K u).",
        params: vec![
            ParamDoc {
                name: "k",
                kind: "number, vector or matrix",
                default: "1",
                units: "",
                meaning: "the gain",
                tunable: true,
                check: Check::Finite,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n (inherited)",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n, len(k), or rows of K",
            meaning: "k u",
        }],
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_gain(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let is_matrix = matches!(p.get("k").map(|v| &v.value), Some(ParamValue::List(rows)) if rows.iter().any(|r| matches!(r.value, ParamValue::List(_))));
    let (k, matrix) = if is_matrix {
        let (r, c, data) = p.matrix("k")?.unwrap_or((1, 1, vec![1.0]));
        (data, Some((r, c)))
    } else {
        (p.vector_default("k")?, None)
    };
    if k.is_empty() || k.iter().any(|v| !v.is_finite()) {
        return Err(ParamError::param(
            "k",
            p.span("k"),
            "must be one or more finite numbers",
        ));
    }
    Ok(Box::new(Gain {
        k,
        matrix,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// Adds and subtracts its inputs: `y = Σ s_i u_i` with signs `s_i = ±1`; scalar inputs are expanded.
#[derive(Debug, Clone)]
pub struct Sum {
    /// One sign per input port.
    pub signs: Vec<f64>,
    /// Sample time (inherited by default).
    pub sample_time: SampleTime,
}

impl Block for Sum {
    fn interface(&self) -> Interface {
        let ins = crate::numbered_inputs(self.signs.len(), true);
        Interface::new(ins, vec![PortDecl::output("y", Width::Inherited)])
            .sample_time(self.sample_time)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![crate::expanded_width(w)?]))
    }

    #[inline]
    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        // `outputs` starts every element at −0 and adds sign × input in port order.
        for i in 0..kb.output_width(0) {
            let terms = self
                .signs
                .iter()
                .enumerate()
                .map(|(p, &s)| {
                    let w = kb.input_widths()[p];
                    (kb.literal(s), kb.input(p, bcast(w, i)))
                })
                .collect();
            kb.output(0, i, Affine::sum(terms));
        }
    }

    fn tangent(&self, _cx: &Cx<'_>, t: &Tangent<'_>, dy: &mut Outputs<'_>, _: &mut [f64]) -> bool {
        let y = dy.port(0);
        y.fill(0.0);
        for (i, &s) in self.signs.iter().enumerate() {
            let u = t.input(i);
            for (e, yi) in y.iter_mut().enumerate() {
                *yi += s * u[bcast(u.len(), e)];
            }
        }
        true
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let y = y.port(0);
        if let [yi] = y {
            // Scalar sum: accumulate in a register, from the additive identity −0 (a sum of −0 terms is −0).
            let mut acc = -0.0;
            for (i, &s) in self.signs.iter().enumerate() {
                acc += s * cx.input(i)[0];
            }
            *yi = acc;
            return Ok(());
        }
        y.fill(-0.0);
        for (i, &s) in self.signs.iter().enumerate() {
            let u = cx.input(i);
            if u.len() == 1 {
                let v = s * u[0];
                for yi in y.iter_mut() {
                    *yi += v;
                }
            } else {
                for (yi, ui) in y.iter_mut().zip(u) {
                    *yi += s * ui;
                }
            }
        }
        Ok(())
    }
}

pub(crate) fn sum_doc() -> BlockDoc {
    BlockDoc {
        category: "Math",
        summary: "Adds or subtracts its inputs. `signs` is a string of `+` and `-`, one per input port \
                  (`|` is ignored, as in Simulink); ports are named in1, in2, ... Scalar inputs are expanded \
                  to the width of the others.",
        params: vec![
            ParamDoc {
                name: "signs",
                kind: "string",
                default: "\"++\"",
                units: "",
                meaning: "one sign per input",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "inputs",
                kind: "whole number",
                default: "",
                units: "",
                meaning: "alternative to `signs`: that many `+` inputs",
                tunable: false,
                check: Check::Whole,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "in1, in2, ...",
            width: "n or 1",
            meaning: "terms",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the sum",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

pub(crate) fn build_sum(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let signs: Vec<f64> = match (p.string("signs")?, p.count_or("inputs", 0)?) {
        (Some(_), n) if n > 0 => {
            return Err(ParamError::param(
                "inputs",
                p.span("inputs"),
                "give either `signs` or `inputs`, not both",
            ));
        }
        (Some(s), _) => {
            let mut v = Vec::new();
            for c in s.chars() {
                match c {
                    '+' => v.push(1.0),
                    '-' => v.push(-1.0),
                    '|' | ' ' => {}
                    other => {
                        return Err(ParamError::param(
                            "signs",
                            p.span("signs"),
                            format!("may contain only `+`, `-` and `|`, found `{other}`"),
                        ));
                    }
                }
            }
            v
        }
        (None, 0) => vec![1.0, 1.0],
        (None, n) => vec![1.0; n],
    };
    if signs.is_empty() {
        return Err(ParamError::param(
            "signs",
            p.span("signs"),
            "needs at least one `+` or `-`",
        ));
    }
    Ok(Box::new(Sum {
        signs,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// Multiplies and divides its inputs element-wise: `y = Π u_i^{±1}` with an operator per input.
#[derive(Debug, Clone)]
pub struct Product {
    /// `true` to multiply by the input, `false` to divide by it.
    pub multiply: Vec<bool>,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Product {
    fn interface(&self) -> Interface {
        let ins = crate::numbered_inputs(self.multiply.len(), true);
        Interface::new(ins, vec![PortDecl::output("y", Width::Inherited)])
            .sample_time(self.sample_time)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![crate::expanded_width(w)?]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let y = y.port(0);
        y.fill(1.0);
        for (i, &mul) in self.multiply.iter().enumerate() {
            let u = cx.input(i);
            for (k, yk) in y.iter_mut().enumerate() {
                let v = if u.len() == 1 { u[0] } else { u[k] };
                if mul {
                    *yk *= v;
                } else {
                    *yk /= v;
                }
            }
        }
        Ok(())
    }
}

pub(crate) fn product_doc() -> BlockDoc {
    BlockDoc {
        category: "Math",
        summary: "Multiplies and divides its inputs element-wise. `ops` is a string of `*` and `/`, one per input \
                  (Simulink's \"Number of inputs\" field); a division by zero gives an infinite output, which \
                  stops the run naming this block.",
        params: vec![
            ParamDoc {
                name: "ops",
                kind: "string",
                default: "\"**\" (Divide: \"*/\")",
                units: "",
                meaning: "one operator per input",
                tunable: false,
                check: Check::Any,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "in1, in2, ...",
            width: "n or 1",
            meaning: "factors",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the product",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

fn build_product_with(p: &Params, default: &str) -> Result<Box<dyn Block>, ParamError> {
    let ops = p.string("ops")?.unwrap_or(default);
    let mut multiply = Vec::new();
    for c in ops.chars() {
        match c {
            '*' => multiply.push(true),
            '/' => multiply.push(false),
            ' ' | '|' => {}
            other => {
                return Err(ParamError::param(
                    "ops",
                    p.span("ops"),
                    format!("may contain only `*` and `/`, found `{other}`"),
                ));
            }
        }
    }
    if multiply.is_empty() {
        return Err(ParamError::param(
            "ops",
            p.span("ops"),
            "needs at least one `*` or `/`",
        ));
    }
    Ok(Box::new(Product {
        multiply,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

pub(crate) fn build_product(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    build_product_with(p, "**")
}

pub(crate) fn build_divide(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    build_product_with(p, "*/")
}

/// `|u|` element-wise.
#[derive(Debug, Clone)]
pub struct Abs {
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Abs {
    fn interface(&self) -> Interface {
        crate::siso(true).sample_time(self.sample_time)
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        for (yi, ui) in y.port(0).iter_mut().zip(cx.input(0)) {
            *yi = ui.abs();
        }
        Ok(())
    }
}

pub(crate) fn abs_doc() -> BlockDoc {
    BlockDoc {
        category: "Math",
        summary: "Absolute value, element-wise.",
        params: vec![sample_time_doc("-1")],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "input",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "|u|",
        }],
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_abs(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Abs {
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// Minimum or maximum: over the elements of one input, or element-wise across several.
#[derive(Debug, Clone)]
pub struct MinMax {
    /// `true` for the maximum.
    pub max: bool,
    /// Number of inputs.
    pub inputs: usize,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for MinMax {
    fn interface(&self) -> Interface {
        let ins = crate::numbered_inputs(self.inputs, true);
        Interface::new(ins, vec![PortDecl::output("y", Width::Inherited)])
            .sample_time(self.sample_time)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        if self.inputs == 1 {
            return Ok(Layout::outputs(vec![1]));
        }
        Ok(Layout::outputs(vec![crate::expanded_width(w)?]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let pick = |a: f64, b: f64| if self.max { a.max(b) } else { a.min(b) };
        let y = y.port(0);
        if self.inputs == 1 {
            y[0] = cx.input(0).iter().copied().reduce(pick).unwrap_or(f64::NAN);
            return Ok(());
        }
        for (k, yk) in y.iter_mut().enumerate() {
            let mut acc = if self.max {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            };
            for i in 0..self.inputs {
                let u = cx.input(i);
                acc = pick(acc, if u.len() == 1 { u[0] } else { u[k] });
            }
            *yk = acc;
        }
        Ok(())
    }
}

pub(crate) fn min_max_doc() -> BlockDoc {
    BlockDoc {
        category: "Math",
        summary: "With one input: the minimum or maximum of its elements. With several: element-wise across them.",
        params: vec![
            ParamDoc {
                name: "function",
                kind: "string",
                default: "\"min\"",
                units: "",
                meaning: "min or max",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "inputs",
                kind: "whole number",
                default: "1",
                units: "",
                meaning: "number of inputs",
                tunable: false,
                check: Check::Whole,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "in1, in2, ...",
            width: "n or 1",
            meaning: "inputs",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "1 (one input) or n",
            meaning: "the extreme value(s)",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

pub(crate) fn build_min_max(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let max = p.choice_default("function", &["min", "max"])? == "max";
    let inputs = p.count_or("inputs", 1)?;
    if inputs == 0 {
        return Err(ParamError::param(
            "inputs",
            p.span("inputs"),
            "must be at least 1",
        ));
    }
    Ok(Box::new(MinMax {
        max,
        inputs,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}
