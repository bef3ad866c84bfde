//! `glass-ahrs live` and `glass-ahrs level`: serial sensors in, the display (or, headless,
//! fusion and a recording) out.

use super::{FilterArgs, filter_config};
use crate::record::{Writer, WriterOptions};
use crate::sensor::decode::{Reading, decode};
use crate::sensor::framing::Framer;
use crate::sensor::live::{LiveSnapshot, Session};
use crate::sensor::mount::{Aircraft, LevelRecord};
use crate::sensor::port::{self, Clock, PortEvent, PortSpec};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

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
    /// Record everything decoded, and each port's raw bytes, to this MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// No window: fuse (and record) until Ctrl-C, or `--exit-when-idle`.
    #[arg(long)]
    pub headless: bool,
    /// The aircraft file: how the gyro unit and the antennas are mounted.
    #[arg(long, value_name = "FILE.toml")]
    pub aircraft: Option<PathBuf>,
    /// Stop once no port has sent a byte for this many seconds (the end of a stream).
    #[arg(long, value_name = "SECS")]
    pub exit_when_idle: Option<f64>,
    /// Start fullscreen (a cockpit tablet).
    #[arg(long)]
    pub fullscreen: bool,
    /// Start in the night palette.
    #[arg(long)]
    pub night: bool,
    /// Close after this many seconds.
    #[arg(long)]
    pub quit_after: Option<f64>,
    #[command(flatten)]
    pub filter: FilterArgs,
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
    #[arg(long, default_value_t = 60.0)]
    pub secs: f64,
    /// The aircraft's true heading while levelling (from a compass rose or a surveyed
    /// line), degrees: the antenna array's heading offset is measured too.
    #[arg(long, allow_hyphen_values = true)]
    pub heading: Option<f64>,
}

fn load_aircraft(path: Option<&Path>) -> Result<Aircraft> {
    match path {
        Some(p) => Ok(Aircraft::load(p)?),
        None => Ok(Aircraft::default()),
    }
}

fn specs(ports: &[String]) -> Result<Vec<PortSpec>> {
    if ports.is_empty() {
        bail!("live: give at least one --port PATH[:BAUD] (see --list-ports)");
    }
    ports
        .iter()
        .map(|p| PortSpec::parse(p).map_err(anyhow::Error::msg))
        .collect()
}

/// The ports' threads and their events.
struct Ports {
    rx: std::sync::mpsc::Receiver<PortEvent>,
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
    clock: Clock,
}

impl Ports {
    fn open(specs: &[PortSpec]) -> Result<Self> {
        let (tx, rx) = channel();
        let stop = Arc::new(AtomicBool::new(false));
        let clock = Clock::start();
        let threads = specs
            .iter()
            .enumerate()
            .map(|(i, s)| port::spawn(i, s.clone(), clock, tx.clone(), Arc::clone(&stop)))
            .collect::<std::io::Result<Vec<_>>>()
            .context("cannot start a port thread")?;
        Ok(Self {
            rx,
            stop,
            threads,
            clock,
        })
    }

    fn close(self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads {
            let _ = t.join();
        }
    }
}

/// Runs a session until `stop` (or idle), publishing snapshots to `shared`.
fn drive(
    session: &mut Session,
    ports: &Ports,
    stop: &AtomicBool,
    exit_when_idle: Option<f64>,
    shared: Option<&Mutex<LiveSnapshot>>,
) -> Result<()> {
    let mut last_byte = ports.clock.now_ns();
    let mut next_flush = last_byte + 1_000_000_000;
    let mut next_publish = 0;
    loop {
        match ports.rx.recv_timeout(Duration::from_millis(50)) {
            Ok(PortEvent::Bytes {
                source,
                host_ns,
                data,
            }) => {
                last_byte = host_ns;
                session.on_bytes(source, host_ns, &data)?;
            }
            Ok(PortEvent::Connected { source, host_ns }) => {
                session.on_connected(source, host_ns)?;
            }
            Ok(PortEvent::Lost {
                source,
                host_ns,
                reason,
            }) => {
                eprintln!("port {}: {reason}", session.port(source));
                session.on_lost(source, host_ns, &reason)?;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        let now = ports.clock.now_ns();
        if now >= next_flush {
            session.flush()?;
            next_flush = now + 1_000_000_000;
        }
        // For the window: at most every 10 ms (above any display's refresh), not once per
        // gyro sample.
        if let Some(s) = shared
            && now >= next_publish
        {
            *s.lock().unwrap_or_else(PoisonError::into_inner) = session.snapshot(now);
            next_publish = now + 10_000_000;
        }
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if exit_when_idle.is_some_and(|secs| now.saturating_sub(last_byte) as f64 * 1e-9 > secs) {
            break;
        }
    }
    Ok(())
}

/// This process's CPU time (all threads, user and system), s, from `/proc/self/stat`
/// (Linux; fields 14 and 15 in clock ticks of 1/100 s).
fn process_cpu_secs() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name may hold spaces: count fields after its closing parenthesis.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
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
    let recorder = match &a.record {
        Some(p) => Some(Writer::create_with(
            p,
            &std::collections::BTreeMap::new(),
            WriterOptions::live(),
        )?),
        None => None,
    };
    let names: Vec<String> = specs.iter().map(|s| s.path.clone()).collect();
    let mut session = Session::new(aircraft, filter_config(&a.filter, None), &names, recorder)?;
    let ports = Ports::open(&specs)?;
    let stop = Arc::new(AtomicBool::new(false));
    let started = std::time::Instant::now();
    if a.headless {
        let s2 = Arc::clone(&stop);
        // Ctrl-C or SIGTERM: stop and finish the recording. A second handler cannot be set
        // in one process (tests call this twice): then only end of stream stops it.
        let _ = ctrlc::set_handler(move || s2.store(true, Ordering::Relaxed));
        let result = drive(&mut session, &ports, &stop, a.exit_when_idle, None);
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
    let shared = Arc::new(Mutex::new(session.snapshot(0)));
    let clock = ports.clock;
    let (shared2, stop2, idle) = (Arc::clone(&shared), Arc::clone(&stop), a.exit_when_idle);
    let worker = std::thread::Builder::new()
        .name("glass-ahrs live".to_owned())
        .spawn(move || -> Result<()> {
            let r = drive(&mut session, &ports, &stop2, idle, Some(&shared2));
            ports.close();
            session.finish()?;
            r
        })
        .context("cannot start the live thread")?;
    let opts = crate::ui::live::LiveWindowOptions {
        fullscreen: a.fullscreen,
        night: a.night,
        quit_after_secs: a.quit_after,
    };
    let window = crate::ui::live::run_live_window(Arc::clone(&shared), clock, &opts);
    stop.store(true, Ordering::Relaxed);
    let worked = worker
        .join()
        .map_err(|_| anyhow::anyhow!("the live thread failed"))?;
    window?;
    worked
}

/// What `level` measured: mean array attitude (degrees) and gyro rates at rest.
struct LevelMeasure {
    heading_deg: f64,
    pitch_deg: f64,
    roll_deg: f64,
    gyro_rest_dps: [f64; 3],
    attitudes: u32,
}

fn measure_level(specs: &[PortSpec], aircraft: &Aircraft, secs: f64) -> Result<LevelMeasure> {
    let ports = Ports::open(specs)?;
    let mut framers: Vec<Framer> = specs.iter().map(|_| Framer::new()).collect();
    let (mut sin, mut cos, mut pitch, mut roll, mut n_att) = (0.0, 0.0, 0.0, 0.0, 0u32);
    let (mut gyro_sum, mut gyro_sq, mut n_gyro) = ([0.0f64; 3], [0.0f64; 3], 0u32);
    let until = (secs * 1e9) as u64;
    eprintln!("level: hold still for {secs:.0} s…");
    while ports.clock.now_ns() < until {
        let Ok(ev) = ports.rx.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        let PortEvent::Bytes { source, data, .. } = ev else {
            continue;
        };
        framers[source].push(&data);
        while let Some(frame) = framers[source].next_frame() {
            for r in decode(&frame).unwrap_or_default() {
                match r {
                    Reading::Attitude {
                        euler_rad,
                        valid: true,
                        ..
                    } => {
                        sin += euler_rad[0].sin();
                        cos += euler_rad[0].cos();
                        pitch += euler_rad[1];
                        roll += euler_rad[2];
                        n_att += 1;
                    }
                    Reading::Gyro {
                        rate_rad_per_sec, ..
                    } => {
                        let body = aircraft.gyro_to_body(&rate_rad_per_sec);
                        for i in 0..3 {
                            gyro_sum[i] += body[i].to_degrees();
                            gyro_sq[i] += body[i].to_degrees().powi(2);
                        }
                        n_gyro += 1;
                    }
                    _ => {}
                }
            }
        }
    }
    ports.close();
    if n_att < 10 {
        bail!(
            "level: only {n_att} valid GPS attitudes in {secs:.0} s; a full attitude source (PASHR, NAV-ATT) is needed"
        );
    }
    let rest = gyro_sum.map(|s| s / f64::from(n_gyro.max(1)));
    if n_gyro > 0 {
        let spread: Vec<f64> = (0..3)
            .map(|i| {
                (gyro_sq[i] / f64::from(n_gyro) - rest[i] * rest[i])
                    .max(0.0)
                    .sqrt()
            })
            .collect();
        if spread.iter().any(|s| *s > 0.5) {
            bail!(
                "level: the gyros say the aircraft moved (rate spread {:.2}/{:.2}/{:.2} °/s); hold it still and run again",
                spread[0],
                spread[1],
                spread[2]
            );
        }
    }
    let n = f64::from(n_att);
    Ok(LevelMeasure {
        heading_deg: sin.atan2(cos).to_degrees(),
        pitch_deg: (pitch / n).to_degrees(),
        roll_deg: (roll / n).to_degrees(),
        gyro_rest_dps: rest,
        attitudes: n_att,
    })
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
    let m = measure_level(&specs, &aircraft, a.secs)?;
    // Thousandths of a degree: far below what the GPS resolves, and readable in the file.
    let round = |x: f64| (x * 1000.0).round() / 1000.0;
    aircraft.antenna.offset_deg[1] = round(m.pitch_deg);
    aircraft.antenna.offset_deg[2] = round(m.roll_deg);
    if let Some(h) = a.heading {
        aircraft.antenna.offset_deg[0] = round(crate::fusion::wrap_deg(m.heading_deg - h));
    }
    aircraft.level = Some(LevelRecord {
        when_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        secs: a.secs,
        gyro_rest_dps: m.gyro_rest_dps.map(|x| (x * 1e4).round() / 1e4),
    });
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
