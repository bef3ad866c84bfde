//! The GPS slow-error states through the command line (`fuse --gps-slow-error-deg`): a
//! recording whose fixes carry a slow error, fused with and without them, and the options'
//! refusals.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use common::{bin, ok};
use glass_ahrs::eval::{DEFAULT_BIAS_TOLERANCE_DPS, Report, load};
use std::path::Path;

/// `fuse REC -o OUT EXTRA…` (into `dir`), which must succeed: its evaluation and stderr.
fn fused(dir: &Path, rec: &Path, extra: &[&str]) -> (Report, String) {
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
    let report = load(&out_path, DEFAULT_BIAS_TOLERANCE_DPS, |_| {}).unwrap();
    (report, stderr)
}

#[test]
fn fuse_with_the_slow_error_states_keeps_the_sigma_honest_and_says_what_they_learnt() {
    let dir = common::scratch();
    let rec = dir.path().join("flight.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "flight", "--seed", "12"])
        .args([
            "--gps-correlated-deg",
            "0.3",
            "--gps-correlated-tau",
            "60",
            "-o",
        ])
        .arg(&rec)
        .output()
        .unwrap());
    let fused = |extra: &[&str]| fused(dir.path(), &rec, extra);
    let (without, said) = fused(&[]);
    assert!(!said.contains("slow error"), "{said}");
    let (with, said) = fused(&["--gps-slow-error-deg", "0.3", "--gps-slow-error-tau", "60"]);
    assert!(said.contains("GPS slow error at the end"), "{said}");
    let inside = |r: &Report| {
        [
            r.within_1sigma.yaw,
            r.within_1sigma.pitch,
            r.within_1sigma.roll,
        ]
    };
    println!(
        "without: {:?} rms {:?}; with: {:?} rms {:?}",
        inside(&without),
        without.aided.rms_deg,
        inside(&with),
        with.aided.rms_deg
    );
    assert!(inside(&without).iter().all(|f| *f < 0.35));
    assert!(inside(&with).iter().all(|f| (0.55..=0.85).contains(f)));
    assert!(with.aided.rms_deg.max() < without.aided.rms_deg.max());
}

#[test]
fn the_slow_error_options_say_what_is_wrong_and_write_nothing() {
    let dir = common::scratch();
    let rec = dir.path().join("static.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "static", "--duration", "5", "-o"])
        .arg(&rec)
        .output()
        .unwrap());
    for (args, says) in [
        (
            vec!["--gps-slow-error-deg", "0"],
            "--gps-slow-error-deg must be above 0 and at most 10",
        ),
        (
            vec!["--gps-slow-error-deg", "11"],
            "--gps-slow-error-deg must be above 0 and at most 10",
        ),
        (
            vec!["--gps-slow-error-deg", "0.3", "--gps-slow-error-tau", "0.5"],
            "--gps-slow-error-tau must be from 1 to 86400 s",
        ),
        (
            vec!["--gps-slow-error-deg", "0.3", "--paper"],
            "--gps-slow-error-deg needs the quaternion filter",
        ),
        (
            vec!["--gps-slow-error-deg", "0.3", "--scale-states"],
            "--gps-slow-error-deg needs the quaternion filter without rate-map states",
        ),
    ] {
        let mut cmd = bin();
        cmd.arg("fuse").arg(&rec).args(&args);
        common::refused(
            cmd,
            &dir.path().join("never.mcap"),
            says,
            &format!("{args:?}"),
        );
    }
}

/// The simulated carrier-phase receiver's fixes state their own slow 1σ (its line bias and
/// antenna pattern, uncalibrated): it sizes the states whatever `--gps-slow-error-deg`
/// says, and they take a third or so off pitch and roll (docs/fusion.md, seeds 1–3).
#[test]
fn a_receiver_that_states_its_slow_sigma_sizes_the_states() {
    let dir = common::scratch();
    for seed in ["1", "2"] {
        let rec = dir.path().join(format!("flight-{seed}.mcap"));
        ok(&bin()
            .args(["sim", "--scenario", "flight", "--gps", "carrier-phase"])
            .args(["--seed", seed, "-o"])
            .arg(&rec)
            .output()
            .unwrap());
        let fused = |extra: &[&str]| fused(dir.path(), &rec, extra).0;
        let without = fused(&[]);
        let with = fused(&["--gps-slow-error-deg", "0.2"]);
        let other = fused(&["--gps-slow-error-deg", "2"]);
        let (a, b) = (without.aided.rms_deg, with.aided.rms_deg);
        println!("seed {seed}: rms {a:?} → {b:?}");
        // Every fix states its slow 1σ: the option's value is never used.
        assert_eq!(other.aided.rms_deg, b);
        assert!(
            b.pitch < 0.9 * a.pitch && b.roll < 0.9 * a.roll,
            "{a:?} → {b:?}"
        );
        assert!(b.yaw <= a.yaw, "{a:?} → {b:?}");
        for f in [
            with.within_1sigma.yaw,
            with.within_1sigma.pitch,
            with.within_1sigma.roll,
        ] {
            assert!((0.55..=0.85).contains(&f), "{:?}", with.within_1sigma);
        }
    }
}
