//! End-to-end tests of `glide ig3` and of the Isoglide3 blocks in diagrams, driving the real binary.

use std::path::Path;
use std::process::{Command, Output};

fn glide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(args)
        .output()
        .expect("run glide")
}

fn out_dir(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-ig3-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn ik_json_is_one_stable_object_matching_the_closed_form() {
    let o = glide(&["ig3", "ik", "0.5", "0.25", "0.35", "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["p", "d", "theta", "margin"] {
        assert!(v.get(k).is_some(), "missing {k}: {v}");
    }
    assert_eq!(v["d"], serde_json::json!([0.5, 0.25, 0.35]));
    // Leg 1 at home: (a, b) = (y - L, z) = (0.2, 0.35), r^2 = 0.1625; L1 = L2 = 0.5 gives
    // margin = 2 r sqrt(1 - r^2).
    let r2: f64 = 0.2 * 0.2 + 0.35 * 0.35;
    let m1 = v["margin"][0].as_f64().unwrap();
    assert!((m1 - 2.0 * (r2 * (1.0 - r2)).sqrt()).abs() < 1e-12);
    // The angles put leg 1's joint B1 at P - (0, L, 0): eqs. (1) and (2).
    let (t11, t12) = (
        v["theta"][0][0].as_f64().unwrap(),
        v["theta"][0][1].as_f64().unwrap(),
    );
    assert!((0.5 * t11.cos() + 0.5 * t12.cos() + 0.05 - 0.25).abs() < 1e-12);
    assert!((0.5 * t11.sin() + 0.5 * t12.sin() - 0.35).abs() < 1e-12);
    // Branches flip the sign of θ12 - θ11; overrides change the geometry.
    let o = glide(&[
        "ig3", "ik", "0.5", "0.25", "0.35", "--json", "--branch", "-1,1,1",
    ]);
    let w: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let d = w["theta"][0][1].as_f64().unwrap() - w["theta"][0][0].as_f64().unwrap();
    assert!(d.sin() < 0.0 && (w["margin"][0].as_f64().unwrap() - m1).abs() < 1e-12);
    let o = glide(&[
        "ig3", "ik", "0.5", "0.25", "0.35", "--json", "--set", "l1=0.6",
    ]);
    let w: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_ne!(w["margin"][0], v["margin"][0]);
}

#[test]
fn fk_and_unreachable_poses() {
    let o = glide(&["ig3", "fk", "0.6", "0.1", "0.3", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["p"], serde_json::json!([0.6, 0.1, 0.3]));
    let o = glide(&["ig3", "ik", "0.9", "-0.2", "0.1"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("leg 3 cannot reach") && e.contains("[0.000000, 1.000000]"),
        "{e}"
    );
    let o = glide(&["ig3", "ik", "0.5", "0.25", "1.2"]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("slider 3"),
        "stroke"
    );
    let o = glide(&[
        "ig3",
        "ik",
        "0.5",
        "0.25",
        "0.35",
        "--robot",
        "/nonexistent.ron",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = glide(&["ig3", "ik", "0.5", "0.25", "0.35", "--set", "l1=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("l1"));
}

#[test]
fn workspace_writes_the_point_cloud_and_margin_maps() {
    let d = out_dir("ws");
    let o = glide(&[
        "ig3",
        "workspace",
        "--resolution",
        "0.02",
        "--margin",
        "0.2",
        "--out",
        d.to_str().unwrap(),
    ]);
    let s = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        s.contains("grid 50×50×50") && s.contains("volume") && s.contains("bounding box"),
        "{s}"
    );
    let csv = std::fs::read_to_string(d.join("workspace.csv")).unwrap();
    assert_eq!(csv.lines().next(), Some("x,y,z,min_margin"));
    let cells: usize = s
        .split("workspace: ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(csv.lines().count() - 1, cells);
    for plane in ["xy", "xz", "yz"] {
        let png = std::fs::read(d.join(format!("workspace_{plane}.png"))).unwrap();
        // PNG signature, then IHDR with the size: 50 cells scaled by 8 = 400 pixels.
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&png[12..16], b"IHDR");
        assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 400);
        assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 400);
    }
    let o = glide(&[
        "ig3",
        "workspace",
        "--resolution",
        "0",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_kinematics_diagram_runs_and_fk_recovers_the_circle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = out_dir("diag");
    let o = glide(&[
        "run",
        root.join("diagrams/isoglide3_kinematics.ron")
            .to_str()
            .unwrap(),
        "--out",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let check = std::fs::read_to_string(d.join("check.csv")).unwrap();
    let mut rows = 0;
    for line in check.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        for i in 0..3 {
            assert!(
                (v[1 + i] - v[4 + i]).abs() < 1e-15,
                "FK(IK(p)) != p: {line}"
            );
        }
        rows += 1;
    }
    assert_eq!(rows, 1001);
}

#[test]
fn an_unreachable_pose_in_a_diagram_stops_the_run_naming_the_leg() {
    let d = out_dir("unreach");
    let f = d.join("d.ron");
    // A line from home to a point leg 3 cannot reach, reached at t = 1.
    std::fs::write(
        &f,
        "Diagram(stop_time: 2.0, solver: (method: \"rk4\", step: 0.01), blocks: {\n  \"line\": Line(from: [0.5, 0.25, 0.35], to: [0.95, -0.2, 0.35], duration: 1.0),\n  \"ik\": Ig3Ik(),\n  \"s\": Scope(),\n}, connections: [(\"line.p\", \"ik.p\"), (\"ik.d\", \"s\")])\n",
    )
    .unwrap();
    let o = glide(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("block `ik` failed at t = ") && e.contains("leg 3 cannot reach"),
        "{e}"
    );
    assert!(
        std::fs::read_to_string(d.join("s.csv"))
            .unwrap()
            .lines()
            .count()
            > 10,
        "rows before the failure kept"
    );
}

/// `diagrams/isoglide3_radius.sweep.ron` sweeps the circle's radius (a tunable parameter) through the
/// kinematics diagram. Radii up to 0.35 m run; from 0.4 m a leg or a slider is out of range and the case is
/// recorded as failed with that message while the sweep goes on. Each kept minimum margin is checked against
/// a second path: the library's closed-form IK (`glide_ig3::ik`, atan2-based angles) on the same circle,
/// margin |sin(θi2 − θi1)|, over the same 0.01 s output grid.
#[test]
fn radius_sweep_reports_margins_and_unreachable_circles() {
    let out = out_dir("radius-sweep");
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams/isoglide3_radius.sweep.ron");
    let o = glide(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("12 cases (5 failed)"));
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let robot = glide_ig3::Robot::default();
    for line in summary.lines().skip(1) {
        let c: Vec<&str> = line.splitn(8, ',').collect();
        let radius: f64 = c[1].parse().unwrap();
        if radius > 0.375 {
            assert_eq!(c[6], "failed", "{line}");
            assert!(
                c[7].contains("cannot reach") || c[7].contains("outside its stroke"),
                "{line}"
            );
            continue;
        }
        assert_eq!(c[6], "ok", "{line}");
        let circle = glide_ig3::trajectory::Circle {
            center: [0.5, 0.25, 0.35],
            radius,
            axes: (0, 1),
            period: 5.0,
            phase: 0.0,
            ramp: 1.0,
        };
        let (mut legs, mut x_max) = ([f64::INFINITY; 3], f64::NEG_INFINITY);
        for k in 0..=1000 {
            let p = circle.sample(k as f64 * 0.01).p;
            let pose = glide_ig3::ik(&robot, p).unwrap();
            for (i, m) in legs.iter_mut().enumerate() {
                let th = pose.theta[i];
                *m = m.min((th[1] - th[0]).sin().abs());
            }
            x_max = x_max.max(p[0]);
        }
        for i in 0..3 {
            let got: f64 = c[2 + i].parse().unwrap();
            assert!(
                (got - legs[i]).abs() < 1e-9,
                "radius {radius}, leg {}: {got} vs {}",
                i + 1,
                legs[i]
            );
        }
        let got: f64 = c[5].parse().unwrap();
        assert!(
            (got - x_max).abs() < 1e-9,
            "radius {radius}: x_max {got} vs {x_max}"
        );
    }
    // The paper's 0.3 m circle keeps every leg at 0.64 or more (docs/isoglide3.md).
    assert!(summary.contains("\n5,0.3,"));
}
