//! The filter's inputs and outputs: GPS fixes, what became of them, its counters, its
//! estimate and its operating mode.

use crate::attitude::Euler;

/// Operating mode, as written to `/ahrs/attitude`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Started, biases not yet converged (or no GPS fix yet).
    Aligning,
    /// GPS attitude is being fused.
    Aided,
    /// No usable GPS attitude: propagating on gyros alone, 1σ growing.
    Coasting,
    /// Attitude not to be trusted: gyro data stale or non-finite, or coasted too long.
    Failed,
}

impl Mode {
    /// The name used in recordings.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Aligning => "aligning",
            Mode::Aided => "aided",
            Mode::Coasting => "coasting",
            Mode::Failed => "failed",
        }
    }
}

/// Which estimator equations run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    /// Equations 1–9 of the paper, Euler-angle state.
    Paper,
    /// Quaternion attitude, body-frame error state.
    Quaternion,
}

/// A GPS attitude fix as the filter takes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsAttitude {
    /// Attitude from the antenna array.
    pub attitude: Euler,
    /// Receiver's own verdict; `false` epochs are never fused.
    pub valid: bool,
    /// 1σ `[yaw, pitch, roll]`, rad, when the receiver gives it; else the noise model's.
    pub sigma_rad: Option<[f64; 3]>,
    /// The part of that 1σ that consecutive fixes share (a slowly changing error such as an
    /// uncalibrated antenna pattern or line bias), rad: averaging fixes does not remove it,
    /// so the estimate's reported 1σ includes it. `None`: the fixes' errors are independent.
    pub slow_sigma_rad: Option<[f64; 3]>,
}

/// What kind of position a GPS fix is (`/gps/fix`'s `fix`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum FixKind {
    /// No position: the other fields say nothing.
    #[serde(rename = "none")]
    None,
    /// Horizontal only: the altitude is held or assumed.
    #[serde(rename = "2d")]
    TwoD,
    /// A full position.
    #[serde(rename = "3d")]
    ThreeD,
    /// A carrier-phase (RTK) position.
    #[serde(rename = "rtk")]
    Rtk,
}

impl FixKind {
    /// A position at all (2-D, 3-D or RTK).
    #[must_use]
    pub fn has_position(self) -> bool {
        self != Self::None
    }
}

/// Standard gravity, m/s² (the load factor's unit).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// What the display and GDL90 read from one accelerometer sample (specific force, body
/// axes x forward, y right, z down): the slip ball and the load factor. Not a filter input.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AccelReading {
    /// Slip/skid: the lateral specific force over g, positive when the ball goes right.
    pub slip: f32,
    /// Load factor, g: the specific force along −z over g (1.0 in level flight, 2.0 in a
    /// level 60° turn, 0 in free fall).
    pub load_g: f32,
}

impl AccelReading {
    /// The reading of a sample of specific force `[x, y, z]`, m/s²; `None` when not finite.
    #[must_use]
    pub fn of_specific_force(f_mps2: [f64; 3]) -> Option<Self> {
        f_mps2.iter().all(|v| v.is_finite()).then(|| Self {
            slip: (-f_mps2[1] / STANDARD_GRAVITY_MPS2) as f32,
            load_g: (-f_mps2[2] / STANDARD_GRAVITY_MPS2) as f32,
        })
    }

    /// The latest reading `(time ns, reading)` as it stands at `now_ns`: `None` once it is
    /// more than `stale_secs` old (the display shows dashes, not an old value).
    #[must_use]
    pub fn at(latest: Option<(u64, Self)>, now_ns: u64, stale_secs: f64) -> Option<Self> {
        latest
            .filter(|(t, _)| now_ns.saturating_sub(*t) as f64 * 1e-9 <= stale_secs)
            .map(|(_, a)| a)
    }
}

/// The GPS receiver's position and velocity (`/gps/fix`, shared/spec/conventions.md; its
/// JSON is the topic's body): what the display's ground-speed and GPS-altitude tapes, track
/// and flight-path marker show, and what GDL90's ownship reports. Not a filter input.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GpsFix {
    /// Latitude, ° north (WGS-84).
    pub lat_deg: f64,
    /// Longitude, ° east (WGS-84).
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_msl_m: f64,
    /// Speed over the ground, m/s.
    pub ground_speed_mps: f64,
    /// Track over the ground, ° true, in [0, 360).
    pub track_deg: f64,
    /// Vertical speed, m/s, positive up.
    pub vertical_speed_mps: f64,
    /// The kind of fix; with [`FixKind::None`] the numbers mean nothing.
    pub fix: FixKind,
    /// Satellites used.
    pub num_sv: u8,
    /// Horizontal position 1σ, m, when the receiver gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h_acc_m: Option<f64>,
    /// Vertical position 1σ, m, when the receiver gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_acc_m: Option<f64>,
}

impl GpsFix {
    /// No fix, with `num_sv` satellites: every number zero.
    #[must_use]
    pub fn none(num_sv: u8) -> Self {
        Self {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_msl_m: 0.0,
            ground_speed_mps: 0.0,
            track_deg: 0.0,
            vertical_speed_mps: 0.0,
            fix: FixKind::None,
            num_sv,
            h_acc_m: None,
            v_acc_m: None,
        }
    }

    /// Why these numbers cannot be a fix (out of range or not finite), if they cannot.
    #[must_use]
    pub fn problem(&self) -> Option<String> {
        let finite = [
            self.lat_deg,
            self.lon_deg,
            self.alt_msl_m,
            self.ground_speed_mps,
            self.track_deg,
            self.vertical_speed_mps,
        ]
        .iter()
        .chain(self.h_acc_m.iter())
        .chain(self.v_acc_m.iter())
        .all(|x| x.is_finite());
        if !finite {
            return Some("a value is not finite".to_owned());
        }
        if self.lat_deg.abs() > 90.0 {
            return Some(format!("latitude {}° is beyond ±90°", self.lat_deg));
        }
        if self.lon_deg.abs() > 180.0 {
            return Some(format!("longitude {}° is beyond ±180°", self.lon_deg));
        }
        if self.ground_speed_mps < 0.0 {
            return Some(format!(
                "ground speed {} m/s is negative",
                self.ground_speed_mps
            ));
        }
        if !(0.0..360.0).contains(&self.track_deg) {
            return Some(format!("track {}° is outside 0 to 360°", self.track_deg));
        }
        if self
            .h_acc_m
            .iter()
            .chain(self.v_acc_m.iter())
            .any(|a| *a < 0.0)
        {
            return Some("an accuracy is negative".to_owned());
        }
        None
    }
}

/// A GPS measurement of part of the attitude: the direction of one antenna baseline (a
/// moving-base pair's RELPOSNED), or its heading alone (`$GPHDT`). It aids only the axes it
/// observes; see [`crate::Ahrs::correct_baseline`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaselineFix {
    /// The baseline's direction in body axes (any length): `[1, 0, 0]` for antennas along
    /// the fuselage, `[0, 1, 0]` for wingtip to wingtip.
    pub body: [f64; 3],
    /// True heading of the baseline, rad.
    pub heading_rad: f64,
    /// Elevation of the baseline above the horizontal, rad (positive: its far end up);
    /// `None` for a heading-only source.
    pub elevation_rad: Option<f64>,
    /// 1σ of heading and elevation, rad, when the receiver gives them; else the noise
    /// model's yaw and pitch 1σ.
    pub sigma_rad: Option<[f64; 2]>,
    /// Receiver's verdict; `false` is never fused.
    pub valid: bool,
}

/// How an accepted fix was used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Correction {
    /// First fix: the attitude was set from it.
    Initialized,
    /// Fused with the time-varying Kalman gain.
    Kalman {
        /// Normalised innovation squared (chi-square, 3 dof).
        nis: f64,
    },
    /// Fused with the constant gain.
    Constant {
        /// Normalised innovation squared.
        nis: f64,
    },
    /// A baseline or heading fused with the Kalman gain for the axes it observes.
    Partial {
        /// Normalised innovation squared (1 or 2 dof).
        nis: f64,
    },
    /// The attitude was reset to the fix (after a failure or persistent rejection).
    Reset,
}

/// Why a fix was not fused. Each is counted in [`Counters`].
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// The receiver flagged the epoch `valid: false`.
    #[error("the receiver flagged this GPS attitude invalid")]
    Invalid,
    /// An angle or sigma was NaN or infinite.
    #[error("the GPS attitude has a non-finite value")]
    NonFinite,
    /// The fix is too far from the latest gyro time.
    #[error("the GPS attitude is {age_secs:.3} s away from the gyro time")]
    Stale {
        /// Fix time minus gyro time, s.
        age_secs: f64,
    },
    /// No gyro sample yet: nothing to correct.
    #[error("no gyro sample has arrived yet")]
    NoGyro,
    /// The fix came sooner after the previous one than the filter fuses
    /// (`Config::min_fix_interval_secs`).
    #[error("the GPS attitude came {since_secs:.3} s after the previous one; not fused")]
    TooFrequent {
        /// Time since the previous full fix, s.
        since_secs: f64,
    },
    /// A baseline or heading alone cannot start (or restart after a failure) the filter: it
    /// leaves pitch or roll unknown. A full attitude must come first.
    #[error(
        "a heading or baseline alone cannot align the filter; it needs a full GPS attitude first"
    )]
    NeedsFullAttitude,
    /// The baseline points within 5° of the vertical: its heading means nothing.
    #[error("the antenna baseline is near vertical; its heading is undefined")]
    Geometry,
    /// The innovation covariance cannot be inverted (or is not finite): the fix cannot be
    /// weighed against the prediction, so it is not used (a test ratio of 0 would pass it).
    #[error("the GPS attitude cannot be weighed: its innovation covariance is singular")]
    Singular,
    /// Partial fixes need the quaternion filter (`--paper` takes full attitudes only).
    #[error("the paper's filter takes full GPS attitudes only")]
    Unsupported,
    /// The innovation failed the chi-square gate.
    #[error("innovation rejected by the chi-square gate (NIS {nis:.1})")]
    Gated {
        /// Normalised innovation squared.
        nis: f64,
    },
}

/// Event counters; never reset while the filter lives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Counters {
    /// Gyro samples used.
    pub gyro_samples: u64,
    /// Gyro samples with a NaN or infinite rate (dropped).
    pub gyro_non_finite: u64,
    /// Gyro samples not after the previous one in time (dropped).
    pub gyro_out_of_order: u64,
    /// Gaps between gyro samples longer than the stale limit.
    pub gyro_gaps: u64,
    /// Gyro samples at the gyro's range limit (`Config::gyro_range_rad_per_sec`): each
    /// leaves the attitude unknown (`failed`) until a full GPS attitude sets it again.
    pub gyro_saturated: u64,
    /// GPS fixes fused.
    pub gps_accepted: u64,
    /// GPS fixes rejected by the gate.
    pub gps_gated: u64,
    /// GPS fixes fused only after the covariance was widened on their evidence (also in
    /// `gps_accepted`; `Config::widen_on_evidence`).
    pub gps_widened: u64,
    /// GPS fixes flagged invalid.
    pub gps_invalid: u64,
    /// GPS fixes with non-finite values.
    pub gps_non_finite: u64,
    /// GPS fixes too old or too new for the gyro time.
    pub gps_stale: u64,
    /// Full GPS attitudes that came sooner than `Config::min_fix_interval_secs` after the
    /// previous one (not fused).
    pub gps_too_frequent: u64,
    /// Attitude resets to GPS.
    pub resets: u64,
    /// Baseline or heading fixes fused (also counted in `gps_accepted`).
    pub gps_partial: u64,
    /// Fixes that could not be used: a baseline or heading before a full attitude, near
    /// vertical, or with the paper's filter; any fix whose innovation covariance is
    /// singular.
    pub gps_unusable: u64,
}

/// The filter's output at the latest gyro time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Time of the latest gyro sample, ns (`None` before the first).
    pub time_ns: Option<u64>,
    /// Attitude, normalised (yaw [0, 2π), pitch [−π/2, π/2], roll (−π, π]).
    pub attitude: Euler,
    /// Estimated gyro biases `[p, q, r]` (measured minus true rate), rad/s: the bias
    /// states plus, with `Config::temperature`, the fit's part at the latest temperature.
    pub bias_rad_per_sec: [f64; 3],
    /// Mode.
    pub mode: Mode,
    /// The filter's own 1σ `[yaw, pitch, roll]`, rad, clamped to [0, π] (π/2 for pitch).
    pub sigma_rad: [f64; 3],
    /// Seconds since the axis aided longest ago was last aided by GPS (0 while every axis
    /// is aided).
    pub coast_secs: f64,
    /// Which axes `[yaw, pitch, roll]` GPS aids now (an accepted fix observing the axis
    /// within the aiding timeout): all three with a full attitude source, yaw alone with a
    /// heading source. An axis not aided coasts on the gyros, its 1σ growing.
    pub aided: [bool; 3],
    /// With `Config::adaptive_noise`, the factor the gyro's white noise's variance is
    /// scaled by now (1: as the profile says; the random walk and the motion noise take
    /// the NIS's part of it, and the measured noise's only when above the profile's);
    /// `None` without.
    pub noise_scale: Option<f64>,
    /// With `Config::rate_map_states`, the estimated scale-factor error of each gyro axis
    /// `[p, q, r]`, a fraction (measured rate = (1 + it) × true rate); `None` without.
    pub gyro_scale_error: Option<[f64; 3]>,
    /// With misalignment states, the estimated cross-axis couplings `[xy, xz, yx, yz, zx,
    /// zy]`: axis x reads `xy` of the y rate, and so on; `None` without.
    pub gyro_cross_axis: Option<[f64; 6]>,
    /// The heading's rate of change at the latest sample, rad/s (positive right): the
    /// bias-corrected body rate through the Euler-rate map. `None` before the first fix and
    /// within 0.06° of ±90° pitch, where the heading is not defined.
    pub heading_rate_rad_per_sec: Option<f64>,
}
