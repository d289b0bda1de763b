//! References for the coordinate conversions of [`crate::coords`]: the same conventions in
//! f32 (a line-by-line port of `shaders/lib/coords.glsl`, so that the shader's algorithm can
//! be checked on millions of inputs on the CPU), on all cores, and in f64.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// pi as the nearest f32 (above pi) and the remainder (-8.742278e-8).
const PI_HI: f32 = std::f32::consts::PI;
const PI_LO: f32 = f32::from_bits(0xb3bb_bd2e);
/// pi/2 likewise (-4.371139e-8).
const PIO2_HI: f32 = std::f32::consts::FRAC_PI_2;
const PIO2_LO: f32 = f32::from_bits(0xb33b_bd2e);

/// a + b as (sum, exact error) (Knuth's TwoSum).
fn two_sum(a: f32, b: f32) -> (f32, f32) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// atan(t) for t in [0, 1] as hi + lo (musl's atanf reduction and polynomial).
fn atan01_pair(t: f32) -> (f32, f32) {
    let r0 = t >= 0.4375;
    let r1 = t >= 0.6875;
    let num = if r1 {
        t - 1.0
    } else if r0 {
        2.0 * t - 1.0
    } else {
        t
    };
    let den = if r1 {
        t + 1.0
    } else if r0 {
        2.0 + t
    } else {
        1.0
    };
    let x = num / den;
    let z = x * x;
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
    let poly = x - x * (s1 + s2);
    let (s, e) = two_sum(hi, poly);
    (s, e + lo)
}

/// c_hi + c_lo - (a.0 + a.1) as hi + lo.
fn minus_pair(c_hi: f32, c_lo: f32, a: (f32, f32)) -> (f32, f32) {
    let (s, e) = two_sum(c_hi, -a.0);
    two_sum(s, e + (c_lo - a.1))
}

/// atan2(y, x) in f32 as the shaders compute it: within about 0.6 ulp (1.6e-7 rad at |pi|) of
/// the exact value, C's rules for zeros and infinities, NaN in, NaN out.
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (big, small) = (ax.max(ay), ax.min(ay));
    let t = if big == 0.0 {
        0.0
    } else if big.is_infinite() {
        if small.is_infinite() {
            1.0
        } else {
            0.0
        }
    } else {
        small / big
    };
    let mut z = atan01_pair(t);
    if ay > ax {
        z = minus_pair(PIO2_HI, PIO2_LO, z);
    }
    if x.is_sign_negative() {
        z = minus_pair(PI_HI, PI_LO, z);
    }
    let r = (z.0 + z.1).abs().copysign(y);
    if x.is_nan() || y.is_nan() {
        x + y
    } else {
        r
    }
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

/// Overflow-safe length (as `f32::hypot` for three components).
fn length(v: Vec3) -> f32 {
    let m = v.abs().max_element();
    if m > 1e-18 && m < 1e18 {
        v.length()
    } else if m.is_infinite() || m == 0.0 {
        m
    } else {
        m * (v / m).length()
    }
}

/// (rho, phi, z) of p.
pub fn to_cylindrical(p: Vec3) -> Vec3 {
    Vec3::new(length(Vec3::new(p.x, p.y, 0.0)), azimuth_f32(p.y, p.x), p.z)
}

/// p of (rho, phi, z).
pub fn from_cylindrical(c: Vec3) -> Vec3 {
    let (s, co) = sin_cos(c.y);
    Vec3::new(c.x * co, c.x * s, c.z)
}

/// (r, theta, phi) of p, ISO 80000-2.
pub fn to_spherical(p: Vec3) -> Vec3 {
    let r = length(p);
    let rho = length(Vec3::new(p.x, p.y, 0.0));
    let theta = if r == 0.0 { 0.0 } else { atan2_f32(rho, p.z) };
    Vec3::new(r, theta, azimuth_f32(p.y, p.x))
}

/// p of (r, theta, phi).
pub fn from_spherical(s: Vec3) -> Vec3 {
    let (st, ct) = sin_cos(s.y);
    let (sf, cf) = sin_cos(s.z);
    let rs = s.x * st;
    Vec3::new(rs * cf, rs * sf, s.x * ct)
}

/// [`Gpu::cartesian_to_cylindrical`](crate::Gpu::cartesian_to_cylindrical) on one thread.
pub fn cartesian_to_cylindrical(p: &[Vec3]) -> Vec<Vec3> {
    p.iter().map(|p| to_cylindrical(*p)).collect()
}

/// [`Gpu::cylindrical_to_cartesian`](crate::Gpu::cylindrical_to_cartesian) on one thread.
pub fn cylindrical_to_cartesian(c: &[Vec3]) -> Vec<Vec3> {
    c.iter().map(|c| from_cylindrical(*c)).collect()
}

/// [`Gpu::cartesian_to_spherical`](crate::Gpu::cartesian_to_spherical) on one thread.
pub fn cartesian_to_spherical(p: &[Vec3]) -> Vec<Vec3> {
    p.iter().map(|p| to_spherical(*p)).collect()
}

/// [`Gpu::spherical_to_cartesian`](crate::Gpu::spherical_to_cartesian) on one thread.
pub fn spherical_to_cartesian(s: &[Vec3]) -> Vec<Vec3> {
    s.iter().map(|s| from_spherical(*s)).collect()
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
    /// Angles (theta, phi) away from the z axis: 2e-7 rad.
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
        assert!(worst < 1.7e-7, "atan2 worst error {worst:e}");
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
