//! What a live session shows: each source's link and counters, and the snapshot the window
//! and the status line read.

use super::framing::FrameCounters;
use glass_core::{Counters, Estimate, GpsFix};
use std::collections::BTreeSet;

/// A source's link.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Link {
    /// Not opened yet.
    Waiting,
    /// Open, bytes may come.
    Connected,
    /// Gone (unplugged, failed to open): the reason; it is being retried.
    Lost(String),
}

/// Per-source counters, shown in the overlay.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SourceCounters {
    /// What the framer saw: good frames, bad checksums, junk bytes, resyncs.
    pub frames: FrameCounters,
    /// Good frames of messages not used here.
    pub unknown: u64,
    /// Good frames whose fields did not parse.
    pub malformed: u64,
    /// Measurements decoded.
    pub readings: u64,
    /// Times the port was lost.
    pub lost: u64,
    /// NMEA GGAs that made no `/gps/fix`: no RMC or VTG with them, or the first of a run
    /// (its vertical speed not known yet; see [`crate::sensor::fix`]); and `$PHASE` epochs
    /// dropped incomplete (a satellite's line lost).
    pub unpaired: u64,
}

/// What one source looks like now.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SourceStatus {
    /// The port's path.
    pub port: String,
    /// Its link.
    pub link: Link,
    /// Its counters.
    pub counters: SourceCounters,
    /// Host time of its latest byte, ns.
    pub last_byte_ns: Option<u64>,
    /// What it has sent: `gyro`, `attitude`, `baseline`, `heading`, `position`,
    /// `velocity`, `phase`.
    pub sends: BTreeSet<&'static str>,
}

impl SourceStatus {
    /// One line for the overlay: `PORT: gyro, attitude — 1234 good, 2 bad, 0 unknown, 1 resync`.
    #[must_use]
    pub fn line(&self, now_ns: u64) -> String {
        let state = match &self.link {
            Link::Waiting => "waiting".to_owned(),
            Link::Lost(why) => format!("LOST ({why})"),
            Link::Connected => match self.last_byte_ns {
                Some(t) if now_ns.saturating_sub(t) > SILENT_NS => "SILENT".to_owned(),
                None => "no data".to_owned(),
                Some(_) => "ok".to_owned(),
            },
        };
        let sends: Vec<&str> = self.sends.iter().copied().collect();
        let c = &self.counters;
        format!(
            "{}: {state}{}{} — {} good, {} bad checksum, {} unknown, {} resyncs",
            self.port,
            if sends.is_empty() { "" } else { ", " },
            sends.join("+"),
            c.frames.frames,
            c.frames.bad_checksum,
            c.unknown + c.malformed,
            c.frames.resyncs,
        )
    }

    /// Whether the source is not delivering: lost, or connected but silent for a second.
    #[must_use]
    pub fn is_down(&self, now_ns: u64) -> bool {
        match self.link {
            Link::Lost(_) => true,
            Link::Waiting => false,
            Link::Connected => self
                .last_byte_ns
                .is_some_and(|t| now_ns.saturating_sub(t) > SILENT_NS),
        }
    }
}

/// A connected source with no byte for this long is shown silent.
pub(super) const SILENT_NS: u64 = 1_000_000_000;

/// What the display and the status line read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LiveSnapshot {
    /// The filter's estimate, after the first gyro sample.
    pub estimate: Option<Estimate>,
    /// Host time of the latest gyro sample, ns.
    pub last_gyro_ns: Option<u64>,
    /// Host time of this snapshot, ns.
    pub now_ns: u64,
    /// The filter's counters.
    pub counters: Counters,
    /// Every source.
    pub sources: Vec<SourceStatus>,
    /// Warnings so far (mounting, duplicate sources), newest last.
    pub warnings: Vec<String>,
    /// The latest GPS fix and the host time it came, ns.
    pub fix: Option<(u64, GpsFix)>,
    /// The latest accelerometer reading and the host time it came, ns.
    pub accel: Option<(u64, glass_core::AccelReading)>,
    /// The live session's thread failed (a panic), in a sentence: the display shows ATT
    /// FAIL and says so, never the last attitude frozen.
    pub failed: Option<String>,
}

impl LiveSnapshot {
    /// What the display shows of the latest GPS fix now (dashes when it is old).
    #[must_use]
    pub fn nav(&self) -> glass_display::ui::nav::Nav {
        glass_display::ui::nav::Nav::of_latest(self.fix.as_ref(), self.now_ns)
    }

    /// The accelerometer's reading while it is fresh (at most the display's
    /// [`glass_display::ui::STALE_SECS`] old): dashes on the G readout otherwise.
    #[must_use]
    pub fn accel_now(&self) -> Option<glass_core::AccelReading> {
        glass_core::AccelReading::at(self.accel, self.now_ns, glass_display::ui::STALE_SECS)
    }

    /// Seconds since the latest gyro sample (infinite before the first).
    #[must_use]
    pub fn gyro_age_secs(&self) -> f64 {
        self.last_gyro_ns.map_or(f64::INFINITY, |t| {
            self.now_ns.saturating_sub(t) as f64 * 1e-9
        })
    }
}
