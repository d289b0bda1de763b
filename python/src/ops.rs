//! Which precision a call runs in, and the table as data for the Python side (which writes the
//! methods, their docstrings and the stubs from it).
//!
//! The rule (numpy's, as CuPy and PyTorch keep it): a call returns float64 when its float
//! streams are float64 (numpy's `result_type` of them and float32 is float64: float64 arrays
//! and lists, 32- and 64-bit integers), else float32. `Rotation` objects and plain numbers do
//! not decide. `dtype=` overrides the rule, and so does a numpy `out=` (its dtype). A float64
//! call goes through the operation's f64 path where it has one (`transform_points` ->
//! `transform_points_f64`, ...); elsewhere it is computed in float32 and widened, with the
//! float32 accuracy the docstring states. Device arrays are float32.

use crate::dispatch::{promotes_to_f64, Arg, Entry, Given, OpKind};
use crate::errors::invalid;
use crate::gpu::PyGpu;
use crate::input::np;
use crate::kinds::Scalar;
use crate::output::out_scalar;
use crate::resident::GpuArray;
use crate::table::TABLE;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

/// The entry named `name`.
fn entry(name: &str) -> Option<&'static dyn Entry> {
    TABLE.iter().copied().find(|e| e.spec().name == name)
}

/// The precision asked for with `dtype=`.
fn asked(py: Python<'_>, dtype: &Bound<'_, PyAny>) -> PyResult<Scalar> {
    let d = np(py)?.call_method1("dtype", (dtype,))?;
    match d.getattr("name")?.extract::<String>()?.as_str() {
        "float32" => Ok(Scalar::F32),
        "float64" => Ok(Scalar::F64),
        other => Err(invalid(
            py,
            "dtype",
            None,
            format!("expected numpy.float32 or numpy.float64, got {other}"),
        )),
    }
}

/// Runs entry `index` in the precision the rule gives.
#[allow(clippy::too_many_arguments)]
pub fn call<'py>(
    gpu: &PyGpu,
    py: Python<'py>,
    index: usize,
    args: &Bound<'py, PyTuple>,
    out: Option<Bound<'py, PyAny>>,
    strict: Option<bool>,
    dtype: Option<Bound<'py, PyAny>>,
    extra: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let e = *TABLE
        .get(index)
        .ok_or_else(|| invalid(py, "index", Some(index), "no such operation"))?;
    let spec = e.spec();
    let args: Vec<Bound<'py, PyAny>> = args.iter().collect();
    if args.len() != spec.args.len() {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{} takes {} arguments, got {}",
            spec.name,
            spec.args.len(),
            args.len()
        )));
    }
    let out = out.filter(|o| !o.is_none());
    let dtype = dtype.filter(|d| !d.is_none());
    let on_device = args.iter().any(|a| a.cast::<GpuArray>().is_ok())
        || out.as_ref().is_some_and(|o| o.cast::<GpuArray>().is_ok());
    let float_out = spec.output.is_float() && spec.family != "f64";
    let wanted = match &dtype {
        Some(d) => asked(py, d)?,
        None if on_device || !float_out => Scalar::F32,
        None => match out.as_ref().and_then(out_scalar) {
            Some(s) => s,
            None if promotes_to_f64(py, spec, &args)? => Scalar::F64,
            None => Scalar::F32,
        },
    };
    if wanted == Scalar::F64 && on_device && float_out {
        return Err(invalid(
            py,
            "dtype",
            None,
            "device arrays hold float32: read them back (a.numpy()) for a float64 call",
        ));
    }
    let mut given = Given {
        args,
        out,
        strict,
        extra,
        widen: false,
    };
    if wanted == Scalar::F64 && float_out {
        if let Some(f) = spec.f64.and_then(entry) {
            return f.run(gpu, py, &given);
        }
        given.widen = true;
    }
    e.run(gpu, py, &given)
}

/// The table as Python data: one dict per entry (name, kind, family, summary, formula,
/// accuracy, f64, output and its shape, args with their kind and Python type), in the
/// registry's order. `vkxform._methods` writes the `Gpu` methods from it.
#[pyfunction]
pub fn table<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for (index, e) in TABLE.iter().enumerate() {
        let s = e.spec();
        let d = PyDict::new(py);
        d.set_item("index", index)?;
        d.set_item("name", s.name)?;
        d.set_item("kind", s.kind.name())?;
        d.set_item("family", s.family)?;
        d.set_item("summary", s.summary)?;
        d.set_item("formula", s.formula)?;
        d.set_item("accuracy", s.accuracy)?;
        d.set_item("f64", s.f64)?;
        d.set_item("output", s.output.name())?;
        d.set_item("output_dtype", s.output.scalar().dtype())?;
        d.set_item("output_shape", shape_of(s.output.item_shape()))?;
        d.set_item("generate", s.kind == OpKind::Generate)?;
        let outputs: Vec<(&str, &str)> = s.outputs.iter().map(|(n, k)| (*n, k.name())).collect();
        d.set_item("outputs", outputs)?;
        let args = PyList::empty(py);
        for (name, arg) in s.args {
            let a = PyDict::new(py);
            a.set_item("name", *name)?;
            match arg {
                Arg::S(k) => {
                    a.set_item("role", "stream")?;
                    a.set_item("type", k.name())?;
                    a.set_item("dtype", k.scalar().dtype())?;
                    a.set_item("shape", shape_of(k.item_shape()))?;
                    a.set_item("number_ok", *k == crate::kinds::Kind::F32)?;
                }
                Arg::Joints => {
                    a.set_item("role", "stream")?;
                    a.set_item("type", "JointIndices")?;
                    a.set_item("dtype", "uint8 or uint16")?;
                    a.set_item("shape", "(..., 4)")?;
                    a.set_item("number_ok", false)?;
                }
                Arg::Trs => {
                    a.set_item("role", "stream")?;
                    a.set_item("type", "Trs")?;
                    a.set_item("dtype", "float32")?;
                    a.set_item(
                        "shape",
                        "(translation (..., 3), rotation (..., 4), scale (..., 3))",
                    )?;
                    a.set_item("number_ok", false)?;
                }
                Arg::P(ty) => {
                    a.set_item("role", "param")?;
                    a.set_item("type", ty.name())?;
                    a.set_item("python", ty.python())?;
                    a.set_item("optional", ty.optional())?;
                    a.set_item("keywords", ty.keywords().to_vec())?;
                }
            }
            args.append(a)?;
        }
        d.set_item("args", args)?;
        list.append(d)?;
    }
    Ok(list)
}

/// A trailing shape as text, e.g. `(..., 4, 4)`.
fn shape_of(item: &[usize]) -> String {
    let mut parts = vec!["...".to_string()];
    parts.extend(item.iter().map(|d| d.to_string()));
    format!("({})", parts.join(", "))
}

/// The names of the library's operations (`vkxform::OPERATIONS`), for the test that every one
/// has a binding.
#[pyfunction]
pub fn registry() -> Vec<&'static str> {
    vkxform::OPERATIONS.iter().map(|o| o.name).collect()
}
