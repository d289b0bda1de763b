#ifndef VKXFORM_COORDS_GLSL
#define VKXFORM_COORDS_GLSL
#include "math.glsl"

// Accurate atan and atan2 for the coordinate conversions. GLSL's built-ins have no precision
// requirement worth the name (lavapipe's atan is off by 3.3e-6). These keep every angle within
// about 0.6 ulp of the exact value of the f32 inputs: angles near pi are held as a hi + lo pair
// until the last addition, so that the only large error is the final rounding (1.2e-7 at pi).
// `precise` keeps compilers from reassociating or fusing the compensated sums.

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

// atan(t) for t in [0, 1] as hi + lo (musl's atanf: reduction about 0.5 and 1, an odd
// minimax polynomial, atan of the reduction point split in two floats).
vec2 atan01_pair(float t) {
    bool r0 = t >= 0.4375;
    bool r1 = t >= 0.6875;
    // 2t - 1 and t - 1 are exact in these ranges (Sterbenz), so the reduced argument has only
    // the rounding of the denominator and of the division.
    float num = r1 ? t - 1.0 : (r0 ? 2.0 * t - 1.0 : t);
    float den = r1 ? t + 1.0 : (r0 ? 2.0 + t : 1.0);
    float x = num / den;
    float z = x * x;
    float w = z * z;
    float s1 = z * (3.3333328366e-01 + w * (1.4253635705e-01 + w * 6.1687607318e-02));
    float s2 = w * (-1.9999158382e-01 + w * -1.0648017377e-01);
    float hi = r1 ? 7.8539812565e-01 : (r0 ? 4.6364760399e-01 : 0.0);
    float lo = r1 ? 3.7748947079e-08 : (r0 ? 5.0121582440e-09 : 0.0);
    precise float poly = x - x * (s1 + s2);
    vec2 s = two_sum(hi, poly);
    return vec2(s.x, s.y + lo);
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

// atan2(y, x) in [-pi, pi] with C's rules for zeros and infinities: atan2(+-0, +0) = +-0,
// atan2(+-0, -0) = +-pi, the sign of the result is the sign of y; NaN in, NaN out.
float atan2_accurate(float y, float x) {
    float ax = abs(x);
    float ay = abs(y);
    float big = max(ax, ay);
    float small = min(ax, ay);
    // inf / inf is 1 (atan2(inf, inf) = pi/4), 0 / 0 is 0.
    float t = big == 0.0 ? 0.0 : (isinf(big) ? (isinf(small) ? 1.0 : 0.0) : small / big);
    vec2 z = atan01_pair(t);
    if (ay > ax) {
        z = minus_pair(COORDS_PIO2_HI, COORDS_PIO2_LO, z);
    }
    if (sign_bit(x)) {
        z = minus_pair(COORDS_PI_HI, COORDS_PI_LO, z);
    }
    float r = with_sign_of(z.x + z.y, y);
    return (coords_is_nan(x) || coords_is_nan(y)) ? x + y : r;
}

// atan(x), any x.
float atan_accurate(float x) {
    return atan2_accurate(x, 1.0);
}

// sqrt(x^2 + y^2 + z^2) without overflow or underflow in the squares: scaled by the largest
// |component| when the plain sum of squares is out of the safe range.
float length_accurate(vec3 v) {
    float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    float d = dot(v, v);
    bool safe = m > 1e-18 && m < 1e18;
    vec3 s = v / (m == 0.0 ? 1.0 : m);
    float scaled = m * sqrt(dot(s, s));
    return safe ? sqrt(d) : (isinf(m) ? m : scaled);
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

// (rho, phi, z) of p.
vec3 cartesian_to_cylindrical(vec3 p) {
    return vec3(length_accurate(p.xy), azimuth(p.y, p.x), p.z);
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
// gives (0, 0, 0). theta is atan2(rho, z), accurate near the poles where acos(z / r) is not.
vec3 cartesian_to_spherical(vec3 p) {
    float r = length_accurate(p);
    float rho = length_accurate(p.xy);
    float theta = r == 0.0 ? 0.0 : atan2_accurate(rho, p.z);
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
