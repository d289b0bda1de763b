//! The constant data of one call (keyframe tracks, sample times): uploaded once into one
//! buffer, bound whole for every chunk. Constants streamed with the chunks
//! ([`crate::exec::call::Repeat`]) are not uploaded here: [`copy_repeating`] copies the
//! elements of a chunk into its slot.

use crate::context::Gpu;
use crate::error::{Error, Result};
use crate::exec::call::{Constant, ConstantData, Repeat, Resident};
use crate::mem::{align_up, copy_bytes, DeviceBuffer, Placement};
use ash::vk;

/// Uploaded constants of one call.
pub(crate) struct Uploaded {
    device: DeviceBuffer,
    staging: Option<DeviceBuffer>,
    /// `(binding, offset, bytes)` of each constant.
    ranges: Vec<(u32, u64, u64)>,
    /// Whether the staging copy still has to be recorded (into the first chunk).
    copy_pending: bool,
}

impl Uploaded {
    /// Uploads the host constants of a call; `None` when it has none.
    pub(crate) fn new(gpu: &Gpu, constants: &[Constant<'_>]) -> Result<Option<Self>> {
        let host: Vec<(u32, &[u8])> = constants
            .iter()
            .filter(|c| c.is_whole())
            .filter_map(|c| match c.data {
                ConstantData::Host(b) => Some((c.binding, b)),
                ConstantData::Resident(..) => None,
            })
            .collect();
        if host.is_empty() {
            return Ok(None);
        }
        let align = gpu.limits().offset_align;
        let mut ranges = Vec::with_capacity(host.len());
        let mut end = 0;
        for (binding, bytes) in &host {
            let off = align_up(end, align);
            let len = bytes.len().max(4) as u64;
            ranges.push((*binding, off, len));
            end = off + len;
        }
        // Constants may be bound as storage or as uniform buffers.
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::UNIFORM_BUFFER
            | vk::BufferUsageFlags::TRANSFER_DST;
        let direct = gpu.memory().direct();
        let device = gpu.create_buffer(end, usage, gpu.memory().storage_placement())?;
        let staging = if direct {
            None
        } else {
            match gpu.create_buffer(end, vk::BufferUsageFlags::TRANSFER_SRC, Placement::Staging) {
                Ok(s) => Some(s),
                Err(e) => {
                    gpu.free_buffer(device);
                    return Err(e);
                }
            }
        };
        let up = Uploaded {
            device,
            copy_pending: staging.is_some(),
            staging,
            ranges,
        };
        let host_side = up.staging.as_ref().unwrap_or(&up.device);
        let Some(p) = host_side.mapped() else {
            up.free(gpu);
            return Err(Error::Unsupported {
                what: "mapped memory for constant data".into(),
            });
        };
        for ((_, bytes), (_, off, _)) in host.iter().zip(&up.ranges) {
            // SAFETY: the buffer spans `end` bytes, each range lies inside it, and nothing else
            // uses the new buffer yet.
            unsafe { copy_bytes(bytes.as_ptr(), p.as_ptr().add(*off as usize), bytes.len()) };
        }
        if let Err(e) = gpu.flush(host_side) {
            up.free(gpu);
            return Err(e);
        }
        Ok(Some(up))
    }

    /// The constant at `binding`, and its bytes.
    pub(crate) fn range(&self, binding: u32) -> Option<(Resident<'_>, u64)> {
        self.ranges
            .iter()
            .find(|r| r.0 == binding)
            .map(|r| (Resident::of(&self.device).advanced(r.1), r.2))
    }

    /// The staging copy to record before the first dispatch, once: `(from, to, regions)`.
    pub(crate) fn take_pending_copy(&mut self) -> Option<(vk::Buffer, vk::Buffer, Vec<vk::BufferCopy>)> {
        let staging = self.staging.as_ref().filter(|_| self.copy_pending)?;
        self.copy_pending = false;
        let regions = self
            .ranges
            .iter()
            .map(|r| {
                vk::BufferCopy::default()
                    .src_offset(r.1)
                    .dst_offset(r.1)
                    .size(r.2)
            })
            .collect();
        Some((staging.handle(), self.device.handle(), regions))
    }

    /// The buffers, for freeing or retiring.
    pub(crate) fn into_buffers(self) -> Vec<DeviceBuffer> {
        let mut v = vec![self.device];
        v.extend(self.staging);
        v
    }

    /// Frees the buffers. The device must no longer use them.
    pub(crate) fn free(self, gpu: &Gpu) {
        for b in self.into_buffers() {
            gpu.free_buffer(b);
        }
    }
}

/// Copies the elements of host constant `bytes` (streamed as `rep`) that items
/// `start..start + len` read into `dst`, one after another, wrapping round the period.
///
/// # Safety
/// `dst` must be valid for writes of `len * rep.stride` bytes that nothing else accesses.
pub(crate) unsafe fn copy_repeating(bytes: &[u8], rep: &Repeat, start: usize, len: usize, dst: *mut u8) {
    let mut at = 0;
    for (element, count) in rep.runs(start, len) {
        let src = &bytes[element * rep.stride..(element + count) * rep.stride];
        // SAFETY: the caller vouches for `len * stride` bytes at `dst`; the runs add up to
        // `len` elements.
        unsafe { copy_bytes(src.as_ptr(), dst.add(at), src.len()) };
        at += src.len();
    }
}

/// The device copies that bring the elements of a resident constant `r` (streamed as `rep`)
/// that items `start..start + len` read to `to` bytes into the slot's device buffer.
pub(crate) fn repeating_regions(
    r: Resident<'_>,
    rep: &Repeat,
    start: usize,
    len: usize,
    to: u64,
) -> Vec<vk::BufferCopy> {
    let mut at = to;
    rep.runs(start, len)
        .map(|(element, count)| {
            let size = (count * rep.stride) as u64;
            let region = vk::BufferCopy::default()
                .src_offset(r.offset + (element * rep.stride) as u64)
                .dst_offset(at)
                .size(size);
            at += size;
            region
        })
        .collect()
}
