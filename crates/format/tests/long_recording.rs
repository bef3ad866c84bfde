//! A recording of any length is written in the same memory: the writer keeps no chunk
//! index while it writes (it held 48 bytes a chunk, about 0.6 MB an hour of live
//! recording) but reads the indexes back from the file at `finish`. 200 000 chunks (about
//! 16 hours of a live recording's half-second chunks) are written in the memory of 2 000,
//! and the summary the `mcap` crate reads back indexes every one of them.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_format::{Writer, WriterOptions};
use std::collections::BTreeMap;
use std::sync::atomic::Ordering;

mod common;
use common::{NOW, PEAK};

const SCHEMA: (&str, &str) = ("test.Count", r#"{"type":"object"}"#);

fn write_chunks(w: &mut Writer, from: u64, to: u64) {
    for i in from..to {
        let body = format!(r#"{{"i":{i}}}"#);
        w.write_extra(i * 500_000_000, "/test/count", SCHEMA, body.as_bytes())
            .unwrap();
    }
    // Wait until the compressor has written every chunk sent so far.
    w.flush().unwrap();
}

#[test]
fn a_long_recording_is_written_in_the_memory_of_a_short_one_and_indexed_whole() {
    const CHUNKS: u64 = 200_000;
    let dir = std::env::temp_dir().join(format!("glass-long-recording-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("long.mcap");
    // One message a chunk.
    let options = WriterOptions {
        chunk_bytes: 1,
        live_chunk_ns: None,
    };
    let mut w = Writer::create_with(&path, &BTreeMap::new(), options).unwrap();
    write_chunks(&mut w, 0, 2_000);
    let short = NOW.load(Ordering::Relaxed);
    write_chunks(&mut w, 2_000, CHUNKS);
    let long = NOW.load(Ordering::Relaxed);
    let grown = long.saturating_sub(short);
    // 198 000 more chunks: 9.5 MB of index at 48 bytes each, had the writer kept it.
    assert!(
        grown < 256 << 10,
        "memory grew by {grown} bytes over 198 000 chunks"
    );

    PEAK.store(long, Ordering::Relaxed);
    w.finish().unwrap();
    let finish_peak = PEAK.load(Ordering::Relaxed).saturating_sub(long);
    assert!(
        finish_peak < 1 << 20,
        "finish took {finish_peak} bytes more"
    );

    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.chunk_indexes.len() as u64, CHUNKS);
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(u64::from(stats.chunk_count), CHUNKS);
    assert_eq!(stats.message_count, CHUNKS);
    // Each index points at its own chunk, whose message is the one written there.
    for (i, c) in summary.chunk_indexes.iter().enumerate() {
        let at = usize::try_from(c.chunk_start_offset).unwrap();
        let field = |k: usize| u64::from_le_bytes(bytes[at + k..at + k + 8].try_into().unwrap());
        assert_eq!(bytes[at], 0x06, "chunk {i}");
        assert_eq!(field(1) + 9, c.chunk_length, "chunk {i}");
        assert_eq!(field(9), i as u64 * 500_000_000, "chunk {i}");
        assert_eq!(c.message_start_time, field(9), "chunk {i}");
        let compressed = usize::try_from(c.compressed_size).unwrap();
        let data_at = at + 9 + c.chunk_length as usize - 9 - compressed;
        let records = zstd::bulk::decompress(
            &bytes[data_at..data_at + compressed],
            usize::try_from(c.uncompressed_size).unwrap(),
        )
        .unwrap();
        let body = format!(r#"{{"i":{i}}}"#);
        assert!(records.ends_with(body.as_bytes()), "chunk {i}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
