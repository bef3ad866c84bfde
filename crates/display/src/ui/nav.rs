//! What the GPS's position and velocity add to the cockpit: the ground-speed tape (left),
//! the GPS-altitude tape (right) with the vertical speed under it, the track marker on
//! the heading tape, and the flight-path marker in the director (where the aircraft is
//! going: the GPS velocity's direction in the horizon frame). There is no air data: the tapes are labelled `GS` and `GPS ALT` so
//! that no pilot takes them for airspeed and barometric altitude.
//!
//! Each value is `None` when its fix is missing, older than [`FIX_STALE_SECS`], not a
//! position, or not finite: the tape then shows dashes, never a stale number.

use super::{Display, dim};
use egui::{Align2, Color32, FontFamily, FontId, Pos2, Rect, Stroke, Vec2};
use glass_core::GpsFix;
use serde::{Deserialize, Serialize};

/// A fix older than this is not shown, s (a receiver sends 1 to 10 a second).
pub const FIX_STALE_SECS: f64 = 2.0;
/// Below this ground speed the track is the receiver's noise: no marker, kt.
pub const TRACK_MIN_KT: f32 = 5.0;
/// Below this ground speed there is no flight-path marker (taxiing, the take-off roll: the
/// velocity's direction says little there), kt.
pub const FPM_MIN_KT: f32 = 30.0;
/// Knots in a metre per second.
pub const KT_PER_MPS: f64 = 3600.0 / 1852.0;
/// Feet in a metre.
pub const FT_PER_M: f64 = 1.0 / 0.3048;

/// The fix, if one received `age_secs` ago is worth showing (or sending): a position, at
/// most [`FIX_STALE_SECS`] old, every number finite and in range.
#[must_use]
pub fn usable(fix: Option<&GpsFix>, age_secs: f64) -> Option<&GpsFix> {
    fix.filter(|f| f.fix.has_position() && age_secs <= FIX_STALE_SECS && f.problem().is_none())
}

/// The GPS's numbers as the screen shows them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Nav {
    /// Ground speed, kt.
    pub ground_speed_kt: Option<f32>,
    /// GPS altitude above mean sea level, ft.
    pub gps_alt_ft: Option<f32>,
    /// Vertical speed from the GPS, ft/min, positive up.
    pub vertical_speed_fpm: Option<f32>,
    /// Track over the ground, ° true (only above [`TRACK_MIN_KT`]).
    pub track_deg: Option<f32>,
}

impl Nav {
    /// What a fix received `age_secs` ago shows.
    #[must_use]
    pub fn from_fix(fix: Option<&GpsFix>, age_secs: f64) -> Self {
        let Some(f) = usable(fix, age_secs) else {
            return Self::default();
        };
        let gs = (f.ground_speed_mps * KT_PER_MPS) as f32;
        Self {
            ground_speed_kt: Some(gs),
            // A 2-D fix has no altitude worth showing.
            gps_alt_ft: (f.fix != glass_core::FixKind::TwoD)
                .then_some((f.alt_msl_m * FT_PER_M) as f32),
            vertical_speed_fpm: (f.fix != glass_core::FixKind::TwoD)
                .then_some((f.vertical_speed_mps * FT_PER_M * 60.0) as f32),
            track_deg: (gs >= TRACK_MIN_KT).then_some(f.track_deg as f32),
        }
        .checked()
    }

    /// What the latest fix `(time ns, fix)` shows at `now_ns` (a fix stamped after `now_ns`,
    /// from a clock that stepped back, counts as fresh).
    #[must_use]
    pub fn of_latest(latest: Option<&(u64, GpsFix)>, now_ns: u64) -> Self {
        latest.map_or_else(Self::default, |(t, f)| {
            Self::from_fix(Some(f), now_ns.saturating_sub(*t) as f64 * 1e-9)
        })
    }

    /// This, with every value that is not finite left out.
    #[must_use]
    pub fn checked(&self) -> Self {
        let ok = |v: Option<f32>| v.filter(|x| x.is_finite());
        Self {
            ground_speed_kt: ok(self.ground_speed_kt),
            gps_alt_ft: ok(self.gps_alt_ft),
            vertical_speed_fpm: ok(self.vertical_speed_fpm),
            track_deg: ok(self.track_deg),
        }
    }
}

/// The vertical speed's text: `VS +1250` (ft/min, to 50), `VS ----` without one.
#[must_use]
pub fn vertical_speed_text(fpm: Option<f32>) -> String {
    match fpm {
        Some(v) => {
            let r = (v / 50.0).round() * 50.0;
            if r == 0.0 {
                "VS 0".to_owned()
            } else {
                format!("VS {r:+.0}")
            }
        }
        None => "VS ----".to_owned(),
    }
}

/// One vertical tape's scale.
struct Scale {
    /// What it is called, over the tape.
    label: &'static str,
    /// Units between minor ticks, and labels every so many units.
    tick: f32,
    every: f32,
    /// Units the tape's height spans.
    span: f32,
    /// Lowest value shown on the scale (ground speed is never negative).
    floor: Option<f32>,
}

const GS: Scale = Scale {
    label: "GS",
    tick: 10.0,
    every: 20.0,
    span: 80.0,
    floor: Some(0.0),
};
const ALT: Scale = Scale {
    label: "GPS ALT",
    tick: 100.0,
    every: 200.0,
    span: 800.0,
    floor: None,
};

/// The rects of the two tapes inside the director: left and right, 60 % of its height,
/// from 16 % below its top (room under them for the vertical speed and the G readout
/// above a page's buttons).
#[must_use]
pub fn tape_rects(adi: Rect) -> (Rect, Rect) {
    let w = (adi.width() * 0.12).max(46.0);
    let h = adi.height() * 0.6;
    let top = adi.min.y + adi.height() * 0.16;
    let left = Rect::from_min_size(Pos2::new(adi.min.x + 4.0, top), Vec2::new(w, h));
    let right = Rect::from_min_size(Pos2::new(adi.max.x - 4.0 - w, top), Vec2::new(w, h));
    (left, right)
}

/// Draws the tapes, the vertical speed and the track marker.
pub fn draw(ui: &egui::Ui, d: &Display, adi: Rect, heading_tape: Rect) {
    let (left, right) = tape_rects(adi);
    let n = d.nav.checked();
    tape(ui, d, left, &GS, n.ground_speed_kt, false);
    tape(ui, d, right, &ALT, n.gps_alt_ft, true);
    let painter = ui.painter_at(adi);
    // `VS +1250` within the tape's width (a tall portrait screen has narrow tapes).
    let size = (adi.height() * 0.045).min(right.width() / 4.9).max(10.0);
    painter.text(
        Pos2::new(right.center().x, right.max.y + 4.0),
        Align2::CENTER_TOP,
        vertical_speed_text(n.vertical_speed_fpm),
        FontId::new(size, FontFamily::Monospace),
        dim(Color32::WHITE, d),
    );
    // Against a failed heading a track marker would mislead.
    if let Some(track) = n.track_deg.filter(|_| !d.frame.failed) {
        track_marker(ui, d, heading_tape, track);
    }
    if let Some((el, lat)) = flight_path(d) {
        flight_path_marker(ui, d, adi, el, lat);
    }
}

/// The flight path's elevation and its angle right of the heading, °: only with a 3-D fix
/// (an altitude, a vertical speed), at least [`FPM_MIN_KT`], and an attitude to draw it
/// against.
#[must_use]
pub fn flight_path(d: &Display) -> Option<(f32, f32)> {
    let n = d.nav.checked();
    let (gs, vs, track) = (n.ground_speed_kt?, n.vertical_speed_fpm?, n.track_deg?);
    if d.frame.failed || n.gps_alt_ft.is_none() || gs < FPM_MIN_KT {
        return None;
    }
    // ft/min against kt, both to m/s.
    let climb = f64::from(vs) / FT_PER_M / 60.0;
    let ground = f64::from(gs) / KT_PER_MPS;
    let el = climb.atan2(ground).to_degrees() as f32;
    let lat = (track - d.frame.yaw_rad.to_degrees() + 540.0).rem_euclid(360.0) - 180.0;
    Some((el, lat))
}

/// Green, as flight-path markers are on glass cockpits.
const FPM_GREEN: Color32 = Color32::from_rgb(0, 230, 110);

fn flight_path_marker(ui: &egui::Ui, d: &Display, adi: Rect, el: f32, lat: f32) {
    let Some(c) = super::project(d, adi, el, lat) else {
        return;
    };
    let r = (adi.height() * 0.022).max(4.0);
    let green = dim(FPM_GREEN, d);
    let painter = ui.painter_at(adi);
    for (w, color) in [(4.0, Color32::BLACK), (2.0, green)] {
        let stroke = Stroke::new(w, color);
        painter.circle_stroke(c, r, stroke);
        // The wings along the horizon (the direction of constant elevation through the
        // marker) and the fin square to them, up, whatever the bank.
        let along = match (
            super::project(d, adi, el, lat - 1.0),
            super::project(d, adi, el, lat + 1.0),
        ) {
            (Some(a), Some(b)) if (b - a).length() > 0.0 => (b - a).normalized(),
            _ => Vec2::X,
        };
        let up = Vec2::new(along.y, -along.x);
        painter.line_segment([c + along * r, c + along * r * 2.6], stroke);
        painter.line_segment([c - along * r, c - along * r * 2.6], stroke);
        painter.line_segment([c + up * r, c + up * r * 2.0], stroke);
    }
}

fn tape(ui: &egui::Ui, d: &Display, r: Rect, s: &Scale, value: Option<f32>, right: bool) {
    let painter = ui.painter_at(r.expand2(Vec2::new(0.0, r.height())));
    let white = dim(Color32::WHITE, d);
    // `GPS ALT` within the tape's width (a tall portrait screen has narrow tapes).
    let size = (r.height() * 0.075).min(r.width() / 4.4).max(9.0);
    let font = FontId::new(size, FontFamily::Proportional);
    painter.rect_filled(r, 2.0, Color32::from_black_alpha(150));
    painter.text(
        Pos2::new(r.center().x, r.min.y - 3.0),
        Align2::CENTER_BOTTOM,
        s.label,
        font.clone(),
        white,
    );
    let inner = ui.painter_at(r);
    // The value box across the middle (drawn last, over the scale).
    let text = value.map_or_else(|| "---".to_owned(), |v| format!("{v:.0}"));
    let box_font = FontId::new(size * 1.25, FontFamily::Monospace);
    let galley = painter.layout_no_wrap(text, box_font, white);
    let b = Rect::from_center_size(
        r.center(),
        Vec2::new(r.width() - 4.0, galley.size().y + 6.0),
    );
    if let Some(v) = value {
        let px_per_unit = r.height() / s.span;
        let first = ((v - s.span / 2.0) / s.tick).floor() as i32;
        let last = ((v + s.span / 2.0) / s.tick).ceil() as i32;
        for k in first..=last {
            let u = k as f32 * s.tick;
            if s.floor.is_some_and(|f| u < f) {
                continue;
            }
            let y = r.center().y - (u - v) * px_per_unit;
            let (x0, x1) = if right {
                (r.min.x, r.min.x + r.width() * 0.18)
            } else {
                (r.max.x - r.width() * 0.18, r.max.x)
            };
            inner.line_segment(
                [Pos2::new(x0, y), Pos2::new(x1, y)],
                Stroke::new(1.5, white),
            );
            if (u / s.every).fract() == 0.0 {
                let galley = inner.layout_no_wrap(format!("{u:.0}"), font.clone(), white);
                let at = if right {
                    Pos2::new(r.min.x + r.width() * 0.24, y - galley.size().y / 2.0)
                } else {
                    Pos2::new(
                        r.max.x - r.width() * 0.24 - galley.size().x,
                        y - galley.size().y / 2.0,
                    )
                };
                // Never a label cut by the tape's ends or half under the value box.
                let label = Rect::from_min_size(at, galley.size());
                if r.contains_rect(label) && !label.intersects(b) {
                    inner.galley(at, galley, white);
                }
            }
        }
    }
    painter.rect_filled(b, 2.0, Color32::BLACK);
    painter.rect_stroke(b, 2.0, Stroke::new(1.5, white), egui::StrokeKind::Inside);
    painter.galley(
        Pos2::new(b.center().x - galley.size().x / 2.0, b.min.y + 3.0),
        galley,
        white,
    );
}

/// Magenta, the colour of GPS-derived guidance on glass cockpits.
const MAGENTA: Color32 = Color32::from_rgb(255, 64, 255);

fn track_marker(ui: &egui::Ui, d: &Display, tape: Rect, track_deg: f32) {
    let yaw = d.frame.yaw_rad.to_degrees();
    let off = (track_deg - yaw + 540.0).rem_euclid(360.0) - 180.0;
    let x = tape.center().x + off * tape.width() / crate::render::TAPE_SPAN_DEG;
    let s = (tape.height() * 0.16).max(4.0);
    if x - s < tape.min.x || x + s > tape.max.x {
        return;
    }
    // A diamond on the tape's lower edge.
    let y = tape.max.y - s;
    let points = vec![
        Pos2::new(x, y - s),
        Pos2::new(x + s, y),
        Pos2::new(x, y + s),
        Pos2::new(x - s, y),
    ];
    ui.painter_at(tape).add(egui::Shape::convex_polygon(
        points,
        dim(MAGENTA, d),
        Stroke::new(1.0, Color32::BLACK),
    ));
}

#[cfg(test)]
mod tests {
    use super::*;
    use glass_core::FixKind;

    fn fix() -> GpsFix {
        GpsFix {
            lat_deg: 37.0,
            lon_deg: -122.0,
            alt_msl_m: 1000.0,
            ground_speed_mps: 51.444_444,
            track_deg: 123.0,
            vertical_speed_mps: 2.54,
            fix: FixKind::ThreeD,
            num_sv: 9,
            h_acc_m: None,
            v_acc_m: None,
        }
    }

    #[test]
    fn a_fresh_fix_shows_in_knots_feet_and_feet_a_minute() {
        let n = Nav::from_fix(Some(&fix()), 0.5);
        assert!((n.ground_speed_kt.unwrap() - 100.0).abs() < 1e-3, "{n:?}");
        assert!((n.gps_alt_ft.unwrap() - 3280.84).abs() < 0.01);
        assert!((n.vertical_speed_fpm.unwrap() - 500.0).abs() < 0.01);
        assert_eq!(n.track_deg, Some(123.0));
        assert_eq!(vertical_speed_text(n.vertical_speed_fpm), "VS +500");
        assert_eq!(vertical_speed_text(Some(-1274.0)), "VS -1250");
        assert_eq!(vertical_speed_text(Some(20.0)), "VS 0");
    }

    #[test]
    fn the_flight_path_is_the_velocity_in_the_horizon_frame() {
        let d = |fix: &GpsFix| Display {
            nav: Nav::from_fix(Some(fix), 0.0),
            ..Display::at(120.0, 5.0, 10.0)
        };
        // 100 kt and 500 ft/min: a 2.83° climb; tracking 3° right of the heading.
        let climbing = GpsFix {
            track_deg: 123.0,
            ..fix()
        };
        let (el, lat) = flight_path(&d(&climbing)).unwrap();
        assert!(
            (el - 2.83).abs() < 0.01 && (lat - 3.0).abs() < 1e-3,
            "{el} {lat}"
        );
        let slow = GpsFix {
            ground_speed_mps: 10.0,
            ..fix()
        };
        assert_eq!(flight_path(&d(&slow)), None, "below 30 kt");
        let flat = GpsFix {
            fix: FixKind::TwoD,
            ..fix()
        };
        assert_eq!(flight_path(&d(&flat)), None, "a 2-D fix");
        let mut failed = d(&climbing);
        failed.frame.failed = true;
        assert_eq!(flight_path(&failed), None, "no attitude to draw it against");
    }

    #[test]
    fn old_missing_or_no_position_fixes_show_dashes_not_numbers() {
        assert_eq!(
            Nav::from_fix(Some(&fix()), FIX_STALE_SECS + 0.1),
            Nav::default()
        );
        assert_eq!(Nav::from_fix(None, 0.0), Nav::default());
        let none = GpsFix {
            fix: FixKind::None,
            ..fix()
        };
        assert_eq!(Nav::from_fix(Some(&none), 0.0), Nav::default());
        let nan = GpsFix {
            alt_msl_m: f64::NAN,
            ..fix()
        };
        assert_eq!(Nav::from_fix(Some(&nan), 0.0), Nav::default());
        // Slow: no track. 2-D: no altitude or vertical speed.
        let slow = GpsFix {
            ground_speed_mps: 2.0,
            fix: FixKind::TwoD,
            ..fix()
        };
        let n = Nav::from_fix(Some(&slow), 0.0);
        assert!(n.ground_speed_kt.is_some() && n.track_deg.is_none() && n.gps_alt_ft.is_none());
        assert_eq!(vertical_speed_text(n.vertical_speed_fpm), "VS ----");
    }
}
