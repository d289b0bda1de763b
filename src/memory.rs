//! Device memory: choosing memory types, allocating buffers, mapping, flush and invalidate.
//!
//! Two shapes of device are handled. Where a memory type is device-local, host-visible and
//! host-cached (CPU devices, integrated GPUs) buffers are mapped once and used in place. Elsewhere
//! (discrete GPUs) storage buffers live in device-local memory and data moves through
//! host-visible staging buffers. Host-visible memory that is not coherent is flushed after host
//! writes and invalidated before host reads.

use crate::error::{Error, Result, VkContext};
use ash::vk;
use std::ptr::NonNull;
use std::sync::atomic::{AtomicU64, Ordering};

/// A mapped host pointer into device memory. Only this wrapper is `Send`/`Sync`: the memory it
/// points into is owned by the [`Allocation`] next to it and lives as long as that allocation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MappedPtr(NonNull<u8>);

// SAFETY: the pointer is an address in a persistently mapped allocation; vkxform only touches
// it while it exclusively holds the slot that owns the allocation.
unsafe impl Send for MappedPtr {}
unsafe impl Sync for MappedPtr {}

impl MappedPtr {
    pub(crate) fn as_ptr(self) -> *mut u8 {
        self.0.as_ptr()
    }
}

/// Memory-type choices made once per device.
#[derive(Debug, Clone)]
pub(crate) struct MemoryModel {
    pub(crate) props: vk::PhysicalDeviceMemoryProperties,
    /// Whether streamed buffers are used mapped in place (no staging).
    pub(crate) direct: bool,
    /// Flush and invalidate even coherent memory.
    pub(crate) force_flush: bool,
}

/// Where an allocation should live.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Placement {
    /// Storage buffer used in place by both the host (mapped) and the device.
    Direct,
    /// Device-local only.
    DeviceLocal,
    /// Host-visible staging memory, preferably cached (fast to read back).
    Staging,
}

impl MemoryModel {
    pub(crate) fn new(
        props: vk::PhysicalDeviceMemoryProperties,
        prefer_staging: bool,
        force_flush: bool,
    ) -> Self {
        let want = vk::MemoryPropertyFlags::DEVICE_LOCAL
            | vk::MemoryPropertyFlags::HOST_VISIBLE
            | vk::MemoryPropertyFlags::HOST_CACHED;
        let has_direct = props
            .memory_types_as_slice()
            .iter()
            .any(|t| t.property_flags.contains(want));
        MemoryModel {
            props,
            direct: has_direct && !prefer_staging,
            force_flush,
        }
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
}

/// Live device-memory byte counts of one `Gpu`.
#[derive(Debug, Default)]
pub(crate) struct MemoryCounters {
    pub(crate) current: AtomicU64,
    pub(crate) peak: AtomicU64,
    /// Bytes of caller memory imported (zero-copy) so far.
    pub(crate) imported: AtomicU64,
}

impl MemoryCounters {
    fn add(&self, bytes: u64) {
        let now = self.current.fetch_add(bytes, Ordering::SeqCst) + bytes;
        self.peak.fetch_max(now, Ordering::SeqCst);
    }
    fn sub(&self, bytes: u64) {
        self.current.fetch_sub(bytes, Ordering::SeqCst);
    }
}

/// A buffer with its own memory, mapped when host-visible.
#[derive(Debug)]
pub(crate) struct Allocation {
    pub(crate) buffer: vk::Buffer,
    memory: vk::DeviceMemory,
    /// Bytes of the memory (at least `size`).
    alloc_size: u64,
    pub(crate) mapped: Option<MappedPtr>,
    coherent: bool,
    /// Whether `alloc_size` is counted in the `Gpu`'s memory counters (imports are not).
    counted: bool,
}

/// `VK_EXT_external_memory_host` on one device.
pub(crate) struct HostImport {
    pub(crate) fp: ash::ext::external_memory_host::Device,
    /// `minImportedHostPointerAlignment`.
    pub(crate) align: u64,
}

impl Allocation {
    /// Creates a buffer of `size` bytes with `usage`, backed by memory chosen for `placement`.
    pub(crate) fn new(
        device: &ash::Device,
        model: &MemoryModel,
        counters: &MemoryCounters,
        size: u64,
        usage: vk::BufferUsageFlags,
        placement: Placement,
    ) -> Result<Self> {
        let during = "allocating a buffer";
        let info = vk::BufferCreateInfo::default()
            .size(size.max(16))
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info; the buffer is destroyed on every error path below.
        let buffer = unsafe { device.create_buffer(&info, None) }.ctx("vkCreateBuffer", during)?;
        let req = unsafe { device.get_buffer_memory_requirements(buffer) };
        let destroy_buffer = || unsafe { device.destroy_buffer(buffer, None) };
        let Some((type_index, flags)) = model.pick(req.memory_type_bits, placement) else {
            destroy_buffer();
            return Err(Error::Unsupported {
                what: format!(
                    "no memory type for {placement:?} buffers (memoryTypeBits {:#x})",
                    req.memory_type_bits
                ),
            });
        };
        let alloc = vk::MemoryAllocateInfo::default()
            .allocation_size(req.size)
            .memory_type_index(type_index);
        let memory = match unsafe { device.allocate_memory(&alloc, None) } {
            Ok(m) => m,
            Err(r) => {
                destroy_buffer();
                return Err(Error::vk("vkAllocateMemory", during, r));
            }
        };
        let free = || unsafe {
            device.destroy_buffer(buffer, None);
            device.free_memory(memory, None);
        };
        if let Err(r) = unsafe { device.bind_buffer_memory(buffer, memory, 0) } {
            free();
            return Err(Error::vk("vkBindBufferMemory", during, r));
        }
        let mapped = if flags.contains(vk::MemoryPropertyFlags::HOST_VISIBLE) {
            match unsafe { device.map_memory(memory, 0, vk::WHOLE_SIZE, vk::MemoryMapFlags::empty()) } {
                Ok(p) => NonNull::new(p.cast::<u8>()).map(MappedPtr),
                Err(r) => {
                    free();
                    return Err(Error::vk("vkMapMemory", during, r));
                }
            }
        } else {
            None
        };
        counters.add(req.size);
        Ok(Allocation {
            buffer,
            memory,
            alloc_size: req.size,
            mapped,
            coherent: flags.contains(vk::MemoryPropertyFlags::HOST_COHERENT) && !model.force_flush,
            counted: true,
        })
    }

    /// Imports the host pages that hold `len` bytes at `ptr` as a storage buffer. Returns the
    /// buffer and the offset of `ptr` inside it, or `None` where the driver offers no
    /// host-coherent memory type for the pointer (the caller then copies instead).
    ///
    /// # Safety
    /// The pages must stay valid (and, for device writes, exclusively borrowed) until the device
    /// no longer uses the buffer.
    pub(crate) unsafe fn import_host(
        device: &ash::Device,
        model: &MemoryModel,
        import: &HostImport,
        ptr: *const u8,
        len: usize,
    ) -> Result<Option<(Self, u64)>> {
        let during = "importing host memory";
        let align = import.align.max(1);
        let addr = ptr as u64;
        let base = addr / align * align;
        let end = align_up(addr + len as u64, align);
        let size = end - base;
        let handle = vk::ExternalMemoryHandleTypeFlags::HOST_ALLOCATION_EXT;
        let mut external = vk::ExternalMemoryBufferCreateInfo::default().handle_types(handle);
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(vk::BufferUsageFlags::STORAGE_BUFFER)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .push_next(&mut external);
        let buffer = unsafe { device.create_buffer(&info, None) }.ctx("vkCreateBuffer", during)?;
        let req = unsafe { device.get_buffer_memory_requirements(buffer) };
        let mut host_props = vk::MemoryHostPointerPropertiesEXT::default();
        let r = unsafe {
            (import.fp.fp().get_memory_host_pointer_properties_ext)(
                device.handle(),
                handle,
                base as *const std::ffi::c_void,
                &mut host_props,
            )
        };
        let types = model.props.memory_types_as_slice();
        let bits = req.memory_type_bits & host_props.memory_type_bits;
        let pick = (0..types.len()).find(|&i| {
            bits & (1 << i) != 0
                && types[i]
                    .property_flags
                    .contains(vk::MemoryPropertyFlags::HOST_COHERENT)
        });
        let (Some(type_index), vk::Result::SUCCESS, true) = (pick, r, req.size <= size) else {
            unsafe { device.destroy_buffer(buffer, None) };
            return Ok(None);
        };
        let mut import_info = vk::ImportMemoryHostPointerInfoEXT::default()
            .handle_type(handle)
            .host_pointer(base as *mut std::ffi::c_void);
        let alloc = vk::MemoryAllocateInfo::default()
            .allocation_size(size)
            .memory_type_index(type_index as u32)
            .push_next(&mut import_info);
        let memory = match unsafe { device.allocate_memory(&alloc, None) } {
            Ok(m) => m,
            Err(_) => {
                unsafe { device.destroy_buffer(buffer, None) };
                return Ok(None);
            }
        };
        if let Err(r) = unsafe { device.bind_buffer_memory(buffer, memory, 0) } {
            unsafe {
                device.destroy_buffer(buffer, None);
                device.free_memory(memory, None);
            }
            return Err(Error::vk("vkBindBufferMemory", during, r));
        }
        let a = Allocation {
            buffer,
            memory,
            alloc_size: size,
            mapped: None,
            coherent: true,
            counted: false,
        };
        Ok(Some((a, addr - base)))
    }

    /// Bytes of the memory behind the buffer.
    pub(crate) fn size(&self) -> u64 {
        self.alloc_size
    }

    /// Makes host writes visible to the device (no-op on coherent memory).
    pub(crate) fn flush(&self, device: &ash::Device) -> Result<()> {
        if self.coherent || self.mapped.is_none() {
            return Ok(());
        }
        let range = vk::MappedMemoryRange::default()
            .memory(self.memory)
            .offset(0)
            .size(vk::WHOLE_SIZE);
        unsafe { device.flush_mapped_memory_ranges(&[range]) }
            .ctx("vkFlushMappedMemoryRanges", "flushing mapped memory")
    }

    /// Makes device writes visible to the host (no-op on coherent memory).
    pub(crate) fn invalidate(&self, device: &ash::Device) -> Result<()> {
        if self.coherent || self.mapped.is_none() {
            return Ok(());
        }
        let range = vk::MappedMemoryRange::default()
            .memory(self.memory)
            .offset(0)
            .size(vk::WHOLE_SIZE);
        unsafe { device.invalidate_mapped_memory_ranges(&[range]) }
            .ctx("vkInvalidateMappedMemoryRanges", "invalidating mapped memory")
    }

    /// Frees the buffer and its memory. The device must no longer use it.
    pub(crate) unsafe fn destroy(&self, device: &ash::Device, counters: &MemoryCounters) {
        unsafe {
            if self.mapped.is_some() {
                device.unmap_memory(self.memory);
            }
            device.destroy_buffer(self.buffer, None);
            device.free_memory(self.memory, None);
        }
        if self.counted {
            counters.sub(self.alloc_size);
        }
    }
}

/// Rounds `x` up to a multiple of `a` (a power of two or any positive number).
pub(crate) fn align_up(x: u64, a: u64) -> u64 {
    x.div_ceil(a) * a
}

/// A zero-filled `Vec` of `n` elements for results. Large ones ask Linux for transparent huge
/// pages first, so that filling them costs a few hundred page faults instead of one per 4 KiB,
/// and are then faulted in on all cores before the device writes them: faults taken while the
/// device writes the results (lavapipe's worker threads, when the `Vec` is imported) cost far
/// more (256 MB of sampled quaternions: 590 ms for the call against 380 ms).
pub(crate) fn output_vec<T: bytemuck::Zeroable + bytemuck::Pod>(n: usize) -> Vec<T> {
    let mut v: Vec<T> = bytemuck::zeroed_vec(n);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let bytes = std::mem::size_of_val(v.as_slice());
        if bytes >= 2 * HUGE {
            let start = (v.as_ptr() as usize).next_multiple_of(HUGE);
            let end = (v.as_ptr() as usize + bytes) / HUGE * HUGE;
            if end > start {
                // SAFETY: advice only, on pages inside the vector's own allocation; failure
                // (e.g. huge pages disabled) changes nothing.
                unsafe { libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE) };
            }
        }
    }
    const PREFAULT_FROM: usize = 4 << 20;
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(v.as_mut_slice());
    if bytes.len() >= PREFAULT_FROM {
        use rayon::prelude::*;
        bytes.par_chunks_mut(2 << 20).for_each(|c| {
            for i in (0..c.len()).step_by(4096) {
                // A volatile write of the zero already there, so the page is really faulted in.
                unsafe { std::ptr::write_volatile(&mut c[i], 0) };
            }
        });
    }
    v
}
