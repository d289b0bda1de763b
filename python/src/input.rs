//! Stream arguments in: what is borrowed, what is converted once.
//!
//! The rule: an array of the kind's own dtype (float32; float64 for the f64 path; uint32 for
//! track indices), native-endian, aligned for the library type and in vkxform's layout is
//! borrowed as it is. vkxform's layout is C order for points, vectors, quaternions and
//! scalars; for matrices it is glam's column-major memory per matrix (`M[i, j]` at `4 j + i`),
//! which is what a C-ordered stack of transposed matrices is, and what results come back as.
//! Anything else (another dtype, Fortran order, strides, misaligned data, lists, `Rotation`
//! objects, C-ordered matrices) is converted once, or refused with `TypeError` under
//! `strict=True`.

use crate::errors::invalid;
use crate::kinds::{checked_bytes, checked_count, shape_text, Kind, Scalar};
use numpy::{PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use vkxform::glam::Vec4;

/// Bytes borrowed and converted so far (per `Gpu`), for `Gpu.stats()`.
#[derive(Default)]
pub struct Counters {
    /// Arrays read in place.
    pub borrowed_arrays: AtomicU64,
    /// Their bytes.
    pub borrowed_bytes: AtomicU64,
    /// Arrays converted once.
    pub converted_arrays: AtomicU64,
    /// Their bytes.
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
    Owned(#[allow(dead_code)] Vec<Vec4>),
}

/// One stream argument on the host: `n` elements of its kind at `ptr`, in vkxform's layout.
pub struct HostArg<'py> {
    /// What one element is.
    pub kind: Kind,
    /// Leading dimensions (the shape without the element's own).
    pub lead: Vec<usize>,
    /// Number of elements.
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
#[derive(Clone, Copy, Debug)]
pub struct RawSlice {
    pub(crate) ptr: usize,
    pub(crate) n: usize,
    /// What one element is.
    pub kind: Kind,
}

impl RawSlice {
    /// The elements as `T`.
    ///
    /// # Safety
    /// `T` must be the library type of `self.kind` ([`crate::kinds::Item`]), and the memory must
    /// still be alive.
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

/// The `numpy` module.
pub fn np(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    py.import("numpy")
}

/// The array's dtype as numpy spells it.
pub fn dtype_str(a: &Bound<'_, PyUntypedArray>) -> String {
    a.dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// The data address of a live array.
pub fn data_ptr(a: &Bound<'_, PyUntypedArray>) -> usize {
    // SAFETY: reading the data pointer of a live array.
    unsafe { (*a.as_array_ptr()).fields.data as usize }
}

/// Whether an array with `shape` and byte `strides` lies in `kind`'s layout: C order over the
/// leading dimensions, the element's own dimensions as [`Kind::item_strides`]. Dimensions of
/// length 1 may have any stride, as numpy's own contiguity flags allow.
pub fn in_layout(shape: &[usize], strides: &[isize], kind: Kind) -> bool {
    let k = kind.item_shape().len();
    if shape.len() < k {
        return false;
    }
    let lead = shape.len() - k;
    let size = kind.scalar().size() as isize;
    let mut want: Vec<isize> = kind.item_strides().iter().map(|s| size * *s as isize).collect();
    let mut step = kind.item_bytes() as isize;
    let mut lead_strides = vec![0isize; lead];
    for d in (0..lead).rev() {
        lead_strides[d] = step;
        step = step.saturating_mul(shape[d] as isize);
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

/// Whether `kind` holds quaternions.
fn is_quat(kind: Kind) -> bool {
    matches!(kind, Kind::Quat | Kind::DQuat)
}

/// `obj` as a numpy array: arrays as they are, `Rotation` objects through `as_quat()`
/// (scalar-last), anything else through `numpy.asarray`. The flag says whether `obj` was an
/// array already.
pub fn as_array<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
    kind: Kind,
) -> PyResult<(Bound<'py, PyUntypedArray>, bool)> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        return Ok((a.clone(), true));
    }
    let obj = if is_quat(kind) && is_rotation(obj) {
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

/// Checks that `a` holds real numbers (integers for indices) and ends in the element's shape;
/// returns the leading dimensions.
fn check_array(
    py: Python<'_>,
    a: &Bound<'_, PyUntypedArray>,
    name: &str,
    kind: Kind,
) -> PyResult<Vec<usize>> {
    let char_kind = a.dtype().kind();
    let ok = if kind.is_float() {
        matches!(char_kind, b'f' | b'i' | b'u')
    } else {
        matches!(char_kind, b'i' | b'u')
    };
    if !ok {
        let want = if kind.is_float() {
            "real numbers (float32 is read in place)"
        } else {
            "integers"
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
            format!("expected shape {}, got {}", kind.shape_text(), shape_text(shape)),
        ));
    }
    Ok(shape[..shape.len() - item.len()].to_vec())
}

/// The leading dimensions' element count and byte size, checked for overflow.
pub fn counted(py: Python<'_>, name: &str, lead: &[usize], kind: Kind) -> PyResult<(usize, usize)> {
    let too_big = || {
        invalid(
            py,
            name,
            None,
            format!(
                "shape {} holds more elements than this machine can address",
                shape_text(lead)
            ),
        )
    };
    let n = checked_count(lead).ok_or_else(too_big)?;
    let bytes = checked_bytes(n, kind).ok_or_else(too_big)?;
    Ok((n, bytes))
}

/// Whether `a`'s dtype is the kind's scalar type, native-endian.
fn is_native(a: &Bound<'_, PyUntypedArray>, kind: Kind) -> bool {
    match kind.scalar() {
        Scalar::F32 => a.cast::<PyArrayDyn<f32>>().is_ok(),
        Scalar::F64 => a.cast::<PyArrayDyn<f64>>().is_ok(),
        Scalar::U32 => a.cast::<PyArrayDyn<u32>>().is_ok(),
        Scalar::U16 => a.cast::<PyArrayDyn<u16>>().is_ok(),
        Scalar::U8 => a.cast::<PyArrayDyn<u8>>().is_ok(),
    }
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
    let (n, bytes) = counted(py, name, &lead, kind)?;
    let native = is_native(&a, kind);
    let ptr = data_ptr(&a);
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
        let want = kind.scalar().dtype();
        return Err(PyTypeError::new_err(format!(
            "`{name}` would be copied ({why}); strict=True reads only native {want} arrays in vkxform's layout in place"
        )));
    }
    counters.count(true, bytes);
    convert(py, a, name, kind, lead, n, bytes)
}

/// An owned, 16-byte aligned buffer of `bytes` bytes, zeroed.
fn owned_buffer(name: &str, bytes: usize) -> PyResult<Vec<Vec4>> {
    let units = bytes.div_ceil(16);
    let mut v = Vec::new();
    v.try_reserve_exact(units).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "`{name}`: cannot set aside {bytes} bytes to convert it"
        ))
    })?;
    v.resize(units, Vec4::ZERO);
    Ok(v)
}

/// The conversion of [`host_arg`].
fn convert<'py>(
    py: Python<'py>,
    a: Bound<'py, PyUntypedArray>,
    name: &str,
    kind: Kind,
    lead: Vec<usize>,
    n: usize,
    bytes: usize,
) -> PyResult<HostArg<'py>> {
    let np = np(py)?;
    let owned = |v: Vec<Vec4>| HostArg {
        kind,
        lead: lead.clone(),
        n,
        ptr: v.as_ptr() as usize,
        borrowed: false,
        _keep: Keep::Owned(v),
    };
    if !kind.is_float() {
        let wide = np
            .call_method1("require", (&a, np.getattr("int64")?, "CA"))?
            .cast_into::<PyArrayDyn<i64>>()?;
        let ro = wide.readonly();
        let src = ro.as_slice()?;
        let max = match kind.scalar() {
            Scalar::U8 => i64::from(u8::MAX),
            Scalar::U16 => i64::from(u16::MAX),
            _ => i64::from(u32::MAX),
        };
        if let Some(i) = src.iter().position(|v| *v < 0 || *v > max) {
            let per = kind.item_len().max(1);
            return Err(invalid(
                py,
                name,
                Some(i / per),
                format!("index {} is out of range for {}", src[i], kind.scalar().dtype()),
            ));
        }
        let mut v = owned_buffer(name, bytes)?;
        let total = n * kind.item_len();
        let raw: &mut [u8] = bytemuck::cast_slice_mut(&mut v);
        match kind.scalar() {
            Scalar::U8 => raw[..total].iter_mut().zip(src).for_each(|(d, s)| *d = *s as u8),
            Scalar::U16 => bytemuck::cast_slice_mut::<u8, u16>(&mut raw[..2 * total])
                .iter_mut()
                .zip(src)
                .for_each(|(d, s)| *d = *s as u16),
            _ => bytemuck::cast_slice_mut::<u8, u32>(&mut raw[..4 * total])
                .iter_mut()
                .zip(src)
                .for_each(|(d, s)| *d = *s as u32),
        }
        return Ok(owned(v));
    }
    // Matrices: C order of the transposes is glam's column-major order.
    let src = if kind.is_matrix() {
        a.call_method1("swapaxes", (-1, -2))?
    } else {
        a.clone().into_any()
    };
    let f64_out = kind.scalar() == Scalar::F64;
    let padded = kind.item_slots() != kind.item_len();
    // The common conversion, C-ordered float64 to float32, in parallel without the GIL.
    if !f64_out && !padded {
        if let Ok(f64s) = src.cast::<PyArrayDyn<f64>>() {
            if f64s.is_c_contiguous() && f64s.is_aligned() {
                let ro = f64s.readonly();
                let s = ro.as_slice()?;
                let total = n * kind.item_len();
                let mut v = owned_buffer(name, bytes)?;
                {
                    let dst: &mut [f32] = &mut bytemuck::cast_slice_mut(&mut v)[..total];
                    let s = SendSlice(s.as_ptr() as usize, s.len());
                    let d = SendSliceMut(dst.as_mut_ptr() as usize, dst.len());
                    crate::fork::detach(py, move || {
                        // SAFETY: `ro` keeps the source borrowed and `v` owns the destination
                        // for the whole conversion; both have the lengths given.
                        let (s, d) = unsafe { (s.get::<f64>(), d.get::<f32>()) };
                        narrow(s, d);
                    });
                }
                return Ok(owned(v));
            }
        }
    }
    let dtype = np.getattr(kind.scalar().dtype())?;
    // C order, the kind's dtype, aligned for the scalar: numpy copies only where needed.
    let c = np
        .call_method1("require", (src, dtype, "CA"))?
        .cast_into::<PyUntypedArray>()?;
    let ptr = data_ptr(&c);
    if !padded && (ptr % kind.align() == 0 || n == 0) {
        return Ok(HostArg {
            kind,
            lead,
            n,
            ptr,
            borrowed: false,
            _keep: Keep::Array(c.into_any()),
        });
    }
    // Alignment beyond the scalar's (glam's SIMD types) or padding (Vec3A): one more copy.
    let mut v = owned_buffer(name, bytes)?;
    let (len, slots) = (kind.item_len(), kind.item_slots());
    if f64_out {
        let c = c.cast::<PyArrayDyn<f64>>()?.readonly();
        let dst: &mut [f64] = bytemuck::cast_slice_mut(&mut v);
        dst[..n * len].copy_from_slice(c.as_slice()?);
    } else {
        let c = c.cast::<PyArrayDyn<f32>>()?.readonly();
        let s = c.as_slice()?;
        let dst: &mut [f32] = bytemuck::cast_slice_mut(&mut v);
        if padded {
            for (d, s) in dst.chunks_exact_mut(slots).zip(s.chunks_exact(len)) {
                d[..len].copy_from_slice(s);
            }
        } else {
            dst[..n * len].copy_from_slice(s);
        }
    }
    Ok(owned(v))
}

/// `d = s as f32`, in parallel (on the child's own pool after a fork: see [`crate::fork`]).
fn narrow(s: &[f64], d: &mut [f32]) {
    d.par_chunks_mut(1 << 16)
        .zip(s.par_chunks(1 << 16))
        .for_each(|(d, s)| d.iter_mut().zip(s).for_each(|(d, s)| *d = *s as f32));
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
    /// As [`RawSlice::get`], and nothing else may access the memory meanwhile.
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

/// An array of `lead` filled with the number `value`, in `kind`'s dtype.
pub fn full<'py>(
    py: Python<'py>,
    name: &str,
    lead: &[usize],
    value: &Bound<'py, PyAny>,
    kind: Kind,
) -> PyResult<Bound<'py, PyAny>> {
    counted(py, name, lead, kind)?;
    let np = np(py)?;
    np.call_method1("full", (lead.to_vec(), value, np.getattr(kind.scalar().dtype())?))
}
