//! `cargo bench --bench allan`: `glass-ahrs allan` on a 10-hour bench record at 100 Hz
//! (3.6 M samples per axis, made by `sim --scenario static`), with and without the chart.
//! Prints Markdown for docs/tuning.md.

// Bench code may unwrap: a panic is a broken bench set-up.
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::time::Instant;

fn main() {
    let dir = std::env::temp_dir().join(format!("glass-ahrs-bench-allan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("static-10h-100hz.mcap");
    let bin = env!("CARGO_BIN_EXE_glass-ahrs");
    let status = Command::new(bin)
        .args([
            "sim",
            "--scenario",
            "static",
            "--gyro-hz",
            "100",
            "--duration",
            "36000",
        ])
        .args(["--seed", "1", "-o"])
        .arg(&rec)
        .status()
        .unwrap();
    assert!(status.success());
    let size_mb = std::fs::metadata(&rec).unwrap().len() as f64 / 1e6;
    println!("| run (10 h at 100 Hz, {size_mb:.0} MB) | wall time |");
    println!("|---|---|");
    for (name, extra) in [
        ("--json --no-chart", vec!["--json", "--no-chart"]),
        ("with the chart", vec![]),
    ] {
        let mut times = Vec::new();
        for _ in 0..3 {
            let t = Instant::now();
            let out = Command::new(bin)
                .arg("allan")
                .arg(&rec)
                .args(&extra)
                .args(["--chart"])
                .arg(dir.join("chart.png"))
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        println!("| allan {name}, median of 3 | {:.2} s |", times[1]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
