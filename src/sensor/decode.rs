//! What a frame says: GPS attitude (full, heading, one baseline), the GPS position and
//! velocity, and gyro rates, in the sensor's own axes, before mounting.
//!
//! - `$--HDT` with the `nmea` crate.
//! - `$--GGA`, `$--RMC` and `$--VTG` (any talker) by hand: the `nmea` crate (0.8) holds
//!   altitude, speed and course in `f32`, which loses digits a sentence carries.
//! - `$PASHR` (both layouts) and the `$GYRO` line by hand: no maintained crate decodes them
//!   (the `nmea` crate has no Ashtech proprietary sentences).
//! - UBX NAV-ATT, NAV-RELPOSNED (the 64-byte moving-base form) and ESF-RAW with the `ublox`
//!   crate (protocol 27), after the flags it would panic on are checked here; NAV-PVT by
//!   hand at its documented offsets (92 bytes, every field read).

use super::fix::Position;
use super::framing::Frame;
use glass_core::{FixKind, GpsFix};
use glass_format::SatellitePhase;

/// One decoded measurement, in the source's axes and units (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reading {
    /// A full attitude of the antenna array: `[heading, pitch, roll]`, rad.
    Attitude {
        /// Heading, pitch, roll, rad.
        euler_rad: [f64; 3],
        /// 1σ heading, pitch, roll, rad, when the source gives them.
        sigma_rad: Option<[f64; 3]>,
        /// The source's verdict.
        valid: bool,
        /// Receiver time of week, ms (UBX), to pair epochs and stamp them.
        itow_ms: Option<u32>,
    },
    /// The antenna baseline's heading, and its elevation when the source gives it.
    Baseline {
        /// True heading of the baseline, rad.
        heading_rad: f64,
        /// Elevation above the horizontal, rad (RELPOSNED); `None` for HDT.
        elevation_rad: Option<f64>,
        /// Baseline length, m, when known.
        length_m: Option<f64>,
        /// 1σ heading and elevation, rad, when known.
        sigma_rad: Option<[f64; 2]>,
        /// The source's verdict (RELPOSNED flags).
        valid: bool,
        /// Receiver time of week, ms.
        itow_ms: Option<u32>,
    },
    /// Body rates of the gyro unit's own axes `[x, y, z]`, rad/s.
    Gyro {
        /// Rates, rad/s, sensor axes.
        rate_rad_per_sec: [f64; 3],
        /// The sensor's own time stamp, µs (`$GYRO`). ESF-RAW's sensor time tag has no
        /// documented unit: those samples are stamped at arrival.
        device_time_us: Option<u64>,
        /// The gyro's temperature, °C, when the message gives it (`$GYRO`'s optional fifth
        /// value, ESF-RAW's data type 12).
        temp_c: Option<f64>,
    },
    /// Specific force along the IMU's own axes `[x, y, z]`, m/s² (`$ACCEL`, ESF-RAW): the
    /// display's slip ball and G readout, GDL90's load factor. Not a filter input.
    Accel {
        /// Specific force, m/s², sensor axes.
        specific_force_mps2: [f64; 3],
        /// The sensor's own time stamp, µs (`$ACCEL`); ESF-RAW's are stamped at arrival.
        device_time_us: Option<u64>,
    },
    /// A position without velocity (NMEA GGA).
    Position(Position),
    /// The velocity over the ground (NMEA RMC or VTG).
    Velocity {
        /// Ground speed, m/s.
        ground_speed_mps: f64,
        /// Track, ° true; `None` when the sentence leaves it empty (standing still).
        track_deg: Option<f64>,
        /// The receiver's verdict (RMC's status `A`, a mode indicator other than `N`).
        valid: bool,
    },
    /// One satellite's carrier phases of an epoch (`$PHASE`): the box solves the epoch's
    /// attitude itself once all `count` have come (`live --gnss-calibration`).
    Phase {
        /// The receiver's time of the epoch, µs (the same on every line of the epoch).
        time_us: u64,
        /// How many satellites the epoch has.
        count: u8,
        /// The satellite: its id, azimuth and elevation, and single differences.
        satellite: SatellitePhase,
    },
    /// A whole fix in one message (UBX NAV-PVT).
    Fix {
        /// Position and velocity.
        fix: GpsFix,
        /// Receiver time of week, ms.
        itow_ms: u32,
    },
}

/// Why a frame with a good checksum said nothing usable.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// A message this program does not use (counted as `unknown`).
    #[error("unknown message {0}")]
    Unknown(String),
    /// A known message whose fields do not parse.
    #[error("{kind}: {reason}")]
    Malformed {
        /// The message.
        kind: &'static str,
        /// What is wrong.
        reason: String,
    },
}

fn malformed(kind: &'static str, reason: impl Into<String>) -> DecodeError {
    DecodeError::Malformed {
        kind,
        reason: reason.into(),
    }
}

/// Decodes one frame. Most frames give one reading; ESF-RAW can give several gyro samples.
///
/// # Errors
/// [`DecodeError`] for messages not used here or whose fields do not parse.
pub fn decode(frame: &Frame) -> Result<Vec<Reading>, DecodeError> {
    match frame {
        Frame::Nmea { body, line } => decode_nmea(body, line).map(|r| vec![r]),
        Frame::Ubx { class, id, payload } => decode_ubx(*class, *id, payload),
    }
}

fn field<'a>(fields: &[&'a str], i: usize) -> &'a str {
    fields.get(i).copied().unwrap_or("")
}

fn num(kind: &'static str, fields: &[&str], i: usize, what: &str) -> Result<f64, DecodeError> {
    let s = field(fields, i).trim();
    let x: f64 = s
        .parse()
        .map_err(|_| malformed(kind, format!("{what} is {s:?}, not a number")))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(malformed(kind, format!("{what} is not finite")))
    }
}

fn opt_num(fields: &[&str], i: usize) -> Option<f64> {
    field(fields, i)
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
}

fn decode_nmea(body: &str, line: &str) -> Result<Reading, DecodeError> {
    let fields: Vec<&str> = body.split(',').collect();
    let head = fields[0];
    if head.len() == 6 && head.ends_with("HDT") {
        return decode_hdt(line);
    }
    if head.len() == 6 {
        match &head[3..] {
            "GGA" => return decode_gga(&fields),
            "RMC" => return decode_rmc(&fields),
            "VTG" => return decode_vtg(&fields),
            _ => {}
        }
    }
    match head {
        "$PASHR" if field(&fields, 1) == "HPR" => decode_pashr_hpr(&fields),
        "$PASHR" => decode_pashr_rt300(&fields),
        "$GYRO" => decode_gyro_line(&fields),
        "$ACCEL" => decode_accel_line(&fields),
        "$PHASE" => decode_phase_line(&fields),
        _ => Err(DecodeError::Unknown(
            head.trim_start_matches('$').to_owned(),
        )),
    }
}

/// `$--HDT,x.x,T*hh` (any talker: GP, HE, GN), with the `nmea` crate.
fn decode_hdt(line: &str) -> Result<Reading, DecodeError> {
    const KIND: &str = "HDT";
    match nmea::parse_str(line) {
        Ok(nmea::ParseResult::HDT(h)) => match h.heading {
            Some(deg) if deg.is_finite() => Ok(Reading::Baseline {
                // The crate parses into an f32; its shortest decimal form is the sentence's
                // own number (up to 7 digits), which f64 then holds exactly.
                heading_rad: format!("{deg}")
                    .parse::<f64>()
                    .unwrap_or(f64::from(deg))
                    .to_radians(),
                elevation_rad: None,
                length_m: None,
                sigma_rad: None,
                valid: true,
                itow_ms: None,
            }),
            // An empty heading: the receiver has none this epoch.
            _ => Ok(Reading::Baseline {
                heading_rad: 0.0,
                elevation_rad: None,
                length_m: None,
                sigma_rad: None,
                valid: false,
                itow_ms: None,
            }),
        },
        Ok(_) => Err(malformed(KIND, "not an HDT sentence")),
        Err(e) => Err(malformed(KIND, e.to_string())),
    }
}

/// Metres per second in a knot.
const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;

/// An NMEA `ddmm.mmmm` (latitude, 2 degree digits) or `dddmm.mmmm` (longitude, 3) with its
/// hemisphere letter, in signed degrees: the degrees and minutes split on the text, as
/// pynmea2 does.
fn nmea_angle(
    kind: &'static str,
    value: &str,
    hemisphere: &str,
    what: &str,
) -> Result<f64, DecodeError> {
    let value = value.trim();
    let digits = value.find('.').unwrap_or(value.len());
    let bad = || malformed(kind, format!("{what} {value:?} is not (d)ddmm.mmmm"));
    if digits < 3 || !value.is_char_boundary(digits - 2) {
        return Err(bad());
    }
    let (deg, min) = value.split_at(digits - 2);
    let deg: u32 = deg.parse().map_err(|_| bad())?;
    let min: f64 = min.parse().map_err(|_| bad())?;
    if !(0.0..60.0).contains(&min) {
        return Err(bad());
    }
    let angle = f64::from(deg) + min / 60.0;
    let (limit, negative) = match (what, hemisphere.trim()) {
        ("latitude", "N") => (90.0, false),
        ("latitude", "S") => (90.0, true),
        ("longitude", "E") => (180.0, false),
        ("longitude", "W") => (180.0, true),
        (_, h) => return Err(malformed(kind, format!("{what} hemisphere is {h:?}"))),
    };
    if angle > limit {
        return Err(malformed(
            kind,
            format!("{what} {angle}° is beyond {limit}°"),
        ));
    }
    Ok(if negative { -angle } else { angle })
}

/// An NMEA `hhmmss[.sss]` in ms since midnight; `None` when empty or not a time.
fn nmea_utc_ms(s: &str) -> Option<u32> {
    let s = s.trim();
    if s.len() < 6 || !s.is_char_boundary(6) {
        return None;
    }
    let (hms, frac) = s.split_at(6);
    let n: u32 = hms.parse().ok()?;
    let (h, m, sec) = (n / 10_000, n / 100 % 100, n % 100);
    if h > 23 || m > 59 || sec > 60 {
        return None;
    }
    let ms = if frac.is_empty() {
        0
    } else {
        let f: f64 = frac.parse().ok()?;
        if !(0.0..1.0).contains(&f) {
            return None;
        }
        (f * 1000.0).round() as u32
    };
    Some(((h * 60 + m) * 60 + sec) * 1000 + ms)
}

/// `$--GGA,hhmmss.ss,llll.ll,a,yyyyy.yy,a,q,nn,hdop,alt,M,sep,M,age,stn*hh` (any talker):
/// position, altitude above mean sea level, fix quality and satellites. Quality 0 (or 6,
/// dead reckoning, 7 manual, 8 simulator) is no fix; 4 and 5 are RTK fixed and float.
fn decode_gga(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "GGA";
    let quality: u8 = match field(f, 6).trim() {
        "" => 0,
        q => q
            .parse()
            .map_err(|_| malformed(KIND, format!("fix quality {q:?} is not a number")))?,
    };
    let fix = match quality {
        1..=3 => FixKind::ThreeD,
        4 | 5 => FixKind::Rtk,
        _ => FixKind::None,
    };
    let num_sv = match field(f, 7).trim() {
        "" => 0,
        n => n
            .parse::<u8>()
            .map_err(|_| malformed(KIND, format!("satellites {n:?} is not a count")))?,
    };
    let utc_ms = nmea_utc_ms(field(f, 1));
    if fix == FixKind::None {
        return Ok(Reading::Position(Position {
            lat_lon_deg: [0.0; 2],
            alt_msl_m: None,
            fix,
            num_sv,
            utc_ms,
        }));
    }
    let lat = nmea_angle(KIND, field(f, 2), field(f, 3), "latitude")?;
    let lon = nmea_angle(KIND, field(f, 4), field(f, 5), "longitude")?;
    let alt_msl_m = match field(f, 9).trim() {
        "" => None,
        _ => Some(num(KIND, f, 9, "altitude")?),
    };
    Ok(Reading::Position(Position {
        lat_lon_deg: [lat, lon],
        alt_msl_m,
        fix,
        num_sv,
        utc_ms,
    }))
}

/// A track field: empty is none; else a number, taken into [0, 360).
fn nmea_track(kind: &'static str, f: &[&str], i: usize) -> Result<Option<f64>, DecodeError> {
    if field(f, i).trim().is_empty() {
        return Ok(None);
    }
    let t = num(kind, f, i, "track")?;
    if !(-360.0..=360.0).contains(&t) {
        return Err(malformed(kind, format!("track {t}° is out of range")));
    }
    let t = t.rem_euclid(360.0);
    Ok(Some(if t >= 360.0 { 0.0 } else { t }))
}

/// A speed field in knots (or km/h from `kmh_field`); negative is malformed.
fn nmea_speed(
    kind: &'static str,
    f: &[&str],
    knots: usize,
    kmh: Option<usize>,
) -> Result<f64, DecodeError> {
    let mps = match (field(f, knots).trim(), kmh) {
        ("", Some(k)) if !field(f, k).trim().is_empty() => num(kind, f, k, "speed")? / 3.6,
        ("", _) => 0.0,
        _ => num(kind, f, knots, "speed")? * MPS_PER_KNOT,
    };
    if mps < 0.0 {
        return Err(malformed(kind, format!("speed {mps} m/s is negative")));
    }
    Ok(mps)
}

/// `$--RMC,hhmmss.ss,A,llll.ll,a,yyyyy.yy,a,knots,track,ddmmyy,magvar,E[,mode[,nav]]*hh`:
/// the velocity (the position is GGA's, which has the altitude). Valid when the status is
/// `A` and the mode indicator, if any, is not `N`.
fn decode_rmc(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "RMC";
    let valid = field(f, 2).trim() == "A" && field(f, 12).trim() != "N";
    Ok(Reading::Velocity {
        ground_speed_mps: nmea_speed(KIND, f, 7, None)?,
        track_deg: nmea_track(KIND, f, 8)?,
        valid,
    })
}

/// `$--VTG,track,T,magnetic,M,knots,N,kmh,K[,mode]*hh`. Valid unless the mode indicator is
/// `N` (or the speed is empty).
fn decode_vtg(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "VTG";
    let has_speed = !field(f, 5).trim().is_empty() || !field(f, 7).trim().is_empty();
    Ok(Reading::Velocity {
        ground_speed_mps: nmea_speed(KIND, f, 5, Some(7))?,
        track_deg: nmea_track(KIND, f, 1)?,
        valid: has_speed && field(f, 9).trim() != "N",
    })
}

/// `$PASHR,hhmmss.sss,HHH.HH,T,RRR.RR,PPP.PP,xxx.xx,a.aaa,b.bbb,c.ccc,d,e*hh`: the RT300
/// attitude form (heading, roll, pitch, heave, roll/pitch/heading accuracy, aiding status
/// 0 none / 1 GPS / 2 GPS and GAMS, IMU status 1 satisfactory).
fn decode_pashr_rt300(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "PASHR";
    let heading = num(KIND, f, 2, "heading")?;
    let roll = num(KIND, f, 4, "roll")?;
    let pitch = num(KIND, f, 5, "pitch")?;
    let sigma = match (opt_num(f, 9), opt_num(f, 8), opt_num(f, 7)) {
        (Some(h), Some(p), Some(r)) if h > 0.0 && p > 0.0 && r > 0.0 => {
            Some([h.to_radians(), p.to_radians(), r.to_radians()])
        }
        _ => None,
    };
    let aiding = opt_num(f, 10).unwrap_or(0.0);
    let imu = opt_num(f, 11).unwrap_or(0.0);
    if !(-90.0..=90.0).contains(&pitch) {
        return Err(malformed(KIND, format!("pitch {pitch}° is out of range")));
    }
    Ok(Reading::Attitude {
        euler_rad: [heading.to_radians(), pitch.to_radians(), roll.to_radians()],
        sigma_rad: sigma,
        valid: aiding >= 1.0 && imu >= 1.0 && field(f, 3) == "T",
        itow_ms: None,
    })
}

/// `$PASHR,HPR,hhmmss.ss,heading,pitch,roll,carrier rms,baseline rms,ambiguity,mode,
/// status,pdop*hh`, the Ashtech attitude form. Valid when the integer ambiguity is fixed
/// (`0`) and heading, pitch and roll are all there.
fn decode_pashr_hpr(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "PASHR,HPR";
    let (Some(heading), Some(pitch), Some(roll)) = (opt_num(f, 3), opt_num(f, 4), opt_num(f, 5))
    else {
        // Empty fields: no attitude this epoch.
        if field(f, 3).is_empty() {
            return Ok(Reading::Attitude {
                euler_rad: [0.0; 3],
                sigma_rad: None,
                valid: false,
                itow_ms: None,
            });
        }
        return Err(malformed(KIND, "heading, pitch or roll is not a number"));
    };
    if !(-90.0..=90.0).contains(&pitch) {
        return Err(malformed(KIND, format!("pitch {pitch}° is out of range")));
    }
    Ok(Reading::Attitude {
        euler_rad: [heading.to_radians(), pitch.to_radians(), roll.to_radians()],
        sigma_rad: None,
        valid: field(f, 8).trim() == "0",
        itow_ms: None,
    })
}

/// Field 1 of our line protocols: the sensor clock's whole microseconds.
fn micros(kind: &'static str, f: &[&str]) -> Result<u64, DecodeError> {
    field(f, 1).trim().parse().map_err(|_| {
        malformed(
            kind,
            format!("time {:?} is not whole microseconds", field(f, 1)),
        )
    })
}

/// `$GYRO,t_us,p,q,r[,temp_c]*hh`: the simple line protocol for hobby IMUs
/// (docs/sensors.md): microseconds of the sensor's clock, the rates about its x, y, z axes
/// in °/s, and optionally the gyro's temperature in °C.
fn decode_gyro_line(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "GYRO";
    if f.len() != 5 && f.len() != 6 {
        return Err(malformed(
            KIND,
            format!("{} fields, expected t_us,p,q,r[,temp_c]", f.len() - 1),
        ));
    }
    let t_us = micros(KIND, f)?;
    let p = num(KIND, f, 2, "p")?;
    let q = num(KIND, f, 3, "q")?;
    let r = num(KIND, f, 4, "r")?;
    let temp_c = match f.len() {
        6 => {
            let t = num(KIND, f, 5, "temp_c")?;
            if !(-100.0..=200.0).contains(&t) {
                return Err(malformed(
                    KIND,
                    format!("temperature {t} °C is outside -100 to 200"),
                ));
            }
            Some(t)
        }
        _ => None,
    };
    Ok(Reading::Gyro {
        rate_rad_per_sec: [p.to_radians(), q.to_radians(), r.to_radians()],
        device_time_us: Some(t_us),
        temp_c,
    })
}

/// `$PHASE,t_us,n,id,az,el,phase_a,phase_b*hh`: one satellite of a carrier-phase epoch
/// (docs/sensors.md): the receiver's time of the epoch in µs, the epoch's number of
/// satellites (1–64), the satellite's id, azimuth (0–360°) and elevation (−90–90°), and the
/// single differences of the two baselines in L1 cycles (a `/gnss/phase` satellite).
fn decode_phase_line(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "PHASE";
    if f.len() != 8 {
        return Err(malformed(
            KIND,
            format!(
                "{} fields, expected t_us,n,id,azimuth,elevation,phase_a,phase_b",
                f.len() - 1
            ),
        ));
    }
    let time_us = micros(KIND, f)?;
    let small = |i: usize, what: &str, range: std::ops::RangeInclusive<u8>| {
        field(f, i)
            .trim()
            .parse::<u8>()
            .ok()
            .filter(|v| range.contains(v))
            .ok_or_else(|| {
                malformed(
                    KIND,
                    format!(
                        "{what} {:?} is not a whole number from {} to {}",
                        field(f, i),
                        range.start(),
                        range.end()
                    ),
                )
            })
    };
    let count = small(2, "satellite count", 1..=64)?;
    let id = small(3, "satellite id", 0..=255)?;
    let azimuth = num(KIND, f, 4, "azimuth")?;
    let elevation = num(KIND, f, 5, "elevation")?;
    if !(0.0..=360.0).contains(&azimuth) {
        return Err(malformed(
            KIND,
            format!("azimuth {azimuth}° is outside 0 to 360"),
        ));
    }
    if !(-90.0..=90.0).contains(&elevation) {
        return Err(malformed(
            KIND,
            format!("elevation {elevation}° is outside -90 to 90"),
        ));
    }
    let phase_cycles = [num(KIND, f, 6, "phase_a")?, num(KIND, f, 7, "phase_b")?];
    Ok(Reading::Phase {
        time_us,
        count,
        satellite: SatellitePhase {
            id,
            azimuth_deg: azimuth,
            elevation_deg: elevation,
            phase_cycles,
        },
    })
}

/// `$ACCEL,t_us,x,y,z*hh`: the accelerometer beside `$GYRO` (docs/sensors.md): microseconds
/// of the sensor's clock (the gyro's own) and the specific force along its x, y, z axes in
/// m/s² (at rest, level: 0, 0, −9.81).
fn decode_accel_line(f: &[&str]) -> Result<Reading, DecodeError> {
    const KIND: &str = "ACCEL";
    if f.len() != 5 {
        return Err(malformed(
            KIND,
            format!("{} fields, expected t_us,x,y,z", f.len() - 1),
        ));
    }
    let t_us = micros(KIND, f)?;
    let mut force = [0.0; 3];
    for (i, (v, what)) in force.iter_mut().zip(["x", "y", "z"]).enumerate() {
        *v = num(KIND, f, 2 + i, what)?;
        // ±16 g is the widest range of a MEMS accelerometer; past ±50 g it is no reading.
        if v.abs() > MAX_ACCEL_MPS2 {
            return Err(malformed(
                KIND,
                format!("{what} = {v} m/s² is beyond ±{MAX_ACCEL_MPS2}"),
            ));
        }
    }
    Ok(Reading::Accel {
        specific_force_mps2: force,
        device_time_us: Some(t_us),
    })
}

/// The largest specific force taken, m/s² (about 50 g).
const MAX_ACCEL_MPS2: f64 = 500.0;

/// ESF-RAW data types of the three gyro axes (u-blox interface description: 14 x, 13 y,
/// 5 z), scaled 2⁻¹² °/s, signed 24-bit.
const ESF_GYRO_X: u8 = 14;
const ESF_GYRO_Y: u8 = 13;
const ESF_GYRO_Z: u8 = 5;
/// ESF-RAW data types of the accelerometer's axes (16 x, 17 y, 18 z), scaled 2⁻¹⁰ m/s²,
/// signed 24-bit.
const ESF_ACC_X: u8 = 16;
const ESF_ACC_Y: u8 = 17;
const ESF_ACC_Z: u8 = 18;
/// ESF-RAW's gyro temperature: data type 12, signed 24-bit, 10⁻² °C.
const ESF_GYRO_TEMP: u8 = 12;

fn decode_ubx(class: u8, id: u8, payload: &[u8]) -> Result<Vec<Reading>, DecodeError> {
    use ublox::UbxProtocol;
    use ublox::proto27::{PacketRef, Proto27};
    // The crate's RELPOSNED flags panic on carrSoln = 3 (reserved) whenever they are read or
    // printed: refuse such a frame before it gets there.
    if (class, id) == (0x01, 0x3C) && payload.len() >= 64 {
        let flags = u32::from_le_bytes([payload[60], payload[61], payload[62], payload[63]]);
        if (flags >> 3) & 0x3 == 3 {
            return Err(malformed("NAV-RELPOSNED", "carrSoln is 3 (reserved)"));
        }
    }
    if (class, id) == (0x01, 0x07) {
        return decode_nav_pvt(payload).map(|r| vec![r]);
    }
    let name = format!("UBX {class:02X}-{id:02X}");
    let packet = match Proto27::match_packet(class, id, payload) {
        Ok(p) => p,
        Err(e) => return Err(malformed("UBX", format!("{name}: {e}"))),
    };
    match packet {
        PacketRef::NavAtt(a) => {
            let euler = [a.vehicle_heading(), a.vehicle_pitch(), a.vehicle_roll()];
            let acc = [
                a.vehicle_heading_accuracy(),
                a.vehicle_pitch_accuracy(),
                a.vehicle_roll_accuracy(),
            ];
            let sigma_ok = acc.iter().all(|s| *s > 0.0 && s.is_finite());
            Ok(vec![Reading::Attitude {
                euler_rad: euler.map(f64::to_radians),
                sigma_rad: sigma_ok.then(|| acc.map(f64::to_radians)),
                // NAV-ATT has no validity flag; an attitude with no accuracy is not one.
                valid: sigma_ok,
                itow_ms: Some(a.itow()),
            }])
        }
        PacketRef::NavRelPosNed(r) => {
            let flags = r.flags_raw();
            // As ArduPilot's moving-base yaw: gnssFixOK, diffSoln, relPosValid, carrSoln
            // fixed, relPosHeadingValid, and neither refPosMiss nor refObsMiss.
            let gnss_fix_ok = flags & 0x1 != 0;
            let diff_soln = flags & 0x2 != 0;
            let rel_pos_valid = flags & 0x4 != 0;
            let carr_fixed = (flags >> 3) & 0x3 == 2;
            let ref_pos_miss = flags & 0x40 != 0;
            let ref_obs_miss = flags & 0x80 != 0;
            let heading_valid = flags & 0x100 != 0;
            let valid = gnss_fix_ok
                && diff_soln
                && rel_pos_valid
                && carr_fixed
                && heading_valid
                && !ref_pos_miss
                && !ref_obs_miss;
            let n = r.rel_pos_n_cm() + r.rel_pos_hp_n_mm() * 0.1;
            let e = r.rel_pos_e_cm() + r.rel_pos_hp_e_mm() * 0.1;
            let d = r.rel_pos_d_cm() + r.rel_pos_hp_d_mm() * 0.1;
            let horizontal = n.hypot(e);
            let length_cm = r.rel_pos_length_cm() + r.rel_pos_hp_length_mm() * 0.1;
            let elevation = (-d).atan2(horizontal);
            let acc_heading = r.acc_heading_degrees().to_radians();
            let acc_d_cm = r.acc_d_mm() * 0.1;
            let sigma = (acc_heading > 0.0 && length_cm > 0.0 && acc_d_cm > 0.0)
                .then(|| [acc_heading, (acc_d_cm / length_cm).atan()]);
            Ok(vec![Reading::Baseline {
                heading_rad: r.rel_pos_heading_degrees().to_radians(),
                elevation_rad: Some(elevation),
                length_m: Some(length_cm * 0.01),
                sigma_rad: sigma,
                valid,
                itow_ms: Some(r.itow()),
            }])
        }
        PacketRef::EsfRaw(raw) => esf_raw(
            raw.data()
                .map(|b| (b.data_type, b.data_field, b.sensor_time_tag)),
        ),
        // One of ours that the crate would not take (a wrong length): malformed.
        _ if matches!((class, id), (0x01, 0x05 | 0x3C) | (0x10, 0x03)) => Err(malformed(
            "UBX",
            format!("{name}: {} bytes is not a length it has", payload.len()),
        )),
        _ => Err(DecodeError::Unknown(name)),
    }
}

/// UBX NAV-PVT (class 0x01, id 0x07, 92 bytes; u-blox 8 and later interface
/// descriptions), read at its documented offsets: `fixType` 2 is 2-D, 3 and 4 (with dead
/// reckoning) 3-D, carrier-phase fixed (`carrSoln` 2) RTK; without `gnssFixOK`, or any other
/// type, no fix. `hAcc`/`vAcc` are the receiver's accuracy estimates, taken as 1σ.
fn decode_nav_pvt(p: &[u8]) -> Result<Reading, DecodeError> {
    const KIND: &str = "NAV-PVT";
    if p.len() != 92 {
        return Err(malformed(KIND, format!("{} bytes, not 92", p.len())));
    }
    let u32_at = |i: usize| u32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
    let i32_at = |i: usize| u32_at(i).cast_signed();
    let (fix_type, flags, num_sv) = (p[20], p[21], p[23]);
    let carr_soln = (flags >> 6) & 0x3;
    let fix = match fix_type {
        _ if flags & 0x1 == 0 => FixKind::None,
        2 => FixKind::TwoD,
        3 | 4 if carr_soln == 2 => FixKind::Rtk,
        3 | 4 => FixKind::ThreeD,
        _ => FixKind::None,
    };
    let lat_deg = f64::from(i32_at(28)) * 1e-7;
    let lon_deg = f64::from(i32_at(24)) * 1e-7;
    if lat_deg.abs() > 90.0 || lon_deg.abs() > 180.0 {
        return Err(malformed(
            KIND,
            format!("position {lat_deg}°, {lon_deg}° is out of range"),
        ));
    }
    let ground_speed_mps = f64::from(i32_at(60)) * 1e-3;
    if ground_speed_mps < 0.0 {
        return Err(malformed(KIND, "gSpeed is negative"));
    }
    let track = (f64::from(i32_at(64)) * 1e-5).rem_euclid(360.0);
    Ok(Reading::Fix {
        fix: GpsFix {
            lat_deg,
            lon_deg,
            alt_msl_m: f64::from(i32_at(36)) * 1e-3,
            ground_speed_mps,
            track_deg: if track >= 360.0 { 0.0 } else { track },
            vertical_speed_mps: -f64::from(i32_at(56)) * 1e-3,
            fix,
            num_sv,
            h_acc_m: Some(f64::from(u32_at(40)) * 1e-3),
            v_acc_m: Some(f64::from(u32_at(44)) * 1e-3),
        },
        itow_ms: u32_at(0),
    })
}

/// One axis after another of a three-axis sample: complete once all three are in.
#[derive(Default)]
struct Triple([Option<f64>; 3]);

impl Triple {
    /// Takes `v` for `axis`; gives the sample when it completes. A second value for an axis
    /// already held starts again from it (the earlier ones never will be complete).
    fn push(&mut self, axis: usize, v: f64) -> Option<[f64; 3]> {
        if self.0[axis].is_some() {
            self.0 = [None; 3];
        }
        self.0[axis] = Some(v);
        if let [Some(x), Some(y), Some(z)] = self.0 {
            self.0 = [None; 3];
            return Some([x, y, z]);
        }
        None
    }
}

/// Gyro and accelerometer triples from ESF-RAW blocks `(data type, 24-bit field, sensor
/// time tag)`; several gyro triples in one message are spread over time by the session.
fn esf_raw(blocks: impl Iterator<Item = (u8, u32, u32)>) -> Result<Vec<Reading>, DecodeError> {
    let (mut rate, mut acc) = (Triple::default(), Triple::default());
    let mut out = Vec::new();
    let mut temp_c = None;
    for (data_type, field, _time_tag) in blocks {
        let signed = f64::from((field << 8).cast_signed() >> 8);
        match data_type {
            ESF_GYRO_TEMP => temp_c = Some(signed * 0.01),
            // Signed 24-bit fields: 2⁻¹² °/s, 2⁻¹⁰ m/s².
            ESF_GYRO_X | ESF_GYRO_Y | ESF_GYRO_Z => {
                let axis = match data_type {
                    ESF_GYRO_X => 0,
                    ESF_GYRO_Y => 1,
                    _ => 2,
                };
                if let Some([x, y, z]) = rate.push(axis, signed / 4096.0) {
                    out.push(gyro(x, y, z));
                }
            }
            ESF_ACC_X | ESF_ACC_Y | ESF_ACC_Z => {
                let axis = usize::from(data_type - ESF_ACC_X);
                if let Some(f) = acc.push(axis, signed / 1024.0) {
                    out.push(Reading::Accel {
                        specific_force_mps2: f,
                        device_time_us: None,
                    });
                }
            }
            _ => {}
        }
    }
    if out.is_empty() {
        return Err(DecodeError::Unknown(
            "UBX ESF-RAW without gyro or accelerometer data".to_owned(),
        ));
    }
    // The message's temperature goes with each of its samples.
    if let Some(t) = temp_c.filter(|t| (-100.0..=200.0).contains(t)) {
        for r in &mut out {
            if let Reading::Gyro { temp_c, .. } = r {
                *temp_c = Some(t);
            }
        }
    }
    Ok(out)
}

fn gyro(x: f64, y: f64, z: f64) -> Reading {
    Reading::Gyro {
        rate_rad_per_sec: [x.to_radians(), y.to_radians(), z.to_radians()],
        device_time_us: None,
        temp_c: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::framing::{Framer, nmea_line, ubx_frame};

    fn one(bytes: &[u8]) -> Result<Vec<Reading>, DecodeError> {
        let mut f = Framer::new();
        f.push(bytes);
        decode(&f.next_frame().expect("a frame"))
    }

    #[test]
    fn gyro_lines_decode_or_say_what_is_wrong() {
        let r = one(nmea_line("GYRO,1234567,1.5,-2.25,90").as_bytes()).unwrap();
        let Reading::Gyro {
            rate_rad_per_sec,
            device_time_us,
            temp_c: None,
        } = r[0]
        else {
            panic!("{r:?}");
        };
        assert_eq!(device_time_us, Some(1_234_567));
        assert!((rate_rad_per_sec[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        let r = one(nmea_line("GYRO,1234567,1.5,-2.25,90,36.25").as_bytes()).unwrap();
        assert!(
            matches!(r[0], Reading::Gyro { temp_c: Some(t), .. } if (t - 36.25).abs() < 1e-12),
            "{r:?}"
        );
        for (bad, what) in [
            ("GYRO,1,2,3", "fields"),
            ("GYRO,1,2,3,4,5,6", "fields"),
            ("GYRO,5,1,2,3,warm", "temp_c"),
            ("GYRO,5,1,2,3,900", "outside"),
            ("GYRO,-5,1,2,3", "microseconds"),
            ("GYRO,5,1,x,3", "not a number"),
            ("GYRO,5,1,inf,3", "not finite"),
        ] {
            let e = one(nmea_line(bad).as_bytes()).unwrap_err().to_string();
            assert!(e.contains(what), "{bad}: {e}");
        }
    }

    #[test]
    fn phase_lines_decode_or_say_what_is_wrong() {
        let r = one(nmea_line("PHASE,1234567,9,31,359.123456,-1.5,-1234567.12345,0.25").as_bytes())
            .unwrap();
        assert_eq!(
            r,
            vec![Reading::Phase {
                time_us: 1_234_567,
                count: 9,
                satellite: SatellitePhase {
                    id: 31,
                    azimuth_deg: 359.123_456,
                    elevation_deg: -1.5,
                    phase_cycles: [-1_234_567.123_45, 0.25],
                },
            }]
        );
        // The longest line a receiver would send fits a frame.
        let long = nmea_line(
            "PHASE,18446744073709551615,64,255,359.999999,-89.999999,-12345678.12345,-12345678.12345",
        );
        assert!(one(long.as_bytes()).is_ok(), "{long}");
        for (bad, what) in [
            ("PHASE,1,9,31,10,20,0.5", "fields"),
            ("PHASE,1,9,31,10,20,0.5,0.5,1", "fields"),
            ("PHASE,-1,9,31,10,20,0.5,0.5", "microseconds"),
            ("PHASE,1,0,31,10,20,0.5,0.5", "satellite count"),
            ("PHASE,1,65,31,10,20,0.5,0.5", "satellite count"),
            ("PHASE,1,9,256,10,20,0.5,0.5", "satellite id"),
            ("PHASE,1,9,31,361,20,0.5,0.5", "azimuth"),
            ("PHASE,1,9,31,10,91,0.5,0.5", "elevation"),
            ("PHASE,1,9,31,10,20,x,0.5", "phase_a"),
            ("PHASE,1,9,31,10,20,0.5,nan", "not finite"),
        ] {
            let e = one(nmea_line(bad).as_bytes()).unwrap_err().to_string();
            assert!(e.contains(what) && e.contains("PHASE"), "{bad}: {e}");
        }
    }

    #[test]
    fn accel_lines_decode_or_say_what_is_wrong() {
        let r = one(nmea_line("ACCEL,1234567,0.25,-1.5,-9.81").as_bytes()).unwrap();
        assert_eq!(
            r,
            vec![Reading::Accel {
                specific_force_mps2: [0.25, -1.5, -9.81],
                device_time_us: Some(1_234_567),
            }]
        );
        for (bad, what) in [
            ("ACCEL,1,2,3", "fields"),
            ("ACCEL,1,2,3,4,5", "fields"),
            ("ACCEL,-5,1,2,3", "microseconds"),
            ("ACCEL,5,1,x,3", "y is \"x\""),
            ("ACCEL,5,1,2,nan", "not finite"),
            ("ACCEL,5,1,2,-600", "beyond"),
        ] {
            let e = one(nmea_line(bad).as_bytes()).unwrap_err().to_string();
            assert!(e.contains(what) && e.contains("ACCEL"), "{bad}: {e}");
        }
    }

    #[test]
    fn esf_raw_gives_gyro_and_accelerometer_triples() {
        let block = |t: u8, v: i32| ((u32::from(t) << 24) | (v.cast_unsigned() & 0xFF_FFFF), 0);
        let (x, y, z) = (block(16, 1024), block(17, -2048), block(18, -10_042));
        let r = esf_raw(
            [block(14, 4096), block(13, 0), block(5, -4096), x, y, z]
                .into_iter()
                .map(|(f, t)| ((f >> 24) as u8, f & 0xFF_FFFF, t)),
        )
        .unwrap();
        assert_eq!(r.len(), 2, "{r:?}");
        assert!(matches!(r[0], Reading::Gyro { .. }));
        let Reading::Accel {
            specific_force_mps2: f,
            device_time_us: None,
        } = r[1]
        else {
            panic!("{r:?}");
        };
        // Exact: 2⁻¹⁰ steps of whole counts.
        for (got, want) in f.iter().zip([1.0, -2.0, -10_042.0 / 1024.0]) {
            assert!((got - want).abs() < 1e-12, "{f:?}");
        }
        // An accelerometer alone is enough; neither is refused.
        assert_eq!(
            esf_raw(
                [x, y, z]
                    .into_iter()
                    .map(|(f, t)| ((f >> 24) as u8, f & 0xFF_FFFF, t))
            )
            .unwrap()
            .len(),
            1
        );
        assert!(
            esf_raw([block(12, 2500)].into_iter().map(|(f, t)| (
                (f >> 24) as u8,
                f & 0xFF_FFFF,
                t
            )))
            .is_err()
        );
    }

    #[test]
    fn pashr_forms_and_hdt() {
        let rt = one(nmea_line(
            "PASHR,085335.000,224.19,T,-01.26,+00.83,+00.00,0.101,0.113,0.267,1,1",
        )
        .as_bytes())
        .unwrap();
        let Reading::Attitude {
            euler_rad,
            sigma_rad: Some(sigma),
            valid: true,
            ..
        } = rt[0]
        else {
            panic!("{rt:?}");
        };
        assert!((euler_rad[0].to_degrees() - 224.19).abs() < 1e-9);
        assert!(
            (euler_rad[1].to_degrees() - 0.83).abs() < 1e-9,
            "pitch is the 5th field"
        );
        assert!(
            (euler_rad[2].to_degrees() + 1.26).abs() < 1e-9,
            "roll is the 4th field"
        );
        assert!((sigma[0].to_degrees() - 0.267).abs() < 1e-9);
        let hpr = one(
            nmea_line("PASHR,HPR,085335.00,224.19,-01.26,+00.83,0.003,0.021,1,0,0,1.9").as_bytes(),
        )
        .unwrap();
        assert!(
            matches!(hpr[0], Reading::Attitude { valid: false, .. }),
            "float ambiguity"
        );
        let e = one(nmea_line("PASHR,HPR,1,10,95,0,0,0,0").as_bytes()).unwrap_err();
        assert!(e.to_string().contains("out of range"), "{e}");
        let hdt = one(b"$HEHDT,341.8,T*21\r\n").unwrap();
        assert!(matches!(
            hdt[0],
            Reading::Baseline {
                elevation_rad: None,
                valid: true,
                ..
            }
        ));
        assert!(matches!(
            one(nmea_line("GPGSV,1,1,0").as_bytes()),
            Err(DecodeError::Unknown(_))
        ));
    }

    #[test]
    fn ubx_flags_and_fields() {
        // NAV-RELPOSNED (64 bytes): 1 m north, 1 m up; flags gnssFixOK, diffSoln,
        // relPosValid, carrSoln fixed, relPosHeadingValid.
        let mut p = vec![0u8; 64];
        p[0] = 1;
        p[4..8].copy_from_slice(&5000u32.to_le_bytes());
        p[8..12].copy_from_slice(&100i32.to_le_bytes());
        p[16..20].copy_from_slice(&(-100i32).to_le_bytes());
        p[20..24].copy_from_slice(&141i32.to_le_bytes());
        let flags: u32 = 0x1 | 0x2 | 0x4 | (2 << 3) | 0x100;
        p[60..64].copy_from_slice(&flags.to_le_bytes());
        let r = one(&ubx_frame(0x01, 0x3C, &p)).unwrap();
        let Reading::Baseline {
            elevation_rad: Some(el),
            valid: true,
            itow_ms: Some(5000),
            ..
        } = r[0]
        else {
            panic!("{r:?}");
        };
        assert!((el.to_degrees() - 45.0).abs() < 1e-9);
        for bad in [
            flags & !0x100,
            flags | 0x80,
            flags | 0x40,
            (flags & !(3 << 3)) | (1 << 3),
        ] {
            p[60..64].copy_from_slice(&bad.to_le_bytes());
            assert!(
                matches!(
                    one(&ubx_frame(0x01, 0x3C, &p)).unwrap()[0],
                    Reading::Baseline { valid: false, .. }
                ),
                "{bad:#x}"
            );
        }
        // carrSoln = 3 would panic inside the crate: refused here.
        p[60..64].copy_from_slice(&(flags | (3 << 3)).to_le_bytes());
        assert!(matches!(
            one(&ubx_frame(0x01, 0x3C, &p)),
            Err(DecodeError::Malformed { .. })
        ));
        // ESF-RAW: 24-bit signed fields, 2^-12 °/s.
        let mut e = vec![0u8; 4];
        // With the gyro temperature (type 12, 10^-2 °C): -5.5 °C.
        for (t, v) in [(12u32, -550i32), (14, -4096), (13, 8192), (5, -1)] {
            e.extend_from_slice(&((t << 24) | (v.cast_unsigned() & 0xFF_FFFF)).to_le_bytes());
            e.extend_from_slice(&7u32.to_le_bytes());
        }
        let g = one(&ubx_frame(0x10, 0x03, &e)).unwrap();
        let Reading::Gyro {
            rate_rad_per_sec,
            temp_c: Some(temp),
            ..
        } = g[0]
        else {
            panic!("{g:?}")
        };
        assert!((temp + 5.5).abs() < 1e-12, "{temp}");
        let dps = rate_rad_per_sec.map(f64::to_degrees);
        assert!(
            (dps[0] + 1.0).abs() < 1e-12
                && (dps[1] - 2.0).abs() < 1e-12
                && (dps[2] + 1.0 / 4096.0).abs() < 1e-12,
            "{dps:?}"
        );
        // A NAV-ATT of the wrong length is malformed, not a panic.
        assert!(matches!(
            one(&ubx_frame(0x01, 0x05, &[0; 31])),
            Err(DecodeError::Malformed { .. })
        ));
    }

    #[test]
    fn gga_rmc_and_vtg_of_any_talker() {
        let gga = one(nmea_line(
            "GNGGA,123519.50,4807.0380,S,01131.0000,W,4,12,0.9,545.4,M,46.9,M,,",
        )
        .as_bytes())
        .unwrap();
        let Reading::Position(p) = gga[0] else {
            panic!("{gga:?}");
        };
        assert!(
            (p.lat_lon_deg[0] + (48.0 + 7.038 / 60.0)).abs() < 1e-12,
            "{p:?}"
        );
        assert!(
            (p.lat_lon_deg[1] + (11.0 + 31.0 / 60.0)).abs() < 1e-12,
            "{p:?}"
        );
        assert_eq!(
            (p.fix, p.num_sv, p.alt_msl_m),
            (FixKind::Rtk, 12, Some(545.4))
        );
        assert_eq!(p.utc_ms, Some(((12 * 60 + 35) * 60 + 19) * 1000 + 500));
        // No fix: empty fields are no error.
        let none = one(nmea_line("GPGGA,123520,,,,,0,00,99.99,,,,,,").as_bytes()).unwrap();
        assert!(matches!(
            none[0],
            Reading::Position(Position {
                fix: FixKind::None,
                ..
            })
        ));
        for (bad, what) in [
            (
                "GPGGA,1,4807.038,X,01131.000,E,1,08,0.9,545.4,M,,M,,",
                "hemisphere",
            ),
            (
                "GPGGA,1,9107.038,N,01131.000,E,1,08,0.9,545.4,M,,M,,",
                "beyond",
            ),
            (
                "GPGGA,1,4867.038,N,01131.000,E,1,08,0.9,545.4,M,,M,,",
                "ddmm",
            ),
            (
                "GPGGA,1,4807.038,N,01131.000,E,1,x,0.9,545.4,M,,M,,",
                "satellites",
            ),
            (
                "GPGGA,1,4807.038,N,01131.000,E,1,08,0.9,high,M,,M,,",
                "altitude",
            ),
        ] {
            let e = one(nmea_line(bad).as_bytes()).unwrap_err().to_string();
            assert!(e.contains(what), "{bad}: {e}");
        }
        let rmc = one(nmea_line(
            "GARMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W,A",
        )
        .as_bytes())
        .unwrap();
        let Reading::Velocity {
            ground_speed_mps,
            track_deg: Some(track),
            valid: true,
        } = rmc[0]
        else {
            panic!("{rmc:?}");
        };
        assert!((ground_speed_mps - 22.4 * 1852.0 / 3600.0).abs() < 1e-12);
        assert!((track - 84.4).abs() < 1e-12);
        for void in [
            "GPRMC,123519,V,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",
            "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W,N",
            "GLVTG,054.7,T,034.4,M,005.5,N,010.2,K,N",
            "GPVTG,,T,,M,,N,,K,N",
        ] {
            assert!(
                matches!(
                    one(nmea_line(void).as_bytes()).unwrap()[0],
                    Reading::Velocity { valid: false, .. }
                ),
                "{void}"
            );
        }
        // VTG standing still: no track; km/h when the knots are missing.
        let vtg = one(nmea_line("GPVTG,,T,,M,,N,3.6,K,A").as_bytes()).unwrap();
        assert!(
            matches!(vtg[0], Reading::Velocity { track_deg: None, valid: true, ground_speed_mps } if (ground_speed_mps - 1.0).abs() < 1e-12),
            "{vtg:?}"
        );
        let e = one(nmea_line("GPVTG,054.7,T,034.4,M,-5.5,N,,K,A").as_bytes()).unwrap_err();
        assert!(e.to_string().contains("negative"), "{e}");
    }

    /// A NAV-PVT payload: 47.1234567° N, 8.7654321° E, 512.345 m MSL, 25.5 m/s at
    /// 270.5°, climbing 1.25 m/s, 3-D, 14 satellites, hAcc 1.5 m, vAcc 2.25 m.
    fn nav_pvt(fix_type: u8, flags: u8) -> Vec<u8> {
        let mut p = vec![0u8; 92];
        p[0..4].copy_from_slice(&345_600_000u32.to_le_bytes());
        p[20] = fix_type;
        p[21] = flags;
        p[23] = 14;
        p[24..28].copy_from_slice(&87_654_321i32.to_le_bytes());
        p[28..32].copy_from_slice(&471_234_567i32.to_le_bytes());
        p[36..40].copy_from_slice(&512_345i32.to_le_bytes());
        p[40..44].copy_from_slice(&1500u32.to_le_bytes());
        p[44..48].copy_from_slice(&2250u32.to_le_bytes());
        p[56..60].copy_from_slice(&(-1250i32).to_le_bytes());
        p[60..64].copy_from_slice(&25_500i32.to_le_bytes());
        p[64..68].copy_from_slice(&27_050_000i32.to_le_bytes());
        p
    }

    #[test]
    fn nav_pvt_fields_and_fix_kinds() {
        let r = one(&ubx_frame(0x01, 0x07, &nav_pvt(3, 0x01))).unwrap();
        let Reading::Fix { fix, itow_ms } = r[0] else {
            panic!("{r:?}");
        };
        assert_eq!(itow_ms, 345_600_000);
        assert!(
            (fix.lat_deg - 47.123_456_7).abs() < 1e-12 && (fix.lon_deg - 8.765_432_1).abs() < 1e-12
        );
        assert!((fix.alt_msl_m - 512.345).abs() < 1e-9);
        assert!(
            (fix.ground_speed_mps - 25.5).abs() < 1e-12 && (fix.track_deg - 270.5).abs() < 1e-9
        );
        assert!((fix.vertical_speed_mps - 1.25).abs() < 1e-12);
        assert_eq!((fix.fix, fix.num_sv), (FixKind::ThreeD, 14));
        assert_eq!((fix.h_acc_m, fix.v_acc_m), (Some(1.5), Some(2.25)));
        for (fix_type, flags, kind) in [
            (3, 0x00, FixKind::None),
            (3, 0x01 | (2 << 6), FixKind::Rtk),
            (4, 0x01 | (1 << 6), FixKind::ThreeD),
            (2, 0x01, FixKind::TwoD),
            (1, 0x01, FixKind::None),
            (5, 0x01, FixKind::None),
        ] {
            let r = one(&ubx_frame(0x01, 0x07, &nav_pvt(fix_type, flags))).unwrap();
            assert!(
                matches!(r[0], Reading::Fix { fix, .. } if fix.fix == kind),
                "{fix_type} {flags:#x}"
            );
        }
        assert!(matches!(
            one(&ubx_frame(0x01, 0x07, &[0; 84])),
            Err(DecodeError::Malformed { .. })
        ));
        let mut p = nav_pvt(3, 1);
        p[28..32].copy_from_slice(&950_000_000i32.to_le_bytes());
        assert!(matches!(
            one(&ubx_frame(0x01, 0x07, &p)),
            Err(DecodeError::Malformed { .. })
        ));
    }
}
