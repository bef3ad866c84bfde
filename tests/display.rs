//! The display: every WGSL file validated by naga and translated to GLSL ES 3.00 for WebGL2
//! (no GPU needed), the meaning of the
//! picture checked without reference images, and image snapshots of what the pilot sees.
//!
//! Snapshots: `tests/snapshots/*.png`, made on Mesa's lavapipe (llvmpipe, Vulkan 1.3,
//! software rendering), the adapter CI uses. A frame matches when no more than 0.1 % of its
//! pixels differ from the reference by more than 16 levels in any channel (lavapipe frames
//! are byte-identical run to run; the margin is for other Mesa versions). On a mismatch the
//! test writes `NAME.new.png` and `NAME.diff.png` beside the reference; after a change made
//! on purpose, `UPDATE_SNAPSHOTS=1 cargo test --release --test display` rewrites them.

// Tests may unwrap: a panic is a failed test with its reason.
#![allow(clippy::unwrap_used)]

use glass_core::Mode;
use glass_display::render::offscreen::encode_png;
use glass_display::ui::Display;
use glass_display::ui::headless::Headless;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[test]
fn every_shader_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
        for entry_point in ["vs_main", "fs_main"] {
            assert!(
                module.entry_points.iter().any(|e| e.name == entry_point),
                "{entry_point}"
            );
        }
        n += 1;
    }
    assert_eq!(n, 2);
}

/// The tablet page runs the same shaders on WebGL2: every entry point of every WGSL file
/// goes through naga's GLSL ES 3.00 back end for WebGL (what wgpu's GL backend does in the
/// browser), validated with no capabilities beyond the downlevel WebGL2 set.
#[test]
fn every_shader_translates_to_glsl_es_300_for_webgl2() {
    use naga::back::glsl;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut translated = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let module = naga::front::wgsl::parse_str(&source).unwrap();
        let info = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap();
        let options = glsl::Options {
            version: glsl::Version::Embedded {
                version: 300,
                is_webgl: true,
            },
            ..glsl::Options::default()
        };
        // The pipelines set `SRGB_TARGET` by the surface's format: both ways.
        for srgb in [0.0, 1.0] {
            let mut constants = naga::back::PipelineConstants::default();
            constants.insert("SRGB_TARGET".to_owned(), srgb);
            for ep in &module.entry_points {
                let (module, info) = naga::back::pipeline_constants::process_overrides(
                    &module,
                    &info,
                    Some((ep.stage, ep.name.as_str())),
                    &constants,
                )
                .unwrap_or_else(|e| panic!("{} {}: {e}", path.display(), ep.name));
                let pipeline = glsl::PipelineOptions {
                    shader_stage: ep.stage,
                    entry_point: ep.name.clone(),
                    multiview: None,
                };
                let mut out = String::new();
                glsl::Writer::new(
                    &mut out,
                    &module,
                    &info,
                    &options,
                    &pipeline,
                    naga::proc::BoundsCheckPolicies::default(),
                )
                .and_then(|mut w| w.write())
                .unwrap_or_else(|e| panic!("{} {}: {e}", path.display(), ep.name));
                assert!(out.starts_with("#version 300 es"), "{}", ep.name);
                translated += 1;
            }
        }
    }
    // attitude.wgsl: two vertex stages, the world, the ladder, three marks and the fail
    // pass; heading.wgsl: a vertex stage, the tape and its fail pass.
    assert!(translated >= 2 * 11, "only {translated} entry points");
}

/// One GPU for the whole test binary (tests run in threads).
static GPU: Mutex<Option<Headless>> = Mutex::new(None);

fn frame(d: &Display, w: u32, h: u32) -> Vec<u8> {
    let mut gpu = GPU
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let gpu = gpu.get_or_insert_with(|| {
        Headless::new().expect("a GPU adapter: CI installs Mesa's lavapipe (mesa-vulkan-drivers)")
    });
    gpu.render(d, w, h).unwrap().to_vec()
}

fn px(img: &[u8], w: u32, x: u32, y: u32) -> [u8; 3] {
    let i = ((y * w + x) * 4) as usize;
    [img[i], img[i + 1], img[i + 2]]
}

fn is_sky(c: [u8; 3]) -> bool {
    i32::from(c[2]) > i32::from(c[0]) + 60 && i32::from(c[2]) > i32::from(c[1]) + 20
}

/// Brown: red over green over blue (the red of ATT FAIL has no green).
fn is_ground(c: [u8; 3]) -> bool {
    let [r, g, b] = c.map(i32::from);
    r > g + 20 && g > b + 20 && r > 60
}

/// The row where sky turns to ground scanning down column `x` of the director (which starts
/// below the 10 % tape), skipping white marks.
fn horizon_row(img: &[u8], w: u32, h: u32, x: u32) -> Option<u32> {
    let top = h / 10 + 2;
    let mut last_sky = None;
    for y in top..h {
        let c = px(img, w, x, y);
        if is_sky(c) {
            last_sky = Some(y);
        } else if is_ground(c) && last_sky.is_some() {
            return Some(y);
        }
    }
    None
}

#[test]
fn the_picture_means_what_it_should() {
    let (w, h) = (400, 300);
    let level = frame(&Display::at(0.0, 0.0, 0.0), w, h);
    // Sky above, ground below.
    assert!(is_sky(px(&level, w, 20, h / 10 + 20)));
    assert!(is_ground(px(&level, w, 20, h - 10)));
    // Columns clear of the GPS tapes at the director's sides.
    let centre_level = horizon_row(&level, w, h, 60).unwrap();
    // Positive pitch: the horizon moves down.
    let up = frame(&Display::at(0.0, 10.0, 0.0), w, h);
    let centre_up = horizon_row(&up, w, h, 60).unwrap();
    assert!(
        centre_up > centre_level + 20,
        "{centre_up} vs {centre_level}"
    );
    // Positive roll (right wing down): the horizon rises to the right.
    let right = frame(&Display::at(0.0, 0.0, 20.0), w, h);
    let (l, r) = (
        horizon_row(&right, w, h, 60).unwrap(),
        horizon_row(&right, w, h, w - 60).unwrap(),
    );
    assert!(r + 40 < l, "left {l}, right {r}");
    // Inverted: ground above, sky below.
    let inverted = frame(&Display::at(0.0, 0.0, 180.0), w, h);
    assert!(is_ground(px(&inverted, w, 20, h / 10 + 20)));
    assert!(is_sky(px(&inverted, w, 20, h - 10)));
    // Straight up: all sky; straight down: all ground.
    let zenith = frame(&Display::at(0.0, 89.0, 0.0), w, h);
    assert!(is_sky(px(&zenith, w, 20, h / 10 + 20)) && is_sky(px(&zenith, w, 20, h - 10)));
    let nadir = frame(&Display::at(0.0, -89.0, 0.0), w, h);
    assert!(is_ground(px(&nadir, w, 20, h / 10 + 20)) && is_ground(px(&nadir, w, 20, h - 10)));
    // ATT FAIL: no sky or ground anywhere.
    let mut fail = Display::at(0.0, 0.0, 0.0);
    fail.mode = Mode::Failed;
    fail.frame.failed = true;
    let failed = frame(&fail, w, h);
    for y in (h / 10 + 2..h).step_by(7) {
        for x in (0..w).step_by(7) {
            let c = px(&failed, w, x, y);
            assert!(!is_sky(c) && !is_ground(c), "({x}, {y}) {c:?}");
        }
    }
    // Anything non-finite that reaches the screen is ATT FAIL too, whoever made it.
    let mut nan_pitch = Display::at(0.0, 0.0, 0.0);
    nan_pitch.frame.pitch_rad = f32::NAN;
    let mut nan_slip = Display::at(0.0, 0.0, 0.0);
    nan_slip.frame.slip = Some(f32::NAN);
    let mut inf_sigma = Display::at(0.0, 0.0, 0.0);
    inf_sigma.sigma_deg[1] = f32::INFINITY;
    for (what, d) in [
        ("pitch", nan_pitch),
        ("slip", nan_slip),
        ("sigma", inf_sigma),
    ] {
        let img = frame(&d, w, h);
        for y in (h / 10 + 2..h).step_by(7) {
            for x in (0..w).step_by(7) {
                let c = px(&img, w, x, y);
                assert!(
                    !is_sky(c) && !is_ground(c),
                    "non-finite {what}: ({x}, {y}) {c:?}"
                );
            }
        }
    }
    // Night dims everything.
    let mut night = Display::at(0.0, 0.0, 0.0);
    night.night = true;
    night.frame.brightness = 0.45;
    let dark = frame(&night, w, h);
    let sum = |img: &[u8]| {
        img.chunks(4)
            .map(|p| p[..3].iter().map(|b| u64::from(*b)).sum::<u64>())
            .sum::<u64>()
    };
    assert!(sum(&dark) * 10 < sum(&level) * 6);
}

fn is_magenta(c: [u8; 3]) -> bool {
    let [r, g, b] = c.map(i32::from);
    r > 200 && b > 200 && g < 120
}

/// A 3-D fix at 60 m/s (117 kt) tracking 060°, climbing 3 m/s, at 1500 m.
fn nav_fix() -> glass_core::GpsFix {
    glass_core::GpsFix {
        lat_deg: 37.4,
        lon_deg: -122.1,
        alt_msl_m: 1500.0,
        ground_speed_mps: 60.0,
        track_deg: 60.0,
        vertical_speed_mps: 3.0,
        fix: glass_core::FixKind::ThreeD,
        num_sv: 10,
        h_acc_m: None,
        v_acc_m: None,
    }
}

/// Level at heading 050 with the GPS's numbers `nav`.
fn with_nav(nav: glass_display::ui::nav::Nav) -> Display {
    Display {
        nav,
        ..Display::at(50.0, 0.0, 0.0)
    }
}

/// The GPS's numbers: the track marker sits on the heading tape where the track is and
/// goes with the fix; each tape moves with its own value only; a fix too old draws
/// exactly what no fix draws (dashes).
#[test]
fn gps_numbers_show_where_they_should_and_go_when_old() {
    use glass_core::GpsFix;
    use glass_display::ui::nav::{FIX_STALE_SECS, Nav};
    let (w, h) = (600, 360);
    let fix = nav_fix();
    let with_fix = frame(&with_nav(Nav::from_fix(Some(&fix), 0.1)), w, h);
    // The heading tape spans render::TAPE_SPAN_DEG over the width: 10° right of the
    // lubber line.
    let px_per_deg = w as f32 / glass_display::render::TAPE_SPAN_DEG;
    let expect_x = (w as f32 / 2.0 + 10.0 * px_per_deg) as i64;
    let magenta: Vec<(u32, u32)> = (0..h / 10)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|(x, y)| is_magenta(px(&with_fix, w, *x, *y)))
        .collect();
    assert!(magenta.len() > 10, "a track marker");
    assert!(
        magenta
            .iter()
            .all(|(x, _)| (i64::from(*x) - expect_x).abs() <= 8),
        "the marker at x = {expect_x}: {magenta:?}"
    );
    // Old, missing or no-position fixes: no marker, and the same picture as no fix at all.
    let none = frame(&with_nav(Nav::default()), w, h);
    assert!(!none.chunks(4).any(|p| is_magenta([p[0], p[1], p[2]])));
    let old = Nav::of_latest(Some(&(0, fix)), ((FIX_STALE_SECS + 0.5) * 1e9) as u64);
    assert!(
        frame(&with_nav(old), w, h) == none,
        "a stale fix shows dashes"
    );
    // A faster ground speed moves the left tape and not the right one.
    let faster = GpsFix {
        ground_speed_mps: 70.0,
        ..fix
    };
    let faster = frame(&with_nav(Nav::from_fix(Some(&faster), 0.1)), w, h);
    let differs = |a: &[u8], b: &[u8], xs: std::ops::Range<u32>| {
        (h / 10..h).any(|y| xs.clone().any(|x| px(a, w, x, y) != px(b, w, x, y)))
    };
    assert!(differs(&with_fix, &faster, 0..w / 5), "the GS tape moves");
    assert!(
        !differs(&with_fix, &faster, w - w / 5..w),
        "the altitude tape stays"
    );
}

/// The G readout: under the GS tape and nowhere else; a different load changes only it, no
/// reading draws `G ---` (not the last number), and it stays through ATT FAIL (the
/// accelerometer is not the attitude's).
#[test]
fn the_g_readout_shows_the_load_under_the_gs_tape_only() {
    use glass_display::ui::{gmeter, nav};
    let (w, h) = (600, 360);
    let tape_h = (h as f32 * 0.10).round();
    let adi = egui::Rect::from_min_max(egui::pos2(0.0, tape_h), egui::pos2(w as f32, h as f32));
    let area = gmeter::rect(adi, nav::tape_rects(adi).0).expand(2.0);
    let with = |load_g: Option<f32>, failed: bool| {
        let mut d = Display {
            load_g,
            ..Display::at(50.0, 2.0, 5.0)
        };
        d.frame.failed = failed;
        frame(&d, w, h)
    };
    let outside_same = |a: &[u8], b: &[u8]| {
        (0..h).all(|y| {
            (0..w).all(|x| {
                area.contains(egui::pos2(x as f32, y as f32)) || px(a, w, x, y) == px(b, w, x, y)
            })
        })
    };
    let inside_differs = |a: &[u8], b: &[u8]| {
        (0..h).any(|y| {
            (0..w).any(|x| {
                area.contains(egui::pos2(x as f32, y as f32)) && px(a, w, x, y) != px(b, w, x, y)
            })
        })
    };
    let none = with(None, false);
    let one = with(Some(1.0), false);
    let two = with(Some(2.04), false);
    assert!(inside_differs(&none, &one) && outside_same(&none, &one));
    assert!(inside_differs(&one, &two) && outside_same(&one, &two));
    assert!(
        with(Some(f32::NAN), false) == none,
        "a reading that is no number: dashes"
    );
    assert!(with(Some(2.0), false) == two, "to a tenth");
    let failed_none = with(None, true);
    assert!(
        inside_differs(&failed_none, &with(Some(1.0), true)),
        "through ATT FAIL"
    );
}

/// The turn-rate trend: a magenta bar along the heading tape's top edge to the heading six
/// seconds ahead, either way; none without a rate.
#[test]
fn the_turn_rate_trend_reaches_the_heading_six_seconds_ahead() {
    let (w, h) = (600, 360);
    let px_per_deg = w as f32 / glass_display::render::TAPE_SPAN_DEG;
    let bar_xs = |rate: Option<f32>| -> Vec<u32> {
        let img = frame(
            &Display {
                heading_rate_dps: rate,
                ..Display::at(50.0, 0.0, 0.0)
            },
            w,
            h,
        );
        // The top fifth of the tape: the bar, not the track diamond at its bottom edge.
        (0..h / 50)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|(x, y)| is_magenta(px(&img, w, *x, *y)))
            .map(|(x, _)| x)
            .collect()
    };
    let right = bar_xs(Some(2.0));
    let end = *right.iter().max().unwrap() as f32;
    let want = w as f32 / 2.0 + 12.0 * px_per_deg;
    assert!((end - want).abs() <= 2.0, "right end {end} vs {want}");
    let left = bar_xs(Some(-2.0));
    let start = *left.iter().min().unwrap() as f32;
    let want = w as f32 / 2.0 - 12.0 * px_per_deg;
    assert!((start - want).abs() <= 2.0, "left end {start} vs {want}");
    assert!(bar_xs(None).is_empty(), "no rate, no trend");
}

/// The flight-path marker: level flight along the heading puts it at the director's
/// centre; tracking 10° right moves it by the view's focal length times tan 10°; none
/// while taxiing.
#[test]
fn the_flight_path_marker_is_where_the_aircraft_goes() {
    use glass_core::GpsFix;
    use glass_display::ui::nav::Nav;
    let (w, h) = (600, 360);
    let is_fpm = |c: [u8; 3]| c[1] > 180 && c[0] < 90 && c[2] < 160;
    let centroid = |img: &[u8]| {
        let pts: Vec<(f32, f32)> = (h / 10..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|(x, y)| is_fpm(px(img, w, *x, *y)))
            .map(|(x, y)| (x as f32, y as f32))
            .collect();
        assert!(pts.len() > 20, "a flight-path marker");
        let n = pts.len() as f32;
        (
            pts.iter().map(|p| p.0).sum::<f32>() / n,
            pts.iter().map(|p| p.1).sum::<f32>() / n,
        )
    };
    let level = |track_deg: f64| {
        let f = GpsFix {
            track_deg,
            vertical_speed_mps: 0.0,
            ..nav_fix()
        };
        frame(&with_nav(Nav::from_fix(Some(&f), 0.1)), w, h)
    };
    let tape_h = (h as f32 * 0.10).round();
    let (cx, cy) = (w as f32 / 2.0, f32::midpoint(tape_h, h as f32));
    let (x0, y0) = centroid(&level(50.0));
    assert!(
        (x0 - cx).abs() < 3.0 && (y0 - cy).abs() < 5.0,
        "({x0}, {y0}) vs ({cx}, {cy})"
    );
    let focal = glass_display::render::pixels_per_degree(h as f32 - tape_h).to_degrees();
    let (x1, y1) = centroid(&level(60.0));
    let want = cx + focal * 10f32.to_radians().tan();
    assert!(
        (x1 - want).abs() < 3.0 && (y1 - cy).abs() < 5.0,
        "({x1}, {y1}) vs {want}"
    );
    let taxi = GpsFix {
        ground_speed_mps: 10.0,
        ..nav_fix()
    };
    let img = frame(&with_nav(Nav::from_fix(Some(&taxi), 0.1)), w, h);
    assert!(
        !img.chunks(4).any(|p| is_fpm([p[0], p[1], p[2]])),
        "no marker while taxiing"
    );
}

fn snapshot(name: &str, d: &Display, w: u32, h: u32) -> Result<(), String> {
    check_snapshot(name, &frame(d, w, h), w, h)
}

/// Compares a `w` × `h` RGBA frame with `tests/snapshots/NAME.png` (see the file's header).
fn check_snapshot(name: &str, img: &[u8], w: u32, h: u32) -> Result<(), String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    let reference: PathBuf = dir.join(format!("{name}.png"));
    let png = encode_png(w, h, img).unwrap();
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&reference, &png).unwrap();
        return Ok(());
    }
    if !reference.exists() {
        // A missing reference is a failure: a snapshot that writes its own reference
        // checks nothing. The frame is left beside it for a person to look at.
        std::fs::write(dir.join(format!("{name}.new.png")), &png).unwrap();
        return Err(format!(
            "{name}: no reference tests/snapshots/{name}.png; look at {name}.new.png and run with UPDATE_SNAPSHOTS=1 to accept it"
        ));
    }
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&reference).map_err(|e| format!("{name}: {e}"))?,
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    if (info.width, info.height) != (w, h) {
        return Err(format!(
            "{name}: reference is {}x{}, frame {w}x{h}",
            info.width, info.height
        ));
    }
    let mut diff = vec![0u8; img.len()];
    let mut bad = 0usize;
    for (i, (a, b)) in img.chunks(4).zip(buf.chunks(4)).enumerate() {
        let worst = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0);
        if worst > 16 {
            bad += 1;
            diff[i * 4] = 255;
        }
        diff[i * 4 + 3] = 255;
    }
    let allowed = (w * h) as usize / 1000;
    if bad > allowed {
        std::fs::write(dir.join(format!("{name}.new.png")), &png).unwrap();
        std::fs::write(
            dir.join(format!("{name}.diff.png")),
            encode_png(w, h, &diff).unwrap(),
        )
        .unwrap();
        return Err(format!(
            "{name}: {bad} pixels differ (allowed {allowed}); see {name}.new.png and {name}.diff.png"
        ));
    }
    Ok(())
}

#[test]
fn snapshots_of_what_the_pilot_sees() {
    let with = |f: &dyn Fn(&mut Display), yaw: f32, pitch: f32, roll: f32| {
        let mut d = Display::at(yaw, pitch, roll);
        f(&mut d);
        d
    };
    let none = |_: &mut Display| {};
    let aligning = |d: &mut Display| d.mode = Mode::Aligning;
    let lost = |d: &mut Display| {
        d.mode = Mode::Coasting;
        d.coast_secs = 83.0;
        d.sigma_deg = [2.4; 3];
        d.aided = [false; 3];
        d.frame.slip = Some(0.3);
    };
    // A heading source alone: yaw aided, pitch and roll coasting.
    let partial = |d: &mut Display| {
        d.mode = Mode::Coasting;
        d.coast_secs = 95.0;
        d.sigma_deg = [0.1, 0.9, 1.1];
        d.aided = [true, false, false];
    };
    let fail = |d: &mut Display| {
        d.mode = Mode::Failed;
        d.frame.failed = true;
    };
    let night = |d: &mut Display| {
        d.night = true;
        d.frame.brightness = 0.45;
    };
    // GS 118 kt, GPS ALT 4 520 ft, climbing 650 ft/min, tracking 8° right of the heading,
    // turning right at 2°/s (the trend 12° long, two thirds of the way to the mark).
    let gps = |d: &mut Display| {
        d.heading_rate_dps = Some(2.0);
        d.load_g = Some(1.3);
        d.nav = glass_display::ui::nav::Nav {
            ground_speed_kt: Some(118.0),
            gps_alt_ft: Some(4520.0),
            vertical_speed_fpm: Some(650.0),
            track_deg: Some(83.0),
        };
    };
    let cases: Vec<(&str, Display, u32, u32)> = vec![
        ("level", with(&none, 0.0, 0.0, 0.0), 400, 240),
        ("bank-right-30", with(&none, 45.0, 0.0, 30.0), 400, 240),
        ("bank-left-30", with(&none, 45.0, 0.0, -30.0), 400, 240),
        ("pitch-up-10", with(&none, 90.0, 10.0, 0.0), 400, 240),
        ("pitch-down-10", with(&none, 90.0, -10.0, 0.0), 400, 240),
        ("inverted", with(&none, 180.0, 5.0, 180.0), 400, 240),
        ("pitch-up-89", with(&none, 270.0, 89.0, 0.0), 400, 240),
        ("heading-359", with(&none, 359.0, 0.0, 0.0), 400, 240),
        ("heading-000", with(&none, 0.0, 0.0, 0.0), 400, 240),
        ("heading-001", with(&none, 1.0, 0.0, 0.0), 400, 240),
        ("flag-aligning", with(&aligning, 120.0, 2.0, 5.0), 400, 240),
        ("flag-gps-lost", with(&lost, 200.0, -3.0, -15.0), 400, 240),
        (
            "flag-gps-partial",
            with(&partial, 200.0, -3.0, -15.0),
            400,
            240,
        ),
        ("flag-att-fail", with(&fail, 0.0, 0.0, 0.0), 400, 240),
        ("night", with(&night, 30.0, 3.0, 10.0), 400, 240),
        ("small-320x200", with(&none, 10.0, 5.0, 15.0), 320, 200),
        ("tablet-1280x800", with(&lost, 300.0, 4.0, -20.0), 1280, 800),
        ("gps-numbers", with(&gps, 75.0, 3.0, 12.0), 600, 360),
    ];
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|(name, d, w, h)| snapshot(name, d, *w, *h).err())
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn snapshot_of_the_window_with_its_controls() {
    use glass_ahrs::replay::Snapshot;
    use glass_ahrs::window::app::{Controls, app_ui, apply_style};
    use glass_core::{Counters, Estimate, Euler};
    // Its own GPU: the window's style must not leak into the other snapshots.
    let mut gpu = Headless::new().unwrap();
    apply_style(gpu.context());
    let estimate = Estimate {
        time_ns: Some(545_000_000_000),
        attitude: Euler::from_degrees(127.0, 1.5, 23.0),
        bias_rad_per_sec: [
            -0.0279f64.to_radians(),
            -0.032f64.to_radians(),
            0.0734f64.to_radians(),
        ],
        mode: Mode::Coasting,
        sigma_rad: [0.8f64.to_radians(); 3],
        coast_secs: 127.0,
        aided: [false; 3],
        noise_scale: None,
        gyro_scale_error: None,
        gyro_cross_axis: None,
        heading_rate_rad_per_sec: None,
    };
    let controls = Controls {
        snap: Snapshot {
            estimate: Some(estimate),
            playhead_ns: 545_000_000_000,
            span_ns: (0, 1_220_000_000_000),
            playing: true,
            speed: 4.0,
            gps_off: true,
            accel: Some((
                544_990_000_000,
                glass_core::AccelReading {
                    slip: 0.1,
                    load_g: 1.3,
                },
            )),
            fix: None,
            counters: Counters {
                gps_accepted: 839,
                gps_gated: 2,
                ..Counters::default()
            },
            warnings: Vec::new(),
            failed: None,
        },
        night: false,
        fullscreen: false,
        name: "demo.mcap".to_owned(),
    };
    let (w, h) = (1024, 700);
    let img = gpu
        .render_ui(w, h, |ui| {
            let _ = app_ui(ui, &controls);
        })
        .unwrap();
    check_snapshot("window-controls", img, w, h).unwrap();
}

/// The ladder and the fixed marks are drawn only on small quads worked out on the CPU
/// (src/render/pieces.rs). Over many attitudes, upright, steep, inverted and at ±90°, the
/// frame must be byte for byte the one the same shaders give over the whole director.
#[test]
fn overlay_quads_leave_every_pixel_as_the_whole_director_would() {
    let mut gpu = GPU
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let gpu = gpu.get_or_insert_with(|| Headless::new().expect("a GPU adapter"));
    let mut seed: u64 = 7;
    let mut next = || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut bad = Vec::new();
    for i in 0..60 {
        let pitch = match i % 4 {
            0 => 60.0 + next() * 30.0,
            1 => -90.0 + next() * 30.0,
            _ => next() * 180.0 - 90.0,
        };
        let mut d = Display::at(next() * 360.0, pitch, next() * 360.0 - 180.0);
        if i % 3 == 0 {
            d.frame.slip = Some(next() * 2.0 - 1.0);
        }
        let (w, h) = if i % 2 == 0 { (1280, 800) } else { (480, 800) };
        let quads = gpu.render(&d, w, h).unwrap().to_vec();
        gpu.set_whole_overlay(true);
        let whole = gpu.render(&d, w, h).unwrap().to_vec();
        gpu.set_whole_overlay(false);
        let differ = quads
            .chunks(4)
            .zip(whole.chunks(4))
            .filter(|(a, b)| a != b)
            .count();
        if differ > 0 {
            bad.push(format!("{d:?} {w}x{h}: {differ} pixels differ"));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The live window: the gyro's port is fine, the GPS's was pulled. The director shows the
/// lost source's flag, the panel each source's state and counters and the latest warning.
#[test]
fn snapshot_of_the_live_window_with_a_lost_source() {
    use glass_ahrs::sensor::live::{Link, LiveSnapshot, SourceCounters, SourceStatus};
    use glass_ahrs::window::app::apply_style;
    use glass_ahrs::window::live::live_ui;
    use glass_core::{Counters, Estimate, Euler};
    let mut gpu = Headless::new().unwrap();
    apply_style(gpu.context());
    let now = 600_000_000_000;
    let source = |port: &str, link: Link, last: u64, sends: &[&'static str]| SourceStatus {
        port: port.to_owned(),
        link,
        counters: SourceCounters {
            frames: glass_ahrs::sensor::framing::FrameCounters {
                frames: 12_034,
                bad_checksum: 3,
                junk_bytes: 40,
                resyncs: 2,
            },
            unknown: 17,
            malformed: 0,
            readings: 12_000,
            lost: 1,
            unpaired: 0,
        },
        last_byte_ns: Some(last),
        sends: sends.iter().copied().collect(),
    };
    let snap = LiveSnapshot {
        failed: None,
        fix: None,
        // The IMU's accelerometer, 5 ms ago: the slip ball and the G readout.
        accel: Some((
            now - 5_000_000,
            glass_core::AccelReading {
                slip: -0.05,
                load_g: 1.2,
            },
        )),
        estimate: Some(Estimate {
            time_ns: Some(now),
            attitude: Euler::from_degrees(75.0, 3.0, -12.0),
            bias_rad_per_sec: [
                0.01f64.to_radians(),
                -0.02f64.to_radians(),
                0.005f64.to_radians(),
            ],
            mode: Mode::Coasting,
            sigma_rad: [0.3f64.to_radians(); 3],
            coast_secs: 4.0,
            aided: [false; 3],
            noise_scale: None,
            gyro_scale_error: None,
            gyro_cross_axis: None,
            heading_rate_rad_per_sec: None,
        }),
        last_gyro_ns: Some(now - 10_000_000),
        now_ns: now,
        counters: Counters {
            gps_accepted: 1200,
            ..Counters::default()
        },
        sources: vec![
            source("/dev/ttyACM0", Link::Connected, now - 5_000_000, &["gyro"]),
            source(
                "/dev/ttyUSB0",
                Link::Lost("the device disappeared".to_owned()),
                now - 4_000_000_000,
                &["attitude", "baseline"],
            ),
        ],
        warnings: vec![
            "/dev/ttyUSB0: RELPOSNED baseline 0.92 m against 1.20 m in the aircraft file; not used"
                .to_owned(),
        ],
    };
    let (w, h) = (1024, 700);
    let img = gpu
        .render_ui(w, h, |ui| {
            let _ = live_ui(ui, &snap, false, false);
        })
        .unwrap();
    check_snapshot("live-source-lost", img, w, h).unwrap();
}

/// The status lines (replay and live windows, the page's replay) name the mode and, with
/// adaptive noise, the factor on the gyro's noise when it is not 1.
#[test]
fn the_status_line_says_the_adapted_noise() {
    use glass_core::{Estimate, Euler};
    use glass_display::ui::mode_label;
    let mut e = Estimate {
        time_ns: Some(1),
        attitude: Euler::from_degrees(10.0, 0.0, 0.0),
        bias_rad_per_sec: [0.0; 3],
        mode: Mode::Aided,
        sigma_rad: [0.001; 3],
        coast_secs: 0.0,
        aided: [true; 3],
        noise_scale: None,
        gyro_scale_error: None,
        gyro_cross_axis: None,
        heading_rate_rad_per_sec: None,
    };
    assert_eq!(mode_label(&e), "AIDED");
    e.noise_scale = Some(1.02);
    assert_eq!(mode_label(&e), "AIDED");
    e.noise_scale = Some(6.727);
    assert_eq!(mode_label(&e), "AIDED  gyro noise ×6.7");
    e.noise_scale = Some(0.25);
    e.mode = Mode::Coasting;
    assert_eq!(mode_label(&e), "COASTING  gyro noise ×0.2");
    // The page's live view: the factor travels in the box's state and is said the same way.
    let state = glass_display::wire::State::of_estimate(Some(&e), 0.01, None);
    let text = serde_json::to_string(&state).unwrap();
    assert!(text.contains("\"noise_scale\":0.25"), "{text}");
    let back: glass_display::wire::State = serde_json::from_str(&text).unwrap();
    assert_eq!(
        glass_display::ui::noise_note(back.noise_scale).as_deref(),
        Some("gyro noise ×0.2")
    );
    e.noise_scale = None;
    let text = serde_json::to_string(&glass_display::wire::State::of_estimate(
        Some(&e),
        0.01,
        None,
    ))
    .unwrap();
    assert!(!text.contains("noise_scale"), "{text}");
}
