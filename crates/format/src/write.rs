//! Writing recordings: MCAP with zstd chunks, compressed on a thread of their own.
//!
//! Records are laid out in the calling thread into an uncompressed chunk buffer; each full
//! chunk goes to a compressor thread that compresses it, writes it and keeps its index, and
//! at [`Writer::finish`] writes the summary (schemas, channels, statistics, chunk indexes,
//! summary offsets) and the footer, so the file opens indexed in Foxglove and passes the
//! official reader's CRC checks. The record layouts are those of the MCAP specification;
//! the `mcap` crate's reader checks them in the tests.
//!
//! Why not the `mcap` crate's writer: it compresses in the caller's thread, record by
//! record; `fuse` needs the compression on the second core to meet its throughput target.

use super::{Message, RecordError, Topic};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

/// How a [`Writer`] cuts its chunks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriterOptions {
    /// Target chunk size before compression, bytes.
    pub chunk_bytes: u64,
    /// Live recording: also end a chunk once it spans this much log time (ns), and make
    /// each finished chunk durable (`fsync`), so a crash or power cut loses at most that
    /// much. `None` for files written offline.
    pub live_chunk_ns: Option<u64>,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            chunk_bytes: 1 << 20,
            live_chunk_ns: None,
        }
    }
}

impl WriterOptions {
    /// Live recording: chunks of at most half a second, each synced to disk when finished
    /// (a power cut loses at most that, with the margin the power-loss test asks of 1 s).
    #[must_use]
    pub fn live() -> Self {
        Self {
            live_chunk_ns: Some(500_000_000),
            ..Self::default()
        }
    }
}

/// How big a live recording's open chunk may grow while the disk is too slow to take it
/// before [`Writer::sync_soon`] waits: a live session with a 1 kHz gyro records about
/// 420 kB a second (raw bytes, samples, attitudes), so about 2.5 minutes of it.
const LIVE_STALL_BYTES: usize = 64 << 20;

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const STATISTICS: u8 = 0x0B;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// zstd level: 1 measured fastest here and no larger than the default 3 for these chunks.
const ZSTD_LEVEL: i32 = 1;

fn put_u16(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}
fn put_str(b: &mut Vec<u8>, s: &str) {
    put_u32(b, u32::try_from(s.len()).unwrap_or(u32::MAX));
    b.extend_from_slice(s.as_bytes());
}
fn put_len_prefixed(b: &mut Vec<u8>, body: impl FnOnce(&mut Vec<u8>)) {
    let at = b.len();
    put_u32(b, 0);
    body(b);
    let len = u32::try_from(b.len() - at - 4).unwrap_or(u32::MAX);
    b[at..at + 4].copy_from_slice(&len.to_le_bytes());
}
/// A whole record: opcode, u64 length, body.
fn put_record(b: &mut Vec<u8>, opcode: u8, body: impl FnOnce(&mut Vec<u8>)) {
    b.push(opcode);
    let at = b.len();
    put_u64(b, 0);
    body(b);
    let len = (b.len() - at - 8) as u64;
    b[at..at + 8].copy_from_slice(&len.to_le_bytes());
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct SchemaKey {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct ChannelKey {
    topic: String,
    schema_id: u16,
    encoding: String,
    metadata: BTreeMap<String, String>,
}

fn schema_record(b: &mut Vec<u8>, id: u16, s: &SchemaKey) {
    put_record(b, op::SCHEMA, |b| {
        put_u16(b, id);
        put_str(b, &s.name);
        put_str(b, &s.encoding);
        put_u32(b, u32::try_from(s.data.len()).unwrap_or(u32::MAX));
        b.extend_from_slice(&s.data);
    });
}

fn channel_record(b: &mut Vec<u8>, id: u16, c: &ChannelKey) {
    put_record(b, op::CHANNEL, |b| {
        put_u16(b, id);
        put_u16(b, c.schema_id);
        put_str(b, &c.topic);
        put_str(b, &c.encoding);
        put_len_prefixed(b, |b| {
            for (k, v) in &c.metadata {
                put_str(b, k);
                put_str(b, v);
            }
        });
    });
}

/// A chunk on its way to the compressor.
struct Chunk {
    records: Vec<u8>,
    start_ns: u64,
    end_ns: u64,
}

/// Everything the summary needs that only the calling thread knows.
struct SummaryData {
    schemas: Vec<(u16, SchemaKey)>,
    channels: Vec<(u16, ChannelKey)>,
    message_count: u64,
    channel_counts: BTreeMap<u16, u64>,
    start_ns: u64,
    end_ns: u64,
}

enum Job {
    Chunk(Chunk),
    /// Write and (live) sync everything sent so far, then answer.
    Flush(SyncSender<std::io::Result<()>>),
    Finish(SummaryData),
}

/// A chunk's entry in the summary, read back from the file's chunk record by
/// [`ChunkScan`].
struct ChunkIndex {
    start_ns: u64,
    end_ns: u64,
    offset: u64,
    length: u64,
    compressed: u64,
    uncompressed: u64,
}

/// Reads the chunk indexes back from the data section at [`Writer::finish`], so the writer
/// keeps none in memory: a live recording of any length holds the same memory (it held
/// 48 bytes a chunk, about 0.6 MB an hour). The file's own chunk records are the index:
/// each is read by its header (about 50 bytes) and skipped over.
struct ChunkScan {
    file: std::io::BufReader<File>,
    at: u64,
    end: u64,
}

impl ChunkScan {
    fn new(file: File, end: u64) -> std::io::Result<Self> {
        use std::io::Seek as _;
        let mut file = std::io::BufReader::with_capacity(256, file);
        let at = (mcap::MAGIC.len()) as u64;
        file.seek(std::io::SeekFrom::Start(at))?;
        Ok(Self { file, at, end })
    }

    fn u64(&mut self) -> std::io::Result<u64> {
        use std::io::Read as _;
        let mut b = [0; 8];
        self.file.read_exact(&mut b)?;
        Ok(u64::from_le_bytes(b))
    }

    fn changed() -> std::io::Error {
        std::io::Error::other("the recording changed on disk while it was being written")
    }

    /// The next chunk's index, or `None` at the end of the data section.
    fn next_chunk(&mut self) -> std::io::Result<Option<ChunkIndex>> {
        use std::io::Read as _;
        while self.at < self.end {
            let mut opcode = [0; 1];
            self.file.read_exact(&mut opcode)?;
            let len = self.u64()?;
            let length = len.checked_add(9).ok_or_else(Self::changed)?;
            let offset = self.at;
            self.at = offset.checked_add(length).ok_or_else(Self::changed)?;
            if self.at > self.end {
                return Err(Self::changed());
            }
            if opcode[0] != op::CHUNK {
                self.file
                    .seek_relative(i64::try_from(len).map_err(|_| Self::changed())?)?;
                continue;
            }
            let start_ns = self.u64()?;
            let end_ns = self.u64()?;
            let uncompressed = self.u64()?;
            let mut crc_and_name_len = [0; 8];
            self.file.read_exact(&mut crc_and_name_len)?;
            let name_len = u32::from_le_bytes([
                crc_and_name_len[4],
                crc_and_name_len[5],
                crc_and_name_len[6],
                crc_and_name_len[7],
            ]);
            let mut name = [0; 4];
            if name_len != 4 {
                return Err(Self::changed());
            }
            self.file.read_exact(&mut name)?;
            let compressed = self.u64()?;
            // Read so far: 8 × 3 + 8 + 4 + 8 = 44 bytes of the body.
            let rest = len.checked_sub(44 + compressed).ok_or_else(Self::changed)?;
            if &name != b"zstd" || rest != 0 {
                return Err(Self::changed());
            }
            self.file
                .seek_relative(i64::try_from(compressed).map_err(|_| Self::changed())?)?;
            return Ok(Some(ChunkIndex {
                start_ns,
                end_ns,
                offset,
                length,
                compressed,
                uncompressed,
            }));
        }
        Ok(None)
    }
}

/// The summary on its way to the file: counts its bytes and keeps the CRC the footer needs.
struct SummaryOut<'a> {
    file: &'a mut BufWriter<File>,
    crc: crc32fast::Hasher,
    at: u64,
    record: Vec<u8>,
}

impl SummaryOut<'_> {
    fn put(&mut self, write: impl FnOnce(&mut Vec<u8>)) -> std::io::Result<()> {
        self.record.clear();
        write(&mut self.record);
        self.file.write_all(&self.record)?;
        self.crc.update(&self.record);
        self.at += self.record.len() as u64;
        Ok(())
    }
}

/// The compressor thread's end: owns the file and the running data-section CRC.
struct Sink {
    file: BufWriter<File>,
    /// Written under a temporary name (an offline output): made durable at the end, for
    /// the rename over the target.
    atomic: bool,
    sync: bool,
    /// The fail point `slow-disk` is set.
    slow_disk: bool,
    offset: u64,
    crc: crc32fast::Hasher,
    chunks: u64,
    /// The same file opened for reading, for [`ChunkScan`].
    reader: File,
}

impl Sink {
    fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.file.write_all(bytes)?;
        self.crc.update(bytes);
        self.offset += bytes.len() as u64;
        Ok(())
    }

    fn chunk(&mut self, c: &Chunk) -> std::io::Result<()> {
        let compressed = zstd::bulk::compress(&c.records, ZSTD_LEVEL)?;
        let mut rec = Vec::with_capacity(compressed.len() + 64);
        put_record(&mut rec, op::CHUNK, |b| {
            put_u64(b, c.start_ns);
            put_u64(b, c.end_ns);
            put_u64(b, c.records.len() as u64);
            put_u32(b, crc32fast::hash(&c.records));
            put_str(b, "zstd");
            put_u64(b, compressed.len() as u64);
            b.extend_from_slice(&compressed);
        });
        self.chunks += 1;
        self.put(&rec)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()?;
        if self.sync {
            if self.slow_disk {
                // The fail point `slow-disk`: a disk that takes 1.5 s to make data durable
                // (a busy SD card, a loaded CI machine), for the test that the session
                // thread never waits for it.
                std::thread::sleep(std::time::Duration::from_millis(1500));
            }
            self.file.get_ref().sync_data()?;
        }
        Ok(())
    }

    fn finish(&mut self, s: &SummaryData) -> std::io::Result<()> {
        let data_crc = self.crc.clone().finalize();
        let mut end = Vec::new();
        put_record(&mut end, op::DATA_END, |b| put_u32(b, data_crc));
        let data_end = self.offset;
        self.file.write_all(&end)?;
        self.file.flush()?;
        self.offset += end.len() as u64;

        // The summary, one group per record kind, then its offsets and the footer.
        let summary_start = self.offset;
        let reader = self.reader.try_clone()?;
        let mut out = SummaryOut {
            file: &mut self.file,
            crc: crc32fast::Hasher::new(),
            at: summary_start,
            record: Vec::new(),
        };
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut group_from = |out: &SummaryOut<'_>, opcode: u8, at: u64| {
            if out.at > at {
                groups.push((opcode, at, out.at - at));
            }
        };
        let at = out.at;
        for (id, k) in &s.schemas {
            out.put(|b| schema_record(b, *id, k))?;
        }
        group_from(&out, op::SCHEMA, at);
        let at = out.at;
        for (id, k) in &s.channels {
            out.put(|b| channel_record(b, *id, k))?;
        }
        group_from(&out, op::CHANNEL, at);
        let at = out.at;
        let chunk_count = self.chunks;
        out.put(|b| {
            put_record(b, op::STATISTICS, |b| {
                put_u64(b, s.message_count);
                put_u16(b, u16::try_from(s.schemas.len()).unwrap_or(u16::MAX));
                put_u32(b, u32::try_from(s.channels.len()).unwrap_or(u32::MAX));
                put_u32(b, 0); // attachments
                put_u32(b, 0); // metadata
                put_u32(b, u32::try_from(chunk_count).unwrap_or(u32::MAX));
                put_u64(b, s.start_ns);
                put_u64(b, s.end_ns);
                put_len_prefixed(b, |b| {
                    for (id, n) in &s.channel_counts {
                        put_u16(b, *id);
                        put_u64(b, *n);
                    }
                });
            });
        })?;
        group_from(&out, op::STATISTICS, at);
        let at = out.at;
        let mut scan = ChunkScan::new(reader, data_end)?;
        let mut found = 0;
        while let Some(c) = scan.next_chunk()? {
            found += 1;
            out.put(|b| {
                put_record(b, op::CHUNK_INDEX, |b| {
                    put_u64(b, c.start_ns);
                    put_u64(b, c.end_ns);
                    put_u64(b, c.offset);
                    put_u64(b, c.length);
                    put_u32(b, 0); // no message indexes (16 bytes a message)
                    put_u64(b, 0);
                    put_str(b, "zstd");
                    put_u64(b, c.compressed);
                    put_u64(b, c.uncompressed);
                });
            })?;
        }
        if found != chunk_count {
            return Err(ChunkScan::changed());
        }
        group_from(&out, op::CHUNK_INDEX, at);
        let summary_offset_start = out.at;
        for (opcode, start, len) in &groups {
            out.put(|b| {
                put_record(b, op::SUMMARY_OFFSET, |b| {
                    b.push(*opcode);
                    put_u64(b, *start);
                    put_u64(b, *len);
                });
            })?;
        }
        // Footer; its CRC covers the summary through the footer's offset fields.
        let mut footer = Vec::new();
        footer.push(op::FOOTER);
        put_u64(&mut footer, 8 + 8 + 4);
        put_u64(&mut footer, summary_start);
        put_u64(&mut footer, summary_offset_start);
        let mut h = out.crc;
        h.update(&footer);
        put_u32(&mut footer, h.finalize());
        self.file.write_all(&footer)?;
        self.file.write_all(mcap::MAGIC)?;
        self.flush()?;
        if self.atomic {
            self.file.get_ref().sync_all()?;
        }
        Ok(())
    }
}

/// A new chunk's buffer: its target size and room for the message that ends it (a chunk
/// that grew while the disk was busy does not keep its size).
fn chunk_capacity(options: &WriterOptions) -> usize {
    usize::try_from(options.chunk_bytes).unwrap_or(1 << 20) + 4096
}

fn compressor(mut sink: Sink, jobs: &Receiver<Job>) -> std::io::Result<()> {
    let fail = crate::fail_point("compressor");
    // Flush requests waiting for the next sync.
    let mut waiting: Vec<SyncSender<std::io::Result<()>>> = Vec::new();
    while let Ok(first) = jobs.recv() {
        // Everything queued meanwhile goes out with one sync: a slow disk makes the
        // writes bigger, not later.
        let mut next = Some(first);
        let mut wrote = false;
        while let Some(job) = next.take() {
            match job {
                Job::Chunk(_) if fail => panic!("fail point `compressor`"),
                Job::Chunk(c) => {
                    sink.chunk(&c)?;
                    wrote = true;
                }
                Job::Flush(done) => waiting.push(done),
                Job::Finish(s) => return sink.finish(&s),
            }
            next = jobs.try_recv().ok();
        }
        // Live, each chunk is made durable as it is written; offline, only on request.
        if (wrote && sink.sync) || !waiting.is_empty() {
            let r = sink.flush();
            for done in waiting.drain(..) {
                let _ = done.send(r.as_ref().copied().map_err(clone_error));
            }
            r?;
        }
    }
    // The writer was dropped without `finish`: leave the file as a crash would.
    sink.flush()
}

/// An I/O error for a second reader: its kind and text.
fn clone_error(e: &std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), e.to_string())
}

/// Writes a recording: zstd chunks, JSON messages, one channel per topic.
///
/// Offline (the default options) it writes under a temporary name and renames the file over
/// its target only when [`Writer::finish`] succeeds ([`crate::atomic`]): a failing run leaves
/// an existing target as it was and no half-file. Live ([`WriterOptions::live`]) it writes
/// in place, so a power cut keeps every flushed chunk.
pub struct Writer {
    path: PathBuf,
    /// The temporary file of an offline output, until it is renamed over `path`.
    pending: Option<crate::atomic::Pending>,
    options: WriterOptions,
    jobs: Option<SyncSender<Job>>,
    thread: Option<JoinHandle<std::io::Result<()>>>,
    chunk: Vec<u8>,
    chunk_start_ns: Option<u64>,
    chunk_end_ns: u64,
    gyro_metadata: BTreeMap<String, String>,
    schemas: HashMap<SchemaKey, u16>,
    channels: HashMap<ChannelKey, u16>,
    schema_list: Vec<(u16, SchemaKey)>,
    channel_list: Vec<(u16, ChannelKey)>,
    /// Our topics' channels, made on first use.
    topics: HashMap<Topic, u16>,
    /// Channels of copied messages: input channel id → output channel id.
    copied: HashMap<u16, u16>,
    /// Channels of topics outside [`Topic`] (pose, raw serial bytes, …), by topic name.
    extra_channels: HashMap<String, u16>,
    message_count: u64,
    channel_counts: BTreeMap<u16, u64>,
    start_ns: Option<u64>,
    end_ns: u64,
    sequence: u32,
}

impl Writer {
    /// Creates `path`. `gyro_metadata` is attached to the `/imu/gyro` channel (e.g. the
    /// simulator's gyro profile).
    ///
    /// # Errors
    /// [`RecordError`] when the file cannot be created.
    pub fn create(
        path: &Path,
        gyro_metadata: &BTreeMap<String, String>,
    ) -> Result<Self, RecordError> {
        Self::create_with(path, gyro_metadata, WriterOptions::default())
    }

    /// [`Writer::create`] with chunking options (live recording: [`WriterOptions::live`]).
    ///
    /// # Errors
    /// [`RecordError`] when the file cannot be created.
    pub fn create_with(
        path: &Path,
        gyro_metadata: &BTreeMap<String, String>,
        options: WriterOptions,
    ) -> Result<Self, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_owned(),
            source,
        };
        let (pending, file) = if options.live_chunk_ns.is_some() {
            (None, File::create(path).map_err(io)?)
        } else {
            let (p, f) = crate::atomic::Pending::create(path).map_err(io)?;
            (Some(p), f)
        };
        let atomic = pending.is_some();
        let written = pending.as_ref().map_or(path, |p| p.part());
        let reader = File::open(written).map_err(io)?;
        let mut sink = Sink {
            file: BufWriter::with_capacity(1 << 16, file),
            atomic,
            sync: options.live_chunk_ns.is_some(),
            slow_disk: crate::fail_point("slow-disk"),
            offset: 0,
            crc: crc32fast::Hasher::new(),
            chunks: 0,
            reader,
        };
        let mut head = mcap::MAGIC.to_vec();
        put_record(&mut head, op::HEADER, |b| {
            put_str(b, "");
            put_str(b, concat!("glass-ahrs ", env!("CARGO_PKG_VERSION")));
        });
        sink.put(&head).map_err(io)?;
        let (jobs, rx) = sync_channel(4);
        let thread = std::thread::Builder::new()
            .name("mcap-compress".to_string())
            .spawn(move || compressor(sink, &rx))
            .map_err(io)?;
        Ok(Self {
            path: path.to_owned(),
            pending,
            options,
            jobs: Some(jobs),
            thread: Some(thread),
            chunk: Vec::with_capacity(chunk_capacity(&options)),
            chunk_start_ns: None,
            chunk_end_ns: 0,
            gyro_metadata: gyro_metadata.clone(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            schema_list: Vec::new(),
            channel_list: Vec::new(),
            topics: HashMap::new(),
            copied: HashMap::new(),
            extra_channels: HashMap::new(),
            message_count: 0,
            channel_counts: BTreeMap::new(),
            start_ns: None,
            end_ns: 0,
            sequence: 0,
        })
    }

    /// The compressor thread stopped: collect its error.
    fn stopped(&mut self) -> RecordError {
        let detail = match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            Some(Err(p)) => std::io::Error::other(format!(
                "the compressor thread panicked: {}",
                crate::panic_message(&*p)
            )),
            _ => std::io::Error::other("the compressor thread stopped"),
        };
        self.jobs = None;
        RecordError::Io {
            path: self.path.clone(),
            source: detail,
        }
    }

    fn send(&mut self, job: Job) -> Result<(), RecordError> {
        let sent = self.jobs.as_ref().map(|j| j.send(job));
        match sent {
            Some(Ok(())) => Ok(()),
            _ => Err(self.stopped()),
        }
    }

    fn schema_id(&mut self, key: SchemaKey) -> u16 {
        if let Some(id) = self.schemas.get(&key) {
            return *id;
        }
        let id = u16::try_from(self.schema_list.len() + 1).unwrap_or(u16::MAX);
        schema_record(&mut self.chunk, id, &key);
        self.schema_list.push((id, key.clone()));
        self.schemas.insert(key, id);
        id
    }

    fn channel_id(&mut self, key: ChannelKey) -> u16 {
        if let Some(id) = self.channels.get(&key) {
            return *id;
        }
        let id = u16::try_from(self.channel_list.len() + 1).unwrap_or(u16::MAX);
        channel_record(&mut self.chunk, id, &key);
        self.channel_list.push((id, key.clone()));
        self.channels.insert(key, id);
        id
    }

    fn our_channel(&mut self, topic: Topic) -> u16 {
        if let Some(id) = self.topics.get(&topic) {
            return *id;
        }
        let schema_id = self.schema_id(SchemaKey {
            name: topic.schema_name().to_string(),
            encoding: "jsonschema".to_string(),
            data: topic.schema().as_bytes().to_vec(),
        });
        let metadata = if topic == Topic::Gyro {
            self.gyro_metadata.clone()
        } else {
            BTreeMap::new()
        };
        let id = self.channel_id(ChannelKey {
            topic: topic.name().to_string(),
            schema_id,
            encoding: "json".to_string(),
            metadata,
        });
        self.topics.insert(topic, id);
        id
    }

    fn write_raw(
        &mut self,
        channel_id: u16,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        if let (Some(limit), Some(start)) = (self.options.live_chunk_ns, self.chunk_start_ns)
            && log_time.saturating_sub(start) >= limit
        {
            self.sync_soon()?;
        }
        self.sequence = self.sequence.wrapping_add(1);
        let seq = self.sequence;
        put_record(&mut self.chunk, op::MESSAGE, |b| {
            put_u16(b, channel_id);
            put_u32(b, seq);
            put_u64(b, log_time);
            put_u64(b, publish_time);
            b.extend_from_slice(data);
        });
        let start = *self.chunk_start_ns.get_or_insert(log_time);
        self.chunk_start_ns = Some(start.min(log_time));
        self.chunk_end_ns = self.chunk_end_ns.max(log_time);
        self.message_count += 1;
        *self.channel_counts.entry(channel_id).or_insert(0) += 1;
        self.start_ns = Some(self.start_ns.map_or(log_time, |s| s.min(log_time)));
        self.end_ns = self.end_ns.max(log_time);
        if self.chunk.len() as u64 >= self.options.chunk_bytes {
            self.sync_soon()?;
        }
        Ok(())
    }

    /// Hands the open chunk to the compressor.
    fn end_chunk(&mut self) -> Result<(), RecordError> {
        if self.chunk.is_empty() {
            return Ok(());
        }
        let chunk = self.take_chunk();
        self.chunk.reserve(chunk_capacity(&self.options));
        self.send(Job::Chunk(chunk))
    }

    /// The open chunk, an empty one (with no buffer yet) open in its place.
    fn take_chunk(&mut self) -> Chunk {
        Chunk {
            records: std::mem::take(&mut self.chunk),
            start_ns: self.chunk_start_ns.take().unwrap_or(0),
            end_ns: std::mem::take(&mut self.chunk_end_ns),
        }
    }

    /// Live: hands the open chunk to the compressor, which writes it and makes it durable,
    /// without waiting for the disk (a live session calls this twice a second, and a
    /// busy disk's `fsync` can take longer than that: the gyro must not wait for it).
    /// When the compressor is still busy with earlier chunks, the open chunk stays open
    /// and grows until the next call, up to 64 MiB (`LIVE_STALL_BYTES`); past that, this waits
    /// for the disk. Nothing is dropped either way. Offline, the same as ending a chunk.
    ///
    /// # Errors
    /// [`RecordError`] when an earlier chunk could not be written (the compressor
    /// stopped): a write error shows within a chunk of it.
    pub fn sync_soon(&mut self) -> Result<(), RecordError> {
        if self.options.live_chunk_ns.is_none() || self.chunk.len() >= LIVE_STALL_BYTES {
            return self.end_chunk();
        }
        if self.chunk.is_empty() {
            return Ok(());
        }
        // The new buffer only once the chunk is taken: while the compressor is busy this is
        // tried again at every message, and gives the chunk back.
        let chunk = self.take_chunk();
        let sent = self.jobs.as_ref().map(|j| j.try_send(Job::Chunk(chunk)));
        match sent {
            Some(Ok(())) => {
                self.chunk.reserve(chunk_capacity(&self.options));
                Ok(())
            }
            Some(Err(TrySendError::Full(Job::Chunk(c)))) => {
                // Busy: the chunk stays open, as it was.
                self.chunk = c.records;
                self.chunk_start_ns = Some(c.start_ns);
                self.chunk_end_ns = c.end_ns;
                Ok(())
            }
            _ => Err(self.stopped()),
        }
    }

    /// Writes one message at `log_time_ns` (also its publish time).
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn write(&mut self, log_time_ns: u64, msg: &Message) -> Result<(), RecordError> {
        let topic = msg.topic();
        let data = msg.to_json().map_err(|e| RecordError::Encode {
            path: self.path.clone(),
            topic: topic.name(),
            reason: e.to_string(),
        })?;
        self.write_encoded(log_time_ns, topic, &data)
    }

    /// Writes a body already encoded (by [`Message::to_json`]) on `topic`.
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn write_encoded(
        &mut self,
        log_time_ns: u64,
        topic: Topic,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let channel_id = self.our_channel(topic);
        self.write_raw(channel_id, log_time_ns, log_time_ns, data)
    }

    /// Writes a `/gps/fix` and, when it has a position, its `/gps/location` for Foxglove's
    /// map ([`super::location_json`]).
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn write_fix(
        &mut self,
        log_time_ns: u64,
        fix: &glass_core::GpsFix,
    ) -> Result<(), RecordError> {
        self.write(log_time_ns, &Message::GpsFix(super::rounded_fix(fix)))?;
        match super::location_json(log_time_ns, fix) {
            Some(body) => self.write_extra(
                log_time_ns,
                super::LOCATION_TOPIC,
                super::LOCATION_SCHEMA,
                &body,
            ),
            None => Ok(()),
        }
    }

    /// Writes an `/ahrs/pose` for Foxglove (see [`super::pose_json`]).
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn write_pose(
        &mut self,
        log_time_ns: u64,
        nav_from_body: &nalgebra::UnitQuaternion<f64>,
    ) -> Result<(), RecordError> {
        self.write_pose_encoded(log_time_ns, &super::pose_json(log_time_ns, nav_from_body))
    }

    /// Writes an `/ahrs/pose` body already made by [`super::pose_json`].
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn write_pose_encoded(&mut self, log_time_ns: u64, data: &[u8]) -> Result<(), RecordError> {
        self.write_extra(
            log_time_ns,
            super::POSE_TOPIC,
            (super::POSE_SCHEMA_NAME, super::POSE_SCHEMA),
            data,
        )
    }

    /// Writes a JSON body on a topic outside [`Topic`], with its JSON Schema `(name, text)`;
    /// the channel is made on first use.
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn write_extra(
        &mut self,
        log_time_ns: u64,
        topic: &str,
        (schema_name, schema): (&str, &str),
        data: &[u8],
    ) -> Result<(), RecordError> {
        let channel_id = if let Some(id) = self.extra_channels.get(topic) {
            *id
        } else {
            let schema_id = self.schema_id(SchemaKey {
                name: schema_name.to_string(),
                encoding: "jsonschema".to_string(),
                data: schema.as_bytes().to_vec(),
            });
            let id = self.channel_id(ChannelKey {
                topic: topic.to_string(),
                schema_id,
                encoding: "json".to_string(),
                metadata: BTreeMap::new(),
            });
            self.extra_channels.insert(topic.to_string(), id);
            id
        };
        self.write_raw(channel_id, log_time_ns, log_time_ns, data)
    }

    /// Copies a message read from another recording unchanged (its channel and schema too).
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn copy(&mut self, msg: &mcap::Message<'_>) -> Result<(), RecordError> {
        let input_id = msg.channel.id;
        let channel_id = if let Some(id) = self.copied.get(&input_id) {
            *id
        } else {
            let c = &msg.channel;
            let schema_id = match &c.schema {
                Some(s) => self.schema_id(SchemaKey {
                    name: s.name.clone(),
                    encoding: s.encoding.clone(),
                    data: s.data.to_vec(),
                }),
                None => 0,
            };
            let id = self.channel_id(ChannelKey {
                topic: c.topic.clone(),
                schema_id,
                encoding: c.message_encoding.clone(),
                metadata: c.metadata.clone(),
            });
            self.copied.insert(input_id, id);
            id
        };
        self.write_raw(channel_id, msg.log_time, msg.publish_time, &msg.data)
    }

    /// Ends the open chunk and waits until it is written (and, live, on disk). A live
    /// session does not wait: it calls [`Writer::sync_soon`].
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.end_chunk()?;
        let (done, wait) = sync_channel(1);
        self.send(Job::Flush(done))?;
        match wait.recv() {
            Ok(Ok(())) => Ok(()),
            Ok(Err(source)) => Err(RecordError::Io {
                path: self.path.clone(),
                source,
            }),
            Err(_) => Err(self.stopped()),
        }
    }

    /// An offline output, complete and durable: renamed over its target.
    fn rename_into_place(&mut self) -> Result<(), RecordError> {
        let Some(pending) = self.pending.take() else {
            return Ok(());
        };
        // The compressor synced and closed it; the rename needs only the name.
        pending.commit().map_err(|source| RecordError::Io {
            path: self.path.clone(),
            source,
        })
    }

    /// Writes the summary and closes the file.
    ///
    /// # Errors
    /// [`RecordError`] on an I/O failure.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.end_chunk()?;
        let summary = SummaryData {
            schemas: std::mem::take(&mut self.schema_list),
            channels: std::mem::take(&mut self.channel_list),
            message_count: self.message_count,
            channel_counts: std::mem::take(&mut self.channel_counts),
            start_ns: self.start_ns.unwrap_or(0),
            end_ns: self.end_ns,
        };
        self.send(Job::Finish(summary))?;
        self.jobs = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Ok(()))) => self.rename_into_place(),
            Some(Ok(Err(source))) => Err(RecordError::Io {
                path: self.path.clone(),
                source,
            }),
            Some(Err(p)) => Err(RecordError::Io {
                path: self.path.clone(),
                source: std::io::Error::other(format!(
                    "the compressor thread panicked: {}",
                    crate::panic_message(&*p)
                )),
            }),
            None => Err(RecordError::Io {
                path: self.path.clone(),
                source: std::io::Error::other("the compressor thread had stopped"),
            }),
        }
    }
}
