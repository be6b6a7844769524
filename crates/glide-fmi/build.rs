//! Builds the C shim for FMI 2's variadic logger callback.
fn main() {
    println!("cargo:rerun-if-changed=csrc/fmi2_logger.c");
    cc::Build::new()
        .file("csrc/fmi2_logger.c")
        .warnings(true)
        .compile("glide_fmi2_logger");
}
