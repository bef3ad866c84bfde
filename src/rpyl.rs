//! NMEA `$RPYL` (Levil AHRS) for XCSoar-type apps (`--rpyl HOST:PORT`): roll, pitch and
//! heading in tenths of a degree, the ball's deflection in tenths of a degree, the turn
//! rate in tenths of a degree a second, the load factor in thousandths of a g and an error
//! code (0), every field a whole number, with the NMEA checksum:
//! `$RPYL,-123,45,1234,5,30,1012,0*hh`. XCSoar's Levil driver reads all seven fields or
//! none, and names the heading magnetic: ours is the true heading (the box has no magnetic
//! model; docs/gdl90.md says so). A field has no "unknown" value, so a sentence goes out
//! only while roll, pitch, heading and load factor are all known: otherwise none, and the
//! app marks the attitude unavailable.

use crate::gdl90::AhrsValues;

/// The sentence for `a` (with its CR LF), or `None` while any of roll, pitch, heading and
/// load factor is unknown or out of range.
#[must_use]
pub fn sentence(a: &AhrsValues) -> Option<String> {
    let whole = |v: Option<f64>, scale: f64, limit: f64| {
        v.filter(|x| x.is_finite() && x.abs() <= limit)
            .map(|x| (x * scale).round() as i64)
    };
    let roll = whole(a.roll_deg, 10.0, 180.0)?;
    let pitch = whole(a.pitch_deg, 10.0, 90.0)?;
    let heading = whole(a.heading_true_deg.map(|h| h.rem_euclid(360.0)), 10.0, 360.0)? % 3600;
    let load = whole(a.load_g, 1000.0, 30.0)?;
    // Without a ball or a rate (none in the data) they read as centred and steady.
    let slip = whole(a.slip_deg, 10.0, 90.0).unwrap_or(0);
    let rate = whole(a.turn_rate_dps, 10.0, 3000.0).unwrap_or(0);
    let body = format!("RPYL,{roll},{pitch},{heading},{slip},{rate},{load},0");
    let sum = crate::sensor::framing::nmea_checksum(body.as_bytes());
    Some(format!("${body}*{sum:02X}\r\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn known() -> AhrsValues {
        AhrsValues {
            roll_deg: Some(-12.34),
            pitch_deg: Some(4.46),
            heading_true_deg: Some(359.97),
            slip_deg: Some(0.5),
            turn_rate_dps: Some(3.0),
            load_g: Some(1.0124),
        }
    }

    #[test]
    fn a_sentence_in_whole_tenths_with_its_checksum() {
        let s = sentence(&known()).unwrap_or_default();
        assert!(s.starts_with("$RPYL,-123,45,0,5,30,1012,0*"), "{s}");
        assert!(s.ends_with("\r\n"));
        let (body, sum) = s[1..s.len() - 2].split_once('*').unwrap_or_default();
        let x = body.bytes().fold(0u8, |a, b| a ^ b);
        assert_eq!(format!("{x:02X}"), sum);
    }

    #[test]
    fn nothing_while_an_attitude_field_or_the_g_is_unknown() {
        for f in [
            |a: &mut AhrsValues| a.roll_deg = None,
            |a: &mut AhrsValues| a.pitch_deg = Some(f64::NAN),
            |a: &mut AhrsValues| a.heading_true_deg = None,
            |a: &mut AhrsValues| a.load_g = None,
        ] {
            let mut a = known();
            f(&mut a);
            assert_eq!(sentence(&a), None, "{a:?}");
        }
        let mut a = known();
        a.slip_deg = None;
        a.turn_rate_dps = None;
        assert!(sentence(&a).is_some_and(|s| s.starts_with("$RPYL,-123,45,0,0,0,1012,0*")));
    }
}
