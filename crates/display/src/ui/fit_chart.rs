//! The charts of `glass-ahrs characterize` (like the paper's Figs. 2 and 3): per gyro axis,
//! measured points as dots and the fitted line, linear axes. `thermal`: the bias against
//! the temperature through a warm-up; `rate-table`: the error against the table's rate.

use egui::{Align2, Color32, FontFamily, FontId, Pos2, Shape, Stroke, Vec2};

/// One axis of the chart.
pub struct Axis<'a> {
    /// Its legend (`p: +0.00325 °/s per °C`).
    pub legend: String,
    /// `(x, y)` points.
    pub points: &'a [(f64, f64)],
    /// The fitted line: `y = slope·(x − x_at) + y_at`.
    pub slope: f64,
    /// See `slope`.
    pub x_at: f64,
    /// See `slope`.
    pub y_at: f64,
}

/// The chart's words.
pub struct Labels<'a> {
    /// Title.
    pub title: &'a str,
    /// The x axis' label.
    pub x: &'a str,
    /// The y axis' label.
    pub y: &'a str,
}

const COLORS: [Color32; 3] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
];

/// Ticks at a round step covering `[lo, hi]`: the step, the first and the last.
fn ticks(lo: f64, hi: f64) -> (f64, f64, f64) {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    ((lo / step).floor() * step, (hi / step).ceil() * step, step)
}

/// Draws the chart into `ui`'s whole rectangle.
#[allow(clippy::too_many_lines, reason = "one drawing, read top to bottom")]
pub fn chart_ui(ui: &egui::Ui, labels: &Labels<'_>, axes: &[Axis<'_>]) {
    let full = ui.max_rect();
    let painter = ui.painter();
    let plot = super::plot::page(
        painter,
        full,
        (labels.title, 20.0),
        Vec2::new(96.0, 56.0),
        Vec2::new(32.0, 72.0),
    );
    let text = super::plot::TEXT;
    let font = FontId::new(14.0, FontFamily::Proportional);
    let all = axes.iter().flat_map(|a| a.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (t, b) in all {
        x0 = x0.min(*t);
        x1 = x1.max(*t);
        y0 = y0.min(*b);
        y1 = y1.max(*b);
    }
    if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
        return;
    }
    let (x0, x1, xs) = ticks(x0, x1);
    let (y0, y1, ys) = ticks(y0, y1);
    let x_of = |v: f64| plot.min.x + ((v - x0) / (x1 - x0)) as f32 * plot.width();
    let y_of = |v: f64| plot.max.y - ((v - y0) / (y1 - y0)) as f32 * plot.height();
    let grid = Stroke::new(1.0, Color32::from_gray(225));
    // Ticks to the step's decimals; a tick at −0 reads 0.
    let label = |v: f64, step: f64| {
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
        format!("{v:.decimals$}")
    };
    let mut v = x0;
    while v <= x1 + xs * 0.01 {
        let x = x_of(v);
        painter.line_segment([Pos2::new(x, plot.min.y), Pos2::new(x, plot.max.y)], grid);
        painter.text(
            Pos2::new(x, plot.max.y + 6.0),
            Align2::CENTER_TOP,
            label(v, xs),
            font.clone(),
            text,
        );
        v += xs;
    }
    let mut v = y0;
    while v <= y1 + ys * 0.01 {
        let y = y_of(v);
        painter.line_segment([Pos2::new(plot.min.x, y), Pos2::new(plot.max.x, y)], grid);
        painter.text(
            Pos2::new(plot.min.x - 6.0, y),
            Align2::RIGHT_CENTER,
            label(v, ys),
            font.clone(),
            text,
        );
        v += ys;
    }
    painter.rect_stroke(plot, 0.0, Stroke::new(1.5, text), egui::StrokeKind::Middle);
    painter.text(
        Pos2::new(plot.center().x, full.max.y - 22.0),
        Align2::CENTER_CENTER,
        labels.x,
        FontId::new(16.0, FontFamily::Proportional),
        text,
    );
    painter.text(
        Pos2::new(full.min.x + 8.0, plot.min.y - 18.0),
        Align2::LEFT_CENTER,
        labels.y,
        FontId::new(16.0, FontFamily::Proportional),
        text,
    );
    let clip = painter.with_clip_rect(plot);
    for (i, a) in axes.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        // Few points (a rate table's plateaus) large; many (a warm-up's seconds) small.
        let radius = if a.points.len() < 200 { 4.0 } else { 1.5 };
        for (t, b) in a.points {
            clip.circle_filled(Pos2::new(x_of(*t), y_of(*b)), radius, color);
        }
        let line = [x0, x1].map(|t| Pos2::new(x_of(t), y_of(a.slope * (t - a.x_at) + a.y_at)));
        clip.extend(Shape::dashed_line(
            &line,
            Stroke::new(2.0, Color32::from_gray(40)),
            8.0,
            5.0,
        ));
        clip.add(Shape::line(line.to_vec(), Stroke::new(1.0, color)));
        painter.text(
            Pos2::new(plot.min.x + 12.0, plot.min.y + 12.0 + 20.0 * i as f32),
            Align2::LEFT_TOP,
            a.legend.clone(),
            font.clone(),
            color,
        );
    }
}
