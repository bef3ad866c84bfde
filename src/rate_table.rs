//! `characterize rate-table`: each gyro axis' scale factor, its linearity and the
//! cross-axis couplings, from a recording on a rate table that steps through known rates
//! about one axis at a time, with rests between (`sim --scenario rate-table` makes one).
//!
//! The gyro is averaged over each second; runs of seconds that agree with each other
//! within the noise are the table's plateaus (the first and last second of each, the
//! table's ramps, are left out). A plateau's largest axis is the one on the table; its
//! rate is matched to the nearest of the rates the table was told (`--rates`), signed; a
//! plateau at rest is rate 0 on every axis. Per axis, the measured rate against the
//! table's is fitted with a line: its slope less 1 is the scale-factor error, its
//! intercept the bias, the largest distance from it the nonlinearity, and a term in the
//! rate's size beside it the asymmetry; the other axes' rates on the same plateaus give
//! the couplings.

use glass_format::{Message, Messages, RecordError};
use std::path::Path;

/// One plateau: the axis on the table (`None` at rest), its rate, the gyro's mean.
#[derive(Clone, Debug, PartialEq)]
pub struct Plateau {
    /// The axis turning (0 p, 1 q, 2 r), or `None` at rest.
    pub axis: Option<usize>,
    /// The table's rate, °/s (0 at rest).
    pub table_dps: f64,
    /// The gyro's mean rate `[p, q, r]`, °/s.
    pub measured_dps: [f64; 3],
    /// Seconds averaged.
    pub seconds: usize,
}

/// One axis' answer.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisFit {
    /// Slope less 1: the gyro reads `(1 + it)` × the table's rate.
    pub scale_error: f64,
    /// Intercept, °/s.
    pub bias_dps: f64,
    /// The largest distance of a plateau from the line, % of the largest rate.
    pub nonlinearity_pct_fs: f64,
    /// The axis' scale asymmetry, a fraction: its scale is `1 + a` turning one way and
    /// `1 − a` the other, the `a` of `b + (1 + s)·ω + a·|ω|` fitted to the same plateaus
    /// (a scale other one way than the other, which no linear rate map and no rate-map
    /// state describes).
    pub asymmetry: f64,
    /// How much of this axis' table rate the other axes read `[p, q, r]` (this axis' own
    /// entry 0): the cross-axis couplings, fractions.
    pub coupling: [f64; 3],
    /// Plateaus with this axis on the table.
    pub plateaus: usize,
}

/// The whole answer.
#[derive(Clone, Debug, PartialEq)]
pub struct RateTable {
    /// Every plateau found, in order.
    pub plateaus: Vec<Plateau>,
    /// Per axis, when it was on the table at two rates at least.
    pub axes: [Option<AxisFit>; 3],
}

/// Why a bench test (`rate-table`, `tumble`) gives no answer.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Reading failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The recording is not what the command needs.
    #[error("{path}: {reason}")]
    Unusable {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}

/// One second's mean gyro rate (°/s) and specific force (m/s²).
pub(crate) type Second = ([f64; 3], [f64; 3]);

/// One-second means of `/imu/gyro` (°/s) and `/imu/accel` (m/s²), from the first gyro
/// sample on; a second without samples of a topic is NaN there (a gap ends a plateau).
pub(crate) fn second_means(
    path: &Path,
    warn: impl FnMut(String),
) -> Result<Vec<Second>, RecordError> {
    // Per second: the sums and counts of each topic.
    let mut bins: Vec<([f64; 3], u32, [f64; 3], u32)> = Vec::new();
    let mut start = None;
    for item in Messages::open(path, warn)? {
        let item = item?;
        let (values, gyro) = match item.message {
            Some(Message::Gyro(g)) => ([g.p_dps, g.q_dps, g.r_dps], true),
            Some(Message::Accel(a)) => ([a.x_mps2, a.y_mps2, a.z_mps2], false),
            _ => continue,
        };
        let t = item.record.log_time_ns();
        let t0 = match start {
            Some(t0) => t0,
            None if gyro => *start.insert(t),
            None => continue,
        };
        let index = usize::try_from(t.saturating_sub(t0) / 1_000_000_000).unwrap_or(usize::MAX);
        if index >= bins.len() {
            // A recording's seconds, not a corrupt time's (a day of gyro at most).
            if index > 86_400 * 7 {
                continue;
            }
            bins.resize(index + 1, ([0.0; 3], 0, [0.0; 3], 0));
        }
        let bin = &mut bins[index];
        let (sum, n) = if gyro {
            (&mut bin.0, &mut bin.1)
        } else {
            (&mut bin.2, &mut bin.3)
        };
        for (s, v) in sum.iter_mut().zip(values) {
            *s += v;
        }
        *n += 1;
    }
    let mean = |sum: [f64; 3], n: u32| {
        if n > 0 {
            sum.map(|s| s / f64::from(n))
        } else {
            [f64::NAN; 3]
        }
    };
    Ok(bins
        .into_iter()
        .map(|(g, ng, a, na)| (mean(g, ng), mean(a, na)))
        .collect())
}

/// Two one-second means that belong to one plateau: every axis within 0.2 °/s plus 1 % of
/// the table's rate (the largest axis of either). The axes off the table take the table's
/// share too: turning at 100 °/s, a second holds a little over a quarter turn, and the
/// g-sensitivity the turn sweeps moves those axes' means by a few tenths from one second to
/// the next (with each axis' own 1 % the ±100 °/s steps broke into runs under 5 s).
fn same(a: &[f64; 3], b: &[f64; 3]) -> bool {
    let rate = a.iter().chain(b).fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= 0.2 + 0.01 * rate)
}

/// Finds the plateaus and fits each axis.
///
/// # Errors
/// [`BenchError`] naming the file when it has no usable plateaus, or a plateau matches
/// none of `rates_dps`.
pub fn characterize(
    path: &Path,
    rates_dps: &[f64],
    warn: impl FnMut(String),
) -> Result<RateTable, BenchError> {
    let unusable = |reason: String| BenchError::Unusable {
        path: path.display().to_string(),
        reason,
    };
    if rates_dps.is_empty() || !rates_dps.iter().all(|r| r.is_finite() && *r > 0.0) {
        return Err(unusable("--rates must be positive numbers of °/s".into()));
    }
    let secs: Vec<[f64; 3]> = second_means(path, warn)?
        .into_iter()
        .map(|(g, _)| g)
        .collect();
    let least = rates_dps.iter().copied().fold(f64::INFINITY, f64::min);
    let mut plateaus = Vec::new();
    let mut i = 0;
    while i < secs.len() {
        let mut j = i + 1;
        while j < secs.len() && secs[j][0].is_finite() && same(&secs[j], &secs[j - 1]) {
            j += 1;
        }
        // Seconds i..j agree; the first and the last are the table's ramps.
        if secs[i][0].is_finite() && j - i >= 5 {
            let inner = &secs[i + 1..j - 1];
            let mean =
                [0, 1, 2].map(|k| inner.iter().map(|s| s[k]).sum::<f64>() / inner.len() as f64);
            let axis = (0..3)
                .max_by(|a, b| mean[*a].abs().total_cmp(&mean[*b].abs()))
                .unwrap_or(0);
            let plateau = if mean[axis].abs() < 0.5 * least {
                Plateau {
                    axis: None,
                    table_dps: 0.0,
                    measured_dps: mean,
                    seconds: inner.len(),
                }
            } else {
                let m = mean[axis].abs();
                let nearest = rates_dps
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - m).abs().total_cmp(&(b - m).abs()))
                    .unwrap_or(m);
                if (m - nearest).abs() > 0.2 * nearest {
                    return Err(unusable(format!(
                        "a plateau of {:.2} °/s about {} at {} s matches none of the table's rates ({rates_dps:?} °/s)",
                        mean[axis],
                        ["p", "q", "r"][axis],
                        i
                    )));
                }
                Plateau {
                    axis: Some(axis),
                    table_dps: nearest.copysign(mean[axis]),
                    measured_dps: mean,
                    seconds: inner.len(),
                }
            };
            plateaus.push(plateau);
        }
        i = j;
    }
    let axes = [0, 1, 2].map(|a| fit_axis(&plateaus, a));
    if axes.iter().all(Option::is_none) {
        return Err(unusable(format!(
            "no axis turned on the table at two rates or more ({} plateaus found); is this a rate-table recording?",
            plateaus.len()
        )));
    }
    Ok(RateTable { plateaus, axes })
}

/// Least-squares line through `(x, y)`: slope and intercept.
fn line(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (slope, my - slope * mx)
}

/// The `a` of the least-squares `y = b + s·x + a·|x|` through `(x, y)`; 0 when the rates
/// do not tell it (all of one sign).
fn asymmetry(points: &[(f64, f64)]) -> f64 {
    let (mut ata, mut aty) = (
        nalgebra::Matrix3::<f64>::zeros(),
        nalgebra::Vector3::zeros(),
    );
    for (x, y) in points {
        let row = nalgebra::Vector3::new(1.0, *x, x.abs());
        ata += row * row.transpose();
        aty += row * *y;
    }
    ata.lu().solve(&aty).map_or(0.0, |c| c.z)
}

fn fit_axis(plateaus: &[Plateau], a: usize) -> Option<AxisFit> {
    let on: Vec<&Plateau> = plateaus
        .iter()
        .filter(|p| p.axis.is_none_or(|x| x == a))
        .collect();
    let turning = on.iter().filter(|p| p.axis == Some(a)).count();
    let distinct: std::collections::BTreeSet<i64> = on
        .iter()
        .filter(|p| p.axis == Some(a))
        .map(|p| (p.table_dps * 1000.0).round() as i64)
        .collect();
    if distinct.len() < 2 {
        return None;
    }
    let pts: Vec<(f64, f64)> = on
        .iter()
        .map(|p| (p.table_dps, p.measured_dps[a]))
        .collect();
    let (slope, bias) = line(&pts);
    let fs = pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    let worst = pts
        .iter()
        .map(|(x, y)| (y - (slope * x + bias)).abs())
        .fold(0.0, f64::max);
    let coupling = [0, 1, 2].map(|b| {
        if b == a {
            0.0
        } else {
            let pts: Vec<(f64, f64)> = on
                .iter()
                .map(|p| (p.table_dps, p.measured_dps[b]))
                .collect();
            line(&pts).0
        }
    });
    Some(AxisFit {
        scale_error: slope - 1.0,
        bias_dps: bias,
        nonlinearity_pct_fs: 100.0 * worst / fs,
        asymmetry: asymmetry(&pts),
        coupling,
        plateaus: turning,
    })
}
