#version 450
// p'_i = M_i p_i, one matrix per item. A matrix whose bottom row (column-vector form) is not
// (0, 0, 0, 1) within AFFINE_TOLERANCE (as glam's transform_point3 asserts), or that holds a NaN
// or infinity, is reported through the status buffer; the bottom row is otherwise ignored.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

#pragma vkxform buffer 2 readonly mat4 mats

vec3 apply_checked(uint i, vec3 p) {
    mat4 m = mats[i];
    bool bad = abs(m[0].w) > AFFINE_TOLERANCE || abs(m[1].w) > AFFINE_TOLERANCE
        || abs(m[2].w) > AFFINE_TOLERANCE || abs(m[3].w - 1.0) > AFFINE_TOLERANCE
        || any_non_finite(m[0]) || any_non_finite(m[1]) || any_non_finite(m[2])
        || any_non_finite(m[3]);
    if (bad && i < pc.count) {
        report_bad(0u, i);
    }
    return affine_apply(m, p);
}

#ifdef VARIANT_WIDE
#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 3 writeonly vec4 dst

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    vec3 p0, p1, p2, p3;
    unpack4(src[3u * u], src[3u * u + 1u], src[3u * u + 2u], p0, p1, p2, p3);
    uint i = 4u * u;
    vec4 a, b, c;
    pack4(apply_checked(i, p0), apply_checked(i + 1u, p1), apply_checked(i + 2u, p2),
          apply_checked(i + 3u, p3), a, b, c);
    dst[3u * u] = a;
    dst[3u * u + 1u] = b;
    dst[3u * u + 2u] = c;
}
#else
#pragma vkxform buffer 1 readonly float src
#pragma vkxform buffer 3 writeonly float dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    uint f = 3u * i;
    vec3 q = apply_checked(i, vec3(src[f], src[f + 1u], src[f + 2u]));
    dst[f] = q.x;
    dst[f + 1u] = q.y;
    dst[f + 2u] = q.z;
}
#endif
