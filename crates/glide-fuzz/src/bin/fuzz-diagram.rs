//! Fuzz target: a diagram file's text through the whole loader (syntax, subsystems, overrides, every
//! registered block's parameter checks, compilation), in an empty directory so named files are absent.

fn main() {
    let Ok(reg) = glide::registry() else {
        std::process::exit(70);
    };
    let Ok(dir) = tempfile::tempdir() else {
        std::process::exit(70);
    };
    let opts = glide_diagram::LoadOptions::default();
    glide_fuzz::fuzz(|input| {
        if let Some(text) = glide_fuzz::text(input) {
            let _ = glide_diagram::load_str("fuzz.ron", text, dir.path(), &reg, &opts);
        }
    });
}
