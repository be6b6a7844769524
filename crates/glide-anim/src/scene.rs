//! What an animation shows: each body's convex hull and inertia ellipsoid (from a mechanism), and the motion
//! (logged body poses, the traced body and the reference path) on a time grid.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use glide_multibody::{Geometry, Mechanism};

use crate::ellipsoid::{Ellipsoid, equivalent_ellipsoid};
use crate::hull::{Hull, convex_hull};

/// Points per circle when a cylinder or sphere is turned into visual points.
const RING: usize = 24;

/// A body as drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneBody {
    /// Body name.
    pub name: String,
    /// Colour, RGB in 0..1.
    pub color: [f64; 3],
    /// Visual points in body coordinates (box corners, cylinder rings, sphere points, point clouds).
    pub points: Vec<[f64; 3]>,
    /// Convex hull of `points`: vertices (body coordinates).
    pub hull_vertices: Vec<[f64; 3]>,
    /// Convex hull triangles (indices into `hull_vertices`, counter-clockwise from outside).
    pub hull_triangles: Vec<[usize; 3]>,
    /// Equivalent inertia ellipsoid, if the body has mass.
    pub ellipsoid: Option<Ellipsoid>,
    /// Mass, kg.
    pub mass: f64,
    /// Whether the body moves (false: the ground, drawn at the identity pose).
    pub moving: bool,
}

impl SceneBody {
    /// The hull as a [`Hull`].
    pub fn hull(&self) -> Hull {
        Hull {
            vertices: self.hull_vertices.clone(),
            triangles: self.hull_triangles.clone(),
        }
    }
}

/// The static part of an animation: bodies and what is traced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Format version.
    pub version: u32,
    /// Title (the diagram or block).
    pub title: String,
    /// Drawn bodies: first the moving ones in mechanism order (their poses are the logged ones, in that
    /// order), then the ground if it has geometry.
    pub bodies: Vec<SceneBody>,
    /// Index (among the moving bodies) of the body whose origin path is traced.
    pub trace: Option<usize>,
    /// Whether a reference path is logged.
    pub reference: bool,
}

/// Palette for the bodies (colour-blind friendly, after Okabe and Ito).
const PALETTE: [[f64; 3]; 7] = [
    [0.90, 0.62, 0.00],
    [0.34, 0.71, 0.91],
    [0.00, 0.62, 0.45],
    [0.94, 0.89, 0.26],
    [0.00, 0.45, 0.70],
    [0.84, 0.37, 0.00],
    [0.80, 0.47, 0.65],
];

/// Visual points of a body's geometry, in body coordinates.
pub fn visual_points(geometry: &[Geometry]) -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    for g in geometry {
        match g {
            Geometry::Box { size, center } => {
                for i in 0..8 {
                    let s = |k: usize| if (i >> k) & 1 == 1 { 0.5 } else { -0.5 };
                    pts.push([
                        center[0] + s(0) * size[0],
                        center[1] + s(1) * size[1],
                        center[2] + s(2) * size[2],
                    ]);
                }
            }
            Geometry::Cylinder { radius, from, to } => {
                let (a, b) = (Vector3::from(*from), Vector3::from(*to));
                let axis = b - a;
                let n = if axis.norm() > 0.0 {
                    axis.normalize()
                } else {
                    Vector3::z()
                };
                let u = if n.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                };
                let e1 = n.cross(&u).normalize();
                let e2 = n.cross(&e1);
                for end in [a, b] {
                    for k in 0..RING {
                        let t = std::f64::consts::TAU * k as f64 / RING as f64;
                        let p = end + (e1 * t.cos() + e2 * t.sin()) * *radius;
                        pts.push([p.x, p.y, p.z]);
                    }
                }
            }
            Geometry::Sphere { radius, center } => {
                let c = Vector3::from(*center);
                pts.push([c.x, c.y, c.z + radius]);
                pts.push([c.x, c.y, c.z - radius]);
                for i in 1..RING / 2 {
                    let th = std::f64::consts::PI * i as f64 / (RING / 2) as f64;
                    for k in 0..RING {
                        let ph = std::f64::consts::TAU * k as f64 / RING as f64;
                        let p =
                            c + Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
                                * *radius;
                        pts.push([p.x, p.y, p.z]);
                    }
                }
            }
            Geometry::Points(p) => pts.extend(p.iter().copied()),
        }
    }
    pts
}

impl Scene {
    /// The scene of a mechanism: every moving body, then the ground if it has geometry. `trace`: the name of
    /// the body whose origin path is drawn.
    pub fn of_mechanism(
        mech: &Mechanism,
        title: &str,
        trace: Option<&str>,
        reference: bool,
    ) -> Result<Scene, String> {
        let mut bodies = Vec::new();
        let all = mech.bodies();
        for (k, b) in all
            .iter()
            .enumerate()
            .skip(1)
            .chain(all.iter().enumerate().take(1))
        {
            let moving = k != 0;
            let points = visual_points(&b.geometry);
            if !moving && points.is_empty() {
                continue;
            }
            let hull = convex_hull(&points);
            let c = b.com;
            bodies.push(SceneBody {
                name: b.name.clone(),
                color: if moving {
                    PALETTE[(k - 1) % PALETTE.len()]
                } else {
                    [0.6, 0.6, 0.6]
                },
                points,
                hull_vertices: hull.vertices,
                hull_triangles: hull.triangles,
                ellipsoid: if moving {
                    equivalent_ellipsoid(b.mass, [c.x, c.y, c.z], &b.inertia)
                } else {
                    None
                },
                mass: b.mass,
                moving,
            });
        }
        let trace = match trace {
            None => None,
            Some(name) => match all[1..].iter().position(|b| b.name == name) {
                Some(i) => Some(i),
                None => {
                    let known: Vec<&str> = all[1..].iter().map(|b| b.name.as_str()).collect();
                    return Err(format!(
                        "unknown body `{name}` to trace (bodies: {})",
                        known.join(", ")
                    ));
                }
            },
        };
        Ok(Scene {
            version: 1,
            title: title.to_string(),
            bodies,
            trace,
            reference,
        })
    }

    /// Number of moving bodies (each has 7 logged pose values).
    pub fn n_moving(&self) -> usize {
        self.bodies.iter().filter(|b| b.moving).count()
    }
}

/// The motion: poses of the moving bodies (x, y, z, qw, qx, qy, qz each) and the reference, per time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Motion {
    /// Times, s.
    pub time: Vec<f64>,
    /// Per time, 7 values per moving body.
    pub poses: Vec<Vec<f64>>,
    /// Per time, the reference position (empty if none).
    pub reference: Vec<[f64; 3]>,
}

impl Motion {
    /// Frames at least `interval` apart (the first and last always kept).
    pub fn decimate(&self, interval: f64) -> Motion {
        let mut out = Motion::default();
        let n = self.time.len();
        let mut last = f64::NEG_INFINITY;
        for i in 0..n {
            let t = self.time[i];
            if i + 1 == n || t - last >= interval * (1.0 - 1e-9) {
                out.time.push(t);
                out.poses.push(self.poses[i].clone());
                if !self.reference.is_empty() {
                    out.reference.push(self.reference[i]);
                }
                last = t;
            }
        }
        out
    }

    /// Position and rotation of moving body `b` at frame `i`.
    pub fn pose(&self, i: usize, b: usize) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let p = &self.poses[i][7 * b..7 * b + 7];
        (
            Vector3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(p[3], p[4], p[5], p[6])),
        )
    }

    /// Tracking error |trace − reference| at frame `i`, if both exist.
    pub fn error(&self, scene: &Scene, i: usize) -> Option<f64> {
        let b = scene.trace?;
        let r = self.reference.get(i)?;
        let (p, _) = self.pose(i, b);
        Some((p - Vector3::from(*r)).norm())
    }

    /// Reads a motion from rows of logged values: 7 per moving body, then 3 of reference if `reference`.
    pub fn from_rows<'a>(
        rows: impl Iterator<Item = (f64, &'a [f64])>,
        n_moving: usize,
        reference: bool,
    ) -> Result<Motion, String> {
        let mut m = Motion::default();
        let need = 7 * n_moving + if reference { 3 } else { 0 };
        for (t, row) in rows {
            if row.len() != need {
                return Err(format!(
                    "a logged row has {} values; the scene needs {need} (7 per moving body{})",
                    row.len(),
                    if reference {
                        ", then 3 of reference"
                    } else {
                        ""
                    }
                ));
            }
            m.time.push(t);
            m.poses.push(row[..7 * n_moving].to_vec());
            if reference {
                let r = &row[7 * n_moving..];
                m.reference.push([r[0], r[1], r[2]]);
            }
        }
        Ok(m)
    }
}
