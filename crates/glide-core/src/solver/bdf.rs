//! `ode15s`: the variable-order (1 to 5), variable-step numerical differentiation formulas of MATLAB's
//! `ode15s` (Shampine & Reichelt 1997, "The MATLAB ODE Suite", Sec. 2), in the quasi-constant step size
//! form with a backward-difference array that SciPy's `BDF` also uses.
//!
//! The history is the array `D` of backward differences of the solution at the current step size: the
//! prediction is `Σ D[i]`, a step solves its implicit equation by a simplified Newton iteration with the
//! iteration matrix `I − h/α J` (the Jacobian kept across steps until Newton fails to converge with it),
//! the error is estimated from the correction, and after `order + 1` steps at one size the order moves to
//! whichever of `order − 1`, `order`, `order + 1` allows the largest step. A change of step size rescales
//! `D` (the `R U` transformation), so the formulas stay those of a constant step. Dense output is the
//! interpolating polynomial through the history, degree `order`.

use super::stiff::StiffWork;

/// The highest order.
const MAX_ORDER: usize = 5;
/// Newton iterations of one attempt.
const NEWTON_MAXITER: usize = 4;
/// Bounds of one step-size change.
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;

/// The NDF coefficients κ of Klopfenstein and Shampine, by order (κ = 0 gives the BDFs).
const KAPPA: [f64; MAX_ORDER + 1] = [0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];

/// `γ_k = Σ_{j ≤ k} 1/j`.
const GAMMA: [f64; MAX_ORDER + 1] = [
    0.0,
    1.0,
    1.5,
    1.5 + 1.0 / 3.0,
    1.5 + 1.0 / 3.0 + 0.25,
    1.5 + 1.0 / 3.0 + 0.25 + 0.2,
];

/// `α_k = (1 − κ_k) γ_k`.
fn alpha(k: usize) -> f64 {
    (1.0 - KAPPA[k]) * GAMMA[k]
}

/// The error constant of order `k`: `κ_k γ_k + 1/(k + 1)`.
fn error_const(k: usize) -> f64 {
    KAPPA[k] * GAMMA[k] + 1.0 / (k as f64 + 1.0)
}

/// The root-mean-square of `v[i] / scale[i]`.
fn rms(v: impl Iterator<Item = f64>, n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    (v.map(|x| x * x).sum::<f64>() / n as f64).sqrt()
}

/// The solver's history and buffers, sized for `n` states by [`Bdf::ensure`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Bdf {
    n: usize,
    /// Backward differences, `MAX_ORDER + 3` rows of `n`.
    d: Vec<f64>,
    order: usize,
    h_abs: f64,
    /// Steps taken at the current size and order.
    n_equal: usize,
    /// Whether the next step starts afresh at order 1 (first step, or after a discontinuity).
    restart: bool,
    /// The last step's interpolating polynomial: its end time, step, order and differences.
    dense_t: f64,
    dense_h: f64,
    dense_order: usize,
    dense_d: Vec<f64>,
    /// Temporaries.
    predict: Vec<f64>,
    psi: Vec<f64>,
    scale: Vec<f64>,
    corr: Vec<f64>,
    y: Vec<f64>,
    fy: Vec<f64>,
    dy: Vec<f64>,
    tmp: Vec<f64>,
}

/// What one `ode15s` step found.
pub(crate) enum BdfStep {
    /// A step was accepted: its length and its end time (the target itself when it lands there), the
    /// new state in `x1`.
    Made(f64, f64),
    /// The step size the error control or the Newton iteration wanted fell below the minimum: that step
    /// and the index of the state with the largest error.
    TooSmall(f64, usize),
}

impl Bdf {
    /// Sizes the buffers for `n` states (allocating only when the size changes); the next step starts
    /// afresh. Called before the step loop.
    pub fn ensure(&mut self, n: usize) {
        if self.n != n || self.d.len() != (MAX_ORDER + 3) * n {
            *self = Bdf {
                n,
                d: vec![0.0; (MAX_ORDER + 3) * n],
                dense_d: vec![0.0; (MAX_ORDER + 1) * n],
                predict: vec![0.0; n],
                psi: vec![0.0; n],
                scale: vec![0.0; n],
                corr: vec![0.0; n],
                y: vec![0.0; n],
                fy: vec![0.0; n],
                dy: vec![0.0; n],
                tmp: vec![0.0; (MAX_ORDER + 1) * n],
                ..Bdf::default()
            };
        }
        self.restart = true;
        self.h_abs = 0.0;
    }

    /// Whether the next step starts afresh (and needs `f(t, x)` and a first step size).
    pub fn restarting(&self) -> bool {
        self.restart
    }

    /// Makes the next step start afresh at order 1: the history ends at a discontinuity (a sample hit,
    /// an event).
    pub fn restart(&mut self) {
        self.restart = true;
    }

    /// Rescales the differences of the current order for a step `factor` times the current one
    /// (`D ← (R U)ᵀ D`, Shampine & Reichelt's change of step size).
    fn change_step(&mut self, factor: f64) {
        let k = self.order;
        let r = r_matrix(k, factor);
        let u = r_matrix(k, 1.0);
        let mut ru = [[0.0f64; MAX_ORDER + 1]; MAX_ORDER + 1];
        for i in 0..=k {
            for j in 0..=k {
                ru[i][j] = (0..=k).map(|m| r[i][m] * u[m][j]).sum();
            }
        }
        let n = self.n;
        for i in 0..=k {
            for c in 0..n {
                self.tmp[i * n + c] = (0..=k).map(|m| ru[m][i] * self.d[m * n + c]).sum();
            }
        }
        self.d[..(k + 1) * n].copy_from_slice(&self.tmp[..(k + 1) * n]);
    }

    /// Shrinks the next step by `factor` after a trial step a block could not evaluate; `false` if it
    /// would fall below `min_step`.
    pub fn shrink(&mut self, factor: f64, min_step: f64) -> bool {
        if self.h_abs * factor < min_step {
            return false;
        }
        if !self.restart {
            self.change_step(factor);
        }
        self.h_abs *= factor;
        true
    }

    /// The state of the last step's polynomial at the fraction `theta` of that step.
    pub fn dense_at(&self, theta: f64, out: &mut [f64]) {
        let (n, k, h) = (self.n, self.dense_order, self.dense_h);
        let tq = self.dense_t - (1.0 - theta) * h;
        out.copy_from_slice(&self.dense_d[..n]);
        let mut p = 1.0;
        for j in 0..k {
            // (tq − (t − j h)) / ((j + 1) h), multiplied up.
            p *= (tq - (self.dense_t - j as f64 * h)) / ((j + 1) as f64 * h);
            let dj = &self.dense_d[(j + 1) * n..(j + 2) * n];
            for i in 0..n {
                out[i] += dj[i] * p;
            }
        }
    }

    /// One accepted step from `(t, x0)` towards `target`, the new state in `x1`: `f0 = f(t, x0)` is read
    /// only when the history restarts, `h_first` is the first step to try then. Gives the outcome and the
    /// derivative evaluations and rejected attempts it made.
    #[allow(clippy::too_many_arguments)]
    pub fn step<E, F>(
        &mut self,
        f: &mut F,
        stiff: &mut StiffWork,
        (t, target): (f64, f64),
        x0: &[f64],
        f0: &[f64],
        h_first: f64,
        (rel_tol, abs_tol, max_step, min_step): (f64, f64, f64, f64),
        x1: &mut [f64],
    ) -> Result<(BdfStep, u64, u64), E>
    where
        F: super::Rhs<E>,
    {
        let n = self.n;
        let (mut evals, mut rejected) = (0u64, 0u64);
        if self.restart {
            self.order = 1;
            self.n_equal = 0;
            if self.h_abs == 0.0 {
                self.h_abs = h_first;
            }
            self.h_abs = self.h_abs.min(max_step);
            self.d.fill(0.0);
            self.d[..n].copy_from_slice(x0);
            for i in 0..n {
                self.d[n + i] = self.h_abs * f0[i];
            }
            self.restart = false;
            stiff.invalidate_factors();
        }
        if self.h_abs > max_step {
            self.change_step(max_step / self.h_abs);
            self.h_abs = max_step;
            stiff.invalidate_factors();
        }
        let newton_tol = (10.0 * f64::EPSILON / rel_tol).max(0.03f64.min(rel_tol.sqrt()));
        let (error_norm, safety, t_new) = loop {
            if self.h_abs < min_step {
                let worst = (0..n)
                    .max_by(|&a, &b| self.corr[a].abs().total_cmp(&self.corr[b].abs()))
                    .unwrap_or(0);
                return Ok((BdfStep::TooSmall(self.h_abs, worst), evals, rejected));
            }
            let lands = t + 1.1 * self.h_abs >= target;
            if lands && self.h_abs != target - t {
                let h = target - t;
                self.change_step(h / self.h_abs);
                self.h_abs = h;
                stiff.invalidate_factors();
            }
            let h = self.h_abs;
            let t_new = if lands { target } else { t + h };
            let k = self.order;
            for i in 0..n {
                let mut s = 0.0;
                let mut ps = 0.0;
                for r in 0..=k {
                    let v = self.d[r * n + i];
                    s += v;
                    if r >= 1 {
                        ps += GAMMA[r] * v;
                    }
                }
                self.predict[i] = s;
                self.psi[i] = ps / alpha(k);
                self.scale[i] = abs_tol + rel_tol * s.abs();
            }
            let c = h / alpha(k);
            let mut converged = None;
            // Whether f(t_new, prediction) is at hand, from forming the Jacobian there: Newton's first
            // iteration evaluates exactly that.
            let mut at_predict = false;
            loop {
                if !stiff.has_jacobian() {
                    evals += stiff.jacobian_at(f, t_new, &self.predict, abs_tol)?;
                    at_predict = true;
                }
                if stiff.factor(c) {
                    let first = at_predict.then(|| stiff.f_at());
                    let (ok, it, e) = self.newton(f, stiff, first, t_new, c, newton_tol)?;
                    evals += e;
                    if ok {
                        converged = Some(it);
                        break;
                    }
                }
                if stiff.jacobian_is_fresh() {
                    break;
                }
                evals += stiff.jacobian_at(f, t_new, &self.predict, abs_tol)?;
                at_predict = true;
            }
            let Some(it) = converged else {
                rejected += 1;
                self.h_abs *= 0.5;
                self.change_step(0.5);
                self.n_equal = 0;
                stiff.invalidate_factors();
                continue;
            };
            let safety = 0.9 * (2 * NEWTON_MAXITER + 1) as f64 / (2 * NEWTON_MAXITER + it) as f64;
            for i in 0..n {
                self.scale[i] = abs_tol + rel_tol * self.y[i].abs();
            }
            let ec = error_const(k);
            let error_norm = rms((0..n).map(|i| ec * self.corr[i] / self.scale[i]), n);
            if error_norm > 1.0 || error_norm.is_nan() {
                rejected += 1;
                let factor = if error_norm.is_finite() {
                    MIN_FACTOR.max(safety * error_norm.powf(-1.0 / (k as f64 + 1.0)))
                } else {
                    MIN_FACTOR
                };
                self.h_abs *= factor;
                self.change_step(factor);
                self.n_equal = 0;
                stiff.invalidate_factors();
                continue;
            }
            break (error_norm, safety, t_new);
        };
        // Accepted: the differences move on by one step.
        let k = self.order;
        for i in 0..n {
            let dk1 = self.d[(k + 1) * n + i];
            self.d[(k + 2) * n + i] = self.corr[i] - dk1;
            self.d[(k + 1) * n + i] = self.corr[i];
        }
        for r in (0..=k).rev() {
            for i in 0..n {
                self.d[r * n + i] += self.d[(r + 1) * n + i];
            }
        }
        x1.copy_from_slice(&self.y);
        let h = self.h_abs;
        self.dense_t = t_new;
        self.dense_h = h;
        self.dense_order = k;
        self.dense_d[..(k + 1) * n].copy_from_slice(&self.d[..(k + 1) * n]);
        stiff.new_step();
        self.n_equal += 1;
        if self.n_equal > k {
            self.choose_order(error_norm, safety);
            stiff.invalidate_factors();
        }
        Ok((BdfStep::Made(h, t_new), evals, rejected))
    }

    /// After `order + 1` steps at one size: the order among `order − 1`, `order`, `order + 1` whose error
    /// estimate allows the largest next step, and that step (growth at most [`MAX_FACTOR`]).
    fn choose_order(&mut self, error_norm: f64, safety: f64) {
        let (n, k) = (self.n, self.order);
        let norm_of = |row: usize, order: usize| {
            let ec = error_const(order);
            rms((0..n).map(|i| ec * self.d[row * n + i] / self.scale[i]), n)
        };
        let lower = if k > 1 {
            norm_of(k, k - 1)
        } else {
            f64::INFINITY
        };
        let higher = if k < MAX_ORDER {
            norm_of(k + 2, k + 1)
        } else {
            f64::INFINITY
        };
        let factors = [
            lower.powf(-1.0 / k as f64),
            error_norm.powf(-1.0 / (k as f64 + 1.0)),
            higher.powf(-1.0 / (k as f64 + 2.0)),
        ];
        // The first largest, as `argmax`.
        let mut best = 0;
        for (i, &fct) in factors.iter().enumerate() {
            if fct > factors[best] || (factors[best].is_nan() && !fct.is_nan()) {
                best = i;
            }
        }
        self.order = (k + best).saturating_sub(1).clamp(1, MAX_ORDER);
        let factor = MAX_FACTOR.min(safety * factors[best]);
        let factor = if factor.is_finite() {
            factor
        } else {
            MAX_FACTOR
        };
        self.h_abs *= factor;
        self.change_step(factor);
        self.n_equal = 0;
    }

    /// The simplified Newton iteration for the corrector at `t_new` from the prediction: solves
    /// `(I − c J) Δ = c f(y) − ψ − d`, `y += Δ`, `d += Δ`, stopping when the estimated remaining error
    /// `rate/(1 − rate) |Δ|` is below `tol` or the iteration diverges or will not make it in time. Leaves
    /// the corrected state in `y` and the correction `d` in `corr`; gives whether it converged, the
    /// iterations and the evaluations. `first`: `f` at the prediction, when it is known already.
    fn newton<E, F>(
        &mut self,
        f: &mut F,
        stiff: &StiffWork,
        first: Option<&[f64]>,
        t_new: f64,
        c: f64,
        tol: f64,
    ) -> Result<(bool, usize, u64), E>
    where
        F: super::Rhs<E>,
    {
        let n = self.n;
        self.y.copy_from_slice(&self.predict);
        self.corr.fill(0.0);
        let mut old: Option<f64> = None;
        let mut evals = 0;
        for it in 0..NEWTON_MAXITER {
            match first {
                Some(f0) if it == 0 => self.fy.copy_from_slice(f0),
                _ => {
                    f.f(t_new, &self.y, &mut self.fy)?;
                    evals += 1;
                }
            }
            if !self.fy.iter().all(|v| v.is_finite()) {
                return Ok((false, it + 1, evals));
            }
            for i in 0..n {
                self.dy[i] = c * self.fy[i] - self.psi[i] - self.corr[i];
            }
            stiff.solve(&mut self.dy);
            let dy_norm = rms((0..n).map(|i| self.dy[i] / self.scale[i]), n);
            let rate = old.map(|o| dy_norm / o);
            if let Some(r) = rate
                && (r >= 1.0 || r.powi((NEWTON_MAXITER - it) as i32) / (1.0 - r) * dy_norm > tol)
            {
                return Ok((false, it + 1, evals));
            }
            for i in 0..n {
                self.y[i] += self.dy[i];
                self.corr[i] += self.dy[i];
            }
            if dy_norm == 0.0 || rate.is_some_and(|r| r / (1.0 - r) * dy_norm < tol) {
                return Ok((true, it + 1, evals));
            }
            old = Some(dy_norm);
        }
        Ok((false, NEWTON_MAXITER, evals))
    }
}

/// Shampine & Reichelt's `R(k, ρ)`: `M[0][j] = 1`, `M[i][j] = (i − 1 − ρ j)/i` for `i, j ≥ 1`, `M[i][0] = 0`,
/// `R` the products of `M` down each column.
fn r_matrix(k: usize, factor: f64) -> [[f64; MAX_ORDER + 1]; MAX_ORDER + 1] {
    let mut r = [[0.0f64; MAX_ORDER + 1]; MAX_ORDER + 1];
    for j in 0..=k {
        r[0][j] = 1.0;
    }
    for i in 1..=k {
        for j in 0..=k {
            let m = if j == 0 {
                0.0
            } else {
                (i as f64 - 1.0 - factor * j as f64) / i as f64
            };
            r[i][j] = r[i - 1][j] * m;
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step-size change by ρ turns the differences of a polynomial of degree ≤ k sampled at step h into
    /// those of the same polynomial sampled at step ρ h (exact for degree ≤ k): for y(s) = s² at
    /// s = 0, −h, −2h with h = 1, the backward differences are (0, 0 − 1, 0 − 2·1 + 4) = (0, −1, 2);
    /// at h = 0.5 they are (0, −0.25, 0.5).
    #[test]
    fn changing_the_step_rescales_a_polynomial_s_differences_exactly() {
        let mut b = Bdf::default();
        b.ensure(1);
        b.order = 2;
        b.d[0] = 0.0;
        b.d[1] = -1.0;
        b.d[2] = 2.0;
        b.change_step(0.5);
        for (got, want) in b.d[..3].iter().zip([0.0, -0.25, 0.5]) {
            assert!((got - want).abs() < 1e-15, "{:?}", &b.d[..3]);
        }
    }

    /// The coefficients are the published ones: α₁ = 1.185 and the NDF1 error constant 0.315 (−κ₁γ₁ +
    /// 1/2 with κ₁ = −0.1850), and order 5 is the BDF (κ₅ = 0) with α₅ = γ₅ = 137/60.
    #[test]
    fn coefficients() {
        assert!((alpha(1) - 1.185).abs() < 1e-15);
        assert!((error_const(1) - 0.315).abs() < 1e-15);
        assert!((alpha(5) - 137.0 / 60.0).abs() < 1e-14);
    }
}
