//! `f32` sine and cosine as the shaders compute them (`shaders/math.glsl`), line by line.
//!
//! Vulkan promises sin/cos only to 2^-11 absolute on [-pi, pi] and nothing outside it, so the
//! shaders bring their own. Both functions here are accurate to about 1e-7 absolute for every
//! finite argument (measured against `f64` over all binades, see the tests):
//!
//! * `|x| < 8192`: Cody-Waite reduction by pi/2 with pi/4 split into three constants whose
//!   leading products with the quadrant count are exact (Cephes `sinf`).
//! * larger `|x|`, and every product `a * b` whose rounded value is not below 8192: Payne-Hanek
//!   reduction in 32-bit integers. The 24-bit mantissas are multiplied exactly into 48 bits,
//!   multiplied by a 96-bit window of the bits of 2/pi that starts just where the result's
//!   integer part stops mattering modulo 4, and the quadrant and a 62-bit fraction are read off.
//!   This is libm's `__rem_pio2f` done without doubles, which shaders cannot count on.
//!
//! [`sin_cos_mul`] takes the product of two floats without ever rounding or overflowing it, so
//! `sin(t * theta)` is the sine of the exact product however large `t` is.
//!
//! Only `+ - *`, comparisons, selects and 32-bit integer operations that GLSL has (`umulExtended`,
//! shifts, `floatBitsToUint`) are used, each written as the shader writes it.

// The constants are spelled as the shaders spell them; both round to the same f32.
#![allow(clippy::excessive_precision)]

/// Below this |x| (and |a * b| rounded) the Cody-Waite reduction is exact.
pub const FAST_LIMIT: f32 = 8192.0;

// pi/4 = DP1 + DP2 + DP3 (Cephes): DP1 has 8 significant bits and DP2 11, so j * DP1 and
// j * DP2 are exact for the even quadrant counts j < 2^14 that |x| < 8192 gives.
const DP1: f32 = 0.785_156_25;
const DP2: f32 = 2.418_756_484_985_351_562_5e-4;
const DP3: f32 = 3.774_894_977_445_941e-8;
const FOUR_OVER_PI: f32 = 1.273_239_544_735_16;

/// The bits of 2/pi after the binary point, most significant first, behind two zero words:
/// the window of [`reduce_payne_hanek`] starts at word `1 + kk` of `0, 0, 0, 2/pi` for
/// `kk` in `0..5`, i.e. at word `kk` of this table (the shaders select among the five).
const TWO_OVER_PI: [u32; 8] = [
    0,
    0,
    0xA2F9_836E,
    0x4E44_1529,
    0xFC27_57D1,
    0xF534_DDC0,
    0xDB62_9599,
    0x3C43_9041,
];

// pi/2 = PIO2_8 + PIO2_8_LO: the 8-bit head times a 16-bit integer is exact.
const PIO2_8: f32 = 1.570_312_5;
const PIO2_8_LO: f32 = 4.838_267_948_966_e-4;
const PIO2: f32 = std::f32::consts::FRAC_PI_2;

/// `(sin r, cos r)` of `r` in about [-pi/4, pi/4], rotated by `q` quarter turns (`q` in 0..4),
/// the sine's sign bit then flipped by `neg` (0 or `0x8000_0000`).
#[inline]
fn sin_cos_quadrant(r: f32, q: u32, neg: u32) -> (f32, f32) {
    let z = r * r;
    let s = r + r * z * ((-1.951_529_589_1e-4 * z + 8.332_160_873_6e-3) * z - 1.666_665_461_1e-1);
    let c = 1.0 - 0.5 * z
        + z * z * ((2.443_315_711_809_948e-5 * z - 1.388_731_625_493_765e-3) * z + 4.166_664_568_298_827e-2);
    let swap = q & 1 != 0;
    let sv = if swap { c } else { s };
    let cv = if swap { s } else { c };
    let sin_neg = ((q & 2) << 30) ^ neg;
    let cos_neg = ((q + 1) & 2) << 30;
    (
        f32::from_bits(sv.to_bits() ^ sin_neg),
        f32::from_bits(cv.to_bits() ^ cos_neg),
    )
}

/// The sign bit of `x`.
#[inline]
fn sign_bit(x: f32) -> u32 {
    x.to_bits() & 0x8000_0000
}

/// Quadrant count (mod 4) and remainder of `ax` in [0, FAST_LIMIT) by Cody-Waite.
#[inline]
fn reduce_cody_waite(ax: f32) -> (u32, f32) {
    let mut j = (ax * FOUR_OVER_PI).floor();
    j += j % 2.0; // round up to even: j = 2 * quadrant count
    let r = ((ax - j * DP1) - j * DP2) - j * DP3;
    (((j as i32) >> 1) as u32 & 3, r)
}

#[inline]
fn umul_extended(x: u32, y: u32) -> (u32, u32) {
    let p = u64::from(x) * u64::from(y);
    ((p >> 32) as u32, p as u32)
}

/// Quadrant count (mod 4) and remainder in [-pi/4, pi/4] of the exact product `|a| * |b|` of
/// two normal floats (Payne-Hanek), for products from 2^-16 with `|a|` finite and
/// `|b| < 2^16` (every `|x| >= 8192` times 1, and every `|t theta| >= 8192` with
/// `theta < 2^16`). Other inputs give garbage (never a panic); the callers replace non-finite
/// ones with NaN.
pub fn reduce_payne_hanek(a: f32, b: f32) -> (u32, f32) {
    let (ba, bb) = (a.to_bits(), b.to_bits());
    // |a b| = M * 2^E exactly with the 24-bit mantissas multiplied, M = mh * 2^32 + ml < 2^48
    // and E = (biased exponents) - 300.
    let mantissa = |bits: u32| (bits & 0x007f_ffff) | 0x0080_0000;
    let (mh, ml) = umul_extended(mantissa(ba), mantissa(bb));
    // The 96-bit window W of the bits of 2/pi starts at bit E - 1 after the binary point:
    // earlier bits add whole multiples of 4 quarter turns. Then |a b| * 2/pi = M * W / 2^94
    // modulo 4, and the bits after the window move it by less than 2^-46. With o = E + 94 the
    // window is bits o .. o + 95 of the table 0, 0, 0, bits of 2/pi; o is in 32 .. 191 here.
    let o = ((((ba >> 23) & 0xff) + ((bb >> 23) & 0xff)) as i32 - 206).clamp(32, 191) as u32;
    let kk = ((o >> 5) - 1) as usize;
    let sh = o & 31;
    let t = |j: usize| TWO_OVER_PI[kk + j];
    // `>> 1 >> (31 - sh)` instead of `>> (32 - sh)`: a shift by 32 is undefined in GLSL.
    let word = |j: usize| (t(j) << sh) | ((t(j + 1) >> 1) >> (31 - sh));
    let (w0, w1, w2) = (word(0), word(1), word(2));
    // Words 1 and 2 (bits 32..95) of M * W. Word 0 is not formed: its carries move the
    // fraction by less than 2^-60.
    let (h11, l11) = umul_extended(ml, w1);
    let (h12, _) = umul_extended(ml, w2);
    let (h22, l22) = umul_extended(mh, w2);
    let (p1, c1) = l11.overflowing_add(h12);
    let (p1, c2) = p1.overflowing_add(l22);
    let p2 = ml
        .wrapping_mul(w0)
        .wrapping_add(h11)
        .wrapping_add(mh.wrapping_mul(w1))
        .wrapping_add(h22)
        .wrapping_add(c1 as u32 + c2 as u32);
    // Bits 94-95 are the quadrant count, the 62 below them the fraction of a quarter turn;
    // a fraction of a half or more counts as the next quadrant minus the rest (two's complement).
    let fhi = (p2 << 2) | (p1 >> 30);
    let flo = p1 << 2;
    let q = ((p2 >> 30) + (fhi >> 31)) & 3;
    // fraction = a1 2^-16 + a2 2^-32 + a3 2^-48 (+ < 2^-48), each part exact as a float.
    let a1 = ((fhi as i32) >> 16) as f32 * (1.0 / 65536.0);
    let a2 = (fhi & 0xffff) as f32 * (1.0 / 4_294_967_296.0);
    let a3 = (flo >> 16) as f32 * (1.0 / 281_474_976_710_656.0);
    let u = a2 + a3;
    // r = fraction * pi/2: a1 * PIO2_8 is exact, the rest is small.
    let r = a1 * PIO2_8 + (a1 * PIO2_8_LO + u * PIO2);
    (q, r)
}

/// [`sin_cos`] for `|x| < FAST_LIMIT` only (no Payne-Hanek path), as the shaders' `sin_cos_small`
/// computes it for angles known to be small.
#[inline]
pub fn sin_cos_small(x: f32) -> (f32, f32) {
    let (q, r) = reduce_cody_waite(x.abs());
    sin_cos_quadrant(r, q, sign_bit(x))
}

/// `(sin x, cos x)` in `f32`, about 1e-7 absolute for every finite `x`; NaN for NaN and
/// infinities. The port of the shaders' `sin_cos`.
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    let ax = x.abs();
    let (q, r) = if ax < FAST_LIMIT {
        reduce_cody_waite(ax)
    } else {
        reduce_payne_hanek(x, 1.0)
    };
    let sc = sin_cos_quadrant(r, q, sign_bit(x));
    if x.is_finite() {
        sc
    } else {
        (f32::NAN, f32::NAN)
    }
}

/// High part of `x` with 12 significant bits (the low 12 mantissa bits cleared), so that the
/// product of two high parts, and of a high and a low part, is exact. A bit mask rather than
/// Veltkamp's `4097 x`, which overflows for large `x`.
#[inline]
fn split_hi(x: f32) -> f32 {
    f32::from_bits(x.to_bits() & 0xffff_f000)
}

/// `a b - fl(a b)` exactly (Dekker's product), without a fused multiply-add, which devices
/// are free to use or not.
#[inline]
pub fn product_error(a: f32, b: f32, p: f32) -> f32 {
    let (ah, bh) = (split_hi(a), split_hi(b));
    let (al, bl) = (a - ah, b - bh);
    (((ah * bh - p) + ah * bl) + al * bh) + al * bl
}

/// `(sin(a b), cos(a b))` of the exact product of two floats, about 1e-7 absolute for any
/// finite `a` and `|b| < 2^16` (the product is never rounded before the reduction, nor
/// overflowed); NaN when `a` or `b` is not finite. The port of the shaders' `sin_cos_mul`.
#[inline]
pub fn sin_cos_mul(a: f32, b: f32) -> (f32, f32) {
    let p = a * b;
    let ap = p.abs();
    let neg = sign_bit(p);
    let (q, r) = if ap < FAST_LIMIT {
        // Cody-Waite on |p|, then the rounding error of p added back with the sign of p.
        let (q, r) = reduce_cody_waite(ap);
        let e = f32::from_bits(product_error(a, b, p).to_bits() ^ neg);
        (q, r + e)
    } else {
        reduce_payne_hanek(a, b)
    };
    let sc = sin_cos_quadrant(r, q, neg);
    if a.is_finite() && b.is_finite() {
        sc
    } else {
        (f32::NAN, f32::NAN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn err(got: (f32, f32), x: f64) -> f64 {
        (f64::from(got.0) - x.sin())
            .abs()
            .max((f64::from(got.1) - x.cos()).abs())
    }

    /// Every 251st bit pattern of the positive finite floats (about 8.5M, every binade) and
    /// its negation, against f64 (std's `sin`/`cos` reduce exactly).
    #[test]
    fn sin_cos_strided_sweep_of_every_finite_float() {
        let mut worst = (0.0f64, 0.0f32);
        for b in (0..0x7f80_0000u32).step_by(251).chain([f32::MAX.to_bits()]) {
            let x = f32::from_bits(b);
            for v in [x, -x] {
                let e = err(sin_cos(v), f64::from(v));
                if e > worst.0 {
                    worst = (e, v);
                }
            }
        }
        println!("sin_cos max abs error {:e} at {:e}", worst.0, worst.1);
        assert!(worst.0 <= 1.2e-7, "{:e} at {:e}", worst.0, worst.1);
    }

    #[test]
    fn sin_cos_small_agrees_with_sin_cos_below_the_limit() {
        let mut b = 0u32;
        while b < FAST_LIMIT.to_bits() {
            let x = f32::from_bits(b);
            assert_eq!(sin_cos_small(x), sin_cos(x), "{x:e}");
            assert_eq!(sin_cos_small(-x), sin_cos(-x), "{x:e}");
            b += 997;
        }
    }

    /// Arguments either side of the switch to Payne-Hanek, and the f32 nearest to many
    /// multiples of pi/2, where the reduced argument is smallest.
    #[test]
    fn sin_cos_at_the_switch_and_near_multiples_of_pi_over_2() {
        let mut worst = 0.0f64;
        let lim = FAST_LIMIT.to_bits();
        for b in lim - 5000..lim + 5000 {
            let x = f32::from_bits(b);
            worst = worst.max(err(sin_cos(x), f64::from(x)));
        }
        for k in (1..2_000_000u64).chain((7..40).map(|e| (1u64 << e) / 3 * 2 + 1)) {
            let x = (k as f64 * std::f64::consts::FRAC_PI_2) as f32;
            for v in [
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits() - 1),
            ] {
                worst = worst.max(err(sin_cos(v), f64::from(v)));
            }
        }
        assert!(worst <= 1.2e-7, "{worst:e}");
    }

    #[test]
    fn special_values() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(-0.0);
        assert!(s == 0.0 && s.is_sign_negative() && c == 1.0);
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan(), "{x}");
            let (s, c) = sin_cos_mul(x, 1.0);
            assert!(s.is_nan() && c.is_nan(), "{x}");
            let (s, c) = sin_cos_mul(1.0, x);
            assert!(s.is_nan() && c.is_nan(), "{x}");
        }
        for x in [f32::MAX, -f32::MAX, f32::MIN_POSITIVE, 1e-45] {
            assert!(err(sin_cos(x), f64::from(x)) <= 1.2e-7, "{x:e}");
        }
    }

    #[test]
    fn product_error_is_exact() {
        let mut r = rand_pcg::Pcg64::seed_from_u64(8);
        for _ in 0..1_000_000 {
            // Products in the normal range, of every magnitude the fast path sees.
            let a =
                f32::from_bits(r.gen_range(0x2000_0000..0x5f00_0000u32)) * if r.gen() { 1.0 } else { -1.0 };
            let b: f32 = r.gen_range(-4.0..4.0);
            let p = a * b;
            if p == 0.0 || !p.is_normal() || (p.abs() as f64) < 1e-30 {
                continue;
            }
            let exact = f64::from(a) * f64::from(b);
            assert_eq!(
                f64::from(p) + f64::from(product_error(a, b, p)),
                exact,
                "{a:e} * {b:e}"
            );
        }
    }

    /// sin and cos of t * theta against f64 of the exact product (48 bits fit in a double),
    /// for theta in [0, 4) and t of every magnitude up to f32::MAX, both signs.
    #[test]
    fn sin_cos_mul_of_the_exact_product() {
        let mut r = rand_pcg::Pcg64::seed_from_u64(9);
        let mut worst = 0.0f64;
        for i in 0..4_000_000u32 {
            let theta: f32 = if i % 2 == 0 {
                r.gen_range(0.0..4.0)
            } else {
                r.gen_range(0.0..1e-2)
            };
            let t = match i % 3 {
                0 => r.gen_range(-3.0f32..4.0),
                _ => f32::from_bits(r.gen_range(0..0x7f80_0000u32)) * if r.gen() { 1.0 } else { -1.0 },
            };
            worst = worst.max(err(sin_cos_mul(t, theta), f64::from(t) * f64::from(theta)));
        }
        for t in [f32::MAX, -f32::MAX, 2e10, 1.6e13, 1e30] {
            for theta in [1.0f32, std::f32::consts::FRAC_PI_2, 1.414e-3, 3.45e-4] {
                worst = worst.max(err(sin_cos_mul(t, theta), f64::from(t) * f64::from(theta)));
            }
        }
        println!("sin_cos_mul max abs error {worst:e}");
        assert!(worst <= 1.5e-7, "{worst:e}");
    }
}
