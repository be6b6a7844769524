//! Runs the 100-block benchmark model once (10 s at 1 ms, Euler), for profilers.

use glide_bench::{fixed, mixed_100};
use glide_core::{Context, Method, simulate};

fn main() {
    let model = mixed_100();
    let mut ctx = Context::new(&model);
    let t = std::time::Instant::now();
    let out = simulate(
        &model,
        &mut ctx,
        &fixed(Method::Euler, 1e-3, 10.0, 1e-3),
        &mut (),
    );
    assert!(out.is_ok());
    println!("{:.3} ms", t.elapsed().as_secs_f64() * 1e3);
}
