//! Real-time playback of a [`Replay`]: the playhead moves by the real time the caller says
//! has passed (× speed), and every record up to it goes to the filter. No clock and no
//! thread: the desktop's player runs it on a thread of its own, the browser once a frame.

use super::{Replay, ReplayError, Source, accel_of, fix_of};
use crate::{Message, Reader, Record};
use glass_core::{Ahrs, Counters, Estimate};

/// A control sent to the player.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Control {
    /// Run.
    Play,
    /// Hold the playhead.
    Pause,
    /// Playback speed, × real time (clamped to 1–16).
    Speed(f64),
    /// Move the playhead to this many seconds from the start.
    Seek(f64),
    /// Drop (true) or pass (false) the GPS messages (attitudes and baselines): an outage.
    GpsOff(bool),
}

/// What the player publishes, read by the display each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The filter's estimate (`None` before the first gyro sample).
    pub estimate: Option<Estimate>,
    /// Playhead, ns of recording time.
    pub playhead_ns: u64,
    /// First and last log time of the recording, ns.
    pub span_ns: (u64, u64),
    /// Running?
    pub playing: bool,
    /// × real time.
    pub speed: f64,
    /// GPS switched off by the user?
    pub gps_off: bool,
    /// The latest accelerometer sample at the playhead (slip and load factor) and its log
    /// time, when the recording has one.
    pub accel: Option<(u64, glass_core::AccelReading)>,
    /// The latest `/gps/fix` at the playhead and its log time (it keeps coming with the
    /// GPS switched off: that switch is about the attitude).
    pub fix: Option<(u64, glass_core::GpsFix)>,
    /// The filter's counters.
    pub counters: Counters,
    /// Warnings about the file, and a reading error if one stopped playback.
    pub warnings: Vec<String>,
    /// The player itself failed (its thread panicked), in a sentence: the display shows
    /// ATT FAIL and says so, and the command exits non-zero.
    pub failed: Option<String>,
}

impl Snapshot {
    /// Seconds from the start to the playhead.
    #[must_use]
    pub fn position_secs(&self) -> f64 {
        self.playhead_ns.saturating_sub(self.span_ns.0) as f64 * 1e-9
    }

    /// Length of the recording, s.
    #[must_use]
    pub fn length_secs(&self) -> f64 {
        self.span_ns.1.saturating_sub(self.span_ns.0) as f64 * 1e-9
    }

    /// The accelerometer's reading at the playhead while its sample is at most
    /// `stale_secs` old (`None` without one: the display shows dashes, not an old value).
    #[must_use]
    pub fn accel_within(&self, stale_secs: f64) -> Option<glass_core::AccelReading> {
        glass_core::AccelReading::at(self.accel, self.playhead_ns, stale_secs)
    }

    /// Age of the newest gyro sample at the playhead, s (infinite before the first).
    #[must_use]
    pub fn gyro_age_secs(&self) -> f64 {
        self.estimate
            .as_ref()
            .and_then(|e| e.time_ns)
            .map_or(f64::INFINITY, |t| {
                self.playhead_ns.saturating_sub(t) as f64 * 1e-9
            })
    }
}

/// A replay being played: the filter at the playhead and the reader just past it.
pub struct Playback<S: Source> {
    replay: Replay<S>,
    reader: Option<Reader<S::Bytes>>,
    next: Option<Record>,
    filter: Option<Ahrs>,
    snap: Snapshot,
}

impl<S: Source> Playback<S> {
    /// Ready to play `replay` from its start, playing at 1×.
    ///
    /// # Errors
    /// [`ReplayError`] when the recording can no longer be read.
    pub fn new(replay: Replay<S>) -> Result<Self, ReplayError> {
        let span_ns = replay.span_ns().unwrap_or((0, 0));
        let snap = Snapshot {
            estimate: None,
            playhead_ns: span_ns.0,
            span_ns,
            playing: true,
            speed: 1.0,
            gps_off: false,
            accel: None,
            fix: None,
            counters: Counters::default(),
            warnings: replay.warnings().to_vec(),
            failed: None,
        };
        let mut p = Self {
            replay,
            reader: None,
            next: None,
            filter: None,
            snap,
        };
        p.seek_ns(span_ns.0)?;
        p.refresh();
        Ok(p)
    }

    /// The replay played.
    #[must_use]
    pub fn replay(&self) -> &Replay<S> {
        &self.replay
    }

    fn seek_ns(&mut self, t_ns: u64) -> Result<(), ReplayError> {
        let r = self.replay.resume_at(t_ns)?;
        self.filter = r.filter;
        self.reader = r.reader;
        self.next = r.next;
        self.snap.accel = r.accel;
        self.snap.fix = r.fix;
        self.snap.playhead_ns = t_ns;
        Ok(())
    }

    /// Carries out a control (a failed seek becomes a warning in the snapshot).
    pub fn control(&mut self, c: Control) {
        match c {
            Control::Play => self.snap.playing = true,
            Control::Pause => self.snap.playing = false,
            Control::Speed(s) => {
                self.snap.speed = if s.is_finite() {
                    s.clamp(1.0, 16.0)
                } else {
                    1.0
                }
            }
            Control::GpsOff(off) => self.snap.gps_off = off,
            Control::Seek(secs) => {
                let (start, end) = self.snap.span_ns;
                let secs = if secs.is_finite() { secs.max(0.0) } else { 0.0 };
                let t = start.saturating_add((secs * 1e9) as u64).min(end);
                if let Err(e) = self.seek_ns(t) {
                    self.snap.warnings.push(e.to_string());
                }
            }
        }
        self.refresh();
    }

    /// Moves the playhead on by `real_secs` of real time (× speed, when playing), stopping
    /// at the end, and fuses every record up to it.
    pub fn advance(&mut self, real_secs: f64) {
        if self.snap.playing && real_secs.is_finite() && real_secs > 0.0 {
            let end = self.snap.span_ns.1;
            let step_ns = (real_secs * self.snap.speed * 1e9) as u64;
            self.snap.playhead_ns = self.snap.playhead_ns.saturating_add(step_ns).min(end);
            if self.snap.playhead_ns >= end {
                self.snap.playing = false;
            }
        }
        if let Err(e) = self.feed_to_playhead() {
            self.snap.warnings.push(e.to_string());
            self.snap.playing = false;
        }
        self.refresh();
    }

    /// Feeds every record up to the playhead.
    fn feed_to_playhead(&mut self) -> Result<(), ReplayError> {
        loop {
            if self.next.is_none() {
                self.next = match self.reader.as_mut().and_then(Iterator::next) {
                    Some(item) => Some(item?),
                    None => return Ok(()),
                };
            }
            let Some(rec) = self
                .next
                .take_if(|r| r.log_time_ns() <= self.snap.playhead_ns)
            else {
                return Ok(());
            };
            let Some(msg) = self.replay.message(&rec) else {
                continue;
            };
            if let Some(a) = accel_of(rec.log_time_ns(), &msg) {
                self.snap.accel = Some(a);
            }
            if let Some(fix) = fix_of(rec.log_time_ns(), &msg) {
                self.snap.fix = Some(fix);
            }
            match msg {
                Message::GpsAttitude(_) | Message::GpsBaseline(_) if self.snap.gps_off => {}
                _ => {
                    self.replay
                        .feed_message(&mut self.filter, rec.log_time_ns(), &msg)?;
                }
            }
        }
    }

    fn refresh(&mut self) {
        self.snap.estimate = self.filter.as_ref().map(Ahrs::estimate);
        self.snap.counters = self
            .filter
            .as_ref()
            .map(|f| *f.counters())
            .unwrap_or_default();
        if let Some(reader) = self.reader.as_mut() {
            self.snap.warnings.extend(reader.take_warnings());
        }
    }

    /// The state now.
    #[must_use]
    pub fn snapshot(&self) -> &Snapshot {
        &self.snap
    }
}
