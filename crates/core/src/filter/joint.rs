//! The rate-map states ([`Config::rate_map_states`]) and the GPS slow-error states
//! ([`Config::gps_slow_error`]) together: the whole state `[x; e; c]` (`x` the filter's
//! attitude and bias, `e` the m rate-map states, `c` the three slow errors), whose
//! covariance is kept in the two modules' blocks plus `P_ec` (m × 3, beside the rate map's
//! own: `rate_map::Blocks::pec`). Each set alone keeps its own algebra; together, a fix's
//! update and the covariance given both are done here by the same blocks, of fixed size
//! (no heap, no whole matrix: with all 18 rate-map states the whole one is 27 × 27), and
//! the fold is each module's with `P_xc` taking the rate map's `Φ_xe P_ec` term
//! ([`SlowError::fold`]).
//!
//! [`Config::rate_map_states`]: crate::Config::rate_map_states
//! [`Config::gps_slow_error`]: crate::Config::gps_slow_error

use super::rate_map::{Blocks, Measurement};
use super::slow_error::SlowError;
use nalgebra::{Matrix6, SMatrix, SVector, Vector6};

/// The Kalman update of `[x; e; c]` by a measurement of the attitude and the slow error
/// (`H = [h3 0 0 hc]`; `m.s_inv` the inverse of `H P Hᵀ + R`, the innovation covariance
/// of this very `P`, so the gain is the optimal one and `P' = P − K (H P)`, symmetrised, is
/// the Joseph form's result without its n³ products), by blocks: `P Hᵀ`'s rows for `x`,
/// `e` and `c`, the gain's, and each block of `P'`, the off-diagonal ones the mean of the
/// two products that meet there (what symmetrising the whole matrix does). `c`, `ĉ` and
/// the blocks of `e` are updated here; returns the `x` and `e` corrections and the new
/// `P_xx`.
pub(super) fn update<const M: usize, const K: usize>(
    pxx: &Matrix6<f64>,
    b: &mut Blocks<M>,
    slow: &mut SlowError,
    m: &Measurement<K>,
    hc: &SMatrix<f64, K, 3>,
) -> (Vector6<f64>, SVector<f64, M>, Matrix6<f64>) {
    let h3t = m.h3.transpose();
    let hct = hc.transpose();
    // P Hᵀ: H has columns only on the attitude (x's first three) and the slow error.
    let phx: SMatrix<f64, 6, K> = pxx.fixed_columns::<3>(0) * h3t + slow.pxc * hct;
    let phe: SMatrix<f64, M, K> = b.pxe.fixed_rows::<3>(0).transpose() * h3t + b.pec * hct;
    let phc: SMatrix<f64, 3, K> = slow.pxc.fixed_rows::<3>(0).transpose() * h3t + slow.pcc * hct;
    // K = P Hᵀ S⁻¹.
    let kx = phx * m.s_inv;
    let ke = phe * m.s_inv;
    let kc = phc * m.s_inv;
    let pxx_new = pxx - kx * phx.transpose();
    let pee = b.pee - ke * phe.transpose();
    let pcc = slow.pcc - kc * phc.transpose();
    b.pxe -= (kx * phe.transpose() + phx * ke.transpose()) * 0.5;
    b.pec -= (ke * phc.transpose() + phe * kc.transpose()) * 0.5;
    b.pee = (pee + pee.transpose()) * 0.5;
    slow.pxc -= (kx * phc.transpose() + phx * kc.transpose()) * 0.5;
    slow.pcc = (pcc + pcc.transpose()) * 0.5;
    slow.c += kc * m.z;
    (kx * m.z, ke * m.z, (pxx_new + pxx_new.transpose()) * 0.5)
}

/// `P_xx` given both the rate map and the slow error: the Schur complement of their joint
/// block, `P_xx − P_xa P_aa⁻¹ P_axᵀ` (`a = [e; c]`), taken in two steps: given `c` first
/// (`P_xx`, `P_xe` and `P_ee` each less its product through `P_cc⁻¹`), then given `e` of
/// what is left, each through its Cholesky factor (`P_·c L_c⁻ᵀ` squared); `None` if
/// `P_aa` is not positive definite (one of the two factors fails).
pub(super) fn given<const M: usize>(
    pxx: &Matrix6<f64>,
    b: &Blocks<M>,
    slow: &SlowError,
) -> Option<Matrix6<f64>> {
    let lc = slow.pcc.cholesky()?;
    // Y = L_c⁻¹ P_c·: P_·c P_cc⁻¹ P_c· = Yᵀ Y.
    let yx = lc.l_dirty().solve_lower_triangular(&slow.pxc.transpose())?;
    let ye = lc.l_dirty().solve_lower_triangular(&b.pec.transpose())?;
    let pxx_c = pxx - yx.transpose() * yx;
    let pxe_c = b.pxe - yx.transpose() * ye;
    let pee_c = b.pee - ye.transpose() * ye;
    let le = pee_c.cholesky()?;
    let y = le.l_dirty().solve_lower_triangular(&pxe_c.transpose())?;
    Some(pxx_c - y.transpose() * y)
}

#[cfg(test)]
mod tests {
    use crate::config::{CrossAxis, RateMapStates, SlowErrorStates};
    use crate::filter::rate_map::{Measurement, RateMap};
    use crate::filter::slow_error::SlowError;
    use nalgebra::{DMatrix, Matrix3, Matrix6, SMatrix, UnitQuaternion, Vector3};

    /// The whole covariance of `[x; e; c]` from `P_xx` and the two modules' blocks.
    fn whole(pxx: &Matrix6<f64>, rm: &RateMap, slow: &SlowError) -> DMatrix<f64> {
        let m = rm.len();
        let (pxe, pee, pec) = rm.blocks();
        let n = 6 + m + 3;
        let (e0, c0) = (6, 6 + m);
        DMatrix::from_fn(n, n, |i, j| {
            let (lo, hi) = (i.min(j), i.max(j));
            match (lo < e0, lo < c0, hi < e0, hi < c0) {
                (true, _, true, _) => pxx[(lo, hi)],
                (true, _, false, true) => pxe[(lo, hi - e0)],
                (true, _, false, false) => slow.pxc[(lo, hi - c0)],
                (false, true, _, true) => pee[(lo - e0, hi - e0)],
                (false, true, _, false) => pec[(lo - e0, hi - c0)],
                _ => slow.pcc[(lo - c0, hi - c0)],
            }
        })
    }

    /// `Φ P Φᵀ + Q` on the whole `[x; e; c]` with `Φ = [[A, B, 0], [0, I, 0], [0, 0, a I]]`:
    /// `Q` the 6-state model's on `x`, the random walks' (the diagonal of `dee`) on `e`, the
    /// drive that keeps the slow errors' 1σ (0.01 / 0.02 / 0.03) on `c`.
    fn whole_fold(
        p: &DMatrix<f64>,
        phi: &Matrix6<f64>,
        q6: &Matrix6<f64>,
        b: &DMatrix<f64>,
        dee: &DMatrix<f64>,
        a: f64,
    ) -> DMatrix<f64> {
        let n = p.nrows();
        let m = n - 9;
        let mut phi_w = DMatrix::identity(n, n);
        let mut q_w = DMatrix::zeros(n, n);
        for i in 0..6 {
            for j in 0..6 {
                phi_w[(i, j)] = phi[(i, j)];
                q_w[(i, j)] = q6[(i, j)];
            }
            for j in 0..m {
                phi_w[(i, 6 + j)] = b[(i, j)];
            }
        }
        for j in 0..m {
            q_w[(6 + j, 6 + j)] = dee[(j, j)];
        }
        let var = [1e-4, 4e-4, 9e-4];
        for i in 0..3 {
            phi_w[(6 + m + i, 6 + m + i)] = a;
            q_w[(6 + m + i, 6 + m + i)] = var[i] * (1.0 - a * a);
        }
        &phi_w * p * phi_w.transpose() + q_w
    }

    /// The three sets folded and updated together give what the whole matrices give:
    /// `Φ P Φᵀ + Q` with `Φ = [[A, B, 0], [0, I, 0], [0, 0, a I]]`, then the Joseph form
    /// with `H = [I 0 0 W]`.
    #[test]
    fn the_three_sets_fold_and_update_as_the_whole_matrices_do() {
        let mut rm = RateMap::new(RateMapStates::mems(CrossAxis::Mounting));
        let mut slow = SlowError::new(SlowErrorStates {
            sigma_rad: [0.01, 0.02, 0.03],
            tau_secs: 60.0,
        });
        let m = rm.len();
        let mut q = UnitQuaternion::identity();
        let pxx0 = Matrix6::from_fn(|i, j| if i == j { 1e-4 * (i + 1) as f64 } else { 1e-6 });
        let phi = Matrix6::from_fn(|i, j| {
            if i == j {
                1.0
            } else if i < 3 && j >= 3 {
                -0.5 * if i + 3 == j { 1.0 } else { 0.01 }
            } else {
                0.0
            }
        });
        let q6 = Matrix6::from_diagonal(&nalgebra::Vector6::from_fn(|i, _| 1e-7 * (i + 1) as f64));
        let dt = 0.5;
        let a = (-dt / 60.0f64).exp();
        // Two folds and updates, so that P_ec is not zero when the second fold uses it.
        let mut pxx = pxx0;
        for round in 0..2 {
            // Some turning, so that Φ_xe is not zero.
            for k in 0..50 {
                let r = Vector3::new(0.5, -0.3 + 0.01 * f64::from(k), 0.2 * f64::from(round));
                q *= UnitQuaternion::from_scaled_axis(r * 0.01);
                rm.accumulate(&q, &r, &Vector3::zeros(), 0.01);
            }
            let before = whole(&pxx, &rm, &slow);
            let b = rm.phi_xe(&q);
            let (_, pee, _) = rm.blocks();
            let through_e = rm.fold_slow_error(&q, slow.decay(dt));
            slow.fold(&phi, &through_e, dt);
            pxx = rm.fold(&pxx, &phi, &q6, &q, dt);
            let folded = whole(&pxx, &rm, &slow);
            let (_, pee_after, _) = rm.blocks();
            let want = whole_fold(&before, &phi, &q6, &b, &(pee_after - pee), a);
            assert!((&folded - &want).amax() < 1e-15, "fold {round}");
            let n = folded.nrows();

            let w = Matrix3::from_fn(|i, j| if i == j { 1.0 } else { 0.1 });
            let r = Matrix3::from_diagonal(&Vector3::new(1e-5, 2e-5, 3e-5));
            let mut h = DMatrix::zeros(3, n);
            for i in 0..3 {
                h[(i, i)] = 1.0;
                for j in 0..3 {
                    h[(i, 6 + m + j)] = w[(i, j)];
                }
            }
            let rd = DMatrix::from_fn(3, 3, |i, j| r[(i, j)]);
            let s = &h * &folded * h.transpose() + &rd;
            let s_inv = s.clone().try_inverse().unwrap();
            let k = &folded * h.transpose() * &s_inv;
            let ikh = DMatrix::identity(n, n) - &k * &h;
            let want = &ikh * &folded * ikh.transpose() + &k * &rd * k.transpose();
            let z = Vector3::new(0.002, -0.001, 0.0005);
            let want_dx = &k * DMatrix::from_column_slice(3, 1, z.as_slice());
            let c_before = slow.estimate();
            let meas = Measurement {
                h3: Matrix3::identity(),
                z,
                r,
                s_inv: SMatrix::<f64, 3, 3>::from_fn(|i, j| s_inv[(i, j)]),
            };
            let (dx, new_pxx) = rm.update_with_slow_error(&pxx, &mut slow, &meas, &w);
            pxx = new_pxx;
            assert!(
                (whole(&pxx, &rm, &slow) - &want).amax() < 1e-15,
                "update {round}"
            );
            for i in 0..6 {
                assert!((dx[i] - want_dx[i]).abs() < 1e-15);
            }
            let c = slow.estimate();
            for i in 0..3 {
                assert!((c[i] - c_before[i] - want_dx[6 + m + i]).abs() < 1e-15);
            }
        }
        assert!(rm.blocks().2.amax() > 0.0);
        // Given both, nothing is left of what they explain: the Schur complement is
        // symmetric and no larger than P_xx on the diagonal.
        let g = rm.given_with_slow_error(&pxx, &slow).unwrap();
        let p = whole(&pxx, &rm, &slow);
        let n = p.nrows();
        let pxa = p.view((0, 6), (6, n - 6));
        let paa_inv = p
            .view((6, 6), (n - 6, n - 6))
            .into_owned()
            .try_inverse()
            .unwrap();
        let want = DMatrix::from_fn(6, 6, |i, j| pxx[(i, j)]) - pxa * paa_inv * pxa.transpose();
        assert!((DMatrix::from_fn(6, 6, |i, j| g[(i, j)]) - want).amax() < 1e-15);
        for i in 0..6 {
            assert!(g[(i, i)] <= pxx[(i, i)] && g[(i, i)] > 0.0);
        }
    }
}
