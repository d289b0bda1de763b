//! `vkxform.Gpu`: every operation of the library, numpy-shaped, with the GIL released while the
//! device works.

use crate::arrays::{
    self, assign, full, host_arg, is_scalar, out_array, wrap_vec, Counters, HostArg, Kind, OutArray, RawSlice,
};
use crate::errors::{invalid, IntoPy};
use crate::resident::{Buf, Elem, GpuArray, GpuTracks};
use crate::tracks::{sample_options, PyRotationTracks, PyTransformTracks};
use numpy::{PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;
use vkxform::glam::{Mat3, Mat4, Quat, Vec3};
use vkxform::{Gpu, GpuBuffer, GpuOptions};

/// A Vulkan device ready to transform numpy arrays (see the module docs for the conventions).
#[pyclass(frozen, module = "vkxform", name = "Gpu")]
pub struct PyGpu {
    pub gpu: Arc<Gpu>,
    strict: bool,
    counters: Counters,
}

/// One stream argument as given.
struct In<'a, 'py> {
    name: &'static str,
    obj: &'a Bound<'py, PyAny>,
    kind: Kind,
    /// A plain number stands for a stream of it (as long as the first argument).
    scalar_ok: bool,
}

fn arg<'a, 'py>(name: &'static str, obj: &'a Bound<'py, PyAny>, kind: Kind) -> In<'a, 'py> {
    In {
        name,
        obj,
        kind,
        scalar_ok: false,
    }
}

/// A stream argument after reading: on the host, or a device array.
enum Arg<'py> {
    Host(HostArg<'py>),
    Dev(Py<GpuArray>),
}

/// The host streams of a call, by position, typed on access.
pub struct Slices(Vec<RawSlice>);

impl Slices {
    /// Stream `i` as `T`.
    fn get<T: Elem>(&self, i: usize) -> &[T] {
        let s = self.0[i];
        assert_eq!(s.kind, T::KIND, "stream {i} is read as another kind");
        // SAFETY: the kind matches `T`; `run` keeps the memory alive and unchanged in size
        // for as long as `Slices` exists.
        unsafe { s.get::<T>() }
    }
}

/// The device streams of a call, by position, typed on access.
pub struct Bufs<'a>(Vec<&'a Buf>);

impl Bufs<'_> {
    /// Stream `i` as a buffer of `T`.
    fn get<T: Elem>(&self, i: usize) -> &GpuBuffer<'static, T> {
        T::buf(self.0[i]).expect("stream kinds are checked before the call")
    }
}

/// The destination of a device call as a buffer of `O`.
fn dst<O: Elem>(b: &mut Buf) -> &mut GpuBuffer<'static, O> {
    O::buf_mut(b).expect("the output's kind is checked before the call")
}

enum Guard<'a> {
    Read(std::sync::RwLockReadGuard<'a, Buf>),
    Write(std::sync::RwLockWriteGuard<'a, Buf>),
}

fn shape_text(s: &[usize]) -> String {
    match s {
        [one] => format!("({one},)"),
        s => format!(
            "({})",
            s.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// One 4x4 matrix used as `M @ p` (a (4, 4), (3, 4) or (3, 3) array, or a `Rotation`), as glam's
/// column-major `Mat4`.
fn mat4_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Mat4> {
    let obj = if arrays::is_rotation(obj) && obj.hasattr("as_matrix")? {
        obj.call_method0("as_matrix")?
    } else {
        obj.clone()
    };
    let np = arrays::np(py)?;
    let a = np
        .call_method1("asarray", (obj, np.getattr("float64")?))
        .map_err(|e| invalid(py, name, None, format!("expected a (4, 4) matrix ({e})")))?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    let rows: Vec<Vec<f64>> = match shape.as_slice() {
        [4, 4] | [3, 4] | [3, 3] | [1, 4, 4] | [1, 3, 3] => a
            .call_method1("reshape", ((shape[shape.len() - 2], shape[shape.len() - 1]),))?
            .extract()?,
        _ => {
            return Err(invalid(
                py,
                name,
                None,
                format!(
                "expected one (4, 4) matrix used as `M @ p` (or (3, 4), (3, 3), a Rotation), got shape {}",
                shape_text(&shape)
            ),
            ))
        }
    };
    let mut m = [[0.0f32; 4]; 4];
    m[3][3] = 1.0;
    for (i, r) in rows.iter().enumerate() {
        for (j, v) in r.iter().enumerate() {
            m[i][j] = *v as f32;
        }
    }
    // numpy's rows are glam's rows: column j of glam is (m[0][j], m[1][j], m[2][j], m[3][j]).
    Ok(Mat4::from_cols_array_2d(&m).transpose())
}

/// One quaternion (x, y, z, w), from a (4,) array or a single `Rotation`.
fn quat_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, each: &str) -> PyResult<Quat> {
    let obj = if arrays::is_rotation(obj) {
        obj.call_method0("as_quat")?
    } else {
        obj.clone()
    };
    let np = arrays::np(py)?;
    let a = np
        .call_method1("asarray", (obj, np.getattr("float64")?))
        .map_err(|e| {
            invalid(
                py,
                name,
                None,
                format!("expected one quaternion (x, y, z, w) ({e})"),
            )
        })?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if !matches!(shape.as_slice(), [4] | [1, 4]) {
        return Err(invalid(
            py,
            name,
            None,
            format!("expected one quaternion (x, y, z, w) of shape (4,), got shape {}; for one per vector use {each}", shape_text(&shape)),
        ));
    }
    let v: Vec<f64> = a.call_method1("reshape", (4,))?.extract()?;
    Ok(Quat::from_xyzw(
        v[0] as f32,
        v[1] as f32,
        v[2] as f32,
        v[3] as f32,
    ))
}

/// Uploads a host stream into a temporary device buffer.
///
/// # Safety
/// As [`crate::resident::extend`]; the slice's memory must be alive.
unsafe fn upload_raw(gpu: &Gpu, s: RawSlice) -> vkxform::Result<Buf> {
    // SAFETY: as the caller vouched; the kind selects the type.
    unsafe {
        match s.kind {
            Kind::Vec3 => Buf::upload::<Vec3>(gpu, s.get()),
            Kind::Quat => Buf::upload::<Quat>(gpu, s.get()),
            Kind::F32 => Buf::upload::<f32>(gpu, s.get()),
            Kind::U32 => Buf::upload::<u32>(gpu, s.get()),
            Kind::Mat4 => Buf::upload::<Mat4>(gpu, s.get()),
            Kind::Mat3 => Buf::upload::<Mat3>(gpu, s.get()),
        }
    }
}

/// Runs `f` with the buffers of `arrays` locked (reads) and `out` locked (write), in address
/// order so that calls in several threads never wait on each other in a cycle.
fn with_locks<R>(
    arrays: &[&GpuArray],
    out: Option<&GpuArray>,
    f: impl FnOnce(Vec<&Buf>, Option<&mut Buf>) -> R,
) -> R {
    let mut order: Vec<(usize, &GpuArray, bool)> = arrays
        .iter()
        .map(|a| (*a as *const GpuArray as usize, *a, false))
        .collect();
    if let Some(o) = out {
        order.push((o as *const GpuArray as usize, o, true));
    }
    order.sort_by_key(|(addr, _, write)| (*addr, *write));
    order.dedup_by_key(|(addr, _, _)| *addr);
    let mut guards: Vec<(usize, Guard<'_>)> = order
        .iter()
        .map(|(addr, a, write)| {
            (
                *addr,
                if *write {
                    Guard::Write(a.write())
                } else {
                    Guard::Read(a.read())
                },
            )
        })
        .collect();
    let out_addr = out.map(|o| o as *const GpuArray as usize);
    let mut out_buf: Option<&mut Buf> = None;
    let mut reads: Vec<(usize, &Buf)> = Vec::new();
    for (addr, g) in guards.iter_mut() {
        match g {
            Guard::Read(r) => reads.push((*addr, &**r)),
            Guard::Write(w) if Some(*addr) == out_addr => out_buf = Some(&mut **w),
            Guard::Write(_) => unreachable!("only the output is written"),
        }
    }
    let ins: Vec<&Buf> = arrays
        .iter()
        .map(|a| {
            let addr = *a as *const GpuArray as usize;
            reads
                .iter()
                .find(|(r, _)| *r == addr)
                .expect("every input is locked")
                .1
        })
        .collect();
    f(ins, out_buf)
}

impl PyGpu {
    fn strict(&self, strict: Option<bool>) -> bool {
        strict.unwrap_or(self.strict)
    }

    /// A device array argument, checked to be of `kind` and of this `Gpu`.
    fn dev_arg(
        &self,
        py: Python<'_>,
        obj: &Bound<'_, PyAny>,
        name: &str,
        kind: Kind,
    ) -> PyResult<Option<Py<GpuArray>>> {
        let Ok(a) = obj.cast::<GpuArray>() else {
            return Ok(None);
        };
        let g = a.get();
        if !Arc::ptr_eq(&g.gpu, &self.gpu) {
            return Err(invalid(py, name, None, "this GpuArray belongs to another Gpu"));
        }
        if g.kind != kind {
            return Err(invalid(
                py,
                name,
                None,
                format!(
                    "expected a GpuArray of {} elements {}, got one of {} (Gpu.array takes kind=)",
                    kind.name(),
                    kind.shape_text(),
                    g.kind.name()
                ),
            ));
        }
        Ok(Some(a.clone().unbind()))
    }

    /// Reads every stream argument; returns them and the leading shape of the result.
    fn read_args<'py>(
        &self,
        py: Python<'py>,
        ins: &[In<'_, 'py>],
        strict: bool,
    ) -> PyResult<(Vec<Arg<'py>>, Vec<usize>)> {
        let mut args: Vec<Option<Arg<'py>>> = Vec::with_capacity(ins.len());
        let mut lead: Option<(Vec<usize>, &str)> = None;
        let mut scalars = Vec::new();
        for (k, i) in ins.iter().enumerate() {
            if i.scalar_ok && is_scalar(py, i.obj) {
                scalars.push(k);
                args.push(None);
                continue;
            }
            let a = match self.dev_arg(py, i.obj, i.name, i.kind)? {
                Some(d) => Arg::Dev(d),
                None => Arg::Host(host_arg(py, i.obj, i.name, i.kind, strict, &self.counters)?),
            };
            let l = match &a {
                Arg::Host(h) => h.lead.clone(),
                Arg::Dev(d) => d.get().lead.clone(),
            };
            match &lead {
                None => lead = Some((l, i.name)),
                Some((first, fname)) => {
                    let (n0, n1): (usize, usize) = (first.iter().product(), l.iter().product());
                    // Different counts are the library's to report (it names them as every
                    // form does); the same count in another shape is caught here.
                    if n0 == n1 && *first != l {
                        return Err(invalid(
                            py,
                            i.name,
                            None,
                            format!(
                                "has leading shape {} but `{fname}` has {}: one element each is paired",
                                shape_text(&l),
                                shape_text(first)
                            ),
                        ));
                    }
                }
            }
            args.push(Some(a));
        }
        let lead = lead.map(|(l, _)| l).unwrap_or_default();
        for k in scalars {
            let i = &ins[k];
            let filled = full(py, &lead, i.obj)?;
            args[k] = Some(Arg::Host(host_arg(
                py,
                &filled,
                i.name,
                i.kind,
                false,
                &Counters::default(),
            )?));
        }
        Ok((
            args.into_iter()
                .map(|a| a.expect("every argument is read"))
                .collect(),
            lead,
        ))
    }

    /// Runs one operation: host forms for host arrays, the `_buf` form when any stream (or
    /// `out`) is a device array.
    #[allow(clippy::too_many_arguments)]
    fn run<'py, O: Elem>(
        &self,
        py: Python<'py>,
        ins: &[In<'_, 'py>],
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
        host: impl Fn(&Gpu, &Slices) -> vkxform::Result<Vec<O>> + Sync,
        into: impl Fn(&Gpu, &Slices, &mut [O]) -> vkxform::Result<()> + Sync,
        buf: impl Fn(&Gpu, &Bufs<'_>, &mut GpuBuffer<'static, O>) -> vkxform::Result<()> + Sync,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (args, lead) = self.read_args(py, ins, self.strict(strict))?;
        let out_dev = match out {
            Some(o) => self.dev_arg(py, o, "out", O::KIND)?,
            None => None,
        };
        let any_dev = out_dev.is_some() || args.iter().any(|a| matches!(a, Arg::Dev(_)));
        let gpu = &*self.gpu;
        if !any_dev {
            let slices = Slices(
                args.iter()
                    .map(|a| match a {
                        Arg::Host(h) => h.raw(),
                        Arg::Dev(_) => unreachable!(),
                    })
                    .collect(),
            );
            let ranges: Vec<(usize, usize)> = args
                .iter()
                .filter_map(|a| match a {
                    Arg::Host(h) => h.range(),
                    Arg::Dev(_) => None,
                })
                .collect();
            let target = match out {
                None => None,
                Some(o) => Some(out_array(py, o, &lead, O::KIND, &ranges)?),
            };
            return match target {
                Some(OutArray::Direct(o, raw)) => {
                    py.detach(|| {
                        // SAFETY: `o` is alive and writeable, of the result's kind, and overlaps
                        // no input; nothing else in this call touches it.
                        let dst = unsafe { raw.get::<O>() };
                        into(gpu, &slices, dst)
                    })
                    .py(py)?;
                    Ok(o)
                }
                Some(OutArray::Assign(o)) => {
                    let v = py.detach(|| host(gpu, &slices)).py(py)?;
                    assign(&o, &wrap_vec(py, v, &lead, O::KIND)?)?;
                    Ok(o)
                }
                None => {
                    let v = py.detach(|| host(gpu, &slices)).py(py)?;
                    wrap_vec(py, v, &lead, O::KIND)
                }
            };
        }
        // Device path: host streams are uploaded for the call.
        if let Some(o) = &out_dev {
            let got = o.get().full_shape();
            let mut want = lead.clone();
            want.extend_from_slice(O::KIND.item_shape());
            if got != want {
                return Err(invalid(
                    py,
                    "out",
                    None,
                    format!(
                        "expected shape {} for this result, got {}",
                        shape_text(&want),
                        shape_text(&got)
                    ),
                ));
            }
        }
        enum Src<'a> {
            Host(RawSlice),
            Dev(&'a GpuArray),
        }
        let srcs: Vec<Src<'_>> = args
            .iter()
            .map(|a| match a {
                Arg::Host(h) => Src::Host(h.raw()),
                Arg::Dev(d) => Src::Dev(d.get()),
            })
            .collect();
        let out_ref: Option<&GpuArray> = out_dev.as_ref().map(|o| o.get());
        let n: usize = lead.iter().product();
        let result = py.detach(|| -> vkxform::Result<Option<Buf>> {
            let mut temps: Vec<Option<Buf>> = Vec::with_capacity(srcs.len());
            for s in &srcs {
                temps.push(match s {
                    // SAFETY: `self.gpu` outlives the temporary; `args` keeps the slice alive.
                    Src::Host(raw) => Some(unsafe { upload_raw(gpu, *raw)? }),
                    Src::Dev(_) => None,
                });
            }
            let devs: Vec<&GpuArray> = srcs
                .iter()
                .filter_map(|s| match s {
                    Src::Dev(d) => Some(*d),
                    Src::Host(_) => None,
                })
                .collect();
            let aliased = out_ref.is_some_and(|o| devs.iter().any(|d| std::ptr::eq(*d, o)));
            let call = |ins: Vec<&Buf>, dst_buf: &mut Buf| {
                let mut it = ins.into_iter();
                let bufs = Bufs(
                    temps
                        .iter()
                        .map(|t| match t {
                            Some(t) => t,
                            None => it.next().expect("one locked buffer per device stream"),
                        })
                        .collect(),
                );
                buf(gpu, &bufs, dst(dst_buf))
            };
            match out_ref {
                Some(o) if !aliased => {
                    with_locks(&devs, Some(o), |ins, d| call(ins, d.expect("out is locked")))?
                }
                Some(o) => {
                    // In place on a device array: into a temporary, then a device copy.
                    // SAFETY: `self.gpu` outlives the temporary.
                    let mut tmp = unsafe { Buf::zeroed::<O>(gpu, n)? };
                    with_locks(&devs, None, |ins, _| call(ins, &mut tmp))?;
                    let mut w = o.write();
                    dst::<O>(&mut w).copy_from(dst::<O>(&mut tmp))?;
                }
                None => {
                    // SAFETY: `self.gpu` outlives the buffer, which the new `GpuArray` holds
                    // next to an `Arc` of it.
                    let mut fresh = unsafe { Buf::zeroed::<O>(gpu, n)? };
                    with_locks(&devs, None, |ins, _| call(ins, &mut fresh))?;
                    return Ok(Some(fresh));
                }
            }
            Ok(None)
        });
        match result.py(py)? {
            Some(b) => Ok(Bound::new(
                py,
                GpuArray {
                    buf: std::sync::RwLock::new(b),
                    kind: O::KIND,
                    lead,
                    gpu: self.gpu.clone(),
                },
            )?
            .into_any()),
            None => Ok(out.expect("device output given").clone()),
        }
    }

    /// Runs an operation with no streamed input (sampling): `lead` is the result's leading shape.
    fn run_generate<'py, O: Elem>(
        &self,
        py: Python<'py>,
        lead: Vec<usize>,
        out: Option<&Bound<'py, PyAny>>,
        host: impl Fn(&Gpu) -> vkxform::Result<Vec<O>> + Sync,
        into: impl Fn(&Gpu, &mut [O]) -> vkxform::Result<()> + Sync,
        buf: impl Fn(&Gpu, &mut GpuBuffer<'static, O>) -> vkxform::Result<()> + Sync,
    ) -> PyResult<Bound<'py, PyAny>> {
        let gpu = &*self.gpu;
        if let Some(o) = out {
            if let Some(d) = self.dev_arg(py, o, "out", O::KIND)? {
                let a = d.get();
                let mut want = lead.clone();
                want.extend_from_slice(O::KIND.item_shape());
                if a.full_shape() != want {
                    return Err(invalid(
                        py,
                        "out",
                        None,
                        format!(
                            "expected shape {} for this result, got {}",
                            shape_text(&want),
                            shape_text(&a.full_shape())
                        ),
                    ));
                }
                py.detach(|| buf(gpu, dst(&mut a.write()))).py(py)?;
                return Ok(o.clone());
            }
            return match out_array(py, o, &lead, O::KIND, &[])? {
                OutArray::Direct(o, raw) => {
                    // SAFETY: `o` is alive and writeable, of the result's kind.
                    py.detach(|| into(gpu, unsafe { raw.get::<O>() })).py(py)?;
                    Ok(o)
                }
                OutArray::Assign(o) => {
                    let v = py.detach(|| host(gpu)).py(py)?;
                    assign(&o, &wrap_vec(py, v, &lead, O::KIND)?)?;
                    Ok(o)
                }
            };
        }
        let v = py.detach(|| host(gpu)).py(py)?;
        wrap_vec(py, v, &lead, O::KIND)
    }

    /// Sample times: host floats (a device array is read back: times are constant data).
    fn times_arg<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
        strict: Option<bool>,
    ) -> PyResult<HostArg<'py>> {
        let times = match self.dev_arg(py, times, "times", Kind::F32)? {
            Some(d) => GpuArray::numpy(d.bind(py))?,
            None => times.clone(),
        };
        host_arg(
            py,
            &times,
            "times",
            Kind::F32,
            self.strict(strict),
            &self.counters,
        )
    }
}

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
        if !(t.is_finite() && t > 0.0) {
            return Err(invalid(
                py,
                "timeout",
                None,
                format!("expected a positive number of seconds, got {t}"),
            ));
        }
        o.timeout = Duration::from_secs_f64(t);
    }
    if let Some(z) = zero_copy {
        o.zero_copy = z;
    }
    Ok(o)
}

/// A device description as a dict (the fields of `vkxform info --json`).
pub fn device_dict<'py>(py: Python<'py>, d: &vkxform::DeviceInfo) -> PyResult<Bound<'py, PyAny>> {
    let json =
        serde_json::to_string(d).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let mut v = py.import("json")?.call_method1("loads", (json,))?;
    if let Some(p) = d.pci {
        v.set_item("pci", p.to_string())?;
    }
    v = v.into_any();
    Ok(v)
}

#[pymethods]
impl PyGpu {
    /// Opens a Vulkan device.
    ///
    /// Arguments left as `None` come from the environment (`VKXFORM_DEVICE`,
    /// `VKXFORM_VALIDATION`, `VKXFORM_MEMORY_BUDGET`, `VKXFORM_TIMEOUT_MS`,
    /// `VKXFORM_ZERO_COPY`) or the defaults: the preferred device (discrete > integrated >
    /// virtual > CPU), no validation, 256 MiB of streaming memory, a 60 s limit on every wait,
    /// zero-copy on.
    ///
    /// device: an index, a name substring, ``"uuid:<32 hex digits>"`` or
    /// ``"pci:DOMAIN:BUS:DEVICE.FUNCTION"`` (see ``vkxform.devices()``).
    /// memory_budget: bytes, or a size such as ``"256M"``. timeout: seconds.
    /// strict: the default of every call's ``strict=`` (``True``: inputs that would be copied
    /// raise ``TypeError``).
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
        let o = options(py, device, validation, memory_budget, timeout, zero_copy)?;
        let gpu = py.detach(|| Gpu::with_options(o)).py(py)?;
        Ok(PyGpu {
            gpu: Arc::new(gpu),
            strict,
            counters: Counters::default(),
        })
    }

    fn __repr__(&self) -> String {
        let d = self.gpu.device_info();
        format!("Gpu(device={:?}, type={:?})", d.name, d.device_type)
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

    /// A device array holding a copy of ``a``. ``kind`` is inferred from the shape unless
    /// given: ``(..., 3)`` "vec3", ``(..., 4)`` "quat", 1-D "f32" (integers: "u32"); matrices
    /// need ``kind="mat4"`` or ``"mat3"`` (``(N, 4, 4)`` could be quaternions).
    #[pyo3(signature = (a, kind=None))]
    fn array<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
        kind: Option<&str>,
    ) -> PyResult<Bound<'py, GpuArray>> {
        let kind = match kind {
            Some(k) => parse_kind(py, k)?,
            None => infer_kind(py, a)?,
        };
        let h = host_arg(py, a, "a", kind, false, &Counters::default())?;
        let raw = h.raw();
        let gpu = &*self.gpu;
        // SAFETY: the `GpuArray` holds an `Arc` of the `Gpu` next to the buffer; `h` keeps the
        // slice alive.
        let b = py.detach(|| unsafe { upload_raw(gpu, raw) }).py(py)?;
        Bound::new(
            py,
            GpuArray {
                buf: std::sync::RwLock::new(b),
                kind,
                lead: h.lead.clone(),
                gpu: self.gpu.clone(),
            },
        )
    }

    /// A zero-filled device array of ``count`` elements of ``kind`` (``count`` may be a shape of
    /// leading dimensions), e.g. for ``out=``.
    #[pyo3(signature = (count, kind="vec3"))]
    fn zeros<'py>(
        &self,
        py: Python<'py>,
        count: &Bound<'py, PyAny>,
        kind: &str,
    ) -> PyResult<Bound<'py, GpuArray>> {
        let kind = parse_kind(py, kind)?;
        let lead: Vec<usize> = match count.extract::<usize>() {
            Ok(n) => vec![n],
            Err(_) => count.extract()?,
        };
        let n: usize = lead.iter().product();
        let gpu = &*self.gpu;
        // SAFETY: as in `array`.
        let b = py
            .detach(|| unsafe {
                match kind {
                    Kind::Vec3 => Buf::zeroed::<Vec3>(gpu, n),
                    Kind::Quat => Buf::zeroed::<Quat>(gpu, n),
                    Kind::F32 => Buf::zeroed::<f32>(gpu, n),
                    Kind::U32 => Buf::zeroed::<u32>(gpu, n),
                    Kind::Mat4 => Buf::zeroed::<Mat4>(gpu, n),
                    Kind::Mat3 => Buf::zeroed::<Mat3>(gpu, n),
                }
            })
            .py(py)?;
        Bound::new(
            py,
            GpuArray {
                buf: std::sync::RwLock::new(b),
                kind,
                lead,
                gpu: self.gpu.clone(),
            },
        )
    }

    /// Uploads ``RotationTracks`` or ``TransformTracks`` once; the ``GpuTracks`` returned is
    /// sampled by ``sample_tracks`` (and, for transform tracks, ``sample_poses``) without
    /// copying the keys again.
    fn upload_tracks<'py>(
        &self,
        py: Python<'py>,
        tracks: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, GpuTracks>> {
        let gpu = &*self.gpu;
        let t = if let Ok(r) = tracks.cast::<PyRotationTracks>() {
            let r = r.get().inner.clone();
            py.detach(|| gpu.upload_tracks(&r)).py(py)?
        } else if let Ok(t) = tracks.cast::<PyTransformTracks>() {
            let t = t.get().inner.clone();
            py.detach(|| gpu.upload_transform_tracks(&t)).py(py)?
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
            GpuTracks {
                tracks: t,
                gpu: self.gpu.clone(),
            },
        )
    }

    // ----- the affine family -----

    /// Points moved by one matrix: ``p' = M p`` with w = 1, i.e. ``points @ M[:3, :3].T + M[:3, 3]``.
    ///
    /// m: a (4, 4) array used as ``M @ p`` (translation in ``M[:3, 3]``, as Open3D and trimesh),
    /// or (3, 4), (3, 3), or a ``Rotation``; it must be affine (bottom row (0, 0, 0, 1)).
    /// points: ``(..., 3)``. Returns float32 of the same shape (or writes ``out``).
    #[pyo3(signature = (m, points, *, out=None, strict=None))]
    fn transform_points<'py>(
        &self,
        py: Python<'py>,
        m: &Bound<'py, PyAny>,
        points: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = mat4_arg(py, m, "m")?;
        self.run::<Vec3>(
            py,
            &[arg("points", points, Kind::Vec3)],
            out,
            strict,
            |g, s| g.transform_points(&m, s.get(0)),
            |g, s, o| g.transform_points_into(&m, s.get(0), o),
            |g, b, d| g.transform_points_buf(&m, b.get(0), d),
        )
    }

    /// Direction vectors moved by one matrix: ``v' = M v`` with w = 0 (no translation).
    #[pyo3(signature = (m, v, *, out=None, strict=None))]
    fn transform_vectors<'py>(
        &self,
        py: Python<'py>,
        m: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = mat4_arg(py, m, "m")?;
        self.run::<Vec3>(
            py,
            &[arg("v", v, Kind::Vec3)],
            out,
            strict,
            |g, s| g.transform_vectors(&m, s.get(0)),
            |g, s, o| g.transform_vectors_into(&m, s.get(0), o),
            |g, b, d| g.transform_vectors_buf(&m, b.get(0), d),
        )
    }

    /// Surface normals moved by the inverse transpose of M's upper 3x3 (not renormalised);
    /// a singular M is an error.
    #[pyo3(signature = (m, n, *, out=None, strict=None))]
    fn transform_normals<'py>(
        &self,
        py: Python<'py>,
        m: &Bound<'py, PyAny>,
        n: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = mat4_arg(py, m, "m")?;
        self.run::<Vec3>(
            py,
            &[arg("n", n, Kind::Vec3)],
            out,
            strict,
            |g, s| g.transform_normals(&m, s.get(0)),
            |g, s, o| g.transform_normals_into(&m, s.get(0), o),
            |g, b, d| g.transform_normals_buf(&m, b.get(0), d),
        )
    }

    /// Each point moved by its own matrix: ``p'_i = M_i p_i``. ms: ``(..., 4, 4)``, each used as
    /// ``M @ p`` (read in place when stored column-major per matrix, as results of
    /// ``quats_to_matrix`` and ``sample_poses`` are; C-ordered stacks are converted once).
    #[pyo3(signature = (ms, points, *, out=None, strict=None))]
    fn transform_points_each<'py>(
        &self,
        py: Python<'py>,
        ms: &Bound<'py, PyAny>,
        points: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Vec3>(
            py,
            &[arg("ms", ms, Kind::Mat4), arg("points", points, Kind::Vec3)],
            out,
            strict,
            |g, s| g.transform_points_each(s.get(0), s.get(1)),
            |g, s, o| g.transform_points_each_into(s.get(0), s.get(1), o),
            |g, b, d| g.transform_points_each_buf(b.get(0), b.get(1), d),
        )
    }

    // ----- the quaternion family -----

    /// Vectors rotated by one quaternion: ``v' = q v q^-1`` (= ``Rotation.from_quat(q).apply(v)``).
    /// q: (x, y, z, w), any non-zero length, or a single ``Rotation``.
    #[pyo3(signature = (q, v, *, out=None, strict=None))]
    fn rotate_vectors<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = quat_arg(py, q, "q", "rotate_vectors_each")?;
        self.run::<Vec3>(
            py,
            &[arg("v", v, Kind::Vec3)],
            out,
            strict,
            |g, s| g.rotate_vectors(q, s.get(0)),
            |g, s, o| g.rotate_vectors_into(q, s.get(0), o),
            |g, b, d| g.rotate_vectors_buf(q, b.get(0), d),
        )
    }

    /// Each vector rotated by its own quaternion (``Rotation.apply`` of a stack).
    /// qs: ``(..., 4)`` or a ``Rotation`` stack.
    #[pyo3(signature = (qs, v, *, out=None, strict=None))]
    fn rotate_vectors_each<'py>(
        &self,
        py: Python<'py>,
        qs: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Vec3>(
            py,
            &[arg("qs", qs, Kind::Quat), arg("v", v, Kind::Vec3)],
            out,
            strict,
            |g, s| g.rotate_vectors_each(s.get(0), s.get(1)),
            |g, s, o| g.rotate_vectors_each_into(s.get(0), s.get(1), o),
            |g, b, d| g.rotate_vectors_each_buf(b.get(0), b.get(1), d),
        )
    }

    /// Rigid transform per point: ``p'_i = q_i p_i q_i^-1 + t_i``.
    #[pyo3(signature = (rot, trans, p, *, out=None, strict=None))]
    #[allow(clippy::too_many_arguments)]
    fn transform_points_rigid_each<'py>(
        &self,
        py: Python<'py>,
        rot: &Bound<'py, PyAny>,
        trans: &Bound<'py, PyAny>,
        p: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Vec3>(
            py,
            &[
                arg("rot", rot, Kind::Quat),
                arg("trans", trans, Kind::Vec3),
                arg("p", p, Kind::Vec3),
            ],
            out,
            strict,
            |g, s| g.transform_points_rigid_each(s.get(0), s.get(1), s.get(2)),
            |g, s, o| g.transform_points_rigid_each_into(s.get(0), s.get(1), s.get(2), o),
            |g, b, d| g.transform_points_rigid_each_buf(b.get(0), b.get(1), b.get(2), d),
        )
    }

    /// Hamilton products ``a_i b_i``: rotation b_i first, then a_i (= scipy's ``Ra * Rb``).
    #[pyo3(signature = (a, b, *, out=None, strict=None))]
    fn quat_mul_each<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
        b: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Quat>(
            py,
            &[arg("a", a, Kind::Quat), arg("b", b, Kind::Quat)],
            out,
            strict,
            |g, s| g.quat_mul_each(s.get(0), s.get(1)),
            |g, s, o| g.quat_mul_each_into(s.get(0), s.get(1), o),
            |g, bf, d| g.quat_mul_each_buf(bf.get(0), bf.get(1), d),
        )
    }

    /// ``q_i / |q_i|``.
    #[pyo3(signature = (q, *, out=None, strict=None))]
    fn quat_normalize_each<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Quat>(
            py,
            &[arg("q", q, Kind::Quat)],
            out,
            strict,
            |g, s| g.quat_normalize_each(s.get(0)),
            |g, s, o| g.quat_normalize_each_into(s.get(0), o),
            |g, b, d| g.quat_normalize_each_buf(b.get(0), d),
        )
    }

    /// ``q_i^-1 = conj(q_i) / |q_i|^2`` (valid for non-unit q_i; = scipy's ``R.inv()``).
    #[pyo3(signature = (q, *, out=None, strict=None))]
    fn quat_inverse_each<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Quat>(
            py,
            &[arg("q", q, Kind::Quat)],
            out,
            strict,
            |g, s| g.quat_inverse_each(s.get(0)),
            |g, s, o| g.quat_inverse_each_into(s.get(0), o),
            |g, b, d| g.quat_inverse_each_buf(b.get(0), d),
        )
    }

    /// Quaternions from axes ``(..., 3)`` (normalised first) and angles ``(...)`` in radians
    /// (= ``Rotation.from_rotvec(unit_axis * angle)``). A scalar angle applies to every axis.
    #[pyo3(signature = (axes, angles, *, out=None, strict=None))]
    fn quats_from_axis_angle<'py>(
        &self,
        py: Python<'py>,
        axes: &Bound<'py, PyAny>,
        angles: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Quat>(
            py,
            &[
                arg("axes", axes, Kind::Vec3),
                In {
                    scalar_ok: true,
                    ..arg("angles", angles, Kind::F32)
                },
            ],
            out,
            strict,
            |g, s| g.quats_from_axis_angle(s.get(0), s.get(1)),
            |g, s, o| g.quats_from_axis_angle_into(s.get(0), s.get(1), o),
            |g, b, d| g.quats_from_axis_angle_buf(b.get(0), b.get(1), d),
        )
    }

    /// Rotation matrices of the normalised quaternions: ``(..., 3, 3)`` (= ``Rotation.as_matrix()``)
    /// or, with ``dim=4``, ``(..., 4, 4)`` homogeneous matrices. Returned column-major per matrix
    /// (values as ``M @ p`` expects; ``numpy.ascontiguousarray`` gives C order).
    #[pyo3(signature = (q, dim=3, *, out=None, strict=None))]
    fn quats_to_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        dim: usize,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        match dim {
            3 => self.run::<Mat3>(
                py,
                &[arg("q", q, Kind::Quat)],
                out,
                strict,
                |g, s| g.quats_to_mat3(s.get(0)),
                |g, s, o| g.quats_to_mat3_into(s.get(0), o),
                |g, b, d| g.quats_to_mat3_buf(b.get(0), d),
            ),
            4 => self.run::<Mat4>(
                py,
                &[arg("q", q, Kind::Quat)],
                out,
                strict,
                |g, s| g.quats_to_mat4(s.get(0)),
                |g, s, o| g.quats_to_mat4_into(s.get(0), o),
                |g, b, d| g.quats_to_mat4_buf(b.get(0), d),
            ),
            _ => Err(invalid(py, "dim", None, format!("expected 3 or 4, got {dim}"))),
        }
    }

    // ----- interpolation -----

    /// SLERP of each pair: ``slerp(a_i, b_i, t_i)``, shorter arc, any t (extrapolates outside
    /// [0, 1]), unit output. t may be one number for all pairs.
    #[pyo3(signature = (a, b, t, *, out=None, strict=None))]
    #[allow(clippy::too_many_arguments)]
    fn slerp_each<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
        b: &Bound<'py, PyAny>,
        t: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Quat>(
            py,
            &[
                arg("a", a, Kind::Quat),
                arg("b", b, Kind::Quat),
                In {
                    scalar_ok: true,
                    ..arg("t", t, Kind::F32)
                },
            ],
            out,
            strict,
            |g, s| g.slerp_each(s.get(0), s.get(1), s.get(2)),
            |g, s, o| g.slerp_each_into(s.get(0), s.get(1), s.get(2), o),
            |g, bf, d| g.slerp_each_buf(bf.get(0), bf.get(1), bf.get(2), d),
        )
    }

    /// Normalised LERP of each pair, shorter arc (cheaper than SLERP, not constant speed).
    #[pyo3(signature = (a, b, t, *, out=None, strict=None))]
    #[allow(clippy::too_many_arguments)]
    fn nlerp_each<'py>(
        &self,
        py: Python<'py>,
        a: &Bound<'py, PyAny>,
        b: &Bound<'py, PyAny>,
        t: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run::<Quat>(
            py,
            &[
                arg("a", a, Kind::Quat),
                arg("b", b, Kind::Quat),
                In {
                    scalar_ok: true,
                    ..arg("t", t, Kind::F32)
                },
            ],
            out,
            strict,
            |g, s| g.nlerp_each(s.get(0), s.get(1), s.get(2)),
            |g, s, o| g.nlerp_each_into(s.get(0), s.get(1), s.get(2), o),
            |g, bf, d| g.nlerp_each_buf(bf.get(0), bf.get(1), bf.get(2), d),
        )
    }

    // ----- tracks -----

    /// Every track at every time: result ``[j, i]`` is track ``i`` at ``times[j]``, shape
    /// ``times.shape + (len(tracks), 4)``. tracks: ``RotationTracks``, ``TransformTracks``
    /// (their rotations) or uploaded ``GpuTracks``. interpolation: "slerp", "nlerp" or
    /// "step"; extrapolation: "clamp" (as glTF) or "loop".
    #[pyo3(signature = (tracks, times, *, interpolation="slerp", extrapolation="clamp", out=None, strict=None))]
    #[allow(clippy::too_many_arguments)]
    fn sample_tracks<'py>(
        &self,
        py: Python<'py>,
        tracks: &Bound<'py, PyAny>,
        times: &Bound<'py, PyAny>,
        interpolation: &str,
        extrapolation: &str,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let opts = sample_options(py, interpolation, extrapolation)?;
        let h = self.times_arg(py, times, strict)?;
        let raw = h.raw();
        let mut lead = h.lead.clone();
        if let Ok(up) = tracks.cast::<GpuTracks>() {
            let up = up.get();
            if !Arc::ptr_eq(&up.gpu, &self.gpu) {
                return Err(invalid(
                    py,
                    "tracks",
                    None,
                    "these tracks were uploaded to another Gpu",
                ));
            }
            lead.push(up.tracks.len());
            let t = &up.tracks;
            // SAFETY (every `raw.get`): `h` keeps the times alive for the call.
            return self.run_generate::<Quat>(
                py,
                lead,
                out,
                |g| g.sample_uploaded_tracks(t, unsafe { raw.get() }, opts),
                |g, o| g.sample_uploaded_tracks_into(t, unsafe { raw.get() }, opts, o),
                |g, d| g.sample_uploaded_tracks_buf(t, unsafe { raw.get() }, opts, d),
            );
        }
        let rot = rotation_tracks(py, tracks)?;
        lead.push(rot.len());
        let r = &*rot;
        self.run_generate::<Quat>(
            py,
            lead,
            out,
            |g| g.sample_tracks(r, unsafe { raw.get() }, opts),
            |g, o| g.sample_tracks_into(r, unsafe { raw.get() }, opts, o),
            |g, d| g.sample_tracks_buf(r, unsafe { raw.get() }, opts, d),
        )
    }

    /// Whole poses ``T * R * S`` of transform tracks at every time: shape
    /// ``times.shape + (len(tracks), 4, 4)``, each used as ``M @ p`` (column-major per matrix).
    #[pyo3(signature = (tracks, times, *, interpolation="slerp", extrapolation="clamp", out=None, strict=None))]
    #[allow(clippy::too_many_arguments)]
    fn sample_poses<'py>(
        &self,
        py: Python<'py>,
        tracks: &Bound<'py, PyAny>,
        times: &Bound<'py, PyAny>,
        interpolation: &str,
        extrapolation: &str,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let opts = sample_options(py, interpolation, extrapolation)?;
        let h = self.times_arg(py, times, strict)?;
        let raw = h.raw();
        let mut lead = h.lead.clone();
        if let Ok(up) = tracks.cast::<GpuTracks>() {
            let up = up.get();
            if !Arc::ptr_eq(&up.gpu, &self.gpu) {
                return Err(invalid(
                    py,
                    "tracks",
                    None,
                    "these tracks were uploaded to another Gpu",
                ));
            }
            lead.push(up.tracks.len());
            let t = &up.tracks;
            // SAFETY (every `raw.get`): `h` keeps the times alive for the call.
            return self.run_generate::<Mat4>(
                py,
                lead,
                out,
                |g| g.sample_uploaded_poses(t, unsafe { raw.get() }, opts),
                |g, o| g.sample_uploaded_poses_into(t, unsafe { raw.get() }, opts, o),
                |g, d| g.sample_uploaded_poses_buf(t, unsafe { raw.get() }, opts, d),
            );
        }
        let Ok(tt) = tracks.cast::<PyTransformTracks>() else {
            return Err(invalid(
                py,
                "tracks",
                None,
                "expected TransformTracks or uploaded GpuTracks of them",
            ));
        };
        let tt = tt.get().inner.clone();
        lead.push(tt.len());
        let t = &*tt;
        self.run_generate::<Mat4>(
            py,
            lead,
            out,
            |g| g.sample_poses(t, unsafe { raw.get() }, opts),
            |g, o| g.sample_poses_into(t, unsafe { raw.get() }, opts, o),
            |g, d| g.sample_poses_buf(t, unsafe { raw.get() }, opts, d),
        )
    }

    /// One (track, time) pair per output: result ``[k]`` is track ``track[k]`` at ``time[k]``.
    #[pyo3(signature = (tracks, track, time, *, interpolation="slerp", extrapolation="clamp", out=None, strict=None))]
    #[allow(clippy::too_many_arguments)]
    fn sample_tracks_at<'py>(
        &self,
        py: Python<'py>,
        tracks: &Bound<'py, PyAny>,
        track: &Bound<'py, PyAny>,
        time: &Bound<'py, PyAny>,
        interpolation: &str,
        extrapolation: &str,
        out: Option<&Bound<'py, PyAny>>,
        strict: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let opts = sample_options(py, interpolation, extrapolation)?;
        if tracks.cast::<GpuTracks>().is_ok() {
            return Err(invalid(
                py,
                "tracks",
                None,
                "sample_tracks_at takes RotationTracks (uploaded tracks are sampled with sample_tracks)",
            ));
        }
        let rot = rotation_tracks(py, tracks)?;
        let r = &*rot;
        self.run::<Quat>(
            py,
            &[
                arg("track", track, Kind::U32),
                In {
                    scalar_ok: true,
                    ..arg("time", time, Kind::F32)
                },
            ],
            out,
            strict,
            |g, s| g.sample_tracks_at(r, s.get(0), s.get(1), opts),
            |g, s, o| g.sample_tracks_at_into(r, s.get(0), s.get(1), opts, o),
            |g, b, d| g.sample_tracks_at_buf(r, b.get(0), b.get(1), opts, d),
        )
    }
}

/// The rotation tracks of `RotationTracks` or `TransformTracks`.
fn rotation_tracks(py: Python<'_>, tracks: &Bound<'_, PyAny>) -> PyResult<Arc<vkxform::RotationTracks>> {
    if let Ok(r) = tracks.cast::<PyRotationTracks>() {
        return Ok(r.get().inner.clone());
    }
    if let Ok(t) = tracks.cast::<PyTransformTracks>() {
        return Ok(t.get().rotations.clone());
    }
    Err(invalid(
        py,
        "tracks",
        None,
        format!(
            "expected RotationTracks, TransformTracks or GpuTracks, got {}",
            tracks.get_type().name()?
        ),
    ))
}

fn parse_kind(py: Python<'_>, k: &str) -> PyResult<Kind> {
    Ok(match k {
        "vec3" => Kind::Vec3,
        "quat" => Kind::Quat,
        "f32" => Kind::F32,
        "u32" => Kind::U32,
        "mat4" => Kind::Mat4,
        "mat3" => Kind::Mat3,
        _ => {
            return Err(invalid(
                py,
                "kind",
                None,
                format!("expected vec3, quat, f32, u32, mat4 or mat3, got {k:?}"),
            ))
        }
    })
}

fn infer_kind(py: Python<'_>, a: &Bound<'_, PyAny>) -> PyResult<Kind> {
    let np = arrays::np(py)?;
    let arr = if a.cast::<PyUntypedArray>().is_ok() || arrays::is_rotation(a) {
        if arrays::is_rotation(a) {
            return Ok(Kind::Quat);
        }
        a.clone()
    } else {
        np.call_method1("asarray", (a,))?
    };
    let arr = arr.cast_into::<PyUntypedArray>()?;
    let shape = arr.shape();
    Ok(match shape {
        [_] => {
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
                    "cannot tell the kind of shape {}: pass kind= (vec3, quat, f32, u32, mat4, mat3)",
                    shape_text(shape)
                ),
            ))
        }
    })
}

/// ``vkxform.devices(device=None)``: every Vulkan device as ``vkxform info`` lists it, each
/// with ``chosen`` and ``reason`` (for the selector given, or ``VKXFORM_DEVICE``).
#[pyfunction]
#[pyo3(signature = (device=None))]
pub fn devices<'py>(py: Python<'py>, device: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyList>> {
    let o = options(py, device, Some(false), None, None, None)?;
    let (devs, choice) = py.detach(|| vkxform::enumerate_devices(&o)).py(py)?;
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
}
