//! egui: the cockpit screen (director, tape, flags, numbers) drawn by [`cockpit_ui`] over the
//! wgpu pipelines of [`crate::render`], the headless host ([`headless`]) that draws the same
//! UI into an offscreen texture, and the charts ([`allan_chart`], [`dop_chart`]) drawn the
//! same way. The windows that host the cockpit are the application's.
//!
//! The UI reads a [`Display`] each frame (immediate mode); it never waits on the fusion.

pub mod allan_chart;
pub mod dop_chart;
pub mod fit_chart;
pub mod gmeter;
pub mod headless;
pub mod nav;
pub mod plot;
pub mod replay;

use crate::render::{self, Frame, Pipelines};
use egui::{Align2, Color32, FontFamily, FontId, Pos2, Rect, Shape, Stroke, Vec2};
use glass_core::{AccelReading, Estimate, Mode};
use std::sync::Arc;

/// Without a gyro sample for this long the attitude is stale: ATT FAIL, s.
pub const STALE_SECS: f64 = 0.3;

/// Everything the pilot sees, for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Display {
    /// Attitude and the flags the pipelines draw.
    pub frame: Frame,
    /// Filter mode.
    pub mode: Mode,
    /// Seconds without GPS aiding (coasting).
    pub coast_secs: f64,
    /// The filter's 1σ `[yaw, pitch, roll]`, degrees.
    pub sigma_deg: [f32; 3],
    /// Axes `[yaw, pitch, roll]` GPS aids now (a heading source aids yaw alone).
    pub aided: [bool; 3],
    /// Night palette for the text and controls.
    pub night: bool,
    /// The GPS's ground speed, altitude, vertical speed and track ([`nav::Nav`]).
    pub nav: nav::Nav,
    /// The heading's rate, °/s (positive right), for the turn-rate trend; `None`: none.
    pub heading_rate_dps: Option<f32>,
    /// The load factor from the accelerometer, g ([`gmeter`]); `None`: no fresh sample.
    pub load_g: Option<f32>,
}

impl Display {
    /// The display for an estimate whose newest gyro sample is `age_secs` old, with the
    /// accelerometer's fresh reading (slip and load factor) when there is one. ATT FAIL when
    /// the filter failed, the data is stale or anything is non-finite: the horizon never
    /// freezes looking valid.
    #[must_use]
    pub fn from_estimate(
        est: &Estimate,
        age_secs: f64,
        night: bool,
        accel: Option<AccelReading>,
    ) -> Self {
        let slip = accel.map(|a| a.slip);
        let a = est.attitude;
        let finite = a.is_finite() && est.sigma_rad.iter().all(|s| s.is_finite());
        // A NaN age is stale too.
        let fresh = age_secs <= STALE_SECS;
        let failed = est.mode == Mode::Failed || !fresh || !finite;
        Self {
            frame: Frame {
                yaw_rad: a.yaw_rad as f32,
                pitch_rad: a.pitch_rad as f32,
                roll_rad: a.roll_rad as f32,
                slip,
                failed,
                brightness: if night { 0.45 } else { 1.0 },
            },
            mode: if failed { Mode::Failed } else { est.mode },
            coast_secs: est.coast_secs,
            sigma_deg: est.sigma_rad.map(|s| s.to_degrees() as f32),
            aided: est.aided,
            night,
            nav: nav::Nav::default(),
            heading_rate_dps: est
                .heading_rate_rad_per_sec
                .map(|r| r.to_degrees() as f32)
                .filter(|r| r.is_finite()),
            load_g: accel.map(|a| a.load_g).filter(|g| g.is_finite()),
        }
    }

    /// This display, or ATT FAIL when any value is not finite (an attitude, the slip, a
    /// σ, the coasting time): nothing non-finite reaches the screen looking valid.
    #[must_use]
    pub fn checked(&self) -> Self {
        let f = &self.frame;
        let finite = [f.yaw_rad, f.pitch_rad, f.roll_rad]
            .iter()
            .chain(self.sigma_deg.iter())
            .chain(f.slip.iter())
            .all(|x| x.is_finite())
            && self.coast_secs.is_finite()
            && f.brightness.is_finite();
        if finite {
            return *self;
        }
        let mut d = *self;
        d.frame.failed = true;
        d.mode = Mode::Failed;
        if !f.brightness.is_finite() {
            d.frame.brightness = 1.0;
        }
        for x in [
            &mut d.frame.yaw_rad,
            &mut d.frame.pitch_rad,
            &mut d.frame.roll_rad,
        ] {
            if !x.is_finite() {
                *x = 0.0;
            }
        }
        d.frame.slip = d.frame.slip.filter(|s| s.is_finite());
        d
    }

    /// A valid display at the given attitude (degrees), for `render` and tests.
    #[must_use]
    pub fn at(yaw_deg: f32, pitch_deg: f32, roll_deg: f32) -> Self {
        Self {
            frame: Frame {
                yaw_rad: yaw_deg.to_radians(),
                pitch_rad: pitch_deg.to_radians(),
                roll_rad: roll_deg.to_radians(),
                ..Frame::level()
            },
            mode: Mode::Aided,
            coast_secs: 0.0,
            sigma_deg: [0.1; 3],
            aided: [true; 3],
            night: false,
            nav: nav::Nav::default(),
            heading_rate_dps: None,
            load_g: None,
        }
    }
}

/// The B612 fonts shipped in `assets/fonts` (SIL Open Font License; see
/// `assets/fonts/COPYRIGHT-B612.txt`), for every text on the screen.
pub fn install_fonts(ctx: &egui::Context) {
    let mut fonts = egui::FontDefinitions::empty();
    fonts.font_data.insert(
        "B612".to_owned(),
        Arc::new(egui::FontData::from_static(include_bytes!(
            "../../../../assets/fonts/B612-Bold.otf"
        ))),
    );
    fonts.font_data.insert(
        "B612 Mono".to_owned(),
        Arc::new(egui::FontData::from_static(include_bytes!(
            "../../../../assets/fonts/B612Mono-Bold.otf"
        ))),
    );
    fonts
        .families
        .insert(FontFamily::Proportional, vec!["B612".to_owned()]);
    fonts
        .families
        .insert(FontFamily::Monospace, vec!["B612 Mono".to_owned()]);
    ctx.set_fonts(fonts);
}

/// The egui paint callback that runs the pipelines for the director (and prepares the
/// tape's uniforms too: egui calls every `prepare` before any `paint`).
struct DirectorCallback {
    frame: Frame,
    adi: Rect,
    tape: Rect,
}

struct TapeCallback;

fn to_px(r: Rect, ppp: f32) -> [f32; 4] {
    [
        (r.min.x * ppp).round(),
        (r.min.y * ppp).round(),
        (r.width() * ppp).round(),
        (r.height() * ppp).round(),
    ]
}

impl egui_wgpu::CallbackTrait for DirectorCallback {
    fn prepare(
        &self,
        _device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(p) = resources.get::<Pipelines>() {
            let ppp = screen.pixels_per_point;
            p.prepare(
                queue,
                &self.frame,
                to_px(self.adi, ppp),
                to_px(self.tape, ppp),
            );
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(p) = resources.get::<Pipelines>() {
            p.paint_attitude(pass);
        }
    }
}

impl egui_wgpu::CallbackTrait for TapeCallback {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(p) = resources.get::<Pipelines>() {
            p.paint_heading(pass);
        }
    }
}

/// Registers the pipelines with an egui wgpu renderer (once, at start-up).
pub fn register_pipelines(
    renderer: &mut egui_wgpu::Renderer,
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
) {
    renderer
        .callback_resources
        .insert(Pipelines::new(device, format));
}

/// Touch-sized controls and B612 everywhere (window, page and snapshots alike).
pub fn apply_style(ctx: &egui::Context) {
    install_fonts(ctx);
    // Dark whatever the system prefers (a browser in a light theme, too): every host draws
    // the same screen.
    ctx.set_theme(egui::Theme::Dark);
    ctx.set_visuals(egui::Visuals::dark());
    let mut style = (*ctx.global_style()).clone();
    style.spacing.interact_size = egui::vec2(56.0, 44.0);
    style.spacing.button_padding = egui::vec2(14.0, 10.0);
    for font in style.text_styles.values_mut() {
        font.size = font.size.max(18.0);
    }
    ctx.set_global_style(style);
}

const AMBER: Color32 = Color32::from_rgb(255, 176, 0);
const RED: Color32 = Color32::from_rgb(235, 20, 20);

fn dim(c: Color32, d: &Display) -> Color32 {
    if d.night { c.gamma_multiply(0.55) } else { c }
}

/// Screen point (points) of a world direction with elevation `el` and lateral angle `lat`
/// (degrees) from the heading plane, if it is in front of the aircraft.
fn project(d: &Display, adi: Rect, el_deg: f32, lat_deg: f32) -> Option<Pos2> {
    let f = &d.frame;
    let (se, ce) = el_deg.to_radians().sin_cos();
    let (sl, cl) = lat_deg.to_radians().sin_cos();
    let (sy, cy) = f.yaw_rad.sin_cos();
    let heading = glam::Vec3::new(cy, sy, 0.0);
    let across = glam::Vec3::new(-sy, cy, 0.0);
    let up = glam::Vec3::new(0.0, 0.0, -1.0);
    let world = (heading * cl + across * sl) * ce + up * se;
    let body = f.nav_from_body().transpose() * world;
    if body.x < 0.2 {
        return None;
    }
    // The shader's gnomonic view: focal length k·180/π.
    let f = render::pixels_per_degree(adi.height()).to_degrees();
    let x = body.y / body.x * f;
    let y = body.z / body.x * f;
    let p = adi.center() + Vec2::new(x, y);
    adi.shrink(4.0).contains(p).then_some(p)
}

fn pitch_labels(ui: &egui::Ui, d: &Display, adi: Rect) {
    let painter = ui.painter_at(adi);
    let font = FontId::new((adi.height() * 0.034).max(9.0), FontFamily::Proportional);
    for n in (-80i32..=80).step_by(10).filter(|n| *n != 0) {
        let el = n as f32;
        // Along the rung (left end to right end), so the numbers turn with the horizon
        // and read upright whenever the horizon does.
        let (Some(l), Some(r)) = (project(d, adi, el, -5.0), project(d, adi, el, 5.0)) else {
            continue;
        };
        let dir = r - l;
        let angle = dir.y.atan2(dir.x);
        for side in [-1.0f32, 1.0] {
            let Some(at) = project(d, adi, el, side * 7.5) else {
                continue;
            };
            let galley = painter.layout_no_wrap(
                format!("{}", n.abs()),
                font.clone(),
                dim(Color32::WHITE, d),
            );
            let shape = egui::epaint::TextShape::new(at, galley, Color32::WHITE)
                .with_angle_and_anchor(angle, Align2::CENTER_CENTER);
            painter.add(shape);
        }
    }
}

/// Tape label for a heading in whole tens of degrees: N, E, S, W or two digits.
#[must_use]
pub fn heading_label(deg: i32) -> String {
    match deg.rem_euclid(360) {
        0 => "N".to_owned(),
        90 => "E".to_owned(),
        180 => "S".to_owned(),
        270 => "W".to_owned(),
        h => format!("{:02}", h / 10),
    }
}

/// The numeric heading box's text: three digits from 001 to 360, as headings run in
/// aviation (north is 360, never 000).
#[must_use]
pub fn heading_box(yaw_deg: f32) -> String {
    let h = (yaw_deg.round() as i32).rem_euclid(360);
    format!("{:03}", if h == 0 { 360 } else { h })
}

fn tape_labels(ui: &egui::Ui, d: &Display, tape: Rect) {
    let painter = ui.painter_at(tape);
    let yaw = d.frame.yaw_rad.to_degrees();
    let px_per_deg = tape.width() / render::TAPE_SPAN_DEG;
    let font = FontId::new((tape.height() * 0.34).max(9.0), FontFamily::Proportional);
    let first = ((yaw - render::TAPE_SPAN_DEG / 2.0) / 10.0).floor() as i32 * 10;
    for h in (first..=first + render::TAPE_SPAN_DEG as i32 + 10).step_by(10) {
        let x = tape.center().x + (h as f32 - yaw) * px_per_deg;
        let galley = painter.layout_no_wrap(heading_label(h), font.clone(), dim(Color32::WHITE, d));
        let at = Align2::CENTER_CENTER.anchor_size(
            Pos2::new(x, tape.min.y + tape.height() * 0.42),
            galley.size(),
        );
        // A label the tape's ends would cut is left out.
        if tape.contains_rect(at) {
            painter.galley(at.min, galley, Color32::WHITE);
        }
    }
    // The numeric box over the lubber line.
    let box_font = FontId::new((tape.height() * 0.46).max(10.0), FontFamily::Monospace);
    let text = heading_box(yaw);
    let galley = painter.layout_no_wrap(text, box_font, dim(Color32::WHITE, d));
    let r = Rect::from_center_size(
        Pos2::new(tape.center().x, tape.min.y + tape.height() * 0.42),
        galley.size() + Vec2::new(10.0, 4.0),
    );
    painter.rect_filled(r, 2.0, Color32::BLACK);
    painter.rect_stroke(
        r,
        2.0,
        Stroke::new(1.5, dim(Color32::WHITE, d)),
        egui::StrokeKind::Inside,
    );
    painter.galley(r.min + Vec2::new(5.0, 2.0), galley, Color32::WHITE);
}

/// Seconds ahead the turn-rate trend shows, and the standard rate, °/s: its marks sit at
/// 18° either side of the lubber line.
pub const TREND_SECS: f32 = 6.0;
/// A standard-rate turn, °/s (two minutes for 360°).
pub const STANDARD_RATE_DPS: f32 = 3.0;

/// Where the turn-rate trend ends, ° from the lubber line: the heading [`TREND_SECS`]
/// ahead at the present rate, held within the tape (6° short of its ends); `None` without a
/// rate.
#[must_use]
pub fn trend_deg(d: &Display) -> Option<f32> {
    let half = render::TAPE_SPAN_DEG / 2.0 - 6.0;
    d.heading_rate_dps
        .filter(|r| r.is_finite())
        .map(|r| (r * TREND_SECS).clamp(-half, half))
}

/// The standard-rate marks on the heading tape's top edge and the magenta trend bar from
/// the lubber line to the heading six seconds ahead.
fn turn_rate(ui: &egui::Ui, d: &Display, tape: Rect) {
    let painter = ui.painter_at(tape);
    let px_per_deg = tape.width() / render::TAPE_SPAN_DEG;
    let s = (tape.height() * 0.14).max(3.0);
    let top = tape.min.y + 1.0;
    for side in [-1.0f32, 1.0] {
        let x = tape.center().x + side * STANDARD_RATE_DPS * TREND_SECS * px_per_deg;
        painter.add(egui::Shape::convex_polygon(
            vec![
                Pos2::new(x - s, top),
                Pos2::new(x + s, top),
                Pos2::new(x, top + s * 1.4),
            ],
            dim(Color32::WHITE, d),
            Stroke::NONE,
        ));
    }
    if let Some(deg) = trend_deg(d) {
        let x0 = tape.center().x;
        let x1 = x0 + deg * px_per_deg;
        let bar = Rect::from_two_pos(Pos2::new(x0, top), Pos2::new(x1, top + s * 0.7));
        painter.rect_filled(bar, 0.0, dim(Color32::from_rgb(255, 64, 255), d));
    }
}

fn flag(painter: &egui::Painter, pos: Pos2, anchor: Align2, text: &str, color: Color32, size: f32) {
    let font = FontId::new(size, FontFamily::Proportional);
    let galley = painter.layout_no_wrap(text.to_owned(), font, color);
    let r = anchor.anchor_size(pos, galley.size() + Vec2::new(12.0, 6.0));
    painter.rect_filled(r, 3.0, Color32::from_black_alpha(200));
    painter.rect_stroke(r, 3.0, Stroke::new(1.5, color), egui::StrokeKind::Inside);
    painter.galley(r.min + Vec2::new(6.0, 3.0), galley, color);
}

/// Minutes and seconds, `m:ss`.
#[must_use]
pub fn mm_ss(secs: f64) -> String {
    let s = secs.max(0.0).floor() as u64;
    format!("{}:{:02}", s / 60, s % 60)
}

fn flags(ui: &egui::Ui, d: &Display, adi: Rect) {
    let painter = ui.painter_at(adi);
    let size = (adi.height() * 0.045).max(10.0);
    // Caution flags low in the director, clear of the roll scale and the aircraft symbol.
    let top = adi.min + Vec2::new(adi.width() * 0.5, adi.height() * 0.86);
    match d.mode {
        Mode::Failed => {
            flag(
                &painter,
                adi.center() - Vec2::new(0.0, adi.height() * 0.16),
                Align2::CENTER_CENTER,
                "ATT FAIL",
                dim(RED, d),
                size * 1.3,
            );
        }
        Mode::Aligning => flag(
            &painter,
            top,
            Align2::CENTER_CENTER,
            "ALIGNING",
            dim(AMBER, d),
            size,
        ),
        Mode::Coasting => {
            // The 1σ of the axes that coast; with a heading or baseline source some axes
            // stay aided, and the flag says so.
            let sigma = (0..3)
                .filter(|i| !d.aided[*i])
                .map(|i| d.sigma_deg[i])
                .fold(0.0f32, f32::max);
            let what = if d.aided.iter().any(|a| *a) {
                "GPS ATT PARTIAL"
            } else {
                "GPS ATT LOST"
            };
            let text = format!("{what} {}  ±{:.1}°", mm_ss(d.coast_secs), sigma);
            flag(
                &painter,
                top,
                Align2::CENTER_CENTER,
                &text,
                dim(AMBER, d),
                size,
            );
        }
        Mode::Aided => {}
    }
}

/// The mode as a status line says it: `AIDED`, and with adaptive noise the factor the
/// filter has put on the gyro's noise (`AIDED  gyro noise ×6.7`) when it is not 1.
#[must_use]
pub fn mode_label(est: &Estimate) -> String {
    let mode = est.mode.as_str().to_uppercase();
    match noise_note(est.noise_scale) {
        Some(note) => format!("{mode}  {note}"),
        None => mode,
    }
}

/// `gyro noise ×6.7` for an adaptive noise factor that is not 1 (within 5 %); `None`
/// otherwise. The status lines of the windows and of the page say it.
#[must_use]
pub fn noise_note(noise_scale: Option<f64>) -> Option<String> {
    match noise_scale {
        Some(k) if k.is_finite() && (k - 1.0).abs() >= 0.05 => Some(format!("gyro noise ×{k:.1}")),
        _ => None,
    }
}

/// Draws the cockpit screen into `ui`'s whole available rect: heading tape on top, the
/// attitude director below, numbers and flags over them. A display with any non-finite
/// value is drawn as ATT FAIL ([`Display::checked`]), whoever made it.
pub fn cockpit_ui(ui: &mut egui::Ui, d: &Display) {
    let checked = d.checked();
    let d = &checked;
    let rect = ui.available_rect_before_wrap();
    let tape_h = (rect.height() * 0.10).round();
    let tape = Rect::from_min_size(rect.min, Vec2::new(rect.width(), tape_h));
    let adi = Rect::from_min_max(Pos2::new(rect.min.x, rect.min.y + tape_h), rect.max);
    ui.allocate_rect(rect, egui::Sense::hover());
    let painter = ui.painter();
    painter.add(Shape::Callback(egui_wgpu::Callback::new_paint_callback(
        adi,
        DirectorCallback {
            frame: d.frame,
            adi,
            tape,
        },
    )));
    painter.add(Shape::Callback(egui_wgpu::Callback::new_paint_callback(
        tape,
        TapeCallback,
    )));
    if !d.frame.failed {
        pitch_labels(ui, d, adi);
        tape_labels(ui, d, tape);
    }
    if !d.frame.failed {
        turn_rate(ui, d, tape);
    }
    // GPS numbers are not the attitude's: they stay through ATT FAIL (dashes when stale),
    // and nor is the accelerometer's load factor.
    nav::draw(ui, d, adi, tape);
    gmeter::draw(ui, d, adi, nav::tape_rects(adi).0);
    flags(ui, d, adi);
}

#[cfg(test)]
mod tests {
    use super::{Display, heading_box, trend_deg};

    #[test]
    fn the_trend_is_six_seconds_of_turn_and_stays_on_the_tape() {
        let at = |rate: Option<f32>| {
            trend_deg(&Display {
                heading_rate_dps: rate,
                ..Display::at(0.0, 0.0, 0.0)
            })
        };
        assert_eq!(at(Some(3.0)), Some(18.0), "standard rate: the marks");
        assert_eq!(at(Some(-1.5)), Some(-9.0));
        assert_eq!(
            at(Some(20.0)),
            Some(24.0),
            "held 6° short of the tape's end"
        );
        assert_eq!(at(None), None);
        assert_eq!(at(Some(f32::NAN)), None);
    }

    #[test]
    fn headings_run_from_001_to_360() {
        for (yaw, text) in [
            (0.0, "360"),
            (0.4, "360"),
            (359.6, "360"),
            (-0.3, "360"),
            (0.6, "001"),
            (359.4, "359"),
            (90.0, "090"),
        ] {
            assert_eq!(heading_box(yaw), text, "{yaw}");
        }
    }
}
