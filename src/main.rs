//! The `glide` binary: see `glide --help`.

use std::process::ExitCode;

fn main() -> ExitCode {
    glide_cli::main()
}
