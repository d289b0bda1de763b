//! What stays on the device: arrays (`GpuArray`), uploaded tracks (`GpuTracks`), skins
//! (`GpuSkin`) and clips (`GpuClip`).
//!
//! The library's device types borrow their `Gpu`. Python objects cannot carry a borrow, so
//! each one here holds the `Arc<Gpu>` it belongs to next to a value whose borrow is extended to
//! `'static`: the `Arc`, declared after the value, keeps the `Gpu` alive (at a fixed address)
//! until the value has been dropped. None of them pickles: device memory does not travel.

use crate::errors::{invalid, IntoPy};
use crate::fork::ForkSafe;
use crate::kinds::{Item, Kind};
use crate::output::wrap_vec;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use std::sync::{Arc, RwLock, RwLockReadGuard, RwLockWriteGuard};
use vkxform::glam::{DMat4, DQuat, DVec3, Mat3, Mat4, Quat, Vec3, Vec3A, Vec4};
use vkxform::{Gpu, GpuBuffer};

/// A device buffer of one of the kinds a device array can hold.
/// (One variant per device [`Kind`], of the same name.)
pub enum Buf {
    /// Points or vectors.
    Vec3(GpuBuffer<'static, Vec3>),
    /// Padded points.
    Vec3A(GpuBuffer<'static, Vec3A>),
    /// Four floats.
    Vec4(GpuBuffer<'static, Vec4>),
    /// Quaternions.
    Quat(GpuBuffer<'static, Quat>),
    /// Scalars.
    F32(GpuBuffer<'static, f32>),
    /// Indices.
    U32(GpuBuffer<'static, u32>),
    /// 4x4 matrices.
    Mat4(GpuBuffer<'static, Mat4>),
    /// 3x3 matrices.
    Mat3(GpuBuffer<'static, Mat3>),
}

/// How an element type sits in a [`Buf`] (`None` for the host-only types: the f64 path and
/// joint indices).
pub trait Device: Item {
    /// The buffer, if `b` holds this type.
    fn buf(b: &Buf) -> Option<&GpuBuffer<'static, Self>>;
    /// The buffer, if `b` holds this type.
    fn buf_mut(b: &mut Buf) -> Option<&mut GpuBuffer<'static, Self>>;
    /// Wraps a buffer, where this type lives on the device.
    fn wrap(b: GpuBuffer<'static, Self>) -> Option<Buf>;
}

macro_rules! device {
    ($($t:ty => $k:ident),*; host $($h:ty),*) => {
        $(impl Device for $t {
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
            fn wrap(b: GpuBuffer<'static, Self>) -> Option<Buf> {
                Some(Buf::$k(b))
            }
        })*
        $(impl Device for $h {
            fn buf(_: &Buf) -> Option<&GpuBuffer<'static, Self>> {
                None
            }
            fn buf_mut(_: &mut Buf) -> Option<&mut GpuBuffer<'static, Self>> {
                None
            }
            fn wrap(_: GpuBuffer<'static, Self>) -> Option<Buf> {
                None
            }
        })*
        impl Buf {
            /// The number of elements.
            pub fn len(&self) -> usize {
                match self {
                    $(Buf::$k(b) => b.len(),)*
                }
            }

            /// The kind of the elements.
            pub fn kind(&self) -> Kind {
                match self {
                    $(Buf::$k(_) => Kind::$k,)*
                }
            }
        }

        /// A zero-filled buffer of `n` elements of `kind`, where that kind lives on the device.
        ///
        /// # Safety
        /// As [`extend`].
        pub unsafe fn zeroed_kind(gpu: &Gpu, kind: Kind, n: usize) -> Option<vkxform::Result<Buf>> {
            // SAFETY: as the caller vouched.
            unsafe {
                match kind {
                    $(Kind::$k => Some(Buf::zeroed::<$t>(gpu, n)),)*
                    _ => None,
                }
            }
        }

        /// A device copy of `n` elements of `kind` at `s`.
        ///
        /// # Safety
        /// As [`extend`]; the slice's memory must be alive.
        pub unsafe fn upload_raw(gpu: &Gpu, s: crate::input::RawSlice) -> Option<vkxform::Result<Buf>> {
            // SAFETY: as the caller vouched; the kind selects the type.
            unsafe {
                match s.kind {
                    $(Kind::$k => Some(Buf::upload::<$t>(gpu, s.get())),)*
                    _ => None,
                }
            }
        }
    };
}

device!(Vec3 => Vec3, Vec3A => Vec3A, Vec4 => Vec4, Quat => Quat, f32 => F32, u32 => U32, Mat4 => Mat4, Mat3 => Mat3;
        host DVec3, DQuat, DMat4, [u8; 4], [u16; 4]);

/// Extends a device value's borrow of its `Gpu` to `'static`.
///
/// # Safety
/// The `Gpu` must be kept alive (in an `Arc`) until the value is dropped.
pub unsafe fn extend<T: bytemuck::Pod>(b: GpuBuffer<'_, T>) -> GpuBuffer<'static, T> {
    // SAFETY: only the lifetime changes; the caller keeps the `Gpu` alive longer.
    unsafe { std::mem::transmute::<GpuBuffer<'_, T>, GpuBuffer<'static, T>>(b) }
}

impl Buf {
    /// A copy of `data` on the device.
    ///
    /// # Safety
    /// As [`extend`].
    pub unsafe fn upload<T: Device>(gpu: &Gpu, data: &[T]) -> vkxform::Result<Buf> {
        // SAFETY: as the caller vouched.
        let b = unsafe { extend(gpu.buffer_from(data)?) };
        Ok(T::wrap(b).expect("only device kinds are uploaded"))
    }

    /// A zero-filled buffer of `n` elements.
    ///
    /// # Safety
    /// As [`extend`].
    pub unsafe fn zeroed<T: Device>(gpu: &Gpu, n: usize) -> vkxform::Result<Buf> {
        // SAFETY: as the caller vouched.
        let b = unsafe { extend(gpu.buffer::<T>(n)?) };
        Ok(T::wrap(b).expect("only device kinds are allocated"))
    }
}

/// The message of a device object's `__reduce__`.
fn not_picklable(what: &str, instead: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "a {what} lives in device memory and cannot be pickled; pickle {instead} instead, and upload it again where it is unpickled"
    ))
}

/// An array that stays on the device: made by `Gpu.array` or returned by a call whose inputs
/// were device arrays; usable wherever an array is, and as `out=`. `numpy()` reads it back.
#[pyclass(frozen, module = "vkxform", name = "GpuArray")]
pub struct GpuArray {
    /// The buffer, locked by the calls that use it.
    pub buf: ForkSafe<RwLock<Buf>>,
    /// What one element is.
    pub kind: Kind,
    /// Leading dimensions.
    pub lead: Vec<usize>,
    /// Declared last: dropped after `buf`.
    pub gpu: ForkSafe<Arc<Gpu>>,
}

impl GpuArray {
    /// A new device array holding `buf`.
    pub fn new(buf: Buf, lead: Vec<usize>, gpu: Arc<Gpu>) -> GpuArray {
        GpuArray {
            kind: buf.kind(),
            buf: ForkSafe::new(RwLock::new(buf)),
            lead,
            gpu: ForkSafe::new(gpu),
        }
    }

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

    /// Fails in a process forked from the one that made it.
    pub fn check(&self, py: Python<'_>) -> PyResult<()> {
        self.gpu.owner().check(py, "GpuArray")
    }
}

fn read_back<'py, T: Device>(py: Python<'py>, a: &GpuArray) -> PyResult<Bound<'py, PyAny>> {
    let v = crate::fork::detach(py, || {
        let b = a.read();
        T::buf(&b).expect("a GpuArray's buffer has its kind").read()
    })
    .py(py)?;
    wrap_vec(py, v, &a.lead)
}

#[pymethods]
impl GpuArray {
    /// The array's shape, as numpy would give it.
    #[getter]
    fn shape<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        pyo3::types::PyTuple::new(py, self.full_shape())
    }

    /// `numpy.float32` (`numpy.uint32` for track indices).
    #[getter]
    fn dtype<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let np = crate::input::np(py)?;
        np.getattr("dtype")?.call1((self.kind.scalar().dtype(),))
    }

    /// What one element is: `"vec3"`, `"quat"`, `"f32"`, `"u32"`, `"mat4"`, `"mat3"`,
    /// `"vec4"` or `"vec3a"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.short()
    }

    /// Number of dimensions.
    #[getter]
    fn ndim(&self) -> usize {
        self.lead.len() + self.kind.item_shape().len()
    }

    /// Number of elements (points, quaternions, matrices...), not floats.
    #[getter]
    fn count(&self) -> usize {
        self.read().len()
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
            self.kind.short(),
            self.gpu.device_info().name
        )
    }

    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable("GpuArray", "its numpy() copy"))
    }

    /// Copies the array back into a new numpy array (matrices in vkxform's column-major per
    /// matrix layout, as every result).
    pub fn numpy<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        crate::errors::guard(py, || {
            let a = slf.get();
            a.check(py)?;
            match a.kind {
                Kind::Vec3 => read_back::<Vec3>(py, a),
                Kind::Vec3A => read_back::<Vec3A>(py, a),
                Kind::Vec4 => read_back::<Vec4>(py, a),
                Kind::Quat => read_back::<Quat>(py, a),
                Kind::F32 => read_back::<f32>(py, a),
                Kind::U32 => read_back::<u32>(py, a),
                Kind::Mat4 => read_back::<Mat4>(py, a),
                Kind::Mat3 => read_back::<Mat3>(py, a),
                k => Err(invalid(
                    py,
                    "a",
                    None,
                    format!("{} is not a device kind", k.short()),
                )),
            }
        })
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
pub struct PyGpuTracks {
    /// The tracks on the device.
    pub tracks: ForkSafe<vkxform::GpuTracks<'static>>,
    /// Declared last: dropped after `tracks`.
    pub gpu: ForkSafe<Arc<Gpu>>,
}

#[pymethods]
impl PyGpuTracks {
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

    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable(
            "GpuTracks",
            "the RotationTracks or TransformTracks it was uploaded from",
        ))
    }
}

/// A skeleton, skin and mesh uploaded once (`Gpu.upload_skin`), for `skin_uploaded_points`
/// and clip evaluation.
#[pyclass(frozen, module = "vkxform", name = "GpuSkin")]
pub struct PyGpuSkin {
    /// The skin on the device.
    pub skin: ForkSafe<vkxform::GpuSkin<'static>>,
    /// Declared last: dropped after `skin`.
    pub gpu: ForkSafe<Arc<Gpu>>,
}

#[pymethods]
impl PyGpuSkin {
    /// Skin joints.
    #[getter]
    fn joints(&self) -> usize {
        self.skin.joints()
    }

    /// Vertices of the mesh.
    #[getter]
    fn vertices(&self) -> usize {
        self.skin.vertices()
    }

    /// Joints (nodes) of the skeleton.
    #[getter]
    fn nodes(&self) -> usize {
        self.skin.skeleton().len()
    }

    /// Whether the mesh has normals (`evaluate_clip_with_normals` needs them).
    #[getter]
    fn has_normals(&self) -> bool {
        self.skin.has_normals()
    }

    fn __repr__(&self) -> String {
        format!(
            "GpuSkin(nodes={}, joints={}, vertices={}, normals={})",
            self.nodes(),
            self.joints(),
            self.vertices(),
            self.has_normals()
        )
    }

    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable(
            "GpuSkin",
            "the Skeleton, Skin and SkinnedMesh it was uploaded from",
        ))
    }
}

/// An animation clip uploaded once (`Gpu.upload_clip`), evaluated by `evaluate_clip` and its
/// relatives.
#[pyclass(frozen, module = "vkxform", name = "GpuClip")]
pub struct PyGpuClip {
    /// The clip on the device.
    pub clip: ForkSafe<vkxform::GpuClip<'static>>,
    /// Declared last: dropped after `clip`.
    pub gpu: ForkSafe<Arc<Gpu>>,
}

#[pymethods]
impl PyGpuClip {
    /// Joints animated.
    #[getter]
    fn joints(&self) -> usize {
        self.clip.joints()
    }

    /// First key time (seconds).
    #[getter]
    fn start(&self) -> f32 {
        self.clip.start()
    }

    /// Last key time (seconds).
    #[getter]
    fn end(&self) -> f32 {
        self.clip.end()
    }

    /// The clip's name.
    #[getter]
    fn name(&self) -> Option<String> {
        self.clip.name().map(str::to_string)
    }

    fn __repr__(&self) -> String {
        format!(
            "GpuClip(name={:?}, joints={}, start={}, end={})",
            self.clip.name(),
            self.joints(),
            self.start(),
            self.end()
        )
    }

    fn __reduce__(&self) -> PyResult<()> {
        Err(not_picklable("GpuClip", "the Clip it was uploaded from"))
    }
}
