//! A box that warms up after switch-on (`sim --warm-up`: 20 → 45 °C, 10-minute time
//! constant, each gyro axis' bias following at a coefficient drawn with 1σ 0.015 °/s/°C,
//! the BMI088's). `tune --warm-up` fits the coefficients from a static warm-up recording's
//! `/imu/temperature` and `/imu/gyro`; the filter told the fit (`[temperature]` of the
//! gains file) corrects every sample, and coasts through a 5-minute outage in the middle of
//! the warm-up. Not told, the same flight gates fixes, resets, and drifts tens of degrees
//! in yaw while coasting.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_ahrs::eval::fuse_simulation;
use glass_core::gains::Gains;
use glass_core::{Config, GyroProfile, TemperatureModel};
use glass_sim::{Scenario, SimOptions, Simulator, WarmUp};

fn options(scenario: Scenario, seed: u64) -> SimOptions {
    let mut opts = SimOptions::new(scenario, seed);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.warm_up = Some(WarmUp::bmi088());
    opts
}

#[test]
fn a_warm_up_is_fitted_by_tune_and_the_fit_carries_the_filter_through_an_outage() {
    let dir = common::scratch();
    let bench = dir.path().join("warm.mcap");
    let allan = dir.path().join("warm.json");
    let gains = dir.path().join("warm.toml");
    let seed = 1;
    common::ok(
        &common::bin()
            .args([
                "sim",
                "--scenario",
                "static",
                "--gyro",
                "mems",
                "--gyro-hz",
                "100",
            ])
            .args(["--duration", "3600", "--warm-up", "--seed", "1", "-o"])
            .arg(&bench)
            .output()
            .unwrap(),
    );
    let json = common::ok(
        &common::bin()
            .args(["allan", "--json", "--no-chart"])
            .arg(&bench)
            .output()
            .unwrap(),
    );
    std::fs::write(&allan, json).unwrap();
    common::ok(
        &common::bin()
            .arg("tune")
            .arg(&allan)
            .arg("--gps-static")
            .arg(&bench)
            .arg("--warm-up")
            .arg(&bench)
            .arg("-o")
            .arg(&gains)
            .output()
            .unwrap(),
    );
    let text = std::fs::read_to_string(&gains).unwrap();
    let fit = Gains::parse(&text, "warm.toml")
        .unwrap()
        .temperature
        .unwrap();
    let mut static_opts = options(Scenario::Static, seed);
    static_opts.duration_secs = Some(3600.0);
    let truth = Simulator::new(static_opts)
        .unwrap()
        .warm_up_coefficients()
        .unwrap()
        .map(f64::to_degrees);
    eprintln!("fit {fit:?}, truth {truth:?} °/s/°C");
    for i in 0..3 {
        assert!(
            (fit.bias_dps_per_c[i] - truth[i]).abs() <= 0.001,
            "axis {i}: fit {fit:?}, truth {truth:?}"
        );
    }
    assert!(fit.range_c[0] <= 20.5 && fit.range_c[1] >= 44.0, "{fit:?}");

    characterize(dir.path(), &bench, &truth);
    short_term_finding(dir.path(), &truth);

    // The outage flight (GPS off from 420 to 720 s: 33 → 38 °C), the same gyro.
    let run = |temperature: Option<TemperatureModel>| {
        let cfg = Config {
            noise: GyroProfile::Mems.noise_model(),
            motion_noise: GyroProfile::Mems.motion_noise(),
            temperature,
            ..Config::default()
        };
        fuse_simulation(&options(Scenario::Outage, seed), cfg).unwrap()
    };
    for (told, r) in [(true, run(Some(fit.to_model()))), (false, run(None))] {
        let report = r.report();
        let outage = &report.outages[0];
        let worst = outage.max_error_deg;
        let worst = worst.yaw.max(worst.pitch).max(worst.roll);
        eprintln!(
            "told the fit: {told}: {:?}; worst coasting error {worst:.2}°; inside 1σ {:?}",
            r.counters, report.within_1sigma
        );
        let c = r.counters;
        let fused = c.gps_accepted as f64 / (c.gps_accepted + c.gps_gated) as f64;
        if told {
            assert!(fused >= 0.95 && c.resets == 0, "{c:?}");
            assert!(worst <= 1.0, "worst coasting error {worst}°");
        } else {
            assert!(c.resets > 0 && worst > 10.0, "{c:?}, {worst}°");
        }
    }
}

/// `characterize thermal`: the same fit as `tune`'s, its numbers and its chart.
fn characterize(dir: &std::path::Path, bench: &std::path::Path, truth: &nalgebra::Vector3<f64>) {
    let chart = dir.join("thermal.png");
    let json = common::ok(
        &common::bin()
            .args(["characterize", "thermal", "--json", "--chart"])
            .arg(&chart)
            .arg(bench)
            .output()
            .unwrap(),
    );
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    for (i, axis) in ["p", "q", "r"].into_iter().enumerate() {
        let k = doc["axes"][axis]["bias_dps_per_c"].as_f64().unwrap();
        assert!(
            (k - truth[i]).abs() <= 0.001,
            "{axis}: {k} against {}",
            truth[i]
        );
        // About the fit, what is left is the gyro's white noise over a second: 0.014 °/s.
        let rms = doc["axes"][axis]["residual_rms_dps"].as_f64().unwrap();
        assert!(rms < 0.02, "{axis}: residual {rms}");
    }
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&chart).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!((info.width, info.height), (1100, 720));
    // The r axis' points and line (red) are drawn.
    let red = pixels
        .chunks(info.line_size / info.width as usize)
        .filter(|p| p[0] > 180 && p[1] < 90 && p[2] < 90)
        .count();
    assert!(red > 500, "{red} red pixels");
}

/// One-minute means of `/imu/gyro`, °/s.
fn minute_means(path: &std::path::Path) -> Vec<[f64; 3]> {
    let mut sums: Vec<([f64; 3], f64)> = Vec::new();
    let mut t0 = None;
    for rec in glass_format::Reader::open(path).unwrap() {
        let rec = rec.unwrap();
        let Some(glass_format::Message::Gyro(g)) = rec.decode().unwrap() else {
            continue;
        };
        let t = rec.log_time_ns();
        let m = usize::try_from((t - *t0.get_or_insert(t)) / 60_000_000_000).unwrap();
        if m >= sums.len() {
            sums.resize(m + 1, ([0.0; 3], 0.0));
        }
        for (s, v) in sums[m].0.iter_mut().zip([g.p_dps, g.q_dps, g.r_dps]) {
            *s += v;
        }
        sums[m].1 += 1.0;
    }
    sums.into_iter()
        .filter(|(_, n)| *n > 0.0)
        .map(|(s, n)| s.map(|x| x / n))
        .collect()
}

/// The paper's short-term finding (§II, "Effect of Temperature on Short-Term Bias
/// Stability"): at thermal equilibrium no temperature effect on the bias is observable over
/// 15 minutes, so a random walk models the bias. On a simulated two-hour warm-up (20 → 45 °C,
/// 10-min time constant; seed 1, whose coefficients are `truth`): the bias change over the
/// first 15 minutes (19 °C of warming) stands far out of what the gyro's own noise does in
/// 15 minutes at a constant temperature (the largest change over every 15-min window of an
/// hour-long static recording of the same gyro without a warm-up), on each axis whose
/// coefficient is at least 0.005 °/s/°C; over the last 15 minutes (5·10⁻⁴ °C left) it does
/// not, on any axis: the finding, reproduced. At 45–60 minutes (0.2 °C left) an axis with a
/// large coefficient still shows it (printed; docs/tuning.md).
fn short_term_finding(dir: &std::path::Path, truth: &nalgebra::Vector3<f64>) {
    let sim = |path: &std::path::Path, secs: &str, seed: &str, warm: bool| {
        common::ok(
            &common::bin()
                .args(["sim", "--scenario", "static", "--gyro", "mems"])
                .args(["--gyro-hz", "100", "--duration", secs, "--seed", seed])
                .args(if warm { &["--warm-up"][..] } else { &[][..] })
                .arg("-o")
                .arg(path)
                .output()
                .unwrap(),
        );
        minute_means(path)
    };
    let c = sim(&dir.join("constant.mcap"), "3600", "2", false);
    let w = sim(&dir.join("warm-2h.mcap"), "7200", "1", true);
    assert!(c.len() >= 59 && w.len() >= 119, "{} {}", c.len(), w.len());
    let change = |m: &[[f64; 3]], from: usize, axis: usize| m[from + 15][axis] - m[from][axis];
    for axis in 0..3 {
        let noise = (0..c.len() - 15)
            .map(|k| change(&c, k, axis).abs())
            .fold(0.0, f64::max);
        let first = change(&w, 0, axis);
        let hour = change(&w, 45, axis);
        let last = change(&w, w.len() - 16, axis);
        eprintln!(
            "axis {axis}: coefficient {:+.4} °/s/°C; 15-min change warming {first:+.4}, at 45-60 min {hour:+.4}, at equilibrium {last:+.4}, constant temperature at most {noise:.4} °/s",
            truth[axis]
        );
        assert!(last.abs() <= noise, "axis {axis}: {last} against {noise}");
        if truth[axis].abs() >= 0.005 {
            assert!(
                first.abs() > 3.0 * noise,
                "axis {axis}: {first} against {noise}"
            );
        }
    }
}
