//! Every operation on resident [`GpuBuffer`]s: the `_buf` forms. Same kernels, checks and
//! semantics as the slice forms; the data never leaves the device.

use crate::affine::{check_affine, each_job, linear_part, normal_matrix};
use crate::buffer::GpuBuffer;
use crate::dispatch::{Input, Output};
use crate::error::{check_len, Error, Result};
use crate::gpu::Gpu;
use crate::quat::{rotate_each_job, rotate_job, unit_quat};
use crate::slerp::{interpolate_job, OP_NLERP, OP_SLERP};
use glam::{Mat4, Quat, Vec3};

impl Gpu {
    /// Fails unless every buffer belongs to this `Gpu`.
    fn check_owner(&self, buffers: &[(&'static str, &Gpu)]) -> Result<()> {
        for (name, g) in buffers {
            if !std::ptr::eq(*g, self) {
                return Err(Error::invalid(*name, None, "buffer belongs to another Gpu"));
            }
        }
        Ok(())
    }

    fn affine_buf(&self, m: &Mat4, src: &GpuBuffer<'_, Vec3>, dst: &mut GpuBuffer<'_, Vec3>) -> Result<()> {
        self.check_owner(&[("src", src.gpu()), ("dst", dst.gpu())])?;
        check_len("dst", dst.len(), "src", src.len())?;
        self.run(crate::affine::affine_job(
            m,
            src.len(),
            Input::buffer(1, src),
            Output::buffer(2, dst),
        ))
    }

    /// [`Gpu::transform_points`] from `src` into `dst` (same length), both on the device.
    pub fn transform_points_buf(
        &self,
        m: &Mat4,
        src: &GpuBuffer<'_, Vec3>,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        check_affine(m, "m", None)?;
        self.affine_buf(m, src, dst)
    }

    /// [`Gpu::transform_vectors`] on device buffers.
    pub fn transform_vectors_buf(
        &self,
        m: &Mat4,
        src: &GpuBuffer<'_, Vec3>,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        check_affine(m, "m", None)?;
        self.affine_buf(&linear_part(m), src, dst)
    }

    /// [`Gpu::transform_normals`] on device buffers.
    pub fn transform_normals_buf(
        &self,
        m: &Mat4,
        src: &GpuBuffer<'_, Vec3>,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        self.affine_buf(&normal_matrix(m)?, src, dst)
    }

    /// [`Gpu::transform_points_each`] on device buffers.
    pub fn transform_points_each_buf(
        &self,
        ms: &GpuBuffer<'_, Mat4>,
        points: &GpuBuffer<'_, Vec3>,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        self.check_owner(&[("ms", ms.gpu()), ("points", points.gpu()), ("dst", dst.gpu())])?;
        check_len("ms", ms.len(), "points", points.len())?;
        check_len("dst", dst.len(), "points", points.len())?;
        self.run(each_job(
            points.len(),
            Input::buffer(2, ms),
            Input::buffer(1, points),
            Output::buffer(3, dst),
        ))
    }

    /// [`Gpu::rotate_vectors`] on device buffers.
    pub fn rotate_vectors_buf(
        &self,
        q: Quat,
        src: &GpuBuffer<'_, Vec3>,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        let q = unit_quat(q, "q", None)?;
        self.check_owner(&[("src", src.gpu()), ("dst", dst.gpu())])?;
        check_len("dst", dst.len(), "src", src.len())?;
        self.run(rotate_job(
            &q,
            src.len(),
            Input::buffer(1, src),
            Output::buffer(2, dst),
        ))
    }

    /// [`Gpu::rotate_vectors_each`] on device buffers.
    pub fn rotate_vectors_each_buf(
        &self,
        qs: &GpuBuffer<'_, Quat>,
        v: &GpuBuffer<'_, Vec3>,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        self.check_owner(&[("qs", qs.gpu()), ("v", v.gpu()), ("dst", dst.gpu())])?;
        check_len("qs", qs.len(), "v", v.len())?;
        check_len("dst", dst.len(), "v", v.len())?;
        self.run(rotate_each_job(
            v.len(),
            Input::buffer(2, qs),
            None,
            Input::buffer(1, v),
            Output::buffer(3, dst),
        ))
    }

    /// [`Gpu::transform_points_rigid_each`] on device buffers.
    pub fn transform_points_rigid_each_buf(
        &self,
        rot: &GpuBuffer<'_, Quat>,
        trans: &GpuBuffer<'_, Vec3>,
        p: &GpuBuffer<'_, Vec3>,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        self.check_owner(&[
            ("rot", rot.gpu()),
            ("trans", trans.gpu()),
            ("p", p.gpu()),
            ("dst", dst.gpu()),
        ])?;
        check_len("rot", rot.len(), "p", p.len())?;
        check_len("trans", trans.len(), "p", p.len())?;
        check_len("dst", dst.len(), "p", p.len())?;
        self.run(rotate_each_job(
            p.len(),
            Input::buffer(2, rot),
            Some(Input::buffer(4, trans)),
            Input::buffer(1, p),
            Output::buffer(3, dst),
        ))
    }

    fn interpolate_buf(
        &self,
        op: u32,
        a: &GpuBuffer<'_, Quat>,
        b: &GpuBuffer<'_, Quat>,
        t: &GpuBuffer<'_, f32>,
        dst: &mut GpuBuffer<'_, Quat>,
    ) -> Result<()> {
        self.check_owner(&[("a", a.gpu()), ("b", b.gpu()), ("t", t.gpu()), ("dst", dst.gpu())])?;
        check_len("b", b.len(), "a", a.len())?;
        check_len("t", t.len(), "a", a.len())?;
        check_len("dst", dst.len(), "a", a.len())?;
        self.run(interpolate_job(
            op,
            a.len(),
            [Input::buffer(1, a), Input::buffer(2, b), Input::buffer(3, t)],
            Output::buffer(4, dst),
        ))
    }

    /// [`Gpu::slerp_each`] on device buffers.
    pub fn slerp_each_buf(
        &self,
        a: &GpuBuffer<'_, Quat>,
        b: &GpuBuffer<'_, Quat>,
        t: &GpuBuffer<'_, f32>,
        dst: &mut GpuBuffer<'_, Quat>,
    ) -> Result<()> {
        self.interpolate_buf(OP_SLERP, a, b, t, dst)
    }

    /// [`Gpu::nlerp_each`] on device buffers.
    pub fn nlerp_each_buf(
        &self,
        a: &GpuBuffer<'_, Quat>,
        b: &GpuBuffer<'_, Quat>,
        t: &GpuBuffer<'_, f32>,
        dst: &mut GpuBuffer<'_, Quat>,
    ) -> Result<()> {
        self.interpolate_buf(OP_NLERP, a, b, t, dst)
    }
}
