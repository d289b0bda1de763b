//! Options from the environment: malformed values are errors naming the variable and the
//! value, never ignored. Its own test binary, so setting variables affects no other test.

use vkxform::{Error, GpuOptions};

#[test]
fn malformed_variables_are_errors_naming_them() {
    let cases = [
        ("VKXFORM_MEMORY_BUDGET", "bogus"),
        ("VKXFORM_MEMORY_BUDGET", "16E"),
        ("VKXFORM_MEMORY_BUDGET", "-1"),
        ("VKXFORM_MEMORY_BUDGET", "0"),
        ("VKXFORM_MEMORY_BUDGET", "99999999999999G"),
        ("VKXFORM_TIMEOUT_MS", "abc"),
        ("VKXFORM_TIMEOUT_MS", "0"),
        ("VKXFORM_ZERO_COPY", "banana"),
        ("VKXFORM_VALIDATION", "maybe"),
    ];
    for (var, value) in cases {
        std::env::set_var(var, value);
        let err = GpuOptions::from_env().unwrap_err();
        let from_new = vkxform::Gpu::new().map(drop).unwrap_err();
        std::env::remove_var(var);
        assert!(
            matches!(&err, Error::InvalidInput { argument, .. } if argument == var),
            "{var}={value}: {err}"
        );
        assert!(err.to_string().contains(value), "{var}={value}: {err}");
        assert_eq!(
            from_new.to_string(),
            err.to_string(),
            "Gpu::new with {var}={value}"
        );
    }
    for (var, value, check) in [
        ("VKXFORM_MEMORY_BUDGET", " 64M ", 64u64 << 20),
        ("VKXFORM_TIMEOUT_MS", "250", 250),
        ("VKXFORM_ZERO_COPY", "off", 0),
        ("VKXFORM_VALIDATION", "YES", 1),
    ] {
        std::env::set_var(var, value);
        let o = GpuOptions::from_env().unwrap();
        std::env::remove_var(var);
        let got = match var {
            "VKXFORM_MEMORY_BUDGET" => o.memory_budget,
            "VKXFORM_TIMEOUT_MS" => o.timeout.as_millis() as u64,
            "VKXFORM_ZERO_COPY" => u64::from(o.zero_copy),
            _ => u64::from(o.validation),
        };
        assert_eq!(got, check, "{var}={value}");
    }
}
