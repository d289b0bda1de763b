//! glam and f64 references for the quaternion operations, with error bounds.
//!
//! Same semantics as the GPU versions in [`crate::quat`]: rotations use the normalised
//! quaternion, zero or non-finite quaternions are errors naming the argument and index.

use crate::error::{check_len, Error, Result};
use crate::quat::unit_quat;
use glam::{DQuat, DVec3, Mat3, Mat4, Quat, Vec3};

/// v' = q v q^-1 with glam's `Quat * Vec3` on the normalised q.
pub fn rotate_vectors(q: Quat, v: &[Vec3]) -> Result<Vec<Vec3>> {
    let q = unit_quat(q, "q", None)?;
    Ok(v.iter().map(|v| q * *v).collect())
}

/// v'_i = q_i v_i q_i^-1.
pub fn rotate_vectors_each(qs: &[Quat], v: &[Vec3]) -> Result<Vec<Vec3>> {
    check_len("qs", qs.len(), "v", v.len())?;
    qs.iter()
        .zip(v)
        .enumerate()
        .map(|(i, (q, v))| Ok(unit_quat(*q, "qs", Some(i))? * *v))
        .collect()
}

/// p'_i = q_i p_i q_i^-1 + t_i.
pub fn transform_points_rigid_each(rot: &[Quat], trans: &[Vec3], p: &[Vec3]) -> Result<Vec<Vec3>> {
    check_len("rot", rot.len(), "p", p.len())?;
    check_len("trans", trans.len(), "p", p.len())?;
    (0..p.len())
        .map(|i| Ok(unit_quat(rot[i], "rot", Some(i))? * p[i] + trans[i]))
        .collect()
}

/// a_i b_i (glam `Quat * Quat`); zero or non-finite inputs are errors, as everywhere.
pub fn quat_mul_each(a: &[Quat], b: &[Quat]) -> Result<Vec<Quat>> {
    check_len("b", b.len(), "a", a.len())?;
    (0..a.len())
        .map(|i| {
            for (arg, q) in [("a", a[i]), ("b", b[i])] {
                unit_quat(q, arg, Some(i))?;
            }
            Ok(a[i] * b[i])
        })
        .collect()
}

/// q_i / |q_i|.
pub fn quat_normalize_each(q: &[Quat]) -> Result<Vec<Quat>> {
    q.iter()
        .enumerate()
        .map(|(i, q)| unit_quat(*q, "q", Some(i)))
        .collect()
}

/// conj(q_i) / |q_i|^2 (glam's `Quat::inverse` assumes unit length; this does not).
pub fn quat_inverse_each(q: &[Quat]) -> Result<Vec<Quat>> {
    q.iter()
        .enumerate()
        .map(|(i, q)| {
            unit_quat(*q, "q", Some(i))?;
            // conj(q) / |q|^2 = conj(s) / (m |s|^2) with s = q / m, m the largest |component|.
            let m = glam::Vec4::from(*q).abs().max_element();
            let s = glam::Vec4::from(q.conjugate()) / m;
            Ok(Quat::from_vec4(s / s.length_squared() / m))
        })
        .collect()
}

/// glam `Quat::from_axis_angle` on the normalised axis.
pub fn quats_from_axis_angle(axes: &[Vec3], angles: &[f32]) -> Result<Vec<Quat>> {
    check_len("angles", angles.len(), "axes", axes.len())?;
    (0..axes.len())
        .map(|i| {
            let a = axes[i];
            if !a.is_finite() || a == Vec3::ZERO {
                return Err(Error::invalid("axes", Some(i), "axis is zero or not finite"));
            }
            // Scale first so that |a|^2 neither overflows nor underflows.
            let a = a / a.abs().max_element();
            if !angles[i].is_finite() {
                return Err(Error::invalid("angles", Some(i), "angle is NaN or infinite"));
            }
            Ok(Quat::from_axis_angle(a.normalize(), angles[i]))
        })
        .collect()
}

/// glam `Mat4::from_quat` of the normalised q_i.
pub fn quats_to_mat4(q: &[Quat]) -> Result<Vec<Mat4>> {
    q.iter()
        .enumerate()
        .map(|(i, q)| Ok(Mat4::from_quat(unit_quat(*q, "q", Some(i))?)))
        .collect()
}

/// glam `Mat3::from_quat` of the normalised q_i.
pub fn quats_to_mat3(q: &[Quat]) -> Result<Vec<Mat3>> {
    q.iter()
        .enumerate()
        .map(|(i, q)| Ok(Mat3::from_quat(unit_quat(*q, "q", Some(i))?)))
        .collect()
}

/// f64 references.
pub mod exact {
    use super::*;

    /// The f32 quaternion in f64, normalised in f64.
    pub fn unit(q: Quat) -> DQuat {
        q.as_dquat().normalize()
    }

    /// The pure rotation of `q` (any non-zero length) applied to `v`, in f64.
    pub fn rotate(q: Quat, v: Vec3) -> DVec3 {
        unit(q) * v.as_dvec3()
    }

    /// a b in f64.
    pub fn mul(a: Quat, b: Quat) -> DQuat {
        a.as_dquat() * b.as_dquat()
    }

    /// conj(q) / |q|^2 in f64.
    pub fn inverse(q: Quat) -> DQuat {
        let d = q.as_dquat();
        let c = d.conjugate();
        DQuat::from_xyzw(c.x, c.y, c.z, c.w) * (1.0 / d.length_squared())
    }

    /// Axis-angle quaternion in f64 from the f32 inputs.
    pub fn from_axis_angle(axis: Vec3, angle: f32) -> DQuat {
        DQuat::from_axis_angle(axis.as_dvec3().normalize(), f64::from(angle))
    }
}

/// Error bounds against the f64 references.
pub mod bound {
    use super::*;

    /// Per-component bound of a rotated vector: the sandwich product has about 8 roundings on
    /// terms of size |v|, plus the normalisation of q: `16 eps |v|`.
    pub fn rotate(v: Vec3) -> f32 {
        16.0 * f32::EPSILON * v.length() + f32::MIN_POSITIVE
    }

    /// Per-component bound of a b: 4-term dots of size up to |a||b|.
    pub fn mul(a: Quat, b: Quat) -> f32 {
        8.0 * f32::EPSILON * a.length() * b.length() + f32::MIN_POSITIVE
    }

    /// Per-component bound of a normalised quaternion (or a rotation-matrix entry).
    pub const UNIT: f32 = 8.0 * f32::EPSILON;

    /// Per-component bound of q^-1: `UNIT / |q|`.
    pub fn inverse(q: Quat) -> f32 {
        UNIT / q.length() + f32::MIN_POSITIVE
    }

    /// Per-component bound of an axis-angle quaternion, for every finite angle: the shaders'
    /// own sin and cos of the half angle are accurate to ~1e-7 with the argument reduced
    /// exactly (measured against f64: 1.7e-7 in [-1e6, 1e6], 1.4e-7 up to `f32::MAX`), and the
    /// axis is normalised in f32.
    pub fn from_axis_angle(_angle: f32) -> f32 {
        5e-7
    }
}
