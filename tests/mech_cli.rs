//! End-to-end tests of `glide mech inspect`, `glide ig3 dynamics`, `glide ig3 mech` and the Mechanism block
//! in a diagram, driving the real binary; expected numbers come from independent models.

use std::path::Path;
use std::process::{Command, Output};

use glide_ig3::Robot;
use glide_ig3::dynamics::analytic;

fn glide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run glide")
}

/// `glide run DIAGRAM --out OUT`, which must succeed; returns its standard error (notes and warnings).
fn run_ok(diagram: &str, out: &Path) -> String {
    let o = glide(&["run", diagram, "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(0), "{err}");
    err + &String::from_utf8_lossy(&o.stdout)
}

fn ok_json(o: &Output) -> serde_json::Value {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

fn v3(v: &serde_json::Value) -> [f64; 3] {
    [
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    ]
}

#[test]
fn ig3_dynamics_json_matches_the_lagrange_model() {
    let r = Robot::default();
    let (p, vel, acc) = ([0.6, 0.3, 0.3], [0.2, -0.1, 0.3], [1.0, -2.0, 0.5]);
    let inv = ok_json(&glide(&[
        "ig3", "dynamics", "--pose", "0.6", "0.3", "0.3", "--vel", "0.2", "-0.1", "0.3", "--accel",
        "1", "-2", "0.5", "--json",
    ]));
    let f = v3(&inv["force"]);
    let f_an = analytic::inverse(&r, p, vel, acc).unwrap();
    let stat = v3(&inv["static_force"]);
    let stat_an = analytic::inverse(&r, p, [0.0; 3], [0.0; 3]).unwrap();
    let m_an = analytic::mass_matrix(&r, p).unwrap();
    for i in 0..3 {
        assert!((f[i] - f_an[i]).abs() < 1e-9 * 100.0, "{f:?} vs {f_an:?}");
        assert!(
            (stat[i] - stat_an[i]).abs() < 1e-9 * 100.0,
            "{stat:?} vs {stat_an:?}"
        );
        for j in 0..3 {
            let m = inv["mass_matrix"][i][j].as_f64().unwrap();
            assert!(
                (m - m_an[i][j]).abs() < 1e-9 * 10.0,
                "M[{i}][{j}] {m} vs {}",
                m_an[i][j]
            );
        }
    }
    // Forward dynamics with the analytic forces gives back the acceleration.
    let args: Vec<String> = [
        "ig3", "dynamics", "--pose", "0.6", "0.3", "0.3", "--vel", "0.2", "-0.1", "0.3", "--force",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(f_an.iter().map(|x| format!("{x:.17e}")))
    .chain(["--json".to_string()])
    .collect();
    let fwd = ok_json(&glide(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    let a = v3(&fwd["accel"]);
    for i in 0..3 {
        assert!((a[i] - acc[i]).abs() < 1e-9, "{a:?} vs {acc:?}");
    }
    // A pose out of reach is an input error naming the slider.
    let o = glide(&["ig3", "dynamics", "--pose", "2", "0", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("slider 1"));
}

#[test]
fn mech_inspect_reports_redundancy_and_the_static_forces() {
    let v = ok_json(&glide(&[
        "mech",
        "inspect",
        "diagrams/mechanisms/isoglide3.mech.ron",
        "--json",
    ]));
    assert_eq!(
        (
            v["dof"].as_u64(),
            v["redundant"].as_u64(),
            v["rank"].as_u64()
        ),
        (Some(3), Some(3), Some(7))
    );
    assert_eq!(
        v["independent"],
        serde_json::json!(["slider1", "slider2", "slider3"])
    );
    // At rest with no actuation, the bias forces are the static forces holding the pose (Lagrange model).
    let stat = analytic::inverse(&Robot::default(), [0.5, 0.25, 0.35], [0.0; 3], [0.0; 3]).unwrap();
    let bias = v3(&v["bias"]);
    for i in 0..3 {
        assert!((bias[i] - stat[i]).abs() < 1e-9, "{bias:?} vs {stat:?}");
    }
    let fb = ok_json(&glide(&[
        "mech",
        "inspect",
        "diagrams/mechanisms/four_bar.mech.ron",
        "--q",
        "1.0",
        "--json",
    ]));
    assert_eq!(
        (fb["dof"].as_u64(), fb["redundant"].as_u64()),
        (Some(1), Some(3))
    );
    let o = glide(&[
        "mech",
        "inspect",
        "diagrams/mechanisms/four_bar.mech.ron",
        "--q",
        "1",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--q needs 1 values"));
}

#[test]
fn the_isoglide3_mechanism_file_is_what_glide_ig3_mech_writes() {
    let o = glide(&["ig3", "mech"]);
    assert_eq!(o.status.code(), Some(0));
    let file = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams/mechanisms/isoglide3.mech.ron"),
    )
    .unwrap();
    assert!(
        String::from_utf8_lossy(&o.stdout) == file,
        "diagrams/mechanisms/isoglide3.mech.ron is stale: run `glide ig3 mech --out diagrams/mechanisms/isoglide3.mech.ron`"
    );
}

#[test]
fn four_bar_diagram_runs_and_its_rocker_follows_the_closed_form() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-fourbar-{}", std::process::id()));
    assert!(run_ok("diagrams/four_bar.ron", &dir).contains("3 redundant constraints"));
    let mut rd = csv::Reader::from_path(dir.join("angles.csv")).unwrap();
    let (a, b, c, d) = (0.4f64, 0.1f64, 0.35f64, 0.3f64);
    let mut n = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        let (t2, t4): (f64, f64) = (rec[1].parse().unwrap(), rec[2].parse().unwrap());
        // P cos θ4 + Q sin θ4 = R from |(a, 0) + d e(θ4) − b e(θ2)| = c.
        let p = 2.0 * a * d - 2.0 * b * d * t2.cos();
        let q = -2.0 * b * d * t2.sin();
        let r = c * c - a * a - b * b - d * d + 2.0 * a * b * t2.cos();
        assert!(
            (p * t4.cos() + q * t4.sin() - r).abs() < 1e-12,
            "t = {}",
            &rec[0]
        );
        n += 1;
    }
    assert_eq!(n, 601);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["notes"][0]["block"], "linkage");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rssr_diagram_runs_with_ball_joints_and_its_rocker_follows_the_closed_form() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-rssr-{}", std::process::id()));
    let out = run_ok("diagrams/rssr.ron", &dir);
    // One ball joint in the tree (three coordinates), one closing the loop (three rows).
    assert!(out.contains("5 coordinates, 3 constraint rows of rank 3: 2 degrees of freedom"));
    // The coupler keeps the crank tip A(θ) = (a cos θ, a sin θ, 0) and the rocker tip
    // B(φ) = G + b (0, cos φ, sin φ) at distance L: with D = A − G, D_y cos φ + D_z sin φ = (|D|² + b² − L²) / 2b.
    let (a, b, l, g) = (0.12f64, 0.25f64, 0.3f64, [0.05f64, 0.15, 0.05]);
    let mut rd = csv::Reader::from_path(dir.join("angles.csv")).unwrap();
    let (mut n, mut lo, mut hi) = (0, f64::INFINITY, f64::NEG_INFINITY);
    for rec in rd.records() {
        let rec = rec.unwrap();
        let (th, phi): (f64, f64) = (rec[1].parse().unwrap(), rec[2].parse().unwrap());
        let d = [a * th.cos() - g[0], a * th.sin() - g[1], -g[2]];
        let k = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + b * b - l * l) / (2.0 * b);
        assert!(
            (d[1] * phi.cos() + d[2] * phi.sin() - k).abs() < 1e-12,
            "t = {}",
            &rec[0]
        );
        (lo, hi) = (lo.min(phi), hi.max(phi));
        n += 1;
    }
    assert_eq!(n, 601);
    // Two crank turns in 6 s: the rocker sweeps its whole range (1.646 to 2.233 rad on this branch).
    assert!(lo < 1.65 && hi > 2.23, "rocker range [{lo}, {hi}]");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_ball_joint_swinging_into_its_gimbal_singularity_warns() {
    // A ball-joint pendulum started with its middle angle at 89.5° (|cos β| = 8.7e-3), turning towards 90° at
    // 0.2 rad/s without gravity: within 0.02 s |cos β| falls below the default warning level 5e-3 (89.71°), not
    // at the start.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-gimbal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("ball.mech.ron"),
        r#"Mechanism(
            gravity: (0, 0, 0),
            bodies: [Body(name: "bob", mass: 1.0, com: (0, 0, -0.5), inertia: Diagonal(0.01, 0.01, 0.01))],
            joints: [Joint(name: "ball", type: Spherical, parent: "ground", child: "bob",
                           initials: [0.0, 1.5621, 0.0], initial_velocities: [0.0, 0.2, 0.0])],
        )"#,
    )
    .unwrap();
    let diagram = dir.join("ball.ron");
    std::fs::write(
        &diagram,
        r#"Diagram(
            name: "ball",
            stop_time: 0.02,
            solver: (method: "rk4", step: 0.001),
            blocks: { "pendulum": Mechanism(file: "ball.mech.ron") },
            connections: [],
        )"#,
    )
    .unwrap();
    let err = run_ok(diagram.to_str().unwrap(), &dir.join("out"));
    assert!(
        err.contains("warning: block `pendulum`: approached a singular configuration")
            && err.contains("tree ball joint's gimbal")
            && !err.contains("at t = 0.000000 s"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mechanism_near_a_leg_singularity_warns_and_one_far_from_it_does_not() {
    // Leg 2 of the default design stretches at z = 0.8933 (x = 0.5): at z = 0.892 its margin is 0.086 and the
    // conditioning of the loop closure 4.6e-3, below the default warning level 5e-3 (docs/multibody.md).
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-sing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let diagram = dir.join("near.ron");
    std::fs::write(
        &diagram,
        r#"Diagram(
            name: "near",
            stop_time: 0.05,
            solver: (method: "rk4", step: 0.001),
            blocks: {
                "f": Constant(value: [0.0, 0.0, 0.0]),
                "robot": Ig3Mechanism(initial: (0.5, 0.25, 0.892), stroke: [0.5, 0.5, 0.7]),
            },
            connections: [("f", "robot.force")],
        )"#,
    )
    .unwrap();
    let err = run_ok(diagram.to_str().unwrap(), &dir.join("out"));
    assert!(
        err.contains("warning: block `robot`: approached a singular configuration"),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    assert!(
        summary["notes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n["warning"] == true)
    );
    // The PD diagram stays near home: no warning.
    let err = run_ok("diagrams/isoglide3_pd.ron", &dir.join("pd"));
    assert!(!err.contains("warning"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
