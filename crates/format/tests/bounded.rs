//! A corrupt length cannot make the reader allocate more than the file holds: a record
//! that claims 512 MiB with 1 KiB behind it, and a chunk whose header claims 512 MiB of
//! output from a few bytes of zstd, are read with a few MiB at most (measured by a counting
//! allocator around the system one), each with a warning.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_format::Reader;
use std::io::Cursor;
use std::path::Path;
use std::sync::atomic::Ordering;

mod common;
use common::{NOW, PEAK};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";
const CLAIM: u64 = 512 << 20;

fn record(op: u8, body: &[u8], claimed: Option<u64>) -> Vec<u8> {
    let mut r = vec![op];
    r.extend_from_slice(&claimed.unwrap_or(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

/// Reads `bytes` to the end; the peak of memory allocated meanwhile, and the warnings.
fn read(bytes: Vec<u8>) -> (usize, Vec<String>) {
    let base = NOW.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let mut reader = Reader::new(Path::new("corrupt.mcap"), Cursor::new(bytes));
    for item in reader.by_ref() {
        let _ = item;
    }
    let warnings = reader.take_warnings();
    (PEAK.load(Ordering::Relaxed) - base, warnings)
}

#[test]
fn corrupt_lengths_cost_no_more_memory_than_the_file_holds() {
    // A chunk record that claims 512 MiB, with 1 KiB behind it.
    let mut file = MAGIC.to_vec();
    let mut chunk = record(0x06, &[0u8; 1024], Some(CLAIM));
    chunk.truncate(9 + 1024);
    file.extend(chunk);
    let (peak, warnings) = read(file);
    assert!(peak < 4 << 20, "peak {peak} bytes");
    assert!(
        warnings.iter().any(|w| w.contains("cut off")),
        "{warnings:?}"
    );

    // A complete chunk whose header claims 512 MiB uncompressed from a few bytes of zstd.
    let inner = zstd::bulk::compress(&[0u8; 4096], 3).unwrap();
    let mut body = Vec::new();
    body.extend_from_slice(&0u64.to_le_bytes()); // message start time
    body.extend_from_slice(&0u64.to_le_bytes()); // message end time
    body.extend_from_slice(&CLAIM.to_le_bytes()); // uncompressed size
    body.extend_from_slice(&0u32.to_le_bytes()); // uncompressed CRC (none)
    body.extend_from_slice(&4u32.to_le_bytes());
    body.extend_from_slice(b"zstd");
    body.extend_from_slice(&(inner.len() as u64).to_le_bytes());
    body.extend_from_slice(&inner);
    let mut file = MAGIC.to_vec();
    file.extend(record(0x06, &body, None));
    let (peak, warnings) = read(file);
    assert!(peak < 4 << 20, "peak {peak} bytes");
    assert!(warnings.iter().any(|w| w.contains("chunk")), "{warnings:?}");
}
