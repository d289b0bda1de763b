//! The dispatches of one batch of a clip evaluation: sampling, the hierarchy by walk or by
//! levels, skinning matrices, and skinning in groups of instances whose palette fits one
//! uniform binding (or, for a mesh larger than one binding, in windows of its vertices copied
//! into scratch); and the kernel that makes the skinning matrices.

use crate::anim::SkinMethod;
use crate::clip::{ClipOptions, HierarchyScheme};
use crate::context::Gpu;
use crate::error::Error;
use crate::exec::call::Repeat;
use crate::exec::plan::{gcd, lcm};
use crate::exec::sequence::{Bound, Command, Dispatch};
use crate::exec::spec::{check, constant, output, spirv, KernelSpec, Modes};
use crate::mem::DeviceBuffer;
use crate::ops::clip_sequence::{vec3_bytes, ClipScratch, Sink, Stage};
use crate::ops::hierarchy::{HierarchyModes, HierarchyParams, Locals, Scheme, HIERARCHY};
use crate::ops::sample::{SampleModes, SampleParams, SAMPLE};
use crate::ops::skin::{palette_is_uniform, SkinModes, SkinParams, SKIN};
use crate::resident::{GpuClip, GpuSkin};
use crate::tracks::{Extrapolation, Interpolation, SampleOptions};
use ash::vk;

/// Skinning matrices from model matrices and inverse bind matrices.
pub(crate) const PALETTE: KernelSpec = KernelSpec {
    name: "palette",
    spirv: spirv!("palette"),
    bindings: &[
        constant("joint_nodes"),
        constant("inverse_bind"),
        constant("model"),
        output("dst", 64),
    ],
    checks: &[check(
        "dst",
        "skinning matrix is not a rotation, a uniform scale and a translation",
    )],
    wide_items: 1,
    params: std::mem::size_of::<PaletteParams>(),
};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PaletteParams {
    joints: u32,
    nodes: u32,
}

struct PaletteModes {
    rigid: bool,
}

impl Modes for PaletteModes {
    fn values(&self) -> [u32; 4] {
        [self.rigid.into(), 0, 0, 0]
    }
}

/// The output bindings of one batch.
pub(crate) struct Outputs<'a> {
    mats: Option<(&'a DeviceBuffer, u64)>,
    positions: Option<(&'a DeviceBuffer, u64)>,
    normals: Option<(&'a DeviceBuffer, u64)>,
}

impl<'a> Outputs<'a> {
    /// Where batch `c0..` of `stage` writes: the caller's device buffers, or the scratch
    /// buffers read back afterwards.
    pub(crate) fn of(
        sink: &Sink<'a>,
        s: &'a ClipScratch<'_>,
        stage: Stage,
        skin: &GpuSkin<'_>,
        c0: usize,
    ) -> Outputs<'a> {
        let at = |b: Option<&'a DeviceBuffer>, per: usize| b.map(|b| (b, (c0 * per) as u64));
        match sink {
            Sink::Device {
                mats,
                positions,
                normals,
            } => {
                let per_mat = if stage == Stage::Model {
                    64 * skin.skeleton.len()
                } else {
                    64 * skin.joints
                };
                Outputs {
                    mats: at(*mats, per_mat),
                    positions: at(*positions, 12 * skin.vertices),
                    normals: at(*normals, 12 * skin.vertices),
                }
            }
            Sink::Host { .. } => Outputs {
                mats: None,
                positions: s.positions.as_ref().map(|b| (b, 0)),
                normals: s.normals.as_ref().map(|b| (b, 0)),
            },
        }
    }
}

/// The dispatches of one batch of `b` instances.
pub(crate) struct Plan {
    b: usize,
    vertices: usize,
    stage: Stage,
    scheme: Scheme,
    method: SkinMethod,
    /// Instances per skinning dispatch and whether their palette is a uniform buffer.
    group: usize,
    uniform: bool,
    /// Items per skinning dispatch where the mesh exceeds one binding: its per-vertex data are
    /// copied into windows of this many items (see [`vertex_window`]).
    window: Option<usize>,
    levels: Vec<(u32, u32)>,
    /// Position of the palette dispatch among the dispatches, where there is one.
    palette_at: Option<usize>,
}

impl Plan {
    pub(crate) fn new(gpu: &Gpu, skin: &GpuSkin<'_>, stage: Stage, opts: ClipOptions, b: usize) -> Plan {
        let s = &skin.skeleton;
        let starts = s.level_starts();
        let levels: Vec<(u32, u32)> = starts.windows(2).map(|w| (w[0], w[1])).collect();
        let scheme = match opts.hierarchy {
            HierarchyScheme::Walk => Scheme::Walk,
            HierarchyScheme::Level => Scheme::Level,
            HierarchyScheme::Auto => auto_scheme(gpu, b, s.len(), levels.len()),
        };
        let k = skin.joints as u64;
        let palette_bytes = 64 * k * b as u64;
        let (group, uniform) = if palette_is_uniform(gpu, palette_bytes) {
            (b, true)
        } else if palette_is_uniform(gpu, 64 * k) {
            // Instances per dispatch whose palette fits one uniform binding, at aligned offsets
            // and whole skinning quads.
            let align = gpu.limits().offset_align;
            let unit = lcm(
                align / gcd(align, 64 * k),
                4 / gcd(4, skin.vertices.max(1) as u64),
            );
            let fit = gpu.limits().max_uniform_bytes / (64 * k) / unit * unit;
            if fit > 0 {
                (fit as usize, true)
            } else {
                (b, false)
            }
        } else {
            (b, false)
        };
        let palette_at = match stage {
            Stage::Model => None,
            _ => Some(1 + if scheme == Scheme::Walk { 1 } else { levels.len() }),
        };
        let window = match stage {
            Stage::Vertices { .. } => vertex_window(gpu, skin),
            _ => None,
        };
        // Windows span at most two instances of so large a mesh: one palette for the batch.
        let (group, uniform) = match window {
            Some(_) => (b, palette_is_uniform(gpu, palette_bytes)),
            None => (group, uniform),
        };
        Plan {
            b,
            vertices: skin.vertices,
            stage,
            scheme,
            method: opts.method,
            group,
            uniform,
            window,
            levels,
            palette_at,
        }
    }

    pub(crate) fn dispatches(&self) -> usize {
        let hierarchy = if self.scheme == Scheme::Walk {
            1
        } else {
            self.levels.len()
        };
        let skin = match (self.stage, self.window) {
            (Stage::Vertices { .. }, Some(w)) => (self.b * self.vertices).div_ceil(w),
            (Stage::Vertices { .. }, None) => self.b.div_ceil(self.group.max(1)),
            _ => 0,
        };
        1 + hierarchy + usize::from(self.palette_at.is_some()) + skin
    }

    pub(crate) fn describe(
        &self,
        dispatch: usize,
        check: usize,
        c0: usize,
        index: usize,
        joints: usize,
    ) -> Error {
        if Some(dispatch) == self.palette_at {
            let (c, k) = (c0 + index / joints.max(1), index % joints.max(1));
            return Error::invalid(
                "times",
                Some(c),
                format!(
                    "at this time the skinning matrix of skin joint {k} is not a rotation, a uniform \
                     scale and a translation: dual-quaternion skinning cannot follow it; use SkinMethod::Linear"
                ),
            );
        }
        // The mesh and the clip were checked when uploaded: nothing else can be rejected.
        Error::invalid(
            "skin",
            Some(index),
            format!("rejected by the device (dispatch {dispatch}, check {check})"),
        )
    }

    pub(crate) fn commands(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        s: &ClipScratch<'_>,
        out: &Outputs,
    ) -> Vec<Command> {
        let (n, k, v) = (skin.skeleton.len(), skin.joints, skin.vertices);
        let b = self.b;
        let locals = s.locals.as_ref().expect("made with the scratch");
        let model = s.model.as_ref().expect("made with the scratch");
        let palette = s.palette.as_ref().expect("made with the scratch");
        let times = s.times.as_ref().expect("made with the scratch");
        let mut commands = Vec::new();
        let [offsets, key_times, keys] = clip.tracks().buffers();
        let shared = clip.shared_interpolation();
        let sample = Dispatch::new(
            &SAMPLE,
            SampleModes {
                opts: SampleOptions {
                    interpolation: shared.unwrap_or(Interpolation::Slerp),
                    extrapolation: Extrapolation::Clamp,
                },
                poses: true,
                per_item: false,
                per_track: shared.is_none(),
            },
            &SampleParams {
                ntracks: n as u32,
                i0: 0,
                j0: 0,
            },
            b * n,
        )
        .bind(Bound::whole(SAMPLE.binding("offsets"), offsets.0, offsets.1))
        .bind(Bound::whole(SAMPLE.binding("times"), key_times.0, key_times.1))
        .bind(Bound::whole(SAMPLE.binding("keys"), keys.0, keys.1))
        .bind(Bound::whole(SAMPLE.binding("sample_times"), times, 4 * b as u64))
        .bind(Bound::whole(SAMPLE.binding("dst"), locals, (64 * b * n) as u64));
        commands.push(Command::Dispatch(sample));
        let mats_bytes = (64 * b * n) as u64;
        let model_out = match (self.stage, out.mats) {
            (Stage::Model, Some((buf, off))) => Bound::range(HIERARCHY.binding("dst"), buf, off, mats_bytes),
            _ => Bound::whole(HIERARCHY.binding("dst"), model, mats_bytes),
        };
        let tables = |d: Dispatch| {
            d.bind(Bound::whole(
                HIERARCHY.binding("parents"),
                skin.parents.raw(),
                4 * n as u64,
            ))
            .bind(Bound::whole(
                HIERARCHY.binding("order"),
                skin.order.raw(),
                4 * n as u64,
            ))
            .bind(Bound::whole(HIERARCHY.binding("src"), locals, mats_bytes))
            .bind(model_out)
        };
        let hparams = |level_begin, level_end| HierarchyParams {
            joints: n as u32,
            level_begin,
            level_end,
        };
        match self.scheme {
            Scheme::Walk => {
                let mut d = Dispatch::new(
                    &HIERARCHY,
                    HierarchyModes {
                        scheme: Scheme::Walk,
                        locals: Locals::Sampled,
                    },
                    &hparams(0, 0),
                    b * n,
                );
                d.unit = n as u32;
                commands.push(Command::Dispatch(tables(d)));
            }
            Scheme::Level => {
                for &(a, e) in &self.levels {
                    let d = Dispatch::new(
                        &HIERARCHY,
                        HierarchyModes {
                            scheme: Scheme::Level,
                            locals: Locals::Sampled,
                        },
                        &hparams(a, e),
                        b * (e - a) as usize,
                    );
                    commands.push(Command::Dispatch(tables(d)));
                }
            }
        }
        if self.stage == Stage::Model {
            return commands;
        }
        let model_src = match (self.stage, out.mats) {
            (Stage::Model, Some((buf, off))) => Bound::range(PALETTE.binding("model"), buf, off, mats_bytes),
            _ => Bound::whole(PALETTE.binding("model"), model, mats_bytes),
        };
        let palette_bytes = (64 * b * k) as u64;
        let palette_out = match (self.stage, out.mats) {
            (Stage::Joints, Some((buf, off))) => {
                Bound::range(PALETTE.binding("dst"), buf, off, palette_bytes)
            }
            _ => Bound::whole(PALETTE.binding("dst"), palette, palette_bytes),
        };
        let p = Dispatch::new(
            &PALETTE,
            PaletteModes {
                rigid: self.method == SkinMethod::DualQuaternion,
            },
            &PaletteParams {
                joints: k as u32,
                nodes: n as u32,
            },
            b * k,
        )
        .bind(Bound::whole(
            PALETTE.binding("joint_nodes"),
            skin.joint_nodes.raw(),
            4 * k as u64,
        ))
        .bind(Bound::whole(
            PALETTE.binding("inverse_bind"),
            skin.inverse_bind.raw(),
            64 * k as u64,
        ))
        .bind(model_src)
        .bind(palette_out);
        commands.push(Command::Dispatch(p));
        let Stage::Vertices { positions, normals } = self.stage else {
            return commands;
        };
        if let Some(w) = self.window {
            self.windowed_skinning(skin, s, out, w, &mut commands);
            return commands;
        }
        let out_bytes = vec3_bytes(b * v);
        for g0 in (0..b).step_by(self.group.max(1)) {
            let g = self.group.min(b - g0);
            let params = SkinParams {
                vertices: v as u32,
                joints: k as u32,
                q0: (g0 * v) as u32,
                c_first: if self.uniform { g0 as u32 } else { 0 },
                out0: (g0 * v) as u32,
            };
            let mut d = Dispatch::new(
                &SKIN,
                SkinModes {
                    method: self.method,
                    u8_indices: skin.u8_indices,
                    positions,
                    normals,
                    uniform_palette: self.uniform,
                    aligned: v % 4 == 0,
                    streamed: false,
                },
                &params,
                g * v,
            )
            .bind(Bound::whole(
                SKIN.binding("bind_positions"),
                skin.positions.raw(),
                vec3_bytes(v),
            ))
            .bind(Bound::whole(
                SKIN.binding("joint_indices"),
                skin.joint_indices.raw(),
                skin.joint_indices.raw().size(),
            ))
            .bind(Bound::whole(
                SKIN.binding("weights"),
                skin.weights.raw(),
                (16 * v.next_multiple_of(4)) as u64,
            ));
            if let Some(nb) = &skin.normals {
                d = d.bind(Bound::whole(
                    SKIN.binding("bind_normals"),
                    nb.raw(),
                    vec3_bytes(v),
                ));
            }
            d = if self.uniform {
                d.bind(Bound::range(
                    SKIN.binding("joint_palette"),
                    palette,
                    (64 * g0 * k) as u64,
                    (64 * g * k) as u64,
                ))
            } else {
                d.bind(Bound::whole(
                    SKIN.binding("joint_matrices"),
                    palette,
                    palette_bytes,
                ))
            };
            if let (true, Some((buf, off))) = (positions, out.positions) {
                d = d.bind(Bound::range(SKIN.binding("dst"), buf, off, out_bytes));
            }
            if let (true, Some((buf, off))) = (normals, out.normals) {
                d = d.bind(Bound::range(SKIN.binding("dst_normals"), buf, off, out_bytes));
            }
            commands.push(Command::Dispatch(d));
        }
        commands
    }

    /// The skinning of a batch whose mesh exceeds one binding: for each window of `w` items
    /// (instance after instance), the elements of the per-vertex data its items read are
    /// copied into the scratch windows (wrapping round the mesh), then skinned from there
    /// (item i at element i, the kernel's streamed layout) into its part of the output.
    fn windowed_skinning(
        &self,
        skin: &GpuSkin<'_>,
        s: &ClipScratch<'_>,
        out: &Outputs,
        w: usize,
        commands: &mut Vec<Command>,
    ) {
        let Stage::Vertices { positions, normals } = self.stage else {
            return;
        };
        let (k, v, b) = (skin.joints, skin.vertices, self.b);
        let windows = s
            .windows
            .as_ref()
            .expect("made with the scratch for windowed skinning");
        let palette = s.palette.as_ref().expect("made with the scratch");
        let palette_bytes = (64 * b * k) as u64;
        let index_stride = if skin.u8_indices { 4 } else { 8 };
        let w64 = w as u64;
        // `(source, binding, bytes per vertex, offset of its window)`.
        let mut arrays = vec![
            (
                skin.joint_indices.raw(),
                SKIN.binding("joint_indices"),
                index_stride,
                24 * w64,
            ),
            (skin.weights.raw(), SKIN.binding("weights"), 16, 32 * w64),
        ];
        if positions {
            arrays.push((skin.positions.raw(), SKIN.binding("bind_positions"), 12, 0));
        }
        if let (true, Some(nb)) = (normals, &skin.normals) {
            arrays.push((nb.raw(), SKIN.binding("bind_normals"), 12, 12 * w64));
        }
        for r in (0..b * v).step_by(w) {
            let len = w.min(b * v - r);
            let quads = len.next_multiple_of(4) as u64;
            for (src, _, stride, at) in &arrays {
                let rep = Repeat {
                    period: v,
                    stride: *stride,
                    first: 0,
                };
                let mut to = *at;
                let regions = rep
                    .runs(r, len)
                    .map(|(element, count)| {
                        let size = (count * stride) as u64;
                        let region = vk::BufferCopy::default()
                            .src_offset((element * stride) as u64)
                            .dst_offset(to)
                            .size(size);
                        to += size;
                        region
                    })
                    .collect();
                commands.push(Command::Copy {
                    src: src.handle(),
                    dst: windows.handle(),
                    regions,
                });
            }
            let params = SkinParams {
                vertices: v as u32,
                joints: k as u32,
                q0: r as u32,
                c_first: 0,
                out0: 0,
            };
            let modes = SkinModes {
                method: self.method,
                u8_indices: skin.u8_indices,
                positions,
                normals,
                uniform_palette: self.uniform,
                aligned: false,
                streamed: true,
            };
            let mut d = Dispatch::new(&SKIN, modes, &params, len);
            for (_, binding, stride, at) in &arrays {
                d = d.bind(Bound::range(*binding, windows, *at, quads * *stride as u64));
            }
            d = d.bind(if self.uniform {
                Bound::whole(SKIN.binding("joint_palette"), palette, palette_bytes)
            } else {
                Bound::whole(SKIN.binding("joint_matrices"), palette, palette_bytes)
            });
            let part = 12 * r as u64;
            if let (true, Some((buf, off))) = (positions, out.positions) {
                d = d.bind(Bound::range(SKIN.binding("dst"), buf, off + part, 12 * quads));
            }
            if let (true, Some((buf, off))) = (normals, out.normals) {
                d = d.bind(Bound::range(
                    SKIN.binding("dst_normals"),
                    buf,
                    off + part,
                    12 * quads,
                ));
            }
            commands.push(Command::Dispatch(d));
        }
    }
}

/// The hierarchy scheme for `instances` poses of `joints` joints in `levels` levels.
///
/// The walk runs one invocation per pose through all its joints in one dispatch; the level
/// scheme spreads each level's joints over invocations but needs a dispatch (and a barrier)
/// per level. On lavapipe (the wide variant) the walk was faster at every shape measured, from
/// 10 to 10,000 poses of 100 joints in 14 levels (0.6 against 0.9 ms at 10 poses, 9.9 against
/// 15.9 ms at 1,000; see `BENCHMARKS.md`): a dispatch costs about as much as walking a few
/// hundred joints there, and the walk's loads of a pose stay in one thread's cache. On GPUs
/// (the lane variant) a walk of few poses leaves most of the device idle, so levels are used
/// until there are enough poses to fill it.
fn auto_scheme(gpu: &Gpu, instances: usize, joints: usize, levels: usize) -> Scheme {
    if gpu.pipelines().variant() == crate::context::options::ShaderVariant::Wide || levels <= 1 {
        return Scheme::Walk;
    }
    let wide_levels = joints / levels.max(1) >= 2;
    if instances < WALK_MIN_POSES_ON_GPUS && wide_levels {
        Scheme::Level
    } else {
        Scheme::Walk
    }
}

/// Poses from which GPUs walk: enough invocations to occupy a large GPU's lanes.
const WALK_MIN_POSES_ON_GPUS: usize = 8192;

/// Bytes per item of the scratch windows of windowed skinning: positions, normals, joint
/// indices (up to 8) and weights.
pub(crate) const WINDOW_BYTES: u64 = 12 + 12 + 8 + 16;

/// Items per window where `skin`'s per-vertex data exceed one storage binding (the weights,
/// 16 bytes a vertex, are the widest), `None` where they are bound whole: as many as one
/// binding of weights holds and a quarter of the memory budget, in whole quads at aligned
/// offsets (each window and each part of the output it writes start on the storage offset
/// alignment).
pub(crate) fn vertex_window(gpu: &Gpu, skin: &GpuSkin<'_>) -> Option<usize> {
    let max = gpu.limits().max_binding_bytes;
    if 16 * skin.vertices.next_multiple_of(4) as u64 <= max {
        return None;
    }
    let align = gpu.limits().storage_align.max(16);
    let unit = lcm(lcm(4, align / gcd(align, 12)), align);
    let fit = (max / 16).min(gpu.options().memory_budget / 4 / WINDOW_BYTES);
    Some((fit / unit * unit).max(unit) as usize)
}
