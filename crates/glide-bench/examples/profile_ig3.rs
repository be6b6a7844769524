//! Runs the Isoglide3 for profilers (`valgrind --tool=callgrind`, `perf`): by default 1 s of the
//! `ig3_10s_rk4_1ms` benchmark's model (the mechanism in motion, 1 ms rk4); `--seconds T` changes the
//! simulated time, `--diagram FILE` runs a diagram file instead (e.g. `diagrams/isoglide3_circle.ron`), and
//! `--method NAME` changes the fixed-step method (`euler` for a one-evaluation step, as in MuJoCo's default), and
//! `--all-joints` runs the benchmark's model that reads the sliders from every joint's outputs
//! (`ig3_10s_rk4_1ms_all_joints`).

use glide_core::{Context, Method, SimOptions, SolverOptions, simulate};

fn arg(name: &str) -> Option<String> {
    std::env::args().skip_while(|a| a != name).nth(1)
}

fn main() {
    let secs: f64 = arg("--seconds").map_or(1.0, |s| s.parse().expect("--seconds T"));
    let mut reg = glide_core::Registry::new();
    glide_blocks::register(&mut reg).expect("register");
    glide_multibody::block::register(&mut reg).expect("register");
    glide_ig3::blocks::register(&mut reg).expect("register");
    glide_anim::register(&mut reg, Some(glide_ig3::blocks::drawn_mechanism)).expect("register");
    let opts = glide_diagram::LoadOptions::default();
    let (l, mut sim) = match arg("--diagram") {
        Some(path) => {
            let l =
                glide_diagram::load_file(std::path::Path::new(&path), &reg, &opts).expect("loads");
            let mut o = l.options;
            o.stop_time = o.start_time + secs;
            (l, o)
        }
        None => {
            let all = std::env::args().any(|a| a == "--all-joints");
            let text = if all {
                glide_bench::ig3_motion_all_joints()
            } else {
                glide_bench::IG3_MOTION.to_string()
            };
            let l = glide_diagram::load_str(
                "ig3_motion.ron",
                &text,
                std::path::Path::new("."),
                &reg,
                &opts,
            )
            .expect("loads");
            let o = SimOptions {
                start_time: 0.0,
                stop_time: secs,
                solver: SolverOptions {
                    method: Method::Rk4,
                    step: Some(1e-3),
                    ..Default::default()
                },
                output_interval: Some(0.01),
            };
            (l, o)
        }
    };
    sim.stop_time = sim.start_time + secs;
    if let Some(m) = arg("--method") {
        sim.solver.method = m
            .parse()
            .expect("--method euler|heun|ode3|kutta3|rk4|ode23|ode45");
    }
    let mut ctx = Context::new(&l.model);
    let t = std::time::Instant::now();
    let out = simulate(&l.model, &mut ctx, &sim, &mut ());
    assert!(out.is_ok());
    println!("{:.3} ms for {secs} s", t.elapsed().as_secs_f64() * 1e3);
}
