//! Glide animation: see a mechanism move. Each body is drawn as the convex hull of its visual points or as
//! its equivalent inertia ellipsoid (the seed paper's Fig. 14), from poses logged by the `Animation` block.
//!
//! - [`hull`]: 3D convex hulls; [`ellipsoid`]: equivalent inertia ellipsoids.
//! - [`scene`]: bodies as drawn, and the motion (poses per time, reference path, tracking error).
//! - [`html`]: one self-contained HTML page with Glide's canvas viewer (no network).
//! - [`gltf`]: glTF 2.0 export with node translation/rotation animation.
//! - [`still`]: a PNG still without a browser.
//! - [`block`]: the `Animation` sink block.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod block;
pub mod ellipsoid;
pub mod gltf;
pub mod html;
pub mod hull;
pub mod scene;
pub mod still;

use std::path::{Path, PathBuf};

pub use block::{Animation, Outputs3d, register};
pub use gltf::View;
pub use scene::{Motion, Scene};

/// Writes `<stem>.html` (and `<stem>.gltf`, `<stem>.png` if asked) for `motion` into `dir`.
pub fn write_all(
    dir: &Path,
    stem: &str,
    scene: &Scene,
    motion: &Motion,
    out: &Outputs3d,
) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    let frames = motion.decimate(1.0 / out.fps);
    let html = dir.join(format!("{stem}.html"));
    std::fs::write(&html, html::animation_html(scene, &frames))
        .map_err(|e| format!("cannot write {}: {e}", html.display()))?;
    written.push(html);
    if out.gltf {
        let path = dir.join(format!("{stem}.gltf"));
        let doc = gltf::gltf(scene, &frames, out.view);
        std::fs::write(&path, doc.to_string())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        written.push(path);
    }
    if out.png {
        let path = dir.join(format!("{stem}.png"));
        let last = motion.time.len().saturating_sub(1);
        still::render_png(&path, scene, motion, last, out.view, (960, 600))?;
        written.push(path);
    }
    Ok(written)
}

/// Reads `<stem>.scene.json` and `<stem>.csv` from a results directory (as the `Animation` block wrote them).
pub fn read_results(dir: &Path, stem: &str) -> Result<(Scene, Motion), String> {
    let sp = dir.join(format!("{stem}.scene.json"));
    let text =
        std::fs::read_to_string(&sp).map_err(|e| format!("cannot read {}: {e}", sp.display()))?;
    let scene: Scene = serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}:{}:{}: not a Glide scene: {e}",
            sp.display(),
            e.line(),
            e.column()
        )
    })?;
    let cp = dir.join(format!("{stem}.csv"));
    let mut rd =
        csv::Reader::from_path(&cp).map_err(|e| format!("cannot read {}: {e}", cp.display()))?;
    let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| format!("{}: {e}", cp.display()))?;
        let vals: Result<Vec<f64>, _> = rec.iter().map(str::parse::<f64>).collect();
        let vals = vals.map_err(|e| format!("{}:{}: {e}", cp.display(), i + 2))?;
        if vals.is_empty() {
            continue;
        }
        rows.push((vals[0], vals[1..].to_vec()));
    }
    let motion = Motion::from_rows(
        rows.iter().map(|(t, r)| (*t, r.as_slice())),
        scene.n_moving(),
        scene.reference,
    )
    .map_err(|e| format!("{}: {e}", cp.display()))?;
    Ok((scene, motion))
}

/// Stems of the animations in a results directory (files `<stem>.scene.json`), sorted.
pub fn animations_in(dir: &Path) -> Result<Vec<String>, String> {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    let mut out: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".scene.json"))
                .map(str::to_string)
        })
        .collect();
    out.sort();
    Ok(out)
}
