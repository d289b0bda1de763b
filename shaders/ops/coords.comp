#version 450
// Coordinate conversions of packed xyz items: Cartesian <-> cylindrical (rho, phi, z) and
// Cartesian <-> spherical (r, theta, phi), conventions in shaders/lib/coords.glsl and
// src/ops/coords.rs. The conversion is a specialization constant.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "coords.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

// 0: Cartesian to cylindrical, 1: cylindrical to Cartesian, 2: Cartesian to spherical,
// 3: spherical to Cartesian.
layout(constant_id = 1) const uint CONVERSION = 0u;

vec3 convert(vec3 p) {
    if (CONVERSION == 0u) {
        return cartesian_to_cylindrical(p);
    } else if (CONVERSION == 1u) {
        return cylindrical_to_cartesian(p);
    } else if (CONVERSION == 2u) {
        return cartesian_to_spherical(p);
    }
    return spherical_to_cartesian(p);
}

#ifdef VARIANT_WIDE
// Four items per invocation through three vec4 accesses, the last unit clamped (see affine).
#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 2 writeonly vec4 dst

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    vec3 p0, p1, p2, p3;
    unpack4(src[3u * u], src[3u * u + 1u], src[3u * u + 2u], p0, p1, p2, p3);
    vec4 a, b, c;
    pack4(convert(p0), convert(p1), convert(p2), convert(p3), a, b, c);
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
    vec3 p = convert(vec3(src[3u * i], src[3u * i + 1u], src[3u * i + 2u]));
    dst[3u * i] = p.x;
    dst[3u * i + 1u] = p.y;
    dst[3u * i + 2u] = p.z;
}
#endif
