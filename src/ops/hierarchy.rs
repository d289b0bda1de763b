//! Local joint transforms to model space down a [`Skeleton`], for many poses at once:
//! `model[j] = model[parent(j)] * local[j]`, roots keep their local transform.
//!
//! Poses are consecutive: `locals[pose * joints + j]` is joint `j` of a pose, in the caller's
//! joint order, and so is the result. One invocation walks one pose, joints in the skeleton's
//! composition order (parents first); chunks and imports cut whole poses. The fused clip
//! evaluation ([`crate::anim`]) runs the same kernel level by level where that is faster (see
//! `BENCHMARKS.md`).
//!
//! Local matrices must be finite and affine (as [`crate::affine`] requires); TRS locals must be
//! finite with a non-zero rotation (it is normalised). Either is checked on the device in the
//! same pass, and the error names `locals` and the element `pose * joints + j`.

use crate::anim::{Skeleton, Trs};
use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::exec::call::{Constant, Launch};
use crate::exec::spec::{check, constant, input, output, spirv, KernelSpec, Modes};
use crate::ops::forms::forms;
use glam::Mat4;

/// Model-space matrices from local ones (matrices or TRS), walking poses or levels.
pub(crate) const HIERARCHY: KernelSpec = KernelSpec {
    name: "hierarchy",
    spirv: spirv!("hierarchy"),
    bindings: &[
        constant("parents"),
        constant("order"),
        input("src", 64),
        input("trs", 48),
        output("dst", 64),
    ],
    checks: &[
        check(
            "src",
            "local matrix is not affine (bottom row not (0, 0, 0, 1)) or not finite",
        ),
        check(
            "trs",
            "local transform has a NaN or infinite component or a zero rotation",
        ),
    ],
    wide_items: 1,
    params: std::mem::size_of::<HierarchyParams>(),
};

/// Push parameters of [`HIERARCHY`].
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct HierarchyParams {
    pub(crate) joints: u32,
    /// The level `order[level_begin .. level_end]` of the level scheme.
    pub(crate) level_begin: u32,
    pub(crate) level_end: u32,
}

/// How the hierarchy is parallelised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scheme {
    /// One invocation per pose, walking its joints.
    Walk,
    /// One invocation per (pose, joint of one depth level); one dispatch per level.
    Level,
}

/// What the locals are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Locals {
    /// Matrices from the caller, checked.
    Matrices,
    /// TRS from the caller, checked.
    Trs,
    /// Affine matrices made on the device (sampled poses): read without checks.
    Sampled,
}

/// Modes of [`HIERARCHY`].
pub(crate) struct HierarchyModes {
    pub(crate) scheme: Scheme,
    pub(crate) locals: Locals,
}

impl Modes for HierarchyModes {
    fn values(&self) -> [u32; 4] {
        let locals = match self.locals {
            Locals::Matrices => 0,
            Locals::Trs => 1,
            Locals::Sampled => 2,
        };
        [(self.scheme == Scheme::Level).into(), locals, 0, 0]
    }
}

/// The skeleton's tables as the kernel's constants.
fn tables(s: &Skeleton) -> Vec<Constant<'_>> {
    vec![
        Constant::host(
            const { HIERARCHY.binding("parents") },
            bytemuck::cast_slice(s.table()),
        ),
        Constant::host(
            const { HIERARCHY.binding("order") },
            bytemuck::cast_slice(s.order()),
        ),
    ]
}

fn walk_launch<'a>(skeleton: &'a Skeleton, trs: bool) -> Launch<'a> {
    let joints = skeleton.len() as u32;
    Launch {
        constants: tables(skeleton),
        // One invocation walks a whole pose.
        unit: joints,
        ..Launch::plain()
            .params(&HierarchyParams {
                joints,
                level_begin: 0,
                level_end: 0,
            })
            .modes(HierarchyModes {
                scheme: Scheme::Walk,
                locals: if trs { Locals::Trs } else { Locals::Matrices },
            })
    }
}

fn matrices_launch<'a>(_: &Gpu, skeleton: &'a Skeleton) -> Result<Launch<'a>> {
    Ok(walk_launch(skeleton, false))
}

fn trs_launch<'a>(_: &Gpu, skeleton: &'a Skeleton) -> Result<Launch<'a>> {
    Ok(walk_launch(skeleton, true))
}

/// Fails unless `len` locals are whole poses of `joints` joints; returns `len`.
pub(crate) fn check_poses(argument: &str, len: usize, joints: usize) -> Result<usize> {
    if joints == 0 && len > 0 {
        return Err(Error::invalid(
            argument,
            Some(0),
            "the skeleton has no joints, so there are no poses to hold",
        ));
    }
    if joints > 0 && len % joints != 0 {
        return Err(Error::invalid(
            argument,
            None,
            format!(
                "has {len} elements, not whole poses of the skeleton's {joints} joints ({} left over)",
                len % joints
            ),
        ));
    }
    Ok(len)
}

/// The length check of the forms: whole poses.
fn pose_lengths(launch: &Launch<'_>, lens: &[(&'static str, usize)]) -> Result<usize> {
    let params: HierarchyParams = bytemuck::pod_read_unaligned(&launch.params.bytes()[..12]);
    check_poses(lens[0].0, lens[0].1, params.joints as usize)
}

forms! {
    /// Model-space matrices of many poses: `out[p * joints + j] = out[p * joints + parent(j)] *
    /// locals[p * joints + j]`, roots `locals[..]` as they are, joints in the skeleton's (the
    /// caller's) order. `locals.len()` must be a multiple of `skeleton.len()`; every local must
    /// be finite and affine (the error names `locals` and the element).
    inout LOCAL_TO_MODEL: local_to_model, local_to_model_into, local_to_model_in_place, local_to_model_buf;
    kernel HIERARCHY, launch matrices_launch(skeleton: &Skeleton);
    [] [locals: Mat4 => "src"] [] -> "dst"; validate pose_lengths
}

forms! {
    /// [`Gpu::local_to_model`] from translation, rotation and scale (`T * R * S` per joint,
    /// rotations normalised; built on the device in the same pass).
    map LOCAL_TO_MODEL_TRS: local_to_model_trs, local_to_model_trs_into, local_to_model_trs_buf;
    kernel HIERARCHY, launch trs_launch(skeleton: &Skeleton);
    [locals: Trs => "trs"] () -> Mat4 => "dst"; validate pose_lengths
}
