//! `/gps/fix` of `glass-ahrs sim`: the flight starts where it is told, and its fixes agree
//! with the attitude truth (no wind, no angle of attack: the velocity is along the nose).

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use common::{bin, ok, scratch};
use glass_core::{FixKind, wrap_deg};
use glass_format::{Message, Reader};
use std::path::Path;

struct Flight {
    /// `(t ns, fix)`.
    fixes: Vec<(u64, glass_core::GpsFix)>,
    /// `(t ns, [yaw, pitch, roll] °)`.
    truth: Vec<(u64, [f64; 3])>,
    locations: usize,
}

fn read(path: &Path) -> Flight {
    let mut f = Flight {
        fixes: Vec::new(),
        truth: Vec::new(),
        locations: 0,
    };
    for rec in Reader::open(path).unwrap() {
        let rec = rec.unwrap();
        let t = rec.log_time_ns();
        match rec.decode().unwrap() {
            Some(Message::GpsFix(m)) => f.fixes.push((t, m)),
            Some(Message::Truth(m)) => f.truth.push((t, [m.yaw_deg, m.pitch_deg, m.roll_deg])),
            None if rec.topic_name() == "/gps/location" => f.locations += 1,
            _ => {}
        }
    }
    f
}

#[test]
fn the_simulated_flight_starts_where_told_and_its_fixes_follow_the_truth() {
    let scratch = scratch();
    let out = scratch.path().join("sydney.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "flight", "--seed", "3", "-o"])
        .arg(&out)
        .args([
            "--start-lat",
            "-33.9461",
            "--start-lon",
            "151.1772",
            "--start-alt-m",
            "6",
        ])
        .output()
        .unwrap());
    let f = read(&out);
    // 5 Hz over the 20-minute flight.
    assert!(f.fixes.len() > 5800, "{} fixes", f.fixes.len());
    let with_position = f.fixes.iter().filter(|(_, x)| x.fix.has_position()).count();
    assert_eq!(
        f.locations, with_position,
        "a Foxglove location beside each fix with a position"
    );
    assert!(
        with_position < f.fixes.len(),
        "the dropout model drops some"
    );
    // On the runway at the start: within the receiver's error (1.5 m, 2.5 m 1σ) of it.
    let (_, first) = f
        .fixes
        .iter()
        .find(|(_, x)| x.fix == FixKind::ThreeD)
        .unwrap();
    let north_m = (first.lat_deg + 33.9461) * 111_000.0;
    let east_m = (first.lon_deg - 151.1772) * 111_000.0 * 33.9461f64.to_radians().cos();
    assert!(
        north_m.hypot(east_m) < 8.0,
        "{north_m} m N, {east_m} m E of the start"
    );
    assert!((first.alt_msl_m - 6.0).abs() < 10.0, "{}", first.alt_msl_m);
    // In flight the track is the true heading and the climb the speed times sin(pitch),
    // within the velocity noise (0.05 m/s horizontal, 0.1 m/s vertical).
    let mut compared = 0;
    for (t, fix) in &f.fixes {
        let Some(truth) = f.truth.iter().find(|(tt, _)| tt == t) else {
            continue;
        };
        if !fix.fix.has_position() || fix.ground_speed_mps < 30.0 {
            continue;
        }
        let [yaw, pitch, _] = truth.1;
        let track_error = wrap_deg(fix.track_deg - yaw).abs();
        assert!(
            track_error < 0.5,
            "t {t}: track {} vs heading {yaw}",
            fix.track_deg
        );
        let along = fix.ground_speed_mps / pitch.to_radians().cos();
        let climb = along * pitch.to_radians().sin();
        assert!(
            (fix.vertical_speed_mps - climb).abs() < 0.6,
            "t {t}: climb {} vs {climb}",
            fix.vertical_speed_mps
        );
        compared += 1;
    }
    assert!(compared > 1000, "{compared} fixes compared in flight");
    // The start moves nothing else: the same seed's truth as a flight from the default
    // start.
    let kpao = scratch.path().join("kpao.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "flight", "--seed", "3", "-o"])
        .arg(&kpao)
        .output()
        .unwrap());
    let k = read(&kpao);
    assert_eq!(k.truth.len(), f.truth.len());
    assert!(k.truth == f.truth, "the same truth, to the digit");
    assert!(
        (k.fixes[0].1.lat_deg - 37.4611).abs() < 1e-3,
        "KPAO by default"
    );
}

#[test]
fn a_start_off_the_map_is_refused_in_one_sentence() {
    let scratch = scratch();
    for (flag, value, says) in [
        ("--start-lat", "95", "latitude"),
        ("--start-lon", "-181", "longitude"),
        ("--start-alt-m", "20000", "altitude"),
    ] {
        let out = bin()
            .args(["sim", "--scenario", "static", "--duration", "10", "-o"])
            .arg(scratch.path().join("x.mcap"))
            .args([flag, value])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(says) && err.lines().count() == 1,
            "{flag}: {err}"
        );
        assert!(
            !scratch.path().join("x.mcap").exists(),
            "no file from a refused run"
        );
    }
}
