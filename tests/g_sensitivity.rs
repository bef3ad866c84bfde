//! A realistic MEMS gyro (`--realistic`: each scale factor and coupling drawn with 1σ 1 %,
//! each g-sensitivity coefficient with 1σ 0.1 °/s/g, 80 Hz vibration) calibrated as the
//! paper does, off-line and then in flight: a tumble test of the same gyro (`sim --scenario
//! tumble`) fitted by `tune --tumble` into the gains file's `[g_sensitivity]`, which `fuse`
//! applies with the recording's accelerometer; the cross-axis states learn the rate map in
//! flight. On the aerobatic sequence, three gyros (seeds 1–3): at least 95 % of fixes fused,
//! no resets, the truth inside the 1σ 55–80 % of the time on every axis. The same gains
//! without `[g_sensitivity]` are printed beside them (docs/fusion.md).

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;

fn run(args: &[&std::ffi::OsStr]) -> String {
    common::ok(&common::bin().args(args).output().unwrap())
}

fn sim(scenario: &str, seed: u64, extra: &[&str], out: &Path) {
    let mut args: Vec<std::ffi::OsString> = ["sim", "--scenario", scenario, "--gyro", "mems"]
        .iter()
        .map(Into::into)
        .collect();
    args.extend(["--gyro-hz", "100", "--seed"].iter().map(Into::into));
    args.push(seed.to_string().into());
    args.extend(extra.iter().map(Into::into));
    args.push("-o".into());
    args.push(out.into());
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(std::ffi::OsString::as_os_str).collect();
    run(&refs);
}

/// `fuse --profile mems --misalignment-states --gains GAINS` of `rec`: (fused, gated,
/// resets) from its summary line, and `eval --json`'s truth inside 1σ per axis.
fn fuse(rec: &Path, gains: &Path, dir: &Path) -> ((u64, u64, u64), [f64; 3]) {
    let fused = dir.join("fused.mcap");
    let out = common::bin()
        .args([
            "fuse",
            "--profile",
            "mems",
            "--misalignment-states",
            "--gains",
        ])
        .arg(gains)
        .arg(rec)
        .arg("-o")
        .arg(&fused)
        .output()
        .unwrap();
    let summary = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{summary}");
    let number_before = |word: &str| -> u64 {
        let at = summary.find(word).unwrap();
        summary[..at]
            .split_whitespace()
            .last()
            .unwrap()
            .parse()
            .unwrap()
    };
    let counts = (
        number_before(" fused"),
        number_before(" gated out"),
        number_before(" resets"),
    );
    let eval: serde_json::Value = serde_json::from_str(&run(&[
        "eval".as_ref(),
        fused.as_os_str(),
        "--json".as_ref(),
    ]))
    .unwrap();
    let w = &eval["within_1sigma"];
    let inside = ["yaw", "pitch", "roll"].map(|k| w[k].as_f64().unwrap());
    (counts, inside)
}

#[test]
fn a_tumble_calibration_and_the_cross_axis_states_keep_a_realistic_gyro_honest() {
    let scratch = common::scratch();
    let dir = scratch.path();
    // One noise model for every run: a 20-minute static bench of the gyro type.
    let bench = dir.join("static.mcap");
    sim("static", 1, &["--duration", "1200"], &bench);
    let allan = dir.join("allan.json");
    std::fs::write(
        &allan,
        run(&[
            "allan".as_ref(),
            bench.as_os_str(),
            "--json".as_ref(),
            "--no-chart".as_ref(),
        ]),
    )
    .unwrap();
    let tune = |tumble: Option<&Path>, out: &Path| {
        let mut c = common::bin();
        c.arg("tune").arg(&allan).arg("--gps-static").arg(&bench);
        if let Some(t) = tumble {
            c.arg("--tumble").arg(t);
        }
        common::ok(&c.arg("-o").arg(out).output().unwrap());
    };
    let plain = dir.join("plain.toml");
    tune(None, &plain);
    let mut without_failed = 0;
    for seed in 1..=3 {
        let tumble = dir.join(format!("tumble-{seed}.mcap"));
        sim("tumble", seed, &["--realistic"], &tumble);
        let gains = dir.join(format!("gains-{seed}.toml"));
        tune(Some(&tumble), &gains);
        let text = std::fs::read_to_string(&gains).unwrap();
        assert!(text.contains("[g_sensitivity]"), "{text}");
        let flight = dir.join(format!("aerobatic-{seed}.mcap"));
        sim("aerobatic", seed, &["--realistic"], &flight);
        let ((fused, gated, resets), inside) = fuse(&flight, &gains, dir);
        let ((f0, g0, r0), inside0) = fuse(&flight, &plain, dir);
        eprintln!(
            "seed {seed}: with the tumble fit {fused} of {} fused, {resets} resets, inside 1σ {inside:.2?}; without {f0} of {}, {r0} resets, {inside0:.2?}",
            fused + gated,
            f0 + g0
        );
        assert!(fused as f64 >= 0.95 * (fused + gated) as f64 && resets == 0);
        assert!(
            inside.iter().all(|x| (0.55..=0.80).contains(x)),
            "seed {seed}: {inside:?}"
        );
        if r0 > 0 || inside0.iter().any(|x| *x < 0.55) {
            without_failed += 1;
        }
    }
    assert!(
        without_failed > 0,
        "the g-sensitivity made no difference anywhere"
    );
}
