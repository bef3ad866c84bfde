//! The gyro's white noise measured from its own samples ([`crate::Config::adaptive_noise`]),
//! comparable with the profile's angle random walk. Where the fixes cannot tell (a 0.1°
//! GPS hardly sees a gyro five times quieter than its profile), the gyro can.
//!
//! The samples are averaged over `τ` = 50 ms (a real gyro's output is low-passed: PX4's
//! reads 0.015 of the `mems` profile's white noise from consecutive samples at 4 ms, and
//! 0.065 from 50 ms on, where its filter no longer shapes it). The second difference of
//! three consecutive means, `ω̄₂ − 2ω̄₁ + ω̄₀`, is the Hadamard variance at `τ`: it takes out
//! the bias and any rate that changes steadily, and leaves `N²/τ` of white noise of
//! density `N`. The air's gusts move the rate as a random walk does over a fraction of a
//! second, adding `q·τ/6`; the same at `2τ` (pairs of means) gives `τ·H(τ) = N² + q·τ²/6`
//! twice, and so `N²` without the gusts. A block of a second is used when the gusts are
//! at most half its noise (`2τH(2τ) ≤ 2·τH(τ)`; a turn's entry, a drone's control, and
//! gusts that outweigh a quiet gyro fail it), and the measurement is the median of the
//! latest blocks used: a gyro measured on the ground keeps that measure through a gusty
//! flight. Vibration averages out over `τ`: it turns the attitude back and forth, not as
//! a random walk.

use nalgebra::Vector3;

/// The interval the samples are averaged over, s.
const TAU_SECS: f64 = 0.05;
/// A block closes after this many seconds of means.
const BLOCK_SECS: f64 = 1.0;
/// Blocks the median is taken over (the latest used).
const BLOCKS: usize = 63;
/// Blocks before the measurement is used.
const MIN_BLOCKS: usize = 10;

/// See the module's text.
#[derive(Clone, Copy, Debug)]
pub(super) struct WhiteNoise {
    /// The open mean: the rates summed, the samples and seconds in it.
    sum: Vector3<f64>,
    count: u32,
    secs: f64,
    /// The latest means, newest first; `held` of them valid.
    recent: [Vector3<f64>; 5],
    held: usize,
    /// The open block: the squared second differences at `τ` and at `2τ` summed over
    /// the three axes, (rad/s)², the means' intervals summed, s, and the differences.
    squares: [f64; 2],
    block_secs: f64,
    differences: u32,
    /// The blocks used, their densities squared, (rad/√s)², a ring; `filled` of them.
    blocks: [f64; BLOCKS],
    next: usize,
    filled: usize,
}

impl Default for WhiteNoise {
    fn default() -> Self {
        Self {
            sum: Vector3::zeros(),
            count: 0,
            secs: 0.0,
            recent: [Vector3::zeros(); 5],
            held: 0,
            squares: [0.0; 2],
            block_secs: 0.0,
            differences: 0,
            blocks: [0.0; BLOCKS],
            next: 0,
            filled: 0,
        }
    }
}

impl WhiteNoise {
    /// One raw gyro sample, `dt_secs` after the previous one.
    pub(super) fn push(&mut self, rate: &Vector3<f64>, dt_secs: f64) {
        self.sum += rate;
        self.count += 1;
        self.secs += dt_secs;
        if self.secs < TAU_SECS {
            return;
        }
        let mean = self.sum / f64::from(self.count);
        let tau = self.secs;
        self.sum = Vector3::zeros();
        self.count = 0;
        self.secs = 0.0;
        if self.held == 5 {
            let [a, b, c, d, e] = &self.recent;
            // At τ: ω̄₀ − 2ω̄₁ + ω̄₂. At 2τ, of the pairs' means: the same over
            // (ω̄₀ + ω̄₁)/2, (ω̄₂ + ω̄₃)/2 and (ω̄₄ + ω̄₅)/2.
            let d1 = mean - a * 2.0 + b;
            let d2 = (mean + a - (b + c) * 2.0 + d + e) * 0.5;
            self.squares[0] += d1.norm_squared();
            self.squares[1] += d2.norm_squared();
            self.block_secs += tau;
            self.differences += 1;
            if self.block_secs >= BLOCK_SECS {
                self.close_block();
            }
        }
        self.recent.rotate_right(1);
        self.recent[0] = mean;
        self.held = (self.held + 1).min(5);
    }

    fn close_block(&mut self) {
        let n = f64::from(self.differences);
        let tau = self.block_secs / n;
        // Per axis and difference the Hadamard variance is E[d²]/6, three axes summed
        // here: τ·H(τ) and 2τ·H(2τ), then N² = (4·τH(τ) − 2τH(2τ))/3.
        let g1 = self.squares[0] / (18.0 * n) * tau;
        let g2 = self.squares[1] / (18.0 * n) * 2.0 * tau;
        // White noise gives g2 = g1, a random-walk rate g2 = g1 + 3·(its part): at most
        // twice is gusts at most half the noise.
        let density2 = (4.0 * g1 - g2) / 3.0;
        if g2 <= 2.0 * g1 && density2.is_finite() {
            self.blocks[self.next] = density2;
            self.next = (self.next + 1) % BLOCKS;
            self.filled = (self.filled + 1).min(BLOCKS);
        }
        self.squares = [0.0; 2];
        self.block_secs = 0.0;
        self.differences = 0;
    }

    /// A gap or a saturated sample: the next mean and differences start afresh.
    pub(super) fn break_gyro(&mut self) {
        self.sum = Vector3::zeros();
        self.count = 0;
        self.secs = 0.0;
        self.held = 0;
    }

    /// The measured white noise's density squared, (rad/√s)² per axis, once enough
    /// blocks have been used: the median of the latest.
    pub(super) fn density_squared(&self) -> Option<f64> {
        if self.filled < MIN_BLOCKS {
            return None;
        }
        let mut v = self.blocks;
        let v = &mut v[..self.filled];
        let mid = v.len() / 2;
        Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::WhiteNoise;
    use nalgebra::Vector3;

    /// Gaussian draws, unit variance (a sum of 12 uniforms less 6), from a seed.
    pub(in crate::filter) fn gaussian(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            let mut s = 0.0;
            for _ in 0..12 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                s += (state >> 11) as f64 / (1u64 << 53) as f64;
            }
            s - 6.0
        }
    }

    /// Three draws of `gauss`, one per axis, times `sigma`.
    fn draws(gauss: &mut impl FnMut() -> f64, sigma: f64) -> Vector3<f64> {
        Vector3::new(gauss(), gauss(), gauss()) * sigma
    }

    /// A gyro turning ever faster (a rate ramp), with a bias and white noise of a known
    /// density: the density comes back, the ramp and the bias do not count.
    #[test]
    fn it_measures_the_white_noise_and_not_the_motion() {
        let density = 0.003; // rad/√s
        let dt: f64 = 0.01;
        let sigma = density / dt.sqrt();
        let mut gauss = gaussian(11);
        let mut w = WhiteNoise::default();
        for k in 0..20_000u32 {
            let t = f64::from(k) * dt;
            let truth = Vector3::new(0.2 * t, -0.1 * t, 0.05) + Vector3::new(0.01, 0.02, -0.03);
            w.push(&(truth + draws(&mut gauss, sigma)), dt);
            if k == 500 {
                assert!(w.density_squared().is_none());
            }
        }
        let got = w.density_squared().unwrap().sqrt();
        assert!(
            (got / density - 1.0).abs() < 0.03,
            "{got} against {density}"
        );
    }

    /// The simulator's gusts (0.5°/s, 0.5 s correlation, moving on a 1 ms grid and read as
    /// the mean over each sample, as its gyro and an integrating one do) and a roll into
    /// and out of a turn every 30 s: the true rate at sample `k` of `dt`.
    struct Flight {
        gust: Vector3<f64>,
        gauss: Box<dyn FnMut() -> f64>,
    }

    impl Flight {
        /// Still air to start with, its gusts drawn from `seed`.
        fn new(seed: u64) -> Self {
            Self {
                gust: Vector3::zeros(),
                gauss: Box::new(gaussian(seed)),
            }
        }

        fn rate(&mut self, k: u32, dt: f64) -> Vector3<f64> {
            let steps = (dt / 0.001).round().max(1.0) as u32;
            let h = dt / f64::from(steps);
            let a = (-h / 0.5).exp();
            let drive = 0.5_f64.to_radians() * (1.0 - a * a).sqrt();
            let mut mean = Vector3::zeros();
            for _ in 0..steps {
                self.gust = self.gust * a + draws(&mut self.gauss, drive);
                mean += self.gust / f64::from(steps);
            }
            // A roll rate of 10°/s for 2 s, rising and falling as a cosine over 0.5 s.
            let phase = (f64::from(k) * dt) % 30.0;
            let edge = |x: f64| 0.5 - 0.5 * (std::f64::consts::PI * x.clamp(0.0, 0.5) / 0.5).cos();
            let roll = 10_f64.to_radians() * (edge(phase) - edge(phase - 2.0));
            Vector3::new(roll, 0.01, -0.02) + mean
        }
    }

    /// The plain second difference of consecutive samples over `rates`, as a density
    /// squared.
    fn plain(rates: &[Vector3<f64>], dt: f64) -> f64 {
        let d: f64 = rates
            .windows(3)
            .map(|w| (w[2] - w[1] * 2.0 + w[0]).norm_squared())
            .sum();
        d / (18.0 * (rates.len() - 2) as f64) * dt
    }

    /// A quiet gyro (a fifth of the `mems` profile's noise) still on the ground for 30 s,
    /// then ten minutes in the gusts and turns, which outweigh its noise: it keeps its
    /// ground measure.
    #[test]
    fn a_quiet_gyro_keeps_its_ground_measure_through_gusts_and_turns() {
        let density = 0.2 * 0.014_f64.to_radians(); // rad/√s
        let dt: f64 = 0.01;
        let sigma = density / dt.sqrt();
        let mut noise = gaussian(5);
        let mut flight = Flight::new(6);
        let mut w = WhiteNoise::default();
        let mut airborne = Vec::new();
        for k in 0..63_000u32 {
            let truth = if k < 3000 {
                Vector3::new(0.001, 0.002, -0.003)
            } else {
                flight.rate(k, dt)
            };
            let rate = truth + draws(&mut noise, sigma);
            if k >= 3000 {
                airborne.push(rate);
            }
            w.push(&rate, dt);
        }
        let got = w.density_squared().unwrap().sqrt();
        let plain = plain(&airborne, dt).sqrt();
        assert!(
            plain > 1.5 * density,
            "the gusts matter: {plain} against {density}"
        );
        assert!(
            (got / density - 1.0).abs() < 0.1,
            "{got} against {density} (the second difference alone: {plain})"
        );
    }

    /// A gyro five times the `mems` profile's noise, in the gusts and turns from the start:
    /// measured there.
    #[test]
    fn a_noisy_gyro_is_measured_in_the_gusts() {
        let density = 5.0 * 0.014_f64.to_radians();
        let dt: f64 = 0.01;
        let sigma = density / dt.sqrt();
        let mut noise = gaussian(7);
        let mut flight = Flight::new(8);
        let mut w = WhiteNoise::default();
        for k in 0..30_000u32 {
            let rate = flight.rate(k, dt) + draws(&mut noise, sigma);
            w.push(&rate, dt);
        }
        let got = w.density_squared().unwrap().sqrt();
        assert!((got / density - 1.0).abs() < 0.1, "{got} against {density}");
    }

    /// A 1 kHz gyro whose white noise passes a one-pole low-pass of 2 ms (an 80 Hz
    /// corner, as a MEMS part's output filter): its density below the corner is what
    /// turns the attitude, and what is measured; consecutive samples read it far lower.
    #[test]
    fn a_low_passed_gyro_is_measured_below_its_corner() {
        let density = 0.014_f64.to_radians();
        let dt: f64 = 0.001;
        let sigma = density / dt.sqrt();
        let a = (-dt / 0.002).exp();
        let mut noise = gaussian(9);
        let mut filtered = Vector3::zeros();
        let mut w = WhiteNoise::default();
        let mut rates = Vec::new();
        for _ in 0..120_000u32 {
            let white = draws(&mut noise, sigma);
            filtered = filtered * a + white * (1.0 - a);
            rates.push(filtered);
            w.push(&filtered, dt);
        }
        let got = w.density_squared().unwrap().sqrt();
        let plain = plain(&rates, dt).sqrt();
        assert!(
            plain < 0.5 * density,
            "the filter matters: {plain} against {density}"
        );
        assert!(
            (got / density - 1.0).abs() < 0.1,
            "{got} against {density} (consecutive samples: {plain})"
        );
    }
}
