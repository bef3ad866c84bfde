//! GDL90 to an EFB app over loopback UDP: `replay --headless --gdl90 127.0.0.1:PORT` plays
//! the bundled demo flight and sends, every 50 ms, a datagram of GDL90 frames: the
//! Stratux/Levil AHRS at 20 Hz, ForeFlight's AHRS, the Ownship and the Geometric Altitude
//! at 5 Hz, the Heartbeat and ForeFlight's ID at 1 Hz. Every frame's FCS checks; the
//! attitude is the replay's (aided at 300 s of the demo: level-ish flight, valid fields).
//! The values of every message are checked by an independent decoder in
//! `tests/python/test_gdl90.py`.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_ahrs::gdl90::{FLAG, unframe};
use std::collections::BTreeMap;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// The frames of one datagram, each read back (flags, escapes, FCS).
fn frames(datagram: &[u8]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < datagram.len() {
        assert_eq!(
            datagram[i], FLAG,
            "a frame starts with a flag: {datagram:02x?}"
        );
        let end = i + 1 + datagram[i + 1..].iter().position(|b| *b == FLAG).unwrap();
        out.push(unframe(&datagram[i..=end]).unwrap());
        i = end + 1;
    }
    out
}

/// The bundled demo flight.
fn demo_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap")
}

/// `replay --headless --start 300 --quit-after SECS` of the demo flight (aided in level-ish
/// flight there, with its GPS fix) with `args`; stdout dropped, stderr piped.
fn demo_from_300(quit_after: u32, args: &[&str]) -> std::process::Child {
    common::bin()
        .args(["replay", "--headless", "--start", "300", "--quit-after"])
        .arg(quit_after.to_string())
        .args(args)
        .arg(demo_path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_replay_sends_gdl90_frames_at_their_rates_over_loopback() {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let port = socket.local_addr().unwrap().port();
    let demo = demo_path();
    let mut child = demo_from_300(4, &["--gdl90", &format!("127.0.0.1:{port}")]);
    let mut buf = [0u8; 2048];
    let mut by_kind: BTreeMap<&str, Vec<(Instant, Vec<u8>)>> = BTreeMap::new();
    let mut datagrams = 0;
    let mut wire = Vec::new();
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(6) {
        let Ok((n, _)) = socket.recv_from(&mut buf) else {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            continue;
        };
        assert!(n < 1500, "a datagram of {n} bytes");
        datagrams += 1;
        for f in frames(&buf[..n]) {
            let kind = match (f[0], f.get(1)) {
                (0x00, _) => "heartbeat",
                (0x65, Some(0)) => "foreflight id",
                (0x65, Some(1)) => "foreflight ahrs",
                (0x4C, _) => "stratux ahrs",
                (0x0A, _) => "ownship",
                (0x0B, _) => "geo altitude",
                _ => "other",
            };
            by_kind.entry(kind).or_default().push((Instant::now(), f));
        }
        wire.extend(wire_frames(&buf[..n]));
    }
    let status = child.wait().unwrap();
    let stderr = std::io::read_to_string(child.stderr.take().unwrap()).unwrap();
    assert!(status.success(), "{stderr}");
    let count = |k: &str| by_kind.get(k).map_or(0, Vec::len);
    eprintln!(
        "{datagrams} datagrams; {:?}",
        by_kind
            .iter()
            .map(|(k, v)| (*k, v.len()))
            .collect::<Vec<_>>()
    );
    // About 4 s of sending: 80 Stratux, 20 ForeFlight AHRS, ownship reports and
    // geometric altitudes (the demo has its GPS fix at 300 s), 4 heartbeats and IDs.
    assert!((60..=90).contains(&count("stratux ahrs")), "{by_kind:?}");
    for kind in ["foreflight ahrs", "ownship", "geo altitude"] {
        assert!((14..=23).contains(&count(kind)), "{kind}: {by_kind:?}");
    }
    assert!((3..=5).contains(&count("heartbeat")), "{by_kind:?}");
    assert_eq!(count("heartbeat"), count("foreflight id"));
    assert_eq!(count("other"), 0);
    let beat = &by_kind["heartbeat"].last().unwrap().1;
    assert!(
        beat[1] & 0x80 != 0,
        "the heartbeat says the GPS position is valid"
    );
    // At 300 s the demo's filter is aided in level flight: valid attitude, a true heading.
    let ff = &by_kind["foreflight ahrs"].last().unwrap().1;
    let roll = i16::from_be_bytes([ff[2], ff[3]]);
    let pitch = i16::from_be_bytes([ff[4], ff[5]]);
    let heading = u16::from_be_bytes([ff[6], ff[7]]);
    assert!(roll != 0x7FFF && roll.abs() <= 900, "roll {roll}");
    assert!(pitch != 0x7FFF && pitch.abs() <= 300, "pitch {pitch}");
    assert!(heading < 3600, "heading {heading:#x}");
    let st = &by_kind["stratux ahrs"].last().unwrap().1;
    assert_eq!(i16::from_be_bytes([st[4], st[5]]), roll);
    assert_eq!(i16::from_be_bytes([st[6], st[7]]), pitch);
    the_gdl90_crate_reads_them(&wire, &demo);
}

/// A datagram's frames as sent (flags and escapes included).
fn wire_frames(datagram: &[u8]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < datagram.len() {
        let end = i + 1 + datagram[i + 1..].iter().position(|b| *b == FLAG).unwrap();
        out.push(datagram[i..=end].to_vec());
        i = end + 1;
    }
    out
}

/// The `gdl90` crate (crates.io, a decoder of its own) reads every Heartbeat, Ownship and
/// Geometric Altitude it can: its positions, speeds, tracks, NIC/NACp and call signs are the
/// demo's `/gps/fix` near the playhead (300 s, and the few seconds played). Its limits:
/// it reads the FCS before undoing escapes, so a frame whose FCS holds a 0x7D or 0x7E
/// fails its check there (our decoder and the Python one read those); it has no ForeFlight
/// or Stratux messages; it reads the pressure altitude 0xFFF ("none") as a number and the
/// geometric altitude byte-swapped.
fn the_gdl90_crate_reads_them(wire: &[Vec<u8>], demo: &std::path::Path) {
    use gdl90::datalink::Gdl90DatalinkMessage as M;
    use gdl90::types::report::VelocityType;
    let fixes: Vec<glass_core::GpsFix> = glass_format::Reader::open(demo)
        .unwrap()
        .filter_map(|r| {
            let r = r.unwrap();
            let t = r.log_time_ns() as f64 / 1e9;
            match r.decode().unwrap() {
                Some(glass_format::Message::GpsFix(f)) if (299.0..=307.0).contains(&t) => Some(f),
                _ => None,
            }
        })
        .collect();
    assert!(fixes.len() >= 30, "{}", fixes.len());
    let lsb = 180.0 / f64::from(1u32 << 23);
    let (mut read, mut fcs_escaped, mut ownships, mut altitudes) = (0, 0, 0, 0);
    for w in wire.iter().filter(|w| [0x00, 0x0A, 0x0B].contains(&w[1])) {
        let fcs_escaped_here = w[w.len() - 3] == 0x7D || w[w.len() - 4] == 0x7D;
        let Ok(m) = gdl90::read_raw(w) else {
            assert!(fcs_escaped_here, "the gdl90 crate refused {w:02x?}");
            fcs_escaped += 1;
            continue;
        };
        read += 1;
        match m.message_data {
            M::Heartbeat { status_byte_1, .. } => {
                assert!(status_byte_1.gps_pos_valid() && status_byte_1.uat_initialized());
            }
            M::OwnshipReport { report } => {
                ownships += 1;
                let (lat, lon) = (f64::from(report.latitude()), f64::from(report.longitude()));
                // The crate's f32 degrees: within an LSB and f32's rounding at 122°.
                let f = fixes
                    .iter()
                    .min_by(|a, b| {
                        let d = |f: &glass_core::GpsFix| {
                            (f.lat_deg - lat).abs() + (f.lon_deg - lon).abs()
                        };
                        d(a).total_cmp(&d(b))
                    })
                    .unwrap();
                assert!((f.lat_deg - lat).abs() <= lsb + 1e-5, "{} {lat}", f.lat_deg);
                assert!((f.lon_deg - lon).abs() <= lsb + 1e-5, "{} {lon}", f.lon_deg);
                let v = report.velocity();
                let VelocityType::Horizontal(kt) = v.h_vel else {
                    panic!("no ground speed: {v:?}")
                };
                assert!((f64::from(kt) - f.ground_speed_mps * 3600.0 / 1852.0).abs() <= 0.5);
                let VelocityType::Vertical(fpm) = v.v_vel else {
                    panic!("no vertical speed: {v:?}")
                };
                assert!((f64::from(fpm) - f.vertical_speed_mps / 0.3048 * 60.0).abs() <= 32.0);
                let track = f64::from(report.track_heading()) * 360.0 / 256.0;
                let dt = (track - f.track_deg + 540.0).rem_euclid(360.0) - 180.0;
                assert!(dt.abs() <= 360.0 / 256.0, "{track} {}", f.track_deg);
                // 1.5 m 1σ: NIC 11, NACp 10.
                assert_eq!((report.nic(), report.nacp()), (11, 10));
                assert_eq!(report.call_sign().tail_number, "GLASS");
            }
            // Its altitude is read LSB first (the ICD sends it MSB first: 825 ft reads as
            // 14592): the message is known, its value not checked here (the Python decoder
            // checks it).
            M::OwnshipGeoometricAltitude { .. } => altitudes += 1,
            other => panic!("{other:?}"),
        }
    }
    eprintln!(
        "the gdl90 crate read {read} ({ownships} ownship, {altitudes} geometric altitudes); {fcs_escaped} with an escaped FCS it cannot"
    );
    assert!(ownships >= 12 && altitudes >= 12, "{ownships} {altitudes}");
}

/// A target that is not an address is refused with the option named; a headless replay
/// with neither output is refused too.
#[test]
fn a_bad_gdl90_target_is_refused() {
    let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let out = common::bin()
        .args([
            "replay",
            "--headless",
            "--quit-after",
            "1",
            "--gdl90",
            "no-port-here",
        ])
        .arg(&demo)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--gdl90 no-port-here"),
        "{err}"
    );
    // Headless with nothing to send to says what it needs.
    let out = common::bin()
        .args(["replay", "--headless", "--quit-after", "1"])
        .arg(&demo)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("--serve ADDR, --gdl90 HOST:PORT, --gdl90-discover or --rpyl"),
        "{err}"
    );
    // A discovery address that is not one, and a forget time out of range.
    for (args, says) in [
        (
            ["--gdl90-discover=anywhere", "--gdl90-forget-after=9"],
            "--gdl90-discover anywhere: not an address",
        ),
        (
            ["--gdl90-discover=127.0.0.1:0", "--gdl90-forget-after=0"],
            "--gdl90-forget-after 0: give a number of seconds",
        ),
    ] {
        let out = common::bin()
            .args(["replay", "--headless", "--quit-after", "1"])
            .args(args)
            .arg(&demo)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(says), "{err}");
    }
}

/// The stderr lines of a child, gathered as they come.
fn gather(stderr: std::process::ChildStderr) -> std::sync::Arc<std::sync::Mutex<Vec<String>>> {
    use std::io::BufRead;
    let lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let l2 = std::sync::Arc::clone(&lines);
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            l2.lock().unwrap().push(line);
        }
    });
    lines
}

/// Waits up to `secs` for a line with `text`, and returns it.
fn wait_for(lines: &std::sync::Mutex<Vec<String>>, text: &str, secs: f64) -> String {
    let t0 = Instant::now();
    loop {
        if let Some(l) = lines
            .lock()
            .unwrap()
            .iter()
            .rev()
            .find(|l| l.contains(text))
        {
            return l.clone();
        }
        assert!(
            t0.elapsed().as_secs_f64() < secs,
            "no line with {text:?} in {secs} s: {:?}",
            lines.lock().unwrap()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The datagrams waiting on `s` (each one's frames checked), read for `secs`.
fn datagrams_on(s: &UdpSocket, secs: f64) -> usize {
    let mut buf = [0u8; 2048];
    let mut n = 0;
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < secs {
        if let Ok(len) = s.recv(&mut buf) {
            assert!(!frames(&buf[..len]).is_empty());
            n += 1;
        }
    }
    n
}

/// ForeFlight's broadcast from `s`, naming its own port, to the box.
fn announce(s: &UdpSocket, box_addr: std::net::SocketAddr) {
    let port = s.local_addr().unwrap().port();
    let json = format!(r#"{{"App":"ForeFlight","GDL90":{{"port":{port}}}}}"#);
    s.send_to(json.as_bytes(), box_addr).unwrap();
}

/// Sends the box a broadcast that is not JSON, one with no port, and one too long that
/// names a real listener (returned): none may make the box send anywhere.
fn bad_broadcasts(box_addr: std::net::SocketAddr) -> UdpSocket {
    let victim = UdpSocket::bind("127.0.0.1:0").unwrap();
    victim
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let stranger = UdpSocket::bind("127.0.0.1:0").unwrap();
    stranger.send_to(b"GDL90 please", box_addr).unwrap();
    stranger
        .send_to(br#"{"App":"ForeFlight"}"#, box_addr)
        .unwrap();
    let mut long = format!(
        r#"{{"App":"ForeFlight","GDL90":{{"port":{}}}}}"#,
        victim.local_addr().unwrap().port()
    )
    .into_bytes();
    long.resize(1100, b' ');
    stranger.send_to(&long, box_addr).unwrap();
    victim
}

/// The first app falls silent; the rest keep broadcasting (twice a second here). After the
/// forget time it is forgotten and sent nothing more, and the 17th takes its place.
fn the_silent_one_is_forgotten(
    apps: &[UdpSocket],
    lines: &std::sync::Mutex<Vec<String>>,
    box_addr: std::net::SocketAddr,
) {
    let announce = |s: &UdpSocket| announce(s, box_addr);
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(4) {
        for a in &apps[1..] {
            announce(a);
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    wait_for(lines, "silent, forgotten", 1.0);
    assert!(
        lines
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.starts_with("GDL90: ForeFlight at 127.0.0.2:")
                && l.ends_with("silent, forgotten")),
        "{:?}",
        lines.lock().unwrap()
    );
    wait_for(lines, "found at 127.0.0.18:", 1.0);
    // Drain what was sent before; from now on the first app gets nothing, the 17th GDL90.
    datagrams_on(&apps[0], 0.1);
    datagrams_on(&apps[16], 0.1);
    for a in &apps[1..] {
        announce(a);
    }
    assert_eq!(
        datagrams_on(&apps[0], 1.0),
        0,
        "a forgotten app is sent nothing"
    );
    assert!(datagrams_on(&apps[16], 0.5) >= 5);
}

/// ForeFlight's discovery against fake EFB apps on loopback: each app, a socket of its own
/// at 127.0.0.N, broadcasts ForeFlight's JSON (naming its own port) to the box's discovery
/// address, as ForeFlight does on UDP 63093 every 5 s. The box sends GDL90 to the first 16
/// at their own address and port and to no 17th; a malformed broadcast and an oversized one
/// (naming a real listener's port) change nothing and are counted; an app that falls silent
/// is forgotten after `--gdl90-forget-after` and sent nothing more, and the 17th, still
/// broadcasting, takes its place.
#[test]
fn discovered_efb_apps_get_gdl90_within_the_bounds() {
    let mut child = demo_from_300(
        30,
        &[
            "--gdl90-discover",
            "127.0.0.1:0",
            "--gdl90-forget-after",
            "2",
        ],
    );
    let lines = gather(child.stderr.take().unwrap());
    let line = wait_for(&lines, "(discovery)", 10.0);
    let at = line
        .split("heard at ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .unwrap()
        .to_owned();
    let box_addr: std::net::SocketAddr = at.parse().unwrap();
    // Seventeen apps, each at an address of its own on loopback.
    let apps: Vec<UdpSocket> = (0..=16)
        .map(|i| {
            let s = UdpSocket::bind(format!("127.0.0.{}:0", 2 + i)).unwrap();
            s.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
            s
        })
        .collect();
    let announce = |s: &UdpSocket| announce(s, box_addr);
    for a in &apps {
        announce(a);
        // In order: the 17th is the one over the limit.
        std::thread::sleep(Duration::from_millis(5));
    }
    let victim = bad_broadcasts(box_addr);
    wait_for(&lines, "found at 127.0.0.17:", 5.0);
    // Each app broadcasts again, as ForeFlight keeps doing; the first 16 get GDL90 at
    // about 20 datagrams a second, the 17th and the victim none.
    for a in &apps {
        announce(a);
    }
    let got: Vec<usize> = apps.iter().map(|a| datagrams_on(a, 0.1)).collect();
    std::thread::sleep(Duration::from_millis(500));
    let got: Vec<usize> = apps
        .iter()
        .zip(got)
        .map(|(a, n)| n + datagrams_on(a, 0.05))
        .collect();
    for (i, n) in got.iter().enumerate().take(16) {
        assert!(*n >= 5, "app {i}: {n} datagrams; {got:?}");
    }
    assert_eq!(got[16], 0, "the 17th app is over the limit: {got:?}");
    assert_eq!(
        datagrams_on(&victim, 0.2),
        0,
        "an oversized broadcast was obeyed"
    );
    let ignored = wait_for(&lines, "2 malformed, 1 oversized, 0 from off", 3.0);
    assert!(!ignored.contains(", 0 over the 16"), "{ignored}");
    assert!(
        !lines
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains("found at 127.0.0.18:")),
        "{:?}",
        lines.lock().unwrap()
    );
    the_silent_one_is_forgotten(&apps, &lines, box_addr);
    child.kill().unwrap();
    let _ = child.wait();
}
