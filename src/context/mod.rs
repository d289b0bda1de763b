//! Creating a [`Gpu`]: loading Vulkan, choosing a device, options, validation.

pub(crate) mod device_select;
pub(crate) mod gpu;
pub(crate) mod instance;
pub(crate) mod options;
pub(crate) mod validation;

pub use device_select::{access_rule, choose as choose_device, Choice, DeviceInfo, HeapInfo};
pub use gpu::{Gpu, MemoryStats};
pub use instance::enumerate_devices;
pub use options::{
    parse_size, AccessPath, CpuBelow, DeviceSelector, GpuOptions, MemoryStrategy, ShaderVariant,
    DEFAULT_LOCAL_SIZE, DEFAULT_MEMORY_BUDGET, DEFAULT_TIMEOUT, DEFAULT_ZERO_COPY_MIN_BYTES,
};
pub use validation::{Severity, ValidationMessage};
