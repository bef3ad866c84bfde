//! Scale-factor states (`Config::rate_map_states`, `--scale-states`): a MEMS gyro whose
//! axes read 1 % (1σ) off, flown through the aerobatic sequence (loop, aileron roll,
//! vertical up-line: rates of 60–180 °/s). Without the states the filter gates fixes,
//! resets and is too sure of itself; with them it learns each axis' scale factor, fuses
//! the fixes and stays honest. With the cross-axis states too (`--misalignment-states`) it
//! does as well on the same gyro (its couplings are 0, and the filter finds them near 0).
//! Without states, the motion noise (`Config::motion_noise`, the `mems` profile's 1 % of
//! the rotation) keeps the filter honest through the same errors. With the gyro triad
//! turned a degree or two against the GPS's body frame, the mounting states
//! (`--mounting-states`) learn the turn.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_ahrs::eval::{FusedRun, fuse_simulation};
use glass_core::{Config, CrossAxis, GyroProfile, RateMapStates};
use glass_sim::{GyroErrors, Scenario, SimOptions, Simulator};

fn options(seed: u64) -> SimOptions {
    let mut opts = SimOptions::new(Scenario::Aerobatic, seed);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gyro_errors = Some(GyroErrors::scale_only(0.01));
    opts
}

fn run(seed: u64, states: Option<RateMapStates>) -> FusedRun {
    run_with(seed, states, 0.0)
}

fn run_with(seed: u64, states: Option<RateMapStates>, motion_noise: f64) -> FusedRun {
    let cfg = Config {
        noise: GyroProfile::Mems.noise_model(),
        rate_map_states: states,
        motion_noise,
        ..Config::default()
    };
    fuse_simulation(&options(seed), cfg).unwrap()
}

fn fused_fraction(r: &FusedRun) -> f64 {
    let c = &r.counters;
    c.gps_accepted as f64 / (c.gps_accepted + c.gps_gated) as f64
}

#[test]
fn scale_states_learn_a_one_percent_scale_error_in_aerobatics() {
    for seed in [1, 2] {
        let truth = Simulator::new(options(seed))
            .unwrap()
            .drawn_gyro_errors()
            .unwrap()
            .rate_map;
        let without = run(seed, None);
        let with = run(seed, Some(RateMapStates::mems(CrossAxis::None)));
        let full = run(seed, Some(RateMapStates::mems(CrossAxis::Full)));
        let (rw, rs, rf) = (without.report(), with.report(), full.report());
        eprintln!(
            "seed {seed}: truth scale {:?}\n without: {:?} rms {:?} 1σ {:?}\n with: {:?} rms {:?} 1σ {:?} scale {:?}\n full: {:?} rms {:?} 1σ {:?} cross {:?}",
            [
                truth[(0, 0)] - 1.0,
                truth[(1, 1)] - 1.0,
                truth[(2, 2)] - 1.0
            ],
            without.counters,
            rw.aided.rms_deg,
            rw.within_1sigma,
            with.counters,
            rs.aided.rms_deg,
            rs.within_1sigma,
            with.last.unwrap().gyro_scale_error,
            full.counters,
            rf.aided.rms_deg,
            rf.within_1sigma,
            full.last.unwrap().gyro_cross_axis,
        );
        // What the states are for: the scale error alone makes the filter gate fixes.
        assert!(without.counters.gps_gated >= 30, "{:?}", without.counters);

        for (name, r, report) in [("scale", &with, &rs), ("misalignment", &full, &rf)] {
            assert!(fused_fraction(r) >= 0.95, "{name}: {:?}", r.counters);
            assert_eq!(r.counters.resets, 0, "{name}: {:?}", r.counters);
            let inside = report.within_1sigma;
            for frac in [inside.yaw, inside.pitch, inside.roll] {
                assert!(
                    (0.55..=0.85).contains(&frac),
                    "{name}: inside 1σ {inside:?}"
                );
            }
            let (a, b) = (report.aided.rms_deg, rw.aided.rms_deg);
            assert!(
                a.yaw < b.yaw && a.pitch < b.pitch && a.roll < b.roll,
                "{name}: rms {a:?} not below {b:?} without the states"
            );
            // Each scale factor learnt to a tenth of the 1 % error's 1σ.
            let est = r.last.unwrap().gyro_scale_error.unwrap();
            for i in 0..3 {
                let err = est[i] - (truth[(i, i)] - 1.0);
                assert!(err.abs() <= 0.001, "{name}: scale {est:?}, truth {truth}");
            }
        }
        // The couplings the gyro does not have are found near 0: within a fifth of their
        // 1 % prior (measured: 0.0011 at most, seeds 1 and 2; they show less than the
        // scale factors, which each turn about its own axis shows).
        let cross = full.last.unwrap().gyro_cross_axis.unwrap();
        assert!(cross.iter().all(|c| c.abs() <= 0.002), "cross {cross:?}");
    }
}

/// Honest over the gyros a 1 % model stands for: eight gyros (seeds), each axis' scale
/// error a draw of 1σ 1 %. A draw beyond 1σ is covered less (seed 2's yaw axis reads 1.6 %
/// off: 44 % inside), which is what a 1σ model means; the mean over the eight is what must
/// lie in 55–80 %, and no gyro may be far too sure of itself (under 40 %).
#[test]
fn motion_noise_keeps_the_filter_honest_through_scale_errors() {
    const SEEDS: u64 = 8;
    let mut sum = [0.0; 3];
    for seed in 1..=SEEDS {
        let without = run(seed, None);
        let r = run_with(seed, None, GyroProfile::Mems.motion_noise());
        let report = r.report();
        let inside = report.within_1sigma;
        eprintln!(
            "seed {seed}: {:?} rms {:?} 1σ {inside:?}; without: gated {} resets {}",
            r.counters, report.aided.rms_deg, without.counters.gps_gated, without.counters.resets
        );
        assert!(without.counters.gps_gated >= 30, "{:?}", without.counters);
        assert!(fused_fraction(&r) >= 0.95, "{:?}", r.counters);
        assert_eq!(r.counters.resets, 0, "{:?}", r.counters);
        for (k, frac) in [inside.yaw, inside.pitch, inside.roll]
            .into_iter()
            .enumerate()
        {
            assert!(frac >= 0.40, "seed {seed}: inside 1σ {inside:?}");
            sum[k] += frac;
        }
    }
    let mean = sum.map(|s| s / SEEDS as f64);
    eprintln!("mean inside 1σ {mean:?}");
    assert!(
        mean.iter().all(|m| (0.55..=0.80).contains(m)),
        "mean inside 1σ {mean:?}"
    );
}

/// Mounting states (`CrossAxis::Mounting`, `--mounting-states`): the same aerobatic
/// sequence with the 1 % scale errors and the gyro triad turned 2° about x, −1° about y
/// and 1.5° about z from the GPS attitude's body frame (a box bolted to a tray, its
/// antennas on the airframe). The scale states alone take the turn for cross-coupling
/// they do not have; the mounting states learn it and keep the filter honest.
#[test]
fn mounting_states_learn_how_the_gyro_is_turned_against_the_antennas() {
    const MOUNTING_DEG: [f64; 3] = [2.0, -1.0, 1.5];
    let turned = |seed: u64| {
        let mut o = options(seed);
        o.gyro_errors = Some(GyroErrors {
            mounting_deg: MOUNTING_DEG,
            ..GyroErrors::scale_only(0.01)
        });
        o
    };
    for seed in [1, 2] {
        let fused = |cross: CrossAxis| {
            let cfg = Config {
                noise: GyroProfile::Mems.noise_model(),
                rate_map_states: Some(RateMapStates::mems(cross)),
                ..Config::default()
            };
            fuse_simulation(&turned(seed), cfg).unwrap()
        };
        let scale = fused(CrossAxis::None);
        let mounting = fused(CrossAxis::Mounting);
        let (rs, rm) = (scale.report(), mounting.report());
        // The couplings `[xy, xz, yx, yz, zx, zy]`: δ = (yz, zx, xy), and yx = −xy …
        let c = mounting.last.unwrap().gyro_cross_axis.unwrap();
        let learnt = [c[3], c[4], c[0]].map(f64::to_degrees);
        eprintln!(
            "seed {seed}: scale states {:?} rms {:?} 1σ {:?}\n mounting states {:?} rms {:?} 1σ {:?} learnt {learnt:?}°",
            scale.counters,
            rs.aided.rms_deg,
            rs.within_1sigma,
            mounting.counters,
            rm.aided.rms_deg,
            rm.within_1sigma,
        );
        assert!(scale.last.unwrap().gyro_cross_axis.is_none());
        // What the states are for: the scale states alone reset again and again (9 and 10
        // times, measured) and are never `aided`.
        assert!(scale.counters.resets >= 5, "{:?}", scale.counters);
        assert!(fused_fraction(&mounting) >= 0.95, "{:?}", mounting.counters);
        assert_eq!(mounting.counters.resets, 0, "{:?}", mounting.counters);
        let inside = rm.within_1sigma;
        for frac in [inside.yaw, inside.pitch, inside.roll] {
            assert!((0.55..=0.85).contains(&frac), "inside 1σ {inside:?}");
        }
        // The 0.1° per axis (measured 0.03–0.06°).
        assert!(rm.aided.rms_deg.max() <= 0.1, "rms {:?}", rm.aided.rms_deg);
        // Each angle to 0.1° (measured: within 0.04°), the couplings a rotation's.
        for (got, want) in learnt.iter().zip(MOUNTING_DEG) {
            assert!((got - want).abs() <= 0.1, "learnt {learnt:?}°");
        }
        // Exactly: each angle's correction goes to both its couplings, one negated.
        let negated = |a: f64, b: f64| a.to_bits() == (-b).to_bits();
        assert!(
            negated(c[2], c[0]) && negated(c[1], c[4]) && negated(c[5], c[3]),
            "{c:?}"
        );
    }
}

/// The trim a `--mounting-states` run printed (`said`), in an aircraft file: the profile
/// alone then flies the turned gyro of `rec` about as well as the mounting states did.
fn fuse_with_the_trim_printed(dir: &std::path::Path, rec: &std::path::Path, said: &str) {
    // Measured 0.069 / 0.073 / 0.059° (the 1 % scale error left to the motion noise).
    let trim = said
        .split("[gyro] trim_deg, yaw / pitch / roll: ")
        .nth(1)
        .and_then(|rest| rest.split(')').next())
        .unwrap_or_else(|| panic!("no trim in {said}"));
    let aircraft = dir.join("aircraft.toml");
    std::fs::write(
        &aircraft,
        format!("[gyro]\ntrim_deg = [{}]\n", trim.replace(" / ", ", ")),
    )
    .unwrap();
    let (trimmed, said) = common::fused(
        dir,
        rec,
        &[
            "--profile",
            "mems",
            "--aircraft",
            aircraft.to_str().unwrap(),
        ],
    );
    println!("trimmed {trim}: rms {:?}; {said}", trimmed.aided.rms_deg);
    // `replay --text` with the same file flies the same turned gyro: it closes with fuse's
    // line, not the untrimmed pass's.
    let closing = |extra: &[&std::ffi::OsStr]| {
        let run = common::bin()
            .arg("replay")
            .arg(rec)
            .args(["--text", "--profile", "mems"])
            .args(extra)
            .output()
            .unwrap();
        common::ok(&run);
        let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
        stdout
            .trim_end()
            .lines()
            .last()
            .unwrap_or_default()
            .to_owned()
    };
    let replayed = closing(&["--aircraft".as_ref(), aircraft.as_os_str()]);
    assert_eq!(replayed, said.trim_end().lines().last().unwrap_or_default());
    assert_ne!(closing(&[]), replayed);
    assert!(!said.contains("mounting"), "{said}");
    assert!(
        trimmed.aided.rms_deg.max() <= 0.1,
        "{:?}",
        trimmed.aided.rms_deg
    );
}

/// `sim --scenario aerobatic --gyro mems` with `extra`, in a scratch folder.
fn aerobatic_mems(extra: &[&str]) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = common::scratch();
    let rec = dir.path().join("aerobatic.mcap");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "aerobatic", "--gyro", "mems"])
            .args(extra)
            .arg("-o")
            .arg(&rec)
            .output()
            .unwrap(),
    );
    (dir, rec)
}

/// The same through the command line: `sim --gyro-mounting-deg`, then `fuse --profile mems
/// --mounting-states`, which says what it learnt; and the options' refusals (with
/// `--motion-noise-own-axis`'s and `sim --gyro-asymmetry-pct`'s).
#[test]
fn fuse_with_mounting_states_says_how_the_gyro_is_mounted() {
    use common::bin;
    let (dir, rec) = aerobatic_mems(&[
        "--gyro-hz",
        "100",
        "--scale-error-pct",
        "1",
        "--gyro-mounting-deg",
        "2,-1,1.5",
    ]);
    let (without, said) = common::fused(dir.path(), &rec, &["--profile", "mems"]);
    assert!(!said.contains("mounting"), "{said}");
    let (with, said) = common::fused(
        dir.path(),
        &rec,
        &["--profile", "mems", "--mounting-states"],
    );
    let learnt = common::numbers_after(&said, "gyro mounting learnt ", '°');
    println!(
        "{said}\nwithout: rms {:?}; with: rms {:?}",
        without.aided.rms_deg, with.aided.rms_deg
    );
    // Measured: 2.03 / −1.03 / 1.52°; rms 0.24 / 0.12 / 0.20° → 0.07 / 0.04 / 0.06°.
    for (got, want) in learnt.iter().zip([2.0, -1.0, 1.5]) {
        assert!((got - want).abs() <= 0.1, "learnt {learnt:?}");
    }
    assert!(with.aided.rms_deg.max() <= 0.1, "{:?}", with.aided.rms_deg);
    assert!(without.aided.rms_deg.max() > 2.0 * with.aided.rms_deg.max());

    fuse_with_the_trim_printed(dir.path(), &rec, &said);

    for (cmd, args, says) in [
        (
            "fuse",
            vec!["--mounting-states", "--misalignment-states"],
            "cannot be used with",
        ),
        (
            "fuse",
            vec!["--mounting-states", "--paper"],
            "need the quaternion filter",
        ),
        (
            "sim",
            vec!["--gyro-mounting-deg", "1,2"],
            "takes three angles",
        ),
        ("sim", vec!["--gyro-mounting-deg", "11,0,0"], "within ±10°"),
        (
            "sim",
            vec!["--gyro-asymmetry-pct", "12"],
            "--gyro-asymmetry-pct must be from 0 to 10",
        ),
        (
            "fuse",
            vec!["--motion-noise-own-axis", "2", "--paper"],
            "needs the quaternion filter",
        ),
        (
            "fuse",
            vec!["--motion-noise-own-axis", "25"],
            "must be from 0 to 20 %",
        ),
    ] {
        let mut c = bin();
        c.arg(cmd);
        if cmd == "fuse" {
            c.arg(&rec);
        } else {
            c.args(["--scenario", "static", "--duration", "5"]);
        }
        c.args(&args);
        common::refused(
            c,
            &dir.path().join("never.mcap"),
            says,
            &format!("{cmd} {args:?}"),
        );
    }
}

/// `fuse --aircraft`, `replay --aircraft` and `render --aircraft` turn a recording of the units' own axes,
/// never one the box recorded: that one is in the aircraft's axes already (its `/imu/gyro`
/// says so), and is refused with an aircraft file, `fuse`'s output left as it was;
/// without one it fuses.
#[test]
fn fuse_replay_and_render_refuse_to_turn_the_box_s_own_recording_twice() {
    use common::{bin, ok};
    use glass_format::{GpsAttitudeMsg, GyroMsg, Message, Writer};
    let dir = common::scratch();
    let rec = dir.path().join("box.mcap");
    let mut w = Writer::create(&rec, &glass_format::convert::aircraft_axes_metadata()).unwrap();
    for k in 0..200u64 {
        let t = 1_000_000_000 + k * 10_000_000;
        w.write(
            t,
            &Message::Gyro(GyroMsg {
                p_dps: 0.1,
                q_dps: 0.0,
                r_dps: 0.0,
            }),
        )
        .unwrap();
        if k % 50 == 0 {
            w.write(
                t,
                &Message::GpsAttitude(GpsAttitudeMsg {
                    yaw_deg: 10.0,
                    pitch_deg: 2.0,
                    roll_deg: 0.0,
                    valid: true,
                    sigma_deg: None,
                    slow_sigma_deg: None,
                }),
            )
            .unwrap();
        }
    }
    w.finish().unwrap();
    let aircraft = dir.path().join("aircraft.toml");
    std::fs::write(&aircraft, "[gyro]\ntrim_deg = [1.0, 0.0, 0.0]\n").unwrap();
    let out = dir.path().join("fused.mcap");
    std::fs::write(&out, b"an earlier result").unwrap();
    // `fuse`; `replay` as a readout and as the player behind the window, the page and
    // GDL90; `render` a moment of it.
    let out_arg = out.to_str().unwrap();
    let png = dir.path().join("frame.png");
    let png_arg = png.to_str().unwrap();
    for how in [
        &["fuse", "-o", out_arg][..],
        &["replay", "--text"][..],
        &[
            "replay",
            "--headless",
            "--serve",
            "127.0.0.1:0",
            "--quit-after",
            "5",
        ][..],
        &["render", "--at", "1", "-o", png_arg][..],
    ] {
        let run = bin()
            .arg(how[0])
            .arg(&rec)
            .args(&how[1..])
            .arg("--aircraft")
            .arg(&aircraft)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{how:?}: {stderr}");
        assert!(
            stderr.contains("in the aircraft's axes already"),
            "{how:?}: {stderr}"
        );
    }
    assert_eq!(std::fs::read(&out).unwrap(), b"an earlier result");
    assert!(!png.exists());
    ok(&bin()
        .arg("replay")
        .arg(&rec)
        .arg("--text")
        .output()
        .unwrap());
    ok(&bin()
        .arg("fuse")
        .arg(&rec)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap());
    assert_ne!(std::fs::read(&out).unwrap(), b"an earlier result");
    // An aircraft file that is not one is said, and nothing written either.
    std::fs::write(&aircraft, "[gyro]\nx_axis = \"sideways\"\n").unwrap();
    let mut c = bin();
    c.arg("fuse").arg(&rec).arg("--aircraft").arg(&aircraft);
    common::refused(
        c,
        &dir.path().join("never.mcap"),
        "aircraft.toml",
        "a bad aircraft file",
    );
}

/// One `fuse` of a recording as the two tests below weigh it.
#[derive(Debug)]
struct Weighed {
    /// Fixes fused, gated out, resets.
    counts: (u64, u64, u64),
    /// Rotation error rms from the first fix, °.
    rms_deg: f64,
    /// Truth inside the 1σ, yaw / pitch / roll.
    inside: glass_ahrs::eval::Axes,
}

fn weighed(dir: &std::path::Path, rec: &std::path::Path, args: &[&str]) -> Weighed {
    let (report, said) = common::fused(dir, rec, args);
    Weighed {
        counts: common::fix_counts(&said),
        rms_deg: report.after_first_fix.rotation_rms_deg,
        inside: report.within_1sigma,
    }
}

/// `better` fuses ≥ 95 % of the fixes with no reset, gates under half as many as
/// `worse`, and its 1σ holds the truth 55–80 % of the time on every axis.
fn assert_honest_where(better: &Weighed, worse: &Weighed) {
    let (fused, gated, resets) = better.counts;
    assert!(fused as f64 >= 0.95 * (fused + gated) as f64, "{better:?}");
    assert_eq!(resets, 0, "{better:?}");
    assert!(worse.counts.1 > 2 * gated, "{worse:?} against {better:?}");
    let w = &better.inside;
    for (axis, inside) in [("yaw", w.yaw), ("pitch", w.pitch), ("roll", w.roll)] {
        assert!((0.55..=0.80).contains(&inside), "{axis}: {inside}");
    }
}

/// `--motion-noise-own-axis`: the motion noise's scale-factor part apart from its
/// cross-axis part. An aerobatic flight whose gyro's scale factors are off by draws of
/// 3 % (1σ), fused with the `mems` profile's 1 % for both and then with 3 % for the own
/// axis: the 1 % filter, not widening its covariance on the fixes' evidence, gates good
/// fixes (25 of 646 on this seed) and is far off between them; with the scale-factor
/// part its size, the fixes are fused, no reset, the error a third of it, and the 1σ
/// still honest. Both without the motion noise adapted per axis, which the comparison
/// is not about (with it, the own axis at 3 % resets once on this seed early in the
/// flight: 642 / 4 / 1, 0.150°). The profile alone as it comes (widening and adapting per
/// axis) gets most of the way there.
#[test]
fn the_motion_noise_s_scale_factor_part_apart_takes_a_gyro_whose_scales_are_off() {
    let (dir, rec) = aerobatic_mems(&["--seed", "1", "--scale-error-pct", "3"]);
    let one_factor = "--adaptive-motion-axes=false";
    let both = weighed(
        dir.path(),
        &rec,
        &["--profile", "mems", "--widen-on-evidence=false", one_factor],
    );
    let widened = weighed(dir.path(), &rec, &["--profile", "mems"]);
    let apart = weighed(
        dir.path(),
        &rec,
        &[
            "--profile",
            "mems",
            "--motion-noise-own-axis",
            "3",
            one_factor,
        ],
    );
    println!("1 % for both: {both:?}\nthe profile: {widened:?}\nown axis 3 %: {apart:?}");
    // Measured: (621, 25, 0), 0.507° → (642, 4, 0), 0.152°, inside 1σ 72 / 73 / 78 %;
    // the profile (643, 3, 0), 0.174°, 71 / 77 / 75 % (widening alone, before the per-axis
    // rule was its default: (642, 4, 0), 0.177°, 73 / 77 / 75 %).
    assert_honest_where(&apart, &both);
    assert!(
        apart.rms_deg < 0.5 * both.rms_deg,
        "{apart:?} against {both:?}"
    );
    assert_honest_where(&widened, &both);
    assert!(
        widened.rms_deg < 0.5 * both.rms_deg,
        "{widened:?} against {both:?}"
    );
}

/// With scale-factor states, `--motion-noise-own-axis` is what they cannot learn of the
/// scale: an aerobatic flight whose gyro reads 1 % (1σ) off in scale and 2 % (1σ) more of
/// its rate whichever way it turns (`sim --gyro-asymmetry-pct`, no linear map). The states
/// alone take the asymmetry for a scale error that keeps changing, gate fixes and reset;
/// with its 2 % as the states' residual they do neither, and the 1σ is honest.
#[test]
fn with_scale_states_the_own_axis_motion_noise_is_what_they_cannot_learn() {
    let (dir, rec) = aerobatic_mems(&[
        "--seed",
        "1",
        "--scale-error-pct",
        "1",
        "--gyro-asymmetry-pct",
        "2",
    ]);
    let states = weighed(dir.path(), &rec, &["--profile", "mems", "--scale-states"]);
    let residual = weighed(
        dir.path(),
        &rec,
        &[
            "--profile",
            "mems",
            "--scale-states",
            "--motion-noise-own-axis",
            "2",
        ],
    );
    println!("states alone: {states:?}\nwith the residual: {residual:?}");
    // Measured: (626, 22, 2), 0.369° → (644, 2, 0), 0.184°, inside 1σ 72 / 75 / 70 %.
    assert!(states.counts.2 > 0, "{states:?}");
    assert_honest_where(&residual, &states);
    assert!(
        residual.rms_deg < states.rms_deg,
        "{residual:?} against {states:?}"
    );
}
