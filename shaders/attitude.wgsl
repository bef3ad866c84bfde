// Attitude director: sky and ground, horizon line, pitch ladder with chevrons, roll scale and
// bank pointer, slip indicator, fixed aircraft symbol, and the ATT FAIL cross.
//
// Several entry points of one pipeline family, because a CPU rasteriser runs every
// instruction (both sides of a branch) on every pixel it covers: `fs_main` draws the world
// (sky, ground, horizon) over the whole director; `fs_ladder` the pitch ladder and chevrons,
// `fs_scale`, `fs_pointer` and `fs_symbol` the fixed marks, with premultiplied alpha, each
// only on small quads around its shapes (`vs_quads`, worked out on the CPU); `fs_fail` the
// ATT FAIL cross.

struct Uniforms {
    // Viewport in framebuffer pixels: x, y, width, height.
    rect: vec4<f32>,
    // nav_from_body rotation, columns (xyz; w unused).
    c0: vec4<f32>,
    c1: vec4<f32>,
    c2: vec4<f32>,
    // pixels per degree, slip bar shown (0/1), brightness (1 day, < 1 night), unused.
    params: vec4<f32>,
    // Worked out once a frame on the CPU: the horizontal unit vector across the heading
    // (xyz), and the bank pointer's tip and base corners and the slip bar's centre, in
    // pixels from the centre (xy pairs).
    across: vec4<f32>,
    pointer_tip_left: vec4<f32>,
    pointer_right_slip: vec4<f32>,
    // cos and sin of the roll.
    roll_cs: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

// Set when the pipeline is made: the target is sRGB (the hardware encodes, so hand it linear
// values). A constant, not a uniform: a CPU rasteriser would run both sides of a branch.
override SRGB_TARGET: bool = false;

struct VsOut {
    @builtin(position) pos: vec4<f32>,
};

// A full-screen triangle from the vertex index.
@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VsOut {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    var out: VsOut;
    out.pos = vec4<f32>(x, y, 0.0, 1.0);
    return out;
}

const SKY: vec3<f32> = vec3<f32>(0.05, 0.42, 0.84);
const SKY_HIGH: vec3<f32> = vec3<f32>(0.02, 0.24, 0.58);
const GROUND: vec3<f32> = vec3<f32>(0.52, 0.32, 0.10);
const GROUND_LOW: vec3<f32> = vec3<f32>(0.32, 0.19, 0.05);
const WHITE: vec3<f32> = vec3<f32>(1.0, 1.0, 1.0);
const YELLOW: vec3<f32> = vec3<f32>(1.0, 0.84, 0.0);
const BLACK: vec3<f32> = vec3<f32>(0.0, 0.0, 0.0);
const RED: vec3<f32> = vec3<f32>(0.92, 0.08, 0.08);
const PI: f32 = 3.14159265;
const DEG: f32 = 0.017453292;

// Coverage of a shape whose signed distance (pixels, negative inside) is `d`.
fn cover(d: f32) -> f32 {
    return clamp(0.5 - d, 0.0, 1.0);
}

// Distance from p to the segment a-b, pixels.
fn segment(p: vec2<f32>, a: vec2<f32>, b: vec2<f32>) -> f32 {
    let pa = p - a;
    let ba = b - a;
    let h = clamp(dot(pa, ba) / dot(ba, ba), 0.0, 1.0);
    return length(pa - ba * h);
}

// Signed distance to a triangle (negative inside).
fn triangle(p: vec2<f32>, a: vec2<f32>, b: vec2<f32>, c: vec2<f32>) -> f32 {
    let d = min(min(segment(p, a, b), segment(p, b, c)), segment(p, c, a));
    let s1 = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    let s2 = (c.x - b.x) * (p.y - b.y) - (c.y - b.y) * (p.x - b.x);
    let s3 = (a.x - c.x) * (p.y - c.y) - (a.y - c.y) * (p.x - c.x);
    let inside = (s1 >= 0.0 && s2 >= 0.0 && s3 >= 0.0) || (s1 <= 0.0 && s2 <= 0.0 && s3 <= 0.0);
    return select(d, -d, inside);
}

fn to_target(c: vec3<f32>) -> vec4<f32> {
    let g = c * u.params.z;
    if (SRGB_TARGET) {
        // sRGB target: hand the hardware linear values.
        let lo = g / 12.92;
        let hi = pow((g + 0.055) / 1.055, vec3<f32>(2.4));
        return vec4<f32>(select(hi, lo, g <= vec3<f32>(0.04045)), 1.0);
    }
    return vec4<f32>(g, 1.0);
}

// asin to 2e-8 rad (Abramowitz & Stegun 4.4.46): cheaper than the library call on a CPU
// rasteriser, where every pixel pays for it.
fn fast_asin(x: f32) -> f32 {
    let a = abs(x);
    var p = -0.0012624911;
    p = p * a + 0.0066700901;
    p = p * a - 0.0170881256;
    p = p * a + 0.0308918810;
    p = p * a - 0.0501743046;
    p = p * a + 0.0889789874;
    p = p * a - 0.2145988016;
    p = p * a + 1.5707963050;
    let r = 1.5707963268 - sqrt(1.0 - a) * p;
    return select(r, -r, x < 0.0);
}

// `color` with coverage `a` over premultiplied `dst`.
fn over(dst: vec4<f32>, color: vec3<f32>, a: f32) -> vec4<f32> {
    return vec4<f32>(color * a, a) + dst * (1.0 - a);
}

// Premultiplied colour to the target (brightness, encoding).
fn premultiplied(out: vec4<f32>) -> vec4<f32> {
    if (out.a <= 0.0) {
        return vec4<f32>(0.0, 0.0, 0.0, 0.0);
    }
    let c = to_target(out.rgb / out.a);
    return vec4<f32>(c.rgb * out.a, out.a);
}

// The direction a pixel looks along, in NED: a gnomonic view, so the horizon (a great
// circle) is a straight line at any attitude.
fn look(p: vec2<f32>, k: f32) -> vec3<f32> {
    let f = k / DEG;
    return normalize(u.c0.xyz + u.c1.xyz * (p.x / f) + u.c2.xyz * (p.y / f));
}

// ATT FAIL: no attitude at all, a red cross (a pipeline of its own, chosen on the CPU).
@fragment
fn fs_fail(in: VsOut) -> @location(0) vec4<f32> {
    let size = u.rect.zw;
    let p = in.pos.xy - u.rect.xy - size * 0.5;
    let m = min(size.x, size.y);
    let a = vec2<f32>(-0.42, -0.42) * size;
    let b = vec2<f32>(0.42, 0.42) * size;
    let c = vec2<f32>(0.42, -0.42) * size;
    let d = vec2<f32>(-0.42, 0.42) * size;
    let x = min(segment(p, a, b), segment(p, c, d)) - 0.012 * m;
    return to_target(mix(vec3<f32>(0.06, 0.06, 0.06), RED, cover(x)));
}

// The world: sky and ground, shaded with the height above the horizon, and the horizon
// line. No inverse trigonometry: near the horizon the vertical component is the elevation.
@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let size = u.rect.zw;
    let p = in.pos.xy - u.rect.xy - size * 0.5;
    let k = u.params.x;
    // Only the vertical component is needed: the rotated ray's z over the ray's length (a
    // rotation keeps it), a handful of multiply-adds a pixel.
    let f = k / DEG;
    let x = p.x / f;
    let y = p.y / f;
    let up = -(u.c0.z + u.c1.z * x + u.c2.z * y) * inverseSqrt(1.0 + x * x + y * y);
    var col = select(mix(GROUND, GROUND_LOW, -up), mix(SKY, SKY_HIGH, up), up >= 0.0);
    // Horizon line, 2 px: `up` is the elevation in radians there.
    col = mix(col, WHITE, cover(abs(up) * (k / DEG) - 1.0));
    return to_target(col);
}

// The overlay's quads (see src/render/pieces.rs): vertices in pixels from the director's
// centre, y down, to its clip space.
@vertex
fn vs_quads(@location(0) px: vec2<f32>) -> VsOut {
    let half = u.rect.zw * 0.5;
    var out: VsOut;
    out.pos = vec4<f32>(px.x / half.x, -px.y / half.y, 0.0, 1.0);
    return out;
}

// Pitch ladder every 5° (long rungs every 10°, to 85°) and chevrons at ±45° and ±70°, in
// the direction's own angles: elevation and lateral angle from the heading plane.
@fragment
fn fs_ladder(in: VsOut) -> @location(0) vec4<f32> {
    let size = u.rect.zw;
    let p = in.pos.xy - u.rect.xy - size * 0.5;
    let k = u.params.x;
    let ned = look(p, k);
    // Elevation, well conditioned everywhere: from the vertical component near the horizon,
    // from the horizontal one near the zenith and nadir.
    let up = clamp(-ned.z, -1.0, 1.0);
    let steep = abs(up) > 0.7;
    let s0 = fast_asin(select(up, min(length(ned.xy), 1.0), steep));
    let el = select(s0, sign(up) * (1.5707963268 - s0), steep) / DEG;
    // Lateral angle from the heading plane: only needed within 6°, where sin x = x.
    let lat = dot(ned, u.across.xyz) / DEG;
    var out = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    let n = round(el / 5.0) * 5.0;
    let long = abs(n - round(n / 10.0) * 10.0) < 0.5;
    let half = select(2.5, 5.0, long);
    let rung = select(0.0, 1.0, abs(n) > 0.5 && abs(n) < 87.0);
    out = over(out, WHITE, rung * cover(max(abs(el - n) * k - 1.0, (abs(lat) - half) * k)));
    let sg = sign(el);
    let c = select(45.0, 70.0, abs(el) > 57.5) * sg;
    let arm = c - sg * 4.0 + sg * abs(lat);
    let chevron = select(0.0, 1.0, abs(el) > 38.0);
    out = over(out, RED, chevron * cover(max(abs(el - arm) * k * 0.7071 - 2.5, (abs(lat) - 5.0) * k)));
    return premultiplied(out);
}

// The fixed roll scale: ticks at 0, ±10, ±20, ±30, ±45, ±60 degrees on an arc.
@fragment
fn fs_scale(in: VsOut) -> @location(0) vec4<f32> {
    let size = u.rect.zw;
    let p = in.pos.xy - u.rect.xy - size * 0.5;
    let m = min(size.x, size.y);
    var out = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    let r = 0.40 * m;
    let radius = length(p);
    let ap = atan2(p.x, -p.y);
    // The nearest tick to this pixel's angle only.
    let a_deg = abs(ap) / DEG;
    var t = 60.0;
    if (a_deg < 52.5) { t = 45.0; }
    if (a_deg < 37.5) { t = 30.0; }
    if (a_deg < 25.0) { t = 20.0; }
    if (a_deg < 15.0) { t = 10.0; }
    if (a_deg < 5.0) { t = 0.0; }
    let a = t * sign(ap) * DEG;
    let len = select(0.035, 0.06, t == 30.0 || t == 60.0 || t == 0.0) * m;
    let dir = vec2<f32>(sin(a), -cos(a));
    out = over(out, WHITE, cover(segment(p, dir * r, dir * (r + len)) - 1.2));
    // The arc between ±60°.
    let on_arc = select(0.0, 1.0, abs(ap) <= 60.0 * DEG);
    out = over(out, WHITE, on_arc * cover(abs(radius - r) - 1.0));
    return premultiplied(out);
}

// The bank pointer, pointing to the sky and turning with the roll (corners worked out on the
// CPU), and the slip/skid bar under it, displaced by the lateral acceleration.
@fragment
fn fs_pointer(in: VsOut) -> @location(0) vec4<f32> {
    let size = u.rect.zw;
    let p = in.pos.xy - u.rect.xy - size * 0.5;
    let m = min(size.x, size.y);
    var out = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    let tri = triangle(p, u.pointer_tip_left.xy, u.pointer_tip_left.zw, u.pointer_right_slip.xy);
    out = over(out, BLACK, cover(tri - 1.5));
    out = over(out, WHITE, cover(tri));
    let d0 = p - u.pointer_right_slip.zw;
    let cs = u.roll_cs.xy;
    let q = vec2<f32>(cs.x * d0.x - cs.y * d0.y, cs.y * d0.x + cs.x * d0.y);
    let box = max(abs(q.x) - 0.03 * m, abs(q.y) - 0.008 * m);
    let shown = u.params.y;
    out = over(out, BLACK, shown * cover(box - 1.5));
    out = over(out, WHITE, shown * cover(box));
    return premultiplied(out);
}

// The fixed aircraft symbol: wings and centre square, yellow with black outline.
@fragment
fn fs_symbol(in: VsOut) -> @location(0) vec4<f32> {
    let size = u.rect.zw;
    let p = in.pos.xy - u.rect.xy - size * 0.5;
    let m = min(size.x, size.y);
    var out = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    let wing_in = 0.10 * m;
    let wing_out = 0.30 * m;
    let th = 0.012 * m;
    let lw = min(segment(p, vec2<f32>(-wing_out, 0.0), vec2<f32>(-wing_in, 0.0)),
                 segment(p, vec2<f32>(-wing_in, 0.0), vec2<f32>(-wing_in, 0.035 * m)));
    let rw = min(segment(p, vec2<f32>(wing_out, 0.0), vec2<f32>(wing_in, 0.0)),
                 segment(p, vec2<f32>(wing_in, 0.0), vec2<f32>(wing_in, 0.035 * m)));
    let dot_d = max(abs(p.x), abs(p.y)) - 0.012 * m;
    let sym = min(min(lw, rw) - th * 0.5, dot_d);
    out = over(out, BLACK, cover(sym - 2.0));
    out = over(out, YELLOW, cover(sym));
    return premultiplied(out);
}
