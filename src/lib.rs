//! Glide: a Rust-native block-diagram and multibody simulation toolchain.
//!
//! This package provides the `glide` binary and re-exports the workspace crates for Rust users.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub use glide_anim as anim;
pub use glide_blocks as blocks;
pub use glide_cli as cli;
pub use glide_core as core;
pub use glide_diagram as diagram;
pub use glide_multibody as multibody;
