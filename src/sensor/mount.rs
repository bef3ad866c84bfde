//! How the sensors sit in the aircraft, from one TOML file (`--aircraft FILE`): the gyro
//! unit's axes (any of the 24 right-angle orientations, plus a small trim) and the antenna
//! array's heading/pitch/roll offset.
//!
//! ```toml
//! [gyro]
//! x_axis = "forward"      # where the gyro unit's x axis points in the aircraft
//! y_axis = "right"        # … and its y axis (z follows, right-handed)
//! trim_deg = [0.0, 0.0, 0.0]   # small extra rotation: yaw, pitch, roll
//!
//! [antenna]
//! offset_deg = [0.0, 0.0, 0.0] # the array's heading, pitch, roll in the aircraft
//! baseline_m = 1.20            # moving-base baseline length, checked against RELPOSNED
//! ```

use glass_core::Euler;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::path::Path;

/// A direction in the aircraft.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// +x, the nose.
    Forward,
    /// −x.
    Aft,
    /// +y, the right wing.
    Right,
    /// −y.
    Left,
    /// +z.
    Down,
    /// −z.
    Up,
}

impl Direction {
    fn vector(self) -> Vector3<f64> {
        match self {
            Direction::Forward => Vector3::x(),
            Direction::Aft => -Vector3::x(),
            Direction::Right => Vector3::y(),
            Direction::Left => -Vector3::y(),
            Direction::Down => Vector3::z(),
            Direction::Up => -Vector3::z(),
        }
    }
}

fn zero3() -> [f64; 3] {
    [0.0; 3]
}

fn forward() -> Direction {
    Direction::Forward
}

fn right() -> Direction {
    Direction::Right
}

/// `[gyro]`: the gyro unit's orientation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroMount {
    /// Where the unit's x axis points.
    #[serde(default = "forward")]
    pub x_axis: Direction,
    /// Where its y axis points.
    #[serde(default = "right")]
    pub y_axis: Direction,
    /// Small extra rotation (yaw, pitch, roll, degrees) after the right-angle one.
    #[serde(default = "zero3")]
    pub trim_deg: [f64; 3],
}

impl Default for GyroMount {
    fn default() -> Self {
        Self {
            x_axis: Direction::Forward,
            y_axis: Direction::Right,
            trim_deg: [0.0; 3],
        }
    }
}

/// `[antenna]`: the GPS antenna array.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AntennaMount {
    /// The array's heading, pitch and roll in the aircraft, degrees: what a full GPS attitude
    /// reads with the aircraft level, pointing north. A baseline (HDT, RELPOSNED) lies along
    /// the array's x axis.
    #[serde(default = "zero3")]
    pub offset_deg: [f64; 3],
    /// The baseline's length, m, if known: a RELPOSNED length more than 20 % off is not used.
    #[serde(default)]
    pub baseline_m: Option<f64>,
}

/// `[level]`: written by `glass-ahrs level`, for the record.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelRecord {
    /// When, seconds since 1970 (UTC) on the host's clock.
    #[serde(default)]
    pub when_unix_s: u64,
    /// Seconds of data averaged.
    #[serde(default)]
    pub secs: f64,
    /// The gyro rates at rest, mounted, °/s (the turn-on biases then).
    #[serde(default = "zero3")]
    pub gyro_rest_dps: [f64; 3],
}

/// The aircraft configuration file.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aircraft {
    /// The gyro unit.
    #[serde(default)]
    pub gyro: GyroMount,
    /// The antenna array.
    #[serde(default)]
    pub antenna: AntennaMount,
    /// The last `level` step, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<LevelRecord>,
}

/// A bad aircraft file.
#[derive(Debug, thiserror::Error)]
pub enum MountError {
    /// Could not read or write the file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML for this file.
    #[error("{path}: {reason}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong, with the line.
        reason: String,
    },
    /// The gyro axes are not at right angles.
    #[error("{path}: [gyro] x_axis = {x:?} and y_axis = {y:?} are not at right angles")]
    Axes {
        /// The file.
        path: String,
        /// x axis.
        x: Direction,
        /// y axis.
        y: Direction,
    },
    /// A trim or offset that is not finite, or a trim over 15°.
    #[error("{path}: {what}")]
    Value {
        /// The file.
        path: String,
        /// What is wrong.
        what: String,
    },
}

impl Aircraft {
    /// Reads and checks an aircraft file.
    ///
    /// # Errors
    /// [`MountError`] naming the file and what is wrong.
    pub fn load(path: &Path) -> Result<Self, MountError> {
        let text = std::fs::read_to_string(path).map_err(|source| MountError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses and checks the text of an aircraft file (`name` for the messages).
    ///
    /// # Errors
    /// [`MountError`] naming what is wrong.
    pub fn parse(text: &str, name: &str) -> Result<Self, MountError> {
        let a: Aircraft = toml::from_str(text).map_err(|e| MountError::Parse {
            path: name.to_owned(),
            reason: e.to_string().trim().replace('\n', " "),
        })?;
        a.check(name)?;
        Ok(a)
    }

    fn check(&self, name: &str) -> Result<(), MountError> {
        if self
            .gyro
            .x_axis
            .vector()
            .dot(&self.gyro.y_axis.vector())
            .abs()
            > 0.5
        {
            return Err(MountError::Axes {
                path: name.to_owned(),
                x: self.gyro.x_axis,
                y: self.gyro.y_axis,
            });
        }
        let value = |what: String| MountError::Value {
            path: name.to_owned(),
            what,
        };
        if self
            .gyro
            .trim_deg
            .iter()
            .any(|t| !t.is_finite() || t.abs() > 15.0)
        {
            return Err(value(format!(
                "[gyro] trim_deg = {:?}: each must be finite and within ±15° (use the axes for more)",
                self.gyro.trim_deg
            )));
        }
        if self.antenna.offset_deg.iter().any(|t| !t.is_finite()) {
            return Err(value("[antenna] offset_deg must be finite".to_owned()));
        }
        if self
            .antenna
            .baseline_m
            .is_some_and(|b| !(b.is_finite() && b > 0.0))
        {
            return Err(value(
                "[antenna] baseline_m must be a positive length".to_owned(),
            ));
        }
        Ok(())
    }

    /// Writes the file.
    ///
    /// # Errors
    /// [`MountError::Io`] when it cannot be written.
    pub fn save(&self, path: &Path) -> Result<(), MountError> {
        let text = toml::to_string(self).map_err(|e| MountError::Value {
            path: path.display().to_string(),
            what: e.to_string(),
        })?;
        // Beside it, made durable, then renamed over it: a power cut while the box saves a
        // level leaves the old file or the new one, never half of one.
        glass_format::atomic::write_file(path, text.as_bytes()).map_err(|source| MountError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// The rotation from the gyro unit's axes to the aircraft's.
    #[must_use]
    pub fn body_from_gyro(&self) -> Rotation3<f64> {
        let x = self.gyro.x_axis.vector();
        let y = self.gyro.y_axis.vector();
        let z = x.cross(&y);
        let right_angle = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        let [yaw, pitch, roll] = self.gyro.trim_deg.map(f64::to_radians);
        let trim = Euler {
            yaw_rad: yaw,
            pitch_rad: pitch,
            roll_rad: roll,
        }
        .to_quaternion()
        .to_rotation_matrix();
        trim * right_angle
    }

    /// The rotation from the antenna array's axes to the aircraft's.
    #[must_use]
    pub fn body_from_array(&self) -> UnitQuaternion<f64> {
        let [h, p, r] = self.antenna.offset_deg.map(f64::to_radians);
        Euler {
            yaw_rad: h,
            pitch_rad: p,
            roll_rad: r,
        }
        .to_quaternion()
    }

    /// Gyro rates in aircraft axes from the unit's.
    #[must_use]
    pub fn gyro_to_body(&self, rate: &[f64; 3]) -> Vector3<f64> {
        self.body_from_gyro() * Vector3::from(*rate)
    }

    /// The aircraft's attitude from the array's (a full GPS attitude).
    #[must_use]
    pub fn attitude_to_body(&self, array: &Euler) -> Euler {
        let nav_from_array = array.to_quaternion();
        Euler::from_quaternion(&(nav_from_array * self.body_from_array().inverse()))
    }

    /// A direction in the array's axes turned into the aircraft's.
    #[must_use]
    pub fn array_to_body(&self, v: &[f64; 3]) -> [f64; 3] {
        let b = self.body_from_array() * Vector3::from(*v);
        [b.x, b.y, b.z]
    }

    /// The baseline's direction in aircraft axes: the array's x axis.
    #[must_use]
    pub fn baseline_body(&self) -> [f64; 3] {
        let b = self.body_from_array() * Vector3::x();
        [b.x, b.y, b.z]
    }
}

/// The `[gyro] trim_deg` (yaw, pitch, roll, °) of a unit whose axes are turned by the
/// rotation vector `delta_rad` from the aircraft's (what `fuse --mounting-states` learns:
/// the gyro reads `exp(−[δ×]) ω`): the trim that turns its rates back. To first order
/// `(δz, δy, δx)`; for a unit already trimmed, the learnt turn is what is left, and (to first
/// order) adds to its trim.
#[must_use]
pub fn trim_for_mounting(delta_rad: [f64; 3]) -> [f64; 3] {
    let body_from_gyro = Rotation3::new(Vector3::from(delta_rad));
    let e = Euler::from_rotation_matrix(body_from_gyro.matrix());
    [glass_core::wrap_pi(e.yaw_rad), e.pitch_rad, e.roll_rad].map(f64::to_degrees)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trim from a learnt mounting undoes that mounting: the unit's rates, trimmed, are
    /// the aircraft's again.
    #[test]
    fn the_trim_for_a_mounting_turns_the_rates_back() {
        let delta = [2.0f64, -1.0, 1.5].map(f64::to_radians);
        let trim = trim_for_mounting(delta);
        for (t, want) in trim.iter().zip([1.5, -1.0, 2.0]) {
            assert!((t - want).abs() < 0.05, "{trim:?}");
        }
        let mount = Aircraft {
            gyro: GyroMount {
                trim_deg: trim,
                ..GyroMount::default()
            },
            ..Aircraft::default()
        };
        // The unit reads exp(−[δ×]) ω (the simulator's mounting).
        let gyro_from_body = Rotation3::new(-Vector3::from(delta));
        let omega = Vector3::new(0.3, -1.2, 0.7);
        let read = gyro_from_body * omega;
        let back = mount.gyro_to_body(&[read.x, read.y, read.z]);
        assert!((back - omega).norm() < 1e-12, "{back} against {omega}");
    }

    #[test]
    fn all_24_orientations_are_proper_rotations() {
        use Direction::{Aft, Down, Forward, Left, Right, Up};
        let all = [Forward, Aft, Right, Left, Down, Up];
        let mut n = 0;
        for x in all {
            for y in all {
                let text = format!(
                    "[gyro]\nx_axis = \"{}\"\ny_axis = \"{}\"\n",
                    name(x),
                    name(y)
                );
                match Aircraft::parse(&text, "t.toml") {
                    Ok(a) => {
                        let r = a.body_from_gyro();
                        assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
                        assert!((r * Vector3::x() - x.vector()).norm() < 1e-12);
                        n += 1;
                    }
                    Err(MountError::Axes { .. }) => {}
                    Err(e) => panic!("{e}"),
                }
            }
        }
        assert_eq!(n, 24);
    }

    fn name(d: Direction) -> &'static str {
        match d {
            Direction::Forward => "forward",
            Direction::Aft => "aft",
            Direction::Right => "right",
            Direction::Left => "left",
            Direction::Down => "down",
            Direction::Up => "up",
        }
    }

    #[test]
    fn upside_down_unit_flips_the_rates_it_should() {
        // Mounted upside down, nose still forward: x forward, y left (z up).
        let a = Aircraft::parse("[gyro]\nx_axis = \"forward\"\ny_axis = \"left\"\n", "t").unwrap();
        let body = a.gyro_to_body(&[0.1, 0.2, 0.3]);
        assert!((body - Vector3::new(0.1, -0.2, -0.3)).norm() < 1e-12);
    }

    #[test]
    fn antenna_offset_is_removed_from_gps_attitude() {
        let a = Aircraft::parse("[antenna]\noffset_deg = [90.0, 0.0, 0.0]\n", "t").unwrap();
        // An array turned 90° right reads 90° when the aircraft heads north.
        let body = a.attitude_to_body(&Euler::from_degrees(90.0, 0.0, 0.0));
        assert!(body.yaw_rad.abs() < 1e-9, "{body:?}");
        let b = a.baseline_body();
        assert!((b[1] - 1.0).abs() < 1e-9, "{b:?}");
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        for (text, what) in [
            (
                "[gyro]\nx_axis = \"forward\"\ny_axis = \"aft\"\n",
                "right angles",
            ),
            ("[gyro]\nx_axis = \"sideways\"\n", "sideways"),
            ("[gyro]\ntrim_deg = [0.0, 30.0, 0.0]\n", "±15°"),
            ("[antena]\n", "antena"),
            ("[antenna]\nbaseline_m = -1.0\n", "positive"),
        ] {
            let e = Aircraft::parse(text, "plane.toml").unwrap_err().to_string();
            assert!(e.contains("plane.toml") && e.contains(what), "{e}");
        }
    }
}
