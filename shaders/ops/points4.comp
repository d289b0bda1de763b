#version 450
// One transform for all 16-byte items (glam Vec3A, or Vec4 with its w kept): p' = M p for
// MODE 0 (the host passes the matrix for points, vectors or normals), p' = q p q^-1 for MODE 1
// (the unit quaternion in the first column). The fourth float of each item is copied through.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    mat4 m;
} pc;

layout(constant_id = 1) const uint MODE = 0u;

#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 2 writeonly vec4 dst

vec4 apply(vec4 p) {
    vec3 r = MODE == 0u ? affine_apply(pc.m, p.xyz) : quat_sandwich(pc.m[0], p.xyz);
    return vec4(r, p.w);
}

#ifdef VARIANT_WIDE
// Four items per invocation; surplus invocations clamp to the last unit and rewrite it with the
// same values, so no branch sits around the accesses.
void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    vec4 a = src[4u * u], b = src[4u * u + 1u], c = src[4u * u + 2u], d = src[4u * u + 3u];
    dst[4u * u] = apply(a);
    dst[4u * u + 1u] = apply(b);
    dst[4u * u + 2u] = apply(c);
    dst[4u * u + 3u] = apply(d);
}
#else
void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    dst[i] = apply(src[i]);
}
#endif
