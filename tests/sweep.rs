//! `glide sweep`: grid cases against the analytic PI-loop response, identical bytes whatever the number
//! of threads, failures recorded while the sweep goes on, and shards run as separate processes merging into
//! the single-process summary byte for byte.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn glide(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_glide"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run glide")
}

/// Runs a sweep that must succeed with `--out out`; returns its summary.
fn sweep_ok(args: &[&str], out: &Path) -> String {
    let mut a = args.to_vec();
    a.extend(["--out", out.to_str().unwrap()]);
    let o = glide(&a, &[]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::read_to_string(out.join("summary.csv")).unwrap()
}

fn dir(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pi() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("diagrams/pi_first_order.ron")
        .to_string_lossy()
        .into_owned()
}

const SPEC: [&str; 8] = [
    "--param",
    "kp.k=0.5:4:0.5",
    "--param",
    "ki.k=0,1",
    "--metric",
    "yfinal=final(plant.y)",
    "--metric",
    "peak_u=max(abs(u.y))",
];

#[test]
fn grid_sweep_matches_the_analytic_response_and_does_not_depend_on_threads() {
    let (a, b) = (dir("j1"), dir("j2"));
    let run = |d: &Path, jobs: &str| {
        let mut args = vec!["sweep", pi().leak() as &str];
        args.extend(SPEC);
        args.extend(["--jobs", jobs]);
        sweep_ok(&args, d)
    };
    let (s1, s2) = (run(&a, "1"), run(&b, "2"));
    assert_eq!(s1, s2, "identical bytes with 1 and 2 threads");
    let text = s1;
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("case,kp.k,ki.k,yfinal,peak_u,status,message")
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 16, "8 × 2 grid");
    for r in &rows {
        let (kp, ki, yf): (f64, f64, f64) = (
            r[1].parse().unwrap(),
            r[2].parse().unwrap(),
            r[3].parse().unwrap(),
        );
        assert_eq!(r[5], "ok");
        if ki == 0.0 {
            // Proportional loop on 0.5/(2s+1): y(t) = g (1 - e^{-(1 + kp/2)(t - 1)/2}), g = (kp/2)/(1 + kp/2), at t = 10.
            let g = 0.5 * kp / (1.0 + 0.5 * kp);
            let exact = g * (1.0 - (-(1.0 + 0.5 * kp) * 9.0 / 2.0).exp());
            assert!((yf - exact).abs() < 1e-9, "kp = {kp}: {yf} vs {exact}");
            // The peak control is the first error times kp: u = kp * 1 at the step.
            assert!((r[4].parse::<f64>().unwrap() - kp).abs() < 1e-12);
        }
    }
}

#[test]
fn failing_cases_are_recorded_and_the_sweep_goes_on() {
    let d = dir("fail");
    let f = d.join("grow.ron");
    // x' = k x with forward Euler at 1 ms for 5 s: k = 1000 overflows, k = -1 and 0.5 do not.
    std::fs::write(&f, "Diagram(stop_time: 5.0, solver: (method: \"euler\", step: 0.001), blocks: {\n  \"k\": Gain(k: 1.0),\n  \"x\": Integrator(initial: 1.0),\n}, connections: [(\"x\", \"k\"), (\"k\", \"x\")], log: [\"x.y\"])\n").unwrap();
    let o = glide(
        &[
            "sweep",
            f.to_str().unwrap(),
            "--param",
            "k.k=-1,1000,0.5",
            "--metric",
            "xf=final(x.y)",
            "--out",
            d.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("3 cases (1 failed)"));
    let text = std::fs::read_to_string(d.join("summary.csv")).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(rows[0].contains(",ok,") && rows[2].contains(",ok,"));
    assert!(
        rows[1].contains(",failed,") && rows[1].contains("became inf"),
        "{}",
        rows[1]
    );
    // x(5) = (1 + k h)^5000 for forward Euler: k = -1 gives 0.999^5000.
    let xf: f64 = rows[0].split(',').nth(2).unwrap().parse().unwrap();
    assert!((xf - 0.999f64.powi(5000)).abs() < 1e-12, "{xf}");
}

#[test]
fn random_cases_are_reproducible() {
    let run = |d: &Path, seed: &str| {
        sweep_ok(
            &[
                "sweep",
                &pi(),
                "--param",
                "kp.k=1:3:1",
                "--random",
                "12",
                "--seed",
                seed,
                "--metric",
                "yf=final(plant.y)",
            ],
            d,
        )
    };
    let (a, b, c) = (
        run(&dir("r1"), "7"),
        run(&dir("r2"), "7"),
        run(&dir("r3"), "8"),
    );
    assert_eq!(a, b);
    assert_ne!(a, c);
    for line in a.lines().skip(1) {
        let kp: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
        assert!((1.0..=3.0).contains(&kp));
    }
}

#[test]
fn shards_in_separate_processes_merge_into_the_single_process_summary() {
    let (single, sharded) = (dir("single"), dir("sharded"));
    let mut args = vec!["sweep", pi().leak() as &str];
    args.extend(SPEC);
    args.extend(["--out", single.to_str().unwrap()]);
    assert_eq!(glide(&args, &[]).status.code(), Some(0));
    let mut plan = vec!["sweep", "plan", pi().leak() as &str];
    plan.extend(SPEC);
    plan.extend(["--out", sharded.to_str().unwrap()]);
    let o = glide(&plan, &[]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("planned 16 cases"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Three shards at once, as separate processes; the middle one takes its index from Slurm's variable.
    let exe = env!("CARGO_BIN_EXE_glide");
    let d = sharded.to_str().unwrap();
    let mut children = vec![
        Command::new(exe)
            .args(["sweep", "run", d, "--shard", "0/3", "--jobs", "1"])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap(),
        Command::new(exe)
            .args(["sweep", "run", d, "--shard", "3", "--jobs", "1"])
            .env("SLURM_ARRAY_TASK_ID", "1")
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap(),
        Command::new(exe)
            .args(["sweep", "run", d, "--shard", "2/3", "--jobs", "1"])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    ];
    for c in &mut children {
        assert!(c.wait().unwrap().success());
    }
    // A retried shard is skipped.
    let o = glide(&["sweep", "run", d, "--shard", "1/3"], &[]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("already done"));
    assert_eq!(glide(&["sweep", "merge", d], &[]).status.code(), Some(0));
    assert_eq!(
        std::fs::read(sharded.join("summary.csv")).unwrap(),
        std::fs::read(single.join("summary.csv")).unwrap()
    );
    // Merging with a shard missing is an error.
    std::fs::remove_file(sharded.join("shard-2-of-3.csv")).unwrap();
    let o = glide(&["sweep", "merge", d], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("shards [2] of 3 are missing"));
    // Shards of two different shardings in one directory are refused, naming both K.
    let o = glide(&["sweep", "run", d, "--shard", "0/2", "--jobs", "1"], &[]);
    assert_eq!(o.status.code(), Some(0));
    let o = glide(&["sweep", "merge", d], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different K ([2, 3])"));
}

#[test]
fn a_sweep_file_describes_the_same_sweep() {
    // diagrams/pi_gains.sweep.ron sweeps kp over 0.5..4 and ki over 0..2: 8 × 5 cases; its ki = 0 rows follow
    // the same analytic response as above.
    let d = dir("file");
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams/pi_gains.sweep.ron");
    let text = sweep_ok(&["sweep", f.to_str().unwrap()], &d);
    assert_eq!(
        text.lines().next(),
        Some("case,kp.k,ki.k,yfinal,peak_u,ymax,status,message")
    );
    assert_eq!(text.lines().count(), 1 + 40);
    // ki = 0 is proportional control of 0.5/(2s+1): after the step at t = 1, 2y' = 0.5 kp (1 - y) - y, so
    // y(10) = y_inf (1 - exp(-9/tau)) with y_inf = 0.5 kp / (1 + 0.5 kp), tau = 2 / (1 + 0.5 kp); and the
    // response rises monotonically, so its maximum over [1, 10] is y(10).
    let mut checked = 0;
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let num = |i: usize| c[i].parse::<f64>().unwrap();
        if num(2) == 0.0 {
            let kp = num(1);
            let (yinf, tau) = (0.5 * kp / (1.0 + 0.5 * kp), 2.0 / (1.0 + 0.5 * kp));
            let exact = yinf * (1.0 - (-9.0 / tau).exp());
            assert!(
                (num(3) - exact).abs() < 1e-9,
                "kp {kp}: {} vs {exact}",
                num(3)
            );
            assert_eq!(num(5), num(3));
            checked += 1;
        }
    }
    assert_eq!(checked, 8);
    let bad = d.join("bad.sweep.ron");
    std::fs::write(&bad, "Sweep(\n  diagram: \"x.ron\",\n  parms: [],\n)\n").unwrap();
    let o = glide(
        &["sweep", bad.to_str().unwrap(), "--out", d.to_str().unwrap()],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("bad.sweep.ron:3:3"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A sweep file is known by its top-level name, not by a word in a comment, and `--seed 0` on the command
/// line wins over the file's seed like any other value (the manifest records the seed used).
#[test]
fn a_sweep_file_is_known_by_its_top_level_name_and_a_command_line_seed_of_0_wins() {
    let d = dir("toplevel");
    let f = d.join("commented.sweep.ron");
    std::fs::write(
        &f,
        format!(
            "// Unlike a Diagram(...), this file names one.\n/* Diagram( again */\nSweep(diagram: {:?}, \
             params: [\"kp.k=1:3:1\"], random: 3, seed: 7, metrics: [\"yfinal=final(plant.y)\"])\n",
            pi()
        ),
    )
    .unwrap();
    let text = sweep_ok(&["sweep", f.to_str().unwrap()], &d.join("run"));
    assert_eq!(text.lines().count(), 1 + 3, "{text}");
    let seed_of = |extra: &[&str], out: &str| {
        let out = d.join(out);
        let mut args = vec![
            "sweep",
            "plan",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = glide(&args, &[]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let m = std::fs::read_to_string(out.join("manifest.txt")).unwrap();
        m.lines()
            .find_map(|l| l.strip_prefix("seed ").map(str::to_string))
            .unwrap()
    };
    assert_eq!(seed_of(&[], "plan-file"), "7");
    assert_eq!(seed_of(&["--seed", "0"], "plan-zero"), "0");
    assert_eq!(seed_of(&["--seed", "5"], "plan-five"), "5");
}

/// Ctrl-C (SIGINT) stops a sweep cleanly at any `--jobs` (one worker, and 100 000 asked for, which is
/// capped at the cores): exit code 130, and every case that finished is in the summary with exactly the
/// row an uninterrupted sweep of the same values writes (the second, independent run).
#[cfg(unix)]
#[test]
fn ctrl_c_keeps_every_finished_row() {
    for jobs in ["1", "100000"] {
        ctrl_c_keeps_every_finished_row_with(jobs);
    }
}

#[cfg(unix)]
fn ctrl_c_keeps_every_finished_row_with(jobs: &str) {
    let (a, b) = (
        dir(&format!("int-{jobs}")),
        dir(&format!("int-check-{jobs}")),
    );
    // 2000 cases of ~10 ms each: far more than finish before the signal.
    let child = Command::new(env!("CARGO_BIN_EXE_glide"))
        .args([
            "sweep",
            &pi(),
            "--param",
            "kp.k=1:2.999:0.001",
            "--metric",
            "y=final(plant.y)",
            "--metric",
            "peak=max(abs(u.y))",
            "--jobs",
            jobs,
            "--out",
            a.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    let text = std::fs::read_to_string(a.join("summary.csv")).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(
        !rows.is_empty() && rows.len() < 2000,
        "{} rows kept with --jobs {jobs}",
        rows.len()
    );
    // Rerun exactly the finished cases' values, uninterrupted, and compare everything but the case index.
    let values: Vec<&str> = rows.iter().map(|r| r.split(',').nth(1).unwrap()).collect();
    let list = format!("kp.k={}", values.join(","));
    let check = sweep_ok(
        &[
            "sweep",
            &pi(),
            "--param",
            &list,
            "--metric",
            "y=final(plant.y)",
            "--metric",
            "peak=max(abs(u.y))",
        ],
        &b,
    );
    let tail = |r: &str| r.split_once(',').unwrap().1.to_string();
    let expect: Vec<String> = check.lines().skip(1).map(tail).collect();
    let got: Vec<String> = rows.iter().map(|r| tail(r)).collect();
    assert_eq!(got, expect);
}

/// `--keep-runs` writes each case's outputs; they are byte for byte what `glide run --set` writes for the
/// same parameter values (the independent path), and the summary's `final` metric is the CSV's last value.
#[test]
fn kept_runs_equal_single_runs() {
    let (a, b) = (dir("keep"), dir("keep-run"));
    let summary = sweep_ok(
        &[
            "sweep",
            &pi(),
            "--param",
            "kp.k=1,3",
            "--metric",
            "y=final(plant.y)",
            "--keep-runs",
        ],
        &a,
    );
    let o = glide(
        &[
            "run",
            &pi(),
            "--set",
            "kp.k=3",
            "--quiet",
            "--out",
            b.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0));
    let kept = std::fs::read_to_string(a.join("runs/case-00001/scope.csv")).unwrap();
    assert_eq!(kept, std::fs::read_to_string(b.join("scope.csv")).unwrap());
    assert!(a.join("runs/case-00000/scope.csv").exists());
    // scope.csv columns: time, ref, plant; the summary row: case, kp.k, y, status, message.
    let last: f64 = kept
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    let y: f64 = summary
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(y, last);
}

/// Noise blocks get a seed per case and per block from the sweep seed: two blocks (names of equal length)
/// draw different streams, every case draws its own, and the same sweep seed reproduces them. Each stream is
/// standard normal: the mean of 4000 samples is within 5 standard errors (5 / sqrt(4000) = 0.079) of 0 and
/// the mean square within 5 standard errors (5 sqrt(2 / 4000) = 0.11) of 1.
#[test]
fn noise_blocks_get_per_case_per_block_seeds() {
    let d = dir("noise");
    let f = d.join("noise.ron");
    std::fs::write(
        &f,
        "Diagram(stop_time: 399.9, solver: (method: \"euler\", step: 0.1), output: (interval: 0.1), blocks: {\n  \"na\": RandomNumber(sample_time: 0.1),\n  \"nb\": RandomNumber(sample_time: 0.1),\n  \"g\": Gain(k: 1.0),\n  \"ya\": Terminator(),\n  \"yb\": Terminator(),\n}, connections: [(\"na\", \"ya\"), (\"nb\", \"g\"), (\"g\", \"yb\")], log: [\"na.y\", \"nb.y\"])\n",
    )
    .unwrap();
    let run = |out: &Path, seed: &str| {
        sweep_ok(
            &[
                "sweep",
                f.to_str().unwrap(),
                "--param",
                "g.k=1,2,3",
                "--seed",
                seed,
                "--metric",
                "ma=mean(na.y)",
                "--metric",
                "mb=mean(nb.y)",
                "--metric",
                "ra=rms(na.y)",
                "--metric",
                "rb=rms(nb.y)",
            ],
            out,
        )
    };
    let (a, b, c) = (
        run(&d.join("a"), "5"),
        run(&d.join("b"), "5"),
        run(&d.join("c"), "6"),
    );
    assert_eq!(a, b, "same sweep seed, same noise");
    assert_ne!(a, c, "another sweep seed, other noise");
    let rows: Vec<Vec<f64>> = a
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .skip(2)
                .take(4)
                .map(|x| x.parse().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert_ne!(r[0], r[1], "two blocks, two streams");
        for m in &r[0..2] {
            assert!(m.abs() < 0.079, "mean {m}");
        }
        for q in &r[2..4] {
            assert!((q * q - 1.0).abs() < 0.11, "mean square {}", q * q);
        }
    }
    assert!(
        rows[0][0] != rows[1][0] && rows[1][0] != rows[2][0],
        "one stream per case"
    );
}

/// Bad sweep input never panics: each line exits 2 with a message naming the problem.
#[test]
fn bad_sweep_input_is_reported() {
    let d = dir("bad");
    let out = d.to_str().unwrap();
    let pi = pi();
    let table: &[(&[&str], &str)] = &[
        (&["--param", "kpp.k=1,2"], "no block `kpp`"),
        (&["--param", "kp.kk=1,2"], "no tunable parameter `kk`"),
        (
            &["--param", "kp.k=1:0:1"],
            "need STEP > 0 and STOP >= START",
        ),
        (&["--param", "kp.k=1,x"], "`x` is not a finite number"),
        (&["--param", "kp.k=1:1e9:1e-9"], "is too many"),
        (
            &["--param", "kp.k=1,2", "--metric", "a=rms(nope.y)"],
            "no logged signal `nope.y[0]`",
        ),
        (
            &["--param", "kp.k=1,2", "--metric", "a=median(u.y)"],
            "unknown function `median`",
        ),
        (
            &["--param", "kp.k=1,2", "--random", "0"],
            "N must be at least 1",
        ),
        (
            &["--param", "kp.k=1,2", "--jobs", "0"],
            "at least one worker thread",
        ),
        (&[], "at least one --param"),
    ];
    for (extra, message) in table {
        let mut args = vec!["sweep", pi.as_str()];
        args.extend(*extra);
        args.extend(["--out", out]);
        let o = glide(&args, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(message), "{extra:?}: {err}");
    }
    // A broken manifest and a bad shard are errors too.
    std::fs::write(d.join("manifest.txt"), "garbage\n").unwrap();
    for (args, message) in [
        (
            ["sweep", "run", out, "--shard", "0/2"],
            "cannot read `garbage`",
        ),
        (["sweep", "run", out, "--shard", "5/3"], "need 0 <= I < K"),
    ] {
        let o = glide(&args, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
    }
}
