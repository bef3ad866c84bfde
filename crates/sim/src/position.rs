//! Where the simulated aircraft is over the Earth, and what its GPS receiver says of it
//! (`/gps/fix`).
//!
//! The scenarios fly in a local north-east-down frame from [`Start`]; the true velocity
//! is the speed along the body's x axis turned into that frame by the true attitude (no
//! wind, no angle of attack), so the fixes agree with `/truth/attitude`. Positions go to
//! latitude and longitude on the WGS-84 ellipsoid's radii of curvature at the start (good
//! to centimetres over a 20-minute flight).
//!
//! The receiver: each position axis errs by a first-order Gauss–Markov process (the slow
//! error of a single-frequency fix: satellite orbits and clocks, the ionosphere) and each
//! velocity axis by white noise (Doppler), with the 1σ of [`FixModel::single_frequency`].
//! It drops out now and then: a good spell lasts on average `mean_good_secs`, an outage
//! `mean_dropout_secs`, and during one (or the scenario's GPS outage) the fixes say `none`.

use super::rng::Rng;
use glass_core::{FixKind, GpsFix};
use nalgebra::Vector3;

/// Where the flight starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// Latitude, ° north.
    pub lat_deg: f64,
    /// Longitude, ° east.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_m: f64,
}

impl Start {
    /// Palo Alto airport (KPAO), next to Stanford, where the paper's flights were made:
    /// 37.4611° N, 122.1150° W, 2 m.
    #[must_use]
    pub fn palo_alto() -> Self {
        Self {
            lat_deg: 37.4611,
            lon_deg: -122.1150,
            alt_m: 2.0,
        }
    }

    /// Why this cannot be a start, if it cannot.
    #[must_use]
    pub fn problem(&self) -> Option<String> {
        if !(self.lat_deg.is_finite() && self.lat_deg.abs() <= 85.0) {
            return Some(format!(
                "the start latitude must be within ±85°, not {}",
                self.lat_deg
            ));
        }
        if !(self.lon_deg.is_finite() && self.lon_deg.abs() <= 180.0) {
            return Some(format!(
                "the start longitude must be within ±180°, not {}",
                self.lon_deg
            ));
        }
        if !(self.alt_m.is_finite() && (-500.0..=9000.0).contains(&self.alt_m)) {
            return Some(format!(
                "the start altitude must be from -500 to 9000 m, not {}",
                self.alt_m
            ));
        }
        None
    }
}

/// The receiver's errors and rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixModel {
    /// Fixes a second (rounded to a whole number of gyro samples).
    pub rate_hz: f64,
    /// 1σ of each horizontal position axis, m.
    pub horizontal_sigma_m: f64,
    /// 1σ of the vertical position, m.
    pub vertical_sigma_m: f64,
    /// Correlation time of the position errors, s.
    pub correlation_secs: f64,
    /// 1σ of each horizontal velocity axis, m/s.
    pub horizontal_velocity_sigma_mps: f64,
    /// 1σ of the vertical velocity, m/s.
    pub vertical_velocity_sigma_mps: f64,
    /// Mean length of a spell with fixes, s.
    pub mean_good_secs: f64,
    /// Mean length of a dropout, s.
    pub mean_dropout_secs: f64,
    /// Satellites used (with a fix; three during a dropout).
    pub num_sv: u8,
}

impl FixModel {
    /// A single-frequency receiver of today, 5 Hz: 1.5 m horizontal and 2.5 m vertical 1σ
    /// correlated over a minute, 0.05 and 0.1 m/s of velocity noise, a dropout of about 3 s
    /// every 10 minutes, 12 satellites.
    #[must_use]
    pub fn single_frequency() -> Self {
        Self {
            rate_hz: 5.0,
            horizontal_sigma_m: 1.5,
            vertical_sigma_m: 2.5,
            correlation_secs: 60.0,
            horizontal_velocity_sigma_mps: 0.05,
            vertical_velocity_sigma_mps: 0.1,
            mean_good_secs: 600.0,
            mean_dropout_secs: 3.0,
            num_sv: 12,
        }
    }
}

/// WGS-84.
const A_M: f64 = 6_378_137.0;
const E2: f64 = 6.694_379_990_14e-3;

/// The true position and the receiver.
#[derive(Clone, Debug)]
pub struct Receiver {
    start: Start,
    model: FixModel,
    /// Metres per radian of latitude and of longitude at the start.
    m_per_rad: [f64; 2],
    /// True position, north-east-down from the start, m.
    ned_m: Vector3<f64>,
    /// Position error now, north-east-down, m.
    error_m: Vector3<f64>,
    dropped: bool,
    rng: Rng,
}

impl Receiver {
    /// A receiver at `start`.
    #[must_use]
    pub fn new(start: Start, model: FixModel, mut rng: Rng) -> Self {
        let phi = start.lat_deg.to_radians();
        let w = 1.0 - E2 * phi.sin() * phi.sin();
        let r_n = A_M / w.sqrt();
        let r_m = r_n * (1.0 - E2) / w;
        let s = [
            model.horizontal_sigma_m,
            model.horizontal_sigma_m,
            model.vertical_sigma_m,
        ];
        let error_m = Vector3::from_fn(|i, _| s[i] * rng.gaussian());
        Self {
            start,
            model,
            m_per_rad: [r_m + start.alt_m, (r_n + start.alt_m) * phi.cos()],
            ned_m: Vector3::zeros(),
            error_m,
            dropped: false,
            rng,
        }
    }

    /// Moves the true position by `velocity_ned` (m/s) over `dt_secs`.
    pub fn fly(&mut self, velocity_ned: &Vector3<f64>, dt_secs: f64) {
        self.ned_m += velocity_ned * dt_secs;
    }

    /// The true position: latitude °, longitude °, altitude above mean sea level m.
    #[must_use]
    pub fn true_position(&self) -> [f64; 3] {
        self.to_geodetic(&self.ned_m)
    }

    fn to_geodetic(&self, ned: &Vector3<f64>) -> [f64; 3] {
        let lat = self.start.lat_deg + (ned.x / self.m_per_rad[0]).to_degrees();
        let lon = self.start.lon_deg + (ned.y / self.m_per_rad[1]).to_degrees();
        let lon = (lon + 180.0).rem_euclid(360.0) - 180.0;
        [lat.clamp(-90.0, 90.0), lon, self.start.alt_m - ned.z]
    }

    /// The fix `dt_secs` after the previous one, for true velocity `velocity_ned`;
    /// `outage`: the scenario has the GPS off.
    pub fn fix(&mut self, velocity_ned: &Vector3<f64>, dt_secs: f64, outage: bool) -> GpsFix {
        let m = self.model;
        // The errors move on whether or not a fix comes out.
        let a = (-dt_secs / m.correlation_secs).exp();
        let drive = (1.0 - a * a).sqrt();
        let s = [
            m.horizontal_sigma_m,
            m.horizontal_sigma_m,
            m.vertical_sigma_m,
        ];
        for (i, sigma) in s.iter().enumerate() {
            self.error_m[i] = a * self.error_m[i] + sigma * drive * self.rng.gaussian();
        }
        let sv = [
            m.horizontal_velocity_sigma_mps,
            m.horizontal_velocity_sigma_mps,
            m.vertical_velocity_sigma_mps,
        ];
        let v = velocity_ned + Vector3::from_fn(|i, _| sv[i] * self.rng.gaussian());
        let flip = self.rng.uniform();
        self.dropped = if self.dropped {
            flip >= dt_secs / m.mean_dropout_secs
        } else {
            flip < dt_secs / m.mean_good_secs
        };
        if self.dropped || outage {
            return GpsFix::none(3);
        }
        let [lat_deg, lon_deg, alt_msl_m] = self.to_geodetic(&(self.ned_m + self.error_m));
        let track = v.y.atan2(v.x).to_degrees().rem_euclid(360.0);
        GpsFix {
            lat_deg,
            lon_deg,
            alt_msl_m,
            ground_speed_mps: v.x.hypot(v.y),
            track_deg: if track >= 360.0 { 0.0 } else { track },
            vertical_speed_mps: -v.z,
            fix: FixKind::ThreeD,
            num_sv: m.num_sv,
            h_acc_m: Some(m.horizontal_sigma_m),
            v_acc_m: Some(m.vertical_sigma_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_degree_of_latitude_is_its_length_on_the_ellipsoid() {
        let mut r = Receiver::new(
            Start {
                lat_deg: 45.0,
                lon_deg: 179.9999,
                alt_m: 0.0,
            },
            FixModel::single_frequency(),
            Rng::new(1),
        );
        // 1° of latitude at 45°: 111 132.95 m (meridian arc); of longitude: 78 846.8 m.
        r.fly(&Vector3::new(111_132.95, 78_846.8, -100.0), 0.01);
        let [lat, lon, alt] = r.true_position();
        assert!((lat - 45.01).abs() < 2e-7, "{lat}");
        // Across the antimeridian: 179.9999° + 0.01° wraps to −179.9901°.
        assert!((lon + 179.9901).abs() < 2e-7, "{lon}");
        assert!((alt - 1.0).abs() < 1e-9);
    }

    #[test]
    fn fixes_scatter_as_the_model_says_and_drop_out_now_and_then() {
        let m = FixModel::single_frequency();
        let mut r = Receiver::new(Start::palo_alto(), m, Rng::new(7));
        let v = Vector3::new(30.0, 40.0, -2.0);
        let (mut n, mut none, mut north2, mut speed2) = (0, 0, 0.0, 0.0);
        let per_m = r.m_per_rad[0].to_radians().recip();
        for _ in 0..200_000 {
            let f = r.fix(&v, 0.2, false);
            if f.fix == FixKind::None {
                none += 1;
                continue;
            }
            n += 1;
            let north = (f.lat_deg - Start::palo_alto().lat_deg) / per_m;
            north2 += north * north;
            speed2 += (f.ground_speed_mps - 50.0).powi(2);
            assert!((f.track_deg - 53.13).abs() < 1.0 && (f.vertical_speed_mps - 2.0).abs() < 1.0);
        }
        let sigma = (north2 / f64::from(n)).sqrt();
        assert!((sigma - 1.5).abs() < 0.15, "north 1σ {sigma} m");
        let speed_sigma = (speed2 / f64::from(n)).sqrt();
        assert!((speed_sigma - 0.05).abs() < 0.005, "speed 1σ {speed_sigma}");
        // About 3 s lost every 600 s: 0.5 % of fixes.
        let lost = f64::from(none) / 200_000.0;
        assert!((0.002..0.01).contains(&lost), "{lost}");
        assert!(
            r.fix(&v, 0.2, true).fix == FixKind::None,
            "the scenario's outage"
        );
    }
}
