//! Finding frames in a serial byte stream that mixes NMEA 0183 lines and UBX binary frames.
//!
//! Hand-written: the `ublox` crate's parser keeps its own buffer and only knows UBX, and the
//! `nmea` crate parses one sentence at a time; a port carries both interleaved, with junk
//! between them. The framer checks every checksum itself and, when a candidate frame fails,
//! gives up only its first byte and scans on, so a junk run that ends in a partial sync
//! sequence (a lone 0xB5, a stray `$`) never costs the good frame after it.

/// Longest UBX payload accepted (the largest of the messages decoded here, ESF-RAW, is
/// 1240 bytes in protocol 27).
pub const MAX_UBX_PAYLOAD: usize = 1240;
/// Longest NMEA line accepted, `$` to `\n` (the standard's 82 plus room for long
/// proprietary sentences).
pub const MAX_NMEA_LINE: usize = 128;

/// One frame whose checksum is right.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Frame {
    /// An NMEA line from `$` to before `*`, checksum verified (e.g. `$GPHDT,274.07,T`),
    /// and the whole sentence (with `*hh`).
    Nmea {
        /// The sentence without the checksum.
        body: String,
        /// The sentence as received, without the line end.
        line: String,
    },
    /// A UBX frame, checksum verified.
    Ubx {
        /// Message class.
        class: u8,
        /// Message id.
        id: u8,
        /// Payload.
        payload: Vec<u8>,
    },
}

/// What the framer saw, counted since it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameCounters {
    /// Frames with a good checksum.
    pub frames: u64,
    /// Candidate frames (a sync sequence and a complete length) with a wrong checksum.
    pub bad_checksum: u64,
    /// Bytes that belonged to no good frame.
    pub junk_bytes: u64,
    /// Times a good frame followed junk: the decoder lost and found the stream.
    pub resyncs: u64,
}

/// Incremental framer: [`Framer::push`] bytes as they arrive, then take frames with
/// [`Framer::next_frame`] until it returns `None`.
#[derive(Debug, Default)]
pub struct Framer {
    buf: Vec<u8>,
    /// Scan position in `buf`.
    pos: usize,
    in_junk: bool,
    counters: FrameCounters,
}

enum Scan {
    /// A good frame of this many bytes at the position.
    Frame(Frame, usize),
    /// Not a frame here: skip one byte. `checksum` when it was a complete candidate with a
    /// wrong checksum.
    Skip { checksum: bool },
    /// Could be a frame: wait for more bytes.
    Wait,
}

fn ubx_checksum(bytes: &[u8]) -> (u8, u8) {
    let (mut a, mut b) = (0u8, 0u8);
    for &x in bytes {
        a = a.wrapping_add(x);
        b = b.wrapping_add(a);
    }
    (a, b)
}

/// The NMEA checksum: XOR of the bytes between `$` and `*`.
#[must_use]
pub fn nmea_checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |c, b| c ^ b)
}

fn hex(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'A'..=b'F' => Some(b - b'A' + 10),
        b'a'..=b'f' => Some(b - b'a' + 10),
        _ => None,
    }
}

fn scan_ubx(b: &[u8]) -> Scan {
    if b.len() < 2 {
        return Scan::Wait;
    }
    if b[1] != 0x62 {
        return Scan::Skip { checksum: false };
    }
    if b.len() < 6 {
        return Scan::Wait;
    }
    let len = usize::from(u16::from_le_bytes([b[4], b[5]]));
    if len > MAX_UBX_PAYLOAD {
        return Scan::Skip { checksum: false };
    }
    let total = 8 + len;
    if b.len() < total {
        return Scan::Wait;
    }
    let (ca, cb) = ubx_checksum(&b[2..6 + len]);
    if (ca, cb) != (b[6 + len], b[7 + len]) {
        return Scan::Skip { checksum: true };
    }
    Scan::Frame(
        Frame::Ubx {
            class: b[2],
            id: b[3],
            payload: b[6..6 + len].to_vec(),
        },
        total,
    )
}

fn scan_nmea(b: &[u8]) -> Scan {
    // `$`, printable ASCII up to `*hh`, then `\r\n` or `\n`.
    let limit = b.len().min(MAX_NMEA_LINE);
    for i in 1..limit {
        let c = b[i];
        if c == b'*' {
            if b.len() < i + 3 {
                return Scan::Wait;
            }
            let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) else {
                return Scan::Skip { checksum: false };
            };
            // The line must end here (a `\r` or `\n`); wait for it.
            let mut end = i + 3;
            match b.get(end) {
                None => return Scan::Wait,
                Some(b'\r') => {
                    end += 1;
                    match b.get(end) {
                        None => return Scan::Wait,
                        Some(b'\n') => end += 1,
                        Some(_) => {}
                    }
                }
                Some(b'\n') => end += 1,
                Some(_) => return Scan::Skip { checksum: false },
            }
            if nmea_checksum(&b[1..i]) != (h << 4 | l) {
                return Scan::Skip { checksum: true };
            }
            // Printable ASCII only, checked above; from_utf8 cannot fail.
            let body = String::from_utf8_lossy(&b[..i]).into_owned();
            let line = String::from_utf8_lossy(&b[..i + 3]).into_owned();
            return Scan::Frame(Frame::Nmea { body, line }, end);
        }
        if !(0x20..0x7f).contains(&c) || c == b'$' {
            return Scan::Skip { checksum: false };
        }
    }
    if b.len() < MAX_NMEA_LINE {
        Scan::Wait
    } else {
        Scan::Skip { checksum: false }
    }
}

/// Whether a complete frame with a good checksum starts somewhere after the first byte.
fn good_frame_after_start(b: &[u8]) -> bool {
    (1..b.len()).any(|j| {
        let scan = match b[j] {
            0xB5 => scan_ubx(&b[j..]),
            b'$' => scan_nmea(&b[j..]),
            _ => return false,
        };
        matches!(scan, Scan::Frame(..))
    })
}

impl Framer {
    /// An empty framer.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty framer that goes on counting from `counters` (a reconnected port).
    #[must_use]
    pub fn new_with_counters(counters: FrameCounters) -> Self {
        Self {
            counters,
            ..Self::default()
        }
    }

    /// The counters so far.
    #[must_use]
    pub fn counters(&self) -> FrameCounters {
        self.counters
    }

    /// Appends bytes read from the port.
    pub fn push(&mut self, bytes: &[u8]) {
        // Drop what was consumed before growing.
        if self.pos > 0 && self.pos >= self.buf.len() / 2 {
            self.buf.drain(..self.pos);
            self.pos = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// The next good frame in what has been pushed, if a complete one is there.
    pub fn next_frame(&mut self) -> Option<Frame> {
        while self.pos < self.buf.len() {
            let rest = &self.buf[self.pos..];
            let scan = match rest[0] {
                0xB5 => scan_ubx(rest),
                b'$' => scan_nmea(rest),
                _ => Scan::Skip { checksum: false },
            };
            match scan {
                Scan::Frame(frame, len) => {
                    self.pos += len;
                    self.counters.frames += 1;
                    if self.in_junk {
                        self.counters.resyncs += 1;
                        self.in_junk = false;
                    }
                    return Some(frame);
                }
                Scan::Skip { checksum } => {
                    if checksum {
                        self.counters.bad_checksum += 1;
                    }
                    self.counters.junk_bytes += 1;
                    self.in_junk = true;
                    self.pos += 1;
                }
                Scan::Wait => {
                    // A UBX header whose long payload has not all come yet may be junk that
                    // looks like one; a complete good frame inside the bytes it would span
                    // says it is, and then it must not hold that frame up.
                    if rest[0] == 0xB5 && rest.len() > 6 && good_frame_after_start(rest) {
                        self.counters.junk_bytes += 1;
                        self.in_junk = true;
                        self.pos += 1;
                        continue;
                    }
                    return None;
                }
            }
        }
        None
    }
}

/// Builds a UBX frame (sync, class, id, length, payload, checksum): for tests and tools.
#[must_use]
pub fn ubx_frame(class: u8, id: u8, payload: &[u8]) -> Vec<u8> {
    let len = u16::try_from(payload.len()).unwrap_or(u16::MAX);
    let mut f = vec![0xB5, 0x62, class, id];
    f.extend_from_slice(&len.to_le_bytes());
    f.extend_from_slice(payload);
    let (a, b) = ubx_checksum(&f[2..]);
    f.extend_from_slice(&[a, b]);
    f
}

/// Builds an NMEA line `$BODY*hh\r\n` from `BODY` (without the `$`).
#[must_use]
pub fn nmea_line(body: &str) -> String {
    format!("${body}*{:02X}\r\n", nmea_checksum(body.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(bytes: &[u8]) -> (Vec<Frame>, FrameCounters) {
        let mut f = Framer::new();
        f.push(bytes);
        let mut out = Vec::new();
        while let Some(x) = f.next_frame() {
            out.push(x);
        }
        (out, f.counters())
    }

    #[test]
    fn finds_nmea_and_ubx_between_junk() {
        let ubx = ubx_frame(0x01, 0x05, &[1, 2, 3]);
        let mut s = b"junk\xB5".to_vec();
        s.extend_from_slice(&ubx);
        s.extend_from_slice(b"$$");
        s.extend_from_slice(nmea_line("GPHDT,274.07,T").as_bytes());
        s.push(0xB5);
        s.extend_from_slice(&ubx);
        let (f, c) = frames(&s);
        assert_eq!(f.len(), 3, "{f:?}");
        assert!(matches!(&f[0], Frame::Ubx { class: 1, id: 5, payload } if payload == &[1, 2, 3]));
        assert!(matches!(&f[1], Frame::Nmea { body, .. } if body == "$GPHDT,274.07,T"));
        assert_eq!(c.resyncs, 3);
        assert_eq!(c.junk_bytes, 5 + 2 + 1);
    }

    #[test]
    fn a_bad_checksum_costs_only_its_own_frame() {
        let good = ubx_frame(0x01, 0x05, &[9; 8]);
        let mut bad = good.clone();
        bad[7] ^= 0xFF;
        let mut s = bad.clone();
        s.extend_from_slice(&good);
        let line = nmea_line("GPHDT,10.0,T").replace('*', "*0");
        s.extend_from_slice(line.as_bytes());
        s.extend_from_slice(nmea_line("GPHDT,11.0,T").as_bytes());
        let (f, c) = frames(&s);
        assert_eq!(f.len(), 2, "{f:?}");
        assert_eq!(c.bad_checksum, 1);
    }

    #[test]
    fn a_junk_header_claiming_a_long_payload_does_not_hold_up_good_frames() {
        // B5 62 with a length of 1000: the framer cannot know yet that it is junk…
        let mut s = vec![0xB5, 0x62, 0x01, 0x05, 0xE8, 0x03];
        s.extend_from_slice(nmea_line("GPHDT,12.5,T").as_bytes());
        let (f, _) = frames(&s);
        // … but a good frame after it shows it is.
        assert_eq!(f.len(), 1, "{f:?}");
    }

    #[test]
    fn split_at_every_byte_gives_the_same_frames() {
        let mut s = nmea_line("GPHDT,274.07,T").into_bytes();
        s.extend_from_slice(&ubx_frame(0x10, 0x03, &[0; 12]));
        s.extend_from_slice(b"\x00\xB5\x62\xFF");
        s.extend_from_slice(nmea_line("PASHR,HPR,1,2,3").as_bytes());
        let (all, _) = frames(&s);
        assert_eq!(all.len(), 3);
        for cut in 0..=s.len() {
            let mut f = Framer::new();
            let mut got = Vec::new();
            for part in [&s[..cut], &s[cut..]] {
                f.push(part);
                while let Some(x) = f.next_frame() {
                    got.push(x);
                }
            }
            assert_eq!(got, all, "cut at {cut}");
        }
    }
}
