//! How a clip evaluation runs on the device: the working memory a [`GpuSkin`] keeps between
//! calls, the batching of instances within the device's limits, and the command sequence of
//! one batch (sampling, hierarchy by walk or by levels, skinning matrices, skinning in groups
//! whose palette fits a uniform binding, and staging copies where memory is not mapped).

use crate::anim::skin::check_clip_joints;
use crate::clip::{map_times, ClipOptions};
use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::exec::plan::{gcd, lcm};
use crate::exec::sequence::{Command, SequenceFault, SequenceState};
use crate::mem::{DeviceBuffer, Placement};
use crate::ops::clip_plan::{vertex_window, Outputs, Plan, WINDOW_BYTES};
use crate::resident::{GpuClip, GpuSkin};
use crate::tracks::check_sample_times;
use ash::vk;
use glam::{Mat4, Vec3};

/// Bytes of one packed xyz result of `n` items, padded to whole quads (the wide skinning kernel
/// writes four at a time).
pub(crate) fn vec3_bytes(n: usize) -> u64 {
    (n.next_multiple_of(4) * 12) as u64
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
    pub(crate) times: Option<DeviceBuffer>,
    pub(crate) locals: Option<DeviceBuffer>,
    pub(crate) model: Option<DeviceBuffer>,
    pub(crate) palette: Option<DeviceBuffer>,
    /// Results for host outputs, made on first use.
    pub(crate) positions: Option<DeviceBuffer>,
    pub(crate) normals: Option<DeviceBuffer>,
    /// Host-visible copies of results, where device memory is not mapped.
    pub(crate) staging: Option<DeviceBuffer>,
    /// The windows of windowed skinning (see [`crate::ops::clip_plan::vertex_window`]).
    pub(crate) windows: Option<DeviceBuffer>,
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
            self.windows.take(),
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
        let buffers = self.buffers();
        let state = self.state.take();
        if buffers.is_empty() && state.is_none() {
            // Retired after a timeout: the retirement list frees it all.
            return;
        }
        // Every run waited for its work, except one that timed out (then the scratch was
        // retired instead); other timed-out work may still run on buffers bound next to ours.
        self.gpu.settle_after_timeout();
        if let Some(s) = state {
            s.destroy(self.gpu);
        }
        for b in buffers {
            self.gpu.free_buffer(b);
        }
    }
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
        check_clip_joints(clip.joints(), skin.skeleton.len())?;
        check_sample_times("times", times)?;
        Ok(map_times(times, clip.start(), clip.end(), opts.extrapolation))
    }

    /// The instances of one batch: every binding within `maxStorageBufferRange`, the working
    /// memory within the memory budget, and batch boundaries that keep device outputs aligned
    /// and skinning quads whole.
    pub(crate) fn clip_batch(
        &self,
        skin: &GpuSkin<'_>,
        stage: Stage,
        device_sink: bool,
        total: usize,
    ) -> usize {
        let (n, k, v) = (
            skin.skeleton.len() as u64,
            skin.joints as u64,
            skin.vertices as u64,
        );
        let vertex_outputs = match stage {
            Stage::Vertices { positions, normals } => u64::from(positions) + u64::from(normals),
            _ => 0,
        };
        // A mesh larger than one binding is skinned in windows (of fixed size) instead.
        let window = match stage {
            Stage::Vertices { .. } => vertex_window(self, skin),
            _ => None,
        };
        let per_vertex = if window.is_some() { 0 } else { 12 * v };
        let per_binding = [64 * n, 64 * k, per_vertex];
        let max = self.limits().max_binding_bytes;
        let by_binding = per_binding
            .iter()
            .filter(|b| **b > 0)
            .map(|b| max / b)
            .min()
            .unwrap_or(u64::MAX);
        let host_outputs = if device_sink { 0 } else { 12 * v * vertex_outputs };
        let per_instance = 128 * n + 64 * k + host_outputs + 4;
        let windows = window.map_or(0, |w| WINDOW_BYTES * w as u64);
        let by_budget = (self.options().memory_budget.saturating_sub(windows) / per_instance.max(1)).max(1);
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
                windows: None,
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
        if let (Stage::Vertices { .. }, Some(w), None) = (stage, vertex_window(self, skin), &s.windows) {
            s.windows = Some(self.create_buffer(
                WINDOW_BYTES * w as u64,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                self.memory().storage_placement(),
            )?);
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

fn write_times(gpu: &Gpu, s: &ClipScratch<'_>, times: &[f32]) -> Result<()> {
    let buf = s.times.as_ref().expect("made with the scratch");
    let p = buf.mapped().expect("checked when made");
    // SAFETY: the buffer holds `instances >= times.len()` floats, and no device work uses it
    // (every run of this scratch finished before the lock was released).
    unsafe { std::ptr::copy_nonoverlapping(times.as_ptr(), p.as_ptr().cast::<f32>(), times.len()) };
    gpu.flush(buf)
}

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

impl<'a> Sink<'a> {
    pub(crate) fn host_positions(o: &'a mut [Vec3]) -> Sink<'a> {
        Sink::Host {
            mats: None,
            positions: Some(o),
            normals: None,
        }
    }

    pub(crate) fn host_vertices(p: &'a mut [Vec3], n: &'a mut [Vec3]) -> Sink<'a> {
        Sink::Host {
            mats: None,
            positions: Some(p),
            normals: Some(n),
        }
    }

    pub(crate) fn host_mats(o: &'a mut [Mat4]) -> Sink<'a> {
        Sink::Host {
            mats: Some(o),
            positions: None,
            normals: None,
        }
    }

    pub(crate) fn device_positions(b: &'a DeviceBuffer) -> Sink<'a> {
        Sink::Device {
            mats: None,
            positions: Some(b),
            normals: None,
        }
    }

    pub(crate) fn device_vertices(p: &'a DeviceBuffer, n: &'a DeviceBuffer) -> Sink<'a> {
        Sink::Device {
            mats: None,
            positions: Some(p),
            normals: Some(n),
        }
    }

    pub(crate) fn device_mats(b: &'a DeviceBuffer) -> Sink<'a> {
        Sink::Device {
            mats: Some(b),
            positions: None,
            normals: None,
        }
    }
}
