//! ODE solvers: fixed-step `euler`, `heun`, `ode3`, `kutta3` and `rk4`, variable-step `ode23` (Bogacki–Shampine 3(2)) and `ode45`
//! (Dormand–Prince 5(4)), and for stiff models the Rosenbrock pair `ode23s` (variable step) and backward
//! Euler `ode1be` (fixed step); each with dense output so results can be sampled between steps.
//!
//! An explicit solver here is a Runge–Kutta tableau plus an interpolant; the implicit ones (in
//! [`crate::solver::stiff`]) are a step function plus an interpolant. The engine ([`crate::simulate`])
//! owns the loop.

pub(crate) mod bdf;
pub(crate) mod pattern;
pub use pattern::{JacobianInfo, jacobian_info};
pub(crate) mod stiff;

use std::fmt;
use std::str::FromStr;

/// Integration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Forward Euler, fixed step, order 1.
    Euler,
    /// Heun's method (explicit trapezoidal rule), fixed step, order 2 (Simulink `ode2`).
    Heun,
    /// Bogacki–Shampine's third-order formula at a fixed step, without its error estimate, order 3
    /// (Simulink `ode3`, its default fixed-step solver): three evaluations, at 0, h/2 and 3h/4.
    Ode3,
    /// Kutta's third-order rule, fixed step, order 3: three evaluations, at 0, h/2 and h, weighted as in
    /// Simpson's rule (1/6, 4/6, 1/6), so an input that varies within the step is averaged as by `rk4`.
    Kutta3,
    /// Classical Runge–Kutta, fixed step, order 4.
    Rk4,
    /// Bogacki–Shampine 3(2), variable step (MATLAB `ode23`).
    Ode23,
    /// Dormand–Prince 5(4), variable step (MATLAB `ode45`).
    Ode45,
    /// The modified Rosenbrock pair of MATLAB's `ode23s` (Shampine & Reichelt 1997), variable step, order
    /// 2 with a third-order error estimate, L-stable: for stiff models. A finite-difference Jacobian and
    /// one LU factorisation per step attempt.
    Ode23s,
    /// The variable-order (1–5) numerical differentiation formulas of MATLAB's `ode15s`, variable step:
    /// for stiff models, the method of choice at tight tolerances. A Jacobian kept across steps while
    /// Newton's method converges with it, a factorisation per change of step size or order.
    Ode15s,
    /// Backward (implicit) Euler at a fixed step, order 1, L-stable (Simulink `ode1be`): for stiff models
    /// run at a fixed step. Each step solves its implicit equation by Newton's method with a Jacobian
    /// kept across steps while the iteration converges.
    Ode1be,
}

impl Method {
    /// All methods with their names.
    pub const ALL: [(&'static str, Method); 10] = [
        ("euler", Method::Euler),
        ("heun", Method::Heun),
        ("ode3", Method::Ode3),
        ("kutta3", Method::Kutta3),
        ("rk4", Method::Rk4),
        ("ode23", Method::Ode23),
        ("ode45", Method::Ode45),
        ("ode23s", Method::Ode23s),
        ("ode15s", Method::Ode15s),
        ("ode1be", Method::Ode1be),
    ];

    /// Whether the method adapts its step to a tolerance.
    pub fn is_variable(self) -> bool {
        matches!(
            self,
            Method::Ode23 | Method::Ode45 | Method::Ode23s | Method::Ode15s
        )
    }

    /// Whether the method is implicit (solves linear systems with the model's Jacobian).
    pub fn is_implicit(self) -> bool {
        matches!(self, Method::Ode23s | Method::Ode15s | Method::Ode1be)
    }

    /// Order of the propagated solution.
    pub fn order(self) -> u32 {
        match self {
            Method::Euler => 1,
            Method::Heun => 2,
            Method::Ode3 | Method::Kutta3 => 3,
            Method::Rk4 => 4,
            Method::Ode23 => 3,
            Method::Ode45 => 5,
            Method::Ode23s => 2,
            Method::Ode15s => 5,
            Method::Ode1be => 1,
        }
    }

    /// The order of the error estimate's lower solution, which sets the step-size exponent 1/(q + 1).
    pub(crate) fn err_order(self) -> u32 {
        match self.tableau() {
            Some(tab) => tab.err_order,
            // ode15s starts at order 1.
            None if self == Method::Ode15s => 1,
            None => self.order(),
        }
    }

    /// The explicit method's tableau; `None` for an implicit method.
    pub(crate) fn tableau(self) -> Option<&'static Tableau> {
        match self {
            Method::Euler => Some(&EULER),
            Method::Heun => Some(&HEUN),
            Method::Ode3 => Some(&BS3),
            Method::Kutta3 => Some(&KUTTA3),
            Method::Rk4 => Some(&RK4),
            Method::Ode23 => Some(&BS23),
            Method::Ode45 => Some(&DP45),
            Method::Ode23s | Method::Ode15s | Method::Ode1be => None,
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = Method::ALL
            .iter()
            .find(|(_, m)| m == self)
            .map_or("?", |(n, _)| n);
        f.write_str(name)
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(s))
            .map(|(_, m)| *m)
            .ok_or_else(|| {
                format!(
                    "unknown solver `{s}`; known: {}",
                    Method::ALL
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })
    }
}

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverOptions {
    /// Method.
    pub method: Method,
    /// Step size of fixed-step methods. Default: the fastest discrete period, else (stop − start)/1000.
    pub step: Option<f64>,
    /// Relative tolerance of variable-step methods.
    pub rel_tol: f64,
    /// Absolute tolerance of variable-step methods.
    pub abs_tol: f64,
    /// First step tried by variable-step methods (default: estimated from the initial derivatives).
    pub initial_step: Option<f64>,
    /// Largest step of variable-step methods (default: (stop − start)/50, as Simulink).
    pub max_step: Option<f64>,
    /// Smallest step before the run fails (default: 16 ulp of the current time, as MATLAB).
    pub min_step: Option<f64>,
    /// Zero crossings are located to within this time (seconds).
    pub zc_tol: f64,
    /// How the implicit methods form their Jacobian: from the blocks' exact directional derivatives
    /// ([`crate::Block::tangent`]) when every block the derivatives depend on provides them (the
    /// default), else, or when `false`, by finite differences.
    pub analytic_jacobian: bool,
}

/// What the implicit solvers evaluate: the derivatives `f(t, x)` and, where the model provides them, exact
/// Jacobian–vector products for the Jacobian. A closure is the derivatives alone.
pub(crate) trait Rhs<E> {
    /// `dx = f(t, x)`.
    fn f(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), E>;
    /// Prepares Jacobian–vector products at `(t, x)`; `false` if there are none (finite differences then).
    fn tangents_at(&mut self, _t: f64, _x: &[f64]) -> Result<bool, E> {
        Ok(false)
    }
    /// `out = J v` at the point prepared; `false` if a block cannot give its part (finite differences
    /// then).
    fn jv(&mut self, _t: f64, _x: &[f64], _v: &[f64], _out: &mut [f64]) -> Result<bool, E> {
        Ok(false)
    }
}

impl<E, F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>> Rhs<E> for F {
    fn f(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), E> {
        self(t, x, dx)
    }
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            method: Method::Ode45,
            step: None,
            rel_tol: 1e-3,
            abs_tol: 1e-6,
            initial_step: None,
            max_step: None,
            min_step: None,
            zc_tol: 1e-12,
            analytic_jacobian: true,
        }
    }
}

impl SolverOptions {
    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: Option<f64>| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                Err(format!("{name} must be finite and > 0, got {x}"))
            }
            _ => Ok(()),
        };
        pos("step", self.step)?;
        pos("initial_step", self.initial_step)?;
        pos("max_step", self.max_step)?;
        pos("min_step", self.min_step)?;
        pos("rel_tol", Some(self.rel_tol))?;
        pos("abs_tol", Some(self.abs_tol))?;
        pos("zc_tol", Some(self.zc_tol))?;
        Ok(())
    }
}

/// An explicit Runge–Kutta tableau with an optional embedded error estimate.
#[derive(Debug)]
pub(crate) struct Tableau {
    pub stages: usize,
    pub c: &'static [f64],
    /// Row `i` holds `a[i][0..i]`.
    pub a: &'static [&'static [f64]],
    pub b: &'static [f64],
    /// `b - b_hat`: the error estimate is `h * sum(e_j k_j)`.
    pub e: Option<&'static [f64]>,
    /// Order of the lower-order solution (for step control).
    pub err_order: u32,
}

const EULER: Tableau = Tableau {
    stages: 1,
    c: &[0.0],
    a: &[&[]],
    b: &[1.0],
    e: None,
    err_order: 1,
};

const HEUN: Tableau = Tableau {
    stages: 2,
    c: &[0.0, 1.0],
    a: &[&[], &[1.0]],
    b: &[0.5, 0.5],
    e: None,
    err_order: 2,
};

// The propagating formula of Bogacki & Shampine (1989) (see BS23 below) on its own.
const BS3: Tableau = Tableau {
    stages: 3,
    c: &[0.0, 0.5, 0.75],
    a: &[&[], &[0.5], &[0.0, 0.75]],
    b: &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
    e: None,
    err_order: 3,
};

// Kutta (1901), "Beitrag zur näherungsweisen Integration totaler Differentialgleichungen"; Hairer, Nørsett &
// Wanner, Solving ODEs I, Table II.1.1.
const KUTTA3: Tableau = Tableau {
    stages: 3,
    c: &[0.0, 0.5, 1.0],
    a: &[&[], &[0.5], &[-1.0, 2.0]],
    b: &[1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
    e: None,
    err_order: 3,
};

const RK4: Tableau = Tableau {
    stages: 4,
    c: &[0.0, 0.5, 0.5, 1.0],
    a: &[&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    e: None,
    err_order: 4,
};

// Bogacki & Shampine (1989), "A 3(2) pair of Runge-Kutta formulas", Appl. Math. Lett. 2(4).
const BS23: Tableau = Tableau {
    stages: 4,
    c: &[0.0, 0.5, 0.75, 1.0],
    a: &[
        &[],
        &[0.5],
        &[0.0, 0.75],
        &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
    ],
    b: &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    e: Some(&[-5.0 / 72.0, 1.0 / 12.0, 1.0 / 9.0, -1.0 / 8.0]),
    err_order: 2,
};

// Dormand & Prince (1980), "A family of embedded Runge-Kutta formulae", J. Comp. Appl. Math. 6(1).
const DP45: Tableau = Tableau {
    stages: 7,
    c: &[0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[0.2],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    e: Some(&[
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ]),
    err_order: 4,
};

// Dense output of Dormand–Prince: coefficients of s, s^2, s^3, s^4 per stage (Shampine & Reichelt 1997,
// "The MATLAB ODE Suite", the interpolant used by ode45).
const DP_BI: [[f64; 4]; 7] = [
    [1.0, -183.0 / 64.0, 37.0 / 12.0, -145.0 / 128.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 1500.0 / 371.0, -1000.0 / 159.0, 1000.0 / 371.0],
    [0.0, -125.0 / 32.0, 125.0 / 12.0, -375.0 / 64.0],
    [0.0, 9477.0 / 3392.0, -729.0 / 106.0, 25515.0 / 6784.0],
    [0.0, -11.0 / 7.0, 11.0 / 3.0, -55.0 / 28.0],
    [0.0, 1.5, -4.0, 2.5],
];

/// Buffers of one solver: stage derivatives and temporaries, allocated once per context (the implicit
/// methods' matrices when a run with one starts, before its step loop).
#[derive(Debug, Clone)]
pub(crate) struct Work {
    pub k: Vec<Vec<f64>>,
    pub xs: Vec<f64>,
    pub x1: Vec<f64>,
    pub xi: Vec<f64>,
    pub stiff: stiff::StiffWork,
    pub bdf: bdf::Bdf,
}

impl Work {
    pub fn new(n: usize) -> Self {
        Work {
            k: (0..7).map(|_| vec![0.0; n]).collect(),
            xs: vec![0.0; n],
            x1: vec![0.0; n],
            xi: vec![0.0; n],
            stiff: stiff::StiffWork::default(),
            bdf: bdf::Bdf::default(),
        }
    }

    /// The state at `t + theta * h` within the step just made from `x0` (of length `h`), into `xi`: from
    /// the method's dense output.
    pub fn interpolate(&mut self, method: Method, theta: f64, h: f64, x0: &[f64]) {
        if method == Method::Ode15s {
            self.bdf.dense_at(theta, &mut self.xi);
        } else {
            interpolate(method, theta, h, x0, &self.x1, &self.k, &mut self.xi);
        }
    }
}

/// `out = x0 + h Σⱼ coef[j] k[j]`, the sum taken in stage order from the first product. The one- to
/// four-stage combinations (Euler, the classical RK4's stages and weights) run without an inner loop.
#[inline(always)]
fn combine(out: &mut [f64], x0: &[f64], h: f64, coef: &[f64], k: &[Vec<f64>]) {
    let n = out.len();
    match *coef {
        [] => out.copy_from_slice(x0),
        [b0] => {
            let k0 = &k[0][..n];
            for i in 0..n {
                out[i] = x0[i] + h * (b0 * k0[i]);
            }
        }
        [b0, b1] => {
            let (k0, k1) = (&k[0][..n], &k[1][..n]);
            for i in 0..n {
                out[i] = x0[i] + h * (b0 * k0[i] + b1 * k1[i]);
            }
        }
        [b0, b1, b2] => {
            let (k0, k1, k2) = (&k[0][..n], &k[1][..n], &k[2][..n]);
            for i in 0..n {
                out[i] = x0[i] + h * (b0 * k0[i] + b1 * k1[i] + b2 * k2[i]);
            }
        }
        [b0, b1, b2, b3] => {
            let (k0, k1, k2, k3) = (&k[0][..n], &k[1][..n], &k[2][..n], &k[3][..n]);
            for i in 0..n {
                out[i] = x0[i] + h * (b0 * k0[i] + b1 * k1[i] + b2 * k2[i] + b3 * k3[i]);
            }
        }
        _ => {
            for i in 0..n {
                let mut acc = coef[0] * k[0][i];
                for (j, cj) in coef.iter().enumerate().skip(1) {
                    acc += cj * k[j][i];
                }
                out[i] = x0[i] + h * acc;
            }
        }
    }
}

/// One step of `tab` from `(t, x0)` with step `h`, given `k[0] = f(t, x0)`. Writes `w.x1` and returns the
/// scaled error norm (0 for fixed-step methods) and the index of the worst state.
pub(crate) fn rk_step<E, F>(
    tab: &Tableau,
    f: &mut F,
    t: f64,
    h: f64,
    x0: &[f64],
    w: &mut Work,
    tol: (f64, f64),
) -> Result<(f64, usize), E>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), E>,
{
    let (rel_tol, abs_tol) = tol;
    let n = x0.len();
    for s in 1..tab.stages {
        let (done, rest) = w.k.split_at_mut(s);
        combine(&mut w.xs[..n], &x0[..n], h, tab.a[s], done);
        f(t + tab.c[s] * h, &w.xs, &mut rest[0])?;
        // FSAL methods: the last stage is evaluated at the new solution.
    }
    combine(&mut w.x1[..n], &x0[..n], h, tab.b, &w.k);
    let Some(e) = tab.e else { return Ok((0.0, 0)) };
    let mut worst = 0.0;
    let mut arg = 0;
    for i in 0..n {
        let mut acc = 0.0;
        for (j, ej) in e.iter().enumerate() {
            acc += ej * w.k[j][i];
        }
        let sc = abs_tol.max(rel_tol * x0[i].abs().max(w.x1[i].abs()));
        let r = (h * acc).abs() / sc;
        if r > worst || r.is_nan() {
            worst = r;
            arg = i;
        }
    }
    Ok((worst, arg))
}

/// Interpolates the state at `t + theta * h` (`0 <= theta <= 1`) after a step from `x0` to `x1`.
pub(crate) fn interpolate(
    method: Method,
    theta: f64,
    h: f64,
    x0: &[f64],
    x1: &[f64],
    k: &[Vec<f64>],
    out: &mut [f64],
) {
    let s = theta;
    match method {
        // ode15s interpolates from its history (`Work::interpolate`); linearly here, where it is not used.
        Method::Euler | Method::Ode1be | Method::Ode15s => {
            for i in 0..out.len() {
                out[i] = x0[i] + s * (x1[i] - x0[i]);
            }
        }
        Method::Heun => {
            // Continuous extension of Heun's method (order 2): weights s − s²/2 and s²/2.
            let b2 = 0.5 * s * s;
            let b1 = s - b2;
            for i in 0..out.len() {
                out[i] = x0[i] + h * (b1 * k[0][i] + b2 * k[1][i]);
            }
        }
        Method::Ode3 | Method::Kutta3 => {
            // A continuous extension of order 2 (Σ bᵢ(s) = s, Σ bᵢ(s) cᵢ = s²/2, bᵢ(1) = bᵢ): b₁ = s − (1 − b₁) s²,
            // bᵢ = bᵢ s² for the later stages.
            let tab = if method == Method::Ode3 {
                &BS3
            } else {
                &KUTTA3
            };
            let s2 = s * s;
            let (b1, b2, b3) = (s - (1.0 - tab.b[0]) * s2, tab.b[1] * s2, tab.b[2] * s2);
            for i in 0..out.len() {
                out[i] = x0[i] + h * (b1 * k[0][i] + b2 * k[1][i] + b3 * k[2][i]);
            }
        }
        Method::Rk4 => {
            // Continuous extension of classical RK4 (order 3), e.g. Hairer, Nørsett & Wanner, Sec. II.6.
            let s2 = s * s;
            let s3 = s2 * s;
            let b1 = s - 1.5 * s2 + 2.0 / 3.0 * s3;
            let b23 = s2 - 2.0 / 3.0 * s3;
            let b4 = -0.5 * s2 + 2.0 / 3.0 * s3;
            for i in 0..out.len() {
                out[i] = x0[i] + h * (b1 * k[0][i] + b23 * (k[1][i] + k[2][i]) + b4 * k[3][i]);
            }
        }
        Method::Ode23 => {
            // Cubic Hermite interpolation with f(t) = k1 and f(t + h) = k4 (FSAL).
            let s2 = s * s;
            let s3 = s2 * s;
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = -2.0 * s3 + 3.0 * s2;
            let h11 = s3 - s2;
            for i in 0..out.len() {
                out[i] = h00 * x0[i] + h * h10 * k[0][i] + h01 * x1[i] + h * h11 * k[3][i];
            }
        }
        Method::Ode23s => stiff::ode23s_interpolate(s, h, x0, k, out),
        Method::Ode45 => {
            let p = [s, s * s, s * s * s, s * s * s * s];
            let mut bi = [0.0; 7];
            for (j, row) in DP_BI.iter().enumerate() {
                bi[j] = row[0] * p[0] + row[1] * p[1] + row[2] * p[2] + row[3] * p[3];
            }
            for i in 0..out.len() {
                let mut acc = 0.0;
                for j in 0..7 {
                    acc += bi[j] * k[j][i];
                }
                out[i] = x0[i] + h * acc;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn consistent(t: &Tableau) {
        // Row sums of A equal c (the standard consistency condition), weights sum to 1.
        for (i, row) in t.a.iter().enumerate() {
            let s: f64 = row.iter().sum();
            assert!((s - t.c[i]).abs() < 1e-14, "row {i}");
        }
        assert!((t.b.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        if let Some(e) = t.e {
            assert!(
                e.iter().sum::<f64>().abs() < 1e-14,
                "both solutions must be consistent"
            );
        }
    }

    #[test]
    fn tableaus_are_consistent() {
        for t in [&EULER, &HEUN, &BS3, &KUTTA3, &RK4, &BS23, &DP45] {
            consistent(t);
        }
    }

    #[test]
    fn heuns_continuous_extension_is_exact_where_heun_is() {
        // x' = t from (t0, x0 = t0²/2): the trapezoidal rule integrates a linear rate exactly, and so does
        // the extension x0 + h ((θ − θ²/2) k1 + θ²/2 k2), k1 = t0, k2 = t0 + h, at every θ (a linear
        // interpolation between the steps would be off by h² θ (1 − θ) / 2). The interpolant serves where a
        // step is not cut: locating zero crossings.
        let (t0, h) = (0.3, 0.1);
        let x0 = [t0 * t0 / 2.0];
        let x1 = [(t0 + h) * (t0 + h) / 2.0];
        let k = vec![vec![t0], vec![t0 + h]];
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let mut out = [0.0];
            interpolate(Method::Heun, s, h, &x0, &x1, &k, &mut out);
            let t = t0 + s * h;
            assert!(
                (out[0] - t * t / 2.0).abs() < 1e-16,
                "θ = {s}: {} vs {}",
                out[0],
                t * t / 2.0
            );
        }
    }

    #[test]
    fn third_order_rules_integrate_a_quadratic_rate_exactly_and_their_extensions_a_linear_one() {
        // Order 3 means the weights integrate polynomials of degree 2 exactly: for x' = t² (no state), one
        // step from t0 gives x0 + ((t0 + h)³ − t0³)/3. Their order-2 continuous extensions are exact for
        // x' = t at every θ and end at the step's solution at θ = 1.
        let (t0, h) = (0.3, 0.1);
        for m in [Method::Ode3, Method::Kutta3] {
            let tab = m.tableau().unwrap();
            let k2: Vec<Vec<f64>> = tab.c.iter().map(|c| vec![(t0 + c * h).powi(2)]).collect();
            let step: f64 = tab.b.iter().zip(&k2).map(|(b, k)| b * k[0]).sum::<f64>() * h;
            let exact = ((t0 + h).powi(3) - t0.powi(3)) / 3.0;
            assert!((step - exact).abs() < 1e-17, "{m}: {step} vs {exact}");
            let k1: Vec<Vec<f64>> = tab.c.iter().map(|c| vec![t0 + c * h]).collect();
            let x0 = [t0 * t0 / 2.0];
            let x1 = [(t0 + h) * (t0 + h) / 2.0];
            for i in 0..=10 {
                let s = i as f64 / 10.0;
                let mut out = [0.0];
                interpolate(m, s, h, &x0, &x1, &k1, &mut out);
                let t = t0 + s * h;
                assert!((out[0] - t * t / 2.0).abs() < 1e-16, "{m} θ = {s}");
            }
            let mut end = [0.0];
            interpolate(m, 1.0, h, &x0, &x1, &k2, &mut end);
            assert!(
                (end[0] - x0[0] - step).abs() < 1e-17,
                "{m}: ends at the step"
            );
        }
    }

    #[test]
    fn dormand_prince_interpolant_ends_at_the_solution() {
        // At s = 1 the interpolation weights must equal the 5th-order weights b.
        for (j, row) in DP_BI.iter().enumerate() {
            let w: f64 = row.iter().sum();
            assert!((w - DP45.b[j]).abs() < 1e-14, "stage {j}");
        }
    }
}
