//! The `glass-ahrs` command line: argument structs and thin commands over the library's
//! passes ([`crate::pass`], [`crate::eval`], [`crate::simulate`], [`crate::replay`]).
//!
//! `main.rs` only parses and reports errors. See [`run`].

pub mod allan;
pub mod characterize;
pub mod gnss;
pub mod live;
pub mod tune;

use crate::eval;
use crate::pass::{self, PassEvent};
use crate::replay;
use crate::serve::{Server, StateSource, parse_addr, replay_source};
use crate::simulate::write_simulation;
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use glass_core::gains::Gains;
use glass_core::{FilterOptions, GyroProfile, Mode};
use glass_format::Messages;
use glass_sim::{CarrierPhaseModel, GpsModel, Scenario, SimOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// GPS/inertial attitude and heading reference system.
#[derive(Debug, Parser)]
#[command(name = "glass-ahrs", version, about)]
pub struct Cli {
    /// What to do; with none, the bundled demo flight is replayed in the cockpit window.
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub window: WindowArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a flight with truth and write it as a recording.
    Sim(SimArgs),
    /// Run the fusion core over a recording as fast as it can.
    Fuse(FuseArgs),
    /// Error of `/ahrs/attitude` against `/truth/attitude`.
    Eval(EvalArgs),
    /// The cockpit display, driven by a recording in real time (or a text readout).
    Replay(ReplayArgs),
    /// Render one display frame headless to a PNG: at a given attitude, or of a recording
    /// at a given time.
    Render(RenderArgs),
    /// The cockpit display (or, `--headless`, fusion and recording) driven by serial sensors.
    Live(live::LiveArgs),
    /// Allan deviation of a recording at rest: noise terms, chart, table, `--json`.
    Allan(allan::AllanArgs),
    /// A gains file from an `allan --json` result and the GPS attitude noise.
    Tune(tune::TuneArgs),
    /// Lab characterization beyond Allan, over a bench test's recording, with a chart:
    /// `thermal`, `rate-table`, `tumble`.
    Characterize(characterize::CharacterizeArgs),
    /// Carrier-phase GPS attitude tools.
    Gnss(gnss::GnssArgs),
    /// On level ground at rest: measure the antenna array's offset and save it to the
    /// aircraft file.
    Level(live::LevelArgs),
    /// How late the GPS attitudes of a recording reach the box, from its gyro: the value
    /// for `--gps-delay-ms`.
    Delay(DelayArgs),
}

/// `delay` arguments.
#[derive(Debug, Args)]
pub struct DelayArgs {
    /// A recording with `/imu/gyro` and `/gps/attitude`, taken while the aircraft turns.
    pub input: PathBuf,
}

/// A flag to show in a rendered frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RenderFlag {
    /// Biases still converging.
    Aligning,
    /// Coasting without GPS attitude (with `--coast` and `--sigma`).
    GpsLost,
    /// Heading alone aided by GPS, pitch and roll coasting (with `--coast` and `--sigma`).
    GpsPartial,
    /// Attitude failed: the red cross.
    Fail,
}

/// `render` arguments.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A recording to take the frame from (with `--at`); else the attitude options are used.
    pub input: Option<PathBuf>,
    /// Seconds from the recording's first message.
    #[arg(long, value_parser = finite_f64)]
    pub at: Option<f64>,
    /// Heading, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = finite_f32)]
    pub yaw: f32,
    /// Pitch, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = finite_f32)]
    pub pitch: f32,
    /// Roll, degrees (positive right wing down).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = finite_f32)]
    pub roll: f32,
    /// A flag to show.
    #[arg(long, value_enum)]
    pub flag: Option<RenderFlag>,
    /// Seconds coasting, for `--flag gps-lost`.
    #[arg(long, default_value_t = 83.0, value_parser = finite_f64)]
    pub coast: f64,
    /// Predicted 1σ, degrees, for `--flag gps-lost`.
    #[arg(long, default_value_t = 2.4, value_parser = finite_f32)]
    pub sigma: f32,
    /// Slip/skid (lateral specific force over g); none: the indicator is not shown.
    #[arg(long, allow_hyphen_values = true, value_parser = finite_f32)]
    pub slip: Option<f32>,
    /// Load factor for the G readout, g; none: `G ---`.
    #[arg(long, allow_hyphen_values = true, value_parser = finite_f32)]
    pub load_g: Option<f32>,
    /// Night palette.
    #[arg(long)]
    pub night: bool,
    /// The whole replay window (controls and status line) as `replay --paused --start AT`
    /// shows it, not the cockpit screen alone; needs a recording.
    #[arg(long)]
    pub window: bool,
    /// An aircraft file (as `replay --aircraft`'s) to turn a recording of the units' own
    /// axes into the aircraft's before it is fused; the box's own recordings are refused
    /// with it.
    #[arg(long, value_name = "FILE")]
    pub aircraft: Option<PathBuf>,
    /// Frame size in pixels, `WIDTHxHEIGHT`.
    #[arg(long, default_value = "800x480")]
    pub size: String,
    /// Output PNG.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// `sim` arguments.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The flight.
    #[arg(long, value_enum)]
    pub scenario: Scenario,
    /// Seed of every random number.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output recording.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Gyro error profile (`horizon`, `fog`, `mems`).
    #[arg(long, value_parser = parse_profile, default_value = "horizon")]
    pub gyro: GyroProfile,
    /// Gyro and accelerometer rate, Hz.
    #[arg(long, default_value_t = 20.0, value_parser = finite_f64)]
    pub gyro_hz: f64,
    /// GPS attitude rate, Hz (must divide the gyro rate).
    #[arg(long, default_value_t = 2.0, value_parser = finite_f64)]
    pub gps_hz: f64,
    /// Length of the run, s: the bench time of `static` (default 1800 s), or a longer
    /// `flight`/`outage` (racetrack patterns are added after the level-off).
    #[arg(long, value_parser = finite_f64)]
    pub duration: Option<f64>,
    /// Leave the accelerometer out.
    #[arg(long)]
    pub no_accel: bool,
    /// Probability that a GPS epoch is missing.
    #[arg(long, default_value_t = 0.0, value_parser = finite_f64)]
    pub gps_dropout: f64,
    /// How long after the instant it describes each GPS attitude reaches the host, ms (a
    /// receiver's latency; the recording stamps fixes with their arrival).
    #[arg(long, default_value_t = 0.0, value_parser = finite_f64)]
    pub gps_delay_ms: f64,
    /// A real MEMS gyro's errors too (after the BMI088's datasheet): scale factor and
    /// cross-axis 1 % (1σ), g-sensitivity 0.1 °/s/g, range ±2000 °/s, and 1 °/s of engine
    /// vibration at 80 Hz.
    #[arg(long)]
    pub realistic: bool,
    /// Only `--realistic`'s scale-factor errors, with this 1σ, %: each axis' scale factor
    /// off by a draw of it (the same draws as `--realistic`'s at 1), nothing else.
    #[arg(long, value_name = "PCT", value_parser = finite_f64, conflicts_with = "realistic")]
    pub scale_error_pct: Option<f64>,
    /// The gyro triad turned against the body frame the GPS attitude describes, by this
    /// rotation vector, ° about x, y and z (`2,-1,1.5`; each within ±10): a box bolted to
    /// its tray not square to the antennas. With `--realistic` or `--scale-error-pct`, or
    /// alone (no other error).
    #[arg(long, value_name = "X,Y,Z", value_delimiter = ',', value_parser = finite_f64)]
    pub gyro_mounting_deg: Option<Vec<f64>>,
    /// Each gyro axis' scale factor other for a turn one way than the other: `1 + a` one
    /// way and `1 − a` the other, `a` a draw of this 1σ, % (it reads `+ a·|ω|`), which no
    /// rate-map state learns. With `--realistic` or `--scale-error-pct`, or alone. 0 to 10.
    #[arg(long, value_name = "PCT", value_parser = finite_f64)]
    pub gyro_asymmetry_pct: Option<f64>,
    /// The box warms up after switch-on: the gyro's temperature rises from 20 °C towards
    /// 45 °C (10-minute time constant) and its bias follows at a coefficient drawn per axis
    /// (1σ 0.015 °/s/°C, the BMI088's); the temperature goes on `/imu/temperature` once a
    /// second.
    #[arg(long)]
    pub warm_up: bool,
    /// Probability that a GPS epoch is flagged `valid: false`.
    #[arg(long, default_value_t = 0.0, value_parser = finite_f64)]
    pub gps_invalid: f64,
    /// Probability that a GPS epoch carries an undetected wrong integer fix (5–10°).
    #[arg(long, default_value_t = 0.0, value_parser = finite_f64)]
    pub gps_wrong_fix: f64,
    /// Time-correlated GPS attitude error 1σ, degrees (first-order Gauss–Markov).
    #[arg(long, default_value_t = 0.0, value_parser = finite_f64)]
    pub gps_correlated_deg: f64,
    /// Correlation time of that error, s.
    #[arg(long, default_value_t = 60.0, value_parser = finite_f64)]
    pub gps_correlated_tau: f64,
    /// Where `/gps/attitude` comes from: the truth plus the `--gps-*` noise, or simulated
    /// carrier phases (`/gnss/phase`, with the phase pattern and line-bias drift of
    /// `--installation`) through the integer search and the known-line-bias solver.
    #[arg(long, value_enum, default_value = "noise")]
    pub gps: GpsSource,
    /// Seed of the antenna installation (phase pattern, line bias): recordings with the same
    /// installation share them, so one calibrates the others.
    #[arg(long, default_value_t = 1)]
    pub installation: u64,
    /// GPS time at the start of the run, s (where the satellites are).
    #[arg(long, default_value_t = 30_000.0, value_parser = finite_f64)]
    pub gnss_time: f64,
    /// Initial heading, degrees (default: the scenario's; a `static` bench faces east).
    #[arg(long, value_parser = finite_f64)]
    pub heading_deg: Option<f64>,
    /// Latitude of the start, ° north (default Palo Alto airport, KPAO, 37.4611°): the
    /// flight's `/gps/fix` positions start there.
    #[arg(long, value_parser = finite_f64, allow_negative_numbers = true)]
    pub start_lat: Option<f64>,
    /// Longitude of the start, ° east (default −122.1150°, KPAO).
    #[arg(long, value_parser = finite_f64, allow_negative_numbers = true)]
    pub start_lon: Option<f64>,
    /// Altitude of the start above mean sea level, m (default 2 m, KPAO).
    #[arg(long, value_parser = finite_f64, allow_negative_numbers = true)]
    pub start_alt_m: Option<f64>,
}

/// Where a simulated GPS attitude comes from (`sim --gps`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GpsSource {
    /// The true attitude plus white (and optionally correlated) noise.
    Noise,
    /// The carrier-phase chain: phases, integers, attitude and its covariance.
    CarrierPhase,
}

/// Filter choices shared by `fuse`, `replay` and `live`; `Default` is the product's
/// filter with the recording's own gyro profile.
#[derive(Debug, Args, Clone, Default)]
#[allow(
    clippy::struct_excessive_bools,
    reason = "independent switches of the command line, not a state machine"
)]
pub struct FilterArgs {
    /// Gyro error model (`horizon`, `fog`, `mems`); default: the one named in the recording, else
    /// `horizon`.
    #[arg(long, value_parser = parse_profile)]
    pub profile: Option<GyroProfile>,
    /// The paper's exact filter (Euler state, constant gain, no gating).
    #[arg(long)]
    pub paper: bool,
    /// Switch the chi-square innovation gate off.
    #[arg(long)]
    pub no_gating: bool,
    /// Constant gain only (no time-varying start-up gain).
    #[arg(long)]
    pub constant_gain: bool,
    /// A gains file (`glass-ahrs tune`): the filter is designed from its noise model
    /// instead of the profile's, and corrects the gyro's bias against temperature by its
    /// `[temperature]` fit and against specific force by its `[g_sensitivity]`, if it has
    /// them.
    #[arg(long, value_name = "FILE.toml")]
    pub gains: Option<PathBuf>,
    /// The gyro's measuring range, °/s (its datasheet's full scale, e.g. 2000 for an
    /// ICM-42688-P at its widest): a sample within 0.5 % of it on any axis is taken as
    /// saturated, and the attitude as unknown (ATT FAIL) until the next full GPS attitude.
    /// Default: unknown, nothing is taken as saturated.
    #[arg(long, value_name = "DPS", value_parser = positive_f64)]
    pub gyro_range_dps: Option<f64>,
    /// How long after the instant it describes a GPS attitude reaches the box, ms (the
    /// receiver's latency; `glass-ahrs delay FILE` measures it): each fix is weighed
    /// against the attitude of that earlier instant. −100 to 400: negative when the gyro
    /// is the later one (its digital filter's group delay).
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 0.0,
        value_parser = finite_f64,
        allow_negative_numbers = true
    )]
    pub gps_delay_ms: f64,
    /// The gyro's own latency, ms (its digital low-pass filter's group delay, from its
    /// datasheet): the attitude shown is carried forward by it with the latest rate, so
    /// it is the attitude of now, not of that much earlier. 0 to 100. `delay` cannot
    /// measure it (it measures the GPS's latency less the gyro's), but a negative
    /// `--gps-delay-ms` says the gyro lags by at least that much, and is taken as its lag
    /// when it is the larger.
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 0.0,
        value_parser = finite_f64,
        allow_negative_numbers = true
    )]
    pub gyro_lag_ms: f64,
    /// Estimate the GPS attitude's delay while running (as `delay` does over a recording,
    /// from the fixes' rotations against the gyro's) and weigh the fixes with it once it
    /// is known to 10 ms; `--gps-delay-ms` is the value until then, each fix carrying the
    /// delay's uncertainty times the rate. On by default with the `mems` profile;
    /// `--estimate-delay=false` switches it off.
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
    pub estimate_delay: Option<bool>,
    /// Adapt the gyro's noise to what its own samples say of it (their white noise) and
    /// what the fixes say (the innovations' statistics over about 20 fixes), instead of
    /// trusting the profile's numbers: for a gyro whose noise, at rest or in motion, the
    /// profile does not know. The factor shows on `/ahrs/attitude`
    /// (`noise_scale`) and in the display's status line. On by default with the `mems`
    /// profile; `--adaptive-noise=false` switches it off.
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
    pub adaptive_noise: Option<bool>,
    /// Adapting the noise, also widen the covariance on the fixes' evidence: a fix beyond
    /// the gate, the second or more in a row while the box turns, widens the covariance by
    /// what its innovation asks for, up to 5 % of the angle turned since the latest fix
    /// fused, and is fused if it then passes the gate (a gyro error the model did not
    /// allow, corrected instead of left to grow until a reset); not when the run's first
    /// fix jumped past what the turn explains (a wrong fix). On by default;
    /// `--widen-on-evidence=false` switches it off.
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
    pub widen_on_evidence: Option<bool>,
    /// Adapting the noise, also adapt the motion noise's share of each axis to that
    /// axis' own innovations (an IMU turned on its mount leaks one axis' turn into
    /// another: that axis alone then grows faster), within 1/8–8× the model's; the
    /// summary says the factors. On by default (it acts only with a motion noise, so with
    /// the `mems` profile); `--adaptive-motion-axes=false` switches it off.
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
    pub adaptive_motion_axes: Option<bool>,
    /// Adapting the noise, also adapt the motion noise's level apart from the gyro's white
    /// noise and random walk: fixes taken after a turn that fills at least a quarter of
    /// the innovation's variance judge the motion noise alone, the others the gyro's noise
    /// (so turning cannot make the filter too sure of itself at rest); the summary says the
    /// level. Off by default; it acts with a motion noise (the `mems` profile) and without
    /// rate-map or slow-error states.
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
    pub motion_level_apart: Option<bool>,
    /// Estimate each gyro axis' scale-factor error (three more filter states, learnt while
    /// the aircraft turns: aerobatics, a hand-held box), 1σ 1 % at the start. The
    /// estimates show on `/ahrs/attitude` (`gyro_scale_error`). Not with `--paper`.
    #[arg(long)]
    pub scale_states: bool,
    /// `--scale-states` and the six cross-axis couplings of the gyro triad too
    /// (`gyro_cross_axis`): nine states.
    #[arg(long, conflicts_with = "mounting_states")]
    pub misalignment_states: bool,
    /// `--scale-states` and three mounting angles too: a small rotation of the gyro triad
    /// from the GPS attitude's body frame (1σ 1° at the start), the couplings' skew part
    /// (`gyro_cross_axis`): six states. `fuse` prints what they learnt.
    #[arg(long)]
    pub mounting_states: bool,
    /// `--scale-states` (or `--misalignment-states`) and the gyro's g-sensitivity too: its
    /// bias per g of specific force, nine more states (1σ 0.1 °/s/g at the start), learnt
    /// in flight from the accelerometer (`/imu/accel`) while the specific force changes
    /// (pull-ups, turns): for a gyro nobody has tumbled (`characterize tumble`). `fuse`
    /// prints what they learnt. Not with `--paper`.
    #[arg(long)]
    pub g_sensitivity_states: bool,
    /// The gyro's error in motion the filter does not estimate, 1σ in % of the rotation
    /// (scale factor and cross-axis coupling: a datasheet's sensitivity tolerance): the
    /// attitude's 1σ grows by this share of each turn. 0 to 20.
    #[arg(long, value_name = "PCT", value_parser = finite_f64)]
    pub motion_noise: Option<f64>,
    /// The scale-factor part of the motion noise apart, 1σ in % of the rotation about each
    /// axis that shows on that axis (a datasheet's sensitivity tolerance, or a scale error
    /// measured against a reference); `--motion-noise` (or the profile's) is then the
    /// cross-axis part alone. With rate-map states (`--scale-states`, `--mounting-states`,
    /// `--misalignment-states`), what they cannot learn of the scale: one that differs
    /// between a turn one way and the other, or with the rate. Not with `--paper`. 0 to
    /// 20.
    #[arg(long, value_name = "PCT", value_parser = finite_f64)]
    pub motion_noise_own_axis: Option<f64>,
    /// The GPS attitude's slow error, 1σ in degrees per axis (an uncalibrated antenna
    /// pattern, multipath, a line bias that drifts: errors that last minutes): three more
    /// filter states estimate it with the attitude, so the reported 1σ keeps it instead of
    /// averaging it down as if each fix's error were new. Not with `--paper`. 0 to 10.
    #[arg(long, value_name = "DEG", value_parser = finite_f64)]
    pub gps_slow_error_deg: Option<f64>,
    /// The slow error's correlation time, s (with `--gps-slow-error-deg`).
    #[arg(long, value_name = "SECS", default_value_t = 60.0, value_parser = finite_f64)]
    pub gps_slow_error_tau: f64,
}

impl FilterArgs {
    /// `--gps-delay-ms` in seconds.
    ///
    /// # Errors
    /// A sentence naming the option when it is outside −100 to 400 ms (a fix older than
    /// the filter's 400 ms limit is never fused; a gyro more than 100 ms late is no gyro
    /// for an attitude display).
    pub fn gps_delay_secs(&self) -> Result<f64> {
        if !(-100.0..=400.0).contains(&self.gps_delay_ms) {
            bail!(
                "--gps-delay-ms must be from -100 to 400, not {}",
                self.gps_delay_ms
            );
        }
        Ok(self.gps_delay_ms * 1e-3)
    }

    /// `--gyro-lag-ms` in seconds.
    ///
    /// # Errors
    /// A sentence naming the option when it is outside 0 to 100 ms.
    pub fn gyro_lag_secs(&self) -> Result<f64> {
        if !(0.0..=100.0).contains(&self.gyro_lag_ms) {
            bail!(
                "--gyro-lag-ms must be from 0 to 100, not {}",
                self.gyro_lag_ms
            );
        }
        Ok(self.gyro_lag_ms * 1e-3)
    }

    /// The filter options, with `--gains` loaded.
    ///
    /// # Errors
    /// The gains file's error, naming it.
    pub fn options(&self) -> Result<FilterOptions> {
        let gains = self.gains.as_deref().map(load_gains).transpose()?;
        let noise = gains.as_ref().map(|g| g.noise.to_model());
        let temperature = gains
            .as_ref()
            .and_then(|g| g.temperature.as_ref())
            .map(glass_core::gains::TemperatureSection::to_model);
        let g_sensitivity = gains
            .as_ref()
            .and_then(|g| g.g_sensitivity.as_ref())
            .map(glass_core::gains::GSensitivitySection::to_model);
        let rate_map_states = (self.scale_states
            || self.misalignment_states
            || self.mounting_states
            || self.g_sensitivity_states)
            .then(|| {
                let cross_axis = if self.misalignment_states {
                    glass_core::CrossAxis::Full
                } else if self.mounting_states {
                    glass_core::CrossAxis::Mounting
                } else {
                    glass_core::CrossAxis::None
                };
                let states = glass_core::RateMapStates::mems(cross_axis);
                if self.g_sensitivity_states {
                    states.with_mems_g_sensitivity()
                } else {
                    states
                }
            });
        if let Some(pct) = self.motion_noise
            && !(0.0..=20.0).contains(&pct)
        {
            bail!("--motion-noise must be from 0 to 20 %, not {pct}");
        }
        if let Some(pct) = self.motion_noise_own_axis {
            if !(0.0..=20.0).contains(&pct) {
                bail!("--motion-noise-own-axis must be from 0 to 20 %, not {pct}");
            }
            if self.paper {
                bail!(
                    "--motion-noise-own-axis needs the quaternion filter: the paper's (--paper) has no motion noise"
                );
            }
        }
        if rate_map_states.is_some() && self.paper {
            bail!(
                "--scale-states, --misalignment-states, --mounting-states and --g-sensitivity-states need the quaternion filter: the paper's (--paper) has no such states"
            );
        }
        let gps_slow_error = self.gps_slow_error()?;
        if gps_slow_error.is_some() && self.paper {
            bail!(
                "--gps-slow-error-deg needs the quaternion filter: the paper's (--paper) has no such states"
            );
        }
        Ok(FilterOptions {
            profile: self.profile,
            paper: self.paper,
            no_gating: self.no_gating,
            constant_gain: self.constant_gain,
            noise,
            gyro_range_rad_per_sec: self.gyro_range_dps.map(f64::to_radians),
            gps_delay_secs: self.gps_delay_secs()?,
            gyro_lag_secs: self.gyro_lag_secs()?,
            estimate_delay: self.estimate_delay,
            adaptive_noise: self.adaptive_noise,
            widen_on_evidence: self.widen_on_evidence,
            adaptive_motion_axes: self.adaptive_motion_axes,
            motion_level_apart: self.motion_level_apart,
            rate_map_states,
            motion_noise: self.motion_noise.map(|pct| pct / 100.0),
            motion_noise_own_axis: self.motion_noise_own_axis.map(|pct| pct / 100.0),
            temperature,
            g_sensitivity,
            gps_slow_error,
        })
    }

    /// `--gps-slow-error-deg` and `--gps-slow-error-tau` as the filter's states.
    ///
    /// # Errors
    /// A sentence naming the option when its value is out of range.
    fn gps_slow_error(&self) -> Result<Option<glass_core::SlowErrorStates>> {
        let Some(deg) = self.gps_slow_error_deg else {
            return Ok(None);
        };
        if !(deg > 0.0 && deg <= 10.0) {
            bail!("--gps-slow-error-deg must be above 0 and at most 10, not {deg}");
        }
        let tau = self.gps_slow_error_tau;
        if !(1.0..=86_400.0).contains(&tau) {
            bail!("--gps-slow-error-tau must be from 1 to 86400 s, not {tau}");
        }
        Ok(Some(glass_core::SlowErrorStates {
            sigma_rad: [deg.to_radians(); 3],
            tau_secs: tau,
        }))
    }
}

/// Reads a gains file.
///
/// # Errors
/// A sentence naming the file.
pub fn load_gains(path: &Path) -> Result<Gains> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    Ok(Gains::parse(&text, &path.display().to_string())?)
}

/// Parses a `--profile`/`--gyro` name.
fn parse_profile(name: &str) -> Result<GyroProfile, String> {
    GyroProfile::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = GyroProfile::ALL.iter().map(|p| p.name()).collect();
        format!(
            "unknown gyro profile `{name}`; the profiles are {}",
            names.join(", ")
        )
    })
}

/// `fuse` arguments.
#[derive(Debug, Args)]
pub struct FuseArgs {
    /// Input recording.
    pub input: PathBuf,
    /// Output recording: every input message plus `/ahrs/attitude`.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// An aircraft file (as `live --aircraft`'s) to turn the recording's gyro,
    /// accelerometer and GPS attitude into the aircraft's axes before the filter, as `live`
    /// does: for a recording of the units' own axes (another tool's log, a bench test),
    /// e.g. with the `[gyro] trim_deg` a `--mounting-states` run printed. The box's own
    /// recordings are in the aircraft's axes already and are refused with it.
    #[arg(long, value_name = "FILE")]
    pub aircraft: Option<PathBuf>,
    #[command(flatten)]
    pub filter: FilterArgs,
}

/// `eval` arguments.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A fused recording with truth.
    pub input: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Bias error that counts as converged, °/s.
    #[arg(long, default_value_t = eval::DEFAULT_BIAS_TOLERANCE_DPS, value_parser = finite_f64)]
    pub bias_tolerance_dps: f64,
}

/// `replay` arguments.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Recording to replay.
    pub input: PathBuf,
    /// No window: fuse as fast as possible and print a line every `--every` seconds.
    #[arg(long)]
    pub text: bool,
    /// Seconds of flight between printed lines (with `--text`).
    #[arg(long, default_value_t = 30.0, value_parser = finite_f64)]
    pub every: f64,
    #[command(flatten)]
    pub filter: FilterArgs,
    #[command(flatten)]
    pub window: WindowArgs,
    #[command(flatten)]
    pub serve: ServeArgs,
    /// No window: play in real time until Ctrl-C or `--quit-after` (for `--serve`).
    #[arg(long)]
    pub headless: bool,
    /// An aircraft file (as `fuse --aircraft`'s) to turn the recording's gyro,
    /// accelerometer and GPS attitude into the aircraft's axes before the filter and the
    /// display, for a recording of the units' own axes. The box's own recordings are in the
    /// aircraft's axes already and are refused with it.
    #[arg(long, value_name = "FILE")]
    pub aircraft: Option<PathBuf>,
}

/// The tablet page (`--serve`), shared by `replay` and `live`.
#[derive(Debug, Args, Clone, Default)]
pub struct ServeArgs {
    /// Serve the cockpit page and its state WebSocket at ADDR (default 0.0.0.0:8080;
    /// 127.0.0.1:0 picks a free port). The URL is printed on stdout.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "0.0.0.0:8080")]
    pub serve: Option<String>,
    /// States per second on the WebSocket (1 to 60).
    #[arg(long, default_value_t = 20.0, value_name = "HZ", value_parser = finite_f64)]
    pub serve_hz: f64,
    /// Send the attitude over GDL90 (UDP) to an EFB app at HOST:PORT (ForeFlight, Garmin
    /// Pilot and AvareX listen on port 4000); repeatable. Docs: docs/gdl90.md.
    #[arg(long, value_name = "HOST:PORT")]
    pub gdl90: Vec<String>,
    /// Also send GDL90 to the EFB apps that announce themselves by ForeFlight's discovery
    /// broadcast, heard at ADDR (default 0.0.0.0:63093): at most 16, on the box's own
    /// subnets only. Docs: docs/gdl90.md.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "0.0.0.0:63093")]
    pub gdl90_discover: Option<String>,
    /// Send NMEA `$RPYL` (Levil AHRS: roll, pitch, heading, slip, turn rate, G) over UDP
    /// to HOST:PORT at 10 Hz, for XCSoar-type apps; repeatable. Docs: docs/gdl90.md.
    #[arg(long, value_name = "HOST:PORT")]
    pub rpyl: Vec<String>,
    /// A discovered app silent for this long is forgotten, s (it broadcasts every 5 s).
    #[arg(long, value_name = "SECS", default_value_t = crate::serve::discover::FORGET_AFTER_SECS, value_parser = finite_f64)]
    pub gdl90_forget_after: f64,
}

/// Window options shared by `replay` and the default demo.
#[derive(Debug, Args, Clone, Default)]
pub struct WindowArgs {
    /// Start fullscreen (a cockpit tablet).
    #[arg(long)]
    pub fullscreen: bool,
    /// Start in the night palette.
    #[arg(long)]
    pub night: bool,
    /// Close the window after this many seconds (scripts, screenshots, CI).
    #[arg(long, value_parser = finite_f64)]
    pub quit_after: Option<f64>,
    /// Start this many seconds into the recording.
    #[arg(long, value_parser = finite_f64)]
    pub start: Option<f64>,
    /// Playback speed, × real time (1 to 16).
    #[arg(long, value_parser = finite_f64)]
    pub speed: Option<f64>,
    /// Start paused.
    #[arg(long)]
    pub paused: bool,
    /// Save the window's pixels to this PNG a few frames in, then close (with `--paused`,
    /// once the player holds still at `--start`).
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
}

/// Runs the parsed command line.
///
/// # Errors
/// One sentence naming the file, topic or value at fault.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Sim(a)) => sim(&a),
        Some(Command::Fuse(a)) => fuse(&a),
        Some(Command::Eval(a)) => {
            let report = eval::load(&a.input, a.bias_tolerance_dps, warn)?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", eval::report_text(&report));
            }
            Ok(())
        }
        Some(Command::Replay(a)) if a.text => {
            if a.serve.serve.is_some() || a.headless {
                bail!("replay --text prints a readout; --serve and --headless play in real time");
            }
            let aircraft = load_aircraft_file(a.aircraft.as_deref())?;
            replay_text(&a.input, a.every, &a.filter.options()?, aircraft.as_ref())
        }
        Some(Command::Replay(a)) => window(
            &a.input,
            &a.filter.options()?,
            aircraft_turn(a.aircraft.as_deref())?,
            &a.window,
            &a.serve,
            a.headless,
        ),
        Some(Command::Render(a)) => render(&a),
        Some(Command::Live(a)) => live::live(&a),
        Some(Command::Allan(a)) => allan::allan(&a),
        Some(Command::Tune(a)) => tune::tune(&a),
        Some(Command::Characterize(a)) => characterize::characterize(&a),
        Some(Command::Gnss(a)) => gnss::gnss(&a),
        Some(Command::Level(a)) => live::level(&a),
        Some(Command::Delay(a)) => delay(&a),
        None => {
            let demo = demo_recording();
            if !demo.exists() {
                bail!(
                    "the bundled demo flight {} is missing; make it with `glass-ahrs sim --scenario outage --seed 1 -o {}`",
                    demo.display(),
                    demo.display()
                );
            }
            window(
                &demo,
                &FilterOptions::default(),
                None,
                &cli.window,
                &ServeArgs::default(),
                false,
            )
        }
    }
}

/// Whether a window can be opened here (a display server is named).
pub(crate) fn have_display() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|x| !x.is_empty()))
}

/// Starts the page's server when `--serve` asks for it, printing its URL on stdout.
pub(crate) fn start_server(serve: &ServeArgs, source: StateSource) -> Result<Option<Server>> {
    start_server_with(serve, source, crate::serve::control::BoxAccess::Replay)
}

/// [`start_server`] with what the page may change; a live box's pairing code is printed on
/// stdout too, as `pairing code: 123456` on the line after the URL.
pub(crate) fn start_server_with(
    serve: &ServeArgs,
    source: StateSource,
    access: crate::serve::control::BoxAccess,
) -> Result<Option<Server>> {
    let Some(addr) = &serve.serve else {
        return Ok(None);
    };
    let code = access.pairing_code().map(str::to_owned);
    let server = Server::start_with(parse_addr(addr)?, serve.serve_hz, source, access)?;
    // For scripts; a closed stdout (the reader went away) is no reason to stop serving, and
    // the console line below says the same.
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{}", server.url());
    if let Some(code) = &code {
        let _ = writeln!(out, "pairing code: {code}");
    }
    let _ = out.flush();
    drop(out);
    eprintln!(
        "cockpit page: {} (state at {} Hz){}",
        server.url(),
        serve.serve_hz,
        code.as_ref()
            .map_or(String::new(), |c| format!(", pairing code {c}"))
    );
    Ok(Some(server))
}

/// Starts the GDL90 sender when `--gdl90` names targets or `--gdl90-discover` is given.
///
/// # Errors
/// A sentence naming a target or discovery address that is not one, or the socket's error.
pub(crate) fn start_gdl90(
    serve: &ServeArgs,
    source: StateSource,
) -> Result<Option<crate::serve::gdl90::Sender>> {
    use crate::serve::discover::Listener;
    if serve.gdl90.is_empty() && serve.gdl90_discover.is_none() && serve.rpyl.is_empty() {
        return Ok(None);
    }
    let resolve = |flag: &str, list: &[String]| -> Result<Vec<std::net::SocketAddr>> {
        list.iter()
            .map(|t| {
                std::net::ToSocketAddrs::to_socket_addrs(t)
                    .ok()
                    .and_then(|mut a| a.next())
                    .with_context(|| format!("{flag} {t}: not a HOST:PORT to send to"))
            })
            .collect()
    };
    let targets = resolve("--gdl90", &serve.gdl90)?;
    let rpyl = resolve("--rpyl", &serve.rpyl)?;
    let discovery = match &serve.gdl90_discover {
        None => None,
        Some(at) => {
            let f = serve.gdl90_forget_after;
            if !(f.is_finite() && f > 0.0 && f <= 3600.0) {
                bail!("--gdl90-forget-after {f}: give a number of seconds from 0 to 3600");
            }
            let addr: std::net::SocketAddr = at.parse().with_context(|| {
                format!("--gdl90-discover {at}: not an address to listen at (e.g. 0.0.0.0:63093)")
            })?;
            let l = Listener::start(addr, std::time::Duration::from_secs_f64(f))
                .with_context(|| format!("--gdl90-discover {addr}: cannot listen there"))?;
            Some(l)
        }
    };
    let heard_at = discovery.as_ref().map(|d| d.addr);
    let sender =
        crate::serve::gdl90::Sender::start(targets.clone(), discovery, rpyl.clone(), source)
            .context("--gdl90: cannot open a UDP socket")?;
    let mut names: Vec<String> = targets.iter().map(ToString::to_string).collect();
    if let Some(at) = heard_at {
        names.push(format!("the apps heard at {at} (discovery)"));
    }
    if !names.is_empty() {
        eprintln!("GDL90 to {}", names.join(", "));
    }
    if !rpyl.is_empty() {
        let names: Vec<String> = rpyl.iter().map(ToString::to_string).collect();
        eprintln!("$RPYL to {}", names.join(", "));
    }
    Ok(Some(sender))
}

/// Waits for Ctrl-C (or SIGTERM) or `--quit-after`; stops with the error `failed` gives
/// once a worker has failed.
fn run_headless(quit_after: Option<f64>, failed: impl Fn() -> Option<String>) -> Result<()> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let s2 = std::sync::Arc::clone(&stop);
    ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed)).context("cannot catch Ctrl-C")?;
    let started = std::time::Instant::now();
    while !stop.load(Ordering::Relaxed)
        && quit_after.is_none_or(|q| started.elapsed().as_secs_f64() < q)
    {
        if let Some(why) = failed() {
            bail!("{why}");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    Ok(())
}

fn window(
    input: &Path,
    options: &FilterOptions,
    turn: Option<glass_format::replay::Turn>,
    w: &WindowArgs,
    serve: &ServeArgs,
    headless: bool,
) -> Result<()> {
    use crate::replay::player::Player;
    use crate::window::app::{WindowOptions, run_window};
    if let Some(q) = w.quit_after
        && !(q.is_finite() && q >= 0.0)
    {
        bail!("--quit-after must be a number of seconds, not {q}");
    }
    // The window asks for repaints itself at 20 Hz; the player needs no callback here.
    let player = Player::start(
        input,
        |p| options.config(p),
        turn,
        &WindowOptions::initial_controls(w.paused, w.start, w.speed),
        || {},
    )?;
    let name = input.file_name().map_or_else(
        || input.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let source = replay_source(player.reader(), name.clone());
    let server = start_server(serve, std::sync::Arc::clone(&source))?;
    let gdl90 = start_gdl90(serve, source)?;
    let outputs = server.is_some() || gdl90.is_some();
    if headless || (outputs && !have_display()) {
        if !outputs {
            bail!(
                "replay --headless plays for --serve or --gdl90: give --serve ADDR, --gdl90 HOST:PORT, --gdl90-discover or --rpyl HOST:PORT"
            );
        }
        let reader = player.reader();
        return run_headless(w.quit_after, move || reader.get().failed);
    }
    if w.paused && w.screenshot.is_some() {
        // The screenshot shows the paused state, not whatever the first frame caught.
        let at = w.start.unwrap_or(0.0);
        if crate::window::app::settle(&player, at, std::time::Duration::from_secs(20)).is_none() {
            if let Some(why) = player.failed() {
                bail!("{why}");
            }
            bail!("{}: could not hold the replay at {at} s", input.display());
        }
    }
    let reader = player.reader();
    let shown = run_window(
        player,
        name,
        &WindowOptions {
            fullscreen: w.fullscreen,
            night: w.night,
            quit_after_secs: w.quit_after,
            screenshot: w.screenshot.clone(),
        },
    );
    // The window showed ATT FAIL and why; the command says it too, and fails.
    if let Some(why) = reader.get().failed {
        bail!("{why}");
    }
    Ok(shown?)
}

/// A number option's value: finite, or clap's error naming the option ("invalid value
/// 'nan' for '--pitch <PITCH>': not a finite number").
///
/// # Errors
/// A sentence for text that is not a finite number.
pub(crate) fn finite_f64(text: &str) -> std::result::Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err("not a finite number".to_owned()),
        Err(e) => Err(e.to_string()),
    }
}

/// [`finite_f64`] above zero.
///
/// # Errors
/// A sentence for text that is not a finite number above zero.
pub(crate) fn positive_f64(text: &str) -> std::result::Result<f64, String> {
    match finite_f64(text)? {
        x if x > 0.0 => Ok(x),
        _ => Err("not above zero".to_owned()),
    }
}

/// [`finite_f64`] for the display's single-precision options.
///
/// # Errors
/// A sentence for text that is not a finite number (in `f32`'s range too).
pub(crate) fn finite_f32(text: &str) -> std::result::Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err("not a finite number (in single precision)".to_owned()),
        Err(e) => Err(e.to_string()),
    }
}

/// Parses `WIDTHxHEIGHT`.
///
/// # Errors
/// A sentence when it is not two whole numbers from 16 to 8192.
pub fn parse_size(text: &str) -> Result<(u32, u32)> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if (16..=8192).contains(&w) && (16..=8192).contains(&h) => Ok((w, h)),
        _ => bail!("--size must be WIDTHxHEIGHT with each from 16 to 8192 pixels, not `{text}`"),
    }
}

fn render(a: &RenderArgs) -> Result<()> {
    use glass_display::ui::{Display, cockpit_ui, headless::Headless};
    let (w, h) = parse_size(&a.size)?;
    if a.aircraft.is_some() && a.input.is_none() {
        bail!("render --aircraft turns a recording: give one (and --at SECONDS)");
    }
    if a.window {
        return render_window(a, w, h);
    }
    let display = if let Some(input) = &a.input {
        let Some(at) = a.at else {
            bail!(
                "render {}: say which moment with --at SECONDS",
                input.display()
            );
        };
        let replay = replay::Replay::open_turned(
            input,
            |p| FilterOptions::default().config(p),
            aircraft_turn(a.aircraft.as_deref())?,
        )?;
        for w in replay.warnings() {
            warn(w.clone());
        }
        let Some((start, end)) = replay.span_ns() else {
            bail!("{}: the recording holds no messages", input.display());
        };
        if !(at >= 0.0 && at.is_finite()) || start.saturating_add((at * 1e9) as u64) > end {
            bail!(
                "{}: --at {at} is outside the recording (0 to {:.1} s)",
                input.display(),
                (end - start) as f64 * 1e-9
            );
        }
        let t = start + (at * 1e9) as u64;
        let resumed = replay.resume_at(t)?;
        let Some(f) = resumed.filter else {
            bail!("{}: no gyro sample before {at} s", input.display());
        };
        let est = f.estimate();
        let age = est.time_ns.map_or(f64::INFINITY, |s| (t - s) as f64 * 1e-9);
        // The accelerometer's sample at that time, if it is fresh.
        let accel = glass_core::AccelReading::at(resumed.accel, t, glass_display::ui::STALE_SECS);
        Display {
            nav: glass_display::ui::nav::Nav::of_latest(resumed.fix.as_ref(), t),
            ..Display::from_estimate(&est, age, a.night, accel)
        }
    } else {
        let mut d = Display::at(a.yaw, a.pitch, a.roll);
        d.frame.slip = a.slip;
        d.load_g = a.load_g;
        d.night = a.night;
        d.frame.brightness = if a.night { 0.45 } else { 1.0 };
        match a.flag {
            Some(RenderFlag::Aligning) => d.mode = Mode::Aligning,
            Some(RenderFlag::GpsLost) => {
                d.mode = Mode::Coasting;
                d.coast_secs = a.coast;
                d.sigma_deg = [a.sigma; 3];
                d.aided = [false; 3];
            }
            Some(RenderFlag::GpsPartial) => {
                d.mode = Mode::Coasting;
                d.coast_secs = a.coast;
                d.sigma_deg = [0.1, a.sigma, a.sigma];
                d.aided = [true, false, false];
            }
            Some(RenderFlag::Fail) => {
                d.mode = Mode::Failed;
                d.frame.failed = true;
            }
            None => {}
        }
        d
    };
    let png = Headless::new()?.render_png(w, h, |ui| cockpit_ui(ui, &display))?;
    save(&a.output, &png)
}

/// `render FILE --at T --window`: the replay window, paused at `T`, headless.
fn render_window(a: &RenderArgs, w: u32, h: u32) -> Result<()> {
    use crate::replay::player::Player;
    use crate::window::app::{Controls, app_ui, apply_style, settle};
    let (Some(input), Some(at)) = (&a.input, a.at) else {
        bail!("render --window: give a recording and --at SECONDS");
    };
    let player = Player::start(
        input,
        |p| FilterOptions::default().config(p),
        aircraft_turn(a.aircraft.as_deref())?,
        &[],
        || {},
    )?;
    let Some(snap) = settle(&player, at, std::time::Duration::from_secs(20)) else {
        bail!("{}: could not hold the replay at {at} s", input.display());
    };
    let controls = Controls {
        snap,
        night: a.night,
        fullscreen: false,
        name: input.file_name().map_or_else(
            || input.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        ),
    };
    let mut gpu = glass_display::ui::headless::Headless::new()?;
    apply_style(gpu.context());
    let png = gpu.render_png(w, h, |ui| {
        let _ = app_ui(ui, &controls);
    })?;
    save(&a.output, &png)
}

/// Where the bundled demo flight lives.
#[must_use]
pub fn demo_recording() -> PathBuf {
    let local = PathBuf::from("recordings/demo.mcap");
    if local.exists() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap")
}

fn sim(a: &SimArgs) -> Result<()> {
    for (p, name) in [
        (a.gps_dropout, "--gps-dropout"),
        (a.gps_invalid, "--gps-invalid"),
        (a.gps_wrong_fix, "--gps-wrong-fix"),
    ] {
        if !(0.0..=1.0).contains(&p) {
            bail!("{name} must be a probability between 0 and 1, not {p}");
        }
    }
    if a.gps == GpsSource::CarrierPhase
        && (a.gps_invalid > 0.0 || a.gps_wrong_fix > 0.0 || a.gps_correlated_deg > 0.0)
    {
        bail!(
            "--gps-invalid, --gps-wrong-fix and --gps-correlated-deg shape --gps noise only; the carrier-phase solver makes its own errors and flags"
        );
    }
    let opts = SimOptions {
        gyro: a.gyro,
        gyro_hz: a.gyro_hz,
        gps: GpsModel {
            rate_hz: a.gps_hz,
            dropout_probability: a.gps_dropout,
            delay_secs: a.gps_delay_ms * 1e-3,
            invalid_probability: a.gps_invalid,
            wrong_fix_probability: a.gps_wrong_fix,
            correlated_sigma_deg: a.gps_correlated_deg,
            correlated_tau_secs: a.gps_correlated_tau,
            carrier_phase: (a.gps == GpsSource::CarrierPhase).then(|| CarrierPhaseModel {
                installation: a.installation,
                start_secs: a.gnss_time,
                ..CarrierPhaseModel::default()
            }),
            ..GpsModel::default()
        },
        duration_secs: a.duration,
        accel: !a.no_accel,
        heading_deg: a.heading_deg,
        gyro_errors: sim_gyro_errors(a)?,
        warm_up: a.warm_up.then(glass_sim::WarmUp::bmi088),
        start: {
            let kpao = glass_sim::position::Start::palo_alto();
            glass_sim::position::Start {
                lat_deg: a.start_lat.unwrap_or(kpao.lat_deg),
                lon_deg: a.start_lon.unwrap_or(kpao.lon_deg),
                alt_m: a.start_alt_m.unwrap_or(kpao.alt_m),
            }
        },
        ..SimOptions::new(a.scenario, a.seed)
    };
    Ok(write_simulation(&opts, &a.output)?)
}

/// `sim`'s gyro errors: `--realistic`'s, `--scale-error-pct`'s or none, with
/// `--gyro-asymmetry-pct`'s, turned by `--gyro-mounting-deg`.
fn sim_gyro_errors(a: &SimArgs) -> Result<Option<glass_sim::GyroErrors>> {
    let errors = match a.scale_error_pct {
        Some(pct) if !(0.0..=10.0).contains(&pct) => {
            bail!("--scale-error-pct must be from 0 to 10, not {pct}")
        }
        Some(pct) => Some(glass_sim::GyroErrors::scale_only(pct / 100.0)),
        None => a.realistic.then(glass_sim::GyroErrors::bmi088),
    };
    let errors = match a.gyro_asymmetry_pct {
        Some(pct) if !(0.0..=10.0).contains(&pct) => {
            bail!("--gyro-asymmetry-pct must be from 0 to 10, not {pct}")
        }
        Some(pct) => Some(glass_sim::GyroErrors {
            asymmetry_sigma: pct / 100.0,
            ..errors.unwrap_or_else(|| glass_sim::GyroErrors::scale_only(0.0))
        }),
        None => errors,
    };
    let Some(m) = &a.gyro_mounting_deg else {
        return Ok(errors);
    };
    let &[x, y, z] = m.as_slice() else {
        bail!(
            "--gyro-mounting-deg takes three angles, X,Y,Z in degrees, not {}",
            m.len()
        );
    };
    if [x, y, z].iter().any(|d| d.abs() > 10.0) {
        bail!("--gyro-mounting-deg: each angle must be within ±10°, not {x},{y},{z}");
    }
    Ok(Some(glass_sim::GyroErrors {
        mounting_deg: [x, y, z],
        ..errors.unwrap_or_else(|| glass_sim::GyroErrors::scale_only(0.0))
    }))
}

fn delay(a: &DelayArgs) -> Result<()> {
    let d = crate::delay::estimate_file(&a.input, warn)
        .with_context(|| format!("{}: no delay found", a.input.display()))?;
    // Whole milliseconds to give, never "-0" (−0.4 rounds to −0.0; adding 0 makes it 0).
    let give = d.delay_ms.round() + 0.0;
    println!(
        "GPS attitude delay: {:.1} ms (give --gps-delay-ms {give:.0} to fuse, replay and live)",
        d.delay_ms
    );
    println!(
        "gyro against the fixes, rms per interval: {:.3}° at that delay, {:.3}° at none; {} intervals, {:.2}° rms of turning between fixes",
        d.rms_at_delay_deg, d.rms_at_zero_deg, d.intervals, d.motion_rms_deg
    );
    Ok(())
}

/// Prints a warning about a file or a message: the one way every command reports them.
#[allow(
    clippy::needless_pass_by_value,
    reason = "the shape of every reader's warning callback, `FnMut(String)`"
)]
pub(crate) fn warn(text: String) {
    eprintln!("warning: {text}");
}

/// Writes a command's output file (a PNG, a gains or calibration file).
pub(crate) fn save(path: &Path, bytes: &[u8]) -> Result<()> {
    glass_format::atomic::write_file(path, bytes)
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// A one-line progress bar on stderr for files of more than 5 MB, when stderr is a
/// terminal; silent otherwise (pipes, CI, tests).
pub(crate) struct Progress {
    total_bytes: u64,
    shown: bool,
    next_update: std::time::Instant,
}

impl Progress {
    pub(crate) fn new(input: &Path) -> Self {
        use std::io::IsTerminal;
        let total_bytes = std::fs::metadata(input).map_or(0, |m| m.len());
        let shown = std::io::stderr().is_terminal() && total_bytes > 5_000_000;
        Self {
            total_bytes,
            shown,
            next_update: std::time::Instant::now(),
        }
    }

    pub(crate) fn update(&mut self, done_bytes: u64) {
        if !self.shown || std::time::Instant::now() < self.next_update {
            return;
        }
        self.next_update = std::time::Instant::now() + std::time::Duration::from_millis(200);
        let frac = done_bytes as f64 / self.total_bytes.max(1) as f64;
        let filled = (frac * 30.0) as usize;
        eprint!(
            "\r[{}{}] {:>3.0} % of {:.1} MB",
            "#".repeat(filled.min(30)),
            " ".repeat(30 - filled.min(30)),
            100.0 * frac,
            self.total_bytes as f64 / 1e6
        );
    }

    pub(crate) fn finish(&self) {
        if self.shown {
            eprint!("\r{}\r", " ".repeat(50));
        }
    }
}

/// The aircraft file `fuse --aircraft` or `replay --aircraft` names, loaded.
fn load_aircraft_file(path: Option<&Path>) -> Result<Option<crate::sensor::mount::Aircraft>> {
    Ok(path.map(crate::sensor::mount::Aircraft::load).transpose()?)
}

/// The turn into the aircraft's axes an aircraft file gives a replay (`replay --aircraft`,
/// `render --aircraft`), as `fuse --aircraft` turns its pass.
fn aircraft_turn(path: Option<&Path>) -> Result<Option<glass_format::replay::Turn>> {
    Ok(
        load_aircraft_file(path)?.map(|aircraft| -> glass_format::replay::Turn {
            std::sync::Arc::new(move |m| pass::turned(&aircraft, m))
        }),
    )
}

fn fuse(a: &FuseArgs) -> Result<()> {
    let aircraft = load_aircraft_file(a.aircraft.as_deref())?;
    let options = a.filter.options()?;
    let mut progress = Progress::new(&a.input);
    let summary = pass::fuse_in(
        &a.input,
        &a.output,
        &options,
        aircraft.as_ref(),
        warn,
        |b| progress.update(b),
    );
    progress.finish();
    eprintln!("{}", summary?);
    Ok(())
}

/// `replay --text`: fuses the recording and prints the attitude, mode and 1σ every
/// `every_secs` of flight time.
fn replay_text(
    input: &Path,
    every_secs: f64,
    options: &FilterOptions,
    aircraft: Option<&crate::sensor::mount::Aircraft>,
) -> Result<()> {
    let mut next_ns = 0u64;
    let step_ns = (every_secs.max(0.05) * 1e9) as u64;
    let mut t0 = None;
    println!("replaying {} (text readout)", input.display());
    println!(
        "    time  mode       heading   pitch    roll   1σ yaw/pitch/roll °    bias p/q/r °/s"
    );
    let mut messages = Messages::open(input, warn)?;
    let summary = pass::pass(&mut messages, options, aircraft, |event| {
        if let PassEvent::Attitude(t, est) = event {
            let start = *t0.get_or_insert(t);
            if t >= next_ns {
                next_ns = t + step_ns;
                let d = est.attitude.to_degrees_normalized();
                let sg = est.sigma_rad.map(f64::to_degrees);
                let b = est.bias_rad_per_sec.map(f64::to_degrees);
                println!(
                    "{:>7.1}s  {:<9} {:>7.1}° {:>+6.1}° {:>+6.1}°   {:>5.2} {:>5.2} {:>5.2}     {:+.4} {:+.4} {:+.4}",
                    (t - start) as f64 * 1e-9,
                    est.mode.as_str(),
                    d[0],
                    d[1],
                    d[2],
                    sg[0],
                    sg[1],
                    sg[2],
                    b[0],
                    b[1],
                    b[2]
                );
            }
        }
        Ok(())
    })?;
    println!("{summary}");
    Ok(())
}
