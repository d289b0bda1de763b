//! Buffers in device memory, sub-allocated from blocks by `gpu-allocator`, so that per-call
//! uploads, staging and status buffers reuse memory instead of calling `vkAllocateMemory` each
//! time. Buffers larger than a block get a block of their own.

use crate::error::{Error, Result, VkContext};
use crate::mem::align_up;
use ash::vk;
use gpu_allocator::vulkan::{
    Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc,
};
use gpu_allocator::{AllocationSizes, AllocatorDebugSettings, MemoryLocation};
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

/// Size of the memory blocks buffers are sub-allocated from. Large enough that the constant
/// data of a typical call (1,000 tracks of 1,000 keys: 20 MB) fits one block and is not a
/// dedicated allocation each time.
const BLOCK_BYTES: u64 = 64 << 20;

/// A mapped host pointer into device memory. Only this wrapper is `Send`/`Sync`, not the
/// buffers that hold it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MappedPtr(NonNull<u8>);

// SAFETY: the pointer is an address inside a persistently mapped memory block, valid for as long
// as the `DeviceBuffer` holding it exists. Every owner of such a buffer (a streaming slot, the
// constant data of one call, a `GpuBuffer`, a staging copy) touches it only while it holds the
// buffer exclusively (`&mut`, or a slot taken from the pool) or, for shared reads of a
// `GpuBuffer`, while no device work writes it (operations finish before they return; after a
// timeout, access waits for the device first).
unsafe impl Send for MappedPtr {}
// SAFETY: as for `Send`: the wrapper itself is only an address.
unsafe impl Sync for MappedPtr {}

impl MappedPtr {
    /// The address.
    pub(crate) fn as_ptr(self) -> *mut u8 {
        self.0.as_ptr()
    }
}

/// Where a buffer should live.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Placement {
    /// Used in place by both the host (mapped) and the device.
    Direct,
    /// Device-local only.
    DeviceLocal,
    /// Host-visible staging memory, preferably cached (fast to read back).
    Staging,
}

/// Live byte counts of the buffers of one `Gpu`.
#[derive(Debug, Default)]
struct Counters {
    current: AtomicU64,
    peak: AtomicU64,
    /// Bytes of caller memory imported (zero-copy) so far.
    imported: AtomicU64,
}

/// The memory of one device: memory-type choices, the block allocator and byte counters.
pub(crate) struct Memory {
    /// `None` only once [`Memory::destroy`] has run.
    allocator: Mutex<Option<Allocator>>,
    props: vk::PhysicalDeviceMemoryProperties,
    /// Whether streamed buffers are used mapped in place (no staging).
    direct: bool,
    /// Flush and invalidate even coherent memory.
    force_flush: bool,
    /// `nonCoherentAtomSize`: every buffer's range is a multiple of it, so flushes are exact.
    atom: u64,
    /// Whether storage buffers get a device address (the kernels reach them through it).
    device_address: bool,
    counters: Counters,
}

/// A buffer with its memory, mapped when host-visible. Freed by value with [`Memory::free`].
#[derive(Debug)]
pub(crate) struct DeviceBuffer {
    buffer: vk::Buffer,
    allocation: Allocation,
    /// Bytes counted for this buffer (its size rounded up to whole atoms).
    bytes: u64,
    mapped: Option<MappedPtr>,
    coherent: bool,
    /// The buffer's device address (0 where buffers have none).
    address: u64,
}

impl Memory {
    /// Chooses memory types for `physical` and creates the block allocator.
    pub(crate) fn new(
        instance: &ash::Instance,
        device: &ash::Device,
        physical: vk::PhysicalDevice,
        prefer_staging: bool,
        force_flush: bool,
        non_coherent_atom: u64,
        device_address: bool,
    ) -> Result<Self> {
        // SAFETY: a plain query of a device of this instance.
        let props = unsafe { instance.get_physical_device_memory_properties(physical) };
        let want = vk::MemoryPropertyFlags::DEVICE_LOCAL
            | vk::MemoryPropertyFlags::HOST_VISIBLE
            | vk::MemoryPropertyFlags::HOST_CACHED;
        let has_direct = props
            .memory_types_as_slice()
            .iter()
            .any(|t| t.property_flags.contains(want));
        let mut debug_settings = AllocatorDebugSettings::default();
        // Every buffer is freed by value before the allocator goes; nothing to report.
        debug_settings.log_leaks_on_shutdown = false;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings,
            buffer_device_address: device_address,
            allocation_sizes: AllocationSizes::new(BLOCK_BYTES, BLOCK_BYTES),
        })
        .map_err(|e| allocator_error(e, "creating the memory allocator"))?;
        Ok(Memory {
            allocator: Mutex::new(Some(allocator)),
            props,
            direct: has_direct && !prefer_staging,
            force_flush,
            atom: non_coherent_atom.max(16),
            device_address,
            counters: Counters::default(),
        })
    }

    /// Whether streamed buffers are mapped in place (`true`) or staged through copies.
    pub(crate) fn direct(&self) -> bool {
        self.direct
    }

    /// The placement of streamed and resident storage buffers.
    pub(crate) fn storage_placement(&self) -> Placement {
        if self.direct {
            Placement::Direct
        } else {
            Placement::DeviceLocal
        }
    }

    /// The memory properties of the physical device.
    pub(crate) fn properties(&self) -> &vk::PhysicalDeviceMemoryProperties {
        &self.props
    }

    fn allocator(&self) -> MutexGuard<'_, Option<Allocator>> {
        // The allocator's state stays consistent across a panic elsewhere: recover it.
        self.allocator.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Picks a memory type allowed by `bits` for `placement`, best first.
    fn pick(&self, bits: u32, placement: Placement) -> Option<(u32, vk::MemoryPropertyFlags)> {
        use vk::MemoryPropertyFlags as F;
        let prefs: &[(F, F)] = match placement {
            Placement::Direct => &[
                (
                    F::DEVICE_LOCAL | F::HOST_VISIBLE | F::HOST_CACHED | F::HOST_COHERENT,
                    F::empty(),
                ),
                (F::DEVICE_LOCAL | F::HOST_VISIBLE | F::HOST_CACHED, F::empty()),
                (F::HOST_VISIBLE | F::HOST_CACHED, F::empty()),
                (F::HOST_VISIBLE, F::empty()),
            ],
            Placement::DeviceLocal => &[
                (F::DEVICE_LOCAL, F::HOST_VISIBLE),
                (F::DEVICE_LOCAL, F::empty()),
                (F::empty(), F::empty()),
            ],
            Placement::Staging => &[
                (
                    F::HOST_VISIBLE | F::HOST_CACHED | F::HOST_COHERENT,
                    F::DEVICE_LOCAL,
                ),
                (F::HOST_VISIBLE | F::HOST_CACHED, F::DEVICE_LOCAL),
                (F::HOST_VISIBLE | F::HOST_CACHED, F::empty()),
                (F::HOST_VISIBLE | F::HOST_COHERENT, F::empty()),
                (F::HOST_VISIBLE, F::empty()),
            ],
        };
        let types = self.props.memory_types_as_slice();
        for (need, avoid) in prefs {
            for (i, t) in types.iter().enumerate() {
                if bits & (1 << i) != 0
                    && t.property_flags.contains(*need)
                    && !t.property_flags.intersects(*avoid)
                {
                    return Some((i as u32, t.property_flags));
                }
            }
        }
        None
    }

    /// Creates a buffer of `size` bytes with `usage` in memory chosen for `placement`.
    pub(crate) fn create(
        &self,
        device: &ash::Device,
        size: u64,
        usage: vk::BufferUsageFlags,
        placement: Placement,
    ) -> Result<DeviceBuffer> {
        let during = "allocating a buffer";
        let bytes = align_up(size.max(16), self.atom);
        let addressed = self.device_address && usage.contains(vk::BufferUsageFlags::STORAGE_BUFFER);
        let usage = if addressed {
            usage | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS
        } else {
            usage
        };
        let info = vk::BufferCreateInfo::default()
            .size(bytes)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: a valid create info; the buffer is destroyed on every error path below.
        let buffer = unsafe { device.create_buffer(&info, None) }.ctx("vkCreateBuffer", during)?;
        // SAFETY: `buffer` was just created on `device`.
        let destroy_buffer = || unsafe { device.destroy_buffer(buffer, None) };
        // SAFETY: as above.
        let mut req = unsafe { device.get_buffer_memory_requirements(buffer) };
        let Some((type_index, flags)) = self.pick(req.memory_type_bits, placement) else {
            destroy_buffer();
            return Err(Error::Unsupported {
                what: format!(
                    "no memory type for {placement:?} buffers (memoryTypeBits {:#x})",
                    req.memory_type_bits
                ),
            });
        };
        // The allocator takes the one type chosen above; ranges in whole atoms keep every
        // flush and invalidate of a sub-allocation inside its own bytes.
        req.memory_type_bits = 1 << type_index;
        req.size = align_up(req.size, self.atom);
        req.alignment = req.alignment.max(self.atom).next_power_of_two();
        let allocated = match self.allocator().as_mut() {
            Some(a) => a
                .allocate(&AllocationCreateDesc {
                    name: "vkxform",
                    requirements: req,
                    location: MemoryLocation::Unknown,
                    linear: true,
                    allocation_scheme: AllocationScheme::GpuAllocatorManaged,
                })
                .map_err(|e| allocator_error(e, during)),
            None => Err(Error::DeviceLost {
                during: during.into(),
            }),
        };
        let allocation = match allocated {
            Ok(a) => a,
            Err(e) => {
                destroy_buffer();
                return Err(e);
            }
        };
        // SAFETY: the allocation is of a type the buffer allows, aligned and large enough.
        if let Err(r) = unsafe { device.bind_buffer_memory(buffer, allocation.memory(), allocation.offset()) }
        {
            destroy_buffer();
            if let Some(a) = self.allocator().as_mut() {
                let _ = a.free(allocation);
            }
            return Err(Error::vk("vkBindBufferMemory", during, r));
        }
        let mapped = if flags.contains(vk::MemoryPropertyFlags::HOST_VISIBLE) {
            allocation.mapped_ptr().map(|p| MappedPtr(p.cast()))
        } else {
            None
        };
        let address = if addressed {
            // SAFETY: the buffer was created with SHADER_DEVICE_ADDRESS and bound to memory
            // allocated with the device-address flag.
            unsafe {
                device.get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(buffer))
            }
        } else {
            0
        };
        self.counters.add(req.size);
        Ok(DeviceBuffer {
            buffer,
            allocation,
            bytes: req.size,
            mapped,
            coherent: flags.contains(vk::MemoryPropertyFlags::HOST_COHERENT) && !self.force_flush,
            address,
        })
    }

    /// Frees `b`. The device must no longer use it.
    pub(crate) fn free(&self, device: &ash::Device, b: DeviceBuffer) {
        // SAFETY: the caller guarantees the device is done with the buffer; it is consumed here,
        // so it cannot be used or freed again.
        unsafe { device.destroy_buffer(b.buffer, None) };
        if let Some(a) = self.allocator().as_mut() {
            // An error means the allocation was not the allocator's: nothing more to free.
            let _ = a.free(b.allocation);
        }
        self.counters.sub(b.bytes);
    }

    /// Counts `bytes` of caller memory read or written in place.
    pub(crate) fn count_imported(&self, bytes: u64) {
        self.counters.imported.fetch_add(bytes, Ordering::SeqCst);
    }

    /// `(current, peak, imported, blocks)` in bytes.
    pub(crate) fn stats(&self) -> (u64, u64, u64, u64) {
        let blocks = self.allocator().as_ref().map_or(0, |a| a.capacity());
        (
            self.counters.current.load(Ordering::SeqCst),
            self.counters.peak.load(Ordering::SeqCst),
            self.counters.imported.load(Ordering::SeqCst),
            blocks,
        )
    }

    /// Frees the allocator's blocks. Every buffer must have been freed and the device idle.
    pub(crate) fn destroy(&self) {
        drop(self.allocator().take());
    }

    /// Makes host writes to `b` visible to the device (no-op on coherent memory).
    pub(crate) fn flush(&self, device: &ash::Device, b: &DeviceBuffer) -> Result<()> {
        match b.range() {
            // SAFETY: the range lies inside the buffer's mapped memory, in whole atoms.
            Some(range) => unsafe { device.flush_mapped_memory_ranges(&[range]) }
                .ctx("vkFlushMappedMemoryRanges", "flushing mapped memory"),
            None => Ok(()),
        }
    }

    /// Makes device writes to `b` visible to the host (no-op on coherent memory).
    pub(crate) fn invalidate(&self, device: &ash::Device, b: &DeviceBuffer) -> Result<()> {
        match b.range() {
            // SAFETY: as in `flush`.
            Some(range) => unsafe { device.invalidate_mapped_memory_ranges(&[range]) }
                .ctx("vkInvalidateMappedMemoryRanges", "invalidating mapped memory"),
            None => Ok(()),
        }
    }
}

impl Counters {
    fn add(&self, bytes: u64) {
        let now = self.current.fetch_add(bytes, Ordering::SeqCst) + bytes;
        self.peak.fetch_max(now, Ordering::SeqCst);
    }
    fn sub(&self, bytes: u64) {
        self.current.fetch_sub(bytes, Ordering::SeqCst);
    }
}

impl DeviceBuffer {
    /// The Vulkan buffer.
    pub(crate) fn handle(&self) -> vk::Buffer {
        self.buffer
    }

    /// The buffer's device address (0 where buffers have none).
    pub(crate) fn address(&self) -> u64 {
        self.address
    }

    /// The mapping of the whole buffer, where its memory is host-visible.
    pub(crate) fn mapped(&self) -> Option<MappedPtr> {
        self.mapped
    }

    /// Bytes of the buffer (its requested size rounded up to whole atoms).
    pub(crate) fn size(&self) -> u64 {
        self.bytes
    }

    /// The memory range to flush or invalidate; `None` where that is not needed.
    fn range(&self) -> Option<vk::MappedMemoryRange<'static>> {
        if self.coherent || self.mapped.is_none() {
            return None;
        }
        // SAFETY: the memory handle is valid while the allocation lives (it is borrowed here).
        let memory = unsafe { self.allocation.memory() };
        Some(
            vk::MappedMemoryRange::default()
                .memory(memory)
                .offset(self.allocation.offset())
                .size(self.bytes),
        )
    }
}

/// Maps an allocator error to the crate's error type.
fn allocator_error(e: gpu_allocator::AllocationError, during: &str) -> Error {
    use gpu_allocator::AllocationError as A;
    match e {
        A::OutOfMemory => Error::OutOfMemory {
            kind: "device",
            during: during.into(),
        },
        A::NoCompatibleMemoryTypeFound => Error::Unsupported {
            what: format!("a memory type for {during}"),
        },
        other => Error::Unsupported {
            what: format!("{during}: {other}"),
        },
    }
}
