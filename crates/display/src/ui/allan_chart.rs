//! The Allan-deviation chart (like the paper's Figs. 1 and 4): log-log, one curve per axis
//! with its 68 % confidence band and the fitted model dashed, drawn with egui's painter by
//! the headless renderer and written as a PNG.

use super::headless::Headless;
use super::plot::LogAxes;
use crate::render::offscreen::GpuError;
use egui::{Align2, Color32, FontFamily, FontId, Pos2, Shape, Stroke, Vec2};
use glass_core::allan::{Fit, Point, model_adev};

/// One curve of the chart.
pub struct Curve<'a> {
    /// Legend name (`p`, `q`, `r`).
    pub name: &'a str,
    /// The measured curve.
    pub points: &'a [Point],
    /// Its fit.
    pub fit: &'a Fit,
}

const COLORS: [Color32; 3] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
];

/// Draws the chart into `ui`'s whole rectangle.
#[allow(clippy::too_many_lines, reason = "one drawing, read top to bottom")]
pub fn chart_ui(ui: &egui::Ui, title: &str, unit: &str, curves: &[Curve<'_>]) {
    let full = ui.max_rect();
    let painter = ui.painter();
    let plot = super::plot::page(
        painter,
        full,
        (title, 20.0),
        Vec2::new(96.0, 56.0),
        Vec2::new(32.0, 72.0),
    );
    let text = super::plot::TEXT;
    let all = curves.iter().flat_map(|c| c.points.iter());
    let (mut t0, mut t1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in all {
        t0 = t0.min(p.tau_s);
        t1 = t1.max(p.tau_s);
        y0 = y0.min(p.ci[0].max(p.adev * 0.2));
        y1 = y1.max(p.ci[1].min(p.adev * 5.0));
    }
    if !(t0.is_finite() && t1.is_finite() && y0 > 0.0 && y1 > 0.0) {
        return;
    }
    let (dx0, dx1) = (
        t0.log10().floor() as i32,
        t1.log10().ceil().max(t0.log10().floor() + 1.0) as i32,
    );
    let (dy0, dy1) = (
        y0.log10().floor() as i32,
        y1.log10().ceil().max(y0.log10().floor() + 1.0) as i32,
    );
    let axes = LogAxes {
        plot,
        x: (dx0, dx1),
        y: (dy0, dy1),
    };
    let (x_of, y_of) = (|v| axes.x_of(v), |v| axes.y_of(v));
    let small = FontId::new(14.0, FontFamily::Proportional);
    axes.draw(painter, &small, text);
    painter.text(
        Pos2::new(plot.center().x, full.max.y - 22.0),
        Align2::CENTER_CENTER,
        "averaging time τ (s)",
        FontId::new(16.0, FontFamily::Proportional),
        text,
    );
    let galley = painter.layout_no_wrap(
        format!("Allan deviation σ(τ) ({unit})"),
        FontId::new(16.0, FontFamily::Proportional),
        text,
    );
    let size = galley.size();
    painter.add(
        egui::epaint::TextShape::new(
            Pos2::new(full.min.x + 14.0, plot.center().y + size.x / 2.0),
            galley,
            text,
        )
        .with_angle(-std::f32::consts::FRAC_PI_2),
    );
    let clip = painter.with_clip_rect(plot);
    for (i, c) in curves.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let band = Color32::from_rgba_unmultiplied(color.r(), color.g(), color.b(), 45);
        for w in c.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            clip.add(Shape::convex_polygon(
                vec![
                    Pos2::new(x_of(a.tau_s), y_of(a.ci[0])),
                    Pos2::new(x_of(b.tau_s), y_of(b.ci[0])),
                    Pos2::new(x_of(b.tau_s), y_of(b.ci[1])),
                    Pos2::new(x_of(a.tau_s), y_of(a.ci[1])),
                ],
                band,
                Stroke::NONE,
            ));
        }
        let line: Vec<Pos2> = c
            .points
            .iter()
            .map(|p| Pos2::new(x_of(p.tau_s), y_of(p.adev)))
            .collect();
        clip.add(Shape::line(line.clone(), Stroke::new(2.0, color)));
        for p in line {
            clip.circle_filled(p, 3.0, color);
        }
        // The fitted model, dashed, over the measured τ range.
        let n = 120;
        let model: Vec<Pos2> = (0..=n)
            .map(|j| {
                let f = f64::from(j) / f64::from(n);
                let tau = 10f64.powf(t0.log10() + f * (t1.log10() - t0.log10()));
                Pos2::new(x_of(tau), y_of(model_adev(c.fit, tau).max(1e-300)))
            })
            .collect();
        clip.extend(Shape::dashed_line(
            &model,
            Stroke::new(1.5, color),
            8.0,
            5.0,
        ));
    }
    // Legend with the fitted terms.
    let mut y = plot.min.y + 10.0;
    for (i, c) in curves.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let f = c.fit;
        let line = format!(
            "{}:  N = {:.3e} ±{:.1e}   B = {:.2e}   K = {:.2e} ±{:.1e}   ({})",
            c.name,
            f.arw.value,
            f.arw.pm95,
            f.bias_instability.value,
            f.rrw.value,
            f.rrw.pm95,
            f.bias_model
        );
        let galley = painter.layout_no_wrap(line, small.clone(), color);
        let r = Align2::RIGHT_TOP.anchor_size(Pos2::new(plot.max.x - 10.0, y), galley.size());
        painter.rect_filled(r.expand(3.0), 2.0, Color32::from_white_alpha(230));
        painter.galley(r.min, galley, color);
        y += 20.0;
    }
    painter.text(
        Pos2::new(plot.max.x - 10.0, y + 4.0),
        Align2::RIGHT_TOP,
        "band: 68 % interval; dashed: fitted model",
        small,
        Color32::from_gray(90),
    );
}

/// Renders the chart to PNG bytes, `width` × `height`.
///
/// # Errors
/// [`GpuError`] when no GPU adapter (not even Mesa's lavapipe) is there, or the frame
/// cannot be read back.
pub fn chart_png(
    title: &str,
    unit: &str,
    curves: &[Curve<'_>],
    (width, height): (u32, u32),
) -> Result<Vec<u8>, GpuError> {
    Headless::new()?.render_png(width, height, |ui| chart_ui(ui, title, unit, curves))
}
