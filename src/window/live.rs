//! The live window: the cockpit screen over the serial sensors, with each source's state
//! and counters in a status panel and a red flag on the director for every source that is
//! lost or silent. The session runs on its own thread; the window reads its latest
//! [`LiveSnapshot`] each frame and never waits on it.

use super::app::{WindowError, apply_style};
use crate::sensor::live::LiveSnapshot;
use egui::{Align2, Color32, FontFamily, FontId, Stroke, Vec2};
use glass_display::ui::{Display, cockpit_ui, register_pipelines};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Window settings of `live`.
#[derive(Clone, Debug, Default)]
pub struct LiveWindowOptions {
    /// Start fullscreen.
    pub fullscreen: bool,
    /// Night palette.
    pub night: bool,
    /// Close after this many seconds.
    pub quit_after_secs: Option<f64>,
    /// The pairing code of the page's controls (`--serve`), shown small in a corner.
    pub pairing_code: Option<String>,
}

const RED: Color32 = Color32::from_rgb(235, 20, 20);

/// The live screen for one snapshot: status panel, cockpit, a flag per source that is down.
/// Returns whether night and full screen were toggled.
pub fn live_ui(
    ui: &mut egui::Ui,
    snap: &LiveSnapshot,
    night: bool,
    fullscreen: bool,
) -> (bool, bool) {
    let (mut toggle_night, mut toggle_full) = (false, false);
    egui::Panel::bottom("live-controls")
        .exact_size(56.0)
        .show(ui, |ui| {
            ui.horizontal_centered(|ui| {
                if ui.selectable_label(night, "Night").clicked() {
                    toggle_night = true;
                }
                if ui.selectable_label(fullscreen, "Full").clicked() {
                    toggle_full = true;
                }
                ui.separator();
                let c = &snap.counters;
                let (mode, bias) = match &snap.estimate {
                    Some(e) => (
                        glass_display::ui::mode_label(e),
                        e.bias_rad_per_sec.map(f64::to_degrees),
                    ),
                    None => ("NO GYRO".to_owned(), [0.0; 3]),
                };
                ui.label(
                    egui::RichText::new(format!(
                        "{mode}   bias {:+.3} {:+.3} {:+.3} °/s   GPS {} fused ({} partial), {} gated, {} stale",
                        bias[0], bias[1], bias[2], c.gps_accepted, c.gps_partial, c.gps_gated, c.gps_stale
                    ))
                    .size(14.0),
                );
            });
        });
    egui::Panel::bottom("live-sources").show(ui, |ui| {
        for s in &snap.sources {
            let color = if s.is_down(snap.now_ns) {
                RED
            } else {
                ui.visuals().text_color()
            };
            ui.label(
                egui::RichText::new(s.line(snap.now_ns))
                    .size(13.0)
                    .color(color),
            );
        }
        if let Some(f) = &snap.failed {
            ui.label(egui::RichText::new(format!("⚠ {f}")).size(13.0).color(RED));
        }
        if let Some(w) = snap.warnings.last() {
            ui.label(
                egui::RichText::new(format!("⚠ {w}"))
                    .size(13.0)
                    .color(Color32::from_rgb(255, 176, 0)),
            );
        }
    });
    // A failed session shows no attitude: ATT FAIL, and why below.
    let estimate = snap.estimate.as_ref().filter(|_| snap.failed.is_none());
    let display = estimate.map_or_else(
        || {
            // No gyro yet: nothing to show but the cross.
            let mut d = Display::at(0.0, 0.0, 0.0);
            d.mode = glass_core::Mode::Failed;
            d.frame.failed = true;
            d.night = night;
            d
        },
        |est| Display::from_estimate(est, snap.gyro_age_secs(), night, snap.accel_now()),
    );
    let display = Display {
        nav: snap.nav(),
        // The accelerometer is not the attitude's: its G stays through ATT FAIL.
        load_g: snap.accel_now().map(|a| a.load_g),
        ..display
    };
    egui::CentralPanel::default()
        .frame(egui::Frame::NONE)
        .show(ui, |ui| {
            let rect = ui.available_rect_before_wrap();
            cockpit_ui(ui, &display);
            // A flag for every source that is lost or silent, top left of the director.
            let painter = ui.painter_at(rect);
            let mut y = rect.min.y + rect.height() * 0.12;
            for s in snap.sources.iter().filter(|s| s.is_down(snap.now_ns)) {
                let name = s.port.rsplit('/').next().unwrap_or(&s.port);
                let text = format!("{name} LOST");
                let font = FontId::new((rect.height() * 0.04).max(11.0), FontFamily::Proportional);
                let galley = painter.layout_no_wrap(text, font, RED);
                let r = Align2::LEFT_TOP.anchor_size(
                    egui::pos2(rect.min.x + 8.0, y),
                    galley.size() + Vec2::new(12.0, 6.0),
                );
                painter.rect_filled(r, 3.0, Color32::from_black_alpha(200));
                painter.rect_stroke(r, 3.0, Stroke::new(1.5, RED), egui::StrokeKind::Inside);
                painter.galley(r.min + Vec2::new(6.0, 3.0), galley, RED);
                y += r.height() + 4.0;
            }
        });
    (toggle_night, toggle_full)
}

struct LiveApp {
    shared: Arc<Mutex<LiveSnapshot>>,
    night: bool,
    fullscreen: bool,
    quit_at: Option<Instant>,
    clock: crate::sensor::port::Clock,
    pairing_code: Option<String>,
}

/// `PAIR 123456`, small, in the top right corner: what the tablet's page asks for before it
/// lets the pilot change the box.
fn pairing_label(ctx: &egui::Context, code: &str) {
    let painter = ctx.layer_painter(egui::LayerId::new(
        egui::Order::Foreground,
        egui::Id::unique("live-pairing-code"),
    ));
    let rect = ctx.content_rect();
    let color = Color32::from_gray(220);
    let galley = painter.layout_no_wrap(
        format!("PAIR {code}"),
        FontId::new(13.0, FontFamily::Monospace),
        color,
    );
    let r = Align2::RIGHT_TOP.anchor_size(
        egui::pos2(rect.max.x - 6.0, rect.min.y + 6.0),
        galley.size() + Vec2::new(10.0, 4.0),
    );
    painter.rect_filled(r, 3.0, Color32::from_black_alpha(170));
    painter.galley(r.min + Vec2::new(5.0, 2.0), galley, color);
}

impl eframe::App for LiveApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let mut snap = self
            .shared
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone();
        // Age what the session last said by the clock, not by its own word: a session that
        // stopped publishing must not leave the horizon frozen looking valid.
        snap.now_ns = self.clock.now_ns();
        let ctx = ui.ctx().clone();
        let (night, full) = live_ui(ui, &snap, self.night, self.fullscreen);
        if let Some(code) = &self.pairing_code {
            pairing_label(&ctx, code);
        }
        if night {
            self.night = !self.night;
        }
        if full {
            self.fullscreen = !self.fullscreen;
            ctx.send_viewport_cmd(egui::ViewportCommand::Fullscreen(self.fullscreen));
        }
        ctx.request_repaint_after(Duration::from_millis(50));
        if self.quit_at.is_some_and(|t| Instant::now() >= t) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// Opens the live window until it is closed.
///
/// # Errors
/// [`WindowError::NoDisplay`] without a display server.
pub fn run_live_window(
    shared: Arc<Mutex<LiveSnapshot>>,
    clock: crate::sensor::port::Clock,
    opts: &LiveWindowOptions,
) -> Result<(), WindowError> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("glass-ahrs — live")
            .with_inner_size([1024.0, 700.0])
            .with_min_inner_size([320.0, 240.0])
            .with_fullscreen(opts.fullscreen),
        dithering: false,
        ..Default::default()
    };
    let opts2 = opts.clone();
    let result = eframe::run_native(
        "glass-ahrs-live",
        native,
        Box::new(move |cc| {
            apply_style(&cc.egui_ctx);
            if let Some(rs) = cc.wgpu_render_state.as_ref() {
                register_pipelines(&mut rs.renderer.write(), &rs.device, rs.target_format);
            }
            Ok(Box::new(LiveApp {
                shared,
                night: opts2.night,
                fullscreen: opts2.fullscreen,
                quit_at: opts2.quit_after_secs.and_then(|s| {
                    Instant::now().checked_add(Duration::try_from_secs_f64(s.max(0.0)).ok()?)
                }),
                clock,
                pairing_code: opts2.pairing_code.clone(),
            }))
        }),
    );
    super::app::window_result(result)
}
