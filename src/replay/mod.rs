//! Replaying a recording through the fusion core, with random access for the display.
//!
//! [`Replay::open`] fuses the whole recording once, keeping a copy of the filter at each
//! chunk boundary (a checkpoint, at least 10 s of log time apart); [`Replay::state_at`] then
//! restores the checkpoint before the time asked for, reads on from that chunk and fuses up
//! to the time: a seek costs at most one chunk's worth of fusion, never a rescan from the
//! start. [`glass_format::convert::feed`] is the one place a decoded message meets the
//! filter.

use glass_core::{Ahrs, Config, Estimate, GainError, GyroProfile};
use glass_format::convert::{feed, recorded_profile};
use glass_format::{Channels, Message, Reader, Record, RecordError};
use std::fs::File;
use std::io::BufReader;

pub mod player;

/// Where [`Replay::resume_at`] leaves a replay.
pub struct Resumed {
    /// The filter at the time asked for (`None` before the first gyro sample).
    pub filter: Option<Ahrs>,
    /// The reader, positioned after [`Resumed::next`] (`None` for an empty recording).
    pub reader: Option<Reader<BufReader<File>>>,
    /// The first record after the time asked for.
    pub next: Option<Record>,
}
use std::path::{Path, PathBuf};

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
}

#[derive(Clone, Debug)]
struct Checkpoint {
    /// Byte offset of the record (chunk) to resume reading at.
    offset: u64,
    /// Log time of its first message, ns.
    first_ns: u64,
    /// The filter before that message (`None` before the first gyro sample).
    filter: Option<Ahrs>,
}

/// Minimum log time between checkpoints, ns.
const CHECKPOINT_EVERY_NS: u64 = 10_000_000_000;

/// A recording opened for random access to its fused state.
pub struct Replay {
    path: PathBuf,
    config: Config,
    channels: Channels,
    checkpoints: Vec<Checkpoint>,
    start_ns: Option<u64>,
    end_ns: Option<u64>,
    warnings: Vec<String>,
}

impl Replay {
    /// Fuses `path` once with the configuration `config_for` gives for the gyro profile the
    /// recording names, keeping checkpoints. Costs one fusion pass (about 0.2 s for a
    /// 2.5-hour flight); the reader's warnings are kept for [`Replay::warnings`].
    ///
    /// # Errors
    /// [`ReplayError`] when the file cannot be read or the noise model admits no gain.
    pub fn open(
        path: &Path,
        config_for: impl Fn(Option<GyroProfile>) -> Config,
    ) -> Result<Self, ReplayError> {
        let mut reader = Reader::open(path)?;
        let mut filter: Option<Ahrs> = None;
        let mut config = config_for(None);
        let mut checkpoints = Vec::new();
        let mut current_offset = None;
        let mut start_ns = None;
        let mut end_ns = None;
        for item in reader.by_ref() {
            let rec = item?;
            let t = rec.log_time_ns();
            if current_offset != Some(rec.offset) {
                current_offset = Some(rec.offset);
                let due = checkpoints
                    .last()
                    .is_none_or(|c: &Checkpoint| t >= c.first_ns + CHECKPOINT_EVERY_NS);
                if due {
                    checkpoints.push(Checkpoint {
                        offset: rec.offset,
                        first_ns: t,
                        filter: filter.clone(),
                    });
                }
            }
            start_ns = Some(start_ns.map_or(t, |s: u64| s.min(t)));
            end_ns = Some(end_ns.map_or(t, |e: u64| e.max(t)));
            let Ok(Some(msg)) = rec.decode() else {
                continue;
            };
            if filter.is_none() && matches!(msg, Message::Gyro(_)) {
                config = config_for(recorded_profile(&rec));
                filter = Some(Ahrs::new(config).map_err(|source| ReplayError::Gain {
                    path: path.to_owned(),
                    source,
                })?);
            }
            if let Some(f) = &mut filter {
                feed(f, t, &msg);
            }
        }
        Ok(Self {
            path: path.to_owned(),
            config,
            channels: reader.channels(),
            checkpoints,
            start_ns,
            end_ns,
            warnings: reader.take_warnings(),
        })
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
    pub fn resume_at(&self, t_ns: u64) -> Result<Resumed, ReplayError> {
        let i = self
            .checkpoints
            .partition_point(|c| c.first_ns <= t_ns)
            .saturating_sub(1);
        let Some(cp) = self.checkpoints.get(i) else {
            return Ok(Resumed {
                filter: None,
                reader: None,
                next: None,
            });
        };
        let mut filter = cp.filter.clone();
        let mut reader = Reader::resume(&self.path, cp.offset, &self.channels)?;
        let mut next = None;
        for item in reader.by_ref() {
            let rec = item?;
            let t = rec.log_time_ns();
            if t > t_ns {
                next = Some(rec);
                break;
            }
            self.feed_record(&mut filter, &rec)?;
        }
        Ok(Resumed {
            filter,
            reader: Some(reader),
            next,
        })
    }

    /// Feeds one record to the filter, creating it at the first gyro sample.
    ///
    /// # Errors
    /// [`ReplayError::Gain`] when the noise model admits no gain.
    pub fn feed_record(&self, filter: &mut Option<Ahrs>, rec: &Record) -> Result<(), ReplayError> {
        let Ok(Some(msg)) = rec.decode() else {
            return Ok(());
        };
        if filter.is_none() && matches!(msg, Message::Gyro(_)) {
            *filter = Some(Ahrs::new(self.config).map_err(|source| ReplayError::Gain {
                path: self.path.clone(),
                source,
            })?);
        }
        if let Some(f) = filter {
            feed(f, rec.log_time_ns(), &msg);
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
