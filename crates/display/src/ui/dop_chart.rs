//! The chart of the carrier-phase accuracy study (`glass-ahrs gnss dop`, like the paper's
//! Fig. 5): attitude 1σ against baseline length, log-log.

use egui::{Align2, Color32, FontFamily, FontId, Pos2, Shape, Stroke, Vec2};

/// One baseline length of the study, degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DopRow {
    /// Baseline length, m.
    pub length_m: f64,
    /// Known line bias: `[yaw, pitch, roll]` 1σ, °.
    pub known_deg: [f64; 3],
    /// Unknown line bias: `[yaw, pitch, roll]` 1σ, °.
    pub unknown_deg: [f64; 3],
}

/// The study as a log-log chart (egui), like the paper's Fig. 5.
#[allow(clippy::too_many_lines, reason = "one drawing, read top to bottom")]
pub fn chart_ui(ui: &egui::Ui, rows: &[DopRow]) {
    let full = ui.max_rect();
    let painter = ui.painter();
    let plot = super::plot::page(
        painter,
        full,
        (
            "Attitude 1σ against baseline length (5 mm phase noise, 6 satellites)",
            19.0,
        ),
        Vec2::new(90.0, 56.0),
        Vec2::new(30.0, 70.0),
    );
    let text = super::plot::TEXT;
    let font = FontId::new(14.0, FontFamily::Proportional);
    let axes = super::plot::LogAxes {
        plot,
        x: (-1, 1),
        y: (-3, 1),
    };
    let (x_of, y_of) = (|v| axes.x_of(v), |v: f64| axes.y_of(v.max(1e-3)));
    axes.draw(painter, &font, text);
    let y = y_of(0.25);
    painter.line_segment(
        [Pos2::new(plot.min.x, y), Pos2::new(plot.max.x, y)],
        Stroke::new(1.0, Color32::from_gray(120)),
    );
    painter.text(
        Pos2::new(plot.min.x + 6.0, y - 2.0),
        Align2::LEFT_BOTTOM,
        "0.25°",
        font.clone(),
        Color32::from_gray(90),
    );
    painter.rect_stroke(plot, 0.0, Stroke::new(1.5, text), egui::StrokeKind::Middle);
    painter.text(
        Pos2::new(plot.center().x, full.max.y - 22.0),
        Align2::CENTER_CENTER,
        "baseline length (m)",
        FontId::new(16.0, FontFamily::Proportional),
        text,
    );
    painter.text(
        Pos2::new(full.min.x + 8.0, plot.min.y - 18.0),
        Align2::LEFT_CENTER,
        "1σ (°)",
        FontId::new(16.0, FontFamily::Proportional),
        text,
    );
    let colors = [
        Color32::from_rgb(31, 119, 180),
        Color32::from_rgb(44, 160, 44),
        Color32::from_rgb(214, 39, 40),
    ];
    let names = ["yaw", "pitch", "roll"];
    let clip = painter.with_clip_rect(plot);
    for axis in 0..3 {
        for (alg, dashed) in [(0usize, false), (1, true)] {
            let pts: Vec<Pos2> = rows
                .iter()
                .map(|r| {
                    let s = if alg == 0 { r.known_deg } else { r.unknown_deg };
                    Pos2::new(x_of(r.length_m), y_of(s[axis]))
                })
                .collect();
            let stroke = Stroke::new(2.0, colors[axis]);
            if dashed {
                clip.extend(Shape::dashed_line(&pts, stroke, 8.0, 5.0));
            } else {
                clip.add(Shape::line(pts.clone(), stroke));
            }
            for p in pts {
                clip.circle_filled(p, 3.0, colors[axis]);
            }
        }
        painter.text(
            Pos2::new(plot.max.x - 12.0, plot.min.y + 12.0 + 20.0 * axis as f32),
            Align2::RIGHT_TOP,
            format!("{}: solid known line bias, dashed unknown", names[axis]),
            font.clone(),
            colors[axis],
        );
    }
}
