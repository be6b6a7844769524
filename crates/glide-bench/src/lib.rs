//! Shared fixtures for the Glide benchmarks.
