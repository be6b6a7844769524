//! The workspace on a grid: points within the strokes that every leg reaches with a margin above a
//! threshold, computed in parallel (rayon); volume, bounding box, a CSV point cloud, PNG margin maps; and an
//! independent semi-analytic volume for checking convergence.

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::kinematics::margins;
use crate::png;
use crate::robot::Robot;

/// The workspace sampled at cell centres of a grid over the stroke box.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// Grid spacing in m.
    pub h: f64,
    /// Margin threshold used.
    pub threshold: f64,
    /// Lower corner of the stroke box.
    pub lo: [f64; 3],
    /// Cells per axis.
    pub n: [usize; 3],
    /// Minimum leg margin per cell (x fastest, then y, then z); NaN where a leg cannot reach.
    pub margin: Vec<f32>,
}

impl Workspace {
    /// Samples the workspace of `robot` with spacing `h`, keeping cells whose minimum margin is at least
    /// `threshold`.
    pub fn compute(robot: &Robot, h: f64, threshold: f64) -> Workspace {
        let lo: [f64; 3] = std::array::from_fn(|i| robot.stroke_limits(i).0);
        let n: [usize; 3] =
            std::array::from_fn(|i| ((2.0 * robot.stroke[i] / h).round() as usize).max(1));
        let plane = n[0] * n[1];
        let mut margin = vec![f32::NAN; plane * n[2]];
        margin
            .par_chunks_mut(plane)
            .enumerate()
            .for_each(|(k, slab)| {
                let z = lo[2] + (k as f64 + 0.5) * h;
                for j in 0..n[1] {
                    let y = lo[1] + (j as f64 + 0.5) * h;
                    for i in 0..n[0] {
                        let x = lo[0] + (i as f64 + 0.5) * h;
                        let m = margins(robot, [x, y, z]);
                        slab[j * n[0] + i] = match m {
                            [Some(a), Some(b), Some(c)] => a.min(b).min(c) as f32,
                            _ => f32::NAN,
                        };
                    }
                }
            });
        Workspace {
            h,
            threshold,
            lo,
            n,
            margin,
        }
    }

    /// Centre of cell `(i, j, k)`.
    pub fn point(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.lo[0] + (i as f64 + 0.5) * self.h,
            self.lo[1] + (j as f64 + 0.5) * self.h,
            self.lo[2] + (k as f64 + 0.5) * self.h,
        ]
    }

    fn inside(&self, m: f32) -> bool {
        m.is_finite() && f64::from(m) >= self.threshold
    }

    /// Number of cells in the workspace.
    pub fn count(&self) -> usize {
        self.margin.par_iter().filter(|&&m| self.inside(m)).count()
    }

    /// Volume in m^3 (cells times cell volume).
    pub fn volume(&self) -> f64 {
        self.count() as f64 * self.h.powi(3)
    }

    /// Bounding box `(min, max)` of the workspace cells' centres, if any.
    pub fn bounding_box(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut any = false;
        for k in 0..self.n[2] {
            for j in 0..self.n[1] {
                for i in 0..self.n[0] {
                    if self.inside(self.margin[(k * self.n[1] + j) * self.n[0] + i]) {
                        any = true;
                        let p = self.point(i, j, k);
                        for a in 0..3 {
                            lo[a] = lo[a].min(p[a]);
                            hi[a] = hi[a].max(p[a]);
                        }
                    }
                }
            }
        }
        any.then_some((lo, hi))
    }

    /// Writes `x,y,z,min_margin` for every workspace cell, six decimals each.
    pub fn write_csv(&self, path: &Path) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(BufWriter::new(std::fs::File::create(path)?));
        w.write_record(["x", "y", "z", "min_margin"])?;
        for k in 0..self.n[2] {
            for j in 0..self.n[1] {
                for i in 0..self.n[0] {
                    let m = self.margin[(k * self.n[1] + j) * self.n[0] + i];
                    if self.inside(m) {
                        let p = self.point(i, j, k);
                        w.write_record(
                            [p[0], p[1], p[2], f64::from(m)].map(|v| format!("{v:.6}")),
                        )?;
                    }
                }
            }
        }
        w.flush()?;
        Ok(())
    }

    /// Writes PNG margin maps of the three coordinate planes through `at` (colour = minimum margin over
    /// [0, 1]; grey: reachable but below the threshold; white: unreachable). The first axis runs right, the
    /// second up. Returns the files written.
    pub fn write_slices(&self, dir: &Path, at: [f64; 3]) -> std::io::Result<Vec<PathBuf>> {
        let idx = |a: usize| {
            ((((at[a] - self.lo[a]) / self.h) - 0.5).round().max(0.0) as usize).min(self.n[a] - 1)
        };
        let mut out = Vec::new();
        for (name, u, v, w) in [("xy", 0, 1, 2), ("xz", 0, 2, 1), ("yz", 1, 2, 0)] {
            let (nu, nv) = (self.n[u], self.n[v]);
            let scale = (400 / nu.max(nv)).max(1);
            let (wpx, hpx) = (nu * scale, nv * scale);
            let mut rgb = vec![255u8; wpx * hpx * 3];
            let fixed = idx(w);
            for pv in 0..hpx {
                for pu in 0..wpx {
                    let (cu, cv) = (pu / scale, nv - 1 - pv / scale);
                    let mut c = [0usize; 3];
                    c[u] = cu;
                    c[v] = cv;
                    c[w] = fixed;
                    let m = self.margin[(c[2] * self.n[1] + c[1]) * self.n[0] + c[0]];
                    let col = if self.inside(m) {
                        png::viridis(f64::from(m))
                    } else if m.is_finite() {
                        [190, 190, 190]
                    } else {
                        [255, 255, 255]
                    };
                    rgb[(pv * wpx + pu) * 3..(pv * wpx + pu) * 3 + 3].copy_from_slice(&col);
                }
            }
            let path = dir.join(format!("workspace_{name}.png"));
            png::write_rgb(&path, wpx as u32, hpx as u32, &rgb)?;
            out.push(path);
        }
        Ok(out)
    }
}

/// The workspace volume computed another way: for each `(x, y)` on an `n × n` midpoint grid over the stroke
/// box, the set of admissible `z` is found exactly (each leg's margin condition is `r^2` in an interval, and
/// legs 1 and 2 bound `z^2` by intervals given `x` and `y`), then the lengths are integrated.
pub fn volume_semi_analytic(r: &Robot, threshold: f64, n: usize) -> f64 {
    let (rlo, rhi) = r.reach_sq_range(threshold);
    let (x0, x1) = r.stroke_limits(0);
    let (y0, y1) = r.stroke_limits(1);
    let (z0, z1) = r.stroke_limits(2);
    let (hx, hy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
    let total: f64 = (0..n)
        .into_par_iter()
        .map(|i| {
            let x = x0 + (i as f64 + 0.5) * hx;
            let mut s = 0.0;
            for j in 0..n {
                let y = y0 + (j as f64 + 0.5) * hy;
                let r3 = x * x + (r.d - r.l - y).powi(2);
                if r3 < rlo || r3 > rhi {
                    continue;
                }
                let a1 = (y - r.l).powi(2);
                let a2 = (x - r.l).powi(2);
                let qlo = (rlo - a1).max(rlo - a2).max(0.0);
                let qhi = (rhi - a1).min(rhi - a2);
                if qhi < qlo {
                    continue;
                }
                let (slo, shi) = (qlo.sqrt(), qhi.sqrt());
                let seg = |a: f64, b: f64| (b.min(z1) - a.max(z0)).max(0.0);
                s += seg(slo, shi) + seg(-shi, -slo);
            }
            s
        })
        .sum();
    total * hx * hy
}
