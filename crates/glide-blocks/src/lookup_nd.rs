//! `LookupND`, Simulink's n-D Lookup Table: a table over the grid of up to ten breakpoint vectors, read by
//! multilinear, nearest or tensor-product natural cubic spline interpolation, clipping or extrapolating
//! linearly beyond the ends. The spline is evaluated through its cardinal functions (each knot's weight is
//! linear in the data, precomputed per dimension), so an evaluation solves nothing and allocates nothing.

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    ParamValue, Params, PortDecl, PortDoc, SampleTime, Spanned, Width,
};

use crate::lookup::{Interp, interval, spline_moments};
use crate::{bcast, sample_time, sample_time_doc};

/// Most dimensions a table may have.
pub const MAX_DIMS: usize = 10;

/// Largest number of table entries accepted.
const MAX_ENTRIES: usize = 1 << 22;

/// One dimension of a table: its breakpoints and, for the spline, the moments of each cardinal function
/// (`g[j * n + k]`: the second derivative at knot `j` of the spline through 1 at knot `k`, 0 elsewhere).
#[derive(Debug, Clone)]
pub struct Axis {
    /// Breakpoints, strictly increasing, at least two.
    pub x: Vec<f64>,
    /// The cardinal splines' moments (empty unless the method is the spline).
    pub g: Vec<f64>,
}

/// An n-dimensional lookup table.
#[derive(Debug, Clone)]
pub struct LookupND {
    /// The dimensions, first to last.
    pub axes: Vec<Axis>,
    /// The table, the last dimension fastest.
    pub table: Vec<f64>,
    /// Linear, nearest or spline (previous is not offered).
    pub interp: Interp,
    /// Linear extrapolation along the end intervals (else the inputs are clipped to the ends).
    pub extrapolate: bool,
    /// Sample time.
    pub sample_time: SampleTime,
}

impl LookupND {
    /// Writes dimension `d`'s weights for input `u` into `w` (one per breakpoint) and gives the range of
    /// breakpoints with a nonzero weight.
    fn weights(&self, d: usize, u: f64, w: &mut [f64]) -> (usize, usize) {
        let ax = &self.axes[d];
        let (x, n) = (&ax.x, ax.x.len());
        let outside = u < x[0] || u > x[n - 1];
        let u = if outside && !self.extrapolate {
            u.clamp(x[0], x[n - 1])
        } else {
            u
        };
        let i = interval(x, u);
        let t = (u - x[i]) / (x[i + 1] - x[i]);
        if outside && self.extrapolate {
            // Along the end interval, whatever the method (as Lookup1D).
            w[i] = 1.0 - t;
            w[i + 1] = t;
            return (i, i + 1);
        }
        match self.interp {
            Interp::Nearest | Interp::Previous => {
                let k = if t < 0.5 { i } else { i + 1 };
                w[k] = 1.0;
                (k, k)
            }
            Interp::Linear => {
                w[i] = 1.0 - t;
                w[i + 1] = t;
                (i, i + 1)
            }
            Interp::Spline => {
                let h = x[i + 1] - x[i];
                let (a, b) = (1.0 - t, t);
                let (ca, cb) = ((a * a * a - a) * h * h / 6.0, (b * b * b - b) * h * h / 6.0);
                for (k, wk) in w.iter_mut().enumerate().take(n) {
                    *wk = ca * ax.g[i * n + k] + cb * ax.g[(i + 1) * n + k];
                }
                w[i] += a;
                w[i + 1] += b;
                (0, n - 1)
            }
        }
    }

    /// The table's value at `u` (one value per dimension); `w` holds the weights, one per breakpoint of
    /// every dimension.
    pub fn eval(&self, u: &[f64], w: &mut [f64]) -> f64 {
        if u.iter().any(|v| v.is_nan()) {
            return f64::NAN;
        }
        let nd = self.axes.len();
        let mut lo = [0usize; MAX_DIMS];
        let mut hi = [0usize; MAX_DIMS];
        let mut off = [0usize; MAX_DIMS];
        let mut stride = [0usize; MAX_DIMS];
        let mut at = 0;
        for d in 0..nd {
            off[d] = at;
            let n = self.axes[d].x.len();
            (lo[d], hi[d]) = self.weights(d, u[d], &mut w[at..at + n]);
            at += n;
        }
        let mut s = 1;
        for d in (0..nd).rev() {
            stride[d] = s;
            s *= self.axes[d].x.len();
        }
        // Every combination of the supports, odometer-wise, the last dimension fastest.
        let mut idx = lo;
        let mut sum = 0.0;
        loop {
            let mut weight = 1.0;
            let mut flat = 0;
            for d in 0..nd {
                weight *= w[off[d] + idx[d]];
                flat += idx[d] * stride[d];
            }
            sum += weight * self.table[flat];
            let mut d = nd;
            loop {
                if d == 0 {
                    return sum;
                }
                d -= 1;
                if idx[d] < hi[d] {
                    idx[d] += 1;
                    break;
                }
                idx[d] = lo[d];
            }
        }
    }

    /// How many weights an evaluation needs.
    fn n_weights(&self) -> usize {
        self.axes.iter().map(|a| a.x.len()).sum()
    }
}

/// The scratch of an evaluation: each input's values and the weights.
#[derive(Debug)]
struct Scratch {
    u: Vec<f64>,
    w: Vec<f64>,
}

impl Block for LookupND {
    fn interface(&self) -> Interface {
        Interface::new(
            (1..=self.axes.len())
                .map(|i| PortDecl::input(&format!("u{i}"), Width::Inherited, true))
                .collect(),
            vec![PortDecl::output("y", Width::Inherited)],
        )
        .sample_time(self.sample_time)
    }

    fn configure(&self, w: &[usize]) -> Result<Layout, String> {
        let n = w.iter().copied().max().unwrap_or(1);
        for (i, &wi) in w.iter().enumerate() {
            crate::expand_width(&format!("input u{}", i + 1), wi, n)?;
        }
        Ok(Layout::outputs(vec![n]))
    }

    fn new_run_state(&self) -> Option<Box<dyn std::any::Any + Send>> {
        Some(Box::new(Scratch {
            u: vec![0.0; self.axes.len()],
            w: vec![0.0; self.n_weights()],
        }))
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let mut s = cx
            .run_state::<Scratch>()
            .ok_or_else(|| BlockError::new("the lookup's scratch is missing"))?;
        let Scratch { u, w } = &mut *s;
        for (e, ye) in y.port(0).iter_mut().enumerate() {
            for (d, ud) in u.iter_mut().enumerate() {
                let v = cx.input(d);
                *ud = v[bcast(v.len(), e)];
            }
            *ye = self.eval(u, w);
        }
        Ok(())
    }
}

pub(crate) fn lookup_nd_doc() -> BlockDoc {
    BlockDoc {
        category: "Lookup Tables",
        summary: "An n-D lookup table (Simulink's n-D Lookup Table), element-wise: y = table(u1, ..., un) over the \
                  grid of strictly increasing breakpoint vectors, one per dimension (up to 10), by \
                  multilinear, nearest or tensor-product natural cubic spline interpolation, clipping at the \
                  ends or extrapolating linearly along the end intervals.",
        params: vec![
            ParamDoc {
                name: "breakpoints",
                kind: "list of vectors",
                default: "required",
                units: "",
                meaning: "one strictly increasing vector of at least two values per dimension",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "table",
                kind: "nested lists or vector",
                default: "required",
                units: "",
                meaning: "the values at the grid points: lists nested one level per dimension, or one flat \
                          list with the last dimension fastest",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "method",
                kind: "string",
                default: "\"linear\"",
                units: "",
                meaning: "linear (multilinear), nearest or spline",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "extrapolation",
                kind: "string",
                default: "\"clip\"",
                units: "",
                meaning: "beyond the breakpoints: clip (hold the end values) or linear (along the end interval)",
                tunable: false,
                check: Check::Any,
            },
            sample_time_doc("-1"),
        ],
        inputs: vec![PortDoc {
            name: "u1, u2, ...",
            width: "n or 1",
            meaning: "the coordinates, one input per dimension",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "n",
            meaning: "the table's value",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

/// The numbers of a table given as nested lists (one level per dimension, sizes `dims`) or one flat list,
/// the last dimension fastest.
fn table_values(v: &Spanned<ParamValue>, dims: &[usize]) -> Result<Vec<f64>, String> {
    let total: usize = dims.iter().product();
    let mut out = Vec::with_capacity(total);
    let ParamValue::List(items) = &v.value else {
        return Err(format!(
            "expected lists of numbers, found {}",
            v.value.kind()
        ));
    };
    let flat = items
        .iter()
        .all(|i| matches!(i.value, ParamValue::Number(_)));
    if flat && items.len() == total && dims.len() > 1 {
        for i in items {
            if let ParamValue::Number(x) = i.value {
                out.push(x);
            }
        }
    } else {
        nested(v, dims, 0, &mut out)?;
    }
    if let Some(x) = out.iter().find(|x| !x.is_finite()) {
        return Err(format!("table values must be finite, found {x}"));
    }
    Ok(out)
}

/// Appends the numbers of nested list `v` at depth `d`, checking each level's length.
fn nested(
    v: &Spanned<ParamValue>,
    dims: &[usize],
    d: usize,
    out: &mut Vec<f64>,
) -> Result<(), String> {
    match &v.value {
        ParamValue::Number(x) if d == dims.len() => {
            out.push(*x);
            Ok(())
        }
        ParamValue::List(items) if d < dims.len() => {
            if items.len() != dims[d] {
                return Err(format!(
                    "dimension {} of the table has {} entries for {} breakpoints",
                    d + 1,
                    items.len(),
                    dims[d]
                ));
            }
            items.iter().try_for_each(|i| nested(i, dims, d + 1, out))
        }
        other => Err(format!(
            "the table nests {} levels deep (one per dimension); found {} at depth {}",
            dims.len(),
            other.kind(),
            d + 1
        )),
    }
}

/// One dimension's breakpoints, checked: at least two, finite, strictly increasing.
fn axis_breakpoints(v: &Spanned<ParamValue>, d: usize) -> Result<Vec<f64>, String> {
    let ParamValue::List(items) = &v.value else {
        return Err(format!(
            "breakpoints of dimension {} must be a list of numbers, found {}",
            d + 1,
            v.value.kind()
        ));
    };
    let mut x = Vec::with_capacity(items.len());
    for i in items {
        match i.value {
            ParamValue::Number(b) if b.is_finite() => x.push(b),
            _ => {
                return Err(format!(
                    "breakpoints of dimension {} must be finite numbers",
                    d + 1
                ));
            }
        }
    }
    if x.len() < 2 {
        return Err(format!(
            "dimension {} needs at least two breakpoints, got {}",
            d + 1,
            x.len()
        ));
    }
    if let Some(k) = x.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "breakpoints of dimension {} must be strictly increasing: element {} ({}) is not above element {k} ({})",
            d + 1,
            k + 1,
            x[k + 1],
            x[k]
        ));
    }
    Ok(x)
}

/// The cardinal splines' moments on breakpoints `x`: column `k` is the moments of the data `e_k`.
pub(crate) fn cardinal_moments(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut g = vec![0.0; n * n];
    let mut e = vec![0.0; n];
    for k in 0..n {
        e.fill(0.0);
        e[k] = 1.0;
        for (j, m) in spline_moments(x, &e).into_iter().enumerate() {
            g[j * n + k] = m;
        }
    }
    g
}

pub(crate) fn build_lookup_nd(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let err = |name: &str, m: String| ParamError::param(name, p.span(name), m);
    let bp = p
        .get("breakpoints")
        .ok_or_else(|| ParamError::param("breakpoints", None, "is required but missing"))?;
    let ParamValue::List(dims) = &bp.value else {
        return Err(err(
            "breakpoints",
            format!(
                "must be a list of breakpoint vectors, one per dimension, found {}",
                bp.value.kind()
            ),
        ));
    };
    if dims.is_empty() || dims.len() > MAX_DIMS {
        return Err(err(
            "breakpoints",
            format!("a table has 1 to {MAX_DIMS} dimensions, got {}", dims.len()),
        ));
    }
    let interp = match p.choice_default("method", &["linear", "nearest", "spline"])? {
        "nearest" => Interp::Nearest,
        "spline" => Interp::Spline,
        _ => Interp::Linear,
    };
    let mut axes = Vec::with_capacity(dims.len());
    let mut total: usize = 1;
    for (d, v) in dims.iter().enumerate() {
        let x = axis_breakpoints(v, d).map_err(|m| err("breakpoints", m))?;
        total = total.saturating_mul(x.len());
        if total > MAX_ENTRIES {
            return Err(err(
                "breakpoints",
                format!("the grid has more than {MAX_ENTRIES} points"),
            ));
        }
        let g = if interp == Interp::Spline {
            cardinal_moments(&x)
        } else {
            Vec::new()
        };
        axes.push(Axis { x, g });
    }
    let sizes: Vec<usize> = axes.iter().map(|a| a.x.len()).collect();
    let tv = p
        .get("table")
        .ok_or_else(|| ParamError::param("table", None, "is required but missing"))?;
    let table = table_values(tv, &sizes).map_err(|m| err("table", m))?;
    if table.len() != total {
        return Err(err(
            "table",
            format!("has {} values for a grid of {total} points", table.len()),
        ));
    }
    let extrapolate = p.choice_default("extrapolation", &["clip", "linear"])? == "linear";
    Ok(Box::new(LookupND {
        axes,
        table,
        interp,
        extrapolate,
        sample_time: sample_time(p, SampleTime::Inherited)?,
    }))
}
