//! Per-run state lives in the context: 64 contexts of one model with a closed-loop mechanism and an FMU,
//! run on 8 threads at once, each give bit for bit what the same case gives run alone on one reused
//! context (the second method: the sequential run).

use std::path::Path;

use glide::core::{Context, Model, Recording, simulate};
use glide::diagram::{LoadOptions, load_str};
use glide_fmi_testfmus::fmu;

/// The Isoglide3's closed-loop mechanism pushed along its three sliders by an FMU's first-order response
/// (`T y' = k u − y`), scaled per slider, with a position feedback so the FMU's input depends on the
/// mechanism's state: the two blocks with per-run state exchange signals at every stage.
fn diagram(root: &Path) -> String {
    format!(
        r#"Diagram(name: "run_state", stop_time: 0.2, solver: (method: "rk4", step: 0.001),
        output: (interval: 0.01),
        blocks: {{
            "ref": Constant(value: 1.0),
            "fb": Gain(k: -2.0),
            "sum": Sum(signs: "++"),
            "m": Fmu(path: {fmu:?}, interface: "ModelExchange"),
            "g": Gain(k: [1.0, -0.5, 0.25]),
            "mux": Mux(inputs: 3),
            "robot": Mechanism(file: {mech:?}),
            "x": Selector(indices: [0]),
        }},
        connections: [
            ("ref", "sum.in1"), ("fb", "sum.in2"), ("sum", "m.u"),
            ("m.y", ["mux.in1", "mux.in2", "mux.in3"]), ("mux", "g"), ("g", "robot.force"),
            ("robot.q", "x"), ("x", "fb"),
        ],
        log: ["m.y", "robot.q", "robot.qd", "robot.residual"])"#,
        fmu = fmu("linear", 2).display().to_string(),
        mech = root
            .join("diagrams/mechanisms/isoglide3.mech.ron")
            .display()
            .to_string(),
    )
}

/// Case `i`'s parameters: the FMU's gain and the feedback gain.
fn case(i: usize) -> [(&'static str, f64); 2] {
    [
        ("m.k", 1.0 + 0.25 * i as f64),
        ("fb.k", -2.0 - 0.5 * i as f64),
    ]
}

fn run_case(
    model: &Model,
    cx: &mut Context,
    i: usize,
    opts: &glide::core::SimOptions,
) -> Recording {
    cx.reset_params(model);
    for (name, v) in case(i) {
        cx.set_param(model, name, &[v]).unwrap();
    }
    let out = simulate(model, cx, opts, &mut ());
    assert!(out.is_ok(), "case {i}: {:?}", out.error);
    cx.take_recording()
}

#[test]
fn sixty_four_contexts_on_eight_threads_match_sequential_runs_bit_for_bit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let reg = glide::registry().unwrap();
    let l = load_str(
        "run_state",
        &diagram(root),
        root,
        &reg,
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{}", e.render()));
    let (model, opts) = (&l.model, &l.options);

    // The second method: every case alone, one after another, on one reused context.
    let mut cx = Context::new(model);
    let seq: Vec<Recording> = (0..64).map(|i| run_case(model, &mut cx, i, opts)).collect();
    drop(cx);

    // 8 threads, each with 8 contexts alive at once, run in an order that differs from the sequential one.
    let par: Vec<(usize, Recording)> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..8)
            .map(|t| {
                s.spawn(move || {
                    let cases: Vec<usize> = (0..8).map(|k| 8 * k + t).rev().collect();
                    let mut cxs: Vec<Context> = cases.iter().map(|_| Context::new(model)).collect();
                    cases
                        .iter()
                        .zip(&mut cxs)
                        .map(|(&i, cx)| (i, run_case(model, cx, i, opts)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });

    assert_eq!(par.len(), 64);
    for (i, rec) in &par {
        let want = &seq[*i];
        assert_eq!(rec.times(), want.times(), "case {i}");
        assert_eq!(rec.len(), want.len(), "case {i}");
        for r in 0..want.len() {
            let (a, b) = (rec.row(r), want.row(r));
            assert!(
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "case {i}, row {r}: {a:?} against {b:?}"
            );
        }
    }
    // The cases differ from one another: a shared state could not hide behind identical results.
    let last = |r: &Recording| r.row(r.len() - 1).to_vec();
    assert_ne!(last(&seq[0]), last(&seq[63]));
    // The mechanism moved, and its loops stayed closed.
    let r = &seq[63];
    let res = r.column("robot.residual[0]").unwrap();
    assert!(res.iter().all(|&v| v < 1e-9), "{res:?}");
    let x = r.column("robot.q[0]").unwrap();
    assert!((x[x.len() - 1] - x[0]).abs() > 1e-4, "{x:?}");
}
