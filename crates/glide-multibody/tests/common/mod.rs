//! Helpers shared by the multibody integration tests.

use glide_multibody::{Data, Mechanism};

/// Fixed-step RK4 on the free independent coordinates of `m` (no inputs), returning the states at each step.
pub fn rk4(
    m: &Mechanism,
    u0: &[f64],
    ud0: &[f64],
    h: f64,
    steps: usize,
    mut each: impl FnMut(f64, &mut Data),
) {
    let mut d = Data::new(m);
    let n = u0.len();
    let nd = m.dependent().len();
    let (mut u, mut ud) = (u0.to_vec(), ud0.to_vec());
    let mut guess = vec![0.0; nd];
    m.solve_state(
        &mut d,
        &u,
        &ud,
        &m.dependent().iter().map(|&k| m.q0()[k]).collect::<Vec<_>>(),
    )
    .unwrap();
    m.dependent_values(&d, &mut guess);
    each(0.0, &mut d);
    let f = |u: &[f64], ud: &[f64], g: &[f64], out: &mut [f64]| {
        let mut d2 = Data::new(m);
        m.rhs(&mut d2, u, ud, &[], &[], g, out).unwrap();
    };
    for s in 0..steps {
        let (mut k1, mut k2, mut k3, mut k4) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        f(&u, &ud, &guess, &mut k1);
        let u2: Vec<f64> = (0..n).map(|i| u[i] + 0.5 * h * ud[i]).collect();
        let ud2: Vec<f64> = (0..n).map(|i| ud[i] + 0.5 * h * k1[i]).collect();
        f(&u2, &ud2, &guess, &mut k2);
        let u3: Vec<f64> = (0..n).map(|i| u[i] + 0.5 * h * ud2[i]).collect();
        let ud3: Vec<f64> = (0..n).map(|i| ud[i] + 0.5 * h * k2[i]).collect();
        f(&u3, &ud3, &guess, &mut k3);
        let u4: Vec<f64> = (0..n).map(|i| u[i] + h * ud3[i]).collect();
        let ud4: Vec<f64> = (0..n).map(|i| ud[i] + h * k3[i]).collect();
        f(&u4, &ud4, &guess, &mut k4);
        for i in 0..n {
            u[i] += h / 6.0 * (ud[i] + 2.0 * ud2[i] + 2.0 * ud3[i] + ud4[i]);
            ud[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        m.solve_state(&mut d, &u, &ud, &guess).unwrap();
        m.dependent_values(&d, &mut guess);
        each((s + 1) as f64 * h, &mut d);
    }
}

/// The time between the first two maxima of coordinate 0 in an rk4 run from rest at `u0` (each maximum at the
/// linearly interpolated zero of its rate).
pub fn swing_period(m: &Mechanism, u0: &[f64], h: f64, steps: usize) -> f64 {
    let mut prev = (0.0, 0.0);
    let mut maxima = Vec::new();
    rk4(m, u0, &vec![0.0; u0.len()], h, steps, |t, d| {
        let qd = d.qd[0];
        if prev.1 > 0.0 && qd <= 0.0 {
            maxima.push(prev.0 + (t - prev.0) * prev.1 / (prev.1 - qd));
        }
        prev = (t, qd);
    });
    assert!(maxima.len() >= 2, "fewer than two maxima: {maxima:?}");
    maxima[1] - maxima[0]
}
