//! The live session end to end without ports: a simulated flight encoded as the bytes a
//! mounted gyro unit (`$GYRO`) and antenna array (`$PASHR`) would send, fed to
//! `sensor::live::Session`. The mounting file must undo the mounting, and a mounting file
//! that contradicts the data must be reported.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_ahrs::sensor::framing::nmea_line;
use glass_ahrs::sensor::live::Session;
use glass_ahrs::sensor::mount::Aircraft;
use glass_core::{Config, Euler, Mode};
use glass_sim::{Scenario, SimEvent, SimOptions, Simulator};

/// How the unit and array really sit (what the bytes are made with).
const REAL: &str = "[gyro]\nx_axis = \"right\"\ny_axis = \"aft\"\ntrim_deg = [0.0, 1.5, -2.0]\n\
                    [antenna]\noffset_deg = [30.0, 2.0, -1.0]\n";

struct Outcome {
    worst_deg: f64,
    mode_at_end: Mode,
    warnings: Vec<String>,
}

/// Flies the flight scenario with sensors mounted as `REAL`, decoded with `told` as the
/// aircraft file.
fn fly(real: &str, told: &str) -> Outcome {
    let real = Aircraft::parse(real, "real").unwrap();
    let told = Aircraft::parse(told, "told").unwrap();
    let gyro_from_body = real.body_from_gyro().inverse();
    let body_from_array = real.body_from_array();
    let mut session =
        Session::new(told, Config::default(), &["/dev/fake".to_owned()], None).unwrap();
    session.on_connected(0, 0).unwrap();
    let mut truth = Euler::from_degrees(0.0, 0.0, 0.0);
    let mut worst = 0.0f64;
    let opts = SimOptions::new(Scenario::Flight, 2);
    Simulator::new(opts).unwrap().run(|t, ev| {
        let secs = t as f64 * 1e-9;
        if secs > 700.0 {
            return;
        }
        match ev {
            SimEvent::Gyro(rate) => {
                let s = gyro_from_body * rate;
                let line = nmea_line(&format!(
                    "GYRO,{},{:.6},{:.6},{:.6}",
                    t / 1000,
                    s.x.to_degrees(),
                    s.y.to_degrees(),
                    s.z.to_degrees()
                ));
                session.on_bytes(0, t, line.as_bytes()).unwrap();
            }
            SimEvent::Gps(g) => {
                // The array's attitude: the aircraft's, turned by the array's offset.
                let nav_from_array = g.attitude.to_quaternion() * body_from_array;
                let a = Euler::from_quaternion(&nav_from_array).to_degrees_normalized();
                let line = nmea_line(&format!(
                    "PASHR,120000.000,{:.3},T,{:+.3},{:+.3},+0.00,0.150,0.100,0.200,{},1",
                    a[0],
                    a[2],
                    a[1],
                    u8::from(g.valid)
                ));
                session.on_bytes(0, t, line.as_bytes()).unwrap();
            }
            SimEvent::Truth { attitude, .. } => {
                truth = attitude;
                if secs > 300.0 {
                    let e = session.snapshot(t).estimate.unwrap();
                    let q = e.attitude.to_quaternion().inverse() * truth.to_quaternion();
                    worst = worst.max(q.angle().to_degrees());
                }
            }
            SimEvent::Accel(_) => {}
        }
    });
    let snap = session.snapshot(700_000_000_000);
    Outcome {
        worst_deg: worst,
        mode_at_end: snap.estimate.unwrap().mode,
        warnings: snap.warnings,
    }
}

#[test]
fn the_aircraft_file_undoes_the_mounting() {
    let o = fly(REAL, REAL);
    assert!(
        o.worst_deg < 0.6,
        "worst rotation error {:.3}°",
        o.worst_deg
    );
    assert_eq!(o.mode_at_end, Mode::Aided);
    assert!(o.warnings.is_empty(), "{:?}", o.warnings);
}

#[test]
fn a_gyro_mounted_other_than_the_file_says_is_reported() {
    // The file claims the unit's axes are the aircraft's: roll and pitch come out of the
    // wrong axes.
    let o = fly(REAL, "[antenna]\noffset_deg = [30.0, 2.0, -1.0]\n");
    assert!(
        o.warnings
            .iter()
            .any(|w| w.contains("roll rate") && w.contains("[gyro]")),
        "{:?}",
        o.warnings
    );
    // Upside down (the Stratux "shows upside down" report): the yaw rate has the wrong sign
    // in every turn.
    let o = fly("[gyro]\nx_axis = \"forward\"\ny_axis = \"left\"\n", "");
    assert!(
        o.warnings
            .iter()
            .any(|w| w.contains("yaw rate has the wrong sign")),
        "{:?}",
        o.warnings
    );
}
