//! The GPS attitude's delay against the gyro, estimated while the filter runs
//! ([`crate::Config::estimate_delay`]): the online form of the `delay` command.
//!
//! Each pair of consecutive fixes turns the body by `F = q₀⁻¹ q₁`; the gyro, read over the
//! same interval moved back by a candidate delay `s`, turns it by `G(s)`. The mismatch
//! `F⁻¹ G(s)` (a rotation vector) is summed per candidate, every 1 ms from −100 to 400 ms,
//! over all the pairs seen, as squares and as moments about each pair's length: the gyro's
//! constant bias turns every pair by bias × length, and the bias that fits best is taken
//! out at each candidate, as `delay` does. The gyro is the calibrated one without the
//! filter's bias estimate, which fixes weighed with a wrong delay would move. The sum's
//! least, refined by the parabola through its two neighbours, is the estimate; its 1σ
//! comes from the curvature of a parabola fitted over ±20 ms about it and the least sum's
//! residual per pair (Δχ² = 1).
//! A wrong delay shows only where the rate changes between the two fixes of a pair (a
//! steady turn moves both ends alike), so the filter takes the estimate once it is known
//! to [`ESTIMATE_SIGMA_SECS`], or sooner when it says the delay in use is more than 3σ
//! wrong (see [`DelayTracker::better_than`]). From then on only the candidates within
//! 20 ms of it are summed; should the least reach the window's end, every sum starts again
//! over the whole range.

use super::history::{History, secs_between};
use crate::attitude::quat_exp;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// The smallest candidate delay, s (a gyro 100 ms later than the fixes).
const MIN_DELAY_SECS: f64 = -0.1;
/// The candidates' spacing, s.
const STEP_SECS: f64 = 0.001;
/// [`MIN_DELAY_SECS`] in ns (the candidates' shifts are taken in integers).
const MIN_DELAY_NS: i128 = -100_000_000;
/// [`STEP_SECS`] in ns.
const STEP_NS: i128 = 1_000_000;
/// Number of candidates: −100 to 400 ms.
const CANDIDATES: usize = 501;
/// Fix pairs further apart than this, s, are not compared (an outage between them).
const MAX_PAIR_SECS: f64 = 1.0;
/// Pairs before an estimate is taken.
const MIN_PAIRS: u32 = 10;
/// The estimate's 1σ, s, at which it is taken.
pub(super) const ESTIMATE_SIGMA_SECS: f64 = 0.01;
/// Gyro samples kept: 2 s at 1 kHz, the interval and the candidates' 0.5 s at any rate up
/// to that.
const RING: usize = 2048;
/// Once the estimate is known to [`ESTIMATE_SIGMA_SECS`], only the candidates this many
/// steps either side of it go on being summed (their sums so far are the full scan's, so
/// they stay comparable): a twelfth of the work per pair.
const WINDOW_HALF: usize = 20;
/// The candidates either side of the least that the parabola is fitted to.
const FIT_HALF: usize = 20;

/// One pair of consecutive fixes waiting for the gyro to pass its end plus the largest
/// negative delay.
#[derive(Clone, Copy, Debug)]
struct Pair {
    t0_ns: u64,
    t1_ns: u64,
    /// The fixes' body rotation from the first to the second.
    turn: UnitQuaternion<f64>,
}

/// See the module's text.
#[derive(Clone, Debug)]
pub(super) struct DelayTracker {
    /// Gyro rotation since the start, by sample time.
    ring: History<RING>,
    gyro: UnitQuaternion<f64>,
    last_fix: Option<(u64, UnitQuaternion<f64>)>,
    pending: VecDeque<Pair>,
    /// Per candidate: the sum of the squared mismatches.
    squares: Box<[f64; CANDIDATES]>,
    /// Per candidate: the sum of each pair's length times its mismatch (rotation vector).
    moments: Box<[Vector3<f64>; CANDIDATES]>,
    /// The sum of the pairs' squared lengths, s².
    lengths: f64,
    /// The candidates still summed, first and last.
    window: (usize, usize),
    pairs: u32,
    estimate: Option<(f64, f64)>,
}

impl DelayTracker {
    pub(super) fn new() -> Self {
        Self {
            ring: History::new(),
            gyro: UnitQuaternion::identity(),
            last_fix: None,
            pending: VecDeque::new(),
            squares: Box::new([0.0; CANDIDATES]),
            moments: Box::new([Vector3::zeros(); CANDIDATES]),
            lengths: 0.0,
            window: (0, CANDIDATES - 1),
            pairs: 0,
            estimate: None,
        }
    }

    /// A gyro gap or saturation: the rotation across it is not known.
    pub(super) fn break_gyro(&mut self) {
        self.ring.clear();
        self.pending.clear();
        self.last_fix = None;
    }

    /// One bias-corrected gyro sample; pairs the gyro has now passed are compared. `true`
    /// when the estimate changed.
    pub(super) fn push(&mut self, t_ns: u64, omega: &Vector3<f64>, dt_secs: f64) -> bool {
        self.gyro *= quat_exp(&(omega * dt_secs));
        self.ring.push((t_ns, self.gyro));
        let mut changed = false;
        while let Some(pair) = self.pending.front().copied() {
            if secs_between(t_ns, pair.t1_ns) < -MIN_DELAY_SECS {
                break;
            }
            self.pending.pop_front();
            changed |= self.compare(&pair);
        }
        changed
    }

    /// One valid fix's attitude, stamped `t_ns`.
    pub(super) fn fix(&mut self, t_ns: u64, attitude: UnitQuaternion<f64>) {
        if let Some((t0_ns, q0)) = self.last_fix
            && t_ns > t0_ns
            && secs_between(t_ns, t0_ns) <= MAX_PAIR_SECS
        {
            self.pending.push_back(Pair {
                t0_ns,
                t1_ns: t_ns,
                turn: q0.inverse() * attitude,
            });
        }
        self.last_fix = Some((t_ns, attitude));
    }

    /// The delay and its 1σ, s, once there are pairs enough.
    pub(super) fn estimate(&self) -> Option<(f64, f64)> {
        self.estimate
    }

    /// Whether the filter should move from the delay `current` it weighs fixes with to the
    /// estimate: once it is known to [`ESTIMATE_SIGMA_SECS`]; sooner when it says `current`
    /// is more than 3σ wrong and it is known to twice that, or the fixes are being gated
    /// (`rejecting`). An estimate from the first turn or two can be far out (one turn's
    /// entry and exit are a few pairs): until then the filter weighs each fix with the
    /// delay's uncertainty instead (`Ahrs::delay_covariance`).
    pub(super) fn better_than(&self, current: f64, rejecting: bool) -> Option<(f64, f64)> {
        let (delay, sigma) = self.estimate?;
        let wrong = (delay - current).abs() > 3.0 * sigma;
        (sigma <= ESTIMATE_SIGMA_SECS
            || (wrong && (rejecting || sigma <= 2.0 * ESTIMATE_SIGMA_SECS)))
            .then_some((delay, sigma))
    }

    /// Adds one pair's mismatch at every candidate, if the ring holds the gyro over all of
    /// them; `true` when the estimate changed.
    fn compare(&mut self, pair: &Pair) -> bool {
        let (Some((first_ns, _)), Some((last_ns, _))) = (self.ring.get(0), self.ring.back()) else {
            return false;
        };
        let (lo, hi) = self.window;
        // In integer ns: in f64 seconds the gyro sample exactly 100 ms after a fix could
        // fall short of it by a rounding, and the pair was lost.
        let shifted = |t_ns: u64, j: usize| i128::from(t_ns) - candidate_ns(j);
        if shifted(pair.t0_ns, hi) < i128::from(first_ns)
            || shifted(pair.t1_ns, lo) > i128::from(last_ns)
        {
            return false;
        }
        let inv_turn = pair.turn.inverse().into_inner();
        let length = secs_between(pair.t1_ns, pair.t0_ns);
        self.lengths += length * length;
        // The mismatch F⁻¹ a⁻¹ b, a and b the ring's rotations at the pair's ends moved back
        // by the candidate: each the normalised blend of the two samples about it, so
        // F⁻¹ a⁻¹ = F⁻¹ conj(a) is the same blend of the samples' F⁻¹ conj(qᵢ), taken once
        // per span of samples instead of per candidate, and both norms are divided out at
        // the end.
        let end0 = |q: &UnitQuaternion<f64>| inv_turn * q.conjugate().into_inner();
        let end1 = |q: &UnitQuaternion<f64>| q.into_inner();
        // From the largest candidate down, the shifted times only grow: two cursors walk
        // the ring instead of searching it for each candidate.
        let mut at0 = Span::new(&self.ring, shifted(pair.t0_ns, hi), &end0);
        let mut at1 = Span::new(&self.ring, shifted(pair.t1_ns, hi), &end1);
        for j in (lo..=hi).rev() {
            let u = at0.at(&self.ring, shifted(pair.t0_ns, j), &end0);
            let v = at1.at(&self.ring, shifted(pair.t1_ns, j), &end1);
            let miss = u * v;
            // 2 sin(θ/2)·axis: the rotation vector where the angle is small, without a
            // trigonometric call (|·|² = 4 sin²(θ/2), growing with θ everywhere).
            let scale = 2.0 * miss.w.signum() / (u.norm_squared() * v.norm_squared()).sqrt();
            let m = miss.imag() * scale;
            self.squares[j] += m.norm_squared();
            self.moments[j] += m * length;
        }
        self.pairs += 1;
        let before = self.estimate;
        self.estimate = self.pinned();
        if self.estimate.is_none()
            && self.window != (0, CANDIDATES - 1)
            && self.least_at_window_edge()
        {
            // The least has left the window: it was narrowed too soon. Start again over
            // the whole range (the sums outside the window are behind the rest).
            self.restart();
            return before.is_some();
        }
        if let Some((delay, sigma)) = self.estimate
            && sigma <= ESTIMATE_SIGMA_SECS
            && self.window == (0, CANDIDATES - 1)
        {
            let j = ((delay - MIN_DELAY_SECS) / STEP_SECS).round() as usize;
            self.window = (
                j.saturating_sub(WINDOW_HALF),
                (j + WINDOW_HALF).min(CANDIDATES - 1),
            );
        }
        self.estimate != before
    }

    /// The `j`-th candidate's least sum of squared mismatches over the pairs seen: the
    /// gyro's bias turns every pair by bias × length, and the bias that fits them best is
    /// taken out (`squares − |moments|²/lengths`). Comparable between the candidates of the
    /// window, which have all seen the same pairs.
    fn cost(&self, j: usize) -> f64 {
        if self.lengths > 0.0 {
            self.squares[j] - self.moments[j].norm_squared() / self.lengths
        } else {
            self.squares[j]
        }
    }

    /// The window's least sum: its candidate and the sum.
    fn least(&self) -> Option<(usize, f64)> {
        let (lo, hi) = self.window;
        (lo..=hi)
            .map(|j| (j, self.cost(j)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Whether the least sum of the window is at one of its ends.
    fn least_at_window_edge(&self) -> bool {
        let (lo, hi) = self.window;
        self.least().is_some_and(|(j, _)| j == lo || j == hi)
    }

    /// Forgets every sum: the whole range again, from no pairs.
    fn restart(&mut self) {
        self.squares.fill(0.0);
        self.moments.fill(Vector3::zeros());
        self.lengths = 0.0;
        self.window = (0, CANDIDATES - 1);
        self.pairs = 0;
        self.estimate = None;
    }

    /// The least sum's delay and 1σ, once there are pairs enough and a least inside the
    /// range.
    fn pinned(&self) -> Option<(f64, f64)> {
        if self.pairs < MIN_PAIRS {
            return None;
        }
        let (lo, hi) = self.window;
        let (j, _) = self.least()?;
        if j == lo || j == hi {
            // At the edge of the range (or of the window): the least may lie beyond it.
            return None;
        }
        // A parabola fitted over ±FIT_HALF candidates, not through the least's two
        // neighbours: between gyro samples the sums bend at every sample, and that local
        // curvature is no measure of what the pairs know of the delay.
        let (from, to) = (j.saturating_sub(FIT_HALF).max(lo), (j + FIT_HALF).min(hi));
        let (mut normal, mut rhs) = (Matrix3::zeros(), Vector3::zeros());
        for k in from..=to {
            let x = (k as f64 - j as f64) * STEP_SECS;
            let row = Vector3::new(1.0, x, x * x);
            normal += row * row.transpose();
            rhs += row * self.cost(k);
        }
        let coef = normal.lu().solve(&rhs)?;
        let curvature = coef[2];
        if curvature <= 0.0 || !curvature.is_finite() {
            return None;
        }
        let least = coef[0] - coef[1] * coef[1] / (4.0 * curvature);
        // The least itself refined by the parabola through its two neighbours.
        let (cm, c0, cp) = (self.cost(j - 1), self.cost(j), self.cost(j + 1));
        let local = (cm + cp - 2.0 * c0) / (2.0 * STEP_SECS * STEP_SECS);
        let offset = if local > 0.0 {
            ((cm - cp) / (4.0 * local * STEP_SECS)).clamp(-STEP_SECS, STEP_SECS)
        } else {
            0.0
        };
        // The residual per pair is the noise of one comparison; Δχ² = 1 is a rise of it.
        let per_pair = least.max(0.0) / f64::from(self.pairs);
        let sigma = (per_pair / curvature).sqrt();
        let delay = candidate(j) + offset;
        sigma.is_finite().then_some((delay, sigma))
    }
}

/// The `j`-th candidate delay, s.
fn candidate(j: usize) -> f64 {
    MIN_DELAY_SECS + j as f64 * STEP_SECS
}

/// A place in the ring for times that only grow, and the span of the two samples about it,
/// each taken through `end` (once per span): the rotation at a time is the blend of the
/// span's ends, not normalised (the caller divides the norm out).
struct Span {
    /// Entries at or before the latest time asked.
    idx: usize,
    /// The span's first sample time, ns.
    t_lo: u64,
    /// 1 / the span's length, per ns (0 for a span of one sample: before the ring's first
    /// or after its last).
    per_ns: f64,
    lo: Quaternion<f64>,
    /// The span's last sample less its first, through `end`.
    step: Quaternion<f64>,
}

impl Span {
    fn new(
        ring: &History<RING>,
        t_ns: i128,
        end: &impl Fn(&UnitQuaternion<f64>) -> Quaternion<f64>,
    ) -> Self {
        let mut span = Self {
            idx: ring.count_at_or_before(not_before_zero(t_ns)),
            t_lo: 0,
            per_ns: 0.0,
            lo: Quaternion::identity(),
            step: Quaternion::new(0.0, 0.0, 0.0, 0.0),
        };
        span.take(ring, end);
        span
    }

    /// The span about `idx`.
    fn take(
        &mut self,
        ring: &History<RING>,
        end: &impl Fn(&UnitQuaternion<f64>) -> Quaternion<f64>,
    ) {
        let zero = Quaternion::new(0.0, 0.0, 0.0, 0.0);
        (self.t_lo, self.per_ns, self.lo, self.step) = match (
            self.idx.checked_sub(1).and_then(|i| ring.get(i)),
            ring.get(self.idx),
        ) {
            (Some((t0, q0)), Some((t1, q1))) => {
                let lo = end(&q0);
                (t0, 1.0 / (t1 - t0).max(1) as f64, lo, end(&q1) - lo)
            }
            (Some((t, q)), None) | (None, Some((t, q))) => (t, 0.0, end(&q), zero),
            (None, None) => (0, 0.0, end(&UnitQuaternion::identity()), zero),
        };
    }

    /// The ring's rotation at `t_ns` (not before the last time asked) through `end`,
    /// interpolated between its samples and not normalised.
    fn at(
        &mut self,
        ring: &History<RING>,
        t_ns: i128,
        end: &impl Fn(&UnitQuaternion<f64>) -> Quaternion<f64>,
    ) -> Quaternion<f64> {
        let t_ns = not_before_zero(t_ns);
        let before = self.idx;
        while ring.get(self.idx).is_some_and(|(ti, _)| ti <= t_ns) {
            self.idx += 1;
        }
        if self.idx != before {
            self.take(ring, end);
        }
        let frac = (t_ns.saturating_sub(self.t_lo) as f64 * self.per_ns).clamp(0.0, 1.0);
        self.lo + self.step * frac
    }
}

/// The `j`-th candidate delay, ns.
fn candidate_ns(j: usize) -> i128 {
    // In integers: two of these a candidate, and a float's `round` is a library call.
    MIN_DELAY_NS + j as i128 * STEP_NS
}

/// A shifted time as a ring time: not before 0.
fn not_before_zero(t_ns: i128) -> u64 {
    u64::try_from(t_ns.max(0)).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::DelayTracker;
    use crate::attitude::quat_exp;
    use nalgebra::{UnitQuaternion, Vector3};

    /// A stamp and a gyro rate (`Ok`) or a fix's attitude (`Err`).
    type Event = (u64, Result<Vector3<f64>, UnitQuaternion<f64>>);

    /// A body swinging about three axes (its rate changing all the time), its gyro at
    /// 200 Hz, its fixes at 2 Hz with `noise_deg` 1σ of error, `delay_ms` later than the
    /// gyro (negative: the gyro the later): the tracker's estimate after `secs`.
    fn tracked(delay_ms: f64, noise_deg: f64, secs: f64) -> Option<(f64, f64)> {
        let rate = |t: f64| {
            Vector3::new(
                2.0 * (1.7 * t).sin(),
                (0.9 * t + 1.0).cos(),
                0.5 * (0.4 * t).sin(),
            )
        };
        let dt = 0.005;
        let mut seed = 7u64;
        let mut noise = || {
            // xorshift, uniform with 1σ `noise_deg`.
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
                * 2.0
                * 3f64.sqrt()
                * noise_deg.to_radians()
        };
        let gyro_late = (-delay_ms).max(0.0) * 1e-3;
        let fix_late = delay_ms.max(0.0) * 1e-3;
        let mut events: Vec<Event> = Vec::new();
        let mut q = UnitQuaternion::identity();
        for k in 1..=(secs / dt) as usize {
            let t = k as f64 * dt;
            let w = rate(t - dt / 2.0);
            q *= quat_exp(&(w * dt));
            events.push((((t + gyro_late) * 1e9).round() as u64, Ok(w)));
            if k % 100 == 0 {
                let err = quat_exp(&Vector3::new(noise(), noise(), noise()));
                events.push((((t + fix_late) * 1e9).round() as u64, Err(q * err)));
            }
        }
        events.sort_by_key(|e| (e.0, e.1.is_err()));
        let mut tracker = DelayTracker::new();
        for (t_ns, ev) in events {
            match ev {
                Ok(w) => {
                    tracker.push(t_ns, &w, dt);
                }
                Err(fix) => tracker.fix(t_ns, fix),
            }
        }
        tracker.estimate()
    }

    #[test]
    fn it_finds_the_delay_of_fixes_with_noise() {
        for delay_ms in [-30.0, 0.0, 60.0, 150.0] {
            let (d, sigma) = tracked(delay_ms, 0.15, 60.0).unwrap();
            eprintln!("{delay_ms} ms: {:.2} ± {:.2} ms", d * 1e3, sigma * 1e3);
            assert_eq!(tracked_better(delay_ms, 0.0), Some((d, sigma)));
            assert!(
                (d * 1e3 - delay_ms).abs() <= 3.0 * sigma * 1e3 + 1.0,
                "{delay_ms} ms: {d} ± {sigma}"
            );
            assert!(sigma <= super::ESTIMATE_SIGMA_SECS);
        }
    }

    /// `better_than(current)` after the 60 s swing.
    fn tracked_better(delay_ms: f64, current: f64) -> Option<(f64, f64)> {
        let (d, sigma) = tracked(delay_ms, 0.15, 60.0)?;
        let mut t = DelayTracker::new();
        t.estimate = Some((d, sigma));
        t.better_than(current, true)
    }

    #[test]
    fn a_window_whose_least_reaches_its_edge_starts_again_over_the_whole_range() {
        let mut t = DelayTracker::new();
        t.window = (100, 140);
        t.pairs = 50;
        // Falling towards the window's upper end: the least lies beyond it.
        for (j, c) in t.squares.iter_mut().enumerate() {
            *c = 1000.0 - j as f64;
        }
        assert!(t.least_at_window_edge());
        t.restart();
        assert_eq!(t.window, (0, super::CANDIDATES - 1));
        assert_eq!(t.pairs, 0);
        assert!((0..super::CANDIDATES).all(|j| t.cost(j) == 0.0));
    }

    /// Fixes every 0.5 s on the gyro's own 10 ms grid, far into a flight (where f64
    /// seconds round): every pair the gyro has passed is compared, none lost.
    #[test]
    fn no_pair_is_lost_to_rounding() {
        let mut t = DelayTracker::new();
        let start_ns = 1_000_000_000_000u64;
        let w = Vector3::new(0.1, -0.05, 0.2);
        let mut fixes = 0u32;
        for k in 0..30_000u64 {
            let t_ns = start_ns + k * 10_000_000;
            t.push(t_ns, &w, 0.01);
            if k % 50 == 0 {
                t.fix(t_ns, quat_exp(&(w * (k as f64 * 0.01))));
                fixes += 1;
            }
        }
        // The last pair waits for the gyro to pass its end by 100 ms.
        assert_eq!(t.pairs, fixes - 2);
    }

    #[test]
    fn the_candidates_in_ns_are_the_candidates_in_seconds() {
        for j in 0..super::CANDIDATES {
            assert_eq!(
                super::candidate_ns(j),
                (super::candidate(j) * 1e9).round() as i128,
                "{j}"
            );
        }
    }

    #[test]
    fn it_says_nothing_before_there_are_pairs_enough() {
        assert!(tracked(60.0, 0.15, 3.0).is_none());
    }

    #[test]
    fn a_rough_estimate_moves_the_delay_only_when_it_says_it_is_wrong() {
        let mut t = DelayTracker::new();
        // Known to 50 ms: only while fixes are gated, and only if 3σ wrong.
        t.estimate = Some((0.2, 0.05));
        assert_eq!(t.better_than(0.0, true), Some((0.2, 0.05)));
        assert_eq!(t.better_than(0.0, false), None);
        assert_eq!(t.better_than(0.1, true), None);
        // Known to 15 ms: also while every fix is fused, if 3σ wrong.
        t.estimate = Some((0.06, 0.015));
        assert_eq!(t.better_than(0.0, false), Some((0.06, 0.015)));
        assert_eq!(t.better_than(0.04, false), None);
        // Known to 10 ms: taken.
        t.estimate = Some((0.06, 0.008));
        assert_eq!(t.better_than(0.059, false), Some((0.06, 0.008)));
    }
}
