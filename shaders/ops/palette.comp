#version 450
// Skinning matrices of many instances: item c * joints + k is
// model[c * nodes + joint_nodes[k]] * inverse_bind[k], skin joint k of instance c.
//
// RIGID 1 (dual-quaternion skinning) checks that each is a rotation, a uniform positive scale
// and a translation within RIGID_TOLERANCE (the same test as vkxform's host check), reporting
// the first item that is not (check 0).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    uint joints;
    uint nodes;
} pc;

layout(constant_id = 1) const uint RIGID = 0u;

#pragma vkxform buffer 1 readonly uint joint_nodes
#pragma vkxform buffer 2 readonly mat4 inverse_bind
#pragma vkxform buffer 3 readonly mat4 model
#pragma vkxform buffer 4 writeonly mat4 dst

const float RIGID_TOLERANCE = 1e-4;

bool rigid(mat4 m) {
    vec3 x = m[0].xyz, y = m[1].xyz, z = m[2].xyz;
    float lx = length(x), ly = length(y), lz = length(z);
    float s = (lx + ly + lz) / 3.0;
    float tol = RIGID_TOLERANCE * s;
    bool orthogonal = abs(dot(x, y)) <= tol * s && abs(dot(y, z)) <= tol * s && abs(dot(z, x)) <= tol * s;
    bool uniform_scale = abs(lx - s) <= tol && abs(ly - s) <= tol && abs(lz - s) <= tol;
    bool finite = !(any_non_finite(m[0]) || any_non_finite(m[1]) || any_non_finite(m[2]) || any_non_finite(m[3]));
    return s > 0.0 && finite && orthogonal && uniform_scale && dot(x, cross(y, z)) > 0.0;
}

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    uint c = i / pc.joints;
    uint k = i - c * pc.joints;
    // The affine parts only (twelve components each: every read is a gather on CPU devices).
    uint a = c * pc.nodes + joint_nodes[k];
    mat4 world = mat4(vec4(model[a][0].xyz, 0.0), vec4(model[a][1].xyz, 0.0),
                      vec4(model[a][2].xyz, 0.0), vec4(model[a][3].xyz, 1.0));
    mat4 ibm = inverse_bind[k];
    mat4 m = world * mat4(vec4(ibm[0].xyz, 0.0), vec4(ibm[1].xyz, 0.0), vec4(ibm[2].xyz, 0.0),
                          vec4(ibm[3].xyz, 1.0));
    if (RIGID != 0u && !rigid(m)) {
        report_bad(0u, i);
    }
    dst[i] = m;
}
