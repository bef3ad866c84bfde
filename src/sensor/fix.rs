//! `/gps/fix` from what a receiver sends. UBX NAV-PVT is a whole fix. NMEA splits it: GGA
//! has the position, altitude, fix quality and satellites; RMC or VTG the ground speed and
//! track; none has the vertical speed, which is taken from the GGA altitude's change.
//!
//! A GGA makes a fix with the latest valid velocity heard at most [`VELOCITY_MAX_AGE_NS`]
//! before it (a receiver sends its epoch's sentences together, in an order of its own),
//! and the previous GGA's altitude at most [`CLIMB_MAX_GAP_MS`] earlier. A GGA without
//! either makes none (counted): its numbers stay in the raw recording. A GGA without a fix
//! makes a fix of kind `none` at once, so that an outage shows.

use glass_core::{FixKind, GpsFix};

/// The oldest velocity (RMC, VTG) a GGA is paired with.
pub const VELOCITY_MAX_AGE_NS: u64 = 1_500_000_000;
/// The longest time between two GGAs whose altitudes give the vertical speed.
pub const CLIMB_MAX_GAP_MS: u32 = 2_000;
const DAY_MS: u32 = 86_400_000;

/// What a GGA says (see [`crate::sensor::decode::Reading::Position`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Position {
    /// Latitude and longitude, °.
    pub lat_lon_deg: [f64; 2],
    /// Altitude above mean sea level, m.
    pub alt_msl_m: Option<f64>,
    /// The kind of fix.
    pub fix: FixKind,
    /// Satellites used.
    pub num_sv: u8,
    /// UTC ms since midnight.
    pub utc_ms: Option<u32>,
}

/// Why a GGA made no fix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unpaired {
    /// No valid RMC or VTG within [`VELOCITY_MAX_AGE_NS`].
    NoVelocity,
    /// The first GGA, or one after a gap: the vertical speed is not known yet.
    NoClimb,
}

/// Pairs NMEA sentences into fixes, for one receiver.
#[derive(Clone, Debug, Default)]
pub struct Assembler {
    /// `(host ns, ground speed m/s, track °)` of the latest valid velocity.
    velocity: Option<(u64, f64, Option<f64>)>,
    /// The latest track heard: standing still, RMC and VTG leave it empty.
    track_deg: f64,
    /// `(utc ms or host ms, altitude m)` of the previous GGA with an altitude.
    previous_alt: Option<(u32, f64)>,
}

impl Assembler {
    /// An RMC or VTG heard at `host_ns`.
    pub fn velocity(&mut self, host_ns: u64, speed_mps: f64, track_deg: Option<f64>, valid: bool) {
        if valid {
            self.velocity = Some((host_ns, speed_mps, track_deg));
            if let Some(t) = track_deg {
                self.track_deg = t;
            }
        }
    }

    /// A GGA heard at `host_ns`: the fix it makes, or why none.
    ///
    /// # Errors
    /// [`Unpaired`] when it makes no fix.
    pub fn position(&mut self, host_ns: u64, p: &Position) -> Result<GpsFix, Unpaired> {
        if !p.fix.has_position() {
            self.previous_alt = None;
            return Ok(GpsFix::none(p.num_sv));
        }
        // Without UTC, the host's clock (ms, wrapping as a day does).
        let now_ms = p
            .utc_ms
            .unwrap_or(((host_ns / 1_000_000) % u64::from(DAY_MS)) as u32);
        let (fix, climb) = if let Some(alt) = p.alt_msl_m {
            let climb = self.previous_alt.and_then(|(t0, alt0)| {
                let dt_ms = (now_ms + DAY_MS - t0) % DAY_MS;
                (dt_ms > 0 && dt_ms <= CLIMB_MAX_GAP_MS)
                    .then(|| (alt - alt0) / (f64::from(dt_ms) * 1e-3))
            });
            self.previous_alt = Some((now_ms, alt));
            (p.fix, climb)
        } else {
            // A position without an altitude is a 2-D one.
            self.previous_alt = None;
            (FixKind::TwoD, Some(0.0))
        };
        let (speed, track) = match self.velocity {
            Some((t, speed, track)) if host_ns.saturating_sub(t) <= VELOCITY_MAX_AGE_NS => {
                (speed, track.unwrap_or(self.track_deg))
            }
            _ => return Err(Unpaired::NoVelocity),
        };
        let Some(climb) = climb else {
            return Err(Unpaired::NoClimb);
        };
        Ok(GpsFix {
            lat_deg: p.lat_lon_deg[0],
            lon_deg: p.lat_lon_deg[1],
            alt_msl_m: p.alt_msl_m.unwrap_or(0.0),
            ground_speed_mps: speed,
            track_deg: track,
            vertical_speed_mps: climb,
            fix,
            num_sv: p.num_sv,
            h_acc_m: None,
            v_acc_m: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gga(utc_ms: u32, alt: f64) -> Position {
        Position {
            lat_lon_deg: [47.5, 8.5],
            alt_msl_m: Some(alt),
            fix: FixKind::ThreeD,
            num_sv: 9,
            utc_ms: Some(utc_ms),
        }
    }

    #[test]
    fn a_gga_pairs_with_the_latest_velocity_and_climbs_from_the_previous_altitude() {
        let mut a = Assembler::default();
        a.velocity(0, 50.0, Some(90.0), true);
        assert_eq!(
            a.position(100_000_000, &gga(1000, 500.0)),
            Err(Unpaired::NoClimb)
        );
        a.velocity(1_000_000_000, 51.0, None, true);
        let f = a.position(1_100_000_000, &gga(1500, 502.5)).unwrap();
        assert!((f.vertical_speed_mps - 5.0).abs() < 1e-12, "{f:?}");
        assert_eq!((f.ground_speed_mps, f.track_deg), (51.0, 90.0));
        // An invalid velocity is not used; a stale one is not either.
        a.velocity(2_000_000_000, 99.0, Some(10.0), false);
        assert_eq!(
            a.position(2_700_000_000, &gga(2500, 503.0)),
            Err(Unpaired::NoVelocity)
        );
        // Across midnight the climb still comes out.
        a.velocity(3_000_000_000, 20.0, Some(1.0), true);
        a.position(3_000_000_000, &gga(DAY_MS - 500, 100.0)).ok();
        let f = a.position(3_100_000_000, &gga(500, 99.0)).unwrap();
        assert!((f.vertical_speed_mps + 1.0).abs() < 1e-12, "{f:?}");
        // After a gap the climb is primed again.
        a.velocity(9_000_000_000, 20.0, Some(1.0), true);
        assert_eq!(
            a.position(9_000_000_000, &gga(9000, 99.0)),
            Err(Unpaired::NoClimb)
        );
    }

    #[test]
    fn no_fix_is_said_at_once_and_forgets_the_altitude() {
        let mut a = Assembler::default();
        a.velocity(0, 50.0, Some(90.0), true);
        a.position(0, &gga(0, 10.0)).ok();
        let none = a
            .position(
                500_000_000,
                &Position {
                    fix: FixKind::None,
                    alt_msl_m: None,
                    ..gga(500, 0.0)
                },
            )
            .unwrap();
        assert_eq!(none.fix, FixKind::None);
        assert_eq!(
            a.position(900_000_000, &gga(900, 12.0)),
            Err(Unpaired::NoClimb)
        );
    }
}
