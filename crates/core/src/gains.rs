//! Gains files (TOML): the noise model a filter is designed from, the steady-state gain it
//! gives and the coasting 1σ it predicts. `glass-ahrs tune` writes them from an Allan
//! analysis; `--gains FILE` (fuse, replay, live) loads the noise model, and the gain is
//! designed from it again (and compared with the file's).
//!
//! ```toml
//! [noise]
//! gyro_arw_deg_per_sqrt_s = [0.05, 0.05, 0.05]       # p, q, r
//! gyro_rrw_dps_per_sqrt_s = [2.9e-4, 2.9e-4, 2.9e-4]
//! gyro_bias_initial_dps = [0.0417, 0.0417, 0.0417]
//! gps_sigma_deg = [0.2, 0.1, 0.15]                    # yaw, pitch, roll
//! gps_interval_s = 0.5
//! design_rrw_floor_dps_per_sqrt_s = 5.7e-5
//! ```

use crate::gain::{self, ErrorFrame, SteadyState};
use crate::{GainError, NoiseModel};
use nalgebra::{Matrix3, Matrix6};
use serde::{Deserialize, Serialize};

/// `[noise]`, in the file's units (degrees, seconds).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSection {
    /// Angle random walk per gyro axis `[p, q, r]`, °/√s.
    pub gyro_arw_deg_per_sqrt_s: [f64; 3],
    /// Rate random walk per gyro axis, °/s/√s (0: a random-constant bias).
    pub gyro_rrw_dps_per_sqrt_s: [f64; 3],
    /// 1σ of the turn-on bias, °/s.
    pub gyro_bias_initial_dps: [f64; 3],
    /// GPS attitude 1σ `[yaw, pitch, roll]`, °.
    pub gps_sigma_deg: [f64; 3],
    /// Interval between GPS fixes, s.
    pub gps_interval_s: f64,
    /// Smallest rate random walk the design uses, °/s/√s.
    pub design_rrw_floor_dps_per_sqrt_s: f64,
}

/// `[gain]`: the quaternion filter's steady-state gain, for the record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainSection {
    /// Rows: attitude error about body x, y, z (rad), bias p, q, r (rad/s); columns: the
    /// GPS innovation about body x, y, z (rad), at level flight.
    pub rows: Vec<[f64; 3]>,
}

/// `[predicted]`: what the design predicts, `[yaw, pitch, roll]` in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Predicted {
    /// 1σ just after a fix in steady state.
    pub aided_sigma_deg: [f64; 3],
    /// 1σ after coasting 1 minute from steady state.
    pub coast_1min_sigma_deg: [f64; 3],
    /// 1σ after coasting 5 minutes.
    pub coast_5min_sigma_deg: [f64; 3],
    /// Mean growth of the 1σ over the first 5 minutes of coasting, °/min.
    pub coast_growth_deg_per_min: [f64; 3],
}

/// `[temperature]`: the gyro's bias against its temperature, fitted by `tune --warm-up`
/// on a static warm-up recording (`b(T) = b + k·(T − reference)`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemperatureSection {
    /// The temperature at which the correction is zero, °C.
    pub reference_c: f64,
    /// `k` per gyro axis `[p, q, r]`, °/s per °C.
    pub bias_dps_per_c: [f64; 3],
    /// The temperatures the fit saw, °C: it is not to be trusted beyond them.
    pub range_c: [f64; 2],
}

impl TemperatureSection {
    /// The filter's model (radians).
    #[must_use]
    pub fn to_model(&self) -> crate::TemperatureModel {
        crate::TemperatureModel {
            reference_c: self.reference_c,
            bias_rad_per_sec_per_c: self.bias_dps_per_c.map(f64::to_radians),
        }
    }
}

/// `[g_sensitivity]`: the gyro's bias against specific force, fitted by `tune --tumble`
/// on a tumble test (the multi-position static test of `characterize tumble`):
/// `b(f) = b + G·f`, applied as `G·(f − f₁)` with `f₁` level at rest.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GSensitivitySection {
    /// `G`, a row per gyro axis `[p, q, r]`, a column per specific-force axis `[x, y, z]`,
    /// °/s per g.
    pub dps_per_g: [[f64; 3]; 3],
}

impl GSensitivitySection {
    /// The filter's model (radians, m/s²).
    #[must_use]
    pub fn to_model(&self) -> crate::GSensitivityModel {
        crate::GSensitivityModel {
            rad_per_sec_per_mps2: self
                .dps_per_g
                .map(|row| row.map(|x| x.to_radians() / crate::STANDARD_GRAVITY_MPS2)),
        }
    }
}

/// A gains file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// How it was made.
    #[serde(default)]
    pub made_by: String,
    /// The noise model.
    pub noise: NoiseSection,
    /// The gain (written by `tune`; optional when reading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<GainSection>,
    /// Predictions (written by `tune`; optional when reading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predicted: Option<Predicted>,
    /// The bias against temperature (written by `tune --warm-up`; optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature: Option<TemperatureSection>,
    /// The bias against specific force (written by `tune --tumble`; optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g_sensitivity: Option<GSensitivitySection>,
}

/// A bad gains file.
#[derive(Debug, thiserror::Error)]
pub enum GainsError {
    /// Not a gains file, or its noise model admits no gain.
    #[error("{path}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}

impl NoiseSection {
    /// The filter's noise model (radians).
    #[must_use]
    pub fn to_model(&self) -> NoiseModel {
        NoiseModel {
            gyro_arw_rad_per_sqrt_sec: self.gyro_arw_deg_per_sqrt_s.map(f64::to_radians),
            gyro_rrw_rad_per_sec_per_sqrt_sec: self.gyro_rrw_dps_per_sqrt_s.map(f64::to_radians),
            gyro_bias_initial_rad_per_sec: self.gyro_bias_initial_dps.map(f64::to_radians),
            gps_sigma_rad: self.gps_sigma_deg.map(f64::to_radians),
            gps_interval_secs: self.gps_interval_s,
            design_rrw_floor_rad_per_sec_per_sqrt_sec: self
                .design_rrw_floor_dps_per_sqrt_s
                .to_radians(),
        }
    }
}

/// The 1σ `[yaw, pitch, roll]` (°) after coasting `secs` from the steady-state posterior,
/// at level flight (body x, y, z errors are roll, pitch, yaw there).
fn coast_sigma(noise: &NoiseModel, steady: &SteadyState, secs: f64) -> [f64; 3] {
    let p: Matrix6<f64> = if secs <= 0.0 {
        steady.posterior
    } else {
        let (phi, q) = gain::discrete_model(noise, &noise.design_rrw(), &Matrix3::identity(), secs);
        phi * steady.posterior * phi.transpose() + q
    };
    [p[(2, 2)], p[(1, 1)], p[(0, 0)]].map(|v| v.max(0.0).sqrt().to_degrees())
}

impl Gains {
    /// Designs the gain for `noise` and predicts the coasting 1σ.
    ///
    /// # Errors
    /// [`GainError`] when the noise model admits no gain.
    pub fn design(noise: NoiseSection, made_by: String) -> Result<Self, GainError> {
        let model = noise.to_model();
        let steady = gain::design(&model, ErrorFrame::Body)?;
        let rows = (0..6)
            .map(|r| {
                [
                    steady.gain[(r, 0)],
                    steady.gain[(r, 1)],
                    steady.gain[(r, 2)],
                ]
            })
            .collect();
        let aided = coast_sigma(&model, &steady, 0.0);
        let one = coast_sigma(&model, &steady, 60.0);
        let five = coast_sigma(&model, &steady, 300.0);
        let growth = [0, 1, 2].map(|i| (five[i] - aided[i]) / 5.0);
        Ok(Self {
            made_by,
            noise,
            gain: Some(GainSection { rows }),
            predicted: Some(Predicted {
                aided_sigma_deg: aided,
                coast_1min_sigma_deg: one,
                coast_5min_sigma_deg: five,
                coast_growth_deg_per_min: growth,
            }),
            temperature: None,
            g_sensitivity: None,
        })
    }

    /// Parses a gains file's text (`name` for messages); the gain is designed again from the
    /// noise model and must match the file's, if it has one.
    ///
    /// # Errors
    /// [`GainsError::Invalid`] naming what is wrong.
    pub fn parse(text: &str, name: &str) -> Result<Self, GainsError> {
        let invalid = |reason: String| GainsError::Invalid {
            path: name.to_owned(),
            reason,
        };
        let g: Gains =
            toml::from_str(text).map_err(|e| invalid(e.to_string().trim().replace('\n', " ")))?;
        let fresh = Gains::design(g.noise, String::new()).map_err(|e| invalid(e.to_string()))?;
        if let (Some(file), Some(new)) = (&g.gain, &fresh.gain) {
            let worst = file
                .rows
                .iter()
                .flatten()
                .zip(new.rows.iter().flatten())
                .map(|(a, b)| (a - b).abs() / b.abs().max(1e-12))
                .fold(0.0f64, f64::max);
            if file.rows.len() != 6 || worst > 1e-6 {
                return Err(invalid(
                    "its [gain] is not the gain of its [noise] model (edited by hand?); remove [gain] or run `glass-ahrs tune` again".to_owned(),
                ));
            }
        }
        Ok(g)
    }

    /// The file's text: a comment saying what the sections are, then the TOML.
    ///
    /// # Errors
    /// [`GainsError::Invalid`] if a value cannot be written as TOML (never for finite
    /// numbers).
    pub fn to_text(&self, name: &str) -> Result<String, GainsError> {
        let body = toml::to_string(self).map_err(|e| GainsError::Invalid {
            path: name.to_owned(),
            reason: e.to_string(),
        })?;
        Ok(format!(
            "# glass-ahrs gains file (docs/tuning.md). [noise] is what the filter is designed from;\n# [gain] and [predicted] are what that design gives, for the record.\n{body}"
        ))
    }
}
