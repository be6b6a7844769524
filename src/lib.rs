//! Glide re-exports.
pub use glide_core as core;
