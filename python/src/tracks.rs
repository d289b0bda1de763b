//! Keyframe tracks: `RotationTracks`, `Vec3Tracks`, `TransformTracks`.
//!
//! Each keeps the keys it was built from, so that it pickles (for Ray and Dask workers) into
//! exactly the tracks it is: building validates and normalises, and building again from the
//! normalised keys could move a key by an ulp.

use crate::clip::PyClip;
use crate::errors::{guard, invalid, IntoPy};
use crate::input::{host_arg, Counters};
use crate::kinds::{Item, Kind};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::sync::Arc;
use vkxform::glam::{Quat, Vec3};
use vkxform::{RotationTracks, TransformTracks, Vec3Tracks};

/// The elements of an array-like as a `Vec` of `T`, converted as needed.
pub fn read_vec<T: Item>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<(Vec<usize>, Vec<T>)> {
    let h = host_arg(py, obj, name, T::KIND, false, &Counters::default())?;
    // SAFETY: `T` is the type of its kind; `h` is alive here.
    let v = unsafe { h.raw().get::<T>() }.to_vec();
    Ok((h.lead.clone(), v))
}

/// `(times, keys)` pairs of tracks.
pub type Pairs<K> = Vec<(Vec<f32>, Vec<K>)>;

/// `(times, keys)` pairs from a sequence, converted.
fn read_pairs<T: Item>(py: Python<'_>, tracks: &Bound<'_, PyAny>) -> PyResult<Pairs<T>> {
    let mut pairs = Vec::new();
    for (i, item) in tracks.try_iter()?.enumerate() {
        let item = item?;
        let (times, keys): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item
            .extract()
            .map_err(|_| invalid(py, &format!("tracks[{i}]"), None, "expected a (times, keys) pair"))?;
        let (tl, t) = read_vec::<f32>(py, &times, &format!("tracks[{i}].times"))?;
        if tl.len() != 1 {
            return Err(invalid(
                py,
                &format!("tracks[{i}].times"),
                None,
                "expected a 1-D array of key times",
            ));
        }
        let (kl, k) = read_vec::<T>(py, &keys, &format!("tracks[{i}].keys"))?;
        if kl.len() != 1 {
            return Err(invalid(
                py,
                &format!("tracks[{i}].keys"),
                None,
                format!("expected {} keys", T::KIND.shape_text()),
            ));
        }
        pairs.push((t, k));
    }
    Ok(pairs)
}

/// Pairs from `times` ((K,) shared by all, or (T, K)) and `keys` ((T, K, ...)).
fn read_arrays<T: Item>(
    py: Python<'_>,
    times: &Bound<'_, PyAny>,
    keys: &Bound<'_, PyAny>,
) -> PyResult<Pairs<T>> {
    let (kl, k) = read_vec::<T>(py, keys, "keys")?;
    let [ntracks, nkeys] = kl[..] else {
        return Err(invalid(
            py,
            "keys",
            None,
            format!(
                "expected (tracks, keys{})",
                if T::KIND == Kind::Quat { ", 4" } else { ", 3" }
            ),
        ));
    };
    let (tl, t) = read_vec::<f32>(py, times, "times")?;
    let shared = match tl[..] {
        [n] if n == nkeys => true,
        [a, b] if a == ntracks && b == nkeys => false,
        _ => {
            return Err(invalid(
                py,
                "times",
                None,
                format!("expected ({nkeys},) or ({ntracks}, {nkeys}) to match keys, got {tl:?}"),
            ))
        }
    };
    Ok((0..ntracks)
        .map(|i| {
            let ts = if shared {
                t.clone()
            } else {
                t[i * nkeys..(i + 1) * nkeys].to_vec()
            };
            (ts, k[i * nkeys..(i + 1) * nkeys].to_vec())
        })
        .collect())
}

fn f32_array<'py>(py: Python<'py>, v: &[f32], width: usize) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_slice(py, v);
    if width == 1 {
        return Ok(a.into_any());
    }
    Ok(a.reshape([v.len() / width, width])?.into_any())
}

/// The source pairs as a Python list of `(times, keys)` arrays, for `__reduce__`.
fn pairs_list<'py, K: bytemuck::Pod>(
    py: Python<'py>,
    pairs: &Pairs<K>,
    width: usize,
) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for (t, k) in pairs {
        let flat: &[f32] = bytemuck::cast_slice(k);
        list.append((f32_array(py, t, 1)?, f32_array(py, flat, width)?))?;
    }
    Ok(list)
}

/// Rotation keyframe tracks, validated once: each track's times finite and strictly
/// increasing, keys (x, y, z, w) finite and non-zero; keys are normalised and each one's
/// hemisphere fixed against the previous one, so sampling never takes the long arc.
#[pyclass(frozen, module = "vkxform", name = "RotationTracks")]
pub struct PyRotationTracks {
    /// The library's tracks.
    pub inner: Arc<RotationTracks>,
    source: Arc<Pairs<Quat>>,
}

impl PyRotationTracks {
    fn build(py: Python<'_>, pairs: Pairs<Quat>) -> PyResult<Self> {
        let t = crate::fork::detach(py, || {
            RotationTracks::new(pairs.iter().map(|(t, k)| (&t[..], &k[..])))
        })
        .py(py)?;
        Ok(PyRotationTracks {
            inner: Arc::new(t),
            source: Arc::new(pairs),
        })
    }
}

#[pymethods]
impl PyRotationTracks {
    /// tracks: a sequence of ``(times, keys)`` pairs, one per track: ``times`` (K,),
    /// ``keys`` (K, 4) or a ``Rotation`` of K rotations.
    #[new]
    fn new(py: Python<'_>, tracks: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(py, || Self::build(py, read_pairs::<Quat>(py, tracks)?))
    }

    /// Tracks of equally many keys from arrays: ``times`` (K,) shared by every track or
    /// (T, K), ``keys`` (T, K, 4).
    #[staticmethod]
    fn from_arrays(py: Python<'_>, times: &Bound<'_, PyAny>, keys: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(py, || Self::build(py, read_arrays::<Quat>(py, times, keys)?))
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Total number of keys.
    #[getter]
    fn key_count(&self) -> usize {
        self.inner.key_count()
    }

    /// Track ``i``'s times and keys (normalised, hemisphere-fixed), as new arrays.
    fn track<'py>(&self, py: Python<'py>, i: usize) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (t, k) = self
            .inner
            .track(i)
            .ok_or_else(|| invalid(py, "i", Some(i), format!("there are {} tracks", self.inner.len())))?;
        Ok((f32_array(py, t, 1)?, f32_array(py, bytemuck::cast_slice(k), 4)?))
    }

    fn __repr__(&self) -> String {
        format!(
            "RotationTracks(tracks={}, keys={})",
            self.inner.len(),
            self.inner.key_count()
        )
    }

    /// Pickles as the keys it was built from (the same tracks, bit for bit).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyList>,))> {
        let py = slf.py();
        Ok((
            slf.get_type().into_any(),
            (pairs_list(py, &slf.get().source, 4)?,),
        ))
    }
}

/// Translation or scale keyframe tracks (finite values), validated as ``RotationTracks``.
#[pyclass(frozen, module = "vkxform", name = "Vec3Tracks")]
pub struct PyVec3Tracks {
    /// The library's tracks.
    pub inner: Arc<Vec3Tracks>,
    source: Arc<Pairs<Vec3>>,
}

impl PyVec3Tracks {
    fn build(py: Python<'_>, pairs: Pairs<Vec3>) -> PyResult<Self> {
        let t = crate::fork::detach(py, || {
            Vec3Tracks::new(pairs.iter().map(|(t, k)| (&t[..], &k[..])))
        })
        .py(py)?;
        Ok(PyVec3Tracks {
            inner: Arc::new(t),
            source: Arc::new(pairs),
        })
    }
}

#[pymethods]
impl PyVec3Tracks {
    /// tracks: a sequence of ``(times, values)`` pairs: ``times`` (K,), ``values`` (K, 3).
    #[new]
    fn new(py: Python<'_>, tracks: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(py, || Self::build(py, read_pairs::<Vec3>(py, tracks)?))
    }

    /// Tracks of equally many keys: ``times`` (K,) or (T, K), ``values`` (T, K, 3).
    #[staticmethod]
    fn from_arrays(py: Python<'_>, times: &Bound<'_, PyAny>, values: &Bound<'_, PyAny>) -> PyResult<Self> {
        guard(py, || Self::build(py, read_arrays::<Vec3>(py, times, values)?))
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Total number of keys.
    #[getter]
    fn key_count(&self) -> usize {
        self.inner.key_count()
    }

    /// Track ``i``'s times and values, as new arrays.
    fn track<'py>(&self, py: Python<'py>, i: usize) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (t, k) = self
            .inner
            .track(i)
            .ok_or_else(|| invalid(py, "i", Some(i), format!("there are {} tracks", self.inner.len())))?;
        Ok((f32_array(py, t, 1)?, f32_array(py, bytemuck::cast_slice(k), 3)?))
    }

    fn __repr__(&self) -> String {
        format!(
            "Vec3Tracks(tracks={}, keys={})",
            self.inner.len(),
            self.inner.key_count()
        )
    }

    /// Pickles as the values it was built from.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyList>,))> {
        let py = slf.py();
        Ok((
            slf.get_type().into_any(),
            (pairs_list(py, &slf.get().source, 3)?,),
        ))
    }
}

/// Where transform tracks came from, for pickling.
enum Source {
    Channels(Py<PyRotationTracks>, Py<PyVec3Tracks>, Py<PyVec3Tracks>),
    Clip(Py<PyClip>),
}

/// Rotation, translation and scale channels of the same tracks (e.g. joints), each with its
/// own key times; ``sample_poses`` builds ``T * R * S`` from them.
#[pyclass(frozen, module = "vkxform", name = "TransformTracks")]
pub struct PyTransformTracks {
    /// The library's tracks.
    pub inner: Arc<TransformTracks>,
    /// Their rotation channel (what `sample_tracks` samples).
    pub rotations: Arc<RotationTracks>,
    source: Source,
}

impl PyTransformTracks {
    /// The tracks of a clip.
    pub fn of_clip(clip: Py<PyClip>, inner: &TransformTracks) -> Self {
        PyTransformTracks {
            rotations: Arc::new(inner.rotations().clone()),
            inner: Arc::new(inner.clone()),
            source: Source::Clip(clip),
        }
    }
}

#[pymethods]
impl PyTransformTracks {
    /// All three must have the same number of tracks.
    #[new]
    fn new(
        py: Python<'_>,
        rotations: Bound<'_, PyRotationTracks>,
        translations: Bound<'_, PyVec3Tracks>,
        scales: Bound<'_, PyVec3Tracks>,
    ) -> PyResult<Self> {
        guard(py, || {
            let (r, t, s) = (rotations.get(), translations.get(), scales.get());
            let tt =
                TransformTracks::new((*r.inner).clone(), (*t.inner).clone(), (*s.inner).clone()).py(py)?;
            Ok(PyTransformTracks {
                inner: Arc::new(tt),
                rotations: r.inner.clone(),
                source: Source::Channels(rotations.unbind(), translations.unbind(), scales.unbind()),
            })
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The rotation channel, as ``RotationTracks``.
    #[getter]
    fn rotations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.source {
            Source::Channels(r, _, _) => Ok(r.bind(py).clone().into_any()),
            Source::Clip(_) => {
                // A clip's rotation tracks, with their (normalised) keys as the source.
                let r = &self.rotations;
                let pairs = (0..r.len())
                    .filter_map(|i| r.track(i).map(|(t, k)| (t.to_vec(), k.to_vec())))
                    .collect();
                let t = PyRotationTracks {
                    inner: r.clone(),
                    source: Arc::new(pairs),
                };
                Ok(Bound::new(py, t)?.into_any())
            }
        }
    }

    fn __repr__(&self) -> String {
        format!("TransformTracks(tracks={})", self.inner.len())
    }

    /// Pickles as its channels (or its clip).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, pyo3::types::PyTuple>)> {
        let py = slf.py();
        match &slf.get().source {
            Source::Channels(r, t, s) => Ok((
                slf.get_type().into_any(),
                pyo3::types::PyTuple::new(
                    py,
                    [r.bind(py).as_any(), t.bind(py).as_any(), s.bind(py).as_any()],
                )?,
            )),
            Source::Clip(c) => Ok((
                py.import("operator")?.getattr("attrgetter")?.call1(("tracks",))?,
                pyo3::types::PyTuple::new(py, [c.bind(py).as_any()])?,
            )),
        }
    }
}
