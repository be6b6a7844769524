//! Runs 1 s of the Isoglide3 mechanism at a 1 ms rk4 step (the `ig3_10s_rk4_1ms` benchmark's model), for
//! profilers (`valgrind --tool=callgrind`, `perf`); `--seconds T` changes the simulated time.

use glide_core::{Context, Method, SimOptions, SolverOptions, simulate};

fn main() {
    let secs: f64 = std::env::args()
        .skip_while(|a| a != "--seconds")
        .nth(1)
        .map_or(1.0, |s| s.parse().expect("--seconds T"));
    let mut reg = glide_core::Registry::new();
    glide_blocks::register(&mut reg).expect("register");
    glide_multibody::block::register(&mut reg).expect("register");
    glide_ig3::blocks::register(&mut reg).expect("register");
    let l = glide_diagram::load_str(
        "ig3_hold.ron",
        glide_bench::IG3_HOLD,
        std::path::Path::new("."),
        &reg,
        &glide_diagram::LoadOptions::default(),
    )
    .expect("loads");
    let opts = SimOptions {
        start_time: 0.0,
        stop_time: secs,
        solver: SolverOptions {
            method: Method::Rk4,
            step: Some(1e-3),
            ..Default::default()
        },
        output_interval: Some(0.01),
    };
    let mut ctx = Context::new(&l.model);
    let t = std::time::Instant::now();
    let out = simulate(&l.model, &mut ctx, &opts, &mut ());
    assert!(out.is_ok());
    println!("{:.3} ms for {secs} s", t.elapsed().as_secs_f64() * 1e3);
}
