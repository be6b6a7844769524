//! FMI import end to end: the test FMUs of `glide-fmi-testfmus` (C models compiled into FMI 2.0 and 3.0
//! binaries at test build time) in diagrams and through `glide fmu`, against analytic solutions and the same
//! models written as native Glide blocks. No network, no Python.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glide_fmi_testfmus::fmu;

fn glide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn tmp(tag: &str) -> PathBuf {
    let p = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-fmi-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).unwrap();
    p
}

/// A CSV as (header, rows).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = t.lines();
    let head = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// Runs a diagram text; returns the log CSV.
fn run_diagram(tag: &str, text: &str) -> (Output, PathBuf) {
    let dir = tmp(tag);
    let f = dir.join("d.ron");
    std::fs::write(&f, text).unwrap();
    let out = dir.join("out");
    let o = glide(&["run", &p(&f), "-q", "--out", &p(&out)]);
    (o, out.join("log.csv"))
}

#[test]
fn glide_fmu_info_lists_interfaces_variables_and_the_default_experiment() {
    for v in [2, 3] {
        let o = glide(&["fmu", "info", &p(&fmu("linear", v))]);
        assert!(o.status.success(), "{}", text(&o));
        let t = text(&o);
        for want in [
            "Model name      linear",
            "Co-Simulation (linear), Model Exchange (linear)",
            "start 0, stop 3, tolerance -, step 0.01",
            "fail_at",
        ] {
            assert!(t.contains(want), "FMI {v}: `{want}` missing in\n{t}");
        }
        let plat = if v == 2 { "linux64" } else { "x86_64-linux" };
        assert!(t.contains(&format!("Platforms       {plat}")), "{t}");
        // Variables with causality, variability, type, start.
        let ty = if v == 2 { "Real" } else { "Float64" };
        assert!(
            t.lines().any(|l| l.split_whitespace().collect::<Vec<_>>()
                == ["T", "parameter", "fixed", ty, "0.5"]),
            "{t}"
        );
    }
}

#[test]
fn a_first_order_fmu_matches_its_step_response_in_both_interfaces_and_both_versions() {
    // T y' = k u - y, y(0) = 0, u = 1: y = k (1 - e^(-t/T)). With k = 2, T = 0.25 set from the CLI.
    let dir = tmp("linear");
    for v in [2, 3] {
        for iface in ["cs", "me"] {
            let out = dir.join(format!("lin-{v}-{iface}.csv"));
            let o = glide(&[
                "fmu",
                "simulate",
                &p(&fmu("linear", v)),
                "--interface",
                iface,
                "--set",
                "k=2",
                "--set",
                "T=0.25",
                "--out",
                &p(&out),
            ]);
            assert!(o.status.success(), "{}", text(&o));
            let (head, rows) = csv(&out);
            assert_eq!(head, ["time", "y"]);
            // DefaultExperiment: 0..3 s every 0.01 s.
            assert_eq!(rows.len(), 301);
            for r in &rows {
                let want = 2.0 * (1.0 - (-r[0] / 0.25).exp());
                assert!(
                    (r[1] - want).abs() < 1e-7,
                    "FMI {v} {iface}: t = {}: {} vs {want}",
                    r[0],
                    r[1]
                );
            }
        }
    }
}

#[test]
fn van_der_pol_fmus_agree_with_the_same_model_in_native_blocks() {
    let native = r#"Diagram(name: "vdp", stop_time: 20.0, solver: (method: "ode45", rel_tol: 1e-10, abs_tol: 1e-12),
        output: (interval: 0.01),
        blocks: { "x0": Integrator(initial: 2.0), "x1": Integrator(initial: 0.0), "mux": Mux(inputs: 2),
                  "f": Fcn(expr: "(1 - u[0]^2)*u[1] - u[0]") },
        connections: [("x1", ["x0", "mux.in2"]), ("x0", "mux.in1"), ("mux", "f"), ("f", "x1")],
        log: ["x0.y", "x1.y"])"#;
    let (o, log) = run_diagram("vdp-native", native);
    assert!(o.status.success(), "{}", text(&o));
    let (_, want) = csv(&log);
    for v in [2, 3] {
        // Model exchange in a diagram, on the same solver and tolerances: the same trajectory.
        let d = format!(
            r#"Diagram(name: "vdp", stop_time: 20.0, solver: (method: "ode45", rel_tol: 1e-10, abs_tol: 1e-12),
            output: (interval: 0.01),
            blocks: {{ "vdp": Fmu(path: {:?}, interface: "ModelExchange") }},
            connections: [], log: ["vdp.x0", "vdp.x1"])"#,
            p(&fmu("vanderpol", v))
        );
        let (o, log) = run_diagram(&format!("vdp-me{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let (_, got) = csv(&log);
        assert_eq!(got.len(), want.len());
        let worst = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a[1] - b[1]).abs().max((a[2] - b[2]).abs()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-7, "FMI {v} ME differs from native by {worst}");
        // Co-simulation (the FMU's own RK4 at 1 ms substeps): close to the reference.
        let out = tmp(&format!("vdp-cs{v}")).join("cs.csv");
        let o = glide(&[
            "fmu",
            "simulate",
            &p(&fmu("vanderpol", v)),
            "--out",
            &p(&out),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let (head, got) = csv(&out);
        assert_eq!(head, ["time", "x0", "x1"]);
        let worst = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a[1] - b[1]).abs().max((a[2] - b[2]).abs()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "FMI {v} CS differs from native by {worst}");
    }
}

#[test]
fn a_bouncing_ball_fmu_bounces_at_the_analytic_times_through_state_events() {
    // h0 = 1, g = 9.81, e = 0.7: impacts at t1 = sqrt(2 h0 / g), t(k+1) = t(k) + 2 e^k sqrt(2 h0 / g).
    let g: f64 = 9.81;
    let t1 = (2.0 / g).sqrt();
    let impacts: Vec<f64> = (0..4)
        .scan(0.0, |t, k| {
            *t += if k == 0 {
                t1
            } else {
                2.0 * 0.7f64.powi(k) * t1
            };
            Some(*t)
        })
        .collect();
    for v in [2, 3] {
        let d = format!(
            r#"Diagram(name: "ball", stop_time: 2.0, solver: (method: "ode45", rel_tol: 1e-9, abs_tol: 1e-11),
            output: (interval: 0.001),
            blocks: {{ "ball": Fmu(path: {:?}, interface: "ModelExchange") }},
            connections: [], log: ["ball.h", "ball.v", "ball.contact"])"#,
            p(&fmu("bouncingball", v))
        );
        let (o, log) = run_diagram(&format!("ball{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let (_, rows) = csv(&log);
        // The ball never goes through the floor, and the boolean output turns on at the first impact.
        assert!(rows.iter().all(|r| r[1] > -1e-6), "below the floor");
        let first_contact = rows.iter().find(|r| r[3] == 1.0).unwrap()[0];
        assert!(
            (first_contact - impacts[0]).abs() <= 1.5e-3,
            "{first_contact} vs {}",
            impacts[0]
        );
        // Upward velocity after each impact: minima of h sit at the analytic impact times.
        for &ti in &impacts[..3] {
            let k = rows.iter().position(|r| r[0] >= ti).unwrap();
            let near = &rows[k.saturating_sub(3)..(k + 3).min(rows.len())];
            let hmin = near.iter().map(|r| r[1]).fold(f64::INFINITY, f64::min);
            assert!(
                hmin < 0.02,
                "no impact near t = {ti} (FMI {v}): min h {hmin}"
            );
            let after = rows.iter().find(|r| r[0] > ti + 0.002).unwrap();
            assert!(after[2] > 0.0, "not rising after t = {ti}");
        }
        // The rebound speed is e times the impact speed: v(t1+) = 0.7 g t1.
        let after = rows.iter().find(|r| r[0] > impacts[0] + 1e-9).unwrap();
        let want = 0.7 * g * t1 - g * (after[0] - impacts[0]);
        assert!((after[2] - want).abs() < 1e-6, "{} vs {want}", after[2]);
        // Each impact is one event: the height, located a hair below zero, rising again at once is not
        // a second one (the indicator's baseline is taken just after the event, as CVODE's).
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(log.with_file_name("summary.json")).unwrap(),
        )
        .unwrap();
        let n = impacts.iter().filter(|&&t| t <= 2.0).count() as u64;
        assert_eq!(summary["zero_crossings"].as_u64(), Some(n), "FMI {v}");
    }
}

#[test]
fn a_stair_fmu_steps_at_its_time_events_and_converts_its_integer_output() {
    for v in [2, 3] {
        for iface in ["me", "cs"] {
            let out = tmp(&format!("stair{v}{iface}")).join("s.csv");
            let o = glide(&[
                "fmu",
                "simulate",
                &p(&fmu("stair", v)),
                "--interface",
                iface,
                "--out",
                &p(&out),
            ]);
            assert!(o.status.success(), "{}", text(&o));
            let (head, rows) = csv(&out);
            assert_eq!(head, ["time", "y", "count"]);
            assert_eq!(rows.len(), 51); // 0..10 s every 0.2 s
            for r in &rows {
                // y = floor(t) (steps at integers, taken at the event); count (Integer) equals it.
                let want = (r[0] + 1e-9).floor();
                assert_eq!(r[1], want, "FMI {v} {iface} at t = {}", r[0]);
                assert_eq!(r[2], want);
            }
        }
    }
}

#[test]
fn feedthrough_comes_from_the_model_structure_so_only_real_algebraic_loops_are_reported() {
    for v in [2, 3] {
        let path = p(&fmu("feedthrough", v));
        // y = k u depends on u: feeding y back to u is an algebraic loop, reported with the block.
        let d = format!(
            r#"Diagram(name: "loop", stop_time: 1.0, blocks: {{ "ft": Fmu(path: {path:?}), "g": Gain(k: 0.5) }},
            connections: [("ft.y", "g"), ("g", "ft.u")])"#
        );
        let (o, _) = run_diagram(&format!("loop{v}"), &d);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        let t = text(&o);
        assert!(t.contains("algebraic loop") && t.contains("ft"), "{t}");
        // z = c depends on nothing: feeding z back is not a loop. y = k u = 2 · 3 = 6.
        let d = format!(
            r#"Diagram(name: "noloop", stop_time: 1.0, solver: (method: "rk4", step: 0.1),
            blocks: {{ "ft": Fmu(path: {path:?}, interface: "ModelExchange") }},
            connections: [("ft.z", "ft.u")], log: ["ft.y", "ft.z"])"#
        );
        let (o, log) = run_diagram(&format!("noloop{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let (_, rows) = csv(&log);
        assert!(rows.iter().all(|r| r[1] == 6.0 && r[2] == 3.0), "{rows:?}");
        if v == 3 {
            // A Float32 output (FMI 3): y in single precision, through fmi3GetFloat32.
            let out = tmp("f32").join("f.csv");
            let o = glide(&[
                "fmu",
                "simulate",
                &path,
                "--set",
                "u=1.1",
                "--out",
                &p(&out),
            ]);
            assert!(o.status.success(), "{}", text(&o));
            let (head, rows) = csv(&out);
            assert_eq!(head, ["time", "y", "z", "y32"]);
            assert!(
                rows.iter().all(|r| r[1] == 2.2 && r[3] == (2.2f32) as f64),
                "{rows:?}"
            );
        }
    }
}

#[test]
fn two_fmus_and_a_native_pid_equal_the_same_loop_in_native_blocks() {
    // A PID (native) drives the first-order FMU (ME, k = 1, T = 0.5); the feedthrough FMU (k = 2) scales the
    // measurement back. The same loop with FirstOrderLag and Gain gives the same signals.
    for v in [2, 3] {
        let d = format!(
            r#"Diagram(name: "mixed", stop_time: 8.0, solver: (method: "ode45", rel_tol: 1e-10, abs_tol: 1e-12),
            output: (interval: 0.01),
            blocks: {{ "r": Step(time: 0.1, after: 1.0), "e": Sum(signs: "+-"), "pid": PID(p: 2.0, i: 1.0, d: 0.0),
                      "plant": Fmu(path: {:?}, interface: "ModelExchange"),
                      "sensor": Fmu(path: {:?}, interface: "ModelExchange", parameters: {{"k": 0.5}}) }},
            connections: [("r", "e.in1"), ("sensor.y", "e.in2"), ("e", "pid"), ("pid", "plant.u"),
                          ("plant.y", "sensor.u")],
            log: ["plant.y", "sensor.y", "pid.u"])"#,
            p(&fmu("linear", v)),
            p(&fmu("feedthrough", v))
        );
        let (o, log) = run_diagram(&format!("mixed{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let (_, got) = csv(&log);
        let native = r#"Diagram(name: "mixed", stop_time: 8.0, solver: (method: "ode45", rel_tol: 1e-10, abs_tol: 1e-12),
            output: (interval: 0.01),
            blocks: { "r": Step(time: 0.1, after: 1.0), "e": Sum(signs: "+-"), "pid": PID(p: 2.0, i: 1.0, d: 0.0),
                      "plant": FirstOrderLag(gain: 1.0, tau: 0.5), "sensor": Gain(k: 0.5) },
            connections: [("r", "e.in1"), ("sensor", "e.in2"), ("e", "pid"), ("pid", "plant"), ("plant", "sensor")],
            log: ["plant.y", "sensor.y", "pid.u"])"#;
        let (o, log) = run_diagram(&format!("mixed-native{v}"), native);
        assert!(o.status.success(), "{}", text(&o));
        let (_, want) = csv(&log);
        assert_eq!(got.len(), want.len());
        let worst = got
            .iter()
            .zip(&want)
            .flat_map(|(a, b)| (1..4).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-8, "FMI {v}: differs from native by {worst}");
        // The measurement approaches the reference (the PI's slow integral mode: 0.94 at 8 s).
        let last = got.last().unwrap()[2];
        assert!(last > 0.9 && last < 1.0, "sensor {last}");
    }
}

#[test]
fn an_fmu_allowed_once_per_process_still_runs_twice_in_one_diagram() {
    // vanderpol sets canBeInstantiatedOnlyOncePerProcess and its binary refuses a second instance: Glide
    // loads a copy of the library per instance.
    for v in [2, 3] {
        let path = p(&fmu("vanderpol", v));
        let d = format!(
            r#"Diagram(name: "twice", stop_time: 2.0, solver: (method: "ode45", rel_tol: 1e-9, abs_tol: 1e-11),
            blocks: {{ "a": Fmu(path: {path:?}, interface: "ModelExchange"),
                      "b": Fmu(path: {path:?}, interface: "ModelExchange", parameters: {{"mu": 2.0}}),
                      "c": Fmu(path: {path:?}, interface: "CoSimulation") }},
            connections: [], log: ["a.x0", "b.x0", "c.x0"])"#
        );
        let (o, log) = run_diagram(&format!("twice{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let (_, rows) = csv(&log);
        let last = rows.last().unwrap();
        // Different mu, different trajectories; CS follows ME.
        assert!((last[1] - last[2]).abs() > 1e-3);
        assert!((last[1] - last[3]).abs() < 1e-6);
    }
}

#[test]
fn errors_name_the_fmu_and_the_function_and_a_failed_run_keeps_its_results() {
    for v in [2, 3] {
        // The FMU returns Error from t = 1 s on (its fail_at parameter).
        // Model exchange: the first call at t >= 1 to return Error is an output or derivative evaluation.
        for (iface, func) in [
            ("me", if v == 2 { "fmi2Get" } else { "fmi3Get" }),
            ("cs", if v == 2 { "fmi2DoStep" } else { "fmi3DoStep" }),
        ] {
            let out = tmp(&format!("fail{v}{iface}")).join("f.csv");
            let o = glide(&[
                "fmu",
                "simulate",
                &p(&fmu("linear", v)),
                "--interface",
                iface,
                "--set",
                "fail_at=1",
                "--out",
                &p(&out),
            ]);
            assert_eq!(o.status.code(), Some(1), "{}", text(&o));
            let t = text(&o);
            assert!(
                t.contains("FMU `linear`") && t.contains(func) && t.contains("returned Error"),
                "{t}"
            );
            assert!(
                t.contains("failing on purpose"),
                "the FMU's log message is missing: {t}"
            );
            // Results up to the failure are written.
            let (_, rows) = csv(&out);
            let t_last = rows.last().unwrap()[0];
            assert!(t_last > 0.9 && t_last < 1.05, "{t_last}");
        }
        // A missing symbol.
        let o = glide(&[
            "fmu",
            "simulate",
            &p(&fmu("linear-nodostep", v)),
            "--interface",
            "cs",
        ]);
        assert_eq!(o.status.code(), Some(2));
        let sym = if v == 2 { "fmi2DoStep" } else { "fmi3DoStep" };
        assert!(
            text(&o).contains(&format!("no symbol `{sym}`")),
            "{}",
            text(&o)
        );
        // ... while model exchange of the same library works.
        let out = tmp(&format!("nodostep{v}")).join("me.csv");
        assert!(
            glide(&[
                "fmu",
                "simulate",
                &p(&fmu("linear-nodostep", v)),
                "--interface",
                "me",
                "--out",
                &p(&out)
            ])
            .status
            .success()
        );
        // No binary for this platform: the platforms the FMU has are listed.
        let o = glide(&["fmu", "simulate", &p(&fmu("linear-win64only", v))]);
        assert_eq!(o.status.code(), Some(2));
        let plat = if v == 2 { "win64" } else { "x86_64-windows" };
        assert!(
            text(&o).contains(&format!("the FMU has binaries for: {plat}")),
            "{}",
            text(&o)
        );
    }
    // A malformed model description, an archive that is no FMU, an unknown parameter.
    let dir = tmp("bad");
    let bad = dir.join("bad.fmu");
    let entries = glide_fmi::zipfile::read_file(&fmu("linear", 2)).unwrap();
    let mut broken = entries.clone();
    broken[0].data =
        b"<fmiModelDescription fmiVersion=\"2.0\"><oops></fmiModelDescription>".to_vec();
    std::fs::write(&bad, glide_fmi::zipfile::write(&broken)).unwrap();
    let o = glide(&["fmu", "info", &p(&bad)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("modelDescription.xml: malformed XML"),
        "{}",
        text(&o)
    );
    let mut v1 = entries.clone();
    v1[0].data = String::from_utf8_lossy(&v1[0].data)
        .replace("fmiVersion=\"2.0\"", "fmiVersion=\"1.0\"")
        .into_bytes();
    std::fs::write(&bad, glide_fmi::zipfile::write(&v1)).unwrap();
    assert!(
        text(&glide(&["fmu", "info", &p(&bad)])).contains("fmiVersion \"1.0\" is not supported")
    );
    std::fs::write(&bad, b"just text").unwrap();
    assert!(text(&glide(&["fmu", "info", &p(&bad)])).contains("not a readable ZIP archive"));
    let o = glide(&["fmu", "simulate", &p(&fmu("linear", 3)), "--set", "gain=2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("no variable `gain`") && text(&o).contains("fail_at"),
        "{}",
        text(&o)
    );
    // In a diagram, the error points at the block's parameter in the file.
    let d = format!(
        "Diagram(\n  blocks: {{\n    \"m\": Fmu(path: {:?}, parameters: {{\"gain\": 2.0}}),\n  }},\n  connections: [],\n)\n",
        p(&fmu("linear", 2))
    );
    let (o, _) = run_diagram("badparam", &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("d.ron:3:") && text(&o).contains("no variable `gain`"),
        "{}",
        text(&o)
    );
}

#[test]
fn the_unpacked_fmu_is_removed_when_the_block_is_dropped_and_parallel_runs_have_their_own_instances()
 {
    // The unpack directories of this process (tests run in parallel: compare before and after).
    let ours = || {
        std::fs::read_dir(std::env::temp_dir())
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with(&format!("glide-fmu-{}-", std::process::id())))
            })
            .collect::<std::collections::BTreeSet<_>>()
    };
    let before = ours();
    let b = glide_fmi::FmuBlock::open(
        &fmu("linear", 3),
        Some(glide_fmi::Kind::CoSimulation),
        &[],
        Some(0.01),
    )
    .unwrap();
    // Its own directory: new, private (mode 0700), holding the model description.
    let dir: Vec<_> = ours()
        .difference(&before)
        .filter(|d| {
            std::fs::read_to_string(d.join("modelDescription.xml"))
                .is_ok_and(|t| t.contains("modelIdentifier=\"linear\""))
        })
        .cloned()
        .collect();
    #[cfg(unix)]
    for d in &dir {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(d).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700, "{}", d.display());
    }
    assert!(!dir.is_empty());
    let mut bld = glide_core::DiagramBuilder::new();
    bld.add("m", Box::new(b));
    bld.add(
        "u",
        Box::new(glide::blocks::sources::Constant {
            value: vec![1.0],
            sample_time: glide_core::SampleTime::Constant,
        }),
    );
    bld.connect_str("u", "m.u").unwrap();
    bld.log(glide_core::Endpoint::parse("m.y").unwrap());
    let model = bld.compile().unwrap();
    let opts = glide_core::SimOptions {
        start_time: 0.0,
        stop_time: 1.0,
        solver: glide_core::SolverOptions {
            method: glide_core::Method::Rk4,
            step: Some(0.01),
            ..Default::default()
        },
        output_interval: Some(0.01),
    };
    // Two contexts on two threads, with different k: each run has its own instance.
    let r = std::thread::scope(|s| {
        let hs: Vec<_> = [1.0, 3.0]
            .into_iter()
            .map(|k| {
                let model = &model;
                let opts = &opts;
                s.spawn(move || {
                    let mut cx = glide_core::Context::new(model);
                    cx.set_param(model, "m.k", &[k]).unwrap();
                    let o = glide_core::simulate(model, &mut cx, opts, &mut ());
                    assert!(o.error.is_none(), "{:?}", o.error);
                    cx.recording().last("m.y[0]").unwrap()
                })
            })
            .collect();
        hs.into_iter()
            .map(|h| h.join().unwrap())
            .collect::<Vec<f64>>()
    });
    let want = |k: f64| k * (1.0 - (-1.0f64 / 0.5).exp());
    assert!(
        (r[0] - want(1.0)).abs() < 1e-9 && (r[1] - want(3.0)).abs() < 1e-9,
        "{r:?}"
    );
    drop(model);
    for d in dir {
        assert!(!d.exists(), "{} was not removed", d.display());
    }
}

#[test]
fn a_step_event_from_completed_integrator_step_reinitialises_the_state() {
    // The linear FMU asks for event mode at the first accepted step at or after t = 1 (its step_event_at);
    // the event resets x to 0. Afterwards y = 1 − e^(−(t − t_e)/T) again, with t_e within one step of 1.
    for v in [2, 3] {
        let d = format!(
            r#"Diagram(name: "stepev", stop_time: 2.0, solver: (method: "ode45", rel_tol: 1e-10, abs_tol: 1e-12, max_step: 0.01),
            output: (interval: 0.01),
            blocks: {{ "u": Constant(value: 1.0),
                      "m": Fmu(path: {:?}, interface: "ModelExchange", parameters: {{"step_event_at": 1.0}}) }},
            connections: [("u", "m.u")], log: ["m.y"])"#,
            p(&fmu("linear", v))
        );
        let (o, log) = run_diagram(&format!("stepev{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let (_, rows) = csv(&log);
        let at = |t: f64| rows.iter().find(|r| (r[0] - t).abs() < 1e-9).unwrap()[1];
        // Before: the plain step response.
        assert!((at(0.99) - (1.0 - (-0.99f64 / 0.5).exp())).abs() < 1e-8);
        // After: reset at t_e in [1, 1.01].
        let y = at(1.5);
        let te = 1.5 + 0.5 * (1.0 - y).ln();
        assert!((1.0 - 1e-9..=1.01 + 1e-9).contains(&te), "reset at {te}");
        let y2 = at(2.0);
        assert!(
            (y2 - (1.0 - (-(2.0 - te) / 0.5).exp())).abs() < 1e-7,
            "{y2}"
        );
    }
}

/// A stiff FMU under an implicit solver: the Van der Pol FMU (model exchange) with mu = 1000 under ode15s
/// (its Jacobian formed from the FMU's derivatives) oscillates with the period of the large-mu asymptotics,
/// (3 − 2 ln 2) mu + 3 a mu^(−1/3) = 1614.41 s with a = 2.338... the first zero of Ai(−z) (Grasman,
/// "Asymptotic Methods for Relaxation Oscillations", 1987), within 0.1 %, in a few thousand steps;
/// ode45 is still crawling at its stability limit after its first 20 s.
#[test]
fn a_stiff_fmu_runs_under_ode15s() {
    for v in [2, 3] {
        let d = format!(
            r#"Diagram(name: "stiff", stop_time: 3500.0, solver: (method: "ode15s", rel_tol: 1e-6, abs_tol: 1e-8),
            output: (interval: 0.05),
            blocks: {{ "vdp": Fmu(path: {:?}, interface: "ModelExchange", parameters: {{"mu": 1000.0}}) }},
            connections: [], log: ["vdp.x0"])"#,
            p(&fmu("vanderpol", v))
        );
        let (o, log) = run_diagram(&format!("stiff{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(log.with_file_name("summary.json")).unwrap(),
        )
        .unwrap();
        let steps = summary["steps"].as_u64().unwrap();
        assert!(steps < 20_000, "{steps} steps");
        assert!(summary["jacobians"].as_u64().unwrap() > 0);
        let (_, rows) = csv(&log);
        let down: Vec<f64> = rows
            .windows(2)
            .filter(|w| w[0][1] > 0.0 && w[1][1] <= 0.0)
            .map(|w| w[0][0] + (w[1][0] - w[0][0]) * w[0][1] / (w[0][1] - w[1][1]))
            .collect();
        assert!(down.len() >= 2, "{down:?}");
        let want = (3.0 - 2.0 * 2f64.ln()) * 1e3 + 3.0 * 2.338_107_410_5 * 1e3f64.powf(-1.0 / 3.0);
        let period = down[1] - down[0];
        assert!(
            (period / want - 1.0).abs() < 1e-3,
            "FMI {v}: period {period}, asymptotic {want}"
        );
        // ode45 over the first 20 s alone takes more steps than ode15s over 3 500 s.
        let d = d
            .replace("\"ode15s\"", "\"ode45\"")
            .replace("stop_time: 3500.0", "stop_time: 20.0");
        let (o, log) = run_diagram(&format!("stiff45-{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let explicit: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(log.with_file_name("summary.json")).unwrap(),
        )
        .unwrap();
        assert!(explicit["steps"].as_u64().unwrap() > steps, "{explicit}");
    }
}

/// An FMU that asks to terminate (`terminate_at: 1`: FMI 3's `terminateSimulation` from `fmi3DoStep` and
/// `fmi3CompletedIntegratorStep`, FMI 2's discarded `fmi2DoStep` with `fmi2Terminated`, and FMI 2's
/// `fmi2CompletedIntegratorStep`) ends the run there successfully, as FMPy does: exit 0, status
/// `terminated` in summary.json naming the FMU, and the rows up to the request kept.
#[test]
fn an_fmu_that_asks_to_terminate_ends_the_run_successfully() {
    for v in [2, 3] {
        for interface in ["CoSimulation", "ModelExchange"] {
            let d = format!(
                r#"Diagram(stop_time: 3.0, output: (interval: 0.01),
                blocks: {{ "u": Constant(value: 1.0),
                          "plant": Fmu(path: {:?}, interface: "{interface}", step: 0.01, parameters: {{"terminate_at": 1.0}}),
                          "scope": Scope() }},
                connections: [("u", "plant.u"), ("plant.y", "scope")])"#,
                p(&fmu("linear", v))
            );
            let dir = tmp(&format!("term{v}{interface}"));
            std::fs::write(dir.join("d.ron"), d).unwrap();
            let out = dir.join("out");
            let o = glide(&["run", "-q", &p(&dir.join("d.ron")), "--out", &p(&out)]);
            assert!(o.status.success(), "FMI {v} {interface}: {}", text(&o));
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            assert_eq!(
                summary["status"], "terminated",
                "FMI {v} {interface}: {summary}"
            );
            let why = summary["stopped"].as_str().unwrap();
            assert!(why.contains("asked to terminate the simulation"), "{why}");
            let (_, rows) = csv(&out.join("scope.csv"));
            let last = rows.last().unwrap()[0];
            // Co-simulation: the step that reaches t = 1 is the one refused, so the rows end at the
            // communication point before it; model exchange: at the first accepted step ending at or
            // after t = 1, at most a maximum step (3 s / 50) later.
            let latest = if interface == "CoSimulation" {
                1.0
            } else {
                1.06
            };
            assert!(
                (0.98..=latest).contains(&last),
                "FMI {v} {interface}: last row at {last}"
            );
            // Up to there, the first-order response x = 1 − e^(−t/0.5).
            let y = rows.last().unwrap()[1];
            assert!(
                (y - (1.0 - (-last / 0.5).exp())).abs() < 1e-3,
                "y({last}) = {y}"
            );
        }
    }
}

/// What the importer writes, counted by the `probe` FMU itself: nothing it is not asked to (no parameter at
/// its start value, no input still at its start value: FMPy writes neither), one parameter write for one
/// `--set`, and no call that repeats the time, states or input values the FMU already holds; with a
/// varying input in a diagram, one write per new value and still no repeats. The FMU is told the stop time
/// and, in co-simulation, a tolerance. The response is unchanged: y = k (1 − e^(−t/0.5)) at t = 3.
#[test]
fn an_fmu_is_written_only_what_it_is_asked_and_never_the_same_twice() {
    let last = |path: &Path| {
        let (head, rows) = csv(path);
        let r = rows.last().unwrap().clone();
        (head, r)
    };
    for v in [2, 3] {
        for interface in ["cs", "me"] {
            let dir = tmp(&format!("probe{v}{interface}"));
            let out = dir.join("p.csv");
            let probe = p(&fmu("probe", v));
            let o = glide(&[
                "fmu",
                "simulate",
                &probe,
                "--interface",
                interface,
                "--out",
                &p(&out),
            ]);
            assert!(o.status.success(), "{}", text(&o));
            let (head, r) = last(&out);
            assert_eq!(
                head,
                [
                    "time",
                    "y",
                    "param_writes",
                    "input_writes",
                    "repeats",
                    "stop_time",
                    "tolerance"
                ]
            );
            // The stop time is given; a co-simulation FMU also gets its DefaultExperiment's tolerance,
            // 1e-5 (−1: none given), as FMPy passes them.
            let tol = if interface == "cs" { 1e-5 } else { -1.0 };
            assert_eq!(
                &r[2..],
                &[0.0, 0.0, 0.0, 3.0, tol],
                "FMI {v} {interface}: {r:?}"
            );
            assert!(
                (r[1] - (1.0 - (-3.0f64 / 0.5).exp())).abs() < 1e-6,
                "y = {}",
                r[1]
            );
            let o = glide(&[
                "fmu",
                "simulate",
                &probe,
                "--interface",
                interface,
                "--set",
                "k=2",
                "--tolerance",
                "1e-7",
                "--out",
                &p(&out),
            ]);
            assert!(o.status.success(), "{}", text(&o));
            let (_, r) = last(&out);
            let tol = if interface == "cs" { 1e-7 } else { -1.0 };
            assert_eq!(
                &r[2..],
                &[1.0, 0.0, 0.0, 3.0, tol],
                "FMI {v} {interface} --set: {r:?}"
            );
            assert!((r[1] - 2.0 * (1.0 - (-3.0f64 / 0.5).exp())).abs() < 1e-6);
        }
        // A varying input in a diagram: the clock held every 0.5 s, 0, 0.5, ..., 2.5 (the first differs
        // from the start value 1): six writes, none repeated. (The hold's value 3 at t = 3 is not read:
        // no output depends on u, and the run ends there.)
        let d = format!(
            r#"Diagram(stop_time: 3.0, solver: (method: "ode45", rel_tol: 1e-8, abs_tol: 1e-10), output: (interval: 0.01),
            blocks: {{ "c": Clock(), "u": ZeroOrderHold(sample_time: 0.5),
                      "p": Fmu(path: {:?}, interface: "ModelExchange") }},
            connections: [("c", "u"), ("u", "p.u")],
            log: ["p.input_writes", "p.repeats", "p.y"])"#,
            p(&fmu("probe", v))
        );
        let (o, log) = run_diagram(&format!("probe-d{v}"), &d);
        assert!(o.status.success(), "{}", text(&o));
        let (_, r) = last(&log);
        assert_eq!(&r[1..3], &[6.0, 0.0], "FMI {v} diagram: {r:?}");
    }
}

/// Options `glide fmu simulate` cannot run with are bad input, exit 2, with nothing written: a zero
/// tolerance, a step that would log an absurd number of rows, a stop time before the start, a
/// non-numeric `--set`, a fraction for an integer variable.
#[test]
fn invalid_fmu_simulate_options_exit_2_and_write_nothing() {
    let dir = tmp("badopts");
    let out = dir.join("x.csv");
    let probe = p(&fmu("probe", 2));
    for args in [
        vec!["--tolerance", "0"],
        vec!["--step", "1e-300"],
        vec!["--stop-time=-1"],
        vec!["--set", "k=abc"],
        vec!["--set", "mode=2.5"],
    ] {
        let mut a = vec!["fmu", "simulate", probe.as_str(), "--out"];
        let o = p(&out);
        a.push(&o);
        a.extend(args.iter().copied());
        let r = glide(&a);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", text(&r));
        assert!(!out.exists(), "{args:?}: wrote {}", out.display());
    }
}

/// A discrete input of a model-exchange FMU (the probe's integer `mode`, which it accepts only in event
/// mode or initialisation, as strict FMUs do) is handed over in an event, never in continuous-time mode:
/// `mode` steps from 1 to 2 at t = 1, so T x' = mode u − x gives x = 1 − e^(−t/0.5) before and
/// x = 2 − (2 − x(1)) e^(−(t−1)/0.5) after. In co-simulation it is set before each step.
#[test]
fn a_discrete_input_of_a_model_exchange_fmu_is_set_in_event_mode() {
    let exact = |t: f64| {
        let x1 = 1.0 - (-1.0f64 / 0.5).exp();
        if t < 1.0 {
            1.0 - (-t / 0.5).exp()
        } else {
            2.0 - (2.0 - x1) * (-(t - 1.0) / 0.5).exp()
        }
    };
    for v in [2, 3] {
        for interface in ["ModelExchange", "CoSimulation"] {
            let d = format!(
                r#"Diagram(stop_time: 3.0, solver: (method: "ode45", rel_tol: 1e-9, abs_tol: 1e-12), output: (interval: 0.01),
                blocks: {{ "u": Constant(value: 1.0), "mode": Step(time: 1.0, before: 1.0, after: 2.0),
                          "p": Fmu(path: {:?}, interface: "{interface}", step: 0.01) }},
                connections: [("u", "p.u"), ("mode", "p.mode")],
                log: ["p.y"])"#,
                p(&fmu("probe", v))
            );
            let (o, log) = run_diagram(&format!("mode{v}{interface}"), &d);
            assert!(o.status.success(), "FMI {v} {interface}: {}", text(&o));
            let (_, rows) = csv(&log);
            let worst = rows
                .iter()
                .filter(|r| (r[0] - 1.0).abs() > 1e-9)
                .map(|r| (r[1] - exact(r[0])).abs())
                .fold(0.0, f64::max);
            // Co-simulation: the FMU's own fixed-step integrator (1 ms RK4 steps).
            let tol = if interface == "ModelExchange" {
                1e-6
            } else {
                1e-9
            };
            assert!(worst < tol, "FMI {v} {interface}: largest error {worst}");
        }
    }
}

/// An FMU input with a start value may be left unconnected: it keeps its start value (u = 1, so the
/// linear FMU's y = 1 − e^(−t/0.5)) and is never written; an input without one must still be connected.
#[test]
fn an_unconnected_fmu_input_keeps_its_start_value() {
    for v in [2, 3] {
        let d = format!(
            r#"Diagram(stop_time: 2.0, solver: (method: "ode45", rel_tol: 1e-9, abs_tol: 1e-12), output: (interval: 0.5),
            blocks: {{ "p": Fmu(path: {:?}, interface: "ModelExchange") }},
            connections: [],
            log: ["p.y", "p.input_writes"])"#,
            p(&fmu("probe", v))
        );
        let (o, log) = run_diagram(&format!("unconnected{v}"), &d);
        assert!(o.status.success(), "FMI {v}: {}", text(&o));
        let (_, rows) = csv(&log);
        for r in &rows {
            assert!(
                (r[1] - (1.0 - (-r[0] / 0.5).exp())).abs() < 1e-7,
                "t = {}: {}",
                r[0],
                r[1]
            );
            assert_eq!(r[2], 0.0, "no input written");
        }
    }
}

/// A co-simulation FMU is never stepped past the stop time it was given (the test FMUs refuse such a
/// step): with a stop time of 0.95 s and steps of 0.1 s, the last step is shortened and none is taken at
/// the stop time.
#[test]
fn a_co_simulation_fmu_is_never_stepped_past_the_stop_time() {
    for v in [2, 3] {
        let dir = tmp(&format!("paststop{v}"));
        let out = dir.join("x.csv");
        let o = glide(&[
            "fmu",
            "simulate",
            &p(&fmu("probe", v)),
            "--interface",
            "cs",
            "--stop-time",
            "0.95",
            "--step",
            "0.1",
            "--out",
            &p(&out),
        ]);
        assert!(o.status.success(), "FMI {v}: {}", text(&o));
        let (_, rows) = csv(&out);
        assert_eq!(rows.last().unwrap()[0], 0.9);
    }
}

/// Ctrl-C during `glide fmu simulate` ends the run at the next major step with the rows so far written,
/// exit 130, as `glide run` does (a Van der Pol FMU over 10⁷ s, minutes of work, interrupted after 1.5 s).
#[test]
fn ctrl_c_during_fmu_simulate_exits_130_with_the_rows_so_far() {
    let dir = tmp("ctrlc");
    let out = dir.join("vdp.csv");
    let mut child = Command::new(env!("CARGO_BIN_EXE_glide"))
        .args([
            "fmu",
            "simulate",
            &p(&fmu("vanderpol", 2)),
            "--interface",
            "me",
            "--stop-time",
            "1e7",
            "--step",
            "1000",
            "--out",
            &p(&out),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(
        Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    // The run stops at its next major step; give up (and fail) after 30 s.
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > std::time::Duration::from_secs(30) {
            let _ = child.kill();
            panic!("fmu simulate did not stop on SIGINT");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    assert!(text(&o).contains("interrupted at t = "), "{}", text(&o));
    let (_, rows) = csv(&out);
    assert!(!rows.is_empty());
    assert!(rows.last().unwrap()[0] < 1e7, "ran to the end");
}
