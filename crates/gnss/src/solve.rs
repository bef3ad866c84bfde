//! Attitude from single-difference carrier phase: the least-squares solution for given
//! integers (known or unknown line bias), its covariance, the integer search that uses the
//! known baseline lengths, and the integrity test that refuses a wrong fix.

use super::{Array, L1_WAVELENGTH_M, Sight};
use glass_core::Euler;
use glass_core::attitude::euler_rate_matrix;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};

/// How the line bias of each antenna pair is treated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LineBias {
    /// Common clock: the bias of each baseline is known (calibrated), m.
    Known([f64; 2]),
    /// Separate clocks: solved for at every epoch.
    Unknown,
    /// Common clock with a calibrated bias that drifts: solved for with the calibration as
    /// a prior, `mean` m with 1σ `sigma_m` m. Its drift enters the covariance instead of
    /// biasing the attitude unseen.
    Prior {
        /// Calibrated bias per baseline, m.
        mean: [f64; 2],
        /// 1σ of its drift, m.
        sigma_m: f64,
    },
}

/// An attitude solution of one epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// `nav_from_body`.
    pub attitude: UnitQuaternion<f64>,
    /// Covariance of the small body-frame attitude error, rad².
    pub cov_body: Matrix3<f64>,
    /// The part of `cov_body` per unit of phase variance (m²) that the phases' own noise
    /// contributes (the rest is the line-bias prior's): `σ_w² ×` this is what white phase
    /// noise of 1σ `σ_w` gives.
    pub cov_per_phase_var: Matrix3<f64>,
    /// Integers per satellite and baseline (in the order of the sights).
    pub integers: Vec<[i64; 2]>,
    /// Line biases solved for (unknown-bias algorithm), m.
    pub line_bias_m: Option<[f64; 2]>,
    /// Σ (residual / σ)².
    pub chi2: f64,
    /// Degrees of freedom of `chi2`.
    pub dof: usize,
}

impl Solution {
    /// The attitude as Euler angles.
    #[must_use]
    pub fn euler(&self) -> Euler {
        Euler::from_quaternion(&self.attitude)
    }

    /// 1σ `[yaw, pitch, roll]`, rad.
    #[must_use]
    pub fn sigma_euler(&self) -> [f64; 3] {
        self.euler_sigma_of(&self.cov_body)
    }

    /// The part of the 1σ that is not white phase noise of 1σ `white_m` (the antenna
    /// pattern, the line bias's drift: errors that consecutive epochs share), rad.
    #[must_use]
    pub fn slow_sigma_euler(&self, white_m: f64) -> [f64; 3] {
        self.euler_sigma_of(&(self.cov_body - self.cov_per_phase_var * white_m * white_m))
    }

    fn euler_sigma_of(&self, cov: &Matrix3<f64>) -> [f64; 3] {
        let e = self.euler();
        let m = euler_rate_matrix(e.pitch_rad, e.roll_rad);
        let c = m * cov * m.transpose();
        [c[(0, 0)], c[(1, 1)], c[(2, 2)]].map(|v| v.max(0.0).sqrt())
    }
}

/// Why an epoch gives no attitude (it is flagged `valid: false`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Invalid {
    /// Too few satellites for the algorithm.
    #[error("{0} satellites; at least {1} are needed")]
    TooFewSatellites(usize, usize),
    /// No integer candidate fits the baseline lengths.
    #[error("no integer candidate fits the baseline lengths")]
    NoCandidate,
    /// The best candidate is not clearly better than the next (ratio test).
    #[error("ambiguous integers (the second-best fit is only {ratio:.1}× worse)")]
    Ambiguous {
        /// Second-best cost over the best.
        ratio: f64,
    },
    /// The residuals are too large for the phase noise (integrity test).
    #[error(
        "residuals too large for a correct fix (chi-square {chi2:.1} on {dof} degrees of freedom)"
    )]
    Residuals {
        /// Σ (residual / σ)².
        chi2: f64,
        /// Degrees of freedom.
        dof: usize,
    },
}

/// The chi-square quantile `p` for `dof` degrees of freedom (Wilson–Hilferty).
fn chi2_quantile(p: f64, dof: usize) -> f64 {
    // z for the common levels used here.
    let z = if p >= 0.9999 {
        3.719
    } else if p >= 0.999 {
        3.090
    } else {
        2.326
    };
    let k = 2.0 / (9.0 * dof.max(1) as f64);
    dof.max(1) as f64 * (1.0 - k + z * k.sqrt()).powi(3)
}

/// The integrity bound: a correct fix exceeds it with probability 1e-4.
#[must_use]
pub fn integrity_bound(dof: usize) -> f64 {
    chi2_quantile(0.9999, dof)
}

/// Least-squares attitude (and, unknown bias, the two line biases) for given integers:
/// Gauss–Newton from `start`; `sigma_m` the phase noise 1σ in metres.
///
/// # Errors
/// [`Invalid::TooFewSatellites`] when the geometry cannot be solved.
pub fn solve_with_integers(
    array: &Array,
    sights: &[Sight],
    integers: &[[i64; 2]],
    bias: LineBias,
    sigma_m: f64,
    start: &UnitQuaternion<f64>,
) -> Result<Solution, Invalid> {
    let n = sights.len();
    let unknowns = if matches!(bias, LineBias::Known(_)) {
        3
    } else {
        5
    };
    // A prior adds one pseudo-measurement per bias.
    let (prior, prior_rows) = match bias {
        LineBias::Prior { mean, sigma_m: s } if s > 0.0 && s.is_finite() => (Some((mean, s)), 2),
        _ => (None, 0),
    };
    if 2 * n + prior_rows < unknowns + 1 || n < 3 {
        return Err(Invalid::TooFewSatellites(
            n,
            if unknowns == 5 { 4 } else { 3 },
        ));
    }
    let lambda = L1_WAVELENGTH_M;
    let mut q = *start;
    let mut betas = match bias {
        LineBias::Known(b) | LineBias::Prior { mean: b, .. } => b,
        LineBias::Unknown => [0.0; 2],
    };
    let mut jtj = DMatrix::<f64>::zeros(unknowns, unknowns);
    for _ in 0..6 {
        let r = q.to_rotation_matrix();
        let mut jac = DMatrix::<f64>::zeros(2 * n + prior_rows, unknowns);
        let mut res = DVector::<f64>::zeros(2 * n + prior_rows);
        if let Some((mean, s)) = prior {
            // In units of the phase σ, like the other rows.
            let w = sigma_m / s;
            for i in 0..2 {
                jac[(2 * n + i, 3 + i)] = w;
                res[2 * n + i] = w * (mean[i] - betas[i]);
            }
        }
        for (j, s) in sights.iter().enumerate() {
            for i in 0..2 {
                let b = array.baselines[i];
                let measured = lambda * (s.phase_cycles[i] - integers[j][i] as f64);
                let predicted = s.los.dot(&(r * b)) + betas[i];
                let row = 2 * j + i;
                res[row] = measured - predicted;
                // d(e · R b)/dδθ = −eᵀ R [b×] for R → R exp([δθ×]).
                let d = -(s.los.transpose() * r.matrix() * b.cross_matrix());
                for c in 0..3 {
                    jac[(row, c)] = d[c];
                }
                if unknowns == 5 {
                    jac[(row, 3 + i)] = 1.0;
                }
            }
        }
        jtj = jac.transpose() * &jac;
        let Some(inv) = jtj.clone().try_inverse() else {
            return Err(Invalid::TooFewSatellites(n, 3));
        };
        let dx = &inv * (jac.transpose() * &res);
        q = glass_core::attitude::rotate_by(&q, &Vector3::new(dx[0], dx[1], dx[2]));
        if unknowns == 5 {
            betas[0] += dx[3];
            betas[1] += dx[4];
        }
        if dx.norm() < 1e-12 {
            break;
        }
    }
    // The residual of the final state.
    let r = q.to_rotation_matrix();
    let prior_chi2 = prior.map_or(0.0, |(mean, s)| {
        (0..2).map(|i| ((betas[i] - mean[i]) / s).powi(2)).sum()
    });
    let chi2 = prior_chi2
        + sights
            .iter()
            .enumerate()
            .flat_map(|(j, s)| {
                (0..2).map(move |i| {
                    let measured = lambda * (s.phase_cycles[i] - integers[j][i] as f64);
                    let predicted = s.los.dot(&(r * array.baselines[i])) + betas[i];
                    ((measured - predicted) / sigma_m).powi(2)
                })
            })
            .sum::<f64>();
    let (cov, cov_per_phase_var) = covariances(jtj, prior.map(|(_, s)| sigma_m / s), sigma_m)
        .ok_or(Invalid::TooFewSatellites(n, 3))?;
    Ok(Solution {
        attitude: q,
        cov_body: cov,
        cov_per_phase_var,
        integers: integers.to_vec(),
        line_bias_m: (!matches!(bias, LineBias::Known(_))).then_some(betas),
        chi2,
        dof: 2 * n + prior_rows - unknowns,
    })
}

/// The attitude block of the covariance `σ² (JᵀJ)⁻¹`, and of the phase rows' own part per
/// unit phase variance, `(JᵀJ)⁻¹ J_φᵀJ_φ (JᵀJ)⁻¹` (`J_φ`: the phase rows; the prior rows have
/// weight `prior_weight` on the biases).
fn covariances(
    jtj: DMatrix<f64>,
    prior_weight: Option<f64>,
    sigma_m: f64,
) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let mut phase_only = jtj.clone();
    if let Some(w) = prior_weight {
        for i in 0..2 {
            phase_only[(3 + i, 3 + i)] -= w * w;
        }
    }
    let inv = jtj.try_inverse()?;
    let per_var = &inv * phase_only * &inv;
    let cov = Matrix3::from_fn(|a, b| inv[(a, b)] * sigma_m * sigma_m);
    Some((cov, Matrix3::from_fn(|a, b| per_var[(a, b)])))
}

/// Attitude from one baseline vector pair by Wahba's problem (SVD).
fn wahba(nav: &[Vector3<f64>; 2], body: &[Vector3<f64>; 2]) -> UnitQuaternion<f64> {
    let mut b = Matrix3::zeros();
    for (n, m) in nav.iter().zip(body) {
        b += n * m.transpose() / m.norm_squared();
    }
    // The third direction, so two vectors fix the rotation well.
    b += nav[0].cross(&nav[1]) * body[0].cross(&body[1]).transpose()
        / (body[0].norm_squared() * body[1].norm_squared());
    let svd = b.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return UnitQuaternion::identity();
    };
    let d = (u * vt).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r))
}

/// One baseline's integer candidates: `(cost, integers, nav vector)`.
fn baseline_candidates(
    sights: &[Sight],
    i: usize,
    length: f64,
    beta: f64,
    sigma_m: f64,
) -> Vec<(f64, Vec<i64>, Vector3<f64>)> {
    let lambda = L1_WAVELENGTH_M;
    let n = sights.len();
    // The three satellites whose lines of sight span the most volume.
    let mut best = (0.0, [0, 1, 2]);
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                let det = Matrix3::from_rows(&[
                    sights[a].los.transpose(),
                    sights[b].los.transpose(),
                    sights[c].los.transpose(),
                ])
                .determinant()
                .abs();
                if det > best.0 {
                    best = (det, [a, b, c]);
                }
            }
        }
    }
    let trio = best.1;
    let e3 = Matrix3::from_rows(&[
        sights[trio[0]].los.transpose(),
        sights[trio[1]].los.transpose(),
        sights[trio[2]].los.transpose(),
    ]);
    let Some(e3_inv) = e3.try_inverse() else {
        return Vec::new();
    };
    let e_all = DMatrix::from_fn(n, 3, |r, c| sights[r].los[c]);
    let ls = (e_all.transpose() * &e_all)
        .try_inverse()
        .map(|m| m * e_all.transpose());
    let Some(ls) = ls else {
        return Vec::new();
    };
    let k = (length / lambda).ceil() as i64 + 1;
    let length_tol = 0.03 + 6.0 * sigma_m;
    let mut out = Vec::new();
    // The integers lie within L/λ of the measured phase (less the line bias).
    let centre = trio.map(|j| (sights[j].phase_cycles[i] - beta / lambda).round() as i64);
    for da in -k..=k {
        for db in -k..=k {
            for dc in -k..=k {
                let ns = [centre[0] + da, centre[1] + db, centre[2] + dc];
                let rhs = Vector3::from_fn(|r, _| {
                    lambda * (sights[trio[r]].phase_cycles[i] - ns[r] as f64) - beta
                });
                let b = e3_inv * rhs;
                if (b.norm() - length).abs() > length_tol {
                    continue;
                }
                // Every satellite's integer from that vector, then least squares on all.
                let ints: Vec<i64> = sights
                    .iter()
                    .map(|s| (s.phase_cycles[i] - (s.los.dot(&b) + beta) / lambda).round() as i64)
                    .collect();
                let y = DVector::from_fn(n, |r, _| {
                    lambda * (sights[r].phase_cycles[i] - ints[r] as f64) - beta
                });
                let bv = &ls * &y;
                let b = Vector3::new(bv[0], bv[1], bv[2]);
                let res: f64 = (0..n)
                    .map(|r| ((y[r] - sights[r].los.dot(&b)) / sigma_m).powi(2))
                    .sum();
                let len = ((b.norm() - length) / 0.01).powi(2);
                let cost = res + len;
                if !out
                    .iter()
                    .any(|(_, o, _): &(f64, Vec<i64>, Vector3<f64>)| o == &ints)
                {
                    out.push((cost, ints, b));
                }
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Candidates far outside what the noise allows cannot be the fix (and cost time in
    // the pairing): keep those within ten times the integrity bound, at most eight.
    let bound = 10.0 * integrity_bound(n.saturating_sub(3).max(1));
    out.retain(|(cost, _, _)| *cost <= bound);
    out.truncate(8);
    out
}

/// Resolves the integers of one epoch (known line biases) from the baseline lengths and
/// the angle between the baselines, solves the attitude, and tests the fix: the best
/// candidate must be at least `ratio` times better than the next and its residuals within
/// the integrity bound.
///
/// # Errors
/// [`Invalid`] — the epoch is flagged invalid rather than a wrong attitude reported.
pub fn resolve(
    array: &Array,
    sights: &[Sight],
    line_bias_m: [f64; 2],
    sigma_m: f64,
) -> Result<Solution, Invalid> {
    const RATIO: f64 = 3.0;
    if sights.len() < 4 {
        return Err(Invalid::TooFewSatellites(sights.len(), 4));
    }
    let lengths = array.baselines.map(|b| b.norm());
    let c1 = baseline_candidates(sights, 0, lengths[0], line_bias_m[0], sigma_m);
    let c2 = baseline_candidates(sights, 1, lengths[1], line_bias_m[1], sigma_m);
    let body_dot = array.baselines[0].dot(&array.baselines[1]);
    let mut scored: Vec<(f64, Solution)> = Vec::new();
    for (_, n1, b1) in &c1 {
        for (_, n2, b2) in &c2 {
            // The angle between the baselines is known: a cheap test before solving.
            if (b1.dot(b2) - body_dot).abs() > 0.05 * lengths[0] * lengths[1] {
                continue;
            }
            let ints: Vec<[i64; 2]> = n1.iter().zip(n2).map(|(a, b)| [*a, *b]).collect();
            let start = wahba(&[*b1, *b2], &array.baselines);
            let Ok(sol) = solve_with_integers(
                array,
                sights,
                &ints,
                LineBias::Known(line_bias_m),
                sigma_m,
                &start,
            ) else {
                continue;
            };
            scored.push((sol.chi2, sol));
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some((best, _)) = scored.first() else {
        return Err(Invalid::NoCandidate);
    };
    if let Some((second, _)) = scored.get(1) {
        let ratio = second / best.max(1e-9);
        // Ambiguous only if the runner-up is itself a plausible fix.
        if ratio < RATIO && *second <= integrity_bound(scored[1].1.dof) {
            return Err(Invalid::Ambiguous { ratio });
        }
    }
    let (_, sol) = scored.swap_remove(0);
    check(sol)
}

/// Resolves and then tracks the integers from epoch to epoch, as a receiver does: once
/// fixed, a satellite's integers stay (they change only with a cycle slip); a satellite that
/// rises gets its integers from the attitude the tracked ones give; every epoch passes the
/// integrity test, and one that fails it is resolved from scratch.
#[derive(Clone, Debug)]
pub struct Tracker {
    array: Array,
    line_bias_m: [f64; 2],
    sigma_m: f64,
    fixed: std::collections::BTreeMap<u8, [i64; 2]>,
    last: Option<UnitQuaternion<f64>>,
}

impl Tracker {
    /// A tracker for `array` with known line biases and phase noise `sigma_m`.
    #[must_use]
    pub fn new(array: Array, line_bias_m: [f64; 2], sigma_m: f64) -> Self {
        Self {
            array,
            line_bias_m,
            sigma_m,
            fixed: std::collections::BTreeMap::new(),
            last: None,
        }
    }

    /// The line biases it uses, m.
    #[must_use]
    pub fn line_bias_m(&self) -> [f64; 2] {
        self.line_bias_m
    }

    fn tracked(&self, sights: &[Sight]) -> Option<Solution> {
        let start = self.last?;
        let known: Vec<(Sight, [i64; 2])> = sights
            .iter()
            .filter_map(|s| self.fixed.get(&s.id).map(|n| (*s, *n)))
            .collect();
        if known.len() < 4 {
            return None;
        }
        let (ks, kn): (Vec<Sight>, Vec<[i64; 2]>) = known.into_iter().unzip();
        let bias = LineBias::Known(self.line_bias_m);
        let sol =
            check(solve_with_integers(&self.array, &ks, &kn, bias, self.sigma_m, &start).ok()?)
                .ok()?;
        // Integers of the satellites not tracked yet, from that attitude.
        let r = sol.attitude.to_rotation_matrix();
        let ints: Vec<[i64; 2]> = sights
            .iter()
            .map(|s| {
                self.fixed.get(&s.id).copied().unwrap_or_else(|| {
                    [0, 1].map(|i| {
                        let b = r * self.array.baselines[i];
                        (s.phase_cycles[i]
                            - (s.los.dot(&b) + self.line_bias_m[i]) / L1_WAVELENGTH_M)
                            .round() as i64
                    })
                })
            })
            .collect();
        check(
            solve_with_integers(
                &self.array,
                sights,
                &ints,
                bias,
                self.sigma_m,
                &sol.attitude,
            )
            .ok()?,
        )
        .ok()
    }

    /// One epoch.
    ///
    /// # Errors
    /// [`Invalid`] when no fix passes (the epoch is flagged invalid).
    pub fn epoch(&mut self, sights: &[Sight]) -> Result<Solution, Invalid> {
        let sol = match self.tracked(sights) {
            Some(sol) => sol,
            None => match resolve(&self.array, sights, self.line_bias_m, self.sigma_m) {
                Ok(sol) => sol,
                Err(e) => {
                    self.fixed.clear();
                    self.last = None;
                    return Err(e);
                }
            },
        };
        self.fixed = sights
            .iter()
            .zip(&sol.integers)
            .map(|(s, n)| (s.id, *n))
            .collect();
        self.last = Some(sol.attitude);
        Ok(sol)
    }
}

/// The integrity test of a fix: its residuals within the bound a correct fix exceeds with
/// probability 1e-4.
///
/// # Errors
/// [`Invalid::Residuals`] for a fix that fails it.
pub fn check(sol: Solution) -> Result<Solution, Invalid> {
    if sol.chi2 > integrity_bound(sol.dof) {
        return Err(Invalid::Residuals {
            chi2: sol.chi2,
            dof: sol.dof,
        });
    }
    Ok(sol)
}

/// Single differences of `sights` (lines of sight only) for an array at `attitude`, with
/// integers, line biases, white noise (`noise_m`) and an extra error per baseline and
/// satellite (`extra_m`, given the baseline's index and the line of sight in body axes: the
/// antenna phase pattern), cycles.
#[must_use]
pub fn phases(
    array: &Array,
    attitude: &UnitQuaternion<f64>,
    los: &[(u8, Vector3<f64>)],
    line_bias_m: [f64; 2],
    mut noise_m: impl FnMut() -> f64,
    mut extra_m: impl FnMut(usize, &Vector3<f64>) -> f64,
    mut integer: impl FnMut(u8, usize) -> i64,
) -> Vec<Sight> {
    let r = attitude.to_rotation_matrix();
    los.iter()
        .map(|(id, e)| {
            let mut phase = [0.0; 2];
            let body = r.transpose() * e;
            for (i, p) in phase.iter_mut().enumerate() {
                let b = r * array.baselines[i];
                let metres = e.dot(&b) + line_bias_m[i] + noise_m() + extra_m(i, &body);
                *p = metres / L1_WAVELENGTH_M + integer(*id, i) as f64;
            }
            Sight {
                id: *id,
                los: *e,
                phase_cycles: phase,
            }
        })
        .collect()
}
