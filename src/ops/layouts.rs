//! The uniform transforms (one matrix or one quaternion for all items) on the layouts users
//! hold besides packed `Vec3`: 16-byte items (glam `Vec3A`; a `Vec4` cast to it keeps its w) and
//! structure of arrays (`xs`, `ys`, `zs`: what Fortran-ordered numpy arrays, LAS readers and
//! SIMD or ECS code hold). Same semantics and checks as [`crate::affine`] and
//! [`crate::quat`]; the fourth float of a 16-byte item is copied through unchanged.

use crate::context::Gpu;
use crate::error::Result;
use crate::exec::call::Launch;
use crate::exec::spec::{input, output, spirv, KernelSpec, Modes};
use crate::ops::affine::{check_affine, linear_part, normal_matrix};
use crate::ops::forms::forms;
use crate::ops::quat::unit_quat;
use glam::{Mat4, Quat, Vec3A, Vec4};

/// One transform for all 16-byte items.
pub(crate) const POINTS4: KernelSpec = KernelSpec {
    name: "points4",
    spirv: spirv!("points4"),
    bindings: &[input("src", 16), output("dst", 16)],
    checks: &[],
    wide_items: 4,
    params: 64,
};

/// One transform for all items held as three columns.
pub(crate) const POINTS_SOA: KernelSpec = KernelSpec {
    name: "points_soa",
    spirv: spirv!("points_soa"),
    bindings: &[
        input("xs", 4),
        input("ys", 4),
        input("zs", 4),
        output("out_xs", 4),
        output("out_ys", 4),
        output("out_zs", 4),
    ],
    checks: &[],
    wide_items: 8,
    params: 64,
};

/// What both kernels apply.
enum Transform {
    /// The matrix in the parameters.
    Matrix,
    /// The unit quaternion in the parameters' first column.
    Quaternion,
}

impl Modes for Transform {
    fn values(&self) -> [u32; 4] {
        [matches!(self, Transform::Quaternion).into(), 0, 0, 0]
    }
}

fn points_launch(_: &Gpu, m: &Mat4) -> Result<Launch<'static>> {
    check_affine(m, "m", None)?;
    Ok(Launch::plain().params(m).modes(Transform::Matrix))
}

fn vectors_launch(_: &Gpu, m: &Mat4) -> Result<Launch<'static>> {
    check_affine(m, "m", None)?;
    Ok(Launch::plain().params(&linear_part(m)).modes(Transform::Matrix))
}

fn normals_launch(_: &Gpu, m: &Mat4) -> Result<Launch<'static>> {
    Ok(Launch::plain()
        .params(&normal_matrix(m)?)
        .modes(Transform::Matrix))
}

fn rotate_launch(_: &Gpu, q: Quat) -> Result<Launch<'static>> {
    let q = Vec4::from(unit_quat(q, "q", None)?);
    Ok(Launch::plain()
        .params(&Mat4::from_cols(q, Vec4::ZERO, Vec4::ZERO, Vec4::ZERO))
        .modes(Transform::Quaternion))
}

forms! {
    /// [`Gpu::transform_points`] on 16-byte items (`Vec3A`, or a `Vec4` cast to it: w kept).
    inout TRANSFORM_POINTS_A: transform_points_a, transform_points_a_into, transform_points_a_in_place, transform_points_a_buf;
    kernel POINTS4, launch points_launch(m: &Mat4);
    [] [points: Vec3A => "src"] [] -> "dst"; cpu crate::cpu::layouts::transform_points_a
}

forms! {
    /// [`Gpu::transform_vectors`] on 16-byte items.
    inout TRANSFORM_VECTORS_A: transform_vectors_a, transform_vectors_a_into, transform_vectors_a_in_place, transform_vectors_a_buf;
    kernel POINTS4, launch vectors_launch(m: &Mat4);
    [] [v: Vec3A => "src"] [] -> "dst"; cpu crate::cpu::layouts::transform_vectors_a
}

forms! {
    /// [`Gpu::transform_normals`] on 16-byte items.
    inout TRANSFORM_NORMALS_A: transform_normals_a, transform_normals_a_into, transform_normals_a_in_place, transform_normals_a_buf;
    kernel POINTS4, launch normals_launch(m: &Mat4);
    [] [n: Vec3A => "src"] [] -> "dst"; cpu crate::cpu::layouts::transform_normals_a
}

forms! {
    /// [`Gpu::rotate_vectors`] on 16-byte items.
    inout ROTATE_VECTORS_A: rotate_vectors_a, rotate_vectors_a_into, rotate_vectors_a_in_place, rotate_vectors_a_buf;
    kernel POINTS4, launch rotate_launch(q: Quat);
    [] [v: Vec3A => "src"] [] -> "dst"; cpu crate::cpu::layouts::rotate_vectors_a
}

forms! {
    /// [`Gpu::transform_points`] on columns: point i is `(xs[i], ys[i], zs[i])`; returns the
    /// three columns of the result.
    soa TRANSFORM_POINTS_SOA: transform_points_soa, transform_points_soa_into, transform_points_soa_in_place, transform_points_soa_buf;
    kernel POINTS_SOA, launch points_launch(m: &Mat4);
    ["xs", "ys", "zs"] -> ["out_xs", "out_ys", "out_zs"]; cpu crate::cpu::layouts::transform_points_soa
}

forms! {
    /// [`Gpu::transform_vectors`] on columns.
    soa TRANSFORM_VECTORS_SOA: transform_vectors_soa, transform_vectors_soa_into, transform_vectors_soa_in_place, transform_vectors_soa_buf;
    kernel POINTS_SOA, launch vectors_launch(m: &Mat4);
    ["xs", "ys", "zs"] -> ["out_xs", "out_ys", "out_zs"]; cpu crate::cpu::layouts::transform_vectors_soa
}

forms! {
    /// [`Gpu::transform_normals`] on columns.
    soa TRANSFORM_NORMALS_SOA: transform_normals_soa, transform_normals_soa_into, transform_normals_soa_in_place, transform_normals_soa_buf;
    kernel POINTS_SOA, launch normals_launch(m: &Mat4);
    ["xs", "ys", "zs"] -> ["out_xs", "out_ys", "out_zs"]; cpu crate::cpu::layouts::transform_normals_soa
}

forms! {
    /// [`Gpu::rotate_vectors`] on columns.
    soa ROTATE_VECTORS_SOA: rotate_vectors_soa, rotate_vectors_soa_into, rotate_vectors_soa_in_place, rotate_vectors_soa_buf;
    kernel POINTS_SOA, launch rotate_launch(q: Quat);
    ["xs", "ys", "zs"] -> ["out_xs", "out_ys", "out_zs"]; cpu crate::cpu::layouts::rotate_vectors_soa
}
