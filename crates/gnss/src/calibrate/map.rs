//! The antenna phase map: a value per baseline on an azimuth/elevation grid in body axes,
//! bilinear between nodes, and its least-squares fit.

use super::cg::conjugate_gradients;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// An azimuth/elevation phase map per baseline, body axes: bilinear between grid nodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseMap {
    /// Grid spacing in azimuth and elevation, degrees.
    pub step_deg: f64,
    /// Nodes in azimuth (0° … 360° − step).
    pub n_az: usize,
    /// Nodes in elevation (0° … 90°).
    pub n_el: usize,
    /// The map of each baseline, mm, row-major by elevation (`el * n_az + az`).
    pub values_mm: [Vec<f64>; 2],
}

impl PhaseMap {
    pub(super) fn zero(step_deg: f64) -> Self {
        let n_az = (360.0 / step_deg).round() as usize;
        let n_el = (90.0 / step_deg).round() as usize + 1;
        Self {
            step_deg,
            n_az,
            n_el,
            values_mm: [vec![0.0; n_az * n_el], vec![0.0; n_az * n_el]],
        }
    }

    pub(super) fn check(&self) -> Result<(), String> {
        let ok_step = self.step_deg.is_finite() && self.step_deg > 0.0;
        if !ok_step
            || self.n_az != (360.0 / self.step_deg).round() as usize
            || self.n_el != (90.0 / self.step_deg).round() as usize + 1
        {
            return Err(format!(
                "the map grid ({} × {} nodes, step {}°) does not cover the sky",
                self.n_az, self.n_el, self.step_deg
            ));
        }
        for v in &self.values_mm {
            if v.len() != self.n_az * self.n_el || !v.iter().all(|x| x.is_finite()) {
                return Err(format!(
                    "the map must hold {} finite values per baseline",
                    self.n_az * self.n_el
                ));
            }
        }
        Ok(())
    }

    /// The four nodes and weights of the line of sight `los_body` (unit, body axes); below
    /// the body horizontal the lowest row is used.
    fn weights(&self, los_body: &Vector3<f64>) -> [(usize, f64); 4] {
        let az = los_body.y.atan2(los_body.x).to_degrees().rem_euclid(360.0) / self.step_deg;
        let el = ((-los_body.z).clamp(-1.0, 1.0).asin().to_degrees() / self.step_deg)
            .clamp(0.0, (self.n_el - 1) as f64);
        let i0 = (az.floor() as usize) % self.n_az;
        let i1 = (i0 + 1) % self.n_az;
        let fa = az - az.floor();
        let j0 = (el.floor() as usize).min(self.n_el - 2);
        let fe = el - j0 as f64;
        let n = |i: usize, j: usize| j * self.n_az + i;
        [
            (n(i0, j0), (1.0 - fa) * (1.0 - fe)),
            (n(i1, j0), fa * (1.0 - fe)),
            (n(i0, j0 + 1), (1.0 - fa) * fe),
            (n(i1, j0 + 1), fa * fe),
        ]
    }

    /// The map of `baseline` along `los_body`, m.
    #[must_use]
    pub fn eval_m(&self, baseline: usize, los_body: &Vector3<f64>) -> f64 {
        self.weights(los_body)
            .iter()
            .map(|(k, w)| w * self.values_mm[baseline][*k])
            .sum::<f64>()
            * 1e-3
    }
}

/// Fits a map to `(body, value)` points by regularised least squares: bilinear data terms
/// plus `smoothing` × the squared differences of neighbouring nodes (azimuth differences
/// scaled to arc length), solved by conjugate gradients.
pub(super) fn fit_map(
    map: &mut PhaseMap,
    baseline: usize,
    points: &[(Vector3<f64>, f64)],
    smoothing: f64,
) {
    let (n_az, n_el) = (map.n_az, map.n_el);
    let nodes = n_az * n_el;
    // The normal matrix as a 9-point stencil per node: offset (di, dj) ∈ {−1, 0, 1}².
    let mut a = vec![[0.0f64; 9]; nodes];
    let mut rhs = vec![0.0; nodes];
    let slot = |from: usize, to: usize| -> usize {
        let (fi, fj) = (from % n_az, from / n_az);
        let (ti, tj) = (to % n_az, to / n_az);
        // Offsets stored as 0, 1, 2 for −1, 0, +1.
        let di = if ti == fi {
            1
        } else if ti == (fi + 1) % n_az {
            2
        } else {
            0
        };
        let dj = tj + 1 - fj;
        dj * 3 + di
    };
    for (body, v) in points {
        let w = map.weights(body);
        for (k, wk) in &w {
            rhs[*k] += wk * v * 1e3;
            for (l, wl) in &w {
                a[*k][slot(*k, *l)] += wk * wl;
            }
        }
    }
    let mut edge = |p: usize, q: usize, w: f64| {
        a[p][4] += w;
        a[q][4] += w;
        a[p][slot(p, q)] -= w;
        a[q][slot(q, p)] -= w;
    };
    for j in 0..n_el {
        let el = (j as f64 * map.step_deg).to_radians();
        let c = el.cos().max(0.05);
        for i in 0..n_az {
            let p = j * n_az + i;
            edge(p, j * n_az + (i + 1) % n_az, smoothing / (c * c));
            if j + 1 < n_el {
                edge(p, (j + 1) * n_az + i, smoothing);
            }
        }
    }
    // A tiny ridge keeps the system definite where no data and no edge reach.
    for row in &mut a {
        row[4] += 1e-9;
    }
    let apply = |x: &[f64], y: &mut [f64]| {
        for (p, row) in a.iter().enumerate() {
            let (i, j) = (p % n_az, p / n_az);
            let mut s = 0.0;
            for (k, coef) in row.iter().enumerate() {
                if *coef == 0.0 {
                    continue;
                }
                let (dj, di) = (k / 3, k % 3);
                if j + dj < 1 || j + dj > n_el {
                    continue;
                }
                let jj = j + dj - 1;
                let ii = (i + n_az + di - 1) % n_az;
                s += coef * x[jj * n_az + ii];
            }
            y[p] = s;
        }
    };
    let diag: Vec<f64> = a.iter().map(|r| r[4]).collect();
    map.values_mm[baseline] = conjugate_gradients(apply, &diag, &rhs);
}
