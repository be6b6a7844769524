//! Routing blocks: Mux, Demux, Selector, Switch, Merge.

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    Params, PortDecl, PortDoc, SampleTime, Tangent, Width,
};

use glide_core::kernel::KernelBuilder;

use crate::{copy_of, expand_width, sample_time, sample_time_doc};

/// Concatenates its inputs into one vector.
#[derive(Debug, Clone)]
pub struct Mux {
    /// Number of inputs.
    pub inputs: usize,
}

impl Block for Mux {
    fn interface(&self) -> Interface {
        let ins = crate::numbered_inputs(self.inputs, true);
        Interface::new(ins, vec![PortDecl::output("y", Width::Inherited)])
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![w.iter().sum()]))
    }

    fn assumed_input_widths(&self, known: &[Option<usize>]) -> Option<Vec<usize>> {
        // Unknown inputs of a mux in a loop are assumed scalar (checked later).
        Some(known.iter().map(|w| w.unwrap_or(1)).collect())
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        let mut k = 0;
        for i in 0..self.inputs {
            for e in 0..kb.input_widths()[i] {
                let u = kb.input(i, e);
                kb.output(0, k, copy_of(kb, u));
                k += 1;
            }
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let y = y.port(0);
        let mut k = 0;
        for i in 0..self.inputs {
            for &v in cx.input(i) {
                y[k] = v;
                k += 1;
            }
        }
        Ok(())
    }

    fn tangent(&self, _cx: &Cx<'_>, t: &Tangent<'_>, dy: &mut Outputs<'_>, _: &mut [f64]) -> bool {
        let y = dy.port(0);
        let mut k = 0;
        for i in 0..self.inputs {
            for &v in t.input(i) {
                y[k] = v;
                k += 1;
            }
        }
        true
    }
}

pub(crate) fn mux_doc() -> BlockDoc {
    BlockDoc {
        category: "Routing",
        summary: "Concatenates its inputs in1, in2, ... into one vector.",
        params: vec![ParamDoc {
            name: "inputs",
            kind: "whole number",
            default: "2",
            units: "",
            meaning: "number of inputs",
            tunable: false,
            check: Check::Whole,
        }],
        inputs: vec![PortDoc {
            name: "in1, in2, ...",
            width: "any",
            meaning: "parts",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "sum of input widths",
            meaning: "the concatenation",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

pub(crate) fn build_mux(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let inputs = p.count_default("inputs")?;
    if inputs == 0 {
        return Err(ParamError::param(
            "inputs",
            p.span("inputs"),
            "must be at least 1",
        ));
    }
    Ok(Box::new(Mux { inputs }))
}

/// Splits its input vector into consecutive parts.
#[derive(Debug, Clone)]
pub struct Demux {
    /// Width of each output; `None` to split evenly into `outputs` parts.
    pub widths: Option<Vec<usize>>,
    /// Number of outputs.
    pub outputs: usize,
}

impl Block for Demux {
    fn interface(&self) -> Interface {
        let outs = (0..self.outputs)
            .map(|i| {
                let w = self
                    .widths
                    .as_ref()
                    .map_or(Width::Inherited, |w| Width::Fixed(w[i]));
                PortDecl::output(&format!("out{}", i + 1), w)
            })
            .collect();
        Interface::new(vec![PortDecl::input("u", Width::Inherited, true)], outs)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w[0];
        match &self.widths {
            Some(ws) => {
                let total: usize = ws.iter().sum();
                if total != n {
                    return Err(format!(
                        "the output widths {ws:?} add up to {total} but the input has width {n}"
                    ));
                }
                Ok(Layout::outputs(ws.clone()))
            }
            None => {
                if !n.is_multiple_of(self.outputs) {
                    return Err(format!(
                        "an input of width {n} does not split evenly into {} outputs; give `widths`",
                        self.outputs
                    ));
                }
                Ok(Layout::outputs(vec![n / self.outputs; self.outputs]))
            }
        }
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        let mut k = 0;
        for p in 0..self.outputs {
            for e in 0..kb.output_width(p) {
                let u = kb.input(0, k);
                kb.output(p, e, copy_of(kb, u));
                k += 1;
            }
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.all().copy_from_slice(cx.input(0));
        Ok(())
    }

    fn tangent(&self, _cx: &Cx<'_>, t: &Tangent<'_>, dy: &mut Outputs<'_>, _: &mut [f64]) -> bool {
        dy.all().copy_from_slice(t.input(0));
        true
    }
}

pub(crate) fn demux_doc() -> BlockDoc {
    BlockDoc {
        category: "Routing",
        summary: "Splits its input into consecutive parts out1, out2, ...: evenly, or with the given widths.",
        params: vec![
            ParamDoc {
                name: "outputs",
                kind: "whole number",
                default: "2",
                units: "",
                meaning: "number of outputs",
                tunable: false,
                check: Check::Whole,
            },
            ParamDoc {
                name: "widths",
                kind: "list of whole numbers",
                default: "even split",
                units: "",
                meaning: "width of each output",
                tunable: false,
                check: Check::Any,
            },
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "the vector",
        }],
        outputs: vec![PortDoc {
            name: "out1, out2, ...",
            width: "n / outputs or widths[i]",
            meaning: "the parts",
        }],
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_demux(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let widths = match p.vector("widths")? {
        None => None,
        Some(v) => {
            if v.is_empty() || v.iter().any(|x| !(x.fract() == 0.0 && *x >= 1.0)) {
                return Err(ParamError::param(
                    "widths",
                    p.span("widths"),
                    "must be whole numbers >= 1",
                ));
            }
            Some(v.iter().map(|x| *x as usize).collect::<Vec<_>>())
        }
    };
    let outputs = match &widths {
        Some(w) => {
            if p.get("outputs").is_some() && p.count_default("outputs")? != w.len() {
                return Err(ParamError::param(
                    "outputs",
                    p.span("outputs"),
                    format!("must equal the number of widths, {}", w.len()),
                ));
            }
            w.len()
        }
        None => p.count_default("outputs")?,
    };
    if outputs == 0 {
        return Err(ParamError::param(
            "outputs",
            p.span("outputs"),
            "must be at least 1",
        ));
    }
    Ok(Box::new(Demux { widths, outputs }))
}

/// Picks elements of its input by index.
#[derive(Debug, Clone)]
pub struct Selector {
    /// 0-based indices.
    pub indices: Vec<usize>,
}

impl Block for Selector {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![PortDecl::input("u", Width::Inherited, true)],
            vec![PortDecl::output("y", Width::Fixed(self.indices.len()))],
        )
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        if let Some(i) = self.indices.iter().find(|&&i| i >= w[0]) {
            return Err(format!("index {i} is outside the input of width {}", w[0]));
        }
        Ok(Layout::outputs(vec![self.indices.len()]))
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        for (k, &i) in self.indices.iter().enumerate() {
            let u = kb.input(0, i);
            kb.output(0, k, copy_of(kb, u));
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let u = cx.input(0);
        for (yi, &i) in y.port(0).iter_mut().zip(&self.indices) {
            *yi = u[i];
        }
        Ok(())
    }

    fn tangent(&self, _cx: &Cx<'_>, t: &Tangent<'_>, dy: &mut Outputs<'_>, _: &mut [f64]) -> bool {
        let u = t.input(0);
        for (yi, &i) in dy.port(0).iter_mut().zip(&self.indices) {
            *yi = u[i];
        }
        true
    }
}

pub(crate) fn selector_doc() -> BlockDoc {
    BlockDoc {
        category: "Routing",
        summary: "Outputs the input elements at the given 0-based indices, in that order (repeats allowed).",
        params: vec![ParamDoc {
            name: "indices",
            kind: "list of whole numbers",
            default: "required",
            units: "",
            meaning: "0-based element indices",
            tunable: false,
            check: Check::Any,
        }],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "the vector",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "len(indices)",
            meaning: "the selected elements",
        }],
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_selector(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let v = p
        .vector("indices")?
        .ok_or_else(|| ParamError::param("indices", None, "is required but missing"))?;
    if v.is_empty() || v.iter().any(|x| !(x.fract() == 0.0 && *x >= 0.0)) {
        return Err(ParamError::param(
            "indices",
            p.span("indices"),
            "must be whole numbers >= 0",
        ));
    }
    Ok(Box::new(Selector {
        indices: v.iter().map(|x| *x as usize).collect(),
    }))
}

/// How a Switch decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Criterion {
    /// `u2 >= threshold`.
    GreaterEqual,
    /// `u2 > threshold`.
    Greater,
    /// `u2 != 0`.
    NonZero,
}

/// Passes `u1` when the control `u2` meets the criterion, else `u3` (Simulink's Switch, element-wise).
#[derive(Debug, Clone)]
pub struct Switch {
    /// Criterion.
    pub criterion: Criterion,
    /// Threshold (tunable).
    pub threshold: f64,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Switch {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![
                PortDecl::input("u1", Width::Inherited, true),
                PortDecl::input("u2", Width::Inherited, true),
                PortDecl::input("u3", Width::Inherited, true),
            ],
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(self.sample_time)
        .param("threshold", vec![self.threshold])
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w[0].max(w[2]);
        expand_width("input u1", w[0], n)?;
        expand_width("input u3", w[2], n)?;
        expand_width("the control u2", w[1], n)?;
        Ok(Layout::outputs(vec![n]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let (a, c, b) = (cx.input(0), cx.input(1), cx.input(2));
        let th = cx.scalar(0);
        let at = |v: &[f64], i: usize| if v.len() == 1 { v[0] } else { v[i] };
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            let ci = at(c, i);
            let pass = match self.criterion {
                Criterion::GreaterEqual => ci >= th,
                Criterion::Greater => ci > th,
                Criterion::NonZero => ci != 0.0,
            };
            *yi = if pass { at(a, i) } else { at(b, i) };
        }
        Ok(())
    }
}

pub(crate) fn switch_doc() -> BlockDoc {
    BlockDoc {
        category: "Routing",
        summary: "Passes u1 where the control u2 meets the criterion and u3 elsewhere, element by element (the \
                  port order of Simulink's Switch).",
        params: vec![
            ParamDoc {
                name: "criterion",
                kind: "string",
                default: "\">=\"",
                units: "",
                meaning: "\">=\" or \">\" (u2 against threshold), or \"!=0\"",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "threshold",
                kind: "number",
                default: "0",
                units: "",
                meaning: "threshold",
                tunable: true,
                check: Check::Finite,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![
            PortDoc {
                name: "u1",
                width: "n or 1",
                meaning: "passed when the criterion holds",
            },
            PortDoc {
                name: "u2",
                width: "n or 1",
                meaning: "control",
            },
            PortDoc {
                name: "u3",
                width: "n or 1",
                meaning: "passed otherwise",
            },
        ],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the selected input",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

pub(crate) fn build_switch(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let criterion = match p.choice_default("criterion", &[">=", ">", "!=0"])? {
        ">" => Criterion::Greater,
        "!=0" => Criterion::NonZero,
        _ => Criterion::GreaterEqual,
    };
    Ok(Box::new(Switch {
        criterion,
        threshold: p.number_default("threshold")?,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// Passes the input whose source ran most recently (Simulink's Merge): the outputs of mutually exclusive
/// conditional subsystems combined into one signal. A source outside every conditional subsystem, or in
/// an enabled one enabled now, counts as running now; of inputs that ran at the same time, the later port
/// wins; before any ran, the output is `initial`.
#[derive(Debug, Clone)]
pub struct Merge {
    /// Number of inputs.
    pub inputs: usize,
    /// The output before any input's source ran (one value, or one per element).
    pub initial: Vec<f64>,
}

impl Block for Merge {
    fn interface(&self) -> Interface {
        Interface::new(
            crate::numbered_inputs(self.inputs, true),
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .merging()
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w[0];
        for (i, &wi) in w.iter().enumerate() {
            if wi != n {
                return Err(format!(
                    "input in{} has width {wi} but in1 has width {n}; merged signals have one width",
                    i + 1
                ));
            }
        }
        if self.initial.len() != 1 && self.initial.len() != n {
            return Err(format!(
                "initial has {} values for signals of width {n}",
                self.initial.len()
            ));
        }
        Ok(Layout::outputs(vec![n]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let mut best = None;
        let mut when = f64::NEG_INFINITY;
        for i in 0..self.inputs {
            let t = cx.input_last_run(i);
            if t >= when && t > f64::NEG_INFINITY {
                when = t;
                best = Some(i);
            }
        }
        let y = y.port(0);
        match best {
            Some(i) => y.copy_from_slice(cx.input(i)),
            None if self.initial.len() == 1 => y.fill(self.initial[0]),
            None => y.copy_from_slice(&self.initial),
        }
        Ok(())
    }
}

pub(crate) fn merge_doc() -> BlockDoc {
    BlockDoc {
        category: "Routing",
        summary: "Passes the input whose source ran most recently: the outputs of mutually exclusive \
                  enabled or triggered subsystems combined into one signal (Simulink's Merge). A source \
                  that runs unconditionally, or in an enabled subsystem enabled now, counts as running now; \
                  of inputs that ran at the same time the later port wins.",
        params: vec![
            ParamDoc {
                name: "inputs",
                kind: "whole number",
                default: "2",
                units: "",
                meaning: "number of inputs",
                tunable: false,
                check: Check::Whole,
            },
            ParamDoc {
                name: "initial",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "output before any input's source ran",
                tunable: false,
                check: Check::Finite,
            },
        ],
        inputs: vec![PortDoc {
            name: "in1, in2, ...",
            width: "n",
            meaning: "outputs of conditional subsystems",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the input that ran last",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

pub(crate) fn build_merge(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let inputs = p.count_default("inputs")?;
    if inputs < 2 {
        return Err(ParamError::param(
            "inputs",
            p.span("inputs"),
            "must be at least 2",
        ));
    }
    let initial = p.vector_default("initial")?;
    if initial.is_empty() || initial.iter().any(|v| !v.is_finite()) {
        return Err(ParamError::param(
            "initial",
            p.span("initial"),
            "must be finite numbers",
        ));
    }
    Ok(Box::new(Merge { inputs, initial }))
}
