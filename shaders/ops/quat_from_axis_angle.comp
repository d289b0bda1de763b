#version 450
// q_i = (sin(a_i / 2) * normalize(axis_i), cos(a_i / 2)): the axis-angle quaternion, with the axis
// normalised first. A zero or non-finite axis, or a non-finite angle, is reported.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "math.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

#pragma vkxform buffer 1 readonly float axes
#pragma vkxform buffer 2 readonly float angles
#pragma vkxform buffer 3 writeonly vec4 dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec3 axis = vec3(axes[3u * i], axes[3u * i + 1u], axes[3u * i + 2u]);
    float angle = angles[i];
    // Scale by the largest |component| first so that |axis|^2 neither overflows nor underflows.
    float m = max(max(abs(axis.x), abs(axis.y)), abs(axis.z));
    if (m == 0.0 || any_non_finite(vec4(axis, 0.0))) {
        report_bad(0u, i);
    }
    if (non_finite(angle)) {
        report_bad(1u, i);
    }
    axis /= m;
    float len2 = dot(axis, axis);
    vec2 sc = sin_cos(angle * 0.5);
    dst[i] = vec4(axis * (sc.x / sqrt(len2)), sc.y);
}
