//! The harness every fuzz target runs in: a panic aborts (so the fuzzer records it as a crash), and each
//! input is handed to the target as bytes. With the `afl` feature the inputs come from AFL++'s persistent
//! loop, many per process; without it one input is read from stdin (to replay a finding).
//!
//! Why AFL++ and not cargo-fuzz: cargo-fuzz (libFuzzer) needs a nightly toolchain for `-Z sanitizer`,
//! and only the stable toolchain can be installed here. Rustc's stable `-C passes=sancov-module` emits the
//! same trace-pc-guard coverage AFL++'s compiler runtime reads, and Debian packages AFL++, so the
//! fuzzer is `afl-fuzz` and `/usr/lib/afl/afl-compiler-rt.o` with no further crate (scripts/fuzz.sh).
#![deny(missing_docs)]

use std::io::Read;

/// Runs `target` on every input the fuzzer gives (or on stdin once), aborting on a panic.
pub fn fuzz(mut target: impl FnMut(&[u8])) {
    std::panic::set_hook(Box::new(|info| {
        eprintln!("{info}");
        std::process::abort();
    }));
    #[cfg(feature = "afl")]
    afl::each_input(&mut target);
    #[cfg(not(feature = "afl"))]
    {
        let mut input = Vec::new();
        if std::io::stdin().read_to_end(&mut input).is_ok() {
            target(&input);
        }
    }
}

/// The text of an input, if it is UTF-8 (the loaders read only UTF-8 files; others are refused earlier).
pub fn text(input: &[u8]) -> Option<&str> {
    std::str::from_utf8(input).ok()
}

/// AFL++'s persistent mode: the fork server starts once the target is set up, and each forked process
/// runs many inputs.
#[cfg(feature = "afl")]
#[allow(unsafe_code)]
mod afl {
    use super::Read;

    // The markers afl-fuzz looks for in the binary to turn on persistent mode and the deferred fork server.
    static PERSISTENT: &[u8] = b"##SIG_AFL_PERSISTENT##\0";
    static DEFERRED: &[u8] = b"##SIG_AFL_DEFER_FORKSRV##\0";

    unsafe extern "C" {
        fn __afl_manual_init();
        fn __afl_persistent_loop(max: u32) -> i32;
    }

    /// Inputs a process runs before the fork server starts a fresh one.
    const PER_PROCESS: u32 = 10_000;

    /// Starts the fork server and runs `target` on each input from stdin, which afl-fuzz rewinds.
    pub(super) fn each_input(target: &mut dyn FnMut(&[u8])) {
        // Read, so the linker keeps the markers.
        let _ = unsafe {
            (
                std::ptr::read_volatile(&PERSISTENT),
                std::ptr::read_volatile(&DEFERRED),
            )
        };
        // SAFETY: both functions come from AFL++'s runtime, linked in by scripts/fuzz.sh; they take and
        // keep no Rust data.
        unsafe { __afl_manual_init() };
        let mut input = Vec::new();
        while unsafe { __afl_persistent_loop(PER_PROCESS) } != 0 {
            input.clear();
            if std::io::stdin().read_to_end(&mut input).is_ok() {
                target(&input);
            }
        }
    }
}
