//! Optional states for the GPS attitude's slow, correlated error
//! ([`crate::Config::gps_slow_error`]): three first-order Gauss–Markov states `c`, one per
//! Euler axis `[yaw, pitch, roll]`, that every full fix carries on top of its white noise
//! (an uncalibrated antenna pattern, multipath, a drifting line bias: errors that last
//! minutes).
//!
//! A fix reads `e_fix = e + c + v` (`v` white, the fix's 1σ); in the body-frame error the
//! innovation is `δθ + W c + W v`, `W` the body-from-Euler-rates map at the fix, so
//! `H = [I 0 W]` on `[attitude; bias; c]`. Between fixes `c` decays as `e^{−Δt/τ}` and is
//! driven to keep its stationary 1σ. Without the states the filter takes each fix's error
//! as independent of the last, averages the slow part down in its covariance while the
//! error itself goes straight through, and reports a 1σ that holds the truth a fifth of
//! the time (docs/fusion.md). With them the fixes' slow part is the states' own: the
//! attitude's 1σ keeps it, and the gyro, which sees none of it, tells some of it from the
//! attitude as the error wanders.
//!
//! The covariance is kept in blocks beside the filter's own `P_xx` (6 × 6): `P_xc` (6 × 3)
//! and `P_cc` (3 × 3). The fold is `Φ = diag(Φ_xx, a I)`, the update the Kalman gain of the
//! whole state, `P' = P − K (H P)` symmetrised.

use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

/// The slow-error states and their covariance with the rest of the state.
#[derive(Clone, Debug)]
pub(super) struct SlowError {
    /// The estimate of the fixes' slow error `[yaw, pitch, roll]`, rad.
    pub(super) c: Vector3<f64>,
    /// `[attitude; bias]` with `c`.
    pub(super) pxc: SMatrix<f64, 6, 3>,
    /// `c` with itself.
    pub(super) pcc: Matrix3<f64>,
    /// The stationary variance of each axis, rad².
    var: Vector3<f64>,
    /// The correlation time, s. With rate-map states beside these, their covariance with
    /// `c` is the rate map's (`rate_map::Blocks::pec`).
    tau_secs: f64,
}

/// A measurement of the attitude and the slow error: `K` rows `h3` of d(measured)/d(attitude
/// error) and `hc` of d(measured)/d(slow error), and the innovation `z` (its noise is in
/// the inverse innovation covariance the update is given).
pub(super) struct Measurement<const K: usize> {
    pub(super) h3: SMatrix<f64, K, 3>,
    pub(super) hc: SMatrix<f64, K, 3>,
    pub(super) z: SVector<f64, K>,
}

impl SlowError {
    pub(super) fn new(cfg: crate::config::SlowErrorStates) -> Self {
        let var = Vector3::from(cfg.sigma_rad).map(|s| s * s);
        Self {
            c: Vector3::zeros(),
            pxc: SMatrix::zeros(),
            pcc: Matrix3::from_diagonal(&var),
            var,
            tau_secs: cfg.tau_secs,
        }
    }

    /// A fix's own slow 1σ per Euler axis, rad: the stationary 1σ from here on (the
    /// covariance follows it within the correlation time).
    pub(super) fn set_sigma(&mut self, sigma_rad: [f64; 3]) {
        // Beyond π an angle's 1σ says nothing more (and its square could overflow).
        self.var = Vector3::from(sigma_rad).map(|s| {
            let s = s.min(std::f64::consts::PI);
            s * s
        });
    }

    /// The estimate of the fixes' slow error `[yaw, pitch, roll]`, rad.
    pub(super) fn estimate(&self) -> [f64; 3] {
        self.c.into()
    }

    /// What a fix is expected to read beyond the attitude, in the error frame: `W ĉ`.
    pub(super) fn expected(&self, w: &Matrix3<f64>) -> Vector3<f64> {
        w * self.c
    }

    /// What the slow error adds to a full fix's innovation covariance `H P Hᵀ + R` beyond
    /// `P_aa + R`: `P_ac Wᵀ + W P_ca + W P_cc Wᵀ`.
    pub(super) fn innovation_covariance(&self, w: &Matrix3<f64>) -> Matrix3<f64> {
        let pac = self.pxc.fixed_rows::<3>(0);
        let cross = pac * w.transpose();
        cross + cross.transpose() + w * self.pcc * w.transpose()
    }

    /// The decay of the slow errors over `dt` seconds, `e^{−Δt/τ}`.
    pub(super) fn decay(&self, dt: f64) -> f64 {
        (-dt / self.tau_secs).exp()
    }

    /// Folds over `dt` seconds: `phi` the 6-state model's transition; with rate-map states
    /// beside these, `through_e` the attitude rows of `Φ_xe P_ec`
    /// ([`RateMap::fold_slow_error`], which decays `P_ec`), zero without. `P_xx` (and the
    /// rate map's blocks) are folded by the caller.
    ///
    /// [`RateMap::fold_slow_error`]: super::rate_map::RateMap::fold_slow_error
    pub(super) fn fold(&mut self, phi: &Matrix6<f64>, through_e: &Matrix3<f64>, dt: f64) {
        let a = self.decay(dt);
        self.c *= a;
        // Φ = [[A, B, 0], [0, I, 0], [0, 0, a I]] on [x; e; c]: P_xc' = (A P_xc + B P_ec) a.
        let mut pxc = phi * self.pxc;
        let mut pac = pxc.fixed_rows_mut::<3>(0);
        pac += through_e;
        self.pxc = pxc * a;
        let p = self.pcc * (a * a) + Matrix3::from_diagonal(&(self.var * (1.0 - a * a)));
        self.pcc = (p + p.transpose()) * 0.5;
    }

    /// The Kalman update of `[attitude; bias; c]` by `m` with the inverse innovation
    /// covariance `s_inv`: the `[attitude; bias]` correction and the new `P_xx`; `c` and
    /// its blocks are updated here.
    pub(super) fn update<const K: usize>(
        &mut self,
        pxx: &Matrix6<f64>,
        m: &Measurement<K>,
        s_inv: &SMatrix<f64, K, K>,
    ) -> (Vector6<f64>, Matrix6<f64>) {
        let Measurement { h3, hc, z } = m;
        // P Hᵀ by blocks: the x rows and the c rows.
        let phx: SMatrix<f64, 6, K> =
            pxx.fixed_columns::<3>(0) * h3.transpose() + self.pxc * hc.transpose();
        let phc: SMatrix<f64, 3, K> =
            self.pxc.fixed_rows::<3>(0).transpose() * h3.transpose() + self.pcc * hc.transpose();
        let kx = phx * s_inv;
        let kc = phc * s_inv;
        // P − K (H P), H P = (P Hᵀ)ᵀ.
        let pxx_new = pxx - kx * phx.transpose();
        let pxc_new = self.pxc - kx * phc.transpose();
        let pcc_new = self.pcc - kc * phc.transpose();
        self.pxc = pxc_new;
        self.pcc = (pcc_new + pcc_new.transpose()) * 0.5;
        self.c += kc * z;
        (kx * z, (pxx_new + pxx_new.transpose()) * 0.5)
    }

    /// After a reset onto a fix (the attitude set to it, `P_aa` its white covariance in the
    /// error frame): the fix carried the slow error, so the attitude's error is its
    /// negative. `ĉ = 0`, `P_cc` the stationary one, `P_ac = −W P_cc`; returns what the
    /// attitude block gains, `W P_cc Wᵀ`.
    pub(super) fn reset(&mut self, w: &Matrix3<f64>) -> Matrix3<f64> {
        self.c = Vector3::zeros();
        self.pcc = Matrix3::from_diagonal(&self.var);
        self.pxc = SMatrix::zeros();
        let wp = w * self.pcc;
        self.pxc.fixed_rows_mut::<3>(0).copy_from(&(-wp));
        wp * w.transpose()
    }

    /// `P_xx` given the slow error: the Schur complement `P_xx − P_xc P_cc⁻¹ P_cx`, what
    /// the fixes and the gyro know of the attitude beyond the slow error (the designed
    /// steady state, which convergence is judged against, knows none).
    pub(super) fn given(&self, pxx: &Matrix6<f64>) -> Option<Matrix6<f64>> {
        let inv = self.pcc.try_inverse()?;
        Some(pxx - self.pxc * inv * self.pxc.transpose())
    }
}

#[cfg(test)]
mod tests {
    use super::{Measurement, SlowError};
    use crate::config::SlowErrorStates;
    use nalgebra::{Matrix3, Matrix6, SMatrix, SVector};

    /// The 9-state covariance `[[P_xx, P_xc], [P_cx, P_cc]]`.
    fn whole(pxx: &Matrix6<f64>, s: &SlowError) -> SMatrix<f64, 9, 9> {
        let mut p = SMatrix::<f64, 9, 9>::zeros();
        p.fixed_view_mut::<6, 6>(0, 0).copy_from(pxx);
        p.fixed_view_mut::<6, 3>(0, 6).copy_from(&s.pxc);
        p.fixed_view_mut::<3, 6>(6, 0).copy_from(&s.pxc.transpose());
        p.fixed_view_mut::<3, 3>(6, 6).copy_from(&s.pcc);
        p
    }

    /// A filled symmetric positive definite 9 × 9 covariance, split into the blocks.
    fn filled() -> (Matrix6<f64>, SlowError) {
        let a = SMatrix::<f64, 9, 9>::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.01 - 0.04);
        let p = a * a.transpose() + SMatrix::<f64, 9, 9>::identity() * 0.02;
        let mut s = SlowError::new(SlowErrorStates {
            sigma_rad: [0.01, 0.02, 0.03],
            tau_secs: 60.0,
        });
        s.pxc = p.fixed_view::<6, 3>(0, 6).into_owned();
        s.pcc = p.fixed_view::<3, 3>(6, 6).into_owned();
        s.c = nalgebra::Vector3::new(0.001, -0.002, 0.003);
        (p.fixed_view::<6, 6>(0, 0).into_owned(), s)
    }

    #[test]
    fn the_blocks_fold_and_update_as_the_whole_matrices_do() {
        let (pxx, mut s) = filled();
        let p = whole(&pxx, &s);
        // Fold: Φ = diag(Φ_xx, a I), Q = diag(0, var (1 − a²)).
        let phi_xx = Matrix6::from_fn(|i, j| {
            if i == j {
                1.0
            } else {
                0.01 * (i + 2 * j) as f64
            }
        });
        let dt = 0.5;
        let a = (-dt / 60.0f64).exp();
        let mut phi = SMatrix::<f64, 9, 9>::identity() * a;
        phi.fixed_view_mut::<6, 6>(0, 0).copy_from(&phi_xx);
        let mut q = SMatrix::<f64, 9, 9>::zeros();
        for i in 0..3 {
            q[(6 + i, 6 + i)] = s.var[i] * (1.0 - a * a);
        }
        let folded = phi * p * phi.transpose() + q;
        s.fold(&phi_xx, &Matrix3::zeros(), dt);
        let pxx_f = phi_xx * pxx * phi_xx.transpose();
        assert!((whole(&pxx_f, &s) - folded).amax() < 1e-15);
        // Update: H = [h3 0 hc].
        let h3 = SMatrix::<f64, 3, 3>::from_fn(|i, j| if i == j { 1.0 } else { 0.1 });
        let hc = SMatrix::<f64, 3, 3>::from_fn(|i, j| if i == j { 0.9 } else { -0.05 * j as f64 });
        let mut h = SMatrix::<f64, 3, 9>::zeros();
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&h3);
        h.fixed_view_mut::<3, 3>(0, 6).copy_from(&hc);
        let r = Matrix3::from_diagonal(&nalgebra::Vector3::new(1e-3, 2e-3, 3e-3));
        let z = SVector::<f64, 3>::new(0.01, -0.02, 0.005);
        let sm = h * folded * h.transpose() + r;
        let s_inv = sm.try_inverse().unwrap();
        let k = folded * h.transpose() * s_inv;
        let post = (SMatrix::<f64, 9, 9>::identity() - k * h) * folded;
        let c_before = s.c;
        let (dx, pxx_new) = s.update(&pxx_f, &Measurement { h3, hc, z }, &s_inv);
        assert!((whole(&pxx_new, &s) - post).amax() < 1e-14);
        let dxc = k * z;
        assert!((dx - dxc.fixed_rows::<6>(0)).amax() < 1e-15);
        assert!((s.c - c_before - dxc.fixed_rows::<3>(6)).amax() < 1e-15);
        // The innovation covariance beyond P_aa + R.
        let extra = s.innovation_covariance(&hc);
        let mut h_id = SMatrix::<f64, 3, 9>::zeros();
        h_id.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        h_id.fixed_view_mut::<3, 3>(0, 6).copy_from(&hc);
        let p_now = whole(&pxx_new, &s);
        let full = h_id * p_now * h_id.transpose();
        assert!((full - p_now.fixed_view::<3, 3>(0, 0) - extra).amax() < 1e-15);
    }

    #[test]
    fn a_fix_s_slow_sigma_sizes_the_states_within_an_angle() {
        let (_, mut s) = filled();
        s.set_sigma([0.001, 0.0, 1e200]);
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        assert_eq!(s.var, nalgebra::Vector3::new(1e-6, 0.0, pi2));
        // The covariance follows it: no overflow, the decayed prior plus the drive.
        s.fold(&Matrix6::identity(), &Matrix3::zeros(), 30.0);
        assert!(s.pcc.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn a_reset_makes_the_attitude_error_the_negative_of_the_slow_error() {
        let (_, mut s) = filled();
        let w = Matrix3::from_fn(|i, j| if i == j { 1.0 } else { 0.2 });
        let gained = s.reset(&w);
        assert_eq!(s.c, nalgebra::Vector3::zeros());
        assert_eq!(s.pcc, Matrix3::from_diagonal(&s.var));
        // δθ = −W c: Cov(δθ) = W P_cc Wᵀ, Cov(δθ, c) = −W P_cc.
        assert!((gained - w * s.pcc * w.transpose()).amax() < 1e-18);
        assert!((s.pxc.fixed_rows::<3>(0) + w * s.pcc).amax() < 1e-18);
        assert_eq!(s.pxc.fixed_rows::<3>(3), SMatrix::<f64, 3, 3>::zeros());
    }
}
