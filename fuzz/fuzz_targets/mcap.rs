//! Any bytes as a recording: the reader never panics, reads every record it returns to the
//! end, and every message decodes or is refused with an error. (Its memory is bounded by
//! what the file holds: crates/format/tests/bounded.rs measures that.)
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::io::Cursor;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let mut reader = glass_format::Reader::new(Path::new("fuzz.mcap"), Cursor::new(data));
    for rec in reader.by_ref().flatten() {
        let _ = rec.decode();
        let _ = glass_format::convert::recorded_profile(&rec);
    }
    for w in reader.take_warnings() {
        assert!(w.starts_with("fuzz.mcap: "), "{w}");
    }
});
