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

vec4 normalize4(vec4 q) {
    return q * inversesqrt(dot(q, q));
}

// SLERP between unit quaternions along the shorter arc, any t (extrapolation keeps constant
// angular speed); unit result. Needs math.glsl.
vec4 quat_slerp(vec4 a, vec4 b, float t) {
    float d = dot(a, b);
    float sgn = d < 0.0 ? -1.0 : 1.0;
    d *= sgn;
    float theta = acos_accurate(d);
    float inv_sin = 1.0 / sin_cos(theta).x;
    float sa = sin_cos((1.0 - t) * theta).x * inv_sin;
    float sb = sin_cos(t * theta).x * inv_sin;
    bool lerp = d > LERP_DOT_THRESHOLD;
    float wa = lerp ? 1.0 - t : sa;
    float wb = (lerp ? t : sb) * sgn;
    return normalize4(wa * a + wb * b);
}

// Normalised LERP along the shorter arc (not constant speed: it moves along the chord).
vec4 quat_nlerp(vec4 a, vec4 b, float t) {
    float sgn = dot(a, b) < 0.0 ? -1.0 : 1.0;
    return normalize4((1.0 - t) * a + (t * sgn) * b);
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
