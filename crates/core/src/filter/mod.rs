//! The GPS/gyro attitude filter: gyro time update, GPS measurement update, modes.
//!
//! See [`Ahrs::propagate`] for the time update (one call per gyro sample, `dt` from the
//! samples' timestamps), [`Ahrs::correct`] for the measurement update (one call per GPS
//! attitude) and [`Ahrs::estimate`] for what the display and the recordings show.
//!
//! Two formulations share the mode logic and the covariance bookkeeping:
//! - [`Formulation::Paper`]: the paper's equations 1–9 exactly: Euler-angle state propagated
//!   with equation (5) (singular at ±90° pitch), constant gain `L`, no gating.
//! - [`Formulation::Quaternion`]: the same estimator in a singularity-free form. The attitude
//!   is a unit quaternion, the error a small body-frame rotation, the innovation the rotation
//!   between the predicted and the GPS attitude (so yaw and roll wrap by construction and
//!   ±90° pitch is harmless). Optional extras: a time-varying Kalman gain at start-up that
//!   hands over to the paper's constant gain, chi-square innovation gating, and the GPS fix
//!   compared with the attitude at its own timestamp.
//!
//! In both, the covariance is propagated in closed form between measurements (not per gyro
//! sample), so the per-sample cost is one attitude step. Once the filter has converged and
//! each GPS fix arrives on schedule, the covariance is the designed steady state and nothing
//! but the constant-gain update runs (the paper's design).

mod delay_tracker;
mod history;
mod joint;
mod partial;
mod rate_map;
mod slow_error;
mod white_noise;

use super::attitude::{
    Euler, euler_rate_matrix, quat_exp, renormalized, rotate_by, rotation_vector,
    step_unrenormalized, wrap_pi, wrap_two_pi,
};
use super::gain::{
    self, ErrorFrame, GainError, Matrix6x3, NoiseModel, SteadyState, discrete_model,
};
use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};
use std::f64::consts::{FRAC_PI_2, PI};

use crate::config::{Config, CrossAxis};
use crate::types::{
    BaselineFix, Correction, Counters, Estimate, Formulation, GpsAttitude, Mode, Rejection,
};
use delay_tracker::DelayTracker;
use history::{History, secs_between};
use rate_map::RateMap;
use slow_error::SlowError;
use white_noise::WhiteNoise;

/// Fixes the running mean of the NIS is taken over (about 10 s at 2 Hz).
const NIS_WINDOW_FIXES: f64 = 20.0;

/// Bounds of the adaptive noise scale (variance factor): a tenth to a hundred times the
/// profile's noise density.
const NOISE_SCALE_MIN: f64 = 0.01;
const NOISE_SCALE_MAX: f64 = 1.0e4;

/// The band of the NIS's running mean (per degree of freedom) inside which the noise is
/// left as it is: about two standard deviations of a 20-fix mean either side of 1.
const NIS_BAND: (f64, f64) = (0.7, 1.4);

/// The most one fix's NIS (per degree of freedom) counts in the running mean, when it is
/// the second or later in a row beyond the gate (alone, such a fix counts as the gate):
/// wild fixes count as this, not as their thousands.
const NIS_RATIO_MAX: f64 = 25.0;

/// One step of the noise scale, a factor on the variance. Up, a running mean of the NIS
/// twice the band's top or more takes two steps a fix, four times three, eight times four
/// (a gyro far noisier in motion than its profile is caught within the fixes of a short
/// log); down, one.
const NOISE_STEP: f64 = 1.189_207_115_002_721; // 2^(1/4)
/// [`Config::adaptive_motion_axes`]: the fixes each axis' mean of `νᵢ²/Sᵢᵢ` runs over
/// (twice the NIS's: one degree of freedom each, not three), the share of the three
/// axes' median beyond which an axis' motion noise steps (and below its inverse), the bound
/// on its factor either way, and the least share of `Sᵢᵢ` the fix interval's motion noise
/// must have on an axis for the fix to count there (below it the fix says little about
/// the motion noise: at a few degrees a second the fixes' own noise fills `Sᵢᵢ`).
const AXIS_WINDOW_FIXES: f64 = 40.0;
const AXIS_BAND: f64 = 1.3;
const AXIS_SCALE_MAX: f64 = 8.0;
const AXIS_MOTION_SHARE: f64 = 0.25;
/// How far a gyro may err per radian turned, as far as widening the covariance on the
/// fixes' evidence goes (see `Ahrs::widen`): 5 %, five times the `mems` profile's motion
/// noise: a MEMS part's scale and cross-axis errors (about 1 % each) and a mounting 2–3°
/// off (the `RepoIMU` T-stick's 5–7 % leak fits within it: its error builds over the turn).
const WIDEN_PER_RAD_TURNED: f64 = 0.05;

/// Fixes accepted after a reset before the full `reset_after_rejections` applies again.
const SETTLED_AFTER_FIXES: u64 = 3;

/// See `Ahrs::biases_known`, s.
const KNOWN_BIAS_COAST_SECS: f64 = 10.0;

/// A gyro sample this close to the range (a fraction of it) is saturated.
const SATURATED: f64 = 0.995;
/// The 1σ of the delay in use before the tracker has an estimate, s
/// ([`Ahrs::delay_covariance`]): receivers' delays are tens of ms, and the tracker looks
/// from −100 ms.
const DELAY_PRIOR_SIGMA_SECS: f64 = 0.1;

/// The quaternion's gyro steps between renormalisations (rounding moves its norm by about
/// 1e-16 a step: 64 steps stay within 1e-14 of 1).
const RENORMALIZE_EVERY: u64 = 64;

#[derive(Clone, Copy, Debug)]
enum Attitude {
    /// `[ψ, θ, φ]`, the paper's state.
    Euler(Vector3<f64>),
    /// `nav_from_body`.
    Quat(UnitQuaternion<f64>),
}

/// Covariance of `[attitude error; bias error]` at `t_ns`, propagated lazily.
#[derive(Clone, Copy, Debug)]
struct Covariance {
    p: Matrix6<f64>,
    t_ns: u64,
    /// Attitude at `t_ns`, for the body-frame transition over the interval.
    q_at_t: UnitQuaternion<f64>,
    /// `p` is the designed steady-state posterior and `t_ns` the last on-schedule fix.
    steady: bool,
}

/// How far the filter has settled (the mode's `aligning` or `aided`), in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Convergence {
    /// Not yet.
    Aligning,
    /// The biases known as well as the motion lets a coast be known
    /// (`Ahrs::biases_known(true)`): `aided`, without `Converged`'s weight against the
    /// fixes (a reset still needs only a few agreeing ones) or its biases kept through one.
    AidedInMotion,
    /// Near the steady state, or the biases known (`Ahrs::biases_known(false)`).
    Converged,
}

/// The attitude filter. Create with [`Ahrs::new`]; feed with [`Ahrs::propagate`] and
/// [`Ahrs::correct`] in time order.
#[derive(Clone, Debug)]
pub struct Ahrs {
    cfg: Config,
    frame: ErrorFrame,
    steady: SteadyState,
    /// Attitude block of the steady-state prior covariance.
    steady_prior_attitude: Matrix3<f64>,
    /// Rate random walk used in the covariance (design floor applied).
    rrw: Vector3<f64>,
    /// The gyro noise in use: the configured one, its variances scaled by `noise_scale`.
    noise: NoiseModel,
    /// See [`Config::adaptive_noise`]: the variance factor, and the running mean of the
    /// fixes' NIS over its 3 degrees of freedom.
    noise_scale: f64,
    nis_mean: f64,
    /// Fixes in a row whose NIS was beyond the gate.
    nis_beyond_gate: u32,
    /// The attitude at the latest full fix, fused or not, and the angle turned from fix to
    /// fix since the latest one fused, rad (see `widen`).
    q_at_last_fix: Option<UnitQuaternion<f64>>,
    turned_since_fused: f64,
    /// Whether the turn explained the first fix of the latest run beyond the gate.
    run_explained: bool,
    /// The factor the NIS's mean steps, on top of what the gyro's own white noise says.
    nis_factor: f64,
    /// [`Config::motion_level_apart`]: the running mean of the NIS (per degree of freedom)
    /// of the fixes the motion noise fills.
    motion_nis_mean: f64,
    /// The variance factor on the motion noise: the gyro's random-walk scale (see
    /// `adapt_noise`), or with [`Config::motion_level_apart`] its own level, which the
    /// fixes in motion step alone (1 without `adaptive_noise`).
    motion_level: f64,
    /// [`Config::adaptive_noise`]'s measurement of the gyro's white noise.
    white: WhiteNoise,
    /// [`Config::adaptive_motion_axes`]: each body axis' running mean of `νᵢ²/Sᵢᵢ`, and
    /// the variance factor on its motion noise.
    axis_nis: [f64; 3],
    axis_scale: Vector3<f64>,
    /// The motion noise's variances the fold at the fix being weighed added (zero for a
    /// fix on the steady state's schedule), rad².
    fix_motion_var: Vector3<f64>,
    /// The body's rotation over half the interval folded at the fix being weighed: the
    /// fix's error axes carried back to the interval's middle.
    fix_half_turn: Matrix3<f64>,
    att: Attitude,
    bias: Vector3<f64>,
    cov: Covariance,
    initialized: bool,
    /// Latest gyro time, ns.
    t_ns: Option<u64>,
    /// Latest bias-corrected body rate, rad/s, for extrapolation.
    rate: Vector3<f64>,
    /// Recent `(time, attitude)` of the quaternion filter for fixes that lag the gyro.
    history: History,
    /// Time each Euler axis `[yaw, pitch, roll]` was last observed by an accepted fix (all
    /// three by a full attitude, some by a baseline or heading).
    aided_ns: [Option<u64>; 3],
    consecutive_rejections: u32,
    /// Time of the latest full fix that was weighed (passed `admit`), ns.
    last_fix_ns: Option<u64>,
    /// `counters.gps_accepted` just after the latest reset (or the first fix).
    accepted_at_reset: u64,
    /// Innovation of the last gated-out fix, to tell a persistent offset from random jumps.
    last_rejected_innovation: Option<Vector3<f64>>,
    convergence: Convergence,
    /// The steady-state posterior for fixes whose reported 1σ is not the design's, with
    /// that 1σ: what convergence is judged against for them.
    fix_steady: Option<([f64; 3], Matrix6<f64>)>,
    /// Variance of the last accepted full fix's slow error per Euler axis, rad²: it passes
    /// through the filter unaveraged and is added to the reported 1σ.
    slow_var: [f64; 3],
    failed: bool,
    /// [`Config::rate_map_states`]: the states and the whole covariance with them.
    gyro_map: Option<RateMap>,
    /// [`Config::gps_slow_error`]: the states and their covariance with the rest.
    slow: Option<SlowError>,
    /// [`Config::temperature`]'s correction at the latest temperature, rad/s.
    thermal_bias: Vector3<f64>,
    /// [`Config::g_sensitivity`]'s correction at the latest specific force.
    g_bias: Vector3<f64>,
    /// The latest specific force less level rest's, `f − (0, 0, −g)`, m/s² (`None` before
    /// any came, [`Ahrs::set_specific_force`]): what the g-sensitivity states see.
    force_off_level: Option<Vector3<f64>>,
    next_sigma_check_ns: u64,
    /// [`Config::motion_noise`]'s attitude variance per second over the latest fold, per
    /// body axis, rad²/s: what the motion kept up would add while coasting
    /// (`Ahrs::biases_known`).
    motion_var_per_sec: Vector3<f64>,
    /// [`Config::aiding_timeout_secs`] in ns, for the per-sample check.
    aiding_timeout_ns: u64,
    /// How far the estimate is carried forward, s: [`Config::gyro_lag_secs`], or the
    /// gyro's lag a negative [`Config::gps_delay_secs`] shows when that is larger (a fix
    /// cannot reach the box before the instant it describes, so a gyro later than the
    /// fixes is at least that late against the world).
    lead_secs: f64,
    /// The delay fixes are weighed with, s (see [`Ahrs::gps_delay_secs`]).
    delay_secs: f64,
    /// [`Config::estimate_delay`]'s tracker.
    delay_tracker: Option<Box<DelayTracker>>,
    counters: Counters,
}

impl Ahrs {
    /// A filter with the gain designed from `cfg.noise`.
    ///
    /// # Errors
    /// [`GainError`] when the noise model admits no gain.
    pub fn new(cfg: Config) -> Result<Self, GainError> {
        let frame = match cfg.formulation {
            Formulation::Paper => ErrorFrame::Euler,
            Formulation::Quaternion => ErrorFrame::Body,
        };
        let steady = gain::design(&cfg.noise, frame)?;
        let att = match cfg.formulation {
            Formulation::Paper => Attitude::Euler(Vector3::zeros()),
            Formulation::Quaternion => Attitude::Quat(UnitQuaternion::identity()),
        };
        let gyro_map = cfg
            .rate_map_states
            .filter(|_| cfg.formulation == Formulation::Quaternion)
            .map(RateMap::new);
        Ok(Self {
            cfg,
            frame,
            steady,
            steady_prior_attitude: steady.prior.fixed_view::<3, 3>(0, 0).into_owned(),
            rrw: cfg.noise.design_rrw(),
            noise: cfg.noise,
            noise_scale: 1.0,
            nis_mean: 1.0,
            nis_beyond_gate: 0,
            q_at_last_fix: None,
            turned_since_fused: 0.0,
            run_explained: false,
            nis_factor: 1.0,
            motion_nis_mean: 1.0,
            motion_level: 1.0,
            white: WhiteNoise::default(),
            axis_nis: [1.0; 3],
            axis_scale: Vector3::repeat(1.0),
            fix_motion_var: Vector3::zeros(),
            fix_half_turn: Matrix3::identity(),
            att,
            bias: Vector3::zeros(),
            cov: Covariance {
                p: Matrix6::identity(),
                t_ns: 0,
                q_at_t: UnitQuaternion::identity(),
                steady: false,
            },
            initialized: false,
            t_ns: None,
            rate: Vector3::zeros(),
            history: History::new(),
            aided_ns: [None; 3],
            consecutive_rejections: 0,
            last_fix_ns: None,
            accepted_at_reset: 0,
            last_rejected_innovation: None,
            convergence: Convergence::Aligning,
            fix_steady: None,
            slow_var: [0.0; 3],
            failed: false,
            slow: cfg
                .gps_slow_error
                .filter(|_| cfg.formulation == Formulation::Quaternion)
                .map(SlowError::new),
            gyro_map,
            thermal_bias: Vector3::zeros(),
            g_bias: Vector3::zeros(),
            force_off_level: None,
            next_sigma_check_ns: 0,
            motion_var_per_sec: Vector3::zeros(),
            aiding_timeout_ns: (cfg.aiding_timeout_secs.max(0.0) * 1e9) as u64,
            lead_secs: lead_secs(&cfg, cfg.gps_delay_secs),
            delay_secs: cfg.gps_delay_secs,
            delay_tracker: cfg.estimate_delay.then(|| Box::new(DelayTracker::new())),
            counters: Counters::default(),
        })
    }

    /// The GPS attitude's delay the filter weighs fixes with, s: [`Config::gps_delay_secs`],
    /// or with [`Config::estimate_delay`] its estimate once it has one.
    #[must_use]
    pub fn gps_delay_secs(&self) -> f64 {
        self.delay_secs
    }

    /// With [`Config::estimate_delay`], the delay's estimate and its 1σ, s (`None` until
    /// the fixes and the gyro have pinned it).
    #[must_use]
    pub fn delay_estimate(&self) -> Option<(f64, f64)> {
        self.delay_tracker.as_ref().and_then(|t| t.estimate())
    }

    /// With the g-sensitivity states ([`crate::RateMapStates::g_sensitivity_sigma`]), the
    /// gyro's g-sensitivity they have learnt, `G` (row: gyro axis `[p, q, r]`; column:
    /// specific-force axis `[x, y, z]`), rad/s per m/s²; `None` without them. Not on
    /// [`Estimate`], which is made once per sample.
    #[must_use]
    pub fn g_sensitivity_estimate(&self) -> Option<[[f64; 3]; 3]> {
        self.gyro_map.as_ref().and_then(RateMap::g_sensitivity)
    }

    /// With mounting states ([`CrossAxis::Mounting`]), the mounting angles they have learnt,
    /// `[x, y, z]`, rad: the small rotation of the gyro triad from the GPS attitude's body
    /// frame (the gyro reads `ω − δ × ω`); `None` without them.
    #[must_use]
    pub fn mounting_estimate(&self) -> Option<[f64; 3]> {
        self.gyro_map.as_ref().and_then(RateMap::mounting)
    }

    /// With [`Config::gps_slow_error`], the fixes' slow error the states have learnt,
    /// `[yaw, pitch, roll]`, rad; `None` without them.
    #[must_use]
    pub fn slow_error_estimate(&self) -> Option<[f64; 3]> {
        self.slow.as_ref().map(SlowError::estimate)
    }

    /// The settings this filter runs with.
    #[must_use]
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The designed steady state (constant gain and its covariances).
    #[must_use]
    pub fn steady_state(&self) -> &SteadyState {
        &self.steady
    }

    /// Event counters.
    #[must_use]
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Time update from one gyro sample: body rates `[p, q, r]` in rad/s, taken as the mean
    /// rate over the interval since the previous sample, stamped `t_ns`. Bad samples are
    /// dropped and counted (non-finite, not after the previous one); a gap longer than
    /// [`Config::max_gyro_gap_secs`] is not integrated across and sets `failed`.
    pub fn propagate(&mut self, t_ns: u64, rate_rad_per_sec: &Vector3<f64>) {
        if !rate_rad_per_sec.iter().all(|x| x.is_finite()) {
            self.counters.gyro_non_finite += 1;
            self.failed = true;
            return;
        }
        let Some(prev_ns) = self.t_ns else {
            self.t_ns = Some(t_ns);
            self.rate = self.corrected_rate(rate_rad_per_sec);
            self.cov.t_ns = t_ns;
            return;
        };
        if t_ns <= prev_ns {
            self.counters.gyro_out_of_order += 1;
            return;
        }
        let dt_secs = (t_ns - prev_ns) as f64 * 1e-9;
        self.t_ns = Some(t_ns);
        self.counters.gyro_samples += 1;
        let omega = self.corrected_rate(rate_rad_per_sec);
        self.rate = omega;
        if let Some(range) = self.cfg.gyro_range_rad_per_sec
            && rate_rad_per_sec.amax() >= SATURATED * range
        {
            // The true rate may be anything beyond the range: integrating the clipped one
            // would show a wrong attitude with a small 1σ.
            self.counters.gyro_saturated += 1;
            self.break_gyro();
            return;
        }
        if dt_secs > self.cfg.max_gyro_gap_secs {
            self.counters.gyro_gaps += 1;
            self.break_gyro();
            return;
        }
        if self.cfg.adaptive_noise {
            self.white.push(rate_rad_per_sec, dt_secs);
        }
        let calibrated = self
            .delay_tracker
            .is_some()
            .then(|| self.calibrated_rate(rate_rad_per_sec));
        if let (Some(tracker), Some(calibrated)) = (&mut self.delay_tracker, calibrated)
            && tracker.push(t_ns, &calibrated, dt_secs)
            && let Some((delay, sigma)) =
                tracker.better_than(self.delay_secs, self.consecutive_rejections > 0)
        {
            self.delay_secs = delay;
            // A rough estimate weighs the fixes better than a wrong delay, but the display
            // is carried forward only by a gyro lag known to 10 ms.
            if sigma <= delay_tracker::ESTIMATE_SIGMA_SECS {
                self.lead_secs = lead_secs(&self.cfg, delay);
            }
        }
        match &mut self.att {
            Attitude::Euler(e) => {
                let f = euler_rate_matrix(e[1], e[2]);
                let next = *e + f * omega * dt_secs;
                if next.iter().all(|x| x.is_finite()) {
                    *e = next;
                } else {
                    // Equation (5) divides by cos θ: at ±90° pitch the paper's form breaks.
                    self.failed = true;
                }
            }
            Attitude::Quat(q) => {
                // Renormalising only every 64 steps keeps the step's dependent arithmetic
                // short; the norm moves by about 1e-16 a step in between.
                let step = step_unrenormalized(q, &(omega * dt_secs));
                let next = if self.counters.gyro_samples.is_multiple_of(RENORMALIZE_EVERY) {
                    renormalized(&step)
                } else {
                    step
                };
                *q = next;
                self.history.push((t_ns, next));
                if let Some(rm) = &mut self.gyro_map {
                    rm.accumulate(
                        &next,
                        &(rate_rad_per_sec - self.bias - self.thermal_bias - self.g_bias),
                        &self.force_off_level.unwrap_or_default(),
                        dt_secs,
                    );
                }
            }
        }
        if self.initialized {
            // Keep the closed-form covariance step short while no fix folds it in.
            if !self.cov.steady && secs_between(t_ns, self.cov.t_ns) >= 1.0 {
                self.fold_covariance(t_ns);
            }
            self.update_coast_failure(t_ns);
        }
    }

    /// The gyro's motion is no longer known (a gap, a saturated sample): `failed`, and
    /// nothing integrated before it is joined to what comes after.
    fn break_gyro(&mut self) {
        self.failed = true;
        self.history.clear();
        self.white.break_gyro();
        if let Some(tracker) = &mut self.delay_tracker {
            tracker.break_gyro();
        }
    }

    /// Measurement update from one GPS attitude fix stamped `t_ns`.
    ///
    /// # Errors
    /// A [`Rejection`] saying why the fix was not fused; it is also counted.
    pub fn correct(&mut self, t_ns: u64, fix: &GpsAttitude) -> Result<Correction, Rejection> {
        if let Some(tracker) = &mut self.delay_tracker
            && fix.valid
            && fix.attitude.is_finite()
        {
            // Gated or not: a wrong delay is what gets good fixes gated.
            tracker.fix(t_ns, fix.attitude.to_quaternion());
        }
        let t_ns = self.described_ns(t_ns);
        let sigma_ok = fix
            .sigma_rad
            .is_none_or(|s| s.iter().all(|x| x.is_finite() && *x > 0.0))
            && fix
                .slow_sigma_rad
                .is_none_or(|s| s.iter().all(|x| x.is_finite() && *x >= 0.0));
        self.admit(t_ns, fix.valid, fix.attitude.is_finite() && sigma_ok)?;
        // One stamped at the same instant as the previous counts too: a port's buffer read
        // at once (after a suspend) stamps its lines alike, and each fused as a fix of that
        // instant would pull the estimate toward itself.
        if let Some(prev) = self.last_fix_ns
            && t_ns >= prev
        {
            let since_secs = secs_between(t_ns, prev);
            if since_secs < self.cfg.min_fix_interval_secs {
                self.counters.gps_too_frequent += 1;
                return Err(Rejection::TooFrequent { since_secs });
            }
        }
        self.last_fix_ns = Some(t_ns);
        let design_r = self.cfg.noise.gps_covariance_euler();
        let r_euler = match fix.sigma_rad {
            Some(s) => Matrix3::from_diagonal(&Vector3::from(s).map(|x| x * x)),
            None => design_r,
        };
        if let (Some(slow), Some(sigma)) = (&mut self.slow, fix.slow_sigma_rad) {
            slow.set_sigma(sigma);
        }
        if !self.initialized || self.failed {
            self.slow_var = self.fix_slow_var(fix);
            return Ok(self.reset_to(t_ns, fix, &r_euler));
        }
        let delay_r = self.delay_covariance();
        let r = self.measurement_covariance(&r_euler) + delay_r;
        // Prior covariance at the fix: the steady state when on schedule, else propagated
        // (the slow-error states' estimate with it, before the fix is compared with it).
        let on_schedule = self.on_schedule(t_ns, fix.sigma_rad.is_some(), &r_euler, &delay_r);
        self.fold_for_fix(t_ns, on_schedule);
        let (innovation, body_from_euler) = self.fix_innovation(t_ns, &fix.attitude);
        let s = if on_schedule {
            self.steady_prior_attitude + r
        } else {
            let extra = match (&self.slow, &body_from_euler) {
                (Some(slow), Some(w)) => slow.innovation_covariance(w),
                _ => Matrix3::zeros(),
            };
            self.cov.p.fixed_view::<3, 3>(0, 0) + extra + r
        };
        let s_inv = self.innovation_inverse(&s)?;
        let nis = (innovation.transpose() * s_inv * innovation)[(0, 0)];
        self.weigh_evidence(nis, &innovation, &s);
        // A NaN test ratio fails the gate too; a fix beyond it may still be fused, the
        // covariance widened on its evidence.
        let passes = nis <= self.cfg.gate_chi2;
        let (on_schedule, s_inv, nis) = if self.cfg.gating && !passes {
            match self.widen(t_ns, on_schedule, &innovation, &r) {
                Some((s_inv, nis)) => (false, s_inv, nis),
                None => return self.reject(t_ns, fix, &innovation, &r, &r_euler, nis),
            }
        } else {
            (on_schedule, s_inv, nis)
        };
        self.turned_since_fused = 0.0;
        self.consecutive_rejections = 0;
        self.last_rejected_innovation = None;

        if on_schedule {
            // The paper's constant-gain update; the covariance stays the steady state.
            self.apply(&(self.steady.gain * innovation));
            self.cov.t_ns = t_ns;
            self.cov.q_at_t = self.quaternion();
            self.aided_ns = [Some(t_ns); 3];
            self.slow_var = self.fix_slow_var(fix);
            self.counters.gps_accepted += 1;
            return Ok(Correction::Constant { nis });
        }
        if self.gyro_map.is_some() || self.slow.is_some() {
            let m = rate_map::Measurement {
                h3: Matrix3::identity(),
                z: innovation,
                r,
                s_inv,
            };
            self.update_attitude(&m, &body_from_euler.unwrap_or_else(Matrix3::zeros));
            return Ok(self.accepted(t_ns, fix, &r_euler, Correction::Kalman { nis }));
        }
        let prior = self.cov.p;
        let (k, correction): (Matrix6x3, Correction) = if self.cfg.time_varying_gain {
            (
                prior.fixed_columns::<3>(0) * s_inv,
                Correction::Kalman { nis },
            )
        } else {
            (self.steady.gain, Correction::Constant { nis })
        };
        self.apply(&(k * innovation));
        // Joseph form: valid for the constant gain as well as the Kalman gain.
        let ikh = Matrix6::identity() - k * gain::measurement_matrix();
        let post = ikh * prior * ikh.transpose() + k * r * k.transpose();
        self.cov.p = (post + post.transpose()) * 0.5;
        Ok(self.accepted(t_ns, fix, &r_euler, correction))
    }

    /// The inverse of an innovation covariance `s`. One that cannot be inverted, or with
    /// anything not finite, weighs nothing: refused (counted), never a test ratio of 0 that
    /// passes any gate.
    fn innovation_inverse<const K: usize>(
        &mut self,
        s: &nalgebra::SMatrix<f64, K, K>,
    ) -> Result<nalgebra::SMatrix<f64, K, K>, Rejection> {
        s.try_inverse()
            .filter(|m| s.iter().chain(m.iter()).all(|x| x.is_finite()))
            .ok_or_else(|| {
                self.counters.gps_unusable += 1;
                Rejection::Singular
            })
    }

    /// Whether a full fix stamped `t_ns` finds the covariance at the designed steady state:
    /// no states beyond the design's, not turned much, one fix interval since the last
    /// (within a quarter), the fix's noise (`r_euler`, its own when `own_sigma`) and the
    /// delay's share (`delay_r`) within 10 % of the design's.
    fn on_schedule(
        &self,
        t_ns: u64,
        own_sigma: bool,
        r_euler: &Matrix3<f64>,
        delay_r: &Matrix3<f64>,
    ) -> bool {
        let design_r = self.cfg.noise.gps_covariance_euler();
        let since = secs_between(t_ns, self.cov.t_ns);
        let t = self.steady.interval_secs;
        self.cov.steady
            && self.gyro_map.is_none()
            && self.slow.is_none()
            && !self.turned_much()
            && (since - t).abs() <= 0.25 * t
            && (!own_sigma || (r_euler - design_r).norm() <= 0.1 * design_r.norm())
            && delay_r.norm() <= 0.1 * design_r.norm()
    }

    /// A full fix's innovation in the error frame and, with the slow-error states, `W` at
    /// the fix (the fix is then expected to read their estimate too: `W ĉ` is taken off).
    fn fix_innovation(&self, t_ns: u64, fix: &Euler) -> (Vector3<f64>, Option<Matrix3<f64>>) {
        let innovation = self.innovation(t_ns, fix);
        match &self.slow {
            Some(slow) => {
                let w = self.body_from_euler();
                (innovation - slow.expected(&w), Some(w))
            }
            None => (innovation, None),
        }
    }

    /// The Kalman update of the whole state (with the rate-map or the slow-error states, if
    /// any) by a measurement `m` of the attitude, whose rows `hc` read the slow error (`W`
    /// for a full fix; zero for a partial one, which does not carry it, though the update
    /// moves the states through their correlation with the attitude).
    fn update_attitude<const K: usize>(
        &mut self,
        m: &rate_map::Measurement<K>,
        hc: &nalgebra::SMatrix<f64, K, 3>,
    ) {
        let (dx, p) = match (&mut self.gyro_map, &mut self.slow) {
            (Some(rm), Some(slow)) => rm.update_with_slow_error(&self.cov.p, slow, m, hc),
            (Some(rm), None) => rm.update(&self.cov.p, m),
            (None, Some(slow)) => slow.update(
                &self.cov.p,
                &slow_error::Measurement {
                    h3: m.h3,
                    hc: *hc,
                    z: m.z,
                },
                &m.s_inv,
            ),
            (None, None) => rate_map::update_6(&self.cov.p, m),
        };
        self.apply(&dx);
        self.cov.p = p;
    }

    /// After a fix's update: the covariance's time, convergence, the axes aided, counts.
    fn accepted(
        &mut self,
        t_ns: u64,
        fix: &GpsAttitude,
        r_euler: &Matrix3<f64>,
        correction: Correction,
    ) -> Correction {
        let design_r = self.cfg.noise.gps_covariance_euler();
        let r_euler = *r_euler;
        self.cov.t_ns = t_ns;
        self.cov.q_at_t = self.quaternion();
        // Converged once the covariance is near the steady state of the fixes' own noise:
        // the designed one, or — a receiver reporting a 1σ of its own that differs from the
        // design — the one designed for that 1σ (else such fixes would never let the filter
        // leave `aligning`). Only the designed steady state switches to the constant gain.
        let design_fix = fix
            .sigma_rad
            .is_none_or(|_| (r_euler - design_r).norm() <= 0.1 * design_r.norm());
        if design_fix {
            if self.near_steady_state(&self.steady.posterior) {
                self.convergence = Convergence::Converged;
                // The designed steady state has no rate-map or slow-error states: with
                // them, the Kalman gain goes on.
                if self.gyro_map.is_none() && self.slow.is_none() {
                    self.cov.steady = true;
                    self.cov.p = self.steady.posterior;
                }
            } else if self.cfg.has_motion_noise() {
                // In motion the attitude's own variance is the motion noise's, which the
                // design knows nothing of: converged once the biases are. Known as well as
                // the motion itself lets a coast be known, the estimate is `aided` without
                // claiming more (a reset still needs only a few agreeing fixes).
                if self.biases_known(false) {
                    self.convergence = Convergence::Converged;
                } else if self.biases_known(true) {
                    self.convergence = self.convergence.max(Convergence::AidedInMotion);
                }
            }
        } else if let Some(target) = fix.sigma_rad.and_then(|s| self.steady_posterior_for(s))
            && self.near_steady_state(&target)
        {
            self.convergence = Convergence::Converged;
        }
        self.aided_ns = [Some(t_ns); 3];
        self.slow_var = self.fix_slow_var(fix);
        self.counters.gps_accepted += 1;
        correction
    }

    /// The gyro's temperature now, °C: with [`Config::temperature`], the samples from here
    /// on are corrected by the fit's bias at it. A temperature that is not a finite number
    /// is ignored (the last good one stands).
    pub fn set_temperature(&mut self, temp_c: f64) {
        if let Some(model) = self.cfg.temperature
            && temp_c.is_finite()
        {
            self.thermal_bias = Vector3::from(model.bias_at(temp_c));
        }
    }

    /// The specific force now, m/s² in body axes (the accelerometer): with
    /// [`Config::g_sensitivity`], the samples from here on are corrected by the model's bias
    /// at it. A value that is not finite is ignored (the last good one stands).
    pub fn set_specific_force(&mut self, f_mps2: [f64; 3]) {
        if !f_mps2.iter().all(|x| x.is_finite()) {
            return;
        }
        if let Some(model) = self.cfg.g_sensitivity {
            self.g_bias = Vector3::from(model.bias_at(f_mps2));
        }
        self.force_off_level = Some(Vector3::new(
            f_mps2[0],
            f_mps2[1],
            f_mps2[2] + crate::STANDARD_GRAVITY_MPS2,
        ));
    }

    /// A gyro sample's rate less the bias estimate (with the temperature's part), and the
    /// rate-map estimate with its states.
    fn corrected_rate(&self, rate: &Vector3<f64>) -> Vector3<f64> {
        self.calibrated_rate(&(rate - self.bias))
    }

    /// The gyro's rate with its calibrations (temperature, g-sensitivity, rate map) but
    /// not the estimated bias: what the delay tracker compares with the fixes.
    fn calibrated_rate(&self, rate: &Vector3<f64>) -> Vector3<f64> {
        let r = rate - self.thermal_bias - self.g_bias;
        match &self.gyro_map {
            Some(rm) => rm.corrected(&r, &self.force_off_level.unwrap_or_default()),
            None => r,
        }
    }

    /// The instant a fix stamped `t_ns` describes ([`Ahrs::gps_delay_secs`] earlier; a
    /// negative delay, a gyro later than the fixes, later).
    pub(crate) fn described_ns(&self, t_ns: u64) -> u64 {
        let d = (self.delay_secs * 1e9).round();
        if d >= 0.0 {
            t_ns.saturating_sub(d as u64)
        } else {
            t_ns.saturating_add((-d) as u64)
        }
    }

    /// The checks every fix passes first: the receiver's flag, finite values, a gyro time
    /// close enough to the fix's.
    fn admit(&mut self, t_ns: u64, valid: bool, finite: bool) -> Result<(), Rejection> {
        if !valid {
            self.counters.gps_invalid += 1;
            return Err(Rejection::Invalid);
        }
        if !finite {
            self.counters.gps_non_finite += 1;
            return Err(Rejection::NonFinite);
        }
        let Some(now_ns) = self.t_ns else {
            return Err(Rejection::NoGyro);
        };
        let age_secs = secs_between(t_ns, now_ns);
        if age_secs > self.cfg.max_gyro_gap_secs {
            // Fixes keep coming but the gyro has gone quiet: stale gyro data.
            self.failed = true;
        }
        if age_secs > self.cfg.max_gyro_gap_secs || age_secs.abs() > self.cfg.max_gps_age_secs {
            self.counters.gps_stale += 1;
            return Err(Rejection::Stale { age_secs });
        }
        Ok(())
    }

    /// What a full fix's test ratio says, before the gate: the noise adapted to it (with
    /// [`Config::adaptive_noise`]), and the angle turned since the previous fix counted
    /// for [`Ahrs::widen`].
    fn weigh_evidence(&mut self, nis: f64, innovation: &Vector3<f64>, s: &Matrix3<f64>) {
        if self.cfg.adaptive_noise {
            // Judged on the motion noise at the model's level: as the level steps down, the
            // fixes it fills must not pass to the gyro's rule.
            if self.splits_motion_level()
                && self.fix_motion_var.sum() / self.motion_level >= AXIS_MOTION_SHARE * s.trace()
            {
                self.adapt_motion_level(nis);
            } else {
                self.adapt_noise(nis);
            }
            if self.adapts_motion_axes() {
                self.adapt_motion_axes(innovation, s);
            }
        }
        if !self.may_widen() {
            return;
        }
        let now = self.quaternion();
        if let Some(prev) = self.q_at_last_fix {
            self.turned_since_fused += rotation_vector(&(prev.inverse() * now)).norm();
        }
        self.q_at_last_fix = Some(now);
    }

    /// Whether [`Ahrs::widen`] can act in this filter at all.
    fn may_widen(&self) -> bool {
        self.cfg.widen_on_evidence
            && self.cfg.adaptive_noise
            && self.gyro_map.is_none()
            && self.slow.is_none()
            && self.frame == ErrorFrame::Body
    }

    /// A fix beyond the gate, the second or later in a row (adapting the noise), while the
    /// body has turned: the filter's covariance widened by the fading factor the
    /// innovation asks for (`λ = (zᵀz − tr R) / tr P_aa`, at least 1), bounded by what a
    /// gyro can err by in that turn (`P_aa`'s trace grows by at most `3·(κ θ)²`, `θ` the
    /// angle turned since the latest fused fix, `κ` = [`WIDEN_PER_RAD_TURNED`]). If the fix
    /// then passes the gate, and the run's first fix beyond it would have passed so
    /// widened too (a gyro error grows; a wrong fix jumps), the widened covariance stands
    /// and its inverse innovation covariance and NIS are returned; else nothing changes.
    fn widen(
        &mut self,
        t_ns: u64,
        on_schedule: bool,
        innovation: &Vector3<f64>,
        r: &Matrix3<f64>,
    ) -> Option<(Matrix3<f64>, f64)> {
        if !self.may_widen() {
            return None;
        }
        if on_schedule {
            self.fold_covariance(t_ns);
        }
        let widened = self.widened(innovation, r);
        if self.nis_beyond_gate < 2 {
            // The run's first fix beyond the gate: a gyro error grows into it, a wrong fix
            // jumps to it. Only a run whose first fix the turn explains is widened.
            self.run_explained = widened.is_some();
            return None;
        }
        let (lambda, s_inv, nis) = widened.filter(|_| self.run_explained)?;
        self.cov.p *= lambda;
        self.cov.steady = false;
        self.counters.gps_widened += 1;
        Some((s_inv, nis))
    }

    /// The fading factor for `innovation` (noise `r`) within the turn's budget (see
    /// [`Ahrs::widen`]), and the inverse innovation covariance and NIS with it, if the fix
    /// then passes the gate.
    fn widened(
        &self,
        innovation: &Vector3<f64>,
        r: &Matrix3<f64>,
    ) -> Option<(f64, Matrix3<f64>, f64)> {
        let budget = WIDEN_PER_RAD_TURNED * self.turned_since_fused;
        let a = self.cov.p.fixed_view::<3, 3>(0, 0).into_owned();
        let tr = a.trace();
        if budget.is_nan() || budget <= 0.0 || tr.is_nan() || tr <= 0.0 {
            return None;
        }
        let most = 1.0 + 3.0 * budget * budget / tr;
        let lambda = ((innovation.norm_squared() - r.trace()) / tr).clamp(1.0, most);
        let s_inv = (a * lambda + r).try_inverse()?;
        let nis = (innovation.transpose() * s_inv * innovation)[(0, 0)];
        (nis <= self.cfg.gate_chi2).then_some((lambda, s_inv, nis))
    }

    /// A fix that failed the gate: counted, and a reset once enough agreeing ones came.
    fn reject(
        &mut self,
        t_ns: u64,
        fix: &GpsAttitude,
        innovation: &Vector3<f64>,
        r: &Matrix3<f64>,
        r_euler: &Matrix3<f64>,
        nis: f64,
    ) -> Result<Correction, Rejection> {
        self.counters.gps_gated += 1;
        // Count only rejections that agree with the previous one: a persistent offset.
        let agrees = self.last_rejected_innovation.is_some_and(|prev| {
            let d = innovation - prev;
            let two_r_inv = (r * 2.0).try_inverse().unwrap_or_else(Matrix3::zeros);
            (d.transpose() * two_r_inv * d)[(0, 0)] <= self.cfg.gate_chi2
        });
        self.consecutive_rejections = if agrees {
            self.consecutive_rejections + 1
        } else {
            1
        };
        self.last_rejected_innovation = Some(*innovation);
        if self.cov.steady {
            // The steady state assumed this fix: from now on propagate honestly.
            self.fold_covariance(t_ns);
        }
        // Just reset (from `failed`, or onto a persistent offset), the attitude rests on
        // one fix, which may have been stale or wrong: three that agree outweigh it.
        let settled = self.convergence == Convergence::Converged
            && self.counters.gps_accepted - self.accepted_at_reset >= SETTLED_AFTER_FIXES;
        let limit = if settled {
            self.cfg.reset_after_rejections
        } else {
            self.cfg.reset_after_rejections.min(3)
        };
        if limit > 0 && self.consecutive_rejections >= limit {
            return Ok(self.reset_to(t_ns, fix, r_euler));
        }
        Err(Rejection::Gated { nis })
    }

    /// The current attitude, biases, mode and 1σ.
    #[must_use]
    pub fn estimate(&self) -> Estimate {
        let (attitude, var, heading_rate) = self.euler_and_variance();
        let mode = self.mode();
        // Written out, not `[0, 1, 2].map(…)`: this runs once per gyro sample.
        let sigma_rad = if self.initialized {
            let v = &self.slow_var;
            sigma_of([var[0] + v[0], var[1] + v[1], var[2] + v[2]])
        } else {
            [PI, FRAC_PI_2, PI]
        };
        let coast_secs = match (self.t_ns, self.oldest_aiding_ns()) {
            (Some(now), Some(last)) if self.coasting() => secs_between(now, last),
            _ => 0.0,
        };
        let aided = match self.t_ns {
            Some(now) if self.initialized && !self.failed => {
                let recent = |t: Option<u64>| {
                    t.is_some_and(|t| secs_between(now, t) <= self.cfg.aiding_timeout_secs)
                };
                let [a, b, c] = self.aided_ns;
                [recent(a), recent(b), recent(c)]
            }
            _ => [false; 3],
        };
        Estimate {
            time_ns: self.t_ns,
            attitude,
            bias_rad_per_sec: (self.bias + self.thermal_bias).into(),
            mode,
            sigma_rad,
            coast_secs,
            aided,
            noise_scale: self.cfg.adaptive_noise.then_some(self.noise_scale),
            gyro_scale_error: self.gyro_map.as_ref().map(RateMap::scale),
            gyro_cross_axis: self.gyro_map.as_ref().and_then(RateMap::cross_axis),
            heading_rate_rad_per_sec: heading_rate.filter(|_| self.initialized),
        }
    }

    /// The mode now (see [`Mode`]).
    #[must_use]
    pub fn mode(&self) -> Mode {
        if !self.initialized {
            return Mode::Aligning;
        }
        if self.failed {
            return Mode::Failed;
        }
        if self.coasting() {
            return Mode::Coasting;
        }
        if self.convergence > Convergence::Aligning {
            Mode::Aided
        } else {
            Mode::Aligning
        }
    }

    /// The oldest of the axes' latest aiding times (`None` before the first fix).
    fn oldest_aiding_ns(&self) -> Option<u64> {
        let [a, b, c] = self.aided_ns;
        Some(a?.min(b?).min(c?))
    }

    /// Coasting: some axis has had no aiding for longer than the timeout.
    fn coasting(&self) -> bool {
        match (self.t_ns, self.oldest_aiding_ns()) {
            (Some(now), Some(last)) => secs_between(now, last) > self.cfg.aiding_timeout_secs,
            _ => false,
        }
    }

    fn update_coast_failure(&mut self, now_ns: u64) {
        let Some(last) = self.oldest_aiding_ns() else {
            return;
        };
        let coast_ns = now_ns.saturating_sub(last);
        if coast_ns <= self.aiding_timeout_ns {
            return;
        }
        let coast = coast_ns as f64 * 1e-9;
        if coast > self.cfg.max_coast_secs {
            self.failed = true;
            return;
        }
        // The 1σ grows smoothly: look at it once a second of coasting.
        if now_ns >= self.next_sigma_check_ns {
            self.next_sigma_check_ns = now_ns + 1_000_000_000;
            let sigma = sigma_of(self.euler_and_variance().1);
            if sigma.iter().any(|s| *s > self.cfg.max_sigma_rad) {
                self.failed = true;
            }
        }
    }

    fn quaternion(&self) -> UnitQuaternion<f64> {
        match &self.att {
            Attitude::Euler(e) => Euler {
                yaw_rad: e[0],
                pitch_rad: e[1],
                roll_rad: e[2],
            }
            .to_quaternion(),
            Attitude::Quat(q) => *q,
        }
    }

    /// GPS covariance in the error frame at the current attitude.
    fn measurement_covariance(&self, r_euler: &Matrix3<f64>) -> Matrix3<f64> {
        match self.frame {
            ErrorFrame::Euler => *r_euler,
            ErrorFrame::Body => {
                // W·diag(σ²)·Wᵀ as three rank-one terms: fixes give a 1σ per Euler axis, so
                // their covariance is diagonal.
                let w = self.body_from_euler();
                let (down, pitch_col) = (w.column(0), w.column(1));
                down * down.transpose() * r_euler[(0, 0)]
                    + pitch_col * pitch_col.transpose() * r_euler[(1, 1)]
                    + Vector3::x() * Vector3::x().transpose() * r_euler[(2, 2)]
            }
        }
    }

    /// `W`, the body-frame error of small Euler-angle errors `[ψ, θ, φ]` at the current
    /// attitude (`body_from_euler_rates`), read off the rotation matrix without
    /// trigonometry: the ψ column is the nav down axis in body axes, the θ column
    /// (0, cφ, −sφ), the φ column the body x axis. The identity for the paper's Euler
    /// error.
    fn body_from_euler(&self) -> Matrix3<f64> {
        if self.frame == ErrorFrame::Euler {
            return Matrix3::identity();
        }
        let rot = self.quaternion().to_rotation_matrix();
        let m = rot.matrix();
        let down = Vector3::new(m[(2, 0)], m[(2, 1)], m[(2, 2)]);
        let cos_pitch = m[(2, 1)].hypot(m[(2, 2)]);
        let (cos_roll, sin_roll) = if cos_pitch > 1e-9 {
            (m[(2, 2)] / cos_pitch, m[(2, 1)] / cos_pitch)
        } else {
            (1.0, 0.0)
        };
        Matrix3::from_columns(&[down, Vector3::new(0.0, cos_roll, -sin_roll), Vector3::x()])
    }

    /// What a wrong delay adds to a fix's error, in the error frame: while the delay is
    /// being estimated ([`Config::estimate_delay`]), the fix weighed against the attitude of
    /// the wrong instant is off by the rate times the delay's error. A considered state
    /// (Schmidt): its variance `σ_d²·(Mω)(Mω)ᵀ`, with `M` the rate's map into the error
    /// frame (identity in body axes, the Euler-rate matrix for the paper's form) and `σ_d²`
    /// the squared distance of the delay in use from the tracker's estimate plus that
    /// estimate's variance ([`DELAY_PRIOR_SIGMA_SECS`] before it has one). Told the delay
    /// and not estimating it, nothing.
    fn delay_covariance(&self) -> Matrix3<f64> {
        let Some(tracker) = &self.delay_tracker else {
            return Matrix3::zeros();
        };
        let var = tracker.estimate().map_or(
            DELAY_PRIOR_SIGMA_SECS * DELAY_PRIOR_SIGMA_SECS,
            |(delay, sigma)| (delay - self.delay_secs).powi(2) + sigma * sigma,
        );
        let rate = match &self.att {
            Attitude::Euler(e) => euler_rate_matrix(e[1], e[2]) * self.rate,
            Attitude::Quat(_) => self.rate,
        };
        rate * rate.transpose() * var
    }

    /// Innovation in the error frame: fix minus prediction at the fix's time.
    fn innovation(&self, t_ns: u64, fix: &Euler) -> Vector3<f64> {
        match &self.att {
            Attitude::Euler(e) => Vector3::new(
                wrap_pi(fix.yaw_rad - e[0]),
                fix.pitch_rad - e[1],
                wrap_pi(fix.roll_rad - e[2]),
            ),
            Attitude::Quat(q) => {
                let predicted = self.quaternion_at(t_ns, q);
                rotation_vector(&(predicted.inverse() * fix.to_quaternion()))
            }
        }
    }

    /// Attitude at `t_ns`: extrapolated with the latest rate when the fix leads the gyro;
    /// when it lags, the current attitude moved back by the motion the history recorded
    /// between `t_ns` and now (so corrections since then are kept).
    fn quaternion_at(&self, t_ns: u64, now: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        let now_ns = self.t_ns.unwrap_or(t_ns);
        if t_ns == now_ns {
            return *now;
        }
        if t_ns > now_ns {
            return now * quat_exp(&(self.rate * secs_between(t_ns, now_ns)));
        }
        let Some((last_t, last_q)) = self.history.back() else {
            return now * quat_exp(&(-self.rate * secs_between(now_ns, t_ns)));
        };
        let then = self.recorded_attitude_at(t_ns);
        let back_to_last = now * quat_exp(&(-self.rate * secs_between(now_ns, last_t)));
        back_to_last * (last_q.inverse() * then)
    }

    /// The recorded (uncorrected) attitude at `t_ns`, interpolated between history entries.
    fn recorded_attitude_at(&self, t_ns: u64) -> UnitQuaternion<f64> {
        let idx = self.history.count_at_or_before(t_ns);
        match (
            idx.checked_sub(1).and_then(|i| self.history.get(i)),
            self.history.get(idx),
        ) {
            (Some((t0, q0)), Some((t1, q1))) => {
                let frac = secs_between(t_ns, t0) / secs_between(t1, t0).max(1e-9);
                q0.slerp(&q1, frac.clamp(0.0, 1.0))
            }
            (Some((_, q0)), None) => q0,
            (None, Some((t1, q1))) => q1 * quat_exp(&(-self.rate * secs_between(t1, t_ns))),
            (None, None) => UnitQuaternion::identity(),
        }
    }

    fn apply(&mut self, dx: &Vector6<f64>) {
        let d_att = dx.fixed_rows::<3>(0).into_owned();
        let d_bias = dx.fixed_rows::<3>(3).into_owned();
        match &mut self.att {
            Attitude::Euler(e) => {
                *e += d_att;
                e[0] = wrap_two_pi(e[0]);
                e[2] = wrap_pi(e[2]);
            }
            Attitude::Quat(q) => *q = rotate_by(q, &d_att),
        }
        self.bias += d_bias;
        self.rate -= d_bias;
    }

    /// Sets the attitude from a fix: first fix, recovery from failure, persistent rejection.
    fn reset_to(&mut self, t_ns: u64, fix: &GpsAttitude, r_euler: &Matrix3<f64>) -> Correction {
        let first = !self.initialized;
        self.turned_since_fused = 0.0;
        self.q_at_last_fix = Some(fix.attitude.to_quaternion());
        let e = fix.attitude;
        self.att = match self.cfg.formulation {
            Formulation::Paper => Attitude::Euler(Vector3::new(e.yaw_rad, e.pitch_rad, e.roll_rad)),
            Formulation::Quaternion => Attitude::Quat(e.to_quaternion()),
        };
        self.history.clear();
        let mut p = Matrix6::zeros();
        p.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.measurement_covariance(r_euler));
        let bias_var = if first || self.convergence != Convergence::Converged {
            Vector3::from(self.cfg.noise.gyro_bias_initial_rad_per_sec).map(|s| s * s)
        } else {
            // Keep what was learnt about the biases, but no longer claim steady state.
            let old = if self.cov.steady {
                self.steady.posterior
            } else {
                self.cov.p
            };
            Vector3::new(old[(3, 3)], old[(4, 4)], old[(5, 5)]) * 4.0
        };
        for i in 0..3 {
            p[(3 + i, 3 + i)] = bias_var[i];
        }
        if let Some(rm) = &mut self.gyro_map {
            rm.reset(first);
        }
        let w = self.body_from_euler();
        if let Some(slow) = &mut self.slow {
            let mut p_aa = p.fixed_view_mut::<3, 3>(0, 0);
            p_aa += slow.reset(&w);
        }
        self.cov = Covariance {
            p,
            t_ns,
            q_at_t: self.quaternion(),
            steady: false,
        };
        self.initialized = true;
        self.failed = false;
        self.consecutive_rejections = 0;
        self.last_rejected_innovation = None;
        self.aided_ns = [Some(t_ns); 3];
        self.counters.gps_accepted += 1;
        self.accepted_at_reset = self.counters.gps_accepted;
        if first {
            Correction::Initialized
        } else {
            self.counters.resets += 1;
            Correction::Reset
        }
    }

    /// The covariance of `[attitude; bias]` convergence is judged by: with rate-map states,
    /// given the rate map (the designed steady state knows none: while the aircraft flies
    /// straight a scale error cannot be told from a bias, and the bias's own 1σ stays wider
    /// than the design's until it turns enough).
    fn judged_covariance(&self) -> Matrix6<f64> {
        let p = &self.cov.p;
        match (&self.gyro_map, &self.slow) {
            (Some(rm), Some(slow)) => rm.given_with_slow_error(p, slow),
            (Some(rm), None) => rm.given_rate_map(p),
            (None, Some(slow)) => slow.given(p),
            (None, None) => None,
        }
        .unwrap_or(*p)
    }

    /// A full fix's slow variance per Euler axis to add to the reported 1σ: its own
    /// `slow_sigma_rad` squared, or none when the slow-error states carry the slow part.
    fn fix_slow_var(&self, fix: &GpsAttitude) -> [f64; 3] {
        match fix.slow_sigma_rad {
            Some(s) if self.slow.is_none() => s.map(|x| x * x),
            _ => [0.0; 3],
        }
    }

    /// Every attitude and bias variance within `converged_factor`² of `posterior`'s
    /// ([`Ahrs::judged_covariance`]).
    fn near_steady_state(&self, posterior: &Matrix6<f64>) -> bool {
        let f2 = self.cfg.converged_factor * self.cfg.converged_factor;
        let p = self.judged_covariance();
        (0..6).all(|i| p[(i, i)] <= f2 * posterior[(i, i)])
    }

    /// With [`Config::motion_noise`]: every bias 1σ within `converged_factor` of the
    /// designed steady state's, or small enough that [`KNOWN_BIAS_COAST_SECS`] without
    /// fixes would turn the attitude by less than its 1σ: the designed steady one, or the
    /// one it has now when that is larger (a gyro whose random walk is tiny has a steady
    /// bias 1σ that takes many minutes of motion to reach, long after the attitude is as
    /// good as it gets; in fast motion the motion noise keeps the attitude's 1σ above the
    /// design's, and the bias 1σ stops falling where its share is already the smaller).
    /// `with_motion`: that 1σ plus what the latest interval's motion noise, kept up for the
    /// coast, would add (a box turning all the time, waved by hand: there the bias cannot
    /// be known better than the motion lets it, and a coast would cost the motion's share
    /// anyway).
    fn biases_known(&self, with_motion: bool) -> bool {
        let p = self.judged_covariance();
        let f2 = self.cfg.converged_factor * self.cfg.converged_factor;
        let post = &self.steady.posterior;
        (0..3).all(|i| {
            // What the coast would cost anyway: the attitude's 1σ, and the motion of the
            // latest interval kept up for the coast's length.
            let motion = if with_motion {
                self.motion_var_per_sec[i] * KNOWN_BIAS_COAST_SECS
            } else {
                0.0
            };
            let attitude_var = post[(i, i)].max(p[(i, i)]) + motion;
            let enough = attitude_var / (KNOWN_BIAS_COAST_SECS * KNOWN_BIAS_COAST_SECS);
            p[(3 + i, 3 + i)] <= (f2 * post[(3 + i, 3 + i)]).max(enough)
        })
    }

    /// The steady-state posterior for fixes of 1σ `sigma` (`[yaw, pitch, roll]`, rad),
    /// designed once and kept while the fixes' 1σ stays within 10 % of it.
    fn steady_posterior_for(&mut self, sigma: [f64; 3]) -> Option<Matrix6<f64>> {
        if let Some((s, p)) = &self.fix_steady
            && s.iter().zip(&sigma).all(|(a, b)| (a - b).abs() <= 0.1 * a)
        {
            return Some(*p);
        }
        let noise = NoiseModel {
            gps_sigma_rad: sigma,
            ..self.noise
        };
        let posterior = gain::design(&noise, self.frame).ok()?.posterior;
        self.fix_steady = Some((sigma, posterior));
        Some(posterior)
    }

    /// [`Config::adaptive_noise`]: one fix's NIS into the running mean, and a step of the
    /// noise scale when the mean is out of its band. The fix itself is then weighed as the
    /// gain stood (the step acts from the next one on).
    ///
    /// With the g-sensitivity states, once an accelerometer has fed them, the fixes may
    /// raise the noise but not lower it below the profile's (the factor stays ≥ 1): the
    /// rule's step down stands in for errors in motion that those states, with the rate
    /// map's, now model, and it made the filter too sure of itself. Measured on the
    /// `--realistic` 20-minute flight (`--misalignment-states --g-sensitivity-states`,
    /// seeds 1–2): with the whole rule the pitch 1σ held the truth 46 and 49 % of the time
    /// (it stepped the noise down to 0.07 of the profile's), with its step up alone 70 and
    /// 74 %; leaving the fixes out altogether was as good there but too sure on BROAD's real
    /// IMU (23–34 % inside 1σ), where errors no state models remain. (With no specific
    /// force the states learn nothing and the whole rule stays.)
    fn adapt_noise(&mut self, nis: f64) {
        let ratio = self.nis_ratio(nis);
        self.nis_mean += (ratio - self.nis_mean) / NIS_WINDOW_FIXES;
        let least = if self.force_off_level.is_some()
            && self.gyro_map.as_ref().is_some_and(RateMap::has_g)
        {
            1.0
        } else {
            NOISE_SCALE_MIN
        };
        let stepped = band_step(self.nis_mean).filter(|step| {
            if *step > 1.0 {
                self.nis_factor < NOISE_SCALE_MAX
            } else {
                self.nis_factor > least
            }
        });
        let factor = stepped
            .map_or(self.nis_factor, |step| self.nis_factor * step)
            .clamp(least, NOISE_SCALE_MAX);
        // The gyro's own white noise against the profile's, times what the fixes say.
        let white = self.white.density_squared().map_or(1.0, |d2| {
            let arw = &self.cfg.noise.gyro_arw_rad_per_sqrt_sec;
            let profile = arw.iter().map(|n| n * n).sum::<f64>() / 3.0;
            if profile > 0.0 { d2 / profile } else { 1.0 }
        });
        let scale = (white * factor).clamp(NOISE_SCALE_MIN, NOISE_SCALE_MAX);
        // The random walk and the motion noise, of which the samples say nothing directly:
        // a gyro noisier than its profile is taken as worse in them too (as the simulator's
        // noisier gyro is); a quieter one is not taken as better.
        let walk = (white.max(1.0) * factor).clamp(NOISE_SCALE_MIN, NOISE_SCALE_MAX);
        // Designed again on a step, or once the measured noise has moved the scale by
        // more than half a step.
        if stepped.is_none() && (scale / self.noise_scale).ln().abs() < 0.5 * NOISE_STEP.ln() {
            return;
        }
        let noise = self
            .cfg
            .noise
            .with_gyro_scaled(walk.sqrt())
            .with_white_noise_scaled((scale / walk).sqrt());
        // A scale the design cannot take is not taken.
        let Ok(steady) = gain::design(&noise, self.frame) else {
            return;
        };
        self.noise_scale = scale;
        // With the level apart, a gyro level the fixes at rest raised (a leak in slow turns)
        // must not reach the motion noise: it drove the motion level down to its bound.
        if !self.splits_motion_level() {
            self.motion_level = walk;
        }
        self.nis_factor = factor;
        self.noise = noise;
        self.rrw = noise.design_rrw();
        self.steady = steady;
        self.steady_prior_attitude = steady.prior.fixed_view::<3, 3>(0, 0).into_owned();
        self.fix_steady = None;
        // The steady state was the old design's: propagate honestly from here.
        self.cov.steady = false;
    }

    /// A full fix's NIS per degree of freedom as the running means count it, and the run of
    /// fixes beyond the gate counted. A fix beyond the gate counts as the gate: alone, it
    /// says that it or the filter is off, not by how much (a wrong integer is 5–10° off
    /// and would count as its thousands). Two or more in a row say the filter is: from the
    /// second, each counts as up to 25.
    fn nis_ratio(&mut self, nis: f64) -> f64 {
        let per_dof = if nis.is_finite() {
            nis / 3.0
        } else {
            f64::INFINITY
        };
        let gate = self.cfg.gate_chi2 / 3.0;
        self.nis_beyond_gate = if per_dof > gate {
            self.nis_beyond_gate.saturating_add(1)
        } else {
            0
        };
        per_dof.min(self.nis_ratio_most())
    }

    /// The most one fix counts as in the NIS's means, per degree of freedom: the gate
    /// alone, 25 from the second fix in a row beyond it (see [`Ahrs::adapt_noise`]).
    fn nis_ratio_most(&self) -> f64 {
        if self.nis_beyond_gate >= 2 {
            NIS_RATIO_MAX
        } else {
            (self.cfg.gate_chi2 / 3.0).min(NIS_RATIO_MAX)
        }
    }

    /// Whether [`Config::motion_level_apart`] acts in this filter: adapting, with a motion
    /// noise, in the body frame, with no rate-map or slow-error states (whose learning
    /// changes what the fixes in motion say, as for `widen`).
    fn splits_motion_level(&self) -> bool {
        self.cfg.adaptive_noise
            && self.cfg.motion_level_apart
            && self.cfg.has_motion_noise()
            && self.frame == ErrorFrame::Body
            && self.gyro_map.is_none()
            && self.slow.is_none()
    }

    /// [`Config::motion_level_apart`]: a fix the motion noise fills (at least a quarter of
    /// `tr S` since the previous fix) into the motion noise's own running NIS mean, and a
    /// step of its level as [`Ahrs::adapt_noise`] steps the gyro's (the same band, window
    /// and steps, within the same bounds). The level acts on the next folds' motion
    /// noise; no gain is designed again (the steady state holds no motion noise).
    fn adapt_motion_level(&mut self, nis: f64) {
        let ratio = self.nis_ratio(nis);
        self.motion_nis_mean += (ratio - self.motion_nis_mean) / NIS_WINDOW_FIXES;
        let step = band_step(self.motion_nis_mean).unwrap_or(1.0);
        self.motion_level = (self.motion_level * step).clamp(NOISE_SCALE_MIN, NOISE_SCALE_MAX);
    }

    /// With [`Config::motion_level_apart`] acting, the motion noise's variance factor (1:
    /// the model's; the gyro's random-walk scale is not in it); `None` when it does not act.
    #[must_use]
    pub fn motion_level(&self) -> Option<f64> {
        self.splits_motion_level().then_some(self.motion_level)
    }

    /// Whether [`Config::adaptive_motion_axes`] acts in this filter: adapting, with a
    /// motion noise, in the body frame.
    fn adapts_motion_axes(&self) -> bool {
        self.cfg.adaptive_noise
            && self.cfg.adaptive_motion_axes
            && self.cfg.has_motion_noise()
            && self.frame == ErrorFrame::Body
    }

    /// [`Config::adaptive_motion_axes`]: on each axis where the motion noise since the
    /// previous fix is a real share of `Sᵢᵢ`, this fix's `νᵢ²/Sᵢᵢ` into the axis' running
    /// mean (counted at most as the NIS's mean counts a fix), and a step of the axis'
    /// motion-noise factor when its mean stands out of the band about the three axes'
    /// median. The innovation and `S` are first turned back to the body's axes halfway
    /// through the interval: a body-frame error turns with the body (`Φ_aa = Rᵀ`), so in
    /// a fast roll a leak that entered on y shows at the fix on z. The median, not the
    /// mean: one axis far out (at its bound) must not push the other two down.
    fn adapt_motion_axes(&mut self, innovation: &Vector3<f64>, s: &Matrix3<f64>) {
        let most = self.nis_ratio_most();
        let h = &self.fix_half_turn;
        let innovation = h * innovation;
        let s = h * s * h.transpose();
        let mut moved = [false; 3];
        for (i, mean) in self.axis_nis.iter_mut().enumerate() {
            let counts = self.fix_motion_var[i] >= AXIS_MOTION_SHARE * s[(i, i)];
            if !counts {
                continue;
            }
            moved[i] = true;
            let r = innovation[i] * innovation[i] / s[(i, i)];
            let r = if r.is_finite() { r.min(most) } else { most };
            *mean += (r - *mean) / AXIS_WINDOW_FIXES;
        }
        let [a, b, c] = self.axis_nis;
        let median = a.max(b).min(a.min(b).max(c));
        if !(median.is_finite() && median > 0.0) {
            return;
        }
        for ((scale, mean), moved) in self.axis_scale.iter_mut().zip(self.axis_nis).zip(moved) {
            if !moved {
                continue;
            }
            let share = mean / median;
            if share > AXIS_BAND {
                *scale *= NOISE_STEP;
            } else if share < 1.0 / AXIS_BAND {
                *scale /= NOISE_STEP;
            }
            *scale = scale.clamp(1.0 / AXIS_SCALE_MAX, AXIS_SCALE_MAX);
        }
    }

    /// With [`Config::adaptive_motion_axes`] acting, the motion noise's variance factor on
    /// each body axis `[x, y, z]` (1: the model's); `None` when it does not act.
    #[must_use]
    pub fn motion_axis_scale(&self) -> Option<[f64; 3]> {
        self.adapts_motion_axes().then(|| self.axis_scale.into())
    }

    /// Attitude-error rate map at the current attitude.
    fn rate_map(&self) -> Matrix3<f64> {
        match &self.att {
            Attitude::Euler(e) => euler_rate_matrix(e[1], e[2]),
            Attitude::Quat(_) => Matrix3::identity(),
        }
    }

    /// At a fix off the steady state's schedule, the covariance folded to it (and the
    /// motion noise that fold added kept for [`Ahrs::adapt_motion_axes`], with half the
    /// turn it covered); on schedule, nothing (and no motion noise to weigh).
    fn fold_for_fix(&mut self, t_ns: u64, on_schedule: bool) {
        if on_schedule {
            self.fix_motion_var = Vector3::zeros();
            return;
        }
        let start = self.cov.q_at_t;
        self.fix_motion_var = self.fold_covariance(t_ns);
        if self.adapts_motion_axes() {
            let turned = rotation_vector(&(start.inverse() * self.quaternion()));
            self.fix_half_turn = quat_exp(&(turned * 0.5)).to_rotation_matrix().into_inner();
        }
    }

    /// Propagates the covariance from its time to `t_ns` in closed form; the motion
    /// noise's variances it added, rad².
    fn fold_covariance(&mut self, t_ns: u64) -> Vector3<f64> {
        let dt = secs_between(t_ns, self.cov.t_ns);
        if dt <= 0.0 {
            self.cov.steady = false;
            return Vector3::zeros();
        }
        let m = self.rate_map();
        let (mut phi, mut q) = discrete_model(&self.noise, &self.rrw, &m, dt);
        let now = self.quaternion();
        let mut motion_var = Vector3::zeros();
        if let Some(qm) = self.motion_covariance(&now) {
            motion_var = qm.diagonal();
            let mut q_aa = q.fixed_view_mut::<3, 3>(0, 0);
            q_aa += qm;
        }
        self.motion_var_per_sec = motion_var / dt;
        if self.frame == ErrorFrame::Body {
            // Body-frame error rotates with the body: Φ_aa = Rᵀ over the interval; the bias
            // column uses the mean of the start and end rotations.
            let rot_t = (self.cov.q_at_t.inverse() * now)
                .to_rotation_matrix()
                .matrix()
                .transpose();
            phi.fixed_view_mut::<3, 3>(0, 0).copy_from(&rot_t);
            let mean = (Matrix3::identity() + rot_t) * (-0.5 * dt);
            phi.fixed_view_mut::<3, 3>(0, 3).copy_from(&mean);
            self.cov.q_at_t = now;
        }
        if let Some(rm) = &mut self.gyro_map {
            if let Some(slow) = &mut self.slow {
                // Before the rate map's fold starts its running integral again.
                let through_e = rm.fold_slow_error(&now, slow.decay(dt));
                slow.fold(&phi, &through_e, dt);
            }
            self.cov.p = rm.fold(&self.cov.p, &phi, &q, &now, dt);
        } else {
            if let Some(slow) = &mut self.slow {
                slow.fold(&phi, &Matrix3::zeros(), dt);
            }
            let p = phi * self.cov.p * phi.transpose() + q;
            self.cov.p = (p + p.transpose()) * 0.5;
        }
        self.cov.t_ns = t_ns;
        self.cov.steady = false;
        motion_var
    }

    /// [`Config::motion_noise`]: the attitude covariance the rotation from the
    /// covariance's time to `now` adds (body axes); `None` when it adds none.
    fn motion_covariance(&self, now: &UnitQuaternion<f64>) -> Option<Matrix3<f64>> {
        if !self.cfg.has_motion_noise() || self.frame != ErrorFrame::Body {
            return None;
        }
        let turned = rotation_vector(&(self.cov.q_at_t.inverse() * now));
        let sq = turned.map(|x| x * x);
        let total = sq.sum();
        // Axis i errs by Σ_j E_ij Δθ_j: the terms rate-map states estimate are left out.
        // The mounting angles are the couplings' skew part, half of each one's variance:
        // their symmetric half is left. As variances over `motion_noise`'s, which `var`
        // puts back.
        let states = self.gyro_map.as_ref().map(RateMap::cross_axis_states);
        let cross = match states {
            None | Some(CrossAxis::None) => Vector3::repeat(total) - sq,
            Some(CrossAxis::Mounting) => (Vector3::repeat(total) - sq) * 0.5,
            Some(CrossAxis::Full) => Vector3::zeros(),
        };
        let c2 = self.cfg.motion_noise * self.cfg.motion_noise;
        // Adapted with the gyro's random walk or its own level (see `motion_level`).
        let level = self.motion_level;
        let var = c2 * level;
        let per_axis = match (self.cfg.motion_noise_own_axis, states) {
            // The scale-factor part apart: the turn about the axis itself at its own 1σ;
            // with rate-map states, what they cannot learn of it (a scale that is not one
            // number: another for a turn one way than the other, or at another rate).
            (Some(o), _) => (cross * c2 + sq * (o * o)).map(|v| v * level),
            (None, None) => Vector3::repeat(total) * var,
            (None, Some(CrossAxis::Full)) => return None,
            (None, Some(_)) => cross * var,
        };
        // 1 on each axis unless `adapt_motion_axes` has stepped it.
        Some(Matrix3::from_diagonal(
            &per_axis.component_mul(&self.axis_scale),
        ))
    }

    /// Turned so much since the covariance's time that the motion noise is more than a
    /// tenth of the designed prior's: the steady state no longer holds.
    fn turned_much(&self) -> bool {
        self.motion_covariance(&self.quaternion())
            .is_some_and(|qm| {
                let prior = self.steady_prior_attitude;
                let least = prior[(0, 0)].min(prior[(1, 1)]).min(prior[(2, 2)]);
                qm.max() > 0.1 * least
            })
    }

    /// The attitude, its variances `[yaw, pitch, roll]` (rad²) and the heading's rate
    /// (rad/s) at the latest gyro time (the attitude carried forward by the gyro's lag,
    /// `lead_secs`), without touching the state. The quaternion's angles and Euler-rate map
    /// come from one rotation matrix, with no trigonometry beyond the angles' own `atan2`s.
    /// Variances, not 1σ: the caller adds the slow states' share before its one square
    /// root.
    #[inline]
    fn euler_and_variance(&self) -> (Euler, [f64; 3], Option<f64>) {
        match &self.att {
            Attitude::Euler(e) => {
                let f = euler_rate_matrix(e[1], e[2]);
                let a = self.attitude_covariance_now(&f, None);
                let lag = self.lead_secs;
                let e = if lag > 0.0 {
                    e + f * self.rate * lag
                } else {
                    *e
                };
                let euler = Euler {
                    yaw_rad: e[0],
                    pitch_rad: e[1],
                    roll_rad: e[2],
                }
                .normalized();
                let heading_rate = (f.row(0) * self.rate)[(0, 0)];
                (
                    euler,
                    [a[(0, 0)], a[(1, 1)], a[(2, 2)]],
                    heading_rate.is_finite().then_some(heading_rate),
                )
            }
            Attitude::Quat(q) => {
                let lag = self.lead_secs;
                let rot = if lag > 0.0 {
                    (q * quat_exp(&(self.rate * lag))).to_rotation_matrix()
                } else {
                    q.to_rotation_matrix()
                };
                let m = rot.matrix();
                // Body-frame error: its Euler-angle variances are the diagonal of F·A·Fᵀ.
                let a = self.attitude_covariance_now(&Matrix3::identity(), Some(q));
                let euler = Euler::from_rotation_matrix(m);
                // Within 1e-7 of straight up or down the entries no longer tell the roll:
                // the angles' trigonometry keeps the pitch row finite there.
                let (cs, cc, ms) = (m[(2, 1)], m[(2, 2)], m[(2, 0)]);
                let c2 = cs * cs + cc * cc;
                let var = if c2 > 1e-14 {
                    euler_variances(&a, cs, cc, ms, c2)
                } else {
                    let f = euler_rate_matrix(euler.pitch_rad, euler.roll_rad);
                    let var = |i: usize| {
                        let row = f.row(i);
                        (row * a * row.transpose())[(0, 0)]
                    };
                    [var(0), var(1), var(2)]
                };
                // ψ̇ = (q sin φ + r cos φ) / cos θ, from the same entries; not near the
                // vertical, where the heading itself is not defined.
                let heading_rate = (c2 > 1e-6).then(|| (cs * self.rate.y + cc * self.rate.z) / c2);
                (euler, var, heading_rate)
            }
        }
    }

    /// The attitude error's covariance at the latest gyro time, in the error frame: the
    /// folded covariance carried over the time since it in closed form. `m` is the
    /// attitude-error rate map ([`Ahrs::rate_map`]; the identity in the body frame), `q`
    /// the attitude for the motion noise (body frame only).
    #[inline]
    fn attitude_covariance_now(
        &self,
        m: &Matrix3<f64>,
        q: Option<&UnitQuaternion<f64>>,
    ) -> Matrix3<f64> {
        let now_ns = self.t_ns.unwrap_or(self.cov.t_ns);
        let tau = secs_between(now_ns, self.cov.t_ns).max(0.0);
        let p = &self.cov.p;
        let p_aa = p.fixed_view::<3, 3>(0, 0);
        let p_ab = p.fixed_view::<3, 3>(0, 3);
        let p_bb = p.fixed_view::<3, 3>(3, 3);
        let growth = Matrix3::from_diagonal(&Vector3::from_fn(|i, _| {
            let n = self.noise.gyro_arw_rad_per_sqrt_sec[i];
            let k = self.rrw[i];
            n * n * tau + k * k * (tau * tau * tau / 3.0)
        }));
        let mut a = if q.is_some() {
            // m = I: no products.
            p_aa - (p_ab + p_ab.transpose()) * tau + p_bb * (tau * tau) + growth
        } else {
            let mpab = p_ab * m.transpose();
            p_aa - (mpab + mpab.transpose()) * tau
                + m * p_bb * m.transpose() * (tau * tau)
                + m * growth * m.transpose()
        };
        if let Some(qm) = q.and_then(|q| self.motion_covariance(q)) {
            a += qm;
        }
        a
    }
}

/// The diagonal of `F·A·Fᵀ` (the Euler angles' variances for a body-frame error covariance
/// `A`, `F` = [`euler_rate_matrix`]) from the rotation matrix's last row, `−sin θ` (`ms`),
/// `cos θ sin φ` (`cs`), `cos θ cos φ` (`cc`), with `c2` = cos² θ: `F`'s rows are
/// `(0, cs, cc)/c2`, `(0, cc, −cs)/√c2` and `(1, 0, 0) − ms·(0, cs, cc)/c2`.
fn euler_variances(a: &Matrix3<f64>, cs: f64, cc: f64, ms: f64, c2: f64) -> [f64; 3] {
    let inv = 1.0 / c2;
    let (f1, f2) = (cs * inv, cc * inv);
    let yaw = f1 * f1 * a[(1, 1)] + 2.0 * f1 * f2 * a[(1, 2)] + f2 * f2 * a[(2, 2)];
    let pitch = (cc * cc * a[(1, 1)] - 2.0 * cs * cc * a[(1, 2)] + cs * cs * a[(2, 2)]) * inv;
    let roll = a[(0, 0)] - 2.0 * ms * (f1 * a[(0, 1)] + f2 * a[(0, 2)]) + ms * ms * yaw;
    [yaw, pitch, roll]
}

/// The step a running NIS mean (per degree of freedom) asks of a noise level, a factor on
/// its variance: above [`NIS_BAND`]'s top one step up, and one more for each doubling of
/// the mean past it (at most four); below its bottom one step down; inside it none.
fn band_step(mean: f64) -> Option<f64> {
    if mean > NIS_BAND.1 {
        let doublings = (mean / NIS_BAND.1).log2().floor().clamp(0.0, 3.0);
        Some(NOISE_STEP.powf(doublings + 1.0))
    } else if mean < NIS_BAND.0 {
        Some(1.0 / NOISE_STEP)
    } else {
        None
    }
}

/// 1σ from variances, each held within its angle's range (and there when not finite).
fn sigma_of(var: [f64; 3]) -> [f64; 3] {
    let one = |v: f64, limit: f64| {
        if v.is_finite() {
            v.max(0.0).sqrt().min(limit)
        } else {
            limit
        }
    };
    [one(var[0], PI), one(var[1], FRAC_PI_2), one(var[2], PI)]
}

/// How far the estimate is carried forward with `delay` the GPS's, s: the gyro's lag, or
/// the lag a negative delay shows when that is larger.
fn lead_secs(cfg: &Config, delay_secs: f64) -> f64 {
    cfg.gyro_lag_secs.max(-delay_secs).max(0.0)
}

#[cfg(test)]
mod gyro_lag_tests {
    use super::Ahrs;
    use crate::attitude::Euler;
    use crate::config::Config;
    use crate::types::Formulation;
    use crate::types::GpsAttitude;
    use nalgebra::Vector3;

    /// A filter's yaw after 1 s turning at 0.5 rad/s about z from a level fix at 0.
    fn yaw_after_turn(formulation: Formulation, gyro_lag_secs: f64, gps_delay_secs: f64) -> f64 {
        let mut f = Ahrs::new(Config {
            formulation,
            gps_delay_secs,
            gyro_lag_secs,
            ..Config::default()
        })
        .unwrap();
        let rate = Vector3::new(0.0, 0.0, 0.5);
        f.propagate(1_000_000_000, &rate);
        let level = GpsAttitude {
            attitude: Euler::from_degrees(0.0, 0.0, 0.0),
            valid: true,
            sigma_rad: None,
            slow_sigma_rad: None,
        };
        f.correct(1_000_000_000, &level).unwrap();
        let mut last = 0.0;
        for k in 1..=100 {
            f.propagate(1_000_000_000 + k * 10_000_000, &rate);
            last = f.estimate().attitude.yaw_rad;
        }
        last
    }

    #[test]
    fn the_estimate_is_carried_forward_by_the_gyro_lag() {
        for formulation in [Formulation::Quaternion, Formulation::Paper] {
            let plain = yaw_after_turn(formulation, 0.0, 0.0);
            assert!((plain - 0.5).abs() < 1e-6, "{formulation:?}: {plain}");
            let lagged = yaw_after_turn(formulation, 0.02, 0.0);
            assert!(
                (lagged - plain - 0.01).abs() < 1e-9,
                "{formulation:?}: {lagged}"
            );
            // A negative delay is a gyro that lags by at least that much; the larger wins.
            let by_delay = yaw_after_turn(formulation, 0.0, -0.01);
            assert!(
                (by_delay - plain - 0.005).abs() < 1e-9,
                "{formulation:?}: {by_delay}"
            );
            let both = yaw_after_turn(formulation, 0.02, -0.01);
            assert!(
                (both - plain - 0.01).abs() < 1e-9,
                "{formulation:?}: {both}"
            );
            // A GPS later than the gyro says nothing of the gyro's own lag.
            let late_gps = yaw_after_turn(formulation, 0.0, 0.06);
            assert!(
                (late_gps - plain).abs() < 1e-9,
                "{formulation:?}: {late_gps}"
            );
        }
    }
}

#[cfg(test)]
mod delay_covariance_tests {
    use super::Ahrs;
    use crate::config::Config;
    use crate::types::Formulation;
    use nalgebra::{Matrix3, Vector3};

    /// Estimating the delay, a fix is weighed with the rate times the delay's 1σ (100 ms
    /// before the tracker has an estimate); told the delay, with nothing more. Level and
    /// turning about z, both forms see the turn rate on the yaw axis alone: body z for the
    /// quaternion, the first Euler angle for the paper's form.
    #[test]
    fn a_fix_carries_the_delays_uncertainty_times_the_rate() {
        let rate = Vector3::new(0.0, 0.0, 0.17);
        for formulation in [Formulation::Quaternion, Formulation::Paper] {
            for estimate_delay in [true, false] {
                let mut f = Ahrs::new(Config {
                    formulation,
                    estimate_delay,
                    ..Config::default()
                })
                .unwrap();
                for k in 1..=100 {
                    f.propagate(k * 10_000_000, &rate);
                }
                let got = f.delay_covariance();
                let mut want = Matrix3::zeros();
                let yaw = match formulation {
                    Formulation::Quaternion => 2,
                    Formulation::Paper => 0,
                };
                if estimate_delay {
                    want[(yaw, yaw)] = (0.1f64 * 0.17).powi(2);
                }
                assert!(
                    (got - want).norm() <= 1e-15,
                    "{formulation:?} {estimate_delay}: {got} against {want}"
                );
            }
        }
    }
}

#[cfg(test)]
mod widen_tests {
    use super::Ahrs;
    use crate::attitude::{Euler, quat_exp};
    use crate::config::Config;
    use crate::types::{Counters, GpsAttitude};
    use crate::{GyroProfile, NoiseModel};
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    fn fix(q: &UnitQuaternion<f64>) -> GpsAttitude {
        GpsAttitude {
            attitude: Euler::from_quaternion(q),
            valid: true,
            sigma_rad: None,
            slow_sigma_rad: None,
        }
    }

    /// 90 s at 100 Hz, turning about z at ±40 °/s (reversing every 4 s) from 20 s to 80 s,
    /// with the gyro's y axis reading 3 % of the z rate (a mounting the model does not
    /// know: `RepoIMU`'s Test04 leaks 5–7 % of 15–20 °/s); exact fixes at 2 Hz, those at
    /// the samples `wrong` 5° off in yaw. The counters, and the largest attitude error
    /// after 20 s, °. The motion noise adapted neither per axis nor in its level apart:
    /// widening weighed alone.
    fn fly(widen: bool, leak: f64, wrong: &[u64]) -> (Counters, f64) {
        let (counters, worst, _, _) = fly_with(widen, false, false, leak, wrong);
        (counters, worst)
    }

    /// [`fly`], adapting the motion noise per axis or not (`axes`), its level apart or not
    /// (`level`); also the share of the samples after 20 s whose pitch error lies inside
    /// the reported pitch 1σ, and the filter at the end.
    fn fly_with(
        widen: bool,
        axes: bool,
        level: bool,
        leak: f64,
        wrong: &[u64],
    ) -> (Counters, f64, f64, Ahrs) {
        let noise: NoiseModel = GyroProfile::Mems.noise_model();
        let mut f = Ahrs::new(Config {
            noise,
            adaptive_noise: true,
            motion_noise: 0.01,
            widen_on_evidence: widen,
            adaptive_motion_axes: axes,
            motion_level_apart: level,
            ..Config::default()
        })
        .unwrap();
        let (mut inside, mut samples) = (0u32, 0u32);
        let leak = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, leak, 0.0, 0.0, 1.0);
        let mut truth = UnitQuaternion::identity();
        let dt = 0.01;
        let mut worst: f64 = 0.0;
        for k in 1..=9_000u64 {
            let t = k as f64 * dt;
            let rate = if (20.0..80.0).contains(&t) {
                let sign = if ((t - 20.0) / 4.0).floor() as i64 % 2 == 0 {
                    1.0
                } else {
                    -1.0
                };
                Vector3::new(0.0, 0.0, sign * 40f64.to_radians())
            } else {
                Vector3::zeros()
            };
            truth *= quat_exp(&(rate * dt));
            let t_ns = k * 10_000_000;
            f.propagate(t_ns, &(leak * rate));
            if k % 50 == 0 {
                let mut g = fix(&truth);
                if wrong.contains(&k) {
                    g.attitude.yaw_rad += 5f64.to_radians();
                }
                let _ = f.correct(t_ns, &g);
            }
            if t > 20.0 {
                let est = f.estimate();
                let e = est.attitude.to_quaternion();
                worst = worst.max((truth.inverse() * e).angle().to_degrees());
                let pitch_err = est.attitude.pitch_rad - Euler::from_quaternion(&truth).pitch_rad;
                samples += 1;
                inside += u32::from(pitch_err.abs() <= est.sigma_rad[1]);
            }
        }
        (
            *f.counters(),
            worst,
            f64::from(inside) / f64::from(samples),
            f,
        )
    }

    /// [`Config::adaptive_motion_axes`] finds the axis a leak shows on: the turn of
    /// [`fly`] with the gyro's y axis reading 3, 5 or 7 % of the z rate (either sign) puts
    /// the motion noise's factor on y at the top of its bound and those on x and z at a
    /// quarter of it or less; with no leak (exact fixes, no error to see) every factor
    /// stays 1. On by default.
    #[test]
    fn the_motion_noise_per_axis_goes_to_the_axis_a_leak_shows_on() {
        for leak in [0.03, 0.05, -0.05, 0.07] {
            let (c, _, inside, f) = fly_with(true, true, false, leak, &[]);
            let (c_off, _, inside_off, _) = fly_with(true, false, false, leak, &[]);
            let k = f.motion_axis_scale().unwrap();
            println!(
                "leak {leak}: factors {k:?}, {c:?}, pitch inside 1σ {inside:.3}; one factor {c_off:?}, {inside_off:.3}"
            );
            // Measured: 1 / 8 / 1 (3 %), 1 / 8 / 0.71 (5 %), 1 / 8 / 0.25 (7 %); pitch inside
            // 1σ 57 → 67 % (3 %), 67 → 62 % (5 %), 63 → 73 % (7 %).
            assert!(
                k[1] >= 4.0 && k[1] >= 4.0 * k[0].max(k[2]),
                "leak {leak}: {k:?}"
            );
            assert_eq!(c.resets, 0, "leak {leak}: {c:?}");
        }
        let (_, _, _, f) = fly_with(true, true, false, 0.0, &[]);
        assert_eq!(f.motion_axis_scale(), Some([1.0; 3]));
        let default = Ahrs::new(Config {
            adaptive_noise: true,
            motion_noise: 0.01,
            ..Config::default()
        })
        .unwrap();
        assert_eq!(default.motion_axis_scale(), Some([1.0; 3]));
        let off = Ahrs::new(Config {
            adaptive_motion_axes: false,
            ..*default.config()
        })
        .unwrap();
        assert_eq!(off.motion_axis_scale(), None);
    }

    #[test]
    fn fixes_that_show_an_error_the_model_did_not_allow_widen_it_instead_of_a_reset() {
        let (off, worst_off) = fly(false, 0.03, &[]);
        let (on, worst_on) = fly(true, 0.03, &[]);
        println!(
            "not widening {off:?}, worst {worst_off:.2}°; widening {on:?}, worst {worst_on:.2}°"
        );
        // Measured: 10 gated and a reset, 3.38° at worst, against 6 widened, 4 gated, no
        // reset, 2.23°.
        assert!(off.resets > 0 && off.gps_widened == 0, "{off:?}");
        assert!(on.resets == 0 && on.gps_widened > 0, "{on:?}");
        assert!(
            on.gps_gated * 2 < off.gps_gated && worst_on < worst_off,
            "{on:?} {off:?}"
        );
        // With the motion noise's level adapted apart as well (`--motion-level-apart`): the
        // fixes in the turns raise the motion noise's own level to the leak's size, so none
        // is gated and none needs widening.
        let (both, worst_both, _, f) = fly_with(true, false, true, 0.03, &[]);
        let level = f.motion_level().unwrap();
        println!("widening, the level apart: {both:?}, worst {worst_both:.2}°, level ×{level:.2}");
        // Measured: none widened or gated, no reset, 0.69°, the level ×3.36 (with the level
        // on top of the gyro's: 7 widened, 5 gated, 2.23°).
        assert!(
            both.resets == 0 && both.gps_gated < off.gps_gated,
            "{both:?} {off:?}"
        );
        assert!(
            worst_both < worst_on && level > 1.0,
            "{worst_both} {worst_on} {level}"
        );
    }

    #[test]
    fn a_wrong_fix_the_turn_does_not_explain_stays_gated() {
        let (clean, _) = fly(true, 0.03, &[]);
        // The body still from 80 s: two fixes 5° off in a row are not what the gyro did.
        let (still, _) = fly(true, 0.03, &[8_600, 8_650]);
        assert_eq!(still.gps_gated, clean.gps_gated + 2, "{still:?} {clean:?}");
        assert_eq!(still.gps_widened, clean.gps_widened, "{still:?} {clean:?}");
        assert_eq!(still.resets, 0, "{still:?}");
        // Nor four in a row while it turns at 40 °/s (80° in their 2 s, 5 % of which is
        // 4°, and less since the latest fix fused when they start), from 50 s on.
        let (exact, _) = fly(true, 0.0, &[]);
        let (turning, worst) = fly(true, 0.0, &[5_050, 5_100, 5_150, 5_200]);
        println!("exact gyro {exact:?}; four wrong while turning: {turning:?}, worst {worst:.2}°");
        assert!(
            turning.gps_gated >= exact.gps_gated + 4,
            "{turning:?} {exact:?}"
        );
        assert_eq!(turning.resets, 0, "{turning:?}");
        assert!(worst < 3.0, "{worst}");
    }
}

#[cfg(test)]
mod motion_level_tests {
    use super::Ahrs;
    use super::white_noise::tests::gaussian;
    use crate::attitude::{Euler, quat_exp};
    use crate::config::Config;
    use crate::types::GpsAttitude;
    use crate::{GyroProfile, NoiseModel};
    use nalgebra::{UnitQuaternion, Vector3};

    /// 300 s at 100 Hz of a gyro with the `mems` profile's white noise and no error in
    /// motion (so the profile's 1 % motion noise is too large for it): at rest, then (with
    /// `turn`) from 30 s to 120 s turning at ±60 °/s about z and x in turn (reversing every
    /// 3 s), then at rest again. Fixes at 2 Hz with the profile's GPS noise. The share of
    /// the samples from 200 s whose pitch and roll errors lie inside their 1σ, and the
    /// filter.
    fn turn_then_rest(level_apart: bool, turn: bool, seed: u64) -> ([f64; 2], Ahrs) {
        let noise: NoiseModel = GyroProfile::Mems.noise_model();
        let mut f = Ahrs::new(Config {
            noise,
            adaptive_noise: true,
            motion_noise: 0.01,
            motion_level_apart: level_apart,
            ..Config::default()
        })
        .unwrap();
        let mut gauss = gaussian(seed);
        let dt = 0.01;
        let arw = noise.gyro_arw_rad_per_sqrt_sec;
        let mut truth = UnitQuaternion::identity();
        let (mut inside, mut samples) = ([0u32; 2], 0u32);
        for k in 1..=30_000u64 {
            let t = k as f64 * dt;
            let rate = if turn && (30.0..120.0).contains(&t) {
                let phase = ((t - 30.0) / 3.0).floor() as i64;
                let sign = if phase % 2 == 0 { 1.0 } else { -1.0 };
                let w = sign * 60f64.to_radians();
                if phase % 4 < 2 {
                    Vector3::new(0.0, 0.0, w)
                } else {
                    Vector3::new(w, 0.0, 0.0)
                }
            } else {
                Vector3::zeros()
            };
            truth *= quat_exp(&(rate * dt));
            let measured = rate + Vector3::from_fn(|i, _| gauss() * arw[i] / dt.sqrt());
            let t_ns = k * 10_000_000;
            f.propagate(t_ns, &measured);
            if k % 50 == 0 {
                let mut e = Euler::from_quaternion(&truth);
                e.yaw_rad += gauss() * noise.gps_sigma_rad[0];
                e.pitch_rad += gauss() * noise.gps_sigma_rad[1];
                e.roll_rad += gauss() * noise.gps_sigma_rad[2];
                let fix = GpsAttitude {
                    attitude: e,
                    valid: true,
                    sigma_rad: None,
                    slow_sigma_rad: None,
                };
                let _ = f.correct(t_ns, &fix);
            }
            if t >= 200.0 {
                let est = f.estimate();
                let want = Euler::from_quaternion(&truth);
                let err = [
                    est.attitude.pitch_rad - want.pitch_rad,
                    est.attitude.roll_rad - want.roll_rad,
                ];
                samples += 1;
                for (i, e) in err.iter().enumerate() {
                    inside[i] += u32::from(e.abs() <= est.sigma_rad[i + 1]);
                }
            }
        }
        let share = inside.map(|n| f64::from(n) / f64::from(samples));
        (share, f)
    }

    /// [`Config::motion_level_apart`]: the fixes in motion say the motion noise is too
    /// large and step its own level down; the gyro's noise stays the fixes at rest's to
    /// judge, so after the turns the filter at rest is as sure as it should be: over three
    /// seeds the truth lies inside the pitch and roll 1σ 55–80 % of the time, as when it
    /// never turned. (With one level for both, the same fixes pull the gyro's random walk
    /// down with the motion noise, the noise scale to ×0.01–0.95: measured 26–50 %, and
    /// 0 % in roll on one seed.)
    #[test]
    fn the_motion_noise_s_level_apart_keeps_the_filter_honest_at_rest_after_turning() {
        let mean = |runs: &[[f64; 2]]| runs.iter().flatten().sum::<f64>() / (2 * runs.len()) as f64;
        let (mut apart, mut one, mut still) = (vec![], vec![], vec![]);
        for seed in [1, 2, 3] {
            let (share, f) = turn_then_rest(true, true, seed);
            let level = f.motion_level().unwrap();
            println!(
                "seed {seed}: inside {share:?}, the motion noise's level ×{level:.3}, the gyro's ×{:.3}",
                f.nis_factor
            );
            // Measured: ×0.010–0.011 against ×0.50, ×0.84 and ×1.
            assert!(level < 0.1, "seed {seed}: {level}");
            assert!(f.nis_factor >= 0.4, "seed {seed}: {}", f.nis_factor);
            apart.push(share);
            one.push(turn_then_rest(false, true, seed).0);
            still.push(turn_then_rest(true, false, seed).0);
        }
        let (apart, one, still) = (mean(&apart), mean(&one), mean(&still));
        println!(
            "inside 1σ at rest, mean: apart {apart:.3}, one level {one:.3}, never turned {still:.3}"
        );
        // Measured: 0.685, 0.298 and 0.706.
        assert!((0.55..=0.80).contains(&apart), "{apart}");
        assert!((0.55..=0.80).contains(&still), "{still}");
    }
}
