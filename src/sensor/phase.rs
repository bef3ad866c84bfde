//! `$PHASE` lines into whole carrier-phase epochs (the satellites of one receiver time, until
//! the epoch's count of them has come) and each epoch solved for the array's attitude with a
//! calibration: the live session's and `level`'s.

use glass_core::Euler;
use glass_format::{GnssPhaseMsg, SatellitePhase};
use glass_gnss::calibrate::Calibration;
use glass_gnss::pipeline::{SolveOptions, Solver};

/// The carrier-phase chain of a box given a calibration (`--gnss-calibration`): the
/// calibration's baselines, line bias (a prior) and phase map, as `gnss solve --calibration`,
/// the line bias followed causally when asked.
#[derive(Clone, Debug)]
pub struct PhaseSolve {
    solver: Solver,
    baselines_m: [[f64; 3]; 2],
    /// The white part of the phase error, m: what the fixes' slow 1σ leaves out.
    white_m: Option<f64>,
}

/// A solved epoch: the array's attitude, its 1σ and its slow 1σ (rad).
pub type Solved = (Euler, [f64; 3], Option<[f64; 3]>);

impl PhaseSolve {
    /// With `calibration`, the line bias followed over the last `track_hours` when given.
    #[must_use]
    pub fn new(calibration: Calibration, track_hours: Option<f64>) -> Self {
        let baselines_m = calibration.baselines_m;
        let opts = SolveOptions {
            unknown_bias: false,
            calibration: Some(calibration),
            use_map: true,
            line_bias_m: [0.0; 2],
            track_hours,
            causal: true,
            sigma_m: None,
        };
        Self {
            white_m: opts.white_m(),
            solver: Solver::new(opts),
            baselines_m,
        }
    }

    /// The epoch at `t_ns` (host time, in order): its `/gnss/phase` message and, when it
    /// solves, the attitude (`None`: no fix passes the integrity test).
    pub fn epoch(
        &mut self,
        t_ns: u64,
        satellites: Vec<SatellitePhase>,
    ) -> (GnssPhaseMsg, Option<Solved>) {
        let msg = GnssPhaseMsg {
            baselines_m: self.baselines_m,
            satellites,
        };
        let (array, sights) = crate::convert::phase_epoch(&msg);
        let solved = self
            .solver
            .epoch(t_ns as f64 * 1e-9, &array, &sights)
            .ok()
            .map(|sol| {
                let slow = self.white_m.map(|w| sol.slow_sigma_euler(w));
                (sol.euler(), sol.sigma_euler(), slow)
            });
        (msg, solved)
    }
}

/// What one `$PHASE` line did to the epoch being assembled.
#[derive(Debug, Default, PartialEq)]
pub struct Pushed {
    /// The epoch before it was dropped incomplete (this line is of another time or count).
    pub dropped: bool,
    /// This line's satellite was already in the epoch: the line is not used.
    pub duplicate: bool,
    /// The satellites, as they came, of the epoch this line completed.
    pub complete: Option<Vec<SatellitePhase>>,
}

/// The epoch whose satellites are coming.
#[derive(Debug, Default)]
pub struct PhaseAssembler {
    pending: Option<(u64, u8, Vec<SatellitePhase>)>,
}

impl PhaseAssembler {
    /// One satellite of the epoch at `time_us` with `count` satellites.
    pub fn push(&mut self, time_us: u64, count: u8, sat: SatellitePhase) -> Pushed {
        let mut out = Pushed::default();
        let (t, n, mut sats) = match self.pending.take() {
            Some((t, n, sats)) if t == time_us && n == count => (t, n, sats),
            other => {
                out.dropped = other.is_some();
                (time_us, count, Vec::with_capacity(usize::from(count)))
            }
        };
        if sats.iter().any(|s| s.id == sat.id) {
            out.duplicate = true;
        } else {
            sats.push(sat);
        }
        if sats.len() < usize::from(n) {
            self.pending = Some((t, n, sats));
        } else {
            out.complete = Some(sats);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sat(id: u8) -> SatellitePhase {
        SatellitePhase {
            id,
            azimuth_deg: 10.0 * f64::from(id),
            elevation_deg: 45.0,
            phase_cycles: [0.25, -0.5],
        }
    }

    #[test]
    fn an_epoch_completes_with_its_count_and_a_short_one_is_dropped() {
        let mut a = PhaseAssembler::default();
        assert_eq!(a.push(1, 2, sat(3)), Pushed::default());
        // The same satellite again: not used; then the second completes the epoch.
        assert!(a.push(1, 2, sat(3)).duplicate);
        let done = a.push(1, 2, sat(5));
        assert_eq!(done.complete, Some(vec![sat(3), sat(5)]));
        assert!(!done.dropped);
        // A line of the next epoch after one of two: the first is dropped whole.
        assert_eq!(a.push(2, 2, sat(3)), Pushed::default());
        let next = a.push(3, 1, sat(7));
        assert!(next.dropped);
        assert_eq!(next.complete, Some(vec![sat(7)]));
        // Another count at the same time is another epoch too.
        assert_eq!(a.push(4, 3, sat(1)), Pushed::default());
        assert!(a.push(4, 2, sat(2)).dropped);
    }
}
