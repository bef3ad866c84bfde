//! The `glass-ahrs` command line: arguments and the `sim`, `fuse` and `eval` commands.
//!
//! Each command is a plain function over paths so tests can call it; `main.rs` only parses
//! and reports errors. See [`run`].

pub mod allan;
pub mod gnss;
pub mod live;
pub mod tune;

use crate::eval::{self, FusedSample, TruthSample};
use crate::fusion::{self, Ahrs, Config};
use crate::record::{self, AttitudeMsg, Message, Reader, Topic, Writer, WriterOptions, round_dp};
use crate::replay;
use crate::sim::{
    CarrierPhaseModel, GpsModel, GyroProfile, Scenario, SimEvent, SimOptions, Simulator,
};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// GPS/inertial attitude and heading reference system.
#[derive(Debug, Parser)]
#[command(name = "glass-ahrs", version, about)]
pub struct Cli {
    /// What to do; with none, the bundled demo flight is replayed in the cockpit window.
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub window: WindowArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a flight with truth and write it as a recording.
    Sim(SimArgs),
    /// Run the fusion core over a recording as fast as it can.
    Fuse(FuseArgs),
    /// Error of `/ahrs/attitude` against `/truth/attitude`.
    Eval(EvalArgs),
    /// The cockpit display, driven by a recording in real time (or a text readout).
    Replay(ReplayArgs),
    /// Render one display frame headless to a PNG: at a given attitude, or of a recording
    /// at a given time.
    Render(RenderArgs),
    /// The cockpit display (or, `--headless`, fusion and recording) driven by serial sensors.
    Live(live::LiveArgs),
    /// Allan deviation of a recording at rest: noise terms, chart, table, `--json`.
    Allan(allan::AllanArgs),
    /// A gains file from an `allan --json` result and the GPS attitude noise.
    Tune(tune::TuneArgs),
    /// Carrier-phase GPS attitude tools.
    Gnss(gnss::GnssArgs),
    /// On level ground at rest: measure the antenna array's offset and save it to the
    /// aircraft file.
    Level(live::LevelArgs),
}

/// A flag to show in a rendered frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RenderFlag {
    /// Biases still converging.
    Aligning,
    /// Coasting without GPS attitude (with `--coast` and `--sigma`).
    GpsLost,
    /// Heading alone aided by GPS, pitch and roll coasting (with `--coast` and `--sigma`).
    GpsPartial,
    /// Attitude failed: the red cross.
    Fail,
}

/// `render` arguments.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A recording to take the frame from (with `--at`); else the attitude options are used.
    pub input: Option<PathBuf>,
    /// Seconds from the recording's first message.
    #[arg(long)]
    pub at: Option<f64>,
    /// Heading, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub yaw: f32,
    /// Pitch, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub pitch: f32,
    /// Roll, degrees (positive right wing down).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub roll: f32,
    /// A flag to show.
    #[arg(long, value_enum)]
    pub flag: Option<RenderFlag>,
    /// Seconds coasting, for `--flag gps-lost`.
    #[arg(long, default_value_t = 83.0)]
    pub coast: f64,
    /// Predicted 1σ, degrees, for `--flag gps-lost`.
    #[arg(long, default_value_t = 2.4)]
    pub sigma: f32,
    /// Slip/skid (lateral specific force over g); none: the indicator is not shown.
    #[arg(long, allow_hyphen_values = true)]
    pub slip: Option<f32>,
    /// Night palette.
    #[arg(long)]
    pub night: bool,
    /// The whole replay window (controls and status line) as `replay --paused --start AT`
    /// shows it, not the cockpit screen alone; needs a recording.
    #[arg(long)]
    pub window: bool,
    /// Frame size in pixels, `WIDTHxHEIGHT`.
    #[arg(long, default_value = "800x480")]
    pub size: String,
    /// Output PNG.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// `sim` arguments.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The flight.
    #[arg(long, value_enum)]
    pub scenario: Scenario,
    /// Seed of every random number.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output recording.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Gyro error profile.
    #[arg(long, value_enum, default_value = "horizon")]
    pub gyro: GyroProfile,
    /// Gyro and accelerometer rate, Hz.
    #[arg(long, default_value_t = 20.0)]
    pub gyro_hz: f64,
    /// GPS attitude rate, Hz (must divide the gyro rate).
    #[arg(long, default_value_t = 2.0)]
    pub gps_hz: f64,
    /// Length of the run, s: the bench time of `static` (default 1800 s), or a longer
    /// `flight`/`outage` (racetrack patterns are added after the level-off).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Leave the accelerometer out.
    #[arg(long)]
    pub no_accel: bool,
    /// Probability that a GPS epoch is missing.
    #[arg(long, default_value_t = 0.0)]
    pub gps_dropout: f64,
    /// Probability that a GPS epoch is flagged `valid: false`.
    #[arg(long, default_value_t = 0.0)]
    pub gps_invalid: f64,
    /// Probability that a GPS epoch carries an undetected wrong integer fix (5–10°).
    #[arg(long, default_value_t = 0.0)]
    pub gps_wrong_fix: f64,
    /// Time-correlated GPS attitude error 1σ, degrees (first-order Gauss–Markov).
    #[arg(long, default_value_t = 0.0)]
    pub gps_correlated_deg: f64,
    /// Correlation time of that error, s.
    #[arg(long, default_value_t = 60.0)]
    pub gps_correlated_tau: f64,
    /// Where `/gps/attitude` comes from: the truth plus the `--gps-*` noise, or simulated
    /// carrier phases (`/gnss/phase`, with the phase pattern and line-bias drift of
    /// `--installation`) through the integer search and the known-line-bias solver.
    #[arg(long, value_enum, default_value = "noise")]
    pub gps: GpsSource,
    /// Seed of the antenna installation (phase pattern, line bias): recordings with the same
    /// installation share them, so one calibrates the others.
    #[arg(long, default_value_t = 1)]
    pub installation: u64,
    /// GPS time at the start of the run, s (where the satellites are).
    #[arg(long, default_value_t = 30_000.0)]
    pub gnss_time: f64,
    /// Initial heading, degrees (default: the scenario's; a `static` bench faces east).
    #[arg(long)]
    pub heading_deg: Option<f64>,
}

/// Where a simulated GPS attitude comes from (`sim --gps`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GpsSource {
    /// The true attitude plus white (and optionally correlated) noise.
    Noise,
    /// The carrier-phase chain: phases, integers, attitude and its covariance.
    CarrierPhase,
}

/// Filter choices shared by `fuse` and `replay`; `Default` is the product's filter with the
/// recording's own gyro profile.
#[derive(Debug, Args, Clone, Default)]
pub struct FilterArgs {
    /// Gyro error model; default: the one named in the recording, else `horizon`.
    #[arg(long, value_enum)]
    pub profile: Option<GyroProfile>,
    /// The paper's exact filter (Euler state, constant gain, no gating).
    #[arg(long)]
    pub paper: bool,
    /// Switch the chi-square innovation gate off.
    #[arg(long)]
    pub no_gating: bool,
    /// Constant gain only (no time-varying start-up gain).
    #[arg(long)]
    pub constant_gain: bool,
    /// A gains file (`glass-ahrs tune`): the filter is designed from its noise model
    /// instead of the profile's.
    #[arg(long, value_name = "FILE.toml")]
    pub gains: Option<PathBuf>,
    /// A noise model given by a library caller (or loaded from `--gains`), overriding
    /// `--profile`.
    #[arg(skip)]
    pub noise: Option<fusion::NoiseModel>,
}

impl FilterArgs {
    /// Loads `--gains` into the noise model.
    ///
    /// # Errors
    /// The gains file's error, naming it.
    pub fn load_gains(mut self) -> Result<Self> {
        if let Some(path) = &self.gains {
            self.noise = Some(crate::gains::Gains::load(path)?.noise.to_model());
        }
        Ok(self)
    }
}

/// `fuse` arguments.
#[derive(Debug, Args)]
pub struct FuseArgs {
    /// Input recording.
    pub input: PathBuf,
    /// Output recording: every input message plus `/ahrs/attitude`.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    #[command(flatten)]
    pub filter: FilterArgs,
}

/// `eval` arguments.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A fused recording with truth.
    pub input: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Bias error that counts as converged, °/s.
    #[arg(long, default_value_t = eval::DEFAULT_BIAS_TOLERANCE_DPS)]
    pub bias_tolerance_dps: f64,
}

/// `replay` arguments.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Recording to replay.
    pub input: PathBuf,
    /// No window: fuse as fast as possible and print a line every `--every` seconds.
    #[arg(long)]
    pub text: bool,
    /// Seconds of flight between printed lines (with `--text`).
    #[arg(long, default_value_t = 30.0)]
    pub every: f64,
    #[command(flatten)]
    pub filter: FilterArgs,
    #[command(flatten)]
    pub window: WindowArgs,
}

/// Window options shared by `replay` and the default demo.
#[derive(Debug, Args, Clone, Default)]
pub struct WindowArgs {
    /// Start fullscreen (a cockpit tablet).
    #[arg(long)]
    pub fullscreen: bool,
    /// Start in the night palette.
    #[arg(long)]
    pub night: bool,
    /// Close the window after this many seconds (scripts, screenshots, CI).
    #[arg(long)]
    pub quit_after: Option<f64>,
    /// Start this many seconds into the recording.
    #[arg(long)]
    pub start: Option<f64>,
    /// Playback speed, × real time (1 to 16).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Start paused.
    #[arg(long)]
    pub paused: bool,
    /// Save the window's pixels to this PNG a few frames in, then close (with `--paused`,
    /// once the player holds still at `--start`).
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
}

/// Runs the parsed command line.
///
/// # Errors
/// One sentence naming the file, topic or value at fault.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Sim(a)) => sim(&a),
        Some(Command::Fuse(a)) => fuse(&a.input, &a.output, &a.filter.load_gains()?).map(|s| {
            eprintln!("{s}");
        }),
        Some(Command::Eval(a)) => {
            let report = eval_file(&a.input, a.bias_tolerance_dps)?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", report_text(&report));
            }
            Ok(())
        }
        Some(Command::Replay(a)) if a.text => replay(&a.input, a.every, &a.filter.load_gains()?),
        Some(Command::Replay(a)) => window(&a.input, &a.filter.load_gains()?, &a.window),
        Some(Command::Render(a)) => render(&a),
        Some(Command::Live(mut a)) => {
            a.filter = a.filter.load_gains()?;
            live::live(&a)
        }
        Some(Command::Allan(a)) => allan::allan(&a),
        Some(Command::Tune(a)) => tune::tune(&a),
        Some(Command::Gnss(a)) => gnss::gnss(&a),
        Some(Command::Level(a)) => live::level(&a),
        None => {
            let demo = demo_recording();
            if !demo.exists() {
                bail!(
                    "the bundled demo flight {} is missing; make it with `glass-ahrs sim --scenario outage --seed 1 -o {}`",
                    demo.display(),
                    demo.display()
                );
            }
            window(&demo, &FilterArgs::default(), &cli.window)
        }
    }
}

fn window(input: &Path, args: &FilterArgs, w: &WindowArgs) -> Result<()> {
    use crate::replay::player::Player;
    use crate::ui::app::{WindowOptions, run_window};
    // The window asks for repaints itself at 20 Hz; the player needs no callback here.
    let player = Player::start(input, |p| filter_config(args, p), || {})?;
    for c in WindowOptions::initial_controls(w.paused, w.start, w.speed) {
        player.control(c);
    }
    if w.paused && w.screenshot.is_some() {
        // The screenshot shows the paused state, not whatever the first frame caught.
        let at = w.start.unwrap_or(0.0);
        if crate::ui::app::settle(&player, at, std::time::Duration::from_secs(20)).is_none() {
            bail!("{}: could not hold the replay at {at} s", input.display());
        }
    }
    let name = input.file_name().map_or_else(
        || input.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    run_window(
        player,
        name,
        &WindowOptions {
            fullscreen: w.fullscreen,
            night: w.night,
            quit_after_secs: w.quit_after,
            screenshot: w.screenshot.clone(),
        },
    )?;
    Ok(())
}

/// Parses `WIDTHxHEIGHT`.
///
/// # Errors
/// A sentence when it is not two whole numbers from 16 to 8192.
pub fn parse_size(text: &str) -> Result<(u32, u32)> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if (16..=8192).contains(&w) && (16..=8192).contains(&h) => Ok((w, h)),
        _ => bail!("--size must be WIDTHxHEIGHT with each from 16 to 8192 pixels, not `{text}`"),
    }
}

fn render(a: &RenderArgs) -> Result<()> {
    use crate::ui::{Display, headless::Headless};
    let (w, h) = parse_size(&a.size)?;
    if a.window {
        return render_window(a, w, h);
    }
    let display = if let Some(input) = &a.input {
        let Some(at) = a.at else {
            bail!(
                "render {}: say which moment with --at SECONDS",
                input.display()
            );
        };
        let replay = replay::Replay::open(input, |p| filter_config(&FilterArgs::default(), p))?;
        for w in replay.warnings() {
            eprintln!("warning: {w}");
        }
        let Some((start, end)) = replay.span_ns() else {
            bail!("{}: the recording holds no messages", input.display());
        };
        if !(at >= 0.0 && at.is_finite()) || start + (at * 1e9) as u64 > end {
            bail!(
                "{}: --at {at} is outside the recording (0 to {:.1} s)",
                input.display(),
                (end - start) as f64 * 1e-9
            );
        }
        let t = start + (at * 1e9) as u64;
        let Some(f) = replay.filter_at(t)? else {
            bail!("{}: no gyro sample before {at} s", input.display());
        };
        let est = f.estimate();
        let age = est.time_ns.map_or(f64::INFINITY, |s| (t - s) as f64 * 1e-9);
        Display::from_estimate(&est, age, a.night, None)
    } else {
        let mut d = Display::at(a.yaw, a.pitch, a.roll);
        d.frame.slip = a.slip;
        d.night = a.night;
        d.frame.brightness = if a.night { 0.45 } else { 1.0 };
        match a.flag {
            Some(RenderFlag::Aligning) => d.mode = fusion::Mode::Aligning,
            Some(RenderFlag::GpsLost) => {
                d.mode = fusion::Mode::Coasting;
                d.coast_secs = a.coast;
                d.sigma_deg = [a.sigma; 3];
                d.aided = [false; 3];
            }
            Some(RenderFlag::GpsPartial) => {
                d.mode = fusion::Mode::Coasting;
                d.coast_secs = a.coast;
                d.sigma_deg = [0.1, a.sigma, a.sigma];
                d.aided = [true, false, false];
            }
            Some(RenderFlag::Fail) => {
                d.mode = fusion::Mode::Failed;
                d.frame.failed = true;
            }
            None => {}
        }
        d
    };
    let mut gpu = Headless::new()?;
    let rgba = gpu.render(&display, w, h)?;
    let png = crate::render::offscreen::encode_png(w, h, rgba)?;
    std::fs::write(&a.output, png)
        .with_context(|| format!("{}: cannot write", a.output.display()))?;
    Ok(())
}

/// `render FILE --at T --window`: the replay window, paused at `T`, headless.
fn render_window(a: &RenderArgs, w: u32, h: u32) -> Result<()> {
    use crate::replay::player::Player;
    use crate::ui::app::{Controls, app_ui, apply_style, settle};
    let (Some(input), Some(at)) = (&a.input, a.at) else {
        bail!("render --window: give a recording and --at SECONDS");
    };
    let player = Player::start(input, |p| filter_config(&FilterArgs::default(), p), || {})?;
    let Some(snap) = settle(&player, at, std::time::Duration::from_secs(20)) else {
        bail!("{}: could not hold the replay at {at} s", input.display());
    };
    let controls = Controls {
        snap,
        night: a.night,
        fullscreen: false,
        name: input.file_name().map_or_else(
            || input.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        ),
    };
    let mut gpu = crate::ui::headless::Headless::new()?;
    apply_style(gpu.context());
    let rgba = gpu.render_ui(w, h, |ui| {
        let _ = app_ui(ui, &controls);
    })?;
    let png = crate::render::offscreen::encode_png(w, h, rgba)?;
    std::fs::write(&a.output, png)
        .with_context(|| format!("{}: cannot write", a.output.display()))?;
    Ok(())
}

/// Where the bundled demo flight lives.
#[must_use]
pub fn demo_recording() -> PathBuf {
    let local = PathBuf::from("recordings/demo.mcap");
    if local.exists() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap")
}

fn sim(a: &SimArgs) -> Result<()> {
    for (p, name) in [
        (a.gps_dropout, "--gps-dropout"),
        (a.gps_invalid, "--gps-invalid"),
        (a.gps_wrong_fix, "--gps-wrong-fix"),
    ] {
        if !(0.0..=1.0).contains(&p) {
            bail!("{name} must be a probability between 0 and 1, not {p}");
        }
    }
    if a.gps == GpsSource::CarrierPhase
        && (a.gps_invalid > 0.0 || a.gps_wrong_fix > 0.0 || a.gps_correlated_deg > 0.0)
    {
        bail!(
            "--gps-invalid, --gps-wrong-fix and --gps-correlated-deg shape --gps noise only; the carrier-phase solver makes its own errors and flags"
        );
    }
    let opts = SimOptions {
        gyro: a.gyro,
        gyro_hz: a.gyro_hz,
        gps: GpsModel {
            rate_hz: a.gps_hz,
            dropout_probability: a.gps_dropout,
            invalid_probability: a.gps_invalid,
            wrong_fix_probability: a.gps_wrong_fix,
            correlated_sigma_deg: a.gps_correlated_deg,
            correlated_tau_secs: a.gps_correlated_tau,
            carrier_phase: (a.gps == GpsSource::CarrierPhase).then(|| CarrierPhaseModel {
                installation: a.installation,
                start_secs: a.gnss_time,
                ..CarrierPhaseModel::default()
            }),
            ..GpsModel::default()
        },
        duration_secs: a.duration,
        accel: !a.no_accel,
        heading_deg: a.heading_deg,
        ..SimOptions::new(a.scenario, a.seed)
    };
    write_simulation(&opts, &a.output)
}

/// Simulates `opts` into a recording at `path`.
///
/// # Errors
/// Bad options or an I/O failure.
pub fn write_simulation(opts: &SimOptions, path: &Path) -> Result<()> {
    write_simulation_with(opts, path, WriterOptions::default())
}

/// [`write_simulation`] with the writer's chunking options.
///
/// # Errors
/// Bad options or an I/O failure.
pub fn write_simulation_with(opts: &SimOptions, path: &Path, options: WriterOptions) -> Result<()> {
    let sim = Simulator::new(*opts)?;
    let mut meta = BTreeMap::new();
    meta.insert("gyro_profile".to_string(), opts.gyro.name().to_string());
    meta.insert("scenario".to_string(), opts.scenario.name().to_string());
    meta.insert("seed".to_string(), opts.seed.to_string());
    if let Some(c) = opts.gps.carrier_phase {
        meta.insert("installation".to_string(), c.installation.to_string());
    }
    let mut w = Writer::create_with(path, &meta, options)?;
    let mut result = Ok(());
    sim.run(|t_ns, ev| {
        if result.is_err() {
            return;
        }
        let msg = match ev {
            SimEvent::Gyro(r) => Message::Gyro(record::GyroMsg {
                p_dps: round_dp(r.x.to_degrees(), 4),
                q_dps: round_dp(r.y.to_degrees(), 4),
                r_dps: round_dp(r.z.to_degrees(), 4),
            }),
            SimEvent::Accel(f) => Message::Accel(record::AccelMsg {
                x_mps2: round_dp(f.x, 3),
                y_mps2: round_dp(f.y, 3),
                z_mps2: round_dp(f.z, 3),
            }),
            SimEvent::Gps(e) => {
                if let Some(p) = &e.phases {
                    let phase = Message::GnssPhase(record::GnssPhaseMsg {
                        baselines_m: p.baselines_m.map(Into::into),
                        satellites: p.sights.iter().map(crate::gnss::Sight::to_record).collect(),
                    });
                    result = w.write(t_ns, &phase);
                    if result.is_err() {
                        return;
                    }
                }
                let d = e.attitude.to_degrees_normalized();
                Message::GpsAttitude(record::GpsAttitudeMsg {
                    yaw_deg: round_dp(d[0], 3),
                    pitch_deg: round_dp(d[1], 3),
                    roll_deg: round_dp(d[2], 3),
                    valid: e.valid,
                    sigma_deg: e.sigma_rad.map(|s| s.map(|x| round_dp(x.to_degrees(), 4))),
                    slow_sigma_deg: e
                        .slow_sigma_rad
                        .map(|s| s.map(|x| round_dp(x.to_degrees(), 4))),
                })
            }
            SimEvent::Truth {
                attitude,
                bias_rad_per_sec: b,
            } => {
                let d = attitude.to_degrees_normalized();
                Message::Truth(record::TruthMsg {
                    yaw_deg: round_dp(d[0], 5),
                    pitch_deg: round_dp(d[1], 5),
                    roll_deg: round_dp(d[2], 5),
                    bias_p_dps: Some(round_dp(b.x.to_degrees(), 7)),
                    bias_q_dps: Some(round_dp(b.y.to_degrees(), 7)),
                    bias_r_dps: Some(round_dp(b.z.to_degrees(), 7)),
                })
            }
        };
        result = w.write(t_ns, &msg);
    });
    result?;
    w.finish()?;
    Ok(())
}

/// The filter configuration for `args`, with `recorded_profile` from the recording.
#[must_use]
pub fn filter_config(args: &FilterArgs, recorded_profile: Option<GyroProfile>) -> Config {
    let profile = args
        .profile
        .or(recorded_profile)
        .unwrap_or(GyroProfile::Horizon);
    let noise = args.noise.unwrap_or_else(|| profile.noise_model());
    let mut cfg = if args.paper {
        Config::paper(noise)
    } else {
        Config {
            noise,
            ..Config::default()
        }
    };
    if args.no_gating {
        cfg.gating = false;
    }
    if args.constant_gain {
        cfg.time_varying_gain = false;
    }
    cfg
}

/// The `/ahrs/attitude` body for an estimate (see [`AttitudeMsg::from_estimate`]).
#[must_use]
pub fn attitude_message(est: &fusion::Estimate) -> AttitudeMsg {
    AttitudeMsg::from_estimate(est)
}

/// Counts of what a pass over a recording did, for the closing summary line.
#[derive(Debug, Default)]
pub struct PassSummary {
    /// Messages read.
    pub messages: u64,
    /// Messages of known topics that could not be decoded, per topic.
    pub undecodable: BTreeMap<String, u64>,
    /// The filter's counters.
    pub counters: fusion::Counters,
    /// Previous `/ahrs/attitude` messages dropped (replaced by the new fusion).
    pub replaced_attitude: u64,
    /// Warnings the reader gave about the file (printed as they came).
    pub warnings: u64,
}

impl std::fmt::Display for PassSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.counters;
        write!(
            f,
            "{} messages; gyro: {} used, {} non-finite, {} out of order, {} gaps; GPS: {} fused, {} gated out, {} invalid, {} non-finite, {} stale; {} resets",
            self.messages,
            c.gyro_samples,
            c.gyro_non_finite,
            c.gyro_out_of_order,
            c.gyro_gaps,
            c.gps_accepted,
            c.gps_gated,
            c.gps_invalid,
            c.gps_non_finite,
            c.gps_stale,
            c.resets
        )?;
        for (topic, n) in &self.undecodable {
            write!(f, "; {n} undecodable {topic} messages skipped")?;
        }
        if self.warnings > 0 {
            write!(f, "; {} warnings about the file (see above)", self.warnings)?;
        }
        if self.replaced_attitude > 0 {
            write!(
                f,
                "; {} earlier /ahrs/attitude and /ahrs/pose messages replaced",
                self.replaced_attitude
            )?;
        }
        Ok(())
    }
}

/// A one-line progress bar on stderr for files of more than 5 MB, when stderr is a
/// terminal; silent otherwise (pipes, CI, tests).
pub(crate) struct Progress {
    total_bytes: u64,
    shown: bool,
    next_update: std::time::Instant,
}

impl Progress {
    pub(crate) fn new(input: &Path) -> Self {
        use std::io::IsTerminal;
        let total_bytes = std::fs::metadata(input).map_or(0, |m| m.len());
        let shown = std::io::stderr().is_terminal() && total_bytes > 5_000_000;
        Self {
            total_bytes,
            shown,
            next_update: std::time::Instant::now(),
        }
    }

    pub(crate) fn update(&mut self, done_bytes: u64) {
        if !self.shown || std::time::Instant::now() < self.next_update {
            return;
        }
        self.next_update = std::time::Instant::now() + std::time::Duration::from_millis(200);
        let frac = done_bytes as f64 / self.total_bytes.max(1) as f64;
        let filled = (frac * 30.0) as usize;
        eprint!(
            "\r[{}{}] {:>3.0} % of {:.1} MB",
            "#".repeat(filled.min(30)),
            " ".repeat(30 - filled.min(30)),
            100.0 * frac,
            self.total_bytes as f64 / 1e6
        );
    }

    pub(crate) fn finish(&self) {
        if self.shown {
            eprint!("\r{}\r", " ".repeat(50));
        }
    }
}

/// Prints the reader's warnings to stderr; returns how many.
fn print_warnings<R: std::io::Read>(reader: &mut Reader<R>) -> u64 {
    let mut n = 0;
    for w in reader.take_warnings() {
        eprintln!("warning: {w}");
        n += 1;
    }
    n
}

/// What a pass over a recording hands on, in order.
pub enum PassEvent {
    /// An input message (not an earlier `/ahrs/attitude` or `/ahrs/pose`), to keep.
    Record(record::Record),
    /// The estimate after the gyro sample at this time, ns.
    Attitude(u64, fusion::Estimate),
}

/// Runs the filter over every message of `input`, giving `sink` every input record and,
/// after each gyro sample, the estimate.
fn pass(
    input: &Path,
    args: &FilterArgs,
    mut sink: impl FnMut(PassEvent) -> Result<()>,
) -> Result<PassSummary> {
    let mut reader = Reader::open(input)?;
    let mut filter: Option<Ahrs> = None;
    let mut summary = PassSummary::default();
    let mut progress = Progress::new(input);
    while let Some(item) = reader.next() {
        summary.warnings += print_warnings(&mut reader);
        progress.update(reader.position());
        let rec = item?;
        summary.messages += 1;
        let decoded = match rec.decode() {
            Ok(m) => m,
            Err(reason) => {
                let n = summary
                    .undecodable
                    .entry(rec.topic_name().to_string())
                    .or_insert(0);
                if *n == 0 {
                    eprintln!(
                        "warning: {}: {} message at log_time {} ns (record at byte {}) is not valid: {reason}; such messages are kept in the output but not used",
                        input.display(),
                        rec.topic_name(),
                        rec.log_time_ns(),
                        rec.offset
                    );
                }
                *n += 1;
                None
            }
        };
        if matches!(decoded, Some(Message::Attitude(_))) || rec.topic_name() == record::POSE_TOPIC {
            summary.replaced_attitude += 1;
            continue;
        }
        let t = rec.log_time_ns();
        if filter.is_none() && matches!(decoded, Some(Message::Gyro(_))) {
            let recorded = replay::recorded_profile(&rec);
            filter = Some(Ahrs::new(filter_config(args, recorded)).with_context(|| {
                format!("{}: the gyro error model admits no gain", input.display())
            })?);
        }
        sink(PassEvent::Record(rec))?;
        if let (Some(f), Some(msg)) = (filter.as_mut(), decoded.as_ref())
            && replay::feed(f, t, msg)
        {
            sink(PassEvent::Attitude(t, f.estimate()))?;
        }
    }
    progress.finish();
    summary.warnings += print_warnings(&mut reader);
    if let Some(f) = &filter {
        summary.counters = *f.counters();
    }
    Ok(summary)
}

/// Interval between `/ahrs/pose` messages, ns (10 Hz: enough for a 3-D view).
pub const POSE_INTERVAL_NS: u64 = 100_000_000;

/// `fuse`: copies every message of `input` to `output` and adds `/ahrs/attitude` after each
/// gyro sample, and `/ahrs/pose` for Foxglove at up to 10 Hz. An `/ahrs/attitude` or
/// `/ahrs/pose` already in the input is replaced.
///
/// # Errors
/// Unreadable input, unwritable output.
pub fn fuse(input: &Path, output: &Path, args: &FilterArgs) -> Result<PassSummary> {
    if input == output {
        bail!("{}: fuse cannot write over its own input", output.display());
    }
    // Reading, decoding, fusing and laying out records here; the writer compresses and
    // writes chunks on a thread of its own.
    let mut w = Writer::create(output, &BTreeMap::new())?;
    let mut next_pose_ns = 0u64;
    let summary = pass(input, args, |event| {
        match event {
            PassEvent::Record(rec) => w.copy(&rec.raw)?,
            PassEvent::Attitude(t, est) => {
                w.write_encoded(t, Topic::Attitude, &attitude_message(&est).to_json())?;
                // Foxglove's 3-D view at up to 10 Hz.
                if t >= next_pose_ns {
                    next_pose_ns = t + POSE_INTERVAL_NS;
                    w.write_pose(t, &est.attitude.to_quaternion())?;
                }
            }
        }
        Ok(())
    })?;
    w.finish()?;
    Ok(summary)
}

/// Reads a fused recording's attitude, truth and GPS into memory and evaluates it.
///
/// # Errors
/// Unreadable file, or no `/ahrs/attitude` or `/truth/attitude` in it.
pub fn eval_file(input: &Path, bias_tolerance_dps: f64) -> Result<eval::Report> {
    let mut fused = Vec::new();
    let mut truth = Vec::new();
    let mut gps = Vec::new();
    let mut reader = Reader::open(input)?;
    while let Some(item) = reader.next() {
        print_warnings(&mut reader);
        let rec = item?;
        let t_ns = rec.log_time_ns();
        match rec.decode() {
            Ok(Some(Message::Attitude(a))) => fused.push(FusedSample {
                t_ns,
                attitude_deg: [a.yaw_deg, a.pitch_deg, a.roll_deg],
                bias_dps: [a.bias_p_dps, a.bias_q_dps, a.bias_r_dps],
                mode: a.mode,
                sigma_deg: a.sigma_deg,
            }),
            Ok(Some(Message::Truth(t))) => truth.push(TruthSample {
                t_ns,
                attitude_deg: [t.yaw_deg, t.pitch_deg, t.roll_deg],
                bias_dps: match (t.bias_p_dps, t.bias_q_dps, t.bias_r_dps) {
                    (Some(p), Some(q), Some(r)) => Some([p, q, r]),
                    _ => None,
                },
            }),
            Ok(Some(Message::GpsAttitude(g))) if g.valid => gps.push(t_ns),
            Ok(_) => {}
            Err(reason) => eprintln!(
                "warning: {}: {} message at log_time {t_ns} ns skipped: {reason}",
                input.display(),
                rec.topic_name()
            ),
        }
    }
    print_warnings(&mut reader);
    if fused.is_empty() {
        bail!(
            "{}: no /ahrs/attitude messages; run `glass-ahrs fuse` on it first",
            input.display()
        );
    }
    if truth.is_empty() {
        bail!(
            "{}: no /truth/attitude messages to compare with",
            input.display()
        );
    }
    fused.sort_by_key(|f| f.t_ns);
    truth.sort_by_key(|t| t.t_ns);
    Ok(eval::evaluate(&fused, &truth, &gps, bias_tolerance_dps))
}

/// A few lines a person reads.
#[must_use]
pub fn report_text(r: &eval::Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let axes =
        |a: &eval::Axes| format!("yaw {:.3}  pitch {:.3}  roll {:.3}", a.yaw, a.pitch, a.roll);
    let _ = writeln!(
        s,
        "aligned at {}",
        r.aligned_at_s
            .map_or("never".to_string(), |t| format!("{t:.1} s"))
    );
    let _ = writeln!(s, "aided rms °:      {}", axes(&r.aided.rms_deg));
    let _ = writeln!(s, "aided max °:      {}", axes(&r.aided.max_deg));
    let _ = writeln!(
        s,
        "bias converged (±{} °/s): {}",
        r.bias_tolerance_dps,
        r.bias_convergence_s
            .map_or("no".to_string(), |t| format!("at {t:.1} s"))
    );
    for o in &r.outages {
        let _ = writeln!(
            s,
            "GPS outage at {:.0} s for {:.0} s: max error °: {}",
            o.start_s,
            o.duration_s,
            axes(&o.max_error_deg)
        );
        for (k, e) in &o.error_deg_at {
            let _ = writeln!(
                s,
                "  {k:>4} s in: error {}  (1σ {})",
                axes(e),
                axes(&o.sigma_deg_at[k])
            );
        }
    }
    let _ = writeln!(s, "inside 1σ:        {}", axes(&r.within_1sigma));
    let _ = writeln!(s, "inside 2σ:        {}", axes(&r.within_2sigma));
    s
}

/// `replay` (text readout until the display lands): fuses the recording and prints the
/// attitude, mode and 1σ every `every_secs` of flight time, then the evaluation when the
/// recording has truth.
fn replay(input: &Path, every_secs: f64, args: &FilterArgs) -> Result<()> {
    let mut next_ns = 0u64;
    let step_ns = (every_secs.max(0.05) * 1e9) as u64;
    let mut t0 = None;
    println!("replaying {} (text readout)", input.display());
    println!(
        "    time  mode       heading   pitch    roll   1σ yaw/pitch/roll °    bias p/q/r °/s"
    );
    let summary = pass(input, args, |event| {
        if let PassEvent::Attitude(t, est) = event {
            let start = *t0.get_or_insert(t);
            if t >= next_ns {
                next_ns = t + step_ns;
                let d = est.attitude.to_degrees_normalized();
                let sg = est.sigma_rad.map(f64::to_degrees);
                let b = est.bias_rad_per_sec.map(f64::to_degrees);
                println!(
                    "{:>7.1}s  {:<9} {:>7.1}° {:>+6.1}° {:>+6.1}°   {:>5.2} {:>5.2} {:>5.2}     {:+.4} {:+.4} {:+.4}",
                    (t - start) as f64 * 1e-9,
                    est.mode.as_str(),
                    d[0],
                    d[1],
                    d[2],
                    sg[0],
                    sg[1],
                    sg[2],
                    b[0],
                    b[1],
                    b[2]
                );
            }
        }
        Ok(())
    })?;
    println!("{summary}");
    Ok(())
}
