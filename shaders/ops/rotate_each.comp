#version 450
// v'_i = q_i v_i q_i^-1 (+ t_i when RIGID), any non-zero q_i. Zero or non-finite quaternions are
// reported through the status buffer in the same pass.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

layout(constant_id = 1) const uint RIGID = 0u;

#pragma vkxform buffer 2 readonly vec4 rot

vec3 apply_checked(uint i, vec3 v, vec3 t) {
    vec4 q = rot[i];
    if (quat_bad(q) && i < pc.count) {
        report_bad(0u, i);
    }
    return quat_rotate(q, v) + t;
}

#ifdef VARIANT_WIDE
#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 4 readonly vec4 trans
#pragma vkxform buffer 3 writeonly vec4 dst

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    vec3 p0, p1, p2, p3;
    unpack4(src[3u * u], src[3u * u + 1u], src[3u * u + 2u], p0, p1, p2, p3);
    vec3 t0 = vec3(0.0), t1 = vec3(0.0), t2 = vec3(0.0), t3 = vec3(0.0);
    if (RIGID != 0u) {
        unpack4(trans[3u * u], trans[3u * u + 1u], trans[3u * u + 2u], t0, t1, t2, t3);
    }
    uint i = 4u * u;
    vec4 a, b, c;
    pack4(apply_checked(i, p0, t0), apply_checked(i + 1u, p1, t1), apply_checked(i + 2u, p2, t2),
          apply_checked(i + 3u, p3, t3), a, b, c);
    dst[3u * u] = a;
    dst[3u * u + 1u] = b;
    dst[3u * u + 2u] = c;
}
#else
#pragma vkxform buffer 1 readonly float src
#pragma vkxform buffer 4 readonly float trans
#pragma vkxform buffer 3 writeonly float dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    uint f = 3u * i;
    vec3 t = vec3(0.0);
    if (RIGID != 0u) {
        t = vec3(trans[f], trans[f + 1u], trans[f + 2u]);
    }
    vec3 v = apply_checked(i, vec3(src[f], src[f + 1u], src[f + 2u]), t);
    dst[f] = v.x;
    dst[f + 1u] = v.y;
    dst[f + 2u] = v.z;
}
#endif
