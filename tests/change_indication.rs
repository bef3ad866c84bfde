//! Change indication (PX4's `test/change_indication`): the bundled demo flight is re-fused
//! and its attitude output compared with the committed `tests/change_indication/demo.csv`.
//! Any numeric change fails; a change made on purpose is committed by running
//! `UPDATE_CHANGE_INDICATION=1 cargo test --release --test change_indication` and committing
//! the file with the change that caused it.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_ahrs::pass::fuse;
use glass_core::FilterOptions;
use glass_format::{Message, Reader};
use std::fmt::Write as _;
use std::path::Path;

/// FNV-1a, 64 bit: a stable digest of every output row, not only the ones in the file.
fn fnv1a(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn current() -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("demo-fused.mcap");
    let options = FilterOptions::default();
    fuse(
        &root.join("recordings/demo.mcap"),
        &out,
        &options,
        |w| panic!("{w}"),
        |_| {},
    )
    .unwrap();
    let mut rows = String::new();
    let mut digest = 0xcbf2_9ce4_8422_2325u64;
    let mut n = 0usize;
    for rec in Reader::open(&out).unwrap() {
        let rec = rec.unwrap();
        if let Ok(Some(Message::Attitude(a))) = rec.decode() {
            let row = format!(
                "{},{:.5},{:.5},{:.5},{:.7},{:.7},{:.7},{},{:.5},{:.5},{:.5}\n",
                rec.log_time_ns(),
                a.yaw_deg,
                a.pitch_deg,
                a.roll_deg,
                a.bias_p_dps,
                a.bias_q_dps,
                a.bias_r_dps,
                a.mode.as_str(),
                a.sigma_deg[0],
                a.sigma_deg[1],
                a.sigma_deg[2]
            );
            digest = fnv1a(digest, row.as_bytes());
            // Every 10th sample (2 Hz) in the file; all of them in the digest.
            if n.is_multiple_of(10) {
                rows.push_str(&row);
            }
            n += 1;
        }
    }
    let mut text = String::new();
    let _ = writeln!(
        text,
        "# glass-ahrs fuse recordings/demo.mcap: /ahrs/attitude every 10th of {n} samples; fnv1a64 of all rows {digest:016x}"
    );
    text.push_str(
        "log_time_ns,yaw_deg,pitch_deg,roll_deg,bias_p_dps,bias_q_dps,bias_r_dps,mode,sigma_yaw_deg,sigma_pitch_deg,sigma_roll_deg\n",
    );
    text.push_str(&rows);
    text
}

#[test]
fn demo_flight_output_is_unchanged() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/change_indication/demo.csv");
    let now = current();
    if std::env::var_os("UPDATE_CHANGE_INDICATION").is_some() {
        std::fs::write(&path, &now).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap();
    if committed == now {
        return;
    }
    let first = committed
        .lines()
        .zip(now.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b);
    match first {
        Some((line, (was, is))) => panic!(
            "the fused demo flight changed (line {}):\n  committed: {was}\n  now:       {is}\nIf the change is meant, run UPDATE_CHANGE_INDICATION=1 cargo test --release --test change_indication and commit tests/change_indication/demo.csv with it.",
            line + 1
        ),
        None => panic!(
            "the fused demo flight changed length: {} committed lines, {} now",
            committed.lines().count(),
            now.lines().count()
        ),
    }
}
