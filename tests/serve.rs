//! The tablet page's server over loopback, through the real binary: the page's files, the
//! state WebSocket at the display rate, eight clients and a stalled one, a paused replay
//! that keeps streaming, and abuse (malformed requests, oversized frames, 200
//! connections at once). Every address is 127.0.0.1; every loop is bounded in time.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

mod common;

use common::bin;
use glass_core::Mode;
use glass_display::wire::State;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

/// The server of a headless replay of the demo flight, and its address.
struct Box_ {
    child: Child,
    addr: SocketAddr,
}

impl Drop for Box_ {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve(extra: &[&str]) -> Box_ {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let mut child = bin()
        .arg("replay")
        .arg(&demo)
        .args(["--serve", "127.0.0.1:0", "--headless", "--quit-after", "60"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let addr = common::served(&mut child, false).0.parse().unwrap();
    Box_ { child, addr }
}

/// Sends `request` raw and returns the status line and the body.
fn http(addr: SocketAddr, request: &[u8]) -> (String, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(request).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let split = out
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or(out.len());
    let head = String::from_utf8_lossy(&out[..split]).into_owned();
    let status = head.lines().next().unwrap_or("").to_owned();
    (status, out.get(split + 4..).unwrap_or_default().to_vec())
}

fn get(addr: SocketAddr, path: &str) -> (String, Vec<u8>) {
    http(
        addr,
        format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes(),
    )
}

type Ws = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

fn connect(addr: SocketAddr) -> Ws {
    let (ws, _) = tungstenite::connect(format!("ws://{addr}/state")).unwrap();
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    }
    ws
}

/// The states one client reads in `secs`.
fn read_states(ws: &mut Ws, secs: f64) -> Vec<State> {
    let until = Instant::now() + Duration::from_secs_f64(secs);
    let mut out = Vec::new();
    while Instant::now() < until {
        match ws.read() {
            Ok(tungstenite::Message::Text(t)) => out.push(serde_json::from_str(&t).unwrap()),
            Ok(_) => {}
            Err(e) => panic!("after {} states: {e}", out.len()),
        }
    }
    out
}

#[test]
fn the_page_and_its_files_are_served_and_bad_requests_get_4xx() {
    let b = serve(&[]);
    let (status, page) = get(b.addr, "/");
    assert!(status.contains("200"), "{status}");
    let page = String::from_utf8(page).unwrap();
    assert!(page.contains("id=\"cockpit\"") && page.contains("/glass_web.js"));
    assert!(page.contains("manifest.webmanifest") && page.contains("wakeLock"));
    let (status, wasm) = get(b.addr, "/glass_web_bg.wasm");
    assert!(status.contains("200"), "{status}");
    assert_eq!(
        &wasm[..4],
        b"\0asm",
        "the page's WebAssembly is inside the binary"
    );
    let (status, js) = get(b.addr, "/glass_web.js");
    assert!(status.contains("200") && String::from_utf8_lossy(&js).contains("glass_web_bg"));
    let (status, manifest) = get(b.addr, "/manifest.webmanifest");
    assert!(status.contains("200"));
    let manifest: serde_json::Value = serde_json::from_slice(&manifest).unwrap();
    assert_eq!(manifest["display"], "fullscreen");
    // HEAD: the head alone.
    let (status, body) = http(b.addr, b"HEAD / HTTP/1.1\r\nHost: x\r\n\r\n");
    assert!(status.contains("200") && body.is_empty(), "{status}");

    for (request, expect) in [
        (b"GET /secret HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(), "404"),
        (
            b"GET /../../etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(),
            "404",
        ),
        (
            b"POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n".to_vec(),
            "405",
        ),
        (b"DELETE / HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(), "405"),
        (
            b"GET / HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n\r\nhello".to_vec(),
            "413",
        ),
        (b"GET /state HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(), "426"),
        (b"\x16\x03\x01\x02\x00garbage\r\n\r\n".to_vec(), "400"),
        (b"GET / HTTP/1.1\r\nBad Header\r\n\r\n".to_vec(), "400"),
        (
            format!("GET / HTTP/1.1\r\nX: {}\r\n\r\n", "a".repeat(9000)).into_bytes(),
            "431",
        ),
    ] {
        let (status, _) = http(b.addr, &request);
        assert!(
            status.contains(expect),
            "{:?}: {status}",
            String::from_utf8_lossy(&request[..request.len().min(40)])
        );
    }
    // After all that, the page is still served.
    assert!(get(b.addr, "/").0.contains("200"));
}

#[test]
fn states_stream_at_the_display_rate_to_eight_clients_while_one_never_reads() {
    let b = serve(&[]);
    // A client that completes the handshake and then never reads a byte.
    let mut stalled = TcpStream::connect(b.addr).unwrap();
    stalled
        .write_all(
            format!(
                "GET /state HTTP/1.1\r\nHost: {}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n",
                b.addr
            )
            .as_bytes(),
        )
        .unwrap();
    let addr = b.addr;
    let readers: Vec<_> = (0..8)
        .map(|_| {
            std::thread::spawn(move || {
                let mut ws = connect(addr);
                read_states(&mut ws, 3.0)
            })
        })
        .collect();
    for r in readers {
        let states = r.join().unwrap();
        // 20 Hz for 3 s is 60; a loaded CI machine may lose a few to scheduling.
        assert!(states.len() >= 45, "{} states in 3 s", states.len());
        assert!(states.windows(2).all(|w| w[1].seq > w[0].seq));
        assert!(states.windows(2).all(|w| w[1].sent_ms > w[0].sent_ms));
        let last = states.last().unwrap();
        let replay = last.replay.unwrap();
        assert!(replay.playing && replay.length_s > 1000.0);
        assert_eq!(last.sources.len(), 1);
        // The demo is fusing: a fresh estimate, not ATT FAIL.
        assert!(!last.failed, "{last:?}");
        assert!(last.estimate_age_ms.is_some_and(|a| a < 300.0));
        assert!(!last.display(0.0, false).frame.failed);
    }
    drop(stalled);
}

#[test]
fn a_paused_replay_holds_still_and_still_streams() {
    let b = serve(&["--paused", "--start", "90"]);
    let mut ws = connect(b.addr);
    // Let the seek land.
    let _ = read_states(&mut ws, 1.0);
    let states = read_states(&mut ws, 1.5);
    assert!(states.len() >= 20, "{} states in 1.5 s", states.len());
    for s in &states {
        let r = s.replay.unwrap();
        assert!(!r.playing && (r.position_s - 90.0).abs() < 0.05, "{r:?}");
        assert_eq!(
            (s.yaw_deg, s.pitch_deg, s.roll_deg),
            (states[0].yaw_deg, states[0].pitch_deg, states[0].roll_deg)
        );
        // Held, not stale: a paused replay is a valid picture of its moment.
        assert_ne!(s.mode, Mode::Failed);
    }
}

#[test]
fn an_oversized_frame_closes_only_its_own_connection() {
    let b = serve(&[]);
    let mut good = connect(b.addr);
    let mut bad = connect(b.addr);
    bad.send(tungstenite::Message::text("x".repeat(10_000)))
        .unwrap();
    // The server closes the bad one.
    let closed = (0..100).any(|_| match bad.read() {
        Ok(tungstenite::Message::Close(_)) | Err(_) => true,
        Ok(_) => false,
    });
    assert!(closed, "an oversized frame must end its connection");
    assert!(read_states(&mut good, 1.0).len() >= 15);
}

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap()
}

#[test]
fn two_hundred_connections_at_once_are_bounded_and_the_box_recovers() {
    let b = serve(&[]);
    let before = rss_kib(b.child.id());
    // 200 connections that send nothing: at most 64 are held, the rest get 503 at once.
    let mut conns: Vec<TcpStream> = (0..200)
        .map(|_| TcpStream::connect(b.addr).unwrap())
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    let mut refused = 0;
    for c in &mut conns {
        c.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
        let mut buf = [0u8; 64];
        if let Ok(n) = c.read(&mut buf)
            && String::from_utf8_lossy(&buf[..n]).contains("503")
        {
            refused += 1;
        }
    }
    assert!(refused >= 200 - 64, "only {refused} of 200 refused");
    let during = rss_kib(b.child.id());
    drop(conns);
    // The held ones time out (5 s for a request head); then a page connects as usual.
    let until = Instant::now() + Duration::from_secs(15);
    let mut states = Vec::new();
    while Instant::now() < until && states.is_empty() {
        if let Ok((mut ws, _)) = tungstenite::connect(format!("ws://{}/state", b.addr)) {
            states = read_states(&mut ws, 1.0);
        }
    }
    assert!(states.len() >= 15, "no states after the flood");
    // 64 threads of small stacks at most: bounded, far from growing with the flood.
    assert!(
        during < before + 64 * 1024,
        "RSS {before} KiB → {during} KiB"
    );
}

#[test]
fn serve_options_that_cannot_work_are_named() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    for (args, says) in [
        (vec!["--serve", "not-an-address"], "--serve not-an-address"),
        (
            vec!["--serve", "127.0.0.1:0", "--serve-hz", "100"],
            "--serve-hz",
        ),
        (
            vec!["--serve", "127.0.0.1:0", "--serve-hz", "NaN"],
            "--serve-hz",
        ),
        (vec!["--headless"], "--serve"),
        (vec!["--text", "--serve", "127.0.0.1:0"], "--text"),
    ] {
        let out = bin().arg("replay").arg(&demo).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(says),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// The whole head (status line and headers) and the body, as text.
fn exchange(addr: SocketAddr, request: &[u8]) -> (String, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(request).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
    (head.to_owned(), body.to_owned())
}

/// `POST path` with the pairing code (if any) and no body.
fn post(addr: SocketAddr, path: &str, code: Option<&str>) -> (String, String) {
    let code = code.map_or(String::new(), |c| format!("X-Pairing-Code: {c}\r\n"));
    exchange(
        addr,
        format!("POST {path} HTTP/1.1\r\nHost: {addr}\r\n{code}Content-Length: 0\r\n\r\n")
            .as_bytes(),
    )
}

/// A live box with `--serve` and no sensor on its port (it waits for one): its address
/// and pairing code.
struct LiveBox {
    child: Child,
    addr: SocketAddr,
    code: String,
    _dir: tempfile::TempDir,
}

impl Drop for LiveBox {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn live_box() -> LiveBox {
    let dir = common::scratch();
    let mut child = bin()
        .arg("live")
        .arg("--port")
        .arg(dir.path().join("gps"))
        .args([
            "--headless",
            "--exit-when-idle",
            "60",
            "--serve",
            "127.0.0.1:0",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The line right after the URL: `pairing code: 123456`.
    let (addr, code) = common::served(&mut child, true);
    let (addr, code) = (addr.parse().unwrap(), code.unwrap());
    assert!(
        code.len() == 6 && code.bytes().all(|b| b.is_ascii_digit()),
        "{code:?}"
    );
    LiveBox {
        child,
        addr,
        code,
        _dir: dir,
    }
}

/// A code that is not `code`: each digit moved on by one.
fn wrong(code: &str) -> String {
    code.bytes()
        .map(|b| char::from(b'0' + (b - b'0' + 1) % 10))
        .collect()
}

#[test]
fn a_replay_has_no_controls_and_says_so() {
    let b = serve(&[]);
    for path in [
        "/api/pair",
        "/api/level",
        "/api/record/start",
        "/api/record/stop",
    ] {
        for code in [None, Some("123456")] {
            let (head, body) = post(b.addr, path, code);
            assert!(head.starts_with("HTTP/1.1 409"), "{path}: {head}");
            assert!(
                body.contains("replay has nothing to change"),
                "{path}: {body}"
            );
        }
        let (head, _) = exchange(
            b.addr,
            format!("GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").as_bytes(),
        );
        assert!(
            head.starts_with("HTTP/1.1 405") && head.contains("Allow: POST"),
            "{path}: {head}"
        );
    }
    // A replay's state carries no controls.
    let mut ws = connect(b.addr);
    let states = read_states(&mut ws, 0.5);
    assert!(!states.is_empty() && states.iter().all(|s| s.controls.is_none()));
}

/// Malformed or oversized control requests: 4xx, and none reaches the box; a small body is
/// read and ignored.
fn malformed_control_requests_get_4xx(addr: SocketAddr, code: &str) {
    let with = |extra: &str| {
        format!("POST /api/level HTTP/1.1\r\nHost: x\r\nX-Pairing-Code: {code}\r\n{extra}\r\n")
            .into_bytes()
    };
    for (request, expect) in [
        (with("Content-Length: 5000\r\n"), "413"),
        (with("Transfer-Encoding: chunked\r\n"), "413"),
        (with("Content-Length: twelve\r\n"), "400"),
        (with("Content-Length: 0\r\nContent-Length: 0\r\n"), "400"),
        (with("X-Pairing-Code: 000000\r\n"), "400"),
        (
            b"POST /api/level?secs=2 HTTP/1.1\r\nHost: x\r\nX-Pairing-Code: CODE\r\n\r\n".to_vec(),
            "400",
        ),
        (
            b"POST /api/level?secs=1e9 HTTP/1.1\r\nHost: x\r\nX-Pairing-Code: CODE\r\n\r\n"
                .to_vec(),
            "400",
        ),
        (
            b"PUT /api/level HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(),
            "405",
        ),
        (
            b"OPTIONS /api/pair HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(),
            "405",
        ),
        // Not text: compared as bytes, and simply wrong.
        (
            b"POST /api/level HTTP/1.1\r\nX-Pairing-Code: \xff\xfe\r\n\r\n".to_vec(),
            "403",
        ),
        (
            format!(
                "POST /api/pair HTTP/1.1\r\nX-Pairing-Code: {}\r\n\r\n",
                "9".repeat(9000)
            )
            .into_bytes(),
            "431",
        ),
    ] {
        // The code goes where `CODE` stands (requests that are not text are sent as they are).
        let request = match String::from_utf8(request) {
            Ok(text) => text.replace("CODE", code).into_bytes(),
            Err(e) => e.into_bytes(),
        };
        let (head, body) = exchange(addr, &request);
        assert!(
            head.starts_with(&format!("HTTP/1.1 {expect}")),
            "{:?}: {head} {body}",
            String::from_utf8_lossy(&request[..request.len().min(60)])
        );
    }
    // A small body is read and ignored.
    let (head, _) = exchange(
        addr,
        format!("POST /api/pair HTTP/1.1\r\nX-Pairing-Code: {code}\r\nContent-Length: 11\r\n\r\n{{\"a\": true}}")
            .as_bytes(),
    );
    assert!(head.starts_with("HTTP/1.1 204"), "{head}");
}

#[test]
fn live_controls_need_the_pairing_code_and_wrong_ones_are_rate_limited() {
    let b = live_box();
    let (addr, code) = (b.addr, b.code.clone());
    let bad = wrong(&code);

    // Pairing: 204 with the code (blanks around it are no matter), 403 without or wrong.
    let (head, body) = post(addr, "/api/pair", Some(&code));
    assert!(
        head.starts_with("HTTP/1.1 204") && body.is_empty(),
        "{head}"
    );
    let (head, body) = post(addr, "/api/pair", Some(&format!("  {code} ")));
    assert!(head.starts_with("HTTP/1.1 204"), "{head} {body}");
    let (head, body) = post(addr, "/api/pair", None);
    assert!(
        head.starts_with("HTTP/1.1 403") && body.contains("X-Pairing-Code"),
        "{head} {body}"
    );
    for c in [bad.as_str(), &code[..5], &format!("{code}0"), "", "abcdef"] {
        let (head, _) = post(addr, "/api/pair", Some(c));
        assert!(head.starts_with("HTTP/1.1 403"), "{c:?}: {head}");
    }
    // The right code clears the wrong ones so far (four counted: "" is no code).
    assert!(
        post(addr, "/api/pair", Some(&code))
            .0
            .starts_with("HTTP/1.1 204")
    );

    malformed_control_requests_get_4xx(addr, &code);

    // No --record-dir and no --record: nowhere to record; nothing to stop.
    let (head, body) = post(addr, "/api/record/start", Some(&code));
    assert!(
        head.starts_with("HTTP/1.1 409") && body.contains("--record-dir"),
        "{head} {body}"
    );
    let (head, body) = post(addr, "/api/record/stop", Some(&code));
    assert!(
        head.starts_with("HTTP/1.1 409") && body.contains("not recording"),
        "{head} {body}"
    );
    // A level starts (202), a second is refused while it runs (409); with no sensor it
    // fails, and the state stream says why.
    let (head, body) = post(addr, "/api/level?secs=5", Some(&code));
    assert!(
        head.starts_with("HTTP/1.1 202") && body.contains("5 s"),
        "{head} {body}"
    );
    let (head, body) = post(addr, "/api/level", Some(&code));
    assert!(
        head.starts_with("HTTP/1.1 409") && body.contains("already"),
        "{head} {body}"
    );
    let mut ws = connect(addr);
    let until = Instant::now() + Duration::from_secs(12);
    let mut seen_running = false;
    let ended = loop {
        assert!(Instant::now() < until, "the level never ended");
        let Ok(tungstenite::Message::Text(t)) = ws.read() else {
            continue;
        };
        let s: State = serde_json::from_str(&t).unwrap();
        let c = s.controls.expect("a live box's state carries its controls");
        assert_eq!(c.recording, None);
        if c.level_running {
            seen_running = true;
            assert!(
                c.level
                    .as_deref()
                    .is_some_and(|l| l.starts_with("levelling: ")),
                "{c:?}"
            );
        } else if seen_running {
            break c.level.unwrap();
        }
    };
    assert!(
        ended.contains("only 0 valid GPS attitudes in 5 s"),
        "{ended}"
    );

    // Five wrong codes within the minute: 403 each, then 429 for every control from this
    // address, the right code too, with how long to wait.
    for _ in 0..5 {
        assert!(
            post(addr, "/api/pair", Some(&bad))
                .0
                .starts_with("HTTP/1.1 403")
        );
    }
    for path in ["/api/pair", "/api/level", "/api/record/start"] {
        let (head, body) = post(addr, path, Some(&code));
        assert!(head.starts_with("HTTP/1.1 429"), "{path}: {head}");
        let retry: u64 = head
            .lines()
            .find_map(|l| l.strip_prefix("Retry-After: "))
            .unwrap()
            .parse()
            .unwrap();
        assert!((1..=60).contains(&retry), "{head}");
        assert!(body.contains("wrong pairing codes"), "{body}");
    }
    // The page itself and its state are not limited.
    assert!(get(addr, "/").0.contains("200"));
    assert!(!read_states(&mut ws, 0.3).is_empty());
}

/// A connection thread that fails (the tests' fail point) is reported with its message and
/// closes only its connection; 70 of them (more than the 64 places) leave the server
/// serving, so a failed thread gives its place back.
#[test]
fn a_failed_connection_is_reported_and_gives_its_place_back() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let mut child = bin()
        .arg("replay")
        .arg(&demo)
        .args(["--serve", "127.0.0.1:0", "--headless", "--quit-after", "60"])
        .env("GLASS_AHRS_FAIL_POINT", "serve")
        .env("RUST_BACKTRACE", "0")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read the console as it comes: a full pipe must not stall the box.
    let mut err = child.stderr.take().unwrap();
    let console = std::thread::spawn(move || {
        let mut t = String::new();
        let _ = std::io::Read::read_to_string(&mut err, &mut t);
        t
    });
    let addr: SocketAddr = common::served(&mut child, false).0.parse().unwrap();
    let b = Box_ { child, addr };
    for _ in 0..70 {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(b"GET /fail-point HTTP/1.1\r\nHost: x\r\n\r\n")
            .unwrap();
        let mut rest = Vec::new();
        // Closed without an answer.
        let _ = std::io::Read::read_to_end(&mut s, &mut rest);
        assert!(rest.is_empty(), "{}", String::from_utf8_lossy(&rest));
    }
    assert!(
        get(addr, "/").0.contains("200"),
        "the page is no longer served"
    );
    drop(b);
    let stderr = console.join().unwrap();
    assert_eq!(
        stderr
            .matches("a connection of the page's server failed (fail point `serve`)")
            .count(),
        70,
        "{stderr}"
    );
}
