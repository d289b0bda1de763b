//! The floor of every call: one workgroup of a kernel that does nothing, submitted from a
//! command buffer recorded once, and waited for. Every operation's per-call cost can be read
//! against it, as a memcpy serves for bandwidth.

use crate::context::Gpu;
use crate::error::{Result, VkContext};
use crate::exec::pipelines::PUSH_BYTES;
use crate::exec::spec::{spirv, KernelSpec};
use crate::mem::Placement;
use ash::vk;

/// The kernel that does nothing.
pub(crate) const NOOP: KernelSpec = KernelSpec {
    name: "noop",
    spirv: spirv!("noop"),
    bindings: &[],
    checks: &[],
    wide_items: 1,
    params: 0,
};

/// The recorded command buffer of [`Gpu::round_trip`] and what it uses.
pub(crate) struct RoundTrip {
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    descriptor_pool: vk::DescriptorPool,
    status: crate::mem::DeviceBuffer,
}

impl RoundTrip {
    fn new(gpu: &Gpu) -> Result<Self> {
        let d = gpu.device();
        let during = "recording the round trip";
        let status = gpu.create_buffer(256, vk::BufferUsageFlags::STORAGE_BUFFER, Placement::Staging)?;
        let pool_info = vk::CommandPoolCreateInfo::default().queue_family_index(gpu.queue_family());
        // SAFETY (this block): valid create infos on a live device; on any error the objects
        // created so far are destroyed below before returning.
        let made = unsafe {
            (|| -> Result<(vk::CommandPool, vk::CommandBuffer, vk::Fence, vk::DescriptorPool)> {
                let pool = d
                    .create_command_pool(&pool_info, None)
                    .ctx("vkCreateCommandPool", during)?;
                let alloc = vk::CommandBufferAllocateInfo::default()
                    .command_pool(pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1);
                let cmd = d
                    .allocate_command_buffers(&alloc)
                    .ctx("vkAllocateCommandBuffers", during)?[0];
                let fence = d
                    .create_fence(&vk::FenceCreateInfo::default(), None)
                    .ctx("vkCreateFence", during)?;
                let sizes = [vk::DescriptorPoolSize::default()
                    .ty(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(gpu.pipelines().bindings())];
                let dp = d
                    .create_descriptor_pool(
                        &vk::DescriptorPoolCreateInfo::default()
                            .max_sets(1)
                            .pool_sizes(&sizes),
                        None,
                    )
                    .ctx("vkCreateDescriptorPool", during)?;
                Ok((pool, cmd, fence, dp))
            })()
        };
        let (pool, cmd, fence, descriptor_pool) = match made {
            Ok(m) => m,
            Err(e) => {
                gpu.free_buffer(status);
                return Err(e);
            }
        };
        let rt = RoundTrip {
            pool,
            cmd,
            fence,
            descriptor_pool,
            status,
        };
        if let Err(e) = rt.record(gpu) {
            rt.destroy(gpu);
            return Err(e);
        }
        Ok(rt)
    }

    /// Records one workgroup of the no-op kernel, bound like any other call.
    fn record(&self, gpu: &Gpu) -> Result<()> {
        let d = gpu.device();
        let during = "recording the round trip";
        let pipeline = gpu.pipelines().get(d, &NOOP, [0; 4])?;
        let device_address = gpu.pipelines().uses_device_address(&NOOP);
        let layouts = [gpu.pipelines().set_layout()];
        // SAFETY: the pool and buffer are this object's; the command buffer is recorded once and
        // only resubmitted after its fence has signalled.
        unsafe {
            let set = d
                .allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(self.descriptor_pool)
                        .set_layouts(&layouts),
                )
                .ctx("vkAllocateDescriptorSets", during)?[0];
            let info = vk::DescriptorBufferInfo::default()
                .buffer(self.status.handle())
                .range(vk::WHOLE_SIZE);
            let writes: Vec<_> = (0..gpu.pipelines().bindings())
                .map(|b| {
                    vk::WriteDescriptorSet::default()
                        .dst_set(set)
                        .dst_binding(b)
                        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                        .buffer_info(std::slice::from_ref(&info))
                })
                .collect();
            d.update_descriptor_sets(&writes, &[]);
            d.begin_command_buffer(self.cmd, &vk::CommandBufferBeginInfo::default())
                .ctx("vkBeginCommandBuffer", during)?;
            d.cmd_bind_pipeline(self.cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
            let mut push = [0u8; PUSH_BYTES];
            if device_address {
                for slot in 0..NOOP.address_slots() {
                    push[16 + 8 * slot..24 + 8 * slot].copy_from_slice(&self.status.address().to_ne_bytes());
                }
            } else {
                d.cmd_bind_descriptor_sets(
                    self.cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    gpu.pipelines().layout(),
                    0,
                    &[set],
                    &[],
                );
            }
            d.cmd_push_constants(
                self.cmd,
                gpu.pipelines().layout(),
                vk::ShaderStageFlags::COMPUTE,
                0,
                &push,
            );
            d.cmd_dispatch(self.cmd, 1, 1, 1);
            d.end_command_buffer(self.cmd).ctx("vkEndCommandBuffer", during)
        }
    }

    /// Frees everything. The device must no longer use it.
    pub(crate) fn destroy(self, gpu: &Gpu) {
        let d = gpu.device();
        // SAFETY: the caller guarantees the command buffer is not pending; consumed here.
        unsafe {
            d.destroy_descriptor_pool(self.descriptor_pool, None);
            d.destroy_fence(self.fence, None);
            d.destroy_command_pool(self.pool, None);
        }
        gpu.free_buffer(self.status);
    }
}

impl Gpu {
    /// Submits one workgroup of a kernel that does nothing, from a command buffer recorded on
    /// first use, and waits for it: the floor of every call on this device (submission,
    /// dispatch, completion and the wake-up of the waiting thread, nothing else).
    pub fn round_trip(&self) -> Result<()> {
        let mut slot = self.round_trip_slot();
        if slot.is_none() {
            *slot = Some(RoundTrip::new(self)?);
        }
        let rt = slot.as_ref().expect("created above");
        let during = "a round trip";
        // SAFETY: the fence is this object's and not in use (its last wait succeeded).
        unsafe { self.device().reset_fences(&[rt.fence]) }.ctx("vkResetFences", during)?;
        self.submit_commands(rt.cmd, rt.fence, during)?;
        match self.wait_fence(rt.fence, during) {
            Ok(()) => Ok(()),
            Err(e) => {
                // Still pending: it may not be reset or resubmitted; keep it until drop.
                self.wait_queue_idle();
                Err(e)
            }
        }
    }
}
