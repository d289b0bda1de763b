//! Fused clip evaluation: for every instance time, sample each joint's translation, rotation
//! and scale, compose them down the skeleton, multiply by the inverse bind matrices and skin
//! the mesh, in one submission, with every intermediate resident on the device.
//!
//! The clip ([`GpuClip`]) and the skeleton, skin and mesh ([`GpuSkin`]) are uploaded once; a
//! call writes its times into memory the `GpuSkin` keeps, runs sampling, hierarchy, skinning
//! matrices and skinning as one command sequence, and allocates nothing once that memory has
//! grown to the call's instance count. Instance `c` is at `times[c]`: results are
//! `[c * vertices + v]` (or `[c * joints + j]` for matrices). Times are seconds on the clip's
//! time line; with [`Extrapolation::Clamp`] (glTF's rule) times outside the keys hold the first
//! or last key of each channel, with [`Extrapolation::Loop`] they wrap over the clip's
//! `start .. end`.

use crate::anim::SkinMethod;
use crate::context::Gpu;
use crate::error::{check_len, Error, Result};
use crate::ops::clip_plan::PALETTE;
use crate::ops::clip_sequence::{Sink, Stage};
use crate::ops::forms::Operation;
use crate::ops::hierarchy::HIERARCHY;
use crate::ops::skin::SKIN;
use crate::resident::{GpuBuffer, GpuClip, GpuSkin};
use crate::tracks::Extrapolation;
use glam::{Mat4, Vec3};

/// How the hierarchy of many poses is parallelised on the device.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum HierarchyScheme {
    /// Chosen by shape (see `BENCHMARKS.md` for the measurements behind it).
    #[default]
    Auto,
    /// One invocation per instance walks its joints, parents first.
    Walk,
    /// One dispatch per depth level, one invocation per (instance, joint of the level).
    Level,
}

/// Options of clip evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ClipOptions {
    /// Linear or dual-quaternion skinning.
    pub method: SkinMethod,
    /// Clamp (glTF) or loop times outside the clip.
    pub extrapolation: Extrapolation,
    /// How the hierarchy is parallelised.
    pub hierarchy: HierarchyScheme,
}

/// The registry entries of clip evaluation; its forms are written out here, since they run a
/// sequence of kernels rather than one (the entry names the last).
pub(crate) const EVALUATE_CLIP: Operation = Operation {
    name: "evaluate_clip",
    forms: &["evaluate_clip", "evaluate_clip_into", "evaluate_clip_buf"],
    streams: &[],
    output: "Vec3",
    kernel: &SKIN,
};

/// See [`EVALUATE_CLIP`].
pub(crate) const EVALUATE_CLIP_WITH_NORMALS: Operation = Operation {
    name: "evaluate_clip_with_normals",
    forms: &[
        "evaluate_clip_with_normals",
        "evaluate_clip_with_normals_into",
        "evaluate_clip_with_normals_buf",
    ],
    streams: &[],
    output: "(Vec3, Vec3)",
    kernel: &SKIN,
};

/// See [`EVALUATE_CLIP`].
pub(crate) const EVALUATE_CLIP_JOINTS: Operation = Operation {
    name: "evaluate_clip_joints",
    forms: &[
        "evaluate_clip_joints",
        "evaluate_clip_joints_into",
        "evaluate_clip_joints_buf",
    ],
    streams: &[],
    output: "Mat4",
    kernel: &PALETTE,
};

/// See [`EVALUATE_CLIP`].
pub(crate) const EVALUATE_CLIP_MODEL: Operation = Operation {
    name: "evaluate_clip_model",
    forms: &[
        "evaluate_clip_model",
        "evaluate_clip_model_into",
        "evaluate_clip_model_buf",
    ],
    streams: &[],
    output: "Mat4",
    kernel: &HIERARCHY,
};

/// Times on the clip's time line: as given (clamped per channel by the sampler), or wrapped
/// into `start .. end` for `Loop`.
pub(crate) fn map_times(times: &[f32], start: f32, end: f32, ext: Extrapolation) -> Vec<f32> {
    let period = end - start;
    match ext {
        Extrapolation::Clamp => times.to_vec(),
        // A clip of no length (or one key) is its first pose at every time.
        Extrapolation::Loop if period.is_nan() || period <= 0.0 => vec![start; times.len()],
        Extrapolation::Loop => times
            .iter()
            .map(|&t| {
                if t >= start && t < end {
                    return t;
                }
                let m = (t - start).rem_euclid(period);
                let m = if m >= 0.0 && m < period { m } else { 0.0 };
                let mapped = start + m;
                if mapped < end {
                    mapped
                } else {
                    start
                }
            })
            .collect(),
    }
}

/// The length every output of a call must have: instances times vertices, joints or nodes.
fn result_len(times: &[f32], per: usize) -> Result<usize> {
    times
        .len()
        .checked_mul(per)
        .ok_or_else(|| Error::invalid("times", None, "instances x vertices overflows"))
}

fn owned<T: bytemuck::Pod>(gpu: &Gpu, name: &'static str, b: &GpuBuffer<'_, T>) -> Result<()> {
    if !std::ptr::eq(b.gpu(), gpu) {
        return Err(Error::invalid(name, None, "buffer belongs to another Gpu"));
    }
    Ok(())
}

/// Writes the three forms of an evaluation with one output: `plain` (a new `Vec`), `into` (the
/// caller's slice, unchanged on error) and `buf` (a device buffer). `$per` is the number of
/// results per instance, `$host` and `$device` make the [`Sink`].
macro_rules! clip_forms {
    (
        $(#[$doc:meta])*
        $plain:ident, $into:ident, $buf:ident -> $t:ty;
        stage $stage:expr, per $per:expr, counted as $what:literal, sinks $host:path, $device:path
    ) => {
        impl Gpu {
            $(#[$doc])*
            pub fn $plain(&self, clip: &GpuClip<'_>, skin: &GpuSkin<'_>, times: &[f32], opts: ClipOptions) -> Result<Vec<$t>> {
                let mut out = crate::mem::output_vec(result_len(times, $per(skin))?)?;
                self.$into(clip, skin, times, opts, &mut out)?;
                Ok(out)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] into `out` (", $what, " long); unchanged on error.")]
            pub fn $into(&self, clip: &GpuClip<'_>, skin: &GpuSkin<'_>, times: &[f32], opts: ClipOptions, out: &mut [$t]) -> Result<()> {
                check_len("out", out.len(), $what, result_len(times, $per(skin))?)?;
                let stage = $stage;
                self.atomically(skin, stage, times.len(), out, |o| {
                    self.run_clip(clip, skin, times, opts, stage, $host(o))
                })
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] into a device buffer of this `Gpu` (", $what, " long), for a renderer: nothing goes through the host but the times.")]
            pub fn $buf(&self, clip: &GpuClip<'_>, skin: &GpuSkin<'_>, times: &[f32], opts: ClipOptions, dst: &mut GpuBuffer<'_, $t>) -> Result<()> {
                owned(self, "dst", dst)?;
                check_len("dst", dst.len(), $what, result_len(times, $per(skin))?)?;
                self.settle_after_timeout();
                self.run_clip(clip, skin, times, opts, $stage, $device(dst.raw()))?;
                self.invalidate(dst.raw())
            }
        }
    };
}

const POSITIONS: Stage = Stage::Vertices {
    positions: true,
    normals: false,
};

const BOTH: Stage = Stage::Vertices {
    positions: true,
    normals: true,
};

clip_forms! {
    /// Skinned positions of every instance: `out[c * vertices + v]` is vertex `v` of the mesh
    /// posed by `clip` at `times[c]` (see the module doc). Per-frame calls upload nothing but
    /// the times.
    evaluate_clip, evaluate_clip_into, evaluate_clip_buf -> Vec3;
    stage POSITIONS, per |s: &GpuSkin<'_>| s.vertices, counted as "instances x vertices",
    sinks Sink::host_positions, Sink::device_positions
}

clip_forms! {
    /// Skinning matrices of every instance: `out[c * joints + k]` = model matrix of skin joint
    /// `k` times its inverse bind matrix (what a vertex shader skins with). With
    /// dual-quaternion `opts.method`, a matrix that is not rigid (up to uniform scale) is an
    /// error naming `times` and the instance.
    evaluate_clip_joints, evaluate_clip_joints_into, evaluate_clip_joints_buf -> Mat4;
    stage Stage::Joints, per |s: &GpuSkin<'_>| s.joints, counted as "instances x joints",
    sinks Sink::host_mats, Sink::device_mats
}

clip_forms! {
    /// Model-space matrices of every skeleton joint of every instance, `out[c * nodes + j]`
    /// in the skeleton's order (for attachments, bounds and picking).
    evaluate_clip_model, evaluate_clip_model_into, evaluate_clip_model_buf -> Mat4;
    stage Stage::Model, per |s: &GpuSkin<'_>| s.skeleton.len(), counted as "instances x nodes",
    sinks Sink::host_mats, Sink::device_mats
}

impl Gpu {
    /// Skinned positions and normals in one pass (normals renormalised); the mesh must have
    /// normals (`skin`).
    pub fn evaluate_clip_with_normals(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<(Vec<Vec3>, Vec<Vec3>)> {
        let n = result_len(times, skin.vertices)?;
        let (mut p, mut q) = (crate::mem::output_vec(n)?, crate::mem::output_vec(n)?);
        self.evaluate_clip_with_normals_into(clip, skin, times, opts, &mut p, &mut q)?;
        Ok((p, q))
    }

    /// [`Gpu::evaluate_clip_with_normals`] into `positions` and `normals`; unchanged on error.
    pub fn evaluate_clip_with_normals_into(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        positions: &mut [Vec3],
        normals: &mut [Vec3],
    ) -> Result<()> {
        let n = result_len(times, skin.vertices)?;
        check_len("positions", positions.len(), "instances x vertices", n)?;
        check_len("normals", normals.len(), "instances x vertices", n)?;
        if self.clip_batch(skin, BOTH, false, times.len()) >= times.len() {
            return self.run_clip(
                clip,
                skin,
                times,
                opts,
                BOTH,
                Sink::host_vertices(positions, normals),
            );
        }
        let (mut p, mut q) = (
            crate::mem::output_vec::<Vec3>(n)?,
            crate::mem::output_vec::<Vec3>(n)?,
        );
        self.run_clip(clip, skin, times, opts, BOTH, Sink::host_vertices(&mut p, &mut q))?;
        positions.copy_from_slice(&p);
        normals.copy_from_slice(&q);
        Ok(())
    }

    /// [`Gpu::evaluate_clip_with_normals`] into device buffers.
    pub fn evaluate_clip_with_normals_buf(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        positions: &mut GpuBuffer<'_, Vec3>,
        normals: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        owned(self, "positions", positions)?;
        owned(self, "normals", normals)?;
        let n = result_len(times, skin.vertices)?;
        check_len("positions", positions.len(), "instances x vertices", n)?;
        check_len("normals", normals.len(), "instances x vertices", n)?;
        self.settle_after_timeout();
        self.run_clip(
            clip,
            skin,
            times,
            opts,
            BOTH,
            Sink::device_vertices(positions.raw(), normals.raw()),
        )?;
        self.invalidate(positions.raw())?;
        self.invalidate(normals.raw())
    }

    /// Runs `f` so that `out` is unchanged when the call fails: a call of one batch writes
    /// `out` only after it succeeded; one of several batches writes a temporary copy first.
    fn atomically<T: bytemuck::Pod>(
        &self,
        skin: &GpuSkin<'_>,
        stage: Stage,
        instances: usize,
        out: &mut [T],
        f: impl FnOnce(&mut [T]) -> Result<()>,
    ) -> Result<()> {
        if self.clip_batch(skin, stage, false, instances) >= instances {
            return f(out);
        }
        let mut tmp = crate::mem::output_vec::<T>(out.len())?;
        f(&mut tmp)?;
        out.copy_from_slice(&tmp);
        Ok(())
    }
}
