//! Allan-variance analysis against independent references: NIST SP 1065's test set (unit
//! test in src/allan), and simulated gyros whose noise terms are known.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_core::allan::{analyse, octave_grid};
use glass_sim::rng::Rng;

/// Rates (°/s) every `tau0` of a gyro with white rate noise `n` (°/√s) and a bias random
/// walk driven by `k` (°/s/√s).
fn gyro(n: f64, k: f64, tau0: f64, count: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let mut bias = 0.0;
    (0..count)
        .map(|_| {
            bias += k * tau0.sqrt() * rng.gaussian();
            bias + n / tau0.sqrt() * rng.gaussian()
        })
        .collect()
}

#[test]
fn known_white_noise_and_rate_random_walk_come_back_within_their_stated_uncertainty() {
    // The simulator's Horizon gyro: N = 0.05 °/√s, K = √3·N/300 °/s/√s; 100 Hz for 10 hours
    // (the rate random walk shows only at the longest τ).
    let (n, k, tau0) = (0.05, 3f64.sqrt() * 0.05 / 300.0, 0.01);
    let (mut n_inside, mut k_inside) = (0, 0);
    let runs = 8;
    for seed in 1..=runs {
        let rates = gyro(n, k, tau0, 3_600_000, seed);
        let (_, f) = analyse(&rates, tau0, &octave_grid(rates.len()));
        eprintln!(
            "seed {seed}: N {:.5} ± {:.5}, K {:.6} ± {:.6} (truth {n}, {k:.6})",
            f.arw.value, f.arw.pm95, f.rrw.value, f.rrw.pm95
        );
        n_inside += usize::from((f.arw.value - n).abs() <= f.arw.pm95);
        k_inside += usize::from((f.rrw.value - k).abs() <= f.rrw.pm95);
        // The stated uncertainties are informative: well under a percent for N, under half
        // for K.
        assert!(f.arw.pm95 < 0.01 * n && f.rrw.pm95 < 0.5 * k, "{f:?}");
        assert_eq!(f.bias_model, "random walk", "seed {seed}");
        // The fitted curve passes through N at τ = 1 s, as read off the paper's Fig. 1.
        let at1 = glass_core::allan::model_adev(&f, 1.0);
        assert!((at1 - n).abs() < 0.01 * n, "{at1} vs {n}");
    }
    // The intervals are 95 %: over 8 runs the truth is inside at least 6 times (a false
    // failure has a probability of 0.6 %). Measured: N 8 of 8, K 7 of 8.
    assert!(
        n_inside >= 6 && k_inside >= 6,
        "N inside {n_inside}/{runs}, K inside {k_inside}/{runs}"
    );
}

#[test]
fn white_noise_alone_is_a_random_constant_bias() {
    let (n, tau0) = (0.002, 0.01);
    let rates = gyro(n, 0.0, tau0, 720_000, 9);
    let (_, f) = analyse(&rates, tau0, &octave_grid(rates.len()));
    assert!((f.arw.value - n).abs() <= f.arw.pm95, "{f:?}");
    assert_eq!(f.bias_model, "random constant", "{f:?}");
}

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
}

fn run_ok(cmd: &mut std::process::Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `sim --scenario static` with each profile, analysed by `allan --json`: the profile's own
/// parameters come back within the stated 95 % intervals, with the bias model the paper
/// found (random walk for the Horizon, random constant for the fiber-optic gyro), and the
/// chart is written.
#[test]
fn allan_returns_the_simulated_profiles() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    for (profile, n, k, model) in [
        ("horizon", 0.05, 3f64.sqrt() * 0.05 / 300.0, "random walk"),
        ("fog", 0.002, 0.0, "random constant"),
    ] {
        let rec = tmp(&format!("static-{profile}.mcap"));
        run_ok(
            bin()
                .args([
                    "sim",
                    "--scenario",
                    "static",
                    "--duration",
                    "36000",
                    "--seed",
                    "1",
                ])
                .args(["--gyro", profile, "-o"])
                .arg(&rec),
        );
        let chart = tmp(&format!("static-{profile}.png"));
        let json: serde_json::Value = serde_json::from_str(&run_ok(
            bin()
                .arg("allan")
                .arg(&rec)
                .arg("--json")
                .arg("--chart")
                .arg(&chart),
        ))
        .unwrap();
        for axis in ["p", "q", "r"] {
            let a = &json["axes"][axis];
            let fit = &a["fit"];
            let got_n = fit["arw_deg_per_sqrt_s"].as_f64().unwrap();
            let pm_n = fit["arw_deg_per_sqrt_s_pm95"].as_f64().unwrap();
            assert!(
                (got_n - n).abs() <= pm_n,
                "{profile} {axis}: N {got_n} ± {pm_n} vs {n}"
            );
            let got_k = fit["rrw_dps_per_sqrt_s"].as_f64().unwrap();
            let pm_k = fit["rrw_dps_per_sqrt_s_pm95"].as_f64().unwrap();
            assert!(
                (got_k - k).abs() <= pm_k,
                "{profile} {axis}: K {got_k} ± {pm_k} vs {k}"
            );
            assert_eq!(fit["bias_model"], model, "{profile} {axis}");
            assert!(fit["bias_instability_dps"].as_f64().is_some());
            let taus = a["tau_s"].as_array().unwrap();
            assert_eq!(taus.len(), a["adev_dps"].as_array().unwrap().len());
            // Octaves from the sample interval up to a third of the record.
            assert!((taus[0].as_f64().unwrap() - 0.05).abs() < 1e-12);
            assert!(taus.last().unwrap().as_f64().unwrap() <= 36000.0 / 3.0);
        }
        assert!(std::fs::metadata(&chart).unwrap().len() > 10_000);
    }
}

#[test]
fn allan_evaluates_exactly_the_tau_given_and_refuses_others() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let rec = tmp("short.mcap");
    run_ok(
        bin()
            .args([
                "sim",
                "--scenario",
                "static",
                "--duration",
                "3600",
                "--seed",
                "2",
                "-o",
            ])
            .arg(&rec),
    );
    let json: serde_json::Value =
        serde_json::from_str(&run_ok(bin().arg("allan").arg(&rec).args([
            "--json",
            "--no-chart",
            "--tau",
            "1,10,100",
        ])))
        .unwrap();
    assert_eq!(
        json["axes"]["q"]["tau_s"],
        serde_json::json!([1.0, 10.0, 100.0])
    );
    let out = bin()
        .arg("allan")
        .arg(&rec)
        .args(["--no-chart", "--tau", "0.07"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("multiple of the sample interval"));
    // A recording without gyro data says so.
    let empty = tmp("empty.mcap");
    std::fs::write(&empty, b"not an mcap").unwrap();
    let out = bin().arg("allan").arg(&empty).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("empty.mcap"));
}

/// The bundled default gains are exactly what the documented commands make (docs/tuning.md):
/// a 10-hour `sim --scenario static` recording, `allan --json`, `tune`.
#[test]
fn the_bundled_gains_are_what_tune_makes() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (profile, bias) in [("horizon", "0.041667"), ("fog", "0.008333"), ("mems", "1")] {
        let rec = tmp(&format!("static-{profile}.mcap"));
        run_ok(
            bin()
                .args(["sim", "--scenario", "static", "--gyro", profile])
                .args(["--duration", "36000", "--seed", "1", "-o"])
                .arg(&rec),
        );
        let json = tmp(&format!("static-{profile}.json"));
        let out = run_ok(bin().arg("allan").arg(&rec).args(["--json", "--no-chart"]));
        std::fs::write(&json, out).unwrap();
        let gains = tmp(&format!("{profile}.toml"));
        run_ok(
            bin()
                .arg("tune")
                .arg(&json)
                .arg("--gps-static")
                .arg(&rec)
                .args(["--bias-initial-dps", bias, "-o"])
                .arg(&gains),
        );
        let made = std::fs::read_to_string(&gains).unwrap();
        let bundled =
            std::fs::read_to_string(root.join(format!("assets/gains/{profile}.toml"))).unwrap();
        // The file names in `made_by` differ only by the temporary directory's absence.
        assert_eq!(made, bundled, "assets/gains/{profile}.toml is stale");
    }
}

#[test]
fn fuse_with_the_bundled_gains_is_the_default_and_bad_gains_are_refused() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let rec = tmp("taxi.mcap");
    run_ok(
        bin()
            .args(["sim", "--scenario", "taxi", "--seed", "3", "-o"])
            .arg(&rec),
    );
    let (a, b) = (tmp("taxi-default.mcap"), tmp("taxi-gains.mcap"));
    run_ok(bin().arg("fuse").arg(&rec).arg("-o").arg(&a));
    run_ok(
        bin()
            .arg("fuse")
            .arg(&rec)
            .arg("-o")
            .arg(&b)
            .arg("--gains")
            .arg(root.join("assets/gains/horizon.toml")),
    );
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap());
    // replay (and live, which shares the filter options) load it too.
    let text = run_ok(
        bin()
            .arg("replay")
            .arg(&rec)
            .arg("--text")
            .arg("--gains")
            .arg(root.join("assets/gains/fog.toml")),
    );
    assert!(!text.is_empty());
    // A gain edited by hand no longer matches its noise model: refused, naming the file.
    let text = std::fs::read_to_string(root.join("assets/gains/horizon.toml")).unwrap();
    let edited = tmp("edited.toml");
    std::fs::write(
        &edited,
        text.replace("gps_interval_s = 0.5", "gps_interval_s = 0.2"),
    )
    .unwrap();
    let out = bin()
        .arg("fuse")
        .arg(&rec)
        .arg("-o")
        .arg(tmp("x.mcap"))
        .arg("--gains")
        .arg(&edited)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("edited.toml") && err.contains("[gain]"),
        "{err}"
    );
    // tune without the GPS noise says what it needs.
    let out = bin()
        .arg("tune")
        .arg(&edited)
        .arg("-o")
        .arg(tmp("y.toml"))
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("GPS"),
        "{out:?}"
    );
}
