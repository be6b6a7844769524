//! The stiff test problems the implicit solvers are measured on, with their published reference
//! solutions: HIRES, ROBER, VDPOL and OREGO as the IVP test set (Mazzia & Magherini, "Test Set for
//! Initial Value Problem Solvers", release 2.4) and Hairer & Wanner ("Solving ODEs II") state them, and
//! VDPOL6, Van der Pol at μ = 10⁶, with a computed reference.
//! `scripts/stiff-reference.py` states the same problems for SciPy and CVODE.

use std::time::Instant;

use glide_core::harness::ode_model;
use glide_core::{Context, Method, RunStats, SimOptions, SolverOptions, simulate};

/// A stiff test problem.
#[derive(Debug)]
pub struct Problem {
    /// Its name in the test set.
    pub name: &'static str,
    /// The initial state.
    pub y0: &'static [f64],
    /// The end time.
    pub t_end: f64,
    /// The right-hand side.
    pub f: fn(f64, &[f64], &mut [f64]),
    /// The published solution at `t_end`.
    pub reference: &'static [f64],
    /// The absolute tolerance is this times the relative one (the components' scale).
    pub atol_per_rtol: f64,
}

/// HIRES: the High Irradiance RESponse of plant morphogenesis (Schäfer 1975), 8 equations.
fn hires(_t: f64, y: &[f64], f: &mut [f64]) {
    f[0] = -1.71 * y[0] + 0.43 * y[1] + 8.32 * y[2] + 0.0007;
    f[1] = 1.71 * y[0] - 8.75 * y[1];
    f[2] = -10.03 * y[2] + 0.43 * y[3] + 0.035 * y[4];
    f[3] = 8.32 * y[1] + 1.71 * y[2] - 1.12 * y[3];
    f[4] = -1.745 * y[4] + 0.43 * y[5] + 0.43 * y[6];
    f[5] = -280.0 * y[5] * y[7] + 0.69 * y[3] + 1.71 * y[4] - 0.43 * y[5] + 0.69 * y[6];
    f[6] = 280.0 * y[5] * y[7] - 1.81 * y[6];
    f[7] = -280.0 * y[5] * y[7] + 1.81 * y[6];
}

/// ROBER: Robertson's autocatalytic reaction.
fn rober(_t: f64, y: &[f64], f: &mut [f64]) {
    let (a, b, c) = (0.04 * y[0], 1e4 * y[1] * y[2], 3e7 * y[1] * y[1]);
    f[0] = -a + b;
    f[1] = a - b - c;
    f[2] = c;
}

/// VDPOL: Van der Pol's equation in the scaled form `ε y₂' = (1 − y₁²) y₂ − y₁`, ε = 10⁻⁶ (μ = 1000).
fn vdpol(_t: f64, y: &[f64], f: &mut [f64]) {
    f[0] = y[1];
    f[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / 1e-6;
}

/// VDPOL6: the same with ε = 10⁻¹² (μ = 10⁶), started on the slow manifold.
fn vdpol6(_t: f64, y: &[f64], f: &mut [f64]) {
    f[0] = y[1];
    f[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / 1e-12;
}

/// OREGO: the Oregonator, Field and Noyes' model of the Belousov–Zhabotinsky reaction.
fn orego(_t: f64, y: &[f64], f: &mut [f64]) {
    f[0] = 77.27 * (y[1] + y[0] * (1.0 - 8.375e-6 * y[0] - y[1]));
    f[1] = (y[2] - (1.0 + y[0]) * y[1]) / 77.27;
    f[2] = 0.161 * (y[0] - y[2]);
}

/// The problems with their reference solutions, written with the digits the sources publish. VDPOL6
/// (Van der Pol at μ = 10⁶) has no published solution: its reference is SciPy's Radau with the analytic
/// Jacobian at rtol = atol = 10⁻¹¹, which agrees with the same at 10⁻¹⁰ to 4·10⁻¹⁴.
#[allow(clippy::excessive_precision)]
pub const PROBLEMS: [Problem; 5] = [
    Problem {
        name: "HIRES",
        y0: &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057],
        t_end: 321.8122,
        f: hires,
        reference: &[
            0.737_131_257_332_566_8e-3,
            0.144_248_572_631_618_5e-3,
            0.588_872_974_096_757_5e-4,
            0.117_565_134_328_314_9e-2,
            0.238_635_619_883_133_1e-2,
            0.623_896_825_274_279_6e-2,
            0.284_999_839_518_576_9e-2,
            0.285_000_160_481_423_1e-2,
        ],
        atol_per_rtol: 1e-4,
    },
    Problem {
        name: "ROBER",
        y0: &[1.0, 0.0, 0.0],
        t_end: 40.0,
        f: rober,
        reference: &[
            0.715_827_068_719_394_1,
            0.918_553_476_455_733_8e-5,
            0.284_163_745_745_841_3,
        ],
        atol_per_rtol: 1e-6,
    },
    Problem {
        name: "VDPOL",
        y0: &[2.0, 0.0],
        t_end: 2.0,
        f: vdpol,
        reference: &[0.170_616_773_217_048_3e1, -0.892_809_701_024_797_5],
        atol_per_rtol: 1.0,
    },
    Problem {
        name: "VDPOL6",
        y0: &[2.0, -2.0 / 3.0 + 10.0 / 81.0 * 1e-12],
        t_end: 2.0,
        f: vdpol6,
        reference: &[1.705_546_217_535_201_9, -0.893_476_362_546_717_5],
        atol_per_rtol: 1.0,
    },
    Problem {
        name: "OREGO",
        y0: &[1.0, 2.0, 3.0],
        t_end: 360.0,
        f: orego,
        reference: &[
            0.100_081_487_031_852_3e1,
            0.122_817_852_154_991_7e4,
            0.132_055_494_284_670_6e3,
        ],
        atol_per_rtol: 1.0,
    },
];

/// One solution of a problem.
#[derive(Debug)]
pub struct Solved {
    /// The state at the end time.
    pub y: Vec<f64>,
    /// The run's counters.
    pub stats: RunStats,
    /// Its wall time, seconds (the run alone: compiling the model is outside it).
    pub wall: f64,
    /// Why it failed, if it did.
    pub error: Option<String>,
}

/// The options a problem is solved with: `method` at `rtol`, the problem's absolute tolerance, no step
/// limit, the start and the end logged.
pub fn options(p: &Problem, method: Method, rtol: f64) -> SimOptions {
    SimOptions {
        stop_time: p.t_end,
        solver: SolverOptions {
            method,
            rel_tol: rtol,
            abs_tol: rtol * p.atol_per_rtol,
            // No step limit, as SciPy and CVODE by default (Glide's default is a fiftieth of the span).
            max_step: Some(p.t_end),
            ..SolverOptions::default()
        },
        output_interval: Some(p.t_end),
        ..SimOptions::default()
    }
}

/// Solves `p` with `method` at `rtol` (see [`options`]).
pub fn solve(p: &Problem, method: Method, rtol: f64) -> Solved {
    let model = ode_model(p.y0, p.f).expect("an ODE block compiles alone");
    let mut ctx = Context::new(&model);
    let opts = options(p, method, rtol);
    let start = Instant::now();
    let out = simulate(&model, &mut ctx, &opts, &mut ());
    let wall = start.elapsed().as_secs_f64();
    let rec = ctx.recording();
    let y = (0..p.y0.len())
        .map(|i| {
            rec.column(&format!("ode.x[{i}]"))
                .and_then(|c| c.last().copied())
                .unwrap_or(f64::NAN)
        })
        .collect();
    Solved {
        y,
        stats: out.stats,
        wall,
        error: out.error.map(|e| e.to_string()),
    }
}

/// Significant correct digits, as the IVP test set counts them: `−log₁₀` of the largest relative error
/// over the components.
pub fn scd(y: &[f64], reference: &[f64]) -> f64 {
    let worst = y
        .iter()
        .zip(reference)
        .map(|(y, r)| ((y - r) / r).abs())
        .fold(0.0, f64::max);
    -worst.log10()
}
