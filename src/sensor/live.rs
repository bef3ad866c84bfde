//! The live session: bytes from the ports in; fused attitude, per-source status and a
//! recording out. No threads and no ports here — [`Session::on_bytes`],
//! [`Session::on_connected`] and [`Session::on_lost`] are called by whoever reads the ports
//! (`glass-ahrs live`, the tests) with the host's monotonic time.
//!
//! Time: a message that carries receiver time (UBX iTOW) or sensor time (`$GYRO` µs) is
//! stamped with it, mapped onto the host clock by the smallest offset seen (the least
//! delayed arrival), so arrival jitter does not reach the filter; everything else is stamped
//! at arrival. Gyro samples that arrive together (one ESF-RAW message) are spread evenly over
//! the time since the previous message. A GPS attitude more than 400 ms older than the gyro
//! time is not fused (the filter's own check).

use super::decode::{DecodeError, Reading, decode};
use super::fix::Assembler;
use super::framing::Framer;
use super::mount::Aircraft;
use super::phase::{PhaseAssembler, PhaseSolve};
use glass_core::{AccelReading, Ahrs, BaselineFix, Config, Euler, GpsAttitude, GpsFix, Rejection};
use glass_format::{
    AttitudeMsg, GpsAttitudeMsg, GpsBaselineMsg, GyroMsg, Message, RecordError, SatellitePhase,
    Writer,
};
use glass_gnss::calibrate::Calibration;
use std::collections::BTreeSet;

use super::clock::ClockMap;
use super::control::{Command, Inbox, LevelState, QUEUE, new_recording_path};
use super::level::LevelAverage;
use super::mount_check::MountCheck;
pub use super::status::{Link, LiveSnapshot, SourceCounters, SourceStatus};
use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
pub use glass_format::EVENT_TOPIC;
use glass_format::{BOX_EVENT_SCHEMA, BOX_EVENT_TOPIC, EVENT_SCHEMA, RAW_SCHEMA};

/// The `/raw/<name>` topic of a port: the last part of its path, made safe.
#[must_use]
pub fn raw_topic(port: &str) -> String {
    let name = port.rsplit('/').find(|s| !s.is_empty()).unwrap_or("port");
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("/raw/{safe}")
}

struct Source {
    status: SourceStatus,
    framer: Framer,
    raw_topic: String,
    device_clock: ClockMap,
    /// The same sensor clock for its accelerometer lines (mapped apart: the gyro's map
    /// never stamps one instant twice, and the two streams interleave).
    accel_clock: ClockMap,
    itow_clock: ClockMap,
    last_arrival_ns: Option<u64>,
    /// iTOW of the latest full attitude: a baseline of the same epoch adds nothing.
    last_full_itow: Option<u32>,
    /// First `(sensor µs, host ns)` of its gyro clock, to check the clock's rate.
    gyro_clock_start: Option<(u64, u64)>,
    /// NMEA position and velocity, paired into fixes.
    fix: Assembler,
    /// The receiver clock of its `$PHASE` epochs.
    phase_clock: ClockMap,
    /// The `$PHASE` epoch whose satellites are coming.
    phase_epoch: PhaseAssembler,
}

/// A level's outcome while its aircraft file is being saved.
struct LevelSaving {
    /// The outcome's sentence, to which the save's is added.
    text: String,
    /// When the level ended, ns.
    ended_ns: u64,
    path: std::path::PathBuf,
    thread: std::thread::JoinHandle<Result<(), super::mount::MountError>>,
}

/// A level's sentence with how its save went.
fn saved_sentence(
    text: &str,
    path: &std::path::Path,
    saved: Result<(), super::mount::MountError>,
) -> String {
    match saved {
        Ok(()) => format!("{text}, saved to {}", path.display()),
        Err(e) => format!("{text}, not saved: {e}"),
    }
}

/// What a thread of the session's (a recording finished, an aircraft file saved) gave
/// back; its panic as the error `panicked` makes of it.
fn joined<E>(
    thread: std::thread::JoinHandle<Result<(), E>>,
    panicked: impl FnOnce(std::io::Error) -> E,
) -> Result<(), E> {
    let which = thread.thread().name().map_or_else(
        || "a session thread".to_owned(),
        |n| format!("the thread {n}"),
    );
    thread.join().unwrap_or_else(|p| {
        Err(panicked(std::io::Error::other(format!(
            "{which} panicked: {}",
            glass_format::panic_message(&*p)
        ))))
    })
}

/// One live session.
pub struct Session {
    aircraft: Aircraft,
    filter: Ahrs,
    sources: Vec<Source>,
    recorder: Option<Writer>,
    /// Recordings stopped from the page, being finished on threads of their own (a slow
    /// disk's last sync must not hold the attitude back): the name and the thread.
    finishing: Vec<(String, std::thread::JoinHandle<Result<(), RecordError>>)>,
    gyro_source: Option<usize>,
    last_gyro_ns: Option<u64>,
    /// When `/imu/temperature` was last recorded.
    last_temperature_ns: Option<u64>,
    /// The latest `/gps/fix` and its time, ns.
    last_fix: Option<(u64, GpsFix)>,
    /// The latest accelerometer reading and the host time it came, ns.
    last_accel: Option<(u64, AccelReading)>,
    warnings: Vec<String>,
    check: MountCheck,
    warned_once: BTreeSet<String>,
    /// A saturated gyro and fixes too soon after another: each episode is said anew.
    saturation: Episode,
    too_frequent: Episode,
    /// The page's commands, when the session has controls (`live --serve`).
    controls: Option<Inbox>,
    /// A level measurement under way.
    level_run: Option<LevelRun>,
    /// A level's outcome waiting for its aircraft file to be saved (on a thread of its own:
    /// the save is made durable, and the attitude must not wait for the disk).
    level_saving: Option<LevelSaving>,
    /// The GPS delay the box last said it weighs fixes with, s.
    said_delay_secs: f64,
    /// Raw carrier phases solved here, when given a calibration.
    phases: Option<PhaseSolve>,
}

/// A level measurement of a running session.
struct LevelRun {
    average: LevelAverage,
    started_ns: u64,
    secs: u32,
}

/// A `RELPOSNED` baseline this far from the configured length is not used (as in `ArduPilot`).
const BASELINE_LENGTH_TOLERANCE: f64 = 0.2;

/// Something that comes and goes (a saturated gyro, fixes too frequent), said once an
/// episode: an episode starts when nothing of it was seen for the quiet time.
#[derive(Clone, Copy, Debug)]
struct Episode {
    quiet_ns: u64,
    last_ns: Option<u64>,
}

impl Episode {
    const fn after_quiet(quiet_ns: u64) -> Self {
        Self {
            quiet_ns,
            last_ns: None,
        }
    }

    /// It was seen at `now_ns`: is that the start of an episode?
    fn starts(&mut self, now_ns: u64) -> bool {
        let new = self
            .last_ns
            .is_none_or(|t| now_ns.saturating_sub(t) > self.quiet_ns);
        self.last_ns = Some(now_ns);
        new
    }
}

/// Warnings the display keeps, newest last.
const MAX_WARNINGS: usize = 16;

/// Distinct warnings remembered so as to say each once.
const MAX_WARNED: usize = 1024;

impl Session {
    /// A session over `ports` (their paths, in `--port` order), recording to `recorder`.
    ///
    /// # Errors
    /// The filter's gain design error for a bad noise model.
    pub fn new(
        aircraft: Aircraft,
        config: Config,
        ports: &[String],
        recorder: Option<Writer>,
    ) -> Result<Self, glass_core::GainError> {
        let mut topics = BTreeSet::new();
        let sources = ports
            .iter()
            .map(|p| {
                let mut topic = raw_topic(p);
                while !topics.insert(topic.clone()) {
                    topic.push('_');
                }
                Source {
                    status: SourceStatus {
                        port: p.clone(),
                        link: Link::Waiting,
                        counters: SourceCounters::default(),
                        last_byte_ns: None,
                        sends: BTreeSet::new(),
                    },
                    framer: Framer::new(),
                    raw_topic: topic,
                    device_clock: ClockMap::default(),
                    itow_clock: ClockMap::default(),
                    accel_clock: ClockMap::default(),
                    last_arrival_ns: None,
                    last_full_itow: None,
                    gyro_clock_start: None,
                    fix: Assembler::default(),
                    phase_clock: ClockMap::default(),
                    phase_epoch: PhaseAssembler::default(),
                }
            })
            .collect();
        Ok(Self {
            aircraft,
            said_delay_secs: config.gps_delay_secs,
            filter: Ahrs::new(config)?,
            sources,
            recorder,
            finishing: Vec::new(),
            gyro_source: None,
            last_gyro_ns: None,
            last_temperature_ns: None,
            last_fix: None,
            last_accel: None,
            warnings: Vec::new(),
            check: MountCheck::default(),
            warned_once: BTreeSet::new(),
            saturation: Episode::after_quiet(1_000_000_000),
            too_frequent: Episode::after_quiet(10_000_000_000),
            controls: None,
            level_run: None,
            level_saving: None,
            phases: None,
        })
    }

    /// Solves the `$PHASE` epochs of every port for the array's attitude (instead of
    /// ignoring them), with `calibration`'s baselines, line bias and phase map, the line
    /// bias followed over the last `track_hours` (the causal follower) when given; the
    /// solutions are fused and recorded as `/gps/attitude`, the phases as `/gnss/phase`
    /// (`glass-ahrs gnss solve --track-line-bias H --causal` on the recording gives the
    /// same fixes).
    pub fn solve_phases(&mut self, calibration: Calibration, track_hours: Option<f64>) {
        self.phases = Some(PhaseSolve::new(calibration, track_hours));
    }

    fn event(
        &mut self,
        t_ns: u64,
        source: usize,
        event: &str,
        text: &str,
    ) -> Result<(), RecordError> {
        if let Some(w) = &mut self.recorder {
            let body = serde_json::json!({
                "port": self.sources[source].status.port,
                "event": event,
                "text": text,
            });
            w.write_extra(t_ns, EVENT_TOPIC, EVENT_SCHEMA, body.to_string().as_bytes())?;
        }
        Ok(())
    }

    /// A warning said every time (the start of an episode): in the recording and on the
    /// display.
    fn warn_again(&mut self, t_ns: u64, source: usize, text: String) -> Result<(), RecordError> {
        self.event(t_ns, source, "warning", &text)?;
        self.note(text);
        Ok(())
    }

    /// A `/box/event` into the recording, if there is one.
    fn box_event(&mut self, t_ns: u64, body: &serde_json::Value) -> Result<(), RecordError> {
        match &mut self.recorder {
            Some(w) => w.write_extra(
                t_ns,
                BOX_EVENT_TOPIC,
                BOX_EVENT_SCHEMA,
                body.to_string().as_bytes(),
            ),
            None => Ok(()),
        }
    }

    fn warn(&mut self, t_ns: u64, source: usize, text: String) -> Result<(), RecordError> {
        if self.warned_once.len() >= MAX_WARNED {
            // Bounded over a flight of any length: a warning said long ago may come again.
            self.warned_once.clear();
        }
        if self.warned_once.insert(text.clone()) {
            self.warn_again(t_ns, source, text)?;
        }
        Ok(())
    }

    /// With the delay estimated online: says (display, recording) the delay the filter
    /// weighs fixes with when it has moved 1 ms or more from the one last said.
    fn say_delay(&mut self, t_ns: u64, source: usize) -> Result<(), RecordError> {
        let delay = self.filter.gps_delay_secs();
        if (delay - self.said_delay_secs).abs() < 1e-3 {
            return Ok(());
        }
        self.said_delay_secs = delay;
        let sigma = self.filter.delay_estimate().map_or(f64::NAN, |(_, s)| s);
        let text = format!(
            "GPS attitude delay estimated {:.1} ± {:.1} ms: fixes weighed with it",
            delay * 1e3,
            sigma * 1e3
        );
        self.warn_again(t_ns, source, text)
    }

    /// A warning for the display: the newest [`MAX_WARNINGS`] are kept.
    fn note(&mut self, text: String) {
        if self.warnings.len() >= MAX_WARNINGS {
            self.warnings.remove(0);
        }
        self.warnings.push(text);
    }

    /// The host's wall clock moved by `step_secs` against the monotonic clock (an NTP step,
    /// a suspend and resume): said on the display and in the recording. Nothing the box
    /// times moves: it stamps by the monotonic clock.
    ///
    /// # Errors
    /// [`RecordError`] when the recording cannot be written.
    pub fn on_wall_clock_step(&mut self, host_ns: u64, step_secs: f64) -> Result<(), RecordError> {
        let text = format!(
            "the host's wall clock stepped {} by {:.1} s; the box times by its monotonic clock, so no sample moved",
            if step_secs < 0.0 { "back" } else { "forward" },
            step_secs.abs()
        );
        self.box_event(
            host_ns,
            &serde_json::json!({ "event": "clock-step", "text": text, "step_s": step_secs }),
        )?;
        self.note(text);
        Ok(())
    }

    /// The port opened.
    ///
    /// # Errors
    /// [`RecordError`] when the recording cannot be written.
    pub fn on_connected(&mut self, source: usize, host_ns: u64) -> Result<(), RecordError> {
        self.sources[source].status.link = Link::Connected;
        // A new connection starts a new byte stream.
        self.sources[source].framer =
            Framer::new_with_counters(self.sources[source].framer.counters());
        self.event(host_ns, source, "connected", "port open")
    }

    /// The port is gone (read error, unplugged) or failed to open.
    ///
    /// # Errors
    /// [`RecordError`] when the recording cannot be written.
    pub fn on_lost(
        &mut self,
        source: usize,
        host_ns: u64,
        reason: &str,
    ) -> Result<(), RecordError> {
        let s = &mut self.sources[source].status;
        if s.link == Link::Lost(reason.to_owned()) {
            return Ok(());
        }
        if s.link == Link::Connected {
            s.counters.lost += 1;
        }
        s.link = Link::Lost(reason.to_owned());
        self.event(host_ns, source, "lost", reason)
    }

    /// Bytes read from a port at `host_ns`: recorded raw, framed, decoded, fused, recorded.
    ///
    /// # Errors
    /// [`RecordError`] when the recording cannot be written.
    pub fn on_bytes(
        &mut self,
        source: usize,
        host_ns: u64,
        bytes: &[u8],
    ) -> Result<(), RecordError> {
        if let Some(w) = &mut self.recorder {
            let s = &self.sources[source];
            let body =
                serde_json::json!({ "port": s.status.port, "data_base64": BASE64.encode(bytes) });
            w.write_extra(
                host_ns,
                &s.raw_topic,
                RAW_SCHEMA,
                body.to_string().as_bytes(),
            )?;
        }
        let src = &mut self.sources[source];
        src.status.last_byte_ns = Some(host_ns);
        if src.status.link != Link::Connected {
            src.status.link = Link::Connected;
        }
        src.framer.push(bytes);
        let mut readings = Vec::new();
        while let Some(frame) = src.framer.next_frame() {
            match decode(&frame) {
                Ok(r) => readings.push(r),
                Err(DecodeError::Unknown(_)) => src.status.counters.unknown += 1,
                Err(DecodeError::Malformed { .. }) => src.status.counters.malformed += 1,
            }
        }
        src.status.counters.frames = src.framer.counters();
        for batch in readings {
            // Gyro samples that came in one message without their own time share the
            // interval since the previous arrival.
            let untimed = batch
                .iter()
                .filter(|r| {
                    matches!(
                        r,
                        Reading::Gyro {
                            device_time_us: None,
                            ..
                        }
                    )
                })
                .count();
            let since = self.sources[source].last_arrival_ns.unwrap_or(host_ns);
            let mut k = 0;
            for r in batch {
                let t = if untimed > 1
                    && matches!(
                        r,
                        Reading::Gyro {
                            device_time_us: None,
                            ..
                        }
                    ) {
                    k += 1;
                    since + (host_ns.saturating_sub(since)) * k / untimed as u64
                } else {
                    host_ns
                };
                self.sources[source].status.counters.readings += 1;
                self.reading(source, t, host_ns, r)?;
            }
        }
        self.sources[source].last_arrival_ns = Some(host_ns);
        Ok(())
    }

    fn reading(
        &mut self,
        source: usize,
        t_arrival: u64,
        host_ns: u64,
        r: Reading,
    ) -> Result<(), RecordError> {
        match r {
            Reading::Gyro {
                rate_rad_per_sec,
                device_time_us,
                temp_c,
            } => {
                if let Some(c) = temp_c {
                    self.temperature(t_arrival, c)?;
                }
                self.gyro(source, t_arrival, host_ns, rate_rad_per_sec, device_time_us)
            }
            Reading::Attitude {
                euler_rad,
                sigma_rad,
                valid,
                itow_ms,
            } => {
                self.sources[source].status.sends.insert("attitude");
                let t = self.gps_time(source, itow_ms, t_arrival);
                if valid {
                    self.sources[source].last_full_itow = itow_ms;
                }
                let array = Euler {
                    yaw_rad: euler_rad[0],
                    pitch_rad: euler_rad[1],
                    roll_rad: euler_rad[2],
                };
                self.attitude(source, t, host_ns, &array, (sigma_rad, None), valid)
            }
            Reading::Baseline {
                heading_rad,
                elevation_rad,
                length_m,
                sigma_rad,
                valid,
                itow_ms,
            } => {
                self.sources[source]
                    .status
                    .sends
                    .insert(if elevation_rad.is_some() {
                        "baseline"
                    } else {
                        "heading"
                    });
                let t = self.gps_time(source, itow_ms, t_arrival);
                // The same epoch as a full attitude already fused: nothing new to fuse.
                let paired = itow_ms.is_some() && itow_ms == self.sources[source].last_full_itow;
                self.baseline(
                    source,
                    t,
                    host_ns,
                    (heading_rad, elevation_rad, length_m, sigma_rad, valid),
                    paired,
                )
            }
            Reading::Accel {
                specific_force_mps2,
                device_time_us,
            } => self.accel(
                source,
                t_arrival,
                host_ns,
                specific_force_mps2,
                device_time_us,
            ),
            Reading::Position(p) => {
                let src = &mut self.sources[source];
                src.status.sends.insert("position");
                if let Ok(fix) = src.fix.position(host_ns, &p) {
                    self.gps_fix(t_arrival, &fix)
                } else {
                    src.status.counters.unpaired += 1;
                    Ok(())
                }
            }
            Reading::Velocity {
                ground_speed_mps,
                track_deg,
                valid,
            } => {
                let src = &mut self.sources[source];
                src.status.sends.insert("velocity");
                src.fix
                    .velocity(host_ns, ground_speed_mps, track_deg, valid);
                Ok(())
            }
            Reading::Phase {
                time_us,
                count,
                satellite,
            } => {
                self.sources[source].status.sends.insert("phase");
                self.phase(source, t_arrival, host_ns, (time_us, count), satellite)
            }
            Reading::Fix { fix, itow_ms } => {
                self.sources[source].status.sends.insert("position");
                let t = self.gps_time(source, Some(itow_ms), t_arrival);
                self.gps_fix(t, &fix)
            }
        }
    }

    /// A GPS fix at `t`: recorded (with its Foxglove location) and kept for the display.
    fn gps_fix(&mut self, t: u64, fix: &GpsFix) -> Result<(), RecordError> {
        self.last_fix = Some((t, *fix));
        match &mut self.recorder {
            Some(w) => w.write_fix(t, fix),
            None => Ok(()),
        }
    }

    fn gyro(
        &mut self,
        source: usize,
        t_arrival: u64,
        host_ns: u64,
        rate_rad_per_sec: [f64; 3],
        device_time_us: Option<u64>,
    ) -> Result<(), RecordError> {
        self.sources[source].status.sends.insert("gyro");
        match self.gyro_source {
            None => self.gyro_source = Some(source),
            Some(g) if g != source => {
                let text = format!(
                    "{} sends gyro data too; only {}'s is used",
                    self.sources[source].status.port, self.sources[g].status.port
                );
                return self.warn(host_ns, source, text);
            }
            Some(_) => {}
        }
        let t = match device_time_us {
            Some(us) => {
                self.check_gyro_clock(source, us, host_ns)?;
                self.sources[source]
                    .device_clock
                    .map(i128::from(us) * 1000, host_ns)
            }
            None => t_arrival,
        };
        let rate = self.aircraft.gyro_to_body(&rate_rad_per_sec);
        if let Some(run) = &mut self.level_run {
            run.average.gyro(&rate);
        }
        let saturated = self.filter.counters().gyro_saturated;
        self.filter.propagate(t, &rate);
        if self.filter.counters().gyro_saturated > saturated && self.saturation.starts(host_ns) {
            let text = format!(
                "{}: the gyro reached its range limit; attitude unknown (ATT FAIL) until the next GPS attitude",
                self.sources[source].status.port
            );
            self.warn_again(host_ns, source, text)?;
        }
        self.say_delay(t, source)?;
        let est = self.filter.estimate();
        self.check.gyro(t, &rate, &est.attitude);
        self.last_gyro_ns = Some(host_ns);
        if let Some(w) = &mut self.recorder {
            let d = rate.map(f64::to_degrees);
            w.write(
                t,
                &Message::Gyro(GyroMsg {
                    p_dps: d.x,
                    q_dps: d.y,
                    r_dps: d.z,
                }),
            )?;
            w.write(t, &Message::Attitude(AttitudeMsg::from_estimate(&est)))?;
        }
        Ok(())
    }

    /// An accelerometer sample: turned to the aircraft's axes (the IMU's mounting, as the
    /// gyro's), kept for the display and GDL90, and recorded on `/imu/accel`.
    fn accel(
        &mut self,
        source: usize,
        t_arrival: u64,
        host_ns: u64,
        force: [f64; 3],
        device_time_us: Option<u64>,
    ) -> Result<(), RecordError> {
        self.sources[source].status.sends.insert("accel");
        let t = match device_time_us {
            Some(us) => self.sources[source]
                .accel_clock
                .map(i128::from(us) * 1000, host_ns),
            None => t_arrival,
        };
        let f = self.aircraft.gyro_to_body(&force);
        let Some(reading) = AccelReading::of_specific_force([f.x, f.y, f.z]) else {
            return Ok(());
        };
        self.last_accel = Some((host_ns, reading));
        // With a gains file's `[g_sensitivity]`, the gyro samples from here on are corrected.
        self.filter.set_specific_force([f.x, f.y, f.z]);
        match &mut self.recorder {
            Some(w) => w.write(
                t,
                &Message::Accel(glass_format::AccelMsg {
                    x_mps2: f.x,
                    y_mps2: f.y,
                    z_mps2: f.z,
                }),
            ),
            None => Ok(()),
        }
    }

    /// The gyro's temperature: to the filter at once, to the recording at most once a
    /// second (it changes slowly; every sample would double the recording).
    fn temperature(&mut self, t: u64, temp_c: f64) -> Result<(), RecordError> {
        self.filter.set_temperature(temp_c);
        if self
            .last_temperature_ns
            .is_some_and(|last| t.saturating_sub(last) < 1_000_000_000)
        {
            return Ok(());
        }
        self.last_temperature_ns = Some(t);
        if let Some(w) = &mut self.recorder {
            w.write(
                t,
                &Message::Temperature(glass_format::TemperatureMsg { temp_c }),
            )?;
        }
        Ok(())
    }

    /// A sensor clock that runs more than 5 % fast or slow against the host's stamps its
    /// samples wrongly (they are then dropped as out of order, or bunched): say so.
    fn check_gyro_clock(
        &mut self,
        source: usize,
        us: u64,
        host_ns: u64,
    ) -> Result<(), RecordError> {
        let (us0, host0) = *self.sources[source]
            .gyro_clock_start
            .get_or_insert((us, host_ns));
        let host_s = host_ns.saturating_sub(host0) as f64 * 1e-9;
        if us < us0 {
            // The sensor restarted its clock.
            self.sources[source].gyro_clock_start = Some((us, host_ns));
        } else if host_s >= 10.0 {
            let ratio = (us - us0) as f64 * 1e-6 / host_s;
            if (ratio - 1.0).abs() > 0.05 {
                let text = format!(
                    "{}: the gyro's own clock (t_us) runs {ratio:.2}× the host's; its samples are mistimed",
                    self.sources[source].status.port
                );
                self.warn(host_ns, source, text)?;
            }
        }
        Ok(())
    }

    /// The antenna array's attitude at `t`, with its 1σ and slow 1σ when known: fused,
    /// checked against the mounting, averaged by a level run, recorded.
    fn attitude(
        &mut self,
        source: usize,
        t: u64,
        host_ns: u64,
        array: &Euler,
        (sigma_rad, slow_sigma_rad): (Option<[f64; 3]>, Option<[f64; 3]>),
        valid: bool,
    ) -> Result<(), RecordError> {
        if valid && let Some(run) = &mut self.level_run {
            // The array's own attitude: what `glass-ahrs level` averages.
            run.average
                .attitude([array.yaw_rad, array.pitch_rad, array.roll_rad]);
        }
        let body = self.aircraft.attitude_to_body(array);
        // A rejected fix is counted by the filter.
        let fused = self.filter.correct(
            t,
            &GpsAttitude {
                attitude: body,
                valid,
                sigma_rad,
                slow_sigma_rad,
            },
        );
        if matches!(fused, Err(Rejection::TooFrequent { .. })) && self.too_frequent.starts(host_ns)
        {
            let text = format!(
                "{}: GPS attitudes come faster than the filter fuses them (one per {:.0} ms at most); the others are counted, not fused",
                self.sources[source].status.port,
                self.filter.config().min_fix_interval_secs * 1e3
            );
            self.warn_again(host_ns, source, text)?;
        }
        if valid {
            let warnings =
                self.check
                    .gps(t, [body.yaw_rad, body.pitch_rad, body.roll_rad], [true; 3]);
            for w in warnings {
                self.warn(host_ns, source, w)?;
            }
        }
        if let Some(w) = &mut self.recorder {
            let d = body.to_degrees_normalized();
            w.write(
                t,
                &Message::GpsAttitude(GpsAttitudeMsg {
                    yaw_deg: d[0],
                    pitch_deg: d[1],
                    roll_deg: d[2],
                    valid,
                    sigma_deg: sigma_rad.map(|s| s.map(f64::to_degrees)),
                    slow_sigma_deg: slow_sigma_rad.map(|s| s.map(f64::to_degrees)),
                }),
            )?;
        }
        Ok(())
    }

    /// One satellite of a `$PHASE` epoch; the epoch solved and fused once all its
    /// satellites have come. An epoch left incomplete (a line lost, or one of another
    /// count) is counted `unpaired` and dropped whole.
    fn phase(
        &mut self,
        source: usize,
        t_arrival: u64,
        host_ns: u64,
        (time_us, count): (u64, u8),
        sat: SatellitePhase,
    ) -> Result<(), RecordError> {
        if self.phases.is_none() {
            let text = format!(
                "{} sends carrier phases ($PHASE): give --gnss-calibration FILE.json (gnss calibrate) to solve them",
                self.sources[source].status.port
            );
            return self.warn(host_ns, source, text);
        }
        let src = &mut self.sources[source];
        let t = src.phase_clock.map(i128::from(time_us) * 1000, t_arrival);
        let pushed = src.phase_epoch.push(time_us, count, sat);
        src.status.counters.unpaired += u64::from(pushed.dropped);
        // The same satellite twice in one epoch: the line is not used.
        src.status.counters.malformed += u64::from(pushed.duplicate);
        match pushed.complete {
            Some(satellites) => self.solve_epoch(source, t, host_ns, satellites),
            None => Ok(()),
        }
    }

    /// A whole `$PHASE` epoch at `t`: recorded, solved, and its attitude fused.
    fn solve_epoch(
        &mut self,
        source: usize,
        t: u64,
        host_ns: u64,
        satellites: Vec<SatellitePhase>,
    ) -> Result<(), RecordError> {
        let Some(p) = &mut self.phases else {
            return Ok(());
        };
        let (msg, solved) = p.epoch(t, satellites);
        if let Some(w) = &mut self.recorder {
            w.write(t, &Message::GnssPhase(msg))?;
        }
        match solved {
            Some((euler, sigma, slow)) => {
                self.attitude(source, t, host_ns, &euler, (Some(sigma), slow), true)
            }
            None => self.attitude(
                source,
                t,
                host_ns,
                &Euler::from_degrees(0.0, 0.0, 0.0),
                (None, None),
                false,
            ),
        }
    }

    #[allow(clippy::type_complexity, reason = "the fields of Reading::Baseline")]
    fn baseline(
        &mut self,
        source: usize,
        t: u64,
        host_ns: u64,
        (heading_rad, elevation_rad, length_m, sigma_rad, mut valid): (
            f64,
            Option<f64>,
            Option<f64>,
            Option<[f64; 2]>,
            bool,
        ),
        paired: bool,
    ) -> Result<(), RecordError> {
        if let (Some(len), Some(want)) = (length_m, self.aircraft.antenna.baseline_m)
            && valid
            && (len - want).abs() > BASELINE_LENGTH_TOLERANCE * want
        {
            valid = false;
            let text = format!(
                "{}: RELPOSNED baseline {len:.2} m against {want:.2} m in the aircraft file; not used",
                self.sources[source].status.port
            );
            self.warn(host_ns, source, text)?;
        }
        let body = self.aircraft.baseline_body();
        if !paired {
            let _ = self.filter.correct_baseline(
                t,
                &BaselineFix {
                    body,
                    heading_rad,
                    elevation_rad,
                    sigma_rad,
                    valid,
                },
            );
            if valid {
                let warnings = self
                    .check
                    .gps(t, [heading_rad, 0.0, 0.0], [true, false, false]);
                for w in warnings {
                    self.warn(host_ns, source, w)?;
                }
            }
        }
        if let Some(w) = &mut self.recorder {
            w.write(
                t,
                &Message::GpsBaseline(GpsBaselineMsg {
                    heading_deg: heading_rad.to_degrees().rem_euclid(360.0),
                    elevation_deg: elevation_rad.map(f64::to_degrees),
                    length_m,
                    sigma_deg: sigma_rad.map(|s| s.map(f64::to_degrees)),
                    body,
                    valid,
                }),
            )?;
        }
        Ok(())
    }

    fn gps_time(&mut self, source: usize, itow_ms: Option<u32>, arrival_ns: u64) -> u64 {
        match itow_ms {
            Some(ms) => self.sources[source]
                .itow_clock
                .map(i128::from(ms) * 1_000_000, arrival_ns),
            None => arrival_ns,
        }
    }

    /// Takes the page's commands from `inbox` from now on ([`Session::poll_controls`]).
    pub fn attach_controls(&mut self, inbox: Inbox) {
        self.controls = Some(inbox);
    }

    /// The aircraft file in use (a level measurement changes its antenna offsets).
    #[must_use]
    pub fn aircraft(&self) -> &Aircraft {
        &self.aircraft
    }

    /// Carries out the page's commands that wait (a few at most), and ends a level
    /// measurement that is due. The drive loop calls it with the host's time.
    ///
    /// # Errors
    /// [`RecordError`] when the level's event cannot be written to the recording.
    pub fn poll_controls(&mut self, now_ns: u64) -> Result<(), RecordError> {
        for _ in 0..QUEUE {
            let Some(command) = self.controls.as_ref().and_then(Inbox::next) else {
                break;
            };
            match command {
                Command::Level { secs } => self.start_level(now_ns, secs),
                Command::RecordStart => self.start_recording(),
                Command::RecordStop => self.stop_recording(),
            }
        }
        let due = self.level_run.as_ref().is_some_and(|r| {
            now_ns
                >= r.started_ns
                    .saturating_add(u64::from(r.secs) * 1_000_000_000)
        });
        if due {
            self.end_level(now_ns)?;
        }
        self.level_saved(now_ns, false)?;
        // A stopped recording's error is said on the page and the display; the session
        // goes on.
        let _ = self.finished_recordings(false);
        Ok(())
    }

    /// Says how the recordings being finished ended: those done (all, waiting for them,
    /// when `wait`). The first error, when `wait`.
    fn finished_recordings(&mut self, wait: bool) -> Result<(), RecordError> {
        let mut first_error = None;
        let mut k = 0;
        while k < self.finishing.len() {
            if !wait && !self.finishing[k].1.is_finished() {
                k += 1;
                continue;
            }
            let (name, thread) = self.finishing.swap_remove(k);
            let result = joined(thread, |source| RecordError::Io {
                path: name.clone().into(),
                source,
            });
            if let Err(e) = self.say_finished(&name, result) {
                first_error.get_or_insert(e);
            }
        }
        first_error.map_or(Ok(()), Err)
    }

    /// Starts averaging `secs` of GPS attitudes and gyro rates at rest (as `glass-ahrs
    /// level` does); [`Session::poll_controls`] ends it. One already running goes on.
    pub fn start_level(&mut self, now_ns: u64, secs: u32) {
        if self.level_run.is_some() || self.level_saving.is_some() {
            return;
        }
        self.level_run = Some(LevelRun {
            average: LevelAverage::new(),
            started_ns: now_ns,
            secs,
        });
        if let Some(c) = &self.controls {
            c.set_level(LevelState::Running {
                started_ns: now_ns,
                secs,
            });
        }
    }

    /// The level measurement is due: on success the antenna offsets change for every fix
    /// from now on and are saved to the aircraft file, if there is one.
    fn end_level(&mut self, now_ns: u64) -> Result<(), RecordError> {
        let Some(run) = self.level_run.take() else {
            return Ok(());
        };
        let secs = f64::from(run.secs);
        let m = match run.average.finish(secs) {
            Ok(m) => m,
            Err(e) => return self.level_done(now_ns, "level-failed", e.to_string()),
        };
        m.apply(&mut self.aircraft, secs, None);
        let signed = |x: f64| format!("{x:+.2}").replace('-', "\u{2212}");
        let o = self.aircraft.antenna.offset_deg;
        let text = format!(
            "levelled: pitch {}°, roll {}° from {} attitudes",
            signed(o[1]),
            signed(o[2]),
            m.attitudes
        );
        let Some(path) = self
            .controls
            .as_ref()
            .and_then(|c| c.setup.aircraft_file.clone())
        else {
            return self.level_done(
                now_ns,
                "levelled",
                format!("{text}, not saved: no --aircraft file"),
            );
        };
        // Saved beside the session (the page keeps saying "levelling" until it is).
        let aircraft = self.aircraft.clone();
        let to = path.clone();
        let thread = std::thread::Builder::new()
            .name("aircraft-save".to_owned())
            .spawn(move || aircraft.save(&to));
        if let Ok(thread) = thread {
            self.level_saving = Some(LevelSaving {
                text,
                ended_ns: now_ns,
                path,
                thread,
            });
            Ok(())
        } else {
            let saved = self.aircraft.save(&path);
            let text = saved_sentence(&text, &path, saved);
            self.level_done(now_ns, "levelled", text)
        }
    }

    /// A level saved (all of them, waiting, when `wait`): its outcome said.
    fn level_saved(&mut self, now_ns: u64, wait: bool) -> Result<(), RecordError> {
        if !wait
            && self
                .level_saving
                .as_ref()
                .is_none_or(|s| !s.thread.is_finished())
        {
            return Ok(());
        }
        let Some(s) = self.level_saving.take() else {
            return Ok(());
        };
        let saved = joined(s.thread, |source| super::mount::MountError::Io {
            path: s.path.display().to_string(),
            source,
        });
        let text = saved_sentence(&s.text, &s.path, saved);
        // No other level starts while one is saved: the offsets are still its own.
        self.level_done(now_ns, "levelled", text)
    }

    /// A level's outcome: into the recording and onto the page.
    fn level_done(&mut self, now_ns: u64, event: &str, text: String) -> Result<(), RecordError> {
        self.box_event(
            now_ns,
            &serde_json::json!({
                "event": event,
                "text": text,
                "offset_deg": self.aircraft.antenna.offset_deg,
            }),
        )?;
        if let Some(c) = &self.controls {
            c.set_level(LevelState::Done(text));
        }
        Ok(())
    }

    /// Starts a new recording in the record folder (the page's `record/start`).
    fn start_recording(&mut self) {
        let Some(c) = &self.controls else {
            return;
        };
        if self.recorder.is_some() {
            // Already recording: nothing to start (the asking side says so first).
            c.set_recording(c.recording_name(), None);
            return;
        }
        let Some(dir) = c.setup.record_dir.clone() else {
            c.set_recording(None, Some("recording not started: no folder".to_owned()));
            return;
        };
        let unix_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let made = new_recording_path(&dir, unix_s)
            .map_err(|e| e.to_string())
            .and_then(|path| {
                Writer::create_with(
                    &path,
                    &glass_format::convert::aircraft_axes_metadata(),
                    glass_format::WriterOptions::live(),
                )
                .map(|w| (path.clone(), w))
                .map_err(|e| {
                    // The name was reserved empty: give it back.
                    let _ = std::fs::remove_file(&path);
                    e.to_string()
                })
            });
        match made {
            Ok((path, w)) => {
                let name = path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                self.recorder = Some(w);
                c.set_recording(Some(name.clone()), Some(format!("recording to {name}")));
            }
            Err(e) => {
                let text = format!("recording not started: {e}");
                c.set_recording(None, Some(text.clone()));
                self.note(text);
            }
        }
    }

    /// Finishes the recording being written (the page's `record/stop`): summary and footer.
    fn stop_recording(&mut self) {
        let Some(name) = self.controls.as_ref().map(|c| {
            c.recording_name()
                .unwrap_or_else(|| "the recording".to_owned())
        }) else {
            return;
        };
        let Some(w) = self.recorder.take() else {
            if let Some(c) = &self.controls {
                c.set_recording(None, None);
            }
            return;
        };
        // Finished beside the session: its summary and last sync take the disk's time.
        // The writer goes over once the thread runs, so that it stays ours if none can be
        // made.
        let (hand, take) = std::sync::mpsc::sync_channel::<Writer>(1);
        let thread = std::thread::Builder::new()
            .name("mcap-finish".to_owned())
            .spawn(move || match take.recv() {
                Ok(w) => w.finish(),
                Err(_) => Ok(()),
            });
        if let Ok(thread) = thread {
            let _ = hand.send(w);
            self.finishing.push((name.clone(), thread));
            if let Some(c) = &self.controls {
                c.set_recording(None, Some(format!("stopping: finishing {name}")));
            }
        } else {
            // No thread to be had: finished here, the session waiting for it.
            let result = w.finish();
            let _ = self.say_finished(&name, result);
        }
    }

    /// Says on the page (and, failed, on the display) how finishing `name` ended; its
    /// error, if any.
    fn say_finished(
        &mut self,
        name: &str,
        result: Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        let note = match &result {
            Ok(()) => format!("stopped: {name} finished"),
            Err(e) => {
                let text = format!("recording {name} could not be finished: {e}");
                self.note(text.clone());
                text
            }
        };
        if let Some(c) = &self.controls {
            c.set_recording(c.recording_name(), Some(note));
        }
        result
    }

    /// The path of source `source`.
    #[must_use]
    pub fn port(&self, source: usize) -> &str {
        &self.sources[source].status.port
    }

    /// What the display shows at `now_ns`.
    #[must_use]
    pub fn snapshot(&self, now_ns: u64) -> LiveSnapshot {
        LiveSnapshot {
            estimate: self.last_gyro_ns.map(|_| self.filter.estimate()),
            last_gyro_ns: self.last_gyro_ns,
            now_ns,
            counters: *self.filter.counters(),
            sources: self.sources.iter().map(|s| s.status.clone()).collect(),
            warnings: self.warnings.clone(),
            fix: self.last_fix,
            accel: self.last_accel,
            failed: None,
        }
    }

    /// Hands the open chunk to the recording's writer, to be written and made durable
    /// without waiting for the disk (call twice a second: a live recording loses at most
    /// that, and the time the disk takes).
    ///
    /// # Errors
    /// [`RecordError`] when the recording cannot be written.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        match &mut self.recorder {
            Some(w) => w.sync_soon(),
            None => Ok(()),
        }
    }

    /// Ends the session and closes the recording (summary, footer), after waiting for any
    /// the page stopped that are still being finished.
    ///
    /// # Errors
    /// [`RecordError`] when the recording cannot be finished.
    pub fn finish(mut self) -> Result<(), RecordError> {
        let t_ns = self
            .level_saving
            .as_ref()
            .map_or(0, |s| s.ended_ns)
            .max(self.last_gyro_ns.unwrap_or(0));
        let level = self.level_saved(t_ns, true);
        let stopped = self.finished_recordings(true);
        match self.recorder.take() {
            Some(w) => w.finish(),
            None => Ok(()),
        }
        .and(stopped)
        .and(level)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_topics_are_safe_names() {
        assert_eq!(raw_topic("/dev/ttyUSB0"), "/raw/ttyUSB0");
        assert_eq!(raw_topic("/tmp/a b/gps:1"), "/raw/gps_1");
    }
}
