//! A real gyro log (Xsens, from scikit-kinematics' test data; see tests/data/xsens)
//! converted to the recording format, fused and evaluated against the sensor's own
//! reference attitude. Simulators flatter filters.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_ahrs::eval;
use glass_ahrs::eval::Report;
use glass_ahrs::pass::fuse;
use glass_core::GyroProfile;
use glass_core::{Counters, FilterOptions};
use glass_core::{Euler, NoiseModel};
use glass_format::{GyroMsg, Message, Writer};
use glass_sim::rng::Rng;
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use std::collections::BTreeMap;
use std::path::Path;

const RATE_HZ: f64 = 50.0;

struct Sample {
    t_ns: u64,
    /// Body rate in our forward-right-down axes, rad/s.
    rate: Vector3<f64>,
    /// The on-board filter's `nav_from_body`, NED/FRD.
    reference: UnitQuaternion<f64>,
}

/// The sensor's axes and its earth frame have z up; ours have z down. Flipping y and z of
/// both frames is a proper change of frames: `C_ned_frd = T · C_earth_sensor · T`.
fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

fn load() -> Vec<Sample> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/xsens/data_xsens.txt");
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.starts_with("//") && !l.starts_with("Counter"))
        .enumerate()
        .map(|(i, line)| {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            let sensor_to_earth =
                UnitQuaternion::from_quaternion(Quaternion::new(v[10], v[11], v[12], v[13]));
            let c = flip() * sensor_to_earth.to_rotation_matrix().matrix() * flip();
            Sample {
                t_ns: ((i + 1) as f64 / RATE_HZ * 1e9).round() as u64,
                rate: flip() * Vector3::new(v[4], v[5], v[6]),
                reference: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                    c,
                )),
            }
        })
        .collect()
}

#[test]
fn the_real_gyro_agrees_with_its_reference_over_short_spans() {
    // Conventions check: integrating the gyro alone over 0.5 s from the reference's
    // attitude lands near the reference again, while the sensor turns tens of degrees.
    let log = load();
    assert_eq!(log.len(), 953);
    let span = 25;
    let (mut worst, mut sum, mut n, mut moved) = (0.0f64, 0.0, 0, 0.0f64);
    for start in (0..log.len() - span).step_by(5) {
        let mut q = log[start].reference;
        for s in &log[start + 1..=start + span] {
            q *= UnitQuaternion::from_scaled_axis(s.rate / RATE_HZ);
        }
        let end = log[start + span].reference;
        let e = q.angle_to(&end).to_degrees();
        worst = worst.max(e);
        sum += e;
        n += 1;
        moved = moved.max(log[start].reference.angle_to(&end).to_degrees());
    }
    let mean = sum / f64::from(n);
    println!(
        "gyro alone over 0.5 s: mean {mean:.2}°, worst {worst:.2}°, turning up to {moved:.0}°"
    );
    assert!(moved > 60.0);
    // Wrong axes or a wrong quaternion convention give tens of degrees here.
    assert!(mean < 1.5 && worst < 4.0, "mean {mean}°, worst {worst}°");
}

/// Writes the log as a recording: gyro, truth at 10 Hz, GPS attitude at 2 Hz.
fn write_recording(log: &[Sample], path: &Path) {
    let mut w = Writer::create(path, &BTreeMap::new()).unwrap();
    let mut rng = Rng::new(2016);
    for (i, s) in log.iter().enumerate() {
        let d = s.rate.map(f64::to_degrees);
        w.write(
            s.t_ns,
            &Message::Gyro(GyroMsg {
                p_dps: d.x,
                q_dps: d.y,
                r_dps: d.z,
            }),
        )
        .unwrap();
        let r = Euler::from_quaternion(&s.reference).to_degrees_normalized();
        if i % 5 == 4 {
            common::write_reference(&mut w, s.t_ns, r);
        }
        if i % 25 == 24 {
            common::write_fix_from_reference(&mut w, s.t_ns, r, &mut rng);
        }
    }
    w.finish().unwrap();
}

fn fuse_and_eval(raw: &Path, name: &str, noise: NoiseModel) -> Report {
    let options = FilterOptions {
        noise: Some(noise),
        ..FilterOptions::default()
    };
    fuse_and_eval_with(raw, name, &options).1
}

fn fuse_and_eval_with(raw: &Path, name: &str, options: &FilterOptions) -> (Counters, Report) {
    let fused = raw.with_file_name(format!("xsens-fused-{name}.mcap"));
    let summary = fuse(raw, &fused, options, |w| eprintln!("warning: {w}"), |_| {}).unwrap();
    let r = eval::load(&fused, 0.01, |w| eprintln!("warning: {w}")).unwrap();
    println!(
        "{name}: {summary}\n  from the first fix: rms {:.3} / {:.3} / {:.3}°, max rotation {:.2}°; inside 1σ {:.0} / {:.0} / {:.0} %, 2σ {:.0} / {:.0} / {:.0} %",
        r.after_first_fix.rms_deg.yaw,
        r.after_first_fix.rms_deg.pitch,
        r.after_first_fix.rms_deg.roll,
        r.after_first_fix.rotation_max_deg,
        100.0 * r.within_1sigma.yaw,
        100.0 * r.within_1sigma.pitch,
        100.0 * r.within_1sigma.roll,
        100.0 * r.within_2sigma.yaw,
        100.0 * r.within_2sigma.pitch,
        100.0 * r.within_2sigma.roll,
    );
    (summary.counters, r)
}

#[test]
fn the_real_gyro_log_fuses_against_its_reference() {
    let log = load();
    let scratch = tempfile::tempdir().unwrap();
    let raw = scratch.path().join("xsens.mcap");
    write_recording(&log, &raw);

    // The Horizon model believes in 0.05 °/√s: far less than this hand-waved MEMS gyro's
    // integration error at 50 Hz, so its 1σ is too small and the gate throws fixes away.
    let horizon = fuse_and_eval(&raw, "horizon model", GyroProfile::Horizon.noise_model());

    // A model sized for this log: the conventions check sees ≈0.8° mean disagreement over
    // 0.5 s, an effective angle random walk of ≈1 °/√s; the bias is unknown (1 °/s).
    let mut fitted = GyroProfile::Horizon.noise_model();
    fitted.gyro_arw_rad_per_sqrt_sec = [1f64.to_radians(); 3];
    fitted.gyro_bias_initial_rad_per_sec = [1f64.to_radians(); 3];
    let r = fuse_and_eval(&raw, "fitted model", fitted);

    assert!(r.matched_samples > 150);
    // Between 2 Hz fixes the real gyro carries the attitude through 177°-in-2-s motion.
    assert!(
        r.after_first_fix.rotation_rms_deg < 1.0,
        "{:?}",
        r.after_first_fix
    );
    assert!(
        r.after_first_fix.rms_deg.max() < 1.0,
        "{:?}",
        r.after_first_fix
    );
    // With a model that fits the gyro, the reported 1σ is honest on real data too.
    for f in [
        r.within_2sigma.yaw,
        r.within_2sigma.pitch,
        r.within_2sigma.roll,
    ] {
        assert!(f > 0.8, "{:?}", r.within_2sigma);
    }
    // The `mems` profile (datasheet noise, 1 % motion noise), nothing sized for this log.
    let (c, _) = fuse_and_eval_with(
        &raw,
        "mems profile, not adapting",
        &FilterOptions {
            profile: Some(GyroProfile::Mems),
            adaptive_noise: Some(false),
            ..FilterOptions::default()
        },
    );
    // Its 1 % motion noise is too small for this log (the fitted model's is five times
    // the `mems` gyro's noise): fixes are gated and the filter resets. Adapting the noise,
    // the motion noise with it, takes back part of it within the log's 19 s.
    let (adapted, _) = fuse_and_eval_with(
        &raw,
        "mems profile (adapting by default)",
        &FilterOptions {
            profile: Some(GyroProfile::Mems),
            ..FilterOptions::default()
        },
    );
    assert!(
        adapted.gps_accepted > c.gps_accepted + 5 && adapted.resets < c.resets,
        "adapting {adapted:?}, not {c:?}"
    );

    // The mismatched model's 1σ is far too small and its gate throws good fixes away.
    assert!(horizon.after_first_fix.rotation_rms_deg > 2.0 * r.after_first_fix.rotation_rms_deg);
    assert!(
        horizon.within_2sigma.max() < 0.8,
        "{:?}",
        horizon.within_2sigma
    );
}
