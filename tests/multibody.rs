//! The Mechanism block inside the engine: the Isoglide3 in free motion on slider springs (no actuation, no
//! damping) conserves energy and keeps its loops closed over 10 s with rk4 at 1 ms, and keeps each solver's
//! order.

use glide::core::{Context, Method, SimOptions, SolverOptions, simulate};
use glide::diagram::{LoadOptions, load_str};
use glide::multibody::Actuation;
use glide_ig3::Robot;
use glide_ig3::dynamics::mechanism_spec;

fn rk4(stop: f64, h: f64) -> SimOptions {
    SimOptions {
        start_time: 0.0,
        stop_time: stop,
        solver: SolverOptions {
            method: Method::Rk4,
            step: Some(h),
            ..Default::default()
        },
        output_interval: Some(0.01),
    }
}

/// The Isoglide3 with passive sliders on springs (k = 400 N/m, rest at home), started 5 cm off home in every
/// axis with a velocity, in a diagram that logs its energy, residual and platform: loaded from a file
/// written under `dir`, with the Mechanism block's `stabilization` rate.
fn sprung_isoglide3(dir: &std::path::Path, stabilization: f64) -> glide::diagram::Loaded {
    let r = Robot::default();
    let start = [r.home[0] + 0.05, r.home[1] - 0.05, r.home[2] + 0.05];
    let mut spec = mechanism_spec(&r, start).unwrap();
    for (i, j) in spec
        .joints
        .iter_mut()
        .filter(|j| j.name.starts_with("slider"))
        .enumerate()
    {
        j.actuation = Actuation::Passive;
        j.spring = 400.0;
        j.rest = r.home[i];
        j.initial_velocity = [0.1, 0.2, -0.1][i];
    }
    std::fs::create_dir_all(dir).unwrap();
    let text = ron::ser::to_string_pretty(&spec, ron::ser::PrettyConfig::default()).unwrap();
    std::fs::write(dir.join("sprung.mech.ron"), text).unwrap();
    let diagram = r#"Diagram(
        name: "free",
        blocks: { "mech": Mechanism(file: "sprung.mech.ron", poses: ["platform"], stabilization: STAB) },
        connections: [],
        log: ["mech.energy", "mech.residual", "mech.platform"],
    )"#;
    let diagram = diagram.replace("STAB", &format!("{stabilization:?}"));
    let reg = glide::registry().unwrap();
    load_str("free.ron", &diagram, dir, &reg, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{}", e.render()))
}

#[test]
fn isoglide3_free_motion_conserves_energy_and_closes_its_loops() {
    // The robot oscillates about the spring-gravity equilibrium and sweeps a few cm of workspace.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-free-{}", std::process::id()));
    let l = sprung_isoglide3(&dir, 100.0);
    let mut ctx = Context::new(&l.model);
    let out = simulate(&l.model, &mut ctx, &rk4(10.0, 1e-3), &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let rec = ctx.recording();
    let col = |name: &str| {
        rec.column(name)
            .unwrap_or_else(|| panic!("{name} in {:?}", rec.names()))
    };
    let (e, res, x) = (
        col("mech.energy[2]"),
        col("mech.residual[0]"),
        col("mech.platform[0]"),
    );
    assert!((rec.times().last().unwrap() - 10.0).abs() < 1e-9);
    let e0 = e[0];
    let drift = e.iter().map(|v| ((v - e0) / e0).abs()).fold(0.0, f64::max);
    let res = res.iter().copied().fold(0.0, f64::max);
    let xmin = x.iter().copied().fold(f64::INFINITY, f64::min);
    let xmax = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    eprintln!(
        "energy {e0:.6} J, relative drift {drift:e}, residual {res:e}, x in [{xmin:.4}, {xmax:.4}]"
    );
    // The motion is real: the platform moves by centimetres.
    assert!(xmax - xmin > 0.05, "x range {xmin}..{xmax}");
    assert!(drift <= 1e-6, "energy drift {drift:e}");
    assert!(res <= 1e-10, "constraint residual {res:e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_mechanism_keeps_each_solvers_order_through_its_loop_closure() {
    // A major time corrects the dependent positions onto the loop-closure equations by a Newton step; the
    // solver's stages up to the next major time add that same correction to their states and make no new
    // one. So within a step the derivative is one smooth function of the state, and each method keeps its
    // order: p = log2(e(h) / e(h/2)) for the platform's position after 0.5 s, against rk4 at 1/16 ms.
    // Theory: heun 2, kutta3 3, rk4 4. Measured with the drift stabilisation off, which otherwise leaves rk4 a floor
    // of about 1e-9 m at these steps (far below anything the runs report). The test fails when the stages
    // are a different function from the major time's: with the stages falling back to their own correction
    // once their points are 1e-6 off the constraints (at 8 ms steps the stage points are that far off, by
    // the curvature of the constraint manifold), rk4 measured 2.2 here.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-order-{}", std::process::id()));
    let l = sprung_isoglide3(&dir, 0.0);
    let platform = |method: Method, h: f64| {
        let mut o = rk4(0.5, h);
        o.solver.method = method;
        let mut ctx = Context::new(&l.model);
        let out = simulate(&l.model, &mut ctx, &o, &mut ());
        assert!(out.is_ok(), "{:?}", out.error);
        let rec = ctx.recording();
        (0..3)
            .map(|k| rec.last(&format!("mech.platform[{k}]")).unwrap())
            .collect::<Vec<_>>()
    };
    let reference = platform(Method::Rk4, 1.0 / 16_000.0);
    let err = |method: Method, h: f64| {
        platform(method, h)
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let order = |method: Method, h: f64| (err(method, h) / err(method, h / 2.0)).log2();
    let (heun, rk4_order) = (order(Method::Heun, 2e-3), order(Method::Rk4, 8e-3));
    let kutta3 = order(Method::Kutta3, 2e-3);
    eprintln!("heun order {heun:.3}, kutta3 order {kutta3:.3}, rk4 order {rk4_order:.3}");
    assert!((heun - 2.0).abs() < 0.2, "heun order {heun}");
    assert!((kutta3 - 3.0).abs() < 0.2, "kutta3 order {kutta3}");
    assert!((rk4_order - 4.0).abs() < 0.3, "rk4 order {rk4_order}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn isoglide3_pd_settles_exactly_at_home_under_the_analytic_static_forces() {
    // diagrams/isoglide3_pd.ron feeds forward the static forces at home; if the multibody gravity load equals
    // the Lagrange model's (glide_ig3::dynamics::analytic), the PD's equilibrium is home itself.
    let r = Robot::default();
    let stat = glide_ig3::dynamics::analytic::inverse(&r, r.home, [0.0; 3], [0.0; 3]).unwrap();
    let reg = glide::registry().unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams/isoglide3_pd.ron");
    let l = glide::diagram::load_file(&path, &reg, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let hold = l.model.param("hold.value").unwrap();
    for i in 0..3 {
        assert!(
            (hold[i] - stat[i]).abs() < 1e-12,
            "the diagram's hold force {hold:?} vs {stat:?}"
        );
    }
    let mut ctx = Context::new(&l.model);
    let out = simulate(&l.model, &mut ctx, &l.options, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let rec = ctx.recording();
    for i in 0..3 {
        let p = rec.last(&format!("robot.platform[{i}]")).unwrap();
        assert!(
            (p - r.home[i]).abs() < 1e-8,
            "axis {i}: {p} vs {}",
            r.home[i]
        );
    }
}

#[test]
fn the_singularity_warning_is_the_same_whether_or_not_the_conditioning_is_logged() {
    // The block computes the exact conditioning indicator at a major step only where the `condition` port
    // is read, or where a cheap lower bound does not keep it above the warning level. Pushed up at 150 N
    // from z = 0.80, the Isoglide3 runs through leg 2's stretch near z = 0.90: it starts where the bound
    // alone clears the warning level (bound 7.6e-3, indicator 2.7e-2), then falls far below the level
    // (1.89e-5 at t = 0.151 s).
    // The warning, its smallest value and its time must be those the exact indicator gives when logged.
    let r = Robot {
        stroke: [0.5, 0.5, 0.7],
        ..Robot::default()
    };
    let start = [0.5, 0.25, 0.80];
    let m = glide::multibody::Mechanism::new(&mechanism_spec(&r, start).unwrap()).unwrap();
    let mut d = glide::multibody::Data::new(&m);
    let v: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
    let u: Vec<f64> = m.independent().iter().map(|&k| m.q0()[k]).collect();
    m.solve_state(&mut d, &u, &[0.0; 3], &v).unwrap();
    let (lb, exact) = (m.conditioning_lower_bound(&mut d), m.conditioning(&mut d));
    assert!(
        lb >= 1.01 * 5e-3 && lb <= exact,
        "bound {lb}, indicator {exact}"
    );
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-condlog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let notes = |log: &str| {
        let diagram = format!(
            r#"Diagram(
                name: "near",
                stop_time: 0.2,
                solver: (method: "rk4", step: 0.001),
                blocks: {{
                    "f": Constant(value: [0.0, 0.0, 150.0]),
                    "robot": Ig3Mechanism(initial: (0.5, 0.25, 0.80), stroke: [0.5, 0.5, 0.7]),
                }},
                connections: [("f", "robot.force")],
                log: [{log}],
            )"#
        );
        let reg = glide::registry().unwrap();
        let l = load_str("near.ron", &diagram, &dir, &reg, &LoadOptions::default())
            .unwrap_or_else(|e| panic!("{}", e.render()));
        let mut ctx = Context::new(&l.model);
        let out = simulate(&l.model, &mut ctx, &l.options, &mut ());
        assert!(out.is_ok(), "{:?}", out.error);
        ctx.notes(&l.model)
            .into_iter()
            .map(|(b, n)| format!("{b}: {} {}", n.warning, n.message))
            .collect::<Vec<_>>()
    };
    let logged = notes(r#""robot.condition", "robot.q_actuated""#);
    let unlogged = notes(r#""robot.q_actuated""#);
    assert!(
        logged
            .iter()
            .any(|n| n.contains("true approached a singular configuration")
                && n.contains("fell to 1.89e-5")
                && n.contains("at t = 0.151000 s")),
        "{logged:?}"
    );
    assert_eq!(logged, unlogged);
    let _ = std::fs::remove_dir_all(&dir);
}
