//! Recorded sequences: several operations over data on the device, recorded once and run
//! every frame as one submission with one wait. Intermediate results stay on the device; what
//! changes from frame to frame (sample times, matrices) is set through typed handles before
//! each [`Sequence::run`], without building the sequence again.
//!
//! Every step is checked when it is recorded: shapes that do not fit are
//! [`Error::InvalidInput`] naming the step (`steps[k].argument`). Parameters are checked when
//! they are set (a non-finite time names `times` and its index). What only the device can see
//! (a non-affine matrix in an input buffer, say) fails [`Sequence::run`] with
//! [`Error::InvalidInput`] naming the step, the argument and the element.

use crate::anim::Skeleton;
use crate::context::Gpu;
use crate::cpu::sample::require_tangents;
use crate::error::{Error, Result};
use crate::exec::sequence::{Bound, Command, Dispatch, SequenceFault, SequenceState};
use crate::mem::{DeviceBuffer, Placement};
use crate::ops::affine::{check_affine, AFFINE};
use crate::ops::hierarchy::{HierarchyModes, HierarchyParams, Locals, Scheme, HIERARCHY};
use crate::ops::sample::{SampleModes, SampleParams, SAMPLE};
use crate::resident::{GpuBuffer, GpuTracks};
use crate::tracks::SampleOptions;
use ash::vk;
use glam::{Mat4, Quat, Vec3};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};

/// Source of sequence identities, so that a handle of one sequence is refused by another.
static NEXT_SEQUENCE: AtomicU64 = AtomicU64::new(1);

/// A value on the device in a sequence: `len` elements of `T`, an input buffer or a step's
/// result. A plain handle (`Copy`), valid only in the sequence that made it.
pub struct SequenceValue<T> {
    sequence: u64,
    index: usize,
    len: usize,
    _t: PhantomData<fn() -> T>,
}

impl<T> Clone for SequenceValue<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for SequenceValue<T> {}

impl<T> std::fmt::Debug for SequenceValue<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SequenceValue")
            .field("index", &self.index)
            .field("len", &self.len)
            .finish()
    }
}

impl<T> SequenceValue<T> {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the value has no elements.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// A per-frame parameter of a sequence: `len` sample times in host-visible memory, set with
/// [`Sequence::set_times`] (zero until then).
#[derive(Clone, Copy, Debug)]
pub struct SequenceTimes {
    sequence: u64,
    index: usize,
    len: usize,
}

impl SequenceTimes {
    /// Number of times.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there are no times.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Where a value lives.
enum Slot<'g, 'b> {
    /// The caller's buffer, read only (the sequence borrows it).
    Input(&'b DeviceBuffer),
    /// The sequence's own buffer, holding a step's result.
    Owned(GpuBuffer<'g, u32>),
}

struct ValueSlot<'g, 'b> {
    slot: Slot<'g, 'b>,
    /// Bytes of the value, as bound.
    bytes: u64,
    /// Made by a step whose output the device made valid (sampled poses need no check).
    sampled: bool,
}

impl ValueSlot<'_, '_> {
    fn raw(&self) -> &DeviceBuffer {
        match &self.slot {
            Slot::Input(b) => b,
            Slot::Owned(b) => b.raw(),
        }
    }
}

/// What a step records, for its errors and its parameters.
struct StepInfo {
    /// The operation, e.g. `"sample_poses"`.
    name: &'static str,
    /// The argument the kernel's checks look at, where a device check can fail.
    checked: Option<&'static str>,
    /// The step's output, where a matrix parameter applies to it (`transform_points`).
    matrix_of: Option<usize>,
}

/// Records the steps of a [`Sequence`]: made by [`Gpu::sequence`]. Buffers and tracks the
/// steps read are borrowed for `'b`, the sequence's lifetime.
pub struct SequenceBuilder<'g, 'b> {
    gpu: &'g Gpu,
    id: u64,
    values: Vec<ValueSlot<'g, 'b>>,
    /// Host-visible sample times, one buffer per [`SequenceTimes`] parameter.
    times: Vec<DeviceBuffer>,
    /// One per step, as its dispatch in `commands`.
    steps: Vec<StepInfo>,
    commands: Vec<Command>,
    /// Skeleton tables the steps bind.
    tables: Vec<GpuBuffer<'g, u32>>,
}

impl std::fmt::Debug for SequenceBuilder<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SequenceBuilder")
            .field("steps", &self.steps.len())
            .field("values", &self.values.len())
            .finish()
    }
}

impl Gpu {
    /// Starts recording a sequence of operations over device data, to be run (every frame,
    /// say) as one submission with one wait; see [`Sequence`].
    pub fn sequence<'b>(&self) -> SequenceBuilder<'_, 'b> {
        SequenceBuilder {
            gpu: self,
            id: NEXT_SEQUENCE.fetch_add(1, Ordering::Relaxed),
            values: Vec::new(),
            times: Vec::new(),
            steps: Vec::new(),
            commands: Vec::new(),
            tables: Vec::new(),
        }
    }
}

/// The name of argument `arg` of step `k`, as errors spell it.
fn step_arg(k: usize, arg: &str) -> String {
    format!("steps[{k}].{arg}")
}

impl<'g, 'b> SequenceBuilder<'g, 'b> {
    /// The step the next call records.
    fn next_step(&self) -> usize {
        self.steps.len()
    }

    fn check_value<T>(&self, k: usize, arg: &str, v: SequenceValue<T>) -> Result<&ValueSlot<'g, 'b>> {
        if v.sequence != self.id {
            return Err(Error::invalid(
                step_arg(k, arg),
                None,
                "the value belongs to another sequence",
            ));
        }
        Ok(&self.values[v.index])
    }

    fn check_times(&self, k: usize, t: SequenceTimes) -> Result<&DeviceBuffer> {
        if t.sequence != self.id {
            return Err(Error::invalid(
                step_arg(k, "times"),
                None,
                "the times belong to another sequence",
            ));
        }
        Ok(&self.times[t.index])
    }

    /// Fails unless `bytes` fit one storage binding.
    fn check_binding(&self, k: usize, arg: &str, bytes: u64) -> Result<()> {
        let max = self.gpu.limits().max_binding_bytes;
        if bytes > max {
            return Err(Error::invalid(
                step_arg(k, arg),
                None,
                format!("{bytes} bytes exceed the device's maxStorageBufferRange of {max} bytes"),
            ));
        }
        Ok(())
    }

    /// A new result of `len` elements of `T`, padded to whole quads as the wide kernels write.
    fn output<T: bytemuck::Pod>(
        &mut self,
        k: usize,
        arg: &str,
        len: usize,
        sampled: bool,
    ) -> Result<SequenceValue<T>> {
        let size = std::mem::size_of::<T>();
        let bytes = len
            .checked_next_multiple_of(4)
            .and_then(|n| n.checked_mul(size))
            .ok_or_else(|| {
                Error::invalid(step_arg(k, arg), None, "the result overflows the address space")
            })?;
        self.check_binding(k, arg, bytes as u64)?;
        let buffer = self.gpu.buffer::<u32>(bytes / 4)?;
        self.values.push(ValueSlot {
            slot: Slot::Owned(buffer),
            bytes: bytes as u64,
            sampled,
        });
        Ok(SequenceValue {
            sequence: self.id,
            index: self.values.len() - 1,
            len,
            _t: PhantomData,
        })
    }

    /// A buffer of the caller's as an input of later steps. The sequence only reads it; it is
    /// borrowed (so unchanged by the caller) for as long as the sequence lives, and writes made
    /// to it before [`SequenceBuilder::build`] are seen by every run.
    pub fn input<T: bytemuck::Pod>(&mut self, buffer: &'b GpuBuffer<'_, T>) -> Result<SequenceValue<T>> {
        if !std::ptr::eq(buffer.gpu(), self.gpu) {
            return Err(Error::invalid("input", None, "buffer belongs to another Gpu"));
        }
        self.values.push(ValueSlot {
            slot: Slot::Input(buffer.raw()),
            // Whole quads, as the wide kernels read them (a `GpuBuffer`'s capacity is padded so).
            bytes: (buffer.len().next_multiple_of(4) * std::mem::size_of::<T>()) as u64,
            sampled: false,
        });
        Ok(SequenceValue {
            sequence: self.id,
            index: self.values.len() - 1,
            len: buffer.len(),
            _t: PhantomData,
        })
    }

    /// A per-frame parameter of `len` sample times (all zero until
    /// [`Sequence::set_times`]).
    pub fn times(&mut self, len: usize) -> Result<SequenceTimes> {
        if u32::try_from(len).is_err() {
            return Err(Error::invalid("times", None, "more than u32::MAX sample times"));
        }
        let bytes = (4 * len as u64).max(16);
        let buf = self
            .gpu
            .create_buffer(bytes, vk::BufferUsageFlags::STORAGE_BUFFER, Placement::Staging)?;
        let Some(p) = buf.mapped() else {
            self.gpu.free_buffer(buf);
            return Err(Error::Unsupported {
                what: "host-visible memory for sample times".into(),
            });
        };
        // SAFETY: the mapping spans `bytes` bytes and nothing else uses the buffer yet.
        unsafe { std::ptr::write_bytes(p.as_ptr(), 0, bytes as usize) };
        let flushed = self.gpu.flush(&buf);
        self.times.push(buf);
        flushed?;
        Ok(SequenceTimes {
            sequence: self.id,
            index: self.times.len() - 1,
            len,
        })
    }

    /// The checks of a sampling step; its item count.
    fn sample_items(
        &self,
        tracks: &'b GpuTracks<'_>,
        times: SequenceTimes,
        opts: SampleOptions,
        poses: bool,
    ) -> Result<usize> {
        let k = self.next_step();
        if !std::ptr::eq(tracks.gpu(), self.gpu) {
            return Err(Error::invalid(
                step_arg(k, "tracks"),
                None,
                "tracks were uploaded to another Gpu",
            ));
        }
        if poses && !tracks.has_poses() {
            return Err(Error::invalid(
                step_arg(k, "tracks"),
                None,
                "rotation tracks have no translation or scale: upload them with upload_transform_tracks",
            ));
        }
        require_tangents(opts, tracks.has_tangents()).map_err(|e| rename(e, &step_arg(k, "opts")))?;
        self.check_times(k, times)?;
        tracks
            .len()
            .checked_mul(times.len)
            .filter(|n| u32::try_from(*n).is_ok())
            .ok_or_else(|| Error::invalid(step_arg(k, "times"), None, "tracks x times overflows u32"))
    }

    fn push_sample<T: bytemuck::Pod>(
        &mut self,
        name: &'static str,
        tracks: &'b GpuTracks<'_>,
        times: SequenceTimes,
        opts: SampleOptions,
        poses: bool,
    ) -> Result<SequenceValue<T>> {
        let items = self.sample_items(tracks, times, opts, poses)?;
        let k = self.next_step();
        let out = self.output::<T>(k, "out", items, true)?;
        let [offsets, key_times, keys] = tracks.buffers();
        let dst = &self.values[out.index];
        let d = Dispatch::new(
            &SAMPLE,
            SampleModes {
                opts,
                poses,
                per_item: false,
                per_track: false,
            },
            &SampleParams {
                ntracks: tracks.len() as u32,
                i0: 0,
                j0: 0,
            },
            items,
        )
        .bind(Bound::whole(SAMPLE.binding("offsets"), offsets.0, offsets.1))
        .bind(Bound::whole(SAMPLE.binding("times"), key_times.0, key_times.1))
        .bind(Bound::whole(SAMPLE.binding("keys"), keys.0, keys.1))
        .bind(Bound::whole(
            SAMPLE.binding("sample_times"),
            &self.times[times.index],
            4 * times.len as u64,
        ))
        .bind(Bound::whole(SAMPLE.binding("dst"), dst.raw(), dst.bytes));
        self.commands.push(Command::Dispatch(d));
        self.steps.push(StepInfo {
            name,
            checked: None,
            matrix_of: None,
        });
        Ok(out)
    }

    /// Samples uploaded rotation tracks at every time of `times`, as
    /// [`Gpu::sample_uploaded_tracks`]: result `[j * tracks.len() + i]` is track `i` at time `j`.
    pub fn sample_tracks(
        &mut self,
        tracks: &'b GpuTracks<'_>,
        times: SequenceTimes,
        opts: SampleOptions,
    ) -> Result<SequenceValue<Quat>> {
        self.push_sample("sample_tracks", tracks, times, opts, false)
    }

    /// Samples uploaded transform tracks as poses (`T * R * S`) at every time of `times`, as
    /// [`Gpu::sample_uploaded_poses`]: one pose of `tracks.len()` joints per time, pose after
    /// pose, which is the layout [`SequenceBuilder::local_to_model`] reads.
    pub fn sample_poses(
        &mut self,
        tracks: &'b GpuTracks<'_>,
        times: SequenceTimes,
        opts: SampleOptions,
    ) -> Result<SequenceValue<Mat4>> {
        self.push_sample("sample_poses", tracks, times, opts, true)
    }

    /// Model-space matrices of whole poses, as [`Gpu::local_to_model`]: `locals.len()` must be
    /// a multiple of `skeleton.len()`. The skeleton's tables are uploaded once, here. Locals
    /// from an input buffer are checked on the device (finite and affine) on every run; sampled
    /// poses are affine by construction.
    pub fn local_to_model(
        &mut self,
        skeleton: &Skeleton,
        locals: SequenceValue<Mat4>,
    ) -> Result<SequenceValue<Mat4>> {
        let k = self.next_step();
        let (sampled, bytes) = {
            let v = self.check_value(k, "locals", locals)?;
            (v.sampled, v.bytes)
        };
        self.check_binding(k, "locals", bytes)?;
        let n = skeleton.len();
        crate::ops::hierarchy::check_poses(&step_arg(k, "locals"), locals.len, n)?;
        if u32::try_from(locals.len).is_err() {
            return Err(Error::invalid(
                step_arg(k, "locals"),
                None,
                "more than u32::MAX matrices",
            ));
        }
        let parents = self.gpu.buffer_from(skeleton.table())?;
        let order = self.gpu.buffer_from(skeleton.order())?;
        let out = self.output::<Mat4>(k, "out", locals.len, sampled)?;
        let (src, dst) = (&self.values[locals.index], &self.values[out.index]);
        let mut d = Dispatch::new(
            &HIERARCHY,
            HierarchyModes {
                scheme: Scheme::Walk,
                locals: if sampled {
                    Locals::Sampled
                } else {
                    Locals::Matrices
                },
            },
            &HierarchyParams {
                joints: n as u32,
                level_begin: 0,
                level_end: 0,
            },
            locals.len,
        )
        .bind(Bound::whole(
            HIERARCHY.binding("parents"),
            parents.raw(),
            4 * n as u64,
        ))
        .bind(Bound::whole(
            HIERARCHY.binding("order"),
            order.raw(),
            4 * n as u64,
        ))
        .bind(Bound::whole(HIERARCHY.binding("src"), src.raw(), src.bytes))
        .bind(Bound::whole(HIERARCHY.binding("dst"), dst.raw(), dst.bytes));
        // One invocation walks a whole pose.
        d.unit = n.max(1) as u32;
        self.commands.push(Command::Dispatch(d));
        self.tables.push(parents);
        self.tables.push(order);
        self.steps.push(StepInfo {
            name: "local_to_model",
            checked: Some("locals"),
            matrix_of: None,
        });
        Ok(out)
    }

    /// `m * p` for every point, as [`Gpu::transform_points`]. `m` is a per-frame parameter:
    /// change it with [`Sequence::set_matrix`] on the returned value.
    pub fn transform_points(&mut self, m: &Mat4, points: SequenceValue<Vec3>) -> Result<SequenceValue<Vec3>> {
        let k = self.next_step();
        check_affine(m, &step_arg(k, "m"), None)?;
        let bytes = self.check_value(k, "points", points)?.bytes;
        self.check_binding(k, "points", bytes)?;
        let out = self.output::<Vec3>(k, "out", points.len, false)?;
        let (src, dst) = (&self.values[points.index], &self.values[out.index]);
        let d = Dispatch::new(&AFFINE, (), m, points.len)
            .bind(Bound::whole(AFFINE.binding("src"), src.raw(), src.bytes))
            .bind(Bound::whole(AFFINE.binding("dst"), dst.raw(), dst.bytes));
        self.commands.push(Command::Dispatch(d));
        self.steps.push(StepInfo {
            name: "transform_points",
            checked: None,
            matrix_of: Some(out.index),
        });
        Ok(out)
    }

    /// The recorded sequence, ready to run.
    pub fn build(self) -> Result<Sequence<'g, 'b>> {
        let state = self.gpu.sequence_state(self.commands.len())?;
        Ok(Sequence {
            gpu: self.gpu,
            id: self.id,
            state: Some(state),
            same: false,
            b: self,
        })
    }
}

/// `e` with its argument renamed, where it is an input error.
fn rename(e: Error, argument: &str) -> Error {
    match e {
        Error::InvalidInput { index, reason, .. } => Error::InvalidInput {
            argument: argument.to_string(),
            index,
            reason,
        },
        e => e,
    }
}

/// A recorded sequence of operations over device data: recorded with [`Gpu::sequence`] and
/// [`SequenceBuilder::build`], run with [`Sequence::run`] (one submission, one wait), its
/// per-frame parameters set between runs, its results read with [`Sequence::read`].
/// Intermediate results stay on the device. A run that changes no matrix submits the commands
/// recorded by the run before; [`Sequence::set_matrix`] makes the next run record them again.
/// `run` takes `&mut self`; several sequences may run at once on one `Gpu`.
///
/// Steps are checked when recorded: shapes that do not fit are [`Error::InvalidInput`] naming
/// the step (`steps[k].argument`). Parameters are checked when set. What only the device sees
/// (a non-affine matrix in an input buffer) fails the run with [`Error::InvalidInput`] naming
/// the step, the argument and the element.
///
/// ```no_run
/// # fn main() -> vkxform::Result<()> {
/// use vkxform::{Gpu, SampleOptions, Skeleton};
/// # let gpu = Gpu::new()?;
/// # let tracks: vkxform::TransformTracks = unimplemented!();
/// # let skeleton: Skeleton = unimplemented!();
/// let clip = gpu.upload_transform_tracks(&tracks)?;
/// let mut b = gpu.sequence();
/// let times = b.times(100)?; // one time per character
/// let locals = b.sample_poses(&clip, times, SampleOptions::default())?;
/// let model = b.local_to_model(&skeleton, locals)?;
/// let mut seq = b.build()?;
/// for frame in 0..60 {
///     let t: Vec<f32> = (0..100).map(|c| frame as f32 / 60.0 + c as f32 * 0.1).collect();
///     seq.set_times(times, &t)?;
///     seq.run()?;
///     let poses = seq.read(model)?; // 100 poses of the skeleton's joints
/// #   let _ = poses;
/// }
/// # Ok(())
/// # }
/// ```
pub struct Sequence<'g, 'b> {
    gpu: &'g Gpu,
    id: u64,
    /// `None` after a run timed out (the next run makes new objects).
    state: Option<SequenceState>,
    /// The state holds exactly this sequence's commands as they are.
    same: bool,
    b: SequenceBuilder<'g, 'b>,
}

impl std::fmt::Debug for Sequence<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sequence")
            .field("steps", &self.b.steps.len())
            .finish()
    }
}

impl<'g> Sequence<'g, '_> {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.b.steps.len()
    }

    /// True when no step was recorded.
    pub fn is_empty(&self) -> bool {
        self.b.steps.is_empty()
    }

    /// The `Gpu` it runs on.
    pub fn gpu(&self) -> &'g Gpu {
        self.gpu
    }

    /// Sets the sample times read by the next runs. `times` must have the parameter's length
    /// and be finite (the error names `times` and the first bad index).
    pub fn set_times(&mut self, handle: SequenceTimes, times: &[f32]) -> Result<()> {
        if handle.sequence != self.id {
            return Err(Error::invalid(
                "times",
                None,
                "the times belong to another sequence",
            ));
        }
        crate::error::check_len("times", times.len(), "the parameter", handle.len)?;
        crate::tracks::check_sample_times("times", times)?;
        let buf = &self.b.times[handle.index];
        let p = buf.mapped().expect("checked when made");
        // After a timeout the device may still read the times: wait for it first.
        self.gpu.settle_after_timeout();
        // SAFETY: the buffer holds `handle.len` floats, and no device work uses it: every run
        // waited for its work, and the device is idle after a timeout.
        unsafe { std::ptr::copy_nonoverlapping(times.as_ptr(), p.as_ptr().cast::<f32>(), times.len()) };
        self.gpu.flush(buf)
    }

    /// Sets the matrix of the `transform_points` step whose result is `step`, for the next
    /// runs. `m` must be finite and affine.
    pub fn set_matrix(&mut self, step: SequenceValue<Vec3>, m: &Mat4) -> Result<()> {
        let found = (step.sequence == self.id)
            .then(|| self.b.steps.iter().position(|s| s.matrix_of == Some(step.index)))
            .flatten();
        let Some(k) = found else {
            return Err(Error::invalid(
                "step",
                None,
                "not the result of a transform_points step of this sequence",
            ));
        };
        check_affine(m, &step_arg(k, "m"), None)?;
        let mut dispatch = 0;
        for c in &mut self.b.commands {
            if let Command::Dispatch(d) = c {
                if dispatch == k {
                    d.params = crate::exec::call::Params::of(m);
                }
                dispatch += 1;
            }
        }
        // Push constants are part of the recording.
        self.same = false;
        Ok(())
    }

    /// Runs every step, in order, as one submission, and waits for it. A device-side check
    /// that fails is [`Error::InvalidInput`] naming `steps[k].argument` and the element; the
    /// results are then unspecified until the next successful run.
    pub fn run(&mut self) -> Result<()> {
        let gpu = self.gpu;
        for v in &self.b.values {
            if let Slot::Input(b) = v.slot {
                gpu.flush(b)?;
            }
        }
        if self.state.is_none() {
            self.state = Some(gpu.sequence_state(self.b.commands.len())?);
            self.same = false;
        }
        let state = self.state.as_mut().expect("made above");
        match gpu.run_sequence_again(state, &self.b.commands, self.same) {
            Ok(()) => {
                self.same = true;
                for v in &self.b.values {
                    if let Slot::Owned(b) = &v.slot {
                        gpu.invalidate(b.raw())?;
                    }
                }
                Ok(())
            }
            Err(SequenceFault::Bad {
                dispatch,
                check,
                index,
            }) => {
                self.same = true;
                let step = &self.b.steps[dispatch];
                let kernel = match &self.b.commands[dispatch] {
                    Command::Dispatch(d) => d.kernel,
                    Command::Copy { .. } => unreachable!("a sequence records dispatches only"),
                };
                let reason = kernel
                    .checks
                    .get(check)
                    .map_or("rejected by the device", |c| c.reason);
                let argument = step.checked.unwrap_or("input");
                Err(Error::invalid(
                    step_arg(dispatch, argument),
                    Some(index),
                    format!("{reason} (step {dispatch}, {})", step.name),
                ))
            }
            Err(SequenceFault::Error(e)) => {
                if matches!(e, Error::Timeout { .. }) {
                    // The device may still run it: the state waits in the retirement list.
                    if let Some(s) = self.state.take() {
                        s.retire(gpu, Vec::new());
                    }
                }
                self.same = false;
                Err(e)
            }
        }
    }

    fn owned<T: bytemuck::Pod>(&self, v: SequenceValue<T>) -> Result<&ValueSlot<'g, '_>> {
        if v.sequence != self.id {
            return Err(Error::invalid(
                "value",
                None,
                "the value belongs to another sequence",
            ));
        }
        Ok(&self.b.values[v.index])
    }

    /// Copies `v` (after the last run) into `out`, which must have `v.len()` elements.
    pub fn read_into<T: bytemuck::Pod>(&self, v: SequenceValue<T>, out: &mut [T]) -> Result<()> {
        crate::error::check_len("out", out.len(), "value", v.len)?;
        let slot = self.owned(v)?;
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(out);
        match &slot.slot {
            Slot::Owned(b) => {
                if let Some(s) = b.as_slice() {
                    bytes.copy_from_slice(&bytemuck::cast_slice(s)[..bytes.len()]);
                } else {
                    let all = b.read()?;
                    bytes.copy_from_slice(&bytemuck::cast_slice(&all)[..bytes.len()]);
                }
                Ok(())
            }
            Slot::Input(_) => Err(Error::invalid(
                "value",
                None,
                "an input of the sequence: read it from its own buffer",
            )),
        }
    }

    /// `v` after the last run, as a new `Vec`.
    pub fn read<T: bytemuck::Pod>(&self, v: SequenceValue<T>) -> Result<Vec<T>> {
        let mut out = crate::mem::output_vec::<T>(v.len)?;
        self.read_into(v, &mut out)?;
        Ok(out)
    }
}

impl Drop for Sequence<'_, '_> {
    fn drop(&mut self) {
        // Every run waited for its work, except one that timed out, whose objects were
        // retired; other timed-out work may still run next to ours.
        self.gpu.settle_after_timeout();
        if let Some(s) = self.state.take() {
            s.destroy(self.gpu);
        }
    }
}

impl Drop for SequenceBuilder<'_, '_> {
    fn drop(&mut self) {
        if self.times.is_empty() {
            return;
        }
        self.gpu.settle_after_timeout();
        for b in self.times.drain(..) {
            self.gpu.free_buffer(b);
        }
    }
}
