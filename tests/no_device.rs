//! With no Vulkan driver, `Gpu::new` fails with `Error::NoDevice` and says how to install one.
//! Its own test binary, so pointing the loader at no driver affects no other test.

#[test]
fn no_driver_gives_install_hint() {
    // The loader reads these when it enumerates drivers; a path with no ICD means no driver.
    std::env::set_var("VK_DRIVER_FILES", "/nonexistent/vkxform-no-icd.json");
    std::env::set_var("VK_ICD_FILENAMES", "/nonexistent/vkxform-no-icd.json");
    std::env::remove_var("VKXFORM_DEVICE");
    let err = vkxform::Gpu::new().expect_err("no driver, so no device");
    assert!(matches!(err, vkxform::Error::NoDevice { .. }), "{err}");
    let text = err.to_string();
    assert!(text.contains("mesa-vulkan-drivers"), "{text}");
}
