//! GDL90 for EFB apps (the FAA's GDL 90 Data Interface Specification, 560-1058-00 Rev A,
//! §2.2): the frame and its check, and the messages. The first part of the issue "GPS fix
//! and GDL90": framing, the FCS and the Heartbeat, each checked against the ICD's own
//! example; the other messages and the UDP sender are still to come (docs/gdl90.md).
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
}
