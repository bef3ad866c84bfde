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
pub mod line_bias;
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
    /// A satellite at `azimuth_deg` (from true north, clockwise) and `elevation_deg`.
    #[must_use]
    pub fn from_azimuth_elevation(
        id: u8,
        azimuth_deg: f64,
        elevation_deg: f64,
        phase_cycles: [f64; 2],
    ) -> Self {
        let (sa, ca) = azimuth_deg.to_radians().sin_cos();
        let (se, ce) = elevation_deg.to_radians().sin_cos();
        Self {
            id,
            los: Vector3::new(ce * ca, ce * sa, -se),
            phase_cycles,
        }
    }

    /// Azimuth in [0, 360) and elevation of the line of sight, °.
    #[must_use]
    pub fn azimuth_elevation_deg(&self) -> (f64, f64) {
        let az = self.los.y.atan2(self.los.x).to_degrees().rem_euclid(360.0);
        let el = (-self.los.z).clamp(-1.0, 1.0).asin().to_degrees();
        (az, el)
    }
}

impl Array {
    /// The array of two baselines given in metres, body axes.
    #[must_use]
    pub fn from_baselines_m(baselines_m: &[[f64; 3]; 2]) -> Self {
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
