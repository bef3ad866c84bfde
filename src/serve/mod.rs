//! The cockpit page for tablets, served by the box (`--serve ADDR`): plain HTTP for the
//! page's files ([`bundle`]) and a WebSocket, `/state`, that streams the display's state
//! ([`glass_display::wire::State`]) at the display rate.
//!
//! Threads, not an async runtime: one accepts, one per connection serves it. The fusion
//! never waits on a client: each connection's thread asks the [`StateSource`] for the
//! newest state when one is due and writes it; a client that does not read keeps at most
//! one state queued (newer ones are dropped while it is full) and is closed after
//! [`STALL_SECS`]. Connections are bounded in count ([`MAX_CONNECTIONS`], then 503), time
//! (a request head within 5 s) and memory (heads of [`MAX_HEAD_BYTES`], incoming frames
//! of [`MAX_FRAME_BYTES`], a bounded write buffer). Malformed requests and unknown paths
//! get 4xx; nothing a client sends reaches the fusion but the controls of a live box
//! ([`control`]: `POST /api/…` with the pairing code), and those only as a command on a
//! bounded queue that the drive loop takes when it comes round.
//!
//! `tungstenite` (WebSocket, sync, no runtime) and `httparse` (request heads): maintained,
//! small, and they need nothing else on a box whose other work is the fusion; see
//! docs/display.md.

pub mod bundle;
pub mod control;
pub mod discover;
pub mod gdl90;

use control::{Action, BoxAccess, Limiter};
use glass_display::wire::State;
use std::io::{Read, Write};
use std::net::{IpAddr, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tungstenite::protocol::WebSocketConfig;

/// The most connections at once (pages, downloads, sockets); more are answered 503.
pub const MAX_CONNECTIONS: usize = 64;
/// The longest request head, bytes (431 beyond).
pub const MAX_HEAD_BYTES: usize = 8 * 1024;
/// The longest frame or message a client may send, bytes: more closes its connection.
pub const MAX_FRAME_BYTES: usize = 4 * 1024;
/// A client that has taken no state for this long is closed, s.
pub const STALL_SECS: f64 = 5.0;
/// How long a client has to send its request head, s.
const HEAD_SECS: f64 = 5.0;

/// A named thread that runs until told to stop: dropping it sets its stop flag and waits
/// for it (the GDL90 sender, the discovery listener).
pub struct Worker {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    /// Runs `body` on a thread called `name`; `body` returns once its flag is set.
    ///
    /// # Errors
    /// The OS's error when no thread can be started.
    pub fn spawn(
        name: &str,
        body: impl FnOnce(&AtomicBool) + Send + 'static,
    ) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || body(&flag))?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What the server streams: asked for the newest state by each connection's thread when
/// one is due (at the display rate), so it must be cheap and never block for long.
pub type StateSource = Arc<dyn Fn() -> State + Send + Sync>;

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The address could not be bound.
    #[error("--serve {addr}: cannot listen there: {source}")]
    Bind {
        /// The address.
        addr: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not an address.
    #[error("--serve {0}: not an address (HOST:PORT, e.g. 0.0.0.0:8080 or 127.0.0.1:0)")]
    Address(String),
    /// The rate is out of range.
    #[error("--serve-hz {0}: the state rate must be from 1 to 60 Hz")]
    Rate(f64),
}

/// Counts of what the server did (tests, benchmarks, the closing summary).
#[derive(Debug, Default)]
pub struct Stats {
    /// Connections open now.
    pub open: AtomicUsize,
    /// Connections answered 503 because [`MAX_CONNECTIONS`] were open.
    pub refused: AtomicU64,
    /// Requests answered 4xx.
    pub bad_requests: AtomicU64,
    /// States sent.
    pub states_sent: AtomicU64,
    /// States not sent because the client had not taken the previous one.
    pub states_dropped: AtomicU64,
    /// WebSocket clients closed for stalling, or for sending too much or garbage.
    pub clients_closed: AtomicU64,
    /// Connection threads that failed (a panic): each reported with its message, its
    /// connection closed, the others served on.
    pub failed: AtomicU64,
}

struct Shared {
    source: StateSource,
    access: BoxAccess,
    limiter: Mutex<Limiter>,
    period: Duration,
    started: Instant,
    seq: AtomicU64,
    stop: AtomicBool,
    stats: Stats,
}

/// A running server; dropping it stops it.
pub struct Server {
    local: SocketAddr,
    shared: Arc<Shared>,
    accept: Option<JoinHandle<()>>,
}

/// Parses `--serve`'s address.
///
/// # Errors
/// [`ServeError::Address`] when it is not `HOST:PORT`.
pub fn parse_addr(text: &str) -> Result<SocketAddr, ServeError> {
    use std::net::ToSocketAddrs as _;
    text.to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| ServeError::Address(text.to_owned()))
}

impl Server {
    /// Listens on `addr` and serves the page and `source`'s states at `hz`, with no
    /// controls (a replay: they answer 409).
    ///
    /// # Errors
    /// [`ServeError`] when the address cannot be bound or the rate is out of range.
    pub fn start(addr: SocketAddr, hz: f64, source: StateSource) -> Result<Self, ServeError> {
        Self::start_with(addr, hz, source, BoxAccess::Replay)
    }

    /// [`Server::start`] with what the page may change (`access`).
    ///
    /// # Errors
    /// [`ServeError`] when the address cannot be bound or the rate is out of range.
    pub fn start_with(
        addr: SocketAddr,
        hz: f64,
        source: StateSource,
        access: BoxAccess,
    ) -> Result<Self, ServeError> {
        if !(1.0..=60.0).contains(&hz) {
            return Err(ServeError::Rate(hz));
        }
        let bind = |source| ServeError::Bind {
            addr: addr.to_string(),
            source,
        };
        let listener = TcpListener::bind(addr).map_err(bind)?;
        let local = listener.local_addr().map_err(bind)?;
        listener.set_nonblocking(true).map_err(bind)?;
        let shared = Arc::new(Shared {
            source,
            access,
            limiter: Mutex::new(Limiter::default()),
            period: Duration::from_secs_f64(1.0 / hz),
            started: Instant::now(),
            seq: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            stats: Stats::default(),
        });
        let s2 = Arc::clone(&shared);
        let accept = std::thread::Builder::new()
            .name("glass-ahrs serve".to_owned())
            .spawn(move || accept_loop(&listener, &s2))
            .map_err(bind)?;
        Ok(Self {
            local,
            shared,
            accept: Some(accept),
        })
    }

    /// The address it listens on (the port chosen for `:0`).
    #[must_use]
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// The page's URL.
    #[must_use]
    pub fn url(&self) -> String {
        format!("http://{}/", self.local)
    }

    /// What it has done so far.
    #[must_use]
    pub fn stats(&self) -> &Stats {
        &self.shared.stats
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.accept.take() {
            // The accept loop only sleeps and accepts: it cannot panic on input.
            let _ = t.join();
        }
    }
}

fn accept_loop(listener: &TcpListener, shared: &Arc<Shared>) {
    while !shared.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                let stats = &shared.stats;
                if stats.open.load(Ordering::Relaxed) >= MAX_CONNECTIONS {
                    stats.refused.fetch_add(1, Ordering::Relaxed);
                    refuse(stream);
                    continue;
                }
                stats.open.fetch_add(1, Ordering::Relaxed);
                let s2 = Arc::clone(shared);
                let spawned = std::thread::Builder::new()
                    .name("glass-ahrs client".to_owned())
                    .spawn(move || {
                        let served = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                            serve_connection(stream, peer.ip(), &s2);
                        }));
                        // Counted out whatever happened: a failed thread must not hold a
                        // place of the 64 for ever.
                        s2.stats.open.fetch_sub(1, Ordering::Relaxed);
                        if let Err(p) = served {
                            s2.stats.failed.fetch_add(1, Ordering::Relaxed);
                            eprintln!(
                                "warning: a connection of the page's server failed ({}); it was closed, the others go on",
                                glass_format::panic_message(&*p)
                            );
                        }
                    });
                if spawned.is_err() {
                    stats.open.fetch_sub(1, Ordering::Relaxed);
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(5));
            }
            // Out of descriptors, a reset before accept: wait a little and go on.
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// 503 without reading the request (the socket is closed right after).
fn refuse(mut stream: TcpStream) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_write_timeout(Some(Duration::from_millis(200)));
    let _ = stream.write_all(
        b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nRetry-After: 1\r\nConnection: close\r\n\r\n",
    );
}

/// What a request asked for.
enum Request {
    /// A file (GET or HEAD).
    File {
        path: String,
        head_only: bool,
        gzip: bool,
        len: usize,
    },
    /// The state WebSocket.
    State,
    /// A control of the box (`POST /api/…`): its pairing code header, and the lengths of
    /// the head and of the body (read and ignored).
    Control {
        action: Action,
        code: Option<Vec<u8>>,
        len: usize,
        body: usize,
    },
    /// Another method than POST on a control's path.
    ControlMethod { len: usize },
    /// An error status and its reason.
    Error { status: &'static str, len: usize },
}

fn serve_connection(stream: TcpStream, peer: IpAddr, shared: &Shared) {
    let setup = stream
        .set_nonblocking(false)
        .and_then(|()| stream.set_read_timeout(Some(Duration::from_millis(200))))
        .and_then(|()| stream.set_write_timeout(Some(Duration::from_secs(2))))
        .and_then(|()| stream.set_nodelay(true));
    if setup.is_err() {
        return;
    }
    let Some(request) = read_head(&stream, &shared.stop) else {
        shared.stats.bad_requests.fetch_add(1, Ordering::Relaxed);
        return;
    };
    match request {
        Request::State => stream_states(stream, shared),
        Request::File {
            path,
            head_only,
            gzip,
            len,
        } => {
            let mut stream = stream;
            if consume(&mut stream, len).is_err() {
                return;
            }
            assert!(
                !(path == "/fail-point" && glass_format::fail_point("serve")),
                "fail point `serve`"
            );
            if let Some(f) = bundle::file(&path) {
                let (body, encoding) = match f.gzipped {
                    Some(gz) if gzip => (gz, "Content-Encoding: gzip\r\n"),
                    _ => (f.body, ""),
                };
                let head = format!(
                    "HTTP/1.1 200 OK\r\nContent-Type: {}\r\nContent-Length: {}\r\n{encoding}Vary: Accept-Encoding\r\nCache-Control: no-cache\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
                    f.content_type,
                    body.len()
                );
                let _ = stream.write_all(head.as_bytes());
                if !head_only {
                    let _ = stream.write_all(body);
                }
            } else {
                shared.stats.bad_requests.fetch_add(1, Ordering::Relaxed);
                respond(&mut stream, "404 Not Found");
            }
        }
        Request::Error { status, len } => {
            shared.stats.bad_requests.fetch_add(1, Ordering::Relaxed);
            let mut stream = stream;
            let _ = consume(&mut stream, len);
            respond(&mut stream, status);
        }
        Request::ControlMethod { len } => {
            shared.stats.bad_requests.fetch_add(1, Ordering::Relaxed);
            let mut stream = stream;
            let _ = consume(&mut stream, len);
            answer(
                &mut stream,
                &control::Answer {
                    status: "405 Method Not Allowed",
                    text: "the controls take POST only".to_owned(),
                    headers: "Allow: POST\r\n".to_owned(),
                },
            );
        }
        Request::Control {
            action,
            code,
            len,
            body,
        } => {
            let mut stream = stream;
            // A client that sends less body than it said is just closed.
            if consume(&mut stream, len).is_err() || read_body(&mut stream, body).is_err() {
                shared.stats.bad_requests.fetch_add(1, Ordering::Relaxed);
                return;
            }
            let a = control::handle(
                &shared.access,
                &shared.limiter,
                limit_key(peer),
                &action,
                code.as_deref(),
            );
            if a.status.starts_with('4') {
                shared.stats.bad_requests.fetch_add(1, Ordering::Relaxed);
            }
            answer(&mut stream, &a);
        }
    }
}

/// The address the rate limit counts by: IPv4 as is (also mapped into IPv6), IPv6 by its
/// /64 (one host may hold a whole /64).
fn limit_key(peer: IpAddr) -> IpAddr {
    match peer.to_canonical() {
        IpAddr::V6(v6) => {
            let s = v6.segments();
            IpAddr::V6(std::net::Ipv6Addr::new(s[0], s[1], s[2], s[3], 0, 0, 0, 0))
        }
        v4 @ IpAddr::V4(_) => v4,
    }
}

/// A control's answer: a sentence in plain text (none for 204).
fn answer(stream: &mut TcpStream, a: &control::Answer) {
    let head = if a.status.starts_with("204") {
        format!(
            "HTTP/1.1 {}\r\nCache-Control: no-store\r\n{}Connection: close\r\n\r\n",
            a.status, a.headers
        )
    } else {
        format!(
            "HTTP/1.1 {}\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n{}Connection: close\r\n\r\n{}\n",
            a.status,
            a.text.len() + 1,
            a.headers,
            a.text
        )
    };
    let _ = stream.write_all(head.as_bytes());
}

/// Reads and drops a body of `len` bytes (at most [`control::MAX_BODY_BYTES`]), giving the
/// client [`HEAD_SECS`] for it.
fn read_body(stream: &mut TcpStream, len: usize) -> std::io::Result<()> {
    let deadline = Instant::now() + Duration::from_secs_f64(HEAD_SECS);
    let mut buf = [0u8; control::MAX_BODY_BYTES];
    let mut got = 0;
    while got < len {
        match stream.read(&mut buf[..len - got]) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => got += n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) && Instant::now() < deadline => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

fn respond(stream: &mut TcpStream, status: &str) {
    let body = format!("{status}\n");
    let _ = stream.write_all(
        format!(
            "HTTP/1.1 {status}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
        .as_bytes(),
    );
}

/// Reads `len` bytes that were only peeked at.
fn consume(stream: &mut TcpStream, len: usize) -> std::io::Result<()> {
    let mut buf = vec![0; len];
    stream.read_exact(&mut buf)
}

/// Peeks at the request head until it is complete, too long, or late; `None` when the
/// client sent nothing usable in time (the connection is just closed).
fn read_head(stream: &TcpStream, stop: &AtomicBool) -> Option<Request> {
    let deadline = Instant::now() + Duration::from_secs_f64(HEAD_SECS);
    let mut buf = vec![0u8; MAX_HEAD_BYTES + 1];
    let mut seen = 0;
    loop {
        let n = match stream.peek(&mut buf) {
            Ok(0) => return None,
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                seen
            }
            Err(_) => return None,
        };
        let mut headers = [httparse::EMPTY_HEADER; 32];
        let mut req = httparse::Request::new(&mut headers);
        match req.parse(&buf[..n]) {
            Ok(httparse::Status::Complete(len)) => return Some(classify(&req, len)),
            Ok(httparse::Status::Partial) if n > MAX_HEAD_BYTES => {
                return Some(Request::Error {
                    status: "431 Request Header Fields Too Large",
                    len: 0,
                });
            }
            Ok(httparse::Status::Partial) => {}
            Err(httparse::Error::TooManyHeaders) => {
                return Some(Request::Error {
                    status: "431 Request Header Fields Too Large",
                    len: 0,
                });
            }
            Err(_) => {
                return Some(Request::Error {
                    status: "400 Bad Request",
                    len: 0,
                });
            }
        }
        if Instant::now() > deadline || stop.load(Ordering::Relaxed) {
            return None;
        }
        if n == seen {
            // Nothing new yet: wait for more of the head without spinning.
            std::thread::sleep(Duration::from_millis(5));
        }
        seen = n;
    }
}

fn classify(req: &httparse::Request<'_, '_>, len: usize) -> Request {
    let method = req.method.unwrap_or("");
    let full_path = req.path.unwrap_or("");
    let path = full_path.split('?').next().unwrap_or(full_path);
    let header = |name: &str| {
        req.headers
            .iter()
            .find(|h| h.name.eq_ignore_ascii_case(name))
            .map(|h| String::from_utf8_lossy(h.value).to_ascii_lowercase())
    };
    if let Some(action) = Action::of_path(full_path) {
        return classify_control(req, action, method, len);
    }
    if path == "/state" {
        let upgrade = header("upgrade").is_some_and(|v| v.contains("websocket"));
        return if method == "GET" && upgrade {
            Request::State
        } else {
            Request::Error {
                status: "426 Upgrade Required",
                len,
            }
        };
    }
    if header("content-length").is_some_and(|v| v.trim() != "0")
        || header("transfer-encoding").is_some()
    {
        // No request here has a body; not reading one, the connection closes after the
        // answer.
        return Request::Error {
            status: "413 Content Too Large",
            len,
        };
    }
    match method {
        "GET" | "HEAD" => Request::File {
            path: path.to_owned(),
            head_only: method == "HEAD",
            gzip: header("accept-encoding").is_some_and(|v| {
                v.split(',')
                    .any(|e| e.split(';').next().is_some_and(|e| e.trim() == "gzip"))
            }),
            len,
        },
        _ => Request::Error {
            status: "405 Method Not Allowed",
            len,
        },
    }
}

fn classify_control(
    req: &httparse::Request<'_, '_>,
    action: Action,
    method: &str,
    len: usize,
) -> Request {
    let values = |name: &'static str| {
        req.headers
            .iter()
            .filter(move |h| h.name.eq_ignore_ascii_case(name))
            .map(|h| h.value)
    };
    if method != "POST" {
        return Request::ControlMethod { len };
    }
    if values("transfer-encoding").next().is_some() {
        return Request::Error {
            status: "413 Content Too Large",
            len,
        };
    }
    let mut lengths = values("content-length").map(|v| {
        std::str::from_utf8(v)
            .ok()
            .and_then(|t| t.trim().parse::<usize>().ok())
    });
    let body = match (lengths.next(), lengths.next()) {
        (None, _) => 0,
        (Some(Some(n)), None) if n <= control::MAX_BODY_BYTES => n,
        (Some(Some(_)), None) => {
            return Request::Error {
                status: "413 Content Too Large",
                len,
            };
        }
        // Not a number, or two lengths: no guessing which.
        _ => {
            return Request::Error {
                status: "400 Bad Request",
                len,
            };
        }
    };
    let mut codes = values("x-pairing-code");
    let code = codes.next().map(<[u8]>::to_vec);
    if codes.next().is_some() {
        return Request::Error {
            status: "400 Bad Request",
            len,
        };
    }
    Request::Control {
        action,
        code,
        len,
        body,
    }
}

fn is_would_block(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io) if matches!(io.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut))
}

/// The state WebSocket: a state every period, never more than one queued.
fn stream_states(stream: TcpStream, shared: &Shared) {
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_FRAME_BYTES))
        .max_frame_size(Some(MAX_FRAME_BYTES))
        .write_buffer_size(0)
        .max_write_buffer_size(256 * 1024);
    let Ok(mut ws) = tungstenite::accept_with_config(stream, Some(config)) else {
        shared.stats.bad_requests.fetch_add(1, Ordering::Relaxed);
        return;
    };
    if ws.get_mut().set_nonblocking(true).is_err() {
        return;
    }
    let stats = &shared.stats;
    let mut next = Instant::now();
    let mut pending = false;
    let mut last_taken = Instant::now();
    loop {
        if shared.stop.load(Ordering::Relaxed) {
            let _ = ws.close(None);
            let _ = ws.flush();
            return;
        }
        // What the client sends: nothing is expected yet but pings and a close. Too long,
        // or not WebSocket at all, ends the connection.
        loop {
            match ws.read() {
                Ok(tungstenite::Message::Close(_)) => {
                    let _ = ws.flush();
                    return;
                }
                Ok(_) => {}
                Err(e) if is_would_block(&e) => break,
                Err(_) => {
                    stats.clients_closed.fetch_add(1, Ordering::Relaxed);
                    return;
                }
            }
        }
        let now = Instant::now();
        if pending {
            match ws.flush() {
                Ok(()) => {
                    pending = false;
                    last_taken = now;
                }
                Err(e) if is_would_block(&e) => {}
                Err(_) => return,
            }
        }
        if now >= next {
            next += shared.period;
            if next < now {
                // Behind (a stalled client, a busy box): no burst to catch up.
                next = now + shared.period;
            }
            if pending {
                stats.states_dropped.fetch_add(1, Ordering::Relaxed);
                if now.duration_since(last_taken).as_secs_f64() > STALL_SECS {
                    stats.clients_closed.fetch_add(1, Ordering::Relaxed);
                    return;
                }
            } else {
                let mut state = (shared.source)();
                state.seq = shared.seq.fetch_add(1, Ordering::Relaxed);
                state.sent_ms = now.duration_since(shared.started).as_secs_f64() * 1e3;
                state.sent_unix_ms = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0.0, |d| d.as_secs_f64() * 1e3);
                let Ok(text) = serde_json::to_string(&state) else {
                    return;
                };
                match ws.send(tungstenite::Message::text(text)) {
                    Ok(()) => {
                        last_taken = now;
                        stats.states_sent.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) if is_would_block(&e) => {
                        pending = true;
                        stats.states_sent.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(tungstenite::Error::WriteBufferFull(_)) => pending = true,
                    Err(_) => return,
                }
            }
        }
        // Until the next state is due: what the client sends (a close, a ping) waits that
        // long at most, and an idle connection costs 20 wake-ups a second.
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
}

/// The states of a replay: the player's latest snapshot as the window would show it.
#[must_use]
pub fn replay_source(reader: crate::replay::player::SnapshotReader, name: String) -> StateSource {
    use glass_display::wire::{Replay, Source};
    Arc::new(move || {
        let snap = reader.get();
        // A failed player: ATT FAIL (no estimate), never its last horizon frozen.
        let estimate = snap.estimate.as_ref().filter(|_| snap.failed.is_none());
        let mut state = State::of_estimate(
            estimate,
            snap.gyro_age_secs(),
            snap.accel_within(glass_display::ui::STALE_SECS),
        )
        .with_fix(snap.fix.as_ref(), snap.playhead_ns);
        state.replay = Some(Replay {
            position_s: snap.position_secs(),
            length_s: snap.length_secs(),
            playing: snap.playing,
            speed: snap.speed,
            gps_off: snap.gps_off,
        });
        state.sources = vec![Source {
            name: name.clone(),
            down: snap.failed.is_some(),
            line: snap.failed.clone().unwrap_or_else(|| {
                format!(
                    "{name}: {:.0} of {:.0} s{}",
                    snap.position_secs(),
                    snap.length_secs(),
                    if snap.playing { "" } else { ", paused" }
                )
            }),
        }];
        state
    })
}

/// The states of a live session: its latest snapshot, aged by `clock` (not by the
/// session's own word: a session that stopped publishing must show ATT FAIL).
#[must_use]
pub fn live_source(
    shared: Arc<std::sync::Mutex<crate::sensor::live::LiveSnapshot>>,
    clock: crate::sensor::port::Clock,
    controls: Option<Arc<crate::sensor::control::ControlShared>>,
) -> StateSource {
    use glass_display::wire::{BoxControls, Source};
    Arc::new(move || {
        let mut snap = shared
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone();
        snap.now_ns = clock.now_ns();
        let estimate = snap.estimate.as_ref().filter(|_| snap.failed.is_none());
        let mut state = State::of_estimate(estimate, snap.gyro_age_secs(), snap.accel_now())
            .with_fix(snap.fix.as_ref(), snap.now_ns);
        state.sources = snap
            .sources
            .iter()
            .map(|s| Source {
                name: s.port.clone(),
                down: s.is_down(snap.now_ns),
                line: s.line(snap.now_ns),
            })
            .collect();
        if let Some(why) = &snap.failed {
            state.sources.push(Source {
                name: "box".to_owned(),
                down: true,
                line: why.clone(),
            });
        }
        state.warnings = std::mem::take(&mut snap.warnings);
        state.counters = Some(snap.counters);
        state.controls = controls.as_ref().map(|c| {
            let v = c.view(snap.now_ns);
            BoxControls {
                recording: v.recording,
                record_note: v.record_note,
                level: v.level,
                level_running: v.level_running,
            }
        });
        state
    })
}
