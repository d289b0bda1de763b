#ifndef VKXFORM_MATH_GLSL
#define VKXFORM_MATH_GLSL
// Accurate scalar functions. Vulkan only requires sin/cos to 2^-11 absolute on [-pi, pi] and says
// nothing of acos beyond "derived", and lavapipe's acos is off by 1.6e-4; these give ~1e-7 on any
// device. `precise` keeps the compiler from reassociating the range reduction.

// sin(x) and cos(x): Cody-Waite reduction by pi/2 with three constants (exact for |x| < 8192),
// then minimax polynomials on [-pi/4, pi/4] (Cephes sinf/cosf).
vec2 sin_cos(float x) {
    precise float ax = abs(x);
    float j = floor(ax * 1.27323954473516); // 4/pi
    j += mod(j, 2.0);                         // round up to even
    precise float r = ((ax - j * 0.78515625) - j * 2.4187564849853515625e-4) - j * 3.77489497744594108e-8;
    float z = r * r;
    float s = r + r * z * ((-1.9515295891e-4 * z + 8.3321608736e-3) * z - 1.6666654611e-1);
    float c = 1.0 - 0.5 * z + z * z * ((2.443315711809948e-5 * z - 1.388731625493765e-3) * z + 4.166664568298827e-2);
    float q = mod(j, 8.0); // 0, 2, 4 or 6: which quarter turn
    bool swap = q == 2.0 || q == 6.0;
    float sv = swap ? c : s;
    float cv = swap ? s : c;
    float sin_sign = (q >= 4.0) ? -1.0 : 1.0;
    float cos_sign = (q == 2.0 || q == 4.0) ? -1.0 : 1.0;
    sv *= sin_sign * sign(x == 0.0 ? 1.0 : x);
    cv *= cos_sign;
    return vec2(sv, cv);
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
