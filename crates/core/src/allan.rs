//! Allan-variance analysis of gyro (or accelerometer) data at rest, and the error model it
//! implies (the paper's section II).
//!
//! - [`overlapping_adev`] and [`adev`]: the overlapping and the plain Allan deviation of rate
//!   samples `ω_k` taken every `τ0`, from the integrated angle `θ_k` (NIST SP 1065 §5.2.2,
//!   §5.2.4), with the number of terms and a 68 % confidence interval from the equivalent
//!   degrees of freedom (SP 1065 §5.3.3, Table 5, by the noise type the curve's local slope
//!   shows) and the chi-square distribution.
//! - [`fit`]: the noise terms — quantization Q, angle random walk N, bias instability B,
//!   rate random walk K, rate ramp R — by weighted non-negative least squares of the Allan
//!   variance model `σ²(τ) = 3Q²/τ² + N²/τ + (2 ln 2/π) B² + K²τ/3 + R²τ²/2` (IEEE Std 952),
//!   each with a 95 % interval, and the bias model that follows (random walk or random
//!   constant).

use serde::Serialize;

/// One τ of an Allan-deviation curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Point {
    /// Averaging time, s.
    pub tau_s: f64,
    /// τ in samples.
    pub m: usize,
    /// Allan deviation, in the rate's unit.
    pub adev: f64,
    /// Number of squared second differences averaged.
    pub terms: usize,
    /// Equivalent degrees of freedom.
    pub edf: f64,
    /// 68 % (1σ) confidence interval of the deviation.
    pub ci: [f64; 2],
}

/// Octave-spaced `m` (1, 2, 4, …) up to a third of `n` samples.
#[must_use]
pub fn octave_grid(n: usize) -> Vec<usize> {
    let mut m = 1;
    let mut out = Vec::new();
    while 3 * m <= n && n >= 3 {
        out.push(m);
        m *= 2;
    }
    out
}

/// The angle `θ_k = Σ ω τ0` with `θ_0 = 0` (N + 1 points for N rates).
fn integrate(rates: &[f64], tau0: f64) -> Vec<f64> {
    let mut theta = Vec::with_capacity(rates.len() + 1);
    let mut acc = 0.0f64;
    // Kahan summation: ten hours of samples must not lose the small differences.
    let mut c = 0.0f64;
    theta.push(0.0);
    for &w in rates {
        let y = w * tau0 - c;
        let t = acc + y;
        c = (t - acc) - y;
        acc = t;
        theta.push(acc);
    }
    theta
}

/// Overlapping Allan deviation at each `m` (τ = m τ0) of rates sampled every `tau0` s.
/// An `m` with fewer than one term is left out.
#[must_use]
pub fn overlapping_adev(rates: &[f64], tau0: f64, ms: &[usize]) -> Vec<Point> {
    let theta = integrate(rates, tau0);
    let n = theta.len();
    let mut out = Vec::with_capacity(ms.len());
    for &m in ms {
        if m == 0 || n < 2 * m + 1 {
            continue;
        }
        let terms = n - 2 * m;
        let mut sum = 0.0;
        for k in 0..terms {
            let d = theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k];
            sum += d * d;
        }
        let tau = m as f64 * tau0;
        let avar = sum / (2.0 * tau * tau * terms as f64);
        out.push(Point {
            tau_s: tau,
            m,
            adev: avar.sqrt(),
            terms,
            edf: 0.0,
            ci: [0.0; 2],
        });
    }
    with_confidence(&mut out, n);
    out
}

/// The plain (non-overlapping) Allan deviation, as NIST SP 1065 §5.2.2: the means over
/// consecutive blocks of `m` samples.
#[must_use]
pub fn adev(rates: &[f64], tau0: f64, ms: &[usize]) -> Vec<Point> {
    let mut out = Vec::with_capacity(ms.len());
    for &m in ms {
        let blocks = rates.len().checked_div(m).unwrap_or(0);
        if blocks < 2 {
            continue;
        }
        let means: Vec<f64> = rates
            .chunks_exact(m)
            .map(|c| c.iter().sum::<f64>() / m as f64)
            .collect();
        let sum: f64 = means.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
        let terms = means.len() - 1;
        out.push(Point {
            tau_s: m as f64 * tau0,
            m,
            adev: (sum / (2.0 * terms as f64)).sqrt(),
            terms,
            edf: terms as f64,
            ci: [0.0; 2],
        });
    }
    for p in &mut out {
        p.ci = interval(p.adev, p.edf);
    }
    out
}

/// The power-law noise a log-log slope shows (rate data): −1 white PM (quantization),
/// −½ white FM (angle random walk), 0 flicker FM (bias instability), +½ random-walk FM
/// (rate random walk), +1 and steeper a ramp, treated as random-walk FM.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Noise {
    WhitePm,
    FlickerPm,
    WhiteFm,
    FlickerFm,
    RandomWalkFm,
}

fn noise_of_slope(slope: f64) -> Noise {
    if slope < -0.875 {
        Noise::WhitePm
    } else if slope < -0.625 {
        Noise::FlickerPm
    } else if slope < -0.25 {
        Noise::WhiteFm
    } else if slope < 0.25 {
        Noise::FlickerFm
    } else {
        Noise::RandomWalkFm
    }
}

/// Equivalent degrees of freedom of the overlapping Allan variance (NIST SP 1065 Table 5),
/// `n` phase points, averaging factor `m`.
fn edf_overlapping(noise: Noise, n: usize, m: usize) -> f64 {
    let (n, m) = (n as f64, m as f64);
    let edf = match noise {
        Noise::WhitePm => (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m)),
        Noise::FlickerPm => (((n - 1.0) / (2.0 * m)).ln()
            * ((2.0 * m + 1.0) * (n - 1.0) / 4.0).ln())
        .max(0.0)
        .sqrt()
        .exp(),
        Noise::WhiteFm => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * 4.0 * m * m / (4.0 * m * m + 5.0)
        }
        Noise::FlickerFm => {
            if m <= 1.0 {
                2.0 * (n - 2.0) / (2.3 * n - 4.9)
            } else {
                5.0 * n * n / (4.0 * m * (n + 3.0 * m))
            }
        }
        Noise::RandomWalkFm => {
            (n - 2.0) / m * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
                / (n - 3.0).powi(2)
        }
    };
    if edf.is_finite() { edf.max(1.0) } else { 1.0 }
}

/// The model's log-log slope at `tau`: ½ d ln σ² / d ln τ.
fn model_slope(c: &[f64; 5], tau: f64) -> f64 {
    const EXPONENTS: [f64; 5] = [-2.0, -1.0, 0.0, 1.0, 2.0];
    let b = basis(tau);
    let total: f64 = b.iter().zip(c).map(|(b, c)| b * c).sum();
    if total <= 0.0 {
        return -0.5;
    }
    0.5 * b
        .iter()
        .zip(c)
        .zip(EXPONENTS)
        .map(|((b, c), e)| e * b * c)
        .sum::<f64>()
        / total
}

/// The curve and its fit, the confidence intervals from the noise type the *fit* shows at
/// each τ (the data's own local slope is too noisy at long τ to pick the EDF formula):
/// a first fit weighted as white rate noise, then EDF from the model's slope and a refit,
/// twice.
#[must_use]
pub fn analyse(rates: &[f64], tau0: f64, ms: &[usize]) -> (Vec<Point>, Fit) {
    let mut points = overlapping_adev(rates, tau0, ms);
    let n = rates.len() + 1;
    for p in &mut points {
        p.edf = edf_overlapping(Noise::WhiteFm, n, p.m).min(p.terms as f64);
        p.ci = interval(p.adev, p.edf);
    }
    let mut f = fit(&points);
    for _ in 0..2 {
        let c = coefficients(&f);
        for p in &mut points {
            p.edf = edf_overlapping(noise_of_slope(model_slope(&c, p.tau_s)), n, p.m)
                .min(p.terms as f64);
            p.ci = interval(p.adev, p.edf);
        }
        f = fit(&points);
    }
    (points, f)
}

/// EDF from the local slope of the curve at each point, then the intervals.
fn with_confidence(points: &mut [Point], n: usize) {
    let slopes: Vec<f64> = (0..points.len())
        .map(|i| {
            let (a, b) = match (i.checked_sub(1), points.get(i + 1)) {
                (Some(j), Some(_)) => (j, i + 1),
                (Some(j), None) => (j, i),
                (None, Some(_)) => (i, i + 1),
                (None, None) => return -0.5,
            };
            let (pa, pb) = (points[a], points[b]);
            ((pb.adev / pa.adev).ln() / (pb.tau_s / pa.tau_s).ln()).clamp(-2.0, 2.0)
        })
        .collect();
    for (p, slope) in points.iter_mut().zip(slopes) {
        let slope = if slope.is_finite() { slope } else { -0.5 };
        p.edf = edf_overlapping(noise_of_slope(slope), n, p.m).min(p.terms as f64);
        p.ci = interval(p.adev, p.edf);
    }
}

/// The standard normal quantile (Acklam's rational approximation, |error| < 1.2e-9).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The chi-square quantile for `edf` degrees of freedom (Wilson–Hilferty; within 1 % for
/// edf ≥ 3 at the 68 % points used here).
fn chi2_quantile(p: f64, edf: f64) -> f64 {
    let z = normal_quantile(p);
    let k = 2.0 / (9.0 * edf);
    (edf * (1.0 - k + z * k.sqrt()).powi(3)).max(1e-12)
}

/// 68.3 % (1σ) interval of a deviation estimated with `edf` degrees of freedom.
fn interval(dev: f64, edf: f64) -> [f64; 2] {
    let lo = 0.158_655_25;
    [
        dev * (edf / chi2_quantile(1.0 - lo, edf)).sqrt(),
        dev * (edf / chi2_quantile(lo, edf)).sqrt(),
    ]
}

/// A noise term with its 95 % interval half-width.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Term {
    /// The value.
    pub value: f64,
    /// ± half-width of its 95 % interval (from the fit's covariance).
    pub pm95: f64,
}

/// The fitted error model of one axis. Units for rate data in °/s: Q in °, N in °/√s,
/// B in °/s, K in °/s/√s, R in °/s².
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// Quantization noise Q (slope −1).
    pub quantization: Term,
    /// Angle random walk N (slope −½): the curve's value at τ = 1 s.
    pub arw: Term,
    /// Bias instability B (flat part, whose value is 0.664 B).
    pub bias_instability: Term,
    /// Rate random walk K (slope +½): the curve's value at τ = 3 s.
    pub rrw: Term,
    /// Rate ramp R (slope +1).
    pub rate_ramp: Term,
    /// τ of the curve's minimum, s.
    pub min_tau_s: f64,
    /// The curve's minimum.
    pub min_adev: f64,
    /// `"random walk"` when K is significant (its 95 % interval excludes 0), else
    /// `"random constant"`: the bias model the gain is designed with.
    pub bias_model: &'static str,
}

/// The Allan variance the fitted terms predict at `tau`.
#[must_use]
pub fn model_adev(f: &Fit, tau: f64) -> f64 {
    let c = coefficients(f);
    basis(tau)
        .iter()
        .zip(c)
        .map(|(b, c)| b * c)
        .sum::<f64>()
        .sqrt()
}

fn coefficients(f: &Fit) -> [f64; 5] {
    [
        f.quantization.value.powi(2),
        f.arw.value.powi(2),
        f.bias_instability.value.powi(2),
        f.rrw.value.powi(2),
        f.rate_ramp.value.powi(2),
    ]
}

/// σ²(τ) = Σ cᵢ bᵢ(τ) with c = (Q², N², B², K², R²).
fn basis(tau: f64) -> [f64; 5] {
    [
        3.0 / (tau * tau),
        1.0 / tau,
        2.0 * std::f64::consts::LN_2 / std::f64::consts::PI,
        tau / 3.0,
        tau * tau / 2.0,
    ]
}

/// Solves the generalised least-squares problem `min (y − Ac)ᵀ C⁻¹ (y − Ac)` on the columns
/// in `active` (`cinv` = C⁻¹): the coefficients and their covariance (zeros elsewhere).
fn weighted_ls(
    a: &[[f64; 5]],
    y: &[f64],
    cinv: &nalgebra::DMatrix<f64>,
    active: [bool; 5],
) -> Option<([f64; 5], [[f64; 5]; 5])> {
    let idx: Vec<usize> = (0..5).filter(|i| active[*i]).collect();
    let k = idx.len();
    if k == 0 {
        return Some(([0.0; 5], [[0.0; 5]; 5]));
    }
    let n = a.len();
    let am = nalgebra::DMatrix::from_fn(n, k, |r, c| a[r][idx[c]]);
    // Columns scaled to unit weighted norm: the basis spans many decades.
    let scale: Vec<f64> = (0..k)
        .map(|c| {
            let col = am.column(c);
            (col.transpose() * cinv * col)[(0, 0)].max(1e-300).sqrt()
        })
        .collect();
    let am = nalgebra::DMatrix::from_fn(n, k, |r, c| am[(r, c)] / scale[c]);
    let yv = nalgebra::DVector::from_column_slice(y);
    let ata = am.transpose() * cinv * &am;
    let aty = am.transpose() * cinv * yv;
    let inv = ata.try_inverse()?;
    let x = &inv * aty;
    let mut coef = [0.0; 5];
    let mut cov = [[0.0; 5]; 5];
    for (p, &jp) in idx.iter().enumerate() {
        coef[jp] = x[p] / scale[p];
        for (q, &jq) in idx.iter().enumerate() {
            cov[jp][jq] = inv[(p, q)] / (scale[p] * scale[q]);
        }
    }
    Some((coef, cov))
}

/// Non-negative weighted least squares by elimination: drop the most negative coefficient
/// and refit until none is negative.
fn nnls(a: &[[f64; 5]], y: &[f64], w: &nalgebra::DMatrix<f64>) -> ([f64; 5], [[f64; 5]; 5]) {
    let mut active = [true; 5];
    let (mut coef, mut cov) = ([0.0; 5], [[0.0; 5]; 5]);
    // The variance each term has with every term free: what an eliminated term's upper
    // bound is stated from.
    let mut free_var = [0.0; 5];
    for round in 0..5 {
        if let Some((c, v)) = weighted_ls(a, y, w, active) {
            coef = c;
            cov = v;
            if round == 0 {
                free_var = [v[0][0], v[1][1], v[2][2], v[3][3], v[4][4]];
            }
        } else {
            // Singular (too few points): keep only the white-noise term.
            active = [false, true, false, false, false];
            if let Some((c, v)) = weighted_ls(a, y, w, active) {
                coef = c;
                cov = v;
            }
            break;
        }
        let worst = (0..5)
            .filter(|i| active[*i] && coef[*i] < 0.0)
            .min_by(|i, j| coef[*i].total_cmp(&coef[*j]));
        match worst {
            Some(i) => active[i] = false,
            None => break,
        }
    }
    for i in 0..5 {
        if !active[i] {
            cov[i][i] = free_var[i].max(0.0);
        }
    }
    (coef, cov)
}

/// Fits the five noise terms to an overlapping Allan-deviation curve: iteratively
/// reweighted, each point's σ̂² weighted by edf / (2 σ⁴) with σ the *model's* value (the
/// measured one would favour the points that happen to fall low).
#[must_use]
pub fn fit(points: &[Point]) -> Fit {
    let a: Vec<[f64; 5]> = points.iter().map(|p| basis(p.tau_s)).collect();
    let y: Vec<f64> = points.iter().map(|p| p.adev * p.adev).collect();
    let mut model: Vec<f64> = y.clone();
    let (mut coef, mut cov) = ([0.0; 5], [[0.0; 5]; 5]);
    for _ in 0..6 {
        // Covariance of the σ̂² estimates: var = 2 σ⁴ / edf (σ from the model), and the
        // estimates at τ₁ < τ₂ share data: their correlation is taken as √(τ₁/τ₂).
        let sd: Vec<f64> = points
            .iter()
            .zip(&model)
            .map(|(p, m)| (2.0 / p.edf).sqrt() * m)
            .collect();
        let np = points.len();
        let c = nalgebra::DMatrix::from_fn(np, np, |i, j| {
            let (t1, t2) = (points[i].tau_s, points[j].tau_s);
            sd[i] * sd[j] * (t1.min(t2) / t1.max(t2)).sqrt()
        });
        let Some(w) = c.try_inverse() else {
            break;
        };
        (coef, cov) = nnls(&a, &y, &w);
        // Scale the covariance by the reduced chi-square when the residuals are larger than
        // the intervals say (the model may not hold).
        let r = nalgebra::DVector::from_iterator(
            np,
            a.iter()
                .zip(&y)
                .map(|(row, yi)| yi - row.iter().zip(&coef).map(|(b, c)| b * c).sum::<f64>()),
        );
        let dof = np.saturating_sub(coef.iter().filter(|c| **c != 0.0).count());
        if dof > 0 {
            let chi2 = (r.transpose() * &w * &r)[(0, 0)];
            let scale = (chi2 / dof as f64).max(1.0);
            for row in &mut cov {
                for x in row.iter_mut() {
                    *x *= scale;
                }
            }
        }
        model = a
            .iter()
            .zip(&y)
            .map(|(row, yi)| {
                let m: f64 = row.iter().zip(&coef).map(|(b, c)| b * c.max(0.0)).sum();
                if m > 0.0 { m } else { *yi }
            })
            .collect();
    }
    // c = x², so x = √c and σ_x = σ_c / (2√c) (delta method); a term fitted at zero keeps
    // the bound √(2σ_c) its variance allows.
    let term = |i: usize| {
        let c = coef[i].max(0.0);
        let sd_c = cov[i][i].max(0.0).sqrt();
        let value = c.sqrt();
        let pm95 = if value > 0.0 && 1.96 * sd_c < c {
            1.96 * sd_c / (2.0 * value)
        } else {
            (c + 1.96 * sd_c).sqrt() - value
        };
        Term { value, pm95 }
    };
    let (min_tau_s, min_adev) = points
        .iter()
        .min_by(|p, q| p.adev.total_cmp(&q.adev))
        .map_or((0.0, 0.0), |p| (p.tau_s, p.adev));
    let rrw = term(3);
    Fit {
        quantization: term(0),
        arw: term(1),
        bias_instability: term(2),
        rrw,
        rate_ramp: term(4),
        min_tau_s,
        min_adev,
        bias_model: if rrw.value > rrw.pm95 && rrw.value > 0.0 {
            "random walk"
        } else {
            "random constant"
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// NIST SP 1065's 1000-point test set: nᵢ₊₁ = 16807 nᵢ mod (2³¹ − 1), yᵢ = nᵢ/(2³¹ − 1).
    fn nist() -> Vec<f64> {
        let mut n: u64 = 1_234_567_890;
        (0..1000)
            .map(|_| {
                let y = n as f64 / 2_147_483_647.0;
                n = 16_807 * n % 2_147_483_647;
                y
            })
            .collect()
    }

    fn six_digits(a: f64, b: f64) -> bool {
        ((a - b) / b).abs() < 5e-7
    }

    #[test]
    fn nist_sp1065_test_set_gives_the_published_deviations() {
        let y = nist();
        let ms = [1, 10, 100];
        // NIST SP 1065, p. 108.
        let published_adev = [2.922_319e-1, 9.965_736e-2, 3.897_804e-2];
        let published_oadev = [2.922_319e-1, 9.159_953e-2, 3.241_343e-2];
        for (p, want) in adev(&y, 1.0, &ms).iter().zip(published_adev) {
            assert!(
                six_digits(p.adev, want),
                "ADEV τ={}: {} vs {want}",
                p.tau_s,
                p.adev
            );
        }
        for (p, want) in overlapping_adev(&y, 1.0, &ms).iter().zip(published_oadev) {
            assert!(
                six_digits(p.adev, want),
                "OADEV τ={}: {} vs {want}",
                p.tau_s,
                p.adev
            );
        }
    }

    #[test]
    fn chi_square_and_normal_quantiles() {
        assert!((normal_quantile(0.975) - 1.959_964).abs() < 1e-6);
        assert!((normal_quantile(0.158_655_25) + 1.0).abs() < 1e-6);
        // Exact quantiles (by bisection of the regularized incomplete gamma function):
        // within 1 % from 3 degrees of freedom on.
        for (edf, hi, lo) in [
            (3.0, 5.186_263, 0.833_891),
            (10.0, 14.325_506, 5.680_618),
            (100.0, 114.095_269, 85.905_326),
        ] {
            let (h, l) = (
                chi2_quantile(0.841_344_75, edf),
                chi2_quantile(0.158_655_25, edf),
            );
            assert!(((h - hi) / hi).abs() < 0.01, "{edf}: {h} vs {hi}");
            assert!(((l - lo) / lo).abs() < 0.01, "{edf}: {l} vs {lo}");
        }
    }

    #[test]
    fn the_grid_stops_at_a_third_of_the_record() {
        assert_eq!(octave_grid(100), vec![1, 2, 4, 8, 16, 32]);
        assert!(octave_grid(2).is_empty());
    }
}
