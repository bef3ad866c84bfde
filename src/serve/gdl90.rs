//! The GDL90 sender (`--gdl90 HOST:PORT`, repeatable, on `replay` and `live`): the box's
//! attitude to EFB apps over UDP, from the same states the page gets
//! ([`super::StateSource`]). Every 50 ms one datagram to each target with the messages due:
//! the Stratux/Levil AHRS at 20 Hz; ForeFlight's AHRS, the Ownship report and the
//! Geometric Altitude at 5 Hz; the Heartbeat and ForeFlight's ID at 1 Hz (`crate::gdl90`).
//! A state that says `failed`, or that is older than half a second, sends the AHRS fields
//! as invalid, never the last good value. The ownship comes from the state's GPS fix while
//! the display would show it (`glass_display::ui::nav::usable`: a position, at most 2 s
//! old); without one the Heartbeat says
//! "GPS position not valid" and no ownship goes out.

use super::StateSource;
use super::discover::Listener;
use crate::gdl90::{self, AhrsValues};
use glass_core::{FixKind, GpsFix, Mode};
use glass_display::ui::nav::{FT_PER_M, KT_PER_MPS};
use glass_display::wire::State;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The sender's tick, and the Stratux AHRS's rate with it.
const TICK: Duration = Duration::from_millis(50);
/// A state older than this sends invalid AHRS fields, ms.
const STALE_MS: f64 = 500.0;
/// An axis whose 1σ is above this goes out invalid, °: not known well enough to fly by.
pub const KNOWN_SIGMA_DEG: f32 = 5.0;
/// Ground speed from which the ownship says airborne, kt.
pub const AIRBORNE_KT: f64 = 40.0;
/// The ownship's call sign.
const CALL_SIGN: [u8; 8] = *b"GLASS   ";

/// A running sender; dropping it stops the thread.
pub struct Sender {
    _worker: super::Worker,
}

/// What the AHRS messages say for `state`: nothing while it is failed or stale.
#[must_use]
pub fn ahrs_values(state: &State) -> AhrsValues {
    let fresh = state.estimate_age_ms.is_some_and(|a| a <= STALE_MS);
    if state.failed || state.mode == Mode::Failed || !fresh {
        return AhrsValues::default();
    }
    // An axis the filter does not know (its 1σ above KNOWN_SIGMA_DEG: before the first
    // fix every axis, with a source of pitch and roll alone the heading) goes out invalid.
    let known = |axis: usize, v: f32| {
        let s = state.sigma_deg[axis];
        (s.is_finite() && s <= KNOWN_SIGMA_DEG).then_some(f64::from(v))
    };
    AhrsValues {
        roll_deg: known(2, state.roll_deg),
        pitch_deg: known(1, state.pitch_deg),
        heading_true_deg: known(0, state.yaw_deg),
        slip_deg: state.slip.map(|s| f64::from(s).atan().to_degrees()),
        // With the heading: a turn rate is the heading's.
        turn_rate_dps: known(0, state.yaw_deg)
            .and(state.heading_rate_dps)
            .map(f64::from),
        load_g: state.load_g.map(f64::from),
    }
}

/// The state's fix, when it has a position and is fresh enough for an ownship.
#[must_use]
pub fn ownship_fix(state: &State) -> Option<&GpsFix> {
    glass_display::ui::nav::usable(state.fix.as_ref(), state.fix_age_secs(0.0))
}

/// The Ownship report for a fix: GPS telemetry only (address 0xF00000), no pressure
/// altitude, NIC and NACp from its horizontal 1σ (the 95 % error taken as twice it),
/// airborne from [`AIRBORNE_KT`], the track only from 5 kt (the display's threshold).
#[must_use]
pub fn ownship(f: &GpsFix) -> gdl90::Report {
    let kt = f.ground_speed_mps * KT_PER_MPS;
    let (nic, nacp) = gdl90::nic_nacp(f.h_acc_m.map(|h| 2.0 * h));
    gdl90::Report {
        address: gdl90::GPS_TELEMETRY_ADDRESS,
        lat_lon_deg: Some([f.lat_deg, f.lon_deg]),
        pressure_alt_ft: None,
        airborne: kt >= AIRBORNE_KT,
        nic,
        nacp,
        ground_speed_kt: Some(kt),
        vertical_fpm: (f.fix != FixKind::TwoD).then_some(f.vertical_speed_mps * FT_PER_M * 60.0),
        track_deg: (kt >= f64::from(glass_display::ui::nav::TRACK_MIN_KT)).then_some(f.track_deg),
        emitter: 1,
        call_sign: CALL_SIGN,
    }
}

/// The datagram of tick `k` (20 a second) for `state`: its frames, back to back.
#[must_use]
pub fn datagram(k: u64, state: &State, utc_seconds_of_day: Option<u32>) -> Vec<u8> {
    let a = ahrs_values(state);
    let fix = ownship_fix(state);
    let mut out = Vec::with_capacity(240);
    if k.is_multiple_of(20) {
        gdl90::frame_into(
            &mut out,
            &gdl90::heartbeat(fix.is_some(), utc_seconds_of_day),
        );
        // Geometric altitudes above mean sea level (the fixes' `alt_msl_m`).
        gdl90::frame_into(
            &mut out,
            &gdl90::foreflight_id("glass", "glass-ahrs GPS/inertial AHRS", true),
        );
    }
    if k.is_multiple_of(4) {
        gdl90::frame_into(&mut out, &gdl90::foreflight_ahrs(&a));
        if let Some(f) = fix {
            gdl90::frame_into(&mut out, &gdl90::report(10, &ownship(f)));
            // A 2-D fix's altitude is not one.
            if f.fix != FixKind::TwoD {
                gdl90::frame_into(
                    &mut out,
                    &gdl90::geo_altitude(f.alt_msl_m * FT_PER_M, f.v_acc_m.map(|v| 2.0 * v)),
                );
            }
        }
    }
    gdl90::frame_into(&mut out, &gdl90::stratux_ahrs(&a));
    out
}

impl Sender {
    /// Starts sending `source`'s states to `targets` and to the clients `discovery` finds,
    /// and `$RPYL` ([`crate::rpyl`]) at 10 Hz to `rpyl`.
    ///
    /// # Errors
    /// The OS's error when no UDP socket can be opened.
    pub fn start(
        targets: Vec<SocketAddr>,
        discovery: Option<Listener>,
        rpyl: Vec<SocketAddr>,
        source: StateSource,
    ) -> std::io::Result<Self> {
        let all_v6 = discovery.as_ref().is_none_or(|d| d.addr.is_ipv6())
            && targets.iter().chain(&rpyl).all(SocketAddr::is_ipv6);
        let socket = UdpSocket::bind(if all_v6 { "[::]:0" } else { "0.0.0.0:0" })?;
        let worker = super::Worker::spawn("gdl90", move |stop| {
            let start = Instant::now();
            let mut k = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let state = source();
                let utc = SystemTime::now()
                    .duration_since(UNIX_EPOCH)
                    .ok()
                    .map(|d| u32::try_from(d.as_secs() % 86_400).unwrap_or(0));
                let bytes = datagram(k, &state, utc);
                let found = discovery.as_ref().map(Listener::targets);
                let found = found.iter().flatten().filter(|t| !targets.contains(t));
                for t in targets.iter().chain(found) {
                    // A target that is not there (no app listening) is no fault.
                    let _ = socket.send_to(&bytes, t);
                }
                if k.is_multiple_of(2)
                    && let Some(line) = crate::rpyl::sentence(&ahrs_values(&state))
                {
                    for t in &rpyl {
                        let _ = socket.send_to(line.as_bytes(), t);
                    }
                }
                k += 1;
                let next = start + TICK * u32::try_from(k).unwrap_or(u32::MAX);
                std::thread::sleep(next.saturating_duration_since(Instant::now()));
            }
        })?;
        Ok(Self { _worker: worker })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glass_display::ui::Display;

    fn state(sigma_deg: [f32; 3]) -> State {
        let mut s = State::of_display(&Display::at(90.0, 2.0, -10.0), [0.0; 3]);
        s.estimate_age_ms = Some(20.0);
        s.sigma_deg = sigma_deg;
        s
    }

    #[test]
    fn an_axis_not_known_goes_out_invalid() {
        let a = ahrs_values(&state([0.3, 0.2, 0.2]));
        assert!(a.heading_true_deg.is_some() && a.pitch_deg.is_some() && a.roll_deg.is_some());
        // Pitch and roll known, the heading not (a level source with no heading).
        let a = ahrs_values(&state([25.0, 0.2, 0.2]));
        assert_eq!(a.heading_true_deg, None);
        assert!((a.roll_deg.unwrap() + 10.0).abs() < 1e-4 && a.pitch_deg.is_some());
        // Before the first fix the filter reports its 1σ as the angles' ranges.
        assert_eq!(
            ahrs_values(&state([180.0, 90.0, 180.0])),
            AhrsValues::default()
        );
        let mut old = state([0.3, 0.2, 0.2]);
        old.estimate_age_ms = Some(600.0);
        assert_eq!(ahrs_values(&old), AhrsValues::default(), "stale");
    }

    #[test]
    fn the_load_factor_is_the_accelerometers_and_goes_with_a_failed_state() {
        let mut s = state([0.3, 0.2, 0.2]);
        assert_eq!(ahrs_values(&s).load_g, None, "no accelerometer");
        s.load_g = Some(1.3);
        assert!((ahrs_values(&s).load_g.unwrap() - 1.3).abs() < 1e-6);
        s.failed = true;
        assert_eq!(ahrs_values(&s), AhrsValues::default());
    }
}
