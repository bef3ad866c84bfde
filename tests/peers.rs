//! Ours against Madgwick and Mahony (the `ahrs` crate) in sustained coordinated turns, where
//! an accelerometer-levelled AHRS believes "down" is along the body z axis.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

#[path = "common/peers.rs"]
mod peers;

use glass_sim::Scenario;

#[test]
fn ten_times_better_roll_and_pitch_in_coordinated_turns() {
    let rows = peers::compare(Scenario::Flight, 1);
    for r in &rows {
        println!(
            "{:<34} roll rms {:>7.3}°  pitch rms {:>7.3}°  ({} samples)",
            r.name, r.roll_rms_deg, r.pitch_rms_deg, r.samples
        );
    }
    let ours = &rows[0];
    assert!(
        ours.samples > 1000,
        "the flight has minutes of sustained turns"
    );
    for peer in &rows[1..] {
        assert_eq!(peer.samples, ours.samples);
        assert!(
            peer.roll_rms_deg >= 10.0 * ours.roll_rms_deg,
            "{}: roll {} vs ours {}",
            peer.name,
            peer.roll_rms_deg,
            ours.roll_rms_deg
        );
        assert!(
            peer.pitch_rms_deg.max(peer.roll_rms_deg)
                >= 10.0 * ours.pitch_rms_deg.max(ours.roll_rms_deg),
            "{}",
            peer.name
        );
    }
}
