//! Caller memory imported as device memory (`VK_EXT_external_memory_host`), so that large host
//! slices are read and written in place instead of being copied.
//!
//! An import covers whole pages (`minImportedHostPointerAlignment`) around the slice; the kernels
//! are told the slice's offset inside it and touch only the slice's own items. Imports are
//! owned by the executor's guard (`exec::zero_copy::Imports`), which waits for the device
//! before it frees them.

use crate::error::{Error, Result};
use crate::mem::align_up;
use ash::vk;

/// `VK_EXT_external_memory_host` on one device.
pub(crate) struct HostImport {
    fp: ash::ext::external_memory_host::Device,
    /// `minImportedHostPointerAlignment`.
    align: u64,
    /// Whether imports get a device address.
    device_address: bool,
}

/// Host pages imported as a storage buffer. Freed by value with [`ImportedBuffer::free`].
#[derive(Debug)]
pub(crate) struct ImportedBuffer {
    buffer: vk::Buffer,
    memory: vk::DeviceMemory,
    size: u64,
    /// Device address of the buffer (0 without device addresses).
    address: u64,
}

impl HostImport {
    /// The extension's functions and alignment on `device`.
    pub(crate) fn new(
        instance: &ash::Instance,
        physical: vk::PhysicalDevice,
        device: &ash::Device,
        device_address: bool,
    ) -> Self {
        let mut ext_props = vk::PhysicalDeviceExternalMemoryHostPropertiesEXT::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut ext_props);
        // SAFETY: `physical` belongs to `instance`; the chain is well formed.
        unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
        HostImport {
            fp: ash::ext::external_memory_host::Device::new(instance, device),
            align: ext_props.min_imported_host_pointer_alignment.max(1),
            device_address,
        }
    }

    /// Imports the host pages that hold `len` bytes at `ptr` as a storage buffer. Returns the
    /// buffer and the offset of `ptr` inside it, or `None` where the driver offers no
    /// host-coherent memory type for the pointer (the caller then copies instead).
    ///
    /// # Safety
    /// The pages must stay valid (and, for device writes, exclusively borrowed) until the device
    /// no longer uses the buffer.
    pub(crate) unsafe fn import(
        &self,
        device: &ash::Device,
        props: &vk::PhysicalDeviceMemoryProperties,
        ptr: *const u8,
        len: usize,
    ) -> Result<Option<(ImportedBuffer, u64)>> {
        let during = "importing host memory";
        let addr = ptr as u64;
        let base = addr / self.align * self.align;
        let size = align_up(addr + len as u64, self.align) - base;
        let handle = vk::ExternalMemoryHandleTypeFlags::HOST_ALLOCATION_EXT;
        let mut external = vk::ExternalMemoryBufferCreateInfo::default().handle_types(handle);
        let mut usage = vk::BufferUsageFlags::STORAGE_BUFFER;
        if self.device_address {
            usage |= vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        }
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .push_next(&mut external);
        // SAFETY: a valid create info; destroyed on every path that does not return it.
        let buffer = unsafe { device.create_buffer(&info, None) }
            .map_err(|r| Error::vk("vkCreateBuffer", during, r))?;
        // SAFETY: `buffer` was just created on `device`.
        let req = unsafe { device.get_buffer_memory_requirements(buffer) };
        let mut host_props = vk::MemoryHostPointerPropertiesEXT::default();
        // SAFETY: `base` is the page-aligned start of memory the caller keeps valid.
        let r = unsafe {
            (self.fp.fp().get_memory_host_pointer_properties_ext)(
                device.handle(),
                handle,
                base as *const std::ffi::c_void,
                &mut host_props,
            )
        };
        let types = props.memory_types_as_slice();
        let bits = req.memory_type_bits & host_props.memory_type_bits;
        let pick = (0..types.len()).find(|&i| {
            bits & (1 << i) != 0
                && types[i]
                    .property_flags
                    .contains(vk::MemoryPropertyFlags::HOST_COHERENT)
        });
        let (Some(type_index), vk::Result::SUCCESS, true) = (pick, r, req.size <= size) else {
            // SAFETY: unused and never handed out.
            unsafe { device.destroy_buffer(buffer, None) };
            return Ok(None);
        };
        let mut import_info = vk::ImportMemoryHostPointerInfoEXT::default()
            .handle_type(handle)
            .host_pointer(base as *mut std::ffi::c_void);
        let mut flags = vk::MemoryAllocateFlagsInfo::default().flags(vk::MemoryAllocateFlags::DEVICE_ADDRESS);
        let mut alloc = vk::MemoryAllocateInfo::default()
            .allocation_size(size)
            .memory_type_index(type_index as u32)
            .push_next(&mut import_info);
        if self.device_address {
            alloc = alloc.push_next(&mut flags);
        }
        // SAFETY: the pointer and size satisfy the import alignment; the caller keeps the pages.
        let memory = match unsafe { device.allocate_memory(&alloc, None) } {
            Ok(m) => m,
            Err(_) => {
                // SAFETY: unused and never handed out.
                unsafe { device.destroy_buffer(buffer, None) };
                return Ok(None);
            }
        };
        // SAFETY: the memory is of a type the buffer allows and spans it.
        if let Err(r) = unsafe { device.bind_buffer_memory(buffer, memory, 0) } {
            // SAFETY: neither was handed out.
            unsafe {
                device.destroy_buffer(buffer, None);
                device.free_memory(memory, None);
            }
            return Err(Error::vk("vkBindBufferMemory", during, r));
        }
        let address = if self.device_address {
            // SAFETY: the buffer has SHADER_DEVICE_ADDRESS and memory with the address flag.
            unsafe {
                device.get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(buffer))
            }
        } else {
            0
        };
        Ok(Some((
            ImportedBuffer {
                buffer,
                memory,
                size,
                address,
            },
            addr - base,
        )))
    }
}

impl ImportedBuffer {
    /// The Vulkan buffer.
    pub(crate) fn handle(&self) -> vk::Buffer {
        self.buffer
    }

    /// Device address of the buffer (0 without device addresses).
    pub(crate) fn address(&self) -> u64 {
        self.address
    }

    /// Bytes imported (whole pages).
    pub(crate) fn size(&self) -> u64 {
        self.size
    }

    /// Frees the buffer and the import. The device must no longer use it.
    pub(crate) fn free(self, device: &ash::Device) {
        // SAFETY: the caller guarantees the device is done with it; it is consumed here.
        unsafe {
            device.destroy_buffer(self.buffer, None);
            device.free_memory(self.memory, None);
        }
    }
}
