//! The self-contained HTML animation: the scene and motion as inline JSON plus Glide's own canvas viewer
//! (no network, no CDN).

use serde_json::{Value, json};

use crate::scene::{Motion, Scene};

/// The viewer's script (also used by `glide serve`'s page).
pub const VIEWER_JS: &str = include_str!("../assets/viewer.js");
/// The viewer's style sheet.
pub const VIEWER_CSS: &str = include_str!("../assets/viewer.css");

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

/// The data the viewer draws: bodies (hulls, ellipsoids, colours), times, poses, reference and error.
pub fn viewer_data(scene: &Scene, motion: &Motion) -> Value {
    let bodies: Vec<Value> = scene
        .bodies
        .iter()
        .map(|b| {
            json!({
                "name": b.name,
                "color": b.color,
                "moving": b.moving,
                "hull_vertices": b.hull_vertices.iter().map(|v| f32s(v)).collect::<Vec<_>>(),
                "hull_triangles": b.hull_triangles,
                "ellipsoid": b.ellipsoid,
            })
        })
        .collect();
    let error: Option<Vec<f32>> = if scene.trace.is_some() && !motion.reference.is_empty() {
        Some(
            (0..motion.time.len())
                .map(|i| motion.error(scene, i).unwrap_or(f64::NAN) as f32)
                .collect(),
        )
    } else {
        None
    };
    json!({
        "title": scene.title,
        "bodies": bodies,
        "trace": scene.trace,
        "time": motion.time,
        "poses": motion.poses.iter().map(|p| f32s(p)).collect::<Vec<_>>(),
        "reference": if motion.reference.is_empty() { Value::Null } else {
            json!(motion.reference.iter().map(|r| f32s(r)).collect::<Vec<_>>())
        },
        "error": error,
    })
}

/// Escapes JSON for a `<script>` element (no `</script>` or `<!--` inside).
pub fn script_json(v: &Value) -> String {
    v.to_string()
        .replace('<', "\\u003c")
        .replace('>', "\\u003e")
        .replace('&', "\\u0026")
}

/// Minimal HTML escaping for text content.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One self-contained HTML page animating `motion` of `scene`.
pub fn animation_html(scene: &Scene, motion: &Motion) -> String {
    let data = script_json(&viewer_data(scene, motion));
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title} — Glide animation</title>
<style>{css}</style>
</head>
<body>
<div id="viewer"></div>
<p style="margin:0 8px;font-size:13px;color:#555">Drag to orbit, shift-drag or right-drag to pan, scroll to zoom. Made by Glide from logged body poses.</p>
<script id="glide-data" type="application/json">{data}</script>
<script>{js}</script>
<script>
new GlideViewer(document.getElementById('viewer'), JSON.parse(document.getElementById('glide-data').textContent));
</script>
</body>
</html>
"#,
        title = escape(&scene.title),
        css = VIEWER_CSS,
        js = VIEWER_JS,
    )
}
