//! A check of the aircraft file's mounting against the data: the gyros' and the GPS's
//! attitude changes over 10 s windows.

use glass_core::attitude::{Euler, euler_rate_matrix};
use glass_core::wrap_pi;
use nalgebra::Vector3;
use std::collections::BTreeSet;

/// Compares what the gyros say the attitude did with what the GPS says, over 10 s windows,
/// to catch a wrongly configured mounting (a yaw rate of the wrong sign in a turn).
#[derive(Clone, Debug, Default)]
pub(super) struct MountCheck {
    start_ns: Option<u64>,
    /// Σ gyro-predicted change of yaw, pitch, roll, rad.
    gyro: [f64; 3],
    /// Σ GPS change, rad, and which axes the GPS gave.
    gps: [f64; 3],
    gps_axes: [bool; 3],
    gps_steps: u32,
    last_gps: Option<([f64; 3], [bool; 3])>,
    last_gyro_ns: Option<u64>,
    warned: BTreeSet<(usize, bool)>,
}

const AXES: [&str; 3] = ["yaw", "pitch", "roll"];

impl MountCheck {
    pub(super) fn gyro(&mut self, t_ns: u64, rate: &Vector3<f64>, att: &Euler) {
        let Some(prev) = self.last_gyro_ns.replace(t_ns) else {
            return;
        };
        let dt = t_ns.saturating_sub(prev) as f64 * 1e-9;
        if dt > 0.3 || att.pitch_rad.cos().abs() < 0.3 {
            return;
        }
        // Equation (5): the Euler rates the gyros give.
        let euler_rate = euler_rate_matrix(att.pitch_rad, att.roll_rad) * rate;
        for (sum, r) in self.gyro.iter_mut().zip(euler_rate.iter()) {
            *sum += r * dt;
        }
    }

    /// A GPS epoch: the angles it gives (`given`), radians. Returns new warnings.
    pub(super) fn gps(&mut self, t_ns: u64, angles: [f64; 3], given: [bool; 3]) -> Vec<String> {
        if let Some((prev, prev_given)) = self.last_gps {
            for i in 0..3 {
                if given[i] && prev_given[i] {
                    self.gps[i] += wrap_pi(angles[i] - prev[i]);
                    self.gps_axes[i] = true;
                }
            }
            self.gps_steps += 1;
        }
        self.last_gps = Some((angles, given));
        let start = *self.start_ns.get_or_insert(t_ns);
        if t_ns.saturating_sub(start) < 10_000_000_000 {
            return Vec::new();
        }
        let mut out = Vec::new();
        if self.gps_steps >= 5 {
            for (i, axis) in AXES.iter().enumerate() {
                let (gps, gyro) = (self.gps[i].to_degrees(), self.gyro[i].to_degrees());
                if !self.gps_axes[i] || gps.abs() < 10.0 {
                    continue;
                }
                let ratio = gyro / gps;
                let wrong_sign = ratio < -0.3;
                if (wrong_sign || !(0.5..=2.0).contains(&ratio))
                    && self.warned.insert((i, wrong_sign))
                {
                    out.push(format!(
                        "the gyros' {} rate {} the GPS ({gyro:+.0}° against {gps:+.0}° in 10 s): check [gyro] x_axis and y_axis in the aircraft file",
                        axis,
                        if wrong_sign { "has the wrong sign against" } else { "disagrees with" },
                    ));
                }
            }
        }
        *self = Self {
            warned: std::mem::take(&mut self.warned),
            last_gps: self.last_gps,
            last_gyro_ns: self.last_gyro_ns,
            start_ns: Some(t_ns),
            ..Self::default()
        };
        out
    }
}
