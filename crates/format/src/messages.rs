//! The one way every command reads a recording: its decoded messages in file order, with
//! each warning about the file and each undecodable message reported once, the same way,
//! through the caller's `warn` (the command line prints it, the replay window shows it).
//!
//! See [`Messages`]; [`Reader`] underneath keeps every valid message of a damaged file.

use crate::{Message, Reader, Record, RecordError};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

/// One message of a recording: as stored (to copy it) and decoded.
pub struct Decoded {
    /// The message as stored, with its channel and offset.
    pub record: Record,
    /// Its body; `None` for a topic this program does not know, or a body that could not
    /// be decoded (that one is warned about and counted in [`Messages::undecodable`]).
    pub message: Option<Message>,
}

/// Decoded messages of a recording; warnings go to `warn` as they are found.
pub struct Messages<W: FnMut(String), R: Read = BufReader<File>> {
    reader: Reader<R>,
    warn: W,
    warnings: u64,
    undecodable: BTreeMap<String, u64>,
}

impl<W: FnMut(String)> Messages<W> {
    /// Opens `path`.
    ///
    /// # Errors
    /// [`RecordError::Io`] when it cannot be opened.
    pub fn open(path: &Path, warn: W) -> Result<Self, RecordError> {
        Ok(Self::new(Reader::open(path)?, warn))
    }
}

impl<W: FnMut(String), R: Read> Messages<W, R> {
    /// Over an open reader.
    pub fn new(reader: Reader<R>, warn: W) -> Self {
        Self {
            reader,
            warn,
            warnings: 0,
            undecodable: BTreeMap::new(),
        }
    }

    /// Bytes of the file read so far (for progress displays).
    #[must_use]
    pub fn position(&self) -> u64 {
        self.reader.position()
    }

    /// The file being read.
    #[must_use]
    pub fn path(&self) -> &Path {
        self.reader.path()
    }

    /// How many warnings about the file were reported so far (undecodable messages not
    /// counted: see [`Messages::undecodable`]).
    #[must_use]
    pub fn warnings(&self) -> u64 {
        self.warnings
    }

    /// Messages of known topics that could not be decoded so far, per topic.
    #[must_use]
    pub fn undecodable(&self) -> &BTreeMap<String, u64> {
        &self.undecodable
    }

    fn flush(&mut self) {
        for w in self.reader.take_warnings() {
            self.warnings += 1;
            (self.warn)(w);
        }
    }
}

impl<W: FnMut(String), R: Read> Iterator for Messages<W, R> {
    type Item = Result<Decoded, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        let item = self.reader.next();
        self.flush();
        let record = match item? {
            Ok(r) => r,
            Err(e) => return Some(Err(e)),
        };
        let message = match record.decode() {
            Ok(m) => m,
            Err(reason) => {
                let n = self
                    .undecodable
                    .entry(record.topic_name().to_owned())
                    .or_insert(0);
                if *n == 0 {
                    (self.warn)(format!(
                        "{}: {} message at log_time {} ns (record at byte {}) is not valid: {reason}; such messages are not used (and counted)",
                        self.reader.path().display(),
                        record.topic_name(),
                        record.log_time_ns(),
                        record.offset
                    ));
                }
                *n += 1;
                None
            }
        };
        Some(Ok(Decoded { record, message }))
    }
}
