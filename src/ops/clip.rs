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
use crate::exec::sequence::{Bound, Command, Dispatch, SequenceFault, SequenceState};
use crate::exec::spec::{check, constant, output, spirv, KernelSpec, Modes};
use crate::mem::{DeviceBuffer, Placement};
use crate::ops::forms::Operation;
use crate::ops::hierarchy::{HierarchyModes, HierarchyParams, Locals, Scheme, HIERARCHY};
use crate::ops::sample::{SampleModes, SampleParams, SAMPLE};
use crate::ops::skin::{palette_is_uniform, SkinModes, SkinParams, SKIN};
use crate::resident::{GpuBuffer, GpuClip, GpuSkin};
use crate::tracks::{check_sample_times, Extrapolation, Interpolation, SampleOptions};
use ash::vk;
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

/// What an evaluation produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stage {
    /// Model-space matrices of every skeleton joint.
    Model,
    /// Skinning matrices of every skin joint.
    Joints,
    /// Skinned vertices: positions, normals or both.
    Vertices { positions: bool, normals: bool },
}

/// Where one call's results go.
pub(crate) enum Sink<'a> {
    /// Host slices: matrices, or positions and normals.
    Host {
        mats: Option<&'a mut [Mat4]>,
        positions: Option<&'a mut [Vec3]>,
        normals: Option<&'a mut [Vec3]>,
    },
    /// Device buffers of the same kinds.
    Device {
        mats: Option<&'a DeviceBuffer>,
        positions: Option<&'a DeviceBuffer>,
        normals: Option<&'a DeviceBuffer>,
    },
}

/// The working memory of clip evaluation for up to `instances` instances, kept by a
/// [`GpuSkin`] between calls.
pub(crate) struct ClipScratch<'g> {
    gpu: &'g Gpu,
    instances: usize,
    state: Option<SequenceState>,
    /// Host-visible sample times.
    times: Option<DeviceBuffer>,
    locals: Option<DeviceBuffer>,
    model: Option<DeviceBuffer>,
    palette: Option<DeviceBuffer>,
    /// Results for host outputs, made on first use.
    positions: Option<DeviceBuffer>,
    normals: Option<DeviceBuffer>,
    /// Host-visible copies of results, where device memory is not mapped.
    staging: Option<DeviceBuffer>,
}

impl ClipScratch<'_> {
    fn buffers(&mut self) -> Vec<DeviceBuffer> {
        [
            self.times.take(),
            self.locals.take(),
            self.model.take(),
            self.palette.take(),
            self.positions.take(),
            self.normals.take(),
            self.staging.take(),
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// After a timeout: everything waits in the retirement list for the device.
    fn retire(mut self) {
        let buffers = self.buffers();
        match self.state.take() {
            Some(state) => state.retire(self.gpu, buffers),
            None => buffers.into_iter().for_each(|b| self.gpu.free_buffer(b)),
        }
    }
}

impl Drop for ClipScratch<'_> {
    fn drop(&mut self) {
        // Every run waited for its work, except one that timed out (then the scratch was
        // retired instead); other timed-out work may still run on buffers bound next to ours.
        self.gpu.settle_after_timeout();
        if let Some(s) = self.state.take() {
            s.destroy(self.gpu);
        }
        for b in self.buffers() {
            self.gpu.free_buffer(b);
        }
    }
}

/// Bytes of one packed xyz result of `n` items, padded to whole quads (the wide skinning kernel
/// writes four at a time).
fn vec3_bytes(n: usize) -> u64 {
    (n.next_multiple_of(4) * 12) as u64
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a.max(1)
    } else {
        gcd(b, a % b)
    }
}

fn lcm(a: u64, b: u64) -> u64 {
    a / gcd(a, b) * b
}

impl Gpu {
    /// Checks shared by every form; the times mapped onto the clip's time line.
    fn clip_times(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<f32>> {
        for (name, g) in [("clip", clip.gpu()), ("skin", skin.gpu())] {
            if !std::ptr::eq(g, self) {
                return Err(Error::invalid(name, None, "belongs to another Gpu"));
            }
        }
        if clip.joints() != skin.skeleton.len() {
            return Err(Error::invalid(
                "clip",
                None,
                format!(
                    "animates {} joints but the skin's skeleton has {}",
                    clip.joints(),
                    skin.skeleton.len()
                ),
            ));
        }
        check_sample_times("times", times)?;
        Ok(map_times(times, clip.start(), clip.end(), opts.extrapolation))
    }

    /// The instances of one batch: every binding within `maxStorageBufferRange`, the working
    /// memory within the memory budget, and batch boundaries that keep device outputs aligned
    /// and skinning quads whole.
    fn clip_batch(&self, skin: &GpuSkin<'_>, stage: Stage, device_sink: bool, total: usize) -> usize {
        let (n, k, v) = (
            skin.skeleton.len() as u64,
            skin.joints as u64,
            skin.vertices as u64,
        );
        let vertex_outputs = match stage {
            Stage::Vertices { positions, normals } => u64::from(positions) + u64::from(normals),
            _ => 0,
        };
        let per_binding = [64 * n, 64 * k, 12 * v];
        let max = self.limits().max_binding_bytes;
        let by_binding = per_binding
            .iter()
            .filter(|b| **b > 0)
            .map(|b| max / b)
            .min()
            .unwrap_or(u64::MAX);
        let host_outputs = if device_sink { 0 } else { 12 * v * vertex_outputs };
        let per_instance = 128 * n + 64 * k + host_outputs + 4;
        let by_budget = (self.options().memory_budget / per_instance.max(1)).max(1);
        let align = self.limits().storage_align;
        let mut unit = 4 / gcd(4, v.max(1));
        if device_sink {
            let out_bytes = match stage {
                Stage::Model => 64 * n,
                Stage::Joints => 64 * k,
                Stage::Vertices { .. } => 12 * v,
            };
            unit = lcm(unit, align / gcd(align, out_bytes.max(1)));
        }
        let b = by_binding
            .min(by_budget)
            .min(u64::from(u32::MAX) / (n.max(k).max(v).max(1)));
        let b = (b / unit * unit).max(unit);
        (b as usize).min(total.max(1))
    }

    /// Runs one evaluation into `sink`; the public forms check lengths and ownership first.
    pub(crate) fn run_clip<'g>(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'g>,
        times: &[f32],
        opts: ClipOptions,
        stage: Stage,
        mut sink: Sink<'_>,
    ) -> Result<()> {
        let mapped = self.clip_times(clip, skin, times, opts)?;
        if let Stage::Vertices { normals: true, .. } = stage {
            if skin.normals.is_none() {
                return Err(Error::invalid("skin", None, "the mesh has no normals"));
            }
        }
        if mapped.is_empty() {
            return Ok(());
        }
        let device_sink = matches!(sink, Sink::Device { .. });
        let batch = self.clip_batch(skin, stage, device_sink, mapped.len());
        let mut guard = skin
            .scratch
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        for c0 in (0..mapped.len()).step_by(batch) {
            let b = batch.min(mapped.len() - c0);
            let plan = Plan::new(self, skin, stage, opts, b);
            // The skin's own Gpu, which `clip_times` checked is this one.
            skin.gpu()
                .ensure_scratch(&mut guard, skin, stage, &sink, batch, plan.dispatches())?;
            let scratch = guard.as_mut().expect("ensured above");
            write_times(self, scratch, &mapped[c0..c0 + b])?;
            let outputs = Outputs::of(&sink, scratch, stage, skin, c0);
            let mut commands = plan.commands(clip, skin, scratch, &outputs);
            let copies = staging_copies(self, scratch, stage, skin, b, &sink);
            commands.extend(copies);
            let state = scratch.state.as_mut().expect("ensured above");
            match self.run_sequence(state, &commands) {
                Ok(()) => {}
                Err(SequenceFault::Bad {
                    dispatch,
                    check,
                    index,
                }) => {
                    return Err(plan.describe(dispatch, check, c0, index, skin.joints));
                }
                Err(SequenceFault::Error(e)) => {
                    if matches!(e, Error::Timeout { .. }) {
                        // The device may still use all of it: it waits for the fence.
                        if let Some(s) = guard.take() {
                            s.retire();
                        }
                    }
                    return Err(e);
                }
            }
            if let Sink::Host { .. } = sink {
                read_back(self, scratch, stage, skin, c0, b, &mut sink)?;
            }
        }
        Ok(())
    }

    /// Makes the working memory hold `instances` instances and `dispatches` dispatches (and the
    /// host outputs of `stage`), reusing what is there.
    fn ensure_scratch<'g>(
        &'g self,
        slot: &mut Option<ClipScratch<'g>>,
        skin: &GpuSkin<'_>,
        stage: Stage,
        sink: &Sink<'_>,
        instances: usize,
        dispatches: usize,
    ) -> Result<()> {
        let (n, k, v) = (skin.skeleton.len(), skin.joints, skin.vertices);
        if slot.as_ref().is_some_and(|s| s.instances < instances) {
            *slot = None;
        }
        if slot.is_none() {
            let storage = vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::UNIFORM_BUFFER
                | vk::BufferUsageFlags::TRANSFER_SRC;
            let place = self.memory().storage_placement();
            let mut s = ClipScratch {
                gpu: self,
                instances,
                state: None,
                times: None,
                locals: None,
                model: None,
                palette: None,
                positions: None,
                normals: None,
                staging: None,
            };
            s.times = Some(self.create_buffer(
                (4 * instances as u64).max(16),
                vk::BufferUsageFlags::STORAGE_BUFFER,
                Placement::Staging,
            )?);
            s.locals = Some(self.create_buffer((64 * instances * n) as u64 + 64, storage, place)?);
            s.model = Some(self.create_buffer((64 * instances * n) as u64 + 64, storage, place)?);
            s.palette = Some(self.create_buffer((64 * instances * k) as u64 + 64, storage, place)?);
            if s.times.as_ref().and_then(DeviceBuffer::mapped).is_none() {
                return Err(Error::Unsupported {
                    what: "host-visible memory for sample times".into(),
                });
            }
            *slot = Some(s);
        }
        let s = slot.as_mut().expect("made above");
        if s.state.as_ref().is_none_or(|st| st.capacity() < dispatches) {
            if let Some(old) = s.state.take() {
                old.destroy(self);
            }
            s.state = Some(self.sequence_state(dispatches.max(8))?);
        }
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC;
        if let (Stage::Vertices { positions, normals }, Sink::Host { .. }) = (stage, sink) {
            let bytes = vec3_bytes(s.instances * v);
            if positions && s.positions.is_none() {
                s.positions = Some(self.create_buffer(bytes, usage, self.memory().storage_placement())?);
            }
            if normals && s.normals.is_none() {
                s.normals = Some(self.create_buffer(bytes, usage, self.memory().storage_placement())?);
            }
        }
        if matches!(sink, Sink::Host { .. }) && !self.memory().direct() {
            let need = (64 * s.instances * n.max(k)) as u64 + 2 * vec3_bytes(s.instances * v);
            if s.staging.as_ref().is_none_or(|b| b.size() < need) {
                if let Some(old) = s.staging.take() {
                    self.free_buffer(old);
                }
                s.staging =
                    Some(self.create_buffer(need, vk::BufferUsageFlags::TRANSFER_DST, Placement::Staging)?);
            }
        }
        Ok(())
    }
}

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

fn write_times(gpu: &Gpu, s: &ClipScratch<'_>, times: &[f32]) -> Result<()> {
    let buf = s.times.as_ref().expect("made with the scratch");
    let p = buf.mapped().expect("checked when made");
    // SAFETY: the buffer holds `instances >= times.len()` floats, and no device work uses it
    // (every run of this scratch finished before the lock was released).
    unsafe { std::ptr::copy_nonoverlapping(times.as_ptr(), p.as_ptr().cast::<f32>(), times.len()) };
    gpu.flush(buf)
}

/// The output bindings of one batch.
struct Outputs {
    mats: Option<(vk::Buffer, u64)>,
    positions: Option<(vk::Buffer, u64)>,
    normals: Option<(vk::Buffer, u64)>,
}

impl Outputs {
    fn of(sink: &Sink<'_>, s: &ClipScratch<'_>, stage: Stage, skin: &GpuSkin<'_>, c0: usize) -> Outputs {
        let at = |b: Option<&DeviceBuffer>, per: usize| b.map(|b| (b.handle(), (c0 * per) as u64));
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
                positions: s.positions.as_ref().map(|b| (b.handle(), 0)),
                normals: s.normals.as_ref().map(|b| (b.handle(), 0)),
            },
        }
    }
}

/// The dispatches of one batch of `b` instances.
struct Plan {
    b: usize,
    stage: Stage,
    scheme: Scheme,
    method: SkinMethod,
    /// Instances per skinning dispatch and whether their palette is a uniform buffer.
    group: usize,
    uniform: bool,
    levels: Vec<(u32, u32)>,
    /// Position of the palette dispatch among the dispatches, where there is one.
    palette_at: Option<usize>,
}

impl Plan {
    fn new(gpu: &Gpu, skin: &GpuSkin<'_>, stage: Stage, opts: ClipOptions, b: usize) -> Plan {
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
        Plan {
            b,
            stage,
            scheme,
            method: opts.method,
            group,
            uniform,
            levels,
            palette_at,
        }
    }

    fn dispatches(&self) -> usize {
        let hierarchy = if self.scheme == Scheme::Walk {
            1
        } else {
            self.levels.len()
        };
        let skin = match self.stage {
            Stage::Vertices { .. } => self.b.div_ceil(self.group.max(1)),
            _ => 0,
        };
        1 + hierarchy + usize::from(self.palette_at.is_some()) + skin
    }

    fn describe(&self, dispatch: usize, check: usize, c0: usize, index: usize, joints: usize) -> Error {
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

    fn commands(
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
            (Stage::Model, Some((buf, off))) => bound_raw(HIERARCHY.binding("dst"), buf, off, mats_bytes),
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
            (Stage::Model, Some((buf, off))) => bound_raw(PALETTE.binding("model"), buf, off, mats_bytes),
            _ => Bound::whole(PALETTE.binding("model"), model, mats_bytes),
        };
        let palette_bytes = (64 * b * k) as u64;
        let palette_out = match (self.stage, out.mats) {
            (Stage::Joints, Some((buf, off))) => bound_raw(PALETTE.binding("dst"), buf, off, palette_bytes),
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
                d = d.bind(bound_raw(SKIN.binding("dst"), buf, off, out_bytes));
            }
            if let (true, Some((buf, off))) = (normals, out.normals) {
                d = d.bind(bound_raw(SKIN.binding("dst_normals"), buf, off, out_bytes));
            }
            commands.push(Command::Dispatch(d));
        }
        commands
    }
}

fn bound_raw(binding: u32, buffer: vk::Buffer, offset: u64, range: u64) -> Bound {
    Bound {
        binding,
        buffer,
        offset,
        range: range.max(4),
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

/// Copies of this batch's results into staging, where device memory is not mapped.
fn staging_copies(
    gpu: &Gpu,
    s: &ClipScratch<'_>,
    stage: Stage,
    skin: &GpuSkin<'_>,
    b: usize,
    sink: &Sink<'_>,
) -> Vec<Command> {
    if gpu.memory().direct() || !matches!(sink, Sink::Host { .. }) {
        return Vec::new();
    }
    let staging = s.staging.as_ref().expect("made for host outputs");
    let region = |src: &DeviceBuffer, dst_offset: u64, size: u64| Command::Copy {
        src: src.handle(),
        dst: staging.handle(),
        regions: vec![vk::BufferCopy::default()
            .src_offset(0)
            .dst_offset(dst_offset)
            .size(size)],
    };
    let v = skin.vertices;
    match stage {
        Stage::Model => vec![region(
            s.model.as_ref().expect("made"),
            0,
            (64 * b * skin.skeleton.len()) as u64,
        )],
        Stage::Joints => vec![region(
            s.palette.as_ref().expect("made"),
            0,
            (64 * b * skin.joints) as u64,
        )],
        Stage::Vertices { positions, normals } => {
            let bytes = (12 * b * v) as u64;
            let mut c = Vec::new();
            if positions && bytes > 0 {
                c.push(region(s.positions.as_ref().expect("made"), 0, bytes));
            }
            if normals && bytes > 0 {
                c.push(region(
                    s.normals.as_ref().expect("made"),
                    vec3_bytes(s.instances * v),
                    bytes,
                ));
            }
            c
        }
    }
}

/// Copies one batch's results into the host outputs.
fn read_back(
    gpu: &Gpu,
    s: &ClipScratch<'_>,
    stage: Stage,
    skin: &GpuSkin<'_>,
    c0: usize,
    b: usize,
    sink: &mut Sink<'_>,
) -> Result<()> {
    let Sink::Host {
        mats,
        positions,
        normals,
    } = sink
    else {
        return Ok(());
    };
    let direct = gpu.memory().direct();
    let staging = s.staging.as_ref();
    // Each source: (buffer, byte offset in it): the result itself where it is mapped, else its
    // staged copy.
    fn source<'a>(
        direct: bool,
        own: &'a DeviceBuffer,
        staging: Option<&'a DeviceBuffer>,
        at: u64,
    ) -> (&'a DeviceBuffer, u64) {
        if direct {
            (own, 0)
        } else {
            (staging.expect("made for host outputs"), at)
        }
    }
    let copy = |(buf, at): (&DeviceBuffer, u64), out: &mut [u8]| -> Result<()> {
        gpu.invalidate(buf)?;
        let p = buf.mapped().ok_or_else(|| Error::Unsupported {
            what: "mapped memory for results".into(),
        })?;
        // SAFETY: the run has finished; the range lies inside the buffer, which holds the
        // batch's results (or their staged copy) at `at`.
        unsafe { std::ptr::copy_nonoverlapping(p.as_ptr().add(at as usize), out.as_mut_ptr(), out.len()) };
        Ok(())
    };
    let v = skin.vertices;
    match stage {
        Stage::Model | Stage::Joints => {
            let per = if stage == Stage::Model {
                skin.skeleton.len()
            } else {
                skin.joints
            };
            let own = if stage == Stage::Model {
                s.model.as_ref()
            } else {
                s.palette.as_ref()
            };
            if let Some(out) = mats.as_deref_mut() {
                let dst = &mut out[c0 * per..(c0 + b) * per];
                copy(
                    source(direct, own.expect("made"), staging, 0),
                    bytemuck::cast_slice_mut(dst),
                )?;
            }
        }
        Stage::Vertices { .. } => {
            if let (Some(out), Some(own)) = (positions.as_deref_mut(), s.positions.as_ref()) {
                copy(
                    source(direct, own, staging, 0),
                    bytemuck::cast_slice_mut(&mut out[c0 * v..(c0 + b) * v]),
                )?;
            }
            if let (Some(out), Some(own)) = (normals.as_deref_mut(), s.normals.as_ref()) {
                let at = vec3_bytes(s.instances * v);
                copy(
                    source(direct, own, staging, at),
                    bytemuck::cast_slice_mut(&mut out[c0 * v..(c0 + b) * v]),
                )?;
            }
        }
    }
    Ok(())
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

impl Gpu {
    /// Skinned positions of every instance: `out[c * vertices + v]` is vertex `v` of the mesh
    /// posed by `clip` at `times[c]` (see the module doc). Per-frame calls upload nothing but
    /// the times.
    pub fn evaluate_clip(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<Vec3>> {
        let mut out = crate::mem::output_vec(result_len(times, skin.vertices)?)?;
        self.evaluate_clip_into(clip, skin, times, opts, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::evaluate_clip`] into `out` (instances x vertices long); unchanged on error.
    pub fn evaluate_clip_into(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        out: &mut [Vec3],
    ) -> Result<()> {
        check_len(
            "out",
            out.len(),
            "instances x vertices",
            result_len(times, skin.vertices)?,
        )?;
        let stage = Stage::Vertices {
            positions: true,
            normals: false,
        };
        self.atomically(skin, stage, times.len(), out, |o| {
            self.run_clip(
                clip,
                skin,
                times,
                opts,
                stage,
                Sink::Host {
                    mats: None,
                    positions: Some(o),
                    normals: None,
                },
            )
        })
    }

    /// [`Gpu::evaluate_clip`] into a device buffer (for a renderer): nothing goes through the
    /// host but the times.
    pub fn evaluate_clip_buf(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        dst: &mut GpuBuffer<'_, Vec3>,
    ) -> Result<()> {
        owned(self, "dst", dst)?;
        check_len(
            "dst",
            dst.len(),
            "instances x vertices",
            result_len(times, skin.vertices)?,
        )?;
        self.settle_after_timeout();
        self.flush(dst.raw())?;
        self.run_clip(
            clip,
            skin,
            times,
            opts,
            Stage::Vertices {
                positions: true,
                normals: false,
            },
            Sink::Device {
                mats: None,
                positions: Some(dst.raw()),
                normals: None,
            },
        )?;
        self.invalidate(dst.raw())
    }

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
        let stage = Stage::Vertices {
            positions: true,
            normals: true,
        };
        if self.clip_batch(skin, stage, false, times.len()) >= times.len() {
            return self.run_clip(
                clip,
                skin,
                times,
                opts,
                stage,
                Sink::Host {
                    mats: None,
                    positions: Some(positions),
                    normals: Some(normals),
                },
            );
        }
        let (mut p, mut q) = (
            crate::mem::output_vec::<Vec3>(n)?,
            crate::mem::output_vec::<Vec3>(n)?,
        );
        self.run_clip(
            clip,
            skin,
            times,
            opts,
            stage,
            Sink::Host {
                mats: None,
                positions: Some(&mut p),
                normals: Some(&mut q),
            },
        )?;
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
            Stage::Vertices {
                positions: true,
                normals: true,
            },
            Sink::Device {
                mats: None,
                positions: Some(positions.raw()),
                normals: Some(normals.raw()),
            },
        )?;
        self.invalidate(positions.raw())?;
        self.invalidate(normals.raw())
    }

    /// Skinning matrices of every instance: `out[c * joints + k]` = model matrix of skin joint
    /// `k` times its inverse bind matrix (what a vertex shader skins with). With
    /// dual-quaternion `opts.method`, a matrix that is not rigid (up to uniform scale) is an
    /// error naming `times` and the instance.
    pub fn evaluate_clip_joints(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<Mat4>> {
        let mut out = crate::mem::output_vec(result_len(times, skin.joints)?)?;
        self.evaluate_clip_joints_into(clip, skin, times, opts, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::evaluate_clip_joints`] into `out`; unchanged on error.
    pub fn evaluate_clip_joints_into(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        out: &mut [Mat4],
    ) -> Result<()> {
        check_len(
            "out",
            out.len(),
            "instances x joints",
            result_len(times, skin.joints)?,
        )?;
        self.atomically(skin, Stage::Joints, times.len(), out, |o| {
            self.run_clip(
                clip,
                skin,
                times,
                opts,
                Stage::Joints,
                Sink::Host {
                    mats: Some(o),
                    positions: None,
                    normals: None,
                },
            )
        })
    }

    /// [`Gpu::evaluate_clip_joints`] into a device buffer.
    pub fn evaluate_clip_joints_buf(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        dst: &mut GpuBuffer<'_, Mat4>,
    ) -> Result<()> {
        owned(self, "dst", dst)?;
        check_len(
            "dst",
            dst.len(),
            "instances x joints",
            result_len(times, skin.joints)?,
        )?;
        self.settle_after_timeout();
        self.run_clip(
            clip,
            skin,
            times,
            opts,
            Stage::Joints,
            Sink::Device {
                mats: Some(dst.raw()),
                positions: None,
                normals: None,
            },
        )?;
        self.invalidate(dst.raw())
    }

    /// Model-space matrices of every skeleton joint of every instance, `out[c * nodes + j]`
    /// in the skeleton's order (for attachments, bounds and picking).
    pub fn evaluate_clip_model(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
    ) -> Result<Vec<Mat4>> {
        let mut out = crate::mem::output_vec(result_len(times, skin.skeleton.len())?)?;
        self.evaluate_clip_model_into(clip, skin, times, opts, &mut out)?;
        Ok(out)
    }

    /// [`Gpu::evaluate_clip_model`] into `out`; unchanged on error.
    pub fn evaluate_clip_model_into(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        out: &mut [Mat4],
    ) -> Result<()> {
        check_len(
            "out",
            out.len(),
            "instances x nodes",
            result_len(times, skin.skeleton.len())?,
        )?;
        self.atomically(skin, Stage::Model, times.len(), out, |o| {
            self.run_clip(
                clip,
                skin,
                times,
                opts,
                Stage::Model,
                Sink::Host {
                    mats: Some(o),
                    positions: None,
                    normals: None,
                },
            )
        })
    }

    /// [`Gpu::evaluate_clip_model`] into a device buffer.
    pub fn evaluate_clip_model_buf(
        &self,
        clip: &GpuClip<'_>,
        skin: &GpuSkin<'_>,
        times: &[f32],
        opts: ClipOptions,
        dst: &mut GpuBuffer<'_, Mat4>,
    ) -> Result<()> {
        owned(self, "dst", dst)?;
        check_len(
            "dst",
            dst.len(),
            "instances x nodes",
            result_len(times, skin.skeleton.len())?,
        )?;
        self.settle_after_timeout();
        self.run_clip(
            clip,
            skin,
            times,
            opts,
            Stage::Model,
            Sink::Device {
                mats: Some(dst.raw()),
                positions: None,
                normals: None,
            },
        )?;
        self.invalidate(dst.raw())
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
