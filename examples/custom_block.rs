//! Writing a block of your own: a friction model, unit-tested alone with the harness, registered next to
//! the standard library, and used from a RON diagram.
//!
//! `cargo run --release --example custom_block` (docs/custom-blocks.md walks through it).

use std::path::Path;

use glide::core::harness::{Harness, Inputs};
use glide::core::{
    Block, BlockDoc, BlockError, Context, Cx, Interface, Method, Outputs, ParamDoc, ParamError,
    Params, PortDecl, PortDoc, Registry, RegistryError, Width, simulate,
};
use glide::diagram::{LoadOptions, load_str};

/// Coulomb and viscous friction opposing a velocity: `F = -(fc tanh(v / eps) + b v)`. The tanh smooths the
/// Coulomb step over |v| < eps so that solvers need no event at v = 0.
#[derive(Debug, Clone)]
pub struct Friction {
    /// Coulomb force, N.
    pub fc: f64,
    /// Viscous coefficient, N s/m.
    pub b: f64,
    /// Smoothing velocity, m/s.
    pub eps: f64,
}

impl Block for Friction {
    // 1. Declare: one input v, one output F of the same width, three tunable parameters.
    fn interface(&self) -> Interface {
        Interface::new(
            vec![PortDecl::input("v", Width::Inherited, true)],
            vec![PortDecl::output("f", Width::Inherited)],
        )
        .param("fc", vec![self.fc])
        .param("b", vec![self.b])
        .param("eps", vec![self.eps])
    }

    // 2. Compute: parameters are read from the run context, so `--set` and per-run values apply.
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let (fc, b, eps) = (cx.scalar(0), cx.scalar(1), cx.scalar(2));
        for (f, v) in y.port(0).iter_mut().zip(cx.input(0)) {
            *f = -(fc * (v / eps).tanh() + b * v);
        }
        Ok(())
    }

    // 3. Validate values set per run.
    fn check_param(&self, index: usize, value: &[f64]) -> Result<(), String> {
        match (index, value[0]) {
            (2, e) if !(e.is_finite() && e > 0.0) => Err(format!("eps must be > 0, got {e}")),
            (_, x) if !x.is_finite() || x < 0.0 => Err(format!("must be finite and >= 0, got {x}")),
            _ => Ok(()),
        }
    }
}

/// Registers `Friction` with its documentation (`glide blocks Friction` would show it).
pub fn register(reg: &mut Registry) -> Result<(), RegistryError> {
    let doc = BlockDoc {
        category: "User",
        summary: "Coulomb and viscous friction F = -(fc tanh(v/eps) + b v).",
        params: vec![
            ParamDoc {
                name: "fc",
                kind: "number",
                default: "1",
                units: "N",
                meaning: "Coulomb force",
            },
            ParamDoc {
                name: "b",
                kind: "number",
                default: "0.1",
                units: "N s/m",
                meaning: "viscous coefficient",
            },
            ParamDoc {
                name: "eps",
                kind: "number",
                default: "1e-3",
                units: "m/s",
                meaning: "smoothing velocity",
            },
        ],
        inputs: vec![PortDoc {
            name: "v",
            width: "n",
            meaning: "velocity",
        }],
        outputs: vec![PortDoc {
            name: "f",
            width: "n",
            meaning: "friction force",
        }],
        sample_time: "inherited",
        feedthrough: "v",
    };
    reg.register(
        "Friction",
        doc,
        |p: &Params| -> Result<Box<dyn Block>, ParamError> {
            // The defaults are the documented ones above: each is declared once, in its ParamDoc.
            let (fc, b, eps) = (
                p.finite_default("fc")?,
                p.finite_default("b")?,
                p.finite_default("eps")?,
            );
            if eps <= 0.0 {
                return Err(ParamError::param("eps", p.span("eps"), "must be > 0"));
            }
            Ok(Box::new(Friction { fc, b, eps }))
        },
    )
}

/// A 2 kg mass pushed by 5 N against the friction: it settles at the velocity where 5 = fc + b v.
pub const DIAGRAM: &str = r#"Diagram(
    stop_time: 20.0,
    solver: (method: "ode45", rel_tol: 1e-8, abs_tol: 1e-10),
    blocks: {
        "push": Constant(value: 5.0),
        "net": Sum(signs: "++"),
        "accel": Gain(k: 0.5),
        "v": Integrator(),
        "x": Integrator(),
        "friction": Friction(fc: 2.0, b: 1.5, eps: 1e-4),
    },
    connections: [("push", "net.in1"), ("friction", "net.in2"), ("net", "accel"), ("accel", "v"), ("v", ["x", "friction"])],
    log: ["v.y", "friction.f"],
)"#;

/// Unit-tests the block alone: for v = 2 with fc = 2, b = 1.5, eps = 1e-4, F = -(2 tanh(2e4) + 3) = -5.
pub fn check_alone() -> f64 {
    let block = Box::new(Friction {
        fc: 2.0,
        b: 1.5,
        eps: 1e-4,
    });
    let mut h = Harness::new(block, Inputs::constant(&[&[2.0]])).expect("compiles");
    let run = h.run_fixed(Method::Euler, 0.1, 0.1).expect("runs");
    run.last("f", 0)
}

/// Runs the diagram; returns the final velocity.
pub fn run_diagram() -> f64 {
    let mut reg = glide::registry().unwrap();
    register(&mut reg).expect("Friction is a new name");
    let loaded = load_str(
        "friction.ron",
        DIAGRAM,
        Path::new("."),
        &reg,
        &LoadOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{}", e.render()));
    let mut ctx = Context::new(&loaded.model);
    let out = simulate(&loaded.model, &mut ctx, &loaded.options, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    ctx.recording().last("v.y[0]").expect("logged")
}

fn main() {
    println!("friction at v = 2 m/s: {} N (expected -5)", check_alone());
    println!(
        "final velocity: {:.6} m/s (expected (5 - 2) / 1.5 = 2)",
        run_diagram()
    );
}
