//! `cargo bench --bench record`: `fuse` throughput on a 2.5-hour flight and seek latency of
//! the replay index, the figures in docs/recordings.md. Prints Markdown.

// Bench code may unwrap: a panic is a broken bench set-up.
#![allow(clippy::unwrap_used)]

use glass_ahrs::pass::fuse;
use glass_ahrs::replay::Replay;
use glass_ahrs::simulate::write_simulation;
use glass_core::Config;
use glass_core::FilterOptions;
use glass_sim::rng::Rng;
use glass_sim::{Scenario, SimOptions};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn worst(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// Runs `glass-ahrs fuse input -o output`; wall seconds and, where GNU time is installed,
/// the peak memory in MB.
fn run_fuse(input: &Path, output: &Path) -> (f64, Option<f64>) {
    let exe = Path::new(env!("CARGO_BIN_EXE_glass-ahrs"));
    let timed = Path::new("/usr/bin/time").exists();
    let mut cmd = if timed {
        let mut c = Command::new("/usr/bin/time");
        c.args(["-f", "%M"]).arg(exe);
        c
    } else {
        Command::new(exe)
    };
    let t = Instant::now();
    let out = cmd
        .arg("fuse")
        .arg(input)
        .arg("-o")
        .arg(output)
        .output()
        .unwrap();
    let wall = t.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let rss = timed
        .then(|| stderr.lines().last()?.trim().parse::<f64>().ok())
        .flatten()
        .map(|kb| kb / 1024.0);
    (wall, rss)
}

fn fuse_table(dir: &Path) -> std::path::PathBuf {
    let raw = dir.join("flight-2h30.mcap");
    let fused = dir.join("flight-2h30-fused.mcap");
    let mut opts = SimOptions::new(Scenario::Flight, 1);
    opts.duration_secs = Some(9000.0);
    opts.accel = false;
    let t = Instant::now();
    write_simulation(&opts, &raw).unwrap();
    let sim_s = t.elapsed().as_secs_f64();
    let runs: Vec<(f64, Option<f64>)> = (0..5).map(|_| run_fuse(&raw, &fused)).collect();
    let wall: Vec<f64> = runs.iter().map(|r| r.0).collect();
    let rss = runs.iter().filter_map(|r| r.1).fold(0.0, f64::max);
    let options = FilterOptions::default();
    let inproc: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            fuse(
                &raw,
                &fused,
                &options,
                |w| eprintln!("warning: {w}"),
                |_| {},
            )
            .unwrap();
            t.elapsed().as_secs_f64()
        })
        .collect();
    // Memory must not grow with the file: the same command on the 20-minute flight.
    let short = dir.join("flight-20min.mcap");
    write_simulation(&SimOptions::new(Scenario::Flight, 1), &short).unwrap();
    let (_, short_rss) = run_fuse(&short, &dir.join("flight-20min-fused.mcap"));
    let mb = |p: &Path| std::fs::metadata(p).unwrap().len() as f64 / 1e6;
    println!("## fuse, 2.5-hour flight (180 000 gyro, 18 000 GPS, 90 000 truth messages)\n");
    println!("| measure | value |");
    println!("|---|---|");
    println!(
        "| input file | {:.1} MB (made by sim in {sim_s:.2} s) |",
        mb(&raw)
    );
    println!("| output file | {:.1} MB |", mb(&fused));
    println!(
        "| `glass-ahrs fuse` wall time, median / worst of 5 | {:.3} / {:.3} s |",
        median(wall.clone()),
        worst(&wall)
    );
    println!(
        "| `pass::fuse` in-process, median of 5 | {:.3} s |",
        median(inproc)
    );
    if rss > 0.0 {
        println!("| peak memory (max RSS) | {rss:.1} MB |");
    }
    if let Some(r) = short_rss {
        println!("| peak memory on the 20-minute flight, for comparison | {r:.1} MB |");
    }
    raw
}

fn seek_table(raw: &Path, secs: f64, title: &str) {
    let t = Instant::now();
    let replay = Replay::open(raw, |_| Config::default()).unwrap();
    let open_s = t.elapsed().as_secs_f64();
    let mut rng = Rng::new(3);
    let seeks: Vec<f64> = (0..200)
        .map(|_| {
            let at = (rng.uniform() * secs * 1e9) as u64;
            let t = Instant::now();
            std::hint::black_box(replay.state_at(at).unwrap());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    println!("\n## {title}\n");
    println!("| measure | value |");
    println!("|---|---|");
    println!(
        "| open: one fusion pass, {} checkpoints | {:.0} ms |",
        replay.checkpoints(),
        open_s * 1e3
    );
    println!(
        "| state at a random time, median / worst of 200 | {:.1} / {:.1} ms |",
        median(seeks.clone()),
        worst(&seeks)
    );
}

/// Ten times the flight: the replay keeps at most 64 checkpoints, so they are further
/// apart and a seek fuses more.
fn long_seek_table(dir: &Path) {
    let raw = dir.join("flight-25h.mcap");
    let mut opts = SimOptions::new(Scenario::Flight, 1);
    opts.duration_secs = Some(90_000.0);
    opts.accel = false;
    write_simulation(&opts, &raw).unwrap();
    seek_table(
        &raw,
        90_000.0,
        "Seeking in a 25-hour recording (ten times the flight)",
    );
    let _ = std::fs::remove_file(&raw);
}

fn main() {
    let dir = std::env::temp_dir().join("glass-ahrs-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let raw = fuse_table(&dir);
    seek_table(&raw, 9000.0, "Seeking in the same recording (replay index)");
    long_seek_table(&dir);
}
