//! Helpers shared by the CLI integration tests: the binary, repository
//! paths, and a runner that prints the command, exit code and output.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `tireeye` binary with progress bars off.
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tireeye"));
    c.arg("--quiet");
    c
}

/// A path relative to the repository root.
pub fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Runs `cmd`, printing it, its exit code and its output for failed tests.
pub fn run(mut cmd: Command) -> Output {
    let shown = format!("{cmd:?}");
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {shown}: {e}"));
    eprintln!(
        "$ {shown}\nexit: {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
