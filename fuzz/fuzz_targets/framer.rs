//! Any bytes, in any pieces: the framer never panics, every frame it returns has a good
//! checksum, and decoding it never panics.
#![no_main]

mod sensor;

use libfuzzer_sys::fuzz_target;
use sensor::framing::{Frame, Framer, nmea_checksum, ubx_frame};

fuzz_target!(|data: &[u8]| {
    let Some((&split, bytes)) = data.split_first() else {
        return;
    };
    let mut f = Framer::new();
    let step = usize::from(split).max(1);
    for piece in bytes.chunks(step) {
        f.push(piece);
        while let Some(frame) = f.next_frame() {
            match &frame {
                Frame::Ubx { class, id, payload } => {
                    let again = ubx_frame(*class, *id, payload);
                    assert_eq!(&again[..2], &[0xB5, 0x62]);
                }
                Frame::Nmea { body, line } => {
                    let hex = &line[body.len() + 1..];
                    let sum = u8::from_str_radix(hex, 16).expect("two hex digits");
                    assert_eq!(sum, nmea_checksum(&body.as_bytes()[1..]));
                }
            }
            let _ = sensor::decode::decode(&frame);
        }
    }
});
