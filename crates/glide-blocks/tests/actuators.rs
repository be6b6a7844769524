//! Actuators and sensors against closed-form answers: the DC motor's armature current with the rotor held,
//! its current limit and voltage saturation, its steady state at speed (and the inverse model giving back
//! the voltage), the encoder's floor quantisation, the velocity estimator's first-order response to a
//! ramp, and the ideal and first-order actuators.

use glide_core::harness::{Harness, Inputs};
use glide_core::{Block, Method, ParamValue, Params, Registry};

fn block(ty: &str, params: Vec<(&str, f64)>) -> Box<dyn Block> {
    let mut r = Registry::new();
    glide_blocks::register(&mut r).unwrap();
    let p = Params::from_pairs(params.into_iter().map(|(k, v)| (k, ParamValue::Number(v))));
    let b = (r.get(ty).unwrap().factory)(&p).unwrap_or_else(|e| panic!("{ty}: {e}"));
    assert!(p.unused().is_empty(), "{ty}: unused {:?}", p.unused());
    b
}

// The RE 40 defaults (module docs of glide_blocks::actuators).
const R: f64 = 0.299;
const L: f64 = 0.082e-3;
const KT: f64 = 0.0302;
const RATIO: f64 = std::f64::consts::TAU / 0.01;

#[test]
fn locked_rotor_current_rises_as_v_over_r_times_one_minus_exp() {
    // ω = 0: L di/dt = V − R i, i(0) = 0, so i = V/R (1 − e^(−t/τ)), τ = L/R = 0.274 ms; the force is
    // (2π/lead) kt i (no screw loss at standstill: η^0).
    let mut h = Harness::new(
        block("DcMotorScrew", vec![]),
        Inputs::constant(&[&[2.0], &[0.0]]),
    )
    .unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-4, 0.003).unwrap();
    let (t, i, f) = (
        run.times().to_vec(),
        run.output("current", 0),
        run.output("force", 0),
    );
    let tau = L / R;
    for k in 0..t.len() {
        let exact = 2.0 / R * (1.0 - (-t[k] / tau).exp());
        assert!(
            (i[k] - exact).abs() < 1e-9 * exact.max(1.0),
            "t = {}: {} vs {exact}",
            t[k],
            i[k]
        );
        assert!(
            (f[k] - RATIO * KT * i[k]).abs() < 1e-9,
            "force at t = {}",
            t[k]
        );
    }
}

#[test]
fn a_voltage_step_at_a_major_time_starts_the_current_there_and_does_not_jump_it() {
    // A controller's hold: 0 V until t = 1 ms, then 1 V, rotor held, steps of 1 ms (as long as the period).
    // The current cannot jump: it is 0 at t = 1 ms, and from there i = (1/R) (1 − e^(−(t − 1 ms)/τ)). A
    // model that ran the step before under the new voltage would report 3.25 A at t = 1 ms.
    let inputs = Inputs::hold(&[1, 1], &[0.0, 1e-3], &[vec![0.0, 0.0], vec![1.0, 0.0]]).unwrap();
    let mut h = Harness::new(block("DcMotorScrew", vec![]), inputs).unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-3, 0.004).unwrap();
    let (t, i, v) = (
        run.times().to_vec(),
        run.output("current", 0),
        run.output("voltage", 0),
    );
    let tau = L / R;
    assert_eq!(t.len(), 5);
    for k in 0..t.len() {
        let exact = if t[k] < 1e-3 - 1e-12 {
            0.0
        } else {
            1.0 / R * (1.0 - (-(t[k] - 1e-3) / tau).exp())
        };
        assert!(
            (i[k] - exact).abs() < 1e-12,
            "t = {}: current {} vs {exact}",
            t[k],
            i[k]
        );
        // The terminal voltage reported at a major time is the one applied from then on.
        assert_eq!(v[k], if t[k] < 1e-3 - 1e-12 { 0.0 } else { 1.0 });
    }
}

#[test]
fn the_driver_limits_current_and_saturates_voltage() {
    // 24 V on a held rotor would drive 80 A; the driver holds 10 A with R · 10 A = 2.99 V at the terminals.
    let mut h = Harness::new(
        block("DcMotorScrew", vec![]),
        Inputs::constant(&[&[24.0], &[0.0]]),
    )
    .unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-4, 0.01).unwrap();
    let n = run.times().len() - 1;
    assert!((run.output("current", 0)[n] - 10.0).abs() < 1e-12);
    assert!((run.output("voltage", 0)[n] - R * 10.0).abs() < 1e-12);
    assert_eq!(run.output("saturated", 0)[n], 1.0);
    // A 30 V command is clamped to the 24 V supply.
    let mut h = Harness::new(
        block("DcMotorScrew", vec![("current_limit", 1000.0)]),
        Inputs::constant(&[&[30.0], &[0.0]]),
    )
    .unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-4, 0.01).unwrap();
    let n = run.times().len() - 1;
    assert_eq!(run.output("voltage", 0)[n], 24.0);
    assert!((run.output("current", 0)[n] - 24.0 / R).abs() < 1e-6);
    assert_eq!(run.output("saturated", 0)[n], 1.0);
}

#[test]
fn steady_state_at_speed_and_the_inverse_model_agree() {
    // 4 V at 0.1 m/s (ω = 62.83 rad/s): i = (V − ke ω)/R, torque = kt i − (b ω + τc tanh(ω/1)), and the motor
    // drives the load, so F = (2π/lead) τ η^tanh(ω) (η = 0.9).
    let w: f64 = 0.1 * RATIO;
    let i = (4.0 - 0.0302 * w) / R;
    let torque = KT * i - (2.7e-6 * w + 2e-3 * w.tanh());
    let force = RATIO * torque * 0.9f64.powf(w.tanh());
    let mut h = Harness::new(
        block("DcMotorScrew", vec![]),
        Inputs::constant(&[&[4.0], &[0.1]]),
    )
    .unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-3, 0.02).unwrap();
    let n = run.times().len() - 1;
    assert!(
        (run.output("current", 0)[n] - i).abs() < 1e-9,
        "{} vs {i}",
        run.output("current", 0)[n]
    );
    assert!(
        (run.output("force", 0)[n] - force).abs() < 1e-7,
        "{} vs {force}",
        run.output("force", 0)[n]
    );
    assert!((run.output("speed", 0)[n] - w).abs() < 1e-12);
    assert_eq!(run.output("saturated", 0)[n], 0.0);
    // The inverse model at that force and speed gives back the 4 V.
    let mut inv = Harness::new(
        block("DcMotorScrewInverse", vec![]),
        Inputs::constant(&[&[force], &[0.1]]),
    )
    .unwrap();
    let v = inv
        .run_fixed(Method::Rk4, 1e-3, 0.001)
        .unwrap()
        .output("voltage", 0)[0];
    assert!((v - 4.0).abs() < 1e-9, "{v}");
}

#[test]
fn encoder_reads_floor_counts_at_its_samples() {
    // A ramp x = 1 mm/s over 50 ms: at each 1 ms sample the reading is floor(x / 5 µm) · 5 µm.
    let inputs = Inputs::linear(&[1], &[0.0, 1.0], &[vec![0.0], vec![1e-3]]).unwrap();
    let mut h = Harness::new(block("Encoder", vec![]), inputs).unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-3, 0.05).unwrap();
    let (t, pos, cnt) = (
        run.times().to_vec(),
        run.output("position", 0),
        run.output("counts", 0),
    );
    let res = 0.01 / 2000.0;
    for k in 0..t.len() {
        let x = 1e-3 * t[k];
        let c = (x / res + 1e-9).floor();
        assert_eq!(cnt[k], c, "t = {}", t[k]);
        assert!((pos[k] - c * res).abs() < 1e-18);
        assert!(
            x - pos[k] >= -1e-12 && x - pos[k] < res,
            "reading within one count below x"
        );
    }
    assert_eq!(cnt[t.len() - 1], 10.0);
}

#[test]
fn velocity_estimate_of_a_ramp_is_a_first_order_rise() {
    // x = 0.2 t sampled every 1 ms: each difference quotient is 0.2 and v_k = a v_(k−1) + (1 − a) 0.2 from
    // v_0 = 0, so v_k = 0.2 (1 − a^k), a = exp(−2π · 50 Hz · 1 ms).
    let inputs = Inputs::linear(&[1], &[0.0, 1.0], &[vec![0.0], vec![0.2]]).unwrap();
    let mut h = Harness::new(block("VelocityEstimator", vec![("cutoff", 50.0)]), inputs).unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-3, 0.05).unwrap();
    let v = run.output("y", 0);
    let a = (-std::f64::consts::TAU * 50.0 * 1e-3).exp();
    for (k, vk) in v.iter().enumerate() {
        let exact = 0.2 * (1.0 - a.powi(k as i32));
        assert!((vk - exact).abs() < 1e-12, "sample {k}: {vk} vs {exact}");
    }
}

#[test]
fn ideal_actuator_saturates_and_the_servo_lags_exponentially() {
    let mut h = Harness::new(
        block("IdealActuator", vec![("gain", 10.0), ("limit", 20.0)]),
        Inputs::constant(&[&[3.0]]),
    )
    .unwrap();
    assert_eq!(
        h.run_fixed(Method::Rk4, 1e-3, 0.01).unwrap().output("y", 0)[0],
        20.0
    );
    // τ F' + F = 5 u with u = 1: F = 5 (1 − e^(−t/τ)), τ = 10 ms; rk4 at 0.1 ms is accurate to ~1e-9.
    let mut h = Harness::new(
        block("FirstOrderServo", vec![("gain", 5.0), ("tau", 0.01)]),
        Inputs::constant(&[&[1.0]]),
    )
    .unwrap();
    let run = h.run_fixed(Method::Rk4, 1e-4, 0.05).unwrap();
    for (t, f) in run.times().iter().zip(run.output("y", 0)) {
        assert!(
            (f - 5.0 * (1.0 - (-t / 0.01).exp())).abs() < 1e-8,
            "t = {t}: {f}"
        );
    }
}

#[test]
fn the_screw_force_from_current_is_the_documented_efficiency_model() {
    // The model in the module docs, written out with `powf`: torque τ = kt i − (b ω + τc tanh(ω/ωc)),
    // force = (2π/lead) τ η^s with s = tanh(ω/ωc) sign(τ). The block's form (one tanh, η^s as e^(s ln η))
    // gives the same forces to a few ulps, driving and back-driven, at rest and at speed.
    let m = glide_blocks::actuators::MotorScrew::default();
    for i in [-12.0, -3.0, -0.05, 0.0, 0.05, 3.0, 12.0] {
        for w in [-800.0, -5.0, -0.3, 0.0, 0.3, 5.0, 800.0] {
            let th = (w / m.coulomb_speed).tanh();
            let tau = m.kt * i - (m.viscous * w + m.coulomb * th);
            let expected = RATIO * tau * m.efficiency.powf(th * tau.signum());
            let got = m.force_at_current(i, w);
            assert!(
                (got - expected).abs() <= 8.0 * f64::EPSILON * expected.abs(),
                "i = {i}, ω = {w}: {got} against {expected}"
            );
            // And it is the two-step form the inverse model is written against.
            let two_step = m.force(m.kt * i - m.friction(w), w);
            assert!((got - two_step).abs() <= 8.0 * f64::EPSILON * expected.abs());
        }
    }
}
