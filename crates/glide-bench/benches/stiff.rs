//! Stiff-solver benchmarks (divan): each problem of the stiff test set (HIRES, ROBER, VDPOL, VDPOL6,
//! OREGO) under ode15s at rtol 1e-6, the run alone (the model compiled once).
//!
//! Run with `cargo bench -p glide-bench --bench stiff`; the work and accuracy behind these times, next
//! to SciPy's and CVODE's, come from `scripts/stiff-reference.sh` (docs/PERFORMANCE.md).

use divan::{Bencher, black_box};
use glide_bench::stiff::{PROBLEMS, options};
use glide_core::harness::ode_model;
use glide_core::{Context, Method, simulate};

fn main() {
    divan::main();
}

#[divan::bench(args = ["HIRES", "ROBER", "VDPOL", "VDPOL6", "OREGO"])]
fn ode15s_rtol_1e_6(bencher: Bencher, name: &str) {
    let p = PROBLEMS
        .iter()
        .find(|p| p.name == name)
        .expect("a problem of the set");
    let model = ode_model(p.y0, p.f).expect("compiles");
    let mut ctx = Context::new(&model);
    let opts = options(p, Method::Ode15s, 1e-6);
    bencher.bench_local(|| {
        let out = simulate(&model, &mut ctx, black_box(&opts), &mut ());
        assert!(out.is_ok());
    });
}
