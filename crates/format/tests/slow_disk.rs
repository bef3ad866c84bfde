//! A live writer on a disk that takes 1.5 s for each sync (the fail point `slow-disk`)
//! never makes its caller wait: while the disk is busy the open chunk grows, and every
//! message still reaches the file, in order.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_format::{Writer, WriterOptions};
use std::collections::BTreeMap;
use std::process::Command;
use std::time::{Duration, Instant};

const SCHEMA: (&str, &str) = ("test.Count", r#"{"type":"object"}"#);
/// Messages written: 40 s of log time at 100 Hz.
const N: u64 = 4000;
const TEST: &str = "a_live_writer_never_waits_for_a_slow_disk_and_keeps_every_message";

#[test]
fn a_live_writer_never_waits_for_a_slow_disk_and_keeps_every_message() {
    if std::env::var_os("GLASS_AHRS_FAIL_POINT").is_none() {
        // The fail point is read from the environment: this test runs again in a child
        // process of this binary (which holds this test alone) with it set.
        let out = Command::new(std::env::current_exe().unwrap())
            .args(["--exact", TEST, "--nocapture", "--test-threads", "1"])
            .env("GLASS_AHRS_FAIL_POINT", "slow-disk")
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out.status.success(), "{text}");
        assert!(text.contains("1 passed"), "the child ran no test: {text}");
        return;
    }
    let dir = std::env::temp_dir().join(format!("glass-slow-disk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("live.mcap");
    let mut w = Writer::create_with(&path, &BTreeMap::new(), WriterOptions::live()).unwrap();
    // 40 s of log time at 100 Hz: 80 half-second chunks, which would be 120 s of syncs if
    // the writer waited for each.
    let start = Instant::now();
    for i in 0..N {
        let body = format!(r#"{{"i":{i}}}"#);
        w.write_extra(i * 10_000_000, "/test/count", SCHEMA, body.as_bytes())
            .unwrap();
        // Twice a second of log time, as the live session's timer does.
        if i % 50 == 49 {
            w.sync_soon().unwrap();
        }
    }
    let writing = start.elapsed();
    assert!(
        writing < Duration::from_millis(1500),
        "the writes waited for the disk: {writing:?} for {N} messages"
    );
    w.finish().unwrap();

    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunks = summary.chunk_indexes.len();
    // Fewer, bigger chunks: the ones the disk was too busy for grew instead.
    assert!(chunks < 80, "{chunks} chunks");
    let mut next = 0u64;
    let mut reader = glass_format::Reader::open(&path).unwrap();
    for rec in &mut reader {
        let rec = rec.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&rec.raw.data).unwrap();
        assert_eq!(v["i"].as_u64(), Some(next));
        assert_eq!(rec.log_time_ns(), next * 10_000_000);
        next += 1;
    }
    assert_eq!(next, N);
    assert!(reader.take_warnings().is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}
