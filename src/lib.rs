//! Glide: a Rust-native block-diagram and multibody simulation toolchain.
//!
//! This package provides the `glide` binary (its command line is `src/cli/`) and, for Rust users, the
//! workspace crates re-exported and [`registry`], every block type the command line knows.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub use glide_anim as anim;
pub use glide_blocks as blocks;
pub use glide_core as core;
pub use glide_diagram as diagram;
pub use glide_fmi as fmi;
pub use glide_ig3 as ig3;
pub use glide_multibody as multibody;
pub use glide_sweep as sweep;

use glide_core::{Registry, RegistryError};

/// Every block type: the block library, the multibody blocks, the Isoglide3 blocks, the animation sink,
/// the FMU block, and the names the diagram loader reserves (`Subsystem`, `Inport`, `Outport`). A name
/// registered twice is an error.
pub fn registry() -> Result<Registry, RegistryError> {
    let mut reg = Registry::new();
    glide_blocks::register(&mut reg)?;
    glide_multibody::block::register(&mut reg)?;
    glide_ig3::blocks::register(&mut reg)?;
    glide_anim::register(&mut reg, Some(glide_ig3::blocks::drawn_mechanism))?;
    glide_fmi::register(&mut reg)?;
    for (name, doc) in glide_diagram::builtin_docs() {
        reg.reserve(name, doc)?;
    }
    Ok(reg)
}
