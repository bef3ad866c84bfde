//! `glass-ahrs tune`: from an `allan --json` result and the GPS attitude noise to a gains
//! file.

use anyhow::{Context, Result, bail};
use clap::Args;
use glass_core::gains::{Gains, NoiseSection, TemperatureSection};

fn say_temperature(t: &TemperatureSection) {
    eprintln!(
        "bias against temperature: {:.5} / {:.5} / {:.5} °/s per °C (p/q/r) about {:.2} °C, fitted over {:.1}–{:.1} °C",
        t.bias_dps_per_c[0],
        t.bias_dps_per_c[1],
        t.bias_dps_per_c[2],
        t.reference_c,
        t.range_c[0],
        t.range_c[1]
    );
}

/// [`crate::tumble::characterize`]'s g-sensitivity, as a gains file's section.
fn tumble_fit(path: &Path) -> Result<glass_core::gains::GSensitivitySection> {
    let t = crate::tumble::characterize(path, super::warn)?;
    Ok(glass_core::gains::GSensitivitySection {
        dps_per_g: t.g_sensitivity_dps_per_g,
    })
}

/// [`crate::thermal::fit`]'s section.
fn warm_up_fit(path: &Path) -> Result<TemperatureSection> {
    Ok(crate::thermal::fit(path, super::warn)?.section)
}
use glass_format::{Decoded, Message, Messages};
use std::path::{Path, PathBuf};

/// `tune` arguments.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The output of `glass-ahrs allan FILE --json`.
    pub allan_json: PathBuf,
    /// GPS attitude 1σ `YAW,PITCH,ROLL` in degrees.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "Y,P,R",
        allow_hyphen_values = true
    )]
    pub gps_sigma_deg: Option<Vec<f64>>,
    /// A static recording whose `/gps/attitude` gives the GPS noise (and its rate).
    #[arg(long, value_name = "FILE.mcap")]
    pub gps_static: Option<PathBuf>,
    /// GPS attitude rate, Hz, when no static recording gives it.
    #[arg(long, default_value_t = 2.0, value_parser = super::finite_f64)]
    pub gps_hz: f64,
    /// 1σ of the gyros' turn-on bias, °/s (the datasheet's run-to-run bias); default:
    /// three times the largest mean rate of the bench record, at least 0.01 °/s.
    #[arg(long, value_parser = super::finite_f64)]
    pub bias_initial_dps: Option<f64>,
    /// A recording at rest through a warm-up (`/imu/gyro` and `/imu/temperature`): the
    /// gyro's bias against its temperature is fitted from it and written as
    /// `[temperature]`, which the filter applies.
    #[arg(long, value_name = "FILE.mcap")]
    pub warm_up: Option<PathBuf>,
    /// A tumble test (`/imu/gyro` and `/imu/accel` at rest in several orientations; `sim
    /// --scenario tumble` makes one): the gyro's bias against specific force is fitted from
    /// it (`characterize tumble`) and written as `[g_sensitivity]`, which the filter applies
    /// with the accelerometer.
    #[arg(long, value_name = "FILE.mcap")]
    pub tumble: Option<PathBuf>,
    /// The gains file to write (TOML).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// 1σ per axis `[yaw, pitch, roll]` (°) and the median interval (s) of the valid GPS
/// attitudes of a static recording.
fn gps_noise(path: &Path) -> Result<([f64; 3], f64)> {
    let mut samples: Vec<[f64; 3]> = Vec::new();
    let mut times = Vec::new();
    for item in Messages::open(path, super::warn)? {
        let Decoded { record, message } = item?;
        if let Some(Message::GpsAttitude(g)) = message
            && g.valid
        {
            samples.push([g.yaw_deg, g.pitch_deg, g.roll_deg]);
            times.push(record.log_time_ns());
        }
    }
    if samples.len() < 20 {
        bail!(
            "{}: {} valid /gps/attitude epochs; at least 20 at rest are needed",
            path.display(),
            samples.len()
        );
    }
    let first = samples[0];
    let mut sigma = [0.0; 3];
    for (i, s) in sigma.iter_mut().enumerate() {
        // Differences from the first epoch, wrapped: yaw and roll may sit near ±180°.
        let d: Vec<f64> = samples
            .iter()
            .map(|x| glass_core::wrap_deg(x[i] - first[i]))
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        *s = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
    }
    let mut dt: Vec<u64> = times
        .windows(2)
        .map(|w| w[1].saturating_sub(w[0]))
        .collect();
    dt.sort_unstable();
    Ok((sigma, dt[dt.len() / 2] as f64 * 1e-9))
}

fn axis_terms(doc: &serde_json::Value, path: &Path) -> Result<([f64; 3], [f64; 3], f64)> {
    let mut n = [0.0; 3];
    let mut k = [0.0; 3];
    let mut largest_mean = 0.0f64;
    for (i, axis) in ["p", "q", "r"].iter().enumerate() {
        let a = &doc["axes"][axis];
        let get = |key: &str| {
            a["fit"][key].as_f64().with_context(|| {
                format!(
                    "{}: axes.{axis}.fit.{key} is missing; is it `allan --json` output?",
                    path.display()
                )
            })
        };
        n[i] = get("arw_deg_per_sqrt_s")?;
        k[i] = get("rrw_dps_per_sqrt_s")?;
        largest_mean = largest_mean.max(a["mean_dps"].as_f64().unwrap_or(0.0).abs());
    }
    Ok((n, k, largest_mean))
}

/// `glass-ahrs tune`.
///
/// # Errors
/// A sentence naming the input at fault.
pub fn tune(a: &TuneArgs) -> Result<()> {
    if a.gps_sigma_deg.is_none() && a.gps_static.is_none() {
        bail!("tune needs the GPS attitude noise: --gps-sigma-deg Y,P,R or --gps-static FILE.mcap");
    }
    let text = std::fs::read_to_string(&a.allan_json)
        .with_context(|| format!("{}: cannot read", a.allan_json.display()))?;
    let doc: serde_json::Value = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not JSON (expected `allan --json` output)",
            a.allan_json.display()
        )
    })?;
    let (arw, rrw, largest_mean) = axis_terms(&doc, &a.allan_json)?;
    let (gps_sigma, interval, gps_from) = match (&a.gps_sigma_deg, &a.gps_static) {
        (Some(s), None) => {
            let [y, p, r] = s[..] else {
                bail!("--gps-sigma-deg needs three values, yaw,pitch,roll");
            };
            (
                [y, p, r],
                1.0 / a.gps_hz,
                format!("--gps-sigma-deg {y},{p},{r}"),
            )
        }
        (None, Some(path)) => {
            let (s, dt) = gps_noise(path)?;
            let name = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            (s, dt, format!("--gps-static {name}"))
        }
        (Some(_), Some(_)) => bail!("give --gps-sigma-deg or --gps-static, not both"),
        (None, None) => bail!(
            "tune needs the GPS attitude noise: --gps-sigma-deg Y,P,R or --gps-static FILE.mcap"
        ),
    };
    if !(gps_sigma.iter().all(|s| s.is_finite() && *s > 0.0)
        && interval.is_finite()
        && interval > 0.0)
    {
        bail!("the GPS attitude 1σ must be positive and its rate finite");
    }
    let bias = a
        .bias_initial_dps
        .unwrap_or_else(|| (3.0 * largest_mean).max(0.01));
    if !(bias.is_finite() && bias > 0.0) {
        bail!("--bias-initial-dps must be positive");
    }
    let noise = NoiseSection {
        gyro_arw_deg_per_sqrt_s: arw,
        gyro_rrw_dps_per_sqrt_s: rrw,
        gyro_bias_initial_dps: [bias; 3],
        gps_sigma_deg: gps_sigma,
        gps_interval_s: interval,
        design_rrw_floor_dps_per_sqrt_s: 1e-6f64.to_degrees(),
    };
    let name = |p: &Path| {
        p.file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    };
    let warm = a.warm_up.as_deref().map(warm_up_fit).transpose()?;
    let tumble = a.tumble.as_deref().map(tumble_fit).transpose()?;
    let made_by = format!(
        "glass-ahrs tune {} {gps_from} --bias-initial-dps {bias}{}{}",
        name(&a.allan_json),
        a.warm_up
            .as_deref()
            .map_or_else(String::new, |p| format!(" --warm-up {}", name(p))),
        a.tumble
            .as_deref()
            .map_or_else(String::new, |p| format!(" --tumble {}", name(p)))
    );
    let mut gains = Gains::design(noise, made_by).context("the noise model admits no gain")?;
    gains.temperature = warm;
    gains.g_sensitivity = tumble;
    super::save(
        &a.output,
        gains.to_text(&a.output.display().to_string())?.as_bytes(),
    )?;
    if let Some(p) = &gains.predicted {
        eprintln!(
            "gains: {}; aided 1σ {:.3}/{:.3}/{:.3}°, after 5 min coasting {:.2}/{:.2}/{:.2}° (yaw/pitch/roll)",
            a.output.display(),
            p.aided_sigma_deg[0],
            p.aided_sigma_deg[1],
            p.aided_sigma_deg[2],
            p.coast_5min_sigma_deg[0],
            p.coast_5min_sigma_deg[1],
            p.coast_5min_sigma_deg[2]
        );
    }
    if let Some(t) = &gains.temperature {
        say_temperature(t);
    }
    Ok(())
}
