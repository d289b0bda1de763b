//! `vkxform.Clip`: an animation clip (glTF's animation) for a skeleton: translation, rotation
//! and scale channels with their own key times and interpolation; a property without a
//! channel holds its rest value.

use crate::errors::{guard, invalid, IntoPy};
use crate::params::interpolation;
use crate::tracks::{read_vec, PyTransformTracks};
use crate::trs::{trs_arg, trs_arrays};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::sync::Arc;
use vkxform::glam::{Quat, Vec3};
use vkxform::{Channel, ChannelData, Clip, Interpolation};

/// An animation clip; ``tracks`` are its ``TransformTracks`` (joint j's rotation, translation
/// and scale are track j), ``Gpu.upload_clip`` puts it on the device for ``evaluate_clip``.
#[pyclass(frozen, module = "vkxform", name = "Clip")]
pub struct PyClip {
    /// The library's clip.
    pub inner: Arc<Clip>,
}

/// The glTF name of an interpolation (`linear` for SLERP and linear).
fn interpolation_name(i: Interpolation) -> &'static str {
    match i {
        Interpolation::Slerp => "linear",
        Interpolation::Nlerp => "nlerp",
        Interpolation::Step => "step",
        Interpolation::CubicSpline => "cubicspline",
    }
}

/// A field of a channel given as a dict or as a tuple
/// `(joint, path, times, values[, interpolation[, in_tangents, out_tangents]])`.
fn field<'py>(item: &Bound<'py, PyAny>, key: &str, pos: usize) -> PyResult<Option<Bound<'py, PyAny>>> {
    if let Ok(d) = item.cast::<PyDict>() {
        return Ok(d.get_item(key)?.filter(|v| !v.is_none()));
    }
    let t: Vec<Bound<'py, PyAny>> = item.extract()?;
    Ok(t.get(pos).filter(|v| !v.is_none()).cloned())
}

fn channel<K: crate::kinds::Item>(
    py: Python<'_>,
    item: &Bound<'_, PyAny>,
    i: usize,
    interp: Interpolation,
) -> PyResult<Channel<K>> {
    let name = |f: &str| format!("channels[{i}].{f}");
    let get = |key: &str, pos: usize| -> PyResult<Bound<'_, PyAny>> {
        field(item, key, pos)?.ok_or_else(|| invalid(py, &name(key), None, "missing"))
    };
    let (_, times) = read_vec::<f32>(py, &get("times", 2)?, &name("times"))?;
    let (_, values) = read_vec::<K>(py, &get("values", 3)?, &name("values"))?;
    if interp != Interpolation::CubicSpline {
        return Ok(Channel::new(times, values, interp));
    }
    let (_, a) = read_vec::<K>(py, &get("in_tangents", 5)?, &name("in_tangents"))?;
    let (_, b) = read_vec::<K>(py, &get("out_tangents", 6)?, &name("out_tangents"))?;
    Ok(Channel::cubic(times, values, a, b))
}

/// The channels of a clip from Python.
fn channels(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Vec<(usize, ChannelData)>> {
    let mut out = Vec::new();
    for (i, item) in obj.try_iter()?.enumerate() {
        let item = item?;
        let joint: usize = field(&item, "joint", 0)?
            .ok_or_else(|| invalid(py, &format!("channels[{i}].joint"), None, "missing"))?
            .extract()
            .map_err(|_| {
                invalid(
                    py,
                    &format!("channels[{i}].joint"),
                    None,
                    "expected a joint index",
                )
            })?;
        let path: String = field(&item, "path", 1)?
            .ok_or_else(|| invalid(py, &format!("channels[{i}].path"), None, "missing"))?
            .extract()?;
        let interp = match field(&item, "interpolation", 4)? {
            Some(s) => interpolation(
                py,
                &s.extract::<String>()?.to_ascii_lowercase(),
                &format!("channels[{i}].interpolation"),
            )?,
            None => Interpolation::Slerp,
        };
        let data = match path.as_str() {
            "rotation" => ChannelData::Rotation(channel::<Quat>(py, &item, i, interp)?),
            "translation" => ChannelData::Translation(channel::<Vec3>(py, &item, i, interp)?),
            "scale" => ChannelData::Scale(channel::<Vec3>(py, &item, i, interp)?),
            other => {
                return Err(invalid(
                    py,
                    &format!("channels[{i}].path"),
                    None,
                    format!("expected \"translation\", \"rotation\" or \"scale\", got {other:?}"),
                ))
            }
        };
        out.push((joint, data));
    }
    Ok(out)
}

fn f32s<'py>(py: Python<'py>, v: &[f32], width: usize) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_slice(py, v);
    if width == 1 {
        return Ok(a.into_any());
    }
    Ok(a.reshape([v.len() / width, width])?.into_any())
}

/// One channel as the dict the constructor takes.
fn channel_dict<'py, K: bytemuck::Pod>(
    py: Python<'py>,
    joint: usize,
    path: &str,
    c: &Channel<K>,
    width: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("joint", joint)?;
    d.set_item("path", path)?;
    d.set_item("times", f32s(py, &c.times, 1)?)?;
    d.set_item("values", f32s(py, bytemuck::cast_slice(&c.values), width)?)?;
    d.set_item("interpolation", interpolation_name(c.interpolation))?;
    if let Some((a, b)) = &c.tangents {
        d.set_item("in_tangents", f32s(py, bytemuck::cast_slice(a), width)?)?;
        d.set_item("out_tangents", f32s(py, bytemuck::cast_slice(b), width)?)?;
    }
    Ok(d)
}

#[pymethods]
impl PyClip {
    /// rest: the rest pose of every joint, ``(translations (J, 3), rotations (J, 4), scales
    /// (J, 3))``; channels: a list of dicts ``{"joint", "path": "translation" | "rotation" |
    /// "scale", "times", "values", "interpolation": "linear" | "step" | "cubicspline" (with
    /// "in_tangents" and "out_tangents") | "nlerp"}`` (or tuples in that order).
    #[new]
    #[pyo3(signature = (rest, channels, name=None))]
    fn new(
        py: Python<'_>,
        rest: &Bound<'_, PyAny>,
        channels: &Bound<'_, PyAny>,
        name: Option<String>,
    ) -> PyResult<Self> {
        guard(py, || {
            let rest = trs_arg(py, rest, "rest")?;
            if rest.1.len() != 1 {
                return Err(invalid(
                    py,
                    "rest",
                    None,
                    "expected one transform per joint, (J, ...)",
                ));
            }
            let ch = self::channels(py, channels)?;
            let clip = crate::fork::detach(py, || Clip::new(name, &rest.0, &ch)).py(py)?;
            Ok(PyClip {
                inner: Arc::new(clip),
            })
        })
    }

    /// The clip's name.
    #[getter]
    fn name(&self) -> Option<String> {
        self.inner.name().map(str::to_string)
    }

    /// Joints animated (the skeleton's).
    #[getter]
    fn joints(&self) -> usize {
        self.inner.joints()
    }

    /// First key time of any channel (seconds).
    #[getter]
    fn start(&self) -> f32 {
        self.inner.start()
    }

    /// Last key time of any channel.
    #[getter]
    fn end(&self) -> f32 {
        self.inner.end()
    }

    /// ``end - start``.
    #[getter]
    fn duration(&self) -> f32 {
        self.inner.duration()
    }

    /// The clip's tracks, for ``Gpu.sample_poses`` (local poses T R S of every joint).
    #[getter]
    fn tracks(slf: &Bound<'_, Self>) -> PyTransformTracks {
        PyTransformTracks::of_clip(slf.clone().unbind(), slf.get().inner.tracks())
    }

    /// The interpolations the animated channels use, each once ("linear", "step",
    /// "cubicspline", "nlerp").
    #[getter]
    fn interpolations(&self) -> Vec<&'static str> {
        self.inner
            .interpolations_used()
            .into_iter()
            .map(interpolation_name)
            .collect()
    }

    /// The rest pose: (translations, rotations, scales).
    #[getter]
    fn rest<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        trs_arrays(py, self.inner.source().0)
    }

    /// The channels, as the constructor takes them.
    #[getter]
    fn channels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (j, data) in self.inner.source().1 {
            list.append(match data {
                ChannelData::Rotation(c) => channel_dict(py, *j, "rotation", c, 4)?,
                ChannelData::Translation(c) => channel_dict(py, *j, "translation", c, 3)?,
                ChannelData::Scale(c) => channel_dict(py, *j, "scale", c, 3)?,
            })?;
        }
        Ok(list)
    }

    fn __repr__(&self) -> String {
        format!(
            "Clip(name={:?}, joints={}, start={}, end={})",
            self.inner.name(),
            self.inner.joints(),
            self.inner.start(),
            self.inner.end()
        )
    }

    /// Pickles as its rest pose, channels and name (the same clip, bit for bit).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let c = slf.get();
        let (t, r, s) = c.rest(py)?;
        let rest = PyTuple::new(py, [t, r, s])?;
        let args = PyTuple::new(
            py,
            [
                rest.into_any(),
                c.channels(py)?.into_any(),
                c.name().into_pyobject(py)?.into_any(),
            ],
        )?;
        Ok((slf.get_type().into_any(), args))
    }
}
