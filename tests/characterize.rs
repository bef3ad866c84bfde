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
use glass_sim::{GyroErrors, Scenario, SimOptions, Simulator};

#[test]
fn the_rate_table_gives_back_the_drawn_scale_factors_and_couplings() {
    let dir = common::scratch();
    let rec = dir.path().join("table.mcap");
    let chart = dir.path().join("table.png");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "rate-table", "--gyro", "mems"])
            .args(["--gyro-hz", "100", "--realistic", "--seed", "3", "-o"])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let json = common::ok(
        &common::bin()
            .args(["characterize", "rate-table", "--json", "--chart"])
            .arg(&chart)
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mut opts = SimOptions::new(Scenario::RateTable, 3);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gyro_errors = Some(GyroErrors::bmi088());
    let truth = Simulator::new(opts)
        .unwrap()
        .drawn_gyro_errors()
        .unwrap()
        .rate_map;
    // 24 steps and 25 rests.
    assert!(doc["plateaus"].as_u64().unwrap() >= 48, "{doc}");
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
        // table's turning moves (under 0.1 % of 300 °/s).
        assert!(
            f["nonlinearity_pct_fs"].as_f64().unwrap() < 0.1,
            "{name}: {f}"
        );
    }
    assert!(std::fs::metadata(&chart).unwrap().len() > 10_000);

    // A recording without a rate table says so.
    let bench = dir.path().join("bench.mcap");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "static", "--duration", "60", "-o"])
            .arg(&bench)
            .output()
            .unwrap(),
    );
    let out = common::bin()
        .args(["characterize", "rate-table", "--no-chart"])
        .arg(&bench)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("no axis turned"),
        "{err}"
    );
}

#[test]
fn the_tumble_test_gives_back_the_drawn_g_sensitivity() {
    let dir = common::scratch();
    let rec = dir.path().join("tumble.mcap");
    let chart = dir.path().join("tumble.png");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "tumble", "--gyro", "mems"])
            .args(["--gyro-hz", "100", "--realistic", "--seed", "4", "-o"])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let json = common::ok(
        &common::bin()
            .args(["characterize", "tumble", "--json", "--chart"])
            .arg(&chart)
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mut opts = SimOptions::new(Scenario::Tumble, 4);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gyro_errors = Some(GyroErrors::bmi088());
    // rad/s per m/s² → °/s per g.
    let truth = Simulator::new(opts)
        .unwrap()
        .drawn_gyro_errors()
        .unwrap()
        .g_map
        * (9.806_65_f64 * 180.0 / std::f64::consts::PI);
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
    assert!(std::fs::metadata(&chart).unwrap().len() > 10_000);

    // A bench recording in one position says so.
    let bench = dir.path().join("bench.mcap");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "static", "--duration", "60", "-o"])
            .arg(&bench)
            .output()
            .unwrap(),
    );
    let out = common::bin()
        .args(["characterize", "tumble", "--no-chart"])
        .arg(&bench)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("positions at rest"),
        "{err}"
    );
}
