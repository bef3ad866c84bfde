//! Real-time playback of a recording on a thread of its own: the fusion core runs there and
//! publishes its latest state; the display reads it whenever it draws and never waits.
//!
//! Controls ([`Control`]) go in over a channel: play, pause, speed 1–16×, seek, and switching
//! the GPS off (its messages are dropped, so the filter coasts, as in a real outage).

use super::{Control, Replay, ReplayError, Snapshot};
use glass_core::Config;
use glass_format::replay::{FileSource, Playback};
use glass_sim::GyroProfile;
use std::path::Path;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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
    /// Set by the thread once it runs, or once it has failed: the state published is then
    /// the thread's to change, not only the one published before it started.
    running: Arc<std::sync::atomic::AtomicBool>,
}

impl Player {
    /// Opens `path` (one fusion pass for the checkpoints) and starts playing it on a new
    /// thread, after carrying out `initial` (pause, speed, a seek to `--start`): the first
    /// state published is already theirs, so nothing reading it (the page, GDL90) ever
    /// sees the start of the file first. `on_update` is called after each published state
    /// (the window asks for a repaint there). With `turn`, every message is turned first
    /// (`replay --aircraft`: a recording of the units' own axes turned into the aircraft's,
    /// see [`Replay::open_turned`]).
    ///
    /// # Errors
    /// [`ReplayError`] when the recording cannot be opened, and
    /// [`ReplayError::AlreadyInAircraftAxes`] for a turn of the box's own recording.
    pub fn start(
        path: &Path,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
        turn: Option<glass_format::replay::Turn>,
        initial: &[Control],
        on_update: impl Fn() + Send + 'static,
    ) -> Result<Self, ReplayError> {
        let mut playback = Playback::new(Replay::open_turned(path, config_for, turn)?)?;
        for c in initial {
            playback.control(*c);
        }
        let shared = Arc::new(Mutex::new(playback.snapshot().clone()));
        let (controls, rx) = channel();
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let running = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (shared2, stop2, running2) =
            (Arc::clone(&shared), Arc::clone(&stop), Arc::clone(&running));
        let thread = std::thread::Builder::new()
            .name("glass-ahrs replay".to_owned())
            .spawn(move || {
                let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run(playback, &rx, &shared2, (&stop2, &running2), &on_update);
                }));
                if let Err(p) = ran {
                    // Never a frozen horizon: the display shows ATT FAIL and why.
                    let mut snap = shared2.lock().unwrap_or_else(PoisonError::into_inner);
                    snap.failed = Some(format!(
                        "the replay thread failed: {}",
                        glass_format::panic_message(&*p)
                    ));
                    snap.playing = false;
                    drop(snap);
                    running2.store(true, std::sync::atomic::Ordering::Release);
                    on_update();
                }
            })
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
            running,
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

    /// Whether its thread has started (or failed): a window's `--screenshot` waits for it,
    /// so that a thread that fails at once is shown failed, however busy the host.
    #[must_use]
    pub fn running(&self) -> bool {
        self.running.load(std::sync::atomic::Ordering::Acquire)
    }

    /// Why the player stopped working (its thread panicked), if it did.
    #[must_use]
    pub fn failed(&self) -> Option<String> {
        self.snapshot().failed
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
    mut playback: Playback<FileSource>,
    controls: &Receiver<Control>,
    shared: &Mutex<Snapshot>,
    (stop, running): (
        &std::sync::atomic::AtomicBool,
        &std::sync::atomic::AtomicBool,
    ),
    on_update: &dyn Fn(),
) {
    assert!(!glass_format::fail_point("player"), "fail point `player`");
    running.store(true, std::sync::atomic::Ordering::Release);
    let mut last = Instant::now();
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        loop {
            match controls.try_recv() {
                Ok(c) => playback.control(c),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        let now = Instant::now();
        playback.advance(now.duration_since(last).as_secs_f64());
        last = now;
        shared
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone_from(playback.snapshot());
        on_update();
        std::thread::sleep(Duration::from_millis(5));
    }
}
