//! `cargo bench --bench gnss`: the carrier-phase solver's cost per epoch (tracked, and
//! resolved from scratch as at switch-on), `gnss calibrate` / `gnss solve` on day-long
//! static recordings, and the live session's `$PHASE` epochs (decoded, assembled, solved and
//! fused as a box does). Prints Markdown for docs/gnss.md.

// Bench code may unwrap: a panic is a broken bench set-up.
#![allow(clippy::unwrap_used)]

use glass_core::Euler;
use glass_gnss::solve::{self, Tracker};
use glass_gnss::{Array, Sight};
use glass_sim::phase::{Installation, PhaseBudget, PhaseSky};
use glass_sim::rng::Rng;
use std::process::Command;
use std::time::Instant;

/// Epochs of a turning platform over 11 hours at 0.5 Hz, the installation's whole error.
fn epochs(n: u32) -> Vec<Vec<Sight>> {
    let mut sky = PhaseSky::new(
        Installation::new(1, PhaseBudget::paper()),
        10.0,
        Rng::new(3),
    );
    (0..n)
        .map(|j| {
            let t = 30_000.0 + f64::from(j) * 2.0;
            let truth = Euler::from_degrees((t * 0.3) % 360.0, 0.0, 20.0 * (t * 0.013).sin())
                .to_quaternion();
            sky.epoch(t, &truth).0
        })
        .collect()
}

/// The held-out day's first 2000 epochs as `$PHASE` lines (and a `$GYRO` line each) through
/// `live`'s session with the calibration, in memory: µs per epoch, without and with the
/// causal line-bias follower.
fn session_epochs(day: &std::path::Path, cal: &std::path::Path) {
    use glass_ahrs::sensor::framing::nmea_line;
    use glass_ahrs::sensor::live::Session;
    let rec = glass_ahrs::carrier::read_phases(day, |w| eprintln!("warning: {w}")).unwrap();
    let lines: Vec<String> = rec
        .epochs
        .iter()
        .take(2000)
        .map(|(t, _, sights)| {
            let us = (t * 1e6).round() as u64;
            let mut text = nmea_line(&format!("GYRO,{us},0,0,0"));
            for s in sights {
                let p = glass_ahrs::convert::satellite_phase(s);
                text += &nmea_line(&format!(
                    "PHASE,{us},{},{},{},{},{},{}",
                    sights.len(),
                    p.id,
                    p.azimuth_deg,
                    p.elevation_deg,
                    p.phase_cycles[0],
                    p.phase_cycles[1]
                ));
            }
            text
        })
        .collect();
    let sats: usize = rec.epochs.iter().take(2000).map(|e| e.2.len()).sum();
    let sats = sats as f64 / lines.len() as f64;
    let text = std::fs::read_to_string(cal).unwrap();
    for track in [None, Some(0.1)] {
        let calibration = glass_gnss::calibrate::Calibration::parse(&text, "cal").unwrap();
        let mut session = Session::new(
            glass_ahrs::sensor::mount::Aircraft::default(),
            glass_core::Config::default(),
            &["/dev/bench".to_owned()],
            None,
        )
        .unwrap();
        session.solve_phases(calibration, track);
        session.on_connected(0, 0).unwrap();
        let t = Instant::now();
        for (k, l) in lines.iter().enumerate() {
            session
                .on_bytes(0, (k as u64 + 1) * 2_000_000_000, l.as_bytes())
                .unwrap();
        }
        let us = t.elapsed().as_secs_f64() * 1e6 / lines.len() as f64;
        let c = session.snapshot(0).counters;
        println!(
            "| `live --gnss-calibration{}`: a `$PHASE` epoch ({sats:.1} satellites on average) through the session (decoded, assembled, solved, fused; {} of {} fused) | {us:.0} µs |",
            track.map_or(String::new(), |h| format!(" --track-line-bias {h}")),
            c.gps_accepted,
            lines.len()
        );
    }
}

fn main() {
    let inst = Installation::new(1, PhaseBudget::paper());
    let sigma = PhaseBudget::paper().total_rms_m();
    let all = epochs(20_000);
    println!("| step | per epoch |");
    println!("|---|---|");
    for run in 0..3 {
        let mut tracker = Tracker::new(Array::paper(), inst.constant_line_bias_m(), sigma);
        let t = Instant::now();
        let mut ok = 0;
        for e in &all {
            ok += usize::from(tracker.epoch(e).is_ok());
        }
        let us = t.elapsed().as_secs_f64() * 1e6 / all.len() as f64;
        println!(
            "| tracked epoch (run {run}, {ok} of {} fixed) | {us:.1} µs |",
            all.len()
        );
    }
    let t = Instant::now();
    let mut ok = 0;
    for e in all.iter().take(2000) {
        ok += usize::from(
            solve::resolve(&Array::paper(), e, inst.constant_line_bias_m(), sigma).is_ok(),
        );
    }
    let us = t.elapsed().as_secs_f64() * 1e6 / 2000.0;
    println!("| resolved from scratch (switch-on; {ok} of 2000 fixed) | {us:.0} µs |");

    // The commands on day-long static recordings at 0.5 Hz.
    let dir = std::env::temp_dir().join(format!("glass-ahrs-bench-gnss-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bin = env!("CARGO_BIN_EXE_glass-ahrs");
    let days: Vec<_> = [0, 120, 240, 60]
        .iter()
        .enumerate()
        .map(|(k, heading)| {
            let path = dir.join(format!("day{k}.mcap"));
            let status = Command::new(bin)
                .args(["sim", "--scenario", "static", "--gps", "carrier-phase"])
                .args(["--duration", "86400", "--gps-hz", "0.5", "--gyro-hz", "10"])
                .args(["--no-accel", "--heading-deg", &heading.to_string()])
                .args(["--seed", &(k + 1).to_string()])
                .args(["--gnss-time", &(30_000 + 86_400 * k).to_string(), "-o"])
                .arg(&path)
                .status()
                .unwrap();
            assert!(status.success());
            path
        })
        .collect();
    let cal = dir.join("cal.json");
    let t = Instant::now();
    let out = Command::new(bin)
        .args(["gnss", "calibrate"])
        .args(&days[..3])
        .arg("-o")
        .arg(&cal)
        .output()
        .unwrap();
    assert!(out.status.success());
    println!(
        "| `gnss calibrate`, 3 days (3 × 43 200 epochs, with leave-one-out) | {:.1} s in all |",
        t.elapsed().as_secs_f64()
    );
    session_epochs(&days[3], &cal);
    for (name, extra) in [
        ("`gnss solve --calibration`", vec![]),
        (
            "`gnss solve --calibration --track-line-bias 4`",
            vec!["--track-line-bias", "4"],
        ),
        (
            "`gnss solve --calibration --track-line-bias 1 --causal`",
            vec!["--track-line-bias", "1", "--causal"],
        ),
    ] {
        let t = Instant::now();
        let out = Command::new(bin)
            .args(["gnss", "solve"])
            .arg(&days[3])
            .arg("--calibration")
            .arg(&cal)
            .args(&extra)
            .arg("-o")
            .arg(dir.join("solved.mcap"))
            .output()
            .unwrap();
        assert!(out.status.success());
        println!(
            "| {name}, 1 day (43 200 epochs, reading and writing included) | {:.1} s in all |",
            t.elapsed().as_secs_f64()
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
