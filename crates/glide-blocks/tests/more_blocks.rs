//! SignalGenerator, RateTransition, DataTypeConversion and Lookup1D from a CSV file, each driven alone by
//! the harness and built through the registry with its declared parameters, against closed forms and
//! values worked by hand.

use glide_core::harness::{Harness, Inputs};
use glide_core::{Method, ParamValue, Params, Registry, SimOptions, SolverOptions};

fn reg() -> Registry {
    let mut r = Registry::new();
    glide_blocks::register(&mut r).unwrap();
    r
}

fn n(x: f64) -> ParamValue {
    ParamValue::Number(x)
}

fn s(x: &str) -> ParamValue {
    ParamValue::Str(x.into())
}

fn harness(ty: &str, params: Vec<(&str, ParamValue)>, inputs: Inputs) -> Harness {
    let r = reg();
    let b = r
        .build(ty, &Params::from_pairs(params))
        .unwrap_or_else(|e| panic!("{ty}: {e}"));
    Harness::declared(b, r.get(ty).unwrap().declared.clone(), inputs).unwrap()
}

fn build_error(ty: &str, params: Vec<(&str, ParamValue)>) -> String {
    match reg().build(ty, &Params::from_pairs(params)) {
        Ok(_) => panic!("{ty}: expected an error"),
        Err(e) => e.to_string(),
    }
}

/// `(t, y)` of a source over 3 s under ode45, logged every 0.01 s.
fn wave(params: Vec<(&str, ParamValue)>) -> (Vec<f64>, Vec<f64>) {
    let mut h = harness("SignalGenerator", params, Inputs::none());
    let opts = SimOptions {
        stop_time: 3.0,
        solver: SolverOptions {
            method: Method::Ode45,
            ..SolverOptions::default()
        },
        output_interval: Some(0.01),
        ..SimOptions::default()
    };
    let run = h.run(&opts).unwrap();
    (run.times().to_vec(), run.output("y", 0))
}

/// Whether `t` is within rounding of a multiple of `step`.
fn on(t: f64, step: f64) -> bool {
    let r = t / step;
    (r - r.round()).abs() < 1e-6
}

/// At 1 Hz and amplitude 2: the sine is 2 sin 2πt; the square +2 on the first half of each second and −2
/// on the second; the sawtooth 2 (2 frac(t + ½) − 1), 0 at t = 0; the random wave one value per second
/// in [−2, 2], the same for the same seed. In rad/s, ω = 2π is 1 Hz.
#[test]
fn signal_generator_waves_match_their_definitions() {
    let tau = 2.0 * std::f64::consts::PI;
    let base = |w: &str| {
        vec![
            ("waveform", s(w)),
            ("amplitude", n(2.0)),
            ("frequency", n(1.0)),
            ("units", s("hz")),
        ]
    };
    let (t, y) = wave(base("sine"));
    for (t, y) in t.iter().zip(&y) {
        assert!((y - 2.0 * (tau * t).sin()).abs() < 1e-12, "sine at {t}");
    }
    let (t, y) = wave(vec![
        ("waveform", s("sine")),
        ("amplitude", n(2.0)),
        ("frequency", n(tau)),
    ]);
    for (t, y) in t.iter().zip(&y) {
        assert!(
            (y - 2.0 * (tau * t).sin()).abs() < 1e-12,
            "rad/s sine at {t}"
        );
    }
    let (t, y) = wave(base("square"));
    for (t, y) in t.iter().zip(&y).filter(|(t, _)| !on(**t, 0.5)) {
        let want = if t.fract() < 0.5 { 2.0 } else { -2.0 };
        assert_eq!(*y, want, "square at {t}");
    }
    let (t, y) = wave(base("sawtooth"));
    for (t, y) in t.iter().zip(&y).filter(|(t, _)| !on(**t - 0.5, 1.0)) {
        let want = 2.0 * (2.0 * (t + 0.5).fract() - 1.0);
        assert!((y - want).abs() < 1e-9, "sawtooth at {t}: {y} vs {want}");
    }
    assert_eq!(y[0], 0.0);
    let (t, y) = wave(base("random"));
    let (_, again) = wave(base("random"));
    assert_eq!(y, again, "reproducible");
    let mut seeded = base("random");
    seeded.push(("seed", n(7.0)));
    let (_, other) = wave(seeded);
    assert_ne!(y, other, "another seed, other values");
    let mut per_second: Vec<Vec<f64>> = vec![Vec::new(); 3];
    for (t, y) in t.iter().zip(&y).filter(|(t, _)| !on(**t, 1.0)) {
        assert!(y.abs() <= 2.0);
        per_second[t.floor() as usize].push(*y);
    }
    for s in &per_second {
        assert!(s.iter().all(|v| *v == s[0]), "held for each period");
    }
    assert!(per_second[0][0] != per_second[1][0] && per_second[1][0] != per_second[2][0]);
    let e = build_error("SignalGenerator", vec![("frequency", n(0.0))]);
    assert!(e.contains("frequency"), "{e}");
}

/// u = t sampled by a RateTransition at 0.1 s under Euler steps of 0.01 s: `hold` outputs the sample of
/// the last hit, 0.1 ⌊t / 0.1⌋; `delay` the one before it, and `initial` until the second hit.
#[test]
fn rate_transition_holds_or_delays_by_one_period() {
    for delay in [false, true] {
        let inputs = Inputs::linear(&[1], &[0.0, 2.0], &[vec![0.0], vec![2.0]]).unwrap();
        let mode = if delay { "delay" } else { "hold" };
        let mut h = harness(
            "RateTransition",
            vec![
                ("mode", s(mode)),
                ("sample_time", n(0.1)),
                ("initial", n(-5.0)),
            ],
            inputs,
        );
        let run = h.run_fixed(Method::Euler, 0.01, 1.0).unwrap();
        let (t, y) = (run.times().to_vec(), run.output("y", 0));
        for (t, y) in t.iter().zip(&y) {
            // Whole hits so far, counted in integers (0.01 s steps, 10 to a hit).
            let k = ((t / 0.01).round() as i64) / 10;
            let want = if !delay {
                k as f64 * 0.1
            } else if k == 0 {
                -5.0
            } else {
                (k - 1) as f64 * 0.1
            };
            assert!((y - want).abs() < 1e-12, "{mode} at t = {t}: {y} vs {want}");
        }
    }
    let e = build_error("RateTransition", vec![("sample_time", n(0.0))]);
    assert!(e.contains("needs the discrete rate"), "{e}");
}

/// Conversions worked by hand: int8 wraps 130 to −126 and saturates it to 127; uint8 wraps −1 to 255;
/// the rounding modes on ±2.5 and −2.7; single rounds 0.1 to the f32 nearest; Boolean is 1 for any
/// nonzero; NaN becomes 0 in an integer.
#[test]
fn data_type_conversion_reproduces_integer_arithmetic() {
    let conv = |params: Vec<(&str, ParamValue)>, u: f64| -> f64 {
        let mut h = harness("DataTypeConversion", params, Inputs::constant(&[&[u]]));
        h.run_fixed(Method::Euler, 0.1, 0.1).unwrap().last("y", 0)
    };
    let int8 = || vec![("type", s("int8"))];
    assert_eq!(conv(int8(), 130.0), -126.0);
    assert_eq!(conv(int8(), -129.0), 127.0);
    assert_eq!(
        conv(
            vec![("type", s("int8")), ("saturate", ParamValue::Bool(true))],
            130.0
        ),
        127.0
    );
    assert_eq!(conv(vec![("type", s("uint8"))], -1.0), 255.0);
    assert_eq!(conv(vec![("type", s("uint16"))], 65536.0 + 3.0), 3.0);
    assert_eq!(
        conv(vec![("type", s("int32"))], 2147483648.0),
        -2147483648.0
    );
    for (mode, u, want) in [
        ("floor", 2.5, 2.0),
        ("floor", -2.7, -3.0),
        ("ceil", 2.1, 3.0),
        ("nearest", 2.5, 3.0),
        ("nearest", -2.5, -3.0),
        ("zero", -2.7, -2.0),
    ] {
        assert_eq!(
            conv(vec![("type", s("int16")), ("rounding", s(mode))], u),
            want,
            "{mode} {u}"
        );
    }
    assert_eq!(conv(vec![("type", s("single"))], 0.1), 0.1f32 as f64);
    assert_eq!(conv(vec![("type", s("boolean"))], -3.0), 1.0);
    assert_eq!(conv(vec![("type", s("boolean"))], 0.0), 0.0);
    // The engine stops a run at a NaN signal, so the block's own rule is checked directly.
    let b = glide_blocks::functions::DataTypeConversion {
        to: glide_blocks::functions::NumType::Int {
            min: -128.0,
            max: 127.0,
        },
        rounding: glide_blocks::functions::IntRounding::Floor,
        saturate: false,
        sample_time: glide_core::SampleTime::Inherited,
    };
    assert_eq!(b.convert(f64::NAN), 0.0);
    assert_eq!(conv(vec![], 0.1), 0.1);
    let e = build_error("DataTypeConversion", vec![("type", s("int64"))]);
    assert!(e.contains("must be one of"), "{e}");
}

/// A table read from columns of a CSV file: y = x² sampled at 0..4 and interpolated linearly, so
/// y(2.5) = (4 + 9) / 2 and beyond the end it clips at 16; errors name the missing column.
#[test]
fn lookup_1d_reads_its_table_from_a_csv_file() {
    let dir = std::env::temp_dir().join(format!("glide-lookup-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("curve.csv");
    std::fs::write(
        &f,
        "speed,torque,other\n0,0,1\n1,1,1\n2,4,1\n3,9,1\n4,16,1\n",
    )
    .unwrap();
    let path = ParamValue::Str(f.to_str().unwrap().into());
    let look = |u: f64| {
        let mut h = harness(
            "Lookup1D",
            vec![
                ("file", path.clone()),
                ("x", s("speed")),
                ("y", s("torque")),
            ],
            Inputs::constant(&[&[u]]),
        );
        h.run_fixed(Method::Euler, 0.1, 0.1).unwrap().last("y", 0)
    };
    assert_eq!(look(2.5), 6.5);
    assert_eq!(look(7.0), 16.0);
    let e = build_error(
        "Lookup1D",
        vec![("file", path.clone()), ("x", s("speed")), ("y", s("power"))],
    );
    assert!(e.contains("no column `power`"), "{e}");
    let e = build_error("Lookup1D", vec![("file", path.clone()), ("x", s("speed"))]);
    assert!(e.contains("`y`") || e.contains("y:"), "{e}");
    let e = build_error(
        "Lookup1D",
        vec![
            ("file", path),
            ("x", s("speed")),
            ("y", s("torque")),
            ("table", n(1.0)),
        ],
    );
    assert!(e.contains("not both"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn list(items: Vec<ParamValue>) -> ParamValue {
    ParamValue::List(
        items
            .into_iter()
            .map(|v| glide_core::Spanned::new(v, Default::default()))
            .collect(),
    )
}

fn row(x: &[f64]) -> ParamValue {
    list(x.iter().map(|&v| n(v)).collect())
}

/// Lookup1D's natural spline through `(bp, vals)` at `u`, through the harness (its own tridiagonal solve:
/// the second method the tensor-product splines are checked against).
fn spline_1d(bp: &[f64], vals: &[f64], u: f64) -> f64 {
    let mut hh = harness(
        "Lookup1D",
        vec![
            ("breakpoints", row(bp)),
            ("table", row(vals)),
            ("method", s("spline")),
        ],
        Inputs::constant(&[&[u]]),
    );
    hh.run_fixed(Method::Euler, 0.1, 0.1).unwrap().last("y", 0)
}

/// LookupND's value at one point, through the harness.
fn nd(params: Vec<(&str, ParamValue)>, u: &[f64]) -> f64 {
    let ins: Vec<Vec<f64>> = u.iter().map(|&v| vec![v]).collect();
    let refs: Vec<&[f64]> = ins.iter().map(|v| v.as_slice()).collect();
    let mut h = harness("LookupND", params, Inputs::constant(&refs));
    h.run_fixed(Method::Euler, 0.1, 0.1).unwrap().last("y", 0)
}

/// Multilinear interpolation is exact on affine data: f = 2x + 3y − z + 1 on an uneven 3-D grid, inside
/// and (extrapolating) outside; clipped outside, it is f at the nearest point of the grid's box. Nearest
/// takes the grid point nearest in each dimension.
#[test]
fn lookup_nd_is_exact_on_affine_data_and_clips_or_extrapolates() {
    let (xs, ys, zs) = ([0.0, 0.5, 2.0], [-1.0, 1.0], [0.0, 1.0, 3.0, 4.0]);
    let f = |x: f64, y: f64, z: f64| 2.0 * x + 3.0 * y - z + 1.0;
    let table = list(
        xs.iter()
            .map(|&x| {
                list(
                    ys.iter()
                        .map(|&y| row(&zs.iter().map(|&z| f(x, y, z)).collect::<Vec<_>>()))
                        .collect(),
                )
            })
            .collect(),
    );
    let base = |method: &str, extra: &str| {
        vec![
            ("breakpoints", list(vec![row(&xs), row(&ys), row(&zs)])),
            ("table", table.clone()),
            ("method", s(method)),
            ("extrapolation", s(extra)),
        ]
    };
    for u in [[0.3, 0.2, 2.5], [1.9, -0.9, 0.1], [0.5, 1.0, 3.0]] {
        let got = nd(base("linear", "clip"), &u);
        assert!((got - f(u[0], u[1], u[2])).abs() < 1e-12, "{u:?}: {got}");
    }
    let out = [3.0, -2.0, 5.0];
    let got = nd(base("linear", "linear"), &out);
    assert!(
        (got - f(3.0, -2.0, 5.0)).abs() < 1e-12,
        "extrapolated {got}"
    );
    let got = nd(base("linear", "clip"), &out);
    assert!((got - f(2.0, -1.0, 4.0)).abs() < 1e-12, "clipped {got}");
    // Nearest: (0.3, 0.2, 2.5) is nearest (0.5, 1.0, 3.0).
    assert_eq!(
        nd(base("nearest", "clip"), &[0.3, 0.2, 2.5]),
        f(0.5, 1.0, 3.0)
    );
}

/// The tensor-product spline of separable data g(x) h(y) is the product of the two 1-D natural splines,
/// which Lookup1D computes by its own tridiagonal solve (a second method); a 1-D LookupND spline is
/// Lookup1D's spline.
#[test]
fn lookup_nd_spline_matches_lookup_1d_s_splines() {
    let xs = [0.0, 1.0, 1.5, 3.0, 4.0];
    let ys = [-2.0, 0.0, 2.0, 2.5];
    let g = |x: f64| (x * 1.3).sin() + 0.1 * x * x;
    let h = |y: f64| (0.5 * y).exp();
    let gx: Vec<f64> = xs.iter().map(|&x| g(x)).collect();
    let hy: Vec<f64> = ys.iter().map(|&y| h(y)).collect();
    let table = list(
        gx.iter()
            .map(|&a| row(&hy.iter().map(|&b| a * b).collect::<Vec<_>>()))
            .collect(),
    );
    for u in [[0.4, -1.3], [2.2, 1.1], [3.9, 2.4], [1.0, 0.0]] {
        let got = nd(
            vec![
                ("breakpoints", list(vec![row(&xs), row(&ys)])),
                ("table", table.clone()),
                ("method", s("spline")),
            ],
            &u,
        );
        let want = spline_1d(&xs, &gx, u[0]) * spline_1d(&ys, &hy, u[1]);
        assert!((got - want).abs() < 1e-12, "{u:?}: {got} vs {want}");
    }
    for u in [0.2, 1.2, 3.3] {
        let got = nd(
            vec![
                ("breakpoints", list(vec![row(&xs)])),
                ("table", row(&gx)),
                ("method", s("spline")),
            ],
            &[u],
        );
        assert!((got - spline_1d(&xs, &gx, u)).abs() < 1e-12, "1-D at {u}");
    }
}

/// Malformed tables name the dimension or the size.
#[test]
fn lookup_nd_checks_its_breakpoints_and_table() {
    let e = build_error(
        "LookupND",
        vec![
            (
                "breakpoints",
                list(vec![row(&[0.0, 1.0]), row(&[0.0, 2.0, 1.0])]),
            ),
            ("table", row(&[0.0; 6])),
        ],
    );
    assert!(e.contains("dimension 2 must be strictly increasing"), "{e}");
    let e = build_error(
        "LookupND",
        vec![
            (
                "breakpoints",
                list(vec![row(&[0.0, 1.0]), row(&[0.0, 1.0])]),
            ),
            ("table", list(vec![row(&[0.0, 1.0]), row(&[2.0])])),
        ],
    );
    assert!(
        e.contains("dimension 2 of the table has 1 entries for 2 breakpoints"),
        "{e}"
    );
    let e = build_error(
        "LookupND",
        vec![
            (
                "breakpoints",
                list((0..11).map(|_| row(&[0.0, 1.0])).collect()),
            ),
            ("table", row(&[0.0])),
        ],
    );
    assert!(e.contains("1 to 10 dimensions"), "{e}");
}

/// Lookup2D's spline is the bicubic natural spline: on separable data g(x) h(y) the product of Lookup1D's
/// splines of g and h (computed by Lookup1D's own tridiagonal solve).
#[test]
fn lookup_2d_spline_is_the_product_of_1d_splines_on_separable_data() {
    let xs = [0.0, 0.7, 2.0, 2.5];
    let ys = [1.0, 2.0, 4.0];
    let g = |x: f64| x.cos() + x;
    let h = |y: f64| 1.0 / y;
    let gx: Vec<f64> = xs.iter().map(|&x| g(x)).collect();
    let hy: Vec<f64> = ys.iter().map(|&y| h(y)).collect();
    let table = list(
        gx.iter()
            .map(|&a| row(&hy.iter().map(|&b| a * b).collect::<Vec<_>>()))
            .collect(),
    );
    for u in [[0.3, 1.5], [2.2, 3.9], [1.0, 2.0]] {
        let mut hh = harness(
            "Lookup2D",
            vec![
                ("row_breakpoints", row(&xs)),
                ("column_breakpoints", row(&ys)),
                ("table", table.clone()),
                ("method", s("spline")),
            ],
            Inputs::constant(&[&[u[0]], &[u[1]]]),
        );
        let got = hh.run_fixed(Method::Euler, 0.1, 0.1).unwrap().last("y", 0);
        let want = spline_1d(&xs, &gx, u[0]) * spline_1d(&ys, &hy, u[1]);
        assert!((got - want).abs() < 1e-12, "{u:?}: {got} vs {want}");
    }
}
