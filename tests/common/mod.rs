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

/// What a box started with `--serve 127.0.0.1:0` prints first on stdout: the page's address
/// (`HOST:PORT`, from the URL line) and, when `with_code` (a live box), the pairing code
/// from the line after it.
///
/// # Panics
/// If stdout is not piped or the lines are not what the box prints.
pub fn served(child: &mut std::process::Child, with_code: bool) -> (String, Option<String>) {
    use std::io::BufRead as _;
    let mut out = std::io::BufReader::new(child.stdout.take().expect("stdout piped"));
    let mut url = String::new();
    out.read_line(&mut url).unwrap();
    let addr = url
        .trim()
        .strip_prefix("http://")
        .unwrap_or_else(|| panic!("printed {url:?}, not the page's URL"))
        .trim_end_matches('/')
        .to_owned();
    let code = with_code.then(|| {
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        line.trim_end()
            .strip_prefix("pairing code: ")
            .unwrap_or_else(|| panic!("printed {line:?} after the URL"))
            .to_owned()
    });
    (addr, code)
}
