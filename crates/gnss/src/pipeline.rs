//! The whole chain from recorded phases to attitude (`glass-ahrs gnss solve`): integers
//! by the tracker, the phase map of a calibration, the known- or unknown-line-bias
//! solution, and optionally the line-bias drift followed through the recording.

use super::calibrate::Calibration;
use super::line_bias::{LineBiasFollower, nearest_cycle};
use super::solve::{self, Invalid, LineBias, Solution, Tracker};
use super::{Array, Sight};

/// How the attitude is solved.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveOptions {
    /// Solve the line bias at every epoch (separate clocks) instead of using the known one.
    pub unknown_bias: bool,
    /// The calibration: constant line bias and (if `use_map`) the phase map.
    pub calibration: Option<Calibration>,
    /// Apply the calibration's phase map.
    pub use_map: bool,
    /// Known line bias when there is no calibration, m.
    pub line_bias_m: [f64; 2],
    /// Follow the line-bias drift: the unknown-bias solutions' biases averaged over a
    /// centred window of this many hours, then used as the known bias (a second pass).
    pub track_hours: Option<f64>,
    /// With `track_hours`: follow the drift as the epochs come instead, from the epochs
    /// before each alone ([`LineBiasFollower`]); until they span half the window, the
    /// line bias as without tracking (the calibration's, a prior when it drifts).
    pub causal: bool,
    /// Phase error 1σ, m; `None`: the calibration's for the steps applied, else 5 mm.
    pub sigma_m: Option<f64>,
}

impl SolveOptions {
    /// The phase 1σ these options assume for the errors that differ from satellite to
    /// satellite, m: with a calibration, its rms after the steps applied less the line
    /// bias's drift (which is common to the satellites and enters as the bias's own 1σ).
    #[must_use]
    pub fn sigma_m(&self) -> f64 {
        self.sigma_m.unwrap_or_else(|| match &self.calibration {
            Some(c) if self.use_map => c.sigma_tracked_m,
            Some(c) => (c.sigma_raw_m.powi(2) - c.line_bias_sigma_m.powi(2))
                .max(c.sigma_tracked_m.powi(2))
                .sqrt(),
            None => 0.005,
        })
    }

    /// The line bias of the first pass.
    fn bias(&self) -> LineBias {
        if self.unknown_bias || (self.track_hours.is_some() && !self.causal) {
            return LineBias::Unknown;
        }
        match &self.calibration {
            Some(c) if c.line_bias_sigma_m > 0.0 => LineBias::Prior {
                mean: c.line_bias_m,
                sigma_m: c.line_bias_sigma_m,
            },
            Some(c) => LineBias::Known(c.line_bias_m),
            None => LineBias::Known(self.line_bias_m),
        }
    }

    /// The white part of the phase error, m (the rest of a solution's covariance is common
    /// to consecutive epochs); `None` without a calibration, which alone measures it.
    #[must_use]
    pub fn white_m(&self) -> Option<f64> {
        let c = self.calibration.as_ref()?;
        Some(c.sigma_white_m.min(self.sigma_m()))
    }

    fn line_bias(&self) -> [f64; 2] {
        self.calibration
            .as_ref()
            .map_or(self.line_bias_m, |c| c.line_bias_m)
    }
}

/// One epoch's outcome.
pub type EpochResult = Result<Solution, Invalid>;

/// The phases of one epoch less the map at the attitude `sol` gives, and the solution
/// again with the same integers.
fn with_map(
    array: &Array,
    cal: &Calibration,
    sights: &[Sight],
    sol: &Solution,
    bias: LineBias,
    sigma_m: f64,
) -> EpochResult {
    let mut sol = sol.clone();
    // Twice: the map is looked up at the corrected attitude the second time.
    for _ in 0..2 {
        let corrected = cal.correct(&sol.attitude, sights);
        sol = solve::check(solve::solve_with_integers(
            array,
            &corrected,
            &sol.integers,
            bias,
            sigma_m,
            &sol.attitude,
        )?)?;
    }
    Ok(sol)
}

/// The epoch solved again with the integers of `sol` and line bias `bias`: less the map
/// when there is a calibration's, else as it comes.
fn refine(
    array: &Array,
    cal: Option<&Calibration>,
    sights: &[Sight],
    sol: &Solution,
    bias: LineBias,
    sigma_m: f64,
) -> EpochResult {
    match cal {
        Some(c) => with_map(array, c, sights, sol, bias, sigma_m),
        None => solve::check(solve::solve_with_integers(
            array,
            sights,
            &sol.integers,
            bias,
            sigma_m,
            &sol.attitude,
        )?),
    }
}

/// The chain epoch by epoch, as the phases come (`glass-ahrs live` with a calibration, and
/// the first pass of [`solve_all`]): the tracker's integers, then the solution with the line
/// bias these options give, the causal follower's (`track_hours` with `causal`) once it has
/// enough, or unknown (`track_hours` without `causal`: the centred window's first pass).
#[derive(Clone, Debug)]
pub struct Solver {
    opts: SolveOptions,
    sigma: f64,
    known: [f64; 2],
    track_sigma: f64,
    tracker: Option<(Array, Tracker)>,
    follower: Option<LineBiasFollower>,
}

impl Solver {
    /// A solver that has seen no epoch.
    #[must_use]
    pub fn new(opts: SolveOptions) -> Self {
        let sigma = opts.sigma_m();
        let known = opts.line_bias();
        // With a map, the integers are found on the phases as they come (the map needs the
        // attitude), so the tracker allows for the whole uncalibrated error.
        let track_sigma = match opts.calibration.as_ref().filter(|_| opts.use_map) {
            Some(c) => c.sigma_raw_m.max(sigma),
            None => sigma,
        };
        let follower = opts
            .track_hours
            .filter(|_| opts.causal)
            .map(|h| LineBiasFollower::new(known, h));
        Self {
            opts,
            sigma,
            known,
            track_sigma,
            tracker: None,
            follower,
        }
    }

    /// Solves the epoch at `t_secs` (in time order; a new array starts a new tracker).
    ///
    /// # Errors
    /// [`Invalid`]: no integers fixed, or a solution that fails the integrity test.
    pub fn epoch(&mut self, t_secs: f64, array: &Array, sights: &[Sight]) -> EpochResult {
        let (opts, sigma) = (&self.opts, self.sigma);
        let cal = opts.calibration.as_ref().filter(|_| opts.use_map);
        let t = match &mut self.tracker {
            Some((a, t)) if a == array => t,
            _ => {
                &mut self
                    .tracker
                    .insert((*array, Tracker::new(*array, self.known, self.track_sigma)))
                    .1
            }
        };
        let fixed = t.epoch(sights);
        if let Some(f) = &mut self.follower {
            // The bias from the epochs before this one, then this one's own measurement.
            let bias = f
                .bias_at(t_secs)
                .map_or_else(|| opts.bias(), LineBias::Known);
            return fixed.and_then(|sol| {
                if let Ok(Some(b)) = refine(array, cal, sights, &sol, LineBias::Unknown, sigma)
                    .map(|u| u.line_bias_m)
                {
                    f.add(t_secs, b);
                }
                refine(array, cal, sights, &sol, bias, sigma)
            });
        }
        let bias = opts.bias();
        // The tracker's own fix is already the known-bias solution without a map.
        fixed.and_then(|sol| {
            if cal.is_none() && matches!(bias, LineBias::Known(_)) {
                Ok(sol)
            } else {
                refine(array, cal, sights, &sol, bias, sigma)
            }
        })
    }
}

/// Solves every epoch `(time s, array, sights)` of a recording.
#[must_use]
pub fn solve_all(epochs: &[(f64, Array, Vec<Sight>)], opts: &SolveOptions) -> Vec<EpochResult> {
    let mut solver = Solver::new(opts.clone());
    let first: Vec<EpochResult> = epochs
        .iter()
        .map(|(t, array, sights)| solver.epoch(*t, array, sights))
        .collect();
    let (sigma, known) = (solver.sigma, solver.known);
    let cal = opts.calibration.as_ref().filter(|_| opts.use_map);
    let Some(hours) = opts.track_hours.filter(|_| !opts.causal) else {
        return first;
    };
    // The unknown-bias solutions' biases (whole cycles taken out against the known one),
    // averaged over the centred window, become each epoch's known bias.
    let pts: Vec<(f64, [f64; 2])> = epochs
        .iter()
        .zip(&first)
        .filter_map(|((t, _, _), r)| {
            let b = r.as_ref().ok()?.line_bias_m?;
            Some((*t, nearest_cycle(b, known)))
        })
        .collect();
    let half = hours * 1800.0;
    let mut prefix = vec![[0.0; 2]; pts.len() + 1];
    for (k, (_, v)) in pts.iter().enumerate() {
        prefix[k + 1] = [prefix[k][0] + v[0], prefix[k][1] + v[1]];
    }
    let (mut lo, mut hi) = (0usize, 0usize);
    epochs
        .iter()
        .zip(first)
        .map(|((t, array, sights), r)| {
            let sol = r?;
            while lo < pts.len() && pts[lo].0 < t - half {
                lo += 1;
            }
            while hi < pts.len() && pts[hi].0 <= t + half {
                hi += 1;
            }
            let n = hi.saturating_sub(lo);
            let bias = if n == 0 {
                known
            } else {
                [0, 1].map(|i| (prefix[hi][i] - prefix[lo][i]) / n as f64)
            };
            refine(array, cal, sights, &sol, LineBias::Known(bias), sigma)
        })
        .collect()
}
