//! `vkxform.gltf.load`'s native part: a glTF character as vkxform's types and numpy arrays.

use crate::anim::{PySkeleton, PySkin, PySkinnedMesh};
use crate::clip::PyClip;
use crate::errors::{file_error, guard};
use crate::trs::trs_arrays;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use vkxform::gltf::{LoadError, LoadOptions, Model};

/// Loads `path` (`.glb` or `.gltf`) into a dict of the model's parts: `skeleton` (with the
/// nodes' names), `rest` (translations, rotations, scales), `nodes` (the glTF node of each
/// joint), `skin`, `mesh` (all mesh instances merged), `clips`, `ignored` and `summary`.
#[pyfunction]
#[pyo3(signature = (path, ignore_unsupported=false))]
pub fn load_gltf<'py>(
    py: Python<'py>,
    path: PathBuf,
    ignore_unsupported: bool,
) -> PyResult<Bound<'py, PyDict>> {
    guard(py, || {
        let opts = LoadOptions { ignore_unsupported };
        let model =
            crate::fork::detach(py, || Model::open_with(&path, opts)).map_err(|e| load_error(py, e))?;
        let s = model.skeleton();
        let names: Vec<Option<String>> = (0..s.len())
            .map(|j| model.joint_name(j).map(str::to_string))
            .collect();
        let skeleton = Bound::new(py, PySkeleton::wrap(s.clone(), Some(names)))?;
        let skin = PySkin::wrap(model.skin().clone(), skeleton.clone().unbind());
        let mesh = PySkinnedMesh::wrap(model.mesh().clone(), model.skin().len());
        let d = PyDict::new(py);
        d.set_item("path", model.path().to_path_buf())?;
        d.set_item("skeleton", &skeleton)?;
        d.set_item("rest", trs_arrays(py, model.rest())?)?;
        let nodes: Vec<u64> = (0..s.len()).map(|j| model.node(j).unwrap_or(0) as u64).collect();
        d.set_item("nodes", PyArray1::from_vec(py, nodes))?;
        d.set_item("skin", Bound::new(py, skin)?)?;
        d.set_item("mesh", Bound::new(py, mesh)?)?;
        let clips: Vec<Bound<'_, PyClip>> = model
            .clips()
            .iter()
            .map(|c| {
                Bound::new(
                    py,
                    PyClip {
                        inner: Arc::new(c.clone()),
                    },
                )
            })
            .collect::<PyResult<_>>()?;
        d.set_item("clips", clips)?;
        d.set_item("ignored", model.ignored().to_vec())?;
        let m = model.summary();
        let summary = PyDict::new(py);
        summary.set_item("nodes", m.nodes)?;
        summary.set_item("meshes", m.meshes)?;
        summary.set_item("primitives", m.primitives)?;
        summary.set_item("skins", m.skins)?;
        summary.set_item("joints", m.joints)?;
        summary.set_item("skinned_vertices", m.skinned_vertices)?;
        summary.set_item("rigid_vertices", m.rigid_vertices)?;
        d.set_item("summary", summary)?;
        Ok(d)
    })
}

/// A load error as the Python exception for it.
fn load_error(py: Python<'_>, e: LoadError) -> PyErr {
    let message = e.to_string();
    match e {
        LoadError::Io { path, source, .. } => file_error(py, "io", message, &path, Some(source.kind())),
        LoadError::Unsupported { path, .. } => file_error(py, "unsupported", message, &path, None),
        LoadError::Malformed { path, .. } | LoadError::Invalid { path, .. } => {
            file_error(py, "format", message, &path, None)
        }
        other => file_error(py, "format", other.to_string(), std::path::Path::new(""), None),
    }
}
