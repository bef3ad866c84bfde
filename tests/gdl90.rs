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

#[test]
fn a_replay_sends_gdl90_frames_at_their_rates_over_loopback() {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let port = socket.local_addr().unwrap().port();
    let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let mut child = common::bin()
        .args([
            "replay",
            "--headless",
            "--start",
            "300",
            "--quit-after",
            "4",
        ])
        .arg("--gdl90")
        .arg(format!("127.0.0.1:{port}"))
        .arg(&demo)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut buf = [0u8; 2048];
    let mut by_kind: BTreeMap<&str, Vec<(Instant, Vec<u8>)>> = BTreeMap::new();
    let mut datagrams = 0;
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
        !out.status.success() && err.contains("--serve ADDR or --gdl90 HOST:PORT"),
        "{err}"
    );
}
