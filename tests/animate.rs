//! `glide animate` and the `Animation` block, end to end through the CLI: the files a run writes, their
//! regeneration from a results directory (HTML, glTF, PNG stills), `--replace`, and the errors.

use std::path::PathBuf;
use std::process::{Command, Output};

fn glide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

fn tmp(tag: &str) -> PathBuf {
    let p = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-animate-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).unwrap();
    p
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn a_circle_run_writes_the_animation_and_glide_animate_remakes_it_as_html_gltf_and_png() {
    let dir = tmp("circle");
    let d = dir.to_str().unwrap();
    let o = glide(&[
        "run",
        "diagrams/isoglide3_circle.ron",
        "--stop-time",
        "1.5",
        "-q",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "animation.csv",
        "animation.scene.json",
        "animation.html",
        "animation.png",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    // The CSV is at the animation's 50 frames per second: 0, 0.02, ..., 1.5 s.
    let csv = std::fs::read_to_string(dir.join("animation.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert!(rows[0].starts_with("time,robot.bodies[0]"));
    assert_eq!(rows.len() - 1, 76);
    // Ten moving bodies, 7 numbers each, then the 3 of the reference.
    assert_eq!(rows[0].split(',').count(), 1 + 70 + 3);

    let html = dir.join("again.html");
    let o = glide(&["animate", d, "--out", html.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // The same page as the block wrote (both made from the CSV's frames).
    assert_eq!(
        std::fs::read_to_string(&html).unwrap(),
        std::fs::read_to_string(dir.join("animation.html")).unwrap()
    );

    let png = dir.join("still.png");
    let o = glide(&[
        "animate",
        d,
        "--format",
        "gltf",
        "--view",
        "ellipsoid",
        "--png",
        png.to_str().unwrap(),
        "--time",
        "0.5",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("animation.gltf")).unwrap())
            .unwrap();
    assert_eq!(doc["asset"]["version"], "2.0");
    // Ten bodies and the reference line; 2 channels per body.
    assert_eq!(doc["nodes"].as_array().unwrap().len(), 11);
    assert_eq!(
        doc["animations"][0]["channels"].as_array().unwrap().len(),
        20
    );
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (960, 600));
    let drawn = img.pixels().filter(|p| p.0 != [247, 247, 244]).count();
    assert!(drawn > 5000, "a blank still ({drawn} drawn pixels)");
}

#[test]
fn glide_animate_refuses_what_it_cannot_do_with_exit_code_2() {
    let empty = tmp("empty");
    let o = glide(&["animate", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("no animation in"), "{}", text(&o));

    let dir = tmp("bad");
    let d = dir.to_str().unwrap();
    assert!(
        glide(&[
            "run",
            "diagrams/isoglide3_circle.ron",
            "--stop-time",
            "0.2",
            "-q",
            "--out",
            d
        ])
        .status
        .success()
    );
    for (args, msg) in [
        (vec!["--format", "obj"], "unknown --format `obj`"),
        (vec!["--view", "wire"], "unknown view `wire`"),
        (vec!["--name", "nope"], "no animation `nope`"),
        (
            vec!["--png", "/tmp/x.png", "--time", "5"],
            "outside the logged",
        ),
    ] {
        let mut a = vec!["animate", d];
        a.extend(args);
        let o = glide(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        assert!(text(&o).contains(msg), "{a:?}: {}", text(&o));
    }
    // A scene file that is not one names the file, line and column.
    std::fs::write(
        dir.join("animation.scene.json"),
        "{\n  \"version\": 1,\n  oops\n}",
    )
    .unwrap();
    let o = glide(&["animate", d]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("animation.scene.json:3:"), "{}", text(&o));
}

#[test]
fn an_animation_block_with_an_unknown_body_to_trace_names_the_file_line_and_bodies() {
    let dir = tmp("trace");
    let f = dir.join("d.ron");
    let mech =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("diagrams/mechanisms/four_bar.mech.ron");
    std::fs::write(
        &f,
        format!(
            "Diagram(\n  blocks: {{\n    \"m\": Mechanism(file: {mech:?}, bodies: true),\n    \"a\": Animation(mechanism: {mech:?}, trace: \"nose\"),\n  }},\n  connections: [(\"m.bodies\", \"a.bodies\")],\n)\n"
        ),
    )
    .unwrap();
    let o = glide(&["check", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains("d.ron:4:"), "{t}");
    assert!(t.contains("unknown body `nose` to trace"), "{t}");
    assert!(t.contains("crank"), "{t}");
}

#[test]
fn replace_swaps_a_block_keeping_its_connections_and_its_errors_point_into_the_replacement() {
    let dir = tmp("replace");
    let d = dir.to_str().unwrap();
    let o = glide(&[
        "run",
        "diagrams/isoglide3_circle.ron",
        "--stop-time",
        "1",
        "-q",
        "--out",
        d,
        "--replace",
        "circle=Line(from: (0.5, 0.55, 0.35), to: (0.55, 0.5, 0.4), duration: 0.5)",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // The reference now ends at the line's end point.
    let csv = std::fs::read_to_string(dir.join("inputs.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(&last[1..], &[0.55, 0.5, 0.4]);

    let o = glide(&[
        "check",
        "diagrams/isoglide3_circle.ron",
        "--replace",
        "circle=Line(to: 1)",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--replace:1:8"), "{}", text(&o));
    let o = glide(&[
        "check",
        "diagrams/isoglide3_circle.ron",
        "--replace",
        "wheel=Line()",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("no block `wheel`"), "{}", text(&o));
}

#[test]
fn the_khronos_gltf_validator_finds_no_errors_or_warnings_in_the_exported_files() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let module = root.join("scripts/gltf-validator/node_modules/gltf-validator");
    if !module.exists() {
        let msg = "the glTF-Validator is not installed: run scripts/install-gltf-validator.sh (as .ci/run does)";
        if std::env::var("GLIDE_GLTF_VALIDATOR").as_deref() == Ok("require") {
            panic!("{msg}");
        }
        eprintln!("skipping: {msg}");
        return;
    }
    let dir = tmp("validator");
    let d = dir.to_str().unwrap();
    let o = glide(&[
        "run",
        "diagrams/isoglide3_circle.ron",
        "--stop-time",
        "0.6",
        "-q",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for view in ["hull", "ellipsoid"] {
        let f = dir.join(format!("{view}.gltf"));
        let o = glide(&[
            "animate",
            d,
            "--format",
            "gltf",
            "--view",
            view,
            "--out",
            f.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let out = Command::new("node")
            .arg(root.join("scripts/gltf-validator/validate.js"))
            .arg(&f)
            .output()
            .expect("node runs");
        assert!(out.status.success(), "{}", text(&out));
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(report["errors"], 0, "{view}: {report}");
        assert_eq!(report["warnings"], 0, "{view}: {report}");
    }
}

#[test]
fn a_run_that_fails_still_writes_the_animation_of_what_it_computed() {
    let dir = tmp("fails");
    let d = dir.to_str().unwrap();
    // A line out of the robot's reach: IK fails part-way (exit 1), the frames so far are kept.
    let o = glide(&[
        "run",
        "diagrams/isoglide3_circle.ron",
        "-q",
        "--out",
        d,
        "--replace",
        "circle=Line(from: (0.5, 0.55, 0.35), to: (3, 0.5, 0.4), duration: 1)",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("cannot reach"), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.join("animation.csv")).unwrap();
    let t_last: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(t_last > 0.1 && t_last < 1.0, "{t_last}");
    assert!(dir.join("animation.html").exists());
    assert!(glide(&["animate", d]).status.success());
}
