//! Side-by-side with what a user would pick instead: Madgwick and Mahony from the `ahrs`
//! crate (gyro + accelerometer) on the same simulated flight as our GPS/gyro filter.
//! Shared by `tests/peers.rs` and `benches/fusion.rs`.

use ahrs::{Ahrs as _, Madgwick, Mahony};
use glass_ahrs::eval::fuse_simulation;
use glass_core::{Config, Euler};
use glass_sim::{Scenario, SimEvent, SimOptions, Simulator};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Roll and pitch rms (°) in sustained coordinated turns for each estimator.
pub struct PeerRow {
    pub name: String,
    pub roll_rms_deg: f64,
    pub pitch_rms_deg: f64,
    pub samples: usize,
}

/// Forward-right-down ↔ forward-left-up (and NED ↔ NWU): the `ahrs` crate's filters want
/// the accelerometer to read +1 g on z at rest.
fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

fn to_ned_euler(q_flu: &UnitQuaternion<f64>) -> Euler {
    let c = flip() * q_flu.to_rotation_matrix().matrix() * flip();
    let r = nalgebra::Rotation3::from_matrix_unchecked(c);
    Euler::from_quaternion(&UnitQuaternion::from_rotation_matrix(&r))
}

/// A truth sample is "in a sustained turn" when |roll| has stayed above 15° for 10 s.
fn sustained_turn_mask(truth: &[(u64, [f64; 3])]) -> Vec<bool> {
    let mut mask = Vec::with_capacity(truth.len());
    let mut since: Option<u64> = None;
    for (t, a) in truth {
        if a[2].abs() > 15.0 {
            let s = *since.get_or_insert(*t);
            mask.push(t - s >= 10_000_000_000);
        } else {
            since = None;
            mask.push(false);
        }
    }
    mask
}

fn rms(errs: &[f64]) -> f64 {
    (errs.iter().map(|e| e * e).sum::<f64>() / errs.len().max(1) as f64).sqrt()
}

/// Runs ours, Madgwick and Mahony (each at two gains) on `scenario`/`seed`.
///
/// # Panics
/// If the simulation cannot run (a bug in the test set-up).
#[must_use]
#[allow(clippy::unwrap_used)] // test support: a panic is a failed test
pub fn compare(scenario: Scenario, seed: u64) -> Vec<PeerRow> {
    let opts = SimOptions::new(scenario, seed);
    let dt = 1.0 / opts.gyro_hz;
    let mut truth: Vec<(u64, [f64; 3])> = Vec::new();
    let mut gyro = Vector3::zeros();
    let mut first_truth: Option<UnitQuaternion<f64>> = None;
    // Peers start at the true initial attitude (a favour: ours starts from nothing).
    let heading = Euler::from_degrees(scenario.initial_heading_deg(), 0.0, 0.0).to_quaternion();
    let start_flu = {
        let c = flip() * heading.to_rotation_matrix().matrix() * flip();
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(c))
    };
    let mut madgwick = [
        (
            "Madgwick β=0.1",
            Madgwick::new_with_quat(dt, 0.1, start_flu),
        ),
        (
            "Madgwick β=0.01",
            Madgwick::new_with_quat(dt, 0.01, start_flu),
        ),
    ];
    let mut mahony = [
        (
            "Mahony kp=0.5",
            Mahony::new_with_quat(dt, 0.5, 0.0, start_flu),
        ),
        (
            "Mahony kp=0.05 ki=0.005",
            Mahony::new_with_quat(dt, 0.05, 0.005, start_flu),
        ),
    ];
    let mut peer_at: Vec<Vec<[f64; 3]>> = vec![Vec::new(); 4];
    Simulator::new(opts).unwrap().run(|t, ev| match ev {
        SimEvent::Gyro(r) => gyro = r,
        SimEvent::Accel(f) => {
            let g = flip() * gyro;
            let a = flip() * f;
            for (_, m) in &mut madgwick {
                let _ = m.update_imu(&g, &a);
            }
            for (_, m) in &mut mahony {
                let _ = m.update_imu(&g, &a);
            }
        }
        SimEvent::Truth { attitude, .. } => {
            first_truth.get_or_insert(attitude.to_quaternion());
            truth.push((t, attitude.to_degrees_normalized()));
            let quats = [
                madgwick[0].1.quat(),
                madgwick[1].1.quat(),
                mahony[0].1.quat(),
                mahony[1].1.quat(),
            ];
            for (i, q) in quats.iter().enumerate() {
                peer_at[i].push(to_ned_euler(q).to_degrees_normalized());
            }
        }
        SimEvent::Gps(_) | SimEvent::Temperature(_) | SimEvent::Fix(_) => {}
    });
    let mask = sustained_turn_mask(&truth);
    let mut rows = Vec::new();
    let ours = fuse_simulation(&opts, Config::default()).unwrap();
    let mut ours_at = Vec::new();
    for (t, _) in &truth {
        let i = ours.fused.partition_point(|f| f.t_ns <= *t);
        ours_at.push(ours.fused[i - 1].attitude_deg);
    }
    let names = [
        "glass-ahrs (GPS attitude + gyro)".to_string(),
        madgwick[0].0.to_string(),
        madgwick[1].0.to_string(),
        mahony[0].0.to_string(),
        mahony[1].0.to_string(),
    ];
    let series = [&ours_at, &peer_at[0], &peer_at[1], &peer_at[2], &peer_at[3]];
    for (name, est) in names.iter().zip(series) {
        let mut roll = Vec::new();
        let mut pitch = Vec::new();
        for ((k, (_, tr)), e) in mask.iter().zip(&truth).zip(est.iter()) {
            if *k {
                roll.push(glass_core::wrap_deg(e[2] - tr[2]));
                pitch.push(e[1] - tr[1]);
            }
        }
        rows.push(PeerRow {
            name: name.clone(),
            roll_rms_deg: rms(&roll),
            pitch_rms_deg: rms(&pitch),
            samples: roll.len(),
        });
    }
    rows
}
