//! `glass-ahrs live` and `glass-ahrs level`: serial sensors in, the display (or, headless,
//! fusion and a recording) out.

use super::{FilterArgs, ServeArgs, warn};
use crate::sensor::control::{self, ControlSetup, Controls};
use crate::sensor::drive::{Ports, drive, measure_level, process_cpu_secs};
use crate::sensor::live::{LiveSnapshot, Session};
use crate::sensor::mount::Aircraft;
use crate::sensor::phase::PhaseSolve;
use crate::sensor::port::{self, PortSpec};
use crate::serve::control::{BoxAccess, pairing_code};
use crate::serve::live_source;
use anyhow::{Context, Result, bail};
use clap::Args;
use glass_format::{Writer, WriterOptions};
use glass_gnss::calibrate::Calibration;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// `live` arguments.
#[derive(Debug, Args)]
#[allow(clippy::struct_excessive_bools, reason = "command-line switches")]
pub struct LiveArgs {
    /// A serial port, `PATH[:BAUD]` (115200 baud if not given); repeat for more. Every port
    /// is decoded for every protocol (NMEA HDT and PASHR, UBX NAV-ATT, NAV-RELPOSNED and
    /// ESF-RAW, the `$GYRO` line).
    #[arg(long = "port", value_name = "PATH[:BAUD]")]
    pub ports: Vec<String>,
    /// List the serial ports the system has, and exit.
    #[arg(long)]
    pub list_ports: bool,
    /// Record everything decoded, and each port's raw bytes, to this MCAP file. An
    /// existing file is refused (a recording is never replaced silently) unless
    /// `--overwrite`; `{time}` in the name becomes the UTC start time, `YYYYMMDD-HHMMSS`
    /// (`--record 'flight-{time}.mcap'`: a new file each start).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Let `--record FILE` replace an existing file.
    #[arg(long)]
    pub overwrite: bool,
    /// The folder the page's "record" control writes new recordings to
    /// (`glass-YYYYMMDD-HHMMSS.mcap`, UTC; an existing file is never overwritten). Without
    /// it, `--record FILE`'s folder. Needs `--serve`.
    #[arg(long, value_name = "DIR")]
    pub record_dir: Option<PathBuf>,
    /// No window: fuse (and record) until Ctrl-C, or `--exit-when-idle`.
    #[arg(long)]
    pub headless: bool,
    /// The aircraft file: how the gyro unit and the antennas are mounted.
    #[arg(long, value_name = "FILE.toml")]
    pub aircraft: Option<PathBuf>,
    /// Stop once no port has sent a byte for this many seconds (the end of a stream).
    #[arg(long, value_name = "SECS", value_parser = super::finite_f64)]
    pub exit_when_idle: Option<f64>,
    /// Start fullscreen (a cockpit tablet).
    #[arg(long)]
    pub fullscreen: bool,
    /// Start in the night palette.
    #[arg(long)]
    pub night: bool,
    /// Stop after this many seconds (the window closes; headless, the session ends and
    /// its recording is finished).
    #[arg(long, value_parser = super::finite_f64)]
    pub quit_after: Option<f64>,
    /// Solve the ports' raw carrier phases (`$PHASE` lines, docs/sensors.md) for the GPS
    /// attitude with this calibration (`gnss calibrate`: the array's baselines, line bias and
    /// phase map), as `gnss solve --calibration` does.
    #[arg(long, value_name = "FILE.json")]
    pub gnss_calibration: Option<PathBuf>,
    /// With --gnss-calibration: follow the line bias's drift over the last H hours of
    /// epochs (the causal follower of `gnss solve --track-line-bias H --causal`; 0.1 suits
    /// a flight).
    #[arg(long, value_name = "HOURS", requires = "gnss_calibration", value_parser = super::finite_f64)]
    pub track_line_bias: Option<f64>,
    #[command(flatten)]
    pub filter: FilterArgs,
    #[command(flatten)]
    pub serve: ServeArgs,
}

/// The calibration `--gnss-calibration` names (`live`, `level`), read.
fn load_gnss_calibration(path: Option<&Path>) -> Result<Option<Calibration>> {
    let Some(p) = path else {
        return Ok(None);
    };
    let text =
        std::fs::read_to_string(p).with_context(|| format!("{}: cannot read", p.display()))?;
    Ok(Some(Calibration::parse(&text, &p.display().to_string())?))
}

/// `level` arguments.
#[derive(Debug, Args)]
pub struct LevelArgs {
    /// The port(s) with the GPS attitude and the gyro, `PATH[:BAUD]`.
    #[arg(long = "port", value_name = "PATH[:BAUD]", required = true)]
    pub ports: Vec<String>,
    /// The aircraft file to update (made if missing).
    #[arg(long, value_name = "FILE.toml")]
    pub aircraft: PathBuf,
    /// Seconds of data to average.
    #[arg(long, default_value_t = 60.0, value_parser = super::finite_f64)]
    pub secs: f64,
    /// The aircraft's true heading while levelling (from a compass rose or a surveyed
    /// line), degrees: the antenna array's heading offset is measured too.
    #[arg(long, allow_hyphen_values = true, value_parser = super::finite_f64)]
    pub heading: Option<f64>,
    /// Solve the ports' raw carrier phases (`$PHASE` lines) with this calibration (`gnss
    /// calibrate`) for the array's attitude, as `live --gnss-calibration` does.
    #[arg(long, value_name = "FILE.json")]
    pub gnss_calibration: Option<PathBuf>,
}

fn load_aircraft(path: Option<&Path>) -> Result<Aircraft> {
    match path {
        Some(p) => Ok(Aircraft::load(p)?),
        None => Ok(Aircraft::default()),
    }
}

/// The most ports one session reads (a thread each); tested with every byte of each
/// recorded (docs/robustness.md, "Limits").
pub const MAX_PORTS: usize = 64;

fn specs(ports: &[String]) -> Result<Vec<PortSpec>> {
    if ports.is_empty() {
        bail!("live: give at least one --port PATH[:BAUD] (see --list-ports)");
    }
    if ports.len() > MAX_PORTS {
        bail!(
            "live: at most {MAX_PORTS} ports at once ({} --port given)",
            ports.len()
        );
    }
    ports.iter().map(|p| Ok(PortSpec::parse(p)?)).collect()
}

/// Where the page's "record" control writes: `--record-dir`, else `--record FILE`'s folder.
fn record_dir(a: &LiveArgs) -> Result<Option<PathBuf>> {
    if let Some(dir) = &a.record_dir {
        if a.serve.serve.is_none() {
            bail!(
                "live --record-dir {}: recordings there are started from the cockpit page; give --serve too (or --record FILE)",
                dir.display()
            );
        }
        if !dir.is_dir() {
            bail!("live --record-dir {}: not a folder", dir.display());
        }
        return Ok(Some(dir.clone()));
    }
    Ok(a.record.as_ref().map(|file| match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }))
}

/// The page's controls (level, recording), behind a pairing code: only with `--serve`.
fn attach_controls(
    a: &LiveArgs,
    record: Option<&Path>,
    record_dir: Option<PathBuf>,
    session: &mut Session,
) -> Result<(Option<Controls>, Option<String>)> {
    if a.serve.serve.is_none() {
        return Ok((None, None));
    }
    let setup = ControlSetup {
        record_dir,
        aircraft_file: a.aircraft.clone(),
    };
    let recording = record.map(|p| {
        p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    });
    let (controls, inbox) = control::link(setup, recording);
    session.attach_controls(inbox);
    let code = pairing_code()
        .map_err(|e| anyhow::anyhow!("live --serve: cannot make a pairing code: {e}"))?;
    Ok((Some(controls), Some(code)))
}

/// Sets `stop` after `secs` seconds (`--quit-after` of a headless session); a time too
/// long to count is for ever.
fn stop_after(stop: &Arc<AtomicBool>, secs: f64) -> Result<()> {
    let Ok(wait) = std::time::Duration::try_from_secs_f64(secs.max(0.0)) else {
        return Ok(());
    };
    let stop = Arc::clone(stop);
    std::thread::Builder::new()
        .name("glass-ahrs quit-after".to_owned())
        .spawn(move || {
            std::thread::sleep(wait);
            stop.store(true, Ordering::Relaxed);
        })
        .context("cannot start the --quit-after timer")?;
    Ok(())
}

/// Now, s since 1970 (0 before it).
fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// `--record`: the file claimed (refused when it exists, unless `--overwrite`; `{time}`
/// filled in) and its live writer.
fn open_record(a: &LiveArgs) -> Result<(Option<PathBuf>, Option<Writer>)> {
    let record = match &a.record {
        Some(p) => Some(
            control::claim_recording_path(p, unix_now(), a.overwrite)
                .with_context(|| format!("live --record {}", p.display()))?,
        ),
        None => None,
    };
    let recorder = match &record {
        Some(p) => Some(Writer::create_with(
            p,
            &glass_format::convert::aircraft_axes_metadata(),
            WriterOptions::live(),
        )?),
        None => None,
    };
    Ok((record, recorder))
}

/// The live session on a thread of its own (the window is on the main thread). A panic
/// there is caught: the snapshot says why (the window shows ATT FAIL and the sentence) and
/// the thread's result is that error.
fn spawn_worker(
    mut session: Session,
    ports: Ports,
    stop: &Arc<AtomicBool>,
    shared: &Arc<Mutex<LiveSnapshot>>,
    idle: Option<f64>,
) -> Result<std::thread::JoinHandle<Result<()>>> {
    let (shared2, stop2) = (Arc::clone(shared), Arc::clone(stop));
    std::thread::Builder::new()
        .name("glass-ahrs live".to_owned())
        .spawn(move || -> Result<()> {
            let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                drive(&mut session, &ports, &stop2, idle, Some(&shared2), warn)
            }));
            ports.close();
            let r = match ran {
                Ok(r) => r,
                Err(p) => {
                    // The window shows ATT FAIL and why; the command fails with it. The
                    // recording keeps every chunk flushed before (it is written in place).
                    let why = format!(
                        "the live thread failed: {}",
                        glass_format::panic_message(&*p)
                    );
                    shared2
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner)
                        .failed = Some(why.clone());
                    bail!("{why}");
                }
            };
            session.finish()?;
            Ok(r?)
        })
        .context("cannot start the live thread")
}

/// `glass-ahrs live`.
///
/// # Errors
/// A sentence naming the port, file or value at fault.
pub fn live(a: &LiveArgs) -> Result<()> {
    if a.list_ports {
        let ports = port::list().context("cannot list the serial ports")?;
        if ports.is_empty() {
            println!("no serial ports found");
        }
        for (name, kind) in ports {
            println!("{name}\t{kind}");
        }
        return Ok(());
    }
    let specs = specs(&a.ports)?;
    let aircraft = load_aircraft(a.aircraft.as_deref())?;
    if let Some(h) = a.track_line_bias
        && h <= 0.0
    {
        bail!("live --track-line-bias {h}: a positive number of hours");
    }
    let gnss_calibration = load_gnss_calibration(a.gnss_calibration.as_deref())?;
    let record_dir = record_dir(a)?;
    let (record, recorder) = open_record(a)?;
    let names: Vec<String> = specs.iter().map(|s| s.path.clone()).collect();
    let mut session = Session::new(aircraft, a.filter.options()?.config(None), &names, recorder)?;
    if let Some(c) = gnss_calibration {
        session.solve_phases(c, a.track_line_bias);
    }
    let (controls, code) = attach_controls(a, record.as_deref(), record_dir, &mut session)?;
    let ports = Ports::open(&specs)?;
    let stop = Arc::new(AtomicBool::new(false));
    let started = std::time::Instant::now();
    let shared = Arc::new(Mutex::new(session.snapshot(0)));
    let source = live_source(
        Arc::clone(&shared),
        ports.clock,
        controls.as_ref().map(Controls::shared),
    );
    let access = match (controls, &code) {
        (Some(controls), Some(code)) => BoxAccess::Live {
            code: code.clone(),
            controls,
        },
        _ => BoxAccess::Replay,
    };
    let server = super::start_server_with(&a.serve, Arc::clone(&source), access)?;
    let gdl90 = super::start_gdl90(&a.serve, source)?;
    let outputs = server.is_some() || gdl90.is_some();
    if a.headless || (outputs && !super::have_display()) {
        let s2 = Arc::clone(&stop);
        // Ctrl-C or SIGTERM: stop and finish the recording. A second handler cannot be set
        // in one process (tests call this twice): then only end of stream stops it.
        let _ = ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed));
        if let Some(secs) = a.quit_after {
            stop_after(&stop, secs)?;
        }
        // The page reads the session's snapshots; without one nobody does.
        let publish = outputs.then_some(&*shared);
        let result = drive(&mut session, &ports, &stop, a.exit_when_idle, publish, warn);
        ports.close();
        let snap = session.snapshot(0);
        session.finish()?;
        result?;
        let c = snap.counters;
        eprintln!(
            "live: {} gyro samples, {} GPS fixes fused ({} partial), {} gated out, {} stale, {} invalid",
            c.gyro_samples, c.gps_accepted, c.gps_partial, c.gps_gated, c.gps_stale, c.gps_invalid
        );
        if let Some(cpu) = process_cpu_secs() {
            let wall = started.elapsed().as_secs_f64();
            eprintln!(
                "live: {cpu:.2} s of CPU in {wall:.1} s ({:.1} % of one core)",
                100.0 * cpu / wall.max(1e-9)
            );
        }
        for s in &snap.sources {
            eprintln!("  {}", s.line(0));
        }
        for w in &snap.warnings {
            eprintln!("warning: {w}");
        }
        return Ok(());
    }
    let clock = ports.clock;
    let worker = spawn_worker(session, ports, &stop, &shared, a.exit_when_idle)?;
    let opts = crate::window::live::LiveWindowOptions {
        fullscreen: a.fullscreen,
        night: a.night,
        quit_after_secs: a.quit_after,
        pairing_code: code,
    };
    let window = crate::window::live::run_live_window(Arc::clone(&shared), clock, &opts);
    stop.store(true, Ordering::Relaxed);
    let worked = worker.join().map_err(|p| {
        anyhow::anyhow!(
            "the live thread failed: {}",
            glass_format::panic_message(&*p)
        )
    })?;
    window?;
    worked
}

/// `glass-ahrs level`: on level ground, at rest, average the GPS attitude and the gyro rates
/// and save the antenna array's pitch and roll offset (and heading offset, given the
/// aircraft's heading) to the aircraft file.
///
/// # Errors
/// A sentence saying what is missing: too few GPS attitudes, the aircraft moving.
pub fn level(a: &LevelArgs) -> Result<()> {
    let specs = specs(&a.ports)?;
    let mut aircraft = if a.aircraft.exists() {
        Aircraft::load(&a.aircraft)?
    } else {
        Aircraft::default()
    };
    if !(a.secs.is_finite() && a.secs >= 5.0) {
        bail!("level: --secs must be at least 5");
    }
    let phases =
        load_gnss_calibration(a.gnss_calibration.as_deref())?.map(|c| PhaseSolve::new(c, None));
    eprintln!("level: hold still for {:.0} s…", a.secs);
    let (m, input) = measure_level(&specs, &aircraft, a.secs, phases)?;
    if input.phase_epochs_unused > 0 {
        warn(format!(
            "level: {} carrier-phase epochs did not solve or came incomplete",
            input.phase_epochs_unused
        ));
    }
    if input.bad_checksum + input.undecodable > 0 {
        warn(format!(
            "level: {} frames ignored ({} with a bad checksum, {} that did not decode)",
            input.bad_checksum + input.undecodable,
            input.bad_checksum,
            input.undecodable
        ));
    }
    m.apply(&mut aircraft, a.secs, a.heading);
    aircraft.save(&a.aircraft)?;
    eprintln!(
        "level: antenna offset heading {:.2}°, pitch {:.2}°, roll {:.2}° from {} attitudes; gyro at rest {:+.3}/{:+.3}/{:+.3} °/s; saved to {}",
        aircraft.antenna.offset_deg[0],
        aircraft.antenna.offset_deg[1],
        aircraft.antenna.offset_deg[2],
        m.attitudes,
        m.gyro_rest_dps[0],
        m.gyro_rest_dps[1],
        m.gyro_rest_dps[2],
        a.aircraft.display()
    );
    Ok(())
}
