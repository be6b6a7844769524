//! Writes the fuzzers' starting inputs into the directory given: the shipped diagrams and mechanisms,
//! and the test FMUs and their model descriptions. Usage: `fuzz-seeds OUT` (makes OUT/<target>/).

use std::path::{Path, PathBuf};

fn main() -> std::process::ExitCode {
    let Some(out) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: fuzz-seeds OUT");
        return std::process::ExitCode::from(2);
    };
    match write_seeds(&out) {
        Ok(n) => {
            println!("wrote {n} seeds under {}", out.display());
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(1)
        }
    }
}

/// Copies every seed; gives how many.
fn write_seeds(out: &Path) -> std::io::Result<usize> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut n = 0;
    let mut put = |target: &str, name: &str, bytes: &[u8]| -> std::io::Result<()> {
        let d = out.join(target);
        std::fs::create_dir_all(&d)?;
        n += 1;
        std::fs::write(d.join(name), bytes)
    };
    for (target, dir) in [
        ("diagram", root.join("diagrams")),
        ("diagram", root.join("diagrams/subsystems")),
        ("mechanism", root.join("diagrams/mechanisms")),
    ] {
        for e in std::fs::read_dir(dir)? {
            let p = e?.path();
            if p.extension().is_some_and(|x| x == "ron") {
                let name = p.file_name().and_then(|s| s.to_str()).unwrap_or("seed");
                put(target, name, &std::fs::read(&p)?)?;
            }
        }
    }
    for model in ["linear", "bouncingball", "feedthrough"] {
        for version in [2, 3] {
            let fmu = glide_fmi_testfmus::fmu(model, version);
            let bytes = std::fs::read(&fmu)?;
            let name = format!("{model}-fmi{version}");
            // The fmu target's first byte: odd, the archive itself; even, a model description to wrap.
            put(
                "fmu",
                &format!("{name}.fmu"),
                &[&[1u8][..], &bytes].concat(),
            )?;
            let entries = glide_fmi::zipfile::read(&bytes).map_err(std::io::Error::other)?;
            if let Some(md) = entries.iter().find(|e| e.name == "modelDescription.xml") {
                put("model-description", &format!("{name}.xml"), &md.data)?;
                put(
                    "fmu",
                    &format!("{name}.xml"),
                    &[&[0u8][..], &md.data].concat(),
                )?;
            }
        }
    }
    Ok(n)
}
