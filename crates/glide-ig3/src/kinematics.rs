//! Closed-form kinematics of the Isoglide3 (Stan et al., Section II): inverse and forward position
//! kinematics with both assembly branches per leg, passive joint rates and accelerations, singularity margins.
//!
//! Each PRRR leg is a planar two-link chain `(a, b) = L1 (cos θi1, sin θi1) + L2 (cos θi2, sin θi2)` with
//! absolute link angles, in coordinates taken from the paper's equations:
//! leg 1 (eqs. 1–2): `a = y - L`, `b = z`; leg 2 (eqs. 4–5): `a = z`, `b = x - L`;
//! leg 3 (eqs. 7–8): `a = x`, `b = D - L - y`. The sliders follow the platform: `P = (d1, d2, d3)` (eq. 10).

use crate::robot::Robot;
use glide_math::{atan2, atan2_n};

/// A kinematics failure, naming the leg (1-based) and the numbers involved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum KinError {
    /// The leg's two links cannot span the distance its joints need.
    #[error(
        "leg {leg} cannot reach: it needs r = {reach:.6} m but its links span [{min:.6}, {max:.6}] m"
    )]
    Unreachable {
        /// Leg, 1-based.
        leg: usize,
        /// Required distance between the leg's first and last revolute joints.
        reach: f64,
        /// |L1 - L2|.
        min: f64,
        /// L1 + L2.
        max: f64,
    },
    /// A slider would leave its stroke.
    #[error(
        "slider {leg} would be at d{leg} = {value:.6} m, outside its stroke [{lo:.6}, {hi:.6}] m"
    )]
    Stroke {
        /// Leg, 1-based.
        leg: usize,
        /// The slider position needed.
        value: f64,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
    /// Joint rates are undefined at a leg singularity.
    #[error(
        "leg {leg} is singular (margin |sin(θ{leg}2 - θ{leg}1)| = {margin:e}): joint rates are undefined"
    )]
    Singular {
        /// Leg, 1-based.
        leg: usize,
        /// Its margin.
        margin: f64,
    },
    /// A coordinate is NaN or infinite.
    #[error("the pose {0:?} is not finite")]
    NotFinite([f64; 3]),
}

/// A solved pose: platform position, slider positions, the six passive link angles, per-leg margins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Platform centre P = (x, y, z) in m.
    pub p: [f64; 3],
    /// Slider positions (d1, d2, d3) in m.
    pub d: [f64; 3],
    /// `[[θ11, θ12], [θ21, θ22], [θ31, θ32]]` in rad, as defined by the paper's equations (1)–(9).
    pub theta: [[f64; 2]; 3],
    /// `|sin(θi2 - θi1)|` per leg: 1 with the links at right angles, 0 stretched or folded.
    pub margin: [f64; 3],
    /// Distance `r` between each leg's first and last revolute joints, in m.
    pub reach: [f64; 3],
}

impl Pose {
    /// The smallest leg margin.
    pub fn min_margin(&self) -> f64 {
        self.margin.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// The leg-plane coordinates `(a, b)` of leg `i` (0-based) for platform position `p`.
#[inline]
pub fn leg_ab(r: &Robot, i: usize, p: [f64; 3]) -> (f64, f64) {
    let [x, y, z] = p;
    match i {
        0 => (y - r.l, z),
        1 => (z, x - r.l),
        _ => (x, r.d - r.l - y),
    }
}

/// Maps a platform velocity or acceleration to leg `i`'s `(a', b')` (the map is linear and constant).
#[inline]
pub fn leg_ab_rate(i: usize, v: [f64; 3]) -> (f64, f64) {
    match i {
        0 => (v[1], v[2]),
        1 => (v[2], v[0]),
        _ => (v[0], -v[1]),
    }
}

/// Cosine of the relative angle `θi2 - θi1` for squared reach `rr`, unclamped.
#[inline]
fn cos_phi(r: &Robot, rr: f64) -> f64 {
    (rr - r.l1 * r.l1 - r.l2 * r.l2) / (2.0 * r.l1 * r.l2)
}

/// Leg `i`'s triangle for target `(a, b)`: `cos φ` (clamped), `sin φ` on `branch`, and the squared reach; an
/// error if the links cannot span it.
#[inline(always)]
fn leg_triangle(
    r: &Robot,
    i: usize,
    a: f64,
    b: f64,
    branch: i8,
) -> Result<(f64, f64, f64), KinError> {
    let rr = a * a + b * b;
    let c = cos_phi(r, rr);
    if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&c) {
        return Err(unreachable(r, i, rr));
    }
    let c = c.clamp(-1.0, 1.0);
    Ok((c, f64::from(branch) * (1.0 - c * c).sqrt(), rr))
}

/// Solves one leg: link angles `(θi1, θi2)`, margin and reach for target `(a, b)` on `branch` (±1).
#[inline]
pub fn solve_leg(
    r: &Robot,
    i: usize,
    a: f64,
    b: f64,
    branch: i8,
) -> Result<([f64; 2], f64, f64), KinError> {
    let (c, s, rr) = leg_triangle(r, i, a, b, branch)?;
    let alpha = atan2(b, a);
    let (t1, t2) = if r.l1 == r.l2 {
        // Equal links: the triangle is isosceles, both links make the half angle φ/2 = atan2(sin φ, 1 + cos φ)
        // with the line from the first joint to the last, so θ1 = α - φ/2 and θ2 = α + φ/2.
        // Folded (c = -1, only at r = 0 when L1 = L2) the half angle is ±π/2, which atan2(0, 0) would miss.
        let half = if c > -1.0 {
            atan2(s, 1.0 + c)
        } else {
            f64::from(branch) * std::f64::consts::FRAC_PI_2
        };
        (alpha - half, alpha + half)
    } else {
        // θ1 = α - atan2(L2 sin φ, L1 + L2 cos φ), θ2 = θ1 + φ.
        let t1 = alpha - atan2(r.l2 * s, r.l1 + r.l2 * c);
        (t1, t1 + atan2(s, c))
    };
    // At r = 0 with L1 = L2 the first angle is arbitrary: α = atan2(0, 0) = 0 picks θ1 = -π/2·branch.
    Ok(([t1, t2], s.abs(), rr.sqrt()))
}

/// Inverse kinematics: slider positions and passive angles for platform position `p`, on the robot's
/// branches, checking reach and strokes.
pub fn ik(r: &Robot, p: [f64; 3]) -> Result<Pose, KinError> {
    ik_branches(r, p, r.branch)
}

/// Inverse kinematics on the given branches.
pub fn ik_branches(r: &Robot, p: [f64; 3], branch: [i8; 3]) -> Result<Pose, KinError> {
    ik_solve(r, p, branch, true)
}

/// [`ik`] without the passive angles (`theta` left NaN): the same checks and errors, the slider
/// positions, margins and reaches, with no arctangent (for the robot with equal links; otherwise the
/// angles come with the solution anyway).
pub fn ik_without_angles(r: &Robot, p: [f64; 3]) -> Result<Pose, KinError> {
    ik_solve(r, p, r.branch, false)
}

fn ik_solve(r: &Robot, p: [f64; 3], branch: [i8; 3], angles: bool) -> Result<Pose, KinError> {
    if p.iter().any(|v| !v.is_finite()) {
        return Err(KinError::NotFinite(p));
    }
    for i in 0..3 {
        let (lo, hi) = r.stroke_limits(i);
        if p[i] < lo - 1e-12 || p[i] > hi + 1e-12 {
            return Err(KinError::Stroke {
                leg: i + 1,
                value: p[i],
                lo,
                hi,
            });
        }
    }
    let mut pose = Pose {
        p,
        d: p,
        theta: [[0.0; 2]; 3],
        margin: [0.0; 3],
        reach: [0.0; 3],
    };
    if r.l1 == r.l2 {
        // Equal links (the default robot): the same numbers as `solve_leg`, with the six arctangents of
        // the three legs in one batch.
        let (mut a, mut b, mut c, mut s) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for i in 0..3 {
            (a[i], b[i]) = leg_ab(r, i, p);
            let rr;
            (c[i], s[i], rr) = leg_triangle(r, i, a[i], b[i], branch[i])?;
            pose.margin[i] = s[i].abs();
            pose.reach[i] = rr.sqrt();
        }
        if !angles {
            pose.theta = [[f64::NAN; 2]; 3];
            return Ok(pose);
        }
        if c.iter().all(|&ci| ci > -1.0) {
            let t = atan2_n(
                [b[0], b[1], b[2], s[0], s[1], s[2]],
                [a[0], a[1], a[2], 1.0 + c[0], 1.0 + c[1], 1.0 + c[2]],
            );
            for i in 0..3 {
                pose.theta[i] = [t[i] - t[3 + i], t[i] + t[3 + i]];
            }
            return Ok(pose);
        }
    }
    for i in 0..3 {
        let (a, b) = leg_ab(r, i, p);
        let (t, m, rr) = solve_leg(r, i, a, b, branch[i])?;
        pose.theta[i] = t;
        pose.margin[i] = m;
        pose.reach[i] = rr;
    }
    Ok(pose)
}

/// The error of leg `i` (0-based) needing the squared reach `rr`.
fn unreachable(r: &Robot, i: usize, rr: f64) -> KinError {
    KinError::Unreachable {
        leg: i + 1,
        reach: rr.sqrt(),
        min: (r.l1 - r.l2).abs(),
        max: r.l1 + r.l2,
    }
}

/// Forward kinematics: platform position and passive angles for slider positions `d` (eq. 10: P = d).
pub fn fk(r: &Robot, d: [f64; 3]) -> Result<Pose, KinError> {
    ik(r, d)
}

/// Forward kinematics on the given branches.
pub fn fk_branches(r: &Robot, d: [f64; 3], branch: [i8; 3]) -> Result<Pose, KinError> {
    ik_branches(r, d, branch)
}

/// Margins `|sin(θi2 - θi1)|` of the three legs at `p`, without trigonometry; `None` for a leg out of reach.
/// Strokes are not checked.
#[inline]
pub fn margins(r: &Robot, p: [f64; 3]) -> [Option<f64>; 3] {
    let mut out = [None; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let (a, b) = leg_ab(r, i, p);
        let c = cos_phi(r, a * a + b * b);
        if (-1.0..=1.0).contains(&c) {
            *o = Some((1.0 - c * c).sqrt());
        }
    }
    out
}

/// Passive joint rates `[[θ11', θ12'], ...]` for platform velocity `v` at `pose`.
///
/// From the leg equation's time derivative, `(a', b') = J (θ1', θ2')` with
/// `J = [[-L1 sin θ1, -L2 sin θ2], [L1 cos θ1, L2 cos θ2]]` and `det J = L1 L2 sin(θ2 - θ1)`.
pub fn joint_rates(r: &Robot, pose: &Pose, v: [f64; 3]) -> Result<[[f64; 2]; 3], KinError> {
    let mut out = [[0.0; 2]; 3];
    for i in 0..3 {
        let (ad, bd) = leg_ab_rate(i, v);
        out[i] = solve_j(r, i, pose, ad, bd)?;
    }
    Ok(out)
}

fn solve_j(r: &Robot, i: usize, pose: &Pose, ad: f64, bd: f64) -> Result<[f64; 2], KinError> {
    let [t1, t2] = pose.theta[i];
    let det = r.l1 * r.l2 * (t2 - t1).sin();
    if det.abs() < 1e-12 * r.l1 * r.l2 {
        return Err(KinError::Singular {
            leg: i + 1,
            margin: pose.margin[i],
        });
    }
    let (s1, c1, s2, c2) = (t1.sin(), t1.cos(), t2.sin(), t2.cos());
    Ok([
        (r.l2 * c2 * ad + r.l2 * s2 * bd) / det,
        (-r.l1 * c1 * ad - r.l1 * s1 * bd) / det,
    ])
}

/// Passive joint accelerations for platform velocity `v` and acceleration `acc` at `pose`:
/// `(a'', b'') = J θ'' + (-L1 cos θ1 θ1'^2 - L2 cos θ2 θ2'^2, -L1 sin θ1 θ1'^2 - L2 sin θ2 θ2'^2)`.
pub fn joint_accels(
    r: &Robot,
    pose: &Pose,
    v: [f64; 3],
    acc: [f64; 3],
) -> Result<[[f64; 2]; 3], KinError> {
    let rates = joint_rates(r, pose, v)?;
    let mut out = [[0.0; 2]; 3];
    for i in 0..3 {
        let (add, bdd) = leg_ab_rate(i, acc);
        let [t1, t2] = pose.theta[i];
        let [w1, w2] = rates[i];
        let ba = -r.l1 * t1.cos() * w1 * w1 - r.l2 * t2.cos() * w2 * w2;
        let bb = -r.l1 * t1.sin() * w1 * w1 - r.l2 * t2.sin() * w2 * w2;
        out[i] = solve_j(r, i, pose, add - ba, bdd - bb)?;
    }
    Ok(out)
}

/// Residuals of the paper's equations (1)–(9) for a pose (all zero for an exact solution).
pub fn paper_residuals(r: &Robot, pose: &Pose) -> [f64; 9] {
    let [x, y, z] = pose.p;
    let [[t11, t12], [t21, t22], [t31, t32]] = pose.theta;
    let (l1, l2, l, d) = (r.l1, r.l2, r.l, r.d);
    [
        y - (l1 * t11.cos() + l2 * t12.cos() + l),
        z - (l1 * t11.sin() + l2 * t12.sin()),
        l2 * l2 - ((y - l1 * t11.cos() - l).powi(2) + (z - l1 * t11.sin()).powi(2)),
        z - (l1 * t21.cos() + l2 * t22.cos()),
        x - (l1 * t21.sin() + l2 * t22.sin() + l),
        l2 * l2 - ((z - l1 * t21.cos()).powi(2) + (x - l1 * t21.sin() - l).powi(2)),
        x - (l1 * t31.cos() + l2 * t32.cos()),
        y - (d - l - l1 * t31.sin() - l2 * t32.sin()),
        l2 * l2 - ((x - l1 * t31.cos()).powi(2) + (y - d + l1 * t31.sin() + l).powi(2)),
    ]
}
