//! A GPS attitude that reaches the box late (the MEMS profile): the simulator delays its fixes
//! (`sim --gps-delay-ms`), `delay` measures the delay from the gyro, and the filter told
//! it (`--gps-delay-ms`) fuses every fix with no reset; an error of 20 ms in it costs no
//! fix after the outage. Without it, the same flight gates fixes and resets.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_ahrs::delay::estimate_file;
use glass_ahrs::eval;
use glass_ahrs::pass::fuse;
use glass_ahrs::simulate::write_simulation;
use glass_core::{Counters, FilterOptions, GyroProfile};
use glass_sim::{Scenario, SimOptions};
use std::path::Path;

/// The outage flight (20 minutes, GPS off from 420 s to 720 s), a 100 Hz MEMS gyro (the
/// recording names its profile, which `fuse` then uses), its fixes `delay_ms` late.
fn flight(dir: &Path, delay_ms: f64) -> std::path::PathBuf {
    let path = dir.join(format!("delayed-{delay_ms}.mcap"));
    let mut opts = SimOptions::new(Scenario::Outage, 3);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gps.delay_secs = delay_ms * 1e-3;
    write_simulation(&opts, &path).unwrap();
    path
}

/// Fused with the filter told `told_ms` (and, with `helped`, estimating it from there and
/// adapting its noise, as the `mems` profile does by default; without, neither): its
/// counters and its aided rms per axis.
fn fused(dir: &Path, input: &Path, told_ms: f64, helped: bool) -> (Counters, [f64; 3]) {
    let out = dir.join(format!("fused-{told_ms}-{helped}.mcap"));
    let options = FilterOptions {
        gps_delay_secs: told_ms * 1e-3,
        estimate_delay: Some(helped),
        adaptive_noise: (!helped).then_some(false),
        ..FilterOptions::default()
    };
    let summary = fuse(input, &out, &options, |w| panic!("{w}"), |_| {}).unwrap();
    let r = eval::load(&out, 0.01, |w| panic!("{w}")).unwrap();
    let rms = r.aided.rms_deg;
    (summary.counters, [rms.yaw, rms.pitch, rms.roll])
}

fn fused_fraction(c: &Counters) -> f64 {
    c.gps_accepted as f64 / (c.gps_accepted + c.gps_gated + c.gps_stale) as f64
}

#[test]
fn a_late_gps_is_measured_to_within_10_ms_and_then_fused_whole() {
    let dir = common::scratch();
    let mut told_yaw_rms = 0.0;
    for delay_ms in [60.0, 150.0] {
        let input = flight(dir.path(), delay_ms);
        let found = estimate_file(&input, |w| panic!("{w}")).unwrap();
        assert!(
            (found.delay_ms - delay_ms).abs() <= 10.0,
            "{delay_ms} ms delay measured as {found:?}"
        );
        assert!(found.rms_at_delay_deg < found.rms_at_zero_deg);

        let (c, rms) = fused(dir.path(), &input, found.delay_ms, true);
        eprintln!("{delay_ms} ms: found {found:?}; told it, {c:?}, rms {rms:?}");
        assert!(fused_fraction(&c) >= 0.95, "{delay_ms} ms, told: {c:?}");
        assert_eq!(c.resets, 0, "{delay_ms} ms, told: {c:?}");
        assert!(
            rms.iter().all(|x| *x <= 0.1),
            "{delay_ms} ms, told: {rms:?}"
        );
        told_yaw_rms = rms[0];

        // Told 20 ms wrong, either way: still every fix after the outage, no reset.
        for wrong in [-20.0, 20.0] {
            let (c, rms) = fused(dir.path(), &input, delay_ms + wrong, true);
            eprintln!("{delay_ms} ms told {wrong} off: {c:?}, rms {rms:?}");
            assert!(
                fused_fraction(&c) >= 0.95,
                "{delay_ms} ms told {wrong} off: {c:?}"
            );
            assert_eq!(c.resets, 0, "{delay_ms} ms told {wrong} off: {c:?}");
            assert!(
                rms.iter().all(|x| *x <= 0.15),
                "{delay_ms} ms told {wrong} off: {rms:?}"
            );
        }
    }
    // Not told at all, neither estimating nor adapting, the 150 ms flight: what the delay
    // alone does.
    let input = flight(dir.path(), 150.0);
    let (c, rms) = fused(dir.path(), &input, 0.0, false);
    eprintln!("150 ms not told: {c:?}, rms {rms:?}");
    assert!(c.gps_gated > 20 && c.resets > 0, "{c:?}");
    assert!(
        rms[0] > 2.0 * told_yaw_rms,
        "{rms:?} against {told_yaw_rms} told"
    );
}

/// The `mems` profile's default `--estimate-delay`: the filter, told nothing, finds the
/// delay from its own fixes and gyro while it flies, and weighs the fixes with it: within
/// 10 ms, ≥ 95 % fused, no reset and ≤ 0.1° rms per axis.
#[test]
fn the_filter_finds_the_delay_itself_while_it_flies() {
    let dir = common::scratch();
    for delay_ms in [60.0, 150.0] {
        let input = flight(dir.path(), delay_ms);
        let out = dir.path().join(format!("estimated-{delay_ms}.mcap"));
        // The recording names the `mems` profile, which estimates the delay by default.
        let options = FilterOptions::default();
        let summary = fuse(&input, &out, &options, |w| panic!("{w}"), |_| {}).unwrap();
        let r = eval::load(&out, 0.01, |w| panic!("{w}")).unwrap();
        let rms = r.aided.rms_deg;
        let c = summary.counters;
        let (found, sigma) = summary.delay_estimate.flatten().unwrap();
        eprintln!(
            "{delay_ms} ms, estimated online {:.1} ± {:.1} ms: {c:?}, rms {:.3} / {:.3} / {:.3}",
            found * 1e3,
            sigma * 1e3,
            rms.yaw,
            rms.pitch,
            rms.roll
        );
        assert!(
            (found * 1e3 - delay_ms).abs() <= 10.0,
            "{delay_ms}: {found}"
        );
        assert!(fused_fraction(&c) >= 0.95, "{delay_ms} ms: {c:?}");
        assert_eq!(c.resets, 0, "{delay_ms} ms: {c:?}");
        // The issue's ≤ 0.1° per axis, told nothing.
        assert!(
            [rms.yaw, rms.pitch, rms.roll].iter().all(|x| *x <= 0.1),
            "{delay_ms} ms: {rms:?}"
        );
    }
}

/// A gyro later than the fixes (its digital filter's group delay, its transport; BROAD's
/// IMU is about 2 ms behind its optical truth): the delay is negative. The aerobatic
/// sequence's gyro samples stamped 30 ms late: `delay` finds −30 ms, and the filter told it
/// fuses every fix, extrapolating the attitude to the instant each fix describes. Its
/// estimate is then carried forward by the gyro's lag, which the negative delay shows: at
/// each sample's stamp it is the attitude of that instant, not of 30 ms earlier.
#[test]
fn a_gyro_later_than_the_fixes_is_a_negative_delay_and_fused_whole() {
    use glass_core::{Ahrs, Config, Euler};
    use glass_sim::{SimEvent, Simulator};
    use std::collections::HashMap;
    let mut opts = SimOptions::new(Scenario::Aerobatic, 5);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.truth_hz = 100.0;
    let lag_ns = 30_000_000;
    let mut events = Vec::new();
    let mut truth: HashMap<u64, Euler> = HashMap::new();
    Simulator::new(opts).unwrap().run(|t, ev| match ev {
        SimEvent::Gyro(rate) => events.push((t + lag_ns, Some(rate), None)),
        SimEvent::Gps(epoch) if epoch.valid => {
            events.push((t, None, Some(glass_ahrs::convert::sim_gps_fix(&epoch))));
        }
        SimEvent::Truth { attitude, .. } => {
            truth.insert(t, attitude);
        }
        _ => {}
    });
    // In order of arrival; at one instant the gyro sample first, as the simulator gives.
    events.sort_by_key(|e| (e.0, e.1.is_none()));
    let gyro: Vec<_> = events.iter().filter_map(|e| Some((e.0, e.1?))).collect();
    let fixes: Vec<_> = events
        .iter()
        .filter_map(|e| Some((e.0, e.2?.attitude)))
        .collect();
    let found = glass_ahrs::delay::estimate(&gyro, &fixes).unwrap();
    assert!((found.delay_ms + 30.0).abs() <= 10.0, "{found:?}");
    for (told_ms, at_least) in [(found.delay_ms, 0.95), (0.0, 0.0)] {
        let mut filter = Ahrs::new(Config {
            noise: GyroProfile::Mems.noise_model(),
            gps_delay_secs: told_ms * 1e-3,
            ..Config::default()
        })
        .unwrap();
        // Squared rotation error of each aided sample after the first minute against the
        // truth at its stamp, and against the truth of 30 ms before it.
        let (mut now_sq, mut then_sq, mut n) = (0.0, 0.0, 0.0);
        for (t, rate, fix) in &events {
            match (rate, fix) {
                (Some(rate), _) => {
                    filter.propagate(*t, rate);
                    let e = filter.estimate();
                    if *t < 60_000_000_000 || e.mode != glass_core::Mode::Aided {
                        continue;
                    }
                    let q = e.attitude.to_quaternion();
                    let (Some(now), Some(then)) = (truth.get(t), truth.get(&(t - lag_ns))) else {
                        continue;
                    };
                    now_sq += q.angle_to(&now.to_quaternion()).to_degrees().powi(2);
                    then_sq += q.angle_to(&then.to_quaternion()).to_degrees().powi(2);
                    n += 1.0;
                }
                (None, Some(fix)) => {
                    let _ = filter.correct(*t, fix);
                }
                _ => {}
            }
        }
        let c = *filter.counters();
        let (now_rms, then_rms) = ((now_sq / n).sqrt(), (then_sq / n).sqrt());
        eprintln!(
            "gyro 30 ms late, told {told_ms:.1} ms: {c:?}; {n} aided samples, rms against the truth at their stamp {now_rms:.3}°, 30 ms before {then_rms:.3}°"
        );
        assert!(fused_fraction(&c) >= at_least, "told {told_ms}: {c:?}");
        if at_least > 0.0 {
            assert_eq!(c.resets, 0, "told {told_ms}: {c:?}");
            // Carried forward: the attitude of its stamp, not the gyro's late one.
            assert!(n > 10_000.0, "{n} aided samples");
            assert!(
                now_rms < 0.25 * then_rms && now_rms < 0.5,
                "at the stamp {now_rms}°, 30 ms before {then_rms}°"
            );
        } else {
            // Not told: what the lag alone does.
            assert!(c.gps_gated > 20, "not told: {c:?}");
        }
    }
}

/// At rest nothing turns: there is no delay to find, and `delay` says so.
#[test]
fn a_recording_without_turns_gives_no_delay_but_a_reason() {
    let dir = common::scratch();
    let path = dir.path().join("static.mcap");
    let mut opts = SimOptions::new(Scenario::Static, 1);
    opts.duration_secs = Some(120.0);
    write_simulation(&opts, &path).unwrap();
    let e = estimate_file(&path, |w| panic!("{w}")).unwrap_err();
    assert!(e.to_string().contains("turned too little"), "{e}");
}

/// The commands: `sim --gps-delay-ms` then `delay` prints the value to give; a delay out of
/// range is refused with a sentence naming the option, and writes nothing.
#[test]
fn the_commands_measure_and_refuse_what_is_out_of_range() {
    let dir = common::scratch();
    let rec = dir.path().join("late.mcap");
    common::ok(
        &common::bin()
            .args([
                "sim",
                "--scenario",
                "flight",
                "--seed",
                "4",
                "--gyro-hz",
                "100",
            ])
            .args(["--gps-delay-ms", "80", "-o"])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let out = common::ok(&common::bin().arg("delay").arg(&rec).output().unwrap());
    let ms: f64 = out
        .split_once("GPS attitude delay: ")
        .and_then(|(_, rest)| rest.split_once(" ms"))
        .map_or_else(|| panic!("{out}"), |(v, _)| v.parse().unwrap());
    assert!((ms - 80.0).abs() <= 10.0, "{out}");
    assert!(out.contains("--gps-delay-ms"), "{out}");
    // `fuse` estimates the delay when asked (the Horizon recording does not by default)
    // and says what it found; `--estimate-delay=false` switches it off.
    for (flag, says) in [
        (None, false),
        (Some("--estimate-delay"), true),
        (Some("--estimate-delay=false"), false),
    ] {
        let mut cmd = common::bin();
        cmd.arg("fuse")
            .arg(&rec)
            .arg("-o")
            .arg(dir.path().join("fused.mcap"));
        cmd.args(flag);
        let run = cmd.output().unwrap();
        assert!(run.status.success(), "{flag:?}");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(stderr.contains("GPS delay"), says, "{flag:?}: {stderr}");
    }
    for (args, says) in [
        (
            vec!["sim", "--scenario", "flight", "--gps-delay-ms", "1500"],
            "the GPS delay must be from 0 to 1000 ms",
        ),
        (
            vec!["fuse", "--gps-delay-ms", "500"],
            "--gps-delay-ms must be from -100 to 400",
        ),
        (
            vec!["fuse", "--gps-delay-ms", "-150"],
            "--gps-delay-ms must be from -100 to 400",
        ),
        (
            vec!["fuse", "--gyro-lag-ms", "-1"],
            "--gyro-lag-ms must be from 0 to 100",
        ),
        (
            vec!["fuse", "--gyro-lag-ms", "101"],
            "--gyro-lag-ms must be from 0 to 100",
        ),
    ] {
        let mut cmd = common::bin();
        cmd.args(&args);
        if args[0] == "fuse" {
            cmd.arg(&rec);
        }
        common::refused(
            cmd,
            &dir.path().join("never.mcap"),
            says,
            &format!("{args:?}"),
        );
    }
}
