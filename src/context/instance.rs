//! The Vulkan loader, the instance (with validation when asked) and the physical devices.

use crate::context::device_select::{self, Choice, DeviceInfo};
use crate::context::options::GpuOptions;
use crate::context::validation::{Messenger, ValidationLog, VALIDATION_LAYER};
use crate::error::{Error, Result, INSTALL_HINT};
use ash::vk;
use std::ffi::CStr;

/// Loads the system Vulkan loader.
pub(crate) fn load_entry() -> Result<ash::Entry> {
    // SAFETY: loading the system Vulkan loader; vkxform calls only what it exports.
    unsafe { ash::Entry::load() }.map_err(|e| Error::NoDevice {
        reason: format!("the Vulkan loader (libvulkan.so.1) could not be loaded: {e}"),
        hint: INSTALL_HINT.into(),
    })
}

fn has_layer(entry: &ash::Entry, name: &CStr) -> bool {
    // SAFETY: a plain query of the loader.
    unsafe { entry.enumerate_instance_layer_properties() }
        .map(|ls| ls.iter().any(|l| l.layer_name_as_c_str().ok() == Some(name)))
        .unwrap_or(false)
}

/// Creates the instance; with `validation`, the Khronos layer with synchronization validation,
/// reporting into `log` (also while the instance itself is created).
pub(crate) fn create_instance(
    entry: &ash::Entry,
    validation: bool,
    log: &ValidationLog,
) -> Result<ash::Instance> {
    let app = vk::ApplicationInfo::default()
        .application_name(c"vkxform")
        .engine_name(c"vkxform")
        .api_version(vk::API_VERSION_1_2);
    let layers = [VALIDATION_LAYER.as_ptr()];
    let exts = [
        ash::ext::debug_utils::NAME.as_ptr(),
        ash::ext::validation_features::NAME.as_ptr(),
    ];
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut debug = Messenger::create_info(log);
    let mut info = vk::InstanceCreateInfo::default().application_info(&app);
    if validation {
        if !has_layer(entry, VALIDATION_LAYER) {
            return Err(Error::Unsupported {
                what:
                    "VK_LAYER_KHRONOS_validation is not installed (apt-get install vulkan-validationlayers)"
                        .into(),
            });
        }
        info = info
            .enabled_layer_names(&layers)
            .enabled_extension_names(&exts)
            .push_next(&mut features)
            .push_next(&mut debug);
    }
    // SAFETY: the create info and everything it points to live until the call returns.
    unsafe { entry.create_instance(&info, None) }.map_err(|r| match r {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => Error::NoDevice {
            reason: "no Vulkan driver is installed (VK_ERROR_INCOMPATIBLE_DRIVER)".into(),
            hint: INSTALL_HINT.into(),
        },
        r => Error::vk("vkCreateInstance", "creating the Vulkan instance", r),
    })
}

/// Every physical device with what vkxform knows about it.
pub(crate) fn physical_devices(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    // SAFETY: a plain query of a live instance.
    let pds = unsafe { instance.enumerate_physical_devices() }.map_err(|r| match r {
        vk::Result::ERROR_INITIALIZATION_FAILED => Error::NoDevice {
            reason: "the Vulkan loader found no driver".into(),
            hint: INSTALL_HINT.into(),
        },
        r => Error::vk("vkEnumeratePhysicalDevices", "listing devices", r),
    })?;
    pds.into_iter()
        .enumerate()
        .map(|(i, pd)| Ok((pd, device_select::describe(instance, pd, i)?)))
        .collect()
}

/// Lists every Vulkan device with what vkxform knows about it, and which one
/// [`crate::Gpu::with_options`] would choose given `options` (and why).
pub fn enumerate_devices(options: &GpuOptions) -> Result<(Vec<DeviceInfo>, Result<Choice>)> {
    let entry = load_entry()?;
    let log = ValidationLog::default();
    let instance = create_instance(&entry, false, &log)?;
    let result = physical_devices(&instance);
    // SAFETY: nothing created from the instance outlives this call.
    unsafe { instance.destroy_instance(None) };
    let infos: Vec<DeviceInfo> = result?.into_iter().map(|(_, i)| i).collect();
    let choice = device_select::choose(&infos, options.device.as_ref());
    Ok((infos, choice))
}
