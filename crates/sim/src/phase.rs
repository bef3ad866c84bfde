//! The carrier-phase error model of one antenna installation (the paper's section III): white
//! noise, a deterministic antenna phase pattern per baseline as a function of the line of
//! sight in body axes (Fig. 9), and a slowly varying line bias (cable temperature, Fig. 10).
//!
//! The pattern and the line bias belong to the installation (the antennas and cables), not
//! to one run: every recording made with the same `installation` seed sees the same pattern
//! and the same daily line-bias cycle, so that a calibration from some recordings applies to
//! the others. The split of the paper's ~5 mm phase error into its parts is in docs/gnss.md.

use super::rng::Rng;
use glass_gnss::constellation::{Constellation, Observer};
use glass_gnss::{Array, L1_WAVELENGTH_M, Sight, solve};
use nalgebra::{UnitQuaternion, Vector3};
use std::collections::BTreeMap;
use std::f64::consts::TAU;

/// Plane waves per baseline pattern.
const WAVES: usize = 24;

/// The sizes of the error terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseBudget {
    /// White single-difference noise 1σ, m.
    pub white_m: f64,
    /// RMS of the antenna phase pattern over the sphere, m (its peak is about 2.5 times
    /// that).
    pub pattern_rms_m: f64,
    /// Amplitude of the daily line-bias cycle, m.
    pub daily_m: f64,
    /// Amplitude of its 12-hour harmonic, m.
    pub half_day_m: f64,
}

impl PhaseBudget {
    /// The split that adds up to the paper's figures: ~4.7 mm in all, ~2.5 mm once the
    /// pattern is removed and ~2 mm once the line bias is too (Fig. 10).
    #[must_use]
    pub fn paper() -> Self {
        Self {
            white_m: 0.002,
            pattern_rms_m: 0.004,
            daily_m: 0.002,
            half_day_m: 0.0007,
        }
    }

    /// White noise only (the ambiguity-resolution checks).
    #[must_use]
    pub fn white(white_m: f64) -> Self {
        Self {
            white_m,
            pattern_rms_m: 0.0,
            daily_m: 0.0,
            half_day_m: 0.0,
        }
    }

    /// RMS of all the terms together, m: what a solver without calibration must assume.
    #[must_use]
    pub fn total_rms_m(&self) -> f64 {
        (self.white_m.powi(2)
            + self.pattern_rms_m.powi(2)
            + f64::midpoint(self.daily_m.powi(2), self.half_day_m.powi(2)))
        .sqrt()
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Wave {
    dir: Vector3<f64>,
    /// rad per unit of `dir · u` (the wave's length on the sphere is 2π/k rad).
    k: f64,
    phase: f64,
    amplitude_m: f64,
}

/// One installation's phase errors.
#[derive(Clone, Debug, PartialEq)]
pub struct Installation {
    budget: PhaseBudget,
    waves: [Vec<Wave>; 2],
    /// Constant line bias per baseline, m (cable lengths), within ±λ/2.
    line_bias_m: [f64; 2],
    daily_phase: [f64; 2],
    half_day_phase: [f64; 2],
}

impl Installation {
    /// The installation drawn from `seed` with the error sizes of `budget`.
    #[must_use]
    pub fn new(seed: u64, budget: PhaseBudget) -> Self {
        let mut rng = Rng::new(seed ^ 0x5eed_a17e_0a11_c0de);
        let mut waves = [Vec::new(), Vec::new()];
        for w in &mut waves {
            // Equal amplitudes: the rms of a sum of WAVES cosines is a·√(WAVES/2).
            let a = budget.pattern_rms_m / (WAVES as f64 / 2.0).sqrt();
            for _ in 0..WAVES {
                let dir = loop {
                    let v = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian());
                    if v.norm() > 1e-3 {
                        break v.normalize();
                    }
                };
                // Wavelengths of 18° to 60° on the sky: steep, but a 2° grid follows them.
                let k = 6.0 + 14.0 * rng.uniform();
                w.push(Wave {
                    dir,
                    k,
                    phase: TAU * rng.uniform(),
                    amplitude_m: a,
                });
            }
        }
        let line_bias_m = [
            (rng.uniform() - 0.5) * L1_WAVELENGTH_M,
            (rng.uniform() - 0.5) * L1_WAVELENGTH_M,
        ];
        let daily_phase = [TAU * rng.uniform(), TAU * rng.uniform()];
        let half_day_phase = [TAU * rng.uniform(), TAU * rng.uniform()];
        Self {
            budget,
            waves,
            line_bias_m,
            daily_phase,
            half_day_phase,
        }
    }

    /// The error sizes.
    #[must_use]
    pub fn budget(&self) -> PhaseBudget {
        self.budget
    }

    /// The phase pattern error of `baseline` for a satellite seen along `los_body` (unit,
    /// body axes), m.
    #[must_use]
    pub fn pattern_m(&self, baseline: usize, los_body: &Vector3<f64>) -> f64 {
        self.waves[baseline]
            .iter()
            .map(|w| w.amplitude_m * (w.k * w.dir.dot(los_body) + w.phase).cos())
            .sum()
    }

    /// The constant part of the line biases, m.
    #[must_use]
    pub fn constant_line_bias_m(&self) -> [f64; 2] {
        self.line_bias_m
    }

    /// The line biases at `t_secs` of GPS time (the daily cycle follows the time of day), m.
    #[must_use]
    pub fn line_bias_m(&self, t_secs: f64) -> [f64; 2] {
        let day = TAU * t_secs / 86_400.0;
        [0, 1].map(|i| {
            self.line_bias_m[i]
                + self.budget.daily_m * (day + self.daily_phase[i]).sin()
                + self.budget.half_day_m * (2.0 * day + self.half_day_phase[i]).sin()
        })
    }
}

/// The single differences an installation's array sees: the Walker sky over Stanford
/// above an elevation mask, the installation's pattern, line bias and white noise, and an
/// arbitrary integer per satellite pass (drawn when the satellite rises).
#[derive(Clone, Debug)]
pub struct PhaseSky {
    installation: Installation,
    array: Array,
    constellation: Constellation,
    observer: Observer,
    mask_rad: f64,
    integers: BTreeMap<(u8, usize), i64>,
    rng: Rng,
}

impl PhaseSky {
    /// The paper's array with `installation`, satellites above `mask_deg`; `rng` draws the
    /// integers and the noise.
    #[must_use]
    pub fn new(installation: Installation, mask_deg: f64, rng: Rng) -> Self {
        Self {
            installation,
            array: Array::paper(),
            constellation: Constellation::walker_24_6_1(),
            observer: Observer::stanford(),
            mask_rad: mask_deg.to_radians(),
            integers: BTreeMap::new(),
            rng,
        }
    }

    /// The installation.
    #[must_use]
    pub fn installation(&self) -> &Installation {
        &self.installation
    }

    /// The array.
    #[must_use]
    pub fn array(&self) -> Array {
        self.array
    }

    /// The epoch at GPS time `t_secs` for the array at `attitude` (`nav_from_body`): the
    /// sights and their true integers.
    pub fn epoch(
        &mut self,
        t_secs: f64,
        attitude: &UnitQuaternion<f64>,
    ) -> (Vec<Sight>, Vec<[i64; 2]>) {
        let los = self
            .constellation
            .visible(&self.observer, t_secs, self.mask_rad);
        // A satellite that set loses its integers (a new pass is a new lock).
        self.integers
            .retain(|(id, _), _| los.iter().any(|(s, _)| s == id));
        for (id, _) in &los {
            for i in 0..2 {
                let rng = &mut self.rng;
                self.integers
                    .entry((*id, i))
                    .or_insert_with(|| (rng.uniform() * 40.0) as i64 - 20);
            }
        }
        let (inst, ints, rng) = (&self.installation, &self.integers, &mut self.rng);
        let white = inst.budget.white_m;
        let sights = solve::phases(
            &self.array,
            attitude,
            &los,
            inst.line_bias_m(t_secs),
            || white * rng.gaussian(),
            |i, body| inst.pattern_m(i, body),
            |id, i| ints.get(&(id, i)).copied().unwrap_or(0),
        );
        let truth = los
            .iter()
            .map(|(id, _)| [0, 1].map(|i| ints.get(&(*id, i)).copied().unwrap_or(0)))
            .collect();
        (sights, truth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pattern_has_the_budgeted_size_and_is_the_same_for_a_seed() {
        let inst = Installation::new(1, PhaseBudget::paper());
        let again = Installation::new(1, PhaseBudget::paper());
        let mut rng = Rng::new(9);
        let (mut ss, mut peak) = (0.0, 0.0f64);
        let n = 20_000;
        for _ in 0..n {
            let u = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
            let p = inst.pattern_m(0, &u);
            assert!(p.to_bits() == again.pattern_m(0, &u).to_bits());
            ss += p * p;
            peak = peak.max(p.abs());
        }
        let rms = (ss / f64::from(n)).sqrt();
        // The rms of a finite sum of waves over the sphere varies around the budget.
        assert!((0.0025..0.0055).contains(&rms), "{rms}");
        assert!((0.007..0.016).contains(&peak), "{peak}");
        assert!(inst.line_bias_m(0.0)[0].abs() < L1_WAVELENGTH_M);
    }
}
