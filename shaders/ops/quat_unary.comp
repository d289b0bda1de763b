#version 450
// One quaternion in, one out, per item; `op` selects: 0 normalise, 1 inverse (conj(q) / |q|^2),
// 2 product a_i b_i (second input in binding 2). Zero or non-finite inputs are reported through
// the status buffer: check 0 for the first input, 1 for the second.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

layout(constant_id = 1) const uint OP = 0u;

#pragma vkxform buffer 1 readonly vec4 qa
#pragma vkxform buffer 2 readonly vec4 qb
#pragma vkxform buffer 3 writeonly vec4 dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec4 q = qa[i];
    vec4 r;
    if (quat_bad(q)) {
        report_bad(0u, i);
    }
    if (OP == 2u) {
        vec4 b = qb[i];
        if (quat_bad(b)) {
            report_bad(1u, i);
        }
        r = quat_mul(q, b);
    } else {
        // conj(q) / |q|^2 = conj(s) / |s|^2 / m with s = q / m (divided in two steps so that
        // |s|^2 m cannot overflow).
        float m = max_abs4(q);
        vec4 s = q / m;
        r = OP == 0u ? s * inversesqrt(dot(s, s)) : vec4(-s.xyz, s.w) / dot(s, s) / m;
    }
    dst[i] = r;
}
