//! Where the director's overlay shaders run: small disjoint quads around each rung, chevron,
//! roll-scale stretch, the bank pointer and the aircraft symbol, worked out on the CPU each
//! frame.
//!
//! A CPU rasteriser pays for every pixel a fragment shader covers, so the ladder and the
//! marks are not drawn over the whole director. The shaders still decide every pixel's
//! coverage exactly; the quads only have to contain every pixel whose coverage is not zero,
//! with a margin, and must not overlap (blending a pixel twice would change it).

use glam::{Mat3, Vec2, Vec3};

/// Vertices (pixels from the director's centre, y down) of each overlay pipeline's quads, two
/// triangles a quad, back to back: ladder, roll scale, bank pointer and slip bar, symbol.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pieces {
    /// All vertices.
    pub vertices: Vec<[f32; 2]>,
    /// How many of them belong to each pipeline, in order.
    pub counts: [u32; 4],
}

/// Most vertices a frame can have (the vertex buffer's size).
pub const MAX_VERTICES: usize = 2048;

/// Extra pixels around every piece's sampled extent: covers the shaders' anti-aliasing
/// (≤ 2.5 px from a shape's centre line or edge) and the curvature between samples.
const PAD: f32 = 4.0;

/// Pushes the quad `origin + ax·[a0, a1] + ay·[b0, b1]` (ay ⟂ ax).
fn quad(out: &mut Vec<[f32; 2]>, origin: Vec2, ax: Vec2, a: (f32, f32), b: (f32, f32)) {
    let ay = ax.perp();
    let p = |s: f32, t: f32| {
        let v = origin + ax * s + ay * t;
        [v.x, v.y]
    };
    let (p00, p10, p01, p11) = (p(a.0, b.0), p(a.1, b.0), p(a.0, b.1), p(a.1, b.1));
    out.extend_from_slice(&[p00, p10, p01, p01, p10, p11]);
}

/// An axis-aligned rectangle `[x0, y0, x1, y1]` as a quad.
fn rect(out: &mut Vec<[f32; 2]>, r: [f32; 4]) {
    quad(out, Vec2::ZERO, Vec2::X, (r[0], r[2]), (r[1], r[3]));
}

/// The ladder's features as boxes in the shader's own angles: elevation range (degrees) and
/// the largest |lateral| (degrees), each a little wider than the shader's coverage (`k`
/// pixels per degree).
fn ladder_features(k: f32) -> Vec<(f32, f32, f32)> {
    let mut f = Vec::with_capacity(40);
    for n in (-85i32..=85).step_by(5).filter(|n| *n != 0) {
        let half = if n % 10 == 0 { 5.0 } else { 2.5 };
        // Rung: |el − n|·k < 1.5 and |lat| < half + 0.5/k.
        f.push((n as f32 - 2.0 / k, n as f32 + 2.0 / k, half + 1.0 / k));
    }
    for c in [45.0f32, 70.0] {
        // Chevron arms: |el − arm| < 4.25/k with arm between c − 4 and c + 1 (mirrored below).
        let (lo, hi) = (c - 4.0 - 5.0 / k, c + 1.0 + 5.0 / k);
        f.push((lo, hi, 5.0 + 1.0 / k));
        f.push((-hi, -lo, 5.0 + 1.0 / k));
    }
    f
}

/// Disjoint quads containing the pitch ladder and chevrons as `fs_ladder` draws them, for
/// `c` = `nav_from_body`, heading `yaw` (rad), `k` pixels per degree and a director whose
/// half-diagonal is `reach` pixels.
fn ladder(out: &mut Vec<[f32; 2]>, c: Mat3, yaw: f32, k: f32, reach: f32) {
    let body_from_nav = c.transpose();
    let (sy, cy) = yaw.sin_cos();
    let heading = Vec3::new(cy, sy, 0.0);
    let across = Vec3::new(-sy, cy, 0.0);
    let up = Vec3::new(0.0, 0.0, -1.0);
    // Focal length of the shader's gnomonic view, pixels.
    let f = k.to_degrees();
    // Screen direction of world "up" through the centre: rungs lie across it.
    let up_body = body_from_nav * up;
    let along = Vec2::new(up_body.y, up_body.z)
        .try_normalize()
        .unwrap_or(Vec2::new(0.0, -1.0));
    let side = along.perp();
    // Elevation of the view's centre, and how far from it the director reaches (degrees).
    let centre_el = (-c.x_axis.z).clamp(-1.0, 1.0).asin().to_degrees();
    let view = (reach / f).atan().to_degrees() + 3.0;
    let limit = reach + PAD;
    let mut spans: Vec<[f32; 4]> = Vec::new();
    for (el0, el1, lat_max) in ladder_features(k) {
        if el1 < centre_el - view || el0 > centre_el + view {
            continue;
        }
        let mut span = [f32::MAX, f32::MIN, f32::MAX, f32::MIN];
        for i in 0..=4 {
            let el = (el0 + (el1 - el0) * i as f32 / 4.0)
                .clamp(-90.0, 90.0)
                .to_radians();
            let (se, ce) = el.sin_cos();
            for j in 0..=40 {
                let lat = (-lat_max + 2.0 * lat_max * j as f32 / 40.0).to_radians();
                // The shader's lateral is dot(direction, across) in radians.
                let s = lat.clamp(-ce, ce);
                let h = (ce * ce - s * s).max(0.0).sqrt();
                for branch in [h, -h] {
                    let body = body_from_nav * (heading * branch + across * s + up * se);
                    if body.x < 0.05 {
                        continue;
                    }
                    let p = Vec2::new(body.y, body.z) / body.x * f;
                    let (a, b) = (p.dot(along), p.dot(side));
                    span[0] = span[0].min(a.clamp(-limit, limit));
                    span[1] = span[1].max(a.clamp(-limit, limit));
                    span[2] = span[2].min(b.clamp(-limit, limit));
                    span[3] = span[3].max(b.clamp(-limit, limit));
                }
            }
        }
        if span[0] <= span[1] {
            spans.push([span[0] - PAD, span[1] + PAD, span[2] - PAD, span[3] + PAD]);
        }
    }
    // Merge spans that overlap along "up", so no pixel is covered twice.
    spans.sort_by(|x, y| x[0].total_cmp(&y[0]));
    let mut merged: Vec<[f32; 4]> = Vec::with_capacity(spans.len());
    for s in spans {
        match merged.last_mut() {
            Some(m) if s[0] <= m[1] => {
                m[1] = m[1].max(s[1]);
                m[2] = m[2].min(s[2]);
                m[3] = m[3].max(s[3]);
            }
            _ => merged.push(s),
        }
    }
    for m in merged {
        quad(out, Vec2::ZERO, along, (m[0], m[1]), (m[2], m[3]));
    }
}

/// Columns containing the roll scale's arc (±60° at radius `r`) and its ticks (out to
/// `r + 0.06·m`), clipped to the band `[x0, y0, x1, y1]`.
fn scale(out: &mut Vec<[f32; 2]>, r: f32, m: f32, band: [f32; 4]) {
    let width = ((band[2] - band[0]) / 40.0).max(16.0);
    let columns = ((band[2] - band[0]) / width).ceil().max(1.0) as usize;
    let mut ys = vec![(f32::MAX, f32::MIN); columns];
    let mut add = |p: Vec2| {
        // A point's anti-aliased surroundings reach PAD into the neighbouring columns.
        let first = ((p.x - PAD - band[0]) / width).floor().max(0.0) as usize;
        let last = ((p.x + PAD - band[0]) / width).floor();
        if last < 0.0 {
            return;
        }
        for y in ys
            .iter_mut()
            .take((last as usize + 1).min(columns))
            .skip(first)
        {
            y.0 = y.0.min(p.y);
            y.1 = y.1.max(p.y);
        }
    };
    let dir = |deg: f32| {
        let (s, c) = deg.to_radians().sin_cos();
        Vec2::new(s, -c)
    };
    for i in 0..=480 {
        add(dir(-60.0 + i as f32 * 0.25) * r);
    }
    for (t, long) in [
        (0.0f32, true),
        (10.0, false),
        (20.0, false),
        (30.0, true),
        (45.0, false),
        (60.0, true),
    ] {
        let len = if long { 0.06 } else { 0.035 } * m;
        for sign in [-1.0, 1.0] {
            for i in 0..=32 {
                add(dir(sign * t) * (r + len * i as f32 / 32.0));
            }
        }
    }
    for (i, (lo, hi)) in ys.into_iter().enumerate() {
        if lo > hi {
            continue;
        }
        let x0 = band[0] + i as f32 * width;
        let x1 = (x0 + width).min(band[2]);
        let (y0, y1) = ((lo - PAD).max(band[1]), (hi + PAD).min(band[3]));
        if y1 > y0 {
            rect(out, [x0, y0, x1, y1]);
        }
    }
}

/// Everything the overlay pipelines draw for one frame. `pointer` is the bank pointer's and
/// slip bar's bounding box `[x0, y0, x1, y1]`; `m` the director's smaller side, `r` the roll
/// scale's radius, all in pixels from the centre.
#[must_use]
pub fn pieces(c: Mat3, yaw: f32, k: f32, size: Vec2, pointer: [f32; 4]) -> Pieces {
    let m = size.x.min(size.y);
    let r = 0.40 * m;
    let mut v = Vec::with_capacity(512);
    let mut counts = [0u32; 4];
    let mut done = 0;
    let mut close = |v: &Vec<[f32; 2]>, i: usize| {
        counts[i] = (v.len() - done) as u32;
        done = v.len();
    };
    ladder(&mut v, c, yaw, k, size.length() * 0.5);
    close(&v, 0);
    let outer = r + 0.07 * m;
    scale(
        &mut v,
        r,
        m,
        [
            -outer * 0.9,
            -outer,
            outer * 0.9,
            -0.45 * (r - 0.09 * m) + 2.0,
        ],
    );
    close(&v, 1);
    rect(&mut v, pointer);
    close(&v, 2);
    // The symbol: two wings (each with its drop) and the centre square, apart.
    let (wing_in, wing_out, th) = (0.10 * m, 0.30 * m, 0.012 * m);
    let (top, bottom) = (-th * 0.5 - PAD, 0.035 * m + th * 0.5 + PAD);
    rect(
        &mut v,
        [
            -wing_out - th * 0.5 - PAD,
            top,
            -wing_in + th * 0.5 + PAD,
            bottom,
        ],
    );
    rect(
        &mut v,
        [
            wing_in - th * 0.5 - PAD,
            top,
            wing_out + th * 0.5 + PAD,
            bottom,
        ],
    );
    let dot = 0.012 * m + PAD;
    rect(&mut v, [-dot, -dot, dot, dot]);
    close(&v, 3);
    if v.len() > MAX_VERTICES {
        // Cannot happen for the feature counts above; never overrun the buffer.
        v.truncate(MAX_VERTICES);
        counts = [MAX_VERTICES as u32, 0, 0, 0];
    }
    Pieces {
        vertices: v,
        counts,
    }
}

/// One quad over the whole director (`size` pixels) for every overlay pipeline: the slow
/// reference [`pieces`] is tested against.
#[must_use]
pub fn whole(size: Vec2) -> Pieces {
    let h = size * 0.5 + Vec2::splat(1.0);
    let mut v = Vec::with_capacity(24);
    for _ in 0..4 {
        rect(&mut v, [-h.x, -h.y, h.x, h.y]);
    }
    Pieces {
        vertices: v,
        counts: [6; 4],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quads(v: &[[f32; 2]]) -> Vec<[Vec2; 4]> {
        v.chunks(6)
            .map(|q| {
                [
                    Vec2::from(q[0]),
                    Vec2::from(q[1]),
                    Vec2::from(q[2]),
                    Vec2::from(q[5]),
                ]
            })
            .collect()
    }

    fn inside(q: &[Vec2; 4], p: Vec2) -> bool {
        // q: p00, p10, p01, p11 of a parallelogram.
        let (o, ea, eb) = (q[0], q[1] - q[0], q[2] - q[0]);
        let d = p - o;
        let s = d.dot(ea) / ea.length_squared();
        let t = d.dot(eb) / eb.length_squared();
        (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t)
    }

    #[test]
    fn quads_never_overlap_at_any_attitude() {
        let size = Vec2::new(1280.0, 720.0);
        let k = size.y / 48.0;
        for i in 0..200 {
            let f = i as f32;
            let c = Mat3::from_euler(
                glam::EulerRot::ZYX,
                f * 0.37,
                (f * 0.173).sin() * std::f32::consts::FRAC_PI_2,
                f * 0.61,
            );
            let p = pieces(c, f * 0.37, k, size, [-30.0, -300.0, 30.0, -240.0]);
            let total: u32 = p.counts.iter().sum();
            assert_eq!(total as usize, p.vertices.len());
            // Test points on a grid: none may be in two quads of one pipeline.
            let mut start = 0;
            for n in p.counts {
                let qs = quads(&p.vertices[start..start + n as usize]);
                start += n as usize;
                for y in (-360..360).step_by(7) {
                    for x in (-640..640).step_by(7) {
                        let pt = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                        let hits = qs.iter().filter(|q| inside(q, pt)).count();
                        assert!(hits <= 1, "frame {i}: {pt} in {hits} quads");
                    }
                }
            }
        }
    }

    #[test]
    fn level_ladder_covers_the_visible_rungs_only() {
        let size = Vec2::new(1280.0, 720.0);
        let k = size.y / 48.0;
        let p = pieces(Mat3::IDENTITY, 0.0, k, size, [0.0; 4]);
        let qs = quads(&p.vertices[..p.counts[0] as usize]);
        // ±24° of view: rungs at ±5 … ±20 are on screen, each its own quad (rungs further
        // out get quads off the screen, which cost nothing).
        let on_screen = qs
            .iter()
            .filter(|q| q.iter().any(|c| c.y.abs() < 360.0))
            .count();
        assert_eq!(on_screen, 8, "{} quads", qs.len());
        // The 10° rung's centre and ends (±5° lateral) are inside a quad; a point between
        // rungs is not.
        for p in [
            Vec2::new(0.0, -10.0 * k),
            Vec2::new(5.0 * k, -10.0 * k),
            Vec2::new(-5.0 * k, -10.0 * k),
        ] {
            assert!(qs.iter().any(|q| inside(q, p)), "{p}");
        }
        assert!(!qs.iter().any(|q| inside(q, Vec2::new(0.0, -7.5 * k))));
    }
}
