//! Helpers of the test suites: the real binary, its output, and temporary folders.

#![allow(dead_code, reason = "each suite uses a part of the helpers")]

use std::process::{Command, Output};

/// The `glass-ahrs` binary Cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
}

/// A temporary folder of one test's own, removed when it is dropped: tests that run in
/// parallel never write the same file.
///
/// # Panics
/// If the folder cannot be made.
pub fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("glass-ahrs-test-")
        .tempdir()
        .unwrap()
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
