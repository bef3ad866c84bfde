//! The `sim`, `fuse` and `eval` commands end to end, through the real binary and real MCAP
//! files, including what they say about bad input.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_format::{Message, Reader, Topic};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

mod common;
use common::{bin, ok};

fn topic_counts(path: &Path) -> BTreeMap<String, usize> {
    let mut counts = BTreeMap::new();
    for rec in Reader::open(path).unwrap() {
        let rec = rec.unwrap();
        *counts.entry(rec.topic_name().to_string()).or_insert(0) += 1;
    }
    counts
}

/// What a failed start of [`windowed`] says.
const XVFB: &str = "xvfb-run (Debian's xvfb; tests/run installs it)";

/// The binary in a window on a fresh Xvfb screen of `size` (`WxH`), 24-bit.
fn windowed(size: &str) -> Command {
    let mut c = Command::new("xvfb-run");
    c.args(["-a", "-s", &format!("-screen 0 {size}x24")])
        .arg(env!("CARGO_BIN_EXE_glass-ahrs"));
    c
}

#[test]
fn sim_fuse_eval_round_trip() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let raw = tmp("taxi.mcap");
    let fused = tmp("taxi-fused.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "taxi", "--seed", "3", "-o"])
        .arg(&raw)
        .output()
        .unwrap());
    let input = topic_counts(&raw);
    assert_eq!(input.get("/ahrs/attitude"), None);
    assert!(input["/imu/gyro"] > 4000 && input["/gps/attitude"] > 400);

    ok(&bin()
        .arg("fuse")
        .arg(&raw)
        .arg("-o")
        .arg(&fused)
        .output()
        .unwrap());
    let output = topic_counts(&fused);
    // Every input message is kept, and there is one attitude per gyro sample.
    for (topic, n) in &input {
        assert_eq!(output[topic], *n, "{topic}");
    }
    assert_eq!(output["/ahrs/attitude"], input["/imu/gyro"]);
    // Every attitude message decodes and is in range.
    for rec in Reader::open(&fused).unwrap() {
        let rec = rec.unwrap();
        if let Ok(Some(Message::Attitude(a))) = rec.decode() {
            assert!((0.0..360.0).contains(&a.yaw_deg));
            assert!((-90.0..=90.0).contains(&a.pitch_deg));
            assert!(a.roll_deg > -180.0 && a.roll_deg <= 180.0);
        }
    }

    let json = ok(&bin()
        .arg("eval")
        .arg(&fused)
        .arg("--json")
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    for key in ["yaw", "pitch", "roll"] {
        let rms = v["aided"]["rms_deg"][key].as_f64().unwrap();
        assert!(rms > 0.0 && rms < 0.15, "{key} rms {rms}");
        let inside = v["within_1sigma"][key].as_f64().unwrap();
        assert!((0.5..0.85).contains(&inside), "{key} inside 1σ {inside}");
    }
    assert!(v["bias_convergence_s"].as_f64().unwrap() < 150.0);
    assert!(v["aligned_at_s"].as_f64().is_some());

    // Re-fusing a fused file replaces its attitude instead of doubling it.
    let again = tmp("taxi-fused-twice.mcap");
    ok(&bin()
        .arg("fuse")
        .arg(&fused)
        .arg("-o")
        .arg(&again)
        .output()
        .unwrap());
    assert_eq!(topic_counts(&again)["/ahrs/attitude"], input["/imu/gyro"]);

    let text = ok(&bin().arg("eval").arg(&fused).output().unwrap());
    assert!(text.contains("aided rms"), "{text}");
}

#[test]
fn a_seed_makes_the_same_recording_byte_for_byte() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let a = tmp("seed-a.mcap");
    let b = tmp("seed-b.mcap");
    let c = tmp("seed-c.mcap");
    for (path, seed) in [(&a, "11"), (&b, "11"), (&c, "12")] {
        ok(&bin()
            .args(["sim", "--scenario", "taxi", "--seed", seed, "-o"])
            .arg(path)
            .output()
            .unwrap());
    }
    let read = |p: &Path| std::fs::read(p).unwrap();
    assert_eq!(read(&a), read(&b));
    assert_ne!(read(&a), read(&c));
}

#[test]
fn the_paper_filter_is_selectable() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let raw = tmp("flight-paper.mcap");
    let fused = tmp("flight-paper-fused.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "taxi", "--seed", "4", "-o"])
        .arg(&raw)
        .output()
        .unwrap());
    ok(&bin()
        .arg("fuse")
        .arg(&raw)
        .arg("-o")
        .arg(&fused)
        .arg("--paper")
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&ok(&bin()
        .arg("eval")
        .arg(&fused)
        .arg("--json")
        .output()
        .unwrap()))
    .unwrap();
    // The paper's constant gain needs minutes to align; the taxi run is 245 s.
    let aligned = v["aligned_at_s"].as_f64();
    assert!(aligned.is_none_or(|t| t > 150.0), "{aligned:?}");
}

#[test]
fn bad_input_gets_one_clear_sentence() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let missing = tmp("does-not-exist.mcap");
    let out = bin()
        .arg("fuse")
        .arg(&missing)
        .arg("-o")
        .arg(tmp("x.mcap"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does-not-exist.mcap"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let junk = tmp("junk.mcap");
    std::fs::write(&junk, b"this is not an mcap file at all, just text").unwrap();
    let out = bin().arg("eval").arg(&junk).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("junk.mcap") && err.contains("MCAP"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let raw = tmp("no-truth.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "taxi", "-o"])
        .arg(&raw)
        .output()
        .unwrap());
    let out = bin().arg("eval").arg(&raw).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("run `glass-ahrs fuse`"));

    let sim_fails_with = |flag: &str, value: &str, says: &str| {
        let out = bin()
            .args(["sim", "--scenario", "flight", flag, value, "-o"])
            .arg(tmp("bad.mcap"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{err}");
    };
    sim_fails_with("--gps-dropout", "1.5", "--gps-dropout");
    sim_fails_with("--gps-hz", "3", "whole multiple");
}

#[test]
fn schemas_are_json_and_name_every_required_field() {
    for topic in Topic::ALL {
        let schema: serde_json::Value = serde_json::from_str(topic.schema()).unwrap();
        assert_eq!(schema["title"], topic.schema_name());
        for field in schema["required"].as_array().unwrap() {
            let name = field.as_str().unwrap();
            assert!(schema["properties"][name].is_object(), "{topic:?}: {name}");
        }
    }
}

fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    (info.width, info.height)
}

#[test]
fn render_writes_frames_of_an_attitude_and_of_a_recording() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let out = tmp("frame.png");
    ok(&bin()
        .args([
            "render", "--yaw", "359", "--pitch", "-5", "--roll", "30", "--flag", "gps-lost",
        ])
        .args(["--size", "640x400", "-o"])
        .arg(&out)
        .output()
        .unwrap());
    assert_eq!(png_size(&out), (640, 400));
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let out2 = tmp("frame-demo.png");
    ok(&bin()
        .arg("render")
        .arg(&demo)
        .args(["--at", "500", "--size", "320x200", "-o"])
        .arg(&out2)
        .output()
        .unwrap());
    assert_eq!(png_size(&out2), (320, 200));
    // Bad sizes and times are one sentence each.
    let bad = bin()
        .args(["render", "--size", "12x9000", "-o"])
        .arg(tmp("x.png"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--size"));
    let late = bin()
        .arg("render")
        .arg(&demo)
        .args(["--at", "99999", "-o"])
        .arg(tmp("x.png"))
        .output()
        .unwrap();
    assert!(!late.status.success());
    assert!(String::from_utf8_lossy(&late.stderr).contains("outside the recording"));
}

#[test]
fn without_a_display_the_window_says_so_and_points_to_render() {
    let out = bin()
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no display") && err.contains("glass-ahrs render"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

fn png_pixels(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// One renderer, two hosts: the real eframe window (under Xvfb, read back by eframe's
/// screenshot) and the headless host show byte-identical pixels for the same paused moment
/// of a replay, here coasting through the demo's GPS outage.
#[test]
fn the_window_shows_exactly_the_headless_frame() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let shot = tmp("window.png");
    let run = windowed("1280x1024")
        .arg("replay")
        .arg(&demo)
        .args(["--paused", "--start", "540", "--screenshot"])
        .arg(&shot)
        .output()
        .expect(XVFB);
    ok(&run);
    let (w, h, window) = png_pixels(&shot);
    let headless = tmp("headless.png");
    ok(&bin()
        .arg("render")
        .arg(&demo)
        .args(["--at", "540", "--window", "--size"])
        .arg(format!("{w}x{h}"))
        .arg("-o")
        .arg(&headless)
        .output()
        .unwrap());
    let (_, _, frame) = png_pixels(&headless);
    let differ = window
        .chunks(4)
        .zip(frame.chunks(4))
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(window.len(), frame.len());
    assert_eq!(differ, 0, "{differ} of {} pixels differ", w * h);
}

/// `render --aircraft` fuses a recording of the units' own axes turned by the file, as
/// `replay --aircraft` plays it: an aircraft file that turns nothing renders the same bytes
/// as none, for the cockpit screen and the whole window; one that turns the gyro by 3° of
/// pitch renders another frame; and without a recording it is refused.
#[test]
fn render_turns_a_recording_by_its_aircraft_file() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let (level, turned) = (tmp("level.toml"), tmp("turned.toml"));
    std::fs::write(&level, "[gyro]\ntrim_deg = [0.0, 0.0, 0.0]\n").unwrap();
    std::fs::write(&turned, "[gyro]\ntrim_deg = [0.0, 3.0, 0.0]\n").unwrap();
    let render = |extra: &[&str], aircraft: Option<&Path>, name: &str| {
        let out = tmp(name);
        let mut c = bin();
        c.arg("render").arg(&demo).args(["--at", "300"]).args(extra);
        if let Some(a) = aircraft {
            c.arg("--aircraft").arg(a);
        }
        ok(&c.arg("-o").arg(&out).output().unwrap());
        std::fs::read(&out).unwrap()
    };
    for (extra, what) in [(&[][..], "screen"), (&["--window"][..], "window")] {
        let plain = render(extra, None, &format!("{what}.png"));
        assert_eq!(
            render(extra, Some(&level), &format!("{what}-level.png")),
            plain,
            "{what}: a file that turns nothing"
        );
        assert_ne!(
            render(extra, Some(&turned), &format!("{what}-turned.png")),
            plain,
            "{what}: a gyro turned by 3°"
        );
    }
    let run = bin()
        .args(["render", "--aircraft"])
        .arg(&level)
        .arg("-o")
        .arg(tmp("none.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && stderr.contains("render --aircraft turns a recording"),
        "{stderr}"
    );
    assert!(!tmp("none.png").exists());
}

/// The live window opens under Xvfb with a port that is not there (it shows the source lost
/// and keeps retrying), and closes cleanly after `--quit-after`.
#[test]
fn the_live_window_runs_with_a_missing_port() {
    let out = windowed("1024x700")
        .args([
            "live",
            "--port",
            "/nonexistent/ttyUSB9",
            "--quit-after",
            "2",
        ])
        .output()
        .expect(XVFB);
    ok(&out);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("/nonexistent/ttyUSB9"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn live_lists_the_serial_ports() {
    let out = bin().args(["live", "--list-ports"]).output().unwrap();
    let text = ok(&out);
    // Whatever this machine has: one port a line (path, tab, kind), or a plain sentence.
    assert!(
        text == "no serial ports found\n" || text.lines().all(|l| l.split('\t').count() == 2),
        "{text}"
    );
}

/// A worker that fails is never silent: the replay's thread made to panic (the test's fail
/// point) leaves the window showing ATT FAIL, and the command says why and exits non-zero;
/// headless, serving the page, it stops with the same sentence.
#[test]
fn a_failed_replay_thread_shows_att_fail_and_fails_the_command() {
    let scratch = common::scratch();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let shot = scratch.path().join("failed.png");
    let run = windowed("1280x1024")
        .arg("replay")
        .arg(&demo)
        .args(["--start", "540", "--screenshot"])
        .arg(&shot)
        .env("GLASS_AHRS_FAIL_POINT", "player")
        .output()
        .expect(XVFB);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{stderr}");
    assert!(
        stderr.contains("the replay thread failed: fail point `player`"),
        "{stderr}"
    );
    // ATT FAIL: no sky and no ground anywhere above the bar (whose selected speed is
    // blue), a red cross.
    let (w, h, px) = png_pixels(&shot);
    let (mut sky, mut ground, mut red) = (0, 0, 0);
    for p in px[..(w * (h - 100) * 4) as usize].chunks(4) {
        let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
        sky += usize::from(b > 150 && b > r + 60);
        // Brown: green well over blue (the cross's red blended over white text, where
        // green and blue are equal, is not ground).
        ground += usize::from(r > 90 && r > b + 40 && g > 40 && g > b + 20);
        red += usize::from(r > 180 && g < 80 && b < 80);
    }
    assert!(
        sky == 0 && ground == 0 && red > 100,
        "sky {sky}, ground {ground}, red {red}"
    );

    let started = std::time::Instant::now();
    let headless = bin()
        .arg("replay")
        .arg(&demo)
        .args(["--serve", "127.0.0.1:0", "--headless", "--quit-after", "60"])
        .env("GLASS_AHRS_FAIL_POINT", "player")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&headless.stderr);
    assert!(!headless.status.success(), "{stderr}");
    assert!(
        stderr.contains("the replay thread failed: fail point `player`"),
        "{stderr}"
    );
    assert!(
        started.elapsed().as_secs_f64() < 30.0,
        "it did not stop at once"
    );
}

/// The recording writer's compressor thread made to panic: the command names it, with the
/// panic's message, and exits non-zero.
#[test]
fn a_failed_compressor_thread_is_reported_with_its_message() {
    let scratch = common::scratch();
    let out = bin()
        .args(["sim", "--scenario", "static", "--duration", "30", "-o"])
        .arg(scratch.path().join("s.mcap"))
        .env("GLASS_AHRS_FAIL_POINT", "compressor")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("the compressor thread panicked: fail point `compressor`"),
        "{stderr}"
    );
}

/// The failing runs of each command that writes: what fails, the arguments (`OUT` for the
/// output, `GOOD` a good recording, `MISSING` a file that is not there), a fail point.
const FAILING_RUNS: [(&str, &str, Option<&str>); 10] = [
    (
        "sim, its writer failing",
        "sim --scenario static --duration 30 -o OUT",
        Some("compressor"),
    ),
    ("fuse of a missing file", "fuse MISSING -o OUT", None),
    (
        "fuse, its writer failing",
        "fuse GOOD -o OUT",
        Some("compressor"),
    ),
    (
        "gnss solve of a missing file",
        "gnss solve MISSING -o OUT",
        None,
    ),
    (
        "gnss calibrate of missing files",
        "gnss calibrate MISSING MISSING MISSING -o OUT",
        None,
    ),
    ("tune of a missing file", "tune MISSING -o OUT", None),
    (
        "render of a missing file",
        "render MISSING --at 1 -o OUT",
        None,
    ),
    ("render past the end", "render GOOD --at 1e6 -o OUT", None),
    ("allan of a missing file", "allan MISSING --chart OUT", None),
    (
        "characterize thermal of a recording without temperatures",
        "characterize thermal GOOD --chart OUT",
        None,
    ),
];

/// Every command that writes a file writes it atomically: a failing run, against an
/// existing output or a new name, leaves the existing file byte for byte as it was and no
/// half-file in the folder. Failures before the output is opened (a missing input, a bad
/// value) and after (the writer's thread made to fail mid-recording) alike.
#[test]
fn a_failing_run_leaves_its_output_as_it_was_and_no_half_file() {
    let scratch = common::scratch();
    let dir = scratch.path();
    let good = dir.join("good.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "static", "--duration", "20", "-o"])
        .arg(&good)
        .output()
        .unwrap());
    let missing = dir.join("missing.mcap");
    for (what, args, fail) in FAILING_RUNS {
        for existing in [true, false] {
            let out = dir.join(if existing { "existing.out" } else { "new.out" });
            if existing {
                std::fs::write(&out, b"a good file from before").unwrap();
            }
            let before: Vec<_> = std::fs::read_dir(dir)
                .unwrap()
                .map(|e| e.unwrap().file_name())
                .collect();
            let mut cmd = bin();
            cmd.args(args.split(' ').map(|a| match a {
                "OUT" => out.clone(),
                "GOOD" => good.clone(),
                "MISSING" => missing.clone(),
                other => other.into(),
            }));
            if let Some(f) = fail {
                cmd.env("GLASS_AHRS_FAIL_POINT", f);
            }
            let run = cmd.output().unwrap();
            assert!(!run.status.success(), "{what}: it should have failed");
            if existing {
                assert_eq!(
                    std::fs::read(&out).unwrap(),
                    b"a good file from before",
                    "{what}: the existing output changed"
                );
            } else {
                assert!(
                    !out.exists(),
                    "{what}: a half-file was left at the new name"
                );
            }
            let mut after: Vec<_> = std::fs::read_dir(dir)
                .unwrap()
                .map(|e| e.unwrap().file_name())
                .collect();
            let mut before = before;
            before.sort();
            after.sort();
            assert_eq!(before, after, "{what}: files were left behind");
            let _ = std::fs::remove_file(&out);
        }
    }
}

/// An error says each of its causes once ("No such file or directory" was said twice).
#[test]
fn a_missing_file_is_said_once() {
    let scratch = common::scratch();
    let run = bin()
        .arg("fuse")
        .arg(scratch.path().join("missing.mcap"))
        .arg("-o")
        .arg(scratch.path().join("out.mcap"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert_eq!(
        stderr.matches("No such file or directory").count(),
        1,
        "{stderr}"
    );
    assert!(stderr.contains("missing.mcap"), "{stderr}");
}

/// `live --headless --quit-after` ends the session on time (it used to run on until
/// Ctrl-C); a value that is not a finite number is refused with a sentence naming it.
#[test]
fn a_headless_live_session_quits_after_the_time_given() {
    let scratch = common::scratch();
    let started = std::time::Instant::now();
    let run = bin()
        .args(["live", "--headless", "--quit-after", "1", "--port"])
        .arg(scratch.path().join("no-such-port"))
        .output()
        .unwrap();
    ok(&run);
    let secs = started.elapsed().as_secs_f64();
    assert!((0.9..15.0).contains(&secs), "{secs} s");
    let run = bin()
        .args(["live", "--headless", "--quit-after", "nan", "--port", "x"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success() && stderr.contains("--quit-after"),
        "{stderr}"
    );
}

/// A recording is the box's black box: `live --record` onto an existing file refuses with a
/// sentence naming it and leaves it as it was; `--overwrite` replaces it; `{time}` in the
/// name makes a new file each start.
#[test]
fn live_never_replaces_a_recording_silently() {
    let scratch = common::scratch();
    let dir = scratch.path();
    let port = dir.join("no-such-port");
    let live = |record: &Path, extra: &[&str]| {
        bin()
            .args(["live", "--headless", "--quit-after", "0.3", "--port"])
            .arg(&port)
            .arg("--record")
            .arg(record)
            .args(extra)
            .output()
            .unwrap()
    };
    let old = dir.join("flight.mcap");
    std::fs::write(&old, b"yesterday's flight").unwrap();
    let run = live(&old, &[]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{stderr}");
    assert!(
        stderr.contains("flight.mcap exists") && stderr.contains("--overwrite"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&old).unwrap(), b"yesterday's flight");

    ok(&live(&old, &["--overwrite"]));
    assert!(std::fs::read(&old).unwrap().starts_with(b"\x89MCAP0\r\n"));

    let pattern = dir.join("trip-{time}.mcap");
    ok(&live(&pattern, &[]));
    ok(&live(&pattern, &[]));
    let mut made: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("trip-"))
        .collect();
    made.sort();
    assert_eq!(made.len(), 2, "{made:?}");
    // trip-YYYYMMDD-HHMMSS.mcap, the second with -2 when started within the same second.
    assert!(
        made.iter()
            .all(|n| n.len() >= "trip-20261215-120000.mcap".len()),
        "{made:?}"
    );
}

/// A port's reader thread that fails is a port lost with the reason, on the console and in
/// the page's state (the source down, its line naming the failure), never a silent port.
#[test]
fn a_failed_port_reader_is_reported_as_a_lost_port_with_its_reason() {
    let scratch = common::scratch();
    let mut child = bin()
        .args([
            "live",
            "--headless",
            "--quit-after",
            "4",
            "--serve",
            "127.0.0.1:0",
            "--port",
        ])
        .arg(scratch.path().join("gps"))
        .env("GLASS_AHRS_FAIL_POINT", "port")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (addr, _) = common::served(&mut child, false);
    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/state")).unwrap();
    let until = std::time::Instant::now() + std::time::Duration::from_secs(3);
    let mut seen = None;
    while std::time::Instant::now() < until {
        let Ok(tungstenite::Message::Text(t)) = ws.read() else {
            break;
        };
        let s: glass_display::wire::State = serde_json::from_str(&t).unwrap();
        if let Some(src) = s
            .sources
            .iter()
            .find(|s| s.line.contains("reader thread failed"))
        {
            seen = Some((src.down, s.failed));
            break;
        }
    }
    drop(ws);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        seen,
        Some((true, true)),
        "the state never named the failed reader\n{stderr}"
    );
    assert!(
        stderr.contains("its reader thread failed (fail point `port`)"),
        "{stderr}"
    );
}

/// The live session's thread that fails (the window's worker): the command says why and
/// exits non-zero; the window showed ATT FAIL with the sentence meanwhile.
#[test]
fn a_failed_live_thread_fails_the_command_with_its_message() {
    let scratch = common::scratch();
    let run = windowed("1024x700")
        .args(["live", "--quit-after", "3", "--port"])
        .arg(scratch.path().join("gps"))
        .env("GLASS_AHRS_FAIL_POINT", "live")
        .output()
        .expect(XVFB);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{stderr}");
    assert!(
        stderr.contains("error: the live thread failed: fail point `live`"),
        "{stderr}"
    );
}

/// A reader that closes the pipe early (`glass-ahrs allan f.mcap | head -1`): the command
/// ends quietly with status 141, as a tool killed by SIGPIPE does, and no panic message.
#[test]
fn a_reader_that_closes_the_pipe_early_ends_the_command_quietly() {
    let scratch = common::scratch();
    let rec = scratch.path().join("bench.mcap");
    ok(&bin()
        .args(["sim", "--scenario", "static", "--duration", "60", "-o"])
        .arg(&rec)
        .output()
        .unwrap());
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let child = bin()
        .args(["allan", "--no-chart"])
        .arg(&rec)
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
