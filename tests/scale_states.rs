//! Scale-factor states (`Config::rate_map_states`, `--scale-states`): a MEMS gyro whose
//! axes read 1 % (1σ) off, flown through the aerobatic sequence (loop, aileron roll,
//! vertical up-line: rates of 60–180 °/s). Without the states the filter gates fixes,
//! resets and is too sure of itself; with them it learns each axis' scale factor, fuses
//! the fixes and stays honest. With the cross-axis states too (`--misalignment-states`) it
//! does as well on the same gyro (its couplings are 0, and the filter finds them near 0).
//! Without states, the motion noise (`Config::motion_noise`, the `mems` profile's 1 % of
//! the rotation) keeps the filter honest through the same errors.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_ahrs::eval::{FusedRun, fuse_simulation};
use glass_core::{Config, GyroProfile, RateMapStates};
use glass_sim::{GyroErrors, Scenario, SimOptions, Simulator};

fn options(seed: u64) -> SimOptions {
    let mut opts = SimOptions::new(Scenario::Aerobatic, seed);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gyro_errors = Some(GyroErrors::scale_only(0.01));
    opts
}

fn run(seed: u64, states: Option<RateMapStates>) -> FusedRun {
    run_with(seed, states, 0.0)
}

fn run_with(seed: u64, states: Option<RateMapStates>, motion_noise: f64) -> FusedRun {
    let cfg = Config {
        noise: GyroProfile::Mems.noise_model(),
        rate_map_states: states,
        motion_noise,
        ..Config::default()
    };
    fuse_simulation(&options(seed), cfg).unwrap()
}

fn fused_fraction(r: &FusedRun) -> f64 {
    let c = &r.counters;
    c.gps_accepted as f64 / (c.gps_accepted + c.gps_gated) as f64
}

#[test]
fn scale_states_learn_a_one_percent_scale_error_in_aerobatics() {
    for seed in [1, 2] {
        let truth = Simulator::new(options(seed))
            .unwrap()
            .drawn_gyro_errors()
            .unwrap()
            .rate_map;
        let without = run(seed, None);
        let with = run(seed, Some(RateMapStates::mems(false)));
        let full = run(seed, Some(RateMapStates::mems(true)));
        let (rw, rs, rf) = (without.report(), with.report(), full.report());
        eprintln!(
            "seed {seed}: truth scale {:?}\n without: {:?} rms {:?} 1σ {:?}\n with: {:?} rms {:?} 1σ {:?} scale {:?}\n full: {:?} rms {:?} 1σ {:?} cross {:?}",
            [
                truth[(0, 0)] - 1.0,
                truth[(1, 1)] - 1.0,
                truth[(2, 2)] - 1.0
            ],
            without.counters,
            rw.aided.rms_deg,
            rw.within_1sigma,
            with.counters,
            rs.aided.rms_deg,
            rs.within_1sigma,
            with.last.unwrap().gyro_scale_error,
            full.counters,
            rf.aided.rms_deg,
            rf.within_1sigma,
            full.last.unwrap().gyro_cross_axis,
        );
        // What the states are for: the scale error alone makes the filter gate fixes.
        assert!(without.counters.gps_gated >= 30, "{:?}", without.counters);

        for (name, r, report) in [("scale", &with, &rs), ("misalignment", &full, &rf)] {
            assert!(fused_fraction(r) >= 0.95, "{name}: {:?}", r.counters);
            assert_eq!(r.counters.resets, 0, "{name}: {:?}", r.counters);
            let inside = report.within_1sigma;
            for frac in [inside.yaw, inside.pitch, inside.roll] {
                assert!(
                    (0.55..=0.85).contains(&frac),
                    "{name}: inside 1σ {inside:?}"
                );
            }
            let (a, b) = (report.aided.rms_deg, rw.aided.rms_deg);
            assert!(
                a.yaw < b.yaw && a.pitch < b.pitch && a.roll < b.roll,
                "{name}: rms {a:?} not below {b:?} without the states"
            );
            // Each scale factor learnt to a tenth of the 1 % error's 1σ.
            let est = r.last.unwrap().gyro_scale_error.unwrap();
            for i in 0..3 {
                let err = est[i] - (truth[(i, i)] - 1.0);
                assert!(err.abs() <= 0.001, "{name}: scale {est:?}, truth {truth}");
            }
        }
        // The couplings the gyro does not have are found near 0: within a fifth of their
        // 1 % prior (measured: 0.0011 at most, seeds 1 and 2; they show less than the
        // scale factors, which each turn about its own axis shows).
        let cross = full.last.unwrap().gyro_cross_axis.unwrap();
        assert!(cross.iter().all(|c| c.abs() <= 0.002), "cross {cross:?}");
    }
}

/// Honest over the gyros a 1 % model stands for: eight gyros (seeds), each axis' scale
/// error a draw of 1σ 1 %. A draw beyond 1σ is covered less (seed 2's yaw axis reads 1.6 %
/// off: 44 % inside), which is what a 1σ model means; the mean over the eight is what must
/// lie in 55–80 %, and no gyro may be far too sure of itself (under 40 %).
#[test]
fn motion_noise_keeps_the_filter_honest_through_scale_errors() {
    const SEEDS: u64 = 8;
    let mut sum = [0.0; 3];
    for seed in 1..=SEEDS {
        let without = run(seed, None);
        let r = run_with(seed, None, GyroProfile::Mems.motion_noise());
        let report = r.report();
        let inside = report.within_1sigma;
        eprintln!(
            "seed {seed}: {:?} rms {:?} 1σ {inside:?}; without: gated {} resets {}",
            r.counters, report.aided.rms_deg, without.counters.gps_gated, without.counters.resets
        );
        assert!(without.counters.gps_gated >= 30, "{:?}", without.counters);
        assert!(fused_fraction(&r) >= 0.95, "{:?}", r.counters);
        assert_eq!(r.counters.resets, 0, "{:?}", r.counters);
        for (k, frac) in [inside.yaw, inside.pitch, inside.roll]
            .into_iter()
            .enumerate()
        {
            assert!(frac >= 0.40, "seed {seed}: inside 1σ {inside:?}");
            sum[k] += frac;
        }
    }
    let mean = sum.map(|s| s / SEEDS as f64);
    eprintln!("mean inside 1σ {mean:?}");
    assert!(
        mean.iter().all(|m| (0.55..=0.80).contains(m)),
        "mean inside 1σ {mean:?}"
    );
}
