//! The sensors' error model and the gain designed off-line from it (paper section IV).
//!
//! The filter's error state is six-dimensional: three attitude errors and the three gyro
//! bias errors (roll-, pitch-, yaw-axis). Linearised about level flight the problem splits
//! into three independent angle + bias problems, one per axis; [`design`] nevertheless solves
//! the full 6-state discrete algebraic Riccati equation with the structure-preserving doubling
//! algorithm ([`solve_dare`]). [`iterate_riccati`] and [`single_axis_closed_form`] are
//! independent solutions used to check it.

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

/// 3×6 measurement matrix `H = [I 0]`.
pub type Matrix3x6 = SMatrix<f64, 3, 6>;
/// 6×3 gain matrix.
pub type Matrix6x3 = SMatrix<f64, 6, 3>;

/// Error model of the gyros and of the GPS attitude, the input of the gain design.
///
/// Gyro terms are per body axis `[p, q, r]`; GPS terms per Euler axis `[yaw, pitch, roll]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseModel {
    /// Angle random walk: density of the gyro's white rate noise, rad/√s (= rad/s/√Hz).
    pub gyro_arw_rad_per_sqrt_sec: [f64; 3],
    /// Rate random walk: density of the white noise driving the bias random walk,
    /// rad/s/√s. Zero for a random-constant bias.
    pub gyro_rrw_rad_per_sec_per_sqrt_sec: [f64; 3],
    /// 1σ of the turn-on bias before any GPS aiding, rad/s.
    pub gyro_bias_initial_rad_per_sec: [f64; 3],
    /// GPS attitude white noise 1σ `[yaw, pitch, roll]`, rad.
    pub gps_sigma_rad: [f64; 3],
    /// Nominal interval between GPS attitude fixes, s (0.5 s = the paper's 2 Hz).
    pub gps_interval_secs: f64,
    /// Smallest rate random walk used in the *design*, rad/s/√s: with a random-constant bias
    /// (zero rate random walk) the optimal steady-state bias gain is zero, so a small floor
    /// keeps the constant-gain filter tracking a bias that drifts a little after all.
    pub design_rrw_floor_rad_per_sec_per_sqrt_sec: f64,
}

impl NoiseModel {
    /// The Systron Donner Horizon profile's noise model (see `docs/fusion.md`).
    #[must_use]
    pub fn horizon() -> Self {
        crate::GyroProfile::Horizon.noise_model()
    }

    /// This model with the gyro's noise densities (white noise, rate random walk and its
    /// design floor) `factor` times as large; the GPS's and the turn-on bias as they are.
    #[must_use]
    pub fn with_gyro_scaled(&self, factor: f64) -> Self {
        Self {
            gyro_arw_rad_per_sqrt_sec: self.gyro_arw_rad_per_sqrt_sec.map(|n| n * factor),
            gyro_rrw_rad_per_sec_per_sqrt_sec: self
                .gyro_rrw_rad_per_sec_per_sqrt_sec
                .map(|k| k * factor),
            design_rrw_floor_rad_per_sec_per_sqrt_sec: self
                .design_rrw_floor_rad_per_sec_per_sqrt_sec
                * factor,
            ..*self
        }
    }

    /// This model with the gyro's white noise density `factor` times as large; its rate
    /// random walk, the GPS's and the turn-on bias as they are.
    #[must_use]
    pub fn with_white_noise_scaled(&self, factor: f64) -> Self {
        Self {
            gyro_arw_rad_per_sqrt_sec: self.gyro_arw_rad_per_sqrt_sec.map(|n| n * factor),
            ..*self
        }
    }

    /// Rate random walk as used in the design (floored).
    #[must_use]
    pub fn design_rrw(&self) -> Vector3<f64> {
        Vector3::from(self.gyro_rrw_rad_per_sec_per_sqrt_sec)
            .map(|k| k.max(self.design_rrw_floor_rad_per_sec_per_sqrt_sec))
    }

    /// GPS measurement covariance for the Euler order `[yaw, pitch, roll]`, rad².
    #[must_use]
    pub fn gps_covariance_euler(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.gps_sigma_rad).map(|s| s * s))
    }
}

/// Which attitude-error coordinates the covariance uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorFrame {
    /// Euler-angle errors `[δψ, δθ, δφ]`: the paper's state.
    Euler,
    /// Small body-frame rotation `[δx, δy, δz]`: the quaternion filter's error state.
    Body,
}

impl ErrorFrame {
    /// The matrix that maps gyro rate errors `[p, q, r]` to attitude-error rates, at level
    /// flight (where the gain is designed): a permutation for Euler errors, the identity for
    /// body errors.
    #[must_use]
    pub fn level_rate_map(self) -> Matrix3<f64> {
        match self {
            // ψ̇ ← r, θ̇ ← q, φ̇ ← p (equation 5 at θ = φ = 0).
            ErrorFrame::Euler => Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0),
            ErrorFrame::Body => Matrix3::identity(),
        }
    }

    /// GPS covariance in this frame at level flight (body x = roll, y = pitch, z = yaw).
    #[must_use]
    pub fn level_gps_covariance(self, noise: &NoiseModel) -> Matrix3<f64> {
        let r = noise.gps_covariance_euler();
        match self {
            ErrorFrame::Euler => r,
            ErrorFrame::Body => {
                Matrix3::from_diagonal(&Vector3::new(r[(2, 2)], r[(1, 1)], r[(0, 0)]))
            }
        }
    }
}

/// Discrete error dynamics over `dt_secs` with attitude-error rate map `m` (`ė = −m·δb + …`):
/// returns `(Φ, Q)` for the state `[attitude error; bias error]`.
#[must_use]
pub fn discrete_model(
    noise: &NoiseModel,
    rrw: &Vector3<f64>,
    m: &Matrix3<f64>,
    dt_secs: f64,
) -> (Matrix6<f64>, Matrix6<f64>) {
    let t = dt_secs;
    let n2 = Matrix3::from_diagonal(&Vector3::from(noise.gyro_arw_rad_per_sqrt_sec).map(|n| n * n));
    let k2 = Matrix3::from_diagonal(&rrw.map(|k| k * k));
    let mut phi = Matrix6::identity();
    phi.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-m * t));
    let mk2mt = m * k2 * m.transpose();
    let q_aa = m * n2 * m.transpose() * t + mk2mt * (t * t * t / 3.0);
    let q_ab = -(m * k2) * (t * t / 2.0);
    let q_bb = k2 * t;
    let mut q = Matrix6::zeros();
    q.fixed_view_mut::<3, 3>(0, 0).copy_from(&q_aa);
    q.fixed_view_mut::<3, 3>(0, 3).copy_from(&q_ab);
    q.fixed_view_mut::<3, 3>(3, 0).copy_from(&q_ab.transpose());
    q.fixed_view_mut::<3, 3>(3, 3).copy_from(&q_bb);
    (phi, q)
}

/// `H = [I 0]`.
#[must_use]
pub fn measurement_matrix() -> Matrix3x6 {
    let mut h = Matrix3x6::zeros();
    h.fixed_view_mut::<3, 3>(0, 0).fill_with_identity();
    h
}

/// Why a gain could not be designed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GainError {
    /// The iteration did not settle: the model is not detectable/stabilisable.
    #[error("the Riccati iteration did not converge after {0} steps")]
    NotConverged(usize),
    /// A matrix that must be inverted was singular (e.g. zero GPS noise).
    #[error("a singular matrix appeared in the Riccati solution (is a noise term zero?)")]
    Singular,
    /// A noise term is negative or not finite.
    #[error("noise model term `{0}` must be finite and non-negative")]
    BadNoise(&'static str),
}

/// The steady state of the discrete Kalman filter for one design.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyState {
    /// Constant gain `L` of equation (7), 6×3.
    pub gain: Matrix6x3,
    /// Covariance just before a measurement.
    pub prior: Matrix6<f64>,
    /// Covariance just after a measurement.
    pub posterior: Matrix6<f64>,
    /// Measurement covariance the design used, in the error frame.
    pub gps_covariance: Matrix3<f64>,
    /// Measurement interval the design used, s.
    pub interval_secs: f64,
}

/// Designs the constant gain for `frame` at level flight and the nominal GPS interval.
///
/// # Errors
/// [`GainError`] when the noise model is unusable.
pub fn design(noise: &NoiseModel, frame: ErrorFrame) -> Result<SteadyState, GainError> {
    let check = |v: &[f64], name| {
        if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
            Ok(())
        } else {
            Err(GainError::BadNoise(name))
        }
    };
    check(&noise.gyro_arw_rad_per_sqrt_sec, "gyro_arw")?;
    check(&noise.gyro_rrw_rad_per_sec_per_sqrt_sec, "gyro_rrw")?;
    check(&noise.gps_sigma_rad, "gps_sigma")?;
    check(
        &[noise.design_rrw_floor_rad_per_sec_per_sqrt_sec],
        "design_rrw_floor",
    )?;
    if !(noise.gps_interval_secs.is_finite() && noise.gps_interval_secs > 0.0) {
        return Err(GainError::BadNoise("gps_interval_secs"));
    }
    let m = frame.level_rate_map();
    let (phi, q) = discrete_model(noise, &noise.design_rrw(), &m, noise.gps_interval_secs);
    let h = measurement_matrix();
    let r = frame.level_gps_covariance(noise);
    let prior = solve_dare(&phi, &q, &h, &r)?;
    let s = h * prior * h.transpose() + r;
    let s_inv = s.try_inverse().ok_or(GainError::Singular)?;
    let gain = prior * h.transpose() * s_inv;
    let posterior = (Matrix6::identity() - gain * h) * prior;
    Ok(SteadyState {
        gain,
        prior,
        posterior: symmetrize(&posterior),
        gps_covariance: r,
        interval_secs: noise.gps_interval_secs,
    })
}

fn symmetrize(p: &Matrix6<f64>) -> Matrix6<f64> {
    (p + p.transpose()) * 0.5
}

/// Prior steady-state covariance of the filter `x⁺ = Φx + w, y = Hx + v` by the
/// structure-preserving doubling algorithm (Chu, Fan, Lin 2005), applied to the dual control
/// DARE with `A = Φᵀ`, `B = Hᵀ`. Converges quadratically: a few dozen steps at most.
///
/// # Errors
/// [`GainError::Singular`] or [`GainError::NotConverged`].
pub fn solve_dare(
    phi: &Matrix6<f64>,
    q: &Matrix6<f64>,
    h: &Matrix3x6,
    r: &Matrix3<f64>,
) -> Result<Matrix6<f64>, GainError> {
    const MAX_STEPS: usize = 100;
    let r_inv = r.try_inverse().ok_or(GainError::Singular)?;
    let mut a = phi.transpose();
    let mut g = h.transpose() * r_inv * h;
    let mut x = *q;
    for _ in 0..MAX_STEPS {
        let w = (Matrix6::identity() + g * x)
            .try_inverse()
            .ok_or(GainError::Singular)?;
        let a_next = a * w * a;
        let g_next = g + a * w * g * a.transpose();
        let x_next = x + a.transpose() * x * w * a;
        let change = (x_next - x).norm();
        a = a_next;
        g = symmetrize(&g_next);
        x = symmetrize(&x_next);
        if change <= 1e-15 * x.norm().max(f64::MIN_POSITIVE) {
            return Ok(x);
        }
    }
    Err(GainError::NotConverged(MAX_STEPS))
}

/// The plain Riccati recursion `P ← Φ(P − PHᵀ(HPHᵀ+R)⁻¹HP)Φᵀ + Q` iterated from `P = Q` until
/// it stops changing: slow but independent of [`solve_dare`]. Returns the prior covariance.
///
/// # Errors
/// [`GainError::Singular`] or [`GainError::NotConverged`].
pub fn iterate_riccati(
    phi: &Matrix6<f64>,
    q: &Matrix6<f64>,
    h: &Matrix3x6,
    r: &Matrix3<f64>,
    max_steps: usize,
) -> Result<Matrix6<f64>, GainError> {
    let mut p = *q;
    for _ in 0..max_steps {
        let s = (h * p * h.transpose() + r)
            .try_inverse()
            .ok_or(GainError::Singular)?;
        let post = p - p * h.transpose() * s * h * p;
        let next = symmetrize(&(phi * post * phi.transpose() + q));
        if (next - p).norm() <= 1e-14 * next.norm() {
            return Ok(next);
        }
        p = next;
    }
    Err(GainError::NotConverged(max_steps))
}

/// Closed-form steady state of the single-axis angle + bias filter (the α–β filter of this
/// model): angle error driven by white rate noise of density `arw` and a bias random walk of
/// density `rrw`, measured every `dt_secs` with 1σ `sigma`. Returns `(angle gain, bias gain,
/// prior angle variance)`; the bias gain is per radian of innovation, per second.
///
/// Derivation: with `s = m₁₁ + r` the steady-state equations reduce to a palindromic quartic
/// in `v = √(s/r)`, `v⁴ − c′v³ − (2+d′)v² − c′v + 1 = 0` with `c′ = T·√(rrw²T)/√r` and
/// `d′ = (arw²T − rrw²T³/6)/r`, solved through `w = v + 1/v`: `w² − c′w − (4+d′) = 0`.
#[must_use]
pub fn single_axis_closed_form(arw: f64, rrw: f64, sigma: f64, dt_secs: f64) -> (f64, f64, f64) {
    let t = dt_secs;
    let r = sigma * sigma;
    let q22 = rrw * rrw * t;
    let c = t * q22.sqrt() / r.sqrt();
    let d = (arw * arw * t - rrw * rrw * t * t * t / 6.0) / r;
    let w = 0.5 * (c + (c * c + 4.0 * (4.0 + d)).sqrt());
    let v = 0.5 * (w + (w * w - 4.0).sqrt());
    let s = r * v * v;
    let m11 = s - r;
    (m11 / s, -(q22 / s).sqrt(), m11)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sda_matches_iteration_and_closed_form() {
        let noise = NoiseModel::horizon();
        for frame in [ErrorFrame::Body, ErrorFrame::Euler] {
            let ss = design(&noise, frame).unwrap();
            let m = frame.level_rate_map();
            let (phi, q) = discrete_model(&noise, &noise.design_rrw(), &m, noise.gps_interval_secs);
            let h = measurement_matrix();
            let r = frame.level_gps_covariance(&noise);
            let iterated = iterate_riccati(&phi, &q, &h, &r, 2_000_000).unwrap();
            let rel = (iterated - ss.prior).norm() / ss.prior.norm();
            assert!(rel < 1e-9, "{frame:?}: relative difference {rel}");
        }
    }

    #[test]
    fn closed_form_matches_each_axis() {
        let noise = NoiseModel::horizon();
        let ss = design(&noise, ErrorFrame::Body).unwrap();
        let rrw = noise.design_rrw();
        // Body axis i is measured by Euler component [roll, pitch, yaw][i].
        let sigma = [
            noise.gps_sigma_rad[2],
            noise.gps_sigma_rad[1],
            noise.gps_sigma_rad[0],
        ];
        for i in 0..3 {
            let (alpha, beta, m11) = single_axis_closed_form(
                noise.gyro_arw_rad_per_sqrt_sec[i],
                rrw[i],
                sigma[i],
                noise.gps_interval_secs,
            );
            let rel = |a: f64, b: f64| ((a - b) / b).abs();
            assert!(rel(ss.gain[(i, i)], alpha) < 1e-9, "axis {i} angle gain");
            assert!(rel(ss.gain[(i + 3, i)], beta) < 1e-9, "axis {i} bias gain");
            assert!(rel(ss.prior[(i, i)], m11) < 1e-9, "axis {i} prior");
            // Decoupled: no gain from one axis to another.
            for j in 0..3 {
                if j != i {
                    assert!(ss.gain[(i, j)].abs() < 1e-12);
                    assert!(ss.gain[(i + 3, j)].abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn random_constant_bias_has_zero_bias_gain_in_closed_form() {
        let (alpha, beta, _) = single_axis_closed_form(1e-3, 0.0, 2e-3, 0.5);
        assert!(alpha > 0.0 && alpha < 1.0);
        assert!(beta.abs() < 1e-18);
    }

    #[test]
    fn rejects_bad_noise() {
        let mut noise = NoiseModel::horizon();
        noise.gps_sigma_rad[1] = f64::NAN;
        assert_eq!(
            design(&noise, ErrorFrame::Body),
            Err(GainError::BadNoise("gps_sigma"))
        );
        let mut noise = NoiseModel::horizon();
        noise.gps_sigma_rad = [0.0; 3];
        assert_eq!(design(&noise, ErrorFrame::Body), Err(GainError::Singular));
    }
}
