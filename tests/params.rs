//! One parameter name space: for every registered block type, every parameter it declares tunable is one its
//! documentation lists and every documented tunable one is declared (so `glide blocks`, docs/blocks.md,
//! `run --set` and `sweep --param` name the same parameters), and every port it declares is documented. The blocks are built through the registry from their documented
//! defaults and, for parameters the documentation marks required, the example values below; an unknown
//! parameter is an error of the registry itself.

use std::path::{Path, PathBuf};

use glide::core::harness::{Harness, Inputs};
use glide::core::{Check, ParamValue, Params, Registry, Span, Spanned, literal_default};

fn num(v: f64) -> ParamValue {
    ParamValue::Number(v)
}

fn s(v: &str) -> ParamValue {
    ParamValue::Str(v.to_string())
}

fn list(v: Vec<ParamValue>) -> ParamValue {
    ParamValue::List(
        v.into_iter()
            .map(|x| Spanned::new(x, Span::default()))
            .collect(),
    )
}

fn row(v: &[f64]) -> ParamValue {
    list(v.iter().map(|&x| num(x)).collect())
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn path(p: &Path) -> ParamValue {
    s(p.to_str().unwrap())
}

/// A two-row signal file for `SignalFromCsv`, in a scratch directory of its own (`tag`).
fn signal_csv(tag: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("signal.csv");
    std::fs::write(&csv, "time,y\n0,0\n1,1\n").unwrap();
    csv
}

/// Values for the parameters the documentation marks required (and a sample time where a block needs a
/// discrete one), per block type.
fn example(ty: &str, csv: &Path) -> Vec<(&'static str, ParamValue)> {
    let mech = |f: &str| path(&root().join("diagrams/mechanisms").join(f));
    match ty {
        "Animation" => vec![("mechanism", mech("pendulum.mech.ron"))],
        "DiscreteIntegrator" | "ZeroOrderHold" | "RateTransition" => {
            vec![("sample_time", num(0.1))]
        }
        "StateSpace" => vec![
            ("A", list(vec![row(&[-1.0])])),
            ("B", list(vec![row(&[1.0])])),
            ("C", list(vec![row(&[1.0])])),
        ],
        "DiscreteStateSpace" => vec![
            ("A", list(vec![row(&[0.5])])),
            ("B", list(vec![row(&[1.0])])),
            ("C", list(vec![row(&[1.0])])),
            ("sample_time", num(0.1)),
        ],
        "Fcn" => vec![("expr", s("u[0] * 2"))],
        "Fmu" => vec![("path", path(&glide_fmi_testfmus::fmu("linear", 2)))],
        "InverseDynamics" => vec![("file", mech("isoglide3.mech.ron"))],
        "Mechanism" => vec![("file", mech("pendulum.mech.ron"))],
        "Line" => vec![
            ("from", row(&[0.5, 0.3, 0.3])),
            ("to", row(&[0.6, 0.4, 0.3])),
        ],
        "Waypoints" => vec![
            (
                "points",
                list(vec![row(&[0.5, 0.3, 0.3]), row(&[0.6, 0.4, 0.3])]),
            ),
            ("times", row(&[0.0, 1.0])),
        ],
        "Selector" => vec![("indices", row(&[0.0]))],
        "Lookup1D" => vec![
            ("breakpoints", row(&[0.0, 1.0])),
            ("table", row(&[0.0, 2.0])),
        ],
        "Lookup2D" => vec![
            ("row_breakpoints", row(&[0.0, 1.0])),
            ("column_breakpoints", row(&[0.0, 1.0])),
            ("table", list(vec![row(&[0.0, 1.0]), row(&[2.0, 3.0])])),
        ],
        "SignalFromCsv" => vec![("file", path(csv))],
        "LookupND" => vec![
            (
                "breakpoints",
                list(vec![row(&[0.0, 1.0]), row(&[0.0, 1.0])]),
            ),
            ("table", list(vec![row(&[0.0, 1.0]), row(&[2.0, 3.0])])),
        ],
        "BusCreator" | "BusSelector" => vec![(
            "elements",
            ParamValue::Map(vec![
                ("a".into(), Spanned::new(num(1.0), Span::default())),
                ("b".into(), Spanned::new(num(2.0), Span::default())),
            ]),
        )],
        "Sum" => vec![("signs", s("+-"))],
        _ => vec![],
    }
}

/// More builds of the blocks whose ports depend on options, with those options on, so the optional ports
/// are declared and checked too.
fn with_options() -> Vec<(&'static str, Vec<(&'static str, ParamValue)>)> {
    let mech = |f: &str| path(&root().join("diagrams/mechanisms").join(f));
    let yes = ParamValue::Bool(true);
    vec![
        (
            "Integrator",
            vec![("reset", s("rising")), ("ic_source", s("external"))],
        ),
        ("PID", vec![("reset", s("rising"))]),
        (
            "Animation",
            vec![
                ("mechanism", mech("pendulum.mech.ron")),
                ("trace", s("bob")),
                ("reference", yes.clone()),
            ],
        ),
        (
            "Mechanism",
            vec![
                ("file", mech("four_bar.mech.ron")),
                ("reactions", yes.clone()),
            ],
        ),
        (
            "Mechanism",
            vec![
                ("file", mech("isoglide3.mech.ron")),
                ("poses", list(vec![s("platform")])),
                ("bodies", yes.clone()),
                ("reactions", yes.clone()),
                ("accelerations", yes.clone()),
            ],
        ),
        (
            "Ig3Mechanism",
            vec![
                ("poses", list(vec![s("platform")])),
                ("bodies", yes.clone()),
                ("reactions", yes.clone()),
                ("accelerations", yes),
            ],
        ),
    ]
}

/// Whether a documented port name stands for a declared one: the same name, a placeholder (`<body>`: a
/// port per named body), or a numbered family (`in1, in2, ...`).
fn documents(doc: &str, name: &str) -> bool {
    if doc == name || (doc.starts_with('<') && doc.ends_with('>')) {
        return true;
    }
    let first = doc.split(',').next().unwrap_or("").trim();
    let prefix = first.trim_end_matches(|c: char| c.is_ascii_digit());
    doc.contains("...")
        && !prefix.is_empty()
        && name
            .strip_prefix(prefix)
            .is_some_and(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
}

#[test]
fn every_block_declares_the_parameters_and_ports_it_documents() {
    let reg: Registry = glide::registry().unwrap();
    let csv = signal_csv("glide-params");
    let mut problems = Vec::new();
    let mut checked = 0;
    for t in reg.types() {
        if matches!(
            t.name.as_str(),
            "Subsystem" | "Inport" | "Outport" | "EnablePort" | "TriggerPort" | "Goto" | "From"
        ) {
            continue; // handled by the diagram loader, not built through the registry
        }
        checked += 1;
        let mut builds = vec![example(&t.name, &csv)];
        builds.extend(
            with_options()
                .into_iter()
                .filter(|(n, _)| *n == t.name)
                .map(|(_, p)| p),
        );
        for params in builds {
            let params = Params::from_pairs(params);
            let block = match reg.build(&t.name, &params) {
                Ok(b) => b,
                Err(e) => {
                    problems.push(format!(
                        "{}: cannot be built from its examples: {e}",
                        t.name
                    ));
                    continue;
                }
            };
            let iface = block.interface();
            let documented: Vec<&str> = t.doc.params.iter().map(|p| p.name).collect();
            for d in &iface.params {
                // An FMU's tunables are the FMU's own parameters by name, documented by the FMU itself
                // (`glide fmu info` lists them) and set through the block's `parameters` map.
                if t.name == "Fmu" {
                    break;
                }
                if !documented.contains(&d.name.as_str()) {
                    problems.push(format!(
                        "{}: tunable parameter `{}` is not documented (documented: {})",
                        t.name,
                        d.name,
                        documented.join(", ")
                    ));
                }
            }
            for p in &t.doc.params {
                if p.tunable && !iface.params.iter().any(|d| d.name == p.name) {
                    problems.push(format!(
                        "{}: `{}` is documented as tunable but not declared (declared: {})",
                        t.name,
                        p.name,
                        iface
                            .params
                            .iter()
                            .map(|d| d.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                }
            }
            for (side, docs, decls) in [
                ("input", &t.doc.inputs, &iface.inputs),
                ("output", &t.doc.outputs, &iface.outputs),
            ] {
                // Every declared port is documented (by name, placeholder or numbered family). A documented
                // port may be absent: optional ports exist only with their option (an Integrator's `reset`).
                for p in decls.iter() {
                    if !docs.iter().any(|d| documents(d.name, &p.name)) {
                        problems.push(format!(
                            "{}: declared {side} `{}` is not documented (documented: {})",
                            t.name,
                            p.name,
                            docs.iter().map(|d| d.name).collect::<Vec<_>>().join(", ")
                        ));
                    }
                }
            }
        }
    }
    // Every type but the loader's seven was built and checked.
    assert_eq!(checked, reg.len() - 7, "{problems:#?}");
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn a_block_built_through_the_registry_with_an_unknown_parameter_is_an_error() {
    let reg = glide::registry().unwrap();
    let p = Params::from_pairs([("k", num(2.0)), ("gian", num(3.0))]);
    let e = reg.build("Gain", &p).expect_err("refused").to_string();
    assert!(e.contains("`gian`") && e.contains("k"), "{e}");
    assert!(
        reg.build("Gain", &Params::from_pairs([("k", num(2.0))]))
            .is_ok()
    );
    // A documented parameter that the other settings leave out says so, instead of "no parameter".
    let line = Params::from_pairs([
        ("from", row(&[0.5, 0.3, 0.3])),
        ("to", row(&[0.6, 0.4, 0.3])),
        ("fraction", num(0.3)),
    ]);
    let e = reg.build("Line", &line).expect_err("refused").to_string();
    assert!(
        e.contains("`fraction` does not apply with the other settings")
            && e.contains("trapezoidal"),
        "{e}"
    );
    let e = reg.build("Gian", &p).expect_err("refused").to_string();
    assert!(e.contains("did you mean `Gain`"), "{e}");
}

/// The name `glide blocks` documents is the name `run --set` and `sweep --param` take: band-limited white
/// noise's `power`. Its samples have variance power / Ts (Simulink's definition, the block's documentation),
/// so over 1 000 samples the mean square is within 20 % of it (about 4.5 standard errors), and power 0 gives
/// zero; both routes must honour the name (the sweep draws its own per-case seed, so the values differ).
#[test]
fn run_set_and_sweep_param_take_the_documented_name() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-params-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let d = dir.join("noise.ron");
    std::fs::write(
        &d,
        r#"Diagram(stop_time: 9.99, solver: (method: "euler", step: 0.01),
        blocks: { "n": BandLimitedWhiteNoise(power: 0.1, sample_time: 0.01), "out": Scope() },
        connections: [("n", "out")])"#,
    )
    .unwrap();
    let glide = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let (run, sweep) = (dir.join("run"), dir.join("sweep"));
    glide(&[
        "run",
        "-q",
        d.to_str().unwrap(),
        "--set",
        "n.power=0.4",
        "--out",
        run.to_str().unwrap(),
    ]);
    let scope = std::fs::read_to_string(run.join("out.csv")).unwrap();
    let col: Vec<f64> = scope
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(col.len(), 1000);
    let ms = col.iter().map(|v| v * v).sum::<f64>() / col.len() as f64;
    assert!(
        (ms / 40.0 - 1.0).abs() < 0.2,
        "mean square {ms}, expected 0.4 / 0.01 = 40"
    );
    glide(&[
        "sweep",
        d.to_str().unwrap(),
        "--param",
        "n.power=0,0.4",
        "--metric",
        "rms=rms(n.y)",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    let summary = std::fs::read_to_string(sweep.join("summary.csv")).unwrap();
    let rms: Vec<f64> = summary
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(rms[0], 0.0, "{summary}");
    assert!((rms[1] * rms[1] / 40.0 - 1.0).abs() < 0.2, "{summary}");
}

/// The setting a parameter needs to apply at all (documented with it): a trapezoidal profile's `fraction`,
/// a discrete PID's integration methods.
fn applies_with(ty: &str, param: &str) -> Vec<(&'static str, ParamValue)> {
    match (ty, param) {
        ("Line", "fraction") => vec![("profile", s("trapezoidal"))],
        ("PID", "integrator_method" | "filter_method") => vec![("sample_time", num(0.01))],
        _ => vec![],
    }
}

/// The documented default is the factory's: a block built with a parameter left out is the block built
/// with it set to the default its documentation states (compared by the blocks' full debug form), for
/// every documented parameter whose default is a literal. The given value is the documentation's text as
/// `literal_default` reads it (that reading is tested against hand-written values in `glide-core`). For
/// the defaults a factory works out in code (the motor data set, say) this compares that code with the
/// documentation. For those it reads from the documentation (`Params::number_default` and the like) it
/// checks that the absent and the given paths agree.
#[test]
fn every_documented_default_is_the_factory_s_default() {
    let reg: Registry = glide::registry().unwrap();
    let csv = signal_csv("glide-defaults");
    let (mut problems, mut compared) = (Vec::new(), 0);
    for t in reg.types() {
        if matches!(
            t.name.as_str(),
            "Subsystem" | "Inport" | "Outport" | "EnablePort" | "TriggerPort" | "Goto" | "From"
        ) {
            continue;
        }
        let base = example(&t.name, &csv);
        if reg
            .build(&t.name, &Params::from_pairs(base.clone()))
            .is_err()
        {
            problems.push(format!("{}: cannot be built from its example", t.name));
            continue;
        }
        for p in &t.doc.params {
            if base.iter().any(|(n, _)| *n == p.name) {
                continue;
            }
            let Some(v) = literal_default(p.default) else {
                continue;
            };
            // A parameter that applies only with another setting is compared with that setting on.
            let mut base = base.clone();
            base.extend(applies_with(&t.name, p.name));
            let Ok(without) = reg.build(&t.name, &Params::from_pairs(base.clone())) else {
                problems.push(format!("{}: cannot be built for `{}`", t.name, p.name));
                continue;
            };
            let mut given = base.clone();
            given.push((p.name, v));
            compared += 1;
            match reg.build(&t.name, &Params::from_pairs(given)) {
                Ok(with) if format!("{with:?}") == format!("{without:?}") => {}
                Ok(with) => problems.push(format!(
                    "{}: `{}` documented as {} but the factory's default differs:\n  left out: {without:?}\n  given:    {with:?}",
                    t.name, p.name, p.default
                )),
                Err(e) => problems.push(format!(
                    "{}: `{}` documented as {} is refused when given: {e}",
                    t.name, p.name, p.default
                )),
            }
        }
    }
    assert!(compared > 100, "only {compared} defaults compared");
    assert!(
        problems.is_empty(),
        "{compared} compared\n{}",
        problems.join("\n")
    );
}

/// Values each declared check refuses, and one it accepts (from the checks' definitions in
/// `glide_core::Check`: NaN is never finite, 0 is not > 0, 0.5 is not whole, and so on).
fn refused_by(check: Check) -> Vec<f64> {
    match check {
        Check::Any => vec![],
        Check::NotNan => vec![f64::NAN],
        Check::Finite => vec![f64::NAN, f64::INFINITY],
        Check::NonNegative => vec![-1.0, f64::NAN],
        Check::Positive => vec![0.0, -2.0, f64::INFINITY],
        Check::Negative => vec![0.0, 1.0],
        Check::Whole => vec![-1.0, 0.5, f64::NAN],
    }
}

/// A parameter's check is declared once and applied on both roads a value can take: given to the
/// factory (a diagram, `run --set`) and set on a compiled model for a run (`sweep --param`,
/// `Context::set_param`). For every tunable parameter of every registered block and every value its
/// declared check refuses, both roads refuse it with the same message (the check's own), and the
/// documented default passes both.
#[test]
fn a_tunable_parameter_is_checked_alike_when_built_and_when_set_for_a_run() {
    let reg: Registry = glide::registry().unwrap();
    let csv = signal_csv("glide-checks");
    let (mut problems, mut compared) = (Vec::new(), 0);
    for t in reg.types() {
        for p in t.doc.params.iter().filter(|p| p.tunable) {
            let mut base = example(&t.name, &csv);
            base.extend(applies_with(&t.name, p.name));
            // Blocks that inherit a discrete rate get one of their own: the harness's feed is continuous.
            if matches!(
                t.name.as_str(),
                "DiscreteFilter" | "DiscreteTransferFunction" | "UnitDelay"
            ) {
                base.push(("sample_time", num(0.1)));
            }
            let Ok(block) = reg.build(&t.name, &Params::from_pairs(base.clone())) else {
                problems.push(format!("{}: cannot be built from its example", t.name));
                continue;
            };
            // The model road: the block in a model, fed constants, with its type's declaration.
            let n_in = block.interface().inputs.len();
            let zeros: Vec<&[f64]> = vec![&[0.0]; n_in];
            let mut h = match Harness::declared(block, t.declared.clone(), Inputs::constant(&zeros))
            {
                Ok(h) => h,
                Err(e) => {
                    problems.push(format!("{}: does not compile alone: {e:?}", t.name));
                    continue;
                }
            };
            let width = h
                .model()
                .param(&format!("dut.{}", p.name))
                .map_or(1, <[f64]>::len);
            let own = h
                .model()
                .param(&format!("dut.{}", p.name))
                .map(<[f64]>::to_vec);
            for x in refused_by(p.check) {
                compared += 1;
                let message = p.check.verify(x).unwrap_err();
                let mut given = base.clone();
                given.push((p.name, num(x)));
                match reg.build(&t.name, &Params::from_pairs(given)) {
                    Err(e) if e.to_string().contains(&message) => {}
                    Err(e) => problems.push(format!(
                        "{}.{} = {x}: built, refused with `{e}`, not `{message}`",
                        t.name, p.name
                    )),
                    Ok(_) => problems.push(format!("{}.{} = {x}: built", t.name, p.name)),
                }
                match h.set_param(p.name, &vec![x; width]) {
                    Err(e) if e.to_string().contains(&message) => {}
                    Err(e) => problems.push(format!(
                        "{}.{} = {x}: set, refused with `{e}`, not `{message}`",
                        t.name, p.name
                    )),
                    Ok(()) => problems.push(format!("{}.{} = {x}: set for a run", t.name, p.name)),
                }
            }
            match own {
                Ok(v) => {
                    if let Err(e) = h.set_param(p.name, &v) {
                        problems.push(format!(
                            "{}.{}: its own value is refused: {e}",
                            t.name, p.name
                        ));
                    }
                }
                Err(e) => problems.push(format!("{}.{}: not declared: {e}", t.name, p.name)),
            }
        }
    }
    assert!(
        compared > 60,
        "only {compared} values compared\n{}",
        problems.join("\n")
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
