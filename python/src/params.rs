//! Converters of the non-stream parameters: one per parameter type of the operation table
//! (a matrix, a quaternion, an axis change, a skeleton, options, tracks, uploaded data).
//!
//! Each [`ParamType`] says which Python values it takes and which keyword-only arguments it
//! spreads into (`opts: SampleOptions` is also `interpolation=` and `extrapolation=`); the
//! methods and stubs are written from that.

use crate::anim::PySkeleton;
use crate::errors::invalid;
use crate::input::{is_rotation, np};
use crate::kinds::shape_text;
use crate::resident::{GpuArray, PyGpuClip, PyGpuSkin, PyGpuTracks};
use crate::tracks::{PyRotationTracks, PyTransformTracks};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;
use vkxform::glam::{DMat4, DQuat, Mat4, Quat};
use vkxform::{
    AxisChange, ClipOptions, Extrapolation, HierarchyScheme, Interpolation, RotationTracks, SampleOptions,
    Skeleton, SkinMethod, SkinOptions, TransformTracks,
};

/// The type of a non-stream parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamType {
    /// One 4x4 matrix used as `M @ p` (float32 on the device).
    Mat4,
    /// One 4x4 matrix in double precision.
    DMat4,
    /// One quaternion (x, y, z, w).
    Quat,
    /// One quaternion in double precision.
    DQuat,
    /// A change of axis convention.
    AxisChange,
    /// A joint hierarchy.
    Skeleton,
    /// Skinning options (method, instances).
    SkinOptions,
    /// Sampling options (interpolation, extrapolation).
    SampleOptions,
    /// Clip evaluation options (method, extrapolation, hierarchy scheme).
    ClipOptions,
    /// Rotation keyframe tracks.
    RotationTracks,
    /// Transform keyframe tracks.
    TransformTracks,
    /// Tracks uploaded with `Gpu.upload_tracks`.
    GpuTracks,
    /// A skeleton, skin and mesh uploaded with `Gpu.upload_skin`.
    GpuSkin,
    /// A clip uploaded with `Gpu.upload_clip`.
    GpuClip,
    /// A device array of 4x4 matrices (`Gpu.array(ms, kind="mat4")` or a device result).
    GpuMat4,
}

impl ParamType {
    /// The library's type name.
    pub fn name(self) -> &'static str {
        match self {
            ParamType::Mat4 => "&Mat4",
            ParamType::DMat4 => "&DMat4",
            ParamType::Quat => "Quat",
            ParamType::DQuat => "DQuat",
            ParamType::AxisChange => "&AxisChange",
            ParamType::Skeleton => "&Skeleton",
            ParamType::SkinOptions => "SkinOptions",
            ParamType::SampleOptions => "SampleOptions",
            ParamType::ClipOptions => "ClipOptions",
            ParamType::RotationTracks => "&RotationTracks",
            ParamType::TransformTracks => "&TransformTracks",
            ParamType::GpuTracks => "&GpuTracks",
            ParamType::GpuSkin => "&GpuSkin",
            ParamType::GpuClip => "&GpuClip",
            ParamType::GpuMat4 => "&GpuBuffer<Mat4>",
        }
    }

    /// The Python type the stubs give it.
    pub fn python(self) -> &'static str {
        match self {
            ParamType::Mat4 | ParamType::DMat4 => "MatrixLike",
            ParamType::Quat | ParamType::DQuat => "QuatLike",
            ParamType::AxisChange => "AxisChangeLike",
            ParamType::Skeleton => "Union[Skeleton, npt.ArrayLike]",
            ParamType::SkinOptions | ParamType::SampleOptions | ParamType::ClipOptions => {
                "Optional[Union[str, Dict[str, Any]]]"
            }
            ParamType::RotationTracks => "Union[RotationTracks, TransformTracks]",
            ParamType::TransformTracks => "TransformTracks",
            ParamType::GpuTracks => "GpuTracks",
            ParamType::GpuSkin => "GpuSkin",
            ParamType::GpuClip => "GpuClip",
            ParamType::GpuMat4 => "GpuArray",
        }
    }

    /// Whether the parameter may be left out (`None`: the defaults).
    pub fn optional(self) -> bool {
        matches!(
            self,
            ParamType::SkinOptions | ParamType::SampleOptions | ParamType::ClipOptions
        )
    }

    /// The keyword-only arguments it spreads into, with their Python defaults.
    pub fn keywords(self) -> &'static [(&'static str, &'static str)] {
        match self {
            ParamType::SampleOptions => &[("interpolation", "'slerp'"), ("extrapolation", "'clamp'")],
            ParamType::SkinOptions => &[("method", "'linear'"), ("instances", "None")],
            ParamType::ClipOptions => &[
                ("method", "'linear'"),
                ("extrapolation", "'clamp'"),
                ("hierarchy", "'auto'"),
            ],
            _ => &[],
        }
    }
}

/// A converted parameter.
/// (One variant per [`ParamType`], of the same name.)
pub enum Param {
    /// A matrix.
    Mat4(Mat4),
    /// A matrix in double precision.
    DMat4(DMat4),
    /// A quaternion.
    Quat(Quat),
    /// A quaternion in double precision.
    DQuat(DQuat),
    /// An axis change.
    AxisChange(AxisChange),
    /// A skeleton.
    Skeleton(Arc<Skeleton>),
    /// Skinning options.
    SkinOptions(SkinOptions),
    /// Sampling options.
    SampleOptions(SampleOptions),
    /// Clip options.
    ClipOptions(ClipOptions),
    /// Rotation tracks.
    RotationTracks(Arc<RotationTracks>),
    /// Transform tracks.
    TransformTracks(Arc<TransformTracks>),
    /// Uploaded tracks.
    GpuTracks(Py<PyGpuTracks>),
    /// An uploaded skin.
    GpuSkin(Py<PyGpuSkin>),
    /// An uploaded clip.
    GpuClip(Py<PyGpuClip>),
    /// Device matrices.
    GpuMat4(Py<GpuArray>),
}

/// One 4x4 matrix used as `M @ p` (a (4, 4), (3, 4) or (3, 3) array, or a `Rotation`), as
/// rows in float64.
fn matrix_rows(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[[f64; 4]; 4]> {
    let obj = if is_rotation(obj) && obj.hasattr("as_matrix")? {
        obj.call_method0("as_matrix")?
    } else {
        obj.clone()
    };
    let np = np(py)?;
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
    let mut m = [[0.0f64; 4]; 4];
    m[3][3] = 1.0;
    for (i, r) in rows.iter().enumerate() {
        for (j, v) in r.iter().enumerate() {
            m[i][j] = *v;
        }
    }
    Ok(m)
}

/// One matrix as glam's column-major `DMat4` (numpy's rows are glam's rows).
pub fn dmat4_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<DMat4> {
    Ok(DMat4::from_cols_array_2d(&matrix_rows(py, obj, name)?).transpose())
}

/// One matrix as glam's column-major `Mat4`.
pub fn mat4_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Mat4> {
    Ok(dmat4_arg(py, obj, name)?.as_mat4())
}

/// One quaternion (x, y, z, w), from a (4,) array or a single `Rotation`, in float64.
pub fn dquat_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, each: &str) -> PyResult<DQuat> {
    let obj = if is_rotation(obj) {
        obj.call_method0("as_quat")?
    } else {
        obj.clone()
    };
    let np = np(py)?;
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
            format!(
                "expected one quaternion (x, y, z, w) of shape (4,), got shape {}; for one per vector use {each}",
                shape_text(&shape)
            ),
        ));
    }
    let v: Vec<f64> = a.call_method1("reshape", (4,))?.extract()?;
    Ok(DQuat::from_xyzw(v[0], v[1], v[2], v[3]))
}

/// One quaternion in float32.
pub fn quat_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, each: &str) -> PyResult<Quat> {
    Ok(dquat_arg(py, obj, name, each)?.as_quat())
}

/// An axis change: `(from, to)` (each a preset such as "blender" or signed axes "x,-z,y"),
/// or a signed-permutation matrix.
fn axis_change(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<AxisChange> {
    if let Ok((from, to)) = obj.extract::<(String, String)>() {
        let parse = |s: &str| -> PyResult<vkxform::Axes> {
            s.parse::<vkxform::Axes>().map_err(|e| match e {
                vkxform::Error::InvalidInput { reason, .. } => invalid(py, name, None, reason),
                e => crate::errors::to_py(py, e),
            })
        };
        return Ok(parse(&from)?.to(&parse(&to)?));
    }
    let m = dmat4_arg(py, obj, name).map_err(|_| {
        invalid(
            py,
            name,
            None,
            "expected (from, to) axis conventions such as (\"blender\", \"gltf\") or a signed permutation matrix",
        )
    })?;
    AxisChange::from_dmat4(&m).ok_or_else(|| {
        invalid(
            py,
            name,
            None,
            "the matrix is not a signed permutation (an axis change)",
        )
    })
}

/// A string option of `dict`/keywords: `obj` itself when it is a string.
fn option<'py>(
    opts: Option<&Bound<'py, PyAny>>,
    extra: Option<&Bound<'py, PyDict>>,
    key: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    if let Some(o) = opts {
        if let Ok(d) = o.cast::<PyDict>() {
            return d.get_item(key);
        }
        if o.hasattr(key)? {
            return Ok(Some(o.getattr(key)?));
        }
    }
    match extra {
        Some(e) => e.get_item(key),
        None => Ok(None),
    }
}

fn text(py: Python<'_>, v: Option<Bound<'_, PyAny>>, name: &str, default: &str) -> PyResult<String> {
    match v {
        None => Ok(default.to_string()),
        Some(v) if v.is_none() => Ok(default.to_string()),
        Some(v) => v
            .extract::<String>()
            .map(|s| s.to_ascii_lowercase())
            .map_err(|_| invalid(py, name, None, "expected a string")),
    }
}

/// Parses an interpolation name.
pub fn interpolation(py: Python<'_>, s: &str, name: &str) -> PyResult<Interpolation> {
    Ok(match s {
        "slerp" | "linear" => Interpolation::Slerp,
        "nlerp" => Interpolation::Nlerp,
        "step" => Interpolation::Step,
        "cubicspline" => Interpolation::CubicSpline,
        other => {
            return Err(invalid(
                py,
                name,
                None,
                format!(
                "expected \"slerp\" (or \"linear\"), \"nlerp\", \"step\" or \"cubicspline\", got {other:?}"
            ),
            ))
        }
    })
}

fn extrapolation(py: Python<'_>, s: &str) -> PyResult<Extrapolation> {
    match s {
        "clamp" => Ok(Extrapolation::Clamp),
        "loop" => Ok(Extrapolation::Loop),
        other => Err(invalid(
            py,
            "extrapolation",
            None,
            format!("expected \"clamp\" or \"loop\", got {other:?}"),
        )),
    }
}

fn method(py: Python<'_>, s: &str) -> PyResult<SkinMethod> {
    match s {
        "linear" | "lbs" => Ok(SkinMethod::Linear),
        "dual_quaternion" | "dqs" | "dq" => Ok(SkinMethod::DualQuaternion),
        other => Err(invalid(
            py,
            "method",
            None,
            format!("expected \"linear\" or \"dual_quaternion\" (\"dqs\"), got {other:?}"),
        )),
    }
}

/// Sampling options from `opts` (a dict, an interpolation name, or `None`) and keywords.
pub fn sample_options(
    py: Python<'_>,
    opts: Option<&Bound<'_, PyAny>>,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<SampleOptions> {
    let opts = opts.filter(|o| !o.is_none());
    let interp = match opts.and_then(|o| o.extract::<String>().ok()) {
        Some(s) => s.to_ascii_lowercase(),
        None => text(
            py,
            option(opts, extra, "interpolation")?,
            "interpolation",
            "slerp",
        )?,
    };
    let ext = text(
        py,
        option(opts, extra, "extrapolation")?,
        "extrapolation",
        "clamp",
    )?;
    Ok(SampleOptions {
        interpolation: interpolation(py, &interp, "interpolation")?,
        extrapolation: extrapolation(py, &ext)?,
    })
}

/// Skinning options; `instances` is 0 when not given (the call infers it).
fn skin_options(
    py: Python<'_>,
    opts: Option<&Bound<'_, PyAny>>,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<SkinOptions> {
    let opts = opts.filter(|o| !o.is_none());
    let m = match opts.and_then(|o| o.extract::<String>().ok()) {
        Some(s) => s.to_ascii_lowercase(),
        None => text(py, option(opts, extra, "method")?, "method", "linear")?,
    };
    let instances = match option(opts, extra, "instances")? {
        Some(v) if !v.is_none() => match v.extract::<usize>() {
            Ok(n) if n >= 1 => n,
            _ => return Err(invalid(py, "instances", None, "expected a positive integer")),
        },
        _ => 0,
    };
    Ok(SkinOptions {
        method: method(py, &m)?,
        instances,
    })
}

fn clip_options(
    py: Python<'_>,
    opts: Option<&Bound<'_, PyAny>>,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<ClipOptions> {
    let opts = opts.filter(|o| !o.is_none());
    let m = text(py, option(opts, extra, "method")?, "method", "linear")?;
    let e = text(
        py,
        option(opts, extra, "extrapolation")?,
        "extrapolation",
        "clamp",
    )?;
    let h = text(py, option(opts, extra, "hierarchy")?, "hierarchy", "auto")?;
    let hierarchy = match h.as_str() {
        "auto" => HierarchyScheme::Auto,
        "walk" => HierarchyScheme::Walk,
        "level" => HierarchyScheme::Level,
        other => {
            return Err(invalid(
                py,
                "hierarchy",
                None,
                format!("expected \"auto\", \"walk\" or \"level\", got {other:?}"),
            ))
        }
    };
    Ok(ClipOptions {
        method: method(py, &m)?,
        extrapolation: extrapolation(py, &e)?,
        hierarchy,
    })
}

/// The rotation tracks of `RotationTracks` or `TransformTracks`.
pub fn rotation_tracks(
    py: Python<'_>,
    tracks: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<Arc<RotationTracks>> {
    if let Ok(r) = tracks.cast::<PyRotationTracks>() {
        return Ok(r.get().inner.clone());
    }
    if let Ok(t) = tracks.cast::<PyTransformTracks>() {
        return Ok(t.get().rotations.clone());
    }
    Err(invalid(
        py,
        name,
        None,
        format!(
            "expected RotationTracks or TransformTracks, got {}",
            tracks.get_type().name()?
        ),
    ))
}

/// Converts `obj` to a parameter of type `ty`; `extra` holds the keyword-only arguments the
/// type spreads into.
pub fn convert(
    py: Python<'_>,
    ty: ParamType,
    obj: &Bound<'_, PyAny>,
    name: &str,
    each: &str,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<Param> {
    let expected = |what: &str| -> PyResult<PyErr> {
        Ok(invalid(
            py,
            name,
            None,
            format!("expected {what}, got {}", obj.get_type().name()?),
        ))
    };
    Ok(match ty {
        ParamType::Mat4 => Param::Mat4(mat4_arg(py, obj, name)?),
        ParamType::DMat4 => Param::DMat4(dmat4_arg(py, obj, name)?),
        ParamType::Quat => Param::Quat(quat_arg(py, obj, name, each)?),
        ParamType::DQuat => Param::DQuat(dquat_arg(py, obj, name, each)?),
        ParamType::AxisChange => Param::AxisChange(axis_change(py, obj, name)?),
        ParamType::Skeleton => Param::Skeleton(match obj.cast::<PySkeleton>() {
            Ok(s) => s.get().inner.clone(),
            Err(_) => Arc::new(PySkeleton::from_parents(py, obj)?),
        }),
        ParamType::SkinOptions => Param::SkinOptions(skin_options(py, Some(obj), extra)?),
        ParamType::SampleOptions => Param::SampleOptions(sample_options(py, Some(obj), extra)?),
        ParamType::ClipOptions => Param::ClipOptions(clip_options(py, Some(obj), extra)?),
        ParamType::RotationTracks => Param::RotationTracks(rotation_tracks(py, obj, name)?),
        ParamType::TransformTracks => match obj.cast::<PyTransformTracks>() {
            Ok(t) => Param::TransformTracks(t.get().inner.clone()),
            Err(_) => return Err(expected("TransformTracks")?),
        },
        ParamType::GpuTracks => match obj.cast::<PyGpuTracks>() {
            Ok(t) => Param::GpuTracks(t.clone().unbind()),
            Err(_) => return Err(expected("GpuTracks (from Gpu.upload_tracks)")?),
        },
        ParamType::GpuSkin => match obj.cast::<PyGpuSkin>() {
            Ok(t) => Param::GpuSkin(t.clone().unbind()),
            Err(_) => return Err(expected("GpuSkin (from Gpu.upload_skin)")?),
        },
        ParamType::GpuClip => match obj.cast::<PyGpuClip>() {
            Ok(t) => Param::GpuClip(t.clone().unbind()),
            Err(_) => return Err(expected("GpuClip (from Gpu.upload_clip)")?),
        },
        ParamType::GpuMat4 => match obj.cast::<GpuArray>() {
            Ok(a) if a.get().kind == crate::kinds::Kind::Mat4 => Param::GpuMat4(a.clone().unbind()),
            _ => {
                return Err(expected(
                    "a GpuArray of 4x4 matrices (Gpu.array(ms, kind=\"mat4\"))",
                )?)
            }
        },
    })
}
