//! Replaying a recording through the fusion core, with random access for the display, from
//! a file (the desktop) or from bytes in memory (the browser, which has no files to reopen).
//!
//! [`Replay::open`] (or [`Replay::from_bytes`]) fuses the whole recording once, keeping a copy of the filter at each
//! chunk boundary (a checkpoint, at least 10 s of log time apart); [`Replay::state_at`] then
//! restores the checkpoint before the time asked for, reads on from that chunk and fuses up
//! to the time: a seek costs at most one chunk's worth of fusion, never a rescan from the
//! start. [`crate::convert::feed`] is the one place a decoded message meets the filter.
//!
//! [`Playback`] plays a replay in real time (play, pause, speed, seek, GPS off) for a
//! display that asks for its state each frame; it keeps no clock of its own.

use crate::convert::{feed, in_aircraft_axes, recorded_profile};
use crate::{Channels, Message, Reader, Record, RecordError};
use glass_core::{Ahrs, Config, Estimate, GainError, GyroProfile};
use std::fs::File;
use std::io::{BufReader, Cursor, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod playback;

pub use playback::{Control, Playback, Snapshot};

/// A turn applied to every decoded message before the filter and the display see it: a
/// recording of the units' own axes turned into the aircraft's by its aircraft file
/// (`replay --aircraft`), as `live` turns what the serial sensors send.
pub type Turn = Arc<dyn Fn(&Message) -> Message + Send + Sync>;

/// Where a replay reads its recording: reopened at a chunk for each seek.
pub trait Source {
    /// What the reader reads.
    type Bytes: Read;

    /// The recording's name in errors and warnings.
    fn path(&self) -> &Path;

    /// A reader from the start.
    ///
    /// # Errors
    /// [`RecordError::Io`] when the recording cannot be opened.
    fn open(&self) -> Result<Reader<Self::Bytes>, RecordError>;

    /// A reader at byte `offset` (the start of a chunk) with the channels seen before it.
    ///
    /// # Errors
    /// [`RecordError::Io`] when the recording cannot be opened or the offset reached.
    fn resume(&self, offset: u64, known: &Channels) -> Result<Reader<Self::Bytes>, RecordError>;
}

/// A recording in a file.
#[derive(Clone, Debug)]
pub struct FileSource(pub PathBuf);

impl Source for FileSource {
    type Bytes = BufReader<File>;

    fn path(&self) -> &Path {
        &self.0
    }

    fn open(&self) -> Result<Reader<Self::Bytes>, RecordError> {
        Reader::open(&self.0)
    }

    fn resume(&self, offset: u64, known: &Channels) -> Result<Reader<Self::Bytes>, RecordError> {
        Reader::resume(&self.0, offset, known)
    }
}

/// A recording held in memory (a file the browser was given), with its name.
#[derive(Clone, Debug)]
pub struct BytesSource {
    /// The name shown in warnings (the file's name).
    pub name: PathBuf,
    /// The whole recording.
    pub bytes: Arc<[u8]>,
}

impl Source for BytesSource {
    type Bytes = Cursor<Arc<[u8]>>;

    fn path(&self) -> &Path {
        &self.name
    }

    fn open(&self) -> Result<Reader<Self::Bytes>, RecordError> {
        Ok(Reader::new(
            &self.name,
            Cursor::new(Arc::clone(&self.bytes)),
        ))
    }

    fn resume(&self, offset: u64, known: &Channels) -> Result<Reader<Self::Bytes>, RecordError> {
        let mut cursor = Cursor::new(Arc::clone(&self.bytes));
        if offset > self.bytes.len() as u64 {
            return Err(RecordError::Io {
                path: self.name.clone(),
                source: std::io::Error::new(
                    std::io::ErrorKind::UnexpectedEof,
                    format!("offset {offset} is past the end"),
                ),
            });
        }
        cursor.set_position(offset);
        Ok(Reader::resumed(&self.name, cursor, offset, known))
    }
}

/// Where [`Replay::resume_at`] leaves a replay.
pub struct Resumed<R: Read = BufReader<File>> {
    /// The filter at the time asked for (`None` before the first gyro sample).
    pub filter: Option<Ahrs>,
    /// The reader, positioned after [`Resumed::next`] (`None` for an empty recording).
    pub reader: Option<Reader<R>>,
    /// The first record after the time asked for.
    pub next: Option<Record>,
    /// The last accelerometer sample at or before that time (slip and load factor), with
    /// its log time.
    pub accel: Option<(u64, glass_core::AccelReading)>,
    /// The last `/gps/fix` at or before that time, with its log time.
    pub fix: Option<(u64, glass_core::GpsFix)>,
}

/// Why a replay cannot be set up or continued.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Reading the recording failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The noise model admits no gain.
    #[error("{path}: the gyro error model admits no gain: {source}")]
    Gain {
        /// The recording.
        path: PathBuf,
        /// Why.
        source: GainError,
    },
    /// A turn into the aircraft's axes was asked for a recording already in them.
    #[error(
        "{0}: this recording is in the aircraft's axes already (the box recorded it through its aircraft file); an aircraft file would turn it twice: give it without --aircraft"
    )]
    AlreadyInAircraftAxes(PathBuf),
}

#[derive(Clone, Debug)]
struct Checkpoint {
    /// Byte offset of the record (chunk) to resume reading at.
    offset: u64,
    /// Log time of its first message, ns.
    first_ns: u64,
    /// The filter before that message (`None` before the first gyro sample).
    filter: Option<Ahrs>,
    /// The last accelerometer sample before it, with its log time.
    accel: Option<(u64, glass_core::AccelReading)>,
    /// The last `/gps/fix` before it.
    fix: Option<(u64, glass_core::GpsFix)>,
}

/// `rec`'s message, turned by `turn` when given.
fn decode_turned(turn: Option<&Turn>, rec: &Record) -> Option<Message> {
    let msg = rec.decode().ok()??;
    Some(match turn {
        Some(turn) => turn(&msg),
        None => msg,
    })
}

/// Keeps the first checkpoint and every other one after it.
fn thin(checkpoints: &mut Vec<Checkpoint>) {
    let mut k = 0;
    checkpoints.retain(|_| {
        k += 1;
        k % 2 == 1
    });
}

/// The `/gps/fix` a message at `t_ns` is, with its time.
#[must_use]
pub fn fix_of(t_ns: u64, msg: &Message) -> Option<(u64, glass_core::GpsFix)> {
    match msg {
        Message::GpsFix(f) => Some((t_ns, *f)),
        _ => None,
    }
}

/// What an accelerometer sample at `t_ns` gives the display and GDL90 (slip and load
/// factor), with its time.
#[must_use]
pub fn accel_of(t_ns: u64, msg: &Message) -> Option<(u64, glass_core::AccelReading)> {
    match msg {
        Message::Accel(a) => {
            glass_core::AccelReading::of_specific_force([a.x_mps2, a.y_mps2, a.z_mps2])
                .map(|r| (t_ns, r))
        }
        _ => None,
    }
}

/// Minimum log time between checkpoints, ns, to start with.
const CHECKPOINT_EVERY_NS: u64 = 10_000_000_000;

/// The most checkpoints kept: when a long recording reaches it, every other one is dropped
/// and the spacing doubles, so a replay's memory does not grow with the recording's length
/// (a 25-hour flight keeps 44, about half an hour apart; a seek then fuses at most that
/// much: 269 ms at worst, docs/recordings.md).
const MAX_CHECKPOINTS: usize = 64;

/// A recording opened for random access to its fused state.
pub struct Replay<S: Source = FileSource> {
    source: S,
    config: Config,
    channels: Channels,
    checkpoints: Vec<Checkpoint>,
    start_ns: Option<u64>,
    end_ns: Option<u64>,
    warnings: Vec<String>,
    turn: Option<Turn>,
}

impl Replay {
    /// Fuses the file `path` once (see [`Replay::with_source`]).
    ///
    /// # Errors
    /// [`ReplayError`] when the file cannot be read or the noise model admits no gain.
    pub fn open(
        path: &Path,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
    ) -> Result<Self, ReplayError> {
        Self::with_source(FileSource(path.to_owned()), config_for)
    }

    /// Fuses the file `path` once, every message turned by `turn` first (see
    /// [`Replay::with_source_turned`]).
    ///
    /// # Errors
    /// As [`Replay::with_source_turned`]'s.
    pub fn open_turned(
        path: &Path,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
        turn: Option<Turn>,
    ) -> Result<Self, ReplayError> {
        Self::with_source_turned(FileSource(path.to_owned()), config_for, turn)
    }
}

impl Replay<BytesSource> {
    /// Fuses a recording held in memory once (see [`Replay::with_source`]); `name` names it
    /// in warnings.
    ///
    /// # Errors
    /// [`ReplayError`] when the bytes are not a readable recording or the noise model
    /// admits no gain.
    pub fn from_bytes(
        name: &Path,
        bytes: Arc<[u8]>,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
    ) -> Result<Self, ReplayError> {
        Self::with_source(
            BytesSource {
                name: name.to_owned(),
                bytes,
            },
            config_for,
        )
    }
}

impl<S: Source> Replay<S> {
    /// Fuses `source` once with the configuration `config_for` gives for the gyro profile the
    /// recording names, keeping checkpoints. Costs one fusion pass (about 0.2 s for a
    /// 2.5-hour flight); the reader's warnings are kept for [`Replay::warnings`].
    ///
    /// # Errors
    /// [`ReplayError`] when the file cannot be read or the noise model admits no gain.
    pub fn with_source(
        source: S,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
    ) -> Result<Self, ReplayError> {
        Self::with_source_turned(source, config_for, None)
    }

    /// [`Replay::with_source`], every decoded message turned by `turn` (when given) before
    /// the filter, the seeks and the playback see it.
    ///
    /// # Errors
    /// As [`Replay::with_source`]'s, and [`ReplayError::AlreadyInAircraftAxes`] for a turn
    /// asked of a recording whose `/imu/gyro` says it is in the aircraft's axes already.
    pub fn with_source_turned(
        source: S,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
        turn: Option<Turn>,
    ) -> Result<Self, ReplayError> {
        let mut reader = source.open()?;
        let mut filter: Option<Ahrs> = None;
        let mut config = config_for(None);
        let mut checkpoints = Vec::new();
        let mut current_offset = None;
        let mut start_ns = None;
        let mut end_ns = None;
        let mut accel = None;
        let mut fix = None;
        let mut every_ns = CHECKPOINT_EVERY_NS;
        for item in reader.by_ref() {
            let rec = item?;
            let t = rec.log_time_ns();
            if current_offset != Some(rec.offset) {
                current_offset = Some(rec.offset);
                let due = checkpoints
                    .last()
                    .is_none_or(|c: &Checkpoint| t >= c.first_ns.saturating_add(every_ns));
                if due && checkpoints.len() == MAX_CHECKPOINTS {
                    thin(&mut checkpoints);
                    every_ns = every_ns.saturating_mul(2);
                }
                if due {
                    checkpoints.push(Checkpoint {
                        offset: rec.offset,
                        first_ns: t,
                        filter: filter.clone(),
                        accel,
                        fix,
                    });
                }
            }
            start_ns = Some(start_ns.map_or(t, |s: u64| s.min(t)));
            end_ns = Some(end_ns.map_or(t, |e: u64| e.max(t)));
            let Some(msg) = decode_turned(turn.as_ref(), &rec) else {
                continue;
            };
            accel = accel_of(t, &msg).or(accel);
            fix = fix_of(t, &msg).or(fix);
            if filter.is_none() && matches!(msg, Message::Gyro(_)) {
                if turn.is_some() && in_aircraft_axes(&rec) {
                    return Err(ReplayError::AlreadyInAircraftAxes(source.path().to_owned()));
                }
                config = config_for(recorded_profile(&rec));
                filter = Some(Ahrs::new(config).map_err(|e| ReplayError::Gain {
                    path: source.path().to_owned(),
                    source: e,
                })?);
            }
            if let Some(f) = &mut filter {
                feed(f, t, &msg);
            }
        }
        Ok(Self {
            source,
            config,
            channels: reader.channels(),
            checkpoints,
            start_ns,
            end_ns,
            warnings: reader.take_warnings(),
            turn,
        })
    }

    /// A record's message as the filter and the display take it: decoded (`None` when it
    /// is not a known topic or does not decode) and turned, when the replay turns.
    #[must_use]
    pub fn message(&self, rec: &Record) -> Option<Message> {
        decode_turned(self.turn.as_ref(), rec)
    }

    /// Log time of the first and last message, ns.
    #[must_use]
    pub fn span_ns(&self) -> Option<(u64, u64)> {
        self.start_ns.zip(self.end_ns)
    }

    /// What the reader said about the file while opening it.
    #[must_use]
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The filter configuration in use.
    #[must_use]
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Number of checkpoints kept.
    #[must_use]
    pub fn checkpoints(&self) -> usize {
        self.checkpoints.len()
    }

    /// The filter as it stood after the last message at or before `t_ns` (`None` before the
    /// first gyro sample): the same state a straight pass reaches, bit for bit.
    ///
    /// # Errors
    /// [`ReplayError`] when the file can no longer be read.
    pub fn filter_at(&self, t_ns: u64) -> Result<Option<Ahrs>, ReplayError> {
        Ok(self.resume_at(t_ns)?.filter)
    }

    /// Everything needed to play on from `t_ns`: the filter there, the reader positioned
    /// after it, and the first record beyond `t_ns` (already read).
    ///
    /// # Errors
    /// [`ReplayError`] when the file can no longer be read.
    pub fn resume_at(&self, t_ns: u64) -> Result<Resumed<S::Bytes>, ReplayError> {
        let i = self
            .checkpoints
            .partition_point(|c| c.first_ns <= t_ns)
            .saturating_sub(1);
        let Some(cp) = self.checkpoints.get(i) else {
            return Ok(Resumed {
                filter: None,
                reader: None,
                next: None,
                accel: None,
                fix: None,
            });
        };
        let mut filter = cp.filter.clone();
        let mut accel = cp.accel;
        let mut fix = cp.fix;
        let mut reader = self.source.resume(cp.offset, &self.channels)?;
        let mut next = None;
        for item in reader.by_ref() {
            let rec = item?;
            let t = rec.log_time_ns();
            if t > t_ns {
                next = Some(rec);
                break;
            }
            if let Some(msg) = self.message(&rec) {
                accel = accel_of(t, &msg).or(accel);
                fix = fix_of(t, &msg).or(fix);
                self.feed_message(&mut filter, t, &msg)?;
            }
        }
        Ok(Resumed {
            filter,
            reader: Some(reader),
            next,
            accel,
            fix,
        })
    }

    /// Feeds one record to the filter, creating it at the first gyro sample.
    ///
    /// # Errors
    /// [`ReplayError::Gain`] when the noise model admits no gain.
    pub fn feed_message(
        &self,
        filter: &mut Option<Ahrs>,
        t_ns: u64,
        msg: &Message,
    ) -> Result<(), ReplayError> {
        if filter.is_none() && matches!(msg, Message::Gyro(_)) {
            *filter = Some(Ahrs::new(self.config).map_err(|source| ReplayError::Gain {
                path: self.source.path().to_owned(),
                source,
            })?);
        }
        if let Some(f) = filter {
            feed(f, t_ns, msg);
        }
        Ok(())
    }

    /// The estimate at `t_ns` (see [`Replay::filter_at`]).
    ///
    /// # Errors
    /// [`ReplayError`] when the file can no longer be read.
    pub fn state_at(&self, t_ns: u64) -> Result<Option<Estimate>, ReplayError> {
        Ok(self.filter_at(t_ns)?.map(|f| f.estimate()))
    }
}
