//! Controls that change a live box, asked for by the tablet page (`serve`) and carried out
//! by the live session ([`super::live::Session::poll_controls`], called from the drive
//! loop): a `level` measurement on the ground, and starting and stopping a recording.
//!
//! The asking side ([`Controls`]) never waits on the fusion: it checks what can be checked
//! at once (a level already running, already recording, nowhere to record), hands the
//! [`Command`] over a bounded channel with `try_send` (full: [`Refusal::Busy`]) and
//! returns. The outcome shows up in [`ControlShared::view`], which the page's state carries.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, PoisonError};

/// Commands waiting for the drive loop, at most; more are refused ([`Refusal::Busy`]).
pub const QUEUE: usize = 4;
/// Seconds of averaging of a `level` control unless asked otherwise.
pub const DEFAULT_LEVEL_SECS: u32 = 30;
/// The shortest and longest `level` a control may ask for, s.
pub const LEVEL_SECS: std::ops::RangeInclusive<u32> = 5..=300;

/// What the page asked the box to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Average this many seconds of GPS attitude and gyro rates at rest, then take the
    /// antenna array's pitch and roll offsets from them.
    Level {
        /// Seconds, within [`LEVEL_SECS`].
        secs: u32,
    },
    /// Start a new recording in the record folder.
    RecordStart,
    /// Finish the recording being written.
    RecordStop,
}

/// Why a command was not taken.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// It contradicts what the box is doing, or cannot be done here (HTTP 409); the
    /// sentence says why.
    Conflict(String),
    /// The box has not taken the previous commands yet, or the session ended (HTTP 503).
    Busy(String),
}

/// Where a `level` control stands.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum LevelState {
    /// None asked for yet.
    #[default]
    Idle,
    /// Averaging since `started_ns` (host clock) for `secs`.
    Running {
        /// When it started, ns on the host's monotonic clock.
        started_ns: u64,
        /// How long it averages, s.
        secs: u32,
    },
    /// The last one ended: what it found, or why it failed.
    Done(String),
}

/// What the session's controls are doing, as the page shows it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ControlView {
    /// The file being written, by name; `None` when not recording.
    pub recording: Option<String>,
    /// What the last recording control did, in a sentence ("stopped: … finished").
    pub record_note: Option<String>,
    /// Where the level measurement stands, in a sentence.
    pub level: Option<String>,
    /// A level measurement is running (or asked for and about to start).
    pub level_running: bool,
}

#[derive(Debug, Default)]
struct Status {
    recording: Option<String>,
    record_note: Option<String>,
    level: LevelState,
}

/// What both sides see: the flags the asking side checks and the session's status.
#[derive(Debug)]
pub struct ControlShared {
    level_running: AtomicBool,
    recording: AtomicBool,
    can_record: bool,
    status: Mutex<Status>,
}

impl ControlShared {
    fn status(&self) -> std::sync::MutexGuard<'_, Status> {
        self.status.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// What the controls are doing at `now_ns` (the host's monotonic clock).
    #[must_use]
    pub fn view(&self, now_ns: u64) -> ControlView {
        let s = self.status();
        let asked = self.level_running.load(Ordering::Relaxed);
        let (level, running) = match &s.level {
            LevelState::Running { started_ns, secs } => {
                let done =
                    (now_ns.saturating_sub(*started_ns) / 1_000_000_000).min(u64::from(*secs));
                (Some(format!("levelling: {done} of {secs} s")), true)
            }
            _ if asked => (Some("levelling: starting".to_owned()), true),
            LevelState::Idle => (None, false),
            LevelState::Done(text) => (Some(text.clone()), false),
        };
        ControlView {
            recording: s.recording.clone(),
            record_note: s.record_note.clone(),
            level,
            level_running: running,
        }
    }
}

/// The asking side: the server's connection threads hold it.
#[derive(Clone, Debug)]
pub struct Controls {
    tx: SyncSender<Command>,
    shared: Arc<ControlShared>,
}

/// Where the session records and saves.
#[derive(Clone, Debug, Default)]
pub struct ControlSetup {
    /// The folder new recordings go to (`--record-dir`, or `--record FILE`'s folder);
    /// `None`: recording cannot be started.
    pub record_dir: Option<PathBuf>,
    /// The aircraft file a level measurement is saved to (`--aircraft FILE`).
    pub aircraft_file: Option<PathBuf>,
}

/// The doing side: the live session takes commands from it.
#[derive(Debug)]
pub struct Inbox {
    rx: Receiver<Command>,
    pub(super) shared: Arc<ControlShared>,
    pub(super) setup: ControlSetup,
}

/// The two ends of a session's controls; `recording` names the file the session already
/// writes (`--record FILE`), if any.
#[must_use]
pub fn link(setup: ControlSetup, recording: Option<String>) -> (Controls, Inbox) {
    let (tx, rx) = sync_channel(QUEUE);
    let shared = Arc::new(ControlShared {
        level_running: AtomicBool::new(false),
        recording: AtomicBool::new(recording.is_some()),
        can_record: setup.record_dir.is_some(),
        status: Mutex::new(Status {
            recording,
            ..Status::default()
        }),
    });
    (
        Controls {
            tx,
            shared: Arc::clone(&shared),
        },
        Inbox { rx, shared, setup },
    )
}

impl Controls {
    /// What the session's controls are doing (for the page's state).
    #[must_use]
    pub fn shared(&self) -> Arc<ControlShared> {
        Arc::clone(&self.shared)
    }

    /// Hands `command` to the session without waiting for it.
    ///
    /// # Errors
    /// [`Refusal::Conflict`] when a level is already running, the box already records (or
    /// does not, for a stop), or there is no folder to record into; [`Refusal::Busy`] when
    /// the queue is full or the session has ended.
    pub fn request(&self, command: Command) -> Result<(), Refusal> {
        let s = &self.shared;
        let (flag, was) = match command {
            Command::Level { secs } => {
                if !LEVEL_SECS.contains(&secs) {
                    return Err(Refusal::Conflict(format!(
                        "level: {secs} s is outside {} to {} s",
                        LEVEL_SECS.start(),
                        LEVEL_SECS.end()
                    )));
                }
                if s.level_running
                    .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
                    .is_err()
                {
                    return Err(Refusal::Conflict(
                        "a level measurement is already running".to_owned(),
                    ));
                }
                (&s.level_running, false)
            }
            Command::RecordStart => {
                if !s.can_record {
                    return Err(Refusal::Conflict(
                        "no folder to record into: start live with --record-dir DIR (or --record FILE)"
                            .to_owned(),
                    ));
                }
                if s.recording
                    .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
                    .is_err()
                {
                    return Err(Refusal::Conflict("already recording".to_owned()));
                }
                (&s.recording, false)
            }
            Command::RecordStop => {
                if s.recording
                    .compare_exchange(true, false, Ordering::AcqRel, Ordering::Acquire)
                    .is_err()
                {
                    return Err(Refusal::Conflict("not recording".to_owned()));
                }
                (&s.recording, true)
            }
        };
        match self.tx.try_send(command) {
            Ok(()) => Ok(()),
            Err(e) => {
                // Not handed over: undo what was claimed.
                flag.store(was, Ordering::Release);
                Err(Refusal::Busy(match e {
                    TrySendError::Full(_) => {
                        "the box has not taken the previous commands yet; try again in a second"
                            .to_owned()
                    }
                    TrySendError::Disconnected(_) => "the live session has ended".to_owned(),
                }))
            }
        }
    }
}

impl Inbox {
    /// The next command, if one is waiting.
    pub(super) fn next(&self) -> Option<Command> {
        self.rx.try_recv().ok()
    }

    pub(super) fn set_recording(&self, name: Option<String>, note: Option<String>) {
        self.shared
            .recording
            .store(name.is_some(), Ordering::Release);
        let mut s = self.shared.status();
        s.recording = name;
        if note.is_some() {
            s.record_note = note;
        }
    }

    pub(super) fn recording_name(&self) -> Option<String> {
        self.shared.status().recording.clone()
    }

    pub(super) fn set_level(&self, level: LevelState) {
        let running = matches!(level, LevelState::Running { .. });
        self.shared.status().level = level;
        self.shared.level_running.store(running, Ordering::Release);
    }
}

/// `glass-YYYYMMDD-HHMMSS` of a time in seconds since 1970, UTC.
#[must_use]
pub fn utc_stamp(unix_s: u64) -> String {
    let days = (unix_s / 86_400).cast_signed();
    let secs = unix_s % 86_400;
    // Howard Hinnant's days-to-civil (proleptic Gregorian).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// Reserves a new recording's path in `dir`: `glass-YYYYMMDD-HHMMSS.mcap` (UTC), with
/// `-2`, `-3`, … added when that name exists; the file is made empty so that nobody else
/// takes the name. An existing file is never overwritten.
///
/// # Errors
/// The I/O error, with the folder named, when no file can be made there.
pub fn new_recording_path(dir: &Path, unix_s: u64) -> std::io::Result<PathBuf> {
    claim_recording_path(&dir.join("glass-{time}.mcap"), unix_s, false)
}

/// Reserves the path of `--record`: `template` with `{time}` in its name replaced by
/// `YYYYMMDD-HHMMSS` (UTC) and `-2`, `-3`, … added when that name exists; without
/// `{time}`, the path itself, which must not exist unless `overwrite` (a recording is the
/// box's black box and is never replaced silently). The file is made (empty) so that
/// nobody else takes the name.
///
/// # Errors
/// A sentence naming the file when it exists (without `overwrite`), or the I/O error with
/// the folder named.
pub fn claim_recording_path(
    template: &Path,
    unix_s: u64,
    overwrite: bool,
) -> std::io::Result<PathBuf> {
    let name = template
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = template.parent().unwrap_or(Path::new(""));
    let named = |e: std::io::Error| {
        let shown = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        std::io::Error::new(e.kind(), format!("{}: {e}", shown.display()))
    };
    if !name.contains("{time}") {
        let mut o = std::fs::OpenOptions::new();
        o.write(true);
        if overwrite {
            o.create(true).truncate(true);
        } else {
            o.create_new(true);
        }
        return match o.open(template) {
            Ok(_) => Ok(template.to_owned()),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Err(std::io::Error::new(
                e.kind(),
                format!(
                    "{} exists: a recording is never replaced; give --overwrite, or a name with {{time}} (e.g. 'flight-{{time}}.mcap') for a new file each time",
                    template.display()
                ),
            )),
            Err(e) => Err(named(e)),
        };
    }
    let stamped = name.replace("{time}", &utc_stamp(unix_s));
    let (stem, ext) = match stamped.rsplit_once('.') {
        Some((s, e)) if !s.is_empty() => (s.to_owned(), format!(".{e}")),
        _ => (stamped.clone(), String::new()),
    };
    let mut last = None;
    for k in 1..=100 {
        let file = if k == 1 {
            format!("{stem}{ext}")
        } else {
            format!("{stem}-{k}{ext}")
        };
        let path = dir.join(file);
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(_) => return Ok(path),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(named(e)),
        }
    }
    Err(std::io::Error::new(
        last.map_or(std::io::ErrorKind::AlreadyExists, |e| e.kind()),
        format!("{}: 100 recordings named {stem}… exist", dir.display()),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps_are_the_calendar() {
        assert_eq!(utc_stamp(0), "19700101-000000");
        assert_eq!(utc_stamp(1_700_000_000), "20231114-221320");
        // A leap day and the last second of a year.
        assert_eq!(utc_stamp(951_782_400), "20000229-000000");
        assert_eq!(utc_stamp(1_735_689_599), "20241231-235959");
    }

    #[test]
    fn recording_names_never_overwrite() {
        let dir = tempfile::tempdir().unwrap();
        let a = new_recording_path(dir.path(), 1_700_000_000).unwrap();
        std::fs::write(&a, b"keep").unwrap();
        let b = new_recording_path(dir.path(), 1_700_000_000).unwrap();
        assert_eq!(a.file_name().unwrap(), "glass-20231114-221320.mcap");
        assert_eq!(b.file_name().unwrap(), "glass-20231114-221320-2.mcap");
        assert_eq!(std::fs::read(&a).unwrap(), b"keep");
        let e = new_recording_path(&dir.path().join("missing"), 0).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
    }

    #[test]
    fn requests_are_checked_before_they_are_queued() {
        let (c, inbox) = link(ControlSetup::default(), None);
        // No folder: no recording.
        assert!(
            matches!(c.request(Command::RecordStart), Err(Refusal::Conflict(t)) if t.contains("--record-dir"))
        );
        assert!(
            matches!(c.request(Command::RecordStop), Err(Refusal::Conflict(t)) if t.contains("not recording"))
        );
        assert!(matches!(
            c.request(Command::Level { secs: 4 }),
            Err(Refusal::Conflict(_))
        ));
        c.request(Command::Level { secs: 5 }).unwrap();
        assert!(c.shared().view(0).level_running);
        assert!(
            matches!(c.request(Command::Level { secs: 5 }), Err(Refusal::Conflict(t)) if t.contains("already"))
        );
        assert_eq!(inbox.next(), Some(Command::Level { secs: 5 }));
        assert_eq!(inbox.next(), None);
        // A full queue is refused and claims nothing.
        let (c, inbox) = link(
            ControlSetup {
                record_dir: Some(PathBuf::from(".")),
                aircraft_file: None,
            },
            Some("a.mcap".to_owned()),
        );
        for _ in 0..QUEUE {
            c.request(Command::RecordStop).unwrap();
            inbox.set_recording(Some("b.mcap".to_owned()), None);
        }
        assert!(matches!(
            c.request(Command::RecordStop),
            Err(Refusal::Busy(_))
        ));
        assert_eq!(c.shared().view(0).recording.as_deref(), Some("b.mcap"));
        assert!(c.shared.recording.load(Ordering::Relaxed));
        drop(inbox);
        assert!(
            matches!(c.request(Command::RecordStop), Err(Refusal::Busy(t)) if t.contains("ended"))
        );
    }
}
