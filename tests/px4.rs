//! PX4's sample flight (from pyulog's test data; see tests/data/px4): a real flight
//! controller's MEMS gyro at about 248 Hz, its own EKF's attitude as the reference, a 2 Hz
//! GPS attitude made from that reference plus the simulator's GPS noise. `fuse
//! --profile mems` and `eval` run on the files, as for any recording.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use flate2::read::GzDecoder;
use glass_ahrs::eval;
use glass_ahrs::pass::fuse;
use glass_core::{Euler, FilterOptions, GyroProfile};
use glass_format::{AttitudeMsg, GyroMsg, Message, Reader, Writer};
use glass_sim::rng::Rng;
use nalgebra::{Quaternion, UnitQuaternion};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// One line of the log: the gyro (rad/s) or the estimator's body-to-NED quaternion.
enum Line {
    Gyro([f64; 3]),
    Attitude(UnitQuaternion<f64>),
}

/// The log's lines with their times, µs since boot.
fn load() -> Vec<(u64, Line)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/px4/sample.txt.gz");
    let mut text = String::new();
    GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    text.lines()
        .map(|line| {
            let mut f = line.split(' ');
            let tag = f.next().unwrap();
            let t_us: u64 = f.next().unwrap().parse().unwrap();
            let v: Vec<f64> = f.map(|x| x.parse().unwrap()).collect();
            let line = match tag {
                "G" => Line::Gyro([v[0], v[1], v[2]]),
                "A" => Line::Attitude(UnitQuaternion::from_quaternion(Quaternion::new(
                    v[0], v[1], v[2], v[3],
                ))),
                other => panic!("unknown line {other}"),
            };
            (t_us, line)
        })
        .collect()
}

/// The log as a recording, its times from 1 s: gyro, truth at the estimator's rate, GPS
/// attitude every 0.5 s from the truth plus the simulator's GPS noise (seeded).
fn write_recording(log: &[(u64, Line)], path: &Path) {
    let mut w = Writer::create(path, &BTreeMap::new()).unwrap();
    let mut rng = Rng::new(4);
    let t0 = log[0].0;
    let mut next_fix_us = None;
    for (t_us, line) in log {
        let t_ns = (t_us - t0) * 1000 + 1_000_000_000;
        match line {
            Line::Gyro(rate) => {
                let d = rate.map(f64::to_degrees);
                w.write(
                    t_ns,
                    &Message::Gyro(GyroMsg {
                        p_dps: d[0],
                        q_dps: d[1],
                        r_dps: d[2],
                    }),
                )
                .unwrap();
            }
            Line::Attitude(q) => {
                let r = Euler::from_quaternion(q).to_degrees_normalized();
                common::write_reference(&mut w, t_ns, r);
                if next_fix_us.is_none_or(|next| *t_us >= next) {
                    next_fix_us = Some(next_fix_us.unwrap_or(*t_us) + 500_000);
                    common::write_fix_from_reference(&mut w, t_ns, r, &mut rng);
                }
            }
        }
    }
    w.finish().unwrap();
}

/// When the fused file is first `aided`, s from the start, and whether it stays so.
fn aided_from(path: &Path) -> Option<(f64, bool)> {
    let modes = modes(path);
    let (at, _) = modes.iter().find(|(_, m)| *m == glass_core::Mode::Aided)?;
    let stays = modes
        .iter()
        .filter(|(t, _)| t >= at)
        .all(|(_, m)| *m == glass_core::Mode::Aided);
    Some((*at, stays))
}

/// The fused file's modes in order, with their times from the start, s.
fn modes(path: &Path) -> Vec<(f64, glass_core::Mode)> {
    Reader::open(path)
        .unwrap()
        .filter_map(|rec| {
            let rec = rec.unwrap();
            match rec.decode() {
                Ok(Some(Message::Attitude(AttitudeMsg { mode, .. }))) => {
                    Some(((rec.log_time_ns() - 1_000_000_000) as f64 * 1e-9, mode))
                }
                _ => None,
            }
        })
        .collect()
}

#[test]
fn the_px4_sample_flight_fuses_with_the_mems_profile() {
    let log = load();
    assert!(log.len() > 20_000, "{} lines", log.len());
    let scratch = tempfile::tempdir().unwrap();
    let raw = scratch.path().join("px4.mcap");
    write_recording(&log, &raw);
    let fused = scratch.path().join("px4-fused.mcap");
    // Not adapting the noise first (the `mems` profile's default adapts it, below).
    let options = FilterOptions {
        profile: Some(GyroProfile::Mems),
        adaptive_noise: Some(false),
        ..FilterOptions::default()
    };
    let summary = fuse(&raw, &fused, &options, |w| panic!("{w}"), |_| {}).unwrap();
    let r = eval::load(&fused, 0.01, |w| panic!("{w}")).unwrap();
    let aided = aided_from(&fused);
    let aided_at = aided.map(|(t, _)| t);
    let c = summary.counters;
    let a = &r.after_first_fix;
    println!(
        "{summary}\n  aided from {aided_at:?} s; from the first fix: rms {:.3} / {:.3} / {:.3}°, rotation rms {:.3}°, max {:.2}°; inside 1σ {:.0} / {:.0} / {:.0} %",
        a.rms_deg.yaw,
        a.rms_deg.pitch,
        a.rms_deg.roll,
        a.rotation_rms_deg,
        a.rotation_max_deg,
        100.0 * r.within_1sigma.yaw,
        100.0 * r.within_1sigma.pitch,
        100.0 * r.within_1sigma.roll,
    );
    let offered = c.gps_accepted + c.gps_gated + c.gps_stale;
    assert!(offered > 130, "{c:?}");
    assert!(c.gps_accepted as f64 >= 0.95 * offered as f64, "{c:?}");
    assert_eq!(c.resets, 0, "{c:?}");
    // It leaves `aligning` (not within the 30 s without adapting; docs/fusion.md)
    // and stays `aided`: no outage, nothing fails.
    let (aided_at, stays) = aided.unwrap();
    assert!(aided_at < 40.0, "aided at {aided_at} s");
    assert!(stays, "not aided throughout after {aided_at} s");
    // The `mems` profile as it comes, adapting the noise: the 1σ covers the reference more
    // often on every axis, and it is `aided` within the 30 s and stays so.
    let adapted_path = scratch.path().join("px4-adapted.mcap");
    let adapting = FilterOptions {
        adaptive_noise: None,
        ..options
    };
    let adapted_summary = fuse(&raw, &adapted_path, &adapting, |w| panic!("{w}"), |_| {}).unwrap();
    let adapted = eval::load(&adapted_path, 0.01, |w| panic!("{w}")).unwrap();
    let adapted_aided = aided_from(&adapted_path);
    let adapted_aided_at = adapted_aided.map(|(t, _)| t);
    println!(
        "adapting: {adapted_summary}\n  aided from {adapted_aided_at:?} s; rotation rms {:.3}°, max {:.2}°; inside 1σ {:.0} / {:.0} / {:.0} %; modes {:?}",
        adapted.after_first_fix.rotation_rms_deg,
        adapted.after_first_fix.rotation_max_deg,
        100.0 * adapted.within_1sigma.yaw,
        100.0 * adapted.within_1sigma.pitch,
        100.0 * adapted.within_1sigma.roll,
        adapted.modes,
    );
    assert!(
        adapted.within_1sigma.yaw > r.within_1sigma.yaw
            && adapted.within_1sigma.pitch > r.within_1sigma.pitch
            && adapted.within_1sigma.roll > r.within_1sigma.roll,
        "{:?} against {:?}",
        adapted.within_1sigma,
        r.within_1sigma
    );
    let (adapted_aided_at, adapted_stays) = adapted_aided.unwrap();
    assert!(
        adapted_aided_at <= 30.0,
        "adapting: aided at {adapted_aided_at} s"
    );
    assert!(
        adapted_stays,
        "adapting: not aided throughout after {adapted_aided_at} s"
    );
    let ac = adapted_summary.counters;
    assert!(ac.gps_accepted as f64 >= 0.95 * offered as f64, "{ac:?}");
    assert_eq!(ac.resets, 0, "{ac:?}");
    // Against the EKF's own attitude (which also moves with its accelerometer and
    // magnetometer corrections): the gyro between 2 Hz fixes stays within half a degree.
    assert!(
        a.rotation_rms_deg < 0.5 && a.rotation_max_deg < 3.0,
        "{a:?}"
    );
}
