#version 450
// out_i = SLERP(a_i, b_i, t_i) (op 0) or NLERP (op 1), inputs normalised first. A zero or
// non-finite quaternion, or a non-finite t, is reported through the status buffer.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "math.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

layout(constant_id = 1) const uint OP = 0u;

#pragma vkxform buffer 1 readonly vec4 qa
#pragma vkxform buffer 2 readonly vec4 qb
#pragma vkxform buffer 3 readonly float ts
#pragma vkxform buffer 4 writeonly vec4 dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec4 a = qa[i];
    vec4 b = qb[i];
    float t = ts[i];
    if (quat_bad(a)) {
        report_bad(0u, i);
    }
    if (quat_bad(b)) {
        report_bad(1u, i);
    }
    if (non_finite(t)) {
        report_bad(2u, i);
    }
    dst[i] = quat_interpolate(a, b, t, OP == 1u);
}
