//! `glass-ahrs live` over real pseudo-terminals, fed by an independent generator
//! (`tests/python/sensor_peer.py`: pynmea2 and pyubx2 build the messages). Every value decoded
//! is checked against what the generator encoded, across junk runs, bad checksums, split
//! writes at every byte boundary and a pulled and replugged port.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use glass_ahrs::sensor::decode::decode;
use glass_ahrs::sensor::framing::Framer;
use glass_format::{Message, Reader};
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn peer(mode: &str, dir: &Path, extra: &[&str]) -> Child {
    Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/sensor_peer.py"))
        .arg(mode)
        .arg("--link")
        .arg(dir.join("gps"))
        .arg("--out")
        .arg(dir)
        .args(extra)
        .spawn()
        .expect("python3 with pynmea2 and pyubx2 (tests/run installs them)")
}

/// `glass-ahrs live` on the pty at `dir/gps`, headless, ending after `idle` seconds
/// without a byte.
fn live_command(dir: &Path, idle: &str) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"));
    c.arg("live")
        .arg("--port")
        .arg(format!("{}:921600", dir.join("gps").display()))
        .args(["--headless", "--exit-when-idle", idle]);
    c
}

fn live(dir: &Path, idle: &str) -> Child {
    live_command(dir, idle)
        .arg("--record")
        .arg(dir.join("live.mcap"))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait(mut child: Child, secs: u64, what: &str) -> String {
    let until = Instant::now() + Duration::from_secs(secs);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            assert!(status.success(), "{what}: {status}\n{err}");
            return err;
        }
        if Instant::now() > until {
            let _ = child.kill();
            panic!("{what} did not finish in {secs} s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Ctrl-C to `program` (SIGINT), then [`wait`] for it to end well within `secs`.
fn interrupt(program: Child, secs: u64) -> String {
    let status = Command::new("kill")
        .args(["-INT", &program.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    wait(program, secs, "glass-ahrs live after SIGINT")
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn wrap(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

/// What a live recording holds, by topic, in file order.
struct Recorded {
    gyro: Vec<glass_format::GyroMsg>,
    accel: Vec<glass_format::AccelMsg>,
    att: Vec<glass_format::GpsAttitudeMsg>,
    base: Vec<glass_format::GpsBaselineMsg>,
    raw: Vec<u8>,
    /// `(log time, event, log time of the latest raw bytes before it)`.
    events: Vec<(u64, String, u64)>,
    fixes: Vec<glass_core::GpsFix>,
    /// `/gps/location` bodies (Foxglove's `LocationFix`).
    locations: Vec<Value>,
}

fn read_recording(path: &Path) -> Recorded {
    let mut gyro = Vec::new();
    let mut accel = Vec::new();
    let mut att = Vec::new();
    let mut base = Vec::new();
    let mut raw = Vec::new();
    let mut events = Vec::new();
    let mut fixes = Vec::new();
    let mut locations = Vec::new();
    let mut last_raw_ns = 0;
    for rec in Reader::open(path).unwrap() {
        let rec = rec.unwrap();
        let t = rec.log_time_ns();
        match rec.decode().unwrap() {
            Some(Message::Gyro(g)) => {
                // The box's recordings say they are in the aircraft's axes (`fuse
                // --aircraft` refuses to turn them twice).
                assert!(
                    glass_format::convert::in_aircraft_axes(&rec),
                    "{}: /imu/gyro without axes = aircraft",
                    path.display()
                );
                gyro.push(g);
            }
            Some(Message::Accel(a)) => accel.push(a),
            Some(Message::GpsAttitude(a)) => att.push(a),
            Some(Message::GpsBaseline(b)) => base.push(b),
            Some(Message::GpsFix(f)) => fixes.push(f),
            Some(_) => {}
            None if rec.topic_name() == "/gps/location" => {
                locations.push(serde_json::from_slice(&rec.raw.data).unwrap());
            }
            None if rec.topic_name() == "/raw/gps" => {
                let v: Value = serde_json::from_slice(&rec.raw.data).unwrap();
                raw.extend(BASE64.decode(v["data_base64"].as_str().unwrap()).unwrap());
                last_raw_ns = t;
            }
            None if rec.topic_name() == "/sensor/event" => {
                let v: Value = serde_json::from_slice(&rec.raw.data).unwrap();
                events.push((t, v["event"].as_str().unwrap().to_owned(), last_raw_ns));
            }
            None => panic!("unexpected topic {}", rec.topic_name()),
        }
    }

    Recorded {
        gyro,
        accel,
        att,
        base,
        raw,
        events,
        fixes,
        locations,
    }
}

/// Each recorded gyro sample against the generator's sample at its place, to the digit.
fn check_gyro(got: &[glass_format::GyroMsg], want: &[Value]) {
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        for (v, key) in [(g.p_dps, "p_dps"), (g.q_dps, "q_dps"), (g.r_dps, "r_dps")] {
            assert!(
                close(v, w[key].as_f64().unwrap(), 1e-9),
                "gyro {i} {key}: {v} vs {w}"
            );
        }
    }
}

/// Every `/gps/fix` against what pynmea2 and pyubx2 read back from the bytes they made:
/// values to the recorded digits (1e-7°, 1 mm, 1 mm/s, 1e-4° of track), and a Foxglove
/// location beside each fix that has a position.
fn check_fixes(fixes: &[glass_core::GpsFix], locations: &[Value], want: &[Value]) {
    assert_eq!(fixes.len(), want.len(), "fixes");
    let kinds: std::collections::BTreeSet<String> =
        want.iter().map(|w| w["fix"].to_string()).collect();
    assert!(
        want.len() >= 20 && kinds.len() == 4,
        "the generator sends fixes of every kind: {kinds:?}"
    );
    let mut with_position = 0;
    for (i, (f, w)) in fixes.iter().zip(want).enumerate() {
        let kind = serde_json::to_value(f.fix).unwrap();
        assert_eq!(kind, w["fix"], "fix {i}: {f:?} vs {w}");
        if w["fix"] == "none" {
            continue;
        }
        for (got, key, tol) in [
            (f.lat_deg, "lat_deg", 0.6e-7),
            (f.lon_deg, "lon_deg", 0.6e-7),
            (f.alt_msl_m, "alt_msl_m", 0.6e-3),
            (f.ground_speed_mps, "ground_speed_mps", 0.6e-3),
            (f.track_deg, "track_deg", 0.6e-4),
            (f.vertical_speed_mps, "vertical_speed_mps", 0.6e-3),
        ] {
            let x = w[key].as_f64().unwrap();
            assert!(close(got, x, tol), "fix {i} {key}: {got} vs {x}");
        }
        assert_eq!(
            u64::from(f.num_sv),
            w["num_sv"].as_u64().unwrap(),
            "fix {i}"
        );
        for (got, key) in [(f.h_acc_m, "h_acc_m"), (f.v_acc_m, "v_acc_m")] {
            match (got, w.get(key).and_then(Value::as_f64)) {
                (Some(g), Some(x)) => assert!(close(g, x, 0.6e-3), "fix {i} {key}"),
                (None, None) => {}
                other => panic!("fix {i} {key}: {other:?}"),
            }
        }
        let loc = &locations[with_position];
        assert!(close(loc["latitude"].as_f64().unwrap(), f.lat_deg, 1e-12));
        assert!(close(loc["longitude"].as_f64().unwrap(), f.lon_deg, 1e-12));
        let kind = if f.h_acc_m.is_some() { 2 } else { 0 };
        assert_eq!(
            loc["position_covariance_type"], kind,
            "location {with_position}"
        );
        with_position += 1;
    }
    assert_eq!(
        locations.len(),
        with_position,
        "one location per fix with a position"
    );
}

fn check_attitudes(att: &[glass_format::GpsAttitudeMsg], want: &[Value]) {
    // Full attitudes: PASHR (both layouts) and NAV-ATT, with validity and 1σ.
    assert_eq!(att.len(), want.len(), "attitudes");
    for (i, (a, w)) in att.iter().zip(want).enumerate() {
        assert_eq!(
            a.valid,
            w["valid"].as_bool().unwrap(),
            "attitude {i}: {a:?} vs {w}"
        );
        if !a.valid && w.get("sigma_deg").is_none() && w["yaw_deg"].is_null() {
            continue;
        }
        assert!(
            close(wrap(a.yaw_deg - w["yaw_deg"].as_f64().unwrap()), 0.0, 1e-6),
            "attitude {i}: {a:?} vs {w}"
        );
        assert!(
            close(a.pitch_deg, w["pitch_deg"].as_f64().unwrap(), 1e-6),
            "attitude {i}: {a:?} vs {w}"
        );
        assert!(
            close(
                wrap(a.roll_deg - w["roll_deg"].as_f64().unwrap()),
                0.0,
                1e-6
            ),
            "attitude {i}: {a:?} vs {w}"
        );
        match (a.sigma_deg, w.get("sigma_deg")) {
            (Some(s), Some(ws)) => {
                for k in 0..3 {
                    assert!(
                        close(s[k], ws[k].as_f64().unwrap(), 1e-6),
                        "attitude {i} sigma: {a:?} vs {w}"
                    );
                }
            }
            (None, None) => {}
            _ => panic!("attitude {i} sigma: {a:?} vs {w}"),
        }
    }
}

fn check_baselines(base: &[glass_format::GpsBaselineMsg], want: &[Value]) {
    // Baselines and headings: HDT and NAV-RELPOSNED, flags as ArduPilot reads them; the
    // carrSoln = 3 frame is refused, not decoded.
    assert_eq!(base.len(), want.len(), "baselines");
    for (i, (b, w)) in base.iter().zip(want).enumerate() {
        assert_eq!(
            b.valid,
            w["valid"].as_bool().unwrap(),
            "baseline {i}: {b:?} vs {w}"
        );
        if !b.valid && w.get("elevation_deg").is_none() {
            continue;
        }
        assert!(
            close(
                wrap(b.heading_deg - w["heading_deg"].as_f64().unwrap()),
                0.0,
                1e-6
            ),
            "baseline {i}: {b:?} vs {w}"
        );
        if let Some(e) = w.get("elevation_deg") {
            assert!(
                close(b.elevation_deg.unwrap(), e.as_f64().unwrap(), 1e-6),
                "baseline {i}: {b:?} vs {w}"
            );
            assert!(
                close(b.length_m.unwrap(), w["length_m"].as_f64().unwrap(), 1e-9),
                "baseline {i}"
            );
        } else {
            assert!(b.elevation_deg.is_none());
        }
    }
}

#[test]
fn every_value_decoded_from_real_ptys_matches_the_generator() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    // The program starts first and waits for the port to appear.
    let program = live(&dir, "2.5");
    std::thread::sleep(Duration::from_millis(300));
    let generator = peer("script", &dir, &[]);
    wait(generator, 60, "the generator");
    let stderr = wait(program, 30, "glass-ahrs live");

    let expect: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("expect.json")).unwrap()).unwrap();
    let Recorded {
        gyro,
        accel,
        att,
        base,
        raw,
        events,
        fixes,
        locations,
    } = read_recording(&dir.join("live.mcap"));

    // Gyro: every $GYRO line and ESF-RAW triple, in order, to the digit.
    let want = expect["/imu/gyro"].as_array().unwrap();
    assert_eq!(gyro.len(), want.len(), "gyro samples");
    check_gyro(&gyro, want);
    // Accelerometer: every $ACCEL line and ESF-RAW triple, in order, to the digit.
    let want = expect["/imu/accel"].as_array().unwrap();
    assert_eq!(accel.len(), want.len(), "accelerometer samples");
    assert!(!want.is_empty());
    for (i, (a, w)) in accel.iter().zip(want).enumerate() {
        for (got, key) in [
            (a.x_mps2, "x_mps2"),
            (a.y_mps2, "y_mps2"),
            (a.z_mps2, "z_mps2"),
        ] {
            assert!(
                close(got, w[key].as_f64().unwrap(), 1e-9),
                "accel {i} {key}: {got} vs {w}"
            );
        }
    }
    check_attitudes(&att, expect["/gps/attitude"].as_array().unwrap());
    check_baselines(&base, expect["/gps/baseline"].as_array().unwrap());
    check_fixes(&fixes, &locations, expect["/gps/fix"].as_array().unwrap());

    // The raw topic holds every byte the generator wrote, on both connections, so the flight
    // can be decoded again: and decoding it again gives the same number of readings.
    let mut sent = std::fs::read(dir.join("sent-0.bin")).unwrap();
    sent.extend(std::fs::read(dir.join("sent-1.bin")).unwrap());
    assert_eq!(raw.len(), sent.len(), "raw bytes recorded");
    assert!(raw == sent, "raw bytes differ");
    let mut framer = Framer::new();
    framer.push(&raw);
    let mut again = 0;
    while let Some(f) = framer.next_frame() {
        again += decode(&f).map_or(0, |r| r.len());
    }
    let gps_readings = expect["gps_readings"].as_u64().unwrap();
    assert_eq!(
        again as u64,
        (gyro.len() + accel.len() + att.len() + base.len()) as u64 + gps_readings
    );

    // The pulled port: reported lost within 300 ms of its last bytes, then connected again.
    let kinds: Vec<&str> = events.iter().map(|e| e.1.as_str()).collect();
    let lost_after_data: Vec<_> = events.iter().filter(|e| e.1 == "lost" && e.2 > 0).collect();
    assert!(!lost_after_data.is_empty(), "{kinds:?}");
    let first = lost_after_data[0];
    assert!(
        first.0 - first.2 <= 50_000_000 + 300_000_000,
        "lost {} ms after the last bytes: more than the 50 ms the generator waits before pulling plus 300 ms",
        (first.0 - first.2) / 1_000_000
    );
    assert!(
        kinds.iter().filter(|k| **k == "connected").count() >= 2,
        "{kinds:?}"
    );
    // And the summary names the counters.
    assert!(
        stderr.contains("bad checksum") && stderr.contains("resyncs"),
        "{stderr}"
    );
}

#[test]
fn level_measures_the_antenna_offset_and_saves_it() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let file = dir.join("plane.toml");
    std::fs::write(&file, "[gyro]\nx_axis = \"forward\"\ny_axis = \"right\"\n").unwrap();
    let program = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
        .arg("level")
        .arg("--port")
        .arg(dir.join("gps"))
        .arg("--aircraft")
        .arg(&file)
        .args(["--secs", "6", "--heading", "120"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let generator = peer(
        "level",
        &dir,
        &["--secs", "7", "--settle", "0.3", "--garbage", "4"],
    );
    wait(generator, 30, "the generator");
    let stderr = wait(program, 30, "glass-ahrs level");
    // The bad lines are counted and said, not dropped silently.
    assert!(
        stderr.contains("8 frames ignored (4 with a bad checksum, 4 that did not decode)"),
        "{stderr}"
    );
    let a = glass_ahrs::sensor::mount::Aircraft::load(&file).unwrap();
    let [h, p, r] = a.antenna.offset_deg;
    // 0.05° noise on ~50 attitudes: the means are within 0.05° of the truth.
    assert!(
        close(p, 1.5, 0.05) && close(r, -0.8, 0.05),
        "{p} {r}\n{stderr}"
    );
    assert!(close(h, 3.0, 0.05), "heading offset {h}\n{stderr}");
    let rest = a.level.unwrap().gyro_rest_dps;
    assert!(
        close(rest[0], 0.02, 0.01) && close(rest[2], 0.03, 0.01),
        "{rest:?}"
    );
    // The gyro section is kept as it was.
    assert_eq!(a.gyro, glass_ahrs::sensor::mount::GyroMount::default());
}

#[test]
fn ctrl_c_ends_a_headless_session_with_the_recording_finished() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let out = dir.join("live.mcap");
    let program = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
        .arg("live")
        .arg("--port")
        .arg(dir.join("gps"))
        .arg("--headless")
        .arg("--record")
        .arg(&out)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut generator = peer("rate", &dir, &["--secs", "30", "--settle", "0.3"]);
    std::thread::sleep(Duration::from_millis(2500));
    let stderr = interrupt(program, 10);
    // Nobody reads the port any more: stop the generator too.
    let _ = generator.kill();
    let _ = generator.wait();
    let mut reader = Reader::open(&out).unwrap();
    let mut gyro = 0;
    for rec in &mut reader {
        if rec.unwrap().topic_name() == "/imu/gyro" {
            gyro += 1;
        }
    }
    // Closed properly: summary and footer written, nothing to warn about.
    assert!(reader.take_warnings().is_empty(), "{stderr}");
    assert!(gyro > 1000, "{gyro} gyro samples\n{stderr}");
    assert!(stderr.contains("gyro samples"), "{stderr}");
}

#[test]
fn live_serves_the_cockpit_page_state_and_shows_att_fail_when_the_gyro_stops() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let mut program = live_command(&dir, "3")
        .args(["--serve", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (addr, _) = common::served(&mut program, false);
    let generator = peer("rate", &dir, &["--secs", "4"]);
    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/state")).unwrap();
    let mut states: Vec<glass_display::wire::State> = Vec::new();
    let until = Instant::now() + Duration::from_secs(12);
    // Read through the stream and past its end, until the page would show ATT FAIL.
    while Instant::now() < until {
        let Ok(tungstenite::Message::Text(t)) = ws.read() else {
            break;
        };
        states.push(serde_json::from_str(&t).unwrap());
        let s = states.last().unwrap();
        if states.iter().any(|s| !s.failed) && s.failed {
            break;
        }
    }
    wait(generator, 30, "the generator");
    let _ = wait(program, 30, "glass-ahrs live");
    let live = states.iter().filter(|s| !s.failed).count();
    assert!(live >= 20, "{live} live states of {}", states.len());
    let s = states.iter().find(|s| !s.failed).unwrap();
    assert_eq!(s.sources.len(), 1);
    assert!(
        s.sources[0].name.ends_with("gps") && !s.sources[0].down,
        "{:?}",
        s.sources
    );
    assert!(s.estimate_age_ms.is_some_and(|a| a < 300.0), "{s:?}");
    // The gyro stopped: ATT FAIL on the state stream, not the last good attitude.
    let last = states.last().unwrap();
    assert!(last.failed, "the stream never went to ATT FAIL: {last:?}");
}

/// `live --serve --record dir/live.mcap` on a disk whose every sync takes 1.5 s (the fail
/// point `slow-disk`), idle after `idle` s, and the 1 kHz generator for `secs`: the box,
/// its address, its pairing code and the generator.
fn slow_disk_box(dir: &Path, idle: &str, secs: &str) -> (Reaped, String, String, Reaped) {
    let mut program = live_command(dir, idle)
        .args(["--serve", "127.0.0.1:0", "--record"])
        .arg(dir.join("live.mcap"))
        .env("GLASS_AHRS_FAIL_POINT", "slow-disk")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (addr, code) = common::served(&mut program, true);
    let program = Reaped(Some(program));
    let generator = Reaped(Some(peer("rate", dir, &["--secs", secs])));
    (program, addr, code.unwrap(), generator)
}

#[test]
fn a_slow_disk_never_holds_the_attitude_back_and_loses_nothing() {
    // The fail point `slow-disk` makes each sync of the live recording take 1.5 s (a busy
    // SD card): the session thread must not wait for it, so the page never goes to ATT
    // FAIL while the gyro streams, not even while the recording is stopped from the page
    // and finished, and the recording still holds every sample up to the stop.
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let out = dir.join("live.mcap");
    // The gyro streams for 8 s: the stop is sent about 3 s in and takes its syncs (2.4 s
    // measured here, over 3 s once in a full run), which must all end while it streams.
    let (program, addr, code, mut generator) = slow_disk_box(&dir, "2", "8");
    let mut ws = state_socket(&addr);
    // (state, whether the generator was still sending when it came)
    let mut states: Vec<(glass_display::wire::State, bool)> = Vec::new();
    let mut stop_sent = None;
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        let sending = generator.0.as_mut().unwrap().try_wait().unwrap().is_none();
        let Ok(tungstenite::Message::Text(t)) = ws.read() else {
            break;
        };
        let state: glass_display::wire::State = serde_json::from_str(&t).unwrap();
        let live = !state.failed;
        states.push((state, sending));
        // Stopped from the page after 3 s of live states (20 a second), the gyro going on.
        let first_live = states.iter().position(|(s, _)| !s.failed);
        if stop_sent.is_none() && live && first_live.is_some_and(|i| states.len() - i > 60) {
            assert_eq!(control(&addr, "/api/record/stop", &code).0, 202);
            stop_sent = Some(states.len());
        }
        if !sending && states.last().is_some_and(|(s, _)| s.failed) {
            break;
        }
    }
    wait(generator.take(), 30, "the generator");
    let stderr = wait(program.take(), 60, "glass-ahrs live");
    let first_live = states
        .iter()
        .position(|(s, _)| !s.failed)
        .unwrap_or_else(|| panic!("no live state in {} states\n{stderr}", states.len()));
    let streaming: Vec<_> = states[first_live..]
        .iter()
        .filter(|(_, sending)| *sending)
        .map(|(s, _)| s)
        .collect();
    let failed = streaming.iter().filter(|s| s.failed).count();
    let oldest = streaming
        .iter()
        .filter_map(|s| s.estimate_age_ms)
        .fold(0.0, f64::max);
    assert!(
        streaming.len() >= 80 && failed == 0,
        "{failed} of {} states while the gyro streamed were ATT FAIL (estimate up to {oldest} ms old)\n{stderr}",
        streaming.len()
    );
    // The page said the stop, then the finished file, both while the gyro streamed.
    let stop_sent = stop_sent.expect("the recording was never stopped");
    let notes: Vec<(String, bool)> = states[stop_sent..]
        .iter()
        .filter_map(|(s, sending)| {
            s.controls
                .as_ref()
                .and_then(|c| c.record_note.clone())
                .map(|n| (n, *sending))
        })
        .collect();
    let said = |text: &str| notes.iter().position(|(n, _)| n == text);
    let stopping = said("stopping: finishing live.mcap").expect("no stopping note");
    let finished = said("stopped: live.mcap finished")
        .unwrap_or_else(|| panic!("the stop never finished: {:?}", notes.last()));
    assert!(stopping < finished && notes[finished].1, "{notes:?}");
    // Every sample up to the stop, in order, to the digit.
    let expect: Value =
        serde_json::from_slice(&std::fs::read(dir.join("expect.json")).unwrap()).unwrap();
    let want = expect["/imu/gyro"].as_array().unwrap();
    let got = read_recording(&out).gyro;
    let (counts, _) = read_closed(&out);
    assert!(
        got.len() > 1500 && got.len() < want.len(),
        "{} of {} samples recorded: {counts:?}",
        got.len(),
        want.len()
    );
    check_gyro(&got, want);
}

#[test]
fn ctrl_c_right_after_a_stop_still_closes_the_stopped_recording() {
    // The stopped file is finished on a thread of its own, and on a slow disk (each sync
    // 1.5 s) that takes seconds: a Ctrl-C meanwhile waits for it, so the file is closed.
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let out = dir.join("live.mcap");
    let (program, addr, code, generator) = slow_disk_box(&dir, "5", "8");
    let mut ws = state_socket(&addr);
    state_where(&mut ws, 8.0, "a live attitude", |s| !s.failed);
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(control(&addr, "/api/record/stop", &code).0, 202);
    state_where(&mut ws, 3.0, "the stop said", |s| {
        s.controls
            .as_ref()
            .is_some_and(|c| c.record_note.as_deref() == Some("stopping: finishing live.mcap"))
    });
    let program = program.take();
    let stderr = interrupt(program, 30);
    drop(generator);
    // Closed: summary and footer, nothing to warn about, and a second of samples in it.
    let (counts, _) = read_closed(&out);
    assert!(counts["/imu/gyro"] > 500, "{counts:?}\n{stderr}");
}

/// A process killed when the test ends early (a failed assertion): a generator left alone
/// blocks on its pty for ever once nobody reads it.
struct Reaped(Option<Child>);

impl Reaped {
    fn take(mut self) -> Child {
        self.0.take().unwrap()
    }
}

impl Drop for Reaped {
    fn drop(&mut self) {
        if let Some(c) = &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A `live --serve` box on the pty at `dir/gps` with `args`: the process, its address and
/// its pairing code (the line after the URL).
fn live_served(dir: &Path, args: &[&std::ffi::OsStr]) -> (Reaped, String, String) {
    let mut program = live_command(dir, "3")
        .args(["--serve", "127.0.0.1:0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (addr, code) = common::served(&mut program, true);
    (Reaped(Some(program)), addr, code.unwrap())
}

/// `POST path` with the pairing code: the status code and the body.
fn control(addr: &str, path: &str, code: &str) -> (u16, String) {
    use std::io::{Read as _, Write as _};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nX-Pairing-Code: {code}\r\nContent-Length: 0\r\n\r\n"
    )
    .unwrap();
    let mut text = String::new();
    let _ = s.read_to_string(&mut text);
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_owned();
    (status, body)
}

type Ws = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>;

fn state_socket(addr: &str) -> Ws {
    let (ws, _) = tungstenite::connect(format!("ws://{addr}/state")).unwrap();
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    }
    ws
}

/// The first state within `secs` for which `want` holds; the test fails without one.
fn state_where(
    ws: &mut Ws,
    secs: f64,
    what: &str,
    want: impl Fn(&glass_display::wire::State) -> bool,
) -> glass_display::wire::State {
    let until = Instant::now() + Duration::from_secs_f64(secs);
    let mut last = None;
    while Instant::now() < until {
        if let Ok(tungstenite::Message::Text(t)) = ws.read() {
            let s: glass_display::wire::State = serde_json::from_str(&t).unwrap();
            if want(&s) {
                return s;
            }
            last = Some(s);
        }
    }
    panic!("no state with {what} in {secs} s; the last: {last:?}");
}

/// What our reader finds in a recording: messages per topic, and the texts on `/box/event`;
/// a file that was not closed (no summary, no footer) fails the test.
fn read_closed(path: &Path) -> (std::collections::BTreeMap<String, usize>, Vec<String>) {
    let mut reader = Reader::open(path).unwrap();
    let mut counts = std::collections::BTreeMap::new();
    let mut events = Vec::new();
    for rec in &mut reader {
        let rec = rec.unwrap();
        *counts.entry(rec.topic_name().to_owned()).or_insert(0) += 1;
        if rec.topic_name() == "/box/event" {
            let v: Value = serde_json::from_slice(&rec.raw.data).unwrap();
            events.push(v["text"].as_str().unwrap().to_owned());
        }
    }
    let warnings = reader.take_warnings();
    assert!(warnings.is_empty(), "{}: {warnings:?}", path.display());
    (counts, events)
}

/// The official Python `mcap` reader over the file, with CRC validation and every JSON
/// body against the schema it carries: messages per topic.
fn python_reads(path: &Path) -> Value {
    let script = r#"
import json, sys
import jsonschema
from mcap.reader import make_reader
counts, validators = {}, {}
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, validate_crcs=True)
    assert reader.get_summary() is not None, "no summary"
    for schema, channel, message in reader.iter_messages():
        if schema.id not in validators:
            validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
        validators[schema.id].validate(json.loads(message.data))
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
print(json.dumps(counts))
"#;
    let out = Command::new("python3")
        .args(["-c", script])
        .arg(path)
        .output()
        .expect("python3 with mcap and jsonschema (tests/run installs them)");
    assert!(
        out.status.success(),
        "the official reader refused {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn is_timestamped(name: &str) -> bool {
    // glass-YYYYMMDD-HHMMSS.mcap
    let b = name.as_bytes();
    name.len() == 26
        && name.starts_with("glass-")
        && Path::new(name).extension().is_some_and(|e| e == "mcap")
        && b[6..14].iter().all(u8::is_ascii_digit)
        && b[14] == b'-'
        && b[15..21].iter().all(u8::is_ascii_digit)
}

#[test]
#[allow(clippy::float_cmp, reason = "offsets rounded to thousandths: exact")]
fn the_page_levels_the_box_and_records_on_command_over_a_real_pty() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let plane = dir.join("plane.toml");
    std::fs::write(&plane, "[gyro]\nx_axis = \"forward\"\ny_axis = \"right\"\n").unwrap();
    let rec = dir.join("rec");
    std::fs::create_dir(&rec).unwrap();
    let (program, addr, code) = live_served(
        &dir,
        &[
            "--aircraft".as_ref(),
            plane.as_os_str(),
            "--record-dir".as_ref(),
            rec.as_os_str(),
        ],
    );
    // At rest, the array pitched +1.5° and rolled −0.8°.
    let generator = Reaped(Some(peer(
        "level",
        &dir,
        &["--secs", "10", "--settle", "0.3"],
    )));
    let mut ws = state_socket(&addr);
    let s = state_where(&mut ws, 8.0, "a live attitude", |s| !s.failed);
    let c = s.controls.unwrap();
    assert!(
        c.recording.is_none() && c.level.is_none() && !c.level_running,
        "{c:?}"
    );

    assert_eq!(control(&addr, "/api/record/start", &code).0, 202);
    let (status, body) = control(&addr, "/api/record/start", &code);
    assert!(
        status == 409 && body.contains("already recording"),
        "{status} {body}"
    );
    assert_eq!(control(&addr, "/api/level?secs=5", &code).0, 202);
    let s = state_where(&mut ws, 3.0, "recording and levelling", |s| {
        s.controls
            .as_ref()
            .is_some_and(|c| c.recording.is_some() && c.level_running)
    });
    let c = s.controls.unwrap();
    let name = c.recording.unwrap();
    assert!(is_timestamped(&name), "{name}");
    assert!(c.level.unwrap().starts_with("levelling: "));
    let (status, body) = control(&addr, "/api/level?secs=5", &code);
    assert!(
        status == 409 && body.contains("already running"),
        "{status} {body}"
    );

    // The level ends after its 5 s: the sentence, and the aircraft file saved.
    let s = state_where(&mut ws, 9.0, "the level's outcome", |s| {
        s.controls
            .as_ref()
            .is_some_and(|c| !c.level_running && c.level.is_some())
    });
    let level = s.controls.unwrap().level.unwrap();
    assert!(
        level.starts_with("levelled: pitch +1.5")
            && level.contains("roll \u{2212}0.")
            && level.ends_with(&format!("saved to {}", plane.display())),
        "{level}"
    );
    let a = glass_ahrs::sensor::mount::Aircraft::load(&plane).unwrap();
    let [h, p, r] = a.antenna.offset_deg;
    // 0.05° noise on ~50 attitudes.
    assert!(
        close(p, 1.5, 0.06) && close(r, -0.8, 0.06) && h == 0.0,
        "{:?}",
        a.antenna
    );
    assert_eq!(a.level.unwrap().secs, 5.0);
    assert_eq!(a.gyro, glass_ahrs::sensor::mount::GyroMount::default());

    // Stop: the file is finished while the box goes on.
    assert_eq!(control(&addr, "/api/record/stop", &code).0, 202);
    let s = state_where(&mut ws, 3.0, "the recording stopped", |s| {
        s.controls.as_ref().is_some_and(|c| c.recording.is_none())
    });
    assert_eq!(
        s.controls.unwrap().record_note,
        Some(format!("stopped: {name} finished"))
    );
    let (status, body) = control(&addr, "/api/record/stop", &code);
    assert!(
        status == 409 && body.contains("not recording"),
        "{status} {body}"
    );
    let path = rec.join(&name);
    let (counts, events) = read_closed(&path);
    assert!(counts["/imu/gyro"] > 400, "{counts:?}");
    assert!(counts["/gps/attitude"] > 40, "{counts:?}");
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(events[0], level);
    let py = python_reads(&path);
    for (topic, n) in &counts {
        assert_eq!(py[topic].as_u64(), Some(*n as u64), "{topic}: {py}");
    }

    wait(generator.take(), 30, "the generator");
    let stderr = wait(program.take(), 30, "glass-ahrs live");
    // Only the one recording was made.
    assert_eq!(std::fs::read_dir(&rec).unwrap().count(), 1, "{stderr}");
}

#[test]
fn a_record_file_stops_finished_and_a_new_one_starts_beside_it() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let first = dir.join("first.mcap");
    let (program, addr, code) = live_served(&dir, &["--record".as_ref(), first.as_os_str()]);
    let generator = Reaped(Some(peer(
        "level",
        &dir,
        &["--secs", "8", "--settle", "0.3"],
    )));
    let mut ws = state_socket(&addr);
    let s = state_where(&mut ws, 8.0, "a live attitude", |s| !s.failed);
    assert_eq!(s.controls.unwrap().recording.as_deref(), Some("first.mcap"));
    // A level with no --aircraft file: applied, not saved.
    assert_eq!(control(&addr, "/api/level?secs=5", &code).0, 202);
    // A second of data in first.mcap.
    std::thread::sleep(Duration::from_secs(1));

    assert_eq!(control(&addr, "/api/record/stop", &code).0, 202);
    let s = state_where(&mut ws, 3.0, "the recording stopped", |s| {
        s.controls.as_ref().is_some_and(|c| c.recording.is_none())
    });
    assert_eq!(
        s.controls.unwrap().record_note.as_deref(),
        Some("stopped: first.mcap finished")
    );
    // Finished while the box runs on: closed, and the official reader agrees.
    let (at_stop, _) = read_closed(&first);
    assert!(at_stop["/imu/gyro"] > 10, "{at_stop:?}");
    assert_eq!(
        python_reads(&first)["/imu/gyro"].as_u64(),
        Some(at_stop["/imu/gyro"] as u64)
    );

    // A new one starts in first.mcap's folder, under a new name.
    assert_eq!(control(&addr, "/api/record/start", &code).0, 202);
    let s = state_where(&mut ws, 3.0, "a new recording", |s| {
        s.controls.as_ref().is_some_and(|c| c.recording.is_some())
    });
    let name = s.controls.unwrap().recording.unwrap();
    assert!(is_timestamped(&name), "{name}");
    let s = state_where(&mut ws, 9.0, "the level's outcome", |s| {
        s.controls
            .as_ref()
            .is_some_and(|c| !c.level_running && c.level.is_some())
    });
    let level = s.controls.unwrap().level.unwrap();
    assert!(
        level.starts_with("levelled: ") && level.ends_with("not saved: no --aircraft file"),
        "{level}"
    );
    wait(generator.take(), 30, "the generator");
    let _ = wait(program.take(), 30, "glass-ahrs live");
    // The session's end finished the new one.
    let (counts, events) = read_closed(&dir.join(&name));
    assert!(counts["/imu/gyro"] > 100, "{counts:?}");
    assert_eq!(events, vec![level]);
    // Nothing more went into first.mcap after its stop.
    assert_eq!(read_closed(&first).0, at_stop);
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// A live box with 8 page clients and a ninth that never reads: the fusion keeps its rate
/// (every one of the 1 kHz gyro samples sent is fused), every reading client gets the
/// 20 Hz stream, and the box's memory stays bounded.
#[test]
fn a_live_box_keeps_its_fusion_rate_with_eight_clients_and_a_stalled_one() {
    use std::io::Write as _;
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let program = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
        .arg("live")
        .arg("--port")
        .arg(format!("{}:921600", dir.join("gps").display()))
        // A fixed time, not an idle timeout: a loaded machine may start the generator late.
        .args(["--headless", "--quit-after", "14", "--serve", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut program = Reaped(Some(program));
    let child = program.0.as_mut().unwrap();
    let pid = child.id();
    let (addr, _) = common::served(child, false);
    let generator = Reaped(Some(peer(
        "rate",
        &dir,
        &["--secs", "8", "--settle", "0.3"],
    )));
    // A client that completes the handshake and never reads a byte.
    let mut stalled = std::net::TcpStream::connect(&addr).unwrap();
    stalled
        .write_all(
            format!(
                "GET /state HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
            )
            .as_bytes(),
        )
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let rss_start = rss_kib(pid);
    let readers: Vec<_> = (0..8)
        .map(|_| {
            let addr = addr.clone();
            std::thread::spawn(move || {
                let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/state")).unwrap();
                let mut live = 0;
                let until = Instant::now() + Duration::from_secs(4);
                while Instant::now() < until {
                    let Ok(tungstenite::Message::Text(t)) = ws.read() else {
                        break;
                    };
                    let s: glass_display::wire::State = serde_json::from_str(&t).unwrap();
                    live += usize::from(!s.failed);
                }
                live
            })
        })
        .collect();
    for r in readers {
        let live = r.join().unwrap();
        // 20 Hz for 4 s is 80; a loaded CI machine may lose a few to scheduling.
        assert!(live >= 60, "{live} live states in 4 s");
    }
    let rss_end = rss_kib(pid);
    drop(stalled);
    wait(generator.take(), 30, "the generator");
    let stderr = wait(program.take(), 30, "glass-ahrs live");
    let sent: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("timeline.json")).unwrap()).unwrap();
    let sent = sent["gyro"].as_u64().unwrap();
    let fused: u64 = stderr
        .lines()
        .find_map(|l| {
            l.strip_prefix("live: ")?
                .split(" gyro samples")
                .next()?
                .parse()
                .ok()
        })
        .unwrap_or_else(|| panic!("no summary line\n{stderr}"));
    // The first sample starts the filter's clock; each one after it is a time update.
    assert_eq!(
        fused,
        sent - 1,
        "the fusion lost samples while serving\n{stderr}"
    );
    assert!(sent > 7000, "{sent} samples sent");
    assert!(
        rss_end < rss_start + 8 * 1024,
        "resident memory grew from {rss_start} to {rss_end} KiB"
    );
}

/// One Stratux AHRS as received: seconds since the generator started, roll, pitch,
/// heading, load factor.
type Ahrs = (f64, Option<f64>, Option<f64>, Option<f64>, Option<f64>);

/// `live --gdl90` over a real pty: the box at rest (the `level` generator: PASHR attitudes
/// of heading 123°, roll −0.8°, pitch +1.5°, 100 Hz gyro and 1 g on `$ACCEL`) sends its fused attitude to a UDP
/// listener on loopback, decoded here from the ICD's layout; no GPS fix, so no ownship and
/// a heartbeat that says the position is not valid. When the generator stops (the cable
/// pulled), every AHRS field goes out invalid within a second, never the last attitude.
#[test]
fn live_sends_gdl90_from_a_real_pty_and_invalid_fields_once_the_gyro_stops() {
    use glass_ahrs::gdl90::{FLAG, unframe};
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let udp = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    udp.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let program = live_command(&dir, "3")
        .arg("--gdl90")
        .arg(udp.local_addr().unwrap().to_string())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let program = Reaped(Some(program));
    let generator = Reaped(Some(peer("level", &dir, &["--secs", "8"])));
    // (seconds since the generator started, roll, pitch, heading) of each Stratux AHRS;
    // heartbeats' GPS-valid bits; ownships.
    let mut ahrs: Vec<Ahrs> = Vec::new();
    let (mut beats, mut ownships) = (Vec::new(), 0);
    let started = Instant::now();
    let mut buf = [0u8; 2048];
    while started.elapsed() < Duration::from_secs(13) {
        let Ok(n) = udp.recv(&mut buf) else { continue };
        let at = started.elapsed().as_secs_f64();
        let d = &buf[..n];
        let mut i = 0;
        while i < d.len() {
            let end = i + 1 + d[i + 1..].iter().position(|b| *b == FLAG).unwrap();
            let m = unframe(&d[i..=end]).unwrap();
            i = end + 1;
            let tenths = |k: usize| {
                let v = i16::from_be_bytes([m[k], m[k + 1]]);
                (v != 0x7FFF).then(|| f64::from(v) / 10.0)
            };
            match m[0] {
                0x4C => ahrs.push((at, tenths(4), tenths(6), tenths(8), tenths(14))),
                0x00 => beats.push(m[1] & 0x80 != 0),
                0x0A => ownships += 1,
                _ => {}
            }
        }
    }
    wait(generator.take(), 30, "the generator");
    let _ = wait(program.take(), 30, "glass-ahrs live");
    assert!(ahrs.len() >= 150, "{} Stratux AHRS in 13 s", ahrs.len());
    assert!(beats.len() >= 8 && beats.iter().all(|v| !v), "{beats:?}");
    assert_eq!(ownships, 0, "no fix, no ownship");
    // Aided at rest: the generator's attitude (its 0.05° noise, the filter's own error).
    let valid: Vec<_> = ahrs.iter().filter(|a| a.1.is_some()).collect();
    assert!(valid.len() >= 60, "{} valid of {}", valid.len(), ahrs.len());
    for (at, roll, pitch, heading, load) in valid.iter().filter(|a| a.0 > 5.0 && a.0 < 7.5) {
        let (r, p, h) = (roll.unwrap(), pitch.unwrap(), heading.unwrap());
        assert_eq!(*load, Some(1.0), "{at:.2} s: the generator's 1 g");
        assert!(
            (r + 0.8).abs() <= 0.3 && (p - 1.5).abs() <= 0.3 && (h - 123.0).abs() <= 0.5,
            "{at:.2} s: roll {r}, pitch {p}, heading {h}"
        );
    }
    // The generator writes from 0.8 s (its settle) to 8.8 s: the attitude is valid to the
    // end of the stream, and from a second after it every AHRS field is invalid.
    let last_valid = valid.last().unwrap().0;
    assert!(
        (8.0..9.8).contains(&last_valid),
        "valid until {last_valid:.2} s"
    );
    let after: Vec<_> = ahrs.iter().filter(|a| a.0 >= 9.8).collect();
    assert!(after.len() >= 20, "{}", after.len());
    assert!(
        after
            .iter()
            .all(|a| a.1.is_none() && a.2.is_none() && a.3.is_none() && a.4.is_none()),
        "{after:?}"
    );
}

type Timed<T> = Vec<(u64, T)>;

/// The `/gps/attitude` and `/gnss/phase` messages of a recording, `(log time, body)`.
fn attitudes_and_phases(
    path: &Path,
) -> (
    Timed<glass_format::GpsAttitudeMsg>,
    Timed<glass_format::GnssPhaseMsg>,
) {
    let (mut att, mut phases) = (Vec::new(), Vec::new());
    for rec in Reader::open(path).unwrap() {
        let rec = rec.unwrap();
        let t = rec.log_time_ns();
        match rec.decode().unwrap() {
            Some(Message::GpsAttitude(a)) => att.push((t, a)),
            Some(Message::GnssPhase(p)) => phases.push((t, p)),
            _ => {}
        }
    }
    (att, phases)
}

/// `dir/cal.json`, a calibration from an hour at each of three headings, and
/// `dir/taxi.mcap`, a simulated taxi's phases.
fn calibration_and_taxi(dir: &Path) {
    let statics: Vec<Child> = [0u32, 120, 240]
        .iter()
        .map(|h| {
            common::bin()
                .args(["sim", "--scenario", "static", "--gps", "carrier-phase"])
                .args(["--duration", "3600", "--gps-hz", "0.5", "--gyro-hz", "10"])
                .args(["--no-accel", "--heading-deg", &h.to_string()])
                .args(["--seed", &(h + 1).to_string(), "-o"])
                .arg(dir.join(format!("s{h}.mcap")))
                .stdout(Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "taxi", "--gps", "carrier-phase", "-o"])
            .arg(dir.join("taxi.mcap"))
            .output()
            .unwrap(),
    );
    for s in statics {
        wait(s, 120, "sim static");
    }
    common::ok(
        &common::bin()
            .args(["gnss", "calibrate"])
            .args(["s0.mcap", "s120.mcap", "s240.mcap"].map(|f| dir.join(f)))
            .arg("-o")
            .arg(dir.join("cal.json"))
            .output()
            .unwrap(),
    );
}

/// The largest difference between two fixes' angles and 1σ (full and slow), °.
fn fix_difference(a: &glass_format::GpsAttitudeMsg, b: &glass_format::GpsAttitudeMsg) -> f64 {
    let v = |m: &glass_format::GpsAttitudeMsg| {
        let (s, w) = (m.sigma_deg.unwrap(), m.slow_sigma_deg.unwrap());
        [
            m.yaw_deg,
            m.pitch_deg,
            m.roll_deg,
            s[0],
            s[1],
            s[2],
            w[0],
            w[1],
            w[2],
        ]
    };
    let (x, y) = (v(a), v(b));
    (0..9)
        .map(|i| {
            let d = x[i] - y[i];
            if i == 0 { wrap(d) } else { d }.abs()
        })
        .fold(0.0f64, f64::max)
}

/// A box given raw carrier phases over a real pty (`$PHASE` lines from a simulated taxi,
/// read and sent by the Python peer with the official MCAP reader) solves them itself, with
/// the causal line-bias follower: its recorded phases are every complete epoch sent (one
/// left incomplete is dropped whole; a satellite sent twice in one epoch keeps its first
/// line), and `gnss solve --causal` on its recording gives its
/// fixes back (to the 1e-4° `gnss solve` writes).
#[test]
fn live_solves_raw_phases_from_a_real_pty_as_gnss_solve_causal_does() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let tmp = |name: &str| dir.join(name);
    calibration_and_taxi(&dir);
    // A 36 s window: the follower takes over after 18 s of the 30 sent.
    let hours = "0.01";
    let program = live_command(&dir, "2")
        .arg("--record")
        .arg(tmp("live.mcap"))
        .arg("--gnss-calibration")
        .arg(tmp("cal.json"))
        .args(["--track-line-bias", hours])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mcap = tmp("taxi.mcap");
    let generator = peer(
        "phases",
        &dir,
        &[
            "--secs",
            "30",
            "--drop-epoch",
            "7",
            "--duplicate-epoch",
            "9",
            "--mcap",
            mcap.to_str().unwrap(),
        ],
    );
    wait(generator, 90, "the generator");
    let stderr = wait(program, 30, "glass-ahrs live");

    let expect: Value =
        serde_json::from_str(&std::fs::read_to_string(tmp("expect.json")).unwrap()).unwrap();
    let want = expect["/gnss/phase"].as_array().unwrap();
    assert_eq!(expect["dropped"].as_array().unwrap().len(), 1);
    assert!(expect["duplicated"].is_u64());
    let (att, phases) = attitudes_and_phases(&tmp("live.mcap"));
    // Every complete epoch, its satellites to the digit, and a fix for each.
    assert!(want.len() >= 55, "{} epochs sent", want.len());
    assert_eq!(phases.len(), want.len(), "{stderr}");
    for ((_, got), w) in phases.iter().zip(want) {
        let sats: Vec<glass_format::SatellitePhase> =
            serde_json::from_value(w["satellites"].clone()).unwrap();
        assert_eq!(got.satellites, sats);
    }
    assert_eq!(att.len(), phases.len());
    assert!(att.iter().zip(&phases).all(|((a, _), (p, _))| a == p));
    assert!(att.iter().all(|(_, a)| a.valid), "{stderr}");

    // The same recording solved offline, causally, and without following the bias.
    let solve = |out: &str, extra: &[&str]| {
        common::ok(
            &common::bin()
                .args(["gnss", "solve"])
                .arg(tmp("live.mcap"))
                .arg("--calibration")
                .arg(tmp("cal.json"))
                .args(extra)
                .arg("-o")
                .arg(tmp(out))
                .output()
                .unwrap(),
        );
        attitudes_and_phases(&tmp(out)).0
    };
    let causal = solve("causal.mcap", &["--track-line-bias", hours, "--causal"]);
    let plain = solve("plain.mcap", &[]);
    assert_eq!(causal.len(), att.len());
    assert!(att.iter().zip(&causal).all(|((a, _), (c, _))| a == c));
    let worst = att
        .iter()
        .zip(&causal)
        .map(|((_, a), (_, c))| fix_difference(a, c))
        .fold(0.0f64, f64::max);
    // gnss solve rounds to 1e-4° (and a 1σ up to 1e-4° at least).
    assert!(
        worst <= 0.5e-4 + 1e-9,
        "live against gnss solve --causal: {worst}°"
    );
    // The follower took over: those fixes are not the untracked ones.
    let moved = att
        .iter()
        .zip(&plain)
        .filter(|((_, a), (_, p))| fix_difference(a, p) > 1e-3)
        .count();
    eprintln!(
        "{} epochs; live against gnss solve --causal at most {worst}°; {moved} moved by the follower",
        att.len()
    );
    assert!(moved >= 10, "{moved} fixes moved by the line-bias follower");
}

/// `glass-ahrs level` on a box that gets raw phases: without a calibration it says what it
/// needs; with one it solves the epochs (a simulated bench, east and level, over a real pty)
/// and its offsets are means of those solutions (each within the solutions' own range over
/// the epochs sent, and near level).
#[test]
fn level_solves_raw_phases_with_a_calibration_and_asks_for_one_without() {
    let scratch = common::scratch();
    let dir = scratch.path().to_path_buf();
    let tmp = |name: &str| dir.join(name);
    calibration_and_taxi(&dir);
    common::ok(
        &common::bin()
            .args(["sim", "--scenario", "static", "--gps", "carrier-phase"])
            .args(["--duration", "30", "--gps-hz", "2", "--heading-deg", "90"])
            .args(["--seed", "9", "-o"])
            .arg(tmp("bench.mcap"))
            .output()
            .unwrap(),
    );
    let sent_secs = 12.0;
    let level = |extra: &[&std::ffi::OsStr]| {
        let program = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
            .arg("level")
            .arg("--port")
            .arg(tmp("gps"))
            .arg("--aircraft")
            .arg(tmp("plane.toml"))
            .args(["--secs", "8", "--heading", "90"])
            .args(extra)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mcap = tmp("bench.mcap");
        let generator = peer(
            "phases",
            &dir,
            &[
                "--secs",
                &sent_secs.to_string(),
                "--settle",
                "0.3",
                "--mcap",
                mcap.to_str().unwrap(),
            ],
        );
        wait(generator, 60, "the generator");
        program.wait_with_output().unwrap()
    };
    let out = level(&[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("give --gnss-calibration"), "{stderr}");
    assert!(!tmp("plane.toml").exists());

    let cal = tmp("cal.json");
    let out = level(&["--gnss-calibration".as_ref(), cal.as_os_str()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let a = glass_ahrs::sensor::mount::Aircraft::load(&tmp("plane.toml")).unwrap();
    // The same epochs solved offline: every mean of some of them lies within their range.
    common::ok(
        &common::bin()
            .args(["gnss", "solve"])
            .arg(tmp("bench.mcap"))
            .arg("--calibration")
            .arg(&cal)
            .arg("-o")
            .arg(tmp("solved.mcap"))
            .output()
            .unwrap(),
    );
    let (att, _) = attitudes_and_phases(&tmp("solved.mcap"));
    let first = att[0].0;
    let sent: Vec<[f64; 3]> = att
        .iter()
        .filter(|(t, a)| a.valid && (t - first) as f64 * 1e-9 <= sent_secs)
        .map(|(_, a)| [wrap(a.yaw_deg - 90.0), a.pitch_deg, a.roll_deg])
        .collect();
    assert!(sent.len() >= 20, "{} solutions", sent.len());
    for (i, what) in ["heading", "pitch", "roll"].iter().enumerate() {
        let lo = sent.iter().map(|v| v[i]).fold(f64::INFINITY, f64::min);
        let hi = sent.iter().map(|v| v[i]).fold(f64::NEG_INFINITY, f64::max);
        let got = a.antenna.offset_deg[i];
        eprintln!("{what} offset {got}° (the solutions {lo}..{hi}°)");
        assert!(
            got >= lo - 1e-3 && got <= hi + 1e-3 && got.abs() < 0.8,
            "{what} offset {got}° outside the solutions' {lo}..{hi}°\n{stderr}"
        );
    }
}
