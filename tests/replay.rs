//! Random access to the fused state of a long recording: after a seek anywhere, the state is
//! the one a straight pass from the start reaches, bit for bit, from a checkpoint and at
//! most one chunk of re-fusion.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_ahrs::replay::Replay;
use glass_ahrs::simulate::write_simulation;
use glass_core::{Ahrs, Config, Estimate};
use glass_format::Reader;
use glass_format::convert::feed;
use glass_sim::rng::Rng;
use glass_sim::{Scenario, SimOptions};
use std::time::Instant;

#[test]
fn a_seek_anywhere_in_a_long_flight_gives_the_straight_pass_state() {
    let scratch = tempfile::tempdir().unwrap();
    let path = scratch.path().join("outage-2h30.mcap");
    let mut opts = SimOptions::new(Scenario::Outage, 3);
    opts.duration_secs = Some(9000.0); // 2.5 hours
    opts.accel = false;
    write_simulation(&opts, &path).unwrap();

    let mut rng = Rng::new(8);
    let mut times: Vec<u64> = (0..40)
        .map(|_| (rng.uniform() * 9000e9) as u64)
        .chain([0, 1, 419_990_000_000, 8_999_999_000_000, u64::MAX / 2])
        .collect();
    times.sort_unstable();

    // The straight pass: every message from the start, the estimate noted at each time.
    let mut expected: Vec<Option<Estimate>> = Vec::new();
    let mut filter: Option<Ahrs> = None;
    let mut next = 0;
    for rec in Reader::open(&path).unwrap() {
        let rec = rec.unwrap();
        let t = rec.log_time_ns();
        while next < times.len() && times[next] < t {
            expected.push(filter.as_ref().map(Ahrs::estimate));
            next += 1;
        }
        let Ok(Some(msg)) = rec.decode() else {
            continue;
        };
        if filter.is_none() && matches!(msg, glass_format::Message::Gyro(_)) {
            filter = Some(Ahrs::new(Config::default()).unwrap());
        }
        if let Some(f) = &mut filter {
            feed(f, t, &msg);
        }
    }
    while next < times.len() {
        expected.push(filter.as_ref().map(Ahrs::estimate));
        next += 1;
    }

    let opened = Instant::now();
    let replay = Replay::open(&path, |_| Config::default()).unwrap();
    let open_ms = opened.elapsed().as_secs_f64() * 1e3;
    assert!(replay.warnings().is_empty(), "{:?}", replay.warnings());
    assert!(
        replay.checkpoints() > 20,
        "{} checkpoints",
        replay.checkpoints()
    );
    let mut worst_ms = 0.0f64;
    for (t, want) in times.iter().zip(&expected) {
        let start = Instant::now();
        let got = replay.state_at(*t).unwrap();
        worst_ms = worst_ms.max(start.elapsed().as_secs_f64() * 1e3);
        assert_eq!(got, *want, "at {t} ns");
    }
    assert!(
        expected.first().unwrap().is_none(),
        "nothing before the first sample"
    );
    assert!(expected.last().unwrap().is_some());
    println!(
        "2.5 h recording: open (one fusion pass) {open_ms:.0} ms, {} checkpoints, worst seek {worst_ms:.1} ms",
        replay.checkpoints()
    );
}

/// The browser's replay reads the recording from memory: the same states as from the file,
/// and the playback's controls act as the window's.
#[test]
fn a_recording_in_memory_replays_as_the_file_and_playback_follows_its_controls() {
    use glass_format::replay::{Control, Playback, fix_of};

    let scratch = tempfile::tempdir().unwrap();
    let path = scratch.path().join("flight.mcap");
    let opts = SimOptions::new(Scenario::Flight, 5);
    write_simulation(&opts, &path).unwrap();
    let bytes: std::sync::Arc<[u8]> = std::fs::read(&path).unwrap().into();

    let file = Replay::open(&path, |_| Config::default()).unwrap();
    let memory = Replay::from_bytes(std::path::Path::new("flight.mcap"), bytes.clone(), |_| {
        Config::default()
    })
    .unwrap();
    assert_eq!(file.span_ns(), memory.span_ns());
    let (start, end) = memory.span_ns().unwrap();
    for k in 0..=12 {
        let t = start + (end - start) / 12 * k;
        assert_eq!(
            file.state_at(t).unwrap(),
            memory.state_at(t).unwrap(),
            "at {t} ns"
        );
    }

    // The slip and load factor a seek shows are the last accelerometer sample's at or before
    // the playhead.
    let at_s = 300.3;
    let target = start + (at_s * 1e9) as u64;
    let mut last_accel = None;
    let mut last_fix = None;
    for rec in Reader::open(&path).unwrap() {
        let rec = rec.unwrap();
        if rec.log_time_ns() > target {
            break;
        }
        if let Ok(Some(m)) = rec.decode() {
            if let glass_format::Message::Accel(a) = &m {
                last_accel = Some((rec.log_time_ns(), *a));
            }
            last_fix = fix_of(rec.log_time_ns(), &m).or(last_fix);
        }
    }
    let (accel_ns, accel) = last_accel.expect("the simulation has an accelerometer");
    assert!(last_fix.is_some(), "and a GPS receiver's fixes");
    let mut play = Playback::new(memory).unwrap();
    play.advance(2.0);
    assert!(play.snapshot().playing);
    assert!((play.snapshot().position_secs() - 2.0).abs() < 1e-6);
    play.control(Control::Pause);
    play.control(Control::Seek(at_s));
    let snap = play.snapshot().clone();
    assert_eq!(snap.playhead_ns, target);
    let (t, r) = snap.accel.unwrap();
    assert_eq!(t, accel_ns);
    assert!(
        (f64::from(r.slip) + accel.y_mps2 / 9.806_65).abs() < 1e-6,
        "{r:?} {accel:?}"
    );
    assert!(
        (f64::from(r.load_g) + accel.z_mps2 / 9.806_65).abs() < 1e-6,
        "{r:?} {accel:?}"
    );
    // About 1 g in the demo's flight at that time, and fresh at the playhead.
    assert!((0.5..2.0).contains(&r.load_g), "{r:?}");
    assert_eq!(snap.accel_within(0.3), Some(r));
    // And so is the fix the display's GPS numbers come from.
    assert_eq!(snap.fix, last_fix);
    assert_eq!(snap.estimate, file.state_at(target).unwrap());
    // Paused: real time passes, the playhead holds.
    play.advance(5.0);
    assert_eq!(play.snapshot().playhead_ns, target);

    // GPS off: no fix reaches the filter, and it coasts; on again, it is aided.
    let fused = snap.counters.gps_accepted;
    play.control(Control::GpsOff(true));
    play.control(Control::Speed(16.0));
    play.control(Control::Play);
    for _ in 0..10 {
        play.advance(0.1);
    }
    let off = play.snapshot().clone();
    assert!(
        (off.position_secs() - at_s - 16.0).abs() < 1e-3,
        "{}",
        off.position_secs()
    );
    assert_eq!(off.counters.gps_accepted, fused);
    assert_eq!(off.estimate.unwrap().mode, glass_core::Mode::Coasting);
    // GPS off is about the attitude: the fixes go on.
    let (fix_ns, _) = off.fix.unwrap();
    assert!(
        off.playhead_ns - fix_ns <= 250_000_000,
        "a fix within the last 0.25 s"
    );
    play.control(Control::GpsOff(false));
    play.advance(0.5);
    let on = play.snapshot();
    assert!(on.counters.gps_accepted > fused);
    assert_eq!(on.estimate.unwrap().mode, glass_core::Mode::Aided);
    // To the end, and it stops there.
    play.advance(1000.0);
    assert!(!play.snapshot().playing);
    assert_eq!(play.snapshot().playhead_ns, end);
}

/// `replay --aircraft`: a recording of the units' own axes, every message turned by the
/// aircraft file before the filter and the display. A seek and the playback give the state
/// a straight pass over the turned messages reaches, bit for bit (not the unturned one),
/// and the slip and load factor shown are the turned accelerometer's.
#[test]
fn a_replay_turned_by_an_aircraft_file_seeks_and_plays_the_turned_messages() {
    use glass_ahrs::pass::turned;
    use glass_ahrs::sensor::mount::Aircraft;
    use glass_format::replay::{Control, Playback, Turn, accel_of};

    let scratch = tempfile::tempdir().unwrap();
    let path = scratch.path().join("units-own-axes.mcap");
    write_simulation(&SimOptions::new(Scenario::Flight, 7), &path).unwrap();
    let aircraft = Aircraft::parse(
        "[gyro]\ntrim_deg = [3.0, -2.0, 1.5]\n[antenna]\noffset_deg = [1.0, 0.5, -0.5]\n",
        "aircraft.toml",
    )
    .unwrap();
    let for_pass = aircraft.clone();
    let turn: Turn = std::sync::Arc::new(move |m| turned(&aircraft, m));

    let mut rng = Rng::new(9);
    let mut times: Vec<u64> = (0..12)
        .map(|_| 1_000_000_000 + (rng.uniform() * 1200e9) as u64)
        .collect();
    times.sort_unstable();
    let mut expected: Vec<Option<Estimate>> = Vec::new();
    let mut filter: Option<Ahrs> = None;
    let mut last_accel = None;
    let mut next = 0;
    let seek_s = 600.0;
    let mut accel_at_seek = None;
    let mut start = None;
    for rec in Reader::open(&path).unwrap() {
        let rec = rec.unwrap();
        let t = rec.log_time_ns();
        let t0 = *start.get_or_insert(t);
        while next < times.len() && times[next] < t {
            expected.push(filter.as_ref().map(Ahrs::estimate));
            next += 1;
        }
        if accel_at_seek.is_none() && t > t0 + (seek_s * 1e9) as u64 {
            accel_at_seek = Some(last_accel);
        }
        let Ok(Some(msg)) = rec.decode() else {
            continue;
        };
        let msg = turned(&for_pass, &msg);
        last_accel = accel_of(t, &msg).or(last_accel);
        if filter.is_none() && matches!(msg, glass_format::Message::Gyro(_)) {
            filter = Some(Ahrs::new(Config::default()).unwrap());
        }
        if let Some(f) = &mut filter {
            feed(f, t, &msg);
        }
    }
    assert_eq!(next, times.len());

    let replay = Replay::open_turned(&path, |_| Config::default(), Some(turn)).unwrap();
    let plain = Replay::open(&path, |_| Config::default()).unwrap();
    for (t, want) in times.iter().zip(&expected) {
        assert!(want.is_some());
        assert_eq!(replay.state_at(*t).unwrap(), *want, "at {t} ns");
    }
    let last = *times.last().unwrap();
    let (turned_at, plain_at) = (
        replay.state_at(last).unwrap().unwrap(),
        plain.state_at(last).unwrap().unwrap(),
    );
    assert_ne!(turned_at.attitude, plain_at.attitude, "the turn is applied");

    let mut play = Playback::new(replay).unwrap();
    play.control(Control::Pause);
    play.control(Control::Seek(seek_s));
    let snap = play.snapshot();
    let want_accel = accel_at_seek
        .unwrap()
        .expect("the simulation has an accelerometer");
    assert_eq!(snap.accel, Some(want_accel));
    let unturned = plain.resume_at(snap.playhead_ns).unwrap().accel.unwrap();
    assert_ne!(unturned.1, want_accel.1, "the accelerometer is turned too");
    // Playing on fuses the turned messages as the seek does.
    play.control(Control::Play);
    play.advance(20.0);
    let at = play.snapshot().playhead_ns;
    let replay_again = Replay::open_turned(
        &path,
        |_| Config::default(),
        Some(std::sync::Arc::new(move |m| turned(&for_pass, m))),
    )
    .unwrap();
    assert_eq!(play.snapshot().estimate, replay_again.state_at(at).unwrap());
}
