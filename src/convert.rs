//! Conversions between the simulator's and the carrier-phase solver's types and recording
//! messages: the crates below know nothing of each other, and this is where they meet.
//! Core types ↔ messages are [`glass_format::convert`].

use glass_core::GpsAttitude;
use glass_format::{
    AccelMsg, GnssPhaseMsg, GpsAttitudeMsg, GyroMsg, Message, SatellitePhase, TemperatureMsg,
    TruthMsg, round_dp,
};
use glass_gnss::{Array, Sight};
use glass_sim::{GpsEpoch, PhaseEpoch, SimEvent};

/// A satellite as a `/gnss/phase` entry: angles to 1e-6° (0.01 µm of a 0.5 m baseline),
/// phases to 1e-5 cycle (2 µm).
#[must_use]
pub fn satellite_phase(s: &Sight) -> SatellitePhase {
    let (az, el) = s.azimuth_elevation_deg();
    SatellitePhase {
        id: s.id,
        azimuth_deg: round_dp(az, 6) % 360.0,
        elevation_deg: round_dp(el, 6),
        phase_cycles: s.phase_cycles.map(|p| round_dp(p, 5)),
    }
}

/// The solver's view of a `/gnss/phase` message: the array and the satellites.
#[must_use]
pub fn phase_epoch(m: &GnssPhaseMsg) -> (Array, Vec<Sight>) {
    let sights = m
        .satellites
        .iter()
        .map(|s| {
            Sight::from_azimuth_elevation(s.id, s.azimuth_deg, s.elevation_deg, s.phase_cycles)
        })
        .collect();
    (Array::from_baselines_m(&m.baselines_m), sights)
}

/// The `/gnss/phase` message of a simulated epoch.
#[must_use]
pub fn phase_message(p: &PhaseEpoch) -> GnssPhaseMsg {
    GnssPhaseMsg {
        baselines_m: p.baselines_m.map(Into::into),
        satellites: p.sights.iter().map(satellite_phase).collect(),
    }
}

/// The filter's input for a simulated GPS epoch (unrounded, as `eval` fuses in memory).
#[must_use]
pub fn sim_gps_fix(e: &GpsEpoch) -> GpsAttitude {
    GpsAttitude {
        attitude: e.attitude,
        valid: e.valid,
        sigma_rad: e.sigma_rad,
        slow_sigma_rad: e.slow_sigma_rad,
    }
}

/// The recording messages of one simulator event, in order: a GPS epoch of the
/// carrier-phase model gives its `/gnss/phase` first, then its `/gps/attitude`. Values are
/// rounded to what the sensors resolve, which keeps recordings small.
#[must_use]
pub fn sim_messages(ev: &SimEvent) -> [Option<Message>; 2] {
    match ev {
        SimEvent::Gyro(r) => [
            Some(Message::Gyro(GyroMsg {
                p_dps: round_dp(r.x.to_degrees(), 4),
                q_dps: round_dp(r.y.to_degrees(), 4),
                r_dps: round_dp(r.z.to_degrees(), 4),
            })),
            None,
        ],
        SimEvent::Accel(f) => [
            Some(Message::Accel(AccelMsg {
                x_mps2: round_dp(f.x, 3),
                y_mps2: round_dp(f.y, 3),
                z_mps2: round_dp(f.z, 3),
            })),
            None,
        ],
        SimEvent::Temperature(c) => [
            Some(Message::Temperature(TemperatureMsg {
                temp_c: round_dp(*c, 3),
            })),
            None,
        ],
        // Its Foxglove `/gps/location` is the writer's ([`glass_format::Writer::write_fix`]).
        SimEvent::Fix(f) => [Some(Message::GpsFix(glass_format::rounded_fix(f))), None],
        SimEvent::Gps(e) => {
            let d = e.attitude.to_degrees_normalized();
            let attitude = Message::GpsAttitude(GpsAttitudeMsg {
                yaw_deg: round_dp(d[0], 3),
                pitch_deg: round_dp(d[1], 3),
                roll_deg: round_dp(d[2], 3),
                valid: e.valid,
                sigma_deg: e.sigma_rad.map(|s| s.map(|x| round_dp(x.to_degrees(), 4))),
                slow_sigma_deg: e
                    .slow_sigma_rad
                    .map(|s| s.map(|x| round_dp(x.to_degrees(), 4))),
            });
            [
                e.phases
                    .as_ref()
                    .map(|p| Message::GnssPhase(phase_message(p))),
                Some(attitude),
            ]
        }
        SimEvent::Truth {
            attitude,
            bias_rad_per_sec: b,
        } => {
            let d = attitude.to_degrees_normalized();
            [
                Some(Message::Truth(TruthMsg {
                    yaw_deg: round_dp(d[0], 5),
                    pitch_deg: round_dp(d[1], 5),
                    roll_deg: round_dp(d[2], 5),
                    bias_p_dps: Some(round_dp(b.x.to_degrees(), 7)),
                    bias_q_dps: Some(round_dp(b.y.to_degrees(), 7)),
                    bias_r_dps: Some(round_dp(b.z.to_degrees(), 7)),
                })),
                None,
            ]
        }
    }
}
