//! One-off submissions outside the streaming path: copies and fills of device buffers.

use crate::context::Gpu;
use crate::error::{Result, VkContext};
use crate::mem::retire::{Retired, Retiree};
use crate::mem::DeviceBuffer;
use ash::vk;

impl Gpu {
    /// Records commands with `record` into a one-off command buffer, submits it and waits (with
    /// the timeout). `keep` are buffers the commands use that the caller hands over: they come
    /// back when the commands have finished; after a timeout they are retired with the command
    /// pool and fence, and freed once the device is done; after another error they are freed.
    pub(crate) fn one_off(
        &self,
        during: &str,
        keep: Vec<DeviceBuffer>,
        record: impl FnOnce(vk::CommandBuffer),
    ) -> Result<Vec<DeviceBuffer>> {
        self.reclaim();
        let d = self.device();
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(self.queue_family())
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: a valid create info on a live device.
        let pool = match unsafe { d.create_command_pool(&pool_info, None) }.ctx("vkCreateCommandPool", during)
        {
            Ok(p) => p,
            Err(e) => {
                keep.into_iter().for_each(|b| self.free_buffer(b));
                return Err(e);
            }
        };
        let mut fence = vk::Fence::null();
        let result = (|| -> Result<()> {
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            // SAFETY: the pool was just created; the buffer is recorded and submitted once.
            let cmd =
                unsafe { d.allocate_command_buffers(&alloc) }.ctx("vkAllocateCommandBuffers", during)?[0];
            // SAFETY: as above.
            unsafe {
                d.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .ctx("vkBeginCommandBuffer", during)?;
            }
            record(cmd);
            // SAFETY: as above.
            unsafe { d.end_command_buffer(cmd) }.ctx("vkEndCommandBuffer", during)?;
            // SAFETY: a plain create on a live device.
            fence = unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }
                .ctx("vkCreateFence", during)?;
            self.submit_commands(cmd, fence, during)?;
            self.wait_fence(fence, during)
        })();
        match result {
            Err(e @ crate::Error::Timeout { .. }) => {
                // The commands may still run: everything they use waits for the fence.
                let mut items: Vec<Retiree> = keep.into_iter().map(Retiree::Buffer).collect();
                items.push(Retiree::CommandPool(pool));
                items.push(Retiree::Fence(fence));
                self.retire(Retired {
                    fences: vec![fence],
                    items,
                });
                Err(e)
            }
            other => {
                if other.is_err() {
                    // A failed submit or wait: make sure nothing still runs before freeing.
                    self.wait_queue_idle();
                }
                // SAFETY: the commands have finished (or never ran).
                unsafe {
                    if fence != vk::Fence::null() {
                        d.destroy_fence(fence, None);
                    }
                    d.destroy_command_pool(pool, None);
                }
                match other {
                    Ok(()) => Ok(keep),
                    Err(e) => {
                        keep.into_iter().for_each(|b| self.free_buffer(b));
                        Err(e)
                    }
                }
            }
        }
    }
}
