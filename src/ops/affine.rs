//! Affine transforms of points, vectors and normals: p' = M p in glam's column-vector
//! convention (see the crate docs for the row-vector form).
//!
//! Matrices must be affine: the bottom row of the column-vector form (`m.row(3)`) must be
//! (0, 0, 0, 1) within [`AFFINE_TOLERANCE`], as glam's `transform_point3` asserts. A projective
//! matrix is rejected with [`Error::InvalidInput`] rather than silently ignoring its bottom row;
//! divide by w yourself (or use glam's `project_point3`) for projections. Non-finite matrix
//! entries are rejected too. NaN or infinite *points* are not errors: they propagate as IEEE
//! arithmetic says (point clouds use NaN for missing samples).

use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::exec::call::Launch;
use crate::exec::spec::{check, input, output, spirv, KernelSpec};
use crate::ops::forms::forms;
use glam::{Mat4, Vec3, Vec4};

/// Largest accepted deviation of a matrix's bottom row from (0, 0, 0, 1).
pub const AFFINE_TOLERANCE: f32 = 1e-6;

/// p' = M p for packed xyz items, one matrix for all (pushed). Points use M as given (w = 1);
/// vectors and normals a matrix whose translation the host set to zero.
pub(crate) const AFFINE: KernelSpec = KernelSpec {
    name: "affine",
    spirv: spirv!("affine"),
    bindings: &[input("src", 12), output("dst", 12)],
    checks: &[],
    wide_items: 4,
    params: 64,
};

/// p'_i = M_i p_i, one matrix per item, each checked to be finite and affine.
pub(crate) const AFFINE_EACH: KernelSpec = KernelSpec {
    name: "affine_each",
    spirv: spirv!("affine_each"),
    bindings: &[input("src", 12), input("mats", 64), output("dst", 12)],
    checks: &[check(
        "mats",
        "matrix is not affine (bottom row not (0, 0, 0, 1)) or not finite",
    )],
    wide_items: 4,
    params: 0,
};

/// Checks that `m` is finite and affine; `argument` and `index` name it in the error.
pub fn check_affine(m: &Mat4, argument: &str, index: Option<usize>) -> Result<()> {
    if !m.is_finite() {
        return Err(Error::invalid(
            argument,
            index,
            "matrix has a NaN or infinite entry",
        ));
    }
    let r = m.row(3);
    if !r.abs_diff_eq(Vec4::W, AFFINE_TOLERANCE) {
        return Err(Error::invalid(
            argument,
            index,
            format!("matrix is not affine: bottom row (column-vector form) is {r}, expected (0, 0, 0, 1)"),
        ));
    }
    Ok(())
}

/// The matrix that transforms normals under `m`: the inverse transpose of its upper 3x3, with
/// no translation. Fails when the upper 3x3 is singular: |det| at most 1e-7 times the product
/// of its column lengths (f32 cannot invert it meaningfully), or not finite.
pub fn normal_matrix(m: &Mat4) -> Result<Mat4> {
    check_affine(m, "m", None)?;
    // In f64, so that large or small scales neither overflow nor underflow the determinant.
    let m3 = glam::DMat3::from_mat4(m.as_dmat4());
    let det = m3.determinant();
    let scale = m3.x_axis.length() * m3.y_axis.length() * m3.z_axis.length();
    if !det.is_finite() || scale == 0.0 || det.abs() <= 1e-7 * scale {
        return Err(Error::invalid(
            "m",
            None,
            format!("upper 3x3 is singular (det {det}), normals are undefined"),
        ));
    }
    let n = m3.inverse().transpose().as_mat3();
    if !n.is_finite() {
        return Err(Error::invalid("m", None, "the normal matrix overflows f32"));
    }
    Ok(Mat4::from_mat3(n))
}

/// `m` with its translation removed: what vectors (w = 0) see.
pub(crate) fn linear_part(m: &Mat4) -> Mat4 {
    Mat4::from_cols(m.x_axis, m.y_axis, m.z_axis, Vec4::W)
}

fn points_launch(_: &Gpu, m: &Mat4) -> Result<Launch<'static>> {
    check_affine(m, "m", None)?;
    Ok(Launch::plain().params(m))
}

fn vectors_launch(_: &Gpu, m: &Mat4) -> Result<Launch<'static>> {
    check_affine(m, "m", None)?;
    Ok(Launch::plain().params(&linear_part(m)))
}

fn normals_launch(_: &Gpu, m: &Mat4) -> Result<Launch<'static>> {
    Ok(Launch::plain().params(&normal_matrix(m)?))
}

fn each_launch(_: &Gpu) -> Result<Launch<'static>> {
    Ok(Launch::plain())
}

forms! {
    /// Transforms points: p' = M p with w = 1 (translation applies). `m` must be affine.
    inout TRANSFORM_POINTS: transform_points, transform_points_into, transform_points_in_place, transform_points_buf;
    kernel AFFINE, launch points_launch(m: &Mat4);
    [] [points: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::transform_points
}

forms! {
    /// Transforms direction vectors: v' = M v with w = 0 (translation ignored). `m` must be affine.
    inout TRANSFORM_VECTORS: transform_vectors, transform_vectors_into, transform_vectors_in_place, transform_vectors_buf;
    kernel AFFINE, launch vectors_launch(m: &Mat4);
    [] [v: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::transform_vectors
}

forms! {
    /// Transforms surface normals by the inverse transpose of M's upper 3x3 (see
    /// [`normal_matrix`]). Results are not renormalised: under non-uniform scale they change
    /// length; normalise them if you need unit normals. A singular M is an error.
    inout TRANSFORM_NORMALS: transform_normals, transform_normals_into, transform_normals_in_place, transform_normals_buf;
    kernel AFFINE, launch normals_launch(m: &Mat4);
    [] [n: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::transform_normals
}

forms! {
    /// Transforms each point by its own matrix: p'_i = M_i p_i. The lengths must match; every
    /// matrix must be finite and affine (checked on the device, in the same pass: the error
    /// names the first bad index of `ms`).
    inout TRANSFORM_POINTS_EACH: transform_points_each, transform_points_each_into, transform_points_each_in_place, transform_points_each_buf;
    kernel AFFINE_EACH, launch each_launch();
    [ms: Mat4 => "mats"] [points: Vec3 => "src"] [] -> "dst"; cpu crate::cpu::transform_points_each
}
