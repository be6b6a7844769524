//! Runs the PI-loop benchmark model repeatedly, for profilers (`valgrind --tool=callgrind`, `perf`).

use glide_bench::{fixed, pi_loop};
use glide_core::{Context, Method, simulate};

fn main() {
    let method: Method = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "euler".into())
        .parse()
        .expect("method");
    let model = pi_loop();
    let mut ctx = Context::new(&model);
    let opts = fixed(method, 1e-3, 10.0, 1e-3);
    let t = std::time::Instant::now();
    for _ in 0..20 {
        let out = simulate(&model, &mut ctx, &opts, &mut ());
        assert!(out.is_ok());
    }
    println!("{:.3} ms per run", t.elapsed().as_secs_f64() * 1e3 / 20.0);
}
