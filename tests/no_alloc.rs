//! The simulation step loop does not allocate: counted with a global allocator wrapper (per thread, so other
//! tests running in parallel do not disturb the count).
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use glide::core::{Context, simulate};
use glide::diagram::{LoadOptions, load_file};

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged; only counts calls on the current thread.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocs() -> u64 {
    ALLOCS.with(Cell::get)
}

#[test]
fn simulating_allocates_nothing_per_step() {
    let reg = glide::registry().unwrap();
    // Fixed and variable steps (pi_first_order.ron on the inline step loop), sample hits at two rates, time
    // events, zero crossings with state resets, closed-loop mechanisms (their loop-closure solves and
    // dynamics; rssr.ron with ball joints).
    for name in [
        "pi_first_order.ron",
        "multirate.ron",
        "bouncing_ball.ron",
        "pi_subsystem.ron",
        "four_bar.ron",
        "rssr.ron",
        "isoglide3_pd.ron",
        "isoglide3_circle_ctc.ron",
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("diagrams")
            .join(name);
        let l = load_file(&path, &reg, &LoadOptions::default()).unwrap();
        // At most 2 s of each (the mechanism diagrams are slow in a debug build).
        let mut opts = l.options;
        opts.stop_time = opts.stop_time.min(2.0);
        // A reused context: the second run of the same length allocates nothing at all.
        let mut ctx = Context::new(&l.model);
        assert!(simulate(&l.model, &mut ctx, &opts, &mut ()).is_ok());
        let before = allocs();
        let out = simulate(&l.model, &mut ctx, &opts, &mut ());
        assert!(out.is_ok() && out.stats.steps > 10);
        assert_eq!(
            allocs() - before,
            0,
            "{name}: allocations in a run on a reused context"
        );
        // A fresh context: what a run allocates (the recording's reservation) does not depend on how many
        // steps it takes.
        let count = |stop: f64| {
            let mut o = l.options;
            o.stop_time = stop;
            o.output_interval = Some(stop / 100.0);
            let mut ctx = Context::new(&l.model);
            let before = allocs();
            let out = simulate(&l.model, &mut ctx, &o, &mut ());
            assert!(out.is_ok());
            (allocs() - before, out.stats.steps)
        };
        let (a1, s1) = count(0.5);
        let (a2, s2) = count(2.0);
        assert!(s2 > s1, "{name}: the longer run takes more steps");
        assert_eq!(a1, a2, "{name}: allocations grow with the number of steps");
    }
}

#[test]
fn fmu_blocks_allocate_nothing_per_step() {
    // An FMU's instance is created (and allocated) when a run starts; its steps allocate nothing: runs of
    // 0.5 s and 2 s allocate the same. Model exchange with events (bouncing ball, stair) and co-simulation.
    let reg = glide::registry().unwrap();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-noalloc-fmu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (model, iface, solver) in [
        (
            "bouncingball",
            "ModelExchange",
            "(method: \"ode45\", rel_tol: 1e-8, abs_tol: 1e-10)",
        ),
        (
            "stair",
            "ModelExchange",
            "(method: \"ode45\", max_step: 0.01)",
        ),
        ("vanderpol", "CoSimulation", "(method: \"rk4\", step: 0.01)"),
    ] {
        for v in [2, 3] {
            let f = dir.join(format!("{model}{v}.ron"));
            let fmu = glide_fmi_testfmus::fmu(model, v);
            let outs = if model == "stair" {
                "\"m.y\", \"m.count\""
            } else if model == "bouncingball" {
                "\"m.h\""
            } else {
                "\"m.x0\""
            };
            std::fs::write(
                &f,
                format!(
                    "Diagram(stop_time: 2.0, solver: {solver}, blocks: {{ \"m\": Fmu(path: {:?}, interface: \"{iface}\") }}, connections: [], log: [{outs}])",
                    fmu.display().to_string()
                ),
            )
            .unwrap();
            let l = load_file(&f, &reg, &LoadOptions::default()).unwrap();
            let count = |stop: f64| {
                let mut o = l.options;
                o.stop_time = stop;
                o.output_interval = Some(0.01);
                let mut ctx = Context::new(&l.model);
                let before = allocs();
                let out = simulate(&l.model, &mut ctx, &o, &mut ());
                assert!(out.is_ok(), "{model} FMI {v}: {:?}", out.error);
                (allocs() - before, out.stats.steps)
            };
            // (A first run grows the block's instance table once.)
            count(0.1);
            let (a1, s1) = count(0.5);
            let (a2, s2) = count(2.0);
            assert!(
                s2 > s1,
                "{model}: the longer run takes more steps ({s1} vs {s2})"
            );
            assert_eq!(
                a1, a2,
                "{model} FMI {v}: allocations grow with the number of steps"
            );
        }
    }
}
