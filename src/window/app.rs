//! The window: the cockpit screen over a recording playing in real time, with touch-sized
//! replay controls (play/pause, speed, timeline, GPS off, night, fullscreen) and a status
//! line (mode, biases, GPS counters).
//!
//! The fusion runs on the [`Player`]'s thread; each frame the window reads its latest
//! [`crate::replay::Snapshot`] and draws, at the screen's refresh or 20 Hz at least.

use crate::replay::player::Player;
use crate::replay::{Control, Snapshot};
pub use glass_display::ui::apply_style;
use glass_display::ui::register_pipelines;
use glass_display::ui::replay::{ReplayRequest, ReplayView, replay_ui};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Window settings from the command line.
#[derive(Clone, Debug, Default)]
pub struct WindowOptions {
    /// Start fullscreen (a cockpit tablet).
    pub fullscreen: bool,
    /// Start in the night palette.
    pub night: bool,
    /// Close after this many seconds (scripts, screenshots, CI).
    pub quit_after_secs: Option<f64>,
    /// Save the window's pixels to this PNG a few frames in, then close.
    pub screenshot: Option<PathBuf>,
}

impl WindowOptions {
    /// Controls to send before the first frame (paused, start position, speed).
    #[must_use]
    pub fn initial_controls(
        paused: bool,
        at_secs: Option<f64>,
        speed: Option<f64>,
    ) -> Vec<Control> {
        let mut c = Vec::new();
        if paused {
            c.push(Control::Pause);
        }
        if let Some(s) = speed {
            c.push(Control::Speed(s));
        }
        if let Some(t) = at_secs {
            c.push(Control::Seek(t));
        }
        c
    }
}

/// Pauses `player` at `at_secs` and waits (up to `timeout`) until it holds still there with
/// an estimate: the state a paused window and a headless render of it both show. `None`
/// when it does not in time, or the player failed.
#[must_use]
pub fn settle(player: &Player, at_secs: f64, timeout: Duration) -> Option<Snapshot> {
    let until = Instant::now() + timeout;
    let mut asked = None::<Instant>;
    while Instant::now() < until {
        let snap = player.snapshot();
        if snap.failed.is_some() {
            return None;
        }
        let (start, end) = snap.span_ns;
        let target = start
            .saturating_add((at_secs.max(0.0) * 1e9) as u64)
            .min(end);
        if !snap.playing && snap.playhead_ns == target && snap.estimate.is_some() {
            return Some(snap);
        }
        // (Again) when the player moved on between the pause and the seek.
        if asked.is_none_or(|t| t.elapsed() > Duration::from_millis(200)) {
            player.control(Control::Pause);
            player.control(Control::Seek(at_secs));
            asked = Some(Instant::now());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    None
}

/// A screenshot asked for on the command line: where it goes and how it went.
struct Screenshot {
    path: PathBuf,
    frames: u32,
    asked: bool,
    result: Arc<Mutex<Option<Result<(), String>>>>,
}

/// Frames drawn before the screenshot is taken (egui lays its panels out in the first).
const SCREENSHOT_AFTER_FRAMES: u32 = 5;

/// The eframe app.
pub struct CockpitApp {
    player: Player,
    night: bool,
    fullscreen: bool,
    quit_at: Option<Instant>,
    name: String,
    screenshot: Option<Screenshot>,
}

impl CockpitApp {
    /// Sets up fonts, visuals and the pipelines on eframe's wgpu renderer.
    #[must_use]
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        player: Player,
        name: String,
        opts: &WindowOptions,
        screenshot_result: Arc<Mutex<Option<Result<(), String>>>>,
    ) -> Self {
        apply_style(&cc.egui_ctx);
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            register_pipelines(&mut rs.renderer.write(), &rs.device, rs.target_format);
        }
        Self {
            player,
            night: opts.night,
            fullscreen: opts.fullscreen,
            quit_at: opts.quit_after_secs.and_then(|s| {
                Instant::now().checked_add(Duration::try_from_secs_f64(s.max(0.0)).ok()?)
            }),
            name,
            screenshot: opts.screenshot.clone().map(|path| Screenshot {
                path,
                frames: 0,
                asked: false,
                result: screenshot_result,
            }),
        }
    }
}

/// What the control bar and status line show, and what the user asked for this frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    /// The player's state.
    pub snap: Snapshot,
    /// Night palette on.
    pub night: bool,
    /// Full screen on.
    pub fullscreen: bool,
    /// Recording name for the status line.
    pub name: String,
}

/// What a frame of [`app_ui`] asks of the world.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Requests {
    /// Controls for the player.
    pub player: Vec<Control>,
    /// Night palette toggled.
    pub toggle_night: bool,
    /// Full screen toggled.
    pub toggle_fullscreen: bool,
}

/// What the shared replay screen shows for `c`.
fn view(c: &Controls) -> ReplayView {
    let snap = &c.snap;
    ReplayView {
        name: c.name.clone(),
        estimate: snap.estimate,
        gyro_age_secs: snap.gyro_age_secs(),
        accel: snap.accel_within(glass_display::ui::STALE_SECS),
        nav: glass_display::ui::nav::Nav::of_latest(snap.fix.as_ref(), snap.playhead_ns),
        counters: snap.counters,
        warning: snap.warnings.last().cloned(),
        failed: snap.failed.clone(),
        playing: snap.playing,
        speed: snap.speed,
        gps_off: snap.gps_off,
        position_secs: snap.position_secs(),
        length_secs: snap.length_secs(),
        night: c.night,
        fullscreen: c.fullscreen,
    }
}

/// The whole window's UI for one frame: the replay screen the browser draws too
/// ([`replay_ui`]: control bar, status line and the cockpit). Shared by the window and the
/// headless snapshot of it.
pub fn app_ui(ui: &mut egui::Ui, c: &Controls) -> Requests {
    let mut req = Requests::default();
    for r in replay_ui(ui, &view(c)) {
        match r {
            ReplayRequest::Play => req.player.push(Control::Play),
            ReplayRequest::Pause => req.player.push(Control::Pause),
            ReplayRequest::Speed(s) => req.player.push(Control::Speed(s)),
            ReplayRequest::Seek(t) => req.player.push(Control::Seek(t)),
            ReplayRequest::GpsOff(off) => req.player.push(Control::GpsOff(off)),
            ReplayRequest::ToggleNight => req.toggle_night = true,
            ReplayRequest::ToggleFullscreen => req.toggle_fullscreen = true,
        }
    }
    req
}

impl eframe::App for CockpitApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        // Read before the state: once set, the state read after it is the thread's.
        let player_running = self.player.running();
        let controls = Controls {
            snap: self.player.snapshot(),
            night: self.night,
            fullscreen: self.fullscreen,
            name: self.name.clone(),
        };
        let ctx = ui.ctx().clone();
        let req = app_ui(ui, &controls);
        for c in req.player {
            self.player.control(c);
        }
        if req.toggle_night {
            self.night = !self.night;
        }
        if req.toggle_fullscreen {
            self.fullscreen = !self.fullscreen;
            ctx.send_viewport_cmd(egui::ViewportCommand::Fullscreen(self.fullscreen));
        }
        // At least 20 Hz even when nothing else asks for a frame.
        ctx.request_repaint_after(Duration::from_millis(50));
        let mut close = self.quit_at.is_some_and(|t| Instant::now() >= t);
        if let Some(shot) = &mut self.screenshot {
            shot.frames += 1;
            // Once the player's thread runs (or has failed): never the state from before
            // it started, on a busy host.
            if !shot.asked && shot.frames >= SCREENSHOT_AFTER_FRAMES && player_running {
                shot.asked = true;
                let (path, result, ctx2) =
                    (shot.path.clone(), Arc::clone(&shot.result), ctx.clone());
                ctx.request_screenshot(move |image| {
                    let written = save_png(&path, &image);
                    *result.lock().unwrap_or_else(PoisonError::into_inner) = Some(written);
                    ctx2.request_repaint();
                });
            }
            close |= shot
                .result
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .is_some();
        }
        if close {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// Writes an egui screenshot as an RGBA PNG.
fn save_png(path: &std::path::Path, image: &egui::ColorImage) -> Result<(), String> {
    let rgba: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(egui::Color32::to_array)
        .collect();
    let (w, h) = (image.size[0] as u32, image.size[1] as u32);
    let png =
        glass_display::render::offscreen::encode_png(w, h, &rgba).map_err(|e| e.to_string())?;
    glass_format::atomic::write_file(path, &png)
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Why the window could not run.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// No display server (no `DISPLAY` / `WAYLAND_DISPLAY`, or it refused us).
    #[error(
        "no display to open the cockpit window on ({0}); on a machine without a screen, render frames with `glass-ahrs render FILE.mcap --at SECONDS -o frame.png` or run under Xvfb (`xvfb-run glass-ahrs`)"
    )]
    NoDisplay(String),
    /// Anything else eframe reported.
    #[error("the cockpit window failed: {0}")]
    Other(String),
    /// `--screenshot` could not be taken or written.
    #[error("screenshot: {0}")]
    Screenshot(String),
}

/// Opens the window on `player` until it is closed.
///
/// # Errors
/// [`WindowError::NoDisplay`] without a display server; never panics for that.
pub fn run_window(player: Player, name: String, opts: &WindowOptions) -> Result<(), WindowError> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(format!("glass-ahrs — {name}"))
            .with_inner_size([1024.0, 700.0])
            .with_min_inner_size([320.0, 240.0])
            .with_fullscreen(opts.fullscreen),
        // No dithering noise in egui's shader: the window then shows exactly the pixels of
        // the headless frames (same renderer options), which the snapshot tests check.
        dithering: false,
        ..Default::default()
    };
    let mut slot = Some(player);
    let opts2 = opts.clone();
    let shot = Arc::new(Mutex::new(None));
    let shot2 = Arc::clone(&shot);
    let result = eframe::run_native(
        "glass-ahrs",
        native,
        Box::new(move |cc| {
            let Some(player) = slot.take() else {
                return Err("the window was created twice".into());
            };
            Ok(Box::new(CockpitApp::new(cc, player, name, &opts2, shot2)))
        }),
    );
    match result {
        Ok(()) => match (
            &opts.screenshot,
            shot.lock().unwrap_or_else(PoisonError::into_inner).take(),
        ) {
            (None, _) | (Some(_), Some(Ok(()))) => Ok(()),
            (Some(_), Some(Err(e))) => Err(WindowError::Screenshot(e)),
            (Some(p), None) => Err(WindowError::Screenshot(format!(
                "{}: the window closed before the screenshot was taken",
                p.display()
            ))),
        },
        Err(e) => window_result(Err(e)),
    }
}

/// What `eframe::run_native` returned, as a [`WindowError`]: no display server is one
/// sentence, never a panic.
///
/// # Errors
/// [`WindowError::NoDisplay`] or [`WindowError::Other`].
pub fn window_result(result: Result<(), eframe::Error>) -> Result<(), WindowError> {
    match result {
        Ok(()) => Ok(()),
        Err(eframe::Error::WinitEventLoop(e)) => Err(WindowError::NoDisplay(e.to_string())),
        Err(e) => {
            let text = e.to_string();
            if text.contains("display") || text.contains("Display") || text.contains("XOpenDisplay")
            {
                Err(WindowError::NoDisplay(text))
            } else {
                Err(WindowError::Other(text))
            }
        }
    }
}
