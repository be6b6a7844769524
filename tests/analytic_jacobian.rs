//! The implicit solvers' exact Jacobian from the blocks' tangents: a stiff linear model built twice (from
//! Integrators, Sums and Gains, and as one StateSpace), run by the real CLI under ode15s, ode23s and
//! ode1be with the analytic Jacobian (the default) and with finite differences, against the closed form.

use std::path::{Path, PathBuf};

#[path = "common/diagrams.rs"]
mod diagrams;

/// Runs diagram `text`; gives its output directory and `summary.json`.
fn run(tag: &str, text: &str) -> (PathBuf, serde_json::Value) {
    let (o, out) = diagrams::run_text(&format!("jac-{tag}"), text);
    assert!(o.status.success(), "{tag}: {}", diagrams::text(&o));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    (out, serde_json::from_str(&summary).unwrap())
}

/// x1' = −x1 + 1, x2' = 10⁴ (x1 − x2) from 0, twice: from blocks and as `StateSpace`.
fn diagram(solver: &str) -> String {
    format!(
        r#"Diagram(stop_time: 2.0, solver: {solver}, output: (interval: 0.01),
        blocks: {{
            "one": Constant(value: 1.0),
            "e1": Sum(signs: "+-"), "x1": Integrator(),
            "e2": Sum(signs: "+-"), "k": Gain(k: 1e4), "x2": Integrator(),
            "ss": StateSpace(A: [[-1.0, 0.0], [1e4, -1e4]], B: [[1.0], [0.0]], C: [[1.0, 0.0], [0.0, 1.0]]),
            "scope": Scope(inputs: 3),
        }},
        connections: [("one", ["e1.in1", "ss"]), ("x1", ["e1.in2", "e2.in1", "scope.in1"]), ("e1", "x1"),
            ("x2", ["e2.in2", "scope.in2"]), ("e2", "k"), ("k", "x2"), ("ss", "scope.in3")])"#
    )
}

/// The closed form: x1 = 1 − e^(−t), x2 = 1 − c e^(−t) + (c − 1) e^(−10⁴ t), c = 10⁴ / (10⁴ − 1).
fn exact(t: f64) -> (f64, f64) {
    let c = 1e4 / (1e4 - 1.0);
    (
        1.0 - (-t).exp(),
        1.0 - c * (-t).exp() + (c - 1.0) * (-1e4 * t).exp(),
    )
}

/// The largest error of both builds of the model against the closed form.
fn worst(out: &Path) -> f64 {
    let csv = std::fs::read_to_string(out.join("scope.csv")).unwrap();
    let mut w: f64 = 0.0;
    for l in csv.lines().skip(1) {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let (a, b) = exact(v[0]);
        for (got, want) in [(v[1], a), (v[2], b), (v[3], a), (v[4], b)] {
            w = w.max((got - want).abs());
        }
    }
    w
}

/// Every block on the derivatives' paths gives its tangent, so no derivative evaluation is spent on a
/// Jacobian (ode23s: one per Jacobian, for ∂f/∂t); with `analytic_jacobian: false` the same runs form
/// them by finite differences. Both agree with the closed form to the tolerance.
#[test]
fn linear_blocks_give_an_exact_jacobian_without_derivative_evaluations() {
    for (method, opts, tol) in [
        ("ode15s", r#"rel_tol: 1e-7, abs_tol: 1e-9"#, 1e-5),
        ("ode23s", r#"rel_tol: 1e-6, abs_tol: 1e-9"#, 1e-4),
        ("ode1be", r#"step: 1e-4"#, 1e-3),
    ] {
        let (out, s) = run(
            method,
            &diagram(&format!(r#"(method: "{method}", {opts})"#)),
        );
        let jacobians = s["jacobians"].as_u64().unwrap();
        assert!(jacobians >= 1, "{method}: {s}");
        let per = if method == "ode23s" { jacobians } else { 0 };
        assert_eq!(s["jacobian_evals"].as_u64().unwrap(), per, "{method}: {s}");
        let w = worst(&out);
        assert!(w < tol, "{method}: largest error {w}");

        let (out, s) = run(
            &format!("{method}-fd"),
            &diagram(&format!(
                r#"(method: "{method}", {opts}, analytic_jacobian: false)"#
            )),
        );
        let jacobians = s["jacobians"].as_u64().unwrap();
        assert!(
            s["jacobian_evals"].as_u64().unwrap() >= 2 * jacobians,
            "{method} fd: {s}"
        );
        let w = worst(&out);
        assert!(w < tol, "{method} fd: largest error {w}");
    }
}

/// A block without a tangent on the path (a Fcn) makes the whole Jacobian finite differences.
#[test]
fn a_block_without_a_tangent_falls_back_to_finite_differences() {
    let text = diagram(r#"(method: "ode15s", rel_tol: 1e-7, abs_tol: 1e-9)"#)
        .replace(r#""k": Gain(k: 1e4)"#, r#""k": Fcn(expr: "1e4 * u[0]")"#);
    let (out, s) = run("fcn", &text);
    assert!(s["jacobian_evals"].as_u64().unwrap() > 0, "{s}");
    assert!(worst(&out) < 1e-5);
}
