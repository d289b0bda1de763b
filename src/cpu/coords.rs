//! References for the coordinate conversions of [`crate::coords`]: the same conventions in
//! f32 (a line-by-line port of `shaders/lib/coords.glsl`, so that the shader's algorithm can
//! be checked on millions of inputs on the CPU), on all cores, and in f64.

use crate::cpu::slerp::pow2_inverse;
use crate::cpu::trig::product_error;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// pi as the nearest f32 (above pi) and the remainder (-8.742278e-8).
const PI_HI: f32 = std::f32::consts::PI;
const PI_LO: f32 = f32::from_bits(0xb3bb_bd2e);
/// pi/2 likewise (-4.371139e-8).
const PIO2_HI: f32 = std::f32::consts::FRAC_PI_2;
const PIO2_LO: f32 = f32::from_bits(0xb33b_bd2e);

/// A value held as an unevaluated sum hi + lo of two floats.
type Pair = (f32, f32);

/// a + b as (sum, exact error) (Knuth's TwoSum).
fn two_sum(a: f32, b: f32) -> Pair {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// a * b as (product, exact error) (Dekker's product of [`crate::cpu::trig`]).
fn two_prod(a: f32, b: f32) -> Pair {
    let p = a * b;
    (p, product_error(a, b, p))
}

/// a / b for pairs, to about 2^-44 relative: the residual a - q b is exact, so the result
/// does not depend on how accurate the device's division is.
fn div_pair(a: Pair, b: Pair) -> Pair {
    let q = a.0 / b.0;
    let (p, pe) = two_prod(q, b.0);
    let r = ((a.0 - p) - pe) + a.1 - q * b.1;
    two_sum(q, r / b.0)
}

/// sqrt of a pair, corrected by its exact residual (independent of the device's sqrt).
fn sqrt_pair(x: Pair) -> Pair {
    if x.0 == 0.0 {
        return (0.0, 0.0);
    }
    let s = x.0.sqrt();
    let (p, pe) = two_prod(s, s);
    let r = ((x.0 - p) - pe) + x.1;
    two_sum(s, r / (2.0 * s))
}

/// a + b for pairs.
fn add_pair(a: Pair, b: Pair) -> Pair {
    let (s, e) = two_sum(a.0, b.0);
    two_sum(s, e + a.1 + b.1)
}

/// x^2 + y^2 as a pair.
fn sum_squares(x: f32, y: f32) -> Pair {
    add_pair(two_prod(x, x), two_prod(y, y))
}

/// atan(t) for t = t.0 + t.1 in [0, ~1] as a pair (musl's atanf reduction about 0.5 and 1
/// and its odd minimax polynomial, every rounding but the polynomial's small terms carried).
fn atan01_pair(t: Pair) -> Pair {
    let r0 = t.0 >= 0.4375;
    let r1 = t.0 >= 0.6875;
    // 2t - 1 and t - 1 are exact in these ranges (Sterbenz); the denominators are pairs.
    let num = if r1 {
        (t.0 - 1.0, t.1)
    } else if r0 {
        (2.0 * t.0 - 1.0, 2.0 * t.1)
    } else {
        t
    };
    let den = if r1 {
        let (s, e) = two_sum(t.0, 1.0);
        (s, e + t.1)
    } else if r0 {
        let (s, e) = two_sum(2.0, t.0);
        (s, e + t.1)
    } else {
        (1.0, 0.0)
    };
    let x = div_pair(num, den);
    let z = x.0 * x.0;
    let w = z * z;
    let s1 = z * (3.333_332_8e-1 + w * (1.425_363_6e-1 + w * 6.168_760_7e-2));
    let s2 = w * (-1.999_915_8e-1 + w * -1.064_801_7e-1);
    let hi = if r1 {
        f32::from_bits(0x3f49_0fda)
    } else if r0 {
        f32::from_bits(0x3eed_6338)
    } else {
        0.0
    };
    let lo = if r1 {
        3.774_894_7e-8
    } else if r0 {
        5.012_158_2e-9
    } else {
        0.0
    };
    // atan(x.0 + x.1) = atan(x.0) + x.1 / (1 + x.0^2).
    let (s, e) = two_sum(hi, x.0);
    (s, e + (lo + (x.1 / (1.0 + z) - x.0 * (s1 + s2))))
}

/// c_hi + c_lo - (a.0 + a.1) as a pair.
fn minus_pair(c_hi: f32, c_lo: f32, a: Pair) -> Pair {
    let (s, e) = two_sum(c_hi, -a.0);
    two_sum(s, e + (c_lo - a.1))
}

/// `x`, or a zero of its sign where `x` is subnormal: the shaders' rule (many devices flush
/// subnormals, so an angle of subnormal components would depend on the device).
pub fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE {
        0.0f32.copysign(x)
    } else {
        x
    }
}

fn flush3(v: Vec3) -> Vec3 {
    Vec3::new(flush_subnormal(v.x), flush_subnormal(v.y), flush_subnormal(v.z))
}

/// atan2 of pairs y, x: finite, scaled by [`pow2_inverse`] of the larger, not both zero.
fn atan2_core(y: Pair, x: Pair) -> f32 {
    let neg = |p: Pair| (-p.0, -p.1);
    let ax = if x.0.is_sign_negative() { neg(x) } else { x };
    let ay = if y.0.is_sign_negative() { neg(y) } else { y };
    let swap = ay.0 > ax.0 || (ay.0 == ax.0 && ay.1 > ax.1);
    let (small, big) = if swap { (ax, ay) } else { (ay, ax) };
    let mut z = atan01_pair(div_pair(small, big));
    if swap {
        z = minus_pair(PIO2_HI, PIO2_LO, z);
    }
    if x.0.is_sign_negative() {
        z = minus_pair(PI_HI, PI_LO, z);
    }
    (z.0 + z.1).abs().copysign(y.0)
}

/// atan2(y, x) in f32 as the shaders compute it: within about 0.5 ulp of the exact value
/// plus 1e-8 rad (1.3e-7 at |pi|), C's rules for zeros and infinities, NaN in, NaN out.
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    let (y, x) = (flush_subnormal(y), flush_subnormal(x));
    if x.is_nan() || y.is_nan() {
        return x + y;
    }
    let (ax, ay) = (x.abs(), y.abs());
    let m = ax.max(ay);
    if m == 0.0 {
        // atan2(+-0, +0) = +-0, atan2(+-0, -0) = +-pi.
        let r = if x.is_sign_negative() { PI_HI } else { 0.0 };
        return r.copysign(y);
    }
    if m.is_infinite() {
        // The ratio of the smaller to the larger is 0, or 1 for two infinities.
        let t = if ax.min(ay).is_finite() { 0.0 } else { 1.0 };
        let (yy, xx): Pair = if ay >= ax { (1.0, t) } else { (t, 1.0) };
        return atan2_core((yy.copysign(y), 0.0), (xx.copysign(x), 0.0));
    }
    let s = pow2_inverse(m);
    atan2_core((y * s, 0.0), (x * s, 0.0))
}

/// The azimuth of the conventions in f32: atan2 in (-pi, pi] as floats, +0 on the z axis.
pub fn azimuth_f32(y: f32, x: f32) -> f32 {
    let phi = atan2_f32(y, x);
    if x == 0.0 && y == 0.0 {
        0.0
    } else if phi == -PI_HI {
        PI_HI
    } else {
        phi
    }
}

/// sin and cos with sin(-0) = -0.
fn sin_cos(a: f32) -> (f32, f32) {
    let (s, c) = a.sin_cos();
    (if a == 0.0 { a } else { s }, c)
}

/// Overflow-safe length: NaN if a component is NaN, else infinity if one is infinite.
fn length(v: Vec3) -> f32 {
    let m = v.abs().max_element();
    if v.is_nan() {
        f32::NAN
    } else if m > 1e-18 && m < 1e18 {
        v.length()
    } else if m.is_infinite() || m == 0.0 {
        m
    } else {
        m * (v / m).length()
    }
}

/// rho and r of `p` as pairs, in units of `1 / s` (`s` from [`pow2_inverse`]), or `None` for a
/// point at the origin or with a non-finite component.
fn radii(p: Vec3) -> Option<(f32, Pair, Pair, Vec3)> {
    let m = p.abs().max_element();
    if m == 0.0 || !p.is_finite() {
        return None;
    }
    let s = pow2_inverse(m);
    let q = p * s;
    let rho = sum_squares(q.x, q.y);
    let r = add_pair(rho, two_prod(q.z, q.z));
    Some((s, sqrt_pair(rho), sqrt_pair(r), q))
}

/// (rho, phi, z) of p (subnormal x and y count as zero; z is copied).
pub fn to_cylindrical(p: Vec3) -> Vec3 {
    let z = p.z;
    let p = flush3(p);
    match radii(p) {
        Some((s, rho, _, _)) => Vec3::new((rho.0 + rho.1) / s, azimuth_f32(p.y, p.x), z),
        None => Vec3::new(length(Vec3::new(p.x, p.y, 0.0)), azimuth_f32(p.y, p.x), z),
    }
}

/// p of (rho, phi, z).
pub fn from_cylindrical(c: Vec3) -> Vec3 {
    let (s, co) = sin_cos(c.y);
    Vec3::new(c.x * co, c.x * s, c.z)
}

/// (r, theta, phi) of p, ISO 80000-2 (subnormal components count as zero).
pub fn to_spherical(p: Vec3) -> Vec3 {
    let p = flush3(p);
    match radii(p) {
        Some((s, rho, r, q)) => Vec3::new(
            (r.0 + r.1) / s,
            atan2_core(rho, (q.z, 0.0)),
            azimuth_f32(p.y, p.x),
        ),
        None => {
            let r = length(p);
            let rho = length(Vec3::new(p.x, p.y, 0.0));
            let theta = if r == 0.0 { 0.0 } else { atan2_f32(rho, p.z) };
            Vec3::new(r, theta, azimuth_f32(p.y, p.x))
        }
    }
}

/// p of (r, theta, phi).
pub fn from_spherical(s: Vec3) -> Vec3 {
    let (st, ct) = sin_cos(s.y);
    let (sf, cf) = sin_cos(s.z);
    let rs = s.x * st;
    Vec3::new(rs * cf, rs * sf, s.x * ct)
}

/// [`Gpu::cartesian_to_cylindrical`](crate::Gpu::cartesian_to_cylindrical) on one thread.
pub fn cartesian_to_cylindrical(p: &[Vec3]) -> crate::Result<Vec<Vec3>> {
    Ok(p.iter().map(|p| to_cylindrical(*p)).collect())
}

/// [`Gpu::cylindrical_to_cartesian`](crate::Gpu::cylindrical_to_cartesian) on one thread.
pub fn cylindrical_to_cartesian(c: &[Vec3]) -> crate::Result<Vec<Vec3>> {
    Ok(c.iter().map(|c| from_cylindrical(*c)).collect())
}

/// [`Gpu::cartesian_to_spherical`](crate::Gpu::cartesian_to_spherical) on one thread.
pub fn cartesian_to_spherical(p: &[Vec3]) -> crate::Result<Vec<Vec3>> {
    Ok(p.iter().map(|p| to_spherical(*p)).collect())
}

/// [`Gpu::spherical_to_cartesian`](crate::Gpu::spherical_to_cartesian) on one thread.
pub fn spherical_to_cartesian(s: &[Vec3]) -> crate::Result<Vec<Vec3>> {
    Ok(s.iter().map(|s| from_spherical(*s)).collect())
}

/// The conversions on all cores, into the caller's slice (as long as the input).
pub mod par {
    use super::*;

    /// `out[i] = f(input[i])` on all cores.
    pub fn map_into(input: &[Vec3], out: &mut [Vec3], f: fn(Vec3) -> Vec3) {
        out.par_chunks_mut(1 << 14)
            .zip(input.par_chunks(1 << 14))
            .for_each(|(o, p)| {
                for (o, p) in o.iter_mut().zip(p) {
                    *o = f(*p);
                }
            });
    }
}

/// f64 conversions with the same conventions: the accuracy references.
pub mod exact {
    use super::*;
    use std::f64::consts::PI;

    /// atan2 in (-pi, pi], 0 on the z axis.
    pub fn azimuth(y: f64, x: f64) -> f64 {
        let phi = y.atan2(x);
        if x == 0.0 && y == 0.0 {
            0.0
        } else if phi == -PI {
            PI
        } else {
            phi
        }
    }

    fn sin_cos(a: f64) -> (f64, f64) {
        let (s, c) = a.sin_cos();
        (if a == 0.0 { a } else { s }, c)
    }

    /// (rho, phi, z) of p.
    pub fn to_cylindrical(p: DVec3) -> DVec3 {
        DVec3::new(p.x.hypot(p.y), azimuth(p.y, p.x), p.z)
    }

    /// p of (rho, phi, z).
    pub fn from_cylindrical(c: DVec3) -> DVec3 {
        let (s, co) = sin_cos(c.y);
        DVec3::new(c.x * co, c.x * s, c.z)
    }

    /// (r, theta, phi) of p, ISO 80000-2.
    pub fn to_spherical(p: DVec3) -> DVec3 {
        let rho = p.x.hypot(p.y);
        let r = rho.hypot(p.z);
        let theta = if r == 0.0 { 0.0 } else { rho.atan2(p.z) };
        DVec3::new(r, theta, azimuth(p.y, p.x))
    }

    /// p of (r, theta, phi).
    pub fn from_spherical(s: DVec3) -> DVec3 {
        let (st, ct) = sin_cos(s.y);
        let (sf, cf) = sin_cos(s.z);
        DVec3::new(s.x * st * cf, s.x * st * sf, s.x * ct)
    }
}

/// Error bounds of the f32 conversions against [`exact`].
pub mod bound {
    /// Angles (theta, phi): 2e-7 rad (measured 1.24e-7).
    pub const ANGLE: f64 = 2e-7;

    /// Distance of two angles on the circle (so that +pi and the float -pi are close).
    pub fn angle_diff(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(std::f64::consts::TAU);
        d.min(std::f64::consts::TAU - d)
    }

    /// Relative bound of r and rho: 2 ulp.
    pub const LENGTH: f64 = 2.0 * f32::EPSILON as f64;

    /// A Cartesian round trip (or a conversion back to Cartesian) within this times the
    /// length, per component.
    pub const ROUND_TRIP: f64 = 1e-6;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shader's atan2 algorithm over millions of inputs of every magnitude and quadrant.
    #[test]
    fn atan2_is_within_its_bound() {
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut worst = 0.0f64;
        for _ in 0..4_000_000 {
            let r = next();
            let y = f32::from_bits((r as u32 & 0x807f_ffff) | (((r >> 32) as u32 % 60 + 97) << 23));
            let x = f32::from_bits(((r >> 24) as u32 & 0x807f_ffff) | (((r >> 40) as u32 % 60 + 97) << 23));
            let got = f64::from(atan2_f32(y, x));
            let want = f64::from(y).atan2(f64::from(x));
            worst = worst.max((got - want).abs());
        }
        assert!(worst < 1.3e-7, "atan2 worst error {worst:e}");
        for (y, x, want) in [
            (0.0f32, 1.0f32, 0.0f32),
            (-0.0, 1.0, -0.0),
            (0.0, -1.0, PI_HI),
            (-0.0, -1.0, -PI_HI),
            (0.0, -0.0, PI_HI),
            (1.0, 0.0, PIO2_HI),
            (-1.0, 0.0, -PIO2_HI),
            (f32::INFINITY, f32::INFINITY, std::f32::consts::FRAC_PI_4),
            (f32::INFINITY, -f32::INFINITY, 3.0 * std::f32::consts::FRAC_PI_4),
            (1.0, f32::NEG_INFINITY, PI_HI),
        ] {
            let got = atan2_f32(y, x);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "atan2({y}, {x}) = {got}, want {want}"
            );
        }
        assert!(atan2_f32(f32::NAN, 1.0).is_nan() && atan2_f32(1.0, f32::NAN).is_nan());
    }

    #[test]
    fn azimuth_range_and_axis() {
        assert_eq!(azimuth_f32(-0.0, -1.0), PI_HI);
        assert_eq!(azimuth_f32(-1e-30, -1.0), PI_HI);
        assert_eq!(azimuth_f32(-0.0, -0.0).to_bits(), 0);
        assert_eq!(azimuth_f32(0.0, -0.0).to_bits(), 0);
        assert_eq!(azimuth_f32(-0.0, 2.0).to_bits(), (-0.0f32).to_bits());
    }
}
