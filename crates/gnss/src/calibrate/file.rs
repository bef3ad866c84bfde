//! The calibration file (JSON): what `gnss calibrate` writes and `gnss solve --calibration`
//! reads, checked on the way in.

use super::Coverage;
use super::map::PhaseMap;
use crate::{Array, L1_WAVELENGTH_M, Sight};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// File format tag of a calibration.
pub const FORMAT: &str = "glass-ahrs gnss calibration 1";

/// RMS phase error after each calibration step, mm (the paper's Fig. 10).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseErrorReport {
    /// Single differences used.
    pub samples: usize,
    /// Less the constant line bias only.
    pub raw_mm: f64,
    /// Less the phase map too.
    pub map_mm: f64,
    /// Less the line bias averaged over the window (its drift) too.
    pub line_bias_mm: f64,
}

/// A calibration file that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{file}: {reason}")]
pub struct CalibrationFileError {
    /// The file.
    pub file: String,
    /// What is wrong with it.
    pub reason: String,
}

/// A calibration file: everything a solver needs beyond the phases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// [`FORMAT`].
    pub format: String,
    /// The baselines it was made for, body axes, m.
    pub baselines_m: [[f64; 3]; 2],
    /// Constant line bias per baseline (modulo a cycle), m.
    pub line_bias_m: [f64; 2],
    /// Window of the line-bias average, hours.
    pub window_hours: f64,
    /// Phase error 1σ without the map (the constant line bias only), m.
    pub sigma_raw_m: f64,
    /// Phase error 1σ after the map, m: what a solver applying the map assumes.
    pub sigma_map_m: f64,
    /// Phase error 1σ after the map and the line-bias drift, m.
    pub sigma_tracked_m: f64,
    /// 1σ of the line bias's drift about its constant, m: √(map² − tracked²).
    pub line_bias_sigma_m: f64,
    /// 1σ of the white part of the phase error, m, from the differences between
    /// consecutive epochs of one satellite (the pattern and the drift cancel there): what
    /// averaging fixes over time removes; the rest is common to consecutive fixes.
    pub sigma_white_m: f64,
    /// The fit's own residuals.
    pub report: PhaseErrorReport,
    /// Coverage of the sky by the satellite tracks (the paper's Fig. 8).
    pub coverage: Coverage,
    /// Each session's residuals under a calibration made without it (none with one
    /// session); the 1σ above are the larger of these and the fit's.
    pub cross_validated: Option<PhaseErrorReport>,
    /// The map.
    pub map: PhaseMap,
}

impl Calibration {
    /// Parses a calibration file's text, `name` naming it in errors.
    ///
    /// # Errors
    /// [`CalibrationFileError`] naming the file and what is wrong with it.
    pub fn parse(text: &str, name: &str) -> Result<Self, CalibrationFileError> {
        let invalid = |reason: String| CalibrationFileError {
            file: name.to_owned(),
            reason,
        };
        let cal: Self = serde_json::from_str(text)
            .map_err(|e| invalid(format!("not a calibration file: {e}")))?;
        if cal.format != FORMAT {
            return Err(invalid(format!(
                "format {:?}, expected {FORMAT:?}",
                cal.format
            )));
        }
        let finite = cal
            .baselines_m
            .iter()
            .flatten()
            .chain(&cal.line_bias_m)
            .chain(&[
                cal.sigma_raw_m,
                cal.sigma_map_m,
                cal.sigma_tracked_m,
                cal.line_bias_sigma_m,
                cal.sigma_white_m,
            ])
            .all(|x| x.is_finite());
        if !finite
            || cal.sigma_map_m <= 0.0
            || cal.sigma_raw_m <= 0.0
            || cal.sigma_tracked_m <= 0.0
            || cal.line_bias_sigma_m < 0.0
            || cal.sigma_white_m < 0.0
        {
            return Err(invalid(
                "baselines, line biases and sigmas must be finite, sigmas positive".to_owned(),
            ));
        }
        cal.map.check().map_err(invalid)?;
        Ok(cal)
    }

    /// The file's text (JSON, one line).
    ///
    /// # Errors
    /// serde's, which plain numbers, strings and arrays do not give.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string(self)? + "\n")
    }

    /// Whether it was made for `array` (to a millimetre).
    #[must_use]
    pub fn fits(&self, array: &Array) -> bool {
        (0..2).all(|i| (Vector3::from(self.baselines_m[i]) - array.baselines[i]).norm() < 1e-3)
    }

    /// `sights` less the map, for an array at `attitude`.
    #[must_use]
    pub fn correct(&self, attitude: &UnitQuaternion<f64>, sights: &[Sight]) -> Vec<Sight> {
        sights
            .iter()
            .map(|s| {
                let body = attitude.inverse() * s.los;
                let mut out = *s;
                for i in 0..2 {
                    out.phase_cycles[i] -= self.map.eval_m(i, &body) / L1_WAVELENGTH_M;
                }
                out
            })
            .collect()
    }
}
