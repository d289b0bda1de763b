#version 450
// Skinning: vertex v of instance c is item q = c * vertices + v of the call (q0 + i for item i of
// the chunk); it follows up to four joints of its instance, joint_matrices[c * joints + index].
//
// METHOD 0 blends the joint matrices linearly; METHOD 1 blends them as dual quaternions (the
// host checked that each is a rotation, a uniform scale and a translation): the vertex is scaled
// by the weighted mean scale, then moved by the normalised blend, each joint's rotation taken in
// the hemisphere of the first joint's (per vertex). Weights are divided by their sum; all-zero
// weights keep the bind pose. OUTPUTS bit 0 writes positions (`dst`), bit 1 normals
// (`dst_normals`, renormalised; linear blending uses the blended matrix's inverse transpose).
//
// The vertex's own data is checked at instance 0 (item q = v): a joint index past `joints`
// (check 0) or a negative or non-finite weight (check 1).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "skin.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    uint vertices;
    uint joints;
    uint q0;
} pc;

layout(constant_id = 1) const uint METHOD = 0u;
layout(constant_id = 2) const uint JOINTS_U8 = 0u;
layout(constant_id = 3) const uint OUTPUTS = 1u;

layout(std430, set = 0, binding = 1) readonly buffer BindPositions { float bind_positions[]; };
layout(std430, set = 0, binding = 2) readonly buffer BindNormals { float bind_normals[]; };
layout(std430, set = 0, binding = 3) readonly buffer JointIndices { uint joint_indices[]; };
layout(std430, set = 0, binding = 4) readonly buffer Weights { vec4 weights[]; };
layout(std430, set = 0, binding = 5) readonly buffer JointMatrices { mat4 joint_matrices[]; };
layout(std430, set = 0, binding = 6) writeonly buffer Dst { float dst[]; };
layout(std430, set = 0, binding = 7) writeonly buffer DstNormals { float dst_normals[]; };

uvec4 indices_of(uint v) {
    if (JOINTS_U8 != 0u) {
        uint a = joint_indices[v];
        return uvec4(a & 0xFFu, (a >> 8u) & 0xFFu, (a >> 16u) & 0xFFu, a >> 24u);
    }
    uint a = joint_indices[2u * v];
    uint b = joint_indices[2u * v + 1u];
    return uvec4(a & 0xFFFFu, a >> 16u, b & 0xFFFFu, b >> 16u);
}

vec3 load3(uint v, bool normals) {
    uint f = 3u * v;
    return normals ? vec3(bind_normals[f], bind_normals[f + 1u], bind_normals[f + 2u])
                   : vec3(bind_positions[f], bind_positions[f + 1u], bind_positions[f + 2u]);
}

void store3(uint i, vec3 p, bool normals) {
    uint f = 3u * i;
    if (normals) {
        dst_normals[f] = p.x;
        dst_normals[f + 1u] = p.y;
        dst_normals[f + 2u] = p.z;
    } else {
        dst[f] = p.x;
        dst[f + 1u] = p.y;
        dst[f + 2u] = p.z;
    }
}

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    uint q = pc.q0 + i;
    uint c = q / pc.vertices;
    uint v = q - c * pc.vertices;
    uvec4 idx = indices_of(v);
    vec4 w = weights[v];
    bool bad_index = any(greaterThanEqual(idx, uvec4(pc.joints)));
    bool bad_weight = any_non_finite(w) || any(lessThan(w, vec4(0.0)));
    if (c == 0u && bad_index) {
        report_bad(0u, i);
    }
    if (c == 0u && bad_weight) {
        report_bad(1u, i);
    }
    idx = min(idx, uvec4(pc.joints - 1u));
    float sum = w.x + w.y + w.z + w.w;
    w = bad_weight || !(sum > 0.0) ? vec4(0.0) : w / sum;
    uint base = c * pc.joints;
    mat4 m0 = joint_matrices[base + idx.x];
    mat4 m1 = joint_matrices[base + idx.y];
    mat4 m2 = joint_matrices[base + idx.z];
    mat4 m3 = joint_matrices[base + idx.w];
    bool want_p = (OUTPUTS & 1u) != 0u;
    bool want_n = (OUTPUTS & 2u) != 0u;
    if (METHOD == 0u) {
        mat4 b = blend_matrices(m0, m1, m2, m3, w);
        if (want_p) {
            store3(i, affine_apply(b, load3(v, false)), false);
        }
        if (want_n) {
            store3(i, blend_normal(b, load3(v, true)), true);
        }
        return;
    }
    vec4 r0, r1, r2, r3, d0, d1, d2, d3;
    float s0, s1, s2, s3;
    matrix_to_dual_quat(m0, r0, d0, s0);
    matrix_to_dual_quat(m1, r1, d1, s1);
    matrix_to_dual_quat(m2, r2, d2, s2);
    matrix_to_dual_quat(m3, r3, d3, s3);
    vec4 k = w * vec4(1.0, dot(r0, r1) < 0.0 ? -1.0 : 1.0, dot(r0, r2) < 0.0 ? -1.0 : 1.0,
                      dot(r0, r3) < 0.0 ? -1.0 : 1.0);
    vec4 real = r0 * k.x + r1 * k.y + r2 * k.z + r3 * k.w;
    vec4 dual = d0 * k.x + d1 * k.y + d2 * k.z + d3 * k.w;
    float scale = dot(w, vec4(s0, s1, s2, s3));
    if (w == vec4(0.0)) {
        real = vec4(0.0, 0.0, 0.0, 1.0);
        dual = vec4(0.0);
        scale = 1.0;
    }
    float len = length(real);
    real /= len;
    dual /= len;
    if (want_p) {
        store3(i, dual_quat_apply(real, dual, load3(v, false) * scale), false);
    }
    if (want_n) {
        store3(i, normalize(quat_sandwich(real, load3(v, true))), true);
    }
}
