//! `glass-ahrs allan FILE.mcap`: the Allan deviation of a recording at rest, its fitted noise
//! terms, a chart, a table and `--json`.

use anyhow::{Result, bail};
use clap::Args;
use glass_core::allan::{self, Fit, Point, Term};
use glass_display::ui::allan_chart::{Curve, chart_png};
use glass_format::{Decoded, Message, Messages};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// `allan` arguments.
#[derive(Debug, Args)]
pub struct AllanArgs {
    /// A recording with `/imu/gyro` taken at rest.
    pub input: PathBuf,
    /// Print every τ, deviation, interval and fitted term as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Evaluate exactly these τ, seconds (multiples of the sample interval), e.g.
    /// `--tau 1,10,100`, instead of the octave grid.
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub tau: Option<Vec<f64>>,
    /// Analyse `/imu/accel` too.
    #[arg(long)]
    pub accel: bool,
    /// Where the chart goes; default: next to the input, `NAME-allan.png`.
    #[arg(long, value_name = "FILE.png")]
    pub chart: Option<PathBuf>,
    /// No chart (no GPU adapter needed).
    #[arg(long)]
    pub no_chart: bool,
}

/// Samples of one sensor read from a recording.
struct Series {
    times_ns: Vec<u64>,
    axes: [Vec<f64>; 3],
}

fn read(path: &Path, accel: bool) -> Result<(Series, Option<Series>)> {
    let mut gyro = Series {
        times_ns: Vec::new(),
        axes: [Vec::new(), Vec::new(), Vec::new()],
    };
    let mut acc = Series {
        times_ns: Vec::new(),
        axes: [Vec::new(), Vec::new(), Vec::new()],
    };
    let mut progress = super::Progress::new(path);
    let mut messages = Messages::open(path, super::warn)?;
    for item in &mut messages {
        let Decoded { record, message } = item?;
        progress.update(record.offset);
        match message {
            Some(Message::Gyro(g)) => {
                gyro.times_ns.push(record.log_time_ns());
                gyro.axes[0].push(g.p_dps);
                gyro.axes[1].push(g.q_dps);
                gyro.axes[2].push(g.r_dps);
            }
            Some(Message::Accel(a)) if accel => {
                acc.times_ns.push(record.log_time_ns());
                acc.axes[0].push(a.x_mps2);
                acc.axes[1].push(a.y_mps2);
                acc.axes[2].push(a.z_mps2);
            }
            _ => {}
        }
    }
    progress.finish();
    Ok((gyro, accel.then_some(acc)))
}

/// The sample interval (median spacing) and a warning when the spacing is uneven.
fn interval(path: &Path, topic: &str, times: &[u64]) -> Result<f64> {
    if times.len() < 30 {
        bail!(
            "{}: {topic} has {} samples; the Allan deviation needs a long record at rest (hours)",
            path.display(),
            times.len()
        );
    }
    let mut dts: Vec<u64> = times
        .windows(2)
        .map(|w| w[1].saturating_sub(w[0]))
        .collect();
    let mut sorted = dts.clone();
    sorted.sort_unstable();
    let tau0_ns = sorted[sorted.len() / 2];
    if tau0_ns == 0 {
        bail!(
            "{}: {topic} samples share their time stamps",
            path.display()
        );
    }
    dts.retain(|d| (*d as f64) > 1.5 * tau0_ns as f64);
    if !dts.is_empty() {
        let worst = dts.iter().max().copied().unwrap_or(0);
        eprintln!(
            "warning: {}: {topic} has {} gaps longer than 1.5 sample intervals (longest {:.3} s); the Allan deviation treats the samples as evenly spaced",
            path.display(),
            dts.len(),
            worst as f64 * 1e-9
        );
    }
    Ok(tau0_ns as f64 * 1e-9)
}

/// The averaging factors for `--tau`, or the octave grid.
fn factors(given: Option<&[f64]>, tau0: f64, n: usize) -> Result<Vec<usize>> {
    let Some(taus) = given else {
        return Ok(allan::octave_grid(n));
    };
    let mut out = Vec::with_capacity(taus.len());
    for &tau in taus {
        let m = (tau / tau0).round();
        if !(tau.is_finite() && tau > 0.0)
            || m < 1.0
            || ((tau / tau0) - m).abs() > 1e-6 * m.max(1.0)
        {
            bail!("--tau {tau}: not a whole multiple of the sample interval {tau0} s");
        }
        let m = m as usize;
        if 2 * m >= n {
            bail!(
                "--tau {tau}: longer than half the record ({:.1} s)",
                n as f64 * tau0
            );
        }
        out.push(m);
    }
    Ok(out)
}

/// One axis' JSON, with unit suffixes for rates (`dps`) or specific force (`mps2`).
fn axis_json(points: &[Point], plain: &[Point], fit: &Fit, mean: f64, gyro: bool) -> Value {
    let u = if gyro { "dps" } else { "mps2" };
    let term = |t: &Term| (t.value, t.pm95);
    let (q, n, b, k, r) = (
        term(&fit.quantization),
        term(&fit.arw),
        term(&fit.bias_instability),
        term(&fit.rrw),
        term(&fit.rate_ramp),
    );
    let fit_json = if gyro {
        json!({
            "quantization_deg": q.0, "quantization_deg_pm95": q.1,
            "arw_deg_per_sqrt_s": n.0, "arw_deg_per_sqrt_s_pm95": n.1,
            "bias_instability_dps": b.0, "bias_instability_dps_pm95": b.1,
            "rrw_dps_per_sqrt_s": k.0, "rrw_dps_per_sqrt_s_pm95": k.1,
            "rate_ramp_dps_per_s": r.0, "rate_ramp_dps_per_s_pm95": r.1,
            "min_tau_s": fit.min_tau_s, "min_adev_dps": fit.min_adev,
            "bias_model": fit.bias_model,
        })
    } else {
        json!({
            "quantization_mps": q.0, "quantization_mps_pm95": q.1,
            "vrw_mps_per_sqrt_s": n.0, "vrw_mps_per_sqrt_s_pm95": n.1,
            "bias_instability_mps2": b.0, "bias_instability_mps2_pm95": b.1,
            "arw_mps2_per_sqrt_s": k.0, "arw_mps2_per_sqrt_s_pm95": k.1,
            "ramp_mps2_per_s": r.0, "ramp_mps2_per_s_pm95": r.1,
            "min_tau_s": fit.min_tau_s, "min_adev_mps2": fit.min_adev,
            "bias_model": fit.bias_model,
        })
    };
    let mut m = serde_json::Map::new();
    m.insert(
        "tau_s".into(),
        json!(points.iter().map(|p| p.tau_s).collect::<Vec<_>>()),
    );
    m.insert(
        format!("adev_{u}"),
        json!(points.iter().map(|p| p.adev).collect::<Vec<_>>()),
    );
    m.insert(
        format!("adev_plain_{u}"),
        json!(plain.iter().map(|p| p.adev).collect::<Vec<_>>()),
    );
    m.insert(
        "terms".into(),
        json!(points.iter().map(|p| p.terms).collect::<Vec<_>>()),
    );
    m.insert(
        "edf".into(),
        json!(points.iter().map(|p| p.edf).collect::<Vec<_>>()),
    );
    m.insert(
        format!("ci68_low_{u}"),
        json!(points.iter().map(|p| p.ci[0]).collect::<Vec<_>>()),
    );
    m.insert(
        format!("ci68_high_{u}"),
        json!(points.iter().map(|p| p.ci[1]).collect::<Vec<_>>()),
    );
    m.insert(format!("mean_{u}"), json!(mean));
    m.insert("fit".into(), fit_json);
    Value::Object(m)
}

struct Analysed {
    names: [&'static str; 3],
    curves: Vec<(Vec<Point>, Fit)>,
    json: Value,
}

fn analyse_series(s: &Series, tau0: f64, ms: &[usize], gyro: bool) -> Analysed {
    let names = if gyro {
        ["p", "q", "r"]
    } else {
        ["x", "y", "z"]
    };
    let mut axes = serde_json::Map::new();
    let mut curves = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let data = &s.axes[i];
        let (points, fit) = allan::analyse(data, tau0, ms);
        let plain = allan::adev(data, tau0, ms);
        let mean = data.iter().sum::<f64>() / data.len().max(1) as f64;
        axes.insert(
            (*name).to_owned(),
            axis_json(&points, &plain, &fit, mean, gyro),
        );
        curves.push((points, fit));
    }
    Analysed {
        names,
        curves,
        json: Value::Object(axes),
    }
}

fn table(a: &Analysed, gyro: bool) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let (un, ub, uk) = if gyro {
        ("°/√s", "°/s", "°/s/√s")
    } else {
        ("m/s/√s", "m/s²", "m/s²/√s")
    };
    let _ = writeln!(
        out,
        "axis  noise density N ({un})  bias instability B ({ub})  random walk K ({uk})  minimum (τ s, {ub})  bias model"
    );
    for (name, (_, f)) in a.names.iter().zip(&a.curves) {
        let _ = writeln!(
            out,
            "{name:<4}  {:.4e} ± {:.1e}       {:.3e} ± {:.1e}           {:.3e} ± {:.1e}          {:>7.1}  {:.3e}      {}",
            f.arw.value,
            f.arw.pm95,
            f.bias_instability.value,
            f.bias_instability.pm95,
            f.rrw.value,
            f.rrw.pm95,
            f.min_tau_s,
            f.min_adev,
            f.bias_model
        );
    }
    out
}

/// `glass-ahrs allan`.
///
/// # Errors
/// A sentence naming the file and what is missing or wrong.
pub fn allan(a: &AllanArgs) -> Result<()> {
    let (gyro, acc) = read(&a.input, a.accel)?;
    let tau0 = interval(&a.input, "/imu/gyro", &gyro.times_ns)?;
    let n = gyro.axes[0].len();
    let ms = factors(a.tau.as_deref(), tau0, n)?;
    let g = analyse_series(&gyro, tau0, &ms, true);
    let mut doc = json!({
        "file": a.input.display().to_string(),
        "topic": "/imu/gyro",
        "samples": n,
        "tau0_s": tau0,
        "duration_s": n as f64 * tau0,
        "grid": if a.tau.is_some() { "given" } else { "octave" },
        "axes": g.json,
    });
    let mut text = format!(
        "{}: {n} gyro samples every {tau0} s ({:.2} h)\n{}",
        a.input.display(),
        n as f64 * tau0 / 3600.0,
        table(&g, true)
    );
    if let Some(acc) = &acc {
        let t0 = interval(&a.input, "/imu/accel", &acc.times_ns)?;
        let ms = factors(a.tau.as_deref(), t0, acc.axes[0].len())?;
        let an = analyse_series(acc, t0, &ms, false);
        text.push_str(&table(&an, false));
        doc["accel"] = json!({ "tau0_s": t0, "samples": acc.axes[0].len(), "axes": an.json });
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        print!("{text}");
    }
    if !a.no_chart {
        let path = a.chart.clone().unwrap_or_else(|| {
            let stem = a
                .input
                .file_stem()
                .map_or_else(|| "allan".into(), |s| s.to_string_lossy().into_owned());
            a.input.with_file_name(format!("{stem}-allan.png"))
        });
        let curves: Vec<Curve<'_>> = g
            .names
            .iter()
            .zip(&g.curves)
            .map(|(name, (points, fit))| Curve { name, points, fit })
            .collect();
        let name = a
            .input
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let png = chart_png(
            &format!("Overlapping Allan deviation of the gyros — {name}"),
            "°/s",
            &curves,
            (1100, 720),
        )
        .map_err(|e| anyhow::anyhow!("allan: {e}; use --no-chart for the numbers alone"))?;
        super::save(&path, &png)?;
        eprintln!("chart: {}", path.display());
    }
    Ok(())
}
