//! Glide diagram files: the RON format mirroring a Simulink model, loaded with positions so every error names
//! its file, line and column and the block concerned.
//!
//! [`load_file`] checks the syntax with the `ron` crate, reads the document into a spanned tree, flattens
//! subsystem files (with their `variables`), applies `--set` overrides, builds blocks from a
//! [`glide_core::Registry`] and compiles the [`glide_core::Model`].
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod error;
mod load;
mod size;
pub use glide_ron as tree;

pub use error::{Diagnostic, LoadError, Sources};
pub use load::{
    ENABLE_PORT, FROM, FlatBlock, FlatLink, GOTO, INPORT, LoadOptions, Loaded, OUTPORT, Override,
    SUBSYSTEM, TRIGGER_PORT, builtin_docs, load_file, load_str,
};
