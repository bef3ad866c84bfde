//! Gyro profiles: the sensors the filter knows by name, and the noise model it is designed
//! from for each (`--profile`, and the profile a recording names on its `/imu/gyro`
//! channel).
//!
//! The noise models are the bundled gains files `assets/gains/<profile>.toml`, made by
//! `glass-ahrs tune` from the Allan analysis of a 10-hour simulated bench recording of the
//! profile (docs/tuning.md), as the paper designs its gain from the Allan chart. The
//! simulator's own sensor parameters for each profile live with the simulator.

use crate::NoiseModel;
use crate::gains::Gains;

/// Gyro error profiles: the paper's section II, and a MEMS gyro of today.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GyroProfile {
    /// Systron Donner Horizon (vibrating quartz): white noise plus a bias random walk.
    /// Allan deviation minimum at 300 s, slope +½ beyond (the paper's Fig. 1).
    Horizon,
    /// Andrew Autogyro (fiber optic): white noise plus a random-constant bias (Fig. 4).
    Fog,
    /// A MEMS gyro of today, after the Bosch BMI088's datasheet: white noise 0.014 °/s/√Hz,
    /// bias stability 2 °/h, turn-on offset ±1 °/s (docs/tuning.md).
    Mems,
}

impl GyroProfile {
    /// Every profile.
    pub const ALL: [GyroProfile; 3] = [GyroProfile::Horizon, GyroProfile::Fog, GyroProfile::Mems];

    /// The name used on the command line and in recordings.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            GyroProfile::Horizon => "horizon",
            GyroProfile::Fog => "fog",
            GyroProfile::Mems => "mems",
        }
    }

    /// Looks a profile up by [`GyroProfile::name`].
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The bundled gains file of this profile: its text and its path in the repository.
    #[must_use]
    pub fn bundled_gains(self) -> (&'static str, &'static str) {
        match self {
            GyroProfile::Horizon => (
                include_str!("../../../assets/gains/horizon.toml"),
                "assets/gains/horizon.toml",
            ),
            GyroProfile::Fog => (
                include_str!("../../../assets/gains/fog.toml"),
                "assets/gains/fog.toml",
            ),
            GyroProfile::Mems => (
                include_str!("../../../assets/gains/mems.toml"),
                "assets/gains/mems.toml",
            ),
        }
    }

    /// The filter's default noise model for this gyro: the bundled gains file's.
    ///
    /// # Panics
    /// If a bundled gains file does not parse: a build that ships one is broken, and a
    /// test (`bundled_gains_parse`) fails before it can ship. There is no silent fallback
    /// to other numbers.
    #[must_use]
    pub fn noise_model(self) -> NoiseModel {
        let (text, name) = self.bundled_gains();
        match Gains::parse(text, name) {
            Ok(g) => g.noise.to_model(),
            Err(e) => panic!("the bundled gains file is broken: {e}"),
        }
    }

    /// The filter's default [`crate::Config::motion_noise`] for this gyro: the MEMS gyro's
    /// sensitivity tolerance and cross-axis sensitivity, ±1 % each (BMI088,
    /// BST-BMI088-DS001), as 1 % of the rotation; none for the paper's gyros (their scale
    /// factors are calibrated, and the paper's results are kept).
    #[must_use]
    pub fn motion_noise(self) -> f64 {
        match self {
            GyroProfile::Horizon | GyroProfile::Fog => 0.0,
            GyroProfile::Mems => 0.01,
        }
    }

    /// Whether the filter estimates the GPS's delay by default
    /// ([`crate::Config::estimate_delay`]): with a MEMS gyro, whose box a builder puts
    /// together with a receiver of unknown latency; not with the paper's gyros (the paper's
    /// results are kept).
    #[must_use]
    pub fn estimates_delay(self) -> bool {
        matches!(self, GyroProfile::Mems)
    }

    /// Whether the filter adapts the gyro's noise by default
    /// ([`crate::Config::adaptive_noise`]): with a MEMS gyro, whose part's noise the
    /// profile's datasheet numbers only bound (and whose output filter, vibration and
    /// rate-map errors they leave out); not with the paper's gyros (the paper's results
    /// are kept).
    #[must_use]
    pub fn adapts_noise(self) -> bool {
        matches!(self, GyroProfile::Mems)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_gains_parse() {
        for p in GyroProfile::ALL {
            let (text, name) = p.bundled_gains();
            Gains::parse(text, name).unwrap();
            assert_eq!(GyroProfile::from_name(p.name()), Some(p));
        }
        assert_eq!(GyroProfile::from_name("tactical"), None);
    }
}
