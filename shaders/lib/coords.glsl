#ifndef VKXFORM_COORDS_GLSL
#define VKXFORM_COORDS_GLSL
#include "math.glsl"
#include "quat.glsl"

// Accurate atan and atan2 for the coordinate conversions. GLSL's built-ins have no precision
// requirement worth the name (lavapipe's atan is off by 3.3e-6), and Vulkan lets division and
// sqrt be off by a few ulp. These carry every intermediate value as an unevaluated pair
// hi + lo and correct each division and square root by its exact residual (Dekker's
// TwoProduct, Knuth's TwoSum), so that an angle is within about 0.5 ulp of the exact value of
// the f32 inputs, plus 1e-8 rad (1.3e-7 rad at pi), on any device whose +, - and * round to
// nearest. `precise` keeps compilers from reassociating or fusing the compensated sums.
// The same algorithm, line by line, is vkxform::cpu::coords (tested there on millions of
// inputs).

// pi and pi/2 as a float plus the float nearest to the remainder.
const float COORDS_PI_HI = 3.14159274101257324219;
const float COORDS_PI_LO = -8.74227765734758577e-8;
const float COORDS_PIO2_HI = 1.57079637050628662109;
const float COORDS_PIO2_LO = -4.37113882867379289e-8;

// a + b as hi + lo exactly (Knuth's TwoSum; needs no ordering of |a| and |b|).
vec2 two_sum(float a, float b) {
    precise float s = a + b;
    precise float bb = s - a;
    precise float e = (a - (s - bb)) + (b - bb);
    return vec2(s, e);
}

// a * b as hi + lo exactly (Dekker's product, math.glsl: no fused multiply-add needed).
vec2 two_prod(float a, float b) {
    precise float p = a * b;
    return vec2(p, product_error(a, b, p));
}

// a / b for pairs, to about 2^-44 relative whatever the accuracy of the device's division.
vec2 div_pair(vec2 a, vec2 b) {
    float q = a.x / b.x;
    vec2 p = two_prod(q, b.x);
    precise float r = ((a.x - p.x) - p.y) + a.y - q * b.y;
    return two_sum(q, r / b.x);
}

// sqrt of a pair, corrected by its exact residual.
vec2 sqrt_pair(vec2 x) {
    float s = sqrt(max(x.x, 0.0));
    vec2 p = two_prod(s, s);
    precise float r = ((x.x - p.x) - p.y) + x.y;
    vec2 out_ = two_sum(s, r / (2.0 * s));
    return x.x > 0.0 ? out_ : (x.x == 0.0 ? vec2(0.0) : vec2(x.x));
}

// a + b for pairs.
vec2 add_pair(vec2 a, vec2 b) {
    vec2 s = two_sum(a.x, b.x);
    precise float lo = s.y + a.y + b.y;
    return two_sum(s.x, lo);
}

// atan(t) for t = t.x + t.y in [0, ~1] as a pair (musl's atanf reduction about 0.5 and 1 and
// its odd minimax polynomial, every rounding but the polynomial's small terms carried).
vec2 atan01_pair(vec2 t) {
    bool r0 = t.x >= 0.4375;
    bool r1 = t.x >= 0.6875;
    // 2t - 1 and t - 1 are exact in these ranges (Sterbenz); the denominators are pairs.
    vec2 num = r1 ? vec2(t.x - 1.0, t.y) : (r0 ? vec2(2.0 * t.x - 1.0, 2.0 * t.y) : t);
    vec2 d1 = two_sum(t.x, 1.0);
    vec2 d0 = two_sum(2.0, t.x);
    vec2 den = r1 ? vec2(d1.x, d1.y + t.y) : (r0 ? vec2(d0.x, d0.y + t.y) : vec2(1.0, 0.0));
    vec2 x = div_pair(num, den);
    float z = x.x * x.x;
    float w = z * z;
    float s1 = z * (3.3333328366e-01 + w * (1.4253635705e-01 + w * 6.1687607318e-02));
    float s2 = w * (-1.9999158382e-01 + w * -1.0648017377e-01);
    float hi = r1 ? 7.8539812565e-01 : (r0 ? 4.6364760399e-01 : 0.0);
    float lo = r1 ? 3.7748947079e-08 : (r0 ? 5.0121582440e-09 : 0.0);
    // atan(x.x + x.y) = atan(x.x) + x.y / (1 + x.x^2).
    vec2 s = two_sum(hi, x.x);
    precise float tail = s.y + (lo + (x.y / (1.0 + z) - x.x * (s1 + s2)));
    return vec2(s.x, tail);
}

// hi + lo of c - (a.x + a.y) with c = c_hi + c_lo.
vec2 minus_pair(float c_hi, float c_lo, vec2 a) {
    vec2 s = two_sum(c_hi, -a.x);
    precise float lo = s.y + (c_lo - a.y);
    return two_sum(s.x, lo);
}

bool coords_is_nan(float x) {
    return (floatBitsToUint(x) & 0x7fffffffu) > 0x7f800000u;
}

bool sign_bit(float x) {
    return (floatBitsToUint(x) & 0x80000000u) != 0u;
}

// |a| with the sign bit of s.
float with_sign_of(float a, float s) {
    return uintBitsToFloat((floatBitsToUint(a) & 0x7fffffffu) | (floatBitsToUint(s) & 0x80000000u));
}

// x, or a zero of its sign where x is subnormal. Many devices flush subnormals to zero and
// others do not; the angle of a vector whose components are subnormal would depend on which,
// so every conversion to angles and every direction treats them as zero, on every device and
// in the CPU references alike.
float flush_subnormal(float x) {
    return abs(x) < 1.17549435e-38 ? with_sign_of(0.0, x) : x;
}

vec3 flush_subnormal(vec3 v) {
    return vec3(flush_subnormal(v.x), flush_subnormal(v.y), flush_subnormal(v.z));
}

bool coords_finite(float x) {
    return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u;
}

// atan2 of pairs y, x: finite, scaled by pow2_inverse of the larger, not both zero.
float atan2_core(vec2 y, vec2 x) {
    vec2 ax = sign_bit(x.x) ? -x : x;
    vec2 ay = sign_bit(y.x) ? -y : y;
    bool swap = ay.x > ax.x || (ay.x == ax.x && ay.y > ax.y);
    vec2 z = atan01_pair(div_pair(swap ? ax : ay, swap ? ay : ax));
    if (swap) {
        z = minus_pair(COORDS_PIO2_HI, COORDS_PIO2_LO, z);
    }
    if (sign_bit(x.x)) {
        z = minus_pair(COORDS_PI_HI, COORDS_PI_LO, z);
    }
    return with_sign_of(z.x + z.y, y.x);
}

// atan2(y, x) in [-pi, pi] with C's rules for zeros and infinities: atan2(+-0, +0) = +-0,
// atan2(+-0, -0) = +-pi, the sign of the result is the sign of y; NaN in, NaN out.
float atan2_accurate(float y, float x) {
    y = flush_subnormal(y);
    x = flush_subnormal(x);
    float ax = abs(x);
    float ay = abs(y);
    float m = max(ax, ay);
    // Two infinities have the ratio 1, one infinity the ratio 0.
    float t = isinf(min(ax, ay)) ? 1.0 : 0.0;
    vec2 yy = ay >= ax ? vec2(1.0, t) : vec2(t, 1.0);
    float s = pow2_inverse(m);
    bool inf = isinf(m);
    float r = atan2_core(vec2(inf ? with_sign_of(yy.x, y) : y * s, 0.0),
                         vec2(inf ? with_sign_of(yy.y, x) : x * s, 0.0));
    float zero = with_sign_of(sign_bit(x) ? COORDS_PI_HI : 0.0, y);
    r = m == 0.0 ? zero : r;
    return (coords_is_nan(x) || coords_is_nan(y)) ? x + y : r;
}

// atan(x), any x.
float atan_accurate(float x) {
    return atan2_accurate(x, 1.0);
}

// sqrt(x^2 + y^2 + z^2) without overflow or underflow in the squares: scaled by the largest
// |component| when the plain sum of squares is out of the safe range. NaN in any component
// gives NaN, else an infinity gives infinity.
float length_accurate(vec3 v) {
    float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    float d = dot(v, v);
    bool safe = m > 1e-18 && m < 1e18;
    vec3 s = v / (m == 0.0 ? 1.0 : m);
    float scaled = m * sqrt(dot(s, s));
    float r = safe ? sqrt(d) : (isinf(m) ? m : scaled);
    bool nan = coords_is_nan(v.x) || coords_is_nan(v.y) || coords_is_nan(v.z);
    return nan ? uintBitsToFloat(0x7fc00000u) : r;
}

float length_accurate(vec2 v) {
    return length_accurate(vec3(v, 0.0));
}

// The azimuth phi = atan2(y, x) of the vkxform conventions: in (-pi, pi] as floats (the float
// -pi, which lies below -pi, becomes +pi), and +0 on the z axis (rho = 0), whatever the signs
// of the zeros there. Elsewhere a y of -0 keeps its sign (phi = -0 on the +x axis), so that
// converting back gives y = -0 again.
float azimuth(float y, float x) {
    float phi = atan2_accurate(y, x);
    phi = phi == -COORDS_PI_HI ? COORDS_PI_HI : phi;
    return (x == 0.0 && y == 0.0) ? 0.0 : phi;
}

// rho and r of p as pairs in units of 1 / s (s = pow2_inverse of the largest |component|), and
// q = p * s; `ok` is false at the origin and for non-finite components, which take the plain
// formulas.
struct Radii {
    float s;
    vec2 rho;
    vec2 r;
    vec3 q;
    bool ok;
};

Radii radii(vec3 p) {
    Radii o;
    float m = max(max(abs(p.x), abs(p.y)), abs(p.z));
    o.ok = m > 0.0 && coords_finite(p.x) && coords_finite(p.y) && coords_finite(p.z);
    o.s = pow2_inverse(o.ok ? m : 1.0);
    o.q = p * o.s;
    vec2 rho2 = add_pair(two_prod(o.q.x, o.q.x), two_prod(o.q.y, o.q.y));
    o.rho = sqrt_pair(rho2);
    o.r = sqrt_pair(add_pair(rho2, two_prod(o.q.z, o.q.z)));
    return o;
}

// (rho, phi, z) of p (subnormal x and y count as zero; z is copied).
vec3 cartesian_to_cylindrical(vec3 p) {
    float z = p.z;
    p = flush_subnormal(p);
    Radii d = radii(p);
    float rho = d.ok ? (d.rho.x + d.rho.y) / d.s : length_accurate(p.xy);
    return vec3(rho, azimuth(p.y, p.x), z);
}

// sin_cos with sin(-0) = -0, as IEEE has it, so that a y of -0 survives a round trip.
vec2 sin_cos_signed(float x) {
    vec2 sc = sin_cos(x);
    return vec2(x == 0.0 ? x : sc.x, sc.y);
}

// p of (rho, phi, z).
vec3 cylindrical_to_cartesian(vec3 c) {
    vec2 sc = sin_cos_signed(c.y);
    return vec3(c.x * sc.y, c.x * sc.x, c.z);
}

// (r, theta, phi) of p, ISO 80000-2: theta from +z in [0, pi], phi as `azimuth`; the origin
// gives (0, 0, 0); subnormal components count as zero. theta is atan2(rho, z), accurate near the poles where acos(z / r) is not,
// with rho carried as a pair.
vec3 cartesian_to_spherical(vec3 p) {
    p = flush_subnormal(p);
    Radii d = radii(p);
    float r_plain = length_accurate(p);
    float r = d.ok ? (d.r.x + d.r.y) / d.s : r_plain;
    float theta = d.ok ? atan2_core(d.rho, vec2(d.q.z, 0.0))
                       : (r_plain == 0.0 ? 0.0 : atan2_accurate(length_accurate(p.xy), p.z));
    return vec3(r, theta, azimuth(p.y, p.x));
}

// p of (r, theta, phi).
vec3 spherical_to_cartesian(vec3 s) {
    vec2 t = sin_cos_signed(s.y);
    vec2 f = sin_cos_signed(s.z);
    float rs = s.x * t.x;
    return vec3(rs * f.y, rs * f.x, s.x * t.y);
}

#endif
