#version 450
// Axis conversions by a signed permutation P: component k of the result is sign[k] times
// component perm[k] of the input. Points, vectors and normals: P c. Quaternions: the host pushes
// det P * sign, so the vector part becomes det P * P v and w stays. Matrices: P M P^T, every entry
// one entry of M with both signs applied. Exact for every value (NaN, infinity, -0 included:
// negation flips the sign bit);
// zero or non-finite quaternions are reported (check 0).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    uvec4 perm;
    vec4 sign;
} pc;

// 0: xyz items, 1: quaternions, 2: 4x4 matrices.
layout(constant_id = 1) const uint KIND = 0u;

// x negated where s < 0: a sign-bit flip (OpFNegate), so even a NaN's sign is exact, where a
// product with -1 leaves it to the hardware.
float signed(float s, float x) {
    return s < 0.0 ? -x : x;
}

vec3 permute(vec3 v) {
    return vec3(signed(pc.sign.x, v[pc.perm.x]), signed(pc.sign.y, v[pc.perm.y]), signed(pc.sign.z, v[pc.perm.z]));
}

vec4 permute_quat(uint i, vec4 q) {
    if (quat_bad(q) && i < pc.count) {
        report_bad(0u, i);
    }
    return vec4(permute(q.xyz), q.w);
}

// Column c of P M P^T from the columns of M (perm and sign extended by (3, 1)).
vec4 permute_column(mat4 m, uint c) {
    uvec4 p = uvec4(pc.perm.xyz, 3u);
    vec4 s = vec4(pc.sign.xyz, 1.0);
    vec4 col = m[p[c]];
    return vec4(signed(s[c] * s.x, col[p.x]), signed(s[c] * s.y, col[p.y]), signed(s[c] * s.z, col[p.z]),
                signed(s[c], col.w));
}

#ifdef VARIANT_WIDE
// Four items per invocation in whole vec4s: 3 (xyz items), 4 (quaternions) or 16 (matrices);
// the last unit clamped (see affine).
#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 2 writeonly vec4 dst

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    if (KIND == 0u) {
        vec3 p0, p1, p2, p3;
        unpack4(src[3u * u], src[3u * u + 1u], src[3u * u + 2u], p0, p1, p2, p3);
        vec4 a, b, c;
        pack4(permute(p0), permute(p1), permute(p2), permute(p3), a, b, c);
        dst[3u * u] = a;
        dst[3u * u + 1u] = b;
        dst[3u * u + 2u] = c;
    } else if (KIND == 1u) {
        for (uint k = 0u; k < 4u; k++) {
            dst[4u * u + k] = permute_quat(4u * u + k, src[4u * u + k]);
        }
    } else {
        for (uint k = 0u; k < 4u; k++) {
            uint o = 16u * u + 4u * k;
            mat4 m = mat4(src[o], src[o + 1u], src[o + 2u], src[o + 3u]);
            for (uint c = 0u; c < 4u; c++) {
                dst[o + c] = permute_column(m, c);
            }
        }
    }
}
#else
#pragma vkxform buffer 1 readonly float src
#pragma vkxform buffer 2 writeonly float dst

vec4 load4(uint f) {
    return vec4(src[f], src[f + 1u], src[f + 2u], src[f + 3u]);
}

void store4(uint f, vec4 v) {
    dst[f] = v.x;
    dst[f + 1u] = v.y;
    dst[f + 2u] = v.z;
    dst[f + 3u] = v.w;
}

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    if (KIND == 0u) {
        uint f = 3u * i;
        vec3 v = permute(vec3(src[f], src[f + 1u], src[f + 2u]));
        dst[f] = v.x;
        dst[f + 1u] = v.y;
        dst[f + 2u] = v.z;
    } else if (KIND == 1u) {
        store4(4u * i, permute_quat(i, load4(4u * i)));
    } else {
        uint o = 16u * i;
        mat4 m = mat4(load4(o), load4(o + 4u), load4(o + 8u), load4(o + 12u));
        for (uint c = 0u; c < 4u; c++) {
            store4(o + 4u * c, permute_column(m, c));
        }
    }
}
#endif
