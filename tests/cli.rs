//! End-to-end tests of the `glide` binary: each error class with its message, position and exit code;
//! results written on success and on failure; `check`, `graph` and `blocks`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

static N: AtomicUsize = AtomicUsize::new(0);

fn glide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(args)
        .output()
        .expect("run glide")
}

fn tmpdir() -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "glide-cli-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes a diagram and returns its path.
fn diagram(text: &str) -> PathBuf {
    let p = tmpdir().join("d.ron");
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Runs `glide check` on `text` and asserts exit code 2 and that stderr names `d.ron:line:col` and every
/// fragment.
fn bad(text: &str, line_col: &str, fragments: &[&str]) -> String {
    let p = diagram(text);
    let o = glide(&["check", p.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains(&format!("d.ron:{line_col}")),
        "expected position {line_col} in:\n{e}"
    );
    for f in fragments {
        assert!(e.contains(f), "expected `{f}` in:\n{e}");
    }
    e
}

fn root(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn syntax_error_has_line_and_column() {
    bad(
        "Diagram(\n  stop_time: 1.0\n  blocks: {},\n)\n",
        "3:3",
        &["RON syntax error"],
    );
}

#[test]
fn unknown_block_type_lists_known_types_and_the_nearest() {
    bad(
        "Diagram(blocks: {\n  \"g\": Gian(k: 2.0),\n})\n",
        "2:8",
        &[
            "unknown block type `Gian`",
            "did you mean `Gain`?",
            "known types:",
            "Integrator",
            "block `g`",
        ],
    );
}

#[test]
fn wrong_parameter_type_points_at_the_value() {
    bad(
        "Diagram(blocks: {\n  \"c\": Constant(value: \"two\"),\n})\n",
        "2:24",
        &["parameter `value`", "expected a number", "block `c`"],
    );
}

#[test]
fn unknown_parameter_lists_the_parameters() {
    bad(
        "Diagram(blocks: {\n  \"c\": Constant(valu: 2.0),\n})\n",
        "2:17",
        &["Constant has no parameter `valu`", "value, sample_time"],
    );
}

#[test]
fn invalid_parameter_value_is_rejected_at_load() {
    bad(
        "Diagram(blocks: {\n  \"s\": Sum(signs: \"+*\"),\n})\n",
        "2:19",
        &["may contain only `+`, `-`"],
    );
}

#[test]
fn width_mismatch_names_the_block_and_widths() {
    bad(
        "Diagram(blocks: {\n  \"a\": Constant(value: [1, 2]),\n  \"b\": Constant(value: [1, 2, 3]),\n  \"s\": Sum(),\n  \"o\": Scope(),\n},\nconnections: [(\"a\", \"s.in1\"), (\"b\", \"s.in2\"), (\"s\", \"o\")])\n",
        "4:8",
        &[
            "block `s`",
            "input in1 has 2 elements but the signal has width 3",
        ],
    );
}

#[test]
fn unconnected_input_is_named() {
    bad(
        "Diagram(blocks: {\n  \"g\": Gain(k: 2.0),\n})\n",
        "2:8",
        &["input `g.u` is not connected"],
    );
}

#[test]
fn duplicate_block_name_is_an_error() {
    bad(
        "Diagram(blocks: {\n  \"c\": Constant(),\n  \"c\": Constant(),\n})\n",
        "3:3",
        &["duplicate block name `c`"],
    );
}

#[test]
fn bad_connection_lists_the_ports() {
    bad(
        "Diagram(blocks: {\n  \"c\": Constant(),\n  \"g\": Gain(),\n},\nconnections: [\n  (\"c\", \"g.v\"),\n])\n",
        "6:3",
        &["no input port `v`", "inputs of `g`: u"],
    );
    bad(
        "Diagram(blocks: {\n  \"c\": Constant(),\n  \"g\": Gain(),\n},\nconnections: [\n  (\"cc\", \"g\"),\n])\n",
        "6:3",
        &["names no block `cc`", "did you mean `c`?"],
    );
}

#[test]
fn algebraic_loop_names_every_block_in_it() {
    let e = bad(
        "Diagram(blocks: {\n  \"r\": Constant(),\n  \"s\": Sum(signs: \"+-\"),\n  \"g\": Gain(k: 2.0),\n  \"h\": Gain(k: 0.5),\n},\nconnections: [(\"r\", \"s.in1\"), (\"s\", \"g\"), (\"g\", \"h\"), (\"h\", \"s.in2\")])\n",
        "3:8",
        &[
            "algebraic loop through blocks s, g, h",
            "s.y -> g.u",
            "g.y -> h.u",
            "h.y -> s.in2",
        ],
    );
    // The connections on the loop are shown too.
    assert!(e.contains("connection involved"), "{e}");
}

#[test]
fn a_loop_through_an_integrator_is_not_algebraic() {
    let p = diagram(
        "Diagram(stop_time: 0.1, blocks: {\n  \"g\": Gain(k: -1.0),\n  \"x\": Integrator(initial: 1.0),\n},\nconnections: [(\"x\", \"g\"), (\"g\", \"x\")])\n",
    );
    let o = glide(&["check", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn unresolvable_sample_time_is_reported() {
    bad(
        "Diagram(blocks: {\n  \"s\": Sine(sample_time: -1),\n  \"o\": Scope(),\n},\nconnections: [(\"s\", \"o\")])\n",
        "2:8",
        &["cannot resolve the inherited sample time of block `s`"],
    );
}

#[test]
fn every_problem_is_reported_at_once() {
    let e = bad(
        "Diagram(blocks: {\n  \"a\": Gian(),\n  \"b\": Constant(value: \"x\"),\n  \"c\": Step(tim: 1),\n})\n",
        "2:8",
        &[
            "unknown block type `Gian`",
            "d.ron:3:24",
            "d.ron:4:13",
            "Step has no parameter `tim`",
            "3 problem(s)",
        ],
    );
    let _ = e;
}

#[test]
fn errors_inside_a_subsystem_name_the_include_chain() {
    let d = tmpdir();
    std::fs::write(d.join("inner.ron"), "Diagram(blocks: {\n  \"u\": Inport(),\n  \"y\": Outport(),\n  \"g\": Gain(k: Var(\"kk\")),\n}, connections: [(\"u\", \"g\"), (\"g\", \"y\")])\n").unwrap();
    std::fs::write(d.join("outer.ron"), "Diagram(blocks: {\n  \"c\": Constant(),\n  \"sub\": Subsystem(file: \"inner.ron\"),\n  \"o\": Scope(),\n}, connections: [(\"c\", \"sub.u\"), (\"sub.y\", \"o\")])\n").unwrap();
    let o = glide(&["check", d.join("outer.ron").to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("inner.ron:4:16"), "{e}");
    assert!(e.contains("no variable `kk`"), "{e}");
    // A port the subsystem does not have.
    std::fs::write(d.join("outer2.ron"), "Diagram(blocks: {\n  \"c\": Constant(),\n  \"sub\": Subsystem(file: \"inner.ron\", kk: 1.0),\n}, connections: [(\"c\", \"sub.w\")])\n").unwrap();
    let o = glide(&["check", d.join("outer2.ron").to_str().unwrap()]);
    let e = stderr(&o);
    assert!(
        e.contains("subsystem `sub` has no Inport `w`; its Inports: u"),
        "{e}"
    );
    // And one inside, named with its chain.
    std::fs::write(d.join("inner3.ron"), "Diagram(blocks: {\n  \"u\": Inport(),\n  \"g\": Gain(kay: 1),\n}, connections: [(\"u\", \"g\")])\n").unwrap();
    std::fs::write(d.join("outer3.ron"), "Diagram(blocks: {\n  \"c\": Constant(),\n  \"sub\": Subsystem(file: \"inner3.ron\"),\n}, connections: [(\"c\", \"sub.u\")])\n").unwrap();
    let o = glide(&["check", d.join("outer3.ron").to_str().unwrap()]);
    let e = stderr(&o);
    assert!(
        e.contains("block `sub/g`")
            && e.contains("in subsystem `sub` (")
            && e.contains("outer3.ron:3:10"),
        "{e}"
    );
}

#[test]
fn set_overrides_apply_with_the_same_validation() {
    let d = tmpdir();
    let f = root("diagrams/pi_first_order.ron");
    // With ki = 0 the loop is proportional: y(10) = kp*0.5/(1+kp*0.5) (1 - exp(-(1+kp*0.5) 9/2)), kp = 2.
    let o = glide(&[
        "run",
        &f,
        "--out",
        d.to_str().unwrap(),
        "--quiet",
        "--set",
        "ki.k=0",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("scope.csv")).unwrap();
    let last: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    let exact = 0.5 * (1.0 - (-2.0f64 * 9.0 / 2.0).exp());
    assert!((last - exact).abs() < 1e-9, "{last} vs {exact}");
    // A bad value, an unknown parameter and an unknown block are errors naming the override.
    let o = glide(&["check", &f, "--set", "kp.k=\"x\""]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--set:1:6") && stderr(&o).contains("expected a number"),
        "{}",
        stderr(&o)
    );
    let o = glide(&["check", &f, "--set", "kp.kk=1"]);
    assert!(
        stderr(&o).contains("Gain has no parameter `kk`"),
        "{}",
        stderr(&o)
    );
    let o = glide(&["check", &f, "--set", "nope.k=1"]);
    assert!(stderr(&o).contains("no block `nope`"), "{}", stderr(&o));
}

#[test]
fn run_writes_csv_per_scope_and_a_summary() {
    let d = tmpdir();
    let o = glide(&[
        "run",
        &root("diagrams/pi_first_order.ron"),
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = stdout(&o);
    for f in [
        "with rk4",
        "steps 10000 (rejected 0)",
        "real-time factor",
        "scope.csv",
    ] {
        assert!(s.contains(f), "`{f}` in {s}");
    }
    let csv = std::fs::read_to_string(d.join("scope.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), "time,ref.y[0],plant.y[0]");
    assert_eq!(
        csv.lines().count(),
        1 + 1001,
        "header and a row every 10 ms over 10 s"
    );
    let log = std::fs::read_to_string(d.join("log.csv")).unwrap();
    assert_eq!(log.lines().next().unwrap(), "time,u.y[0]");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "ok");
    assert_eq!(summary["steps"], 10000);
    // Command-line solver options override the file.
    let o = glide(&[
        "run",
        &root("diagrams/pi_first_order.ron"),
        "--out",
        d.to_str().unwrap(),
        "--solver",
        "ode23",
        "--stop-time",
        "2",
    ]);
    assert!(
        stdout(&o).contains("simulated 2.000000 s with ode23"),
        "{}",
        stdout(&o)
    );
    let o = glide(&[
        "run",
        &root("diagrams/pi_first_order.ron"),
        "--solver",
        "ode99",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown solver `ode99`"));
}

#[test]
fn a_run_that_diverges_fails_naming_the_signal_and_keeps_its_results() {
    // x' = 1000 x with forward Euler at 1 ms doubles x every step: x(n ms) = 2^n. The gain's output 1000 * 2^n
    // exceeds f64::MAX (2^1024) first, at n = ceil(1024 - log2(1000)) = 1015, i.e. t = 1.015 s; rows for
    // t = 0 .. 1.014 s (1015 of them) are logged before that.
    let p = diagram(
        "Diagram(stop_time: 5.0, solver: (method: \"euler\", step: 0.001), blocks: {\n  \"g\": Gain(k: 1000.0),\n  \"x\": Integrator(initial: 1.0),\n  \"o\": Scope(),\n}, connections: [(\"x\", [\"g\", \"o\"]), (\"g\", \"x\")])\n",
    );
    let d = tmpdir();
    let o = glide(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("output `g.y[0]` became inf at t = 1.015"), "{e}");
    let csv = std::fs::read_to_string(d.join("o.csv")).unwrap();
    assert_eq!(csv.lines().count() - 1, 1015, "rows up to the failure");
    let summary = std::fs::read_to_string(d.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"failed\""));
    // One derivative evaluation per Euler step, 1015 steps taken before the failure.
    assert!(summary.contains("\"rhs_evals\": 1015"), "{summary}");
}

#[test]
fn a_step_below_the_minimum_fails_naming_the_state() {
    let p = diagram(
        "Diagram(stop_time: 1.0, solver: (method: \"ode45\", rel_tol: 1e-10, abs_tol: 1e-12, min_step: 0.05), blocks: {\n  \"g\": Gain(k: -50.0),\n  \"x\": Integrator(initial: 1.0),\n}, connections: [(\"x\", \"g\"), (\"g\", \"x\")])\n",
    );
    let d = tmpdir();
    let o = glide(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("fell below the minimum") && e.contains("`x.x[0]`"),
        "{e}"
    );
    // The failed run's statistics say what it did: the derivative at t = 0, then no step.
    let summary = std::fs::read_to_string(d.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"rhs_evals\": 1,") && summary.contains("\"steps\": 0,"),
        "{summary}"
    );
}

#[test]
fn check_graph_and_blocks() {
    let o = glide(&["check", &root("diagrams/multirate.ron")]);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        stdout(&o).contains("ok: 10 blocks") && stdout(&o).contains("2 rates"),
        "{}",
        stdout(&o)
    );
    let o = glide(&["graph", &root("diagrams/pi_first_order.ron")]);
    let dot = stdout(&o);
    assert!(dot.starts_with("digraph \"pi_first_order\""), "{dot}");
    assert!(dot.contains("\"err\" -> \"kp\""), "{dot}");
    // The integrator's input has no feedthrough: dashed.
    assert!(
        dot.contains("\"ki\" -> \"int\" [label=\"ki → int\", style=dashed]"),
        "{dot}"
    );
    let o = glide(&["blocks"]);
    let list = stdout(&o);
    for t in [
        "Constant",
        "Step",
        "Sine",
        "Gain",
        "Sum",
        "Integrator",
        "Scope",
        "Subsystem",
    ] {
        assert!(list.contains(t), "{t} in {list}");
    }
    let o = glide(&["blocks", "Integrator"]);
    assert!(stdout(&o).contains("Parameters:") && stdout(&o).contains("ic_source"));
    let o = glide(&["blocks", "Gain", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["params"][0]["name"], "k");
    let o = glide(&["blocks", "Intgrator"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did you mean `Integrator`?"));
}

#[test]
fn help_documents_exit_codes_and_bad_arguments_exit_2() {
    let o = glide(&["--help"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("Exit codes:") && stdout(&o).contains("1  the simulation failed"));
    let o = glide(&["run"]);
    assert_eq!(o.status.code(), Some(2));
    let o = glide(&["run", "/nonexistent/x.ron"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot read the diagram file"));
}

#[test]
fn every_shipped_diagram_checks_and_runs() {
    for entry in std::fs::read_dir(root("diagrams")).unwrap() {
        let p = entry.unwrap().path();
        let sweep_file = p.to_string_lossy().ends_with(".sweep.ron");
        if p.extension().is_some_and(|e| e == "ron") && !sweep_file {
            let o = glide(&[
                "run",
                p.to_str().unwrap(),
                "--out",
                tmpdir().to_str().unwrap(),
                "--quiet",
            ]);
            assert_eq!(o.status.code(), Some(0), "{}: {}", p.display(), stderr(&o));
        }
    }
}

#[test]
fn fcn_stop_assertion_and_display() {
    // A bad expression points inside the string: the opening quote of `"u[0] +* 2"` is column 18 of line 3,
    // so its 7th character, the `*`, is column 25.
    bad(
        "Diagram(blocks: {\n  \"c\": Constant(),\n  \"f\": Fcn(expr: \"u[0] +* 2\"),\n}, connections: [(\"c\", \"f\")])\n",
        "3:25",
        &["in `u[0] +* 2` at column 7: unexpected `*`"],
    );
    // Stop ends the run normally when the clock passes 1.5: exit 0, stopped early, rows up to then.
    let p = diagram(
        "Diagram(stop_time: 10.0, solver: (method: \"rk4\", step: 0.01), blocks: {\n  \"c\": Clock(),\n  \"late\": Fcn(expr: \"u > 1.5\"),\n  \"stop\": Stop(),\n  \"s\": Scope(),\n}, connections: [(\"c\", [\"late\", \"s\"]), (\"late\", \"stop\")])\n",
    );
    let d = tmpdir();
    let o = glide(&["run", p.to_str().unwrap(), "--out", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("stopped early: stop: stop requested at t = 1.51"),
        "{}",
        stdout(&o)
    );
    let rows = std::fs::read_to_string(d.join("s.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows, 151, "t = 0 .. 1.50");
    // Assertion fails the run naming the block and the time: the clock stays below 0.5 only until 0.5.
    let p = diagram(
        "Diagram(stop_time: 2.0, solver: (method: \"rk4\", step: 0.1), blocks: {\n  \"c\": Clock(),\n  \"ok\": Fcn(expr: \"u < 0.5\"),\n  \"a\": Assertion(message: \"too late\"),\n  \"show\": Display(),\n}, connections: [(\"c\", [\"ok\", \"show\"]), (\"ok\", \"a\")])\n",
    );
    let o = glide(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        tmpdir().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("block `a` failed at t = 0.5")
            && e.contains("assertion failed")
            && e.contains("too late"),
        "{e}"
    );
    // Display printed the last logged value of the clock, at t = 0.4.
    assert!(stdout(&o).contains("show: c.y[0] = 0.4"), "{}", stdout(&o));
}

#[test]
fn the_committed_block_reference_is_up_to_date() {
    let o = glide(&["blocks", "--markdown"]);
    assert_eq!(o.status.code(), Some(0));
    let committed = std::fs::read_to_string(root("docs/blocks.md")).unwrap();
    assert!(
        stdout(&o) == committed,
        "docs/blocks.md is stale: run `cargo run -- blocks --markdown > docs/blocks.md`"
    );
    // Every registered type is documented there.
    let all: serde_json::Value =
        serde_json::from_str(&stdout(&glide(&["blocks", "--json"]))).unwrap();
    for b in all.as_array().unwrap() {
        let name = b["type"].as_str().unwrap();
        assert!(
            committed.contains(&format!("### {name}\n")),
            "{name} missing from docs/blocks.md"
        );
    }
}

#[test]
fn bad_block_shapes_fail_at_load_with_positions() {
    bad(
        "Diagram(blocks: {\n  \"tf\": TransferFunction(num: [1, 2, 3], den: [1, 1]),\n})\n",
        "2:31",
        &[
            "block `tf`",
            "improper transfer function: numerator degree 2 exceeds denominator degree 1",
        ],
    );
    bad(
        "Diagram(blocks: {\n  \"ss\": StateSpace(A: [[0, 1]], B: [[1]], C: [[1]]),\n})\n",
        "2:23",
        &["block `ss`", "parameter `A`: must be square, got 1×2"],
    );
    // A Sum with two signs has no third input.
    bad(
        "Diagram(blocks: {\n  \"c\": Constant(),\n  \"s\": Sum(signs: \"+-\"),\n},\nconnections: [(\"c\", \"s.in3\")])\n",
        "5:15",
        &["no input port `in3`", "inputs of `s`: in1, in2"],
    );
}

/// Ctrl-C on a long run ends it at the next major step with exit code 130, and everything computed so far
/// is written. The rows kept follow the exact response 1 - exp(-0.5 (t - 1)) of the diagram (see its header).
#[cfg(unix)]
#[test]
fn ctrl_c_ends_a_run_and_keeps_its_results() {
    let out = tmpdir();
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams/pi_first_order.ron");
    // 2e7 rk4 steps: far longer than the 1.5 s before the signal.
    let child = Command::new(env!("CARGO_BIN_EXE_glide"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--stop-time",
            "200",
            "--step",
            "1e-5",
            "--quiet",
        ])
        .args(["--out", out.to_str().unwrap()])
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
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted at t = "));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"stopped\""), "{summary}");
    let csv = std::fs::read_to_string(out.join("scope.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let last = rows.last().unwrap()[0];
    assert!(
        rows.len() > 10 && last < 200.0,
        "{} rows, last t = {last}",
        rows.len()
    );
    for r in &rows {
        let exact = if r[0] < 1.0 {
            0.0
        } else {
            1.0 - (-0.5 * (r[0] - 1.0)).exp()
        };
        assert!(
            (r[2] - exact).abs() < 1e-9,
            "t = {}: {} vs {exact}",
            r[0],
            r[2]
        );
    }
}
