//! Simulated flights with truth: trajectories and sensor error models.
//!
//! [`Simulator::run`] emits, in time order, gyro and accelerometer samples, GPS attitude
//! epochs and the truth. Deterministic for a seed. See [`trajectory::Scenario`] for the
//! flights and [`sensors`] for the error models.

pub mod phase;
pub mod position;
pub mod rng;
pub mod sensors;
pub mod trajectory;

pub use glass_core::GyroProfile;
pub use sensors::{
    CarrierPhaseModel, DrawnErrors, GpsEpoch, GpsModel, GyroErrors, PhaseEpoch, gyro_params,
};
pub use trajectory::{RATE_TABLE_STEPS_DPS, Scenario};

use glass_core::attitude::Euler;
use nalgebra::Vector3;
use rng::Rng;

/// Everything that shapes one simulated run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// The flight.
    pub scenario: Scenario,
    /// Seed of every random number in the run.
    pub seed: u64,
    /// Gyro error profile.
    pub gyro: GyroProfile,
    /// Gyro (and accelerometer) sample rate, Hz.
    pub gyro_hz: f64,
    /// Truth message rate, Hz.
    pub truth_hz: f64,
    /// GPS attitude receiver.
    pub gps: GpsModel,
    /// Length of the run, s: the bench time of `static` (default 1800 s), a longer
    /// `flight` or `outage` (racetracks added); `None`: the scenario's own length.
    pub duration_secs: Option<f64>,
    /// Also simulate the accelerometer (`/imu/accel`).
    pub accel: bool,
    /// Initial heading, degrees; `None`: the scenario's own (a `static` bench faces east).
    pub heading_deg: Option<f64>,
    /// The simulated gyro's noise (white noise and random walk) against its profile's, as
    /// a factor on the densities: 5 makes a gyro five times noisier than the profile says
    /// (a filter told the profile is then wrong about it). 1: the profile's own.
    pub gyro_noise_factor: f64,
    /// A real MEMS gyro's errors beyond noise and bias (scale factor, cross-axis,
    /// g-sensitivity, range, vibration; `sim --realistic`); `None`: an ideal sensor apart
    /// from its noise and bias.
    pub gyro_errors: Option<sensors::GyroErrors>,
    /// The box warming up after switch-on (`sim --warm-up`): the gyro's temperature and a
    /// bias that follows it; `None`: a constant temperature, not recorded.
    pub warm_up: Option<WarmUp>,
    /// Where the flight starts (`sim --start-lat --start-lon --start-alt-m`).
    pub start: position::Start,
    /// The GPS receiver's position and velocity errors (`/gps/fix`).
    pub fix: position::FixModel,
}

/// A warm-up after switch-on: the temperature rises from `start_c` towards `end_c` with
/// time constant `tau_secs`, and each gyro axis' bias changes by its coefficient (drawn with
/// 1σ `bias_dps_per_c_sigma`) times the rise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarmUp {
    /// Temperature at switch-on, °C.
    pub start_c: f64,
    /// Temperature it settles at, °C.
    pub end_c: f64,
    /// Time constant, s.
    pub tau_secs: f64,
    /// 1σ of each axis' bias coefficient, °/s per °C.
    pub bias_dps_per_c_sigma: f64,
}

impl WarmUp {
    /// A box in a cockpit at 20 °C that settles at 45 °C with a 10-minute time constant;
    /// the BMI088's zero-rate offset change over temperature, ±0.015 °/s/K
    /// (BST-BMI088-DS001), taken as 1σ.
    #[must_use]
    pub fn bmi088() -> Self {
        Self {
            start_c: 20.0,
            end_c: 45.0,
            tau_secs: 600.0,
            bias_dps_per_c_sigma: 0.015,
        }
    }

    /// The temperature `t_secs` after switch-on, °C.
    #[must_use]
    pub fn temperature_at(&self, t_secs: f64) -> f64 {
        self.end_c - (self.end_c - self.start_c) * (-t_secs / self.tau_secs).exp()
    }
}

impl SimOptions {
    /// Defaults for a scenario: Horizon gyro at 20 Hz, 2 Hz GPS, truth at 10 Hz.
    #[must_use]
    pub fn new(scenario: Scenario, seed: u64) -> Self {
        Self {
            scenario,
            seed,
            gyro: GyroProfile::Horizon,
            gyro_hz: 20.0,
            truth_hz: 10.0,
            gps: GpsModel::default(),
            duration_secs: None,
            accel: true,
            heading_deg: None,
            gyro_noise_factor: 1.0,
            gyro_errors: None,
            warm_up: None,
            start: position::Start::palo_alto(),
            fix: position::FixModel::single_frequency(),
        }
    }
}

/// What the simulated sensors and the truth say at one instant.
#[derive(Clone, Debug, PartialEq)]
pub enum SimEvent {
    /// Gyro sample: mean body rate `[p, q, r]` over the preceding interval, rad/s.
    Gyro(Vector3<f64>),
    /// Accelerometer specific force in body axes, m/s².
    Accel(Vector3<f64>),
    /// A GPS attitude epoch.
    Gps(GpsEpoch),
    /// The gyro's temperature, °C (with [`SimOptions::warm_up`], once a second).
    Temperature(f64),
    /// The GPS receiver's position and velocity.
    Fix(glass_core::GpsFix),
    /// True attitude and true gyro biases (rad/s).
    Truth {
        /// True attitude.
        attitude: Euler,
        /// True gyro bias `[p, q, r]`, rad/s.
        bias_rad_per_sec: Vector3<f64>,
    },
}

/// Runs one simulation.
#[derive(Clone, Debug)]
pub struct Simulator {
    opts: SimOptions,
}

/// Why a simulation cannot run.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SimError {
    /// The duration does not fit the scenario.
    #[error("{0}")]
    Duration(String),
    /// A rate is not a positive finite number.
    #[error("{0} must be a positive number of Hz")]
    BadRate(&'static str),
    /// The GPS rate does not divide the gyro rate.
    #[error("the gyro rate ({gyro_hz} Hz) must be a whole multiple of the {what} rate ({hz} Hz)")]
    NotMultiple {
        /// Gyro rate.
        gyro_hz: f64,
        /// The other stream.
        what: &'static str,
        /// Its rate.
        hz: f64,
    },
    /// The gyro noise factor is not a positive number.
    #[error("the gyro noise factor must be a positive number, not {0}")]
    BadNoiseFactor(f64),
    /// The GPS delay is negative, not finite or over a second.
    #[error("the GPS delay must be from 0 to 1000 ms, not {0} ms")]
    BadDelay(f64),
    /// The start position is off the map.
    #[error("{0}")]
    BadStart(String),
}

impl Simulator {
    /// Checks the options.
    ///
    /// # Errors
    /// [`SimError`] for rates that do not fit together.
    pub fn new(opts: SimOptions) -> Result<Self, SimError> {
        for (hz, name) in [
            (opts.gyro_hz, "the gyro rate"),
            (opts.gps.rate_hz, "the GPS rate"),
            (opts.truth_hz, "the truth rate"),
        ] {
            if !(hz.is_finite() && hz > 0.0) {
                return Err(SimError::BadRate(name));
            }
        }
        if !(opts.gyro_noise_factor.is_finite() && opts.gyro_noise_factor > 0.0) {
            return Err(SimError::BadNoiseFactor(opts.gyro_noise_factor));
        }
        if !(0.0..=1.0).contains(&opts.gps.delay_secs) {
            return Err(SimError::BadDelay(opts.gps.delay_secs * 1e3));
        }
        if let Some(why) = opts.start.problem() {
            return Err(SimError::BadStart(why));
        }
        if !(opts.fix.rate_hz.is_finite() && opts.fix.rate_hz > 0.0) {
            return Err(SimError::BadRate("the GPS fix rate"));
        }
        for (hz, what) in [(opts.gps.rate_hz, "GPS"), (opts.truth_hz, "truth")] {
            let ratio = opts.gyro_hz / hz;
            if (ratio - ratio.round()).abs() > 1e-9 || ratio < 1.0 {
                return Err(SimError::NotMultiple {
                    gyro_hz: opts.gyro_hz,
                    what,
                    hz,
                });
            }
        }
        if opts.heading_deg.is_some_and(|h| !h.is_finite()) {
            return Err(SimError::Duration(
                "the initial heading must be a finite number of degrees".to_string(),
            ));
        }
        opts.scenario
            .segments(opts.duration_secs)
            .map_err(SimError::Duration)?;
        Ok(Self { opts })
    }

    fn segments(&self) -> Vec<trajectory::Segment> {
        // Checked in `new`.
        self.opts
            .scenario
            .segments(self.opts.duration_secs)
            .unwrap_or_default()
    }

    /// Total simulated time, s.
    #[must_use]
    pub fn duration_secs(&self) -> f64 {
        self.segments().iter().map(|s| s.secs).sum()
    }

    /// The gyro errors [`Simulator::run`] draws for this run's [`SimOptions::gyro_errors`]
    /// (the truth a filter estimating them is judged against); `None` without.
    #[must_use]
    pub fn drawn_gyro_errors(&self) -> Option<DrawnErrors> {
        self.first_streams().2.errors().copied()
    }

    /// The root stream after the trajectory's, the gyro's and the gyro errors' forks, the
    /// trajectory's stream, and the gyro.
    fn first_streams(&self) -> (Rng, Rng, sensors::Gyro) {
        let o = self.opts;
        let mut root = Rng::new(o.seed);
        let pilot = root.fork(1);
        let mut gyro = sensors::Gyro::with_noise_factor(o.gyro, o.gyro_noise_factor, root.fork(2));
        if let Some(e) = &o.gyro_errors {
            gyro = gyro.with_errors(e, root.fork(5));
        }
        (root, pilot, gyro)
    }

    /// Each axis' bias coefficient against temperature this run's [`SimOptions::warm_up`]
    /// draws, rad/s per °C (the truth `tune --warm-up` is judged against); `None` without.
    #[must_use]
    pub fn warm_up_coefficients(&self) -> Option<Vector3<f64>> {
        let w = self.opts.warm_up?;
        let (mut root, _, _) = self.first_streams();
        // After the GPS's and the accelerometer's streams, so they stay as without it.
        let _ = root.fork(3);
        let _ = root.fork(4);
        let mut rng = root.fork(6);
        let sigma = w.bias_dps_per_c_sigma.to_radians();
        Some(Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * sigma)
    }

    /// Emits every event in time order, each with its time in ns. At one instant the gyro
    /// sample comes first, so a filter has propagated to the fix's time when it arrives.
    pub fn run(&self, mut emit: impl FnMut(u64, SimEvent)) {
        let o = self.opts;
        let (mut root, pilot_rng, mut gyro) = self.first_streams();
        let mut pilot = trajectory::Pilot::new(
            self.segments(),
            o.heading_deg
                .unwrap_or_else(|| o.scenario.initial_heading_deg()),
            o.scenario.turbulence_dps(),
            pilot_rng,
        );
        let mut gps = sensors::Gps::new(o.gps, root.fork(3));
        let mut accel_rng = root.fork(4);
        let thermal = self.warm_up_coefficients().zip(o.warm_up);
        let mut receiver = position::Receiver::new(o.start, o.fix, root.fork(7));
        let fix_every = (o.gyro_hz / o.fix.rate_hz).round().max(1.0) as u64;

        let period_ns = (1e9 / o.gyro_hz).round() as u64;
        let dt_secs = period_ns as f64 * 1e-9;
        let substeps = (dt_secs / 0.005).ceil().max(1.0) as usize;
        let h_secs = dt_secs / substeps as f64;
        let gps_every = (o.gyro_hz / o.gps.rate_hz).round() as u64;
        let truth_every = (o.gyro_hz / o.truth_hz).round() as u64;
        let ticks = (pilot.duration_secs() / dt_secs).floor() as u64;
        let outage = o.scenario.gps_outage_secs();
        // Fixes on their way to the host (`GpsModel::delay_secs`): arrival time, epoch. Each
        // is given out before the first gyro sample at or after its arrival, the last thing
        // of the tick before: with no delay, where it always came.
        let delay_ns = (o.gps.delay_secs * 1e9).round() as u64;
        let mut in_flight = std::collections::VecDeque::new();

        for k in 1..=ticks {
            let before = pilot.state().attitude;
            for _ in 0..substeps {
                pilot.step(h_secs);
            }
            let state = *pilot.state();
            let t_ns = k * period_ns;
            let t_secs = t_ns as f64 * 1e-9;
            let mean_rate = (before.inverse() * state.attitude).scaled_axis() / dt_secs;
            while in_flight.front().is_some_and(|(due, _)| *due <= t_ns) {
                if let Some((due, epoch)) = in_flight.pop_front() {
                    emit(due, SimEvent::Gps(epoch));
                }
            }
            let truth = Euler::from_quaternion(&state.attitude);
            let velocity_ned = state.attitude * Vector3::new(state.speed_mps, 0.0, 0.0);
            receiver.fly(&velocity_ned, dt_secs);
            let f = sensors::specific_force(
                &truth,
                &state.rate_rad_per_sec,
                state.speed_mps,
                state.accel_mps2,
            );
            // The warm-up's bias (its part since switch-on), and its temperature once a
            // second, before the sample.
            let thermal_bias = thermal.map_or_else(Vector3::zeros, |(coef, w)| {
                let second = t_ns / 1_000_000_000;
                if k == 1 || second != (t_ns - period_ns) / 1_000_000_000 {
                    emit(t_ns, SimEvent::Temperature(w.temperature_at(t_secs)));
                }
                coef * (w.temperature_at(t_secs) - w.start_c)
            });
            emit(
                t_ns,
                SimEvent::Gyro(gyro.sample_at(&mean_rate, dt_secs, t_secs, &f) + thermal_bias),
            );
            let noise = Vector3::new(
                accel_rng.gaussian(),
                accel_rng.gaussian(),
                accel_rng.gaussian(),
            ) * sensors::ACCEL_NOISE_MPS2;
            if o.accel {
                emit(t_ns, SimEvent::Accel(f + noise));
            }
            if k % truth_every == 0 {
                emit(
                    t_ns,
                    SimEvent::Truth {
                        attitude: truth,
                        bias_rad_per_sec: gyro.bias() + thermal_bias,
                    },
                );
            }
            let in_outage = outage.is_some_and(|(a, b)| t_secs >= a && t_secs < b);
            if k % fix_every == 0 {
                let fix = receiver.fix(&velocity_ned, fix_every as f64 * dt_secs, in_outage);
                emit(t_ns, SimEvent::Fix(fix));
            }
            if k % gps_every == 0 {
                let epoch = gps.epoch(t_secs, &truth, 1.0 / o.gps.rate_hz);
                if let (Some(epoch), false) = (epoch, in_outage) {
                    in_flight.push_back((t_ns + delay_ns, epoch));
                }
            }
        }
        // What arrived by the end (with no delay, the last tick's fix).
        let end_ns = ticks * period_ns;
        for (due, epoch) in in_flight {
            if due <= end_ns {
                emit(due, SimEvent::Gps(epoch));
            }
        }
    }
}
