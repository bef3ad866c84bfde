//! The controls that change the box, over HTTP (`POST /api/…`), behind a pairing code:
//! the code is six random digits made when `live --serve` starts, printed on its console
//! and shown in its window; a request carries it in the `X-Pairing-Code` header.
//!
//! - `POST /api/pair` → 204 when the code is right (the page checks a typed code);
//! - `POST /api/level[?secs=N]` → 202, a level measurement starts (30 s, or N from 5 to
//!   300);
//! - `POST /api/record/start` → 202, a new recording starts;
//! - `POST /api/record/stop` → 202, the recording is finished.
//!
//! A missing or wrong code gets 403; five wrong codes from one address within
//! [`FAIL_WINDOW_SECS`] get that address 429 on every control until the window has passed.
//! Codes are compared in constant time. A command is handed to the live session without
//! waiting (503 when its queue is full); what it did shows in the state stream
//! (`State::controls`). A replay has nothing to change: every control answers 409 there,
//! with or without a code.

use crate::sensor::control::{Command, Controls, DEFAULT_LEVEL_SECS, LEVEL_SECS, Refusal};
use std::net::IpAddr;
use std::time::{Duration, Instant};

/// Wrong codes from one address within [`FAIL_WINDOW_SECS`] before it gets 429.
pub const MAX_FAILS: u32 = 5;
/// The rate limit's window, s.
pub const FAIL_WINDOW_SECS: u64 = 60;
/// Addresses the rate limit remembers; the one seen longest ago is forgotten first.
pub const MAX_PEERS: usize = 256;
/// The longest body a control request may carry (it is read and ignored), bytes.
pub const MAX_BODY_BYTES: usize = 1024;
/// Digits of a pairing code.
pub const CODE_DIGITS: usize = 6;

/// What a box lets the page change.
pub enum BoxAccess {
    /// A replay: nothing (409 on every control).
    Replay,
    /// A live session: its controls, behind `code`.
    Live {
        /// The pairing code.
        code: String,
        /// The session's controls.
        controls: Controls,
    },
}

impl BoxAccess {
    /// The pairing code, for a live box.
    #[must_use]
    pub fn pairing_code(&self) -> Option<&str> {
        match self {
            Self::Replay => None,
            Self::Live { code, .. } => Some(code),
        }
    }
}

/// A new pairing code: [`CODE_DIGITS`] decimal digits from the operating system's CSPRNG,
/// uniform (no modulo bias).
///
/// # Errors
/// When the operating system gives no random numbers.
pub fn pairing_code() -> Result<String, getrandom::Error> {
    // The largest multiple of 10^6 below 2^32: draws at or above it are drawn again.
    const LIMIT: u32 = u32::MAX - u32::MAX % 1_000_000;
    loop {
        let x = getrandom::u32()?;
        if x < LIMIT {
            return Ok(format!("{:06}", x % 1_000_000));
        }
    }
}

/// Whether `given` equals `want`, in time that depends only on their lengths: every byte is
/// looked at, whatever the first difference. Different lengths are simply not equal.
#[must_use]
pub fn codes_match(given: &[u8], want: &[u8]) -> bool {
    if given.len() != want.len() {
        return false;
    }
    let diff = given
        .iter()
        .zip(want)
        .fold(0u8, |acc, (a, b)| acc | (a ^ b));
    // Keeps the compiler from turning the fold into an early exit.
    std::hint::black_box(diff) == 0
}

/// Which control a request asked for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Action {
    /// Check the code.
    Pair,
    /// Level for the seconds asked (or why they are not seconds).
    Level(Result<u32, String>),
    /// Start recording.
    RecordStart,
    /// Stop recording.
    RecordStop,
}

impl Action {
    /// The control at `path` (with its query), if it is one.
    #[must_use]
    pub fn of_path(path: &str) -> Option<Self> {
        let (path, query) = path.split_once('?').unwrap_or((path, ""));
        match path {
            "/api/pair" => Some(Self::Pair),
            "/api/level" => Some(Self::Level(level_secs(query))),
            "/api/record/start" => Some(Self::RecordStart),
            "/api/record/stop" => Some(Self::RecordStop),
            _ => None,
        }
    }
}

fn level_secs(query: &str) -> Result<u32, String> {
    let mut secs = DEFAULT_LEVEL_SECS;
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        if key != "secs" {
            continue;
        }
        secs = value
            .parse::<u32>()
            .ok()
            .filter(|s| LEVEL_SECS.contains(s))
            .ok_or_else(|| {
                format!(
                    "secs must be a whole number of seconds from {} to {}, not `{}`",
                    LEVEL_SECS.start(),
                    LEVEL_SECS.end(),
                    value.chars().take(16).collect::<String>()
                )
            })?;
    }
    Ok(secs)
}

struct Peer {
    ip: IpAddr,
    window_start: Instant,
    fails: u32,
    last_seen: Instant,
}

/// Wrong codes per address, bounded to [`MAX_PEERS`] addresses.
#[derive(Default)]
pub struct Limiter {
    peers: Vec<Peer>,
}

impl Limiter {
    /// How long `ip` must still wait, when it has had [`MAX_FAILS`] wrong codes within the
    /// window.
    pub fn blocked(&mut self, ip: IpAddr, now: Instant) -> Option<Duration> {
        let window = Duration::from_secs(FAIL_WINDOW_SECS);
        let p = self.peers.iter_mut().find(|p| p.ip == ip)?;
        let since = now.saturating_duration_since(p.window_start);
        if since >= window {
            p.fails = 0;
            return None;
        }
        (p.fails >= MAX_FAILS).then(|| window.saturating_sub(since))
    }

    /// `ip` sent a wrong code.
    pub fn fail(&mut self, ip: IpAddr, now: Instant) {
        let window = Duration::from_secs(FAIL_WINDOW_SECS);
        if let Some(p) = self.peers.iter_mut().find(|p| p.ip == ip) {
            if now.saturating_duration_since(p.window_start) >= window {
                p.window_start = now;
                p.fails = 0;
            }
            p.fails += 1;
            p.last_seen = now;
            return;
        }
        if self.peers.len() >= MAX_PEERS
            && let Some(oldest) = self
                .peers
                .iter()
                .enumerate()
                .min_by_key(|(_, p)| p.last_seen)
                .map(|(i, _)| i)
        {
            self.peers.swap_remove(oldest);
        }
        self.peers.push(Peer {
            ip,
            window_start: now,
            fails: 1,
            last_seen: now,
        });
    }

    /// `ip` sent the right code: its wrong ones are forgotten.
    pub fn succeed(&mut self, ip: IpAddr) {
        self.peers.retain(|p| p.ip != ip);
    }

    /// Addresses remembered now.
    #[must_use]
    pub fn len(&self) -> usize {
        self.peers.len()
    }

    /// Whether none is remembered.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.peers.is_empty()
    }
}

/// An answer to a control: status line, a sentence (none for 204), extra header lines.
#[derive(Debug, PartialEq, Eq)]
pub struct Answer {
    /// `202 Accepted`, …
    pub status: &'static str,
    /// What happened, for a person.
    pub text: String,
    /// Extra header lines, each ending in `\r\n`.
    pub headers: String,
}

fn answer(status: &'static str, text: impl Into<String>) -> Answer {
    Answer {
        status,
        text: text.into(),
        headers: String::new(),
    }
}

/// Carries out `action` from `ip` with `code` (the `X-Pairing-Code` header, if any).
pub fn handle(
    access: &BoxAccess,
    limiter: &std::sync::Mutex<Limiter>,
    ip: IpAddr,
    action: &Action,
    code: Option<&[u8]>,
) -> Answer {
    let BoxAccess::Live {
        code: want,
        controls,
    } = access
    else {
        return answer(
            "409 Conflict",
            "this box is replaying a recording: a replay has nothing to change",
        );
    };
    let now = Instant::now();
    let mut limiter = limiter
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(wait) = limiter.blocked(ip, now) {
        let secs = wait.as_secs() + 1;
        return Answer {
            status: "429 Too Many Requests",
            text: format!("too many wrong pairing codes from {ip}: try again in {secs} s"),
            headers: format!("Retry-After: {secs}\r\n"),
        };
    }
    match code.map(<[u8]>::trim_ascii) {
        None | Some([]) => {
            return answer(
                "403 Forbidden",
                "this control needs the pairing code (header X-Pairing-Code): the box prints it on its console and shows it in its window",
            );
        }
        Some(given) if !codes_match(given, want.as_bytes()) => {
            limiter.fail(ip, now);
            return answer("403 Forbidden", "wrong pairing code");
        }
        Some(_) => limiter.succeed(ip),
    }
    drop(limiter);
    let (command, accepted) = match action {
        Action::Pair => return answer("204 No Content", ""),
        Action::Level(Err(why)) => return answer("400 Bad Request", why.clone()),
        Action::Level(Ok(secs)) => (
            Command::Level { secs: *secs },
            format!(
                "levelling for {secs} s: hold the aircraft still; the result shows on the page"
            ),
        ),
        Action::RecordStart => (
            Command::RecordStart,
            "recording starts; its file name shows on the page".to_owned(),
        ),
        Action::RecordStop => (
            Command::RecordStop,
            "the recording is being finished".to_owned(),
        ),
    };
    match controls.request(command) {
        Ok(()) => answer("202 Accepted", accepted),
        Err(Refusal::Conflict(why)) => answer("409 Conflict", why),
        Err(Refusal::Busy(why)) => {
            let mut a = answer("503 Service Unavailable", why);
            a.headers.push_str("Retry-After: 1\r\n");
            a
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::Ipv4Addr;

    #[test]
    fn codes_match_only_when_equal() {
        assert!(codes_match(b"123456", b"123456"));
        assert!(codes_match(b"", b""));
        // A difference in any one place, and in the last bit of a byte.
        for i in 0..6 {
            let mut c = *b"123456";
            c[i] ^= 1;
            assert!(!codes_match(&c, b"123456"), "{i}");
        }
        // Prefixes and extensions are not the code.
        assert!(!codes_match(b"12345", b"123456"));
        assert!(!codes_match(b"1234567", b"123456"));
        assert!(!codes_match(b"", b"123456"));
    }

    #[test]
    fn pairing_codes_are_six_digits_and_differ() {
        let codes: Vec<String> = (0..20).map(|_| pairing_code().unwrap()).collect();
        for c in &codes {
            assert!(
                c.len() == CODE_DIGITS && c.bytes().all(|b| b.is_ascii_digit()),
                "{c}"
            );
        }
        let distinct: std::collections::BTreeSet<_> = codes.iter().collect();
        // 20 draws of 10^6: a repeat has odds of 2e-4.
        assert!(distinct.len() >= 19, "{codes:?}");
    }

    #[test]
    fn five_wrong_codes_block_an_address_for_the_window() {
        let mut l = Limiter::default();
        let a = IpAddr::V4(Ipv4Addr::new(10, 0, 0, 1));
        let b = IpAddr::V4(Ipv4Addr::new(10, 0, 0, 2));
        let t0 = Instant::now();
        for _ in 0..MAX_FAILS - 1 {
            l.fail(a, t0);
        }
        assert_eq!(l.blocked(a, t0), None);
        l.fail(a, t0);
        let wait = l.blocked(a, t0 + Duration::from_secs(10)).unwrap();
        assert_eq!(wait, Duration::from_secs(FAIL_WINDOW_SECS - 10));
        // Others are not blocked; the window passes.
        assert_eq!(l.blocked(b, t0), None);
        assert_eq!(
            l.blocked(a, t0 + Duration::from_secs(FAIL_WINDOW_SECS)),
            None
        );
        // Bounded: the address seen longest ago goes first.
        for i in 0..MAX_PEERS as u32 + 10 {
            l.fail(
                IpAddr::V4(Ipv4Addr::from(0x0b00_0000 + i)),
                t0 + Duration::from_millis(u64::from(i) + 1),
            );
        }
        assert_eq!(l.len(), MAX_PEERS);
    }

    #[test]
    fn level_seconds_are_checked() {
        assert_eq!(
            Action::of_path("/api/level"),
            Some(Action::Level(Ok(DEFAULT_LEVEL_SECS)))
        );
        assert_eq!(
            Action::of_path("/api/level?secs=5"),
            Some(Action::Level(Ok(5)))
        );
        for bad in ["4", "301", "1e3", "-5", "", "9999999999999"] {
            let Some(Action::Level(Err(why))) = Action::of_path(&format!("/api/level?secs={bad}"))
            else {
                panic!("{bad}");
            };
            assert!(why.contains("from 5 to 300"), "{why}");
        }
        assert_eq!(Action::of_path("/api/levelx"), None);
        assert_eq!(
            Action::of_path("/api/record/stop"),
            Some(Action::RecordStop)
        );
    }
}
