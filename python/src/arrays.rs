//! numpy arrays in and out: what is borrowed, what is converted once, and results handed to
//! numpy without a copy.
//!
//! The rule: a float32 (uint32 for track indices), native-endian, aligned array in vkxform's
//! layout is borrowed as it is. vkxform's layout is C order for points, vectors, quaternions and
//! scalars; for matrices it is glam's column-major memory per matrix (`M[i, j]` at `4 j + i`),
//! which is what a C-ordered stack of transposed matrices is, and what results come back as.
//! Anything else (float64, Fortran order, strides, lists, `Rotation` objects, C-ordered
//! matrices) is converted once, or refused with `TypeError` under `strict=True`.

use crate::errors::invalid;
use numpy::ndarray::{ArrayViewD, IxDyn, ShapeBuilder};
use numpy::{PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// What one element of a stream is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A point or vector: `(..., 3)` float32.
    Vec3,
    /// A quaternion (x, y, z, w): `(..., 4)` float32.
    Quat,
    /// A scalar: `(...)` float32.
    F32,
    /// A track index: `(...)` uint32.
    U32,
    /// A 4x4 matrix: `(..., 4, 4)` float32.
    Mat4,
    /// A 3x3 matrix: `(..., 3, 3)` float32.
    Mat3,
}

impl Kind {
    /// The element's own dimensions.
    pub fn item_shape(self) -> &'static [usize] {
        match self {
            Kind::Vec3 => &[3],
            Kind::Quat => &[4],
            Kind::F32 | Kind::U32 => &[],
            Kind::Mat4 => &[4, 4],
            Kind::Mat3 => &[3, 3],
        }
    }

    /// Floats (or u32s) per element.
    pub fn item_len(self) -> usize {
        self.item_shape().iter().product()
    }

    /// Bytes per element.
    pub fn item_bytes(self) -> usize {
        4 * self.item_len()
    }

    /// The alignment the library's element type needs (glam's `Quat` and `Mat4` are SIMD types).
    pub fn align(self) -> usize {
        match self {
            Kind::Quat | Kind::Mat4 => 16,
            _ => 4,
        }
    }

    /// Strides of the element's dimensions in vkxform's layout, in floats.
    pub fn item_strides(self) -> &'static [usize] {
        match self {
            Kind::Vec3 | Kind::Quat => &[1],
            Kind::F32 | Kind::U32 => &[],
            Kind::Mat4 => &[1, 4],
            Kind::Mat3 => &[1, 3],
        }
    }

    /// Whether elements are matrices (column-major per matrix in vkxform's layout).
    pub fn is_matrix(self) -> bool {
        matches!(self, Kind::Mat4 | Kind::Mat3)
    }

    /// The expected shape, for messages.
    pub fn shape_text(self) -> &'static str {
        match self {
            Kind::Vec3 => "(N, 3)",
            Kind::Quat => "(N, 4)",
            Kind::F32 | Kind::U32 => "(N,)",
            Kind::Mat4 => "(N, 4, 4)",
            Kind::Mat3 => "(N, 3, 3)",
        }
    }

    /// A short name, as `GpuArray.kind` reports it.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Vec3 => "vec3",
            Kind::Quat => "quat",
            Kind::F32 => "f32",
            Kind::U32 => "u32",
            Kind::Mat4 => "mat4",
            Kind::Mat3 => "mat3",
        }
    }
}

/// Bytes borrowed and converted so far (per `Gpu`), for `Gpu.stats()`.
#[derive(Default)]
pub struct Counters {
    pub borrowed_arrays: AtomicU64,
    pub borrowed_bytes: AtomicU64,
    pub converted_arrays: AtomicU64,
    pub converted_bytes: AtomicU64,
}

impl Counters {
    fn count(&self, converted: bool, bytes: usize) {
        let (a, b) = if converted {
            (&self.converted_arrays, &self.converted_bytes)
        } else {
            (&self.borrowed_arrays, &self.borrowed_bytes)
        };
        a.fetch_add(1, Ordering::Relaxed);
        b.fetch_add(bytes as u64, Ordering::Relaxed);
    }
}

/// What keeps a host argument's memory alive.
enum Keep<'py> {
    /// A numpy array: the caller's (borrowed) or one converted from it.
    Array(#[allow(dead_code)] Bound<'py, PyAny>),
    /// Converted here, 16-byte aligned.
    Owned(#[allow(dead_code)] Vec<vkxform::glam::Vec4>),
}

/// One stream argument on the host: `n` elements of its kind at `ptr`, in vkxform's layout.
pub struct HostArg<'py> {
    pub kind: Kind,
    /// Leading dimensions (the shape without the element's own).
    pub lead: Vec<usize>,
    pub n: usize,
    ptr: usize,
    /// Whether the caller's memory is read in place.
    pub borrowed: bool,
    _keep: Keep<'py>,
}

impl HostArg<'_> {
    /// The memory range, for overlap checks (borrowed arguments only).
    pub fn range(&self) -> Option<(usize, usize)> {
        self.borrowed
            .then(|| (self.ptr, self.ptr + self.n * self.kind.item_bytes()))
    }

    /// The raw view, which outlives the GIL.
    pub fn raw(&self) -> RawSlice {
        RawSlice {
            ptr: self.ptr,
            n: self.n,
            kind: self.kind,
        }
    }
}

/// A host slice as address, length and kind: `Send`, so that it crosses `Python::detach`.
/// Whoever makes one keeps the memory alive and unchanged in size while it is used.
#[derive(Clone, Copy)]
pub struct RawSlice {
    ptr: usize,
    n: usize,
    pub kind: Kind,
}

impl RawSlice {
    /// The elements as `T`.
    ///
    /// # Safety
    /// `T` must be the library type of `self.kind` (`Vec3`, `Quat`, `f32`, `u32`, `Mat4`, `Mat3`),
    /// and the memory must still be alive.
    pub unsafe fn get<'a, T: bytemuck::Pod>(self) -> &'a [T] {
        debug_assert_eq!(std::mem::size_of::<T>(), self.kind.item_bytes());
        if self.n == 0 {
            return &[];
        }
        debug_assert_eq!(self.ptr % std::mem::align_of::<T>(), 0);
        // SAFETY: as the caller vouched; the address was checked to be aligned for the kind.
        unsafe { std::slice::from_raw_parts(self.ptr as *const T, self.n) }
    }
}

/// A writable host slice (an `out=` array), as [`RawSlice`].
#[derive(Clone, Copy)]
pub struct RawSliceMut {
    ptr: usize,
    n: usize,
    kind: Kind,
}

impl RawSliceMut {
    /// The elements as `T`.
    ///
    /// # Safety
    /// As [`RawSlice::get`], and nothing else may access the memory meanwhile.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get<'a, T: bytemuck::Pod>(self) -> &'a mut [T] {
        debug_assert_eq!(std::mem::size_of::<T>(), self.kind.item_bytes());
        if self.n == 0 {
            return &mut [];
        }
        // SAFETY: as the caller vouched.
        unsafe { std::slice::from_raw_parts_mut(self.ptr as *mut T, self.n) }
    }
}

/// The `numpy` module.
pub fn np(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    py.import("numpy")
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        s => format!(
            "({})",
            s.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// The array's dtype as numpy spells it.
fn dtype_str(a: &Bound<'_, PyUntypedArray>) -> String {
    a.dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// Whether `a` (of `kind`, with byte strides) lies in vkxform's layout: C order over the
/// leading dimensions, the element's own dimensions as [`Kind::item_strides`]. Dimensions of
/// length 1 may have any stride, as numpy's own contiguity flags allow.
fn in_layout(shape: &[usize], strides: &[isize], kind: Kind) -> bool {
    let k = kind.item_shape().len();
    let lead = shape.len() - k;
    let mut want: Vec<isize> = kind.item_strides().iter().map(|s| 4 * *s as isize).collect();
    let mut step = kind.item_bytes() as isize;
    let mut lead_strides = vec![0isize; lead];
    for d in (0..lead).rev() {
        lead_strides[d] = step;
        step *= shape[d] as isize;
    }
    lead_strides.append(&mut want);
    shape
        .iter()
        .zip(strides)
        .zip(&lead_strides)
        .all(|((len, got), want)| *len <= 1 || got == want)
}

/// Whether `obj` is a `scipy.spatial.transform.Rotation` (or anything else with `as_quat`).
pub fn is_rotation(obj: &Bound<'_, PyAny>) -> bool {
    !obj.is_instance_of::<PyUntypedArray>() && obj.hasattr("as_quat").unwrap_or(false)
}

/// `obj` as a numpy array: arrays as they are, `Rotation` objects through `as_quat()`
/// (scalar-last), anything else through `numpy.asarray`.
fn as_array<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
    kind: Kind,
) -> PyResult<(Bound<'py, PyUntypedArray>, bool)> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        return Ok((a.clone(), true));
    }
    let obj = if kind == Kind::Quat && is_rotation(obj) {
        obj.call_method0("as_quat")?
    } else {
        obj.clone()
    };
    let a = np(py)?.call_method1("asarray", (obj,)).map_err(|e| {
        invalid(
            py,
            name,
            None,
            format!(
                "expected an array of shape {}, got something numpy cannot read ({e})",
                kind.shape_text()
            ),
        )
    })?;
    Ok((a.cast_into::<PyUntypedArray>()?, false))
}

/// Checks that `a` holds real numbers (integers for track indices) and ends in the element's
/// shape; returns the leading dimensions.
fn check_array(
    py: Python<'_>,
    a: &Bound<'_, PyUntypedArray>,
    name: &str,
    kind: Kind,
) -> PyResult<Vec<usize>> {
    let char_kind = a.dtype().kind();
    let ok = match kind {
        Kind::U32 => matches!(char_kind, b'i' | b'u'),
        _ => matches!(char_kind, b'f' | b'i' | b'u'),
    };
    if !ok {
        let want = if kind == Kind::U32 {
            "integers"
        } else {
            "real numbers (float32 is read in place)"
        };
        return Err(invalid(
            py,
            name,
            None,
            format!("expected {want}, got dtype {}", dtype_str(a)),
        ));
    }
    let shape = a.shape();
    let item = kind.item_shape();
    if shape.len() < item.len() || &shape[shape.len() - item.len()..] != item {
        return Err(invalid(
            py,
            name,
            None,
            format!("expected shape {}, got {}", kind.shape_text(), shape_str(shape)),
        ));
    }
    Ok(shape[..shape.len() - item.len()].to_vec())
}

/// Reads a stream argument: borrowed where it can be, converted once where not (`TypeError`
/// instead under `strict`).
pub fn host_arg<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
    kind: Kind,
    strict: bool,
    counters: &Counters,
) -> PyResult<HostArg<'py>> {
    let (a, was_array) = as_array(py, obj, name, kind)?;
    let lead = check_array(py, &a, name, kind)?;
    let n: usize = lead.iter().product();
    let bytes = n * kind.item_bytes();
    let native = match kind {
        Kind::U32 => a.cast::<PyArrayDyn<u32>>().is_ok(),
        _ => a.cast::<PyArrayDyn<f32>>().is_ok(),
    };
    // SAFETY: reading the data pointer of a live array.
    let ptr = unsafe { (*a.as_array_ptr()).fields.data } as usize;
    let aligned = ptr % kind.align() == 0 || n == 0;
    if was_array && native && aligned && in_layout(a.shape(), a.strides(), kind) {
        counters.count(false, bytes);
        return Ok(HostArg {
            kind,
            lead,
            n,
            ptr,
            borrowed: true,
            _keep: Keep::Array(a.into_any()),
        });
    }
    if strict {
        let why = if !was_array {
            format!("it is a {}, not an array", obj.get_type().name()?)
        } else if !native {
            format!("its dtype is {}", dtype_str(&a))
        } else if !aligned {
            format!("its data is not {}-byte aligned", kind.align())
        } else if kind.is_matrix() && a.is_c_contiguous() {
            "its matrices are row-major (C order); vkxform reads them column-major, as `ms.transpose(0, 2, 1)` of a C-ordered stack of transposes, and returns them so".to_string()
        } else {
            "it is not C-contiguous".to_string()
        };
        let want = if kind == Kind::U32 { "uint32" } else { "float32" };
        return Err(PyTypeError::new_err(format!(
            "`{name}` would be copied ({why}); strict=True reads only native {want} arrays in vkxform's layout in place"
        )));
    }
    counters.count(true, bytes);
    convert(py, a, name, kind, lead, n)
}

/// The conversion of [`host_arg`].
fn convert<'py>(
    py: Python<'py>,
    a: Bound<'py, PyUntypedArray>,
    name: &str,
    kind: Kind,
    lead: Vec<usize>,
    n: usize,
) -> PyResult<HostArg<'py>> {
    let np = np(py)?;
    let owned = |v: Vec<vkxform::glam::Vec4>| {
        let ptr = v.as_ptr() as usize;
        HostArg {
            kind,
            lead: lead.clone(),
            n,
            ptr,
            borrowed: false,
            _keep: Keep::Owned(v),
        }
    };
    if kind == Kind::U32 {
        let wide = np
            .call_method1("ascontiguousarray", (&a, np.getattr("int64")?))?
            .cast_into::<PyArrayDyn<i64>>()?;
        let ro = wide.readonly();
        let src = ro.as_slice()?;
        if let Some(i) = src.iter().position(|v| *v < 0 || *v > i64::from(u32::MAX)) {
            return Err(invalid(
                py,
                name,
                Some(i),
                format!("track index {} is out of range", src[i]),
            ));
        }
        let mut v = vec![vkxform::glam::Vec4::ZERO; n.div_ceil(4)];
        let dst: &mut [u32] = &mut bytemuck::cast_slice_mut(&mut v)[..n];
        dst.iter_mut().zip(src).for_each(|(d, s)| *d = *s as u32);
        return Ok(owned(v));
    }
    // Matrices: C order of the transposes is glam's column-major order.
    let src = if kind.is_matrix() {
        a.call_method1("swapaxes", (-1, -2))?
    } else {
        a.clone().into_any()
    };
    // The common conversion, C-ordered float64, in parallel and without the GIL.
    if let Ok(f64s) = src.cast::<PyArrayDyn<f64>>() {
        if f64s.is_c_contiguous() && f64s.is_aligned() {
            let ro = f64s.readonly();
            let s = ro.as_slice()?;
            let total = n * kind.item_len();
            let mut v = vec![vkxform::glam::Vec4::ZERO; total.div_ceil(4)];
            {
                let dst: &mut [f32] = &mut bytemuck::cast_slice_mut(&mut v)[..total];
                let s = SendSlice(s.as_ptr() as usize, s.len());
                let d = SendSliceMut(dst.as_mut_ptr() as usize, dst.len());
                py.detach(move || {
                    // SAFETY: `ro` keeps the source borrowed and `v` owns the destination for
                    // the whole conversion; both have the lengths given.
                    let (s, d) = unsafe { (s.get::<f64>(), d.get::<f32>()) };
                    d.par_chunks_mut(1 << 16)
                        .zip(s.par_chunks(1 << 16))
                        .for_each(|(d, s)| d.iter_mut().zip(s).for_each(|(d, s)| *d = *s as f32));
                });
            }
            return Ok(owned(v));
        }
    }
    let c = np
        .call_method1("ascontiguousarray", (src, np.getattr("float32")?))?
        .cast_into::<PyUntypedArray>()?;
    // SAFETY: reading the data pointer of a live array.
    let ptr = unsafe { (*c.as_array_ptr()).fields.data } as usize;
    if ptr % kind.align() != 0 && n > 0 {
        let total = n * kind.item_len();
        let mut v = vec![vkxform::glam::Vec4::ZERO; total.div_ceil(4)];
        let c32 = c.cast::<PyArrayDyn<f32>>()?.readonly();
        bytemuck::cast_slice_mut::<_, f32>(&mut v)[..total].copy_from_slice(c32.as_slice()?);
        return Ok(owned(v));
    }
    Ok(HostArg {
        kind,
        lead,
        n,
        ptr,
        borrowed: false,
        _keep: Keep::Array(c.into_any()),
    })
}

/// A read-only slice as address and length, `Send` (see [`RawSlice`]).
#[derive(Clone, Copy)]
struct SendSlice(usize, usize);

impl SendSlice {
    /// # Safety
    /// As [`RawSlice::get`].
    unsafe fn get<'a, T>(self) -> &'a [T] {
        // SAFETY: as the caller vouched.
        unsafe { std::slice::from_raw_parts(self.0 as *const T, self.1) }
    }
}

/// A writable slice as address and length, `Send` (see [`RawSlice`]).
#[derive(Clone, Copy)]
struct SendSliceMut(usize, usize);

impl SendSliceMut {
    /// # Safety
    /// As [`RawSliceMut::get`].
    #[allow(clippy::mut_from_ref)]
    unsafe fn get<'a, T>(self) -> &'a mut [T] {
        // SAFETY: as the caller vouched.
        unsafe { std::slice::from_raw_parts_mut(self.0 as *mut T, self.1) }
    }
}

/// Whether `obj` is a plain number (a scalar that may stand for a whole stream): a Python or
/// numpy number, or a 0-d array.
pub fn is_scalar(py: Python<'_>, obj: &Bound<'_, PyAny>) -> bool {
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return true;
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        return a.ndim() == 0;
    }
    obj.hasattr("dtype").unwrap_or(false)
        && np(py)
            .and_then(|np| np.call_method1("ndim", (obj,)))
            .and_then(|d| d.extract::<usize>())
            .map(|d| d == 0)
            .unwrap_or(false)
}

/// A float32 array of `lead` filled with the number `value`.
pub fn full<'py>(py: Python<'py>, lead: &[usize], value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let np = np(py)?;
    np.call_method1("full", (lead.to_vec(), value, np.getattr("float32")?))
}

/// The owner of a result's memory, the numpy array's base object.
#[pyclass(frozen, module = "vkxform._vkxform")]
pub struct ResultMemory {
    _data: Box<dyn std::any::Any + Send + Sync>,
}

/// Shape and float strides of a result of `lead` elements of `kind` in vkxform's layout.
fn result_layout(lead: &[usize], kind: Kind) -> (Vec<usize>, Vec<usize>) {
    let mut shape = lead.to_vec();
    shape.extend_from_slice(kind.item_shape());
    let mut strides = vec![0usize; lead.len()];
    let mut step = kind.item_len();
    for d in (0..lead.len()).rev() {
        strides[d] = step;
        step *= lead[d];
    }
    strides.extend_from_slice(kind.item_strides());
    (shape, strides)
}

/// Hands a result `Vec` to numpy without a copy: the array's base object owns the `Vec`.
pub fn wrap_vec<'py, T: bytemuck::Pod + Send + Sync>(
    py: Python<'py>,
    v: Vec<T>,
    lead: &[usize],
    kind: Kind,
) -> PyResult<Bound<'py, PyAny>> {
    debug_assert_eq!(std::mem::size_of::<T>(), kind.item_bytes());
    let (shape, strides) = result_layout(lead, kind);
    if v.is_empty() {
        let np = np(py)?;
        return np.call_method1("zeros", (shape, np.getattr("float32")?));
    }
    let ptr = v.as_ptr() as *const f32;
    let owner = Bound::new(py, ResultMemory { _data: Box::new(v) })?;
    // SAFETY: the view covers exactly the `Vec`'s elements (as floats); the `Vec` is moved into
    // `owner`, never touched again, and freed only when numpy drops its base object.
    let view = unsafe { ArrayViewD::from_shape_ptr(IxDyn(&shape).strides(IxDyn(&strides)), ptr) };
    // SAFETY: as above: `owner` keeps the memory alive and unchanged.
    let arr = unsafe { PyArrayDyn::<f32>::borrow_from_array(&view, owner.into_any()) };
    Ok(arr.into_any())
}

/// Where a result goes when the caller passes a numpy `out=` array.
pub enum OutArray<'py> {
    /// Written in place by the library's `_into` form.
    Direct(Bound<'py, PyAny>, RawSliceMut),
    /// In another layout (or overlapping an input): the result is computed, then assigned.
    Assign(Bound<'py, PyAny>),
}

/// Checks an `out=` numpy array: float32, writeable, the result's shape.
pub fn out_array<'py>(
    py: Python<'py>,
    out: &Bound<'py, PyAny>,
    lead: &[usize],
    kind: Kind,
    inputs: &[(usize, usize)],
) -> PyResult<OutArray<'py>> {
    let Ok(a) = out.cast::<PyUntypedArray>() else {
        return Err(invalid(
            py,
            "out",
            None,
            format!(
                "expected a float32 numpy array or a GpuArray, got {}",
                out.get_type().name()?
            ),
        ));
    };
    let Ok(f) = a.cast::<PyArrayDyn<f32>>() else {
        return Err(invalid(
            py,
            "out",
            None,
            format!("expected float32, got dtype {}", dtype_str(a)),
        ));
    };
    // SAFETY: reading the flags of a live array.
    if unsafe { (*f.as_array_ptr()).fields.flags } & numpy::npyffi::NPY_ARRAY_WRITEABLE == 0 {
        return Err(invalid(py, "out", None, "the array is read-only"));
    }
    let (shape, _) = result_layout(lead, kind);
    if a.shape() != shape.as_slice() {
        return Err(invalid(
            py,
            "out",
            None,
            format!(
                "expected shape {} for this result, got {}",
                shape_str(&shape),
                shape_str(a.shape())
            ),
        ));
    }
    let n: usize = lead.iter().product();
    // SAFETY: reading the data pointer of a live array.
    let ptr = unsafe { (*a.as_array_ptr()).fields.data } as usize;
    let end = ptr + n * kind.item_bytes();
    let overlaps = inputs.iter().any(|(s, e)| *s < end && ptr < *e);
    if in_layout(a.shape(), a.strides(), kind) && (ptr % kind.align() == 0 || n == 0) && !overlaps {
        Ok(OutArray::Direct(out.clone(), RawSliceMut { ptr, n, kind }))
    } else {
        Ok(OutArray::Assign(out.clone()))
    }
}

/// Writes `result` into `out` with numpy's assignment (`out[...] = result`).
pub fn assign<'py>(out: &Bound<'py, PyAny>, result: &Bound<'py, PyAny>) -> PyResult<()> {
    let py = out.py();
    out.set_item(py.Ellipsis(), result)
}
