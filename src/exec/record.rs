//! Descriptor writing and command recording for one chunk of a call: staging copies in
//! (and device copies of the chunk's elements of resident constants streamed with it),
//! dispatches (split where a chunk needs more workgroups than one dispatch allows), barriers,
//! staging copies out.

use crate::context::Gpu;
use crate::error::{Result, VkContext};
use crate::exec::call::{Call, ConstantData, Dst, Resident, Src};
use crate::exec::constants::{repeating_regions, Uploaded};
use crate::exec::pipelines::{PUSH_BYTES, PUSH_HEADER_BYTES};
use crate::exec::plan::ChunkLayout;
use crate::exec::slots::Slot;
use crate::exec::spec::{MAX_UNIFORMS, UNIFORM_BASE};
use ash::vk;

/// A global memory barrier between two (stage, access) scopes.
///
/// # Safety
/// `cmd` must be in the recording state.
pub(crate) unsafe fn barrier(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags, vk::AccessFlags),
    dst: (vk::PipelineStageFlags, vk::AccessFlags),
) {
    let mb = [vk::MemoryBarrier::default()
        .src_access_mask(src.1)
        .dst_access_mask(dst.1)];
    // SAFETY: as the caller vouched.
    unsafe { d.cmd_pipeline_barrier(cmd, src.0, dst.0, vk::DependencyFlags::empty(), &mb, &[], &[]) };
}

/// Records dispatches of the bound pipeline for `units` invocations, split where they need more
/// workgroups than one dispatch allows: each part gets its first invocation as `base` in the
/// push constants (`push` holds the rest), with a barrier between parts, since a kernel may
/// read what an earlier item of the same call wrote.
///
/// # Safety
/// `cmd` must be recording with a compute pipeline and its descriptor set bound.
pub(crate) unsafe fn dispatch_units(
    gpu: &Gpu,
    cmd: vk::CommandBuffer,
    push: &mut [u8; PUSH_BYTES],
    units: usize,
) {
    use vk::AccessFlags as A;
    use vk::PipelineStageFlags as S;
    let d = gpu.device();
    let local = gpu.pipelines().local_size() as usize;
    let per_dispatch = gpu.limits().max_groups as usize * local;
    let mut base = 0;
    while base < units {
        // SAFETY: as the caller vouched.
        unsafe {
            if base > 0 {
                barrier(
                    d,
                    cmd,
                    (S::COMPUTE_SHADER, A::SHADER_WRITE),
                    (S::COMPUTE_SHADER, A::SHADER_READ | A::SHADER_WRITE),
                );
            }
            let this = (units - base).min(per_dispatch);
            push[0..4].copy_from_slice(&(base as u32).to_ne_bytes());
            d.cmd_push_constants(
                cmd,
                gpu.pipelines().layout(),
                vk::ShaderStageFlags::COMPUTE,
                0,
                push,
            );
            d.cmd_dispatch(cmd, this.div_ceil(local) as u32, 1, 1);
            base += this;
        }
    }
}

/// Where one binding of a chunk lives: a buffer (with its device address, 0 without), the byte
/// offset of the chunk's first item in it, and the bytes to bind.
#[derive(Clone, Copy)]
struct Bound {
    buffer: vk::Buffer,
    address: u64,
    offset: u64,
    range: u64,
}

/// Every binding of this chunk, status buffer first: streams in the slot or in place,
/// constants, and the status buffer for bindings the call leaves out (the kernel does not
/// read them in this mode).
fn locate(
    gpu: &Gpu,
    call: &Call<'_>,
    layout: &ChunkLayout,
    slot: &Slot,
    start: usize,
    padded: usize,
    constants: Option<&Uploaded>,
) -> Vec<Bound> {
    let status = Bound {
        buffer: slot.status.handle(),
        address: slot.status.address(),
        offset: 0,
        range: vk::WHOLE_SIZE,
    };
    let in_place = |r: Resident<'_>, offset: u64, range: u64| Bound {
        buffer: r.buffer,
        address: r.address,
        offset: r.offset + offset,
        range,
    };
    let total = gpu.pipelines().bindings();
    let mut bound = vec![status];
    for b in 1..total {
        let k = b as usize - 1;
        let resident = call.streams().find(|s| s.0 == b).and_then(|(_, stride, r)| {
            r.map(|r| in_place(r, (start * stride) as u64, (padded * stride) as u64))
        });
        let constant =
            constant_at(call, constants, b).or_else(|| repeating_in_place(gpu, call, b, start, padded));
        bound.push(match resident.or(constant) {
            Some(place) => place,
            None if k >= layout.offsets.len() || layout.strides[k] == 0 => status,
            None => Bound {
                buffer: slot.device.handle(),
                address: slot.device.address(),
                offset: layout.offsets[k],
                range: layout.strides[k] * padded as u64,
            },
        });
    }
    bound
}

/// Where the call binds its streamed constant at `b` in place for the chunk at `start`, if it
/// has one there (elements past the constant's bytes are not bound).
fn repeating_in_place(gpu: &Gpu, call: &Call<'_>, b: u32, start: usize, padded: usize) -> Option<Bound> {
    let c = call.constants.iter().find(|c| c.binding == b)?;
    let (r, rep) = c.in_place(call.items, gpu.repeat_align())?;
    let offset = ((rep.first + start) * rep.stride) as u64;
    let range = ((padded * rep.stride) as u64).min(c.len().saturating_sub(offset));
    Some(Bound {
        buffer: r.buffer,
        address: r.address,
        offset: r.offset + offset,
        range: range.max(4),
    })
}

/// The device copies of this chunk's elements of the resident constants streamed with the
/// chunks that are not bound in place, into their places in the slot.
fn repeating_copies(
    gpu: &Gpu,
    call: &Call<'_>,
    layout: &ChunkLayout,
    start: usize,
    len: usize,
) -> Vec<(vk::Buffer, Vec<vk::BufferCopy>)> {
    call.constants
        .iter()
        .filter(|c| c.in_place(call.items, gpu.repeat_align()).is_none())
        .filter_map(|c| match (c.data, c.repeat) {
            (ConstantData::Resident(r, _), Some(rep)) => Some((
                r.buffer,
                repeating_regions(r, &rep, start, len, layout.offset(c.binding) as u64),
            )),
            _ => None,
        })
        .collect()
}

/// Where the call's constant at binding `b` lives, if it binds one there whole.
fn constant_at(call: &Call<'_>, constants: Option<&Uploaded>, b: u32) -> Option<Bound> {
    let c = call.constants.iter().find(|c| c.binding == b && c.is_whole())?;
    let (buffer, address, offset, range) = match c.data {
        ConstantData::Resident(r, len) => (r.buffer, r.address, r.offset, len.max(4)),
        ConstantData::Host(_) => {
            let (r, len) = constants?.range(b)?;
            (r.buffer, r.address, r.offset, len)
        }
    };
    Some(Bound {
        buffer,
        address,
        offset,
        range,
    })
}

/// Points the slot's descriptor set at `bound` (one per storage binding of the layout) and its
/// uniform bindings at the call's uniform constants; uniform bindings the call leaves out at
/// the status buffer.
fn write_descriptors(gpu: &Gpu, call: &Call<'_>, constants: Option<&Uploaded>, slot: &Slot, bound: &[Bound]) {
    let info = |b: &Bound| {
        vk::DescriptorBufferInfo::default()
            .buffer(b.buffer)
            .offset(b.offset)
            .range(b.range)
    };
    let infos: Vec<_> = bound.iter().map(info).collect();
    let uniforms: Vec<_> = (UNIFORM_BASE..UNIFORM_BASE + MAX_UNIFORMS)
        .map(|b| info(&constant_at(call, constants, b).unwrap_or(bound[0])))
        .collect();
    let mut writes: Vec<_> = infos
        .iter()
        .enumerate()
        .map(|(b, info)| {
            vk::WriteDescriptorSet::default()
                .dst_set(slot.set)
                .dst_binding(b as u32)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .buffer_info(std::slice::from_ref(info))
        })
        .collect();
    writes.extend(uniforms.iter().enumerate().map(|(u, info)| {
        vk::WriteDescriptorSet::default()
            .dst_set(slot.set)
            .dst_binding(UNIFORM_BASE + u as u32)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .buffer_info(std::slice::from_ref(info))
    }));
    // SAFETY: the set belongs to the slot this call holds, and its last use has finished.
    unsafe { gpu.device().update_descriptor_sets(&writes, &[]) };
}

/// Records items `start..start + len` of `call` into the slot's command buffer.
pub(crate) fn record_chunk(
    gpu: &Gpu,
    call: &Call<'_>,
    layout: &ChunkLayout,
    slot: &Slot,
    start: usize,
    len: usize,
    constants: Option<&mut Uploaded>,
) -> Result<()> {
    let during = "recording a chunk";
    let d = gpu.device();
    let unit = call.unit(gpu) as usize;
    let padded = len.div_ceil(unit) * unit;
    let bound = locate(gpu, call, layout, slot, start, padded, constants.as_deref());
    let device_address = gpu.pipelines().uses_device_address(call.kernel);
    if !device_address {
        write_descriptors(gpu, call, constants.as_deref(), slot, &bound);
    }
    let pipeline = gpu.pipelines().get(d, call.kernel, call.modes)?;
    let cmd = slot.cmd;
    use vk::AccessFlags as A;
    use vk::PipelineStageFlags as S;
    // SAFETY: the command buffer belongs to the slot this call holds and is not pending (its
    // fence was waited for); everything recorded refers to live objects the call keeps alive
    // until the chunk has finished.
    unsafe {
        d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
            .ctx("vkResetCommandBuffer", during)?;
        d.begin_command_buffer(
            cmd,
            &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
        )
        .ctx("vkBeginCommandBuffer", during)?;
        if let Some(c) = constants {
            if let Some((staging, device, regions)) = c.take_pending_copy() {
                d.cmd_copy_buffer(cmd, staging, device, &regions);
                // Later submissions on this queue are ordered after this barrier too.
                barrier(
                    d,
                    cmd,
                    (S::TRANSFER, A::TRANSFER_WRITE),
                    (S::COMPUTE_SHADER, A::SHADER_READ),
                );
            }
        }
        if call.has_resident() {
            // Earlier calls may have written these buffers (or read them, for outputs).
            barrier(
                d,
                cmd,
                (
                    S::COMPUTE_SHADER | S::TRANSFER,
                    A::SHADER_WRITE | A::TRANSFER_WRITE,
                ),
                (S::COMPUTE_SHADER, A::SHADER_READ | A::SHADER_WRITE),
            );
        }
        let host_inputs: Vec<u32> = call
            .inputs
            .iter()
            .filter(|i| matches!(i.data, Src::Host(_)))
            .map(|i| i.binding)
            .chain(
                call.constants
                    .iter()
                    .filter(|c| !c.is_whole() && matches!(c.data, ConstantData::Host(_)))
                    .map(|c| c.binding),
            )
            .collect();
        if let (Some(staging), false) = (&slot.staging, host_inputs.is_empty()) {
            let regions = layout.copy_regions(host_inputs.into_iter(), len);
            d.cmd_copy_buffer(cmd, staging.handle(), slot.device.handle(), &regions);
            barrier(
                d,
                cmd,
                (S::TRANSFER, A::TRANSFER_WRITE),
                (S::COMPUTE_SHADER, A::SHADER_READ),
            );
        }
        let copies = repeating_copies(gpu, call, layout, start, len);
        if !copies.is_empty() {
            // Earlier work may have written the sources; the slot's region was last read by a
            // chunk whose fence has signalled.
            barrier(
                d,
                cmd,
                (
                    S::COMPUTE_SHADER | S::TRANSFER,
                    A::SHADER_WRITE | A::TRANSFER_WRITE,
                ),
                (S::TRANSFER, A::TRANSFER_READ | A::TRANSFER_WRITE),
            );
            for (src, regions) in &copies {
                d.cmd_copy_buffer(cmd, *src, slot.device.handle(), regions);
            }
            barrier(
                d,
                cmd,
                (S::TRANSFER, A::TRANSFER_WRITE),
                (S::COMPUTE_SHADER, A::SHADER_READ),
            );
        }
        d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
        if !device_address {
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                gpu.pipelines().layout(),
                0,
                &[slot.set],
                &[],
            );
        }
        let units = padded / unit;
        let mut push = [0u8; PUSH_BYTES];
        push[4..8].copy_from_slice(&(len as u32).to_ne_bytes());
        if device_address {
            // Every address slot the shader declares gets one; slots past the table point at
            // the status buffer, as unused descriptor bindings do.
            for slot_index in 0..call.kernel.address_slots() {
                let b = bound.get(slot_index).unwrap_or(&bound[0]);
                let at = PUSH_HEADER_BYTES + 8 * slot_index;
                push[at..at + 8].copy_from_slice(&(b.address + b.offset).to_ne_bytes());
            }
        }
        let params_at = call.kernel.params_offset(device_address);
        let params = call.params.bytes();
        push[params_at..params_at + params.len()].copy_from_slice(params);
        if let Some(hook) = call.per_chunk {
            hook(start, &mut push[params_at..]);
        }
        dispatch_units(gpu, cmd, &mut push, units);
        let host_outputs: Vec<u32> = call
            .outputs
            .iter()
            .filter(|o| matches!(o.data, Dst::Host(_)))
            .map(|o| o.binding)
            .collect();
        if let (Some(staging), false) = (&slot.staging, host_outputs.is_empty()) {
            barrier(
                d,
                cmd,
                (S::COMPUTE_SHADER, A::SHADER_WRITE),
                (S::TRANSFER, A::TRANSFER_READ),
            );
            let regions = layout.copy_regions(host_outputs.into_iter(), len);
            d.cmd_copy_buffer(cmd, slot.device.handle(), staging.handle(), &regions);
            barrier(
                d,
                cmd,
                (
                    S::TRANSFER | S::COMPUTE_SHADER,
                    A::TRANSFER_WRITE | A::SHADER_WRITE,
                ),
                (S::HOST, A::HOST_READ),
            );
        } else {
            barrier(
                d,
                cmd,
                (S::COMPUTE_SHADER, A::SHADER_WRITE),
                (S::HOST, A::HOST_READ),
            );
        }
        d.end_command_buffer(cmd).ctx("vkEndCommandBuffer", during)?;
    }
    Ok(())
}
