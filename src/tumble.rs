//! `characterize tumble`: each gyro axis' g-sensitivity (its bias per g of specific force,
//! along each body axis) from a multi-position static test: the box at rest in several
//! orientations, each for a minute or more (`sim --scenario tumble` makes one: each body
//! axis up and then down).
//!
//! The gyro and the accelerometer are averaged over each second; runs of seconds in which
//! both stay put are the positions (their first and last two seconds left out). Per gyro
//! axis, a least-squares fit over the positions of `r = b + G·f`, `f` the specific force
//! in g: `b` is the bias, `G`'s row the g-sensitivity, °/s per g.

use crate::rate_table::{BenchError, Second, second_means};
use nalgebra::{Matrix4, Vector3, Vector4};
use std::path::Path;

/// Standard gravity, m/s².
const G_MPS2: f64 = 9.806_65;

/// One position: the mean specific force (g) and the gyro's mean rate (°/s).
#[derive(Clone, Debug, PartialEq)]
pub struct Position {
    /// Specific force `[x, y, z]`, g.
    pub force_g: [f64; 3],
    /// Gyro rate `[p, q, r]`, °/s.
    pub rate_dps: [f64; 3],
    /// Seconds averaged.
    pub seconds: usize,
}

/// The answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Tumble {
    /// The positions found, in order.
    pub positions: Vec<Position>,
    /// `G`, °/s per g: row = gyro axis `[p, q, r]`, column = specific-force axis `[x, y, z]`.
    pub g_sensitivity_dps_per_g: [[f64; 3]; 3],
    /// The bias `b` per axis, °/s.
    pub bias_dps: [f64; 3],
    /// Root-mean-square of the positions about the fit, °/s per axis.
    pub residual_rms_dps: [f64; 3],
}

/// Two seconds of one position: the gyro within 0.1 °/s and the accelerometer within
/// 0.02 g on every axis.
fn still(a: &Second, b: &Second) -> bool {
    let near =
        |x: &[f64; 3], y: &[f64; 3], tol: f64| x.iter().zip(y).all(|(u, v)| (u - v).abs() <= tol);
    near(&a.0, &b.0, 0.1) && near(&a.1, &b.1, 0.02 * G_MPS2)
}

/// Finds the positions and fits `r = b + G·f` per gyro axis.
///
/// # Errors
/// [`BenchError`] naming the file when it has no accelerometer, or too few positions
/// turned enough ways to tell `G` apart.
pub fn characterize(path: &Path, warn: impl FnMut(String)) -> Result<Tumble, BenchError> {
    let unusable = |reason: String| BenchError::Unusable {
        path: path.display().to_string(),
        reason,
    };
    let secs = second_means(path, warn)?;
    let finite = |s: &Second| s.0[0].is_finite() && s.1[0].is_finite();
    let mut positions = Vec::new();
    let mut i = 0;
    while i < secs.len() {
        let mut j = i + 1;
        while j < secs.len() && finite(&secs[j]) && still(&secs[j], &secs[j - 1]) {
            j += 1;
        }
        if finite(&secs[i]) && j - i >= 10 {
            let inner = &secs[i + 2..j - 2];
            let n = inner.len() as f64;
            let mean = |f: &dyn Fn(&Second) -> [f64; 3]| {
                [0, 1, 2].map(|k| inner.iter().map(|s| f(s)[k]).sum::<f64>() / n)
            };
            positions.push(Position {
                force_g: mean(&|s| s.1).map(|x| x / G_MPS2),
                rate_dps: mean(&|s| s.0),
                seconds: inner.len(),
            });
        }
        i = j;
    }
    if positions.len() < 4 {
        return Err(unusable(format!(
            "{} positions at rest found (with /imu/gyro and /imu/accel); a tumble test needs at least 4, the box turned a different way in each",
            positions.len()
        )));
    }
    // The normal equations of [1, fx, fy, fz]·[b, Gx, Gy, Gz] = r, one per gyro axis.
    let mut ata = Matrix4::zeros();
    let mut atr = [Vector4::zeros(); 3];
    for p in &positions {
        let row = Vector4::new(1.0, p.force_g[0], p.force_g[1], p.force_g[2]);
        ata += row * row.transpose();
        for (k, atr) in atr.iter_mut().enumerate() {
            *atr += row * p.rate_dps[k];
        }
    }
    let spread = Vector3::from_iterator((0..3).map(|k| {
        let v: Vec<f64> = positions.iter().map(|p| p.force_g[k]).collect();
        v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
    }));
    let inv = ata
        .try_inverse()
        .filter(|_| spread.min() >= 0.5)
        .ok_or_else(|| {
            unusable(format!(
                "the positions do not turn every axis through gravity (the specific force spans {:.2} / {:.2} / {:.2} g on x / y / z; at least 0.5 g each is needed)",
                spread.x, spread.y, spread.z
            ))
        })?;
    let coef = atr.map(|v| inv * v);
    let residual_rms_dps = [0, 1, 2].map(|k| {
        let ss: f64 = positions
            .iter()
            .map(|p| {
                let row = Vector4::new(1.0, p.force_g[0], p.force_g[1], p.force_g[2]);
                (p.rate_dps[k] - row.dot(&coef[k])).powi(2)
            })
            .sum();
        (ss / positions.len() as f64).sqrt()
    });
    Ok(Tumble {
        positions,
        g_sensitivity_dps_per_g: coef.map(|c| [c[1], c[2], c[3]]),
        bias_dps: coef.map(|c| c[0]),
        residual_rms_dps,
    })
}
