#version 450
// Batched vector operations on packed xyz items a_i (and b_i): dot, cross, normalise (checked or
// zero for zero vectors), length, and the projection length of a_i onto the direction b_i. The
// operation is a specialization constant; zero and non-finite vectors where a direction is needed
// are reported through the status buffer (check 0: a in NORMALIZE, check 1: b in PROJECTION).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "coords.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

// 0 dot, 1 cross, 2 normalize, 3 normalize or zero, 4 length, 5 projection length.
layout(constant_id = 1) const uint OP = 0u;

const bool SCALAR_OUT = OP == 0u || OP == 4u || OP == 5u;

// True when v has no direction: all zero, or a NaN or infinity in a component.
bool no_direction(vec3 v) {
    return non_finite(v.x) || non_finite(v.y) || non_finite(v.z) || (v.x == 0.0 && v.y == 0.0 && v.z == 0.0);
}

// v / |v|, scaled by the largest |component| first so that neither tiny nor huge vectors lose
// the squares to underflow or overflow.
vec3 unit_of(vec3 v) {
    float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    vec3 s = v / m;
    return s / sqrt(dot(s, s));
}

// Result of item i as a vec4: xyz for vector results, x for scalar ones.
vec4 apply(uint i, vec3 a, vec3 b) {
    bool live = i < pc.count;
    // Directions and lengths take subnormal components as zero on every device (coords.glsl).
    if (OP >= 2u) {
        a = flush_subnormal(a);
        b = flush_subnormal(b);
    }
    if (OP == 0u) {
        return vec4(dot(a, b));
    } else if (OP == 1u) {
        return vec4(cross(a, b), 0.0);
    } else if (OP == 2u) {
        if (no_direction(a) && live) {
            report_bad(0u, i);
        }
        return vec4(unit_of(a), 0.0);
    } else if (OP == 3u) {
        return vec4(no_direction(a) ? vec3(0.0) : unit_of(a), 0.0);
    } else if (OP == 4u) {
        return vec4(length_accurate(a));
    }
    if (no_direction(b) && live) {
        report_bad(1u, i);
    }
    float m = max(max(abs(b.x), abs(b.y)), abs(b.z));
    vec3 s = b / m;
    return vec4(dot(a, s) / sqrt(dot(s, s)));
}

#ifdef VARIANT_WIDE
// Four items per invocation: three vec4 loads per input, one (scalar results) or three vec4
// stores, the last unit clamped (see affine).
#pragma vkxform buffer 1 readonly vec4 a
#pragma vkxform buffer 2 readonly vec4 b
#pragma vkxform buffer 3 writeonly vec4 dst

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    uint i = 4u * u;
    vec3 a0, a1, a2, a3;
    unpack4(a[3u * u], a[3u * u + 1u], a[3u * u + 2u], a0, a1, a2, a3);
    vec3 b0 = vec3(0.0), b1 = vec3(0.0), b2 = vec3(0.0), b3 = vec3(0.0);
    if (OP == 0u || OP == 1u || OP == 5u) {
        unpack4(b[3u * u], b[3u * u + 1u], b[3u * u + 2u], b0, b1, b2, b3);
    }
    vec4 r0 = apply(i, a0, b0), r1 = apply(i + 1u, a1, b1);
    vec4 r2 = apply(i + 2u, a2, b2), r3 = apply(i + 3u, a3, b3);
    if (SCALAR_OUT) {
        dst[u] = vec4(r0.x, r1.x, r2.x, r3.x);
    } else {
        vec4 x, y, z;
        pack4(r0.xyz, r1.xyz, r2.xyz, r3.xyz, x, y, z);
        dst[3u * u] = x;
        dst[3u * u + 1u] = y;
        dst[3u * u + 2u] = z;
    }
}
#else
#pragma vkxform buffer 1 readonly float a
#pragma vkxform buffer 2 readonly float b
#pragma vkxform buffer 3 writeonly float dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    uint f = 3u * i;
    vec3 va = vec3(a[f], a[f + 1u], a[f + 2u]);
    vec3 vb = vec3(0.0);
    if (OP == 0u || OP == 1u || OP == 5u) {
        vb = vec3(b[f], b[f + 1u], b[f + 2u]);
    }
    vec4 r = apply(i, va, vb);
    if (SCALAR_OUT) {
        dst[i] = r.x;
    } else {
        dst[f] = r.x;
        dst[f + 1u] = r.y;
        dst[f + 2u] = r.z;
    }
}
#endif
