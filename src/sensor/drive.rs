//! The ports' threads driving a live session ([`drive`]), and the `level` measurement over
//! the same threads ([`measure_level`]).

use super::clock::{WallWatch, clocks_together, wall_secs};
use super::decode::{Reading, decode};
use super::framing::Framer;
pub use super::level::LevelMeasure;
use super::level::{LevelAverage, LevelError};
use super::live::{LiveSnapshot, Session};
use super::mount::Aircraft;
use super::phase::{PhaseAssembler, PhaseSolve};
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
    /// `level` measured nothing usable: too few GPS attitudes, or the aircraft moved.
    #[error(transparent)]
    Level(#[from] LevelError),
    /// `level` had too few attitudes, and the ports sent raw phases it had no calibration
    /// for.
    #[error(
        "{0}; the ports sent carrier phases ($PHASE lines): give --gnss-calibration FILE.json to solve them"
    )]
    PhasesUnsolved(LevelError),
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

/// How often a live recording's open chunk is written out and synced, ns (the writer's
/// live chunks are as long): a power cut loses at most this much.
const FLUSH_EVERY_NS: u64 = 500_000_000;

/// Runs a session until `stop` (or `exit_when_idle` seconds without a byte), publishing
/// snapshots to `shared`; a lost port is also told to `warn`.
///
/// # Errors
/// [`DriveError::Record`] when the recording cannot be written.
///
/// # Panics
/// Only at the tests' fail point `live` (`GLASS_AHRS_FAIL_POINT`).
pub fn drive(
    session: &mut Session,
    ports: &Ports,
    stop: &AtomicBool,
    exit_when_idle: Option<f64>,
    shared: Option<&Mutex<LiveSnapshot>>,
    mut warn: impl FnMut(String),
) -> Result<(), DriveError> {
    let mut last_byte = ports.clock.now_ns();
    let mut next_flush = last_byte + FLUSH_EVERY_NS;
    let mut next_publish = 0;
    let (mono, wall_s) = clocks_together(|| ports.clock.now_ns(), wall_secs);
    let mut wall = WallWatch::new(mono, wall_s);
    let mut next_wall_look = last_byte + 1_000_000_000;
    assert!(!glass_format::fail_point("live"), "fail point `live`");
    loop {
        // Idle means nothing waiting, not an old byte processed late (after the session
        // was held up, the bytes that came meanwhile are still queued).
        let mut nothing_waiting = false;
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
            Err(RecvTimeoutError::Timeout) => nothing_waiting = true,
            // Every reader thread has ended (each failure was reported as a lost port): the
            // session goes on, so the display keeps saying so, until stopped or idle.
            Err(RecvTimeoutError::Disconnected) => {
                nothing_waiting = true;
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        let now = ports.clock.now_ns();
        // The page's commands (level, recording): taken here, between port events, so
        // the fusion never waits for them.
        session.poll_controls(now)?;
        if now >= next_wall_look {
            // Not `now`: the controls may have taken a while since it was read.
            let (mono, wall_s) = clocks_together(|| ports.clock.now_ns(), wall_secs);
            if let Some(step) = wall.look(mono, wall_s) {
                session.on_wall_clock_step(now, step)?;
            }
            next_wall_look = now + 1_000_000_000;
        }
        if now >= next_flush {
            session.flush()?;
            next_flush = now + FLUSH_EVERY_NS;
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
        if nothing_waiting
            && exit_when_idle.is_some_and(|secs| now.saturating_sub(last_byte) as f64 * 1e-9 > secs)
        {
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

/// What `level` read besides what it averaged: frames it could not use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LevelInput {
    /// Candidate frames with a wrong checksum.
    pub bad_checksum: u64,
    /// Frames with a good checksum that did not decode (a malformed sentence or message).
    pub undecodable: u64,
    /// `$PHASE` lines, which need a calibration to be solved.
    pub phase_lines: u64,
    /// `$PHASE` epochs that did not solve, or came incomplete.
    pub phase_epochs_unused: u64,
}

/// Averages `secs` of the ports' GPS attitudes and gyro rates at rest (`$PHASE` epochs
/// solved by `phases` when given: attitudes too); also counts the frames that could not be
/// used, so that `level` can say how many it ignored.
///
/// # Errors
/// [`DriveError`] when the ports cannot be read, too few attitudes came, or the gyros
/// say the aircraft moved.
pub fn measure_level(
    specs: &[PortSpec],
    aircraft: &Aircraft,
    secs: f64,
    mut phases: Option<PhaseSolve>,
) -> Result<(LevelMeasure, LevelInput), DriveError> {
    let ports = Ports::open(specs)?;
    let mut framers: Vec<Framer> = specs.iter().map(|_| Framer::new()).collect();
    let mut epochs: Vec<PhaseAssembler> = specs.iter().map(|_| PhaseAssembler::default()).collect();
    let mut average = LevelAverage::new();
    let mut input = LevelInput::default();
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
            let Ok(readings) = decode(&frame) else {
                input.undecodable += 1;
                continue;
            };
            for r in readings {
                match r {
                    Reading::Attitude {
                        euler_rad,
                        valid: true,
                        ..
                    } => average.attitude(euler_rad),
                    Reading::Gyro {
                        rate_rad_per_sec, ..
                    } => average.gyro(&aircraft.gyro_to_body(&rate_rad_per_sec)),
                    Reading::Phase {
                        time_us,
                        count,
                        satellite,
                    } => {
                        input.phase_lines += 1;
                        let Some(p) = &mut phases else {
                            continue;
                        };
                        let pushed = epochs[source].push(time_us, count, satellite);
                        input.phase_epochs_unused += u64::from(pushed.dropped);
                        if let Some(sats) = pushed.complete {
                            match p.epoch(ports.clock.now_ns(), sats).1 {
                                Some((e, _, _)) => {
                                    average.attitude([e.yaw_rad, e.pitch_rad, e.roll_rad]);
                                }
                                None => input.phase_epochs_unused += 1,
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    ports.close();
    input.bad_checksum = framers.iter().map(|f| f.counters().bad_checksum).sum();
    match average.finish(secs) {
        Err(e @ LevelError::TooFewAttitudes { .. })
            if phases.is_none() && input.phase_lines > 0 =>
        {
            Err(DriveError::PhasesUnsolved(e))
        }
        m => Ok((m?, input)),
    }
}
