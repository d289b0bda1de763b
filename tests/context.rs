//! Creating contexts: device selectors, options from the environment, reported properties.
mod common;

use common::*;
use vkxform::{parse_size, DeviceSelector, Error, GpuOptions};

#[test]
fn explicit_selectors_pick_the_named_device() {
    let Some(gpu) = gpu() else { return };
    let info = gpu.device_info().clone();
    assert!(info.usable);
    assert!(info.max_storage_buffer_range > 0 && info.max_workgroup_count > 0);
    let by_index = gpu_with(GpuOptions {
        device: Some(DeviceSelector::Index(info.index)),
        ..test_options()
    })
    .unwrap();
    assert_eq!(by_index.device_info().name, info.name);
    let part = info.name.chars().take(4).collect::<String>().to_uppercase();
    let by_name = gpu_with(GpuOptions {
        device: Some(DeviceSelector::parse(&part)),
        ..test_options()
    })
    .unwrap();
    assert_eq!(by_name.device_info().name, info.name);
    assert!(by_name.choice().reasons[by_name.choice().chosen].contains("selector"));
    let err = vkxform::Gpu::with_options(GpuOptions {
        device: Some(DeviceSelector::Name("no such device anywhere".into())),
        ..GpuOptions::default()
    })
    .unwrap_err();
    assert!(matches!(err, Error::NoDevice { .. }), "{err}");
    assert!(err.to_string().contains(&info.name), "{err}");
    assert_no_validation_errors(gpu);
}

#[test]
fn options_parse_sizes_and_reject_zero_local_size() {
    assert_eq!(parse_size("1048576"), Some(1 << 20));
    assert_eq!(parse_size("64K"), Some(64 << 10));
    assert_eq!(parse_size(" 256m "), Some(256 << 20));
    assert_eq!(parse_size("2G"), Some(2 << 30));
    assert_eq!(parse_size("lots"), None);
    assert_eq!(DeviceSelector::parse("1"), DeviceSelector::Index(1));
    assert_eq!(DeviceSelector::parse("llvm"), DeviceSelector::Name("llvm".into()));
    let err = vkxform::Gpu::with_options(GpuOptions {
        local_size: 0,
        ..GpuOptions::default()
    })
    .unwrap_err();
    assert!(matches!(err, Error::InvalidInput { ref argument, .. } if argument == "local_size"));
}

#[test]
fn enumerate_lists_the_chosen_device() {
    let Some(gpu) = gpu() else { return };
    let (devices, choice) = vkxform::enumerate_devices(&GpuOptions::default()).unwrap();
    let choice = choice.unwrap();
    assert_eq!(devices.len(), choice.reasons.len());
    assert_eq!(devices[choice.chosen].name, gpu.device_info().name);
}

#[test]
fn local_size_and_timeout_are_checked_against_the_device() {
    if gpu().is_none() {
        return;
    }
    let err = vkxform::Gpu::with_options(GpuOptions {
        local_size: 1 << 20,
        ..test_options()
    })
    .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "local_size"),
        "{err}"
    );
    assert!(err.to_string().contains("maxComputeWorkGroup"), "{err}");
    let err = vkxform::Gpu::with_options(GpuOptions {
        timeout: std::time::Duration::ZERO,
        ..test_options()
    })
    .unwrap_err();
    assert!(
        matches!(&err, Error::InvalidInput { argument, .. } if argument == "timeout"),
        "{err}"
    );
}

#[test]
fn normals_under_very_large_and_small_scales() {
    let Some(gpu) = gpu() else { return };
    for s in [1e13f32, 1e-16] {
        let m = glam::Mat4::from_scale(glam::Vec3::splat(s));
        let n = gpu.transform_normals(&m, &[glam::Vec3::X]).unwrap();
        assert!(
            (n[0].normalize() - glam::Vec3::X).length() < 1e-6,
            "scale {s}: {}",
            n[0]
        );
    }
}
