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
    let d = std::env::temp_dir().join(format!("glide-hostile-{}-{name}", std::process::id()));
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
        let mut child = Command::new(env!("CARGO_BIN_EXE_glide"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the reading end before the child writes (it is still starting up).
        drop(child.stdout.take());
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let status = child.wait().unwrap();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(status.code(), Some(0), "{args:?}: {err}");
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
