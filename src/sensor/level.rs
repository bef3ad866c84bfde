//! The `level` measurement: on level ground, at rest, the mean GPS attitude of the antenna
//! array and the mean gyro rates. One averaging for both users: `glass-ahrs level`
//! ([`super::drive::measure_level`], over its own port threads) and the live session's
//! `level` control ([`super::live::Session::start_level`]).

use super::mount::{Aircraft, LevelRecord};
use nalgebra::Vector3;

/// Fewer valid GPS attitudes than this in the averaging time: no level.
pub const MIN_ATTITUDES: u32 = 10;
/// A gyro axis whose rate spreads more than this (1σ, °/s) says the aircraft moved.
pub const MAX_REST_SPREAD_DPS: f64 = 0.5;

/// Why a level measurement gave nothing usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LevelError {
    /// Too few GPS attitudes.
    #[error(
        "level: only {n} valid GPS attitudes in {secs:.0} s; a full attitude source (PASHR, NAV-ATT) is needed"
    )]
    TooFewAttitudes {
        /// How many came.
        n: u32,
        /// In how long, s.
        secs: f64,
    },
    /// The gyros moved.
    #[error(
        "level: the gyros say the aircraft moved (rate spread {:.2}/{:.2}/{:.2} °/s); hold it still and run again",
        spread_dps[0], spread_dps[1], spread_dps[2]
    )]
    Moved {
        /// Standard deviation of each axis's rate, °/s.
        spread_dps: [f64; 3],
    },
}

/// What `level` measured: mean array attitude (degrees) and gyro rates at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelMeasure {
    /// Mean heading of the array, °.
    pub heading_deg: f64,
    /// Mean pitch, °.
    pub pitch_deg: f64,
    /// Mean roll, °.
    pub roll_deg: f64,
    /// Mean gyro rates at rest, body axes, °/s.
    pub gyro_rest_dps: [f64; 3],
    /// Valid attitudes averaged.
    pub attitudes: u32,
}

/// Sums of the GPS attitudes and gyro rates seen so far.
#[derive(Debug, Clone, Default)]
pub struct LevelAverage {
    sin: f64,
    cos: f64,
    pitch: f64,
    roll: f64,
    n_att: u32,
    gyro_sum: [f64; 3],
    gyro_sq: [f64; 3],
    n_gyro: u32,
}

impl LevelAverage {
    /// Nothing averaged yet.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// A valid GPS attitude of the array (yaw, pitch, roll, rad), as the receiver sent it:
    /// before the aircraft file's antenna offset is taken off.
    pub fn attitude(&mut self, euler_rad: [f64; 3]) {
        if euler_rad.iter().any(|x| !x.is_finite()) {
            return;
        }
        self.sin += euler_rad[0].sin();
        self.cos += euler_rad[0].cos();
        self.pitch += euler_rad[1];
        self.roll += euler_rad[2];
        self.n_att += 1;
    }

    /// A gyro sample in body axes (after the aircraft file's gyro mounting), rad/s.
    pub fn gyro(&mut self, body_rad_per_sec: &Vector3<f64>) {
        if body_rad_per_sec.iter().any(|x| !x.is_finite()) {
            return;
        }
        for i in 0..3 {
            let d = body_rad_per_sec[i].to_degrees();
            self.gyro_sum[i] += d;
            self.gyro_sq[i] += d * d;
        }
        self.n_gyro += 1;
    }

    /// Valid attitudes so far.
    #[must_use]
    pub fn attitudes(&self) -> u32 {
        self.n_att
    }

    /// The means after `secs` of averaging.
    ///
    /// # Errors
    /// [`LevelError::TooFewAttitudes`] with fewer than [`MIN_ATTITUDES`];
    /// [`LevelError::Moved`] when a gyro axis spread more than [`MAX_REST_SPREAD_DPS`].
    pub fn finish(&self, secs: f64) -> Result<LevelMeasure, LevelError> {
        if self.n_att < MIN_ATTITUDES {
            return Err(LevelError::TooFewAttitudes {
                n: self.n_att,
                secs,
            });
        }
        let rest = self.gyro_sum.map(|s| s / f64::from(self.n_gyro.max(1)));
        if self.n_gyro > 0 {
            let spread: [f64; 3] = std::array::from_fn(|i| {
                (self.gyro_sq[i] / f64::from(self.n_gyro) - rest[i] * rest[i])
                    .max(0.0)
                    .sqrt()
            });
            if spread.iter().any(|s| *s > MAX_REST_SPREAD_DPS) {
                return Err(LevelError::Moved { spread_dps: spread });
            }
        }
        let n = f64::from(self.n_att);
        Ok(LevelMeasure {
            heading_deg: self.sin.atan2(self.cos).to_degrees(),
            pitch_deg: (self.pitch / n).to_degrees(),
            roll_deg: (self.roll / n).to_degrees(),
            gyro_rest_dps: rest,
            attitudes: self.n_att,
        })
    }
}

impl LevelMeasure {
    /// Writes the measurement into `aircraft` as `glass-ahrs level` saves it: the antenna
    /// array's pitch and roll offsets (and its heading offset, given the aircraft's true
    /// heading `heading_deg` while levelling), and the `[level]` record.
    pub fn apply(&self, aircraft: &mut Aircraft, secs: f64, heading_deg: Option<f64>) {
        // Thousandths of a degree: far below what the GPS resolves, and readable in the file.
        let round = |x: f64| (x * 1000.0).round() / 1000.0;
        aircraft.antenna.offset_deg[1] = round(self.pitch_deg);
        aircraft.antenna.offset_deg[2] = round(self.roll_deg);
        if let Some(h) = heading_deg {
            aircraft.antenna.offset_deg[0] = round(glass_core::wrap_deg(self.heading_deg - h));
        }
        aircraft.level = Some(LevelRecord {
            when_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            secs,
            gyro_rest_dps: self.gyro_rest_dps.map(|x| (x * 1e4).round() / 1e4),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::float_cmp, reason = "rounded to thousandths: exact")]
    fn still_and_level_gives_the_means() {
        let mut a = LevelAverage::new();
        for k in 0..20 {
            let wobble = if k % 2 == 0 { 0.001 } else { -0.001 };
            a.attitude([
                (359.0f64 + if k % 2 == 0 { 2.0 } else { 0.0 }).to_radians(),
                1.5f64.to_radians() + wobble,
                (-0.8f64).to_radians(),
            ]);
            a.gyro(&Vector3::new(
                0.02f64.to_radians(),
                0.0,
                -0.03f64.to_radians(),
            ));
        }
        let m = a.finish(5.0).unwrap();
        // Headings either side of north average to north, not to 180°.
        assert!(glass_core::wrap_deg(m.heading_deg).abs() < 1e-9, "{m:?}");
        assert!((m.pitch_deg - 1.5).abs() < 1e-9 && (m.roll_deg + 0.8).abs() < 1e-9);
        assert!((m.gyro_rest_dps[0] - 0.02).abs() < 1e-9);
        let mut plane = Aircraft::default();
        m.apply(&mut plane, 5.0, Some(0.0));
        assert_eq!(plane.antenna.offset_deg, [0.0, 1.5, -0.8]);
        assert_eq!(plane.level.unwrap().secs, 5.0);
    }

    #[test]
    fn too_few_attitudes_and_moving_are_refused() {
        let mut a = LevelAverage::new();
        a.attitude([0.0; 3]);
        a.attitude([f64::NAN, 0.0, 0.0]);
        assert_eq!(
            a.finish(5.0),
            Err(LevelError::TooFewAttitudes { n: 1, secs: 5.0 })
        );
        for k in 0..20 {
            a.attitude([0.0; 3]);
            let r = if k % 2 == 0 { 2.0f64 } else { -2.0 }.to_radians();
            a.gyro(&Vector3::new(r, 0.0, 0.0));
        }
        let e = a.finish(5.0).unwrap_err();
        assert!(matches!(e, LevelError::Moved { .. }), "{e}");
        assert!(e.to_string().contains("moved"), "{e}");
    }
}
