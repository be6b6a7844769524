//! Engine benchmarks (divan): per-block overhead on a Gain chain and the PI loop of the engine-core issue.
//!
//! Run with `cargo bench -p glide-bench`. Results and how to read them: docs/PERFORMANCE.md.

use divan::{Bencher, black_box};
use glide_bench::{fixed, gain_chain, mixed_100, pi_loop};
use glide_core::{Context, Method, simulate};

fn main() {
    divan::main();
}

/// 100 rk4 steps of a chain of N gains and an integrator. Block evaluations per step: 4 output passes
/// (3 stages and the step end) over N + 1 blocks, so ns per block evaluation = time / (400 (N + 1)).
#[divan::bench(args = [10, 100, 1000, 10000])]
fn gain_chain_rk4_100_steps(bencher: Bencher, n: usize) {
    let model = gain_chain(n);
    let mut ctx = Context::new(&model);
    let opts = fixed(Method::Rk4, 1e-3, 0.1, 0.1);
    bencher.bench_local(|| {
        let out = simulate(&model, &mut ctx, black_box(&opts), &mut ());
        assert!(out.is_ok());
    });
}

/// The PI loop, 10 s at a 1 ms fixed step (10 000 steps), logging the plant output every step.
#[divan::bench(args = ["euler", "rk4"])]
fn pi_loop_10s_at_1ms(bencher: Bencher, method: &str) {
    let model = pi_loop();
    let mut ctx = Context::new(&model);
    let m: Method = method.parse().expect("method");
    let opts = fixed(m, 1e-3, 10.0, 1e-3);
    bencher.bench_local(|| {
        let out = simulate(&model, &mut ctx, black_box(&opts), &mut ());
        assert!(out.is_ok());
    });
}

/// 100 mixed library blocks (20 PID loops), 10 s at a 1 ms fixed step, nothing logged but the grid time.
#[divan::bench(args = ["euler", "rk4"])]
fn mixed_100_blocks_10s_at_1ms(bencher: Bencher, method: &str) {
    let model = mixed_100();
    let mut ctx = Context::new(&model);
    let m: Method = method.parse().expect("method");
    let opts = fixed(m, 1e-3, 10.0, 1e-3);
    bencher.bench_local(|| {
        let out = simulate(&model, &mut ctx, black_box(&opts), &mut ());
        assert!(out.is_ok());
    });
}
