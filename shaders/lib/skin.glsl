#ifndef VKXFORM_SKIN_GLSL
#define VKXFORM_SKIN_GLSL
#include "quat.glsl"

// Skinning math shared by the skinning kernels. Joint matrices are affine mat4 (column-major,
// p' = M p). Weights arrive normalised to sum 1; a vertex whose weights are all zero keeps its
// bind pose (the identity).

// Linear blend: the weighted sum of the four joint matrices (the identity when w is zero).
mat4 blend_matrices(mat4 m0, mat4 m1, mat4 m2, mat4 m3, vec4 w) {
    if (w == vec4(0.0)) {
        return mat4(1.0);
    }
    return m0 * w.x + m1 * w.y + m2 * w.z + m3 * w.w;
}

// n' = (B3^-1)^T n, renormalised, from the cofactors of B's upper 3x3 (det B times the inverse
// transpose: no division), with the sign of det B so that mirrored joints keep the normal's side.
vec3 blend_normal(mat4 b, vec3 n) {
    vec3 x = b[0].xyz, y = b[1].xyz, z = b[2].xyz;
    vec3 yz = cross(y, z);
    vec3 r = yz * n.x + cross(z, x) * n.y + cross(x, y) * n.z;
    float det = dot(x, yz);
    return normalize(det < 0.0 ? -r : r);
}

// A rotation times a uniform scale, with the translation: (unit rotation quaternion, dual part
// of the rigid motion, scale). The scale is the mean length of the three axes (equal for the
// matrices dual-quaternion skinning accepts; sqrt is exact to an ulp where pow is not).
void matrix_to_dual_quat(mat4 m, out vec4 real, out vec4 dual, out float scale) {
    scale = (length(m[0].xyz) + length(m[1].xyz) + length(m[2].xyz)) * (1.0 / 3.0);
    float inv = scale > 0.0 ? 1.0 / scale : 1.0;
    // Rows r, columns c of the unscaled rotation: r_rc = m[c][r] / scale.
    float m00 = m[0].x * inv, m01 = m[1].x * inv, m02 = m[2].x * inv;
    float m10 = m[0].y * inv, m11 = m[1].y * inv, m12 = m[2].y * inv;
    float m20 = m[0].z * inv, m21 = m[1].z * inv, m22 = m[2].z * inv;
    // The four classic forms, each proportional to the quaternion; the one built around the
    // largest of (trace, m00, m11, m22) is well conditioned. Selected without branches.
    float tr = m00 + m11 + m22;
    vec4 qw = vec4(m21 - m12, m02 - m20, m10 - m01, 1.0 + tr);
    vec4 qx = vec4(1.0 + m00 - m11 - m22, m01 + m10, m02 + m20, m21 - m12);
    vec4 qy = vec4(m01 + m10, 1.0 - m00 + m11 - m22, m12 + m21, m02 - m20);
    vec4 qz = vec4(m02 + m20, m12 + m21, 1.0 - m00 - m11 + m22, m10 - m01);
    vec4 q = qw;
    float best = tr;
    q = m00 > best ? qx : q;
    best = max(best, m00);
    q = m11 > best ? qy : q;
    best = max(best, m11);
    q = m22 > best ? qz : q;
    real = normalize(q);
    dual = 0.5 * quat_mul(vec4(m[3].xyz, 0.0), real);
}

// The rigid motion of a unit dual quaternion applied to p.
vec3 dual_quat_apply(vec4 real, vec4 dual, vec3 p) {
    vec3 r = real.xyz;
    vec3 moved = p + 2.0 * cross(r, cross(r, p) + real.w * p);
    vec3 t = 2.0 * (real.w * dual.xyz - dual.w * r + cross(r, dual.xyz));
    return moved + t;
}

#endif
