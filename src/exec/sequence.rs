//! Several commands in one submission over device-resident buffers: kernel dispatches, each
//! with its own bindings, parameters and checks, and device copies, in order, with a barrier
//! after each, so that one dispatch's output is the next one's input without a round trip to
//! the host.
//!
//! Unlike a [`crate::exec::call::Call`], a sequence does not stream: every binding is a range
//! of a buffer that already lives on the device, sized by the operation. The Vulkan objects it
//! is recorded into (command buffer, fence, a descriptor set per dispatch and a status region
//! per dispatch) are a [`SequenceState`], created once and reused by every run, so a run
//! allocates nothing: what a per-frame operation needs. The executor knows no operation here
//! either: a dispatch names a kernel of the registry and its bindings by number.

use crate::context::Gpu;
use crate::error::{Error, Result, VkContext};
use crate::exec::call::Params;
use crate::exec::pipelines::{PUSH_BYTES, PUSH_HEADER_BYTES};
use crate::exec::record::{barrier, dispatch_units};
use crate::exec::spec::{KernelSpec, Modes, MAX_CHECKS, MAX_UNIFORMS, UNIFORM_BASE};
use crate::mem::retire::{Retired, Retiree};
use crate::mem::{DeviceBuffer, Placement};
use ash::vk;

/// A range of a device buffer bound at one binding of a dispatch: through a descriptor, or
/// as the buffer's device address plus `offset` where the kernel runs on addresses.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bound {
    pub(crate) binding: u32,
    pub(crate) buffer: vk::Buffer,
    /// The buffer's device address (0 where buffers have none).
    pub(crate) address: u64,
    pub(crate) offset: u64,
    pub(crate) range: u64,
}

impl Bound {
    /// The first `bytes` of `buffer` (at least 4: a binding may not be empty).
    pub(crate) fn whole(binding: u32, buffer: &DeviceBuffer, bytes: u64) -> Bound {
        Bound::range(binding, buffer, 0, bytes)
    }

    /// `bytes` of `buffer` from `offset` (which the caller keeps aligned for its kind of
    /// binding).
    pub(crate) fn range(binding: u32, buffer: &DeviceBuffer, offset: u64, bytes: u64) -> Bound {
        Bound {
            binding,
            buffer: buffer.handle(),
            address: buffer.address(),
            offset,
            range: bytes.max(4),
        }
    }
}

/// One kernel dispatch of a sequence over `items` items.
#[derive(Clone, Debug)]
pub(crate) struct Dispatch {
    pub(crate) kernel: &'static KernelSpec,
    pub(crate) modes: [u32; 4],
    pub(crate) params: Params,
    pub(crate) items: usize,
    /// Items per invocation (0: the kernel's own, as for calls).
    pub(crate) unit: u32,
    pub(crate) bindings: Vec<Bound>,
}

impl Dispatch {
    /// `kernel` over `items` items in `modes` with `params`, no bindings yet.
    pub(crate) fn new<P: bytemuck::Pod>(
        kernel: &'static KernelSpec,
        modes: impl Modes,
        params: &P,
        items: usize,
    ) -> Dispatch {
        Dispatch {
            kernel,
            modes: modes.values(),
            params: Params::of(params),
            items,
            unit: 0,
            bindings: Vec::new(),
        }
    }

    /// With `bound` added.
    pub(crate) fn bind(mut self, bound: Bound) -> Dispatch {
        self.bindings.push(bound);
        self
    }
}

/// One command of a sequence.
#[derive(Clone, Debug)]
pub(crate) enum Command {
    /// A kernel dispatch.
    Dispatch(Dispatch),
    /// A copy between device buffers.
    Copy {
        src: vk::Buffer,
        dst: vk::Buffer,
        regions: Vec<vk::BufferCopy>,
    },
}

/// A rejected item: the dispatch (its position among the sequence's dispatches), the check
/// slot and the item's index within the dispatch.
#[derive(Debug)]
pub(crate) enum SequenceFault {
    Error(Error),
    Bad {
        dispatch: usize,
        check: usize,
        index: usize,
    },
}

impl From<Error> for SequenceFault {
    fn from(e: Error) -> Self {
        SequenceFault::Error(e)
    }
}

/// The reusable Vulkan objects of a sequence of up to `capacity` dispatches.
pub(crate) struct SequenceState {
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    descriptor_pool: vk::DescriptorPool,
    sets: Vec<vk::DescriptorSet>,
    /// Host-visible: `MAX_CHECKS` first-bad indices per dispatch, `stride` bytes apart.
    status: Option<DeviceBuffer>,
    stride: u64,
    /// The command buffer and descriptor sets hold a run's commands, so that a run of the
    /// same commands may submit them as they are.
    recorded: bool,
}

impl std::fmt::Debug for SequenceState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SequenceState")
            .field("dispatches", &self.sets.len())
            .finish()
    }
}

impl SequenceState {
    /// Most dispatches one run may hold.
    pub(crate) fn capacity(&self) -> usize {
        self.sets.len()
    }

    /// Frees everything; the device must be done with it.
    pub(crate) fn destroy(mut self, gpu: &Gpu) {
        let d = gpu.device();
        // SAFETY: the caller vouches that no submission of this state is pending.
        unsafe {
            d.destroy_descriptor_pool(self.descriptor_pool, None);
            d.destroy_fence(self.fence, None);
            d.destroy_command_pool(self.pool, None);
        }
        if let Some(s) = self.status.take() {
            gpu.free_buffer(s);
        }
    }

    /// Hands the state, and `buffers` its last run used, to the retirement list: freed once
    /// that run's fence has signalled (after a timeout).
    pub(crate) fn retire(mut self, gpu: &Gpu, buffers: Vec<DeviceBuffer>) {
        let mut items: Vec<Retiree> = buffers.into_iter().map(Retiree::Buffer).collect();
        items.extend(self.status.take().map(Retiree::Buffer));
        items.push(Retiree::DescriptorPool(self.descriptor_pool));
        items.push(Retiree::CommandPool(self.pool));
        items.push(Retiree::Fence(self.fence));
        gpu.retire(Retired {
            fences: vec![self.fence],
            items,
        });
    }
}

impl Gpu {
    /// The objects of a sequence of up to `capacity` dispatches.
    pub(crate) fn sequence_state(&self, capacity: usize) -> Result<SequenceState> {
        let during = "creating a command sequence";
        let d = self.device();
        let capacity = capacity.max(1);
        let stride = self.limits().storage_align.max(4 * MAX_CHECKS as u64);
        let mut state = SequenceState {
            pool: vk::CommandPool::null(),
            cmd: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            descriptor_pool: vk::DescriptorPool::null(),
            sets: Vec::new(),
            status: None,
            stride,
            recorded: false,
        };
        let result = (|| -> Result<()> {
            let status = self.create_buffer(
                stride * capacity as u64,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_BUFFER,
                Placement::Staging,
            )?;
            let mapped = status.mapped().is_some();
            state.status = Some(status);
            if !mapped {
                return Err(Error::Unsupported {
                    what: "host-visible memory for the status buffer".into(),
                });
            }
            let pool_info = vk::CommandPoolCreateInfo::default()
                .queue_family_index(self.queue_family())
                .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
            // SAFETY (this and the calls below): valid create infos on a live device; each
            // object is owned by `state`, which destroys what exists if a step fails.
            state.pool =
                unsafe { d.create_command_pool(&pool_info, None) }.ctx("vkCreateCommandPool", during)?;
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(state.pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            // SAFETY: as above.
            state.cmd =
                unsafe { d.allocate_command_buffers(&alloc) }.ctx("vkAllocateCommandBuffers", during)?[0];
            // SAFETY: as above.
            state.fence = unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }
                .ctx("vkCreateFence", during)?;
            let n = capacity as u32;
            let sizes = [
                vk::DescriptorPoolSize::default()
                    .ty(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(n * self.pipelines().bindings()),
                vk::DescriptorPoolSize::default()
                    .ty(vk::DescriptorType::UNIFORM_BUFFER)
                    .descriptor_count(n * MAX_UNIFORMS),
            ];
            let info = vk::DescriptorPoolCreateInfo::default()
                .max_sets(n)
                .pool_sizes(&sizes);
            // SAFETY: as above.
            state.descriptor_pool =
                unsafe { d.create_descriptor_pool(&info, None) }.ctx("vkCreateDescriptorPool", during)?;
            let layouts = vec![self.pipelines().set_layout(); capacity];
            let info = vk::DescriptorSetAllocateInfo::default()
                .descriptor_pool(state.descriptor_pool)
                .set_layouts(&layouts);
            // SAFETY: as above.
            state.sets =
                unsafe { d.allocate_descriptor_sets(&info) }.ctx("vkAllocateDescriptorSets", during)?;
            Ok(())
        })();
        match result {
            Ok(()) => Ok(state),
            Err(e) => {
                // SAFETY: nothing was submitted; null handles are ignored by destroy calls.
                state.destroy(self);
                Err(e)
            }
        }
    }

    /// Records `commands` into `state`, submits them and waits (with the timeout); then reads
    /// every dispatch's checks. A timeout returns [`Error::Timeout`]: the state may still be in
    /// use, and must be retired with [`SequenceState::retire`], never reused or destroyed.
    pub(crate) fn run_sequence(
        &self,
        state: &mut SequenceState,
        commands: &[Command],
    ) -> std::result::Result<(), SequenceFault> {
        self.run_sequence_again(state, commands, false)
    }

    /// [`Gpu::run_sequence`]; with `same`, the caller vouches that `commands` (buffers,
    /// parameters and all) are those of the state's last run, which are then submitted as
    /// recorded, without writing descriptors or recording again.
    pub(crate) fn run_sequence_again(
        &self,
        state: &mut SequenceState,
        commands: &[Command],
        same: bool,
    ) -> std::result::Result<(), SequenceFault> {
        let dispatches: Vec<&Dispatch> = commands
            .iter()
            .filter_map(|c| match c {
                Command::Dispatch(d) => Some(d),
                Command::Copy { .. } => None,
            })
            .collect();
        assert!(
            dispatches.len() <= state.capacity(),
            "a sequence of {} dispatches in a state for {}",
            dispatches.len(),
            state.capacity()
        );
        let status = state.status.as_ref().expect("a live state has its status buffer");
        let p = status.mapped().expect("checked when the state was made");
        // SAFETY: the status buffer spans `stride * capacity` bytes, is this state's alone, and
        // its last run has finished (every run waits).
        unsafe { std::ptr::write_bytes(p.as_ptr(), 0xFF, status.size() as usize) };
        self.flush(status)?;
        if !(same && state.recorded) {
            state.recorded = false;
            for d in &dispatches {
                self.pipelines().get(self.device(), d.kernel, d.modes)?;
            }
            self.write_sequence_descriptors(state, &dispatches);
            self.record_sequence(state, commands)?;
            state.recorded = true;
        }
        let during = "running a command sequence";
        // SAFETY: the fence is this state's and not in use (its last wait succeeded or it is new).
        unsafe { self.device().reset_fences(&[state.fence]) }.ctx("vkResetFences", during)?;
        self.submit_commands(state.cmd, state.fence, during)?;
        self.wait_fence(state.fence, during)?;
        self.invalidate(status)?;
        for (k, d) in dispatches.iter().enumerate() {
            let checks = d.kernel.checks.len();
            if checks == 0 {
                continue;
            }
            // SAFETY: the run has finished; the region lies inside the mapped status buffer.
            let firsts = unsafe {
                std::slice::from_raw_parts(
                    p.as_ptr().add(k * state.stride as usize).cast::<u32>(),
                    MAX_CHECKS,
                )
            };
            let bad = firsts[..checks]
                .iter()
                .enumerate()
                .filter(|(_, i)| **i != u32::MAX)
                .min_by_key(|(c, i)| (**i, *c));
            if let Some((check, index)) = bad {
                return Err(SequenceFault::Bad {
                    dispatch: k,
                    check,
                    index: *index as usize,
                });
            }
        }
        Ok(())
    }

    fn write_sequence_descriptors(&self, state: &SequenceState, dispatches: &[&Dispatch]) {
        let status = state.status.as_ref().expect("a live state has its status buffer");
        let total = self.pipelines().bindings();
        let mut infos: Vec<(u32, usize, vk::DescriptorType, vk::DescriptorBufferInfo)> = Vec::new();
        for (k, d) in dispatches.iter().enumerate() {
            if self.pipelines().uses_device_address(d.kernel) {
                continue;
            }
            let own = vk::DescriptorBufferInfo::default()
                .buffer(status.handle())
                .offset(k as u64 * state.stride)
                .range(state.stride);
            let storage = (0..total).map(|b| (b, vk::DescriptorType::STORAGE_BUFFER));
            let uniform =
                (UNIFORM_BASE..UNIFORM_BASE + MAX_UNIFORMS).map(|b| (b, vk::DescriptorType::UNIFORM_BUFFER));
            for (b, ty) in storage.chain(uniform) {
                let info = match d.bindings.iter().find(|x| x.binding == b) {
                    Some(x) => vk::DescriptorBufferInfo::default()
                        .buffer(x.buffer)
                        .offset(x.offset)
                        .range(x.range),
                    // Binding 0 is this dispatch's status region; a binding the dispatch leaves
                    // out is not read in its mode.
                    None => own,
                };
                infos.push((b, k, ty, info));
            }
        }
        let writes: Vec<vk::WriteDescriptorSet> = infos
            .iter()
            .map(|(b, k, ty, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(state.sets[*k])
                    .dst_binding(*b)
                    .descriptor_type(*ty)
                    .buffer_info(std::slice::from_ref(info))
            })
            .collect();
        // SAFETY: the sets belong to this state, whose last run has finished.
        unsafe { self.device().update_descriptor_sets(&writes, &[]) };
    }

    fn record_sequence(&self, state: &SequenceState, commands: &[Command]) -> Result<()> {
        let during = "recording a command sequence";
        let d = self.device();
        let cmd = state.cmd;
        use vk::AccessFlags as A;
        use vk::PipelineStageFlags as S;
        let writes = A::SHADER_WRITE | A::TRANSFER_WRITE;
        let uses = A::SHADER_READ | A::SHADER_WRITE | A::UNIFORM_READ | A::TRANSFER_READ | A::TRANSFER_WRITE;
        let stages = S::COMPUTE_SHADER | S::TRANSFER;
        // SAFETY: the command buffer is this state's and not pending (its last run was waited
        // for); everything recorded refers to buffers the caller keeps alive until the run ends.
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .ctx("vkResetCommandBuffer", during)?;
            // Not one-time: a run of the same commands submits the buffer again.
            d.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())
                .ctx("vkBeginCommandBuffer", during)?;
            // Earlier submissions may have written (or read) these buffers.
            barrier(d, cmd, (stages, writes), (stages, uses));
            let mut k = 0;
            for c in commands {
                match c {
                    Command::Dispatch(x) => {
                        self.record_dispatch(cmd, state, k, x)?;
                        k += 1;
                    }
                    Command::Copy { src, dst, regions } => d.cmd_copy_buffer(cmd, *src, *dst, regions),
                }
                // The next command may read what this one wrote.
                barrier(d, cmd, (stages, writes), (stages, uses));
            }
            barrier(d, cmd, (stages, writes), (S::HOST, A::HOST_READ));
            d.end_command_buffer(cmd).ctx("vkEndCommandBuffer", during)?;
        }
        Ok(())
    }

    /// Records dispatch `k` of the sequence, split where it needs more workgroups than one
    /// dispatch allows: its bindings in descriptor set `k`, or pushed as device addresses
    /// (bindings it leaves out, and binding 0, at its status region).
    ///
    /// # Safety
    /// `cmd` must be recording; set `k` of `state` must hold the dispatch's bindings.
    unsafe fn record_dispatch(
        &self,
        cmd: vk::CommandBuffer,
        state: &SequenceState,
        k: usize,
        x: &Dispatch,
    ) -> Result<()> {
        if x.items == 0 {
            return Ok(());
        }
        let d = self.device();
        let pipeline = self.pipelines().get(d, x.kernel, x.modes)?;
        let unit = if x.unit > 0 {
            x.unit as usize
        } else {
            self.pipelines().items_per_invocation(x.kernel) as usize
        };
        let units = x.items.div_ceil(unit);
        let mut push = [0u8; PUSH_BYTES];
        push[4..8].copy_from_slice(&(x.items as u32).to_ne_bytes());
        let device_address = self.pipelines().uses_device_address(x.kernel);
        if device_address {
            let status = state.status.as_ref().expect("a live state has its status buffer");
            let own = status.address() + k as u64 * state.stride;
            for slot in 0..x.kernel.address_slots() {
                let address = x
                    .bindings
                    .iter()
                    .find(|b| b.binding as usize == slot && slot > 0)
                    .map_or(own, |b| b.address + b.offset);
                let at = PUSH_HEADER_BYTES + 8 * slot;
                push[at..at + 8].copy_from_slice(&address.to_ne_bytes());
            }
        }
        let params = x.params.bytes();
        let params_at = x.kernel.params_offset(device_address);
        push[params_at..params_at + params.len()].copy_from_slice(params);
        // SAFETY: as the caller vouched; the pipeline and layout are this device's.
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
            if !device_address {
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    self.pipelines().layout(),
                    0,
                    &[state.sets[k]],
                    &[],
                );
            }
            dispatch_units(self, cmd, &mut push, units);
        }
        Ok(())
    }
}
