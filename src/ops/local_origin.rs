//! Large coordinates without f32 loss: f64 points through the f32 device, relative to a local
//! origin.
//!
//! Real point clouds carry coordinates like UTM (x ~ 637,000 m, y ~ 5,000,000 m): sent
//! through f32 as they are, a 1 mm grid there lands on 31 mm steps (f32 has 24 bits; 2^19 m
//! needs a step of 6 cm). This path keeps the large part in f64 on the host and gives the
//! device only what f32 holds well. For each block of at most [`BLOCK_POINTS`] points:
//!
//! 1. the host picks an origin o ([`LocalOrigin`]) and computes the offsets d_i = p_i - o in
//!    f64, rounded to f32 (written straight into mapped device memory where there is some);
//! 2. the device applies the linear part L of the transform to the offsets, in f32;
//! 3. the host adds the f64-transformed origin back: p'_i = L d_i + M o.
//!
//! The error is relative to the offsets, not to |p|: per component about
//! `4 eps sum_j |L_kj| |d_j|` for the matrix forms ([`crate::cpu::local_origin::bound`]) and
//! `18 eps |d|` for the rotations ([`crate::cpu::local_origin::rotation_bound`]), where
//! eps = 2^-23 and d is the offset from the block's origin. For a block spanning 200 m (|d| up to 100 m per
//! axis) under a rotation that is below 0.09 mm whatever the coordinates' size; measured below
//! 0.03 mm at x ~ 6.4e5 and y ~ 1e7 (`tests/local_origin.rs`). The translation, however
//! large, is exact to f64.
//!
//! Memory: a call holds, besides the caller's data, two device buffers of one block (and, for
//! the per-point forms, one block of matrices or quaternions), whatever the input's length.
//! `_in_place` forms therefore stream: a reader of large files (PLY, LAS) hands each chunk to
//! [`LocalOriginTransform::apply_in_place`] and never holds a second copy. The `_into` forms
//! write `out` only when the whole call succeeded (through a temporary). Bad input (a bad
//! matrix or quaternion, lengths that differ) is found before anything is written; an
//! `_in_place` call that fails on the device (a timeout, a lost device) after its first block
//! leaves the blocks before it transformed.
//!
//! Under [`LocalOrigin::Auto`] the origin is a robust centre of the block (the per-axis
//! median) and a point beyond the reach of the block's bulk (twice the spread of its central
//! 98 %, see [`block_origin`]) is computed on the host in f64: a stray point far from the others
//! neither widens the block nor loses precision itself. Under any origin, a finite point whose
//! offset, or whose transformed offset, is beyond the f32 range (3.4e38) is computed on the
//! host too instead of coming back infinite. Points with NaN or infinity propagate as in f32
//! (they are ignored when choosing an origin).
//!
//! A transform whose linear part is a signed permutation (a translation, an axis change,
//! both) is applied on the host in f64 instead, exactly: the device could only add rounding.

use crate::affine::check_affine;
use crate::axes::AxisChange;
use crate::context::Gpu;
use crate::error::{check_len, Error, Result};
use crate::ops::affine::{AFFINE, AFFINE_EACH};
use crate::ops::forms::Operation;
use crate::ops::quat::{unit_quat, BAD_QUAT, ROTATE, ROTATE_EACH};
use crate::resident::GpuBuffer;
use glam::{DMat4, DQuat, DVec3, DVec4, Mat4, Quat, Vec3, Vec4};
use std::ops::Range;

/// Most points one block holds; each block gets its own origin under [`LocalOrigin::Auto`].
pub const BLOCK_POINTS: usize = 1 << 16;

/// Where the f64 path puts the local origin of each block.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum LocalOrigin {
    /// A robust centre of each block ([`block_origin`]: the per-axis median), the points
    /// beyond its reach (twice the spread of the central 98 %) transformed on the host in f64:
    /// the error is relative to the spread of the block's bulk, and outliers cost nothing in
    /// precision. Best for spatially coherent data (scan lines, tiles: files as they come).
    #[default]
    Auto,
    /// One origin for every block, e.g. a survey's centre or a LAS file's offset: the error
    /// is relative to the distance from it.
    At(DVec3),
    /// No local origin: the points themselves go through f32 (error relative to |p|, as in
    /// the f32 operations); only the transform's translation stays in f64.
    Zero,
}

/// Most coordinates per axis that [`block_origin`] ranks (an even sample of larger blocks).
const ORIGIN_SAMPLE: usize = 4096;

/// The origin [`LocalOrigin::Auto`] gives the block `points`, and its reach: per axis, the
/// median of the finite points (of an even sample of at most 4,096 of them), and twice the
/// larger distance from it to the 1st and the 99th percentile. A finite point farther from the
/// origin than the reach on any axis is transformed on the host in f64, so that outliers (a
/// stray point at (0, 0, 0) in a UTM survey) neither move the origin nor lose precision.
/// No finite point: the origin is zero.
pub fn block_origin(points: &[DVec3]) -> (DVec3, DVec3) {
    let finite: Vec<DVec3> = {
        let step = points.len().div_ceil(ORIGIN_SAMPLE).max(1);
        points
            .iter()
            .step_by(step)
            .copied()
            .filter(|p| p.is_finite())
            .collect()
    };
    if finite.is_empty() {
        return (DVec3::ZERO, DVec3::INFINITY);
    }
    let n = finite.len();
    let (lo_rank, mid_rank, hi_rank) = (n / 100, (n - 1) / 2, (n - 1) - n / 100);
    let mut axis = vec![0.0f64; n];
    let mut origin = DVec3::ZERO;
    let mut reach = DVec3::ZERO;
    for a in 0..3 {
        for (v, p) in axis.iter_mut().zip(&finite) {
            *v = p[a];
        }
        let mut rank = |r: usize| *axis.select_nth_unstable_by(r, f64::total_cmp).1;
        let mid = rank(mid_rank);
        let (lo, hi) = (rank(lo_rank), rank(hi_rank));
        origin[a] = mid;
        reach[a] = 2.0 * (hi - mid).max(mid - lo);
    }
    (origin, reach)
}

/// The origin of `points` under `origin`, and the reach beyond which a point is transformed
/// on the host (infinite but under [`LocalOrigin::Auto`]).
fn origin_of(origin: LocalOrigin, points: &[DVec3]) -> (DVec3, DVec3) {
    match origin {
        LocalOrigin::At(o) => (o, DVec3::INFINITY),
        LocalOrigin::Zero => (DVec3::ZERO, DVec3::INFINITY),
        LocalOrigin::Auto => block_origin(points),
    }
}

fn check_origin(origin: LocalOrigin) -> Result<()> {
    match origin {
        LocalOrigin::At(o) if !o.is_finite() => Err(Error::invalid(
            "origin",
            None,
            "the local origin has a NaN or infinite component",
        )),
        _ => Ok(()),
    }
}

/// Checks that an f64 matrix is finite and affine and that its linear part fits f32; returns
/// that linear part (no translation) in f32. `argument` and `index` name it in errors.
pub fn linear_f32(m: &DMat4, argument: &str, index: Option<usize>) -> Result<Mat4> {
    if !m.is_finite() {
        return Err(Error::invalid(
            argument,
            index,
            "matrix has a NaN or infinite entry",
        ));
    }
    // The f32 matrix without the translation (which may be beyond f32) but with the bottom
    // row, for the affine check of the f32 operations.
    let f = Mat4::from_cols(
        m.x_axis.as_vec4(),
        m.y_axis.as_vec4(),
        m.z_axis.as_vec4(),
        Vec4::new(0.0, 0.0, 0.0, m.w_axis.w as f32),
    );
    if !f.is_finite() {
        return Err(Error::invalid(
            argument,
            index,
            "the matrix's linear part overflows f32",
        ));
    }
    check_affine(&f, argument, index)?;
    Ok(crate::ops::affine::linear_part(&f))
}

/// M o for an affine M (w = 1).
fn apply_point(m: &DMat4, o: DVec3) -> DVec3 {
    m.transform_point3(o)
}

/// The offsets' device buffers of one block, reused between blocks of the same length.
struct Scratch<'g> {
    src: GpuBuffer<'g, Vec3>,
    dst: GpuBuffer<'g, Vec3>,
    /// Host copies where the buffers are not mapped.
    host: Vec<Vec3>,
}

impl<'g> Scratch<'g> {
    fn new(gpu: &'g Gpu, len: usize) -> Result<Self> {
        Ok(Scratch {
            src: gpu.buffer(len)?,
            dst: gpu.buffer(len)?,
            host: Vec::new(),
        })
    }

    /// Writes the offsets `f(k)` of the block's items into the source buffer.
    fn write(&mut self, f: impl Fn(usize) -> Vec3) -> Result<()> {
        if let Some(s) = self.src.as_mut_slice() {
            for (k, d) in s.iter_mut().enumerate() {
                *d = f(k);
            }
            return Ok(());
        }
        self.host.clear();
        self.host.extend((0..self.src.len()).map(f));
        self.src.write(&self.host)
    }

    /// The device's results of the block.
    fn results(&mut self) -> Result<&[Vec3]> {
        if self.dst.as_slice().is_some() {
            return Ok(self.dst.as_slice().unwrap_or_default());
        }
        self.host.resize(self.dst.len(), Vec3::ZERO);
        self.dst.read_into(&mut self.host)?;
        Ok(&self.host)
    }
}

/// The scratch buffers of a transform: one set for whole blocks and one for the last,
/// shorter block of a call, kept between calls, so that a reader's chunks of any size do not
/// allocate (and zero) new device buffers each time.
#[derive(Default)]
struct ScratchCache<'g> {
    full: Option<Scratch<'g>>,
    tail: Option<Scratch<'g>>,
}

impl<'g> ScratchCache<'g> {
    /// Buffers of exactly `len` items.
    fn get(&mut self, gpu: &'g Gpu, len: usize) -> Result<&mut Scratch<'g>> {
        let slot = if len == BLOCK_POINTS {
            &mut self.full
        } else {
            &mut self.tail
        };
        if let Some(s) = slot.take().filter(|s| s.src.len() == len) {
            return Ok(slot.insert(s));
        }
        Ok(slot.insert(Scratch::new(gpu, len)?))
    }
}

/// Fills a per-item device buffer (matrices, quaternions) for one block, mapped or staged.
pub(crate) fn fill_block<'g, T: bytemuck::Pod>(
    gpu: &'g Gpu,
    buf: &mut Option<GpuBuffer<'g, T>>,
    len: usize,
    f: impl Fn(usize) -> T,
) -> Result<()> {
    if buf.as_ref().is_none_or(|b| b.len() != len) {
        *buf = Some(gpu.buffer(len)?);
    }
    let Some(b) = buf.as_mut() else { return Ok(()) };
    if let Some(s) = b.as_mut_slice() {
        for (k, x) in s.iter_mut().enumerate() {
            *x = f(k);
        }
        return Ok(());
    }
    let host: Vec<T> = (0..len).map(f).collect();
    b.write(&host)
}

/// The device step of one block: offsets in `src`, `L d` (or `R d`) out in `dst`.
type DeviceStep<'s, 'g> =
    dyn FnMut(Range<usize>, &GpuBuffer<'g, Vec3>, &mut GpuBuffer<'g, Vec3>) -> Result<()> + 's;

impl Gpu {
    /// Runs the blocks of a call: origin, offsets, the device step, and `map(i, o)` (the f64
    /// transform of item i applied to the origin) added back. Reads `input`, or `out` itself
    /// when `None`. A finite point whose offset, or whose transformed offset, f32 cannot hold
    /// is computed on the host with `map(i, p)` instead: the f32 device would return infinity.
    fn run_blocks<'g>(
        &'g self,
        input: Option<&[DVec3]>,
        out: &mut [DVec3],
        origin: LocalOrigin,
        scratch: &mut ScratchCache<'g>,
        device: &mut DeviceStep<'_, 'g>,
        map: &dyn Fn(usize, DVec3) -> DVec3,
    ) -> Result<()> {
        let n = out.len();
        let mut start = 0;
        let mut on_host = Vec::new();
        while start < n {
            let end = (start + BLOCK_POINTS).min(n);
            let s = scratch.get(self, end - start)?;
            let points: &[DVec3] = match input {
                Some(p) => &p[start..end],
                None => &out[start..end],
            };
            let (o, reach) = origin_of(origin, points);
            let offset = |k: usize| {
                let d = (points[k] - o).as_vec3();
                // Zero for what the host computes, so that the device sees finite values.
                if d.is_finite() || !points[k].is_finite() {
                    d
                } else {
                    Vec3::ZERO
                }
            };
            s.write(offset)?;
            device(start..end, &s.src, &mut s.dst)?;
            let results = s.results()?;
            on_host.clear();
            for (k, r) in results.iter().enumerate() {
                let p = points[k];
                let far = (p - o).abs().cmpgt(reach).any();
                if p.is_finite() && (far || !(r.is_finite() && (p - o).as_vec3().is_finite())) {
                    on_host.push((k, map(start + k, p)));
                }
            }
            for (k, r) in results.iter().enumerate() {
                out[start + k] = r.as_dvec3() + map(start + k, o);
            }
            for &(k, v) in &on_host {
                out[start + k] = v;
            }
            start = end;
        }
        Ok(())
    }

    /// `run_blocks` into a temporary, copied to `out` only on success.
    fn run_blocks_into<'g>(
        &'g self,
        argument: &'static str,
        input: &[DVec3],
        out: &mut [DVec3],
        device: &mut DeviceStep<'_, 'g>,
        map: &dyn Fn(usize, DVec3) -> DVec3,
    ) -> Result<()> {
        check_len("out", out.len(), argument, input.len())?;
        let mut tmp = crate::mem::output_vec::<DVec3>(input.len())?;
        self.run_blocks(
            Some(input),
            &mut tmp,
            LocalOrigin::Auto,
            &mut ScratchCache::default(),
            device,
            map,
        )?;
        out.copy_from_slice(&tmp);
        Ok(())
    }
}

/// A transform of f64 points by one affine [`DMat4`], set up once (matrix checked, device
/// buffers kept) and applied to any number of chunks: the streaming form of
/// [`Gpu::transform_points_f64_in_place`] for file readers.
pub struct LocalOriginTransform<'g> {
    gpu: &'g Gpu,
    m: DMat4,
    linear: Mat4,
    /// The linear part when it is a signed permutation: applied on the host, exactly.
    exact: Option<AxisChange>,
    origin: LocalOrigin,
    scratch: ScratchCache<'g>,
}

impl<'g> LocalOriginTransform<'g> {
    /// Checks `m` (finite, affine, linear part within f32) and `origin` (finite).
    pub fn new(gpu: &'g Gpu, m: &DMat4, origin: LocalOrigin) -> Result<Self> {
        check_origin(origin)?;
        Ok(LocalOriginTransform {
            gpu,
            m: *m,
            linear: linear_f32(m, "m", None)?,
            exact: AxisChange::from_dmat4(m),
            origin,
            scratch: ScratchCache::default(),
        })
    }

    /// The transform.
    pub fn matrix(&self) -> &DMat4 {
        &self.m
    }

    /// p' = M p for every point, in place, block by block (see the module doc).
    pub fn apply_in_place(&mut self, points: &mut [DVec3]) -> Result<()> {
        if let Some(p) = self.exact {
            let t = self.m.w_axis.truncate();
            points.iter_mut().for_each(|q| *q = p.convert_dvec3(*q) + t);
            return Ok(());
        }
        let (gpu, m, l) = (self.gpu, self.m, self.linear);
        let mut device = |_: Range<usize>, src: &GpuBuffer<'g, Vec3>, dst: &mut GpuBuffer<'g, Vec3>| {
            gpu.transform_vectors_buf(&l, src, dst)
        };
        gpu.run_blocks(
            None,
            points,
            self.origin,
            &mut self.scratch,
            &mut device,
            &|_, o| apply_point(&m, o),
        )
    }

    /// p' = M p for every point into `out` (as long as `points`). On error `out` may be partly
    /// written; see [`Gpu::transform_points_f64_into`] for the form that leaves it unchanged.
    pub fn apply_into(&mut self, points: &[DVec3], out: &mut [DVec3]) -> Result<()> {
        check_len("out", out.len(), "points", points.len())?;
        if let Some(p) = self.exact {
            let t = self.m.w_axis.truncate();
            out.iter_mut()
                .zip(points)
                .for_each(|(o, q)| *o = p.convert_dvec3(*q) + t);
            return Ok(());
        }
        let (gpu, m, l) = (self.gpu, self.m, self.linear);
        let mut device = |_: Range<usize>, src: &GpuBuffer<'g, Vec3>, dst: &mut GpuBuffer<'g, Vec3>| {
            gpu.transform_vectors_buf(&l, src, dst)
        };
        gpu.run_blocks(
            Some(points),
            out,
            self.origin,
            &mut self.scratch,
            &mut device,
            &|_, o| apply_point(&m, o),
        )
    }
}

/// The f32 rotation the device applies for `q` (normalised), and the f64 one the host applies.
fn rotation_pair(q: DQuat, argument: &str, index: Option<usize>) -> Result<(Quat, DQuat)> {
    let v = DVec4::from(q);
    let m = v.abs().max_element();
    if !v.is_finite() || m == 0.0 {
        return Err(Error::invalid(argument, index, BAD_QUAT));
    }
    // Scaled first, so that neither the f32 copy nor the squared length under- or overflows.
    let s = DQuat::from_vec4(v / m);
    Ok((unit_quat(s.as_quat(), argument, index)?, s.normalize()))
}

/// Checks every quaternion of `qs` (named `argument`).
fn check_quats(qs: &[DQuat], argument: &str) -> Result<()> {
    for (i, q) in qs.iter().enumerate() {
        rotation_pair(*q, argument, Some(i))?;
    }
    Ok(())
}

impl Gpu {
    /// p' = M p for f64 points through the f32 device with a local origin per block
    /// ([`LocalOrigin::Auto`]; see the module doc for the bound). `m` must be finite and
    /// affine, with a linear part within the f32 range; its translation may be anything f64
    /// holds.
    pub fn transform_points_f64(&self, m: &DMat4, points: &[DVec3]) -> Result<Vec<DVec3>> {
        let mut out = points.to_vec();
        self.transform_points_f64_in_place(m, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::transform_points_f64`] into `out` (as long as `points`). On error `out` is
    /// unchanged.
    pub fn transform_points_f64_into(&self, m: &DMat4, points: &[DVec3], out: &mut [DVec3]) -> Result<()> {
        check_len("out", out.len(), "points", points.len())?;
        let mut t = LocalOriginTransform::new(self, m, LocalOrigin::Auto)?;
        let mut tmp = crate::mem::output_vec::<DVec3>(points.len())?;
        t.apply_into(points, &mut tmp)?;
        out.copy_from_slice(&tmp);
        Ok(())
    }

    /// [`Gpu::transform_points_f64`] in place, streaming block by block (see the module doc
    /// for what a device failure leaves).
    pub fn transform_points_f64_in_place(&self, m: &DMat4, points: &mut [DVec3]) -> Result<()> {
        self.transform_points_f64_in_place_from(m, points, LocalOrigin::Auto)
    }

    /// [`Gpu::transform_points_f64_in_place`] with the local origin chosen by `origin`.
    pub fn transform_points_f64_in_place_from(
        &self,
        m: &DMat4,
        points: &mut [DVec3],
        origin: LocalOrigin,
    ) -> Result<()> {
        LocalOriginTransform::new(self, m, origin)?.apply_in_place(points)
    }

    /// p'_i = M_i p_i for f64 points and matrices: the device applies each L_i to the offsets,
    /// the host adds M_i o in f64 (per point: f64 work on the host, as much as the transform
    /// itself). Every matrix is checked first; errors name `ms` and the index.
    pub fn transform_points_f64_each(&self, ms: &[DMat4], points: &[DVec3]) -> Result<Vec<DVec3>> {
        let mut out = points.to_vec();
        self.transform_points_f64_each_in_place(ms, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::transform_points_f64_each`] into `out`; on error `out` is unchanged.
    pub fn transform_points_f64_each_into(
        &self,
        ms: &[DMat4],
        points: &[DVec3],
        out: &mut [DVec3],
    ) -> Result<()> {
        self.each_matrices(ms, points.len(), |gpu, device, term| {
            gpu.run_blocks_into("points", points, out, device, term)
        })
    }

    /// [`Gpu::transform_points_f64_each`] in place of `points`.
    pub fn transform_points_f64_each_in_place(&self, ms: &[DMat4], points: &mut [DVec3]) -> Result<()> {
        self.each_matrices(ms, points.len(), |gpu, device, term| {
            gpu.run_blocks(
                None,
                points,
                LocalOrigin::Auto,
                &mut ScratchCache::default(),
                device,
                term,
            )
        })
    }

    /// Checks `ms` and runs `run` with the device step and origin term of the per-point forms.
    fn each_matrices<'g>(
        &'g self,
        ms: &[DMat4],
        n: usize,
        run: impl FnOnce(&'g Gpu, &mut DeviceStep<'_, 'g>, &dyn Fn(usize, DVec3) -> DVec3) -> Result<()>,
    ) -> Result<()> {
        check_len("ms", ms.len(), "points", n)?;
        for (i, m) in ms.iter().enumerate() {
            linear_f32(m, "ms", Some(i))?;
        }
        let mut mats: Option<GpuBuffer<'g, Mat4>> = None;
        let mut device = |r: Range<usize>, src: &GpuBuffer<'g, Vec3>, dst: &mut GpuBuffer<'g, Vec3>| {
            let block = &ms[r];
            fill_block(self, &mut mats, block.len(), |k| {
                linear_f32(&block[k], "ms", None).unwrap_or(Mat4::IDENTITY)
            })?;
            match &mats {
                Some(b) => self.transform_points_each_buf(b, src, dst),
                None => Ok(()),
            }
        };
        run(self, &mut device, &|i, o| apply_point(&ms[i], o))
    }

    /// v' = q v q^-1 for f64 vectors (or points rotated about the origin) with a local origin
    /// per block: the device rotates the offsets, the host adds q o q^-1 in f64. `q` may have
    /// any non-zero length; zero or non-finite `q` is an error.
    pub fn rotate_vectors_f64(&self, q: DQuat, v: &[DVec3]) -> Result<Vec<DVec3>> {
        let mut out = v.to_vec();
        self.rotate_vectors_f64_in_place(q, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::rotate_vectors_f64`] into `out`; on error `out` is unchanged.
    pub fn rotate_vectors_f64_into(&self, q: DQuat, v: &[DVec3], out: &mut [DVec3]) -> Result<()> {
        let (q32, q64) = rotation_pair(q, "q", None)?;
        let mut device = |_: Range<usize>, src: &GpuBuffer<'_, Vec3>, dst: &mut GpuBuffer<'_, Vec3>| {
            self.rotate_vectors_buf(q32, src, dst)
        };
        self.run_blocks_into("v", v, out, &mut device, &|_, o| q64 * o)
    }

    /// [`Gpu::rotate_vectors_f64`] in place of `v`.
    pub fn rotate_vectors_f64_in_place(&self, q: DQuat, v: &mut [DVec3]) -> Result<()> {
        let (q32, q64) = rotation_pair(q, "q", None)?;
        let mut device = |_: Range<usize>, src: &GpuBuffer<'_, Vec3>, dst: &mut GpuBuffer<'_, Vec3>| {
            self.rotate_vectors_buf(q32, src, dst)
        };
        self.run_blocks(
            None,
            v,
            LocalOrigin::Auto,
            &mut ScratchCache::default(),
            &mut device,
            &|_, o| q64 * o,
        )
    }

    /// v'_i = q_i v_i q_i^-1 for f64 vectors, one quaternion each; the host adds q_i o q_i^-1
    /// per point in f64. Errors name `qs` and the index.
    pub fn rotate_vectors_f64_each(&self, qs: &[DQuat], v: &[DVec3]) -> Result<Vec<DVec3>> {
        let mut out = v.to_vec();
        self.rotate_vectors_f64_each_in_place(qs, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::rotate_vectors_f64_each`] into `out`; on error `out` is unchanged.
    pub fn rotate_vectors_f64_each_into(&self, qs: &[DQuat], v: &[DVec3], out: &mut [DVec3]) -> Result<()> {
        self.each_rotation(qs, "qs", None, v.len(), |gpu, device, term| {
            gpu.run_blocks_into("v", v, out, device, term)
        })
    }

    /// [`Gpu::rotate_vectors_f64_each`] in place of `v`.
    pub fn rotate_vectors_f64_each_in_place(&self, qs: &[DQuat], v: &mut [DVec3]) -> Result<()> {
        self.each_rotation(qs, "qs", None, v.len(), |gpu, device, term| {
            gpu.run_blocks(
                None,
                v,
                LocalOrigin::Auto,
                &mut ScratchCache::default(),
                device,
                term,
            )
        })
    }

    /// p'_i = q_i p_i q_i^-1 + t_i for f64 points and translations: the device rotates the
    /// offsets, the host adds q_i o q_i^-1 + t_i in f64. With sensor-frame points (small p_i)
    /// and world poses (large t_i) this keeps millimetres at any t_i. Errors name `rot`,
    /// `trans` and the index.
    pub fn transform_points_rigid_f64_each(
        &self,
        rot: &[DQuat],
        trans: &[DVec3],
        p: &[DVec3],
    ) -> Result<Vec<DVec3>> {
        let mut out = p.to_vec();
        self.transform_points_rigid_f64_each_in_place(rot, trans, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::transform_points_rigid_f64_each`] into `out`; on error `out` is unchanged.
    pub fn transform_points_rigid_f64_each_into(
        &self,
        rot: &[DQuat],
        trans: &[DVec3],
        p: &[DVec3],
        out: &mut [DVec3],
    ) -> Result<()> {
        check_len("trans", trans.len(), "p", p.len())?;
        self.each_rotation(rot, "rot", Some(trans), p.len(), |gpu, device, term| {
            gpu.run_blocks_into("p", p, out, device, term)
        })
    }

    /// [`Gpu::transform_points_rigid_f64_each`] in place of `p`.
    pub fn transform_points_rigid_f64_each_in_place(
        &self,
        rot: &[DQuat],
        trans: &[DVec3],
        p: &mut [DVec3],
    ) -> Result<()> {
        check_len("trans", trans.len(), "p", p.len())?;
        self.each_rotation(rot, "rot", Some(trans), p.len(), |gpu, device, term| {
            gpu.run_blocks(
                None,
                p,
                LocalOrigin::Auto,
                &mut ScratchCache::default(),
                device,
                term,
            )
        })
    }

    /// Checks `qs` (and `trans`) and runs `run` with the device step and origin term of the
    /// per-point rotations.
    fn each_rotation<'g>(
        &'g self,
        qs: &[DQuat],
        argument: &str,
        trans: Option<&[DVec3]>,
        n: usize,
        run: impl FnOnce(&'g Gpu, &mut DeviceStep<'_, 'g>, &dyn Fn(usize, DVec3) -> DVec3) -> Result<()>,
    ) -> Result<()> {
        check_len(argument, qs.len(), if trans.is_some() { "p" } else { "v" }, n)?;
        check_quats(qs, argument)?;
        if let Some(t) = trans {
            if let Some(i) = t.iter().position(|t| !t.is_finite()) {
                return Err(Error::invalid(
                    "trans",
                    Some(i),
                    "translation has a NaN or infinite component",
                ));
            }
        }
        let mut quats: Option<GpuBuffer<'g, Quat>> = None;
        let mut device = |r: Range<usize>, src: &GpuBuffer<'g, Vec3>, dst: &mut GpuBuffer<'g, Vec3>| {
            let block = &qs[r];
            fill_block(self, &mut quats, block.len(), |k| block[k].as_quat())?;
            match &quats {
                Some(b) => self.rotate_vectors_each_buf(b, src, dst),
                None => Ok(()),
            }
        };
        let term = |i: usize, o: DVec3| {
            let q = rotation_pair(qs[i], argument, Some(i)).map_or(DQuat::IDENTITY, |q| q.1);
            let r = q * o;
            trans.map_or(r, |t| r + t[i])
        };
        run(self, &mut device, &term)
    }
}

/// Registry entries of the f64 forms: host orchestration around the kernels they run.
macro_rules! f64_operation {
    ($name:ident: $plain:literal, $kernel:path, [$($s:literal: $t:literal),*]) => {
        /// The operation's entry in the registry.
        pub(crate) const $name: Operation = Operation {
            name: $plain,
            forms: &[$plain, concat!($plain, "_into"), concat!($plain, "_in_place")],
            streams: &[$(($s, $t)),*],
            output: "DVec3",
            kernel: &$kernel,
        };
    };
}

f64_operation!(TRANSFORM_POINTS_F64: "transform_points_f64", AFFINE, ["points": "DVec3"]);
f64_operation!(TRANSFORM_POINTS_F64_EACH: "transform_points_f64_each", AFFINE_EACH, ["ms": "DMat4", "points": "DVec3"]);
f64_operation!(ROTATE_VECTORS_F64: "rotate_vectors_f64", ROTATE, ["v": "DVec3"]);
f64_operation!(ROTATE_VECTORS_F64_EACH: "rotate_vectors_f64_each", ROTATE_EACH, ["qs": "DQuat", "v": "DVec3"]);
f64_operation!(TRANSFORM_POINTS_RIGID_F64_EACH: "transform_points_rigid_f64_each", ROTATE_EACH, ["rot": "DQuat", "trans": "DVec3", "p": "DVec3"]);
