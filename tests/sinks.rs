//! Plotting and file sinks through the real CLI: the PNG and SVG plots decode and have the requested size;
//! the MAT file round-trips through an independent reader of the Level 5 format.

use std::path::PathBuf;
use std::process::Command;

fn run(text: &str, name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-sinks-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("d.ron");
    std::fs::write(&f, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_glide"))
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    d
}

const DIAGRAM: &str = r#"Diagram(stop_time: 1.0, solver: (method: "rk4", step: 0.1), blocks: {
  "c": Clock(), "s": Sine(amplitude: 2.0),
  "scope": Scope(inputs: 2, title: "Sine and clock", ylabel: "value", width: 640, height: 360),
  "xy": XYGraph(plot: "svg", width: 400, height: 300),
  "path": Plot3D(width: 500, height: 500),
  "m": Mux(inputs: 3),
  "tf": ToFile(format: "mat", inputs: 2),
}, connections: [("c", ["scope.in1", "xy.x", "m.in1", "tf.in1"]), ("s", ["scope.in2", "xy.y", "m.in2", "m.in3", "tf.in2"]), ("m", "path")])"#;

#[test]
fn plots_decode_and_have_the_requested_size() {
    let d = run(DIAGRAM, "plots");
    for (file, w, h) in [("scope.png", 640, 360), ("path.png", 500, 500)] {
        let img = image::open(d.join(file))
            .unwrap_or_else(|e| panic!("{file}: {e}"))
            .to_rgb8();
        assert_eq!(img.dimensions(), (w, h), "{file}");
        // Not blank: drawn pixels of several colours.
        let distinct: std::collections::HashSet<_> = img.pixels().map(|p| p.0).collect();
        assert!(distinct.len() > 10, "{file} looks blank");
    }
    let svg = std::fs::read_to_string(d.join("xy.svg")).unwrap();
    assert!(
        svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "an SVG document"
    );
    assert!(
        svg.contains(r#"width="400""#) && svg.contains(r#"height="300""#),
        "requested size"
    );
    assert!(
        svg.contains("<polyline") || svg.contains("<path"),
        "has a curve"
    );
    // The scope's CSV is there too.
    let csv = std::fs::read_to_string(d.join("scope.csv")).unwrap();
    assert_eq!(csv.lines().next(), Some("time,c.y[0],s.y[0]"));
}

/// A reader of the Level 5 MAT format (as specified in MathWorks' "MAT-File Format" document): the 128-byte
/// header, then tagged data elements; each miMATRIX holds array flags, dimensions, a name and the data.
fn read_mat(bytes: &[u8]) -> Vec<(String, u32, usize, usize, Vec<u8>)> {
    assert_eq!(&bytes[..10], b"MATLAB 5.0");
    assert_eq!(
        &bytes[124..128],
        &[0x00, 0x01, b'I', b'M'],
        "version 0x0100, little-endian"
    );
    let u32_at = |b: &[u8], i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
    let mut out = Vec::new();
    let mut i = 128;
    while i < bytes.len() {
        let (ty, size) = (u32_at(bytes, i), u32_at(bytes, i + 4) as usize);
        assert_eq!(ty, 14, "miMATRIX");
        let body = &bytes[i + 8..i + 8 + size];
        let mut j = 0;
        let mut sub = Vec::new();
        while j < body.len() {
            let (t, n) = (u32_at(body, j), u32_at(body, j + 4) as usize);
            sub.push((t, body[j + 8..j + 8 + n].to_vec()));
            j += 8 + n.next_multiple_of(8);
        }
        assert_eq!(
            (sub[0].0, sub[1].0, sub[2].0),
            (6, 5, 1),
            "flags, dimensions, name"
        );
        let class = u32_at(&sub[0].1, 0) & 0xFF;
        let (rows, cols) = (u32_at(&sub[1].1, 0) as usize, u32_at(&sub[1].1, 4) as usize);
        out.push((
            String::from_utf8(sub[2].1.clone()).unwrap(),
            class,
            rows,
            cols,
            sub[3].1.clone(),
        ));
        i += 8 + size.next_multiple_of(8);
    }
    out
}

#[test]
fn mat_output_round_trips() {
    let d = run(DIAGRAM, "mat");
    let vars = read_mat(&std::fs::read(d.join("tf.mat")).unwrap());
    let names: Vec<&str> = vars.iter().map(|v| v.0.as_str()).collect();
    assert_eq!(names, ["time", "signals", "names"]);
    let doubles = |b: &[u8]| {
        b.chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect::<Vec<_>>()
    };
    let (_, class, rows, cols, data) = &vars[0];
    assert_eq!((*class, *rows, *cols), (6, 11, 1), "double 11×1");
    let time = doubles(data);
    // The output grid is start + k × interval.
    assert_eq!(time, (0..=10).map(|k| k as f64 * 0.1).collect::<Vec<_>>());
    let (_, class, rows, cols, data) = &vars[1];
    assert_eq!((*class, *rows, *cols), (6, 11, 2));
    let sig = doubles(data);
    // Column-major: the first column is the clock, the second 2 sin(t).
    for k in 0..11 {
        assert_eq!(sig[k], time[k]);
        assert!((sig[11 + k] - 2.0 * time[k].sin()).abs() < 1e-12);
    }
    let (_, class, rows, cols, data) = &vars[2];
    assert_eq!((*class, *rows), (4, 2), "char matrix, one row per signal");
    let units: Vec<u16> = data
        .chunks(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let row = |r: usize| {
        String::from_utf16(&(0..*cols).map(|k| units[k * rows + r]).collect::<Vec<_>>()).unwrap()
    };
    assert_eq!((row(0).trim_end(), row(1).trim_end()), ("c.y[0]", "s.y[0]"));
}

#[test]
fn a_legend_names_the_curves_and_a_wrong_count_is_an_error_at_the_block() {
    let ok = r#"Diagram(stop_time: 0.5, solver: (method: "rk4", step: 0.1), blocks: {
      "c": Clock(), "s": Sine(),
      "scope": Scope(inputs: 2, legend: ["time", "sine"], plot: "svg"),
    }, connections: [("c", "scope.in1"), ("s", "scope.in2")])"#;
    let d = run(ok, "legend");
    let svg = std::fs::read_to_string(d.join("scope.svg")).unwrap();
    assert!(
        svg.contains("\nsine\n") && svg.contains("\ntime\n"),
        "legend names in the SVG"
    );
    let bad = ok.replace(r#"legend: ["time", "sine"]"#, r#"legend: ["only one"]"#);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("glide-sinks-{}-badlegend", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("d.ron"), bad).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(["check", dir.join("d.ron").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("block `scope`")
            && err.contains("`legend` has 1 names but the plot has 2 curves"),
        "{err}"
    );
}
