//! Glide FMI import: FMUs (FMI 2.0 and 3.0, co-simulation and model exchange) as diagram blocks.
//!
//! - [`md`]: `modelDescription.xml` (variables, interfaces, default experiment, ModelStructure).
//! - [`unpack`]: the archive unpacked into a temporary directory, the platform binary.
//! - [`ffi`]: the FMI C API loaded with libloading, one [`ffi::Instance`] type over both versions.
//! - [`block`]: the `Fmu` block.
//! - [`zipfile`]: a minimal ZIP reader and writer.
//!
//! The FFI layer is the one place in Glide with `unsafe` code: calls into the FMU's library, each with
//! arguments built to the standard's signatures.
#![deny(missing_docs)]
#![allow(unsafe_code)]

pub mod block;
mod error;
pub mod ffi;
pub mod md;
pub mod unpack;
pub mod zipfile;

pub use block::{FmuBlock, register};
pub use error::FmiError;
pub use ffi::Kind;
pub use md::ModelDescription;
pub use unpack::{Fmu, Limits};
