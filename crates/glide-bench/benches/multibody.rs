//! Multibody benchmarks (divan) on the Isoglide3 mechanism (10 bodies, 12 joints, 2 cut joints closing the
//! loops, 3 redundant constraints): the full loop-closure solve, the block's per-evaluation state update
//! (one Newton correction), one forward-dynamics evaluation, a whole solver stage, 10 s of motion at a 1 ms
//! rk4 step through the engine (`Ig3Mechanism` driven by sines about a spring-damper, `glide_bench::IG3_MOTION`),
//! and the paper's circle diagrams.
//!
//! Run with `cargo bench -p glide-bench --bench multibody`. Results: docs/PERFORMANCE.md.

use divan::{Bencher, black_box};
use glide_core::{Context, Method, SimOptions, SolverOptions, simulate};
use glide_ig3::Robot;
use glide_ig3::dynamics::mechanism_spec;
use glide_multibody::{Data, Mechanism};

fn main() {
    if std::env::var_os("GLIDE_PROBE").is_some() {
        let (m, u, ud, guess) = setup();
        let mut d = Data::new(&m);
        m.solve_state(&mut d, &u, &ud, &guess).expect("solves");
        eprintln!("Newton iterations from the warm start: {}", d.iterations);
    }
    divan::main();
}

/// The mechanism at a point of the paper's circle, its state and a warm start 0.5 ms old.
fn setup() -> (Mechanism, Vec<f64>, Vec<f64>, Vec<f64>) {
    let r = Robot::default();
    let p = [0.62, 0.41, 0.35];
    let m = Mechanism::new(&mechanism_spec(&r, p).expect("reachable")).expect("builds");
    let u = vec![p[0], p[1], p[2]];
    let ud = vec![0.3, -0.2, 0.1];
    let mut d = Data::new(&m);
    let g0: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
    // A warm start as the block makes it: the solution at the state 0.5 ms earlier, plus rate × 0.5 ms.
    let back: Vec<f64> = u.iter().zip(&ud).map(|(a, b)| a - b * 5e-4).collect();
    m.solve_state(&mut d, &back, &ud, &g0).expect("solves");
    let mut v = vec![0.0; g0.len()];
    let mut vd = vec![0.0; g0.len()];
    m.dependent_values(&d, &mut v);
    m.dependent_rates(&d, &mut vd);
    let guess = v.iter().zip(&vd).map(|(a, b)| a + b * 5e-4).collect();
    (m, u, ud, guess)
}

/// The state as integration leaves it: the solved dependent coordinates 1e-10 off the constraints, and
/// buffers solved there.
fn off_constraints() -> (Mechanism, Vec<f64>, Vec<f64>, Data, Vec<f64>) {
    let (m, u, ud, guess) = setup();
    let mut d = Data::new(&m);
    m.solve_state(&mut d, &u, &ud, &guess).expect("solves");
    let mut v = vec![0.0; guess.len()];
    m.dependent_values(&d, &mut v);
    for x in &mut v {
        *x += 1e-10;
    }
    (m, u, ud, d, v)
}

/// Loop closure: Newton on the dependent coordinates from the warm start, then the velocity map.
#[divan::bench]
fn solve_state(b: Bencher) {
    let (m, u, ud, guess) = setup();
    let mut d = Data::new(&m);
    b.bench_local(|| {
        m.solve_state(&mut d, black_box(&u), &ud, &guess)
            .expect("solves")
    });
}

/// What the Mechanism block does per evaluation: positions from the state (dependent coordinates 1e-10 off
/// the constraints, as integration leaves them), one Newton correction, the velocity map and body velocities.
#[divan::bench]
fn set_state(b: Bencher) {
    let (m, u, ud, mut d, v) = off_constraints();
    b.bench_local(|| m.set_state(&mut d, black_box(&u), &ud, &v).expect("ok"));
}

/// What the Mechanism block does per evaluation between major times (the solver's stages 2 to 4 of rk4):
/// positions at the state shifted by the last major time's correction, no correction of their own, the
/// velocity map and body velocities.
#[divan::bench]
fn set_state_shifted(b: Bencher) {
    let (m, u, ud, mut d, v) = off_constraints();
    m.set_state(&mut d, &u, &ud, &v).expect("ok");
    let shift = d.correction().to_vec();
    b.bench_local(|| {
        m.set_state_shifted(&mut d, black_box(&u), &ud, &v, &shift)
            .expect("ok")
    });
}

/// `set_state_shifted` and forward dynamics: one of rk4's stages 2 to 4.
#[divan::bench]
fn stage_shifted_and_dynamics(b: Bencher) {
    let (m, u, ud, mut d, v) = off_constraints();
    m.set_state(&mut d, &u, &ud, &v).expect("ok");
    let shift = d.correction().to_vec();
    let f = [1.0, -8.0, 74.0];
    let mut udd = [0.0; 3];
    b.bench_local(|| {
        m.set_state_shifted(&mut d, black_box(&u), &ud, &v, &shift)
            .expect("ok");
        m.forward_dynamics(&mut d, &f, &[], &mut udd).expect("ok")
    });
}

/// `set_state` and forward dynamics: the solver stage at a major time.
#[divan::bench]
fn stage_set_state_and_dynamics(b: Bencher) {
    let (m, u, ud, mut d, v) = off_constraints();
    let f = [1.0, -8.0, 74.0];
    let mut udd = [0.0; 3];
    b.bench_local(|| {
        m.set_state(&mut d, black_box(&u), &ud, &v).expect("ok");
        m.forward_dynamics(&mut d, &f, &[], &mut udd).expect("ok")
    });
}

/// Forward dynamics at a solved state: mass matrix, bias forces, reduction onto the three sliders.
#[divan::bench]
fn forward_dynamics(b: Bencher) {
    let (m, u, ud, guess) = setup();
    let mut d = Data::new(&m);
    m.solve_state(&mut d, &u, &ud, &guess).expect("solves");
    let f = [1.0, -8.0, 74.0];
    let mut udd = [0.0; 3];
    b.bench_local(|| {
        m.forward_dynamics(&mut d, black_box(&f), &[], &mut udd)
            .expect("ok")
    });
}

/// Both: what one solver stage costs the Mechanism block.
#[divan::bench]
fn rhs_solve_and_dynamics(b: Bencher) {
    let (m, u, ud, guess) = setup();
    let mut d = Data::new(&m);
    let f = [1.0, -8.0, 74.0];
    let mut udd = [0.0; 3];
    b.bench_local(|| {
        m.rhs(&mut d, black_box(&u), &ud, &f, &[], &guess, &mut udd)
            .expect("ok")
    });
}

/// 10 s of Isoglide3 motion at a 1 ms rk4 step through the engine (`glide_bench::IG3_MOTION`).
#[divan::bench(sample_count = 10)]
fn ig3_10s_rk4_1ms(b: Bencher) {
    motion(b, glide_bench::IG3_MOTION);
}

/// The same with the sliders read from every joint's outputs through two `Selector`s
/// (`glide_bench::ig3_motion_all_joints`, the model of `ig3_10s_rk4_1ms` before the actuated-joint outputs).
#[divan::bench(sample_count = 10)]
fn ig3_10s_rk4_1ms_all_joints(b: Bencher) {
    motion(b, &glide_bench::ig3_motion_all_joints());
}

fn motion(b: Bencher, text: &str) {
    let mut reg = glide_core::Registry::new();
    glide_blocks::register(&mut reg).expect("register");
    glide_multibody::block::register(&mut reg).expect("register");
    glide_ig3::blocks::register(&mut reg).expect("register");

    let l = glide_diagram::load_str(
        "ig3_motion.ron",
        text,
        std::path::Path::new("."),
        &reg,
        &glide_diagram::LoadOptions::default(),
    )
    .expect("loads");
    let opts = SimOptions {
        start_time: 0.0,
        stop_time: 10.0,
        solver: SolverOptions {
            method: Method::Rk4,
            step: Some(1e-3),
            ..Default::default()
        },
        output_interval: Some(0.01),
    };
    let mut ctx = Context::new(&l.model);
    b.bench_local(|| {
        let out = simulate(&l.model, &mut ctx, &opts, &mut ());
        assert!(out.is_ok());
    });
}

/// Forward kinematics alone: poses of the ten bodies from the twelve joint values.
#[divan::bench]
fn fk_only(b: Bencher) {
    let (m, u, ud, guess) = setup();
    let mut d = Data::new(&m);
    m.solve_state(&mut d, &u, &ud, &guess).expect("solves");
    b.bench_local(|| m.fk(black_box(&mut d)));
}

/// A 7×7 LU factorisation with partial pivoting (the loop-closure Jacobian's size).
#[divan::bench]
fn lu_7x7(b: Bencher) {
    let a0: [f64; 49] =
        std::array::from_fn(|i| ((i * 37 % 11) as f64) - 5.0 + if i % 8 == 0 { 20.0 } else { 0.0 });
    let mut piv = [0usize; 7];
    // A stack copy per iteration (no allocation timed with the factorisation).
    b.bench_local(|| {
        let mut a = a0;
        glide_multibody::linalg::lu(black_box(&mut a), 7, &mut piv);
        a
    });
}

/// The paper's experiment: diagrams/isoglide3_circle.ron (circle, IK, three 1 kHz PIDs, three DcMotorScrew
/// actuators, the Isoglide3 mechanism, encoders, FK, metrics, scopes logging every 1 ms), 10 s simulated with
/// the diagram's solver (kutta3 at 1 ms; rk4 until the eleventh session).
#[divan::bench(sample_count = 10)]
fn circle_pid_10s(b: Bencher) {
    circle(b, "isoglide3_circle.ron");
}

/// The same under computed-torque control (diagrams/isoglide3_circle_ctc.ron).
#[divan::bench(sample_count = 10)]
fn circle_ctc_10s(b: Bencher) {
    circle(b, "isoglide3_circle_ctc.ron");
}

/// The PID circle with Heun's method at the same 1 ms step: two evaluations per step instead of kutta3's three.
/// Not the diagram's solver: its peak forces are 9 % off (docs/isoglide3.md, "Choosing the solver").
#[divan::bench(sample_count = 10)]
fn circle_pid_10s_heun(b: Bencher) {
    circle_with(b, "isoglide3_circle.ron", Some(glide_core::Method::Heun));
}

fn circle(b: Bencher, name: &str) {
    circle_with(b, name, None);
}

fn circle_with(b: Bencher, name: &str, method: Option<glide_core::Method>) {
    let mut reg = glide_core::Registry::new();
    glide_blocks::register(&mut reg).expect("register");
    glide_multibody::block::register(&mut reg).expect("register");
    glide_ig3::blocks::register(&mut reg).expect("register");
    glide_anim::register(&mut reg, Some(glide_ig3::blocks::drawn_mechanism)).expect("register");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../diagrams")
        .join(name);
    let l = glide_diagram::load_file(&path, &reg, &glide_diagram::LoadOptions::default())
        .expect("loads");
    let mut options = l.options;
    if let Some(m) = method {
        options.solver.method = m;
    }
    let mut ctx = Context::new(&l.model);
    b.bench_local(|| {
        let out = simulate(&l.model, &mut ctx, &options, &mut ());
        assert!(out.is_ok());
    });
}

/// The Isoglide3's loop-closure block `J_V` (7×7, 25 nonzeros: the two cut joints' rows share three
/// columns) at a state of the motion benchmark, as the Mechanism block factors it (printed from a run).
#[rustfmt::skip]
const ISOGLIDE3_JV: [f64; 49] = [
    -3.500200791215865e-1, 1.4923914208158595e-1, 0e0, 0e0, 0e0, 0e0, 0e0,
    0e0, 0e0, 0e0, 0e0, -3.500200790783806e-1, -4.0204158087962677e-1, -5.551115123125783e-17,
    4.500010439376882e-1, 4.7720821291209164e-1, 0e0, 0e0, 2.5002798143466165e-1, -2.4725841828922274e-1, 4.999999999999999e-2,
    0e0, 0e0, 3.999720185986812e-1, 4.9989822114420995e-1, 0e0, 0e0, 0e0,
    0e0, 0e0, 5.000010439234578e-1, 1.0088037314294585e-2, -3.500200790783807e-1, -4.020415808796268e-1, -1.1102230246251565e-16,
    0e0, 0e0, 0e0, 0e0, 3.0002798143466164e-1, -1.9725841828922275e-1, 9.999999999999998e-2,
    0e0, 0e0, 1.2319968429568332e-17, 1.2319968429568332e-17, 9.997964422884197e-1, 9.997964422884197e-1, 9.997964422884197e-1,
];

/// [`ISOGLIDE3_JV`] factored by partial pivoting.
#[divan::bench]
fn lu_7x7_isoglide3(b: Bencher) {
    let mut piv = [0usize; 7];
    b.bench_local(|| {
        let mut a = ISOGLIDE3_JV;
        glide_multibody::linalg::lu(black_box(&mut a), 7, &mut piv);
        a
    });
}

/// The same in the row order partial pivoting picks, eliminated without row search
/// (`linalg::lu_ordered`, what the Mechanism does while the assembled configuration's order holds).
#[divan::bench]
fn lu_7x7_isoglide3_kept_order(b: Bencher) {
    let mut piv = [0usize; 7];
    let mut a = ISOGLIDE3_JV;
    glide_multibody::linalg::lu(&mut a, 7, &mut piv);
    let perm = glide_multibody::linalg::pivot_order(&piv);
    let ordered: [f64; 49] = std::array::from_fn(|i| ISOGLIDE3_JV[perm[i / 7] * 7 + i % 7]);
    b.bench_local(|| {
        let mut a = ordered;
        glide_multibody::linalg::lu_ordered(black_box(&mut a), 7, 0.25);
        a
    });
}
