//! The Vulkan context: instance, chosen device, one queue, pipelines, memory and the streaming
//! pool. Its fields are private to this module; the executor reaches them through methods.

use crate::context::device_select::{self, Choice, DeviceInfo};
use crate::context::instance::{create_instance, load_entry, physical_devices};
use crate::context::options::{AccessPath, GpuOptions, MemoryStrategy, ShaderVariant};
use crate::context::validation::{Messenger, ValidationLog, ValidationMessage};
use crate::error::{Error, Result, VkContext};
use crate::exec::pipelines::Pipelines;
use crate::exec::slots::SlotPool;
use crate::mem::import::HostImport;
use crate::mem::retire::{Retired, Retiree, Retirement};
use crate::mem::{DeviceBuffer, Memory, Placement};
use ash::vk;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, PoisonError};

/// Most storage bindings (status buffer included) the shared descriptor-set layout declares,
/// when the device allows that many per stage; uniform bindings follow.
const MAX_LAYOUT_BINDINGS: u32 = crate::exec::spec::UNIFORM_BASE;

/// Limits the executor works within, after option overrides.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limits {
    /// Most bytes one storage binding may span.
    pub(crate) max_binding_bytes: u64,
    /// Most workgroups in one dispatch (x dimension).
    pub(crate) max_groups: u32,
    /// Alignment of binding offsets inside a slot.
    pub(crate) offset_align: u64,
    /// `minStorageBufferOffsetAlignment`.
    pub(crate) storage_align: u64,
    /// `maxMemoryAllocationSize` (or unlimited where not reported).
    pub(crate) max_allocation: u64,
    /// Most bytes one uniform binding may span (`maxUniformBufferRange`).
    pub(crate) max_uniform_bytes: u64,
}

/// Device memory held by a [`Gpu`], in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryStats {
    /// Bytes of vkxform's buffers now (streaming slots, constant data, staging copies and
    /// [`crate::GpuBuffer`]s). The streaming part stays within the memory budget.
    pub current: u64,
    /// Most bytes of buffers at any one time since creation.
    pub peak: u64,
    /// Caller memory read or written in place (zero-copy) so far, in bytes; not part of
    /// `current` or `peak`.
    pub imported: u64,
    /// Device memory in the blocks that small buffers are sub-allocated from, free space
    /// included (each block is one `vkAllocateMemory`; buffers larger than a block have their
    /// own, counted here too).
    pub blocks: u64,
}

/// A Vulkan device ready to transform data. `Send + Sync`: share it between threads by
/// reference or in an `Arc`; calls from several threads run concurrently and each gets its
/// own working memory within the budget.
pub struct Gpu {
    // Field order is drop-irrelevant: `Drop` tears everything down explicitly.
    entry: ash::Entry,
    instance: ash::Instance,
    messenger: Option<Messenger>,
    info: DeviceInfo,
    choice: Choice,
    device: ash::Device,
    queue: Mutex<vk::Queue>,
    queue_family: u32,
    pipelines: Pipelines,
    memory: Memory,
    pool: SlotPool,
    retired: Retirement,
    /// Number of waits that ran past the timeout so far (work may still be running).
    timeouts: AtomicU64,
    limits: Limits,
    options: GpuOptions,
    /// Zero-copy import of caller memory, where enabled and offered.
    host_import: Option<HostImport>,
    /// The command buffer of [`Gpu::round_trip`], recorded on first use.
    round_trip: Mutex<Option<crate::exec::round_trip::RoundTrip>>,
    /// Seconds of one round trip, measured once (for `CpuBelow::Auto`).
    floor: std::sync::OnceLock<f64>,
    /// Per operation, the item count below which the CPU reference is faster (`CpuBelow::Auto`).
    cpu_crossovers: Mutex<std::collections::HashMap<&'static str, usize>>,
    /// Device copies of host tracks sampled by plain calls, kept for the next call.
    track_cache: crate::resident::cache::TrackCache,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu")
            .field("device", &self.info.name)
            .field("variant", &self.pipelines.variant())
            .field("access", &self.pipelines.access())
            .field("direct_memory", &self.memory.direct())
            .finish()
    }
}

impl Gpu {
    /// Creates a context on the preferred device, with options from the environment
    /// ([`GpuOptions::from_env`]). With no Vulkan driver this fails with [`Error::NoDevice`],
    /// whose message says how to install one; a malformed `VKXFORM_*` variable is
    /// [`Error::InvalidInput`] naming it.
    pub fn new() -> Result<Self> {
        Self::with_options(GpuOptions::from_env()?)
    }

    /// Creates a context with explicit options.
    pub fn with_options(options: GpuOptions) -> Result<Self> {
        if options.local_size == 0 {
            return Err(Error::invalid("local_size", None, "must be at least 1"));
        }
        if options.timeout.is_zero() {
            return Err(Error::invalid("timeout", None, "must be longer than zero"));
        }
        let entry = load_entry()?;
        let log = Box::<ValidationLog>::default();
        let instance = create_instance(&entry, options.validation, &log)?;
        // From here on, `Partial` destroys what exists if a later step fails.
        let mut partial = Partial {
            entry: Some(entry),
            instance: Some(instance),
            messenger: None,
            device: None,
        };
        let instance = partial.instance.as_ref().expect("just set");
        if options.validation {
            let loader =
                ash::ext::debug_utils::Instance::new(partial.entry.as_ref().expect("just set"), instance);
            let info = Messenger::create_info(&log);
            // SAFETY: the log outlives the messenger (both owned by the `Gpu`, destroyed in order).
            let handle = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .ctx("vkCreateDebugUtilsMessengerEXT", "enabling validation")?;
            partial.messenger = Some(Messenger { loader, handle, log });
        }
        let devices = physical_devices(instance)?;
        let infos: Vec<DeviceInfo> = devices.iter().map(|(_, i)| i.clone()).collect();
        let choice = device_select::choose(&infos, options.device.as_ref())?;
        let (physical, info) = devices[choice.chosen].clone();

        // SAFETY: `physical` belongs to `instance`.
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let queue_family = families
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .ok_or_else(|| Error::Unsupported {
                what: "a compute queue".into(),
            })? as u32;
        let priorities = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let use_import = options.zero_copy && info.external_memory_host;
        let access = match options.access {
            AccessPath::Auto => device_select::access_rule(&info),
            AccessPath::DeviceAddress if !info.buffer_device_address => {
                return Err(Error::Unsupported {
                    what: format!("{}: bufferDeviceAddress (Vulkan 1.2)", info.name),
                })
            }
            a => a,
        };
        let bda = access == AccessPath::DeviceAddress;
        let ext_names = [ash::ext::external_memory_host::NAME.as_ptr()];
        let mut features12 = vk::PhysicalDeviceVulkan12Features::default().buffer_device_address(true);
        let mut dinfo = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        if use_import {
            dinfo = dinfo.enabled_extension_names(&ext_names);
        }
        if bda {
            dinfo = dinfo.push_next(&mut features12);
        }
        // SAFETY: the create info and what it points to live until the call returns.
        let device = unsafe { instance.create_device(physical, &dinfo, None) }
            .ctx("vkCreateDevice", "opening the device")?;
        partial.device = Some(device);
        let device = partial.device.as_ref().expect("just set");
        // SAFETY: the family and index were requested at device creation.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let host_import = use_import.then(|| HostImport::new(instance, physical, device, bda));

        // SAFETY: `physical` belongs to `instance`.
        let props = unsafe { instance.get_physical_device_properties(physical) };
        let lim = &props.limits;
        if options.local_size > lim.max_compute_work_group_size[0]
            || options.local_size > lim.max_compute_work_group_invocations
        {
            return Err(Error::invalid(
                "local_size",
                None,
                format!(
                    "{} exceeds the device's maxComputeWorkGroupSize[0] ({}) or maxComputeWorkGroupInvocations ({})",
                    options.local_size, lim.max_compute_work_group_size[0], lim.max_compute_work_group_invocations
                ),
            ));
        }
        let variant = match options.variant {
            ShaderVariant::Auto if info.device_type == "cpu" => ShaderVariant::Wide,
            ShaderVariant::Auto => ShaderVariant::Lane,
            v => v,
        };
        let bindings = lim
            .max_per_stage_descriptor_storage_buffers
            .min(lim.max_descriptor_set_storage_buffers)
            .min(MAX_LAYOUT_BINDINGS);
        let mut max_binding = u64::from(lim.max_storage_buffer_range);
        if info.max_allocation_size > 0 {
            max_binding = max_binding.min(info.max_allocation_size);
        }
        let mut max_groups = lim.max_compute_work_group_count[0];
        if let Some(cap) = options.max_workgroups_per_dispatch {
            max_groups = max_groups.min(cap.max(1));
        }
        let limits = Limits {
            max_binding_bytes: max_binding,
            max_groups,
            offset_align: lim
                .min_storage_buffer_offset_alignment
                .max(lim.min_uniform_buffer_offset_alignment)
                .max(lim.non_coherent_atom_size)
                .max(64),
            storage_align: lim.min_storage_buffer_offset_alignment.max(1),
            max_allocation: if info.max_allocation_size > 0 {
                info.max_allocation_size
            } else {
                u64::MAX
            },
            max_uniform_bytes: u64::from(lim.max_uniform_buffer_range),
        };
        let memory = Memory::new(
            instance,
            device,
            physical,
            options.memory == MemoryStrategy::Staging,
            options.force_flush,
            lim.non_coherent_atom_size,
            bda,
        )?;
        let uniform_vec4s = (limits.max_uniform_bytes / 16).min(1 << 16) as u32;
        let pipelines = match Pipelines::new(
            device,
            variant,
            access,
            options.local_size,
            bindings,
            uniform_vec4s,
        ) {
            Ok(p) => p,
            Err(e) => {
                memory.destroy();
                return Err(e);
            }
        };
        let (entry, instance, messenger, device) = partial.take();
        Ok(Gpu {
            entry,
            instance,
            messenger,
            info,
            choice,
            device,
            queue: Mutex::new(queue),
            queue_family,
            pipelines,
            memory,
            pool: SlotPool::new(),
            retired: Retirement::default(),
            timeouts: AtomicU64::new(0),
            limits,
            options,
            host_import,
            round_trip: Mutex::new(None),
            floor: std::sync::OnceLock::new(),
            cpu_crossovers: Mutex::new(std::collections::HashMap::new()),
            track_cache: Default::default(),
        })
    }

    /// Seconds of one device round trip: the median of 9, measured on first use.
    pub(crate) fn floor_seconds(&self) -> Result<f64> {
        if let Some(f) = self.floor.get() {
            return Ok(*f);
        }
        self.round_trip()?;
        let mut t = Vec::with_capacity(9);
        for _ in 0..9 {
            let start = std::time::Instant::now();
            self.round_trip()?;
            t.push(start.elapsed().as_secs_f64());
        }
        t.sort_by(f64::total_cmp);
        Ok(*self.floor.get_or_init(|| t[t.len() / 2]))
    }

    /// Under [`crate::CpuBelow::Auto`], the item count below which calls of the operation
    /// named `op` (its plain form's name) run on the CPU reference, once measured.
    pub fn cpu_crossover(&self, op: &str) -> Option<usize> {
        self.cpu_crossovers
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(op)
            .copied()
    }

    /// Records the CPU crossover of `op`.
    pub(crate) fn set_cpu_crossover(&self, op: &'static str, items: usize) {
        self.cpu_crossovers
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(op, items);
    }

    /// The command buffer of [`Gpu::round_trip`], under its lock.
    pub(crate) fn round_trip_slot(
        &self,
    ) -> std::sync::MutexGuard<'_, Option<crate::exec::round_trip::RoundTrip>> {
        self.round_trip.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The logical device.
    pub(crate) fn device(&self) -> &ash::Device {
        &self.device
    }

    /// Device memory: allocation, counters, mapping rules.
    pub(crate) fn memory(&self) -> &Memory {
        &self.memory
    }

    /// The device copies of host tracks kept between plain calls.
    pub(crate) fn track_cache(&self) -> &crate::resident::cache::TrackCache {
        &self.track_cache
    }

    /// Limits the executor works within.
    pub(crate) fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The compute pipelines.
    pub(crate) fn pipelines(&self) -> &Pipelines {
        &self.pipelines
    }

    /// The streaming slots.
    pub(crate) fn pool(&self) -> &SlotPool {
        &self.pool
    }

    /// Zero-copy import, where enabled and offered.
    pub(crate) fn host_import(&self) -> Option<&HostImport> {
        self.host_import.as_ref()
    }

    /// The queue family of the one queue.
    pub(crate) fn queue_family(&self) -> u32 {
        self.queue_family
    }

    /// A buffer of `size` bytes for `usage`, placed as asked.
    pub(crate) fn create_buffer(
        &self,
        size: u64,
        usage: vk::BufferUsageFlags,
        placement: Placement,
    ) -> Result<DeviceBuffer> {
        self.memory.create(&self.device, size, usage, placement)
    }

    /// Frees a buffer the device no longer uses.
    pub(crate) fn free_buffer(&self, b: DeviceBuffer) {
        self.memory.free(&self.device, b);
    }

    /// Makes host writes to `b` visible to the device.
    pub(crate) fn flush(&self, b: &DeviceBuffer) -> Result<()> {
        self.memory.flush(&self.device, b)
    }

    /// Makes device writes to `b` visible to the host.
    pub(crate) fn invalidate(&self, b: &DeviceBuffer) -> Result<()> {
        self.memory.invalidate(&self.device, b)
    }

    /// The queue, under its lock. A panic elsewhere while the lock was held leaves the queue
    /// itself intact, so a poisoned lock is recovered, never skipped: waits on the queue guard
    /// caller memory.
    fn queue(&self) -> std::sync::MutexGuard<'_, vk::Queue> {
        self.queue.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Submits `cmd`; `fence` signals when it has finished.
    pub(crate) fn submit_commands(
        &self,
        cmd: vk::CommandBuffer,
        fence: vk::Fence,
        during: &str,
    ) -> Result<()> {
        let cmds = [cmd];
        let submit = vk::SubmitInfo::default().command_buffers(&cmds);
        let queue = self.queue();
        // SAFETY: the command buffer is recorded and not pending; the fence is unsignalled and
        // not in use; the queue is externally synchronised by its lock.
        unsafe { self.device.queue_submit(*queue, &[submit], fence) }.ctx("vkQueueSubmit", during)
    }

    /// Waits for `fence` with the configured timeout; a timeout is counted. Short work is
    /// polled for a few microseconds first, so that a call that finishes quickly does not pay
    /// for putting the thread to sleep and waking it again.
    pub(crate) fn wait_fence(&self, fence: vk::Fence, during: &str) -> Result<()> {
        const SPIN: std::time::Duration = std::time::Duration::from_micros(20);
        let started = std::time::Instant::now();
        let spin_until = started + SPIN.min(self.options.timeout);
        loop {
            // SAFETY: the fence is alive while its owner waits on it.
            match unsafe { self.device.get_fence_status(fence) } {
                Ok(true) => return Ok(()),
                Ok(false) if std::time::Instant::now() < spin_until => std::hint::spin_loop(),
                Ok(false) => break,
                Err(r) => return Err(Error::vk("vkGetFenceStatus", during, r)),
            }
        }
        let left = self.options.timeout.saturating_sub(started.elapsed());
        let ns = u64::try_from(left.as_nanos()).unwrap_or(u64::MAX);
        // SAFETY: the fence is alive while its owner waits on it.
        match unsafe { self.device.wait_for_fences(&[fence], true, ns) } {
            Ok(()) => Ok(()),
            Err(vk::Result::TIMEOUT) => {
                self.timeouts.fetch_add(1, Ordering::SeqCst);
                Err(Error::Timeout {
                    timeout: self.options.timeout,
                    during: during.to_string(),
                })
            }
            Err(r) => Err(Error::vk("vkWaitForFences", during, r)),
        }
    }

    /// Number of waits that timed out so far.
    pub(crate) fn timeouts(&self) -> u64 {
        self.timeouts.load(Ordering::SeqCst)
    }

    /// Waits, without a time limit, until the queue has finished all submitted work. Used only
    /// where memory the device may still access is about to be handed back to the caller or
    /// freed after a timeout.
    pub(crate) fn wait_queue_idle(&self) {
        let queue = self.queue();
        // SAFETY: the queue is externally synchronised by its lock. An error means the device
        // is lost: nothing runs any more either way.
        let _ = unsafe { self.device.queue_wait_idle(*queue) };
    }

    /// Keeps what a timed-out call left behind until its fences signal.
    pub(crate) fn retire(&self, r: Retired) {
        self.retired.push(r);
    }

    /// Whether work that ran past its timeout may still be running.
    pub(crate) fn has_retired(&self) -> bool {
        !self.retired.is_empty()
    }

    /// Releases what finished timed-out work left behind. Never waits.
    pub(crate) fn reclaim(&self) {
        for r in self.retired.take_done(&self.device) {
            self.release(r);
        }
    }

    /// After a timeout, waits for the queue before mapped memory is handed out again, and
    /// releases what timed-out calls left behind.
    pub(crate) fn settle_after_timeout(&self) {
        if self.has_retired() {
            self.wait_queue_idle();
            self.reclaim();
        }
    }

    /// Releases the items of a retired entry whose work has finished.
    fn release(&self, r: Retired) {
        for item in r.items {
            match item {
                Retiree::Slot(s) => self.pool.release(*s),
                Retiree::Buffer(b) => self.free_buffer(b),
                // SAFETY: the entry's fences have signalled: nothing uses these any more.
                Retiree::Fence(f) => unsafe { self.device.destroy_fence(f, None) },
                // SAFETY: as above.
                Retiree::CommandPool(p) => unsafe { self.device.destroy_command_pool(p, None) },
                // SAFETY: as above.
                Retiree::DescriptorPool(p) => unsafe { self.device.destroy_descriptor_pool(p, None) },
                Retiree::Budget(bytes) => self.pool.unreserve_bytes(bytes),
            }
        }
    }

    /// The device in use.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.info
    }

    /// Why this device was chosen, and why each other one was not.
    pub fn choice(&self) -> &Choice {
        &self.choice
    }

    /// The options in force.
    pub fn options(&self) -> &GpuOptions {
        &self.options
    }

    /// The shader variant compiled for this device (never `Auto`).
    pub fn shader_variant(&self) -> ShaderVariant {
        self.pipelines.variant()
    }

    /// How the kernels reach their buffers on this device (never `Auto`).
    pub fn access_path(&self) -> AccessPath {
        self.pipelines.access()
    }

    /// Whether large caller slices are read and written in place (`VK_EXT_external_memory_host`).
    pub fn uses_zero_copy(&self) -> bool {
        self.host_import.is_some()
    }

    /// Whether streamed buffers are mapped in place (`true`) or staged through copies.
    pub fn uses_direct_memory(&self) -> bool {
        self.memory.direct()
    }

    /// Device memory held now and at peak. Device copies of tracks that were dropped are freed
    /// first (see [`Gpu::sample_tracks`]), so `current` counts only copies still in use.
    pub fn memory_stats(&self) -> MemoryStats {
        self.collect_track_copies();
        let (current, peak, imported, blocks) = self.memory.stats();
        MemoryStats {
            current,
            peak,
            imported,
            blocks,
        }
    }

    /// Every validation message collected since the last call (empty without validation).
    pub fn take_validation_messages(&self) -> Vec<ValidationMessage> {
        self.messenger.as_ref().map(|m| m.log.take()).unwrap_or_default()
    }

    /// Validation errors collected so far (kept; see [`Gpu::take_validation_messages`]).
    pub fn validation_errors(&self) -> Vec<ValidationMessage> {
        self.messenger
            .as_ref()
            .map(|m| m.log.errors())
            .unwrap_or_default()
    }

    /// Whether validation is on.
    pub fn validation_enabled(&self) -> bool {
        self.messenger.is_some()
    }
}

impl Drop for Gpu {
    fn drop(&mut self) {
        // SAFETY: after the wait nothing on the device runs; every object is destroyed once,
        // children before the device, the device before the instance.
        unsafe {
            // Errors here mean the device is lost; everything is destroyed regardless.
            let _ = self.device.device_wait_idle();
            for r in self.retired.take_all() {
                self.release(r);
            }
            self.track_cache.destroy(self);
            if let Some(rt) = self.round_trip_slot().take() {
                rt.destroy(self);
            }
            self.pool.destroy(self);
            self.memory.destroy();
            self.pipelines.destroy(&self.device);
            self.device.destroy_device(None);
            if let Some(m) = &self.messenger {
                m.destroy();
            }
            self.instance.destroy_instance(None);
        }
        let _ = &self.entry;
    }
}

/// Owns the objects of a `Gpu` under construction and destroys them if construction fails.
struct Partial {
    entry: Option<ash::Entry>,
    instance: Option<ash::Instance>,
    messenger: Option<Messenger>,
    device: Option<ash::Device>,
}

impl Partial {
    fn take(&mut self) -> (ash::Entry, ash::Instance, Option<Messenger>, ash::Device) {
        (
            self.entry.take().expect("set first"),
            self.instance.take().expect("set first"),
            self.messenger.take(),
            self.device.take().expect("set before take"),
        )
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        // SAFETY: whatever exists was created here and is not used by anything else.
        unsafe {
            if let Some(d) = self.device.take() {
                d.destroy_device(None);
            }
            // The messenger's log must outlive the instance: the layer may still report while
            // the instance is destroyed.
            let messenger = self.messenger.take();
            if let Some(m) = &messenger {
                m.destroy();
            }
            if let Some(i) = self.instance.take() {
                i.destroy_instance(None);
            }
            drop(messenger);
        }
    }
}

// The Vulkan handles inside are plain integers or ash dispatch tables; every piece of mutable
// state (queue, pool, allocator, logs, counters) sits behind a Mutex or an atomic.
const _: () = {
    const fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Gpu>();
};
