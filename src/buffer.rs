//! Resident device buffers: data that stays on the device across operations.
//!
//! On devices whose memory is host-visible and cached (lavapipe, integrated GPUs) a
//! [`GpuBuffer`] is mapped, and [`GpuBuffer::as_slice`] / [`GpuBuffer::as_mut_slice`] read and
//! write it in place with no copy at all. Elsewhere it lives in device-local memory and
//! [`GpuBuffer::write`] / [`GpuBuffer::read`] copy through a staging buffer.
//!
//! Every operation has a `_buf` form that reads and writes `GpuBuffer`s, e.g.
//! [`Gpu::transform_points_buf`]. Those calls check their input like the slice forms; when an
//! input element is rejected, a destination buffer may have been partly written (the sources
//! are never modified).

use crate::error::{Error, Result, VkContext};
use crate::gpu::Gpu;
use crate::memory::{Allocation, Placement};
use ash::vk;
use std::marker::PhantomData;

/// Items a buffer's capacity is padded to (the widest kernel unit).
const PAD_ITEMS: usize = 4;

/// A typed buffer of `len` elements on the device of a [`Gpu`], which it borrows.
pub struct GpuBuffer<'g, T: bytemuck::Pod> {
    gpu: &'g Gpu,
    pub(crate) alloc: Allocation,
    len: usize,
    _t: PhantomData<T>,
}

impl<T: bytemuck::Pod> std::fmt::Debug for GpuBuffer<'_, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuBuffer")
            .field("len", &self.len)
            .field("mapped", &self.alloc.mapped.is_some())
            .finish()
    }
}

impl Gpu {
    /// A zero-filled device buffer of `len` elements of `T`.
    pub fn buffer<T: bytemuck::Pod>(&self, len: usize) -> Result<GpuBuffer<'_, T>> {
        let mut b = self.uninit_buffer(len)?;
        if let Some(p) = b.mapped() {
            // SAFETY: the mapping spans the whole buffer and nothing else uses it yet.
            unsafe { std::ptr::write_bytes(p.as_ptr(), 0, b.padded_bytes()) };
            b.alloc.flush(&self.device)?;
        } else {
            b.fill_zero()?;
        }
        Ok(b)
    }

    /// A device buffer holding a copy of `data` (its padding zero-filled).
    pub fn buffer_from<T: bytemuck::Pod>(&self, data: &[T]) -> Result<GpuBuffer<'_, T>> {
        if data.is_empty() {
            return self.buffer(0);
        }
        let mut b = self.uninit_buffer(data.len())?;
        if let Some(p) = b.mapped() {
            let (bytes, padded) = (b.bytes(), b.padded_bytes());
            // SAFETY: the mapping spans `padded` bytes and nothing else uses it yet.
            unsafe {
                std::ptr::copy_nonoverlapping(data.as_ptr().cast::<u8>(), p.as_ptr(), bytes);
                std::ptr::write_bytes(p.as_ptr().add(bytes), 0, padded - bytes);
            }
            b.alloc.flush(&self.device)?;
        } else {
            // The staged write also zero-fills the padding.
            b.write(data)?;
        }
        Ok(b)
    }

    /// A buffer for `len` elements whose contents are not initialised yet.
    fn uninit_buffer<T: bytemuck::Pod>(&self, len: usize) -> Result<GpuBuffer<'_, T>> {
        let size = std::mem::size_of::<T>();
        let bytes = len
            .checked_next_multiple_of(PAD_ITEMS)
            .and_then(|n| n.checked_mul(size))
            .ok_or_else(|| {
                Error::invalid("len", None, format!("{len} elements overflow the address space"))
            })?;
        if size == 0 || size % 4 != 0 {
            return Err(Error::invalid(
                "T",
                None,
                "element size must be a non-zero multiple of 4 bytes",
            ));
        }
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::TRANSFER_DST;
        let place = if self.memory.direct {
            Placement::Direct
        } else {
            Placement::DeviceLocal
        };
        let alloc = Allocation::new(
            &self.device,
            &self.memory,
            &self.counters,
            bytes.max(16) as u64,
            usage,
            place,
        )?;
        Ok(GpuBuffer {
            gpu: self,
            alloc,
            len,
            _t: PhantomData,
        })
    }

    /// Runs `record` in a one-off command buffer and waits for it (with the timeout).
    pub(crate) fn one_off(&self, during: &str, record: impl FnOnce(vk::CommandBuffer)) -> Result<()> {
        self.reclaim_stuck_constants();
        let d = &self.device;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(self.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        let pool = unsafe { d.create_command_pool(&pool_info, None) }.ctx("vkCreateCommandPool", during)?;
        let mut stuck_fence = None;
        let result = (|| -> Result<()> {
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            let cmd =
                unsafe { d.allocate_command_buffers(&alloc) }.ctx("vkAllocateCommandBuffers", during)?[0];
            unsafe {
                d.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .ctx("vkBeginCommandBuffer", during)?;
            }
            record(cmd);
            unsafe { d.end_command_buffer(cmd) }.ctx("vkEndCommandBuffer", during)?;
            let fence = unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }
                .ctx("vkCreateFence", during)?;
            let cmds = [cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&cmds);
            let submitted = match self.queue.lock() {
                Ok(q) => unsafe { d.queue_submit(*q, &[submit], fence) }.ctx("vkQueueSubmit", during),
                Err(_) => Err(Error::Unsupported {
                    what: "queue lock poisoned".into(),
                }),
            };
            if let Err(e) = submitted {
                unsafe { d.destroy_fence(fence, None) };
                return Err(e);
            }
            let waited = self.wait_fence(fence, during);
            if let Err(Error::Timeout { .. }) = waited {
                stuck_fence = Some(fence);
            } else {
                unsafe { d.destroy_fence(fence, None) };
            }
            waited
        })();
        match result {
            Ok(_) => {
                unsafe { d.destroy_command_pool(pool, None) };
                Ok(())
            }
            // After a timeout the command buffer may still run: the pool and fence are freed
            // once the fence has signalled.
            Err(e @ Error::Timeout { .. }) => {
                if let (Some(fence), Ok(mut v)) = (stuck_fence, self.stuck_one_offs.lock()) {
                    v.push((pool, fence));
                }
                Err(e)
            }
            Err(e) => {
                self.wait_queue_idle();
                unsafe { d.destroy_command_pool(pool, None) };
                Err(e)
            }
        }
    }
}

/// Records a copy of `bytes` bytes from `src` to `dst` (and a zero fill of the `(offset, size)`
/// range of `dst` in `zero`), ordered after earlier shader and transfer writes and before later
/// host and shader reads.
unsafe fn record_copy(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    src: vk::Buffer,
    dst: vk::Buffer,
    bytes: u64,
    zero: Option<(u64, u64)>,
) {
    let before = vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::TRANSFER_READ | vk::AccessFlags::TRANSFER_WRITE);
    let after = vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::HOST_READ | vk::AccessFlags::SHADER_READ);
    unsafe {
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &[before],
            &[],
            &[],
        );
        d.cmd_copy_buffer(cmd, src, dst, &[vk::BufferCopy::default().size(bytes)]);
        if let Some((offset, size)) = zero {
            d.cmd_fill_buffer(cmd, dst, offset, size, 0);
        }
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::HOST | vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::DependencyFlags::empty(),
            &[after],
            &[],
            &[],
        );
    }
}

/// Staging copy direction.
enum Copy {
    ToDevice,
    ToHost,
}

impl<'g, T: bytemuck::Pod> GpuBuffer<'g, T> {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the buffer has no elements.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The `Gpu` the buffer belongs to.
    pub fn gpu(&self) -> &'g Gpu {
        self.gpu
    }

    /// The mapping, used only where the memory model maps streaming memory directly (with
    /// `MemoryStrategy::Staging` even host-visible memory is reached through copies).
    fn mapped(&self) -> Option<crate::memory::MappedPtr> {
        self.alloc.mapped.filter(|_| self.gpu.memory.direct)
    }

    /// Bytes the elements take.
    fn bytes(&self) -> usize {
        self.len * std::mem::size_of::<T>()
    }

    /// Fails on `argument` unless it has as many elements as the buffer.
    fn check_same_len(&self, argument: &str, len: usize) -> Result<()> {
        if len != self.len {
            return Err(Error::invalid(
                argument,
                None,
                format!("has {len} elements but the buffer has {}", self.len),
            ));
        }
        Ok(())
    }

    /// Bytes of the Vulkan buffer: the elements, then zeroed padding up to whole units.
    fn padded_bytes(&self) -> usize {
        (self.len.next_multiple_of(PAD_ITEMS) * std::mem::size_of::<T>()).max(16)
    }

    /// The elements in place, where device memory is host-visible (no copy); `None` elsewhere.
    pub fn as_slice(&self) -> Option<&[T]> {
        let p = self.mapped()?;
        // After a timeout the device may still be writing: wait for it first.
        self.gpu.settle_after_timeout();
        // Device writes were made visible (and invalidated) when the operation that wrote them
        // finished; `&self` excludes a concurrent device write through this crate.
        Some(unsafe { std::slice::from_raw_parts(p.as_ptr().cast::<T>(), self.len) })
    }

    /// The elements in place, mutable, where device memory is host-visible; `None` elsewhere.
    /// Writes are flushed to the device before the next operation that reads the buffer.
    pub fn as_mut_slice(&mut self) -> Option<&mut [T]> {
        let p = self.mapped()?;
        self.gpu.settle_after_timeout();
        Some(unsafe { std::slice::from_raw_parts_mut(p.as_ptr().cast::<T>(), self.len) })
    }

    /// Copies `data` (same length) into the buffer.
    pub fn write(&mut self, data: &[T]) -> Result<()> {
        self.check_same_len("data", data.len())?;
        if let Some(s) = self.as_mut_slice() {
            s.copy_from_slice(data);
            return self.alloc.flush(&self.gpu.device);
        }
        self.staged(
            Copy::ToDevice,
            bytemuck::cast_slice::<T, u8>(data).as_ptr() as *mut u8,
        )
    }

    /// Copies the buffer into `out` (same length).
    pub fn read_into(&self, out: &mut [T]) -> Result<()> {
        self.check_same_len("out", out.len())?;
        if let Some(s) = self.as_slice() {
            out.copy_from_slice(s);
            return Ok(());
        }
        self.staged(Copy::ToHost, bytemuck::cast_slice_mut(out).as_mut_ptr())
    }

    /// Copies `src` (same length, same `Gpu`) into this buffer on the device, without passing
    /// through host memory: the device's own copy bandwidth.
    pub fn copy_from(&mut self, src: &GpuBuffer<'_, T>) -> Result<()> {
        if !std::ptr::eq(self.gpu, src.gpu) {
            return Err(Error::invalid("src", None, "buffer belongs to another Gpu"));
        }
        self.check_same_len("src", src.len)?;
        let bytes = self.bytes();
        if bytes == 0 {
            return Ok(());
        }
        self.gpu.settle_after_timeout();
        let (from, to) = (src.alloc.buffer, self.alloc.buffer);
        let d = &self.gpu.device;
        // Host writes through `as_mut_slice` reach the device first; the host sees the copy.
        src.alloc.flush(d)?;
        self.gpu.one_off("copying between device buffers", |cmd| unsafe {
            record_copy(d, cmd, from, to, bytes as u64, None);
        })?;
        self.alloc.invalidate(d)
    }

    /// A copy of the elements.
    pub fn read(&self) -> Result<Vec<T>> {
        let mut v = bytemuck::zeroed_vec(self.len);
        self.read_into(&mut v)?;
        Ok(v)
    }

    fn fill_zero(&mut self) -> Result<()> {
        let buffer = self.alloc.buffer;
        let d = &self.gpu.device;
        self.gpu.one_off("zeroing a device buffer", |cmd| unsafe {
            d.cmd_fill_buffer(cmd, buffer, 0, vk::WHOLE_SIZE, 0);
        })
    }

    /// Copies through a temporary staging buffer; `host` points at `self.bytes()` bytes.
    fn staged(&self, dir: Copy, host: *mut u8) -> Result<()> {
        let gpu = self.gpu;
        let d = &gpu.device;
        let (bytes, padded) = (self.bytes(), self.padded_bytes());
        if bytes == 0 {
            return Ok(());
        }
        let usage = vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST;
        let staging = Allocation::new(
            d,
            &gpu.memory,
            &gpu.counters,
            bytes as u64,
            usage,
            Placement::Staging,
        )?;
        let result = (|| {
            let p = staging.mapped.ok_or_else(|| Error::Unsupported {
                what: "mapped staging memory".into(),
            })?;
            if let Copy::ToDevice = dir {
                // SAFETY: both ranges span `bytes` bytes.
                unsafe { std::ptr::copy_nonoverlapping(host, p.as_ptr(), bytes) };
                staging.flush(d)?;
            }
            let (src, dst) = match dir {
                Copy::ToDevice => (staging.buffer, self.alloc.buffer),
                Copy::ToHost => (self.alloc.buffer, staging.buffer),
            };
            let pad = match dir {
                Copy::ToDevice if padded > bytes => Some((bytes as u64, (padded - bytes) as u64)),
                _ => None,
            };
            gpu.one_off("copying a device buffer", |cmd| unsafe {
                record_copy(d, cmd, src, dst, bytes as u64, pad);
            })?;
            if let Copy::ToHost = dir {
                staging.invalidate(d)?;
                unsafe { std::ptr::copy_nonoverlapping(p.as_ptr(), host, bytes) };
            }
            Ok(())
        })();
        match &result {
            // The copy may still run after a timeout: the staging memory is freed with the
            // timed-out work's other leftovers, once that work is done.
            // (A poisoned lock leaves it allocated instead.)
            Err(Error::Timeout { .. }) => {
                if let Ok(mut v) = gpu.stuck_constants.lock() {
                    v.push((vec![staging], 0));
                }
            }
            _ => unsafe { staging.destroy(d, &gpu.counters) },
        }
        result
    }
}

impl<T: bytemuck::Pod> Drop for GpuBuffer<'_, T> {
    fn drop(&mut self) {
        // Operations on the buffer finished before they returned, except one that timed out:
        // after any timeout, wait for the device before freeing.
        unsafe {
            if self.gpu.timed_out.load(std::sync::atomic::Ordering::SeqCst) != 0 {
                self.gpu.wait_queue_idle();
            }
            self.alloc.destroy(&self.gpu.device, &self.gpu.counters);
        }
    }
}
