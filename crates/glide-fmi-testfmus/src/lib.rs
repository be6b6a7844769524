//! Test FMUs for Glide's FMI import, built from `csrc/` by `build.rs` into FMI 2.0 and 3.0 `.fmu` files:
//! `linear` (first-order system, with a `fail_at` error switch), `vanderpol` (only one instance per
//! process), `bouncingball` (state events), `stair` (time events), `feedthrough` (direct and no
//! feedthrough) and `probe` (a first-order system whose outputs count the writes and repeated calls an
//! importer makes), each with model exchange and co-simulation.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use std::path::PathBuf;

/// The models.
pub const MODELS: [&str; 6] = [
    "linear",
    "vanderpol",
    "bouncingball",
    "stair",
    "feedthrough",
    "probe",
];

/// Path of the `.fmu` of `model` for FMI `version` (2 or 3). `linear-nodostep` lacks `fmiXDoStep`;
/// `linear-win64only` has its binary for Windows only.
pub fn fmu(model: &str, version: u32) -> PathBuf {
    PathBuf::from(env!("OUT_DIR")).join(format!("{model}-fmi{version}.fmu"))
}
