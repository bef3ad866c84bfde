//! Partial GPS attitude (a heading alone, one antenna baseline): the filter aids only the
//! axes such a fix observes, keeps the others coasting with an honest 1σ, and says so.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_core::{
    Ahrs, BaselineFix, Config, Correction, Euler, GpsAttitude, Mode, Rejection, wrap_pi,
};
use glass_sim::{Scenario, SimEvent, SimOptions, Simulator};
use nalgebra::{UnitQuaternion, Vector3};

/// The true direction (heading, elevation) of a body baseline at attitude `e`.
fn baseline_of(e: &Euler, body: [f64; 3]) -> (f64, f64) {
    let q: UnitQuaternion<f64> = e.to_quaternion();
    let b = q * Vector3::from(body).normalize();
    (b.y.atan2(b.x), (-b.z).asin())
}

/// What a run saw after the full fixes stopped.
#[derive(Debug, Default)]
struct Seen {
    /// Largest |error| per axis, degrees, after `from_secs`.
    worst_deg: [f64; 3],
    /// Fraction of samples with the error inside 3σ, per axis.
    inside_3sigma: [f64; 3],
    /// 1σ per axis at the end of the partial phase, degrees.
    final_sigma_deg: [f64; 3],
    modes: std::collections::BTreeSet<&'static str>,
    /// Axes aided at the end of the partial phase.
    aided_at_end: [bool; 3],
    partial_accepted: u64,
}

/// Flight: full GPS attitude for the first `full_until` seconds, then only `partial` fixes
/// made from the truth (plus noise of `sigma_deg`) for the rest, at the GPS epochs.
fn fly(full_until: f64, partial: impl FnMut(&Euler, f64) -> BaselineFix) -> (Seen, Ahrs) {
    fly_with(&Config::default(), full_until, partial)
}

/// [`fly`] with the filter made from `cfg`.
fn fly_with(
    cfg: &Config,
    full_until: f64,
    mut partial: impl FnMut(&Euler, f64) -> BaselineFix,
) -> (Seen, Ahrs) {
    let opts = SimOptions::new(Scenario::Flight, 4);
    // Four minutes on partial fixes: pitch and roll coast on the automotive gyros' error
    // growth, well before the 15° 1σ at which the filter declares itself failed.
    let until = full_until + 240.0;
    let mut f = Ahrs::new(*cfg).unwrap();
    let mut truth = Euler::from_degrees(0.0, 0.0, 0.0);
    let mut seen = Seen::default();
    let mut inside = [0u64; 3];
    let mut n = 0u64;
    let mut rng = 12345u64;
    let mut noise = move || {
        // Two uniforms → one normal (Box–Muller).
        let mut u = || {
            rng = rng
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (-2.0 * u().ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos()
    };
    Simulator::new(opts).unwrap().run(|t, ev| {
        let secs = t as f64 * 1e-9;
        match ev {
            SimEvent::Gyro(rate) => f.propagate(t, &rate),
            // Scored where the truth is stamped (after the gyro sample of the same instant).
            SimEvent::Truth { attitude, .. } => {
                truth = attitude;
                if secs > full_until + 30.0 && secs <= until {
                    let e = f.estimate();
                    let err = [
                        wrap_pi(e.attitude.yaw_rad - truth.yaw_rad),
                        e.attitude.pitch_rad - truth.pitch_rad,
                        wrap_pi(e.attitude.roll_rad - truth.roll_rad),
                    ];
                    n += 1;
                    for i in 0..3 {
                        seen.worst_deg[i] = seen.worst_deg[i].max(err[i].abs().to_degrees());
                        if err[i].abs() <= 3.0 * e.sigma_rad[i] {
                            inside[i] += 1;
                        }
                    }
                    seen.modes.insert(e.mode.as_str());
                    seen.aided_at_end = e.aided;
                    for i in 0..3 {
                        seen.final_sigma_deg[i] = e.sigma_rad[i].to_degrees();
                    }
                }
            }
            SimEvent::Gps(g) => {
                if secs < full_until {
                    let _ = f.correct(
                        t,
                        &GpsAttitude {
                            attitude: g.attitude,
                            valid: g.valid,
                            sigma_rad: None,
                            slow_sigma_rad: None,
                        },
                    );
                } else if secs <= until
                    && let Ok(Correction::Partial { .. }) =
                        f.correct_baseline(t, &partial(&truth, noise()))
                {
                    seen.partial_accepted += 1;
                }
            }
            SimEvent::Accel(_) | SimEvent::Temperature(_) | SimEvent::Fix(_) => {}
        }
    });
    seen.inside_3sigma = inside.map(|k| k as f64 / n.max(1) as f64);
    (seen, f)
}

const SIGMA_DEG: f64 = 0.2;

fn heading_only(truth: &Euler, noise: f64) -> BaselineFix {
    let (heading, _) = baseline_of(truth, [1.0, 0.0, 0.0]);
    BaselineFix {
        body: [1.0, 0.0, 0.0],
        heading_rad: heading + noise * SIGMA_DEG.to_radians(),
        elevation_rad: None,
        sigma_rad: Some([SIGMA_DEG.to_radians(); 2]),
        valid: true,
    }
}

#[test]
fn a_heading_alone_holds_yaw_and_lets_pitch_and_roll_coast_honestly() {
    let (seen, f) = fly(300.0, heading_only);
    assert!(seen.partial_accepted > 400, "{seen:?}");
    // Yaw stays aided: well under a degree after 4 minutes on headings alone…
    assert!(seen.worst_deg[0] < 0.6, "{seen:?}");
    assert!(seen.final_sigma_deg[0] < 0.3, "{seen:?}");
    // … while pitch and roll coast on the gyros, the 1σ growing (from 0.09° aided) and
    // covering the error.
    assert!(
        seen.final_sigma_deg[1] > 0.5 && seen.final_sigma_deg[2] > 0.5,
        "{seen:?}"
    );
    for i in 0..3 {
        assert!(seen.inside_3sigma[i] > 0.97, "axis {i}: {seen:?}");
    }
    // The mode says coasting (not aided) and the estimate names the aided axis.
    assert!(seen.modes.contains("coasting"), "{seen:?}");
    assert!(!seen.modes.contains("aided"), "{seen:?}");
    assert_eq!(seen.aided_at_end, [true, false, false]);
    assert_eq!(f.counters().gps_partial, seen.partial_accepted);
}

/// With the GPS slow-error states on (the full fixes' slow error, 0.3° over 60 s): a
/// heading fix does not carry it (`H_c = 0`), but moves the states through their
/// correlation with the attitude; the heading still holds yaw and every axis stays honest.
#[test]
fn a_heading_alone_holds_yaw_with_the_slow_error_states_too() {
    let cfg = Config {
        gps_slow_error: Some(glass_core::SlowErrorStates {
            sigma_rad: [0.3f64.to_radians(); 3],
            tau_secs: 60.0,
        }),
        ..Config::default()
    };
    let (seen, f) = fly_with(&cfg, 300.0, heading_only);
    assert!(seen.partial_accepted > 400, "{seen:?}");
    assert!(seen.worst_deg[0] < 0.6, "{seen:?}");
    for i in 0..3 {
        assert!(seen.inside_3sigma[i] > 0.97, "axis {i}: {seen:?}");
    }
    assert_eq!(seen.aided_at_end, [true, false, false]);
    assert!(
        f.slow_error_estimate()
            .unwrap()
            .iter()
            .all(|c| c.is_finite())
    );
}

#[test]
fn a_fore_aft_baseline_holds_yaw_and_pitch_roll_coasts() {
    let (seen, _) = fly(300.0, |truth, noise| {
        let (heading, elevation) = baseline_of(truth, [1.0, 0.0, 0.0]);
        BaselineFix {
            body: [1.0, 0.0, 0.0],
            heading_rad: heading + noise * SIGMA_DEG.to_radians(),
            elevation_rad: Some(elevation - noise * SIGMA_DEG.to_radians()),
            sigma_rad: Some([SIGMA_DEG.to_radians(); 2]),
            valid: true,
        }
    });
    assert!(
        seen.worst_deg[0] < 0.6 && seen.worst_deg[1] < 0.6,
        "{seen:?}"
    );
    assert!(seen.final_sigma_deg[1] < 0.15, "{seen:?}");
    // Roll is not measured; the turns make it partly observable through the kinematics, so
    // its 1σ grows less than with a heading alone, but stays well above the measured axes'.
    assert!(
        seen.final_sigma_deg[2] > 2.0 * seen.final_sigma_deg[1],
        "{seen:?}"
    );
    for i in 0..3 {
        assert!(seen.inside_3sigma[i] > 0.97, "axis {i}: {seen:?}");
    }
    assert_eq!(seen.aided_at_end, [true, true, false]);
}

#[test]
fn a_wingtip_baseline_holds_yaw_and_roll() {
    let (seen, _) = fly(300.0, |truth, noise| {
        let (heading, elevation) = baseline_of(truth, [0.0, 1.0, 0.0]);
        BaselineFix {
            body: [0.0, 1.0, 0.0],
            heading_rad: heading + noise * SIGMA_DEG.to_radians(),
            elevation_rad: Some(elevation + noise * SIGMA_DEG.to_radians()),
            sigma_rad: Some([SIGMA_DEG.to_radians(); 2]),
            valid: true,
        }
    });
    assert!(
        seen.worst_deg[0] < 0.6 && seen.worst_deg[2] < 0.6,
        "{seen:?}"
    );
    assert!(
        seen.final_sigma_deg[1] > 2.0 * seen.final_sigma_deg[2],
        "{seen:?}"
    );
    for i in 0..3 {
        assert!(seen.inside_3sigma[i] > 0.97, "axis {i}: {seen:?}");
    }
    assert_eq!(seen.aided_at_end, [true, false, true]);
}

#[test]
fn a_heading_cannot_align_the_filter_and_bad_ones_are_refused() {
    let mut f = Ahrs::new(Config::default()).unwrap();
    let heading = |deg: f64| BaselineFix {
        body: [1.0, 0.0, 0.0],
        heading_rad: deg.to_radians(),
        elevation_rad: None,
        sigma_rad: None,
        valid: true,
    };
    let mut t = 0u64;
    for _ in 0..20 {
        t += 50_000_000;
        f.propagate(t, &Vector3::zeros());
    }
    assert_eq!(
        f.correct_baseline(t, &heading(10.0)),
        Err(Rejection::NeedsFullAttitude)
    );
    assert_eq!(f.counters().gps_unusable, 1);
    assert_eq!(f.mode(), Mode::Aligning);
    f.correct(
        t,
        &GpsAttitude {
            attitude: Euler::from_degrees(10.0, 2.0, -3.0),
            valid: true,
            sigma_rad: None,
            slow_sigma_rad: None,
        },
    )
    .unwrap();
    // A heading 30° off is gated out; one that agrees is fused.
    t += 50_000_000;
    f.propagate(t, &Vector3::zeros());
    assert!(matches!(
        f.correct_baseline(t, &heading(40.0)),
        Err(Rejection::Gated { .. })
    ));
    assert!(matches!(
        f.correct_baseline(t, &heading(10.1)),
        Ok(Correction::Partial { .. })
    ));
    // Invalid, non-finite and near-vertical baselines are refused and counted.
    let mut bad = heading(10.0);
    bad.valid = false;
    assert_eq!(f.correct_baseline(t, &bad), Err(Rejection::Invalid));
    bad = heading(f64::NAN);
    assert_eq!(f.correct_baseline(t, &bad), Err(Rejection::NonFinite));
    bad = heading(10.0);
    bad.body = [0.0, 0.0, 1.0];
    assert_eq!(f.correct_baseline(t, &bad), Err(Rejection::Geometry));
    // The paper's filter takes full attitudes only.
    let mut paper = Ahrs::new(Config::paper(glass_core::NoiseModel::horizon())).unwrap();
    paper.propagate(t, &Vector3::zeros());
    assert_eq!(
        paper.correct_baseline(t, &heading(10.0)),
        Err(Rejection::Unsupported)
    );
}

/// A receiver that reports its own 1σ, twice the design's (and is that noisy): the filter
/// must still align (convergence is judged against the steady state for the fixes' own
/// noise), and its 1σ must stay honest.
#[test]
fn fixes_noisier_than_the_design_still_align_and_stay_honest() {
    let opts = SimOptions::new(Scenario::Flight, 6);
    let mut f = Ahrs::new(Config::default()).unwrap();
    let design = f.config().noise.gps_sigma_rad;
    let sigma = design.map(|s| 2.0 * s);
    let mut rng = glass_sim::rng::Rng::new(77);
    let mut truth = Euler::from_degrees(0.0, 0.0, 0.0);
    let (mut aided_at, mut inside, mut n) = (None, [0usize; 3], 0usize);
    Simulator::new(opts).unwrap().run(|t, ev| {
        let secs = t as f64 * 1e-9;
        match ev {
            SimEvent::Gyro(rate) => f.propagate(t, &rate),
            SimEvent::Gps(g) => {
                // Extra noise so the total is the reported 2σ: √(4 − 1) times the design's.
                let extra = design.map(|s| 3f64.sqrt() * s * rng.gaussian());
                let a = g.attitude;
                let noisy = Euler {
                    yaw_rad: a.yaw_rad + extra[0],
                    pitch_rad: a.pitch_rad + extra[1],
                    roll_rad: a.roll_rad + extra[2],
                };
                let _ = f.correct(
                    t,
                    &GpsAttitude {
                        attitude: noisy,
                        valid: g.valid,
                        sigma_rad: Some(sigma),
                        slow_sigma_rad: None,
                    },
                );
            }
            SimEvent::Truth { attitude, .. } => {
                truth = attitude;
                let e = f.estimate();
                if e.mode == Mode::Aided && aided_at.is_none() {
                    aided_at = Some(secs);
                }
                if secs > 400.0 {
                    let err = [
                        wrap_pi(e.attitude.yaw_rad - truth.yaw_rad),
                        e.attitude.pitch_rad - truth.pitch_rad,
                        wrap_pi(e.attitude.roll_rad - truth.roll_rad),
                    ];
                    for (k, c) in inside.iter_mut().enumerate() {
                        *c += usize::from(err[k].abs() <= e.sigma_rad[k]);
                    }
                    n += 1;
                }
            }
            SimEvent::Accel(_) | SimEvent::Temperature(_) | SimEvent::Fix(_) => {}
        }
    });
    let at = aided_at.expect("the filter never left aligning");
    assert!(at < 300.0, "aided only at {at} s");
    for (k, c) in inside.iter().enumerate() {
        let frac = *c as f64 / n as f64;
        assert!((0.55..0.85).contains(&frac), "axis {k}: {frac} inside 1σ");
    }
}

/// A fix whose innovation covariance cannot be inverted (a receiver's 1σ so large that its
/// variance is infinite) is refused and counted, never passed by a test ratio of 0.
#[test]
fn a_fix_that_cannot_be_weighed_is_refused_not_accepted() {
    let mut f = Ahrs::new(Config::default()).unwrap();
    let fix = |sigma: Option<[f64; 3]>| GpsAttitude {
        attitude: Euler::from_degrees(10.0, 2.0, -3.0),
        valid: true,
        sigma_rad: sigma,
        slow_sigma_rad: None,
    };
    let mut t = 0u64;
    f.propagate(t, &Vector3::zeros());
    f.correct(t, &fix(None)).unwrap();
    for _ in 0..4 {
        t += 50_000_000;
        f.propagate(t, &Vector3::zeros());
    }
    let before = *f.counters();
    let est = f.estimate();
    assert_eq!(
        f.correct(t, &fix(Some([1e200; 3]))),
        Err(Rejection::Singular)
    );
    assert_eq!(f.counters().gps_unusable, before.gps_unusable + 1);
    assert_eq!(f.counters().gps_accepted, before.gps_accepted);
    assert_eq!(f.estimate(), est, "a refused fix changes nothing");
    // An ordinary fix after it (the next one, 0.5 s later: one at the same instant is too
    // frequent) is fused as before.
    for _ in 0..10 {
        t += 50_000_000;
        f.propagate(t, &Vector3::zeros());
    }
    assert!(f.correct(t, &fix(None)).is_ok());
}
