//! Quaternion batch operations: rotation of vectors (v' = q v q^-1), rigid transforms, products,
//! normalisation, inverses, axis-angle construction and conversion to matrices.
//!
//! Quaternions are glam `Quat`s, (x, y, z, w) with w the scalar part, as in the lecture.
//!
//! Semantics:
//! - Rotations accept any non-zero, finite quaternion and apply the pure rotation it stands
//!   for: q v q^-1 with the true inverse conj(q) / |q|^2, so q and s q (s != 0) rotate alike,
//!   and so do q and -q. A zero or non-finite quaternion is [`Error::InvalidInput`] naming the
//!   argument and index. Per-item checks happen on the device in the same pass.
//! - [`Gpu::quat_mul_each`] is the plain Hamilton product; for non-unit inputs its length is the
//!   product of the lengths. Long chains of products drift from unit length: renormalise with
//!   [`Gpu::quat_normalize_each`] where products chain.
//! - Nothing here adds quaternions: the sum of two unit quaternions is not a rotation.
//! - [`Gpu::quats_to_mat4`] uses the lecture's matrix formula on the normalised quaternion. The
//!   lecture prints it for row vectors (p' = p M); its rows are glam's columns, so the result
//!   is the same matrix as glam's `Mat4::from_quat` (p' = M p).

use crate::dispatch::{BadItem, Input, Job, Output};
use crate::error::{check_len, Error, Result};
use crate::gpu::Gpu;
use crate::kernels::Kernel;
use glam::{Mat3, Mat4, Quat, Vec3};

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

pub(crate) const BAD_QUAT: &str = "quaternion is zero or has a NaN or infinite component";

/// The one-quaternion rotation kernel (q already normalised).
pub(crate) fn rotate_job<'a>(q: &'a Quat, items: usize, v: Input<'a>, out: Output<'a>) -> Job<'a> {
    Job {
        kernel: Kernel::Rotate,
        modes: [0; 4],
        params: bytemuck::bytes_of(q),
        items,
        inputs: vec![v],
        outputs: vec![out],
        constants: Vec::new(),
        per_chunk: None,
        bad_item: None,
    }
}

/// The per-item rotation kernel: vectors at binding 1, quaternions at 2, output at 3 and, for
/// rigid transforms, translations at 4.
pub(crate) fn rotate_each_job<'a>(
    items: usize,
    qs: Input<'a>,
    trans: Option<Input<'a>>,
    v: Input<'a>,
    out: Output<'a>,
) -> Job<'a> {
    let rigid = trans.is_some();
    let mut inputs = vec![v, qs];
    inputs.extend(trans);
    Job {
        kernel: Kernel::RotateEach,
        modes: [u32::from(rigid), 0, 0, 0],
        params: &[],
        items,
        inputs,
        outputs: vec![out],
        constants: Vec::new(),
        per_chunk: None,
        bad_item: Some(BadItem {
            argument: if rigid { "rot" } else { "qs" },
            reason: BAD_QUAT,
        }),
    }
}

/// `OP` codes of the `quat_unary` kernel.
const OP_NORMALIZE: u32 = 0;
const OP_INVERSE: u32 = 1;
const OP_MUL: u32 = 2;

impl Gpu {
    /// Rotates every vector by `q`: v' = q v q^-1. `q` may have any non-zero length (it is
    /// normalised once); zero or non-finite `q` is an error.
    pub fn rotate_vectors(&self, q: Quat, v: &[Vec3]) -> Result<Vec<Vec3>> {
        let q = unit_quat(q, "q", None)?;
        let mut out = crate::memory::output_vec(v.len());
        self.run(rotate_job(
            &q,
            v.len(),
            Input::host(1, v),
            Output::host(2, &mut out),
        ))?;
        Ok(out)
    }

    /// [`Gpu::rotate_vectors`] into `out` (same length). On error `out` is unchanged.
    pub fn rotate_vectors_into(&self, q: Quat, v: &[Vec3], out: &mut [Vec3]) -> Result<()> {
        let q = unit_quat(q, "q", None)?;
        check_len("out", out.len(), "v", v.len())?;
        self.run_all_or_nothing(rotate_job(&q, v.len(), Input::host(1, v), Output::host(2, out)))
    }

    /// [`Gpu::rotate_vectors`] in place. On error `v` is unchanged.
    pub fn rotate_vectors_in_place(&self, q: Quat, v: &mut [Vec3]) -> Result<()> {
        let out = self.rotate_vectors(q, v)?;
        v.copy_from_slice(&out);
        Ok(())
    }

    /// Rotates each vector by its own quaternion: v'_i = q_i v_i q_i^-1, any non-zero q_i.
    pub fn rotate_vectors_each(&self, qs: &[Quat], v: &[Vec3]) -> Result<Vec<Vec3>> {
        check_len("qs", qs.len(), "v", v.len())?;
        let mut out = crate::memory::output_vec(v.len());
        self.run(rotate_each_job(
            v.len(),
            Input::host(2, qs),
            None,
            Input::host(1, v),
            Output::host(3, &mut out),
        ))?;
        Ok(out)
    }

    /// [`Gpu::rotate_vectors_each`] into `out`. On error `out` is unchanged.
    pub fn rotate_vectors_each_into(&self, qs: &[Quat], v: &[Vec3], out: &mut [Vec3]) -> Result<()> {
        check_len("qs", qs.len(), "v", v.len())?;
        check_len("out", out.len(), "v", v.len())?;
        self.run_all_or_nothing(rotate_each_job(
            v.len(),
            Input::host(2, qs),
            None,
            Input::host(1, v),
            Output::host(3, out),
        ))
    }

    /// [`Gpu::rotate_vectors_each`] in place. On error `v` is unchanged.
    pub fn rotate_vectors_each_in_place(&self, qs: &[Quat], v: &mut [Vec3]) -> Result<()> {
        let out = self.rotate_vectors_each(qs, v)?;
        v.copy_from_slice(&out);
        Ok(())
    }

    /// Rigid transform per point: p'_i = q_i p_i q_i^-1 + t_i (7 floats per transform instead of
    /// a Mat4's 16). All three lengths must match; `rot` as in [`Gpu::rotate_vectors_each`].
    pub fn transform_points_rigid_each(&self, rot: &[Quat], trans: &[Vec3], p: &[Vec3]) -> Result<Vec<Vec3>> {
        check_len("rot", rot.len(), "p", p.len())?;
        check_len("trans", trans.len(), "p", p.len())?;
        let mut out = crate::memory::output_vec(p.len());
        self.run(rotate_each_job(
            p.len(),
            Input::host(2, rot),
            Some(Input::host(4, trans)),
            Input::host(1, p),
            Output::host(3, &mut out),
        ))?;
        Ok(out)
    }

    /// [`Gpu::transform_points_rigid_each`] into `out`. On error `out` is unchanged.
    pub fn transform_points_rigid_each_into(
        &self,
        rot: &[Quat],
        trans: &[Vec3],
        p: &[Vec3],
        out: &mut [Vec3],
    ) -> Result<()> {
        check_len("rot", rot.len(), "p", p.len())?;
        check_len("trans", trans.len(), "p", p.len())?;
        check_len("out", out.len(), "p", p.len())?;
        self.run_all_or_nothing(rotate_each_job(
            p.len(),
            Input::host(2, rot),
            Some(Input::host(4, trans)),
            Input::host(1, p),
            Output::host(3, out),
        ))
    }

    /// [`Gpu::transform_points_rigid_each`] in place. On error `p` is unchanged.
    pub fn transform_points_rigid_each_in_place(
        &self,
        rot: &[Quat],
        trans: &[Vec3],
        p: &mut [Vec3],
    ) -> Result<()> {
        let out = self.transform_points_rigid_each(rot, trans, p)?;
        p.copy_from_slice(&out);
        Ok(())
    }

    fn quat_unary(
        &self,
        op: u32,
        a: &[Quat],
        b: Option<&[Quat]>,
        argument: &'static str,
    ) -> Result<Vec<Quat>> {
        let mut out = crate::memory::output_vec(a.len());
        let mut inputs = vec![Input::host(1, a)];
        if let Some(b) = b {
            inputs.push(Input::host(2, b));
        }
        self.run(Job {
            kernel: Kernel::QuatUnary,
            modes: [op, 0, 0, 0],
            params: &[],
            items: a.len(),
            inputs,
            outputs: vec![Output::host(3, &mut out)],
            constants: Vec::new(),
            per_chunk: None,
            bad_item: Some(BadItem {
                argument,
                reason: BAD_QUAT,
            }),
        })?;
        Ok(out)
    }

    /// Hamilton products a_i b_i: the rotation b_i first, then a_i (glam's `a * b`). Non-finite
    /// components are an error naming `a` or `b` and the index; non-unit inputs are allowed.
    pub fn quat_mul_each(&self, a: &[Quat], b: &[Quat]) -> Result<Vec<Quat>> {
        check_len("b", b.len(), "a", a.len())?;
        self.quat_unary(OP_MUL, a, Some(b), "a").map_err(|e| match e {
            Error::InvalidInput { index: Some(i), .. } => {
                let argument = if a[i].is_finite() { "b" } else { "a" };
                Error::invalid(argument, Some(i), "quaternion has a NaN or infinite component")
            }
            e => e,
        })
    }

    /// q_i / |q_i|; zero or non-finite q_i is an error.
    pub fn quat_normalize_each(&self, q: &[Quat]) -> Result<Vec<Quat>> {
        self.quat_unary(OP_NORMALIZE, q, None, "q")
    }

    /// q_i^-1 = conj(q_i) / |q_i|^2, valid for non-unit q_i; zero or non-finite q_i is an error.
    pub fn quat_inverse_each(&self, q: &[Quat]) -> Result<Vec<Quat>> {
        self.quat_unary(OP_INVERSE, q, None, "q")
    }

    /// Quaternions from axes and angles (radians): (sin(a/2) n, cos(a/2)) with n the normalised
    /// axis. Axes need not be unit; a zero or non-finite axis, or a non-finite angle, is an error.
    pub fn quats_from_axis_angle(&self, axes: &[Vec3], angles: &[f32]) -> Result<Vec<Quat>> {
        check_len("angles", angles.len(), "axes", axes.len())?;
        let mut out = crate::memory::output_vec(axes.len());
        self.run(Job {
            kernel: Kernel::QuatFromAxisAngle,
            modes: [0; 4],
            params: &[],
            items: axes.len(),
            inputs: vec![Input::host(1, axes), Input::host(2, angles)],
            outputs: vec![Output::host(3, &mut out)],
            constants: Vec::new(),
            per_chunk: None,
            bad_item: Some(BadItem {
                argument: "axes",
                reason: "axis is zero or not finite",
            }),
        })
        .map_err(|e| match e {
            Error::InvalidInput { index: Some(i), .. }
                if axes[i].is_finite() && axes[i] != Vec3::ZERO && !angles[i].is_finite() =>
            {
                Error::invalid("angles", Some(i), "angle is NaN or infinite")
            }
            e => e,
        })?;
        Ok(out)
    }

    fn quats_to_matrix<T: bytemuck::Pod + bytemuck::Zeroable>(
        &self,
        q: &[Quat],
        mat3: bool,
    ) -> Result<Vec<T>> {
        let mut out = crate::memory::output_vec(q.len());
        self.run(Job {
            kernel: Kernel::QuatToMatrix,
            modes: [u32::from(mat3), 0, 0, 0],
            params: &[],
            items: q.len(),
            inputs: vec![Input::host(1, q)],
            outputs: vec![Output::host(2, &mut out)],
            constants: Vec::new(),
            per_chunk: None,
            bad_item: Some(BadItem {
                argument: "q",
                reason: BAD_QUAT,
            }),
        })?;
        Ok(out)
    }

    /// Rotation matrices (p' = M p) of the normalised q_i, with zero translation; the same
    /// matrices as glam's `Mat4::from_quat`. Zero or non-finite q_i is an error.
    pub fn quats_to_mat4(&self, q: &[Quat]) -> Result<Vec<Mat4>> {
        self.quats_to_matrix(q, false)
    }

    /// 3x3 form of [`Gpu::quats_to_mat4`] (glam `Mat3::from_quat`).
    pub fn quats_to_mat3(&self, q: &[Quat]) -> Result<Vec<Mat3>> {
        self.quats_to_matrix(q, true)
    }
}
