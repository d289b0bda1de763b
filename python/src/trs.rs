//! Local transforms as translation, rotation and scale arrays, packed into the library's `Trs`.

use crate::errors::invalid;
use crate::input::{host_arg, Counters};
use crate::kinds::{shape_text, Kind};
use numpy::{PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vkxform::glam::{Quat, Vec3};
use vkxform::Trs;

/// Packed transforms and their leading shape.
pub struct TrsArg(pub Vec<Trs>, pub Vec<usize>);

/// Translations, rotations and (optional) scales as given.
type Parts<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Option<Bound<'py, PyAny>>);

/// The three parts of `obj`: a `(translation, rotation, scale)` tuple (scale may be `None`:
/// ones), a dict with those keys, or one `(..., 10)` array `[tx, ty, tz, qx, qy, qz, qw, sx,
/// sy, sz]`.
fn parts<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Parts<'py>> {
    if let Ok(d) = obj.cast::<PyDict>() {
        let get = |k: &str| -> PyResult<Bound<'py, PyAny>> {
            d.get_item(k)?
                .ok_or_else(|| invalid(py, name, None, format!("the dict has no `{k}`")))
        };
        let scale = d.get_item("scale")?.filter(|s| !s.is_none());
        return Ok((get("translation")?, get("rotation")?, scale));
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        if a.shape().last() == Some(&10) {
            let t = obj.get_item((py.Ellipsis(), pyo3::types::PySlice::new(py, 0, 3, 1)))?;
            let r = obj.get_item((py.Ellipsis(), pyo3::types::PySlice::new(py, 3, 7, 1)))?;
            let s = obj.get_item((py.Ellipsis(), pyo3::types::PySlice::new(py, 7, 10, 1)))?;
            return Ok((t, r, Some(s)));
        }
    }
    match obj.extract::<Vec<Bound<'py, PyAny>>>() {
        Ok(v) if v.len() == 3 || v.len() == 2 => {
            let s = v.get(2).filter(|s| !s.is_none()).cloned();
            Ok((v[0].clone(), v[1].clone(), s))
        }
        _ => Err(invalid(
            py,
            name,
            None,
            "expected (translation (..., 3), rotation (..., 4) or a Rotation, scale (..., 3) or None), \
             a dict with those keys, or a (..., 10) array",
        )),
    }
}

/// Reads local transforms (see [`parts`]); errors name `name.translation` and so on.
pub fn trs_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<TrsArg> {
    let (t, r, s) = parts(py, obj, name)?;
    let c = Counters::default();
    let tn = format!("{name}.translation");
    let rn = format!("{name}.rotation");
    let sn = format!("{name}.scale");
    let th = host_arg(py, &t, &tn, Kind::Vec3, false, &c)?;
    let rh = host_arg(py, &r, &rn, Kind::Quat, false, &c)?;
    if rh.lead != th.lead {
        return Err(invalid(
            py,
            &rn,
            None,
            format!(
                "has leading shape {} but the translations have {}",
                shape_text(&rh.lead),
                shape_text(&th.lead)
            ),
        ));
    }
    let sh = match &s {
        Some(s) => {
            let h = host_arg(py, s, &sn, Kind::Vec3, false, &c)?;
            if h.lead != th.lead {
                return Err(invalid(
                    py,
                    &sn,
                    None,
                    format!(
                        "has leading shape {} but the translations have {}",
                        shape_text(&h.lead),
                        shape_text(&th.lead)
                    ),
                ));
            }
            Some(h)
        }
        None => None,
    };
    // SAFETY: the kinds match the types; the arguments are alive here.
    let (ts, rs) = unsafe { (th.raw().get::<Vec3>(), rh.raw().get::<Quat>()) };
    // SAFETY: as above.
    let ss = sh.as_ref().map(|h| unsafe { h.raw().get::<Vec3>() });
    let v = (0..ts.len())
        .map(|i| Trs::new(ts[i], rs[i], ss.map_or(Vec3::ONE, |s| s[i])))
        .collect();
    Ok(TrsArg(v, th.lead.clone()))
}

/// Translations, rotations and scales of packed transforms, as `(N, 3)`, `(N, 4)`, `(N, 3)`
/// float32 arrays.
pub fn trs_arrays<'py>(
    py: Python<'py>,
    trs: &[Trs],
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let n = trs.len();
    let t: Vec<f32> = trs.iter().flat_map(|x| x.translation.to_array()).collect();
    let r: Vec<f32> = trs.iter().flat_map(|x| x.rotation.to_array()).collect();
    let s: Vec<f32> = trs.iter().flat_map(|x| x.scale.to_array()).collect();
    let arr = |v: Vec<f32>, k: usize| -> PyResult<Bound<'py, PyAny>> {
        Ok(numpy::PyArray1::from_vec(py, v).reshape([n, k])?.into_any())
    };
    Ok((arr(t, 3)?, arr(r, 4)?, arr(s, 3)?))
}
