//! FMI benchmarks (divan): Glide's overhead per co-simulation doStep (a diagram stepping an FMU that does
//! almost nothing, against the same FMU's calls made directly in a loop), and a Van der Pol model-exchange
//! FMU over 0–20 s with output every 0.01 s.
//!
//! Run with `cargo bench -p glide-bench --bench fmi`. Results: docs/PERFORMANCE.md.

use divan::{Bencher, black_box};
use glide_core::{Context, DiagramBuilder, Method, SimOptions, SolverOptions, simulate};
use glide_fmi::ffi::{Instance, VarSet};
use glide_fmi::{Fmu, FmuBlock, Kind};
use glide_fmi_testfmus::fmu;

fn main() {
    divan::main();
}

const STEPS: usize = 10_000;

/// 10 000 doSteps of 1 ms of the feedthrough FMU (no states) through the engine: set its input, doStep,
/// get its two outputs, at every hit. A Constant drives the input.
#[divan::bench(sample_count = 20)]
fn cs_10000_steps_in_a_diagram(b: Bencher) {
    let block = FmuBlock::open(
        &fmu("feedthrough", 2),
        Some(Kind::CoSimulation),
        &[],
        Some(1e-3),
    )
    .expect("opens");
    let mut bld = DiagramBuilder::new();
    bld.add("f", Box::new(block));
    bld.add(
        "u",
        Box::new(glide_blocks::sources::Constant {
            value: vec![1.5],
            sample_time: glide_core::SampleTime::Constant,
        }),
    );
    bld.connect_str("u", "f.u").expect("connects");
    let model = bld.compile().expect("compiles");
    let opts = SimOptions {
        start_time: 0.0,
        stop_time: STEPS as f64 * 1e-3,
        solver: SolverOptions {
            method: Method::Rk4,
            step: Some(1e-3),
            ..Default::default()
        },
        output_interval: Some(1.0),
    };
    let mut ctx = Context::new(&model);
    b.bench_local(|| {
        let out = simulate(&model, &mut ctx, &opts, &mut ());
        assert!(out.error.is_none());
    });
}

/// The FMU's own work for the same 10 000 steps: the same calls (set input, doStep, get outputs) made
/// directly on an instance in a loop.
#[divan::bench(sample_count = 20)]
fn cs_10000_steps_direct(b: Bencher) {
    let f = Fmu::open(&fmu("feedthrough", 2)).expect("opens");
    let md = &f.md;
    let lib = f.library(Kind::CoSimulation, false).expect("binary");
    let ins = VarSet::new(md, &md.inputs());
    let outs = VarSet::new(md, &md.output_vars());
    b.bench_local(|| {
        let mut i = Instance::new(md, &lib, &f.resources(), Kind::CoSimulation, "bench", 8)
            .expect("instance");
        i.enter_initialization(0.0, None, None).expect("init");
        i.exit_initialization().expect("init");
        let mut y = [0.0; 2];
        for k in 0..STEPS {
            i.set(&ins, &[1.5]).expect("set");
            i.do_step(k as f64 * 1e-3, 1e-3).expect("step");
            i.get(&outs, &mut y).expect("get");
            black_box(&y);
        }
    });
}

/// Van der Pol (mu = 1, x0 = (2, 0)), model exchange, 0–20 s, output every 0.01 s, ode45 at rtol 1e-6,
/// atol 1e-8.
#[divan::bench(sample_count = 20)]
fn vanderpol_me_20s(b: Bencher) {
    let block =
        FmuBlock::open(&fmu("vanderpol", 2), Some(Kind::ModelExchange), &[], None).expect("opens");
    let mut bld = DiagramBuilder::new();
    bld.add("v", Box::new(block));
    bld.log(glide_core::Endpoint::parse("v.x0").expect("parses"));
    bld.log(glide_core::Endpoint::parse("v.x1").expect("parses"));
    let model = bld.compile().expect("compiles");
    let opts = SimOptions {
        start_time: 0.0,
        stop_time: 20.0,
        solver: SolverOptions {
            method: Method::Ode45,
            rel_tol: 1e-6,
            abs_tol: 1e-8,
            ..Default::default()
        },
        output_interval: Some(0.01),
    };
    let mut ctx = Context::new(&model);
    b.bench_local(|| {
        let out = simulate(&model, &mut ctx, &opts, &mut ());
        assert!(out.error.is_none());
    });
}
