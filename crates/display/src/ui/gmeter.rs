//! The G readout, under the ground-speed tape: the accelerometer's load factor (`G 1.0`)
//! and the lowest and highest it has shown since the pilot last reset them (`MAX 2.1`,
//! `MIN 0.8`). A click or a tap on the readout resets them, as the knob of a mechanical
//! G meter does.
//!
//! The extremes belong to the screen that shows them, not to the box: each window or page
//! keeps its own (in egui's memory) from the values it draws, so a pilot's reset on the
//! tablet leaves the desktop replay alone. They are taken at that screen's frame rate (the
//! window's or the page's), from the readings it is given: the latest sample at each frame,
//! not every sample of the sensor. Without a fresh reading the readout shows `G ---`, never
//! a stale number; the extremes stay until they are reset.

use super::Display;
use egui::{Align2, Color32, FontFamily, FontId, Pos2, Rect, Sense, Vec2};

/// The lowest and highest load factor shown since the last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GMeter {
    /// `(min, max)`, g; `None` since a reset with nothing shown yet.
    pub extremes: Option<(f32, f32)>,
}

impl GMeter {
    /// Takes the value shown now (`None` or not finite: nothing to take).
    pub fn update(&mut self, load_g: Option<f32>) {
        let Some(g) = load_g.filter(|g| g.is_finite()) else {
            return;
        };
        self.extremes = Some(match self.extremes {
            Some((lo, hi)) => (lo.min(g), hi.max(g)),
            None => (g, g),
        });
    }

    /// Forgets the extremes: they start again from the next value shown.
    pub fn reset(&mut self) {
        self.extremes = None;
    }
}

/// A load factor to one decimal, never `-0.0`.
fn tenths(g: f32) -> String {
    // Adding zero turns a −0 into +0.
    format!("{:.1}", (g * 10.0).round() / 10.0 + 0.0)
}

/// The readout's text: `G 1.0`, `G ---` without a fresh reading.
#[must_use]
pub fn load_text(load_g: Option<f32>) -> String {
    load_g
        .filter(|g| g.is_finite())
        .map_or_else(|| "G ---".to_owned(), |g| format!("G {}", tenths(g)))
}

/// The extremes' two lines: `MAX 2.1` and `MIN 0.8`, dashes after a reset.
#[must_use]
pub fn extremes_text(m: &GMeter) -> [String; 2] {
    match m.extremes {
        Some((lo, hi)) => [format!("MAX {}", tenths(hi)), format!("MIN {}", tenths(lo))],
        None => ["MAX ---".to_owned(), "MIN ---".to_owned()],
    }
}

/// The readout's area: under the ground-speed tape (`left`), in the director `adi`.
#[must_use]
pub fn rect(adi: Rect, left: Rect) -> Rect {
    let w = left.width();
    let h = text_size(adi, w) + 4.0 + 2.0 * small_size(adi, w) + 4.0;
    Rect::from_min_size(
        Pos2::new(left.min.x, left.max.y + 2.0),
        Vec2::new(left.width(), h),
    )
}

/// `G -1.3` and `MAX -1.3` within the tape's width `w` (a tall portrait screen has narrow
/// tapes).
fn text_size(adi: Rect, w: f32) -> f32 {
    (adi.height() * 0.045).min(w / 3.8).max(10.0)
}

fn small_size(adi: Rect, w: f32) -> f32 {
    (adi.height() * 0.034).min(w / 5.0).max(8.0)
}

fn id() -> egui::Id {
    egui::Id::unique("glass-g-meter")
}

/// Forgets the extremes kept in `ctx` (a headless frame draws a screen of its own).
pub fn forget(ctx: &egui::Context) {
    ctx.data_mut(|mem| mem.remove::<GMeter>(id()));
}

/// Draws the readout for `d` under the tape `left`, takes `d.load_g` into this screen's
/// extremes, and resets them on a click or tap.
pub fn draw(ui: &mut egui::Ui, d: &Display, adi: Rect, left: Rect) {
    let area = rect(adi, left);
    let id = id();
    let clicked = ui.interact(area, id, Sense::click()).clicked();
    let meter = ui.data_mut(|mem| {
        let m: &mut GMeter = mem.get_temp_mut_or_default(id);
        if clicked {
            m.reset();
        }
        m.update(d.load_g);
        *m
    });
    let painter = ui.painter_at(adi);
    let white = super::dim(Color32::WHITE, d);
    let x = area.center().x;
    let mut y = area.min.y + 2.0;
    painter.text(
        Pos2::new(x, y),
        Align2::CENTER_TOP,
        load_text(d.load_g),
        FontId::new(text_size(adi, area.width()), FontFamily::Monospace),
        white,
    );
    y += text_size(adi, area.width()) + 4.0;
    let small = FontId::new(small_size(adi, area.width()), FontFamily::Monospace);
    for line in extremes_text(&meter) {
        painter.text(
            Pos2::new(x, y),
            Align2::CENTER_TOP,
            line,
            small.clone(),
            white,
        );
        y += small_size(adi, area.width());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readout_rounds_to_tenths_and_dashes_without_a_reading() {
        assert_eq!(load_text(Some(1.04)), "G 1.0");
        assert_eq!(load_text(Some(1.96)), "G 2.0");
        assert_eq!(load_text(Some(-0.04)), "G 0.0", "never -0.0");
        assert_eq!(load_text(Some(-1.26)), "G -1.3");
        assert_eq!(load_text(None), "G ---");
        assert_eq!(load_text(Some(f32::NAN)), "G ---");
    }

    /// The readout in an egui screen of its own (no GPU: egui's logic alone): the extremes
    /// follow the frames drawn, and a click on the readout resets them.
    #[test]
    fn a_click_on_the_readout_resets_its_extremes() {
        let ctx = egui::Context::default();
        let (adi, left) = {
            let adi = Rect::from_min_max(Pos2::new(0.0, 36.0), Pos2::new(600.0, 360.0));
            (adi, super::super::nav::tape_rects(adi).0)
        };
        let at = rect(adi, left).center();
        let screen = Rect::from_min_size(Pos2::ZERO, Vec2::new(600.0, 360.0));
        let frame = |g: f32, events: Vec<egui::Event>| {
            let input = egui::RawInput {
                screen_rect: Some(screen),
                events,
                ..Default::default()
            };
            let _ = ctx.run_ui(input, |ui| {
                let d = Display {
                    load_g: Some(g),
                    ..Display::at(0.0, 0.0, 0.0)
                };
                draw(ui, &d, adi, left);
            });
            ctx.data_mut(|m| m.get_temp::<GMeter>(id()))
                .and_then(|m| m.extremes)
        };
        let button = |pressed| egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        };
        assert_eq!(frame(2.0, vec![]), Some((2.0, 2.0)));
        assert_eq!(frame(1.0, vec![]), Some((1.0, 2.0)));
        assert_eq!(
            frame(0.5, vec![egui::Event::PointerMoved(at)]),
            Some((0.5, 2.0))
        );
        frame(1.0, vec![button(true)]);
        assert_eq!(
            frame(1.2, vec![button(false)]),
            Some((1.2, 1.2)),
            "reset by the click"
        );
        // A click elsewhere leaves them.
        let away = Pos2::new(300.0, 200.0);
        frame(1.5, vec![egui::Event::PointerMoved(away)]);
        frame(
            1.5,
            vec![egui::Event::PointerButton {
                pos: away,
                button: egui::PointerButton::Primary,
                pressed: true,
                modifiers: egui::Modifiers::NONE,
            }],
        );
        assert_eq!(
            frame(
                1.5,
                vec![egui::Event::PointerButton {
                    pos: away,
                    button: egui::PointerButton::Primary,
                    pressed: false,
                    modifiers: egui::Modifiers::NONE
                }]
            ),
            Some((1.2, 1.5))
        );
        forget(&ctx);
        assert_eq!(frame(1.1, vec![]), Some((1.1, 1.1)), "forgotten");
    }

    #[test]
    fn the_extremes_run_from_the_last_reset() {
        let mut m = GMeter::default();
        assert_eq!(extremes_text(&m), ["MAX ---", "MIN ---"]);
        for g in [1.0, 2.13, 1.4, f32::NAN, 0.62, 1.0] {
            m.update(Some(g));
        }
        m.update(None);
        assert_eq!(m.extremes, Some((0.62, 2.13)));
        assert_eq!(extremes_text(&m), ["MAX 2.1", "MIN 0.6"]);
        m.reset();
        assert_eq!(extremes_text(&m), ["MAX ---", "MIN ---"]);
        m.update(Some(1.1));
        assert_eq!(extremes_text(&m), ["MAX 1.1", "MIN 1.1"]);
    }
}
