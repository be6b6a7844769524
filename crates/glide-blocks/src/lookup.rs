//! Lookup tables as Simulink's 1-D and 2-D Lookup Table blocks: `Lookup1D` (linear, nearest, previous
//! or natural cubic spline interpolation; inline or from two columns of a CSV file) and `Lookup2D`
//! (bilinear, nearest, or the bicubic spline of `LookupND`), each clipping at the table's ends or extrapolating linearly; and
//! `RepeatingSequence`, a table over time repeated. (`LookupND` is in `lookup_nd`.)
//! Breakpoints are checked strictly increasing when the block is built.

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    Params, PortDecl, PortDoc, SampleTime, Width,
};

use crate::{bcast, expand_width, sample_time, sample_time_doc, siso};

/// How a 1-D table is read between its breakpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interp {
    /// Straight lines between the points.
    Linear,
    /// The nearest point's value (a tie goes to the higher breakpoint, as Simulink's round-nearest).
    Nearest,
    /// The value of the breakpoint at or below.
    Previous,
    /// The natural cubic spline through the points (zero second derivative at both ends).
    Spline,
}

/// A 1-D lookup table.
#[derive(Debug, Clone)]
pub struct Lookup1D {
    /// Breakpoints, strictly increasing, at least two.
    pub x: Vec<f64>,
    /// Values at the breakpoints.
    pub y: Vec<f64>,
    /// Second derivatives of the natural spline at the breakpoints (for `Spline`).
    pub m: Vec<f64>,
    /// The interpolation.
    pub interp: Interp,
    /// Linear extrapolation beyond the ends (else the end values are held).
    pub extrapolate: bool,
    /// Sample time.
    pub sample_time: SampleTime,
}

/// The index `i` of the interval `[x[i], x[i + 1]]` holding `u` (clamped to the first and last).
pub(crate) fn interval(x: &[f64], u: f64) -> usize {
    let i = x.partition_point(|&b| b <= u);
    i.clamp(1, x.len() - 1) - 1
}

/// The natural cubic spline's second derivatives at the breakpoints (tridiagonal solve).
pub(crate) fn spline_moments(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // Interior equations h_{i-1} m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_i m_{i+1} = 6 (Δ_i − Δ_{i-1}).
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    let (mut diag, mut rhs) = (vec![0.0; n], vec![0.0; n]);
    for i in 1..n - 1 {
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        rhs[i] = 6.0 * (d[i] - d[i - 1]);
    }
    // Forward elimination over the sub-diagonal h_{i-1}, then back substitution with the super-diagonal h_i.
    for i in 2..n - 1 {
        let w = h[i - 1] / diag[i - 1];
        diag[i] -= w * h[i - 1];
        rhs[i] -= w * rhs[i - 1];
    }
    for i in (1..n - 1).rev() {
        m[i] = (rhs[i] - if i + 1 < n - 1 { h[i] * m[i + 1] } else { 0.0 }) / diag[i];
    }
    m
}

impl Lookup1D {
    /// The table's value at `u`.
    pub fn eval(&self, u: f64) -> f64 {
        let (x, y) = (&self.x, &self.y);
        let last = x.len() - 1;
        if u.is_nan() {
            return u;
        }
        let outside = u < x[0] || u > x[last];
        if outside && !self.extrapolate {
            return if u < x[0] { y[0] } else { y[last] };
        }
        let i = interval(x, u);
        let (x0, x1, y0, y1) = (x[i], x[i + 1], y[i], y[i + 1]);
        let t = (u - x0) / (x1 - x0);
        if outside {
            // Linear extrapolation along the end interval.
            return y0 + t * (y1 - y0);
        }
        match self.interp {
            Interp::Linear => y0 + t * (y1 - y0),
            Interp::Nearest => {
                if t < 0.5 {
                    y0
                } else {
                    y1
                }
            }
            Interp::Previous => {
                if u >= x1 {
                    y1
                } else {
                    y0
                }
            }
            Interp::Spline => {
                let h = x1 - x0;
                let (a, b) = (1.0 - t, t);
                a * y0
                    + b * y1
                    + ((a * a * a - a) * self.m[i] + (b * b * b - b) * self.m[i + 1]) * h * h / 6.0
            }
        }
    }
}

impl Block for Lookup1D {
    fn interface(&self) -> Interface {
        siso(true).sample_time(self.sample_time)
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        for (yi, ui) in y.port(0).iter_mut().zip(cx.input(0)) {
            *yi = self.eval(*ui);
        }
        Ok(())
    }
}

/// Breakpoints from parameter `name`: at least two, finite, strictly increasing.
fn breakpoints(p: &Params, name: &str) -> Result<Vec<f64>, ParamError> {
    let v = p
        .vector(name)?
        .ok_or_else(|| ParamError::param(name, None, "is required but missing"))?;
    if v.len() < 2 {
        return Err(ParamError::param(
            name,
            p.span(name),
            format!("needs at least two breakpoints, got {}", v.len()),
        ));
    }
    // The values are finite (the declared check), so `<=` is the negation of `>`.
    if let Some(w) = v.windows(2).position(|w| w[1] <= w[0]) {
        return Err(ParamError::param(
            name,
            p.span(name),
            format!(
                "must be strictly increasing: element {} ({}) is not above element {} ({})",
                w + 1,
                v[w + 1],
                w,
                v[w]
            ),
        ));
    }
    Ok(v)
}

/// The `extrapolation` parameter: `true` for linear.
fn extrapolation(p: &Params) -> Result<bool, ParamError> {
    Ok(p.choice_default("extrapolation", &["clip", "linear"])? == "linear")
}

fn extrapolation_doc() -> ParamDoc {
    ParamDoc {
        name: "extrapolation",
        kind: "string",
        default: "\"clip\"",
        units: "",
        meaning: "beyond the breakpoints: clip (hold the end values) or linear (along the end interval)",
        tunable: false,
        check: Check::Any,
    }
}

pub(crate) fn lookup_1d_doc() -> BlockDoc {
    BlockDoc {
        category: "Lookup Tables",
        summary: "A 1-D lookup table, element-wise: y = table(u) between strictly increasing breakpoints, by linear, \
                  nearest, previous or natural cubic spline interpolation, clipping or extrapolating linearly \
                  beyond them. The table is given inline (`breakpoints`, `table`) or read from two columns \
                  of a CSV file (`file`, `x`, `y`).",
        params: vec![
            ParamDoc {
                name: "breakpoints",
                kind: "vector",
                default: "required unless file",
                units: "",
                meaning: "the input values, strictly increasing, at least two",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "table",
                kind: "vector",
                default: "required unless file",
                units: "",
                meaning: "the output at each breakpoint",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "file",
                kind: "string",
                default: "none",
                units: "",
                meaning: "CSV file with a header row, relative to the diagram: the table's columns `x` and `y`",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "x",
                kind: "string",
                default: "required with file",
                units: "",
                meaning: "the breakpoints' column, strictly increasing",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "y",
                kind: "string",
                default: "required with file",
                units: "",
                meaning: "the table's column",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "method",
                kind: "string",
                default: "\"linear\"",
                units: "",
                meaning: "linear, nearest, previous or spline",
                tunable: false,
                check: Check::Any,
            },
            extrapolation_doc(),
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "u",
            width: "n",
            meaning: "the input looked up",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the table's value",
        }],
        sample_time: "inherited",
        feedthrough: "u",
        other_tunables: "",
    }
}

/// A 1-D table from columns `x` and `y` of CSV file `file` (`x` strictly increasing).
fn csv_table(p: &Params, file: &std::path::Path) -> Result<(Vec<f64>, Vec<f64>), ParamError> {
    for given in ["breakpoints", "table"] {
        if p.get(given).is_some() {
            return Err(ParamError::param(
                given,
                p.span(given),
                "give either `file` (with `x` and `y`) or `breakpoints` and `table`, not both",
            ));
        }
    }
    let col = |name: &str| -> Result<String, ParamError> {
        p.string(name)?.map(str::to_string).ok_or_else(|| {
            ParamError::param(
                name,
                None,
                format!("is required with `file`: the name of the {name} column"),
            )
        })
    };
    let (xc, yc) = (col("x")?, col("y")?);
    let (_, x, y) = crate::signals::SignalFromCsv::read_keyed(file, &xc, Some(&[yc]))
        .map_err(|m| ParamError::param("file", p.span("file"), m))?;
    if x.len() < 2 {
        return Err(ParamError::param(
            "file",
            p.span("file"),
            format!("needs at least two rows, got {}", x.len()),
        ));
    }
    Ok((x, y))
}

pub(crate) fn build_lookup_1d(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let (x, y) = match p.path("file")? {
        Some(f) => csv_table(p, &f)?,
        None => {
            let x = breakpoints(p, "breakpoints")?;
            let y = p
                .vector("table")?
                .ok_or_else(|| ParamError::param("table", None, "is required but missing"))?;
            (x, y)
        }
    };
    if y.len() != x.len() {
        return Err(ParamError::param(
            "table",
            p.span("table"),
            format!("has {} values for {} breakpoints", y.len(), x.len()),
        ));
    }
    let interp = match p.choice_default("method", &["linear", "nearest", "previous", "spline"])? {
        "nearest" => Interp::Nearest,
        "previous" => Interp::Previous,
        "spline" => Interp::Spline,
        _ => Interp::Linear,
    };
    let m = if interp == Interp::Spline {
        spline_moments(&x, &y)
    } else {
        Vec::new()
    };
    Ok(Box::new(Lookup1D {
        x,
        y,
        m,
        interp,
        extrapolate: extrapolation(p)?,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// A 2-D lookup table: rows by `u1`, columns by `u2`.
#[derive(Debug, Clone)]
pub struct Lookup2D {
    /// Row breakpoints.
    pub rows: Vec<f64>,
    /// Column breakpoints.
    pub cols: Vec<f64>,
    /// The table, row-major, `rows.len()` × `cols.len()`.
    pub table: Vec<f64>,
    /// Bilinear (else the nearest point).
    pub linear: bool,
    /// Linear extrapolation beyond the ends (else clipped).
    pub extrapolate: bool,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl Lookup2D {
    /// The index of the interval holding `u` in `x` and the fraction along it, clipped unless extrapolating.
    fn locate(&self, x: &[f64], u: f64) -> (usize, f64) {
        let i = interval(x, u);
        let t = (u - x[i]) / (x[i + 1] - x[i]);
        (
            i,
            if self.extrapolate {
                t
            } else {
                t.clamp(0.0, 1.0)
            },
        )
    }

    /// The table's value at `(u1, u2)`.
    pub fn eval(&self, u1: f64, u2: f64) -> f64 {
        if u1.is_nan() || u2.is_nan() {
            return f64::NAN;
        }
        let nc = self.cols.len();
        let (i, s) = self.locate(&self.rows, u1);
        let (j, t) = self.locate(&self.cols, u2);
        let z = |a: usize, b: usize| self.table[a * nc + b];
        if !self.linear {
            let a = if s < 0.5 { i } else { i + 1 };
            let b = if t < 0.5 { j } else { j + 1 };
            return z(a, b);
        }
        let top = z(i, j) + t * (z(i, j + 1) - z(i, j));
        let bottom = z(i + 1, j) + t * (z(i + 1, j + 1) - z(i + 1, j));
        top + s * (bottom - top)
    }
}

impl Block for Lookup2D {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![
                PortDecl::input("u1", Width::Inherited, true),
                PortDecl::input("u2", Width::Inherited, true),
            ],
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(self.sample_time)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w[0].max(w[1]);
        expand_width("input u1", w[0], n)?;
        expand_width("input u2", w[1], n)?;
        Ok(Layout::outputs(vec![n]))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let (a, b) = (cx.input(0), cx.input(1));
        for (i, yi) in y.port(0).iter_mut().enumerate() {
            *yi = self.eval(a[bcast(a.len(), i)], b[bcast(b.len(), i)]);
        }
        Ok(())
    }
}

pub(crate) fn lookup_2d_doc() -> BlockDoc {
    BlockDoc {
        category: "Lookup Tables",
        summary: "A 2-D lookup table, element-wise: y = table(u1, u2), rows by `u1` and columns by `u2` between strictly \
                  increasing breakpoints, bilinear, nearest or bicubic (tensor-product natural) spline, clipping \
                  or extrapolating linearly beyond them.",
        params: vec![
            ParamDoc {
                name: "row_breakpoints",
                kind: "vector",
                default: "required",
                units: "",
                meaning: "the values of u1, strictly increasing, at least two",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "column_breakpoints",
                kind: "vector",
                default: "required",
                units: "",
                meaning: "the values of u2, strictly increasing, at least two",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "table",
                kind: "matrix",
                default: "required",
                units: "",
                meaning: "the outputs, one row per row breakpoint, one column per column breakpoint",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "method",
                kind: "string",
                default: "\"linear\"",
                units: "",
                meaning: "linear (bilinear), nearest or spline (bicubic natural spline)",
                tunable: false,
                check: Check::Any,
            },
            extrapolation_doc(),
            sample_time_doc("-1"),
        ],
        inputs: vec![
            PortDoc {
                name: "u1",
                width: "n or 1",
                meaning: "the row input",
            },
            PortDoc {
                name: "u2",
                width: "n or 1",
                meaning: "the column input",
            },
        ],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the table's value",
        }],
        sample_time: "inherited",
        feedthrough: "u1, u2",
        other_tunables: "",
    }
}

pub(crate) fn build_lookup_2d(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let rows = breakpoints(p, "row_breakpoints")?;
    let cols = breakpoints(p, "column_breakpoints")?;
    let (r, c, table) = p
        .matrix("table")?
        .ok_or_else(|| ParamError::param("table", None, "is required but missing"))?;
    if (r, c) != (rows.len(), cols.len()) {
        return Err(ParamError::param(
            "table",
            p.span("table"),
            format!(
                "is {r}×{c}; the breakpoints need {}×{}",
                rows.len(),
                cols.len()
            ),
        ));
    }
    let method = p.choice_default("method", &["linear", "nearest", "spline"])?;
    if method == "spline" {
        // The bicubic (tensor-product natural) spline: LookupND's, in two dimensions.
        let axes = [rows, cols].map(|x| crate::lookup_nd::Axis {
            g: crate::lookup_nd::cardinal_moments(&x),
            x,
        });
        return Ok(Box::new(crate::lookup_nd::LookupND {
            axes: axes.into(),
            table,
            interp: Interp::Spline,
            extrapolate: extrapolation(p)?,
            sample_time: sample_time(p, SampleTime::Inherited)?,
        }));
    }
    let linear = method == "linear";
    Ok(Box::new(Lookup2D {
        rows,
        cols,
        table,
        linear,
        extrapolate: extrapolation(p)?,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}

/// A sequence of values at given times within a period, repeated: linear between the points, the period
/// the last time (Simulink's Repeating Sequence).
#[derive(Debug, Clone)]
pub struct RepeatingSequence {
    /// The table over one period: times from 0, the last one the period.
    pub table: Lookup1D,
}

impl Block for RepeatingSequence {
    fn interface(&self) -> Interface {
        Interface::new(vec![], vec![PortDecl::output("y", Width::Fixed(1))])
            .sample_time(SampleTime::Continuous)
            .time_only()
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let period = self.table.x[self.table.x.len() - 1];
        y.port(0)[0] = self.table.eval(cx.t().rem_euclid(period));
        Ok(())
    }
}

pub(crate) fn repeating_sequence_doc() -> BlockDoc {
    BlockDoc {
        category: "Sources",
        summary: "A sequence of values repeated in time, as Simulink's Repeating Sequence: linear between the points \
                  of `times` (from 0, strictly increasing; the last is the period) and `values`. A sawtooth is \
                  times [0, 1], values [0, 1]; a triangle times [0, 1, 2], values [0, 1, 0].",
        params: vec![
            ParamDoc {
                name: "times",
                kind: "vector",
                default: "[0, 2]",
                units: "s",
                meaning: "the points' times over one period: 0 first, strictly increasing, the period last",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "values",
                kind: "vector",
                default: "[0, 2]",
                units: "",
                meaning: "the values at those times",
                tunable: false,
                check: Check::Finite,
            },
        ],
        inputs: vec![],
        outputs: vec![PortDoc {
            name: "y",
            width: "1",
            meaning: "the sequence",
        }],
        sample_time: "continuous",
        feedthrough: "none",
        other_tunables: "",
    }
}

pub(crate) fn build_repeating_sequence(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let times = match p.get("times") {
        Some(_) => breakpoints(p, "times")?,
        None => p.vector_default("times")?,
    };
    if times[0] != 0.0 {
        return Err(ParamError::param(
            "times",
            p.span("times"),
            format!("must start at 0, got {}", times[0]),
        ));
    }
    let values = p.vector_default("values")?;
    if values.len() != times.len() {
        return Err(ParamError::param(
            "values",
            p.span("values"),
            format!("has {} values for {} times", values.len(), times.len()),
        ));
    }
    Ok(Box::new(RepeatingSequence {
        table: Lookup1D {
            x: times,
            y: values,
            m: Vec::new(),
            interp: Interp::Linear,
            extrapolate: false,
            sample_time: SampleTime::Continuous,
        },
    }))
}
