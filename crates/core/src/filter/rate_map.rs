//! Optional states for the gyro's rate-map error ([`Config::rate_map_states`]): each axis'
//! scale-factor error and, with `misalignment`, the six cross-axis couplings.
//!
//! The gyro reads `ω_m = (I + E) ω + b`: `E`'s diagonal is the scale-factor error, its
//! off-diagonal terms the cross-axis coupling. The filter corrects each sample with its
//! estimate `Ê` (`ω ≈ r − Ê r`, `r = ω_m − b̂`, first order in `E`, which is about 1 %),
//! and the error `δE = E − Ê` drives the body-frame attitude error as the bias error does:
//! `δθ̇ = −[ω×] δθ − δb − δE r`. Over an interval the attitude error gains
//! `Φ_aE = −C(t₁)ᵀ ∫ C(τ) Ω(r(τ)) dτ` (`C` nav-from-body, `Ω(r) δe = δE r`), so each gyro
//! sample adds its term to a 3 × 9 running integral (about 30 multiplications), and the
//! covariance of `[attitude; bias; e]` is folded at the fixes as the rest of it is: the
//! per-sample cost stays one attitude step plus that sum. `E` shows only while the body
//! turns, so the fixes weigh it through a Kalman gain always (a constant gain designed for
//! no motion would never learn it).
//!
//! [`Config::rate_map_states`]: crate::Config::rate_map_states

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, UnitQuaternion, Vector3};

/// Which of `E`'s terms are states (`e`, in this order): the diagonal, or all nine row by
/// row.
const SCALE: [usize; 3] = [0, 4, 8];
const FULL: [usize; 9] = [0, 1, 2, 3, 4, 5, 6, 7, 8];

/// The rate-map states and the covariance of the whole state with them.
#[derive(Clone, Debug)]
pub(super) struct RateMap {
    /// Row-major indices into `E` of the states.
    terms: &'static [usize],
    /// The estimate `Ê`.
    e: Matrix3<f64>,
    /// Covariance of `[attitude error; bias error; e]`; its 6 × 6 block is the filter's
    /// `Covariance::p`, kept equal to it.
    p: DMatrix<f64>,
    /// `∫ C(τ) Ω(r(τ)) dτ` since the covariance's time; column `3i + j` is `C[:, i] r_j`.
    g: SMatrix<f64, 3, 9>,
    initial_var: f64,
    rw_var_per_sec: f64,
}

impl RateMap {
    pub(super) fn new(cfg: crate::config::RateMapStates) -> Self {
        let terms: &'static [usize] = if cfg.misalignment { &FULL } else { &SCALE };
        let n = 6 + terms.len();
        let initial_var = cfg.initial_sigma * cfg.initial_sigma;
        let mut p = DMatrix::zeros(n, n);
        for i in 6..n {
            p[(i, i)] = initial_var;
        }
        Self {
            terms,
            e: Matrix3::zeros(),
            p,
            g: SMatrix::zeros(),
            initial_var,
            rw_var_per_sec: cfg.random_walk_per_sqrt_sec * cfg.random_walk_per_sqrt_sec,
        }
    }

    /// The rate of a bias-corrected sample `r`, corrected for `Ê`.
    pub(super) fn corrected(&self, r: &Vector3<f64>) -> Vector3<f64> {
        r - self.e * r
    }

    /// One gyro sample's term of the running integral: `r` over `dt` at attitude `q`.
    pub(super) fn accumulate(&mut self, q: &UnitQuaternion<f64>, r: &Vector3<f64>, dt: f64) {
        let c = q.to_rotation_matrix();
        let c = c.matrix();
        for i in 0..3 {
            let col = c.column(i);
            for j in 0..3 {
                let w = r[j] * dt;
                let mut g = self.g.column_mut(3 * i + j);
                g += col * w;
            }
        }
    }

    /// The whole covariance.
    pub(super) fn p(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// Sets the whole covariance (symmetrised); its 6 × 6 block, for the filter's own copy.
    pub(super) fn set_p(&mut self, p: &DMatrix<f64>) -> nalgebra::Matrix6<f64> {
        self.p = (p + p.transpose()) * 0.5;
        self.p.fixed_view::<6, 6>(0, 0).into_owned()
    }

    /// Folds the covariance over `dt` s: `phi` and `q` are the 6-state model's, `now` the
    /// attitude at the end of the interval. The running integral starts again.
    pub(super) fn fold(
        &mut self,
        phi: &nalgebra::Matrix6<f64>,
        q: &nalgebra::Matrix6<f64>,
        now: &UnitQuaternion<f64>,
        dt: f64,
    ) -> nalgebra::Matrix6<f64> {
        let n = self.p.nrows();
        let mut phi_n = DMatrix::identity(n, n);
        phi_n.view_mut((0, 0), (6, 6)).copy_from(phi);
        let phi_ae = -(now.to_rotation_matrix().matrix().transpose() * self.g);
        for (k, &term) in self.terms.iter().enumerate() {
            phi_n
                .view_mut((0, 6 + k), (3, 1))
                .copy_from(&phi_ae.column(term));
        }
        let mut q_n = DMatrix::zeros(n, n);
        q_n.view_mut((0, 0), (6, 6)).copy_from(q);
        for i in 6..n {
            q_n[(i, i)] = self.rw_var_per_sec * dt;
        }
        self.g = SMatrix::zeros();
        let p = &phi_n * &self.p * phi_n.transpose() + q_n;
        self.set_p(&p)
    }

    /// A reset of the attitude: `p6` the new 6 × 6 covariance; what was learnt of `E` is
    /// kept (the reset is about the attitude), its correlation with the rest forgotten.
    pub(super) fn reset(&mut self, p6: &nalgebra::Matrix6<f64>, first: bool) {
        let n = self.p.nrows();
        let mut p = DMatrix::zeros(n, n);
        p.view_mut((0, 0), (6, 6)).copy_from(p6);
        for i in 6..n {
            for j in 6..n {
                p[(i, j)] = if first {
                    if i == j { self.initial_var } else { 0.0 }
                } else {
                    self.p[(i, j)]
                };
            }
        }
        if first {
            self.e = Matrix3::zeros();
        }
        self.p = p;
        self.g = SMatrix::zeros();
    }

    /// The covariance of `[attitude; bias]` given the rate map (the Schur complement of its
    /// block); `None` if that block cannot be inverted.
    pub(super) fn given_rate_map(&self) -> Option<nalgebra::Matrix6<f64>> {
        let n = self.p.nrows();
        let m = n - 6;
        let p_xe = self.p.view((0, 6), (6, m));
        let p_ee_inv = self.p.view((6, 6), (m, m)).into_owned().try_inverse()?;
        let given = self.p.view((0, 0), (6, 6)) - p_xe * p_ee_inv * p_xe.transpose();
        Some(nalgebra::Matrix6::from_iterator(given.iter().copied()))
    }

    /// Adds the rate-map part of a state correction (`dx[6..]`).
    pub(super) fn apply(&mut self, dx: &DVector<f64>) {
        for (k, &term) in self.terms.iter().enumerate() {
            self.e[(term / 3, term % 3)] += dx[6 + k];
        }
    }

    /// The cross-axis couplings are states too.
    pub(super) fn misalignment(&self) -> bool {
        self.terms.len() == 9
    }

    /// The estimated scale-factor errors `[p, q, r]` (fractions).
    pub(super) fn scale(&self) -> [f64; 3] {
        [self.e[(0, 0)], self.e[(1, 1)], self.e[(2, 2)]]
    }

    /// The estimated cross-axis couplings `[xy, xz, yx, yz, zx, zy]` (row axis reads that
    /// fraction of the column axis' rate), with misalignment states.
    pub(super) fn cross_axis(&self) -> Option<[f64; 6]> {
        self.misalignment().then(|| {
            let e = &self.e;
            [
                e[(0, 1)],
                e[(0, 2)],
                e[(1, 0)],
                e[(1, 2)],
                e[(2, 0)],
                e[(2, 1)],
            ]
        })
    }
}
