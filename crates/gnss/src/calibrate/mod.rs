//! Calibration of a carrier-phase installation (the paper's Figs. 6–10): the antenna phase
//! map of each baseline over azimuth and elevation in body axes, and the line bias with its
//! slow drift, from static recordings at known platform orientations.
//!
//! Steps: the integers of each satellite pass from the known attitude (a static platform:
//! the residual phase after the geometry is the line bias plus the pattern plus noise, all
//! far under half a cycle); then, alternately, the line bias of each epoch (the mean over the
//! satellites less the map, averaged over a centred window of hours, as the paper averages
//! over 4 h) and the map (a regularised least-squares fit on an azimuth/elevation grid, so
//! that the gaps between satellite tracks are bridged smoothly).

mod cg;
mod file;
mod map;

pub use file::{Calibration, CalibrationFileError, FORMAT, PhaseErrorReport};
pub use map::PhaseMap;

use crate::{Array, L1_WAVELENGTH_M, Sight};
use map::fit_map;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One static recording: its epochs with the platform's known attitude.
#[derive(Clone, Debug)]
pub struct StaticSession {
    /// `(time s, nav_from_body of the platform (surveyed), sights)` per epoch, in time order.
    pub epochs: Vec<(f64, UnitQuaternion<f64>, Vec<Sight>)>,
}

/// One single difference after the geometry and its integer.
#[derive(Clone, Copy, Debug)]
struct Sample {
    session: usize,
    epoch: usize,
    id: u8,
    body: Vector3<f64>,
    /// Residual per baseline, m: line bias + pattern + noise.
    d: [f64; 2],
}

/// Options of [`calibrate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrateOptions {
    /// Grid spacing, degrees.
    pub step_deg: f64,
    /// Line-bias averaging window, hours.
    pub window_hours: f64,
    /// Smoothness weight: each grid edge counts as this many samples of a zero gradient.
    pub smoothing: f64,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        Self {
            step_deg: 2.0,
            window_hours: 4.0,
            smoothing: 2.0,
        }
    }
}

/// Why a calibration cannot be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibrateError {
    /// Too little data.
    #[error("{0}")]
    TooLittle(String),
    /// Sessions of different arrays.
    #[error("the recordings are of different antenna arrays")]
    MixedArrays,
}

/// The residual single differences of `session`: integers per satellite pass from the
/// known attitude, the line bias's whole cycles kept continuous within the session.
fn samples(array: &Array, index: usize, session: &StaticSession, out: &mut Vec<Sample>) {
    let mut ints: BTreeMap<u8, [i64; 2]> = BTreeMap::new();
    let mut offset: Option<[f64; 2]> = None;
    for (e, (_, attitude, sights)) in session.epochs.iter().enumerate() {
        let rot = attitude.to_rotation_matrix();
        let nav_b = array.baselines.map(|b| rot * b);
        // Residual phase in cycles, with its integer still in.
        let resid: Vec<[f64; 2]> = sights
            .iter()
            .map(|s| [0, 1].map(|i| s.phase_cycles[i] - s.los.dot(&nav_b[i]) / L1_WAVELENGTH_M))
            .collect();
        if resid.is_empty() {
            continue;
        }
        // The line bias (cycles) the tracked satellites give; at the start, the circular
        // mean of the fractions.
        let c = offset.unwrap_or_else(|| {
            [0, 1].map(|i| {
                let (s, c) = resid.iter().fold((0.0, 0.0), |(s, c), r| {
                    let a = std::f64::consts::TAU * r[i];
                    (s + a.sin(), c + a.cos())
                });
                s.atan2(c) / std::f64::consts::TAU
            })
        });
        let mut sum = [0.0; 2];
        for (s, r) in sights.iter().zip(&resid) {
            let n = *ints
                .entry(s.id)
                .or_insert_with(|| [0, 1].map(|i| (r[i] - c[i]).round() as i64));
            let d = [0, 1].map(|i| (r[i] - n[i] as f64) * L1_WAVELENGTH_M);
            sum[0] += d[0] / L1_WAVELENGTH_M;
            sum[1] += d[1] / L1_WAVELENGTH_M;
            out.push(Sample {
                session: index,
                epoch: e,
                id: s.id,
                body: rot.transpose() * s.los,
                d,
            });
        }
        offset = Some(sum.map(|x| x / sights.len() as f64));
        ints.retain(|id, _| sights.iter().any(|s| s.id == *id));
    }
}

/// The centred moving average over `window_secs` of `(t, value)` points in time order.
fn centred_mean(points: &[(f64, [f64; 2])], window_secs: f64) -> Vec<[f64; 2]> {
    let mut prefix = vec![[0.0; 2]; points.len() + 1];
    for (k, (_, v)) in points.iter().enumerate() {
        prefix[k + 1] = [prefix[k][0] + v[0], prefix[k][1] + v[1]];
    }
    let (mut lo, mut hi) = (0, 0);
    points
        .iter()
        .map(|(t, _)| {
            while points[lo].0 < t - window_secs / 2.0 {
                lo += 1;
            }
            while hi < points.len() && points[hi].0 <= t + window_secs / 2.0 {
                hi += 1;
            }
            let n = (hi - lo) as f64;
            [0, 1].map(|i| (prefix[hi][i] - prefix[lo][i]) / n)
        })
        .collect()
}

/// Per-epoch line bias of `samples` less `map`: `(time, mean residual)` per session.
fn epoch_bias(
    sessions: &[StaticSession],
    samples: &[Sample],
    map: &PhaseMap,
) -> Vec<Vec<(f64, [f64; 2])>> {
    let mut sums: Vec<BTreeMap<usize, ([f64; 2], usize)>> = vec![BTreeMap::new(); sessions.len()];
    for s in samples {
        let e = sums[s.session].entry(s.epoch).or_insert(([0.0; 2], 0));
        for i in 0..2 {
            e.0[i] += s.d[i] - map.eval_m(i, &s.body);
        }
        e.1 += 1;
    }
    sums.iter()
        .enumerate()
        .map(|(k, m)| {
            m.iter()
                .map(|(e, (sum, n))| (sessions[k].epochs[*e].0, sum.map(|x| x / *n as f64)))
                .collect()
        })
        .collect()
}

/// Smoothed line bias per sample.
fn smoothed_bias(
    sessions: &[StaticSession],
    samples: &[Sample],
    map: &PhaseMap,
    window_secs: f64,
) -> Vec<[f64; 2]> {
    let per_epoch = epoch_bias(sessions, samples, map);
    let smooth: Vec<BTreeMap<usize, [f64; 2]>> = per_epoch
        .iter()
        .enumerate()
        .map(|(k, pts)| {
            let means = centred_mean(pts, window_secs);
            // Epoch indices in the same order as the points.
            let mut epochs: Vec<usize> = samples
                .iter()
                .filter(|s| s.session == k)
                .map(|s| s.epoch)
                .collect();
            epochs.dedup();
            epochs.into_iter().zip(means).collect()
        })
        .collect();
    samples
        .iter()
        .map(|s| smooth[s.session][&s.epoch])
        .collect()
}

/// How well the satellite tracks of the calibration data cover the sky of body directions:
/// the spacing between tracks, as twice the distance from a direction to the nearest track,
/// over the directions between the lowest and highest elevations reached (weighted by
/// solid angle).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Lowest elevation (body axes) any track reaches, degrees.
    pub min_elevation_deg: f64,
    /// Highest, degrees.
    pub max_elevation_deg: f64,
    /// Median spacing between tracks, degrees (the paper's are ≤ 4° apart).
    pub median_gap_deg: f64,
    /// The spacing 95 % of the sky is within, degrees.
    pub gap_95_deg: f64,
    /// The widest gap, degrees.
    pub widest_gap_deg: f64,
}

/// [`Coverage`] of `samples`, tracks on a 1° grid, probed every 2°.
fn coverage(samples: &[Sample]) -> Coverage {
    const N_AZ: usize = 360;
    const N_EL: usize = 91;
    let mut hit = vec![false; N_AZ * N_EL];
    let (mut lo, mut hi) = (90.0f64, -90.0f64);
    for s in samples {
        let az = s.body.y.atan2(s.body.x).to_degrees().rem_euclid(360.0);
        let el = (-s.body.z).clamp(-1.0, 1.0).asin().to_degrees();
        lo = lo.min(el);
        hi = hi.max(el);
        if el >= 0.0 {
            let (i, j) = (
                (az.round() as usize) % N_AZ,
                (el.round() as usize).min(N_EL - 1),
            );
            hit[j * N_AZ + i] = true;
        }
    }
    let unit = |az: f64, el: f64| {
        let (a, e) = (az.to_radians(), el.to_radians());
        Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), -e.sin())
    };
    let tracks: Vec<Vector3<f64>> = (0..N_AZ * N_EL)
        .filter(|k| hit[*k])
        .map(|k| unit((k % N_AZ) as f64, (k / N_AZ) as f64))
        .collect();
    // (distance to the nearest track, solid-angle weight) of each probe direction.
    let mut probes: Vec<(f64, f64)> = Vec::new();
    if !tracks.is_empty() {
        let (from, to) = (lo.max(0.0).ceil() as usize + 2, hi.floor() as usize);
        for j in (from..to.saturating_sub(1)).step_by(2) {
            for i in (0..N_AZ).step_by(2) {
                let u = unit(i as f64, j as f64);
                let nearest = tracks
                    .iter()
                    .map(|t| t.dot(&u))
                    .fold(-1.0f64, f64::max)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees();
                probes.push((nearest, (j as f64).to_radians().cos()));
            }
        }
    }
    probes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = probes.iter().map(|p| p.1).sum();
    let quantile = |q: f64| {
        let mut acc = 0.0;
        for (d, w) in &probes {
            acc += w;
            if acc >= q * total {
                return 2.0 * d;
            }
        }
        probes.last().map_or(f64::NAN, |p| 2.0 * p.0)
    };
    Coverage {
        min_elevation_deg: lo,
        max_elevation_deg: hi,
        median_gap_deg: quantile(0.5),
        gap_95_deg: quantile(0.95),
        widest_gap_deg: quantile(1.0),
    }
}

/// The white noise 1σ from consecutive epochs of each satellite, m.
fn white_sigma(samples: &[Sample]) -> f64 {
    let mut last: BTreeMap<(usize, u8), (usize, [f64; 2])> = BTreeMap::new();
    let (mut ss, mut n) = (0.0, 0usize);
    for s in samples {
        if let Some((e, d)) = last.insert((s.session, s.id), (s.epoch, s.d))
            && e + 1 == s.epoch
        {
            for (now, before) in s.d.iter().zip(&d) {
                ss += (now - before).powi(2);
                n += 1;
            }
        }
    }
    (ss / (2.0 * n.max(1) as f64)).sqrt()
}

fn rms(values: impl Iterator<Item = f64>) -> (f64, usize) {
    let (ss, n) = values.fold((0.0, 0usize), |(ss, n), v| (ss + v * v, n + 1));
    ((ss / n.max(1) as f64).sqrt(), n)
}

/// The phase error left after each step, for `map` and constant line bias `line_bias_m`
/// (the drift's average is taken from the data themselves).
fn report(
    sessions: &[StaticSession],
    samples: &[Sample],
    map: &PhaseMap,
    line_bias_m: [f64; 2],
    window_secs: f64,
) -> PhaseErrorReport {
    let smooth = smoothed_bias(sessions, samples, map, window_secs);
    let wrap = |x: f64| x - (x / L1_WAVELENGTH_M).round() * L1_WAVELENGTH_M;
    let each = |f: &dyn Fn(&Sample, usize, usize) -> f64| {
        rms(samples
            .iter()
            .enumerate()
            .flat_map(|(k, s)| (0..2).map(move |i| (k, s, i)))
            .map(|(k, s, i)| f(s, i, k)))
    };
    let (raw, n) = each(&|s, i, _| wrap(s.d[i] - line_bias_m[i]));
    let (after_map, _) = each(&|s, i, _| wrap(s.d[i] - line_bias_m[i] - map.eval_m(i, &s.body)));
    let (after_bias, _) = each(&|s, i, k| s.d[i] - smooth[k][i] - map.eval_m(i, &s.body));
    PhaseErrorReport {
        samples: n,
        raw_mm: raw * 1e3,
        map_mm: after_map * 1e3,
        line_bias_mm: after_bias * 1e3,
    }
}

/// Brings every session's whole cycles of line bias to those of the first.
fn align_sessions(samples: &mut [Sample], sessions: usize) {
    let mut mean = vec![[0.0; 2]; sessions];
    let mut count = vec![0usize; sessions];
    for s in samples.iter() {
        mean[s.session][0] += s.d[0];
        mean[s.session][1] += s.d[1];
        count[s.session] += 1;
    }
    let shift: Vec<[f64; 2]> = (0..sessions)
        .map(|k| {
            [0, 1].map(|i| {
                let m = mean[k][i] / count[k].max(1) as f64;
                let m0 = mean[0][i] / count[0].max(1) as f64;
                ((m - m0) / L1_WAVELENGTH_M).round() * L1_WAVELENGTH_M
            })
        })
        .collect();
    for s in samples {
        for (d, sh) in s.d.iter_mut().zip(&shift[s.session]) {
            *d -= sh;
        }
    }
}

/// The map and constant line bias that fit `samples`.
fn fit(
    sessions: &[StaticSession],
    samples: &[Sample],
    opts: &CalibrateOptions,
) -> (PhaseMap, [f64; 2]) {
    let window = opts.window_hours * 3600.0;
    let mut map = PhaseMap::zero(opts.step_deg);
    for _ in 0..4 {
        let smooth = smoothed_bias(sessions, samples, &map, window);
        for i in 0..2 {
            let pts: Vec<(Vector3<f64>, f64)> = samples
                .iter()
                .zip(&smooth)
                .map(|(s, b)| (s.body, s.d[i] - b[i]))
                .collect();
            fit_map(&mut map, i, &pts, opts.smoothing);
            // The map's mean over the data is a line bias, not a pattern.
            let mean = pts.iter().map(|(b, _)| map.eval_m(i, b)).sum::<f64>() / pts.len() as f64;
            for v in &mut map.values_mm[i] {
                *v -= mean * 1e3;
            }
        }
    }
    let mut sum = [0.0; 2];
    for s in samples {
        for (i, acc) in sum.iter_mut().enumerate() {
            *acc += s.d[i] - map.eval_m(i, &s.body);
        }
    }
    let line_bias_m = sum.map(|x| {
        let m = x / samples.len() as f64;
        m - (m / L1_WAVELENGTH_M).round() * L1_WAVELENGTH_M
    });
    for v in map.values_mm.iter_mut().flatten() {
        *v = (*v * 100.0).round() / 100.0;
    }
    (map, line_bias_m)
}

/// Makes a calibration of `array` from static `sessions`. Its 1σ are cross-validated: each
/// session in turn is left out of the fit and checked against it, so they hold for
/// orientations the calibration has not seen (the fit's own residuals are smaller).
///
/// # Errors
/// [`CalibrateError`] when there is too little data for a map.
pub fn calibrate(
    array: &Array,
    sessions: &[StaticSession],
    opts: &CalibrateOptions,
) -> Result<Calibration, CalibrateError> {
    let mut all = Vec::new();
    for (k, s) in sessions.iter().enumerate() {
        samples(array, k, s, &mut all);
    }
    if all.len() < 1000 {
        return Err(CalibrateError::TooLittle(format!(
            "{} single differences; a map needs hours of static data (thousands)",
            all.len()
        )));
    }
    align_sessions(&mut all, sessions.len());
    let window = opts.window_hours * 3600.0;
    let (map, line_bias_m) = fit(sessions, &all, opts);
    let rep = report(sessions, &all, &map, line_bias_m, window);
    // Leave one session out at a time.
    let mut cv = [0.0; 3];
    let mut cv_n = 0usize;
    if sessions.len() >= 2 {
        for k in 0..sessions.len() {
            let (out, kept): (Vec<Sample>, Vec<Sample>) = all.iter().partition(|s| s.session == k);
            if out.is_empty() || kept.len() < 1000 {
                continue;
            }
            let (m, b) = fit(sessions, &kept, opts);
            let r = report(sessions, &out, &m, b, window);
            let n = r.samples as f64;
            cv[0] += r.raw_mm.powi(2) * n;
            cv[1] += r.map_mm.powi(2) * n;
            cv[2] += r.line_bias_mm.powi(2) * n;
            cv_n += r.samples;
        }
    }
    let cross = (cv_n > 0).then(|| PhaseErrorReport {
        samples: cv_n,
        raw_mm: (cv[0] / cv_n as f64).sqrt(),
        map_mm: (cv[1] / cv_n as f64).sqrt(),
        line_bias_mm: (cv[2] / cv_n as f64).sqrt(),
    });
    let sig = cross.unwrap_or(rep);
    let sigma_map = sig.map_mm.max(rep.map_mm);
    let sigma_tracked = sig.line_bias_mm.max(rep.line_bias_mm);
    Ok(Calibration {
        format: FORMAT.to_string(),
        baselines_m: array.baselines.map(Into::into),
        line_bias_m,
        window_hours: opts.window_hours,
        sigma_raw_m: sig.raw_mm.max(rep.raw_mm) * 1e-3,
        sigma_map_m: sigma_map * 1e-3,
        sigma_tracked_m: sigma_tracked * 1e-3,
        line_bias_sigma_m: (sigma_map.powi(2) - sigma_tracked.powi(2)).max(0.0).sqrt() * 1e-3,
        sigma_white_m: white_sigma(&all).min(sigma_tracked * 1e-3),
        report: rep,
        cross_validated: cross,
        coverage: coverage(&all),
        map,
    })
}

/// The phase error of other static `sessions` under `cal` (held-out data: Fig. 10).
#[must_use]
pub fn check(array: &Array, cal: &Calibration, sessions: &[StaticSession]) -> PhaseErrorReport {
    let mut all = Vec::new();
    for (k, s) in sessions.iter().enumerate() {
        samples(array, k, s, &mut all);
    }
    // The whole cycles of each session's bias are arbitrary: bring them to the calibration's.
    for k in 0..sessions.len() {
        for i in 0..2 {
            let (sum, n) = all
                .iter()
                .filter(|s| s.session == k)
                .fold((0.0, 0usize), |(a, n), s| (a + s.d[i], n + 1));
            if n == 0 {
                continue;
            }
            let m = sum / n as f64 - cal.line_bias_m[i];
            let shift = (m / L1_WAVELENGTH_M).round() * L1_WAVELENGTH_M;
            for s in all.iter_mut().filter(|s| s.session == k) {
                s.d[i] -= shift;
            }
        }
    }
    report(
        sessions,
        &all,
        &cal.map,
        cal.line_bias_m,
        cal.window_hours * 3600.0,
    )
}
