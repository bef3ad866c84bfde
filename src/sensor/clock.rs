//! Sensor clocks onto the host's: a message that carries receiver time (UBX iTOW) or sensor
//! time (`$GYRO` µs) is stamped with it, mapped by the smallest offset seen (the least
//! delayed arrival), so arrival jitter does not reach the filter.

/// Maps a sensor's clock onto the host's by the smallest offset seen.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ClockMap {
    offset_ns: Option<i128>,
    last_device_ns: Option<i128>,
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
        self.offset_ns = Some(offset);
        self.last_device_ns = Some(device_ns);
        let t = device_ns + offset;
        u64::try_from(t.clamp(0, i128::from(host_ns))).unwrap_or(host_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
