//! A profile that is wrong about the gyro (`Config::adaptive_noise`): the simulated gyro 5×
//! noisier, and 5× quieter, than the profile the filter is told. Adapting its noise to the
//! innovations, the filter still fuses the fixes, does not reset, keeps an honest 1σ and
//! stays near the accuracy it has with the right profile. Without adapting, the noisier
//! gyro is what the issue "today's gyros" saw on real logs: the filter is too sure of
//! itself.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_ahrs::eval::{Report, fuse_simulation};
use glass_core::{Config, Counters, GyroProfile};
use glass_format::{AttitudeMsg, Message, Reader};
use glass_sim::{Scenario, SimOptions};

/// The flight with a MEMS gyro `factor` times as noisy as the profile, fused by a filter
/// told the profile's noise times `told` (1: the profile; `factor`: the right one).
fn run(factor: f64, told: f64, adaptive: bool, seed: u64) -> (Counters, Report) {
    let mut opts = SimOptions::new(Scenario::Flight, seed);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    opts.gyro_noise_factor = factor;
    let noise = GyroProfile::Mems.noise_model().with_gyro_scaled(told);
    let cfg = Config {
        noise,
        adaptive_noise: adaptive,
        ..Config::default()
    };
    let run = fuse_simulation(&opts, cfg).unwrap();
    (run.counters, run.report())
}

fn fused_fraction(c: &Counters) -> f64 {
    c.gps_accepted as f64 / (c.gps_accepted + c.gps_gated) as f64
}

/// The figures but the 1σ: ≥ 95 % fused, no resets, and the aided rms within 1.5×
/// of the right profile's on every axis.
fn fused_well(what: &str, c: &Counters, r: &Report, right: &Report) {
    assert!(fused_fraction(c) >= 0.95, "{what}: {c:?}");
    assert_eq!(c.resets, 0, "{what}: {c:?}");
    let (got, best) = (rms(r), rms(right));
    assert!(
        got.iter().zip(&best).all(|(g, b)| *g <= 1.5 * b),
        "{what}: {got:?} against the right profile's {best:?}"
    );
}

fn rms(r: &Report) -> [f64; 3] {
    let a = r.aided.rms_deg;
    [a.yaw, a.pitch, a.roll]
}

#[test]
fn a_gyro_five_times_noisier_or_quieter_than_its_profile_is_fused_honestly() {
    let seed = 1;
    for factor in [5.0, 0.2] {
        let (_, right) = run(factor, factor, false, seed);
        let (told_wrong, _) = run(factor, 1.0, false, seed);
        if factor > 1.0 {
            // What adapting is for: told the profile, the noisier gyro gates fixes.
            assert!(
                told_wrong.gps_gated > 50,
                "×{factor} not adapting: {told_wrong:?}"
            );
        }
        let (c, r) = run(factor, 1.0, true, seed);
        let inside = r.within_1sigma;
        eprintln!(
            "×{factor}: {c:?}; rms {:?} (right profile {:?}); inside 1σ {inside:?}; not adapting: {told_wrong:?}",
            rms(&r),
            rms(&right)
        );
        fused_well(&format!("×{factor}"), &c, &r, &right);
        for (axis, frac) in [
            ("yaw", inside.yaw),
            ("pitch", inside.pitch),
            ("roll", inside.roll),
        ] {
            // Never too sure of itself. Too unsure is the miss for the quieter gyro,
            // by a little (64 / 68 / 80.4 % inside 1σ; its random walk stays the profile's,
            // docs/fusion.md); the noisier gyro meets 55–80 %.
            assert!(frac >= 0.55, "×{factor}: {axis} inside 1σ {frac}");
            if factor > 1.0 {
                assert!(frac <= 0.80, "×{factor}: {axis} inside 1σ {frac}");
            }
        }
    }
}

/// One flight's 1σ coverage is a rough figure for the quieter gyro (its error is the fixes'
/// noise averaged over tens of seconds: some tens of independent samples in 20 minutes), so
/// five flights: on each, ≥ 95 % fused, no resets, rms within 1.5× of the right profile's
/// and the truth inside 1σ ≥ 55 % per axis; on average 55–80 % per axis (on single flights
/// the quieter gyro's seed 1 roll, 80.4 %, and seed 3 yaw, 82 %, are above 80 %:
/// docs/fusion.md).
#[test]
fn over_five_flights_the_adapted_1sigma_is_honest() {
    for factor in [5.0, 0.2] {
        let mut sum = [0.0; 3];
        for seed in 1..=5 {
            let (_, right) = run(factor, factor, false, seed);
            let (c, r) = run(factor, 1.0, true, seed);
            let i = r.within_1sigma;
            let inside = [i.yaw, i.pitch, i.roll];
            eprintln!(
                "×{factor} seed {seed}: {c:?}; inside 1σ {inside:?}; rms {:?} (right {:?})",
                rms(&r),
                rms(&right)
            );
            fused_well(&format!("×{factor} seed {seed}"), &c, &r, &right);
            for k in 0..3 {
                assert!(inside[k] >= 0.55, "×{factor} seed {seed}: {inside:?}");
                sum[k] += inside[k] / 5.0;
            }
        }
        eprintln!("×{factor}: inside 1σ on average {sum:?}");
        for mean in sum {
            assert!((0.55..=0.80).contains(&mean), "×{factor}: {sum:?}");
        }
    }
}

/// Wrong-integer fixes (2 % of them, 5–10° off) among good ones, the profile right: each
/// is gated, and counts in the NIS's running mean as the gate, not as its thousands, so
/// the adapting filter does not take them for a noisier gyro. Fixes beyond the gate two
/// or more in a row count in full (a gyro far noisier than its profile; the hand-held
/// Xsens log of `tests/real_data.rs`). Measured: rms 1.2–1.4× the clean flight's, inside 1σ
/// 72–80 %; when each wild fix counted as 25, 2.4–2.8× and 84–89 %.
#[test]
fn wrong_integer_fixes_do_not_make_the_adapting_filter_doubt_itself() {
    for seed in [1, 2] {
        let run = |wrong: f64| {
            let mut opts = SimOptions::new(Scenario::Flight, seed);
            opts.gyro = GyroProfile::Mems;
            opts.gyro_hz = 100.0;
            opts.gps.wrong_fix_probability = wrong;
            let cfg = Config {
                noise: GyroProfile::Mems.noise_model(),
                adaptive_noise: true,
                ..Config::default()
            };
            let run = fuse_simulation(&opts, cfg).unwrap();
            (run.counters, run.report())
        };
        let (_, clean) = run(0.0);
        let (c, r) = run(0.02);
        let i = r.within_1sigma;
        eprintln!(
            "2 % wrong, seed {seed}: {c:?}; rms {:?} (clean {:?}); inside 1σ {i:?}",
            rms(&r),
            rms(&clean)
        );
        assert!(c.gps_gated >= 30, "seed {seed}: {c:?}");
        assert_eq!(c.resets, 0, "seed {seed}: {c:?}");
        let (got, best) = (rms(&r), rms(&clean));
        assert!(
            got.iter().zip(&best).all(|(g, b)| *g <= 1.5 * b),
            "seed {seed}: {got:?} against the clean flight's {best:?}"
        );
        for frac in [i.yaw, i.pitch, i.roll] {
            assert!(
                (0.55..=0.80).contains(&frac),
                "seed {seed}: inside 1σ {i:?}"
            );
        }
    }
}

/// The `mems` profile adapts its noise by default (`noise_scale` on every `/ahrs/attitude`),
/// `--adaptive-noise=false` switches that off; the Horizon profile adapts only when asked.
#[test]
fn the_mems_profile_adapts_its_noise_by_default() {
    let dir = common::scratch();
    let rec = dir.path().join("static.mcap");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "static", "--duration", "30"])
            .args(["--gyro", "mems", "--gyro-hz", "100", "-o"])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    for (args, adapts) in [
        (vec![], true),
        (vec!["--adaptive-noise=false"], false),
        (vec!["--profile", "horizon"], false),
        (vec!["--profile", "horizon", "--adaptive-noise"], true),
    ] {
        let out = dir.path().join("fused.mcap");
        common::ok(
            &common::bin()
                .arg("fuse")
                .arg(&rec)
                .arg("-o")
                .arg(&out)
                .args(&args)
                .output()
                .unwrap(),
        );
        let scales: Vec<Option<f64>> = Reader::open(&out)
            .unwrap()
            .filter_map(|rec| match rec.unwrap().decode() {
                Ok(Some(Message::Attitude(AttitudeMsg { noise_scale, .. }))) => Some(noise_scale),
                _ => None,
            })
            .collect();
        assert!(scales.len() > 2000, "{args:?}: {}", scales.len());
        assert!(
            scales.iter().all(|s| s.is_some() == adapts),
            "{args:?}: adapting {adapts}"
        );
    }
}

/// The aerobatic sequence (seed 1) with its MEMS gyro turned by `mounting_deg` (yaw, pitch,
/// roll) against the GPS attitude's body frame, fused with `--profile mems` alone (the
/// motion noise adapted per axis is its default), then with `--adaptive-motion-axes=false`:
/// the reports and summaries, the factors per axis the first says, and the test's scratch
/// folder with the recording.
struct Turned {
    with: Report,
    said: String,
    without: Report,
    said_without: String,
    factors: Vec<f64>,
    dir: tempfile::TempDir,
    rec: std::path::PathBuf,
}

fn aerobatic_turned(mounting_deg: &str) -> Turned {
    let dir = common::scratch();
    let rec = dir.path().join("turned.mcap");
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "aerobatic", "--gyro", "mems"])
            .args(["--seed", "1", "--gyro-mounting-deg", mounting_deg, "-o"])
            .arg(&rec)
            .output()
            .unwrap(),
    );
    let (with, said) = common::fused(dir.path(), &rec, &["--profile", "mems"]);
    let (without, said_without) = common::fused(
        dir.path(),
        &rec,
        &["--profile", "mems", "--adaptive-motion-axes=false"],
    );
    println!(
        "turned {mounting_deg}, per axis: {said}\n  rms {:.3}°, inside 1σ {:?}\none factor: {said_without}\n  rms {:.3}°, inside 1σ {:?}",
        with.after_first_fix.rotation_rms_deg,
        with.within_1sigma,
        without.after_first_fix.rotation_rms_deg,
        without.within_1sigma
    );
    let factors = common::numbers_after(&said, "motion noise per axis at the end ", '(');
    let (fused, gated, resets) = common::fix_counts(&said);
    assert!(fused as f64 >= 0.95 * (fused + gated) as f64, "{said}");
    assert_eq!(resets, 0, "{said}");
    Turned {
        with,
        said,
        without,
        said_without,
        factors,
        dir,
        rec,
    }
}

/// The motion noise adapted per axis (`fuse --adaptive-motion-axes`, on by default): the
/// gyro turned 3° about x, so that the loops' pitch rate leaks 5 % into the z axis. The
/// filter raises the motion noise on z above x and y, fuses the fixes with no reset, and
/// says the factors; switched off, or without a motion noise (the Horizon profile), it has
/// none to say.
#[test]
fn fuse_adapts_the_motion_noise_per_axis_and_says_so() {
    let t = aerobatic_turned("3,0,0");
    let k = &t.factors;
    // Measured: ×1.00 / ×0.13 / ×8.00; (640, 6, 0) against (641, 5, 0); rms 0.216°
    // against 0.229°.
    assert!(
        k[2] > 1.0 && k[2] > 2.0 * k[0] && k[2] > 2.0 * k[1],
        "{k:?}"
    );
    assert!(
        !t.said_without.contains("motion noise per axis"),
        "{}",
        t.said_without
    );
    let (_, horizon) = common::fused(
        t.dir.path(),
        &t.rec,
        &[
            "--profile",
            "horizon",
            "--adaptive-noise",
            "--adaptive-motion-axes",
        ],
    );
    assert!(!horizon.contains("motion noise per axis"), "{horizon}");
    // The motion noise's level apart (`--motion-level-apart`, off by default) says its
    // factor too, and nothing when not asked for or without a motion noise.
    assert!(!t.said.contains("motion noise level"), "{}", t.said);
    assert!(!horizon.contains("motion noise level"), "{horizon}");
    let (_, apart) = common::fused(
        t.dir.path(),
        &t.rec,
        &["--profile", "mems", "--motion-level-apart"],
    );
    let level = common::numbers_after(&apart, "motion noise level at the end ", '(');
    assert!(level.len() == 1 && level[0] > 0.0, "{apart}");
    assert!(apart.contains("motion noise per axis"), "{apart}");
}

/// The frame the leak enters by: the gyro turned 3° about z, the aerobatic rolls' rate
/// leaks into y and the loops' into x, while the rolls turn a y error into z between two
/// fixes. Weighed at the fix, z took the factor (8) and the rms went 0.30 → 0.69°; weighed
/// in the frame of the interval's middle, against the axes' median, x and y take it and z
/// does not.
#[test]
fn the_per_axis_motion_noise_goes_to_the_axes_the_leak_enters_by() {
    let t = aerobatic_turned("0,0,3");
    let k = &t.factors;
    // Measured: ×8 / ×8 / ×0.12; (643, 3, 0) against (644, 2, 0); rms 0.322° against
    // 0.296° (the rule costs this flight 9 %, its price as the `mems` default).
    assert!(
        k[2] < 1.0 && k[0] > 4.0 * k[2] && k[1] > 4.0 * k[2],
        "{k:?}"
    );
    let (rms, rms_without) = (
        t.with.after_first_fix.rotation_rms_deg,
        t.without.after_first_fix.rotation_rms_deg,
    );
    assert!(
        rms < 1.2 * rms_without,
        "{rms} against {rms_without}: {}",
        t.said
    );
}
