//! CPU reference implementations with glam (single thread and rayon), f64 references, and
//! error bounds. Tests and the benchmark compare the GPU against these; callers may use them as
//! a fallback where no device is available.
//!
//! Bounds: every GPU result component is a short dot product computed in f32. For a dot of n
//! terms, rounding error is at most about `n * f32::EPSILON * sum |terms|` (reassociation and
//! fused multiply-add, which Vulkan allows, stay inside it). The f64 references give the exact
//! value of the same f32 inputs to far better than that, so `|gpu - f64| <= bound` is the test.

use crate::affine::{check_affine, normal_matrix};
use crate::error::{check_len, Result};
use glam::{DVec3, Mat4, Vec3};
use rayon::prelude::*;

/// Items per rayon task: large enough to amortise scheduling.
const PAR_CHUNK: usize = 1 << 14;

/// p' = M p (w = 1), glam `Mat4::transform_point3`, single thread.
pub fn transform_points(m: &Mat4, points: &[Vec3]) -> Result<Vec<Vec3>> {
    check_affine(m, "m", None)?;
    Ok(points.iter().map(|p| m.transform_point3(*p)).collect())
}

/// v' = M v (w = 0), glam `Mat4::transform_vector3`, single thread.
pub fn transform_vectors(m: &Mat4, v: &[Vec3]) -> Result<Vec<Vec3>> {
    check_affine(m, "m", None)?;
    Ok(v.iter().map(|p| m.transform_vector3(*p)).collect())
}

/// n' = (M^-1)^T n on the upper 3x3, single thread; errors like the GPU version.
pub fn transform_normals(m: &Mat4, n: &[Vec3]) -> Result<Vec<Vec3>> {
    let nm = normal_matrix(m)?;
    Ok(n.iter().map(|p| nm.transform_vector3(*p)).collect())
}

/// p'_i = M_i p_i, single thread; errors like the GPU version.
pub fn transform_points_each(ms: &[Mat4], points: &[Vec3]) -> Result<Vec<Vec3>> {
    check_len("ms", ms.len(), "points", points.len())?;
    for (i, m) in ms.iter().enumerate() {
        check_affine(m, "ms", Some(i))?;
    }
    Ok(ms
        .iter()
        .zip(points)
        .map(|(m, p)| m.transform_point3(*p))
        .collect())
}

/// Multi-threaded (rayon, all cores) versions of the references.
pub mod par {
    use super::*;

    /// [`super::transform_points`] on all cores.
    pub fn transform_points(m: &Mat4, points: &[Vec3]) -> Result<Vec<Vec3>> {
        check_affine(m, "m", None)?;
        let mut out = vec![Vec3::ZERO; points.len()];
        out.par_chunks_mut(PAR_CHUNK)
            .zip(points.par_chunks(PAR_CHUNK))
            .for_each(|(o, p)| {
                for (o, p) in o.iter_mut().zip(p) {
                    *o = m.transform_point3(*p);
                }
            });
        Ok(out)
    }
}

/// Exact-enough f64 references (inputs converted from f32 exactly).
pub mod exact {
    use super::*;

    /// M p with w = 1 in f64.
    pub fn transform_point(m: &Mat4, p: Vec3) -> DVec3 {
        m.as_dmat4().transform_point3(p.as_dvec3())
    }

    /// M v with w = 0 in f64.
    pub fn transform_vector(m: &Mat4, v: Vec3) -> DVec3 {
        m.as_dmat4().transform_vector3(v.as_dvec3())
    }
}

/// Rounding-error bounds of f32 results against the f64 references.
pub mod bound {
    use super::*;

    /// Per-component bound for M p (w = 1): 4 terms, `4 * eps * sum |terms|`, plus the
    /// smallest normal float so that results near zero are not held to a relative bound.
    pub fn point(m: &Mat4, p: Vec3) -> Vec3 {
        let terms = m.x_axis.truncate().abs() * p.x.abs()
            + m.y_axis.truncate().abs() * p.y.abs()
            + m.z_axis.truncate().abs() * p.z.abs()
            + m.w_axis.truncate().abs();
        terms * (4.0 * f32::EPSILON) + Vec3::splat(f32::MIN_POSITIVE)
    }

    /// Per-component bound for M v (w = 0): 3 terms.
    pub fn vector(m: &Mat4, v: Vec3) -> Vec3 {
        let terms = m.x_axis.truncate().abs() * v.x.abs()
            + m.y_axis.truncate().abs() * v.y.abs()
            + m.z_axis.truncate().abs() * v.z.abs();
        terms * (3.0 * f32::EPSILON) + Vec3::splat(f32::MIN_POSITIVE)
    }
}

pub mod axes;
pub mod clip;
pub mod coords;
pub mod hierarchy;
pub mod layouts;
pub mod local_origin;
pub mod quat;
pub mod sample;
pub mod skin;
pub mod slerp;
pub mod trig;
pub mod vectors;
