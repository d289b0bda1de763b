#version 450
// One quaternion in, one out, per item; `op` selects: 0 normalise, 1 inverse (conj(q) / |q|^2),
// 2 product a_i b_i (second input in binding 2). Zero or non-finite inputs (zero only matters
// for 0 and 1) are reported through the status buffer.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    uint op;
} pc;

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
    if (pc.op == 2u) {
        vec4 b = qb[i];
        bad = any_non_finite(q) || any_non_finite(b);
        r = quat_mul(q, b);
    } else {
        float n2 = dot(q, q);
        bad = quat_bad(q);
        r = pc.op == 0u ? q / sqrt(n2) : vec4(-q.xyz, q.w) / n2;
    }
    if (bad) {
        report_bad(i);
    }
    dst[i] = r;
}
