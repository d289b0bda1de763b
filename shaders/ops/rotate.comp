#version 450
// v' = q v q^-1 with one unit quaternion for all items (the host normalises it).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    vec4 q;
} pc;

#ifdef VARIANT_WIDE
#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 2 writeonly vec4 dst

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    vec3 p0, p1, p2, p3;
    unpack4(src[3u * u], src[3u * u + 1u], src[3u * u + 2u], p0, p1, p2, p3);
    vec4 a, b, c;
    pack4(quat_sandwich(pc.q, p0), quat_sandwich(pc.q, p1), quat_sandwich(pc.q, p2),
          quat_sandwich(pc.q, p3), a, b, c);
    dst[3u * u] = a;
    dst[3u * u + 1u] = b;
    dst[3u * u + 2u] = c;
}
#else
#pragma vkxform buffer 1 readonly float src
#pragma vkxform buffer 2 writeonly float dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec3 v = quat_sandwich(pc.q, vec3(src[3u * i], src[3u * i + 1u], src[3u * i + 2u]));
    dst[3u * i] = v.x;
    dst[3u * i + 1u] = v.y;
    dst[3u * i + 2u] = v.z;
}
#endif
