//! Serial ports, each read on its own thread with the `serialport` crate, reporting bytes,
//! connection and loss as [`PortEvent`]s. A port that fails or disappears is reported at once
//! (a read error, or its device node gone, checked every 100 ms) and reopened every 200 ms
//! until it comes back.

use std::io::Read;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

/// A port as given on the command line, `PATH[:BAUD]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortSpec {
    /// Device path.
    pub path: String,
    /// Baud rate.
    pub baud: u32,
}

/// A `--port PATH[:BAUD]` that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("--port {spec}: {reason}")]
pub struct PortSpecError {
    /// What was given.
    pub spec: String,
    /// What is wrong with it.
    pub reason: String,
}

/// The baud rate when `--port` gives none.
pub const DEFAULT_BAUD: u32 = 115_200;

impl PortSpec {
    /// Parses `PATH[:BAUD]`.
    ///
    /// # Errors
    /// [`PortSpecError`] when the baud rate is not a whole number from 300 to 4 000 000,
    /// or there is no path.
    pub fn parse(text: &str) -> Result<Self, PortSpecError> {
        let bad = |reason: String| PortSpecError {
            spec: text.to_owned(),
            reason,
        };
        if let Some((path, baud)) = text.rsplit_once(':')
            && !baud.is_empty()
            && baud.chars().all(|c| c.is_ascii_digit())
        {
            let b: u32 = baud
                .parse()
                .map_err(|_| bad(format!("baud rate {baud} is too large")))?;
            if !(300..=4_000_000).contains(&b) {
                return Err(bad(format!("baud rate {b} is outside 300 to 4000000")));
            }
            if path.is_empty() {
                return Err(bad("no device path before the baud rate".to_owned()));
            }
            return Ok(Self {
                path: path.to_owned(),
                baud: b,
            });
        }
        if text.is_empty() {
            return Err(bad("a device path is needed".to_owned()));
        }
        Ok(Self {
            path: text.to_owned(),
            baud: DEFAULT_BAUD,
        })
    }
}

/// What a port thread reports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PortEvent {
    /// The port opened.
    Connected {
        /// Its index in `--port` order.
        source: usize,
        /// Host time, ns.
        host_ns: u64,
    },
    /// The port failed or vanished (and is being retried).
    Lost {
        /// Its index.
        source: usize,
        /// Host time, ns.
        host_ns: u64,
        /// Why, in a few words.
        reason: String,
    },
    /// Bytes read.
    Bytes {
        /// Its index.
        source: usize,
        /// Host time of the read, ns.
        host_ns: u64,
        /// The bytes.
        data: Vec<u8>,
    },
}

/// The host's monotonic clock, ns since the session started.
#[derive(Clone, Copy, Debug)]
pub struct Clock(Instant);

impl Clock {
    /// Starts now.
    #[must_use]
    pub fn start() -> Self {
        Self(Instant::now())
    }

    /// Nanoseconds since the start.
    #[must_use]
    pub fn now_ns(&self) -> u64 {
        u64::try_from(self.0.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }
}

/// Reads one port until `stop`, reopening it whenever it is lost.
///
/// # Errors
/// The OS's error when the thread cannot be started.
pub fn spawn(
    source: usize,
    spec: PortSpec,
    clock: Clock,
    tx: Sender<PortEvent>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name(format!("port {}", spec.path))
        .spawn(move || {
            let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run(source, &spec, clock, &tx, &stop);
            }));
            // A reader that failed is a port lost, with the reason: never a silent one.
            if let Err(p) = ran {
                let _ = tx.send(PortEvent::Lost {
                    source,
                    host_ns: clock.now_ns(),
                    reason: format!(
                        "its reader thread failed ({}); the port is no longer read",
                        glass_format::panic_message(&*p)
                    ),
                });
            }
        })
}

fn run(source: usize, spec: &PortSpec, clock: Clock, tx: &Sender<PortEvent>, stop: &AtomicBool) {
    assert!(!glass_format::fail_point("port"), "fail point `port`");
    let mut last_reason = None::<String>;
    while !stop.load(Ordering::Relaxed) {
        let port = serialport::new(&spec.path, spec.baud)
            .timeout(Duration::from_millis(20))
            .open();
        let mut port = match port {
            Ok(p) => p,
            Err(e) => {
                let reason = e.to_string();
                // Report a failure once until it changes.
                if last_reason.as_ref() != Some(&reason) {
                    let _ = tx.send(PortEvent::Lost {
                        source,
                        host_ns: clock.now_ns(),
                        reason: reason.clone(),
                    });
                    last_reason = Some(reason);
                }
                std::thread::sleep(Duration::from_millis(200));
                continue;
            }
        };
        if tx
            .send(PortEvent::Connected {
                source,
                host_ns: clock.now_ns(),
            })
            .is_err()
        {
            return;
        }
        let mut buf = vec![0u8; 4096];
        let mut last_check = Instant::now();
        let reason = loop {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            match port.read(&mut buf) {
                Ok(0) => break "end of stream".to_owned(),
                Ok(n) => {
                    let ev = PortEvent::Bytes {
                        source,
                        host_ns: clock.now_ns(),
                        data: buf[..n].to_vec(),
                    };
                    if tx.send(ev).is_err() {
                        return;
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => break e.to_string(),
            }
            // A device node that vanished while reads merely time out (some drivers).
            if last_check.elapsed() >= Duration::from_millis(100) {
                last_check = Instant::now();
                if !Path::new(&spec.path).exists() {
                    break "the device disappeared".to_owned();
                }
            }
        };
        let _ = tx.send(PortEvent::Lost {
            source,
            host_ns: clock.now_ns(),
            reason: reason.clone(),
        });
        last_reason = Some(reason);
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The serial ports the system lists (`--list-ports`): path and what kind of port it is.
///
/// # Errors
/// The `serialport` crate's error when the ports cannot be enumerated.
pub fn list() -> Result<Vec<(String, String)>, serialport::Error> {
    Ok(serialport::available_ports()?
        .into_iter()
        .map(|p| {
            let kind = match p.port_type {
                serialport::SerialPortType::UsbPort(u) => format!(
                    "USB {:04x}:{:04x}{}",
                    u.vid,
                    u.pid,
                    u.product.map(|s| format!(" {s}")).unwrap_or_default()
                ),
                serialport::SerialPortType::PciPort => "PCI".to_owned(),
                serialport::SerialPortType::BluetoothPort => "Bluetooth".to_owned(),
                serialport::SerialPortType::Unknown => "unknown".to_owned(),
            };
            (p.port_name, kind)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn port_specs_parse_or_say_why_not() {
        assert_eq!(
            PortSpec::parse("/dev/ttyUSB0:921600").unwrap(),
            PortSpec {
                path: "/dev/ttyUSB0".to_owned(),
                baud: 921_600
            }
        );
        assert_eq!(PortSpec::parse("/dev/ttyACM0").unwrap().baud, DEFAULT_BAUD);
        assert!(
            PortSpec::parse("/dev/x:12")
                .unwrap_err()
                .to_string()
                .contains("outside")
        );
        assert!(
            PortSpec::parse(":9600")
                .unwrap_err()
                .to_string()
                .contains("no device path")
        );
    }
}
