//! `vkxform info`: the real binary, run as a user runs it.

use std::process::{Command, Output};

fn info(args: &[&str], no_driver: bool) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vkxform"));
    cmd.arg("info").args(args).env("VKXFORM_VALIDATION", "1");
    if no_driver {
        cmd.env("VK_DRIVER_FILES", "/nonexistent.json")
            .env("VK_ICD_FILENAMES", "/nonexistent.json");
    }
    cmd.output().expect("run vkxform info")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The names of the devices the library sees (the same loader and drivers as the binary).
fn device_names() -> Vec<String> {
    let (devices, _) = vkxform::enumerate_devices(&vkxform::GpuOptions::default()).expect("a Vulkan driver");
    assert!(!devices.is_empty(), "no Vulkan device for the tests");
    devices.into_iter().map(|d| d.name).collect()
}

#[test]
fn info_lists_every_device() {
    let out = info(&[], false);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "stdout:\n{stdout}\nstderr:\n{stderr}");
    for name in device_names() {
        assert!(stdout.contains(&name), "no `{name}` in:\n{stdout}");
    }
    assert!(stdout.contains("Vulkan device(s)"), "{stdout}");
}

#[test]
fn info_json_has_devices_and_chosen() {
    let out = info(&["--json"], false);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("info --json is JSON");
    let devices = v["devices"].as_array().expect("`devices` array");
    assert!(!devices.is_empty(), "{stdout}");
    let chosen = v["chosen"].as_u64().expect("`chosen` index");
    assert!((chosen as usize) < devices.len(), "{stdout}");
    let names: Vec<&str> = devices.iter().map(|d| d["name"].as_str().unwrap_or("")).collect();
    assert_eq!(names, device_names(), "{stdout}");
}

#[test]
fn malformed_environment_exits_2_naming_the_variable() {
    for (var, value) in [
        ("VKXFORM_MEMORY_BUDGET", "bogus"),
        ("VKXFORM_MEMORY_BUDGET", "16E"),
        ("VKXFORM_MEMORY_BUDGET", "-1"),
        ("VKXFORM_TIMEOUT_MS", "abc"),
        ("VKXFORM_ZERO_COPY", "banana"),
        ("VKXFORM_VALIDATION", "maybe"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_vkxform"))
            .arg("info")
            .env(var, value)
            .output()
            .expect("run vkxform info");
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{var}={value}: {stderr}");
        assert!(
            stderr.contains(var) && stderr.contains(value),
            "{var}={value}: {stderr}"
        );
    }
}

#[test]
fn info_without_driver_exits_2_with_install_hint() {
    let out = info(&[], true);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{stderr}");
    assert!(stderr.contains("mesa-vulkan-drivers"), "{stderr}");
    assert!(stderr.starts_with("vkxform: "), "{stderr}");
}
