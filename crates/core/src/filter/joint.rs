//! The rate-map states ([`Config::rate_map_states`]) and the GPS slow-error states
//! ([`Config::gps_slow_error`]) together: the whole state `[x; e; c]` (`x` the filter's
//! attitude and bias, `e` the m rate-map states, `c` the three slow errors), whose
//! covariance is kept in the two modules' blocks plus `P_ec` (m × 3, in the slow-error
//! states). Each set alone keeps its own fixed-size algebra; together, a fix's update is
//! done on the whole covariance as one dense matrix (up to 27 × 27, once a fix: these are
//! states for aerobatics with a carrier-phase receiver, not the default filter), and the
//! fold is each module's with `P_xc` taking the rate map's `Φ_xe P_ec` term
//! ([`SlowError::fold`]).
//!
//! [`Config::rate_map_states`]: crate::Config::rate_map_states
//! [`Config::gps_slow_error`]: crate::Config::gps_slow_error

use super::rate_map::{Measurement, RateMap};
use super::slow_error::SlowError;
use nalgebra::{DMatrix, DVector, Matrix6, SMatrix, Vector6};

/// The whole covariance of `[x; e; c]` from `P_xx` and the two modules' blocks.
fn whole(pxx: &Matrix6<f64>, rm: &RateMap, slow: &SlowError) -> DMatrix<f64> {
    let m = rm.len();
    let (pxe, pee) = rm.blocks();
    let (pxc, pcc) = slow.blocks();
    let pec = slow.pec.clone().unwrap_or_else(|| DMatrix::zeros(m, 3));
    let n = 6 + m + 3;
    let mut p = DMatrix::zeros(n, n);
    let (e0, c0) = (6, 6 + m);
    for i in 0..6 {
        for j in 0..6 {
            p[(i, j)] = pxx[(i, j)];
        }
        for j in 0..m {
            p[(i, e0 + j)] = pxe[(i, j)];
            p[(e0 + j, i)] = pxe[(i, j)];
        }
        for j in 0..3 {
            p[(i, c0 + j)] = pxc[(i, j)];
            p[(c0 + j, i)] = pxc[(i, j)];
        }
    }
    for i in 0..m {
        for j in 0..m {
            p[(e0 + i, e0 + j)] = pee[(i, j)];
        }
        for j in 0..3 {
            p[(e0 + i, c0 + j)] = pec[(i, j)];
            p[(c0 + j, e0 + i)] = pec[(i, j)];
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            p[(c0 + i, c0 + j)] = pcc[(i, j)];
        }
    }
    p
}

/// The Kalman update of `[x; e; c]` by a measurement of the attitude and the slow error
/// (`H = [h3 0 0 hc]`; `m.s_inv` the inverse of `H P Hᵀ + R`, the innovation covariance
/// of this very `P`, so the gain is the optimal one and `P' = P − K (H P)`, symmetrised, is
/// the Joseph form's result without its n³ products): `ê` and `ĉ` and their blocks are
/// updated here; returns the `x` correction and the new `P_xx`.
pub(super) fn update<const K: usize>(
    pxx: &Matrix6<f64>,
    rm: &mut RateMap,
    slow: &mut SlowError,
    m: &Measurement<K>,
    hc: &SMatrix<f64, K, 3>,
) -> (Vector6<f64>, Matrix6<f64>) {
    let mut p = whole(pxx, rm, slow);
    let n = p.nrows();
    let c0 = n - 3;
    // H P: H has columns only on the attitude and the slow error.
    let hp = DMatrix::from_fn(K, n, |i, j| {
        (0..3)
            .map(|l| m.h3[(i, l)] * p[(l, j)] + hc[(i, l)] * p[(c0 + l, j)])
            .sum::<f64>()
    });
    // K = (H P)ᵀ S⁻¹ (P symmetric).
    let k = DMatrix::from_fn(n, K, |i, j| {
        (0..K).map(|l| hp[(l, i)] * m.s_inv[(l, j)]).sum::<f64>()
    });
    p.gemm(-1.0, &k, &hp, 1.0);
    let post = (&p + p.transpose()) * 0.5;
    let dx = k * DVector::from_fn(K, |i, _| m.z[i]);
    let me = c0 - 6;
    rm.set(
        &post.view((0, 6), (6, me)).into_owned(),
        &post.view((6, 6), (me, me)).into_owned(),
        &dx.as_slice()[6..c0],
    );
    slow.set(
        &post.view((0, c0), (6, 3)).into_owned(),
        &post.view((c0, c0), (3, 3)).into_owned(),
        &dx.as_slice()[c0..],
    );
    slow.pec = Some(post.view((6, c0), (me, 3)).into_owned());
    (
        Vector6::from_fn(|i, _| dx[i]),
        Matrix6::from_fn(|i, j| post[(i, j)]),
    )
}

/// `P_xx` given both the rate map and the slow error: the Schur complement of their joint
/// block, `P_xx − P_xa P_aa⁻¹ P_axᵀ`, through `P_aa`'s Cholesky factor (`P_xa L⁻ᵀ` squared);
/// `None` if that block is not positive definite.
pub(super) fn given(pxx: &Matrix6<f64>, rm: &RateMap, slow: &SlowError) -> Option<Matrix6<f64>> {
    let p = whole(pxx, rm, slow);
    let n = p.nrows();
    let paa = p.view((6, 6), (n - 6, n - 6)).into_owned();
    let chol = paa.cholesky()?;
    // Y = L⁻¹ P_ax: P_xa P_aa⁻¹ P_ax = Yᵀ Y.
    let mut y = p.view((6, 0), (n - 6, 6)).into_owned();
    if !chol.l_dirty().solve_lower_triangular_mut(&mut y) {
        return None;
    }
    let explained = y.transpose() * &y;
    Some(pxx - Matrix6::from_fn(|i, j| explained[(i, j)]))
}

#[cfg(test)]
mod tests {
    use super::{given, update, whole};
    use crate::config::{CrossAxis, RateMapStates, SlowErrorStates};
    use crate::filter::rate_map::{Measurement, RateMap};
    use crate::filter::slow_error::SlowError;
    use nalgebra::{DMatrix, Matrix3, Matrix6, SMatrix, UnitQuaternion, Vector3};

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
        })
        .beside_rate_map(rm.len());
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
            let (_, pee) = rm.blocks();
            slow.fold(&phi, Some(&b), dt);
            pxx = rm.fold(&pxx, &phi, &q6, &q, dt);
            let folded = whole(&pxx, &rm, &slow);
            let (_, pee_after) = rm.blocks();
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
            let (dx, new_pxx) = update(&pxx, &mut rm, &mut slow, &meas, &w);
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
        assert!(slow.pec.as_ref().unwrap().amax() > 0.0);
        // Given both, nothing is left of what they explain: the Schur complement is
        // symmetric and no larger than P_xx on the diagonal.
        let g = given(&pxx, &rm, &slow).unwrap();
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
