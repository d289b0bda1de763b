// Quaternion math shared by the quaternion kernels. Quaternions are vec4(x, y, z, w): vector part
// in xyz, scalar part in w, as in the lecture and glam.

// Hamilton (Grassman) product a b: (r1 r2 - v1.v2, r1 v2 + r2 v1 + v1 x v2). Rotation b first.
vec4 quat_mul(vec4 a, vec4 b) {
    return vec4(a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz), a.w * b.w - dot(a.xyz, b.xyz));
}

// q v conj(q) for v as the pure quaternion (0, v): the sandwich product expanded as glam does.
// Equals |q|^2 times the rotation of v, so it is the rotation itself for unit q.
vec3 quat_sandwich(vec4 q, vec3 v) {
    float b2 = dot(q.xyz, q.xyz);
    return v * (q.w * q.w - b2) + q.xyz * (dot(v, q.xyz) * 2.0) + cross(q.xyz, v) * (q.w * 2.0);
}

// True when q cannot be a rotation: zero length or a NaN/infinity in a component.
bool quat_bad(vec4 q) {
    return dot(q, q) == 0.0 || any_non_finite(q);
}

// q v q^-1 for any non-zero q: q^-1 = conj(q) / |q|^2.
vec3 quat_rotate(vec4 q, vec3 v) {
    return quat_sandwich(q, v) / dot(q, q);
}
