#version 450
// p' = M p for packed xyz items, one matrix for all. Points use M as given (w = 1); vectors and
// normals use a matrix whose translation column the host set to zero, so one kernel serves all.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    mat4 m;
} pc;

vec3 apply(vec3 p) {
    return affine_apply(pc.m, p);
}

#ifdef VARIANT_WIDE
// Four items per invocation through three vec4 accesses; surplus invocations clamp to the last
// unit and rewrite it with the same values, so no branch sits around the accesses.
#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 2 writeonly vec4 dst

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    vec3 p0, p1, p2, p3;
    unpack4(src[3u * u], src[3u * u + 1u], src[3u * u + 2u], p0, p1, p2, p3);
    vec4 a, b, c;
    pack4(apply(p0), apply(p1), apply(p2), apply(p3), a, b, c);
    dst[3u * u] = a;
    dst[3u * u + 1u] = b;
    dst[3u * u + 2u] = c;
}
#else
// One item per invocation, consecutive lanes on consecutive items.
#pragma vkxform buffer 1 readonly float src
#pragma vkxform buffer 2 writeonly float dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec3 p = apply(vec3(src[3u * i], src[3u * i + 1u], src[3u * i + 2u]));
    dst[3u * i] = p.x;
    dst[3u * i + 1u] = p.y;
    dst[3u * i + 2u] = p.z;
}
#endif
