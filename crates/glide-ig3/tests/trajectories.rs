//! Trajectory specification: boundary conditions from the definitions, and velocity and acceleration
//! against central differences of position (an independent check of the hand-derived derivatives).

use glide_ig3::trajectory::{Circle, Line, Profile, Sample, Waypoints};

fn check_derivatives(f: &dyn Fn(f64) -> Sample, t0: f64, t1: f64) {
    let h = 1e-5;
    for k in 1..200 {
        let t = t0 + (t1 - t0) * k as f64 / 200.0;
        let (a, b, c) = (f(t - h), f(t), f(t + h));
        for i in 0..3 {
            let v = (c.p[i] - a.p[i]) / (2.0 * h);
            let acc = (c.v[i] - a.v[i]) / (2.0 * h);
            assert!(
                (v - b.v[i]).abs() < 1e-6,
                "velocity {i} at {t}: {} vs {v}",
                b.v[i]
            );
            assert!(
                (acc - b.a[i]).abs() < 1e-4,
                "acceleration {i} at {t}: {} vs {acc}",
                b.a[i]
            );
        }
    }
}

#[test]
fn circle_starts_at_rest_and_then_runs_at_its_period() {
    let c = Circle {
        center: [0.5, 0.25, 0.35],
        radius: 0.3,
        axes: (0, 1),
        period: 5.0,
        phase: 0.0,
        ramp: 1.0,
    };
    let s0 = c.sample(0.0);
    // Sine to x, cosine to y: the first point is (cx, cy + R, cz).
    assert_eq!(s0.p, [0.5, 0.55, 0.35]);
    assert_eq!(s0.v, [0.0; 3]);
    assert_eq!(s0.a, [0.0; 3]);
    let w = 2.0 * std::f64::consts::PI / 5.0;
    for k in 0..100 {
        let t = 1.0 + 0.1 * k as f64;
        let s = c.sample(t);
        let rad = ((s.p[0] - 0.5).powi(2) + (s.p[1] - 0.25).powi(2)).sqrt();
        let speed = (s.v[0].powi(2) + s.v[1].powi(2)).sqrt();
        let accel = (s.a[0].powi(2) + s.a[1].powi(2)).sqrt();
        assert!(
            (rad - 0.3).abs() < 1e-12
                && (speed - 0.3 * w).abs() < 1e-12
                && (accel - 0.3 * w * w).abs() < 1e-12
        );
        assert_eq!(s.p[2], 0.35);
        // After the ramp the motion is periodic with the stated period.
        let later = c.sample(t + 5.0);
        assert!((later.p[0] - s.p[0]).abs() < 1e-12 && (later.p[1] - s.p[1]).abs() < 1e-12);
    }
    check_derivatives(&|t| c.sample(t), 0.0, 3.0);
}

#[test]
fn line_profiles_reach_the_end_at_rest_with_the_stated_peak_speed() {
    let (from, to) = ([0.5, 0.25, 0.35], [0.7, 0.1, 0.4]);
    let dist = ((0.2f64).powi(2) + 0.15f64.powi(2) + 0.05f64.powi(2)).sqrt();
    for (profile, peak) in [
        // Quintic: s' peaks at τ = 1/2 with 30/16 = 1.875 / T.
        (Profile::Quintic, 1.875 * dist / 2.0),
        // Trapezoidal with acceleration share f: cruise speed 1 / ((1 - f) T).
        (Profile::Trapezoidal { fraction: 0.25 }, dist / (0.75 * 2.0)),
    ] {
        let l = Line {
            from,
            to,
            start: 0.5,
            duration: 2.0,
            profile,
        };
        assert_eq!(l.sample(0.0).p, from);
        let end = l.sample(2.5);
        assert!(end.p.iter().zip(&to).all(|(a, b)| (a - b).abs() < 1e-15) && end.v == [0.0; 3]);
        let top = (0..=2000)
            .map(|k| l.sample(0.5 + 2.0 * k as f64 / 2000.0))
            .map(|s| s.v.iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        assert!(
            (top - peak).abs() < 1e-6 * peak,
            "{profile:?}: peak {top} vs {peak}"
        );
        if profile == Profile::Quintic {
            check_derivatives(&|t| l.sample(t), 0.5, 2.5);
        }
    }
}

#[test]
fn waypoints_pass_through_their_points_smoothly() {
    let pts = vec![
        [0.5, 0.25, 0.35],
        [0.6, 0.3, 0.35],
        [0.6, 0.4, 0.45],
        [0.5, 0.25, 0.35],
    ];
    let times = vec![0.0, 1.0, 2.5, 4.0];
    let w = Waypoints::new(pts.clone(), times.clone(), false).unwrap();
    for (p, t) in pts.iter().zip(&times) {
        let s = w.sample(*t);
        assert!(
            s.p.iter().zip(p).all(|(a, b)| (a - b).abs() < 1e-12),
            "{s:?} at {t}"
        );
        assert!(s.a.iter().all(|a| a.abs() < 1e-9));
    }
    assert_eq!(w.sample(0.0).v, [0.0; 3]);
    assert!(w.sample(4.0).v.iter().all(|v| v.abs() < 1e-12));
    // Interior velocity: the mean of the neighbouring chords' average velocities (x at point 1: (0.1 + 0)/2).
    assert!((w.sample(1.0).v[0] - 0.05).abs() < 1e-12);
    check_derivatives(&|t| w.sample(t), 0.0, 4.0);
    let rest = Waypoints::new(pts, times, true).unwrap();
    assert!(rest.sample(1.0).v.iter().all(|v| v.abs() < 1e-12));
    assert!(Waypoints::new(vec![[0.0; 3]; 2], vec![1.0, 1.0], false).is_err());
}
