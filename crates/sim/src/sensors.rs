//! Sensor error models: rate gyros (Horizon, fiber-optic, MEMS), GPS attitude, accelerometers.
//!
//! The numbers behind each profile, and why, are in `docs/fusion.md` ("Sensor models").

use super::phase::{Installation, PhaseBudget, PhaseSky};
use super::rng::Rng;
use glass_core::GyroProfile;
use glass_core::attitude::Euler;
use glass_gnss::solve::{LineBias, Solution, Tracker, check, solve_with_integers};
use glass_gnss::{Array, Sight};
use nalgebra::Vector3;

/// Parameters of one gyro profile, degrees at this edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GyroParams {
    /// Angle random walk, °/√s (white rate noise density, °/s/√Hz).
    pub arw_deg_per_sqrt_sec: f64,
    /// Rate random walk, °/s/√s (0: random-constant bias).
    pub rrw_dps_per_sqrt_sec: f64,
    /// 1σ of the turn-on bias, °/s.
    pub bias_initial_dps: f64,
}

/// The simulated sensor's parameters for `profile`.
#[must_use]
pub fn gyro_params(profile: GyroProfile) -> GyroParams {
    match profile {
        GyroProfile::Horizon => {
            let arw = 0.05;
            GyroParams {
                arw_deg_per_sqrt_sec: arw,
                // Allan minimum of white + random walk is at τ = √3·N/K: 300 s.
                rrw_dps_per_sqrt_sec: 3f64.sqrt() * arw / 300.0,
                // 150 °/h: unaided, the 1σ grows 2.5 °/min.
                bias_initial_dps: 2.5 / 60.0,
            }
        }
        // Bosch BMI088 (datasheet BST-BMI088-DS001): noise density 0.014 °/s/√Hz, bias
        // stability 2 °/h, zero-rate offset ±1 °/s. The bias stability (a flicker floor)
        // is modelled as the rate random walk whose Allan minimum is that floor's,
        // 0.664 × 2 °/h, at τ = √3·N/K ≈ 2900 s; the offset is taken as the turn-on 1σ.
        GyroProfile::Mems => {
            let arw = 0.014;
            let floor = 0.664 * 2.0 / 3600.0;
            GyroParams {
                arw_deg_per_sqrt_sec: arw,
                rrw_dps_per_sqrt_sec: 3f64.sqrt() * floor * floor / (2.0 * arw),
                bias_initial_dps: 1.0,
            }
        }
        GyroProfile::Fog => GyroParams {
            arw_deg_per_sqrt_sec: 0.002,
            rrw_dps_per_sqrt_sec: 0.0,
            // 30 °/h: unaided, the 1σ grows 0.5 °/min.
            bias_initial_dps: 0.5 / 60.0,
        },
    }
}

/// What a real MEMS gyro adds to noise and bias (`sim --realistic`): each axis' scale
/// factor, the axes' cross-coupling, a bias that follows the specific force, a measuring
/// range, and the engine's vibration. `GyroErrors::bmi088` has the Bosch BMI088's
/// datasheet figures (docs/tuning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GyroErrors {
    /// 1σ of each axis' scale-factor error, a fraction (0.01: 1 %).
    pub scale_sigma: f64,
    /// 1σ of each cross-axis coupling, a fraction of another axis' rate.
    pub cross_axis_sigma: f64,
    /// 1σ of each g-sensitivity coefficient, °/s per g of specific force.
    pub g_sensitivity_dps_per_g: f64,
    /// Measuring range, °/s: a rate beyond it reads as the limit.
    pub range_dps: f64,
    /// Engine vibration felt by the gyro: frequency, Hz.
    pub vibration_hz: f64,
    /// Its rate amplitude on each axis, °/s.
    pub vibration_dps: f64,
    /// How the gyro triad is mounted against the body frame the GPS attitude describes:
    /// a rotation vector `δ`, °, the triad turned by it (it reads `exp(−[δ×]) ω`, to first
    /// order `ω − δ × ω`). Not drawn: zero for a triad square to the antennas.
    pub mounting_deg: [f64; 3],
    /// 1σ of each axis' scale-factor asymmetry, a fraction: the axis' scale is `1 + a`
    /// turning one way and `1 − a` the other (it reads `+ a·|ω|`), a scale that is not
    /// one number, which no linear rate map (and no rate-map state) describes. Not a
    /// datasheet's line: 0 in [`GyroErrors::bmi088`].
    pub asymmetry_sigma: f64,
}

impl GyroErrors {
    /// The Bosch BMI088 (BST-BMI088-DS001): sensitivity tolerance ±1 %, cross-axis
    /// sensitivity ±1 %, g-sensitivity 0.1 °/s/g, range ±2000 °/s; taken as 1σ. Vibration:
    /// a four-cylinder engine at 2400 rpm fires 80 times a second; the gyro, on a
    /// damped mount, feels 1 °/s of it.
    #[must_use]
    pub fn bmi088() -> Self {
        Self {
            scale_sigma: 0.01,
            cross_axis_sigma: 0.01,
            g_sensitivity_dps_per_g: 0.1,
            range_dps: 2000.0,
            vibration_hz: 80.0,
            vibration_dps: 1.0,
            mounting_deg: [0.0; 3],
            asymmetry_sigma: 0.0,
        }
    }
}

impl GyroErrors {
    /// Scale-factor errors of 1σ `sigma` (a fraction) and nothing else: no cross-axis,
    /// g-sensitivity, range or vibration. The draws are [`GyroErrors::bmi088`]'s (the same
    /// random stream), scaled.
    #[must_use]
    pub fn scale_only(sigma: f64) -> Self {
        Self {
            scale_sigma: sigma,
            cross_axis_sigma: 0.0,
            g_sensitivity_dps_per_g: 0.0,
            range_dps: f64::INFINITY,
            vibration_hz: 0.0,
            vibration_dps: 0.0,
            mounting_deg: [0.0; 3],
            asymmetry_sigma: 0.0,
        }
    }
}

/// One gyro's drawn [`GyroErrors`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrawnErrors {
    /// Measured rate = `rate_map · true rate` (diagonal: 1 + scale error; off-diagonal:
    /// cross-coupling).
    pub rate_map: nalgebra::Matrix3<f64>,
    /// Bias added per unit of specific force, rad/s per m/s².
    pub g_map: nalgebra::Matrix3<f64>,
    /// Range, rad/s.
    pub range_rad_per_sec: f64,
    /// Vibration: angular frequency, rad/s; amplitude, rad/s; phase per axis, rad.
    pub vibration: (f64, f64, [f64; 3]),
    /// Each axis' scale-factor asymmetry, a fraction: its scale is `1 + a` turning one
    /// way and `1 − a` the other (it reads `+ a·|ω|`).
    pub asymmetry: Vector3<f64>,
}

impl DrawnErrors {
    /// Draws one gyro's errors from `e` with `rng`.
    #[must_use]
    pub fn draw(e: &GyroErrors, rng: &mut Rng) -> Self {
        let mut rate_map = nalgebra::Matrix3::identity();
        let mut g_map = nalgebra::Matrix3::zeros();
        for i in 0..3 {
            for j in 0..3 {
                rate_map[(i, j)] += rng.gaussian()
                    * if i == j {
                        e.scale_sigma
                    } else {
                        e.cross_axis_sigma
                    };
                g_map[(i, j)] = rng.gaussian() * e.g_sensitivity_dps_per_g.to_radians() / G_MPS2;
            }
        }
        let phase = [0, 1, 2].map(|_| rng.uniform() * std::f64::consts::TAU);
        if e.mounting_deg.iter().any(|d| *d != 0.0) {
            let delta = Vector3::from(e.mounting_deg.map(f64::to_radians));
            let gyro_from_body = nalgebra::Rotation3::new(-delta);
            rate_map *= gyro_from_body.matrix();
            g_map *= gyro_from_body.matrix();
        }
        // Drawn after the others, and only when asked for: the other draws stay the same.
        let asymmetry = if e.asymmetry_sigma > 0.0 {
            Vector3::from_fn(|_, _| rng.gaussian() * e.asymmetry_sigma)
        } else {
            Vector3::zeros()
        };
        Self {
            rate_map,
            g_map,
            range_rad_per_sec: e.range_dps.to_radians(),
            vibration: (
                e.vibration_hz * std::f64::consts::TAU,
                e.vibration_dps.to_radians(),
                phase,
            ),
            asymmetry,
        }
    }

    /// The vibration's mean rate over `(t − dt, t]`, s.
    fn vibration_mean(&self, t_secs: f64, dt_secs: f64) -> Vector3<f64> {
        let (w, a, phase) = self.vibration;
        if a == 0.0 || w == 0.0 {
            return Vector3::zeros();
        }
        Vector3::from(phase.map(|p| {
            a * ((w * (t_secs - dt_secs) + p).cos() - (w * t_secs + p).cos()) / (w * dt_secs)
        }))
    }
}

/// Standard gravity, m/s².
const G_MPS2: f64 = 9.806_65;

/// A simulated three-axis gyro.
#[derive(Clone, Debug)]
pub struct Gyro {
    params: GyroParams,
    bias_rad_per_sec: Vector3<f64>,
    rng: Rng,
    errors: Option<DrawnErrors>,
}

impl Gyro {
    /// A gyro with a turn-on bias drawn from the profile.
    #[must_use]
    pub fn new(profile: GyroProfile, rng: Rng) -> Self {
        Self::with_noise_factor(profile, 1.0, rng)
    }

    /// [`Gyro::new`] with the white noise and random walk densities `factor` times the
    /// profile's (the turn-on bias stays the profile's).
    #[must_use]
    pub fn with_noise_factor(profile: GyroProfile, factor: f64, mut rng: Rng) -> Self {
        let mut params = gyro_params(profile);
        params.arw_deg_per_sqrt_sec *= factor;
        params.rrw_dps_per_sqrt_sec *= factor;
        let b0 = params.bias_initial_dps.to_radians();
        let bias = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * b0;
        Self {
            params,
            bias_rad_per_sec: bias,
            rng,
            errors: None,
        }
    }

    /// This gyro with `errors` too, drawn from `rng` (a stream of its own: the noise the
    /// gyro makes without them stays the same).
    #[must_use]
    pub fn with_errors(mut self, errors: &GyroErrors, mut rng: Rng) -> Self {
        self.errors = Some(DrawnErrors::draw(errors, &mut rng));
        self
    }

    /// The errors this gyro was given, as drawn.
    #[must_use]
    pub fn errors(&self) -> Option<&DrawnErrors> {
        self.errors.as_ref()
    }

    /// Current true bias `[p, q, r]`, rad/s.
    #[must_use]
    pub fn bias(&self) -> Vector3<f64> {
        self.bias_rad_per_sec
    }

    /// One sample over an interval of `dt_secs` whose true mean rate was `rate`: the bias
    /// walks, then white noise of the interval's bandwidth is added.
    pub fn sample(&mut self, rate_rad_per_sec: &Vector3<f64>, dt_secs: f64) -> Vector3<f64> {
        let k = self.params.rrw_dps_per_sqrt_sec.to_radians() * dt_secs.sqrt();
        let n = self.params.arw_deg_per_sqrt_sec.to_radians() / dt_secs.sqrt();
        let rng = &mut self.rng;
        self.bias_rad_per_sec += Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * k;
        let white = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * n;
        rate_rad_per_sec + self.bias_rad_per_sec + white
    }

    /// [`Gyro::sample`] of a gyro with [`GyroErrors`], for the interval ending at `t_secs`
    /// with specific force `force_mps2` (body axes): the vibration added to the rate, the
    /// rate through the scale and cross-axis map and the asymmetry, the g-sensitive bias,
    /// then the noise, and the reading clipped to the range. Without errors, [`Gyro::sample`].
    pub fn sample_at(
        &mut self,
        rate_rad_per_sec: &Vector3<f64>,
        dt_secs: f64,
        t_secs: f64,
        force_mps2: &Vector3<f64>,
    ) -> Vector3<f64> {
        let Some(e) = self.errors else {
            return self.sample(rate_rad_per_sec, dt_secs);
        };
        let felt = rate_rad_per_sec + e.vibration_mean(t_secs, dt_secs);
        let measured =
            e.rate_map * felt + e.asymmetry.component_mul(&felt.abs()) + e.g_map * force_mps2;
        self.sample(&measured, dt_secs)
            .map(|x| x.clamp(-e.range_rad_per_sec, e.range_rad_per_sec))
    }
}

/// The GPS attitude receiver model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsModel {
    /// Fix rate, Hz (the paper: 2 Hz).
    pub rate_hz: f64,
    /// White noise 1σ `[yaw, pitch, roll]`, degrees (ION GPS-97: 0.2, 0.1, 0.15).
    pub sigma_deg: [f64; 3],
    /// Time-correlated (first-order Gauss–Markov) error 1σ per axis, degrees; 0: none.
    pub correlated_sigma_deg: f64,
    /// Correlation time of that error, s.
    pub correlated_tau_secs: f64,
    /// Probability that an epoch is missing (dropout, no message).
    pub dropout_probability: f64,
    /// How long after the instant it describes a fix reaches the host, s (a receiver's
    /// solution and transport latency: tens of ms is typical). The recording stamps it
    /// with its arrival.
    pub delay_secs: f64,
    /// Probability that an epoch is flagged `valid: false` (its angles are then garbage).
    pub invalid_probability: f64,
    /// Probability that an epoch carries an undetected wrong integer fix: a 5–10° error on
    /// one axis, flagged valid.
    pub wrong_fix_probability: f64,
    /// `Some`: the attitude comes from simulated carrier phases through the solver
    /// (`sim --gps carrier-phase`) instead of from the truth plus the noise above (which is
    /// then unused, as are the wrong-fix and invalid probabilities).
    pub carrier_phase: Option<CarrierPhaseModel>,
}

/// The carrier-phase receiver: the paper's array, a Walker constellation seen from
/// Stanford, and one installation's phase errors ([`super::phase`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarrierPhaseModel {
    /// Seed of the installation (phase pattern and line-bias cycle); the same for every
    /// recording of one antenna array.
    pub installation: u64,
    /// Error sizes.
    pub budget: PhaseBudget,
    /// GPS time at the start of the run, s (where the satellites are).
    pub start_secs: f64,
    /// Elevation mask, degrees.
    pub mask_deg: f64,
}

impl Default for CarrierPhaseModel {
    fn default() -> Self {
        Self {
            installation: 1,
            budget: PhaseBudget::paper(),
            start_secs: 30_000.0,
            mask_deg: 10.0,
        }
    }
}

impl Default for GpsModel {
    fn default() -> Self {
        Self {
            rate_hz: 2.0,
            sigma_deg: [0.2, 0.1, 0.15],
            correlated_sigma_deg: 0.0,
            correlated_tau_secs: 60.0,
            dropout_probability: 0.0,
            delay_secs: 0.0,
            invalid_probability: 0.0,
            wrong_fix_probability: 0.0,
            carrier_phase: None,
        }
    }
}

/// One GPS attitude epoch as the receiver reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct GpsEpoch {
    /// Reported attitude (normalised).
    pub attitude: Euler,
    /// Receiver's validity flag.
    pub valid: bool,
    /// The receiver's own 1σ `[yaw, pitch, roll]`, rad (the carrier-phase solver's
    /// covariance); `None`: the receiver states none.
    pub sigma_rad: Option<[f64; 3]>,
    /// The part of `sigma_rad` that consecutive epochs share (see
    /// [`glass_core::GpsAttitude::slow_sigma_rad`]), rad.
    pub slow_sigma_rad: Option<[f64; 3]>,
    /// The raw phases behind the attitude (carrier-phase model only).
    pub phases: Option<PhaseEpoch>,
}

/// The single differences of one epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseEpoch {
    /// The baselines, body axes, m.
    pub baselines_m: [Vector3<f64>; 2],
    /// The satellites.
    pub sights: Vec<Sight>,
}

/// The carrier-phase receiver's state.
#[derive(Clone, Debug)]
struct CarrierPhase {
    model: CarrierPhaseModel,
    sky: PhaseSky,
    tracker: Tracker,
}

impl CarrierPhase {
    fn new(model: CarrierPhaseModel, rng: Rng) -> Self {
        let installation = Installation::new(model.installation, model.budget);
        // The receiver knows the constant line bias (a common clock, calibrated) and the
        // size of its daily cycle, but not the phase pattern: the integers are searched for
        // with all the error together.
        let tracker = Tracker::new(
            Array::paper(),
            installation.constant_line_bias_m(),
            model.budget.total_rms_m(),
        );
        Self {
            model,
            sky: PhaseSky::new(installation, model.mask_deg, rng),
            tracker,
        }
    }

    fn epoch(&mut self, t_secs: f64, truth: &Euler) -> (PhaseEpoch, Option<Solution>) {
        let (sights, _) = self
            .sky
            .epoch(self.model.start_secs + t_secs, &truth.to_quaternion());
        let array = self.sky.array();
        // The attitude with the drift as the line bias's own uncertainty, the pattern as
        // noise (what `gnss solve` does with a calibration that has no map).
        let b = self.model.budget;
        let sol = self.tracker.epoch(&sights).ok().and_then(|fix| {
            let prior = LineBias::Prior {
                mean: self.sky.installation().constant_line_bias_m(),
                sigma_m: f64::midpoint(b.daily_m.powi(2), b.half_day_m.powi(2)).sqrt(),
            };
            let sigma = (b.white_m.powi(2) + b.pattern_rms_m.powi(2)).sqrt();
            let sol =
                solve_with_integers(&array, &sights, &fix.integers, prior, sigma, &fix.attitude)
                    .ok()?;
            check(sol).ok()
        });
        let out = PhaseEpoch {
            baselines_m: array.baselines,
            sights,
        };
        (out, sol)
    }
}

/// A simulated GPS attitude receiver.
#[derive(Clone, Debug)]
pub struct Gps {
    model: GpsModel,
    correlated_deg: [f64; 3],
    rng: Rng,
    carrier: Option<Box<CarrierPhase>>,
}

impl Gps {
    /// A receiver following `model`.
    #[must_use]
    pub fn new(model: GpsModel, mut rng: Rng) -> Self {
        // Only the carrier-phase receiver forks a stream: the noise model's draws stay.
        let carrier = model
            .carrier_phase
            .map(|m| Box::new(CarrierPhase::new(m, rng.fork(1))));
        Self {
            model,
            correlated_deg: [0.0; 3],
            rng,
            carrier,
        }
    }

    /// The model.
    #[must_use]
    pub fn model(&self) -> &GpsModel {
        &self.model
    }

    /// The epoch at `t_secs` into the run for true attitude `truth`, `dt_secs` after the
    /// previous epoch; `None` for a dropout.
    pub fn epoch(&mut self, t_secs: f64, truth: &Euler, dt_secs: f64) -> Option<GpsEpoch> {
        let m = self.model;
        if let Some(carrier) = &mut self.carrier {
            let drop = self.rng.uniform() < m.dropout_probability;
            let (phases, sol) = carrier.epoch(t_secs, truth);
            if drop {
                return None;
            }
            return Some(match sol {
                Some(sol) => GpsEpoch {
                    attitude: sol.euler().normalized(),
                    valid: true,
                    sigma_rad: Some(sol.sigma_euler()),
                    // The pattern and the drift change slowly: all but the white noise's
                    // share of the covariance is common to consecutive epochs.
                    slow_sigma_rad: Some(sol.slow_sigma_euler(carrier.model.budget.white_m)),
                    phases: Some(phases),
                },
                None => GpsEpoch {
                    attitude: Euler::from_degrees(0.0, 0.0, 0.0),
                    valid: false,
                    sigma_rad: None,
                    slow_sigma_rad: None,
                    phases: Some(phases),
                },
            });
        }
        if m.correlated_sigma_deg > 0.0 {
            let a = (-dt_secs / m.correlated_tau_secs).exp();
            let drive = m.correlated_sigma_deg * (1.0 - a * a).sqrt();
            for c in &mut self.correlated_deg {
                *c = a * *c + drive * self.rng.gaussian();
            }
        }
        // Draw every random number each epoch so that options do not shift the others.
        let white = [
            self.rng.gaussian(),
            self.rng.gaussian(),
            self.rng.gaussian(),
        ];
        let drop = self.rng.uniform() < m.dropout_probability;
        let invalid = self.rng.uniform() < m.invalid_probability;
        let wrong = self.rng.uniform() < m.wrong_fix_probability;
        let wrong_axis = (self.rng.uniform() * 3.0) as usize % 3;
        let wrong_deg =
            (5.0 + 5.0 * self.rng.uniform()) * if self.rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        let garbage = [self.rng.uniform(), self.rng.uniform(), self.rng.uniform()];
        if drop {
            return None;
        }
        let mut err = [0.0; 3];
        for i in 0..3 {
            err[i] = white[i] * m.sigma_deg[i] + self.correlated_deg[i];
        }
        if wrong {
            err[wrong_axis] += wrong_deg;
        }
        let t = truth.to_degrees_normalized();
        let attitude = if invalid {
            Euler::from_degrees(
                garbage[0] * 360.0,
                garbage[1] * 180.0 - 90.0,
                garbage[2] * 360.0 - 180.0,
            )
        } else {
            Euler::from_degrees(t[0] + err[0], t[1] + err[1], t[2] + err[2])
        };
        Some(GpsEpoch {
            attitude: attitude.normalized(),
            valid: !invalid,
            sigma_rad: None,
            slow_sigma_rad: None,
            phases: None,
        })
    }
}

/// Accelerometer white noise 1σ per sample, m/s².
pub const ACCEL_NOISE_MPS2: f64 = 0.02;

/// Specific force in body axes for an aircraft flying along its body x axis at `speed_mps`
/// (no angle of attack or sideslip), accelerating along x at `accel_mps2`, turning at body
/// rate `rate_rad_per_sec`: `f = a − g` in body axes.
#[must_use]
pub fn specific_force(
    attitude: &Euler,
    rate_rad_per_sec: &Vector3<f64>,
    speed_mps: f64,
    accel_mps2: f64,
) -> Vector3<f64> {
    const G: f64 = 9.806_65;
    let (st, ct) = attitude.pitch_rad.sin_cos();
    let (sp, cp) = attitude.roll_rad.sin_cos();
    // a_body = V̇·x + ω × (V·x) = (V̇, V·r, −V·q); gravity in body axes g·(−sθ, sφcθ, cφcθ).
    Vector3::new(
        accel_mps2 + G * st,
        speed_mps * rate_rad_per_sec.z - G * sp * ct,
        -speed_mps * rate_rad_per_sec.y - G * cp * ct,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A gyro with the BMI088's errors and (almost) no noise: what it reads is the drawn
    /// map of the rate, the g-sensitive bias and the vibration, clipped to its range.
    #[test]
    fn a_realistic_gyro_reads_its_errors_and_clips_at_its_range() {
        let e = GyroErrors::bmi088();
        let fresh = || {
            Gyro::with_noise_factor(GyroProfile::Fog, 1e-9, Rng::new(1))
                .with_errors(&e, Rng::new(2))
        };
        let mut g = fresh();
        let d = *g.errors().unwrap();
        // The drawn errors are of the sizes asked for (nine draws each: loose bounds).
        for i in 0..3 {
            assert!((d.rate_map[(i, i)] - 1.0).abs() < 0.05, "{:?}", d.rate_map);
            for j in 0..3 {
                if i != j {
                    assert!(d.rate_map[(i, j)].abs() < 0.05, "{:?}", d.rate_map);
                }
            }
        }
        assert!(d.rate_map != nalgebra::Matrix3::identity());
        let bias = g.bias();
        let rate = Vector3::new(100f64.to_radians(), -20f64.to_radians(), 5f64.to_radians());
        let force = Vector3::new(0.0, 0.0, -G_MPS2);
        // Over a whole vibration period its mean is nought: the reading is map · rate +
        // g-bias + bias.
        let dt = 1.0 / e.vibration_hz;
        let got = g.sample_at(&rate, dt, 10.0, &force);
        let want = d.rate_map * rate + d.g_map * force + bias;
        assert!((got - want).norm() < 1e-9, "{got:?} vs {want:?}");
        // Over a quarter period the vibration shows, at most its amplitude.
        let mut h = fresh();
        let quarter = h.sample_at(&Vector3::zeros(), dt / 4.0, 10.0, &Vector3::zeros());
        let vib = quarter - h.bias();
        assert!(
            vib.norm() > 1e-4 && vib.amax() <= e.vibration_dps.to_radians(),
            "{vib:?}"
        );
        // Beyond the range: the limit.
        let mut k = fresh();
        let fast = k.sample_at(
            &Vector3::new(3000f64.to_radians(), 0.0, 0.0),
            dt,
            10.0,
            &force,
        );
        assert!(
            (fast.x - e.range_dps.to_radians()).abs() < 1e-12,
            "{fast:?}"
        );
        // Without errors, the gyro reads as it always did.
        let mut plain = Gyro::new(GyroProfile::Horizon, Rng::new(3));
        let mut same = Gyro::new(GyroProfile::Horizon, Rng::new(3));
        assert_eq!(
            plain.sample(&rate, 0.05),
            same.sample_at(&rate, 0.05, 10.0, &force)
        );
    }

    /// An asymmetric scale factor: the axis' scale is `1 + a` one way and `1 − a` the
    /// other (it reads `+ a·|ω|`), so a turn one way and back reads more than nought; the
    /// other draws are those of the gyro without it.
    #[test]
    fn an_asymmetric_gyro_reads_more_one_way_than_the_other() {
        let e = GyroErrors {
            asymmetry_sigma: 0.02,
            ..GyroErrors::scale_only(0.01)
        };
        let fresh = |e: &GyroErrors| {
            Gyro::with_noise_factor(GyroProfile::Fog, 1e-9, Rng::new(1)).with_errors(e, Rng::new(2))
        };
        let (mut g, plain) = (fresh(&e), fresh(&GyroErrors::scale_only(0.01)));
        let (d, p) = (*g.errors().unwrap(), *plain.errors().unwrap());
        assert_eq!(d.rate_map, p.rate_map);
        assert!(p.asymmetry == Vector3::zeros());
        assert!(
            d.asymmetry.amin() > 0.0 && d.asymmetry.amax() < 0.1,
            "{:?}",
            d.asymmetry
        );
        let rate = Vector3::new(100f64.to_radians(), -20f64.to_radians(), 5f64.to_radians());
        let bias = g.bias();
        let (ahead, back) = (
            g.sample_at(&rate, 0.01, 1.0, &Vector3::zeros()),
            g.sample_at(&-rate, 0.01, 1.01, &Vector3::zeros()),
        );
        let want = d.rate_map * rate + d.asymmetry.component_mul(&rate.abs()) + bias;
        assert!((ahead - want).norm() < 1e-9, "{ahead:?} vs {want:?}");
        let there_and_back = ahead + back - bias * 2.0;
        let twice = d.asymmetry.component_mul(&rate.abs()) * 2.0;
        assert!(
            (there_and_back - twice).norm() < 1e-9,
            "{there_and_back:?} vs {twice:?}"
        );
    }

    #[test]
    fn coordinated_turn_has_no_side_force() {
        let bank = 30f64.to_radians();
        let v = 70.0;
        let yaw_rate = 9.806_65 * bank.tan() / v;
        let att = Euler {
            yaw_rad: 0.0,
            pitch_rad: 0.0,
            roll_rad: bank,
        };
        let rate = Vector3::new(0.0, yaw_rate * bank.sin(), yaw_rate * bank.cos());
        let f = specific_force(&att, &rate, v, 0.0);
        assert!(f.y.abs() < 1e-9, "{f:?}");
        assert!((f.z + 9.806_65 / bank.cos()).abs() < 1e-9);
    }

    #[test]
    fn profiles_give_the_paper_growth_rates() {
        // Unaided, the angle error grows like the turn-on bias: 2.5 and 0.5 °/min.
        let h = gyro_params(GyroProfile::Horizon);
        assert!((h.bias_initial_dps * 60.0 - 2.5).abs() < 1e-12);
        let f = gyro_params(GyroProfile::Fog);
        assert!((f.bias_initial_dps * 60.0 - 0.5).abs() < 1e-12);
        // Horizon's Allan minimum √3·N/K at 300 s.
        let tau_min = 3f64.sqrt() * h.arw_deg_per_sqrt_sec / h.rrw_dps_per_sqrt_sec;
        assert!((tau_min - 300.0).abs() < 1e-9);
    }
}
