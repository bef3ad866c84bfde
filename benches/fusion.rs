//! `cargo bench --bench fusion`: cost per gyro sample, and the accuracy study whose tables
//! are in docs/fusion.md. Prints Markdown. Timings are medians of repeated passes over a
//! simulated flight held in memory.

// Bench code may unwrap: a panic is a broken bench set-up.
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/peers.rs"]
mod peers;

use ahrs::{Ahrs as _, Madgwick, Mahony};
use glass_ahrs::eval::{FusedRun, Report, fuse_simulation, rotation_error_deg};
use glass_core::GyroProfile;
use glass_core::{Ahrs, Config, GpsAttitude};
use glass_sim::{Scenario, SimEvent, SimOptions, Simulator};
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Instant;

enum Ev {
    Gyro(u64, Vector3<f64>),
    Gps(u64, GpsAttitude),
}

fn events(scenario: Scenario, seed: u64) -> Vec<Ev> {
    events_at(&SimOptions::new(scenario, seed))
}

fn events_at(options: &SimOptions) -> Vec<Ev> {
    let mut out = Vec::new();
    Simulator::new(*options).unwrap().run(|t, ev| match ev {
        SimEvent::Gyro(r) => out.push(Ev::Gyro(t, r)),
        SimEvent::Gps(g) => out.push(Ev::Gps(
            t,
            GpsAttitude {
                attitude: g.attitude,
                valid: g.valid,
                sigma_rad: None,
                slow_sigma_rad: None,
            },
        )),
        _ => {}
    });
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// ns per gyro sample over the part of the flight after `skip_secs` (steady state), GPS
/// updates included, `estimate()` per sample when `with_output`.
fn time_filter(evs: &[Ev], cfg: &Config, skip_secs: f64, with_output: bool) -> f64 {
    let skip_ns = (skip_secs * 1e9) as u64;
    let mut per_sample = Vec::new();
    for _ in 0..15 {
        let mut f = Ahrs::new(*cfg).unwrap();
        let split = evs
            .iter()
            .position(|e| matches!(e, Ev::Gyro(t, _) if *t >= skip_ns))
            .unwrap();
        for e in &evs[..split] {
            match e {
                Ev::Gyro(t, r) => f.propagate(*t, r),
                Ev::Gps(t, g) => {
                    let _ = f.correct(*t, g);
                }
            }
        }
        let mut n = 0u32;
        let start = Instant::now();
        for e in &evs[split..] {
            match e {
                Ev::Gyro(t, r) => {
                    f.propagate(*t, r);
                    n += 1;
                    if with_output {
                        black_box(f.estimate());
                    }
                }
                Ev::Gps(t, g) => {
                    let _ = black_box(f.correct(*t, g));
                }
            }
        }
        per_sample.push(start.elapsed().as_nanos() as f64 / f64::from(n));
        black_box(f.estimate());
    }
    median(per_sample)
}

fn time_peers(evs: &[Ev]) -> (f64, f64, f64) {
    let gyros: Vec<Vector3<f64>> = evs
        .iter()
        .filter_map(|e| match e {
            Ev::Gyro(_, r) => Some(*r),
            Ev::Gps(..) => None,
        })
        .collect();
    let accel = Vector3::new(0.0, 0.0, 9.81);
    let n = gyros.len() as f64;
    let mut mad = Vec::new();
    let mut mah = Vec::new();
    let mut euler = Vec::new();
    for _ in 0..15 {
        let mut m = Madgwick::new(0.05, 0.1);
        let s = Instant::now();
        for g in &gyros {
            black_box(m.update_imu(g, &accel).unwrap());
        }
        mad.push(s.elapsed().as_nanos() as f64 / n);
        let mut m = Mahony::new(0.05, 0.5, 0.0);
        let s = Instant::now();
        for g in &gyros {
            black_box(m.update_imu(g, &accel).unwrap());
        }
        mah.push(s.elapsed().as_nanos() as f64 / n);
        // A bare Euler-angle step of equation (5), for scale.
        let mut e = [0.0f64; 3];
        let s = Instant::now();
        for g in &gyros {
            let (sp, cp) = e[2].sin_cos();
            let (ct, tt) = (e[1].cos(), e[1].tan());
            e[0] += (sp / ct * g.y + cp / ct * g.z) * 0.05;
            e[1] += (cp * g.y - sp * g.z) * 0.05;
            e[2] += (g.x + sp * tt * g.y + cp * tt * g.z) * 0.05;
            black_box(&e);
        }
        euler.push(s.elapsed().as_nanos() as f64 / n);
    }
    (median(mad), median(mah), median(euler))
}

fn row(name: &str, r: &Report) -> String {
    let conv = r
        .bias_convergence_s
        .map_or("never".to_string(), |t| format!("{t:.0}"));
    format!(
        "| {name} | {:.3} / {:.3} / {:.3} | {:.2} | {conv} | {:.0} / {:.0} / {:.0} % |",
        r.aided.rms_deg.yaw,
        r.aided.rms_deg.pitch,
        r.aided.rms_deg.roll,
        r.after_alignment.rotation_max_deg,
        100.0 * r.within_1sigma.yaw,
        100.0 * r.within_1sigma.pitch,
        100.0 * r.within_1sigma.roll,
    )
}

fn runs(scenario: Scenario, cfg: &Config, gyro: GyroProfile, wrong_fix: f64) -> Vec<FusedRun> {
    (1..=5)
        .map(|seed| {
            let mut o = SimOptions::new(scenario, seed);
            o.gyro = gyro;
            o.gps.wrong_fix_probability = wrong_fix;
            fuse_simulation(&o, *cfg).unwrap()
        })
        .collect()
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = xs.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

fn summary(name: &str, runs: &[FusedRun]) {
    let reports: Vec<Report> = runs.iter().map(FusedRun::report).collect();
    for (seed, r) in reports.iter().enumerate() {
        println!("{}", row(&format!("{name}, seed {}", seed + 1), r));
    }
}

/// Largest rotation error after `after_secs`, whatever the mode, °.
fn max_rotation_after(run: &FusedRun, after_secs: f64) -> f64 {
    let after_ns = (after_secs * 1e9) as u64;
    run.truth
        .iter()
        .filter(|t| t.t_ns >= after_ns)
        .filter_map(|t| {
            let i = run.fused.partition_point(|f| f.t_ns <= t.t_ns);
            let f = run.fused.get(i.checked_sub(1)?)?;
            Some(rotation_error_deg(&f.attitude_deg, &t.attitude_deg))
        })
        .fold(0.0, f64::max)
}

fn timing_table(flight: &[Ev], gyro_hz: f64) {
    let horizon = GyroProfile::Horizon.noise_model();
    println!(
        "## Cost per gyro sample (ns, median of 15 passes, flight after 300 s, gyro {gyro_hz} Hz)\n"
    );
    println!("| filter | propagate + correct | with estimate() per sample |");
    println!("|---|---|---|");
    for (name, cfg) in [
        (
            "quaternion, constant gain in steady state (default)",
            Config::default(),
        ),
        ("paper (Euler, constant gain)", Config::paper(horizon)),
        (
            "quaternion, `mems` motion noise 1 % (the MEMS profile's filter)",
            Config {
                motion_noise: 0.01,
                ..Config::default()
            },
        ),
        (
            "quaternion, `mems` motion noise, adaptive noise and the online delay estimate",
            Config {
                motion_noise: 0.01,
                adaptive_noise: true,
                estimate_delay: true,
                ..Config::default()
            },
        ),
        (
            "quaternion, the online delay estimate alone",
            Config {
                estimate_delay: true,
                ..Config::default()
            },
        ),
        (
            "quaternion, the GPS slow-error states (0.3°, 60 s)",
            Config {
                gps_slow_error: Some(glass_core::SlowErrorStates {
                    sigma_rad: [0.3f64.to_radians(); 3],
                    tau_secs: 60.0,
                }),
                ..Config::default()
            },
        ),
        (
            "quaternion, scale-factor states",
            Config {
                rate_map_states: Some(glass_core::RateMapStates::mems(glass_core::CrossAxis::None)),
                ..Config::default()
            },
        ),
        (
            "quaternion, scale-factor and GPS slow-error states (one update of the three sets a fix)",
            Config {
                rate_map_states: Some(glass_core::RateMapStates::mems(glass_core::CrossAxis::None)),
                gps_slow_error: Some(glass_core::SlowErrorStates {
                    sigma_rad: [0.3f64.to_radians(); 3],
                    tau_secs: 60.0,
                }),
                ..Config::default()
            },
        ),
        (
            "quaternion, scale-factor and mounting states",
            Config {
                rate_map_states: Some(glass_core::RateMapStates::mems(
                    glass_core::CrossAxis::Mounting,
                )),
                ..Config::default()
            },
        ),
        (
            "quaternion, scale-factor and cross-axis states",
            Config {
                rate_map_states: Some(glass_core::RateMapStates::mems(glass_core::CrossAxis::Full)),
                ..Config::default()
            },
        ),
        (
            "quaternion, scale-factor, cross-axis and g-sensitivity states",
            Config {
                rate_map_states: Some(
                    glass_core::RateMapStates::mems(glass_core::CrossAxis::Full)
                        .with_mems_g_sensitivity(),
                ),
                ..Config::default()
            },
        ),
    ] {
        println!(
            "| {name} | {:.1} | {:.1} |",
            time_filter(flight, &cfg, 300.0, false),
            time_filter(flight, &cfg, 300.0, true)
        );
    }
    let (mad, mah, euler) = time_peers(flight);
    println!("| Madgwick update_imu (ahrs 0.8) | {mad:.1} | |");
    println!("| Mahony update_imu (ahrs 0.8) | {mah:.1} | |");
    println!("| bare f64 Euler step of eq. (5) | {euler:.1} | |\n");
}

fn accuracy_table() {
    let horizon = GyroProfile::Horizon.noise_model();
    println!(
        "## Accuracy (aided rms yaw/pitch/roll °, max rotation error °, bias convergence s, truth inside 1σ)\n"
    );
    println!("| run | aided rms ° | max rot. ° | bias conv. s | inside 1σ |");
    println!("|---|---|---|---|---|");
    let product = Config::default();
    let paper = Config::paper(horizon);
    let constant = Config {
        time_varying_gain: false,
        ..product
    };
    let open = Config {
        gating: false,
        ..product
    };
    for (name, scenario, cfg, wrong) in [
        ("flight, ours", Scenario::Flight, product, 0.0),
        ("flight, paper", Scenario::Flight, paper, 0.0),
        (
            "flight, ours with constant gain only",
            Scenario::Flight,
            constant,
            0.0,
        ),
        (
            "flight + 2 % wrong fixes, ours",
            Scenario::Flight,
            product,
            0.02,
        ),
        (
            "flight + 2 % wrong fixes, no gating",
            Scenario::Flight,
            open,
            0.02,
        ),
    ] {
        summary(name, &runs(scenario, &cfg, GyroProfile::Horizon, wrong));
    }
    println!("\n## Aerobatic: largest rotation error after 150 s, any mode (°)\n");
    println!("| filter | seed 1 | seed 2 | seed 3 | seed 4 | seed 5 |");
    println!("|---|---|---|---|---|---|");
    for (name, cfg) in [("ours", product), ("paper", paper)] {
        let cells: Vec<String> = runs(Scenario::Aerobatic, &cfg, GyroProfile::Horizon, 0.0)
            .iter()
            .map(|r| format!("{:.2}", max_rotation_after(r, 150.0)))
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    }
}

fn coasting_table() {
    let product = Config::default();
    println!(
        "\n## Coasting: 5-minute outage (error / reported 1σ, max axis, °; mean of 5 seeds)\n"
    );
    println!("| gyro | filter | 60 s | 120 s | 300 s |");
    println!("|---|---|---|---|---|");
    for gyro in [GyroProfile::Horizon, GyroProfile::Fog] {
        for (fname, cfg) in [
            (
                "ours",
                Config {
                    noise: gyro.noise_model(),
                    ..product
                },
            ),
            ("paper", Config::paper(gyro.noise_model())),
        ] {
            let reports: Vec<Report> = runs(Scenario::Outage, &cfg, gyro, 0.0)
                .iter()
                .map(FusedRun::report)
                .collect();
            let cell = |k: &str| {
                let e = mean(reports.iter().map(|r| r.outages[0].error_deg_at[k].max()));
                let s = mean(reports.iter().map(|r| r.outages[0].sigma_deg_at[k].max()));
                format!("{e:.2} / {s:.2}")
            };
            println!(
                "| {} | {fname} | {} | {} | {} |",
                gyro.name(),
                cell("60"),
                cell("120"),
                cell("300")
            );
        }
    }
}

fn peers_table() {
    println!("\n## Coordinated turns: roll / pitch rms °, flight seed 1\n");
    println!("| estimator | roll rms ° | pitch rms ° | samples |");
    println!("|---|---|---|---|");
    for r in peers::compare(Scenario::Flight, 1) {
        println!(
            "| {} | {:.3} | {:.3} | {} |",
            r.name, r.roll_rms_deg, r.pitch_rms_deg, r.samples
        );
    }
}

fn main() {
    timing_table(&events(Scenario::Flight, 1), 20.0);
    // Today's MEMS gyros run at hundreds of Hz: each fix's work spreads over 100 samples.
    let mut mems_rate = SimOptions::new(Scenario::Flight, 1);
    mems_rate.gyro_hz = 200.0;
    timing_table(&events_at(&mems_rate), 200.0);
    // `cargo bench --bench fusion -- timing`: the cost table alone.
    if std::env::args().any(|a| a == "timing") {
        return;
    }
    accuracy_table();
    coasting_table();
    peers_table();
}
