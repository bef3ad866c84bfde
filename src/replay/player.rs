//! Real-time playback of a recording on a thread of its own: the fusion core runs there and
//! publishes its latest state; the display reads it whenever it draws and never waits.
//!
//! Controls ([`Control`]) go in over a channel: play, pause, speed 1–16×, seek, and switching
//! the GPS off (its messages are dropped, so the filter coasts, as in a real outage).

use super::{Replay, ReplayError};
use glass_core::{Config, Counters, Estimate};
use glass_format::{Message, Reader, Record};
use glass_sim::GyroProfile;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A control sent to the player.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Control {
    /// Run.
    Play,
    /// Hold the playhead.
    Pause,
    /// Playback speed, × real time (clamped to 1–16).
    Speed(f64),
    /// Move the playhead to this many seconds from the start.
    Seek(f64),
    /// Drop (true) or pass (false) the GPS attitude messages.
    GpsOff(bool),
}

/// What the player publishes, read by the display each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The filter's estimate (`None` before the first gyro sample).
    pub estimate: Option<Estimate>,
    /// Playhead, ns of recording time.
    pub playhead_ns: u64,
    /// First and last log time of the recording, ns.
    pub span_ns: (u64, u64),
    /// Running?
    pub playing: bool,
    /// × real time.
    pub speed: f64,
    /// GPS switched off by the user?
    pub gps_off: bool,
    /// Slip/skid from the latest accelerometer sample (lateral specific force over g,
    /// positive: ball to the right), when the recording has one.
    pub slip: Option<f32>,
    /// The filter's counters.
    pub counters: Counters,
    /// Warnings about the file, and a reading error if one stopped playback.
    pub warnings: Vec<String>,
}

impl Snapshot {
    /// Seconds from the start to the playhead.
    #[must_use]
    pub fn position_secs(&self) -> f64 {
        self.playhead_ns.saturating_sub(self.span_ns.0) as f64 * 1e-9
    }

    /// Length of the recording, s.
    #[must_use]
    pub fn length_secs(&self) -> f64 {
        self.span_ns.1.saturating_sub(self.span_ns.0) as f64 * 1e-9
    }

    /// Age of the newest gyro sample at the playhead, s (infinite before the first).
    #[must_use]
    pub fn gyro_age_secs(&self) -> f64 {
        self.estimate
            .as_ref()
            .and_then(|e| e.time_ns)
            .map_or(f64::INFINITY, |t| {
                self.playhead_ns.saturating_sub(t) as f64 * 1e-9
            })
    }
}

/// Reads a [`Player`]'s latest published state (see [`Player::reader`]).
#[derive(Clone)]
pub struct SnapshotReader(Arc<Mutex<Snapshot>>);

impl SnapshotReader {
    /// The latest published state (a copy).
    #[must_use]
    pub fn get(&self) -> Snapshot {
        self.0
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }
}

/// A recording playing on its own thread.
pub struct Player {
    shared: Arc<Mutex<Snapshot>>,
    controls: Sender<Control>,
    thread: Option<JoinHandle<()>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
}

const G: f64 = 9.806_65;

struct Engine {
    replay: Replay,
    reader: Option<Reader<BufReader<File>>>,
    next: Option<Record>,
    filter: Option<glass_core::Ahrs>,
    snap: Snapshot,
}

impl Engine {
    fn seek(&mut self, t_ns: u64) -> Result<(), ReplayError> {
        let r = self.replay.resume_at(t_ns)?;
        self.filter = r.filter;
        self.reader = r.reader;
        self.next = r.next;
        self.snap.playhead_ns = t_ns;
        Ok(())
    }

    /// Feeds every record up to the playhead.
    fn advance(&mut self) -> Result<(), ReplayError> {
        loop {
            if self.next.is_none() {
                self.next = match self.reader.as_mut().and_then(Iterator::next) {
                    Some(item) => Some(item?),
                    None => return Ok(()),
                };
            }
            let Some(rec) = self
                .next
                .take_if(|r| r.log_time_ns() <= self.snap.playhead_ns)
            else {
                return Ok(());
            };
            match rec.decode() {
                Ok(Some(Message::GpsAttitude(_))) if self.snap.gps_off => {}
                Ok(Some(Message::Accel(a))) => self.snap.slip = Some((-a.y_mps2 / G) as f32),
                _ => self.replay.feed_record(&mut self.filter, &rec)?,
            }
        }
    }

    fn publish(&mut self, shared: &Mutex<Snapshot>) {
        self.snap.estimate = self.filter.as_ref().map(glass_core::Ahrs::estimate);
        self.snap.counters = self
            .filter
            .as_ref()
            .map(|f| *f.counters())
            .unwrap_or_default();
        if let Some(reader) = self.reader.as_mut() {
            self.snap.warnings.extend(reader.take_warnings());
        }
        *shared.lock().unwrap_or_else(PoisonError::into_inner) = self.snap.clone();
    }
}

impl Player {
    /// Opens `path` (one fusion pass for the checkpoints) and starts playing it from the
    /// start on a new thread; `on_update` is called after each published state (the window
    /// asks for a repaint there).
    ///
    /// # Errors
    /// [`ReplayError`] when the recording cannot be opened.
    pub fn start(
        path: &Path,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
        on_update: impl Fn() + Send + 'static,
    ) -> Result<Self, ReplayError> {
        let replay = Replay::open(path, config_for)?;
        let span_ns = replay.span_ns().unwrap_or((0, 0));
        let snap = Snapshot {
            estimate: None,
            playhead_ns: span_ns.0,
            span_ns,
            playing: true,
            speed: 1.0,
            gps_off: false,
            slip: None,
            counters: Counters::default(),
            warnings: replay.warnings().to_vec(),
        };
        let shared = Arc::new(Mutex::new(snap.clone()));
        let (controls, rx) = channel();
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let mut engine = Engine {
            replay,
            reader: None,
            next: None,
            filter: None,
            snap,
        };
        engine.seek(span_ns.0)?;
        let (shared2, stop2) = (Arc::clone(&shared), Arc::clone(&stop));
        let thread = std::thread::Builder::new()
            .name("glass-ahrs replay".to_owned())
            .spawn(move || run(engine, &rx, &shared2, &stop2, &on_update))
            .map_err(|source| {
                ReplayError::Record(glass_format::RecordError::Io {
                    path: path.to_owned(),
                    source,
                })
            })?;
        Ok(Self {
            shared,
            controls,
            thread: Some(thread),
            stop,
        })
    }

    /// A handle that reads the latest published state, for another thread (the page's
    /// server) while the window holds the player.
    #[must_use]
    pub fn reader(&self) -> SnapshotReader {
        SnapshotReader(Arc::clone(&self.shared))
    }

    /// The latest published state (a copy; never blocks on the fusion).
    #[must_use]
    pub fn snapshot(&self) -> Snapshot {
        SnapshotReader(Arc::clone(&self.shared)).get()
    }

    /// Sends a control.
    pub fn control(&self, c: Control) {
        // Only fails once the thread has stopped, and then nothing is playing anyway.
        let _ = self.controls.send(c);
    }
}

impl Drop for Player {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(
    mut engine: Engine,
    controls: &Receiver<Control>,
    shared: &Mutex<Snapshot>,
    stop: &std::sync::atomic::AtomicBool,
    on_update: &dyn Fn(),
) {
    let mut last = Instant::now();
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        loop {
            match controls.try_recv() {
                Ok(Control::Play) => engine.snap.playing = true,
                Ok(Control::Pause) => engine.snap.playing = false,
                Ok(Control::Speed(s)) => engine.snap.speed = s.clamp(1.0, 16.0),
                Ok(Control::GpsOff(off)) => engine.snap.gps_off = off,
                Ok(Control::Seek(secs)) => {
                    let (start, end) = engine.snap.span_ns;
                    let t = start.saturating_add((secs.max(0.0) * 1e9) as u64).min(end);
                    if let Err(e) = engine.seek(t) {
                        engine.snap.warnings.push(e.to_string());
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        let now = Instant::now();
        if engine.snap.playing {
            let step = now.duration_since(last).as_secs_f64() * engine.snap.speed;
            let end = engine.snap.span_ns.1;
            engine.snap.playhead_ns = engine
                .snap
                .playhead_ns
                .saturating_add((step * 1e9) as u64)
                .min(end);
            if engine.snap.playhead_ns >= end {
                engine.snap.playing = false;
            }
        }
        last = now;
        if let Err(e) = engine.advance() {
            engine.snap.warnings.push(e.to_string());
            engine.snap.playing = false;
        }
        engine.publish(shared);
        on_update();
        std::thread::sleep(Duration::from_millis(5));
    }
}
