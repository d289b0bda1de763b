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

use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::exec::call::Resident;
use crate::mem::{DeviceBuffer, MappedPtr, Placement};
use ash::vk;
use std::marker::PhantomData;

/// Items a buffer's capacity is padded to (the widest kernel unit).
const PAD_ITEMS: usize = 4;

/// Bytes of device memory a [`GpuBuffer`] of `len` elements of `size` bytes holds: whole
/// groups of [`PAD_ITEMS`] elements, at least 16 bytes; `None` where that overflows.
pub(crate) fn capacity_bytes(len: usize, size: usize) -> Option<usize> {
    len.checked_next_multiple_of(PAD_ITEMS)
        .and_then(|n| n.checked_mul(size))
        .map(|b| b.max(16))
}

/// A typed buffer of `len` elements on the device of a [`Gpu`], which it borrows.
pub struct GpuBuffer<'g, T: bytemuck::Pod> {
    gpu: &'g Gpu,
    /// Always `Some` until `Drop` frees it.
    buffer: Option<DeviceBuffer>,
    len: usize,
    _t: PhantomData<T>,
}

impl<T: bytemuck::Pod> std::fmt::Debug for GpuBuffer<'_, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuBuffer")
            .field("len", &self.len)
            .field("mapped", &self.mapped().is_some())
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
            self.flush(b.raw())?;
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
            self.flush(b.raw())?;
        } else {
            // The staged write also zero-fills the padding.
            b.write(data)?;
        }
        Ok(b)
    }

    /// A buffer for `len` elements whose contents are not initialised yet.
    fn uninit_buffer<T: bytemuck::Pod>(&self, len: usize) -> Result<GpuBuffer<'_, T>> {
        let size = std::mem::size_of::<T>();
        let bytes = capacity_bytes(len, size).ok_or_else(|| {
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
            | vk::BufferUsageFlags::UNIFORM_BUFFER
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::TRANSFER_DST;
        let buffer = self.create_buffer(bytes as u64, usage, self.memory().storage_placement())?;
        Ok(GpuBuffer {
            gpu: self,
            buffer: Some(buffer),
            len,
            _t: PhantomData,
        })
    }
}

/// Records a copy of `bytes` bytes from `src` to `dst` (and a zero fill of the `(offset, size)`
/// range of `dst` in `zero`), ordered after earlier shader and transfer writes and before later
/// host and shader reads.
///
/// # Safety
/// `cmd` must be recording; both buffers must be live and at least that large.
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
    // SAFETY: as the caller vouched.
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

    /// The device buffer.
    pub(crate) fn raw(&self) -> &DeviceBuffer {
        self.buffer
            .as_ref()
            .expect("a GpuBuffer holds its buffer until dropped")
    }

    /// The device buffer, which the caller now frees (with [`Gpu::free_buffer`]).
    pub(crate) fn into_raw(mut self) -> DeviceBuffer {
        self.buffer.take().expect("a live buffer has its memory")
    }

    /// The buffer bound in place from its first element.
    pub(crate) fn resident(&self) -> Resident<'_> {
        Resident::of(self.raw())
    }

    /// The mapping, used only where the memory model maps streaming memory directly (with
    /// `MemoryStrategy::Staging` even host-visible memory is reached through copies).
    fn mapped(&self) -> Option<MappedPtr> {
        self.raw().mapped().filter(|_| self.gpu.memory().direct())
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
        capacity_bytes(self.len, std::mem::size_of::<T>())
            .expect("the capacity was computed when the buffer was made")
    }

    /// The elements in place, where device memory is host-visible (no copy); `None` elsewhere.
    pub fn as_slice(&self) -> Option<&[T]> {
        let p = self.mapped()?;
        // After a timeout the device may still be writing: wait for it first.
        self.gpu.settle_after_timeout();
        // SAFETY: the mapping spans `len` elements; device writes were made visible (and
        // invalidated) when the operation that wrote them finished, and `&self` excludes a
        // concurrent device write through this crate.
        Some(unsafe { std::slice::from_raw_parts(p.as_ptr().cast::<T>(), self.len) })
    }

    /// The elements in place, mutable, where device memory is host-visible; `None` elsewhere.
    /// Writes are flushed to the device before the next operation that reads the buffer.
    pub fn as_mut_slice(&mut self) -> Option<&mut [T]> {
        let p = self.mapped()?;
        self.gpu.settle_after_timeout();
        // SAFETY: as in `as_slice`, with `&mut self` excluding every other access.
        Some(unsafe { std::slice::from_raw_parts_mut(p.as_ptr().cast::<T>(), self.len) })
    }

    /// Copies `data` (same length) into the buffer.
    pub fn write(&mut self, data: &[T]) -> Result<()> {
        self.check_same_len("data", data.len())?;
        if let Some(s) = self.as_mut_slice() {
            s.copy_from_slice(data);
            return self.gpu.flush(self.raw());
        }
        self.staged_write(bytemuck::cast_slice(data))
    }

    /// Copies the buffer into `out` (same length).
    pub fn read_into(&self, out: &mut [T]) -> Result<()> {
        self.check_same_len("out", out.len())?;
        if let Some(s) = self.as_slice() {
            out.copy_from_slice(s);
            return Ok(());
        }
        self.staged_read(bytemuck::cast_slice_mut(out))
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
        let (from, to) = (src.raw().handle(), self.raw().handle());
        let d = self.gpu.device();
        // Host writes through `as_mut_slice` reach the device first; the host sees the copy.
        self.gpu.flush(src.raw())?;
        self.gpu
            .one_off("copying between device buffers", Vec::new(), |cmd| {
                // SAFETY: `cmd` is recording; both buffers hold `bytes` bytes.
                unsafe { record_copy(d, cmd, from, to, bytes as u64, None) };
            })?;
        self.gpu.invalidate(self.raw())
    }

    /// A copy of the elements.
    pub fn read(&self) -> Result<Vec<T>> {
        let mut v = crate::mem::output_vec(self.len)?;
        self.read_into(&mut v)?;
        Ok(v)
    }

    fn fill_zero(&mut self) -> Result<()> {
        let buffer = self.raw().handle();
        let d = self.gpu.device();
        self.gpu
            .one_off("zeroing a device buffer", Vec::new(), |cmd| {
                // SAFETY: `cmd` is recording; the buffer is live.
                unsafe { d.cmd_fill_buffer(cmd, buffer, 0, vk::WHOLE_SIZE, 0) };
            })
            .map(drop)
    }

    /// A staging buffer of the elements' bytes.
    fn staging(&self) -> Result<DeviceBuffer> {
        let usage = vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST;
        let staging = self
            .gpu
            .create_buffer(self.bytes() as u64, usage, Placement::Staging)?;
        if staging.mapped().is_none() {
            self.gpu.free_buffer(staging);
            return Err(Error::Unsupported {
                what: "mapped staging memory".into(),
            });
        }
        Ok(staging)
    }

    /// Copies `host` (the elements' bytes) in through a staging buffer, zero-filling the padding.
    fn staged_write(&mut self, host: &[u8]) -> Result<()> {
        let (bytes, padded) = (self.bytes(), self.padded_bytes());
        if bytes == 0 {
            return Ok(());
        }
        let staging = self.staging()?;
        let p = staging.mapped().expect("checked in staging()");
        // SAFETY: both ranges span `bytes` bytes; the staging buffer is new.
        unsafe { std::ptr::copy_nonoverlapping(host.as_ptr(), p.as_ptr(), bytes) };
        if let Err(e) = self.gpu.flush(&staging) {
            self.gpu.free_buffer(staging);
            return Err(e);
        }
        let (from, to) = (staging.handle(), self.raw().handle());
        let pad = (padded > bytes).then(|| (bytes as u64, (padded - bytes) as u64));
        let d = self.gpu.device();
        let back = self
            .gpu
            .one_off("copying a device buffer", vec![staging], |cmd| {
                // SAFETY: `cmd` is recording; both buffers hold `bytes` bytes, the target `padded`.
                unsafe { record_copy(d, cmd, from, to, bytes as u64, pad) };
            })?;
        back.into_iter().for_each(|b| self.gpu.free_buffer(b));
        Ok(())
    }

    /// Copies the elements out into `host` (their bytes) through a staging buffer.
    fn staged_read(&self, host: &mut [u8]) -> Result<()> {
        let bytes = self.bytes();
        if bytes == 0 {
            return Ok(());
        }
        let staging = self.staging()?;
        let (from, to) = (self.raw().handle(), staging.handle());
        let d = self.gpu.device();
        let back = self
            .gpu
            .one_off("copying a device buffer", vec![staging], |cmd| {
                // SAFETY: `cmd` is recording; both buffers hold `bytes` bytes.
                unsafe { record_copy(d, cmd, from, to, bytes as u64, None) };
            })?;
        let staging = back.into_iter().next().expect("one buffer handed over");
        let result = self.gpu.invalidate(&staging);
        if result.is_ok() {
            let p = staging.mapped().expect("checked in staging()");
            // SAFETY: both ranges span `bytes` bytes; the copy has finished.
            unsafe { std::ptr::copy_nonoverlapping(p.as_ptr(), host.as_mut_ptr(), bytes) };
        }
        self.gpu.free_buffer(staging);
        result
    }
}

impl<T: bytemuck::Pod> Drop for GpuBuffer<'_, T> {
    fn drop(&mut self) {
        // Operations on the buffer finished before they returned, except one that timed out:
        // while timed-out work may still run, wait for the device before freeing.
        if self.gpu.has_retired() {
            self.gpu.wait_queue_idle();
            self.gpu.reclaim();
        }
        if let Some(b) = self.buffer.take() {
            self.gpu.free_buffer(b);
        }
    }
}
