//! The streaming working set: reusable slots of device memory, each with its own command
//! buffer, fence and descriptor set, handed out under one memory budget per `Gpu`.
//!
//! A call takes one slot (waiting, up to the timeout, while other calls hold the budget) and a
//! second one when it is free, so upload, compute and download of consecutive chunks overlap.
//! Slots go back to the pool after the call and are reused, so memory is paid for (and page
//! faulted) once. A slot whose work did not finish in time goes to the retirement list and
//! comes back only once its fence has signalled.

use crate::context::Gpu;
use crate::error::{Error, Result, VkContext};
use crate::exec::spec::{MAX_CHECKS, MAX_UNIFORMS};
use crate::mem::{DeviceBuffer, Placement};
use ash::vk;
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};
use std::time::Instant;

/// Bytes of the status buffer: one first-bad index per check, padded.
pub(crate) const STATUS_BYTES: u64 = 256;
const _: () = assert!(4 * MAX_CHECKS as u64 <= STATUS_BYTES);

/// One reusable unit of streaming memory and command state.
#[derive(Debug)]
pub(crate) struct Slot {
    /// Bytes usable for streamed bindings.
    pub(crate) capacity: u64,
    /// The storage buffer the kernels bind (mapped when the memory model is direct).
    pub(crate) device: DeviceBuffer,
    /// Host-visible mirror of `device` for staged devices.
    pub(crate) staging: Option<DeviceBuffer>,
    /// Host-visible status buffer (binding 0).
    pub(crate) status: DeviceBuffer,
    command_pool: vk::CommandPool,
    pub(crate) cmd: vk::CommandBuffer,
    pub(crate) fence: vk::Fence,
    descriptor_pool: vk::DescriptorPool,
    pub(crate) set: vk::DescriptorSet,
}

impl Slot {
    /// Device memory a slot of `capacity` bytes holds, counted against the budget.
    pub(crate) fn cost_of(capacity: u64, direct: bool) -> u64 {
        if direct {
            capacity + STATUS_BYTES
        } else {
            2 * capacity + STATUS_BYTES
        }
    }

    fn new(gpu: &Gpu, capacity: u64) -> Result<Slot> {
        let during = "creating a streaming slot";
        let d = gpu.device();
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::TRANSFER_DST;
        let device = gpu.create_buffer(capacity, usage, gpu.memory().storage_placement())?;
        let mut parts = SlotParts::new(gpu, device);
        if !gpu.memory().direct() {
            parts.staging = Some(gpu.create_buffer(capacity, usage, Placement::Staging)?);
        }
        let status = gpu.create_buffer(
            STATUS_BYTES,
            // Also bound in place of the uniform bindings a call leaves out.
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_BUFFER,
            Placement::Staging,
        )?;
        let mapped = status.mapped().is_some();
        parts.status = Some(status);
        if !mapped {
            return Err(Error::Unsupported {
                what: "host-visible memory for the status buffer".into(),
            });
        }
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(gpu.queue_family())
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER | vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY (this and the calls below): valid create infos on a live device; every object
        // is owned by `parts` until the slot is complete, and destroyed by it on failure.
        parts.command_pool =
            unsafe { d.create_command_pool(&pool_info, None) }.ctx("vkCreateCommandPool", during)?;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(parts.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: as above.
        let cmd = unsafe { d.allocate_command_buffers(&alloc) }.ctx("vkAllocateCommandBuffers", during)?[0];
        // SAFETY: as above.
        parts.fence =
            unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }.ctx("vkCreateFence", during)?;
        let sizes = [
            vk::DescriptorPoolSize::default()
                .ty(vk::DescriptorType::STORAGE_BUFFER)
                .descriptor_count(gpu.pipelines().bindings()),
            vk::DescriptorPoolSize::default()
                .ty(vk::DescriptorType::UNIFORM_BUFFER)
                .descriptor_count(MAX_UNIFORMS),
        ];
        let dp_info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(1)
            .pool_sizes(&sizes);
        // SAFETY: as above.
        parts.descriptor_pool =
            unsafe { d.create_descriptor_pool(&dp_info, None) }.ctx("vkCreateDescriptorPool", during)?;
        let layouts = [gpu.pipelines().set_layout()];
        let set_info = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(parts.descriptor_pool)
            .set_layouts(&layouts);
        // SAFETY: as above.
        let set =
            unsafe { d.allocate_descriptor_sets(&set_info) }.ctx("vkAllocateDescriptorSets", during)?[0];
        Ok(parts.finish(capacity, cmd, set))
    }

    /// Frees everything. The device must no longer use the slot.
    pub(crate) fn destroy(self, gpu: &Gpu) {
        let d = gpu.device();
        // SAFETY: the caller guarantees the device is done with the slot; it is consumed.
        unsafe {
            d.destroy_descriptor_pool(self.descriptor_pool, None);
            d.destroy_fence(self.fence, None);
            d.destroy_command_pool(self.command_pool, None);
        }
        gpu.free_buffer(self.status);
        if let Some(s) = self.staging {
            gpu.free_buffer(s);
        }
        gpu.free_buffer(self.device);
    }
}

/// A slot under construction: whatever exists is released if construction fails.
struct SlotParts<'g> {
    gpu: &'g Gpu,
    device: Option<DeviceBuffer>,
    staging: Option<DeviceBuffer>,
    status: Option<DeviceBuffer>,
    command_pool: vk::CommandPool,
    fence: vk::Fence,
    descriptor_pool: vk::DescriptorPool,
}

impl<'g> SlotParts<'g> {
    fn new(gpu: &'g Gpu, device: DeviceBuffer) -> Self {
        SlotParts {
            gpu,
            device: Some(device),
            staging: None,
            status: None,
            command_pool: vk::CommandPool::null(),
            fence: vk::Fence::null(),
            descriptor_pool: vk::DescriptorPool::null(),
        }
    }

    fn finish(mut self, capacity: u64, cmd: vk::CommandBuffer, set: vk::DescriptorSet) -> Slot {
        Slot {
            capacity,
            device: self.device.take().expect("set in new"),
            staging: self.staging.take(),
            status: self.status.take().expect("set before finish"),
            command_pool: std::mem::take(&mut self.command_pool),
            cmd,
            fence: std::mem::take(&mut self.fence),
            descriptor_pool: std::mem::take(&mut self.descriptor_pool),
            set,
        }
    }
}

impl Drop for SlotParts<'_> {
    fn drop(&mut self) {
        let d = self.gpu.device();
        // SAFETY: what is left was created here and never used by the device.
        unsafe {
            if self.descriptor_pool != vk::DescriptorPool::null() {
                d.destroy_descriptor_pool(self.descriptor_pool, None);
            }
            if self.fence != vk::Fence::null() {
                d.destroy_fence(self.fence, None);
            }
            if self.command_pool != vk::CommandPool::null() {
                d.destroy_command_pool(self.command_pool, None);
            }
        }
        for b in [self.status.take(), self.staging.take(), self.device.take()]
            .into_iter()
            .flatten()
        {
            self.gpu.free_buffer(b);
        }
    }
}

#[derive(Default)]
struct PoolState {
    free: Vec<Slot>,
    /// Cost of every slot that exists (free, in use or retired) plus extra reservations.
    reserved: u64,
}

/// Slots of one `Gpu`, bounded by its memory budget.
pub(crate) struct SlotPool {
    state: Mutex<PoolState>,
    returned: Condvar,
}

impl SlotPool {
    pub(crate) fn new() -> Self {
        SlotPool {
            state: Mutex::new(PoolState::default()),
            returned: Condvar::new(),
        }
    }

    fn state(&self) -> MutexGuard<'_, PoolState> {
        // Every update of the state is a single assignment or push: a panic elsewhere leaves
        // it consistent.
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Takes a slot of at least `capacity` bytes. With `wait`, blocks (up to the timeout) while
    /// the budget is held by other calls; without, returns `None` instead of blocking.
    ///
    /// `extra` bytes (the call's constant data) are reserved in the same step, so a call never
    /// holds part of what it needs while it waits for the rest.
    pub(crate) fn acquire(&self, gpu: &Gpu, capacity: u64, wait: bool, extra: u64) -> Result<Option<Slot>> {
        let cost = Slot::cost_of(capacity, gpu.memory().direct());
        let budget = gpu.options().memory_budget;
        if cost.saturating_add(extra) > budget {
            return Err(Error::invalid(
                "memory_budget",
                None,
                format!("{budget} bytes cannot hold one streaming slot of {cost} bytes plus {extra} bytes of constant data"),
            ));
        }
        // No deadline when the timeout is too long to represent.
        let deadline = Instant::now().checked_add(gpu.options().timeout);
        loop {
            // Slots of timed-out work come back here once their fences have signalled.
            gpu.reclaim();
            let mut st = self.state();
            let reusable = st
                .free
                .iter()
                .position(|s| s.capacity >= capacity && s.capacity <= 2 * capacity.max(1 << 20));
            if let (Some(i), true) = (reusable, st.reserved + extra <= budget) {
                st.reserved += extra;
                return Ok(Some(st.free.swap_remove(i)));
            }
            if st.reserved + cost + extra <= budget {
                st.reserved += cost + extra;
                drop(st);
                return match Slot::new(gpu, capacity) {
                    Ok(s) => Ok(Some(s)),
                    Err(e) => {
                        self.unreserve_bytes(cost + extra);
                        Err(e)
                    }
                };
            }
            if let Some(s) = st.free.pop() {
                // Its budget comes back only once its memory is freed, so that no other call
                // allocates into it meanwhile.
                let cost = Slot::cost_of(s.capacity, gpu.memory().direct());
                drop(st);
                s.destroy(gpu);
                self.unreserve_bytes(cost);
                continue;
            }
            drop(st);
            // Kept copies of tracks that no call uses give their budget back under pressure.
            if gpu.evict_idle_track_copies() {
                continue;
            }
            let st = self.state();
            if !wait {
                return Ok(None);
            }
            let now = Instant::now();
            let left = match deadline {
                Some(d) if now >= d => {
                    return Err(Error::Timeout {
                        timeout: gpu.options().timeout,
                        during: "waiting for working-set memory held by other calls".into(),
                    })
                }
                Some(d) => d - now,
                None => std::time::Duration::from_secs(3600),
            };
            // Woken when a slot or bytes come back; retired slots are looked at again after
            // at most 50 ms.
            let _ = self
                .returned
                .wait_timeout(st, left.min(std::time::Duration::from_millis(50)))
                .unwrap_or_else(PoisonError::into_inner);
        }
    }

    /// Reserves `bytes` of the budget without waiting, destroying free slots to make room;
    /// `false` where the rest of the budget is in use.
    pub(crate) fn try_reserve_bytes(&self, gpu: &Gpu, bytes: u64) -> bool {
        let budget = gpu.options().memory_budget;
        loop {
            let mut st = self.state();
            if st.reserved + bytes <= budget {
                st.reserved += bytes;
                return true;
            }
            let Some(s) = st.free.pop() else {
                return false;
            };
            let cost = Slot::cost_of(s.capacity, gpu.memory().direct());
            drop(st);
            s.destroy(gpu);
            self.unreserve_bytes(cost);
        }
    }

    /// Gives back `bytes` taken as `extra` with [`SlotPool::acquire`] (or with
    /// [`SlotPool::try_reserve_bytes`]).
    pub(crate) fn unreserve_bytes(&self, bytes: u64) {
        {
            let mut st = self.state();
            st.reserved = st.reserved.saturating_sub(bytes);
        }
        self.returned.notify_all();
    }

    /// Returns a slot whose work has finished.
    pub(crate) fn release(&self, slot: Slot) {
        self.state().free.push(slot);
        self.returned.notify_all();
    }

    /// Frees every free slot. The device must be idle.
    pub(crate) fn destroy(&self, gpu: &Gpu) {
        let slots = std::mem::take(&mut self.state().free);
        for s in slots {
            s.destroy(gpu);
        }
        self.state().reserved = 0;
    }
}
