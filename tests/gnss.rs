//! The carrier-phase attitude solver on simulated epochs: integer ambiguity resolution,
//! planted wrong fixes, and the solution's error against its own covariance.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_core::Euler;
use glass_gnss::constellation::{Constellation, Observer};
use glass_gnss::solve::{self, Invalid, LineBias};
use glass_gnss::{Array, Sight};
use glass_sim::rng::Rng;
use nalgebra::UnitQuaternion;

const SIGMA_M: f64 = 0.005;
const BIAS_M: [f64; 2] = [0.031, -0.017];

struct Epoch {
    truth: UnitQuaternion<f64>,
    sights: Vec<Sight>,
    integers: Vec<[i64; 2]>,
}

/// Epochs at random times of a day and random attitudes (any heading, ±30° pitch, ±60°
/// bank), with at least `min_sats` satellites above 10°.
fn epochs(count: usize, min_sats: usize, seed: u64) -> Vec<Epoch> {
    let sky = Constellation::walker_24_6_1();
    let here = Observer::stanford();
    let array = Array::paper();
    let mut rng = Rng::new(seed);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let t = rng.uniform() * 86_400.0;
        let los = sky.visible(&here, t, 10f64.to_radians());
        if los.len() < min_sats {
            continue;
        }
        let truth = Euler::from_degrees(
            rng.uniform() * 360.0,
            (rng.uniform() - 0.5) * 60.0,
            (rng.uniform() - 0.5) * 120.0,
        )
        .to_quaternion();
        let ints: Vec<[i64; 2]> = los
            .iter()
            .map(|_| {
                [
                    (rng.uniform() * 100.0) as i64 - 50,
                    (rng.uniform() * 100.0) as i64 - 50,
                ]
            })
            .collect();
        let mut k = 0;
        let table = ints.clone();
        let ids: Vec<u8> = los.iter().map(|(id, _)| *id).collect();
        let sights = solve::phases(
            &array,
            &truth,
            &los,
            BIAS_M,
            || rng.gaussian() * SIGMA_M,
            |_, _| 0.0,
            |id, i| {
                let j = ids.iter().position(|x| *x == id).unwrap();
                k += 1;
                table[j][i]
            },
        );
        out.push(Epoch {
            truth,
            sights,
            integers: ints,
        });
    }
    out
}

/// Every epoch on its own (no history): what a receiver does at switch-on or after losing
/// lock. Measured: 99.4 % resolved, the rest flagged invalid (a runner-up that fits as
/// well), never a wrong fix.
#[test]
fn single_epoch_resolution_never_reports_a_wrong_fix() {
    let array = Array::paper();
    let all = epochs(3000, 6, 1);
    let (mut right, mut wrong, mut flagged) = (0, 0, 0);
    for e in &all {
        match solve::resolve(&array, &e.sights, BIAS_M, SIGMA_M) {
            Ok(sol) if sol.integers == e.integers => right += 1,
            Ok(_) => wrong += 1,
            Err(_) => flagged += 1,
        }
    }
    let rate = f64::from(right) / all.len() as f64;
    eprintln!(
        "single epoch: {right} of {} resolved, {flagged} flagged, {wrong} wrong",
        all.len()
    );
    assert_eq!(wrong, 0, "{wrong} wrong fixes reported as valid");
    assert!(
        rate >= 0.99,
        "resolved {right} of {} ({flagged} flagged invalid)",
        all.len()
    );
}

/// A two-hour flight of epochs at 2 Hz (satellites rising and setting, the attitude
/// turning), integers carried from epoch to epoch: at least 99.9 % of the epochs with six
/// or more satellites have the right integers, none a wrong one.
#[test]
fn tracked_ambiguities_are_right_on_at_least_999_of_1000_epochs() {
    let sky = Constellation::walker_24_6_1();
    let here = Observer::stanford();
    let array = Array::paper();
    let mut rng = Rng::new(11);
    let mut tracker = solve::Tracker::new(array, BIAS_M, SIGMA_M);
    // Each satellite keeps its integers while it is tracked.
    let mut integers = std::collections::BTreeMap::<u8, [i64; 2]>::new();
    let (mut right, mut wrong, mut total) = (0, 0, 0);
    for k in 0..14_400 {
        let t = 20_000.0 + f64::from(k) * 0.5;
        let los = sky.visible(&here, t, 10f64.to_radians());
        let truth = Euler::from_degrees(
            (t * 0.5) % 360.0,
            5.0 * (t * 0.01).sin(),
            25.0 * (t * 0.013).sin(),
        )
        .to_quaternion();
        let ids: Vec<u8> = los.iter().map(|(id, _)| *id).collect();
        integers.retain(|id, _| ids.contains(id));
        for id in &ids {
            integers.entry(*id).or_insert_with(|| {
                [
                    (rng.uniform() * 100.0) as i64 - 50,
                    (rng.uniform() * 100.0) as i64 - 50,
                ]
            });
        }
        let sights = solve::phases(
            &array,
            &truth,
            &los,
            BIAS_M,
            || rng.gaussian() * SIGMA_M,
            |_, _| 0.0,
            |id, i| integers[&id][i],
        );
        let want: Vec<[i64; 2]> = ids.iter().map(|id| integers[id]).collect();
        let got = tracker.epoch(&sights);
        if los.len() < 6 {
            continue;
        }
        total += 1;
        match got {
            Ok(sol) if sol.integers == want => right += 1,
            Ok(_) => wrong += 1,
            Err(_) => {}
        }
    }
    eprintln!("tracked: {right} of {total} epochs right, {wrong} wrong");
    assert_eq!(wrong, 0);
    let rate = f64::from(right) / f64::from(total);
    assert!(rate >= 0.999, "{right} of {total} epochs right");
}

#[test]
fn every_planted_wrong_fix_is_caught() {
    let array = Array::paper();
    let mut rng = Rng::new(5);
    let mut planted = 0;
    for e in &epochs(400, 6, 2) {
        // One satellite's integer off by one or two cycles on one baseline, or every
        // integer of a baseline shifted (the same for all: what a wrong common fix looks
        // like), then the least-squares solution and the integrity test.
        let j = (rng.uniform() * e.sights.len() as f64) as usize;
        let i = usize::from(rng.uniform() < 0.5);
        let mut one = e.integers.clone();
        one[j][i] += if rng.uniform() < 0.5 { 1 } else { -2 };
        let mut all = e.integers.clone();
        for n in &mut all {
            n[i] += 1;
        }
        for ints in [one, all] {
            planted += 1;
            let sol = solve::solve_with_integers(
                &array,
                &e.sights,
                &ints,
                LineBias::Known(BIAS_M),
                SIGMA_M,
                &e.truth,
            )
            .unwrap();
            assert!(
                matches!(solve::check(sol), Err(Invalid::Residuals { .. })),
                "planted fix {ints:?} passed"
            );
        }
    }
    assert_eq!(planted, 800);
}

#[test]
fn the_solution_error_matches_its_own_covariance() {
    let array = Array::paper();
    let (mut nees, mut inside, mut n) = (0.0, [0usize; 3], 0usize);
    for e in &epochs(2000, 6, 3) {
        let Ok(sol) = solve::solve_with_integers(
            &array,
            &e.sights,
            &e.integers,
            LineBias::Known(BIAS_M),
            SIGMA_M,
            &e.truth,
        ) else {
            continue;
        };
        // Body-frame error and its normalised size (3 degrees of freedom).
        let err = (sol.attitude.inverse() * e.truth).scaled_axis();
        nees += (err.transpose() * sol.cov_body.try_inverse().unwrap() * err)[(0, 0)];
        let sd = [0, 1, 2].map(|k| sol.cov_body[(k, k)].sqrt());
        for k in 0..3 {
            inside[k] += usize::from(err[k].abs() <= sd[k]);
        }
        n += 1;
    }
    let mean = nees / n as f64;
    assert!((2.8..3.2).contains(&mean), "mean NEES {mean} (3 expected)");
    for (k, count) in inside.iter().enumerate() {
        let f = *count as f64 / n as f64;
        assert!((0.65..0.72).contains(&f), "axis {k}: {f} inside 1σ");
    }
}

/// The paper's Fig. 5 study: the known-line-bias algorithm is far better in pitch and roll,
/// nearly the same in yaw (the biggest difference is in pitch and roll), and both scale as
/// 1/length.
#[test]
fn the_accuracy_study_shows_what_a_known_line_bias_buys() {
    use glass_gnss::study::{length_for, study};
    let rows = study(SIGMA_M, 10.0);
    for r in &rows {
        assert!(r.unknown_deg[0] < 1.15 * r.known_deg[0], "{r:?}");
        for k in 1..3 {
            assert!(r.unknown_deg[k] > 3.0 * r.known_deg[k], "{r:?}");
        }
    }
    let (a, b) = (rows[0], rows[rows.len() - 1]);
    let scale = b.length_m / a.length_m;
    assert!((a.known_deg[1] / b.known_deg[1] - scale).abs() < 1e-6 * scale);
    // For 0.25° in pitch and roll, the unknown-bias algorithm needs 3.2 times the
    // separation here — the paper reports more than four (docs/gnss.md).
    let [known, unknown] = length_for(&rows, 0.25);
    assert!(
        (0.6..0.8).contains(&known) && unknown / known > 3.0,
        "{known} {unknown}"
    );
    // Geometry by geometry the factor of four is passed in the worst tenth of the day.
    let spread = glass_gnss::study::ratio_spread(10.0);
    assert!(spread.geometries > 1000, "{spread:?}");
    assert!(spread.median < 4.0 && spread.p90 > 4.0, "{spread:?}");
}

/// A line bias that has drifted from its calibration: the known-bias solution is biased
/// and over-confident; with the calibration as a prior of the drift's size the error is
/// inside the stated covariance again, and smaller than the unknown-bias solution's.
#[test]
fn a_drifting_line_bias_enters_the_covariance_through_its_prior() {
    let array = Array::paper();
    let drift_sigma = 0.0015;
    let white = 0.002;
    let mut rng = Rng::new(21);
    let (mut nees_known, mut nees_prior, mut n) = (0.0, 0.0, 0usize);
    let (mut se_prior, mut se_unknown) = (0.0, 0.0);
    for e in &epochs(1500, 6, 4) {
        // Re-noise the epoch at 2 mm with a drifted bias.
        let drift = [rng.gaussian() * drift_sigma, rng.gaussian() * drift_sigma];
        let sights: Vec<Sight> = e
            .sights
            .iter()
            .enumerate()
            .map(|(j, s)| {
                let mut s = *s;
                for (i, p) in s.phase_cycles.iter_mut().enumerate() {
                    let b = e.truth * array.baselines[i];
                    let m = s.los.dot(&b) + BIAS_M[i] + drift[i] + white * rng.gaussian();
                    *p = m / glass_gnss::L1_WAVELENGTH_M + e.integers[j][i] as f64;
                }
                s
            })
            .collect();
        let solve = |bias| {
            solve::solve_with_integers(&array, &sights, &e.integers, bias, white, &e.truth).unwrap()
        };
        let known = solve(LineBias::Known(BIAS_M));
        let prior = solve(LineBias::Prior {
            mean: BIAS_M,
            sigma_m: drift_sigma,
        });
        let unknown = solve(LineBias::Unknown);
        let nees = |sol: &solve::Solution| {
            let err = (sol.attitude.inverse() * e.truth).scaled_axis();
            (err.transpose() * sol.cov_body.try_inverse().unwrap() * err)[(0, 0)]
        };
        nees_known += nees(&known);
        nees_prior += nees(&prior);
        se_prior += (prior.attitude.inverse() * e.truth)
            .scaled_axis()
            .norm_squared();
        se_unknown += (unknown.attitude.inverse() * e.truth)
            .scaled_axis()
            .norm_squared();
        assert!(prior.line_bias_m.is_some() && prior.dof == 2 * sights.len() - 3);
        n += 1;
    }
    let (known, prior) = (nees_known / n as f64, nees_prior / n as f64);
    assert!(known > 5.0, "known-bias NEES {known}");
    assert!((2.7..3.3).contains(&prior), "prior NEES {prior}");
    assert!(se_prior < 0.6 * se_unknown, "{se_prior} vs {se_unknown}");
}

/// A phase map fitted to static data of a known pattern follows it between the satellite
/// tracks: the calibration code against the simulator's pattern directly.
#[test]
fn the_fitted_phase_map_follows_the_true_pattern() {
    use glass_gnss::calibrate::{CalibrateOptions, StaticSession, calibrate};
    use glass_sim::phase::{Installation, PhaseBudget, PhaseSky};
    let inst = Installation::new(3, PhaseBudget::paper());
    let array = Array::paper();
    let mut sessions = Vec::new();
    for (k, heading) in [0.0, 120.0, 240.0].into_iter().enumerate() {
        let att = Euler::from_degrees(heading, 0.0, 0.0).to_quaternion();
        let mut sky = PhaseSky::new(inst.clone(), 10.0, Rng::new(8 + k as u64));
        let epochs = (0..43_200)
            .map(|j| {
                let t = 86_400.0 * k as f64 + f64::from(j) * 2.0;
                (t, att, sky.epoch(t, &att).0)
            })
            .collect();
        sessions.push(StaticSession { epochs });
    }
    let cal = calibrate(&array, &sessions, &CalibrateOptions::default()).unwrap();
    // Where the satellites go (elevation 15–80° on a fourth heading), the map's error
    // against the truth is a fraction of the pattern.
    let (mut err, mut size, mut n) = (0.0, 0.0, 0);
    let mut probe = Rng::new(4);
    for _ in 0..20_000 {
        let az = probe.uniform() * std::f64::consts::TAU;
        let el = (15.0 + 65.0 * probe.uniform()).to_radians();
        let body = nalgebra::Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), -el.sin());
        for i in 0..2 {
            let truth = inst.pattern_m(i, &body);
            err += (cal.map.eval_m(i, &body) - truth).powi(2);
            size += truth * truth;
            n += 1;
        }
    }
    let (err, size) = ((err / f64::from(n)).sqrt(), (size / f64::from(n)).sqrt());
    eprintln!(
        "map error {:.2} mm rms against a {:.2} mm pattern",
        err * 1e3,
        size * 1e3
    );
    assert!(err < 0.5 * size, "map error {err} against a {size} pattern");
}

/// The simulated receiver's fixes (uncalibrated pattern, drifting line bias) through the
/// filter: their errors change slowly, so averaging them does not remove them; each fix
/// says how much of its 1σ is such (`slow_sigma_rad`) and the filter's own 1σ stays
/// honest. (Without that part it held the truth 14–22 % of the time: docs/gnss.md.)
#[test]
fn the_filter_stays_honest_on_uncalibrated_carrier_phase_fixes() {
    use glass_ahrs::eval::fuse_simulation;
    use glass_core::Config;
    use glass_sim::{CarrierPhaseModel, Scenario, SimOptions};
    let mut opts = SimOptions::new(Scenario::Flight, 1);
    opts.gps.carrier_phase = Some(CarrierPhaseModel::default());
    let rep = fuse_simulation(&opts, Config::default()).unwrap().report();
    let w = rep.within_1sigma;
    for f in [w.yaw, w.pitch, w.roll] {
        assert!((0.5..0.85).contains(&f), "{w:?}");
    }
    // The chain itself: aided errors of the uncalibrated installation (docs/gnss.md).
    assert!(rep.aided.rms_deg.max() < 0.6, "{:?}", rep.aided.rms_deg);
}

/// The same tracking with the installation's whole error — 2 mm white noise, the antenna
/// pattern and the line bias's drift (4.7 mm in all, docs/gnss.md) — on a turning
/// platform for 11 hours at 0.5 Hz: the integers are right on ≥ 99.9 % of the epochs,
/// never wrong; the rest are flagged.
#[test]
fn tracked_ambiguities_survive_the_antenna_pattern_and_line_bias_drift() {
    use glass_sim::phase::{Installation, PhaseBudget, PhaseSky};
    let mut sky = PhaseSky::new(
        Installation::new(1, PhaseBudget::paper()),
        10.0,
        Rng::new(3),
    );
    let sigma = PhaseBudget::paper().total_rms_m();
    let bias = sky.installation().constant_line_bias_m();
    let mut tracker = solve::Tracker::new(sky.array(), bias, sigma);
    let (mut right, mut wrong, mut flagged) = (0, 0, 0);
    for j in 0..20_000 {
        let t = 30_000.0 + f64::from(j) * 2.0;
        let truth = Euler::from_degrees(
            (t * 0.3) % 360.0,
            3.0 * (t * 0.01).sin(),
            20.0 * (t * 0.013).sin(),
        )
        .to_quaternion();
        let (sights, want) = sky.epoch(t, &truth);
        match tracker.epoch(&sights) {
            Ok(sol) if sol.integers == want => right += 1,
            Ok(_) => wrong += 1,
            Err(_) => flagged += 1,
        }
    }
    eprintln!("whole error budget: {right} right, {flagged} flagged, {wrong} wrong");
    assert_eq!(wrong, 0);
    assert!(
        f64::from(right) >= 0.999 * 20_000.0,
        "{right} right, {flagged} flagged"
    );
}
