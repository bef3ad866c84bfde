//! How late GPS attitudes reach the box: `glass-ahrs delay FILE`.
//!
//! A fix describes the attitude at some instant before the time it is stamped with (its
//! arrival): the receiver's solution and transport latency. Between two consecutive fixes
//! the aircraft turned by some rotation; the gyro measured the same rotation, over the same
//! interval *of the instants the fixes describe*. So the delay is the shift `d` that makes
//! the gyro's integral over `[t_k − d, t_{k+1} − d]` best match the rotation between fixes
//! `k` and `k + 1`: the GPS attitude rates matched against the gyro rates, as a
//! cross-correlation would, but on the rotation itself. A constant gyro bias turns every
//! interval by bias × its length, whatever the shift: it is fitted at each shift and taken
//! out. The fixes' noise averages out over many intervals.

use glass_core::Euler;
use glass_format::{Decoded, Message, Messages, RecordError};
use nalgebra::Vector3;
use std::path::Path;

/// The shifts tried, ms: from `-MAX_GYRO_LAG_MS` (the gyro later than the fixes: its
/// digital filter's group delay, its transport) to this.
pub const MAX_DELAY_MS: f64 = 400.0;
/// See [`MAX_DELAY_MS`].
pub const MAX_GYRO_LAG_MS: f64 = 100.0;

/// Consecutive fixes further apart than this, s, make no interval (an outage between).
const MAX_INTERVAL_SECS: f64 = 1.5;

/// What [`estimate`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct DelayEstimate {
    /// The delay, ms.
    pub delay_ms: f64,
    /// Root-mean-square mismatch per interval at that delay, degrees.
    pub rms_at_delay_deg: f64,
    /// The same with no delay, degrees.
    pub rms_at_zero_deg: f64,
    /// Intervals between consecutive fixes used.
    pub intervals: usize,
    /// Root-mean-square rotation between consecutive fixes, degrees: the motion the answer
    /// rests on (at rest there is nothing to match, and no answer).
    pub motion_rms_deg: f64,
}

/// Why no delay can be found.
#[derive(Debug, thiserror::Error)]
pub enum DelayError {
    /// Reading failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Not enough of the data that is needed.
    #[error("{0}")]
    NotEnough(String),
}

/// The gyro's rotation since the first sample, integrated: `at[i]` at time `t[i]`, the
/// rate of sample `i` held over the interval before it (as the filter takes it).
struct Integral {
    t_ns: Vec<u64>,
    at: Vec<Vector3<f64>>,
}

impl Integral {
    fn new(gyro: &[(u64, Vector3<f64>)]) -> Self {
        let mut t_ns = Vec::with_capacity(gyro.len());
        let mut at = Vec::with_capacity(gyro.len());
        let mut sum = Vector3::zeros();
        let mut prev: Option<u64> = None;
        for (t, w) in gyro {
            if let Some(p) = prev {
                if *t <= p {
                    continue;
                }
                sum += w * ((t - p) as f64 * 1e-9);
            }
            t_ns.push(*t);
            at.push(sum);
            prev = Some(*t);
        }
        Self { t_ns, at }
    }

    /// The integral at `t` (linear within a sample's interval); `None` outside the samples.
    fn at(&self, t: f64) -> Option<Vector3<f64>> {
        let first = *self.t_ns.first()? as f64;
        let last = *self.t_ns.last()? as f64;
        if t < first || t > last {
            return None;
        }
        let i = self.t_ns.partition_point(|x| (*x as f64) <= t);
        if i == 0 {
            return Some(self.at[0]);
        }
        if i >= self.t_ns.len() {
            return self.at.last().copied();
        }
        let (t0, t1) = (self.t_ns[i - 1] as f64, self.t_ns[i] as f64);
        let f = (t - t0) / (t1 - t0);
        Some(self.at[i - 1] + (self.at[i] - self.at[i - 1]) * f)
    }
}

/// The delay that best matches the gyro to the fixes: `gyro` as (time, body rate rad/s),
/// `fixes` as (time stamped, attitude), both in time order.
///
/// # Errors
/// [`DelayError::NotEnough`] with fewer than 20 usable intervals, or too little motion to
/// tell one delay from another.
pub fn estimate(
    gyro: &[(u64, Vector3<f64>)],
    fixes: &[(u64, Euler)],
) -> Result<DelayEstimate, DelayError> {
    let integral = Integral::new(gyro);
    // The rotation between consecutive fixes, in the body axes of the first: small (half a
    // second of motion), so its rotation vector is what the gyro integrates to.
    let pairs: Vec<(f64, f64, Vector3<f64>)> = fixes
        .windows(2)
        .filter(|w| {
            let dt = w[1].0.saturating_sub(w[0].0) as f64 * 1e-9;
            dt > 0.0 && dt <= MAX_INTERVAL_SECS
        })
        .map(|w| {
            let q0 = w[0].1.to_quaternion();
            let q1 = w[1].1.to_quaternion();
            (
                w[0].0 as f64,
                w[1].0 as f64,
                (q0.inverse() * q1).scaled_axis(),
            )
        })
        // Every shift is scored on the same intervals: those the gyro covers at both ends of
        // the shifts tried (so at every shift between).
        .filter(|(t0, t1, _)| {
            let covered = |s: f64| integral.at(t0 - s).is_some() && integral.at(t1 - s).is_some();
            covered(-MAX_GYRO_LAG_MS * 1e6) && covered(MAX_DELAY_MS * 1e6)
        })
        .collect();
    let intervals = pairs.len();
    let cost = |d_ms: f64| -> f64 {
        let d = d_ms * 1e6;
        // Each interval leaves a mismatch and its length, s.
        let mismatches: Vec<(Vector3<f64>, f64)> = pairs
            .iter()
            .filter_map(|(t0, t1, rv)| {
                let (a, b) = (integral.at(t0 - d)?, integral.at(t1 - d)?);
                Some((rv - (b - a), (t1 - t0) * 1e-9))
            })
            .collect();
        // The gyro's bias turns every interval by bias × its length: fitted and taken out
        // (a MEMS gyro's turn-on bias of 1 °/s would otherwise outweigh the delay's trace).
        let (num, den) = mismatches
            .iter()
            .fold((Vector3::zeros(), 0.0), |(n, d), (m, dt)| {
                (n + m * *dt, d + dt * dt)
            });
        let bias = if den > 0.0 {
            num / den
        } else {
            Vector3::zeros()
        };
        mismatches
            .iter()
            .map(|(m, dt)| (m - bias * *dt).norm_squared())
            .sum()
    };
    if intervals < 20 {
        return Err(DelayError::NotEnough(format!(
            "only {intervals} intervals between consecutive valid fixes with gyro data around them; at least 20 are needed"
        )));
    }
    let motion_rms_deg = (pairs.iter().map(|p| p.2.norm_squared()).sum::<f64>()
        / pairs.len() as f64)
        .sqrt()
        .to_degrees();
    // Every millisecond, then a parabola through the best and its neighbours.
    let grid: Vec<(f64, f64)> = (-(MAX_GYRO_LAG_MS as i32)..=MAX_DELAY_MS as i32)
        .map(|ms| (f64::from(ms), cost(f64::from(ms))))
        .collect();
    let zero = grid.iter().position(|g| g.0 == 0.0).unwrap_or(0);
    let best = grid
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
        .map_or(0, |(i, _)| i);
    let mut delay_ms = grid[best].0;
    if best > 0 && best + 1 < grid.len() {
        let (a, b, c) = (grid[best - 1].1, grid[best].1, grid[best + 1].1);
        let curvature = a - 2.0 * b + c;
        if curvature > 0.0 {
            delay_ms += 0.5 * (a - c) / curvature;
        }
    }
    let worst = grid.iter().map(|g| g.1).fold(0.0, f64::max);
    // A cost that hardly changes with the shift: the motion does not tell them apart.
    if worst <= grid[best].1 * 1.05 {
        return Err(DelayError::NotEnough(format!(
            "the aircraft turned too little between fixes ({motion_rms_deg:.3}° rms) to tell one delay from another; record some turns"
        )));
    }
    let rms = |c: f64| (c / intervals as f64).sqrt().to_degrees();
    Ok(DelayEstimate {
        delay_ms,
        rms_at_delay_deg: rms(cost(delay_ms)),
        rms_at_zero_deg: rms(grid[zero].1),
        intervals,
        motion_rms_deg,
    })
}

/// [`estimate`] over a recording's `/imu/gyro` and valid `/gps/attitude`.
///
/// # Errors
/// [`DelayError`] when it cannot be read or holds too little.
pub fn estimate_file(path: &Path, warn: impl FnMut(String)) -> Result<DelayEstimate, DelayError> {
    let mut gyro = Vec::new();
    let mut fixes = Vec::new();
    for item in Messages::open(path, warn)? {
        let Decoded { record, message } = item?;
        let t = record.log_time_ns();
        match message {
            Some(Message::Gyro(g)) => gyro.push((
                t,
                Vector3::new(g.p_dps, g.q_dps, g.r_dps).map(f64::to_radians),
            )),
            Some(Message::GpsAttitude(a)) if a.valid => {
                fixes.push((t, Euler::from_degrees(a.yaw_deg, a.pitch_deg, a.roll_deg)));
            }
            _ => {}
        }
    }
    estimate(&gyro, &fixes)
}
