//! `cargo bench --bench serve`: the tablet page's server on loopback. `glass-ahrs replay
//! recordings/demo.mcap --serve 127.0.0.1:0 --headless` with 0, 1 and 8 WebSocket clients
//! at 20 Hz for 10 s each: the process's CPU (replay fusion included; the difference is the
//! server's), the states each client got, and the page's size as served. Prints Markdown
//! for docs/display.md.

// Bench code may unwrap: a panic is a broken bench set-up.
#![allow(clippy::unwrap_used)]

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SECS: f64 = 10.0;

/// CPU seconds (user + system) of process `pid` so far.
fn cpu_secs(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}

fn main() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/demo.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_glass-ahrs"))
        .arg("replay")
        .arg(&demo)
        .args([
            "--serve",
            "127.0.0.1:0",
            "--headless",
            "--quit-after",
            "120",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut url = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut url)
        .unwrap();
    let addr = url
        .trim()
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_owned();
    std::thread::sleep(Duration::from_secs(2));

    println!("## Server CPU (replay of the demo flight, 20 Hz states, {SECS:.0} s each)\n");
    println!("| clients | process CPU, % of one core | states per client per second |");
    println!("|---|---|---|");
    let mut base = 0.0;
    for clients in [0usize, 1, 8] {
        let pid = child.id();
        let c0 = cpu_secs(pid);
        let t0 = Instant::now();
        let readers: Vec<_> = (0..clients)
            .map(|_| {
                let addr = addr.clone();
                std::thread::spawn(move || {
                    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/state")).unwrap();
                    let until = Instant::now() + Duration::from_secs_f64(SECS);
                    let mut n = 0u64;
                    while Instant::now() < until {
                        if let Ok(tungstenite::Message::Text(_)) = ws.read() {
                            n += 1;
                        }
                    }
                    n
                })
            })
            .collect();
        if clients == 0 {
            std::thread::sleep(Duration::from_secs_f64(SECS));
        }
        let counts: Vec<u64> = readers.into_iter().map(|r| r.join().unwrap()).collect();
        let wall = t0.elapsed().as_secs_f64();
        let cpu = 100.0 * (cpu_secs(pid) - c0) / wall;
        if clients == 0 {
            base = cpu;
        }
        let rate = if counts.is_empty() {
            "–".to_owned()
        } else {
            let min = counts.iter().min().unwrap();
            let max = counts.iter().max().unwrap();
            format!("{:.1}–{:.1}", *min as f64 / SECS, *max as f64 / SECS)
        };
        println!(
            "| {clients} | {cpu:.2} (server: {:+.2}) | {rate} |",
            cpu - base
        );
    }

    let size = |accept: &str| {
        let mut s = TcpStream::connect(&addr).unwrap();
        write!(
            s,
            "GET /glass_web_bg.wasm HTTP/1.1\r\nHost: x\r\nAccept-Encoding: {accept}\r\n\r\n"
        )
        .unwrap();
        let mut out = Vec::new();
        s.read_to_end(&mut out).unwrap();
        let split = out.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
        out.len() - split - 4
    };
    println!("\n## The page's WebAssembly as served\n");
    println!("| encoding | bytes |");
    println!("|---|---|");
    println!("| identity | {} |", size("identity"));
    println!("| gzip | {} |", size("gzip"));
    let _ = child.kill();
    let _ = child.wait();
}
