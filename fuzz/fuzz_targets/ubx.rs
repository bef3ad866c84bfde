//! Any payload of the UBX messages decoded (NAV-ATT, NAV-RELPOSNED, ESF-RAW, NAV-PVT) or of any other
//! class and id: the decoder, and the `ublox` crate under it, never panic.
#![no_main]

mod sensor;

use libfuzzer_sys::fuzz_target;
use sensor::framing::Frame;

const KNOWN: [(u8, u8); 4] = [(0x01, 0x05), (0x01, 0x3C), (0x10, 0x03), (0x01, 0x07)];

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let (class, id, payload) = match KNOWN.get(usize::from(pick)) {
        Some(&(c, i)) => (c, i, rest),
        None if rest.len() >= 2 => (rest[0], rest[1], &rest[2..]),
        None => return,
    };
    let _ = sensor::decode::decode(&Frame::Ubx {
        class,
        id,
        payload: payload.to_vec(),
    });
});
