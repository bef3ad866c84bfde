//! The carrier-phase chain end to end through the real binary and real MCAP files:
//! `sim --gps carrier-phase` (phases with the antenna pattern and line-bias drift), `gnss
//! calibrate` from static recordings at three orientations (Fig. 10), and `gnss solve` at
//! each calibration step (Fig. 11), with the solutions against their own covariance.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_format::{Message, Reader, Topic};
use serde_json::Value;
use std::path::Path;

mod common;
use common::{bin, ok};

/// A day on a static bench at `heading` degrees, 0.5 Hz phases (what a calibration
/// needs; the paper averages over 100 s).
fn static_day(path: &Path, heading: u32, day: u32) -> std::process::Child {
    bin()
        .args(["sim", "--scenario", "static", "--gps", "carrier-phase"])
        .args([
            "--duration",
            "86400",
            "--gps-hz",
            "0.5",
            "--gyro-hz",
            "10",
            "--no-accel",
        ])
        .args(["--heading-deg", &heading.to_string()])
        .args(["--seed", &(day + 1).to_string()])
        .args(["--gnss-time", &(30_000 + 86_400 * day).to_string()])
        .arg("-o")
        .arg(path)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

fn solve_json(input: &Path, cal: &Path, extra: &[&str]) -> Value {
    let out = bin()
        .args(["gnss", "solve"])
        .arg(input)
        .arg("--calibration")
        .arg(cal)
        .args(extra)
        .arg("--json")
        .output()
        .unwrap();
    serde_json::from_str(&ok(&out)).unwrap()
}

fn triple(v: &Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().unwrap())
}

#[test]
fn calibration_halves_the_phase_error_and_each_step_improves_the_attitude() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    // Three orientations 120° apart (the paper's minimum), and a fourth between them held
    // out for the checks.
    let mut children = Vec::new();
    for (k, heading) in [0, 120, 240, 60].into_iter().enumerate() {
        children.push(static_day(&tmp(&format!("day{k}.mcap")), heading, k as u32));
    }
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let cal = tmp("cal.json");
    let out = bin()
        .args(["gnss", "calibrate"])
        .args((0..3).map(|k| tmp(&format!("day{k}.mcap"))))
        .arg("--check")
        .arg(tmp("day3.mcap"))
        .arg("-o")
        .arg(&cal)
        .arg("--json")
        .output()
        .unwrap();
    let report: Value = serde_json::from_str(&ok(&out)).unwrap();
    // Fig. 8: the tracks of three orientations; the paper's are ≤ 4° apart. The
    // simulated 24-satellite sky leaves wider holes near the horizon (docs/gnss.md).
    let cov = &report["coverage"];
    assert!(cov["median_gap_deg"].as_f64().unwrap() < 4.0, "{cov}");
    assert!(cov["min_elevation_deg"].as_f64().unwrap() < 11.0, "{cov}");
    let held = &report["held_out"];
    let (raw, map, bias) = (
        held["raw_mm"].as_f64().unwrap(),
        held["map_mm"].as_f64().unwrap(),
        held["line_bias_mm"].as_f64().unwrap(),
    );
    // Fig. 10: ~5 mm → ~2.5 mm with the map → ~2 mm with the line bias. The white noise
    // alone is 2 mm: the map's own error is what is left above it.
    assert!((4.3..5.5).contains(&raw), "{report}");
    assert!(map < 3.0 && map < 0.62 * raw, "{report}");
    assert!(bias < 2.5 && bias < map, "{report}");
    // The constant line bias it found is the installation's (whole cycles aside).
    let truth = glass_sim::phase::Installation::new(1, glass_sim::phase::PhaseBudget::paper())
        .constant_line_bias_m();
    for (i, t) in truth.iter().enumerate() {
        let got = report["line_bias_mm"][i].as_f64().unwrap() * 1e-3;
        let lambda = glass_gnss::L1_WAVELENGTH_M;
        let d = got - t;
        let d = d - (d / lambda).round() * lambda;
        assert!(d.abs() < 0.001, "baseline {i}: {got} against {t}");
    }

    // Fig. 11 on the held-out day: unknown bias → known bias → map → line-bias tracking.
    let day = tmp("day3.mcap");
    let steps = [
        solve_json(&day, &cal, &["--no-map", "--unknown-bias"]),
        solve_json(&day, &cal, &["--no-map"]),
        solve_json(&day, &cal, &[]),
        solve_json(&day, &cal, &["--track-line-bias", "4"]),
        // As a box must in flight: from the epochs before each alone, the last hour's.
        solve_json(&day, &cal, &["--track-line-bias", "1", "--causal"]),
    ];
    let rms: Vec<[f64; 3]> = steps.iter().map(|s| triple(&s["rms_deg"])).collect();
    for (k, s) in steps.iter().enumerate() {
        // Most epochs solved; an invalid one is flagged, never a wrong attitude (the
        // largest error stays far below a wrong integer's several degrees: rms checks).
        let (valid, epochs) = (s["valid"].as_u64().unwrap(), s["epochs"].as_u64().unwrap());
        assert!(valid as f64 > 0.95 * epochs as f64, "step {k}: {s}");
        // Each step's 1σ is honest per epoch: mean NEES near 3, about two thirds inside.
        let nees = s["mean_nees"].as_f64().unwrap();
        assert!((2.0..4.0).contains(&nees), "step {k}: {s}");
        for f in triple(&s["inside_1sigma"]) {
            assert!((0.5..0.85).contains(&f), "step {k}: {s}");
        }
    }
    // The common clock helps pitch and roll most, as the paper says.
    assert!(
        rms[1][1] < 0.5 * rms[0][1] && rms[1][2] < 0.6 * rms[0][2],
        "{rms:?}"
    );
    // The map and the line-bias calibration each help every axis.
    for i in 0..3 {
        assert!(rms[2][i] < rms[1][i], "{rms:?}");
        assert!(rms[3][i] <= rms[2][i], "{rms:?}");
    }
    // Followed causally the drift is worth most of what the centred window gives: pitch
    // and roll well under the map step's (measured 0.71× and 0.75×), none worse.
    for i in 0..3 {
        assert!(rms[4][i] <= rms[2][i], "{rms:?}");
    }
    assert!(
        rms[4][1] < 0.85 * rms[2][1] && rms[4][2] < 0.85 * rms[2][2],
        "{rms:?}"
    );
    // The end of the chain: 0.15–0.25° (the paper: 0.1–0.2°; docs/gnss.md has the table).
    assert!(rms[3].iter().all(|r| *r < 0.25), "{rms:?}");
}

#[test]
fn the_simulated_chain_gives_fixes_with_honest_sigma_and_solve_rewrites_them() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let raw = tmp("flight.mcap");
    ok(&bin()
        .args([
            "sim",
            "--scenario",
            "flight",
            "--gps",
            "carrier-phase",
            "-o",
        ])
        .arg(&raw)
        .output()
        .unwrap());
    // Every phase epoch has an attitude message at the same time; valid ones carry a 1σ
    // that matches their error against the truth.
    let mut phase_t = Vec::new();
    let mut fixes = Vec::new();
    let mut truth = std::collections::BTreeMap::new();
    for rec in Reader::open(&raw).unwrap() {
        let rec = rec.unwrap();
        let t = rec.log_time_ns();
        match rec.decode().unwrap() {
            Some(Message::GnssPhase(p)) => {
                assert!(p.satellites.len() >= 4, "{p:?}");
                phase_t.push(t);
            }
            Some(Message::GpsAttitude(g)) => fixes.push((t, g)),
            Some(Message::Truth(m)) => {
                truth.insert(t, m);
            }
            _ => {}
        }
    }
    assert_eq!(phase_t.len(), fixes.len());
    assert!(phase_t.iter().zip(&fixes).all(|(a, (b, _))| a == b));
    let (mut inside, mut n) = ([0usize; 3], 0usize);
    for (t, g) in fixes.iter().filter(|(_, g)| g.valid) {
        let s = g.sigma_deg.unwrap();
        let tr = truth[t];
        let err = [
            (g.yaw_deg - tr.yaw_deg + 540.0).rem_euclid(360.0) - 180.0,
            g.pitch_deg - tr.pitch_deg,
            (g.roll_deg - tr.roll_deg + 540.0).rem_euclid(360.0) - 180.0,
        ];
        for i in 0..3 {
            inside[i] += usize::from(err[i].abs() <= s[i]);
        }
        n += 1;
    }
    assert!(
        n as f64 > 0.95 * fixes.len() as f64,
        "{n} of {}",
        fixes.len()
    );
    for v in inside {
        let f = v as f64 / n as f64;
        assert!((0.5..0.85).contains(&f), "{inside:?} of {n}");
    }

    // `gnss solve` replaces the attitude and keeps everything else.
    let solved = tmp("flight-solved.mcap");
    let bias = glass_sim::phase::Installation::new(1, glass_sim::phase::PhaseBudget::paper())
        .constant_line_bias_m();
    let out = ok(&bin()
        .args(["gnss", "solve"])
        .arg(&raw)
        .arg(format!(
            "--line-bias-mm={},{}",
            bias[0] * 1e3,
            bias[1] * 1e3
        ))
        .arg("-o")
        .arg(&solved)
        .output()
        .unwrap());
    assert!(out.contains("solved"), "{out}");
    let count = |p: &Path, topic: Topic| {
        Reader::open(p)
            .unwrap()
            .filter(|r| r.as_ref().unwrap().topic_name() == topic.name())
            .count()
    };
    for topic in [
        Topic::Gyro,
        Topic::GnssPhase,
        Topic::Truth,
        Topic::GpsAttitude,
    ] {
        assert_eq!(count(&raw, topic), count(&solved, topic), "{topic:?}");
    }
}

#[test]
fn gnss_solve_names_what_it_lacks() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let raw = tmp("short-cp.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "static", "--duration", "20"])
        .args(["--gps", "carrier-phase", "-o"])
        .arg(&raw)
        .output()
        .unwrap());
    // Without a line bias the integer search cannot start: said, not guessed.
    let out = bin().args(["gnss", "solve"]).arg(&raw).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--calibration"));
    // A recording without phases is named.
    let plain = tmp("plain.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "static", "--duration", "10", "-o"])
        .arg(&plain)
        .output()
        .unwrap());
    let out = bin()
        .args(["gnss", "solve"])
        .arg(&plain)
        .args(["--line-bias-mm", "0,0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no /gnss/phase"));
    // A bad line bias or calibration file is named.
    let out = bin()
        .args(["gnss", "solve"])
        .arg(&raw)
        .args(["--line-bias-mm", "1,2,3"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("two numbers"));
    // `--causal` says how to track; without tracking it is refused, not ignored.
    let out = bin()
        .args(["gnss", "solve"])
        .arg(&raw)
        .args(["--line-bias-mm", "0,0", "--causal"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--track-line-bias"));
    let junk = tmp("junk.json");
    std::fs::write(&junk, "{\"format\": 1}").unwrap();
    let out = bin()
        .args(["gnss", "solve"])
        .arg(&raw)
        .arg("--calibration")
        .arg(&junk)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a calibration file"), "{err}");
    // The noise-model options do not apply to the carrier-phase receiver: refused.
    let out = bin()
        .args(["sim", "--scenario", "static", "--gps", "carrier-phase"])
        .args(["--gps-wrong-fix", "0.1", "-o"])
        .arg(tmp("never.mcap"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--gps noise only"));
    // `gnss calibrate` on what cannot calibrate.
    let calibrate = |args: &[&str]| {
        let out = bin()
            .args(["gnss", "calibrate"])
            .args(args)
            .arg("-o")
            .arg(tmp("never.json"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        assert!(!tmp("never.json").exists());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let file = raw.to_str().unwrap();
    let err = calibrate(&[&format!("{file}@10,20")]);
    assert!(err.contains("YAW,PITCH,ROLL"), "{err}");
    let err = calibrate(&[file, "--step-deg", "0"]);
    assert!(err.contains("--step-deg"), "{err}");
    // 20 s of one orientation: too little for a map, and said so.
    let err = calibrate(&[file]);
    assert!(err.contains("three or more"), "{err}");
    assert!(err.contains("hours of static data"), "{err}");
}
