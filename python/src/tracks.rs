//! Keyframe tracks: `RotationTracks`, `Vec3Tracks`, `TransformTracks`.

use crate::arrays::{host_arg, Counters, Kind};
use crate::errors::{invalid, IntoPy};
use numpy::PyArray1;
use pyo3::prelude::*;
use std::sync::Arc;
use vkxform::glam::{Quat, Vec3};
use vkxform::{Extrapolation, Interpolation, RotationTracks, SampleOptions, TransformTracks, Vec3Tracks};

/// Parses the interpolation and extrapolation names.
pub fn sample_options(py: Python<'_>, interpolation: &str, extrapolation: &str) -> PyResult<SampleOptions> {
    let interpolation = match interpolation {
        "slerp" => Interpolation::Slerp,
        "nlerp" => Interpolation::Nlerp,
        "step" => Interpolation::Step,
        other => {
            return Err(invalid(
                py,
                "interpolation",
                None,
                format!("expected \"slerp\", \"nlerp\" or \"step\", got {other:?}"),
            ))
        }
    };
    let extrapolation = match extrapolation {
        "clamp" => Extrapolation::Clamp,
        "loop" => Extrapolation::Loop,
        other => {
            return Err(invalid(
                py,
                "extrapolation",
                None,
                format!("expected \"clamp\" or \"loop\", got {other:?}"),
            ))
        }
    };
    Ok(SampleOptions {
        interpolation,
        extrapolation,
    })
}

/// The elements of an array-like as a `Vec` of `T` (of `kind`), converted as needed.
fn read_vec<T: bytemuck::Pod>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    kind: Kind,
) -> PyResult<(Vec<usize>, Vec<T>)> {
    let h = host_arg(py, obj, name, kind, false, &Counters::default())?;
    // SAFETY: `T` is the type of `kind` (the callers pair them); `h` is alive here.
    let v = unsafe { h.raw().get::<T>() }.to_vec();
    Ok((h.lead.clone(), v))
}

/// `(times, keys)` pairs from a sequence, converted.
fn read_pairs<T: bytemuck::Pod>(
    py: Python<'_>,
    tracks: &Bound<'_, PyAny>,
    kind: Kind,
) -> PyResult<Vec<(Vec<f32>, Vec<T>)>> {
    let mut pairs = Vec::new();
    for (i, item) in tracks.try_iter()?.enumerate() {
        let item = item?;
        let (times, keys): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item
            .extract()
            .map_err(|_| invalid(py, &format!("tracks[{i}]"), None, "expected a (times, keys) pair"))?;
        let (tl, t) = read_vec::<f32>(py, &times, &format!("tracks[{i}].times"), Kind::F32)?;
        if tl.len() != 1 {
            return Err(invalid(
                py,
                &format!("tracks[{i}].times"),
                None,
                "expected a 1-D array of key times",
            ));
        }
        let (kl, k) = read_vec::<T>(py, &keys, &format!("tracks[{i}].keys"), kind)?;
        if kl.len() != 1 {
            return Err(invalid(
                py,
                &format!("tracks[{i}].keys"),
                None,
                format!("expected {} keys", kind.shape_text()),
            ));
        }
        pairs.push((t, k));
    }
    Ok(pairs)
}

/// Pairs from `times` ((K,) shared by all, or (T, K)) and `keys` ((T, K, ...)).
fn read_arrays<T: bytemuck::Pod>(
    py: Python<'_>,
    times: &Bound<'_, PyAny>,
    keys: &Bound<'_, PyAny>,
    kind: Kind,
) -> PyResult<Vec<(Vec<f32>, Vec<T>)>> {
    let (kl, k) = read_vec::<T>(py, keys, "keys", kind)?;
    let [ntracks, nkeys] = kl[..] else {
        return Err(invalid(
            py,
            "keys",
            None,
            format!(
                "expected (tracks, keys{}) ",
                if kind == Kind::Quat { ", 4" } else { ", 3" }
            ),
        ));
    };
    let (tl, t) = read_vec::<f32>(py, times, "times", Kind::F32)?;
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

fn f32_array<'py>(py: Python<'py>, v: &[f32]) -> Bound<'py, PyAny> {
    PyArray1::from_slice(py, v).into_any()
}

/// Rotation keyframe tracks, validated once: each track's times finite and strictly
/// increasing, keys (x, y, z, w) finite and non-zero; keys are normalised and each one's
/// hemisphere fixed against the previous one, so sampling never takes the long arc.
#[pyclass(frozen, module = "vkxform", name = "RotationTracks")]
pub struct PyRotationTracks {
    pub inner: Arc<RotationTracks>,
}

#[pymethods]
impl PyRotationTracks {
    /// tracks: a sequence of ``(times, keys)`` pairs, one per track: ``times`` (K,),
    /// ``keys`` (K, 4) or a ``Rotation`` of K rotations.
    #[new]
    fn new(py: Python<'_>, tracks: &Bound<'_, PyAny>) -> PyResult<Self> {
        let pairs = read_pairs::<Quat>(py, tracks, Kind::Quat)?;
        let t = py
            .detach(|| RotationTracks::new(pairs.iter().map(|(t, k)| (&t[..], &k[..]))))
            .py(py)?;
        Ok(PyRotationTracks { inner: Arc::new(t) })
    }

    /// Tracks of equally many keys from arrays: ``times`` (K,) shared by every track or
    /// (T, K), ``keys`` (T, K, 4).
    #[staticmethod]
    fn from_arrays(py: Python<'_>, times: &Bound<'_, PyAny>, keys: &Bound<'_, PyAny>) -> PyResult<Self> {
        let pairs = read_arrays::<Quat>(py, times, keys, Kind::Quat)?;
        let t = py
            .detach(|| RotationTracks::new(pairs.iter().map(|(t, k)| (&t[..], &k[..]))))
            .py(py)?;
        Ok(PyRotationTracks { inner: Arc::new(t) })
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
        let flat: &[f32] = bytemuck::cast_slice(k);
        Ok((
            f32_array(py, t),
            f32_array(py, flat).call_method1("reshape", ((k.len(), 4),))?,
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "RotationTracks(tracks={}, keys={})",
            self.inner.len(),
            self.inner.key_count()
        )
    }
}

/// Translation or scale keyframe tracks (finite values), validated as ``RotationTracks``.
#[pyclass(frozen, module = "vkxform", name = "Vec3Tracks")]
pub struct PyVec3Tracks {
    pub inner: Arc<Vec3Tracks>,
}

#[pymethods]
impl PyVec3Tracks {
    /// tracks: a sequence of ``(times, values)`` pairs: ``times`` (K,), ``values`` (K, 3).
    #[new]
    fn new(py: Python<'_>, tracks: &Bound<'_, PyAny>) -> PyResult<Self> {
        let pairs = read_pairs::<Vec3>(py, tracks, Kind::Vec3)?;
        let t = py
            .detach(|| Vec3Tracks::new(pairs.iter().map(|(t, k)| (&t[..], &k[..]))))
            .py(py)?;
        Ok(PyVec3Tracks { inner: Arc::new(t) })
    }

    /// Tracks of equally many keys: ``times`` (K,) or (T, K), ``values`` (T, K, 3).
    #[staticmethod]
    fn from_arrays(py: Python<'_>, times: &Bound<'_, PyAny>, values: &Bound<'_, PyAny>) -> PyResult<Self> {
        let pairs = read_arrays::<Vec3>(py, times, values, Kind::Vec3)?;
        let t = py
            .detach(|| Vec3Tracks::new(pairs.iter().map(|(t, k)| (&t[..], &k[..]))))
            .py(py)?;
        Ok(PyVec3Tracks { inner: Arc::new(t) })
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
        let flat: &[f32] = bytemuck::cast_slice(k);
        Ok((
            f32_array(py, t),
            f32_array(py, flat).call_method1("reshape", ((k.len(), 3),))?,
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "Vec3Tracks(tracks={}, keys={})",
            self.inner.len(),
            self.inner.key_count()
        )
    }
}

/// Rotation, translation and scale channels of the same tracks (e.g. joints), each with its
/// own key times; ``sample_poses`` builds ``T * R * S`` from them.
#[pyclass(frozen, module = "vkxform", name = "TransformTracks")]
pub struct PyTransformTracks {
    pub inner: Arc<TransformTracks>,
    pub rotations: Arc<RotationTracks>,
}

#[pymethods]
impl PyTransformTracks {
    /// All three must have the same number of tracks.
    #[new]
    fn new(
        py: Python<'_>,
        rotations: PyRef<'_, PyRotationTracks>,
        translations: PyRef<'_, PyVec3Tracks>,
        scales: PyRef<'_, PyVec3Tracks>,
    ) -> PyResult<Self> {
        let t = TransformTracks::new(
            (*rotations.inner).clone(),
            (*translations.inner).clone(),
            (*scales.inner).clone(),
        )
        .py(py)?;
        Ok(PyTransformTracks {
            inner: Arc::new(t),
            rotations: rotations.inner.clone(),
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The rotation channel.
    #[getter]
    fn rotations(&self) -> PyRotationTracks {
        PyRotationTracks {
            inner: self.rotations.clone(),
        }
    }

    fn __repr__(&self) -> String {
        format!("TransformTracks(tracks={})", self.inner.len())
    }
}
