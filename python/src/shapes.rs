//! Result shapes of the generating operations (sampling, skinning, clips), whose length is not
//! a stream's: each keeps the leading shape of the data that sets it.

use crate::dispatch::Call;
use crate::errors::invalid;
use crate::kinds::{checked_count, shape_text};
use crate::params::Param;
use pyo3::prelude::*;

/// `lead + [per]`, checked for overflow.
fn with(py: Python<'_>, name: &str, mut lead: Vec<usize>, per: usize) -> PyResult<Vec<usize>> {
    lead.push(per);
    checked(py, name, lead)
}

/// `lead`, checked for overflow.
fn checked(py: Python<'_>, name: &str, lead: Vec<usize>) -> PyResult<Vec<usize>> {
    if checked_count(&lead).is_none() {
        return Err(invalid(
            py,
            name,
            None,
            format!("the result's shape {} is too large", shape_text(&lead)),
        ));
    }
    Ok(lead)
}

/// `sample_tracks`: `times.shape + (len(tracks),)`.
pub fn tracks(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    with(py, "times", c.lead(1).to_vec(), c.rotation_tracks(0).len())
}

/// `sample_poses`: `times.shape + (len(tracks),)`.
pub fn poses(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    with(py, "times", c.lead(1).to_vec(), c.transform_tracks(0).len())
}

/// Sampling of uploaded tracks: `times.shape + (len(tracks),)`.
pub fn uploaded(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    with(py, "times", c.lead(1).to_vec(), c.gpu_tracks(0).len())
}

/// The instances' leading shape and count for joint matrices with leading shape `jm`
/// (`(..., joints)`), given `instances` (0 when not given).
fn instances(py: Python<'_>, jm: &[usize], given: usize) -> PyResult<(Vec<usize>, usize)> {
    let dims = if jm.len() >= 2 {
        &jm[..jm.len() - 1]
    } else {
        &[][..]
    };
    let from_shape = checked_count(dims).unwrap_or(0);
    match given {
        0 => Ok((dims.to_vec(), from_shape.max(1))),
        n if n == from_shape || (dims.is_empty() && n == 1) => Ok((dims.to_vec(), n)),
        n if dims.is_empty() => Ok((vec![n], n)),
        n => Err(invalid(
            py,
            "instances",
            None,
            format!(
                "is {n} but joint_matrices of leading shape {} hold {from_shape} instances",
                shape_text(jm)
            ),
        )),
    }
}

/// Sets the number of instances of the skinning options at `opt`.
fn set_instances(c: &mut Call, opt: usize, n: usize) {
    if let Some(Param::SkinOptions(o)) = &mut c.params[opt] {
        o.instances = n;
    }
}

/// `skin_points`, `skin_normals`: the joint matrices' instance dimensions, then the vertices'.
pub fn skin(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    let (mut lead, n) = instances(py, c.lead(3), c.skin_options(4).instances)?;
    set_instances(c, 4, n);
    lead.extend_from_slice(c.lead(0));
    checked(py, "joint_matrices", lead)
}

/// `skin_uploaded_points`: as [`skin`], the matrices on the device.
pub fn skin_uploaded(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    let jm = c.gpu_mat4(1).lead.clone();
    let (lead, n) = instances(py, &jm, c.skin_options(2).instances)?;
    set_instances(c, 2, n);
    with(py, "joint_matrices", lead, c.gpu_skin(0).vertices())
}

/// `evaluate_clip`: `times.shape + (vertices,)`.
pub fn clip_vertices(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    with(py, "times", c.lead(2).to_vec(), c.gpu_skin(1).vertices())
}

/// `evaluate_clip_joints`: `times.shape + (joints,)`.
pub fn clip_joints(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    with(py, "times", c.lead(2).to_vec(), c.gpu_skin(1).joints())
}

/// `evaluate_clip_model`: `times.shape + (nodes,)`.
pub fn clip_model(py: Python<'_>, c: &mut Call) -> PyResult<Vec<usize>> {
    with(py, "times", c.lead(2).to_vec(), c.gpu_skin(1).skeleton().len())
}
