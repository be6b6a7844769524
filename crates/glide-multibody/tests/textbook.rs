//! Textbook mechanisms with known answers: a pendulum's small-angle period, a double pendulum's energy, a
//! four-bar linkage and a slider-crank against their closed-form kinematics.

use std::path::PathBuf;

mod common;

use common::{rk4, swing_period};
use glide_multibody::{Data, Mechanism, load};

fn file(name: &str) -> Mechanism {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../diagrams/mechanisms")
        .join(name);
    load(&p).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn pendulum_small_angle_period_matches_the_physical_pendulum_formula() {
    // diagrams/mechanisms/pendulum.mech.ron: m = 2 kg, L = 0.8 m, I_c = 0.01 kg·m² about the pivot axis.
    // Physical pendulum: T = 2π √((I_c + m L²) / (m g L)); the 1e-3 rad amplitude adds (1 + θ²/16) ≈ 6e-8.
    let m = file("pendulum.mech.ron");
    let (mm, l, g, ic): (f64, f64, f64, f64) = (2.0, 0.8, 9.81, 0.01);
    let period = 2.0 * std::f64::consts::PI * ((ic + mm * l * l) / (mm * g * l)).sqrt();
    let measured = swing_period(&m, &[0.001], 1e-3, 4000);
    assert!(
        ((measured - period) / period).abs() < 1e-5,
        "measured {measured} vs analytic {period}"
    );
}

#[test]
fn double_pendulum_conserves_energy_through_chaotic_motion() {
    // Released horizontal: kinetic and potential energy trade places wildly; their sum must not move.
    let m = file("double_pendulum.mech.ron");
    let mut e = Vec::new();
    let mut elbow = (f64::INFINITY, f64::NEG_INFINITY);
    rk4(
        &m,
        &[std::f64::consts::FRAC_PI_2, 0.0],
        &[0.0, 0.0],
        1e-3,
        10_000,
        |_, d| {
            let (t, v) = m.energy(d);
            e.push(t + v);
            elbow = (elbow.0.min(d.q[1]), elbow.1.max(d.q[1]));
        },
    );
    // Scale: the potential energy swing, of order m g l.
    let swing = 1.0 * 9.81 * 0.5;
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / swing;
    assert!(elbow.1 - elbow.0 > 2.0, "the elbow swings: {elbow:?}");
    assert!(drift < 1e-6, "energy drift {drift:e} of m g l");
}

/// The rocker angles of a four-bar `(a, b, c, d)` for crank angle `t2`: both assembly branches, from
/// `|(a, 0) + d e(θ4) − b e(θ2)| = c`, i.e. `P cos θ4 + Q sin θ4 = R`.
fn rocker_closed_form(a: f64, b: f64, c: f64, d: f64, t2: f64) -> [f64; 2] {
    let p = 2.0 * a * d - 2.0 * b * d * t2.cos();
    let q = -2.0 * b * d * t2.sin();
    let r = c * c - a * a - b * b - d * d + 2.0 * a * b * t2.cos();
    let base = q.atan2(p);
    let h = (r / (p * p + q * q).sqrt()).acos();
    [base + h, base - h]
}

fn wrap(x: f64) -> f64 {
    let t = std::f64::consts::TAU;
    x - t * (x / t).round()
}

#[test]
fn four_bar_follows_its_closed_form_kinematics_and_its_drive_torque_does_the_work() {
    let m = file("four_bar.mech.ron");
    let diag = m.diagnostics();
    // One degree of freedom (the driven crank), three redundant constraints (a planar loop in space).
    assert_eq!(
        (diag.dof, diag.redundant, m.n_free()),
        (1, 3, 0),
        "{diag:?}"
    );
    let names = m.coord_names();
    let rocker = names.iter().position(|n| *n == "rocker").unwrap();
    let mut d = Data::new(&m);
    let mut guess: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
    let branch = {
        let cf = rocker_closed_form(0.4, 0.1, 0.35, 0.3, 0.5);
        let q = m.q0()[rocker];
        if wrap(cf[0] - q).abs() < wrap(cf[1] - q).abs() {
            0
        } else {
            1
        }
    };
    let omega = 2.0; // rad/s, constant
    let mut worst: f64 = 0.0;
    let mut worst_power: f64 = 0.0;
    let energy_at = |th: f64, guess: &[f64]| {
        let mut d = Data::new(&m);
        m.solve_state(&mut d, &[th], &[omega], guess).unwrap();
        let (t, v) = m.energy(&mut d);
        t + v
    };
    for i in 0..200 {
        let th = 0.5 + i as f64 * std::f64::consts::TAU / 200.0;
        m.solve_state(&mut d, &[th], &[omega], &guess).unwrap();
        m.dependent_values(&d, &mut guess);
        let cf = rocker_closed_form(0.4, 0.1, 0.35, 0.3, th)[branch];
        worst = worst.max(wrap(d.q[rocker] - cf).abs());
        // Drive torque at constant crank speed: its power equals the rate of change of the total energy.
        let mut udd = [0.0; 0];
        m.forward_dynamics(&mut d, &[], &[0.0], &mut udd).unwrap();
        let mut drive = [0.0];
        m.multipliers(&mut d, &mut drive);
        let h = 1e-5;
        let de =
            (energy_at(th + omega * h, &guess) - energy_at(th - omega * h, &guess)) / (2.0 * h);
        worst_power = worst_power.max((drive[0] * omega - de).abs());
    }
    assert!(
        worst < 1e-10,
        "rocker angle differs from the closed form by {worst:e} rad"
    );
    // The central difference errs by about h² times the third derivative of E (1e-9 here); the power is
    // of order 1 W.
    assert!(
        worst_power < 1e-6,
        "drive power vs dE/dt: {worst_power:e} W"
    );
}

#[test]
fn slider_crank_follows_its_closed_form_and_conserves_energy() {
    let m = file("slider_crank.mech.ron");
    let names = m.coord_names();
    let slide = names.iter().position(|n| *n == "slide").unwrap();
    assert_eq!(m.diagnostics().dof, 1);
    let (r, l) = (0.1f64, 0.3f64);
    let mut worst: f64 = 0.0;
    let mut e = Vec::new();
    rk4(&m, &[0.3], &[6.0], 1e-3, 3000, |_, d| {
        let th = d.q[m.independent()[0]];
        let x = r * th.cos() + (l * l - r * r * th.sin().powi(2)).sqrt();
        worst = worst.max((d.q[slide] - x).abs());
        let (t, v) = m.energy(d);
        e.push(t + v);
    });
    assert!(worst < 1e-12, "slider position vs closed form: {worst:e} m");
    let ke0 = 0.5 * 36.0 * 4.2e-4;
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max);
    assert!(drift / ke0 < 1e-6, "energy drift {drift:e} J");
}
