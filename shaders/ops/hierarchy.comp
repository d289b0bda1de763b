#version 450
// Local joint transforms to model space: model[j] = model[parent[j]] * local[j] (roots: local[j]),
// for many poses; item pose * joints + j is joint j of that pose, in the caller's joint order.
//
// SCHEME 0 walks: one invocation per pose visits the joints in `order` (parents first), so a
// parent's model matrix is written before its children read it. SCHEME 1 covers one depth level:
// one invocation per (pose, joint of the level `order[level_begin .. level_end]`); the host
// dispatches the levels in turn with a barrier between them.
//
// INPUT 0 reads matrices (`src`), each checked to be finite and affine (check 0); INPUT 1 reads
// translation, rotation, scale (`trs`: three vec4, the last lane padding), each checked to be
// finite with a non-zero rotation (check 1); INPUT 2 reads affine matrices made on the device
// (sampled poses), their affine part only and unchecked.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    uint joints;
    uint level_begin;
    uint level_end;
} pc;

layout(constant_id = 1) const uint SCHEME = 0u;
layout(constant_id = 2) const uint INPUT = 0u; // 0 checked matrices, 1 TRS, 2 sampled matrices

#pragma vkxform buffer 1 readonly uint parents
#pragma vkxform buffer 2 readonly uint order
#pragma vkxform buffer 3 readonly mat4 src
#pragma vkxform buffer 4 readonly vec4 trs
#pragma vkxform buffer 5 mat4 dst

const uint NO_PARENT = 0xFFFFFFFFu;

// The local transform of item i, with its check.
mat4 local_of(uint i) {
    if (INPUT == 2u) {
        return mat4(vec4(src[i][0].xyz, 0.0), vec4(src[i][1].xyz, 0.0), vec4(src[i][2].xyz, 0.0),
                    vec4(src[i][3].xyz, 1.0));
    }
    if (INPUT == 0u) {
        mat4 m = src[i];
        bool bad = abs(m[0].w) > AFFINE_TOLERANCE || abs(m[1].w) > AFFINE_TOLERANCE
            || abs(m[2].w) > AFFINE_TOLERANCE || abs(m[3].w - 1.0) > AFFINE_TOLERANCE
            || any_non_finite(m[0]) || any_non_finite(m[1]) || any_non_finite(m[2])
            || any_non_finite(m[3]);
        if (bad) {
            report_bad(0u, i);
        }
        return m;
    }
    vec4 t = trs[3u * i];
    vec4 q = trs[3u * i + 1u];
    vec4 s = trs[3u * i + 2u];
    bool bad = quat_bad(q) || any_non_finite(vec4(t.xyz, 0.0)) || any_non_finite(vec4(s.xyz, 0.0));
    if (bad) {
        report_bad(1u, i);
        q = vec4(0.0, 0.0, 0.0, 1.0);
    }
    mat3 r = quat_to_mat3(quat_unit(q));
    return mat4(vec4(r[0] * s.x, 0.0), vec4(r[1] * s.y, 0.0), vec4(r[2] * s.z, 0.0), vec4(t.xyz, 1.0));
}

// The affine part of a model matrix written before: the bottom row is (0, 0, 0, 1) for the
// products of affine locals, and reading twelve components instead of sixteen matters on CPU
// devices, where each invocation's read is its own gather.
mat4 model_of(uint i) {
    return mat4(vec4(dst[i][0].xyz, 0.0), vec4(dst[i][1].xyz, 0.0), vec4(dst[i][2].xyz, 0.0),
                vec4(dst[i][3].xyz, 1.0));
}

// Model matrix of joint j of the pose whose items start at `first`.
void compose(uint first, uint j) {
    uint p = parents[j];
    mat4 local = local_of(first + j);
    dst[first + j] = p == NO_PARENT ? local : model_of(first + p) * local;
}

void main() {
    uint u = unit_index(pc.base);
    if (SCHEME == 0u) {
        uint poses = pc.count / pc.joints;
        if (u >= poses) {
            return;
        }
        uint first = u * pc.joints;
        for (uint s = 0u; s < pc.joints; s++) {
            compose(first, order[s]);
        }
    } else {
        if (u >= pc.count) {
            return;
        }
        uint width = pc.level_end - pc.level_begin;
        uint pose = u / width;
        compose(pose * pc.joints, order[pc.level_begin + u % width]);
    }
}
