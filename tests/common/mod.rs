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

/// `fuse REC -o DIR/fused.mcap EXTRA…`, which must succeed: its evaluation (the default
/// bias tolerance) and stderr.
///
/// # Panics
/// If the command fails or its output cannot be evaluated.
pub fn fused(
    dir: &std::path::Path,
    rec: &std::path::Path,
    extra: &[&str],
) -> (glass_ahrs::eval::Report, String) {
    let out_path = dir.join("fused.mcap");
    let out = bin()
        .arg("fuse")
        .arg(rec)
        .arg("-o")
        .arg(&out_path)
        .args(extra)
        .output()
        .unwrap();
    ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let report = glass_ahrs::eval::load(
        &out_path,
        glass_ahrs::eval::DEFAULT_BIAS_TOLERANCE_DPS,
        |_| {},
    )
    .unwrap();
    (report, stderr)
}

/// The fixes fused, the fixes gated out and the resets a `fuse` summary line says.
///
/// # Panics
/// If `summary` does not say them.
pub fn fix_counts(summary: &str) -> (u64, u64, u64) {
    let number_before = |word: &str| -> u64 {
        let at = summary
            .find(word)
            .unwrap_or_else(|| panic!("no `{word}` in {summary}"));
        summary[..at]
            .split_whitespace()
            .last()
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no number before `{word}` in {summary}"))
    };
    (
        number_before(" fused"),
        number_before(" gated out"),
        number_before(" resets"),
    )
}

/// The numbers a `fuse` summary lists after `label`, `a / b / c` up to `end` (each may
/// carry a leading `×`).
///
/// # Panics
/// If `summary` does not say `label`, or a number does not parse.
pub fn numbers_after(summary: &str, label: &str, end: char) -> Vec<f64> {
    summary
        .split(label)
        .nth(1)
        .and_then(|rest| rest.split(end).next())
        .unwrap_or_else(|| panic!("no `{label}` in {summary}"))
        .split(" / ")
        .map(|x| {
            let x = x.trim().trim_start_matches('×');
            x.parse()
                .unwrap_or_else(|_| panic!("`{x}` after `{label}` in {summary}"))
        })
        .collect()
}

/// Runs `cmd` with `-o target` added, which must fail saying `says` and leave `target`
/// unwritten (`what` names the case in a failure).
///
/// # Panics
/// If the command succeeds, says something else, or writes the output.
pub fn refused(mut cmd: Command, target: &std::path::Path, says: &str, what: &str) {
    let run = cmd.arg("-o").arg(target).output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && stderr.contains(says),
        "{what}: {stderr}"
    );
    assert!(!target.exists(), "{what}: {} written", target.display());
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

/// A real log's reference attitude `r` (`[yaw, pitch, roll]`, °) at `t_ns`, as the
/// recording's `/truth/attitude`.
///
/// # Panics
/// If the recording cannot be written.
pub fn write_reference(w: &mut glass_format::Writer, t_ns: u64, r: [f64; 3]) {
    use glass_format::{Message, TruthMsg, round_dp};
    w.write(
        t_ns,
        &Message::Truth(TruthMsg {
            yaw_deg: round_dp(r[0], 5),
            pitch_deg: round_dp(r[1], 5),
            roll_deg: round_dp(r[2], 5),
            bias_p_dps: None,
            bias_q_dps: None,
            bias_r_dps: None,
        }),
    )
    .unwrap();
}

/// A GPS attitude made from a real log's reference `r` (°) plus the simulator's GPS
/// noise (0.2 / 0.1 / 0.15° 1σ, yaw / pitch / roll), as the recording's `/gps/attitude`.
///
/// # Panics
/// If the recording cannot be written.
pub fn write_fix_from_reference(
    w: &mut glass_format::Writer,
    t_ns: u64,
    r: [f64; 3],
    rng: &mut glass_sim::rng::Rng,
) {
    use glass_core::Euler;
    use glass_format::{GpsAttitudeMsg, Message, round_dp};
    let sigma_deg = [0.2, 0.1, 0.15];
    let e = Euler::from_degrees(
        r[0] + rng.gaussian() * sigma_deg[0],
        r[1] + rng.gaussian() * sigma_deg[1],
        r[2] + rng.gaussian() * sigma_deg[2],
    )
    .to_degrees_normalized();
    w.write(
        t_ns,
        &Message::GpsAttitude(GpsAttitudeMsg {
            yaw_deg: round_dp(e[0], 3),
            pitch_deg: round_dp(e[1], 3),
            roll_deg: round_dp(e[2], 3),
            valid: true,
            sigma_deg: None,
            slow_sigma_deg: None,
        }),
    )
    .unwrap();
}
