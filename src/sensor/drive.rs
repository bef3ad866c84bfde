//! The ports' threads driving a live session ([`drive`]), and the `level` measurement over
//! the same threads ([`measure_level`]).

use super::decode::{Reading, decode};
use super::framing::Framer;
use super::live::{LiveSnapshot, Session};
use super::mount::Aircraft;
use super::port::{self, Clock, PortEvent, PortSpec};
use glass_format::RecordError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

/// Why the ports could not be driven, or `level` measured nothing usable.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// A port thread could not be started.
    #[error("cannot start a port thread: {0}")]
    Thread(std::io::Error),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Too few GPS attitudes for `level`.
    #[error(
        "level: only {n} valid GPS attitudes in {secs:.0} s; a full attitude source (PASHR, NAV-ATT) is needed"
    )]
    TooFewAttitudes {
        /// How many came.
        n: u32,
        /// In how long, s.
        secs: f64,
    },
    /// The gyros moved during `level`.
    #[error(
        "level: the gyros say the aircraft moved (rate spread {:.2}/{:.2}/{:.2} °/s); hold it still and run again",
        spread_dps[0], spread_dps[1], spread_dps[2]
    )]
    Moved {
        /// Standard deviation of each axis's rate, °/s.
        spread_dps: [f64; 3],
    },
}

/// The ports' threads and their events.
pub struct Ports {
    rx: std::sync::mpsc::Receiver<PortEvent>,
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
    /// The clock every port stamps its bytes with.
    pub clock: Clock,
}

impl Ports {
    /// Starts one thread per port.
    ///
    /// # Errors
    /// [`DriveError::Thread`] when a thread cannot be started.
    pub fn open(specs: &[PortSpec]) -> Result<Self, DriveError> {
        let (tx, rx) = channel();
        let stop = Arc::new(AtomicBool::new(false));
        let clock = Clock::start();
        let threads = specs
            .iter()
            .enumerate()
            .map(|(i, s)| port::spawn(i, s.clone(), clock, tx.clone(), Arc::clone(&stop)))
            .collect::<std::io::Result<Vec<_>>>()
            .map_err(DriveError::Thread)?;
        Ok(Self {
            rx,
            stop,
            threads,
            clock,
        })
    }

    /// Stops the threads and waits for them.
    pub fn close(self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads {
            let _ = t.join();
        }
    }
}

/// Runs a session until `stop` (or `exit_when_idle` seconds without a byte), publishing
/// snapshots to `shared`; a lost port is also told to `warn`.
///
/// # Errors
/// [`DriveError::Record`] when the recording cannot be written.
pub fn drive(
    session: &mut Session,
    ports: &Ports,
    stop: &AtomicBool,
    exit_when_idle: Option<f64>,
    shared: Option<&Mutex<LiveSnapshot>>,
    mut warn: impl FnMut(String),
) -> Result<(), DriveError> {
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
                warn(format!("port {}: {reason}", session.port(source)));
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
#[must_use]
pub fn process_cpu_secs() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name may hold spaces: count fields after its closing parenthesis.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// What `level` measured: mean array attitude (degrees) and gyro rates at rest.
pub struct LevelMeasure {
    /// Mean heading of the array, °.
    pub heading_deg: f64,
    /// Mean pitch, °.
    pub pitch_deg: f64,
    /// Mean roll, °.
    pub roll_deg: f64,
    /// Mean gyro rates at rest, body axes, °/s.
    pub gyro_rest_dps: [f64; 3],
    /// Valid attitudes averaged.
    pub attitudes: u32,
}

/// Averages `secs` of the ports' GPS attitudes and gyro rates at rest.
///
/// # Errors
/// [`DriveError`] when the ports cannot be read, too few attitudes came, or the gyros
/// say the aircraft moved.
pub fn measure_level(
    specs: &[PortSpec],
    aircraft: &Aircraft,
    secs: f64,
) -> Result<LevelMeasure, DriveError> {
    let ports = Ports::open(specs)?;
    let mut framers: Vec<Framer> = specs.iter().map(|_| Framer::new()).collect();
    let (mut sin, mut cos, mut pitch, mut roll, mut n_att) = (0.0, 0.0, 0.0, 0.0, 0u32);
    let (mut gyro_sum, mut gyro_sq, mut n_gyro) = ([0.0f64; 3], [0.0f64; 3], 0u32);
    let until = (secs * 1e9) as u64;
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
        return Err(DriveError::TooFewAttitudes { n: n_att, secs });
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
            return Err(DriveError::Moved {
                spread_dps: [spread[0], spread[1], spread[2]],
            });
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
