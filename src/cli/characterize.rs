//! `glass-ahrs characterize`: lab characterization of the gyros beyond Allan (the paper's
//! §II), each over a recording of a standard bench test, with a chart. Today: `thermal`,
//! the bias against temperature through a warm-up.

use anyhow::Result;
use clap::{Args, Subcommand};
use glass_display::ui::headless::Headless;
use glass_display::ui::thermal_chart::{Axis, chart_ui};
use std::path::PathBuf;

/// `characterize` arguments.
#[derive(Debug, Args)]
pub struct CharacterizeArgs {
    /// The bench test.
    #[command(subcommand)]
    pub test: Test,
}

/// The bench tests.
#[derive(Debug, Subcommand)]
pub enum Test {
    /// The bias against temperature: a recording at rest through a warm-up
    /// (`/imu/gyro`, `/imu/temperature`; `sim --scenario static --warm-up` makes one).
    Thermal(ThermalArgs),
}

/// `characterize thermal` arguments.
#[derive(Debug, Args)]
pub struct ThermalArgs {
    /// The warm-up recording.
    pub input: PathBuf,
    /// Where the chart goes; default: next to the input, `NAME-thermal.png`.
    #[arg(long, value_name = "FILE.png")]
    pub chart: Option<PathBuf>,
    /// No chart (no GPU adapter needed).
    #[arg(long, conflicts_with = "chart")]
    pub no_chart: bool,
    /// The numbers as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `glass-ahrs characterize`.
///
/// # Errors
/// A sentence naming the input at fault, or the chart's.
pub fn characterize(a: &CharacterizeArgs) -> Result<()> {
    match &a.test {
        Test::Thermal(t) => thermal(t),
    }
}

fn thermal(a: &ThermalArgs) -> Result<()> {
    let fit = crate::thermal::fit(&a.input, super::warn)?;
    let s = &fit.section;
    let names = ["p", "q", "r"];
    if a.json {
        let axes: serde_json::Map<String, serde_json::Value> = names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                (
                    (*n).to_string(),
                    serde_json::json!({
                        "bias_dps_per_c": s.bias_dps_per_c[i],
                        "intercept_dps": fit.intercept_dps[i],
                        "residual_rms_dps": fit.residual_rms_dps[i],
                    }),
                )
            })
            .collect();
        let doc = serde_json::json!({
            "input": a.input.display().to_string(),
            "reference_c": s.reference_c,
            "range_c": s.range_c,
            "seconds": fit.bins.len(),
            "axes": axes,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "bias against temperature, {:.1}–{:.1} °C, {} one-second means, about {:.2} °C:",
            s.range_c[0],
            s.range_c[1],
            fit.bins.len(),
            s.reference_c
        );
        println!("axis  °/s per °C   bias at reference °/s   residual rms °/s");
        for (i, n) in names.iter().enumerate() {
            println!(
                "{n}     {:+.6}    {:+.5}               {:.5}",
                s.bias_dps_per_c[i], fit.intercept_dps[i], fit.residual_rms_dps[i]
            );
        }
    }
    if !a.no_chart {
        let path = a.chart.clone().unwrap_or_else(|| {
            let stem = a
                .input
                .file_stem()
                .map_or_else(|| "thermal".into(), |s| s.to_string_lossy().into_owned());
            a.input.with_file_name(format!("{stem}-thermal.png"))
        });
        let points: Vec<Vec<(f64, f64)>> = (0..3)
            .map(|i| {
                fit.bins
                    .iter()
                    .map(|(t, r)| (*t, r[i] - fit.intercept_dps[i]))
                    .collect()
            })
            .collect();
        let axes: Vec<Axis<'_>> = (0..3)
            .map(|i| Axis {
                name: names[i],
                points: &points[i],
                slope_dps_per_c: s.bias_dps_per_c[i],
            })
            .collect();
        let name = a
            .input
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let title = format!("Gyro bias against temperature — {name}");
        let png = Headless::new()
            .and_then(|mut h| {
                h.render_png(1100, 720, |ui| chart_ui(ui, &title, s.reference_c, &axes))
            })
            .map_err(|e| {
                anyhow::anyhow!("characterize: {e}; use --no-chart for the numbers alone")
            })?;
        super::save(&path, &png)?;
        eprintln!("chart: {}", path.display());
    }
    Ok(())
}
