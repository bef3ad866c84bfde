//! Pure estimation math: the paper's GPS/gyro attitude filter and its gain design.
//!
//! No I/O, no clock, no graphics: time comes in with the samples. See [`Ahrs::propagate`]
//! for the time update, [`Ahrs::correct`] for the measurement update and [`gain::design`]
//! for the off-line gain.

pub mod attitude;
pub mod filter;
pub mod gain;

pub use attitude::{Euler, wrap_deg, wrap_pi};
pub use filter::{
    Ahrs, BaselineFix, Config, Correction, Counters, Estimate, Formulation, GpsAttitude, Mode,
    Rejection,
};
pub use gain::{GainError, NoiseModel, SteadyState};
