#version 450
// One transform for all items held as three arrays (structure of arrays: xs, ys, zs): MODE 0
// p' = M p (the host passes the matrix for points, vectors or normals), MODE 1 p' = q p q^-1 (the
// unit quaternion in the first column).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    mat4 m;
} pc;

layout(constant_id = 1) const uint MODE = 0u;

vec3 apply(vec3 p) {
    return MODE == 0u ? affine_apply(pc.m, p) : quat_sandwich(pc.m[0], p);
}

#ifdef VARIANT_WIDE
#pragma vkxform buffer 1 readonly vec4 xs
#pragma vkxform buffer 2 readonly vec4 ys
#pragma vkxform buffer 3 readonly vec4 zs
#pragma vkxform buffer 4 writeonly vec4 out_xs
#pragma vkxform buffer 5 writeonly vec4 out_ys
#pragma vkxform buffer 6 writeonly vec4 out_zs

// Eight items per invocation: two vec4 of each axis. Surplus invocations clamp to the last unit.
void main() {
    uint last = (pc.count + 7u) / 8u - 1u;
    uint u = min(unit_index(pc.base), last);
    for (uint h = 0u; h < 2u; h++) {
        uint k = 2u * u + h;
        vec4 x = xs[k], y = ys[k], z = zs[k];
        vec3 p0 = apply(vec3(x.x, y.x, z.x));
        vec3 p1 = apply(vec3(x.y, y.y, z.y));
        vec3 p2 = apply(vec3(x.z, y.z, z.z));
        vec3 p3 = apply(vec3(x.w, y.w, z.w));
        out_xs[k] = vec4(p0.x, p1.x, p2.x, p3.x);
        out_ys[k] = vec4(p0.y, p1.y, p2.y, p3.y);
        out_zs[k] = vec4(p0.z, p1.z, p2.z, p3.z);
    }
}
#else
#pragma vkxform buffer 1 readonly float xs
#pragma vkxform buffer 2 readonly float ys
#pragma vkxform buffer 3 readonly float zs
#pragma vkxform buffer 4 writeonly float out_xs
#pragma vkxform buffer 5 writeonly float out_ys
#pragma vkxform buffer 6 writeonly float out_zs

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec3 p = apply(vec3(xs[i], ys[i], zs[i]));
    out_xs[i] = p.x;
    out_ys[i] = p.y;
    out_zs[i] = p.z;
}
#endif
