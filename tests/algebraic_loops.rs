//! Algebraic loops solved: diagrams with loops of direct-feedthrough connections opted in with
//! `algebraic_loops: "solve"`, run by the real CLI, against their closed-form solutions; and the errors
//! when they are not opted in or cannot be solved.

#[path = "common/diagrams.rs"]
mod diagrams;
use diagrams::{columns, run_text as run, text};

/// y = u − k y closes a loop through Sum and Gain; its solution is y = u / (1 + k), here sin t / 4.
#[test]
fn a_linear_loop_gives_its_closed_form() {
    let (o, out) = run(
        "linear",
        r#"Diagram(stop_time: 2.0, algebraic_loops: "solve",
        blocks: { "u": Sine(), "sum": Sum(signs: "+-"), "k": Gain(k: 3.0), "out": Scope() },
        connections: [("u", "sum.in1"), ("sum", "k"), ("k", "sum.in2"), ("sum", "out")])"#,
    );
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("out.csv"));
    let worst = c[0]
        .iter()
        .zip(&c[1])
        .map(|(t, y)| (y - t.sin() / 4.0).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "largest error {worst}");
}

/// y = u − y³ (a Fcn cubing on the loop): every logged y satisfies y + y³ = u = 2 sin t to 1e-9, and at
/// u = 2 the root is y = 1.
#[test]
fn a_nonlinear_loop_satisfies_its_equation() {
    let (o, out) = run(
        "cubic",
        r#"Diagram(stop_time: 3.0, algebraic_loops: "solve",
        blocks: { "u": Sine(amplitude: 2.0), "sum": Sum(signs: "+-"), "cube": Fcn(expr: "u^3"),
                  "out": Scope(inputs: 2) },
        connections: [("u", ["sum.in1", "out.in2"]), ("sum", "cube"), ("cube", "sum.in2"), ("sum", "out.in1")])"#,
    );
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("out.csv"));
    let worst = c[1]
        .iter()
        .zip(&c[2])
        .map(|(y, u)| (y + y * y * y - u).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "largest residual {worst}");
    // At t = π/2 (u = 2) the root of y³ + y − 2 is 1.
    let i = c[0]
        .iter()
        .position(|t| (t - std::f64::consts::FRAC_PI_2).abs() < 2e-3)
        .unwrap();
    assert!(
        (c[1][i] - 1.0).abs() < 1e-5,
        "y = {} at t = {}",
        c[1][i],
        c[0][i]
    );
}

/// atan y = c closed as a loop (y = c + y − atan y), c stepping from 1.4 to 0 at t = 1: the root is
/// tan c, 5.797 883 715 then 0. From the first root, Newton's plain iteration for the second diverges
/// (5.8 → −42.7 → 2775 → ...); the line search and the Levenberg–Marquardt fallback bring it home.
#[test]
fn a_loop_where_plain_newton_diverges_is_solved_by_the_globalised_iteration() {
    let (o, out) = run(
        "atan",
        r#"Diagram(stop_time: 2.0, algebraic_loops: "solve", output: (interval: 0.5),
        blocks: { "c": Step(time: 1.0, before: 1.4, after: 0.0), "sum": Sum(signs: "++"),
                  "f": Fcn(expr: "u[0] - atan(u[0])"), "out": Scope() },
        connections: [("c", "sum.in1"), ("f", "sum.in2"), ("sum", ["f", "out"])])"#,
    );
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("out.csv"));
    for (t, y) in c[0].iter().zip(&c[1]) {
        let want = if *t < 1.0 { 1.4f64.tan() } else { 0.0 };
        assert!((y - want).abs() < 1e-8, "t = {t}: y = {y}, want {want}");
    }
}

/// A loop feeding dynamics: y = x − 0.5 y, x' = −y, so y = x / 1.5 and x = e^(−t/1.5) from x(0) = 1.
#[test]
fn a_loop_inside_the_dynamics_integrates_to_the_closed_form() {
    let (o, out) = run(
        "dynamics",
        r#"Diagram(stop_time: 3.0, algebraic_loops: "solve", solver: (method: "ode45", rel_tol: 1e-10, abs_tol: 1e-12),
        blocks: { "x": Integrator(initial: 1.0), "sum": Sum(signs: "+-"), "half": Gain(k: 0.5),
                  "neg": Gain(k: -1.0), "out": Scope() },
        connections: [("x", ["sum.in1", "out"]), ("sum", ["half", "neg"]), ("half", "sum.in2"), ("neg", "x")])"#,
    );
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("out.csv"));
    let worst = c[0]
        .iter()
        .zip(&c[1])
        .map(|(t, x)| (x - (-t / 1.5).exp()).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-8, "largest error {worst}");
}

/// Without opting in, the loop is an error that names its blocks and says how to solve it; a wrong
/// `algebraic_loops` value is an error at its position; a loop without a solution (y = y + 1) fails at
/// run time naming the loop, with the rows computed before kept.
#[test]
fn loops_not_opted_in_or_without_a_solution_are_errors() {
    let loop_diagram = |extra: &str| {
        format!(
            r#"Diagram(stop_time: 1.0, {extra}
            blocks: {{ "u": Sine(), "sum": Sum(signs: "+-"), "k": Gain(k: 3.0), "out": Scope() }},
            connections: [("u", "sum.in1"), ("sum", "k"), ("k", "sum.in2"), ("sum", "out")])"#
        )
    };
    let (o, _) = run("not-opted", &loop_diagram(""));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("algebraic loop") && t.contains("algebraic_loops: \"solve\""),
        "{t}"
    );
    let (o, _) = run("bad-value", &loop_diagram(r#"algebraic_loops: "maybe","#));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("must be \"solve\" or \"error\""),
        "{}",
        text(&o)
    );
    let (o, out) = run(
        "no-solution",
        r#"Diagram(stop_time: 1.0, algebraic_loops: "solve",
        blocks: { "one": Constant(value: 1.0), "sum": Sum(signs: "++"), "out": Scope() },
        connections: [("one", "sum.in1"), ("sum", "sum.in2"), ("sum", "out")])"#,
    );
    assert!(!o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("algebraic loop through sum did not converge"),
        "{t}"
    );
    assert!(out.join("summary.json").exists(), "{t}");
}
