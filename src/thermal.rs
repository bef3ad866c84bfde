//! The gyro's bias against its temperature, from a recording at rest through a warm-up
//! (`/imu/gyro` and `/imu/temperature`): what `tune --warm-up` writes as `[temperature]`
//! and `characterize thermal` charts.

use glass_core::gains::TemperatureSection;
use glass_format::{Message, Messages, RecordError, round_dp};
use std::path::Path;

/// The least temperature range a fit needs, °C.
pub const MIN_RANGE_C: f64 = 3.0;

/// A fit and what it was made from.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalFit {
    /// The fit, as a gains file holds it.
    pub section: TemperatureSection,
    /// Per `/imu/temperature` message: its temperature, °C, and the mean rate `[p, q, r]`
    /// (°/s) of the gyro samples until the next one (a bin with under half the typical
    /// count of samples, the recording's last, is left out).
    pub bins: Vec<(f64, [f64; 3])>,
    /// Each axis' intercept `a` of `r = a + k·(T − reference)`, °/s.
    pub intercept_dps: [f64; 3],
    /// Root-mean-square of the bins about the fit, °/s per axis.
    pub residual_rms_dps: [f64; 3],
}

/// Why there is no fit.
#[derive(Debug, thiserror::Error)]
pub enum ThermalError {
    /// Reading failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Not the recording a fit needs.
    #[error(
        "{path}: a warm-up fit needs /imu/temperature over at least {MIN_RANGE_C} °C with the gyro at rest (found {samples} gyro samples after a temperature, over {range_c:.1} °C)"
    )]
    NotEnough {
        /// The file.
        path: String,
        /// Gyro samples paired with a temperature.
        samples: u64,
        /// The temperature range seen, °C.
        range_c: f64,
    },
}

/// Fits each gyro axis' rate at rest against the latest temperature, `r = a + k·(T − T̄)`,
/// by least squares over every sample (the box must not turn).
///
/// # Errors
/// [`ThermalError`] naming the file.
pub fn fit(path: &Path, warn: impl FnMut(String)) -> Result<ThermalFit, ThermalError> {
    let mut temp = None;
    let (mut n, mut st, mut stt) = (0u64, 0.0, 0.0);
    let (mut sr, mut str_) = ([0.0; 3], [0.0; 3]);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut bins: Vec<(f64, [f64; 3], u64)> = Vec::new();
    for item in Messages::open(path, warn)? {
        match item?.message {
            Some(Message::Temperature(t)) => {
                temp = Some(t.temp_c);
                lo = lo.min(t.temp_c);
                hi = hi.max(t.temp_c);
                bins.push((t.temp_c, [0.0; 3], 0));
            }
            Some(Message::Gyro(g)) => {
                let Some(t) = temp else { continue };
                n += 1;
                st += t;
                stt += t * t;
                let rate = [g.p_dps, g.q_dps, g.r_dps];
                let bin = bins.last_mut();
                for (i, r) in rate.into_iter().enumerate() {
                    sr[i] += r;
                    str_[i] += t * r;
                }
                if let Some(b) = bin {
                    for (sum, r) in b.1.iter_mut().zip(rate) {
                        *sum += r;
                    }
                    b.2 += 1;
                }
            }
            _ => {}
        }
    }
    let range_c = if hi >= lo { hi - lo } else { 0.0 };
    if n < 100 || range_c < MIN_RANGE_C {
        return Err(ThermalError::NotEnough {
            path: path.display().to_string(),
            samples: n,
            range_c,
        });
    }
    let nf = n as f64;
    let mean_t = st / nf;
    let var_t = stt / nf - mean_t * mean_t;
    let k = [0, 1, 2].map(|i| (str_[i] / nf - mean_t * sr[i] / nf) / var_t);
    let a = [0, 1, 2].map(|i| sr[i] / nf);
    // A second cut short (the recording's last) is noisier than the rest: left out.
    let mut counts: Vec<u64> = bins.iter().map(|b| b.2).collect();
    counts.sort_unstable();
    let typical = counts.get(counts.len() / 2).copied().unwrap_or(0);
    let bins: Vec<(f64, [f64; 3])> = bins
        .into_iter()
        .filter(|b| b.2 > 0 && 2 * b.2 >= typical)
        .map(|(t, sum, count)| (t, sum.map(|s| s / count as f64)))
        .collect();
    let residual_rms_dps = [0, 1, 2].map(|i| {
        let ss: f64 = bins
            .iter()
            .map(|(t, r)| (r[i] - a[i] - k[i] * (t - mean_t)).powi(2))
            .sum();
        (ss / bins.len().max(1) as f64).sqrt()
    });
    Ok(ThermalFit {
        section: TemperatureSection {
            reference_c: round_dp(mean_t, 3),
            bias_dps_per_c: k.map(|x| round_dp(x, 7)),
            range_c: [lo, hi],
        },
        bins,
        intercept_dps: a,
        residual_rms_dps,
    })
}
