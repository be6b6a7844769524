//! Runs one of the engine benchmarks' models for profilers (`valgrind --tool=callgrind`, `perf`):
//! `profile_engine [--model pi|mixed|chain] [--n N] [--method euler|rk4] [--seconds T]` (default: the PI
//! loop, Euler, 10 s at 1 ms, logging every step as the benchmark does).

use glide_core::{Context, Method, simulate};

fn arg(name: &str) -> Option<String> {
    std::env::args().skip_while(|a| a != name).nth(1)
}

fn main() {
    let secs: f64 = arg("--seconds").map_or(10.0, |s| s.parse().expect("--seconds T"));
    let method: Method = arg("--method")
        .unwrap_or_else(|| "euler".into())
        .parse()
        .expect("--method");
    let (model, interval) = match arg("--model").as_deref().unwrap_or("pi") {
        "pi" => (glide_bench::pi_loop(), 1e-3),
        "mixed" => (glide_bench::mixed_100(), 1e-3),
        "chain" => {
            let n = arg("--n").map_or(100, |s| s.parse().expect("--n N"));
            (glide_bench::gain_chain(n), secs)
        }
        other => panic!("unknown model {other}"),
    };
    let opts = glide_bench::fixed(method, 1e-3, secs, interval);
    let mut ctx = Context::new(&model);
    let t = std::time::Instant::now();
    let out = simulate(&model, &mut ctx, &opts, &mut ());
    assert!(out.is_ok());
    println!(
        "{:.3} ms for {secs} s ({} steps)",
        t.elapsed().as_secs_f64() * 1e3,
        out.stats.steps
    );
}
