//! Helpers shared by the end-to-end tests that start `glide serve`.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

/// A running `glide serve --port 0` (stopped with SIGTERM when dropped, so it removes its run
/// directories) and its port.
pub struct Server(
    pub Child,
    pub u16,
    #[allow(dead_code)] BufReader<std::process::ChildStdout>,
);

impl Server {
    /// The directory the server writes its runs under (its second line of output).
    #[allow(dead_code)]
    pub fn runs_dir(&mut self) -> std::path::PathBuf {
        let mut line = String::new();
        self.2.read_line(&mut line).unwrap();
        let p = line
            .trim()
            .strip_prefix("(runs are written under ")
            .and_then(|l| l.split_once(';'))
            .map(|(p, _)| p)
            .unwrap_or_else(|| panic!("no runs directory in `{line}`"));
        p.into()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.0.id().to_string()])
            .status();
        for _ in 0..100 {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts the server from the project root; its first line gives the port.
pub fn start_server() -> Server {
    start_server_with(&[])
}

/// Starts the server from the project root with further options.
pub fn start_server_with(extra: &[&str]) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_glide"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["serve", "--port", "0"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    // Kept open for the server's life: it keeps printing to it.
    let mut out = BufReader::new(child.stdout.take().unwrap());
    out.read_line(&mut line).unwrap();
    assert!(
        line.starts_with("Glide control page: http://127.0.0.1:"),
        "{line}"
    );
    let port = line
        .trim()
        .trim_end_matches('/')
        .rsplit(':')
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no URL in `{line}`"));
    Server(child, port, out)
}
