//! ForeFlight's discovery (`--gdl90-discover`): an EFB app on the box's Wi-Fi broadcasts
//! a small JSON object on UDP 63093 every 5 s, `{"App":"ForeFlight","GDL90":{"port":4000}}`,
//! and a GDL90 device answers by sending its datagrams, unicast, to the broadcaster's
//! address at the port it names.
//!
//! What a broadcast can make the box do is bounded, so that a stranger cannot point its
//! traffic somewhere else or grow its memory:
//! - only a sender on one of the box's own subnets is taken (its interfaces' addresses and
//!   netmasks, read again at most once a second when an unknown sender is heard), and the
//!   GDL90 goes to that sender's own address: a broadcast can name a port, never a host;
//! - at most [`MAX_CLIENTS`] at once; a broadcast from one more is ignored and counted
//!   until one of them is forgotten;
//! - a client silent for the forget time (default [`FORGET_AFTER_SECS`], three missed
//!   broadcasts) is forgotten and sent nothing more;
//! - a broadcast longer than [`MAX_BROADCAST_BYTES`], or one that is not a JSON object
//!   with an integer `GDL90.port` from 1 to 65535, is ignored and counted.
//!
//! Each client found or forgotten is said on stderr, and so are the ignored broadcasts'
//! counts (at most once a second).

use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// ForeFlight's discovery port.
pub const DISCOVERY_PORT: u16 = 63093;
/// The most discovered clients at once.
pub const MAX_CLIENTS: usize = 16;
/// The longest broadcast read, bytes (ForeFlight's is about 45).
pub const MAX_BROADCAST_BYTES: usize = 1024;
/// A client silent for this long is forgotten, s (ForeFlight broadcasts every 5 s).
pub const FORGET_AFTER_SECS: f64 = 15.0;
/// The longest app name kept (for the stderr lines), characters.
const MAX_APP_CHARS: usize = 32;

/// One of the box's subnets: an interface's address and its prefix length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Subnet {
    /// The interface's address.
    pub addr: IpAddr,
    /// The netmask's length, bits.
    pub prefix: u8,
}

impl Subnet {
    /// Whether `ip` is on this subnet (an IPv4 address mapped into IPv6 counts as IPv4).
    #[must_use]
    pub fn contains(&self, ip: IpAddr) -> bool {
        match (self.addr, ip.to_canonical()) {
            (IpAddr::V4(a), IpAddr::V4(b)) => {
                let mask = u32::MAX.checked_shl(32 - u32::from(self.prefix.min(32)));
                let mask = mask.unwrap_or(0);
                u32::from(a) & mask == u32::from(b) & mask
            }
            (IpAddr::V6(a), IpAddr::V6(b)) => {
                let mask = u128::MAX.checked_shl(128 - u32::from(self.prefix.min(128)));
                let mask = mask.unwrap_or(0);
                u128::from(a) & mask == u128::from(b) & mask
            }
            _ => false,
        }
    }
}

/// The box's subnets, from its interfaces (`getifaddrs`).
///
/// # Errors
/// The OS's error.
#[cfg(unix)]
pub fn own_subnets() -> std::io::Result<Vec<Subnet>> {
    let mut out = Vec::new();
    for i in nix::ifaddrs::getifaddrs().map_err(std::io::Error::from)? {
        let (Some(addr), Some(mask)) = (i.address, i.netmask) else {
            continue;
        };
        let pair = match (addr.as_sockaddr_in(), mask.as_sockaddr_in()) {
            (Some(a), Some(m)) => Some((IpAddr::V4(a.ip()), u32::from(m.ip()).count_ones())),
            _ => match (addr.as_sockaddr_in6(), mask.as_sockaddr_in6()) {
                (Some(a), Some(m)) => Some((IpAddr::V6(a.ip()), u128::from(m.ip()).count_ones())),
                _ => None,
            },
        };
        if let Some((addr, bits)) = pair {
            out.push(Subnet {
                addr,
                prefix: u8::try_from(bits).unwrap_or(0),
            });
        }
    }
    Ok(out)
}

/// The box's subnets: not known on this OS, so discovery cannot start.
///
/// # Errors
/// Always: the interfaces cannot be read here.
#[cfg(not(unix))]
pub fn own_subnets() -> std::io::Result<Vec<Subnet>> {
    Err(std::io::Error::other(
        "the box's subnets cannot be read on this OS",
    ))
}

/// Why a broadcast was ignored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ignored {
    /// Not a JSON object with an integer `GDL90.port` from 1 to 65535.
    Malformed,
    /// Longer than [`MAX_BROADCAST_BYTES`].
    Oversized,
    /// From an address on none of the box's subnets.
    Foreign,
    /// [`MAX_CLIENTS`] are known already.
    Full,
}

/// What one broadcast did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Heard {
    /// A new client: GDL90 goes to it from now on.
    New {
        /// Where the GDL90 goes.
        to: SocketAddr,
        /// The app's name (`App`, cut to 32 characters).
        app: String,
    },
    /// A known client broadcast again.
    Renewed,
    /// Nothing done.
    Ignored(Ignored),
}

/// The counts of ignored broadcasts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Not a JSON object with a port.
    pub malformed: u64,
    /// Too long.
    pub oversized: u64,
    /// From off the box's subnets.
    pub foreign: u64,
    /// Over [`MAX_CLIENTS`].
    pub full: u64,
}

impl Counts {
    /// Every ignored broadcast.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.malformed + self.oversized + self.foreign + self.full
    }

    fn count(&mut self, why: Ignored) {
        let n = match why {
            Ignored::Malformed => &mut self.malformed,
            Ignored::Oversized => &mut self.oversized,
            Ignored::Foreign => &mut self.foreign,
            Ignored::Full => &mut self.full,
        };
        *n += 1;
    }
}

/// The app name and GDL90 port of a broadcast.
///
/// # Errors
/// [`Ignored::Oversized`] or [`Ignored::Malformed`].
pub fn parse(bytes: &[u8]) -> Result<(String, u16), Ignored> {
    if bytes.len() > MAX_BROADCAST_BYTES {
        return Err(Ignored::Oversized);
    }
    let v: serde_json::Value = serde_json::from_slice(bytes).map_err(|_| Ignored::Malformed)?;
    let port = v
        .get("GDL90")
        .and_then(|g| g.get("port"))
        .and_then(serde_json::Value::as_u64)
        .and_then(|p| u16::try_from(p).ok())
        .filter(|p| *p != 0)
        .ok_or(Ignored::Malformed)?;
    let app = v
        .get("App")
        .and_then(serde_json::Value::as_str)
        .unwrap_or("an EFB app");
    let app: String = app
        .chars()
        .filter(|c| !c.is_control())
        .take(MAX_APP_CHARS)
        .collect();
    Ok((app, port))
}

#[derive(Debug)]
struct Client {
    to: SocketAddr,
    app: String,
    last: Instant,
}

/// The discovered clients.
#[derive(Debug)]
pub struct Clients {
    known: Vec<Client>,
    forget_after: Duration,
    counts: Counts,
}

impl Clients {
    /// No clients; each is forgotten after `forget_after` of silence.
    #[must_use]
    pub fn new(forget_after: Duration) -> Self {
        Self {
            known: Vec::new(),
            forget_after,
            counts: Counts::default(),
        }
    }

    /// Takes a broadcast of `bytes` from `from` at `now`; `subnets` are the box's. The
    /// silent are forgotten by [`Clients::forget`] alone (the sender calls it every tick,
    /// through [`Listener::targets`], and says who went), never here without a word.
    pub fn heard(&mut self, from: IpAddr, bytes: &[u8], now: Instant, subnets: &[Subnet]) -> Heard {
        let heard = self.take(from.to_canonical(), bytes, now, subnets);
        if let Heard::Ignored(why) = heard {
            self.counts.count(why);
        }
        heard
    }

    fn take(&mut self, from: IpAddr, bytes: &[u8], now: Instant, subnets: &[Subnet]) -> Heard {
        let (app, port) = match parse(bytes) {
            Ok(p) => p,
            Err(why) => return Heard::Ignored(why),
        };
        if !subnets.iter().any(|s| s.contains(from)) {
            return Heard::Ignored(Ignored::Foreign);
        }
        let to = SocketAddr::new(from, port);
        if let Some(c) = self.known.iter_mut().find(|c| c.to == to) {
            c.last = now;
            return Heard::Renewed;
        }
        if self.known.len() >= MAX_CLIENTS {
            return Heard::Ignored(Ignored::Full);
        }
        self.known.push(Client {
            to,
            app: app.clone(),
            last: now,
        });
        Heard::New { to, app }
    }

    /// Forgets the clients silent at `now`, and says which (address and app).
    pub fn forget(&mut self, now: Instant) -> Vec<(SocketAddr, String)> {
        let mut gone = Vec::new();
        let forget_after = self.forget_after;
        self.known.retain(|c| {
            let keep = now.saturating_duration_since(c.last) < forget_after;
            if !keep {
                gone.push((c.to, c.app.clone()));
            }
            keep
        });
        gone
    }

    /// Where GDL90 goes now.
    #[must_use]
    pub fn targets(&self) -> Vec<SocketAddr> {
        self.known.iter().map(|c| c.to).collect()
    }

    /// The ignored broadcasts so far.
    #[must_use]
    pub fn counts(&self) -> Counts {
        self.counts
    }
}

/// The listener: a thread that reads broadcasts into shared [`Clients`].
pub struct Listener {
    /// The clients it found, for the sender.
    pub clients: Arc<Mutex<Clients>>,
    /// The address it listens on.
    pub addr: SocketAddr,
    _worker: super::Worker,
}

impl Listener {
    /// Listens at `addr` (ForeFlight broadcasts to port [`DISCOVERY_PORT`]).
    ///
    /// # Errors
    /// The OS's error when the port cannot be bound or the box's subnets cannot be read.
    pub fn start(addr: SocketAddr, forget_after: Duration) -> std::io::Result<Self> {
        let subnets = own_subnets()?;
        let socket = UdpSocket::bind(addr)?;
        socket.set_read_timeout(Some(Duration::from_millis(200)))?;
        let addr = socket.local_addr()?;
        let clients = Arc::new(Mutex::new(Clients::new(forget_after)));
        let c2 = Arc::clone(&clients);
        let worker = super::Worker::spawn("gdl90-discover", move |stop| {
            listen(&socket, &c2, stop, subnets);
        })?;
        Ok(Self {
            clients,
            addr,
            _worker: worker,
        })
    }

    /// Where GDL90 goes now, the silent clients forgotten first (and said on stderr).
    #[must_use]
    pub fn targets(&self) -> Vec<SocketAddr> {
        let mut c = self.clients.lock().unwrap_or_else(PoisonError::into_inner);
        for (to, app) in c.forget(Instant::now()) {
            eprintln!("GDL90: {app} at {to} silent, forgotten");
        }
        c.targets()
    }
}

fn listen(
    socket: &UdpSocket,
    clients: &Mutex<Clients>,
    stop: &AtomicBool,
    mut subnets: Vec<Subnet>,
) {
    // One byte more than the longest taken: a datagram that fills it is too long.
    let mut buf = vec![0u8; MAX_BROADCAST_BYTES + 1];
    let mut subnets_read = Instant::now();
    let mut said = Counts::default();
    let mut said_at: Option<Instant> = None;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if let Ok((n, from)) = socket.recv_from(&mut buf) {
            let ip = from.ip().to_canonical();
            // A sender on none of the known subnets: the interfaces may have changed
            // (Wi-Fi up after the box started); read them again, at most once a second.
            if !subnets.iter().any(|s| s.contains(ip))
                && now.duration_since(subnets_read) >= Duration::from_secs(1)
            {
                if let Ok(s) = own_subnets() {
                    subnets = s;
                }
                subnets_read = now;
            }
            let heard = clients
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .heard(ip, &buf[..n], now, &subnets);
            if let Heard::New { to, app } = heard {
                eprintln!("GDL90: {app} found at {to} (discovery)");
            }
        }
        let counts = clients
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .counts();
        if counts != said && said_at.is_none_or(|t| now.duration_since(t) >= Duration::from_secs(1))
        {
            eprintln!(
                "GDL90 discovery: {} broadcasts ignored ({} malformed, {} oversized, {} from off the box's subnets, {} over the {MAX_CLIENTS} clients)",
                counts.total(),
                counts.malformed,
                counts.oversized,
                counts.foreign,
                counts.full
            );
            said = counts;
            said_at = Some(now);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn net(s: &str, prefix: u8) -> Subnet {
        Subnet {
            addr: s
                .parse()
                .unwrap_or(IpAddr::V4(std::net::Ipv4Addr::UNSPECIFIED)),
            prefix,
        }
    }

    fn ip(s: &str) -> IpAddr {
        s.parse()
            .unwrap_or(IpAddr::V4(std::net::Ipv4Addr::UNSPECIFIED))
    }

    const FF: &[u8] = br#"{"App":"ForeFlight","GDL90":{"port":4000}}"#;

    #[test]
    fn a_subnet_holds_its_own_addresses_only() {
        let wifi = net("192.168.10.1", 24);
        assert!(wifi.contains(ip("192.168.10.77")));
        assert!(!wifi.contains(ip("192.168.11.77")));
        assert!(wifi.contains(ip("::ffff:192.168.10.9")), "mapped IPv4");
        assert!(net("10.0.0.1", 8).contains(ip("10.200.1.2")));
        assert!(!net("10.0.0.1", 32).contains(ip("10.0.0.2")));
        assert!(
            net("0.0.0.0", 0).contains(ip("8.8.8.8")),
            "a /0 holds everything"
        );
        assert!(net("fe80::1", 64).contains(ip("fe80::abcd")));
        assert!(!net("fe80::1", 64).contains(ip("fe81::1")));
        assert!(!wifi.contains(ip("fe80::1")), "no family crossing");
    }

    #[test]
    fn broadcasts_are_read_or_refused_with_their_reason() {
        assert_eq!(parse(FF), Ok(("ForeFlight".to_owned(), 4000)));
        assert_eq!(
            parse(br#"{"GDL90":{"port":4001}}"#),
            Ok(("an EFB app".to_owned(), 4001))
        );
        for bad in [
            &b"ForeFlight"[..],
            br#"{"App":"ForeFlight"}"#,
            br#"{"App":"ForeFlight","GDL90":{"port":0}}"#,
            br#"{"App":"ForeFlight","GDL90":{"port":65536}}"#,
            br#"{"App":"ForeFlight","GDL90":{"port":"4000"}}"#,
            br#"{"App":"ForeFlight","GDL90":{"port":-1}}"#,
            br#"{"App":"ForeFlight","GDL90":{"port":40.5}}"#,
            b"[4000]",
            b"\xff\xfe",
            b"",
        ] {
            assert_eq!(parse(bad), Err(Ignored::Malformed), "{bad:?}");
        }
        let mut long = FF.to_vec();
        long.resize(MAX_BROADCAST_BYTES + 1, b' ');
        assert_eq!(parse(&long), Err(Ignored::Oversized));
        long.truncate(MAX_BROADCAST_BYTES);
        assert!(
            parse(&long).is_ok(),
            "spaces after the object, within the limit"
        );
        // A name is cut and cleaned of control characters.
        let (app, _) =
            parse(format!(r#"{{"App":"{}\n","GDL90":{{"port":1}}}}"#, "x".repeat(100)).as_bytes())
                .unwrap_or_default();
        assert_eq!(app, "x".repeat(MAX_APP_CHARS));
    }

    #[test]
    fn clients_are_bounded_to_the_subnets_and_forgotten_when_silent() {
        let lan = [net("192.168.10.1", 24)];
        let t0 = Instant::now();
        let mut c = Clients::new(Duration::from_secs(15));
        assert_eq!(
            c.heard(ip("192.168.10.20"), FF, t0, &lan),
            Heard::New {
                to: "192.168.10.20:4000"
                    .parse()
                    .unwrap_or(SocketAddr::from(([0; 4], 0))),
                app: "ForeFlight".to_owned()
            }
        );
        assert_eq!(c.heard(ip("192.168.10.20"), FF, t0, &lan), Heard::Renewed);
        assert_eq!(
            c.heard(ip("203.0.113.5"), FF, t0, &lan),
            Heard::Ignored(Ignored::Foreign)
        );
        for i in 1..MAX_CLIENTS {
            let h = c.heard(ip(&format!("192.168.10.{}", 20 + i)), FF, t0, &lan);
            assert!(matches!(h, Heard::New { .. }), "{i}: {h:?}");
        }
        assert_eq!(c.targets().len(), MAX_CLIENTS);
        assert_eq!(
            c.heard(ip("192.168.10.99"), FF, t0, &lan),
            Heard::Ignored(Ignored::Full)
        );
        c.heard(ip("192.168.10.20"), b"{", t0, &lan);
        // The first client keeps talking; the others fall silent and are forgotten.
        let later = t0 + Duration::from_secs(10);
        assert_eq!(
            c.heard(ip("192.168.10.20"), FF, later, &lan),
            Heard::Renewed
        );
        let gone = c.forget(t0 + Duration::from_secs(15));
        assert_eq!(gone.len(), MAX_CLIENTS - 1);
        assert_eq!(c.targets().len(), 1);
        // Room again for the one refused.
        assert!(matches!(
            c.heard(ip("192.168.10.99"), FF, t0 + Duration::from_secs(16), &lan),
            Heard::New { .. }
        ));
        assert_eq!(
            c.counts(),
            Counts {
                malformed: 1,
                oversized: 0,
                foreign: 1,
                full: 1
            }
        );
    }

    #[cfg(unix)]
    #[test]
    fn the_loopback_subnet_is_one_of_the_boxs() {
        let s = own_subnets().unwrap_or_default();
        assert!(s.iter().any(|s| s.contains(ip("127.0.0.1"))), "{s:?}");
        assert!(!s.iter().any(|s| s.contains(ip("203.0.113.5"))), "{s:?}");
    }
}
