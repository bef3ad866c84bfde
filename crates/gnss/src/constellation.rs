//! A GPS-like constellation: the Walker 24/6/1 pattern at GPS altitude and inclination,
//! circular Keplerian orbits, seen from an observer on the WGS-84 ellipsoid.

use nalgebra::{Matrix3, Vector3};
use std::f64::consts::TAU;

/// Earth's gravitational parameter, m³/s².
const MU: f64 = 3.986_004_418e14;
/// Earth's rotation rate, rad/s.
const OMEGA_E: f64 = 7.292_115_9e-5;
/// GPS orbit radius (semi-major axis), m.
const ORBIT_RADIUS_M: f64 = 26_559_700.0;
/// GPS inclination, rad.
const INCLINATION: f64 = 55.0 * std::f64::consts::PI / 180.0;

/// Where the receiver is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observer {
    /// Geodetic latitude, rad.
    pub lat_rad: f64,
    /// Longitude, rad.
    pub lon_rad: f64,
    /// Height above the ellipsoid, m.
    pub height_m: f64,
}

impl Observer {
    /// Stanford, California (the paper's flight tests were flown nearby).
    #[must_use]
    pub fn stanford() -> Self {
        Self {
            lat_rad: 37.4275f64.to_radians(),
            lon_rad: (-122.1697f64).to_radians(),
            height_m: 30.0,
        }
    }

    fn ecef(&self) -> Vector3<f64> {
        let a = 6_378_137.0;
        let f = 1.0 / 298.257_223_563;
        let e2 = f * (2.0 - f);
        let (sl, cl) = self.lat_rad.sin_cos();
        let n = a / (1.0 - e2 * sl * sl).sqrt();
        let (so, co) = self.lon_rad.sin_cos();
        Vector3::new(
            (n + self.height_m) * cl * co,
            (n + self.height_m) * cl * so,
            (n * (1.0 - e2) + self.height_m) * sl,
        )
    }

    /// Rows: north, east, down in ECEF.
    fn ned_from_ecef(&self) -> Matrix3<f64> {
        let (sl, cl) = self.lat_rad.sin_cos();
        let (so, co) = self.lon_rad.sin_cos();
        Matrix3::new(
            -sl * co,
            -sl * so,
            cl, //
            -so,
            co,
            0.0, //
            -cl * co,
            -cl * so,
            -sl,
        )
    }
}

/// The constellation.
#[derive(Clone, Debug, PartialEq)]
pub struct Constellation {
    /// `(RAAN, mean anomaly at t = 0)` of each satellite, rad.
    sats: Vec<(f64, f64)>,
}

impl Default for Constellation {
    fn default() -> Self {
        Self::walker_24_6_1()
    }
}

impl Constellation {
    /// Walker 24/6/1: six planes 60° apart, four satellites 90° apart in each, adjacent
    /// planes phased 15°.
    #[must_use]
    pub fn walker_24_6_1() -> Self {
        let mut sats = Vec::with_capacity(24);
        for p in 0..6 {
            for s in 0..4 {
                let raan = f64::from(p) * TAU / 6.0;
                let m0 = f64::from(s) * TAU / 4.0 + f64::from(p) * TAU / 24.0;
                sats.push((raan, m0));
            }
        }
        Self { sats }
    }

    /// Unit lines of sight (NED) of the satellites above `mask_rad` of elevation at
    /// `t_secs`, with their 1-based ids.
    #[must_use]
    pub fn visible(
        &self,
        observer: &Observer,
        t_secs: f64,
        mask_rad: f64,
    ) -> Vec<(u8, Vector3<f64>)> {
        let n = (MU / ORBIT_RADIUS_M.powi(3)).sqrt();
        let rx = observer.ecef();
        let ned = observer.ned_from_ecef();
        let earth = -OMEGA_E * t_secs;
        let (se, ce) = earth.sin_cos();
        let (si, ci) = INCLINATION.sin_cos();
        let mut out = Vec::new();
        for (k, (raan, m0)) in self.sats.iter().enumerate() {
            let u = m0 + n * t_secs;
            let (su, cu) = u.sin_cos();
            let (so, co) = raan.sin_cos();
            // Orbital plane → ECI: Rz(Ω) Rx(i) (r cos u, r sin u, 0).
            let x = ORBIT_RADIUS_M * (co * cu - so * ci * su);
            let y = ORBIT_RADIUS_M * (so * cu + co * ci * su);
            let z = ORBIT_RADIUS_M * (si * su);
            // ECI → ECEF: the Earth has turned by ω t.
            let sat = Vector3::new(ce * x - se * y, se * x + ce * y, z);
            let los = ned * (sat - rx).normalize();
            let el = (-los.z).asin();
            if el >= mask_rad {
                out.push((u8::try_from(k + 1).unwrap_or(u8::MAX), los));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_walker_constellation_shows_six_to_twelve_satellites() {
        let c = Constellation::walker_24_6_1();
        let o = Observer::stanford();
        let mut counts = Vec::new();
        for k in 0..288 {
            let v = c.visible(&o, f64::from(k) * 300.0, 10f64.to_radians());
            for (_, los) in &v {
                assert!((los.norm() - 1.0).abs() < 1e-12);
            }
            counts.push(v.len());
        }
        let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
        assert!(*lo >= 4 && *hi <= 12, "{lo}..{hi}");
        let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
        assert!((6.0..10.0).contains(&mean), "{mean}");
    }
}
