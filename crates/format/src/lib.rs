//! MCAP recordings in the format of `shared/spec/conventions.md`: topics, JSON messages with
//! JSON-Schema schemas, a writer and a streaming reader.
//!
//! See `Writer` (native only: a browser reads recordings, it does not write them) and
//! [`Reader`] (which survives damaged files); [`Message`] is one decoded
//! body, [`Topic`] the known topics.

use glass_core::Mode;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[cfg(not(target_arch = "wasm32"))]
pub mod atomic;
pub mod convert;
mod messages;
mod read;
pub mod replay;
#[cfg(not(target_arch = "wasm32"))]
mod write;

pub use messages::{Decoded, Messages};
pub use read::{Channels, Reader, Record};
#[cfg(not(target_arch = "wasm32"))]
pub use write::{Writer, WriterOptions};

/// The message a panic carried (a `&str` or `String` payload), for a worker thread's
/// failure to be reported in words.
#[must_use]
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic with no message".to_owned())
}

/// Fault injection for the tests that a worker's failure is reported: true when the
/// environment variable `GLASS_AHRS_FAIL_POINT` names `point` (read once per call; call
/// it when a worker starts, not per sample). Nothing sets it outside those tests.
#[must_use]
pub fn fail_point(point: &str) -> bool {
    std::env::var("GLASS_AHRS_FAIL_POINT").is_ok_and(|v| v.split(',').any(|p| p == point))
}

/// `x` rounded to `decimals` decimal places, so that JSON bodies stay short (recordings
/// compress several times better than with all 17 digits of an `f64`).
#[must_use]
pub fn round_dp(x: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    // `+ 0.0`: a tiny negative rounds to 0, not to a −0 that a file would show as "-0.0".
    let r = (x * scale).round() / scale + 0.0;
    if r.is_finite() { r } else { x }
}

/// Topic of the Foxglove pose written beside `/ahrs/attitude` (for Foxglove's 3-D panel).
pub const POSE_TOPIC: &str = "/ahrs/pose";
/// Its schema name, exactly Foxglove's.
pub const POSE_SCHEMA_NAME: &str = "foxglove.PoseInFrame";
/// Its JSON Schema.
pub const POSE_SCHEMA: &str = include_str!("schemas/PoseInFrame.json");

/// Topic of the Foxglove location written beside each `/gps/fix` with a position (for
/// Foxglove's map panel).
pub const LOCATION_TOPIC: &str = "/gps/location";
/// Its schema: name (exactly Foxglove's) and JSON Schema.
pub const LOCATION_SCHEMA: (&str, &str) = (
    "foxglove.LocationFix",
    include_str!("schemas/LocationFix.json"),
);

/// The `/gps/location` body for a fix at `t_ns` (`None` without a position): Foxglove's
/// `LocationFix`, frame id `gps`, the altitude above mean sea level, the covariance
/// diagonal from the fix's 1σ when it has both (type 2, "diagonal known"), else unknown.
#[must_use]
pub fn location_json(t_ns: u64, fix: &glass_core::GpsFix) -> Option<Vec<u8>> {
    if !fix.fix.has_position() {
        return None;
    }
    let (cov, kind) = match (fix.h_acc_m, fix.v_acc_m) {
        (Some(h), Some(v)) => {
            let (h2, v2) = (round_dp(h * h, 6), round_dp(v * v, 6));
            ([h2, 0.0, 0.0, 0.0, h2, 0.0, 0.0, 0.0, v2], 2)
        }
        _ => ([0.0; 9], 0),
    };
    let body = serde_json::json!({
        "timestamp": { "sec": t_ns / 1_000_000_000, "nsec": t_ns % 1_000_000_000 },
        "frame_id": "gps",
        "latitude": round_dp(fix.lat_deg, 7),
        "longitude": round_dp(fix.lon_deg, 7),
        "altitude": round_dp(fix.alt_msl_m, 3),
        "position_covariance": cov,
        "position_covariance_type": kind,
    });
    Some(body.to_string().into_bytes())
}

/// `/sensor/event` of a live recording: a port connected, was lost, or a warning about the
/// data.
pub const EVENT_TOPIC: &str = "/sensor/event";
/// Its schema: name and JSON Schema.
pub const EVENT_SCHEMA: (&str, &str) = (
    "glass_ahrs.SensorEvent",
    include_str!("schemas/SensorEvent.json"),
);
/// `/box/event` of a live recording: what a control of the box did (a level measurement
/// ended).
pub const BOX_EVENT_TOPIC: &str = "/box/event";
/// Its schema: name and JSON Schema.
pub const BOX_EVENT_SCHEMA: (&str, &str) =
    ("glass_ahrs.BoxEvent", include_str!("schemas/BoxEvent.json"));
/// The schema of a live recording's `/raw/<port>` topics: name and JSON Schema.
pub const RAW_SCHEMA: (&str, &str) = (
    "glass_ahrs.RawSerial",
    include_str!("schemas/RawSerial.json"),
);

/// The `/ahrs/pose` body for attitude `nav_from_body` (NED, forward-right-down) at
/// `t_ns`: Foxglove's frames are z-up, so it is given in east-north-up with forward-left-up
/// body axes, frame id `enu`.
#[must_use]
pub fn pose_json(t_ns: u64, nav_from_body: &nalgebra::UnitQuaternion<f64>) -> Vec<u8> {
    use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
    let enu_from_ned = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let frd_from_flu = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let c = enu_from_ned * nav_from_body.to_rotation_matrix().matrix() * frd_from_flu;
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(c));
    let q = q.quaternion();
    let mut out = Vec::with_capacity(160);
    out.extend_from_slice(b"{\"timestamp\":{\"sec\":");
    push_digits(&mut out, t_ns / 1_000_000_000, 1);
    out.extend_from_slice(b",\"nsec\":");
    push_digits(&mut out, t_ns % 1_000_000_000, 1);
    out.extend_from_slice(
        b"},\"frame_id\":\"enu\",\"pose\":{\"position\":{\"x\":0,\"y\":0,\"z\":0},\"orientation\":{\"x\":",
    );
    push_fixed(&mut out, q.i, 7);
    out.extend_from_slice(b",\"y\":");
    push_fixed(&mut out, q.j, 7);
    out.extend_from_slice(b",\"z\":");
    push_fixed(&mut out, q.k, 7);
    out.extend_from_slice(b",\"w\":");
    push_fixed(&mut out, q.w, 7);
    out.extend_from_slice(b"}}}");
    out
}

/// The topics of the format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Topic {
    /// `/imu/gyro`
    Gyro,
    /// `/imu/accel`
    Accel,
    /// `/gps/attitude`
    GpsAttitude,
    /// `/ahrs/attitude`
    Attitude,
    /// `/truth/attitude`
    Truth,
    /// `/gps/baseline`: a partial GPS attitude (extension, docs/recordings.md).
    GpsBaseline,
    /// `/gnss/phase`: raw single-difference carrier phases (extension, docs/gnss.md).
    GnssPhase,
    /// `/imu/temperature`: the gyro's temperature (extension, docs/recordings.md).
    Temperature,
    /// `/gps/fix`: the receiver's position and velocity.
    GpsFix,
}

impl Topic {
    /// Every topic, in a fixed order.
    pub const ALL: [Topic; 9] = [
        Topic::Gyro,
        Topic::Accel,
        Topic::GpsAttitude,
        Topic::Attitude,
        Topic::Truth,
        Topic::GpsBaseline,
        Topic::GnssPhase,
        Topic::Temperature,
        Topic::GpsFix,
    ];

    /// MCAP topic name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Topic::Gyro => "/imu/gyro",
            Topic::Accel => "/imu/accel",
            Topic::GpsAttitude => "/gps/attitude",
            Topic::Attitude => "/ahrs/attitude",
            Topic::Truth => "/truth/attitude",
            Topic::GpsBaseline => "/gps/baseline",
            Topic::GnssPhase => "/gnss/phase",
            Topic::Temperature => "/imu/temperature",
            Topic::GpsFix => "/gps/fix",
        }
    }

    /// Schema name.
    #[must_use]
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Gyro => "glass_ahrs.Gyro",
            Topic::Accel => "glass_ahrs.Accel",
            Topic::GpsAttitude => "glass_ahrs.GpsAttitude",
            Topic::Attitude => "glass_ahrs.Attitude",
            Topic::Truth => "glass_ahrs.Truth",
            Topic::GpsBaseline => "glass_ahrs.GpsBaseline",
            Topic::GnssPhase => "glass_ahrs.GnssPhase",
            Topic::Temperature => "glass_ahrs.Temperature",
            Topic::GpsFix => "glass_ahrs.GpsFix",
        }
    }

    /// The JSON Schema of the topic's messages.
    #[must_use]
    pub fn schema(self) -> &'static str {
        match self {
            Topic::Gyro => include_str!("schemas/Gyro.json"),
            Topic::Accel => include_str!("schemas/Accel.json"),
            Topic::GpsAttitude => include_str!("schemas/GpsAttitude.json"),
            Topic::Attitude => include_str!("schemas/Attitude.json"),
            Topic::Truth => include_str!("schemas/Truth.json"),
            Topic::GpsBaseline => include_str!("schemas/GpsBaseline.json"),
            Topic::GnssPhase => include_str!("schemas/GnssPhase.json"),
            Topic::Temperature => include_str!("schemas/Temperature.json"),
            Topic::GpsFix => include_str!("schemas/GpsFix.json"),
        }
    }

    /// The topic with this MCAP name, if it is one of ours.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// `/imu/gyro` body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GyroMsg {
    /// Roll-axis rate, °/s.
    pub p_dps: f64,
    /// Pitch-axis rate, °/s.
    pub q_dps: f64,
    /// Yaw-axis rate, °/s.
    pub r_dps: f64,
}

/// `/imu/temperature` body: the gyro's own temperature sensor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TemperatureMsg {
    /// °C.
    pub temp_c: f64,
}

/// `/imu/accel` body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccelMsg {
    /// Body x specific force, m/s².
    pub x_mps2: f64,
    /// Body y specific force, m/s².
    pub y_mps2: f64,
    /// Body z specific force, m/s².
    pub z_mps2: f64,
}

/// `/gps/attitude` body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpsAttitudeMsg {
    /// Heading, °.
    pub yaw_deg: f64,
    /// Pitch, °.
    pub pitch_deg: f64,
    /// Roll, °.
    pub roll_deg: f64,
    /// Receiver validity flag.
    pub valid: bool,
    /// Optional 1σ `[yaw, pitch, roll]`, °.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_deg: Option<[f64; 3]>,
    /// Optional part of `sigma_deg` that consecutive fixes share (slowly changing error),
    /// `[yaw, pitch, roll]`, ° (extension, docs/recordings.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slow_sigma_deg: Option<[f64; 3]>,
}

/// A `/gps/fix` body (its JSON is [`glass_core::GpsFix`]'s) rounded to 1e-7° (1 cm) of
/// position and 1 mm or 1 mm/s elsewhere: finer than any receiver.
#[must_use]
pub fn rounded_fix(f: &glass_core::GpsFix) -> glass_core::GpsFix {
    // Rounding may carry 359.99996 to 360: keep the track inside [0, 360).
    let track = round_dp(f.track_deg, 4);
    glass_core::GpsFix {
        lat_deg: round_dp(f.lat_deg, 7),
        lon_deg: round_dp(f.lon_deg, 7),
        alt_msl_m: round_dp(f.alt_msl_m, 3),
        ground_speed_mps: round_dp(f.ground_speed_mps, 3),
        track_deg: if track >= 360.0 { 0.0 } else { track },
        vertical_speed_mps: round_dp(f.vertical_speed_mps, 3),
        h_acc_m: f.h_acc_m.map(|a| round_dp(a, 3)),
        v_acc_m: f.v_acc_m.map(|a| round_dp(a, 3)),
        ..*f
    }
}

/// `/gps/baseline` body: one antenna baseline's direction, or its heading alone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpsBaselineMsg {
    /// True heading of the baseline, °.
    pub heading_deg: f64,
    /// Elevation above the horizontal, ° (heading-only sources have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elevation_deg: Option<f64>,
    /// Baseline length, m, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_m: Option<f64>,
    /// 1σ `[heading, elevation]`, °.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_deg: Option<[f64; 2]>,
    /// The baseline's direction in body axes.
    pub body: [f64; 3],
    /// Source validity flag.
    pub valid: bool,
}

/// Most satellites one `/gnss/phase` message may hold.
pub const MAX_PHASE_SATELLITES: usize = 64;

/// `/gnss/phase` body: one epoch of single-difference carrier phases from a common-clock
/// multi-antenna receiver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GnssPhaseMsg {
    /// The two baselines from the master antenna, body axes (x forward, y right, z down), m.
    pub baselines_m: [[f64; 3]; 2],
    /// The satellites tracked on every antenna.
    pub satellites: Vec<SatellitePhase>,
}

/// One satellite of a `/gnss/phase` message.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SatellitePhase {
    /// PRN.
    pub id: u8,
    /// Azimuth from true north, clockwise, °.
    pub azimuth_deg: f64,
    /// Elevation above the local horizontal, °.
    pub elevation_deg: f64,
    /// Single difference (antenna minus master) per baseline, L1 cycles, with an arbitrary
    /// integer per satellite pass.
    pub phase_cycles: [f64; 2],
}

/// What is wrong with a message body.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// Not JSON of the topic's schema.
    #[error("{0}")]
    Json(serde_json::Error),
    /// JSON of the schema, but a value out of range (non-finite, an angle out of bounds).
    #[error("{0}")]
    Invalid(String),
}

/// `/ahrs/attitude` body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttitudeMsg {
    /// Heading, [0, 360) °.
    pub yaw_deg: f64,
    /// Pitch, [−90, 90] °.
    pub pitch_deg: f64,
    /// Roll, (−180, 180] °.
    pub roll_deg: f64,
    /// Estimated roll-axis gyro bias, °/s.
    pub bias_p_dps: f64,
    /// Estimated pitch-axis gyro bias, °/s.
    pub bias_q_dps: f64,
    /// Estimated yaw-axis gyro bias, °/s.
    pub bias_r_dps: f64,
    /// Filter mode.
    pub mode: Mode,
    /// The filter's 1σ `[yaw, pitch, roll]`, °.
    pub sigma_deg: [f64; 3],
    /// With `--adaptive-noise`: the factor on the gyro's white-noise variance the filter
    /// runs with now (1: the profile's); absent without.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_scale: Option<f64>,
    /// With `--scale-states`: each gyro axis' estimated scale-factor error `[p, q, r]`, a
    /// fraction; absent without.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_scale_error: Option<[f64; 3]>,
    /// With `--misalignment-states`: the estimated cross-axis couplings `[xy, xz, yx, yz,
    /// zx, zy]`, fractions; absent without.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_cross_axis: Option<[f64; 6]>,
}

impl AttitudeMsg {
    /// The body for a filter estimate, rounded to 1e-5° and 1e-7 °/s: far below the
    /// filter's own 1σ.
    #[must_use]
    pub fn from_estimate(est: &glass_core::Estimate) -> Self {
        let d = est.attitude.to_degrees_normalized();
        Self {
            yaw_deg: round_dp(d[0], 5) % 360.0,
            pitch_deg: round_dp(d[1], 5),
            roll_deg: round_dp(d[2], 5),
            bias_p_dps: round_dp(est.bias_rad_per_sec[0].to_degrees(), 7),
            bias_q_dps: round_dp(est.bias_rad_per_sec[1].to_degrees(), 7),
            bias_r_dps: round_dp(est.bias_rad_per_sec[2].to_degrees(), 7),
            mode: est.mode,
            sigma_deg: est.sigma_rad.map(|s| round_dp(s.to_degrees(), 5)),
            noise_scale: est.noise_scale.map(|k| round_dp(k, 5)),
            gyro_scale_error: est.gyro_scale_error.map(|e| e.map(|x| round_dp(x, 7))),
            gyro_cross_axis: est.gyro_cross_axis.map(|e| e.map(|x| round_dp(x, 7))),
        }
    }

    /// JSON body, numbers in fixed point (angles to 1e-5°, biases to 1e-7 °/s: what
    /// `fuse` rounds them to anyway). Written by hand: one is made per gyro sample.
    #[must_use]
    pub fn to_json(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(200);
        out.extend_from_slice(b"{\"yaw_deg\":");
        push_fixed(&mut out, self.yaw_deg, 5);
        out.extend_from_slice(b",\"pitch_deg\":");
        push_fixed(&mut out, self.pitch_deg, 5);
        out.extend_from_slice(b",\"roll_deg\":");
        push_fixed(&mut out, self.roll_deg, 5);
        out.extend_from_slice(b",\"bias_p_dps\":");
        push_fixed(&mut out, self.bias_p_dps, 7);
        out.extend_from_slice(b",\"bias_q_dps\":");
        push_fixed(&mut out, self.bias_q_dps, 7);
        out.extend_from_slice(b",\"bias_r_dps\":");
        push_fixed(&mut out, self.bias_r_dps, 7);
        out.extend_from_slice(b",\"mode\":\"");
        out.extend_from_slice(self.mode.as_str().as_bytes());
        out.extend_from_slice(b"\",\"sigma_deg\":[");
        for (i, s) in self.sigma_deg.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            push_fixed(&mut out, *s, 5);
        }
        out.push(b']');
        if let Some(k) = self.noise_scale {
            out.extend_from_slice(b",\"noise_scale\":");
            push_fixed(&mut out, k, 5);
        }
        push_array(
            &mut out,
            b",\"gyro_scale_error\":[",
            self.gyro_scale_error.as_ref(),
            7,
        );
        push_array(
            &mut out,
            b",\"gyro_cross_axis\":[",
            self.gyro_cross_axis.as_ref(),
            7,
        );
        out.push(b'}');
        out
    }
}

/// Appends `key` (`,"name":[`), the numbers and `]`, if there are numbers.
fn push_array<const N: usize>(
    out: &mut Vec<u8>,
    key: &[u8],
    values: Option<&[f64; N]>,
    decimals: u32,
) {
    let Some(values) = values else {
        return;
    };
    out.extend_from_slice(key);
    for (i, x) in values.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        push_fixed(out, *x, decimals);
    }
    out.push(b']');
}

/// Appends `x` rounded to `decimals` places as a JSON number in fixed point. A non-finite
/// `x` (which the filter never produces) is written as 0 so the body stays valid JSON.
fn push_fixed(out: &mut Vec<u8>, x: f64, decimals: u32) {
    let scale = 10u64.pow(decimals);
    let scaled = (x * scale as f64).round();
    let v = if scaled.is_finite() && scaled.abs() < 9.0e18 {
        scaled as i64
    } else {
        0
    };
    if v < 0 {
        out.push(b'-');
    }
    let a = v.unsigned_abs();
    push_digits(out, a / scale, 1);
    out.push(b'.');
    push_digits(out, a % scale, decimals as usize);
}

/// Decimal digits of `n`, zero-padded to at least `width`.
fn push_digits(out: &mut Vec<u8>, mut n: u64, width: usize) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 && buf.len() - i >= width {
            break;
        }
    }
    out.extend_from_slice(&buf[i..]);
}

/// `/truth/attitude` body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthMsg {
    /// True heading, °.
    pub yaw_deg: f64,
    /// True pitch, °.
    pub pitch_deg: f64,
    /// True roll, °.
    pub roll_deg: f64,
    /// True roll-axis gyro bias, °/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_p_dps: Option<f64>,
    /// True pitch-axis gyro bias, °/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_q_dps: Option<f64>,
    /// True yaw-axis gyro bias, °/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_r_dps: Option<f64>,
}

/// One decoded message of a known topic.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    /// `/imu/gyro`
    Gyro(GyroMsg),
    /// `/imu/accel`
    Accel(AccelMsg),
    /// `/gps/attitude`
    GpsAttitude(GpsAttitudeMsg),
    /// `/ahrs/attitude`
    Attitude(AttitudeMsg),
    /// `/truth/attitude`
    Truth(TruthMsg),
    /// `/gps/baseline`
    GpsBaseline(GpsBaselineMsg),
    /// `/gnss/phase`
    GnssPhase(GnssPhaseMsg),
    /// `/imu/temperature`
    Temperature(TemperatureMsg),
    /// `/gps/fix`
    GpsFix(glass_core::GpsFix),
}

impl Message {
    /// The topic this message belongs on.
    #[must_use]
    pub fn topic(&self) -> Topic {
        match self {
            Message::Gyro(_) => Topic::Gyro,
            Message::Accel(_) => Topic::Accel,
            Message::GpsAttitude(_) => Topic::GpsAttitude,
            Message::Attitude(_) => Topic::Attitude,
            Message::Truth(_) => Topic::Truth,
            Message::GpsBaseline(_) => Topic::GpsBaseline,
            Message::GnssPhase(_) => Topic::GnssPhase,
            Message::Temperature(_) => Topic::Temperature,
            Message::GpsFix(_) => Topic::GpsFix,
        }
    }

    /// JSON body.
    ///
    /// # Errors
    /// Only if `serde_json` fails, which it does not for these plain structs.
    pub fn to_json(&self) -> serde_json::Result<Vec<u8>> {
        match self {
            Message::Gyro(m) => serde_json::to_vec(m),
            Message::Accel(m) => serde_json::to_vec(m),
            Message::GpsAttitude(m) => serde_json::to_vec(m),
            Message::Attitude(m) => Ok(m.to_json()),
            Message::Truth(m) => serde_json::to_vec(m),
            Message::GpsBaseline(m) => serde_json::to_vec(m),
            Message::GnssPhase(m) => serde_json::to_vec(m),
            Message::Temperature(m) => serde_json::to_vec(m),
            Message::GpsFix(m) => serde_json::to_vec(m),
        }
    }

    /// Decodes a body of `topic`, checking that every number is finite.
    ///
    /// # Errors
    /// [`BodyError`] saying what is wrong with the body.
    pub fn decode(topic: Topic, data: &[u8]) -> Result<Self, BodyError> {
        fn parse<'a, T: Deserialize<'a>>(data: &'a [u8]) -> Result<T, BodyError> {
            serde_json::from_slice(data).map_err(BodyError::Json)
        }
        let msg = match topic {
            Topic::Gyro => Message::Gyro(parse(data)?),
            Topic::Accel => Message::Accel(parse(data)?),
            Topic::GpsAttitude => Message::GpsAttitude(parse(data)?),
            Topic::Attitude => Message::Attitude(parse(data)?),
            Topic::Truth => Message::Truth(parse(data)?),
            Topic::GpsBaseline => Message::GpsBaseline(parse(data)?),
            Topic::GnssPhase => Message::GnssPhase(parse(data)?),
            Topic::Temperature => Message::Temperature(parse(data)?),
            Topic::GpsFix => Message::GpsFix(parse(data)?),
        };
        msg.check().map_err(BodyError::Invalid)?;
        Ok(msg)
    }

    /// The ranges the schemas state, and finiteness (JSON has no NaN, but `1e999` parses
    /// as infinity in some writers).
    fn check(&self) -> Result<(), String> {
        match self {
            Message::Gyro(m) => {
                finite("p_dps", m.p_dps)?;
                finite("q_dps", m.q_dps)?;
                finite("r_dps", m.r_dps)
            }
            Message::Temperature(m) => {
                finite("temp_c", m.temp_c)?;
                if (-100.0..=200.0).contains(&m.temp_c) {
                    Ok(())
                } else {
                    Err(format!("`temp_c` {} is outside -100 to 200 °C", m.temp_c))
                }
            }
            Message::Accel(m) => {
                finite("x_mps2", m.x_mps2)?;
                finite("y_mps2", m.y_mps2)?;
                finite("z_mps2", m.z_mps2)
            }
            Message::GpsAttitude(m) => {
                finite("yaw_deg", m.yaw_deg)?;
                finite("pitch_deg", m.pitch_deg)?;
                finite("roll_deg", m.roll_deg)?;
                match m.sigma_deg {
                    Some(s) if !s.iter().all(|x| x.is_finite() && *x > 0.0) => {
                        Err("`sigma_deg` must hold three positive numbers".to_string())
                    }
                    _ => match m.slow_sigma_deg {
                        Some(s) if !s.iter().all(|x| x.is_finite() && *x >= 0.0) => {
                            Err("`slow_sigma_deg` must hold three non-negative numbers".to_string())
                        }
                        _ => Ok(()),
                    },
                }
            }
            Message::Attitude(m) => {
                for (name, v) in [
                    ("bias_p_dps", m.bias_p_dps),
                    ("bias_q_dps", m.bias_q_dps),
                    ("bias_r_dps", m.bias_r_dps),
                ] {
                    finite(name, v)?;
                }
                if !(0.0..360.0).contains(&m.yaw_deg) {
                    return Err(format!("`yaw_deg` {} is outside [0, 360)", m.yaw_deg));
                }
                if !(-90.0..=90.0).contains(&m.pitch_deg) {
                    return Err(format!("`pitch_deg` {} is outside [-90, 90]", m.pitch_deg));
                }
                if !(m.roll_deg > -180.0 && m.roll_deg <= 180.0) {
                    return Err(format!("`roll_deg` {} is outside (-180, 180]", m.roll_deg));
                }
                if !m.sigma_deg.iter().all(|x| x.is_finite() && *x >= 0.0) {
                    return Err("`sigma_deg` must hold three non-negative numbers".to_string());
                }
                Ok(())
            }
            Message::GnssPhase(m) => check_phase(m),
            Message::GpsFix(m) => m.problem().map_or(Ok(()), Err),
            Message::GpsBaseline(m) => {
                finite("heading_deg", m.heading_deg)?;
                for v in [m.elevation_deg, m.length_m].into_iter().flatten() {
                    finite("elevation_deg/length_m", v)?;
                }
                for v in m.body {
                    finite("body", v)?;
                }
                match m.sigma_deg {
                    Some(s) if !s.iter().all(|x| x.is_finite() && *x > 0.0) => {
                        Err("`sigma_deg` must hold two positive numbers".to_string())
                    }
                    _ => Ok(()),
                }
            }
            Message::Truth(m) => {
                finite("yaw_deg", m.yaw_deg)?;
                finite("pitch_deg", m.pitch_deg)?;
                finite("roll_deg", m.roll_deg)?;
                for v in [m.bias_p_dps, m.bias_q_dps, m.bias_r_dps]
                    .into_iter()
                    .flatten()
                {
                    finite("bias_*_dps", v)?;
                }
                Ok(())
            }
        }
    }
}

/// `v` must be a finite number (JSON has no NaN, but `1e999` parses as infinity in some
/// writers).
fn finite(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("`{name}` is not a finite number"))
    }
}

/// The ranges of a `/gnss/phase` body.
fn check_phase(m: &GnssPhaseMsg) -> Result<(), String> {
    for v in m.baselines_m.iter().flatten() {
        finite("baselines_m", *v)?;
    }
    if m.baselines_m.iter().any(|b| b.iter().all(|x| *x == 0.0)) {
        return Err("`baselines_m` holds a zero-length baseline".to_string());
    }
    if m.satellites.len() > MAX_PHASE_SATELLITES {
        return Err(format!(
            "{} satellites; at most {MAX_PHASE_SATELLITES} are read",
            m.satellites.len()
        ));
    }
    for (k, sat) in m.satellites.iter().enumerate() {
        finite("azimuth_deg", sat.azimuth_deg)?;
        finite("elevation_deg", sat.elevation_deg)?;
        for v in sat.phase_cycles {
            finite("phase_cycles", v)?;
        }
        if !(-90.0..=90.0).contains(&sat.elevation_deg) {
            return Err(format!(
                "satellite {}: `elevation_deg` {} is outside [-90, 90]",
                sat.id, sat.elevation_deg
            ));
        }
        if m.satellites[..k].iter().any(|o| o.id == sat.id) {
            return Err(format!("satellite {} is listed twice", sat.id));
        }
    }
    Ok(())
}

/// An error reading or writing a recording, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be opened or created.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path}: not an MCAP recording (it does not start with the MCAP magic bytes)")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The MCAP layer failed.
    #[error("{path}: not a readable MCAP recording: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the mcap crate said.
        source: mcap::McapError,
    },
    /// A message body could not be encoded.
    #[error("{path}: could not encode a {topic} message: {reason}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// Topic name.
        topic: &'static str,
        /// Why.
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use glass_core::Euler;
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};

    fn pose_quaternion(yaw: f64, pitch: f64, roll: f64) -> UnitQuaternion<f64> {
        let q = Euler::from_degrees(yaw, pitch, roll).to_quaternion();
        let v: serde_json::Value = serde_json::from_slice(&pose_json(1_500_000_000, &q)).unwrap();
        assert_eq!(v["timestamp"]["sec"], 1);
        assert_eq!(v["timestamp"]["nsec"], 500_000_000);
        assert_eq!(v["frame_id"], "enu");
        let o = &v["pose"]["orientation"];
        let f = |k: &str| o[k].as_f64().unwrap();
        UnitQuaternion::from_quaternion(Quaternion::new(f("w"), f("x"), f("y"), f("z")))
    }

    #[test]
    fn phase_messages_round_trip_and_bad_ones_are_named() {
        let good = br#"{"baselines_m":[[0.5,0,0],[0,0.36,0]],"satellites":[{"id":3,"azimuth_deg":45.5,"elevation_deg":30.25,"phase_cycles":[1.25,-3.5]}]}"#;
        let Message::GnssPhase(m) = Message::decode(Topic::GnssPhase, good).unwrap() else {
            panic!("not a phase message");
        };
        assert!(
            m.satellites[0].phase_cycles.map(f64::to_bits) == [1.25f64, -3.5].map(f64::to_bits)
        );
        let again = Message::GnssPhase(m.clone()).to_json().unwrap();
        assert_eq!(
            Message::decode(Topic::GnssPhase, &again).unwrap(),
            Message::GnssPhase(m)
        );
        let sat = |id: u8, el: f64| {
            format!(r#"{{"id":{id},"azimuth_deg":10,"elevation_deg":{el},"phase_cycles":[0,0]}}"#)
        };
        let msg = |sats: &[String], b2: &str| {
            format!(
                r#"{{"baselines_m":[[0.5,0,0],{b2}],"satellites":[{}]}}"#,
                sats.join(",")
            )
        };
        for (text, says) in [
            (msg(&[sat(1, 95.0)], "[0,0.36,0]"), "outside [-90, 90]"),
            (
                msg(&[sat(1, 20.0), sat(1, 30.0)], "[0,0.36,0]"),
                "listed twice",
            ),
            (msg(&[sat(1, 20.0)], "[0,0,0]"), "zero-length"),
            (msg(&[sat(1, 20.0)], "[0,0.36]"), "expected"),
        ] {
            let err = Message::decode(Topic::GnssPhase, text.as_bytes())
                .unwrap_err()
                .to_string();
            assert!(err.contains(says), "{text}: {err}");
        }
    }

    #[test]
    fn fixed_point_json_numbers() {
        let f = |x: f64, d: u32| {
            let mut v = Vec::new();
            push_fixed(&mut v, x, d);
            String::from_utf8(v).unwrap()
        };
        assert_eq!(f(0.0, 5), "0.00000");
        assert_eq!(f(-0.000_004, 5), "0.00000");
        assert_eq!(f(-0.000_006, 5), "-0.00001");
        assert_eq!(f(359.999_994, 5), "359.99999");
        assert_eq!(f(-12.5, 1), "-12.5");
        assert_eq!(f(1_234.000_000_1, 7), "1234.0000001");
        assert_eq!(f(f64::NAN, 3), "0.000");
        let m = AttitudeMsg {
            yaw_deg: 10.25,
            pitch_deg: -3.0,
            roll_deg: 180.0,
            bias_p_dps: -0.001_234_5,
            bias_q_dps: 0.0,
            bias_r_dps: 0.5,
            mode: Mode::Coasting,
            sigma_deg: [0.1, 0.2, 0.3],
            noise_scale: None,
            gyro_scale_error: None,
            gyro_cross_axis: None,
        };
        let back: AttitudeMsg = serde_json::from_slice(&m.to_json()).unwrap();
        assert_eq!(back, m);
        let adapted = AttitudeMsg {
            noise_scale: Some(42.044_82),
            ..m
        };
        let text = adapted.to_json();
        assert!(text.ends_with(b",\"noise_scale\":42.04482}"));
        let back: AttitudeMsg = serde_json::from_slice(&text).unwrap();
        assert_eq!(back, adapted);
        let mapped = AttitudeMsg {
            gyro_scale_error: Some([0.01, -0.002_5, 0.0]),
            gyro_cross_axis: Some([0.001, 0.0, 0.0, -0.004, 0.0, 0.000_000_1]),
            ..m
        };
        let text = mapped.to_json();
        assert!(text.ends_with(
            b",\"gyro_scale_error\":[0.0100000,-0.0025000,0.0000000],\"gyro_cross_axis\":[0.0010000,0.0000000,0.0000000,-0.0040000,0.0000000,0.0000001]}"
        ));
        let back: AttitudeMsg = serde_json::from_slice(&text).unwrap();
        assert_eq!(back, mapped);
    }

    #[test]
    fn foxglove_pose_is_east_north_up_forward_left_up() {
        // Heading north, level: the nose points along +y (north) of ENU, the left wing west.
        let q = pose_quaternion(0.0, 0.0, 0.0);
        assert!((q * Vector3::x() - Vector3::y()).norm() < 1e-6);
        assert!((q * Vector3::y() + Vector3::x()).norm() < 1e-6);
        // Heading east, nose 10° up: the nose points east and up.
        let nose = pose_quaternion(90.0, 10.0, 0.0) * Vector3::x();
        assert!(nose.x > 0.98 && nose.z > 0.17 && nose.y.abs() < 1e-6);
        // Right wing down (positive roll): the left wing (+y in FLU) rises.
        let left_wing = pose_quaternion(0.0, 0.0, 30.0) * Vector3::y();
        assert!(left_wing.z > 0.49);
    }
}
