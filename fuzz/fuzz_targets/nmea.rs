//! Any printable sentence body with a correct checksum reaches the NMEA decoders
//! (HDT, both PASHR layouts, $GYRO, $ACCEL, $PHASE, GGA, RMC, VTG of several talkers): they
//! never panic.
#![no_main]

mod sensor;

use libfuzzer_sys::fuzz_target;
use sensor::framing::{Frame, nmea_checksum};

const HEADS: [&str; 13] = [
    "$GPHDT,",
    "$HEHDT,",
    "$PASHR,",
    "$PASHR,HPR,",
    "$GYRO,",
    "$GPGGA,",
    "$GNGGA,",
    "$GPRMC,",
    "$GARMC,",
    "$GPVTG,",
    "$GLVTG,",
    "$ACCEL,",
    "$PHASE,",
];

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    if !text.bytes().all(|b| (0x20..0x7f).contains(&b) && b != b'$' && b != b'*') {
        return;
    }
    let body = format!("{}{text}", HEADS[usize::from(pick) % HEADS.len()]);
    let line = format!("{body}*{:02X}", nmea_checksum(&body.as_bytes()[1..]));
    let _ = sensor::decode::decode(&Frame::Nmea { body, line });
});
