//! A realistic MEMS gyro (`--realistic`: each scale factor and coupling drawn with 1σ 1 %,
//! each g-sensitivity coefficient with 1σ 0.1 °/s/g, 80 Hz vibration) calibrated as the
//! paper does, off-line and then in flight: a tumble test of the same gyro (`sim --scenario
//! tumble`) fitted by `tune --tumble` into the gains file's `[g_sensitivity]`, which `fuse`
//! applies with the recording's accelerometer; the cross-axis states learn the rate map in
//! flight. On the aerobatic sequence, three gyros (seeds 1–3): at least 95 % of fixes fused,
//! no resets, the truth inside the 1σ 55–80 % of the time on every axis. The same gains
//! without `[g_sensitivity]` are printed beside them (docs/fusion.md).
//!
//! And for a gyro nobody has tumbled: the g-sensitivity learnt in flight by its states
//! (`--g-sensitivity-states`, with the cross-axis ones), the same targets, and what they
//! learnt against the tumble's fit.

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
    let (counts, inside, _) = fuse_with(rec, gains, dir, &[]);
    (counts, inside)
}

/// [`fuse`] with `extra` options, and the summary line.
fn fuse_with(
    rec: &Path,
    gains: &Path,
    dir: &Path,
    extra: &[&str],
) -> ((u64, u64, u64), [f64; 3], String) {
    let fused = dir.join(format!(
        "fused-{}.mcap",
        rec.file_stem().unwrap().to_string_lossy()
    ));
    let out = common::bin()
        .args(["fuse", "--profile", "mems", "--misalignment-states"])
        .args(extra)
        .arg("--gains")
        .arg(gains)
        .arg(rec)
        .arg("-o")
        .arg(&fused)
        .output()
        .unwrap();
    let summary = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{summary}");
    let counts = common::fix_counts(&summary);
    let eval: serde_json::Value = serde_json::from_str(&run(&[
        "eval".as_ref(),
        fused.as_os_str(),
        "--json".as_ref(),
    ]))
    .unwrap();
    let w = &eval["within_1sigma"];
    let inside = ["yaw", "pitch", "roll"].map(|k| w[k].as_f64().unwrap());
    (counts, inside, summary)
}

/// A 20-minute static bench of the gyro type, its Allan fit and the gains `tune` makes
/// from them (no tumble): `(allan.json, gains.toml, bench.mcap)`.
fn bench_gains(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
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
    let plain = dir.join("plain.toml");
    tune(&allan, &bench, None, &plain);
    (allan, plain, bench)
}

/// `tune ALLAN --gps-static BENCH [--tumble TUMBLE] -o OUT`.
fn tune(allan: &Path, bench: &Path, tumble: Option<&Path>, out: &Path) {
    let mut c = common::bin();
    c.arg("tune").arg(allan).arg("--gps-static").arg(bench);
    if let Some(t) = tumble {
        c.arg("--tumble").arg(t);
    }
    common::ok(&c.arg("-o").arg(out).output().unwrap());
}

#[test]
fn a_tumble_calibration_and_the_cross_axis_states_keep_a_realistic_gyro_honest() {
    let scratch = common::scratch();
    let dir = scratch.path();
    // One noise model for every run: a 20-minute static bench of the gyro type.
    let (allan, plain, bench) = bench_gains(dir);
    let mut without_failed = 0;
    for seed in 1..=3 {
        let tumble = dir.join(format!("tumble-{seed}.mcap"));
        sim("tumble", seed, &["--realistic"], &tumble);
        let gains = dir.join(format!("gains-{seed}.toml"));
        tune(&allan, &bench, Some(&tumble), &gains);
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

/// The learnt `G` from `fuse`'s summary ("g-sensitivity learnt, °/s/g (rows p, q, r): a b c /
/// d e f / g h i").
fn learnt(summary: &str) -> [[f64; 3]; 3] {
    let at = summary.find("(rows p, q, r): ").unwrap() + "(rows p, q, r): ".len();
    // To the end of the line or the summary's next part, whichever comes first.
    let line = summary[at..].lines().next().unwrap();
    let text = line.split("; ").next().unwrap();
    let rows: Vec<Vec<f64>> = text
        .split(" / ")
        .map(|r| {
            r.split_whitespace()
                .take(3)
                .map(|x| x.trim_end_matches(';').parse().unwrap())
                .collect()
        })
        .collect();
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| rows[i][j]))
}

#[test]
fn g_sensitivity_states_learn_it_in_flight_without_a_tumble() {
    let scratch = common::scratch();
    let dir = scratch.path();
    let (_, plain, _) = bench_gains(dir);
    for seed in 1..=3 {
        let flight = dir.join(format!("aerobatic-{seed}.mcap"));
        sim("aerobatic", seed, &["--realistic"], &flight);
        let ((fused, gated, resets), inside, summary) =
            fuse_with(&flight, &plain, dir, &["--g-sensitivity-states"]);
        // What the same gyro's tumble test finds (within 0.005 °/s/g of the truth,
        // tests/characterize.rs).
        let tumble = dir.join(format!("tumble-{seed}.mcap"));
        sim("tumble", seed, &["--realistic"], &tumble);
        let fit: serde_json::Value = serde_json::from_str(&run(&[
            "characterize".as_ref(),
            "tumble".as_ref(),
            tumble.as_os_str(),
            "--json".as_ref(),
            "--no-chart".as_ref(),
        ]))
        .unwrap();
        let g = learnt(&summary);
        eprintln!(
            "seed {seed}: {fused} of {} fused, {resets} resets, inside 1σ {inside:.2?}; learnt {g:?}, tumble {}",
            fused + gated,
            fit["g_sensitivity_dps_per_g"]
        );
        assert!(
            fused as f64 >= 0.95 * (fused + gated) as f64 && resets == 0,
            "seed {seed}: {summary}"
        );
        assert!(
            inside.iter().all(|x| (0.55..=0.80).contains(x)),
            "seed {seed}: {inside:?}"
        );
        // The columns the sequence's specific force moves along (x, the pull's z): within
        // 0.03 °/s/g of the tumble's, a third of the terms' 1σ. A coordinated sequence
        // hardly moves the lateral force (y): that column is poorly observed (learnt
        // 0.06–0.08 °/s/g off on some terms), and not asserted.
        for (i, row) in g.iter().enumerate() {
            for j in [0, 2] {
                let want = fit["g_sensitivity_dps_per_g"][i][j].as_f64().unwrap();
                assert!(
                    (row[j] - want).abs() < 0.03,
                    "seed {seed}, G[{i}][{j}]: learnt {} against {want}",
                    row[j]
                );
            }
        }
    }
}
