//! A streaming MCAP reader that keeps every valid message of a damaged recording.
//!
//! It walks the file record by record, one chunk in memory at a time (memory is flat in the
//! file's length). A chunk whose CRC or decompression fails is skipped with a warning that
//! names its byte offset and time range; a file cut off mid-write (no summary, a partial
//! chunk) is read up to its last complete chunk, with a warning saying what was lost. Only a
//! file that is not MCAP at all, or an I/O failure, is an error. See [`Reader::take_warnings`].

use super::RecordError;
use mcap::records::{self, op};
use mcap::{Channel, Message, Schema};
use std::borrow::Cow;
use std::collections::{HashMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Records longer than this are taken as corruption (a chunk is normally about 1 MiB).
const MAX_RECORD_BYTES: u64 = 1 << 30;

/// One message read from a recording, raw (with its channel) so it can be copied.
pub struct Record {
    /// The message as stored.
    pub raw: Message<'static>,
    /// Byte offset in the file of the record that holds it (its chunk, when chunked).
    pub offset: u64,
}

impl Record {
    /// MCAP `log_time`, ns.
    #[must_use]
    pub fn log_time_ns(&self) -> u64 {
        self.raw.log_time
    }

    /// Topic name.
    #[must_use]
    pub fn topic_name(&self) -> &str {
        &self.raw.channel.topic
    }

    /// The channel the message was published on.
    #[must_use]
    pub fn channel(&self) -> &Arc<Channel<'static>> {
        &self.raw.channel
    }

    /// Decoded body: `Ok(None)` for a topic this program does not know (it is kept as is).
    ///
    /// # Errors
    /// [`super::BodyError`] saying what is wrong with a known topic's body.
    pub fn decode(&self) -> Result<Option<super::Message>, super::BodyError> {
        match super::Topic::from_name(self.topic_name()) {
            Some(topic) => super::Message::decode(topic, &self.raw.data).map(Some),
            None => Ok(None),
        }
    }
}

/// Where in the file the reader is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Before the magic.
    Start,
    /// In the data section.
    Data,
    /// After the data-end record: the summary repeats schemas and channels.
    Summary,
    /// The footer was read: the file was closed properly.
    Closed,
}

/// Streams a recording's messages in file order.
pub struct Reader<R: Read = BufReader<File>> {
    path: PathBuf,
    source: R,
    /// Offset of the next byte to read.
    pos: u64,
    phase: Phase,
    done: bool,
    schemas: HashMap<u16, Arc<Schema<'static>>>,
    channels: HashMap<u16, Arc<Channel<'static>>>,
    pending: VecDeque<Record>,
    last_time: HashMap<u16, u64>,
    backwards: HashMap<String, u64>,
    last_good_time: Option<u64>,
    warnings: Vec<String>,
    /// The outer record being read, and a chunk's records decompressed: kept from one
    /// record to the next, so a long file costs the same buffers throughout (freeing and
    /// allocating them per chunk left the allocator holding more and more of its heap).
    body: Vec<u8>,
    inflated: Vec<u8>,
    /// Where in `inflated` the next record of the chunk starts (its length: none left),
    /// and the chunk's offset in the file. A chunk's messages are taken one at a time as
    /// they are asked for, never all queued: a reader holds one chunk's bytes, not a
    /// hundred thousand messages.
    inflated_at: usize,
    chunk_offset: u64,
}

impl Reader<BufReader<File>> {
    /// Opens `path`.
    ///
    /// # Errors
    /// [`RecordError::Io`] when it cannot be opened.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let file = File::open(path).map_err(|source| RecordError::Io {
            path: path.to_owned(),
            source,
        })?;
        Ok(Self::new(path, BufReader::with_capacity(1 << 16, file)))
    }
}

/// The schemas and channels a reader has seen: what a reader resumed in the middle of a
/// file needs to link its messages (see [`Reader::resume`]).
#[derive(Clone, Debug, Default)]
pub struct Channels {
    schemas: HashMap<u16, Arc<Schema<'static>>>,
    channels: HashMap<u16, Arc<Channel<'static>>>,
}

impl Reader<BufReader<File>> {
    /// Opens `path` and starts reading at byte `offset`, the start of a record (a chunk),
    /// with the channels an earlier reader of the same file had seen.
    ///
    /// # Errors
    /// [`RecordError::Io`] when it cannot be opened or the offset cannot be reached.
    pub fn resume(path: &Path, offset: u64, known: &Channels) -> Result<Self, RecordError> {
        use std::io::{Seek, SeekFrom};
        let io = |source| RecordError::Io {
            path: path.to_owned(),
            source,
        };
        let mut file = File::open(path).map_err(io)?;
        file.seek(SeekFrom::Start(offset)).map_err(io)?;
        Ok(Self::resumed(
            path,
            BufReader::with_capacity(1 << 16, file),
            offset,
            known,
        ))
    }
}

impl<R: Read> Reader<R> {
    /// The schemas and channels seen so far.
    #[must_use]
    pub fn channels(&self) -> Channels {
        Channels {
            schemas: self.schemas.clone(),
            channels: self.channels.clone(),
        }
    }

    /// Reads on from `source`, which stands at byte `offset` of the recording, the start of
    /// a record (a chunk), with the channels an earlier reader of the same recording had
    /// seen; `path` names it in errors and warnings.
    pub fn resumed(path: &Path, source: R, offset: u64, known: &Channels) -> Self {
        let mut r = Self::new(path, source);
        r.pos = offset;
        r.phase = Phase::Data;
        r.schemas.clone_from(&known.schemas);
        r.channels.clone_from(&known.channels);
        r
    }

    /// Reads from `source`; `path` names it in errors and warnings.
    pub fn new(path: &Path, source: R) -> Self {
        Self {
            path: path.to_owned(),
            source,
            pos: 0,
            phase: Phase::Start,
            done: false,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            pending: VecDeque::new(),
            body: Vec::new(),
            inflated: Vec::new(),
            inflated_at: 0,
            chunk_offset: 0,
            last_time: HashMap::new(),
            backwards: HashMap::new(),
            last_good_time: None,
            warnings: Vec::new(),
        }
    }

    /// Bytes of the file read so far (for progress displays).
    #[must_use]
    pub fn position(&self) -> u64 {
        self.pos
    }

    /// The file being read.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Warnings so far (each a sentence naming the file), emptied by the call. Read them
    /// after each message or at the end: a damaged file yields its valid messages *and*
    /// says what it lost.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    fn warn(&mut self, text: &str) {
        self.warnings
            .push(format!("{}: {text}", self.path.display()));
    }

    fn io_error(&self, source: std::io::Error) -> RecordError {
        RecordError::Io {
            path: self.path.clone(),
            source,
        }
    }

    /// Reads as much of `buf` as the source has; returns the count.
    fn fill(&mut self, buf: &mut [u8]) -> Result<usize, RecordError> {
        let mut n = 0;
        while n < buf.len() {
            match self.source.read(&mut buf[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.io_error(e)),
            }
        }
        self.pos += n as u64;
        Ok(n)
    }

    /// Reads up to `len` bytes (fewer at the end of the source) into `body`, growing it as
    /// they come.
    fn fill_to(&mut self, len: u64, body: &mut Vec<u8>) -> Result<(), RecordError> {
        body.clear();
        loop {
            match (&mut self.source).take(len).read_to_end(body) {
                Ok(_) => break,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.io_error(e)),
            }
        }
        self.pos += body.len() as u64;
        Ok(())
    }

    fn lost_after(&self) -> String {
        match self.last_good_time {
            Some(t) => format!("after log_time {:.3} s", t as f64 * 1e-9),
            None => "from the start".to_string(),
        }
    }

    /// Reads the next outer record and queues its messages. `Ok(false)` at the end.
    fn step(&mut self) -> Result<bool, RecordError> {
        if self.phase == Phase::Start {
            self.phase = Phase::Data;
            let mut magic = [0u8; 8];
            let n = self.fill(&mut magic)?;
            if n < 8 || magic != mcap::MAGIC {
                return Err(RecordError::NotMcap {
                    path: self.path.clone(),
                });
            }
        }
        let offset = self.pos;
        let mut head = [0u8; 9];
        let n = self.fill(&mut head)?;
        if n == 0 {
            if self.phase != Phase::Closed {
                let lost = self.lost_after();
                self.warn(&format!(
                    "the recording ends at byte {offset} without its summary (it was not closed: a crash or power cut?); every complete chunk was read, anything written {lost} but not yet flushed is lost"
                ));
            }
            return Ok(false);
        }
        if n < 9 {
            let lost = self.lost_after();
            self.warn(&format!(
                "the recording is cut off inside a record header at byte {offset}; data {lost} is lost"
            ));
            return Ok(false);
        }
        let opcode = head[0];
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        if len == u64::MAX {
            // The mcap writer stamps a chunk's length when it finishes it.
            let lost = self.lost_after();
            self.warn(&format!(
                "the recording ends in a chunk at byte {offset} that was never finished (it was not closed: a crash or power cut?); every complete chunk was read, data {lost} is lost"
            ));
            return Ok(false);
        }
        if len > MAX_RECORD_BYTES {
            self.warn(&format!(
                "record at byte {offset} claims {len} bytes: the file is corrupt from there on and the rest is skipped"
            ));
            return Ok(false);
        }
        // Read, not allocated up front: a corrupt length costs no more memory than the bytes
        // the file really holds.
        let mut body = std::mem::take(&mut self.body);
        let stepped = self
            .fill_to(len, &mut body)
            .map(|()| self.record(opcode, len, offset, &body));
        self.body = body;
        stepped?
    }

    /// The outer record `body` (`len` bytes claimed) at `offset`: its messages queued.
    fn record(
        &mut self,
        opcode: u8,
        len: u64,
        offset: u64,
        body: &[u8],
    ) -> Result<bool, RecordError> {
        let got = body.len();
        if (got as u64) < len {
            let lost = self.lost_after();
            self.warn(&format!(
                "the recording is cut off at byte {} inside a {} record that started at byte {offset} ({} of {len} bytes present); data {lost} is lost",
                self.pos,
                record_name(opcode),
                got
            ));
            return Ok(false);
        }
        match opcode {
            op::CHUNK => {
                let mut inflated = std::mem::take(&mut self.inflated);
                self.chunk(body, offset, &mut inflated);
                self.inflated = inflated;
            }
            op::SCHEMA | op::CHANNEL | op::MESSAGE if self.phase == Phase::Data => {
                self.inner_record(opcode, body, offset);
            }
            op::DATA_END => self.phase = Phase::Summary,
            op::FOOTER => {
                self.phase = Phase::Closed;
                let mut magic = [0u8; 8];
                let n = self.fill(&mut magic)?;
                if n < 8 || magic != mcap::MAGIC {
                    self.warn(&format!(
                        "the closing magic after the footer at byte {offset} is missing or wrong"
                    ));
                }
                return Ok(false);
            }
            _ => {}
        }
        Ok(true)
    }

    fn chunk(&mut self, body: &[u8], offset: u64, records: &mut Vec<u8>) {
        // Nothing of it is read unless it all checks out below.
        self.inflated_at = usize::MAX;
        let (header, data) = match mcap::parse_record(op::CHUNK, body) {
            Ok(records::Record::Chunk { header, data }) => (header, data),
            Ok(_) => return,
            Err(e) => {
                self.warn(&format!(
                    "chunk at byte {offset} is malformed ({e}): skipped"
                ));
                return;
            }
        };
        let span = format!(
            "log_time {:.3} s to {:.3} s",
            header.message_start_time as f64 * 1e-9,
            header.message_end_time as f64 * 1e-9
        );
        if let Err(reason) = decompress(&header, &data, records) {
            self.warn(&format!(
                "chunk at byte {offset} ({span}) cannot be decompressed ({reason}): its messages are skipped, the rest of the file is read"
            ));
            return;
        }
        if header.uncompressed_crc != 0 && crc32fast::hash(records) != header.uncompressed_crc {
            self.warn(&format!(
                "chunk at byte {offset} ({span}) fails its CRC check: its messages are skipped, the rest of the file is read"
            ));
            return;
        }
        self.inflated_at = 0;
        self.chunk_offset = offset;
    }

    /// The next record of the chunk being read, handled: a message queued, a schema or a
    /// channel kept. `false` when the chunk has no more (or the rest of it is damaged).
    fn next_in_chunk(&mut self) -> bool {
        let records = std::mem::take(&mut self.inflated);
        let at = self.inflated_at;
        let offset = self.chunk_offset;
        let more = at < records.len();
        if more {
            self.inflated_at = self.inner_record_at(&records, at, offset);
        }
        self.inflated = records;
        more
    }

    /// Handles the record at `at` of a chunk's `records`; where the next one starts (the
    /// end when the rest cannot be read).
    fn inner_record_at(&mut self, records: &[u8], at: usize, offset: u64) -> usize {
        if records.len() - at < 9 {
            self.warn(&format!(
                "chunk at byte {offset} ends inside a record header: the rest of it is skipped"
            ));
            return records.len();
        }
        let opcode = records[at];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&records[at + 1..at + 9]);
        let len = u64::from_le_bytes(len_bytes);
        let start = at + 9;
        let Some(end) = usize::try_from(len)
            .ok()
            .and_then(|l| start.checked_add(l))
            .filter(|e| *e <= records.len())
        else {
            self.warn(&format!(
                "chunk at byte {offset} holds a record longer than the chunk: the rest of it is skipped"
            ));
            return records.len();
        };
        self.inner_record(opcode, &records[start..end], offset);
        end
    }

    fn inner_record(&mut self, opcode: u8, body: &[u8], offset: u64) {
        let record = match mcap::parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) => {
                self.warn(&format!(
                    "a {} record in the record at byte {offset} is malformed ({e}): skipped",
                    record_name(opcode)
                ));
                return;
            }
        };
        match record {
            records::Record::Schema { header, data } => {
                self.schemas.insert(
                    header.id,
                    Arc::new(Schema {
                        id: header.id,
                        name: header.name,
                        encoding: header.encoding,
                        data: Cow::Owned(data.into_owned()),
                    }),
                );
            }
            records::Record::Channel(c) => {
                let schema = self.schemas.get(&c.schema_id).cloned();
                if c.schema_id != 0 && schema.is_none() {
                    self.warn(&format!(
                        "channel {} ({}) at byte {offset} names schema {}, which has not been defined",
                        c.id, c.topic, c.schema_id
                    ));
                }
                self.channels.insert(
                    c.id,
                    Arc::new(Channel {
                        id: c.id,
                        topic: c.topic,
                        schema,
                        message_encoding: c.message_encoding,
                        metadata: c.metadata,
                    }),
                );
            }
            records::Record::Message { header, data } => {
                let Some(channel) = self.channels.get(&header.channel_id).cloned() else {
                    self.warn(&format!(
                        "a message at byte {offset} is on channel {}, which has not been defined: skipped",
                        header.channel_id
                    ));
                    return;
                };
                if let Some(prev) = self.last_time.insert(header.channel_id, header.log_time)
                    && header.log_time < prev
                {
                    let n = self.backwards.entry(channel.topic.clone()).or_insert(0);
                    *n += 1;
                    if *n <= 3 {
                        let topic = channel.topic.clone();
                        self.warn(&format!(
                            "time goes backwards on {topic} in the record at byte {offset}: log_time {:.6} s after {:.6} s",
                            header.log_time as f64 * 1e-9,
                            prev as f64 * 1e-9
                        ));
                    }
                }
                self.last_good_time = Some(
                    self.last_good_time
                        .map_or(header.log_time, |t| t.max(header.log_time)),
                );
                self.pending.push_back(Record {
                    raw: Message {
                        channel,
                        sequence: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: Cow::Owned(data.into_owned()),
                    },
                    offset,
                });
            }
            _ => {}
        }
    }
}

fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::DATA_END => "data end",
        _ => "other",
    }
}

/// Decompresses a chunk's records into `out` (cleared first).
fn decompress(header: &records::ChunkHeader, data: &[u8], out: &mut Vec<u8>) -> Result<(), String> {
    out.clear();
    let size = usize::try_from(header.uncompressed_size).map_err(|e| e.to_string())?;
    if header.uncompressed_size > MAX_RECORD_BYTES {
        return Err(format!(
            "claims {} uncompressed bytes",
            header.uncompressed_size
        ));
    }
    match header.compression.as_str() {
        "" => out.extend_from_slice(data),
        "zstd" => unzstd(data, size, out)?,
        "lz4" => unlz4(data, size, out)?,
        other => return Err(format!("unknown compression `{other}`")),
    }
    if out.len() != size {
        return Err(format!(
            "{} bytes decompressed where the header says {size}",
            out.len()
        ));
    }
    Ok(())
}

impl<R: Read> Iterator for Reader<R> {
    type Item = Result<Record, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(r) = self.pending.pop_front() {
                return Some(Ok(r));
            }
            if self.next_in_chunk() {
                continue;
            }
            if self.done {
                let counts: Vec<(String, u64)> = self.backwards.drain().collect();
                for (topic, n) in counts {
                    if n > 3 {
                        self.warn(&format!("time went backwards {n} times on {topic} in all"));
                    }
                }
                return None;
            }
            match self.step() {
                Ok(true) => {}
                Ok(false) => self.done = true,
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
            }
        }
    }
}

// Decompressors: the C libraries natively (fastest), pure Rust in the browser. Both are
// compiled for the tests, which check they agree.
#[cfg(not(target_arch = "wasm32"))]
use {unlz4_c as unlz4, unzstd_c as unzstd};
#[cfg(target_arch = "wasm32")]
use {unlz4_rust as unlz4, unzstd_rust as unzstd};

/// What a decompressor reserves before it has seen output: a chunk's header may claim far
/// more than its data holds, and memory follows what really comes out.
fn first_capacity(data: &[u8], size: usize) -> usize {
    size.min(data.len().saturating_mul(4)).min(1 << 20)
}

#[cfg(not(target_arch = "wasm32"))]
fn unzstd_c(data: &[u8], size: usize, out: &mut Vec<u8>) -> Result<(), String> {
    out.reserve(first_capacity(data, size));
    zstd::stream::read::Decoder::new(data)
        .and_then(|d| d.take(size as u64 + 1).read_to_end(out))
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(not(target_arch = "wasm32"))]
fn unlz4_c(data: &[u8], size: usize, out: &mut Vec<u8>) -> Result<(), String> {
    out.reserve(first_capacity(data, size));
    lz4::Decoder::new(data)
        .and_then(|d| d.take(size as u64 + 1).read_to_end(out))
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(any(target_arch = "wasm32", test))]
fn unzstd_rust(data: &[u8], size: usize, out: &mut Vec<u8>) -> Result<(), String> {
    out.reserve(first_capacity(data, size));
    ruzstd::decoding::StreamingDecoder::new(data)
        .map_err(|e| e.to_string())?
        .take(size as u64 + 1)
        .read_to_end(out)
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(any(target_arch = "wasm32", test))]
fn unlz4_rust(data: &[u8], size: usize, out: &mut Vec<u8>) -> Result<(), String> {
    out.reserve(first_capacity(data, size));
    lz4_flex::frame::FrameDecoder::new(data)
        .take(size as u64 + 1)
        .read_to_end(out)
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write as _;

    type Decompress = fn(&[u8], usize, &mut Vec<u8>) -> Result<(), String>;

    /// The browser's decompressors give what the native ones give, byte for byte.
    #[test]
    fn pure_rust_decompressors_agree_with_the_c_libraries() {
        let text: Vec<u8> = (0..200_000u32)
            .flat_map(|i| format!("{{\"p_dps\":{}.{}}}", i % 97, i % 13).into_bytes())
            .collect();
        let z = zstd::bulk::compress(&text, 1).unwrap();
        // Into a buffer that held something before (the reader reuses its own).
        let run = |f: Decompress, data: &[u8]| {
            let mut out = b"left over".to_vec();
            out.clear();
            f(data, text.len(), &mut out).map(|()| out)
        };
        assert_eq!(run(unzstd_rust, &z).unwrap(), text);
        assert_eq!(run(unzstd_c, &z).unwrap(), text);
        let mut enc = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
        enc.write_all(&text).unwrap();
        let (l, result) = enc.finish();
        result.unwrap();
        assert_eq!(run(unlz4_rust, &l).unwrap(), text);
        assert_eq!(run(unlz4_c, &l).unwrap(), text);
        // Damage is an error, not a panic.
        assert!(run(unzstd_rust, &z[..z.len() / 2]).is_err());
        assert!(run(unlz4_rust, &l[..l.len() / 2]).is_err());
    }
}
