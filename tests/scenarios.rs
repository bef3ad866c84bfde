//! Scenario tests in the style of PX4's `test_EKF_gps_yaw.cpp`: a named situation, a
//! simulated run, and expectations with stated tolerances.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_ahrs::eval::{FusedRun, fuse_simulation, rotation_error_deg};
use glass_core::GyroProfile;
use glass_core::{
    Ahrs, Config, Correction, Euler, Formulation, GpsAttitude, Mode, Rejection, wrap_deg, wrap_pi,
};
use glass_sim::{GpsModel, Scenario, SimEvent, SimOptions, Simulator};
use nalgebra::{Matrix3, Vector3, Vector6};

fn run(scenario: Scenario, seed: u64, cfg: &Config) -> FusedRun {
    fuse_simulation(&SimOptions::new(scenario, seed), *cfg).unwrap()
}

fn paper() -> Config {
    Config::paper(GyroProfile::Horizon.noise_model())
}

fn fix(e: Euler) -> GpsAttitude {
    GpsAttitude {
        attitude: e,
        valid: true,
        sigma_rad: None,
        slow_sigma_rad: None,
    }
}

#[test]
fn flight_meets_accuracy_and_reports_honest_sigma() {
    let r = run(Scenario::Flight, 1, &Config::default()).report();
    // Target of the fusion issue: ≤ 0.1° rms per axis while aided.
    assert!(r.aided.rms_deg.max() <= 0.1, "{:?}", r.aided.rms_deg);
    // The truth should sit inside the reported 1σ about 68 % of the time.
    for f in [
        r.within_1sigma.yaw,
        r.within_1sigma.pitch,
        r.within_1sigma.roll,
    ] {
        assert!(
            (0.55..=0.80).contains(&f),
            "inside 1σ: {:?}",
            r.within_1sigma
        );
    }
    for f in [
        r.within_2sigma.yaw,
        r.within_2sigma.pitch,
        r.within_2sigma.roll,
    ] {
        assert!(
            (0.90..=0.99).contains(&f),
            "inside 2σ: {:?}",
            r.within_2sigma
        );
    }
}

#[test]
fn biases_converge_well_before_the_papers_four_minutes() {
    for seed in 1..=3 {
        let ours = run(Scenario::Flight, seed, &Config::default()).report();
        let theirs = run(Scenario::Flight, seed, &paper()).report();
        let t_ours = ours.bias_convergence_s.expect("our biases converge");
        let t_paper = theirs
            .bias_convergence_s
            .expect("the paper's biases converge");
        assert!(t_ours < 120.0, "seed {seed}: converged at {t_ours} s");
        assert!(
            t_ours < 0.6 * t_paper,
            "seed {seed}: start-up gain {t_ours} s vs constant gain {t_paper} s"
        );
        let rms = ours.bias_rms_dps_after_convergence.unwrap();
        assert!(rms.iter().all(|b| *b < ours.bias_tolerance_dps), "{rms:?}");
    }
}

#[test]
fn outage_coasts_within_the_papers_bounds_and_its_own_sigma() {
    for seed in 1..=3 {
        let r = run(Scenario::Outage, seed, &Config::default()).report();
        assert_eq!(r.outages.len(), 1, "seed {seed}");
        let o = &r.outages[0];
        assert!((o.duration_s - 300.0).abs() < 1.0);
        let at120 = o.error_deg_at["120"];
        let at300 = o.error_deg_at["300"];
        // The paper: < 6° after 2 minutes (analysis), < 4° after 5 minutes (flight test).
        assert!(at120.max() < 6.0, "seed {seed}: {at120:?}");
        assert!(at300.max() < 4.0, "seed {seed}: {at300:?}");
        // And within 3σ of what the filter said about itself.
        let s = o.sigma_deg_at["300"];
        assert!(
            at300.yaw < 3.0 * s.yaw && at300.pitch < 3.0 * s.pitch && at300.roll < 3.0 * s.roll
        );
        assert!(r.modes["coasting"] > 0);
    }
}

#[test]
fn coasting_sigma_grows_and_the_mode_says_so() {
    let r = run(Scenario::Outage, 2, &Config::default());
    let (start, end) = Scenario::Outage.gps_outage_secs().unwrap();
    let inside: Vec<_> = r
        .fused
        .iter()
        .filter(|f| {
            let t = f.t_ns as f64 * 1e-9;
            t > start + 2.0 && t < end
        })
        .collect();
    assert!(inside.iter().all(|f| f.mode == Mode::Coasting));
    let first = inside.first().unwrap().sigma_deg;
    let last = inside.last().unwrap().sigma_deg;
    for i in 0..3 {
        assert!(last[i] > 3.0 * first[i], "{first:?} → {last:?}");
    }
    // Back to aided soon after the GPS returns.
    let after = r
        .fused
        .iter()
        .find(|f| f.t_ns as f64 * 1e-9 > end + 2.0)
        .unwrap();
    assert_eq!(after.mode, Mode::Aided);
}

#[test]
fn yaw_crosses_north_without_a_jump() {
    let r = run(Scenario::Flight, 1, &Config::default());
    let aided: Vec<_> = r.fused.iter().filter(|f| f.mode == Mode::Aided).collect();
    assert!(aided.iter().any(|f| f.attitude_deg[0] > 355.0));
    assert!(aided.iter().any(|f| f.attitude_deg[0] < 5.0));
    let mut crossings = 0;
    for w in aided.windows(2) {
        let d = wrap_deg(w[1].attitude_deg[0] - w[0].attitude_deg[0]);
        // The fastest turn is ~4 °/s: 0.2° a 20 Hz sample, plus a GPS correction.
        assert!(d.abs() < 1.0, "yaw step {d}° at {} ns", w[1].t_ns);
        if (w[0].attitude_deg[0] - w[1].attitude_deg[0]).abs() > 180.0 {
            crossings += 1;
        }
    }
    assert!(crossings >= 2, "the flight crosses north several times");
    // Errors across north are wrapped, not 360°.
    assert!(r.report().aided.max_deg.yaw < 1.0);
}

/// Drives a filter over a simulation, letting `fix_hook` replace each GPS epoch.
fn drive(
    opts: &SimOptions,
    cfg: &Config,
    mut fix_hook: impl FnMut(f64, GpsAttitude) -> GpsAttitude,
    mut on_result: impl FnMut(f64, Result<glass_core::Correction, Rejection>, &Ahrs),
) -> Ahrs {
    let mut f = Ahrs::new(*cfg).unwrap();
    Simulator::new(*opts).unwrap().run(|t, ev| match ev {
        SimEvent::Gyro(rate) => f.propagate(t, &rate),
        SimEvent::Gps(e) => {
            let g = fix_hook(
                t as f64 * 1e-9,
                GpsAttitude {
                    attitude: e.attitude,
                    valid: e.valid,
                    sigma_rad: None,
                    slow_sigma_rad: None,
                },
            );
            let res = f.correct(t, &g);
            on_result(t as f64 * 1e-9, res, &f);
        }
        _ => {}
    });
    f
}

#[test]
fn a_ten_degree_gps_jump_is_rejected() {
    let opts = SimOptions::new(Scenario::Taxi, 3);
    let mut verdicts = Vec::new();
    let mut worst_during = 0.0f64;
    let f = drive(
        &opts,
        &Config::default(),
        |t, mut g| {
            if (200.0..201.6).contains(&t) {
                g.attitude.yaw_rad += 10f64.to_radians();
            }
            g
        },
        |t, res, f| {
            if (200.0..201.6).contains(&t) {
                verdicts.push(res);
            }
            if (200.0..205.0).contains(&t) {
                worst_during = worst_during.max(f.estimate().sigma_rad[0]);
            }
        },
    );
    assert_eq!(verdicts.len(), 4);
    assert!(
        verdicts
            .iter()
            .all(|v| matches!(v, Err(Rejection::Gated { nis }) if *nis > 100.0)),
        "{verdicts:?}"
    );
    assert_eq!(f.counters().gps_gated, 4);
    assert_eq!(f.counters().resets, 0);
    assert!(worst_during.to_degrees() < 1.0);
    // Without gating the same jump pulls the attitude by degrees.
    let yaw_at = |gating: bool| {
        let mut yaw = 0.0;
        drive(
            &opts,
            &Config {
                gating,
                ..Config::default()
            },
            |t, mut g| {
                if (200.0..201.6).contains(&t) {
                    g.attitude.yaw_rad += 10f64.to_radians();
                }
                g
            },
            |t, _, f| {
                if (201.4..201.6).contains(&t) {
                    yaw = f.estimate().attitude.yaw_rad;
                }
            },
        );
        yaw
    };
    let pulled = wrap_pi(yaw_at(false) - yaw_at(true)).to_degrees();
    assert!(pulled > 3.0, "ungated filter moved only {pulled}°");
}

#[test]
fn a_persistent_gps_offset_is_believed_after_the_reset_limit() {
    // If the GPS keeps saying the same thing, the filter, not the GPS, is wrong.
    let opts = SimOptions::new(Scenario::Taxi, 4);
    let mut after = None;
    let f = drive(
        &opts,
        &Config::default(),
        |t, mut g| {
            if t >= 200.0 {
                g.attitude.yaw_rad += 10f64.to_radians();
            }
            g
        },
        |t, res, _| {
            if t >= 200.0 && after.is_none() && res.is_ok() {
                after = Some(t);
            }
        },
    );
    let cfg = Config::default();
    let expected = 200.0 + f64::from(cfg.reset_after_rejections - 1) * 0.5;
    assert!((after.unwrap() - expected).abs() < 1e-6, "{after:?}");
    assert_eq!(f.counters().resets, 1);
}

#[test]
fn invalid_epochs_are_ignored() {
    let mut opts = SimOptions::new(Scenario::Flight, 5);
    opts.gps = GpsModel {
        invalid_probability: 0.2,
        ..GpsModel::default()
    };
    let r = fuse_simulation(&opts, Config::default()).unwrap();
    assert!(r.counters.gps_invalid > 300, "{:?}", r.counters);
    assert!(r.counters.gps_gated <= 10, "{:?}", r.counters);
    let rep = r.report();
    // Invalid epochs carry garbage angles: none of it reaches the output.
    assert!(rep.aided.max_deg.max() < 1.0, "{:?}", rep.aided.max_deg);
}

#[test]
fn wrong_integer_fixes_are_gated_out() {
    let mut opts = SimOptions::new(Scenario::Flight, 6);
    opts.gps.wrong_fix_probability = 0.02;
    let gated = fuse_simulation(&opts, Config::default()).unwrap();
    let open = fuse_simulation(
        &opts,
        Config {
            gating: false,
            ..Config::default()
        },
    )
    .unwrap();
    assert!(gated.counters.gps_gated >= 30, "{:?}", gated.counters);
    let g = gated.report().aided;
    let o = open.report().aided;
    assert!(g.rms_deg.max() < 0.12, "{:?}", g.rms_deg);
    assert!(
        o.rms_deg.max() > 2.0 * g.rms_deg.max(),
        "{:?} vs {:?}",
        o.rms_deg,
        g.rms_deg
    );
}

#[test]
fn the_loop_and_the_vertical_stay_finite_and_accurate() {
    let r = run(Scenario::Aerobatic, 1, &Config::default());
    for f in &r.fused {
        assert!(
            f.attitude_deg
                .iter()
                .chain(&f.sigma_deg)
                .chain(&f.bias_dps)
                .all(|x| x.is_finite())
        );
        assert!(f.attitude_deg[1].abs() <= 90.0);
    }
    let rep = r.report();
    assert!(
        rep.after_alignment.rotation_max_deg < 0.6,
        "{:?}",
        rep.after_alignment
    );
    // The truth really went through ±90°.
    assert!(r.truth.iter().any(|t| t.attitude_deg[1] > 89.99));
    assert!(r.truth.iter().any(|t| t.attitude_deg[1] < -89.99));
    // The paper's Euler form cannot follow it (equation 5 divides by cos θ).
    let p = run(Scenario::Aerobatic, 1, &paper());
    let worst = p
        .truth
        .iter()
        .filter_map(|t| {
            let i = p.fused.partition_point(|f| f.t_ns <= t.t_ns);
            let f = p.fused.get(i.checked_sub(1)?)?;
            (f.t_ns > 150_000_000_000).then(|| rotation_error_deg(&f.attitude_deg, &t.attitude_deg))
        })
        .fold(0.0f64, f64::max);
    assert!(worst > 5.0, "paper form worst error {worst}°");
    assert!(
        p.fused
            .iter()
            .all(|f| f.attitude_deg.iter().all(|x| x.is_finite()))
    );
}

/// Steep turns, 45° and 60° of bank (the issue "today's gyros" saw the 1σ of a JSBSim
/// Cessna cover the truth only half the time above 35°): the filter keeps its accuracy and,
/// over the whole run, an honest 1σ; the yaw 1σ in the steep part is printed (docs/fusion.md
/// says what it shows).
#[test]
fn steep_turns_keep_the_accuracy_and_an_honest_sigma() {
    let r = run(Scenario::SteepTurns, 1, &Config::default());
    assert!(r.truth.iter().any(|t| t.attitude_deg[2].abs() > 59.0));
    let c = r.counters;
    assert!(
        c.gps_accepted as f64 >= 0.95 * (c.gps_accepted + c.gps_gated) as f64,
        "{c:?}"
    );
    assert_eq!(c.resets, 0, "{c:?}");
    let rep = r.report();
    assert!(rep.aided.rms_deg.max() < 0.2, "{:?}", rep.aided);
    for f in [
        rep.within_1sigma.yaw,
        rep.within_1sigma.pitch,
        rep.within_1sigma.roll,
    ] {
        assert!((0.55..=0.8).contains(&f), "{:?}", rep.within_1sigma);
    }
    // Yaw inside its 1σ, aided samples, by bank.
    let (mut steep, mut steep_in, mut level, mut level_in) = (0, 0, 0, 0);
    for t in &r.truth {
        let i = r.fused.partition_point(|f| f.t_ns <= t.t_ns);
        let Some(f) = i.checked_sub(1).and_then(|i| r.fused.get(i)) else {
            continue;
        };
        if f.mode != Mode::Aided {
            continue;
        }
        let inside =
            usize::from(wrap_deg(f.attitude_deg[0] - t.attitude_deg[0]).abs() <= f.sigma_deg[0]);
        if t.attitude_deg[2].abs() > 35.0 {
            steep += 1;
            steep_in += inside;
        } else if t.attitude_deg[2].abs() < 5.0 {
            level += 1;
            level_in += inside;
        }
    }
    println!(
        "yaw inside 1σ: banked over 35° {steep_in} of {steep}, within 5° of level {level_in} of {level}"
    );
    assert!(steep > 1000 && level > 1000);
}

#[test]
fn fog_coasts_five_times_slower_than_horizon() {
    let mut opts = SimOptions::new(Scenario::Outage, 7);
    let h = fuse_simulation(&opts, Config::default()).unwrap().report();
    opts.gyro = GyroProfile::Fog;
    let cfg = Config {
        noise: GyroProfile::Fog.noise_model(),
        ..Config::default()
    };
    let f = fuse_simulation(&opts, cfg).unwrap().report();
    let hs = h.outages[0].sigma_deg_at["300"];
    let fs = f.outages[0].sigma_deg_at["300"];
    assert!(fs.max() < hs.max() / 3.0, "fog {fs:?} vs horizon {hs:?}");
    assert!(f.outages[0].error_deg_at["300"].max() < 3.0 * fs.max());
}

/// `steps` gyro samples at rest, `step_ns` apart from time 0, with every `fix_every`-th a
/// fix of `attitude` (each accepted); the time of the last.
fn at_rest(f: &mut Ahrs, attitude: Euler, steps: u64, step_ns: u64, fix_every: u64) -> u64 {
    let mut t = 0u64;
    for k in 0..steps {
        t += step_ns;
        f.propagate(t, &Vector3::zeros());
        if k % fix_every == fix_every - 1 {
            f.correct(t, &fix(attitude)).unwrap();
        }
    }
    t
}

#[test]
fn bad_gyro_data_fails_loudly_and_recovers() {
    let mut f = Ahrs::new(Config::default()).unwrap();
    let level = Euler::from_degrees(90.0, 0.0, 0.0);
    let step = 50_000_000u64;
    let mut t = at_rest(&mut f, level, 400, step, 10);
    assert_ne!(f.mode(), Mode::Failed);
    // A NaN rate is dropped and flagged.
    t += step;
    f.propagate(t, &Vector3::new(f64::NAN, 0.0, 0.0));
    assert_eq!(f.mode(), Mode::Failed);
    assert_eq!(f.counters().gyro_non_finite, 1);
    assert!(f.estimate().attitude.is_finite());
    t += step;
    f.propagate(t, &Vector3::zeros());
    assert!(f.correct(t, &fix(level)).is_ok());
    assert_ne!(f.mode(), Mode::Failed);
    // A gap longer than 300 ms is stale data.
    t += 500_000_000;
    f.propagate(t, &Vector3::zeros());
    assert_eq!(f.mode(), Mode::Failed);
    assert_eq!(f.counters().gyro_gaps, 1);
    // GPS fixes that keep coming while the gyro is silent do not revive it.
    assert!(matches!(
        f.correct(t + 400_000_000, &fix(level)),
        Err(Rejection::Stale { .. })
    ));
    assert_eq!(f.mode(), Mode::Failed);
    // Time going backwards is dropped and counted.
    f.propagate(t - step, &Vector3::zeros());
    assert_eq!(f.counters().gyro_out_of_order, 1);
    // Back on its feet with the next gyro sample and fix.
    t += step;
    f.propagate(t, &Vector3::zeros());
    assert!(f.correct(t, &fix(level)).is_ok());
    assert_ne!(f.mode(), Mode::Failed);
}

/// A gyro at its range limit leaves the attitude unknown: `failed` (ATT FAIL) and counted,
/// back with the first full GPS attitude once the rates are inside the range again. A box
/// that does not know its range takes nothing as saturated.
#[test]
fn a_saturated_gyro_fails_until_a_fix_sets_the_attitude_again() {
    let range = 250f64.to_radians();
    let mut f = Ahrs::new(Config {
        gyro_range_rad_per_sec: Some(range),
        ..Config::default()
    })
    .unwrap();
    let level = Euler::from_degrees(90.0, 0.0, 0.0);
    let step = 10_000_000u64;
    let mut t = at_rest(&mut f, level, 2000, step, 50);
    assert_ne!(f.mode(), Mode::Failed);
    // Just inside the range: an ordinary (fast) rate.
    t += step;
    f.propagate(t, &Vector3::new(0.0, 0.99 * range, 0.0));
    assert_ne!(f.mode(), Mode::Failed);
    assert_eq!(f.counters().gyro_saturated, 0);
    // Stuck at the limit, negative side, for a second.
    for _ in 0..100 {
        t += step;
        f.propagate(t, &Vector3::new(0.0, 0.0, -range));
    }
    assert_eq!(f.mode(), Mode::Failed);
    assert_eq!(f.counters().gyro_saturated, 100);
    assert!(f.estimate().attitude.is_finite());
    // Rates back inside the range are not enough: the attitude is still unknown...
    for _ in 0..20 {
        t += step;
        f.propagate(t, &Vector3::zeros());
    }
    assert_eq!(f.mode(), Mode::Failed);
    // ...until a full GPS attitude sets it.
    assert_eq!(f.correct(t, &fix(level)), Ok(Correction::Reset));
    assert_ne!(f.mode(), Mode::Failed);
    let e = f.estimate().attitude.to_degrees_normalized();
    assert!(rotation_error_deg(&e, &[90.0, 0.0, 0.0]) < 0.01, "{e:?}");

    // Without a range, the same rate is integrated as any other.
    let mut g = Ahrs::new(Config::default()).unwrap();
    g.propagate(0, &Vector3::zeros());
    g.correct(0, &fix(level)).unwrap();
    g.propagate(step, &Vector3::new(0.0, 0.0, -range));
    assert_ne!(g.mode(), Mode::Failed);
    assert_eq!(g.counters().gyro_saturated, 0);
}

/// A receiver sending 50 attitudes a second: the filter fuses one every 80 ms (the first
/// that is 75 ms or more after the previous one weighed) and counts the rest, so its 1σ
/// does not shrink on 50 copies of the same error a second.
#[test]
fn fixes_at_fifty_hertz_are_thinned_to_the_designed_rate() {
    let mut f = Ahrs::new(Config::default()).unwrap();
    let level = Euler::from_degrees(10.0, 1.0, -2.0);
    let mut t = 0u64;
    for k in 0..5000u64 {
        t += 1_000_000;
        f.propagate(t, &Vector3::zeros());
        if k % 20 == 19 {
            let _ = f.correct(t, &fix(level));
        }
    }
    let c = *f.counters();
    // 250 fixes in 5 s: one weighed every 4th (80 ms apart).
    assert_eq!(c.gps_accepted + c.gps_gated + c.resets, 63, "{c:?}");
    assert_eq!(c.gps_too_frequent, 250 - 63, "{c:?}");
    assert!(matches!(
        f.correct(t + 20_000_000, &fix(level)),
        Err(Rejection::TooFrequent { .. })
    ));
}

/// The attitude and the gyro's sample interval of [`stalled`] and [`fresh_fixes`].
const STALL_TRUTH: Euler = Euler {
    yaw_rad: 75.0_f64.to_radians(),
    pitch_rad: 0.0,
    roll_rad: 0.0,
};
const STALL_STEP_NS: u64 = 10_000_000;

/// A filter aided at rest at [`STALL_TRUTH`] (fixes at 2 Hz, the gyro at 100 Hz), then a
/// 3 s stall: a gyro gap, `failed`. The filter and the time after the stall.
fn stalled() -> (Ahrs, u64) {
    let mut f = Ahrs::new(Config::default()).unwrap();
    let mut t = at_rest(&mut f, STALL_TRUTH, 30_000, STALL_STEP_NS, 50);
    assert_eq!(f.mode(), Mode::Aided);
    t += 3_000_000_000;
    f.propagate(t, &Vector3::zeros());
    assert_eq!(f.mode(), Mode::Failed);
    (f, t)
}

/// After [`stalled`]'s stall at `t`: 2 s of the gyro at rest and four fresh fixes of the
/// truth, 0.5 s apart; what each fix came to.
fn fresh_fixes(f: &mut Ahrs, mut t: u64) -> Vec<Result<Correction, Rejection>> {
    let mut outcomes = Vec::new();
    for k in 0..200u64 {
        t += STALL_STEP_NS;
        f.propagate(t, &Vector3::zeros());
        if k % 50 == 49 {
            outcomes.push(f.correct(t, &fix(STALL_TRUTH)));
        }
    }
    outcomes
}

/// After a stall the first fix may be stale (a receiver's buffered line): the filter,
/// failed, resets onto it. Three fresh fixes that agree with each other then outweigh that
/// one fix, rather than the ten a settled filter asks for: the box is right again in 1.5 s,
/// not 5.
#[test]
fn a_reset_onto_a_stale_fix_is_undone_by_three_that_agree() {
    let (mut f, t) = stalled();
    // The first fix after the stall is 3 s old, 2.7° off.
    assert_eq!(
        f.correct(t, &fix(Euler::from_degrees(72.3, 0.0, 0.0))),
        Ok(Correction::Reset)
    );
    let resets = f.counters().resets;
    let outcomes = fresh_fixes(&mut f, t);
    assert!(
        matches!(outcomes[0], Err(Rejection::Gated { .. })),
        "{outcomes:?}"
    );
    assert!(
        matches!(outcomes[1], Err(Rejection::Gated { .. })),
        "{outcomes:?}"
    );
    assert_eq!(outcomes[2], Ok(Correction::Reset), "{outcomes:?}");
    assert!(outcomes[3].is_ok(), "{outcomes:?}");
    assert_eq!(f.counters().resets, resets + 1);
    let e = f.estimate().attitude.to_degrees_normalized();
    assert!(rotation_error_deg(&e, &[75.0, 0.0, 0.0]) < 0.05, "{e:?}");
}

/// What a port read after a suspend holds: the fixes the receiver sent while the box was
/// stopped, all in one read and so stamped alike. Only the first is fused (the reset); the
/// others, no time after it, are too frequent, not fused as fixes of that instant (they
/// would move the reset toward themselves and make it look settled: then ten fresh fixes
/// gated, 5 s, before it is undone; the fault soak's suspend took 4–5 s so).
#[test]
fn a_burst_of_stale_fixes_after_a_stall_is_one_fix_not_six() {
    let (mut f, t) = stalled();
    // Six fixes of the last 3 s (the aircraft turning at 0.9 °/s), read at once.
    let stale = |k: u32| fix(Euler::from_degrees(72.3 + 0.45 * f64::from(k), 0.0, 0.0));
    let burst: Vec<_> = (0..6).map(|k| f.correct(t, &stale(k))).collect();
    assert_eq!(burst[0], Ok(Correction::Reset), "{burst:?}");
    for b in &burst[1..] {
        assert!(matches!(b, Err(Rejection::TooFrequent { .. })), "{burst:?}");
    }
    assert_eq!(f.counters().gps_too_frequent, 5);
    // Fresh fixes: the reset rests on one fix, undone by the third that agrees.
    let outcomes = fresh_fixes(&mut f, t);
    assert_eq!(outcomes[2], Ok(Correction::Reset), "{outcomes:?}");
    let e = f.estimate().attitude.to_degrees_normalized();
    assert!(rotation_error_deg(&e, &[75.0, 0.0, 0.0]) < 0.05, "{e:?}");
}

#[test]
fn nothing_non_finite_comes_out_of_hostile_input() {
    let mut rng = glass_sim::rng::Rng::new(99);
    // Both forms; the quaternion form also with the motion noise, the rate-map states, the
    // slow-error states and a temperature fit.
    let mems = Config {
        motion_noise: 0.01,
        temperature: Some(glass_core::TemperatureModel {
            reference_c: 30.0,
            bias_rad_per_sec_per_c: [1e-3, -1e-3, 5e-4],
        }),
        ..Config::default()
    };
    for (formulation, cfg) in [
        (Formulation::Quaternion, Config::default()),
        (Formulation::Paper, Config::default()),
        (Formulation::Quaternion, mems),
        (
            Formulation::Quaternion,
            Config {
                rate_map_states: Some(glass_core::RateMapStates::mems(glass_core::CrossAxis::Full)),
                ..mems
            },
        ),
        (
            Formulation::Quaternion,
            Config {
                gps_slow_error: Some(glass_core::SlowErrorStates {
                    sigma_rad: [0.3f64.to_radians(); 3],
                    tau_secs: 60.0,
                }),
                ..mems
            },
        ),
    ] {
        let cfg = Config { formulation, ..cfg };
        let mut f = Ahrs::new(cfg).unwrap();
        let mut t = 0u64;
        for k in 0..20_000 {
            t += (rng.uniform() * 1.2e8) as u64;
            let scale = [1e-3, 1.0, 50.0, 1e6][k % 4];
            let rate = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * scale;
            if k % 50 == 0 {
                f.set_temperature(rng.gaussian() * 1e3);
            }
            f.propagate(t, &rate);
            if k % 7 == 0 {
                let e = Euler {
                    yaw_rad: rng.gaussian() * 10.0,
                    pitch_rad: rng.gaussian() * 3.0,
                    roll_rad: rng.gaussian() * 10.0,
                };
                // Some fixes state a slow 1σ, from none to absurd.
                let slow = [0.0, 1e-9, 0.01, 1e200][k % 4];
                let mut g = fix(e);
                if k % 3 == 0 {
                    g.slow_sigma_rad = Some([slow, 0.5 * slow, 2.0 * slow]);
                }
                let _ = f.correct(t, &g);
            }
            let est = f.estimate();
            assert!(est.attitude.is_finite(), "{formulation:?} step {k}");
            assert!(
                f.slow_error_estimate()
                    .is_none_or(|c| c.iter().all(|x| x.is_finite())),
                "{formulation:?} step {k}"
            );
            assert!(
                est.sigma_rad
                    .iter()
                    .chain(&est.bias_rad_per_sec)
                    .chain(est.gyro_scale_error.iter().flatten())
                    .chain(est.gyro_cross_axis.iter().flatten())
                    .all(|x| x.is_finite()),
                "{formulation:?} step {k}: {est:?}"
            );
        }
    }
}

/// The paper's estimator written out again from equations (1)–(9), independently of the
/// library: state `x = [ψ θ φ b_p b_q b_r]`, time update ẋ = f(θ,φ)(u − b) (the paper writes
/// the bias with the opposite sign, δ = −b), measurement update x ← x + L(y − Hx).
struct PaperByHand {
    x: Vector6<f64>,
    l: nalgebra::SMatrix<f64, 6, 3>,
    t_ns: Option<u64>,
    init: bool,
}

impl PaperByHand {
    fn f(theta: f64, phi: f64) -> Matrix3<f64> {
        Matrix3::new(
            0.0,
            phi.sin() / theta.cos(),
            phi.cos() / theta.cos(),
            0.0,
            phi.cos(),
            -phi.sin(),
            1.0,
            phi.sin() * theta.tan(),
            phi.cos() * theta.tan(),
        )
    }
    fn gyro(&mut self, t: u64, u: &Vector3<f64>) {
        if let Some(prev) = self.t_ns {
            let dt = (t - prev) as f64 * 1e-9;
            let b = Vector3::new(self.x[3], self.x[4], self.x[5]);
            let rates = Self::f(self.x[1], self.x[2]) * (u - b);
            for i in 0..3 {
                self.x[i] += rates[i] * dt;
            }
        }
        self.t_ns = Some(t);
    }
    fn gps(&mut self, y: &Euler) {
        if !self.init {
            self.x = Vector6::new(y.yaw_rad, y.pitch_rad, y.roll_rad, 0.0, 0.0, 0.0);
            self.init = true;
            return;
        }
        let innovation = Vector3::new(
            wrap_pi(y.yaw_rad - self.x[0]),
            y.pitch_rad - self.x[1],
            wrap_pi(y.roll_rad - self.x[2]),
        );
        self.x += self.l * innovation;
        self.x[0] = self.x[0].rem_euclid(std::f64::consts::TAU);
        self.x[2] = wrap_pi(self.x[2]);
    }
}

#[test]
fn paper_mode_is_exactly_equations_one_to_nine() {
    let opts = SimOptions::new(Scenario::Flight, 8);
    let mut lib = Ahrs::new(paper()).unwrap();
    let l = lib.steady_state().gain;
    // The gain has the paper's structure: each angle innovation corrects its own angle
    // and its own gyro's bias (ψ ↔ r, θ ↔ q, φ ↔ p) at level flight.
    for (angle, bias) in [(0usize, 5usize), (1, 4), (2, 3)] {
        for j in 0..3 {
            assert_eq!(l[(angle, j)] != 0.0, angle == j);
            assert_eq!(l[(bias, j)] != 0.0, angle == j);
        }
        assert!(l[(bias, angle)] < 0.0);
    }
    let mut hand = PaperByHand {
        x: Vector6::zeros(),
        l,
        t_ns: None,
        init: false,
    };
    let mut worst = 0.0f64;
    let mut compared = 0;
    Simulator::new(opts).unwrap().run(|t, ev| match ev {
        SimEvent::Gyro(u) => {
            lib.propagate(t, &u);
            hand.gyro(t, &u);
            if hand.init {
                let e = lib.estimate();
                let mine = Euler {
                    yaw_rad: hand.x[0],
                    pitch_rad: hand.x[1],
                    roll_rad: hand.x[2],
                }
                .normalized();
                worst = worst
                    .max(wrap_pi(e.attitude.yaw_rad - mine.yaw_rad).abs())
                    .max((e.attitude.pitch_rad - mine.pitch_rad).abs())
                    .max(wrap_pi(e.attitude.roll_rad - mine.roll_rad).abs());
                for i in 0..3 {
                    worst = worst.max((e.bias_rad_per_sec[i] - hand.x[3 + i]).abs());
                }
                compared += 1;
            }
        }
        SimEvent::Gps(g) => {
            lib.correct(t, &fix(g.attitude)).unwrap();
            hand.gps(&g.attitude);
        }
        _ => {}
    });
    assert!(compared > 20_000);
    assert!(worst < 1e-9, "library and equations differ by {worst}");
}

#[test]
fn any_gyro_and_gps_rate_works() {
    // dt comes from the timestamps: a 100 Hz gyro with 10 Hz GPS, off the paper's 20/2 Hz.
    let mut opts = SimOptions::new(Scenario::Flight, 9);
    opts.gyro_hz = 100.0;
    opts.gps.rate_hz = 10.0;
    let r = fuse_simulation(&opts, Config::default()).unwrap();
    assert!(r.fused.len() > 100_000);
    let rep = r.report();
    // Five times the fixes: at least as accurate as at 2 Hz.
    assert!(rep.aided.rms_deg.max() < 0.1, "{:?}", rep.aided.rms_deg);
    assert!(rep.bias_convergence_s.is_some());
}

#[test]
fn time_correlated_gps_error_is_survived_but_costs_accuracy() {
    let mut opts = SimOptions::new(Scenario::Flight, 10);
    let white = fuse_simulation(&opts, Config::default()).unwrap().report();
    opts.gps.correlated_sigma_deg = 0.3;
    opts.gps.correlated_tau_secs = 60.0;
    let coloured = fuse_simulation(&opts, Config::default()).unwrap().report();
    // The filter models white GPS noise only: slow error goes straight through.
    assert!(coloured.aided.rms_deg.max() > 1.5 * white.aided.rms_deg.max());
    assert!(
        coloured.aided.rms_deg.max() < 0.6,
        "{:?}",
        coloured.aided.rms_deg
    );
}

/// The slow-error states (`--gps-slow-error-deg`) on the same flight's correlated fixes:
/// the 1σ that held the truth a fifth of the time holds it again, and the error shrinks.
/// Seeds 10 and 11, the states given the simulation's own 0.3° and 60 s (docs/fusion.md
/// has seeds 10–13 and the states' numbers off by 2× and 5×).
#[test]
fn slow_error_states_keep_the_sigma_honest_on_correlated_fixes() {
    for seed in [10, 11] {
        let mut opts = SimOptions::new(Scenario::Flight, seed);
        opts.gps.correlated_sigma_deg = 0.3;
        opts.gps.correlated_tau_secs = 60.0;
        let without = fuse_simulation(&opts, Config::default()).unwrap();
        let cfg = Config {
            gps_slow_error: Some(glass_core::SlowErrorStates {
                sigma_rad: [0.3f64.to_radians(); 3],
                tau_secs: 60.0,
            }),
            ..Config::default()
        };
        let with = fuse_simulation(&opts, cfg).unwrap();
        let (a, b) = (without.report(), with.report());
        let axes = |r: &glass_ahrs::eval::Report| {
            [
                r.within_1sigma.yaw,
                r.within_1sigma.pitch,
                r.within_1sigma.roll,
            ]
        };
        println!(
            "seed {seed}: without {:?} rms {:?} gated {}; with {:?} rms {:?} gated {}",
            axes(&a),
            a.aided.rms_deg,
            without.counters.gps_gated,
            axes(&b),
            b.aided.rms_deg,
            with.counters.gps_gated
        );
        // Without them the filter is far too sure of itself.
        assert!(axes(&a).iter().all(|f| *f < 0.35), "{:?}", axes(&a));
        // With them the 1σ holds, not by being vast.
        assert!(
            axes(&b).iter().all(|f| (0.55..=0.85).contains(f)),
            "{:?}",
            axes(&b)
        );
        assert_eq!(with.counters.resets, 0);
        assert!(with.counters.gps_gated <= without.counters.gps_gated);
        assert!(
            b.aided.rms_deg.max() < a.aided.rms_deg.max(),
            "{:?} against {:?}",
            b.aided.rms_deg,
            a.aided.rms_deg
        );
    }
}

/// The longest outage before `failed`, per profile (a limit stated in docs/robustness.md):
/// aided at rest with 2 Hz fixes, then no GPS at all; the mode is `coasting` from the aiding
/// timeout until the predicted 1σ passes the limit (15°) or 600 s have passed, then
/// `failed`. Printed for the docs; asserted against the configuration's own bounds.
#[test]
fn the_longest_outage_before_failed_is_the_sigma_or_the_time_limit() {
    for profile in [GyroProfile::Horizon, GyroProfile::Fog] {
        let cfg = Config {
            noise: profile.noise_model(),
            ..Config::default()
        };
        let mut f = Ahrs::new(cfg).unwrap();
        let level = Euler::from_degrees(90.0, 0.0, 0.0);
        let step = 10_000_000u64; // 100 Hz
        let mut t = 0u64;
        for k in 0..12_000 {
            t += step;
            f.propagate(t, &Vector3::zeros());
            if k % 50 == 49 {
                f.correct(t, &fix(level)).unwrap();
            }
        }
        assert_eq!(f.mode(), Mode::Aided, "{profile:?}");
        let gps_lost = t;
        let mut coasting_from = None;
        let failed_after = loop {
            t += step;
            f.propagate(t, &Vector3::zeros());
            let secs = (t - gps_lost) as f64 * 1e-9;
            match f.mode() {
                Mode::Coasting => {
                    coasting_from.get_or_insert(secs);
                }
                Mode::Failed => break secs,
                m => assert!(secs <= cfg.aiding_timeout_secs + 0.01, "{m:?} at {secs} s"),
            }
            assert!(secs < cfg.max_coast_secs + 2.0, "never failed");
        };
        let coasting_from = coasting_from.unwrap();
        let sigma_deg = f.estimate().sigma_rad.map(f64::to_degrees);
        println!(
            "{profile:?}: coasting after {coasting_from:.2} s, failed after {failed_after:.1} s (1σ then {:.1} / {:.1} / {:.1}°)",
            sigma_deg[0], sigma_deg[1], sigma_deg[2]
        );
        assert!((coasting_from - cfg.aiding_timeout_secs).abs() < 0.02);
        // Failed by the time limit, or earlier by the σ limit (then some σ is past it).
        let by_sigma = sigma_deg
            .iter()
            .any(|s| *s > cfg.max_sigma_rad.to_degrees());
        assert!(
            by_sigma || (failed_after - cfg.max_coast_secs).abs() < 0.02,
            "{profile:?}: failed after {failed_after} s with 1σ {sigma_deg:?}"
        );
    }
}

/// A box waved by hand (the `RepoIMU` trials of docs/fusion.md): turning at up to 200 °/s
/// all the time, a MEMS gyro with its motion noise, fixes at 2 Hz. The motion keeps the
/// bias 1σ well above what a still coast would want, but its share of a 10 s coast is far
/// below what the motion itself adds: the mode says `aided` once it is (before that rule,
/// `aligning` for the whole minute), and the truth stays inside the 1σ.
#[test]
fn a_box_waved_by_hand_is_aided_once_its_biases_are_known_as_well_as_the_motion_allows() {
    use nalgebra::UnitQuaternion;
    let cfg = Config {
        noise: GyroProfile::Mems.noise_model(),
        motion_noise: GyroProfile::Mems.motion_noise(),
        ..Config::default()
    };
    let mut f = Ahrs::new(cfg).unwrap();
    let mut rng = glass_sim::rng::Rng::new(5);
    let rate = |t: f64| {
        Vector3::new(
            2.5 * (1.3 * t).sin(),
            1.8 * (0.7 * t + 1.0).cos(),
            3.0 * (0.45 * t + 2.0).sin(),
        )
    };
    let bias = Vector3::new(0.4f64, -0.3, 0.2).map(f64::to_radians);
    // The rate-map error the profile's 1 % motion noise stands for: scale factors and
    // cross-axis couplings of that order.
    let map = Matrix3::new(
        1.01, 0.004, -0.003, -0.005, 0.992, 0.002, 0.003, -0.004, 1.006,
    );
    let dt = 0.01;
    let mut q = UnitQuaternion::identity();
    let (mut aided_from, mut inside, mut n) = (None, [0u32; 3], 0u32);
    for k in 1..=6000u64 {
        let t = k as f64 * dt;
        let w = rate(t - dt / 2.0);
        q *= UnitQuaternion::from_scaled_axis(w * dt);
        let noise = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * 0.002;
        let t_ns = k * 10_000_000;
        f.propagate(t_ns, &(map * w + bias + noise));
        let truth = Euler::from_quaternion(&q);
        if k % 50 == 0 {
            let e = Euler {
                yaw_rad: truth.yaw_rad + rng.gaussian() * 0.2f64.to_radians(),
                pitch_rad: truth.pitch_rad + rng.gaussian() * 0.1f64.to_radians(),
                roll_rad: truth.roll_rad + rng.gaussian() * 0.15f64.to_radians(),
            };
            let _ = f.correct(t_ns, &fix(e));
        }
        let est = f.estimate();
        if est.mode == Mode::Aided {
            aided_from.get_or_insert(t);
        }
        if t > 10.0 {
            let e = est.attitude;
            let err = [
                wrap_pi(e.yaw_rad - truth.yaw_rad),
                e.pitch_rad - truth.pitch_rad,
                wrap_pi(e.roll_rad - truth.roll_rad),
            ];
            n += 1;
            for i in 0..3 {
                inside[i] += u32::from(err[i].abs() <= est.sigma_rad[i]);
            }
        }
    }
    let inside = inside.map(|k| f64::from(k) / f64::from(n));
    println!(
        "aided from {aided_from:?} s; inside 1σ {inside:?}; {:?}",
        f.counters()
    );
    assert_eq!(f.counters().resets, 0);
    assert!(aided_from.is_some_and(|t| t < 20.0), "{aided_from:?}");
    assert_eq!(f.mode(), Mode::Aided);
    assert!(
        inside.iter().all(|x| (0.55..=0.9).contains(x)),
        "{inside:?}"
    );
}
