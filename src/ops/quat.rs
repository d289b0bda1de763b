//! Quaternion batch operations: rotation of vectors (v' = q v q^-1), rigid transforms, products,
//! normalisation, inverses, axis-angle construction and conversion to matrices.
//!
//! Quaternions are glam `Quat`s, (x, y, z, w) with w the scalar part.
//!
//! One rule for every quaternion argument, here and in SLERP and sampling: it must be finite
//! and not zero (all four components 0). Anything else is [`Error::InvalidInput`] naming the
//! argument and the index; per-item checks happen on the device in the same pass. Any other
//! length is fine:
//! - Rotations apply the pure rotation q stands for: q v q^-1 with the true inverse
//!   conj(q) / |q|^2, so q and s q (s != 0) rotate alike, and so do q and -q.
//! - [`Gpu::quat_mul_each`] is the plain Hamilton product; for non-unit inputs its length is
//!   the product of the lengths. Long chains of products drift from unit length: renormalise
//!   with [`Gpu::quat_normalize_each`] where products chain.
//! - Nothing here adds quaternions: the sum of two unit quaternions is not a rotation.
//! - [`Gpu::quats_to_mat4`] builds the rotation matrix of the normalised quaternion. Texts that
//!   print it for row vectors (p' = p M) show its transpose: their rows are glam's columns, so
//!   the result is the same matrix as glam's `Mat4::from_quat` (p' = M p).

use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::exec::call::Launch;
use crate::exec::spec::{check, input, output, spirv, KernelSpec, Modes};
use crate::ops::forms::forms;
use glam::{Mat3, Mat4, Quat, Vec3};

/// Why a quaternion argument is rejected (see the module doc).
pub(crate) const BAD_QUAT: &str = "quaternion is zero or has a NaN or infinite component";

/// v' = q v q^-1 with one unit quaternion (pushed) for all packed xyz items.
pub(crate) const ROTATE: KernelSpec = KernelSpec {
    name: "rotate",
    spirv: spirv!("rotate"),
    bindings: &[input("src", 12), output("dst", 12)],
    checks: &[],
    wide_items: 4,
    params: 16,
};

/// v'_i = q_i v_i q_i^-1 (+ t_i in the rigid mode), any valid q_i.
pub(crate) const ROTATE_EACH: KernelSpec = KernelSpec {
    name: "rotate_each",
    spirv: spirv!("rotate_each"),
    bindings: &[
        input("src", 12),
        input("rot", 16),
        output("dst", 12),
        input("trans", 12),
    ],
    checks: &[check("rot", BAD_QUAT)],
    wide_items: 4,
    params: 0,
};

/// Quaternion in, quaternion out: normalise, inverse or product.
pub(crate) const QUAT_UNARY: KernelSpec = KernelSpec {
    name: "quat_unary",
    spirv: spirv!("quat_unary"),
    bindings: &[input("qa", 16), input("qb", 16), output("dst", 16)],
    checks: &[check("qa", BAD_QUAT), check("qb", BAD_QUAT)],
    wide_items: 1,
    params: 0,
};

/// Axis and angle to quaternion.
pub(crate) const FROM_AXIS_ANGLE: KernelSpec = KernelSpec {
    name: "quat_from_axis_angle",
    spirv: spirv!("quat_from_axis_angle"),
    bindings: &[input("axes", 12), input("angles", 4), output("dst", 16)],
    checks: &[
        check("axes", "axis is zero or not finite"),
        check("angles", "angle is NaN or infinite"),
    ],
    wide_items: 1,
    params: 0,
};

/// Quaternion to rotation matrix (Mat4 or Mat3).
pub(crate) const TO_MATRIX: KernelSpec = KernelSpec {
    name: "quat_to_matrix",
    spirv: spirv!("quat_to_matrix"),
    bindings: &[input("src", 16), output("dst", 0)],
    checks: &[check("src", BAD_QUAT)],
    wide_items: 1,
    params: 0,
};

/// The unit quaternion of `q`, or an error naming `argument` if `q` is zero or not finite.
pub fn unit_quat(q: Quat, argument: &str, index: Option<usize>) -> Result<Quat> {
    if !q.is_finite() {
        return Err(Error::invalid(
            argument,
            index,
            "quaternion has a NaN or infinite component",
        ));
    }
    let n2 = q.length_squared();
    if glam::Vec4::from(q) == glam::Vec4::ZERO {
        return Err(Error::invalid(
            argument,
            index,
            "quaternion is zero: it is not a rotation",
        ));
    }
    if !n2.is_finite() || n2 < f32::MIN_POSITIVE {
        // Scale first so that the squared length neither overflows nor underflows.
        let m = q.x.abs().max(q.y.abs()).max(q.z.abs()).max(q.w.abs());
        return Ok(Quat::from_vec4(glam::Vec4::from(q) / m).normalize());
    }
    Ok(q.normalize())
}

/// Modes of [`ROTATE_EACH`].
enum Rotation {
    /// q v q^-1.
    Pure,
    /// q p q^-1 + t.
    Rigid,
}

impl Modes for Rotation {
    fn values(&self) -> [u32; 4] {
        [matches!(self, Rotation::Rigid).into(), 0, 0, 0]
    }
}

/// Modes of [`QUAT_UNARY`].
enum Unary {
    Normalize,
    Inverse,
    Mul,
}

impl Modes for Unary {
    fn values(&self) -> [u32; 4] {
        let op = match self {
            Unary::Normalize => 0,
            Unary::Inverse => 1,
            Unary::Mul => 2,
        };
        [op, 0, 0, 0]
    }
}

/// Modes of [`TO_MATRIX`].
enum MatrixOut {
    Mat4,
    Mat3,
}

impl Modes for MatrixOut {
    fn values(&self) -> [u32; 4] {
        [matches!(self, MatrixOut::Mat3).into(), 0, 0, 0]
    }
}

fn rotate_launch(_: &Gpu, q: Quat) -> Result<Launch<'static>> {
    Ok(Launch::plain().params(&unit_quat(q, "q", None)?))
}

fn pure_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(Rotation::Pure))
}

fn rigid_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(Rotation::Rigid))
}

fn mul_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(Unary::Mul))
}

fn normalize_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(Unary::Normalize))
}

fn inverse_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(Unary::Inverse))
}

fn plain_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain())
}

fn mat4_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(MatrixOut::Mat4))
}

fn mat3_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain().modes(MatrixOut::Mat3))
}

forms! {
    /// Rotates every vector by `q`: v' = q v q^-1. `q` may have any non-zero length (it is
    /// normalised once); zero or non-finite `q` is an error.
    inout ROTATE_VECTORS: rotate_vectors, rotate_vectors_into, rotate_vectors_in_place, rotate_vectors_buf;
    kernel ROTATE, launch rotate_launch(q: Quat);
    [] [v: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::quat::rotate_vectors
}

forms! {
    /// Rotates each vector by its own quaternion: v'_i = q_i v_i q_i^-1, any valid q_i.
    inout ROTATE_VECTORS_EACH: rotate_vectors_each, rotate_vectors_each_into, rotate_vectors_each_in_place, rotate_vectors_each_buf;
    kernel ROTATE_EACH, launch pure_launch();
    [qs: Quat => "rot"] [v: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::quat::rotate_vectors_each
}

forms! {
    /// Rigid transform per point: p'_i = q_i p_i q_i^-1 + t_i (7 floats per transform instead of
    /// a Mat4's 16). All three lengths must match; `rot` as in [`Gpu::rotate_vectors_each`].
    inout TRANSFORM_POINTS_RIGID_EACH: transform_points_rigid_each, transform_points_rigid_each_into, transform_points_rigid_each_in_place, transform_points_rigid_each_buf;
    kernel ROTATE_EACH, launch rigid_launch();
    [rot: Quat => "rot", trans: Vec3 => "trans"] [p: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::quat::transform_points_rigid_each
}

forms! {
    /// Hamilton products a_i b_i: the rotation b_i first, then a_i (glam's `a * b`). Inputs
    /// need not be unit; zero or non-finite ones are an error naming `a` or `b` and the index.
    inout QUAT_MUL_EACH: quat_mul_each, quat_mul_each_into, quat_mul_each_in_place, quat_mul_each_buf;
    kernel QUAT_UNARY, launch mul_launch();
    [] [a: Quat => "qa"] [b: Quat => "qb"] -> "dst"; cpu crate::cpu::quat::quat_mul_each
}

forms! {
    /// q_i / |q_i|; zero or non-finite q_i is an error.
    inout QUAT_NORMALIZE_EACH: quat_normalize_each, quat_normalize_each_into, quat_normalize_each_in_place, quat_normalize_each_buf;
    kernel QUAT_UNARY, launch normalize_launch();
    [] [q: Quat => "qa"] [] -> "dst"; cpu crate::cpu::quat::quat_normalize_each
}

forms! {
    /// q_i^-1 = conj(q_i) / |q_i|^2, valid for non-unit q_i; zero or non-finite q_i is an error.
    inout QUAT_INVERSE_EACH: quat_inverse_each, quat_inverse_each_into, quat_inverse_each_in_place, quat_inverse_each_buf;
    kernel QUAT_UNARY, launch inverse_launch();
    [] [q: Quat => "qa"] [] -> "dst"; cpu crate::cpu::quat::quat_inverse_each
}

forms! {
    /// Quaternions from axes and angles (radians): (sin(a/2) n, cos(a/2)) with n the normalised
    /// axis. Axes need not be unit; a zero or non-finite axis, or a non-finite angle, is an error.
    map QUATS_FROM_AXIS_ANGLE: quats_from_axis_angle, quats_from_axis_angle_into, quats_from_axis_angle_buf;
    kernel FROM_AXIS_ANGLE, launch plain_launch();
    [axes: Vec3 => "axes", angles: f32 => "angles"] () -> Quat => "dst"; cpu crate::cpu::quat::quats_from_axis_angle
}

forms! {
    /// Rotation matrices (p' = M p) of the normalised q_i, with zero translation; the same
    /// matrices as glam's `Mat4::from_quat`. Zero or non-finite q_i is an error.
    map QUATS_TO_MAT4: quats_to_mat4, quats_to_mat4_into, quats_to_mat4_buf;
    kernel TO_MATRIX, launch mat4_launch();
    [q: Quat => "src"] () -> Mat4 => "dst"; cpu crate::cpu::quat::quats_to_mat4
}

forms! {
    /// 3x3 form of [`Gpu::quats_to_mat4`] (glam `Mat3::from_quat`).
    map QUATS_TO_MAT3: quats_to_mat3, quats_to_mat3_into, quats_to_mat3_buf;
    kernel TO_MATRIX, launch mat3_launch();
    [q: Quat => "src"] () -> Mat3 => "dst"; cpu crate::cpu::quat::quats_to_mat3
}
