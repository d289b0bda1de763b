//! The one generic path every operation uses: run a kernel over streamed buffers, in chunks.
//!
//! An operation describes a [`Job`]: the kernel, its push-constant parameters, the number of
//! items and, per binding, the caller's bytes and the stride of one item. `Gpu::run` then
//!
//! 1. sizes chunks so that each binding stays within `maxStorageBufferRange` and two slots fit
//!    the memory budget,
//! 2. takes up to two slots from the pool, and for each chunk in turn copies the inputs in,
//!    records the (staging copies,) dispatches and barriers, and submits,
//! 3. splits a chunk into several dispatches with a base offset when it needs more workgroups
//!    than `maxComputeWorkGroupCount` allows,
//! 4. while the device works on one chunk, finishes the previous one: waits (with the timeout),
//!    checks the status buffer for bad input, and copies the outputs out.
//!
//! Outputs are written only after their chunk succeeded; a failed call discards the rest.

use crate::buffer::GpuBuffer;
use crate::error::{Error, Result, VkContext};
use crate::gpu::Gpu;
use crate::kernels::{Kernel, Modes, MAX_BINDINGS, PUSH_BYTES, PUSH_HEADER_BYTES};
use crate::memory::{align_up, Allocation, Placement};
use crate::working_set::Slot;
use ash::vk;
use std::sync::atomic::Ordering;

/// A streamed input at descriptor binding `binding` (1..): the caller's bytes, or (when
/// `resident` is set, and `bytes` is empty) a device buffer bound in place chunk by chunk.
pub(crate) struct Input<'a> {
    pub(crate) binding: u32,
    pub(crate) bytes: &'a [u8],
    pub(crate) stride: usize,
    pub(crate) resident: Option<&'a Allocation>,
    /// Byte offset of item 0 inside `resident`.
    pub(crate) resident_offset: u64,
}

/// A streamed output at descriptor binding `binding` (1..), host bytes or a resident buffer.
pub(crate) struct Output<'a> {
    pub(crate) binding: u32,
    pub(crate) bytes: &'a mut [u8],
    pub(crate) stride: usize,
    pub(crate) resident: Option<&'a Allocation>,
    /// Byte offset of item 0 inside `resident`.
    pub(crate) resident_offset: u64,
}

impl<'a> Input<'a> {
    /// The caller's slice at `binding`.
    pub(crate) fn host<T: bytemuck::Pod>(binding: u32, data: &'a [T]) -> Self {
        Input {
            binding,
            bytes: bytemuck::cast_slice(data),
            stride: std::mem::size_of::<T>(),
            resident: None,
            resident_offset: 0,
        }
    }

    /// A resident buffer at `binding`.
    pub(crate) fn buffer<T: bytemuck::Pod>(binding: u32, b: &'a GpuBuffer<'_, T>) -> Self {
        Input {
            binding,
            bytes: &[],
            stride: std::mem::size_of::<T>(),
            resident: Some(&b.alloc),
            resident_offset: 0,
        }
    }
}

impl<'a> Output<'a> {
    /// The caller's slice at `binding`.
    pub(crate) fn host<T: bytemuck::Pod>(binding: u32, data: &'a mut [T]) -> Self {
        Output {
            binding,
            stride: std::mem::size_of::<T>(),
            bytes: bytemuck::cast_slice_mut(data),
            resident: None,
            resident_offset: 0,
        }
    }

    /// A resident buffer at `binding` (taken `&mut` by the public API).
    pub(crate) fn buffer<T: bytemuck::Pod>(binding: u32, b: &'a GpuBuffer<'_, T>) -> Self {
        Output {
            binding,
            bytes: &mut [],
            stride: std::mem::size_of::<T>(),
            resident: Some(&b.alloc),
            resident_offset: 0,
        }
    }
}

impl Job<'_> {
    /// `(binding, stride, resident buffer)` of every streamed binding.
    fn streams(&self) -> impl Iterator<Item = (u32, usize, Option<&Allocation>)> + '_ {
        self.inputs
            .iter()
            .map(|i| (i.binding, i.stride, i.resident))
            .chain(self.outputs.iter().map(|o| (o.binding, o.stride, o.resident)))
    }

    /// Byte offset of item 0 of the resident stream at `binding`.
    fn resident_offset(&self, binding: u32) -> u64 {
        self.inputs
            .iter()
            .filter(|i| i.binding == binding)
            .map(|i| i.resident_offset)
            .chain(
                self.outputs
                    .iter()
                    .filter(|o| o.binding == binding)
                    .map(|o| o.resident_offset),
            )
            .next()
            .unwrap_or(0)
    }

    fn has_resident(&self) -> bool {
        self.streams().any(|s| s.2.is_some())
    }
}

/// Data every item may read (e.g. keyframe tracks), bound whole at `binding` for the whole call.
#[derive(Clone, Copy)]
pub(crate) struct Constant<'a> {
    pub(crate) binding: u32,
    pub(crate) bytes: &'a [u8],
    /// A device buffer bound instead of uploading `bytes` (then empty): the buffer and the
    /// bytes of it to bind.
    pub(crate) resident: Option<(&'a Allocation, u64)>,
}

impl<'a> Constant<'a> {
    /// Host bytes at `binding`, uploaded for the call.
    pub(crate) fn host(binding: u32, bytes: &'a [u8]) -> Self {
        Constant {
            binding,
            bytes,
            resident: None,
        }
    }

    /// Bytes the binding spans.
    fn len(&self) -> u64 {
        self.resident.map_or(self.bytes.len() as u64, |r| r.1)
    }
}

/// Rewrites the kernel parameters for the chunk that starts at the given item.
pub(crate) type PerChunk<'a> = &'a (dyn Fn(usize, &mut [u8]) + Sync);

/// How to report an item the kernel flagged through the status buffer.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BadItem {
    /// Argument named in the error.
    pub(crate) argument: &'static str,
    /// Why the item was rejected.
    pub(crate) reason: &'static str,
}

/// One run of a kernel over `items` items.
pub(crate) struct Job<'a> {
    pub(crate) kernel: Kernel,
    /// The kernel's mode specialization constants.
    pub(crate) modes: Modes,
    /// Push-constant bytes after the header (at most `PUSH_BYTES - PUSH_HEADER_BYTES`).
    pub(crate) params: &'a [u8],
    pub(crate) items: usize,
    pub(crate) inputs: Vec<Input<'a>>,
    pub(crate) outputs: Vec<Output<'a>>,
    /// Whole buffers bound for every chunk.
    pub(crate) constants: Vec<Constant<'a>>,
    /// Per-chunk parameter hook (after `params` are copied in).
    pub(crate) per_chunk: Option<PerChunk<'a>>,
    /// Set when the kernel validates items; `None` ignores the status buffer.
    pub(crate) bad_item: Option<BadItem>,
}

/// Constant data of one call, uploaded once and bound whole.
struct Constants {
    device: Allocation,
    staging: Option<Allocation>,
    /// `(binding, offset, bytes)` of each constant.
    ranges: Vec<(u32, u64, u64)>,
    /// Whether the staging copy still has to be recorded (into the first chunk).
    copy_pending: bool,
}

/// Byte layout of one chunk inside a slot.
#[derive(Debug, Clone)]
struct ChunkLayout {
    /// Offset of each binding, by binding number minus one.
    offsets: Vec<u64>,
    strides: Vec<u64>,
}

impl ChunkLayout {
    /// Copies of the first `len` items of each binding in `bindings`, between the same offsets
    /// of the slot's staging and device buffers.
    fn copy_regions(&self, bindings: impl Iterator<Item = u32>, len: usize) -> Vec<vk::BufferCopy> {
        bindings
            .map(|b| {
                let k = b as usize - 1;
                vk::BufferCopy::default()
                    .src_offset(self.offsets[k])
                    .dst_offset(self.offsets[k])
                    .size(self.strides[k] * len as u64)
            })
            .collect()
    }

    fn new(strides: &[u64], items: u64, align: u64) -> (Self, u64) {
        let mut offsets = Vec::with_capacity(strides.len());
        let mut end = 0;
        for s in strides {
            let off = align_up(end, align);
            offsets.push(off);
            end = off + s * items;
        }
        (
            ChunkLayout {
                offsets,
                strides: strides.to_vec(),
            },
            align_up(end.max(1), align),
        )
    }
}

/// How a job is cut into chunks.
struct Plan {
    chunk: usize,
    chunks: usize,
    layout: ChunkLayout,
    capacity: u64,
    /// Device bytes of the job's uploaded constants.
    constant_bytes: u64,
}

/// A slot in use by one call, and the chunk it is working on.
struct InFlight {
    slot: Slot,
    /// `(first item, item count)` of the submitted chunk.
    pending: Option<(usize, usize)>,
}

impl Gpu {
    /// Chunk size in items for a job with these strides: the largest multiple of `unit` such
    /// that every binding fits `maxStorageBufferRange` and `slots` slots fit the budget.
    fn chunk_items(
        &self,
        strides: &[u64],
        host_strides: &[u64],
        unit: u64,
        slots: u64,
        constant_bytes: u64,
    ) -> u64 {
        let by_binding = strides
            .iter()
            .filter(|s| **s > 0)
            .map(|s| self.limits.max_binding_bytes / s)
            .min()
            .unwrap_or(0);
        let host_bytes: u64 = host_strides.iter().sum();
        if host_bytes == 0 {
            return by_binding.min(1 << 28) / unit * unit;
        }
        let per_slot = self.options.memory_budget.saturating_sub(constant_bytes) / slots;
        let status_and_slack = 256 + self.limits.offset_align * (strides.len() as u64 + 1);
        let capacity = if self.memory.direct {
            per_slot
        } else {
            per_slot / 2
        };
        // One slot is one allocation: keep it within maxMemoryAllocationSize.
        let capacity = capacity.min(self.limits.max_allocation);
        let by_budget = capacity.saturating_sub(status_and_slack) / host_bytes;
        let items = by_binding.min(by_budget).min(1 << 28);
        items / unit * unit
    }

    /// Device bytes the constants of a job take (twice that when staged).
    fn constant_bytes(&self, constants: &[Constant<'_>]) -> u64 {
        let bytes: u64 = constants
            .iter()
            .filter(|c| c.resident.is_none())
            .map(|c| align_up(c.bytes.len().max(4) as u64, self.limits.offset_align))
            .sum();
        if self.memory.direct {
            bytes
        } else {
            2 * bytes
        }
    }

    /// Uploads the constants of a job into one allocation (plus staging where needed).
    fn upload_constants(&self, constants: &[Constant<'_>]) -> Result<Option<Constants>> {
        let constants: Vec<&Constant<'_>> = constants.iter().filter(|c| c.resident.is_none()).collect();
        if constants.is_empty() {
            return Ok(None);
        }
        let mut ranges = Vec::with_capacity(constants.len());
        let mut end = 0;
        for c in &constants {
            let off = align_up(end, self.limits.offset_align);
            let len = c.bytes.len().max(4) as u64;
            ranges.push((c.binding, off, len));
            end = off + len;
        }
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let d = &self.device;
        let (device, staging) = if self.memory.direct {
            (
                Allocation::new(d, &self.memory, &self.counters, end, usage, Placement::Direct)?,
                None,
            )
        } else {
            let dev = Allocation::new(
                d,
                &self.memory,
                &self.counters,
                end,
                usage,
                Placement::DeviceLocal,
            )?;
            match Allocation::new(
                d,
                &self.memory,
                &self.counters,
                end,
                vk::BufferUsageFlags::TRANSFER_SRC,
                Placement::Staging,
            ) {
                Ok(s) => (dev, Some(s)),
                Err(e) => {
                    unsafe { dev.destroy(d, &self.counters) };
                    return Err(e);
                }
            }
        };
        let host = staging.as_ref().unwrap_or(&device);
        if let Some(p) = host.mapped {
            for (c, (_, off, _)) in constants.iter().zip(&ranges) {
                // SAFETY: the allocation spans `end` bytes and each range lies inside it.
                unsafe { copy_bytes(c.bytes.as_ptr(), p.as_ptr().add(*off as usize), c.bytes.len()) };
            }
        }
        let flushed = host.flush(d);
        let copy_pending = staging.is_some();
        let consts = Constants {
            device,
            staging,
            ranges,
            copy_pending,
        };
        if let Err(e) = flushed {
            self.free_constants(consts);
            return Err(e);
        }
        if consts.staging.as_ref().unwrap_or(&consts.device).mapped.is_none() {
            self.free_constants(consts);
            return Err(Error::Unsupported {
                what: "mapped memory for constant data".into(),
            });
        }
        Ok(Some(consts))
    }

    fn free_constants(&self, c: Constants) {
        unsafe {
            c.device.destroy(&self.device, &self.counters);
            if let Some(s) = &c.staging {
                s.destroy(&self.device, &self.counters);
            }
        }
    }

    /// Chunking of `job`: chunk size, chunk count and the layout of one chunk in a slot.
    fn plan(&self, job: &Job<'_>) -> Result<Plan> {
        let n = job.items;
        let nbind = job
            .inputs
            .iter()
            .map(|i| i.binding)
            .chain(job.outputs.iter().map(|o| o.binding))
            .chain(job.constants.iter().map(|c| c.binding))
            .max()
            .unwrap_or(0) as usize;
        if nbind + 1 > MAX_BINDINGS as usize || job.params.len() + PUSH_HEADER_BYTES > PUSH_BYTES as usize {
            return Err(Error::Unsupported {
                what: format!(
                    "{:?}: more bindings or parameters than the shared layout holds",
                    job.kernel
                ),
            });
        }
        let unit = u64::from(self.kernels.items_per_invocation(job.kernel));
        let mut strides = vec![0u64; nbind];
        let bindings = job.streams().map(|(b, stride, _)| (b, stride));
        for c in &job.constants {
            if c.len() > self.limits.max_binding_bytes {
                return Err(Error::Unsupported {
                    what: format!(
                        "{:?}: {} bytes of constant data exceed the device's maxStorageBufferRange of {} bytes",
                        job.kernel,
                        c.len(),
                        self.limits.max_binding_bytes
                    ),
                });
            }
        }
        for (b, stride) in bindings {
            match strides.get_mut((b as usize).wrapping_sub(1)) {
                Some(s) if *s == 0 && stride > 0 => *s = stride as u64,
                _ => {
                    return Err(Error::Unsupported {
                        what: format!("{:?}: each binding must be 1.. and used once", job.kernel),
                    })
                }
            }
        }
        // Resident buffers are bound at `chunk start * stride`, which must be a multiple of
        // minStorageBufferOffsetAlignment: make chunks a multiple of the items that takes.
        let mut unit = unit;
        let mut host_strides = strides.clone();
        for (b, stride, resident) in job.streams() {
            if resident.is_some() {
                let stride = stride as u64;
                let a = self.limits.storage_align;
                unit = lcm(unit, a / gcd(a, stride));
                host_strides[b as usize - 1] = 0;
            }
        }
        let constant_bytes = self.constant_bytes(&job.constants);
        let mut chunk = self.chunk_items(&strides, &host_strides, unit, 2, constant_bytes);
        if chunk == 0 {
            chunk = self.chunk_items(&strides, &host_strides, unit, 1, constant_bytes);
        }
        if chunk == 0 {
            return Err(Error::invalid(
                "memory_budget",
                None,
                format!(
                    "{} bytes cannot hold one chunk of {unit} items ({} bytes per item)",
                    self.options.memory_budget,
                    strides.iter().sum::<u64>()
                ),
            ));
        }
        let chunk = chunk.min(align_up(n.max(1) as u64, unit)) as usize;
        let (layout, capacity) = ChunkLayout::new(&host_strides, chunk as u64, self.limits.offset_align);
        Ok(Plan {
            chunk,
            chunks: n.div_ceil(chunk),
            layout,
            capacity,
            constant_bytes,
        })
    }

    /// Like [`Gpu::run`], but the outputs are written only if the whole job succeeds: a job of
    /// several chunks streams into temporary buffers that are copied out at the end. Used where
    /// the outputs belong to the caller.
    pub(crate) fn run_all_or_nothing(&self, mut job: Job<'_>) -> Result<()> {
        if self.plan(&job)?.chunks <= 1 {
            return self.run_with(job, false);
        }
        let outputs = std::mem::take(&mut job.outputs);
        let mut temps: Vec<Vec<u8>> = outputs.iter().map(|o| vec![0u8; o.bytes.len()]).collect();
        let staged = temps
            .iter_mut()
            .zip(&outputs)
            .map(|(t, o)| Output {
                binding: o.binding,
                bytes: t.as_mut_slice(),
                stride: o.stride,
                resident: o.resident,
                resident_offset: o.resident_offset,
            })
            .collect();
        self.run(Job {
            outputs: staged,
            ..job
        })?;
        for (o, t) in outputs.into_iter().zip(temps) {
            o.bytes.copy_from_slice(&t);
        }
        Ok(())
    }

    /// Runs `job` to completion (see the module doc). Outputs of chunks that finished before an
    /// error stay written.
    ///
    /// Where `VK_EXT_external_memory_host` is available, large host slices are imported and read
    /// or written in place instead of being copied: the items that fill whole kernel units run
    /// on the imported memory, the remaining tail (fewer than one unit) through the copy path,
    /// so no kernel touches caller memory past the slice.
    pub(crate) fn run(&self, job: Job<'_>) -> Result<()> {
        self.run_with(job, true)
    }

    /// [`Gpu::run`]; `import_outputs: false` keeps outputs on the copy path (used where the
    /// outputs are the caller's and must stay untouched if the call fails).
    fn run_with(&self, job: Job<'_>, import_outputs: bool) -> Result<()> {
        let Some(import) = &self.host_import else {
            return self.run_streams(job);
        };
        let unit = self.kernels.items_per_invocation(job.kernel) as usize;
        let main = job.items / unit * unit;
        let min = self.options.zero_copy_min_bytes.max(1);
        let wanted = |bytes: usize, resident: bool| !resident && bytes >= min;
        // A per-chunk hook needs chunk starts counted from item 0, which a separate tail job
        // does not have.
        if main == 0
            || (job.per_chunk.is_some() && main < job.items)
            || !(job
                .inputs
                .iter()
                .any(|i| wanted(i.bytes.len(), i.resident.is_some()))
                || (import_outputs
                    && job
                        .outputs
                        .iter()
                        .any(|o| wanted(o.bytes.len(), o.resident.is_some()))))
        {
            return self.run_streams(job);
        }
        if !import_outputs && main < job.items {
            // The imported part would write the caller's outputs before the tail has run.
            return self.run_streams(job);
        }
        let align = self.limits.storage_align.max(16);
        let try_import = |ptr: *const u8, len: usize| -> Result<Option<(Allocation, u64)>> {
            // SAFETY: the slice is borrowed for the whole call, and every path out of this
            // function waits until the device no longer uses the import (see below).
            match unsafe { Allocation::import_host(&self.device, &self.memory, import, ptr, len) }? {
                Some((a, off)) if off % align == 0 => Ok(Some((a, off))),
                Some((a, _)) => {
                    unsafe { a.destroy(&self.device, &self.counters) };
                    Ok(None)
                }
                None => Ok(None),
            }
        };
        let mut imports: Vec<Option<(Allocation, u64)>> = Vec::new();
        let mut failed = None;
        let host_streams = job
            .inputs
            .iter()
            .map(|i| (i.bytes.as_ptr(), i.stride, i.resident.is_some(), i.bytes.len()))
            .chain(job.outputs.iter().map(|o| {
                // Outputs that must not be imported count as resident (skipped) here.
                (
                    o.bytes.as_ptr(),
                    o.stride,
                    o.resident.is_some() || !import_outputs,
                    o.bytes.len(),
                )
            }));
        for (ptr, stride, resident, len) in host_streams {
            imports.push(if failed.is_none() && wanted(len, resident) {
                match try_import(ptr, main * stride) {
                    Ok(i) => i,
                    Err(e) => {
                        failed = Some(e);
                        None
                    }
                }
            } else {
                None
            });
        }
        let free_imports = |imports: Vec<Option<(Allocation, u64)>>| {
            for (a, _) in imports.into_iter().flatten() {
                unsafe { a.destroy(&self.device, &self.counters) };
            }
        };
        if let Some(e) = failed {
            free_imports(imports);
            return Err(e);
        }
        if imports.iter().all(Option::is_none) {
            return self.run_streams(job);
        }
        let timeouts_before = self.timed_out.load(Ordering::SeqCst);
        let imported: u64 = imports.iter().flatten().map(|(a, _)| a.size()).sum();
        self.counters.imported.fetch_add(imported, Ordering::SeqCst);

        let Job {
            kernel,
            modes,
            params,
            items,
            inputs,
            outputs,
            constants,
            per_chunk,
            bad_item,
        } = job;
        let nin = inputs.len();
        let mut main_inputs = Vec::with_capacity(nin);
        let mut tail_inputs = Vec::with_capacity(nin);
        for (k, i) in inputs.into_iter().enumerate() {
            let (head, tail) = if i.resident.is_some() {
                (i.bytes, i.bytes)
            } else {
                i.bytes.split_at(main * i.stride)
            };
            let (resident, resident_offset) = match &imports[k] {
                Some((a, off)) => (Some(a), *off),
                None => (i.resident, i.resident_offset),
            };
            let tail_offset = i.resident_offset + (main * i.stride) as u64;
            main_inputs.push(Input {
                binding: i.binding,
                bytes: if imports[k].is_some() { &[] } else { head },
                stride: i.stride,
                resident,
                resident_offset,
            });
            tail_inputs.push(Input {
                binding: i.binding,
                bytes: tail,
                stride: i.stride,
                resident: i.resident,
                resident_offset: tail_offset,
            });
        }
        let mut main_outputs = Vec::with_capacity(outputs.len());
        let mut tail_outputs = Vec::with_capacity(outputs.len());
        for (k, o) in outputs.into_iter().enumerate() {
            let k = nin + k;
            let Output {
                binding,
                bytes,
                stride,
                resident: o_resident,
                resident_offset: o_offset,
            } = o;
            let (head, tail) = if o_resident.is_some() {
                (&mut [][..], bytes)
            } else {
                bytes.split_at_mut(main * stride)
            };
            let (resident, resident_offset) = match &imports[k] {
                Some((a, off)) => (Some(a), *off),
                None => (o_resident, o_offset),
            };
            main_outputs.push(Output {
                binding,
                bytes: if imports[k].is_some() { &mut [] } else { head },
                stride,
                resident,
                resident_offset,
            });
            tail_outputs.push(Output {
                binding,
                bytes: tail,
                stride,
                resident: o_resident,
                resident_offset: o_offset + (main * stride) as u64,
            });
        }
        let tail_constants = constants.clone();
        let mut result = self.run_streams(Job {
            kernel,
            modes,
            params,
            items: main,
            inputs: main_inputs,
            outputs: main_outputs,
            constants,
            per_chunk,
            bad_item,
        });
        if self.timed_out.load(Ordering::SeqCst) != timeouts_before {
            // A wait timed out (here or during clean-up): the device may still read or write
            // the caller's memory, and must finish before the borrow ends, however long that
            // takes.
            self.wait_queue_idle();
        }
        free_imports(imports);
        if result.is_ok() && main < items {
            result = self
                .run_streams(Job {
                    kernel,
                    modes,
                    params,
                    items: items - main,
                    inputs: tail_inputs,
                    outputs: tail_outputs,
                    constants: tail_constants,
                    per_chunk: None,
                    bad_item,
                })
                .map_err(|e| match e {
                    Error::InvalidInput {
                        argument,
                        index: Some(i),
                        reason,
                    } => Error::InvalidInput {
                        argument,
                        index: Some(i + main),
                        reason,
                    },
                    e => e,
                });
        }
        result
    }

    /// [`Gpu::run`] without imports: every host stream goes through the slots.
    fn run_streams(&self, job: Job<'_>) -> Result<()> {
        self.reclaim_stuck_constants();
        let n = job.items;
        if n == 0 {
            return Ok(());
        }
        // Creates the pipeline of a mode not used before, before anything else is touched.
        self.kernels.pipeline(&self.device, job.kernel, job.modes)?;
        debug_assert!(job
            .inputs
            .iter()
            .all(|i| i.resident.is_some() || i.bytes.len() == n * i.stride));
        debug_assert!(job
            .outputs
            .iter()
            .all(|o| o.resident.is_some() || o.bytes.len() == n * o.stride));
        let Plan {
            chunk,
            chunks,
            layout,
            capacity,
            constant_bytes,
        } = self.plan(&job)?;

        // The first slot and the constants are reserved together (no hold-and-wait).
        let mut slots: Vec<InFlight> = Vec::with_capacity(2);
        let first = self.pool.acquire(self, capacity, true, constant_bytes)?;
        slots.extend(first.map(|slot| InFlight { slot, pending: None }));
        let mut constants = match self.upload_constants(&job.constants) {
            Ok(c) => c,
            Err(e) => {
                for s in slots {
                    self.pool.release(s.slot);
                }
                self.pool.unreserve_bytes(constant_bytes);
                return Err(e);
            }
        };
        let mut result = Ok(());
        if chunks > 1 {
            match self.pool.acquire(self, capacity, false, 0) {
                Ok(Some(slot)) => slots.push(InFlight { slot, pending: None }),
                Ok(None) => {}
                Err(e) => result = Err(e),
            }
        }
        let mut job = job;
        if result.is_ok() {
            // Resident buffers are borrowed for the whole call: one flush covers every chunk.
            result = job
                .streams()
                .filter_map(|(_, _, resident)| resident)
                .try_for_each(|r| r.flush(&self.device));
        }
        if result.is_ok() {
            result = self.stream(&mut job, &layout, chunk, chunks, &mut slots, constants.as_mut());
        }
        // Whatever happened, no slot goes back while the device may still use it.
        let mut stuck = false;
        for s in slots {
            if s.pending.is_some() {
                // After a timeout, do not wait a second time: keep the slot aside until its
                // fence signals.
                let waited = if matches!(result, Err(Error::Timeout { .. })) {
                    Err(Error::Timeout {
                        timeout: self.options.timeout,
                        during: "a chunk".into(),
                    })
                } else {
                    self.wait_fence(s.slot.fence, "finishing after an error")
                };
                match waited {
                    Ok(()) => self.pool.release(s.slot),
                    Err(e) => {
                        stuck = true;
                        self.pool.release_stuck(s.slot);
                        if result.is_ok() {
                            result = Err(e);
                        }
                    }
                }
            } else {
                self.pool.release(s.slot);
            }
        }
        if let Some(c) = constants {
            if stuck {
                // The device may still read them; they are freed when the `Gpu` is dropped.
                if let Ok(mut v) = self.stuck_constants.lock() {
                    let mut allocs = vec![c.device];
                    allocs.extend(c.staging);
                    v.push((allocs, constant_bytes));
                }
            } else {
                self.free_constants(c);
                self.pool.unreserve_bytes(constant_bytes);
            }
        }
        result
    }

    fn stream(
        &self,
        job: &mut Job<'_>,
        layout: &ChunkLayout,
        chunk: usize,
        chunks: usize,
        slots: &mut [InFlight],
        mut constants: Option<&mut Constants>,
    ) -> Result<()> {
        let n = job.items;
        for c in 0..chunks {
            let s = c % slots.len();
            if slots[s].pending.is_some() {
                self.finish(job, layout, &mut slots[s])?;
            }
            let start = c * chunk;
            let len = chunk.min(n - start);
            self.submit(job, layout, &slots[s].slot, start, len, constants.as_deref_mut())?;
            slots[s].pending = Some((start, len));
        }
        // Finish in submission order so the lowest bad index is the one reported.
        let order: Vec<usize> = (0..slots.len()).map(|k| (chunks + k) % slots.len()).collect();
        for s in order {
            if slots[s].pending.is_some() {
                self.finish(job, layout, &mut slots[s])?;
            }
        }
        Ok(())
    }

    /// Waits for `fence` with the configured timeout; a timeout is counted in `timed_out`.
    pub(crate) fn wait_fence(&self, fence: vk::Fence, during: &str) -> Result<()> {
        let ns = u64::try_from(self.options.timeout.as_nanos()).unwrap_or(u64::MAX);
        match unsafe { self.device.wait_for_fences(&[fence], true, ns) } {
            Ok(()) => Ok(()),
            Err(vk::Result::TIMEOUT) => {
                self.timed_out.fetch_add(1, Ordering::SeqCst);
                Err(Error::Timeout {
                    timeout: self.options.timeout,
                    during: during.to_string(),
                })
            }
            Err(r) => Err(Error::vk("vkWaitForFences", during, r)),
        }
    }

    /// Copies the inputs of items `start..start + len` in, records and submits the chunk.
    fn submit(
        &self,
        job: &Job<'_>,
        layout: &ChunkLayout,
        slot: &Slot,
        start: usize,
        len: usize,
        constants: Option<&mut Constants>,
    ) -> Result<()> {
        let during = "submitting a chunk";
        let d = &self.device;
        let host = slot.staging.as_ref().unwrap_or(&slot.device);
        let Some(host_ptr) = host.mapped else {
            return Err(Error::Unsupported {
                what: "mapped streaming memory".into(),
            });
        };
        for input in job.inputs.iter().filter(|i| i.resident.is_none()) {
            let k = input.binding as usize - 1;
            let src = &input.bytes[start * input.stride..(start + len) * input.stride];
            // SAFETY: the slot's mapping spans `capacity` bytes and the layout keeps every binding
            // inside it; this call holds the slot exclusively and its previous work has finished.
            unsafe {
                copy_bytes(
                    src.as_ptr(),
                    host_ptr.as_ptr().add(layout.offsets[k] as usize),
                    src.len(),
                );
            }
        }
        host.flush(d)?;
        if let Some(p) = slot.status.mapped {
            unsafe { p.as_ptr().cast::<u32>().write(u32::MAX) };
        }
        slot.status.flush(d)?;

        let unit = self.kernels.items_per_invocation(job.kernel) as usize;
        let padded = len.div_ceil(unit) * unit;
        let nbind = layout.offsets.len();
        let mut infos = Vec::with_capacity(MAX_BINDINGS as usize);
        infos.push(
            vk::DescriptorBufferInfo::default()
                .buffer(slot.status.buffer)
                .offset(0)
                .range(vk::WHOLE_SIZE),
        );
        for k in 0..nbind {
            let resident = job
                .streams()
                .find(|s| s.0 as usize == k + 1)
                .and_then(|(b, stride, r)| {
                    r.map(|r| {
                        (
                            r.buffer,
                            job.resident_offset(b) + (start * stride) as u64,
                            (padded * stride) as u64,
                        )
                    })
                });
            let resident_constant = job
                .constants
                .iter()
                .find(|c| c.binding as usize == k + 1)
                .and_then(|c| c.resident)
                .map(|(a, len)| (a.buffer, 0, len.max(4)));
            let constant = resident.or(resident_constant).or_else(|| {
                constants.as_ref().and_then(|c| {
                    c.ranges
                        .iter()
                        .find(|r| r.0 as usize == k + 1)
                        .map(|r| (c.device.buffer, r.1, r.2))
                })
            });
            // A binding the job leaves out (stride 0) points at the status buffer; the kernel
            // does not read it for this job.
            infos.push(if let Some((buffer, offset, range)) = constant {
                vk::DescriptorBufferInfo::default()
                    .buffer(buffer)
                    .offset(offset)
                    .range(range)
            } else if layout.strides[k] == 0 {
                infos[0]
            } else {
                vk::DescriptorBufferInfo::default()
                    .buffer(slot.device.buffer)
                    .offset(layout.offsets[k])
                    .range(layout.strides[k] * padded as u64)
            });
        }
        while infos.len() < MAX_BINDINGS as usize {
            infos.push(infos[0]);
        }
        let writes: Vec<_> = infos
            .iter()
            .enumerate()
            .map(|(b, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(slot.set)
                    .dst_binding(b as u32)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(std::slice::from_ref(info))
            })
            .collect();
        unsafe { d.update_descriptor_sets(&writes, &[]) };

        let cmd = slot.cmd;
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .ctx("vkResetCommandBuffer", during)?;
            d.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .ctx("vkBeginCommandBuffer", during)?;
            if let Some(c) = constants {
                if let (true, Some(staging)) = (c.copy_pending, &c.staging) {
                    let regions: Vec<_> = c
                        .ranges
                        .iter()
                        .map(|r| {
                            vk::BufferCopy::default()
                                .src_offset(r.1)
                                .dst_offset(r.1)
                                .size(r.2)
                        })
                        .collect();
                    d.cmd_copy_buffer(cmd, staging.buffer, c.device.buffer, &regions);
                    // Later submissions on this queue are ordered after this barrier too.
                    barrier(
                        d,
                        cmd,
                        (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
                        (
                            vk::PipelineStageFlags::COMPUTE_SHADER,
                            vk::AccessFlags::SHADER_READ,
                        ),
                    );
                    c.copy_pending = false;
                }
            }
            if job.has_resident() {
                // Earlier calls may have written these buffers (or read them, for outputs).
                barrier(
                    d,
                    cmd,
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
                        vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_WRITE,
                    ),
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                    ),
                );
            }
            let host_inputs: Vec<&Input<'_>> = job.inputs.iter().filter(|i| i.resident.is_none()).collect();
            if let (Some(staging), false) = (&slot.staging, host_inputs.is_empty()) {
                let regions = layout.copy_regions(host_inputs.iter().map(|i| i.binding), len);
                d.cmd_copy_buffer(cmd, staging.buffer, slot.device.buffer, &regions);
                barrier(
                    d,
                    cmd,
                    (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_READ,
                    ),
                );
            }
            d.cmd_bind_pipeline(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.kernels.pipeline(d, job.kernel, job.modes)?,
            );
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.kernels.layout,
                0,
                &[slot.set],
                &[],
            );
            let local = self.kernels.local_size as usize;
            let units = padded / unit;
            let per_dispatch = self.limits.max_groups as usize * local;
            let mut push = [0u8; PUSH_BYTES as usize];
            push[4..8].copy_from_slice(&(len as u32).to_ne_bytes());
            push[PUSH_HEADER_BYTES..PUSH_HEADER_BYTES + job.params.len()].copy_from_slice(job.params);
            if let Some(hook) = job.per_chunk {
                hook(start, &mut push[PUSH_HEADER_BYTES..]);
            }
            let mut base = 0;
            while base < units {
                if base > 0 {
                    barrier(
                        d,
                        cmd,
                        (
                            vk::PipelineStageFlags::COMPUTE_SHADER,
                            vk::AccessFlags::SHADER_WRITE,
                        ),
                        (
                            vk::PipelineStageFlags::COMPUTE_SHADER,
                            vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                        ),
                    );
                }
                let this = (units - base).min(per_dispatch);
                push[0..4].copy_from_slice(&(base as u32).to_ne_bytes());
                d.cmd_push_constants(cmd, self.kernels.layout, vk::ShaderStageFlags::COMPUTE, 0, &push);
                d.cmd_dispatch(cmd, this.div_ceil(local) as u32, 1, 1);
                base += this;
            }
            let host_outputs: Vec<&Output<'_>> =
                job.outputs.iter().filter(|o| o.resident.is_none()).collect();
            if let (Some(staging), false) = (&slot.staging, host_outputs.is_empty()) {
                barrier(
                    d,
                    cmd,
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_WRITE,
                    ),
                    (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ),
                );
                let regions = layout.copy_regions(host_outputs.iter().map(|o| o.binding), len);
                d.cmd_copy_buffer(cmd, slot.device.buffer, staging.buffer, &regions);
                barrier(
                    d,
                    cmd,
                    (
                        vk::PipelineStageFlags::TRANSFER | vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::TRANSFER_WRITE | vk::AccessFlags::SHADER_WRITE,
                    ),
                    (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
                );
            } else {
                barrier(
                    d,
                    cmd,
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_WRITE,
                    ),
                    (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
                );
            }
            d.end_command_buffer(cmd).ctx("vkEndCommandBuffer", during)?;
            d.reset_fences(&[slot.fence]).ctx("vkResetFences", during)?;
            let cmds = [cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&cmds);
            let queue = self.queue.lock().map_err(|_| Error::Unsupported {
                what: "queue lock poisoned by a panic in another thread".into(),
            })?;
            d.queue_submit(*queue, &[submit], slot.fence)
                .ctx("vkQueueSubmit", during)?;
        }
        Ok(())
    }

    /// Waits for the slot's chunk, checks its status and copies its outputs out.
    fn finish(&self, job: &mut Job<'_>, layout: &ChunkLayout, s: &mut InFlight) -> Result<()> {
        let Some((start, len)) = s.pending else {
            return Ok(());
        };
        self.wait_fence(s.slot.fence, "waiting for a chunk")?;
        s.pending = None;
        let d = &self.device;
        if let Some(bad) = job.bad_item {
            s.slot.status.invalidate(d)?;
            let first_bad = s
                .slot
                .status
                .mapped
                .map(|p| unsafe { p.as_ptr().cast::<u32>().read() });
            if let Some(i) = first_bad.filter(|&i| i != u32::MAX) {
                return Err(Error::invalid(bad.argument, Some(start + i as usize), bad.reason));
            }
        }
        let host = s.slot.staging.as_ref().unwrap_or(&s.slot.device);
        host.invalidate(d)?;
        let Some(host_ptr) = host.mapped else {
            return Err(Error::Unsupported {
                what: "mapped streaming memory".into(),
            });
        };
        for out in job.outputs.iter_mut() {
            if let Some(r) = out.resident {
                r.invalidate(d)?;
                continue;
            }
            let k = out.binding as usize - 1;
            let dst = &mut out.bytes[start * out.stride..(start + len) * out.stride];
            // SAFETY: as in `submit`; the fence wait above made the device writes available and
            // the barrier recorded after the dispatch made them visible to the host.
            unsafe {
                copy_bytes(
                    host_ptr.as_ptr().add(layout.offsets[k] as usize),
                    dst.as_mut_ptr(),
                    dst.len(),
                );
            }
        }
        Ok(())
    }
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

/// A global memory barrier between two (stage, access) scopes.
unsafe fn barrier(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags, vk::AccessFlags),
    dst: (vk::PipelineStageFlags, vk::AccessFlags),
) {
    let mb = [vk::MemoryBarrier::default()
        .src_access_mask(src.1)
        .dst_access_mask(dst.1)];
    unsafe { d.cmd_pipeline_barrier(cmd, src.0, dst.0, vk::DependencyFlags::empty(), &mb, &[], &[]) };
}

/// Copies `len` bytes; large copies are split across threads, since one core cannot saturate
/// memory bandwidth.
unsafe fn copy_bytes(src: *const u8, dst: *mut u8, len: usize) {
    const PARALLEL_FROM: usize = 8 << 20;
    if len < PARALLEL_FROM {
        unsafe { std::ptr::copy_nonoverlapping(src, dst, len) };
        return;
    }
    let (src, dst) = (src as usize, dst as usize);
    let pieces = rayon::current_num_threads().max(1);
    let piece = len.div_ceil(pieces).next_multiple_of(4096);
    rayon::scope(|sc| {
        let mut off = 0;
        while off < len {
            let this = piece.min(len - off);
            // SAFETY: the pieces are disjoint sub-ranges of the two ranges the caller vouched for.
            sc.spawn(move |_| unsafe {
                std::ptr::copy_nonoverlapping((src + off) as *const u8, (dst + off) as *mut u8, this)
            });
            off += this;
        }
    });
}
