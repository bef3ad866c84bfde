//! Filter settings: [`Config`] (every tuning parameter, `Default` the product's filter) and
//! [`FilterOptions`] (the choices a user makes on the command line or in the page).

use crate::gain::NoiseModel;
use crate::{Formulation, GyroProfile};

/// Filter settings. `Default` is the product's filter; [`Config::paper`] the paper's.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(
    clippy::struct_excessive_bools,
    reason = "independent switches of the filter, not a state machine"
)]
pub struct Config {
    /// The estimator equations.
    pub formulation: Formulation,
    /// Error model the gain is designed from and the covariance is propagated with.
    pub noise: NoiseModel,
    /// Time-varying Kalman gain whenever the covariance is not the designed steady state (at
    /// start-up, after an outage or a missed fix), handing over to the constant gain once it
    /// has converged. Off: the constant gain always, as in the paper.
    pub time_varying_gain: bool,
    /// Reject a GPS attitude whose innovation's normalised squared size exceeds
    /// [`Config::gate_chi2`].
    pub gating: bool,
    /// Chi-square bound (3 degrees of freedom) for gating; 16.27 is the 99.9 % point.
    pub gate_chi2: f64,
    /// After this many consecutive gated-out fixes that agree with each other the filter
    /// believes the GPS and resets its attitude to it (the GPS, not the filter, was right);
    /// while still aligning, or until 3 fixes have been accepted since the last reset, after
    /// at most 3 (a wrong first fix, or a stale one after the box stalled, must not lock the
    /// truth out). 0: never.
    pub reset_after_rejections: u32,
    /// Without an accepted fix for longer than this, s, the mode is `coasting`.
    pub aiding_timeout_secs: f64,
    /// Coasting longer than this, s, makes the mode `failed`.
    pub max_coast_secs: f64,
    /// A predicted 1σ above this, rad, in any axis makes the mode `failed`.
    pub max_sigma_rad: f64,
    /// A gap between gyro samples longer than this, s, is stale data: `failed`.
    pub max_gyro_gap_secs: f64,
    /// A GPS fix more than this far from the gyro time, s, is not fused.
    pub max_gps_age_secs: f64,
    /// Converged (aligning → aided, Kalman → constant gain) when every bias 1σ is within
    /// this factor of its steady-state value.
    pub converged_factor: f64,
    /// The gyro's measuring range, rad/s per axis (`None`: unknown, nothing is taken as
    /// saturated). A sample within 0.5 % of it on any axis is a saturated gyro: the true
    /// rate may be larger, so the attitude is no longer known. The mode is `failed` until
    /// the next full GPS attitude sets it again (counted in `Counters::gyro_saturated`).
    pub gyro_range_rad_per_sec: Option<f64>,
    /// Full GPS attitudes closer together than this, s, are not fused (counted in
    /// `Counters::gps_too_frequent`): the gain is designed for independent fixes a few a
    /// second, and a receiver that sends 50 a second sends the same error 50 times, which
    /// would make the 1σ shrink far below the error. 0.075 s lets 10 Hz through with margin
    /// for jitter. One stamped at the very instant of the previous counts too (a port's
    /// buffer read at once after a suspend).
    pub min_fix_interval_secs: f64,
    /// How long after the instant it describes a GPS fix reaches the filter, s (the
    /// receiver's latency): a fix stamped `t` is weighed against the attitude at
    /// `t − gps_delay_secs`, which the filter keeps in its recent history.
    pub gps_delay_secs: f64,
    /// The gyro's own latency, s: how long after the instant it describes a gyro sample
    /// reaches the filter (its digital low-pass filter's group delay, from its datasheet;
    /// its transport). The estimate is carried forward by it with the latest rate, so it
    /// gives the attitude at the newest sample's stamp, not the attitude of that much
    /// earlier: at 400 °/s a 2.2 ms lag left in is 0.9°. It cannot be measured from the
    /// sensors alone (`delay` measures the GPS's latency less the gyro's), but a negative
    /// [`Config::gps_delay_secs`] says the gyro lags by at least that much, and the filter
    /// then carries the estimate forward by the larger of the two. 0 to 0.1.
    pub gyro_lag_secs: f64,
    /// Estimate [`Config::gps_delay_secs`] while running (`--estimate-delay`;
    /// `crate::filter` module `delay_tracker`): each pair of consecutive fixes' rotation
    /// against the gyro's over the same interval moved back by each candidate delay, −100 to
    /// 400 ms; once they pin it to 10 ms (1σ), or sooner when they say the delay in use is
    /// more than 3σ wrong, the fixes are weighed with the estimate
    /// ([`crate::Ahrs::gps_delay_secs`]). `gps_delay_secs` is the value until then, and
    /// meanwhile each fix carries the delay's uncertainty times the rate.
    pub estimate_delay: bool,
    /// Adapt the gyro noise to the fixes (`--adaptive-noise`; the `mems` profile's
    /// default, [`crate::GyroProfile::adapts_noise`]): when the innovations' test ratio per
    /// degree of freedom, averaged over about 20 fixes, says the filter is too sure of
    /// itself (over 1.4), a factor on the gyro's noise density, random walk and
    /// [`Config::motion_noise`] is stepped up, 2^¼ on the variance a fix, up to 10⁴; when
    /// it says too unsure (under 0.7), down to 0.01. On the noise density that factor
    /// multiplies what the gyro's own samples say: their white noise (the Hadamard
    /// variance of 50 ms means at two intervals, gusts taken out, over one-second blocks,
    /// after 10) against the profile's angle random walk; the random walk and the motion
    /// noise take that too when it is above the profile's, not when below. The gain is
    /// designed again for the scaled noise at each step, and when the measured noise has
    /// moved the scale by half a step. Off: the profile's noise as designed.
    pub adaptive_noise: bool,
    /// With [`Config::adaptive_noise`], widen the covariance on the fixes' evidence
    /// (`--widen-on-evidence`, on by default): a fix beyond the gate, the second or later
    /// in a row while the body turns, scales the filter's covariance by the fading factor
    /// its innovation asks for, `λ = (zᵀz − tr R) / tr P_aa` (at least 1), bounded so that
    /// the attitude's trace grows by at most `3·(0.05·θ)²`, `θ` the angle turned from fix
    /// to fix since the latest fix fused (5 % of the turn: a MEMS part's scale and
    /// cross-axis errors and a mounting 2–3° off); the fix is fused if it then passes the
    /// gate (counted in `Counters::gps_widened`), else gated as before, and only in a run
    /// whose first fix beyond the gate the turn explained so (a gyro error grows into the
    /// gate; a wrong fix jumps past it). A gyro error the model did not allow is then
    /// corrected by the fixes that show it, not left to grow until the reset rule fires;
    /// a fix beyond what the turn explains (a wrong integer, at rest, in straight flight
    /// or arriving at once) stays gated. Rate-map and slow-error states: not widened.
    pub widen_on_evidence: bool,
    /// With [`Config::adaptive_noise`] and a motion noise, adapt the motion noise's share
    /// of each body axis to that axis' own innovations (`--adaptive-motion-axes`; on by
    /// default, acting with a motion noise: the `mems` profile's): at each fix where the
    /// motion noise since the previous one is at least a quarter of an axis' `Sᵢᵢ`, that
    /// axis' `νᵢ²/Sᵢᵢ` (1 on average when the model fits) goes into a running mean over 40
    /// fixes (the innovation turned back to the body's axes halfway through the interval,
    /// where the error entered), and an axis whose mean is more than 1.3× the three axes'
    /// median has its motion-noise variance stepped up by 2^¼, less than 1/1.3× stepped
    /// down, within 1/8–8× the model's. The scalar rule sets the level; this one the shape,
    /// for a gyro whose error in motion shows on one axis more than the others (an IMU
    /// turned 2–3° on its mount leaks the yaw rate into pitch). Its price on the simulator:
    /// the aerobatic sequence with the gyro turned 3° about z is 9 % worse with it, and the
    /// flight so turned 55.0 → 52.5 % inside 1σ in roll (docs/fusion.md). The factors:
    /// [`crate::Ahrs::motion_axis_scale`].
    pub adaptive_motion_axes: bool,
    /// With [`Config::adaptive_noise`] and a motion noise, and no rate-map or slow-error
    /// states, adapt the motion noise's level apart from the gyro's (`--motion-level-apart`;
    /// off by default; it acts only with a motion noise, so with the `mems` profile): a fix
    /// where the motion noise since the previous one, at the model's level, is at least a
    /// quarter of `tr S` steps the motion noise's own level by its NIS (the same band,
    /// steps, window and bounds as the scalar rule), and only the other fixes step the
    /// gyro's white noise and random walk; the motion noise is then the model's times its
    /// own level alone. With one level for both, a gyro better in motion than the profile
    /// says has its fixes in motion pull the random walk down with the motion noise, and
    /// at rest after the turns the filter is too sure of itself (a unit test: the truth
    /// inside the pitch and roll 1σ 30 % of the time at rest against 69 % apart; 71 % if it
    /// never turned). Not the default: it meets BROAD's slow trial on 4 of 5 draws of the
    /// GPS noise (1 without), but on `RepoIMU`, whose mounting leaks, 22 of 45 runs meet
    /// every target against 33, and the simulator's flight with a realistic gyro turned on
    /// its mount resets once (docs/fusion.md). The level: [`crate::Ahrs::motion_level`].
    pub motion_level_apart: bool,
    /// States for the gyro's scale-factor errors (and, with `misalignment`, its cross-axis
    /// couplings), estimated from the fixes while the body turns (`--scale-states`,
    /// `--misalignment-states`; `crate::filter` module `rate_map`). With them the fixes are
    /// weighed by the Kalman gain always. Quaternion formulation only (the paper's filter
    /// has none). `None`: the gyro's rate map is taken as exact.
    pub rate_map_states: Option<RateMapStates>,
    /// The gyro's rate-map error the filter does not estimate (scale factor and cross-axis
    /// coupling, and the timing and coning errors that also grow with the rate), as 1σ of
    /// a fraction of the rotation: the attitude's covariance grows by `(σ·|Δθ|)²` on each
    /// axis over an interval in which the body turned by `Δθ` (`--motion-noise`). A gyro's
    /// noise density is its error at rest; this is its error in motion. What rate-map
    /// states estimate is left out of it (the scale factors with `--scale-states`, all of
    /// it with `--misalignment-states`). Quaternion formulation only. 0: none.
    pub motion_noise: f64,
    /// The scale-factor part of [`Config::motion_noise`] apart: 1σ, as a fraction, of the
    /// rotation about an axis that shows on that axis itself; `motion_noise` is then the
    /// cross-axis part only (the rotation about the other two axes), and each axis grows by
    /// `(σ_own·Δθᵢ)² + σ²·Σⱼ≠ᵢ Δθⱼ²` (`--motion-noise-own-axis`). For a gyro whose scale
    /// factors are further off than its couplings. With rate-map states it is what they
    /// cannot learn of the scale (a scale that is not one number: another for a turn one
    /// way than the other, or at another rate), added to the cross-axis part they leave.
    /// `None`: `motion_noise` for both, and nothing of the scale with scale-factor states.
    pub motion_noise_own_axis: Option<f64>,
    /// The gyro's bias against its temperature, as `tune --warm-up` fits it: each sample is
    /// corrected by it at the latest [`crate::Ahrs::set_temperature`], so the bias states
    /// carry only what the fit does not. `None`: no correction.
    pub temperature: Option<TemperatureModel>,
    /// The gyro's bias against specific force, as a tumble test (`characterize tumble`,
    /// `tune --tumble`) fits it: each sample is corrected by it at the latest
    /// [`crate::Ahrs::set_specific_force`]. `None`: no correction.
    pub g_sensitivity: Option<GSensitivityModel>,
    /// States for the GPS attitude's slow, correlated error (`--gps-slow-error-deg`;
    /// `crate::filter` module `slow_error`): a first-order Gauss–Markov error per Euler
    /// axis that every full fix carries on top of its white 1σ, estimated with the
    /// attitude. The reported 1σ then keeps it (a fix's own `slow_sigma_rad` is not added
    /// on top: the states carry the slow part; a fix that states its slow 1σ sets the
    /// states' stationary 1σ from then on). With them the fixes are weighed by the
    /// Kalman gain always. Quaternion formulation only; with [`Config::rate_map_states`]
    /// too, a fix updates the three sets together. `None`: each fix's error is taken as
    /// independent of the last.
    pub gps_slow_error: Option<SlowErrorStates>,
}

/// The slow-error states of [`Config::gps_slow_error`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlowErrorStates {
    /// The slow error's stationary 1σ per Euler axis `[yaw, pitch, roll]`, rad, until a
    /// fix states its own (`GpsAttitude::slow_sigma_rad`).
    pub sigma_rad: [f64; 3],
    /// Its correlation time, s (> 0).
    pub tau_secs: f64,
}

/// A gyro bias that follows the specific force: `b(f) = b + G·(f − f₁)`, `f₁` level at
/// rest (0, 0, −g): level and unaccelerated the correction is zero and the bias states keep
/// the rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GSensitivityModel {
    /// `G`, row by gyro axis `[p, q, r]`, column by specific-force axis `[x, y, z]`, rad/s
    /// per m/s².
    pub rad_per_sec_per_mps2: [[f64; 3]; 3],
}

impl GSensitivityModel {
    /// The bias the model gives at specific force `f_mps2` (body axes) less that at 1 g
    /// level, rad/s.
    #[must_use]
    pub fn bias_at(&self, f_mps2: [f64; 3]) -> [f64; 3] {
        let d = [
            f_mps2[0],
            f_mps2[1],
            f_mps2[2] + crate::STANDARD_GRAVITY_MPS2,
        ];
        self.rad_per_sec_per_mps2
            .map(|row| row[0] * d[0] + row[1] * d[1] + row[2] * d[2])
    }
}

/// A gyro bias that follows the temperature: `b(T) = b + k·(T − reference)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemperatureModel {
    /// The temperature at which the fit's correction is zero, °C.
    pub reference_c: f64,
    /// `k` per axis `[p, q, r]`, rad/s per °C.
    pub bias_rad_per_sec_per_c: [f64; 3],
}

impl TemperatureModel {
    /// The bias the fit gives at `temp_c` less that at the reference, rad/s.
    #[must_use]
    pub fn bias_at(&self, temp_c: f64) -> [f64; 3] {
        self.bias_rad_per_sec_per_c
            .map(|k| k * (temp_c - self.reference_c))
    }
}

/// Which of the gyro triad's cross-axis couplings [`RateMapStates`] estimates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrossAxis {
    /// None: the three scale factors alone.
    None,
    /// Their skew part: three mounting angles, a small rotation of the gyro triad from the
    /// GPS attitude's body frame (a box bolted to a tray, its antennas on the airframe);
    /// six states with the scale factors.
    Mounting,
    /// All six couplings (a triad whose axes are not square to each other): nine states.
    Full,
}

/// The rate-map states of [`Config::rate_map_states`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateMapStates {
    /// Which cross-axis couplings are states beside the three scale factors.
    pub cross_axis: CrossAxis,
    /// 1σ of each term before any fix, a fraction.
    pub initial_sigma: f64,
    /// 1σ of each mounting angle before any fix, rad (with [`CrossAxis::Mounting`]).
    pub mounting_sigma_rad: f64,
    /// Each term's random walk, fraction per √s (a drift with temperature).
    pub random_walk_per_sqrt_sec: f64,
    /// States for the gyro's g-sensitivity too, its bias per unit of specific force (the
    /// nine terms of `G` in `ω_m = … + G f`, learnt in flight with the accelerometer,
    /// [`crate::Ahrs::set_specific_force`]; `--g-sensitivity-states`): 1σ of each term
    /// before any fix, rad/s per m/s². `None`: no such states.
    pub g_sensitivity_sigma: Option<f64>,
    /// Each g-sensitivity term's random walk, rad/s per m/s² per √s.
    pub g_sensitivity_random_walk_per_sqrt_sec: f64,
}

impl RateMapStates {
    /// Today's MEMS gyro: each term ±1 % (the BMI088's sensitivity tolerance and cross-axis
    /// sensitivity, BST-BMI088-DS001, taken as 1σ), drifting 10⁻⁵ per √s (0.06 % in an
    /// hour); each mounting angle 1° 1σ (a box bolted to a tray by hand, its antennas'
    /// baseline surveyed on the airframe).
    #[must_use]
    pub fn mems(cross_axis: CrossAxis) -> Self {
        Self {
            cross_axis,
            initial_sigma: 0.01,
            mounting_sigma_rad: 1f64.to_radians(),
            random_walk_per_sqrt_sec: 1e-5,
            g_sensitivity_sigma: None,
            g_sensitivity_random_walk_per_sqrt_sec: 0.0,
        }
    }

    /// These states with today's MEMS gyro's g-sensitivity too: each term 0.1 °/s/g (the
    /// BMI088's g-sensitivity, BST-BMI088-DS001, taken as 1σ), drifting 1 % of that in an
    /// hour.
    #[must_use]
    pub fn with_mems_g_sensitivity(self) -> Self {
        let sigma = 0.1_f64.to_radians() / crate::STANDARD_GRAVITY_MPS2;
        Self {
            g_sensitivity_sigma: Some(sigma),
            g_sensitivity_random_walk_per_sqrt_sec: 0.01 * sigma / 60.0,
            ..self
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            formulation: Formulation::Quaternion,
            noise: NoiseModel::horizon(),
            time_varying_gain: true,
            gating: true,
            gate_chi2: 16.27,
            reset_after_rejections: 10,
            aiding_timeout_secs: 1.5,
            max_coast_secs: 600.0,
            max_sigma_rad: 15f64.to_radians(),
            max_gyro_gap_secs: 0.3,
            max_gps_age_secs: 0.4,
            converged_factor: 1.5,
            gyro_range_rad_per_sec: None,
            min_fix_interval_secs: 0.075,
            gps_delay_secs: 0.0,
            gyro_lag_secs: 0.0,
            estimate_delay: false,
            adaptive_noise: false,
            widen_on_evidence: true,
            adaptive_motion_axes: true,
            motion_level_apart: false,
            rate_map_states: None,
            motion_noise: 0.0,
            motion_noise_own_axis: None,
            temperature: None,
            g_sensitivity: None,
            gps_slow_error: None,
        }
    }
}

impl Config {
    /// Whether the attitude's covariance grows with the rotation ([`Config::motion_noise`],
    /// [`Config::motion_noise_own_axis`]).
    #[must_use]
    pub fn has_motion_noise(&self) -> bool {
        self.motion_noise > 0.0 || self.motion_noise_own_axis.is_some_and(|o| o > 0.0)
    }

    /// The paper's filter: Euler state, constant gain from the start, no gating, no resets.
    #[must_use]
    pub fn paper(noise: NoiseModel) -> Self {
        Self {
            formulation: Formulation::Paper,
            noise,
            time_varying_gain: false,
            gating: false,
            reset_after_rejections: 0,
            ..Self::default()
        }
    }
}

/// The filter a user chose (`--profile`, `--paper`, `--no-gating`, `--constant-gain`,
/// `--gains`). `Default` is the product's filter with the recording's own gyro profile.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[allow(
    clippy::struct_excessive_bools,
    reason = "independent switches of the command line, not a state machine"
)]
pub struct FilterOptions {
    /// Gyro profile; `None`: the one the recording names, else Horizon.
    pub profile: Option<GyroProfile>,
    /// The paper's exact filter (Euler state, constant gain, no gating).
    pub paper: bool,
    /// Switch the chi-square innovation gate off.
    pub no_gating: bool,
    /// Constant gain only (no time-varying start-up gain).
    pub constant_gain: bool,
    /// A noise model (from a gains file) overriding the profile's.
    pub noise: Option<NoiseModel>,
    /// The gyro's range, rad/s (see [`Config::gyro_range_rad_per_sec`]).
    pub gyro_range_rad_per_sec: Option<f64>,
    /// The GPS fixes' latency, s (see [`Config::gps_delay_secs`]).
    pub gps_delay_secs: f64,
    /// The gyro's latency, s (see [`Config::gyro_lag_secs`]).
    pub gyro_lag_secs: f64,
    /// Estimate the GPS's delay while running (see [`Config::estimate_delay`]); `None`:
    /// the profile's default ([`GyroProfile::estimates_delay`]).
    pub estimate_delay: Option<bool>,
    /// Adapt the gyro noise (see [`Config::adaptive_noise`]); `None`: the profile's
    /// default ([`GyroProfile::adapts_noise`]), never with the paper's filter.
    pub adaptive_noise: Option<bool>,
    /// Widen the covariance on the fixes' evidence (see [`Config::widen_on_evidence`]);
    /// `None`: yes.
    pub widen_on_evidence: Option<bool>,
    /// Adapt the motion noise per axis (see [`Config::adaptive_motion_axes`]); `None`:
    /// yes.
    pub adaptive_motion_axes: Option<bool>,
    /// Adapt the motion noise's level apart (see [`Config::motion_level_apart`]); `None`:
    /// no.
    pub motion_level_apart: Option<bool>,
    /// Scale-factor (and misalignment) states (see [`Config::rate_map_states`]).
    pub rate_map_states: Option<RateMapStates>,
    /// See [`Config::motion_noise`]; `None`: the profile's ([`GyroProfile::motion_noise`]).
    pub motion_noise: Option<f64>,
    /// See [`Config::motion_noise_own_axis`].
    pub motion_noise_own_axis: Option<f64>,
    /// The gyro's bias against temperature (see [`Config::temperature`]; from a gains
    /// file's `[temperature]`).
    pub temperature: Option<TemperatureModel>,
    /// The gyro's bias against specific force (see [`Config::g_sensitivity`]; from a gains
    /// file's `[g_sensitivity]`).
    pub g_sensitivity: Option<GSensitivityModel>,
    /// The GPS attitude's slow-error states (see [`Config::gps_slow_error`]).
    pub gps_slow_error: Option<SlowErrorStates>,
}

impl FilterOptions {
    /// The configuration, with `recorded_profile` the profile the recording names.
    #[must_use]
    pub fn config(&self, recorded_profile: Option<GyroProfile>) -> Config {
        let profile = self
            .profile
            .or(recorded_profile)
            .unwrap_or(GyroProfile::Horizon);
        let noise = self.noise.unwrap_or_else(|| profile.noise_model());
        let mut cfg = if self.paper {
            Config::paper(noise)
        } else {
            Config {
                noise,
                ..Config::default()
            }
        };
        if self.no_gating {
            cfg.gating = false;
        }
        if self.constant_gain {
            cfg.time_varying_gain = false;
        }
        cfg.gyro_range_rad_per_sec = self.gyro_range_rad_per_sec;
        cfg.gps_delay_secs = self.gps_delay_secs;
        cfg.gyro_lag_secs = self.gyro_lag_secs;
        cfg.estimate_delay = self
            .estimate_delay
            .unwrap_or_else(|| profile.estimates_delay());
        cfg.adaptive_noise = self
            .adaptive_noise
            .unwrap_or_else(|| profile.adapts_noise() && !self.paper);
        cfg.widen_on_evidence = self.widen_on_evidence.unwrap_or(true);
        cfg.adaptive_motion_axes = self.adaptive_motion_axes.unwrap_or(true);
        cfg.motion_level_apart = self.motion_level_apart.unwrap_or(false);
        cfg.rate_map_states = self.rate_map_states;
        cfg.motion_noise = self.motion_noise.unwrap_or_else(|| profile.motion_noise());
        cfg.motion_noise_own_axis = self.motion_noise_own_axis;
        cfg.temperature = self.temperature;
        cfg.g_sensitivity = self.g_sensitivity;
        cfg.gps_slow_error = self.gps_slow_error;
        cfg
    }
}

#[cfg(test)]
mod g_sensitivity_tests {
    use super::GSensitivityModel;
    use crate::STANDARD_GRAVITY_MPS2 as G;

    #[test]
    fn the_correction_is_zero_level_at_rest_and_follows_the_extra_force() {
        let m = GSensitivityModel {
            rad_per_sec_per_mps2: [[0.0, 0.0, 1e-3], [2e-3, 0.0, 0.0], [0.0, -1e-3, 0.0]],
        };
        assert!(
            m.bias_at([0.0, 0.0, -G]).iter().all(|b| b.abs() < 1e-18),
            "level at 1 g"
        );
        // A 2 g pull: one more g along −z.
        let b = m.bias_at([0.0, 0.0, -2.0 * G]);
        assert!(
            (b[0] + 1e-3 * G).abs() < 1e-15 && b[1] == 0.0 && b[2] == 0.0,
            "{b:?}"
        );
        // Pitched up 90° at rest: gravity's reaction along −x, none along z.
        let b = m.bias_at([-G, 0.0, 0.0]);
        assert!(
            (b[0] - 1e-3 * G).abs() < 1e-15 && (b[1] + 2e-3 * G).abs() < 1e-15,
            "{b:?}"
        );
    }
}
