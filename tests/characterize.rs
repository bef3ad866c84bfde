//! The bench tests of `characterize` on the simulator's bench recordings, a realistic MEMS
//! gyro (`--realistic`: each axis' scale factor and each coupling drawn with 1σ 1 %, each
//! g-sensitivity coefficient with 1σ 0.1 °/s/g): `rate-table` (±10, ±30, ±100, ±300 °/s
//! about each axis in turn, rests between) gives back the drawn scale factors and
//! couplings; `tumble` (each body axis up and then down) the drawn g-sensitivity.
//! (`thermal` is in tests/temperature.rs.)

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_core::GyroProfile;
use glass_sim::{DrawnErrors, GyroErrors, Scenario, SimOptions, Simulator};

/// `sim --scenario SCENARIO` of a 100 Hz realistic MEMS gyro (`seed`) through
/// `characterize TEST --json --chart`: the JSON, and the gyro's drawn errors. The chart must
/// have been written.
fn bench(scenario: Scenario, test: &str, seed: u64) -> (serde_json::Value, DrawnErrors) {
    let dir = common::scratch();
    let rec = dir.path().join("bench.mcap");
    let chart = dir.path().join("bench.png");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", scenario.name(), "--gyro", "mems"])
            .args(["--gyro-hz", "100", "--realistic", "--seed"])
            .arg(seed.to_string())
            .arg("-o")
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let json = common::ok(
        &common::bin()
            .args(["characterize", test, "--json", "--chart"])
            .arg(&chart)
            .arg(&rec)
            .output()
            .unwrap(),
    );
    assert!(std::fs::metadata(&chart).unwrap().len() > 10_000);
    let mut opts = SimOptions::new(scenario, seed);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gyro_errors = Some(GyroErrors::bmi088());
    let truth = Simulator::new(opts).unwrap().drawn_gyro_errors().unwrap();
    (serde_json::from_str(&json).unwrap(), truth)
}

/// `characterize TEST` of a bench recording at rest in one position fails saying `says`.
fn refuses_a_static_bench(test: &str, says: &str) {
    let dir = common::scratch();
    let bench = dir.path().join("bench.mcap");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "static", "--duration", "60", "-o"])
            .arg(&bench)
            .output()
            .unwrap(),
    );
    let out = common::bin()
        .args(["characterize", test, "--no-chart"])
        .arg(&bench)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains(says), "{err}");
}

/// `--no-chart`: the numbers, and no chart written (none beside the input, where the
/// default one goes).
#[test]
fn no_chart_writes_no_chart() {
    for (test, says) in [("rate-table", "scale error"), ("tumble", "positions")] {
        let dir = common::scratch();
        let rec = dir.path().join("bench.mcap");
        common::ok(
            &common::bin()
                .args(["sim", "--scenario", test, "--gyro", "mems", "-o"])
                .arg(&rec)
                .output()
                .unwrap(),
        );
        let out = common::bin()
            .args(["characterize", test, "--no-chart"])
            .arg(&rec)
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{test}: {said}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains(says),
            "{test}: {}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert!(!said.contains("chart:"), "{test}: {said}");
        let written: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n.to_string_lossy().ends_with(".png"))
            .collect();
        assert!(written.is_empty(), "{test}: {written:?}");
    }
}

#[test]
fn the_rate_table_gives_back_the_drawn_scale_factors_and_couplings() {
    for seed in [1, 3] {
        rate_table_of_seed(seed);
    }
    // A recording without a rate table says so.
    refuses_a_static_bench("rate-table", "no axis turned");
}

fn rate_table_of_seed(seed: u64) {
    let (doc, drawn) = bench(Scenario::RateTable, "rate-table", seed);
    let truth = drawn.rate_map;
    // 24 steps and 25 rests, every one.
    assert_eq!(doc["plateaus"].as_u64(), Some(49), "seed {seed}: {doc}");
    for (a, name) in ["p", "q", "r"].into_iter().enumerate() {
        let f = &doc["axes"][name];
        let scale = f["scale_error"].as_f64().unwrap();
        assert!(
            (scale - (truth[(a, a)] - 1.0)).abs() <= 5e-4,
            "{name}: {scale} against {}",
            truth[(a, a)] - 1.0
        );
        for b in 0..3 {
            if b != a {
                // Axis b reads truth[(b, a)] of axis a's rate.
                let c = f["coupling"][b].as_f64().unwrap();
                assert!(
                    (c - truth[(b, a)]).abs() <= 5e-4,
                    "{name} → {b}: {c} against {}",
                    truth[(b, a)]
                );
            }
        }
        assert_eq!(f["plateaus"].as_u64(), Some(8), "{name}: {f}");
        // No nonlinearity is simulated: what is left is noise and the g-sensitivity the
        // table's turning moves (under 0.1 % of 300 °/s), and no asymmetry.
        assert!(
            f["nonlinearity_pct_fs"].as_f64().unwrap() < 0.1,
            "{name}: {f}"
        );
        assert!(f["asymmetry"].as_f64().unwrap().abs() < 1e-3, "{name}: {f}");
    }
}

/// A gyro whose scale is other one way than the other (`sim --gyro-asymmetry-pct 2`, with
/// 1 % scale errors): the rate table gives back each axis' drawn asymmetry and scale
/// error, and the line's nonlinearity shows it (the V a term in `|ω|` makes).
#[test]
fn the_rate_table_gives_back_the_drawn_asymmetry() {
    let dir = common::scratch();
    let rec = dir.path().join("bench.mcap");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "rate-table", "--gyro", "mems"])
            .args(["--gyro-hz", "100", "--seed", "2", "--scale-error-pct", "1"])
            .args(["--gyro-asymmetry-pct", "2", "-o"])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let json = common::ok(
        &common::bin()
            .args(["characterize", "rate-table", "--json", "--no-chart"])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mut opts = SimOptions::new(Scenario::RateTable, 2);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gyro_errors = Some(GyroErrors {
        asymmetry_sigma: 0.02,
        ..GyroErrors::scale_only(0.01)
    });
    let drawn = Simulator::new(opts).unwrap().drawn_gyro_errors().unwrap();
    for (a, name) in ["p", "q", "r"].into_iter().enumerate() {
        let f = &doc["axes"][name];
        let (asymmetry, scale) = (
            f["asymmetry"].as_f64().unwrap(),
            f["scale_error"].as_f64().unwrap(),
        );
        let truth = drawn.asymmetry[a];
        println!("{name}: asymmetry {asymmetry:+.5} (drawn {truth:+.5}), scale {scale:+.5}");
        assert!(truth.abs() > 1e-3, "{name}: drawn {truth}");
        assert!(
            (asymmetry - truth).abs() <= 5e-4,
            "{name}: {asymmetry} against {truth}"
        );
        assert!(
            (scale - (drawn.rate_map[(a, a)] - 1.0)).abs() <= 5e-4,
            "{name}: {scale} against {}",
            drawn.rate_map[(a, a)] - 1.0
        );
        // The line through the plateaus leaves the V of the `|ω|` term: about half its
        // depth at the largest rate, 50·a % of full scale (20·a asked).
        let nonlinearity = f["nonlinearity_pct_fs"].as_f64().unwrap();
        assert!(nonlinearity > 20.0 * truth.abs(), "{name}: {f}");
    }
}

#[test]
fn the_tumble_test_gives_back_the_drawn_g_sensitivity() {
    let (doc, drawn) = bench(Scenario::Tumble, "tumble", 4);
    // rad/s per m/s² → °/s per g.
    let truth = drawn.g_map * (9.806_65_f64 * 180.0 / std::f64::consts::PI);
    // Six positions and the return to level.
    assert!(doc["positions"].as_u64().unwrap() >= 6, "{doc}");
    for k in 0..3 {
        for j in 0..3 {
            let g = doc["g_sensitivity_dps_per_g"][k][j].as_f64().unwrap();
            // 0.005 °/s/g: a twentieth of the coefficients' 1σ.
            assert!(
                (g - truth[(k, j)]).abs() <= 0.005,
                "G[{k}][{j}] = {g} against {}",
                truth[(k, j)]
            );
        }
    }
    // A bench recording in one position says so.
    refuses_a_static_bench("tumble", "positions at rest");
}
