//! What the charts (`allan`, `gnss dop`, `characterize`) share: the page with its title,
//! and log-log axes (decades and their 2…9 subdivisions, decade labels and the frame),
//! drawn with egui's painter.

use egui::{Align2, Color32, FontFamily, FontId, Pos2, Rect, Stroke, Vec2};

/// The charts' text and frame colour.
pub const TEXT: Color32 = Color32::from_gray(30);

/// A chart's page over `full`: white, `title` centred at the top in `title_size` points.
/// The plot rectangle, `near` (left, top) and `far` (right, bottom) points in from the
/// page's edges.
#[must_use]
pub fn page(
    painter: &egui::Painter,
    full: Rect,
    (title, title_size): (&str, f32),
    near: Vec2,
    far: Vec2,
) -> Rect {
    painter.rect_filled(full, 0.0, Color32::WHITE);
    painter.text(
        Pos2::new(full.center().x, full.min.y + 26.0),
        Align2::CENTER_CENTER,
        title,
        FontId::new(title_size, FontFamily::Proportional),
        TEXT,
    );
    Rect::from_min_max(full.min + near, full.max - far)
}

/// A plot rectangle spanning decades `x.0..=x.1` and `y.0..=y.1` (powers of ten).
#[derive(Clone, Copy, Debug)]
pub struct LogAxes {
    /// Where the data go, points.
    pub plot: Rect,
    /// First and last decade of x.
    pub x: (i32, i32),
    /// First and last decade of y.
    pub y: (i32, i32),
}

/// `0.01`, `0.1`, `1`, `10` … and `1e-5`, `1e5` beyond four decades.
#[must_use]
pub fn decade_label(k: i32) -> String {
    if (-4..=4).contains(&k) {
        let v = 10f64.powi(k);
        if k < 0 {
            format!("{v:.*}", k.unsigned_abs() as usize)
        } else {
            format!("{v:.0}")
        }
    } else {
        format!("1e{k}")
    }
}

impl LogAxes {
    /// Screen x of a value.
    #[must_use]
    pub fn x_of(&self, v: f64) -> f32 {
        let f = (v.log10() - f64::from(self.x.0)) / f64::from(self.x.1 - self.x.0);
        self.plot.min.x + self.plot.width() * f as f32
    }

    /// Screen y of a value.
    #[must_use]
    pub fn y_of(&self, v: f64) -> f32 {
        let f = (v.log10() - f64::from(self.y.0)) / f64::from(self.y.1 - self.y.0);
        self.plot.max.y - self.plot.height() * f as f32
    }

    /// The grid, the decade labels and the frame.
    pub fn draw(&self, painter: &egui::Painter, font: &FontId, text: Color32) {
        let p = self.plot;
        for k in self.x.0..=self.x.1 {
            for sub in 1..10 {
                if k == self.x.1 && sub > 1 {
                    break;
                }
                let x = self.x_of(10f64.powi(k) * f64::from(sub));
                let c = if sub == 1 { 200 } else { 235 };
                painter.line_segment(
                    [Pos2::new(x, p.min.y), Pos2::new(x, p.max.y)],
                    Stroke::new(1.0, Color32::from_gray(c)),
                );
            }
            painter.text(
                Pos2::new(self.x_of(10f64.powi(k)), p.max.y + 6.0),
                Align2::CENTER_TOP,
                decade_label(k),
                font.clone(),
                text,
            );
        }
        for k in self.y.0..=self.y.1 {
            for sub in 1..10 {
                if k == self.y.1 && sub > 1 {
                    break;
                }
                let y = self.y_of(10f64.powi(k) * f64::from(sub));
                let c = if sub == 1 { 200 } else { 235 };
                painter.line_segment(
                    [Pos2::new(p.min.x, y), Pos2::new(p.max.x, y)],
                    Stroke::new(1.0, Color32::from_gray(c)),
                );
            }
            painter.text(
                Pos2::new(p.min.x - 8.0, self.y_of(10f64.powi(k))),
                Align2::RIGHT_CENTER,
                decade_label(k),
                font.clone(),
                text,
            );
        }
        painter.rect_stroke(p, 0.0, Stroke::new(1.5, text), egui::StrokeKind::Middle);
    }
}
