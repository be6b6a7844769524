//! Shared fixtures for the Glide benchmarks: the models the issues' performance targets are stated for.

use glide_blocks::continuous::Integrator;
use glide_blocks::math::{Gain, Sum};
use glide_blocks::sources::Step;
use glide_core::{DiagramBuilder, Method, Model, SampleTime, SimOptions, SolverOptions};

/// A chain `x -> gain_1 -> ... -> gain_n -> x` of `n` Gain blocks closing a loop over one Integrator
/// (`x' = -x`: the first gain is -1, the others 1).
pub fn gain_chain(n: usize) -> Model {
    let mut b = DiagramBuilder::new();
    b.add("x", Box::new(Integrator::new(1.0)));
    for i in 0..n {
        b.add(
            format!("g{i}"),
            Box::new(Gain::scalar(if i == 0 { -1.0 } else { 1.0 })),
        );
    }
    b.connect_str("x", "g0").expect("endpoint");
    for i in 1..n {
        b.connect_str(&format!("g{}", i - 1), &format!("g{i}"))
            .expect("endpoint");
    }
    b.connect_str(&format!("g{}", n - 1), "x")
        .expect("endpoint");
    b.compile().expect("gain chain compiles")
}

/// The PI loop: Step -> Sum -> PI (Gain + Gain/Integrator) -> plant 0.5/(2s+1) built from
/// Gain, Sum and Integrator, with the plant output fed back.
pub fn pi_loop() -> Model {
    let mut b = DiagramBuilder::new();
    let inh = SampleTime::Inherited;
    b.add(
        "ref",
        Box::new(Step {
            time: 1.0,
            before: vec![0.0],
            after: vec![1.0],
            sample_time: SampleTime::Continuous,
        }),
    );
    b.add(
        "err",
        Box::new(Sum {
            signs: vec![1.0, -1.0],
            sample_time: inh,
        }),
    );
    b.add("kp", Box::new(Gain::scalar(2.0)));
    b.add("ki", Box::new(Gain::scalar(1.0)));
    b.add("int", Box::new(Integrator::new(0.0)));
    b.add(
        "u",
        Box::new(Sum {
            signs: vec![1.0, 1.0],
            sample_time: inh,
        }),
    );
    b.add("pin", Box::new(Gain::scalar(0.5)));
    b.add(
        "psum",
        Box::new(Sum {
            signs: vec![1.0, -1.0],
            sample_time: inh,
        }),
    );
    b.add("ptau", Box::new(Gain::scalar(0.5)));
    b.add("plant", Box::new(Integrator::new(0.0)));
    for (s, d) in [
        ("ref", "err.in1"),
        ("plant", "err.in2"),
        ("err", "kp"),
        ("err", "ki"),
        ("ki", "int"),
        ("kp", "u.in1"),
        ("int", "u.in2"),
        ("u", "pin"),
        ("pin", "psum.in1"),
        ("plant", "psum.in2"),
        ("psum", "ptau"),
        ("ptau", "plant"),
    ] {
        b.connect_str(s, d).expect("endpoint");
    }
    b.log(glide_core::Endpoint::parse("plant.y").expect("endpoint"));
    b.compile().expect("PI loop compiles")
}

/// Fixed-step options over `[0, stop]` with step `h`, logging every `interval`.
pub fn fixed(method: Method, h: f64, stop: f64, interval: f64) -> SimOptions {
    SimOptions {
        start_time: 0.0,
        stop_time: stop,
        solver: SolverOptions {
            method,
            step: Some(h),
            ..Default::default()
        },
        output_interval: Some(interval),
    }
}
