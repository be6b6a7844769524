//! Compiles each C test model (csrc/models) with csrc/fmu.c into FMI 2.0 and FMI 3.0 shared libraries,
//! writes their modelDescription.xml, and zips each into `<model>-fmi<2|3>.fmu` in OUT_DIR.

#[path = "../glide-fmi/src/zipfile.rs"]
#[allow(dead_code)]
mod zipfile;

use std::path::{Path, PathBuf};
use std::process::Command;

/// A variable: name, value reference, type (Real, Integer, Boolean), causality, variability, start,
/// derivative of (value reference).
struct V(
    &'static str,
    u32,
    &'static str,
    &'static str,
    &'static str,
    Option<&'static str>,
    Option<u32>,
);

struct M {
    id: &'static str,
    vars: Vec<V>,
    /// Outputs with their dependencies (value references; None: not stated).
    outputs: Vec<(u32, Option<Vec<u32>>)>,
    /// Event indicators (FMI 3 needs a variable for each).
    nz: usize,
    once: bool,
    stop: f64,
    step: f64,
}

fn models() -> Vec<M> {
    use V as v;
    vec![
        M {
            id: "linear",
            vars: vec![
                v("x", 0, "Real", "local", "continuous", Some("0"), None),
                v("der(x)", 1, "Real", "local", "continuous", None, Some(0)),
                v("u", 2, "Real", "input", "continuous", Some("1"), None),
                v("k", 3, "Real", "parameter", "fixed", Some("1"), None),
                v("T", 4, "Real", "parameter", "fixed", Some("0.5"), None),
                v("y", 5, "Real", "output", "continuous", None, None),
                v(
                    "fail_at",
                    6,
                    "Real",
                    "parameter",
                    "fixed",
                    Some("1e300"),
                    None,
                ),
                v(
                    "step_event_at",
                    7,
                    "Real",
                    "parameter",
                    "fixed",
                    Some("1e300"),
                    None,
                ),
                v(
                    "terminate_at",
                    9,
                    "Real",
                    "parameter",
                    "fixed",
                    Some("1e300"),
                    None,
                ),
            ],
            outputs: vec![(5, Some(vec![0]))],
            nz: 0,
            once: false,
            stop: 3.0,
            step: 0.01,
        },
        M {
            id: "vanderpol",
            vars: vec![
                v("x0", 0, "Real", "output", "continuous", Some("2"), None),
                v("der(x0)", 1, "Real", "local", "continuous", None, Some(0)),
                v("x1", 2, "Real", "output", "continuous", Some("0"), None),
                v("der(x1)", 3, "Real", "local", "continuous", None, Some(2)),
                v("mu", 4, "Real", "parameter", "fixed", Some("1"), None),
            ],
            outputs: vec![(0, Some(vec![0])), (2, Some(vec![2]))],
            nz: 0,
            once: true,
            stop: 20.0,
            step: 0.01,
        },
        M {
            id: "bouncingball",
            vars: vec![
                v("h", 0, "Real", "output", "continuous", Some("1"), None),
                v("der(h)", 1, "Real", "local", "continuous", None, Some(0)),
                v("v", 2, "Real", "output", "continuous", Some("0"), None),
                v("der(v)", 3, "Real", "local", "continuous", None, Some(2)),
                v("g", 4, "Real", "parameter", "fixed", Some("9.81"), None),
                v("e", 5, "Real", "parameter", "tunable", Some("0.7"), None),
                v("contact", 200, "Boolean", "output", "discrete", None, None),
            ],
            outputs: vec![(0, Some(vec![0])), (2, Some(vec![2])), (200, Some(vec![]))],
            nz: 1,
            once: false,
            stop: 3.0,
            step: 0.01,
        },
        M {
            id: "stair",
            vars: vec![
                v("y", 0, "Real", "output", "discrete", None, None),
                v("count", 100, "Integer", "output", "discrete", None, None),
            ],
            outputs: vec![(0, Some(vec![])), (100, Some(vec![]))],
            nz: 0,
            once: false,
            stop: 10.0,
            step: 0.2,
        },
        M {
            id: "probe",
            vars: vec![
                v("x", 0, "Real", "local", "continuous", Some("0"), None),
                v("der(x)", 1, "Real", "local", "continuous", None, Some(0)),
                v("u", 2, "Real", "input", "continuous", Some("1"), None),
                v("k", 3, "Real", "parameter", "fixed", Some("1"), None),
                v("T", 4, "Real", "parameter", "fixed", Some("0.5"), None),
                v("y", 5, "Real", "output", "continuous", None, None),
                v(
                    "param_writes",
                    6,
                    "Real",
                    "output",
                    "continuous",
                    None,
                    None,
                ),
                v(
                    "input_writes",
                    7,
                    "Real",
                    "output",
                    "continuous",
                    None,
                    None,
                ),
                v("repeats", 8, "Real", "output", "continuous", None, None),
                v("stop_time", 9, "Real", "output", "continuous", None, None),
                v("tolerance", 10, "Real", "output", "continuous", None, None),
                v("mode", 100, "Integer", "input", "discrete", Some("1"), None),
            ],
            outputs: vec![
                (5, Some(vec![0])),
                (6, Some(vec![])),
                (7, Some(vec![])),
                (8, Some(vec![])),
                (9, Some(vec![])),
                (10, Some(vec![])),
            ],
            nz: 0,
            once: false,
            stop: 3.0,
            step: 0.01,
        },
        M {
            id: "feedthrough",
            vars: vec![
                v("u", 0, "Real", "input", "continuous", Some("0"), None),
                v("y", 1, "Real", "output", "continuous", None, None),
                v("k", 2, "Real", "parameter", "tunable", Some("2"), None),
                v("z", 3, "Real", "output", "continuous", None, None),
                v("c", 4, "Real", "parameter", "fixed", Some("3"), None),
                // FMI 3 only: y again, as Float32.
                v("y32", 301, "Float32", "output", "continuous", None, None),
            ],
            outputs: vec![(1, Some(vec![0])), (3, Some(vec![])), (301, Some(vec![0]))],
            nz: 0,
            once: false,
            stop: 1.0,
            step: 0.1,
        },
    ]
}

fn guid(id: &str) -> String {
    format!("{{glide-test-{id}-5b0e7c2a}}")
}

fn initial(v: &V) -> &'static str {
    match (v.3, v.5.is_some()) {
        ("parameter", _) | ("input", _) => "",
        (_, true) => " initial=\"exact\"",
        _ => "",
    }
}

fn md2(m: &M) -> String {
    // FMI 2 has no Float32.
    let vars: Vec<&V> = m.vars.iter().filter(|v| v.2 != "Float32").collect();
    let index = |vr: u32| vars.iter().position(|v| v.1 == vr).expect("vr") + 1;
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{0}\" guid=\"{1}\" \
         generationTool=\"glide-fmi-testfmus\" numberOfEventIndicators=\"{2}\">\n  <ModelExchange modelIdentifier=\"{0}\" \
         canBeInstantiatedOnlyOncePerProcess=\"{3}\"/>\n  <CoSimulation modelIdentifier=\"{0}\" \
         canHandleVariableCommunicationStepSize=\"true\" canBeInstantiatedOnlyOncePerProcess=\"{3}\"/>\n  \
         <DefaultExperiment startTime=\"0\" stopTime=\"{4}\" stepSize=\"{5}\"/>\n  <ModelVariables>\n",
        m.id,
        guid(m.id),
        m.nz,
        m.once,
        m.stop,
        m.step
    );
    for v in &vars {
        let mut typed = String::new();
        if let Some(st) = v.5 {
            let st = if v.2 == "Boolean" {
                if st == "0" { "false" } else { "true" }
            } else {
                st
            };
            typed += &format!(" start=\"{st}\"");
        }
        if let Some(d) = v.6 {
            typed += &format!(" derivative=\"{}\"", index(d));
        }
        s += &format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" causality=\"{}\" variability=\"{}\"{}><{}{}/></ScalarVariable>\n",
            v.0,
            v.1,
            v.3,
            v.4,
            initial(v),
            v.2,
            typed
        );
    }
    s += "  </ModelVariables>\n  <ModelStructure>\n";
    if !m.outputs.is_empty() {
        s += "    <Outputs>\n";
        for (vr, deps) in m
            .outputs
            .iter()
            .filter(|(vr, _)| vars.iter().any(|v| v.1 == *vr))
        {
            let d = match deps {
                None => String::new(),
                Some(d) => format!(
                    " dependencies=\"{}\"",
                    d.iter()
                        .map(|&x| index(x).to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                ),
            };
            s += &format!("      <Unknown index=\"{}\"{d}/>\n", index(*vr));
        }
        s += "    </Outputs>\n";
    }
    let ders: Vec<&&V> = vars.iter().filter(|v| v.6.is_some()).collect();
    if !ders.is_empty() {
        s += "    <Derivatives>\n";
        for v in ders {
            s += &format!("      <Unknown index=\"{}\"/>\n", index(v.1));
        }
        s += "    </Derivatives>\n";
    }
    s += "  </ModelStructure>\n</fmiModelDescription>\n";
    s
}

fn md3(m: &M) -> String {
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"3.0\" modelName=\"{0}\" \
         instantiationToken=\"{1}\" generationTool=\"glide-fmi-testfmus\">\n  <ModelExchange modelIdentifier=\"{0}\" \
         canBeInstantiatedOnlyOncePerProcess=\"{2}\"/>\n  <CoSimulation modelIdentifier=\"{0}\" \
         canHandleVariableCommunicationStepSize=\"true\" canBeInstantiatedOnlyOncePerProcess=\"{2}\"/>\n  \
         <DefaultExperiment startTime=\"0\" stopTime=\"{3}\" stepSize=\"{4}\"/>\n  <ModelVariables>\n    \
         <Float64 name=\"time\" valueReference=\"999\" causality=\"independent\" variability=\"continuous\"/>\n",
        m.id,
        guid(m.id),
        m.once,
        m.stop,
        m.step
    );
    for v in &m.vars {
        let tag = match v.2 {
            "Real" => "Float64",
            "Integer" => "Int32",
            t => t,
        };
        let mut extra = String::new();
        if let Some(st) = v.5 {
            let st = if v.2 == "Boolean" {
                if st == "0" { "false" } else { "true" }
            } else {
                st
            };
            extra += &format!(" start=\"{st}\"");
        }
        if let Some(d) = v.6 {
            extra += &format!(" derivative=\"{d}\"");
        }
        s += &format!(
            "    <{tag} name=\"{}\" valueReference=\"{}\" causality=\"{}\" variability=\"{}\"{}{extra}/>\n",
            v.0,
            v.1,
            v.3,
            v.4,
            initial(v)
        );
    }
    for k in 0..m.nz {
        s += &format!(
            "    <Float64 name=\"indicator{k}\" valueReference=\"{}\" causality=\"local\" variability=\"continuous\"/>\n",
            900 + k
        );
    }
    s += "  </ModelVariables>\n  <ModelStructure>\n";
    for (vr, deps) in &m.outputs {
        let d = match deps {
            None => String::new(),
            Some(d) => format!(
                " dependencies=\"{}\"",
                d.iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
        };
        s += &format!("    <Output valueReference=\"{vr}\"{d}/>\n");
    }
    for v in m.vars.iter().filter(|v| v.6.is_some()) {
        s += &format!(
            "    <ContinuousStateDerivative valueReference=\"{}\"/>\n",
            v.1
        );
    }
    for k in 0..m.nz {
        s += &format!("    <EventIndicator valueReference=\"{}\"/>\n", 900 + k);
    }
    s += "  </ModelStructure>\n</fmiModelDescription>\n";
    s
}

fn compile(csrc: &Path, out: &Path, m: &M, version: u32, omit_dostep: bool) -> Vec<u8> {
    let compiler = cc::Build::new().get_compiler();
    let so = out.join(format!(
        "{}{}-fmi{version}.so",
        m.id,
        if omit_dostep { "-nodostep" } else { "" }
    ));
    let mut cmd: Command = compiler.to_command();
    cmd.args([
        "-shared",
        "-fPIC",
        "-O2",
        "-fvisibility=hidden",
        "-std=c99",
        "-Wall",
    ])
    .arg(format!("-DFMI_VERSION={version}"))
    .arg(format!("-DMODEL_FILE=\"models/{}.c\"", m.id))
    .arg(format!("-DGUID=\"{}\"", guid(m.id)))
    .arg(format!("-I{}", csrc.display()))
    .arg("-o")
    .arg(&so)
    .arg(csrc.join("fmu.c"))
    .arg("-lm");
    if m.once {
        cmd.arg("-DONCE_PER_PROCESS");
    }
    if omit_dostep {
        cmd.arg("-DOMIT_DOSTEP");
    }
    let st = cmd.status().expect("the C compiler runs");
    assert!(st.success(), "compiling the {} test FMU failed", m.id);
    std::fs::read(&so).expect("the library was written")
}

fn main() {
    let csrc = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("csrc");
    println!("cargo:rerun-if-changed=csrc");
    println!("cargo:rerun-if-changed=build.rs");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    for m in models() {
        for version in [2u32, 3] {
            // The linear model also without doStep, and with its binary under another platform only.
            let variants: &[&str] = if m.id == "linear" {
                &["", "-nodostep", "-win64only"]
            } else {
                &[""]
            };
            for &variant in variants {
                let lib = compile(&csrc, &out, &m, version, variant == "-nodostep");
                let (mut md, mut plat) = if version == 2 {
                    (md2(&m), "linux64")
                } else {
                    (md3(&m), "x86_64-linux")
                };
                if m.id == "probe" {
                    // The probe's DefaultExperiment states a tolerance, which a co-simulation importer
                    // passes on (as FMPy does).
                    md = md.replace(
                        "<DefaultExperiment startTime=\"0\"",
                        "<DefaultExperiment startTime=\"0\" tolerance=\"1e-5\"",
                    );
                }
                if variant == "-win64only" {
                    plat = if version == 2 {
                        "win64"
                    } else {
                        "x86_64-windows"
                    };
                }
                let ext = if variant == "-win64only" { "dll" } else { "so" };
                let entries = vec![
                    zipfile::Entry {
                        name: "modelDescription.xml".into(),
                        data: md.into_bytes(),
                    },
                    zipfile::Entry {
                        name: format!("binaries/{plat}/{}.{ext}", m.id),
                        data: lib,
                    },
                ];
                std::fs::write(
                    out.join(format!("{}{variant}-fmi{version}.fmu", m.id)),
                    zipfile::write(&entries),
                )
                .expect("the .fmu was written");
            }
        }
    }
}
