//! `vkxform info`: what Vulkan devices exist and which one vkxform would use.

use crate::CliResult;
use clap::Args;
use vkxform::DeviceInfo;

/// Arguments of `vkxform info`.
#[derive(Args)]
pub struct InfoArgs {
    /// A glTF model (.glb or .gltf): list its clips, joints and vertices instead of devices.
    model: Option<std::path::PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Device selector (index, name substring, uuid:HEX or pci:DOMAIN:BUS:DEVICE.FUNCTION) to
    /// evaluate instead of VKXFORM_DEVICE.
    #[arg(long)]
    device: Option<String>,
}

fn mib(b: u64) -> String {
    format!("{} MiB", b >> 20)
}

fn print_device(d: &DeviceInfo, reason: &str) {
    println!("[{}] {} ({})", d.index, d.name, d.device_type);
    println!(
        "    driver: {} {} (version {:#x}), Vulkan {}",
        d.driver_name.as_deref().unwrap_or("?"),
        d.driver_info.as_deref().unwrap_or(""),
        d.driver_version,
        d.api_version
    );
    let heaps: Vec<String> = d
        .heaps
        .iter()
        .map(|h| {
            format!(
                "{}{}",
                mib(h.size),
                if h.device_local { " device-local" } else { "" }
            )
        })
        .collect();
    println!("    memory heaps: {}", heaps.join(", "));
    println!(
        "    maxStorageBufferRange {}, maxComputeWorkGroupCount[0] {}, maxMemoryAllocationSize {}",
        mib(u64::from(d.max_storage_buffer_range)),
        d.max_workgroup_count,
        mib(d.max_allocation_size)
    );
    println!(
        "    subgroup size {}, VK_EXT_external_memory_host {}, bufferDeviceAddress {}",
        d.subgroup_size,
        if d.external_memory_host { "yes" } else { "no" },
        if d.buffer_device_address { "yes" } else { "no" }
    );
    println!(
        "    kernels reach buffers through: {:?} (VKXFORM_ACCESS overrides)",
        access(d)
    );
    if d.uuid.is_some() || d.pci.is_some() {
        println!(
            "    uuid {}, pci {}",
            d.uuid.as_deref().unwrap_or("unknown"),
            d.pci.map_or("unknown".to_string(), |p| p.to_string())
        );
    }
    println!("    {reason}");
}

/// The access path the kernels would use on `d`, with the options in force.
fn access(d: &DeviceInfo) -> vkxform::AccessPath {
    match vkxform::GpuOptions::from_env().map(|o| o.access) {
        Ok(vkxform::AccessPath::Auto) | Err(_) => vkxform::access_rule(d),
        Ok(a) => a,
    }
}

/// Runs `vkxform info`.
pub fn run(args: &InfoArgs) -> CliResult {
    if let Some(model) = &args.model {
        return crate::model_info::run(model, args.json);
    }
    let options = crate::gpu_options(args.device.as_deref())?;
    let (devices, choice) = vkxform::enumerate_devices(&options)?;
    if args.json {
        let access: Vec<String> = devices.iter().map(|d| format!("{:?}", access(d))).collect();
        let value = serde_json::json!({
            "devices": devices,
            "access": access,
            "chosen": choice.as_ref().ok().map(|c| c.chosen),
            "reasons": choice.as_ref().ok().map(|c| c.reasons.clone()),
            "error": choice.as_ref().err().map(|e| e.to_string()),
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!("{} Vulkan device(s):", devices.len());
        for (i, d) in devices.iter().enumerate() {
            let reason = choice
                .as_ref()
                .map(|c| c.reasons[i].clone())
                .unwrap_or_else(|_| "not usable".into());
            print_device(d, &reason);
        }
    }
    choice?;
    Ok(())
}
