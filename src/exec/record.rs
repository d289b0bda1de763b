//! Descriptor writing and command recording for one chunk of a call: staging copies in,
//! dispatches (split where a chunk needs more workgroups than one dispatch allows), barriers,
//! staging copies out.

use crate::context::Gpu;
use crate::error::{Result, VkContext};
use crate::exec::call::{Call, Dst, Src};
use crate::exec::constants::Uploaded;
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

/// Points every binding of the slot's descriptor set at this chunk's data: streams in the slot
/// or in place, constants, and the status buffer for bindings the call leaves out.
fn write_descriptors(
    gpu: &Gpu,
    call: &Call<'_>,
    layout: &ChunkLayout,
    slot: &Slot,
    start: usize,
    padded: usize,
    constants: Option<&Uploaded>,
) {
    let nbind = layout.offsets.len();
    let total = gpu.pipelines().bindings() as usize;
    let status = vk::DescriptorBufferInfo::default()
        .buffer(slot.status.handle())
        .offset(0)
        .range(vk::WHOLE_SIZE);
    let constant_at = |b: u32| {
        call.constants
            .iter()
            .find(|c| c.binding == b)
            .and_then(|c| match c.data {
                crate::exec::call::ConstantData::Resident(r, len) => Some((r.buffer, r.offset, len.max(4))),
                crate::exec::call::ConstantData::Host(_) => constants.and_then(|u| u.range(b)),
            })
    };
    let info = |(buffer, offset, range): (vk::Buffer, u64, u64)| {
        vk::DescriptorBufferInfo::default()
            .buffer(buffer)
            .offset(offset)
            .range(range)
    };
    let mut infos = Vec::with_capacity(total + MAX_UNIFORMS as usize);
    infos.push(status);
    for b in 1..total as u32 {
        let k = b as usize - 1;
        let resident = call.streams().find(|s| s.0 == b).and_then(|(_, stride, r)| {
            r.map(|r| {
                (
                    r.buffer,
                    r.offset + (start * stride) as u64,
                    (padded * stride) as u64,
                )
            })
        });
        infos.push(if let Some(bound) = resident.or_else(|| constant_at(b)) {
            info(bound)
        } else if k >= nbind || layout.strides[k] == 0 {
            // A binding the call leaves out; the kernel does not read it in this mode.
            status
        } else {
            vk::DescriptorBufferInfo::default()
                .buffer(slot.device.handle())
                .offset(layout.offsets[k])
                .range(layout.strides[k] * padded as u64)
        });
    }
    let uniforms: Vec<vk::DescriptorBufferInfo> = (UNIFORM_BASE..UNIFORM_BASE + MAX_UNIFORMS)
        .map(|b| constant_at(b).map_or(status, info))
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
    write_descriptors(gpu, call, layout, slot, start, padded, constants.as_deref());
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
        d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
        d.cmd_bind_descriptor_sets(
            cmd,
            vk::PipelineBindPoint::COMPUTE,
            gpu.pipelines().layout(),
            0,
            &[slot.set],
            &[],
        );
        let units = padded / unit;
        let mut push = [0u8; PUSH_BYTES];
        push[4..8].copy_from_slice(&(len as u32).to_ne_bytes());
        let params = call.params.bytes();
        push[PUSH_HEADER_BYTES..PUSH_HEADER_BYTES + params.len()].copy_from_slice(params);
        if let Some(hook) = call.per_chunk {
            hook(start, &mut push[PUSH_HEADER_BYTES..]);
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
