//! Isoglide3 dynamics: the multibody description of the robot (ground, three sliders on prismatic joints, six
//! links, the platform, nine revolute joints) built from a robot file, and an independent analytic model,
//! Lagrange's equations in the platform coordinates P with the closed-form leg kinematics, used to validate
//! the multibody result.

use std::collections::BTreeMap;

use glide_multibody::{
    Actuation, BodySpec, FrameSpec, Geometry, InertiaSpec, JointKind, JointSpec, MechanismSpec,
};

use crate::kinematics::{self, KinError};
use crate::robot::Robot;

/// Leg `i`'s plane axes `â`, `b̂` and their normal `n = â × b̂` (the revolute axes), world coordinates, from
/// the paper's leg coordinates: leg 1 `(a, b) = (y − L, z)`, leg 2 `(z, x − L)`, leg 3 `(x, D − L − y)`.
pub fn leg_axes(i: usize) -> ([f64; 3], [f64; 3], [f64; 3]) {
    match i {
        0 => ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        1 => ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        _ => ([1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]),
    }
}

/// Slider `i`'s guide: a point at `d_i = 0` and the unit direction of travel (+X, +Y, +Z).
pub fn guide(r: &Robot, i: usize) -> ([f64; 3], [f64; 3]) {
    match i {
        0 => ([0.0; 3], [1.0, 0.0, 0.0]),
        1 => ([0.0; 3], [0.0, 1.0, 0.0]),
        _ => ([0.0, r.d, 0.0], [0.0, 0.0, 1.0]),
    }
}

/// Where leg `i` meets the platform, in platform coordinates: `B1 = (0, −L, 0)`, `B2 = (−L, 0, 0)`,
/// `B3 = (0, L, 0)`.
pub fn platform_point(r: &Robot, i: usize) -> [f64; 3] {
    match i {
        0 => [0.0, -r.l, 0.0],
        1 => [-r.l, 0.0, 0.0],
        _ => [0.0, r.l, 0.0],
    }
}

fn scale(v: [f64; 3], s: f64) -> [f64; 3] {
    [v[0] * s, v[1] * s, v[2] * s]
}

fn frame(origin: [f64; 3]) -> FrameSpec {
    FrameSpec {
        origin,
        rpy: [0.0; 3],
    }
}

/// The rod inertia about its centre, body axes, for a rod along `a` (unit) of mass `m`, length `l`, radius
/// `rad`: `m l²/12` perpendicular to it, `m rad²/2` about it.
fn rod_inertia(a: [f64; 3], m: f64, l: f64, rad: f64) -> InertiaSpec {
    let perp = m * l * l / 12.0;
    let ax = m * rad * rad / 2.0;
    // I = perp (1 − a aᵀ) + ax a aᵀ.
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            let id = if r == c { 1.0 } else { 0.0 };
            out[r][c] = perp * (id - a[r] * a[c]) + ax * a[r] * a[c];
        }
    }
    InertiaSpec::Matrix(out)
}

/// The multibody description of robot `r`, assembled at platform position `p` (its initial joint values come
/// from the closed-form IK on the robot's branches; the sliders are force-actuated and start at rest).
///
/// Body frames are parallel to the world axes with all joints at zero. A link's frame sits at its first
/// joint and the link lies along its leg's `â` at zero angle, so the first revolute's coordinate is the
/// paper's absolute angle `θi1`, the second's `θi2 − θi1`, the platform joint's `−θi2`.
pub fn mechanism_spec(r: &Robot, p: [f64; 3]) -> Result<MechanismSpec, KinError> {
    let pose = kinematics::ik(r, p)?;
    let ms = &r.masses;
    let mut bodies = Vec::new();
    let mut joints = Vec::new();
    let mut ground = BTreeMap::new();
    let mut platform_frames = BTreeMap::new();
    for i in 0..3 {
        let (a, _, n) = leg_axes(i);
        let (g0, dir) = guide(r, i);
        let k = i + 1;
        ground.insert(format!("guide{k}"), frame(g0));
        platform_frames.insert(format!("b{k}"), frame(platform_point(r, i)));
        let s_inertia = ms.slider * ms.slider_size * ms.slider_size / 6.0;
        bodies.push(BodySpec {
            name: format!("slider{k}"),
            mass: ms.slider,
            com: [0.0; 3],
            inertia: InertiaSpec::Diagonal(s_inertia, s_inertia, s_inertia),
            frames: BTreeMap::new(),
            geometry: vec![Geometry::Box {
                size: [ms.slider_size; 3],
                center: [0.0; 3],
            }],
        });
        for (seg, l) in [(1, r.l1), (2, r.l2)] {
            let mut frames = BTreeMap::new();
            frames.insert("tip".to_string(), frame(scale(a, l)));
            bodies.push(BodySpec {
                name: format!("link{k}{seg}"),
                mass: ms.link,
                com: scale(a, l / 2.0),
                inertia: rod_inertia(a, ms.link, l, ms.link_radius),
                frames,
                geometry: vec![Geometry::Cylinder {
                    radius: ms.link_radius,
                    from: [0.0; 3],
                    to: scale(a, l),
                }],
            });
        }
        let [t1, t2] = pose.theta[i];
        let joint =
            |name: String, kind, parent: String, child: String, axis, init, act| JointSpec {
                name,
                kind,
                parent,
                child,
                axis,
                axis2: None,
                limits: None,
                stop: (1e6, 1e3),
                spring: 0.0,
                rest: 0.0,
                damping: 0.0,
                armature: 0.0,
                initial: Some(init),
                initial_velocity: 0.0,
                initials: None,
                initial_velocities: None,
                actuation: act,
                cut: false,
            };
        joints.push(joint(
            format!("slider{k}"),
            JointKind::Prismatic,
            format!("ground.guide{k}"),
            format!("slider{k}"),
            dir,
            pose.d[i],
            Actuation::Force,
        ));
        joints.push(joint(
            format!("r{k}1"),
            JointKind::Revolute,
            format!("slider{k}"),
            format!("link{k}1"),
            n,
            t1,
            Actuation::Passive,
        ));
        joints.push(joint(
            format!("r{k}2"),
            JointKind::Revolute,
            format!("link{k}1.tip"),
            format!("link{k}2"),
            n,
            t2 - t1,
            Actuation::Passive,
        ));
        joints.push(joint(
            format!("r{k}3"),
            JointKind::Revolute,
            format!("link{k}2.tip"),
            format!("platform.b{k}"),
            n,
            -t2,
            Actuation::Passive,
        ));
    }
    let pi = ms.platform_inertia;
    let side = 2.0 * r.l.max(1e-3);
    bodies.push(BodySpec {
        name: "platform".into(),
        mass: ms.platform,
        com: [0.0; 3],
        inertia: InertiaSpec::Diagonal(pi, pi, pi),
        frames: platform_frames,
        geometry: vec![Geometry::Box {
            size: [side, side, side / 4.0],
            center: [0.0; 3],
        }],
    });
    Ok(MechanismSpec {
        name: format!("{} (multibody)", r.name),
        gravity: [0.0, 0.0, -ms.gravity],
        ground,
        bodies,
        joints,
    })
}

/// Lagrange's equations of the Isoglide3 in the platform coordinates P, written from the closed-form leg
/// kinematics and independent of the multibody crate.
///
/// Each leg is a slider (coordinate `s = d_i = P_i` along its guide) carrying a planar two-link chain with
/// absolute angles `θ1`, `θ2` in a plane perpendicular to the guide. Its kinetic energy is
/// `T = ½ (m_s + 2 m) ṡ² + ½ A θ̇1² + ½ B θ̇2² + C cos(θ2 − θ1) θ̇1 θ̇2` with `A = m l1²/4 + I1 + m l1²`,
/// `B = m l2²/4 + I2`, `C = m l1 l2 / 2` (`I = m l²/12`), so Lagrange's expressions in the leg coordinates are
/// `E1 = A θ̈1 + C cos φ θ̈2 − C sin φ θ̇2² + ∂V/∂θ1`, `E2 = B θ̈2 + C cos φ θ̈1 + C sin φ θ̇1² + ∂V/∂θ2`
/// (`φ = θ2 − θ1`), `Es = (m_s + 2 m)(s̈ − g_s)`. The platform translates: `m_p (P̈ − g)`. Lagrange's equations
/// in P are the same expressions carried by the chain rule, `F = Σ (∂s/∂P) Es + (∂θ/∂P)ᵀ E + m_p (P̈ − g)`,
/// evaluated with θ̇, θ̈ from the closed-form joint rates and accelerations.
pub mod analytic {
    use super::*;

    /// The actuator forces (N, along +X, +Y, +Z) that give the platform acceleration `acc` at position `p`
    /// and velocity `v`.
    pub fn inverse(
        r: &Robot,
        p: [f64; 3],
        v: [f64; 3],
        acc: [f64; 3],
    ) -> Result<[f64; 3], KinError> {
        let pose = kinematics::ik(r, p)?;
        let rates = kinematics::joint_rates(r, &pose, v)?;
        let accs = kinematics::joint_accels(r, &pose, v, acc)?;
        let ms = &r.masses;
        let m = ms.link;
        let (l1, l2) = (r.l1, r.l2);
        let (i1, i2) = (m * l1 * l1 / 12.0, m * l2 * l2 / 12.0);
        let a = m * l1 * l1 / 4.0 + i1 + m * l1 * l1;
        let b = m * l2 * l2 / 4.0 + i2;
        let c = m * l1 * l2 / 2.0;
        let g = [0.0, 0.0, -ms.gravity];
        let mut f = [0.0; 3];
        for k in 0..3 {
            f[k] = ms.platform * (acc[k] - g[k]);
        }
        for i in 0..3 {
            let (ah, bh, _) = leg_axes(i);
            let (_, dir) = guide(r, i);
            let dot = |u: [f64; 3], w: [f64; 3]| u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
            // Gravity in the leg plane and along the guide.
            let (ga, gb, gs) = (dot(g, ah), dot(g, bh), dot(g, dir));
            let [t1, t2] = pose.theta[i];
            let [w1, w2] = rates[i];
            let [e1dd, e2dd] = accs[i];
            let phi = t2 - t1;
            // ∂V/∂θ with V = −Σ m g·c: c1 = l1/2 e(θ1), c2 = l1 e(θ1) + l2/2 e(θ2), e'(θ) = (−sin θ, cos θ).
            let gde = |t: f64| -ga * t.sin() + gb * t.cos();
            let dv1 = -(m * l1 / 2.0 + m * l1) * gde(t1);
            let dv2 = -(m * l2 / 2.0) * gde(t2);
            let e1 = a * e1dd + c * phi.cos() * e2dd - c * phi.sin() * w2 * w2 + dv1;
            let e2 = b * e2dd + c * phi.cos() * e1dd + c * phi.sin() * w1 * w1 + dv2;
            // ∂θ/∂P from the joint rates (linear in v): columns for unit platform velocities.
            for k in 0..3 {
                let mut unit = [0.0; 3];
                unit[k] = 1.0;
                let j = kinematics::joint_rates(r, &pose, unit)?[i];
                f[k] += j[0] * e1 + j[1] * e2;
            }
            // The slider: s = P_i along its guide.
            let ms_leg = ms.slider + 2.0 * m;
            f[i] += ms_leg * (acc[i] - gs);
        }
        Ok(f)
    }

    /// The 3×3 mass matrix in P (inverse dynamics is affine in the acceleration: columns are differences).
    pub fn mass_matrix(r: &Robot, p: [f64; 3]) -> Result<[[f64; 3]; 3], KinError> {
        let h = inverse(r, p, [0.0; 3], [0.0; 3])?;
        let mut out = [[0.0; 3]; 3];
        for k in 0..3 {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            let f = inverse(r, p, [0.0; 3], e)?;
            for row in 0..3 {
                out[row][k] = f[row] - h[row];
            }
        }
        Ok(out)
    }

    /// Forward dynamics: platform acceleration for actuator forces `force` at position `p`, velocity `v`.
    pub fn forward(
        r: &Robot,
        p: [f64; 3],
        v: [f64; 3],
        force: [f64; 3],
    ) -> Result<[f64; 3], KinError> {
        let m = mass_matrix(r, p)?;
        let h = inverse(r, p, v, [0.0; 3])?;
        let rhs = [force[0] - h[0], force[1] - h[1], force[2] - h[2]];
        Ok(solve3(m, rhs))
    }

    /// Solves a 3×3 system by Cramer's rule.
    pub fn solve3(m: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
        let det = |m: [[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det(m);
        let mut x = [0.0; 3];
        for k in 0..3 {
            let mut mk = m;
            for row in 0..3 {
                mk[row][k] = b[row];
            }
            x[k] = det(mk) / d;
        }
        x
    }
}
