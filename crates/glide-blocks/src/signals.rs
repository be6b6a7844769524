//! More sources: Ramp, Pulse, Clock, Chirp, RandomNumber, BandLimitedWhiteNoise, SignalFromCsv, SignalGenerator.

use std::path::Path;

use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Event, Interface, Layout, Outputs, ParamDoc,
    ParamError, Params, PortDecl, PortDoc, SampleTime, StateMut, Width,
};

use crate::sample_time_doc;

fn source(width: usize, st: SampleTime) -> Interface {
    Interface::new(vec![], vec![PortDecl::output("y", Width::Fixed(width))]).sample_time(st)
}

fn no_inputs_doc(
    category: &'static str,
    summary: &'static str,
    params: Vec<ParamDoc>,
    width: &'static str,
    st: &'static str,
) -> BlockDoc {
    BlockDoc {
        category,
        summary,
        params,
        inputs: vec![],
        outputs: vec![PortDoc {
            name: "y",
            width,
            meaning: "the signal",
        }],
        sample_time: st,
        feedthrough: "none (no inputs)",
        other_tunables: "",
    }
}

/// `initial + slope * max(0, t - start)`; the kink is a time event.
#[derive(Debug, Clone)]
pub struct Ramp {
    /// Slope per second.
    pub slope: f64,
    /// Start time.
    pub start: f64,
    /// Value before the start.
    pub initial: f64,
}

impl Block for Ramp {
    fn interface(&self) -> Interface {
        source(1, SampleTime::Continuous)
            .param("slope", vec![self.slope])
            .param("start", vec![self.start])
            .param("initial", vec![self.initial])
            .with_time_events()
            .time_only()
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0)[0] = cx.scalar(2) + cx.scalar(0) * (cx.t() - cx.scalar(1)).max(0.0);
        Ok(())
    }

    fn next_time_event(&self, cx: &Cx<'_>) -> Option<f64> {
        (cx.t() < cx.scalar(1)).then(|| cx.scalar(1))
    }
}

pub(crate) fn ramp_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "A ramp: `initial` until `start`, then rising at `slope` per second. The solver lands on the start time.",
        vec![
            ParamDoc {
                name: "slope",
                kind: "number",
                default: "1",
                units: "1/s",
                meaning: "slope",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "start",
                kind: "number",
                default: "0",
                units: "s",
                meaning: "start time",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "initial",
                kind: "number",
                default: "0",
                units: "",
                meaning: "value before the start",
                tunable: true,
                check: Check::Finite,
            },
        ],
        "1",
        "continuous",
    )
}

pub(crate) fn build_ramp(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Ramp {
        slope: p.number_default("slope")?,
        start: p.number_default("start")?,
        initial: p.number_default("initial")?,
    }))
}

/// A rectangular pulse train; its edges are time events and the level changes only at them.
#[derive(Debug, Clone)]
pub struct Pulse {
    /// High level.
    pub amplitude: f64,
    /// Period in s.
    pub period: f64,
    /// Pulse width in percent of the period.
    pub width: f64,
    /// Delay of the first rising edge in s.
    pub delay: f64,
}

impl Pulse {
    /// Whether the pulse is high at `t` (right-continuous), and the next edge after `t`.
    fn phase(&self, t: f64) -> (bool, f64) {
        if t < self.delay {
            return (false, self.delay);
        }
        let tol = 1e-9 * self.period;
        let k = ((t - self.delay + tol) / self.period).floor();
        let start = self.delay + k * self.period;
        let fall = start + self.width / 100.0 * self.period;
        if t + tol < fall {
            (true, fall)
        } else {
            (false, start + self.period)
        }
    }
}

impl Block for Pulse {
    fn interface(&self) -> Interface {
        source(1, SampleTime::Continuous)
            .param("amplitude", vec![self.amplitude])
            .with_time_events()
    }

    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1]).work(1))
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        s.work[0] = f64::from(u8::from(self.phase(cx.t()).0));
        Ok(())
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0)[0] = if cx.work()[0] > 0.5 {
            cx.scalar(0)
        } else {
            0.0
        };
        Ok(())
    }

    fn next_time_event(&self, cx: &Cx<'_>) -> Option<f64> {
        Some(self.phase(cx.t()).1)
    }

    fn event(&self, cx: &Cx<'_>, ev: &Event<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        if ev.time_event {
            s.work[0] = f64::from(u8::from(self.phase(cx.t()).0));
        }
        Ok(())
    }
}

pub(crate) fn pulse_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "A pulse train: `amplitude` for `width` percent of each `period`, 0 otherwise, the first pulse rising at \
         `delay`. Edges are time events, so solver stages never see an edge early.",
        vec![
            ParamDoc {
                name: "amplitude",
                kind: "number",
                default: "1",
                units: "",
                meaning: "high level",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "period",
                kind: "number",
                default: "1",
                units: "s",
                meaning: "period, > 0",
                tunable: false,
                check: Check::Positive,
            },
            ParamDoc {
                name: "width",
                kind: "number",
                default: "50",
                units: "%",
                meaning: "share of the period spent high, in (0, 100)",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "delay",
                kind: "number",
                default: "0",
                units: "s",
                meaning: "time of the first rising edge",
                tunable: false,
                check: Check::Finite,
            },
        ],
        "1",
        "continuous",
    )
}

pub(crate) fn build_pulse(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let period = p.number_default("period")?;
    let width = p.number_default("width")?;
    if !(width > 0.0 && width < 100.0) {
        return Err(ParamError::param(
            "width",
            p.span("width"),
            format!("must be in (0, 100) percent, got {width}"),
        ));
    }
    Ok(Box::new(Pulse {
        amplitude: p.number_default("amplitude")?,
        period,
        width,
        delay: p.number_default("delay")?,
    }))
}

/// Simulation time.
#[derive(Debug, Clone, Default)]
pub struct Clock;

impl Block for Clock {
    fn interface(&self) -> Interface {
        source(1, SampleTime::Continuous).time_only()
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0)[0] = cx.t();
        Ok(())
    }
}

pub(crate) fn clock_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "Outputs the simulation time.",
        vec![],
        "1",
        "continuous",
    )
}

pub(crate) fn build_clock(_p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(Clock))
}

/// A linear chirp `A sin(2π (f0 t + (f1 - f0) t² / (2 T)))`: frequency f0 at t = 0 rising to f1 at T.
#[derive(Debug, Clone)]
pub struct Chirp {
    /// Amplitude.
    pub amplitude: f64,
    /// Initial frequency, Hz.
    pub f0: f64,
    /// Frequency at `target_time`, Hz.
    pub f1: f64,
    /// Target time, s.
    pub target_time: f64,
}

impl Block for Chirp {
    fn interface(&self) -> Interface {
        source(1, SampleTime::Continuous)
            .param("amplitude", vec![self.amplitude])
            .time_only()
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let t = cx.t();
        let phase = 2.0
            * std::f64::consts::PI
            * (self.f0 * t + (self.f1 - self.f0) * t * t / (2.0 * self.target_time));
        y.port(0)[0] = cx.scalar(0) * phase.sin();
        Ok(())
    }
}

pub(crate) fn chirp_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "A linear frequency sweep A sin(2π (f0 t + (f1 - f0) t²/(2 T))): the instantaneous frequency is f0 at t = 0 \
         and f1 at t = T (`target_time`), in Hz as Simulink's Chirp Signal.",
        vec![
            ParamDoc {
                name: "amplitude",
                kind: "number",
                default: "1",
                units: "",
                meaning: "amplitude",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "f0",
                kind: "number",
                default: "0.1",
                units: "Hz",
                meaning: "initial frequency",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "f1",
                kind: "number",
                default: "1",
                units: "Hz",
                meaning: "frequency at the target time",
                tunable: false,
                check: Check::Finite,
            },
            ParamDoc {
                name: "target_time",
                kind: "number",
                default: "100",
                units: "s",
                meaning: "when f1 is reached, > 0",
                tunable: false,
                check: Check::Finite,
            },
        ],
        "1",
        "continuous",
    )
}

pub(crate) fn build_chirp(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let target_time = p.number_default("target_time")?;
    if target_time <= 0.0 {
        return Err(ParamError::param(
            "target_time",
            p.span("target_time"),
            "must be > 0",
        ));
    }
    Ok(Box::new(Chirp {
        amplitude: p.number_default("amplitude")?,
        f0: p.number_default("f0")?,
        f1: p.number_default("f1")?,
        target_time,
    }))
}

/// SplitMix64: a well-mixed 64-bit hash, used as a counter-based generator.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal number that depends only on `(seed, k)` (Box–Muller on two counter-based uniforms):
/// runs are reproducible and independent of step sizes and of other runs.
pub fn normal(seed: u64, k: u64) -> f64 {
    let base = splitmix(seed ^ 0xD1B5_4A32_D192_ED03).wrapping_add(k.wrapping_mul(2));
    let u1 = ((splitmix(base) >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = ((splitmix(base.wrapping_add(1)) >> 11) as f64) / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Normally distributed random numbers held over each sample period; `scale_by_period` turns the variance
/// parameter into a power spectral density (band-limited white noise: variance = power / Ts).
#[derive(Debug, Clone)]
pub struct Noise {
    /// Mean.
    pub mean: f64,
    /// Variance, or noise power for band-limited white noise.
    pub variance: f64,
    /// Seed (tunable; whole numbers up to 2^53).
    pub seed: f64,
    /// Sample time (discrete).
    pub sample_time: SampleTime,
    /// Band-limited white noise: divide the power by the period.
    pub band_limited: bool,
}

impl Noise {
    /// The tunable parameters' indices: (mean, variance or power, seed). Band-limited white noise declares
    /// no mean (it is zero) and its variance under the name it is documented by, `power`.
    fn indices(&self) -> (Option<usize>, usize, usize) {
        if self.band_limited {
            (None, 0, 1)
        } else {
            (Some(0), 1, 2)
        }
    }
}

impl Block for Noise {
    fn interface(&self) -> Interface {
        let f = source(1, self.sample_time);
        if self.band_limited {
            f.param("power", vec![self.variance])
                .param("seed", vec![self.seed])
        } else {
            f.param("mean", vec![self.mean])
                .param("variance", vec![self.variance])
                .param("seed", vec![self.seed])
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let SampleTime::Discrete { period, offset } = self.sample_time else {
            return Ok(());
        };
        let (mean, var, seed) = self.indices();
        let k = ((cx.t() - offset) / period).round().max(0.0) as u64;
        let var = if self.band_limited {
            cx.scalar(var) / period
        } else {
            cx.scalar(var)
        };
        // A zero mean is still added: `0 + (−0)` is `+0`, as it always was.
        let mean = mean.map_or(0.0, |i| cx.scalar(i));
        y.port(0)[0] = mean + var.max(0.0).sqrt() * normal(cx.scalar(seed) as u64, k);
        Ok(())
    }
}

pub(crate) fn random_number_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "Normally distributed random numbers, a new one at each sample hit, held in between. The value at sample k \
         depends only on (seed, k), so runs are reproducible.",
        vec![
            ParamDoc {
                name: "mean",
                kind: "number",
                default: "0",
                units: "",
                meaning: "mean",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "variance",
                kind: "number",
                default: "1",
                units: "",
                meaning: "variance",
                tunable: true,
                check: Check::NonNegative,
            },
            ParamDoc {
                name: "seed",
                kind: "whole number",
                default: "0",
                units: "",
                meaning: "seed",
                tunable: true,
                check: Check::Whole,
            },
            sample_time_doc("0.1"),
        ],
        "1",
        "discrete",
    )
}

pub(crate) fn noise_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "Band-limited white noise as Simulink's block: normal samples of variance power / Ts at each hit, held in \
         between, so the noise has (two-sided) power spectral density `power` below the Nyquist frequency.",
        vec![
            ParamDoc {
                name: "power",
                kind: "number",
                default: "0.1",
                units: "unit²/Hz",
                meaning: "noise power",
                tunable: true,
                check: Check::NonNegative,
            },
            ParamDoc {
                name: "seed",
                kind: "whole number",
                default: "23341",
                units: "",
                meaning: "seed",
                tunable: true,
                check: Check::Whole,
            },
            sample_time_doc("0.1"),
        ],
        "1",
        "discrete",
    )
}

fn noise_from(
    p: &Params,
    variance_name: &str,
    default_var: f64,
    default_seed: f64,
    band: bool,
) -> Result<Box<dyn Block>, ParamError> {
    let st = match p.sample_time_or("sample_time", SampleTime::discrete(0.1))? {
        st @ SampleTime::Discrete { .. } => st,
        _ => {
            return Err(ParamError::param(
                "sample_time",
                p.span("sample_time"),
                "random sources need a discrete sample time",
            ));
        }
    };
    let variance = p.number_or(variance_name, default_var)?;
    let seed = p.number_or("seed", default_seed)?;
    let mean = if band { 0.0 } else { p.number_default("mean")? };
    Ok(Box::new(Noise {
        mean,
        variance,
        seed,
        sample_time: st,
        band_limited: band,
    }))
}

pub(crate) fn build_random_number(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    noise_from(p, "variance", 1.0, 0.0, false)
}

pub(crate) fn build_noise(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    noise_from(p, "power", 0.1, 23341.0, true)
}

/// A CSV table: column names (without `time`), times, and the rows' values concatenated.
pub type Table = (Vec<String>, Vec<f64>, Vec<f64>);

/// A table read from a CSV file with a `time` column: linear or zero-order interpolation, hold or error
/// outside the table.
#[derive(Debug, Clone)]
pub struct SignalFromCsv {
    /// Column names (without `time`).
    pub names: Vec<String>,
    /// Times, increasing.
    pub times: Vec<f64>,
    /// Rows, `names.len()` values each, concatenated.
    pub values: Vec<f64>,
    /// Linear interpolation (else zero-order hold).
    pub linear: bool,
    /// Fail outside the table (else hold the end values).
    pub strict: bool,
}

impl SignalFromCsv {
    /// Reads a CSV table with a `time` column; errors name the file and line.
    pub fn read(path: &Path, columns: Option<&[String]>) -> Result<Table, String> {
        Self::read_keyed(path, "time", columns)
    }

    /// Reads a CSV table keyed by column `key` (strictly increasing): the other columns' names (or
    /// `columns`), the keys, and the rows of the other columns; errors name the file and line.
    pub fn read_keyed(path: &Path, key: &str, columns: Option<&[String]>) -> Result<Table, String> {
        let shown = path.display();
        // A regular file of bounded size, checked before reading (not `/dev/zero`, not a FIFO).
        let text = glide_ron::read_text(path, glide_ron::MAX_FILE_BYTES)
            .map_err(|e| format!("{shown}: {e}"))?;
        let mut r = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let header: Vec<String> = r
            .headers()
            .map_err(|e| format!("{shown}: {e}"))?
            .iter()
            .map(str::to_string)
            .collect();
        let tcol = header.iter().position(|h| h == key).ok_or_else(|| {
            format!(
                "{shown}:1: no `{key}` column (columns: {})",
                header.join(", ")
            )
        })?;
        let pick: Vec<usize> = match columns {
            Some(cs) => cs
                .iter()
                .map(|c| {
                    header.iter().position(|h| h == c).ok_or_else(|| {
                        format!(
                            "{shown}:1: no column `{c}` (columns: {})",
                            header.join(", ")
                        )
                    })
                })
                .collect::<Result<_, _>>()?,
            None => (0..header.len()).filter(|&i| i != tcol).collect(),
        };
        if pick.is_empty() {
            return Err(format!("{shown}:1: no data columns besides `{key}`"));
        }
        let (mut times, mut values) = (Vec::new(), Vec::new());
        for (k, rec) in r.records().enumerate() {
            let line = k + 2;
            let rec = rec.map_err(|e| format!("{shown}:{line}: {e}"))?;
            let num = |i: usize| -> Result<f64, String> {
                let s = rec.get(i).unwrap_or("");
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "{shown}:{line}: `{s}` in column `{}` is not a finite number",
                            header[i]
                        )
                    })
            };
            let t = num(tcol)?;
            if let Some(&last) = times.last()
                && t <= last
            {
                return Err(format!(
                    "{shown}:{line}: {key} goes backwards or repeats ({last} then {t})"
                ));
            }
            times.push(t);
            for &i in &pick {
                values.push(num(i)?);
            }
        }
        if times.is_empty() {
            return Err(format!("{shown}: the table has no rows"));
        }
        Ok((
            pick.iter().map(|&i| header[i].clone()).collect(),
            times,
            values,
        ))
    }

    fn width(&self) -> usize {
        self.names.len()
    }

    /// Index of the row in force at `t` (zero-order hold, right-continuous).
    fn row(&self, t: f64) -> usize {
        self.times
            .partition_point(|&x| x <= t * (1.0 + 4.0 * f64::EPSILON) + f64::MIN_POSITIVE)
            .saturating_sub(1)
    }
}

impl Block for SignalFromCsv {
    fn interface(&self) -> Interface {
        let f = source(self.width(), SampleTime::Continuous);
        if self.linear { f } else { f.with_time_events() }
    }

    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![self.width()]).work(1))
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        s.work[0] = self.row(cx.t()) as f64;
        Ok(())
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let t = cx.t();
        let (t0, t1) = (self.times[0], self.times[self.times.len() - 1]);
        if self.strict && (t < t0 || t > t1) {
            return Err(BlockError::new(format!(
                "t = {t} is outside the table's time range [{t0}, {t1}]"
            )));
        }
        let w = self.width();
        let y = y.port(0);
        if !self.linear {
            let r = cx.work()[0] as usize;
            y.copy_from_slice(&self.values[r * w..(r + 1) * w]);
            return Ok(());
        }
        let i = self.times.partition_point(|&x| x <= t);
        if i == 0 || i == self.times.len() {
            let r = if i == 0 { 0 } else { self.times.len() - 1 };
            y.copy_from_slice(&self.values[r * w..(r + 1) * w]);
        } else {
            let a = (t - self.times[i - 1]) / (self.times[i] - self.times[i - 1]);
            for k in 0..w {
                let (p, q) = (self.values[(i - 1) * w + k], self.values[i * w + k]);
                y[k] = p + a * (q - p);
            }
        }
        Ok(())
    }

    fn next_time_event(&self, cx: &Cx<'_>) -> Option<f64> {
        let i = self.times.partition_point(|&x| x <= cx.t());
        self.times.get(i).copied()
    }

    fn event(&self, cx: &Cx<'_>, ev: &Event<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        if ev.time_event {
            s.work[0] = self.row(cx.t()) as f64;
        }
        Ok(())
    }
}

pub(crate) fn signal_from_csv_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "Plays back a CSV table: a `time` column (increasing) and one output element per other column (or per \
         `columns`), interpolated linearly or held (zero-order; the solver lands on every table time). Outside \
         the table the end values are held, or the run fails (`outside: \"error\"`). Checked when loaded.",
        vec![
            ParamDoc {
                name: "file",
                kind: "string",
                default: "required",
                units: "",
                meaning: "CSV file, relative to the diagram",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "columns",
                kind: "list of strings",
                default: "all but time",
                units: "",
                meaning: "columns to output, in order",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "interpolation",
                kind: "string",
                default: "\"linear\"",
                units: "",
                meaning: "linear or zoh",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "outside",
                kind: "string",
                default: "\"hold\"",
                units: "",
                meaning: "hold or error",
                tunable: false,
                check: Check::Any,
            },
        ],
        "number of columns",
        "continuous",
    )
}

pub(crate) fn build_signal_from_csv(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let path = p
        .path("file")?
        .ok_or_else(|| ParamError::param("file", None, "is required but missing"))?;
    let columns: Option<Vec<String>> = match p.get("columns") {
        None => None,
        Some(v) => match &v.value {
            glide_core::ParamValue::List(items) => Some(
                items
                    .iter()
                    .map(|it| match &it.value {
                        glide_core::ParamValue::Str(s) => Ok(s.clone()),
                        other => Err(ParamError::param(
                            "columns",
                            Some(it.span),
                            format!("expected column names, found {}", other.kind()),
                        )),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            other => {
                return Err(ParamError::param(
                    "columns",
                    Some(v.span),
                    format!("expected a list of column names, found {}", other.kind()),
                ));
            }
        },
    };
    let (names, times, values) = SignalFromCsv::read(&path, columns.as_deref())
        .map_err(|m| ParamError::param("file", p.span("file"), m))?;
    let linear = p.choice_default("interpolation", &["linear", "zoh"])? == "linear";
    let strict = p.choice_default("outside", &["hold", "error"])? == "error";
    Ok(Box::new(SignalFromCsv {
        names,
        times,
        values,
        linear,
        strict,
    }))
}

/// A waveform of [`SignalGenerator`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waveform {
    /// `A sin(2π f t)`.
    Sine,
    /// `+A` for the first half of each period, `−A` for the second.
    Square,
    /// Rising from `−A` to `A` over each period, `0` at `t = 0`.
    Sawtooth,
    /// A uniform random value in `[−A, A]`, a new one each period, reproducible from `seed`.
    Random,
}

/// Simulink's Signal Generator: a sine, square, sawtooth or random wave of an amplitude and a frequency.
/// Discontinuities (edges, the sawtooth's drops, the random wave's new values) are time events, and the
/// piece in force is kept in the work memory, so a solver stage at a step's end sees the piece that led
/// up to it.
#[derive(Debug, Clone)]
pub struct SignalGenerator {
    /// The waveform.
    pub wave: Waveform,
    /// Amplitude.
    pub amplitude: f64,
    /// Frequency in Hz.
    pub hz: f64,
    /// Seed of the random wave.
    pub seed: u64,
}

impl SignalGenerator {
    /// Pieces per period: the square's halves, the sawtooth's and random wave's periods.
    fn pieces(&self) -> f64 {
        match self.wave {
            Waveform::Square => 2.0,
            _ => 1.0,
        }
    }

    /// The piece in force at `t` (right-continuous, within rounding of an edge counting as past it). The
    /// sawtooth's pieces start half a period late, so it passes 0 at `t = 0`.
    fn piece(&self, t: f64) -> f64 {
        let shift = if self.wave == Waveform::Sawtooth {
            0.5
        } else {
            0.0
        };
        (t * self.hz * self.pieces() + shift + 1e-9).floor()
    }
}

impl Block for SignalGenerator {
    fn interface(&self) -> Interface {
        let i = source(1, SampleTime::Continuous).param("amplitude", vec![self.amplitude]);
        if self.wave == Waveform::Sine {
            i.time_only()
        } else {
            i.with_time_events()
        }
    }

    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1]).work(usize::from(self.wave != Waveform::Sine)))
    }

    fn initialize(&self, cx: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        if let Some(w) = s.work.first_mut() {
            *w = self.piece(cx.t());
        }
        Ok(())
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let (a, t) = (cx.scalar(0), cx.t());
        y.port(0)[0] = match self.wave {
            Waveform::Sine => a * (2.0 * std::f64::consts::PI * self.hz * t).sin(),
            Waveform::Square => {
                if cx.work()[0].rem_euclid(2.0) == 0.0 {
                    a
                } else {
                    -a
                }
            }
            // Within tooth k (from (k − ½)/f): −A at its start, A at its end.
            Waveform::Sawtooth => a * (2.0 * (self.hz * t + 0.5 - cx.work()[0]) - 1.0),
            Waveform::Random => {
                let k = cx.work()[0] as i64 as u64;
                let u = (splitmix(splitmix(self.seed) ^ k) >> 11) as f64 / (1u64 << 53) as f64;
                a * (2.0 * u - 1.0)
            }
        };
        Ok(())
    }

    fn next_time_event(&self, cx: &Cx<'_>) -> Option<f64> {
        if self.wave == Waveform::Sine {
            return None;
        }
        let shift = if self.wave == Waveform::Sawtooth {
            0.5
        } else {
            0.0
        };
        Some((self.piece(cx.t()) + 1.0 - shift) / (self.hz * self.pieces()))
    }

    fn event(&self, cx: &Cx<'_>, ev: &Event<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        if ev.time_event
            && let Some(w) = s.work.first_mut()
        {
            *w = self.piece(cx.t());
        }
        Ok(())
    }
}

pub(crate) fn signal_generator_doc() -> BlockDoc {
    no_inputs_doc(
        "Sources",
        "Simulink's Signal Generator: `sine` A sin(ω t), `square` +A for the first half of each period and −A \
         for the second, `sawtooth` rising from −A to A over each period (0 at t = 0, dropping at half \
         periods), `random` a uniform value in [−A, A] held for each period (reproducible from `seed`). \
         Edges are time events.",
        vec![
            ParamDoc {
                name: "waveform",
                kind: "string",
                default: "\"sine\"",
                units: "",
                meaning: "sine, square, sawtooth or random",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "amplitude",
                kind: "number",
                default: "1",
                units: "",
                meaning: "amplitude A",
                tunable: true,
                check: Check::Finite,
            },
            ParamDoc {
                name: "frequency",
                kind: "number",
                default: "1",
                units: "",
                meaning: "frequency, > 0, in `units`",
                tunable: false,
                check: Check::Positive,
            },
            ParamDoc {
                name: "units",
                kind: "string",
                default: "\"rad/s\"",
                units: "",
                meaning: "of the frequency: rad/s (Simulink's default) or hz",
                tunable: false,
                check: Check::Any,
            },
            ParamDoc {
                name: "seed",
                kind: "whole number",
                default: "0",
                units: "",
                meaning: "seed of the random wave",
                tunable: false,
                check: Check::Whole,
            },
        ],
        "1",
        "continuous",
    )
}

pub(crate) fn build_signal_generator(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let wave = match p.choice_default("waveform", &["sine", "square", "sawtooth", "random"])? {
        "square" => Waveform::Square,
        "sawtooth" => Waveform::Sawtooth,
        "random" => Waveform::Random,
        _ => Waveform::Sine,
    };
    let f = p.number_default("frequency")?;
    if !(f.is_finite() && f > 0.0) {
        return Err(ParamError::param(
            "frequency",
            p.span("frequency"),
            format!("must be finite and > 0, got {f}"),
        ));
    }
    let hz = match p.choice_default("units", &["rad/s", "hz"])? {
        "hz" => f,
        _ => f / (2.0 * std::f64::consts::PI),
    };
    Ok(Box::new(SignalGenerator {
        wave,
        amplitude: p.number_default("amplitude")?,
        hz,
        seed: p.count_default("seed")? as u64,
    }))
}
