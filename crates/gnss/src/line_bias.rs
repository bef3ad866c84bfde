//! The line bias's drift followed as the epochs come (`gnss solve --track-line-bias H
//! --causal`): what a box can do in flight, where the centred window of the offline
//! tracker would need the epochs still to come.
//!
//! Each epoch's unknown-bias solution measures the bias of each baseline (noisily: its
//! pitch and roll share the unknowns). The follower averages those of the last `H` hours
//! and gives the mean to the next epoch, once they span half the window (before, the
//! caller keeps the calibration's bias). A trailing mean lags a drifting bias by half its
//! window (the simulated daily cycle of 2 mm moves up to 0.52 mm an hour: 0.26 mm behind
//! with one hour); a straight line fitted to the window has no such lag but doubles the
//! noise at its end, and the measured biases' noise is slow (the antenna pattern seen
//! along slowly moving lines of sight), so on the held-out day the mean was the better
//! (docs/gnss.md).

use super::L1_WAVELENGTH_M;
use std::collections::VecDeque;

/// Measured line biases `bias_m` with the whole cycles that set them apart from `known`
/// taken out (an unknown-bias solution's integers may differ from the tracker's by
/// whole cycles), m.
#[must_use]
pub fn nearest_cycle(bias_m: [f64; 2], known: [f64; 2]) -> [f64; 2] {
    [0, 1].map(|i| {
        let d = bias_m[i] - known[i];
        known[i] + d - (d / L1_WAVELENGTH_M).round() * L1_WAVELENGTH_M
    })
}

/// The line bias of each baseline, followed through the epochs so far.
#[derive(Clone, Debug)]
pub struct LineBiasFollower {
    window_secs: f64,
    known: [f64; 2],
    /// `(t s, bias m)` of the points inside the window, oldest first.
    points: VecDeque<(f64, [f64; 2])>,
    sum: [f64; 2],
}

impl LineBiasFollower {
    /// A follower around the calibrated bias `known` (m; the measured biases' whole cycles
    /// are taken out against it) over a trailing window of `hours`.
    #[must_use]
    pub fn new(known: [f64; 2], hours: f64) -> Self {
        Self {
            window_secs: hours * 3600.0,
            known,
            points: VecDeque::new(),
            sum: [0.0; 2],
        }
    }

    /// Adds the biases an unknown-bias solution found at `t_secs`, m. Points must come in
    /// time order; a non-finite one, or one older than the newest, is ignored.
    pub fn add(&mut self, t_secs: f64, bias_m: [f64; 2]) {
        if !t_secs.is_finite() || !bias_m.iter().all(|b| b.is_finite()) {
            return;
        }
        if self.points.back().is_some_and(|(last, _)| t_secs < *last) {
            return;
        }
        let v = nearest_cycle(bias_m, self.known);
        for (sum, x) in self.sum.iter_mut().zip(v) {
            *sum += x;
        }
        self.points.push_back((t_secs, v));
    }

    /// The bias at `t_secs`, m: the mean of the window's points before it, `None` until
    /// they span half the window.
    pub fn bias_at(&mut self, t_secs: f64) -> Option<[f64; 2]> {
        while let Some(&(old, v)) = self.points.front() {
            if old >= t_secs - self.window_secs {
                break;
            }
            self.points.pop_front();
            for (sum, x) in self.sum.iter_mut().zip(v) {
                *sum -= x;
            }
        }
        let (first, last) = (self.points.front()?.0, self.points.back()?.0);
        if last - first < 0.5 * self.window_secs {
            return None;
        }
        let n = self.points.len() as f64;
        Some(self.sum.map(|s| s / n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drifting_bias_is_followed_within_the_means_lag() {
        // A daily cycle of 2 mm around 10 mm on one baseline, a constant two cycles off the
        // known one on the other, one point a minute with ±0.5 mm of noise (xorshift64).
        let truth = |t: f64| 0.010 + 0.002 * (2.0 * std::f64::consts::PI * t / 86_400.0).sin();
        let hours = 1.0;
        let mut f = LineBiasFollower::new([0.011, -0.03], hours);
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut worst = 0.0_f64;
        let mut all: Vec<(f64, f64)> = Vec::new();
        let mut followed = 0;
        for k in 0..(2 * 1440) {
            let t = 60.0 * f64::from(k);
            if let Some(b) = f.bias_at(t) {
                followed += 1;
                worst = worst.max((b[0] - truth(t)).abs());
                // Whole cycles are taken out against the known bias.
                assert!((b[1] + 0.03).abs() < 1e-9, "{b:?}");
                // The mean of the points of the last hour, by brute force.
                let window: Vec<f64> = all
                    .iter()
                    .filter(|(s, _)| *s >= t - hours * 3600.0)
                    .map(|(_, v)| *v)
                    .collect();
                let mean = window.iter().sum::<f64>() / window.len() as f64;
                assert!((b[0] - mean).abs() < 1e-12, "{} against {mean}", b[0]);
            }
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let noise = (state >> 11) as f64 / (1u64 << 53) as f64;
            let v = truth(t) + 0.001 * (noise - 0.5);
            f.add(t, [v, -0.03 + 2.0 * L1_WAVELENGTH_M]);
            all.push((t, v));
        }
        // From the first half hour on (once the points span half the window).
        assert_eq!(followed, 2 * 1440 - 31);
        // The lag at the steepest drift, 0.002 · 2π/86 400 s · 1800 s = 0.26 mm, plus the
        // noise of a mean of 30–60 points (σ at most 0.05 mm): against the 2 mm the
        // calibration's constant alone would be off.
        assert!(worst < 0.4e-3, "{worst}");
    }

    #[test]
    fn bad_points_are_ignored() {
        let mut f = LineBiasFollower::new([0.0; 2], 1.0);
        assert!(f.bias_at(0.0).is_none());
        for k in 0..100 {
            f.add(f64::from(k) * 60.0, [0.002, 0.001]);
        }
        f.add(f64::NAN, [0.0; 2]);
        f.add(7000.0, [f64::INFINITY, 0.0]);
        f.add(10.0, [1.0, 1.0]);
        let b = f.bias_at(6000.0).unwrap();
        assert!(
            (b[0] - 0.002).abs() < 1e-12 && (b[1] - 0.001).abs() < 1e-12,
            "{b:?}"
        );
    }
}
