//! Truth trajectories: a simple pilot flies a list of manoeuvres; the attitude is integrated
//! as a quaternion from piecewise-constant body rates, so it is exact at any attitude.
//!
//! See [`Scenario::segments`] for the flights and [`Pilot::step`] for the dynamics.

use super::rng::Rng;
use glass_core::attitude::{Euler, body_from_euler_rates, quat_exp, wrap_pi};
use nalgebra::{UnitQuaternion, Vector3};

const G: f64 = 9.806_65;

/// Named simulated situations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Scenario {
    /// On the bench, not moving (for Allan-variance analysis).
    Static,
    /// Ground operations: taxiing with turns, through north.
    Taxi,
    /// A Queen Air-like flight of about 20 minutes: start-up, taxi, take-off, climb,
    /// standard-rate and 30°-bank coordinated turns, descent, landing.
    Flight,
    /// The flight with the GPS off for 5 minutes once the biases have converged.
    Outage,
    /// Loop, aileron roll and a vertical up-line through ±90° pitch.
    Aerobatic,
    /// Steep turns after 200 s of straight flight: 360° at 45° of bank each way, then at
    /// 60°, with straight legs between (for the filter's 1σ in steep banks).
    SteepTurns,
    /// On a rate table, for `characterize rate-table`: about each gyro axis in turn, steps
    /// of ±10, ±30, ±100 and ±300 °/s, 20 s each, with 10 s at rest before each.
    RateTable,
    /// On the bench turned through six positions, each body axis up and then down, 120 s
    /// at rest in each (for `characterize tumble`: the g-sensitivity).
    Tumble,
}

impl Scenario {
    /// The name used on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Static => "static",
            Scenario::Taxi => "taxi",
            Scenario::Flight => "flight",
            Scenario::Outage => "outage",
            Scenario::Aerobatic => "aerobatic",
            Scenario::SteepTurns => "steep-turns",
            Scenario::RateTable => "rate-table",
            Scenario::Tumble => "tumble",
        }
    }

    /// Initial heading, degrees: a few degrees west of north so turns cross 359 → 000.
    #[must_use]
    pub fn initial_heading_deg(self) -> f64 {
        match self {
            Scenario::Static | Scenario::RateTable | Scenario::Tumble => 90.0,
            _ => 340.0,
        }
    }

    /// The GPS outage `(start, end)` in seconds, if the scenario has one.
    #[must_use]
    pub fn gps_outage_secs(self) -> Option<(f64, f64)> {
        match self {
            Scenario::Outage => Some((420.0, 720.0)),
            _ => None,
        }
    }

    /// Airborne turbulence, body-rate 1σ in °/s.
    #[must_use]
    pub fn turbulence_dps(self) -> f64 {
        match self {
            Scenario::Flight | Scenario::Outage => 0.5,
            _ => 0.0,
        }
    }

    /// The manoeuvres, in order. `duration_secs` sets the bench time of `static` (default
    /// 1800 s) and stretches `flight` and `outage` with racetrack patterns (straight legs
    /// and standard-rate turns) flown after the level-off; other scenarios have a fixed length.
    ///
    /// # Errors
    /// A sentence when the duration does not fit the scenario.
    pub fn segments(self, duration_secs: Option<f64>) -> Result<Vec<Segment>, String> {
        let mut s = self.base_segments(duration_secs.unwrap_or(1800.0));
        let base: f64 = s.iter().map(|x| x.secs).sum();
        let Some(want) = duration_secs else {
            return Ok(s);
        };
        if !(want.is_finite() && want > 0.0) {
            return Err(format!(
                "--duration must be a positive number of seconds, not {want}"
            ));
        }
        match self {
            Scenario::Static => Ok(s),
            Scenario::Flight | Scenario::Outage if want >= base => {
                // Insert racetracks after the level-off (segment 11).
                let mut extra = want - base;
                let mut pattern = Vec::new();
                let mut k = 0;
                while extra > 1e-9 {
                    let secs = extra.min(60.0);
                    let bank = if k % 2 == 0 { 0.0 } else { 23.0 };
                    pattern.push(Segment {
                        secs,
                        manoeuvre: Manoeuvre::Fly {
                            bank_deg: bank,
                            pitch_deg: 0.0,
                            speed_mps: 80.0,
                        },
                    });
                    extra -= secs;
                    k += 1;
                }
                s.splice(12..12, pattern);
                Ok(s)
            }
            Scenario::Flight | Scenario::Outage => Err(format!(
                "the {} scenario lasts at least {base:.0} s; --duration {want} is shorter",
                self.name()
            )),
            Scenario::Taxi
            | Scenario::Aerobatic
            | Scenario::SteepTurns
            | Scenario::RateTable
            | Scenario::Tumble => Err(format!(
                "the {} scenario has a fixed length ({base:.0} s): --duration applies to static, flight and outage",
                self.name()
            )),
        }
    }

    fn base_segments(self, static_secs: f64) -> Vec<Segment> {
        use Manoeuvre::{Body, Fly, Ground};
        let ground = |secs, yaw_rate_dps, speed_mps| Segment {
            secs,
            manoeuvre: Ground {
                yaw_rate_dps,
                speed_mps,
            },
        };
        let fly = |secs, bank_deg, pitch_deg, speed_mps| Segment {
            secs,
            manoeuvre: Fly {
                bank_deg,
                pitch_deg,
                speed_mps,
            },
        };
        let body = |secs, p, q, r| Segment {
            secs,
            manoeuvre: Body {
                rate_dps: [p, q, r],
            },
        };
        let taxi = vec![
            ground(90.0, 0.0, 0.0),
            ground(8.0, 5.0, 6.0),
            ground(60.0, 0.0, 6.0),
            ground(9.0, -10.0, 6.0),
            ground(40.0, 0.0, 6.0),
            ground(18.0, 10.0, 6.0),
            ground(20.0, 0.0, 6.0),
        ];
        match self {
            Scenario::Static => vec![ground(static_secs, 0.0, 0.0)],
            Scenario::Taxi => taxi,
            Scenario::Flight | Scenario::Outage => {
                let mut s = taxi;
                s.extend([
                    ground(20.0, 0.0, 45.0), // take-off roll
                    fly(60.0, 0.0, 8.0, 55.0),
                    fly(30.0, 20.0, 6.0, 55.0), // climbing turn
                    fly(60.0, 0.0, 6.0, 60.0),
                    fly(40.0, 0.0, 0.0, 80.0),   // level-off
                    fly(120.0, 23.0, 0.0, 80.0), // standard-rate turn, 360°
                    fly(60.0, 0.0, 0.0, 80.0),
                    fly(45.0, 30.0, 0.0, 80.0),
                    fly(30.0, 0.0, 0.0, 80.0),
                    fly(45.0, -30.0, 0.0, 80.0),
                    fly(150.0, 0.0, 0.0, 80.0),
                    fly(120.0, 0.0, -4.0, 70.0), // descent
                    fly(45.0, -20.0, -3.0, 65.0),
                    fly(90.0, 0.0, -3.0, 55.0),
                    fly(10.0, 0.0, 2.0, 40.0), // flare
                    ground(20.0, 0.0, 10.0),
                    ground(30.0, 0.0, 0.0),
                ]);
                s
            }
            Scenario::RateTable => rate_table_segments(),
            Scenario::Tumble => tumble_segments(),
            Scenario::SteepTurns => {
                // At 70 m/s a coordinated turn is g·tan φ / V: 8.0 °/s at 45°, 13.9 °/s at 60°.
                let full_turn =
                    |bank: f64| 360.0 / (G * bank.to_radians().tan() / 70.0).to_degrees();
                vec![
                    fly(200.0, 0.0, 0.0, 70.0),
                    fly(full_turn(45.0), 45.0, 0.0, 70.0),
                    fly(30.0, 0.0, 0.0, 70.0),
                    fly(full_turn(45.0), -45.0, 0.0, 70.0),
                    fly(30.0, 0.0, 0.0, 70.0),
                    fly(full_turn(60.0), 60.0, 0.0, 70.0),
                    fly(30.0, 0.0, 0.0, 70.0),
                    fly(full_turn(60.0), -60.0, 0.0, 70.0),
                    fly(60.0, 0.0, 0.0, 70.0),
                ]
            }
            Scenario::Aerobatic => vec![
                fly(60.0, 0.0, 0.0, 70.0),
                fly(60.0, 30.0, 0.0, 70.0),
                fly(20.0, 0.0, 0.0, 70.0),
                body(18.0, 0.0, 20.0, 0.0), // loop: 360° of pitch
                fly(20.0, 0.0, 0.0, 70.0),
                body(4.0, 90.0, 0.0, 0.0), // aileron roll
                fly(20.0, 0.0, 0.0, 70.0),
                body(3.0, 0.0, 30.0, 0.0), // pull to the vertical
                body(2.0, 0.0, 0.0, 0.0),  // exactly +90° pitch
                body(3.0, 60.0, 0.0, 0.0), // vertical roll
                body(2.0, 0.0, 0.0, 0.0),
                body(3.0, 0.0, -30.0, 0.0), // push back to level
                fly(40.0, 0.0, 0.0, 70.0),
                body(3.0, 0.0, -30.0, 0.0), // push to the vertical down-line
                body(2.0, 0.0, 0.0, 0.0),   // exactly −90° pitch
                body(3.0, 0.0, 30.0, 0.0),
                fly(60.0, 0.0, 0.0, 70.0),
            ],
        }
    }
}

/// At rest on the bench for `secs`.
fn rest(secs: f64) -> Segment {
    Segment {
        secs,
        manoeuvre: Manoeuvre::Ground {
            yaw_rate_dps: 0.0,
            speed_mps: 0.0,
        },
    }
}

/// Turning at body rates `rate_dps` for `secs`.
fn turn(secs: f64, rate_dps: [f64; 3]) -> Segment {
    Segment {
        secs,
        manoeuvre: Manoeuvre::Body { rate_dps },
    }
}

/// [`Scenario::RateTable`]'s steps.
fn rate_table_segments() -> Vec<Segment> {
    let mut s = Vec::new();
    for axis in 0..3 {
        for rate in RATE_TABLE_STEPS_DPS {
            for sign in [1.0, -1.0] {
                let mut r = [0.0; 3];
                r[axis] = sign * rate;
                s.push(rest(10.0));
                s.push(turn(20.0, r));
            }
        }
    }
    s.push(rest(10.0));
    s
}

/// [`Scenario::Tumble`]'s positions.
fn tumble_segments() -> Vec<Segment> {
    let hold = || turn(120.0, [0.0; 3]);
    let mut s = vec![rest(120.0)];
    // Rolled 90°, 180° (upside down) and 270°, then level again.
    for _ in 0..3 {
        s.extend([turn(3.0, [30.0, 0.0, 0.0]), hold()]);
    }
    s.push(turn(3.0, [30.0, 0.0, 0.0]));
    // Nose up, then nose down, then level.
    s.extend([turn(3.0, [0.0, 30.0, 0.0]), hold()]);
    s.extend([turn(6.0, [0.0, -30.0, 0.0]), hold()]);
    s.extend([turn(3.0, [0.0, 30.0, 0.0]), turn(30.0, [0.0; 3])]);
    s
}

/// The rates of [`Scenario::RateTable`], °/s (each both ways).
pub const RATE_TABLE_STEPS_DPS: [f64; 4] = [10.0, 30.0, 100.0, 300.0];

/// What the pilot does for one segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Manoeuvre {
    /// On the wheels: wings and pitch level, turning at a yaw rate, rolling toward a speed.
    Ground {
        /// Commanded heading rate, °/s.
        yaw_rate_dps: f64,
        /// Target ground speed, m/s.
        speed_mps: f64,
    },
    /// Coordinated flight toward a bank and pitch; the heading rate follows the bank.
    Fly {
        /// Target bank, degrees (positive right).
        bank_deg: f64,
        /// Target pitch, degrees.
        pitch_deg: f64,
        /// Target airspeed, m/s.
        speed_mps: f64,
    },
    /// Commanded body rates `[p, q, r]`, °/s (aerobatics).
    Body {
        /// Body rates, °/s.
        rate_dps: [f64; 3],
    },
}

/// One manoeuvre held for a time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Duration, s.
    pub secs: f64,
    /// What is flown.
    pub manoeuvre: Manoeuvre,
}

/// The true state the pilot produces at each integration step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthState {
    /// `nav_from_body`.
    pub attitude: UnitQuaternion<f64>,
    /// Body rate over the last step, rad/s.
    pub rate_rad_per_sec: Vector3<f64>,
    /// Speed along body x, m/s.
    pub speed_mps: f64,
    /// Its rate of change, m/s².
    pub accel_mps2: f64,
}

/// Flies the segments: call [`Pilot::step`] at a fixed small step.
#[derive(Clone, Debug)]
pub struct Pilot {
    segments: Vec<Segment>,
    index: usize,
    in_segment_secs: f64,
    state: TruthState,
    yaw_rate: f64,
    turbulence: Vector3<f64>,
    turbulence_dps: f64,
    rng: Rng,
}

impl Pilot {
    /// A pilot at rest, wings level, heading `heading_deg`.
    #[must_use]
    pub fn new(segments: Vec<Segment>, heading_deg: f64, turbulence_dps: f64, rng: Rng) -> Self {
        Self {
            segments,
            index: 0,
            in_segment_secs: 0.0,
            state: TruthState {
                attitude: Euler::from_degrees(heading_deg, 0.0, 0.0).to_quaternion(),
                rate_rad_per_sec: Vector3::zeros(),
                speed_mps: 0.0,
                accel_mps2: 0.0,
            },
            yaw_rate: 0.0,
            turbulence: Vector3::zeros(),
            turbulence_dps,
            rng,
        }
    }

    /// Total duration of the segments, s.
    #[must_use]
    pub fn duration_secs(&self) -> f64 {
        self.segments.iter().map(|s| s.secs).sum()
    }

    /// The current true state.
    #[must_use]
    pub fn state(&self) -> &TruthState {
        &self.state
    }

    /// Advances by `h_secs` with the rates held constant over the step.
    pub fn step(&mut self, h_secs: f64) {
        while self.index < self.segments.len()
            && self.in_segment_secs >= self.segments[self.index].secs - 1e-9
        {
            self.in_segment_secs -= self.segments[self.index].secs;
            self.index += 1;
        }
        let manoeuvre = self.segments.get(self.index).map_or(
            Manoeuvre::Ground {
                yaw_rate_dps: 0.0,
                speed_mps: 0.0,
            },
            |s| s.manoeuvre,
        );
        let e = Euler::from_quaternion(&self.state.attitude);
        let speed = self.state.speed_mps;
        let (rate, target_speed, airborne) = match manoeuvre {
            Manoeuvre::Ground {
                yaw_rate_dps,
                speed_mps,
            } => {
                self.yaw_rate += (yaw_rate_dps.to_radians() - self.yaw_rate) * (h_secs / 1.0);
                let roll_rate = -e.roll_rad / 0.5;
                let pitch_rate = -e.pitch_rad / 0.5;
                (
                    euler_to_body(&e, self.yaw_rate, pitch_rate, roll_rate),
                    speed_mps,
                    false,
                )
            }
            Manoeuvre::Fly {
                bank_deg,
                pitch_deg,
                speed_mps,
            } => {
                let roll_rate = (wrap_pi(bank_deg.to_radians() - e.roll_rad) / 1.5)
                    .clamp(-15f64.to_radians(), 15f64.to_radians());
                let pitch_rate = ((pitch_deg.to_radians() - e.pitch_rad) / 2.0)
                    .clamp(-10f64.to_radians(), 10f64.to_radians());
                self.yaw_rate = if speed > 20.0 {
                    G * e.roll_rad.tan().clamp(-3.0, 3.0) / speed
                } else {
                    0.0
                };
                (
                    euler_to_body(&e, self.yaw_rate, pitch_rate, roll_rate),
                    speed_mps,
                    true,
                )
            }
            Manoeuvre::Body { rate_dps } => {
                self.yaw_rate = 0.0;
                (Vector3::from(rate_dps).map(f64::to_radians), speed, true)
            }
        };
        let mut omega = rate;
        if airborne && self.turbulence_dps > 0.0 && matches!(manoeuvre, Manoeuvre::Fly { .. }) {
            // First-order Gauss–Markov gusts, 0.5 s correlation.
            let a = (-h_secs / 0.5).exp();
            let drive = self.turbulence_dps.to_radians() * (1.0 - a * a).sqrt();
            let rng = &mut self.rng;
            self.turbulence = self.turbulence * a
                + Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * drive;
            omega += self.turbulence;
        }
        let accel = ((target_speed - speed) / 2.0).clamp(-3.0, 3.0);
        let mut q = self.state.attitude * quat_exp(&(omega * h_secs));
        q.renormalize();
        self.state = TruthState {
            attitude: q,
            rate_rad_per_sec: omega,
            speed_mps: (speed + accel * h_secs).max(0.0),
            accel_mps2: accel,
        };
        self.in_segment_secs += h_secs;
    }
}

/// Body rates for Euler rates `ψ̇, θ̇, φ̇` at attitude `e`.
fn euler_to_body(e: &Euler, yaw_rate: f64, pitch_rate: f64, roll_rate: f64) -> Vector3<f64> {
    body_from_euler_rates(e.pitch_rad, e.roll_rad) * Vector3::new(yaw_rate, pitch_rate, roll_rate)
}
