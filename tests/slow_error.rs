//! The GPS slow-error states through the command line (`fuse --gps-slow-error-deg`): a
//! recording whose fixes carry a slow error, fused with and without them, beside the
//! scale-factor states, and the options' refusals.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use common::{bin, fused, ok};
use glass_ahrs::eval::Report;

/// `sim --scenario flight --seed 12` with 0.3° of slow error over 60 s on its fixes and
/// `extra`, into `dir`: the recording's path.
fn slow_error_flight(dir: &std::path::Path, extra: &[&str]) -> std::path::PathBuf {
    let rec = dir.join("flight.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "flight", "--seed", "12"])
        .args(["--gps-correlated-deg", "0.3", "--gps-correlated-tau", "60"])
        .args(extra)
        .arg("-o")
        .arg(&rec)
        .output()
        .unwrap());
    rec
}

#[test]
fn fuse_with_the_slow_error_states_keeps_the_sigma_honest_and_says_what_they_learnt() {
    let dir = common::scratch();
    let rec = slow_error_flight(dir.path(), &[]);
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

/// A gyro 1 % off in scale and fixes with 0.3° of slow error over 60 s (flight, seed 12):
/// the scale states alone take the fixes' slow error for the gyro's and claim far too
/// much; with the slow-error states beside them (the three sets updated together) every
/// axis is better and the 1σ holds the truth more than half the time.
#[test]
fn the_slow_error_states_work_beside_the_scale_states() {
    let dir = common::scratch();
    let rec = slow_error_flight(
        dir.path(),
        &[
            "--gyro",
            "mems",
            "--gyro-hz",
            "100",
            "--scale-error-pct",
            "1",
        ],
    );
    let fused = |extra: &[&str]| fused(dir.path(), &rec, extra);
    let (scale, _) = fused(&["--profile", "mems", "--scale-states"]);
    let (both, said) = fused(&[
        "--profile",
        "mems",
        "--scale-states",
        "--gps-slow-error-deg",
        "0.3",
    ]);
    assert!(said.contains("GPS slow error at the end"), "{said}");
    let inside = |r: &Report| {
        [
            r.within_1sigma.yaw,
            r.within_1sigma.pitch,
            r.within_1sigma.roll,
        ]
    };
    let rms = |r: &Report| {
        [
            r.aided.rms_deg.yaw,
            r.aided.rms_deg.pitch,
            r.aided.rms_deg.roll,
        ]
    };
    println!(
        "scale states: 1σ {:?} rms {:?}; with the slow-error states: 1σ {:?} rms {:?}",
        inside(&scale),
        rms(&scale),
        inside(&both),
        rms(&both)
    );
    // Measured: 17 / 20 / 22 % and 0.33 / 0.29 / 0.31°; 74 / 54 / 80 % and 0.22 / 0.19 /
    // 0.17°.
    assert!(inside(&scale).iter().all(|f| *f < 0.3));
    assert!(inside(&both).iter().all(|f| *f >= 0.5));
    assert!(rms(&both).iter().zip(rms(&scale)).all(|(b, s)| *b < s));
}
