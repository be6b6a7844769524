//! Engine benchmarks (divan): per-block overhead on a Gain chain, the PI loop of the engine-core issue, the
//! 100 mixed blocks, and loading a long diagram.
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
    // Every block inline (the PIDs too) and nothing at major steps: fixed steps take the inline step loop.
    assert!(model.inline_step_loop());
    let mut ctx = Context::new(&model);
    let m: Method = method.parse().expect("method");
    let opts = fixed(m, 1e-3, 10.0, 1e-3);
    bencher.bench_local(|| {
        let out = simulate(&model, &mut ctx, black_box(&opts), &mut ());
        assert!(out.is_ok());
    });
}

/// A RON diagram of an integrator and a loop of N gains (what a generated or imported model looks like).
fn gain_chain_ron(n: usize) -> String {
    let mut s = String::from(
        "Diagram(name: \"chain\", stop_time: 0.1, solver: (method: \"rk4\", step: 0.001),\n blocks: {\n  \"x\": Integrator(initial: 1.0),\n",
    );
    for i in 0..n {
        s += &format!(
            "  \"g{i}\": Gain(k: {}),\n",
            if i == 0 { -1.0 } else { 1.0 }
        );
    }
    s += " },\n connections: [(\"x\", \"g0\"), ";
    for i in 1..n {
        s += &format!("(\"g{}\", \"g{i}\"), ", i - 1);
    }
    s += &format!("(\"g{}\", \"x\")],\n log: [\"x.y\"])\n", n - 1);
    s
}

/// Loading (parse, flatten, compile) that diagram from RON text: linear in N.
#[divan::bench(args = [1000, 10000])]
fn load_gain_chain_ron(bencher: Bencher, n: usize) {
    let text = gain_chain_ron(n);
    let mut reg = glide_core::Registry::new();
    glide_blocks::register(&mut reg).expect("register");
    let opts = glide_diagram::LoadOptions::default();
    bencher.bench_local(|| {
        let l = glide_diagram::load_str(
            "chain.ron",
            black_box(&text),
            std::path::Path::new("."),
            &reg,
            &opts,
        )
        .expect("loads");
        assert_eq!(l.model.len(), n + 1);
    });
}
