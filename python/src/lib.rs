//! The native module of the `vkxform` Python package (`vkxform._vkxform`): numpy arrays in,
//! numpy arrays out, on any Vulkan device. The Python-facing documentation is in
//! `python/vkxform/__init__.py` and the stubs beside it.

mod arrays;
mod errors;
mod gpu;
mod resident;
mod tracks;

use pyo3::prelude::*;

/// The native part of vkxform.
#[pymodule]
fn _vkxform(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<gpu::PyGpu>()?;
    m.add_class::<resident::GpuArray>()?;
    m.add_class::<resident::GpuTracks>()?;
    m.add_class::<tracks::PyRotationTracks>()?;
    m.add_class::<tracks::PyVec3Tracks>()?;
    m.add_class::<tracks::PyTransformTracks>()?;
    m.add_class::<arrays::ResultMemory>()?;
    m.add_function(wrap_pyfunction!(gpu::devices, m)?)?;
    m.add("INSTALL_HINT", vkxform::INSTALL_HINT)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
