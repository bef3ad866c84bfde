//! `glass-ahrs gnss …`: the carrier-phase attitude tools.

use crate::carrier::{SolveSummary, read_phases, summarize, truth_at, write_solved};
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use glass_core::Euler;
use glass_display::ui::dop_chart::{DopRow, chart_ui};
use glass_display::ui::headless::Headless;
use glass_gnss::calibrate::{self, CalibrateOptions, Calibration, StaticSession};
use glass_gnss::pipeline::{self, SolveOptions};
use glass_gnss::{Array, study};
use std::path::{Path, PathBuf};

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
    /// Attitude from a recording's `/gnss/phase`: integers, the known- (or unknown-)
    /// line-bias solution with its 1σ, written as `/gps/attitude` (replacing any there) with
    /// every other message copied; with `/truth/attitude`, its error against the truth.
    Solve(SolveArgs),
    /// A phase map per baseline and the line bias from static recordings at known platform
    /// orientations (`/truth/attitude`, or `FILE@yaw,pitch,roll`), written as a calibration
    /// file for `gnss solve --calibration`; the phase error after each step (Fig. 10).
    Calibrate(CalibrateArgs),
}

/// `gnss solve` arguments.
#[allow(clippy::struct_excessive_bools, reason = "command-line switches")]
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// Recording with `/gnss/phase`.
    pub input: PathBuf,
    /// Output recording.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Calibration file (`gnss calibrate`): constant line bias, phase map and phase 1σ.
    #[arg(long, value_name = "FILE.json")]
    pub calibration: Option<PathBuf>,
    /// Use the calibration's line bias but not its phase map.
    #[arg(long)]
    pub no_map: bool,
    /// Solve the line bias at every epoch (separate clocks) instead of using the known one.
    #[arg(long)]
    pub unknown_bias: bool,
    /// Follow the line-bias drift: average the per-epoch biases over a centred window of
    /// this many hours (a second pass; needs the whole recording).
    #[arg(long, value_name = "HOURS", value_parser = super::finite_f64)]
    pub track_line_bias: Option<f64>,
    /// With --track-line-bias: follow the drift as the epochs come, from those before each
    /// alone (the mean of the last H hours' per-epoch biases), as a box must in flight
    /// (`live --gnss-calibration` does the same); until they span H/2, the calibration's
    /// bias.
    #[arg(long, requires = "track_line_bias")]
    pub causal: bool,
    /// Known line bias per baseline when there is no calibration, mm.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        value_name = "MM,MM"
    )]
    pub line_bias_mm: Option<Vec<f64>>,
    /// Phase error 1σ, mm (default: the calibration's for the steps applied, else 5).
    #[arg(long, value_parser = super::finite_f64)]
    pub phase_sigma_mm: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `gnss calibrate` arguments.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Static recordings with `/gnss/phase`, at three or more platform orientations, each
    /// `FILE.mcap` (the attitude from its `/truth/attitude`) or `FILE.mcap@YAW,PITCH,ROLL`
    /// (the surveyed attitude, degrees).
    #[arg(required = true)]
    pub inputs: Vec<String>,
    /// The calibration file to write.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Held-out static recordings to check the calibration on (same forms as the inputs).
    #[arg(long)]
    pub check: Vec<String>,
    /// Map grid spacing, degrees.
    #[arg(long, default_value_t = 2.0, value_parser = super::finite_f64)]
    pub step_deg: f64,
    /// Line-bias averaging window, hours.
    #[arg(long, default_value_t = 4.0, value_parser = super::finite_f64)]
    pub window_hours: f64,
    /// Map smoothness weight (each grid edge as this many samples of zero gradient).
    #[arg(long, default_value_t = 2.0, value_parser = super::finite_f64)]
    pub smoothing: f64,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `gnss dop` arguments.
#[derive(Debug, Args)]
pub struct DopArgs {
    /// Single-difference phase noise, mm.
    #[arg(long, default_value_t = 5.0, value_parser = super::finite_f64)]
    pub noise_mm: f64,
    /// Elevation mask, degrees.
    #[arg(long, default_value_t = 10.0, value_parser = super::finite_f64)]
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
        GnssCommand::Solve(s) => solve(s),
        GnssCommand::Calibrate(c) => calibrate(c),
    }
}

fn solve(a: &SolveArgs) -> Result<()> {
    let rec = read_phases(&a.input, super::warn)?;
    let calibration = match &a.calibration {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("{}: cannot read", p.display()))?;
            Some(Calibration::parse(&text, &p.display().to_string())?)
        }
        None => None,
    };
    if let Some(c) = &calibration
        && let Some((_, array, _)) = rec.epochs.iter().find(|(_, arr, _)| !c.fits(arr))
    {
        bail!(
            "{}: made for baselines {:?} m, but {} has {:?}",
            a.calibration
                .as_ref()
                .map_or(String::new(), |p| p.display().to_string()),
            c.baselines_m,
            a.input.display(),
            array.baselines.map(|b| [b.x, b.y, b.z])
        );
    }
    if let Some(s) = a.phase_sigma_mm
        && !(s.is_finite() && s > 0.0)
    {
        bail!("--phase-sigma-mm must be positive");
    }
    if let Some(h) = a.track_line_bias
        && !(h.is_finite() && h > 0.0)
    {
        bail!("--track-line-bias must be a positive number of hours");
    }
    let line_bias_m = match (&a.line_bias_mm, &calibration) {
        (Some(v), None) if v.len() == 2 && v.iter().all(|x| x.is_finite()) => {
            [v[0] * 1e-3, v[1] * 1e-3]
        }
        (Some(v), None) => bail!(
            "--line-bias-mm takes two numbers, one per baseline (A,B), not {}",
            v.len()
        ),
        (Some(_), Some(_)) => bail!("give --calibration or --line-bias-mm, not both"),
        (None, _) => [0.0; 2],
    };
    if calibration.is_none() && a.line_bias_mm.is_none() {
        bail!(
            "the integer search needs the line bias of each baseline: give --calibration FILE.json (gnss calibrate) or --line-bias-mm A,B"
        );
    }
    let opts = SolveOptions {
        unknown_bias: a.unknown_bias,
        use_map: !a.no_map,
        calibration,
        line_bias_m,
        track_hours: a.track_line_bias,
        causal: a.causal,
        sigma_m: a.phase_sigma_mm.map(|s| s * 1e-3),
    };
    let results = pipeline::solve_all(&rec.epochs, &opts);
    let (summary, messages) = summarize(&rec, &results, opts.sigma_m(), opts.white_m());
    if let Some(out) = &a.output {
        write_solved(&a.input, out, &messages, super::warn)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary);
    }
    Ok(())
}

fn print_summary(summary: &SolveSummary) {
    println!(
        "{} epochs: {} solved, {} flagged invalid; phase 1σ {:.2} mm",
        summary.epochs, summary.valid, summary.invalid, summary.phase_sigma_mm
    );
    if let (
        Some([r0, r1, r2]),
        Some([s0, s1, s2]),
        Some([i0, i1, i2]),
        Some(nees),
        Some([m0, m1, m2]),
    ) = (
        summary.rms_deg,
        summary.sigma_rms_deg,
        summary.inside_1sigma,
        summary.mean_nees,
        summary.max_deg,
    ) {
        println!(
            "against the truth ({} epochs), yaw / pitch / roll: rms {r0:.3} / {r1:.3} / {r2:.3}° (largest {:.2} / {:.2} / {:.2}°), stated 1σ {s0:.3} / {s1:.3} / {s2:.3}°, inside 1σ {:.0} / {:.0} / {:.0} %, mean NEES {nees:.2} (3 expected)",
            summary.compared,
            m0,
            m1,
            m2,
            i0 * 100.0,
            i1 * 100.0,
            i2 * 100.0
        );
    }
}

/// A static session from `FILE` or `FILE@YAW,PITCH,ROLL`, and its antenna array.
fn read_session(spec: &str) -> Result<(Array, StaticSession)> {
    let (file, attitude) = match spec.rsplit_once('@') {
        Some((f, a)) => {
            let v: Vec<f64> = a
                .split(',')
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("{spec}: after @ give YAW,PITCH,ROLL in degrees"))?;
            if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
                bail!("{spec}: after @ give YAW,PITCH,ROLL in degrees");
            }
            (f, Some(Euler::from_degrees(v[0], v[1], v[2])))
        }
        None => (spec, None),
    };
    let rec = read_phases(Path::new(file), super::warn)?;
    if attitude.is_none() && rec.truth.is_empty() {
        bail!(
            "{file}: no /truth/attitude; give the platform's surveyed attitude as {file}@YAW,PITCH,ROLL"
        );
    }
    let array = rec.epochs[0].1;
    if rec.epochs.iter().any(|(_, a, _)| *a != array) {
        bail!(
            "{file}: the antenna array changes within the recording; calibrate each part on its own"
        );
    }
    let mut epochs = Vec::with_capacity(rec.epochs.len());
    for (t, _, sights) in rec.epochs {
        let att = match attitude {
            Some(a) => a,
            None => match truth_at(&rec.truth, (t * 1e9).round() as u64) {
                Some(a) => a,
                None => continue,
            },
        };
        epochs.push((t, att.to_quaternion(), sights));
    }
    Ok((array, StaticSession { epochs }))
}

fn calibrate(a: &CalibrateArgs) -> Result<()> {
    if !(a.step_deg.is_finite() && a.step_deg >= 0.25 && a.step_deg <= 10.0) {
        bail!("--step-deg must be between 0.25 and 10 degrees");
    }
    if !(a.window_hours.is_finite() && a.window_hours > 0.0) {
        bail!("--window-hours must be positive");
    }
    if !(a.smoothing.is_finite() && a.smoothing > 0.0) {
        bail!("--smoothing must be positive");
    }
    if a.inputs.len() < 3 {
        eprintln!(
            "warning: {} platform orientation(s): three or more are needed to cover azimuth and elevation (the paper's Fig. 8)",
            a.inputs.len()
        );
    }
    let mut sessions = Vec::new();
    let mut array = None;
    for spec in &a.inputs {
        let (rec_array, session) = read_session(spec)?;
        if array.is_some_and(|x| x != rec_array) {
            bail!("{spec}: a different antenna array from the other recordings");
        }
        array = Some(rec_array);
        sessions.push(session);
    }
    let array = array.context("no inputs")?;
    let opts = CalibrateOptions {
        step_deg: a.step_deg,
        window_hours: a.window_hours,
        smoothing: a.smoothing,
    };
    let cal = calibrate::calibrate(&array, &sessions, &opts)?;
    let mut checks = Vec::new();
    for spec in &a.check {
        let (rec_array, session) = read_session(spec)?;
        if rec_array != array {
            bail!("{spec}: a different antenna array from the calibration's");
        }
        checks.push(session);
    }
    let held_out = (!checks.is_empty()).then(|| calibrate::check(&array, &cal, &checks));
    super::save(&a.output, cal.to_json()?.as_bytes())?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "fit": cal.report,
                "coverage": cal.coverage,
                "cross_validated": cal.cross_validated,
                "held_out": held_out,
                "line_bias_mm": cal.line_bias_m.map(|x| x * 1e3),
            }))?
        );
    } else {
        println!(
            "line bias {:.2} / {:.2} mm; phase error rms, mm: raw / map removed / line bias removed",
            cal.line_bias_m[0] * 1e3,
            cal.line_bias_m[1] * 1e3
        );
        let row = |name: &str, r: &calibrate::PhaseErrorReport| {
            println!(
                "{name:<11} {:>9} single differences: {:.2} / {:.2} / {:.2}",
                r.samples, r.raw_mm, r.map_mm, r.line_bias_mm
            );
        };
        let c = cal.coverage;
        println!(
            "satellite tracks from {:.1}° to {:.1}° of elevation (body axes); spacing between tracks: median {:.1}°, 95 % of the sky within {:.1}°, widest {:.1}° (map grid {}°)",
            c.min_elevation_deg,
            c.max_elevation_deg,
            c.median_gap_deg,
            c.gap_95_deg,
            c.widest_gap_deg,
            cal.map.step_deg
        );
        row("fit", &cal.report);
        if let Some(c) = &cal.cross_validated {
            row("leave-1-out", c);
        }
        if let Some(h) = &held_out {
            row("held out", h);
        }
    }
    Ok(())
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
    let spread = study::ratio_spread(a.mask_deg);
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
                "ratio_over_geometries": spread,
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
        println!(
            "geometry by geometry ({} minutes of the day): unknown-bias / known-bias separation median {:.2}×, worst 10 % above {:.2}×, worst {:.2}×",
            spread.geometries, spread.median, spread.p90, spread.max
        );
    }
    if let Some(path) = &a.chart {
        let rows: Vec<DopRow> = rows
            .iter()
            .map(|r| DopRow {
                length_m: r.length_m,
                known_deg: r.known_deg,
                unknown_deg: r.unknown_deg,
            })
            .collect();
        let png = Headless::new()?.render_png(1000, 680, |ui| chart_ui(ui, &rows))?;
        super::save(path, &png)?;
    }
    Ok(())
}
