//! Isoglide3 kinematics specification: round trips, the paper's equations, rates against finite
//! differences, reach limits, the paper's circle, and workspace convergence against a semi-analytic volume.

use glide_ig3::kinematics::{
    fk_branches, ik_branches, ik_without_angles, joint_accels, joint_rates, leg_ab, margins,
    paper_residuals, solve_leg,
};
use glide_ig3::trajectory::Circle;
use glide_ig3::workspace::{Workspace, volume_semi_analytic};
use glide_ig3::{KinError, Robot, ik};

/// A deterministic generator of points in the stroke box (Knuth's MMIX LCG).
struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn point(&mut self, r: &Robot) -> [f64; 3] {
        std::array::from_fn(|i| {
            let (lo, hi) = r.stroke_limits(i);
            lo + (hi - lo) * self.unit()
        })
    }
}

const BRANCHES: [[i8; 3]; 8] = [
    [1, 1, 1],
    [1, 1, -1],
    [1, -1, 1],
    [1, -1, -1],
    [-1, 1, 1],
    [-1, 1, -1],
    [-1, -1, 1],
    [-1, -1, -1],
];

#[test]
fn round_trips_and_the_paper_equations_hold_on_every_branch() {
    let r = Robot::default();
    let mut g = Lcg(1);
    let mut tested = 0;
    while tested < 2000 {
        let p = g.point(&r);
        // Keep points away from singularities, where angles are ill-conditioned.
        if margins(&r, p).iter().any(|m| m.is_none_or(|m| m < 0.05)) {
            continue;
        }
        for b in BRANCHES {
            let pose = ik_branches(&r, p, b).unwrap();
            // Eq. (10): the sliders follow the platform, and FK returns P.
            let back = fk_branches(&r, pose.d, b).unwrap();
            for i in 0..3 {
                assert!((back.p[i] - p[i]).abs() <= 1e-12 && (pose.d[i] - p[i]).abs() <= 1e-12);
                for k in 0..2 {
                    assert!((back.theta[i][k] - pose.theta[i][k]).abs() <= 1e-12);
                }
                // The branch is the sign of sin(θi2 - θi1).
                assert_eq!(
                    (pose.theta[i][1] - pose.theta[i][0]).sin().signum() as i8,
                    b[i]
                );
            }
            // The angles satisfy the paper's equations (1)-(9) themselves.
            for (k, res) in paper_residuals(&r, &pose).iter().enumerate() {
                assert!(
                    res.abs() <= 1e-12,
                    "eq. ({}) residual {res} at {p:?}, branch {b:?}",
                    k + 1
                );
            }
        }
        tested += 1;
    }
}

#[test]
fn the_batched_ik_gives_the_per_leg_solvers_numbers_bit_for_bit() {
    // `ik_branches` runs the six arctangents of an equal-link robot in one batch; the reference is
    // `solve_leg`, one leg at a time with the scalar arctangent. Random points of the stroke box, and points
    // where a leg's (a, b) has a zero component (the batch's scalar fallback).
    let r = Robot::default();
    assert_eq!(r.l1, r.l2, "the default robot has equal links");
    let mut g = Lcg(5);
    let mut points: Vec<[f64; 3]> = (0..5000).map(|_| g.point(&r)).collect();
    points.push([r.l, r.l, r.d - r.l]);
    points.push([0.62, r.l, 0.0]);
    for p in points {
        for b in BRANCHES {
            let Ok(pose) = ik_branches(&r, p, b) else {
                continue;
            };
            for i in 0..3 {
                let (a, bb) = leg_ab(&r, i, p);
                let (t, m, rr) = solve_leg(&r, i, a, bb, b[i]).unwrap();
                for k in 0..2 {
                    assert_eq!(
                        pose.theta[i][k].to_bits(),
                        t[k].to_bits(),
                        "{p:?} {b:?} leg {i}"
                    );
                }
                assert_eq!(pose.margin[i].to_bits(), m.to_bits());
                assert_eq!(pose.reach[i].to_bits(), rr.to_bits());
            }
        }
    }
}

#[test]
fn joint_rates_and_accelerations_match_central_differences() {
    // θ(t) along the paper's circle; central differences of the IK angles with h = 1e-4 s have error
    // O(h^2) ≈ 1e-8 relative to the rates here.
    let r = Robot::default();
    let c = Circle {
        center: r.home,
        radius: 0.3,
        axes: (0, 1),
        period: 5.0,
        phase: 0.3,
        ramp: 0.0,
    };
    let h = 1e-4;
    for k in 0..50 {
        let t = 0.05 + 0.1 * k as f64;
        let s = c.sample(t);
        let pose = ik(&r, s.p).unwrap();
        let rates = joint_rates(&r, &pose, s.v).unwrap();
        let acc = joint_accels(&r, &pose, s.v, s.a).unwrap();
        let th = |tt: f64| ik(&r, c.sample(tt).p).unwrap().theta;
        let (tp, tm, t0) = (th(t + h), th(t - h), pose.theta);
        for i in 0..3 {
            for j in 0..2 {
                let fd1 = (tp[i][j] - tm[i][j]) / (2.0 * h);
                let fd2 = (tp[i][j] - 2.0 * t0[i][j] + tm[i][j]) / (h * h);
                assert!(
                    (rates[i][j] - fd1).abs() < 1e-6,
                    "rate θ{}{} at t={t}: {} vs {fd1}",
                    i + 1,
                    j + 1,
                    rates[i][j]
                );
                assert!(
                    (acc[i][j] - fd2).abs() < 1e-3,
                    "accel θ{}{} at t={t}: {} vs {fd2}",
                    i + 1,
                    j + 1,
                    acc[i][j]
                );
            }
        }
    }
}

#[test]
fn unreachable_poses_name_the_leg_and_margins_vanish_at_the_reach_limit() {
    let r = Robot::default();
    // Leg 3 spans (x, D - L - y); at x = 0.9, y = -0.2 it needs r = sqrt(0.81 + 0.85^2) > 1.
    match ik(&r, [0.9, -0.2, 0.1]) {
        Err(KinError::Unreachable {
            leg: 3, reach, max, ..
        }) => {
            assert!((reach - (0.81f64 + 0.85 * 0.85).sqrt()).abs() < 1e-12);
            assert_eq!(max, 1.0);
        }
        other => panic!("expected leg 3 unreachable, got {other:?}"),
    }
    let e = ik(&r, [0.9, -0.2, 0.1]).unwrap_err().to_string();
    assert!(e.contains("leg 3") && e.contains("1.237942"), "{e}");
    // Outside a stroke.
    assert!(matches!(
        ik(&r, [0.5, 0.25, 0.9]),
        Err(KinError::Stroke { leg: 3, .. })
    ));
    // Approaching the outer limit of leg 2 (a = z, b = x - L) along x: the margin follows the closed form
    // 2 r sqrt(1 - r^2) for L1 = L2 = 0.5 and goes to zero.
    let mut last = 1.0;
    for k in 1..=6 {
        let gap = 10f64.powi(-k);
        let rr = 1.0 - gap;
        let z = 0.35;
        let x = r.l + (rr * rr - z * z).sqrt();
        let m = margins(&r, [x, 0.25, z])[1].unwrap();
        let closed = 2.0 * rr * (1.0 - rr * rr).sqrt();
        assert!((m - closed).abs() < 1e-9, "{m} vs {closed}");
        assert!(m < last);
        last = m;
    }
    assert!(last < 3e-3);
    // And at the degenerate inner limit r -> 0 (L1 = L2): leg 1 with y = L, z -> 0.
    let m = margins(&r, [0.5, r.l, 1e-9])[0].unwrap();
    assert!(m < 1e-8, "{m}");
    // Exactly there the links fold onto each other: the pose is still solved, θ12 - θ11 = ±π, the margin is
    // 0, and the paper's equations hold.
    for b in [1, -1] {
        let pose = ik_branches(&r, [0.5, r.l, 0.0], [b, 1, 1]).unwrap();
        assert_eq!(pose.margin[0], 0.0);
        assert!(((pose.theta[0][1] - pose.theta[0][0]).abs() - std::f64::consts::PI).abs() < 1e-12);
        assert!(paper_residuals(&r, &pose).iter().all(|e| e.abs() < 1e-12));
    }
}

#[test]
fn the_papers_circle_is_reachable_with_margin_above_0_6() {
    // The 0.3 m circle about P0 in the x-y plane. Analytically (docs/isoglide3.md) leg 3 has the smallest
    // margin: r^2 = x^2 + (D - L - y)^2 = 0.5 + 0.3 sin φ - 0.24 cos φ spans 0.5 ± sqrt(0.09 + 0.0576), and
    // margin = 2 r sqrt(1 - r^2) for L1 = L2 = 0.5, so the minimum is 2 sqrt(r2 (1 - r2)) at r2 = 0.5 - 0.3842.
    let r = Robot::default();
    let c = Circle {
        center: r.home,
        radius: 0.3,
        axes: (0, 1),
        period: 5.0,
        phase: 0.0,
        ramp: 0.0,
    };
    let mut worst = [f64::INFINITY; 3];
    for k in 0..20000 {
        let pose = ik(&r, c.sample(5.0 * k as f64 / 20000.0).p).expect("circle point reachable");
        for i in 0..3 {
            worst[i] = worst[i].min(pose.margin[i]);
        }
    }
    let r2 = 0.5 - (0.09f64 + 0.0576).sqrt();
    let analytic = 2.0 * (r2 * (1.0 - r2)).sqrt();
    let min = worst.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(min >= 0.6, "{worst:?}");
    assert!(
        (min - analytic).abs() < 1e-6,
        "min margin {min}, analytic {analytic}"
    );
    assert!(
        worst[2] < worst[0] && worst[2] < worst[1],
        "leg 3 is the limiting leg: {worst:?}"
    );
}

#[test]
fn workspace_volume_converges_to_the_semi_analytic_value() {
    // Reference: the exact admissible z-length per (x, y), integrated on a 2000 × 2000 midpoint grid. It
    // differs from 4000 × 4000 by under 1e-5 relative (measured), far below the grid errors tested here.
    // Counting grid cells has a boundary error of order h with changing sign (cells cut by a boundary are in
    // or out), so the error does not fall monotonically; it stays inside an O(h) envelope, measured at
    // |error| <= 0.2 h (relative, h in m) from 4 cm down to 5 mm.
    let r = Robot::default();
    for m in [0.0, 0.2, 0.5] {
        let reference = volume_semi_analytic(&r, m, 2000);
        let coarse = volume_semi_analytic(&r, m, 1000);
        assert!(
            (reference - coarse).abs() / reference < 5e-5,
            "reference not converged: {reference} vs {coarse}"
        );
        for h in [0.04, 0.02, 0.01, 0.005] {
            let err = (Workspace::compute(&r, h, m).volume() - reference).abs() / reference;
            assert!(
                err <= 0.2 * h,
                "margin {m}, h = {h}: relative error {err:.2e} above 0.2 h"
            );
        }
    }
    // A stricter margin gives a smaller workspace, and the stroke box (1 m^3) bounds it.
    let v0 = volume_semi_analytic(&r, 0.0, 500);
    let v5 = volume_semi_analytic(&r, 0.5, 500);
    assert!(v5 < v0 && v0 <= 1.0 + 1e-12);
}

#[test]
fn the_shipped_robot_file_is_the_default_design_and_bad_files_are_located() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../diagrams/robots/isoglide3.ron");
    assert_eq!(Robot::load(&path).unwrap(), Robot::default());
    match Robot::parse("Robot(\n  l1: 0.5,\n  l3: 2.0,\n)", "x.ron") {
        Err(glide_ig3::RobotError::Parse { line: 3, .. }) => {}
        other => panic!("{other:?}"),
    }
    assert!(
        Robot::parse("Robot(l1: -1.0)", "x.ron")
            .unwrap_err()
            .to_string()
            .contains("l1")
    );
    let mut r = Robot::default();
    r.set("l1", &[0.6]).unwrap();
    assert_eq!(r.l1, 0.6);
    assert!(r.set("branch", &[1.0, 0.0, 1.0]).is_err());
    assert!(r.set("nope", &[1.0]).is_err());
}

#[test]
fn ik_without_angles_is_ik_less_the_angles_with_the_same_errors() {
    // Second method: the full IK. Over a grid of the workspace and beyond it (out of stroke, out of reach,
    // not finite), the slider positions, margins and reaches are bitwise the full IK's, the angles NaN, and
    // every error the same.
    let r = Robot::default();
    let mut solved = 0;
    let mut failed = 0;
    for i in 0..=12 {
        for j in 0..=12 {
            for k in 0..=12 {
                let p = [
                    -0.2 + 0.1 * i as f64,
                    -0.2 + 0.1 * j as f64,
                    -0.2 + 0.1 * k as f64,
                ];
                match (ik(&r, p), ik_without_angles(&r, p)) {
                    (Ok(a), Ok(b)) => {
                        assert_eq!((a.d, a.p, a.margin, a.reach), (b.d, b.p, b.margin, b.reach));
                        assert!(b.theta.iter().flatten().all(|t| t.is_nan()));
                        solved += 1;
                    }
                    (Err(a), Err(b)) => {
                        assert_eq!(a.to_string(), b.to_string());
                        failed += 1;
                    }
                    (a, b) => panic!("{p:?}: {a:?} against {b:?}"),
                }
            }
        }
    }
    assert!(
        solved > 100 && failed > 100,
        "{solved} solved, {failed} failed"
    );
    let nan = [f64::NAN, 0.5, 0.3];
    assert_eq!(
        ik(&r, nan).unwrap_err().to_string(),
        ik_without_angles(&r, nan).unwrap_err().to_string()
    );
}
