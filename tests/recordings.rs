//! Recordings that are damaged, cut off or wrong: each gives a clear warning naming the
//! file, topic and offset, and every valid message around the damage is still read.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use glass_ahrs::simulate::write_simulation_with;
use glass_format::{GyroMsg, Message, Reader, RecordError, Topic, Writer, WriterOptions};
use glass_sim::rng::Rng;
use glass_sim::{Scenario, SimOptions};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A taxi run in 32 KiB chunks (dozens of them).
fn chunked(path: PathBuf) -> PathBuf {
    let options = WriterOptions {
        chunk_bytes: 32 * 1024,
        live_chunk_ns: None,
    };
    write_simulation_with(&SimOptions::new(Scenario::Taxi, 1), &path, options).unwrap();
    path
}

struct Read {
    /// Messages per chunk offset.
    per_chunk: BTreeMap<u64, usize>,
    /// Messages per topic.
    per_topic: BTreeMap<String, usize>,
    total: usize,
    last_time_ns: u64,
    warnings: Vec<String>,
}

fn read_all(path: &Path) -> Result<Read, RecordError> {
    let mut reader = Reader::open(path)?;
    let mut per_chunk = BTreeMap::new();
    let mut per_topic = BTreeMap::new();
    let mut total = 0;
    let mut last_time_ns = 0;
    let mut warnings = Vec::new();
    while let Some(item) = reader.next() {
        let rec = item?;
        *per_chunk.entry(rec.offset).or_insert(0) += 1;
        *per_topic.entry(rec.topic_name().to_owned()).or_insert(0) += 1;
        total += 1;
        last_time_ns = last_time_ns.max(rec.log_time_ns());
        warnings.extend(reader.take_warnings());
    }
    warnings.extend(reader.take_warnings());
    Ok(Read {
        per_chunk,
        per_topic,
        total,
        last_time_ns,
        warnings,
    })
}

#[test]
fn a_clean_recording_reads_whole_and_quietly() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let path = chunked(tmp("clean.mcap"));
    let r = read_all(&path).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert!(r.per_chunk.len() > 20, "{} chunks", r.per_chunk.len());
    // taxi: 245 s of gyro + accel at 20 Hz, truth at 10 Hz, GPS attitude at 2 Hz, GPS fix
    // at 5 Hz with a Foxglove location beside each that has a position (all but the
    // receiver's dropouts').
    let n = |topic: &str| r.per_topic.get(topic).copied().unwrap_or(0);
    for (topic, count) in [
        ("/imu/gyro", 4900),
        ("/imu/accel", 4900),
        ("/truth/attitude", 2450),
        ("/gps/attitude", 490),
        ("/gps/fix", 1225),
    ] {
        assert_eq!(n(topic), count, "{topic}");
    }
    let locations = n("/gps/location");
    assert!((1150..=1225).contains(&locations), "{locations} locations");
    assert_eq!(r.total, 4900 * 2 + 2450 + 490 + 1225 + locations);
    assert_eq!(r.per_topic.len(), 6, "{:?}", r.per_topic);
}

#[test]
fn a_corrupted_chunk_is_skipped_and_named() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let path = chunked(tmp("crc.mcap"));
    let clean = read_all(&path).unwrap();
    let (&victim, &lost) = clean.per_chunk.iter().nth(5).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    // Flip bits well inside the chunk's compressed records.
    let at = usize::try_from(victim).unwrap() + 200;
    bytes[at] ^= 0x5a;
    bytes[at + 1] ^= 0xa5;
    let bad = tmp("crc-bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let r = read_all(&bad).unwrap();
    assert_eq!(r.total, clean.total - lost);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    let w = &r.warnings[0];
    assert!(w.contains("crc-bad.mcap"), "{w}");
    assert!(w.contains(&format!("chunk at byte {victim}")), "{w}");
    assert!(w.contains("CRC") || w.contains("decompressed"), "{w}");
}

#[test]
fn a_truncated_recording_reads_up_to_its_last_complete_chunk() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let path = chunked(tmp("cut.mcap"));
    let clean = read_all(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = bytes.len() * 6 / 10;
    let offsets: Vec<u64> = clean.per_chunk.keys().copied().collect();
    // A chunk survives when the next one starts before the cut.
    let expected: usize = offsets
        .windows(2)
        .filter(|w| w[1] <= cut as u64)
        .map(|w| clean.per_chunk[&w[0]])
        .sum();
    let bad = tmp("cut-bad.mcap");
    std::fs::write(&bad, &bytes[..cut]).unwrap();
    let r = read_all(&bad).unwrap();
    assert_eq!(r.total, expected);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(r.warnings[0].contains("cut off"), "{}", r.warnings[0]);
    assert!(r.warnings[0].contains("is lost"), "{}", r.warnings[0]);
}

#[test]
fn a_live_recording_killed_mid_write_loses_at_most_a_second() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let path = tmp("live.mcap");
    let mut w = Writer::create_with(&path, &BTreeMap::new(), WriterOptions::live()).unwrap();
    // Written at the pace of a live session (the writer hands chunks to the disk without
    // waiting for it, so a crash also loses what the disk has not yet taken: in real time,
    // the few milliseconds of a write).
    let period_ns = 50_000_000u64;
    let n = 80u64; // 4 s
    let start = std::time::Instant::now();
    for k in 1..=n {
        let msg = Message::Gyro(GyroMsg {
            p_dps: 0.1,
            q_dps: -0.2,
            r_dps: 0.3,
        });
        let due = std::time::Duration::from_nanos(k * period_ns);
        std::thread::sleep(due.saturating_sub(start.elapsed()));
        w.write(k * period_ns, &msg).unwrap();
    }
    // The power goes: the file on disk is whatever the writer had written.
    let snapshot = tmp("live-crashed.mcap");
    std::fs::copy(&path, &snapshot).unwrap();
    std::mem::forget(w);
    let r = read_all(&snapshot).unwrap();
    let lost_secs = (n * period_ns - r.last_time_ns) as f64 * 1e-9;
    assert!(lost_secs <= 1.0, "lost {lost_secs} s");
    assert!(r.total as u64 >= n - 20);
    assert_eq!(r.warnings.len(), 1);
    assert!(
        r.warnings[0].contains("was not closed"),
        "{}",
        r.warnings[0]
    );
}

#[test]
fn not_an_mcap_file_is_one_clear_error() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let path = tmp("text.mcap");
    std::fs::write(&path, b"hello, I am not a recording").unwrap();
    let err = read_all(&path).err().unwrap();
    assert!(matches!(err, RecordError::NotMcap { .. }));
    let text = err.to_string();
    assert!(
        text.contains("text.mcap") && text.contains("MCAP magic"),
        "{text}"
    );
    // Too short for the magic, and empty.
    for bytes in [&b"\x89MC"[..], &b""[..]] {
        std::fs::write(&path, bytes).unwrap();
        assert!(matches!(read_all(&path), Err(RecordError::NotMcap { .. })));
    }
}

/// A recording written with the mcap crate directly, so that bodies can be anything.
fn raw_recording(path: &Path, gyro: &[(u64, &str)]) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().create(file).unwrap();
    let schema = w
        .add_schema(
            Topic::Gyro.schema_name(),
            "jsonschema",
            Topic::Gyro.schema().as_bytes(),
        )
        .unwrap();
    let channel = w
        .add_channel(schema, "/imu/gyro", "json", &BTreeMap::new())
        .unwrap();
    for (i, (t, body)) in gyro.iter().enumerate() {
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: u32::try_from(i).unwrap(),
                log_time: *t,
                publish_time: *t,
            },
            body.as_bytes(),
        )
        .unwrap();
    }
    w.finish().unwrap();
}

fn fuse(input: &Path, output: &Path) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
        .arg("fuse")
        .arg(input)
        .arg("-o")
        .arg(output)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn attitude_count(path: &Path) -> usize {
    Reader::open(path)
        .unwrap()
        .filter(|r| r.as_ref().unwrap().topic_name() == "/ahrs/attitude")
        .count()
}

#[test]
fn bad_messages_are_named_and_the_rest_is_used() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let good = r#"{"p_dps":0.1,"q_dps":0.2,"r_dps":0.3}"#;
    let mut gyro: Vec<(u64, &str)> = (1..=100).map(|k| (k * 50_000_000, good)).collect();
    gyro.push((5_050_000_000, r#"{"p_dps":"fast","q_dps":0.2,"r_dps":0.3}"#));
    gyro.push((5_100_000_000, r#"{"p_dps":1e999,"q_dps":0.2,"r_dps":0.3}"#));
    gyro.push((5_150_000_000, r#"{"q_dps":0.2,"r_dps":0.3}"#));
    gyro.extend((104..=200).map(|k| (k * 50_000_000, good)));
    let input = tmp("bad-bodies.mcap");
    raw_recording(&input, &gyro);
    let output = tmp("bad-bodies-fused.mcap");
    let (ok, stderr) = fuse(&input, &output);
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("bad-bodies.mcap") && stderr.contains("/imu/gyro"),
        "{stderr}"
    );
    assert!(stderr.contains("at byte"), "{stderr}");
    assert!(
        stderr.contains("3 undecodable /imu/gyro messages"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"));
    // Every good gyro sample still made an attitude; the bad ones were kept, not used.
    assert_eq!(attitude_count(&output), 197);
    let copied = Reader::open(&output)
        .unwrap()
        .filter(|r| r.as_ref().unwrap().topic_name() == "/imu/gyro")
        .count();
    assert_eq!(copied, 200);
}

#[test]
fn time_going_backwards_is_reported_and_not_fused() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let good = r#"{"p_dps":0.1,"q_dps":0.2,"r_dps":0.3}"#;
    let mut gyro: Vec<(u64, &str)> = (1..=100).map(|k| (k * 50_000_000, good)).collect();
    gyro.push((2_000_000_000, good)); // back to 2 s after 5 s
    gyro.extend((101..=120).map(|k| (k * 50_000_000, good)));
    let input = tmp("backwards.mcap");
    raw_recording(&input, &gyro);
    let r = read_all(&input).unwrap();
    assert_eq!(r.total, 121);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(
        r.warnings[0].contains("time goes backwards on /imu/gyro"),
        "{}",
        r.warnings[0]
    );
    let output = tmp("backwards-fused.mcap");
    let (ok, stderr) = fuse(&input, &output);
    assert!(ok && stderr.contains("1 out of order"), "{stderr}");
}

#[test]
fn no_damage_makes_the_reader_panic() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    let path = chunked(tmp("fuzz.mcap"));
    let original = std::fs::read(&path).unwrap();
    let mut rng = Rng::new(5);
    let bad = tmp("fuzz-bad.mcap");
    let mut offsets_seen = BTreeSet::new();
    for round in 0..150 {
        let mut bytes = original.clone();
        let n = bytes.len();
        match round % 3 {
            0 => {
                for _ in 0..4 {
                    let at = (rng.uniform() * n as f64) as usize % n;
                    bytes[at] = (rng.next_u64() & 0xff) as u8;
                }
            }
            1 => bytes.truncate((rng.uniform() * n as f64) as usize),
            _ => {
                let at = (rng.uniform() * n as f64) as usize % n;
                let len = ((rng.uniform() * 64.0) as usize).min(n - at);
                let piece = bytes[at..at + len].to_vec();
                bytes.splice(at..at, piece);
            }
        }
        std::fs::write(&bad, &bytes).unwrap();
        // Whatever happens, it is a result or a warning, never a panic.
        if let Ok(r) = read_all(&bad) {
            offsets_seen.insert(r.total);
        }
    }
    assert!(offsets_seen.len() > 10, "the damage did vary what was read");
}

#[test]
fn the_mcap_crates_own_reader_agrees_with_our_writer() {
    let scratch = common::scratch();
    let tmp = |name: &str| scratch.path().join(name);
    // An independent reader of our files: the mcap crate's, over the whole file and its
    // summary (chunk indexes, statistics), with CRCs checked.
    let path = chunked(tmp("crate-reader.mcap"));
    let bytes = std::fs::read(&path).unwrap();
    let ours = read_all(&path).unwrap();
    let mut n = 0;
    let mut topics = BTreeSet::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        topics.insert(msg.channel.topic.clone());
        n += 1;
    }
    assert_eq!(n, ours.total);
    assert_eq!(topics.len(), ours.per_topic.len());
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.chunk_indexes.len(), ours.per_chunk.len());
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count as usize, ours.total);
    assert_eq!(stats.chunk_count as usize, ours.per_chunk.len());
    // Chunk indexes point at the chunks our reader found, in order.
    let offsets: Vec<u64> = summary
        .chunk_indexes
        .iter()
        .map(|c| c.chunk_start_offset)
        .collect();
    assert_eq!(offsets, ours.per_chunk.keys().copied().collect::<Vec<_>>());
}
