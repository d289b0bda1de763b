//! Skinning on the device: bind-pose vertices with up to four joint influences each, moved by
//! their joints' matrices, for many instances (poses) in one call.
//!
//! `joint_matrices[instance * joints + j]` is skin joint `j` of an instance (the skinning
//! matrix: joint model matrix times inverse bind matrix), `joints = joint_matrices.len() /
//! opts.instances`; the result is `[instance * vertices + v]`. Weights are divided by their
//! sum; a vertex whose weights are all zero keeps its bind position. See [`SkinMethod`] for
//! linear and dual-quaternion blending.
//!
//! Errors ([`Error::InvalidInput`]): lengths that differ from `bind_positions` (or
//! `bind_normals`); `joint_matrices` not whole instances, or a matrix that is not finite and
//! affine (for dual quaternions: not a rotation, a uniform scale and a translation), named by
//! its index (checked on the host: there are few); a joint index past the skin's joints
//! (`joint_indices`) or a negative or non-finite weight (`weights`), named by the vertex and
//! checked on the device in the same pass.
//!
//! The joint palette is bound whole; the per-vertex data are bound whole too where they fit,
//! and otherwise streamed with the chunks, so a mesh of any size runs within the memory budget.

use crate::affine::check_affine;
use crate::anim::skin::check_rigid;
use crate::anim::{JointIndices, SkinMethod, SkinOptions};
use crate::context::options::ShaderVariant;
use crate::context::Gpu;
use crate::error::{check_len, Error, Result};
use crate::exec::call::{Constant, Launch};
use crate::exec::spec::{check, constant, output, spirv, uniform, KernelSpec, Modes};
use crate::mem::DeviceBuffer;
use crate::ops::forms::forms;
use crate::resident::{GpuBuffer, GpuSkin};
use glam::{Mat4, Vec3, Vec4};

/// Skinning of positions and/or normals.
pub(crate) const SKIN: KernelSpec = KernelSpec {
    name: "skin",
    spirv: spirv!("skin"),
    bindings: &[
        constant("bind_positions"),
        constant("bind_normals"),
        constant("joint_indices"),
        constant("weights"),
        constant("joint_matrices"),
        output("dst", 12),
        output("dst_normals", 12),
        uniform("joint_palette"),
    ],
    checks: &[
        check("joint_indices", "a joint index is past the skin's joints"),
        check("weights", "a weight is negative or not finite"),
    ],
    wide_items: 4,
    params: std::mem::size_of::<SkinParams>(),
};

/// Push parameters of [`SKIN`].
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct SkinParams {
    pub(crate) vertices: u32,
    pub(crate) joints: u32,
    /// Item of the call at item 0 of the chunk.
    pub(crate) q0: u32,
    /// The instance whose matrices start the bound palette.
    pub(crate) c_first: u32,
    /// Output item of the dispatch's item 0 (a multiple of 4 on the wide variant).
    pub(crate) out0: u32,
}

/// Modes of [`SKIN`].
pub(crate) struct SkinModes {
    pub(crate) method: SkinMethod,
    pub(crate) u8_indices: bool,
    pub(crate) positions: bool,
    pub(crate) normals: bool,
    /// The palette is bound as the uniform `joint_palette` (wide variant only).
    pub(crate) uniform_palette: bool,
    /// Every quad of items is four consecutive vertices (vertices % 4 == 0, quads start at
    /// multiples of 4).
    pub(crate) aligned: bool,
    /// The vertex data are streamed with the chunks (see [`vertex_constants`]).
    pub(crate) streamed: bool,
}

impl Modes for SkinModes {
    fn values(&self) -> [u32; 4] {
        [
            (self.method == SkinMethod::DualQuaternion).into(),
            self.u8_indices.into(),
            u32::from(self.positions) | (u32::from(self.normals) << 1),
            u32::from(self.uniform_palette)
                | (u32::from(self.aligned) << 1)
                | (u32::from(self.streamed) << 2),
        ]
    }
}

/// Joints per instance of `joint_matrices`, after checking every matrix; the host side of
/// every skinning call.
pub(crate) fn joints_per_instance(joint_matrices: &[Mat4], opts: SkinOptions) -> Result<usize> {
    if opts.instances == 0 {
        return Err(Error::invalid("opts.instances", None, "must be at least 1"));
    }
    if joint_matrices.len() % opts.instances != 0 {
        return Err(Error::invalid(
            "joint_matrices",
            None,
            format!(
                "has {} matrices, not {} whole instances",
                joint_matrices.len(),
                opts.instances
            ),
        ));
    }
    for (i, m) in joint_matrices.iter().enumerate() {
        match opts.method {
            SkinMethod::Linear => check_affine(m, "joint_matrices", Some(i))?,
            SkinMethod::DualQuaternion => check_rigid(m, "joint_matrices", Some(i))?,
        }
    }
    Ok(joint_matrices.len() / opts.instances)
}

/// Whether a palette of `bytes` is read through a uniform buffer: on the wide variant (CPU
/// devices, where gathers from storage buffers are slow) when it fits one.
pub(crate) fn palette_is_uniform(gpu: &Gpu, bytes: u64) -> bool {
    gpu.pipelines().variant() == ShaderVariant::Wide && bytes > 0 && bytes <= gpu.limits().max_uniform_bytes
}

/// The per-vertex data of a skinning call as constants: bound whole where each array fits one
/// storage binding and (for host data, uploaded for the call) all of them fit half the memory
/// budget; otherwise streamed with the chunks, each chunk binding only the elements its items
/// read (instance after instance), so that a mesh of any size runs within the budget.
/// `arrays` are `(binding, data, bytes per vertex)`; returns the constants and whether they
/// are streamed.
fn vertex_constants<'a>(
    gpu: &Gpu,
    vertices: usize,
    arrays: [(u32, VertexData<'a>, usize); 3],
) -> (Vec<Constant<'a>>, bool) {
    let limits = gpu.limits();
    let too_wide = arrays
        .iter()
        .any(|(_, _, stride)| (vertices as u64).saturating_mul(*stride as u64) > limits.max_binding_bytes);
    let host_bytes: u64 = arrays
        .iter()
        .filter(|(_, d, _)| matches!(d, VertexData::Host(_)))
        .map(|(_, _, stride)| (vertices as u64).saturating_mul(*stride as u64))
        .sum();
    let copies = if gpu.memory().direct() { 1 } else { 2 };
    let streamed = too_wide || host_bytes.saturating_mul(copies) > gpu.options().memory_budget / 2;
    let constants = arrays
        .into_iter()
        .map(|(binding, data, stride)| {
            let c = match data {
                VertexData::Host(bytes) => Constant::host(binding, bytes),
                VertexData::Resident(buffer, bytes) => Constant::resident(binding, buffer, bytes),
            };
            if streamed {
                c.repeating(vertices, stride)
            } else {
                c
            }
        })
        .collect();
    (constants, streamed)
}

/// One per-vertex array of a skinning call: host bytes, or a device buffer and the bytes of
/// it that hold the array.
enum VertexData<'a> {
    Host(&'a [u8]),
    Resident(&'a DeviceBuffer, u64),
}

/// Lengths, joint count and item count of a skinning call over `vertices` vertices.
pub(crate) fn skin_shape(
    first: &'static str,
    vertices: usize,
    joint_indices: JointIndices<'_>,
    weights: &[Vec4],
    joint_matrices: &[Mat4],
    opts: SkinOptions,
) -> Result<(usize, usize)> {
    check_len("joint_indices", joint_indices.len(), first, vertices)?;
    check_len("weights", weights.len(), first, vertices)?;
    let joints = joints_per_instance(joint_matrices, opts)?;
    if joints == 0 && vertices > 0 {
        return Err(Error::invalid(
            "joint_indices",
            Some(0),
            "joint index 0 is past the skin's 0 joints",
        ));
    }
    let items = vertices
        .checked_mul(opts.instances)
        .filter(|n| u32::try_from(*n).is_ok())
        .ok_or_else(|| Error::invalid("opts.instances", None, "instances x vertices exceeds u32::MAX"))?;
    if u32::try_from(joint_matrices.len()).is_err() {
        return Err(Error::invalid(
            "joint_matrices",
            None,
            "more than u32::MAX matrices",
        ));
    }
    Ok((joints, items))
}

fn launch<'a>(
    gpu: &Gpu,
    vertex_data: (&'static str, &'a [Vec3]),
    joint_indices: JointIndices<'a>,
    weights: &'a [Vec4],
    joint_matrices: &'a [Mat4],
    opts: SkinOptions,
    normals: bool,
) -> Result<Launch<'a>> {
    let (name, data) = vertex_data;
    let (joints, items) = skin_shape(name, data.len(), joint_indices, weights, joint_matrices, opts)?;
    let params = SkinParams {
        vertices: data.len() as u32,
        joints: joints as u32,
        q0: 0,
        c_first: 0,
        out0: 0,
    };
    let uniform_palette = palette_is_uniform(gpu, std::mem::size_of_val(joint_matrices) as u64);
    let palette_binding = if uniform_palette {
        const { SKIN.binding("joint_palette") }
    } else {
        const { SKIN.binding("joint_matrices") }
    };
    let hook = move |start: usize, p: &mut [u8]| {
        let chunk = SkinParams {
            q0: start as u32,
            ..params
        };
        let bytes = bytemuck::bytes_of(&chunk);
        p[..bytes.len()].copy_from_slice(bytes);
    };
    let vertex_binding = if normals {
        const { SKIN.binding("bind_normals") }
    } else {
        const { SKIN.binding("bind_positions") }
    };
    let index_bytes = joint_indices.bytes();
    let (mut constants, streamed) = vertex_constants(
        gpu,
        data.len(),
        [
            (vertex_binding, VertexData::Host(bytemuck::cast_slice(data)), 12),
            (
                const { SKIN.binding("joint_indices") },
                VertexData::Host(index_bytes),
                if joint_indices.is_u8() { 4 } else { 8 },
            ),
            (
                const { SKIN.binding("weights") },
                VertexData::Host(bytemuck::cast_slice(weights)),
                16,
            ),
        ],
    );
    constants.push(Constant::host(
        palette_binding,
        bytemuck::cast_slice(joint_matrices),
    ));
    Ok(Launch {
        constants,
        per_chunk: Some(Box::new(hook)),
        items: Some(items),
        ..Launch::plain().params(&params).modes(SkinModes {
            method: opts.method,
            u8_indices: joint_indices.is_u8(),
            positions: !normals,
            normals,
            uniform_palette,
            aligned: data.len() % 4 == 0,
            streamed,
        })
    })
}

fn points_launch<'a>(
    gpu: &Gpu,
    bind_positions: &'a [Vec3],
    joint_indices: JointIndices<'a>,
    weights: &'a [Vec4],
    joint_matrices: &'a [Mat4],
    opts: SkinOptions,
) -> Result<Launch<'a>> {
    launch(
        gpu,
        ("bind_positions", bind_positions),
        joint_indices,
        weights,
        joint_matrices,
        opts,
        false,
    )
}

fn normals_launch<'a>(
    gpu: &Gpu,
    bind_normals: &'a [Vec3],
    joint_indices: JointIndices<'a>,
    weights: &'a [Vec4],
    joint_matrices: &'a [Mat4],
    opts: SkinOptions,
) -> Result<Launch<'a>> {
    launch(
        gpu,
        ("bind_normals", bind_normals),
        joint_indices,
        weights,
        joint_matrices,
        opts,
        true,
    )
}

fn uploaded_launch<'a>(
    gpu: &Gpu,
    skin: &'a GpuSkin<'_>,
    joint_matrices: &'a GpuBuffer<'_, Mat4>,
    opts: SkinOptions,
) -> Result<Launch<'a>> {
    for (name, g) in [("skin", skin.gpu()), ("joint_matrices", joint_matrices.gpu())] {
        if !std::ptr::eq(g, gpu) {
            return Err(Error::invalid(name, None, "belongs to another Gpu"));
        }
    }
    // The few matrices are checked on the host, as for host slices.
    let joints = joints_per_instance(&joint_matrices.read()?, opts)?;
    if joints != skin.joints && skin.vertices > 0 {
        return Err(Error::invalid(
            "joint_matrices",
            None,
            format!(
                "holds {joints} matrices per instance but the skin has {} joints",
                skin.joints
            ),
        ));
    }
    let v = skin.vertices;
    let items = v
        .checked_mul(opts.instances)
        .filter(|n| u32::try_from(*n).is_ok())
        .ok_or_else(|| Error::invalid("opts.instances", None, "instances x vertices exceeds u32::MAX"))?;
    let params = SkinParams {
        vertices: v as u32,
        joints: joints as u32,
        q0: 0,
        c_first: 0,
        out0: 0,
    };
    let hook = move |start: usize, p: &mut [u8]| {
        let chunk = SkinParams {
            q0: start as u32,
            ..params
        };
        let bytes = bytemuck::bytes_of(&chunk);
        p[..bytes.len()].copy_from_slice(bytes);
    };
    let palette_bytes = 64 * joint_matrices.len() as u64;
    let uniform_palette = palette_is_uniform(gpu, palette_bytes);
    let palette_binding = if uniform_palette {
        const { SKIN.binding("joint_palette") }
    } else {
        const { SKIN.binding("joint_matrices") }
    };
    let padded = v.next_multiple_of(4) as u64;
    let index_stride = if skin.u8_indices { 4 } else { 8 };
    let (mut constants, streamed) = vertex_constants(
        gpu,
        v,
        [
            (
                const { SKIN.binding("bind_positions") },
                VertexData::Resident(skin.positions.raw(), 12 * padded),
                12,
            ),
            (
                const { SKIN.binding("joint_indices") },
                VertexData::Resident(skin.joint_indices.raw(), 4 * skin.joint_indices.len() as u64),
                index_stride,
            ),
            (
                const { SKIN.binding("weights") },
                VertexData::Resident(skin.weights.raw(), 16 * padded),
                16,
            ),
        ],
    );
    constants.push(Constant::resident(
        palette_binding,
        joint_matrices.raw(),
        palette_bytes,
    ));
    Ok(Launch {
        constants,
        per_chunk: Some(Box::new(hook)),
        items: Some(items),
        ..Launch::plain().params(&params).modes(SkinModes {
            method: opts.method,
            u8_indices: skin.u8_indices,
            positions: true,
            normals: false,
            uniform_palette,
            aligned: v % 4 == 0,
            streamed,
        })
    })
}

forms! {
    /// Skins bind-pose positions: `out[c * vertices + v]` is vertex `v` moved by instance
    /// `c`'s joint matrices, blended as `opts.method` says (see the module doc). glTF's
    /// `sum_j w_j * jointMatrix_j * v`, with `jointMatrix = jointModel * inverseBind`.
    generate SKIN_POINTS: skin_points, skin_points_into, skin_points_buf;
    kernel SKIN, launch points_launch(bind_positions: &[Vec3], joint_indices: JointIndices<'_>, weights: &[Vec4], joint_matrices: &[Mat4], opts: SkinOptions);
    -> Vec3 => "dst", counted as "instances x vertices"
}

forms! {
    /// [`Gpu::skin_points`] of a mesh uploaded with [`Gpu::upload_skin`], with joint matrices
    /// already on the device (e.g. from [`Gpu::evaluate_clip_joints_buf`] or a renderer): only
    /// the result moves. The matrices are read back and checked as for host slices (they are
    /// few); the mesh was checked when uploaded.
    generate SKIN_UPLOADED_POINTS: skin_uploaded_points, skin_uploaded_points_into, skin_uploaded_points_buf;
    kernel SKIN, launch uploaded_launch(skin: &GpuSkin<'_>, joint_matrices: &GpuBuffer<'_, Mat4>, opts: SkinOptions);
    -> Vec3 => "dst", counted as "instances x vertices"
}

forms! {
    /// Skins bind-pose normals like [`Gpu::skin_points`]: by the inverse transpose of the
    /// blended matrix (linear) or the blended rotation (dual quaternions), renormalised.
    generate SKIN_NORMALS: skin_normals, skin_normals_into, skin_normals_buf;
    kernel SKIN, launch normals_launch(bind_normals: &[Vec3], joint_indices: JointIndices<'_>, weights: &[Vec4], joint_matrices: &[Mat4], opts: SkinOptions);
    -> Vec3 => "dst_normals", counted as "instances x vertices"
}
