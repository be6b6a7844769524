//! Specifications of the animation crate: inertia ellipsoids against closed forms, hulls against their
//! points, and the glTF file against the glTF 2.0 rules it must keep (accessor bounds, buffer ranges) and
//! against the poses it was made from.

use approx::assert_relative_eq;
use glide_anim::ellipsoid::equivalent_ellipsoid;
use glide_anim::gltf::{View, base64, gltf};
use glide_anim::hull::convex_hull;
use glide_anim::scene::{Motion, Scene, visual_points};
use glide_multibody::Geometry;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde_json::Value;

fn sorted(mut v: [f64; 3]) -> [f64; 3] {
    v.sort_by(f64::total_cmp);
    v
}

#[test]
fn a_box_s_ellipsoid_has_semi_axes_sqrt_5_12_times_its_edges() {
    // Solid box m, edges (a, b, c): Ixx = m (b² + c²) / 12 etc. (textbook). The ellipsoid with those
    // moments has semi-axes² = 5 (I₂ + I₃ − I₁) / (2m) = 5 a² / 12.
    let (m, a, b, c) = (2.5, 0.4, 0.25, 0.1);
    let i = Matrix3::from_diagonal(&Vector3::new(
        m * (b * b + c * c) / 12.0,
        m * (a * a + c * c) / 12.0,
        m * (a * a + b * b) / 12.0,
    ));
    let e = equivalent_ellipsoid(m, [0.0; 3], &i).unwrap();
    let k = (5.0f64 / 12.0).sqrt();
    let got = sorted(e.semi_axes);
    let want = sorted([k * a, k * b, k * c]);
    for j in 0..3 {
        assert_relative_eq!(got[j], want[j], max_relative = 1e-12);
    }
    // And the ellipsoid's own moments m (b² + c²) / 5 give back the box's.
    for j in 0..3 {
        let (p, q) = (e.semi_axes[(j + 1) % 3], e.semi_axes[(j + 2) % 3]);
        assert_relative_eq!(
            m * (p * p + q * q) / 5.0,
            e.moments[j],
            max_relative = 1e-12
        );
    }
}

#[test]
fn a_rotated_rod_s_ellipsoid_lies_along_the_rod_with_length_l_sqrt_5_12() {
    // A slender rod of mass m and length l: m l²/12 about axes through its centre across it, m r²/2 about
    // it (a solid cylinder of radius r). Rotated arbitrarily, the long semi-axis lies along the rod with
    // a² = 5 (2 · m l²/12 − m r²/2) / (2m); the short ones b² = 5 (m r²/2) / (2m) = 5 r²/4.
    let (m, l, r) = (1.0, 0.5, 0.01);
    let rot = Rotation3::from_euler_angles(0.3, -0.7, 1.1);
    let axis = rot * Vector3::x();
    let perp = m * l * l / 12.0;
    let ax = m * r * r / 2.0;
    let i = rot.matrix()
        * Matrix3::from_diagonal(&Vector3::new(ax, perp, perp))
        * rot.matrix().transpose();
    let e = equivalent_ellipsoid(m, [0.1, 0.2, 0.3], &i).unwrap();
    let long = (0..3)
        .max_by(|&a, &b| e.semi_axes[a].total_cmp(&e.semi_axes[b]))
        .unwrap();
    let a_want = (5.0 * (2.0 * perp - ax) / (2.0 * m)).sqrt();
    assert_relative_eq!(e.semi_axes[long], a_want, max_relative = 1e-10);
    assert_relative_eq!(
        Vector3::from(e.axes[long]).dot(&axis).abs(),
        1.0,
        epsilon = 1e-12
    );
    for k in (0..3).filter(|&k| k != long) {
        assert_relative_eq!(e.semi_axes[k], (1.25 * r * r).sqrt(), max_relative = 1e-6);
    }
    // The axes are a rotation.
    let a = Matrix3::from_columns(&e.axes.map(Vector3::from));
    assert_relative_eq!(a.determinant(), 1.0, epsilon = 1e-12);
    assert_eq!(e.center, [0.1, 0.2, 0.3]);
}

#[test]
fn convex_hulls_contain_every_visual_point_and_their_vertices_are_among_them() {
    // Deterministic pseudo-random clouds (a linear congruential generator), plus box and cylinder geometry.
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut clouds: Vec<Vec<[f64; 3]>> = Vec::new();
    for n in [4, 10, 50, 200] {
        clouds.push((0..n).map(|_| [rnd(), rnd() * 0.3, rnd() * 2.0]).collect());
    }
    clouds.push(visual_points(&[
        Geometry::Box {
            size: [0.1, 0.2, 0.3],
            center: [0.0, 0.0, 0.05],
        },
        Geometry::Cylinder {
            radius: 0.02,
            from: [0.0, 0.0, 0.0],
            to: [0.3, 0.4, 0.0],
        },
    ]));
    for pts in &clouds {
        let h = convex_hull(pts);
        assert!(!h.triangles.is_empty());
        for p in pts {
            assert!(
                h.outside_distance(*p) <= 1e-9,
                "a point lies outside the hull"
            );
        }
        for v in &h.vertices {
            assert!(pts.contains(v));
        }
        // A closed surface: every directed edge has its opposite (each edge shared by two faces).
        let mut edges = std::collections::HashSet::new();
        for t in &h.triangles {
            for k in 0..3 {
                edges.insert((t[k], t[(k + 1) % 3]));
            }
        }
        for &(a, b) in &edges {
            assert!(edges.contains(&(b, a)), "open edge {a}-{b}");
        }
        // Euler's formula for a triangulated sphere: F = 2V − 4.
        assert_eq!(h.triangles.len(), 2 * h.vertices.len() - 4);
    }
}

fn four_bar() -> glide_multibody::Mechanism {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../diagrams/mechanisms/four_bar.mech.ron");
    glide_multibody::load(&path).expect("the four-bar loads")
}

fn motion(scene: &Scene, n: usize) -> Motion {
    let nb = scene.n_moving();
    let mut m = Motion::default();
    for i in 0..n {
        let t = i as f64 * 0.1;
        let mut row = Vec::new();
        for b in 0..nb {
            let q = UnitQuaternion::from_euler_angles(0.1 * t, 0.2 * b as f64, t);
            row.extend([t, b as f64 * 0.1, -t, q.w, q.i, q.j, q.k]);
        }
        m.time.push(t);
        m.poses.push(row);
        m.reference.push([t, 0.0, 0.0]);
    }
    m
}

fn decode(uri: &str) -> Vec<u8> {
    let s = uri
        .strip_prefix("data:application/octet-stream;base64,")
        .unwrap();
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    } as u32;
    let b: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::new();
    for ch in b.chunks(4) {
        let n = ch
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &c)| n | val(c) << (18 - 6 * i));
        out.push((n >> 16) as u8);
        if ch.len() > 2 {
            out.push((n >> 8) as u8);
        }
        if ch.len() > 3 {
            out.push(n as u8);
        }
    }
    out
}

fn floats(doc: &Value, buf: &[u8], acc: usize) -> Vec<f32> {
    let a = &doc["accessors"][acc];
    let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let off = v["byteOffset"].as_u64().unwrap() as usize;
    let comps = match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC3" => 3,
        "VEC4" => 4,
        t => panic!("type {t}"),
    };
    let n = a["count"].as_u64().unwrap() as usize * comps;
    (0..n)
        .map(|i| f32::from_le_bytes(buf[off + 4 * i..off + 4 * i + 4].try_into().unwrap()))
        .collect()
}

#[test]
fn base64_matches_rfc_4648_test_vectors() {
    // RFC 4648 §10.
    for (a, b) in [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ] {
        assert_eq!(base64(a.as_bytes()), b);
    }
}

#[test]
fn the_gltf_file_keeps_the_format_s_rules_and_round_trips_the_poses() {
    let mech = four_bar();
    let scene = Scene::of_mechanism(&mech, "four bar", None, true).unwrap();
    let m = motion(&scene, 25);
    for view in [View::Hull, View::Ellipsoid] {
        let doc = gltf(&scene, &m, view);
        assert_eq!(doc["asset"]["version"], "2.0");
        let buf = decode(doc["buffers"][0]["uri"].as_str().unwrap());
        assert_eq!(
            buf.len() as u64,
            doc["buffers"][0]["byteLength"].as_u64().unwrap()
        );
        // Buffer views inside the buffer, 4-byte aligned; accessors inside their views; min/max exact.
        for v in doc["bufferViews"].as_array().unwrap() {
            let (o, l) = (
                v["byteOffset"].as_u64().unwrap(),
                v["byteLength"].as_u64().unwrap(),
            );
            assert!(o.is_multiple_of(4) && o + l <= buf.len() as u64);
        }
        for (k, a) in doc["accessors"].as_array().unwrap().iter().enumerate() {
            assert_eq!(a["componentType"], 5126);
            let data = floats(&doc, &buf, k);
            let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
            assert_eq!(data.len() as u64 * 4, v["byteLength"].as_u64().unwrap());
            let comps = a["min"].as_array().unwrap().len();
            for c in 0..comps {
                let lo = data
                    .iter()
                    .skip(c)
                    .step_by(comps)
                    .fold(f32::INFINITY, |m, &x| m.min(x));
                let hi = data
                    .iter()
                    .skip(c)
                    .step_by(comps)
                    .fold(f32::NEG_INFINITY, |m, &x| m.max(x));
                assert_eq!(a["min"][c].as_f64().unwrap() as f32, lo);
                assert_eq!(a["max"][c].as_f64().unwrap() as f32, hi);
            }
        }
        // Every mesh has triangles (mode 4) whose vertex count is a multiple of 3, or is the reference line.
        for mesh in doc["meshes"].as_array().unwrap() {
            let p = &mesh["primitives"][0];
            let n =
                doc["accessors"][p["attributes"]["POSITION"].as_u64().unwrap() as usize]["count"]
                    .as_u64()
                    .unwrap();
            if p["mode"] == 4 {
                assert!(n > 0 && n.is_multiple_of(3));
            }
        }
        // The animation gives back the poses (f32) at every time, quaternions as (x, y, z, w).
        let anim = &doc["animations"][0];
        let mut seen = 0;
        for ch in anim["channels"].as_array().unwrap() {
            let node = ch["target"]["node"].as_u64().unwrap() as usize;
            let s = &anim["samplers"][ch["sampler"].as_u64().unwrap() as usize];
            let times = floats(&doc, &buf, s["input"].as_u64().unwrap() as usize);
            assert_eq!(times.len(), m.time.len());
            let out = floats(&doc, &buf, s["output"].as_u64().unwrap() as usize);
            for (i, row) in m.poses.iter().enumerate() {
                assert_eq!(times[i], m.time[i] as f32);
                let p = &row[7 * node..7 * node + 7];
                match ch["target"]["path"].as_str().unwrap() {
                    "translation" => {
                        for c in 0..3 {
                            assert_eq!(out[3 * i + c], p[c] as f32);
                        }
                    }
                    "rotation" => {
                        let want = [p[4], p[5], p[6], p[3]];
                        for c in 0..4 {
                            assert_eq!(out[4 * i + c], want[c] as f32);
                        }
                    }
                    x => panic!("path {x}"),
                }
            }
            seen += 1;
        }
        assert_eq!(seen, 2 * scene.n_moving());
    }
}
