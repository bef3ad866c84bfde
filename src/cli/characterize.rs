//! `glass-ahrs characterize`: lab characterization of the gyros beyond Allan (the paper's
//! §II), each over a recording of a standard bench test, with a chart: `thermal`, the
//! bias against temperature through a warm-up; `rate-table`, the scale factors, their
//! linearity and the cross-axis couplings from steps of known rate; `tumble`, the
//! g-sensitivity from a multi-position static test.

use anyhow::Result;
use clap::{Args, Subcommand};
use glass_display::ui::fit_chart::{Axis, Labels, chart_ui};
use glass_display::ui::headless::Headless;
use std::path::{Path, PathBuf};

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
    Thermal(BenchArgs),
    /// Scale factor, linearity and cross-axis coupling: a recording on a rate table that
    /// steps through known rates about one axis at a time, with rests between
    /// (`sim --scenario rate-table` makes one).
    RateTable(RateTableArgs),
    /// G-sensitivity: a recording at rest in several orientations, a minute or more each
    /// (`/imu/gyro`, `/imu/accel`; `sim --scenario tumble` makes one).
    Tumble(BenchArgs),
}

/// What every bench test takes: its recording, the chart, `--json`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The bench test's recording.
    pub input: PathBuf,
    /// Where the chart goes; default: next to the input, `NAME-TEST.png`.
    #[arg(long, value_name = "FILE.png")]
    pub chart: Option<PathBuf>,
    /// No chart (no GPU adapter needed).
    #[arg(long, conflicts_with = "chart")]
    pub no_chart: bool,
    /// The numbers as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `characterize rate-table` arguments.
#[derive(Debug, Args)]
pub struct RateTableArgs {
    /// The recording and its outputs.
    #[command(flatten)]
    pub bench: BenchArgs,
    /// The table's rates, °/s (each may be run both ways).
    #[arg(long, value_delimiter = ',', default_value = "10,30,100,300")]
    pub rates: Vec<f64>,
}

/// `glass-ahrs characterize`.
///
/// # Errors
/// A sentence naming the input at fault, or the chart's.
pub fn characterize(a: &CharacterizeArgs) -> Result<()> {
    match &a.test {
        Test::Thermal(t) => thermal(t),
        Test::RateTable(t) => rate_table(t),
        Test::Tumble(t) => tumble(t),
    }
}

fn tumble(a: &BenchArgs) -> Result<()> {
    let t = crate::tumble::characterize(&a.input, super::warn)?;
    let names = ["p", "q", "r"];
    let g = &t.g_sensitivity_dps_per_g;
    if a.json {
        let doc = serde_json::json!({
            "input": a.input.display().to_string(),
            "positions": t.positions.len(),
            "g_sensitivity_dps_per_g": g,
            "bias_dps": t.bias_dps,
            "residual_rms_dps": t.residual_rms_dps,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "{} positions at rest; g-sensitivity, °/s per g of specific force along x / y / z:",
            t.positions.len()
        );
        println!("axis  x          y          z          bias °/s   residual rms °/s");
        for (k, n) in names.iter().enumerate() {
            println!(
                "{n}     {:+.5}   {:+.5}   {:+.5}   {:+.4}    {:.5}",
                g[k][0], g[k][1], g[k][2], t.bias_dps[k], t.residual_rms_dps[k]
            );
        }
    }
    // Each axis: the rate measured in each position against the fit's, both less the bias.
    let points: Vec<Vec<(f64, f64)>> = (0..3)
        .map(|k| {
            t.positions
                .iter()
                .map(|p| {
                    let fitted: f64 = (0..3).map(|j| g[k][j] * p.force_g[j]).sum();
                    (fitted, p.rate_dps[k] - t.bias_dps[k])
                })
                .collect()
        })
        .collect();
    let axes: Vec<Axis<'_>> = (0..3)
        .map(|k| Axis {
            legend: format!(
                "{}: {:+.4} / {:+.4} / {:+.4} °/s per g (x / y / z)",
                names[k], g[k][0], g[k][1], g[k][2]
            ),
            points: &points[k],
            slope: 1.0,
            x_at: 0.0,
            y_at: 0.0,
        })
        .collect();
    save_chart(
        a,
        "tumble",
        "Gyro g-sensitivity",
        ("fitted G·f (°/s)", "measured less bias (°/s)"),
        &axes,
    )
}

/// Renders a chart of `axes` titled `title — NAME` to `--chart` (default: beside the
/// input, `NAME-TEST.png`), unless `--no-chart`.
fn save_chart(
    a: &BenchArgs,
    test: &str,
    title: &str,
    (x, y): (&str, &str),
    axes: &[Axis<'_>],
) -> Result<()> {
    if a.no_chart {
        return Ok(());
    }
    let path = a.chart.clone().unwrap_or_else(|| {
        let stem = a
            .input
            .file_stem()
            .map_or_else(|| test.into(), |s| s.to_string_lossy().into_owned());
        a.input.with_file_name(format!("{stem}-{test}.png"))
    });
    let title = format!("{title} — {}", file_name(&a.input));
    let labels = Labels {
        title: &title,
        x,
        y,
    };
    let png = Headless::new()
        .and_then(|mut h| h.render_png(1100, 720, |ui| chart_ui(ui, &labels, axes)))
        .map_err(|e| anyhow::anyhow!("characterize: {e}; use --no-chart for the numbers alone"))?;
    super::save(&path, &png)?;
    eprintln!("chart: {}", path.display());
    Ok(())
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

fn rate_table(t: &RateTableArgs) -> Result<()> {
    let a = &t.bench;
    let r = crate::rate_table::characterize(&a.input, &t.rates, super::warn)?;
    let names = ["p", "q", "r"];
    if a.json {
        let axes: serde_json::Map<String, serde_json::Value> = names
            .iter()
            .zip(&r.axes)
            .filter_map(|(n, f)| {
                let f = f.as_ref()?;
                Some((
                    (*n).to_string(),
                    serde_json::json!({
                        "scale_error": f.scale_error,
                        "bias_dps": f.bias_dps,
                        "nonlinearity_pct_fs": f.nonlinearity_pct_fs,
                        "asymmetry": f.asymmetry,
                        "coupling": f.coupling,
                        "plateaus": f.plateaus,
                    }),
                ))
            })
            .collect();
        let doc = serde_json::json!({
            "input": a.input.display().to_string(),
            "plateaus": r.plateaus.len(),
            "axes": axes,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "{} plateaus; per axis on the table (the couplings: what the other axes read of its rate):",
            r.plateaus.len()
        );
        println!(
            "axis  scale error %   bias °/s    nonlinearity % FS   asymmetry %   coupling p / q / r %"
        );
        for (n, f) in names.iter().zip(&r.axes) {
            match f {
                Some(f) => println!(
                    "{n}     {:+.4}         {:+.4}     {:.4}              {:+.4}       {:+.3} / {:+.3} / {:+.3}",
                    100.0 * f.scale_error,
                    f.bias_dps,
                    f.nonlinearity_pct_fs,
                    100.0 * f.asymmetry,
                    100.0 * f.coupling[0],
                    100.0 * f.coupling[1],
                    100.0 * f.coupling[2]
                ),
                None => println!("{n}     not on the table at two rates"),
            }
        }
    }
    // Each axis: the error (measured less the table's rate) against the table's rate.
    let points: Vec<Vec<(f64, f64)>> = (0..3)
        .map(|i| {
            r.plateaus
                .iter()
                .filter(|p| p.axis.is_none_or(|x| x == i))
                .map(|p| (p.table_dps, p.measured_dps[i] - p.table_dps))
                .collect()
        })
        .collect();
    let axes: Vec<Axis<'_>> = (0..3)
        .filter_map(|i| {
            let f = r.axes[i].as_ref()?;
            Some(Axis {
                legend: format!("{}: scale error {:+.4} %", names[i], 100.0 * f.scale_error),
                points: &points[i],
                slope: f.scale_error,
                x_at: 0.0,
                y_at: f.bias_dps,
            })
        })
        .collect();
    save_chart(
        a,
        "rate-table",
        "Gyro error against the table's rate",
        ("table rate (°/s)", "measured less table (°/s)"),
        &axes,
    )
}

fn thermal(a: &BenchArgs) -> Result<()> {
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
            legend: format!("{}: {:+.5} °/s per °C", names[i], s.bias_dps_per_c[i]),
            points: &points[i],
            slope: s.bias_dps_per_c[i],
            x_at: s.reference_c,
            y_at: 0.0,
        })
        .collect();
    save_chart(
        a,
        "thermal",
        "Gyro bias against temperature",
        ("gyro temperature (°C)", "bias change (°/s)"),
        &axes,
    )
}
