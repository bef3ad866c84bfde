//! `characterize rate-table` on the simulator's rate table (`sim --scenario rate-table`:
//! ±10, ±30, ±100, ±300 °/s about each axis in turn, rests between) with a realistic MEMS
//! gyro (`--realistic`: each axis' scale factor and each coupling drawn with 1σ 1 %): the
//! command finds every plateau and gives back the gyro's drawn scale factors and couplings.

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
