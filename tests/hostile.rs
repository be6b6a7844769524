//! The hostile corpus: input from someone else, each class a test that drives the real CLI and expects a
//! clear error with the documented exit code, never a panic. Every bug found becomes a case here. The inputs
//! are small files the tests write.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn glide(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run glide")
}

fn dir(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A reader that goes away (`glide blocks | head -1`): the output stops quietly, exit 0, no panic.
#[test]
fn a_closed_stdout_pipe_ends_the_output_without_a_panic() {
    for args in [
        &["blocks"][..],
        &["blocks", "--markdown"],
        &["graph", "diagrams/isoglide3_circle.ron"],
    ] {
        // The reading end is closed before the child writes (it is still starting up).
        let (code, err) = run_within(args, true);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(code, Some(0), "{args:?}: {err}");
    }
}

/// Files of 0–3 bytes, text, a truncated archive and an archive whose entry fails its CRC-32 are no FMU:
/// exit 2 with a one-line reason naming the file, never a panic.
#[test]
fn files_that_are_no_fmu_are_refused_with_exit_2() {
    let d = dir("notfmu");
    let good = std::fs::read(glide_fmi_testfmus::fmu("linear", 2)).unwrap();
    let mut cases: Vec<(String, Vec<u8>)> = (0..4)
        .map(|n| {
            (
                format!("short{n}.fmu"),
                b"PK\x03".iter().copied().take(n).collect(),
            )
        })
        .collect();
    cases.push(("text.fmu".into(), b"just some text, no archive".to_vec()));
    cases.push(("truncated.fmu".into(), good[..good.len() / 2].to_vec()));
    // The archive is stored (not deflated), so the model description's bytes stand in it as they are:
    // changing one of them leaves every header intact and breaks only the entry's CRC-32.
    let mut crc = good.clone();
    let at = crc
        .windows(b"fmiModelDescription".len())
        .position(|w| w == b"fmiModelDescription")
        .unwrap();
    crc[at] = b'F';
    cases.push(("crc.fmu".into(), crc));
    for (name, bytes) in cases {
        let f = d.join(&name);
        std::fs::write(&f, bytes).unwrap();
        let o = glide(&["fmu", "info", f.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {e}");
        assert!(!e.contains("panicked"), "{name}: {e}");
        assert!(e.contains(&name), "{name}: the error names the file: {e}");
        assert!(e.contains("not a readable ZIP archive"), "{name}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{name}: one line: {e}");
    }
}

fn pi() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("diagrams/pi_first_order.ron")
        .to_string_lossy()
        .into_owned()
}

/// Sweeps too large or self-contradictory are refused before any case runs (exit 2, the reason named);
/// `--jobs` far beyond the cores runs on the cores, with the same summary as one thread.
#[test]
fn sweeps_that_cannot_be_right_are_refused_and_jobs_are_capped() {
    let d = dir("sweeps");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let pi = pi();
    let refused: [(Vec<&str>, &str); 5] = [
        (
            vec!["--param", "kp.k=1,2", "--param", "kp.k=3"],
            "swept twice",
        ),
        (
            vec!["--param", "kp.k=1,2", "--metric", "status=final(plant.y)"],
            "named like another column",
        ),
        (
            vec!["--param", "kp.k=1,2", "--metric", "kp.k=final(plant.y)"],
            "named like another column",
        ),
        (
            vec!["--param", "kp.k=1:2:1", "--random", "20000000"],
            "at most 10 000 000",
        ),
        (vec!["--param", "kp.k=1,2", "--jobs", "0"], "--jobs 0"),
    ];
    for (extra, why) in refused {
        let mut args = vec!["sweep", pi.as_str(), "--out", o];
        args.extend(extra.iter().copied());
        let r = glide(&args);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {}", stderr(&r));
        assert!(stderr(&r).contains(why), "{extra:?}: {}", stderr(&r));
        assert!(!out.join("summary.csv").exists(), "{extra:?} ran");
    }
    // An output that is a regular file cannot take the summary: refused before the (long) sweep runs.
    let file = d.join("a-file");
    std::fs::write(&file, "").unwrap();
    let inside = file.join("out");
    let t = std::time::Instant::now();
    let r = glide(&[
        "sweep",
        &pi,
        "--param",
        "kp.k=0.1:400:0.1",
        "--out",
        inside.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("cannot write to"), "{}", stderr(&r));
    assert!(t.elapsed().as_secs() < 5, "4 000 cases ran first");
    // 100 000 workers asked for: as many as the cores, and the same bytes as one thread.
    let run = |jobs: &str, name: &str| {
        let out = d.join(name);
        let r = glide(&[
            "sweep",
            &pi,
            "--param",
            "kp.k=1:4:1",
            "--jobs",
            jobs,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        std::fs::read_to_string(out.join("summary.csv")).unwrap()
    };
    assert_eq!(run("100000", "many"), run("1", "one"));
}

/// A ZIP archive written by hand, so an entry can lie: `(name, method, declared uncompressed size, data)`
/// with each entry's local header at its own place, or, with `share`, every central-directory entry
/// pointing at the first entry's bytes (the overlapping-entries bomb).
fn raw_zip(entries: &[(&str, u16, u32, Vec<u8>)], share: bool) -> Vec<u8> {
    let (mut out, mut central) = (Vec::new(), Vec::new());
    let mut first = 0u32;
    for (k, (name, method, size, data)) in entries.iter().enumerate() {
        let off = out.len() as u32;
        if k == 0 {
            first = off;
        }
        let mut h = Vec::new();
        h.extend(20u16.to_le_bytes()); // version needed
        h.extend(0u16.to_le_bytes()); // flags
        h.extend(method.to_le_bytes());
        h.extend(0u32.to_le_bytes()); // time, date
        h.extend(0u32.to_le_bytes()); // CRC-32 (never reached: the limits refuse first, or it fails)
        h.extend((data.len() as u32).to_le_bytes());
        h.extend(size.to_le_bytes());
        h.extend((name.len() as u16).to_le_bytes());
        h.extend(0u16.to_le_bytes());
        if !share || k == 0 {
            out.extend([0x50, 0x4b, 0x03, 0x04]);
            out.extend(&h);
            out.extend(name.as_bytes());
            out.extend(data);
        }
        central.extend([0x50, 0x4b, 0x01, 0x02]);
        central.extend(20u16.to_le_bytes());
        central.extend(&h);
        central.extend([0u8; 8]); // comment length, disk, internal and external attributes (part)
        central.extend(0u16.to_le_bytes());
        central.extend((if share { first } else { off }).to_le_bytes());
        central.extend(name.as_bytes());
    }
    let cd = out.len() as u32;
    out.extend(&central);
    out.extend([0x50, 0x4b, 0x05, 0x06, 0, 0, 0, 0]);
    out.extend((entries.len() as u16).to_le_bytes());
    out.extend((entries.len() as u16).to_le_bytes());
    out.extend((central.len() as u32).to_le_bytes());
    out.extend(cd.to_le_bytes());
    out.extend(0u16.to_le_bytes());
    out
}

/// `n` zero bytes, deflated.
fn deflated_zeros(n: usize) -> Vec<u8> {
    use std::io::Write as _;
    let mut e = flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::best());
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..n >> 20 {
        e.write_all(&zeros).unwrap();
    }
    e.finish().unwrap()
}

/// ZIP bombs end in a one-line error at once, writing almost nothing: entries whose headers claim 4 TiB in
/// all, an entry that inflates far past the size it declares, and entries overlapping in the archive.
#[test]
fn zip_bombs_are_refused_at_once() {
    let d = dir("bombs");
    let small = deflated_zeros(1 << 20);
    // 1 024 entries of 4 GiB − 1 each, as declared: 4 TiB from a small archive.
    let claims: Vec<(String, u16, u32, Vec<u8>)> = (0..1024)
        .map(|i| (format!("f{i}.bin"), 8, u32::MAX, small.clone()))
        .collect();
    let claims: Vec<(&str, u16, u32, Vec<u8>)> = claims
        .iter()
        .map(|(n, m, s, d)| (n.as_str(), *m, *s, d.clone()))
        .collect();
    // 64 MiB of zeros (64 KB deflated) declared as 1 000 bytes.
    let liar = vec![("modelDescription.xml", 8, 1000, deflated_zeros(64 << 20))];
    let overlap: Vec<(&str, u16, u32, Vec<u8>)> = (0..3)
        .map(|i| (["a.bin", "b.bin", "c.bin"][i], 8, 1 << 20, small.clone()))
        .collect();
    // A modelDescription.xml of 129 MiB (129 KB deflated): more than is read into memory.
    let huge_md = vec![(
        "modelDescription.xml",
        8,
        129 << 20,
        deflated_zeros(129 << 20),
    )];
    for (name, bytes, why) in [
        (
            "huge-md.fmu",
            raw_zip(&huge_md, false),
            "at most 134217728 are read",
        ),
        ("claims.fmu", raw_zip(&claims, false), "more than the limit"),
        ("liar.fmu", raw_zip(&liar, false), "`modelDescription.xml`"),
        ("overlap.fmu", raw_zip(&overlap, true), "overlap"),
    ] {
        let f = d.join(name);
        std::fs::write(&f, bytes).unwrap();
        let t = std::time::Instant::now();
        let o = glide(&["fmu", "info", f.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {e}");
        assert!(e.contains(why) && e.contains(name), "{name}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{name}: one line: {e}");
        assert!(t.elapsed().as_secs_f64() < 2.0, "{name}: {:?}", t.elapsed());
    }
}

/// A model identifier that would name a path outside the unpacked FMU is refused before anything loads.
#[test]
fn a_model_identifier_with_a_path_in_it_is_refused() {
    let d = dir("ident");
    let mut entries =
        glide::fmi::zipfile::read_file(&glide_fmi_testfmus::fmu("linear", 2)).unwrap();
    let md = entries
        .iter_mut()
        .find(|e| e.name == "modelDescription.xml")
        .unwrap();
    md.data = String::from_utf8_lossy(&md.data)
        .replace(
            "modelIdentifier=\"linear\"",
            "modelIdentifier=\"../../../tmp/evil\"",
        )
        .into_bytes();
    let f = d.join("evil.fmu");
    std::fs::write(&f, glide::fmi::zipfile::write(&entries)).unwrap();
    let o = glide(&[
        "fmu",
        "simulate",
        f.to_str().unwrap(),
        "--out",
        d.join("o.csv").to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("is not a file name"), "{e}");
}

/// The archive limits are flags: a real FMU passes the defaults and is refused under tighter ones.
#[test]
fn the_archive_limits_are_overridable() {
    let f = glide_fmi_testfmus::fmu("linear", 2);
    let f = f.to_str().unwrap();
    assert_eq!(glide(&["fmu", "info", f]).status.code(), Some(0));
    let o = glide(&["fmu", "info", f, "--max-entries", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("over the limit of 1"), "{}", stderr(&o));
    let o = glide(&["fmu", "info", f, "--max-unpacked", "100"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("more than the limit of 100 bytes"),
        "{}",
        stderr(&o)
    );
}

/// Nesting past 128 levels, in a file's `Fcn` expression or in a value on the command line, is an error at
/// its position (exit 2), never a stack overflow; the error stays small and ends with its reason.
#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let d = dir("deep");
    let f = d.join("deep_fcn.ron");
    let expr = format!("{}u[0]{}", "(".repeat(20_000), ")".repeat(20_000));
    std::fs::write(
        &f,
        format!(
            r#"Diagram(blocks: {{"c": Constant(value: 1.0), "f": Fcn(expr: "{expr}"), "s": Scope()}},
            connections: [("c", "f"), ("f", "s")])"#
        ),
    )
    .unwrap();
    let pi = pi();
    let deep = format!("{}{}", "[".repeat(20_000), "]".repeat(20_000));
    let set = format!("kp.k={deep}");
    let replace = format!("kp=Gain(k: {deep})");
    for args in [
        vec!["check", f.to_str().unwrap()],
        vec!["check", pi.as_str(), "--set", &set],
        vec!["check", pi.as_str(), "--replace", &replace],
    ] {
        let o = glide(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}", &e[..e.len().min(500)]);
        assert!(
            e.contains("nested deeper than 128 levels"),
            "{}",
            &e[..e.len().min(500)]
        );
        assert!(e.len() < 10_000, "{} bytes of errors", e.len());
    }
}

/// Thirty files of about 300 bytes, each including the next twice, flatten to 2^29 blocks: the size is
/// counted before anything is expanded, so the refusal is immediate (the count 2^29 is the product of the
/// thirty doublings, worked out by hand; it took minutes and gigabytes before).
#[test]
fn subsystems_that_expand_to_too_many_blocks_are_refused_at_once() {
    let d = dir("expand");
    for k in 0..30 {
        let body = if k == 29 {
            r#"Diagram(blocks: {"u": Inport(index: 1), "y": Outport(index: 1)}, connections: [("u", "y")])"#
                .to_string()
        } else {
            format!(
                r#"Diagram(blocks: {{"u": Inport(index: 1), "a": Subsystem(file: "s{n}.ron"),
                   "b": Subsystem(file: "s{n}.ron"), "y": Outport(index: 1)}},
                   connections: [("u", "a"), ("a", "b"), ("b", "y")])"#,
                n = k + 1
            )
        };
        std::fs::write(d.join(format!("s{k}.ron")), body).unwrap();
    }
    let top = d.join("top.ron");
    std::fs::write(
        &top,
        r#"Diagram(blocks: {"c": Constant(value: 1.0), "s": Subsystem(file: "s0.ron"), "o": Scope()},
           connections: [("c", "s"), ("s", "o")])"#,
    )
    .unwrap();
    let (code, e) = glide_within(&["check", top.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{e}");
    // Each level holds Inport + 2 x next + Outport; the innermost 2 blocks: 2 * 2^29 + 2 * (2^29 - 1) blocks.
    let want: u64 = 2 * (1 << 29) + 2 * ((1 << 29) - 1);
    assert!(
        e.contains(&format!("expands to {want} blocks")) && e.contains("at most 1000000"),
        "{e}"
    );
    assert!(e.contains("top.ron:1:"), "{e}");
}

/// 30 000 unconnected inputs are 30 000 problems: the first 50 are shown and the rest counted, so the
/// error output stays small (it was 1.8 GB).
#[test]
fn error_output_is_bounded() {
    let d = dir("many");
    let f = d.join("many.ron");
    let blocks: Vec<String> = (0..30_000)
        .map(|i| format!("\"g{i}\": Gain(k: 1.0)"))
        .collect();
    std::fs::write(
        &f,
        format!(
            "Diagram(blocks: {{{}}}, connections: [])",
            blocks.join(", ")
        ),
    )
    .unwrap();
    let o = glide(&["check", f.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        e.contains("... and 29950 more problems (the first 50 are shown)"),
        "{}",
        &e[..e.len().min(500)]
    );
    assert!(e.len() < 100_000, "{} bytes of errors", e.len());
}

/// A 100 000-block chain: `glide check` and `glide graph` are linear in the blocks and finish in seconds
/// (`graph` was quadratic: 14 s for 40 000 blocks, over a minute for 100 000, in a release build). The
/// 20 s guard is a hang guard, five times the debug build's time, not a benchmark.
#[test]
fn check_and_graph_of_100000_blocks_finish() {
    let d = dir("chain");
    let f = d.join("chain.ron");
    let n = 100_000;
    let mut text = String::from(
        "Diagram(stop_time: 0.1, blocks: {\"c\": Constant(value: 1.0), \"s\": Scope()",
    );
    for i in 0..n {
        text.push_str(&format!(", \"g{i}\": Gain(k: 1.0)"));
    }
    text.push_str("}, connections: [(\"c\", \"g0\")");
    for i in 1..n {
        text.push_str(&format!(", (\"g{}\", \"g{i}\")", i - 1));
    }
    text.push_str(&format!(", (\"g{}\", \"s\")])", n - 1));
    std::fs::write(&f, text).unwrap();
    for cmd in ["check", "graph"] {
        let (code, e) = glide_within(&[cmd, f.to_str().unwrap()]);
        assert_eq!(code, Some(0), "glide {cmd}: {e}");
    }
}

/// Runs glide, killing it after 20 s (a hang is a failure, not a stuck test); gives its exit code and
/// stderr.
fn glide_within(args: &[&str]) -> (Option<i32>, String) {
    run_within(args, false)
}

/// [`glide_within`], with stdout a pipe whose reading end is closed at once when `closed_stdout`.
fn run_within(args: &[&str], closed_stdout: bool) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_glide"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .stdout(if closed_stdout {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    // Stderr is read on its own thread, so a child that fills the pipe still finishes.
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut err = String::new();
        stderr.read_to_string(&mut err).unwrap();
        err
    });
    let t = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return (status.code(), reader.join().unwrap());
        }
        if t.elapsed().as_secs() > 20 {
            child.kill().unwrap();
            panic!("glide {args:?} hung");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Files a diagram names that are no regular files (a device that never ends, a FIFO that would hang the
/// reader, a directory) are refused before reading, with exit 2.
#[cfg(unix)]
#[test]
fn special_files_are_refused_before_reading() {
    let d = dir("special");
    let fifo = d.join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let fifo = fifo.to_str().unwrap();
    let sub = d.join("sub.ron");
    let csv = d.join("csv.ron");
    let mech = d.join("mech.ron");
    std::fs::write(
        &sub,
        format!(r#"Diagram(blocks: {{"p": Subsystem(file: {fifo:?})}}, connections: [])"#),
    )
    .unwrap();
    std::fs::write(
        &csv,
        r#"Diagram(blocks: {"s": SignalFromCsv(file: "/dev/zero"), "o": Scope()}, connections: [("s", "o")])"#,
    )
    .unwrap();
    std::fs::write(
        &mech,
        format!(
            r#"Diagram(blocks: {{"m": Mechanism(file: {:?})}}, connections: [])"#,
            d.to_str().unwrap()
        ),
    )
    .unwrap();
    for args in [
        vec!["check", sub.to_str().unwrap()],
        vec!["check", csv.to_str().unwrap()],
        vec!["check", mech.to_str().unwrap()],
        vec!["check", fifo],
        vec!["ig3", "ik", "--robot", "/dev/zero", "0.5", "0.3", "0.3"],
    ] {
        let (code, e) = glide_within(&args);
        assert_eq!(code, Some(2), "{args:?}: {e}");
        assert!(e.contains("not a regular file"), "{args:?}: {e}");
    }
}

/// A key given twice anywhere (a top-level field, a solver setting, a block parameter, a `--replace`
/// value, a mechanism's frame) is an error naming both positions; RON alone would keep the last silently.
#[test]
fn duplicate_keys_are_errors_with_both_positions() {
    let d = dir("dups");
    let f = d.join("dup.ron");
    std::fs::write(
        &f,
        "Diagram(stop_time: 1.0, stop_time: 2.0, solver: (method: \"rk4\", step: 0.1, step: 0.2),\n  \
         blocks: { \"c\": Constant(value: 1.0, value: 2.0), \"s\": Scope() },\n  connections: [(\"c\", \"s\")])\n",
    )
    .unwrap();
    let o = glide(&["check", f.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for (what, at, first) in [
        ("stop_time", "1:25", "1:9"),
        ("step", "1:76", "1:65"),
        ("value", "2:39", "2:27"),
    ] {
        assert!(
            e.contains(&format!(
                "dup.ron:{at}: `{what}` is given twice (first at {first})"
            )),
            "{what}: {e}"
        );
    }
    let o = glide(&["check", &pi(), "--replace", "kp=Gain(k: 1.0, k: 2.0)"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`k` is given twice"), "{}", stderr(&o));
    let m = d.join("dup.mech.ron");
    std::fs::write(
        &m,
        "Mechanism(name: \"m\", gravity: (0, 0, -9.81), bodies: [\n  Body(name: \"b\", mass: 1.0, com: (0, 0, 0), \
         inertia: Diagonal(0.1, 0.1, 0.1),\n       frames: { \"tip\": (origin: (1, 0, 0)), \"tip\": (origin: (2, 0, 0)) })],\n  \
         joints: [Joint(name: \"j\", type: Revolute, parent: \"ground\", child: \"b\", axis: (0, 1, 0))])\n",
    )
    .unwrap();
    let o = glide(&["mech", "inspect", m.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("`tip`") && e.contains("is given twice (first at 3:18)"),
        "{e}"
    );
}

/// Two sinks that would write one file, or a sink file named like one the run writes itself, are refused
/// before the run (nothing is overwritten, nothing runs).
#[test]
fn sinks_writing_one_file_are_refused_before_the_run() {
    let d = dir("sinkfiles");
    let cases = [
        (
            r#""a": Scope(file: "x.csv"), "b": Scope(file: "x.csv")"#,
            "blocks `a` and `b` would both write `x.csv`",
        ),
        (
            r#""a": Scope(file: "summary.json"), "b": Scope()"#,
            "`summary.json`, which the run writes itself",
        ),
        (
            r#""a": ToFile(file: "log.csv"), "b": Scope()"#,
            "`log.csv`, which the run writes itself",
        ),
        (
            r#""a": Scope(), "b": ToFile(file: "a.csv")"#,
            "would both write `a.csv`",
        ),
    ];
    for (i, (sinks, why)) in cases.iter().enumerate() {
        let f = d.join(format!("d{i}.ron"));
        std::fs::write(
            &f,
            format!(
                r#"Diagram(stop_time: 1.0, blocks: {{ "c": Constant(value: 1.0), {sinks} }},
                connections: [("c", ["a", "b"])])"#
            ),
        )
        .unwrap();
        let out = d.join(format!("out{i}"));
        let o = glide(&[
            "run",
            "-q",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{sinks}: {e}");
        assert!(e.contains(why), "{sinks}: {e}");
        assert!(!out.join("summary.json").exists(), "{sinks}: the run ran");
    }
}

/// The Isoglide3's dynamics at a pose where a leg folds (leg 2's reach is zero at (0.05, −0.02, 0): its
/// margin |sin(θ22 − θ21)| is 0, as `glide ig3 ik` shows) are not defined: refused naming the leg and the
/// margin (exit 2), where they were printed as numbers (a mass matrix with a zero column).
#[test]
fn dynamics_at_a_singular_pose_are_refused() {
    let o = glide(&["ig3", "dynamics", "--pose", "0.05", "-0.02", "0"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("singular for leg 2 (margin 0.000000"), "{e}");
    assert!(String::from_utf8_lossy(&o.stdout).is_empty());
    // A regular pose of the paper's circle still answers.
    let o = glide(&["ig3", "dynamics", "--pose", "0.5", "0.25", "0.35"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// A shape that cannot be drawn (a negative radius, a NaN point) is refused when the mechanism is loaded,
/// naming the body and the shape, not later when its animation is written.
#[test]
fn invalid_geometry_is_refused_at_load() {
    let d = dir("geometry");
    for (shape, why) in [
        ("Sphere(radius: -0.1)", "finite, positive radius"),
        (
            "Cylinder(radius: 0.01, from: (0, 0, 0), to: (0, 0, 0))",
            "two different finite end points",
        ),
        ("Box(size: (0.1, 0.0, 0.1))", "positive edge lengths"),
        (
            "Points([(0, 0, 0), (1, NaN, 0)])",
            "every point must be finite",
        ),
    ] {
        let m = d.join("m.mech.ron");
        std::fs::write(
            &m,
            format!(
                "Mechanism(name: \"m\", gravity: (0, 0, -9.81), bodies: [\n  Body(name: \"b\", mass: 1.0, \
                 com: (0, 0, 0), inertia: Diagonal(0.1, 0.1, 0.1), geometry: [{shape}])],\n  joints: \
                 [Joint(name: \"j\", type: Revolute, parent: \"ground\", child: \"b\", axis: (0, 1, 0))])\n"
            ),
        )
        .unwrap();
        let o = glide(&["mech", "inspect", m.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{shape}: {e}");
        assert!(
            e.contains("body `b`") && e.contains("shape 0") && e.contains(why),
            "{shape}: {e}"
        );
    }
}
