//! Helpers of the tests that run the real binary.

use std::path::PathBuf;
use std::process::{Command, Output};

/// The `glass-ahrs` binary Cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
}

/// A path `name` in this test process's own temporary folder `glass-ahrs-<suite>-<pid>`.
///
/// # Panics
/// If the folder cannot be made.
pub fn tmp_in(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("glass-ahrs-{suite}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The command's stdout; a failed run fails the test with its status and both streams.
///
/// # Panics
/// If the command failed.
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "status {:?}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}
