//! Attitude parameterisations and angle conventions shared by the whole crate.
//!
//! Frames as in the conventions: body x forward, y right wing, z down; navigation frame
//! North-East-Down. Attitude is 3-2-1 Euler (yaw ψ, pitch θ, roll φ) at the edges and a unit
//! quaternion `nav_from_body` inside the filter. See [`euler_rate_matrix`] for the paper's
//! equation (5).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// 3-2-1 Euler angles in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Euler {
    /// Heading about NED z, radians.
    pub yaw_rad: f64,
    /// Nose-up angle about the once-rotated y axis, radians.
    pub pitch_rad: f64,
    /// Right-wing-down angle about body x, radians.
    pub roll_rad: f64,
}

impl Euler {
    /// Angles given in degrees, as at the edges of the program.
    #[must_use]
    pub fn from_degrees(yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Self {
        Self {
            yaw_rad: yaw_deg.to_radians(),
            pitch_rad: pitch_deg.to_radians(),
            roll_rad: roll_deg.to_radians(),
        }
    }

    /// `[yaw, pitch, roll]` in degrees, yaw in [0, 360), pitch in [−90, 90], roll in (−180, 180].
    #[must_use]
    pub fn to_degrees_normalized(&self) -> [f64; 3] {
        let n = self.normalized();
        [
            n.yaw_rad.to_degrees().rem_euclid(360.0) % 360.0,
            n.pitch_rad.to_degrees(),
            n.roll_rad.to_degrees(),
        ]
    }

    /// The same orientation with pitch folded into [−π/2, π/2], yaw in [0, 2π) and roll in
    /// (−π, π]. A pitch beyond ±90° is the same attitude as (ψ+π, π−θ, φ+π).
    #[must_use]
    pub fn normalized(&self) -> Self {
        let mut yaw = self.yaw_rad;
        let mut pitch = wrap_pi(self.pitch_rad);
        let mut roll = self.roll_rad;
        if pitch > PI / 2.0 {
            pitch = PI - pitch;
            yaw += PI;
            roll += PI;
        } else if pitch < -PI / 2.0 {
            pitch = -PI - pitch;
            yaw += PI;
            roll += PI;
        }
        Self {
            yaw_rad: wrap_two_pi(yaw),
            pitch_rad: pitch,
            roll_rad: wrap_pi(roll),
        }
    }

    /// Rotation `nav_from_body` for these angles: `Rz(ψ)·Ry(θ)·Rx(φ)`.
    #[must_use]
    pub fn to_quaternion(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(self.roll_rad, self.pitch_rad, self.yaw_rad)
    }

    /// Euler angles of a rotation `nav_from_body`, normalized as in [`Euler::normalized`].
    /// Well defined (finite) at ±90° pitch, where yaw and roll are split arbitrarily.
    #[must_use]
    pub fn from_quaternion(q: &UnitQuaternion<f64>) -> Self {
        Self::from_rotation_matrix(q.to_rotation_matrix().matrix())
    }

    /// Angles of a rotation matrix `nav_from_body`, already in range (yaw in [0, 2π),
    /// pitch in [−π/2, π/2], roll in (−π, π]).
    #[must_use]
    #[inline]
    pub fn from_rotation_matrix(m: &Matrix3<f64>) -> Self {
        // Not nalgebra's `euler_angles`: its `asin` pitch and yaw/roll ratios turn to noise
        // within a few ulps of ±90° (seen: a 3° error on an exactly vertical up-line).
        // The entries are at most 1: no `hypot` is needed against overflow.
        // Below 30° of pitch `asin` of the entry is as exact and needs no square root (the
        // angles come once per gyro sample, and the pitch's is the longest chain).
        if m[(2, 0)].abs() <= 0.5 {
            return Self::wrapped(
                atan2(m[(1, 0)], m[(0, 0)]),
                asin_small(-m[(2, 0)]),
                atan2(m[(2, 1)], m[(2, 2)]),
            );
        }
        let cos_pitch = (m[(0, 0)] * m[(0, 0)] + m[(1, 0)] * m[(1, 0)]).sqrt();
        let pitch = atan2(-m[(2, 0)], cos_pitch);
        let (yaw, roll) = if cos_pitch > 1e-7 {
            (atan2(m[(1, 0)], m[(0, 0)]), atan2(m[(2, 1)], m[(2, 2)]))
        } else if m[(2, 0)] < 0.0 {
            // Nose straight up: only φ − ψ is defined; report it all as roll.
            (0.0, atan2(m[(0, 1)], m[(0, 2)]))
        } else {
            // Nose straight down: only φ + ψ is defined.
            (0.0, atan2(-m[(0, 1)], -m[(0, 2)]))
        };
        Self::wrapped(yaw, pitch, roll)
    }

    /// The angles from `atan2`'s (−π, π] (−π for a −0 numerator) into their ranges; pitch,
    /// from a non-negative denominator or `asin`, is already within ±π/2: only the signs
    /// need a turn, not a `fmod`. `+ 0.0` turns a −0 (atan2 of −0) into 0, as the wrapping
    /// always did.
    #[inline]
    fn wrapped(yaw: f64, pitch: f64, roll: f64) -> Self {
        let yaw = if yaw < 0.0 { yaw + TAU } else { yaw + 0.0 };
        Self {
            yaw_rad: if yaw >= TAU { 0.0 } else { yaw },
            pitch_rad: pitch + 0.0,
            roll_rad: if roll <= -PI { roll + TAU } else { roll + 0.0 },
        }
    }

    /// `true` when all three angles are finite numbers.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.yaw_rad.is_finite() && self.pitch_rad.is_finite() && self.roll_rad.is_finite()
    }
}

/// `atan2` in about half the time of the platform's (the estimate needs three per gyro
/// sample): fdlibm's `atan` of `min/max` of the magnitudes, then the octant. Within 2 ulp
/// of `f64::atan2` (the test checks it); zeros, infinities and NaN go to the platform's.
/// The polynomial and its split constants are fdlibm's `s_atan.c` (notice below).
#[must_use]
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    // From fdlibm's s_atan.c: "Copyright (C) 1993 by Sun Microsystems, Inc. All rights
    // reserved. Developed at SunPro, a Sun Microsystems, Inc. business. Permission to use,
    // copy, modify, and distribute this software is freely granted, provided that this
    // notice is preserved."
    const ATAN_HI: [f64; 2] = [4.636_476_090_008_061e-1, std::f64::consts::FRAC_PI_4];
    const ATAN_LO: [f64; 2] = [2.269_877_745_296_168_7e-17, 3.061_616_997_868_383e-17];
    const AT: [f64; 11] = [
        3.333_333_333_333_293e-1,
        -1.999_999_999_987_648_3e-1,
        1.428_571_427_250_346_6e-1,
        -1.111_111_040_546_235_6e-1,
        9.090_887_133_436_507e-2,
        -7.691_876_205_044_83e-2,
        6.661_073_137_387_531e-2,
        -5.833_570_133_790_573_5e-2,
        4.976_877_994_615_932_4e-2,
        -3.653_157_274_421_691_6e-2,
        1.628_582_011_536_578_2e-2,
    ];
    let (ay, ax) = (y.abs(), x.abs());
    let steep = ay > ax;
    let (lo, hi) = if steep { (ax, ay) } else { (ay, ax) };
    let sum = ay + ax;
    if hi == 0.0 || sum.is_nan() || sum > 1e300 {
        // Both zero (the signs pick 0 or π), NaN, infinite, or so large that `2·hi` below
        // could overflow: as the platform does.
        return y.atan2(x);
    }
    // atan(lo/hi), lo/hi in [0, 1]: reduced about 1/2 or 1 from 7/16 up, then the
    // polynomial. fdlibm reduces t = lo/hi to (2t − 1)/(2 + t) or (t − 1)/(t + 1); the
    // same quotients written over lo and hi take one division, not two.
    let (k, u) = if lo < 0.4375 * hi {
        (None, lo / hi)
    } else if lo < 0.6875 * hi {
        (Some(0), (2.0 * lo - hi) / (2.0 * hi + lo))
    } else {
        (Some(1), (lo - hi) / (lo + hi))
    };
    let z = u * u;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    let mut a = match k {
        None => u - u * (s1 + s2),
        Some(k) => ATAN_HI[k] - ((u * (s1 + s2) - ATAN_LO[k]) - u),
    };
    if steep {
        a = FRAC_PI_2 - a;
    }
    if x.is_sign_negative() {
        a = PI - a;
    }
    if y.is_sign_negative() { -a } else { a }
}

/// `asin(x)` for `|x| ≤ 0.5`: fdlibm's rational approximation there (`e_asin.c`, notice
/// below), within 1 ulp of the platform's, with no square root.
#[inline]
fn asin_small(x: f64) -> f64 {
    // From fdlibm's e_asin.c: "Copyright (C) 1993 by Sun Microsystems, Inc. All rights
    // reserved. Developed at SunPro, a Sun Microsystems, Inc. business. Permission to use,
    // copy, modify, and distribute this software is freely granted, provided that this
    // notice is preserved."
    const PS: [f64; 6] = [
        0.166_666_666_666_666_66,
        -0.325_565_818_622_400_9,
        0.201_212_532_134_862_93,
        -4.005_553_450_067_941e-2,
        7.915_349_942_898_145e-4,
        3.479_331_075_960_212e-5,
    ];
    const QS: [f64; 4] = [
        -2.403_394_911_734_414,
        2.020_945_760_233_505_7,
        -0.688_283_971_605_453_3,
        7.703_815_055_590_194e-2,
    ];
    let t = x * x;
    let p = t * (PS[0] + t * (PS[1] + t * (PS[2] + t * (PS[3] + t * (PS[4] + t * PS[5])))));
    let q = 1.0 + t * (QS[0] + t * (QS[1] + t * (QS[2] + t * QS[3])));
    x + x * (p / q)
}

/// Wraps an angle to (−π, π]; used for every yaw or roll difference.
#[must_use]
pub fn wrap_pi(angle_rad: f64) -> f64 {
    let w = (angle_rad + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// Wraps an angle to [0, 2π).
#[must_use]
pub fn wrap_two_pi(angle_rad: f64) -> f64 {
    let w = angle_rad.rem_euclid(TAU);
    if w >= TAU { 0.0 } else { w }
}

/// Wraps a difference in degrees to (−180, 180].
#[must_use]
pub fn wrap_deg(angle_deg: f64) -> f64 {
    wrap_pi(angle_deg.to_radians()).to_degrees()
}

/// The paper's equation (5): the matrix `f(θ, φ)` that maps body rates `[p, q, r]` to Euler
/// rates `[ψ̇, θ̇, φ̇]`. Singular at θ = ±90°.
#[must_use]
pub fn euler_rate_matrix(pitch_rad: f64, roll_rad: f64) -> Matrix3<f64> {
    let (sp, cp) = roll_rad.sin_cos();
    let ct = pitch_rad.cos();
    let tt = pitch_rad.tan();
    Matrix3::new(0.0, sp / ct, cp / ct, 0.0, cp, -sp, 1.0, sp * tt, cp * tt)
}

/// The inverse of [`euler_rate_matrix`]: maps Euler-angle changes `[δψ, δθ, δφ]` to the small
/// body-frame rotation they make. Finite at every attitude (rank 2 at θ = ±90°).
#[must_use]
pub fn body_from_euler_rates(pitch_rad: f64, roll_rad: f64) -> Matrix3<f64> {
    let (sp, cp) = roll_rad.sin_cos();
    let (st, ct) = pitch_rad.sin_cos();
    Matrix3::new(-st, 0.0, 1.0, sp * ct, cp, 0.0, cp * ct, -sp, 0.0)
}

/// `exp` of a body-frame rotation vector, with a series for the small angles of one gyro step
/// (no `sqrt`, `sin` or `cos` below 0.2 rad; error below 1e-9 there).
#[must_use]
#[inline]
pub fn quat_exp(rotation_rad: &Vector3<f64>) -> UnitQuaternion<f64> {
    let theta_sq = rotation_rad.norm_squared();
    if theta_sq < 0.04 {
        let x2 = theta_sq * 0.25;
        let w = 1.0 - x2 * 0.5 + x2 * x2 / 24.0;
        let s = 0.5 * (1.0 - x2 / 6.0 + x2 * x2 / 120.0);
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
            w,
            s * rotation_rad.x,
            s * rotation_rad.y,
            s * rotation_rad.z,
        ))
    } else {
        UnitQuaternion::from_scaled_axis(*rotation_rad)
    }
}

/// `q ⊗ exp(rotation)` renormalised to first order: one gyro step, written out so that it
/// compiles to straight-line arithmetic.
#[must_use]
pub fn rotate_by(q: &UnitQuaternion<f64>, rotation_rad: &Vector3<f64>) -> UnitQuaternion<f64> {
    renormalized(&step_unrenormalized(q, rotation_rad))
}

/// `q ⊗ exp(rotation)` with the step's own quaternion brought to unit length (it does not
/// depend on `q`, so this stays off the chain of arithmetic from one step to the next) and
/// the product left as it comes: its norm moves by rounding alone, about 1e-16 a step. The
/// filter's gyro step: [`renormalized`] every so many steps keeps the norm at 1.
#[must_use]
#[inline]
pub fn step_unrenormalized(
    q: &UnitQuaternion<f64>,
    rotation_rad: &Vector3<f64>,
) -> UnitQuaternion<f64> {
    let b = quat_exp(rotation_rad);
    let b = b.quaternion();
    // The series' norm is within 1e-9 of 1: (3 − n²)/2 brings it back without a square root.
    let s = 0.5 * (3.0 - b.norm_squared());
    let (a, b) = (q.quaternion(), b * s);
    let w = a.w * b.w - a.i * b.i - a.j * b.j - a.k * b.k;
    let i = a.w * b.i + a.i * b.w + a.j * b.k - a.k * b.j;
    let j = a.w * b.j - a.i * b.k + a.j * b.w + a.k * b.i;
    let k = a.w * b.k + a.i * b.j - a.j * b.i + a.k * b.w;
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, i, j, k))
}

/// `q` brought back to unit length from within 1e-6 of it ((3 − n²)/2, no square root).
#[must_use]
#[inline]
pub fn renormalized(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let q = q.quaternion();
    let s = 0.5 * (3.0 - q.norm_squared());
    UnitQuaternion::new_unchecked(q * s)
}

/// The rotation vector of a unit quaternion (`log`, doubled): a series below 0.1 rad, where
/// the innovations of an aligned filter live; exact above.
#[must_use]
#[inline]
pub fn rotation_vector(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let qq = q.quaternion();
    // Shortest rotation: the sign of w.
    let (w, v) = if qq.w < 0.0 {
        (-qq.w, -qq.imag())
    } else {
        (qq.w, qq.imag())
    };
    let s2 = v.norm_squared();
    if s2 < 2.5e-3 && w > 0.0 {
        // 2·atan2(s, w)/s = (2/w)·(1 − x/3 + x²/5 − x³/7), x = s²/w²: error < 1e-12 here.
        let x = s2 / (w * w);
        v * (2.0 / w * (1.0 - x / 3.0 + x * x / 5.0 - x * x * x / 7.0))
    } else {
        q.scaled_axis()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rx(a: f64) -> Matrix3<f64> {
        Matrix3::new(1.0, 0.0, 0.0, 0.0, a.cos(), -a.sin(), 0.0, a.sin(), a.cos())
    }
    fn ry(a: f64) -> Matrix3<f64> {
        Matrix3::new(a.cos(), 0.0, a.sin(), 0.0, 1.0, 0.0, -a.sin(), 0.0, a.cos())
    }
    fn rz(a: f64) -> Matrix3<f64> {
        Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0)
    }

    #[test]
    fn quaternion_is_rz_ry_rx() {
        let e = Euler::from_degrees(123.0, 21.0, -35.0);
        let by_hand = rz(e.yaw_rad) * ry(e.pitch_rad) * rx(e.roll_rad);
        let q = e.to_quaternion();
        assert!((q.to_rotation_matrix().matrix() - by_hand).norm() < 1e-12);
        let back = Euler::from_quaternion(&q);
        assert!((back.yaw_rad - e.yaw_rad).abs() < 1e-12);
        assert!((back.pitch_rad - e.pitch_rad).abs() < 1e-12);
        assert!((back.roll_rad - e.roll_rad).abs() < 1e-12);
    }

    #[test]
    fn positive_roll_puts_right_wing_down() {
        // Right wing (body +y) gets a positive NED down component for positive roll.
        let q = Euler::from_degrees(0.0, 0.0, 30.0).to_quaternion();
        let wing = q * Vector3::y();
        assert!(wing.z > 0.4);
        // Positive pitch raises the nose: body +x gets a negative down component.
        let nose = Euler::from_degrees(0.0, 10.0, 0.0).to_quaternion() * Vector3::x();
        assert!(nose.z < -0.1);
    }

    #[test]
    fn euler_round_trip_at_the_vertical() {
        for pitch in [90.0, -90.0, 89.999_999_9, -89.999_999_9, 89.99, -89.99] {
            for (yaw, roll) in [(0.0, 150.0), (254.0, 48.0), (10.0, -170.0)] {
                let q = Euler::from_degrees(yaw, pitch, roll).to_quaternion();
                let back = Euler::from_quaternion(&q).to_quaternion();
                // Within 1e-7 rad of the vertical yaw is folded into roll: error ≤ 1e-7 rad.
                let err = q.angle_to(&back);
                assert!(err < 2e-7, "{yaw} {pitch} {roll}: {err}");
            }
        }
        // Through a rotation that nalgebra's extraction gets wrong near the vertical.
        let q = Euler::from_degrees(0.0, 90.0, 150.96).to_quaternion()
            * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 1e-9, 0.0));
        let back = Euler::from_quaternion(&q).to_quaternion();
        assert!(q.angle_to(&back) < 1e-8);
    }

    #[test]
    fn wraps() {
        assert!((wrap_pi(PI) - PI).abs() < 1e-15);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-15);
        assert!((wrap_deg(358.0) + 2.0).abs() < 1e-12);
        assert!((wrap_deg(1.0 - 359.0) - 2.0).abs() < 1e-12);
        assert!(wrap_two_pi(-1e-18) < TAU);
        let e = Euler::from_degrees(10.0, 100.0, 0.0).normalized();
        assert!((e.pitch_rad.to_degrees() - 80.0).abs() < 1e-12);
        assert!((e.yaw_rad.to_degrees() - 190.0).abs() < 1e-12);
        assert!((e.roll_rad.to_degrees() - 180.0).abs() < 1e-12);
    }

    #[test]
    fn euler_rate_matrices_are_inverse() {
        let f = euler_rate_matrix(0.4, -1.1);
        let w = body_from_euler_rates(0.4, -1.1);
        assert!((f * w - Matrix3::identity()).norm() < 1e-12);
        assert!(
            body_from_euler_rates(PI / 2.0, 0.3)
                .iter()
                .all(|x| x.is_finite())
        );
    }

    #[test]
    fn asin_below_a_half_is_within_one_ulp_of_the_platform() {
        let mut worst_ulps: f64 = 0.0;
        for k in -200_000..=200_000 {
            for x in [
                f64::from(k) / 400_000.0,
                f64::from(k) * 1e-9,
                f64::from(k) * 1e-300,
            ] {
                let (ours, theirs) = (asin_small(x), x.asin());
                let ulp = theirs.abs().next_up() - theirs.abs();
                worst_ulps = worst_ulps.max((ours - theirs).abs() / ulp);
            }
        }
        assert!(worst_ulps <= 1.0, "{worst_ulps} ulp");
        assert_eq!(asin_small(-0.0).to_bits(), (-0.0f64).to_bits());
        // Either side of the switch to `atan2` at 30°, the angles agree with the exact ones.
        for pitch_deg in [
            -30.000_001,
            -29.999_999,
            29.999_999,
            30.000_001,
            30.0,
            -30.0,
        ] {
            let e =
                Euler::from_rotation_matrix(&(rz(1.0) * ry(f64::to_radians(pitch_deg)) * rx(-2.0)));
            assert!(
                (e.pitch_rad.to_degrees() - pitch_deg).abs() < 1e-12,
                "{pitch_deg}"
            );
            assert!((e.yaw_rad - 1.0).abs() < 1e-12 && (e.roll_rad + 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn atan2_is_within_two_ulp_of_the_platform() {
        let mut state = 0x1234_5678_9abc_def0_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut worst_ulps: f64 = 0.0;
        for k in 0..300_000 {
            let (y, x) = match k % 3 {
                0 => (next(), next()),
                1 => (next() * 1e-8, next()),
                _ => (next(), next() * 1e-9),
            };
            let (ours, theirs) = (atan2(y, x), y.atan2(x));
            let ulp = theirs.abs().next_up() - theirs.abs();
            worst_ulps = worst_ulps.max((ours - theirs).abs() / ulp.max(f64::MIN_POSITIVE));
        }
        // Large and tiny magnitudes take the same one-division reduction.
        for (y, x) in [
            (1e300, 6e299),
            (6e299, -1e300),
            (-3e-300, 4e-300),
            (5e-320, 7e-320),
        ] {
            let (ours, theirs) = (atan2(y, x), y.atan2(x));
            let ulp = theirs.abs().next_up() - theirs.abs();
            worst_ulps = worst_ulps.max((ours - theirs).abs() / ulp);
        }
        assert!(worst_ulps <= 2.0, "{worst_ulps} ulp");
        for (y, x) in [
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (-1.0, -0.0),
            (-1.0, -1.0),
            (0.5, f64::INFINITY),
            (1e308, 6e307),
            (-6e307, -1e308),
        ] {
            assert_eq!(atan2(y, x).to_bits(), y.atan2(x).to_bits(), "{y} {x}");
        }
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }

    #[test]
    fn angles_of_a_rotation_are_in_range_and_never_minus_zero() {
        // A yaw-only rotation has m21 = −0 in some orders of arithmetic: roll comes out 0.
        for yaw in [0.0f64, 81.28439, 179.9, -0.0] {
            let e = Euler::from_quaternion(&Euler::from_degrees(yaw, 0.0, 0.0).to_quaternion());
            for a in [e.yaw_rad, e.pitch_rad, e.roll_rad] {
                assert!(a.to_bits() != (-0.0f64).to_bits(), "{yaw}: {e:?}");
            }
            assert!((0.0..TAU).contains(&e.yaw_rad));
        }
    }

    #[test]
    fn written_out_step_and_log_match_nalgebra() {
        let q = Euler::from_degrees(123.0, -40.0, 170.0).to_quaternion();
        for v in [
            Vector3::new(0.01, -0.02, 0.03),
            Vector3::new(0.3, 0.1, -0.2),
        ] {
            let ours = rotate_by(&q, &v);
            let theirs = q * UnitQuaternion::from_scaled_axis(v);
            assert!(ours.angle_to(&theirs) < 1e-9);
            assert!((ours.norm() - 1.0).abs() < 1e-12);
            let raw = step_unrenormalized(&q, &v);
            assert!(raw.angle_to(&theirs) < 1e-9);
            assert!((raw.norm() - 1.0).abs() < 1e-12);
        }
        for v in [
            Vector3::new(1e-9, 0.0, 0.0),
            Vector3::new(0.01, -0.02, 0.03),
            Vector3::new(0.05, 0.05, -0.05),
            Vector3::new(0.5, 0.2, -1.0),
            Vector3::new(0.0, 3.0, 0.0),
        ] {
            let q = UnitQuaternion::from_scaled_axis(v);
            let back = rotation_vector(&q);
            assert!(
                (back - v).norm() < 1e-12 * v.norm().max(1.0),
                "{v:?} → {back:?}"
            );
        }
    }

    #[test]
    fn series_exp_matches_exact() {
        for v in [
            Vector3::new(0.01, -0.02, 0.03),
            Vector3::new(0.1, 0.1, -0.1),
            Vector3::new(0.5, 0.0, 0.2),
        ] {
            let a = quat_exp(&v);
            let b = UnitQuaternion::from_scaled_axis(v);
            assert!(a.angle_to(&b) < 1e-9, "{v:?}");
        }
    }
}
