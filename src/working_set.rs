//! The streaming working set: reusable slots of device memory, each with its own command
//! buffer, fence and descriptor set, handed out under one memory budget per `Gpu`.
//!
//! A call takes one slot (waiting, up to the timeout, while other calls hold the budget) and a
//! second one when it is free, so upload, compute and download of consecutive chunks overlap.
//! Slots go back to the pool after the call and are reused, so memory is paid for (and page
//! faulted) once. A slot whose work did not finish in time is kept aside until its fence
//! signals, never freed while the device may still use it.

use crate::error::{Error, Result, VkContext};
use crate::gpu::Gpu;
use crate::kernels::MAX_BINDINGS;
use crate::memory::{Allocation, Placement};
use ash::vk;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

/// Bytes of the status buffer (first bad index, padded).
const STATUS_BYTES: u64 = 256;

/// One reusable unit of streaming memory and command state.
pub(crate) struct Slot {
    /// Bytes usable for streamed bindings.
    pub(crate) capacity: u64,
    /// The storage buffer the kernels bind (mapped when the memory model is direct).
    pub(crate) device: Allocation,
    /// Host-visible mirror of `device` for staged devices.
    pub(crate) staging: Option<Allocation>,
    /// Host-visible status buffer (binding 0).
    pub(crate) status: Allocation,
    command_pool: vk::CommandPool,
    pub(crate) cmd: vk::CommandBuffer,
    pub(crate) fence: vk::Fence,
    descriptor_pool: vk::DescriptorPool,
    pub(crate) set: vk::DescriptorSet,
}

impl Slot {
    /// Device memory this slot holds, counted against the budget.
    pub(crate) fn cost_of(capacity: u64, direct: bool) -> u64 {
        if direct {
            capacity + STATUS_BYTES
        } else {
            2 * capacity + STATUS_BYTES
        }
    }

    fn new(gpu: &Gpu, capacity: u64) -> Result<Slot> {
        let d = &gpu.device;
        let during = "creating a streaming slot";
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::TRANSFER_DST;
        let direct = gpu.memory.direct;
        let place = if direct {
            Placement::Direct
        } else {
            Placement::DeviceLocal
        };
        let device = Allocation::new(d, &gpu.memory, &gpu.counters, capacity, usage, place)?;
        let mut parts = SlotParts::new(gpu, device);
        if !direct {
            let s = Allocation::new(d, &gpu.memory, &gpu.counters, capacity, usage, Placement::Staging)?;
            parts.staging = Some(s);
        }
        let status = Allocation::new(
            d,
            &gpu.memory,
            &gpu.counters,
            STATUS_BYTES,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            Placement::Staging,
        )?;
        let mapped = status.mapped.is_some();
        parts.status = Some(status);
        if !mapped {
            return Err(Error::Unsupported {
                what: "host-visible memory for the status buffer".into(),
            });
        }
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(gpu.queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER | vk::CommandPoolCreateFlags::TRANSIENT);
        parts.command_pool =
            unsafe { d.create_command_pool(&pool_info, None) }.ctx("vkCreateCommandPool", during)?;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(parts.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cmd = unsafe { d.allocate_command_buffers(&alloc) }.ctx("vkAllocateCommandBuffers", during)?[0];
        parts.fence =
            unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }.ctx("vkCreateFence", during)?;
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(MAX_BINDINGS)];
        let dp_info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(1)
            .pool_sizes(&sizes);
        parts.descriptor_pool =
            unsafe { d.create_descriptor_pool(&dp_info, None) }.ctx("vkCreateDescriptorPool", during)?;
        let layouts = [gpu.kernels.set_layout];
        let set_info = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(parts.descriptor_pool)
            .set_layouts(&layouts);
        let set =
            unsafe { d.allocate_descriptor_sets(&set_info) }.ctx("vkAllocateDescriptorSets", during)?[0];
        Ok(parts.finish(capacity, cmd, set))
    }

    /// Frees everything. The device must no longer use the slot.
    pub(crate) unsafe fn destroy(self, gpu: &Gpu) {
        let d = &gpu.device;
        unsafe {
            d.destroy_descriptor_pool(self.descriptor_pool, None);
            d.destroy_fence(self.fence, None);
            d.destroy_command_pool(self.command_pool, None);
            self.status.destroy(d, &gpu.counters);
            if let Some(s) = &self.staging {
                s.destroy(d, &gpu.counters);
            }
            self.device.destroy(d, &gpu.counters);
        }
    }

    /// Whether the slot's last submission has finished.
    fn idle(&self, gpu: &Gpu) -> bool {
        matches!(unsafe { gpu.device.get_fence_status(self.fence) }, Ok(true))
    }
}

/// A slot under construction: whatever exists is released if construction fails.
struct SlotParts<'g> {
    gpu: &'g Gpu,
    device: Option<Allocation>,
    staging: Option<Allocation>,
    status: Option<Allocation>,
    command_pool: vk::CommandPool,
    fence: vk::Fence,
    descriptor_pool: vk::DescriptorPool,
}

impl<'g> SlotParts<'g> {
    fn new(gpu: &'g Gpu, device: Allocation) -> Self {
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
        let slot = Slot {
            capacity,
            device: self.device.take().expect("set in new"),
            staging: self.staging.take(),
            status: self.status.take().expect("set before finish"),
            command_pool: std::mem::take(&mut self.command_pool),
            cmd,
            fence: std::mem::take(&mut self.fence),
            descriptor_pool: std::mem::take(&mut self.descriptor_pool),
            set,
        };
        std::mem::forget(self);
        slot
    }
}

impl Drop for SlotParts<'_> {
    fn drop(&mut self) {
        let (d, c) = (&self.gpu.device, &self.gpu.counters);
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
            for a in [self.status.take(), self.staging.take(), self.device.take()]
                .into_iter()
                .flatten()
            {
                a.destroy(d, c);
            }
        }
    }
}

#[derive(Default)]
struct PoolState {
    free: Vec<Slot>,
    /// Slots whose work ran past a timeout; reclaimed once their fence signals.
    stuck: Vec<Slot>,
    /// Cost of every slot that exists (free, in use or stuck).
    reserved: u64,
}

impl PoolState {
    /// Moves stuck slots whose work has finished since to the free list.
    fn reclaim_idle(&mut self, gpu: &Gpu) {
        let mut i = 0;
        while i < self.stuck.len() {
            if self.stuck[i].idle(gpu) {
                let s = self.stuck.swap_remove(i);
                self.free.push(s);
            } else {
                i += 1;
            }
        }
    }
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

    /// Takes a slot of at least `capacity` bytes. With `wait`, blocks (up to the timeout) while
    /// the budget is held by other calls; without, returns `None` instead of blocking.
    ///
    /// `extra` bytes (the call's constant data) are reserved in the same step, so a call never
    /// holds part of what it needs while it waits for the rest.
    pub(crate) fn acquire(&self, gpu: &Gpu, capacity: u64, wait: bool, extra: u64) -> Result<Option<Slot>> {
        let cost = Slot::cost_of(capacity, gpu.memory.direct);
        let budget = gpu.options.memory_budget;
        if cost + extra > budget {
            return Err(Error::invalid(
                "memory_budget",
                None,
                format!("{budget} bytes cannot hold one streaming slot of {cost} bytes plus {extra} bytes of constant data"),
            ));
        }
        let deadline = Instant::now() + gpu.options.timeout;
        let mut st = self.state.lock().map_err(|_| poisoned())?;
        loop {
            st.reclaim_idle(gpu);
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
                        if let Ok(mut st) = self.state.lock() {
                            st.reserved -= cost + extra;
                        }
                        Err(e)
                    }
                };
            }
            if let Some(s) = st.free.pop() {
                st.reserved -= Slot::cost_of(s.capacity, gpu.memory.direct);
                unsafe { s.destroy(gpu) };
                continue;
            }
            if !wait {
                return Ok(None);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(Error::Timeout {
                    timeout: gpu.options.timeout,
                    during: "waiting for working-set memory held by other calls".into(),
                });
            }
            st = self
                .returned
                .wait_timeout(st, deadline - now)
                .map_err(|_| poisoned())?
                .0;
        }
    }

    /// Gives back `extra` bytes taken with [`SlotPool::acquire`].
    pub(crate) fn unreserve_bytes(&self, bytes: u64) {
        if let Ok(mut st) = self.state.lock() {
            st.reserved = st.reserved.saturating_sub(bytes);
        }
        self.returned.notify_all();
    }

    /// Returns a slot whose work has finished.
    pub(crate) fn release(&self, slot: Slot) {
        if let Ok(mut st) = self.state.lock() {
            st.free.push(slot);
        }
        self.returned.notify_all();
    }

    /// Whether any slot is still stuck (its timed-out work has not finished); reclaims those
    /// that have.
    pub(crate) fn has_stuck(&self, gpu: &Gpu) -> bool {
        let Ok(mut st) = self.state.lock() else {
            return true;
        };
        st.reclaim_idle(gpu);
        !st.stuck.is_empty()
    }

    /// Keeps a slot whose work may still be running.
    pub(crate) fn release_stuck(&self, slot: Slot) {
        if let Ok(mut st) = self.state.lock() {
            st.stuck.push(slot);
        }
        self.returned.notify_all();
    }

    /// Frees every slot. The device must be idle.
    pub(crate) unsafe fn destroy(&self, gpu: &Gpu) {
        if let Ok(mut st) = self.state.lock() {
            let stuck = std::mem::take(&mut st.stuck);
            for s in st.free.drain(..).chain(stuck) {
                unsafe { s.destroy(gpu) };
            }
            st.reserved = 0;
        }
    }
}

fn poisoned() -> Error {
    Error::Unsupported {
        what: "working-set pool lock poisoned by a panic in another thread".into(),
    }
}
