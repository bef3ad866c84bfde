//! `cargo bench --bench display`: the cockpit frame rendered headless and read back, at the
//! tablet and small sizes, on whatever adapter `Headless` gets (lavapipe here), and the
//! latency from a gyro sample to the frame that shows it. Prints Markdown for
//! docs/display.md.

// Bench code may unwrap: a panic is a broken bench set-up.
#![allow(clippy::unwrap_used)]

use glass_core::{Ahrs, Config, Euler, GpsAttitude};
use glass_display::ui::Display;
use glass_display::ui::headless::Headless;
use nalgebra::Vector3;
use std::time::Instant;

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[v.len() - 1])
}

fn main() {
    let t = Instant::now();
    let mut gpu = Headless::new().unwrap();
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    gpu.render(&Display::at(0.0, 0.0, 0.0), 1280, 800).unwrap();
    let first_ms = t.elapsed().as_secs_f64() * 1e3;
    println!("## Frame render + readback (adapter: {})\n", gpu.adapter());
    println!("| measure | value |");
    println!("|---|---|");
    println!("| GPU, egui and pipelines set up | {setup_ms:.0} ms |");
    println!("| first frame, 1280×800 | {first_ms:.0} ms |");
    for (w, h) in [(1280u32, 800u32), (800, 480)] {
        let times: Vec<f64> = (0..300)
            .map(|i| {
                let f = i as f32;
                let mut d = Display::at(
                    f * 1.3 % 360.0,
                    (f * 0.37).sin() * 30.0,
                    (f * 0.21).sin() * 60.0,
                );
                if i % 50 == 0 {
                    d.mode = glass_core::Mode::Coasting;
                    d.aided = [false; 3];
                    d.coast_secs = f64::from(i);
                }
                let t = Instant::now();
                std::hint::black_box(gpu.render(&d, w, h).unwrap());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let (median, worst) = stats(times);
        println!("| {w}×{h}, median / worst of 300 | {median:.1} / {worst:.1} ms |");
    }

    // Gyro sample in → frame that shows it out (fusion, estimate, UI, render, readback).
    let mut filter = Ahrs::new(Config::default()).unwrap();
    let mut t_ns = 0u64;
    for k in 0..400u64 {
        t_ns += 50_000_000;
        filter.propagate(t_ns, &Vector3::new(0.0, 0.0, 0.05));
        if k % 10 == 0 {
            let _ = filter.correct(
                t_ns,
                &GpsAttitude {
                    attitude: Euler::from_degrees((k as f64) * 0.143, 0.0, 0.0),
                    valid: true,
                    sigma_rad: None,
                    slow_sigma_rad: None,
                },
            );
        }
    }
    let latencies: Vec<f64> = (0..200)
        .map(|_| {
            t_ns += 50_000_000;
            let t = Instant::now();
            filter.propagate(t_ns, &Vector3::new(0.0, 0.0, 0.05));
            let d = Display::from_estimate(&filter.estimate(), 0.0, false, None);
            std::hint::black_box(gpu.render(&d, 1280, 800).unwrap());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    let (median, worst) = stats(latencies);
    println!(
        "| gyro sample → frame read back, 1280×800, median / worst of 200 | {median:.1} / {worst:.1} ms |"
    );
}
