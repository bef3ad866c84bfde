//! `glass-ahrs gnss …`: the carrier-phase attitude tools.

use crate::gnss::study;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `gnss` arguments.
#[derive(Debug, Args)]
pub struct GnssArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: GnssCommand,
}

/// The `gnss` subcommands.
#[derive(Debug, Subcommand)]
pub enum GnssCommand {
    /// Pitch, roll and yaw 1σ against baseline length for the known- and unknown-line-bias
    /// algorithms (the paper's Fig. 5): a table, `--json`, and a chart.
    Dop(DopArgs),
}

/// `gnss dop` arguments.
#[derive(Debug, Args)]
pub struct DopArgs {
    /// Single-difference phase noise, mm.
    #[arg(long, default_value_t = 5.0)]
    pub noise_mm: f64,
    /// Elevation mask, degrees.
    #[arg(long, default_value_t = 10.0)]
    pub mask_deg: f64,
    /// Print the rows as JSON.
    #[arg(long)]
    pub json: bool,
    /// The chart (PNG); none when not given.
    #[arg(long, value_name = "FILE.png")]
    pub chart: Option<PathBuf>,
}

/// Runs a `gnss` subcommand.
///
/// # Errors
/// A sentence naming what is wrong.
pub fn gnss(a: &GnssArgs) -> Result<()> {
    match &a.command {
        GnssCommand::Dop(d) => dop(d),
    }
}

fn dop(a: &DopArgs) -> Result<()> {
    if !(a.noise_mm.is_finite() && a.noise_mm > 0.0) {
        anyhow::bail!("--noise-mm must be positive");
    }
    let rows = study::study(a.noise_mm * 1e-3, a.mask_deg);
    if rows
        .iter()
        .any(|r| r.known_deg[1].is_nan() || r.known_deg[1] <= 0.0)
    {
        anyhow::bail!(
            "--mask-deg {}: fewer than 6 satellites above the mask all day",
            a.mask_deg
        );
    }
    let [known, unknown] = study::length_for(&rows, 0.25);
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "noise_mm": a.noise_mm,
                "satellites": 6,
                "mask_deg": a.mask_deg,
                "rows": rows,
                "length_for_0_25_deg_pitch_roll_m": { "known": known, "unknown": unknown },
                "ratio": unknown / known,
            }))?
        );
    } else {
        println!(
            "1σ (°, rms over a day of geometries, 6 satellites, {} mm phase noise), yaw / pitch / roll",
            a.noise_mm
        );
        println!("baseline m | known line bias          | unknown line bias");
        for r in &rows {
            println!(
                "{:>10.2} | {:.3} / {:.3} / {:.3}    | {:.3} / {:.3} / {:.3}",
                r.length_m,
                r.known_deg[0],
                r.known_deg[1],
                r.known_deg[2],
                r.unknown_deg[0],
                r.unknown_deg[1],
                r.unknown_deg[2]
            );
        }
        println!(
            "for 0.25° in pitch and roll: {known:.2} m with a known line bias, {unknown:.2} m without ({:.1}×)",
            unknown / known
        );
    }
    if let Some(path) = &a.chart {
        let mut gpu = crate::ui::headless::Headless::new()
            .map_err(|e| anyhow::anyhow!("no GPU adapter for the chart ({e})"))?;
        let (w, h) = (1000, 680);
        let rgba = gpu.render_ui(w, h, |ui| study::chart_ui(ui, &rows))?;
        let png = crate::render::offscreen::encode_png(w, h, rgba)?;
        std::fs::write(path, png).with_context(|| format!("{}: cannot write", path.display()))?;
    }
    Ok(())
}
