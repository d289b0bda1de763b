//! The compute kernels: embedded SPIR-V and their pipelines, one per kernel and mode.
//!
//! All kernels share one descriptor-set layout (binding 0 = status, 1.. = streamed data) and one
//! pipeline layout with a 128-byte push-constant block, so the dispatch path is the same for all.
//!
//! A kernel's modes (which operation, which interpolation, ...) are specialization constants, not
//! push constants: a driver then compiles only the code of the chosen mode. CPU drivers such as
//! lavapipe run both sides of every branch under a lane mask, uniform or not, so a mode read from
//! push constants would pay for the code of every mode.

use crate::error::{Error, Result, VkContext};
use crate::options::ShaderVariant;
use ash::vk;
use std::collections::HashMap;
use std::sync::Mutex;

/// Storage-buffer bindings in the shared set layout (status + streams).
pub(crate) const MAX_BINDINGS: u32 = 8;
/// Push-constant bytes every kernel may use (the Vulkan minimum guarantee).
pub(crate) const PUSH_BYTES: u32 = 128;
/// Bytes of the push-constant header (`base`, `count`, two pads) before kernel parameters.
pub(crate) const PUSH_HEADER_BYTES: usize = 16;

/// Values of a kernel's mode specialization constants (`constant_id` 1 to 4; id 0 is the local
/// size). All zero is every kernel's default mode.
pub(crate) type Modes = [u32; 4];

macro_rules! spirv {
    ($name:literal) => {
        (
            include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".wide.spv")).as_slice(),
            include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".lane.spv")).as_slice(),
        )
    };
}

/// Every kernel vkxform dispatches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Kernel {
    /// One matrix for all packed xyz items.
    Affine,
    /// One matrix per item, validated in the shader.
    AffineEach,
    /// One unit quaternion for all packed xyz items.
    Rotate,
    /// One quaternion per item, optional translation per item (rigid transform).
    RotateEach,
    /// Quaternion in, quaternion out: normalise, inverse, product.
    QuatUnary,
    /// Axis and angle to quaternion.
    QuatFromAxisAngle,
    /// Quaternion to rotation matrix (Mat4 or Mat3).
    QuatToMatrix,
    /// SLERP or NLERP of quaternion pairs.
    Slerp,
    /// Keyframe-track sampling (rotations or whole poses).
    SampleTracks,
}

impl Kernel {
    pub(crate) const ALL: [Kernel; 9] = [
        Kernel::Affine,
        Kernel::AffineEach,
        Kernel::Rotate,
        Kernel::RotateEach,
        Kernel::QuatUnary,
        Kernel::QuatFromAxisAngle,
        Kernel::QuatToMatrix,
        Kernel::Slerp,
        Kernel::SampleTracks,
    ];

    fn spirv(self) -> (&'static [u8], &'static [u8]) {
        match self {
            Kernel::Affine => spirv!("affine"),
            Kernel::AffineEach => spirv!("affine_each"),
            Kernel::Rotate => spirv!("rotate"),
            Kernel::RotateEach => spirv!("rotate_each"),
            Kernel::QuatUnary => spirv!("quat_unary"),
            Kernel::QuatFromAxisAngle => spirv!("quat_from_axis_angle"),
            Kernel::QuatToMatrix => spirv!("quat_to_matrix"),
            Kernel::Slerp => spirv!("slerp"),
            Kernel::SampleTracks => spirv!("sample_tracks"),
        }
    }

    /// Items one invocation handles in the wide variant (the lane variant always handles one).
    fn wide_items(self) -> u32 {
        match self {
            Kernel::Affine | Kernel::AffineEach | Kernel::Rotate | Kernel::RotateEach => 4,
            Kernel::QuatUnary
            | Kernel::QuatFromAxisAngle
            | Kernel::QuatToMatrix
            | Kernel::Slerp
            | Kernel::SampleTracks => 1,
        }
    }
}

/// The pipelines of one device.
pub(crate) struct Kernels {
    pub(crate) set_layout: vk::DescriptorSetLayout,
    pub(crate) layout: vk::PipelineLayout,
    /// Every pipeline created so far; each kernel's default mode is created up front.
    pipelines: Mutex<HashMap<(Kernel, Modes), vk::Pipeline>>,
    /// The variant actually compiled.
    pub(crate) variant: ShaderVariant,
    pub(crate) local_size: u32,
}

impl Kernels {
    /// Creates the layouts and every pipeline for `variant` (already resolved, not `Auto`).
    pub(crate) fn new(device: &ash::Device, variant: ShaderVariant, local_size: u32) -> Result<Self> {
        let during = "creating compute pipelines";
        let bindings: Vec<_> = (0..MAX_BINDINGS)
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let set_info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
        let set_layout = unsafe { device.create_descriptor_set_layout(&set_info, None) }
            .ctx("vkCreateDescriptorSetLayout", during)?;
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .offset(0)
            .size(PUSH_BYTES)];
        let set_layouts = [set_layout];
        let layout_info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&set_layouts)
            .push_constant_ranges(&ranges);
        let layout = match unsafe { device.create_pipeline_layout(&layout_info, None) } {
            Ok(l) => l,
            Err(r) => {
                unsafe { device.destroy_descriptor_set_layout(set_layout, None) };
                return Err(Error::vk("vkCreatePipelineLayout", during, r));
            }
        };
        let kernels = Kernels {
            set_layout,
            layout,
            pipelines: Mutex::new(HashMap::new()),
            variant,
            local_size,
        };
        for k in Kernel::ALL {
            if let Err(e) = kernels.pipeline(device, k, [0; 4]) {
                unsafe { kernels.destroy(device) };
                return Err(e);
            }
        }
        Ok(kernels)
    }

    fn create_pipeline(&self, device: &ash::Device, k: Kernel, modes: Modes) -> Result<vk::Pipeline> {
        let during = "creating a compute pipeline";
        let (wide, lane) = k.spirv();
        let bytes = if self.variant == ShaderVariant::Wide {
            wide
        } else {
            lane
        };
        let words =
            ash::util::read_spv(&mut std::io::Cursor::new(bytes)).map_err(|e| Error::Unsupported {
                what: format!("embedded SPIR-V for {k:?} is malformed: {e}"),
            })?;
        let module_info = vk::ShaderModuleCreateInfo::default().code(&words);
        let module =
            unsafe { device.create_shader_module(&module_info, None) }.ctx("vkCreateShaderModule", during)?;
        // Ids that a kernel does not declare are ignored by the driver.
        let entries: Vec<_> = (0..5u32)
            .map(|id| {
                vk::SpecializationMapEntry::default()
                    .constant_id(id)
                    .offset(4 * id)
                    .size(4)
            })
            .collect();
        let values = [self.local_size, modes[0], modes[1], modes[2], modes[3]];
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
        let result = unsafe { device.create_compute_pipelines(vk::PipelineCache::null(), &[info], None) };
        unsafe { device.destroy_shader_module(module, None) };
        match result {
            Ok(p) => Ok(p[0]),
            Err((_, r)) => Err(Error::vk("vkCreateComputePipelines", during, r)),
        }
    }

    /// The pipeline of `k` in `modes`, created on first use.
    pub(crate) fn pipeline(&self, device: &ash::Device, k: Kernel, modes: Modes) -> Result<vk::Pipeline> {
        let mut map = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = map.get(&(k, modes)) {
            return Ok(*p);
        }
        let p = self.create_pipeline(device, k, modes)?;
        map.insert((k, modes), p);
        Ok(p)
    }

    /// Items one invocation of `k` handles.
    pub(crate) fn items_per_invocation(&self, k: Kernel) -> u32 {
        if self.variant == ShaderVariant::Wide {
            k.wide_items()
        } else {
            1
        }
    }

    /// Destroys pipelines and layouts. The device must be idle.
    pub(crate) unsafe fn destroy(&self, device: &ash::Device) {
        unsafe {
            let map = self.pipelines.lock().unwrap_or_else(|e| e.into_inner());
            for p in map.values() {
                device.destroy_pipeline(*p, None);
            }
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
