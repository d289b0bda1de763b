//! References for the device's axis conversions (`convert_axes*`): the host conversions of
//! [`crate::axes::AxisChange`] over slices, with the same checks.

use crate::axes::AxisChange;
use crate::error::{Error, Result};
use crate::ops::quat::BAD_QUAT;
use glam::{Mat4, Quat, Vec3};

/// P c for every point, vector or normal.
pub fn convert_axes(change: &AxisChange, c: &[Vec3]) -> Result<Vec<Vec3>> {
    Ok(c.iter().map(|v| change.convert_vec3(*v)).collect())
}

/// (det P · P v, w) for every quaternion; zero or non-finite ones are an error naming `q`.
pub fn convert_axes_quats(change: &AxisChange, q: &[Quat]) -> Result<Vec<Quat>> {
    q.iter()
        .enumerate()
        .map(|(i, q)| {
            if !q.is_finite() || glam::Vec4::from(*q) == glam::Vec4::ZERO {
                return Err(Error::invalid("q", Some(i), BAD_QUAT));
            }
            Ok(change.convert_quat(*q))
        })
        .collect()
}

/// P M P^T for every matrix.
pub fn convert_axes_mat4(change: &AxisChange, m: &[Mat4]) -> Result<Vec<Mat4>> {
    Ok(m.iter().map(|m| change.convert_mat4(m)).collect())
}
