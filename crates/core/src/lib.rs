//! The estimation core of glass-ahrs: the paper's GPS/gyro attitude filter, its gain
//! design, gains files and the gyro profiles' noise models.
//!
//! No I/O, no clock, no graphics, nothing of the simulator, the recordings, the display or
//! the ports: time comes in with the samples, text comes in as strings. It builds for
//! `wasm32-unknown-unknown`, so the browser runs the same filter. See [`Ahrs::propagate`]
//! for the time update, [`Ahrs::correct`] for the measurement update and [`gain::design`]
//! for the off-line gain.

pub mod allan;
pub mod attitude;
pub mod config;
pub mod filter;
pub mod gain;
pub mod gains;
pub mod profile;
pub mod types;

pub use attitude::{Euler, wrap_deg, wrap_pi};
pub use config::{
    Config, CrossAxis, FilterOptions, GSensitivityModel, RateMapStates, SlowErrorStates,
    TemperatureModel,
};
pub use filter::Ahrs;
pub use gain::{GainError, NoiseModel, SteadyState};
pub use profile::GyroProfile;
pub use types::{
    AccelReading, BaselineFix, Correction, Counters, Estimate, FixKind, Formulation, GpsAttitude,
    GpsFix, Mode, Rejection, STANDARD_GRAVITY_MPS2,
};
