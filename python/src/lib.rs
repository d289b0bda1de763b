//! The native module of the `vkxform` Python package (`vkxform._vkxform`): numpy arrays in,
//! numpy arrays out, on any Vulkan device. The Python-facing documentation is in
//! `python/vkxform/__init__.py` and the stubs beside it.
//!
//! One table ([`table`]) declares every operation; one dispatcher ([`dispatch`], with the
//! precision rule in [`ops`]) runs them all, through converters per element type
//! ([`kinds`], [`input`], [`output`]) and per parameter type ([`params`]). The Python side
//! writes the `Gpu` methods, their docstrings and the stubs from the table.

mod anim;
mod call;
mod clip;
mod device;
mod dispatch;
mod errors;
mod fork;
mod gltf;
mod gpu;
mod input;
mod io;
mod kinds;
mod multi;
mod ops;
mod options;
mod output;
mod params;
mod resident;
mod shapes;
mod table;
mod tracks;
mod trs;

use pyo3::prelude::*;

/// The native part of vkxform.
#[pymodule]
fn _vkxform(m: &Bound<'_, PyModule>) -> PyResult<()> {
    fork::init();
    m.add_class::<gpu::PyGpu>()?;
    m.add_class::<resident::GpuArray>()?;
    m.add_class::<resident::PyGpuTracks>()?;
    m.add_class::<resident::PyGpuSkin>()?;
    m.add_class::<resident::PyGpuClip>()?;
    m.add_class::<tracks::PyRotationTracks>()?;
    m.add_class::<tracks::PyVec3Tracks>()?;
    m.add_class::<tracks::PyTransformTracks>()?;
    m.add_class::<anim::PySkeleton>()?;
    m.add_class::<anim::PySkin>()?;
    m.add_class::<anim::PySkinnedMesh>()?;
    m.add_class::<clip::PyClip>()?;
    m.add_class::<output::ResultMemory>()?;
    m.add_function(wrap_pyfunction!(options::devices, m)?)?;
    m.add_function(wrap_pyfunction!(ops::table, m)?)?;
    m.add_function(wrap_pyfunction!(ops::registry, m)?)?;
    m.add_function(wrap_pyfunction!(gltf::load_gltf, m)?)?;
    io::register(m)?;
    m.add("INSTALL_HINT", vkxform::INSTALL_HINT)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
