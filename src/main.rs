//! The glide binary.
fn main() {}
