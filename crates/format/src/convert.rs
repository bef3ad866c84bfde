//! Conversions between recording messages and the core's filter inputs and outputs: the
//! one place a decoded message meets the filter ([`feed`]), for `fuse`, replay, the live
//! session and the browser alike.

use crate::{GpsAttitudeMsg, GpsBaselineMsg, GyroMsg, Message, Record};
use glass_core::{Ahrs, BaselineFix, Euler, GpsAttitude, GyroProfile};
use nalgebra::Vector3;

/// The filter's input for a GPS attitude message.
#[must_use]
pub fn gps_fix(m: &GpsAttitudeMsg) -> GpsAttitude {
    GpsAttitude {
        attitude: Euler::from_degrees(m.yaw_deg, m.pitch_deg, m.roll_deg),
        valid: m.valid,
        sigma_rad: m.sigma_deg.map(|s| s.map(f64::to_radians)),
        slow_sigma_rad: m.slow_sigma_deg.map(|s| s.map(f64::to_radians)),
    }
}

/// The filter's input for a `/gps/baseline` message.
#[must_use]
pub fn baseline_fix(m: &GpsBaselineMsg) -> BaselineFix {
    BaselineFix {
        body: m.body,
        heading_rad: m.heading_deg.to_radians(),
        elevation_rad: m.elevation_deg.map(f64::to_radians),
        sigma_rad: m.sigma_deg.map(|s| s.map(f64::to_radians)),
        valid: m.valid,
    }
}

/// The filter's input for a gyro message, rad/s.
#[must_use]
pub fn gyro_rate(m: &GyroMsg) -> Vector3<f64> {
    Vector3::new(m.p_dps, m.q_dps, m.r_dps).map(f64::to_radians)
}

/// Feeds one decoded message at `t_ns` to the filter; `true` after a gyro sample (a new
/// estimate is due).
pub fn feed(filter: &mut Ahrs, t_ns: u64, msg: &Message) -> bool {
    match msg {
        Message::Gyro(g) => {
            filter.propagate(t_ns, &gyro_rate(g));
            true
        }
        Message::GpsAttitude(g) => {
            // A rejected fix is counted by the filter itself.
            let _ = filter.correct(t_ns, &gps_fix(g));
            false
        }
        Message::GpsBaseline(b) => {
            let _ = filter.correct_baseline(t_ns, &baseline_fix(b));
            false
        }
        Message::Temperature(t) => {
            filter.set_temperature(t.temp_c);
            false
        }
        Message::Accel(a) => {
            filter.set_specific_force([a.x_mps2, a.y_mps2, a.z_mps2]);
            false
        }
        _ => false,
    }
}

/// The `/imu/gyro` channel's metadata key saying in whose axes a recording's sensors are;
/// [`AIRCRAFT_AXES`] is its one value: the box's own recordings, whose `live` turned the
/// gyro, the accelerometer and the GPS attitude into the aircraft's axes by the aircraft
/// file before recording them. Without it, a recording's sensors are in their own axes, or
/// nobody says.
pub const AXES_KEY: &str = "axes";

/// The value of [`AXES_KEY`] for a recording in the aircraft's axes.
pub const AIRCRAFT_AXES: &str = "aircraft";

/// The `/imu/gyro` metadata of a recording in the aircraft's axes (what `live` writes).
#[must_use]
pub fn aircraft_axes_metadata() -> std::collections::BTreeMap<String, String> {
    std::collections::BTreeMap::from([(AXES_KEY.to_owned(), AIRCRAFT_AXES.to_owned())])
}

/// Whether a record's channel says its recording is in the aircraft's axes already.
#[must_use]
pub fn in_aircraft_axes(rec: &Record) -> bool {
    rec.channel().metadata.get(AXES_KEY).map(String::as_str) == Some(AIRCRAFT_AXES)
}

/// The gyro profile a recording names on its `/imu/gyro` channel, if any.
#[must_use]
pub fn recorded_profile(rec: &Record) -> Option<GyroProfile> {
    rec.channel()
        .metadata
        .get("gyro_profile")
        .and_then(|n| GyroProfile::from_name(n))
}
