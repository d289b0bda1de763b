//! `vkxform.Gpu`'s native part: the device, its counters, device arrays and uploads, and
//! `_call`, through which every operation method (written from the table by
//! `vkxform/_methods.py`) runs.

use crate::anim::{PySkeleton, PySkin, PySkinnedMesh};
use crate::clip::PyClip;
use crate::errors::{guard, invalid, IntoPy};
use crate::fork::{ForkSafe, Owner};
use crate::input::{host_arg, np, Counters};
use crate::kinds::{checked_bytes, checked_count, shape_text, Kind};
use crate::ops;
use crate::options::{device_dict, options};
use crate::resident::{upload_raw, zeroed_kind, GpuArray, PyGpuClip, PyGpuSkin, PyGpuTracks};
use crate::tracks::{PyRotationTracks, PyTransformTracks};
use numpy::{PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use vkxform::Gpu;

/// A Vulkan device ready to transform numpy arrays (see the module docs for the conventions).
#[pyclass(frozen, subclass, module = "vkxform", name = "_Gpu")]
pub struct PyGpu {
    /// The device.
    pub gpu: ForkSafe<Arc<Gpu>>,
    /// The default of every call's `strict=`.
    pub strict: bool,
    /// Arrays borrowed and converted by calls.
    pub counters: Counters,
}

impl PyGpu {
    /// Fails in a process forked from the one that made this `Gpu`.
    pub fn check(&self, py: Python<'_>) -> PyResult<()> {
        self.gpu.owner().check(py, "Gpu")
    }

    /// The owning process.
    pub fn owner(&self) -> Owner {
        self.gpu.owner()
    }
}

/// The kind `a` holds: ``(..., 3)`` vec3, ``(..., 4)`` quat, 1-D f32 (integers: u32).
fn infer_kind(py: Python<'_>, a: &Bound<'_, PyAny>) -> PyResult<Kind> {
    if crate::input::is_rotation(a) {
        return Ok(Kind::Quat);
    }
    let arr = match a.cast::<PyUntypedArray>() {
        Ok(x) => x.clone(),
        Err(_) => np(py)?
            .call_method1("asarray", (a,))?
            .cast_into::<PyUntypedArray>()?,
    };
    let shape = arr.shape();
    Ok(match shape {
        [_] | [] => {
            if matches!(arr.dtype().kind(), b'i' | b'u') {
                Kind::U32
            } else {
                Kind::F32
            }
        }
        [.., 3] => Kind::Vec3,
        [.., 4] => Kind::Quat,
        _ => {
            return Err(invalid(
                py,
                "a",
                None,
                format!(
                    "cannot tell the kind of shape {}: pass kind= (vec3, quat, f32, u32, mat4, mat3, vec4, vec3a)",
                    shape_text(shape)
                ),
            ))
        }
    })
}

/// A device kind by name.
fn parse_kind(py: Python<'_>, k: &str) -> PyResult<Kind> {
    match Kind::from_short(k) {
        Some(kind)
            if kind.scalar() != crate::kinds::Scalar::F64 && !matches!(kind, Kind::U8x4 | Kind::U16x4) =>
        {
            Ok(kind)
        }
        _ => Err(invalid(
            py,
            "kind",
            None,
            format!("expected vec3, quat, f32, u32, mat4, mat3, vec4 or vec3a, got {k:?}"),
        )),
    }
}

#[pymethods]
impl PyGpu {
    /// Opens a Vulkan device (see ``vkxform.Gpu``).
    #[new]
    #[pyo3(signature = (device=None, validation=None, memory_budget=None, timeout=None, zero_copy=None, strict=false))]
    fn new(
        py: Python<'_>,
        device: Option<&Bound<'_, PyAny>>,
        validation: Option<bool>,
        memory_budget: Option<&Bound<'_, PyAny>>,
        timeout: Option<f64>,
        zero_copy: Option<bool>,
        strict: bool,
    ) -> PyResult<Self> {
        guard(py, || {
            let o = options(py, device, validation, memory_budget, timeout, zero_copy)?;
            let gpu = crate::fork::detach(py, || Gpu::with_options(o)).py(py)?;
            Ok(PyGpu {
                gpu: ForkSafe::new(Arc::new(gpu)),
                strict,
                counters: Counters::default(),
            })
        })
    }

    fn __repr__(&self) -> String {
        let d = self.gpu.device_info();
        format!("Gpu(device={:?}, type={:?})", d.name, d.device_type)
    }

    fn __reduce__(&self) -> PyResult<()> {
        Err(PyTypeError::new_err(
            "a Gpu holds a Vulkan device and cannot be pickled; create one in each process \
             (vkxform.ray.Transform does so in every worker)",
        ))
    }

    /// The device in use, as a dict (the fields of ``vkxform info --json``).
    #[getter]
    fn device<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        device_dict(py, self.gpu.device_info())
    }

    /// Whether large arrays are read and written in place (``VK_EXT_external_memory_host``).
    #[getter]
    fn zero_copy(&self) -> bool {
        self.gpu.uses_zero_copy()
    }

    /// Whether validation is on.
    #[getter]
    fn validation(&self) -> bool {
        self.gpu.validation_enabled()
    }

    /// The ``strict`` default of every call.
    #[getter]
    fn strict(&self) -> bool {
        self.strict
    }

    /// Counters: device memory (``current``, ``peak``, ``imported``: caller memory the device
    /// read or wrote in place, ``blocks``) and the arrays borrowed or converted by calls
    /// (``borrowed_arrays``, ``borrowed_bytes``, ``converted_arrays``, ``converted_bytes``).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let m = self.gpu.memory_stats();
        d.set_item("current", m.current)?;
        d.set_item("peak", m.peak)?;
        d.set_item("imported", m.imported)?;
        d.set_item("blocks", m.blocks)?;
        let c = &self.counters;
        d.set_item("borrowed_arrays", c.borrowed_arrays.load(Ordering::Relaxed))?;
        d.set_item("borrowed_bytes", c.borrowed_bytes.load(Ordering::Relaxed))?;
        d.set_item("converted_arrays", c.converted_arrays.load(Ordering::Relaxed))?;
        d.set_item("converted_bytes", c.converted_bytes.load(Ordering::Relaxed))?;
        Ok(d)
    }

    /// Validation errors collected so far (empty without validation), as strings.
    fn validation_errors(&self) -> Vec<String> {
        self.gpu
            .validation_errors()
            .iter()
            .map(|m| format!("{m:?}"))
            .collect()
    }

    /// A device array holding a copy of ``a`` (see ``vkxform.Gpu.array``).
    #[pyo3(signature = (a, kind=None))]
    fn array<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
        kind: Option<&str>,
    ) -> PyResult<Bound<'py, GpuArray>> {
        guard(py, || {
            self.check(py)?;
            let kind = match kind {
                Some(k) => parse_kind(py, k)?,
                None => infer_kind(py, a)?,
            };
            let h = host_arg(py, a, "a", kind, false, &Counters::default())?;
            let raw = h.raw();
            let gpu = &**self.gpu;
            // SAFETY: the `GpuArray` holds an `Arc` of the `Gpu` next to the buffer; `h` keeps
            // the slice alive.
            let b = crate::fork::detach(py, || unsafe { upload_raw(gpu, raw) }.expect("device kinds only"))
                .py(py)?;
            Bound::new(py, GpuArray::new(b, h.lead.clone(), (*self.gpu).clone()))
        })
    }

    /// A zero-filled device array of ``count`` elements of ``kind`` (``count`` may be a shape
    /// of leading dimensions), e.g. for ``out=``.
    #[pyo3(signature = (count, kind="vec3"))]
    fn zeros<'py>(
        &self,
        py: Python<'py>,
        count: &Bound<'py, PyAny>,
        kind: &str,
    ) -> PyResult<Bound<'py, GpuArray>> {
        guard(py, || {
            self.check(py)?;
            let kind = parse_kind(py, kind)?;
            let lead: Vec<usize> = match count.extract::<usize>() {
                Ok(n) => vec![n],
                Err(_) => count.extract().map_err(|_| {
                    invalid(
                        py,
                        "count",
                        None,
                        "expected a non-negative integer or a shape of them",
                    )
                })?,
            };
            let too_big = || {
                invalid(
                    py,
                    "count",
                    None,
                    format!(
                        "shape {} holds more elements than this machine can address",
                        shape_text(&lead)
                    ),
                )
            };
            let n = checked_count(&lead).ok_or_else(too_big)?;
            checked_bytes(n, kind).ok_or_else(too_big)?;
            let gpu = &**self.gpu;
            // SAFETY: as in `array`.
            let b = crate::fork::detach(py, || {
                unsafe { zeroed_kind(gpu, kind, n) }.expect("device kinds only")
            })
            .py(py)?;
            Bound::new(py, GpuArray::new(b, lead, (*self.gpu).clone()))
        })
    }

    /// Uploads ``RotationTracks`` or ``TransformTracks`` once; the ``GpuTracks`` returned is
    /// sampled by ``sample_tracks`` (and, for transform tracks, ``sample_poses``) without
    /// copying the keys again.
    fn upload_tracks<'py>(
        &self,
        py: Python<'py>,
        tracks: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyGpuTracks>> {
        guard(py, || {
            self.check(py)?;
            let gpu = &**self.gpu;
            let t = if let Ok(r) = tracks.cast::<PyRotationTracks>() {
                let r = r.get().inner.clone();
                crate::fork::detach(py, || gpu.upload_tracks(&r)).py(py)?
            } else if let Ok(t) = tracks.cast::<PyTransformTracks>() {
                let t = t.get().inner.clone();
                crate::fork::detach(py, || gpu.upload_transform_tracks(&t)).py(py)?
            } else {
                return Err(invalid(
                    py,
                    "tracks",
                    None,
                    "expected RotationTracks or TransformTracks",
                ));
            };
            // SAFETY: the `GpuTracks` holds an `Arc` of the `Gpu`, dropped after the tracks.
            let t = unsafe { std::mem::transmute::<vkxform::GpuTracks<'_>, vkxform::GpuTracks<'static>>(t) };
            Bound::new(
                py,
                PyGpuTracks {
                    tracks: ForkSafe::new(t),
                    gpu: ForkSafe::new((*self.gpu).clone()),
                },
            )
        })
    }

    /// Uploads a skeleton with its skin and mesh once, for ``skin_uploaded_points`` and clip
    /// evaluation; the mesh's influences are checked against the skin's joints.
    fn upload_skin<'py>(
        &self,
        py: Python<'py>,
        skeleton: PyRef<'py, PySkeleton>,
        skin: PyRef<'py, PySkin>,
        mesh: PyRef<'py, PySkinnedMesh>,
    ) -> PyResult<Bound<'py, PyGpuSkin>> {
        guard(py, || {
            self.check(py)?;
            let gpu = &**self.gpu;
            let (s, k, m) = (skeleton.inner.clone(), skin.inner.clone(), mesh.inner.clone());
            let u = crate::fork::detach(py, || gpu.upload_skin(&s, &k, &m)).py(py)?;
            // SAFETY: the `GpuSkin` holds an `Arc` of the `Gpu`, dropped after the skin.
            let u = unsafe { std::mem::transmute::<vkxform::GpuSkin<'_>, vkxform::GpuSkin<'static>>(u) };
            Bound::new(
                py,
                PyGpuSkin {
                    skin: ForkSafe::new(u),
                    gpu: ForkSafe::new((*self.gpu).clone()),
                },
            )
        })
    }

    /// Uploads a clip once (its tracks, tangents and interpolations), for ``evaluate_clip``.
    fn upload_clip<'py>(&self, py: Python<'py>, clip: PyRef<'py, PyClip>) -> PyResult<Bound<'py, PyGpuClip>> {
        guard(py, || {
            self.check(py)?;
            let gpu = &**self.gpu;
            let c = clip.inner.clone();
            let u = crate::fork::detach(py, || gpu.upload_clip(&c)).py(py)?;
            // SAFETY: the `GpuClip` holds an `Arc` of the `Gpu`, dropped after the clip.
            let u = unsafe { std::mem::transmute::<vkxform::GpuClip<'_>, vkxform::GpuClip<'static>>(u) };
            Bound::new(
                py,
                PyGpuClip {
                    clip: ForkSafe::new(u),
                    gpu: ForkSafe::new((*self.gpu).clone()),
                },
            )
        })
    }

    /// Runs table entry ``index`` with ``args`` in its declared order (the operation methods
    /// call this; see ``vkxform.OPERATIONS``).
    #[pyo3(signature = (index, args, out=None, strict=None, dtype=None, extra=None))]
    #[allow(clippy::too_many_arguments)]
    fn _call<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        args: &Bound<'py, PyTuple>,
        out: Option<Bound<'py, PyAny>>,
        strict: Option<bool>,
        dtype: Option<Bound<'py, PyAny>>,
        extra: Option<Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        guard(py, || {
            self.check(py)?;
            ops::call(self, py, index, args, out, strict, dtype, extra)
        })
    }
}
