//! GDL90 for EFB apps (the FAA's GDL 90 Data Interface Specification, 560-1058-00 Rev A,
//! §2.2): the frame and its check, and the messages. The first part of the issue "GPS fix
//! and GDL90": framing, the FCS (checked against the ICD's own example), the Heartbeat,
//! ForeFlight's ID and AHRS messages and the Stratux/Levil AHRS; Ownship, Geometric
//! Altitude and the UDP sender are still to come (docs/gdl90.md).
//!
//! A frame is `0x7E`, the message, its FCS (LSB first), `0x7E`; inside, every `0x7D` and
//! `0x7E` (the FCS's bytes too) is sent as `0x7D` then the byte XOR `0x20`. The FCS is the
//! ICD's table-driven CRC-16 (polynomial 0x1021, initial 0, no reflection, no final XOR):
//! not CRC-16/XMODEM's bit order on the wire.

/// The ICD's CRC table: entry `i` is the CRC of byte `i` alone (§2.2.3).
const CRC_TABLE: [u16; 256] = {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = (crc << 1) ^ if crc & 0x8000 != 0 { 0x1021 } else { 0 };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
};

/// The frame's flag byte.
pub const FLAG: u8 = 0x7E;
/// The control-escape byte.
pub const ESCAPE: u8 = 0x7D;

/// The FCS of a clear message (its ID byte and data), as the ICD computes it.
#[must_use]
pub fn fcs(message: &[u8]) -> u16 {
    message.iter().fold(0u16, |crc, &b| {
        CRC_TABLE[usize::from(crc >> 8)] ^ (crc << 8) ^ u16::from(b)
    })
}

/// Appends `message` framed: flag, the message and its FCS (LSB first) with `0x7D` and
/// `0x7E` escaped, flag.
pub fn frame_into(out: &mut Vec<u8>, message: &[u8]) {
    let crc = fcs(message);
    out.push(FLAG);
    for &b in message.iter().chain(&crc.to_le_bytes()) {
        if b == FLAG || b == ESCAPE {
            out.extend_from_slice(&[ESCAPE, b ^ 0x20]);
        } else {
            out.push(b);
        }
    }
    out.push(FLAG);
}

/// `message` framed (see [`frame_into`]).
#[must_use]
pub fn frame(message: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(message.len() * 2 + 6);
    frame_into(&mut out, message);
    out
}

/// Why a frame does not give a message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Not between two flags.
    #[error("a GDL90 frame starts and ends with 0x7E")]
    Flags,
    /// An escape at the end, or before a byte that was never escaped.
    #[error("a GDL90 frame has a bad escape at byte {0}")]
    Escape(usize),
    /// Fewer than a message ID and an FCS.
    #[error("a GDL90 frame of {0} bytes is too short")]
    Short(usize),
    /// The FCS does not match.
    #[error("GDL90 FCS {found:#06x} where the message gives {computed:#06x}")]
    Fcs {
        /// Sent.
        found: u16,
        /// Computed from the message.
        computed: u16,
    },
}

/// The clear message of one frame (flag to flag), its FCS checked: what a receiver does;
/// the tests read our frames back with it.
///
/// # Errors
/// [`FrameError`] saying what is wrong.
pub fn unframe(frame: &[u8]) -> Result<Vec<u8>, FrameError> {
    let [FLAG, inner @ .., FLAG] = frame else {
        return Err(FrameError::Flags);
    };
    let mut clear = Vec::with_capacity(inner.len());
    let mut bytes = inner.iter().enumerate();
    while let Some((i, &b)) = bytes.next() {
        match b {
            ESCAPE => match bytes.next() {
                Some((_, &e)) if e == FLAG ^ 0x20 || e == ESCAPE ^ 0x20 => clear.push(e ^ 0x20),
                _ => return Err(FrameError::Escape(i + 1)),
            },
            FLAG => return Err(FrameError::Flags),
            b => clear.push(b),
        }
    }
    if clear.len() < 3 {
        return Err(FrameError::Short(clear.len()));
    }
    let (message, sent) = clear.split_at(clear.len() - 2);
    let found = u16::from_le_bytes([sent[0], sent[1]]);
    let computed = fcs(message);
    if found != computed {
        return Err(FrameError::Fcs { found, computed });
    }
    Ok(message.to_vec())
}

/// The Heartbeat (message ID 0, §3.1), 7 bytes: status byte 1 with bit 7 "GPS position
/// valid" and bit 0 "UAT initialized" (the ICD's meaning for a device that is running),
/// status byte 2 with bit 7 the timestamp's 17th bit and bit 0 "UTC OK", the timestamp
/// (seconds since 0000Z, 17 bits, LSB first), and no uplink or basic messages counted.
#[must_use]
pub fn heartbeat(gps_valid: bool, utc_seconds_of_day: Option<u32>) -> [u8; 7] {
    let secs = utc_seconds_of_day.map_or(0, |s| s % 86_400);
    let status1 = 0x01 | if gps_valid { 0x80 } else { 0 };
    let status2 =
        u8::from(utc_seconds_of_day.is_some()) | if secs & 0x1_0000 != 0 { 0x80 } else { 0 };
    let [lo, hi, ..] = secs.to_le_bytes();
    [0x00, status1, status2, lo, hi, 0x00, 0x00]
}

/// What the AHRS messages carry; `None` goes out as the message's "invalid" value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AhrsValues {
    /// Roll, ° (positive right wing down).
    pub roll_deg: Option<f64>,
    /// Pitch, ° (positive nose up).
    pub pitch_deg: Option<f64>,
    /// True heading, [0, 360) °.
    pub heading_true_deg: Option<f64>,
    /// The ball's deflection, ° (positive: the ball to the right, lateral specific force).
    pub slip_deg: Option<f64>,
    /// Turn rate, °/s (positive right).
    pub turn_rate_dps: Option<f64>,
    /// Normal load factor, g.
    pub load_g: Option<f64>,
}

/// The "invalid" value of the AHRS messages' signed fields.
pub const INVALID_I16: u16 = 0x7FFF;

/// `x` in tenths, big-endian, or [`INVALID_I16`] when `x` is missing, not finite or
/// outside `±limit`.
fn tenths(x: Option<f64>, limit: f64) -> [u8; 2] {
    match x {
        Some(v) if v.is_finite() && v.abs() <= limit => ((v * 10.0).round() as i16).to_be_bytes(),
        _ => INVALID_I16.to_be_bytes(),
    }
}

/// The heading in tenths of a degree, `0..=3599` (north is 0); `None` when it is not a
/// number.
fn heading_tenths(h: Option<f64>) -> Option<u16> {
    h.filter(|v| v.is_finite())
        .map(|v| (v.rem_euclid(360.0) * 10.0).round() as u16 % 3600)
}

/// ForeFlight's AHRS message (ID 0x65, sub-ID 1; ForeFlight's GDL 90 Extended
/// Specification), 12 bytes: roll and pitch in 0.1° (0x7FFF invalid), the true heading in
/// 0.1° with bit 15 clear (0xFFFF invalid), and no air data: IAS and TAS 0xFFFF.
#[must_use]
pub fn foreflight_ahrs(a: &AhrsValues) -> [u8; 12] {
    let mut m = [0u8; 12];
    m[0] = 0x65;
    m[1] = 0x01;
    m[2..4].copy_from_slice(&tenths(a.roll_deg, 180.0));
    m[4..6].copy_from_slice(&tenths(a.pitch_deg, 90.0));
    // Bit 15 clear: a true heading; 0xFFFF, ForeFlight's invalid.
    m[6..8].copy_from_slice(
        &heading_tenths(a.heading_true_deg)
            .unwrap_or(0xFFFF)
            .to_be_bytes(),
    );
    m[8..12].copy_from_slice(&[0xFF; 4]);
    m
}

/// The Stratux/Levil AHRS message (0x4C 0x45 0x01 0x01, what Garmin Pilot and AvareX
/// read), 24 bytes, big-endian signed tenths: roll, pitch, heading, slip, turn rate, load
/// factor; then indicated airspeed, pressure altitude and vertical speed, which the box
/// has no air data for, and a reserved word: all 0x7FFF.
#[must_use]
pub fn stratux_ahrs(a: &AhrsValues) -> [u8; 24] {
    let mut m = [0u8; 24];
    m[..4].copy_from_slice(&[0x4C, 0x45, 0x01, 0x01]);
    m[4..6].copy_from_slice(&tenths(a.roll_deg, 180.0));
    m[6..8].copy_from_slice(&tenths(a.pitch_deg, 90.0));
    let heading = heading_tenths(a.heading_true_deg).unwrap_or(INVALID_I16);
    m[8..10].copy_from_slice(&heading.to_be_bytes());
    m[10..12].copy_from_slice(&tenths(a.slip_deg, 90.0));
    m[12..14].copy_from_slice(&tenths(a.turn_rate_dps, 3000.0));
    m[14..16].copy_from_slice(&tenths(a.load_g, 30.0));
    for field in m[16..24].chunks_mut(2) {
        field.copy_from_slice(&INVALID_I16.to_be_bytes());
    }
    m
}

/// ForeFlight's ID message (ID 0x65, sub-ID 0), 39 bytes: version 1, no serial number
/// (all ones), the device's name (8 bytes) and long name (16 bytes), NUL-padded and cut at a
/// character boundary, and its capabilities (bit 0: geometric altitude is above MSL, 1; or
/// the WGS-84 ellipsoid, 0).
#[must_use]
pub fn foreflight_id(name: &str, long_name: &str, altitude_msl: bool) -> [u8; 39] {
    let mut m = [0u8; 39];
    m[0] = 0x65;
    m[1] = 0x00;
    m[2] = 0x01;
    m[3..11].copy_from_slice(&[0xFF; 8]);
    let put = |dst: &mut [u8], text: &str| {
        let mut end = text.len().min(dst.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        dst[..end].copy_from_slice(&text.as_bytes()[..end]);
    };
    put(&mut m[11..19], name);
    put(&mut m[19..35], long_name);
    m[35..39].copy_from_slice(&u32::from(altitude_msl).to_be_bytes());
    m
}

/// One Ownship (ID 10) or Traffic (ID 20) report's fields (§3.4, §3.5.1); `None` goes out
/// as the field's "no data" value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    /// Participant address, 24 bits.
    pub address: u32,
    /// Latitude and longitude, °.
    pub lat_lon_deg: Option<[f64; 2]>,
    /// Pressure altitude, ft (0xFFF without one: the box has no barometer).
    pub pressure_alt_ft: Option<f64>,
    /// Airborne (else on the ground).
    pub airborne: bool,
    /// Navigation integrity and accuracy categories, 0 (unknown) to 11.
    pub nic: u8,
    /// See `nic`.
    pub nacp: u8,
    /// Ground speed, kt.
    pub ground_speed_kt: Option<f64>,
    /// Vertical velocity, ft/min, positive up.
    pub vertical_fpm: Option<f64>,
    /// True track, °.
    pub track_deg: Option<f64>,
    /// Emitter category (1: light aircraft).
    pub emitter: u8,
    /// Call sign, up to 8 characters of A–Z, 0–9 and space.
    pub call_sign: [u8; 8],
}

/// The address of a report that is GPS telemetry only, not an ADS-B participant.
pub const GPS_TELEMETRY_ADDRESS: u32 = 0x00F0_0000;

/// A latitude or longitude as the ICD's 24-bit signed fraction of a half circle, cut toward
/// zero as the ICD's own example (§3.5.4) and Stratux do.
fn angle24(deg: f64) -> [u8; 3] {
    let v = (deg / 180.0 * f64::from(1u32 << 23)).trunc() as i32;
    let [_, a, b, c] = (v.cast_unsigned() & 0xFF_FFFF).to_be_bytes();
    [a, b, c]
}

/// An Ownship or Traffic report (`id` 10 or 20), 28 bytes.
#[must_use]
pub fn report(id: u8, r: &Report) -> [u8; 28] {
    let mut m = [0u8; 28];
    m[0] = id;
    // Traffic alert status 0, address type 0 (ADS-B with an ICAO address).
    m[1] = 0x00;
    m[2..5].copy_from_slice(&r.address.to_be_bytes()[1..]);
    if let Some([lat, lon]) = r.lat_lon_deg.filter(|p| p.iter().all(|x| x.is_finite())) {
        m[5..8].copy_from_slice(&angle24(lat));
        m[8..11].copy_from_slice(&angle24(lon));
    }
    // Altitude: 25 ft steps from −1000 ft, 0xFFF invalid; then the misc nibble: airborne,
    // report updated, track type (01 true track, 00 none).
    let alt = r
        .pressure_alt_ft
        .filter(|a| a.is_finite())
        .map_or(0xFFF, |a| {
            ((a + 1000.0) / 25.0).round().clamp(0.0, 4094.0) as u16
        });
    let track = r.track_deg.filter(|t| t.is_finite());
    let misc = (u8::from(r.airborne) << 3) | u8::from(track.is_some());
    m[11] = (alt >> 4) as u8;
    m[12] = (((alt & 0xF) as u8) << 4) | misc;
    m[13] = (r.nic.min(15) << 4) | r.nacp.min(15);
    // Horizontal velocity, kt (0xFFF none); vertical, signed 64 ft/min steps (0x800 none).
    let h = r
        .ground_speed_kt
        .filter(|v| v.is_finite())
        .map_or(0xFFF, |v| v.round().clamp(0.0, 4094.0) as u16);
    let v = r.vertical_fpm.filter(|v| v.is_finite()).map_or(0x800, |v| {
        ((v / 64.0).round().clamp(-510.0, 510.0) as i16).cast_unsigned() & 0xFFF
    });
    m[14] = (h >> 4) as u8;
    m[15] = (((h & 0xF) as u8) << 4) | ((v >> 8) as u8 & 0xF);
    m[16] = (v & 0xFF) as u8;
    m[17] = track.map_or(0, |t| {
        ((t.rem_euclid(360.0) * 256.0 / 360.0).round() as u16 % 256) as u8
    });
    m[18] = r.emitter;
    m[19..27].copy_from_slice(&r.call_sign);
    m[27] = 0x00;
    m
}

/// The Geometric Altitude message (ID 11, §3.8), 5 bytes: altitude in 5 ft steps, signed,
/// and the vertical figure of merit in metres (0x7FFF unknown), no vertical warning.
#[must_use]
pub fn geo_altitude(alt_ft: f64, vfom_m: Option<f64>) -> [u8; 5] {
    let a = (alt_ft / 5.0).round().clamp(-32768.0, 32767.0) as i16;
    let f = vfom_m
        .filter(|v| v.is_finite() && *v >= 0.0)
        .map_or(0x7FFF, |v| (v.round() as u16).min(0x7FFE));
    let [a0, a1] = a.to_be_bytes();
    let [f0, f1] = f.to_be_bytes();
    [11, a0, a1, f0, f1]
}

/// NIC and NACp (0 to 11) for a position whose 95 % horizontal error is `epu_m`; `(0, 0)`
/// (unknown) without one. The bounds are the ADS-B categories' (DO-260B): NACp's on the
/// estimated position uncertainty, NIC's on the containment radius, for which the same
/// 95 % error stands in (a receiver's integrity bound is not in NMEA or NAV-PVT).
#[must_use]
pub fn nic_nacp(epu_m: Option<f64>) -> (u8, u8) {
    const NACP_M: [f64; 11] = [
        18_520.0, 7_408.0, 3_704.0, 1_852.0, 926.0, 555.6, 185.2, 92.6, 30.0, 10.0, 3.0,
    ];
    const NIC_M: [f64; 11] = [
        37_040.0, 14_816.0, 7_408.0, 3_704.0, 1_852.0, 1_111.2, 370.4, 185.2, 75.0, 25.0, 7.5,
    ];
    let Some(e) = epu_m.filter(|e| e.is_finite() && *e >= 0.0) else {
        return (0, 0);
    };
    let category = |bounds: &[f64; 11]| bounds.iter().filter(|b| e < **b).count() as u8;
    (category(&NIC_M), category(&NACP_M))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ICD's own example Heartbeat: `00 81 41 DB D0 08 02`, FCS 0x8BB3, sent `B3 8B`.
    #[test]
    fn the_icd_heartbeat_has_its_fcs_and_frame() {
        let msg = [0x00, 0x81, 0x41, 0xDB, 0xD0, 0x08, 0x02];
        assert_eq!(fcs(&msg), 0x8BB3);
        assert_eq!(
            frame(&msg),
            [
                0x7E, 0x00, 0x81, 0x41, 0xDB, 0xD0, 0x08, 0x02, 0xB3, 0x8B, 0x7E
            ]
        );
        assert_eq!(unframe(&frame(&msg)).unwrap(), msg);
        // Not CRC-16/XMODEM (the same table, the byte folded in before the lookup).
        let xmodem = msg.iter().fold(0u16, |crc, &b| {
            (crc << 8) ^ CRC_TABLE[usize::from((crc >> 8) as u8 ^ b)]
        });
        assert_ne!(xmodem, 0x8BB3);
    }

    #[test]
    fn flags_and_escapes_inside_a_message_are_escaped_and_read_back() {
        // Every byte value, 0x7D and 0x7E among them.
        let msg: Vec<u8> = (0..=255).collect();
        let f = frame(&msg);
        assert_eq!((f[0], f[f.len() - 1]), (FLAG, FLAG));
        assert!(!f[1..f.len() - 1].contains(&FLAG));
        assert!(f.windows(2).any(|w| w == [ESCAPE, 0x5E]));
        assert!(f.windows(2).any(|w| w == [ESCAPE, 0x5D]));
        assert_eq!(unframe(&f).unwrap(), msg);
        // A damaged byte is caught by the FCS; a cut frame by its flags.
        let mut bad = f.clone();
        bad[5] ^= 0x01;
        assert!(matches!(unframe(&bad), Err(FrameError::Fcs { .. })));
        assert_eq!(unframe(&f[..f.len() - 1]), Err(FrameError::Flags));
        assert_eq!(unframe(&[FLAG, ESCAPE, FLAG]), Err(FrameError::Escape(1)));
        assert_eq!(unframe(&[FLAG, 0x00, FLAG]), Err(FrameError::Short(1)));
    }

    #[test]
    fn the_ahrs_messages_carry_tenths_and_say_invalid() {
        let a = AhrsValues {
            roll_deg: Some(-30.04),
            pitch_deg: Some(5.56),
            heading_true_deg: Some(359.97),
            slip_deg: Some(1.5),
            turn_rate_dps: Some(-3.0),
            load_g: Some(1.15),
        };
        let ff = foreflight_ahrs(&a);
        assert_eq!(&ff[..2], &[0x65, 0x01]);
        assert_eq!(i16::from_be_bytes([ff[2], ff[3]]), -300);
        assert_eq!(i16::from_be_bytes([ff[4], ff[5]]), 56);
        // 359.97° rounds to 360.0: north is 0 on the wire, bit 15 (magnetic) clear.
        assert_eq!(u16::from_be_bytes([ff[6], ff[7]]), 0);
        assert_eq!(&ff[8..], &[0xFF; 4]);
        let st = stratux_ahrs(&a);
        assert_eq!(&st[..4], &[0x4C, 0x45, 0x01, 0x01]);
        let field = |i: usize| i16::from_be_bytes([st[i], st[i + 1]]);
        assert_eq!(
            [
                field(4),
                field(6),
                field(8),
                field(10),
                field(12),
                field(14)
            ],
            [-300, 56, 0, 15, -30, 12]
        );
        assert!((16..24).step_by(2).all(|i| field(i) == 0x7FFF));
        // Nothing known: every field invalid, never a zero that looks like level flight.
        let none = AhrsValues::default();
        let ff = foreflight_ahrs(&none);
        assert_eq!(&ff[2..8], &[0x7F, 0xFF, 0x7F, 0xFF, 0xFF, 0xFF]);
        let st = stratux_ahrs(&none);
        assert!((4..24).step_by(2).all(|i| st[i..i + 2] == [0x7F, 0xFF]));
        // Not finite or out of range: invalid too.
        let bad = AhrsValues {
            roll_deg: Some(f64::NAN),
            pitch_deg: Some(120.0),
            ..AhrsValues::default()
        };
        assert_eq!(&foreflight_ahrs(&bad)[2..6], &[0x7F, 0xFF, 0x7F, 0xFF]);
    }

    #[test]
    fn the_foreflight_id_names_the_box() {
        let m = foreflight_id("glass", "glass-ahrs GPS/inertial AHRS", true);
        assert_eq!(m.len(), 39);
        assert_eq!(&m[..3], &[0x65, 0x00, 0x01]);
        assert_eq!(&m[3..11], &[0xFF; 8]);
        assert_eq!(&m[11..19], b"glass\0\0\0");
        assert_eq!(&m[19..35], b"glass-ahrs GPS/i");
        assert_eq!(&m[35..39], &[0, 0, 0, 1]);
        // A name cut inside a character is cut before it.
        let m = foreflight_id("glassé°", "", false);
        assert_eq!(&m[11..19], b"glass\xC3\xA9\0");
    }

    #[test]
    fn the_heartbeat_says_gps_and_time() {
        // 23:59:59 UTC is 86 399 s: the 17th bit set.
        let h = heartbeat(true, Some(86_399));
        assert_eq!(h[0], 0x00);
        assert_eq!(h[1], 0x81);
        assert_eq!(h[2], 0x81);
        assert_eq!(u32::from(h[3]) | u32::from(h[4]) << 8 | 0x1_0000, 86_399);
        let h = heartbeat(false, None);
        assert_eq!((h[1], h[2], h[3], h[4]), (0x01, 0x00, 0, 0));
    }

    /// The ICD's example Traffic Report (§3.5.4): no alert, ICAO address AB4549, 44.90708° N,
    /// 122.99488° W, 5000 ft pressure altitude, airborne with a true track, NIC 10, NACp 9,
    /// 123 kt at 45°, climbing 64 ft/min, light aircraft, N825V.
    #[test]
    fn the_icd_traffic_report_example() {
        let r = Report {
            address: 0x00AB_4549,
            lat_lon_deg: Some([44.907_08, -122.994_88]),
            pressure_alt_ft: Some(5000.0),
            airborne: true,
            nic: 10,
            nacp: 9,
            ground_speed_kt: Some(123.0),
            vertical_fpm: Some(64.0),
            track_deg: Some(45.0),
            emitter: 1,
            call_sign: *b"N825V   ",
        };
        let expect = [
            0x14, 0x00, 0xAB, 0x45, 0x49, 0x1F, 0xEF, 0x15, 0xA8, 0x89, 0x78, 0x0F, 0x09, 0xA9,
            0x07, 0xB0, 0x01, 0x20, 0x01, 0x4E, 0x38, 0x32, 0x35, 0x56, 0x20, 0x20, 0x20, 0x00,
        ];
        assert_eq!(report(20, &r), expect);
    }

    #[test]
    fn no_data_goes_out_as_the_icd_says() {
        let m = report(
            10,
            &Report {
                address: GPS_TELEMETRY_ADDRESS,
                lat_lon_deg: None,
                pressure_alt_ft: None,
                airborne: false,
                nic: 0,
                nacp: 0,
                ground_speed_kt: None,
                vertical_fpm: Some(-700.0),
                track_deg: None,
                emitter: 1,
                call_sign: *b"GLASS   ",
            },
        );
        assert_eq!(&m[2..5], &[0xF0, 0x00, 0x00]);
        assert_eq!(
            (m[11], m[12] >> 4, m[12] & 0xF),
            (0xFF, 0xF, 0),
            "no altitude, on the ground, no track"
        );
        assert_eq!(
            (u16::from(m[14]) << 4) | u16::from(m[15] >> 4),
            0xFFF,
            "no ground speed"
        );
        // −700 ft/min: −11 steps of 64, 12-bit two's complement 0xFF5.
        assert_eq!((u16::from(m[15] & 0xF) << 8) | u16::from(m[16]), 0xFF5);
        assert_eq!(
            geo_altitude(4520.0, Some(5.2)),
            [11, 0x03, 0x88, 0x00, 0x05]
        );
        assert_eq!(geo_altitude(-30.0, None), [11, 0xFF, 0xFA, 0x7F, 0xFF]);
        assert_eq!(nic_nacp(None), (0, 0));
        assert_eq!(nic_nacp(Some(3.0)), (11, 10), "2 m 1σ of a good receiver");
        assert_eq!(nic_nacp(Some(50.0)), (9, 8));
        assert_eq!(nic_nacp(Some(40_000.0)), (0, 0));
    }
}
