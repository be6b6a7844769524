//! Enabled, triggered and enabled-and-triggered subsystems and the Merge block, run by the real CLI,
//! against their closed-form answers (the measure of the time enabled, the last trigger time, the count
//! of edges), and the errors a malformed conditional subsystem gets.

use std::f64::consts::PI;

#[path = "common/diagrams.rs"]
mod diagrams;
use diagrams::{columns, run_files as run, text};

/// The largest |y(t) − f(t)| over the logged rows, skipping rows within `gap` of a switching time in
/// `switches` (where either side is right).
fn worst(
    c: &[Vec<f64>],
    col: usize,
    f: &dyn Fn(f64) -> f64,
    switches: &dyn Fn(f64) -> bool,
) -> f64 {
    c[0].iter()
        .zip(&c[col])
        .filter(|(t, _)| !switches(**t))
        .map(|(t, y)| (y - f(*t)).abs())
        .fold(0.0, f64::max)
}

/// An integrator of 1 inside an enabled subsystem, its enable port's `states` and its Outport's
/// `when_disabled` set by variables.
const INTEGRATOR_SUB: &str = r#"Diagram(
    variables: { "states": "held", "out": "held", "init": 0.0 },
    blocks: {
        "on": EnablePort(states: Var("states")),
        "one": Constant(value: 1.0),
        "x": Integrator(),
        "y": Outport(initial: Var("init"), when_disabled: Var("out")),
    },
    connections: [("one", "x"), ("x", "y")],
)"#;

/// A top diagram enabling `sub.ron` with a 2 s pulse high for its first second, under `solver`.
fn enabled_top(sub_vars: &str, solver: &str) -> String {
    format!(
        r#"Diagram(stop_time: 7.0, solver: {solver}, output: (interval: 0.01),
        blocks: {{
            "pulse": Pulse(period: 2.0, width: 50.0, amplitude: 1.0),
            "sub": Subsystem(file: "sub.ron"{sub_vars}),
            "scope": Scope(),
        }},
        connections: [("pulse", "sub.on"), ("sub.y", "scope")])"#
    )
}

/// Near a switch of the 2 s pulse (every whole second).
fn near_whole(t: f64) -> bool {
    (t - t.round()).abs() < 1e-9
}

/// States held: the output is the time enabled so far, ⌊t/2⌋ + min(t mod 2, 1), held while disabled.
#[test]
fn an_enabled_integrator_holds_its_state_while_disabled() {
    let enabled = |t: f64| (t / 2.0).floor() + (t % 2.0).min(1.0);
    for solver in [
        r#"(method: "ode45", rel_tol: 1e-9, abs_tol: 1e-12)"#,
        r#"(method: "ode15s", rel_tol: 1e-9, abs_tol: 1e-12)"#,
        r#"(method: "rk4", step: 0.001)"#,
    ] {
        let (o, out) = run(
            "held",
            &[
                ("sub.ron", INTEGRATOR_SUB),
                ("d.ron", &enabled_top("", solver)),
            ],
        );
        assert!(o.status.success(), "{solver}: {}", text(&o));
        let c = columns(&out.join("scope.csv"));
        let w = worst(&c, 1, &enabled, &near_whole);
        assert!(w < 1e-6, "{solver}: largest error {w}");
        // 7 s: 4 enabled seconds (0-1, 2-3, 4-5, 6-7).
        assert!((c[1].last().unwrap() - 4.0).abs() < 1e-6, "{solver}");
    }
}

/// States reset on enabling: the output restarts from 0 at each enable, t mod 2 while enabled, and holds
/// 1 while disabled.
#[test]
fn an_enabled_integrator_with_reset_states_restarts_at_each_enable() {
    let (o, out) = run(
        "reset",
        &[
            ("sub.ron", INTEGRATOR_SUB),
            (
                "d.ron",
                &enabled_top(
                    r#", states: "reset""#,
                    r#"(method: "ode45", rel_tol: 1e-9, abs_tol: 1e-12)"#,
                ),
            ),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("scope.csv"));
    let w = worst(&c, 1, &|t| (t % 2.0).min(1.0), &near_whole);
    assert!(w < 1e-6, "largest error {w}");
}

/// Outputs reset on disabling: while disabled the output is the Outport's initial value, −1.
#[test]
fn an_enabled_subsystems_output_resets_to_its_initial_value_while_disabled() {
    let (o, out) = run(
        "outreset",
        &[
            ("sub.ron", INTEGRATOR_SUB),
            (
                "d.ron",
                &enabled_top(
                    r#", out: "reset", init: -1.0"#,
                    r#"(method: "ode45", rel_tol: 1e-9, abs_tol: 1e-12)"#,
                ),
            ),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("scope.csv"));
    let f = |t: f64| {
        if t % 2.0 < 1.0 {
            (t / 2.0).floor() + t % 2.0
        } else {
            -1.0
        }
    };
    let w = worst(&c, 1, &f, &near_whole);
    assert!(w < 1e-6, "largest error {w}");
}

/// An enabled subsystem inside an enabled subsystem whose own enable is always on runs only while the
/// outer one is enabled: the same time-enabled answer as one level.
#[test]
fn a_nested_enabled_subsystem_runs_only_while_its_parent_is_enabled() {
    let outer = r#"Diagram(
        blocks: {
            "on": EnablePort(),
            "always": Constant(value: 1.0),
            "inner": Subsystem(file: "sub.ron"),
            "y": Outport(),
        },
        connections: [("always", "inner.on"), ("inner.y", "y")],
    )"#;
    let top = r#"Diagram(stop_time: 7.0, solver: (method: "ode45", rel_tol: 1e-9, abs_tol: 1e-12),
        output: (interval: 0.01),
        blocks: {
            "pulse": Pulse(period: 2.0, width: 50.0, amplitude: 1.0),
            "outer": Subsystem(file: "outer.ron"),
            "scope": Scope(),
        },
        connections: [("pulse", "outer.on"), ("outer.y", "scope")])"#;
    let (o, out) = run(
        "nested",
        &[
            ("sub.ron", INTEGRATOR_SUB),
            ("outer.ron", outer),
            ("d.ron", top),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("scope.csv"));
    let w = worst(
        &c,
        1,
        &|t| (t / 2.0).floor() + (t % 2.0).min(1.0),
        &near_whole,
    );
    assert!(w < 1e-6, "largest error {w}");
}

/// A sample-and-hold triggered by sin(t + 0.5): the output is the clock's value at the last trigger.
/// Rising edges fall at 2πk − 0.5, falling ones at (2k + 1)π − 0.5, either at πk − 0.5 (k ≥ 1); before
/// the first, the Outport's initial value −1.
#[test]
fn a_triggered_sample_and_hold_keeps_the_time_of_the_last_edge() {
    let sub = r#"Diagram(
        variables: { "edge": "rising" },
        blocks: {
            "trig": TriggerPort(edge: Var("edge")),
            "u": Inport(),
            "y": Outport(initial: -1.0),
        },
        connections: [("u", "y")],
    )"#;
    let cases: [(&str, f64, f64); 3] = [
        ("rising", 2.0 * PI, -0.5),
        ("falling", 2.0 * PI, PI - 0.5),
        ("either", PI, -0.5),
    ];
    for (edge, period, offset) in cases {
        let top = format!(
            r#"Diagram(stop_time: 20.0, solver: (method: "ode45", rel_tol: 1e-8, abs_tol: 1e-10),
            output: (interval: 0.01),
            blocks: {{
                "clock": Clock(),
                "s": Sine(phase: 0.5),
                "sh": Subsystem(file: "sub.ron", edge: "{edge}"),
                "scope": Scope(),
            }},
            connections: [("clock", "sh.u"), ("s", "sh.trig"), ("sh.y", "scope")])"#
        );
        let (o, out) = run("trig", &[("sub.ron", sub), ("d.ron", &top)]);
        assert!(o.status.success(), "{edge}: {}", text(&o));
        let c = columns(&out.join("scope.csv"));
        let last = |t: f64| {
            let k = ((t - offset) / period).floor();
            let te = offset + k * period;
            if te <= 1e-12 { -1.0 } else { te }
        };
        let near = |t: f64| {
            let r = (t - offset) / period;
            (r - r.round()).abs() * period < 1e-3
        };
        let w = worst(&c, 1, &last, &near);
        assert!(w < 1e-6, "{edge}: largest error {w}");
    }
}

/// A counter in a triggered subsystem (a UnitDelay inheriting the trigger's rate, plus one): it counts the
/// rising edges of a 1 s pulse, at t = 1, 2, ... (its rise at the start is no edge), ⌊t⌋ by time t. With
/// an enable from a 4 s pulse high for its first 2 s as well, only the edges at t = 1, 4, 5, 8, 9 count.
#[test]
fn a_triggered_counter_counts_edges_and_an_enable_gates_them() {
    let sub = |enabled: bool| {
        format!(
            r#"Diagram(
            blocks: {{
                {}
                "trig": TriggerPort(),
                "one": Constant(value: 1.0),
                "z": UnitDelay(sample_time: -1),
                "add": Sum(signs: "++"),
                "y": Outport(),
            }},
            connections: [("one", "add.in1"), ("z", "add.in2"), ("add", ["z", "y"])],
        )"#,
            if enabled {
                r#""on": EnablePort(),"#
            } else {
                ""
            }
        )
    };
    let top = |enabled: bool| {
        format!(
            r#"Diagram(stop_time: 9.5, output: (interval: 0.01),
            blocks: {{
                "edges": Pulse(period: 1.0, width: 50.0),
                "gate": Pulse(period: 4.0, width: 50.0),
                "count": Subsystem(file: "sub.ron"),
                "scope": Scope(),
            }},
            connections: [("edges", "count.trig"), {} ("count.y", "scope")])"#,
            if enabled {
                r#"("gate", "count.on"),"#
            } else {
                ""
            }
        )
    };
    let (o, out) = run("count", &[("sub.ron", &sub(false)), ("d.ron", &top(false))]);
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("scope.csv"));
    let w = worst(&c, 1, &|t: f64| t.floor(), &near_whole);
    assert_eq!(w, 0.0, "counter off by {w}");

    let (o, out) = run("gated", &[("sub.ron", &sub(true)), ("d.ron", &top(true))]);
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("scope.csv"));
    let counted = |t: f64| {
        [1.0, 4.0, 5.0, 8.0, 9.0]
            .iter()
            .filter(|&&e| e <= t)
            .count() as f64
    };
    let w = worst(&c, 1, &counted, &near_whole);
    assert_eq!(w, 0.0, "gated counter off by {w}");
}

/// Two enabled subsystems with complementary enables (sin(t + 0.3) and its negative) into a Merge: the
/// merged signal is +1 where the sine is positive and −1 where it is negative, although both subsystems
/// hold their output.
#[test]
fn merge_passes_the_subsystem_that_ran_last() {
    let sub = r#"Diagram(
        variables: { "v": 1.0 },
        blocks: { "on": EnablePort(), "c": Constant(value: Var("v")), "y": Outport() },
        connections: [("c", "y")],
    )"#;
    let top = r#"Diagram(stop_time: 10.0, solver: (method: "ode45", rel_tol: 1e-8, abs_tol: 1e-10),
        output: (interval: 0.01),
        blocks: {
            "s": Sine(phase: 0.3),
            "neg": Gain(k: -1.0),
            "pos": Subsystem(file: "sub.ron", v: 1.0),
            "minus": Subsystem(file: "sub.ron", v: -1.0),
            "m": Merge(initial: 0.0),
            "scope": Scope(inputs: 3),
        },
        connections: [
            ("s", ["neg", "pos.on"]), ("neg", "minus.on"),
            ("pos.y", ["m.in1", "scope.in2"]), ("minus.y", ["m.in2", "scope.in3"]), ("m", "scope.in1"),
        ])"#;
    let (o, out) = run("merge", &[("sub.ron", sub), ("d.ron", top)]);
    assert!(o.status.success(), "{}", text(&o));
    let c = columns(&out.join("scope.csv"));
    let near_kpi = |t: f64| {
        let r = (t + 0.3) / PI;
        (r - r.round()).abs() * PI < 1e-3
    };
    let w = worst(&c, 1, &|t: f64| (t + 0.3).sin().signum(), &near_kpi);
    assert_eq!(w, 0.0, "merge off by {w}");
    // Each subsystem holds its value while disabled: both read 1 and −1 throughout after they first ran.
    assert!(c[2].iter().all(|&v| v == 1.0), "pos holds 1");
    let after_pi: Vec<f64> = c[0]
        .iter()
        .zip(&c[3])
        .filter(|(t, _)| **t > PI - 0.3 + 1e-3)
        .map(|(_, v)| *v)
        .collect();
    assert!(after_pi.iter().all(|&v| v == -1.0), "minus holds -1");
}

/// Malformed conditional subsystems: each error names the file and the block.
#[test]
fn malformed_conditional_subsystems_are_reported() {
    let cases: [(&str, &str, &str, &str); 4] = [
        (
            "continuous",
            r#"Diagram(blocks: { "t": TriggerPort(), "u": Inport(), "x": Integrator(), "y": Outport() },
            connections: [("u", "x"), ("x", "y")])"#,
            r#"("s", "sub.t"), ("s", "sub.u")"#,
            "has continuous states, but triggered subsystem `sub` runs only at its triggers",
        ),
        (
            "twice",
            r#"Diagram(blocks: { "a": EnablePort(), "b": EnablePort(), "u": Inport(), "y": Outport() },
            connections: [("u", "y")])"#,
            r#"("s", "sub.a"), ("s", "sub.u")"#,
            "a subsystem has at most one `EnablePort`",
        ),
        (
            "plain",
            r#"Diagram(blocks: { "u": Inport(), "y": Outport(initial: 2.0) }, connections: [("u", "y")])"#,
            r#"("s", "sub.u")"#,
            "apply only to an Outport of an enabled or triggered subsystem",
        ),
        (
            "badedge",
            r#"Diagram(blocks: { "t": TriggerPort(edge: "up"), "u": Inport(), "y": Outport() },
            connections: [("u", "y")])"#,
            r#"("s", "sub.t"), ("s", "sub.u")"#,
            "must be one of rising, falling, either",
        ),
    ];
    for (tag, sub, links, want) in cases {
        let top = format!(
            r#"Diagram(stop_time: 1.0, blocks: {{ "s": Sine(), "sub": Subsystem(file: "sub.ron"), "k": Scope() }},
            connections: [{links}, ("sub.y", "k")])"#
        );
        let (o, _) = run(tag, &[("sub.ron", sub), ("d.ron", &top)]);
        let msg = text(&o);
        assert!(!o.status.success(), "{tag}: should fail");
        assert!(msg.contains(want), "{tag}: {msg}");
        assert!(msg.contains("sub.ron:"), "{tag}: names the file: {msg}");
    }
    // A port block of a conditional subsystem belongs in a subsystem file.
    let (o, _) = run(
        "top",
        &[(
            "d.ron",
            r#"Diagram(blocks: { "e": EnablePort(), "s": Sine() }, connections: [("s", "e")])"#,
        )],
    );
    assert!(!o.status.success());
    assert!(
        text(&o).contains("belong in a subsystem file"),
        "{}",
        text(&o)
    );
}
