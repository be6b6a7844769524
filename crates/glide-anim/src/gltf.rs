//! glTF 2.0 export of an animation: one node per body with its mesh (hull or ellipsoid), a linear animation
//! of each node's translation and rotation, and the reference path as a line strip. One `.gltf` file with
//! the buffer inline (base64), for Blender or any glTF viewer.

use serde_json::{Value, json};

use crate::ellipsoid::ellipsoid_mesh;
use crate::scene::{Motion, Scene};

/// Which shape stands for each body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Convex hulls of the visual points.
    Hull,
    /// Equivalent inertia ellipsoids.
    Ellipsoid,
}

impl std::str::FromStr for View {
    type Err = String;
    fn from_str(s: &str) -> Result<View, String> {
        match s {
            "hull" | "hulls" => Ok(View::Hull),
            "ellipsoid" | "ellipsoids" => Ok(View::Ellipsoid),
            _ => Err(format!("unknown view `{s}` (hull, ellipsoid)")),
        }
    }
}

/// The triangles of body `b` in body coordinates, for `view` (a massless body keeps its hull).
pub fn body_mesh(scene: &Scene, b: usize, view: View) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let body = &scene.bodies[b];
    match (view, &body.ellipsoid) {
        (View::Ellipsoid, Some(e)) => ellipsoid_mesh(e, 10, 18),
        _ => (body.hull_vertices.clone(), body.hull_triangles.clone()),
    }
}

struct Buf {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buf {
    /// Appends f32 data as a buffer view and an accessor with exact min/max; returns the accessor index.
    fn push(&mut self, data: &[f32], kind: &str, comps: usize, target: Option<u32>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let offset = self.bytes.len();
        for v in data {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        let mut min = vec![f32::INFINITY; comps];
        let mut max = vec![f32::NEG_INFINITY; comps];
        for (i, &v) in data.iter().enumerate() {
            min[i % comps] = min[i % comps].min(v);
            max[i % comps] = max[i % comps].max(v);
        }
        let mut view = json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.views.push(view);
        self.accessors.push(json!({
            "bufferView": self.views.len() - 1,
            "componentType": 5126,
            "count": data.len() / comps,
            "type": kind,
            "min": min,
            "max": max,
        }));
        self.accessors.len() - 1
    }
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        out.push(A[(n >> 18) as usize & 63] as char);
        out.push(A[(n >> 12) as usize & 63] as char);
        out.push(if c.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if c.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

/// The glTF document (JSON) of `motion` of `scene`.
pub fn gltf(scene: &Scene, motion: &Motion, view: View) -> Value {
    let mut buf = Buf {
        bytes: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut nodes = Vec::new();
    let mut meshes = Vec::new();
    let mut materials = Vec::new();
    for (b, body) in scene.bodies.iter().enumerate() {
        let (v, t) = body_mesh(scene, b, view);
        // Flat shading: three vertices of its own per triangle, with the face normal.
        let mut pos = Vec::with_capacity(t.len() * 9);
        let mut nrm = Vec::with_capacity(t.len() * 9);
        for tri in &t {
            let [a, bb, c] = tri.map(|i| nalgebra::Vector3::from(v[i]));
            let n = (bb - a).cross(&(c - a));
            let n = if n.norm() > 0.0 { n.normalize() } else { n };
            for p in [a, bb, c] {
                pos.extend([p.x as f32, p.y as f32, p.z as f32]);
                nrm.extend([n.x as f32, n.y as f32, n.z as f32]);
            }
        }
        let mut node = json!({"name": body.name});
        if !pos.is_empty() {
            let pa = buf.push(&pos, "VEC3", 3, Some(34962));
            let na = buf.push(&nrm, "VEC3", 3, Some(34962));
            materials.push(json!({
                "name": body.name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [body.color[0], body.color[1], body.color[2], 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.8
                },
                "doubleSided": true
            }));
            meshes.push(json!({
                "name": body.name,
                "primitives": [{"attributes": {"POSITION": pa, "NORMAL": na}, "material": materials.len() - 1, "mode": 4}]
            }));
            node["mesh"] = json!(meshes.len() - 1);
        }
        nodes.push(node);
    }
    if !motion.reference.is_empty() {
        let pts: Vec<f32> = motion
            .reference
            .iter()
            .flat_map(|r| r.map(|x| x as f32))
            .collect();
        let pa = buf.push(&pts, "VEC3", 3, Some(34962));
        materials.push(json!({
            "name": "reference",
            "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.2, 0.2, 1.0], "metallicFactor": 0.0}
        }));
        meshes.push(json!({
            "name": "reference",
            "primitives": [{"attributes": {"POSITION": pa}, "material": materials.len() - 1, "mode": 3}]
        }));
        nodes.push(json!({"name": "reference", "mesh": meshes.len() - 1}));
    }
    let mut animations = Vec::new();
    if !motion.time.is_empty() {
        let times: Vec<f32> = motion.time.iter().map(|&t| t as f32).collect();
        let ta = buf.push(&times, "SCALAR", 1, None);
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        for (b, body) in scene.bodies.iter().enumerate().filter(|(_, b)| b.moving) {
            let mut tr = Vec::with_capacity(times.len() * 3);
            let mut rot = Vec::with_capacity(times.len() * 4);
            for p in &motion.poses {
                let s = &p[7 * b..7 * b + 7];
                tr.extend([s[0] as f32, s[1] as f32, s[2] as f32]);
                // glTF quaternions are (x, y, z, w).
                rot.extend([s[4] as f32, s[5] as f32, s[6] as f32, s[3] as f32]);
            }
            let tra = buf.push(&tr, "VEC3", 3, None);
            let roa = buf.push(&rot, "VEC4", 4, None);
            for (acc, path) in [(tra, "translation"), (roa, "rotation")] {
                samplers.push(json!({"input": ta, "output": acc, "interpolation": "LINEAR"}));
                channels.push(
                    json!({"sampler": samplers.len() - 1, "target": {"node": b, "path": path}}),
                );
            }
            let _ = body;
        }
        animations.push(json!({"name": scene.title, "samplers": samplers, "channels": channels}));
    }
    // Each node at its first pose, so viewers that do not play animations show the start.
    for (b, body) in scene.bodies.iter().enumerate() {
        if body.moving && !motion.poses.is_empty() {
            let s = &motion.poses[0][7 * b..7 * b + 7];
            nodes[b]["translation"] = json!([s[0], s[1], s[2]]);
            nodes[b]["rotation"] = json!([s[4], s[5], s[6], s[3]]);
        }
    }
    json!({
        "asset": {"version": "2.0", "generator": "Glide (glide-anim)"},
        "scene": 0,
        "scenes": [{"name": scene.title, "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{
            "byteLength": buf.bytes.len(),
            "uri": format!("data:application/octet-stream;base64,{}", base64(&buf.bytes)),
        }],
        "animations": animations,
    })
}
