//! `Gpu(...)`'s options and `vkxform.devices()`.

use crate::errors::{guard, invalid, IntoPy};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::time::Duration;
use vkxform::GpuOptions;

/// Builds `GpuOptions`: the environment's, with the arguments given replacing them.
pub fn options(
    py: Python<'_>,
    device: Option<&Bound<'_, PyAny>>,
    validation: Option<bool>,
    memory_budget: Option<&Bound<'_, PyAny>>,
    timeout: Option<f64>,
    zero_copy: Option<bool>,
) -> PyResult<GpuOptions> {
    let mut o = GpuOptions::from_env().py(py)?;
    if let Some(d) = device {
        let s = if let Ok(i) = d.extract::<usize>() {
            i.to_string()
        } else if let Ok(s) = d.extract::<String>() {
            s
        } else {
            return Err(invalid(
                py,
                "device",
                None,
                "expected an index, a name substring, 'uuid:...' or 'pci:...'",
            ));
        };
        o.device = Some(vkxform::DeviceSelector::try_parse(&s).py(py)?);
    }
    if let Some(v) = validation {
        o.validation = v;
    }
    if let Some(b) = memory_budget {
        o.memory_budget = if let Ok(n) = b.extract::<u64>() {
            n
        } else if let Ok(s) = b.extract::<String>() {
            vkxform::parse_size(&s).ok_or_else(|| {
                invalid(
                    py,
                    "memory_budget",
                    None,
                    format!("`{s}` is not a size such as 268435456 or '256M'"),
                )
            })?
        } else {
            return Err(invalid(
                py,
                "memory_budget",
                None,
                "expected bytes (int) or a size such as '256M'",
            ));
        };
        if o.memory_budget == 0 {
            return Err(invalid(py, "memory_budget", None, "must be positive"));
        }
    }
    if let Some(t) = timeout {
        o.timeout = timeout_arg(py, t)?;
    }
    if let Some(z) = zero_copy {
        o.zero_copy = z;
    }
    Ok(o)
}

/// A timeout in seconds: positive; `inf` (or more than a `Duration` holds) waits without limit.
pub fn timeout_arg(py: Python<'_>, t: f64) -> PyResult<Duration> {
    if t.is_nan() || t <= 0.0 {
        return Err(invalid(
            py,
            "timeout",
            None,
            format!("expected a positive number of seconds (or inf), got {t}"),
        ));
    }
    Ok(Duration::try_from_secs_f64(t).unwrap_or(Duration::MAX))
}

/// A device description as a dict (the fields of `vkxform info --json`).
pub fn device_dict<'py>(py: Python<'py>, d: &vkxform::DeviceInfo) -> PyResult<Bound<'py, PyAny>> {
    let json =
        serde_json::to_string(d).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let v = py.import("json")?.call_method1("loads", (json,))?;
    if let Some(p) = d.pci {
        v.set_item("pci", p.to_string())?;
    }
    Ok(v)
}

/// ``vkxform.devices(device=None)``: every Vulkan device as ``vkxform info`` lists it, each
/// with ``chosen`` and ``reason`` (for the selector given, or ``VKXFORM_DEVICE``).
#[pyfunction]
#[pyo3(signature = (device=None))]
pub fn devices<'py>(py: Python<'py>, device: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyList>> {
    guard(py, || {
        let o = options(py, device, Some(false), None, None, None)?;
        let (devs, choice) = crate::fork::detach(py, || vkxform::enumerate_devices(&o)).py(py)?;
        let list = PyList::empty(py);
        for (i, d) in devs.iter().enumerate() {
            let v = device_dict(py, d)?;
            let (chosen, reason) = match &choice {
                Ok(c) => (c.chosen == i, c.reasons[i].clone()),
                Err(e) => (false, format!("not usable: {e}")),
            };
            v.set_item("chosen", chosen)?;
            v.set_item("reason", reason)?;
            list.append(v)?;
        }
        Ok(list)
    })
}
