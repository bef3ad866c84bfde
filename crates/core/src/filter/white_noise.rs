//! The gyro's white noise measured from its own samples ([`crate::Config::adaptive_noise`]):
//! the second difference of three consecutive samples, `ω₂ − 2ω₁ + ω₀`, takes out the
//! bias and any rate that changes steadily, and leaves six times the white noise's
//! variance per axis (vibration above the filter's band counts as noise, as it is to the
//! filter). With the mean sample interval it is a noise density, comparable with the
//! profile's angle random walk. Where the fixes cannot tell (a 0.1° GPS hardly sees a
//! gyro five times quieter than its profile), the gyro can.

use nalgebra::Vector3;

/// Second differences before the measurement is used (10 s at 100 Hz).
const MIN_SAMPLES: u64 = 1000;

/// See the module's text.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct WhiteNoise {
    /// The latest raw rate and the one before it.
    newest: Option<Vector3<f64>>,
    older: Option<Vector3<f64>>,
    /// Sum of the squared second differences over the three axes, (rad/s)².
    squares: f64,
    /// Sum of the sample intervals, s.
    secs: f64,
    samples: u64,
}

impl WhiteNoise {
    /// One raw gyro sample, `dt_secs` after the previous one.
    pub(super) fn push(&mut self, rate: &Vector3<f64>, dt_secs: f64) {
        if let (Some(newest), Some(older)) = (self.newest, self.older) {
            let d = rate - newest * 2.0 + older;
            self.squares += d.norm_squared();
            self.secs += dt_secs;
            self.samples += 1;
        }
        self.older = self.newest;
        self.newest = Some(*rate);
    }

    /// A gap or a saturated sample: the next differences start afresh.
    pub(super) fn break_gyro(&mut self) {
        self.newest = None;
        self.older = None;
    }

    /// The measured white noise's density squared, (rad/√s)² per axis, once there are
    /// samples enough.
    pub(super) fn density_squared(&self) -> Option<f64> {
        (self.samples >= MIN_SAMPLES).then(|| {
            let n = self.samples as f64;
            // Per axis and sample: E|d|² = 3 axes × 6σ²; density² = σ²·dt.
            self.squares / (18.0 * n) * (self.secs / n)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::WhiteNoise;
    use nalgebra::Vector3;

    /// A gyro turning ever faster (a rate ramp), with a bias and white noise of a known
    /// density: the density comes back, the ramp and the bias do not count.
    #[test]
    fn it_measures_the_white_noise_and_not_the_motion() {
        let density = 0.003; // rad/√s
        let dt: f64 = 0.01;
        let sigma = density / dt.sqrt();
        let mut seed = 11u64;
        let mut gauss = || {
            // Sum of 12 uniforms less 6: unit variance, near enough to normal.
            let mut s = 0.0;
            for _ in 0..12 {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                s += (seed >> 11) as f64 / (1u64 << 53) as f64;
            }
            s - 6.0
        };
        let mut w = WhiteNoise::default();
        for k in 0..20_000u32 {
            let t = f64::from(k) * dt;
            let truth = Vector3::new(0.2 * t, -0.1 * t, 0.05) + Vector3::new(0.01, 0.02, -0.03);
            let noise = Vector3::new(gauss(), gauss(), gauss()) * sigma;
            w.push(&(truth + noise), dt);
            if k == 500 {
                assert!(w.density_squared().is_none());
            }
        }
        let got = w.density_squared().unwrap().sqrt();
        assert!(
            (got / density - 1.0).abs() < 0.02,
            "{got} against {density}"
        );
    }
}
