//! Sources against their definitions' independent consequences: kink and edge times as time events, a
//! chirp's number of zero crossings from its integrated frequency, sample statistics of the noise blocks,
//! and table playback with hand-interpolated values.

use glide_core::harness::{Harness, Inputs};
use glide_core::{Block, Method, ParamValue, Params, Registry, SimOptions, SolverOptions, Spanned};

fn block(ty: &str, params: Vec<(&str, ParamValue)>) -> Result<Box<dyn Block>, String> {
    let mut reg = Registry::new();
    glide_blocks::register(&mut reg).unwrap();
    let p = Params::from_pairs(params);
    let b = (reg.get(ty).unwrap().factory)(&p).map_err(|e| e.to_string())?;
    assert!(p.unused().is_empty(), "{ty}: unused {:?}", p.unused());
    Ok(b)
}

fn n(x: f64) -> ParamValue {
    ParamValue::Number(x)
}

fn s(x: &str) -> ParamValue {
    ParamValue::Str(x.into())
}

/// Runs a source with ode45 (tolerances tight) on a grid of `dt` up to `stop`.
fn run(b: Box<dyn Block>, stop: f64, dt: f64) -> (Vec<f64>, Vec<f64>, glide_core::RunStats) {
    let mut h = Harness::new(b, Inputs::none()).unwrap();
    let o = SimOptions {
        start_time: 0.0,
        stop_time: stop,
        solver: SolverOptions {
            method: Method::Ode45,
            rel_tol: 1e-9,
            abs_tol: 1e-12,
            ..Default::default()
        },
        output_interval: Some(dt),
    };
    let r = h.run(&o).unwrap();
    (r.times().to_vec(), r.output("y", 0), r.stats)
}

#[test]
fn ramp_pulse_and_clock() {
    let (t, y, st) = run(
        block(
            "Ramp",
            vec![("slope", n(3.0)), ("start", n(1.0)), ("initial", n(2.0))],
        )
        .unwrap(),
        3.0,
        0.25,
    );
    for (t, y) in t.iter().zip(&y) {
        assert!(
            (y - (2.0 + 3.0 * (t - 1.0).max(0.0))).abs() < 1e-12,
            "t = {t}: {y}"
        );
    }
    assert_eq!(st.time_events, 1, "the solver lands on the kink");
    // High on [0.5, 0.75) of every second (25 % width, delay 0.5): six edges in [0, 3].
    let (t, y, st) = run(
        block(
            "Pulse",
            vec![
                ("amplitude", n(2.0)),
                ("period", n(1.0)),
                ("width", n(25.0)),
                ("delay", n(0.5)),
            ],
        )
        .unwrap(),
        3.0,
        0.125,
    );
    for (t, y) in t.iter().zip(&y) {
        let ph = t - t.floor();
        let high = *t >= 0.5 && (0.5..0.75).contains(&ph);
        assert_eq!(*y, if high { 2.0 } else { 0.0 }, "t = {t}");
    }
    assert_eq!(st.time_events, 6);
    let (t, y, _) = run(block("Clock", vec![]).unwrap(), 1.0, 0.1);
    assert_eq!(t, y);
}

#[test]
fn chirp_crosses_zero_as_often_as_its_frequency_says() {
    // Frequency 1 Hz -> 3 Hz over 2 s: ∫ f dt = f0 T + (f1 - f0) T / 2 = 4 cycles, 8 zero crossings after t = 0.
    let (_, y, _) = run(
        block(
            "Chirp",
            vec![("f0", n(1.0)), ("f1", n(3.0)), ("target_time", n(2.0))],
        )
        .unwrap(),
        1.999,
        1e-4,
    );
    let crossings = y
        .windows(2)
        .skip(1)
        .filter(|w| w[0].signum() != w[1].signum())
        .count();
    assert_eq!(
        crossings, 7,
        "seven interior crossings before t = 2 (the eighth is at t = 2)"
    );
}

#[test]
fn noise_is_reproducible_and_has_the_specified_statistics() {
    let samples = |ty: &str, params: Vec<(&str, ParamValue)>| {
        let (_, y, _) = run(block(ty, params).unwrap(), 999.99, 0.01);
        y
    };
    let a = samples(
        "RandomNumber",
        vec![
            ("mean", n(1.0)),
            ("variance", n(4.0)),
            ("seed", n(7.0)),
            ("sample_time", n(0.01)),
        ],
    );
    let b = samples(
        "RandomNumber",
        vec![
            ("mean", n(1.0)),
            ("variance", n(4.0)),
            ("seed", n(7.0)),
            ("sample_time", n(0.01)),
        ],
    );
    let c = samples(
        "RandomNumber",
        vec![
            ("mean", n(1.0)),
            ("variance", n(4.0)),
            ("seed", n(8.0)),
            ("sample_time", n(0.01)),
        ],
    );
    assert_eq!(a, b, "same seed, same numbers");
    assert_ne!(a, c, "another seed, other numbers");
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (
            m,
            v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64,
        )
    };
    // 100 000 samples: the sample mean's standard error is 2 / 316 = 0.0063 and the variance's relative
    // standard error sqrt(2 / N) = 0.45 %; bounds of about 5 standard errors.
    let (m, v) = stats(&a);
    assert_eq!(a.len(), 100_000);
    assert!(
        (m - 1.0).abs() < 0.03 && (v / 4.0 - 1.0).abs() < 0.025,
        "mean {m}, variance {v}"
    );
    // Band-limited white noise of power 0.1 at Ts = 0.01: variance power / Ts = 10.
    let w = samples(
        "BandLimitedWhiteNoise",
        vec![("power", n(0.1)), ("sample_time", n(0.01))],
    );
    let (m, v) = stats(&w);
    assert!(
        m.abs() < 0.05 && (v / 10.0 - 1.0).abs() < 0.025,
        "mean {m}, variance {v}"
    );
    // Neighbouring samples are uncorrelated (white): lag-1 correlation within 5 / sqrt(N).
    let r1 =
        w.windows(2).map(|p| (p[0] - m) * (p[1] - m)).sum::<f64>() / ((w.len() - 1) as f64 * v);
    assert!(r1.abs() < 0.016, "lag-1 correlation {r1}");
}

#[test]
fn csv_tables_play_back_and_bad_tables_are_located() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("t.csv");
    std::fs::write(&f, "time,a,b\n0,0,1\n1,2,1\n3,2,-1\n").unwrap();
    let file = s(f.to_str().unwrap());
    let at =
        |y: &[f64], t: &[f64], tt: f64| y[t.iter().position(|&x| (x - tt).abs() < 1e-9).unwrap()];
    // Linear: a(0.5) = 1, a(2) = 2, b(2) = 0; beyond the end the last row holds.
    let mut h = Harness::new(
        block("SignalFromCsv", vec![("file", file.clone())]).unwrap(),
        Inputs::none(),
    )
    .unwrap();
    let r = h.run_fixed(Method::Rk4, 0.25, 4.0).unwrap();
    let (t, a, b) = (r.times().to_vec(), r.output("y", 0), r.output("y", 1));
    assert_eq!(
        (
            at(&a, &t, 0.5),
            at(&a, &t, 2.0),
            at(&b, &t, 2.0),
            at(&a, &t, 4.0),
            at(&b, &t, 4.0)
        ),
        (1.0, 2.0, 0.0, 2.0, -1.0)
    );
    // Zero-order hold, one column: a(0.5) = 0, a(1) = 2 (right-continuous), three table times are events.
    let zoh = block(
        "SignalFromCsv",
        vec![
            ("file", file.clone()),
            ("interpolation", s("zoh")),
            (
                "columns",
                ParamValue::List(vec![Spanned::new(s("a"), Default::default())]),
            ),
        ],
    )
    .unwrap();
    let mut h = Harness::new(zoh, Inputs::none()).unwrap();
    let r = h.run_fixed(Method::Rk4, 0.25, 2.0).unwrap();
    let (t, a) = (r.times().to_vec(), r.output("y", 0));
    assert_eq!(
        (at(&a, &t, 0.5), at(&a, &t, 1.0), at(&a, &t, 1.75)),
        (0.0, 2.0, 2.0)
    );
    // Outside the table with `outside: "error"`: the run fails naming the time.
    let mut h = Harness::new(
        block(
            "SignalFromCsv",
            vec![("file", file), ("outside", s("error"))],
        )
        .unwrap(),
        Inputs::none(),
    )
    .unwrap();
    let e = h.run_fixed(Method::Rk4, 0.25, 4.0).unwrap_err().to_string();
    assert!(e.contains("outside the table's time range [0, 3]"), "{e}");
    // Bad tables.
    for (text, want) in [
        ("t,a\n0,1\n", "t.csv:1: no `time` column"),
        ("time,a\n0,1\n1,2\n0.5,3\n", "t.csv:4: time goes backwards"),
        (
            "time,a\n0,x\n",
            "t.csv:2: `x` in column `a` is not a finite number",
        ),
    ] {
        std::fs::write(&f, text).unwrap();
        let e = block("SignalFromCsv", vec![("file", s(f.to_str().unwrap()))]).unwrap_err();
        assert!(e.contains(want), "{e}");
    }
}
