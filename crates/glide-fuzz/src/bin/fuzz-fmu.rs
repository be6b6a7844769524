//! Fuzz target: an FMU archive through `Fmu::open_with` (the ZIP reader, the archive checks and limits,
//! unpacking into a private directory, the model description); no FMU code is loaded.

fn main() {
    let Ok(dir) = tempfile::tempdir() else {
        std::process::exit(70);
    };
    let path = dir.path().join("input.fmu");
    // Small limits keep each run fast; the limits themselves are what is checked.
    let limits = glide_fmi::Limits {
        max_unpacked: 8 << 20,
        max_entries: 256,
    };
    glide_fuzz::fuzz(|input| {
        if std::fs::write(&path, input).is_ok() {
            let _ = glide_fmi::Fmu::open_with(&path, limits);
        }
    });
}
