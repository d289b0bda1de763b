//! The operation table: one declarative entry per library operation, in the registry's order.
//!
//! Each entry names the operation, its kind and family, its arguments in the library's
//! signature order (streams `S_*`, parameters `P_*`), its output, the operation that takes
//! float64 data instead (the f64 path), its accuracy, and the three library forms it calls
//! (`op`, `op_into`, `op_buf`; `c.s(i)` / `c.b(i)` is host / device stream `i`, `c.mat4(i)` and
//! the like parameter `i`). Everything else (conversion, shapes, `out=`, precision, the GIL,
//! the methods and stubs) is generic: see [`crate::dispatch`] and `vkxform/_methods.py`.
//!
//! This file is meant to be written from `vkxform::OPERATIONS` by a generator: every entry has
//! the same form.

use crate::dispatch::{Arg, Call, Op, OpKind, Spec};
use crate::kinds::Kind as K;
use crate::params::ParamType as P;
use crate::shapes::{clip_joints, clip_model, clip_vertices, poses, skin, skin_uploaded, tracks, uploaded};
use vkxform::glam::{DVec3, Mat3, Mat4, Quat, Vec3, Vec3A};

pub(crate) const S_F32: Arg = Arg::S(K::F32);
const S_U32: Arg = Arg::S(K::U32);
const S_VEC3: Arg = Arg::S(K::Vec3);
const S_VEC3A: Arg = Arg::S(K::Vec3A);
const S_VEC4: Arg = Arg::S(K::Vec4);
const S_QUAT: Arg = Arg::S(K::Quat);
const S_MAT4: Arg = Arg::S(K::Mat4);
const S_DVEC3: Arg = Arg::S(K::DVec3);
const S_DQUAT: Arg = Arg::S(K::DQuat);
const S_DMAT4: Arg = Arg::S(K::DMat4);
const S_JOINTS: Arg = Arg::Joints;
const S_TRS: Arg = Arg::Trs;
pub(crate) const P_MAT4: Arg = Arg::P(P::Mat4);
const P_DMAT4: Arg = Arg::P(P::DMat4);
pub(crate) const P_QUAT: Arg = Arg::P(P::Quat);
const P_DQUAT: Arg = Arg::P(P::DQuat);
const P_AXES: Arg = Arg::P(P::AxisChange);
const P_SKELETON: Arg = Arg::P(P::Skeleton);
const P_SKIN: Arg = Arg::P(P::SkinOptions);
const P_SAMPLE: Arg = Arg::P(P::SampleOptions);
pub(crate) const P_CLIP_OPTS: Arg = Arg::P(P::ClipOptions);
const P_ROT_TRACKS: Arg = Arg::P(P::RotationTracks);
const P_TRACKS: Arg = Arg::P(P::TransformTracks);
const P_GPU_TRACKS: Arg = Arg::P(P::GpuTracks);
pub(crate) const P_GPU_SKIN: Arg = Arg::P(P::GpuSkin);
pub(crate) const P_GPU_CLIP: Arg = Arg::P(P::GpuClip);
const P_GPU_MAT4: Arg = Arg::P(P::GpuMat4);

// Accuracy against float64 (eps = 2^-23, the float32 unit roundoff).
const AFFINE: &str =
    "float32 arithmetic: each component within 4 eps (|M[:3, :3]| @ |p| + |M[:3, 3]|) of the float64 result";
const NORMALS: &str =
    "float32 arithmetic: the inverse transpose in float64, applied in float32 (4 eps of the terms)";
const ROTATE: &str = "float32 arithmetic: within 16 eps |v| of the float64 rotation";
const QUATS: &str = "float32 arithmetic: within 8 eps per component of the float64 result";
const SLERP: &str = "float32 arithmetic: within 1e-6 per component of the float64 interpolation, unit length";
const COORDS: &str = "float32 arithmetic: angles within 2e-7 rad, lengths within 2 eps relative";
const VECTORS: &str = "float32 arithmetic: within 4 eps of the float64 result (relative to the lengths)";
const EXACT: &str = "exact: a signed permutation only moves and negates components";
const F64: &str = "float64 in and out through a local origin per block of 65,536 points: the error is relative to the offsets from it (below 0.05 mm at UTM coordinates), and the translation is exact to float64";
const POSES: &str =
    "float32 arithmetic: within a few eps of the float64 composition per level of the hierarchy";
pub(crate) const SKIN: &str = "float32 arithmetic: within a few eps of the float64 blend (relative to the bind positions and joint translations)";

/// Writes one table entry (see the module doc).
macro_rules! op {
    ($id:ident: $o:ty = $name:literal, $kind:ident, $family:literal, [$($arg:literal: $a:expr),*] -> $out:ident,
     f64 $f64:expr, $acc:expr, $summary:literal, $formula:literal,
     $host:expr, $into:expr, $buf:expr $(, shape $shape:expr)?) => {
        #[doc = concat!("`", $name, "`: ", $summary)]
        pub static $id: Op<$o> = Op {
            spec: Spec {
                name: $name,
                kind: OpKind::$kind,
                family: $family,
                summary: $summary,
                formula: $formula,
                args: &[$(($arg, $a)),*],
                output: K::$out,
                f64: $f64,
                accuracy: $acc,
                outputs: &[],
            },
            host: $host,
            into: $into,
            buf: $buf,
            shape: op!(@shape $($shape)?),
        };
    };
    (@shape) => { None };
    (@shape $s:expr) => { Some($s) };
}

op!(TRANSFORM_POINTS: Vec3 = "transform_points", Uniform, "affine", ["m": P_MAT4, "points": S_VEC3] -> Vec3,
    f64 Some("transform_points_f64"), AFFINE, "Points moved by one matrix.",
    "p' = M p with w = 1: points @ M[:3, :3].T + M[:3, 3]",
    |g, c| g.transform_points(c.mat4(0), c.s(1)), |g, c, o| g.transform_points_into(c.mat4(0), c.s(1), o),
    Some(|g, c, d| g.transform_points_buf(c.mat4(0), c.b(1), d)));
op!(TRANSFORM_VECTORS: Vec3 = "transform_vectors", Uniform, "affine", ["m": P_MAT4, "v": S_VEC3] -> Vec3,
    f64 None, AFFINE, "Direction vectors moved by one matrix (no translation).",
    "v' = M v with w = 0: v @ M[:3, :3].T",
    |g, c| g.transform_vectors(c.mat4(0), c.s(1)), |g, c, o| g.transform_vectors_into(c.mat4(0), c.s(1), o),
    Some(|g, c, d| g.transform_vectors_buf(c.mat4(0), c.b(1), d)));
op!(TRANSFORM_NORMALS: Vec3 = "transform_normals", Uniform, "affine", ["m": P_MAT4, "n": S_VEC3] -> Vec3,
    f64 None, NORMALS, "Surface normals moved by the inverse transpose of M's upper 3x3 (not renormalised; a singular M is an error).",
    "n' = inv(M[:3, :3]).T n: n @ inv(M[:3, :3])",
    |g, c| g.transform_normals(c.mat4(0), c.s(1)), |g, c, o| g.transform_normals_into(c.mat4(0), c.s(1), o),
    Some(|g, c, d| g.transform_normals_buf(c.mat4(0), c.b(1), d)));
op!(TRANSFORM_POINTS_EACH: Vec3 = "transform_points_each", PerItem, "affine", ["ms": S_MAT4, "points": S_VEC3] -> Vec3,
    f64 Some("transform_points_f64_each"), AFFINE, "Each point moved by its own matrix (each used as M @ p).",
    "p'_i = M_i p_i: einsum('...ij,...j->...i', ms[..., :3, :3], points) + ms[..., :3, 3]",
    |g, c| g.transform_points_each(c.s(0), c.s(1)), |g, c, o| g.transform_points_each_into(c.s(0), c.s(1), o),
    Some(|g, c, d| g.transform_points_each_buf(c.b(0), c.b(1), d)));
op!(ROTATE_VECTORS: Vec3 = "rotate_vectors", Uniform, "quat", ["q": P_QUAT, "v": S_VEC3] -> Vec3,
    f64 Some("rotate_vectors_f64"), ROTATE, "Vectors rotated by one quaternion (x, y, z, w) of any non-zero length, or a single Rotation.",
    "v' = q v q^-1: Rotation.from_quat(q).apply(v)",
    |g, c| g.rotate_vectors(c.quat(0), c.s(1)), |g, c, o| g.rotate_vectors_into(c.quat(0), c.s(1), o),
    Some(|g, c, d| g.rotate_vectors_buf(c.quat(0), c.b(1), d)));
op!(ROTATE_VECTORS_EACH: Vec3 = "rotate_vectors_each", PerItem, "quat", ["qs": S_QUAT, "v": S_VEC3] -> Vec3,
    f64 Some("rotate_vectors_f64_each"), ROTATE, "Each vector rotated by its own quaternion (or a Rotation stack).",
    "v'_i = q_i v_i q_i^-1: Rotation.from_quat(qs).apply(v)",
    |g, c| g.rotate_vectors_each(c.s(0), c.s(1)), |g, c, o| g.rotate_vectors_each_into(c.s(0), c.s(1), o),
    Some(|g, c, d| g.rotate_vectors_each_buf(c.b(0), c.b(1), d)));
op!(TRANSFORM_POINTS_RIGID_EACH: Vec3 = "transform_points_rigid_each", PerItem, "quat",
    ["rot": S_QUAT, "trans": S_VEC3, "p": S_VEC3] -> Vec3,
    f64 Some("transform_points_rigid_f64_each"), ROTATE, "A rigid transform per point: rotation, then translation.",
    "p'_i = q_i p_i q_i^-1 + t_i: Rotation.from_quat(rot).apply(p) + trans",
    |g, c| g.transform_points_rigid_each(c.s(0), c.s(1), c.s(2)),
    |g, c, o| g.transform_points_rigid_each_into(c.s(0), c.s(1), c.s(2), o),
    Some(|g, c, d| g.transform_points_rigid_each_buf(c.b(0), c.b(1), c.b(2), d)));
op!(QUAT_MUL_EACH: Quat = "quat_mul_each", ElementWise, "quat", ["a": S_QUAT, "b": S_QUAT] -> Quat,
    f64 None, QUATS, "Hamilton products: rotation b_i first, then a_i.",
    "a_i b_i: (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()",
    |g, c| g.quat_mul_each(c.s(0), c.s(1)), |g, c, o| g.quat_mul_each_into(c.s(0), c.s(1), o),
    Some(|g, c, d| g.quat_mul_each_buf(c.b(0), c.b(1), d)));
op!(QUAT_NORMALIZE_EACH: Quat = "quat_normalize_each", ElementWise, "quat", ["q": S_QUAT] -> Quat,
    f64 None, QUATS, "Unit quaternions (a zero or non-finite one is an error naming its index).",
    "q_i / |q_i|", |g, c| g.quat_normalize_each(c.s(0)), |g, c, o| g.quat_normalize_each_into(c.s(0), o),
    Some(|g, c, d| g.quat_normalize_each_buf(c.b(0), d)));
op!(QUAT_INVERSE_EACH: Quat = "quat_inverse_each", ElementWise, "quat", ["q": S_QUAT] -> Quat,
    f64 None, QUATS, "Inverses, valid for non-unit quaternions too.",
    "conj(q_i) / |q_i|^2: Rotation.from_quat(q).inv()",
    |g, c| g.quat_inverse_each(c.s(0)), |g, c, o| g.quat_inverse_each_into(c.s(0), o),
    Some(|g, c, d| g.quat_inverse_each_buf(c.b(0), d)));
op!(QUATS_FROM_AXIS_ANGLE: Quat = "quats_from_axis_angle", ElementWise, "quat", ["axes": S_VEC3, "angles": S_F32] -> Quat,
    f64 None, QUATS, "Quaternions from axes (normalised first) and angles in radians; a number applies to every axis.",
    "Rotation.from_rotvec(axes / |axes| * angles)",
    |g, c| g.quats_from_axis_angle(c.s(0), c.s(1)), |g, c, o| g.quats_from_axis_angle_into(c.s(0), c.s(1), o),
    Some(|g, c, d| g.quats_from_axis_angle_buf(c.b(0), c.b(1), d)));
op!(QUATS_TO_MAT4: Mat4 = "quats_to_mat4", ElementWise, "quat", ["q": S_QUAT] -> Mat4,
    f64 None, QUATS, "Homogeneous rotation matrices of the normalised quaternions (column-major per matrix).",
    "M_i[:3, :3] = Rotation.from_quat(q).as_matrix(), M_i[3, 3] = 1",
    |g, c| g.quats_to_mat4(c.s(0)), |g, c, o| g.quats_to_mat4_into(c.s(0), o),
    Some(|g, c, d| g.quats_to_mat4_buf(c.b(0), d)));
op!(QUATS_TO_MAT3: Mat3 = "quats_to_mat3", ElementWise, "quat", ["q": S_QUAT] -> Mat3,
    f64 None, QUATS, "Rotation matrices of the normalised quaternions (column-major per matrix).",
    "Rotation.from_quat(q).as_matrix()",
    |g, c| g.quats_to_mat3(c.s(0)), |g, c, o| g.quats_to_mat3_into(c.s(0), o),
    Some(|g, c, d| g.quats_to_mat3_buf(c.b(0), d)));
op!(TRANSFORM_POINTS_A: Vec3A = "transform_points_a", Uniform, "layouts", ["m": P_MAT4, "points": S_VEC3A] -> Vec3A,
    f64 None, AFFINE, "transform_points on points padded to 16 bytes (read in place from a (N, 4) array's [:, :3]).",
    "points @ M[:3, :3].T + M[:3, 3]",
    |g, c| g.transform_points_a(c.mat4(0), c.s(1)), |g, c, o| g.transform_points_a_into(c.mat4(0), c.s(1), o),
    Some(|g, c, d| g.transform_points_a_buf(c.mat4(0), c.b(1), d)));
op!(TRANSFORM_VECTORS_A: Vec3A = "transform_vectors_a", Uniform, "layouts", ["m": P_MAT4, "v": S_VEC3A] -> Vec3A,
    f64 None, AFFINE, "transform_vectors on vectors padded to 16 bytes.", "v @ M[:3, :3].T",
    |g, c| g.transform_vectors_a(c.mat4(0), c.s(1)), |g, c, o| g.transform_vectors_a_into(c.mat4(0), c.s(1), o),
    Some(|g, c, d| g.transform_vectors_a_buf(c.mat4(0), c.b(1), d)));
op!(TRANSFORM_NORMALS_A: Vec3A = "transform_normals_a", Uniform, "layouts", ["m": P_MAT4, "n": S_VEC3A] -> Vec3A,
    f64 None, NORMALS, "transform_normals on normals padded to 16 bytes.", "n @ inv(M[:3, :3])",
    |g, c| g.transform_normals_a(c.mat4(0), c.s(1)), |g, c, o| g.transform_normals_a_into(c.mat4(0), c.s(1), o),
    Some(|g, c, d| g.transform_normals_a_buf(c.mat4(0), c.b(1), d)));
op!(ROTATE_VECTORS_A: Vec3A = "rotate_vectors_a", Uniform, "layouts", ["q": P_QUAT, "v": S_VEC3A] -> Vec3A,
    f64 None, ROTATE, "rotate_vectors on vectors padded to 16 bytes.", "Rotation.from_quat(q).apply(v)",
    |g, c| g.rotate_vectors_a(c.quat(0), c.s(1)), |g, c, o| g.rotate_vectors_a_into(c.quat(0), c.s(1), o),
    Some(|g, c, d| g.rotate_vectors_a_buf(c.quat(0), c.b(1), d)));
op!(SLERP_EACH: Quat = "slerp_each", ElementWise, "interpolate", ["a": S_QUAT, "b": S_QUAT, "t": S_F32] -> Quat,
    f64 None, SLERP, "SLERP of each pair along the shorter arc, any t (extrapolates outside [0, 1]); t may be one number.",
    "a_i (a_i^-1 b_i)^t_i: A * (A.inv() * B) ** t",
    |g, c| g.slerp_each(c.s(0), c.s(1), c.s(2)), |g, c, o| g.slerp_each_into(c.s(0), c.s(1), c.s(2), o),
    Some(|g, c, d| g.slerp_each_buf(c.b(0), c.b(1), c.b(2), d)));
op!(NLERP_EACH: Quat = "nlerp_each", ElementWise, "interpolate", ["a": S_QUAT, "b": S_QUAT, "t": S_F32] -> Quat,
    f64 None, SLERP, "Normalised LERP of each pair along the shorter arc (cheaper than SLERP, not constant speed).",
    "normalize(a_i + t_i (±b_i - a_i))",
    |g, c| g.nlerp_each(c.s(0), c.s(1), c.s(2)), |g, c, o| g.nlerp_each_into(c.s(0), c.s(1), c.s(2), o),
    Some(|g, c, d| g.nlerp_each_buf(c.b(0), c.b(1), c.b(2), d)));
op!(SAMPLE_TRACKS: Quat = "sample_tracks", Generate, "sample", ["tracks": P_ROT_TRACKS, "times": S_F32, "opts": P_SAMPLE] -> Quat,
    f64 None, SLERP, "Every rotation track at every time: shape times.shape + (len(tracks), 4).",
    "out[j, i] = track i at times[j] (clamped to its keys, or looped)",
    |g, c| g.sample_tracks(c.rotation_tracks(0), c.s(1), c.sample(2)),
    |g, c, o| g.sample_tracks_into(c.rotation_tracks(0), c.s(1), c.sample(2), o),
    Some(|g, c, d| g.sample_tracks_buf(c.rotation_tracks(0), c.s(1), c.sample(2), d)), shape tracks);
op!(SAMPLE_POSES: Mat4 = "sample_poses", Generate, "sample", ["tracks": P_TRACKS, "times": S_F32, "opts": P_SAMPLE] -> Mat4,
    f64 None, SLERP, "Whole poses T R S of transform tracks at every time: times.shape + (len(tracks), 4, 4).",
    "out[j, i] = T_i(t_j) R_i(t_j) S_i(t_j), used as M @ p",
    |g, c| g.sample_poses(c.transform_tracks(0), c.s(1), c.sample(2)),
    |g, c, o| g.sample_poses_into(c.transform_tracks(0), c.s(1), c.sample(2), o),
    Some(|g, c, d| g.sample_poses_buf(c.transform_tracks(0), c.s(1), c.sample(2), d)), shape poses);
op!(SAMPLE_UPLOADED_TRACKS: Quat = "sample_uploaded_tracks", Generate, "sample",
    ["tracks": P_GPU_TRACKS, "times": S_F32, "opts": P_SAMPLE] -> Quat,
    f64 None, SLERP, "sample_tracks of tracks uploaded once with Gpu.upload_tracks.",
    "out[j, i] = track i at times[j]",
    |g, c| g.sample_uploaded_tracks(c.gpu_tracks(0), c.s(1), c.sample(2)),
    |g, c, o| g.sample_uploaded_tracks_into(c.gpu_tracks(0), c.s(1), c.sample(2), o),
    Some(|g, c, d| g.sample_uploaded_tracks_buf(c.gpu_tracks(0), c.s(1), c.sample(2), d)), shape uploaded);
op!(SAMPLE_UPLOADED_POSES: Mat4 = "sample_uploaded_poses", Generate, "sample",
    ["tracks": P_GPU_TRACKS, "times": S_F32, "opts": P_SAMPLE] -> Mat4,
    f64 None, SLERP, "sample_poses of transform tracks uploaded once with Gpu.upload_tracks.",
    "out[j, i] = T_i(t_j) R_i(t_j) S_i(t_j)",
    |g, c| g.sample_uploaded_poses(c.gpu_tracks(0), c.s(1), c.sample(2)),
    |g, c, o| g.sample_uploaded_poses_into(c.gpu_tracks(0), c.s(1), c.sample(2), o),
    Some(|g, c, d| g.sample_uploaded_poses_buf(c.gpu_tracks(0), c.s(1), c.sample(2), d)), shape uploaded);
op!(SAMPLE_TRACKS_AT: Quat = "sample_tracks_at", ElementWise, "sample",
    ["tracks": P_ROT_TRACKS, "track": S_U32, "time": S_F32, "opts": P_SAMPLE] -> Quat,
    f64 None, SLERP, "One (track, time) pair per output; time may be one number.",
    "out[k] = track track[k] at time[k]",
    |g, c| g.sample_tracks_at(c.rotation_tracks(0), c.s(1), c.s(2), c.sample(3)),
    |g, c, o| g.sample_tracks_at_into(c.rotation_tracks(0), c.s(1), c.s(2), c.sample(3), o),
    Some(|g, c, d| g.sample_tracks_at_buf(c.rotation_tracks(0), c.b(1), c.b(2), c.sample(3), d)));
op!(CARTESIAN_TO_CYLINDRICAL: Vec3 = "cartesian_to_cylindrical", ElementWise, "coords", ["p": S_VEC3] -> Vec3,
    f64 None, COORDS, "Cylindrical coordinates (rho, phi, z), phi in (-pi, pi] (ISO 80000-2).",
    "(hypot(x, y), arctan2(y, x), z)",
    |g, c| g.cartesian_to_cylindrical(c.s(0)), |g, c, o| g.cartesian_to_cylindrical_into(c.s(0), o),
    Some(|g, c, d| g.cartesian_to_cylindrical_buf(c.b(0), d)));
op!(CYLINDRICAL_TO_CARTESIAN: Vec3 = "cylindrical_to_cartesian", ElementWise, "coords", ["c": S_VEC3] -> Vec3,
    f64 None, COORDS, "Cartesian coordinates of (rho, phi, z).", "(rho cos phi, rho sin phi, z)",
    |g, c| g.cylindrical_to_cartesian(c.s(0)), |g, c, o| g.cylindrical_to_cartesian_into(c.s(0), o),
    Some(|g, c, d| g.cylindrical_to_cartesian_buf(c.b(0), d)));
op!(CARTESIAN_TO_SPHERICAL: Vec3 = "cartesian_to_spherical", ElementWise, "coords", ["p": S_VEC3] -> Vec3,
    f64 None, COORDS, "Spherical coordinates (r, theta, phi): theta the polar angle from +z in [0, pi], phi the azimuth in (-pi, pi] (ISO 80000-2).",
    "(|p|, arccos(z / |p|), arctan2(y, x))",
    |g, c| g.cartesian_to_spherical(c.s(0)), |g, c, o| g.cartesian_to_spherical_into(c.s(0), o),
    Some(|g, c, d| g.cartesian_to_spherical_buf(c.b(0), d)));
op!(SPHERICAL_TO_CARTESIAN: Vec3 = "spherical_to_cartesian", ElementWise, "coords", ["s": S_VEC3] -> Vec3,
    f64 None, COORDS, "Cartesian coordinates of (r, theta, phi).",
    "(r sin theta cos phi, r sin theta sin phi, r cos theta)",
    |g, c| g.spherical_to_cartesian(c.s(0)), |g, c, o| g.spherical_to_cartesian_into(c.s(0), o),
    Some(|g, c, d| g.spherical_to_cartesian_buf(c.b(0), d)));
op!(DOT_EACH: f32 = "dot_each", ElementWise, "vectors", ["a": S_VEC3, "b": S_VEC3] -> F32,
    f64 None, VECTORS, "Dot products.", "(a * b).sum(axis=-1)",
    |g, c| g.dot_each(c.s(0), c.s(1)), |g, c, o| g.dot_each_into(c.s(0), c.s(1), o),
    Some(|g, c, d| g.dot_each_buf(c.b(0), c.b(1), d)));
op!(CROSS_EACH: Vec3 = "cross_each", ElementWise, "vectors", ["a": S_VEC3, "b": S_VEC3] -> Vec3,
    f64 None, VECTORS, "Cross products.", "numpy.cross(a, b)",
    |g, c| g.cross_each(c.s(0), c.s(1)), |g, c, o| g.cross_each_into(c.s(0), c.s(1), o),
    Some(|g, c, d| g.cross_each_buf(c.b(0), c.b(1), d)));
op!(NORMALIZE_EACH: Vec3 = "normalize_each", ElementWise, "vectors", ["v": S_VEC3] -> Vec3,
    f64 None, VECTORS, "Unit vectors (a zero or non-finite vector is an error naming its index).",
    "v / norm(v, axis=-1, keepdims=True)",
    |g, c| g.normalize_each(c.s(0)), |g, c, o| g.normalize_each_into(c.s(0), o),
    Some(|g, c, d| g.normalize_each_buf(c.b(0), d)));
op!(NORMALIZE_OR_ZERO_EACH: Vec3 = "normalize_or_zero_each", ElementWise, "vectors", ["v": S_VEC3] -> Vec3,
    f64 None, VECTORS, "Unit vectors, zero where a vector has no direction.",
    "v / |v|, or 0 for zero and non-finite v",
    |g, c| g.normalize_or_zero_each(c.s(0)), |g, c, o| g.normalize_or_zero_each_into(c.s(0), o),
    Some(|g, c, d| g.normalize_or_zero_each_buf(c.b(0), d)));
op!(LENGTH_EACH: f32 = "length_each", ElementWise, "vectors", ["v": S_VEC3] -> F32,
    f64 None, VECTORS, "Lengths (overflow-safe).", "norm(v, axis=-1)",
    |g, c| g.length_each(c.s(0)), |g, c, o| g.length_each_into(c.s(0), o),
    Some(|g, c, d| g.length_each_buf(c.b(0), d)));
op!(PROJECTION_LENGTH_EACH: f32 = "projection_length_each", ElementWise, "vectors", ["v": S_VEC3, "u": S_VEC3] -> F32,
    f64 None, VECTORS, "Signed length of v along u (u need not be unit; a zero u is an error).",
    "(v * u).sum(-1) / norm(u, axis=-1)",
    |g, c| g.projection_length_each(c.s(0), c.s(1)), |g, c, o| g.projection_length_each_into(c.s(0), c.s(1), o),
    Some(|g, c, d| g.projection_length_each_buf(c.b(0), c.b(1), d)));
op!(CONVERT_AXES: Vec3 = "convert_axes", Uniform, "axes", ["change": P_AXES, "c": S_VEC3] -> Vec3,
    f64 None, EXACT, "Points, vectors or normals in another axis convention; change is (from, to), e.g. (\"blender\", \"gltf\").",
    "c' = P c for the signed permutation P",
    |g, c| g.convert_axes(c.axes(0), c.s(1)), |g, c, o| g.convert_axes_into(c.axes(0), c.s(1), o),
    Some(|g, c, d| g.convert_axes_buf(c.axes(0), c.b(1), d)));
op!(CONVERT_AXES_QUATS: Quat = "convert_axes_quats", Uniform, "axes", ["change": P_AXES, "q": S_QUAT] -> Quat,
    f64 None, EXACT, "Rotations in another axis convention.", "q' = (det P · P v, w)",
    |g, c| g.convert_axes_quats(c.axes(0), c.s(1)), |g, c, o| g.convert_axes_quats_into(c.axes(0), c.s(1), o),
    Some(|g, c, d| g.convert_axes_quats_buf(c.axes(0), c.b(1), d)));
op!(CONVERT_AXES_MAT4: Mat4 = "convert_axes_mat4", Uniform, "axes", ["change": P_AXES, "m": S_MAT4] -> Mat4,
    f64 None, EXACT, "Matrices in another axis convention.", "M' = P M P^T",
    |g, c| g.convert_axes_mat4(c.axes(0), c.s(1)), |g, c, o| g.convert_axes_mat4_into(c.axes(0), c.s(1), o),
    Some(|g, c, d| g.convert_axes_mat4_buf(c.axes(0), c.b(1), d)));
op!(TRANSFORM_POINTS_F64: DVec3 = "transform_points_f64", Uniform, "f64", ["m": P_DMAT4, "points": S_DVEC3] -> DVec3,
    f64 None, F64, "transform_points for float64 points (UTM-sized coordinates) without losing millimetres.",
    "points @ M[:3, :3].T + M[:3, 3] in float64",
    |g, c| g.transform_points_f64(c.dmat4(0), c.s(1)), |g, c, o| g.transform_points_f64_into(c.dmat4(0), c.s(1), o),
    None);
op!(TRANSFORM_POINTS_F64_EACH: DVec3 = "transform_points_f64_each", PerItem, "f64", ["ms": S_DMAT4, "points": S_DVEC3] -> DVec3,
    f64 None, F64, "transform_points_each for float64 points and matrices.",
    "p'_i = M_i p_i in float64",
    |g, c| g.transform_points_f64_each(c.s(0), c.s(1)), |g, c, o| g.transform_points_f64_each_into(c.s(0), c.s(1), o),
    None);
op!(ROTATE_VECTORS_F64: DVec3 = "rotate_vectors_f64", Uniform, "f64", ["q": P_DQUAT, "v": S_DVEC3] -> DVec3,
    f64 None, F64, "rotate_vectors for float64 vectors.", "Rotation.from_quat(q).apply(v) in float64",
    |g, c| g.rotate_vectors_f64(c.dquat(0), c.s(1)), |g, c, o| g.rotate_vectors_f64_into(c.dquat(0), c.s(1), o),
    None);
op!(ROTATE_VECTORS_F64_EACH: DVec3 = "rotate_vectors_f64_each", PerItem, "f64", ["qs": S_DQUAT, "v": S_DVEC3] -> DVec3,
    f64 None, F64, "rotate_vectors_each for float64 vectors and quaternions.",
    "Rotation.from_quat(qs).apply(v) in float64",
    |g, c| g.rotate_vectors_f64_each(c.s(0), c.s(1)), |g, c, o| g.rotate_vectors_f64_each_into(c.s(0), c.s(1), o),
    None);
op!(TRANSFORM_POINTS_RIGID_F64_EACH: DVec3 = "transform_points_rigid_f64_each", PerItem, "f64",
    ["rot": S_DQUAT, "trans": S_DVEC3, "p": S_DVEC3] -> DVec3,
    f64 None, F64, "transform_points_rigid_each for float64 points and translations (sensor points, world poses).",
    "Rotation.from_quat(rot).apply(p) + trans in float64",
    |g, c| g.transform_points_rigid_f64_each(c.s(0), c.s(1), c.s(2)),
    |g, c, o| g.transform_points_rigid_f64_each_into(c.s(0), c.s(1), c.s(2), o), None);
op!(LOCAL_TO_MODEL: Mat4 = "local_to_model", ElementWise, "hierarchy", ["skeleton": P_SKELETON, "locals": S_MAT4] -> Mat4,
    f64 None, POSES, "Model-space matrices of many poses down a skeleton; locals (..., joints, 4, 4), parents composed first.",
    "model[p, j] = model[p, parent(j)] @ locals[p, j]; roots keep their local",
    |g, c| g.local_to_model(c.skeleton(0), c.s(1)), |g, c, o| g.local_to_model_into(c.skeleton(0), c.s(1), o),
    Some(|g, c, d| g.local_to_model_buf(c.skeleton(0), c.b(1), d)));
op!(LOCAL_TO_MODEL_TRS: Mat4 = "local_to_model_trs", ElementWise, "hierarchy", ["skeleton": P_SKELETON, "locals": S_TRS] -> Mat4,
    f64 None, POSES, "local_to_model from (translation, rotation, scale) arrays: T R S per joint, rotations normalised.",
    "model[p, j] = model[p, parent(j)] @ (T R S)[p, j]",
    |g, c| g.local_to_model_trs(c.skeleton(0), c.trs(1)), |g, c, o| g.local_to_model_trs_into(c.skeleton(0), c.trs(1), o),
    None);
op!(SKIN_POINTS: Vec3 = "skin_points", Generate, "skin",
    ["bind_positions": S_VEC3, "joint_indices": S_JOINTS, "weights": S_VEC4, "joint_matrices": S_MAT4, "opts": P_SKIN] -> Vec3,
    f64 None, SKIN, "Skinned positions of many instances: joint_matrices (..., joints, 4, 4) gives a result (..., vertices, 3).",
    "linear: sum_k w_k M[j_k] p / sum_k w_k; dual_quaternion: the blended rigid motions",
    |g, c| g.skin_points(c.s(0), c.joints(1), c.s(2), c.s(3), c.skin_options(4)),
    |g, c, o| g.skin_points_into(c.s(0), c.joints(1), c.s(2), c.s(3), c.skin_options(4), o),
    Some(|g, c, d| g.skin_points_buf(c.s(0), c.joints(1), c.s(2), c.s(3), c.skin_options(4), d)), shape skin);
op!(SKIN_NORMALS: Vec3 = "skin_normals", Generate, "skin",
    ["bind_normals": S_VEC3, "joint_indices": S_JOINTS, "weights": S_VEC4, "joint_matrices": S_MAT4, "opts": P_SKIN] -> Vec3,
    f64 None, SKIN, "Skinned normals, renormalised (the blended matrix's inverse transpose, or the blended rotation).",
    "normalize(inv(sum_k w_k M[j_k])[:3, :3].T n)",
    |g, c| g.skin_normals(c.s(0), c.joints(1), c.s(2), c.s(3), c.skin_options(4)),
    |g, c, o| g.skin_normals_into(c.s(0), c.joints(1), c.s(2), c.s(3), c.skin_options(4), o),
    Some(|g, c, d| g.skin_normals_buf(c.s(0), c.joints(1), c.s(2), c.s(3), c.skin_options(4), d)), shape skin);
op!(SKIN_UPLOADED_POINTS: Vec3 = "skin_uploaded_points", Generate, "skin",
    ["skin": P_GPU_SKIN, "joint_matrices": P_GPU_MAT4, "opts": P_SKIN] -> Vec3,
    f64 None, SKIN, "skin_points of a mesh uploaded with Gpu.upload_skin, joint matrices already on the device.",
    "as skin_points",
    |g, c| with_mats(c, 1, |m| g.skin_uploaded_points(c.gpu_skin(0), m, c.skin_options(2))),
    |g, c, o| with_mats(c, 1, |m| g.skin_uploaded_points_into(c.gpu_skin(0), m, c.skin_options(2), o)),
    Some(|g, c, d| with_mats(c, 1, |m| g.skin_uploaded_points_buf(c.gpu_skin(0), m, c.skin_options(2), d))),
    shape skin_uploaded);
op!(EVALUATE_CLIP: Vec3 = "evaluate_clip", Generate, "clip",
    ["clip": P_GPU_CLIP, "skin": P_GPU_SKIN, "times": S_F32, "opts": P_CLIP_OPTS] -> Vec3,
    f64 None, SKIN, "Skinned positions of the mesh posed by the clip at each time: times.shape + (vertices, 3).",
    "sample, compose down the skeleton, times the inverse binds, skin: one submission",
    |g, c| g.evaluate_clip(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3)),
    |g, c, o| g.evaluate_clip_into(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3), o),
    Some(|g, c, d| g.evaluate_clip_buf(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3), d)), shape clip_vertices);
op!(EVALUATE_CLIP_JOINTS: Mat4 = "evaluate_clip_joints", Generate, "clip",
    ["clip": P_GPU_CLIP, "skin": P_GPU_SKIN, "times": S_F32, "opts": P_CLIP_OPTS] -> Mat4,
    f64 None, POSES, "Skinning matrices (joint model matrix times inverse bind) at each time: times.shape + (joints, 4, 4).",
    "model(joints[k]) @ inverse_bind[k]",
    |g, c| g.evaluate_clip_joints(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3)),
    |g, c, o| g.evaluate_clip_joints_into(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3), o),
    Some(|g, c, d| g.evaluate_clip_joints_buf(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3), d)), shape clip_joints);
op!(EVALUATE_CLIP_MODEL: Mat4 = "evaluate_clip_model", Generate, "clip",
    ["clip": P_GPU_CLIP, "skin": P_GPU_SKIN, "times": S_F32, "opts": P_CLIP_OPTS] -> Mat4,
    f64 None, POSES, "Model-space matrices of every skeleton joint at each time: times.shape + (nodes, 4, 4).",
    "model[t, j] = model[t, parent(j)] @ (T R S)_j(t)",
    |g, c| g.evaluate_clip_model(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3)),
    |g, c, o| g.evaluate_clip_model_into(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3), o),
    Some(|g, c, d| g.evaluate_clip_model_buf(c.gpu_clip(0), c.gpu_skin(1), c.s(2), c.clip_options(3), d)), shape clip_model);

/// Runs `f` with the device matrices of parameter `i` locked for reading.
fn with_mats<R>(c: &Call, i: usize, f: impl FnOnce(&vkxform::GpuBuffer<'static, Mat4>) -> R) -> R {
    let a = c.gpu_mat4(i).read();
    f(<Mat4 as crate::resident::Device>::buf(&a).expect("a mat4 GpuArray holds matrices"))
}

/// Every entry, in the registry's order (`vkxform::OPERATIONS`).
pub static TABLE: &[&dyn crate::dispatch::Entry] = &[
    &TRANSFORM_POINTS,
    &TRANSFORM_VECTORS,
    &TRANSFORM_NORMALS,
    &TRANSFORM_POINTS_EACH,
    &ROTATE_VECTORS,
    &ROTATE_VECTORS_EACH,
    &TRANSFORM_POINTS_RIGID_EACH,
    &QUAT_MUL_EACH,
    &QUAT_NORMALIZE_EACH,
    &QUAT_INVERSE_EACH,
    &QUATS_FROM_AXIS_ANGLE,
    &QUATS_TO_MAT4,
    &QUATS_TO_MAT3,
    &TRANSFORM_POINTS_A,
    &TRANSFORM_VECTORS_A,
    &TRANSFORM_NORMALS_A,
    &ROTATE_VECTORS_A,
    &crate::multi::TRANSFORM_POINTS_SOA,
    &crate::multi::TRANSFORM_VECTORS_SOA,
    &crate::multi::TRANSFORM_NORMALS_SOA,
    &crate::multi::ROTATE_VECTORS_SOA,
    &SLERP_EACH,
    &NLERP_EACH,
    &SAMPLE_TRACKS,
    &SAMPLE_POSES,
    &SAMPLE_UPLOADED_TRACKS,
    &SAMPLE_UPLOADED_POSES,
    &SAMPLE_TRACKS_AT,
    &CARTESIAN_TO_CYLINDRICAL,
    &CYLINDRICAL_TO_CARTESIAN,
    &CARTESIAN_TO_SPHERICAL,
    &SPHERICAL_TO_CARTESIAN,
    &DOT_EACH,
    &CROSS_EACH,
    &NORMALIZE_EACH,
    &NORMALIZE_OR_ZERO_EACH,
    &LENGTH_EACH,
    &PROJECTION_LENGTH_EACH,
    &CONVERT_AXES,
    &CONVERT_AXES_QUATS,
    &CONVERT_AXES_MAT4,
    &TRANSFORM_POINTS_F64,
    &TRANSFORM_POINTS_F64_EACH,
    &ROTATE_VECTORS_F64,
    &ROTATE_VECTORS_F64_EACH,
    &TRANSFORM_POINTS_RIGID_F64_EACH,
    &LOCAL_TO_MODEL,
    &LOCAL_TO_MODEL_TRS,
    &SKIN_POINTS,
    &SKIN_NORMALS,
    &SKIN_UPLOADED_POINTS,
    &EVALUATE_CLIP,
    &crate::multi::EVALUATE_CLIP_WITH_NORMALS,
    &EVALUATE_CLIP_JOINTS,
    &EVALUATE_CLIP_MODEL,
];
