//! Element-wise functions as Simulink's Math Operations and Logic libraries have them: `Bias`, `Sign`,
//! `Rounding`, `Math` (exp, log, sqrt, pow, ...), `Trigonometry`, `RelationalOperator` and `Logic` (whose
//! outputs are 1 for true and 0 for false: Glide keeps every signal in f64, so a Boolean is 0 or 1 and an
//! input counts as true when it is nonzero), `CoulombViscousFriction`, and `DataTypeConversion`.

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    Params, PortDecl, PortDoc, SampleTime, Width,
};

use crate::{bcast, expanded_width, numbered_inputs, sample_time, sample_time_doc, siso};

/// The port documentation of an element-wise block with one input `u` and output `y`.
fn siso_ports(out: &'static str) -> (Vec<PortDoc>, Vec<PortDoc>) {
    (
        vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "input",
        }],
        vec![PortDoc {
            name: "y",
            width: "n",
            meaning: out,
        }],
    )
}

/// The port documentation of an element-wise block with inputs `in1, in2` and output `y`.
fn two_input_ports(out: &'static str) -> (Vec<PortDoc>, Vec<PortDoc>) {
    (
        vec![
            PortDoc {
                name: "in1",
                width: "n or 1",
                meaning: "first operand (a scalar is expanded)",
            },
            PortDoc {
                name: "in2",
                width: "n or 1",
                meaning: "second operand, for the two-operand functions",
            },
        ],
        vec![PortDoc {
            name: "y",
            width: "n",
            meaning: out,
        }],
    )
}

/// A `function` parameter: one of `choices`, documented with them.
fn function_doc(default: &'static str, meaning: &'static str) -> ParamDoc {
    ParamDoc {
        name: "function",
        kind: "string",
        default,
        units: "",
        meaning,
        tunable: false,
        check: Check::Any,
    }
}

/// The entry of `table` that parameter `key` names (its documented default when absent).
fn named<F: Copy>(
    p: &Params,
    key: &str,
    table: &[(&'static str, F)],
) -> Result<(&'static str, F), ParamError> {
    let names: Vec<&'static str> = table.iter().map(|(n, _)| *n).collect();
    let name = p.choice_default(key, &names)?;
    table
        .iter()
        .find(|(n, _)| *n == name)
        .copied()
        .ok_or_else(|| ParamError::param(key, p.span(key), format!("unknown {key} `{name}`")))
}

/// A one-operand function by its name in a diagram.
type Unary = (&'static str, fn(f64) -> f64);
/// A two-operand function by its name in a diagram.
type Binary2 = (&'static str, fn(f64, f64) -> f64);

/// `y = u + bias`.
#[derive(Debug, Clone)]
pub struct Bias {
    /// The offset, scalar or one per element.
    pub bias: Vec<f64>,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Bias {
    fn interface(&self) -> Interface {
        siso(true)
            .sample_time(self.sample_time)
            .param("bias", self.bias.clone())
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w[0].max(self.bias.len());
        crate::expand_width("input u", w[0], n)?;
        crate::expand_width("`bias`", self.bias.len(), n)?;
        Ok(Layout::outputs(vec![n]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let (u, b) = (cx.input(0), cx.param(0));
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            *yi = u[bcast(u.len(), i)] + b[bcast(b.len(), i)];
        }
        Ok(())
    }
}

pub(crate) fn bias_doc() -> BlockDoc {
    let (inputs, outputs) = siso_ports("u + bias");
    BlockDoc {
        category: "Math",
        summary: "Adds a bias to its input: y = u + bias, element-wise (a scalar on either side is expanded).",
        params: vec![
            ParamDoc {
                name: "bias",
                kind: "number or vector",
                default: "0",
                units: "",
                meaning: "the offset",
                tunable: true,
                check: Check::Finite,
            },
            sample_time_doc("-1"),
        ],
        inputs,
        outputs,
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_bias(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Bias {
        bias: p.vector_default("bias")?,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// A one-input function applied element-wise.
#[derive(Debug, Clone)]
pub struct Elementwise {
    /// Its name as the diagram gives it.
    pub name: &'static str,
    /// The function.
    pub f: fn(f64) -> f64,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Elementwise {
    fn interface(&self) -> Interface {
        siso(true).sample_time(self.sample_time)
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        for (yi, ui) in y.port(0).iter_mut().zip(cx.input(0)) {
            *yi = (self.f)(*ui);
        }
        Ok(())
    }
}

/// A two-input function applied element-wise, with scalar expansion.
#[derive(Debug, Clone)]
pub struct Binary {
    /// Its name as the diagram gives it.
    pub name: &'static str,
    /// The function.
    pub f: fn(f64, f64) -> f64,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Binary {
    fn interface(&self) -> Interface {
        Interface::new(
            numbered_inputs(2, true),
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(self.sample_time)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![expanded_width(w)?]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let (a, b) = (cx.input(0), cx.input(1));
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            *yi = (self.f)(a[bcast(a.len(), i)], b[bcast(b.len(), i)]);
        }
        Ok(())
    }
}

/// `sign(u)`: −1, 0 or 1 (0 for ±0; NaN stays NaN).
fn sign(u: f64) -> f64 {
    if u > 0.0 {
        1.0
    } else if u < 0.0 {
        -1.0
    } else {
        u * 0.0
    }
}

pub(crate) fn sign_doc() -> BlockDoc {
    let (inputs, outputs) = siso_ports("−1, 0 or 1");
    BlockDoc {
        category: "Math",
        summary: "The sign of its input, element-wise: −1 for u < 0, 0 for u = 0, 1 for u > 0.",
        params: vec![sample_time_doc("-1")],
        inputs,
        outputs,
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_sign(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Elementwise {
        name: "sign",
        f: sign,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// The rounding functions by name.
const ROUNDING: [Unary; 4] = [
    ("floor", f64::floor),
    ("ceil", f64::ceil),
    ("round", f64::round),
    ("fix", f64::trunc),
];

pub(crate) fn rounding_doc() -> BlockDoc {
    let (inputs, outputs) = siso_ports("u rounded");
    BlockDoc {
        category: "Math",
        summary: "Rounds its input, element-wise: `floor` towards −inf, `ceil` towards +inf, `round` to the nearest \
                  whole number (halves away from zero, as MATLAB's round), `fix` towards zero.",
        params: vec![
            function_doc("\"round\"", "floor, ceil, round or fix"),
            sample_time_doc("-1"),
        ],
        inputs,
        outputs,
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_rounding(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let (name, f) = named(p, "function", &ROUNDING)?;
    Ok(Box::new(Elementwise {
        name,
        f,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// `mod(a, b) = a − floor(a/b) b`, the sign of `b` (MATLAB's mod; `mod(a, 0) = a`).
fn modulo(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a
    } else {
        let r = a % b;
        if r != 0.0 && (r < 0.0) != (b < 0.0) {
            r + b
        } else {
            r
        }
    }
}

/// The one-operand functions of `Math`.
const MATH_UNARY: [Unary; 7] = [
    ("exp", f64::exp),
    ("log", f64::ln),
    ("log10", f64::log10),
    ("log2", f64::log2),
    ("sqrt", f64::sqrt),
    ("square", |u| u * u),
    ("reciprocal", |u| 1.0 / u),
];

/// The two-operand functions of `Math`.
const MATH_BINARY: [Binary2; 4] = [
    ("pow", f64::powf),
    ("hypot", f64::hypot),
    ("mod", modulo),
    ("rem", |a, b| a % b),
];

/// The one-operand functions of `Trigonometry`.
const TRIG_UNARY: [Unary; 12] = [
    ("sin", f64::sin),
    ("cos", f64::cos),
    ("tan", f64::tan),
    ("asin", f64::asin),
    ("acos", f64::acos),
    ("atan", f64::atan),
    ("sinh", f64::sinh),
    ("cosh", f64::cosh),
    ("tanh", f64::tanh),
    ("asinh", f64::asinh),
    ("acosh", f64::acosh),
    ("atanh", f64::atanh),
];

/// The two-operand functions of `Trigonometry`.
const TRIG_BINARY: [Binary2; 1] = [("atan2", f64::atan2)];

/// A block of a function chosen by name from one- and two-operand tables: one input `u` for the former,
/// `in1, in2` for the latter.
fn build_function(
    p: &Params,
    unary: &[Unary],
    binary: &[Binary2],
) -> Result<Box<dyn Block>, ParamError> {
    let names: Vec<&str> = unary
        .iter()
        .map(|(n, _)| *n)
        .chain(binary.iter().map(|(n, _)| *n))
        .collect();
    let name = p.choice_default("function", &names)?;
    let st = sample_time(p, SampleTime::Inherited)?;
    if let Some((n, f)) = unary.iter().find(|(n, _)| *n == name) {
        return Ok(Box::new(Elementwise {
            name: n,
            f: *f,
            sample_time: st,
        }));
    }
    let (n, f) = binary
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| ParamError::param("function", p.span("function"), "unknown function"))?;
    Ok(Box::new(Binary {
        name: n,
        f: *f,
        sample_time: st,
    }))
}

pub(crate) fn math_doc() -> BlockDoc {
    let (inputs, outputs) = two_input_ports("the function's value");
    BlockDoc {
        category: "Math",
        summary: "A mathematical function, element-wise, as Simulink's Math Function block: exp, log (natural), log10, \
                  log2, sqrt, square and reciprocal of one input `u`; pow (in1^in2), hypot (√(in1² + in2²)), mod \
                  (in1 − floor(in1/in2) in2, MATLAB's mod) and rem (in1 − fix(in1/in2) in2) of two inputs `in1`, \
                  `in2`. Outside a function's domain the result is NaN, which ends a run with the block named.",
        params: vec![
            function_doc(
                "\"exp\"",
                "exp, log, log10, log2, sqrt, square, reciprocal (input u); pow, hypot, mod, rem (inputs in1, in2)",
            ),
            sample_time_doc("-1"),
        ],
        inputs: [
            vec![PortDoc {
                name: "u",
                width: "n",
                meaning: "the operand of a one-operand function",
            }],
            inputs,
        ]
        .concat(),
        outputs,
        sample_time: "inherited",
        feedthrough: "every input",
        other_tunables: "",
    }
}

pub(crate) fn build_math(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    build_function(p, &MATH_UNARY, &MATH_BINARY)
}

pub(crate) fn trigonometry_doc() -> BlockDoc {
    let (inputs, outputs) = two_input_ports("the function's value");
    BlockDoc {
        category: "Math",
        summary: "A trigonometric or hyperbolic function, element-wise, in radians: sin, cos, tan, asin, acos, atan, \
                  sinh, cosh, tanh, asinh, acosh, atanh of one input `u`, and atan2(in1, in2), the angle of the \
                  point (in2, in1), of two.",
        params: vec![
            function_doc(
                "\"sin\"",
                "sin, cos, tan, asin, acos, atan, sinh, cosh, tanh, asinh, acosh, atanh (input u); atan2 (inputs in1, in2)",
            ),
            sample_time_doc("-1"),
        ],
        inputs: [
            vec![PortDoc {
                name: "u",
                width: "n",
                meaning: "the angle or value of a one-operand function",
            }],
            inputs,
        ]
        .concat(),
        outputs,
        sample_time: "inherited",
        feedthrough: "every input",
        other_tunables: "",
    }
}

pub(crate) fn build_trigonometry(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    build_function(p, &TRIG_UNARY, &TRIG_BINARY)
}

/// The relational operators by name.
const RELATIONS: [Binary2; 6] = [
    ("==", |a, b| f64::from(u8::from(a == b))),
    ("!=", |a, b| f64::from(u8::from(a != b))),
    ("<", |a, b| f64::from(u8::from(a < b))),
    ("<=", |a, b| f64::from(u8::from(a <= b))),
    (">", |a, b| f64::from(u8::from(a > b))),
    (">=", |a, b| f64::from(u8::from(a >= b))),
];

pub(crate) fn relational_doc() -> BlockDoc {
    let (inputs, outputs) = two_input_ports("1 where in1 <op> in2 holds, else 0");
    BlockDoc {
        category: "Logic",
        summary: "Compares its two inputs element-wise: 1 where `in1 <operator> in2` holds, 0 elsewhere (a comparison \
                  with NaN is false, but for !=).",
        params: vec![
            ParamDoc {
                name: "operator",
                kind: "string",
                default: "\"<=\"",
                units: "",
                meaning: "==, !=, <, <=, > or >=",
                tunable: false,
                check: Check::Any,
            },
            sample_time_doc("-1"),
        ],
        inputs,
        outputs,
        sample_time: "inherited",
        feedthrough: "in1, in2",
        other_tunables: "",
    }
}

pub(crate) fn build_relational(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let (name, f) = named(p, "operator", &RELATIONS)?;
    Ok(Box::new(Binary {
        name,
        f,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// A logical operator over `inputs` inputs, element-wise.
#[derive(Debug, Clone)]
pub struct Logic {
    /// AND, OR, NAND, NOR, XOR or NOT.
    pub op: &'static str,
    /// Number of inputs (1 for NOT).
    pub inputs: usize,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for Logic {
    fn interface(&self) -> Interface {
        Interface::new(
            numbered_inputs(self.inputs, true),
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(self.sample_time)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![expanded_width(w)?]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            let truth = |k: usize| {
                let u = cx.input(k);
                u[bcast(u.len(), i)] != 0.0
            };
            let count = (0..self.inputs).filter(|&k| truth(k)).count();
            let v = match self.op {
                "AND" => count == self.inputs,
                "OR" => count > 0,
                "NAND" => count < self.inputs,
                "NOR" => count == 0,
                "XOR" => count % 2 == 1,
                _ => count == 0, // NOT
            };
            *yi = f64::from(u8::from(v));
        }
        Ok(())
    }
}

pub(crate) fn logic_doc() -> BlockDoc {
    BlockDoc {
        category: "Logic",
        summary: "A logical operator over its inputs, element-wise: an input is true when nonzero, and the output is 1 \
                  for true, 0 for false. XOR is true when an odd number of inputs are; NOT takes one input.",
        params: vec![
            ParamDoc {
                name: "operator",
                kind: "string",
                default: "\"AND\"",
                units: "",
                meaning: "AND, OR, NAND, NOR, XOR or NOT",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "inputs",
                kind: "whole number",
                default: "2",
                units: "",
                meaning: "number of inputs, at least 1 (NOT: 1)",
                tunable: false,
                check: Check::Whole,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "in1, in2, ...",
            width: "n or 1",
            meaning: "operands (a scalar is expanded)",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "1 or 0",
        }],
        sample_time: "inherited",
        feedthrough: "every input",
        other_tunables: "",
    }
}

pub(crate) fn build_logic(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let op = p.choice_default("operator", &["AND", "OR", "NAND", "NOR", "XOR", "NOT"])?;
    let inputs = if op == "NOT" {
        if p.get("inputs").is_some() && p.count_default("inputs")? != 1 {
            return Err(ParamError::param(
                "inputs",
                p.span("inputs"),
                "NOT takes one input",
            ));
        }
        1
    } else {
        p.count_default("inputs")?
    };
    if inputs == 0 {
        return Err(ParamError::param(
            "inputs",
            p.span("inputs"),
            "must be at least 1",
        ));
    }
    Ok(Box::new(Logic {
        op,
        inputs,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// Coulomb and viscous friction: `y = sign(u) (gain |u| + offset)`, element-wise.
#[derive(Debug, Clone)]
pub struct CoulombViscousFriction {
    /// The Coulomb level.
    pub offset: f64,
    /// The viscous coefficient.
    pub gain: f64,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Block for CoulombViscousFriction {
    fn interface(&self) -> Interface {
        siso(true).sample_time(self.sample_time)
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        for (yi, &u) in y.port(0).iter_mut().zip(cx.input(0)) {
            *yi = sign(u) * (self.gain * u.abs() + self.offset);
        }
        Ok(())
    }
}

pub(crate) fn friction_doc() -> BlockDoc {
    let (inputs, outputs) = siso_ports("sign(u) (gain |u| + offset)");
    let number = |name, default, meaning| ParamDoc {
        name,
        kind: "number",
        default,
        units: "",
        meaning,
        tunable: false,
        check: Check::NonNegative,
    };
    BlockDoc {
        category: "Discontinuities",
        summary: "Coulomb and viscous friction, element-wise, as Simulink's Coulomb and Viscous Friction: \
                  y = sign(u) (gain |u| + offset), a jump of 2 offset at u = 0 (y = 0 there).",
        params: vec![
            number("offset", "1", "the Coulomb friction level"),
            number("gain", "1", "the viscous coefficient"),
            sample_time_doc("-1"),
        ],
        inputs,
        outputs,
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_friction(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(CoulombViscousFriction {
        offset: p.number_default("offset")?,
        gain: p.number_default("gain")?,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// A target type of [`DataTypeConversion`]: what values it can hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NumType {
    /// f64: unchanged.
    Double,
    /// f32: rounded to single precision.
    Single,
    /// An integer type from `min` to `max`.
    Int {
        /// Smallest value.
        min: f64,
        /// Largest value.
        max: f64,
    },
    /// 0 or 1: nonzero is 1.
    Boolean,
}

/// How [`DataTypeConversion`] rounds to an integer type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntRounding {
    /// Towards −∞.
    Floor,
    /// Towards +∞.
    Ceil,
    /// To the nearest, halves away from zero.
    Nearest,
    /// Towards zero.
    Zero,
}

/// Converts its input to the values of another numeric type (Simulink's Data Type Conversion). Glide keeps
/// every signal in f64, so the output is still f64 but holds exactly what the target type could: an
/// integer type's value after rounding and saturation or wrap-around (so a discrete controller's integer
/// arithmetic is reproduced), a single-precision value, or a Boolean 0/1.
#[derive(Debug, Clone)]
pub struct DataTypeConversion {
    /// The target type.
    pub to: NumType,
    /// Rounding to an integer type.
    pub rounding: IntRounding,
    /// Saturate on integer overflow (else wrap around, as the integer would).
    pub saturate: bool,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl DataTypeConversion {
    /// One value converted.
    pub fn convert(&self, u: f64) -> f64 {
        match self.to {
            NumType::Double => u,
            NumType::Single => u as f32 as f64,
            NumType::Boolean => f64::from(u8::from(u != 0.0 && !u.is_nan())),
            NumType::Int { min, max } => {
                if u.is_nan() {
                    return 0.0;
                }
                let r = match self.rounding {
                    IntRounding::Floor => u.floor(),
                    IntRounding::Ceil => u.ceil(),
                    IntRounding::Nearest => u.round(),
                    IntRounding::Zero => u.trunc(),
                };
                if self.saturate || r.is_infinite() {
                    r.clamp(min, max)
                } else {
                    // Two's complement wrap-around over the type's 2^bits values.
                    let span = max - min + 1.0;
                    let w = (r - min).rem_euclid(span) + min;
                    if w > max { w - span } else { w }
                }
            }
        }
    }
}

impl Block for DataTypeConversion {
    fn interface(&self) -> Interface {
        siso(true).sample_time(self.sample_time)
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        for (yi, &u) in y.port(0).iter_mut().zip(cx.input(0)) {
            *yi = self.convert(u);
        }
        Ok(())
    }
}

/// The type names DataTypeConversion takes.
const NUM_TYPES: [&str; 9] = [
    "double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "boolean",
];

pub(crate) fn data_type_conversion_doc() -> BlockDoc {
    let (inputs, outputs) = siso_ports("the converted value");
    BlockDoc {
        category: "Math",
        summary: "Converts its input to the values another numeric type can hold (Simulink's Data Type \
                  Conversion). Every signal in Glide is f64, so the output is f64 holding exactly the target \
                  type's value: an integer type's after rounding and saturation or wrap-around, a single's, \
                  or a Boolean's 0/1 (NaN becomes 0). A discrete controller written for integer arithmetic \
                  gets its results bit for bit.",
        params: vec![
            ParamDoc {
                name: "type",
                kind: "string",
                default: "\"double\"",
                units: "",
                meaning: "double, single, int8, uint8, int16, uint16, int32, uint32 or boolean",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "rounding",
                kind: "string",
                default: "\"floor\"",
                units: "",
                meaning: "to an integer type: floor, ceil, nearest (halves away from zero) or zero",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "saturate",
                kind: "boolean",
                default: "false",
                units: "",
                meaning: "on integer overflow, saturate (else wrap around as the integer would)",
                tunable: false,
                check: Check::Any,
            },
            sample_time_doc("-1"),
        ],
        inputs,
        outputs,
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

pub(crate) fn build_data_type_conversion(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let int = |bits: i32, signed: bool| {
        let n = 2f64.powi(bits);
        if signed {
            NumType::Int {
                min: -n / 2.0,
                max: n / 2.0 - 1.0,
            }
        } else {
            NumType::Int {
                min: 0.0,
                max: n - 1.0,
            }
        }
    };
    let to = match p.choice_default("type", &NUM_TYPES)? {
        "single" => NumType::Single,
        "int8" => int(8, true),
        "uint8" => int(8, false),
        "int16" => int(16, true),
        "uint16" => int(16, false),
        "int32" => int(32, true),
        "uint32" => int(32, false),
        "boolean" => NumType::Boolean,
        _ => NumType::Double,
    };
    let rounding = match p.choice_default("rounding", &["floor", "ceil", "nearest", "zero"])? {
        "ceil" => IntRounding::Ceil,
        "nearest" => IntRounding::Nearest,
        "zero" => IntRounding::Zero,
        _ => IntRounding::Floor,
    };
    Ok(Box::new(DataTypeConversion {
        to,
        rounding,
        saturate: p.bool_default("saturate")?,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}
