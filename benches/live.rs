//! `cargo bench --bench live`: `glass-ahrs live --headless` on a real pseudo-terminal fed
//! 1 kHz `$GYRO` lines and 10 Hz NAV-ATT for 20 s by `tests/python/sensor_peer.py` (about
//! 46 kB/s: half of what a 921600-baud link carries), with and without a recording. Prints
//! Markdown for docs/sensors.md: samples sent and fused, and the process's CPU use.

// Bench code may unwrap: a panic is a broken bench set-up.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::{Command, Stdio};

fn run(record: bool) -> (u64, u64, String) {
    let dir = std::env::temp_dir().join(format!(
        "glass-ahrs-bench-live-{}-{record}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut live = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"));
    live.arg("live")
        .arg("--port")
        .arg(format!("{}:921600", dir.join("gps").display()))
        .args(["--headless", "--exit-when-idle", "1.5"]);
    if record {
        live.arg("--record").arg(dir.join("live.mcap"));
    }
    let live = live.stderr(Stdio::piped()).spawn().unwrap();
    let peer = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/sensor_peer.py"))
        .args(["rate", "--secs", "20", "--link"])
        .arg(dir.join("gps"))
        .arg("--out")
        .arg(&dir)
        .status()
        .unwrap();
    assert!(peer.success());
    let out = live.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let timeline: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("timeline.json")).unwrap()).unwrap();
    let sent = timeline["gyro"].as_u64().unwrap();
    let fused = err
        .lines()
        .find_map(|l| {
            l.strip_prefix("live: ")?
                .split(" gyro samples")
                .next()?
                .parse()
                .ok()
        })
        .unwrap_or(0);
    let cpu = err
        .lines()
        .find(|l| l.contains("of CPU"))
        .unwrap_or("")
        .trim_start_matches("live: ")
        .to_owned();
    (sent, fused, cpu)
}

fn main() {
    println!("| run | gyro samples sent | fused | CPU |");
    println!("|---|---|---|---|");
    for record in [false, true] {
        let (sent, fused, cpu) = run(record);
        println!(
            "| {} | {sent} | {fused} | {cpu} |",
            if record {
                "with --record"
            } else {
                "no recording"
            }
        );
    }
}
