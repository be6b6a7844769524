//! Engine specification tests: solver orders, tolerances, sample hits, zero crossings, parameters and
//! concurrent runs, each against an independent value (analytic solutions, hand-counted times, sequential runs).

use std::path::Path;
use std::sync::{Arc, Mutex};

use glide::core::{
    Block, BlockError, Context, Cx, DiagramBuilder, Event, Interface, Layout, Method, Model,
    Outputs, PortDecl, SampleTime, SimOptions, SolverOptions, StateMut, Width, ZcDirection,
    simulate,
};
use glide::diagram::{LoadOptions, Loaded, load_file};

fn load(name: &str) -> Loaded {
    let reg = glide::registry().unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("diagrams")
        .join(name);
    load_file(&path, &reg, &LoadOptions::default()).unwrap_or_else(|e| panic!("{}", e.render()))
}

fn fixed(method: Method, h: f64, stop: f64) -> SimOptions {
    SimOptions {
        start_time: 0.0,
        stop_time: stop,
        solver: SolverOptions {
            method,
            step: Some(h),
            ..Default::default()
        },
        output_interval: Some(h),
    }
}

/// Max error over [0, 1.25] of the oscillator x'' = -(2 pi)^2 x, x(0) = 1 against x(t) = cos(2 pi t).
fn oscillator_error(l: &Loaded, method: Method, h: f64) -> f64 {
    let mut ctx = Context::new(&l.model);
    let mut o = fixed(method, h, 1.25);
    o.output_interval = Some(0.0625);
    let out = simulate(&l.model, &mut ctx, &o, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let rec = ctx.recording();
    let x = rec.column("x.y[0]").unwrap();
    rec.times()
        .iter()
        .zip(&x)
        .map(|(&t, &xi)| (xi - (2.0 * std::f64::consts::PI * t).cos()).abs())
        .fold(0.0, f64::max)
}

#[test]
fn fixed_step_orders_of_accuracy_on_the_harmonic_oscillator() {
    // The order p follows from the errors at h and h/2: p = log2(e(h) / e(h/2)). Theory: euler 1, heun 2,
    // ode3 and kutta3 3, rk4 4.
    let l = load("harmonic_oscillator.ron");
    let p = |m, h: f64| (oscillator_error(&l, m, h) / oscillator_error(&l, m, h / 2.0)).log2();
    let euler = p(Method::Euler, 1e-4);
    let heun = p(Method::Heun, 1e-3);
    let ode3 = p(Method::Ode3, 4e-3);
    let kutta3 = p(Method::Kutta3, 4e-3);
    let rk4 = p(Method::Rk4, 2e-2);
    assert!((euler - 1.0).abs() < 0.2, "euler order {euler}");
    assert!((heun - 2.0).abs() < 0.2, "heun order {heun}");
    assert!((ode3 - 3.0).abs() < 0.2, "ode3 order {ode3}");
    assert!((kutta3 - 3.0).abs() < 0.2, "kutta3 order {kutta3}");
    assert!((rk4 - 4.0).abs() < 0.2, "rk4 order {rk4}");
}

/// Max error on the output grid of `column` against `exact(t)`, with the stats.
fn variable_run(
    l: &Loaded,
    method: Method,
    rtol: f64,
    stop: f64,
    column: &str,
    exact: &dyn Fn(f64) -> f64,
) -> (f64, glide::core::RunStats) {
    let mut ctx = Context::new(&l.model);
    let mut o = l.options;
    o.stop_time = stop;
    o.solver = SolverOptions {
        method,
        rel_tol: rtol,
        abs_tol: rtol * 1e-3,
        ..Default::default()
    };
    let out = simulate(&l.model, &mut ctx, &o, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let rec = ctx.recording();
    let col = rec.column(column).unwrap();
    let err = rec
        .times()
        .iter()
        .zip(&col)
        .map(|(&t, &y)| (y - exact(t)).abs())
        .fold(0.0, f64::max);
    (err, out.stats)
}

#[test]
fn variable_step_solvers_meet_their_tolerance() {
    // Exponential decay x' = -x, x(0) = 1 (exact e^-t) over 5 s, and the oscillator (exact cos(2 pi t)) over
    // one period. The local error per step is controlled to rel_tol; the global error on the dense-output grid
    // must stay within 10 x rel_tol (both solutions have amplitude 1). The oscillator's phase error grows
    // linearly in time (measured: ode23 about 4 rel_tol per period, ode45 below 1 rel_tol), hence one period.
    let mut b = DiagramBuilder::new();
    b.add("neg", Box::new(glide::blocks::math::Gain::scalar(-1.0)));
    b.add(
        "x",
        Box::new(glide::blocks::continuous::Integrator::new(1.0)),
    );
    b.connect_str("x", "neg").unwrap();
    b.connect_str("neg", "x").unwrap();
    b.log(glide::core::Endpoint::parse("x.y").unwrap());
    let decay = Loaded {
        model: b.compile().unwrap(),
        options: SimOptions {
            stop_time: 5.0,
            output_interval: Some(0.01),
            ..Default::default()
        },
        name: "decay".into(),
        blocks: vec![],
        links: vec![],
        sources: Default::default(),
    };
    let osc = load("harmonic_oscillator.ron");
    let w = 2.0 * std::f64::consts::PI;
    for method in [Method::Ode23, Method::Ode45] {
        for rtol in [1e-4, 1e-7] {
            let (e1, _) = variable_run(&decay, method, rtol, 5.0, "x.y[0]", &|t| (-t).exp());
            let (e2, s) = variable_run(&osc, method, rtol, 1.0, "x.y[0]", &|t| (w * t).cos());
            assert!(e1 <= 10.0 * rtol, "{method} rtol {rtol}: decay error {e1}");
            assert!(
                e2 <= 10.0 * rtol,
                "{method} rtol {rtol}: oscillator error {e2}"
            );
            let stages = if method == Method::Ode45 { 7 } else { 4 };
            assert_eq!(s.rhs_evals, s.steps + (s.steps + s.rejected) * (stages - 1));
        }
        // A first step of half a period cannot meet the tolerance: it must be rejected and counted, and each
        // attempt costs stages - 1 derivative evaluations besides the one at the step start.
        let mut ctx = Context::new(&osc.model);
        let mut o = osc.options;
        o.stop_time = 1.0;
        o.solver = SolverOptions {
            method,
            rel_tol: 1e-6,
            abs_tol: 1e-9,
            initial_step: Some(0.5),
            max_step: Some(1.0),
            ..Default::default()
        };
        let s = simulate(&osc.model, &mut ctx, &o, &mut ()).stats;
        assert!(s.rejected >= 1, "{method}: no rejected step");
        let stages = if method == Method::Ode45 { 7 } else { 4 };
        assert_eq!(s.rhs_evals, s.steps + (s.steps + s.rejected) * (stages - 1));
    }
}

/// Records the time of every discrete update it gets.
#[derive(Debug)]
struct HitRecorder {
    st: SampleTime,
    times: Arc<Mutex<Vec<f64>>>,
}

impl Block for HitRecorder {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![PortDecl::input("u", Width::Fixed(1), false)],
            vec![PortDecl::output("y", Width::Fixed(1))],
        )
        .sample_time(self.st)
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1]).discrete("n", 1))
    }
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0)[0] = cx.xd()[0];
        Ok(())
    }
    fn update(&self, cx: &Cx<'_>, xd: &mut [f64]) -> Result<(), BlockError> {
        self.times.lock().unwrap().push(cx.t());
        xd[0] += 1.0;
        Ok(())
    }
}

#[test]
fn discrete_updates_happen_exactly_at_their_sample_hits() {
    // Two rates, 1 kHz and [0.01, 0.005], alongside a continuous plant under ode45: every update time must be
    // offset + k * period, counted in ticks of the fundamental step 1 ms (so coincident hits of the two rates
    // share one time bit for bit), none missing, none extra.
    let fast = Arc::new(Mutex::new(Vec::new()));
    let slow = Arc::new(Mutex::new(Vec::new()));
    let mut b = DiagramBuilder::new();
    b.add(
        "sine",
        Box::new(glide::blocks::sources::Sine {
            amplitude: vec![1.0],
            frequency: vec![7.0],
            phase: vec![0.0],
            bias: vec![0.0],
            sample_time: SampleTime::Continuous,
        }),
    );
    b.add(
        "plant",
        Box::new(glide::blocks::continuous::Integrator::new(0.0)),
    );
    b.add(
        "fast",
        Box::new(HitRecorder {
            st: SampleTime::discrete(0.001),
            times: fast.clone(),
        }),
    );
    b.add(
        "slow",
        Box::new(HitRecorder {
            st: SampleTime::Discrete {
                period: 0.01,
                offset: 0.005,
            },
            times: slow.clone(),
        }),
    );
    b.connect_str("sine", "plant").unwrap();
    b.connect_str("plant", "fast").unwrap();
    b.connect_str("plant", "slow").unwrap();
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let o = SimOptions {
        stop_time: 1.0,
        solver: SolverOptions {
            method: Method::Ode45,
            ..Default::default()
        },
        ..Default::default()
    };
    let out = simulate(&m, &mut ctx, &o, &mut ());
    assert!(out.is_ok());
    let fast = fast.lock().unwrap();
    let slow = slow.lock().unwrap();
    assert_eq!(fast.len(), 1001, "hits at 0, 1 ms, ..., 1 s");
    for (k, &t) in fast.iter().enumerate() {
        assert_eq!(t, k as f64 * 0.001, "fast hit {k}");
    }
    assert_eq!(slow.len(), 100, "hits at 5 ms, 15 ms, ..., 995 ms");
    for (k, &t) in slow.iter().enumerate() {
        assert_eq!(t, (5 + 10 * k) as f64 * 0.001, "slow hit {k}");
        assert!(
            (t - (0.005 + k as f64 * 0.01)).abs() < 1e-15,
            "slow hit {k} is offset + k period"
        );
        assert!(
            fast.contains(&t),
            "slow hit {k} coincides with a fast hit at the same time value"
        );
    }
    // The solver took steps between hits but never across one.
    assert!(out.stats.steps >= 1000);
}

#[test]
fn a_discrete_only_diagram_runs() {
    // An accumulator y[k+1] = y[k] + 1 at 0.1 s with a fixed-step solver and no continuous state: y(t) = k
    // at t = k * 0.1 (a hand count).
    let mut b = DiagramBuilder::new();
    b.add(
        "one",
        Box::new(glide::blocks::sources::Constant {
            value: vec![1.0],
            sample_time: SampleTime::Constant,
        }),
    );
    b.add(
        "sum",
        Box::new(glide::blocks::math::Sum {
            signs: vec![1.0, 1.0],
            sample_time: SampleTime::Inherited,
        }),
    );
    b.add(
        "z",
        Box::new(glide::blocks::discrete::UnitDelay {
            initial: vec![0.0],
            sample_time: SampleTime::discrete(0.1),
        }),
    );
    b.connect_str("one", "sum.in1").unwrap();
    b.connect_str("z", "sum.in2").unwrap();
    b.connect_str("sum", "z").unwrap();
    b.log(glide::core::Endpoint::parse("z.y").unwrap());
    let m = b.compile().unwrap();
    assert_eq!(m.n_continuous_states(), 0);
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Euler, 0.1, 1.0), &mut ());
    assert!(out.is_ok());
    let y = ctx.recording().column("z.y[0]").unwrap();
    assert_eq!(y, (0..=10).map(f64::from).collect::<Vec<_>>());
}

/// Records the times at which its input crosses zero downwards.
#[derive(Debug)]
struct CrossingProbe(Arc<Mutex<Vec<f64>>>);

impl Block for CrossingProbe {
    fn interface(&self) -> Interface {
        Interface::new(vec![PortDecl::input("u", Width::Fixed(1), false)], vec![])
            .sample_time(SampleTime::Continuous)
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::default().zero_crossings([ZcDirection::Falling]))
    }
    fn outputs(&self, _: &Cx<'_>, _: &mut Outputs<'_>) -> Result<(), BlockError> {
        Ok(())
    }
    fn zero_crossings(&self, cx: &Cx<'_>, z: &mut [f64]) {
        z[0] = cx.input(0)[0];
    }
    fn event(&self, cx: &Cx<'_>, ev: &Event<'_>, _: &mut StateMut<'_>) -> Result<(), BlockError> {
        if ev.crossings[0].is_some() {
            self.0.lock().unwrap().push(cx.t());
        }
        Ok(())
    }
}

#[test]
fn bouncing_ball_bounce_times_match_the_analytic_values() {
    // Analytic: dropped from h0 = 10 m with g = 9.81, restitution e = 0.8:
    // t1 = sqrt(2 h0 / g), v1 = g t1, t(k+1) = t(k) + 2 e^k v1 / g.
    let reg = glide::registry().unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams/bouncing_ball.ron");
    let loaded = load_file(&path, &reg, &LoadOptions::default()).unwrap();
    let _ = loaded;
    // The same diagram, plus a probe watching the height, built through the core API so the probe can record.
    let text = std::fs::read_to_string(&path).unwrap();
    let l = glide::diagram::load_str(
        "bouncing_ball.ron",
        &text,
        path.parent().unwrap(),
        &reg,
        &LoadOptions::default(),
    )
    .unwrap();
    assert!(l.model.block_index("height").is_some());
    let times = Arc::new(Mutex::new(Vec::new()));
    let mut b = DiagramBuilder::new();
    b.add(
        "g",
        Box::new(glide::blocks::sources::Constant {
            value: vec![-9.81],
            sample_time: SampleTime::Constant,
        }),
    );
    b.add(
        "velocity",
        Box::new(glide::blocks::continuous::Integrator {
            initial: vec![0.0],
            upper: vec![f64::INFINITY],
            lower: vec![f64::NEG_INFINITY],
            reset: glide::blocks::continuous::Reset::Falling,
            external_ic: true,
        }),
    );
    b.add(
        "height",
        Box::new(glide::blocks::continuous::Integrator::new(10.0)),
    );
    b.add("rebound", Box::new(glide::blocks::math::Gain::scalar(-0.8)));
    b.add("probe", Box::new(CrossingProbe(times.clone())));
    for (s, d) in [
        ("g", "velocity.u"),
        ("height", "velocity.reset"),
        ("velocity", "height"),
        ("velocity", "rebound"),
        ("rebound", "velocity.x0"),
        ("height", "probe"),
    ] {
        b.connect_str(s, d).unwrap();
    }
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let o = SimOptions {
        stop_time: 9.0,
        solver: l.options.solver,
        output_interval: Some(0.01),
        ..Default::default()
    };
    let out = simulate(&m, &mut ctx, &o, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let (h0, g, e) = (10.0f64, 9.81f64, 0.8f64);
    let t1 = (2.0 * h0 / g).sqrt();
    let mut expected = vec![t1];
    for k in 1..5 {
        expected.push(expected[k - 1] + 2.0 * e.powi(k as i32) * g * t1 / g);
    }
    let got = times.lock().unwrap().clone();
    assert_eq!(got.len(), 5, "five bounces before 9 s: {got:?}");
    for (a, b) in got.iter().zip(&expected) {
        assert!((a - b).abs() < 1e-6, "bounce at {a}, analytic {b}");
    }
    assert_eq!(
        out.stats.zero_crossings, 10,
        "integrator reset and probe, five times each"
    );
}

#[test]
fn pi_loop_matches_its_analytic_closed_loop_response() {
    // kp = 2, ki = 1 cancel the pole of 0.5/(2s+1): closed loop 0.5/(s+0.5), y = 1 - exp(-0.5 (t - 1)).
    let l = load("pi_first_order.ron");
    let mut ctx = Context::new(&l.model);
    let out = simulate(&l.model, &mut ctx, &l.options, &mut ());
    assert!(out.is_ok());
    let rec = ctx.recording();
    let y = rec.column("plant.y[0]").unwrap();
    for (&t, &yi) in rec.times().iter().zip(&y) {
        let exact = if t < 1.0 {
            0.0
        } else {
            1.0 - (-0.5 * (t - 1.0)).exp()
        };
        assert!((yi - exact).abs() < 1e-9, "t = {t}: {yi} vs {exact}");
    }
    assert_eq!(out.stats.time_events, 1, "the step is a time event");
}

#[test]
fn subsystems_flatten_and_take_their_variables() {
    // Prefilter 10/(s+10) and closed loop 0.5/(s+0.5): y = 1 - (10/9.5) e^{-0.5 t'} + (0.5/9.5) e^{-10 t'},
    // t' = t - 1 (partial fractions of 5 / ((s+10)(s+0.5)) / s).
    let l = load("pi_subsystem.ron");
    assert!(
        l.model.block_index("plant/x").is_some() && l.model.block_index("prefilter/x").is_some()
    );
    let mut ctx = Context::new(&l.model);
    let out = simulate(&l.model, &mut ctx, &l.options, &mut ());
    assert!(out.is_ok());
    let rec = ctx.recording();
    let y = rec.column("plant/y.y[0]").unwrap();
    let mut worst: f64 = 0.0;
    for (&t, &yi) in rec.times().iter().zip(&y) {
        let tp = t - 1.0;
        let exact = if tp < 0.0 {
            0.0
        } else {
            1.0 - 10.0 / 9.5 * (-0.5 * tp).exp() + 0.5 / 9.5 * (-10.0 * tp).exp()
        };
        worst = worst.max((yi - exact).abs());
    }
    assert!(worst < 1e-6, "max error {worst}");
}

#[test]
fn parameters_are_set_by_name_on_the_model_and_per_context() {
    let mut l = load("pi_first_order.ron");
    assert_eq!(l.model.param("kp.k").unwrap(), &[2.0]);
    // Validation: width and block name.
    assert!(l.model.set_param("kp.k", &[1.0, 2.0]).is_err());
    assert!(l.model.set_param("nope.k", &[1.0]).is_err());
    assert!(l.model.set_param("kp.nope", &[1.0]).is_err());
    l.model.set_param("ki.k", &[0.0]).unwrap();
    // With ki = 0 the loop is proportional: steady state kp*0.5/(1 + kp*0.5) = 0.5 for kp = 2.
    let mut ctx = Context::new(&l.model);
    let mut o = l.options;
    o.stop_time = 30.0;
    simulate(&l.model, &mut ctx, &o, &mut ());
    assert!((ctx.recording().last("plant.y[0]").unwrap() - 0.5).abs() < 1e-9);
    // A per-context value overrides the model's for that run only: kp = 6 gives 3/4.
    ctx.set_param(&l.model, "kp.k", &[6.0]).unwrap();
    simulate(&l.model, &mut ctx, &o, &mut ());
    assert!((ctx.recording().last("plant.y[0]").unwrap() - 0.75).abs() < 1e-9);
    assert_eq!(l.model.param("kp.k").unwrap(), &[2.0]);
}

fn assert_send_sync<T: Send + Sync>() {}

#[test]
fn two_contexts_of_one_model_run_concurrently_and_match_sequential_runs() {
    assert_send_sync::<Model>();
    let l = load("multirate.ron");
    let model = &l.model;
    let run = |kp: f64| {
        let mut ctx = Context::new(model);
        ctx.set_param(model, "kp.k", &[kp]).unwrap();
        let out = simulate(model, &mut ctx, &l.options, &mut ());
        assert!(out.is_ok());
        ctx.take_recording()
    };
    let seq = [run(4.0), run(2.0)];
    let par = std::thread::scope(|s| {
        let a = s.spawn(|| run(4.0));
        let b = s.spawn(|| run(2.0));
        [a.join().unwrap(), b.join().unwrap()]
    });
    for (p, q) in seq.iter().zip(&par) {
        assert_eq!(p.times(), q.times());
        for i in 0..p.len() {
            assert_eq!(p.row(i), q.row(i));
        }
    }
    assert_ne!(
        seq[0].row(seq[0].len() - 1),
        seq[1].row(seq[1].len() - 1),
        "the two cases differ"
    );
}

/// Flips its own state at a time event at t = 0.5 and whenever its state crosses zero: a pathological block
/// whose events never settle.
#[derive(Debug)]
struct Flipper;

impl Block for Flipper {
    fn interface(&self) -> Interface {
        Interface::new(vec![], vec![PortDecl::output("y", Width::Fixed(1))])
            .sample_time(SampleTime::Continuous)
            .with_time_events()
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1])
            .continuous("x", 1)
            .zero_crossings([ZcDirection::Either]))
    }
    fn initialize(&self, _: &Cx<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        s.x[0] = 1.0;
        Ok(())
    }
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        y.port(0)[0] = cx.x()[0];
        Ok(())
    }
    fn zero_crossings(&self, cx: &Cx<'_>, z: &mut [f64]) {
        z[0] = cx.x()[0];
    }
    fn next_time_event(&self, cx: &Cx<'_>) -> Option<f64> {
        (cx.t() < 0.5).then_some(0.5)
    }
    fn event(&self, _: &Cx<'_>, _: &Event<'_>, s: &mut StateMut<'_>) -> Result<(), BlockError> {
        s.x[0] = -s.x[0];
        Ok(())
    }
}

#[test]
fn crossings_caused_by_events_are_handled_and_endless_iteration_is_an_error() {
    // A Step's time event switches a signal that an integrator's reset watches: the reset must fire at the
    // step time itself (event iteration), not be lost. Integrator of 1 reset at t = 1 (Step from -1 to 1):
    // its state at t = 2 is 1.
    let mut b = DiagramBuilder::new();
    b.add(
        "one",
        Box::new(glide::blocks::sources::Constant {
            value: vec![1.0],
            sample_time: SampleTime::Constant,
        }),
    );
    b.add(
        "trigger",
        Box::new(glide::blocks::sources::Step {
            time: 1.0,
            before: vec![-1.0],
            after: vec![1.0],
            sample_time: SampleTime::Continuous,
        }),
    );
    b.add(
        "int",
        Box::new(glide::blocks::continuous::Integrator {
            initial: vec![0.0],
            upper: vec![f64::INFINITY],
            lower: vec![f64::NEG_INFINITY],
            reset: glide::blocks::continuous::Reset::Rising,
            external_ic: false,
        }),
    );
    b.connect_str("one", "int.u").unwrap();
    b.connect_str("trigger", "int.reset").unwrap();
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Rk4, 0.01, 2.0), &mut ());
    assert!(out.is_ok());
    assert_eq!(out.stats.zero_crossings, 1);
    assert!(
        (ctx.continuous_states()[0] - 1.0).abs() < 1e-9,
        "{:?}",
        ctx.continuous_states()
    );
    // A block whose event handler keeps re-triggering its own crossing is stopped after 100 rounds.
    let mut b = DiagramBuilder::new();
    b.add("f", Box::new(Flipper));
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Rk4, 0.01, 1.0), &mut ());
    match out.error {
        Some(glide::core::SimError::EventIteration {
            time,
            iterations: 100,
        }) => assert_eq!(time, 0.5),
        other => panic!("{other:?}"),
    }
}

/// A continuous block that records, for every `outputs` call, whether it was at a major time. With no
/// input it outputs cos t; with one, its input.
#[derive(Debug)]
struct StageProbe {
    input: bool,
    calls: Arc<Mutex<Vec<bool>>>,
}

impl Block for StageProbe {
    fn interface(&self) -> Interface {
        let inputs = if self.input {
            vec![PortDecl::input("u", Width::Fixed(1), true)]
        } else {
            vec![]
        };
        Interface::new(inputs, vec![PortDecl::output("y", Width::Fixed(1))])
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1]))
    }
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        self.calls.lock().unwrap().push(cx.is_major());
        y.port(0)[0] = if self.input {
            cx.input(0)[0]
        } else {
            cx.t().cos()
        };
        Ok(())
    }
}

/// Outputs cos t on port 0 and sin t on port 1, recording `(major, needed(0), needed(1))` per call.
#[derive(Debug)]
struct TwoPorts {
    calls: Arc<Mutex<Vec<(bool, bool, bool)>>>,
}

impl Block for TwoPorts {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![],
            vec![
                PortDecl::output("c", Width::Fixed(1)),
                PortDecl::output("s", Width::Fixed(1)),
            ],
        )
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1, 1]))
    }
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let (n0, n1) = (y.needed(0), y.needed(1));
        self.calls.lock().unwrap().push((cx.is_major(), n0, n1));
        y.port(0)[0] = cx.t().cos();
        if n1 {
            y.port(1)[0] = cx.t().sin();
        }
        Ok(())
    }
}

#[test]
fn at_solver_stages_a_port_that_feeds_no_derivative_is_not_needed() {
    // Port c feeds an integrator, port s only the log: at rk4's minor stages `needed` is true for c and
    // false for s; at major times both are needed. The logged s is still sin t at every logged time.
    let calls = Arc::new(Mutex::new(vec![]));
    let mut b = DiagramBuilder::new();
    b.add(
        "src",
        Box::new(TwoPorts {
            calls: calls.clone(),
        }),
    );
    b.add(
        "plant",
        Box::new(glide::blocks::continuous::Integrator::new(0.0)),
    );
    b.connect_str("src.c", "plant").unwrap();
    b.log(glide::core::Endpoint::parse("src.s").unwrap());
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Rk4, 0.01, 1.0), &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let calls = calls.lock().unwrap();
    let minor: Vec<_> = calls.iter().filter(|c| !c.0).collect();
    assert_eq!(minor.len(), 300);
    assert!(minor.iter().all(|&&(_, c, s)| c && !s));
    assert!(calls.iter().filter(|c| c.0).all(|&(_, c, s)| c && s));
    let rec = ctx.recording();
    let s = rec.column("src.s[0]").unwrap();
    for (&t, &v) in rec.times().iter().zip(&s) {
        assert_eq!(v, t.sin(), "t = {t}");
    }
}

#[test]
fn solver_stages_evaluate_only_the_blocks_that_feed_the_derivatives() {
    // cos t → integrator → tap (feeds nothing). The source feeds a derivative, so rk4 evaluates it at its
    // three minor stages of every step as well as at the major times; the tap is read only at major times
    // (logging), so it is evaluated there only, as Simulink skips such blocks in minor steps. Its logged
    // values are still the integrator's at every logged time, and the integral is sin t to rk4's accuracy.
    let (src_calls, tap_calls) = (Arc::new(Mutex::new(vec![])), Arc::new(Mutex::new(vec![])));
    let mut b = DiagramBuilder::new();
    b.add(
        "src",
        Box::new(StageProbe {
            input: false,
            calls: src_calls.clone(),
        }),
    );
    b.add(
        "plant",
        Box::new(glide::blocks::continuous::Integrator::new(0.0)),
    );
    b.add(
        "tap",
        Box::new(StageProbe {
            input: true,
            calls: tap_calls.clone(),
        }),
    );
    b.connect_str("src", "plant").unwrap();
    b.connect_str("plant", "tap").unwrap();
    for s in ["plant", "tap"] {
        b.log(glide::core::Endpoint::parse(s).unwrap());
    }
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Rk4, 0.01, 1.0), &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let steps = out.stats.steps as usize;
    assert_eq!(steps, 100);
    let (src, tap) = (src_calls.lock().unwrap(), tap_calls.lock().unwrap());
    let minor = |v: &[bool]| v.iter().filter(|&&m| !m).count();
    assert_eq!(
        minor(&src),
        3 * steps,
        "the source at rk4's three minor stages per step"
    );
    assert_eq!(minor(&tap), 0, "the tap never at a minor stage");
    assert!(
        tap.len() > steps,
        "the tap at every major time ({} calls)",
        tap.len()
    );
    let rec = ctx.recording();
    let (plant, tapped) = (
        rec.column("plant.y[0]").unwrap(),
        rec.column("tap.y[0]").unwrap(),
    );
    assert_eq!(plant, tapped);
    for (&t, &x) in rec.times().iter().zip(&plant) {
        assert!((x - t.sin()).abs() < 1e-9, "t = {t}: {x} against sin t");
    }
}

/// A continuous source with three ports, counting the evaluations at which each is needed.
#[derive(Debug)]
struct NeedCounter(Arc<Mutex<[usize; 3]>>);

impl Block for NeedCounter {
    fn interface(&self) -> Interface {
        Interface::new(
            vec![],
            vec![
                PortDecl::output("read", Width::Fixed(1)),
                PortDecl::output("logged", Width::Fixed(1)),
                PortDecl::output("unused", Width::Fixed(1)),
            ],
        )
        .sample_time(SampleTime::Continuous)
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1, 1, 1]))
    }
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let mut n = self.0.lock().unwrap();
        for (i, count) in n.iter_mut().enumerate() {
            if y.needed(i) {
                *count += 1;
                y.port(i)[0] = cx.t() + i as f64;
            }
        }
        Ok(())
    }
}

#[test]
fn an_output_port_nobody_reads_or_logs_is_never_computed() {
    // Port `read` feeds an integrator, `logged` is logged, `unused` does neither: the engine asks for the
    // first two at every major time (plus the stages, for `read`), never for the third, and
    // `Context::output` reports the third as not computed. Counts: rk4 at 0.1 s over 1 s is 10 steps, 11
    // major times (t = 0 included) and 3 further stage evaluations per step for `read`.
    let counts = Arc::new(Mutex::new([0usize; 3]));
    let mut b = DiagramBuilder::new();
    b.add("src", Box::new(NeedCounter(counts.clone())));
    b.add(
        "x",
        Box::new(glide::blocks::continuous::Integrator::new(0.0)),
    );
    b.connect_str("src.read", "x").unwrap();
    b.log(glide::core::Endpoint::parse("src.logged").unwrap());
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Rk4, 0.1, 1.0), &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let [read, logged, unused] = *counts.lock().unwrap();
    assert_eq!(unused, 0, "the unused port is never computed");
    assert!(
        logged >= 11,
        "the logged port at every major time: {logged}"
    );
    assert_eq!(
        read,
        logged + 30,
        "and the read one at the 3 later stages of each of 10 steps too"
    );
    assert_eq!(ctx.output(&m, "src", "logged"), Some(&[1.0 + 1.0][..]));
    assert_eq!(ctx.output(&m, "src", "read"), Some(&[1.0][..]));
    assert_eq!(ctx.output(&m, "src", "unused"), None);
    let x = ctx.recording().column("src.logged[0]").unwrap();
    assert_eq!(x.first(), Some(&1.0));
}

/// A sink that needs its input every `interval` seconds only (as an animation at its frame rate).
#[derive(Debug)]
struct CoarseSink(f64);

impl Block for CoarseSink {
    fn interface(&self) -> Interface {
        Interface::new(vec![PortDecl::input("u", Width::Fixed(2), false)], vec![])
            .logging_every(self.0)
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::default())
    }
    fn outputs(&self, _: &Cx<'_>, _: &mut Outputs<'_>) -> Result<(), BlockError> {
        Ok(())
    }
}

/// Stops a run at its first step past a time.
struct StopAfter(f64);

impl glide::core::Observer for StopAfter {
    fn on_step(&mut self, t: f64) -> bool {
        t <= self.0
    }
}

/// A continuous source of `[t, t²]`.
#[derive(Debug)]
struct TimeSquared;

impl Block for TimeSquared {
    fn interface(&self) -> Interface {
        Interface::new(vec![], vec![PortDecl::output("y", Width::Fixed(2))])
            .sample_time(SampleTime::Continuous)
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![2]))
    }
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let t = cx.t();
        y.port(0).copy_from_slice(&[t, t * t]);
        Ok(())
    }
}

/// `[t, t²]` into a `CoarseSink` and, with `grid_log`, the diagram-level log on the grid.
fn coarse_model(interval: f64, grid_log: bool) -> Model {
    let mut b = DiagramBuilder::new();
    b.add("src", Box::new(TimeSquared));
    b.add("coarse", Box::new(CoarseSink(interval)));
    b.connect_str("src", "coarse").unwrap();
    if grid_log {
        b.log(glide::core::Endpoint::parse("src").unwrap());
    }
    b.compile().unwrap()
}

/// [`coarse_model`] with the grid log, run to `stop` (rk4, grid 0.01 s).
fn coarse_run(interval: f64, stop: f64) -> Context {
    coarse_run_logged(interval, stop, true)
}

fn coarse_run_logged(interval: f64, stop: f64, grid_log: bool) -> Context {
    let m = coarse_model(interval, grid_log);
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Rk4, 0.01, stop), &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    ctx
}

#[test]
fn a_sink_logged_at_its_own_interval_keeps_only_those_rows() {
    // Grid 0.01 s over 1 s (101 rows). At 0.1 s the sink keeps t = 0, 0.1, …, 1.0: 11 rows, each the grid
    // row of that time (t and t², by hand). At 0.025 s it keeps the first grid time at least 0.025 s after
    // the last row kept: 0, 0.03, 0.06, …, 0.99 (34 rows) and the last grid time, 1.0, by hand.
    let ctx = coarse_run(0.1, 1.0);
    let rec = ctx.recording();
    assert_eq!(rec.len(), 101);
    let log = rec.group(Some(1)).expect("the sink's own table");
    assert_eq!(log.label, "coarse");
    assert_eq!(log.names, ["src.y[0]", "src.y[1]"]);
    assert_eq!(log.len(), 11);
    for i in 0..11 {
        let t = log.time[i];
        assert!((t - 0.1 * i as f64).abs() < 1e-12, "row {i}: t = {t}");
        assert_eq!(log.row(i), [t, t * t], "row {i}");
        let g = rec
            .times()
            .iter()
            .position(|&x| x == t)
            .expect("a grid time");
        assert_eq!(rec.row(g), log.row(i), "the grid's row at {t}");
    }
    // By name, a column is looked up in the grid table first (here the diagram's log holds the same
    // signal); only in the sink's own table, it has the sink's times.
    assert_eq!(rec.column("src.y[0]").map(|c| c.len()), Some(101));
    assert_eq!(rec.names(), ["src.y[0]", "src.y[1]"]);
    let own_only = coarse_run_logged(0.1, 1.0, false);
    let r = own_only.recording();
    assert!(r.names().is_empty() && r.len() == 101);
    let c = r.column("src.y[1]").expect("in the sink's table");
    assert_eq!(c.len(), 11);
    assert!((c[10] - 1.0).abs() < 1e-12 && (r.last("src.y[0]").unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(
        rec.groups().collect::<Vec<_>>(),
        [("log", None), ("coarse", Some(1))]
    );

    let ctx = coarse_run(0.025, 1.0);
    let log = ctx.recording().group(Some(1)).unwrap();
    assert_eq!(log.len(), 35);
    for (i, &t) in log.time[..34].iter().enumerate() {
        assert!((t - 0.03 * i as f64).abs() < 1e-12, "row {i}: t = {t}");
    }
    assert!((log.time[34] - 1.0).abs() < 1e-12);
    // A stop between two kept rows: the last grid time is kept too (1.05 after 1.0).
    let ctx = coarse_run(0.1, 1.05);
    let log = ctx.recording().group(Some(1)).unwrap();
    assert_eq!(log.len(), 12);
    assert!((log.time[11] - 1.05).abs() < 1e-12);
    assert_eq!(log.row(11)[1], log.time[11] * log.time[11]);
    // A run that stops early keeps its last grid row too (0.56 s, between the kept 0.5 and 0.6).
    let m = coarse_model(0.1, false);
    let mut ctx = Context::new(&m);
    let out = simulate(
        &m,
        &mut ctx,
        &fixed(Method::Rk4, 0.01, 1.0),
        &mut StopAfter(0.555),
    );
    assert!(out.stopped.is_some(), "{out:?}");
    let last_grid = *ctx.recording().times().last().unwrap();
    assert!((last_grid - 0.56).abs() < 1e-12, "{last_grid}");
    let log = ctx.recording().group(Some(1)).unwrap();
    assert_eq!(log.len(), 7);
    assert!((log.time[5] - 0.5).abs() < 1e-12);
    assert_eq!(log.time[6], last_grid);
    assert_eq!(log.row(6), [last_grid, last_grid * last_grid]);
    // A recording taken out of the context keeps the sink's columns, without rows.
    let mut ctx = coarse_run(0.1, 1.0);
    let rec = ctx.take_recording();
    assert_eq!(rec.group(Some(1)).unwrap().len(), 11);
    assert_eq!(
        ctx.recording().group(Some(1)).unwrap().names,
        ["src.y[0]", "src.y[1]"]
    );
}

/// A continuous source of `sin t` on each of its `ports` ports, counting its evaluations, with or without
/// the declaration that its outputs depend on the time alone.
#[derive(Debug)]
struct SineCounter {
    time_only: bool,
    ports: usize,
    count: Arc<Mutex<usize>>,
}

impl Block for SineCounter {
    fn interface(&self) -> Interface {
        let ports = (0..self.ports)
            .map(|i| PortDecl::output(["a", "b"][i], Width::Fixed(1)))
            .collect();
        let f = Interface::new(vec![], ports).sample_time(SampleTime::Continuous);
        if self.time_only { f.time_only() } else { f }
    }
    fn configure(&self, _: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![1; self.ports]))
    }
    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        *self.count.lock().unwrap() += 1;
        for i in 0..self.ports {
            y.port(i)[0] = cx.t().sin();
        }
        Ok(())
    }
}

/// Port `a` of a `SineCounter` integrated (and port `b`, if any, logged), rk4 at 0.1 s over 1 s: the
/// evaluations counted and the integral logged.
fn sine_counter_run(time_only: bool, ports: usize) -> (usize, Vec<f64>) {
    let count = Arc::new(Mutex::new(0));
    let mut b = DiagramBuilder::new();
    b.add(
        "src",
        Box::new(SineCounter {
            time_only,
            ports,
            count: count.clone(),
        }),
    );
    b.add(
        "x",
        Box::new(glide::blocks::continuous::Integrator::new(0.0)),
    );
    b.connect_str("src.a", "x").unwrap();
    b.log(glide::core::Endpoint::parse("x").unwrap());
    if ports > 1 {
        b.log(glide::core::Endpoint::parse("src.b").unwrap());
    }
    let m = b.compile().unwrap();
    let mut ctx = Context::new(&m);
    let out = simulate(&m, &mut ctx, &fixed(Method::Rk4, 0.1, 1.0), &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let n = *count.lock().unwrap();
    (n, ctx.recording().column("x.y[0]").unwrap())
}

#[test]
fn outputs_of_the_time_alone_are_computed_once_per_time() {
    // rk4's stages of a step from t are at t, t + h/2, t + h/2 and t + h, and the next major time is t + h
    // again. Counted by hand over 10 steps: the source is asked at t = 0, then 4 times per step (the
    // first stage is the major time's evaluation): 41. Declared a function of the time alone, it is
    // computed once per distinct time: 1 + 2 per step = 21. With a second port read only by the log, a
    // stage computes only the first, so each major time computes again: 1 + 3 per step = 31. The
    // integral is bitwise the same each way.
    let (plain, x_plain) = sine_counter_run(false, 1);
    let (reused, x_reused) = sine_counter_run(true, 1);
    let (two, x_two) = sine_counter_run(true, 2);
    assert_eq!((plain, reused, two), (41, 21, 31));
    assert_eq!(x_plain, x_reused);
    assert_eq!(x_plain, x_two);
    // And the integral is ∫ sin = 1 − cos t (rk4's error at h = 0.1 is below 1e-6).
    assert!(
        (x_plain[10] - (1.0 - 1f64.cos())).abs() < 1e-6,
        "{}",
        x_plain[10]
    );
}
