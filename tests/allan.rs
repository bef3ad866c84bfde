//! Allan-variance analysis against independent references: NIST SP 1065's test set (unit
//! test in src/allan), and simulated gyros whose noise terms are known.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_ahrs::allan::{analyse, octave_grid};
use glass_ahrs::sim::rng::Rng;

/// Rates (°/s) every `tau0` of a gyro with white rate noise `n` (°/√s) and a bias random
/// walk driven by `k` (°/s/√s).
fn gyro(n: f64, k: f64, tau0: f64, count: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let mut bias = 0.0;
    (0..count)
        .map(|_| {
            bias += k * tau0.sqrt() * rng.gaussian();
            bias + n / tau0.sqrt() * rng.gaussian()
        })
        .collect()
}

#[test]
fn known_white_noise_and_rate_random_walk_come_back_within_their_stated_uncertainty() {
    // The simulator's Horizon gyro: N = 0.05 °/√s, K = √3·N/300 °/s/√s; 100 Hz for 10 hours
    // (the rate random walk shows only at the longest τ).
    let (n, k, tau0) = (0.05, 3f64.sqrt() * 0.05 / 300.0, 0.01);
    let (mut n_inside, mut k_inside) = (0, 0);
    let runs = 8;
    for seed in 1..=runs {
        let rates = gyro(n, k, tau0, 3_600_000, seed);
        let (_, f) = analyse(&rates, tau0, &octave_grid(rates.len()));
        eprintln!(
            "seed {seed}: N {:.5} ± {:.5}, K {:.6} ± {:.6} (truth {n}, {k:.6})",
            f.arw.value, f.arw.pm95, f.rrw.value, f.rrw.pm95
        );
        n_inside += usize::from((f.arw.value - n).abs() <= f.arw.pm95);
        k_inside += usize::from((f.rrw.value - k).abs() <= f.rrw.pm95);
        // The stated uncertainties are informative: well under a percent for N, under half
        // for K.
        assert!(f.arw.pm95 < 0.01 * n && f.rrw.pm95 < 0.5 * k, "{f:?}");
        assert_eq!(f.bias_model, "random walk", "seed {seed}");
        // The fitted curve passes through N at τ = 1 s, as read off the paper's Fig. 1.
        let at1 = glass_ahrs::allan::model_adev(&f, 1.0);
        assert!((at1 - n).abs() < 0.01 * n, "{at1} vs {n}");
    }
    // The intervals are 95 %: over 8 runs the truth is inside at least 6 times (a false
    // failure has a probability of 0.6 %). Measured: N 8 of 8, K 7 of 8.
    assert!(
        n_inside >= 6 && k_inside >= 6,
        "N inside {n_inside}/{runs}, K inside {k_inside}/{runs}"
    );
}

#[test]
fn white_noise_alone_is_a_random_constant_bias() {
    let (n, tau0) = (0.002, 0.01);
    let rates = gyro(n, 0.0, tau0, 720_000, 9);
    let (_, f) = analyse(&rates, tau0, &octave_grid(rates.len()));
    assert!((f.arw.value - n).abs() <= f.arw.pm95, "{f:?}");
    assert_eq!(f.bias_model, "random constant", "{f:?}");
}
