//! `glide animate RESULTS_DIR`: the animation files again from what an `Animation` block logged (HTML by
//! default, or glTF), and PNG stills at any time, without rerunning the simulation.

use std::path::{Path, PathBuf};

use glide_anim::View;

use crate::cli::Exit;
use crate::cli::bad;

/// Options of `glide animate`.
#[derive(clap::Args, Debug)]
pub struct AnimateArgs {
    /// Results directory of a run whose diagram has an `Animation` block.
    pub dir: PathBuf,
    /// Which animation (its block name) when the directory has several [default: all].
    #[arg(long)]
    pub name: Option<String>,
    /// Output format: html (self-contained page) or gltf (glTF 2.0, buffer inline).
    #[arg(long, default_value = "html")]
    pub format: String,
    /// Output file [default: <dir>/<name>.html or .gltf]; only with one animation.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also render a still frame to this PNG file (no browser needed).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Time of the still, s [default: the last frame].
    #[arg(long)]
    pub time: Option<f64>,
    /// Bodies as `hull` (convex hulls) or `ellipsoid` (inertia ellipsoids), for glTF and PNG.
    #[arg(long, default_value = "hull")]
    pub view: String,
    /// Frames per simulated second kept in the HTML or glTF file.
    #[arg(long, default_value_t = 50.0)]
    pub fps: f64,
    /// PNG size, pixels.
    #[arg(long, num_args = 2, value_names = ["W", "H"], default_values_t = [960, 600])]
    pub size: Vec<u32>,
}

/// Runs `glide animate`.
pub fn animate(a: AnimateArgs) -> Exit {
    match animate_inner(&a) {
        Ok(written) => {
            for p in written {
                outln!("wrote {}", p.display());
            }
            Exit::Ok
        }
        Err(m) => bad(m),
    }
}

fn animate_inner(a: &AnimateArgs) -> Result<Vec<PathBuf>, String> {
    let view: View = a.view.parse()?;
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(format!("--fps must be a positive number, got {}", a.fps));
    }
    let format = a.format.as_str();
    if !matches!(format, "html" | "gltf") {
        return Err(format!("unknown --format `{format}` (html, gltf)"));
    }
    let all = glide_anim::animations_in(&a.dir)?;
    let stems: Vec<String> = match &a.name {
        Some(n) if all.contains(n) => vec![n.clone()],
        Some(n) => {
            return Err(format!(
                "no animation `{n}` in {} (animations: {})",
                a.dir.display(),
                if all.is_empty() {
                    "none".into()
                } else {
                    all.join(", ")
                }
            ));
        }
        None => all,
    };
    if stems.is_empty() {
        return Err(format!(
            "no animation in {}: it needs the files <name>.scene.json and <name>.csv that an `Animation` block \
             writes (see `glide blocks Animation`)",
            a.dir.display()
        ));
    }
    if stems.len() > 1 && (a.out.is_some() || a.png.is_some()) {
        return Err(format!(
            "{} has several animations ({}): choose one with --name",
            a.dir.display(),
            stems.join(", ")
        ));
    }
    let mut written = Vec::new();
    for stem in &stems {
        let (scene, motion) = glide_anim::read_results(&a.dir, stem)?;
        let frames = motion.decimate(1.0 / a.fps);
        let default_out = a.dir.join(format!("{stem}.{format}"));
        let out = a.out.clone().unwrap_or(default_out);
        let text = if format == "html" {
            glide_anim::html::animation_html(&scene, &frames)
        } else {
            glide_anim::gltf::gltf(&scene, &frames, view).to_string()
        };
        write(&out, &text)?;
        written.push(out);
        if let Some(png) = &a.png {
            if motion.time.is_empty() {
                return Err(format!("{stem}: no logged frames"));
            }
            let frame = match a.time {
                None => motion.time.len() - 1,
                Some(t) => {
                    let (t0, t1) = (motion.time[0], motion.time[motion.time.len() - 1]);
                    if !(t >= t0 && t <= t1) {
                        return Err(format!("--time {t} is outside the logged {t0} .. {t1} s"));
                    }
                    motion.time.partition_point(|&x| x <= t).saturating_sub(1)
                }
            };
            let (w, h) = (a.size[0], a.size[1]);
            if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
                return Err(format!(
                    "--size {w} {h}: each side must be 16 to 8192 pixels"
                ));
            }
            glide_anim::still::render_png(png, &scene, &motion, frame, view, (w, h))?;
            written.push(png.clone());
        }
    }
    Ok(written)
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
