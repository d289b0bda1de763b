//! Enumerating physical devices, describing them, and choosing one.
//!
//! Choice order: an explicit selector (index or name substring) > discrete GPU > integrated GPU >
//! virtual GPU > CPU implementation (lavapipe) > anything else. A device is usable when it
//! speaks Vulkan 1.1 or later and has a compute queue.

use crate::context::options::{DeviceSelector, PciAddress};
use crate::error::{Error, Result, INSTALL_HINT};
use ash::vk;

/// One memory heap of a device.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HeapInfo {
    /// Size in bytes.
    pub size: u64,
    /// Whether the heap is device-local.
    pub device_local: bool,
}

/// What vkxform knows about one physical device.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DeviceInfo {
    /// Position in `vkEnumeratePhysicalDevices` order (what [`DeviceSelector::Index`] means).
    pub index: usize,
    /// Device name.
    pub name: String,
    /// `"discrete"`, `"integrated"`, `"virtual"`, `"cpu"` or `"other"`.
    pub device_type: String,
    /// Driver name (Vulkan 1.2 driver properties), when the device reports it.
    pub driver_name: Option<String>,
    /// Driver description, e.g. `"Mesa 22.3.6 (LLVM 15.0.6)"`, when reported.
    pub driver_info: Option<String>,
    /// Vendor-encoded driver version.
    pub driver_version: u32,
    /// Vulkan API version as `major.minor.patch`.
    pub api_version: String,
    /// Memory heaps.
    pub heaps: Vec<HeapInfo>,
    /// `maxStorageBufferRange`: the most bytes one storage binding may span.
    pub max_storage_buffer_range: u32,
    /// `maxComputeWorkGroupCount[0]`.
    pub max_workgroup_count: u32,
    /// `maxMemoryAllocationSize` (Vulkan 1.1).
    pub max_allocation_size: u64,
    /// Subgroup size (Vulkan 1.1).
    pub subgroup_size: u32,
    /// Whether `VK_EXT_external_memory_host` is offered.
    pub external_memory_host: bool,
    /// Whether the device has a compute-capable queue family.
    pub has_compute_queue: bool,
    /// `maxPerStageDescriptorStorageBuffers` (vkxform binds 8).
    pub max_storage_buffers_per_stage: u32,
    /// Whether the device has buffer device addresses (Vulkan 1.2 `bufferDeviceAddress`).
    pub buffer_device_address: bool,
    /// Whether vkxform can use it (Vulkan >= 1.1, a compute queue, 8 storage buffers per stage).
    pub usable: bool,
    /// `VkPhysicalDeviceIDProperties::deviceUUID` as 32 lowercase hex digits (Vulkan 1.1), what
    /// `uuid:` selects. On NVIDIA it equals the UUID of `nvidia-smi -L` and CUDA.
    pub uuid: Option<String>,
    /// The PCI address (`VK_EXT_pci_bus_info`, where the driver offers it), what `pci:` selects.
    pub pci: Option<PciAddress>,
}

impl DeviceInfo {
    /// Rank by type: lower is preferred.
    pub fn type_rank(&self) -> u32 {
        match self.device_type.as_str() {
            "discrete" => 0,
            "integrated" => 1,
            "virtual" => 2,
            "cpu" => 3,
            _ => 4,
        }
    }
}

fn type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual",
        vk::PhysicalDeviceType::CPU => "cpu",
        _ => "other",
    }
}

fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

/// Reads the properties vkxform cares about.
pub(crate) fn describe(instance: &ash::Instance, pd: vk::PhysicalDevice, index: usize) -> Result<DeviceInfo> {
    // SAFETY: `pd` came from this instance's enumeration.
    let base = unsafe { instance.get_physical_device_properties(pd) };
    let api = base.api_version;
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut maint3 = vk::PhysicalDeviceMaintenance3Properties::default();
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut ids = vk::PhysicalDeviceIDProperties::default();
    let mut pci = vk::PhysicalDevicePCIBusInfoPropertiesEXT::default();
    let v11 = api >= vk::API_VERSION_1_1;
    let v12 = api >= vk::API_VERSION_1_2;
    // SAFETY: `pd` came from this instance's enumeration.
    let exts = unsafe { instance.enumerate_device_extension_properties(pd) }
        .map_err(|r| Error::vk("vkEnumerateDeviceExtensionProperties", "describing a device", r))?;
    let has_ext = |name: &std::ffi::CStr| {
        exts.iter()
            .any(|e| e.extension_name_as_c_str().ok() == Some(name))
    };
    let external_memory_host = has_ext(ash::ext::external_memory_host::NAME);
    let pci_bus_info = has_ext(ash::ext::pci_bus_info::NAME);
    if v11 {
        let mut props2 = vk::PhysicalDeviceProperties2::default()
            .push_next(&mut subgroup)
            .push_next(&mut maint3)
            .push_next(&mut ids);
        if v12 {
            props2 = props2.push_next(&mut driver);
        }
        if pci_bus_info {
            props2 = props2.push_next(&mut pci);
        }
        // SAFETY: the chain holds structs valid for this API version and the device's extensions.
        unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    }
    // SAFETY (this and the two queries below): plain queries of a device of this instance.
    let mem = unsafe { instance.get_physical_device_memory_properties(pd) };
    let heaps = mem
        .memory_heaps_as_slice()
        .iter()
        .map(|h| HeapInfo {
            size: h.size,
            device_local: h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL),
        })
        .collect();
    // SAFETY: as above.
    let queues = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let has_compute_queue = queues
        .iter()
        .any(|q| q.queue_flags.contains(vk::QueueFlags::COMPUTE));
    let cstr = |s: Result<&std::ffi::CStr, _>| s.ok().map(|c| c.to_string_lossy().into_owned());
    Ok(DeviceInfo {
        index,
        name: cstr(base.device_name_as_c_str().map_err(|_| ())).unwrap_or_default(),
        device_type: type_name(base.device_type).to_string(),
        driver_name: if v12 {
            cstr(driver.driver_name_as_c_str().map_err(|_| ()))
        } else {
            None
        },
        driver_info: if v12 {
            cstr(driver.driver_info_as_c_str().map_err(|_| ()))
        } else {
            None
        },
        driver_version: base.driver_version,
        api_version: version_string(api),
        heaps,
        max_storage_buffer_range: base.limits.max_storage_buffer_range,
        max_workgroup_count: base.limits.max_compute_work_group_count[0],
        max_allocation_size: if v11 { maint3.max_memory_allocation_size } else { 0 },
        subgroup_size: if v11 { subgroup.subgroup_size } else { 0 },
        external_memory_host,
        has_compute_queue,
        max_storage_buffers_per_stage: base.limits.max_per_stage_descriptor_storage_buffers,
        buffer_device_address: v12 && {
            let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
            let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f12);
            // SAFETY: a plain query of a Vulkan 1.2 device of this instance.
            unsafe { instance.get_physical_device_features2(pd, &mut f2) };
            f12.buffer_device_address == vk::TRUE
        },
        usable: v11 && has_compute_queue && base.limits.max_per_stage_descriptor_storage_buffers >= 8,
        uuid: v11.then(|| ids.device_uuid.iter().map(|b| format!("{b:02x}")).collect()),
        pci: (v11 && pci_bus_info).then_some(PciAddress {
            domain: pci.pci_domain,
            bus: pci.pci_bus,
            device: pci.pci_device,
            function: pci.pci_function,
        }),
    })
}

impl DeviceInfo {
    /// The Mesa release of a Mesa driver (`driver_info` "Mesa 25.0.7 ..."): `(major, minor)`.
    pub fn mesa_version(&self) -> Option<(u32, u32)> {
        let info = self.driver_info.as_deref()?;
        let rest = &info[info.find("Mesa ")? + 5..];
        let mut parts = rest.split(|c: char| !c.is_ascii_digit());
        let major = parts.next()?.parse().ok()?;
        let minor = parts.next().and_then(|m| m.parse().ok()).unwrap_or(0);
        Some((major, minor))
    }
}

/// The access path [`crate::AccessPath::Auto`] picks for a device, by measurement on the
/// devices at hand: buffer device addresses on lavapipe from Mesa 25 on (there they were 1.0-1.5x
/// the descriptor kernels with the same layout; on Mesa 22.3 3-5x slower), descriptors on
/// every other device.
pub fn access_rule(info: &DeviceInfo) -> crate::context::options::AccessPath {
    use crate::context::options::AccessPath;
    let lavapipe = info.driver_name.as_deref() == Some("llvmpipe") || info.name.starts_with("llvmpipe");
    match (lavapipe, info.mesa_version(), info.buffer_device_address) {
        (true, Some((major, _)), true) if major >= 25 => AccessPath::DeviceAddress,
        _ => AccessPath::Descriptors,
    }
}

/// The outcome of a device choice: the index chosen and, for every device, why it was or was
/// not chosen.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Choice {
    /// Index (into the device list) of the chosen device.
    pub chosen: usize,
    /// One line per device, in list order.
    pub reasons: Vec<String>,
}

/// Chooses a device from `devices` (see the module doc for the order).
pub fn choose(devices: &[DeviceInfo], selector: Option<&DeviceSelector>) -> Result<Choice> {
    if devices.is_empty() {
        return Err(Error::NoDevice {
            reason: "the Vulkan loader found no physical device".into(),
            hint: INSTALL_HINT.into(),
        });
    }
    let unusable = |d: &DeviceInfo| {
        if !d.has_compute_queue {
            "no compute queue".to_string()
        } else if d.max_storage_buffers_per_stage < 8 {
            format!(
                "maxPerStageDescriptorStorageBuffers is {}, vkxform needs 8",
                d.max_storage_buffers_per_stage
            )
        } else {
            format!("Vulkan {} is older than the 1.1 vkxform needs", d.api_version)
        }
    };
    let matches = |d: &DeviceInfo| match selector {
        None => true,
        Some(DeviceSelector::Index(i)) => d.index == *i,
        Some(DeviceSelector::Name(n)) => d.name.to_lowercase().contains(&n.to_lowercase()),
        Some(DeviceSelector::Uuid(u)) => d.uuid.as_deref() == Some(u.as_str()),
        Some(DeviceSelector::Pci(p)) => d.pci == Some(*p),
    };
    let chosen = devices
        .iter()
        .filter(|d| d.usable && matches(d))
        .min_by_key(|d| (d.type_rank(), d.index))
        .map(|d| d.index);
    let Some(chosen) = chosen else {
        let names: Vec<String> = devices
            .iter()
            .map(|d| {
                let mut s = format!("{}: {}", d.index, d.name);
                if matches!(selector, Some(DeviceSelector::Uuid(_))) {
                    s += &format!(" (uuid {})", d.uuid.as_deref().unwrap_or("unknown"));
                }
                if matches!(selector, Some(DeviceSelector::Pci(_))) {
                    s += &format!(" (pci {})", d.pci.map_or("unknown".into(), |p| p.to_string()));
                }
                s
            })
            .collect();
        let reason = match selector {
            Some(s) => format!("no usable device matches {s}; devices: {}", names.join(", ")),
            None => format!("no device is usable; devices: {}", names.join(", ")),
        };
        return Err(Error::NoDevice {
            reason,
            hint: "choose another device with VKXFORM_DEVICE (index, name substring, uuid:HEX or \
                   pci:DOMAIN:BUS:DEVICE.FUNCTION; `vkxform info` lists them), or \
                   install a driver: `apt-get install mesa-vulkan-drivers`"
                .into(),
        });
    };
    let best = &devices[chosen];
    let reasons = devices
        .iter()
        .map(|d| {
            if d.index == chosen {
                match selector {
                    Some(s) => format!("chosen: matches the selector {s}"),
                    None => format!("chosen: the most preferred usable type ({})", d.device_type),
                }
            } else if !d.usable {
                format!("not chosen: {}", unusable(d))
            } else if !matches(d) {
                "not chosen: does not match the selector".to_string()
            } else if d.type_rank() > best.type_rank() {
                format!("not chosen: {} ranks below {}", d.device_type, best.device_type)
            } else {
                format!(
                    "not chosen: same type as device {}, which comes first",
                    best.index
                )
            }
        })
        .collect();
    Ok(Choice { chosen, reasons })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dev(index: usize, name: &str, ty: &str, usable: bool) -> DeviceInfo {
        DeviceInfo {
            index,
            name: name.into(),
            device_type: ty.into(),
            driver_name: None,
            driver_info: None,
            driver_version: 0,
            api_version: if usable { "1.3.0".into() } else { "1.0.0".into() },
            heaps: vec![],
            max_storage_buffer_range: 1 << 27,
            max_workgroup_count: 65535,
            max_allocation_size: 1 << 31,
            subgroup_size: 8,
            external_memory_host: true,
            has_compute_queue: true,
            max_storage_buffers_per_stage: 8,
            buffer_device_address: false,
            usable,
            uuid: Some(format!("{index:032x}")),
            pci: Some(PciAddress {
                domain: 0,
                bus: index as u32,
                device: 0,
                function: 0,
            }),
        }
    }

    #[test]
    fn type_order_discrete_integrated_virtual_cpu() {
        let all = vec![
            dev(0, "llvmpipe", "cpu", true),
            dev(1, "virgl", "virtual", true),
            dev(2, "Intel UHD", "integrated", true),
            dev(3, "NVIDIA H100", "discrete", true),
        ];
        assert_eq!(choose(&all, None).unwrap().chosen, 3);
        assert_eq!(choose(&all[..3], None).unwrap().chosen, 2);
        assert_eq!(choose(&all[..2], None).unwrap().chosen, 1);
        assert_eq!(choose(&all[..1], None).unwrap().chosen, 0);
        let c = choose(&all, None).unwrap();
        assert!(c.reasons[3].starts_with("chosen"));
        assert!(
            c.reasons[0].contains("cpu ranks below discrete"),
            "{}",
            c.reasons[0]
        );
    }

    #[test]
    fn selector_beats_type_and_unusable_devices_are_skipped() {
        let all = vec![
            dev(0, "llvmpipe", "cpu", true),
            dev(1, "NVIDIA", "discrete", true),
            dev(2, "Old GPU", "discrete", false),
        ];
        assert_eq!(choose(&all, Some(&DeviceSelector::Index(0))).unwrap().chosen, 0);
        assert_eq!(
            choose(&all, Some(&DeviceSelector::parse("LLVM"))).unwrap().chosen,
            0
        );
        assert_eq!(
            choose(&all, Some(&DeviceSelector::parse("nvidia")))
                .unwrap()
                .chosen,
            1
        );
        let c = choose(&all, None).unwrap();
        assert_eq!(c.chosen, 1);
        assert!(c.reasons[2].contains("older than the 1.1"), "{}", c.reasons[2]);
        let err = choose(&all, Some(&DeviceSelector::parse("old gpu"))).unwrap_err();
        assert!(matches!(err, Error::NoDevice { .. }));
        let err = choose(&all, Some(&DeviceSelector::Index(9)))
            .unwrap_err()
            .to_string();
        assert!(err.contains("0: llvmpipe") && err.contains("1: NVIDIA"), "{err}");
        assert!(matches!(choose(&[], None), Err(Error::NoDevice { .. })));
    }

    #[test]
    fn uuid_and_pci_selectors() {
        let mut all = vec![
            dev(0, "llvmpipe", "cpu", true),
            dev(1, "NVIDIA", "discrete", true),
            dev(2, "NVIDIA", "discrete", true),
        ];
        let sel = |s: &str| DeviceSelector::try_parse(s).unwrap();
        let uuid2 = format!("uuid:GPU-{}", "0".repeat(31) + "2");
        assert_eq!(choose(&all, Some(&sel(&uuid2))).unwrap().chosen, 2);
        assert_eq!(choose(&all, Some(&sel("pci:0000:01:00.0"))).unwrap().chosen, 1);
        assert_eq!(choose(&all, Some(&sel("pci:00:00.0"))).unwrap().chosen, 0);
        let err = choose(&all, Some(&sel("pci:0000:09:00.0")))
            .unwrap_err()
            .to_string();
        assert!(err.contains("(pci 0000:02:00.0)"), "{err}");
        all[1].pci = None;
        let err = choose(&all, Some(&sel("pci:0000:01:00.0")))
            .unwrap_err()
            .to_string();
        assert!(err.contains("1: NVIDIA (pci unknown)"), "{err}");
        let err = choose(&all, Some(&sel(&format!("uuid:{}", "f".repeat(32)))))
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("(uuid {})", "0".repeat(32))), "{err}");
    }
}
