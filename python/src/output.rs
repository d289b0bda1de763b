//! Results out: a library `Vec` handed to numpy without a copy, or written into `out=`.

use crate::errors::invalid;
use crate::input::{data_ptr, dtype_str, in_layout, np};
use crate::kinds::{shape_text, Item, Kind, Scalar};
use numpy::ndarray::{ArrayViewD, IxDyn, ShapeBuilder};
use numpy::{PyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// The owner of a result's memory, the numpy array's base object.
#[pyclass(frozen, module = "vkxform._vkxform")]
pub struct ResultMemory {
    _data: Box<dyn std::any::Any + Send + Sync>,
}

/// Shape and scalar strides of a result of `lead` elements of `kind` in vkxform's layout.
pub fn result_layout(lead: &[usize], kind: Kind) -> (Vec<usize>, Vec<usize>) {
    let mut shape = lead.to_vec();
    shape.extend_from_slice(kind.item_shape());
    let mut strides = vec![0usize; lead.len()];
    let mut step = kind.item_slots();
    for d in (0..lead.len()).rev() {
        strides[d] = step;
        step = step.saturating_mul(lead[d]);
    }
    strides.extend_from_slice(kind.item_strides());
    (shape, strides)
}

/// A numpy view of `ptr` (scalars of `E`), owned by `owner`.
///
/// # Safety
/// `ptr` must cover the shape and strides given and stay alive and unchanged while `owner`
/// does.
unsafe fn view<'py, E: numpy::Element>(
    ptr: *const E,
    shape: &[usize],
    strides: &[usize],
    owner: Bound<'py, PyAny>,
) -> Bound<'py, PyAny> {
    // SAFETY: as the caller vouched.
    let view = unsafe { ArrayViewD::from_shape_ptr(IxDyn(shape).strides(IxDyn(strides)), ptr) };
    // SAFETY: as above: `owner` keeps the memory alive and unchanged.
    unsafe { PyArrayDyn::<E>::borrow_from_array(&view, owner) }.into_any()
}

/// Hands a result `Vec` to numpy without a copy: the array's base object owns the `Vec`.
pub fn wrap_vec<'py, T: Item>(py: Python<'py>, v: Vec<T>, lead: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let kind = T::KIND;
    let (shape, strides) = result_layout(lead, kind);
    if v.is_empty() {
        let np = np(py)?;
        return np.call_method1("zeros", (shape, np.getattr(kind.scalar().dtype())?));
    }
    let ptr = v.as_ptr() as usize;
    let owner = Bound::new(py, ResultMemory { _data: Box::new(v) })?.into_any();
    // SAFETY: the view covers exactly the `Vec`'s elements (as scalars, padding skipped by the
    // strides); the `Vec` is moved into `owner`, never touched again, and freed only when numpy
    // drops its base object.
    Ok(unsafe {
        match kind.scalar() {
            Scalar::F32 => view(ptr as *const f32, &shape, &strides, owner),
            Scalar::F64 => view(ptr as *const f64, &shape, &strides, owner),
            Scalar::U32 => view(ptr as *const u32, &shape, &strides, owner),
            Scalar::U16 => view(ptr as *const u16, &shape, &strides, owner),
            Scalar::U8 => view(ptr as *const u8, &shape, &strides, owner),
        }
    })
}

/// A writable host slice (an `out=` array), as [`crate::input::RawSlice`].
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
    /// As [`crate::input::RawSlice::get`], and nothing else may access the memory meanwhile.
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

/// Where a result goes when the caller passes a numpy `out=` array.
pub enum OutArray<'py> {
    /// Written in place by the library's `_into` form.
    Direct(Bound<'py, PyAny>, RawSliceMut),
    /// In another layout (or overlapping an input): the result is computed, then assigned.
    Assign(Bound<'py, PyAny>),
}

/// The dtype of an `out=` numpy array, if it is one of the float dtypes results have.
pub fn out_scalar(out: &Bound<'_, PyAny>) -> Option<Scalar> {
    let a = out.cast::<PyUntypedArray>().ok()?;
    if a.cast::<PyArrayDyn<f32>>().is_ok() {
        Some(Scalar::F32)
    } else if a.cast::<PyArrayDyn<f64>>().is_ok() {
        Some(Scalar::F64)
    } else {
        None
    }
}

/// Checks an `out=` numpy array: the result's dtype, writeable, the result's shape.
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
                "expected a {} numpy array or a GpuArray, got {}",
                kind.scalar().dtype(),
                out.get_type().name()?
            ),
        ));
    };
    let dtype_ok = match kind.scalar() {
        Scalar::F32 => a.cast::<PyArrayDyn<f32>>().is_ok(),
        Scalar::F64 => a.cast::<PyArrayDyn<f64>>().is_ok(),
        Scalar::U32 => a.cast::<PyArrayDyn<u32>>().is_ok(),
        Scalar::U16 | Scalar::U8 => false,
    };
    if !dtype_ok {
        return Err(invalid(
            py,
            "out",
            None,
            format!(
                "expected {} for this result, got dtype {}",
                kind.scalar().dtype(),
                dtype_str(a)
            ),
        ));
    }
    // SAFETY: reading the flags of a live array.
    if unsafe { (*a.as_array_ptr()).fields.flags } & numpy::npyffi::NPY_ARRAY_WRITEABLE == 0 {
        return Err(invalid(py, "out", None, "the array is read-only"));
    }
    let (shape, _) = result_layout(lead, kind);
    check_out_shape(py, &shape, a.shape())?;
    // The shape matches one the inputs had, whose size was checked.
    let n: usize = lead.iter().product();
    let ptr = data_ptr(a);
    let end = ptr + n * kind.item_bytes();
    let overlaps = inputs.iter().any(|(s, e)| *s < end && ptr < *e);
    if in_layout(a.shape(), a.strides(), kind) && (ptr % kind.align() == 0 || n == 0) && !overlaps {
        Ok(OutArray::Direct(out.clone(), RawSliceMut { ptr, n, kind }))
    } else {
        Ok(OutArray::Assign(out.clone()))
    }
}

/// Fails unless an `out=` of shape `got` fits a result of shape `want`.
pub fn check_out_shape(py: Python<'_>, want: &[usize], got: &[usize]) -> PyResult<()> {
    if got == want {
        return Ok(());
    }
    Err(invalid(
        py,
        "out",
        None,
        format!(
            "expected shape {} for this result, got {}",
            shape_text(want),
            shape_text(got)
        ),
    ))
}

/// Writes `result` into `out` with numpy's assignment (`out[...] = result`).
pub fn assign<'py>(out: &Bound<'py, PyAny>, result: &Bound<'py, PyAny>) -> PyResult<()> {
    let py = out.py();
    out.set_item(py.Ellipsis(), result)
}
