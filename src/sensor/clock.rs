//! Sensor clocks onto the host's: a message that carries receiver time (UBX iTOW) or sensor
//! time (`$GYRO` µs) is stamped with it, mapped by the smallest offset seen (the least
//! delayed arrival), so arrival jitter does not reach the filter.

/// Maps a sensor's clock onto the host's by the smallest offset seen.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ClockMap {
    offset_ns: Option<i128>,
    last_device_ns: Option<i128>,
    /// The last time given out, ns.
    last_given: Option<u64>,
}

impl ClockMap {
    pub(super) fn map(&mut self, device_ns: i128, host_ns: u64) -> u64 {
        let sample = i128::from(host_ns) - device_ns;
        let offset = match (self.offset_ns, self.last_device_ns) {
            (Some(o), Some(last)) if device_ns >= last && (sample - o).abs() <= 1_000_000_000 => {
                // Let the offset creep up by 100 ppm of the elapsed time, so clock drift
                // cannot leave it behind; an early arrival pulls it down at once.
                (o + (device_ns - last) / 10_000).min(sample)
            }
            // First sample, the sensor's clock jumped (reset, week rollover) or drifted away.
            _ => sample,
        };
        let ran_on = self.last_device_ns.is_some_and(|last| device_ns > last);
        self.offset_ns = Some(offset);
        self.last_device_ns = Some(device_ns);
        let t =
            u64::try_from((device_ns + offset).clamp(0, i128::from(host_ns))).unwrap_or(host_ns);
        // Samples of one read that each lower the offset all map to its arrival: a clock
        // that ran on must still stamp them apart (one stamped at or before the last is lost
        // to the filter), 1 ns apart at the least.
        let t = match self.last_given {
            Some(last) if ran_on && t <= last => last + 1,
            _ => t,
        };
        self.last_given = Some(t);
        t
    }
}

/// Watches the host's wall clock against its monotonic one: a step (an NTP correction, a
/// suspend and resume, a user setting the clock) shows as a change in their difference.
#[derive(Clone, Copy, Debug)]
pub struct WallWatch {
    /// Wall minus monotonic, s, when last looked.
    offset_secs: f64,
}

impl WallWatch {
    /// A step smaller than this, s, is a clock's ordinary slewing, not reported.
    pub const STEP_SECS: f64 = 0.5;

    /// Starts from the clocks' difference now (`mono_ns` on the session's clock, `wall_s`
    /// since the Unix epoch).
    #[must_use]
    pub fn new(mono_ns: u64, wall_s: f64) -> Self {
        Self {
            offset_secs: wall_s - mono_ns as f64 * 1e-9,
        }
    }

    /// The step since the last look, s, if there was one. Look about once a second: a
    /// difference that changes slowly (NTP slewing, at most 0.5 ms a second) is followed,
    /// never added up into a step.
    pub fn look(&mut self, mono_ns: u64, wall_s: f64) -> Option<f64> {
        let offset = wall_s - mono_ns as f64 * 1e-9;
        let step = offset - self.offset_secs;
        self.offset_secs = offset;
        (step.abs() >= Self::STEP_SECS).then_some(step)
    }
}

/// The session's monotonic time (`mono`, ns) and the wall clock ([`wall_secs`]) read
/// together, for [`WallWatch`]: a delay between the two reads (the thread descheduled on
/// a busy host) would count as a step of the wall clock and change the step the box
/// reports. A pair whose monotonic reads either side of the wall clock's are more than
/// 1 ms apart is read again, three times at most, and the closest pair kept; the time
/// given is the middle of its two reads.
#[must_use]
pub fn clocks_together(mono: impl Fn() -> u64, wall: impl Fn() -> f64) -> (u64, f64) {
    const CLOSE_NS: u64 = 1_000_000;
    let mut best = (u64::MAX, (0, 0.0));
    for _ in 0..3 {
        let before = mono();
        let wall_s = wall();
        let spread = mono().saturating_sub(before);
        let pair = (before + spread / 2, wall_s);
        if spread <= CLOSE_NS {
            return pair;
        }
        if spread <= best.0 {
            best = (spread, pair);
        }
    }
    best.1
}

/// The wall clock, s since the Unix epoch (0 before it).
#[must_use]
pub fn wall_secs() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_watch_sees_steps_not_slewing() {
        let mut w = WallWatch::new(0, 1_000.0);
        // Slewing: 0.1 s over 100 s, looked at every second, is not a step.
        for k in 1..=100u32 {
            let mono = u64::from(k) * 1_000_000_000;
            assert_eq!(w.look(mono, 1_000.0 + f64::from(k) * 1.001), None);
        }
        // NTP steps back 2 s.
        let back = w.look(101_000_000_000, 1_099.0).unwrap();
        assert!((back + 2.1).abs() < 1e-9, "{back}");
        assert_eq!(w.look(102_000_000_000, 1_100.0), None);
        // Suspend and resume: 30 s forward.
        let fwd = w.look(103_000_000_000, 1_131.0).unwrap();
        assert!((fwd - 30.0).abs() < 1e-9, "{fwd}");
    }

    /// [`clocks_together`] over monotonic reads `reads` and a wall clock counting 1, 2, 3 s.
    fn scripted(reads: &[u64]) -> (u64, f64) {
        use std::cell::Cell;
        let (k, w) = (Cell::new(0), Cell::new(0.0));
        let mono = || {
            k.set(k.get() + 1);
            reads[k.get() - 1]
        };
        let wall = || {
            w.set(w.get() + 1.0);
            w.get()
        };
        clocks_together(mono, wall)
    }

    #[test]
    fn the_clocks_are_read_together_or_again() {
        // Monotonic reads 5 ms, then 3 ms, then 0.5 ms either side of the wall clock's: the
        // third pair is taken, its time the middle of its reads.
        let reads = [0, 5_000_000, 10_000_000, 13_000_000, 20_000_000, 20_500_000];
        assert_eq!(scripted(&reads), (20_250_000, 3.0));
        // Never close: the closest of the three, and no fourth read.
        let reads = [0, 5_000_000, 10_000_000, 12_000_000, 20_000_000, 24_000_000];
        assert_eq!(scripted(&reads), (11_000_000, 2.0));
        // The real clocks, back to back, agree with themselves.
        let start = std::time::Instant::now();
        let (t, wall_s) = clocks_together(
            || u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX),
            wall_secs,
        );
        assert!(t < 1_000_000_000 && (wall_s - wall_secs()).abs() < 1.0);
    }

    #[test]
    fn clock_map_takes_the_least_delayed_arrival() {
        let mut c = ClockMap::default();
        // A sample every 10 ms of the sensor's clock, arriving 1.001 s later on the host's
        // clock plus 0–5 ms of jitter (none for the first): the mapped times are the
        // sensor's, shifted by the least delay, without the jitter.
        for k in 0..200u64 {
            let device = k * 10_000_000;
            let jitter = if k == 0 { 0 } else { (k * 7919) % 5_000_000 };
            let host = device + 1_001_000_000 + jitter;
            let t = c.map(i128::from(device), host);
            // Within the 100 ppm creep allowance of the exact shift, and never ahead of the
            // arrival.
            let exact = device + 1_001_000_000;
            assert!(
                t >= exact && t - exact <= device / 10_000 + 1,
                "{k}: {t} vs {exact}"
            );
            assert!(t <= host);
        }
        // The sensor restarts its clock: the map starts over rather than stamping the past.
        let t = c.map(0, 5_000_000_000);
        assert_eq!(t, 5_000_000_000);
    }

    #[test]
    fn samples_of_one_read_are_stamped_apart() {
        let mut c = ClockMap::default();
        // 1 kHz, each sample read alone 3 ms late; then one read at 12.2 ms brings samples
        // 10 and 11 (2.2 and 1.2 ms late): each lowers the offset, both map to the arrival,
        // and the second is stamped 1 ns after the first, not on it.
        let mut last = 0;
        for k in 0..10u64 {
            last = c.map(i128::from(k * 1_000_000), k * 1_000_000 + 3_000_000);
        }
        let a = c.map(10_000_000, 12_200_000);
        let b = c.map(11_000_000, 12_200_000);
        assert!(a > last && b > a, "{last} {a} {b}");
        assert_eq!((a, b), (12_200_000, 12_200_001));
        // From there on the least delay, 1.2 ms (and the creep's 100 ppm of the 1 ms since).
        assert_eq!(c.map(12_000_000, 13_500_000), 13_200_100);
    }
}
