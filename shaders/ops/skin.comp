#version 450
// Skinning: vertex v of instance c is item q = c * vertices + v of the call (q0 + i for item i of
// the chunk); it follows up to four joints of its instance: palette entry
// (c - c_first) * joints + index, where c_first is the first instance of the bound palette. Item i
// is written at out0 + i of the bound outputs (out0 a multiple of 4 on the wide variant).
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
//
// Wide variant: four consecutive items per invocation, packed xyz read and written as three
// vec4; LAYOUT bit 1 says every quad of items is four consecutive vertices (vertices % 4 == 0),
// so the vertex data is read as vec4 too. LAYOUT bit 0 reads the palette from the uniform
// buffer `joint_palette` (a gather from a uniform buffer is far cheaper on CPU devices than
// one from a storage buffer); otherwise from `joint_matrices`. Lane variant: one item per
// invocation, palette from `joint_matrices`.
//
// LAYOUT bit 2 (both variants): the vertex data are streamed with the chunks rather than bound
// whole (a mesh larger than one binding): the data of chunk item i are element i of the bound
// `bind_positions`, `bind_normals`, `joint_indices` and `weights`.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "skin.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    uint vertices;
    uint joints;
    uint q0;
    uint c_first;
    uint out0;
} pc;

layout(constant_id = 1) const uint METHOD = 0u;
layout(constant_id = 2) const uint JOINTS_U8 = 0u;
layout(constant_id = 3) const uint OUTPUTS = 1u;
layout(constant_id = 4) const uint LAYOUT = 0u;
layout(constant_id = 5) const uint UNIFORM_VEC4S = 1024u;

#pragma vkxform buffer 4 readonly vec4 weights
#pragma vkxform buffer 5 readonly mat4 joint_matrices

#ifdef VARIANT_WIDE
#pragma vkxform buffer 1 readonly vec4 bind_positions
#pragma vkxform buffer 2 readonly vec4 bind_normals
#pragma vkxform buffer 3 readonly uvec4 joint_indices
#pragma vkxform buffer 6 writeonly vec4 dst
#pragma vkxform buffer 7 writeonly vec4 dst_normals
layout(std140, set = 0, binding = 16) uniform JointPalette { vec4 joint_palette[UNIFORM_VEC4S]; };
const bool UNIFORM_PALETTE = (LAYOUT & 1u) != 0u;
#else
#pragma vkxform buffer 1 readonly float bind_positions
#pragma vkxform buffer 2 readonly float bind_normals
#pragma vkxform buffer 3 readonly uint joint_indices
#pragma vkxform buffer 6 writeonly float dst
#pragma vkxform buffer 7 writeonly float dst_normals
const bool UNIFORM_PALETTE = false;
#endif

const bool STREAMED = (LAYOUT & 4u) != 0u;
const bool WANT_P = (OUTPUTS & 1u) != 0u;
const bool WANT_N = (OUTPUTS & 2u) != 0u;

mat4 palette(uint e) {
#ifdef VARIANT_WIDE
    if (UNIFORM_PALETTE) {
        // Only the affine part is read, twelve components a joint instead of sixteen: the
        // compiler does not drop the unused bottom row by itself, and on CPU devices every
        // gathered component costs (1M vertices x 4 influences: 40 ms with it, 20 ms without).
        uint b = 4u * e;
        return mat4(vec4(joint_palette[b].xyz, 0.0), vec4(joint_palette[b + 1u].xyz, 0.0),
                    vec4(joint_palette[b + 2u].xyz, 0.0), vec4(joint_palette[b + 3u].xyz, 1.0));
    }
#endif
    return mat4(vec4(joint_matrices[e][0].xyz, 0.0), vec4(joint_matrices[e][1].xyz, 0.0),
                vec4(joint_matrices[e][2].xyz, 0.0), vec4(joint_matrices[e][3].xyz, 1.0));
}

uvec4 unpack_indices(uint a, uint b) {
    if (JOINTS_U8 != 0u) {
        return uvec4(a & 0xFFu, (a >> 8u) & 0xFFu, (a >> 16u) & 0xFFu, a >> 24u);
    }
    return uvec4(a & 0xFFFFu, a >> 16u, b & 0xFFFFu, b >> 16u);
}

// Checks item i (vertex v at instance c) and returns its normalised weights and clamped indices.
void influences(uint i, uint c, inout uvec4 idx, inout vec4 w) {
    bool bad_index = any(greaterThanEqual(idx, uvec4(pc.joints)));
    bool bad_weight = any_non_finite(w) || any(lessThan(w, vec4(0.0)));
    if (c == 0u && bad_index && i < pc.count) {
        report_bad(0u, i);
    }
    if (c == 0u && bad_weight && i < pc.count) {
        report_bad(1u, i);
    }
    idx = min(idx, uvec4(pc.joints - 1u));
    float sum = w.x + w.y + w.z + w.w;
    w = bad_weight || !(sum > 0.0) ? vec4(0.0) : w / sum;
}

// Skins one vertex (position p, normal n) of instance c.
void skin_one(uint c, uvec4 idx, vec4 w, vec3 p, vec3 n, out vec3 po, out vec3 no) {
    uint base = (c - pc.c_first) * pc.joints;
    mat4 m0 = palette(base + idx.x);
    mat4 m1 = palette(base + idx.y);
    mat4 m2 = palette(base + idx.z);
    mat4 m3 = palette(base + idx.w);
    po = vec3(0.0);
    no = vec3(0.0);
    if (METHOD == 0u) {
        mat4 b = blend_matrices(m0, m1, m2, m3, w);
        if (WANT_P) {
            po = affine_apply(b, p);
        }
        if (WANT_N) {
            no = blend_normal(b, n);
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
    if (WANT_P) {
        po = dual_quat_apply(real, dual, p * scale);
    }
    if (WANT_N) {
        no = normalize(quat_sandwich(real, n));
    }
}

#ifdef VARIANT_WIDE
// Component k of a packed xyz array read as vec4.
float packed_at(bool normals, uint f) {
    return normals ? bind_normals[f >> 2u][f & 3u] : bind_positions[f >> 2u][f & 3u];
}

vec3 packed3(bool normals, uint v) {
    uint f = 3u * v;
    return vec3(packed_at(normals, f), packed_at(normals, f + 1u), packed_at(normals, f + 2u));
}

uvec4 indices_at(uint v) {
    if (JOINTS_U8 != 0u) {
        return unpack_indices(joint_indices[v >> 2u][v & 3u], 0u);
    }
    uint f = 2u * v;
    return unpack_indices(joint_indices[f >> 2u][f & 3u], joint_indices[f >> 2u][(f & 3u) + 1u]);
}

void main() {
    uint last = (pc.count + 3u) / 4u - 1u;
    uint u = min(unit_index(pc.base), last);
    uint i = 4u * u;
    uint q = pc.q0 + i;
    uint c0 = q / pc.vertices;
    uint v0 = q - c0 * pc.vertices;
    vec3 p[4], n[4];
    uvec4 idx[4];
    vec4 w[4];
    uint c[4];
    // Streamed: the data of item i sit at element i, so every whole quad of items is four
    // consecutive elements from a multiple of 4 (its items may belong to two instances).
    bool quad = STREAMED ? i + 3u < pc.count : (LAYOUT & 2u) != 0u;
    if (quad) {
        // Four consecutive elements from element 4 t: vertices v0.. of one instance, or
        // (streamed) items i..
        uint t = STREAMED ? u : v0 >> 2u;
        if (WANT_P) {
            unpack4(bind_positions[3u * t], bind_positions[3u * t + 1u], bind_positions[3u * t + 2u],
                    p[0], p[1], p[2], p[3]);
        }
        if (WANT_N) {
            unpack4(bind_normals[3u * t], bind_normals[3u * t + 1u], bind_normals[3u * t + 2u],
                    n[0], n[1], n[2], n[3]);
        }
        if (JOINTS_U8 != 0u) {
            uvec4 a = joint_indices[t];
            idx[0] = unpack_indices(a.x, 0u);
            idx[1] = unpack_indices(a.y, 0u);
            idx[2] = unpack_indices(a.z, 0u);
            idx[3] = unpack_indices(a.w, 0u);
        } else {
            uvec4 a = joint_indices[2u * t];
            uvec4 b = joint_indices[2u * t + 1u];
            idx[0] = unpack_indices(a.x, a.y);
            idx[1] = unpack_indices(a.z, a.w);
            idx[2] = unpack_indices(b.x, b.y);
            idx[3] = unpack_indices(b.z, b.w);
        }
        for (uint k = 0u; k < 4u; k++) {
            w[k] = weights[4u * t + k];
            c[k] = STREAMED ? (q + k) / pc.vertices : c0;
        }
    } else {
        // The quad may cross into the next instances; items past the chunk repeat its last
        // item.
        for (uint k = 0u; k < 4u; k++) {
            uint kk = min(k, pc.count - 1u - i);
            c[k] = (q + kk) / pc.vertices;
            uint e = STREAMED ? i + kk : q + kk - c[k] * pc.vertices;
            p[k] = WANT_P ? packed3(false, e) : vec3(0.0);
            n[k] = WANT_N ? packed3(true, e) : vec3(0.0);
            idx[k] = indices_at(e);
            w[k] = weights[e];
        }
    }
    vec3 po[4], no[4];
    for (uint k = 0u; k < 4u; k++) {
        influences(i + k, c[k], idx[k], w[k]);
        skin_one(c[k], idx[k], w[k], p[k], n[k], po[k], no[k]);
    }
    vec4 a, b, d;
    uint o = 3u * (pc.out0 / 4u + u);
    if (WANT_P) {
        pack4(po[0], po[1], po[2], po[3], a, b, d);
        dst[o] = a;
        dst[o + 1u] = b;
        dst[o + 2u] = d;
    }
    if (WANT_N) {
        pack4(no[0], no[1], no[2], no[3], a, b, d);
        dst_normals[o] = a;
        dst_normals[o + 1u] = b;
        dst_normals[o + 2u] = d;
    }
}
#else
void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    uint q = pc.q0 + i;
    uint c = q / pc.vertices;
    uint v = STREAMED ? i : q - c * pc.vertices;
    uint f = 3u * v;
    vec3 p = WANT_P ? vec3(bind_positions[f], bind_positions[f + 1u], bind_positions[f + 2u]) : vec3(0.0);
    vec3 n = WANT_N ? vec3(bind_normals[f], bind_normals[f + 1u], bind_normals[f + 2u]) : vec3(0.0);
    uvec4 idx = JOINTS_U8 != 0u ? unpack_indices(joint_indices[v], 0u)
                                : unpack_indices(joint_indices[2u * v], joint_indices[2u * v + 1u]);
    vec4 w = weights[v];
    influences(i, c, idx, w);
    vec3 po, no;
    skin_one(c, idx, w, p, n, po, no);
    uint o = 3u * (pc.out0 + i);
    if (WANT_P) {
        dst[o] = po.x;
        dst[o + 1u] = po.y;
        dst[o + 2u] = po.z;
    }
    if (WANT_N) {
        dst_normals[o] = no.x;
        dst_normals[o + 1u] = no.y;
        dst_normals[o + 2u] = no.z;
    }
}
#endif
