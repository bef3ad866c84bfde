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
