//! Inline kernels against the blocks' own methods: every diagram below runs twice, once with the simple
//! blocks' inline kernels and once calling every block (`inline_kernels(false)`), and every logged value
//! must agree bit for bit. The second method is the block's `outputs`/`derivatives` code itself; each case
//! also names the blocks that must (and, by omission, must not) be inlined, so a case cannot pass by
//! silently falling back to the block calls.

use std::path::Path;

use glide::core::{Context, simulate};
use glide::diagram::{LoadOptions, load_str};

/// (case, diagram body: blocks and connections; the blocks expected inline).
const CASES: &[(&str, &str, &[&str])] = &[
    (
        "gains: scalar, element-wise, matrix, on vector and broadcast inputs",
        r#"blocks: {
            "w": Sine(amplitude: [1.0, -2.0, 0.0], frequency: [3.0, 5.0, 1.0], phase: [0.1, 0.0, 0.0]),
            "s": Sine(amplitude: 0.7, frequency: 2.0),
            "k1": Gain(k: 2.5),
            "k2": Gain(k: [1.0, -2.0, -0.0]),
            "k3": Gain(k: [[1.0, -2.0, 0.5], [0.0, 3.0, -1.0]]),
            "k4": Gain(k: [1.5, -1.0, 2.0]),
        },
        connections: [("w", ["k1", "k2", "k3"]), ("s", "k4")],
        log: ["k1.y", "k2.y", "k3.y", "k4.y"],"#,
        &["k1", "k2", "k3", "k4"],
    ),
    (
        "sums with signs, scalar expansion and signed zeros",
        r#"blocks: {
            "a": Sine(amplitude: [1.0, 2.0], frequency: [3.0, 1.0]),
            "b": Sine(amplitude: 0.5, frequency: 7.0, phase: 1.0),
            "z": Gain(k: -0.0),
            "s1": Sum(signs: "+-+"),
            "s2": Sum(signs: "--"),
            "s3": Sum(inputs: 1),
        },
        connections: [("a", ["s1.in1", "s3.in1"]), ("b", ["s1.in2", "z"]), ("z", ["s1.in3", "s2.in1", "s2.in2"])],
        log: ["s1.y", "s2.y", "s3.y"],"#,
        &["z", "s1", "s2", "s3"],
    ),
    (
        "integrators, and the limited one left to the block",
        r#"blocks: {
            "u": Sine(amplitude: [1.0, -3.0], frequency: [2.0, 9.0]),
            "i1": Integrator(initial: [0.5, -0.25]),
            "i2": Integrator(initial: 0.0, upper: 0.1, lower: -0.1),
        },
        connections: [("u", ["i1", "i2"])],
        log: ["i1.y", "i2.y"],"#,
        &["i1"],
    ),
    (
        "continuous step (a time event) inline, discrete step left to the block",
        r#"blocks: {
            "c": Step(time: 0.31, before: [0.0, 1.0], after: -2.0),
            "d": Step(time: 0.31, before: 1.0, after: 3.0, sample_time: 0.05),
            "g": Gain(k: 2.0),
        },
        connections: [("c", "g")],
        log: ["c.y", "d.y", "g.y"],"#,
        &["c", "g"],
    ),
    (
        "saturation with vector and scalar bounds",
        r#"blocks: {
            "u": Sine(amplitude: [2.0, 1.0, 0.3], frequency: [4.0, 6.0, 1.0]),
            "s": Saturation(lower: [-0.5, -1.5, 0.0], upper: 0.5),
        },
        connections: [("u", "s")],
        log: ["s.y"],"#,
        &["s"],
    ),
    (
        "transfer functions and a MIMO state space",
        r#"blocks: {
            "u": Sine(amplitude: [1.0, 0.5], frequency: [5.0, 2.0]),
            "d": Demux(outputs: 2),
            "tf1": TransferFunction(num: [2.0, 1.0], den: [1.0, 3.0, 2.0], initial: [0.1, -0.2]),
            "tf2": TransferFunction(num: [1.0, 0.0, 4.0], den: [1.0, 1.4, 1.0]),
            "ss": StateSpace(A: [[0.0, 1.0], [-4.0, -0.4]], B: [[0.0, 1.0], [1.0, 0.5]],
                             C: [[1.0, 0.0], [0.3, -1.0]], D: [[0.0, 0.1], [0.2, 0.0]], initial: [0.3, 0.0]),
        },
        connections: [("u", ["d", "ss"]), ("d.out1", "tf1"), ("d.out2", "tf2")],
        log: ["tf1.y", "tf2.y", "ss.y"],"#,
        &["d", "tf1", "tf2", "ss"],
    ),
    (
        "routing: mux, demux with widths, selector with repeats",
        r#"blocks: {
            "a": Sine(amplitude: [1.0, 2.0, 3.0], frequency: [1.0, 2.0, 3.0]),
            "b": Sine(amplitude: -1.0, frequency: 4.0),
            "m": Mux(inputs: 2),
            "d": Demux(outputs: 2, widths: [1, 3]),
            "sel": Selector(indices: [3, 0, 3, 2]),
        },
        connections: [("a", "m.in1"), ("b", "m.in2"), ("m", ["d", "sel"])],
        log: ["m.y", "d.out1", "d.out2", "sel.y"],"#,
        &["m", "d", "sel"],
    ),
    (
        "discrete: unit delay and zero-order hold at their hits, a gain inheriting their rate",
        r#"blocks: {
            "u": Sine(amplitude: [1.0, -1.0], frequency: [7.0, 3.0]),
            "zoh": ZeroOrderHold(sample_time: 0.03),
            "del": UnitDelay(initial: [0.5, 0.25], sample_time: 0.05),
            "k": Gain(k: 3.0),
        },
        connections: [("u", ["zoh", "del"]), ("zoh", "k")],
        log: ["zoh.y", "del.y", "k.y"],"#,
        &["zoh", "del", "k"],
    ),
    (
        "chains: each block reads the one before (operands passed in a register)",
        r#"blocks: {
            "w": Sine(amplitude: 1.5, frequency: 3.0),
            "v": Sine(amplitude: -0.5, frequency: 8.0),
            "g1": Gain(k: -2.0),
            "g2": Gain(k: 0.5),
            "s1": Sum(signs: "+-"),
            "s2": Sum(signs: "-+"),
            "sel": Selector(indices: [0]),
            "g3": Gain(k: 3.0),
        },
        connections: [("w", "g1"), ("g1", "g2"), ("g2", "s1.in1"), ("v", ["s1.in2", "s2.in1"]), ("s1", "s2.in2"),
                      ("s2", "sel"), ("sel", "g3")],
        log: ["g1.y", "g2.y", "s1.y", "s2.y", "sel.y", "g3.y"],"#,
        &["g1", "g2", "s1", "s2", "sel", "g3"],
    ),
    (
        "a closed loop mixing inline and called blocks (a clamping PID is called)",
        r#"blocks: {
            "r": Step(time: 0.2, after: 1.0),
            "e": Sum(signs: "+-"),
            "pid": PID(p: 4.0, i: 2.0, d: 0.2, n: 50.0, lower: -1.5, upper: 1.5, anti_windup: "clamping"),
            "sat": Saturation(lower: -2.0, upper: 2.0),
            "plant": TransferFunction(num: [1.0], den: [1.0, 1.4, 1.0]),
            "m": Gain(k: 1.0),
        },
        connections: [("r", "e.in1"), ("m", "e.in2"), ("e", "pid"), ("pid", "sat"), ("sat", "plant"), ("plant", "m")],
        log: ["plant.y", "sat.y", "pid.u"],"#,
        &["r", "e", "sat", "plant", "m"],
    ),
    (
        "continuous PIDs: parallel form inline (vector, saturating output), ideal form and reset called",
        r#"blocks: {
            "w": Sine(amplitude: [3.0, -1.0], frequency: [4.0, 9.0], phase: [0.3, 0.0]),
            "s": Sine(amplitude: 1.0, frequency: 2.0),
            "p1": PID(p: 2.0, i: 5.0, d: 0.3, n: 40.0, lower: -1.0, upper: 2.5, initial_integrator: 0.1,
                      initial_filter: -0.2),
            "p2": PID(p: -1.5, i: 0.0, d: 0.0, n: 10.0),
            "p3": PID(form: "ideal", p: 2.0, i: 5.0, d: 0.3, n: 40.0),
            "p4": PID(p: 2.0, i: 5.0, d: 0.3, n: 40.0, reset: "rising"),
        },
        connections: [("w", ["p1", "p3"]), ("s", ["p2", "p4.e", "p4.reset"])],
        log: ["p1.u", "p2.u", "p3.u", "p4.u"],"#,
        &["p1", "p2"],
    ),
];

fn run(text: &str, inline: bool) -> (Vec<String>, Vec<u64>, Vec<String>) {
    let reg = glide::registry().unwrap();
    let opts = LoadOptions {
        no_inline_kernels: !inline,
        ..Default::default()
    };
    let l = load_str("case.ron", text, Path::new("."), &reg, &opts)
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let inlined = l
        .model
        .inline_kernel_blocks()
        .into_iter()
        .map(String::from)
        .collect();
    let mut ctx = Context::new(&l.model);
    let out = simulate(&l.model, &mut ctx, &l.options, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let rec = ctx.recording();
    let mut bits: Vec<u64> = rec.times().iter().map(|t| t.to_bits()).collect();
    for i in 0..rec.len() {
        bits.extend(rec.row(i).iter().map(|v| v.to_bits()));
    }
    (rec.names().to_vec(), bits, inlined)
}

#[test]
fn inline_kernels_give_bitwise_the_blocks_own_results() {
    for (case, body, expect) in CASES {
        for method in ["rk4", "ode45", "euler", "heun"] {
            let text = format!(
                "Diagram(name: \"case\", stop_time: 0.6, solver: (method: \"{method}\", step: 0.004), \
                 output: (interval: 0.01), {body})"
            );
            let (names, fast, inlined) = run(&text, true);
            let (names0, slow, none) = run(&text, false);
            assert_eq!(names, names0, "{case}");
            assert!(none.is_empty(), "{case}: kernels off, yet {none:?} inline");
            assert_eq!(inlined, *expect, "{case}: the blocks inline");
            assert!(fast.len() > 60 * (names.len() + 1), "{case}: logged rows");
            let first = fast.iter().zip(&slow).position(|(a, b)| a != b);
            assert!(
                fast.len() == slow.len() && first.is_none(),
                "{case} ({method}): the inline run differs from the block calls at value {first:?}"
            );
        }
    }
}

/// The CSV files a run wrote, by name.
fn csvs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "csv").then(|| {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                (name, std::fs::read(&p).unwrap())
            })
        })
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_diagram_writes_the_same_csvs_with_and_without_inline_kernels() {
    // The CLI end to end: `glide run D` and `glide run D --no-inline-kernels` on every diagram of
    // diagrams/ (shortened), byte for byte the same CSV files.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-kernels-{}", std::process::id()));
    let mut n = 0;
    let mut files: Vec<_> = std::fs::read_dir(root.join("diagrams"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "ron")
                && !p.to_string_lossy().ends_with(".sweep.ron")
        })
        .collect();
    files.sort();
    for d in &files {
        let stem = d.file_stem().unwrap().to_string_lossy().into_owned();
        let mut outs = Vec::new();
        for (tag, extra) in [("inline", None), ("calls", Some("--no-inline-kernels"))] {
            let out = tmp.join(format!("{stem}-{tag}"));
            let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_glide"));
            cmd.current_dir(root)
                .arg("run")
                .arg(d)
                .args(["--stop-time", "0.4", "--quiet", "--out"])
                .arg(&out)
                .args(extra);
            let st = cmd.status().unwrap();
            assert!(st.success(), "{stem} ({tag}): {st}");
            outs.push(csvs(&out));
        }
        assert!(!outs[0].is_empty(), "{stem}: no CSV written");
        assert_eq!(outs[0], outs[1], "{stem}: the CSVs differ");
        n += 1;
    }
    assert!(n >= 10, "only {n} diagrams");
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn check_reports_how_many_blocks_run_inline() {
    // pi_first_order.ron: the Step, three Sums, four Gains and two Integrators are inline, and the Scope
    // computes nothing (the engine logs its inputs): under its fixed-step rk4 a step calls no block.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let check = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
            .current_dir(root)
            .arg("check")
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let text = check(&["diagrams/pi_first_order.ron"]);
    assert!(text.contains("ok: 11 blocks (11 inline),"), "{text}");
    assert!(
        text.trim_end().ends_with("solver rk4 (inline step loop)"),
        "{text}"
    );
    // The PID of the library diagram is called, so its steps take the general loop.
    let text = check(&["diagrams/pid_saturation.ron"]);
    assert!(!text.contains("inline step loop"), "{text}");
}

/// Diagrams of inline blocks only, under fixed-step solvers: the engine's inline step loop
/// (`Model::inline_step_loop`) must give bitwise what the general loop gives when every block is called.
/// Steps, grid intervals and stop times are chosen so that steps are shortened to land on grid points, on the
/// continuous Steps' time events and on a stop time that is not a multiple of the step.
const LOOP_CASES: &[(&str, &str)] = &[
    (
        "the PI loop of the engine benchmark: Step, Sums, Gains, Integrators",
        r#"blocks: {
            "ref": Step(time: 0.31, after: 1.0),
            "err": Sum(signs: "+-"),
            "kp": Gain(k: 2.0),
            "ki": Gain(k: 1.0),
            "int": Integrator(initial: 0.0),
            "u": Sum(signs: "++"),
            "pin": Gain(k: 0.5),
            "psum": Sum(signs: "+-"),
            "ptau": Gain(k: 0.5),
            "plant": Integrator(initial: 0.0),
            "scope": Scope(inputs: 2),
        },
        connections: [("ref", "err.in1"), ("plant", ["err.in2", "psum.in2", "scope.in1"]), ("err", ["kp", "ki"]),
                      ("ki", "int"), ("kp", "u.in1"), ("int", "u.in2"), ("u", ["pin", "scope.in2"]),
                      ("pin", "psum.in1"), ("psum", "ptau"), ("ptau", "plant")],
        log: ["plant.y", "u.y", "int.y"],"#,
    ),
    (
        "a loop of the 100-mixed-block benchmark: Step, Sum, PID, Saturation, TransferFunction, Gain",
        r#"blocks: {
            "r": Step(time: 0.05, after: 1.0),
            "e": Sum(signs: "+-"),
            "pid": PID(p: 4.0, i: 2.0, d: 0.2, n: 50.0),
            "sat": Saturation(lower: -5.0, upper: 5.0),
            "plant": TransferFunction(num: [1.2], den: [1.0, 1.4, 1.0]),
            "m": Gain(k: 1.0),
            "scope": Scope(inputs: 1),
        },
        connections: [("r", "e.in1"), ("m", "e.in2"), ("e", "pid"), ("pid", ["sat", "scope"]), ("sat", "plant"),
                      ("plant", "m")],
        log: ["plant.y", "pid.u"],"#,
    ),
    (
        "LTI blocks, saturation and routing behind two steps and a constant",
        r#"blocks: {
            "s1": Step(time: 0.123, before: [0.0, 1.0], after: [2.0, -1.0]),
            "s2": Step(time: 0.5, after: -3.0),
            "c": Constant(value: 0.25),
            "m": Mux(inputs: 3),
            "sel": Selector(indices: [3, 0, 1]),
            "d": Demux(outputs: 3),
            "tf": TransferFunction(num: [2.0, 1.0], den: [1.0, 3.0, 2.0], initial: [0.1, -0.2]),
            "lag": FirstOrderLag(tau: 0.05),
            "ss": StateSpace(A: [[0.0, 1.0], [-4.0, -0.4]], B: [[0.0], [1.0]], C: [[1.0, 0.0], [0.3, -1.0]],
                             D: [[0.0], [0.2]]),
            "sat": Saturation(lower: -0.4, upper: [0.3, 0.5]),
            "i": Integrator(initial: [1.0, -1.0]),
            "k": Gain(k: [[1.0, -2.0], [0.5, 0.0]]),
        },
        connections: [("s1", "m.in1"), ("s2", "m.in2"), ("c", "m.in3"), ("m", "sel"), ("sel", "d"),
                      ("d.out1", "tf"), ("d.out2", "lag"), ("d.out3", "ss"), ("ss", "sat"), ("sat", "i"),
                      ("i", "k")],
        log: ["tf.y", "lag.y", "ss.y", "sat.y", "i.y", "k.y"],"#,
    ),
];

/// Loads `text` with or without inline kernels; the model and its run options.
fn load(text: &str, inline: bool) -> glide::diagram::Loaded {
    let reg = glide::registry().unwrap();
    let opts = LoadOptions {
        no_inline_kernels: !inline,
        ..Default::default()
    };
    load_str("case.ron", text, Path::new("."), &reg, &opts)
        .unwrap_or_else(|e| panic!("{}", e.render()))
}

#[test]
fn the_inline_step_loop_gives_bitwise_the_general_loop_s_results() {
    for (case, body) in LOOP_CASES {
        for (method, step, interval, stop) in [
            ("rk4", 0.004, 0.01, 0.6),
            ("euler", 0.001, 0.001, 0.6),
            ("rk4", 0.01, 0.025, 0.337),
            ("euler", 0.003, 0.007, 0.5),
            ("heun", 0.004, 0.01, 0.6),
            ("heun", 0.003, 0.007, 0.5),
        ] {
            let text = format!(
                "Diagram(name: \"case\", stop_time: {stop}, solver: (method: \"{method}\", step: {step}), \
                 output: (interval: {interval}), {body})"
            );
            assert!(
                load(&text, true).model.inline_step_loop(),
                "{case}: not on the inline loop"
            );
            assert!(
                !load(&text, false).model.inline_step_loop(),
                "{case}: kernels off, yet inline"
            );
            let (names, fast, _) = run(&text, true);
            let (names0, slow, _) = run(&text, false);
            assert_eq!(names, names0, "{case}");
            let rows = (stop / interval) as usize;
            assert!(
                fast.len() >= rows * (names.len() + 1),
                "{case} ({method}): logged rows"
            );
            let first = fast.iter().zip(&slow).position(|(a, b)| a != b);
            assert!(
                fast.len() == slow.len() && first.is_none(),
                "{case} ({method}, h = {step}): the inline loop differs from the general loop at value {first:?}"
            );
        }
    }
}

#[test]
fn the_inline_step_loop_stops_at_a_non_finite_state_like_the_general_loop() {
    // ẋ = 50 x from 1e300 overflows near t = ln(1.8e8)/50 ≈ 0.38 s: both loops must stop at the same step with
    // the same error (naming the block and the state), and keep the same rows logged before it.
    let text = r#"Diagram(name: "blowup", stop_time: 1.0, solver: (method: "rk4", step: 0.01),
        output: (interval: 0.01),
        blocks: { "x": Integrator(initial: 1e300), "k": Gain(k: 50.0) },
        connections: [("x", "k"), ("k", "x")], log: ["x.y"])"#;
    let mut seen = Vec::new();
    for inline in [true, false] {
        let l = load(text, inline);
        assert_eq!(l.model.inline_step_loop(), inline);
        let mut ctx = Context::new(&l.model);
        let out = simulate(&l.model, &mut ctx, &l.options, &mut ());
        let err = out.error.expect("the run must fail").to_string();
        assert!(err.contains("x") && err.contains("state"), "{err}");
        let rec = ctx.recording();
        let rows: Vec<u64> = (0..rec.len()).map(|i| rec.row(i)[0].to_bits()).collect();
        seen.push((err, rows, out.stats.t_end.to_bits()));
    }
    assert_eq!(seen[0], seen[1]);
    let rows = seen[0].1.len();
    assert!((30..45).contains(&rows), "{rows} rows before the overflow");
}
