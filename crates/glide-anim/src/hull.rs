//! Convex hulls of point sets in 3D (incremental algorithm with horizon edges), as triangle meshes whose
//! faces are oriented outwards.

use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// A closed triangle mesh: the convex hull of a point set.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hull {
    /// Hull vertices (a subset of the input points).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices`, counter-clockwise seen from outside.
    pub triangles: Vec<[usize; 3]>,
}

impl Hull {
    /// Signed distance of `p` from the plane of triangle `t` (positive outside).
    pub fn face_distance(&self, t: usize, p: [f64; 3]) -> f64 {
        let [a, b, c] = self.triangles[t].map(|i| V3::from(self.vertices[i]));
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        if len == 0.0 {
            return 0.0;
        }
        n.dot(&(V3::from(p) - a)) / len
    }

    /// Largest signed distance of `p` outside any face (≤ 0 inside).
    pub fn outside_distance(&self, p: [f64; 3]) -> f64 {
        (0..self.triangles.len())
            .map(|t| self.face_distance(t, p))
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The convex hull of `points`. Fewer than four points, or points that are all coplanar, give a flat hull
/// (both sides of the planar polygon); collinear or coincident points give an empty mesh.
pub fn convex_hull(points: &[[f64; 3]]) -> Hull {
    let pts: Vec<V3> = points.iter().map(|&p| V3::from(p)).collect();
    if pts.len() < 3 {
        return Hull::default();
    }
    let scale = pts
        .iter()
        .map(|p| p.amax())
        .fold(0.0f64, f64::max)
        .max(1e-12);
    let eps = 1e-10 * scale;
    // An initial simplex from extreme points.
    let i0 = (0..pts.len())
        .min_by(|&a, &b| pts[a].x.total_cmp(&pts[b].x))
        .unwrap_or(0);
    let far = |f: &dyn Fn(&V3) -> f64| {
        (0..pts.len())
            .max_by(|&a, &b| f(&pts[a]).total_cmp(&f(&pts[b])))
            .unwrap_or(0)
    };
    let i1 = far(&|p| (p - pts[i0]).norm());
    if (pts[i1] - pts[i0]).norm() <= eps {
        return Hull::default();
    }
    let d01 = (pts[i1] - pts[i0]).normalize();
    let i2 = far(&|p| (p - pts[i0]).cross(&d01).norm());
    let n012 = (pts[i1] - pts[i0]).cross(&(pts[i2] - pts[i0]));
    if n012.norm() <= eps * scale {
        return Hull::default();
    }
    let n012 = n012.normalize();
    let i3 = far(&|p| (p - pts[i0]).dot(&n012).abs());
    if (pts[i3] - pts[i0]).dot(&n012).abs() <= eps {
        return flat_hull(&pts, n012);
    }
    let mut faces: Vec<[usize; 3]> = Vec::new();
    let inside = (pts[i0] + pts[i1] + pts[i2] + pts[i3]) / 4.0;
    let orient = |f: [usize; 3]| {
        let [a, b, c] = f.map(|i| pts[i]);
        if (b - a).cross(&(c - a)).dot(&(inside - a)) > 0.0 {
            [f[0], f[2], f[1]]
        } else {
            f
        }
    };
    for f in [[i0, i1, i2], [i0, i1, i3], [i0, i2, i3], [i1, i2, i3]] {
        faces.push(orient(f));
    }
    let dist = |f: &[usize; 3], p: &V3| {
        let [a, b, c] = f.map(|i| pts[i]);
        let n = (b - a).cross(&(c - a));
        n.dot(&(p - a)) / n.norm().max(f64::MIN_POSITIVE)
    };
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for (k, p) in pts.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&k) {
            continue;
        }
        let visible: Vec<bool> = faces.iter().map(|f| dist(f, p) > eps).collect();
        if !visible.iter().any(|&v| v) {
            continue;
        }
        edges.clear();
        for (f, _) in faces.iter().zip(&visible).filter(|(_, v)| **v) {
            edges.extend([(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]);
        }
        let horizon: Vec<(usize, usize)> = edges
            .iter()
            .copied()
            .filter(|&(a, b)| !edges.contains(&(b, a)))
            .collect();
        let mut kept = Vec::with_capacity(faces.len() + horizon.len());
        for (f, v) in faces.iter().zip(&visible) {
            if !v {
                kept.push(*f);
            }
        }
        for (a, b) in horizon {
            kept.push([a, b, k]);
        }
        faces = kept;
    }
    compact(points, &faces)
}

/// Both sides of the 2D hull of coplanar points (normal `n`).
fn flat_hull(pts: &[V3], n: V3) -> Hull {
    let u = if n.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let e1 = n.cross(&u).normalize();
    let e2 = n.cross(&e1);
    let o = pts[0];
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    let uv = |i: usize| ((pts[i] - o).dot(&e1), (pts[i] - o).dot(&e2));
    idx.sort_by(|&a, &b| {
        uv(a)
            .partial_cmp(&uv(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    // Andrew's monotone chain.
    let cross = |a: usize, b: usize, c: usize| {
        let (ax, ay) = uv(a);
        let (bx, by) = uv(b);
        let (cx, cy) = uv(c);
        (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    };
    let mut ring: Vec<usize> = Vec::new();
    for pass in 0..2 {
        let start = ring.len();
        let seq: Vec<usize> = if pass == 0 {
            idx.clone()
        } else {
            idx.iter().rev().copied().collect()
        };
        for &i in &seq {
            while ring.len() >= start + 2
                && cross(ring[ring.len() - 2], ring[ring.len() - 1], i) <= 0.0
            {
                ring.pop();
            }
            ring.push(i);
        }
        ring.pop();
    }
    let mut faces = Vec::new();
    for w in 1..ring.len().saturating_sub(1) {
        faces.push([ring[0], ring[w], ring[w + 1]]);
        faces.push([ring[0], ring[w + 1], ring[w]]);
    }
    let raw: Vec<[f64; 3]> = pts.iter().map(|p| [p.x, p.y, p.z]).collect();
    compact(&raw, &faces)
}

/// Keeps only the vertices the faces use.
fn compact(points: &[[f64; 3]], faces: &[[usize; 3]]) -> Hull {
    let mut map = vec![usize::MAX; points.len()];
    let mut vertices = Vec::new();
    let triangles = faces
        .iter()
        .map(|f| {
            f.map(|i| {
                if map[i] == usize::MAX {
                    map[i] = vertices.len();
                    vertices.push(points[i]);
                }
                map[i]
            })
        })
        .collect();
    Hull {
        vertices,
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cube_with_interior_points_has_its_eight_corners_and_twelve_triangles() {
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push([(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]);
        }
        pts.push([0.5, 0.5, 0.5]);
        pts.push([0.2, 0.7, 0.1]);
        let h = convex_hull(&pts);
        assert_eq!(h.vertices.len(), 8);
        // Euler: a triangulated convex polyhedron with V vertices has 2V − 4 faces.
        assert_eq!(h.triangles.len(), 12);
        for p in &pts {
            assert!(h.outside_distance(*p) <= 1e-12);
        }
    }

    #[test]
    fn coplanar_points_give_a_two_sided_polygon() {
        let pts = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.5, 0.0],
        ];
        let h = convex_hull(&pts);
        assert_eq!(h.vertices.len(), 4);
        assert_eq!(h.triangles.len(), 4);
    }
}
