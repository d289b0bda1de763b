#ifndef VKXFORM_QUAT_GLSL
#define VKXFORM_QUAT_GLSL
#include "math.glsl"

// Quaternion math shared by the quaternion kernels. Quaternions are vec4(x, y, z, w): vector part
// in xyz, scalar part in w, as glam stores them.

// Hamilton (Grassman) product a b: (r1 r2 - v1.v2, r1 v2 + r2 v1 + v1 x v2). Rotation b first.
vec4 quat_mul(vec4 a, vec4 b) {
    return vec4(a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz), a.w * b.w - dot(a.xyz, b.xyz));
}

// q v conj(q) for v as the pure quaternion (0, v): the sandwich product expanded as glam does.
// Equals |q|^2 times the rotation of v, so it is the rotation itself for unit q.
vec3 quat_sandwich(vec4 q, vec3 v) {
    float b2 = dot(q.xyz, q.xyz);
    return v * (q.w * q.w - b2) + q.xyz * (dot(v, q.xyz) * 2.0) + cross(q.xyz, v) * (q.w * 2.0);
}

// Largest |component| of q.
float max_abs4(vec4 q) {
    vec4 a = abs(q);
    return max(max(a.x, a.y), max(a.z, a.w));
}

// True when q cannot be a rotation: all components zero, or a NaN/infinity in one.
bool quat_bad(vec4 q) {
    return any_non_finite(q) || max_abs4(q) == 0.0;
}

// q divided by its largest |component|: same rotation, and |q|^2 in [1, 4], so squared lengths
// neither overflow (|q| > 1.8e19) nor lose precision to denormals (|q| < 1e-19).
vec4 quat_scaled(vec4 q) {
    return q / max_abs4(q);
}

// q v q^-1 for any non-zero q: q^-1 = conj(q) / |q|^2.
vec3 quat_rotate(vec4 q, vec3 v) {
    vec4 s = quat_scaled(q);
    return quat_sandwich(s, v) / dot(s, s);
}

// q / |q| for any non-zero finite q.
vec4 quat_unit(vec4 q) {
    vec4 s = quat_scaled(q);
    return s * inversesqrt(dot(s, s));
}

// Above this |a.b| SLERP uses the LERP weights: theta < 1.41e-3, where the difference is below
// 1e-10 for t in [0, 1] (see vkxform::cpu::slerp::LERP_DOT_THRESHOLD for the analysis).
const float LERP_DOT_THRESHOLD = 1.0 - 1.0e-6;

// 2^-e for m > 0 in the binade [2^e, 2^(e+1)), e held to [-126, 126] so that the factor is a
// normal float: m * pow2_inverse(m) is in [1, 4) and exact.
float pow2_inverse(float m) {
    uint e = clamp((floatBitsToUint(m) >> 23u) & 0xffu, 1u, 253u);
    return uintBitsToFloat((254u - e) << 23u);
}

// The hemisphere decision, on s = q p with p = pow2_inverse(max_abs4(q)) (exact): components
// of s below 2^-40, and those that were subnormal in q (below 2^-126 p), count as zero. Every
// product and sum of the dot of two such vectors is then zero or a normal float (a multiple of
// 2^-103), so no device's treatment of subnormals (it may flush them) can change it.
vec4 hemisphere_kept(vec4 s, float p) {
    float limit = max(uintBitsToFloat(0x2b800000u), 1.17549435e-38 * p);
    return mix(s, vec4(0.0), lessThan(abs(s), vec4(limit)));
}

// -1.0 when b must be negated to lie in a's hemisphere (a.b < 0), else 1.0, for any finite
// lengths, from sa = a pa and sb = b pb as above. Bit for bit the decision of
// vkxform::cpu::slerp::hemisphere_sign, so that the device and the reference take the same arc
// even when a.b is a rounding error from zero: the inputs as given (not normalised: division
// and inversesqrt round differently per device), scaled by exact powers of two, and a fixed
// association with no fused multiply-add.
float hemisphere_sign_scaled(vec4 sa, float pa, vec4 sb, float pb) {
    vec4 ka = hemisphere_kept(sa, pa);
    vec4 kb = hemisphere_kept(sb, pb);
    precise float xy = ka.x * kb.x + ka.y * kb.y;
    precise float zw = ka.z * kb.z + ka.w * kb.w;
    precise float d = xy + zw;
    return d < 0.0 ? -1.0 : 1.0;
}

// wa a + wb b scaled to unit length. With any_t the weights are first scaled by the exact
// power of two that brings the larger into [1, 4), so any finite weights give a finite sum and
// the result is otherwise unchanged, and a sum too short to normalise (|v|^2 < 2^-100: only on
// the LERP path, as a + t (b - a) with b = a, or nearly, and |t| > 2^50) gives a itself.
// Without, the weights must be moderate (t in [0, 1]).
vec4 blend_unit(vec4 a, vec4 b, float wa, float wb, bool any_t) {
    float s = any_t ? pow2_inverse(max(abs(wa), abs(wb))) : 1.0;
    vec4 v = (wa * s) * a + (wb * s) * b;
    float len2 = dot(v, v);
    return (any_t && len2 < 7.88860905e-31) ? a : v * inversesqrt(len2);
}

// SLERP from unit a to unit b as given (b already in a's hemisphere), unit result on the great
// circle through a and b, constant angular speed beyond [0, 1]. any_t: every finite t (else t
// in [0, 1] only, which leaves the code for large t out). sin(t theta) and cos(t theta) come
// from the exact product t theta, and sin((1 - t) theta) = sin theta cos(t theta) -
// cos theta sin(t theta), so no angle is rounded or overflows however large t is.
vec4 quat_slerp_arc(vec4 a, vec4 b, float t, bool any_t) {
    float d = dot(a, b);
    float theta = acos_accurate(d);
    vec2 s0 = sin_cos_small(theta);
    vec2 st = any_t ? sin_cos_mul(t, theta) : sin_cos_mul_small(t, theta);
    float inv_sin = 1.0 / s0.x;
    float sa = (s0.x * st.y - s0.y * st.x) * inv_sin;
    float sb = st.x * inv_sin;
    // The LERP weights as a + t (b - a): 1 - t and t would cancel for large t, that form
    // keeps b = a at a and b near a on the arc for any t.
    bool lerp = d > LERP_DOT_THRESHOLD;
    float wa = lerp ? 1.0 : sa;
    float wb = lerp ? t : sb;
    return blend_unit(a, lerp ? b - a : b, wa, wb, any_t);
}

// Normalised LERP from unit a to unit b as given (moves along the chord, not at constant
// speed), as a + t (b - a) (see quat_slerp_arc).
vec4 quat_nlerp_arc(vec4 a, vec4 b, float t, bool any_t) {
    return blend_unit(a, b - a, 1.0, t, any_t);
}

// q / |q| for a q of moderate length (a spline's value near unit length).
vec4 normalize4(vec4 q) {
    return q * inversesqrt(dot(q, q));
}

// SLERP and NLERP of track keys, whose hemispheres were fixed when the tracks were built, at a
// local parameter t in [0, 1).
vec4 quat_slerp(vec4 a, vec4 b, float t) {
    return quat_slerp_arc(a, b, t, false);
}

vec4 quat_nlerp(vec4 a, vec4 b, float t) {
    return quat_nlerp_arc(a, b, t, false);
}

// SLERP (or NLERP) along the shorter arc of non-zero finite quaternions of any length, any
// finite t: the hemisphere is decided on the inputs as given, then both are normalised.
vec4 quat_interpolate(vec4 a, vec4 b, float t, bool nlerp) {
    float pa = pow2_inverse(max_abs4(a));
    float pb = pow2_inverse(max_abs4(b));
    precise vec4 sa = a * pa;
    precise vec4 sb = b * pb;
    float sgn = hemisphere_sign_scaled(sa, pa, sb, pb);
    vec4 ua = sa * inversesqrt(dot(sa, sa));
    vec4 ub = sb * (inversesqrt(dot(sb, sb)) * sgn);
    return nlerp ? quat_nlerp_arc(ua, ub, t, true) : quat_slerp_arc(ua, ub, t, true);
}

// Rotation matrix columns of a unit quaternion (glam's Mat3::from_quat).
mat3 quat_to_mat3(vec4 q) {
    float x = q.x, y = q.y, z = q.z, w = q.w;
    return mat3(
        vec3(1.0 - 2.0 * y * y - 2.0 * z * z, 2.0 * x * y + 2.0 * z * w, 2.0 * x * z - 2.0 * y * w),
        vec3(2.0 * x * y - 2.0 * z * w, 1.0 - 2.0 * x * x - 2.0 * z * z, 2.0 * y * z + 2.0 * x * w),
        vec3(2.0 * x * z + 2.0 * y * w, 2.0 * y * z - 2.0 * x * w, 1.0 - 2.0 * x * x - 2.0 * y * y));
}

#endif
