#version 450
// One quaternion in, one out, per item; `op` selects: 0 normalise, 1 inverse (conj(q) / |q|^2),
// 2 product a_i b_i (second input in binding 2). Zero or non-finite inputs (zero only matters
// for 0 and 1) are reported through the status buffer.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

layout(constant_id = 1) const uint OP = 0u;

layout(std430, set = 0, binding = 1) readonly buffer A { vec4 qa[]; };
layout(std430, set = 0, binding = 2) readonly buffer B { vec4 qb[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Dst { vec4 dst[]; };

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec4 q = qa[i];
    vec4 r;
    bool bad;
    if (OP == 2u) {
        vec4 b = qb[i];
        bad = any_non_finite(q) || any_non_finite(b);
        r = quat_mul(q, b);
    } else {
        // conj(q) / |q|^2 = conj(s) / |s|^2 / m with s = q / m (divided in two steps so that
        // |s|^2 m cannot overflow).
        float m = max_abs4(q);
        vec4 s = q / m;
        bad = quat_bad(q);
        r = OP == 0u ? s * inversesqrt(dot(s, s)) : vec4(-s.xyz, s.w) / dot(s, s) / m;
    }
    if (bad) {
        report_bad(i);
    }
    dst[i] = r;
}
