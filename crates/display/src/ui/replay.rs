//! The replay screen: the cockpit over a control bar (GPS off, night, full screen,
//! play/pause, speed, timeline) and a status line (mode, biases, GPS counters). The desktop
//! window and the browser page draw this same screen; each turns its player's state into a
//! [`ReplayView`] and carries out the [`ReplayRequest`]s it returns.

use super::{Display, cockpit_ui, mm_ss};
use glass_core::{Counters, Estimate, Mode};

/// Height of the control bar, points: large enough for a finger.
pub const BAR: f32 = 64.0;

/// What the replay screen shows for one frame.
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::struct_excessive_bools, reason = "the bar's switches")]
pub struct ReplayView {
    /// Recording name for the status line.
    pub name: String,
    /// The filter's estimate at the playhead (`None` before the first gyro sample).
    pub estimate: Option<Estimate>,
    /// Age of the newest gyro sample at the playhead, s.
    pub gyro_age_secs: f64,
    /// The accelerometer's reading at the playhead (slip and load factor), while its sample
    /// is fresh.
    pub accel: Option<glass_core::AccelReading>,
    /// The GPS's numbers at the playhead.
    pub nav: super::nav::Nav,
    /// The filter's counters.
    pub counters: Counters,
    /// The newest warning about the recording.
    pub warning: Option<String>,
    /// The player failed (its thread stopped): ATT FAIL, and this sentence on the status
    /// line.
    pub failed: Option<String>,
    /// Playing (not paused)?
    pub playing: bool,
    /// × real time.
    pub speed: f64,
    /// GPS switched off by the user?
    pub gps_off: bool,
    /// Playhead, s from the start.
    pub position_secs: f64,
    /// Length of the recording, s.
    pub length_secs: f64,
    /// Night palette on.
    pub night: bool,
    /// Full screen on.
    pub fullscreen: bool,
}

/// What the user asked for in a frame of [`replay_ui`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReplayRequest {
    /// Run.
    Play,
    /// Hold the playhead.
    Pause,
    /// Playback speed, × real time.
    Speed(f64),
    /// Move the playhead to this many seconds from the start.
    Seek(f64),
    /// Drop (true) or pass (false) the GPS attitude.
    GpsOff(bool),
    /// Night palette toggled.
    ToggleNight,
    /// Full screen toggled.
    ToggleFullscreen,
}

fn controls_ui(ui: &mut egui::Ui, v: &ReplayView, req: &mut Vec<ReplayRequest>) {
    ui.horizontal_centered(|ui| {
        let gps = if v.gps_off { "GPS OFF" } else { "GPS ON" };
        if ui.selectable_label(v.gps_off, gps).clicked() {
            req.push(ReplayRequest::GpsOff(!v.gps_off));
        }
        if ui.selectable_label(v.night, "Night").clicked() {
            req.push(ReplayRequest::ToggleNight);
        }
        if ui.selectable_label(v.fullscreen, "Full").clicked() {
            req.push(ReplayRequest::ToggleFullscreen);
        }
        ui.separator();
        // B612 has no media symbols: words.
        let play = if v.playing { "Pause" } else { "Play" };
        if ui.button(play).clicked() {
            req.push(if v.playing {
                ReplayRequest::Pause
            } else {
                ReplayRequest::Play
            });
        }
        for s in [1.0, 2.0, 4.0, 8.0, 16.0] {
            if ui
                .selectable_label((v.speed - s).abs() < 1e-9, format!("{s:.0}×"))
                .clicked()
            {
                req.push(ReplayRequest::Speed(s));
            }
        }
        let mut pos = v.position_secs;
        let length = v.length_secs.max(0.1);
        let time = format!("{} / {}", mm_ss(v.position_secs), mm_ss(length));
        // The timeline takes what is left of the bar.
        ui.spacing_mut().slider_width = (ui.available_width() - 150.0).max(60.0);
        let slider = egui::Slider::new(&mut pos, 0.0..=length).show_value(false);
        if ui.add(slider).changed() {
            req.push(ReplayRequest::Seek(pos));
        }
        ui.label(time);
    });
}

fn status_ui(ui: &mut egui::Ui, v: &ReplayView) {
    let counters = &v.counters;
    let (mode, bias) = match &v.estimate {
        Some(e) => (
            super::mode_label(e),
            e.bias_rad_per_sec.map(f64::to_degrees),
        ),
        None => ("NO DATA".to_owned(), [0.0; 3]),
    };
    let text = format!(
        "{}   {mode}   bias p/q/r {:+.4} {:+.4} {:+.4} °/s   GPS {} fused, {} gated out, {} invalid{}",
        v.name,
        bias[0],
        bias[1],
        bias[2],
        counters.gps_accepted,
        counters.gps_gated,
        counters.gps_invalid,
        v.failed
            .as_ref()
            .or(v.warning.as_ref())
            .map_or(String::new(), |w| format!("   ⚠ {w}"))
    );
    ui.label(egui::RichText::new(text).size(14.0));
}

/// The whole replay screen for one frame: control bar, status line and the cockpit.
pub fn replay_ui(ui: &mut egui::Ui, v: &ReplayView) -> Vec<ReplayRequest> {
    let mut req = Vec::new();
    egui::Panel::bottom("controls")
        .exact_size(BAR)
        .show(ui, |ui| controls_ui(ui, v, &mut req));
    egui::Panel::bottom("status")
        .exact_size(24.0)
        .show(ui, |ui| status_ui(ui, v));
    let display = if let (Some(est), None) = (&v.estimate, &v.failed) {
        Display {
            nav: v.nav,
            ..Display::from_estimate(est, v.gyro_age_secs, v.night, v.accel)
        }
    } else {
        // Nothing fused yet, or the player failed: no attitude to show.
        let mut d = Display::at(0.0, 0.0, 0.0);
        d.mode = Mode::Failed;
        d.frame.failed = true;
        d.night = v.night;
        // The accelerometer is not the attitude's: its G stays while nothing is fused yet.
        d.load_g = v.accel.filter(|_| v.failed.is_none()).map(|a| a.load_g);
        d
    };
    egui::CentralPanel::default()
        .frame(egui::Frame::NONE)
        .show(ui, |ui| cockpit_ui(ui, &display));
    req
}
