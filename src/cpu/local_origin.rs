//! References for the f64 path of [`crate::local_origin`]: the exact transforms in f64 and
//! the bound of what the device's f32 arithmetic on the offsets may add.

use glam::{DMat4, DQuat, DVec3};

/// M p in f64 (w = 1).
pub fn transform_point(m: &DMat4, p: DVec3) -> DVec3 {
    m.transform_point3(p)
}

/// q p q^-1 (+ t) in f64, for any non-zero q.
pub fn rotate(q: DQuat, p: DVec3, t: DVec3) -> DVec3 {
    q.normalize() * p + t
}

/// Per-component bound of a result of the f64 path for a point at offset `d` from its block's
/// origin `o`, under the transform with linear part `m` (upper 3x3) and translation `t`:
/// `4 eps sum_j |L_kj| |d_j|` for the offset's rounding to f32 (eps/2), the matrix's rounding
/// to f32 (eps/2) and the device's three-term dot (3 eps), plus the f64 rounding of
/// L o + t (`4 eps64 (sum_j |L_kj| |o_j| + |t_k|)`).
pub fn bound(m: &DMat4, d: DVec3, o: DVec3) -> DVec3 {
    let (c0, c1, c2) = (
        m.x_axis.truncate().abs(),
        m.y_axis.truncate().abs(),
        m.z_axis.truncate().abs(),
    );
    let offset = c0 * d.x.abs() + c1 * d.y.abs() + c2 * d.z.abs();
    let origin = c0 * o.x.abs() + c1 * o.y.abs() + c2 * o.z.abs() + m.w_axis.truncate().abs();
    offset * (4.0 * f64::from(f32::EPSILON)) + origin * (4.0 * f64::EPSILON) + DVec3::splat(1e-30)
}

/// Per-component bound of a result of the f64 rotation forms (`rotate_vectors_f64*`,
/// `transform_points_rigid_f64_each`) for a point at offset `d` from its block's origin `o`,
/// translated by `t`: the device's quaternion rotation (`16 eps |d|`,
/// [`crate::cpu::quat::bound::rotate`]) plus the offset's and the quaternion's rounding to f32,
/// plus the f64 rounding of q o q^-1 + t.
pub fn rotation_bound(d: DVec3, o: DVec3, t: DVec3) -> f64 {
    18.0 * f64::from(f32::EPSILON) * d.length() + 8.0 * f64::EPSILON * (o.length() + t.length()) + 1e-30
}

/// The checks and the exact f64 results of the f64 forms, for tests and small calls.
pub mod batch {
    use super::*;
    use crate::error::{check_len, Error, Result};
    use crate::ops::local_origin::linear_f32;
    use crate::ops::quat::BAD_QUAT;

    /// A quaternion argument as the f64 forms check it: finite and not zero.
    fn unit(q: DQuat, argument: &str, index: Option<usize>) -> Result<DQuat> {
        let v = glam::DVec4::from(q);
        let m = v.abs().max_element();
        if !v.is_finite() || m == 0.0 {
            return Err(Error::invalid(argument, index, BAD_QUAT));
        }
        Ok(DQuat::from_vec4(v / m).normalize())
    }

    /// [`crate::Gpu::transform_points_f64`] in f64.
    pub fn transform_points_f64(m: &DMat4, points: &[DVec3]) -> Result<Vec<DVec3>> {
        linear_f32(m, "m", None)?;
        Ok(points.iter().map(|p| transform_point(m, *p)).collect())
    }

    /// [`crate::Gpu::transform_points_f64_each`] in f64.
    pub fn transform_points_f64_each(ms: &[DMat4], points: &[DVec3]) -> Result<Vec<DVec3>> {
        check_len("ms", ms.len(), "points", points.len())?;
        for (i, m) in ms.iter().enumerate() {
            linear_f32(m, "ms", Some(i))?;
        }
        Ok(ms
            .iter()
            .zip(points)
            .map(|(m, p)| transform_point(m, *p))
            .collect())
    }

    /// [`crate::Gpu::rotate_vectors_f64`] in f64.
    pub fn rotate_vectors_f64(q: DQuat, v: &[DVec3]) -> Result<Vec<DVec3>> {
        let q = unit(q, "q", None)?;
        Ok(v.iter().map(|v| q * *v).collect())
    }

    /// [`crate::Gpu::rotate_vectors_f64_each`] in f64.
    pub fn rotate_vectors_f64_each(qs: &[DQuat], v: &[DVec3]) -> Result<Vec<DVec3>> {
        check_len("qs", qs.len(), "v", v.len())?;
        qs.iter()
            .zip(v)
            .enumerate()
            .map(|(i, (q, v))| Ok(unit(*q, "qs", Some(i))? * *v))
            .collect()
    }

    /// [`crate::Gpu::transform_points_rigid_f64_each`] in f64.
    pub fn transform_points_rigid_f64_each(
        rot: &[DQuat],
        trans: &[DVec3],
        p: &[DVec3],
    ) -> Result<Vec<DVec3>> {
        check_len("trans", trans.len(), "p", p.len())?;
        check_len("rot", rot.len(), "p", p.len())?;
        let qs = rot
            .iter()
            .enumerate()
            .map(|(i, q)| unit(*q, "rot", Some(i)))
            .collect::<Result<Vec<_>>>()?;
        if let Some(i) = trans.iter().position(|t| !t.is_finite()) {
            return Err(Error::invalid(
                "trans",
                Some(i),
                "translation has a NaN or infinite component",
            ));
        }
        Ok(qs
            .iter()
            .zip(trans)
            .zip(p)
            .map(|((q, t), p)| *q * *p + *t)
            .collect())
    }
}
