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

layout(std430, set = 0, binding = 1) readonly buffer A { vec4 qa[]; };
layout(std430, set = 0, binding = 2) readonly buffer B { vec4 qb[]; };
layout(std430, set = 0, binding = 3) readonly buffer T { float ts[]; };
layout(std430, set = 0, binding = 4) writeonly buffer Dst { vec4 dst[]; };

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec4 a = qa[i];
    vec4 b = qb[i];
    float t = ts[i];
    if (quat_bad(a) || quat_bad(b) || non_finite(t)) {
        report_bad(i);
    }
    dst[i] = quat_interpolate(a, b, t, OP == 1u);
}
