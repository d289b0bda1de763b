//! Compute pipelines, one per kernel and mode, created from the kernels' embedded SPIR-V.
//!
//! All kernels share one descriptor-set layout (binding 0 = status, 1.. = the kernel's table,
//! uniform bindings from [`UNIFORM_BASE`]) and one pipeline layout with a 128-byte
//! push-constant block, so the executor records every kernel alike.
//!
//! A kernel's modes (which operation, which interpolation, ...) are specialization constants, not
//! push constants: a driver then compiles only the code of the chosen mode. CPU drivers such as
//! lavapipe run both sides of every branch under a lane mask, uniform or not, so a mode read from
//! push constants would pay for the code of every mode.

use crate::context::options::{AccessPath, ShaderVariant};
use crate::error::{Error, Result, VkContext};
use crate::exec::spec::{KernelSpec, MAX_UNIFORMS, UNIFORM_BASE};
use ash::vk;
use std::collections::HashMap;
use std::sync::{PoisonError, RwLock};

/// Push-constant bytes every kernel may use (the Vulkan minimum guarantee).
pub(crate) const PUSH_BYTES: usize = 128;
/// Bytes of the push-constant header (`base`, `count`, two pads) before kernel parameters.
pub(crate) const PUSH_HEADER_BYTES: usize = 16;

/// The pipelines of one device.
pub(crate) struct Pipelines {
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    /// Storage bindings of the set layout, status buffer included.
    bindings: u32,
    /// Every pipeline created so far, by kernel name and mode values.
    pipelines: RwLock<HashMap<(&'static str, [u32; 4]), vk::Pipeline>>,
    /// The variant compiled.
    variant: ShaderVariant,
    /// How kernels reach their buffers (never `Auto`).
    access: AccessPath,
    local_size: u32,
    /// 16-byte elements one uniform binding may hold (specialization constant 5).
    uniform_vec4s: u32,
}

impl Pipelines {
    /// Creates the layouts and the default-mode pipeline of every registered kernel that fits
    /// the device's bindings, for `variant` (already resolved, not `Auto`).
    pub(crate) fn new(
        device: &ash::Device,
        variant: ShaderVariant,
        access: AccessPath,
        local_size: u32,
        bindings: u32,
        uniform_vec4s: u32,
    ) -> Result<Self> {
        let during = "creating compute pipelines";
        let binding = |b: u32, ty: vk::DescriptorType| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(ty)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
        };
        let table: Vec<_> = (0..bindings)
            .map(|b| binding(b, vk::DescriptorType::STORAGE_BUFFER))
            .chain(
                (UNIFORM_BASE..UNIFORM_BASE + MAX_UNIFORMS)
                    .map(|b| binding(b, vk::DescriptorType::UNIFORM_BUFFER)),
            )
            .collect();
        let set_info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&table);
        // SAFETY: a valid create info on a live device.
        let set_layout = unsafe { device.create_descriptor_set_layout(&set_info, None) }
            .ctx("vkCreateDescriptorSetLayout", during)?;
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .offset(0)
            .size(PUSH_BYTES as u32)];
        let set_layouts = [set_layout];
        let layout_info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&set_layouts)
            .push_constant_ranges(&ranges);
        // SAFETY: as above.
        let layout = match unsafe { device.create_pipeline_layout(&layout_info, None) } {
            Ok(l) => l,
            Err(r) => {
                // SAFETY: created above, used by nothing yet.
                unsafe { device.destroy_descriptor_set_layout(set_layout, None) };
                return Err(Error::vk("vkCreatePipelineLayout", during, r));
            }
        };
        let pipelines = Pipelines {
            set_layout,
            layout,
            bindings,
            pipelines: RwLock::new(HashMap::new()),
            variant,
            access,
            local_size,
            uniform_vec4s,
        };
        for k in crate::ops::kernels() {
            if pipelines.fits(k) {
                if let Err(e) = pipelines.get(device, k, [0; 4]) {
                    // SAFETY: nothing uses the pipelines yet.
                    unsafe { pipelines.destroy(device) };
                    return Err(e);
                }
            }
        }
        Ok(pipelines)
    }

    fn fits(&self, k: &KernelSpec) -> bool {
        self.uses_device_address(k) || k.storage_bindings() < self.bindings as usize
    }

    /// The shared descriptor-set layout.
    pub(crate) fn set_layout(&self) -> vk::DescriptorSetLayout {
        self.set_layout
    }

    /// The shared pipeline layout.
    pub(crate) fn layout(&self) -> vk::PipelineLayout {
        self.layout
    }

    /// Storage bindings of the set layout, status buffer included.
    pub(crate) fn bindings(&self) -> u32 {
        self.bindings
    }

    /// The variant compiled.
    pub(crate) fn variant(&self) -> ShaderVariant {
        self.variant
    }

    /// How kernels reach their buffers.
    pub(crate) fn access(&self) -> AccessPath {
        self.access
    }

    /// Whether `k` runs with buffer device addresses: where the device uses them and the
    /// kernel's addresses and parameters fit the push constants (else it binds descriptors).
    pub(crate) fn uses_device_address(&self, k: &KernelSpec) -> bool {
        self.access == AccessPath::DeviceAddress && k.fits_device_address()
    }

    /// The workgroup size.
    pub(crate) fn local_size(&self) -> u32 {
        self.local_size
    }

    /// Items one invocation of `k` handles.
    pub(crate) fn items_per_invocation(&self, k: &KernelSpec) -> u32 {
        if self.variant == ShaderVariant::Wide {
            k.wide_items
        } else {
            1
        }
    }

    fn create(&self, device: &ash::Device, k: &KernelSpec, modes: [u32; 4]) -> Result<vk::Pipeline> {
        let during = "creating a compute pipeline";
        let shape = usize::from(self.variant != ShaderVariant::Wide);
        let bytes = k.spirv[shape + 2 * usize::from(self.uses_device_address(k))];
        // The SPIR-V is embedded at build time; a malformed module is a build defect.
        let words = ash::util::read_spv(&mut std::io::Cursor::new(bytes))
            .unwrap_or_else(|e| unreachable!("embedded SPIR-V of `{}` is malformed: {e}", k.name));
        let module_info = vk::ShaderModuleCreateInfo::default().code(&words);
        // SAFETY: valid SPIR-V words on a live device.
        let module =
            unsafe { device.create_shader_module(&module_info, None) }.ctx("vkCreateShaderModule", during)?;
        // Ids that a kernel does not declare are ignored by the driver. Id 5 is the capacity
        // of a uniform binding in 16-byte elements, for kernels that size a uniform array.
        let entries: Vec<_> = (0..6u32)
            .map(|id| {
                vk::SpecializationMapEntry::default()
                    .constant_id(id)
                    .offset(4 * id)
                    .size(4)
            })
            .collect();
        let values = [
            self.local_size,
            modes[0],
            modes[1],
            modes[2],
            modes[3],
            self.uniform_vec4s,
        ];
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
        let spec = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(&data);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&spec);
        let info = vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(self.layout);
        // SAFETY: the create info and what it points to live until the call returns.
        let result = unsafe { device.create_compute_pipelines(vk::PipelineCache::null(), &[info], None) };
        // SAFETY: a module may be destroyed once its pipelines exist.
        unsafe { device.destroy_shader_module(module, None) };
        match result {
            Ok(p) => Ok(p[0]),
            Err((_, r)) => Err(Error::vk("vkCreateComputePipelines", during, r)),
        }
    }

    /// The pipeline of `k` in `modes`, created on first use. A kernel with more bindings than
    /// the device allows per stage is [`Error::Unsupported`].
    pub(crate) fn get(
        &self,
        device: &ash::Device,
        k: &'static KernelSpec,
        modes: [u32; 4],
    ) -> Result<vk::Pipeline> {
        if let Some(p) = self
            .pipelines
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .get(&(k.name, modes))
        {
            return Ok(*p);
        }
        if !self.fits(k) {
            return Err(Error::Unsupported {
                what: format!(
                    "`{}` needs {} storage buffers per stage; the device's maxPerStageDescriptorStorageBuffers allows {}",
                    k.name,
                    k.storage_bindings() + 1,
                    self.bindings
                ),
            });
        }
        let mut map = self.pipelines.write().unwrap_or_else(PoisonError::into_inner);
        if let Some(p) = map.get(&(k.name, modes)) {
            return Ok(*p);
        }
        let p = self.create(device, k, modes)?;
        map.insert((k.name, modes), p);
        Ok(p)
    }

    /// Destroys pipelines and layouts.
    ///
    /// # Safety
    /// The device must be idle and nothing may use the pipelines afterwards.
    pub(crate) unsafe fn destroy(&self, device: &ash::Device) {
        let map = self.pipelines.read().unwrap_or_else(PoisonError::into_inner);
        // SAFETY: as the caller vouched.
        unsafe {
            for p in map.values() {
                device.destroy_pipeline(*p, None);
            }
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
