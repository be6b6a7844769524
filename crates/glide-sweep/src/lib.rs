//! Parameter sweeps and Monte Carlo runs of one compiled model: case generation (grid or seeded random),
//! metrics over logged signals, parallel runs with one context per case, and a summary whose bytes do not
//! depend on the number of threads. Shards of a case list run separately and merge into the same summary.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod manifest;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use glide_core::fmt_number;
use glide_core::{Context, Model, Recording, SimOptions, simulate};
use rayon::prelude::*;

pub use manifest::{Manifest, Shard, merge};

/// A problem with a sweep's description.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SweepError(pub String);

/// One swept parameter and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// `block.param`.
    pub name: String,
    /// The values (a range is expanded).
    pub values: Vec<f64>,
}

impl Axis {
    /// Parses `block.param=START:STOP:STEP` (inclusive of STOP within rounding) or `block.param=v1,v2,...`.
    pub fn parse(spec: &str) -> Result<Axis, SweepError> {
        let (name, vals) = spec
            .split_once('=')
            .ok_or_else(|| SweepError(format!("`{spec}`: expected block.param=values")))?;
        let name = name.trim();
        if !name.contains('.') {
            return Err(SweepError(format!(
                "`{spec}`: expected block.param before `=`"
            )));
        }
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| SweepError(format!("`{spec}`: `{t}` is not a finite number")))
        };
        let values = if vals.contains(':') {
            let parts: Vec<&str> = vals.split(':').collect();
            let [a, b, h] = parts.as_slice() else {
                return Err(SweepError(format!("`{spec}`: a range is START:STOP:STEP")));
            };
            let (a, b, h) = (num(a)?, num(b)?, num(h)?);
            if h <= 0.0 || b < a {
                return Err(SweepError(format!(
                    "`{spec}`: need STEP > 0 and STOP >= START"
                )));
            }
            let n = ((b - a) / h + 1e-9).floor() as usize + 1;
            if n > 1_000_000 {
                return Err(SweepError(format!("`{spec}`: {n} values is too many")));
            }
            // `0.1:0.8:0.1` should give 0.3, not 0.30000000000000004: round to the decimals written.
            let decimals = |t: &str| {
                let t = t.trim();
                (!t.contains(['e', 'E'])).then(|| t.split_once('.').map_or(0, |(_, f)| f.len()))
            };
            let digits = match (decimals(parts[0]), decimals(parts[2])) {
                (Some(x), Some(y)) if x.max(y) <= 15 => Some(x.max(y) as i32),
                _ => None,
            };
            (0..n)
                .map(|k| {
                    let v = a + k as f64 * h;
                    digits.map_or(v, |d| {
                        let s = 10f64.powi(d);
                        (v * s).round() / s
                    })
                })
                .collect()
        } else {
            vals.split(',').map(num).collect::<Result<Vec<_>, _>>()?
        };
        if values.is_empty() {
            return Err(SweepError(format!("`{spec}`: no values")));
        }
        Ok(Axis {
            name: name.to_string(),
            values,
        })
    }
}

/// How cases are drawn from the axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Every combination, the last axis varying fastest.
    Grid,
    /// `n` cases, each parameter uniform between its axis' smallest and largest value, from `seed`.
    Random {
        /// Number of cases.
        n: usize,
        /// Sweep seed.
        seed: u64,
    },
}

/// SplitMix64, a well-mixed 64-bit hash (per-case seeds and random draws).
pub fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The most cases one sweep plans, grid or random (each case's values are kept in memory and written to
/// the manifest).
pub const MAX_CASES: usize = 10_000_000;

/// The parameter values of every case, in case order.
pub fn cases(axes: &[Axis], mode: Mode) -> Result<Vec<Vec<f64>>, SweepError> {
    match mode {
        Mode::Grid => {
            let total = axes
                .iter()
                .try_fold(1usize, |acc, a| acc.checked_mul(a.values.len()))
                .filter(|&n| n <= MAX_CASES);
            let total = total
                .ok_or_else(|| SweepError("the grid has more than 10 000 000 cases".into()))?;
            Ok((0..total)
                .map(|mut k| {
                    let mut row = vec![0.0; axes.len()];
                    for (i, a) in axes.iter().enumerate().rev() {
                        row[i] = a.values[k % a.values.len()];
                        k /= a.values.len();
                    }
                    row
                })
                .collect())
        }
        Mode::Random { n, .. } if n > MAX_CASES => Err(SweepError(format!(
            "--random {n}: at most 10 000 000 cases"
        ))),
        Mode::Random { n, seed } => Ok((0..n as u64)
            .map(|c| {
                axes.iter()
                    .enumerate()
                    .map(|(i, a)| {
                        let lo = a.values.iter().copied().fold(f64::INFINITY, f64::min);
                        let hi = a.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        let u = (splitmix(seed ^ splitmix(c) ^ splitmix(i as u64 + 0x5eed)) >> 11)
                            as f64
                            / (1u64 << 53) as f64;
                        lo + u * (hi - lo)
                    })
                    .collect()
            })
            .collect()),
    }
}

/// A reduction of a logged signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reduce {
    /// Root mean square.
    Rms,
    /// Largest value.
    Max,
    /// Smallest value.
    Min,
    /// Mean.
    Mean,
    /// Last value.
    Final,
}

/// A metric `NAME=f(signal[, t0, t1])` or `NAME=f(abs(signal)...)` over a logged column.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// Column name in the summary.
    pub name: String,
    /// Reduction.
    pub reduce: Reduce,
    /// Take the absolute value first.
    pub abs: bool,
    /// Logged column, `block.port[i]` (`block.port` means element 0).
    pub signal: String,
    /// Time window.
    pub window: (f64, f64),
}

impl Metric {
    /// Parses `name=rms(scope.in)` style specifications.
    pub fn parse(spec: &str) -> Result<Metric, SweepError> {
        let bad = |m: &str| SweepError(format!("metric `{spec}`: {m}"));
        let (name, expr) = spec
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=EXPR"))?;
        let expr = expr.trim();
        let open = expr
            .find('(')
            .ok_or_else(|| bad("expected f(signal), f one of rms, max, min, mean, final"))?;
        let reduce = match &expr[..open] {
            "rms" => Reduce::Rms,
            "max" => Reduce::Max,
            "min" => Reduce::Min,
            "mean" => Reduce::Mean,
            "final" => Reduce::Final,
            other => {
                return Err(bad(&format!(
                    "unknown function `{other}`; use rms, max, min, mean or final"
                )));
            }
        };
        let inner = expr[open + 1..]
            .strip_suffix(')')
            .ok_or_else(|| bad("missing `)`"))?;
        let (inner, abs) = match inner.strip_prefix("abs(") {
            Some(rest) => {
                let close = rest
                    .find(')')
                    .ok_or_else(|| bad("missing `)` after abs("))?;
                (format!("{}{}", &rest[..close], &rest[close + 1..]), true)
            }
            None => (inner.to_string(), false),
        };
        let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
        let signal = parts[0].to_string();
        if signal.is_empty() {
            return Err(bad("missing signal"));
        }
        let window = match parts.as_slice() {
            [_] => (f64::NEG_INFINITY, f64::INFINITY),
            [_, a, b] => {
                let p = |t: &str| {
                    t.parse::<f64>()
                        .map_err(|_| bad(&format!("`{t}` is not a time")))
                };
                (p(a)?, p(b)?)
            }
            _ => return Err(bad("expected f(signal) or f(signal, t0, t1)")),
        };
        let name = name.trim();
        if name.is_empty() || name.contains(',') {
            return Err(bad("the metric needs a name without commas"));
        }
        Ok(Metric {
            name: name.to_string(),
            reduce,
            abs,
            signal,
            window,
        })
    }

    /// The column this metric reads, checked against the model's logged names.
    pub fn column(&self, names: &[String]) -> Result<String, SweepError> {
        let want = if self.signal.contains('[') {
            self.signal.clone()
        } else {
            format!("{}[0]", self.signal)
        };
        if names.contains(&want) {
            Ok(want)
        } else {
            // A signal feeding two scopes is logged twice; list it once.
            let mut listed: Vec<&str> = Vec::new();
            for n in names {
                if !listed.contains(&n.as_str()) {
                    listed.push(n);
                }
            }
            Err(SweepError(format!(
                "metric `{}`: no logged signal `{want}`; logged: {}",
                self.name,
                listed.join(", ")
            )))
        }
    }

    /// Evaluates the metric on a recording.
    pub fn eval(&self, rec: &Recording, column: &str) -> f64 {
        let Some(col) = rec.column(column) else {
            return f64::NAN;
        };
        let vals: Vec<f64> = rec
            .times()
            .iter()
            .zip(col)
            .filter(|(t, _)| **t >= self.window.0 && **t <= self.window.1)
            .map(|(_, v)| if self.abs { v.abs() } else { v })
            .collect();
        if vals.is_empty() {
            return f64::NAN;
        }
        match self.reduce {
            Reduce::Rms => (vals.iter().map(|v| v * v).sum::<f64>() / vals.len() as f64).sqrt(),
            Reduce::Max => vals.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Reduce::Min => vals.iter().copied().fold(f64::INFINITY, f64::min),
            Reduce::Mean => vals.iter().sum::<f64>() / vals.len() as f64,
            Reduce::Final => vals[vals.len() - 1],
        }
    }
}

/// How one case ended.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseResult {
    /// Case index.
    pub index: usize,
    /// Parameter values.
    pub params: Vec<f64>,
    /// Metric values.
    pub metrics: Vec<f64>,
    /// `ok`, `stopped` or `failed`.
    pub status: &'static str,
    /// The failure or stop message.
    pub message: String,
}

/// Live counts of a running sweep, for a progress display.
#[derive(Debug, Default)]
pub struct Counters {
    /// Cases finished, whatever their status.
    pub done: AtomicUsize,
    /// Cases that failed.
    pub failed: AtomicUsize,
}

/// A per-case hook: the case index and its context after the run.
pub type KeepFn<'k> = dyn Fn(usize, &Context) + Sync + 'k;

/// Everything a sweep needs besides the cases.
#[derive(Debug)]
pub struct Sweep<'a> {
    /// The compiled model, shared by every case.
    pub model: &'a Model,
    /// Simulation settings.
    pub options: SimOptions,
    /// The swept parameters.
    pub axes: Vec<Axis>,
    /// The metrics.
    pub metrics: Vec<Metric>,
    /// Sweep seed: every tunable `seed` parameter (noise blocks) gets a seed derived from it and the case.
    pub seed: u64,
}

impl Sweep<'_> {
    fn columns(&self) -> Result<Vec<String>, SweepError> {
        for a in &self.axes {
            self.model
                .param(&a.name)
                .map_err(|e| SweepError(e.to_string()))?;
        }
        self.metrics
            .iter()
            .map(|m| m.column(self.model.logged_names()))
            .collect()
    }

    /// Runs one case in its own context; `keep` sees the finished context (to save the case's outputs).
    fn run_case(
        &self,
        index: usize,
        params: &[f64],
        columns: &[String],
        keep: Option<&KeepFn<'_>>,
    ) -> CaseResult {
        let mut ctx = Context::new(self.model);
        let fail = |m: String| CaseResult {
            index,
            params: params.to_vec(),
            metrics: vec![f64::NAN; columns.len()],
            status: "failed",
            message: m,
        };
        for (a, v) in self.axes.iter().zip(params) {
            if let Err(e) = ctx.set_param(self.model, &a.name, &[*v]) {
                return fail(e.to_string());
            }
        }
        for name in self
            .model
            .param_names()
            .iter()
            .filter(|n| n.ends_with(".seed"))
        {
            // Hash the whole name: two noise blocks must not share a stream.
            let h = name
                .bytes()
                .fold(0x6a09_e667_f3bc_c909_u64, |h, b| splitmix(h ^ u64::from(b)));
            let s = splitmix(self.seed ^ splitmix(index as u64) ^ h) >> 11;
            if let Err(e) = ctx.set_param(self.model, name, &[s as f64]) {
                return fail(e.to_string());
            }
        }
        let out = simulate(self.model, &mut ctx, &self.options, &mut ());
        if let Some(k) = keep {
            k(index, &ctx);
        }
        let metrics = self
            .metrics
            .iter()
            .zip(columns)
            .map(|(m, c)| m.eval(ctx.recording(), c))
            .collect();
        match (out.error, out.stopped) {
            (Some(e), _) => CaseResult {
                index,
                params: params.to_vec(),
                metrics,
                status: "failed",
                message: e.to_string(),
            },
            (None, Some(m)) => CaseResult {
                index,
                params: params.to_vec(),
                metrics,
                status: "stopped",
                message: m,
            },
            (None, None) => CaseResult {
                index,
                params: params.to_vec(),
                metrics,
                status: "ok",
                message: String::new(),
            },
        }
    }

    /// Runs the cases with indices `indices` on `jobs` threads; results come back in case order. `cancel`
    /// stops starting new cases; `counts` counts finished and failed ones (for a progress display); `keep`,
    /// if given, sees every finished case's context (failed ones too) on the worker thread that ran it, where
    /// the front end saves the case's outputs (`glide sweep --keep-runs`).
    pub fn run(
        &self,
        all: &[Vec<f64>],
        indices: std::ops::Range<usize>,
        jobs: usize,
        cancel: &AtomicBool,
        counts: &Counters,
        keep: Option<&KeepFn<'_>>,
    ) -> Result<Vec<CaseResult>, SweepError> {
        let columns = self.columns()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.max(1))
            .build()
            .map_err(|e| SweepError(e.to_string()))?;
        let results: Vec<Option<CaseResult>> = pool.install(|| {
            indices
                .into_par_iter()
                .map(|i| {
                    if cancel.load(Ordering::Relaxed) {
                        return None;
                    }
                    let r = self.run_case(i, &all[i], &columns, keep);
                    if r.status == "failed" {
                        counts.failed.fetch_add(1, Ordering::Relaxed);
                    }
                    counts.done.fetch_add(1, Ordering::Relaxed);
                    Some(r)
                })
                .collect()
        });
        Ok(results.into_iter().flatten().collect())
    }

    /// The summary's header line.
    pub fn header(&self) -> String {
        header(self.axes.iter().map(|a| a.name.as_str()), &self.metrics)
    }
}

/// The summary's header line for these parameter names and metrics: `case`, the parameters, the metrics,
/// `status`, `message`.
pub fn header<'a>(params: impl IntoIterator<Item = &'a str>, metrics: &'a [Metric]) -> String {
    let mut h = vec!["case"];
    h.extend(params);
    h.extend(metrics.iter().map(|m| m.name.as_str()));
    h.extend(["status", "message"]);
    h.join(",")
}

/// One summary line per result (CSV; messages quoted).
///
/// Written by hand, not with the `csv` crate every other table uses: the summary's bytes are the contract
/// between a single-machine sweep, its shards and their merge, and its `message` field is always quoted
/// (with `"` written as `'`), which the crate's writer cannot do for one field alone.
pub fn rows(results: &[CaseResult]) -> String {
    let mut s = String::new();
    for r in results {
        let mut cells = vec![r.index.to_string()];
        cells.extend(r.params.iter().map(|&v| fmt_number(v)));
        cells.extend(r.metrics.iter().map(|&v| fmt_number(v)));
        cells.push(r.status.to_string());
        cells.push(format!(
            "\"{}\"",
            r.message.replace('"', "'").replace('\n', " ")
        ));
        s += &cells.join(",");
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_and_grid() {
        let a = Axis::parse("kp.k=1:2:0.5").unwrap();
        assert_eq!(a.values, vec![1.0, 1.5, 2.0]);
        // Values are the decimals as written (0.1 + 2 × 0.1 is 0.30000000000000004 in f64).
        let r = Axis::parse("c.radius=0.1:0.8:0.1").unwrap();
        assert_eq!(r.values, vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]);
        assert_eq!(Axis::parse("c.k=0:3e-3:1e-3").unwrap().values.len(), 4);
        let b = Axis::parse("ki.k=0,3").unwrap();
        let c = cases(&[a, b], Mode::Grid).unwrap();
        assert_eq!(
            c,
            vec![
                vec![1.0, 0.0],
                vec![1.0, 3.0],
                vec![1.5, 0.0],
                vec![1.5, 3.0],
                vec![2.0, 0.0],
                vec![2.0, 3.0]
            ]
        );
        assert!(
            Axis::parse("k=1").is_err()
                && Axis::parse("a.k=1:0:1").is_err()
                && Axis::parse("a.k=x").is_err()
        );
        let r = cases(
            &[Axis::parse("a.k=-1,1").unwrap()],
            Mode::Random { n: 1000, seed: 3 },
        )
        .unwrap();
        assert!(r.iter().all(|v| (-1.0..=1.0).contains(&v[0])));
        let mean = r.iter().map(|v| v[0]).sum::<f64>() / 1000.0;
        assert!(
            mean.abs() < 0.1,
            "uniform on [-1, 1] has mean 0 (standard error 0.018): {mean}"
        );
        assert_eq!(
            r,
            cases(
                &[Axis::parse("a.k=-1,1").unwrap()],
                Mode::Random { n: 1000, seed: 3 }
            )
            .unwrap()
        );
    }

    #[test]
    fn metrics_parse() {
        let m = Metric::parse("peak=max(abs(err.y), 1, 5)").unwrap();
        assert_eq!(
            (m.reduce, m.abs, m.signal.as_str(), m.window),
            (Reduce::Max, true, "err.y", (1.0, 5.0))
        );
        assert!(Metric::parse("x=median(a.y)").is_err());
        assert!(Metric::parse("rms(a.y)").is_err());
    }
}
