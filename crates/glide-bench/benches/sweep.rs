//! Sweep benchmarks (divan): 200 cases of `diagrams/pi_first_order.ron` on 1 and 2 threads, and the
//! per-case overhead (context creation and parameter setting, no recompilation).
//!
//! Run with `cargo bench -p glide-bench --bench sweep`. Results: docs/PERFORMANCE.md.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use divan::{Bencher, black_box};
use glide_core::{Context, Model, Registry, SimOptions, simulate};
use glide_diagram::{LoadOptions, load_file};
use glide_sweep::{Axis, Counters, Metric, Mode, Sweep, cases};

fn main() {
    divan::main();
}

/// The PI diagram as the CLI loads it.
fn pi_diagram() -> (Model, SimOptions) {
    let mut reg = Registry::new();
    glide_blocks::register(&mut reg).expect("register");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../diagrams/pi_first_order.ron");
    let loaded = load_file(&path, &reg, &LoadOptions::default()).expect("load");
    (loaded.model, loaded.options)
}

fn sweep(model: &Model, options: SimOptions) -> (Sweep<'_>, Vec<Vec<f64>>) {
    // 20 × 10 = 200 cases, with the metrics a tuning run would use.
    let axes = vec![
        Axis::parse("kp.k=0.2:4:0.2").expect("axis"),
        Axis::parse("ki.k=0.2:2:0.2").expect("axis"),
    ];
    let all = cases(&axes, Mode::Grid).expect("cases");
    assert_eq!(all.len(), 200);
    let metrics = ["e=rms(plant.y)", "peak=max(abs(u.y))", "y=final(plant.y)"]
        .iter()
        .map(|m| Metric::parse(m).expect("metric"))
        .collect();
    (
        Sweep {
            model,
            options,
            axes,
            metrics,
            seed: 0,
        },
        all,
    )
}

/// 200 cases (each 10 000 rk4 steps), on 1 or 2 worker threads. Throughput ratio = time(1) / time(2).
#[divan::bench(args = [1, 2], sample_count = 30, sample_size = 1)]
fn sweep_200_cases(bencher: Bencher, jobs: usize) {
    let (model, options) = pi_diagram();
    let (s, all) = sweep(&model, options);
    bencher.bench_local(|| {
        let (cancel, counts) = (AtomicBool::new(false), Counters::default());
        let r = s
            .run(&all, 0..all.len(), jobs, &cancel, &counts, None)
            .expect("run");
        assert_eq!(r.len(), 200);
    });
}

/// Per-case overhead: what a case costs besides its simulation, i.e. the same 200-case sweep with the stop
/// time equal to the start time (context creation, parameter setting, seeds, metric evaluation), per case.
#[divan::bench(sample_count = 20)]
fn per_case_overhead_200_empty_cases(bencher: Bencher) {
    let (model, mut options) = pi_diagram();
    options.stop_time = options.start_time;
    let (s, all) = sweep(&model, options);
    bencher.bench_local(|| {
        let (cancel, counts) = (AtomicBool::new(false), Counters::default());
        let r = s
            .run(&all, 0..all.len(), 1, &cancel, &counts, None)
            .expect("run");
        assert_eq!(r.len(), 200);
    });
}

/// Context creation alone for the PI diagram (every buffer and the recording reserved).
#[divan::bench]
fn context_new(bencher: Bencher) {
    let (model, _) = pi_diagram();
    bencher.bench_local(|| black_box(Context::new(&model)));
}

/// Compiling the diagram from its file, for comparison: what a sweep saves per case by not recompiling.
#[divan::bench(sample_count = 20)]
fn load_and_compile(bencher: Bencher) {
    let mut reg = Registry::new();
    glide_blocks::register(&mut reg).expect("register");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../diagrams/pi_first_order.ron");
    bencher.bench_local(|| {
        black_box(load_file(&path, &reg, &LoadOptions::default()).expect("load"));
    });
}

/// The machine's own parallel ceiling, for reading the ratio above: the same 200 simulations with no sweep
/// machinery, split over `threads` plain threads, each reusing one context.
#[divan::bench(args = [1, 2], sample_count = 30, sample_size = 1)]
fn ceiling_200_bare_runs(bencher: Bencher, threads: usize) {
    let (model, options) = pi_diagram();
    bencher.bench_local(|| {
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    let mut ctx = Context::new(&model);
                    for _ in 0..200 / threads {
                        assert!(simulate(&model, &mut ctx, &options, &mut ()).is_ok());
                    }
                });
            }
        });
    });
}
