//! The implicit solvers for stiff models: the Rosenbrock pair of MATLAB's `ode23s` and backward Euler
//! (`ode1be`), with the finite-difference Jacobian and the LU factorisation they share.
//!
//! Both take the model's derivative function `f(t, x, dx)` as the explicit solvers do; the Jacobian
//! ∂f/∂x is formed from it by forward differences, one evaluation per group of columns that share no
//! row (the model's [`Pattern`]: one per state for a dense model, three for a tridiagonal one). It is
//! stored and factored dense (the allocation-free LU of `glide_math::linalg`, which the mechanism
//! dynamics uses too), or as a band matrix when its band is narrow, in the states' own order or, for a
//! sparse matrix whose band only a reordering makes narrow (a grid numbered across, the states of many
//! blocks), in reverse Cuthill–McKee order: a profile-reducing sparse LU. The band LU is written here (no
//! crate in the tree has one that factors in place in buffers sized once before the step loop).

use glide_math::linalg::{lu as lu_factor, lu_solve};

use super::pattern::{Pattern, state_pattern};
use crate::model::Model;

/// √ε, the relative size of a finite-difference perturbation.
const SQRT_EPS: f64 = 1.490_116_119_384_765_6e-8;

/// Newton iterations of one backward-Euler attempt before the Jacobian is refreshed (and after that,
/// before the step fails).
const NEWTON_ITERATIONS: usize = 6;

/// A Newton iteration has converged when its update is below this fraction of the tolerance.
const NEWTON_TOL: f64 = 1e-2;

/// The implicit methods' matrices and temporaries, sized for `n` states by [`StiffWork::ensure`].
#[derive(Debug, Clone, Default)]
pub(crate) struct StiffWork {
    n: usize,
    /// The model whose structure `pattern` is (the context's).
    model: u64,
    /// The Jacobian's structure.
    pattern: Pattern,
    /// Band storage's `(lower, upper)` bandwidths, or `None` for dense storage.
    band: Option<(usize, usize)>,
    /// ∂f/∂x at the step's start: dense row-major (`jac[i * n + j] = ∂f_i/∂x_j`), or in band storage
    /// (see [`band_at`]).
    jac: Vec<f64>,
    /// The perturbation of each state in the last Jacobian.
    del: Vec<f64>,
    /// ∂f/∂t at the step's start (Rosenbrock).
    dfdt: Vec<f64>,
    /// The LU factors of the iteration matrix `I − γ h J`, row-major, and its row exchanges.
    lu: Vec<f64>,
    piv: Vec<usize>,
    /// The `γ h` the factors were made for (NaN: none made since the Jacobian changed).
    lu_for: f64,
    /// Whether `jac` belongs to the current step's start (backward Euler keeps it across steps).
    jac_current: bool,
    /// Whether `jac` holds a Jacobian at all.
    jac_valid: bool,
    /// Each state's place in the factored matrix when the band needs the states reordered (reverse
    /// Cuthill–McKee), and a vector in that order (a cell: solving only reads the factors, and callers
    /// hold other borrows of the work meanwhile).
    pos: Option<Vec<u32>>,
    perm: std::cell::RefCell<Vec<f64>>,
    /// A perturbed state and its derivative, and the derivative at the unperturbed state.
    xp: Vec<f64>,
    fp: Vec<f64>,
    f_at: Vec<f64>,
    /// Whether the Jacobian comes from the model's Jacobian–vector products: untried (`None`), yes, or no
    /// (a block gives none, or the run asked for finite differences).
    analytic: Option<bool>,
    /// Counters for the run's statistics: Jacobians formed, the evaluations they took, and matrices
    /// factored.
    pub jacobians: u64,
    pub jacobian_evals: u64,
    pub factorizations: u64,
}

/// The index of `A[i][j]` in LAPACK-style band storage with `lower`, `upper` bandwidths: column-major,
/// `2 lower + upper + 1` rows per column, the top `lower` rows room for the fill of row exchanges.
#[inline]
fn band_at((lower, upper): (usize, usize), i: usize, j: usize) -> usize {
    let ld = 2 * lower + upper + 1;
    (lower + upper + i - j) + j * ld
}

impl StiffWork {
    /// Sizes the buffers for the states of `m`, its Jacobian's structure found and the storage chosen the
    /// first time (allocating only then), and forgets any Jacobian: a run starts from none. Called before
    /// the step loop.
    pub fn ensure(&mut self, m: &Model) {
        let n = m.n_x;
        if self.n != n || self.model != m.id || self.xp.len() != n {
            let pattern = state_pattern(m);
            let band = pattern.banded().then_some(pattern.band);
            let pos = pattern.pos.clone().filter(|_| band.is_some());
            let size = match band {
                Some((l, u)) => (2 * l + u + 1) * n,
                None => n * n,
            };
            *self = StiffWork {
                n,
                model: m.id,
                pattern,
                band,
                jac: vec![0.0; size],
                del: vec![0.0; n],
                dfdt: vec![0.0; n],
                lu: vec![0.0; size],
                piv: vec![0; n],
                perm: std::cell::RefCell::new(vec![0.0; if pos.is_some() { n } else { 0 }]),
                pos,
                xp: vec![0.0; n],
                fp: vec![0.0; n],
                f_at: vec![0.0; n],
                ..StiffWork::default()
            };
        }
        self.lu_for = f64::NAN;
        self.jac_current = false;
        self.jac_valid = false;
        self.analytic = None;
        self.jacobians = 0;
        self.jacobian_evals = 0;
        self.factorizations = 0;
    }

    /// Forms every Jacobian of this run by finite differences, even where the model gives exact
    /// Jacobian–vector products.
    pub fn finite_differences_only(&mut self) {
        self.analytic = Some(false);
    }

    /// Marks the Jacobian as belonging to an earlier step (a new step starts, or `ode15s` accepted
    /// one); backward Euler and `ode15s` may keep using it.
    pub fn new_step(&mut self) {
        self.jac_current = false;
    }

    /// Whether a Jacobian has been formed in this run.
    pub fn has_jacobian(&self) -> bool {
        self.jac_valid
    }

    /// Whether the Jacobian was formed for the step being attempted.
    pub fn jacobian_is_fresh(&self) -> bool {
        self.jac_current
    }

    /// `f` at the point the last [`StiffWork::jacobian_at`] formed the Jacobian.
    pub fn f_at(&self) -> &[f64] {
        &self.f_at
    }

    /// Forgets the factors (the step size or the method's coefficient changed).
    pub fn invalidate_factors(&mut self) {
        self.lu_for = f64::NAN;
    }

    /// Forms `J` at `(t, x)`, evaluating `f(t, x)` first (`ode15s` forms it at its prediction). Gives the
    /// evaluations made.
    pub fn jacobian_at<E, F>(&mut self, f: &mut F, t: f64, x: &[f64], floor: f64) -> Result<u64, E>
    where
        F: super::Rhs<E>,
    {
        let mut f_at = std::mem::take(&mut self.f_at);
        let r = f
            .f(t, x, &mut f_at)
            .and_then(|()| self.jacobian(f, (t, 0.0), x, &f_at, floor, false));
        self.f_at = f_at;
        Ok(r? + 1)
    }

    /// Forms `J = ∂f/∂x` at `(t, x)`: from the model's exact Jacobian–vector products where it gives them,
    /// else by forward differences from `f0 = f(t, x)`, one evaluation per group of columns of the
    /// pattern, each state moved by √ε times its size or `floor`, whichever is larger; with `time`, also
    /// `∂f/∂t` from one more evaluation, over a time step no longer than `h`. Gives the evaluations made.
    fn jacobian<E, F>(
        &mut self,
        f: &mut F,
        (t, h): (f64, f64),
        x: &[f64],
        f0: &[f64],
        floor: f64,
        time: bool,
    ) -> Result<u64, E>
    where
        F: super::Rhs<E>,
    {
        let n = self.n;
        let mut evals = 0;
        if self.analytic != Some(false) && self.exact(f, t, x)? {
            self.analytic = Some(true);
        } else {
            self.analytic = Some(false);
            evals += self.differences(f, t, x, f0, floor)?;
        }
        if time {
            let dt = (t + (SQRT_EPS * t.abs().max((t + h).abs())).min(h)) - t;
            f.f(t + dt, x, &mut self.fp)?;
            for i in 0..n {
                self.dfdt[i] = (self.fp[i] - f0[i]) / dt;
            }
            evals += 1;
        }
        self.jacobians += 1;
        self.jacobian_evals += evals;
        self.jac_current = true;
        self.jac_valid = true;
        self.lu_for = f64::NAN;
        Ok(evals)
    }

    /// Stores `J[i][j]` in the storage chosen.
    #[inline]
    fn store(&mut self, i: usize, j: usize, v: f64) {
        let n = self.n;
        match (self.band, &self.pos) {
            (Some(b), Some(p)) => self.jac[band_at(b, p[i] as usize, p[j] as usize)] = v,
            (Some(b), None) => self.jac[band_at(b, i, j)] = v,
            (None, _) => self.jac[i * n + j] = v,
        }
    }

    /// Forms `J` from the model's Jacobian–vector products, one per group of columns (the sum of the
    /// group's unit vectors: its columns share no row); `false`, with nothing formed, if the model gives
    /// none.
    fn exact<E, F: super::Rhs<E>>(&mut self, f: &mut F, t: f64, x: &[f64]) -> Result<bool, E> {
        if !f.tangents_at(t, x)? {
            return Ok(false);
        }
        self.xp.fill(0.0);
        for g in 0..self.pattern.groups.len() {
            for &j in &self.pattern.groups[g] {
                self.xp[j as usize] = 1.0;
            }
            let ok = f.jv(t, x, &self.xp, &mut self.fp)?;
            for &j in &self.pattern.groups[g] {
                self.xp[j as usize] = 0.0;
            }
            if !ok {
                return Ok(false);
            }
            for k in 0..self.pattern.groups[g].len() {
                let j = self.pattern.groups[g][k] as usize;
                for r in 0..self.pattern.rows[j].len() {
                    let i = self.pattern.rows[j][r] as usize;
                    let v = self.fp[i];
                    self.store(i, j, v);
                }
            }
        }
        Ok(true)
    }

    /// Forms `J` by forward differences from `f0 = f(t, x)`; gives the evaluations made.
    fn differences<E, F: super::Rhs<E>>(
        &mut self,
        f: &mut F,
        t: f64,
        x: &[f64],
        f0: &[f64],
        floor: f64,
    ) -> Result<u64, E> {
        self.xp.copy_from_slice(x);
        // One evaluation per group of columns that share no row, each column moved by its own step.
        for g in 0..self.pattern.groups.len() {
            for &j in &self.pattern.groups[g] {
                let j = j as usize;
                let moved = x[j] + SQRT_EPS * x[j].abs().max(floor);
                // The step actually taken, after rounding.
                self.del[j] = moved - x[j];
                self.xp[j] = moved;
            }
            f.f(t, &self.xp, &mut self.fp)?;
            for k in 0..self.pattern.groups[g].len() {
                let j = self.pattern.groups[g][k] as usize;
                self.xp[j] = x[j];
                for r in 0..self.pattern.rows[j].len() {
                    let i = self.pattern.rows[j][r] as usize;
                    let v = (self.fp[i] - f0[i]) / self.del[j];
                    self.store(i, j, v);
                }
            }
        }
        Ok(self.pattern.groups.len() as u64)
    }

    /// Factors `I − gh J` unless the factors for this `gh` and Jacobian are there; `false` if the
    /// matrix is singular.
    pub fn factor(&mut self, gh: f64) -> bool {
        if self.lu_for == gh {
            return true;
        }
        self.refactor(gh)
    }

    /// As [`StiffWork::factor`], keeping factors made for a `gh` within rounding of this one (a step cut
    /// to land on a grid point): for Newton's method, whose iteration matrix only has to be close.
    fn factor_near(&mut self, gh: f64) -> bool {
        if (self.lu_for - gh).abs() <= 1e-9 * gh.abs() {
            return true;
        }
        self.refactor(gh)
    }

    /// Factors `I − gh J`; `false` if it is singular.
    fn refactor(&mut self, gh: f64) -> bool {
        let n = self.n;
        // −gh J entry by entry (either storage), then the identity on the diagonal.
        for (l, j) in self.lu.iter_mut().zip(&self.jac) {
            *l = -gh * j;
        }
        for i in 0..n {
            match self.band {
                Some(b) => self.lu[band_at(b, i, i)] += 1.0,
                None => self.lu[i * n + i] += 1.0,
            }
        }
        self.factorizations += 1;
        let ok = match self.band {
            Some(b) => band_lu_factor(&mut self.lu, n, b, &mut self.piv),
            None => lu_factor(&mut self.lu, n, &mut self.piv),
        };
        self.lu_for = if ok { gh } else { f64::NAN };
        ok
    }

    /// Solves `(I − gh J) v = b` in place with the current factors (in the reordered positions when the
    /// band needed a reordering).
    pub fn solve(&self, b: &mut [f64]) {
        match (self.band, &self.pos) {
            (Some(bw), Some(p)) => {
                let mut perm = self.perm.borrow_mut();
                for (i, &v) in b.iter().enumerate() {
                    perm[p[i] as usize] = v;
                }
                band_lu_solve(&self.lu, self.n, bw, &self.piv, &mut perm);
                for (i, v) in b.iter_mut().enumerate() {
                    *v = perm[p[i] as usize];
                }
            }
            (Some(bw), None) => band_lu_solve(&self.lu, self.n, bw, &self.piv, b),
            (None, _) => lu_solve(&self.lu, self.n, &self.piv, b),
        }
    }
}

/// Factors the `n`×`n` band matrix `a` (band storage, see [`band_at`]) in place into `L U` with partial
/// pivoting, as LAPACK's `dgbtf2`: `U` gets bandwidth `lower + upper` above the diagonal (the fill of
/// row exchanges), the multipliers of `L` sit below it; `piv[j]` is the row exchanged with row `j`.
/// `false` if a pivot is zero or not finite.
pub(crate) fn band_lu_factor(
    a: &mut [f64],
    n: usize,
    (lower, upper): (usize, usize),
    piv: &mut [usize],
) -> bool {
    let b = (lower, upper);
    // Clear the fill rows.
    let ld = 2 * lower + upper + 1;
    for j in 0..n {
        for r in 0..lower {
            a[r + j * ld] = 0.0;
        }
    }
    let mut ju = 0;
    for j in 0..n {
        let km = lower.min(n - 1 - j);
        let mut jp = 0;
        let mut best = a[band_at(b, j, j)].abs();
        for r in 1..=km {
            let v = a[band_at(b, j + r, j)].abs();
            if v > best {
                best = v;
                jp = r;
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        piv[j] = j + jp;
        ju = ju.max((j + upper + jp).min(n - 1));
        if jp != 0 {
            for c in j..=ju {
                a.swap(band_at(b, j, c), band_at(b, j + jp, c));
            }
        }
        let pivot = a[band_at(b, j, j)];
        for r in 1..=km {
            a[band_at(b, j + r, j)] /= pivot;
        }
        for c in j + 1..=ju {
            let u = a[band_at(b, j, c)];
            if u != 0.0 {
                for r in 1..=km {
                    let l = a[band_at(b, j + r, j)];
                    a[band_at(b, j + r, c)] -= l * u;
                }
            }
        }
    }
    true
}

/// Solves `A v = b` in place, `A` as factored by [`band_lu_factor`].
pub(crate) fn band_lu_solve(
    a: &[f64],
    n: usize,
    (lower, upper): (usize, usize),
    piv: &[usize],
    v: &mut [f64],
) {
    let b = (lower, upper);
    let kv = lower + upper;
    for j in 0..n {
        let l = piv[j];
        if l != j {
            v.swap(l, j);
        }
        let km = lower.min(n - 1 - j);
        for r in 1..=km {
            v[j + r] -= a[band_at(b, j + r, j)] * v[j];
        }
    }
    for j in (0..n).rev() {
        v[j] /= a[band_at(b, j, j)];
        for r in 1..=j.min(kv) {
            v[j - r] -= a[band_at(b, j - r, j)] * v[j];
        }
    }
}

/// `d = 1/(2 + √2)` of the `ode23s` pair.
const D: f64 = 0.292_893_218_813_452_5;
/// `e32 = 6 + √2` of the `ode23s` pair.
const E32: f64 = 7.414_213_562_373_095;

/// What one implicit step attempt found.
pub(crate) enum Attempt {
    /// The step was made (`x1` in the work buffers): its scaled error norm (0 for a fixed-step method)
    /// and the index of the worst state.
    Made(f64, usize),
    /// The iteration matrix is singular at this step size.
    Singular,
    /// Newton's method did not converge (backward Euler, even with a fresh Jacobian): the scaled size of
    /// the last update and the index of the worst state.
    NoConvergence(f64, usize),
}

/// One step of MATLAB's `ode23s` from `(t, x0)` with step `h`, given `k[0] = f(t, x0)` (Shampine &
/// Reichelt 1997, "The MATLAB ODE Suite", Sec. 3.1):
/// `W = I − h d J`, `k1 = W⁻¹(F0 + h d T)`, `F1 = f(t + h/2, x0 + h/2 k1)`, `k2 = W⁻¹(F1 − k1) + k1`,
/// `x1 = x0 + h k2`, `F2 = f(t + h, x1)`, `k3 = W⁻¹(F2 − e32 (k2 − F1) − 2 (k1 − F0) + h d T)`, error
/// `h/6 (k1 − 2 k2 + k3)`. The Jacobian `J` and `T = ∂f/∂t` are formed at the step's first attempt and
/// kept for its retries. Writes `w.x1`, `k1` and `k2` (for [`ode23s_interpolate`]) to `k[1]`, `k[2]`;
/// gives the attempt and the evaluations made.
pub(crate) fn ode23s_step<E, F>(
    f: &mut F,
    t: f64,
    h: f64,
    x0: &[f64],
    w: &mut super::Work,
    (rel_tol, abs_tol): (f64, f64),
) -> Result<(Attempt, u64), E>
where
    F: super::Rhs<E>,
{
    let n = x0.len();
    let super::Work {
        k, xs, x1, stiff, ..
    } = w;
    let [f0, k1, k2, f1, f2, k3, ..] = k.as_mut_slice() else {
        unreachable!("Work::new makes seven stage vectors")
    };
    let mut evals = 0;
    if !stiff.jac_current {
        evals += stiff.jacobian(f, (t, h), x0, f0, abs_tol, true)?;
    }
    let hd = h * D;
    if !stiff.factor(hd) {
        return Ok((Attempt::Singular, evals));
    }
    for i in 0..n {
        k1[i] = f0[i] + hd * stiff.dfdt[i];
    }
    stiff.solve(k1);
    for i in 0..n {
        xs[i] = x0[i] + 0.5 * h * k1[i];
    }
    f.f(t + 0.5 * h, xs, f1)?;
    for i in 0..n {
        k2[i] = f1[i] - k1[i];
    }
    stiff.solve(k2);
    for i in 0..n {
        k2[i] += k1[i];
        x1[i] = x0[i] + h * k2[i];
    }
    f.f(t + h, x1, f2)?;
    evals += 2;
    for i in 0..n {
        k3[i] = f2[i] - E32 * (k2[i] - f1[i]) - 2.0 * (k1[i] - f0[i]) + hd * stiff.dfdt[i];
    }
    stiff.solve(k3);
    let (mut worst, mut arg) = (0.0, 0);
    for i in 0..n {
        let e = h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i]);
        let sc = abs_tol.max(rel_tol * x0[i].abs().max(x1[i].abs()));
        let r = e.abs() / sc;
        if r > worst || r.is_nan() {
            worst = r;
            arg = i;
        }
    }
    Ok((Attempt::Made(worst, arg), evals))
}

/// The `ode23s` interpolant at `t + s h` (Shampine & Reichelt 1997):
/// `x0 + h (s (1 − s)/(1 − 2d) k1 + s (s − 2d)/(1 − 2d) k2)`, which ends at `x1 = x0 + h k2`.
pub(crate) fn ode23s_interpolate(s: f64, h: f64, x0: &[f64], k: &[Vec<f64>], out: &mut [f64]) {
    let c1 = s * (1.0 - s) / (1.0 - 2.0 * D);
    let c2 = s * (s - 2.0 * D) / (1.0 - 2.0 * D);
    for i in 0..out.len() {
        out[i] = x0[i] + h * (c1 * k[1][i] + c2 * k[2][i]);
    }
}

/// One backward-Euler step from `(t, x0)` with step `h`, given `k[0] = f(t, x0)`: solves
/// `x1 = x0 + h f(t + h, x1)` by Newton's method from the explicit Euler predictor, with the iteration
/// matrix `I − h J` of the Jacobian kept from earlier steps while the iteration converges within
/// [`NEWTON_ITERATIONS`]; otherwise once more from the predictor with a Jacobian formed at `(t, x0)`.
/// Converged when the update is below [`NEWTON_TOL`] of the tolerance. Writes `w.x1`; gives the attempt
/// and the evaluations made.
pub(crate) fn backward_euler_step<E, F>(
    f: &mut F,
    t: f64,
    h: f64,
    x0: &[f64],
    w: &mut super::Work,
    (rel_tol, abs_tol): (f64, f64),
) -> Result<(Attempt, u64), E>
where
    F: super::Rhs<E>,
{
    let n = x0.len();
    let super::Work { k, x1, stiff, .. } = w;
    let [f0, fx, delta, ..] = k.as_mut_slice() else {
        unreachable!("Work::new makes seven stage vectors")
    };
    let mut evals = 0;
    let mut last = (f64::INFINITY, 0);
    loop {
        if !stiff.jac_valid {
            evals += stiff.jacobian(f, (t, h), x0, f0, abs_tol, false)?;
        }
        if !stiff.factor_near(h) {
            if stiff.jac_current {
                return Ok((Attempt::Singular, evals));
            }
            stiff.jac_valid = false;
            continue;
        }
        for i in 0..n {
            x1[i] = x0[i] + h * f0[i];
        }
        for _ in 0..NEWTON_ITERATIONS {
            f.f(t + h, x1, fx)?;
            evals += 1;
            for i in 0..n {
                delta[i] = -(x1[i] - x0[i] - h * fx[i]);
            }
            stiff.solve(delta);
            let (mut size, mut arg) = (0.0, 0);
            for i in 0..n {
                x1[i] += delta[i];
                let r = delta[i].abs() / (abs_tol + rel_tol * x1[i].abs());
                if r > size || r.is_nan() {
                    size = r;
                    arg = i;
                }
            }
            last = (size, arg);
            if size <= NEWTON_TOL {
                return Ok((Attempt::Made(0.0, 0), evals));
            }
        }
        if stiff.jac_current {
            return Ok((Attempt::NoConvergence(last.0, last.1), evals));
        }
        // The kept Jacobian no longer serves: form one at this step's start and try again.
        stiff.jac_valid = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The band factorisation solves what the dense one solves: a 7×7 matrix of bandwidths (2, 1) whose
    /// first column's largest entry is below the diagonal (so rows are exchanged and the fill above the
    /// band is needed), against the dense LU of the same matrix.
    #[test]
    fn band_lu_agrees_with_dense_lu_on_a_matrix_that_needs_pivoting() {
        let n = 7;
        let (lower, upper) = (2, 1);
        let entry = |i: usize, j: usize| -> f64 {
            if i > j + lower || j > i + upper {
                0.0
            } else {
                // Larger below the diagonal in the first columns: pivoting moves rows up.
                1.0 + ((3 * i + 5 * j) % 7) as f64 + if i == j + 2 && j < 3 { 10.0 } else { 0.0 }
            }
        };
        let mut dense: Vec<f64> = (0..n * n).map(|k| entry(k / n, k % n)).collect();
        let mut band = vec![0.0; (2 * lower + upper + 1) * n];
        for i in 0..n {
            for j in 0..n {
                if entry(i, j) != 0.0 {
                    band[band_at((lower, upper), i, j)] = entry(i, j);
                }
            }
        }
        let rhs: Vec<f64> = (0..n).map(|i| i as f64 - 2.5).collect();
        let (mut piv_d, mut piv_b) = (vec![0; n], vec![0; n]);
        assert!(lu_factor(&mut dense, n, &mut piv_d));
        assert!(band_lu_factor(&mut band, n, (lower, upper), &mut piv_b));
        assert!(
            piv_b.iter().enumerate().any(|(j, &p)| p != j),
            "no row was exchanged"
        );
        let (mut xd, mut xb) = (rhs.clone(), rhs);
        lu_solve(&dense, n, &piv_d, &mut xd);
        band_lu_solve(&band, n, (lower, upper), &piv_b, &mut xb);
        for (a, b) in xd.iter().zip(&xb) {
            assert!((a - b).abs() < 1e-12 * a.abs().max(1.0), "{xd:?} vs {xb:?}");
        }
        // A singular matrix (two equal rows) is reported by both, not divided by zero.
        let mut s = vec![1.0, 2.0, 1.0, 2.0];
        assert!(!lu_factor(&mut s, 2, &mut piv_d));
        let mut sb = vec![0.0; 4 * 2];
        for (i, j, v) in [(0, 0, 1.0), (0, 1, 2.0), (1, 0, 1.0), (1, 1, 2.0)] {
            sb[band_at((1, 1), i, j)] = v;
        }
        assert!(!band_lu_factor(&mut sb, 2, (1, 1), &mut piv_b));
    }

    /// The constants are 1/(2 + √2) and 6 + √2, and the interpolant ends at x0 + h k2 (the step's
    /// solution) and starts at x0.
    #[test]
    fn ode23s_constants_and_interpolant_ends() {
        let r2 = 2f64.sqrt();
        assert!((D - 1.0 / (2.0 + r2)).abs() < 1e-16);
        assert!((E32 - (6.0 + r2)).abs() < 1e-15);
        let k = vec![vec![0.0], vec![3.0], vec![-2.0]];
        let mut out = [0.0];
        ode23s_interpolate(1.0, 0.5, &[1.0], &k, &mut out);
        assert!((out[0] - (1.0 + 0.5 * -2.0)).abs() < 1e-15);
        ode23s_interpolate(0.0, 0.5, &[1.0], &k, &mut out);
        assert_eq!(out[0], 1.0);
    }
}
