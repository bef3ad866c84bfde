//! The live session end to end without ports: a simulated flight encoded as the bytes a
//! mounted gyro unit (`$GYRO`) and antenna array (`$PASHR`) would send, fed to
//! `sensor::live::Session`. The mounting file must undo the mounting, and a mounting file
//! that contradicts the data must be reported; a late receiver's delay is found and said.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_ahrs::sensor::framing::nmea_line;
use glass_ahrs::sensor::live::Session;
use glass_ahrs::sensor::mount::Aircraft;
use glass_core::{Config, Euler, Mode};
use glass_sim::{Scenario, SimEvent, SimOptions, Simulator};

/// How the unit and array really sit (what the bytes are made with).
const REAL: &str = "[gyro]\nx_axis = \"right\"\ny_axis = \"aft\"\ntrim_deg = [0.0, 1.5, -2.0]\n\
                    [antenna]\noffset_deg = [30.0, 2.0, -1.0]\n";

struct Outcome {
    worst_deg: f64,
    mode_at_end: Mode,
    warnings: Vec<String>,
}

/// Flies the flight scenario with sensors mounted as `REAL`, decoded with `told` as the
/// aircraft file.
fn fly(real: &str, told: &str) -> Outcome {
    let real = Aircraft::parse(real, "real").unwrap();
    let told = Aircraft::parse(told, "told").unwrap();
    let gyro_from_body = real.body_from_gyro().inverse();
    let body_from_array = real.body_from_array();
    let mut session = fake_port_session(told);
    session.on_connected(0, 0).unwrap();
    let mut truth = Euler::from_degrees(0.0, 0.0, 0.0);
    let mut worst = 0.0f64;
    let opts = SimOptions::new(Scenario::Flight, 2);
    Simulator::new(opts).unwrap().run(|t, ev| {
        let secs = t as f64 * 1e-9;
        if secs > 700.0 {
            return;
        }
        match ev {
            SimEvent::Gyro(rate) => {
                let s = gyro_from_body * rate;
                let line = nmea_line(&format!(
                    "GYRO,{},{:.6},{:.6},{:.6}",
                    t / 1000,
                    s.x.to_degrees(),
                    s.y.to_degrees(),
                    s.z.to_degrees()
                ));
                session.on_bytes(0, t, line.as_bytes()).unwrap();
            }
            SimEvent::Gps(g) => {
                // The array's attitude: the aircraft's, turned by the array's offset.
                let nav_from_array = g.attitude.to_quaternion() * body_from_array;
                let a = Euler::from_quaternion(&nav_from_array).to_degrees_normalized();
                let line = nmea_line(&format!(
                    "PASHR,120000.000,{:.3},T,{:+.3},{:+.3},+0.00,0.150,0.100,0.200,{},1",
                    a[0],
                    a[2],
                    a[1],
                    u8::from(g.valid)
                ));
                session.on_bytes(0, t, line.as_bytes()).unwrap();
            }
            SimEvent::Truth { attitude, .. } => {
                truth = attitude;
                if secs > 300.0 {
                    let e = session.snapshot(t).estimate.unwrap();
                    let q = e.attitude.to_quaternion().inverse() * truth.to_quaternion();
                    worst = worst.max(q.angle().to_degrees());
                }
            }
            SimEvent::Accel(_) | SimEvent::Temperature(_) | SimEvent::Fix(_) => {}
        }
    });
    let snap = session.snapshot(700_000_000_000);
    Outcome {
        worst_deg: worst,
        mode_at_end: snap.estimate.unwrap().mode,
        warnings: snap.warnings,
    }
}

/// A session over one port that is never opened (bytes are handed to it), not recording.
fn fake_port_session(aircraft: Aircraft) -> Session {
    Session::new(aircraft, Config::default(), &["/dev/fake".to_owned()], None).unwrap()
}

#[test]
fn the_aircraft_file_undoes_the_mounting() {
    let o = fly(REAL, REAL);
    assert!(
        o.worst_deg < 0.6,
        "worst rotation error {:.3}°",
        o.worst_deg
    );
    assert_eq!(o.mode_at_end, Mode::Aided);
    assert!(o.warnings.is_empty(), "{:?}", o.warnings);
}

#[test]
fn a_gyro_mounted_other_than_the_file_says_is_reported() {
    // The file claims the unit's axes are the aircraft's: roll and pitch come out of the
    // wrong axes.
    let o = fly(REAL, "[antenna]\noffset_deg = [30.0, 2.0, -1.0]\n");
    assert!(
        o.warnings
            .iter()
            .any(|w| w.contains("roll rate") && w.contains("[gyro]")),
        "{:?}",
        o.warnings
    );
    // Upside down (the Stratux "shows upside down" report): the yaw rate has the wrong sign
    // in every turn.
    let o = fly("[gyro]\nx_axis = \"forward\"\ny_axis = \"left\"\n", "");
    assert!(
        o.warnings
            .iter()
            .any(|w| w.contains("yaw rate has the wrong sign")),
        "{:?}",
        o.warnings
    );
}

/// The bytes of a box at rest on level ground whose antenna array is mounted pitched +1.5°
/// and rolled −0.8°: 100 Hz `$GYRO` (still) and 10 Hz `$PASHR`, fed from `from_s` to
/// `to_s`; `every` runs after each gyro sample with its time.
fn at_rest(
    session: &mut Session,
    from_s: f64,
    to_s: f64,
    mut every: impl FnMut(&mut Session, u64),
) {
    let mut k = (from_s * 100.0).round() as u64;
    while (k as f64) < to_s * 100.0 {
        let t = k * 10_000_000;
        let gyro = nmea_line(&format!("GYRO,{},0.0000,0.0000,0.0000", t / 1000));
        session.on_bytes(0, t, gyro.as_bytes()).unwrap();
        if k.is_multiple_of(10) {
            let att =
                nmea_line("PASHR,120000.000,123.000,T,-0.800,+1.500,+0.00,0.050,0.050,0.100,1,1");
            session.on_bytes(0, t, att.as_bytes()).unwrap();
        }
        every(session, t);
        k += 1;
    }
}

#[test]
#[allow(clippy::float_cmp, reason = "offsets rounded to thousandths: exact")]
fn a_level_during_the_session_takes_the_array_offset_off_from_then_on() {
    let mut session = fake_port_session(Aircraft::default());
    session.on_connected(0, 0).unwrap();
    let poll = |s: &mut Session, t: u64| s.poll_controls(t).unwrap();
    at_rest(&mut session, 0.0, 20.0, poll);
    // Not levelled: the array's pitch and roll are taken for the aircraft's.
    let before = session.snapshot(20_000_000_000).estimate.unwrap().attitude;
    assert!(
        (before.pitch_rad.to_degrees() - 1.5).abs() < 0.2
            && (before.roll_rad.to_degrees() + 0.8).abs() < 0.2,
        "{:?}",
        before.to_degrees_normalized()
    );
    session.start_level(20_000_000_000, 5);
    at_rest(&mut session, 20.0, 26.0, poll);
    let [h, p, r] = session.aircraft().antenna.offset_deg;
    assert!(
        h == 0.0 && (p - 1.5).abs() < 1e-9 && (r + 0.8).abs() < 1e-9,
        "{:?}",
        session.aircraft().antenna
    );
    assert!(session.aircraft().level.is_some());
    // From then on the fusion uses the new offsets: level, within what the filter settles.
    at_rest(&mut session, 26.0, 50.0, poll);
    let fused = session.snapshot(50_000_000_000).counters.gps_accepted;
    at_rest(&mut session, 50.0, 60.0, poll);
    let snap = session.snapshot(60_000_000_000);
    let after = snap.estimate.unwrap();
    let d = after.attitude.to_degrees_normalized();
    assert!(d[1].abs() < 0.1 && d[2].abs() < 0.1, "{d:?}");
    assert!((d[0] - 123.0).abs() < 0.5, "{d:?}");
    assert_ne!(after.mode, Mode::Failed);
    // And it fuses them: all 100 fixes of the last 10 s, none gated out.
    assert_eq!(
        snap.counters.gps_accepted - fused,
        100,
        "{:?}",
        snap.counters
    );
}

#[test]
#[allow(clippy::float_cmp, reason = "offsets rounded to thousandths: exact")]
fn recordings_start_and_stop_on_command_and_read_back_closed() {
    use glass_ahrs::sensor::control::{self, Command, ControlSetup};
    let dir = tempfile::tempdir().unwrap();
    let plane = dir.path().join("plane.toml");
    std::fs::write(&plane, "").unwrap();
    let mut session = fake_port_session(Aircraft::default());
    let (controls, inbox) = control::link(
        ControlSetup {
            record_dir: Some(dir.path().to_path_buf()),
            aircraft_file: Some(plane.clone()),
        },
        None,
    );
    session.attach_controls(inbox);
    let status = controls.shared();
    session.on_connected(0, 0).unwrap();
    let poll = |s: &mut Session, t: u64| s.poll_controls(t).unwrap();
    at_rest(&mut session, 0.0, 1.0, poll);
    controls.request(Command::RecordStart).unwrap();
    controls.request(Command::Level { secs: 5 }).unwrap();
    at_rest(&mut session, 1.0, 3.0, poll);
    let v = status.view(3_000_000_000);
    let name = v.recording.clone().unwrap();
    assert!(
        name.starts_with("glass-")
            && std::path::Path::new(&name)
                .extension()
                .is_some_and(|e| e == "mcap")
            && name.len() == 26,
        "{name}"
    );
    assert_eq!(v.level.as_deref(), Some("levelling: 2 of 5 s"), "{v:?}");
    assert!(v.level_running);
    at_rest(&mut session, 3.0, 7.0, poll);
    // The aircraft file is saved on a thread of its own: "levelling" until it is.
    let until = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while status.view(7_000_000_000).level_running && std::time::Instant::now() < until {
        std::thread::sleep(std::time::Duration::from_millis(10));
        session.poll_controls(7_000_000_000).unwrap();
    }
    let v = status.view(7_000_000_000);
    assert!(!v.level_running, "{v:?}");
    let level = v.level.unwrap();
    assert!(
        level.starts_with("levelled: pitch +1.50°, roll \u{2212}0.80°")
            && level.ends_with(&format!("saved to {}", plane.display())),
        "{level}"
    );
    assert_eq!(
        Aircraft::load(&plane).unwrap().antenna.offset_deg,
        [0.0, 1.5, -0.8]
    );
    controls.request(Command::RecordStop).unwrap();
    at_rest(&mut session, 7.0, 7.5, poll);
    let v = status.view(7_500_000_000);
    assert_eq!(v.recording, None);
    // Finished on a thread of its own (the session does not wait for the disk): said
    // at once, and its outcome at the first poll after it ends.
    let mut note = v.record_note;
    let until = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while note == Some(format!("stopping: finishing {name}")) && std::time::Instant::now() < until {
        std::thread::sleep(std::time::Duration::from_millis(10));
        session.poll_controls(7_500_000_000).unwrap();
        note = status.view(7_500_000_000).record_note;
    }
    assert_eq!(note, Some(format!("stopped: {name} finished")));
    // Closed: our reader finds the summary and footer, nothing to warn about, and the
    // level's event inside.
    let mut reader = glass_format::Reader::open(&dir.path().join(&name)).unwrap();
    let (mut gyro, mut events) = (0, Vec::new());
    for rec in &mut reader {
        let rec = rec.unwrap();
        match rec.topic_name() {
            "/imu/gyro" => gyro += 1,
            "/box/event" => events.push(String::from_utf8(rec.raw.data.to_vec()).unwrap()),
            _ => {}
        }
    }
    assert!(reader.take_warnings().is_empty());
    assert!((590..=610).contains(&gyro), "{gyro} gyro samples in 6 s");
    assert_eq!(events.len(), 1, "{events:?}");
    assert!(events[0].contains("\"levelled\""), "{events:?}");
    // Nothing more is written to it after the stop, and nothing else was made.
    let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(files.len(), 2, "{files:?}");
}

/// A gyro line with its temperature (`$GYRO,t_us,p,q,r,temp_c`): the session hands the
/// temperature to the filter, whose gains' `[temperature]` fit then takes the bias it
/// gives out of each sample, and records `/imu/temperature` once a second.
#[test]
fn a_gyro_temperature_corrects_the_bias_and_is_recorded_once_a_second() {
    use glass_core::TemperatureModel;
    use glass_format::{Message, Messages, Writer, WriterOptions};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("warm.mcap");
    // 0.01 °/s per °C on the roll axis about 30 °C; the box warms from 30 to 35 °C in 5 s.
    let k_dps = 0.01;
    let model = TemperatureModel {
        reference_c: 30.0,
        bias_rad_per_sec_per_c: [f64::to_radians(k_dps), 0.0, 0.0],
    };
    let run = |model: Option<TemperatureModel>, record: bool| {
        let writer = record.then(|| {
            Writer::create_with(
                &path,
                &std::collections::BTreeMap::default(),
                WriterOptions::live(),
            )
            .unwrap()
        });
        let config = Config {
            temperature: model,
            ..Config::default()
        };
        let mut s = Session::new(
            Aircraft::default(),
            config,
            &["/dev/fake".to_owned()],
            writer,
        )
        .unwrap();
        s.on_connected(0, 0).unwrap();
        for k in 0..500u64 {
            let t = k * 10_000_000;
            let temp = 30.0 + k as f64 / 100.0;
            let p = k_dps * (temp - 30.0);
            let line = nmea_line(&format!("GYRO,{},{p:.5},0.0,0.0,{temp:.2}", t / 1000));
            s.on_bytes(0, t, line.as_bytes()).unwrap();
            if k.is_multiple_of(10) {
                let att = nmea_line(
                    "PASHR,120000.000,123.000,T,+0.000,+0.000,+0.00,0.050,0.050,0.100,1,1",
                );
                s.on_bytes(0, t, att.as_bytes()).unwrap();
            }
        }
        let est = s.snapshot(5_000_000_000).estimate.unwrap();
        s.finish().unwrap();
        est
    };
    let told = run(Some(model), true);
    let bias_p = told.bias_rad_per_sec[0].to_degrees();
    // The fit's part at 34.99 °C is 0.0499 °/s; the bias states have learnt little in 5 s.
    assert!((bias_p - 0.05).abs() < 0.005, "{bias_p} °/s");
    assert!(told.attitude.roll_rad.to_degrees().abs() < 0.05, "{told:?}");
    let not_told = run(None, false);
    assert!(
        not_told.bias_rad_per_sec[0].to_degrees().abs() < 0.04,
        "{not_told:?}"
    );
    // Once a second: 30.00, 31.00, …, 34.00 °C.
    let temps: Vec<f64> = Messages::open(&path, |w| panic!("{w}"))
        .unwrap()
        .filter_map(|m| match m.unwrap().message {
            Some(Message::Temperature(t)) => Some(t.temp_c),
            _ => None,
        })
        .collect();
    assert_eq!(temps, vec![30.0, 31.0, 32.0, 33.0, 34.0], "{temps:?}");
}

/// The live box estimates its receiver's delay itself (`Config::estimate_delay`, on by
/// default with the `mems` profile) and says so: the aerobatic sequence's array attitudes
/// arrive 60 ms after the instant they describe, the session is told nothing.
#[test]
fn a_live_box_finds_its_receivers_delay_and_says_so() {
    use glass_core::GyroProfile;
    let mut opts = SimOptions::new(Scenario::Aerobatic, 2);
    opts.gyro = GyroProfile::Mems;
    opts.gyro_hz = 100.0;
    let delay_ns = 60_000_000;
    // (arrival, bytes), in order of arrival.
    let mut lines: Vec<(u64, String)> = Vec::new();
    Simulator::new(opts).unwrap().run(|t, ev| match ev {
        SimEvent::Gyro(rate) => {
            let d = rate.map(f64::to_degrees);
            let line = format!("GYRO,{},{:.6},{:.6},{:.6}", t / 1000, d.x, d.y, d.z);
            lines.push((t, nmea_line(&line)));
        }
        SimEvent::Gps(g) => {
            let a = g.attitude.to_degrees_normalized();
            let line = format!(
                "PASHR,120000.000,{:.3},T,{:+.3},{:+.3},+0.00,0.150,0.100,0.200,{},1",
                a[0],
                a[2],
                a[1],
                u8::from(g.valid)
            );
            lines.push((t + delay_ns, nmea_line(&line)));
        }
        _ => {}
    });
    lines.sort_by_key(|(t, _)| *t);
    let config = Config {
        noise: GyroProfile::Mems.noise_model(),
        motion_noise: GyroProfile::Mems.motion_noise(),
        estimate_delay: GyroProfile::Mems.estimates_delay(),
        ..Config::default()
    };
    let mut session =
        Session::new(Aircraft::default(), config, &["/dev/fake".to_owned()], None).unwrap();
    session.on_connected(0, 0).unwrap();
    for (t, line) in &lines {
        session.on_bytes(0, *t, line.as_bytes()).unwrap();
    }
    let snap = session.snapshot(lines.last().unwrap().0);
    let said: Vec<f64> = snap
        .warnings
        .iter()
        .filter_map(|w| {
            let rest = w.strip_prefix("GPS attitude delay estimated ")?;
            rest.split_once(" ±")?.0.parse().ok()
        })
        .collect();
    let c = snap.counters;
    eprintln!("said {said:?}; {c:?}");
    let last = *said.last().unwrap_or_else(|| panic!("{:?}", snap.warnings));
    assert!((last - 60.0).abs() <= 10.0, "{said:?}");
    assert_eq!(c.resets, 0, "{c:?}");
    assert!(
        c.gps_accepted as f64 >= 0.95 * (c.gps_accepted + c.gps_gated) as f64,
        "{c:?}"
    );
}

#[test]
fn raw_phases_without_a_calibration_are_said_once_and_not_solved() {
    let mut session = fake_port_session(Aircraft::default());
    session.on_connected(0, 0).unwrap();
    for k in 0..4u64 {
        let t = 1_000_000_000 * (k + 1);
        let line = nmea_line(&format!("PHASE,{},1,7,120.5,45.25,0.125,-3.5", t / 1000));
        session.on_bytes(0, t, line.as_bytes()).unwrap();
    }
    let snap = session.snapshot(5_000_000_000);
    let said: Vec<&String> = snap
        .warnings
        .iter()
        .filter(|w| w.contains("$PHASE") && w.contains("--gnss-calibration"))
        .collect();
    assert_eq!(said.len(), 1, "{:?}", snap.warnings);
    assert!(snap.sources[0].sends.contains("phase"));
    let c = snap.counters;
    assert_eq!(c.gps_accepted + c.gps_invalid + c.gps_gated, 0, "{c:?}");
}
