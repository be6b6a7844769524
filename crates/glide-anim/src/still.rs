//! A still frame of an animation rendered to PNG without a browser: the same camera, flat shading and
//! painter's algorithm as the HTML viewer, drawn with plotters' bitmap backend.

use std::path::Path;

use nalgebra::Vector3;
use plotters::prelude::*;

use crate::gltf::{View, body_mesh};
use crate::scene::{Motion, Scene};

type V3 = Vector3<f64>;
/// A projected triangle: depth, pixel corners, colour.
type Tri = (f64, [(i32, i32); 3], RGBColor);

fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bundled font is a valid TrueType file; registering it cannot fail for other reasons.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Camera looking at the scene from the viewer's default angle.
struct Camera {
    eye: V3,
    f: V3,
    r: V3,
    u: V3,
    focal: f64,
    cx: f64,
    cy: f64,
}

impl Camera {
    fn project(&self, p: &V3) -> Option<(f64, f64, f64)> {
        let d = p - self.eye;
        let z = d.dot(&self.f);
        (z > 0.0).then(|| {
            (
                self.cx + self.focal * d.dot(&self.r) / z,
                self.cy - self.focal * d.dot(&self.u) / z,
                z,
            )
        })
    }
}

/// Renders frame `frame` of `motion` to a `width` × `height` PNG at `path`.
pub fn render_png(
    path: &Path,
    scene: &Scene,
    motion: &Motion,
    frame: usize,
    view: View,
    (width, height): (u32, u32),
) -> Result<(), String> {
    fonts();
    if motion.time.is_empty() {
        return Err("no logged frames to render".into());
    }
    let frame = frame.min(motion.time.len() - 1);
    // World vertices of every body at this frame, and the bounds of the first, middle and last frames.
    let world = |b: usize, f: usize, v: &[f64; 3]| -> V3 {
        if scene.bodies[b].moving {
            let (p, q) = motion.pose(f, b);
            p + q * V3::from(*v)
        } else {
            V3::from(*v)
        }
    };
    let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
    for f in [0, motion.time.len() / 2, motion.time.len() - 1] {
        for (b, body) in scene.bodies.iter().enumerate() {
            for v in &body.hull_vertices {
                let w = world(b, f, v);
                lo = lo.inf(&w);
                hi = hi.sup(&w);
            }
        }
    }
    if !lo.x.is_finite() {
        lo = V3::repeat(-1.0);
        hi = V3::repeat(1.0);
    }
    let target = (lo + hi) / 2.0;
    let extent = (hi - lo).amax().max(1e-6);
    let (az, el, dist) = (-0.9f64, 0.45f64, 2.6 * extent);
    let eye = target + V3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * dist;
    let f = (target - eye).normalize();
    let r = f.cross(&V3::z()).normalize();
    let u = r.cross(&f);
    let cam = Camera {
        eye,
        f,
        r,
        u,
        focal: 0.5 * height as f64 / (0.35f64).tan(),
        cx: width as f64 / 2.0,
        cy: height as f64 / 2.0,
    };
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    let err = |e: DrawingAreaErrorKind<_>| format!("cannot draw {}: {e}", path.display());
    root.fill(&RGBColor(247, 247, 244)).map_err(err)?;
    let px = |p: (f64, f64, f64)| (p.0.round() as i32, p.1.round() as i32);
    // Ground grid.
    let step = 10f64.powf(extent.log10().floor()) / 2.0;
    let grid = RGBColor(216, 216, 208);
    let (x0, y0) = (
        ((lo.x - 0.3 * extent) / step).floor() * step,
        ((lo.y - 0.3 * extent) / step).floor() * step,
    );
    let (x1, y1) = (hi.x + 0.3 * extent, hi.y + 0.3 * extent);
    let line = |a: V3, b: V3, c: RGBColor, w: u32| -> Result<(), String> {
        if let (Some(pa), Some(pb)) = (cam.project(&a), cam.project(&b)) {
            root.draw(&PathElement::new(vec![px(pa), px(pb)], c.stroke_width(w)))
                .map_err(err)?;
        }
        Ok(())
    };
    let mut x = x0;
    while x <= x1 + 1e-9 {
        line(V3::new(x, y0, lo.z), V3::new(x, y1, lo.z), grid, 1)?;
        x += step;
    }
    let mut y = y0;
    while y <= y1 + 1e-9 {
        line(V3::new(x0, y, lo.z), V3::new(x1, y, lo.z), grid, 1)?;
        y += step;
    }
    let al = 0.15 * extent;
    line(V3::zeros(), V3::new(al, 0.0, 0.0), RGBColor(192, 57, 43), 2)?;
    line(V3::zeros(), V3::new(0.0, al, 0.0), RGBColor(39, 174, 96), 2)?;
    line(
        V3::zeros(),
        V3::new(0.0, 0.0, al),
        RGBColor(44, 111, 187),
        2,
    )?;
    // Triangles, far to near.
    let light = (cam.u - cam.f + cam.r * 0.3).normalize();
    let mut tris: Vec<Tri> = Vec::new();
    for (b, body) in scene.bodies.iter().enumerate() {
        let (v, t) = body_mesh(scene, b, view);
        let wv: Vec<V3> = v.iter().map(|p| world(b, frame, p)).collect();
        for tri in &t {
            let [a, bb, c] = tri.map(|i| wv[i]);
            let n = (bb - a).cross(&(c - a));
            if n.dot(&(cam.eye - a)) <= 0.0 {
                continue;
            }
            let (Some(pa), Some(pb), Some(pc)) =
                (cam.project(&a), cam.project(&bb), cam.project(&c))
            else {
                continue;
            };
            let k = 0.35 + 0.65 * n.normalize().dot(&light).max(0.0);
            let col = body
                .color
                .map(|x| (255.0 * x * k).round().clamp(0.0, 255.0) as u8);
            tris.push((
                (pa.2 + pb.2 + pc.2) / 3.0,
                [px(pa), px(pb), px(pc)],
                RGBColor(col[0], col[1], col[2]),
            ));
        }
    }
    tris.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, p, c) in &tris {
        root.draw(&Polygon::new(p.to_vec(), c.filled()))
            .map_err(err)?;
        root.draw(&PathElement::new(
            vec![p[0], p[1], p[2], p[0]],
            c.stroke_width(1),
        ))
        .map_err(err)?;
    }
    // The reference and the traced path so far.
    let path_of = |pts: Vec<V3>| -> Vec<(i32, i32)> {
        pts.iter().filter_map(|p| cam.project(p)).map(px).collect()
    };
    if !motion.reference.is_empty() {
        let pts = path_of(motion.reference.iter().map(|r| V3::from(*r)).collect());
        root.draw(&PathElement::new(pts, RGBColor(85, 85, 85).stroke_width(1)))
            .map_err(err)?;
    }
    if let Some(tb) = scene.trace {
        let pts = path_of((0..=frame).map(|i| motion.pose(i, tb).0).collect());
        root.draw(&PathElement::new(
            pts,
            RGBColor(11, 61, 145).stroke_width(2),
        ))
        .map_err(err)?;
    }
    let mut label = format!("t = {:.3} s", motion.time[frame]);
    if let Some(e) = motion.error(scene, frame) {
        label += &format!("   tracking error = {:.4} mm", e * 1e3);
    }
    let font = ("sans-serif", 16).into_font().color(&RGBColor(34, 34, 34));
    root.draw(&Text::new(scene.title.clone(), (12, 8), font.clone()))
        .map_err(err)?;
    root.draw(&Text::new(label, (12, 30), font)).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
