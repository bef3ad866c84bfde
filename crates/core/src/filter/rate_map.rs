//! Optional states for the gyro's rate-map error ([`Config::rate_map_states`]): each axis'
//! scale-factor error and, with [`CrossAxis::Full`], the six cross-axis couplings, or with
//! [`CrossAxis::Mounting`] three mounting angles (the couplings' skew part: the triad
//! turned as a whole against the GPS's body frame); optionally also the nine terms of its
//! g-sensitivity `G`.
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
//! The covariance is kept in blocks of fixed size (no heap, no loops over zeros): the
//! filter's own 6 × 6 `P_xx`, and here `P_xe` (6 × m) and `P_ee` (m × m), m = 3, 6 or 9
//! (12, 15 or 18 with `G`). The fold uses `Φ = [[A, B], [0, I]]` (`B`'s bias rows are zero)
//! and the update a measurement of the attitude alone, `H = [H_a 0]`, so neither forms the
//! whole matrix.
//!
//! The g-sensitivity is the same algebra with the specific force in place of the rate: the
//! gyro reads `… + G d` (`d = f − (0, 0, −g)`, the specific force less level rest's, so a
//! level, unaccelerated body shows none of it and the bias states keep the rest), the
//! filter corrects by `Ĝ d`, and `δG` drives `δθ̇ = … − δG d`: its columns of the running
//! integral are `C[:, i] d_j` (`Ω` over the 18 columns `[E; G]`). `G` shows only while the
//! specific force changes (pull-ups, turns, a tumble).
//!
//! [`Config::rate_map_states`]: crate::Config::rate_map_states

use super::joint;
use super::slow_error::SlowError;
use crate::config::CrossAxis;
#[cfg(test)]
use nalgebra::DMatrix;
use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

/// A state: up to two columns of the 18 of `[E; G]` (`E` row by row, columns 0–8, then `G`,
/// 9–17) and the sign each enters with (`0.0`: no second column). One column for a term of
/// `E` or `G` of its own; two for a mounting angle, which is two of `E`'s cross-axis terms
/// at once.
type Term = [(usize, f64); 2];

/// A term of `[E; G]` of its own.
const fn own(column: usize) -> Term {
    [(column, 1.0), (column, 0.0)]
}

/// The scale factors: `E`'s diagonal.
const SCALE: [Term; 3] = [own(0), own(4), own(8)];
/// The scale factors and the mounting angles `δ = (δx, δy, δz)`, a small rotation of the
/// gyro triad from the GPS's body frame (`E`'s skew part `−[δ×]`: `E_yz = δx = −E_zy`,
/// `E_zx = δy = −E_xz`, `E_xy = δz = −E_yx`).
const MOUNTING: [Term; 6] = [
    own(0),
    own(4),
    own(8),
    [(5, 1.0), (7, -1.0)],
    [(6, 1.0), (2, -1.0)],
    [(1, 1.0), (3, -1.0)],
];
/// All nine of `E`.
const FULL: [Term; 9] = [
    own(0),
    own(1),
    own(2),
    own(3),
    own(4),
    own(5),
    own(6),
    own(7),
    own(8),
];
/// `G`'s nine.
const G_TERMS: [Term; 9] = [
    own(9),
    own(10),
    own(11),
    own(12),
    own(13),
    own(14),
    own(15),
    own(16),
    own(17),
];

/// `a` then `b`.
const fn joined<const A: usize, const B: usize, const N: usize>(
    a: &[Term; A],
    b: &[Term; B],
) -> [Term; N] {
    let mut out = [own(0); N];
    let mut i = 0;
    while i < N {
        out[i] = if i < A { a[i] } else { b[i - A] };
        i += 1;
    }
    out
}

const SCALE_G: [Term; 12] = joined(&SCALE, &G_TERMS);
const MOUNTING_G: [Term; 15] = joined(&MOUNTING, &G_TERMS);
const FULL_G: [Term; 18] = joined(&FULL, &G_TERMS);
/// The first of `G`'s columns.
const G0: usize = 9;

/// A measurement of the attitude alone: `K` rows `h3` of d(measured)/d(attitude error)
/// (`H = [h3 0]`), the innovation `z`, its noise covariance `r` and the inverse innovation
/// covariance `s_inv`.
pub(super) struct Measurement<const K: usize> {
    pub(super) h3: SMatrix<f64, K, 3>,
    pub(super) z: SVector<f64, K>,
    pub(super) r: SMatrix<f64, K, K>,
    pub(super) s_inv: SMatrix<f64, K, K>,
}

/// The covariance blocks of `m` rate-map states with `[attitude; bias]`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Blocks<const M: usize> {
    /// `[attitude; bias]` with `e` (6 × m).
    pub(super) pxe: SMatrix<f64, 6, M>,
    /// `e` with itself (m × m).
    pub(super) pee: SMatrix<f64, M, M>,
    /// `e` with the GPS slow-error states, when the filter has them beside these (m × 3;
    /// zero otherwise; the `crate::filter` module `joint` updates the sets together).
    pub(super) pec: SMatrix<f64, M, 3>,
}

impl<const M: usize> Blocks<M> {
    fn new(var: &SVector<f64, M>) -> Self {
        Self {
            pxe: SMatrix::zeros(),
            pee: SMatrix::from_diagonal(var),
            pec: SMatrix::zeros(),
        }
    }

    /// Folds over an interval: `phi` and `q` the 6-state model's, `b3` the attitude rows of
    /// `Φ_xe` (its bias rows are zero), `qe` each state's random-walk variance added.
    /// Returns the new `P_xx`.
    fn fold(
        &mut self,
        pxx: &Matrix6<f64>,
        phi: &Matrix6<f64>,
        q: &Matrix6<f64>,
        b3: &SMatrix<f64, 3, M>,
        qe: &SVector<f64, M>,
    ) -> Matrix6<f64> {
        let mut b = SMatrix::<f64, 6, M>::zeros();
        b.fixed_rows_mut::<3>(0).copy_from(b3);
        // [[A, B], [0, I]] P [[A, B], [0, I]]ᵀ by blocks, with U = A P_xe:
        // P_xe' = U + B P_ee, P_xx' = A P_xx Aᵀ + B Uᵀ + P_xe' Bᵀ.
        let u = phi * self.pxe;
        let t = u + b * self.pee;
        let p = phi * pxx * phi.transpose() + b * u.transpose() + t * b.transpose() + q;
        self.pxe = t;
        for i in 0..M {
            self.pee[(i, i)] += qe[i];
        }
        self.pee = (self.pee + self.pee.transpose()) * 0.5;
        (p + p.transpose()) * 0.5
    }

    /// The Kalman update by a measurement `m` of the attitude alone, in the Joseph form:
    /// the `[attitude; bias]` correction, `e`'s, and the new `P_xx`.
    fn update<const K: usize>(
        &mut self,
        pxx: &Matrix6<f64>,
        m: &Measurement<K>,
    ) -> (Vector6<f64>, SVector<f64, M>, Matrix6<f64>) {
        let Measurement { h3, z, r, s_inv } = m;
        // H P by blocks; P is symmetric, so the gain P Hᵀ S⁻¹ is (H P)ᵀ S⁻¹.
        let hx: SMatrix<f64, K, 6> = h3 * pxx.fixed_rows::<3>(0);
        let he: SMatrix<f64, K, M> = h3 * self.pxe.fixed_rows::<3>(0);
        let kx = hx.transpose() * s_inv;
        let ke = he.transpose() * s_inv;
        // W = (I − K H) P; then W (I − K H)ᵀ + K R Kᵀ = W − (W Hᵀ) Kᵀ + K R Kᵀ.
        let wxx = pxx - kx * hx;
        let wxe = self.pxe - kx * he;
        let wex = self.pxe.transpose() - ke * hx;
        let wee = self.pee - ke * he;
        let wxh = wxx.fixed_columns::<3>(0) * h3.transpose();
        let weh = wex.fixed_columns::<3>(0) * h3.transpose();
        let rkx = r * kx.transpose();
        let rke = r * ke.transpose();
        let pxx_new = wxx - wxh * kx.transpose() + kx * rkx;
        let pxe_new = wxe - wxh * ke.transpose() + kx * rke;
        let pex_new = wex - weh * kx.transpose() + ke * rkx;
        let pee_new = wee - weh * ke.transpose() + ke * rke;
        self.pxe = (pxe_new + pex_new.transpose()) * 0.5;
        self.pee = (pee_new + pee_new.transpose()) * 0.5;
        (kx * z, ke * z, (pxx_new + pxx_new.transpose()) * 0.5)
    }

    /// `P_xx` given the rate map: the Schur complement `P_xx − P_xe P_ee⁻¹ P_ex`.
    fn given(&self, pxx: &Matrix6<f64>) -> Option<Matrix6<f64>> {
        let inv = self.pee.try_inverse()?;
        Some(pxx - self.pxe * inv * self.pxe.transpose())
    }

    /// After a reset of the attitude: no correlation with it (nor with the slow error, which
    /// starts again with it); `e`'s own covariance kept, or its initial one.
    fn reset(&mut self, initial_var: Option<&SVector<f64, M>>) {
        self.pxe = SMatrix::zeros();
        self.pec = SMatrix::zeros();
        if let Some(v) = initial_var {
            self.pee = SMatrix::from_diagonal(v);
        }
    }
}

/// The Joseph-form update of the 6 states alone (no rate-map states) by a measurement of the
/// attitude: the correction and the new covariance.
pub(super) fn update_6<const K: usize>(
    pxx: &Matrix6<f64>,
    m: &Measurement<K>,
) -> (Vector6<f64>, Matrix6<f64>) {
    let (dx, _, p) = Blocks::<0>::new(&SVector::zeros()).update(pxx, m);
    (dx, p)
}

/// The states `terms`' columns of `phi_ae`.
fn columns<const M: usize>(phi_ae: &SMatrix<f64, 3, 18>, terms: &[Term; M]) -> SMatrix<f64, 3, M> {
    SMatrix::<f64, 3, M>::from_fn(|i, k| {
        let [(a, sa), (b, sb)] = terms[k];
        if sb == 0.0 {
            phi_ae[(i, a)]
        } else {
            sa * phi_ae[(i, a)] + sb * phi_ae[(i, b)]
        }
    })
}

/// Per state of `terms`: `v.rate` for a term of `E`, `v.mounting` for a mounting angle,
/// `v.g` for a term of `G`.
fn per_state<const M: usize>(terms: &[Term; M], v: PerKind) -> SVector<f64, M> {
    SVector::<f64, M>::from_fn(|k, _| match terms[k] {
        [(a, _), _] if a >= G0 => v.g,
        [_, (_, s)] if s != 0.0 => v.mounting,
        _ => v.rate,
    })
}

/// A number for each kind of state (an initial variance, a random walk's).
#[derive(Clone, Copy, Debug)]
struct PerKind {
    rate: f64,
    mounting: f64,
    g: f64,
}

impl PerKind {
    fn times(self, k: f64) -> Self {
        Self {
            rate: self.rate * k,
            mounting: self.mounting * k,
            g: self.g * k,
        }
    }
}

/// The blocks of the scale-factor states, of them with the mounting angles, of all nine of
/// `E`, and of each with `G`'s.
#[derive(Clone, Debug)]
enum Cov {
    Scale(Box<Blocks<3>>),
    Mounting(Box<Blocks<6>>),
    Full(Box<Blocks<9>>),
    ScaleG(Box<Blocks<12>>),
    MountingG(Box<Blocks<15>>),
    FullG(Box<Blocks<18>>),
}

/// `f(blocks, terms)` on whichever blocks `cov` holds, with their terms.
macro_rules! with_blocks {
    ($cov:expr, |$c:ident, $terms:ident| $body:expr) => {
        match $cov {
            Cov::Scale($c) => {
                let $terms = &SCALE;
                $body
            }
            Cov::Mounting($c) => {
                let $terms = &MOUNTING;
                $body
            }
            Cov::Full($c) => {
                let $terms = &FULL;
                $body
            }
            Cov::ScaleG($c) => {
                let $terms = &SCALE_G;
                $body
            }
            Cov::MountingG($c) => {
                let $terms = &MOUNTING_G;
                $body
            }
            Cov::FullG($c) => {
                let $terms = &FULL_G;
                $body
            }
        }
    };
}

/// The rate-map states and their covariance with the rest of the state.
#[derive(Clone, Debug)]
pub(super) struct RateMap {
    /// The estimate `Ê`.
    e: Matrix3<f64>,
    /// The estimate `Ĝ` (zero without its states), rad/s per m/s².
    g_map: Matrix3<f64>,
    /// Their covariance with `[attitude error; bias error]` and with themselves; the 6 × 6
    /// block is the filter's own `Covariance::p`.
    cov: Cov,
    /// `∫ C(τ) Ω(τ) dτ` since the covariance's time; column `3i + j` is `C[:, i] r_j`,
    /// column `9 + 3i + j` `C[:, i] d_j`.
    g: SMatrix<f64, 3, 18>,
    /// Each state's initial variance.
    initial_var: PerKind,
    /// Each state's random-walk variance per second.
    rw_var_per_sec: PerKind,
}

/// `Ê` and `Ĝ` corrected by `de`, one entry per state of `terms`.
fn correct(e: &mut Matrix3<f64>, g_map: &mut Matrix3<f64>, terms: &[Term], de: &[f64]) {
    for (k, term) in terms.iter().enumerate() {
        for &(column, sign) in term {
            if sign == 0.0 {
                continue;
            }
            if column < G0 {
                e[(column / 3, column % 3)] += sign * de[k];
            } else {
                g_map[((column - G0) / 3, (column - G0) % 3)] += sign * de[k];
            }
        }
    }
}

/// Blocks for `terms` with their initial variances.
fn boxed<const M: usize>(terms: &[Term; M], var: PerKind) -> Box<Blocks<M>> {
    Box::new(Blocks::new(&per_state(terms, var)))
}

impl RateMap {
    pub(super) fn new(cfg: crate::config::RateMapStates) -> Self {
        let sq = |x: f64| x * x;
        let var = PerKind {
            rate: sq(cfg.initial_sigma),
            mounting: sq(cfg.mounting_sigma_rad),
            g: cfg.g_sensitivity_sigma.map_or(0.0, sq),
        };
        let with_g = cfg.g_sensitivity_sigma.is_some();
        let cov = match (cfg.cross_axis, with_g) {
            (CrossAxis::None, false) => Cov::Scale(boxed(&SCALE, var)),
            (CrossAxis::Mounting, false) => Cov::Mounting(boxed(&MOUNTING, var)),
            (CrossAxis::Full, false) => Cov::Full(boxed(&FULL, var)),
            (CrossAxis::None, true) => Cov::ScaleG(boxed(&SCALE_G, var)),
            (CrossAxis::Mounting, true) => Cov::MountingG(boxed(&MOUNTING_G, var)),
            (CrossAxis::Full, true) => Cov::FullG(boxed(&FULL_G, var)),
        };
        let rw = sq(cfg.random_walk_per_sqrt_sec);
        Self {
            e: Matrix3::zeros(),
            g_map: Matrix3::zeros(),
            cov,
            g: SMatrix::zeros(),
            initial_var: var,
            rw_var_per_sec: PerKind {
                rate: rw,
                // A mounting angle drifts as the couplings it is made of would.
                mounting: rw,
                g: sq(cfg.g_sensitivity_random_walk_per_sqrt_sec),
            },
        }
    }

    /// The g-sensitivity terms are states.
    pub(super) fn has_g(&self) -> bool {
        matches!(self.cov, Cov::ScaleG(_) | Cov::MountingG(_) | Cov::FullG(_))
    }

    /// The rate of a bias-corrected sample `r`, corrected for `Ê` and, with its states,
    /// for `Ĝ` at the specific force less level rest's, `d`.
    pub(super) fn corrected(&self, r: &Vector3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
        if self.has_g() {
            r - self.e * r - self.g_map * d
        } else {
            r - self.e * r
        }
    }

    /// One gyro sample's term of the running integral: `r` over `dt` at attitude `q`, the
    /// specific force less level rest's `d`.
    pub(super) fn accumulate(
        &mut self,
        q: &UnitQuaternion<f64>,
        r: &Vector3<f64>,
        d: &Vector3<f64>,
        dt: f64,
    ) {
        let c = q.to_rotation_matrix();
        let c = c.matrix();
        let with_g = self.has_g();
        for i in 0..3 {
            let col = c.column(i);
            for j in 0..3 {
                let w = r[j] * dt;
                let mut g = self.g.column_mut(3 * i + j);
                g += col * w;
            }
            if with_g {
                for j in 0..3 {
                    let w = d[j] * dt;
                    let mut g = self.g.column_mut(G0 + 3 * i + j);
                    g += col * w;
                }
            }
        }
    }

    /// Folds the covariance over `dt` s from `pxx` (the filter's 6 × 6 block): `phi` and
    /// `q` are the 6-state model's, `now` the attitude at the end of the interval. The
    /// running integral starts again. Returns the new 6 × 6 block.
    pub(super) fn fold(
        &mut self,
        pxx: &Matrix6<f64>,
        phi: &Matrix6<f64>,
        q: &Matrix6<f64>,
        now: &UnitQuaternion<f64>,
        dt: f64,
    ) -> Matrix6<f64> {
        let rw = self.rw_var_per_sec.times(dt);
        let phi_ae = self.phi_ae(now);
        let p = with_blocks!(&mut self.cov, |c, terms| c.fold(
            pxx,
            phi,
            q,
            &columns(&phi_ae, terms),
            &per_state(terms, rw)
        ));
        self.g = SMatrix::zeros();
        p
    }

    /// The attitude rows of `Φ_xe` over the interval ending at `now`: `−C(t₁)ᵀ ∫ C Ω dτ`
    /// for all 18 columns of `[E; G]` (`G`'s half only with its states), of which the
    /// states take theirs.
    fn phi_ae(&self, now: &UnitQuaternion<f64>) -> SMatrix<f64, 3, 18> {
        let ct = now.to_rotation_matrix().matrix().transpose();
        let mut phi_ae = SMatrix::<f64, 3, 18>::zeros();
        phi_ae
            .fixed_columns_mut::<9>(0)
            .copy_from(&(-(ct * self.g.fixed_columns::<9>(0))));
        if self.has_g() {
            phi_ae
                .fixed_columns_mut::<9>(G0)
                .copy_from(&(-(ct * self.g.fixed_columns::<9>(G0))));
        }
        phi_ae
    }

    /// With the GPS slow-error states beside these, over the interval ending at `now`
    /// (before [`RateMap::fold`] starts the integral again): the attitude rows of
    /// `Φ_xe P_ec`, what the slow errors' covariance with the attitude gains through these
    /// states (`Φ_xe`'s bias rows are zero), and `P_ec` decayed by `a` (`Φ_ee = I`,
    /// `Φ_cc = a I`).
    pub(super) fn fold_slow_error(&mut self, now: &UnitQuaternion<f64>, a: f64) -> Matrix3<f64> {
        let phi_ae = self.phi_ae(now);
        with_blocks!(&mut self.cov, |c, terms| {
            let through_e = columns(&phi_ae, terms) * c.pec;
            c.pec *= a;
            through_e
        })
    }

    /// The Kalman update of the rate map, the slow errors and the rest together (see
    /// `crate::filter` module `joint`): `Ê` (and `Ĝ`) corrected here, `slow` there; the
    /// `[attitude; bias]` correction and the new 6 × 6 block for the filter.
    pub(super) fn update_with_slow_error<const K: usize>(
        &mut self,
        pxx: &Matrix6<f64>,
        slow: &mut SlowError,
        m: &Measurement<K>,
        hc: &SMatrix<f64, K, 3>,
    ) -> (Vector6<f64>, Matrix6<f64>) {
        let (e, g_map) = (&mut self.e, &mut self.g_map);
        with_blocks!(&mut self.cov, |c, terms| {
            let (dx, de, p) = joint::update(pxx, c, slow, m, hc);
            correct(e, g_map, terms, de.as_slice());
            (dx, p)
        })
    }

    /// `P_xx` given the rate map and the slow errors (see `crate::filter` module `joint`);
    /// `None` if their joint block is not positive definite.
    pub(super) fn given_with_slow_error(
        &self,
        pxx: &Matrix6<f64>,
        slow: &SlowError,
    ) -> Option<Matrix6<f64>> {
        with_blocks!(&self.cov, |c, _terms| joint::given(pxx, c, slow))
    }

    /// The number of states.
    #[cfg(test)]
    pub(super) fn len(&self) -> usize {
        with_blocks!(&self.cov, |_c, terms| terms.len())
    }

    /// The blocks `P_xe` (6 × m), `P_ee` (m × m) and `P_ec` (m × 3) as dense matrices.
    #[cfg(test)]
    pub(super) fn blocks(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        with_blocks!(&self.cov, |c, _terms| (
            DMatrix::from_fn(6, c.pee.nrows(), |i, j| c.pxe[(i, j)]),
            DMatrix::from_fn(c.pee.nrows(), c.pee.ncols(), |i, j| c.pee[(i, j)]),
            DMatrix::from_fn(c.pee.nrows(), 3, |i, j| c.pec[(i, j)])
        ))
    }

    /// `Φ_xe` (6 × m, its bias rows zero) over the interval ending at `now`, as the next
    /// [`RateMap::fold`] will use it.
    #[cfg(test)]
    pub(super) fn phi_xe(&self, now: &UnitQuaternion<f64>) -> DMatrix<f64> {
        let phi_ae = self.phi_ae(now);
        with_blocks!(&self.cov, |_c, terms| {
            let b3 = columns(&phi_ae, terms);
            DMatrix::from_fn(6, b3.ncols(), |i, k| if i < 3 { b3[(i, k)] } else { 0.0 })
        })
    }

    /// The Kalman update of the whole state by a measurement `m` of the attitude (see
    /// [`Blocks::update`]): `Ê` (and `Ĝ`) corrected here; the `[attitude; bias]`
    /// correction and the new 6 × 6 block for the filter.
    pub(super) fn update<const K: usize>(
        &mut self,
        pxx: &Matrix6<f64>,
        m: &Measurement<K>,
    ) -> (Vector6<f64>, Matrix6<f64>) {
        let (e, g_map) = (&mut self.e, &mut self.g_map);
        with_blocks!(&mut self.cov, |c, terms| {
            let (dx, de, p) = c.update(pxx, m);
            correct(e, g_map, terms, de.as_slice());
            (dx, p)
        })
    }

    /// A reset of the attitude (the filter sets its new 6 × 6 block): what was learnt of
    /// `E` and `G` is kept (the reset is about the attitude), its correlation with the rest
    /// forgotten; the first one starts them again.
    pub(super) fn reset(&mut self, first: bool) {
        let var = self.initial_var;
        with_blocks!(&mut self.cov, |c, terms| c
            .reset(first.then(|| per_state(terms, var)).as_ref()));
        if first {
            self.e = Matrix3::zeros();
            self.g_map = Matrix3::zeros();
        }
        self.g = SMatrix::zeros();
    }

    /// The covariance of `[attitude; bias]` (`pxx`) given the rate map (the Schur
    /// complement of its block); `None` if that block cannot be inverted.
    pub(super) fn given_rate_map(&self, pxx: &Matrix6<f64>) -> Option<Matrix6<f64>> {
        with_blocks!(&self.cov, |c, _terms| c.given(pxx))
    }

    /// Which cross-axis couplings are states.
    pub(super) fn cross_axis_states(&self) -> CrossAxis {
        match self.cov {
            Cov::Scale(_) | Cov::ScaleG(_) => CrossAxis::None,
            Cov::Mounting(_) | Cov::MountingG(_) => CrossAxis::Mounting,
            Cov::Full(_) | Cov::FullG(_) => CrossAxis::Full,
        }
    }

    /// The estimated scale-factor errors `[p, q, r]` (fractions).
    pub(super) fn scale(&self) -> [f64; 3] {
        [self.e[(0, 0)], self.e[(1, 1)], self.e[(2, 2)]]
    }

    /// The estimated g-sensitivity `G` (row: gyro axis; column: specific-force axis), rad/s
    /// per m/s², with its states.
    pub(super) fn g_sensitivity(&self) -> Option<[[f64; 3]; 3]> {
        self.has_g()
            .then(|| [0, 1, 2].map(|i| [0, 1, 2].map(|j| self.g_map[(i, j)])))
    }
    /// The estimated mounting angles `δ` (rad; see [`MOUNTING`]), with their states.
    pub(super) fn mounting(&self) -> Option<[f64; 3]> {
        (self.cross_axis_states() == CrossAxis::Mounting)
            .then(|| [self.e[(1, 2)], self.e[(2, 0)], self.e[(0, 1)]])
    }

    /// The estimated cross-axis couplings `[xy, xz, yx, yz, zx, zy]` (row axis reads that
    /// fraction of the column axis' rate), with misalignment or mounting states.
    pub(super) fn cross_axis(&self) -> Option<[f64; 6]> {
        (self.cross_axis_states() != CrossAxis::None).then(|| {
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A symmetric positive-definite n × n matrix from a fixed pseudo-random fill.
    fn spd(n: usize, seed: u64) -> DMatrix<f64> {
        let mut x = seed;
        let a = DMatrix::from_fn(n, n, |_, _| {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        });
        &a * a.transpose() + DMatrix::identity(n, n) * 0.1
    }

    fn blocks<const M: usize>(p: &DMatrix<f64>) -> (Matrix6<f64>, Blocks<M>) {
        let pxx = Matrix6::from_fn(|i, j| p[(i, j)]);
        let b = Blocks {
            pxe: SMatrix::<f64, 6, M>::from_fn(|i, j| p[(i, 6 + j)]),
            pee: SMatrix::<f64, M, M>::from_fn(|i, j| p[(6 + i, 6 + j)]),
            pec: SMatrix::zeros(),
        };
        (pxx, b)
    }

    fn whole<const M: usize>(pxx: &Matrix6<f64>, b: &Blocks<M>) -> DMatrix<f64> {
        let n = 6 + M;
        DMatrix::from_fn(n, n, |i, j| match (i < 6, j < 6) {
            (true, true) => pxx[(i, j)],
            (true, false) => b.pxe[(i, j - 6)],
            (false, true) => b.pxe[(j, i - 6)],
            (false, false) => b.pee[(i - 6, j - 6)],
        })
    }

    fn close(a: &DMatrix<f64>, b: &DMatrix<f64>) -> bool {
        (a - b).amax() <= 1e-12 * b.amax().max(1.0)
    }

    /// The block fold and update give what the whole matrices give: `Φ P Φᵀ + Q` and the
    /// Joseph form `(I − K H) P (I − K H)ᵀ + K R Kᵀ` with `K = P Hᵀ S⁻¹`.
    fn the_blocks_are_the_whole_matrix<const M: usize>() {
        let n = 6 + M;
        let p = spd(n, 7 + M as u64);
        let (pxx, mut b) = blocks::<M>(&p);
        // The fold: Φ = [[A, B], [0, I]], B's bias rows zero.
        let a = Matrix6::from_fn(|i, j| {
            if i == j {
                1.0
            } else {
                0.01 * (i + 2 * j) as f64
            }
        });
        let q6 = Matrix6::from_diagonal(&Vector6::from_fn(|i, _| 1e-3 * (i + 1) as f64));
        let b3 = SMatrix::<f64, 3, M>::from_fn(|i, k| 0.1 * (i as f64 - k as f64));
        let qe = 2e-4;
        let mut phi = DMatrix::identity(n, n);
        let mut q = DMatrix::zeros(n, n);
        for i in 0..6 {
            for j in 0..6 {
                phi[(i, j)] = a[(i, j)];
                q[(i, j)] = q6[(i, j)];
            }
        }
        for i in 0..3 {
            for k in 0..M {
                phi[(i, 6 + k)] = b3[(i, k)];
            }
        }
        for k in 0..M {
            q[(6 + k, 6 + k)] = qe;
        }
        let want = &phi * &p * phi.transpose() + q;
        let pxx = b.fold(&pxx, &a, &q6, &b3, &SVector::repeat(qe));
        let got = whole(&pxx, &b);
        assert!(close(&got, &want), "fold, m = {M}");

        // The update by a measurement of the attitude alone (two rows here).
        let h3 = SMatrix::<f64, 2, 3>::new(0.3, -1.0, 0.2, 0.0, 0.5, 1.0);
        let mut h = DMatrix::zeros(2, n);
        for i in 0..2 {
            for j in 0..3 {
                h[(i, j)] = h3[(i, j)];
            }
        }
        let r = SMatrix::<f64, 2, 2>::new(0.02, 0.001, 0.001, 0.03);
        let rd = DMatrix::from_fn(2, 2, |i, j| r[(i, j)]);
        let z = SVector::<f64, 2>::new(0.01, -0.02);
        let p = got;
        let s = &h * &p * h.transpose() + &rd;
        let s_inv = s
            .clone()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::zeros(2, 2));
        let k = &p * h.transpose() * &s_inv;
        let ikh = DMatrix::identity(n, n) - &k * &h;
        let want = &ikh * &p * ikh.transpose() + &k * &rd * k.transpose();
        let want_dx = &k * DMatrix::from_column_slice(2, 1, z.as_slice());
        let s_inv = SMatrix::<f64, 2, 2>::from_fn(|i, j| s_inv[(i, j)]);
        let m = Measurement { h3, z, r, s_inv };
        let (dx, de, pxx) = b.update(&pxx, &m);
        assert!(close(&whole(&pxx, &b), &want), "update, m = {M}");
        let got_dx = DMatrix::from_iterator(n, 1, dx.iter().chain(de.iter()).copied());
        assert!(close(&got_dx, &want_dx), "correction, m = {M}");
    }

    #[test]
    fn the_blocks_are_the_whole_matrix_for_every_state_count() {
        the_blocks_are_the_whole_matrix::<0>();
        the_blocks_are_the_whole_matrix::<3>();
        the_blocks_are_the_whole_matrix::<6>();
        the_blocks_are_the_whole_matrix::<9>();
        the_blocks_are_the_whole_matrix::<12>();
        the_blocks_are_the_whole_matrix::<15>();
        the_blocks_are_the_whole_matrix::<18>();
    }
}
