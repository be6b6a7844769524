//! The paper's experiment end to end: the circle under PID and under computed torque, both loaded from
//! `diagrams/` (swapping the controller is a RON-only change), with the tracking targets asserted, the
//! platform checked against the forward kinematics of the measured sliders, and the actuators' energy
//! balance closed.

use std::path::{Path, PathBuf};

use glide::core::{Context, Method, Metric, simulate};
use glide::diagram::{LoadOptions, Loaded, load_file, load_str};

fn diagrams() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams")
}

fn load(name: &str) -> Loaded {
    let reg = glide::registry().unwrap();
    load_file(&diagrams().join(name), &reg, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{}", e.render()))
}

/// A diagram from `text` (a shipped one edited, or one written here), its files resolved in `diagrams/`.
fn load_text(name: &str, text: &str) -> Loaded {
    let reg = glide::registry().unwrap();
    load_str(name, text, &diagrams(), &reg, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{}", e.render()))
}

/// Runs `l` for `stop` s; returns the context and the metrics by name.
fn run(l: &Loaded, stop: f64) -> (Context, Vec<(String, Metric)>) {
    let mut o = l.options;
    o.stop_time = stop;
    let mut ctx = Context::new(&l.model);
    let out = simulate(&l.model, &mut ctx, &o, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let m = ctx
        .metrics(&l.model)
        .into_iter()
        .map(|(_, n, m)| (n, m))
        .collect();
    (ctx, m)
}

fn number(m: &[(String, Metric)], name: &str) -> f64 {
    match m.iter().find(|(n, _)| n == name) {
        Some((_, Metric::Number(x))) => *x,
        other => panic!("{name}: {other:?}"),
    }
}

#[test]
fn pid_meets_two_millimetres_and_computed_torque_is_five_times_better() {
    // 4 s: the start transient (errors count from 1 s) and more than half a revolution of the circle.
    let (_, pid) = run(&load("isoglide3_circle.ron"), 4.0);
    let (_, ctc) = run(&load("isoglide3_circle_ctc.ron"), 4.0);
    let (e_pid, e_ctc) = (number(&pid, "max_error_m"), number(&ctc, "max_error_m"));
    eprintln!(
        "max error after 1 s: PID {e_pid:e} m, computed torque {e_ctc:e} m, ratio {:.1}",
        e_pid / e_ctc
    );
    assert!(e_pid <= 2e-3, "PID max tracking error {e_pid} m > 2 mm");
    assert!(
        e_ctc * 5.0 <= e_pid,
        "computed torque {e_ctc} m is not 5x better than PID {e_pid} m"
    );
    // Sanity of the figures: a real error (encoder resolution 5 µm), no saturation, closed loops.
    assert!(
        e_ctc > 1e-7,
        "an error that small means the loop is not closed through the sensors"
    );
    assert!(matches!(
        pid.iter().find(|(n, _)| n == "saturated"),
        Some((_, Metric::Flag(false)))
    ));
    assert!(number(&pid, "constraint_residual_m") <= 1e-10);
    assert!(number(&pid, "rms_error_m") <= e_pid);
}

#[test]
fn the_diagrams_solver_at_the_controllers_period_gives_the_figures_of_a_twenty_times_finer_rk4_step()
 {
    // The circle diagrams run Kutta's third-order rule at 1 ms, the controllers' period. The reference is
    // the same diagram under rk4 at 0.05 ms. The encoders' quantisation is taken out (2·10⁹ counts per
    // revolution): with it, the figures jump between neighbouring count sequences by more than any solver
    // error (docs/isoglide3.md, "Choosing the solver"). Measured over these 3 s: the maximum and RMS errors
    // within 3.2e-6 and 4.4e-6 of the reference, the peak forces within 1.7 % (the z peak, in the start
    // transient, within 0.45 %; rk4 at 1 ms: 0.36 %). rk4 at 1 ms, the second method, gives the same errors
    // to 1.3e-7 and the same peak forces to 8.3e-4. Heun's method at 1 ms is 9 %
    // off in the z peak force: after each voltage step the current settles with τ = 0.27 ms, and its two
    // samples per step (weights 1/2, 1/2) miss that transient's impulse; kutta3 and rk4 weight the step's
    // start, middle and end 1/6, 4/6, 1/6.
    let l0 = load("isoglide3_circle.ron");
    assert_eq!(l0.options.solver.method, Method::Kutta3);
    assert_eq!(l0.options.solver.step, Some(1e-3));
    let text = std::fs::read_to_string(diagrams().join("isoglide3_circle.ron"))
        .unwrap()
        .replacen(
            "Encoder(counts_per_rev: 2000,",
            "Encoder(counts_per_rev: 2e9,",
            1,
        );
    let figures = |method: Method, step: f64| {
        let mut l = load_text("fine.ron", &text);
        l.options.solver.method = method;
        l.options.solver.step = Some(step);
        let (_, m) = run(&l, 3.0);
        let peaks = match m.iter().find(|(n, _)| n == "peak_force_n") {
            Some((_, Metric::Vector(v))) => v.clone(),
            other => panic!("peak_force_n: {other:?}"),
        };
        (number(&m, "max_error_m"), number(&m, "rms_error_m"), peaks)
    };
    let coarse = figures(Method::Kutta3, 1e-3);
    let rk4 = figures(Method::Rk4, 1e-3);
    let fine = figures(Method::Rk4, 5e-5);
    eprintln!("kutta3 1 ms {coarse:?}\nrk4 1 ms {rk4:?}\nrk4 0.05 ms {fine:?}");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(
        rel(coarse.0, fine.0) < 1e-5,
        "max error {coarse:?} vs {fine:?}"
    );
    assert!(
        rel(coarse.1, fine.1) < 1e-5,
        "RMS error {coarse:?} vs {fine:?}"
    );
    for k in 0..3 {
        assert!(
            rel(coarse.2[k], fine.2[k]) < 2e-2,
            "peak force {k}: {coarse:?} vs {fine:?}"
        );
        assert!(
            rel(coarse.2[k], rk4.2[k]) < 2e-3,
            "peak force {k}: kutta3 {coarse:?} vs rk4 {rk4:?}"
        );
    }
    assert!(
        rel(coarse.2[2], fine.2[2]) < 1e-2,
        "z peak force: {coarse:?} vs {fine:?}"
    );
    assert!(rel(coarse.0, rk4.0) < 1e-4 && rel(coarse.1, rk4.1) < 1e-4);
}

#[test]
fn the_platform_equals_the_forward_kinematics_of_the_measured_sliders() {
    // At each 1 ms sample the encoders read the sliders at that instant, floor-quantised to 5 µm
    // (10 mm lead / 2000 counts), and P = d (eq. 10): FK of the readings is the platform minus [0, 5 µm).
    let l = load("isoglide3_circle.ron");
    let (ctx, _) = run(&l, 2.0);
    let rec = ctx.recording();
    let res = 0.01 / 2000.0;
    let mut n = 0;
    for k in 0..3 {
        let fk = rec.column(&format!("fk.p[{k}]")).unwrap();
        let p = rec.column(&format!("platform.y[{k}]")).unwrap();
        for (a, b) in fk.iter().zip(&p) {
            let d = b - a;
            assert!(
                (-1e-9..res + 1e-9).contains(&d),
                "axis {k}: platform {b} vs FK(encoders) {a}"
            );
            n += 1;
        }
    }
    assert_eq!(n, 3 * 2001);
}

#[test]
fn the_actuators_energy_balance_closes() {
    // Electrical input ∫V·i = mechanical work ∫F·v + copper ∫R i² + friction ∫τf ω + screw losses
    // ∫(kt i − τf) ω − F v + the inductors' ½ L i², every term computed here from the motors' outputs and
    // the RE 40 data (R = 0.299 Ω, L = 0.082 mH, kt = 0.0302 N·m/A, friction 2.7e-6 ω + 2e-3 tanh ω).
    let text = std::fs::read_to_string(diagrams().join("isoglide3_circle.ron")).unwrap();
    let fric = |w: &str| format!("(2.7e-6*{w}+2e-3*tanh({w}))");
    let sum = |f: &dyn Fn(usize) -> String| (0..3).map(f).collect::<Vec<_>>().join("+");
    // u = [V(3), i(3), F(3), v(3), ω(3)].
    let p_elec = sum(&|k| format!("u[{}]*u[{}]", k, 3 + k));
    let p_mech = sum(&|k| format!("u[{}]*u[{}]", 6 + k, 9 + k));
    let p_cu = sum(&|k| format!("0.299*u[{}]^2", 3 + k));
    let p_fric = sum(&|k| format!("{}*u[{}]", fric(&format!("u[{}]", 12 + k)), 12 + k));
    let p_screw = sum(&|k| {
        let w = format!("u[{}]", 12 + k);
        format!(
            "(0.0302*u[{}]-{})*{w}-u[{}]*u[{}]",
            3 + k,
            fric(&w),
            6 + k,
            9 + k
        )
    });
    let mut blocks = String::from("\"pw\": Mux(inputs: 5),\n");
    let mut conns = String::from(
        "(\"motors.voltage\", \"pw.in1\"), (\"motors.current\", \"pw.in2\"), (\"motors.force\", \"pw.in3\"),\n\
         (\"robot.qd_actuated\", \"pw.in4\"), (\"motors.speed\", \"pw.in5\"),\n",
    );
    for (name, expr) in [
        ("elec", &p_elec),
        ("mech", &p_mech),
        ("cu", &p_cu),
        ("fric", &p_fric),
        ("screw", &p_screw),
    ] {
        blocks += &format!(
            "\"p_{name}\": Fcn(expr: \"{expr}\"),\n\"e_{name}\": Integrator(initial: 0.0),\n"
        );
        conns += &format!("(\"pw\", \"p_{name}\"), (\"p_{name}\", \"e_{name}\"),\n");
    }
    let text = text
        .replacen("    blocks: {", &format!("    blocks: {{\n{blocks}"), 1)
        .replacen("    connections: [", &format!("    connections: [\n{conns}"), 1)
        .replacen(
            "log: [",
            "log: [\"e_elec.y\", \"e_mech.y\", \"e_cu.y\", \"e_fric.y\", \"e_screw.y\", \"motors.current\", ",
            1,
        );
    let l = load_text("energy.ron", &text);
    // At 0.2 ms. After each 1 ms voltage step the current settles with τ = 0.27 ms, and the diagram's 1 ms
    // step integrates the powers across that transient only roughly: with the diagram's kutta3 the balance
    // closes to 4.2e-3 there, 5.8e-4 at 0.5 ms, 2.4e-5 at 0.2 ms and 2.1e-6 at 0.1 ms (the model conserves
    // energy; the quadrature does not resolve the transient).
    let mut l = l;
    l.options.solver.step = Some(2e-4);
    let (ctx, _) = run(&l, 3.0);
    let rec = ctx.recording();
    let last = |n: &str| rec.last(n).unwrap();
    let e_l: f64 = (0..3)
        .map(|k| 0.5 * 0.082e-3 * last(&format!("motors.current[{k}]")).powi(2))
        .sum();
    let (ee, em, ecu, ef, es) = (
        last("e_elec.y[0]"),
        last("e_mech.y[0]"),
        last("e_cu.y[0]"),
        last("e_fric.y[0]"),
        last("e_screw.y[0]"),
    );
    let balance = ee - (em + ecu + ef + es + e_l);
    eprintln!(
        "electrical {ee:.6} J = mechanical {em:.6} + copper {ecu:.6} + friction {ef:.6} + screw {es:.6} + inductors {e_l:.2e}; residual {balance:e}"
    );
    assert!(ee > 1.0, "a real run draws energy: {ee}");
    assert!(ef >= 0.0 && es >= 0.0 && ecu > 0.0, "losses are losses");
    assert!(
        balance.abs() <= 1e-3 * ee,
        "energy balance off by {balance} J of {ee} J"
    );
}

#[test]
fn sweeping_the_circle_gives_the_same_bytes_on_one_and_two_threads() {
    // The mechanism keeps per-thread buffers; results must not depend on which thread ran which case.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-circle-sweep-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(
        diagrams().join("robots/isoglide3.ron"),
        dir.join("robots/isoglide3.ron"),
    )
    .unwrap();
    let text = std::fs::read_to_string(diagrams().join("isoglide3_circle.ron"))
        .unwrap()
        .replacen("stop_time: 10.0", "stop_time: 1.5", 1);
    std::fs::write(dir.join("circle.ron"), text).unwrap();
    let run = |jobs: &str| {
        let out = dir.join(format!("out{jobs}"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
            .args(["sweep", dir.join("circle.ron").to_str().unwrap()])
            .args(["--param", "pid.p=4000,10000", "--param", "pid.d=20,80"])
            .args([
                "--metric",
                "max_error=max(error_norm.y, 1, 1.5)",
                "--metric",
                "peak_v=max(abs(motors.voltage[0]))",
            ])
            .args(["--jobs", jobs, "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        std::fs::read(out.join("summary.csv")).unwrap()
    };
    let (one, two) = (run("1"), run("2"));
    assert_eq!(String::from_utf8_lossy(&one), String::from_utf8_lossy(&two));
    assert_eq!(String::from_utf8_lossy(&one).lines().count(), 5);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tracking_metrics_match_closed_form_integrals() {
    // Reference (t, 0, 0) against a position at the origin: the error is t. From t = 1 to 2 s the RMS is
    // √(∫₁² t² dt) = √(7/3) and the maximum 2; the peaks are of the constant inputs; a saturation flag that
    // turns on at 1.5 s is reported.
    let text = r#"Diagram(
        stop_time: 2.0, solver: (method: "rk4", step: 0.001), output: (interval: 0.01),
        blocks: {
            "t": Clock(), "zero": Constant(value: [0.0, 0.0]), "ref": Mux(inputs: 2),
            "origin": Constant(value: [0.0, 0.0, 0.0]),
            "f": Constant(value: [-3.0, 2.0]), "i": Constant(value: [1.5, -4.0]), "v": Constant(value: [6.0, 1.0]),
            "sat": Step(time: 1.5, after: 1.0), "sat2": Mux(inputs: 2), "nosat": Constant(value: 0.0),
            "res": Constant(value: 1e-12),
            "m": TrackingMetrics(from: 1.0),
        },
        connections: [
            ("t", "ref.in1"), ("zero", "ref.in2"), ("ref", "m.reference"), ("origin", "m.position"),
            ("f", "m.force"), ("i", "m.current"), ("v", "m.voltage"),
            ("sat", "sat2.in1"), ("nosat", "sat2.in2"), ("sat2", "m.saturated"), ("res", "m.residual"),
        ],
    )"#;
    let l = load_text("metrics.ron", text);
    let (_, m) = run(&l, 2.0);
    // The block integrates e² by the trapezoid rule over the 1 ms steps, whose error on a quadratic is exactly
    // (b − a) h² f''/12 = 1e-6 · 2/12: the expected RMS is √(7/3 + 1e-6/6).
    let rms = number(&m, "rms_error_m");
    let expected = (7.0f64 / 3.0 + 1e-6 / 6.0).sqrt();
    assert!((rms - expected).abs() < 1e-12, "{rms} vs {expected}");
    assert!((number(&m, "max_error_m") - 2.0).abs() < 1e-12);
    assert!((number(&m, "constraint_residual_m") - 1e-12).abs() < 1e-24);
    let vector = |name: &str| match m.iter().find(|(n, _)| n == name) {
        Some((_, Metric::Vector(v))) => v.clone(),
        other => panic!("{name}: {other:?}"),
    };
    assert_eq!(vector("peak_force_n"), vec![3.0, 2.0]);
    assert_eq!(vector("peak_current_a"), vec![1.5, 4.0]);
    assert_eq!(vector("peak_voltage_v"), vec![6.0, 1.0]);
    assert!(matches!(
        m.iter().find(|(n, _)| n == "saturated"),
        Some((_, Metric::Flag(true)))
    ));
}
