//! Compound joints (spherical, universal, cylindrical, planar) against closed forms: a Cardan joint's
//! input–output law with the joint in the tree and closing the loop, a ball-joint pendulum against Euler's
//! equations about the pivot and the physical-pendulum period, sliding on a cylinder and on an incline
//! against Newton's laws, and a spatial RSSR linkage against its closed-form rocker angle.

use std::f64::consts::PI;

mod common;

use common::{rk4, swing_period};
use glide_multibody::{Data, Mechanism, parse};
use nalgebra::{Matrix3, Rotation3, Vector3};

type V3 = Vector3<f64>;
type M3 = Matrix3<f64>;

fn mech(text: &str) -> Mechanism {
    parse(text, "test.mech.ron").unwrap_or_else(|e| panic!("{e}"))
}

fn slot(m: &Mechanism, joint: &str) -> usize {
    m.file_slot(
        m.joint_index(joint)
            .unwrap_or_else(|| panic!("no joint {joint}")),
    )
}

/// Joint positions and rates in file order.
fn joint_states(m: &Mechanism, d: &mut Data) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut qd) = (vec![0.0; m.n_joints()], vec![0.0; m.n_joints()]);
    m.joint_states(d, &mut q, &mut qd);
    (q, qd)
}

/// A Cardan joint between two shafts through the origin: the input about x, the output about
/// b = (cos β, sin β, 0), the cross's axes y (input yoke) and z (output yoke). `extra` is added to the output
/// shaft's joint (e.g. `cut: true`); `universal` is the universal joint's parent, child and axes.
fn cardan(beta: f64, extra: &str, universal: &str) -> Mechanism {
    let (c, s) = (beta.cos(), beta.sin());
    mech(&format!(
        r#"Mechanism(
            name: "cardan",
            gravity: (0, 0, 0),
            bodies: [
                Body(name: "input", mass: 1.0, com: (0.1, 0, 0), inertia: Diagonal(0.001, 0.004, 0.004)),
                Body(name: "output", mass: 1.0, com: ({x}, {y}, 0), inertia: Diagonal(0.003, 0.002, 0.004)),
            ],
            joints: [
                Joint(name: "in", type: Revolute, parent: "ground", child: "input", axis: (1, 0, 0),
                      actuation: Motion, initial: 0.3),
                Joint(name: "u", type: Universal, {universal}),
                Joint(name: "out", type: Revolute, parent: "ground", child: "output", axis: ({c}, {s}, 0),
                      initial: 0.3 {extra}),
            ],
        )"#,
        x = -0.1 * c,
        y = -0.1 * s,
    ))
}

#[test]
fn a_cardan_joint_follows_the_cardan_law_in_the_tree_and_closing_the_loop() {
    // Closed form (the input cross axis R_x(θ₁) y stays perpendicular to the output one R_b(θ₂) z):
    // tan θ₂ = tan θ₁ / cos β, and dθ₂/dθ₁ = cos β / (1 − sin²β cos²θ₁).
    let beta: f64 = 0.5;
    // Third: the same cross written from the output yoke (first axis z) to the input one (second axis y),
    // in the tree and so run the other way from the ground.
    let forward = r#"parent: "input", child: "output", axis: (0, 1, 0),
                      axis2: (0, 0, 1)"#;
    let backward = r#"parent: "output", child: "input", axis: (0, 0, 1),
                      axis2: (0, 1, 0)"#;
    for (extra, cut_universal, written) in [
        ("", true, forward),
        (", cut: true", false, forward),
        (", cut: true", false, backward),
    ] {
        let m = cardan(beta, extra, written);
        let diag = m.diagnostics();
        assert_eq!(diag.dof, 1, "{diag:?}");
        // Closing the loop the universal joint has no coordinates; in the tree it has two (`u.1`, `u.2`).
        assert_eq!(
            m.joint_index("u").is_some(),
            cut_universal,
            "{:?}",
            m.coord_names()
        );
        let (ti, to) = (slot(&m, "in"), slot(&m, "out"));
        let mut d = Data::new(&m);
        let mut guess: Vec<f64> = m.dependent().iter().map(|&k| m.q0()[k]).collect();
        let mut worst: (f64, f64) = (0.0, 0.0);
        let omega = 1.5;
        for i in 0..60 {
            let t1 = 0.3 + i as f64 * 0.1;
            m.solve_state(&mut d, &[t1], &[omega], &guess).unwrap();
            m.dependent_values(&d, &mut guess);
            let (q, qd) = joint_states(&m, &mut d);
            assert!((q[ti] - t1).abs() < 1e-15);
            let t2 = t1.sin().atan2(t1.cos() * beta.cos());
            let dt2 = beta.cos() / (1.0 - (beta.sin() * t1.cos()).powi(2));
            let wrapped = (q[to] - t2 + PI).rem_euclid(2.0 * PI) - PI;
            worst.0 = worst.0.max(wrapped.abs());
            worst.1 = worst.1.max((qd[to] - omega * dt2).abs());
        }
        assert!(
            worst.0 < 1e-10 && worst.1 < 1e-9,
            "universal {}: angle error {:e} rad, rate error {:e} rad/s",
            if cut_universal { "cut" } else { "in the tree" },
            worst.0,
            worst.1
        );
    }
}

/// A body hanging 0.6 m below a ball joint at the origin, its centre of mass on the body's −z axis.
const BALL: &str = r#"Mechanism(
    name: "ball pendulum",
    gravity: (0, 0, -9.81),
    bodies: [
        Body(name: "bob", mass: 1.5, com: (0, 0, -0.6), inertia: Diagonal(0.02, 0.03, 0.01)),
    ],
    joints: [
        Joint(name: "ball", type: Spherical, parent: "ground", child: "bob"),
    ],
)"#;

#[test]
fn a_ball_joint_pendulum_turns_by_intrinsic_xyz_angles_and_obeys_euler_about_the_pivot() {
    // The same pendulum three ways: as written, with the joint written from the bob to the ground (the
    // chain runs the other way), and with turned joint frames (a ground frame and a bob frame with rpy).
    let rotated = BALL
        .replace(
            "gravity: (0, 0, -9.81),",
            "gravity: (0, 0, -9.81),\n    ground: { \"tilted\": (rpy: (0.3, -0.2, 0.5)) },",
        )
        .replace(
            "inertia: Diagonal(0.02, 0.03, 0.01)),",
            "inertia: Diagonal(0.02, 0.03, 0.01),\n             frames: { \"top\": (rpy: (0.1, 0.2, -0.4)) }),",
        )
        .replace(
            r#"parent: "ground", child: "bob""#,
            r#"parent: "ground.tilted", child: "bob.top""#,
        );
    let reversed = BALL.replace(
        r#"parent: "ground", child: "bob""#,
        r#"parent: "bob", child: "ground""#,
    );
    assert!(rotated.contains("bob.top") && reversed.contains(r#"parent: "bob""#));
    let (mass, g) = (1.5, V3::new(0.0, 0.0, -9.81));
    let ic = M3::from_diagonal(&V3::new(0.02, 0.03, 0.01));
    for (variant, text) in [
        ("as written", BALL),
        ("reversed", &reversed),
        ("turned frames", &rotated),
    ] {
        let m = mech(text);
        // Coordinates run down the tree (reversed: ball.3 first); the joint outputs keep file order.
        let mut names = m.coord_names();
        names.sort();
        assert_eq!(names, ["ball.1", "ball.2", "ball.3"], "{variant}");
        assert_eq!(m.n_free(), 3);
        let b = m.body_index("bob").unwrap();
        for (u, ud) in [
            ([0.3, -0.2, 0.7], [0.0, 0.0, 0.0]),
            ([-0.5, 0.4, -1.1], [0.8, -0.3, 1.2]),
            ([1.0, 0.9, 2.0], [-0.2, 0.5, 0.1]),
        ] {
            let mut d = Data::new(&m);
            m.solve_state(&mut d, &u, &ud, &[]).unwrap();
            let r = d.rot[b];
            if variant == "as written" {
                // R = R_x(α) R_y(β) R_z(γ), each rotation about the axis the previous ones turned.
                let want = Rotation3::from_axis_angle(&V3::x_axis(), u[0])
                    * Rotation3::from_axis_angle(&V3::y_axis(), u[1])
                    * Rotation3::from_axis_angle(&V3::z_axis(), u[2]);
                assert!((r - want.matrix()).abs().max() < 1e-14);
            }
            // The pivot stays at the origin.
            assert!(
                d.pos[b].norm() < 1e-15,
                "{variant}: pivot at {:?}",
                d.pos[b]
            );
            let mut udd = [0.0; 3];
            m.forward_dynamics(&mut d, &[], &[], &mut udd).unwrap();
            m.accelerations(&mut d, true);
            // Euler's equations about the fixed pivot: I_O α + ω × (I_O ω) = c × m g, with
            // I_O = R I_c Rᵀ + m (|c|² 1 − c cᵀ) and c the centre of mass (world).
            let c = r * V3::new(0.0, 0.0, -0.6);
            let io = r * ic * r.transpose()
                + mass * (M3::identity() * c.norm_squared() - c * c.transpose());
            let w = d.w[b];
            let alpha = io
                .lu()
                .solve(&(c.cross(&(g * mass)) - w.cross(&(io * w))))
                .unwrap();
            assert!(
                (d.al[b] - alpha).norm() < 1e-11 * alpha.norm().max(1.0),
                "{variant}: angular acceleration {:?} against Euler's {:?}",
                d.al[b],
                alpha
            );
            assert!(d.point_acceleration(b, &V3::zeros()).norm() < 1e-12);
        }
    }
}

#[test]
fn a_ball_joint_pendulum_swings_with_the_physical_pendulum_period_and_keeps_its_energy() {
    // Small swing about x: T = 2π √(I_x,pivot / (m g L)), I_x,pivot = 0.02 + 1.5 · 0.6²; the 1e-3 rad amplitude
    // lengthens it by θ²/16 ≈ 6e-8.
    let m = mech(BALL);
    let period = 2.0 * PI * ((0.02 + 1.5 * 0.36) / (1.5 * 9.81 * 0.6f64)).sqrt();
    let measured = swing_period(&m, &[1e-3, 0.0, 0.0], 1e-3, 3500);
    assert!(
        (measured / period - 1.0).abs() < 1e-5,
        "period {measured} s against {period} s"
    );
    // A large three-dimensional swing with spin keeps its energy (rk4 at 1 ms for 2 s).
    let mut energies = Vec::new();
    rk4(
        &m,
        &[0.9, -0.6, 0.4],
        &[1.0, 2.0, -3.0],
        1e-3,
        2000,
        |_, d| {
            let (t, v) = m.energy(d);
            energies.push(t + v);
        },
    );
    let e0 = energies[0];
    let worst = energies
        .iter()
        .map(|e| ((e - e0) / e0).abs())
        .fold(0.0f64, f64::max);
    assert!(worst < 1e-6, "relative energy drift {worst:e}");
}

#[test]
fn a_body_on_an_inclined_cylinder_slides_with_the_axial_gravity_and_turns_with_its_torque() {
    // Axis a at 30° to the horizontal in the x–z plane; centre of mass 0.2 m off the axis along y.
    // Sliding and turning are decoupled (their centre-of-mass velocities are perpendicular), so
    // s̈ = g·a and θ̈ = ((c × m g)·a) / (I_aa + m r²), r the distance of the centre of mass from the axis.
    let (ph, m_, r) = (PI / 6.0, 2.0, 0.2);
    let a = V3::new(ph.cos(), 0.0, ph.sin());
    let m = mech(&format!(
        r#"Mechanism(
            name: "cylinder",
            gravity: (0, 0, -9.81),
            bodies: [
                Body(name: "sleeve", mass: {m_}, com: (0, {r}, 0), inertia: Diagonal(0.05, 0.05, 0.05)),
            ],
            joints: [
                Joint(name: "c", type: Cylindrical, parent: "ground", child: "sleeve", axis: ({}, 0, {})),
            ],
        )"#,
        a.x, a.z
    ));
    assert_eq!(m.coord_names(), ["c.1", "c.2"]);
    let mut d = Data::new(&m);
    for th in [0.0, 0.8, -2.0] {
        m.solve_state(&mut d, &[0.1, th], &[0.0, 0.0], &[]).unwrap();
        let mut udd = [0.0; 2];
        m.forward_dynamics(&mut d, &[], &[], &mut udd).unwrap();
        let g = V3::new(0.0, 0.0, -9.81);
        let c = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(a), th)
            * V3::new(0.0, r, 0.0);
        let s_dd = g.dot(&a);
        let th_dd = c.cross(&(g * m_)).dot(&a) / (0.05 + m_ * r * r);
        assert!(
            (udd[0] - s_dd).abs() < 1e-12 && (udd[1] - th_dd).abs() < 1e-12,
            "θ = {th}: {udd:?} against ({s_dd}, {th_dd})"
        );
    }
}

#[test]
fn a_body_on_an_incline_accelerates_with_the_in_plane_gravity_and_does_not_turn() {
    // A free planar body: the plane's reaction is normal to it and has no moment about the normal, so the
    // centre of mass accelerates with g − (g·n) n and the angular acceleration is zero, whatever the offset
    // of the centre of mass from the joint frame.
    let n = V3::new(0.0, 0.5f64.sin(), 0.5f64.cos());
    let m = mech(&format!(
        r#"Mechanism(
            name: "incline",
            gravity: (0, 0, -9.81),
            bodies: [
                Body(name: "block", mass: 3.0, com: (0.1, -0.05, 0.02), inertia: Diagonal(0.01, 0.02, 0.03)),
            ],
            joints: [
                Joint(name: "p", type: Planar, parent: "ground", child: "block", axis: (0, {}, {})),
            ],
        )"#,
        n.y, n.z
    ));
    assert_eq!(m.coord_names(), ["p.1", "p.2", "p.3"]);
    let b = m.body_index("block").unwrap();
    let mut d = Data::new(&m);
    let g = V3::new(0.0, 0.0, -9.81);
    let expected = g - n * g.dot(&n);
    for (u, ud) in [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([0.3, -0.2, 1.1], [0.5, 0.1, 0.0]),
    ] {
        m.solve_state(&mut d, &u, &ud, &[]).unwrap();
        let mut udd = [0.0; 3];
        m.forward_dynamics(&mut d, &[], &[], &mut udd).unwrap();
        m.accelerations(&mut d, true);
        let com = d.pos[b] + d.rot[b] * V3::new(0.1, -0.05, 0.02);
        let acc = d.point_acceleration(b, &com);
        assert!(
            (acc - expected).norm() < 1e-12 && d.al[b].norm() < 1e-12,
            "centre-of-mass acceleration {acc:?} against {expected:?}, angular {:?}",
            d.al[b]
        );
    }
}

/// The spatial RSSR linkage of `diagrams/mechanisms/rssr.mech.ron` (a crank about z at the origin, 0.12 m;
/// a rocker about x at G = (0.05, 0.15, 0.05), 0.25 m; a 0.3 m coupler with ball joints at both ends), with
/// the crank at `crank` rad, driven or passive.
fn rssr(crank: f64, driven: bool) -> Mechanism {
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../diagrams/mechanisms/rssr.mech.ron");
    let text = std::fs::read_to_string(&p).unwrap();
    let shipped = "initial: 0.0,\n              actuation: Motion";
    assert!(
        text.contains(shipped),
        "{} changed: update this test",
        p.display()
    );
    let act = if driven { ", actuation: Motion" } else { "" };
    mech(&text.replace(shipped, &format!("initial: {crank}{act}")))
}

#[test]
fn a_spatial_rssr_linkage_assembles_to_its_closed_form_rocker_angle_and_keeps_its_energy() {
    // Closed form: the rocker tip B(φ) = G + b (0, cos φ, sin φ) stays L from the crank tip A(θ), so with
    // D = A − G, D_y cos φ + D_z sin φ = (|D|² + b² − L²) / (2b): φ = atan2(D_z, D_y) ± acos(k / |D_yz|).
    let (a, b, l) = (0.12f64, 0.25f64, 0.3f64);
    let gp = V3::new(0.05, 0.15, 0.05);
    for i in 0..12 {
        let th = i as f64 * PI / 6.0;
        let m = rssr(th, true);
        let diag = m.diagnostics();
        // Ball `a` joins the tree (three coordinates), ball `b` closes the loop (three point rows).
        assert_eq!(
            (diag.dof, diag.constraints, diag.rank),
            (2, 3, 3),
            "{diag:?}"
        );
        let names = m.coord_names();
        let rocker = names.iter().position(|n| *n == "rocker").unwrap();
        let phi = m.q0()[rocker];
        let dv = V3::new(a * th.cos(), a * th.sin(), 0.0) - gp;
        let k = (dv.norm_squared() + b * b - l * l) / (2.0 * b);
        let base = dv.z.atan2(dv.y);
        let spread = (k / dv.y.hypot(dv.z)).acos();
        let wrap = |x: f64| (x + PI).rem_euclid(2.0 * PI) - PI;
        let err = wrap(phi - base - spread)
            .abs()
            .min(wrap(phi - base + spread).abs());
        assert!(
            err < 1e-10,
            "θ = {th}: rocker {phi} rad, closed form off by {err:e}"
        );
    }
    // Released with the crank turning: the energy stays (rk4 at 1 ms for 2 s).
    let m = rssr(0.4, false);
    let u0: Vec<f64> = m.independent().iter().map(|&k| m.q0()[k]).collect();
    let crank = m.coord_names().iter().position(|n| *n == "crank").unwrap();
    let ud0: Vec<f64> = m
        .independent()
        .iter()
        .map(|&k| if k == crank { 6.0 } else { 0.5 })
        .collect();
    let mut energies = Vec::new();
    let mut residual: f64 = 0.0;
    rk4(&m, &u0, &ud0, 1e-3, 2000, |_, d| {
        let (t, v) = m.energy(d);
        energies.push(t + v);
        residual = residual.max(m.residual(d));
    });
    let e0 = energies[0];
    let worst = energies
        .iter()
        .map(|e| ((e - e0) / e0.abs()).abs())
        .fold(0.0f64, f64::max);
    assert!(worst < 1e-6, "relative energy drift {worst:e}");
    assert!(residual < 1e-10, "loop residual {residual:e}");
}

#[test]
fn each_compound_joint_closing_a_loop_allows_exactly_the_motion_of_the_same_joint_in_the_tree() {
    // The same joint twice between the same frames: the first joins the tree (its parts give the motion), the
    // second closes the loop. Its rows must hold for every motion the parts make, so they add no constraint:
    // the rank stays 0, the degrees of freedom those of the joint, and the residual 0 at any state.
    for (kind, extra, dof) in [
        ("Spherical", "", 3),
        ("Universal", ", axis: (0.6, 0, 0.8), axis2: (0, 1, 0)", 2),
        ("Cylindrical", ", axis: (0.6, 0, 0.8)", 2),
        ("Planar", ", axis: (0, 0.6, 0.8)", 3),
    ] {
        let m = mech(&format!(
            r#"Mechanism(
                ground: {{"f": (origin: (0.1, 0.2, 0.3), rpy: (0.2, -0.4, 0.9))}},
                bodies: [
                    Body(name: "b", mass: 2.0, com: (0.1, 0.05, -0.2), inertia: Diagonal(0.03, 0.04, 0.05),
                         frames: {{"j": (origin: (0.05, 0, 0.1), rpy: (-0.3, 0.5, 0.2))}}),
                ],
                joints: [
                    Joint(name: "tree", type: {kind}, parent: "ground.f", child: "b.j"{extra}),
                    Joint(name: "loop", type: {kind}, parent: "ground.f", child: "b.j"{extra}, cut: true),
                ],
            )"#
        ));
        let diag = m.diagnostics();
        assert_eq!((diag.dof, diag.rank), (dof, 0), "{kind}: {diag:?}");
        let mut d = Data::new(&m);
        let mut worst: f64 = 0.0;
        for i in 0..20 {
            let u: Vec<f64> = (0..dof)
                .map(|k| ((i * 7 + k * 3) as f64).sin() * 1.2)
                .collect();
            m.solve_state(&mut d, &u, &vec![0.0; dof], &[]).unwrap();
            worst = worst.max(m.residual(&d));
        }
        assert!(worst < 1e-14, "{kind}: residual {worst:e}");
    }
}

#[test]
fn a_compound_joint_in_the_tree_starts_from_its_parts_initial_values_and_rates() {
    let m = mech(&BALL.replace(
        r#"child: "bob")"#,
        r#"child: "bob", initials: [0.3, -0.2, 0.7], initial_velocities: [0.5, 0.0, -1.0])"#,
    ));
    assert_eq!(m.coord_names(), ["ball.1", "ball.2", "ball.3"]);
    assert_eq!(m.q0(), [0.3, -0.2, 0.7]);
    assert_eq!(m.qd0(), [0.5, 0.0, -1.0]);
}

#[test]
fn the_conditioning_indicator_falls_as_a_tree_ball_joint_nears_its_gimbal_singularity() {
    // |cos β| of the middle angle: the determinant of the map from (α̇, β̇, γ̇) to the angular velocity
    // (unit columns x, R_x(α) y, R_x(α) R_y(β) z).
    let m = mech(BALL);
    let mut d = Data::new(&m);
    for beta in [0.0f64, 0.7, 1.4, 1.55, -1.5705] {
        m.solve_state(&mut d, &[0.3, beta, -0.4], &[0.0; 3], &[])
            .unwrap();
        let rx = Rotation3::from_axis_angle(&V3::x_axis(), 0.3);
        let ry = Rotation3::from_axis_angle(&V3::y_axis(), beta);
        let cols = M3::from_columns(&[V3::x(), rx * V3::y(), rx * ry * V3::z()]);
        let det = cols.determinant().abs();
        assert!(
            (m.conditioning(&mut d) - det).abs() < 1e-15,
            "β = {beta}: {} against {det}",
            m.conditioning(&mut d)
        );
    }
}
