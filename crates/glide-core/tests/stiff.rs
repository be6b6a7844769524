//! The implicit solvers on stiff problems whose answers are known independently: a linear problem with a
//! closed-form solution, the Van der Pol oscillator's asymptotic period, and Robertson's kinetics against
//! an explicit method run to a far tighter tolerance.

use glide_core::harness::{ode_model, ode_model_sparse};
use glide_core::{Context, Method, RunOutcome, SimOptions, SolverOptions, simulate};

/// Runs the ODE to `stop` with `solver`, logging the state every `interval`: the times, the state
/// columns and the outcome.
fn solve(
    x0: &[f64],
    f: fn(f64, &[f64], &mut [f64]),
    stop: f64,
    interval: f64,
    solver: SolverOptions,
) -> (Vec<f64>, Vec<Vec<f64>>, RunOutcome) {
    let model = ode_model(x0, f).unwrap();
    let mut ctx = Context::new(&model);
    let opts = SimOptions {
        stop_time: stop,
        solver,
        output_interval: Some(interval),
        ..SimOptions::default()
    };
    let out = simulate(&model, &mut ctx, &opts, &mut ());
    let rec = ctx.recording();
    let cols = (0..x0.len())
        .map(|i| rec.column(&format!("ode.x[{i}]")).unwrap())
        .collect();
    (rec.times().to_vec(), cols, out)
}

fn variable(method: Method, rel_tol: f64, abs_tol: f64) -> SolverOptions {
    SolverOptions {
        method,
        rel_tol,
        abs_tol,
        ..SolverOptions::default()
    }
}

/// `x' = −λ (x − cos t) − sin t` with `x(0) = 1` has the solution `x = cos t` for every λ; λ = 10⁴ makes
/// it stiff (an explicit method needs h < 2.8/λ for stability, whatever the accuracy asked).
fn stiff_cosine(t: f64, x: &[f64], dx: &mut [f64]) {
    dx[0] = -1e4 * (x[0] - t.cos()) - t.sin();
}

#[test]
fn ode23s_and_ode15s_follow_a_stiff_linear_problem_s_closed_form_with_few_steps() {
    let worst = |t: &[f64], x: &[f64]| {
        t.iter()
            .zip(x)
            .map(|(t, x)| (x - t.cos()).abs())
            .fold(0.0, f64::max)
    };
    let tol = variable(Method::Ode15s, 1e-5, 1e-8);
    let (t, x, bdf) = solve(&[1.0], stiff_cosine, 10.0, 0.01, tol);
    assert!(bdf.error.is_none(), "{:?}", bdf.error);
    assert!(
        worst(&t, &x[0]) < 1e-5,
        "ode15s: largest error {}",
        worst(&t, &x[0])
    );
    // A linear problem: one Jacobian serves the whole run.
    assert_eq!(bdf.stats.jacobians, 1, "{:?}", bdf.stats);
    let tol = variable(Method::Ode23s, 1e-5, 1e-8);
    let (t, x, ros) = solve(&[1.0], stiff_cosine, 10.0, 0.01, tol);
    assert!(ros.error.is_none(), "{:?}", ros.error);
    assert!(
        worst(&t, &x[0]) < 1e-5,
        "ode23s: largest error {}",
        worst(&t, &x[0])
    );
    assert!(
        ros.stats.jacobians >= ros.stats.steps && ros.stats.lu_factorizations >= ros.stats.steps
    );
    // ode45 at the same tolerance is held to its stability limit, ~10 / 3e-4 steps (about 30 000, 15
    // times ode23s's when measured); the higher orders of ode15s take fewer steps again than ode23s's
    // order 2.
    let (_, _, explicit) = solve(
        &[1.0],
        stiff_cosine,
        10.0,
        0.01,
        variable(Method::Ode45, 1e-5, 1e-8),
    );
    assert!(explicit.error.is_none());
    assert!(
        ros.stats.steps * 10 < explicit.stats.steps,
        "ode23s {} steps, ode45 {}",
        ros.stats.steps,
        explicit.stats.steps
    );
    assert!(
        bdf.stats.steps * 2 < ros.stats.steps,
        "ode15s {:?}, ode23s {:?}",
        bdf.stats,
        ros.stats
    );
}

/// Backward Euler at h = 0.01 (λ h = 100): the error settles at about h |x''| / (2 λ) = 5e-7 (the local
/// error h²/2 |x''| damped by 1/(1 + λ h) each step), where forward Euler's factor |1 − λ h| = 99 blows
/// up.
#[test]
fn backward_euler_is_stable_at_a_step_where_forward_euler_blows_up() {
    let fixed = |method| SolverOptions {
        method,
        step: Some(0.01),
        ..SolverOptions::default()
    };
    let (t, x, out) = solve(&[1.0], stiff_cosine, 10.0, 0.01, fixed(Method::Ode1be));
    assert!(out.error.is_none(), "{:?}", out.error);
    assert_eq!(out.stats.steps, 1000);
    let worst = t
        .iter()
        .zip(&x[0])
        .map(|(t, x)| (x - t.cos()).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "largest error {worst}");
    // A linear problem: the Jacobian is formed once and kept for every step.
    assert_eq!(out.stats.jacobians, 1);
    let (_, _, explicit) = solve(&[1.0], stiff_cosine, 10.0, 0.01, fixed(Method::Euler));
    assert!(
        explicit
            .error
            .as_ref()
            .is_some_and(|e| e.to_string().contains("became")),
        "{:?}",
        explicit.error
    );
}

/// Van der Pol with μ = 1000: `x'' = μ (1 − x²) x' − x` as `x1' = x2`, `x2' = μ (1 − x1²) x2 − x1`.
fn van_der_pol(_t: f64, x: &[f64], dx: &mut [f64]) {
    dx[0] = x[1];
    dx[1] = 1e3 * (1.0 - x[0] * x[0]) * x[1] - x[0];
}

/// Van der Pol with μ = 10⁶ in the scaled form of the IVP test set's VDPOL, time τ = t / μ and ε = μ⁻²:
/// `y1' = y2`, `ε y2' = (1 − y1²) y2 − y1`. (In unscaled time its jumps would be 10⁻⁶ s long at t ≈ 10⁶ s,
/// a few hundred rounding units of the time itself.)
fn van_der_pol_scaled_1e6(_t: f64, y: &[f64], dy: &mut [f64]) {
    dy[0] = y[1];
    dy[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / 1e-12;
}

/// The relaxation oscillation's period for large μ is `(3 − 2 ln 2) μ + 3 a μ^(−1/3) + O(ln μ / μ)`, with
/// `a = 2.338...` the first zero of Ai(−z) (Dorodnitsyn's asymptotics, e.g. Grasman, "Asymptotic Methods
/// for Relaxation Oscillations", 1987): 1613.706 + 0.701 = 1614.41 s for μ = 1000; in the scaled time of
/// μ = 10⁶, `(3 − 2 ln 2) + 3 a μ^(−4/3)` = 1.613 705 7. The period between two downward zero crossings of
/// x1, measured on the dense output, agrees within 0.1 %.
#[test]
fn the_stiff_solvers_give_van_der_pol_s_asymptotic_period_at_mu_1000_and_a_million() {
    let a = 2.338_107_410_5;
    let ln2 = 2f64.ln();
    // The scaled form starts on the slow manifold, as the test set's VDPOL does: y2(0) = −2/3 + 10 ε / 81
    // + O(ε²), not inside the initial layer of width ε.
    let slow = -2.0 / 3.0 + 10.0 / 81.0 * 1e-12;
    #[allow(clippy::type_complexity)]
    let cases: [(
        &str,
        fn(f64, &[f64], &mut [f64]),
        [f64; 2],
        f64,
        f64,
        &[Method],
    ); 2] = [
        (
            "μ = 1000",
            van_der_pol,
            [2.0, 0.0],
            3500.0,
            (3.0 - 2.0 * ln2) * 1e3 + 3.0 * a * 1e3f64.powf(-1.0 / 3.0),
            &[Method::Ode23s, Method::Ode15s],
        ),
        (
            "μ = 10⁶ (scaled)",
            van_der_pol_scaled_1e6,
            [2.0, slow],
            3.5,
            (3.0 - 2.0 * ln2) + 3.0 * a * 1e6f64.powf(-4.0 / 3.0),
            // ode23s, second order, asks for steps below the time's rounding floor (16 ε t) in the jumps
            // of width 10⁻¹², and stops with StepTooSmall there; ode15s at order 1–2 passes them.
            &[Method::Ode15s],
        ),
    ];
    for (name, f, y0, stop, want, methods) in cases {
        for &method in methods {
            let tol = variable(method, 1e-6, 1e-8);
            let (t, x, out) = solve(&y0, f, stop, stop / 350_000.0, tol);
            assert!(out.error.is_none(), "{name}, {method}: {:?}", out.error);
            let down: Vec<f64> = (1..t.len())
                .filter(|&i| x[0][i - 1] > 0.0 && x[0][i] <= 0.0)
                .map(|i| {
                    let (a, b) = (x[0][i - 1], x[0][i]);
                    t[i - 1] + (t[i] - t[i - 1]) * a / (a - b)
                })
                .collect();
            assert!(down.len() >= 2, "{name}, {method}: {down:?}");
            let period = down[1] - down[0];
            assert!(
                (period / want - 1.0).abs() < 1e-3,
                "{name}, {method}: period {period}, asymptotic {want}"
            );
            // An explicit method cannot afford this problem: the steps stay in the thousands, not
            // millions.
            assert!(
                out.stats.steps < 20_000,
                "{name}, {method}: {:?}",
                out.stats
            );
        }
    }
}

/// Robertson's chemical kinetics (the stiff test set's ROBER):
/// `y1' = −0.04 y1 + 10⁴ y2 y3`, `y2' = 0.04 y1 − 10⁴ y2 y3 − 3·10⁷ y2²`, `y3' = 3·10⁷ y2²`, `y(0) = (1, 0, 0)`.
fn robertson(_t: f64, y: &[f64], dy: &mut [f64]) {
    let (a, b, c) = (0.04 * y[0], 1e4 * y[1] * y[2], 3e7 * y[1] * y[1]);
    dy[0] = -a + b;
    dy[1] = a - b - c;
    dy[2] = c;
}

/// At t = 40, ode23s at rtol 1e-6 agrees with ode45 run at rtol 1e-11 (an explicit method, independent
/// of the implicit code, that copes with the stiffness by taking many steps) to the tolerance asked, and
/// with the values published for this problem, y(40) = (0.7158271, 9.185535e-6, 0.2841637), in about a
/// fiftieth of the steps (measured: 1 138 against 57 249).
#[test]
fn ode23s_and_ode15s_reach_robertson_s_reference_values() {
    let y0 = [1.0, 0.0, 0.0];
    let tight = variable(Method::Ode45, 1e-11, 1e-16);
    let (_, r, reference) = solve(&y0, robertson, 40.0, 1.0, tight);
    assert!(reference.error.is_none(), "{:?}", reference.error);
    let last = |v: &Vec<Vec<f64>>| [v[0][40], v[1][40], v[2][40]];
    let want = last(&r);
    for (w, p) in want.iter().zip([0.715_827_1, 9.185_535e-6, 0.284_163_7]) {
        assert!(((w - p) / p).abs() < 1e-6, "ode45 {w}, published {p}");
    }
    let mut steps = Vec::new();
    for method in [Method::Ode23s, Method::Ode15s] {
        let (_, y, out) = solve(&y0, robertson, 40.0, 1.0, variable(method, 1e-6, 1e-12));
        assert!(out.error.is_none(), "{method}: {:?}", out.error);
        let got = last(&y);
        for i in 0..3 {
            assert!(
                ((got[i] - want[i]) / want[i]).abs() < 2e-5,
                "{method} y{}: {}, ode45 {}",
                i + 1,
                got[i],
                want[i]
            );
        }
        assert!(
            out.stats.steps * 25 < reference.stats.steps,
            "{method} {:?}, ode45 {:?}",
            out.stats,
            reference.stats
        );
        steps.push(out.stats.steps);
    }
    assert!(
        steps[1] < steps[0],
        "ode15s {} steps, ode23s {}",
        steps[1],
        steps[0]
    );
}

/// Points of the diffusion grid.
const N: usize = 10_000;

/// The heat equation u_t = u_xx on (0, 1), u = 0 at both ends, by the method of lines on N interior points:
/// u_i' = (u_{i−1} − 2 u_i + u_{i+1}) / h², h = 1/(N + 1). Its eigenvalues reach −4/h² ≈ −4·10⁸: stiff.
fn diffusion(_t: f64, u: &[f64], du: &mut [f64]) {
    let h = 1.0 / (N as f64 + 1.0);
    let k = 1.0 / (h * h);
    for i in 0..N {
        let left = if i > 0 { u[i - 1] } else { 0.0 };
        let right = if i + 1 < N { u[i + 1] } else { 0.0 };
        du[i] = k * (left - 2.0 * u[i] + right);
    }
}

/// The 10⁴-state diffusion problem under ode15s, its derivatives declared tridiagonal: the Jacobian takes
/// three evaluations (columns i, i + 3, ... share no row) and is factored as a band matrix. From
/// u_i(0) = sin(π x_i) the semi-discrete system's exact solution is u_i(t) = e^{λt} sin(π x_i) with
/// λ = −(4/h²) sin²(πh/2) (sin(π x) is an eigenvector of the second-difference matrix); at t = 0.1 the
/// computed solution agrees to the tolerance.
#[test]
fn ode15s_solves_ten_thousand_diffusion_states_with_three_evaluations_per_jacobian() {
    let h = 1.0 / (N as f64 + 1.0);
    let x0: Vec<f64> = (1..=N)
        .map(|i| (std::f64::consts::PI * i as f64 * h).sin())
        .collect();
    let pattern: Vec<(usize, usize)> = (0..N)
        .flat_map(|i| [i.checked_sub(1), Some(i), (i + 1 < N).then_some(i + 1)])
        .zip((0..N).flat_map(|i| [i, i, i]))
        .filter_map(|(j, i)| j.map(|j| (i, j)))
        .collect();
    let model = ode_model_sparse(&x0, diffusion, Some(pattern)).unwrap();
    let mut ctx = Context::new(&model);
    let opts = SimOptions {
        stop_time: 0.1,
        solver: variable(Method::Ode15s, 1e-6, 1e-9),
        output_interval: Some(0.1),
        ..SimOptions::default()
    };
    let out = simulate(&model, &mut ctx, &opts, &mut ());
    assert!(out.error.is_none(), "{:?}", out.error);
    let s = out.stats;
    assert!(s.jacobians >= 1);
    assert_eq!(s.jacobian_evals, 3 * s.jacobians, "{s:?}");
    let lambda = -4.0 / (h * h) * (std::f64::consts::PI * h / 2.0).sin().powi(2);
    let rec = ctx.recording();
    let mut worst: f64 = 0.0;
    for i in (0..N).step_by(97) {
        let u = rec.column(&format!("ode.x[{i}]")).unwrap();
        let exact = (lambda * 0.1).exp() * x0[i];
        worst = worst.max((u[1] - exact).abs());
    }
    assert!(worst < 2e-5, "largest error {worst}, {s:?}");
}

/// Points per side of the 2-D diffusion grid.
const M: usize = 40;

/// Where grid point `k` (row-major) is stored: a fixed scrambling (k · 7919 mod M², 7919 prime to M²), so
/// the Jacobian in the states' own order has no narrow band.
fn scrambled(k: usize) -> usize {
    (k * 7919) % (M * M)
}

/// The heat equation u_t = u_xx + u_yy on the unit square, u = 0 on the edges, by the five-point stencil
/// on M × M interior points, the states stored scrambled.
fn diffusion_2d(_t: f64, u: &[f64], du: &mut [f64]) {
    let h = 1.0 / (M as f64 + 1.0);
    let k = 1.0 / (h * h);
    let at = |a: isize, b: isize| {
        if a < 0 || b < 0 || a >= M as isize || b >= M as isize {
            0.0
        } else {
            u[scrambled(a as usize * M + b as usize)]
        }
    };
    for a in 0..M as isize {
        for b in 0..M as isize {
            let c = at(a, b);
            du[scrambled(a as usize * M + b as usize)] =
                k * (at(a - 1, b) + at(a + 1, b) + at(a, b - 1) + at(a, b + 1) - 4.0 * c);
        }
    }
}

/// The 2-D diffusion problem with its states scrambled: its declared five-point sparsity has a band of
/// nearly the whole matrix in the states' own order, so the solver reorders them (reverse Cuthill–McKee)
/// to a band of about one grid side and factors that band. From u(0) = sin(πx) sin(πy) the semi-discrete
/// solution is e^{λt} u(0) with λ = −(8/h²) sin²(πh/2) (an eigenvector of the five-point Laplacian); at
/// t = 0.05 the computed solution agrees to the tolerance.
#[test]
fn ode15s_reorders_a_scrambled_grid_into_a_band() {
    let h = 1.0 / (M as f64 + 1.0);
    let pi = std::f64::consts::PI;
    let mut x0 = vec![0.0; M * M];
    for a in 0..M {
        for b in 0..M {
            x0[scrambled(a * M + b)] =
                (pi * (a + 1) as f64 * h).sin() * (pi * (b + 1) as f64 * h).sin();
        }
    }
    let mut pattern = Vec::new();
    for a in 0..M as isize {
        for b in 0..M as isize {
            let i = scrambled(a as usize * M + b as usize);
            for (da, db) in [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)] {
                let (p, q) = (a + da, b + db);
                if p >= 0 && q >= 0 && p < M as isize && q < M as isize {
                    pattern.push((i, scrambled(p as usize * M + q as usize)));
                }
            }
        }
    }
    let model = ode_model_sparse(&x0, diffusion_2d, Some(pattern)).unwrap();
    let info = glide_core::solver::jacobian_info(&model);
    assert!(info.reordered && info.banded, "{info:?}");
    assert!(info.band.0 <= 2 * M && info.band.1 <= 2 * M, "{info:?}");
    let mut ctx = Context::new(&model);
    let opts = SimOptions {
        stop_time: 0.05,
        solver: variable(Method::Ode15s, 1e-6, 1e-9),
        output_interval: Some(0.05),
        ..SimOptions::default()
    };
    let out = simulate(&model, &mut ctx, &opts, &mut ());
    assert!(out.error.is_none(), "{:?}", out.error);
    let lambda = -8.0 / (h * h) * (pi * h / 2.0).sin().powi(2);
    let rec = ctx.recording();
    let mut worst: f64 = 0.0;
    for i in (0..M * M).step_by(37) {
        let u = rec.column(&format!("ode.x[{i}]")).unwrap();
        worst = worst.max((u[1] - (lambda * 0.05).exp() * x0[i]).abs());
    }
    assert!(worst < 1e-5, "largest error {worst}, {:?}", out.stats);
}
