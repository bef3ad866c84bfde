//! GPS attitude from L1 carrier phase (the paper's section III): a GPS-like constellation,
//! the single-difference phase model of a common-clock multi-antenna receiver, integer
//! ambiguity resolution with an integrity test, and the known- and unknown-line-bias
//! attitude solutions with their per-epoch covariance.
//!
//! Conventions: lines of sight are unit vectors in NED from the receiver to the satellite;
//! a baseline `b` (body axes, from the master antenna to another) gives the single
//! difference, in metres, `e · (R b) + β` where `R` is `nav_from_body` and `β` the line bias
//! of that antenna pair; in cycles, that over λ plus an integer.

pub mod calibrate;
pub mod constellation;
pub mod pipeline;
pub mod solve;

use nalgebra::Vector3;

/// GPS L1 wavelength, m.
pub const L1_WAVELENGTH_M: f64 = 0.190_293_672_798_365;

/// One satellite seen at one epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sight {
    /// PRN-like identifier.
    pub id: u8,
    /// Unit line of sight, NED.
    pub los: Vector3<f64>,
    /// Single-difference carrier phase per baseline, cycles.
    pub phase_cycles: [f64; 2],
}

/// The antenna array: two baselines from the master antenna, body axes, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Array {
    /// The baselines.
    pub baselines: [Vector3<f64>; 2],
}

impl Sight {
    /// A satellite of a `/gnss/phase` message.
    #[must_use]
    pub fn from_record(s: &crate::record::SatellitePhase) -> Self {
        let (sa, ca) = s.azimuth_deg.to_radians().sin_cos();
        let (se, ce) = s.elevation_deg.to_radians().sin_cos();
        Self {
            id: s.id,
            los: Vector3::new(ce * ca, ce * sa, -se),
            phase_cycles: s.phase_cycles,
        }
    }

    /// The satellite as a `/gnss/phase` entry: angles to 1e-6° (0.01 µm of a 0.5 m
    /// baseline), phases to 1e-5 cycle (2 µm).
    #[must_use]
    pub fn to_record(&self) -> crate::record::SatellitePhase {
        use crate::record::round_dp;
        let az = self.los.y.atan2(self.los.x).to_degrees().rem_euclid(360.0);
        let el = (-self.los.z).clamp(-1.0, 1.0).asin().to_degrees();
        crate::record::SatellitePhase {
            id: self.id,
            azimuth_deg: round_dp(az, 6) % 360.0,
            elevation_deg: round_dp(el, 6),
            phase_cycles: self.phase_cycles.map(|p| round_dp(p, 5)),
        }
    }
}

impl Array {
    /// The array of a `/gnss/phase` message.
    #[must_use]
    pub fn from_record(baselines_m: &[[f64; 3]; 2]) -> Self {
        Self {
            baselines: baselines_m.map(Vector3::from),
        }
    }

    /// The paper's array, read as two perpendicular baselines from the master antenna:
    /// 0.50 m fore–aft and 0.36 m across (an isosceles-triangle layout of 36 and 50 cm legs).
    #[must_use]
    pub fn paper() -> Self {
        Self {
            baselines: [Vector3::new(0.50, 0.0, 0.0), Vector3::new(0.0, 0.36, 0.0)],
        }
    }

    /// Two perpendicular baselines of `length_m` each (the accuracy study).
    #[must_use]
    pub fn square(length_m: f64) -> Self {
        Self {
            baselines: [
                Vector3::new(length_m, 0.0, 0.0),
                Vector3::new(0.0, length_m, 0.0),
            ],
        }
    }
}
pub mod study;
