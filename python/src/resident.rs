//! Resident device arrays (`GpuArray`) and uploaded tracks (`GpuTracks`).
//!
//! The library's `GpuBuffer<'g, T>` borrows its `Gpu`. Python objects cannot carry a borrow, so
//! each one here holds the `Arc<Gpu>` it belongs to next to a buffer whose borrow is extended
//! to `'static`: the `Arc`, declared after the buffer, keeps the `Gpu` alive (at a fixed
//! address) until the buffer has been dropped.

use crate::arrays::{wrap_vec, Kind};
use crate::errors::{invalid, IntoPy};
use pyo3::prelude::*;
use std::sync::{Arc, RwLock, RwLockReadGuard, RwLockWriteGuard};
use vkxform::glam::{Mat3, Mat4, Quat, Vec3};
use vkxform::{Gpu, GpuBuffer};

/// A device buffer of one of the kinds.
pub enum Buf {
    Vec3(GpuBuffer<'static, Vec3>),
    Quat(GpuBuffer<'static, Quat>),
    F32(GpuBuffer<'static, f32>),
    U32(GpuBuffer<'static, u32>),
    Mat4(GpuBuffer<'static, Mat4>),
    Mat3(GpuBuffer<'static, Mat3>),
}

/// The library element type of a kind, and its buffer in [`Buf`].
pub trait Elem: bytemuck::Pod + Send + Sync {
    /// The kind.
    const KIND: Kind;
    /// The buffer, if `b` is of this kind.
    fn buf(b: &Buf) -> Option<&GpuBuffer<'static, Self>>;
    /// The buffer, if `b` is of this kind.
    fn buf_mut(b: &mut Buf) -> Option<&mut GpuBuffer<'static, Self>>;
    /// Wraps a buffer.
    fn wrap(b: GpuBuffer<'static, Self>) -> Buf;
}

macro_rules! elem {
    ($t:ty, $k:ident) => {
        impl Elem for $t {
            const KIND: Kind = Kind::$k;
            fn buf(b: &Buf) -> Option<&GpuBuffer<'static, Self>> {
                match b {
                    Buf::$k(b) => Some(b),
                    _ => None,
                }
            }
            fn buf_mut(b: &mut Buf) -> Option<&mut GpuBuffer<'static, Self>> {
                match b {
                    Buf::$k(b) => Some(b),
                    _ => None,
                }
            }
            fn wrap(b: GpuBuffer<'static, Self>) -> Buf {
                Buf::$k(b)
            }
        }
    };
}
elem!(Vec3, Vec3);
elem!(Quat, Quat);
elem!(f32, F32);
elem!(u32, U32);
elem!(Mat4, Mat4);
elem!(Mat3, Mat3);

/// Extends a buffer's borrow of its `Gpu` to `'static`.
///
/// # Safety
/// The `Gpu` must be kept alive (in an `Arc`) until the buffer is dropped.
pub unsafe fn extend<T: bytemuck::Pod>(b: GpuBuffer<'_, T>) -> GpuBuffer<'static, T> {
    // SAFETY: only the lifetime changes; the caller keeps the `Gpu` alive longer.
    unsafe { std::mem::transmute::<GpuBuffer<'_, T>, GpuBuffer<'static, T>>(b) }
}

impl Buf {
    /// A copy of `data` (elements of `T`) on the device.
    ///
    /// # Safety
    /// As [`extend`].
    pub unsafe fn upload<T: Elem>(gpu: &Gpu, data: &[T]) -> vkxform::Result<Buf> {
        // SAFETY: as the caller vouched.
        Ok(T::wrap(unsafe { extend(gpu.buffer_from(data)?) }))
    }

    /// A zero-filled buffer of `n` elements of `T`.
    ///
    /// # Safety
    /// As [`extend`].
    pub unsafe fn zeroed<T: Elem>(gpu: &Gpu, n: usize) -> vkxform::Result<Buf> {
        // SAFETY: as the caller vouched.
        Ok(T::wrap(unsafe { extend(gpu.buffer::<T>(n)?) }))
    }

    /// The number of elements.
    pub fn len(&self) -> usize {
        match self {
            Buf::Vec3(b) => b.len(),
            Buf::Quat(b) => b.len(),
            Buf::F32(b) => b.len(),
            Buf::U32(b) => b.len(),
            Buf::Mat4(b) => b.len(),
            Buf::Mat3(b) => b.len(),
        }
    }
}

/// An array that stays on the device: made by `Gpu.array` or returned by a call whose inputs
/// were device arrays; usable wherever an array is, and as `out=`. `numpy()` reads it back.
#[pyclass(frozen, module = "vkxform", name = "GpuArray")]
pub struct GpuArray {
    pub buf: RwLock<Buf>,
    pub kind: Kind,
    /// Leading dimensions.
    pub lead: Vec<usize>,
    /// Declared last: dropped after `buf`.
    pub gpu: Arc<Gpu>,
}

impl GpuArray {
    /// Read access to the buffer (blocks while a call writes it).
    pub fn read(&self) -> RwLockReadGuard<'_, Buf> {
        self.buf.read().unwrap_or_else(|e| e.into_inner())
    }

    /// Write access to the buffer (blocks while calls read or write it).
    pub fn write(&self) -> RwLockWriteGuard<'_, Buf> {
        self.buf.write().unwrap_or_else(|e| e.into_inner())
    }

    /// The full shape.
    pub fn full_shape(&self) -> Vec<usize> {
        let mut s = self.lead.clone();
        s.extend_from_slice(self.kind.item_shape());
        s
    }
}

fn read_back<'py, T: Elem>(py: Python<'py>, a: &GpuArray) -> PyResult<Bound<'py, PyAny>> {
    let v = py
        .detach(|| {
            let b = a.read();
            T::buf(&b).expect("a GpuArray's buffer has its kind").read()
        })
        .py(py)?;
    wrap_vec(py, v, &a.lead, a.kind)
}

#[pymethods]
impl GpuArray {
    /// The array's shape, as numpy would give it.
    #[getter]
    fn shape<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        pyo3::types::PyTuple::new(py, self.full_shape())
    }

    /// Always `numpy.float32` (`numpy.uint32` for track indices).
    #[getter]
    fn dtype<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let np = crate::arrays::np(py)?;
        np.getattr("dtype")?.call1((if self.kind == Kind::U32 {
            "uint32"
        } else {
            "float32"
        },))
    }

    /// What one element is: `"vec3"`, `"quat"`, `"f32"`, `"u32"`, `"mat4"` or `"mat3"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.name()
    }

    /// Number of dimensions.
    #[getter]
    fn ndim(&self) -> usize {
        self.lead.len() + self.kind.item_shape().len()
    }

    /// Number of elements (points, quaternions, matrices...), not floats.
    #[getter]
    fn count(&self) -> usize {
        self.lead.iter().product()
    }

    /// Bytes on the device.
    #[getter]
    fn nbytes(&self) -> usize {
        self.count() * self.kind.item_bytes()
    }

    fn __len__(&self) -> usize {
        self.lead.first().copied().unwrap_or(1)
    }

    fn __repr__(&self) -> String {
        format!(
            "GpuArray(shape={:?}, kind={:?}, device={:?})",
            self.full_shape(),
            self.kind.name(),
            self.gpu.device_info().name
        )
    }

    /// Copies the array back into a new numpy float32 array (matrices in vkxform's
    /// column-major-per-matrix layout, as every result).
    pub fn numpy<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let a = slf.get();
        match a.kind {
            Kind::Vec3 => read_back::<Vec3>(py, a),
            Kind::Quat => read_back::<Quat>(py, a),
            Kind::F32 => read_back::<f32>(py, a),
            Kind::U32 => {
                let v = py
                    .detach(|| {
                        let b = a.read();
                        u32::buf(&b).expect("kind").read()
                    })
                    .py(py)?;
                Ok(numpy::PyArray1::from_vec(py, v)
                    .into_any()
                    .call_method1("reshape", (a.lead.clone(),))?)
            }
            Kind::Mat4 => read_back::<Mat4>(py, a),
            Kind::Mat3 => read_back::<Mat3>(py, a),
        }
    }

    /// `numpy.asarray(gpu_array)` reads the array back.
    #[pyo3(signature = (dtype=None, copy=None))]
    fn __array__<'py>(
        slf: &Bound<'py, Self>,
        dtype: Option<Bound<'py, PyAny>>,
        copy: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        if copy == Some(false) {
            return Err(invalid(
                py,
                "copy",
                None,
                "a GpuArray cannot be viewed without a copy: it lives on the device",
            ));
        }
        let a = Self::numpy(slf)?;
        match dtype {
            Some(d) => a.call_method1("astype", (d,)),
            None => Ok(a),
        }
    }
}

/// Tracks uploaded once (`Gpu.upload_tracks`), sampled by `sample_tracks` and `sample_poses`
/// without packing and copying their keys again.
#[pyclass(frozen, module = "vkxform", name = "GpuTracks")]
pub struct GpuTracks {
    pub tracks: vkxform::GpuTracks<'static>,
    /// Declared last: dropped after `tracks`.
    pub gpu: Arc<Gpu>,
}

#[pymethods]
impl GpuTracks {
    /// Number of tracks.
    fn __len__(&self) -> usize {
        self.tracks.len()
    }

    /// Whether these are transform tracks (translation and scale too), which `sample_poses`
    /// can sample.
    #[getter]
    fn has_poses(&self) -> bool {
        self.tracks.has_poses()
    }

    fn __repr__(&self) -> String {
        format!(
            "GpuTracks(tracks={}, poses={})",
            self.tracks.len(),
            self.tracks.has_poses()
        )
    }
}
