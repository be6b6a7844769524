//! Isoglide3 benchmarks (divan): inverse kinematics of one pose with all six angles, the margins alone, and
//! the 1 cm workspace grid over the default design's 1 m stroke cube.
//!
//! Run with `cargo bench -p glide-bench --bench ig3`. Results: docs/PERFORMANCE.md.

use divan::{Bencher, black_box};
use glide_ig3::workspace::Workspace;
use glide_ig3::{Robot, ik, margins};

fn main() {
    divan::main();
}

/// One IK solve (three legs, reach and stroke checks, six angles, margins) at a point of the paper's circle.
#[divan::bench]
fn ik_one_pose(b: Bencher) {
    let r = Robot::default();
    b.bench_local(|| ik(&r, black_box([0.62, 0.41, 0.35])).expect("reachable"));
}

/// Margins only (no trigonometry), as the workspace grid uses them.
#[divan::bench]
fn margins_one_pose(b: Bencher) {
    let r = Robot::default();
    b.bench_local(|| margins(&r, black_box([0.62, 0.41, 0.35])));
}

/// 100 x 100 x 100 cells of 1 cm, margin threshold 0.2, on all threads (rayon), plus the volume count.
#[divan::bench(sample_count = 20)]
fn workspace_1cm_grid_1m_cube() -> f64 {
    let r = Robot::default();
    Workspace::compute(&r, black_box(0.01), 0.2).volume()
}
