//! Equivalent inertia ellipsoids: the uniform solid ellipsoid with a body's mass, centre of mass and inertia.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// A uniform solid ellipsoid that has a body's mass and inertia tensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ellipsoid {
    /// Centre (the body's centre of mass), body coordinates.
    pub center: [f64; 3],
    /// Principal axes: `axes[k]` is the k-th unit axis in body coordinates (a right-handed set).
    pub axes: [[f64; 3]; 3],
    /// Semi-axis lengths along `axes`, m.
    pub semi_axes: [f64; 3],
    /// Principal moments of inertia about `axes`, kg·m².
    pub moments: [f64; 3],
}

/// The equivalent ellipsoid of a body of mass `mass` with inertia `inertia` about its centre of mass
/// `com`. A uniform solid ellipsoid with semi-axes a, b, c has principal moments m(b² + c²)/5, m(a² + c²)/5
/// and m(a² + b²)/5, so a² = 5 (I₂ + I₃ − I₁) / (2m), and so on. Moments that break the triangle
/// inequality within rounding give a zero semi-axis. `None` for a massless body.
pub fn equivalent_ellipsoid(mass: f64, com: [f64; 3], inertia: &Matrix3<f64>) -> Option<Ellipsoid> {
    if mass.is_nan() || mass <= 0.0 || !inertia.iter().all(|v| v.is_finite()) {
        return None;
    }
    let sym = (inertia + inertia.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym);
    let mut axes: [[f64; 3]; 3] = [[0.0; 3]; 3];
    let mut moments = [0.0; 3];
    for k in 0..3 {
        let c: Vector3<f64> = eig.eigenvectors.column(k).into();
        axes[k] = [c.x, c.y, c.z];
        moments[k] = eig.eigenvalues[k];
    }
    // A right-handed set of axes, so that it is a rotation.
    let (a0, a1, a2) = (
        Vector3::from(axes[0]),
        Vector3::from(axes[1]),
        Vector3::from(axes[2]),
    );
    if a0.cross(&a1).dot(&a2) < 0.0 {
        axes[2] = [-a2.x, -a2.y, -a2.z];
    }
    let mut semi_axes = [0.0; 3];
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let s = 5.0 * (moments[i] + moments[j] - moments[k]) / (2.0 * mass);
        semi_axes[k] = s.max(0.0).sqrt();
    }
    Some(Ellipsoid {
        center: com,
        axes,
        semi_axes,
        moments,
    })
}

/// A triangle mesh of `e` (body coordinates), `nlat` × `nlon` facets, counter-clockwise from outside. A
/// zero semi-axis (a slender rod's) is drawn at 2 % of the largest, so the body stays visible.
pub fn ellipsoid_mesh(e: &Ellipsoid, nlat: usize, nlon: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let smax = e.semi_axes.iter().fold(0.0f64, |m, &s| m.max(s));
    let s = e.semi_axes.map(|x| x.max(0.02 * smax));
    let map = |u: [f64; 3]| {
        let mut p = e.center;
        for k in 0..3 {
            for c in 0..3 {
                p[c] += e.axes[k][c] * s[k] * u[k];
            }
        }
        p
    };
    let mut v = vec![map([0.0, 0.0, 1.0])];
    for i in 1..nlat {
        let th = std::f64::consts::PI * i as f64 / nlat as f64;
        for k in 0..nlon {
            let ph = std::f64::consts::TAU * k as f64 / nlon as f64;
            v.push(map([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]));
        }
    }
    v.push(map([0.0, 0.0, -1.0]));
    let south = v.len() - 1;
    let at = |i: usize, k: usize| 1 + (i - 1) * nlon + (k % nlon);
    let mut t = Vec::new();
    for k in 0..nlon {
        t.push([0, at(1, k), at(1, k + 1)]);
        for i in 1..nlat - 1 {
            t.push([at(i, k), at(i + 1, k), at(i + 1, k + 1)]);
            t.push([at(i, k), at(i + 1, k + 1), at(i, k + 1)]);
        }
        t.push([south, at(nlat - 1, k + 1), at(nlat - 1, k)]);
    }
    (v, t)
}
