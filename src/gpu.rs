//! The Vulkan context: instance, chosen device, one queue, pipelines and the streaming pool.

use crate::device_select::{self, Choice, DeviceInfo};
use crate::error::{Error, Result, VkContext, INSTALL_HINT};
use crate::kernels::Kernels;
use crate::memory::{HostImport, MemoryCounters, MemoryModel};
use crate::options::{GpuOptions, MemoryStrategy, ShaderVariant};
use crate::validation::{Messenger, ValidationLog, ValidationMessage, VALIDATION_LAYER};
use crate::working_set::SlotPool;
use ash::vk;
use std::ffi::CStr;
use std::sync::atomic::Ordering;
use std::sync::Mutex;

/// Limits the dispatch path works within, after option overrides.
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
}

/// Device memory held by a [`Gpu`] for streaming, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryStats {
    /// Bytes allocated now.
    pub current: u64,
    /// Most bytes allocated at any one time since creation.
    pub peak: u64,
    /// Caller memory read or written in place (zero-copy) so far, in bytes; not part of
    /// `current` or `peak`.
    pub imported: u64,
}

/// A Vulkan device ready to transform data. `Send + Sync`: share it between threads by
/// reference or in an `Arc`; calls from several threads run concurrently and each gets its
/// own working memory within the budget.
pub struct Gpu {
    // Field order is drop-irrelevant: `Drop` tears everything down explicitly.
    pub(crate) entry: ash::Entry,
    pub(crate) instance: ash::Instance,
    messenger: Option<Messenger>,
    info: DeviceInfo,
    choice: Choice,
    pub(crate) device: ash::Device,
    pub(crate) queue: Mutex<vk::Queue>,
    pub(crate) queue_family: u32,
    pub(crate) kernels: Kernels,
    pub(crate) memory: MemoryModel,
    pub(crate) counters: MemoryCounters,
    pub(crate) pool: SlotPool,
    /// Constant buffers of calls whose work ran past the timeout; freed on drop.
    pub(crate) stuck_constants: Mutex<Vec<(Vec<crate::memory::Allocation>, u64)>>,
    /// Command pools and fences of one-off copies whose wait timed out, freed once the fence
    /// has signalled. Memory those copies used waits in `stuck_constants` until then.
    pub(crate) stuck_one_offs: Mutex<Vec<(vk::CommandPool, vk::Fence)>>,
    /// Number of waits that ran past the timeout so far (work may still be running).
    pub(crate) timed_out: std::sync::atomic::AtomicU64,
    pub(crate) limits: Limits,
    pub(crate) options: GpuOptions,
    /// Zero-copy import of caller memory, where enabled and offered.
    pub(crate) host_import: Option<HostImport>,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu")
            .field("device", &self.info.name)
            .field("variant", &self.kernels.variant)
            .field("direct_memory", &self.memory.direct)
            .finish()
    }
}

fn load_entry() -> Result<ash::Entry> {
    // SAFETY: loading the system Vulkan loader; vkxform calls only what it exports.
    unsafe { ash::Entry::load() }.map_err(|e| Error::NoDevice {
        reason: format!("the Vulkan loader (libvulkan.so.1) could not be loaded: {e}"),
        hint: INSTALL_HINT.into(),
    })
}

fn has_layer(entry: &ash::Entry, name: &CStr) -> bool {
    unsafe { entry.enumerate_instance_layer_properties() }
        .map(|ls| ls.iter().any(|l| l.layer_name_as_c_str().ok() == Some(name)))
        .unwrap_or(false)
}

fn create_instance(entry: &ash::Entry, validation: bool, log: &ValidationLog) -> Result<ash::Instance> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"vkxform")
        .engine_name(c"vkxform")
        .api_version(vk::API_VERSION_1_1);
    let layers = [VALIDATION_LAYER.as_ptr()];
    let exts = [
        ash::ext::debug_utils::NAME.as_ptr(),
        ash::ext::validation_features::NAME.as_ptr(),
    ];
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut debug = Messenger::create_info(log);
    let mut info = vk::InstanceCreateInfo::default().application_info(&app);
    if validation {
        if !has_layer(entry, VALIDATION_LAYER) {
            return Err(Error::Unsupported {
                what:
                    "VK_LAYER_KHRONOS_validation is not installed (apt-get install vulkan-validationlayers)"
                        .into(),
            });
        }
        info = info
            .enabled_layer_names(&layers)
            .enabled_extension_names(&exts)
            .push_next(&mut features)
            .push_next(&mut debug);
    }
    unsafe { entry.create_instance(&info, None) }.map_err(|r| match r {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => Error::NoDevice {
            reason: "no Vulkan driver is installed (VK_ERROR_INCOMPATIBLE_DRIVER)".into(),
            hint: INSTALL_HINT.into(),
        },
        r => Error::vk("vkCreateInstance", "creating the Vulkan instance", r),
    })
}

fn physical_devices(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    let pds = unsafe { instance.enumerate_physical_devices() }.map_err(|r| match r {
        vk::Result::ERROR_INITIALIZATION_FAILED => Error::NoDevice {
            reason: "the Vulkan loader found no driver".into(),
            hint: INSTALL_HINT.into(),
        },
        r => Error::vk("vkEnumeratePhysicalDevices", "listing devices", r),
    })?;
    pds.into_iter()
        .enumerate()
        .map(|(i, pd)| Ok((pd, device_select::describe(instance, pd, i)?)))
        .collect()
}

/// Lists every Vulkan device with what vkxform knows about it, and which one
/// [`Gpu::with_options`] would choose given `options` (and why).
pub fn enumerate_devices(options: &GpuOptions) -> Result<(Vec<DeviceInfo>, Result<Choice>)> {
    let entry = load_entry()?;
    let log = ValidationLog::default();
    let instance = create_instance(&entry, false, &log)?;
    let result = physical_devices(&instance);
    unsafe { instance.destroy_instance(None) };
    let infos: Vec<DeviceInfo> = result?.into_iter().map(|(_, i)| i).collect();
    let choice = device_select::choose(&infos, options.device.as_ref());
    Ok((infos, choice))
}

impl Gpu {
    /// Creates a context on the preferred device, with options from the environment
    /// ([`GpuOptions::from_env`]). With no Vulkan driver this fails with [`Error::NoDevice`],
    /// whose message says how to install one.
    pub fn new() -> Result<Self> {
        Self::with_options(GpuOptions::from_env())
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
            let handle = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .ctx("vkCreateDebugUtilsMessengerEXT", "enabling validation")?;
            partial.messenger = Some(Messenger { loader, handle, log });
        }
        let devices = physical_devices(instance)?;
        let infos: Vec<DeviceInfo> = devices.iter().map(|(_, i)| i.clone()).collect();
        let choice = device_select::choose(&infos, options.device.as_ref())?;
        let (physical, info) = devices[choice.chosen].clone();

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
        let ext_names = [ash::ext::external_memory_host::NAME.as_ptr()];
        let mut dinfo = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        if use_import {
            dinfo = dinfo.enabled_extension_names(&ext_names);
        }
        let device = unsafe { instance.create_device(physical, &dinfo, None) }
            .ctx("vkCreateDevice", "opening the device")?;
        partial.device = Some(device);
        let device = partial.device.as_ref().expect("just set");
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let host_import = use_import.then(|| {
            let mut ext_props = vk::PhysicalDeviceExternalMemoryHostPropertiesEXT::default();
            let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut ext_props);
            unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
            HostImport {
                fp: ash::ext::external_memory_host::Device::new(instance, device),
                align: ext_props.min_imported_host_pointer_alignment.max(1),
            }
        });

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
        let kernels = Kernels::new(device, variant, options.local_size)?;
        let mem_props = unsafe { instance.get_physical_device_memory_properties(physical) };
        let memory = MemoryModel::new(
            mem_props,
            options.memory == MemoryStrategy::Staging,
            options.force_flush,
        );
        let mut max_binding = u64::from(props.limits.max_storage_buffer_range);
        if info.max_allocation_size > 0 {
            max_binding = max_binding.min(info.max_allocation_size);
        }
        let mut max_groups = props.limits.max_compute_work_group_count[0];
        if let Some(cap) = options.max_workgroups_per_dispatch {
            max_groups = max_groups.min(cap.max(1));
        }
        let limits = Limits {
            max_binding_bytes: max_binding,
            max_groups,
            offset_align: props
                .limits
                .min_storage_buffer_offset_alignment
                .max(props.limits.non_coherent_atom_size)
                .max(64),
            storage_align: props.limits.min_storage_buffer_offset_alignment.max(1),
            max_allocation: if info.max_allocation_size > 0 {
                info.max_allocation_size
            } else {
                u64::MAX
            },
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
            kernels,
            memory,
            counters: MemoryCounters::default(),
            pool: SlotPool::new(),
            stuck_constants: Mutex::new(Vec::new()),
            stuck_one_offs: Mutex::new(Vec::new()),
            timed_out: std::sync::atomic::AtomicU64::new(0),
            limits,
            options,
            host_import,
        })
    }

    /// Waits, without a time limit, until the queue has finished all submitted work. Used only
    /// where memory the device may still access is about to be handed back to the caller
    /// after a timeout. Takes the queue lock, as `vkQueueWaitIdle` requires.
    pub(crate) fn wait_queue_idle(&self) {
        if let Ok(q) = self.queue.lock() {
            // An error here means the device is lost: nothing runs any more either way.
            let _ = unsafe { self.device.queue_wait_idle(*q) };
        }
    }

    /// After any timeout, waits for the queue before mapped memory is handed out again, and
    /// frees what timed-out calls left behind.
    pub(crate) fn settle_after_timeout(&self) {
        if self.timed_out.load(Ordering::SeqCst) == 0 {
            return;
        }
        self.wait_queue_idle();
        self.reclaim_stuck_constants();
    }

    /// Frees what timed-out calls left behind once their work is done: one-off command pools
    /// whose fence has signalled, then, when no stuck slot or one-off copy remains, their memory.
    /// Never waits; does nothing until a wait has timed out.
    pub(crate) fn reclaim_stuck_constants(&self) {
        if self.timed_out.load(Ordering::SeqCst) == 0 {
            return;
        }
        if let Ok(mut v) = self.stuck_one_offs.lock() {
            v.retain(|&(pool, fence)| {
                // An error means the device is lost: the fence never signals, keep the objects.
                let done = matches!(unsafe { self.device.get_fence_status(fence) }, Ok(true));
                if done {
                    unsafe {
                        self.device.destroy_fence(fence, None);
                        self.device.destroy_command_pool(pool, None);
                    }
                }
                !done
            });
            if !v.is_empty() {
                return;
            }
        }
        if self.pool.has_stuck(self) {
            return;
        }
        if let Ok(mut v) = self.stuck_constants.lock() {
            for (allocs, bytes) in v.drain(..) {
                for a in allocs {
                    unsafe { a.destroy(&self.device, &self.counters) };
                }
                self.pool.unreserve_bytes(bytes);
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
        self.kernels.variant
    }

    /// Whether large caller slices are read and written in place (`VK_EXT_external_memory_host`).
    pub fn uses_zero_copy(&self) -> bool {
        self.host_import.is_some()
    }

    /// Whether streamed buffers are mapped in place (`true`) or staged through copies.
    pub fn uses_direct_memory(&self) -> bool {
        self.memory.direct
    }

    /// Streaming memory held now and at peak.
    pub fn memory_stats(&self) -> MemoryStats {
        MemoryStats {
            current: self.counters.current.load(Ordering::SeqCst),
            peak: self.counters.peak.load(Ordering::SeqCst),
            imported: self.counters.imported.load(Ordering::SeqCst),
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
        unsafe {
            // Errors here mean the device is lost; everything is destroyed regardless.
            let _ = self.device.device_wait_idle();
            self.pool.destroy(self);
            if let Ok(mut v) = self.stuck_one_offs.lock() {
                for (pool, fence) in v.drain(..) {
                    self.device.destroy_fence(fence, None);
                    self.device.destroy_command_pool(pool, None);
                }
            }
            if let Ok(mut v) = self.stuck_constants.lock() {
                for (allocs, _) in v.drain(..) {
                    for a in allocs {
                        a.destroy(&self.device, &self.counters);
                    }
                }
            }
            self.kernels.destroy(&self.device);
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
// state (queue, pool, logs, counters) sits behind a Mutex or an atomic.
const _: () = {
    const fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Gpu>();
};
