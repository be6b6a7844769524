//! Using Glide from Rust: load a diagram file, change a parameter by name, and run several cases of one
//! compiled model in parallel, each in its own context.
//!
//! `cargo run --release --example parallel_runs`

use std::path::Path;

use glide::core::{Context, simulate};
use glide::diagram::{LoadOptions, load_file};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let reg = glide::registry().unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams/pi_first_order.ron");
    let loaded = load_file(&path, &reg, &LoadOptions::default()).map_err(|e| e.render())?;
    let model = &loaded.model;
    println!("tunable parameters: {}", model.param_names().join(", "));

    // One compiled model, four proportional gains, four threads, four contexts.
    let gains = [0.5, 1.0, 2.0, 4.0];
    let results: Vec<(f64, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = gains
            .iter()
            .map(|&kp| {
                s.spawn(move || {
                    let mut ctx = Context::new(model);
                    ctx.set_param(model, "kp.k", &[kp]).expect("kp.k exists");
                    let out = simulate(model, &mut ctx, &loaded.options, &mut ());
                    assert!(out.is_ok(), "{:?}", out.error);
                    // Output 0.5 s after the step, when the loop is still settling.
                    let rec = ctx.recording();
                    let y = rec.column("plant.y[0]").expect("logged by the scope");
                    let i = rec
                        .times()
                        .iter()
                        .position(|&t| t >= 1.5)
                        .expect("grid reaches 1.5 s");
                    (kp, y[i])
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("run"))
            .collect()
    });
    for (kp, y) in results {
        println!("kp = {kp:>4}: y(1.5 s) = {y:.6}");
    }
    Ok(())
}
