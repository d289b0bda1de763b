//! Affine transforms of points, vectors and normals: p' = M p in glam's column-vector
//! convention (see the crate docs for the row-vector form of the lecture and DirectXMath).
//!
//! Matrices must be affine: the bottom row of the column-vector form (`m.row(3)`) must be
//! (0, 0, 0, 1) within [`AFFINE_TOLERANCE`], as glam's `transform_point3` asserts. A projective
//! matrix is rejected with [`Error::InvalidInput`] rather than silently ignoring its bottom row;
//! divide by w yourself (or use glam's `project_point3`) for projections. Non-finite matrix
//! entries are rejected too. NaN or infinite *points* are not errors: they propagate as IEEE
//! arithmetic says (point clouds use NaN for missing samples).

use crate::dispatch::{BadItem, Input, Job, Output};
use crate::error::{check_len, Error, Result};
use crate::gpu::Gpu;
use crate::kernels::Kernel;
use glam::{Mat4, Vec3, Vec4};

/// Largest accepted deviation of a matrix's bottom row from (0, 0, 0, 1).
pub const AFFINE_TOLERANCE: f32 = 1e-6;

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

/// The one-matrix kernel over `items` items from `src` to `dst`.
pub(crate) fn affine_job<'a>(m: &'a Mat4, items: usize, src: Input<'a>, dst: Output<'a>) -> Job<'a> {
    Job {
        kernel: Kernel::Affine,
        modes: [0; 4],
        params: bytemuck::bytes_of(m),
        items,
        inputs: vec![src],
        outputs: vec![dst],
        constants: Vec::new(),
        per_chunk: None,
        bad_item: None,
    }
}

impl Gpu {
    /// Runs the one-matrix kernel from `src` into the caller's `dst` (same length).
    fn affine_into(&self, m: &Mat4, src: &[Vec3], dst: &mut [Vec3]) -> Result<()> {
        self.run_all_or_nothing(affine_job(
            m,
            src.len(),
            Input::host(1, src),
            Output::host(2, dst),
        ))
    }

    fn affine_vec(&self, m: &Mat4, src: &[Vec3]) -> Result<Vec<Vec3>> {
        let mut out = crate::memory::output_vec(src.len());
        self.run(affine_job(
            m,
            src.len(),
            Input::host(1, src),
            Output::host(2, &mut out),
        ))?;
        Ok(out)
    }

    fn affine_in_place(&self, m: &Mat4, data: &mut [Vec3]) -> Result<()> {
        let out = self.affine_vec(m, data)?;
        data.copy_from_slice(&out);
        Ok(())
    }

    /// Transforms points: p' = M p with w = 1 (translation applies). `m` must be affine.
    pub fn transform_points(&self, m: &Mat4, points: &[Vec3]) -> Result<Vec<Vec3>> {
        check_affine(m, "m", None)?;
        self.affine_vec(m, points)
    }

    /// [`Gpu::transform_points`] into `out` (same length as `points`). On error `out` is unchanged.
    pub fn transform_points_into(&self, m: &Mat4, points: &[Vec3], out: &mut [Vec3]) -> Result<()> {
        check_affine(m, "m", None)?;
        check_len("out", out.len(), "points", points.len())?;
        self.affine_into(m, points, out)
    }

    /// [`Gpu::transform_points`] in place. On error `points` is unchanged.
    pub fn transform_points_in_place(&self, m: &Mat4, points: &mut [Vec3]) -> Result<()> {
        check_affine(m, "m", None)?;
        self.affine_in_place(m, points)
    }

    /// Transforms direction vectors: v' = M v with w = 0 (translation ignored). `m` must be affine.
    pub fn transform_vectors(&self, m: &Mat4, v: &[Vec3]) -> Result<Vec<Vec3>> {
        check_affine(m, "m", None)?;
        self.affine_vec(&linear_part(m), v)
    }

    /// [`Gpu::transform_vectors`] into `out`. On error `out` is unchanged.
    pub fn transform_vectors_into(&self, m: &Mat4, v: &[Vec3], out: &mut [Vec3]) -> Result<()> {
        check_affine(m, "m", None)?;
        check_len("out", out.len(), "v", v.len())?;
        self.affine_into(&linear_part(m), v, out)
    }

    /// [`Gpu::transform_vectors`] in place. On error `v` is unchanged.
    pub fn transform_vectors_in_place(&self, m: &Mat4, v: &mut [Vec3]) -> Result<()> {
        check_affine(m, "m", None)?;
        self.affine_in_place(&linear_part(m), v)
    }

    /// Transforms surface normals by the inverse transpose of M's upper 3x3 (see
    /// [`normal_matrix`]). Results are not renormalised: under non-uniform scale they change
    /// length; normalise them if you need unit normals. A singular M is an error.
    pub fn transform_normals(&self, m: &Mat4, n: &[Vec3]) -> Result<Vec<Vec3>> {
        self.affine_vec(&normal_matrix(m)?, n)
    }

    /// [`Gpu::transform_normals`] into `out`. On error `out` is unchanged.
    pub fn transform_normals_into(&self, m: &Mat4, n: &[Vec3], out: &mut [Vec3]) -> Result<()> {
        let nm = normal_matrix(m)?;
        check_len("out", out.len(), "n", n.len())?;
        self.affine_into(&nm, n, out)
    }

    /// [`Gpu::transform_normals`] in place. On error `n` is unchanged.
    pub fn transform_normals_in_place(&self, m: &Mat4, n: &mut [Vec3]) -> Result<()> {
        let nm = normal_matrix(m)?;
        self.affine_in_place(&nm, n)
    }

    /// Transforms each point by its own matrix: p'_i = M_i p_i. The lengths must match; every
    /// matrix must be finite and affine (checked on the device, in the same pass: the error
    /// names the first bad index of `ms`).
    pub fn transform_points_each(&self, ms: &[Mat4], points: &[Vec3]) -> Result<Vec<Vec3>> {
        check_len("ms", ms.len(), "points", points.len())?;
        let mut out = crate::memory::output_vec(points.len());
        self.run(each_job(
            points.len(),
            Input::host(2, ms),
            Input::host(1, points),
            Output::host(3, &mut out),
        ))?;
        Ok(out)
    }

    /// [`Gpu::transform_points_each`] into `out`. On error `out` is unchanged.
    pub fn transform_points_each_into(&self, ms: &[Mat4], points: &[Vec3], out: &mut [Vec3]) -> Result<()> {
        check_len("out", out.len(), "points", points.len())?;
        self.each_into(ms, points, out)
    }

    /// [`Gpu::transform_points_each`] in place. On error `points` is unchanged.
    pub fn transform_points_each_in_place(&self, ms: &[Mat4], points: &mut [Vec3]) -> Result<()> {
        let out = self.transform_points_each(ms, points)?;
        points.copy_from_slice(&out);
        Ok(())
    }

    fn each_into(&self, ms: &[Mat4], points: &[Vec3], out: &mut [Vec3]) -> Result<()> {
        check_len("ms", ms.len(), "points", points.len())?;
        self.run_all_or_nothing(each_job(
            points.len(),
            Input::host(2, ms),
            Input::host(1, points),
            Output::host(3, out),
        ))
    }
}

/// The per-item-matrix kernel: matrices at binding 2, points at 1, output at 3.
pub(crate) fn each_job<'a>(items: usize, ms: Input<'a>, points: Input<'a>, out: Output<'a>) -> Job<'a> {
    Job {
        kernel: Kernel::AffineEach,
        modes: [0; 4],
        params: &[],
        items,
        inputs: vec![points, ms],
        outputs: vec![out],
        constants: Vec::new(),
        per_chunk: None,
        bad_item: Some(BadItem {
            argument: "ms",
            reason: "matrix is not affine (bottom row not (0, 0, 0, 1)) or not finite",
        }),
    }
}
