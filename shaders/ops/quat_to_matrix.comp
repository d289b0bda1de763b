#version 450
// The rotation matrix of q = (x, y, z, w), for q normalised first (so any non-zero q gives a pure
// rotation). Its rows in the row-vector form (p' = p M) are glam's columns, so the
// 3x3 block is written column by column as glam stores it. `MAT3_OUT != 0` writes 9 floats per item
// (glam Mat3), else 16 (glam Mat4 with zero translation).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

layout(constant_id = 1) const uint MAT3_OUT = 0u;

#pragma vkxform buffer 1 readonly vec4 src
#pragma vkxform buffer 2 writeonly float dst

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    vec4 q = src[i];
    if (quat_bad(q)) {
        report_bad(0u, i);
    }
    mat3 r = quat_to_mat3(quat_unit(q));
    vec3 r0 = r[0], r1 = r[1], r2 = r[2];
    if (MAT3_OUT != 0u) {
        uint o = 9u * i;
        dst[o] = r0.x; dst[o + 1u] = r0.y; dst[o + 2u] = r0.z;
        dst[o + 3u] = r1.x; dst[o + 4u] = r1.y; dst[o + 5u] = r1.z;
        dst[o + 6u] = r2.x; dst[o + 7u] = r2.y; dst[o + 8u] = r2.z;
    } else {
        uint o = 16u * i;
        dst[o] = r0.x; dst[o + 1u] = r0.y; dst[o + 2u] = r0.z; dst[o + 3u] = 0.0;
        dst[o + 4u] = r1.x; dst[o + 5u] = r1.y; dst[o + 6u] = r1.z; dst[o + 7u] = 0.0;
        dst[o + 8u] = r2.x; dst[o + 9u] = r2.y; dst[o + 10u] = r2.z; dst[o + 11u] = 0.0;
        dst[o + 12u] = 0.0; dst[o + 13u] = 0.0; dst[o + 14u] = 0.0; dst[o + 15u] = 1.0;
    }
}
