//! Scalar reference math for quaternion interpolation.
//!
//! Everything in the `f32` functions is written as plain scalar arithmetic
//! (`+ - * /`, `sqrt`, `sin`, `abs`, comparisons and selects) so that it can be
//! ported line by line to a GLSL shader. Conditionals are value selects
//! (`if c { a } else { b }` on already computed values, i.e. GLSL `mix`/`?:`),
//! never early returns. The `f64` functions are the accuracy references.

use crate::cpu::trig;
use glam::{DQuat, Quat, Vec4};

/// High half of pi/2: the `f32` just below it, 1.5707963 (`0x3fc9_0fda`; GLSL
/// `uintBitsToFloat(0x3fc90fdau)`).
const PIO2_HI: f32 = f32::from_bits(0x3fc9_0fda);
/// Low half of pi/2: `pi/2 - PIO2_HI` rounded to `f32`, 7.5497894e-8 (`0x33a2_2168`).
const PIO2_LO: f32 = f32::from_bits(0x33a2_2168);
// Rational minimax approximation asin(s) ~= s + s * R(s^2) on [0, 0.5]
// (the one used by FreeBSD/musl `acosf`):
// R(z) = z * (PS0 + z * (PS1 + z * PS2)) / (1 + z * QS1).
const PS0: f32 = 1.666_658_7e-1;
const PS1: f32 = -4.274_342_2e-2;
const PS2: f32 = -8.656_363e-3;
const QS1: f32 = -7.066_296_3e-1;

/// Arc cosine in `f32`, absolute error below 2.2e-7 over `[-1, 1]`
/// (exhaustively measured against `f64::acos`).
///
/// Inputs outside `[-1, 1]` are clamped; NaN propagates.
///
/// Algorithm (FreeBSD/musl `acosf`, rewritten with selects instead of
/// branches): with `s` the argument of a single `asin` rational
/// approximation,
/// * `|x| <= 0.5`: `acos(x) = pi/2 - asin(x)`, `s = x`;
/// * `x > 0.5`: `acos(x) = 2 asin(s)`, `s = sqrt((1 - x) / 2)`;
/// * `x < -0.5`: `acos(x) = pi - 2 asin(s) = 2 (pi/2 - asin(s))`,
///   `s = sqrt((1 + x) / 2)`,
///
/// with pi/2 split into `PIO2_HI + PIO2_LO` so that the constant adds no
/// rounding error. The DirectXMath / glam form `sqrt(1 - |x|) * P7(|x|)` with
/// reflection `pi - r` for negative `x` was measured at 4.4e-7 in `f32`
/// arithmetic (rounding of the product and of `pi - r` near `x = -0.5`), over
/// the 3e-7 budget, hence this form.
#[inline]
pub fn acos_f32(x: f32) -> f32 {
    let x = x.clamp(-1.0, 1.0);
    let ax = x.abs();
    let big = ax > 0.5;
    let half_one_minus = (1.0 - ax) * 0.5; // exact for ax in [0.5, 1]
    let z = if big { half_one_minus } else { x * x };
    let s = if big { half_one_minus.sqrt() } else { x };
    let r = z * (PS0 + z * (PS1 + z * PS2)) / (1.0 + z * QS1);
    let w = s * r; // asin(s) = s + w
                   // pi/2 - asin(s), with the low half of pi/2 folded into the small term.
    let h = PIO2_HI - (s + (w - PIO2_LO));
    let far = if x < 0.0 { 2.0 * h } else { 2.0 * (s + w) };
    if big {
        far
    } else {
        h
    }
}

/// `cos` of the largest angle (between unit quaternions on S^3, i.e. half the
/// rotation angle) for which [`slerp_f32`] falls back to normalised LERP:
/// `dot > 1 - 1e-6`, i.e. `theta < sqrt(2e-6) ~= 1.414e-3` rad.
///
/// Why this value:
/// * The fallback is only *needed* when `theta` rounds to 0 (`sin theta = 0`
///   gives 0/0). In `f32` the dot product of distinct unit quaternions is
///   quantised to `1 - k * 2^-24`, so the smallest non-zero `theta` the sin
///   ratio ever sees is `acos(1 - 2^-24) ~= 3.45e-4`; above that the ratio
///   `sin(t theta) / sin(theta)` is accurate (each `sin` has ~1 ulp relative
///   error and the result depends on `theta` only to second order, so the
///   coarse quantisation of `theta` does not matter).
/// * NLERP deviates from SLERP by the angle
///   `theta^3 |t (t - 1) (2t - 1)| / 6 + O(theta^5)`. At `theta = 1.414e-3`
///   that is <= 4.5e-11 for `t` in `[0, 1]` and <= 7.1e-10 for `t` in
///   `[-0.5, 1.5]`, far below `f32` resolution (6e-8), and still < 1e-6 for
///   `|t|` up to ~9.
/// * So the threshold sits with a ~4x margin above the quantisation floor,
///   keeping `sin` arguments away from 0 (kind to less accurate GPU `sin`),
///   while costing no accuracy. glam's old `0.9995` (`theta < 0.0316`) gives
///   NLERP errors of ~8e-6 at `t = 1.5`, visible when extrapolating.
pub const LERP_DOT_THRESHOLD: f32 = 1.0 - 1.0e-6;

/// Whether `b` must be negated to lie in the hemisphere of `a`: `-1.0` when `a . b < 0`,
/// `1.0` otherwise (zero, either sign, included). Any finite lengths.
///
/// The shaders decide with the same bits in the same order, so that device and reference take
/// the same arc even when the dot product is a rounding error away from zero: each quaternion
/// is scaled by an exact power of two (not normalised: a division or square root rounds
/// differently per device), components below 2^-40 of the largest (and subnormal ones) count
/// as zero, so that no product or sum is subnormal (devices may flush those), and the dot is
/// associated as `(x x' + y y') + (z z' + w w')` without fused multiply-adds.
/// `hemisphere_sign(a, -b) == -hemisphere_sign(a, b)` unless the dot is zero, so a key fixed
/// with it is never flipped by deciding again.
#[inline]
pub fn hemisphere_sign(a: Quat, b: Quat) -> f32 {
    let (a, b) = (hemisphere_scaled(a), hemisphere_scaled(b));
    let d = (a.x * b.x + a.y * b.y) + (a.z * b.z + a.w * b.w);
    if d < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// `2^-e` for a positive `m` in the binade `[2^e, 2^(e+1))`, with `e` held to `[-126, 126]` so
/// that the factor is a normal float: `m * pow2_inverse(m)` is in `[1, 4)` and exact.
#[inline]
pub(crate) fn pow2_inverse(m: f32) -> f32 {
    let e = ((m.to_bits() >> 23) & 0xff).clamp(1, 253);
    f32::from_bits((254 - e) << 23)
}

/// `q` for the hemisphere decision: `s = q p` with `p` the power of two that brings its
/// largest |component| into `[1, 4)`, then the components of `s` below 2^-40, and those that
/// were subnormal in `q` (below 2^-126 `p`), zeroed. Every product and sum of the dot of two
/// of these is zero or a normal multiple of 2^-103, so a device that flushes subnormals
/// computes the same dot.
#[inline]
fn hemisphere_scaled(q: Quat) -> Vec4 {
    let q = Vec4::from(q);
    let p = pow2_inverse(q.abs().max_element());
    let s = q * p;
    let limit = f32::from_bits(0x2b80_0000).max(f32::MIN_POSITIVE * p); // 2^-40
    Vec4::select(s.abs().cmplt(Vec4::splat(limit)), Vec4::ZERO, s)
}

/// Spherical linear interpolation between unit quaternions `a` and `b`.
///
/// Computes `sin((1 - t) theta) / sin(theta) * a + sin(t theta) / sin(theta) * b'`
/// with `theta = acos(a . b')` and `b' = hemisphere_sign(a, b) b` (shorter arc). `t` may be
/// outside `[0, 1]`: the same great circle is followed at the same constant angular speed.
/// Below [`LERP_DOT_THRESHOLD`] the weights of normalised LERP are used instead. The result
/// is normalised to unit length. See [`slerp_arc_f32`] for accuracy and large `t`.
///
/// Inputs are assumed to be unit quaternions (not checked; non-unit inputs give
/// a unit result that is not a true SLERP). Identical inputs return that
/// quaternion and antipodal inputs (`b = -a`, the same rotation) return `a`;
/// neither gives NaN. NaN in, NaN out.
#[inline]
pub fn slerp_f32(a: Quat, b: Quat, t: f32) -> Quat {
    slerp_arc_f32(a, b * hemisphere_sign(a, b), t)
}

/// SLERP from `a` to `b` as given (no hemisphere decision: `b` is assumed to lie in `a`'s).
///
/// `sin(t theta)` and `cos(t theta)` come from the exact product of `t` and `theta`
/// ([`trig::sin_cos_mul`]), and `sin((1 - t) theta) = sin theta cos(t theta) -
/// cos theta sin(t theta)`, so no angle is rounded or overflows however large `t` is: every
/// finite `t` gives a finite unit quaternion on the great circle through `a` and `b`.
/// Accuracy against [`slerp_f64`] on the same inputs is 1e-6 for `t` in
/// [`ACCURATE_T`]; beyond it the error grows with `|t|` because `theta` itself is an `f32`
/// (off by up to ~3e-7), whatever the reduction.
#[inline]
pub fn slerp_arc_f32(a: Quat, b: Quat, t: f32) -> Quat {
    let d = a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
    let theta = acos_f32(d);
    let (s0, c0) = trig::sin_cos_small(theta);
    let (st, ct) = trig::sin_cos_mul(t, theta);
    let inv_sin = 1.0 / s0; // inf when theta == 0; discarded below
    let sa = (s0 * ct - c0 * st) * inv_sin;
    let sb = st * inv_sin;
    // The LERP weights as a + t (b - a): 1 - t and t would cancel for large t, that form
    // keeps b = a at a and b near a on the arc for any t.
    let lerp = d > LERP_DOT_THRESHOLD;
    let wa = if lerp { 1.0 } else { sa };
    let wb = if lerp { t } else { sb };
    blend_unit(a, if lerp { sub(b, a) } else { b }, wa, wb)
}

/// `b - a` component by component.
#[inline]
fn sub(b: Quat, a: Quat) -> Quat {
    Quat::from_xyzw(b.x - a.x, b.y - a.y, b.z - a.z, b.w - a.w)
}

/// Range of `t` over which [`slerp_f32`] (and the device's SLERP) is within 1e-6 of
/// [`slerp_f64`] on the same inputs: measured 4.4e-7 on the CPU and 4.8e-7 on lavapipe over
/// 4M pairs of every kind (2.2e-7 for `t` in [0, 1]; 8.2e-7 in [-1.5, 2.5], 9.4e-7 in [-2, 3],
/// 1.1e-6 in [-2.5, 3.5], 1e-5 at `|t|` = 10). The limit is `theta`, not `t` or the
/// reduction: `acos` of an `f32` dot product is off by up to ~3e-7 and the error of the result
/// grows with `|t|` times that, on any `f32` implementation.
pub const ACCURATE_T: std::ops::RangeInclusive<f32> = -1.0..=2.0;

/// Range of `t` over which [`nlerp_f32`] (and the device's NLERP) is within 1e-6 of
/// [`nlerp_f64`] on the same inputs: measured 5.6e-7 on the CPU and 4.6e-7 on lavapipe over 4M
/// pairs of every kind (8.4e-7 for random pairs with `t` in [-20, 21]).
pub const NLERP_ACCURATE_T: std::ops::RangeInclusive<f32> = -5.0..=6.0;

/// Normalised linear interpolation (NLERP) between unit quaternions, shorter arc.
///
/// Returns `normalize((1 - t) a + t b')` with `b' = hemisphere_sign(a, b) b`.
/// It follows the same great arc as SLERP but is *not* constant speed: `t` moves
/// the point at constant speed along the straight chord from `a` to `b'`, and
/// projecting the chord onto the sphere compresses the motion near the ends and
/// stretches it in the middle (the angle is `atan(t sin theta / (1 - t + t cos theta))`
/// rather than `t theta`). The deviation from SLERP is ~`theta^3 |t (t-1) (2t-1)| / 6`,
/// negligible for nearby keys and up to ~0.07 rad at `theta = pi/2`, `t` in `[0, 1]`.
/// Inputs are assumed unit. Every finite `t` gives a finite unit result (the weights are
/// scaled by a power of two before they are applied).
#[inline]
pub fn nlerp_f32(a: Quat, b: Quat, t: f32) -> Quat {
    nlerp_arc_f32(a, b * hemisphere_sign(a, b), t)
}

/// NLERP from `a` to `b` as given (no hemisphere decision).
#[inline]
pub fn nlerp_arc_f32(a: Quat, b: Quat, t: f32) -> Quat {
    // a + t (b - a), as the LERP weights of SLERP.
    blend_unit(a, sub(b, a), 1.0, t)
}

/// `wa a + wb b`, scaled to unit length.
///
/// The weights are first scaled by the power of two that brings the larger into `[1, 4)`:
/// exact, so results are the same as without it wherever that does not overflow, and any
/// finite weights (`t` up to `f32::MAX`) give a finite sum. A sum too short to normalise
/// (`|v|^2 < 2^-100`: only on the LERP path, as `a + t (b - a)` with `b = a`, or nearly, and
/// `|t| > 2^50`) gives `a` itself.
#[inline]
fn blend_unit(a: Quat, b: Quat, wa: f32, wb: f32) -> Quat {
    let s = pow2_inverse(wa.abs().max(wb.abs()));
    let (wa, wb) = (wa * s, wb * s);
    let (x, y, z, w) = (
        wa * a.x + wb * b.x,
        wa * a.y + wb * b.y,
        wa * a.z + wb * b.z,
        wa * a.w + wb * b.w,
    );
    let len2 = x * x + y * y + z * z + w * w;
    let inv_len = 1.0 / len2.sqrt();
    if len2 < f32::from_bits(0x0d80_0000) {
        // 2^-100
        a
    } else {
        Quat::from_xyzw(x * inv_len, y * inv_len, z * inv_len, w * inv_len)
    }
}

/// `f64` reference SLERP with the conventions of [`slerp_f32`]: shorter arc,
/// any `t`, unit result, std `acos`/`sin`.
///
/// Falls back to NLERP only for `a . b' > 1 - 1e-14` (`theta < 1.4e-7`, where
/// the NLERP deviation is below 1e-21 for `|t| <= 2`). Inputs are assumed unit.
pub fn slerp_f64(a: DQuat, b: DQuat, t: f64) -> DQuat {
    let sign = if a.dot(b) < 0.0 { -1.0 } else { 1.0 };
    slerp_arc_f64(a, b * sign, t)
}

/// [`slerp_f64`] from `a` to `b` as given (no hemisphere decision), for checking results
/// whose hemisphere was decided by [`hemisphere_sign`].
pub fn slerp_arc_f64(a: DQuat, b: DQuat, t: f64) -> DQuat {
    let d = a.dot(b).clamp(-1.0, 1.0);
    let (wa, wb) = if d > 1.0 - 1e-14 {
        (1.0 - t, t)
    } else {
        let theta = d.acos();
        let s = theta.sin();
        (((1.0 - t) * theta).sin() / s, (t * theta).sin() / s)
    };
    (a * wa + b * wb).normalize()
}

/// `f64` reference NLERP with the conventions of [`nlerp_f32`].
pub fn nlerp_f64(a: DQuat, b: DQuat, t: f64) -> DQuat {
    let sign = if a.dot(b) < 0.0 { -1.0 } else { 1.0 };
    nlerp_arc_f64(a, b * sign, t)
}

/// [`nlerp_f64`] from `a` to `b` as given (no hemisphere decision).
pub fn nlerp_arc_f64(a: DQuat, b: DQuat, t: f64) -> DQuat {
    (a * (1.0 - t) + b * t).normalize()
}

/// Batch form of [`slerp_f32`] with the GPU's semantics: inputs normalised first; zero or
/// non-finite quaternions and non-finite `t` are errors naming the argument and index.
pub fn slerp_each(a: &[Quat], b: &[Quat], t: &[f32]) -> crate::Result<Vec<Quat>> {
    interpolate_each(a, b, t, slerp_arc_f32)
}

/// Batch form of [`nlerp_f32`], checked like [`slerp_each`].
pub fn nlerp_each(a: &[Quat], b: &[Quat], t: &[f32]) -> crate::Result<Vec<Quat>> {
    interpolate_each(a, b, t, nlerp_arc_f32)
}

fn interpolate_each(
    a: &[Quat],
    b: &[Quat],
    t: &[f32],
    f: fn(Quat, Quat, f32) -> Quat,
) -> crate::Result<Vec<Quat>> {
    use crate::error::check_len;
    use crate::quat::unit_quat;
    use crate::Error;
    check_len("b", b.len(), "a", a.len())?;
    check_len("t", t.len(), "a", a.len())?;
    (0..a.len())
        .map(|i| {
            let qa = unit_quat(a[i], "a", Some(i))?;
            let qb = unit_quat(b[i], "b", Some(i))?;
            if !t[i].is_finite() {
                return Err(Error::invalid(
                    "t",
                    Some(i),
                    "interpolation parameter is NaN or infinite",
                ));
            }
            // The hemisphere is decided on the inputs as given, as the device does: the
            // normalised copies differ per device in the last bit.
            Ok(f(qa, qb * hemisphere_sign(a[i], b[i]), t[i]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    fn to_d(q: Quat) -> DQuat {
        DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64)
    }

    fn to_f(q: DQuat) -> Quat {
        Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
    }

    /// Uniform random unit quaternion (rejection sampling in the 4-ball), f64.
    fn rand_dquat(rng: &mut Pcg64) -> DQuat {
        loop {
            let v = DQuat::from_xyzw(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            let n2 = v.length_squared();
            if n2 > 1e-4 && n2 <= 1.0 {
                return v.normalize();
            }
        }
    }

    fn rand_unit_vec(rng: &mut Pcg64) -> DVec3 {
        loop {
            let v = DVec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            let n2 = v.length_squared();
            if n2 > 1e-4 && n2 <= 1.0 {
                return v.normalize();
            }
        }
    }

    /// `a` moved by exactly `theta` along S^3 (`a . b = cos theta`).
    fn offset_by(a: DQuat, theta: f64, rng: &mut Pcg64) -> DQuat {
        let axis = rand_unit_vec(rng);
        let s = theta.sin();
        let d = DQuat::from_xyzw(axis.x * s, axis.y * s, axis.z * s, theta.cos());
        (a * d).normalize()
    }

    /// Max component error, up to the sign of the quaternion.
    fn err_up_to_sign(p: Quat, r: DQuat) -> f64 {
        let p = to_d(p);
        let e1 = (p - r).to_array().iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let e2 = (p + r).to_array().iter().fold(0.0f64, |m, c| m.max(c.abs()));
        e1.min(e2)
    }

    /// Angle on S^3 between unit quaternions, up to sign, well conditioned.
    fn s3_angle(p: DQuat, q: DQuat) -> f64 {
        let q = if p.dot(q) < 0.0 { -q } else { q };
        2.0 * ((p - q).length() * 0.5).min(1.0).asin()
    }

    #[test]
    fn acos_dense_grid_and_edges() {
        let mut worst = 0.0f64;
        let n = 2_000_001u32;
        for i in 0..n {
            let x = (-1.0 + 2.0 * (i as f64) / ((n - 1) as f64)) as f32;
            worst = worst.max((acos_f32(x) as f64 - (x as f64).acos()).abs());
        }
        // Every float within 2^-6 of +-1 and within 2^-12 of +-0.5 (branch switch).
        let mut edge = 0.0f64;
        let mut check = |x: f32| {
            for v in [x, -x] {
                edge = edge.max((acos_f32(v) as f64 - (v as f64).acos()).abs());
            }
        };
        let lo = (1.0f32 - 1.0 / 64.0).to_bits();
        for b in lo..=1.0f32.to_bits() {
            check(f32::from_bits(b));
        }
        for b in (0.5f32 - 1.0 / 4096.0).to_bits()..=(0.5f32 + 1.0 / 4096.0).to_bits() {
            check(f32::from_bits(b));
        }
        println!("acos_f32 max abs error: grid {worst:e}, edges {edge:e}");
        assert!(worst <= 3e-7, "grid error {worst:e}");
        assert!(edge <= 3e-7, "edge error {edge:e}");
    }

    /// Every 61st `f32` bit pattern in `[-1, 1]` (~17M values, every binade and both signs;
    /// an exhaustive sweep measured the same 2.19e-7).
    #[test]
    fn acos_strided_sweep_of_all_floats() {
        let mut worst = 0.0f64;
        for b in (0..=1.0f32.to_bits()).step_by(61).chain([1.0f32.to_bits()]) {
            let x = f32::from_bits(b);
            for v in [x, -x] {
                worst = worst.max((acos_f32(v) as f64 - (v as f64).acos()).abs());
            }
        }
        println!("acos_f32 max abs error {worst:e}");
        assert!(worst <= 3e-7);
    }

    #[test]
    fn acos_clamps_and_constants() {
        assert_eq!(PIO2_HI, std::f32::consts::FRAC_PI_2.next_down());
        assert!(PIO2_HI as f64 <= std::f64::consts::FRAC_PI_2);
        assert_eq!(PIO2_LO, 7.549_789_4e-8);
        let lo = std::f64::consts::FRAC_PI_2 - PIO2_HI as f64;
        assert!((PIO2_LO as f64 - lo).abs() < 1e-14); // within 1 ulp (musl value)
        assert_eq!(acos_f32(1.0), 0.0);
        assert_eq!(acos_f32(1.0 + 1e-6), 0.0);
        assert_eq!(acos_f32(2.0), 0.0);
        let pi = std::f64::consts::PI;
        assert!((acos_f32(-1.0) as f64 - pi).abs() < 3e-7);
        assert_eq!(acos_f32(-1.0 - 1e-6), acos_f32(-1.0));
        assert_eq!(acos_f32(f32::NEG_INFINITY), acos_f32(-1.0));
        assert!(acos_f32(f32::NAN).is_nan());
        assert!((acos_f32(0.0) as f64 - pi / 2.0).abs() < 1e-7);
    }

    #[test]
    fn slerp_f64_matches_exp_log_construction() {
        // slerp(a, b, t) = a * (a^-1 b')^t, built from axis-angle in f64.
        let mut rng = Pcg64::seed_from_u64(7);
        for _ in 0..10_000 {
            let a = rand_dquat(&mut rng);
            let mut b = rand_dquat(&mut rng);
            if a.dot(b) < 0.0 {
                b = -b;
            }
            let rel = a.conjugate() * b; // w >= 0
            let v = DVec3::new(rel.x, rel.y, rel.z);
            let half = v.length().atan2(rel.w);
            let axis = v.normalize();
            for t in [0.0, 0.3, 1.0, -0.5, 1.5] {
                let s = (t * half).sin();
                let p = DQuat::from_xyzw(axis.x * s, axis.y * s, axis.z * s, (t * half).cos());
                let expect = a * p;
                let got = slerp_f64(a, -b, t); // sign of b must not matter
                assert!((got - expect).length() < 1e-12, "{got:?} {expect:?}");
            }
        }
    }

    #[test]
    fn slerp_f32_vs_f64_accuracy_and_unit_length() {
        let mut rng = Pcg64::seed_from_u64(0x5eed);
        let ts = [0.0f32, 1.0, 0.5, -0.5, 1.5];
        let mut worst = 0.0f64;
        let mut worst_case = (0.0f64, 0.0f32);
        let mut worst_len = 0.0f64;
        let mut worst_rand_t = 0.0f64;
        let n = 100_000;
        for k in 0..n {
            let a = rand_dquat(&mut rng);
            let b = match k % 10 {
                0 => offset_by(a, 1e-4, &mut rng),
                1 => offset_by(a, 1e-6, &mut rng),
                2 => offset_by(a, rng.gen_range(1e-4..3e-3), &mut rng), // around the threshold
                3 => -offset_by(a, rng.gen_range(0.0..1.0), &mut rng),  // opposite hemisphere
                4 => offset_by(
                    a,
                    std::f64::consts::FRAC_PI_2 - rng.gen_range(0.0..1e-3),
                    &mut rng,
                ),
                _ => rand_dquat(&mut rng),
            };
            let (af, bf) = (to_f(a), to_f(b));
            let (ad, bd) = (to_d(af), to_d(bf));
            let theta = s3_angle(ad, bd);
            for t in ts.iter().copied().chain([rng.gen_range(0.0f32..1.0)]) {
                let p = slerp_f32(af, bf, t);
                let r = slerp_f64(ad, bd, t as f64);
                let e = err_up_to_sign(p, r);
                if t == ts[0] || ts.contains(&t) {
                    if e > worst {
                        worst = e;
                        worst_case = (theta, t);
                    }
                } else {
                    worst_rand_t = worst_rand_t.max(e);
                }
                worst_len = worst_len.max((to_d(p).length() - 1.0).abs());
            }
        }
        // Exact dot = 1 and dot = -1.
        for _ in 0..1000 {
            let a = to_f(rand_dquat(&mut rng));
            for b in [a, -a] {
                for t in ts {
                    let p = slerp_f32(a, b, t);
                    assert!(p.is_finite());
                    let e = err_up_to_sign(p, to_d(a));
                    worst = worst.max(e);
                    worst_len = worst_len.max((to_d(p).length() - 1.0).abs());
                }
            }
        }
        println!(
            "slerp_f32 vs slerp_f64: max comp err {worst:e} (theta {}, t {}), random t {worst_rand_t:e}, max | |q|-1 | {worst_len:e}",
            worst_case.0, worst_case.1
        );
        assert!(worst <= 1e-6, "slerp error {worst:e}");
        assert!(worst_rand_t <= 1e-6, "slerp error {worst_rand_t:e}");
        assert!(worst_len <= 1e-6, "length error {worst_len:e}");
    }

    #[test]
    fn identical_and_antipodal_inputs() {
        let q = Quat::from_xyzw(0.1, -0.7, 0.3, 0.5).normalize();
        for t in [0.0, 0.25, 1.0, -3.0, 7.0] {
            for f in [slerp_f32, nlerp_f32] {
                let same = f(q, q, t);
                let anti = f(q, -q, t);
                assert!(same.is_finite() && anti.is_finite());
                assert!(err_up_to_sign(same, to_d(q)) < 2e-7, "{same:?}");
                assert!(err_up_to_sign(anti, to_d(q)) < 2e-7, "{anti:?}");
                // Antipodal: shorter arc means b is flipped to a, result is +a.
                assert!(anti.dot(q) > 0.0);
            }
        }
        assert!(slerp_f32(q, q, f32::NAN).is_nan());
    }

    #[test]
    fn shorter_arc_is_taken() {
        let mut rng = Pcg64::seed_from_u64(11);
        for _ in 0..10_000 {
            let a = rand_dquat(&mut rng);
            let b = rand_dquat(&mut rng);
            let (af, bf) = (to_f(a), to_f(b));
            let theta = s3_angle(a, b); // <= pi/2 by construction of s3_angle
            let m = to_d(slerp_f32(af, bf, 0.5));
            assert!((s3_angle(m, a) - theta / 2.0).abs() < 1e-6);
            assert!((s3_angle(m, b) - theta / 2.0).abs() < 1e-6);
            let n = to_d(nlerp_f32(af, bf, 0.5));
            assert!((s3_angle(n, a) - theta / 2.0).abs() < 1e-6); // midpoint is exact for nlerp
        }
    }

    #[test]
    fn constant_angular_speed_including_extrapolation() {
        let mut rng = Pcg64::seed_from_u64(3);
        let mut worst = 0.0f64;
        let mut nlerp_dev = 0.0f64;
        for k in 0..2_000 {
            let a = rand_dquat(&mut rng);
            let theta_true = if k % 2 == 0 {
                rng.gen_range(0.0..std::f64::consts::FRAC_PI_2)
            } else {
                rng.gen_range(1e-4..1e-2)
            };
            let (af, bf) = (to_f(a), to_f(offset_by(a, theta_true, &mut rng)));
            let theta = s3_angle(to_d(af), to_d(bf));
            let step = 1.0 / 16.0; // exact in f32, so every t is exact
            let mut prev = to_d(slerp_f32(af, bf, -1.0));
            let mut prev_n = to_d(nlerp_f32(af, bf, 0.0));
            for i in 1..=48 {
                let t = -1.0 + step * i as f32;
                let cur = to_d(slerp_f32(af, bf, t));
                worst = worst.max((s3_angle(prev, cur) - theta * step as f64).abs());
                prev = cur;
                if (0.0..=1.0).contains(&t) && t > 0.0 {
                    let cur_n = to_d(nlerp_f32(af, bf, t));
                    nlerp_dev = nlerp_dev.max((s3_angle(prev_n, cur_n) - theta * step as f64).abs());
                    prev_n = cur_n;
                }
            }
        }
        println!("slerp step-angle deviation {worst:e}, nlerp {nlerp_dev:e}");
        assert!(worst < 1e-6, "slerp not constant speed: {worst:e}");
        assert!(nlerp_dev > 1e-3, "nlerp unexpectedly constant speed");
    }

    #[test]
    fn nlerp_fallback_error_at_threshold_is_negligible() {
        // Just inside the fallback region, the NLERP weights must agree with the
        // exact SLERP (f64) far below f32 resolution, also when extrapolating.
        let theta = (2.0f64 * 1e-6).sqrt() * 0.999;
        let mut rng = Pcg64::seed_from_u64(5);
        for _ in 0..1000 {
            let a = rand_dquat(&mut rng);
            let b = offset_by(a, theta, &mut rng);
            for t in [-0.5, 0.25, 1.5, 3.0] {
                let e = s3_angle(nlerp_f64(a, b, t), slerp_f64(a, b, t));
                let bound = theta.powi(3) * (t * (t - 1.0) * (2.0 * t - 1.0)).abs() / 6.0;
                assert!(e <= bound * 1.01 + 1e-15, "{e:e} > {bound:e}");
                assert!(e < 1e-7);
            }
        }
    }

    #[test]
    fn agrees_with_glam_slerp() {
        // glam 0.34 `Quat::slerp`: same shorter-arc rule and sin-ratio formula,
        // but its own approximate vector sin, a LERP threshold of 1 - f32::EPSILON
        // and no final normalisation. It is valid for any t (the formula
        // extrapolates), so it is compared over [-0.5, 1.5] too.
        let mut rng = Pcg64::seed_from_u64(99);
        let mut in_range = 0.0f64;
        let mut outside = 0.0f64;
        for k in 0..50_000 {
            let a = rand_dquat(&mut rng);
            let b = if k % 4 == 0 {
                offset_by(a, rng.gen_range(1e-5..1e-2), &mut rng)
            } else {
                rand_dquat(&mut rng)
            };
            let (af, bf) = (to_f(a), to_f(b));
            for t in [0.0f32, 0.2, 0.5, 0.9, 1.0, -0.5, 1.5] {
                let ours = slerp_f32(af, bf, t);
                let theirs = af.slerp(bf, t);
                let e = err_up_to_sign(ours, to_d(theirs));
                if (0.0..=1.0).contains(&t) {
                    in_range = in_range.max(e);
                } else {
                    outside = outside.max(e);
                }
            }
        }
        println!("vs glam slerp: t in [0,1] {in_range:e}, t in {{-0.5, 1.5}} {outside:e}");
        assert!(in_range < 2e-6, "{in_range:e}");
        assert!(outside < 2e-6, "{outside:e}");
    }
}
