//! The state the box streams to the cockpit page: one JSON text frame per state over the
//! WebSocket `/state`, at the display rate (20 Hz by default). It carries what the box's own
//! display shows ([`State::display`] gives back the same [`Display`], each angle to within
//! one `f32` rounding of its conversion to degrees), and what the page says about the box.
//!
//! The page never trusts a state for long: with none for [`STALE_SECS`] it draws ATT FAIL,
//! as the window does for stale gyro data.
//!
//! [`STALE_SECS`]: crate::ui::STALE_SECS

use crate::render::Frame;
use crate::ui::Display;
use crate::ui::nav::Nav;
use glass_core::{AccelReading, Counters, Estimate, GpsFix, Mode};
use serde::{Deserialize, Serialize};

/// One state, as the page receives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Counts the states the server has sent since it started.
    pub seq: u64,
    /// How old the estimate behind it (its newest gyro sample) was when the state was sent,
    /// ms; `None` before the first sample.
    pub estimate_age_ms: Option<f64>,
    /// When the server sent it, ms on its monotonic clock since it started.
    pub sent_ms: f64,
    /// When the server sent it, ms since the Unix epoch by the box's wall clock: on one
    /// machine (the loopback benchmark) the page's `performance.timeOrigin + now()` reads
    /// the same clock, which gives the latency from the estimate to its frame.
    pub sent_unix_ms: f64,
    /// Heading, pitch and roll, °.
    pub yaw_deg: f32,
    /// Pitch, °.
    pub pitch_deg: f32,
    /// Roll, ° (positive right wing down).
    pub roll_deg: f32,
    /// Slip/skid (lateral specific force over g), when there is an accelerometer.
    pub slip: Option<f32>,
    /// No trustworthy attitude at the box: ATT FAIL.
    pub failed: bool,
    /// Filter mode.
    pub mode: Mode,
    /// Seconds without GPS aiding.
    pub coast_s: f64,
    /// The filter's 1σ `[yaw, pitch, roll]`, °.
    pub sigma_deg: [f32; 3],
    /// Axes GPS aids now `[yaw, pitch, roll]`.
    pub aided: [bool; 3],
    /// Estimated gyro biases `[p, q, r]`, °/s.
    pub bias_dps: [f64; 3],
    /// The box's sources (live) or its recording (replay), one line each.
    pub sources: Vec<Source>,
    /// Replay position, when the box plays a recording.
    pub replay: Option<Replay>,
    /// What the controls that change the box are doing (a live box; `None` for a replay,
    /// which has nothing to change). Left out of the JSON when `None`, and optional on
    /// reading: a page older than the controls ignores it, and one newer reads a box older.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controls: Option<BoxControls>,
    /// A live box's newest warnings, newest last (at most 16): a port that sends gyro data
    /// twice, a gyro at its range limit, GPS attitudes faster than the filter fuses, the
    /// host's wall clock stepping. Optional like `controls`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// A live box's filter counters (`glass_core::Counters`: samples, gaps, saturated
    /// samples, fixes fused, gated, too frequent, resets). Optional like `controls`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub counters: Option<Counters>,
    /// With `--adaptive-noise`, the factor the filter has put on the gyro noise's variance
    /// (`glass_core::Estimate::noise_scale`). Optional like `controls`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_scale: Option<f64>,
    /// The box's latest GPS fix (`/gps/fix`), and how old it was when the state was sent,
    /// ms: the page's GPS numbers ([`State::display`]) and GDL90's ownship come from it.
    /// Optional like `controls`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fix: Option<GpsFix>,
    /// Age of `fix` when sent, ms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fix_age_ms: Option<f64>,
    /// The heading's rate, °/s (positive right): the turn-rate trend and GDL90's turn rate.
    /// Optional like `controls`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_rate_dps: Option<f32>,
    /// The load factor from the box's accelerometer, g (its newest sample, when fresh): the
    /// page's G readout and GDL90's load factor. Optional like `controls`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load_g: Option<f32>,
}

/// The controls that change a live box (`level`, recording): where they stand. Changing
/// them takes the pairing code (docs/display.md, "Controls that change the box").
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct BoxControls {
    /// The file being recorded, by name; `None` when not recording.
    pub recording: Option<String>,
    /// What the last start or stop of a recording did, in a sentence ("stopping:
    /// finishing NAME" while it is finished, then "stopped: glass-20260101-120000.mcap
    /// finished", or why it failed).
    pub record_note: Option<String>,
    /// Where the level measurement stands, in a sentence: "levelling: 12 of 30 s",
    /// "levelled: pitch +1.20°, roll −0.40° from 300 attitudes, saved to a.toml", or why
    /// it failed; `None` before the first.
    pub level: Option<String>,
    /// A level measurement is running.
    pub level_running: bool,
}

/// One source of the box.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Source {
    /// Port or file name.
    pub name: String,
    /// Lost or silent.
    pub down: bool,
    /// A line for a person.
    pub line: String,
}

/// Where a replay stands.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    /// Seconds from the start.
    pub position_s: f64,
    /// Length of the recording, s.
    pub length_s: f64,
    /// Running (not paused).
    pub playing: bool,
    /// × real time.
    pub speed: f64,
    /// GPS switched off by the user.
    pub gps_off: bool,
}

impl State {
    /// The state of display `d`. Anything non-finite goes out as ATT FAIL with zero
    /// angles: JSON has no NaN, and the page must not draw a number that is not one.
    #[must_use]
    pub fn of_display(d: &Display, bias_dps: [f64; 3]) -> Self {
        let f = &d.frame;
        let finite = [f.yaw_rad, f.pitch_rad, f.roll_rad]
            .iter()
            .chain(&d.sigma_deg)
            .all(|x| x.is_finite())
            && d.coast_secs.is_finite();
        let failed = f.failed || !finite;
        let deg = |r: f32| if finite { r.to_degrees() } else { 0.0 };
        Self {
            seq: 0,
            estimate_age_ms: None,
            sent_ms: 0.0,
            sent_unix_ms: 0.0,
            yaw_deg: deg(f.yaw_rad),
            pitch_deg: deg(f.pitch_rad),
            roll_deg: deg(f.roll_rad),
            slip: f.slip.filter(|s| s.is_finite()),
            failed,
            mode: if failed { Mode::Failed } else { d.mode },
            coast_s: if finite { d.coast_secs } else { 0.0 },
            sigma_deg: if finite { d.sigma_deg } else { [0.0; 3] },
            aided: d.aided,
            bias_dps: bias_dps.map(|b| if b.is_finite() { b } else { 0.0 }),
            sources: Vec::new(),
            replay: None,
            controls: None,
            warnings: Vec::new(),
            counters: None,
            noise_scale: None,
            fix: None,
            fix_age_ms: None,
            heading_rate_dps: if failed {
                None
            } else {
                d.heading_rate_dps.filter(|r| r.is_finite())
            },
            load_g: d.load_g.filter(|g| g.is_finite()),
        }
    }

    /// With the latest fix `(time ns, fix)` as it stands at `now_ns` (a fix that is not
    /// finite or out of range is left out: JSON has no NaN).
    #[must_use]
    pub fn with_fix(mut self, latest: Option<&(u64, GpsFix)>, now_ns: u64) -> Self {
        let latest = latest.filter(|(_, f)| f.problem().is_none());
        self.fix = latest.map(|(_, f)| *f);
        self.fix_age_ms = latest.map(|(t, _)| now_ns.saturating_sub(*t) as f64 * 1e-6);
        self
    }

    /// The fix's age `age_secs` after the state arrived, s (infinite without one).
    #[must_use]
    pub fn fix_age_secs(&self, age_secs: f64) -> f64 {
        self.fix_age_ms
            .map_or(f64::INFINITY, |ms| ms * 1e-3 + age_secs)
    }

    /// The state of an estimate whose newest gyro sample is `age_secs` old, with the
    /// accelerometer's fresh reading, as the window would draw it; `None` (no gyro sample
    /// yet) is ATT FAIL.
    #[must_use]
    pub fn of_estimate(est: Option<&Estimate>, age_secs: f64, accel: Option<AccelReading>) -> Self {
        let mut state = if let Some(est) = est {
            Self::of_display(
                &Display::from_estimate(est, age_secs, false, accel),
                est.bias_rad_per_sec.map(f64::to_degrees),
            )
        } else {
            let mut d = Display::at(0.0, 0.0, 0.0);
            d.frame.failed = true;
            // The accelerometer is not the attitude's: its G stays through ATT FAIL.
            d.load_g = accel.map(|a| a.load_g);
            Self::of_display(&d, [0.0; 3])
        };
        state.estimate_age_ms = age_secs.is_finite().then_some(age_secs * 1e3);
        state.noise_scale = est.and_then(|e| e.noise_scale).filter(|k| k.is_finite());
        state
    }

    /// What the page draws for this state, `age_secs` after it arrived: ATT FAIL when the
    /// box said so or the state is older than [`crate::ui::STALE_SECS`].
    #[must_use]
    pub fn display(&self, age_secs: f64, night: bool) -> Display {
        let fresh = age_secs <= crate::ui::STALE_SECS;
        let failed = self.failed || !fresh;
        Display {
            frame: Frame {
                yaw_rad: self.yaw_deg.to_radians(),
                pitch_rad: self.pitch_deg.to_radians(),
                roll_rad: self.roll_deg.to_radians(),
                slip: self.slip,
                failed,
                brightness: if night { 0.45 } else { 1.0 },
            },
            mode: if failed { Mode::Failed } else { self.mode },
            coast_secs: self.coast_s,
            sigma_deg: self.sigma_deg,
            aided: self.aided,
            night,
            // A state too old says nothing of the GPS either.
            nav: if fresh {
                Nav::from_fix(self.fix.as_ref(), self.fix_age_secs(age_secs))
            } else {
                Nav::default()
            },
            heading_rate_dps: self.heading_rate_dps.filter(|_| !failed),
            load_g: self.load_g.filter(|_| fresh),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_gives_back_the_display_it_was_made_of() {
        let mut d = Display::at(359.9, -12.34, 61.7);
        d.frame.slip = Some(0.123);
        d.load_g = Some(1.75);
        d.mode = Mode::Coasting;
        d.coast_secs = 42.5;
        d.sigma_deg = [0.5, 0.25, 0.125];
        d.aided = [true, false, false];
        let s = State::of_display(&d, [0.01, -0.02, 0.03]);
        let text = serde_json::to_string(&s).unwrap();
        let back: State = serde_json::from_str(&text).unwrap();
        let page = back.display(0.0, false);
        // The angles go through degrees: equal to within an f32 rounding of each.
        for (a, b) in [
            (page.frame.yaw_rad, d.frame.yaw_rad),
            (page.frame.pitch_rad, d.frame.pitch_rad),
            (page.frame.roll_rad, d.frame.roll_rad),
        ] {
            assert!(
                (a - b).abs() <= 2.0 * f32::EPSILON * b.abs().max(1.0),
                "{a} {b}"
            );
        }
        assert_eq!(
            (page.mode, page.coast_secs, page.aided),
            (d.mode, d.coast_secs, d.aided)
        );
        assert_eq!(
            (page.sigma_deg, page.frame.slip),
            (d.sigma_deg, d.frame.slip)
        );
        assert_eq!(page.load_g, Some(1.75));
        assert!(!page.frame.failed);
        // Old: ATT FAIL, whatever it says, and no G.
        let old = back.display(0.31, false);
        assert!(old.frame.failed && old.load_g.is_none());
        // No accelerometer: no `load_g` in the JSON (a page older than it reads it as before).
        d.load_g = None;
        let text = serde_json::to_string(&State::of_display(&d, [0.0; 3])).unwrap();
        assert!(!text.contains("load_g"), "{text}");
    }

    #[test]
    fn the_g_stays_through_att_fail_and_a_missing_gyro() {
        let a = glass_core::AccelReading {
            slip: 0.0,
            load_g: 2.5,
        };
        let s = State::of_estimate(None, f64::INFINITY, Some(a));
        assert!(s.failed);
        assert_eq!(s.display(0.0, false).load_g, Some(2.5));
        assert_eq!(State::of_estimate(None, f64::INFINITY, None).load_g, None);
    }

    #[test]
    fn the_controls_round_trip_and_are_optional() {
        let mut s = State::of_display(&Display::at(10.0, 1.0, -2.0), [0.0; 3]);
        // None: not in the JSON at all, so a page older than the controls reads it as before.
        let text = serde_json::to_string(&s).unwrap();
        assert!(!text.contains("controls"), "{text}");
        assert_eq!(serde_json::from_str::<State>(&text).unwrap(), s);
        s.controls = Some(BoxControls {
            recording: Some("glass-20260101-120000.mcap".to_owned()),
            record_note: Some("recording to glass-20260101-120000.mcap".to_owned()),
            level: Some("levelling: 12 of 30 s".to_owned()),
            level_running: true,
        });
        let text = serde_json::to_string(&s).unwrap();
        let back: State = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
        // A box that sends only some of the fields: the rest take their defaults.
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["controls"] = serde_json::json!({ "level_running": true });
        let partial: State = serde_json::from_value(v).unwrap();
        assert_eq!(
            partial.controls,
            Some(BoxControls {
                level_running: true,
                ..BoxControls::default()
            })
        );
    }

    #[test]
    fn non_finite_values_go_out_as_att_fail() {
        let mut d = Display::at(10.0, 0.0, 0.0);
        d.frame.pitch_rad = f32::NAN;
        let s = State::of_display(&d, [f64::INFINITY, 0.0, 0.0]);
        assert!(s.failed && s.mode == Mode::Failed);
        // JSON has no NaN: a non-finite angle would go out as null and not parse back.
        let text = serde_json::to_string(&s).unwrap();
        let back: State = serde_json::from_str(&text).unwrap();
        assert!(back.display(0.0, false).frame.failed);
    }
}
