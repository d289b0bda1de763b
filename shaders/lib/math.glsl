#ifndef VKXFORM_MATH_GLSL
#define VKXFORM_MATH_GLSL
// Accurate scalar functions. Vulkan only requires sin/cos to 2^-11 absolute on [-pi, pi] (and
// nothing outside it) and says nothing of acos beyond "derived", and lavapipe's acos is off by
// 1.6e-4; these give ~1e-7 on any device. `precise` keeps the compiler from reassociating or
// fusing the range reductions. Needs common.glsl (non_finite).

// sin(x) and cos(x) to ~1e-7 absolute for every finite x (NaN for NaN and infinities), and
// sin_cos_mul(a, b) of the exact product a * b, never rounded or overflowed first. The port,
// operation for operation, is vkxform::cpu::trig, whose tests sweep every binade.
//
// |x| < 8192: Cody-Waite reduction by pi/2 with pi/4 split into three constants (Cephes sinf):
// j * DP1 and j * DP2 are exact for the even quadrant counts j < 2^14 there. Beyond, Payne-Hanek
// in 32-bit integers (libm's __rem_pio2f without doubles, which shaders cannot count on).
// Either way, minimax polynomials on [-pi/4, pi/4] and a quarter-turn rotation. SIMD compilers
// (llvmpipe) run both sides of a divergent branch, so the Payne-Hanek path costs every call
// some time there: it is written to be short, and sin_cos_small leaves it out.

const float TRIG_FAST_LIMIT = 8192.0;

// (sin r, cos r) for r in about [-pi/4, pi/4], rotated by q quarter turns (q in 0..3), the sine's
// sign bit then flipped by neg (0 or 0x80000000u). Signs are set with bit operations.
vec2 sin_cos_quadrant(float r, uint q, uint neg) {
    float z = r * r;
    float s = r + r * z * ((-1.9515295891e-4 * z + 8.3321608736e-3) * z - 1.6666654611e-1);
    float c = 1.0 - 0.5 * z + z * z * ((2.443315711809948e-5 * z - 1.388731625493765e-3) * z + 4.166664568298827e-2);
    bool swap = (q & 1u) != 0u;
    float sv = swap ? c : s;
    float cv = swap ? s : c;
    uint sin_neg = ((q & 2u) << 30u) ^ neg;
    uint cos_neg = ((q + 1u) & 2u) << 30u;
    return vec2(uintBitsToFloat(floatBitsToUint(sv) ^ sin_neg),
                uintBitsToFloat(floatBitsToUint(cv) ^ cos_neg));
}

// Quadrant count q (mod 4) and remainder r of ax in [0, 8192).
void reduce_cody_waite(float ax, out uint q, out float r) {
    float j = floor(ax * 1.27323954473516); // 4/pi
    j += mod(j, 2.0);                         // round up to even: j = 2 * quadrant count
    precise float rr = ((ax - j * 0.78515625) - j * 2.4187564849853515625e-4) - j * 3.77489497744594108e-8;
    q = uint(int(j) >> 1) & 3u;
    r = rr;
}

// One of five words by kk in 0..4 (selects: a dynamically indexed constant array costs a copy of
// the array per invocation on some compilers).
uint pick5(uint kk, uint u0, uint u1, uint u2, uint u3, uint u4) {
    return kk == 0u ? u0 : kk == 1u ? u1 : kk == 2u ? u2 : kk == 3u ? u3 : u4;
}

// Quadrant count (mod 4) and remainder in [-pi/4, pi/4] of the exact product |a| |b| of two
// normal floats, for products from 2^-16 with |a| finite and |b| < 2^16 (every |x| >= 8192
// times 1, and every |t theta| >= 8192 with theta < 2^16).
void reduce_payne_hanek(float a, float b, out uint q, out float r) {
    uint ba = floatBitsToUint(a);
    uint bb = floatBitsToUint(b);
    // |a b| = M 2^E exactly with the 24-bit mantissas multiplied, M = mh 2^32 + ml < 2^48 and
    // E = (biased exponents) - 300.
    uint mh, ml;
    umulExtended((ba & 0x007fffffu) | 0x00800000u, (bb & 0x007fffffu) | 0x00800000u, mh, ml);
    // The 96-bit window W of the bits of 2/pi starts at bit E - 1 after the binary point:
    // earlier bits add whole multiples of 4 quarter turns. Then |a b| 2/pi = M W / 2^94 modulo
    // 4, and the bits after the window move it by less than 2^-46. With o = E + 94 the window
    // is bits o .. o + 95 of the table 0, 0, 0, bits of 2/pi; o is in 32 .. 191 here.
    uint o = uint(clamp(int((ba >> 23u) & 0xffu) + int((bb >> 23u) & 0xffu) - 206, 32, 191));
    uint kk = (o >> 5u) - 1u;
    uint sh = o & 31u;
    uint t0 = pick5(kk, 0u, 0u, 0xA2F9836Eu, 0x4E441529u, 0xFC2757D1u);
    uint t1 = pick5(kk, 0u, 0xA2F9836Eu, 0x4E441529u, 0xFC2757D1u, 0xF534DDC0u);
    uint t2 = pick5(kk, 0xA2F9836Eu, 0x4E441529u, 0xFC2757D1u, 0xF534DDC0u, 0xDB629599u);
    uint t3 = pick5(kk, 0x4E441529u, 0xFC2757D1u, 0xF534DDC0u, 0xDB629599u, 0x3C439041u);
    // `>> 1u >> (31u - sh)` because a shift by 32 is undefined.
    uint rs = 31u - sh;
    uint w0 = (t0 << sh) | ((t1 >> 1u) >> rs);
    uint w1 = (t1 << sh) | ((t2 >> 1u) >> rs);
    uint w2 = (t2 << sh) | ((t3 >> 1u) >> rs);
    // Words 1 and 2 (bits 32..95) of M W; the carries of word 0 move the fraction by less than
    // 2^-60, so it is not formed.
    uint h11, l11, h12, l12, h22, l22;
    umulExtended(ml, w1, h11, l11);
    umulExtended(ml, w2, h12, l12);
    umulExtended(mh, w2, h22, l22);
    uint c1, c2;
    uint p1 = uaddCarry(uaddCarry(l11, h12, c1), l22, c2);
    uint p2 = ml * w0 + h11 + mh * w1 + h22 + c1 + c2;
    // Bits 94-95 are the quadrant count, the 62 below them the fraction of a quarter turn; a
    // fraction of a half or more is the next quadrant minus the rest (two's complement).
    uint fhi = (p2 << 2u) | (p1 >> 30u);
    uint flo = p1 << 2u;
    q = ((p2 >> 30u) + (fhi >> 31u)) & 3u;
    // fraction = a1 2^-16 + a2 2^-32 + a3 2^-48 (+ < 2^-48), each part exact as a float.
    float a1 = float(int(fhi) >> 16) * (1.0 / 65536.0);
    float a2 = float(fhi & 0xffffu) * (1.0 / 4294967296.0);
    float a3 = float(flo >> 16u) * (1.0 / 281474976710656.0);
    precise float u = a2 + a3;
    // r = fraction * pi/2, pi/2 = 1.5703125 + 4.838267948966e-4: a1 * 1.5703125 is exact.
    precise float rr = a1 * 1.5703125 + (a1 * 4.838267948966e-4 + u * 1.57079632679489662);
    r = rr;
}

const float TRIG_NAN = uintBitsToFloat(0x7fc00000u);

// sin_cos for |x| < 8192 only (angles known to be small, such as an acos): no Payne-Hanek.
vec2 sin_cos_small(float x) {
    uint q;
    float r;
    reduce_cody_waite(abs(x), q, r);
    return sin_cos_quadrant(r, q, floatBitsToUint(x) & 0x80000000u);
}

vec2 sin_cos(float x) {
    float ax = abs(x);
    uint q;
    float r;
    if (ax < TRIG_FAST_LIMIT) {
        reduce_cody_waite(ax, q, r);
    } else {
        reduce_payne_hanek(x, 1.0, q, r);
    }
    vec2 sc = sin_cos_quadrant(r, q, floatBitsToUint(x) & 0x80000000u);
    return non_finite(x) ? vec2(TRIG_NAN) : sc;
}

// High part of x with 12 significant bits, so that products of high and low parts are exact
// (a mask, not Veltkamp's 4097 x, which overflows for large x).
float split_hi(float x) {
    return uintBitsToFloat(floatBitsToUint(x) & 0xfffff000u);
}

// a b - p exactly for p = fl(a b) (Dekker's product), without relying on a fused multiply-add,
// which a device may or may not apply.
float product_error(float a, float b, float p) {
    float ah = split_hi(a);
    float bh = split_hi(b);
    precise float al = a - ah;
    precise float bl = b - bh;
    precise float e = (((ah * bh - p) + ah * bl) + al * bh) + al * bl;
    return e;
}

// sin_cos_mul for |a b| < 8192 only (such as a track's local parameter in [0, 1) times an
// angle): no Payne-Hanek, the product still exact.
vec2 sin_cos_mul_small(float a, float b) {
    precise float p = a * b;
    uint neg = floatBitsToUint(p) & 0x80000000u;
    uint q;
    float r;
    reduce_cody_waite(abs(p), q, r);
    float e = uintBitsToFloat(floatBitsToUint(product_error(a, b, p)) ^ neg);
    precise float re = r + e;
    return sin_cos_quadrant(re, q, neg);
}

vec2 sin_cos_mul(float a, float b) {
    precise float p = a * b;
    float ap = abs(p);
    uint neg = floatBitsToUint(p) & 0x80000000u;
    uint q;
    float r;
    if (ap < TRIG_FAST_LIMIT) {
        // Cody-Waite on |p|, then the rounding error of p added back with the sign of p.
        reduce_cody_waite(ap, q, r);
        float e = uintBitsToFloat(floatBitsToUint(product_error(a, b, p)) ^ neg);
        precise float re = r + e;
        r = re;
    } else {
        reduce_payne_hanek(a, b, q, r);
    }
    vec2 sc = sin_cos_quadrant(r, q, neg);
    return (non_finite(a) || non_finite(b)) ? vec2(TRIG_NAN) : sc;
}

// acos(x) to ~2.2e-7 on [-1, 1] (inputs outside are clamped): asin by a rational minimax on
// [0, 0.5] with the half-angle identity for |x| > 0.5, pi/2 split in two floats (musl acosf).
float acos_accurate(float x) {
    x = clamp(x, -1.0, 1.0);
    float ax = abs(x);
    bool big = ax > 0.5;
    precise float half_one_minus = (1.0 - ax) * 0.5;
    float z = big ? half_one_minus : x * x;
    float s = big ? sqrt(half_one_minus) : x;
    float r = z * (1.6666587e-1 + z * (-4.2743422e-2 + z * -8.656363e-3)) / (1.0 + z * -7.0662963e-1);
    precise float w = s * r;
    precise float h = 1.57079625129699707031 - (s + (w - 7.54978942e-8));
    float far = x < 0.0 ? 2.0 * h : 2.0 * (s + w);
    return big ? far : h;
}

#endif
