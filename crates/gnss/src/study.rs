//! The accuracy study of the paper's Fig. 5: pitch, roll and yaw 1σ against baseline length
//! for the known- and unknown-line-bias algorithms, 5 mm of phase noise, 6 satellites.

use super::constellation::{Constellation, Observer};
use super::solve::{LineBias, solve_with_integers};
use super::{Array, solve};
use glass_core::Euler;

/// One row of the study: the rms over a day of geometries of each 1σ, degrees.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Row {
    /// Baseline length, m (both baselines, perpendicular).
    pub length_m: f64,
    /// Known line bias: `[yaw, pitch, roll]` 1σ, °.
    pub known_deg: [f64; 3],
    /// Unknown line bias: `[yaw, pitch, roll]` 1σ, °.
    pub unknown_deg: [f64; 3],
}

/// The baseline lengths of the study, m.
pub const LENGTHS_M: [f64; 11] = [0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0];

/// The study: over a day (every 10 minutes), the six highest satellites above `mask_deg`,
/// the array level heading north; `sigma_m` the single-difference phase noise.
#[must_use]
pub fn study(sigma_m: f64, mask_deg: f64) -> Vec<Row> {
    let sky = Constellation::walker_24_6_1();
    let here = Observer::stanford();
    let level = Euler::from_degrees(0.0, 0.0, 0.0).to_quaternion();
    let mut rows = Vec::new();
    for &length in &LENGTHS_M {
        let array = Array::square(length);
        let mut sums = [[0.0; 3]; 2];
        let mut n = 0;
        for k in 0..144 {
            let mut los = sky.visible(&here, f64::from(k) * 600.0, mask_deg.to_radians());
            if los.len() < 6 {
                continue;
            }
            los.sort_by(|a, b| a.1.z.total_cmp(&b.1.z));
            los.truncate(6);
            let sights =
                solve::phases(&array, &level, &los, [0.0; 2], || 0.0, |_, _| 0.0, |_, _| 0);
            let ints = vec![[0, 0]; sights.len()];
            let mut ok = true;
            for (a, bias) in [LineBias::Known([0.0; 2]), LineBias::Unknown]
                .into_iter()
                .enumerate()
            {
                match solve_with_integers(&array, &sights, &ints, bias, sigma_m, &level) {
                    Ok(sol) => {
                        let s = sol.sigma_euler();
                        for i in 0..3 {
                            sums[a][i] += s[i].to_degrees().powi(2);
                        }
                    }
                    Err(_) => ok = false,
                }
            }
            if ok {
                n += 1;
            }
        }
        // No epoch with six satellites above the mask: zeros, which the caller refuses.
        let rms = |a: usize| [0, 1, 2].map(|i| (sums[a][i] / f64::from(n.max(1))).sqrt());
        rows.push(Row {
            length_m: length,
            known_deg: rms(0),
            unknown_deg: rms(1),
        });
    }
    rows
}

/// How the unknown-bias algorithm's pitch/roll 1σ (the worse of the two) compares with the
/// known-bias one's, geometry by geometry: the ratio is also the ratio of the baseline
/// lengths they need for one accuracy (both 1σ scale as 1/L and with the noise).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RatioSpread {
    /// Geometries (every minute of a day with six satellites above the mask).
    pub geometries: usize,
    /// Median ratio.
    pub median: f64,
    /// The ratio the worst 10 % of geometries exceed.
    pub p90: f64,
    /// The worst geometry's.
    pub max: f64,
}

/// [`RatioSpread`] over a day at `mask_deg`, the six highest satellites, the array level.
#[must_use]
pub fn ratio_spread(mask_deg: f64) -> RatioSpread {
    let sky = Constellation::walker_24_6_1();
    let here = Observer::stanford();
    let level = Euler::from_degrees(0.0, 0.0, 0.0).to_quaternion();
    let array = Array::square(1.0);
    let mut ratios = Vec::new();
    for k in 0..1440 {
        let mut los = sky.visible(&here, f64::from(k) * 60.0, mask_deg.to_radians());
        if los.len() < 6 {
            continue;
        }
        los.sort_by(|a, b| a.1.z.total_cmp(&b.1.z));
        los.truncate(6);
        let sights = solve::phases(&array, &level, &los, [0.0; 2], || 0.0, |_, _| 0.0, |_, _| 0);
        let ints = vec![[0, 0]; sights.len()];
        let tilt = |bias| {
            solve_with_integers(&array, &sights, &ints, bias, 0.005, &level)
                .ok()
                .map(|s| {
                    let e = s.sigma_euler();
                    e[1].max(e[2])
                })
        };
        if let (Some(k), Some(u)) = (tilt(LineBias::Known([0.0; 2])), tilt(LineBias::Unknown)) {
            ratios.push(u / k);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let q = |p: f64| {
        ratios
            .get(((ratios.len().max(1) - 1) as f64 * p).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    RatioSpread {
        geometries: ratios.len(),
        median: q(0.5),
        p90: q(0.9),
        max: q(1.0),
    }
}

/// The baseline length each algorithm needs for `target_deg` in pitch and roll (the worse
/// of the two), by the 1/L law between the study's lengths.
#[must_use]
pub fn length_for(rows: &[Row], target_deg: f64) -> [f64; 2] {
    [0, 1].map(|a| {
        // σ·L is constant (σ ∝ 1/L): average it over the rows.
        let k: f64 = rows
            .iter()
            .map(|r| {
                let s = if a == 0 { r.known_deg } else { r.unknown_deg };
                s[1].max(s[2]) * r.length_m
            })
            .sum::<f64>()
            / rows.len().max(1) as f64;
        k / target_deg
    })
}
